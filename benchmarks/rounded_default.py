"""The default with its tuned values rounded against the same default with the optimiser's digits, paired.

    python benchmarks/rounded_default.py                              # seeds 3000-3009, one run at a time
    python benchmarks/rounded_default.py --seeds 3000 3001 --timeout 300
    python benchmarks/rounded_default.py --report                     # the table of the runs already made
    python benchmarks/rounded_default.py --root /tmp/pathrl-snapshot  # run the code of another checkout
    python benchmarks/rounded_default.py --config fast --seeds 3010 3011 3012 3013 3014   # experiment=fast's

Both sides are ``python -m pathrl.train seed=S`` with the six tuned values given as overrides
(:data:`SIDES`), so the comparison does not depend on which of them ``pathrl/conf`` holds:
``digits`` carries the third speed study's trial 38 as the optimiser printed it, ``rounded`` the
same values at the precision that matters. ``--config fast`` compares ``experiment=fast`` (the second
study's trial 17) with its seven tuned values the same way (:data:`FAST_SIDES`; ``--config fast3``: rounded
to three significant digits, :data:`FAST3_SIDES`). The runs are
interleaved, one at a time: for each seed ``digits`` then ``rounded``, each under ``timeout`` (a run
that times out or fails is a row with its reason). Per run: the final 101 x 101 coverage
(``feasible_set.json``), the median path ratio over the 201 starts of ``pathrl.compare``
(``median_path_ratio``, :mod:`pathrl.sweep.objectives`), the training seconds (``time/elapsed_s``,
evaluations included) and the frames collected (its last row's frame), and the whole command's wall
clock timed from outside (ONNX export off). The paired test on each measure is a two-sided Wilcoxon
signed-rank test on the per-seed differences (scipy; seeds where both sides agree exactly are dropped).
Output: a markdown table, the medians and the tests on stdout and in ``logs/benchmarks/rounded_<config>/``
(``results.md``, ``results.json``; a run directory per side and seed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

# the values of agent=td3 and training/default.yaml that the speed study tuned, on each side
SIDES = {
    "digits": [
        "agent.actor_lr=0.0018107994059438685",
        "agent.critic_lr=0.002155130372250493",
        "agent.tau=0.010375512868429117",
        "training.stages.0.sigma_deg=4.802033455881886",
        "training.stages.0.until_coverage=90.39018942272992",
        "training.stages.1.sigma_deg=2.132376776380589",
    ],
    "rounded": [
        "agent.actor_lr=0.0018",
        "agent.critic_lr=0.0022",
        "agent.tau=0.01",
        "training.stages.0.sigma_deg=4.8",
        "training.stages.0.until_coverage=90.0",
        "training.stages.1.sigma_deg=2.1",
    ],
}
# experiment=fast's tuned values (pathrl/conf/experiment/fast.yaml), given beside experiment=fast
FAST_SIDES = {
    "digits": [
        "agent.actor_lr=0.0019709695127138973",
        "agent.critic_lr=0.0014235595588063818",
        "agent.tau=0.0059917127210294165",
        "training.stages.0.sigma_deg=5.852490021561212",
        "training.stages.0.until_coverage=91.14012602475304",
        "training.stages.1.sigma_deg=3.100065896431264",
        "training.stages.1.until_coverage=99.75675686043469",
    ],
    "rounded": [
        "agent.actor_lr=0.002",
        "agent.critic_lr=0.0014",
        "agent.tau=0.006",
        "training.stages.0.sigma_deg=5.9",
        "training.stages.0.until_coverage=91.0",
        "training.stages.1.sigma_deg=3.1",
        "training.stages.1.until_coverage=99.8",
    ],
}
# experiment=fast rounded less: three significant digits
FAST3_SIDES = {
    "digits": FAST_SIDES["digits"],
    "rounded": [
        "agent.actor_lr=0.00197",
        "agent.critic_lr=0.00142",
        "agent.tau=0.00599",
        "training.stages.0.sigma_deg=5.85",
        "training.stages.0.until_coverage=91.1",
        "training.stages.1.sigma_deg=3.1",
        "training.stages.1.until_coverage=99.8",
    ],
}
CONFIGS = {
    "default": ([], SIDES),
    "fast": (["experiment=fast"], FAST_SIDES),
    "fast3": (["experiment=fast"], FAST3_SIDES),
}
MEASURES = ("coverage", "median_ratio", "training_s", "frames", "wall_s")


def run_one(root: Path, out: Path, label: str, seed: int, timeout: int, overrides: list[str]) -> float | str:
    """One ``python -m pathrl.train`` under ``timeout``: its wall seconds, or the reason it has no result."""
    run = out / label / str(seed)
    cmd = ["timeout", str(timeout), sys.executable, "-m", "pathrl.train", f"seed={seed}", *overrides,
           "logging.progress=false", "logging.onnx=false", f"hydra.run.dir={run}"]  # fmt: skip
    print("+", " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode == 124:
        return f"timed out after {timeout} s"
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return f"exit {proc.returncode}: {tail}"
    return wall


def measure(run: Path) -> dict:
    """A finished run's coverage, median path ratio, training seconds and frames."""
    from pathrl.sweep.objectives import read

    rows = [ln for ln in (run / "metrics" / "scalars" / "time" / "elapsed_s.csv").read_text().splitlines() if ln]
    return {
        "coverage": float(json.loads((run / "feasible_set.json").read_text())["coverage"]),
        "median_ratio": read("median_path_ratio", run),
        "training_s": float(rows[-1].split(",")[1]),
        "frames": int(float(rows[-1].split(",")[0])),
    }


