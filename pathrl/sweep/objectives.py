"""What a trial reports: one objective (the default :data:`RANK`, ``area_frames_path``) or two, and the rule
that picks ``best.yaml`` from a two-objective study's Pareto front (docs/sweeps.md, *Two objectives*).

The task (``pathrl.train``) returns ``feasible_area``; every other objective is read from the
trial's run directory after the task has returned (or, for an interrupted trial, when its
sweep closes it), so ``pathrl.train`` knows nothing of it:

- ``area_frames_path`` (maximise; the default, docs/sweeps.md *The default objective*): the trials
  ranked by feasible-set area first, then by training frames, then by median path ratio, as one number
  that Optuna's single-objective samplers take (:func:`rank_value`; its criteria: :func:`rank_criteria`):
  ``cells - (min(frames, FRAMES_CAP) + path_term(ratio)) / (FRAMES_CAP + 1)``, ``cells`` the feasible
  grid starts (``feasible_area`` in units of one start's share of the free start area), so that one
  start more outranks any speed and straightness; among equal areas the fewer frames win, and among
  equal frames the shorter median path (no successful path: the worst path term, not a failure);
- ``training_s`` (minimise): the last row of ``metrics/scalars/time/elapsed_s.csv``
  (``frame,value``): the training time at the last periodic evaluation (docs/metrics.md);
- ``training_frames`` (minimise): that row's frame, where the training ended (its last periodic
  evaluation: where the stop rule, the stage budgets or ``training.max_minutes`` ended it);
- ``time_to_coverage`` (minimise; alone, ``hydra.sweeper.direction=minimize
  hydra.sweeper.objectives=[time_to_coverage]``): ``training_s`` when the run's final-grid coverage
  (``feasible_set.json``) is at least :data:`COVERAGE_TARGET` (99.5 %); a run that ends below it is
  penalised with ``2 * budget + (99.5 - coverage)`` seconds, ``budget`` the larger of its
  ``training.max_minutes`` and its own ``training_s``, so that every miss ranks behind every hit and
  a nearer miss ahead of a farther one;
- ``median_path_ratio`` (minimise): the median, over the starts the run's policy flies to the
  goal, of the flown length over the exact shortest length (:func:`pathrl.plan.plan` from the
  201 starts of :func:`pathrl.compare.random_starts` with ``n=200, seed=0``, the defaults of
  ``python -m pathrl.compare``). It needs the finished run (``policy.pt2``); under a second
  once the planner is imported (docs/sweeps.md, *Two objectives*);
- ``median_path_ratio_all`` (minimise): the same median over *all* 201 starts, a start the policy
  does not reach counting as an infinitely long path: a policy that reaches only easy starts
  cannot look straight (the speed study's constraint); unavailable when more than half fail.

A study with a single objective may name any one of them (``area_frames_path`` by default,
``time_to_coverage`` for the speed study, ``conf/search/speed.yaml``); a study with two has
``feasible_area`` first and not ``area_frames_path``. Any of them can
also be a *constraint* (``hydra.sweeper.constraints: {median_path_ratio: 1.02}``: at most that
value), given to Optuna with ``Trial.set_constraint`` (:func:`resolve_constraints`).

An objective that cannot be read (a missing file, no successful start) raises
:class:`ObjectiveUnavailable` with a one-line reason: the trial is failed with it.

This module imports neither Optuna nor torch at import time.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from pathrl.errors import ConfigError

__all__ = [
    "OBJECTIVES",
    "FIRST",
    "RANK",
    "FRAMES_CAP",
    "PATH_WORST",
    "rank_value",
    "rank_criteria",
    "RANK_RULE",
    "criteria_text",
    "path_term",
    "shown",
    "DEFAULT_TOLERANCE",
    "ObjectiveUnavailable",
    "COVERAGE_TARGET",
    "resolve",
    "resolve_constraints",
    "constraint_values",
    "read",
    "read_all",
    "pick_from_front",
    "rule_text",
]

FIRST = "feasible_area"  # what the task returns, the first objective of every two-objective study
RANK = "area_frames_path"  # the default objective (conf/hydra/sweeper/optuna.yaml): area, then frames, then path
# each objective's direction: the only one a study may give it (the rule below relies on it)
OBJECTIVES = {
    "feasible_area": "maximize",
    RANK: "maximize",
    "training_s": "minimize",
    "training_frames": "minimize",
    "time_to_coverage": "minimize",
    "median_path_ratio": "minimize",
    "median_path_ratio_all": "minimize",
}
COVERAGE_TARGET = 99.5  # time_to_coverage: the final-grid coverage (percent) the time is measured to
UNREADABLE = 1.0e6  # a constraint that cannot be read (no successful path): a violation this large
DIRECTIONS = ("maximize", "minimize")
DEFAULT_TOLERANCE = 0.1
# the starts of median_path_ratio: pathrl.compare's defaults
RATIO_STARTS, RATIO_SEED = 200, 0
# area_frames_path's scale: frames up to FRAMES_CAP are told apart (more tie at it), and the path term
# below 1 - 2**-12 (a median ratio of 4096 and more, or no path at all, ties there)
FRAMES_CAP = 2**23 - 1
PATH_WORST = 1.0 - 2.0**-12


class ObjectiveUnavailable(Exception):
    """An objective could not be read from a run directory; the message is the one-line reason."""


# ----------------------------------------------------------------------------- the keys
def _names(key: str, value: Any) -> list:
    if value is None:
        return []
    if isinstance(value, str) or not isinstance(value, Iterable):
        raise ConfigError(f"{key} must be a list, e.g. [maximize, minimize], got {value!r}")
    return list(value)


def resolve(
    direction: Any, directions: Any, objectives: Any, tolerance: Any, given: Iterable[str] = ()
) -> tuple[list[str], list[str], float]:
    """``(directions, objective names, tolerance)`` from the sweeper's keys, or a one-line :class:`ConfigError`.

    One objective: ``direction`` (``maximize`` or ``minimize``) and ``objectives`` null or
    ``[feasible_area]``. Two: ``directions: [maximize, minimize]`` and ``objectives:
    [feasible_area, training_s | median_path_ratio]``, each with its objective's direction;
    ``direction`` must then not be given too (``given``: the keys set on the command line) nor
    differ from its default ``maximize``. ``tolerance`` (``pareto_tolerance``) is a number >= 0.
    """
    given = set(given)
    names = _names("hydra.sweeper.objectives", objectives)
    for i, name in enumerate(names):
        if name not in OBJECTIVES:
            raise ConfigError(f"hydra.sweeper.objectives[{i}] must be one of {', '.join(OBJECTIVES)}, got {name!r}")
    if len(names) > 1 and RANK in names:
        raise ConfigError(
            f"hydra.sweeper.objectives={names}: {RANK} is a study's one objective (it ranks by {FIRST} first); "
            f"two objectives are {FIRST} and one of training_s, training_frames, median_path_ratio"
        )
    if len(names) > 1 and names[0] != FIRST:
        raise ConfigError(f"hydra.sweeper.objectives[0] must be {FIRST} (what the task returns), got {names[0]!r}")
    if len(set(names)) != len(names):
        raise ConfigError(f"hydra.sweeper.objectives names an objective twice: {names}")
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not tolerance >= 0:
        raise ConfigError(f"hydra.sweeper.pareto_tolerance must be a number >= 0, got {tolerance!r}")

    if directions is None:
        if isinstance(direction, str) and direction in DIRECTIONS:
            if len(names) > 1:
                raise ConfigError(
                    f"hydra.sweeper.objectives has {len(names)} names for one hydra.sweeper.direction: "
                    f"two objectives take hydra.sweeper.directions=[maximize,minimize]"
                )
            name = names[0] if names else FIRST
            if direction != OBJECTIVES[name]:
                raise ConfigError(
                    f"hydra.sweeper.direction must be {OBJECTIVES[name]} for {name}, got {direction!r}"
                    + ("" if names else " (the task returns feasible_area; name another objective in objectives)")
                )
            return [direction], [name], float(tolerance)
        if isinstance(direction, str) or direction is None:
            raise ConfigError(f"hydra.sweeper.direction must be maximize or minimize, got {direction!r}")
        raise ConfigError(
            f"hydra.sweeper.direction must be one direction, got {list(direction)!r}: two objectives take "
            f"hydra.sweeper.directions with hydra.sweeper.objectives"
        )

    if direction is not None and ("hydra.sweeper.direction" in given or direction != OBJECTIVES[FIRST]):
        raise ConfigError(
            f"hydra.sweeper.direction ({direction!r}) and hydra.sweeper.directions are both set: "
            f"give one (directions for two objectives)"
        )
    dirs = _names("hydra.sweeper.directions", directions)
    for i, d in enumerate(dirs):
        if d not in DIRECTIONS:
            raise ConfigError(f"hydra.sweeper.directions[{i}] must be maximize or minimize, got {d!r}")
    if len(dirs) != 2:
        raise ConfigError(
            f"hydra.sweeper.directions must list two directions ({FIRST}'s and the second objective's), "
            f"got {len(dirs)}: {dirs}"
        )
    if len(names) != 2:
        raise ConfigError(
            f"hydra.sweeper.objectives must name the two objectives of hydra.sweeper.directions, "
            f"e.g. [{FIRST}, training_s], got {names or None}"
        )
    for i, (d, name) in enumerate(zip(dirs, names)):
        if d != OBJECTIVES[name]:
            raise ConfigError(f"hydra.sweeper.directions[{i}] must be {OBJECTIVES[name]} for {name}, got {d!r}")
    return dirs, names, float(tolerance)


# ----------------------------------------------------------------------------- reading a run directory
def _feasible_set(run_dir: Path, key: str) -> float:
    """``feasible_set.json``'s ``key`` (``feasible_area``, ``coverage``)."""
    path = run_dir / "feasible_set.json"
    try:
        return float(json.loads(path.read_text())[key])
    except FileNotFoundError:
        raise ObjectiveUnavailable(f"{path}: no such file") from None
    except (OSError, ValueError, KeyError, TypeError) as err:  # half written, not a result
        raise ObjectiveUnavailable(f"{path}: no {key} ({type(err).__name__})") from None


