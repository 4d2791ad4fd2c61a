"""The paper's figures, redrawn from saved outputs (configs, ``feasible_set.json``, ``policy.pt2``).

    python -m pathrl.figures heatmap                               # Fig. p1, from the shipped config
    python -m pathrl.figures feasible static=RUN delta=RUN         # Figs. feasibleArea1 / feasibleArea2
    python -m pathrl.figures paths run=RUN[,RUN...]                # Figs. path_no_heading / paths_smart_heading
    python -m pathrl.figures triple run=RUN                        # Fig. training4 (three zones)
    python -m pathrl.figures all static=RUN delta=RUN [triple=RUN]

Arguments are ``key=value`` (:mod:`pathrl.cli`; ``python -m pathrl.figures <figure> help`` lists a
figure's); the ``--run RUN`` spellings of earlier versions still work, with a deprecation note.

Nothing is retrained:

* ``heatmap``: eq. e:reward2 with ``w3 = 0``, ``w1 Ñ(P, Pf, S1) - w2 sum_i Ñ(P, P_i, S2)``, over
  the start square, from a config only (the shipped ``scenario/single`` and
  ``reward/apf_static``, or ``run``'s scenario and weights). In the paper's units
  (the reward's ``scale`` is not applied).
* ``feasible``: the outcome maps of two runs side by side, read from their
  ``feasible_set.json`` and ``.hydra/config.yaml`` only (the paper's baseline,
  apf_static without smart heading, against apf_delta with smart heading).
* ``paths``: a few starts inside and outside a run's feasible set (from its json),
  re-flown with its exported ``policy.pt2`` (deterministic, so the outcomes are the
  json's; a mismatch is reported in the title). Named ``paths_smart_heading.png`` or
  ``path_no_heading.png`` after the run's ``env.smart_heading``.
* ``triple``: a three-zone run's outcome map, its fixed start and spread, the exact
  shortest path from that start and re-flown example paths in green with their smart
  initial headings in pink (Fig. training4).

PNGs go to ``docs/figures/`` (``out=`` to change), named after the paper's figure labels.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from pathrl import cli
from pathrl.config import load_group, to_dict
from pathrl.errors import ConfigError, check_writable, one_line_errors

__all__ = [
    "reward2_field",
    "heatmap_grid",
    "plot_heatmap",
    "outcome_image",
    "plot_feasible",
    "plot_paths",
    "plot_triple",
    "main",
]

FIG_DIR = Path("docs") / "figures"  # relative to the current directory
DPI = 110


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ----------------------------------------------------------------------------- saved outputs
def load_config(run: str | Path):
    """A run's resolved config (``.hydra/config.yaml``); needs nothing else of the run."""
    run = Path(run)
    path = run / ".hydra" / "config.yaml"
    if not run.is_dir():
        raise ConfigError(f"run={run}: no such run directory")
    if not path.is_file():
        raise ConfigError(f"run={run}: no .hydra/config.yaml (not a pathrl run directory)")
    from pathrl.run_dir import RunDir
    from pathrl.validation import TOOL_GROUPS, validate_cfg

    cfg = RunDir(run).load_config()  # a damaged file is a one-line error
    validate_cfg(cfg, groups=TOOL_GROUPS, saved=True)  # the keys the figures read, checked as a run checks them
    return cfg


def load_feasible_set(run: str | Path) -> dict:
    """A run's ``feasible_set.json``, checked for the keys the figures read."""
    from pathrl.feasible_set import FeasibleSet

    path = Path(run) / "feasible_set.json"
    fs = FeasibleSet.load(path)
    for key in ("starts", "outcomes", "grid", "coverage"):
        if key not in fs:
            raise ConfigError(f"{path}: no {key!r} (not a feasible_set.json)")
    return fs


def _scenario(cfg):
    from pathrl.build import make_scenario

    return make_scenario(cfg)


def _label(cfg) -> str:
    heading = (
        "smart heading" if cfg.env.smart_heading else f"no smart heading (initial heading {cfg.env.initial_heading})"
    )
    return f"{cfg.reward.name}, {heading}"


