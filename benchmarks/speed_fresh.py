"""The speed study's best configuration against the default, on fresh seeds (issue 15).

    python benchmarks/speed_fresh.py sweeps/single_apf_delta_time_to_coverage      # seeds 200-204, 2 at a time
    python benchmarks/speed_fresh.py <study dir> --seeds 200 201 --jobs 1
    python benchmarks/speed_fresh.py <study dir> --only default                    # one side
    python benchmarks/speed_fresh.py <study dir> --report                          # the table of runs already made
    python benchmarks/speed_fresh.py --only default --seeds 500 501 502 503 504 --jobs 1 --out logs/benchmarks/x
                                                                # the default alone (no study needed)

Each side is the whole command a user types, without the study's per-trial budget
(``training.max_minutes``): one Hydra multirun ``python -m pathrl.train -m seed=200,...`` for the default
(with ``--jobs 1``: one ``python -m pathrl.train seed=S`` per seed, one after the other), and the same with
best.yaml's overrides for the study's best. Per run: the final 101 x 101 coverage,
the training time (``time/elapsed_s``, evaluations included, as the run measures it), the
study's objective (``time_to_coverage``: that time when the coverage is at least 99.5 %, else
penalised), the run's own total (``time/total_s``: set-up, training and the final evaluation and figure;
not the imports before it nor the exports after it), with ``--jobs 1`` the whole command's wall clock
timed from outside (one ``python -m pathrl.train seed=S`` per seed: imports and exports included),
and the path quality over the 201 random starts of ``pathrl.compare``
(median, p90 and share within 5 % of the exact optimum). Two-sided Mann-Whitney U on the
training times (scipy). Output: ``logs/benchmarks/speed_fresh/results.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "logs" / "benchmarks" / "speed_fresh"


def last(run: Path, name: str) -> float:
    rows = (run / "metrics" / "scalars" / name).read_text().split()
    return float(rows[-1].split(",")[1])


def measure(run: Path) -> dict:
    import numpy as np

    from pathrl.compare.starts import random_starts
    from pathrl.plan import Planner
    from pathrl.sweep.objectives import read

    fs = json.loads((run / "feasible_set.json").read_text())
    planner = Planner.from_run(run)
    res = planner(random_starts(planner.scenario, 200, seed=0))
    ratios = np.array([r for r, o in zip(res.ratio, res.outcomes) if o == "success"], dtype=float)
    return {
        "run_dir": str(run),
        "coverage": fs["coverage"],
        "training_s": last(run, "time/elapsed_s.csv"),
        "time_to_coverage": read("time_to_coverage", run),
        "total_s": last(run, "time/total_s.csv"),
        "success_201": float(len(ratios) / len(res.outcomes)),
        "median_ratio": float(np.median(ratios)),
        "p90_ratio": float(np.quantile(ratios, 0.9)),
        "within_5pct": float(np.mean(ratios <= 1.05)),
    }


def side(
    label: str, overrides: list[str], seeds: list[int], jobs: int, extra: list[str], make: bool, out: Path = OUT
) -> list[dict]:
    sweep_dir = out / label
    walls_file = sweep_dir / "wall_s.json"
    if make and jobs == 1:  # one command per seed, as a user types it, timed from outside (imports and exports in)
        walls = {}
        for i, s in enumerate(seeds):
            cmd = [sys.executable, "-m", "pathrl.train", f"seed={s}", *overrides, *extra,
                   "logging.progress=false", f"hydra.run.dir={sweep_dir / str(i)}"]  # fmt: skip
            print("+", " ".join(cmd), flush=True)
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, check=True)
            walls[str(i)] = time.perf_counter() - t0
            walls_file.write_text(json.dumps(walls))
    elif make:
        cmd = [sys.executable, "-m", "pathrl.train", "-m", f"seed={','.join(map(str, seeds))}", *overrides, *extra,
               "logging.progress=false", f"hydra.sweep.dir={sweep_dir}"]  # fmt: skip
        if jobs > 1:
            cmd += ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=ROOT, check=True)
        walls_file.unlink(missing_ok=True)
    walls = json.loads(walls_file.read_text()) if walls_file.is_file() else {}
    return [{"seed": s, **measure(sweep_dir / str(i)), "wall_s": walls.get(str(i))} for i, s in enumerate(seeds)]


def stats(xs: list[float]) -> str:
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return f"{statistics.median(xs):.4g} (mean {statistics.fmean(xs):.4g} ± {sd:.2g}, max {max(xs):.4g})"


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], epilog=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("study", type=Path, nargs="?", help="the speed study's directory (its best.yaml)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[200, 201, 202, 203, 204])
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (joblib); 1: one after the other")
    ap.add_argument("--only", choices=["default", "best"], default=None)
    ap.add_argument("--report", action="store_true", help="only measure the runs already in logs/benchmarks/")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output directory (default {OUT.relative_to(ROOT)})")
    ap.add_argument("overrides", nargs="*", help="more overrides for both sides")
    args = ap.parse_intermixed_args()
    if args.study is not None and "=" in str(args.study):  # a config override, not a study directory
        args.overrides.insert(0, str(args.study))
        args.study = None
    sys.path.insert(0, str(ROOT))
    out = args.out if args.out.is_absolute() else ROOT / args.out

    if args.study is None and args.only != "default":
        ap.error("a study directory is needed unless --only default")
    best = yaml.safe_load((args.study / "best.yaml").read_text()) if args.study is not None else None
    sides = {"default": [], "best": list(best["overrides"])} if best else {"default": []}
    results = {}
    for label, overrides in sides.items():
        make = not args.report and args.only in (None, label)
        if make or (args.report and (out / label).is_dir()):
            results[label] = side(label, overrides, args.seeds, args.jobs, args.overrides, make, out)

    head = (
        f"Study {best['study_name']!r}: best trial {best['trial']} ({best['value']:.4g} s on the study's seed, "
        f"feasible: {best.get('feasible')}); fresh seeds {args.seeds}."
        if best
        else f"The default alone; seeds {args.seeds}."
    )
    lines = [
        head,
        "",
        "| config | seed | coverage % | training s | time_to_coverage | run s | wall s | median ratio | p90 "
        "| within 5 % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, rows in results.items():
        for r in rows:
            wall = "" if r.get("wall_s") is None else f"{r['wall_s']:.1f}"
            lines.append(
                f"| {label} | {r['seed']} | {r['coverage']:.2f} | {r['training_s']:.1f} | "
                f"{r['time_to_coverage']:.1f} | {r['total_s']:.1f} | {wall} | {r['median_ratio']:.3f} | "
                f"{r['p90_ratio']:.3f} | {100 * r['within_5pct']:.1f} |"
            )
    lines.append("")
    for label, rows in results.items():
        lines.append(
            f"- {label}: training s median {stats([r['training_s'] for r in rows])}; run s "
            f"{stats([r['total_s'] for r in rows])}; coverage min {min(r['coverage'] for r in rows):.2f} %; "
            f"median ratio {stats([r['median_ratio'] for r in rows])}"
        )
        walls = [r["wall_s"] for r in rows if r.get("wall_s") is not None]
        if walls:
            lines.append(f"- {label}: wall s (the whole command, from outside) median {stats(walls)}")
    if len(results) == 2:
        from scipy.stats import mannwhitneyu

        a = [r["training_s"] for r in results["best"]]
        b = [r["training_s"] for r in results["default"]]
        p = float(mannwhitneyu(a, b, alternative="two-sided").pvalue)
        lines.append(f"- training time, best against default: two-sided Mann-Whitney U p = {p:.3g}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"best": best, "seeds": args.seeds, **results}, indent=2))
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
