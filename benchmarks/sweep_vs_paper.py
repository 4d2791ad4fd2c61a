"""Does tuning w1, w2, w3 help? The Optuna sweep, then its best weights against the paper's on fresh seeds.

    python benchmarks/sweep_vs_paper.py                 # 30-trial sweep (resumed if it exists), 3 seeds each
    python benchmarks/sweep_vs_paper.py --launcher joblib --trials 40
    python benchmarks/sweep_vs_paper.py --skip-sweep    # only retrain the current best.yaml and the paper's
    python benchmarks/sweep_vs_paper.py --smoke         # the whole pipeline on debug=smoke, in about a minute
    python benchmarks/sweep_vs_paper.py --skip-sweep --baseline 5000,120,0.1 --seeds 300 301 302 --out triple_paper \
        --launcher joblib search=triple experiment=triple_paper hydra.launcher.n_jobs=2   # a three-zone study

1. ``python -m pathrl.train -m hydra/sweeper=optuna hydra.sweeper.n_trials=N`` on the default
   scenario (single zone, apf_delta): trials train on seed 0 with the per-trial budget of
   conf/search/optuna.yaml (``training.max_minutes``); the study is ``sweeps/<study>/``.
2. The best trial's weights (``best.yaml``) and the paper's (5000, 10, 0.1; ``--baseline``) are each
   retrained on fresh seeds (100, 101, 102 by default; the sweep never saw them) with the same budget
   and the same fixed overrides as every trial (best.yaml's ``fixed``: ``training.max_minutes``, or a
   frame budget ``training.stages``, the experiment):
   ``python -m pathrl.train -m seed=100,101,102 reward.w1=... training.max_minutes=...``.
3. A table of feasible area and coverage per seed, mean and standard deviation, and Welch's
   t-test of the difference; ``logs/benchmarks/sweep_vs_paper/results.json`` and ``results.md``.

The best of N noisy trials is biased upwards (it won on seed 0's luck too): only the
retrained numbers on fresh seeds say whether tuning helped.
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
PAPER = {"reward.w1": 5000.0, "reward.w2": 10.0, "reward.w3": 0.1}


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def retrain(label: str, weights: dict, seeds: list[int], extra: list[str], out: Path, launcher: str) -> list[dict]:
    """Train ``weights`` on each seed (one Hydra multirun); the feasible sets of the runs."""
    sweep_dir = out / label
    cmd = [
        sys.executable,
        "-m",
        "pathrl.train",
        "-m",
        f"seed={','.join(map(str, seeds))}",
        *[f"{k}={v!r}" for k, v in weights.items()],
        *extra,
        f"hydra.sweep.dir={sweep_dir}",
    ]
    if launcher != "basic":
        cmd.append(f"hydra/launcher={launcher}")
    run(cmd)
    results = []
    for job, seed in enumerate(seeds):  # hydra.sweep.subdir is the job number, in the order of the seeds
        fs = json.loads((sweep_dir / str(job) / "feasible_set.json").read_text())
        results.append(
            {
                "seed": seed,
                "feasible_area": fs["feasible_area"],
                "coverage": fs["coverage"],
                "run_dir": str(sweep_dir / str(job)),
            }
        )
    return results


def mean_std(xs: list[float]) -> tuple[float, float]:
    return statistics.fmean(xs), (statistics.stdev(xs) if len(xs) > 1 else 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], epilog=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--trials", type=int, default=30, help="hydra.sweeper.n_trials (the study's total)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102], help="fresh seeds for the retraining")
    ap.add_argument("--sampler", default="tpe", help="hydra/sweeper/sampler: tpe, gp, cmaes")
    ap.add_argument("--launcher", default="basic", help="hydra/launcher for sweep and retraining: basic or joblib")
    ap.add_argument(
        "--budget-minutes",
        type=float,
        default=None,
        help="training.max_minutes of the retraining (default: the sweep's per-trial budget)",
    )
    ap.add_argument("--skip-sweep", action="store_true", help="use the study's current best.yaml")
    ap.add_argument("--smoke", action="store_true", help="debug=smoke, 3 trials, 2 seeds: checks the pipeline")
    ap.add_argument("--baseline", default="5000,10,0.1", help="the weights to beat, w1,w2,w3 (the paper's)")
    ap.add_argument("--out", default="sweep_vs_paper", help="logs/benchmarks/<out>/")
    ap.add_argument("overrides", nargs="*", help="more overrides for the sweep and the retraining")
    args = ap.parse_args()

    paper = dict(zip(PAPER, (float(w) for w in args.baseline.split(","))))
    extra = list(args.overrides)
    if args.smoke:
        extra = ["debug=smoke", *extra]
        args.trials, args.seeds = min(args.trials, 3), args.seeds[:2]
    out = ROOT / "logs" / "benchmarks" / (f"{args.out}_smoke" if args.smoke else args.out)
    t0 = time.perf_counter()

    # 1. the sweep (resumes the study when it exists)
    sweep_extra = [f"hydra.sweeper.n_trials={args.trials}", f"hydra/sweeper/sampler={args.sampler}", *extra]
    if args.launcher != "basic":
        sweep_extra.append(f"hydra/launcher={args.launcher}")
    if not args.skip_sweep:
        run([sys.executable, "-m", "pathrl.train", "-m", "hydra/sweeper=optuna", *sweep_extra])
    t_sweep = time.perf_counter() - t0
    sys.path.insert(0, str(ROOT))
    from pathrl.sweep import study_dir_for
    from pathrl.sweep.__main__ import compose_sweep_config

    cfg = compose_sweep_config(sweep_extra)
    study_dir = study_dir_for(cfg)
    best = yaml.safe_load((study_dir / "best.yaml").read_text())
    if not isinstance(best, dict) or "params" not in best:
        sys.exit(f"{study_dir / 'best.yaml'}: no trial has completed")
    budget = (
        args.budget_minutes if args.budget_minutes is not None else cfg.hydra.sweeper.params.get("training.max_minutes")
    )
    # what every trial ran with (a frame budget, the experiment), but not the sweep's own keys
    fixed = [
        f"{k}={'null' if v is None else v}"
        for k, v in (best.get("fixed") or {}).items()
        if k not in ("search", "training.max_minutes") and not k.startswith("hydra")
    ]
    own = [o for o in extra if not o.startswith(("search=", "hydra.sweeper.", "hydra/sweeper"))]
    merged = {o.split("=", 1)[0]: o for o in [*own, *fixed]}  # once each: a group given twice is a Hydra error
    train_extra = [*merged.values(), f"training.max_minutes={'null' if budget in (None, 'null') else budget}"]

    # 2. best and paper weights on fresh seeds, the same budget
    rows = {
        "paper": (paper, retrain("paper", paper, args.seeds, train_extra, out, args.launcher)),
        "tuned": (best["params"], retrain("tuned", best["params"], args.seeds, train_extra, out, args.launcher)),
    }

    # 3. the table
    lines = [
        f"Sweep: study `{best['study_name']}`, {best['n_trials']} trials ({best['n_complete']} complete, "
        f"{best['n_failed']} failed), sampler {args.sampler}; best trial {best['trial']}: feasible_area "
        f"{(best.get('criteria') or {}).get('feasible_area', best['value']):,.0f} on the sweep's seed. "
        f"Retraining budget: training.max_minutes={budget}; "
        f"seeds {args.seeds}.",
        "",
        "| weights | w1 | w2 | w3 | feasible_area per seed | feasible_area mean ± std | coverage mean ± std (%) |",
        "|---|---|---|---|---|---|---|",
    ]
    summary = {}
    for label, (w, res) in rows.items():
        areas, covs = [r["feasible_area"] for r in res], [r["coverage"] for r in res]
        (am, asd), (cm, csd) = mean_std(areas), mean_std(covs)
        summary[label] = {
            "weights": w,
            "runs": res,
            "feasible_area_mean": am,
            "feasible_area_std": asd,
            "coverage_mean": cm,
            "coverage_std": csd,
        }
        lines.append(
            f"| {label} | {w['reward.w1']:.4g} | {w['reward.w2']:.4g} | {w['reward.w3']:.4g} | "
            f"{', '.join(f'{a:,.0f}' for a in areas)} | {am:,.0f} ± {asd:,.0f} | {cm:.1f} ± {csd:.1f} |"
        )
    diff = summary["tuned"]["feasible_area_mean"] - summary["paper"]["feasible_area_mean"]
    verdict = f"tuned - paper: {diff:+,.0f} square units"
    try:
        from scipy.stats import ttest_ind

        a = [r["feasible_area"] for r in rows["tuned"][1]]
        b = [r["feasible_area"] for r in rows["paper"][1]]
        p = float(ttest_ind(a, b, equal_var=False).pvalue)
        summary["welch_p"] = p
        verdict += f", Welch p = {p:.3g}: " + (
            "tuning helped"
            if diff > 0 and p < 0.05
            else "no significant difference on these seeds"
            if p >= 0.05
            else "the paper's weights did better"
        )
    except Exception as err:  # constant samples, or scipy missing
        verdict += f" (no t-test: {err})"
    if all(abs(float(best["params"][k]) - v) <= 1e-9 * abs(v) for k, v in paper.items()):
        verdict += " (the sweep's best trial is the paper's weights: it found nothing better)"
    lines += ["", verdict, "", f"Total time {time.perf_counter() - t0:.0f} s (sweep {t_sweep:.0f} s)."]
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(
        json.dumps(
            {"best": best, "budget_minutes": budget, "fixed": fixed, "seeds": args.seeds}
            | summary
            | {"verdict": verdict},
            indent=2,
        )
    )
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
