"""Plane geometry: tangent points, segment-circle tests, the smart heading, angle wrapping.

Expected numbers are worked out by hand in the comments, or by plain ``math``
(an independent path: no call to the function under test).
"""

import math

import pytest
import torch

from pathrl.geometry import (
    point_segment_distance,
    segment_circle_distance,
    segment_entry_fraction,
    segment_hits_circle,
    smart_heading,
    tangent_points,
    wrap_angle,
)


def t(*rows):
    return torch.tensor(rows, dtype=torch.float64)


# ---------------------------------------------------------------- tangent points
def test_tangent_points_hand_values():
    # P0 = (400, 400), C = (0, 0), r = 240 (SPEC section 5):
    #   d^2 = 400^2 + 400^2 = 320000, r^2 / d^2 = 57600 / 320000 = 0.18
    #   base = C + 0.18 * (400, 400) = (72, 72)
    #   (r / d^2) sqrt(d^2 - r^2) = (240 / 320000) * sqrt(262400) = 0.00075 * 512.2499 = 0.3841874
    #   offset = 0.3841874 * [-(400 - 0), 400 - 0] = (-153.675, 153.675)
    #   P1 = base + offset = (-81.675, 225.675), P2 = base - offset = (225.675, -81.675)
    p1, p2 = tangent_points(t([400.0, 400.0]), torch.zeros(2, dtype=torch.float64), 240.0)
    assert p1[0].tolist() == pytest.approx([-81.675, 225.675], abs=1e-3)
    assert p2[0].tolist() == pytest.approx([225.675, -81.675], abs=1e-3)


def test_tangent_points_lie_on_circle_and_touch_it():
    gen = torch.Generator().manual_seed(0)
    center = t([30.0, -50.0])[0]
    radius = 120.0
    angle = torch.rand(200, generator=gen, dtype=torch.float64) * 2 * math.pi
    dist = radius * (1.01 + 4 * torch.rand(200, generator=gen, dtype=torch.float64))
    p0 = center + dist.unsqueeze(-1) * torch.stack((angle.cos(), angle.sin()), -1)
    for p in tangent_points(p0, center, radius):
        # on the circle: |P - C| = r; a tangent: the radius is perpendicular to P - P0
        assert torch.allclose(
            torch.linalg.vector_norm(p - center, dim=-1), torch.full((200,), radius, dtype=torch.float64)
        )
        assert ((p - center) * (p - p0)).sum(-1).abs().max() < 1e-8


def test_tangent_points_from_inside_are_nan():
    p1, p2 = tangent_points(t([10.0, 0.0]), torch.zeros(2, dtype=torch.float64), 240.0)
    assert torch.isnan(p1).all() and torch.isnan(p2).all()


# ---------------------------------------------------------------- segments
def test_segment_that_clips_a_circle_between_its_end_points_hits_it():
    # circle (0, 0) r 5; segment (-6, 4) -> (6, 4): both ends are sqrt(36 + 16) = 7.21 away,
    # its middle (0, 4) is 4 away, so the segment enters the circle.
    a, b, c, r = t([-6.0, 4.0]), t([6.0, 4.0]), t([0.0, 0.0]), t(5.0)
    assert segment_circle_distance(a, b, c).item() == pytest.approx(4.0)
    assert segment_hits_circle(a, b, c, r).item()
    # the same segment 6 above the centre misses
    assert not segment_hits_circle(t([-6.0, 6.0]), t([6.0, 6.0]), c, r).item()


def test_segment_distance_when_the_closest_point_is_an_end_point():
    # segment (10, 0) -> (20, 0), centre (0, 0): the nearest point is the end (10, 0)
    assert segment_circle_distance(t([10.0, 0.0]), t([20.0, 0.0]), t([0.0, 0.0])).item() == pytest.approx(10.0)
    # to the point (15, 3): foot (15, 0), distance 3
    assert point_segment_distance(t([10.0, 0.0]), t([20.0, 0.0]), t([15.0, 3.0])[0]).item() == pytest.approx(3.0)
    # a zero-length segment is a point
    assert point_segment_distance(t([3.0, 4.0]), t([3.0, 4.0]), t([0.0, 0.0])[0]).item() == pytest.approx(5.0)


