r"""Success from any start heading: policies trained with and without ``env.random_heading_share``, against the
smart heading and against the feasible starts.

    .venv/bin/python benchmarks/refine_heading.py map=single n=1000 \
        runs=logs/refine/single_s0,logs/refine/single_rh50_s0

``n`` random starts (uniform over the start region, outside every zone and the goal disc; seed ``seed``), each
with a uniform random heading. Every run's policy flies from each start with that heading and with the smart
heading. A start is *feasible* (with its random heading) where any policy reaches the goal from it, else where
any minimum-time solve with the heading fixed succeeds (seeds: tangent graph, straight line), else where a
dense search over the first turns does: ``k = 1..24`` steps at the full turn left or right (up to 360 deg),
then each policy from there.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
import torch

torch.set_num_threads(1)


def first_turns(planner, starts: np.ndarray, heads: np.ndarray, max_k: int = 24):
    """The states after ``k`` full turns left or right (``k = 1..max_k``) that no step of which ends the path:
    ``(index of the start, x, y, phi, k)`` rows."""
    from pathrl import dynamics
    from pathrl.outcomes import Outcome

    sc = planner.scenario
    out = []
    for sign in (-1.0, 1.0):
        x = torch.tensor(starts[:, 0], dtype=torch.float32)
        y = torch.tensor(starts[:, 1], dtype=torch.float32)
        phi = torch.tensor(heads, dtype=torch.float32)
        alive = torch.ones(len(starts), dtype=torch.bool)
        for k in range(1, max_k + 1):
            a = torch.full_like(phi, sign * planner.max_turn)
            x1, y1, phi, dx, dy, _ = dynamics.step(x, y, phi, a, planner.step_length, planner.max_turn)
            code = dynamics.classify(
                sc, torch.stack((x, y), 1), torch.stack((x1, y1), 1), torch.full_like(x, float(k)), planner.max_steps
            )
            alive &= code == Outcome.RUNNING
            x, y = x1, y1
            for i in torch.nonzero(alive).flatten().tolist():
                out.append((i, float(x[i]), float(y[i]), float(phi[i]), k))
    return out


def main(argv: list[str]) -> None:
    from pathrl.plan import Planner

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from refine import random_starts

    args = dict(a.split("=", 1) for a in argv)
    runs = args["runs"].split(",")
    n = int(args.get("n", 1000))
    planners = [Planner.from_run(r, backend="c") for r in runs]
    sc = planners[0].scenario
    rng = np.random.default_rng(int(args.get("seed", 0)))
    starts = random_starts(sc, n, rng)
    heads = rng.uniform(-math.pi, math.pi, n)
    t0 = time.perf_counter()
    rand_ok, smart_ok = [], []
    for p in planners:
        rand_ok.append(p(starts, headings0=heads, reference=False).success)
        smart_ok.append(p(starts, reference=False).success)
    feasible = np.logical_or.reduce(rand_ok)
    how = np.array(["policy" if f else "" for f in feasible], dtype=object)
    ps = planners[0].pseudo_spectral()
    for i in np.flatnonzero(~feasible):
        for seed in ("tangent", "line"):
            if ps.solve(starts[i], float(heads[i]), seed=seed).success:
                feasible[i], how[i] = True, f"solve ({seed})"
                break
    rest = np.flatnonzero(~feasible)
    if rest.size:
        states = first_turns(planners[0], starts[rest], heads[rest])
        if states:
            pos = np.array([[s[1], s[2]] for s in states])
            phi = np.array([s[3] for s in states])
            for p in planners:
                ok = p(pos, headings0=phi, reference=False).success
                for (j, *_), good in zip(states, ok):
                    if good and not feasible[rest[j]]:
                        feasible[rest[j]], how[rest[j]] = True, "first turns + policy"
    wall = time.perf_counter() - t0
    name = args.get("map", sc.name)
    print(
        f"{name}: {n} starts, random headings: feasible {int(feasible.sum())} "
        f"({', '.join(f'{k} {int((how == k).sum())}' for k in dict.fromkeys(how[feasible]))}); "
        f"{wall:.0f} s, load {os.getloadavg()[0]:.1f}"
    )
    print("| map | policy | success, random heading % | of the feasible starts % | success, smart heading % |")
    print("|---|---|---|---|---|")
    for r, ro, so in zip(runs, rand_ok, smart_ok):
        print(f"| {name} | `{r}` | {100 * ro.mean():.1f} | {100 * ro[feasible].mean():.1f} | {100 * so.mean():.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
