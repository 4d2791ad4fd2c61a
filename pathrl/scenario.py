"""The world: circular no-go zones, a destination, a start square and a world box.

A :class:`Scenario` is a plain, validated description (SPEC sections 1-3 and 9).
Hydra configs build it with :meth:`Scenario.from_config`; tests build it directly.
:func:`random_layout` draws a map (zones and goal) from a seed: ``scenario=random`` in the
configs (``scenario.n_zones``, ``scenario.layout_seed``, ``scenario.radius_range``,
``scenario.min_gap``). :mod:`pathrl.maps` checks that a map's goal can be reached and writes a map out
as a scenario file (:meth:`Scenario.to_yaml`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from pathrl.errors import ConfigError

__all__ = ["Scenario", "random_layout", "LAYOUT_KEYS"]

#: The ``scenario`` keys of a generated layout (:func:`random_layout`); a map without them is the one its
#: ``zones`` and ``goal`` give.
LAYOUT_KEYS = ("n_zones", "layout_seed", "radius_range", "min_gap")
#: Points per side of the grid over ``start_region`` that checks it has free starts (and a random layout's share).
CHECK_GRID = 41


def _pair(value: Any, key: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be a pair [x, y] of numbers, got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ConfigError(f"{key} must be finite, got {[x, y]!r}")
    return x, y


def _box(value: Any, key: str) -> tuple[tuple[float, float], tuple[float, float]]:
    try:
        (x0, x1), (y0, y1) = ((float(a), float(b)) for a, b in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be [[xmin, xmax], [ymin, ymax]], got {value!r}") from None
    if not (x0 < x1 and y0 < y1) or not all(math.isfinite(v) for v in (x0, x1, y0, y1)):
        raise ConfigError(f"{key} must have finite xmin < xmax and ymin < ymax, got {value!r}")
    return (x0, x1), (y0, y1)


@dataclass(frozen=True)
class Scenario:
    """Zones, destination and boxes of one planning problem.

    Args:
        name: a label (``single``, ``triple``) stored with checkpoints.
        zones: ``[(cx, cy, r), ...]`` circular no-go zones.
        goal: the destination ``(x, y)``, outside every zone and not on a zone's edge (its ``goal_radius`` disc
            may overlap a zone: a step that comes that close from outside succeeds), inside ``world``.
        goal_radius: an episode succeeds when a step comes this close to the goal.
        start_region: ``((xmin, xmax), (ymin, ymax))``, where random starts are drawn
            and where the feasible set is measured; inside ``world``, not entirely inside the zones.
        world: ``((xmin, xmax), (ymin, ymax))``; leaving it ends the episode as a failure. A zone may reach
            outside it (a wall), not lie entirely outside it.
        start: optional fixed start ``(x, y)`` (the specialised agent); random starts are
            then drawn uniformly within ``start_spread`` of it (in each coordinate).
        start_spread: half-width of the box around ``start`` that starts are drawn from.

    Examples:
        >>> s = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
        >>> round(s.free_start_area())  # the 1000 x 1000 start square less pi 240^2 = 180,956
        819044
    """

    name: str
    zones: Sequence[tuple[float, float, float]]
    goal: tuple[float, float]
    goal_radius: float = 20.0
    start_region: tuple[tuple[float, float], tuple[float, float]] = ((-500.0, 500.0), (-500.0, 500.0))
    world: tuple[tuple[float, float], tuple[float, float]] = ((-750.0, 750.0), (-750.0, 750.0))
    start: tuple[float, float] | None = None
    start_spread: float = 0.0
    _centers: torch.Tensor = field(init=False, repr=False, compare=False)
    _radii: torch.Tensor = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        zones = [tuple(float(v) for v in z) for z in self.zones]
        object.__setattr__(self, "zones", zones)
        for i, (cx, cy, r) in enumerate(zones):
            if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(r)):
                raise ConfigError(f"scenario.zones[{i}] must be finite, got center [{cx}, {cy}] radius {r}")
            if r <= 0:
                raise ConfigError(f"scenario.zones[{i}].radius must be > 0, got {r}")
        if not (math.isfinite(self.goal_radius) and self.goal_radius > 0):
            raise ConfigError(f"scenario.goal_radius must be > 0, got {self.goal_radius}")
        if self.start_spread < 0 or not math.isfinite(self.start_spread):
            raise ConfigError(f"scenario.start_spread must be >= 0, got {self.start_spread}")
        object.__setattr__(self, "_centers", torch.tensor([z[:2] for z in zones], dtype=torch.float32).reshape(-1, 2))
        object.__setattr__(self, "_radii", torch.tensor([z[2] for z in zones], dtype=torch.float32).reshape(-1))
        gx, gy = self.goal
        for i, (cx, cy, r) in enumerate(zones):
            d = math.hypot(gx - cx, gy - cy)
            if d < r:
                raise ConfigError(
                    f"scenario.goal {[gx, gy]} lies inside scenario.zones[{i}] (center [{cx}, {cy}], radius {r})"
                )
            if d <= r * (1.0 + 1e-9):
                raise ConfigError(
                    f"scenario.goal {[gx, gy]} lies on the edge of scenario.zones[{i}] (center [{cx}, {cy}], "
                    f"radius {r}): the goal must lie outside every zone"
                )
        (wx0, wx1), (wy0, wy1) = self.world
        if not (wx0 <= gx <= wx1 and wy0 <= gy <= wy1):
            raise ConfigError(f"scenario.goal {[gx, gy]} lies outside scenario.world {self.world}")
        for i, (cx, cy, r) in enumerate(zones):
            if math.hypot(cx - min(max(cx, wx0), wx1), cy - min(max(cy, wy0), wy1)) >= r:
                raise ConfigError(
                    f"scenario.zones[{i}] (center [{cx}, {cy}], radius {r}) lies entirely outside scenario.world "
                    f"{self.world}"
                )
        (x0, x1), (y0, y1) = self.start_region
        if not (wx0 <= x0 and x1 <= wx1 and wy0 <= y0 and y1 <= wy1):
            raise ConfigError(f"scenario.start_region {self.start_region} must lie inside scenario.world {self.world}")
        if zones and bool(self.inside_zone(_grid(self.start_region, CHECK_GRID)).all()):
            raise ConfigError(
                f"scenario.start_region {self.start_region} lies entirely inside scenario.zones (no free start)"
            )
        if self.start is not None:
            self.check_starts(torch.tensor([self.start], dtype=torch.float32), key="scenario.start")

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Scenario:
        """Build from the ``scenario`` config group (SPEC section 9 key names). Whether a fixed map's goal can
        be reached is :func:`pathrl.maps.check_reachable`'s (the config's validation calls it).

        With ``n_zones`` set (``scenario=random``) the zones and the goal are :func:`random_layout`'s for
        ``layout_seed``, ``radius_range`` and ``min_gap``, and ``zones`` and ``goal`` must be null: a saved
        run's config rebuilds the same map.
        """
        if cfg.get("n_zones") is not None:
            return _layout_from_config(cfg)
        for key in LAYOUT_KEYS[1:]:
            if cfg.get(key) is not None:
                raise ConfigError(f"scenario.{key} is set but scenario.n_zones is null (a random layout needs both)")
        return cls._from_config(cfg)

    @classmethod
    def _from_config(cls, cfg: Mapping[str, Any]) -> Scenario:
        zones = []
        for i, z in enumerate(cfg.get("zones") or []):
            try:
                center, radius = z["center"], z["radius"]
            except (KeyError, TypeError):
                raise ConfigError(f"scenario.zones[{i}] must be {{center: [x, y], radius: r}}, got {z!r}") from None
            cx, cy = _pair(center, f"scenario.zones[{i}].center")
            try:
                radius = float(radius)
            except (TypeError, ValueError):
                raise ConfigError(f"scenario.zones[{i}].radius must be a number, got {radius!r}") from None
            zones.append((cx, cy, radius))
        return cls(
            name=str(cfg.get("name", "custom")),
            zones=zones,
            goal=_pair(cfg.get("goal"), "scenario.goal"),
            **_common_keys(cfg),
        )

    def to_yaml(self) -> str:
        """The map as a scenario file (``conf/scenario/<name>.yaml``: every key, the zones and goal as numbers).

        Examples:
            >>> print(Scenario(name="one", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.5)).to_yaml())
            name: one
            zones:
              - {center: [0, 0], radius: 240}
            goal: [-200, -400.5]
            goal_radius: 20
            start_region: [[-500, 500], [-500, 500]]
            world: [[-750, 750], [-750, 750]]
            start: null
            start_spread: 0
        """

        def num(v: float) -> str:
            return str(int(v)) if float(v).is_integer() else repr(float(v))

        def pair(p) -> str:
            return f"[{num(p[0])}, {num(p[1])}]"

        name = self.name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", self.name) else json.dumps(self.name)
        lines = [f"name: {name}", "zones:" if self.zones else "zones: []"]
        lines += [f"  - {{center: {pair(z[:2])}, radius: {num(z[2])}}}" for z in self.zones]
        lines += [
            f"goal: {pair(self.goal)}",
            f"goal_radius: {num(self.goal_radius)}",
            f"start_region: [{pair(self.start_region[0])}, {pair(self.start_region[1])}]",
            f"world: [{pair(self.world[0])}, {pair(self.world[1])}]",
            f"start: {'null' if self.start is None else pair(self.start)}",
            f"start_spread: {num(self.start_spread)}",
        ]
        return "\n".join(lines)

    # ------------------------------------------------------------------ tensors
    @property
    def centers(self) -> torch.Tensor:
        """Zone centres, ``[Z, 2]`` float32."""
        return self._centers

    @property
    def radii(self) -> torch.Tensor:
        """Zone radii, ``[Z]`` float32."""
        return self._radii

    @property
    def goal_tensor(self) -> torch.Tensor:
        return torch.tensor(self.goal, dtype=torch.float32)

    def inside_zone(self, points: torch.Tensor) -> torch.Tensor:
        """``[N]`` bool: the point lies strictly inside some zone."""
        if self._radii.numel() == 0:
            return torch.zeros(points.shape[0], dtype=torch.bool, device=points.device)
        c = self._centers.to(points)
        d = torch.hypot(points[:, 0:1] - c[:, 0], points[:, 1:2] - c[:, 1])  # [N, Z]
        return (d < self._radii.to(points)).any(-1)

    def inside_world(self, points: torch.Tensor) -> torch.Tensor:
        (x0, x1), (y0, y1) = self.world
        x, y = points[:, 0], points[:, 1]
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    def check_starts(self, starts: torch.Tensor, key: str = "start") -> None:
        """Raise :class:`ConfigError` naming the first start inside a zone or outside the world."""
        bad_zone = self.inside_zone(starts)
        bad_world = ~self.inside_world(starts)
        if bad_zone.any():
            i = int(bad_zone.nonzero()[0])
            raise ConfigError(f"{key} {[round(v, 3) for v in starts[i].tolist()]} lies inside a no-go zone")
        if bad_world.any():
            i = int(bad_world.nonzero()[0])
            raise ConfigError(
                f"{key} {[round(v, 3) for v in starts[i].tolist()]} lies outside scenario.world {self.world}"
            )

    def sample_free_starts(
        self,
        n: int,
        generator: torch.Generator,
        box: tuple[torch.Tensor, torch.Tensor] | None = None,
        wide_box: tuple[torch.Tensor, torch.Tensor] | None = None,
        wide_fraction: float = 0.0,
        round_size: int | None = None,
        check_world: bool = True,
        where: str = "scenario.start_region",
    ) -> torch.Tensor:
        """``n`` random starts outside every zone (SPEC sections 2 and 7), by rejection; ``[n, 2]`` float32 on CPU.

        Each round draws candidates ``low + size * U[0, 1)^2`` from ``generator`` and keeps the
        valid ones in draw order, until ``n`` are kept. The draws, and so the starts, depend on
        the arguments only; the env (:meth:`PathPlanningEnv.sample_starts`) and
        :func:`pathrl.compare.random_starts` call this with their own settings.

        Args:
            n: starts wanted.
            generator: the random numbers (advanced by the draws).
            box: ``(low [2], size [2])`` float32 tensors of the box drawn from; default
                ``start_region`` (its size computed in double precision, then rounded).
            wide_box, wide_fraction: with both set (``wide_fraction > 0``), each round also draws
                one uniform per candidate and redraws those below ``wide_fraction`` over ``wide_box``
                (``env.start_mix``).
            round_size: candidates per round; default about 1.5x the starts still missing (``+ 8``).
            check_world: also reject candidates outside ``world`` (only needed where a box reaches
                outside it).
            where: what the box is, for the error message.

        Raises:
            ConfigError: 1000 rounds did not give ``n`` starts (almost no free area).
        """
        if box is None:
            (x0, x1), (y0, y1) = self.start_region
            box = (torch.tensor([x0, y0]), torch.tensor([x1 - x0, y1 - y0]))
        lo, span = box
        wide = wide_box is not None and wide_fraction > 0
        kept, missing = [], n
        for _ in range(1000):  # loops over rounds of draws, not over starts
            if missing <= 0:
                break
            size = missing + missing // 2 + 8 if round_size is None else round_size
            draw = torch.rand(size, 2, generator=generator).mul_(span).add_(lo)
            if wide:
                redraw = torch.rand(draw.shape[0], generator=generator) < wide_fraction
                rlo, rspan = wide_box
                draw[redraw] = torch.rand(int(redraw.sum()), 2, generator=generator).mul_(rspan).add_(rlo)
            ok = ~self.inside_zone(draw)
            if check_world:
                ok &= self.inside_world(draw)
            draw = draw[ok][:missing]
            kept.append(draw)
            missing -= draw.shape[0]
        else:
            raise ConfigError(f"{where} has (almost) no free area outside the zones and inside scenario.world")
        return torch.empty(0, 2) if not kept else kept[0] if len(kept) == 1 else torch.cat(kept)

    def free_start_area(self, samples: int = 0) -> float:
        """Area of the start square minus the zone area inside it (SPEC section 7), square units.

        Computed exactly for circles fully inside the square; otherwise by a fine grid.
        """
        (x0, x1), (y0, y1) = self.start_region
        box = (x1 - x0) * (y1 - y0)
        inside = all(cx - r >= x0 and cx + r <= x1 and cy - r >= y0 and cy + r <= y1 for cx, cy, r in self.zones)
        if inside and not _zones_overlap(self.zones):
            return box - sum(math.pi * r * r for _, _, r in self.zones)
        n = samples or 2001
        xs = torch.linspace(x0, x1, n, dtype=torch.float64)
        ys = torch.linspace(y0, y1, n, dtype=torch.float64)
        gx, gy = torch.meshgrid(xs, ys, indexing="xy")
        pts = torch.stack((gx.reshape(-1), gy.reshape(-1)), -1)
        free = (~self.inside_zone(pts.float())).double().mean().item()
        return box * free


def _grid(box, n: int) -> torch.Tensor:
    """``[n * n, 2]`` float32: the ``n x n`` grid over ``box`` (its corners included)."""
    (x0, x1), (y0, y1) = box
    xs = torch.linspace(x0, x1, n, dtype=torch.float64)
    ys = torch.linspace(y0, y1, n, dtype=torch.float64)
    gx, gy = torch.meshgrid(xs, ys, indexing="xy")
    return torch.stack((gx.reshape(-1), gy.reshape(-1)), -1).float()


def _common_keys(cfg: Mapping[str, Any]) -> dict:
    """The keys of a fixed map and a random layout alike, as :class:`Scenario`'s arguments."""
    start = cfg.get("start")
    try:
        goal_radius = float(cfg.get("goal_radius", 20.0))
    except (TypeError, ValueError):
        raise ConfigError(f"scenario.goal_radius must be a number > 0, got {cfg.get('goal_radius')!r}") from None
    try:
        spread = float(cfg.get("start_spread", 0.0) or 0.0)
    except (TypeError, ValueError):
        raise ConfigError(f"scenario.start_spread must be a number >= 0, got {cfg.get('start_spread')!r}") from None
    return {
        "goal_radius": goal_radius,
        "start_region": _box(cfg.get("start_region", ((-500, 500), (-500, 500))), "scenario.start_region"),
        "world": _box(cfg.get("world", ((-750, 750), (-750, 750))), "scenario.world"),
        "start": None if start is None else _pair(start, "scenario.start"),
        "start_spread": spread,
    }


