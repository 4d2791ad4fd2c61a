"""The methods compared (SPEC section 8): the flown DDPG policy, the tangent graph, the pseudo-spectral planner.

Each ``fly_*`` returns one :class:`~pathrl.compare.results.MethodResult` per method, timed
per path in wall clock and this process's CPU time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import torch

from pathrl.compare.results import MethodResult
from pathrl.outcomes import Outcome

__all__ = [
    "flown_lengths",
    "fly_ddpg",
    "shipped_planners",
    "fly_planner",
    "planner_decision_times",
    "make_planner",
    "fly_tangent_graph",
    "fly_pseudo_spectral",
    "fly_references",
    "fly_refined",
    "decision_times",
    "replan_states",
]


# ----------------------------------------------------------------------------- DDPG
def flown_lengths(
    paths: torch.Tensor, steps: torch.Tensor, outcomes: torch.Tensor, goal, goal_radius: float
) -> np.ndarray:
    """Length flown until success, per start, ``[N]`` (NaN where the episode did not succeed).

    The sum of the path's segments, the last one cut at the point where it enters the
    goal disc (the env counts success when a step's segment comes within
    ``goal_radius`` of the goal): comparable with the exact optimum to that disc.

    Args:
        paths: ``[T+1, N, 2]`` positions (as :func:`pathrl.feasible_set.fly` returns them).
        steps: ``[N]`` steps of each episode. outcomes: ``[N]`` :class:`Outcome` codes.
        goal: ``(x, y)``. goal_radius: the success radius.
    """
    p = paths.double().numpy()
    gx, gy = float(goal[0]), float(goal[1])
    out = np.full(p.shape[1], math.nan)
    for i in range(p.shape[1]):
        if int(outcomes[i]) != Outcome.SUCCESS:
            continue
        k = int(steps[i])
        xy = p[: k + 1, i]
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=-1)
        if k == 0:
            out[i] = 0.0
            continue
        a, b = xy[k - 1], xy[k]
        d = b - a
        f = a - (gx, gy)
        dd, fd, ff = float(d @ d), float(f @ d), float(f @ f)
        r2 = goal_radius * goal_radius
        if ff <= r2 or dd <= 0.0:
            s = 0.0
        else:  # first s in [0, 1] with |f + s d| = R
            s = (-fd - math.sqrt(max(fd * fd - dd * (ff - r2), 0.0))) / dd
            s = min(max(s, 0.0), 1.0)
        out[i] = float(seg[:-1].sum()) + s * math.sqrt(dd)
    return out


def _ddpg_result(outcomes, steps, headings0, paths, lengths, seconds, wall_s, cpu_seconds, cpu_s) -> MethodResult:
    return MethodResult(
        success=(outcomes == Outcome.SUCCESS).numpy(),
        lengths=lengths,
        seconds=seconds,
        cpu_seconds=cpu_seconds,
        paths=paths,
        wall_s=wall_s,
        cpu_s=cpu_s,
        outcomes=outcomes,
        steps=steps,
        headings0=headings0,
    )


@torch.no_grad()
def fly_ddpg(
    policy: Callable, env_factory: Callable[[int], object], starts: torch.Tensor, batched: bool = True, repeats: int = 3
) -> MethodResult:
    """Fly ``policy`` from each start: all in one batched rollout, or one path at a time.

    Args:
        policy: raw observation ``[N, 4]`` -> heading change ``[N, 1]``.
        env_factory: ``num_envs -> PathPlanningEnv``.
        starts: ``[N, 2]``.
        batched: one rollout of ``N`` agents (:func:`pathrl.feasible_set.fly`), else a loop of
            ``N`` single-agent rollouts (the policy on ``[1, 4]`` each step).
        repeats: batched only: the rollout is timed this many times, the fastest kept.

    Returns:
        A :class:`MethodResult` with ``outcomes``, ``steps`` and ``headings0``; ``seconds`` is the
        wall time of each path (one at a time) or the batch's wall time / ``N`` (batched).
    """
    from pathrl.feasible_set import fly

    n = starts.shape[0]
    sc = env_factory(1).scenario
    if batched:
        env = env_factory(n)
        fly(policy, env, starts[:1].expand(n, 2).contiguous())  # warm-up (first calls allocate)
        wall = cpu = math.inf
        for _ in range(max(1, repeats)):  # best of `repeats`: the least disturbed by other load
            t0, c0 = time.perf_counter(), time.process_time()
            outcomes, steps, headings0, paths, _ = fly(policy, env, starts)
            wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
        per = [paths[: int(steps[i]) + 1, i].numpy() for i in range(n)]
        lengths = flown_lengths(paths, steps, outcomes, sc.goal, sc.goal_radius)
        return _ddpg_result(
            outcomes,
            steps,
            headings0,
            per,
            lengths,
            np.full(n, wall / max(n, 1)),
            wall,
            np.full(n, cpu / max(n, 1)),
            cpu,
        )
    env = env_factory(1)
    fly(policy, env, starts[:1])  # warm-up
    outs, stps, heads, per, secs, cpus, lens = [], [], [], [], [], [], []
    for i in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        o, s, h, p, _ = fly(policy, env, starts[i : i + 1])
        secs.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        outs.append(o)
        stps.append(s)
        heads.append(h)
        per.append(p[: int(s[0]) + 1, 0].numpy())
        lens.append(flown_lengths(p, s, o, sc.goal, sc.goal_radius)[0])
    secs, cpus = np.asarray(secs), np.asarray(cpus)
    return _ddpg_result(
        torch.cat(outs),
        torch.cat(stps),
        torch.cat(heads),
        per,
        np.asarray(lens),
        secs,
        float(secs.sum()),
        cpus,
        float(cpus.sum()),
    )


# ----------------------------------------------------------------------------- the shipped planner
def shipped_planners(run, cfg, scenario) -> tuple[dict, dict[str, str]]:
    """``pathrl.plan``'s :class:`~pathrl.plan.Planner` of ``run``'s policy for each backend that loads here
    (:data:`pathrl.plan.BACKENDS`: ``c`` needs a C compiler, ``onnx`` onnxruntime and the run's ``policy.onnx``),
    with ``cfg``'s ``env`` keys (the run's, with the comparison's overrides) and ``scenario``.

    Returns ``({backend: Planner}, {backend: why it was left out})``.
    """
    from pathrl.errors import ConfigError
    from pathrl.plan import BACKENDS, Planner
    from pathrl.plan.backends import load_backend_policy
    from pathrl.run_dir import RunDir

    rd, env = RunDir(run), cfg.env
    planners, missing = {}, {}
    for backend in BACKENDS:
        try:
            if cfg.get("any_map") is not None:  # a policy with the map's inputs: flown on ``scenario`` (any map)
                from pathrl.anymap.planning import map_planner

                planners[backend] = map_planner(run, scenario, backend=backend, max_steps=int(env.max_steps))
                continue
            policy = load_backend_policy(rd, backend, threads=1)
        except ConfigError as err:  # no compiler, no onnxruntime, no policy.onnx
            missing[backend] = str(err)
            continue
        planners[backend] = Planner.from_env_config(env, scenario, policy, backend=backend)
    return planners, missing


def _planner_result(planner, codes, steps, headings0, paths, seconds, cpu_seconds, wall, cpu) -> MethodResult:
    sc = planner.scenario
    n = int(codes.shape[0])
    per = [paths[: int(steps[i]) + 1, i].numpy() for i in range(n)]
    res = _ddpg_result(
        codes,
        steps,
        headings0,
        per,
        flown_lengths(paths, steps, codes, sc.goal, sc.goal_radius),
        seconds,
        wall,
        cpu_seconds,
        cpu,
    )
    res.backend = planner.backend
    return res


@torch.no_grad()
def fly_planner(planners: dict, starts: torch.Tensor, batched: bool = True, repeats: int = 3, probe: int = 10):
    """Fly ``starts`` with the fastest of ``planners`` (:func:`shipped_planners`), timed by
    :meth:`pathrl.plan.Planner.rollout` (the initial heading included; the optimum and the ratios, which
    :mod:`pathrl.compare` measures for every method alike, are not).

    Args:
        planners: ``{backend: Planner}``.
        starts: ``[N, 2]``.
        batched: every start in one ``rollout`` (the backend that flies the whole batch fastest, best of
            ``repeats``), else one ``rollout`` a start (the backend with the least median time a path over the
            first ``probe`` starts, then timed on every start).

    Returns:
        ``(MethodResult, {backend: seconds a path})``: the chosen backend's result (``backend`` names it;
        ``seconds`` the batch's wall time / N, or each path's) and every backend's time a path.
    """
    n = starts.shape[0]
    per_backend = {}
    if batched:
        best = None
        for backend, planner in planners.items():
            planner.rollout(starts[:1].expand(n, 2).contiguous())  # warm-up (first calls allocate)
            wall = cpu = math.inf
            for _ in range(max(1, repeats)):
                t0, c0 = time.perf_counter(), time.process_time()
                out = planner.rollout(starts)
                wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
            per_backend[backend] = wall / max(n, 1)
            if best is None or wall < best[1]:
                best = (backend, wall, cpu, out)
        backend, wall, cpu, (codes, steps, h0, paths, _) = best
        secs, cpus = np.full(n, wall / max(n, 1)), np.full(n, cpu / max(n, 1))
        return _planner_result(planners[backend], codes, steps, h0, paths, secs, cpus, wall, cpu), per_backend
    rows = [starts[i : i + 1] for i in range(n)]
    for backend, planner in planners.items():
        planner.rollout(rows[0])  # warm-up
        secs = []
        for s in rows[: max(1, probe)]:
            t0 = time.perf_counter()
            planner.rollout(s)
            secs.append(time.perf_counter() - t0)
        per_backend[backend] = float(np.median(secs))
    backend = min(per_backend, key=per_backend.get)
    planner = planners[backend]
    outs, secs, cpus = [], [], []
    for s in rows:
        t0, c0 = time.perf_counter(), time.process_time()
        outs.append(planner.rollout(s))
        secs.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    steps = torch.cat([o[1] for o in outs])
    paths = torch.full((int(steps.max()) + 1, n, 2), math.nan)
    for i, o in enumerate(outs):
        k = int(o[1][0])
        paths[: k + 1, i] = o[3][: k + 1, 0]
        paths[k + 1 :, i] = o[3][k, 0]  # an ended path stays at its end point
    secs, cpus = np.asarray(secs), np.asarray(cpus)
    res = _planner_result(
        planner,
        torch.cat([o[0] for o in outs]),
        steps,
        torch.cat([o[2] for o in outs]),
        paths,
        secs,
        cpus,
        float(secs.sum()),
        float(cpus.sum()),
    )
    return res, per_backend


def planner_decision_times(planners: dict, state, calls: int = 2000) -> dict[str, float]:
    """Seconds of one decision of each backend's policy from ``state`` ``(x, y, phi, t)``, the median of 5 rounds
    of ``calls`` calls: ``decide(x, y, phi, t)`` for ``numpy`` and ``c``, a ``[1, 4]`` forward for ``torch`` and
    ``onnx``."""
    x, y, phi, t = (float(v) for v in state)
    obs = torch.tensor([[x, y, phi, t]], dtype=torch.float32)
    out = {}
    with torch.no_grad():
        for backend, planner in planners.items():
            policy = planner.policy
            if callable(getattr(policy, "decide", None)):

                def fn(decide=policy.decide):
                    decide(x, y, phi, t)
            else:

                def fn(policy=policy):
                    policy(obs)

            for _ in range(min(calls, 200)):
                fn()
            rounds = []
            for _ in range(5):
                t0 = time.perf_counter()
                for _ in range(calls):
                    fn()
                rounds.append((time.perf_counter() - t0) / calls)
            out[backend] = float(np.median(rounds))
    return out


# ----------------------------------------------------------------------------- references
def make_planner(cfg, scenario):
    """The pseudo-spectral planner for the run's vehicle (``env.speed``, ``env.max_turn_deg``, ``env.dt``)."""
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

    return PseudoSpectralPlanner(
        scenario, speed=float(cfg.env.speed), max_turn_deg=float(cfg.env.max_turn_deg), dt=float(cfg.env.dt)
    )


