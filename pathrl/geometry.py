"""Plane geometry for circular no-go zones, batched over the first dimension.

Everything here takes and returns plain tensors (no Hydra, no TorchRL), so the
environment, the rewards, the baselines and the tests share one definition.

Shapes: ``N`` points or segments, ``Z`` zones. Points are ``[N, 2]``; zone
centres ``[Z, 2]``; radii ``[Z]``.
"""

from __future__ import annotations

import math

import torch

__all__ = [
    "aim_past",
    "tangent_points",
    "segment_circle_distance",
    "segment_hits_circle",
    "segment_entry_fraction",
    "point_segment_distance",
    "segment_point_dist2",
    "smart_heading",
    "wrap_angle",
]


def wrap_angle(phi: torch.Tensor) -> torch.Tensor:
    """Wrap angles to ``(-pi, pi]``."""
    wrapped = torch.remainder(phi + math.pi, 2 * math.pi) - math.pi
    # remainder maps +pi to -pi; the interval is closed at +pi
    return torch.where(wrapped == -math.pi, math.pi, wrapped)


def tangent_points(p0: torch.Tensor, center: torch.Tensor, radius) -> tuple[torch.Tensor, torch.Tensor]:
    """The two points where lines from ``p0`` touch a circle (paper eq. generalTangetPoints).

    ``P = C + (r^2/d^2)(P0 - C) +/- (r/d^2) sqrt(d^2 - r^2) [-(y0 - yc), x0 - xc]``
    with ``d = |P0 - C|``. Points inside the circle (``d < r``) have no tangent:
    their result is NaN.

    Args:
        p0: start points, ``[N, 2]``.
        center: circle centre, ``[2]`` or ``[N, 2]``.
        radius: circle radius, a float or ``[N]``.

    Returns:
        ``(P1, P2)``, each ``[N, 2]``; ``P1`` takes the ``+`` sign.

    Examples:
        >>> p1, p2 = tangent_points(torch.tensor([[400., 400.]]), torch.zeros(2), 240.)
        >>> [round(v, 2) for v in p1[0].tolist()], [round(v, 2) for v in p2[0].tolist()]
        ([-81.67, 225.67], [225.67, -81.67])
    """
    p0 = torch.as_tensor(p0)
    center = torch.as_tensor(center, dtype=p0.dtype).expand_as(p0)
    r = torch.as_tensor(radius, dtype=p0.dtype)
    rel = p0 - center
    d2 = (rel * rel).sum(-1)
    r = r.expand_as(d2)
    perp = torch.stack((-rel[:, 1], rel[:, 0]), dim=-1)
    base = center + (r * r / d2).unsqueeze(-1) * rel
    off = (r / d2 * torch.sqrt(d2 - r * r)).unsqueeze(-1) * perp
    return base + off, base - off


def _closest(a: torch.Tensor, b: torch.Tensor, centers: torch.Tensor):
    """Per segment ``a[n] -> b[n]`` and centre ``z``: the closest fraction and the offset to it.

    Works on the x and y components separately (``[N, Z]`` each): on CPU a reduction
    over a last dimension of size 2 costs more than the arithmetic.
    Returns ``(u, ex, ey, proj, len2, acx, acy)``: ``u in [0, 1]`` the fraction of the
    closest point, ``(ex, ey)`` the vector from it to the centre, ``proj`` the unclamped
    fraction, ``len2`` the squared length ``[N, 1]``, ``(acx, acy)`` the vector ``a -> centre``.
    """
    abx = (b[:, 0] - a[:, 0]).unsqueeze(1)  # [N, 1]
    aby = (b[:, 1] - a[:, 1]).unsqueeze(1)
    acx = centers[:, 0].unsqueeze(0) - a[:, 0].unsqueeze(1)  # [N, Z]
    acy = centers[:, 1].unsqueeze(0) - a[:, 1].unsqueeze(1)
    len2 = (abx * abx + aby * aby).clamp_min(1e-12)
    proj = (acx * abx + acy * aby) / len2
    u = proj.clamp(0.0, 1.0)
    return u, acx - u * abx, acy - u * aby, proj, len2, acx, acy


