"""Compare a trained policy (DDPG or TD3: "policy" in the outputs) with the reference solutions (SPEC section 8).

    python -m pathrl.compare run=logs/exp/pen_s0
    python -m pathrl.compare run=logs/exp/pen_s0 starts=50 seed=1 out=logs/compare/pen_s0
    python -m pathrl.compare runs=logs/exp/pen_s0,logs/exp/pen_s1     # several seeds: mean +/- std
    python -m pathrl.compare run=logs/exp/pen_s0 env.max_steps=400    # a config override of the run

Arguments (``key=value``, :mod:`pathrl.cli`): ``run`` or ``runs``, ``starts`` (200), ``seed`` (0),
``out``, ``decisions`` (20: states re-planned from for the time per decision). Every other
``a.b=value`` (or ``group=name``) overrides the run's config, as in ``pathrl.evaluate``.

Starts: ``starts`` uniform in ``scenario.start_region`` outside every zone, drawn with
``torch.Generator().manual_seed(seed)`` (:func:`random_starts`), plus (400, 400). Each
method (:data:`METHODS`) flies from every start and gives one :class:`MethodResult`:

* **the policy** (DDPG or TD3; ``ddpg_single``, ``ddpg_batched``): the run's ``policy.pt2`` (deterministic,
  nothing is retrained) in the run's evaluation env (its initial heading: smart or not).
  Timed twice: one path at a time (a loop of single-agent steps, the policy on ``[1, 4]``)
  and all starts in one batched rollout (:func:`pathrl.feasible_set.fly`).
* **the shipped planner** (``planner_single``, ``planner_batched``): the same policy flown by :mod:`pathrl.plan`
  (:class:`~pathrl.plan.Planner`, every backend that loads here: ``c``, ``numpy``, ``torch``, ``onnx``),
  timed by ``Planner.rollout``; one path at a time with the backend fastest on the first starts, and all
  starts in one call with the backend fastest on the whole batch, each named (``backend=``) in the tables.
  The headline per-path ratio against pseudo-spectral is this planner's: what a user of ``pathrl.plan`` gets.
* **pseudo-spectral** (``pseudo_spectral``, ``pseudo_spectral_heading``;
  :class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner`): minimum time with the
  turn bound; once with the initial heading free, once fixed at the heading the DDPG agent
  starts with.
* **the refined policy** (``refined_policy``; ``refine=ocp``, :mod:`pathrl.plan.refine`): each batched flight
  that reached the goal seeds the same minimum-time solve with the policy's initial heading fixed (the
  tangent-graph seed where the policy failed or its seed's solve did); its time is the flight's plus the solves'.
* **tangent graph** (``tangent_graph``; :class:`~pathrl.baselines.tangent_graph.TangentGraph`):
  the exact shortest path (no turn bound), the lower bound of every length.

Path length ratios: DDPG succeeds as soon as a step comes within ``goal_radius``
of the goal, so its length (the flown segments, the last one cut where it enters
the goal disc) is divided by the exact optimum *to the goal disc*
(``ShortestPath.length_to_goal_disc``); the pseudo-spectral path ends at the goal
point, so its length is divided by the optimum *to the point* (``ShortestPath.length``).

Time per decision: one policy forward on one observation (median over many), and the fastest
backend's decision (``NativePolicy.decide`` for ``c``), against one pseudo-spectral re-plan from a
current state (position and heading a quarter of the way along DDPG's successful paths, the heading fixed).

Writes ``compare.md`` (the tables), ``compare.csv`` (one row per method),
``compare_starts.csv`` (one row per start) and ``compare_paths.png`` (the paths of
every method from several starts) into ``out`` (default ``<run>/compare/``). With
``runs=a,b,...`` each run gets its own subfolder of ``out`` (default
``<common parent>/compare/``) and ``compare.md`` / ``compare.csv`` there hold the
mean +/- std over the runs.

The comparison of one run (:func:`compare_run`), of several (:func:`compare_runs`), and the command line
(:func:`main`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from pathrl.cli import Arg, parse, usage, wants_help
from pathrl.compare.methods import (
    decision_times,
    fly_ddpg,
    fly_planner,
    fly_references,
    fly_refined,
    planner_decision_times,
    replan_states,
    shipped_planners,
)
from pathrl.compare.report import markdown_table, write_outputs, write_seed_table
from pathrl.compare.results import Comparison
from pathrl.compare.starts import random_starts
from pathrl.errors import ConfigError, one_line_errors
from pathrl.run_dir import check_writable
from pathrl.validation import groups_of, validate_cfg

__all__ = ["compare_run", "compare_runs", "default_out", "ARGS", "main"]


def compare_run(
    run: str | Path,
    starts: int = 200,
    seed: int = 0,
    out: str | Path | None = None,
    decisions: int = 20,
    repeats: int = 2000,
    examples: int = 6,
    overrides: Sequence[str] = (),
) -> Comparison:
    """Compare ``run``'s policy with the reference solutions; write the tables and the figure.

    Args:
        run: a finished run directory (``.hydra/config.yaml`` and ``policy.pt2``).
        starts: random starts (plus (400, 400)). seed: their generator's seed.
        out: output folder (default ``<run>/compare``).
        decisions: states the pseudo-spectral planner re-plans from (time per decision).
        repeats: policy forwards timed for the time per decision.
        examples: starts drawn in ``compare_paths.png``.
        overrides: ``a.b=value`` / ``group=name`` changes of the run's config
            (:func:`pathrl.evaluate.apply_overrides`), e.g. ``env.max_steps=400``.
    """
    from pathrl.build import eval_env_factory, make_eval_env, make_reward, make_scenario
    from pathrl.evaluate import apply_overrides, load_run
    from pathrl.program import load_policy

    run = Path(run)
    cfg = apply_overrides(load_run(run), list(overrides))
    validate_cfg(cfg, groups_of(overrides), saved=True)  # the keys it reads and those overridden (docs/errors.md)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    make_eval_env(cfg, scenario, reward, num_envs=1)  # validates the env keys before any work
    policy = load_policy(run / "policy.pt2")
    out = Path(out) if out is not None else run / "compare"
    check_writable(out, "out")  # a RunFault (exit 1) before any work
    torch.set_num_threads(int(cfg.threads))
    out.mkdir(parents=True, exist_ok=True)

    pts = random_starts(scenario, starts, seed)
    env_factory = eval_env_factory(cfg, scenario, reward)
    batched = fly_ddpg(policy, env_factory, pts, batched=True)
    single = fly_ddpg(policy, env_factory, pts, batched=False)
    planners, missing = shipped_planners(run, cfg, scenario)
    plan_batched, batch_s = fly_planner(planners, pts, batched=True)
    plan_single, single_s = fly_planner(planners, pts, batched=False)
    refs, planner = fly_references(cfg, scenario, pts, batched.headings0)
    refs["refined_policy"] = fly_refined(planner, batched, scenario)
    states = replan_states(batched, decisions)
    decide = policy
    if cfg.get("any_map") is not None:  # its observation holds the map: a decision computes the map's columns too
        from pathrl.anymap.plan import map_policy

        decide = map_policy(lambda: policy, scenario, cfg)
    decision = decision_times(decide, planner, states, repeats=repeats)
    decide_s = planner_decision_times(planners, states[0] if len(states) else (400.0, 400.0, -2.6, 0.0))
    fastest = min(decide_s, key=decide_s.get)
    decision.update(
        planner_s=decide_s[fastest],
        planner_backend=fastest,
        backends={"single_s": single_s, "batched_s": batch_s, "decision_s": decide_s, "missing": missing},
    )
    methods = {
        "ddpg_single": single,
        "ddpg_batched": batched,
        "planner_single": plan_single,
        "planner_batched": plan_batched,
        **refs,
    }
    cmp = Comparison(run, pts, methods, decision, seed, tuple(overrides))
    write_outputs(cmp, out, scenario, examples=examples)
    return cmp


def compare_runs(runs: Sequence[str | Path], out: str | Path | None = None, **kw) -> list[Comparison]:
    """:func:`compare_run` for each run (one subfolder each), then the mean +/- std over the runs."""
    runs = [Path(r) for r in runs]
    out = Path(out) if out is not None else default_out(runs)
    check_writable(out, "out")
    out.mkdir(parents=True, exist_ok=True)
    names = _unique_names(runs)
    comps = [compare_run(r, out=out / name, **kw) for r, name in zip(runs, names)]
    write_seed_table(comps, names, out)
    return comps


def default_out(runs: Sequence[str | Path]) -> Path:
    """``<run>/compare`` for one run; ``<the runs' common parent>/compare`` for several."""
    runs = [Path(r) for r in runs]
    if len(runs) == 1:
        return runs[0] / "compare"
    return Path(os.path.commonpath([str(r.resolve()) for r in runs])) / "compare"


