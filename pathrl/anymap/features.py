"""The networks' map inputs: the goal and the ``K`` nearest zones in the vehicle's frame, from the raw
any-map observation (:data:`pathrl.anymap.env.OBS_DOC`), computed inside the networks (so an exported policy
takes the observation, map included, as its one input).

For a point at distance ``d`` (to a zone's edge: ``e = d - r``; to the goal: ``e = d``) and unit direction
``u`` from the vehicle of heading ``h = (cos phi, sin phi)``: ``cos = h . u``, ``sin = h x u`` (positive: to the
left), ``e / L`` and the nearness ``exp(-e / s)`` (``s``: ``agent.near_scale``) as
:class:`pathrl.agents.RelativeFeatures`' inputs; a zone adds its radius ``r / L`` and its mask (1). The zones
are ordered by ``e`` (nearest first; empty slots last, their inputs all 0). The subgoal's waypoint (4 inputs, as
the goal's) and exit (cos, sin, distance / L) follow the goal. Inputs: the 5 of
:class:`~pathrl.agents.ObservationScaler`, 4 of the goal, 7 of the subgoal, 6 of each of the ``K`` slots.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from pathrl.agents import DirectTensorDictModule, ObservationScaler, _mlp

__all__ = ["MapFeatures", "MapPolicyNet", "MapQNet", "make_actor", "make_critic"]


class MapFeatures(nn.Module):
    """Raw any-map observation ``[..., 10 + 4 Z_max]`` to ``[..., 5 + 4 + 7 + 6 K]`` inputs (module docstring).

    Args:
        length_scale: ``L``. max_steps: ``T``. max_zones: ``Z_max`` of the observation.
        nearest: ``K <= Z_max``, the zone slots the networks see. near_scale: ``s`` (> 0).

    Examples:
        The vehicle at the origin heading +x, the goal at (0, 100) (to its left), one zone of radius 50 at
        (100, 0) (ahead, its edge 50 away), ``L = 500``, ``s = 50``; the subgoal's waypoint at (-50, 0) (behind)
        and its exit at (0, -200) (to the right):

        >>> f = MapFeatures(500, 300, max_zones=2, nearest=2, near_scale=50)
        >>> obs = torch.tensor([[0., 0., 0., 0., 0., 100., -50., 0., 0., -200., 100., 0., 50., 1., 1e4, 1e4, 0., 0.]])
        >>> [round(v, 4) for v in f(obs)[0, 5:9].tolist()]  # the goal
        [0.0, 1.0, 0.2, 0.1353]
        >>> [round(v, 4) for v in f(obs)[0, 9:16].tolist()]  # the subgoal
        [-1.0, 0.0, 0.1, 0.3679, 0.0, -1.0, 0.4]
        >>> [round(v, 4) for v in f(obs)[0, 16:].tolist()]  # the zone, then the empty slot
        [1.0, 0.0, 0.1, 0.3679, 0.1, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, length_scale: float, max_steps: int, max_zones: int, nearest: int, near_scale: float) -> None:
        super().__init__()
        if not 1 <= int(nearest) <= int(max_zones):
            raise ValueError(f"any_map.nearest must be in [1, any_map.max_zones={max_zones}], got {nearest!r}")
        self.base = ObservationScaler(length_scale, max_steps)
        self.max_zones, self.nearest = int(max_zones), int(nearest)
        self.register_buffer("inv_length", torch.tensor(1.0 / float(length_scale)))
        self.register_buffer("inv_near", torch.tensor(1.0 / float(near_scale)))

    @property
    def n_out(self) -> int:
        return 5 + 4 + 7 + 6 * self.nearest

    def _point(self, obs, c, s, col: int, near: bool) -> torch.Tensor:
        dx, dy = obs[..., col : col + 1] - obs[..., 0:1], obs[..., col + 1 : col + 2] - obs[..., 1:2]
        d = torch.sqrt(dx * dx + dy * dy + 1e-6)
        out = [(c * dx + s * dy) / d, (c * dy - s * dx) / d, d * self.inv_length]
        return torch.cat(out + [torch.exp(-d * self.inv_near)] if near else out, -1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        base = self.base(obs[..., :4])
        c, s = base[..., 2:3], base[..., 3:4]
        x, y = obs[..., 0:1], obs[..., 1:2]
        goal = self._point(obs, c, s, 4, True)
        waypoint, exit_pt = self._point(obs, c, s, 6, True), self._point(obs, c, s, 8, False)
        z = obs[..., 10 : 10 + 4 * self.max_zones].reshape(*obs.shape[:-1], self.max_zones, 4)
        dx, dy, r, m = z[..., 0] - x, z[..., 1] - y, z[..., 2], z[..., 3]
        d = torch.sqrt(dx * dx + dy * dy + 1e-6)
        gap = d - r
        order = torch.argsort(torch.where(m > 0, gap, torch.full_like(gap, 1e9)), dim=-1)[..., : self.nearest]
        pick = [t.gather(-1, order) for t in (dx, dy, d, gap, r, m)]
        dx, dy, d, gap, r, m = pick
        zone = torch.stack(
            (
                (c * dx + s * dy) / d,
                (c * dy - s * dx) / d,
                gap * self.inv_length,
                torch.exp(-gap.clamp_min(0.0) * self.inv_near),
                r * self.inv_length,
                torch.ones_like(m),
            ),
            -1,
        ) * m.unsqueeze(-1)
        return torch.cat((base, goal, waypoint, exit_pt, zone.flatten(-2)), -1)


class MapPolicyNet(nn.Module):
    """Deterministic actor: raw any-map observation ``[N, 10 + 4 Z_max]`` -> heading change ``[N, 1]`` rad,
    ``max_turn * tanh(mlp(MapFeatures(obs)))`` (as :class:`pathrl.agents.PolicyNet`)."""

    plain_form = "policy"  # the fast losses evaluate it layer by layer (pathrl.agents._mlp_layers)

    def __init__(self, features: MapFeatures, max_turn: float, hidden: Sequence[int]) -> None:
        super().__init__()
        self.scaler = features
        self.mlp = _mlp(features.n_out, hidden, 1)
        self.register_buffer("max_turn", torch.tensor(float(max_turn)))
        self.obs_dim = 10 + 4 * features.max_zones

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.max_turn * torch.tanh(self.mlp(self.scaler(obs)))


class MapQNet(nn.Module):
    """Critic ``Q(observation, action)`` on :class:`MapFeatures` (as :class:`pathrl.agents.QNet`)."""

    plain_form = "q"  # the fast losses evaluate it layer by layer (pathrl.agents._mlp_layers)

    def __init__(self, features: MapFeatures, max_turn: float, hidden: Sequence[int]) -> None:
        super().__init__()
        self.scaler = features
        self.mlp = _mlp(features.n_out + 1, hidden, 1)
        self.register_buffer("inv_turn", torch.tensor(1.0 / float(max_turn)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat((self.scaler(obs), action * self.inv_turn), -1))


def _features(env, nearest: int, near_scale: float) -> MapFeatures:
    (x0, x1), (y0, y1) = env.scenario.start_region
    return MapFeatures(max(x1 - x0, y1 - y0) / 2.0, env.max_steps, env.max_zones, nearest, near_scale)


def make_actor(env, hidden: Sequence[int], nearest: int, near_scale: float) -> DirectTensorDictModule:
    """The any-map actor reading ``observation``, writing ``action``."""
    net = MapPolicyNet(_features(env, nearest, near_scale), env.max_turn, hidden)
    return DirectTensorDictModule(net, in_keys=["observation"], out_keys=["action"])


def make_critic(env, hidden: Sequence[int], nearest: int, near_scale: float) -> DirectTensorDictModule:
    """The any-map critic reading ``observation``, ``action``, writing ``state_action_value``."""
    net = MapQNet(_features(env, nearest, near_scale), env.max_turn, hidden)
    return DirectTensorDictModule(net, in_keys=["observation", "action"], out_keys=["state_action_value"])