def _feasible_area(run_dir: Path) -> float:
    return _feasible_set(run_dir, "feasible_area")


def _last_elapsed(run_dir: Path) -> tuple[int, float]:
    """``(frame, seconds)``: the last row of ``metrics/scalars/time/elapsed_s.csv`` (the last periodic evaluation)."""
    path = run_dir / "metrics" / "scalars" / "time" / "elapsed_s.csv"
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    except FileNotFoundError:
        raise ObjectiveUnavailable(f"{path}: no such file") from None
    except OSError as err:
        raise ObjectiveUnavailable(f"{path}: {type(err).__name__}: {err}") from None
    try:
        frame, value = lines[-1].split(",")[:2]
        return int(float(frame)), float(value)
    except (IndexError, ValueError, OverflowError):
        raise ObjectiveUnavailable(f"{path}: no row frame,value") from None


def _training_s(run_dir: Path) -> float:
    return _last_elapsed(run_dir)[1]


def _training_frames(run_dir: Path) -> float:
    return float(_last_elapsed(run_dir)[0])


def _budget_s(run_dir: Path) -> float:
    """The run's ``training.max_minutes`` in seconds (0 when null or unreadable)."""
    import yaml

    try:
        cfg = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())
        minutes = cfg["training"]["max_minutes"]
        return 60.0 * float(minutes) if minutes is not None else 0.0
    except (OSError, ValueError, KeyError, TypeError, yaml.YAMLError):
        return 0.0


