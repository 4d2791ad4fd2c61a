"""The fixed cost of a training command: its wall clock less its training, part by part, for one or more checkouts.

    python benchmarks/fixed_cost.py                                   # this checkout, seeds 2100-2104
    python benchmarks/fixed_cost.py --checkout /work/baseline32 --checkout . --seeds 2100 2101 2102
    python benchmarks/fixed_cost.py --report logs/benchmarks/fixed_cost/results.json   # the table again

Each run is the whole command a user types, ``python -m pathrl.train seed=S logging.progress=false`` (the default
single zone; ``--set KEY=VALUE`` adds overrides), in a subprocess whose working directory and ``PYTHONPATH`` are
the checkout, with this interpreter (one virtual environment for every checkout). With several checkouts the runs
are interleaved and paired by seed (seed 1: A then B, seed 2: B then A, ...), so that the load of a shared machine
falls on both sides alike; the load average (``os.getloadavg``) is recorded beside each run.

Per run, from outside: the wall clock of the command and its CPU seconds (user and system, with the children it
waited for: the forked parts of the finish; on a machine whose cores other work also uses, the wall clock of
overlapped parts gains little, the CPU seconds still show what a change saves); from the run's own metrics
(``metrics/scalars/time/``, docs/metrics.md): ``time/elapsed_s`` (the training), ``time/total_s``, and where the
checkout logs them the parts ``time/import_s`` (the interpreter and ``pathrl.train``'s imports), ``time/precheck_s``
(the command line's check and Hydra's start), ``time/setup_s`` (to the training clock's start),
``time/first_batch_s`` (the collector's first batch, part of the training), ``time/end_training_s`` and each
``time/finish/<part>_s``. The rest (``exit and unmeasured``) is the wall clock less the training and every measured
part outside it: the interpreter's exit, the parts a checkout does not log. The fixed cost is the wall clock less
``time/elapsed_s``.

Each pair of runs of one seed must give the same feasible set (outcomes and steps of ``feasible_set.json``): the
report says whether they do. Output: a table on stdout and ``<out>/results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "logs" / "benchmarks" / "fixed_cost"
TRAINING = "time/elapsed_s"
# the parts outside the training, in the order a run meets them (first_batch is inside the training)
OUTSIDE = ("time/import_s", "time/precheck_s", "time/setup_s", "time/end_training_s")


def read_times(run: Path) -> dict[str, float]:
    """The last value of every ``time/`` metric of ``run``, by name (``time/finish/grid_s``, ...)."""
    base = run / "metrics" / "scalars"
    out = {}
    for path in sorted((base / "time").rglob("*.csv")):
        rows = path.read_text().split()
        if rows:
            out[path.relative_to(base).with_suffix("").as_posix()] = float(rows[-1].split(",")[1])
    return out


def fingerprint(run: Path) -> str | None:
    path = run / "feasible_set.json"
    if not path.is_file():
        return None
    fs = json.loads(path.read_text())
    return json.dumps([fs["outcomes"], fs["steps"]])


def one_run(checkout: Path, seed: int, run_dir: Path, overrides: list[str], timeout: float) -> dict:
    """``python -m pathrl.train`` of ``checkout`` for ``seed``: its wall clock, times and fingerprint."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    cmd = [sys.executable, "-m", "pathrl.train", f"seed={seed}", "logging.progress=false", f"hydra.run.dir={run_dir}"]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd + overrides, cwd=checkout, env=env, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the command and every child it waited for
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} (in {checkout}) failed ({proc.returncode}): {proc.stderr[-2000:]}")
    times = read_times(run_dir)
    outside = sum(v for k, v in times.items() if k in OUTSIDE or k.startswith("time/finish/"))
    return {
        "checkout": str(checkout),
        "seed": seed,
        "run_dir": str(run_dir),
        "wall_s": wall,
        "cpu_s": cpu,
        "fixed_s": wall - times[TRAINING],
        "rest_s": wall - times[TRAINING] - outside,
        "load_before": load,
        "load_after": os.getloadavg()[0],
        "times": times,
        "fingerprint": fingerprint(run_dir),
    }


