"""Compare a trained DDPG policy with the reference solutions (SPEC section 8) over a set of starts.

    python -m pathrl.compare run=logs/exp/pen_s0
    python -m pathrl.compare run=logs/exp/pen_s0 starts=50 seed=1 out=logs/compare/pen_s0
    python -m pathrl.compare runs=logs/exp/pen_s0,logs/exp/pen_s1     # several seeds: mean +/- std

Options: ``starts`` (200), ``seed`` (0), ``out``, ``decisions`` (20: states re-planned from for
the time per decision).

Starts: ``starts`` (default 200) uniform in ``scenario.start_region`` outside every
zone, drawn with ``torch.Generator().manual_seed(seed)``, plus (400, 400). Each
method flies from every start:

* **DDPG**: the run's ``policy.pt2`` (deterministic, nothing is retrained) in the
  run's env (its initial heading: smart or not). Timed twice: one path at a time
  (a loop of single-agent steps, the policy on ``[1, 4]``) and all starts in one
  batched rollout (:func:`pathrl.feasible_set.fly`).
* **pseudo-spectral** (:class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner`):
  minimum time with the turn bound; once with the initial heading free, once fixed
  at the heading the DDPG agent starts with.
* **tangent graph** (:class:`~pathrl.baselines.tangent_graph.TangentGraph`): the exact
  shortest path (no turn bound), the lower bound of every length.

Path length ratios: DDPG succeeds as soon as a step comes within ``goal_radius``
of the goal, so its length (the flown segments, the last one cut where it enters
the goal disc) is divided by the exact optimum *to the goal disc*
(``ShortestPath.length_to_goal_disc``); the pseudo-spectral path ends at the goal
point, so its length is divided by the optimum *to the point* (``ShortestPath.length``).

Time per decision: one policy forward on one observation (median over many) against
one pseudo-spectral re-plan from a current state (position and heading a quarter of
the way along DDPG's successful paths, the heading fixed).

Writes ``compare.md`` (the tables), ``compare.csv`` (one row per method),
``compare_starts.csv`` (one row per start) and ``compare_paths.png`` (the paths of
every method from several starts) into ``out`` (default ``<run>/compare/``). With
``runs=a,b,...`` each run gets its own subfolder of ``out`` (default
``<common parent>/compare/``) and ``compare.md`` / ``compare.csv`` there hold the
mean +/- std over the runs.
"""

from __future__ import annotations

import csv
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from pathrl.errors import ConfigError, one_line_errors
from pathrl.rewards import Outcome

__all__ = ["random_starts", "flown_lengths", "fly_ddpg", "fly_references", "decision_times",
           "compare_run", "compare_runs", "main"]

EXTRA_STARTS = ((400.0, 400.0),)  # the paper's specialised start


# ----------------------------------------------------------------------------- starts
def random_starts(scenario, n: int, seed: int = 0, extra: Sequence[Sequence[float]] = EXTRA_STARTS) -> torch.Tensor:
    """``n`` starts uniform in ``scenario.start_region`` outside every zone, then ``extra``; ``[n + E, 2]``.

    Drawn with ``torch.Generator().manual_seed(seed)`` (rejection sampling), so the
    same scenario and seed give the same starts. ``extra`` points inside a zone or
    outside the world are dropped.
    """
    g = torch.Generator().manual_seed(int(seed))
    (x0, x1), (y0, y1) = scenario.start_region
    lo, hi = torch.tensor([x0, y0]), torch.tensor([x1, y1])
    out = torch.empty(0, 2)
    for _ in range(1000):
        if out.shape[0] >= n:
            break
        cand = lo + (hi - lo) * torch.rand(max(n, 16), 2, generator=g)
        cand = cand[~scenario.inside_zone(cand) & scenario.inside_world(cand)]
        out = torch.cat((out, cand))
    else:
        raise ConfigError("scenario.start_region has (almost) no free area outside the zones")
    out = out[:n]
    if extra:
        e = torch.tensor([list(p) for p in extra], dtype=torch.float32).reshape(-1, 2)
        e = e[~scenario.inside_zone(e) & scenario.inside_world(e)]
        out = torch.cat((out, e))
    return out


# ----------------------------------------------------------------------------- DDPG
def flown_lengths(paths: torch.Tensor, steps: torch.Tensor, outcomes: torch.Tensor, goal, goal_radius: float) -> np.ndarray:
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


