"""What :mod:`pathrl.compare` measures: one :class:`MethodResult` per method, and the :class:`Comparison` of a run.

The methods (SPEC section 8), in the order of the tables: :data:`METHODS`. A method's path
length is divided by the exact optimum its path is comparable with (:attr:`Method.optimum`):
DDPG succeeds as soon as a step comes within ``goal_radius`` of the goal, so its flown length
(the last segment cut where it enters the goal disc) is divided by the optimum *to the goal
disc*; the pseudo-spectral path ends at the goal point, so its length is divided by the optimum
*to the point*; the tangent graph is that optimum.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pathrl.outcomes import Outcome

__all__ = ["MethodResult", "Method", "METHODS", "OPTIMA", "Comparison", "ratio_stats", "safe_div"]


@dataclass
class MethodResult:
    """One method from every start: per-start ``[N]`` arrays and the totals.

    Args:
        success: ``[N]`` bool: reached the goal (DDPG), solved (pseudo-spectral), a path exists (tangent graph).
        lengths: ``[N]`` path length, NaN where not successful (DDPG: flown until it enters the goal
            disc; pseudo-spectral: ``V T``; tangent graph: the optimum to the goal point).
        seconds: ``[N]`` wall time per path. cpu_seconds: ``[N]`` this process's CPU time per path.
        paths: per start, the ``[K, 2]`` positions (or waypoints) of the path.
        wall_s, cpu_s: wall and CPU time of all paths.
        outcomes, steps, headings0: DDPG only: ``[N]`` :class:`~pathrl.outcomes.Outcome` codes,
            steps and initial headings (rad), as tensors.
        lengths_to_disc: tangent graph only: ``[N]`` the optimum to the goal disc.
        seeds: refined policy only: ``[N]`` the seed of each solve (``policy``, ``tangent``; ``none``: unsolved).
        build_s: the method's one-off build time (graph, NLP), seconds.
        backend: the shipped planner only: the :mod:`pathrl.plan` backend that flew it (``c``, ``torch``, ...).
    """

    success: np.ndarray
    lengths: np.ndarray
    seconds: np.ndarray
    cpu_seconds: np.ndarray
    paths: list[np.ndarray]
    wall_s: float
    cpu_s: float
    outcomes: torch.Tensor | None = None
    steps: torch.Tensor | None = None
    headings0: torch.Tensor | None = None
    lengths_to_disc: np.ndarray | None = None
    build_s: float = 0.0
    seeds: list[str] | None = None
    backend: str | None = None

    def success_percent(self) -> float:
        """Successes, % of the starts (NaN without starts)."""
        if self.outcomes is not None:  # the mean of the outcome tensor (float32), as the tables always had it
            return 100.0 * float((self.outcomes == Outcome.SUCCESS).float().mean())
        return 100.0 * float(np.mean(self.success)) if len(self.success) else math.nan

    def failures(self) -> str:
        """``collision 3, timeout 1`` (DDPG), ``not solved 2`` (the references), or ``-``."""
        if self.outcomes is not None:
            counts = {Outcome.name(c): int((self.outcomes == c).sum()) for c in range(1, len(Outcome.NAMES))}
            return ", ".join(f"{k} {v}" for k, v in counts.items() if k != "success" and v) or "-"
        missed = int(len(self.success) - np.sum(self.success))
        return f"not solved {missed}" if missed else "-"


@dataclass(frozen=True)
class Method:
    """How a method appears in the tables and in ``compare_starts.csv``.

    Args:
        label: the tables' ``method`` column.
        prefix: its columns' prefix in ``compare_starts.csv``.
        optimum: what its lengths are divided by: ``"disc"``, ``"point"`` (the tangent graph's
            optimum to the goal disc / point) or ``"itself"`` (the tangent graph).
        timing: how its time per path is measured (the ``timing`` column).
        start_columns: its columns in ``compare_starts.csv``: of ``outcome``, ``steps``,
            ``success``, ``length``, ``ratio``, ``ms``.
        ms_digits: decimals of its ``ms`` column there.
    """

    label: str
    prefix: str
    optimum: str
    timing: str
    start_columns: tuple[str, ...]
    ms_digits: int = 3


_PS_COLUMNS = ("success", "length", "ratio", "ms")
METHODS: dict[str, Method] = {
    "ddpg_single": Method(
        "policy (DDPG or TD3), one path at a time", "ddpg_single", "disc", "median per path", ("outcome", "ms")
    ),
    "ddpg_batched": Method(
        "policy (DDPG or TD3), all starts in one batched rollout",
        "ddpg",
        "disc",
        "batch time / starts (best of 3)",
        ("outcome", "steps", "length", "ratio"),
    ),
    "planner_single": Method(
        "pathrl.plan, one path at a time: the fastest backend",
        "plan_single",
        "disc",
        "median Planner.rollout per path",
        ("outcome", "ms"),
    ),
    "planner_batched": Method(
        "pathrl.plan, all starts in one call: the fastest backend",
        "plan",
        "disc",
        "Planner.rollout of the batch / starts (best of 3)",
        ("outcome", "steps", "ratio"),
    ),
    "pseudo_spectral": Method(
        "pseudo-spectral, initial heading free", "ps", "point", "median solve (NLP built once)", _PS_COLUMNS
    ),
    "pseudo_spectral_heading": Method(
        "pseudo-spectral, initial heading = the policy's", "psh", "point", "median solve (NLP built once)", _PS_COLUMNS
    ),
    "refined_policy": Method(
        "policy refined: minimum-time solve seeded with its path, the policy's heading (refine=ocp)",
        "ref",
        "point",
        "median flight + solve (NLP built once)",
        _PS_COLUMNS + ("seed",),
    ),
    "tangent_graph": Method(
        "tangent graph (exact, no turn bound)", "tg", "itself", "median query (graph built once)", ("ms",), ms_digits=4
    ),
}
OPTIMA = {"disc": "to the goal disc", "point": "to the goal point", "itself": "itself"}


def ratio_stats(ratio: np.ndarray) -> dict:
    """Median, mean, p90, max and the share within 5 % of the finite ``ratio``s."""
    r = ratio[np.isfinite(ratio)]
    if not r.size:
        return {
            "ratio_median": math.nan,
            "ratio_mean": math.nan,
            "ratio_p90": math.nan,
            "ratio_max": math.nan,
            "within_5pct": math.nan,
        }
    return {
        "ratio_median": float(np.median(r)),
        "ratio_mean": float(r.mean()),
        "ratio_p90": float(np.percentile(r, 90)),
        "ratio_max": float(r.max()),
        "within_5pct": 100.0 * float((r <= 1.05).mean()),
    }


def safe_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a / b``, NaN where ``b <= 1e-9``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 1e-9, a / np.where(b > 1e-9, b, 1.0), math.nan)


def _median_ms(seconds: np.ndarray) -> float:
    return 1e3 * float(np.median(seconds)) if len(seconds) else math.nan


@dataclass
class Comparison:
    """Everything one comparison measured: the starts, one :class:`MethodResult` per method, the time per decision.

    ``methods`` holds the keys of :data:`METHODS` (in that order; ``tangent_graph`` is required:
    every ratio is taken against it).
    """

    run: Path
    starts: torch.Tensor
    methods: dict[str, MethodResult]
    decision: dict
    seed: int
    overrides: Sequence[str] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.methods) - set(METHODS))
        if unknown or "tangent_graph" not in self.methods:
            raise ValueError(f"methods must be among {list(METHODS)} with tangent_graph, got {unknown}")
        self.methods = {k: self.methods[k] for k in METHODS if k in self.methods}

    def optimum(self, key: str) -> np.ndarray | None:
        """``[N]`` the exact optimum ``key``'s lengths are divided by (None for the tangent graph itself)."""
        tg = self.methods["tangent_graph"]
        return {"disc": tg.lengths_to_disc, "point": tg.lengths}.get(METHODS[key].optimum)

    def ratios(self, key: str) -> np.ndarray:
        """``[N]`` ``key``'s length over its optimum (NaN where it did not succeed)."""
        res, opt = self.methods[key], self.optimum(key)
        return np.where(res.success, 1.0, math.nan) if opt is None else safe_div(res.lengths, opt)

    @property
    def rows(self) -> list[dict]:
        """One row a method (the method table, ``compare.csv``)."""
        n = len(self.starts)
        rows = []
        for key, res in self.methods.items():
            m = METHODS[key]
            rows.append(
                {
                    "key": key,
                    "method": m.label if res.backend is None else f"{m.label} (backend={res.backend})",
                    "backend": res.backend or "",
                    "starts": n,
                    "success": res.success_percent(),
                    **ratio_stats(self.ratios(key)),
                    "optimum": OPTIMA[m.optimum],
                    "ms_per_path": _median_ms(res.seconds),
                    "cpu_ms_per_path": _median_ms(res.cpu_seconds),
                    "total_s": res.wall_s,
                    "timing": m.timing,
                    "failures": res.failures(),
                }
            )
        return rows

    @property
    def summary(self) -> dict:
        """The headline numbers of this run (one value each; for the mean +/- std table)."""
        by = {r["key"]: r for r in self.rows}
        b, ps, one = by["ddpg_batched"], by["pseudo_spectral"], by["ddpg_single"]
        d = self.decision
        nan = {"ms_per_path": math.nan, "cpu_ms_per_path": math.nan}
        p1, pb = by.get("planner_single", nan), by.get("planner_batched", nan)
        planner_s = d.get("planner_s", math.nan)
        return {
            "ddpg_success": b["success"],
            "ddpg_ratio_median": b["ratio_median"],
            "ddpg_ratio_mean": b["ratio_mean"],
            "ddpg_within_5pct": b["within_5pct"],
            "ps_success": ps["success"],
            "ps_ratio_median": ps["ratio_median"],
            "ps_ratio_max": ps["ratio_max"],
            "psh_success": by.get("pseudo_spectral_heading", {}).get("success", math.nan),
            "ref_success": by.get("refined_policy", {}).get("success", math.nan),
            "ref_ratio_median": by.get("refined_policy", {}).get("ratio_median", math.nan),
            "ddpg_single_ms": one["ms_per_path"],
            "ddpg_single_cpu_ms": one["cpu_ms_per_path"],
            "ddpg_batched_ms": b["ms_per_path"],
            "ps_ms": ps["ms_per_path"],
            "ps_over_batched": ps["ms_per_path"] / b["ms_per_path"],
            "ddpg_batched_cpu_ms": b["cpu_ms_per_path"],
            "ps_cpu_ms": ps["cpu_ms_per_path"],
            "ps_over_batched_cpu": ps["cpu_ms_per_path"] / b["cpu_ms_per_path"],
            "planner_single_ms": p1["ms_per_path"],
            "planner_batched_ms": pb["ms_per_path"],
            "ps_over_planner": ps["ms_per_path"] / pb["ms_per_path"],
            "ps_over_planner_single": ps["ms_per_path"] / p1["ms_per_path"],
            "ps_over_planner_cpu": ps["cpu_ms_per_path"] / max(pb["cpu_ms_per_path"], 1e-9),
            "planner_decision_us": planner_s * 1e6,
            "replan_over_planner": d["replan_s"] / planner_s,
            "policy_decision_us": d["policy_s"] * 1e6,
            "replan_ms": d["replan_s"] * 1e3,
            "replan_over_policy": d["replan_s"] / d["policy_s"],
            "replan_over_policy_cpu": d["replan_cpu_s"] / max(d["policy_cpu_s"], 1e-9),
        }
