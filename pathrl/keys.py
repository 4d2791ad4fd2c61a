"""Config keys that a builder and the validation both name, in a module without torch or other pathrl imports."""

from __future__ import annotations

__all__ = ["ENV_KEYS"]

ENV_KEYS = (
    "num_envs",
    "speed",
    "dt",
    "max_turn_deg",
    "max_steps",
    "smart_heading",
    "initial_heading",
    "heading_inflate",
    "start_mix",
    "random_heading_share",
    "start_margin",
)  # the env group's keys, PathPlanningEnv's arguments (pathrl.build.make_env)