def paired(a: list[float], b: list[float]) -> str:
    """``rounded - digits``: the median difference and the two-sided Wilcoxon signed-rank p."""
    from scipy.stats import wilcoxon

    d = [y - x for x, y in zip(a, b)]
    nonzero = [x for x in d if x != 0]
    if not d:
        return "no pairs"
    text = f"median difference {statistics.median(d):+.4g} ({sum(x > 0 for x in d)} up, {sum(x < 0 for x in d)} down"
    if len(nonzero) < 2:
        return text + f", {len(d) - len(nonzero)} equal; too few unequal pairs for a test)"
    p = float(wilcoxon(nonzero, alternative="two-sided").pvalue)
    return text + f", {len(d) - len(nonzero)} equal); Wilcoxon p = {p:.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], epilog=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--config", choices=sorted(CONFIGS), default="default", help="default | fast | fast3 (less rounded)"
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(3000, 3010)))
    ap.add_argument("--timeout", type=int, default=600, help="seconds per run (the command's `timeout`)")
    ap.add_argument("--report", action="store_true", help="only measure the runs already made")
    ap.add_argument("--root", type=Path, default=HERE, help="the checkout whose code runs (default: this one)")
    ap.add_argument("--out", type=Path, default=None, help="default: logs/benchmarks/rounded_<config>")
    ap.add_argument("overrides", nargs="*", help="more overrides for both sides")
    args = ap.parse_args()
    root = args.root.resolve()
    sys.path.insert(0, str(root))
    base, sides = CONFIGS[args.config]
    out = (args.out or HERE / "logs" / "benchmarks" / f"rounded_{args.config}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    log = out / "walls.json"
    walls = json.loads(log.read_text()) if log.is_file() else {}

    results: dict[str, dict[int, dict]] = {label: {} for label in sides}
    for seed in args.seeds:
        for label in sides:  # interleaved: digits then rounded for each seed
            key = f"{label}/{seed}"
            if not args.report:
                walls[key] = run_one(root, out, label, seed, args.timeout, [*base, *sides[label], *args.overrides])
                log.write_text(json.dumps(walls, indent=1))
            wall = walls.get(key)
            run = out / label / str(seed)
            if isinstance(wall, float) and (run / "feasible_set.json").is_file():
                results[label][seed] = {**measure(run), "wall_s": wall}
            else:
                results[label][seed] = {"error": wall or "not run"}

    lines = [
        f"python benchmarks/rounded_default.py --config {args.config} --seeds {' '.join(map(str, args.seeds))} "
        f"--timeout {args.timeout}" + "".join(f" {o}" for o in args.overrides),
        "",
        "| seed | config | coverage % | median path ratio | training s | frames | command s |",
        "|---|---|---|---|---|---|---|",
    ]
    for seed in args.seeds:
        for label in sides:
            r = results[label][seed]
            if "error" in r:
                lines.append(f"| {seed} | {label} | {r['error']} | | | | |")
            else:
                lines.append(
                    f"| {seed} | {label} | {r['coverage']:.2f} | {r['median_ratio']:.4f} | {r['training_s']:.1f} | "
                    f"{r['frames']} | {r['wall_s']:.1f} |"
                )
    lines.append("")
    both = [s for s in args.seeds if all("error" not in results[label][s] for label in sides)]
    for label in sides:
        ok = [results[label][s] for s in args.seeds if "error" not in results[label][s]]
        if ok:
            med = {m: statistics.median(r[m] for r in ok) for m in MEASURES}
            lines.append(
                f"- {label} ({len(ok)} runs): medians coverage {med['coverage']:.2f} % "
                f"(min {min(r['coverage'] for r in ok):.2f}), path ratio {med['median_ratio']:.4f} "
                f"(max {max(r['median_ratio'] for r in ok):.4f}), training {med['training_s']:.1f} s, "
                f"frames {med['frames']:.0f}, command {med['wall_s']:.1f} s"
            )
    for m in MEASURES:
        a = [results["digits"][s][m] for s in both]
        b = [results["rounded"][s][m] for s in both]
        lines.append(f"- {m}, rounded - digits on {len(both)} paired seeds: {paired(a, b)}")
    (out / "results.json").write_text(
        json.dumps({"config": args.config, "sides": sides, "seeds": args.seeds, **results}, indent=1)
    )
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