def _zones_overlap(zones) -> bool:
    for i in range(len(zones)):
        for j in range(i + 1, len(zones)):
            (ax, ay, ar), (bx, by, br) = zones[i], zones[j]
            if math.hypot(ax - bx, ay - by) < ar + br:
                return True
    return False


# ----------------------------------------------------------------------------- random layouts
#: A random layout keeps its zones within this share of ``start_region`` (on the check grid), at most.
MAX_ZONE_SHARE = 0.5
#: The goal of a random layout is at least this many ``goal_radius`` from every zone's edge.
GOAL_CLEARANCE = 2.0
#: Layouts drawn before :func:`random_layout` gives up, and draws of each zone (or the goal) in one.
LAYOUT_TRIES, PLACE_TRIES = 200, 200


class _Uniform:
    """``U[0, 1)`` doubles from a PCG64 bit generator's raw 64-bit words (the top 53 bits): a stream fixed by
    the seed on every machine and every numpy version (numpy keeps its bit generators' streams; the
    :class:`numpy.random.Generator` methods may change theirs)."""

    def __init__(self, rng: Any) -> None:
        if isinstance(rng, np.random.Generator):
            self.bits = rng.bit_generator
        elif isinstance(rng, np.random.BitGenerator):
            self.bits = rng
        else:
            self.bits = np.random.PCG64(int(rng))

    def __call__(self, low: float, high: float) -> float:
        word = int(self.bits.random_raw())
        return low + (high - low) * ((word >> 11) * 2.0**-53)


