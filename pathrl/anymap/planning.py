"""A planner of an any-map run on any map, without retraining (:class:`pathrl.plan.Planner` with
:class:`pathrl.anymap.plan.MapInputPolicy`)."""

from __future__ import annotations

from pathrl.errors import ConfigError

__all__ = ["map_planner"]


def map_planner(run, scenario, *, backend: str = "torch", max_steps: int | None = None):
    """A :class:`pathrl.plan.Planner` of an any-map run on ``scenario`` (a :class:`~pathrl.scenario.Scenario`, or
    the name of a scenario file: ``"triple"``), without retraining."""
    from pathrl.anymap.plan import map_policy
    from pathrl.config import load_group
    from pathrl.plan.backends import load_backend_policy
    from pathrl.plan.planner import Planner
    from pathrl.run_dir import RunDir
    from pathrl.scenario import Scenario

    rd = run if isinstance(run, RunDir) else RunDir(run)
    rd.require_finished()
    cfg = rd.load_config()
    if cfg.get("any_map") is None:
        raise ConfigError(f"{rd.path}: not an any-map run (experiment=any_map): it plans on its own map only")
    if isinstance(scenario, str):
        scenario = Scenario.from_config(load_group("scenario", scenario))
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