def fly_tangent_graph(scenario, starts: torch.Tensor) -> MethodResult:
    """The exact shortest path from each start (:class:`~pathrl.baselines.TangentGraph`, no turn bound).

    ``lengths`` is the optimum to the goal point, ``lengths_to_disc`` the optimum to the goal
    disc; ``build_s`` the graph's build time.
    """
    from pathrl.baselines import TangentGraph

    t0 = time.perf_counter()
    graph = TangentGraph(scenario)
    build_s = time.perf_counter() - t0
    length, disc, sec, cpu, paths = [], [], [], [], []
    for s in starts.double().numpy():
        t0, c0 = time.perf_counter(), time.process_time()
        q = graph.query(s)
        sec.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        length.append(q.length)
        disc.append(q.length_to_goal_disc)
        paths.append(q.waypoints)
    length, sec, cpu = np.asarray(length), np.asarray(sec), np.asarray(cpu)
    return MethodResult(
        success=np.isfinite(length),
        lengths=length,
        seconds=sec,
        cpu_seconds=cpu,
        paths=paths,
        wall_s=float(sec.sum()),
        cpu_s=float(cpu.sum()),
        lengths_to_disc=np.asarray(disc),
        build_s=build_s,
    )


def fly_pseudo_spectral(
    planner, starts: torch.Tensor, headings0: torch.Tensor | None = None, build_s: float = 0.0
) -> MethodResult:
    """One pseudo-spectral solve from each start, the initial heading free or fixed at ``headings0 [N]`` (rad).

    ``seconds`` is the wall time of each whole query, ``lengths`` ``V T`` where solved (NaN otherwise).
    """
    ok, ln, sec, cpu, paths = [], [], [], [], []
    for i, s in enumerate(starts.double().numpy()):
        c0 = time.process_time()
        r = planner.solve(s, heading0=None if headings0 is None else float(headings0[i]))
        cpu.append(time.process_time() - c0)
        ok.append(r.success)
        ln.append(r.length if r.success else math.nan)
        sec.append(r.solve_time_s)
        paths.append(r.path)
    sec, cpu = np.asarray(sec), np.asarray(cpu)
    return MethodResult(
        success=np.asarray(ok, dtype=bool),
        lengths=np.asarray(ln),
        seconds=sec,
        cpu_seconds=cpu,
        paths=paths,
        wall_s=float(np.sum(sec)),
        cpu_s=float(np.sum(cpu)),
        build_s=build_s,
    )


