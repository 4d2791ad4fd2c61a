"""Where pathrl's configs are found, loading a config group without Hydra, and composing the root config.

The configs ship inside the package (``pathrl/conf``). A user's own config directories are searched
first, in this order: each directory of ``$PATHRL_CONFIG_DIR`` (separated by ``os.pathsep``), then
``./conf`` in the current directory when it exists. So ``conf/scenario/my_map.yaml`` beside a user's
runs is selected with ``scenario=my_map``, and a file of the same name as a shipped one replaces it.
Hydra's search path gets the same order from :mod:`hydra_plugins.pathrl_searchpath`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pathrl.errors import ConfigError

__all__ = ["CONF_DIR", "compose", "config_dirs", "group_options", "load_group", "to_dict", "user_config_dirs"]

CONF_DIR = Path(__file__).resolve().parent / "conf"
CONFIG_DIR_ENV = "PATHRL_CONFIG_DIR"


def user_config_dirs() -> list[Path]:
    """The user's config directories, searched before :data:`CONF_DIR`: ``$PATHRL_CONFIG_DIR``, then
    ``./conf``. A directory named in the variable that does not exist is a :class:`ConfigError`."""
    dirs = []
    for entry in os.environ.get(CONFIG_DIR_ENV, "").split(os.pathsep):
        if not entry:
            continue
        path = Path(entry).expanduser().resolve()
        if not path.is_dir():
            raise ConfigError(f"{CONFIG_DIR_ENV}={entry}: no such directory")
        dirs.append(path)
    local = Path("conf").resolve()
    if local.is_dir() and local != CONF_DIR:
        dirs.append(local)
    return list(dict.fromkeys(dirs))


def config_dirs() -> list[Path]:
    """Every config directory in search order: the user's (:func:`user_config_dirs`), then the shipped one."""
    return [*user_config_dirs(), CONF_DIR]


def is_pathrl_source(path: str) -> bool:
    """Whether a Hydra search-path entry is pathrl's shipped config directory."""
    path = path.rstrip("/")
    if path.startswith("pkg://"):
        return path in ("pkg://pathrl.conf", "pkg://pathrl/conf")
    path = path.removeprefix("file://")
    return bool(path) and Path(path).resolve() == CONF_DIR


def group_options(group: str) -> list[str]:
    """The names selectable for a config group, from every config directory."""
    return sorted({p.stem for d in config_dirs() for p in (d / group).glob("*.yaml")})


def find_group_file(group: str, name: str) -> Path | None:
    """The file ``group=name`` selects: the first ``<dir>/<group>/<name>.yaml`` in :func:`config_dirs`."""
    return next((d / group / f"{name}.yaml" for d in config_dirs() if (d / group / f"{name}.yaml").is_file()), None)


def to_dict(cfg: Any) -> Any:
    """A resolved plain-Python copy of an OmegaConf node (or the value itself)."""
    if isinstance(cfg, DictConfig) or OmegaConf.is_config(cfg):
        return OmegaConf.to_container(cfg, resolve=True)
    return cfg


def load_group(group: str, name: str) -> dict:
    """The mapping in ``<config dir>/<group>/<name>.yaml``, e.g. ``load_group("reward", "apf_delta")``."""
    path = find_group_file(group, name)
    if path is None:
        options = group_options(group)
        raise ConfigError(f"{group}={name} is not a known {group} (choose from {', '.join(options)})")
    return to_dict(OmegaConf.load(path))


def compose(overrides=(), config_name: str = "config"):
    """The root config composed from ``conf/`` as ``python -m pathrl.train OVERRIDES`` would, without
    running anything (no run directory, no ``hydra`` node). For tests, tools and notebooks."""
    from hydra import compose as hydra_compose

    with initialize(job_name="pathrl"):
        return hydra_compose(config_name=config_name, overrides=list(overrides))


def initialize(job_name: str = "pathrl"):
    """Hydra's ``initialize_config_module`` on the shipped configs: the user's directories come first
    (:mod:`hydra_plugins.pathrl_searchpath`), as for ``python -m pathrl.train``."""
    from hydra import initialize_config_module

    return initialize_config_module(config_module="pathrl.conf", job_name=job_name)