# ----------------------------------------------------------------------------- Fig. p1
def reward2_field(points: torch.Tensor, scenario, reward_cfg) -> torch.Tensor:
    """Eq. e:reward2 with ``w3 = 0`` at ``points [N, 2]``: ``w1 Ñ(P,Pf,S1) - w2 sum_i Ñ(P,P_i,S2)``, ``[N]``.

    ``reward_cfg`` supplies ``w1, w2, S1, S2`` (any of the reward groups); ``scale`` and
    the step and terminal terms are not part of eq. e:reward2 and are not applied.
    """
    from pathrl.rewards import normalized_gaussian

    try:
        w1, w2 = float(reward_cfg["w1"]), float(reward_cfg["w2"])
        s1 = torch.tensor(reward_cfg["S1"], dtype=torch.float64)
        s2 = torch.tensor(reward_cfg["S2"], dtype=torch.float64)
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f"reward: needs w1, w2, S1, S2 for the heat map ({err})") from None
    p = torch.as_tensor(points, dtype=torch.float64).reshape(-1, 2)
    goal = torch.tensor([scenario.goal], dtype=torch.float64)
    attract = normalized_gaussian(p, goal, torch.linalg.inv(s1))[:, 0]
    if scenario.centers.numel():
        repel = normalized_gaussian(p, scenario.centers.double(), torch.linalg.inv(s2)).sum(-1)
    else:
        repel = torch.zeros_like(attract)
    return w1 * attract - w2 * repel


def heatmap_grid(scenario, reward_cfg, n: int = 201) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(xs [n], ys [n], values [n, n])`` of :func:`reward2_field` over the start square.

    ``values[j, i]`` is the field at ``(xs[i], ys[j])``.
    """
    (x0, x1), (y0, y1) = scenario.start_region
    xs = torch.linspace(x0, x1, n, dtype=torch.float64)
    ys = torch.linspace(y0, y1, n, dtype=torch.float64)
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    vals = reward2_field(torch.stack((gx.reshape(-1), gy.reshape(-1)), -1), scenario, reward_cfg).reshape(n, n)
    return xs.numpy(), ys.numpy(), vals.numpy()


def plot_heatmap(path: str | Path, run: str | Path | None = None, n: int = 201) -> Path:
    """Fig. p1: the heat map of eq. e:reward2 (``w3 = 0``), and its repulsive part alone beside it.

    From ``run``'s config, or the shipped ``scenario/single`` + ``reward/apf_static``.
    """
    from pathrl.scenario import Scenario

    if run is None:
        scenario = Scenario.from_config(load_group("scenario", "single"))
        rcfg, source = load_group("reward", "apf_static"), "conf/scenario/single.yaml, conf/reward/apf_static.yaml"
    else:
        cfg = load_config(run)
        scenario, rcfg, source = _scenario(cfg), to_dict(cfg.reward), f"{run}/.hydra/config.yaml"
    xs, ys, vals = heatmap_grid(scenario, rcfg, n)
    no_goal = dict(rcfg, w1=0.0)
    _, _, rep = heatmap_grid(scenario, no_goal, n)
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.8), dpi=DPI)
    extent = (xs[0], xs[-1], ys[0], ys[-1])
    for ax, v, title in (
        (axes[0], vals, f"eq. e:reward2, w3 = 0: w1 = {float(rcfg['w1']):g}, w2 = {float(rcfg['w2']):g}"),
        (axes[1], rep, "its repulsive part, -w2 sum Ñ(P, P_i, S2)"),
    ):
        im = ax.imshow(v, origin="lower", extent=extent, cmap="jet", interpolation="nearest")
        ax.contour(xs, ys, v, levels=12, colors="white", linewidths=0.4, alpha=0.7)
        for cx, cy, r in scenario.zones:
            ax.add_patch(plt.Circle((cx, cy), r, fill=False, edgecolor="white", lw=1.2, ls="--"))
        ax.plot(*scenario.goal, marker="*", color="white", ms=12, markeredgecolor="black")
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    fig.suptitle(f"Fig. p1: reward heat map over the start square ({source})", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


# ----------------------------------------------------------------------------- outcome maps
OUTCOME_RGB = {
    "success": (0.17, 0.63, 0.17),
    "collision": (0.84, 0.15, 0.16),
    "out_of_bounds": (0.58, 0.40, 0.74),
    "timeout": (1.0, 0.50, 0.05),
}


def outcome_image(fs: dict) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The json's outcomes as an RGBA image on its grid (transparent where no start), and its extent."""
    g = fs["grid"]
    n = int(g["n"])
    (x0, x1), (y0, y1) = g["x"], g["y"]
    img = np.zeros((n, n, 4))
    xy = np.asarray(fs["starts"], dtype=np.float64).reshape(-1, 2)
    i = np.rint((xy[:, 0] - x0) / (x1 - x0) * (n - 1)).astype(int).clip(0, n - 1)
    j = np.rint((xy[:, 1] - y0) / (y1 - y0) * (n - 1)).astype(int).clip(0, n - 1)
    for k, name in enumerate(fs["outcomes"]):
        img[j[k], i[k], :3] = OUTCOME_RGB.get(name, (0.5, 0.5, 0.5))
        img[j[k], i[k], 3] = 1.0
    hx, hy = (x1 - x0) / (2 * (n - 1)), (y1 - y0) / (2 * (n - 1))
    return img, (x0 - hx, x1 + hx, y0 - hy, y1 + hy)