def segment_circle_distance(a: torch.Tensor, b: torch.Tensor, centers: torch.Tensor) -> torch.Tensor:
    """Distance from each segment ``a[n] -> b[n]`` to each centre, ``[N, Z]``."""
    _, ex, ey, *_ = _closest(a, b, centers)
    return torch.hypot(ex, ey)


def point_segment_distance(a: torch.Tensor, b: torch.Tensor, point: torch.Tensor) -> torch.Tensor:
    """Distance from each segment ``a[n] -> b[n]`` to one point ``[2]``, ``[N]``."""
    return segment_circle_distance(a, b, point.reshape(1, 2)).squeeze(-1)


def segment_point_dist2(x1, y1, dx, dy, inv_len2, cx, cy) -> torch.Tensor:
    """Squared distance from each segment ``(x1 - dx, y1 - dy) -> (x1, y1)`` to the point ``(cx, cy)``, ``[N]``.

    The form of a vehicle step (:mod:`pathrl.dynamics`): the segment given by its end point and its
    displacement, ``[N]`` component tensors, ``cx``, ``cy`` floats. ``inv_len2`` is ``1 / (dx^2 + dy^2)``
    (a float for steps of one length, or ``[N]``). The closest point is ``P1 - s (dx, dy)``,
    ``s = clamp((P1 - C) . (dx, dy) / len^2, 0, 1)``. :func:`segment_circle_distance` measures the same
    distance from the segment's start, in another order of operations (it agrees to rounding).

    Examples:
        >>> d2 = segment_point_dist2(torch.tensor([5.0]), torch.tensor([3.0]), torch.tensor([10.0]),
        ...                          torch.tensor([0.0]), 0.01, 0.0, 0.0)
        >>> d2.tolist()  # (-5, 3) -> (5, 3) passes (0, 0) at 3
        [9.0]
    """
    ex, ey = x1 - cx, y1 - cy
    s = torch.mul(ex, dx).addcmul_(ey, dy).mul_(inv_len2).clamp_(0.0, 1.0)
    fx, fy = torch.addcmul(ex, s, dx, value=-1.0), torch.addcmul(ey, s, dy, value=-1.0)
    return fx.mul_(fx).addcmul_(fy, fy)


def segment_hits_circle(a: torch.Tensor, b: torch.Tensor, centers: torch.Tensor, radii: torch.Tensor) -> torch.Tensor:
    """Whether segment ``a[n] -> b[n]`` comes strictly within zone ``z``'s radius, ``[N, Z]`` bool.

    The whole segment is tested, not only its end points: a 10-unit step can
    clip a circle between them.
    """
    return segment_circle_distance(a, b, centers) < radii


def segment_entry_fraction(
    a: torch.Tensor, b: torch.Tensor, centers: torch.Tensor, radii: torch.Tensor
) -> torch.Tensor:
    """Fraction along ``a -> b`` where the segment first enters each circle, ``[N, Z]``.

    ``inf`` where the segment does not enter the circle. Used to find the first
    zone a straight line meets.
    """
    _, ex, ey, proj, len2, acx, acy = _closest(a, b, centers)
    hits = torch.hypot(ex, ey) < radii  # as segment_hits_circle
    dist2 = acx * acx + acy * acy - proj * proj * len2  # squared distance from the centre to the line
    half = torch.sqrt((radii * radii - dist2).clamp_min(0.0) / len2)
    entry = (proj - half).clamp_min(0.0)
    return torch.where(hits, entry, math.inf)