def report(results: list[dict]) -> str:
    """Medians per checkout and part; with two checkouts, the paired ratios of the fixed cost by seed."""
    checkouts = list(dict.fromkeys(r["checkout"] for r in results))
    names = sorted({k for r in results for k in r["times"]}, key=lambda k: (_order(k), k))
    labels = {c: f"{Path(c).name} ({i})" for i, c in enumerate(checkouts)}
    lines = [f"| part (median s) | {' | '.join(labels[c] for c in checkouts)} |", "|---|" + "---:|" * len(checkouts)]

    def med(c, get):
        vals = [v for r in results if r["checkout"] == c and (v := get(r)) is not None]
        return f"{statistics.median(vals):.2f}" if vals else "-"

    for name in names:
        cells = " | ".join(med(c, lambda r, name=name: r["times"].get(name)) for c in checkouts)
        lines.append(f"| {name} | {cells} |")
    for key, what in (
        ("rest_s", "exit and unmeasured"),
        ("cpu_s", "CPU seconds (the command and its children)"),
        ("wall_s", "command wall clock"),
        ("fixed_s", "fixed cost"),
    ):
        lines.append(f"| **{what}** | " + " | ".join(med(c, lambda r, key=key: r.get(key)) for c in checkouts) + " |")
    n = {c: sum(r["checkout"] == c for r in results) for c in checkouts}
    loads = [r["load_before"] for r in results] + [r["load_after"] for r in results]
    lines.append(f"\nruns per checkout: {n}; 1-min load average during the runs {min(loads):.2f}-{max(loads):.2f}")
    if len(checkouts) == 2:
        a, b = checkouts
        by_seed = {}
        for r in results:
            by_seed.setdefault(r["seed"], {})[r["checkout"]] = r
        pairs = [(s, d[a], d[b]) for s, d in sorted(by_seed.items()) if a in d and b in d]
        lines.append(f"\npaired by seed ({labels[b]} / {labels[a]}):")
        ratios = []
        for seed, ra, rb in pairs:
            ratio = rb["fixed_s"] / ra["fixed_s"]
            ratios.append(ratio)
            same = "same feasible set" if ra["fingerprint"] == rb["fingerprint"] else "FEASIBLE SETS DIFFER"
            lines.append(
                f"  seed {seed}: fixed {ra['fixed_s']:.2f} -> {rb['fixed_s']:.2f} s (x {ratio:.3f}), training "
                f"{ra['times'][TRAINING]:.2f} -> {rb['times'][TRAINING]:.2f} s, wall {ra['wall_s']:.2f} -> "
                f"{rb['wall_s']:.2f} s; {same}"
            )
        if ratios:
            geo = statistics.geometric_mean(ratios)
            lines.append(f"  fixed cost ratio: geometric mean {geo:.3f}, range {min(ratios):.3f}-{max(ratios):.3f}")
    return "\n".join(lines)


def _order(name: str) -> int:
    if name in OUTSIDE[:3]:
        return OUTSIDE.index(name)
    if name in ("time/first_batch_s", TRAINING):
        return 3
    if name == "time/end_training_s":
        return 4
    if name.startswith("time/finish/"):
        return 5
    return 6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkout", action="append", type=Path, help="a checkout of pathrl (repeat; default: this one)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[2100, 2101, 2102, 2103, 2104])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a Hydra override for every run")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds a run may take")
    ap.add_argument("--report", type=Path, help="print the table of a results.json and stop")
    args = ap.parse_args()
    if args.report:
        print(report(json.loads(args.report.read_text())))
        return
    checkouts = [c.resolve() for c in (args.checkout or [ROOT])]
    stamp = time.strftime("%Y%m%d-%H%M%S")
    results = []
    for i, seed in enumerate(args.seeds):
        order = checkouts if i % 2 == 0 else checkouts[::-1]
        for checkout in order:
            run_dir = args.out.resolve() / stamp / f"{checkouts.index(checkout)}_{checkout.name}" / f"s{seed}"
            r = one_run(checkout, seed, run_dir, args.set, args.timeout)
            results.append(r)
            print(
                f"seed {seed} {checkout}: wall {r['wall_s']:.2f} s, training {r['times'][TRAINING]:.2f} s, fixed "
                f"{r['fixed_s']:.2f} s, load {r['load_before']:.2f}",
                flush=True,
            )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=1))
    print(report(results))


if __name__ == "__main__":
    main()