def _unique_names(runs: Sequence[Path]) -> list[str]:
    names, seen = [], {}
    for r in runs:
        name = r.resolve().name
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return names


# ----------------------------------------------------------------------------- CLI
def _count(minimum: int):
    """A converter to an integer ``>= minimum`` written as one (``5``, ``+5``; not ``5.0`` or ``05``)."""

    def convert(text: str) -> int:
        v = int(text)
        if v < minimum or str(text).strip() not in (str(v), f"+{v}"):
            raise ValueError()
        return v

    convert.__doc__ = f"an integer >= {minimum}"
    return convert


ARGS = (
    Arg("run", str, None, "a finished run directory"),
    Arg("runs", str, None, "run directories, comma-separated (mean +/- std over them)"),
    Arg("starts", _count(1), 200, "random starts (plus (400, 400))"),
    Arg("seed", _count(0), 0, "seed of the starts' generator"),
    Arg("out", str, None, "output folder (None: <run>/compare; with runs, <their common parent>/compare)"),
    Arg("decisions", _count(0), 20, "states re-planned from for the time per decision"),
)
TOOL = "pathrl.compare"


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    """``python -m pathrl.compare run=<run> [starts=200 seed=0 out=... decisions=20] [a.b=value ...]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if wants_help(argv):
        print(usage(TOOL, ARGS, __doc__))
        return
    if not argv:
        raise ConfigError(f"{TOOL}: run=... is required (python -m {TOOL} --help shows the arguments)")
    opts, overrides = parse(argv, ARGS, TOOL, positional="run", overrides=True)
    if (opts["run"] is None) == (opts["runs"] is None):
        raise ConfigError(f"{TOOL}: give run=<run dir> or runs=<dir1>,<dir2>,... (one of them)")
    kw = {"starts": opts["starts"], "seed": opts["seed"], "decisions": opts["decisions"], "overrides": overrides}
    if opts["run"] is not None:
        out = Path(opts["out"]) if opts["out"] else default_out([opts["run"]])
        cmp = compare_run(opts["run"], out=out, **kw)
        print(markdown_table(cmp))
        print(f"-> {out}/compare.md, compare.csv, compare_starts.csv, compare_paths.png")
        return
    runs = [r for r in opts["runs"].split(",") if r]
    if not runs:
        raise ConfigError(f"{TOOL}: runs= must list at least one run directory")
    from pathrl.evaluate import apply_overrides, load_run
    from pathrl.program import load_policy

    for r in runs:  # every run dir, its policy and the overrides checked before any work
        validate_cfg(apply_overrides(load_run(r), list(overrides)), groups_of(overrides), saved=True)
        load_policy(Path(r) / "policy.pt2")
    out = Path(opts["out"]) if opts["out"] else default_out(runs)
    check_writable(out, "out")
    compare_runs(runs, out=out, **kw)
    print((out / "compare.md").read_text())
    print(f"-> {out}/compare.md, compare.csv (and one folder per run)")
