"""Planning on any map with an any-map run: its policy given the map's inputs at every step.

:class:`MapInputPolicy` wraps a run's policy (observation, map included -> action) as a policy of the raw
``[N, 4]`` observation on one map: it appends the map's columns (:data:`pathrl.anymap.env.OBS_DOC`), the
subgoal computed from each position, so that :class:`pathrl.plan.Planner` flies it unchanged
(:meth:`Planner.from_run` wraps an any-map run's policy on its own map;
:func:`pathrl.anymap.planning.map_planner` on any map).
"""

from __future__ import annotations

import re

import torch

from pathrl.anymap.layouts import FAR, LayoutPool
from pathrl.anymap.subgoal import next_waypoints
from pathrl.errors import ConfigError

__all__ = ["MapInputPolicy", "map_policy", "named_scenario"]

_RANDOM = re.compile(r"random(\d+)_s(\d+)")


class MapInputPolicy:
    """``policy`` (any-map observation -> action) as a policy of ``(x, y, phi, t) [N, 4]`` on ``scenario``'s map."""

    def __init__(self, policy, scenario, max_zones: int, subgoal: bool = True) -> None:
        self.policy, self.subgoal = policy, bool(subgoal)
        pool = LayoutPool.from_scenarios([scenario], int(max_zones))
        zones = torch.where(pool.mask[0].unsqueeze(-1), pool.zones[0], torch.tensor([FAR, FAR, 0.0]))
        self.zx, self.zy, self.zr = zones[:, 0], zones[:, 1], zones[:, 2]
        self.goal = pool.goal[0]
        self.rings = [t[0] for t in pool.rings]
        self.slots = torch.cat((zones, pool.mask[0].unsqueeze(-1).float()), -1).flatten()

    def columns(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """The map's columns of the observation at the points ``(x, y) [N]``, ``[N, 6 + 4 Z_max]``."""
        n = x.shape[0]
        goal = self.goal.expand(n, 2)
        if self.subgoal:
            zs = (t.expand(n, -1) for t in (self.zx, self.zy, self.zr))
            rings = (t.expand(n, *t.shape) for t in self.rings)
            waypoint, exit_pt, _ = next_waypoints(x, y, goal[:, 0], goal[:, 1], *zs, *rings)
        else:
            waypoint = exit_pt = goal
        return torch.cat((goal, waypoint, exit_pt, self.slots.expand(n, -1)), -1)

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        obs = torch.as_tensor(obs, dtype=torch.float32)
        return self.policy(torch.cat((obs, self.columns(obs[:, 0], obs[:, 1])), -1))


def map_policy(load, scenario, cfg, backend: str = "torch") -> MapInputPolicy:
    """A run's policy (``load()``: loaded after the checks) wrapped for ``scenario`` with its config's ``any_map``
    keys (``backend`` torch or onnx: the numpy and C ports fly the four raw inputs only)."""
    from pathrl.anymap.build import check_any_map

    if backend not in ("torch", "onnx"):
        raise ConfigError(f"backend={backend}: an any-map run (experiment=any_map) plans with backend=torch or onnx")
    c = check_any_map(cfg)
    return MapInputPolicy(load(), scenario, c["max_zones"], c["subgoal"])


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
