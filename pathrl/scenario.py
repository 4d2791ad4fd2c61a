"""The world: circular no-go zones, a destination, a start square and a world box.

A :class:`Scenario` is a plain, validated description (SPEC sections 1-3 and 9).
Hydra configs build it with :meth:`Scenario.from_config`; tests build it directly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import torch

from pathrl.errors import ConfigError

__all__ = ["Scenario"]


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
        goal: the destination ``(x, y)``.
        goal_radius: an episode succeeds when a step comes this close to the goal.
        start_region: ``((xmin, xmax), (ymin, ymax))``, where random starts are drawn
            and where the feasible set is measured.
        world: ``((xmin, xmax), (ymin, ymax))``; leaving it ends the episode as a failure.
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
            if math.hypot(gx - cx, gy - cy) < r:
                raise ConfigError(
                    f"scenario.goal {[gx, gy]} lies inside scenario.zones[{i}] (center [{cx}, {cy}], radius {r})"
                )
        (wx0, wx1), (wy0, wy1) = self.world
        if not (wx0 <= gx <= wx1 and wy0 <= gy <= wy1):
            raise ConfigError(f"scenario.goal {[gx, gy]} lies outside scenario.world {self.world}")
        if self.start is not None:
            self.check_starts(torch.tensor([self.start], dtype=torch.float32), key="scenario.start")

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Scenario:
        """Build from the ``scenario`` config group (SPEC section 9 key names)."""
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
        start = cfg.get("start")
        return cls(
            name=str(cfg.get("name", "custom")),
            zones=zones,
            goal=_pair(cfg["goal"], "scenario.goal"),
            goal_radius=float(cfg.get("goal_radius", 20.0)),
            start_region=_box(cfg.get("start_region", ((-500, 500), (-500, 500))), "scenario.start_region"),
            world=_box(cfg.get("world", ((-750, 750), (-750, 750))), "scenario.world"),
            start=None if start is None else _pair(start, "scenario.start"),
            start_spread=float(cfg.get("start_spread", 0.0) or 0.0),
        )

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


def _zones_overlap(zones) -> bool:
    for i in range(len(zones)):
        for j in range(i + 1, len(zones)):
            (ax, ay, ar), (bx, by, br) = zones[i], zones[j]
            if math.hypot(ax - bx, ay - by) < ar + br:
                return True
    return False