def fly_references(
    cfg, scenario, starts: torch.Tensor, headings0: torch.Tensor | None = None
) -> tuple[dict[str, MethodResult], object]:
    """Tangent-graph optimum and pseudo-spectral paths from each start, and the planner (for re-plans).

    Returns ``({"tangent_graph": ..., "pseudo_spectral": ...}, planner)``; with ``headings0``
    (rad, ``[N]``, DDPG's initial headings) also ``"pseudo_spectral_heading"``, the problem
    solved with the initial heading fixed at these.
    """
    out = {"tangent_graph": fly_tangent_graph(scenario, starts)}
    t0 = time.perf_counter()
    planner = make_planner(cfg, scenario)
    build_s = time.perf_counter() - t0
    planner.solve(starts.double().numpy()[0])  # warm-up
    out["pseudo_spectral"] = fly_pseudo_spectral(planner, starts, build_s=build_s)
    if headings0 is not None:
        out["pseudo_spectral_heading"] = fly_pseudo_spectral(planner, starts, headings0, build_s=build_s)
    return out, planner


def fly_refined(planner, ddpg: MethodResult, scenario) -> MethodResult:
    """The policy's paths refined (``refine=ocp``, :mod:`pathrl.plan.refine`): each successful flight of
    ``ddpg`` seeds the minimum-time solve with its initial heading fixed; the tangent-graph seed where the
    policy did not reach the goal or its seed's solve failed.

    ``seconds`` is each path's flight (``ddpg``'s per-path time) plus its solves; ``lengths`` ``V T``.
    """
    from pathrl.plan.refine import policy_seed

    ok, ln, sec, cpu, paths, used = [], [], [], [], [], []
    for i, s in enumerate(ddpg.paths):
        h0 = float(ddpg.headings0[i])
        start = np.asarray(s[0], dtype=np.float64)
        seeds = ["tangent"]
        if int(ddpg.outcomes[i]) == Outcome.SUCCESS:
            seeds.insert(0, policy_seed(s, h0, scenario.goal, scenario.goal_radius))
        c0, wall = time.process_time(), float(ddpg.seconds[i])
        r = None
        for seed in seeds:
            r = planner.solve(start, heading0=h0, seed=seed)
            wall += r.solve_time_s
            if r.success:
                break
        cpu.append(time.process_time() - c0 + float(ddpg.cpu_seconds[i]))
        ok.append(r.success)
        ln.append(r.length if r.success else math.nan)
        sec.append(wall)
        paths.append(r.path if r.success else np.asarray(s))
        used.append(r.seed if r.success else "none")
    sec, cpu = np.asarray(sec), np.asarray(cpu)
    return MethodResult(
        success=np.asarray(ok, dtype=bool),
        lengths=np.asarray(ln),
        seconds=sec,
        cpu_seconds=cpu,
        paths=paths,
        wall_s=float(np.sum(sec)),
        cpu_s=float(np.sum(cpu)),
        seeds=used,
    )


