"""A planner of an any-map run on any map, without retraining (:class:`pathrl.plan.Planner` with
:class:`pathrl.anymap.plan.MapInputPolicy`); with no run, the policy shipped in the package
(:mod:`pathrl.policies`)."""

from __future__ import annotations

import re

from pathrl.errors import ConfigError

__all__ = ["map_planner", "named_scenario"]

_RANDOM = re.compile(r"random(\d+)_s(\d+)")


def named_scenario(name: str):
    """The :class:`~pathrl.scenario.Scenario` of a scenario file's name (``"triple"``, ``"random"``) or of
    ``random<n>_s<seed>``: ``scenario=random scenario.n_zones=<n> scenario.layout_seed=<seed>`` (the name
    such a map's config gives it); :class:`ConfigError` naming ``scenario`` otherwise."""
    from pathrl.config import find_group_file, group_options, load_group
    from pathrl.scenario import Scenario

    m = _RANDOM.fullmatch(name)
    if find_group_file("scenario", name) is None and m is not None:
        return Scenario.from_config(
            {**load_group("scenario", "random"), "n_zones": int(m[1]), "layout_seed": int(m[2])}
        )
    if find_group_file("scenario", name) is None:
        options = ", ".join(group_options("scenario"))
        raise ConfigError(f"scenario={name} is not a known scenario (choose from {options}, or random<n>_s<seed>)")
    return Scenario.from_config(load_group("scenario", name))


def map_planner(run, scenario, *, backend: str = "torch", max_steps: int | None = None):
    """A :class:`pathrl.plan.Planner` of an any-map run on ``scenario`` (a :class:`~pathrl.scenario.Scenario`, or
    a name for :func:`named_scenario`: ``"triple"``), without retraining; ``run=None``: the shipped any-map policy
    (:func:`pathrl.policies.any_map_run`)."""
    from pathrl.anymap.plan import map_policy
    from pathrl.plan.backends import load_backend_policy
    from pathrl.plan.planner import Planner
    from pathrl.run_dir import RunDir

    if run is None:
        from pathrl.policies import any_map_run

        rd = any_map_run()
    else:
        rd = run if isinstance(run, RunDir) else RunDir(run)
    rd.require_finished()
    cfg = rd.load_config()
    if cfg.get("any_map") is None:
        raise ConfigError(f"{rd.path}: not an any-map run (experiment=any_map): it plans on its own map only")
    if isinstance(scenario, str):
        scenario = named_scenario(scenario)
    env = cfg.env
    policy = map_policy(lambda: load_backend_policy(rd, backend, 1), scenario, cfg, backend)
    return Planner(
        scenario,
        policy,
        speed=env.speed,
        dt=env.dt,
        max_turn_deg=env.max_turn_deg,
        max_steps=env.max_steps if max_steps is None else max_steps,
        smart_heading=env.smart_heading,
        initial_heading=env.initial_heading,
        heading_inflate=env.heading_inflate,
        backend=backend,
    )