def random_layout(
    rng: Any,
    n_zones: int,
    *,
    radius_range: tuple[float, float] = (60.0, 240.0),
    min_gap: float = 20.0,
    name: str | None = None,
    goal_radius: float = 20.0,
    start_region: tuple[tuple[float, float], tuple[float, float]] = ((-500.0, 500.0), (-500.0, 500.0)),
    world: tuple[tuple[float, float], tuple[float, float]] = ((-750.0, 750.0), (-750.0, 750.0)),
    start: tuple[float, float] | None = None,
    start_spread: float = 0.0,
) -> Scenario:
    """A random map: ``n_zones`` circular zones and a goal drawn from ``rng``, valid and with a reachable goal.

    Each layout draws the zones one after the other, each centre uniform in ``start_region`` and each
    radius uniform in ``radius_range``, rounded to whole units; a zone that breaks a rule below is drawn
    again (:data:`PLACE_TRIES` times, then the whole layout is), then the goal, uniform in
    ``start_region``. The same ``rng`` (a seed) gives the same map on every machine (:class:`_Uniform`).

    Guarantees (each layout that breaks one is redrawn; :data:`LAYOUT_TRIES` layouts, then a
    :class:`ConfigError`):

    * ``n_zones`` zones, radii in ``radius_range``, centres in ``start_region``, each zone's edge at least
      ``max(min_gap, 1)`` inside ``world``'s edge;
    * every two zones' edges at least ``min_gap`` apart (a negative ``min_gap`` lets zones overlap by up to
      ``-min_gap``). Gaps narrower than the vehicle's turn diameter (76 units with the default env) are
      allowed: it flies through them straight; the tangent graph's paths do not see the turn bound;
    * with ``min_gap <= 0``, no ring of overlapping or touching zones (a cycle in the graph of such
      pairs, which may enclose a pocket), so the zones' union has no hole;
    * so the free part of ``world`` is connected: **the goal is reachable from every free start**
      (disjoint discs, or overlapping ones without a ring, strictly inside a box leave its rest
      connected), and the shortest path around the zones stays inside ``world`` (it lies in the convex
      hull of the start, the goal and the zones); tests/test_scenario.py checks it with the tangent graph;
    * the goal in ``start_region`` and at least ``GOAL_CLEARANCE * goal_radius`` from every zone's edge
      (its disc touches no zone, so the tangent graph's length to the disc is exact);
    * the zones cover at most :data:`MAX_ZONE_SHARE` of ``start_region`` (on the check grid);
    * a fixed ``start`` (when given) at least ``sqrt(2) * start_spread + 1`` from every zone's edge.

    Args:
        rng: the layout seed (an int >= 0), or a :class:`numpy.random.Generator` / ``BitGenerator``
            (advanced by the draws).
        n_zones: zones, >= 1.
        radius_range: ``(min, max)`` radii, ``0 < min <= max``.
        min_gap: the least distance between two zones' edges (see above).
        name: the scenario's name; default ``random<n_zones>_s<seed>`` (``random<n_zones>`` for a generator).
        goal_radius, start_region, world, start, start_spread: as :class:`Scenario`'s.

    Examples:
        >>> a, b = random_layout(7, 4), random_layout(7, 4)
        >>> a == b, a.name, len(a.zones)
        (True, 'random4_s7', 4)
    """
    if not (isinstance(n_zones, int) and not isinstance(n_zones, bool) and n_zones >= 1):
        raise ConfigError(f"scenario.n_zones must be an integer >= 1 or null, got {n_zones!r}")
    try:
        r_lo, r_hi = (float(v) for v in radius_range)
    except (TypeError, ValueError):
        raise ConfigError(f"scenario.radius_range must be [min, max], got {radius_range!r}") from None
    if not (math.isfinite(r_lo) and math.isfinite(r_hi) and 0 < r_lo <= r_hi):
        raise ConfigError(f"scenario.radius_range must be [min, max] with 0 < min <= max, got {[r_lo, r_hi]}")
    if isinstance(min_gap, bool) or not isinstance(min_gap, (int, float)) or not math.isfinite(min_gap):
        raise ConfigError(f"scenario.min_gap must be a finite number, got {min_gap!r}")
    seed = None if isinstance(rng, (np.random.Generator, np.random.BitGenerator)) else rng
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ConfigError(f"scenario.layout_seed must be an integer >= 0, got {seed!r}")
    if name is None:
        name = f"random{n_zones}" + ("" if seed is None else f"_s{seed}")
    (x0, x1), (y0, y1) = _box(start_region, "scenario.start_region")
    (wx0, wx1), (wy0, wy1) = _box(world, "scenario.world")
    uniform = _Uniform(rng)
    wall = max(min_gap, 1.0)
    goal_gap = GOAL_CLEARANCE * goal_radius
    start_gap = math.sqrt(2.0) * start_spread + 1.0
    gx, gy = np.meshgrid(np.linspace(x0, x1, CHECK_GRID), np.linspace(y0, y1, CHECK_GRID))
    grid = np.stack((gx.reshape(-1), gy.reshape(-1)), -1)  # float64, as the draws: the same on every machine

    def whole(v: float, lo: float, hi: float) -> float:
        return float(min(max(round(v), lo), hi)) if math.ceil(lo) <= math.floor(hi) else v

    def fits(z: tuple[float, float, float], zones: list) -> bool:
        cx, cy, r = z
        if min(cx - r - wx0, wx1 - cx - r, cy - r - wy0, wy1 - cy - r) < wall:
            return False
        if start is not None and math.hypot(start[0] - cx, start[1] - cy) - r < start_gap:
            return False
        return all(math.hypot(cx - ox, cy - oy) - r - orad >= min_gap for ox, oy, orad in zones)

    for _ in range(LAYOUT_TRIES):
        zones: list[tuple[float, float, float]] = []
        for _k in range(n_zones):
            for _t in range(PLACE_TRIES):
                cx, cy = whole(uniform(x0, x1), x0, x1), whole(uniform(y0, y1), y0, y1)
                z = (cx, cy, whole(uniform(r_lo, r_hi), r_lo, r_hi))
                if fits(z, zones):
                    zones.append(z)
                    break
            else:
                break
        if len(zones) < n_zones or (min_gap <= 0 and _has_ring(zones)):
            continue
        arr = np.asarray(zones)
        dist = np.hypot(grid[:, None, 0] - arr[:, 0], grid[:, None, 1] - arr[:, 1])
        if (dist < arr[:, 2]).any(-1).mean() > MAX_ZONE_SHARE:
            continue
        for _t in range(PLACE_TRIES):
            goal = (whole(uniform(x0, x1), x0, x1), whole(uniform(y0, y1), y0, y1))
            if all(math.hypot(goal[0] - cx, goal[1] - cy) - r >= goal_gap for cx, cy, r in zones):
                break
        else:
            continue
        return Scenario(
            name=name,
            zones=zones,
            goal=goal,
            goal_radius=goal_radius,
            start_region=((x0, x1), (y0, y1)),
            world=((wx0, wx1), (wy0, wy1)),
            start=start,
            start_spread=start_spread,
        )
    raise ConfigError(
        f"scenario.n_zones={n_zones}: no layout with radii in {[r_lo, r_hi]} and min_gap {min_gap:g} fits in "
        f"scenario.start_region after {LAYOUT_TRIES} layouts (fewer zones, a smaller scenario.radius_range or "
        "scenario.min_gap)"
    )