def _draw_outcomes(ax, fs: dict, scenario, alpha: float = 0.6) -> None:
    from matplotlib.lines import Line2D

    from pathrl.plots import draw_world

    img, extent = outcome_image(fs)
    ax.imshow(img, origin="lower", extent=extent, alpha=alpha, interpolation="nearest")
    draw_world(ax, scenario)
    counts = {k: fs["outcomes"].count(k) for k in OUTCOME_RGB}
    handles = [Line2D([], [], marker="s", ls="", color=c, label=f"{k} ({counts[k]})") for k, c in OUTCOME_RGB.items()]
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)


def _limits(ax, scenario, paths: Sequence[np.ndarray] = ()) -> None:
    (x0, x1), (y0, y1) = scenario.start_region
    pad = 0.06 * (x1 - x0)
    lo = np.array([x0 - pad, y0 - pad])
    hi = np.array([x1 + pad, y1 + pad])
    for p in paths:
        if len(p):
            lo = np.minimum(lo, p.min(0) - 10)
            hi = np.maximum(hi, p.max(0) + 10)
    (wx0, wx1), (wy0, wy1) = scenario.world
    ax.set_xlim(max(lo[0], wx0), min(hi[0], wx1))
    ax.set_ylim(max(lo[1], wy0), min(hi[1], wy1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def plot_feasible(static_run: str | Path, delta_run: str | Path, path: str | Path) -> Path:
    """Figs. feasibleArea1 and feasibleArea2 side by side, from the two runs' json and config only."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.6), dpi=DPI)
    for ax, run, fig_name in ((axes[0], static_run, "feasibleArea1"), (axes[1], delta_run, "feasibleArea2")):
        cfg = load_config(run)
        fs = load_feasible_set(run)
        scenario = _scenario(cfg)
        _draw_outcomes(ax, fs, scenario)
        _limits(ax, scenario)
        area = fs.get("feasible_area", math.nan)
        paper = ("apf_static", False) if fig_name == "feasibleArea1" else ("apf_delta", True)
        warn = (
            ""
            if (cfg.reward.name, bool(cfg.env.smart_heading)) == paper
            else (f"\n(not the paper's setting: {paper[0]}, smart heading {'on' if paper[1] else 'off'})")
        )
        ax.set_title(
            f"Fig. {fig_name}: {Path(run).name}\n{_label(cfg)}\ncoverage {fs['coverage']:.2f} %, "
            f"feasible area {area:,.0f}{warn}",
            fontsize=8,
        )
    fig.tight_layout()
    return _save(fig, path)


# ----------------------------------------------------------------------------- example paths
def _pick_examples(fs: dict, k: int, seed: int) -> list[int]:
    """``k`` starts inside and ``k`` outside the feasible set, drawn with a seeded generator."""
    g = torch.Generator().manual_seed(int(seed))
    ok = torch.tensor([o == "success" for o in fs["outcomes"]])
    out = []
    for mask in (ok, ~ok):
        idx = mask.nonzero().flatten()
        if len(idx):
            out += idx[torch.randperm(len(idx), generator=g)[:k]].tolist()
    return out


@torch.no_grad()
def refly(run: str | Path, starts: np.ndarray):
    """Re-fly ``starts [K, 2]`` with the run's ``policy.pt2`` in its env: ``(outcome names, paths, headings0)``."""
    from pathrl.build import make_eval_env, make_reward
    from pathrl.evaluate import load_run
    from pathrl.feasible_set import fly
    from pathrl.program import load_policy
    from pathrl.rewards import Outcome

    cfg = load_run(run)
    scenario = _scenario(cfg)
    reward = make_reward(cfg, scenario)
    policy = load_policy(Path(run) / "policy.pt2")
    env = make_eval_env(cfg, scenario, reward, num_envs=len(starts))
    outcomes, steps, headings0, paths, _ = fly(policy, env, torch.as_tensor(starts, dtype=torch.float32))
    per = [paths[: int(steps[i]) + 1, i].numpy() for i in range(len(starts))]
    return [Outcome.name(c) for c in outcomes.tolist()], per, headings0.numpy()


def _draw_paths(ax, names, paths, headings0, expected=None, ok_color="#145214", heading_color=None) -> int:
    """Draw re-flown paths (solid: success, dotted: failure); returns how many differ from ``expected``."""
    mismatches = 0
    for k, (name, p) in enumerate(zip(names, paths)):
        ok = name == "success"
        ax.plot(p[:, 0], p[:, 1], color=ok_color if ok else "black", lw=1.3, ls="-" if ok else ":")
        ax.plot(p[:1, 0], p[:1, 1], "o", color=ok_color if ok else "black", ms=3.5)
        if heading_color is not None:
            h = float(headings0[k])
            ax.annotate(
                "",
                xy=(p[0, 0] + 60 * math.cos(h), p[0, 1] + 60 * math.sin(h)),
                xytext=(p[0, 0], p[0, 1]),
                arrowprops=dict(arrowstyle="->", color=heading_color, lw=1.5),
            )
        if expected is not None and expected[k] != name:
            mismatches += 1
    return mismatches


def plot_paths(
    run: str | Path, path: str | Path | None = None, examples: int = 4, seed: int = 0, out_dir: str | Path = FIG_DIR
) -> Path:
    """Figs. path_no_heading / paths_smart_heading: example paths inside and outside the run's feasible set."""
    from matplotlib.lines import Line2D

    cfg = load_config(run)
    fs = load_feasible_set(run)
    scenario = _scenario(cfg)
    idx = _pick_examples(fs, examples, seed)
    starts = np.asarray(fs["starts"], dtype=np.float64)[idx]
    names, paths, heads = refly(run, starts)
    expected = [fs["outcomes"][i] for i in idx]
    fig_name = "paths_smart_heading" if cfg.env.smart_heading else "path_no_heading"
    if path is None:
        path = Path(out_dir) / f"{fig_name}.png"
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.6, 6.6), dpi=DPI)
    _draw_outcomes(ax, fs, scenario, alpha=0.3)
    bad = _draw_paths(ax, names, paths, heads, expected, heading_color="#e377c2")
    handles = [
        Line2D([], [], color="#145214", label="path from a start inside the set"),
        Line2D([], [], color="black", ls=":", label="path from a start outside the set"),
        Line2D([], [], color="#e377c2", label="initial heading"),
    ]
    ax.add_artist(ax.get_legend())
    ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.85)
    _limits(ax, scenario, paths)
    note = "re-flown outcomes match feasible_set.json" if not bad else f"{bad} re-flown outcome(s) differ from the json"
    ax.set_title(
        f"Fig. {fig_name}: {Path(run).name} ({_label(cfg)})\ncoverage {fs['coverage']:.2f} %; "
        f"{len(idx)} examples re-flown with policy.pt2; {note}",
        fontsize=8,
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_triple(run: str | Path, path: str | Path, examples: int = 4, seed: int = 0) -> Path:
    """Fig. training4: a three-zone run's feasible set, its start, the optimal path, green test paths."""
    import matplotlib.patches as mpatches
    from matplotlib.lines import Line2D

    from pathrl.baselines import TangentGraph

    cfg = load_config(run)
    fs = load_feasible_set(run)
    scenario = _scenario(cfg)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 7.0), dpi=DPI)
    _draw_outcomes(ax, fs, scenario, alpha=0.45)
    handles = []
    paths = []
    if scenario.start is not None:
        sx, sy = scenario.start
        sp = scenario.start_spread
        if sp > 0:
            ax.add_patch(mpatches.Rectangle((sx - sp, sy - sp), 2 * sp, 2 * sp, fill=False, ec="blue", lw=1.0, ls="--"))
        ax.plot([sx], [sy], marker="D", color="blue", ms=6, zorder=7)
        opt = TangentGraph(scenario).query((sx, sy))
        if opt.feasible:
            ax.plot(opt.waypoints[:, 0], opt.waypoints[:, 1], color="blue", lw=1.2, ls="--", zorder=6)
            handles.append(
                Line2D([], [], color="blue", ls="--", label=f"shortest path from the training start ({opt.length:.0f})")
            )
        handles.append(Line2D([], [], marker="D", ls="", color="blue", label=f"training start {[sx, sy]} +/- {sp:g}"))
    if examples and (Path(run) / "policy.pt2").is_file():
        idx = _pick_examples(fs, examples, seed)
        starts = np.asarray(fs["starts"], dtype=np.float64)[idx]
        if scenario.start is not None:
            starts = np.vstack((np.asarray([scenario.start]), starts))
        names, paths, heads = refly(run, starts)
        _draw_paths(ax, names, paths, heads, ok_color="#00a000", heading_color="#e377c2")
        handles += [
            Line2D([], [], color="#00a000", label="test path (success)"),
            Line2D([], [], color="black", ls=":", label="test path (failure)"),
            Line2D(
                [], [], color="#e377c2", label="smart initial heading" if cfg.env.smart_heading else "initial heading"
            ),
        ]
    if handles:
        ax.add_artist(ax.get_legend())
        ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.85)
    _limits(ax, scenario, paths)
    ax.set_title(
        f"Fig. training4: {Path(run).name} ({scenario.name}, {_label(cfg)})\n"
        f"coverage {fs['coverage']:.2f} %, feasible area {fs.get('feasible_area', math.nan):,.0f}",
        fontsize=8,
    )
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path) -> Path:
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- CLI
def _at_least(minimum: int):
    def convert(text: str) -> int:
        v = int(text)
        if v < minimum:
            raise ValueError()
        return v

    convert.__doc__ = f"an integer >= {minimum}"
    return convert


