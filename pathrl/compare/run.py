"""One run compared (:func:`compare_run`), several (:func:`compare_runs`), and the command line (:func:`main`)."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from pathrl.cli import Arg, parse, usage, wants_help
from pathrl.compare.methods import decision_times, fly_ddpg, fly_references, replan_states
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
    from pathrl.evaluate import apply_overrides, load_policy, load_run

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
    refs, planner = fly_references(cfg, scenario, pts, batched.headings0)
    decision = decision_times(policy, planner, replan_states(batched, decisions), repeats=repeats)
    methods = {"ddpg_single": single, "ddpg_batched": batched, **refs}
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
    from pathrl import compare

    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or wants_help(argv):
        print(usage(TOOL, ARGS, compare.__doc__))
        return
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
    from pathrl.evaluate import apply_overrides, load_policy, load_run

    for r in runs:  # every run dir, its policy and the overrides checked before any work
        validate_cfg(apply_overrides(load_run(r), list(overrides)), groups_of(overrides), saved=True)
        load_policy(Path(r) / "policy.pt2")
    out = Path(opts["out"]) if opts["out"] else default_out(runs)
    check_writable(out, "out")
    compare_runs(runs, out=out, **kw)
    print((out / "compare.md").read_text())
    print(f"-> {out}/compare.md, compare.csv (and one folder per run)")
