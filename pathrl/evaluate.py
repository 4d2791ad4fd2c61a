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

A bad argument, run directory, key or value is reported before torch is imported (this module imports
none of the heavy packages: :func:`checked_config` needs OmegaConf and pathrl's key rules only;
``benchmarks/error_latency.py`` measures it). While it writes into the run (the default ``out``), it
holds the run's lock (:mod:`pathrl.lock`): a run being trained or written by another process is refused.
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf

from pathrl.cli import Arg, parse, wants_help
from pathrl.config import find_group_file, load_group
from pathrl.errors import ConfigError, one_line_errors
from pathrl.validation import check_keys, groups_of

__all__ = ["load_run", "checked_config", "evaluate_run", "main"]

GROUPS = ("scenario", "reward", "env", "agent", "training", "evaluation", "logging")


def load_run(run: str | Path, key: str = "run") -> DictConfig:
    """The resolved config of a finished run directory (``.hydra/config.yaml``, ``policy.pt2``), read
    without torch; the errors of :meth:`pathrl.run_dir.RunDir.require_finished` and ``load_config``."""
    path = Path(run)
    config = path / ".hydra" / "config.yaml"
    if not path.is_dir():
        raise ConfigError(f"{key}={path}: {'a file, not a' if path.exists() else 'no such'} run directory")
    if not (config.is_file() and (path / "policy.pt2").is_file()):
        raise ConfigError(f"{key}={path}: not a finished pathrl run (needs .hydra/config.yaml and policy.pt2)")
    try:
        cfg = OmegaConf.load(config)
    except Exception as err:  # yaml errors of a damaged file
        raise ConfigError(f"{config}: cannot read the config ({type(err).__name__})") from None
    if not isinstance(cfg, DictConfig):
        raise ConfigError(f"{config}: not a pathrl config")
    return cfg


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


def checked_config(run: str | Path, overrides: list[str] = ()) -> DictConfig:
    """``run``'s config with ``overrides``, every key it reads checked for its name, type and range
    (:func:`pathrl.validation.check_keys`, the first pass of :func:`~pathrl.validation.validate_cfg`): no
    torch import, so a bad key or value is one line within a second of the start."""
    cfg = apply_overrides(load_run(run), list(overrides))
    check_keys(cfg, groups_of(overrides), saved=True)
    return cfg


def evaluate_run(run: str | Path, overrides: list[str] = (), out: str | Path | None = None):
    """Evaluate ``run``'s policy on the feasible-set grid; returns ``(FeasibleSet, out dir)``."""
    from pathrl.lock import lock_inside, release_run

    cfg = checked_config(run, overrides)  # before the heavy imports
    # out in the run (its default: <run>/eval/...): one writer (pathrl.lock), refused before the heavy imports
    locked = lock_inside(run, Path(run) / "eval" if out is None else out)
    try:
        from pathrl.build import make_env, make_reward, make_scenario
        from pathrl.run_dir import RunDir, check_writable
        from pathrl.validation import validate_cfg

        rd = RunDir(run)
        validate_cfg(cfg, groups_of(overrides), saved=True)  # the keys it reads and those overridden (docs/errors.md)
        scenario = make_scenario(cfg)
        reward = make_reward(cfg, scenario)
        make_env(cfg, scenario, reward, num_envs=1, fixed=True)  # validates env keys before any work
        policy = rd.load_policy()
        out = rd.eval_dir(overrides) if out is None else Path(out)
        check_writable(out, "out")  # a RunFault (exit 1) before any work
        return _evaluate(cfg, rd, scenario, reward, policy, out, overrides)
    finally:
        if locked is not None:
            release_run(locked, remove=True)


def _evaluate(cfg, rd, scenario, reward, policy, out: Path, overrides):
    import torch

    from pathrl.build import eval_env_factory
    from pathrl.feasible_set import evaluate_feasible_set
    from pathrl.plots import plot_feasible_set
    from pathrl.run_dir import atomic_write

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
    if wants_help(argv):
        print(__doc__)
        return
    if not argv:
        raise ConfigError("pathrl.evaluate: run=... is required (python -m pathrl.evaluate --help shows the arguments)")
    args, rest = parse(argv, ARGS, tool="pathrl.evaluate", overrides=True)
    fs, out = evaluate_run(args["run"], rest, args["out"])
    print(f"coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f} -> {out}")


if __name__ == "__main__":
    main()