@dataclass
class DDPGResult:
    """DDPG flown from every start: outcomes, steps, initial headings, paths and lengths."""

    outcomes: torch.Tensor
    steps: torch.Tensor
    headings0: torch.Tensor
    paths: list[np.ndarray]  # per start, the positions until the episode ended
    lengths: np.ndarray  # flown length until success (NaN otherwise)
    seconds: np.ndarray  # wall time per path (one at a time), or the batch's wall time / N (batched)
    wall_s: float  # wall time of all paths
    cpu_seconds: np.ndarray  # the same in this process's CPU time (robust to other load on the machine)
    cpu_s: float


@torch.no_grad()
def fly_ddpg(policy: Callable, env_factory: Callable[[int], object], starts: torch.Tensor, batched: bool = True,
             repeats: int = 3) -> DDPGResult:
    """Fly ``policy`` from each start: all in one batched rollout, or one path at a time.

    Args:
        policy: raw observation ``[N, 4]`` -> heading change ``[N, 1]``.
        env_factory: ``num_envs -> PathPlanningEnv``.
        starts: ``[N, 2]``.
        batched: one rollout of ``N`` agents (:func:`pathrl.feasible_set.fly`), else a loop of
            ``N`` single-agent rollouts (the policy on ``[1, 4]`` each step).
        repeats: batched only: the rollout is timed this many times, the fastest kept.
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
        return DDPGResult(outcomes, steps, headings0, per, lengths, np.full(n, wall / max(n, 1)), wall,
                          np.full(n, cpu / max(n, 1)), cpu)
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
    return DDPGResult(torch.cat(outs), torch.cat(stps), torch.cat(heads), per, np.asarray(lens), secs, float(secs.sum()),
                      cpus, float(cpus.sum()))


# ----------------------------------------------------------------------------- references
@dataclass
class ReferenceResult:
    """Tangent graph and pseudo-spectral results per start."""

    tg_length: np.ndarray  # exact optimum to the goal point
    tg_length_disc: np.ndarray  # exact optimum to the goal disc
    tg_seconds: np.ndarray
    tg_cpu: np.ndarray
    tg_paths: list[np.ndarray]
    ps_success: np.ndarray
    ps_length: np.ndarray
    ps_seconds: np.ndarray  # wall time of each whole query
    ps_cpu: np.ndarray  # its CPU time in this process
    ps_paths: list[np.ndarray]
    psh_success: np.ndarray  # initial heading fixed at DDPG's
    psh_length: np.ndarray
    psh_seconds: np.ndarray
    psh_cpu: np.ndarray
    psh_paths: list[np.ndarray]
    tg_build_s: float = 0.0
    ps_build_s: float = 0.0
    planner: object = field(default=None, repr=False)


def make_planner(cfg, scenario):
    """The pseudo-spectral planner for the run's vehicle (``env.speed``, ``env.max_turn_deg``, ``env.dt``)."""
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

    return PseudoSpectralPlanner(scenario, speed=float(cfg.env.speed), max_turn_deg=float(cfg.env.max_turn_deg),
                                 dt=float(cfg.env.dt))


def fly_references(cfg, scenario, starts: torch.Tensor, headings0: torch.Tensor | None = None) -> ReferenceResult:
    """Tangent-graph optimum and pseudo-spectral paths from each start.

    ``headings0`` (rad, ``[N]``): also solve the pseudo-spectral problem with the initial
    heading fixed at these (DDPG's initial headings).
    """
    from pathrl.baselines import TangentGraph

    t0 = time.perf_counter()
    graph = TangentGraph(scenario)
    tg_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    planner = make_planner(cfg, scenario)
    ps_build = time.perf_counter() - t0
    pts = starts.double().numpy()
    tg_len, tg_disc, tg_s, tg_c, tg_p = [], [], [], [], []
    for s in pts:
        t0, c0 = time.perf_counter(), time.process_time()
        q = graph.query(s)
        tg_s.append(time.perf_counter() - t0)
        tg_c.append(time.process_time() - c0)
        tg_len.append(q.length)
        tg_disc.append(q.length_to_goal_disc)
        tg_p.append(q.waypoints)

    def solve_all(heads):
        ok, ln, sec, cpu, paths = [], [], [], [], []
        for i, s in enumerate(pts):
            c0 = time.process_time()
            r = planner.solve(s, heading0=None if heads is None else float(heads[i]))
            cpu.append(time.process_time() - c0)
            ok.append(r.success)
            ln.append(r.length if r.success else math.nan)
            sec.append(r.solve_time_s)
            paths.append(r.path)
        return np.asarray(ok), np.asarray(ln), np.asarray(sec), np.asarray(cpu), paths

    planner.solve(pts[0])  # warm-up
    ps = solve_all(None)
    psh = solve_all(headings0) if headings0 is not None else (np.zeros(0, bool), np.zeros(0), np.zeros(0), np.zeros(0), [])
    return ReferenceResult(np.asarray(tg_len), np.asarray(tg_disc), np.asarray(tg_s), np.asarray(tg_c), tg_p, *ps, *psh,
                           tg_build_s=tg_build, ps_build_s=ps_build, planner=planner)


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


