"""Inspect a run's MCAP episode log from the command line (``docs/mcap.md``, "Inspect it from the command line").

Usage (``key=value``, the convention of every pathrl tool, :mod:`pathrl.cli`)::

    python -m pathrl.inspect logs/<run>                      # summary table by stage and outcome
    python -m pathrl.inspect logs/<run> episode=12           # the step table of episode 12
    python -m pathrl.inspect logs/<run> plot=paths.png episodes=0-9,42
    python -m pathrl.inspect run=logs/<run>/episodes.mcap stage=eval json=true

The run directory (its ``episodes.mcap``) or ``.mcap`` file is the bare first word or
``run=<path>``. The argparse spellings of earlier versions (``--episode 12``, ``--plot
paths.png``, ``--json``) still work, with a one-line deprecation notice on stderr.

The summary reads only the ``/episode`` messages (the step chunks are skipped),
so it takes seconds on a log of hundreds of megabytes. A resumed run's log is one
log in parts (``episodes.mcap``, ``episodes.part1.mcap``, ...; ``docs/mcap.md``,
"Resumed runs: one log in parts"): it is summarised whole, and one line names its parts. A cut file (a run killed
before the log was finished) is read up to its last complete chunk, with a
one-line notice on stderr; a missing, empty or non-MCAP file, an unknown argument
or a bad value is a one-line ``error: ...`` (exit status 2).
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

from pathrl.cli import Arg, boolean, parse, usage, wants_help
from pathrl.errors import ConfigError, check_writable, one_line_errors
from pathrl.mcap import OUTCOME_NAMES, STAGES, TERM_NAMES, LogData, read_log
from pathrl.outcomes import OUTCOMES, PALETTE

__all__ = ["main", "parse_ids", "summarize"]

TOOL = "pathrl.inspect"


def _ids(text: str) -> list[int] | None:
    """ids like 0-9,12 or 'all'"""
    if text.strip().lower() == "all":
        return None
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            a, b = (int(v) for v in part.split("-", 1)) if "-" in part[1:] else (int(part), int(part))
        except ValueError:
            raise ValueError("") from None
        if b < a:
            raise ValueError(f"{part} is a reversed range")
        out.extend(range(a, b + 1))
    if not out or min(out) < 0:
        raise ValueError("")
    return out


def parse_ids(text: str) -> list[int] | None:
    """``"0-3,7"`` -> ``[0, 1, 2, 3, 7]``; ``"all"`` -> ``None`` (every episode).

    Raises:
        ConfigError: not ids: nothing, a negative id, a reversed range such as ``5-2``.
    """
    try:
        return _ids(text)
    except ValueError as err:
        detail = f" ({err})" if str(err) else ""
        raise ConfigError(f"episodes must be {_ids.__doc__}, got {text!r}{detail}") from None


def _episodes(text: str) -> list[int] | str:
    """ids like 0-9,12 or 'all'"""  # the docstring is what pathrl.cli's error message calls the value
    ids = _ids(text)
    return "all" if ids is None else ids


def _stage(text: str) -> str:
    """one of train, eval, grid"""
    if text not in STAGES:
        raise ValueError("")
    return text


ARGS = (
    Arg("run", str, help="a run directory (its episodes.mcap) or an .mcap file; also the bare first word"),
    Arg("episode", int, None, help="print the step table of this episode"),
    Arg("plot", str, None, help="OUT.png: draw the chosen episodes' paths over the zones and goal"),
    Arg(
        "episodes",
        _episodes,
        None,
        help=f"episodes to plot: {_episodes.__doc__}; None: the last 20 (of stage if given)",
    ),
    Arg("stage", _stage, None, help="only this stage's episodes (table and default plot): " + ", ".join(STAGES)),
    Arg("json", boolean, False, help="print machine-readable JSON instead of tables"),
)


def _stats(episodes: list[dict]) -> dict:
    n = len(episodes)
    counts = {k: 0 for k in OUTCOME_NAMES}
    for e in episodes:
        counts[e["outcome"]] = counts.get(e["outcome"], 0) + 1
    mean = (lambda key: sum(e[key] for e in episodes) / n) if n else (lambda key: math.nan)
    return {
        "episodes": n,
        "outcomes": {k: counts[k] for k in OUTCOMES} | ({"running": counts["running"]} if counts["running"] else {}),
        "success_rate": counts["success"] / n if n else math.nan,
        "mean_return": mean("return"),
        "mean_steps": mean("steps"),
        "mean_path_length": mean("path_length"),
    }


def summarize(data: LogData, stage: str | None = None) -> dict:
    """Episodes by stage and outcome, success rate, mean return, steps and path length."""
    eps = [e for e in data.episodes if stage is None or e["stage"] == stage]
    stages = {s: _stats([e for e in eps if e["stage"] == s]) for s in STAGES}
    return {
        "file": str(data.path),
        "parts": [
            {
                "file": str(p.path),
                "part": p.number,
                "episodes": p.episodes,
                "complete": p.complete,
                "continues_from_frame": p.continues_from_frame,
                "damage": p.damage,
                "lost": p.lost,
            }
            for p in data.parts
        ],
        "recovered": data.recovered,
        "notice": data.notice,
        "damaged": data.damaged,
        "lost": data.lost,
        "scenario": (data.scenario or {}).get("name"),
        "train_every": data.settings.get("train_every"),
        "stages": {s: v for s, v in stages.items() if v["episodes"]},
        "all": _stats(eps),
    }


def _fmt(v, width: int, digits: int = 1) -> str:
    if isinstance(v, float):
        v += 0.0  # -0.0 -> 0.0
        return f"{v:>{width}.{digits}f}" if math.isfinite(v) else f"{'-':>{width}}"
    return f"{v!s:>{width}}"


def format_summary(s: dict) -> str:
    head = f"{s['file']}: {s['all']['episodes']} episodes"
    extra = [f"scenario {s['scenario']}"] if s["scenario"] else []
    if s["train_every"] is not None:
        extra.append(f"train_every {s['train_every']}: 1 training episode in {s['train_every']} logged")
    if extra:
        head += " (" + "; ".join(extra) + ")"
    n = len(s["parts"])
    names = ", ".join(Path(p["file"]).name for p in s["parts"])
    parts = f"log: {n} part{'s' if n != 1 else ''} ({names})"
    cols = ["stage", "episodes", *OUTCOMES, "success_rate", "mean_return", "mean_steps", "mean_path"]
    widths = [max(len(c), 6) for c in cols]
    lines = [head, parts, "  ".join(f"{c:>{w}}" if i else f"{c:<{w}}" for i, (c, w) in enumerate(zip(cols, widths)))]
    rows = list(s["stages"].items())
    if len(rows) != 1:
        rows.append(("all", s["all"]))
    for name, st in rows:
        vals = [
            st["episodes"],
            *(st["outcomes"][k] for k in OUTCOMES),
            f"{100 * st['success_rate']:.1f}%" if st["episodes"] else "-",
            st["mean_return"],
            st["mean_steps"],
            st["mean_path_length"],
        ]
        cells = [f"{name:<{widths[0]}}"] + [_fmt(v, w) for v, w in zip(vals, widths[1:])]
        lines.append("  ".join(cells))
    return "\n".join(lines)


def format_episode(ep: dict, steps: list[dict]) -> str:
    x, y = ep["start"]
    lines = [
        f"episode {ep['episode']} ({ep['stage']} #{ep['index']}, row {ep['row']}): start ({x:.2f}, {y:.2f}), "
        f"phi0 {math.degrees(ep['phi0']):.2f} deg, {ep['outcome']} after {ep['steps']} steps, "
        f"return {ep['return']:.3f}, path length {ep['path_length']:.1f}"
    ]
    if ep.get("info"):
        lines.append(f"info: {json.dumps(ep['info'])}")
    if not steps:
        lines.append(
            "no /step messages for this episode (grid episodes log a summary and a path; "
            "EpisodeLogger(grid_steps=True) logs their steps)"
        )
        return "\n".join(lines)
    terms = [k for k in TERM_NAMES if k in steps[0]["terms"]] + sorted(set(steps[0]["terms"]) - set(TERM_NAMES))
    cols = ["step", "time", "x", "y", "phi_deg", "action_deg", "reward", *terms, "outcome"]
    widths = [max(len(c), 10) for c in cols]
    widths[0] = 5
    lines.append("  ".join(f"{c:>{w}}" for c, w in zip(cols, widths)))
    for s in steps:
        vals = [
            s["step"],
            s["time"],
            s["x"],
            s["y"],
            math.degrees(s["phi"]),
            math.degrees(s["action"]),
            s["reward"],
            *(s["terms"][k] for k in terms),
        ]
        cells = [_fmt(s["step"], widths[0])]
        for i, (v, w) in enumerate(zip(vals[1:], widths[1:]), start=1):  # reward and terms: 5 significant digits
            cells.append(f"{float(v) + 0.0:>{w}.5g}" if i >= 6 else _fmt(float(v), w, 3 if i == 5 else 2))
        cells.append(f"{OUTCOME_NAMES[s['outcome']]:>{widths[-1]}}")
        lines.append("  ".join(cells))
    return "\n".join(lines)


def plot_paths(data: LogData, ids: Sequence[int], out: Path) -> None:
    """Draw the chosen episodes' paths over the zones, the goal and the start square."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Rectangle

    colors = PALETTE  # the project's one outcome palette (pathrl.outcomes)
    sc = data.scenario or {}
    fig, ax = plt.subplots(figsize=(7, 7))
    for cx, cy, r in sc.get("zones", []):
        ax.add_patch(Circle((cx, cy), r, color="#d92626", alpha=0.25, lw=0))
        ax.add_patch(Circle((cx, cy), r, fill=False, color="#d92626", lw=1.2))
    if "goal" in sc:
        gx, gy = sc["goal"]
        ax.add_patch(Circle((gx, gy), sc.get("goal_radius", 20.0), color="#1a59e6", alpha=0.6))
        ax.plot([gx], [gy], marker="*", color="#1a59e6", ms=12, zorder=5)
    if "start_region" in sc:
        (x0, x1), (y0, y1) = sc["start_region"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", color="grey", lw=0.8))
    by_outcome: dict[str, list] = {}
    starts: dict[str, list] = {}
    for eid in ids:
        ep = data.episode(eid)
        xy = data.path_xy(eid)
        by_outcome.setdefault(ep["outcome"], []).append(xy)
        starts.setdefault(ep["outcome"], []).append(ep["start"])
    lw = 1.2 if len(ids) <= 50 else 0.4
    for name, paths in by_outcome.items():
        ax.add_collection(
            LineCollection(
                paths, colors=colors.get(name, "black"), linewidths=lw, alpha=0.9, label=f"{name} ({len(paths)})"
            )
        )
        sx, sy = zip(*starts[name])
        ax.scatter(sx, sy, s=10 if len(ids) <= 50 else 2, color=colors.get(name, "black"), zorder=4)
    if "world" in sc:
        (w0, w1), (v0, v1) = sc["world"]
        ax.set_xlim(w0, w1)
        ax.set_ylim(v0, v1)
    else:
        ax.autoscale()
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{data.path.name}: {len(ids)} episode{'s' if len(ids) != 1 else ''}", fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


@one_line_errors
def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if wants_help(argv):
        print(usage(f"python -m {TOOL}", ARGS, __doc__))
        return 0
    values, _ = parse(argv, ARGS, TOOL, positional="run")
    args = SimpleNamespace(**values)
    if args.plot is not None:
        out = Path(args.plot)
        if not out.parent.is_dir():
            raise ConfigError(f"plot={args.plot}: the directory {out.parent} does not exist")
        if out.is_dir():
            raise ConfigError(f"plot={args.plot} is a directory, not a file")
        check_writable(out.parent, "plot")  # a RunFault (exit 1) before the log is read
    try:
        return _run(args)
    except BrokenPipeError:  # `... | head`: stop quietly
        sys.stdout = open(os.devnull, "w")
        return 0
    except OSError as err:
        raise ConfigError(f"{args.run}: {err.strerror or err}") from None


def _run(args) -> int:
    # 1. summaries only (fast), 2. the steps/paths of the episodes asked for
    data = read_log(args.run, steps=False)  # every chunk's CRC checked: damage is a warning naming the file
    if data.notice:
        print(f"{'warning' if data.damaged else 'notice'}: {data.notice}", file=sys.stderr)
    result: dict = {}
    plot_ids: list[int] = []
    if args.plot is not None:
        pool = [e["episode"] for e in data.episodes if args.stage is None or e["stage"] == args.stage]
        if args.episodes is None:
            plot_ids = pool[-20:]
        elif args.episodes == "all":
            plot_ids = pool
        else:
            for eid in args.episodes:
                data.episode(eid)  # a clear error for an id that is not in the log
            plot_ids = list(args.episodes)
        if not plot_ids:
            where = f" for stage {args.stage}" if args.stage else ""
            raise ConfigError(f"no episodes to plot in {data.path}{where}")
    wanted = set(plot_ids)
    if args.episode is not None:
        data.episode(args.episode)
        wanted.add(args.episode)
    if wanted:
        data = read_log(data.path, steps=wanted, validate_crcs=False)  # checked above; damaged chunks skipped
    if args.episode is not None:
        ep = data.episode(args.episode)
        steps = data.steps.get(args.episode, [])
        if args.json:
            result = {
                "file": str(data.path),
                "recovered": data.recovered,
                "notice": data.notice,
                "episode": ep,
                "steps": steps,
            }
        else:
            print(format_episode(ep, steps))
    else:
        summary = summarize(data, args.stage)
        if args.json:
            result = summary
        else:
            print(format_summary(summary))
    if args.plot is not None:
        plot_paths(data, plot_ids, Path(args.plot))
        if args.json:
            result["plot"] = {"file": args.plot, "episodes": plot_ids}
        else:
            print(f"wrote {args.plot} ({len(plot_ids)} episode{'s' if len(plot_ids) != 1 else ''})")
    if args.json:
        print(json.dumps(_clean(result), indent=1, allow_nan=False))
    return 0


def _clean(v):
    """NaN (an empty stage's means) -> null, so that the output is strict JSON."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return v


if __name__ == "__main__":
    sys.exit(main())
