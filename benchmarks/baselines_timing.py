"""Timing of the reference solutions (SPEC section 8): tangent graph and pseudo-spectral planner.

Prints, for the ``single`` and ``triple`` scenarios: the tangent graph's build
time and ms per query (over ``--queries`` random starts), and the
pseudo-spectral planner's build time, ms per solve (median, over ``--solves``
random starts; whole query and IPOPT alone), success rate and length relative
to the tangent-graph optimum. Starts are uniform in the scenario's start square
outside every zone, from a seeded generator.

Usage::

    .venv/bin/python benchmarks/baselines_timing.py [--solves 20] [--queries 2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np
import torch

from pathrl.baselines import TangentGraph
from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner
from pathrl.config import load_group
from pathrl.scenario import Scenario


def random_starts(sc: Scenario, n: int, rng: np.random.Generator) -> np.ndarray:
    (x0, x1), (y0, y1) = sc.start_region
    out = []
    while len(out) < n:
        p = rng.uniform((x0, y0), (x1, y1))
        if all(math.hypot(p[0] - cx, p[1] - cy) >= r for cx, cy, r in sc.zones):
            out.append(p)
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solves", type=int, default=20)
    ap.add_argument("--queries", type=int, default=2000)
    ap.add_argument("--nodes", type=int, default=121)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(f"python {platform.python_version()}, {platform.machine()}, seed {args.seed}, nodes {args.nodes}")
    for name in ("single", "triple"):
        sc = Scenario.from_config(load_group("scenario", name))
        rng = np.random.default_rng(args.seed)

        t = time.perf_counter()
        graph = TangentGraph(sc)
        build_ms = (time.perf_counter() - t) * 1e3
        starts = random_starts(sc, args.queries, rng)
        t = time.perf_counter()
        tg = [graph.query(s) for s in starts]
        per_query = (time.perf_counter() - t) / len(starts) * 1e3
        lens = np.array([p.length for p in tg])
        print(
            f"[{name}] tangent graph: build {build_ms:.2f} ms, {per_query:.3f} ms/query "
            f"over {len(starts)} starts (feasible {np.isfinite(lens).mean():.0%}, "
            f"length median {np.median(lens):.1f})"
        )

        t = time.perf_counter()
        planner = PseudoSpectralPlanner(sc, nodes=args.nodes)
        build_ms = (time.perf_counter() - t) * 1e3
        starts = random_starts(sc, args.solves, rng)
        res = [planner.solve(s) for s in starts]
        ms = np.array([r.solve_time_s for r in res]) * 1e3
        ip = np.array([r.ipopt_time_s for r in res]) * 1e3
        ok = np.array([r.success for r in res])
        rel_all = np.array([r.length / r.guess_length - 1.0 for r in res])
        euclid = np.linalg.norm(starts - np.asarray(sc.goal), axis=-1)
        detour = np.array([r.guess_length for r in res]) > euclid + 1e-9  # no line of sight to the goal
        rel = rel_all[ok]
        rel_detour = rel_all[ok & detour]
        iters = np.array([r.iterations for r in res])
        print(
            f"[{name}] pseudo-spectral: build {build_ms:.0f} ms (once, builds={planner.builds}); "
            f"{len(res)} solves: median {np.median(ms):.1f} ms (min {ms.min():.1f}, max {ms.max():.1f}), "
            f"IPOPT alone median {np.median(ip):.1f} ms, iterations median {np.median(iters):.0f}"
        )
        if ok.any():
            print(
                f"[{name}] pseudo-spectral: success {ok.mean():.0%}; length / tangent-graph length - 1: "
                f"median {np.median(rel):+.2e}, min {rel.min():+.2e}, max {rel.max():+.2e}"
            )
            if rel_detour.size:
                print(
                    f"[{name}] pseudo-spectral: the {detour.sum()} starts without line of sight: "
                    f"length / tangent-graph length - 1 median {np.median(rel_detour):+.2e}, "
                    f"max {rel_detour.max():+.2e}"
                )
        else:
            print(f"[{name}] pseudo-spectral: success 0%")
        bad = [(s.round(1).tolist(), r.status) for s, r in zip(starts, res) if not r.success]
        if bad:
            print(f"[{name}] failures: {bad}")


if __name__ == "__main__":
    main()