def _replan_states(ddpg: DDPGResult, k: int) -> np.ndarray:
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


# ----------------------------------------------------------------------------- summary
def _ratio_stats(ratio: np.ndarray) -> dict:
    r = ratio[np.isfinite(ratio)]
    if not r.size:
        return {"ratio_median": math.nan, "ratio_mean": math.nan, "ratio_p90": math.nan, "ratio_max": math.nan,
                "within_5pct": math.nan}
    return {"ratio_median": float(np.median(r)), "ratio_mean": float(r.mean()),
            "ratio_p90": float(np.percentile(r, 90)), "ratio_max": float(r.max()),
            "within_5pct": 100.0 * float((r <= 1.05).mean())}


def _safe_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 1e-9, a / np.where(b > 1e-9, b, 1.0), math.nan)


@dataclass
class Comparison:
    """Everything one comparison measured (the rows of the tables and the per-start data)."""

    run: Path
    starts: torch.Tensor
    single: DDPGResult
    batched: DDPGResult
    refs: ReferenceResult
    decision: dict
    rows: list[dict]
    seed: int

    @property
    def summary(self) -> dict:
        """The headline numbers of this run (one value each; for the mean +/- std table)."""
        by = {r["key"]: r for r in self.rows}
        b, ps = by["ddpg_batched"], by["pseudo_spectral"]
        return {
            "ddpg_success": b["success"],
            "ddpg_ratio_median": b["ratio_median"],
            "ddpg_ratio_mean": b["ratio_mean"],
            "ddpg_within_5pct": b["within_5pct"],
            "ps_success": ps["success"],
            "ps_ratio_median": ps["ratio_median"],
            "ps_ratio_max": ps["ratio_max"],
            "psh_success": by["pseudo_spectral_heading"]["success"],
            "ddpg_single_ms": by["ddpg_single"]["ms_per_path"],
            "ddpg_single_cpu_ms": by["ddpg_single"]["cpu_ms_per_path"],
            "ddpg_batched_ms": b["ms_per_path"],
            "ps_ms": ps["ms_per_path"],
            "ps_over_batched": ps["ms_per_path"] / b["ms_per_path"],
            "ddpg_batched_cpu_ms": b["cpu_ms_per_path"],
            "ps_cpu_ms": ps["cpu_ms_per_path"],
            "ps_over_batched_cpu": ps["cpu_ms_per_path"] / b["cpu_ms_per_path"],
            "policy_decision_us": self.decision["policy_s"] * 1e6,
            "replan_ms": self.decision["replan_s"] * 1e3,
            "replan_over_policy": self.decision["replan_s"] / self.decision["policy_s"],
            "replan_over_policy_cpu": self.decision["replan_cpu_s"] / max(self.decision["policy_cpu_s"], 1e-9),
        }