def _time_to_coverage(run_dir: Path) -> float:
    coverage, seconds = _feasible_set(run_dir, "coverage"), _training_s(run_dir)
    if coverage >= COVERAGE_TARGET:
        return seconds
    return 2.0 * max(seconds, _budget_s(run_dir)) + (COVERAGE_TARGET - coverage)


def _median_path_ratio(run_dir: Path, all_starts: bool = False) -> float:
    import numpy as np

    from pathrl.compare.starts import random_starts
    from pathrl.plan import Planner

    try:
        planner = Planner.from_run(run_dir)
        starts = random_starts(planner.scenario, RATIO_STARTS, seed=RATIO_SEED)
        result = planner(starts)
    except Exception as err:  # not a finished run (ConfigError), an unreadable policy: this trial's, not the sweep's
        msg = (str(err).strip().splitlines() or [""])[0]
        raise ObjectiveUnavailable(msg if isinstance(err, ConfigError) else f"{type(err).__name__}: {msg}") from None
    ratios = [float(r) for r, o in zip(result.ratio, result.outcomes) if o == "success" and math.isfinite(r)]
    if not ratios:
        raise ObjectiveUnavailable(
            f"no successful path from the {len(starts)} starts (pathrl.compare.random_starts, "
            f"n={RATIO_STARTS}, seed={RATIO_SEED}): the median is undefined"
        )
    if all_starts:  # a start the policy does not reach: an infinitely long path
        ratios += [math.inf] * (len(starts) - len(ratios))
        value = float(np.median(ratios))
        if not math.isfinite(value):
            raise ObjectiveUnavailable(
                f"{sum(1 for r in ratios if r == math.inf)} of the {len(starts)} starts are not reached: "
                "the median over all starts is infinite"
            )
        return value
    return float(np.median(ratios))


