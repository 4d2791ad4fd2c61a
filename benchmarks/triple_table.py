"""The three-zone table of docs/results.md from finished run directories.

    python benchmarks/triple_table.py logs/official/spec_s0 logs/official/spec_s1 ...

For each run: seed, final coverage (``feasible_set.json``), the deterministic path of
``policy.pt2`` from (400, 400) re-flown in the run's env (outcome, steps, length over the exact
shortest path to the goal disc, and whether it crosses the passage: the segment between the
facing points of the zones at (0, 0) and (200, -400)), the training time (``time/total_s``: the training loop
with its periodic
evaluations) and updates (``metrics/``). Then the mean and sample std of the coverage over the runs of each group (the
run directory's name without ``_s<seed>``).
"""

from __future__ import annotations

import json
import re
import statistics
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from pathrl.baselines.tangent_graph import shortest_path
from pathrl.build import make_env, make_reward, make_scenario
from pathrl.compare import flown_lengths
from pathrl.feasible_set import fly
from pathrl.rewards import Outcome

START = (400.0, 400.0)


def crosses(path: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the polyline ``path`` [T, 2] crosses the segment ``a -> b`` (proper intersection)."""

    def side(p, q, r):  # sign of the turn p -> q -> r, r [..., 2]
        return np.sign(
            (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
        )

    p0, p1 = path[:-1], path[1:]
    return bool(((side(a, b, p0) * side(a, b, p1) < 0) & (side(p0, p1, a) * side(p0, p1, b) < 0)).any())


def passage_gate(scenario) -> tuple[np.ndarray, np.ndarray]:
    """The passage between the first two zones: the segment between their facing points."""
    (c0x, c0y, r0), (c1x, c1y, r1) = scenario.zones[0], scenario.zones[1]
    c0, c1 = np.array([c0x, c0y]), np.array([c1x, c1y])
    u = (c1 - c0) / np.linalg.norm(c1 - c0)
    return c0 + r0 * u, c1 - r1 * u


def last(run: Path, name: str) -> tuple[int, float] | None:
    """(frames, value) of a metric's last row in ``run``, or None without the metric."""
    f = run / "metrics" / "scalars" / f"{name}.csv"
    if not f.is_file():
        return None
    frames, value = f.read_text().strip().splitlines()[-1].split(",")
    return int(float(frames)), float(value)


def row(run: Path) -> dict:
    cfg = OmegaConf.load(run / ".hydra" / "config.yaml")
    fs = json.loads((run / "feasible_set.json").read_text())
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=1, seed=0)
    policy = torch.export.load(str(run / "policy.pt2")).module()
    with torch.no_grad():
        outcome, steps, _, paths, _ = fly(policy, env, torch.tensor([START]))
    n = int(steps[0])
    path = paths[: n + 1, 0].numpy().astype(np.float64)
    gate = passage_gate(scenario)
    success = Outcome.name(int(outcome[0])) == "success"
    length = float(flown_lengths(paths, steps, outcome, scenario.goal, scenario.goal_radius)[0])  # as pathrl.compare
    opt = shortest_path(START, scenario).length_to_goal_disc

    total, updates = last(run, "time/total_s"), last(run, "train/updates")
    return {
        "run": run.name,
        "seed": int(cfg.seed),
        "coverage": fs["coverage"],
        "outcome": Outcome.name(int(outcome[0])),
        "steps": n,
        "ratio": length / opt if success else None,
        "passage": crosses(path, *gate),
        "train_s": None if total is None else round(total[1]),
        "updates": None if updates is None else int(updates[1]),
        "frames": None if total is None else total[0],
    }


def main() -> None:
    runs = [Path(a) for a in sys.argv[1:]]
    rows = [row(r) for r in runs]
    print(
        "| run | seed | coverage | from (400, 400) | steps | length / optimum | through the passage | training "
        "| updates |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.3f}"
        print(
            f"| {r['run']} | {r['seed']} | {r['coverage']:.2f} % | {r['outcome']} | {r['steps']} | {ratio} | "
            f"{'yes' if r['passage'] else 'no'} | {r['train_s']} s | {r['updates']} |"
        )
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(re.sub(r"_s\d+$", "", r["run"]), []).append(r)
    print()
    for g, rs in groups.items():
        cov = [r["coverage"] for r in rs]
        ok = sum(r["outcome"] == "success" for r in rs)
        through = sum(r["outcome"] == "success" and r["passage"] for r in rs)
        sd = statistics.stdev(cov) if len(cov) > 1 else 0.0
        t = [r["train_s"] for r in rs if r["train_s"] is not None]
        print(
            f"{g}: coverage {statistics.mean(cov):.2f} ± {sd:.2f} % over {len(rs)} runs; from (400, 400): "
            f"{ok}/{len(rs)} success, {through}/{len(rs)} through the passage; training {statistics.mean(t):.0f} s mean"
        )


if __name__ == "__main__":
    main()
