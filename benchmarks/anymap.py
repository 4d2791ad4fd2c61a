"""One policy for every map (docs/anymap.md): a run of ``experiment=any_map`` on maps it never saw.

    python benchmarks/anymap.py held_out <run dir> [--maps 200] [--grid 11] [--first-seed 0]
    python benchmarks/anymap.py paper <run dir> [--grid 101] [--maps single triple random2_s5000 ...]
    python benchmarks/anymap.py throughput [--steps 200]

``held_out``: the run's ``policy.pt2`` (its exported program, map inputs included) flies the ``grid x grid`` free
starts of each of ``--maps`` seeded maps, ``random_layout(first_seed + i, 1 + i % 5)`` (seeds 0-199 by default:
below the training maps' 1,000,000 and not the evaluation map's 500,000), in the run's world and start square
with its zone radii and gaps; it prints the share of starts that reach the goal (all maps pooled, then the
median, p10 and min over maps), the median and p90 path ratio (flown to the goal disc over the exact shortest
length, the tangent graph's) of the successful starts, by number of zones, and the run's frames and minutes.
``paper``: the same on the paper's ``single`` and ``triple`` scenarios (``--maps``: scenario files or
``random<n>_s<seed>``, the map of ``scenario=random scenario.n_zones=<n> scenario.layout_seed=<seed>``).
``--last``: the actor of the run's ``checkpoints/last.pt`` (the end of the training) instead of its kept
``policy.pt2``. ``throughput``: env steps a second of :class:`~pathrl.anymap.env.AnyMapEnv` (training maps, with
and without the subgoal) beside today's :class:`~pathrl.env.PathPlanningEnv` (triple), at 128 and 4,096 agents,
random actions, episodes reset as they end (one thread; the machine's load is printed with it).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _run(run: Path, last: bool = False):
    """The run's config, scenario, reward and policy: ``policy.pt2`` (the kept policy), or with ``last`` the
    actor of ``checkpoints/last.pt`` (the networks at the end of the training)."""
    from pathrl.build import make_agent, make_eval_env, make_reward, make_scenario
    from pathrl.run_dir import RunDir

    rd = RunDir(run)
    cfg = rd.load_config()
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    if not last:
        return cfg, scenario, reward, rd.load_policy()
    agent = make_agent(cfg.agent, make_eval_env(cfg, scenario, reward, 1))
    agent.load_state_dict(rd.load_checkpoint())
    return cfg, scenario, reward, agent.policy.eval()


def _env_kwargs(cfg) -> dict:
    keys = ("speed", "dt", "max_turn_deg", "max_steps", "smart_heading", "initial_heading", "heading_inflate")
    return {k: cfg.env[k] for k in keys}


def _frames_minutes(run: Path) -> str:
    rows = {}
    for name in ("time/elapsed_s", "time/total_s"):
        path = run / "metrics" / "scalars" / f"{name}.csv"
        if path.is_file():
            with path.open() as f:
                last = list(csv.reader(f))[-1]
            rows[name] = (int(float(last[0])), float(last[1]))
    parts = [f"{k}: frame {v[0]:,}, {v[1] / 60:.1f} min" for k, v in rows.items()]
    return "; ".join(parts) or "(no time metrics)"


def _report(label: str, results) -> None:
    from pathrl.outcomes import Outcome

    codes = np.concatenate([r.outcomes for r in results])
    ratios = np.concatenate([r.ratios for r in results])
    per_map = np.array([r.success for r in results]) * 100
    ok = ratios[np.isfinite(ratios)]
    fails = {Outcome.name(c): int((codes == c).sum()) for c in (2, 3, 4)}
    print(
        f"{label}: {len(results)} maps, {len(codes):,} starts: success {100 * (codes == Outcome.SUCCESS).mean():.2f} % "
        f"(per map: median {np.median(per_map):.1f}, p10 {np.percentile(per_map, 10):.1f}, min {per_map.min():.1f}); "
        f"failures {fails}; path ratio median {np.median(ok):.4f}, p90 {np.percentile(ok, 90):.4f}"
    )


def held_out(args) -> None:
    from pathrl.anymap.build import check_any_map, layout_keys
    from pathrl.anymap.evaluate import evaluate_maps
    from pathrl.anymap.layouts import layout_scenario

    cfg, template, reward, policy = _run(Path(args.run), args.last)
    c = check_any_map(cfg)
    seeds = [args.first_seed + i for i in range(args.maps)]
    train_lo = c["first_seed"]
    clash = [s for s in seeds if train_lo <= s < train_lo + c["maps"] or s == cfg.scenario.get("layout_seed")]
    if clash:
        raise SystemExit(f"held-out seeds {clash[:3]}... are training or evaluation maps")
    zones = [1 + i % 5 for i in range(args.maps)]
    maps = [layout_scenario(s, n, template, **layout_keys(cfg)) for s, n in zip(seeds, zones)]
    t0 = time.perf_counter()
    results = evaluate_maps(policy, maps, reward, args.grid, c["max_zones"], **_env_kwargs(cfg))
    print(f"{args.run}: {_frames_minutes(Path(args.run))}; evaluated in {time.perf_counter() - t0:.0f} s")
    _report(f"held-out seeds {seeds[0]}-{seeds[-1]}, grid {args.grid}", results)
    for n in range(1, 6):
        _report(f"  {n} zone(s)", [r for r, k in zip(results, zones) if k == n])
    worst = sorted(results, key=lambda r: r.success)[:5]
    print("  worst maps: " + ", ".join(f"{r.name} {100 * r.success:.1f} %" for r in worst))


def paper(args) -> None:
    from pathrl.anymap.build import check_any_map, layout_keys
    from pathrl.anymap.evaluate import evaluate_maps
    from pathrl.anymap.layouts import layout_scenario
    from pathrl.config import load_group
    from pathrl.scenario import Scenario

    cfg, template, reward, policy = _run(Path(args.run), args.last)
    c = check_any_map(cfg)
    for name in args.maps:
        if name.startswith("random"):  # random<n>_s<seed>: scenario=random scenario.n_zones=n scenario.layout_seed=seed
            n, seed = (int(v) for v in name[len("random") :].split("_s"))
            sc = layout_scenario(seed, n, template, **layout_keys(cfg))
        else:
            sc = Scenario.from_config(load_group("scenario", name))
        results = evaluate_maps(policy, [sc], reward, args.grid, c["max_zones"], **_env_kwargs(cfg))
        _report(f"{name}, grid {args.grid}", results)


def throughput(args) -> None:
    from pathrl.anymap.build import make_any_map_env
    from pathrl.build import make_reward, make_scenario
    from pathrl.config import compose
    from pathrl.env import make_env

    torch.set_num_threads(1)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; one thread")
    for n in (128, 4096):
        timings = {}
        for label in ("PathPlanningEnv triple", "AnyMapEnv", "AnyMapEnv subgoal=false"):
            if label.startswith("Path"):
                env = make_env("triple", "apf_delta", num_envs=n, seed=0)
            else:
                cfg = compose(
                    ["experiment=any_map", f"any_map.maps={args.maps}", f"any_map.subgoal={'false' not in label}"]
                )
                sc = make_scenario(cfg)
                env = make_any_map_env(cfg, sc, make_reward(cfg, sc), seed=0, num_envs=n)
            env.rollout(5, break_when_any_done=False)
            t0 = time.perf_counter()
            env.rollout(args.steps, break_when_any_done=False)
            timings[label] = (time.perf_counter() - t0) / args.steps
        base = timings["PathPlanningEnv triple"]
        print(f"{n} agents: " + "; ".join(
            f"{k} {1e3 * v:.2f} ms a step ({n / v:,.0f} frames/s, {v / base:.1f}x)" for k, v in timings.items()
        ))  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    h = sub.add_parser("held_out")
    h.add_argument("run")
    h.add_argument("--maps", type=int, default=200)
    h.add_argument("--grid", type=int, default=11)
    h.add_argument("--first-seed", type=int, default=0)
    h.add_argument("--last", action="store_true", help="checkpoints/last.pt's actor instead of policy.pt2")
    q = sub.add_parser("paper")
    q.add_argument("run")
    q.add_argument("--grid", type=int, default=101)
    q.add_argument("--maps", nargs="+", default=["single", "triple"], help="scenario names or random<n>_s<seed>")
    q.add_argument("--last", action="store_true", help="checkpoints/last.pt's actor instead of policy.pt2")
    t = sub.add_parser("throughput")
    t.add_argument("--steps", type=int, default=200)
    t.add_argument("--maps", type=int, default=512, help="the training maps of the AnyMapEnv measured")
    args = p.parse_args()
    torch.set_num_threads(1)
    {"held_out": held_out, "paper": paper, "throughput": throughput}[args.what](args)


if __name__ == "__main__":
    main()