def _rows(single: DDPGResult, batched: DDPGResult, refs: ReferenceResult) -> list[dict]:
    n = len(refs.tg_length)

    def ddpg_row(key, label, res: DDPGResult, timing: str):
        ok = res.outcomes == Outcome.SUCCESS
        counts = {Outcome.name(c): int((res.outcomes == c).sum()) for c in range(1, len(Outcome.NAMES))}
        return {"key": key, "method": label, "starts": n, "success": 100.0 * float(ok.float().mean()),
                **_ratio_stats(_safe_div(res.lengths, refs.tg_length_disc)), "optimum": "to the goal disc",
                "ms_per_path": 1e3 * float(np.median(res.seconds)),
                "cpu_ms_per_path": 1e3 * float(np.median(res.cpu_seconds)),
                "total_s": res.wall_s, "timing": timing,
                "failures": ", ".join(f"{k} {v}" for k, v in counts.items() if k != "success" and v) or "-"}

    def ps_row(key, label, ok, ln, sec, cpu):
        return {"key": key, "method": label, "starts": n, "success": 100.0 * float(np.mean(ok)) if len(ok) else math.nan,
                **_ratio_stats(_safe_div(ln, refs.tg_length)), "optimum": "to the goal point",
                "ms_per_path": 1e3 * float(np.median(sec)) if len(sec) else math.nan,
                "cpu_ms_per_path": 1e3 * float(np.median(cpu)) if len(cpu) else math.nan,
                "total_s": float(np.sum(sec)), "timing": "median solve (NLP built once)",
                "failures": f"not solved {int(len(ok) - np.sum(ok))}" if len(ok) and not np.all(ok) else "-"}

    tg_ok = np.isfinite(refs.tg_length)
    return [
        ddpg_row("ddpg_single", "DDPG, one path at a time", single, "median per path"),
        ddpg_row("ddpg_batched", "DDPG, all starts in one batched rollout", batched, "batch time / starts (best of 3)"),
        ps_row("pseudo_spectral", "pseudo-spectral, initial heading free", refs.ps_success, refs.ps_length,
               refs.ps_seconds, refs.ps_cpu),
        ps_row("pseudo_spectral_heading", "pseudo-spectral, initial heading = DDPG's", refs.psh_success,
               refs.psh_length, refs.psh_seconds, refs.psh_cpu),
        {"key": "tangent_graph", "method": "tangent graph (exact, no turn bound)", "starts": n,
         "success": 100.0 * float(tg_ok.mean()), **_ratio_stats(np.where(tg_ok, 1.0, math.nan)),
         "optimum": "itself", "ms_per_path": 1e3 * float(np.median(refs.tg_seconds)),
         "cpu_ms_per_path": 1e3 * float(np.median(refs.tg_cpu)),
         "total_s": float(refs.tg_seconds.sum()), "timing": "median query (graph built once)", "failures": "-"},
    ]


# ----------------------------------------------------------------------------- the comparison
def _parse_int(value, key: str, minimum: int = 0) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be an integer, got {value!r}") from None
    if v < minimum or str(value).strip() not in (str(v), f"+{v}"):
        raise ConfigError(f"{key} must be an integer >= {minimum}, got {value!r}")
    return v


def compare_run(run: str | Path, starts: int = 200, seed: int = 0, out: str | Path | None = None,
                decisions: int = 20, repeats: int = 2000, examples: int = 6) -> Comparison:
    """Compare ``run``'s policy with the reference solutions; write the tables and the figure.

    Args:
        run: a finished run directory (``.hydra/config.yaml`` and ``policy.pt2``).
        starts: random starts (plus (400, 400)). seed: their generator's seed.
        out: output folder (default ``<run>/compare``).
        decisions: states the pseudo-spectral planner re-plans from (time per decision).
        repeats: policy forwards timed for the time per decision.
        examples: starts drawn in ``compare_paths.png``.
    """
    from pathrl.evaluate import load_policy, load_run
    from pathrl.train import make_env_from_cfg, make_reward, make_scenario

    run = Path(run)
    cfg = load_run(run)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    make_env_from_cfg(cfg, scenario, reward, num_envs=1)  # validates the env keys before any work
    policy = load_policy(run / "policy.pt2")
    torch.set_num_threads(int(cfg.get("threads", 1) or 1))
    out = Path(out) if out is not None else run / "compare"
    out.mkdir(parents=True, exist_ok=True)

    pts = random_starts(scenario, starts, seed)

    def env_factory(n):
        return make_env_from_cfg(cfg, scenario, reward, num_envs=n, seed=int(cfg.seed) + 1)

    batched = fly_ddpg(policy, env_factory, pts, batched=True)
    single = fly_ddpg(policy, env_factory, pts, batched=False)
    refs = fly_references(cfg, scenario, pts, batched.headings0)
    decision = decision_times(policy, refs.planner, _replan_states(batched, decisions), repeats=repeats)
    cmp = Comparison(run, pts, single, batched, refs, decision, _rows(single, batched, refs), seed)
    write_outputs(cmp, out, scenario, examples=examples)
    return cmp