_OUT = cli.Arg("out", str, str(FIG_DIR), "output folder")
FIGURE_ARGS = {
    "heatmap": (
        cli.Arg("run", str, None, "take the scenario and weights from this run (None: the shipped config)"),
        cli.Arg("n", _at_least(2), 201, "grid points per side"),
        _OUT,
    ),
    "feasible": (
        cli.Arg("static", str, help="the apf_static run without smart heading"),
        cli.Arg("delta", str, help="the apf_delta run with smart heading"),
        _OUT,
    ),
    "paths": (
        cli.Arg("run", str, help="run directories, comma-separated (one figure each)"),
        cli.Arg("examples", _at_least(0), 4, "starts inside and outside the set"),
        cli.Arg("seed", int, 0, "seed of the examples' choice"),
        _OUT,
    ),
    "triple": (
        cli.Arg("run", str, help="the three-zone run"),
        cli.Arg("examples", _at_least(0), 4, "starts inside and outside the set"),
        _OUT,
    ),
    "all": (
        cli.Arg("static", str, None, "apf_static run without smart heading"),
        cli.Arg("delta", str, None, "apf_delta run with smart heading"),
        cli.Arg("triple", str, None, "three-zone run"),
        _OUT,
    ),
}


def _join_runs(argv: Sequence[str]) -> list[str]:
    """``--run a --run b`` (the repeatable option of earlier versions) or ``run=a run=b`` -> one ``run=a,b``."""
    values, rest, old, i = [], [], False, 0
    while i < len(argv):
        a = argv[i]
        if a == "--run" and i + 1 < len(argv):
            values.append(argv[i + 1])
            old, i = True, i + 2
            continue
        if a.startswith("--run="):
            values.append(a[len("--run=") :])
            old = True
        elif a.startswith("run="):
            values.append(a[len("run=") :])
        else:
            rest.append(a)
        i += 1
    if len(values) < 2:
        return list(argv)
    return [("--run=" if old else "run=") + ",".join(values), *rest]