# ----------------------------------------------------------------------------- time per decision
@torch.no_grad()
def decision_times(policy: Callable, planner, states: np.ndarray, repeats: int = 2000) -> dict:
    """Time of one decision: one policy forward on one observation, one pseudo-spectral re-plan.

    Args:
        policy: raw observation ``[1, 4]`` -> action.
        planner: a :class:`PseudoSpectralPlanner`.
        states: ``[K, 4]`` observations ``(x, y, phi, t)``; the planner re-plans from
            ``(x, y)`` with the initial heading fixed at ``phi``.
        repeats: policy forwards timed (each alone).
    """
    obs = torch.as_tensor(states[:1], dtype=torch.float32) if len(states) else torch.zeros(1, 4)
    for _ in range(50):
        policy(obs)
    ts, tc = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        policy(obs)
        ts.append(time.perf_counter() - t0)
        tc.append(time.process_time() - c0)
    ps_s, ps_c, ps_ok = [], [], []
    for x, y, phi, _ in states:
        c0 = time.process_time()
        r = planner.solve((float(x), float(y)), heading0=float(phi))
        ps_c.append(time.process_time() - c0)
        ps_s.append(r.solve_time_s)
        ps_ok.append(r.success)
    return {
        "policy_s": float(np.median(ts)),
        "policy_cpu_s": float(np.median(tc)),
        "replan_s": float(np.median(ps_s)) if ps_s else math.nan,
        "replan_cpu_s": float(np.median(ps_c)) if ps_c else math.nan,
        "replans": len(ps_s),
        "replan_success": float(np.mean(ps_ok)) if ps_ok else math.nan,
    }


def replan_states(ddpg: MethodResult, k: int) -> np.ndarray:
    """``(x, y, phi, t)`` a quarter of the way along the first ``k`` successful DDPG paths (states to re-plan from).

    A quarter, not half: half way along a path that loops near the goal lies in the loop, where a
    re-plan with the heading fixed needs a loop too, which the planner's tangent-graph guess lacks.
    """
    out = []
    for i in range(len(ddpg.paths)):
        if len(out) >= k:
            break
        p = ddpg.paths[i]
        if int(ddpg.outcomes[i]) != Outcome.SUCCESS or len(p) < 3:
            continue
        j = max(1, len(p) // 4)
        phi = math.atan2(p[j][1] - p[j - 1][1], p[j][0] - p[j - 1][0])
        out.append((p[j][0], p[j][1], phi, j))
    return np.asarray(out, dtype=np.float64).reshape(-1, 4)