def test_segment_circle_distance_batches_over_segments_and_zones():
    a = t([-6.0, 4.0], [100.0, 0.0])
    b = t([6.0, 4.0], [110.0, 0.0])
    centers = t([0.0, 0.0], [105.0, 7.0])
    d = segment_circle_distance(a, b, centers)
    # rows: segments; columns: centres. (-6,4)->(6,4) to (105,7): nearest end (6,4): hypot(99, 3)
    expected = [[4.0, math.hypot(99.0, 3.0)], [100.0, 7.0]]
    assert d.tolist() == [pytest.approx(row) for row in expected]


def test_segment_entry_fraction_finds_where_the_line_enters():
    # (-500, 0) -> (500, 0) enters the circle (0, 0) r 240 at x = -240: fraction 260 / 1000
    # and the circle (300, 0) r 100 at x = 200: fraction 700 / 1000; it misses (0, 300) r 100
    centers = t([0.0, 0.0], [300.0, 0.0], [0.0, 300.0])
    radii = torch.tensor([240.0, 100.0, 100.0], dtype=torch.float64)
    f = segment_entry_fraction(t([-500.0, 0.0]), t([500.0, 0.0]), centers, radii)
    assert f[0, 0].item() == pytest.approx(0.26)
    assert f[0, 1].item() == pytest.approx(0.70)
    assert math.isinf(f[0, 2].item())


# ---------------------------------------------------------------- smart heading
GOAL = t([-200.0, -400.0])[0]
ZONE_C = t([0.0, 0.0])
ZONE_R = torch.tensor([240.0], dtype=torch.float64)


def test_smart_heading_points_at_the_tangent_point_nearer_the_goal():
    # From (400, 400) the segment to the goal (-200, -400) crosses the zone (it passes
    # |400 * 0.8 - 400 * 0.6| = 80 from the centre). Tangent points (test above):
    #   P1 (-81.675, 225.675): |P1 - goal| = hypot(118.3, 625.7) = 636.8
    #   P2 (225.675, -81.675): |P2 - goal| = hypot(425.7, 318.3) = 531.5  <- nearer
    # heading at P2: atan2(-81.675 - 400, 225.675 - 400) = atan2(-481.675, -174.325)
    h = smart_heading(t([400.0, 400.0]), GOAL, ZONE_C, ZONE_R, inflate=1.0)
    assert h.item() == pytest.approx(math.atan2(-481.675, -174.325), abs=1e-5)


def test_smart_heading_is_straight_at_the_goal_when_the_line_is_clear():
    # (-500, -500) -> (-200, -400) passes no nearer than |(-200, -400)| = 447 > 240 to the centre
    h = smart_heading(t([-500.0, -500.0], [600.0, -400.0]), GOAL, ZONE_C, ZONE_R)
    assert h.tolist() == pytest.approx([math.atan2(100.0, 300.0), math.atan2(0.0, -800.0)])


def test_smart_heading_without_zones_is_straight_at_the_goal():
    h = smart_heading(t([0.0, 0.0]), GOAL, torch.zeros(0, 2), torch.zeros(0))
    assert h.item() == pytest.approx(math.atan2(-400.0, -200.0))


def test_smart_heading_uses_the_first_zone_the_line_meets():
    # start (-1000, 0), goal (1000, -1); zones (-300, 0) r 100 and (300, 0) r 100 both cross the line.
    # The tangent from the start to the first zone leaves at asin(r / d) = asin(100 / 700) from
    # the line to its centre (to the second it would be asin(100 / 1300)); the goal is a hair below
    # the axis, so the lower tangent point is nearer: heading -asin(1/7).
    centers = t([-300.0, 0.0], [300.0, 0.0])
    radii = torch.tensor([100.0, 100.0], dtype=torch.float64)
    h = smart_heading(t([-1000.0, 0.0]), t([1000.0, -1.0])[0], centers, radii, inflate=1.0)
    assert h.item() == pytest.approx(-math.asin(100.0 / 700.0), abs=1e-6)


def test_smart_heading_with_inflation_clears_the_zone():
    # flown straight, the inflated heading passes outside the real radius (SPEC section 5)
    starts = t([400.0, 400.0], [0.0, 480.0], [450.0, -50.0], [-480.0, 300.0])
    h = smart_heading(starts, GOAL, ZONE_C, ZONE_R, inflate=1.05)
    ray_end = starts + 2000.0 * torch.stack((h.cos(), h.sin()), -1)
    d = segment_circle_distance(starts, ray_end, ZONE_C)[:, 0]
    assert (d > 240.0).all()
    # and the inflated radius 252 is what it touches: for the first start, sin(angle) = 252 / |P0|
    angle_to_centre = math.atan2(-400.0, -400.0)
    assert abs(wrap_angle(h[:1] - angle_to_centre).item()) == pytest.approx(math.asin(252.0 / math.hypot(400, 400)))