def _usage() -> str:
    return "\n\n".join([__doc__.strip()] + [cli.usage(f"pathrl.figures {k}", v) for k, v in FIGURE_ARGS.items()])


def _check_runs(name: str, args: dict) -> None:
    """Before any figure is drawn: every run's config (validated), and the files each figure reads
    (``feasible_set.json``; ``policy.pt2`` for the re-flown paths)."""
    from pathrl.program import load_policy

    for key in ("run", "static", "delta", "triple"):
        for run in (args.get(key) or "").split(","):
            if not run:
                continue
            load_config(run)
            if name == "heatmap":
                continue
            load_feasible_set(run)
            if name == "paths" or (name == "all" and key in ("static", "delta")):
                load_policy(Path(run) / "policy.pt2")


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    """``python -m pathrl.figures <figure> key=value ...`` (:data:`FIGURE_ARGS` lists each figure's arguments)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return
    name, words = argv[0], argv[1:]
    if name not in FIGURE_ARGS:
        raise ConfigError(f"pathrl.figures: {name!r} is not a figure ({', '.join(FIGURE_ARGS)})")
    tool = f"pathrl.figures {name}"
    if cli.wants_help(words):
        print(cli.usage(tool, FIGURE_ARGS[name]))
        return
    args, _ = cli.parse(_join_runs(words) if name == "paths" else words, FIGURE_ARGS[name], tool)
    out = Path(args["out"])
    _check_runs(name, args)
    check_writable(out, "out")  # a RunFault (exit 1) before any work
    made: list[Path] = []
    if name == "heatmap":
        made.append(plot_heatmap(out / "p1_heatmap.png", args["run"], args["n"]))
    elif name == "feasible":
        made.append(plot_feasible(args["static"], args["delta"], out / "feasibleArea1_vs_2.png"))
    elif name == "paths":
        runs = [r for r in args["run"].split(",") if r]
        if not runs:
            raise ConfigError(f"{tool}: run= must name at least one run directory")
        made += [plot_paths(r, examples=args["examples"], seed=args["seed"], out_dir=out) for r in runs]
    elif name == "triple":
        made.append(plot_triple(args["run"], out / "training4.png", examples=args["examples"]))
    else:  # all
        static, delta, triple = args["static"], args["delta"], args["triple"]
        made.append(plot_heatmap(out / "p1_heatmap.png"))
        if static and delta:
            made.append(plot_feasible(static, delta, out / "feasibleArea1_vs_2.png"))
        for r in (static, delta):
            if r:
                made.append(plot_paths(r, out_dir=out))
        if triple:
            made.append(plot_triple(triple, out / "training4.png"))
        skipped = [
            f
            for f, ok in (
                ("feasibleArea1_vs_2 (needs static= and delta=)", static and delta),
                ("training4 (needs triple=)", triple),
            )
            if not ok
        ]
        if skipped:
            print("skipped: " + "; ".join(skipped))
    for p in made:
        print(f"{p} ({p.stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
