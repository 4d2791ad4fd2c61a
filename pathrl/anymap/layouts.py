"""Layouts as tensors: a pool of maps drawn by :func:`pathrl.scenario.random_layout`, one row a map.

A map is ``zones [Z_max, 3]`` (``cx, cy, r``), ``mask [Z_max]`` (the slots that hold a zone) and ``goal [2]``;
an empty slot has radius 0 and its centre at :data:`FAR` (no collision, no blocked line, a repulsive Gaussian
of exactly 0). :class:`LayoutPool` draws the maps once (``random_layout`` costs about 1.4 ms a map in Python
on a 2-core CPU, more than 100 env steps of 128 agents: drawing one per reset would dominate the step), and a
reset picks rows of the pool with the env's generator (:class:`~pathrl.anymap.env.AnyMapEnv`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from pathrl.errors import ConfigError
from pathrl.scenario import Scenario, random_layout

__all__ = ["FAR", "LayoutPool", "scenario_tensors", "draw_pool", "layout_scenario"]

#: where an empty slot's centre lies (world units): its Gaussian underflows to 0 in float32 anywhere in the world
FAR = 1.0e4


def scenario_tensors(scenario: Scenario, max_zones: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(zones [Z_max, 3], mask [Z_max], goal [2])`` of one scenario (float32, bool, float32)."""
    if len(scenario.zones) > max_zones:
        raise ConfigError(f"any_map.max_zones={max_zones}: scenario {scenario.name!r} has {len(scenario.zones)} zones")
    zones = torch.tensor([[FAR, FAR, 0.0]] * max_zones, dtype=torch.float32)
    mask = torch.zeros(max_zones, dtype=torch.bool)
    for k, (cx, cy, r) in enumerate(scenario.zones):
        zones[k] = torch.tensor([cx, cy, r], dtype=torch.float32)
        mask[k] = True
    return zones, mask, torch.tensor(scenario.goal, dtype=torch.float32)


@dataclass
class LayoutPool:
    """``P`` maps: ``zones [P, Z_max, 3]``, ``mask [P, Z_max]``, ``goal [P, 2]``, their ``seeds`` (None: given)
    and ``rings`` (each map's :class:`~pathrl.baselines.tangent_graph.TangentGraph` nodes on each circle: angles
    ``[P, Z_max, M]``, distances to the goal ``[P, Z_max, M]``, points ``[P, Z_max, M, 2]``; the subgoal's)."""

    zones: torch.Tensor
    mask: torch.Tensor
    goal: torch.Tensor
    seeds: list | None = None
    rings: tuple | None = None  # the tangent graphs' nodes per circle (pathrl.anymap.subgoal.ring_tensors), stacked

    def __len__(self) -> int:
        return int(self.zones.shape[0])

    @property
    def max_zones(self) -> int:
        return int(self.zones.shape[1])

    @classmethod
    def from_scenarios(cls, scenarios: Sequence[Scenario], max_zones: int) -> LayoutPool:
        """The maps of ``scenarios`` with their tangent graphs' rings."""
        from pathrl.anymap.subgoal import ring_tensors
        from pathrl.baselines.tangent_graph import TangentGraph

        rows = [scenario_tensors(s, max_zones) for s in scenarios]
        graphs = [TangentGraph(s) for s in scenarios]
        m = max([1] + [len(nodes) for g in graphs for nodes in g._ring_nodes])
        rings = [ring_tensors(g, max_zones, m) for g in graphs]
        return cls(*(torch.stack(t) for t in zip(*rows)), rings=tuple(torch.stack(t) for t in zip(*rings)))

    def digest(self) -> str:
        """A SHA-256 of the maps (zones, mask, goal, rings), which a checkpoint keeps: a resumed run rebuilds the
        pool from its seeds, and this says that it drew the same maps."""
        import hashlib

        h = hashlib.sha256()
        for t in (self.zones, self.mask, self.goal, *(self.rings or ())):
            t = t.detach().cpu().contiguous()
            h.update(f"{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.numpy().tobytes())
        return h.hexdigest()

    def to(self, device) -> LayoutPool:
        rings = None if self.rings is None else tuple(t.to(device) for t in self.rings)
        return LayoutPool(self.zones.to(device), self.mask.to(device), self.goal.to(device), self.seeds, rings)


def layout_scenario(seed: int, n_zones: int, template: Scenario, **keys) -> Scenario:
    """The map ``random_layout(seed, n_zones)`` in ``template``'s world, start square and goal radius."""
    return random_layout(
        seed,
        n_zones,
        goal_radius=template.goal_radius,
        start_region=template.start_region,
        world=template.world,
        **keys,
    )


def draw_pool(seeds: Sequence[int], zones_of: Sequence[int], template: Scenario, max_zones: int, **keys) -> LayoutPool:
    """The maps of ``seeds`` (map ``i``: ``random_layout(seeds[i], zones_of[i])``, ``keys``: its
    ``radius_range`` / ``min_gap``) as a pool."""
    maps = [layout_scenario(int(s), int(n), template, **keys) for s, n in zip(seeds, zones_of)]
    pool = LayoutPool.from_scenarios(maps, max_zones)
    pool.seeds = [int(s) for s in seeds]
    return pool