def _median_path_ratio_all(run_dir: Path) -> float:
    return _median_path_ratio(run_dir, all_starts=True)


# ----------------------------------------------------------------------------- area_frames_path
RANK_RULE = "the most feasible grid starts, then the fewest training frames, then the shortest median path"


def path_term(ratio: float | None) -> float:
    """``area_frames_path``'s path term in ``[0, PATH_WORST]``: ``1 - 1 / ratio`` (0 at the exact optimum,
    growing with the median path ratio), :data:`PATH_WORST` when there is no ratio (no successful path)."""
    if ratio is None or not math.isfinite(ratio):
        return PATH_WORST
    return min(max(0.0, 1.0 - 1.0 / ratio), PATH_WORST) if ratio > 0 else PATH_WORST


def rank_value(cells: int, frames: int, ratio: float | None) -> float:
    """``area_frames_path``: ``cells - (min(frames, FRAMES_CAP) + path_term(ratio)) / (FRAMES_CAP + 1)``.

    ``cells`` (the feasible grid starts) is the integer part's ceiling; the subtracted term is in
    ``[0, 1)``: it cannot undo one start. Within it the frames are the integer part and the path term
    the fraction, so at equal ``cells`` fewer frames win, and at equal frames the shorter median path.
    The map is monotone in floating point (equal inputs may round to one value, never to a reversed
    order): frames are told apart up to :data:`FRAMES_CAP`, and path terms to about ``1e-5`` on a
    grid of 10,000 starts.

    >>> rank_value(100, 0, 1.0)
    100.0
    >>> rank_value(100, 2**22, 1.0)  # half the cap: half a start
    99.5
    >>> rank_value(101, 2**23 - 1, None) > rank_value(100, 0, 1.0)  # one start more beats any speed
    True
    >>> rank_value(100, 4096, 1.2) > rank_value(100, 8192, 1.0)  # fewer frames beat a shorter path
    True
    >>> rank_value(100, 4096, 1.01) > rank_value(100, 4096, 1.02)  # equal frames: the shorter path
    True
    """
    frames = min(max(int(frames), 0), FRAMES_CAP)
    return float(cells) - (frames + path_term(ratio)) / (FRAMES_CAP + 1)


