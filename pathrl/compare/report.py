"""The outputs of :mod:`pathrl.compare`: tables (markdown, CSV) and the figure of the paths (SPEC section 8).

One run: ``compare.md`` (the tables), ``compare.csv`` (one row per method and the two
time-per-decision rows), ``compare_starts.csv`` (one row per start: the start, its optima,
then each method's columns, :attr:`~pathrl.compare.results.Method.start_columns`) and
``compare_paths.png``. Several runs: ``compare.md`` / ``compare.csv`` with each headline
number per run, mean and std (:func:`write_seed_table`).
"""

from __future__ import annotations

import csv
import math
import os
import platform
import statistics
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from pathrl.compare.results import METHODS, Comparison, Method, MethodResult
from pathrl.compare.starts import EXTRA_STARTS
from pathrl.outcomes import PALETTE, Outcome

__all__ = [
    "markdown_table",
    "write_outputs",
    "write_starts_csv",
    "example_starts",
    "plot_compare_paths",
    "SEED_METRICS",
    "write_seed_table",
]

CSV_KEYS = [
    "run",
    "key",
    "method",
    "starts",
    "success",
    "ratio_median",
    "ratio_mean",
    "ratio_p90",
    "ratio_max",
    "within_5pct",
    "optimum",
    "ms_per_path",
    "cpu_ms_per_path",
    "total_s",
    "timing",
    "failures",
    "backend",
]


def _fmt(v, digits: int = 3) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}f}"


def _machine() -> str:
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
        f"{torch.get_num_threads()} torch thread(s)"
    )


def _command(runs: str, cmp: Comparison) -> str:
    words = [f"python -m pathrl.compare {runs}", f"starts={len(cmp.starts) - len(EXTRA_STARTS)}", f"seed={cmp.seed}"]
    return " ".join(words + list(cmp.overrides))


