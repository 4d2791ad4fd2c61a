"""The command line's bad key or value in one line before torch and TorchRL are imported.

``python -m pathrl.train OVERRIDES`` imports torch, TorchRL and the builders (about 2 s on a laptop
CPU) before :func:`pathrl.train.precheck` can check anything. :func:`early_error` runs first, with
only Hydra and OmegaConf: it parses the overrides, composes the config as the precheck does
(:func:`compose_train`) and checks every key's name, type and range
(:func:`pathrl.validation.check_keys`). It reports an error only where the precheck would report
the same one first, and says nothing (None) where it cannot tell: a flag other than ``-m`` (a multirun
of Hydra's basic sweeper: its first job is checked), another sweeper, a ``resume=``, an interpolation it
cannot resolve without pathrl's resolvers; the precheck then checks everything, as without it.
``benchmarks/error_latency.py`` measures the time to the error.

Examples:
    >>> early_error(["env.num_envs=0"])
    ConfigError('env.num_envs must be a positive int, got 0')
    >>> early_error(["env.num_envs=8"]) is None
    True
"""

from __future__ import annotations

import os
import sys

from pathrl.errors import ConfigError, from_hydra, one_line, show_tracebacks

__all__ = ["compose_train", "early_error", "exit_on_bad_input", "sweep_without_multirun"]


def compose_train(overrides: list[str]):
    """The config ``python -m pathrl.train OVERRIDES`` composes, with its ``hydra`` node; one-line errors."""
    from hydra import compose

    from pathrl.config import initialize

    try:
        with initialize(job_name="train"):
            return compose(config_name="config", overrides=overrides, return_hydra_config=True)
    except Exception as err:
        converted = from_hydra(err)
        if converted is None:
            raise
        raise converted from None


def sweep_without_multirun(o) -> ConfigError:
    """The error for a sweep override (``key=a,b``) without ``-m``."""
    return ConfigError(
        f"{o.input_line}: a sweep needs -m (--multirun); a list is {o.get_key_element()}=[a,b], "
        f"a string {o.get_key_element()}='a,b'"
    )


def early_error(argv: list[str]) -> ConfigError | None:
    """The first error :func:`pathrl.train.precheck` would raise for ``argv``, where it is found without
    torch; None when there is none or it cannot tell (the precheck decides)."""
    flags = [a for a in argv if a.startswith("-")]
    if flags:
        if all(f in ("-m", "--multirun") for f in flags):
            return _multirun_error([a for a in argv if not a.startswith("-")])
        return None  # --help, --cfg, -r, ...: the precheck (or Hydra)
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(argv)
    except Exception as err:
        return from_hydra(err)
    sweeps = [o for o in parsed if o.is_sweep_override()]
    if sweeps:
        return sweep_without_multirun(sweeps[0])
    err, _ = _job_error(argv)
    return err


def _multirun_error(words: list[str]) -> ConfigError | None:
    """``-m`` with Hydra's basic sweeper: the first job's error (the precheck checks the jobs in order and the
    others only after the first passed its every check, some of which need torch); another sweeper: None."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(words)
    except Exception as err:
        return from_hydra(err)
    if next((o.value() for o in parsed if o.get_key_element() == "hydra/sweeper"), "basic") != "basic":
        return None  # pathrl's Optuna sweeper: its trials are checked by the sweep
    try:
        jobs = BasicSweeper.split_arguments(parsed, None)[0]
    except Exception:
        return None
    if not jobs:
        return None
    err, checked = _job_error(list(jobs[0]))
    if err is None or not checked or len(jobs) == 1:
        return err
    return ConfigError(f"{one_line(err)} (job 0 of the multirun: {' '.join(jobs[0])})")


def _job_error(argv: list[str]) -> tuple[ConfigError | None, bool]:
    """One job's error (composition, then the keys) and whether the keys' check found it (not the composition)."""
    from omegaconf import OmegaConf, open_dict

    from pathrl.validation import SCHEMA, check_keys

    try:
        cfg = compose_train(argv)
    except ConfigError as err:
        return err, False
    except Exception:
        return None, False
    with open_dict(cfg):
        del cfg["hydra"]
    try:
        SCHEMA["resume"].check("resume", cfg.resume)
        if cfg.resume:
            return None, False  # the saved config is the run's (pathrl.checkpoint.resumed_config)
        try:
            plain = OmegaConf.to_container(cfg, resolve=True)
        except Exception:
            return None, False  # e.g. a resolver pathrl.run_dir registers: validate_cfg names the key
        check_keys(plain)
    except ConfigError as err:
        return ConfigError(one_line(err)), True
    return None, False


def exit_on_bad_input(argv: list[str]) -> None:
    """``error: ...`` in one line on stderr and exit status 2 for :func:`early_error`'s error; else return.
    ``PATHRL_TRACEBACK=1`` or ``HYDRA_FULL_ERROR=1``: return (the precheck shows the traceback)."""
    if show_tracebacks() or os.environ.get("HYDRA_FULL_ERROR", "") not in ("", "0"):
        return
    err = early_error(argv)
    if err is not None:
        print(f"error: {one_line(err)}", file=sys.stderr)
        sys.exit(2)