def _has_ring(zones: Sequence[tuple[float, float, float]]) -> bool:
    """The graph of overlapping or touching zone pairs has a cycle (union-find over its edges)."""
    parent = list(range(len(zones)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(zones)):
        for j in range(i + 1, len(zones)):
            (ax, ay, ar), (bx, by, br) = zones[i], zones[j]
            if math.hypot(ax - bx, ay - by) <= ar + br:
                a, b = root(i), root(j)
                if a == b:
                    return True
                parent[a] = b
    return False


def _layout_from_config(cfg: Mapping[str, Any]) -> Scenario:
    """:func:`random_layout` for a ``scenario`` group with ``n_zones`` set (``conf/scenario/random.yaml``)."""
    for key in ("zones", "goal"):
        if cfg.get(key) not in (None, []):
            raise ConfigError(
                f"scenario.{key} must be null with scenario.n_zones set (the layout is drawn from "
                f"scenario.layout_seed), got {cfg.get(key)!r}"
            )
    if cfg.get("layout_seed") is None:
        raise ConfigError("scenario.layout_seed must be an integer >= 0 with scenario.n_zones set, got None")
    name = cfg.get("name")
    return random_layout(
        cfg["layout_seed"],
        cfg["n_zones"],
        radius_range=cfg.get("radius_range", (60.0, 240.0)),
        min_gap=cfg.get("min_gap", 20.0),
        name=None if name is None else str(name),
        **_common_keys(cfg),
    )
