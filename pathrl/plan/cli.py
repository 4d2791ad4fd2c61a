"""Plan paths from given starts with a saved run's policy (the command line of pathrl.plan).

    python -m pathrl.plan run=logs/runs/<run> start=[400,400]
    python -m pathrl.plan run=logs/runs/<run> starts=[[400,400],[-300,100]] plot=paths.png json=plan.json
    python -m pathrl.plan logs/runs/<run> start=[400,400] backend=onnx max_steps=400
    python -m pathrl.plan run=logs/runs/<run> start=[400,400] refine=ocp heading0=-90
    python -m pathrl.plan scenario=triple start=[400,400]      # the shipped any-map policy, on any map

Arguments (``key=value``, :mod:`pathrl.cli`; the bare first word is ``run``): ``run`` (a finished
run directory; without it ``scenario`` is required and the policy is the one shipped in the package,
:mod:`pathrl.policies`: ``experiment=any_map``'s, docs/anymap.md), ``scenario`` (the map to plan on, a
scenario file's name or ``random<n>_s<seed>``: with the shipped policy, or with an any-map run's;
default the run's own map), ``start`` (one ``[x, y]``) or ``starts`` (``[[x, y], ...]``), ``max_steps``
(default the run's ``env.max_steps``), ``plot`` (``FILE.png``: the paths over the zones,
:func:`pathrl.plots.plot_plan`), ``json`` (``FILE``: the result; both in an existing directory), ``backend``
(``torch``: the run's ``policy.pt2``; ``onnx``: its ``policy.onnx`` with onnxruntime, :mod:`pathrl.export`; ``numpy``:
``policy.pt2``'s weights in numpy and each path flown alone in Python scalars, :mod:`pathrl.scalar`; ``c``:
the same rules in C, compiled on first use with the system's C compiler, :mod:`pathrl.native`: the fastest
for one or a few starts), ``heading0`` (the initial heading in degrees, one for every start; default the run's:
the smart heading), ``refine`` (``ocp``: each flown path seeds the minimum-time solve with the initial heading
fixed, :mod:`pathrl.plan.refine`; ``seeds`` the guesses tried in order, default ``[policy,tangent]``;
``pick`` ``first`` or ``shortest``; ``retry`` (default true) the turn seeds where every seed fails; ``workers``
processes solving in parallel; ``plot`` draws each refined path, dashed, beside the flown one).

Prints each path's outcome, steps, flown length and its ratio to the exact optimum; with ``refine=ocp`` the
refined length beside the flown one and the tangent-graph bound, the seed used, the solve's status and time.

Examples:
    >>> _start("400, -300"), _backend("c")
    ([400.0, -300.0], 'c')
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from pathrl.cli import Arg, boolean, parse, positive_int, usage, wants_help
from pathrl.errors import ConfigError, one_line_errors
from pathrl.plan.backends import BACKENDS, ONE_BY_ONE
from pathrl.plan.planner import Planner

__all__ = ["main", "ARGS"]


def _numbers(text: str):
    import yaml

    text = text.strip()
    if not text.startswith("["):
        text = f"[{text}]"
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(str(err).splitlines()[0]) from None


def _start(text: str) -> list[float]:
    """a point [x, y]"""
    v = _numbers(text)
    if not (isinstance(v, list) and len(v) == 2):
        raise ValueError("")
    return [_coordinate(c) for c in v]


def _starts(text: str) -> list[list[float]]:
    """a list of points [[x, y], ...]"""
    v = _numbers(text)
    if not (isinstance(v, list) and v and all(isinstance(p, list) and len(p) == 2 for p in v)):
        raise ValueError("")
    return [[_coordinate(c) for c in p] for p in v]


def _coordinate(v) -> float:
    """A number, as YAML reads it or as Python writes it (``1e9``, ``nan`` and ``inf`` are strings to YAML);
    not finite is allowed here, :func:`_check_finite` names it."""
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ValueError("")
    try:
        return float(v)
    except ValueError:
        raise ValueError("") from None


def _check_finite(points: list[list[float]], key: str) -> None:
    """Every coordinate finite, else the :class:`ConfigError` naming ``key`` (and the point, for ``starts``)."""
    for i, p in enumerate(points):
        if not all(math.isfinite(c) for c in p):
            name = key if key == "start" else f"{key}[{i}]"
            raise ConfigError(f"pathrl.plan: {name} must be finite, got {p}")


def _backend(text: str) -> str:
    """torch, onnx, numpy or c"""
    if text not in BACKENDS:
        raise ValueError("")
    return text


def _refine(text: str) -> str:
    """ocp"""
    if text != "ocp":
        raise ValueError("")
    return text


def _heading(text: str) -> float:
    """an angle in degrees"""
    v = float(text)
    if not math.isfinite(v):
        raise ValueError("")
    return v


def _seeds(text: str) -> list[str]:
    """a list of policy, tangent, line"""
    from pathrl.plan.refine import REFINE_SEEDS

    v = _numbers(text)
    if not (isinstance(v, list) and v and all(isinstance(c, str) and c in REFINE_SEEDS for c in v)):
        raise ValueError("")
    return v


def _pick(text: str) -> str:
    """first or shortest"""
    if text not in ("first", "shortest"):
        raise ValueError("")
    return text


ARGS = (
    Arg("run", str, None, help="a finished run directory (also the bare first word); none: the shipped any-map policy"),
    Arg("scenario", str, None, help="the map (with no run or an any-map run; default the run's own map)"),
    Arg("start", _start, None, help="one start [x, y]"),
    Arg("starts", _starts, None, help="several starts [[x, y], ...]"),
    Arg("max_steps", positive_int, None, help="episode limit (default the run's env.max_steps)"),
    Arg("plot", str, None, help="FILE.png: draw the paths over the zones and goal"),
    Arg("json", str, None, help="FILE: write the result as JSON"),
    Arg(
        "backend",
        _backend,
        "torch",
        help="torch (policy.pt2), onnx (policy.onnx, onnxruntime), numpy (one path at a time) or c (the same in C, "
        "compiled on first use: fastest for a few)",
    ),
    Arg("heading0", _heading, None, help="initial heading, degrees (default the run's: the smart heading)"),
    Arg("refine", _refine, None, help="ocp: refine each flown path with the minimum-time solve it seeds"),
    Arg("seeds", _seeds, ["policy", "tangent"], help="with refine=ocp: the guesses tried in order"),
    Arg("pick", _pick, "first", help="with refine=ocp: first (successful solve) or shortest (of every seed)"),
    Arg(
        "retry",
        boolean,
        True,
        help="with refine=ocp: where every seed fails, a full-rate first turn, then the tangent graph",
    ),
    Arg("workers", positive_int, 1, help="with refine=ocp: processes solving in parallel"),
)


@one_line_errors
def main(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or wants_help(argv):
        print(usage("pathrl.plan", ARGS, __doc__.split("\n\n")[0]))
        return
    args, _ = parse(argv, ARGS, tool="pathrl.plan", positional="run")
    if (args["start"] is None) == (args["starts"] is None):
        raise ConfigError("pathrl.plan: give start=[x,y] or starts=[[x,y],...] (one of them)")
    key = "start" if args["start"] is not None else "starts"
    points = [args["start"]] if key == "start" else args["starts"]
    _check_finite(points, key)
    for name in ("json", "plot"):  # where the outputs go: an existing directory that takes a file, before any work
        if args[name]:
            out = Path(args[name])
            if out.is_dir():
                raise ConfigError(f"pathrl.plan: {name}={args[name]} is a directory, not a file")
            if not out.parent.is_dir():
                raise ConfigError(f"pathrl.plan: {name}={args[name]}: the directory {out.parent} does not exist")
    from pathrl.build import make_scenario
    from pathrl.run_dir import RunDir, atomic_write, check_writable
    from pathrl.validation import TOOL_GROUPS, validate_cfg

    shipped = args["run"] is None
    if shipped and args["scenario"] is None:
        raise ConfigError("pathrl.plan: give run=<run dir>, or scenario=<a map> for the shipped any-map policy")
    if shipped:
        from pathrl.policies import any_map_run

        rd = any_map_run()
    else:
        rd = RunDir(args["run"])
    rd.require_finished()
    cfg = rd.load_config()
    validate_cfg(cfg, groups=TOOL_GROUPS, saved=True)  # the run's config, as a run would check it (docs/errors.md)
    scenario = None
    if args["scenario"] is not None:
        from pathrl.anymap.planning import named_scenario

        if cfg.get("any_map") is None:
            raise ConfigError(f"pathrl.plan: scenario= needs an any-map run (experiment=any_map), not {rd.path}")
        scenario = named_scenario(args["scenario"])
    world = make_scenario(cfg) if scenario is None else scenario
    world.check_starts(torch.tensor(points, dtype=torch.float64), key=key)  # in the world, no zone
    for name in ("json", "plot"):
        if args[name]:
            check_writable(Path(args[name]).parent, name)  # a RunFault (exit 1): read-only, no space left
    torch.set_num_threads(int(cfg.threads))
    if scenario is None:
        planner = Planner.from_run(rd, max_steps=args["max_steps"], backend=args["backend"])
    else:
        from pathrl.anymap.planning import map_planner

        planner = map_planner(rd, scenario, backend=args["backend"], max_steps=args["max_steps"])
    headings0 = None if args["heading0"] is None else math.radians(args["heading0"])
    refined = None
    if args["refine"] == "ocp":
        refined = planner.refine(
            args[key], headings0=headings0, key=key, seeds=tuple(args["seeds"]), pick=args["pick"],
            retry=args["retry"], workers=args["workers"],
        )  # fmt: skip
        result = refined.plan
    else:
        result = planner(args[key], headings0=headings0, key=key)
    print(result.table())
    ok = int(result.success.sum())
    loop = "flown one at a time" if args["backend"] in ONE_BY_ONE else "of the batched loop"
    print(
        f"{ok}/{len(result)} success; {result.decisions} decisions {loop} in "
        f"{result.seconds * 1e3:.1f} ms ({args['backend']})"
        + (f"; the shipped any-map policy on {args['scenario']}" if shipped else "")
    )
    if refined is not None:
        print(refined.table())
        solved = int(refined.success.sum())
        print(
            f"refine=ocp: {solved}/{len(refined)} solved ({', '.join(args['seeds'])}, pick {args['pick']}"
            f"{', retry: turn seeds' if args['retry'] else ''}) in "
            f"{refined.wall_s * 1e3:.1f} ms, {refined.workers} worker(s)"
        )
        for i in np.flatnonzero(~refined.success):
            xy = [float(f"{v:.6g}") for v in refined.plan.starts[i]]
            print(f"start {xy}: the policy's path is returned ({refined.status[i]})")
    if args["json"]:
        doc = {"run": None if shipped else str(rd.path), **result.to_json()}
        if args["scenario"] is not None:
            doc["scenario"] = args["scenario"]
        if refined is not None:
            doc["refined"] = refined.to_json()
        out = atomic_write(Path(args["json"]), json.dumps(doc))
        print(f"wrote {out}")
    if args["plot"]:
        from pathrl.plots import plot_plan

        name = f"the shipped any-map policy on {args['scenario']}" if shipped else rd.path.name
        title = f"{name}: {ok}/{len(result)} success"
        extra = None
        if refined is not None:
            extra = [p for p, good in zip(refined.paths, refined.success) if good]
            title += f", {int(refined.success.sum())} refined"
        out = plot_plan(result, planner.scenario, args["plot"], title=title, refined=extra)
        print(f"wrote {out}")
