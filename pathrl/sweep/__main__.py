"""Helpers around a sweep's study; they take the sweep command's own overrides.

    python -m pathrl.sweep create [OVERRIDES]   # create the study before several workers start
    python -m pathrl.sweep report [OVERRIDES]   # rewrite best.yaml, trials.csv and the plots; print a summary
    python -m pathrl.sweep best STUDY_DIR       # the best trial's overrides, for $(...) on a command line

``OVERRIDES`` are those of ``python -m pathrl.train -m hydra/sweeper=optuna OVERRIDES``
(``-m`` and ``hydra/sweeper=optuna`` may be left out), so that the study name and the
storage are the sweep's: e.g. ``debug=smoke`` or
``hydra.sweeper.storage=postgresql+psycopg2://user@host/db``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pathrl.errors import ConfigError, one_line_errors


def compose_sweep_config(overrides: list[str]):
    """The sweep's composed config (hydra node included), as ``python -m pathrl.train -m`` builds it.

    Nothing of :mod:`pathrl.train` is imported: ``hydra.run.dir`` (its ``pathrl_run_dir``
    resolver) is left unresolved; the study name, directory and storage do not need it.
    """
    from hydra import compose

    from pathrl.config import initialize
    from pathrl.errors import from_hydra

    overrides = [o for o in overrides if o not in ("-m", "--multirun", "hydra/sweeper=optuna")]
    try:
        with initialize(job_name="train"):
            return compose("config", overrides=["hydra/sweeper=optuna", *overrides], return_hydra_config=True)
    except Exception as err:  # Hydra's several-line composition errors: one line naming the key
        converted = from_hydra(err)
        if converted is None:
            raise
        raise converted from None


def _impl(overrides: list[str]):
    from pathrl.sweep._impl import SweeperImpl

    cfg = compose_sweep_config(overrides)
    return cfg, SweeperImpl.from_config(cfg)


def create(overrides: list[str]) -> None:
    """Create the storage's tables and the study, and enqueue ``hydra.sweeper.enqueue``."""
    from omegaconf import open_dict

    from pathrl.sweep.studies import safe_url
    from pathrl.validation import validate_cfg

    cfg, impl = _impl(overrides)
    task = cfg.copy()
    with open_dict(task):
        del task["hydra"]
    validate_cfg(task)  # the trials' config: a bad key or value would fail every trial (before the study is made)
    space, _, _ = impl.search_space(list(cfg.hydra.overrides.task))
    _, study, _ = impl.open_study(space)
    n = len(study.get_trials(deepcopy=False))
    print(
        f"study {impl.study_name!r} in {safe_url(impl.storage)}: {n} trials stored, {impl.n_trials} asked for in total"
    )


def report(overrides: list[str]) -> None:
    """Rewrite the study's outputs from its storage (in its study directory on this machine)."""
    import optuna

    from pathrl.sweep import studies
    from pathrl.sweep.outputs import write_outputs

    _, impl = _impl(overrides)
    if impl.storage.startswith("sqlite:///") and not Path(impl.storage[len("sqlite:///") :]).is_file():
        raise ConfigError(f"no study {impl.study_name!r}: {impl.storage[len('sqlite:///') :]} does not exist")
    storage = studies.make_storage(impl.storage, heartbeat_interval=None)
    try:
        study = optuna.load_study(study_name=impl.study_name, storage=storage)
    except KeyError:
        raise ConfigError(f"no study {impl.study_name!r} in {studies.safe_url(impl.storage)}") from None
    write_outputs(study, impl.study_dir, plots=impl.plots, tolerance=impl.tolerance)
    print(f"{impl.study_dir}: {studies.summary(study, impl.tolerance)}")


def best(path: str) -> None:
    """Print the best trial's overrides from ``<study dir>/best.yaml`` (or that file)."""
    import yaml

    p = Path(path)
    p = p / "best.yaml" if p.is_dir() else p
    if not p.is_file():
        raise ConfigError(f"{p}: no such file (a study directory holds best.yaml)")
    doc = yaml.safe_load(p.read_text())
    if not isinstance(doc, dict) or not doc.get("overrides"):
        raise ConfigError(f"{p}: no trial has completed yet")
    print(" ".join(doc["overrides"]))


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one-line :class:`ConfigError` (``error: pathrl.sweep: ...``, exit status 2)."""

    def error(self, message: str):
        raise ConfigError(f"pathrl.sweep: {message} (python -m pathrl.sweep --help)")


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    parser = _Parser(
        prog="python -m pathrl.sweep",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, fn in (("create", create), ("report", report)):
        p = sub.add_parser(name, help=fn.__doc__.splitlines()[0])
        p.add_argument("overrides", nargs="*", help="the sweep command's overrides")
    p = sub.add_parser("best", help=best.__doc__.splitlines()[0])
    p.add_argument("path", help="a study directory (sweeps/<study_name>) or its best.yaml")
    argv = [a for a in (sys.argv[1:] if argv is None else argv) if a not in ("-m", "--multirun")]
    args = parser.parse_args(argv)
    if args.command == "best":
        best(args.path)
    else:
        {"create": create, "report": report}[args.command](args.overrides)


if __name__ == "__main__":
    sys.exit(main())