def _cells(run_dir: Path) -> tuple[int, int, float, float]:
    """``(feasible starts, starts, free_area, feasible_area)`` of ``feasible_set.json``."""
    path = run_dir / "feasible_set.json"
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ObjectiveUnavailable(f"{path}: no such file") from None
    except (OSError, ValueError) as err:  # half written, not a result
        raise ObjectiveUnavailable(f"{path}: not a result ({type(err).__name__})") from None
    try:
        starts = int(doc["grid"]["starts"]) if "starts" in doc.get("grid", {}) else len(doc["outcomes"])
        counts = doc.get("counts") or {}
        cells = int(counts["success"]) if "success" in counts else round(float(doc["coverage"]) / 100.0 * starts)
        return cells, starts, float(doc["free_area"]), float(doc["feasible_area"])
    except (KeyError, ValueError, TypeError, AttributeError) as err:
        raise ObjectiveUnavailable(f"{path}: no grid starts and counts ({type(err).__name__}: {err})") from None


def rank_criteria(run_dir: str | Path) -> dict:
    """``area_frames_path`` and its criteria from a finished run directory, for trials.csv, best.yaml and the log:

    ``feasible_area`` (square units), ``area_cells`` (feasible grid starts, the area in units of
    ``cell_area``, one start's share of the free start area: ``free_area / starts``), ``starts``,
    ``frames`` (:func:`_training_frames`), ``median_path_ratio`` (None with ``path_reason`` when it
    cannot be measured: no successful path, no ``policy.pt2``; the path term is then its worst),
    ``training_s`` (shown only, not ranked) and ``area_frames_path`` itself (:func:`rank_value`).
    :class:`ObjectiveUnavailable` when the area or the frames cannot be read.
    """
    run_dir = Path(run_dir)
    cells, starts, free_area, area = _cells(run_dir)
    frames, seconds = _last_elapsed(run_dir)
    try:
        ratio, why = _median_path_ratio(run_dir), ""
    except ObjectiveUnavailable as err:
        ratio, why = None, str(err)
    out = {
        RANK: rank_value(cells, frames, ratio),
        "feasible_area": area,
        "area_cells": cells,
        "starts": starts,
        "cell_area": free_area / starts if starts else 0.0,
        "frames": frames,
        "median_path_ratio": ratio,
        "training_s": seconds,
    }
    if why:
        out["path_reason"] = why[:300]
    return out


def shown(name: str, value: float | None) -> str:
    """An objective's value as the log and the summary write it."""
    if value is None:
        return "none"
    if name in (FIRST, "training_frames"):
        return f"{value:,.0f}"
    if name == RANK:  # every digit: trials apart by their paths alone differ in the 11th
        return repr(float(value))
    return f"{value:.4g}"


def criteria_text(crit: dict) -> str:
    """``area_frames_path``'s criteria in words, e.g. ``feasible_area 819,044 (8,412 of 8,412 starts), frames
    245,760, median_path_ratio 1.01234, training_s 31.2``."""
    ratio = crit.get("median_path_ratio")
    path = f"{ratio:.6g}" if ratio is not None else f"none ({crit.get('path_reason', 'not measured')})"
    return (
        f"feasible_area {crit['feasible_area']:,.0f} ({crit['area_cells']:,} of {crit['starts']:,} starts), "
        f"frames {crit['frames']:,}, median_path_ratio {path}, training_s {crit['training_s']:.4g}"
    )


READERS = {
    "feasible_area": _feasible_area,
    RANK: lambda run_dir: rank_criteria(run_dir)[RANK],
    "training_s": _training_s,
    "training_frames": _training_frames,
    "time_to_coverage": _time_to_coverage,
    "median_path_ratio": _median_path_ratio,
    "median_path_ratio_all": _median_path_ratio_all,
}


