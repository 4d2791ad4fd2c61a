"""A study's outputs, rewritten from its storage as trials finish.

In the study directory (``sweeps/<study_name>/`` by default):

- ``best.yaml``: the best trial's value (``feasible_area``), parameters and ready-made
  overrides: ``python -m pathrl.train $(python -m pathrl.sweep best sweeps/<study>)``;
- ``trials.csv``: one row per trial: number, state, value, coverage, the parameters,
  duration, ``fail_reason``, whether it counts towards ``n_trials``, worker and run dir;
- ``optimization_history.png``, ``param_importances.png`` (from 2 complete trials on),
  ``slice.png``: Optuna's matplotlib plots.

Every file is written to a temporary name and renamed, so a reader (or a second worker
writing the same files) never sees half a file.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
import warnings
from pathlib import Path

import optuna
import yaml
from optuna.trial import FrozenTrial, TrialState

from pathrl.sweep.studies import SWEEPER_ATTRS, fail_reason, is_counted

__all__ = ["write_outputs", "write_trials_csv", "write_best_yaml", "write_plots", "best_overrides"]

log = logging.getLogger("pathrl.sweep")

PLOTS = ("optimization_history", "param_importances", "slice")


def _atomic_write(path: Path, data: bytes | str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    tmp.replace(path)


def _display_dir(run_dir: str, out_dir: Path) -> str:
    try:
        return str(Path(run_dir).relative_to(out_dir.absolute()))
    except ValueError:
        return run_dir


def _coverage(trial: FrozenTrial) -> float | None:
    """The trial's coverage (percent) from its ``feasible_set.json``, when that is on this machine."""
    run_dir = trial.user_attrs.get("run_dir")
    if not run_dir or trial.state != TrialState.COMPLETE:
        return None
    try:
        return float(json.loads((Path(run_dir) / "feasible_set.json").read_text())["coverage"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_trials_csv(trials: list[FrozenTrial], path: Path) -> None:
    names = sorted({k for t in trials for k in t.params})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(
        [
            "number",
            "state",
            "feasible_area",
            "coverage",
            *names,
            "duration_s",
            "datetime_start",
            "datetime_complete",
            "fail_reason",
            "counted",
            "worker_host",
            "worker_pid",
            "run_dir",
        ]
    )
    for t in trials:
        cov = _coverage(t)
        dur = t.duration.total_seconds() if t.duration is not None else None
        w.writerow(
            [
                t.number,
                t.state.name,
                "" if t.value is None else repr(float(t.value)),
                "" if cov is None else f"{cov:.2f}",
                *[repr(t.params[n]) if n in t.params else "" for n in names],
                "" if dur is None else f"{dur:.1f}",
                t.datetime_start.isoformat(timespec="seconds") if t.datetime_start else "",
                t.datetime_complete.isoformat(timespec="seconds") if t.datetime_complete else "",
                fail_reason(t),
                int(is_counted(t)),
                t.user_attrs.get("worker_host", ""),
                t.user_attrs.get("worker_pid", ""),
                _display_dir(t.user_attrs.get("run_dir", ""), path.parent),
            ]
        )
    _atomic_write(path, buf.getvalue())


def best_overrides(params: dict) -> list[str]:
    """``["reward.w1=1234.5", ...]``: Hydra overrides that rerun a trial's parameters."""
    return [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items()]


def write_best_yaml(study: optuna.Study, trials: list[FrozenTrial], path: Path) -> dict | None:
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    n_failed = sum(t.state == TrialState.FAIL for t in trials)
    if not complete:
        _atomic_write(
            path,
            f"# study {study.study_name!r}: no trial has completed yet ({len(trials)} trials, {n_failed} failed)\n",
        )
        return None
    best = study.best_trial
    fixed = {k: v for k, v in best.user_attrs.items() if k not in SWEEPER_ATTRS}
    doc = {
        "study_name": study.study_name,
        "direction": study.direction.name.lower(),
        "value": float(best.value),  # feasible_area, square units
        "coverage": _coverage(best),
        "trial": best.number,
        "params": {k: float(v) if isinstance(v, (int, float)) else v for k, v in best.params.items()},
        "overrides": best_overrides(best.params),
        "fixed": fixed,  # the overrides every trial ran with (the per-trial budget, debug=...)
        "run_dir": best.user_attrs.get("run_dir"),
        "n_trials": len(trials),
        "n_complete": len(complete),
        "n_failed": n_failed,
    }
    header = (
        f"# Best trial of Optuna study {study.study_name!r} (maximise feasible_area).\n"
        f"# Retrain it:  python -m pathrl.train $(python -m pathrl.sweep best {path.parent})\n"
    )
    _atomic_write(path, header + yaml.safe_dump(doc, sort_keys=False))
    return doc


def write_plots(study: optuna.Study, out_dir: Path, trials: list[FrozenTrial]) -> list[str]:
    """Optuna's optimisation history, parameter importances and slice plots; the names written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    n_complete = sum(t.state == TrialState.COMPLETE for t in trials)
    written = []
    for name in PLOTS:
        if n_complete < (2 if name == "param_importances" else 1):
            continue  # nothing to draw yet (importances need two complete trials)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                plt.close("all")
                ax = getattr(ovm, f"plot_{name}")(study)
                fig = (ax.flat[0] if hasattr(ax, "flat") else ax).figure
                fig.set_size_inches(max(6.4, fig.get_size_inches()[0]), 4.8)
                fig.tight_layout()
                buf = io.BytesIO()
                fig.savefig(buf, format="png", dpi=100)
            _atomic_write(out_dir / f"{name}.png", buf.getvalue())
            written.append(name)
        except Exception as err:  # e.g. importances of constant values
            log.info(f"plot {name}: not drawn ({type(err).__name__}: {err})")
        finally:
            plt.close("all")
    return written


def write_outputs(study: optuna.Study, out_dir: str | Path, plots: bool = True) -> dict | None:
    """Rewrite ``best.yaml``, ``trials.csv`` and (``plots``) the PNGs in ``out_dir``; return best.yaml's content."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    trials = study.get_trials(deepcopy=False)
    write_trials_csv(trials, out_dir / "trials.csv")
    best = write_best_yaml(study, trials, out_dir / "best.yaml")
    if plots:
        write_plots(study, out_dir, trials)
    return best
