"""The turn-seed retry of ``refine=ocp`` on the starts where the policy and tangent seeds both fail.

Reads :mod:`benchmarks.refine` result files (every start's three solves) and, for each feasible start (the policy
reached the goal or a seed solved) where neither the policy's seed nor the tangent-graph seed solved (what
``refine=ocp`` with ``retry=false`` returns as failed), solves the turn seeds
(:meth:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner.turn_seeds`: a full-rate first turn to either side
for 1-4 s, then the tangent-graph path; what ``retry=true`` adds). For every start it also checks whether both
full-rate arcs from the start (left and right, the tightest the continuous vehicle can turn) enter the same zone
(deeper than 1 unit) within a quarter turn (``blocked``; ``solved``: blocked starts that a solve solved all the
same, 0 where the check holds): the discrete vehicle turns 15 deg before its first 10-unit step and can clear a
zone that the continuous one, heading exactly ``heading0``, cannot. Where the retry fails too, the policy's seed
is solved once more with the initial heading free within +-7.5 deg (half a step's turn,
``solve(heading_tol=)``), to show whether the fixed heading is what blocks it.

    .venv/bin/python benchmarks/refine_retry.py table=logs/refine/bench_single.json,logs/refine/bench_triple.json

The turn seeds are also solved from the starts that nothing reached (a search over the first turns): where one
succeeds the start is feasible (``found``). Prints one line per map and heading: feasible starts, ``p|t ok%``
(policy then tangent, no retry), ``+turn ok%``
(with the retry), the failures left and how many of them are ``blocked``, how many solve with the 7.5 deg
slack, ``ok% unblocked`` (the retry's share over the feasible starts that are not blocked) and the retry's median
seconds per start it ran on (the other starts' solves are unchanged). Writes ``out`` (JSON).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

torch.set_num_threads(1)

SEEDS = ("policy", "tangent", "line")
SLACK = math.radians(7.5)


def blocked(sc, start, h0: float, speed: float, rate: float, points: int = 600, depth: float = 1.0) -> bool:
    """Both full-rate arcs from ``start`` at ``h0`` enter the same zone, deeper than ``depth`` units, within a
    quarter turn (a check that the continuous vehicle cannot turn away in time, not a proof: the NLP's chords and
    trapezoidal rule are a hair more permissive, an arc that grazes a zone by 0.06 units was solved;
    ``blocked_solved`` counts where a solve contradicts it)."""
    if not sc.zones:
        return False
    cen = np.asarray([z[:2] for z in sc.zones], dtype=np.float64)
    rad = np.asarray([z[2] for z in sc.zones], dtype=np.float64) - depth
    radius = speed / rate
    t = np.linspace(0.0, 0.5 * math.pi / rate, points)
    hit = []
    for side in (1.0, -1.0):
        ph = h0 + side * rate * t
        xy = np.asarray(start) + side * radius * np.stack((np.sin(ph) - math.sin(h0), math.cos(h0) - np.cos(ph)), -1)
        hit.append((np.linalg.norm(xy[:, None] - cen[None], axis=-1) < rad).any(0))
    return bool((hit[0] & hit[1]).any())


def run(res: dict) -> tuple[list[dict], dict]:
    from pathrl.plan import Planner
    from pathrl.plan.refine import _solve_one, policy_seed

    lines, detail = [], {}
    for name, m in res.items():
        planner = Planner.from_run(m["run"], backend="c")
        sc, ps = planner.scenario, planner.pseudo_spectral()
        for mode, d in m["modes"].items():
            rows = d["rows"]
            ok = {s: np.array([r[s]["success"] for r in rows]) for s in SEEDS}
            pol = np.array([r["policy_outcome"] == "success" for r in rows])
            feasible = pol | ok["policy"] | ok["tangent"] | ok["line"]
            pt = ok["policy"] | ok["tangent"]
            blk = np.array([blocked(sc, r["start"], r["heading0"], ps.speed, ps.max_rate) for r in rows])
            retry_ok = pt.copy()
            secs, slack_ok, fails, found = [], 0, [], 0
            for i in np.flatnonzero(~pt):  # the infeasible starts too: the turn seeds are a search over first turns
                r = rows[i]
                t0 = time.perf_counter()
                got = _solve_one(ps, (np.asarray(r["start"]), r["heading0"], [], "first", True))
                secs.append(time.perf_counter() - t0)
                retry_ok[i] = got["success"]
                if not feasible[i]:
                    found += int(got["success"])
                    feasible[i] = got["success"]
                    if not got["success"]:
                        continue
                item = {"start": r["start"], "heading0": r["heading0"], "blocked": bool(blk[i])}
                item.update(turn=got["success"], length=got.get("length") if got["success"] else None)
                if not got["success"]:
                    seed = None
                    if pol[i]:
                        flown = planner(np.asarray([r["start"]]), headings0=np.asarray([r["heading0"]]))
                        seed = policy_seed(flown.paths[0], r["heading0"], sc.goal, sc.goal_radius)
                    s = ps.solve(r["start"], r["heading0"], seed=seed or "tangent", heading_tol=SLACK)
                    item["slack_7.5deg"] = bool(s.success)
                    slack_ok += int(s.success)
                fails.append(item)
            left = feasible & ~retry_ok
            unblocked = feasible & ~blk
            lines.append(
                {
                    "map": name,
                    "heading": mode,
                    "n": len(rows),
                    "feasible": int(feasible.sum()),
                    "found": found,
                    "pt_ok": 100 * pt[feasible].mean(),
                    "turn_ok": 100 * retry_ok[feasible].mean(),
                    "left": int(left.sum()),
                    "left_blocked": int((left & blk).sum()),
                    "slack_ok": slack_ok,
                    "blocked_feasible": int((blk & feasible).sum()),
                    "blocked_solved": int((blk & (retry_ok | ok["line"])).sum()),
                    "ok_unblocked": 100 * retry_ok[unblocked].mean() if unblocked.any() else math.nan,
                    "retry_runs": len(secs),
                    "retry_ms": 1e3 * float(np.median(secs)) if secs else math.nan,
                }
            )
            detail[f"{name}/{mode}"] = fails
            print(f"{name} {mode}: {len(secs)} retried", flush=True)
    return lines, detail


def table(lines: list[dict]) -> str:
    out = [
        f"{'map':>10} {'heading':>7} {'n':>4} {'feas':>4} {'found':>5} {'p|t ok%':>7} {'+turn ok%':>9} {'left':>4} "
        f"{'blocked':>7} {'slack':>5} {'feas blocked':>12} {'solved':>6} {'ok% unblocked':>13} {'retried':>7} {'ms':>6}"
    ]
    for ln in lines:
        out.append(
            f"{ln['map']:>10} {ln['heading']:>7} {ln['n']:4d} {ln['feasible']:4d} {ln['found']:5d} {ln['pt_ok']:7.2f} "
            f"{ln['turn_ok']:9.2f} {ln['left']:4d} {ln['left_blocked']:7d} {ln['slack_ok']:5d} "
            f"{ln['blocked_feasible']:12d} {ln['blocked_solved']:6d} {ln['ok_unblocked']:13.2f} "
            f"{ln['retry_runs']:7d} {ln['retry_ms']:6.0f}"
        )
    return "\n".join(out)


def main(argv: list[str]) -> None:
    args = dict(a.split("=", 1) for a in argv)
    res = {}
    for part in args["table"].split(","):
        res.update(json.loads(Path(part).read_text()))
    lines, detail = run(res)
    print(table(lines))
    out = args.get("out", "logs/refine/retry.json")
    Path(out).write_text(json.dumps({"lines": lines, "failures": detail}))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
