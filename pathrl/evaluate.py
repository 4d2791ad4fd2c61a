"""Re-evaluate a saved run's policy: another grid, another scenario, smart heading on or off.

    python -m pathrl.evaluate run=logs/runs/<run>
    python -m pathrl.evaluate run=logs/runs/<run> evaluation.grid=201
    python -m pathrl.evaluate run=logs/runs/<run> scenario=triple out=logs/eval/triple

The run's own config (``.hydra/config.yaml``) is the base; ``group=name`` replaces a
whole config group (``scenario=triple`` loads ``conf/scenario/triple.yaml``) and
``a.b=value`` sets one key. The policy is the run's ``policy.pt2`` (the exported
best policy), so nothing is retrained. Writes ``feasible_set.json`` and
``feasible_set.png`` to ``out`` (default ``<run>/eval/<overrides>``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import torch
import yaml
from omegaconf import OmegaConf

from pathrl.config import CONF_DIR, load_group
from pathrl.errors import ConfigError, one_line_errors

__all__ = ["load_run", "load_policy", "evaluate_run", "main"]

GROUPS = ("scenario", "reward", "env", "agent", "training", "evaluation", "logging")


def load_run(run: str | Path):
    """The resolved config of a run directory (``.hydra/config.yaml``)."""
    run = Path(run)
    if not run.is_dir():
        raise ConfigError(f"run={run}: no such run directory")
    path = run / ".hydra" / "config.yaml"
    if not path.is_file() or not (run / "policy.pt2").is_file():
        raise ConfigError(f"run={run}: not a finished pathrl run (needs .hydra/config.yaml and policy.pt2)")
    return OmegaConf.load(path)


def load_policy(path: str | Path) -> torch.nn.Module:
    """``policy.pt2`` as a module: raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad."""
    try:
        return torch.export.load(str(path)).module()
    except Exception as err:
        raise ConfigError(f"{path}: cannot load the exported policy ({type(err).__name__})") from None


def apply_overrides(cfg, overrides: list[str]):
    """``group=name`` swaps a config group; ``a.b=v`` sets a key (YAML-parsed value)."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"{item!r}: expected key=value")
        key, value = item.split("=", 1)
        if key in GROUPS and (CONF_DIR / key / f"{value}.yaml").is_file():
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
    """Evaluate ``run``'s policy on the feasible-set grid; returns the :class:`FeasibleSet`."""
    from pathrl.feasible_set import evaluate_feasible_set, plot_feasible_set
    from pathrl.train import make_env_from_cfg, make_reward, make_scenario

    run = Path(run)
    cfg = apply_overrides(load_run(run), list(overrides))
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    make_env_from_cfg(cfg, scenario, reward, num_envs=1)  # validates env keys before any work
    policy = load_policy(run / "policy.pt2")
    torch.set_num_threads(int(cfg.get("threads", 1)))
    if out is None:
        tag = re.sub(r"[^A-Za-z0-9_.=-]+", "_", ",".join(overrides)) or "default"
        out = run / "eval" / tag
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with torch.no_grad():
        fs = evaluate_feasible_set(
            policy, lambda n: make_env_from_cfg(cfg, scenario, reward, num_envs=n, seed=int(cfg.seed) + 1),
            grid=int(cfg.evaluation.grid),
        )
    fs.save(out / "feasible_set.json")
    plot_feasible_set(fs, scenario, out / "feasible_set.png", examples=int(cfg.evaluation.examples),
                      title=f"{run.name} on {scenario.name}: coverage {fs.coverage:.1f}%")
    (out / "overrides.yaml").write_text(yaml.safe_dump({"run": str(run), "overrides": list(overrides)}))
    return fs, out


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return
    run = out = None
    rest = []
    for a in argv:
        if a.startswith("run="):
            run = a[4:]
        elif a.startswith("out="):
            out = a[4:]
        else:
            rest.append(a)
    if run is None:
        raise ConfigError("run=<run dir> is required")
    fs, out = evaluate_run(run, rest, out)
    print(f"coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f} -> {out}")


if __name__ == "__main__":
    main()