def compare_runs(runs: Sequence[str | Path], out: str | Path | None = None, **kw) -> list[Comparison]:
    """:func:`compare_run` for each run (one subfolder each), then the mean +/- std over the runs."""
    runs = [Path(r) for r in runs]
    out = Path(out) if out is not None else default_out(runs)
    out.mkdir(parents=True, exist_ok=True)
    names = _unique_names(runs)
    comps = [compare_run(r, out=out / name, **kw) for r, name in zip(runs, names)]
    write_seed_table(comps, names, out)
    return comps


def default_out(runs: Sequence[str | Path]) -> Path:
    """``<run>/compare`` for one run; ``<the runs' common parent>/compare`` for several."""
    runs = [Path(r) for r in runs]
    if len(runs) == 1:
        return runs[0] / "compare"
    return Path(os.path.commonpath([str(r.resolve()) for r in runs])) / "compare"


def _unique_names(runs: Sequence[Path]) -> list[str]:
    names, seen = [], {}
    for r in runs:
        name = r.resolve().name
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return names


# ----------------------------------------------------------------------------- outputs
def _fmt(v, digits: int = 3) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}f}"


def _machine() -> str:
    return (f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
            f"{torch.get_num_threads()} torch thread(s)")


def markdown_table(cmp: Comparison) -> str:
    """The method table and the per-decision table, in markdown."""
    lines = ["| method | success % | length / optimum: median | mean | p90 | max | within 5 % | optimum | "
             "ms per path (wall) | ms per path (CPU) | failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in cmp.rows:
        lines.append(
            f"| {r['method']} | {r['success']:.1f} | {_fmt(r['ratio_median'], 4)} | {_fmt(r['ratio_mean'], 4)} | "
            f"{_fmt(r['ratio_p90'], 4)} | {_fmt(r['ratio_max'], 4)} | {_fmt(r['within_5pct'], 1)} | {r['optimum']} | "
            f"{_fmt(r['ms_per_path'], 3)} | {_fmt(r['cpu_ms_per_path'], 3)} | {r['failures']} |")
    d, s = cmp.decision, cmp.summary
    lines += [
        "",
        "| time per decision | median (wall) | median (CPU) |",
        "|---|---|---|",
        f"| DDPG: one policy forward, one observation `[1, 4]` | {d['policy_s'] * 1e6:.1f} us | "
        f"{d['policy_cpu_s'] * 1e6:.1f} us |",
        f"| pseudo-spectral: one re-plan from the current state (heading fixed; {d['replans']} states, "
        f"{_fmt(100 * d['replan_success'], 0)} % solved) | {d['replan_s'] * 1e3:.1f} ms | "
        f"{d['replan_cpu_s'] * 1e3:.1f} ms |",
        f"| ratio re-plan / policy forward | {_fmt(s['replan_over_policy'], 0)} x | "
        f"{_fmt(s['replan_over_policy_cpu'], 0)} x |",
        "",
        f"Per-path cost, same process: pseudo-spectral {s['ps_ms']:.2f} ms against batched DDPG "
        f"{s['ddpg_batched_ms']:.3f} ms wall, a ratio of {s['ps_over_batched']:.0f} x "
        f"({s['ps_over_batched_cpu']:.0f} x in CPU time; DDPG one path at a time: {s['ddpg_single_ms']:.1f} ms wall).",
    ]
    return "\n".join(lines)


def write_outputs(cmp: Comparison, out: Path, scenario, examples: int = 6) -> None:
    """``compare.md``, ``compare.csv``, ``compare_starts.csv`` and ``compare_paths.png`` in ``out``."""
    n = len(cmp.starts)
    with open(out / "compare.csv", "w", newline="") as f:
        keys = ["run", "key", "method", "starts", "success", "ratio_median", "ratio_mean", "ratio_p90", "ratio_max",
                "within_5pct", "optimum", "ms_per_path", "cpu_ms_per_path", "total_s", "timing", "failures"]
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in cmp.rows:
            w.writerow({"run": str(cmp.run), **{k: r[k] for k in keys if k != "run"}})
        d = cmp.decision
        w.writerow({"run": str(cmp.run), "key": "policy_decision", "method": "DDPG: one policy forward [1, 4]",
                    "ms_per_path": 1e3 * d["policy_s"], "cpu_ms_per_path": 1e3 * d["policy_cpu_s"],
                    "timing": "median per decision"})
        w.writerow({"run": str(cmp.run), "key": "replan_decision", "method": "pseudo-spectral: one re-plan",
                    "success": 100 * d["replan_success"], "ms_per_path": 1e3 * d["replan_s"],
                    "cpu_ms_per_path": 1e3 * d["replan_cpu_s"],
                    "timing": f"median per decision over {d['replans']} states"})
    b, s, r = cmp.batched, cmp.single, cmp.refs
    with open(out / "compare_starts.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["x", "y", "heading0", "tg_length", "tg_length_disc", "ddpg_outcome", "ddpg_steps", "ddpg_length",
                    "ddpg_ratio", "ddpg_single_outcome", "ddpg_single_ms", "ps_success", "ps_length", "ps_ratio", "ps_ms",
                    "psh_success", "psh_length", "psh_ratio", "psh_ms", "tg_ms"])
        for i in range(n):
            w.writerow([f"{float(cmp.starts[i, 0]):.4f}", f"{float(cmp.starts[i, 1]):.4f}", f"{float(b.headings0[i]):.6f}",
                        f"{r.tg_length[i]:.4f}", f"{r.tg_length_disc[i]:.4f}", Outcome.name(b.outcomes[i]),
                        int(b.steps[i]), f"{b.lengths[i]:.4f}", f"{b.lengths[i] / r.tg_length_disc[i]:.6f}"
                        if r.tg_length_disc[i] > 0 else "nan", Outcome.name(s.outcomes[i]), f"{1e3 * s.seconds[i]:.3f}",
                        int(r.ps_success[i]), f"{r.ps_length[i]:.4f}", f"{r.ps_length[i] / r.tg_length[i]:.6f}",
                        f"{1e3 * r.ps_seconds[i]:.3f}", int(r.psh_success[i]), f"{r.psh_length[i]:.4f}",
                        f"{r.psh_length[i] / r.tg_length[i]:.6f}", f"{1e3 * r.psh_seconds[i]:.3f}",
                        f"{1e3 * r.tg_seconds[i]:.4f}"])
    same = int(((b.outcomes == s.outcomes) & (b.steps == s.steps)).sum())
    md = [
        f"# DDPG against the reference solutions: `{cmp.run}`",
        "",
        f"    python -m pathrl.compare run={cmp.run} starts={n - len(EXTRA_STARTS)} seed={cmp.seed}",
        "",
        f"{n - len(EXTRA_STARTS)} random starts (uniform in the start square outside the zones, "
        f"`torch.Generator().manual_seed({cmp.seed})`) plus (400, 400); scenario `{scenario.name}`. "
        f"Machine: {_machine()}. Build once: tangent graph {1e3 * r.tg_build_s:.1f} ms, "
        f"pseudo-spectral NLP {1e3 * r.ps_build_s:.0f} ms.",
        "",
        markdown_table(cmp),
        "",
        "Length ratios: DDPG's flown length until it enters the goal disc (last segment cut at the disc) over the "
        "exact shortest path to the goal disc (`length_to_goal_disc`); pseudo-spectral `length` (V T, to the goal "
        "point) over the exact shortest path to the point (`length`). Ratios over successful starts only.",
        "Times: wall clock and this process's CPU time (`time.process_time`, one torch thread, IPOPT single-threaded); "
        "on a shared machine the wall time includes waiting for a core, the CPU time is the steadier number.",
        f"One path at a time and batched gave the same outcome and steps for {same} of {n} starts.",
        "",
        "Per-start data: `compare_starts.csv`; paths: `compare_paths.png`.",
    ]
    (out / "compare.md").write_text("\n".join(md) + "\n")
    plot_compare_paths(cmp, scenario, out / "compare_paths.png", examples=examples)