# ----------------------------------------------------------------------------- one run
def markdown_table(cmp: Comparison) -> str:
    """The method table and the per-decision table, in markdown."""
    lines = [
        "| method | success % | length / optimum: median | mean | p90 | max | within 5 % | optimum | "
        "ms per path (wall) | ms per path (CPU) | failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in cmp.rows:
        lines.append(
            f"| {r['method']} | {r['success']:.1f} | {_fmt(r['ratio_median'], 4)} | {_fmt(r['ratio_mean'], 4)} | "
            f"{_fmt(r['ratio_p90'], 4)} | {_fmt(r['ratio_max'], 4)} | {_fmt(r['within_5pct'], 1)} | {r['optimum']} | "
            f"{_fmt(r['ms_per_path'], 3)} | {_fmt(r['cpu_ms_per_path'], 3)} | {r['failures']} |"
        )
    d, s = cmp.decision, cmp.summary
    lines += [
        "",
        "| time per decision | median (wall) | median (CPU) |",
        "|---|---|---|",
        f"| policy: one forward, one observation `[1, 4]` | {d['policy_s'] * 1e6:.1f} us | "
        f"{d['policy_cpu_s'] * 1e6:.1f} us |",
        f"| pseudo-spectral: one re-plan from the current state (heading fixed; {d['replans']} states, "
        f"{_fmt(100 * d['replan_success'], 0)} % solved) | {d['replan_s'] * 1e3:.1f} ms | "
        f"{d['replan_cpu_s'] * 1e3:.1f} ms |",
        f"| ratio re-plan / policy forward | {_fmt(s['replan_over_policy'], 0)} x | "
        f"{_fmt(s['replan_over_policy_cpu'], 0)} x |",
    ]
    p1, pb = cmp.methods.get("planner_single"), cmp.methods.get("planner_batched")
    if "planner_s" in d:
        lines.insert(
            -1,
            f"| pathrl.plan: one decision, the fastest backend (backend={d['planner_backend']}) | "
            f"{d['planner_s'] * 1e6:.1f} us | - |",
        )
        lines.append(f"| ratio re-plan / pathrl.plan's decision | {_fmt(s['replan_over_planner'], 0)} x | - |")
    lines.append("")
    if p1 is not None and pb is not None:
        lines.append(
            f"Per-path cost, same process: pseudo-spectral {s['ps_ms']:.2f} ms against the shipped planner "
            f"(pathrl.plan) {s['planner_batched_ms']:.4f} ms a path with all starts in one call "
            f"(backend={pb.backend}), "
            f"a ratio of {s['ps_over_planner']:.0f} x ({_fmt(s['ps_over_planner_cpu'], 0)} x in CPU time), and "
            f"{s['planner_single_ms']:.3f} ms one path at a time (backend={p1.backend}), "
            f"{s['ps_over_planner_single']:.0f} x. "
            f"Through the TorchRL env: {s['ddpg_batched_ms']:.3f} ms a path batched ({s['ps_over_batched']:.0f} x), "
            f"{s['ddpg_single_ms']:.1f} ms one path at a time."
        )
        times = d.get("backends", {})
        for what, key in (("one path at a time", "single_s"), ("all starts in one call", "batched_s")):
            got = times.get(key, {})
            if got:
                each = ", ".join(f"{b} {1e3 * v:.4g} ms" for b, v in sorted(got.items(), key=lambda kv: kv[1]))
                lines.append(f"pathrl.plan's backends a path, {what}: {each}.")
        if times.get("missing"):
            lines.append("Backends left out: " + "; ".join(f"{b}: {w}" for b, w in times["missing"].items()) + ".")
    else:
        lines.append(
            f"Per-path cost, same process: pseudo-spectral {s['ps_ms']:.2f} ms against the batched policy "
            f"{s['ddpg_batched_ms']:.3f} ms wall, a ratio of {s['ps_over_batched']:.0f} x "
            f"({s['ps_over_batched_cpu']:.0f} x in CPU time; the policy one path at a time: "
            f"{s['ddpg_single_ms']:.1f} ms wall)."
        )
    ref = cmp.methods.get("refined_policy")
    if ref is not None and ref.seeds is not None:
        counts = {k: ref.seeds.count(k) for k in ("policy", "tangent", "none")}
        lines.append(
            f"Refined policy (refine=ocp): seeded with the policy's path {counts['policy']}, with the tangent-graph "
            f"path {counts['tangent']} (the policy failed, or its seed's solve did), unsolved {counts['none']}."
        )
    return "\n".join(lines)


def _write_methods_csv(cmp: Comparison, path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_KEYS)
        w.writeheader()
        for r in cmp.rows:
            w.writerow({"run": str(cmp.run), **{k: r[k] for k in CSV_KEYS if k != "run"}})
        d = cmp.decision
        w.writerow(
            {
                "run": str(cmp.run),
                "key": "policy_decision",
                "method": "policy: one forward [1, 4]",
                "ms_per_path": 1e3 * d["policy_s"],
                "cpu_ms_per_path": 1e3 * d["policy_cpu_s"],
                "timing": "median per decision",
            }
        )
        w.writerow(
            {
                "run": str(cmp.run),
                "key": "replan_decision",
                "method": "pseudo-spectral: one re-plan",
                "success": 100 * d["replan_success"],
                "ms_per_path": 1e3 * d["replan_s"],
                "cpu_ms_per_path": 1e3 * d["replan_cpu_s"],
                "timing": f"median per decision over {d['replans']} states",
            }
        )
        if "planner_s" in d:
            w.writerow(
                {
                    "run": str(cmp.run),
                    "key": "planner_decision",
                    "method": f"pathrl.plan: one decision, the fastest backend (backend={d['planner_backend']})",
                    "ms_per_path": 1e3 * d["planner_s"],
                    "timing": "median of 5 rounds of 2000 calls",
                    "backend": d["planner_backend"],
                }
            )


def _start_cell(column: str, m: Method, res: MethodResult, optimum: np.ndarray | None, i: int):
    if column == "outcome":
        return Outcome.name(res.outcomes[i])
    if column == "steps":
        return int(res.steps[i])
    if column == "success":
        return int(res.success[i])
    if column == "length":
        return f"{res.lengths[i]:.4f}"
    if column == "ratio":
        return f"{res.lengths[i] / optimum[i]:.6f}" if optimum[i] > 0 else "nan"
    if column == "ms":
        return f"{1e3 * res.seconds[i]:.{m.ms_digits}f}"
    if column == "seed":
        return res.seeds[i]
    raise ValueError(f"{column!r} is not a compare_starts.csv column")


def write_starts_csv(cmp: Comparison, path: Path) -> None:
    """``compare_starts.csv``: ``x, y, heading0`` (DDPG's), the optima ``tg_length, tg_length_disc``, then per method
    (in :data:`~pathrl.compare.results.METHODS` order) ``<prefix>_<column>`` for its ``start_columns``."""
    tg, b = cmp.methods["tangent_graph"], cmp.methods["ddpg_batched"]
    head = ["x", "y", "heading0", "tg_length", "tg_length_disc"]
    head += [f"{METHODS[k].prefix}_{c}" for k in cmp.methods for c in METHODS[k].start_columns]
    optima = {k: cmp.optimum(k) for k in cmp.methods}
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        for i in range(len(cmp.starts)):
            row = [
                f"{float(cmp.starts[i, 0]):.4f}",
                f"{float(cmp.starts[i, 1]):.4f}",
                f"{float(b.headings0[i]):.6f}",
                f"{tg.lengths[i]:.4f}",
                f"{tg.lengths_to_disc[i]:.4f}",
            ]
            for key, res in cmp.methods.items():
                m = METHODS[key]
                row += [_start_cell(c, m, res, optima[key], i) for c in m.start_columns]
            w.writerow(row)


def write_outputs(cmp: Comparison, out: Path, scenario, examples: int = 6) -> None:
    """``compare.md``, ``compare.csv``, ``compare_starts.csv`` and ``compare_paths.png`` in ``out``."""
    n = len(cmp.starts)
    _write_methods_csv(cmp, out / "compare.csv")
    write_starts_csv(cmp, out / "compare_starts.csv")
    b, s = cmp.methods["ddpg_batched"], cmp.methods["ddpg_single"]
    same = int(((b.outcomes == s.outcomes) & (b.steps == s.steps)).sum())
    agree = ""
    for key, what in (("planner_batched", "all starts in one call"), ("planner_single", "one path at a time")):
        p = cmp.methods.get(key)
        if p is not None:
            k = int(((p.outcomes == b.outcomes) & (p.steps == b.steps)).sum())
            agree += f" pathrl.plan ({what}, backend={p.backend}) gave the env's outcome and steps for {k} of {n}."
    md = [
        f"# The trained policy against the reference solutions: `{cmp.run}`",
        "",
        f"    {_command(f'run={cmp.run}', cmp)}",
        "",
        f"{n - len(EXTRA_STARTS)} random starts (uniform in the start square outside the zones, "
        f"`torch.Generator().manual_seed({cmp.seed})`) plus (400, 400); scenario `{scenario.name}`. "
        f"Machine: {_machine()}. Build once: tangent graph {1e3 * cmp.methods['tangent_graph'].build_s:.1f} ms, "
        f"pseudo-spectral NLP {1e3 * cmp.methods['pseudo_spectral'].build_s:.0f} ms.",
        "",
        markdown_table(cmp),
        "",
        "Length ratios: the policy's flown length until it enters the goal disc (last segment cut at the disc) over "
        "the exact shortest path to the goal disc (`length_to_goal_disc`); pseudo-spectral `length` (V T, to the goal "
        "point) over the exact shortest path to the point (`length`). Ratios over successful starts only.",
        "Times: wall clock and this process's CPU time (`time.process_time`, one torch thread, IPOPT single-threaded); "
        "on a shared machine the wall time includes waiting for a core, the CPU time is the steadier number.",
        f"One path at a time and batched gave the same outcome and steps for {same} of {n} starts.{agree}",
        "",
        "Per-start data: `compare_starts.csv`; paths: `compare_paths.png`.",
    ]
    (out / "compare.md").write_text("\n".join(md) + "\n")
    plot_compare_paths(cmp, scenario, out / "compare_paths.png", examples=examples)


# ----------------------------------------------------------------------------- the figure
def example_starts(cmp: Comparison, k: int = 6) -> list[int]:
    """Starts to draw: (400, 400), the worst DDPG failure or ratio, then evenly spread others."""
    n = len(cmp.starts)
    picks = [n - 1] if n and EXTRA_STARTS and torch.allclose(cmp.starts[-1], torch.tensor(EXTRA_STARTS[0])) else []
    ok = cmp.methods["ddpg_batched"].outcomes == Outcome.SUCCESS
    fails = (~ok).nonzero().flatten().tolist()
    if fails:
        picks.append(fails[0])
    ratio = cmp.ratios("ddpg_batched")
    if np.isfinite(ratio).any():
        picks.append(int(np.nanargmax(ratio)))
    for i in np.linspace(0, max(n - 2, 0), num=k).astype(int).tolist():
        if len(picks) >= k:
            break
        if i not in picks:
            picks.append(i)
    seen = []
    for i in picks:
        if i not in seen:
            seen.append(i)
    return seen[:k]


# the references' lines in compare_paths.png (DDPG's path takes its outcome's colour, pathrl.outcomes.PALETTE)
REFERENCE_STYLE = {
    "tangent_graph": dict(color="black", ls="--", lw=1.0, label="shortest path (tangent graph)"),
    "pseudo_spectral": dict(color="#1f77b4", lw=1.3, label="pseudo-spectral"),
    "pseudo_spectral_heading": dict(color="#17becf", lw=0.9, ls="-.", label="pseudo-spectral, the policy's heading"),
    "refined_policy": dict(color="#9467bd", lw=1.0, ls=":", label="policy refined (refine=ocp)"),
}


def plot_compare_paths(cmp: Comparison, scenario, path: Path, examples: int = 6) -> Path:
    """One panel a start: DDPG, pseudo-spectral (free and fixed heading) and the exact shortest path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pathrl.plots import draw_world

    idx = example_starts(cmp, examples)
    cols = min(3, max(1, len(idx)))
    rows = max(1, math.ceil(len(idx) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.6 * rows), dpi=100, squeeze=False)
    (x0, x1), (y0, y1) = scenario.start_region
    pad = 0.08 * (x1 - x0)
    for ax in axes.flat[len(idx) :]:
        ax.axis("off")
    ddpg = cmp.methods["ddpg_batched"]
    rd_all, rp_all = cmp.ratios("ddpg_batched"), cmp.ratios("pseudo_spectral")
    for ax, i in zip(axes.flat, idx):
        draw_world(ax, scenario, start_region=True)
        for key, style in REFERENCE_STYLE.items():
            if key in cmp.methods:
                p = cmp.methods[key].paths[i]
                ax.plot(p[:, 0], p[:, 1], **style)
        p = ddpg.paths[i]
        name = Outcome.name(ddpg.outcomes[i])
        ax.plot(p[:, 0], p[:, 1], color=PALETTE[name], lw=1.3, label="policy")
        ax.plot(p[:1, 0], p[:1, 1], "o", color="black", ms=3)
        tag = f"policy x{rd_all[i]:.3f}" if name == "success" else f"policy {name}"
        ax.set_title(
            f"({float(cmp.starts[i, 0]):.0f}, {float(cmp.starts[i, 1]):.0f}): {tag}, PS x{_fmt(rp_all[i])}", fontsize=8
        )
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.tick_params(labelsize=6)
    if idx:
        axes.flat[0].legend(fontsize=6, loc="upper left", framealpha=0.85)
    fig.suptitle(f"{cmp.run.name}: paths from {len(idx)} starts (length / optimum in the titles)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- several runs
SEED_METRICS = (
    ("ddpg_success", "policy success %", 1),
    ("ddpg_ratio_median", "policy length / optimum (to the goal disc), median over successes", 4),
    ("ddpg_ratio_mean", "policy length / optimum, mean over successes", 4),
    ("ddpg_within_5pct", "policy successes within 5 % of the optimum, %", 1),
    ("ps_success", "pseudo-spectral success % (initial heading free)", 1),
    ("ps_ratio_median", "pseudo-spectral length / optimum (to the point), median", 5),
    ("ps_ratio_max", "pseudo-spectral length / optimum, max", 5),
    ("psh_success", "pseudo-spectral success % (initial heading = the policy's)", 1),
    ("ddpg_single_ms", "policy one path at a time, ms per path", 2),
    ("ddpg_batched_ms", "policy batched, ms per path", 3),
    ("ps_ms", "pseudo-spectral, ms per path", 2),
    ("ps_over_batched", "per-path cost: pseudo-spectral / batched policy (wall)", 0),
    ("ddpg_single_cpu_ms", "policy one path at a time, CPU ms per path", 2),
    ("ddpg_batched_cpu_ms", "policy batched, CPU ms per path", 3),
    ("ps_cpu_ms", "pseudo-spectral, CPU ms per path", 2),
    ("ps_over_batched_cpu", "per-path cost: pseudo-spectral / batched policy (CPU)", 0),
    ("planner_single_ms", "pathrl.plan (fastest backend) one path at a time, ms per path", 3),
    ("planner_batched_ms", "pathrl.plan (fastest backend) all starts in one call, ms per path", 4),
    ("ps_over_planner", "per-path cost: pseudo-spectral / pathrl.plan, all starts in one call (wall)", 0),
    ("ps_over_planner_single", "per-path cost: pseudo-spectral / pathrl.plan, one path at a time (wall)", 0),
    ("planner_decision_us", "time per decision: pathrl.plan's fastest backend, us (wall)", 1),
    ("replan_over_planner", "time per decision: re-plan / pathrl.plan's decision (wall)", 0),
    ("policy_decision_us", "time per decision: policy forward, us (wall)", 1),
    ("replan_ms", "time per decision: pseudo-spectral re-plan, ms (wall)", 1),
    ("replan_over_policy", "time per decision: re-plan / policy forward (wall)", 0),
    ("replan_over_policy_cpu", "time per decision: re-plan / policy forward (CPU)", 0),
)


def write_seed_table(comps: Sequence[Comparison], names: Sequence[str], out: Path) -> None:
    """``compare.md`` and ``compare.csv`` in ``out``: each headline number per run, mean and std."""
    sums = [c.summary for c in comps]
    runs = "runs=" + ",".join(str(c.run) for c in comps)
    cmd = _command(runs, comps[0]) if comps else f"python -m pathrl.compare {runs}"
    head = "| metric | " + " | ".join(names) + " | mean ± std |"
    lines = [
        f"# The trained policy against the reference solutions over {len(comps)} runs",
        "",
        f"    {cmd}",
        "",
        f"Machine: {_machine()}. Std: sample standard deviation over the runs (n = {len(comps)}).",
        "",
        head,
        "|" + "---|" * (len(names) + 2),
    ]
    rows = []
    for key, label, dg in SEED_METRICS:
        vals = [s[key] for s in sums]
        finite = [v for v in vals if math.isfinite(v)]
        mean = statistics.fmean(finite) if finite else math.nan
        std = statistics.stdev(finite) if len(finite) > 1 else math.nan
        cells = " | ".join(_fmt(v, dg) for v in vals)
        lines.append(f"| {label} | {cells} | {_fmt(mean, dg)} ± {_fmt(std, dg)} |")
        rows.append({"metric": key, **{n: v for n, v in zip(names, vals)}, "mean": mean, "std": std})
    lines += ["", "Per run: " + ", ".join(f"[`{n}`]({n}/compare.md)" for n in names) + "."]
    (out / "compare.md").write_text("\n".join(lines) + "\n")
    with open(out / "compare.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["metric", *names, "mean", "std"])
        w.writeheader()
        w.writerows(rows)
