"""Validation of a composed config before any work: every key a run reads, one-line errors.

The core objects validate their own groups (``Scenario``, ``APFReward``, ``PathPlanningEnv``);
this module checks the keys of ``training``, ``agent`` and ``evaluation`` that no object owns.
"""

from __future__ import annotations

import math

from pathrl.errors import ConfigError

__all__ = ["validate_cfg"]


def validate_cfg(cfg) -> None:
    """Check every key a run needs before any work; raise :class:`ConfigError`."""
    t = cfg.training
    for key in ("frames_per_batch", "updates_per_batch", "buffer_size"):
        v = t.get(key)
        if not isinstance(v, int) or v <= 0 if key != "updates_per_batch" else not isinstance(v, int) or v < 0:
            raise ConfigError(f"training.{key} must be a positive integer, got {v!r}")
    if int(t.frames_per_batch) % int(cfg.env.num_envs):
        raise ConfigError(
            f"training.frames_per_batch ({t.frames_per_batch}) must be a multiple of env.num_envs ({cfg.env.num_envs})"
        )
    if not t.get("stages"):
        raise ConfigError("training.stages must list at least one stage {name, frames, sigma_deg}")
    for i, st in enumerate(t.stages):
        for k in ("name", "frames", "sigma_deg"):
            if k not in st:
                raise ConfigError(f"training.stages[{i}].{k} is missing")
        unknown = sorted(set(st) - {"name", "frames", "sigma_deg", "until_coverage"})
        if unknown:
            raise ConfigError(
                f"training.stages[{i}].{unknown[0]} is not a stage key (name, frames, sigma_deg, until_coverage)"
            )
        if int(st.frames) < 0:
            raise ConfigError(f"training.stages[{i}].frames must be >= 0, got {st.frames}")
        s = float(st.sigma_deg)
        if not (math.isfinite(s) and s >= 0):
            raise ConfigError(f"training.stages[{i}].sigma_deg must be >= 0, got {st.sigma_deg}")
    for key in ("actor_lr", "critic_lr", "gamma", "tau"):
        v = float(cfg.agent.get(key))
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"agent.{key} must be > 0, got {cfg.agent.get(key)!r}")
    for key in ("grid", "periodic_grid"):
        v = cfg.evaluation.get(key)
        if not isinstance(v, int) or v < 2:
            raise ConfigError(f"evaluation.{key} must be an integer >= 2, got {v!r}")