def example_starts(cmp: Comparison, k: int = 6) -> list[int]:
    """Starts to draw: (400, 400), the worst DDPG failure or ratio, then evenly spread others."""
    n = len(cmp.starts)
    picks = [n - 1] if n and EXTRA_STARTS and torch.allclose(cmp.starts[-1], torch.tensor(EXTRA_STARTS[0])) else []
    ok = cmp.batched.outcomes == Outcome.SUCCESS
    fails = (~ok).nonzero().flatten().tolist()
    if fails:
        picks.append(fails[0])
    ratio = _safe_div(cmp.batched.lengths, cmp.refs.tg_length_disc)
    if np.isfinite(ratio).any():
        picks.append(int(np.nanargmax(ratio)))
    for i in np.linspace(0, max(n - 2, 0), num=k).astype(int).tolist():
        if len(picks) >= k:
            break
        if i not in picks:
            picks.append(i)
    seen = []
    for i in picks:
        if i not in seen:
            seen.append(i)
    return seen[:k]


def plot_compare_paths(cmp: Comparison, scenario, path: Path, examples: int = 6) -> Path:
    """One panel a start: DDPG, pseudo-spectral (free and fixed heading) and the exact shortest path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pathrl.feasible_set import draw_world

    idx = example_starts(cmp, examples)
    cols = min(3, max(1, len(idx)))
    rows = max(1, math.ceil(len(idx) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.6 * rows), dpi=100, squeeze=False)
    (x0, x1), (y0, y1) = scenario.start_region
    pad = 0.08 * (x1 - x0)
    for ax in axes.flat[len(idx):]:
        ax.axis("off")
    r = cmp.refs
    for ax, i in zip(axes.flat, idx):
        draw_world(ax, scenario, start_region=True)
        tg = r.tg_paths[i]
        ax.plot(tg[:, 0], tg[:, 1], color="black", ls="--", lw=1.0, label="shortest path (tangent graph)")
        ax.plot(r.ps_paths[i][:, 0], r.ps_paths[i][:, 1], color="#1f77b4", lw=1.3, label="pseudo-spectral")
        if len(r.psh_paths):
            ax.plot(r.psh_paths[i][:, 0], r.psh_paths[i][:, 1], color="#17becf", lw=0.9, ls="-.",
                    label="pseudo-spectral, DDPG's heading")
        p = cmp.batched.paths[i]
        ok = int(cmp.batched.outcomes[i]) == Outcome.SUCCESS
        ax.plot(p[:, 0], p[:, 1], color="#2ca02c" if ok else "#d62728", lw=1.3, label="DDPG")
        ax.plot(p[:1, 0], p[:1, 1], "o", color="black", ms=3)
        rd = cmp.batched.lengths[i] / r.tg_length_disc[i] if ok and r.tg_length_disc[i] > 0 else math.nan
        rp = r.ps_length[i] / r.tg_length[i] if r.ps_success[i] else math.nan
        tag = f"DDPG x{rd:.3f}" if ok else f"DDPG {Outcome.name(cmp.batched.outcomes[i])}"
        ax.set_title(f"({float(cmp.starts[i, 0]):.0f}, {float(cmp.starts[i, 1]):.0f}): {tag}, PS x{_fmt(rp)}", fontsize=8)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.tick_params(labelsize=6)
    if idx:
        axes.flat[0].legend(fontsize=6, loc="upper left", framealpha=0.85)
    fig.suptitle(f"{cmp.run.name}: paths from {len(idx)} starts (length / optimum in the titles)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


SEED_METRICS = (
    ("ddpg_success", "DDPG success %", 1),
    ("ddpg_ratio_median", "DDPG length / optimum (to the goal disc), median over successes", 4),
    ("ddpg_ratio_mean", "DDPG length / optimum, mean over successes", 4),
    ("ddpg_within_5pct", "DDPG successes within 5 % of the optimum, %", 1),
    ("ps_success", "pseudo-spectral success % (initial heading free)", 1),
    ("ps_ratio_median", "pseudo-spectral length / optimum (to the point), median", 5),
    ("ps_ratio_max", "pseudo-spectral length / optimum, max", 5),
    ("psh_success", "pseudo-spectral success % (initial heading = DDPG's)", 1),
    ("ddpg_single_ms", "DDPG one path at a time, ms per path", 2),
    ("ddpg_batched_ms", "DDPG batched, ms per path", 3),
    ("ps_ms", "pseudo-spectral, ms per path", 2),
    ("ps_over_batched", "per-path cost: pseudo-spectral / batched DDPG (wall)", 0),
    ("ddpg_single_cpu_ms", "DDPG one path at a time, CPU ms per path", 2),
    ("ddpg_batched_cpu_ms", "DDPG batched, CPU ms per path", 3),
    ("ps_cpu_ms", "pseudo-spectral, CPU ms per path", 2),
    ("ps_over_batched_cpu", "per-path cost: pseudo-spectral / batched DDPG (CPU)", 0),
    ("policy_decision_us", "time per decision: policy forward, us (wall)", 1),
    ("replan_ms", "time per decision: pseudo-spectral re-plan, ms (wall)", 1),
    ("replan_over_policy", "time per decision: re-plan / policy forward (wall)", 0),
    ("replan_over_policy_cpu", "time per decision: re-plan / policy forward (CPU)", 0),
)


def write_seed_table(comps: Sequence[Comparison], names: Sequence[str], out: Path) -> None:
    """``compare.md`` and ``compare.csv`` in ``out``: each headline number per run, mean and std."""
    sums = [c.summary for c in comps]
    cmd = "python -m pathrl.compare runs=" + ",".join(str(c.run) for c in comps)
    if comps:
        cmd += f" starts={len(comps[0].starts) - len(EXTRA_STARTS)} seed={comps[0].seed}"
    head = "| metric | " + " | ".join(names) + " | mean ± std |"
    lines = [f"# DDPG against the reference solutions over {len(comps)} runs", "", f"    {cmd}", "",
             f"Machine: {_machine()}. Std: sample standard deviation over the runs (n = {len(comps)}).", "",
             head, "|" + "---|" * (len(names) + 2)]
    rows = []
    for key, label, dg in SEED_METRICS:
        vals = [s[key] for s in sums]
        finite = [v for v in vals if math.isfinite(v)]
        mean = statistics.fmean(finite) if finite else math.nan
        std = statistics.stdev(finite) if len(finite) > 1 else math.nan
        lines.append(f"| {label} | " + " | ".join(_fmt(v, dg) for v in vals) + f" | {_fmt(mean, dg)} ± {_fmt(std, dg)} |")
        rows.append({"metric": key, **{n: v for n, v in zip(names, vals)}, "mean": mean, "std": std})
    lines += ["", "Per run: " + ", ".join(f"[`{n}`]({n}/compare.md)" for n in names) + "."]
    (out / "compare.md").write_text("\n".join(lines) + "\n")
    with open(out / "compare.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["metric", *names, "mean", "std"])
        w.writeheader()
        w.writerows(rows)


# ----------------------------------------------------------------------------- CLI
@one_line_errors
def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return
    opts = {}
    known = ("run", "runs", "starts", "seed", "out", "decisions")
    for a in argv:
        if "=" not in a:
            raise ConfigError(f"{a!r}: expected key=value ({', '.join(known)})")
        k, v = a.split("=", 1)
        if k not in known:
            raise ConfigError(f"{k} is not an option of pathrl.compare ({', '.join(known)})")
        opts[k] = v
    if ("run" in opts) == ("runs" in opts):
        raise ConfigError("give run=<run dir> or runs=<dir1>,<dir2>,... (one of them)")
    kw = {"starts": _parse_int(opts.get("starts", 200), "starts", 1), "seed": _parse_int(opts.get("seed", 0), "seed"),
          "decisions": _parse_int(opts.get("decisions", 20), "decisions")}
    if "run" in opts:
        out = Path(opts["out"]) if opts.get("out") else default_out([opts["run"]])
        cmp = compare_run(opts["run"], out=out, **kw)
        print(markdown_table(cmp))
        print(f"-> {out}/compare.md, compare.csv, compare_starts.csv, compare_paths.png")
        return
    runs = [r for r in opts["runs"].split(",") if r]
    if not runs:
        raise ConfigError("runs= must list at least one run directory")
    from pathrl.evaluate import load_run

    for r in runs:  # every run dir checked before any work
        load_run(r)
    out = Path(opts["out"]) if opts.get("out") else default_out(runs)
    comps = compare_runs(runs, out=out, **kw)
    print((out / "compare.md").read_text())
    print(f"-> {out}/compare.md, compare.csv (and one folder per run)")


if __name__ == "__main__":
    main()
