"""The default on any map: train on each map and seed, then report what a user gets (docs/results.md, "Every map").

    python benchmarks/every_map.py run --tag triple --seeds 5000 5001 5002 5003 5004 -- scenario=triple
    python benchmarks/every_map.py run --tag random4_l11 --seeds 5000 -- scenario=random scenario.n_zones=4 \\
        scenario.layout_seed=11
    python benchmarks/every_map.py report logs/every_map/triple_s5000 logs/every_map/triple_s5001 ...

``run`` trains ``python -m pathrl.train <overrides> seed=<s>`` one run after the other (``--jobs 2``: two at a
time) into ``logs/every_map/<tag>_s<seed>``, with ``logging.progress=false``. ``report`` prints, per run: the
final grid's coverage (``feasible_set.json``, ``evaluation.grid`` x ``evaluation.grid`` starts), the share of
5,000 held-out random starts (seed 777, not a training seed) the kept policy (``policy.pt2``) reaches, the
median and p90 of the successful random starts' path over the exact shortest one (the tangent graph, to the
goal disc), on maps with the zone at (0, 0) and the goal at (-200, -400) the path from (400, 400) (through the
passage between the first two zones or not, its ratio), the training frames and seconds (``time/elapsed_s``:
collection, updates and the periodic evaluations) and the command's wall clock; then the median and range of
each over the runs of a tag.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "logs" / "every_map"
HELD_OUT = 5000  # random starts, drawn with seed 777 (pathrl.compare.random_starts)
PASSAGE_START = (400.0, 400.0)


def train(tag: str, seed: int, overrides: list[str]) -> None:
    run = OUT / f"{tag}_s{seed}"
    if (run / "policy.pt2").is_file():
        print(f"{run}: done already", flush=True)
        return
    cmd = [sys.executable, "-m", "pathrl.train", *overrides, f"seed={seed}", "logging.progress=false"]
    cmd.append(f"hydra.run.dir={run}")
    t0 = time.perf_counter()
    log = OUT / f"{tag}_s{seed}.log"
    with log.open("w") as f:
        rc = subprocess.call(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - t0
    if rc == 0:
        (run / "wall_s.txt").write_text(f"{wall:.2f}\n")
    print(f"{run}: rc {rc}, {wall:.1f} s", flush=True)


def row(run: Path) -> dict:
    from benchmarks.triple_table import crosses, last, passage_gate
    from pathrl.baselines.tangent_graph import TangentGraph
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.compare import flown_lengths, random_starts
    from pathrl.feasible_set import fly
    from pathrl.metrics import optimum_lengths, path_ratios
    from pathrl.outcomes import Outcome

    cfg = OmegaConf.load(run / ".hydra" / "config.yaml")
    fs = json.loads((run / "feasible_set.json").read_text())
    scenario = make_scenario(cfg)
    policy = torch.export.load(str(run / "policy.pt2")).module()
    starts = random_starts(scenario, HELD_OUT, seed=777, extra=[])
    env = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=len(starts), seed=0)
    with torch.no_grad():
        outcome, steps, _, paths, _ = fly(policy, env, starts)
    codes = outcome.numpy()
    flown = flown_lengths(paths, steps, outcome, scenario.goal, scenario.goal_radius)
    graph = TangentGraph(scenario)
    ratio = path_ratios(np.asarray(flown), optimum_lengths(graph, starts), codes)
    ok = ratio[~np.isnan(ratio)]
    out = {
        "run": run.name,
        "map": scenario.name,
        "zones": len(scenario.zones),
        "seed": int(cfg.seed),
        "grid": fs["coverage"],
        "grid_fail": sum(v for k, v in fs["counts"].items() if k != "success"),
        "random": 100.0 * float((codes == Outcome.SUCCESS).mean()),
        "median": float(np.median(ok)) if len(ok) else float("nan"),
        "p90": float(np.percentile(ok, 90)) if len(ok) else float("nan"),
        "frames": None,
        "train_s": None,
        "wall_s": None,
        "passage": None,
    }
    elapsed = last(run, "time/elapsed_s")
    if elapsed is not None:
        out["frames"], out["train_s"] = elapsed
    wall = run / "wall_s.txt"
    if wall.is_file():
        out["wall_s"] = float(wall.read_text())
    z = scenario.zones
    if len(z) >= 2 and tuple(z[0]) == (0.0, 0.0, 240.0) and not scenario.inside_zone(torch.tensor([PASSAGE_START])):
        one = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=1, seed=0)
        with torch.no_grad():
            o, s, _, p, _ = fly(policy, one, torch.tensor([PASSAGE_START]))
        path = p[: int(s[0]) + 1, 0].numpy().astype(np.float64)
        through = crosses(path, *passage_gate(scenario))
        if int(o[0]) == Outcome.SUCCESS:
            length = float(flown_lengths(p, s, o, scenario.goal, scenario.goal_radius)[0])
            best = graph.query(PASSAGE_START).length_to_goal_disc
            out["passage"] = f"{'passage' if through else 'around'} {length / best:.3f}"
        else:
            out["passage"] = Outcome.name(int(o[0]))
    return out


def spread(rs: list[dict], key: str, spec: str) -> str:
    """The median [min, max] of ``key`` over the rows ``rs``."""
    v = [r[key] for r in rs if r[key] is not None]
    if not v:
        return "-"
    return f"{format(statistics.median(v), spec)} [{format(min(v), spec)}, {format(max(v), spec)}]"


def fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def cached_row(run: Path) -> dict:
    """:func:`row`, kept in ``<run>/every_map.json`` (the held-out starts' optimum takes a while)."""
    cache = run / "every_map.json"
    if cache.is_file() and cache.stat().st_mtime >= (run / "policy.pt2").stat().st_mtime:
        return json.loads(cache.read_text())
    out = row(run)
    cache.write_text(json.dumps(out))
    return out


def report(runs: list[Path]) -> None:
    rows = [cached_row(r) for r in runs]
    print(
        "| run | zones | grid coverage (failures) | held-out random starts | median / p90 path | from (400, 400) | "
        "frames | training s | command s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['run']} | {r['zones']} | {r['grid']:.2f} % ({r['grid_fail']}) | {r['random']:.2f} % | "
            f"{r['median']:.3f} / {r['p90']:.3f} | {r['passage'] or '-'} | {fmt(r['frames'], ',')} | "
            f"{fmt(r['train_s'], '.0f')} | {fmt(r['wall_s'], '.0f')} |"
        )
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(re.sub(r"_s\d+$", "", r["run"]), []).append(r)
    print()
    for g, rs in groups.items():
        print(
            f"{g} ({len(rs)} runs), median [min, max]: grid {spread(rs, 'grid', '.2f')} %, "
            f"random {spread(rs, 'random', '.2f')} %, median path {spread(rs, 'median', '.3f')}, "
            f"p90 {spread(rs, 'p90', '.3f')}, frames {spread(rs, 'frames', ',')}, "
            f"training {spread(rs, 'train_s', '.0f')} s, command {spread(rs, 'wall_s', '.0f')} s"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run")
    r.add_argument("--tag", required=True)
    r.add_argument("--seeds", type=int, nargs="+", required=True)
    r.add_argument("--jobs", type=int, default=1)
    r.add_argument("overrides", nargs="*")
    p = sub.add_parser("report")
    p.add_argument("runs", nargs="+", type=Path)
    args = ap.parse_args()
    if args.what == "run":
        OUT.mkdir(parents=True, exist_ok=True)
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda s: train(args.tag, s, args.overrides), args.seeds))
    else:
        sys.path.insert(0, str(ROOT))
        report(args.runs)


if __name__ == "__main__":
    main()
