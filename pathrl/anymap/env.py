"""A batched env whose agents each fly their own map (zones and goal in tensors, one row an agent).

:class:`AnyMapEnv` is a :class:`~pathrl.env.PathPlanningEnv` whose layout is per agent: ``zones [N, Z_max]``
(centres, radii, a mask of the slots that hold a zone) and ``goal [N]``. The vehicle's step is
:func:`pathrl.dynamics.step`; the outcome rules are :class:`pathrl.dynamics.Outcomes`' (its code table, world,
goal radius, episode limit, precedence) with the zones and the goal read per agent (:class:`MapOutcomes`); the
reward is the env's :class:`~pathrl.rewards.APFReward` (its weights, covariances, shaping and terminal terms,
``from_potentials``) with the potentials, the navigation distance included, evaluated per agent
(:func:`map_potentials`). No Python loop runs over agents: the loops run over the ``Z_max`` zone slots.

Each reset draws, for the agents it resets, a map from the env's :class:`~pathrl.anymap.layouts.LayoutPool`
(uniformly, with the env's generator) and a start uniform over the start square outside that map's zones;
``env.reset(TensorDict({"start": xy, "zones": z, "zone_mask": m, "goal": g}, [N]))`` flies given maps
(``zones``, ``zone_mask``, ``goal`` and, for the subgoal, ``rings`` (``ang``, ``dist``, ``pt``:
:attr:`LayoutPool.rings`' rows) optional: without them a reset keeps each agent's map when given starts).

Observation ``[N, 10 + 4 Z_max]``: ``(x, y, phi, t)`` as :class:`PathPlanningEnv`'s, the goal ``(gx, gy)``, the
subgoal (:func:`pathrl.anymap.subgoal.next_waypoints`: the next waypoint ``(wx, wy)`` of the exact shortest path
from the position and the point ``(ex, ey)`` where it leaves that circle; both the goal with ``subgoal=False``),
then ``(cx, cy, r, mask)`` of each zone slot (:data:`OBS_DOC`); the networks compute their inputs from it
(:class:`pathrl.anymap.features.MapFeatures`).
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Unbounded

from pathrl import dynamics
from pathrl.anymap.layouts import FAR, LayoutPool, scenario_tensors
from pathrl.anymap.subgoal import next_waypoints
from pathrl.env import PathPlanningEnv
from pathrl.errors import ConfigError
from pathrl.geometry import aim_past, segment_point_dist2, wrap_angle
from pathrl.rewards import APFReward, _gaussian_coefficients

__all__ = [
    "AnyMapEnv",
    "MapOutcomes",
    "gaussian_coefficients",
    "map_potentials",
    "navigation_distance",
    "smart_headings",
    "OBS_DOC",
]

OBS_DOC = (
    "x, y, phi [rad], t [steps], gx, gy, the subgoal's waypoint (wx, wy) and exit (ex, ey), "
    "then (cx, cy, r, mask) of each of the Z_max zone slots"
)
#: columns before the zone slots
HEAD = 10


def smart_headings(x0, y0, gx, gy, zx, zy, zr, inflate: float) -> torch.Tensor:
    """:func:`pathrl.geometry.smart_heading` with a map per agent: starts ``x0, y0 [N]``, goals ``gx, gy [N]``,
    zones ``zx, zy, zr [N, Z]`` (an empty slot: radius 0). The same operations as
    :func:`~pathrl.geometry.segment_entry_fraction` (the first zone the line to the goal enters) and the
    tangent choice there, so that one map in every row gives the same headings."""
    direct = torch.atan2(gy - y0, gx - x0)
    abx, aby = (gx - x0).unsqueeze(1), (gy - y0).unsqueeze(1)  # [N, 1]
    acx, acy = zx - x0.unsqueeze(1), zy - y0.unsqueeze(1)  # [N, Z]
    len2 = (abx * abx + aby * aby).clamp_min(1e-12)
    proj = (acx * abx + acy * aby) / len2
    u = proj.clamp(0.0, 1.0)
    ex, ey = acx - u * abx, acy - u * aby
    hits = torch.hypot(ex, ey) < zr
    dist2 = acx * acx + acy * acy - proj * proj * len2
    half = torch.sqrt((zr * zr - dist2).clamp_min(0.0) / len2)
    entry = torch.where(hits, (proj - half).clamp_min(0.0), math.inf)
    first_entry, first = entry.min(dim=-1)
    crosses = torch.isfinite(first_entry)
    pick = first.unsqueeze(1)
    cx, cy, r = zx.gather(1, pick)[:, 0], zy.gather(1, pick)[:, 0], zr.gather(1, pick)[:, 0]
    return aim_past(x0, y0, cx, cy, r, direct, crosses, inflate)


def navigation_distance(x, y, gx, gy, zx, zy, zr) -> torch.Tensor:
    """:meth:`pathrl.rewards.APFReward.navigation_distance` with a map per agent (``[N]`` points and goals,
    ``[N, Z]`` zones; an empty slot, radius 0, never blocks): the shortest path around each zone alone, the
    largest over the zones."""
    dxg, dyg = gx - x, gy - y
    straight = torch.sqrt(dxg * dxg + dyg * dyg)
    out = straight
    seg2 = (dxg * dxg + dyg * dyg).clamp_min(1e-12)
    for k in range(zx.shape[1]):
        cx, cy, r = zx[:, k], zy[:, k], zr[:, k]
        ax, ay = x - cx, y - cy
        bx, by = gx - cx, gy - cy
        t = ((-ax) * dxg + (-ay) * dyg).div(seg2).clamp(0.0, 1.0)
        qx, qy = ax + t * dxg, ay + t * dyg
        blocked = (qx * qx + qy * qy) < r * r
        da = torch.sqrt(ax * ax + ay * ay).clamp_min(r * (1 + 1e-6)).clamp_min(1e-12)
        # the goal's side in float64, as APFReward's (Python floats there)
        bx64, by64, r64 = bx.double(), by.double(), r.double()
        db64 = torch.sqrt(bx64 * bx64 + by64 * by64).clamp_min(1e-12)
        db = db64.to(x.dtype)
        goal_arc = torch.acos((r64 / db64).clamp(max=1.0)).to(x.dtype)
        goal_tangent = torch.sqrt((db64 * db64 - r64 * r64).clamp_min(0.0)).to(x.dtype)
        cos = ((ax * bx + ay * by) / (da * db)).clamp(-1.0, 1.0)
        arc = torch.acos(cos) - torch.acos((r / da).clamp(max=1.0)) - goal_arc
        around = torch.sqrt(da * da - r * r) + goal_tangent + r * arc.clamp_min(0.0)
        out = torch.maximum(out, torch.where(blocked, around, straight))
    return out


def gaussian_coefficients(reward: APFReward) -> tuple[tuple, tuple]:
    """The goal's and a zone's Gaussian coefficients ``(kxx, kxy, kyy)`` of ``reward``, as
    :meth:`~pathrl.rewards.APFReward.potentials` uses them (from ``S1``, ``S2`` inverted in float64)."""
    s2 = torch.tensor([[float(v) for v in row] for row in reward.S2], dtype=torch.float64)
    return reward._means[0][2], _gaussian_coefficients(torch.linalg.inv(s2))


def map_potentials(reward: APFReward, x, y, gx, gy, zx, zy, zr, coefficients=None) -> tuple[torch.Tensor, torch.Tensor]:
    """:meth:`pathrl.rewards.APFReward.potentials` ``(u, v)`` with a map per agent: the goal's Gaussian at
    ``(gx, gy) [N]``, a zone's at ``(zx, zy)[:, k]`` (an empty slot's, at :data:`~pathrl.anymap.layouts.FAR`,
    is 0), the navigation distance of :func:`navigation_distance`; ``reward``'s weights (its own goal and
    zones are not read). ``coefficients``: :func:`gaussian_coefficients` of ``reward`` (None: computed)."""
    k1, k2 = gaussian_coefficients(reward) if coefficients is None else coefficients
    g = c = None
    for i in range(-1, zx.shape[1]):
        mx, my, (kxx, kxy, kyy) = (gx, gy, k1) if i < 0 else (zx[:, i], zy[:, i], k2)
        dx, dy = x - mx, y - my
        q = torch.mul(dx, dx).mul_(kxx).addcmul_(dx, dy, value=kxy).addcmul_(dy, dy, value=kyy).exp_()
        if i < 0:
            g = q
        elif c is None:
            c = q
        else:
            c += q
    if c is None:
        c = torch.zeros_like(g)
    u = torch.mul(g, reward._ug).add_(c, alpha=reward._uc)
    if reward.w4:
        d = navigation_distance(x, y, gx, gy, zx, zy, zr)
        u.add_(d, alpha=reward._ud)
    if (reward._ug, reward._uc, reward._ud) == (reward._vg, reward._vc, reward._vd):
        return u, u
    v = torch.mul(g, reward._vg).add_(c, alpha=reward._vc)
    return u, (v.add_(d, alpha=reward._vd) if reward.w4 else v)


class MapOutcomes(dynamics.Outcomes):
    """:class:`pathrl.dynamics.Outcomes` (world, goal radius, episode limit, the code table and its precedence:
    :meth:`~pathrl.dynamics.Outcomes.code`) with the goal and the zones of each agent: :meth:`forward` takes
    ``goal (gx, gy) [N]`` and ``zones (zx, zy, zr2) [N, Z]`` (squared radii; an empty slot's 0 never hits)."""

    def forward(self, x1, y1, dx, dy, inv_len2, t, gx=None, gy=None, zx=None, zy=None, zr2=None):
        (wx0, wx1), (wy0, wy1) = self.world
        leaves = (x1 < wx0) | (x1 > wx1) | (y1 < wy0) | (y1 > wy1)
        success = segment_point_dist2(x1, y1, dx, dy, inv_len2, gx, gy) <= self.goal_r2
        terminated = success | leaves
        hit = None
        for k in range(zx.shape[1]):
            h = segment_point_dist2(x1, y1, dx, dy, inv_len2, zx[:, k], zy[:, k]) < zr2[:, k]
            hit = h if hit is None else hit.logical_or_(h)
        return self.code(leaves, success, hit, t, terminated)


class AnyMapEnv(PathPlanningEnv):
    """``N`` vehicles, each on its own map (module docstring).

    Args:
        scenario: the template world: its ``world``, ``start_region`` and ``goal_radius`` hold for every map;
            with ``layouts=None`` its zones and goal are every agent's map (the fixed-layout env's).
        reward: the reward's weights (:class:`~pathrl.rewards.APFReward`; its own goal and zones unused).
        layouts: the maps a reset draws from (:class:`~pathrl.anymap.layouts.LayoutPool`), or None.
        max_zones: ``Z_max``, the zone slots of every agent (with ``layouts``: the pool's).
        **env_kwargs: :class:`PathPlanningEnv`'s (``start_mix``, ``start_margin`` and the focus do not apply:
            starts are uniform over the start square; ``reward_terms`` is not offered).

    Examples:
        >>> from pathrl.env import make_env
        >>> base = make_env("triple", "apf_delta", num_envs=4)
        >>> env = AnyMapEnv(base.scenario, base.reward_fn, num_envs=4, max_zones=5, seed=0)
        >>> td = env.reset()
        >>> td["observation"].shape, td["observation"][0, 10:14].tolist()
        (torch.Size([4, 30]), [0.0, 0.0, 240.0, 1.0])
    """

    any_map = True

    def __init__(
        self,
        scenario,
        reward,
        layouts: LayoutPool | None = None,
        max_zones: int = 5,
        subgoal: bool = True,
        **env_kwargs: Any,
    ) -> None:
        if env_kwargs.get("reward_terms"):
            raise ConfigError(
                "logging.mcap with an any-map env: the reward's terms are not offered (logging.mcap=false)"
            )
        if scenario.start is not None:
            raise ConfigError("scenario.start with an any-map env: its starts are uniform over the start square")
        super().__init__(scenario, reward, **env_kwargs)
        if layouts is None:
            layouts = LayoutPool.from_scenarios([scenario], int(max_zones)) if subgoal else None
            if layouts is None:
                zones, mask, goal = scenario_tensors(scenario, int(max_zones))
                layouts = LayoutPool(zones[None], mask[None], goal[None])
        if subgoal and layouts.rings is None:
            raise ConfigError("any_map.subgoal: the layouts have no tangent graphs (LayoutPool.from_scenarios)")
        self.subgoal = bool(subgoal)
        self.layouts = layouts.to(self.device)
        self.max_zones = self.layouts.max_zones
        self.outcomes = MapOutcomes(scenario, self.max_steps, device=self.device)
        self._coefficients = gaussian_coefficients(reward)
        n, z, dev = self.batch_size[0], self.max_zones, self.device
        for name, shape in (("_zx", (n, z)), ("_zy", (n, z)), ("_zr", (n, z)), ("_gx", (n,)), ("_gy", (n,))):
            self.register_buffer(name, torch.zeros(*shape, device=dev), persistent=False)
        self.register_buffer("_zm", torch.zeros(n, z, dtype=torch.bool, device=dev), persistent=False)
        self.register_buffer("_map_obs", torch.zeros(n, HEAD - 4 + 4 * z, device=dev), persistent=False)
        self.register_buffer("_map_idx", torch.full((n,), -1, dtype=torch.long, device=dev), persistent=False)
        self._rings = None
        self._set_maps(None, *self._pick(n))
        self.obs_dim = HEAD + 4 * z
        self.observation_spec["observation"] = Unbounded(shape=(n, self.obs_dim), device=dev)

    # ---------------------------------------------------------------- maps
    def _pick(self, k: int):
        """``k`` maps of the pool, drawn uniformly with the env's generator (the first row of a pool of one):
        ``(zones, mask, goal, rings, pool indices)``, :meth:`_set_maps`' arguments."""
        p = self.layouts
        if len(p) == 1:
            idx = torch.zeros(k, dtype=torch.long, device=self.device)
        else:
            idx = torch.randint(len(p), (k,), generator=self._rng).to(self.device)
        rings = None if p.rings is None else tuple(t[idx] for t in p.rings)
        return p.zones[idx], p.mask[idx], p.goal[idx], rings, idx

    # the per-agent map tensors that a checkpoint holds (map_state); _zr2 and the subgoal's rings follow them
    MAP_STATE = ("_map_idx", "_zx", "_zy", "_zr", "_zm", "_gx", "_gy", "_map_obs")

    def map_state(self) -> dict:
        """Each agent's current map, for a checkpoint (:class:`pathrl.checkpoint.Checkpointer`): its pool index
        (``_map_idx``; -1: a map given to reset), the tensors of the map, the subgoal's rings, and the pool's
        digest (:meth:`LayoutPool.digest`) that :meth:`check_map_state` compares. The env's generator, which draws
        the maps at reset, is saved with the fixed-layout env's state (``env_rng``)."""
        out = {k: getattr(self, k).detach().cpu().clone() for k in self.MAP_STATE}
        out["rings"] = None if self._rings is None else tuple(t.detach().cpu().clone() for t in self._rings)
        out["pool_digest"] = self.pool_digest()
        return out

    def pool_digest(self) -> str:
        """:meth:`LayoutPool.digest` of this env's pool (computed once: the pool does not change)."""
        if getattr(self, "_pool_digest", None) is None:
            self._pool_digest = self.layouts.digest()
        return self._pool_digest

    def load_map_state(self, state: dict, source: str = "the checkpoint") -> None:
        """Restore :meth:`map_state` (after a reset: the collector's build), :meth:`check_map_state` first."""
        self.check_map_state(state, source)
        for k in self.MAP_STATE:
            setattr(self, k, state[k].to(self.device, copy=True))
        self._zr2 = self._zr * self._zr
        if state["rings"] is not None:
            self._rings = tuple(t.to(self.device, copy=True) for t in state["rings"])

    def check_map_state(self, state: dict, source: str = "the checkpoint") -> None:
        """Raise :class:`ConfigError` when :meth:`map_state` ``state`` does not fit this env: another pool (the
        ``any_map`` keys or the map generator changed) or other shapes."""
        if state["pool_digest"] != self.pool_digest():
            raise ConfigError(
                f"{source}: its any-map env drew its maps from another pool than this one (any_map.maps, "
                "any_map.first_seed, any_map.min_zones, any_map.max_zones or the scenario's layout keys differ, "
                "or pathrl.scenario.random_layout draws other maps)"
            )
        if tuple(state["_zx"].shape) != tuple(self._zx.shape):
            raise ConfigError(
                f"{source}: its any-map env has {tuple(state['_zx'].shape)} agents x zone slots, "
                f"not {tuple(self._zx.shape)}"
            )

    def _set_maps(self, rows, zones, mask, goal, rings=None, idx=None) -> None:
        zones = torch.where(mask.unsqueeze(-1), zones, torch.tensor([FAR, FAR, 0.0], device=self.device))
        new = {"_zx": zones[..., 0], "_zy": zones[..., 1], "_zr": zones[..., 2], "_zm": mask}
        new |= {"_gx": goal[:, 0], "_gy": goal[:, 1]}
        new["_map_idx"] = torch.full(mask.shape[:1], -1, dtype=torch.long) if idx is None else idx
        slots = torch.cat((zones, mask.unsqueeze(-1).to(zones.dtype)), -1).flatten(1)
        new["_map_obs"] = torch.cat((goal, goal, goal, slots), -1)  # the subgoal's columns: set by _map_observation
        for name, value in new.items():
            value = value.to(self.device).contiguous()
            if rows is None:
                setattr(self, name, value.clone())
            else:
                getattr(self, name).index_copy_(0, rows, value)
        self._zr2 = self._zr * self._zr
        if self.subgoal:
            if rings is None:
                raise ConfigError("any_map.subgoal: a map given to reset needs its tangent graph (reset key 'rings')")
            if rows is None or self._rings is None:
                self._rings = tuple(t.to(self.device).clone() for t in rings)
            else:
                for mine, new_ring in zip(self._rings, rings):
                    mine.index_copy_(0, rows, new_ring.to(self.device))

    def inside_own_zone(self, x, y, rows=None) -> torch.Tensor:
        """Whether each point lies strictly inside a zone of its agent's map (``rows``: those agents)."""
        zx, zy, zr = (t if rows is None else t[rows] for t in (self._zx, self._zy, self._zr))
        dx, dy = x.unsqueeze(1) - zx, y.unsqueeze(1) - zy
        return (dx * dx + dy * dy < zr * zr).any(-1)

    def sample_map_starts(self, rows) -> torch.Tensor:
        """Starts uniform over the start square outside each agent's own zones (rejection, redrawn until free)."""
        k = self.batch_size[0] if rows is None else rows.numel()
        (x0, x1), (y0, y1) = self.scenario.start_region
        low = torch.tensor([x0, y0])
        size = torch.tensor([x1 - x0, y1 - y0])
        starts = torch.rand(k, 2, generator=self._rng) * size + low
        for _ in range(1000):
            s = starts.to(self.device)
            bad = self.inside_own_zone(s[:, 0], s[:, 1], rows).cpu()
            if not bad.any():
                return s
            starts[bad] = torch.rand(int(bad.sum()), 2, generator=self._rng) * size + low
        raise ConfigError("any_map: no free start found in scenario.start_region after 1000 draws")

    def set_focus(self, points, fraction: float, spread: float) -> None:
        if float(fraction) > 0:
            raise ConfigError("training.focus_failures must be 0 with an any-map env (its starts are per map)")
        super().set_focus(points, fraction, spread)

    def subgoals(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(waypoint [N, 2], exit [N, 2], length [N])`` of each agent's exact shortest path from its position
        (:func:`pathrl.anymap.subgoal.next_waypoints`)."""
        return next_waypoints(self._x, self._y, self._gx, self._gy, self._zx, self._zy, self._zr, *self._rings)

    def _map_observation(self) -> torch.Tensor:
        if self.subgoal:
            waypoint, exit_pt, _ = self.subgoals()
            self._map_obs[:, 2:4] = waypoint
            self._map_obs[:, 4:6] = exit_pt
        return torch.cat((self._observation(), self._map_obs), -1)

    # ---------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = starts = given = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
            starts = tensordict.get("start", None)
            if tensordict.get("zones", None) is not None:
                given = [tensordict.get(k) for k in ("zones", "zone_mask", "goal")]
                rings = tensordict.get("rings", None)
                given.append(None if rings is None else [rings.get(k) for k in ("ang", "dist", "pt")])
        rows = None
        if mask is not None and not bool(mask.all()):
            rows = mask.reshape(n).nonzero().squeeze(-1)
        k = n if rows is None else rows.numel()
        if k:
            if given is not None:
                z, m, g = (t.to(self.device) if rows is None else t.to(self.device)[rows] for t in given[:3])
                rings = given[3] if given[3] is None or rows is None else [t[rows] for t in given[3]]
                self._set_maps(rows, z.float(), m.bool(), g.float(), rings)
            elif starts is None:
                self._set_maps(rows, *self._pick(k))
            sampled = starts is None
            if sampled:
                starts = self.sample_map_starts(rows)
            else:
                starts = starts.to(self.device, torch.float32).reshape(n, 2)
                if rows is not None:
                    starts = starts[rows]
                if bool(self.inside_own_zone(starts[:, 0], starts[:, 1], rows).any()):
                    raise ConfigError("start: a start lies inside a zone of its map")
            x0, y0 = starts[:, 0].clone(), starts[:, 1].clone()
            sub = (lambda t: t) if rows is None else (lambda t: t[rows])
            gx, gy, zx, zy, zr = (sub(t) for t in (self._gx, self._gy, self._zx, self._zy, self._zr))
            if self.smart_heading:
                phi0 = smart_headings(x0, y0, gx, gy, zx, zy, zr, self.heading_inflate)
            elif self.initial_heading == "goal":
                phi0 = wrap_angle(torch.atan2(gy - y0, gx - x0))
            else:  # a fixed angle: dynamics' (the goal is not read)
                phi0 = dynamics.initial_headings(
                    starts, None, None, None, smart=False, initial_heading=self.initial_heading
                )
            if sampled and self.random_heading_share > 0:
                phi0 = self._random_headings(phi0)
            v0 = map_potentials(self.reward_fn, x0, y0, gx, gy, zx, zy, zr, self._coefficients)[1]
            if rows is None:
                self._x, self._y, self._phi, self._v = x0, y0, phi0, v0
                self._t = torch.zeros_like(x0)
            else:
                for state, new in ((self._x, x0), (self._y, y0), (self._phi, phi0), (self._v, v0)):
                    state.index_copy_(0, rows, new)
                self._t.index_fill_(0, rows, 0.0)
        dev = self.device
        out = {
            "observation": self._map_observation(),
            "outcome": torch.zeros(n, dtype=torch.int64, device=dev),
            "done": torch.zeros(n, 1, dtype=torch.bool, device=dev),
            "terminated": torch.zeros(n, 1, dtype=torch.bool, device=dev),
            "truncated": torch.zeros(n, 1, dtype=torch.bool, device=dev),
        }
        return TensorDict(out, batch_size=self.batch_size, device=dev)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        step = self.step_length
        action = tensordict.get("action").reshape(-1)
        x1, y1, phi, dx, dy, action = dynamics.step(self._x, self._y, self._phi, action, step, self.max_turn)
        t = self._t + 1
        outcome, terminated, truncated = self.outcomes.forward(
            x1, y1, dx, dy, 1.0 / (step * step), t, self._gx, self._gy, self._zx, self._zy, self._zr2
        )
        u1, v1 = map_potentials(
            self.reward_fn, x1, y1, self._gx, self._gy, self._zx, self._zy, self._zr, self._coefficients
        )
        reward = self.reward_fn.from_potentials(u1, self._v, action, outcome)
        self._x, self._y, self._phi, self._t, self._v = x1, y1, phi, t, v1
        out = {
            "observation": self._map_observation(),
            "outcome": outcome,
            "reward": reward.unsqueeze(-1),
            "done": (terminated | truncated).unsqueeze(-1),
            "terminated": terminated.unsqueeze(-1),
            "truncated": truncated.unsqueeze(-1),
        }
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def classify(self, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        x1, y1 = p1[:, 0].contiguous(), p1[:, 1].contiguous()
        dx, dy = x1 - p0[:, 0], y1 - p0[:, 1]
        inv_len2 = (dx * dx + dy * dy).clamp_min(1e-12).reciprocal_()
        return self.outcomes(x1, y1, dx, dy, inv_len2, t, self._gx, self._gy, self._zx, self._zy, self._zr2)[0]
