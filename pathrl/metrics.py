"""Path metrics (SPEC section 8): the length flown to the goal disc, the exact optimum, their ratio.

Used by the planner (:mod:`pathrl.plan`: each planned path's ratio) and the feasible set
(:class:`pathrl.feasible_set.GridPathRatio`: the periodic evaluations' ``eval/path_ratio``). Plain numpy on
arrays, no torch call but for the starts' conversion.

Examples:
    >>> import numpy as np
    >>> paths = np.array([[[0.0, 0.0]], [[10.0, 0.0]], [[20.0, 0.0]]])  # [T + 1, N, 2]: one path, two steps
    >>> lengths_to_goal_disc(paths, np.array([2]), np.array([Outcome.SUCCESS]), (35.0, 0.0), 20.0).tolist()
    [15.0]
    >>> path_ratios(np.array([15.0, np.nan]), np.array([10.0, 5.0]), np.array([Outcome.SUCCESS, Outcome.TIMEOUT]))
    array([1.5, nan])
"""

from __future__ import annotations

import numpy as np

from pathrl.outcomes import Outcome

__all__ = ["lengths_to_goal_disc", "optimum_lengths", "path_ratios"]


def lengths_to_goal_disc(
    paths: np.ndarray, steps: np.ndarray, codes: np.ndarray, goal, goal_radius: float
) -> np.ndarray:
    """Length flown until success, ``[N]`` float64 (NaN where the path did not succeed).

    ``paths`` is ``[T+1, N, 2]`` (as :func:`pathrl.feasible_set.fly` returns them). The sum of the
    path's first ``steps - 1`` segments plus the part of the last one up to where it enters the
    goal disc: the first ``s`` in ``[0, 1]`` with ``|A + s (B - A) - G| = goal_radius`` (0 when
    ``A`` is already inside), the root of ``|d|^2 s^2 + 2 (f . d) s + |f|^2 - R^2``,
    ``d = B - A``, ``f = A - G``.
    """
    p = np.asarray(paths, dtype=np.float64)
    steps = np.asarray(steps, dtype=np.int64)
    t_max, n = p.shape[0] - 1, p.shape[1]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=-1)  # [T, N]
    before_last = np.arange(t_max)[:, None] < (steps - 1)[None, :]
    whole = np.where(before_last, seg, 0.0).sum(0)
    cols = np.arange(n)
    k = np.clip(steps, 1, t_max)
    a, b = p[k - 1, cols], p[k, cols]
    d, f = b - a, a - np.asarray(goal, dtype=np.float64)
    dd, fd, ff = (d * d).sum(-1), (f * d).sum(-1), (f * f).sum(-1)
    r2 = float(goal_radius) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        root = (-fd - np.sqrt(np.maximum(fd * fd - dd * (ff - r2), 0.0))) / dd
    s = np.where((ff <= r2) | (dd <= 0.0), 0.0, np.clip(np.nan_to_num(root), 0.0, 1.0))
    ok = (np.asarray(codes) == Outcome.SUCCESS) & (steps >= 1)
    return np.where(ok, whole + s * np.sqrt(dd), np.nan)


def optimum_lengths(graph, starts) -> np.ndarray:
    """The exact shortest length from each start ``[N, 2]`` (a tensor) to the goal disc (SPEC section 8), ``[N]``,
    with a :class:`~pathrl.baselines.tangent_graph.TangentGraph` (``inf``: no path)."""
    return np.array([graph.query(s).length_to_goal_disc for s in starts.double().tolist()])


def path_ratios(lengths: np.ndarray, optimum: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``lengths / optimum``: NaN unless the path succeeded; 1 for a start already in the goal disc."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(optimum > 0, lengths / optimum, np.where(lengths == 0.0, 1.0, np.nan))
    return np.where(np.asarray(codes) == Outcome.SUCCESS, ratio, np.nan)