def resolve_constraints(value: Any) -> dict[str, float]:
    """``hydra.sweeper.constraints`` (``{objective: upper limit}``, or null), checked: a one-line ConfigError."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(
            f"hydra.sweeper.constraints must be a mapping, e.g. {{median_path_ratio: 1.02}}, got {value!r}"
        )
    out = {}
    for name, limit in value.items():
        if name not in READERS:
            raise ConfigError(f"hydra.sweeper.constraints.{name}: not an objective ({', '.join(READERS)})")
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not math.isfinite(limit):
            raise ConfigError(
                f"hydra.sweeper.constraints.{name} must be a finite number (an upper limit), got {limit!r}"
            )
        out[str(name)] = float(limit)
    return out


def constraint_values(
    constraints: dict[str, float], run_dir: str | Path | None, known: dict | None = None
) -> dict[str, tuple[float | None, float, str]]:
    """``{name: (value, violation, reason)}`` for a finished trial: ``violation`` is ``value - limit``
    (feasible at or below 0, as Optuna's ``Trial.set_constraint`` reads it); a value that cannot be read
    is ``None`` with violation :data:`UNREADABLE` and the reason."""
    known = known or {}
    out = {}
    for name, limit in constraints.items():
        try:
            value = float(known[name]) if name in known else read(name, run_dir or "")
        except ObjectiveUnavailable as err:
            out[name] = (None, UNREADABLE, str(err))
            continue
        out[name] = (value, value - limit, "")
    return out


def read(name: str, run_dir: str | Path) -> float:
    """Objective ``name`` of the run ``run_dir``, a finite number, else :class:`ObjectiveUnavailable`."""
    if name not in READERS:
        raise ObjectiveUnavailable(f"not an objective pathrl reads ({', '.join(READERS)})")
    value = READERS[name](Path(run_dir))
    if not math.isfinite(value):
        raise ObjectiveUnavailable(f"it is {value}")
    return value


def read_all(
    names: Sequence[str], run_dir: str | Path | None, known: dict | None = None, details: dict | None = None
) -> list[float]:
    """The values of ``names`` for the run ``run_dir`` (``known``: values already at hand, e.g. what the task
    returned); :class:`ObjectiveUnavailable` ``"<name>: <reason>"`` at the first that cannot be read.
    ``details``: where ``area_frames_path`` puts its criteria (:func:`rank_criteria`) under ``"criteria"``."""
    known = known or {}
    values = []
    for name in names:
        if name in known:
            values.append(float(known[name]))
            continue
        if not run_dir:
            raise ObjectiveUnavailable(f"{name}: the trial has no run_dir")
        try:
            if name == RANK:
                crit = rank_criteria(run_dir)
                if details is not None:
                    details["criteria"] = crit
                values.append(crit[RANK])
            else:
                values.append(read(name, run_dir))
        except ObjectiveUnavailable as err:
            raise ObjectiveUnavailable(f"{name}: {err}") from None
    return values


# ----------------------------------------------------------------------------- the rule of best.yaml
def pick_from_front(front: dict[Any, Sequence[float]], tolerance: float = DEFAULT_TOLERANCE):
    """The key of ``best.yaml``'s trial among the Pareto-optimal trials ``front`` (``key: (feasible_area, second)``).

    The second objective is minimised: with ``b`` its smallest value on the front, the trials
    whose second objective is at most ``b + tolerance * |b|`` are kept, and the one with the
    largest ``feasible_area`` is picked; of trials with the same values, the smaller key (trial
    number). (Two Pareto-optimal trials with the same area have the same second objective: the
    one with the smaller would dominate the other.) ``tolerance=0``: the front's best second
    objective; a large one: the largest area.
    """
    if not front:
        raise ValueError("an empty Pareto front")
    b = min(v[1] for v in front.values())
    limit = b + tolerance * abs(b)
    kept = [k for k, v in front.items() if v[1] <= limit]
    return min(kept, key=lambda k: (-front[k][0], front[k][1], k))


def rule_text(names: Sequence[str], tolerance: float) -> str:
    """The rule of :func:`pick_from_front` in words, for best.yaml's header."""
    return (
        f"among the Pareto-optimal trials, the largest {names[0]} whose {names[1]} is at most "
        f"{100 * tolerance:g}% above the front's smallest {names[1]} (hydra.sweeper.pareto_tolerance: {tolerance:g})"
    )
