"""``refine=ocp``: the policy's flown path as the warm start of the minimum-time optimal-control solve.

For each start the policy flies from its initial heading (the run's smart heading, or one given), then
:class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner` solves the minimum-time problem with that
heading fixed, seeded with the flown path (:func:`policy_seed`: its points up to the step that entered the goal
disc, then straight to the destination point; the headings flown; resampled at the nodes by arc length). The
seeds are tried in ``seeds`` order (default the policy's path, then the tangent-graph path where the policy did
not reach the goal or its solve failed); the first successful solve is the refined path (``pick="shortest"``:
the shortest of every seed's). Where none succeeds (``retry=True``, the default), the turn seeds
(:meth:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner.turn_seeds`: a full-rate first turn to either side
for 1 to 4 s, then the tangent-graph path) are solved too and the shortest success kept. Where none of those
succeeds either the policy's flown path is returned, with the failure in ``status``.

Many starts are solved in ``workers`` processes (each builds the NLP once; the NLP is CasADi's, its IPOPT
call is single-threaded), or in this process with ``workers=1``.

Examples:
    >>> r = refine_plan(Planner.from_run("logs/runs/<run>"), [[400, 400]], headings0=[0.5])  # doctest: +SKIP
    >>> r.success, r.lengths, r.status                                                       # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome

__all__ = ["REFINE_SEEDS", "Refined", "policy_seed", "refine_plan", "solve_starts"]

REFINE_SEEDS = ("policy", "tangent", "line")


@dataclass
class Refined:
    """Refined paths from ``N`` starts (numpy arrays, one entry per start).

    Attributes:
        plan: the policy's :class:`~pathrl.plan.Plan` (the flight that seeded the solves).
        headings0: ``[N]`` the fixed initial headings, rad.
        success: ``[N]`` a solve succeeded (IPOPT converged, the path ends at the destination and never enters
            a zone); else the policy's path is returned.
        paths: ``N`` arrays ``[K, 2]``: the refined path (the collocation nodes, to the destination point), or
            the policy's flown path where no solve succeeded.
        lengths: ``[N]`` the refined length ``V T`` (to the destination point); where no solve succeeded the
            policy's flown length to the goal disc (NaN when it did not reach it).
        times: ``[N]`` the refined ``T``, seconds (the policy's flown time where no solve succeeded).
        policy_lengths: ``[N]`` the policy's seed length to the destination point (NaN: no seed).
        bounds: ``[N]`` the tangent-graph length to the destination point, a lower bound that ignores the
            turn bound.
        status: ``[N]`` IPOPT's status of the returned solve, or why none succeeded.
        seeds: ``[N]`` the seed of the returned solve (``policy``, ``tangent``, ``line``, ``turn``), ``none``
            where the policy's path is returned.
        seconds: ``[N]`` solve wall time of each start (all seeds tried), seconds.
        wall_s: the whole refinement's wall time (the flight excluded), seconds. workers: processes used.
    """

    plan: Any
    headings0: np.ndarray
    success: np.ndarray
    paths: list[np.ndarray] = field(repr=False)
    lengths: np.ndarray
    times: np.ndarray
    policy_lengths: np.ndarray
    bounds: np.ndarray
    status: list[str]
    seeds: list[str]
    seconds: np.ndarray
    wall_s: float = 0.0
    workers: int = 1

    def __len__(self) -> int:
        return len(self.status)

    def to_json(self) -> dict:
        """A JSON-ready mapping (``null`` for NaN and ``inf``)."""

        def num(v) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "headings0": self.headings0.tolist(),
            "success": self.success.tolist(),
            "lengths": [num(v) for v in self.lengths],
            "times": [num(v) for v in self.times],
            "policy_lengths": [num(v) for v in self.policy_lengths],
            "bounds": [num(v) for v in self.bounds],
            "status": list(self.status),
            "seeds": list(self.seeds),
            "seconds": self.seconds.tolist(),
            "paths": [p.tolist() for p in self.paths],
            "wall_s": self.wall_s,
            "workers": self.workers,
        }

    def table(self) -> str:
        """One line per start: the policy's outcome and length, the refined length, the bound, status, ms."""
        lines = [
            f"{'start':>20} {'heading0':>9} {'policy':>13} {'flown':>9} {'refined':>9} {'bound':>9} "
            f"{'seed':>7} {'ms':>7}  status"
        ]
        p = self.plan
        for i in range(len(self)):
            x, y = p.starts[i]
            flown = p.lengths[i]
            ref = self.lengths[i] if self.success[i] else math.nan
            lines.append(
                f"{f'[{x:g}, {y:g}]':>20} {math.degrees(self.headings0[i]):8.1f}d {p.outcomes[i]:>13} "
                f"{_fmt(flown)} {_fmt(ref)} {_fmt(self.bounds[i])} {self.seeds[i]:>7} "
                f"{1e3 * self.seconds[i]:7.1f}  {self.status[i]}"
            )
        return "\n".join(lines)


def _fmt(v: float) -> str:
    return f"{v:9.1f}" if math.isfinite(v) else ("-" if math.isnan(v) else "inf").rjust(9)


def policy_seed(path: np.ndarray, heading0: float, goal, goal_radius: float):
    """The flown path ``path`` (``[k + 1, 2]``, ending at the step that entered the goal disc) as a
    :class:`~pathrl.baselines.pseudo_spectral.Seed`: its points up to the step before that one (the straight
    rest to the destination point is appended by the solver), the headings flown (``heading0``, then each
    step's direction), ``T`` from the length. ``None`` for a path of no step."""
    from pathrl.baselines.pseudo_spectral import Seed

    pts = np.asarray(path, dtype=np.float64)
    if pts.shape[0] < 2:
        return None
    goal = np.asarray(goal, dtype=np.float64)
    if pts.shape[0] > 2 and np.hypot(*(pts[-1] - goal)) > 1e-9:
        pts = pts[:-1]  # the last step ends past the disc's entry: the rest goes straight to the point
    d = np.diff(pts, axis=0)
    heads = np.concatenate(([heading0], np.arctan2(d[:, 1], d[:, 0])))
    return Seed(points=pts, headings=heads, final_time=None, name="policy")


# ------------------------------------------------------------------ solving, in this process or a pool
_WORKER: dict = {}


def _init_worker(scenario, kwargs: dict) -> None:
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["planner"] = PseudoSpectralPlanner(scenario, **kwargs)


def _solve_one(planner, job) -> dict:
    """The first successful solve of ``job``'s seeds (in order; with ``pick="shortest"`` the shortest of them
    all); where none succeeds and ``retry``, the shortest successful solve of the turn seeds; else the last
    failure."""
    start, heading0, seeds, pick, retry = job
    t0 = time.perf_counter()
    tried = []
    res = best = None
    for seed in seeds:
        if seed is None:
            continue
        res = planner.solve(start, heading0, seed=seed)
        tried.append(f"{res.seed}: {res.status}{' (enters a zone)' if res.enters_zone else ''}")
        if res.success and (best is None or res.length < best.length):
            best = res
        if best is not None and pick == "first":
            break
    if best is None and retry:
        turns = planner.turn_seeds(start, heading0)
        for seed in turns:
            r = planner.solve(start, heading0, seed=seed)
            if r.success and (best is None or r.length < best.length):
                best = r
        if best is None:
            tried.append(f"turn seeds: {len(turns)} tried, none solved")
    res = best if best is not None else res
    out = {"seconds": time.perf_counter() - t0, "tried": tried, "success": bool(res is not None and res.success)}
    if res is not None:
        out.update(
            path=res.path,
            length=res.length,
            time=res.final_time,
            status=res.status,
            seed=res.seed,
            bound=res.guess_length,
            iterations=res.iterations,
        )
    return out


def _solve_chunk(jobs: list) -> list[dict]:
    return [_solve_one(_WORKER["planner"], job) for job in jobs]


def solve_starts(scenario, jobs: list, planner_kwargs: dict, *, workers: int = 1, planner=None) -> list[dict]:
    """Solve ``jobs`` (``(start, heading0, seeds, pick, retry)`` each) with one :class:`PseudoSpectralPlanner`
    per process.

    ``workers=1``: in this process (``planner`` if given, else one built here); else a pool of ``workers``
    processes, each building the NLP once and solving a contiguous share of the jobs. Returns one dict per job
    (``success``, ``path``, ``length``, ``time``, ``status``, ``seed``, ``bound``, ``iterations``,
    ``seconds``, ``tried``).
    """
    if workers <= 1 or len(jobs) <= 1:
        if planner is None:
            from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

            planner = PseudoSpectralPlanner(scenario, **planner_kwargs)
        return [_solve_one(planner, job) for job in jobs]
    import multiprocessing as mp

    workers = min(int(workers), len(jobs))
    bounds = np.linspace(0, len(jobs), workers + 1).round().astype(int)
    chunks = [jobs[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(scenario, planner_kwargs)
    ) as ex:
        parts = list(ex.map(_solve_chunk, chunks))
    return [r for part in parts for r in part]


def refine_plan(
    planner,
    starts: Any,
    *,
    headings0: Any = None,
    seeds: tuple[str, ...] = ("policy", "tangent"),
    pick: str = "first",
    retry: bool = True,
    workers: int = 1,
    nodes: int = 121,
    key: str = "start",
) -> Refined:
    """Fly the policy of ``planner`` (a :class:`~pathrl.plan.Planner`) from ``starts`` and refine each path.

    Args:
        planner: the policy, the world and the vehicle.
        starts: ``[x, y]`` or ``[[x, y], ...]``.
        headings0: initial headings, rad (one or one per start; default the run's smart heading or
            ``env.initial_heading``); the solve keeps the same heading fixed.
        seeds: the initial guesses tried in order until one solve succeeds: ``policy`` (the flown path; skipped
            where the policy did not reach the goal), ``tangent`` (the tangent-graph path), ``line``.
        pick: ``first``: the first successful solve; ``shortest``: every seed solved, the shortest kept (IPOPT
            keeps a seed's homotopy class: a policy path around the far side of a zone refines to a longer path).
        retry: where every seed's solve fails, solve the turn seeds too (a full-rate first turn, then the
            tangent-graph path) and keep the shortest success.
        workers: processes solving in parallel (1: in this process).
        nodes: collocation nodes of the NLP.
        key: the name a bad start's error gives it.

    Raises:
        ConfigError: a bad start or heading (see :meth:`Planner.__call__`), an unknown seed, ``workers < 1``.
    """
    seeds = tuple(seeds)
    if not seeds or any(s not in REFINE_SEEDS for s in seeds):
        raise ConfigError(f"seeds must be a non-empty list of {', '.join(REFINE_SEEDS)}, got {list(seeds)!r}")
    if pick not in ("first", "shortest"):
        raise ConfigError(f"pick must be first or shortest, got {pick!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ConfigError(f"workers must be a positive integer, got {workers!r}")
    flown = planner(starts, headings0=headings0, key=key)
    sc = planner.scenario
    jobs = []
    for i in range(len(flown)):
        h0 = float(flown.headings0[i])
        pseed = None
        if flown.codes[i] == Outcome.SUCCESS:
            pseed = policy_seed(flown.paths[i], h0, sc.goal, sc.goal_radius)
        jobs.append((flown.starts[i], h0, [pseed if s == "policy" else s for s in seeds], pick, bool(retry)))
    kwargs = dict(speed=planner.speed, max_turn_deg=math.degrees(planner.max_turn), dt=planner.dt, nodes=int(nodes))
    t0 = time.perf_counter()
    ps = planner.pseudo_spectral(nodes)
    solved = solve_starts(sc, jobs, kwargs, workers=int(workers), planner=ps)
    wall = time.perf_counter() - t0
    n = len(flown)
    success = np.array([r["success"] for r in solved], dtype=bool)
    paths, lengths, times, status, used, plen = [], np.full(n, np.nan), np.full(n, np.nan), [], [], np.full(n, np.nan)
    bounds = np.array([ps.graph.query(s).length for s in flown.starts], dtype=np.float64)
    for i, r in enumerate(solved):
        seeds_i = jobs[i][2]
        pseed = next((s for s in seeds_i if s is not None and not isinstance(s, str)), None)
        if pseed is not None:
            pts = pseed.points
            plen[i] = float(np.linalg.norm(np.diff(pts, axis=0), axis=-1).sum()) + float(
                np.hypot(*(np.asarray(sc.goal) - pts[-1]))
            )
        if r["success"]:
            paths.append(r["path"])
            lengths[i], times[i] = r["length"], r["time"]
            status.append(r["status"])
            used.append(r["seed"])
        else:
            paths.append(flown.paths[i])
            lengths[i] = flown.lengths[i]
            times[i] = flown.steps[i] * planner.dt
            why = "; ".join(r["tried"]) or "no seed"
            if flown.codes[i] != Outcome.SUCCESS and "policy" in seeds:
                why = f"policy {flown.outcomes[i]} (no policy seed); {why}"
            status.append(f"failed: {why}")
            used.append("none")
    return Refined(
        plan=flown,
        headings0=flown.headings0.copy(),
        success=success,
        paths=paths,
        lengths=lengths,
        times=times,
        policy_lengths=plen,
        bounds=bounds,
        status=status,
        seeds=used,
        seconds=np.array([r["seconds"] for r in solved], dtype=np.float64),
        wall_s=wall,
        workers=min(int(workers), max(1, n)),
    )
