"""A planner of an any-map run on any map, without retraining (:class:`pathrl.plan.Planner` with
:class:`pathrl.anymap.plan.MapInputPolicy`); with no run, the policy shipped in the package
(:mod:`pathrl.policies`)."""

from __future__ import annotations

from pathrl.anymap.plan import named_scenario

__all__ = ["map_planner", "named_scenario"]


def map_planner(run, scenario, *, backend: str = "torch", max_steps: int | None = None):
    """A :class:`pathrl.plan.Planner` of an any-map run on ``scenario`` (a :class:`~pathrl.scenario.Scenario`, or
    a name for :func:`named_scenario`: ``"triple"``), without retraining; ``run=None``: the shipped any-map policy
    (:func:`pathrl.policies.any_map_run`)."""
    from pathrl.plan.planner import Planner

    return Planner.from_run(run, scenario=scenario, backend=backend, max_steps=max_steps)
