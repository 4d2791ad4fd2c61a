"""Where a batched rollout's time goes: the policy, the step, the outcome tests, the rest (8,192 starts, one thread).

    .venv/bin/python benchmarks/plan_speed_profile.py [run=<run dir>]

Each part of :meth:`pathrl.plan.Planner.rollout` (``torch`` and ``onnx``) is timed by a wrapper (the best of 3
rollouts); the policy's rate in GFLOP/s (the three layers' multiply-adds of every row flown, hidden 128 x 128) is
printed beside the rate of one ``[8192, 128] x [128, 128]`` product on this core at this moment: what bounds
batched planning.
"""

from __future__ import annotations

import sys
import time

import torch

import pathrl.plan.planner as planner_module
from pathrl.build import make_scenario
from pathrl.compare.starts import random_starts
from pathrl.plan import Planner
from pathrl.run_dir import RunDir


class Timed:
    """``fn`` with the seconds of its calls added to ``acc[name]``."""

    def __init__(self, acc: dict, name: str, fn) -> None:
        self.acc, self.name, self.fn = acc, name, fn

    def __call__(self, *args, **kwargs):
        t = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.acc[self.name] += time.perf_counter() - t
        return out


def profile(planner: Planner, starts: torch.Tensor) -> tuple[float, dict, int]:
    planner.rollout(starts)  # warm-up
    best = None
    policy, step, outcomes = planner.policy, planner_module.dynamics.step, planner._outcomes
    for _ in range(3):
        acc = {"policy": 0.0, "step": 0.0, "outcomes": 0.0}
        planner.policy, planner._outcomes = Timed(acc, "policy", policy), Timed(acc, "outcomes", outcomes)
        planner_module.dynamics.step = Timed(acc, "step", step)
        try:
            t = time.perf_counter()
            res = planner.rollout(starts)
            total = time.perf_counter() - t
        finally:
            planner.policy, planner._outcomes, planner_module.dynamics.step = policy, outcomes, step
        if best is None or total < best[0]:
            best = (total, acc, int(res[1].sum()))
    return best


def main() -> None:
    torch.set_num_threads(1)
    run = next((a[4:] for a in sys.argv[1:] if a.startswith("run=")), "logs/prof32")
    rd = RunDir(run)
    sc = make_scenario(rd.load_config())
    many = random_starts(sc, 8192, seed=1, extra=())
    flop_row = 2 * (13 * 128 + 128 * 128 + 128)
    for backend in ("torch", "onnx"):
        total, acc, rows = profile(Planner.from_run(rd, backend=backend), many)
        rest = total - sum(acc.values())
        print(
            f"{backend}: rollout {total:.3f} s = {1e6 * total / len(many):.0f} us a path; policy {acc['policy']:.3f} s "
            f"({100 * acc['policy'] / total:.0f} %, {rows} rows, {rows * flop_row / acc['policy'] / 1e9:.1f} GFLOP/s), "
            f"step {acc['step']:.3f} s, outcomes {acc['outcomes']:.3f} s, the rest {rest:.3f} s"
        )
    a, w = torch.randn(8192, 128), torch.randn(128, 128)
    for _ in range(3):
        a @ w
    t, n = time.perf_counter(), 50
    for _ in range(n):
        a @ w
    rate = 2 * 8192 * 128 * 128 * n / (time.perf_counter() - t) / 1e9
    print(f"one [8192, 128] x [128, 128] product: {rate:.1f} GFLOP/s")


if __name__ == "__main__":
    main()
