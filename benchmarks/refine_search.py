"""Find starts heading into a zone where the tangent-graph seed fails and the policy's seed solves (for
tests/test_refine.py): random starts near the zone of a run's world, the heading pointing near the zone's centre.

    .venv/bin/python benchmarks/refine_search.py run=tests/data/refine_single n=200
"""

from __future__ import annotations

import math
import sys

import numpy as np
import torch

torch.set_num_threads(1)


def main(argv: list[str]) -> None:
    from pathrl.plan import Planner
    from pathrl.plan.refine import policy_seed

    args = dict(a.split("=", 1) for a in argv)
    planner = Planner.from_run(args["run"], backend="c")
    sc, ps = planner.scenario, planner.pseudo_spectral()
    rng = np.random.default_rng(int(args.get("seed", 0)))
    found = 0
    for _ in range(int(args.get("n", 200))):
        cx, cy, r = sc.zones[rng.integers(len(sc.zones))]
        ang = rng.uniform(-math.pi, math.pi)
        d = r + rng.uniform(5.0, 120.0)
        s = np.array([cx + d * math.cos(ang), cy + d * math.sin(ang)])
        s = np.round(s, 1)
        h0 = round(math.degrees(ang + math.pi + rng.uniform(-0.6, 0.6)), 1)  # roughly at the centre
        try:
            flown = planner([s.tolist()], headings0=math.radians(h0))
        except Exception:
            continue
        if not flown.success[0]:
            continue
        tan = ps.solve(s, math.radians(h0), seed="tangent")
        if tan.success:
            continue
        seed = policy_seed(flown.paths[0], float(flown.headings0[0]), sc.goal, sc.goal_radius)
        pol = ps.solve(s, float(flown.headings0[0]), seed=seed)
        print(
            f"start={s.tolist()} heading0={h0} tangent={tan.status} policy={pol.status} {pol.success} "
            f"length={pol.length:.2f} bound={pol.guess_length:.2f} flown={flown.lengths[0]:.2f}",
            flush=True,
        )
        found += pol.success
    print(f"{found} found")


if __name__ == "__main__":
    main(sys.argv[1:])
