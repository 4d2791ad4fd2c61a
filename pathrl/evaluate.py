"""Re-evaluate a saved run's policy: another grid, another scenario, smart heading on or off.

    python -m pathrl.evaluate run=logs/runs/<run>
    python -m pathrl.evaluate run=logs/runs/<run> evaluation.grid=201
    python -m pathrl.evaluate run=logs/runs/<run> scenario=triple out=logs/eval/triple

The run's own config (``.hydra/config.yaml``) is the base; ``group=name`` replaces a
whole config group (``scenario=triple`` loads ``conf/scenario/triple.yaml``) and
``a.b=value`` sets one key. The policy is the run's ``policy.pt2`` (the exported
best policy), so nothing is retrained. Writes ``feasible_set.json``,
``feasible_set.png`` and ``overrides.yaml`` to ``out`` (default ``<run>/eval/<overrides>``),
never over the run's own files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch
import yaml
from omegaconf import OmegaConf

from pathrl.cli import Arg, parse, wants_help
from pathrl.config import find_group_file, load_group
from pathrl.errors import ConfigError, one_line_errors
from pathrl.plots import plot_feasible_set
from pathrl.run_dir import RunDir, atomic_write, check_writable
from pathrl.validation import groups_of, validate_cfg

__all__ = ["load_run", "evaluate_run", "main"]

GROUPS = ("scenario", "reward", "env", "agent", "training", "evaluation", "logging")


def load_run(run: str | Path):
    """The resolved config of a finished run directory (``.hydra/config.yaml``, ``policy.pt2``)."""
    rd = RunDir(run)
    rd.require_finished()
    return rd.load_config()


def apply_overrides(cfg, overrides: list[str]):
    """``group=name`` swaps a config group; ``a.b=v`` sets a key (YAML-parsed value)."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"{item!r}: expected key=value")
        key, value = item.split("=", 1)
        if key in GROUPS and find_group_file(key, value) is not None:
            cfg[key] = load_group(key, value)
            continue
        if key in GROUPS:
            load_group(key, value)  # raises a one-line error naming the choices
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            parsed = value
        if OmegaConf.select(cfg, key, default="__missing__") == "__missing__":
            raise ConfigError(f"{key} is not a config key of this run")
        OmegaConf.update(cfg, key, parsed, merge=False)
    return cfg


def evaluate_run(run: str | Path, overrides: list[str] = (), out: str | Path | None = None):
    """Evaluate ``run``'s policy on the feasible-set grid; returns ``(FeasibleSet, out dir)``."""
    from pathrl.build import eval_env_factory, make_env, make_reward, make_scenario
    from pathrl.feasible_set import evaluate_feasible_set

    rd = RunDir(run)
    cfg = apply_overrides(load_run(rd.path), list(overrides))
    validate_cfg(cfg, groups_of(overrides), saved=True)  # the keys it reads and those overridden (docs/errors.md)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    make_env(cfg, scenario, reward, num_envs=1)  # validates env keys before any work
    policy = rd.load_policy()
    out = rd.eval_dir(overrides) if out is None else Path(out)
    check_writable(out, "out")  # a RunFault (exit 1) before any work
    torch.set_num_threads(int(cfg.threads))
    with torch.no_grad():
        fs = evaluate_feasible_set(policy, eval_env_factory(cfg, scenario, reward), grid=int(cfg.evaluation.grid))
    out.mkdir(parents=True, exist_ok=True)
    rd.save_feasible_set(fs, out)
    plot_feasible_set(
        fs,
        scenario,
        out / rd.figure_path.name,
        examples=int(cfg.evaluation.examples),
        title=f"{rd.path.name} on {scenario.name}: coverage {fs.coverage:.1f}%",
    )
    atomic_write(out / "overrides.yaml", yaml.safe_dump({"run": str(rd.path), "overrides": list(overrides)}))
    return fs, out


ARGS = (Arg("run", str, help="the run directory"), Arg("out", str, None, help="output directory"))


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or wants_help(argv):
        print(__doc__)
        return
    args, rest = parse(argv, ARGS, tool="pathrl.evaluate", overrides=True)
    fs, out = evaluate_run(args["run"], rest, args["out"])
    print(f"coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f} -> {out}")


if __name__ == "__main__":
    main()