def smart_heading(
    p0: torch.Tensor,
    goal: torch.Tensor,
    centers: torch.Tensor,
    radii: torch.Tensor,
    inflate: float = 1.05,
) -> torch.Tensor:
    """The paper's smart initial heading (eqs. phi0a, phi0b, generalTangetPoints), ``[N]`` rad.

    If the segment start -> goal crosses no zone, head straight at the goal
    (``atan2``, not the paper's ``tan^-1(dy/dx)``, which points half the starts
    backwards). Otherwise take the first zone that segment enters, the two
    tangent points of that zone and head at the one nearer the goal. The zone's
    radius is inflated by ``inflate`` (capped just below the start's distance)
    so that flying the heading does not graze the circle (SPEC section 5).

    The tangent points are those of :func:`tangent_points`, taken in angle form (fewer
    operations): seen from ``P0`` they lie at ``theta_c -/+ asin(r / d)``, ``theta_c``
    the direction to the centre, ``P1`` (the ``+`` sign) at ``theta_c - asin(r / d)``.
    Both are ``sqrt(d^2 - r^2)`` away, so the one nearer the goal is the one whose
    direction is nearer the goal's: ``P1`` when the centre lies at or to the left of the
    line to the goal, else ``P2``.

    Args:
        p0: start points ``[N, 2]``.
        goal: destination ``[2]``.
        centers: zone centres ``[Z, 2]``.
        radii: zone radii ``[Z]``.
        inflate: factor on the radius of the circle that is aimed past.

    Returns:
        headings ``[N]`` in ``(-pi, pi]``.

    Examples:
        >>> h = smart_heading(torch.tensor([[0., 500.]]), torch.tensor([0., -500.]),
        ...                   torch.zeros(1, 2), torch.tensor([240.]), inflate=1.0)
        >>> round(math.degrees(h.item()), 2)  # both tangent points equally near: P1
        -118.69
    """
    p0 = torch.as_tensor(p0)
    goal = torch.as_tensor(goal, dtype=p0.dtype)
    x0, y0 = p0[:, 0], p0[:, 1]
    direct = torch.atan2(goal[1] - y0, goal[0] - x0)
    if centers.numel() == 0:
        return wrap_angle(direct)
    centers, radii = centers.to(p0), radii.to(p0)
    if centers.shape[0] == 1:  # one zone: whether the segment crosses it is all we need
        crosses = segment_hits_circle(p0, goal.expand_as(p0), centers, radii)[:, 0]
        cx, cy, r = centers[0, 0], centers[0, 1], radii[0]
    else:
        entry = segment_entry_fraction(p0, goal.expand_as(p0), centers, radii)  # [N, Z]
        first_entry, first = entry.min(dim=-1)
        crosses = torch.isfinite(first_entry)
        cx, cy, r = centers[first, 0], centers[first, 1], radii[first]
    return aim_past(x0, y0, cx, cy, r, direct, crosses, inflate)


def aim_past(x0, y0, cx, cy, r, direct, crosses, inflate: float) -> torch.Tensor:
    """The smart heading's last step (:func:`smart_heading`), ``[N]`` rad: from ``(x0, y0)``, the tangent
    direction past the circle ``(cx, cy)`` of radius ``r * inflate`` (capped just below its distance) nearer the
    goal's ``direct`` direction where ``crosses``, else ``direct``."""
    vx, vy = cx - x0, cy - y0
    d = torch.hypot(vx, vy)
    r_aim = torch.minimum(r * inflate, d * (1.0 - 1e-6))
    half = torch.asin((r_aim / d).clamp(max=1.0))
    toward = torch.atan2(vy, vx)
    # P1 (at toward - half) is nearer the goal iff |delta - half| <= |delta + half|, i.e. delta >= 0,
    # with delta the angle from the goal's direction to the centre's (|delta| <= pi/2 when crossing)
    delta = wrap_angle(toward - direct)
    around = torch.where(delta >= 0, toward - half, toward + half)
    return wrap_angle(torch.where(crosses, around, direct))
