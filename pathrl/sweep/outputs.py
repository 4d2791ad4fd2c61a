"""A study's outputs, rewritten from its storage as trials finish.

In the study directory (``sweeps/<study_name>/`` by default):

- ``best.yaml``: the best trial's value (the study's one objective: ``area_frames_path`` by default,
  with its ``criteria``), parameters and ready-made overrides:
  ``python -m pathrl.train $(python -m pathrl.sweep best sweeps/<study>)``; with two
  objectives, the trial :func:`pathrl.sweep.objectives.pick_from_front` picks from the Pareto
  front (the rule is in the file's header; docs/sweeps.md, *Two objectives*);
- ``trials.csv``: one row per trial: number, state, a column per objective (``area_frames_path``, the
  default, followed by its criteria ``feasible_area``, ``area_cells``, ``frames``, ``median_path_ratio``
  and ``training_s``; or ``feasible_area`` and, with two, the second and ``pareto_optimal``), coverage,
  the parameters, duration, ``fail_reason``, whether it counts towards ``n_trials``, worker and run dir;
- ``optimization_history.png``, ``param_importances.png`` (from 2 complete trials on),
  ``slice.png``: Optuna's matplotlib plots (of ``feasible_area``), and with two objectives
  ``pareto_front.png``.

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

from pathrl.sweep.objectives import DEFAULT_TOLERANCE, RANK, RANK_RULE, pick_from_front, rule_text
from pathrl.sweep.studies import SWEEPER_ATTRS, best_single, fail_reason, is_counted, is_feasible, objective_names

__all__ = ["write_outputs", "write_trials_csv", "write_best_yaml", "write_plots", "best_overrides"]

log = logging.getLogger("pathrl.sweep")

PLOTS = ("optimization_history", "param_importances", "slice")
PARETO_PLOT = "pareto_front"  # two objectives
VERB = {"maximize": "maximise", "minimize": "minimise"}
# area_frames_path's criteria (user attribute ``criteria``): trials.csv's columns after the objective
CRITERIA = ("feasible_area", "area_cells", "frames", "median_path_ratio", "training_s")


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


def _constraint(trial: FrozenTrial, name: str) -> str:
    v = trial.user_attrs.get("constraints", {}).get(name)
    return "" if v is None else repr(float(v))


def _criterion(trial: FrozenTrial, name: str) -> str:
    v = trial.user_attrs.get("criteria", {}).get(name) if trial.state == TrialState.COMPLETE else None
    return "" if v is None else str(v) if isinstance(v, int) else repr(float(v))


def write_trials_csv(
    trials: list[FrozenTrial], path: Path, objectives: list[str] | None = None, front: set[int] | None = None
) -> None:
    """One row per trial; a column per objective (``objectives``, default ``[feasible_area]``) and, with
    two, ``pareto_optimal`` (1 for the trial numbers in ``front``); with ``area_frames_path``, its criteria
    (:data:`CRITERIA`, empty where a trial has none)."""
    objectives = objectives or ["feasible_area"]
    multi = len(objectives) > 1
    criteria = list(CRITERIA) if objectives == [RANK] else []
    names = sorted({k for t in trials for k in t.params})
    limits = sorted({k for t in trials for k in t.user_attrs.get("constraints", {})})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(
        [
            "number",
            "state",
            *objectives,
            *criteria,
            *(["pareto_optimal"] if multi else []),
            "coverage",
            *limits,
            *(["feasible"] if limits else []),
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
        values = t.values if t.values is not None else [None] * len(objectives)
        w.writerow(
            [
                t.number,
                t.state.name,
                *["" if v is None else repr(float(v)) for v in values],
                *[_criterion(t, n) for n in criteria],
                *([int(t.number in (front or ()))] if multi else []),
                "" if cov is None else f"{cov:.2f}",
                *[_constraint(t, n) for n in limits],
                *([("" if not t.constraints else int(is_feasible(t)))] if limits else []),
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


def write_best_yaml(
    study: optuna.Study, trials: list[FrozenTrial], path: Path, tolerance: float = DEFAULT_TOLERANCE
) -> dict | None:
    """``best.yaml``: the best trial (one objective) or the trial the rule picks from the Pareto front (two)."""
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    n_failed = sum(t.state == TrialState.FAIL for t in trials)
    if not complete:
        _atomic_write(
            path,
            f"# study {study.study_name!r}: no trial has completed yet ({len(trials)} trials, {n_failed} failed)\n",
        )
        return None
    directions = [d.name.lower() for d in study.directions]
    names = objective_names(study)
    if len(directions) == 1:
        best, feasible = best_single(study, complete)
        head = {"study_name": study.study_name, "direction": directions[0]}
        if names != ["feasible_area"]:
            head["objective"] = names[0]
        header = f"# Best trial of Optuna study {study.study_name!r} ({VERB[directions[0]]} {names[0]}).\n"
        if names == [RANK]:
            head["rule"] = RANK_RULE
            head["criteria"] = {k: best.user_attrs.get("criteria", {}).get(k) for k in CRITERIA}
            header += f"# Ranked by {RANK_RULE} (docs/sweeps.md, The default objective).\n"
        if best.constraints:
            header += (
                "# The best trial that meets the constraints (hydra.sweeper.constraints).\n"
                if feasible
                else "# NO trial meets the constraints (hydra.sweeper.constraints): this is the best of all.\n"
            )
    else:
        front = {t.number: t for t in study.best_trials}
        best = front[pick_from_front({n: t.values for n, t in front.items()}, tolerance)]
        head = {
            "study_name": study.study_name,
            "directions": directions,
            "objectives": names,
            "values": {n: float(v) for n, v in zip(names, best.values)},
            "rule": rule_text(names, tolerance),
            "pareto_tolerance": float(tolerance),
            "pareto_front": sorted(front),
        }
        header = (
            f"# Picked from the Pareto front of Optuna study {study.study_name!r} "
            f"({', '.join(f'{VERB[d]} {n}' for n, d in zip(names, directions))}):\n"
            f"# {rule_text(names, tolerance)}.\n"
            "# Trials with equal values: the lower trial number (docs/sweeps.md, Two objectives).\n"
        )
    fixed = {
        k: v
        for k, v in best.user_attrs.items()
        if k not in SWEEPER_ATTRS and k != "criteria" and not k.startswith("constraint")
    }
    doc = {
        **head,
        "value": float(best.values[0]),  # the first objective: area_frames_path, feasible_area (square units), ...
        **(
            {
                "constraints": dict(best.user_attrs.get("constraints", {})),
                "feasible": is_feasible(best),
            }
            if best.constraints
            else {}
        ),
        "coverage": _coverage(best),
        "trial": best.number,
        "params": {k: float(v) if isinstance(v, float) else v for k, v in best.params.items()},
        "overrides": best_overrides(best.params),
        "fixed": fixed,  # the overrides every trial ran with (the per-trial budget, debug=...)
        "run_dir": best.user_attrs.get("run_dir"),
        "n_trials": len(trials),
        "n_complete": len(complete),
        "n_failed": n_failed,
    }
    header += f"# Retrain it:  python -m pathrl.train $(python -m pathrl.sweep best {path.parent})\n"
    _atomic_write(path, header + yaml.safe_dump(doc, sort_keys=False))
    return doc


def write_plots(
    study: optuna.Study, out_dir: Path, trials: list[FrozenTrial], best: FrozenTrial | None = None
) -> list[str]:
    """Optuna's optimisation history, parameter importances and slice plots; the names written.

    With two objectives the first three show ``feasible_area`` and ``pareto_front.png`` is added
    (every complete trial, the Pareto-optimal ones highlighted, ``best`` circled: best.yaml's).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    logging.getLogger("matplotlib.category").setLevel(logging.WARNING)  # "Using categorical units ..." per choice
    n_complete = sum(t.state == TrialState.COMPLETE for t in trials)
    multi = len(study.directions) > 1
    first = objective_names(study)[0]
    kw = {"target": lambda t: t.values[0], "target_name": first} if multi else {"target_name": first}
    written = []
    for name in (*PLOTS, PARETO_PLOT) if multi else PLOTS:
        if n_complete < (2 if name == "param_importances" else 1):
            continue  # nothing to draw yet (importances need two complete trials)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                plt.close("all")
                ax = getattr(ovm, f"plot_{name}")(study, **({} if name == PARETO_PLOT else kw))
                if name == PARETO_PLOT and best is not None:
                    ax.scatter(*best.values[:2], s=200, facecolors="none", edgecolors="black", zorder=5)
                    ax.annotate(f" best.yaml: trial {best.number}", best.values[:2], fontsize=8, zorder=5)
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


def write_outputs(
    study: optuna.Study, out_dir: str | Path, plots: bool = True, tolerance: float = DEFAULT_TOLERANCE
) -> dict | None:
    """Rewrite ``best.yaml``, ``trials.csv`` and (``plots``) the PNGs in ``out_dir``; return best.yaml's content.

    ``tolerance``: ``hydra.sweeper.pareto_tolerance``, the rule's of a two-objective study.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    trials = study.get_trials(deepcopy=False)
    front = {t.number for t in study.best_trials} if len(study.directions) > 1 else None
    write_trials_csv(trials, out_dir / "trials.csv", objective_names(study), front)
    best = write_best_yaml(study, trials, out_dir / "best.yaml", tolerance)
    if plots:
        picked = None if best is None else next(t for t in trials if t.number == best["trial"])
        write_plots(study, out_dir, trials, picked if len(study.directions) > 1 else None)
    return best