def ref_smart_heading(p0, goal, zones, inflate):
    """Plain-Python smart heading: first zone the segment enters, paper's tangent formula, nearer point."""
    (x0, y0), (gx, gy) = p0, goal
    ux, uy = gx - x0, gy - y0
    len2 = ux * ux + uy * uy
    first, first_entry = None, math.inf
    for cx, cy, r in zones:
        ax, ay = cx - x0, cy - y0
        proj = (ax * ux + ay * uy) / len2
        u = min(1.0, max(0.0, proj))
        if math.hypot(ax - u * ux, ay - u * uy) < r:
            line2 = ax * ax + ay * ay - proj * proj * len2
            entry = max(0.0, proj - math.sqrt(max(0.0, r * r - line2) / len2))
            if entry < first_entry:
                first, first_entry = (cx, cy, r), entry
    if first is None:
        return math.atan2(uy, ux)
    cx, cy, r = first
    d2 = (x0 - cx) ** 2 + (y0 - cy) ** 2
    r = min(r * inflate, math.sqrt(d2) * (1 - 1e-6))
    k, m = r * r / d2, r / d2 * math.sqrt(d2 - r * r)
    px, py = -(y0 - cy), x0 - cx
    t1 = (cx + k * (x0 - cx) + m * px, cy + k * (y0 - cy) + m * py)
    t2 = (cx + k * (x0 - cx) - m * px, cy + k * (y0 - cy) - m * py)
    t = t1 if math.hypot(t1[0] - gx, t1[1] - gy) <= math.hypot(t2[0] - gx, t2[1] - gy) else t2
    return math.atan2(t[1] - y0, t[0] - x0)


@pytest.mark.parametrize("inflate", [1.0, 1.05])
@pytest.mark.parametrize(
    "zones",
    [[(0.0, 0.0, 240.0)], [(0.0, 0.0, 240.0), (200.0, -400.0, 150.0), (-300.0, 200.0, 100.0)]],
    ids=["single", "triple"],
)
def test_smart_heading_matches_a_plain_python_version(zones, inflate):
    gen = torch.Generator().manual_seed(1)
    starts = (torch.rand(3000, 2, generator=gen, dtype=torch.float64) - 0.5) * 1000
    inside = torch.zeros(3000, dtype=torch.bool)
    for cx, cy, r in zones:
        inside |= torch.hypot(starts[:, 0] - cx, starts[:, 1] - cy) < r
    starts = starts[~inside]
    centers = torch.tensor([z[:2] for z in zones], dtype=torch.float64)
    radii = torch.tensor([z[2] for z in zones], dtype=torch.float64)
    got = smart_heading(starts, GOAL, centers, radii, inflate=inflate)
    ref = torch.tensor(
        [ref_smart_heading(p, (-200.0, -400.0), zones, inflate) for p in starts.tolist()], dtype=torch.float64
    )
    assert wrap_angle(got - ref).abs().max() < 1e-6
    assert ((got > -math.pi) & (got <= math.pi)).all()


# ---------------------------------------------------------------- angles
def test_wrap_angle_hand_values():
    x = t(0.0, math.pi, -math.pi, 1.5 * math.pi, -1.5 * math.pi, 7.0, -7.0)
    # pi stays, -pi becomes pi (the interval is (-pi, pi]); 3pi/2 -> -pi/2; 7 -> 7 - 2pi
    expected = [0.0, math.pi, math.pi, -0.5 * math.pi, 0.5 * math.pi, 7.0 - 2 * math.pi, -7.0 + 2 * math.pi]
    assert wrap_angle(x).tolist() == pytest.approx(expected)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_wrap_angle_range_and_equivalence(dtype):
    gen = torch.Generator().manual_seed(0)
    x = (torch.rand(10_000, generator=gen, dtype=torch.float64) - 0.5) * 40
    x = torch.cat((x, torch.tensor([-math.pi, math.pi, 3 * math.pi, -3 * math.pi], dtype=torch.float64))).to(dtype)
    w = wrap_angle(x)
    pi = torch.tensor(math.pi, dtype=dtype)
    assert ((w > -pi) & (w <= pi)).all()
    # same direction: cos and sin are unchanged
    assert torch.allclose(w.cos(), x.cos(), atol=1e-4) and torch.allclose(w.sin(), x.sin(), atol=1e-4)
