"""Three seeds of one minimum-time NLP: the policy's flown path, the tangent-graph path, a straight line.

For each map (a finished run: its world and its policy) and each initial-heading mode (``random``: uniform in
(-pi, pi]; ``smart``: the run's smart heading), ``N`` random starts (uniform over the start region, outside every
zone and the goal disc) are flown by the policy (backend c) and solved by
:class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner` with the heading fixed, once per seed. A start is
*feasible* when the policy reaches the goal or any seed's solve succeeds (no dense search over the first turns
here). Per seed: the share of feasible starts solved (``ok%``; the policy seed counts a start the policy did not
finish as a failure), the median solve milliseconds, the median refined length above the tangent-graph bound
(``+bnd%``, the bound ignores the turn) and the share of its solves within 0.1 % of the shortest successful solve of
the three (``best%``). Then: ``pol>ok%`` the policy seed's solves where the policy reached the goal;
``p|t``: the policy and the tangent seeds both solved, the shorter kept (``refine=ocp pick=shortest
seeds=[policy,tangent]``): its share solved, its share within 0.1 % of the best of three, its median time (the two
solves); ``any ok%``: any seed solved.

    .venv/bin/python benchmarks/refine.py maps=single:logs/refine/single_s0,triple:logs/refine/triple_s0 n=500
    .venv/bin/python benchmarks/refine.py table=logs/refine/a.json,logs/refine/b.json  # the table and figure again

Writes ``out`` (JSON, every start's numbers, rewritten after each map) and ``figure`` (the starts where the seeds
differ: a seed fails where another solves, or a length more than 0.1 % above the shortest).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

torch.set_num_threads(1)

SEEDS = ("policy", "tangent", "line")
WITHIN = 1e-3  # "within 0.1 % of the shortest"


def random_starts(sc, n: int, rng) -> np.ndarray:
    (x0, x1), (y0, y1) = sc.start_region
    cen = np.asarray([z[:2] for z in sc.zones], dtype=np.float64).reshape(-1, 2)
    rad = np.asarray([z[2] for z in sc.zones], dtype=np.float64)
    out = []
    while len(out) < n:
        p = rng.uniform((x0, y0), (x1, y1), (4 * n, 2))
        ok = (np.linalg.norm(p[:, None] - cen[None], axis=-1) > rad * (1 + 1e-3)).all(-1)
        ok &= np.hypot(*(p - np.asarray(sc.goal)).T) > sc.goal_radius
        out.extend(p[ok].tolist())
    return np.asarray(out[:n])


def run_map(name: str, run: str, n: int, seed: int) -> dict:
    from pathrl.plan import Planner
    from pathrl.plan.refine import policy_seed

    planner = Planner.from_run(run, backend="c")
    sc = planner.scenario
    ps = planner.pseudo_spectral()
    rng = np.random.default_rng(seed)
    starts = random_starts(sc, n, rng)
    random_h = rng.uniform(-math.pi, math.pi, n)
    out = {"map": name, "run": run, "n": n, "modes": {}}
    for mode in ("random", "smart"):
        t0 = time.perf_counter()
        flown = planner(starts, headings0=random_h if mode == "random" else None)
        fly_s = time.perf_counter() - t0
        rows = []
        for i in range(n):
            h0 = float(flown.headings0[i])
            row = {
                "start": starts[i].tolist(),
                "heading0": h0,
                "policy_outcome": flown.outcomes[i],
                "flown": float(flown.lengths[i]),
            }
            for s in SEEDS:
                seed_arg = s
                if s == "policy":
                    seed_arg = None
                    if flown.codes[i] == 1:
                        seed_arg = policy_seed(flown.paths[i], h0, sc.goal, sc.goal_radius)
                if seed_arg is None:
                    row[s] = {"success": False, "status": "no_policy_seed", "seconds": 0.0, "length": math.nan}
                    continue
                r = ps.solve(starts[i], h0, seed=seed_arg)
                row[s] = {
                    "success": bool(r.success),
                    "status": r.status,
                    "seconds": r.solve_time_s,
                    "length": float(r.length) if r.success else math.nan,
                }
                row["bound"] = float(r.guess_length)
            rows.append(row)
        out["modes"][mode] = {"rows": rows, "fly_s": fly_s}
        print(f"{name} {mode}: {n} starts solved x3", flush=True)
    return out


def summarise(res: dict) -> list[dict]:
    lines = []
    for name, m in res.items():
        for mode, d in m["modes"].items():
            rows = d["rows"]
            succ = {s: np.array([r[s]["success"] for r in rows]) for s in SEEDS}
            lens = {s: np.array([r[s]["length"] for r in rows], dtype=float) for s in SEEDS}
            secs = {s: np.array([r[s]["seconds"] for r in rows], dtype=float) for s in SEEDS}
            bound = np.array([r.get("bound", math.nan) for r in rows], dtype=float)
            pol = np.array([r["policy_outcome"] == "success" for r in rows])
            feasible = pol | succ["policy"] | succ["tangent"] | succ["line"]
            best = np.fmin.reduce([lens[s] for s in SEEDS])
            line = {"map": name, "heading": mode, "n": len(rows), "feasible": int(feasible.sum())}
            line["policy_reaches"] = 100 * pol[feasible].mean()
            for s in SEEDS:
                ok = succ[s] & feasible
                line[f"{s}_ok"] = 100 * ok.sum() / max(1, feasible.sum())
                ran = secs[s] > 0
                line[f"{s}_ms"] = 1e3 * float(np.median(secs[s][ran])) if ran.any() else math.nan
                line[f"{s}_vs_bound"] = 100 * float(np.nanmedian(lens[s][ok] / bound[ok] - 1)) if ok.any() else math.nan
                line[f"{s}_at_best"] = 100 * float((lens[s][ok] <= best[ok] * (1 + WITHIN)).mean()) if ok.any() else 0
                line[f"{s}_best_of_feasible"] = 100 * float(
                    (succ[s] & (lens[s] <= best * (1 + WITHIN)))[feasible].mean()
                )
            line["policy_ok_flown"] = 100 * succ["policy"][pol].mean() if pol.any() else math.nan
            combo = succ["policy"] | succ["tangent"]
            line["combo_ok"] = 100 * combo[feasible].mean()
            both_best = np.fmin(lens["policy"], lens["tangent"])
            line["combo_at_best"] = 100 * float((both_best[combo] <= best[combo] * (1 + WITHIN)).mean())
            line["combo_ms"] = 1e3 * float(np.median(secs["policy"] + secs["tangent"]))
            line["any_ok"] = 100 * (succ["policy"] | succ["tangent"] | succ["line"])[feasible].mean()
            lines.append(line)
    return lines


def table(lines: list[dict]) -> str:
    head = (
        f"{'map':>9} {'heading':>7} {'n':>4} {'feas':>4} {'pol%':>6} | "
        + " | ".join(f"{s + ' ok%':>11} {'ms':>6} {'+bnd%':>6} {'best%':>6}" for s in SEEDS)
        + f" | {'pol>ok%':>7} {'p|t ok%':>7} {'best%':>6} {'ms':>6} {'any ok%':>7}"
    )
    out = [head]
    for ln in lines:
        cells = " | ".join(
            f"{ln[f'{s}_ok']:11.2f} {ln[f'{s}_ms']:6.1f} {ln[f'{s}_vs_bound']:6.2f} {ln[f'{s}_at_best']:6.1f}"
            for s in SEEDS
        )
        out.append(
            f"{ln['map']:>9} {ln['heading']:>7} {ln['n']:4d} {ln['feasible']:4d} {ln['policy_reaches']:6.1f} | "
            f"{cells} | {ln['policy_ok_flown']:7.2f} {ln['combo_ok']:7.2f} {ln['combo_at_best']:6.1f} "
            f"{ln['combo_ms']:6.1f} {ln['any_ok']:7.2f}"
        )
    return "\n".join(out)


def figure(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pathrl.plan import Planner
    from pathrl.plots import draw_world

    panels = [(name, mode) for name in res for mode in res[name]["modes"]]
    cols = 4
    nrow = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(4 * cols, 4 * nrow), dpi=100, squeeze=False)
    styles = {
        "policy only": ("o", "#d62728"),
        "tangent only": ("s", "#1f77b4"),
        "tangent only, policy failed": ("s", "#c5b0d5"),
        "line only": ("^", "#2ca02c"),
        "policy shorter": ("o", "#ff9896"),
        "tangent shorter": ("s", "#aec7e8"),
        "none": ("x", "k"),
    }
    for ax, (name, mode) in zip(axes.flat, panels):
        sc = Planner.from_run(res[name]["run"], backend="numpy").scenario
        draw_world(ax, sc)
        pts = {k: [] for k in styles}
        for r in res[name]["modes"][mode]["rows"]:
            ok = {s: r[s]["success"] for s in SEEDS}
            ln = {s: r[s]["length"] for s in SEEDS}
            best = min((ln[s] for s in SEEDS if ok[s]), default=math.nan)
            at = {s: ok[s] and ln[s] <= best * (1 + WITHIN) for s in SEEDS}
            if not any(ok.values()):
                if r["policy_outcome"] == "success":
                    pts["none"].append(r["start"])
                continue
            if all(ok.values()) and all(at.values()):
                continue  # the seeds agree
            if ok["policy"] and not ok["tangent"]:
                pts["policy only"].append(r["start"])
            elif ok["tangent"] and not ok["policy"]:
                pts["tangent only" if r["policy_outcome"] == "success" else "tangent only, policy failed"].append(
                    r["start"]
                )
            elif ok["line"] and not (ok["policy"] or ok["tangent"]):
                pts["line only"].append(r["start"])
            elif at["policy"] and not at["tangent"]:
                pts["policy shorter"].append(r["start"])
            elif at["tangent"] and not at["policy"]:
                pts["tangent shorter"].append(r["start"])
        for k, (mk, col) in styles.items():
            if pts[k]:
                a = np.asarray(pts[k])
                ax.plot(a[:, 0], a[:, 1], mk, color=col, ms=3.5, label=f"{k} ({len(a)})", ls="none")
        ax.set_title(f"{name}, {mode} heading", fontsize=9)
        if any(pts.values()):
            ax.legend(fontsize=6, loc="upper left")
        (x0, x1), (y0, y1) = sc.start_region
        ax.set_xlim(x0 - 60, x1 + 60)
        ax.set_ylim(y0 - 60, y1 + 60)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    fig.suptitle("Starts where the seeds differ (solved by one only, or more than 0.1 % shorter)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def parallel(run: str, n: int, workers: int) -> str:
    """refine=ocp on ``n`` random starts in 1 and ``workers`` processes, side by side."""
    from pathrl.plan import Planner

    planner = Planner.from_run(run, backend="c")
    rng = np.random.default_rng(7)
    starts = random_starts(planner.scenario, n, rng)
    h = rng.uniform(-math.pi, math.pi, n)
    planner.pseudo_spectral()  # built before timing
    walls = {}
    for w in (1, workers):
        t0 = time.perf_counter()
        r = planner.refine(starts, headings0=h, workers=w)
        walls[w] = (time.perf_counter() - t0, r.wall_s, int(r.success.sum()))
    load = os.getloadavg()[0]
    return (
        f"parallel refine, {n} starts, load {load:.1f} on {os.cpu_count()} cores: "
        + ", ".join(f"{w} worker(s) {v[1]:.2f} s solving ({v[2]} solved)" for w, v in walls.items())
        + f"; speed-up {walls[1][1] / walls[workers][1]:.2f}x"
    )


def main(argv: list[str]) -> None:
    args = dict(a.split("=", 1) for a in argv)
    out = args.get("out", "logs/refine/bench.json")
    fig = args.get("figure", "logs/refine/seeds.png")
    if "table" in args:
        res = {}
        for part in args["table"].split(","):  # several files: their maps together
            res.update(json.loads(Path(part).read_text()))
    else:
        n = int(args.get("n", 500))
        res = json.loads(Path(out).read_text()) if Path(out).is_file() and args.get("append") == "1" else {}
        for item in args["maps"].split(","):
            name, run = item.split(":", 1)
            t0 = time.perf_counter()
            res[name] = run_map(name, run, n, int(args.get("seed", 0)))
            res[name]["wall_s"] = time.perf_counter() - t0
            res[name]["load"] = os.getloadavg()[0]
            Path(out).write_text(json.dumps(res))
            print(f"{name}: {res[name]['wall_s']:.0f} s, load {res[name]['load']:.1f}", flush=True)
    print(table(summarise(res)))
    figure(res, fig)
    print(f"wrote {fig}" if "table" in args else f"wrote {out}, {fig}")
    if "parallel" in args:
        run = args["parallel"]
        print(parallel(run, int(args.get("parallel_n", 100)), int(args.get("workers", 2))))


if __name__ == "__main__":
    main(sys.argv[1:])
