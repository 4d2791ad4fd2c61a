"""Loading the shipped config groups without Hydra, and building objects from a config."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pathrl.errors import ConfigError

__all__ = ["CONF_DIR", "compose", "load_group", "to_dict"]

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def to_dict(cfg: Any) -> Any:
    """A resolved plain-Python copy of an OmegaConf node (or the value itself)."""
    if isinstance(cfg, DictConfig) or OmegaConf.is_config(cfg):
        return OmegaConf.to_container(cfg, resolve=True)
    return cfg


def load_group(group: str, name: str) -> dict:
    """The mapping in ``conf/<group>/<name>.yaml``, e.g. ``load_group("reward", "apf_delta")``."""
    path = CONF_DIR / group / f"{name}.yaml"
    if not path.is_file():
        options = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))
        raise ConfigError(f"{group}={name} is not a known {group} (choose from {', '.join(options)})")
    return to_dict(OmegaConf.load(path))


def compose(overrides=(), config_name: str = "config"):
    """The root config composed from ``conf/`` as ``python -m pathrl.train OVERRIDES`` would, without
    running anything (no run directory, no ``hydra`` node). For tests, tools and notebooks."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), job_name="pathrl"):
        return hydra_compose(config_name=config_name, overrides=list(overrides))
