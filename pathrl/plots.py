"""The figures of a run's results: the world, the feasible set's outcome map, planned paths (matplotlib, Agg).

Drawn by the caller (``train()``'s finish, :mod:`pathrl.evaluate`, ``python -m pathrl.plan plot=...``);
:class:`~pathrl.run_dir.RunDir` only reads and writes files. Colours: :data:`pathrl.outcomes.PALETTE`. The
paper's figures are :mod:`pathrl.figures`.

Examples:
    >>> sorted(OUTCOME_COLORS) == sorted(OUTCOMES)
    True
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from pathrl.outcomes import OUTCOMES, PALETTE, Outcome

__all__ = ["OUTCOME_COLORS", "draw_world", "example_indices", "import_matplotlib", "plot_feasible_set", "plot_plan"]

OUTCOME_COLORS = {k: PALETTE[k] for k in OUTCOMES}  # the finished outcomes' colours (the project's one palette)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def import_matplotlib() -> None:
    """The imports of :func:`plot_feasible_set` (pyplot on Agg, patches, lines) ahead of the drawing: the
    finish's figure process makes them while the run evaluates the grid (most of the figure's cost)."""
    _plt()
    import matplotlib.lines  # noqa: F401
    import matplotlib.patches  # noqa: F401


def draw_world(ax, scenario, start_region: bool = True) -> None:
    """Zones, goal (with its neighbourhood) and the start square on a matplotlib axis."""
    import matplotlib.patches as mpatches

    for cx, cy, r in scenario.zones:
        ax.add_patch(mpatches.Circle((cx, cy), r, facecolor="#555555", alpha=0.35, edgecolor="black", lw=1))
    gx, gy = scenario.goal
    ax.add_patch(mpatches.Circle((gx, gy), scenario.goal_radius, facecolor="gold", edgecolor="black", lw=1, zorder=5))
    ax.plot([gx], [gy], marker="*", color="black", ms=10, zorder=6)
    if start_region:
        (x0, x1), (y0, y1) = scenario.start_region
        ax.add_patch(mpatches.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8, edgecolor="gray"))
    ax.set_aspect("equal")


def example_indices(fs, k: int = 4, seed: int = 0) -> list[int]:
    """A few starts inside and outside the feasible set (for example paths)."""
    g = torch.Generator().manual_seed(seed)
    out = []
    for mask in (fs.feasible, ~fs.feasible):
        idx = mask.nonzero().flatten()
        if len(idx):
            out += idx[torch.randperm(len(idx), generator=g)[:k]].tolist()
    return out


def plot_feasible_set(fs, scenario, path: str | Path, title: str = "", examples: int = 4) -> Path:
    """The outcome map of ``fs`` (a :class:`~pathrl.feasible_set.FeasibleSet`) over the zones and goal, with
    example paths inside and outside the set, saved to ``path`` (a run's ``RunDir.figure_path``)."""
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    names = [Outcome.name(c) for c in fs.outcomes.tolist()]
    xy = fs.starts.numpy()
    n = fs.grid.get("n", 101)
    (x0, x1), (y0, y1) = scenario.start_region
    size = max(1.0, (6.4 * 120 / n) ** 2 * 0.35)
    for name, color in OUTCOME_COLORS.items():
        sel = [i for i, v in enumerate(names) if v == name]
        if sel:
            ax.scatter(xy[sel, 0], xy[sel, 1], s=size, c=color, marker="s", linewidths=0, alpha=0.55)
    draw_world(ax, scenario)
    if fs.paths is not None and examples:
        for i in example_indices(fs, examples):
            p = fs.paths[: int(fs.steps[i]) + 1, i].numpy()
            ok = bool(fs.feasible[i])
            ax.plot(p[:, 0], p[:, 1], color="#145214" if ok else "black", lw=1.3, ls="-" if ok else ":")
            ax.plot(p[:1, 0], p[:1, 1], "o", color="#145214" if ok else "black", ms=3)
    handles = [
        Line2D([], [], marker="s", ls="", color=c, label=f"{k} ({fs.counts().get(k, 0)})")
        for k, c in OUTCOME_COLORS.items()
    ]
    handles += [
        Line2D([], [], color="#145214", label="path from a feasible start"),
        Line2D([], [], color="black", ls=":", label="path from an infeasible start"),
    ]
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    pad = 0.05 * (x1 - x0)
    (wx0, wx1), (wy0, wy1) = scenario.world
    ax.set_xlim(max(wx0, x0 - pad), min(wx1, x1 + pad))
    ax.set_ylim(max(wy0, y0 - pad - 60), min(wy1, y1 + pad))
    title = title or f"feasible set: coverage {fs.coverage:.1f}%, area {fs.feasible_area:,.0f}"
    return _save(plt, fig, ax, path, title)


def plot_plan(result, scenario, path: str | os.PathLike, title: str = "", refined=None) -> Path:
    """The paths of ``result`` (a :class:`~pathrl.plan.Plan`) over the zones and goal, coloured by outcome
    (:data:`pathrl.outcomes.PALETTE`), saved to ``path``; ``refined`` (``[K, 2]`` arrays, e.g. ``refine=ocp``'s
    solved paths) drawn dashed in black beside them."""
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    draw_world(ax, scenario)
    for p, name in zip(result.paths, result.outcomes):
        ax.plot(p[:, 0], p[:, 1], color=PALETTE[name], lw=1.3)
        ax.plot(p[:1, 0], p[:1, 1], "o", color=PALETTE[name], ms=4)
    counts = {name: result.outcomes.count(name) for name in dict.fromkeys(result.outcomes)}
    handles = [Line2D([], [], color=PALETTE[k], label=f"{k} ({v})") for k, v in counts.items()]
    for p in refined or ():
        ax.plot(p[:, 0], p[:, 1], color="k", lw=1.0, ls="--")
    if refined:
        handles.append(Line2D([], [], color="k", ls="--", label=f"refined ({len(refined)})"))
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    (x0, x1), (y0, y1) = scenario.start_region
    pts = np.concatenate([np.array([[x0, y0], [x1, y1]]), *result.paths, *(refined or ())])
    (wx0, wx1), (wy0, wy1) = scenario.world
    pad = 0.05 * (x1 - x0)
    ax.set_xlim(max(wx0, pts[:, 0].min() - pad), min(wx1, pts[:, 0].max() + pad))
    ax.set_ylim(max(wy0, pts[:, 1].min() - pad), min(wy1, pts[:, 1].max() + pad))
    return _save(plt, fig, ax, path, title or f"{len(result)} path(s)")


def _save(plt, fig, ax, path: str | os.PathLike, title: str) -> Path:
    """Title and axis labels on ``ax``, ``fig`` saved to ``path`` and closed."""
    ax.set_title(title)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
