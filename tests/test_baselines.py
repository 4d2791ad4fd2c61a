"""The reference solutions (SPEC section 8): tangent-graph shortest path and pseudo-spectral planner."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pathrl.baselines import ShortestPath, TangentGraph, shortest_path
from pathrl.config import load_group
from pathrl.errors import ConfigError
from pathrl.geometry import segment_hits_circle
from pathrl.scenario import Scenario

torch.set_num_threads(1)

R = 240.0


@pytest.fixture(scope="module")
def single() -> Scenario:
    return Scenario.from_config(load_group("scenario", "single"))


@pytest.fixture(scope="module")
def triple() -> Scenario:
    return Scenario.from_config(load_group("scenario", "triple"))


def _enters(path: np.ndarray, scenario: Scenario, rel_tol: float = 0.0) -> bool:
    """Any segment of the polyline comes within (1 - rel_tol) r of a zone centre."""
    a = torch.as_tensor(path[:-1], dtype=torch.float64)
    b = torch.as_tensor(path[1:], dtype=torch.float64)
    c = scenario.centers.double()
    r = scenario.radii.double() * (1.0 - rel_tol)
    return bool(segment_hits_circle(a, b, c, r).any())


def _polyline_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum())


# --------------------------------------------------------------------------- tangent graph
@pytest.mark.parametrize("start, expected", [((-600.0, -400.0), 400.0), ((400.0, -400.0), 600.0)])
def test_line_of_sight_is_euclidean(single, start, expected):
    p = shortest_path(start, single)
    assert isinstance(p, ShortestPath) and p.feasible
    assert p.length == pytest.approx(expected, abs=1e-9)
    np.testing.assert_allclose(p.waypoints, [start, single.goal])
    assert p.length_to_goal_disc == pytest.approx(expected - single.goal_radius)


def test_directly_behind_the_zone_by_hand():
    # start (0, 400), goal (0, -400), zone r 240 at the origin: two tangents of
    # sqrt(400^2 - 240^2) = 320, the tangent points at acos(240/400) from the axis,
    # so the arc spans pi - 2 acos(0.6)
    sc = Scenario(name="axis", zones=[(0.0, 0.0, R)], goal=(0.0, -400.0))
    expected = 2 * 320.0 + R * (math.pi - 2 * math.acos(0.6))
    p = TangentGraph(sc).query((0.0, 400.0))
    assert p.length == pytest.approx(expected, rel=1e-12)
    assert p.length == pytest.approx(948.8805, abs=1e-3)


def test_single_scenario_behind_the_zone_by_hand(single):
    # (200, 400) lies on the line from the goal (-200, -400) through the centre, as far out:
    # d = sqrt(200000) on both sides
    d = math.sqrt(200000.0)
    expected = 2 * math.sqrt(d * d - R * R) + R * (math.pi - 2 * math.acos(R / d))
    assert shortest_path((200.0, 400.0), single).length == pytest.approx(expected, rel=1e-12)


def test_single_scenario_from_400_400_by_hand(single):
    # start at angle 45 deg (d_s = 400 sqrt 2), goal at atan2(-400, -200) (d_g = sqrt 200000);
    # going clockwise the start's and the goal's tangent points are acos(r/d) short of their rays
    ds, dg = 400.0 * math.sqrt(2.0), math.sqrt(200000.0)
    sep = math.radians(45.0) - math.atan2(-400.0, -200.0)  # clockwise angle between the rays
    arc = sep - math.acos(R / ds) - math.acos(R / dg)
    expected = math.sqrt(ds**2 - R**2) + math.sqrt(dg**2 - R**2) + R * arc
    assert shortest_path((400.0, 400.0), single).length == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(1053.4975, abs=1e-3)


def test_start_on_the_circle(single):
    # (-240, 0) sits on the circle; the straight line to the goal dips inside, so the
    # path follows the arc from 180 deg to the goal's tangent point, then the tangent
    dg = math.sqrt(200000.0)
    tangent_angle = math.atan2(-400.0, -200.0) - math.acos(R / dg) + 2 * math.pi  # ~185.9 deg
    expected = R * (tangent_angle - math.pi) + math.sqrt(dg**2 - R**2)
    p = shortest_path((-R, 0.0), single)
    assert p.length == pytest.approx(expected, rel=1e-9)
    assert not _enters(p.waypoints, single, rel_tol=1e-6)
    # a hair outside and a hair inside (within the tolerance) give the same length
    assert shortest_path((-R - 1e-9, 0.0), single).length == pytest.approx(expected, rel=1e-9)
    assert shortest_path((-R + 1e-7, 0.0), single).length == pytest.approx(expected, rel=1e-7)


def test_start_at_the_goal(single):
    p = shortest_path(single.goal, single)
    assert p.length == 0.0 and p.length_to_goal_disc == 0.0


def test_start_inside_a_zone_is_a_config_error(single):
    with pytest.raises(ConfigError, match=r"start \[10\.0, 20\.0\] lies inside no-go zone 0") as err:
        shortest_path((10.0, 20.0), single)
    assert "\n" not in str(err.value)


def test_triple_from_400_400(triple, single):
    g = TangentGraph(triple)
    p = g.query((400.0, 400.0))
    euclid = math.hypot(400.0 - triple.goal[0], 400.0 - triple.goal[1])
    assert p.feasible and math.isfinite(p.length)
    assert p.length >= euclid
    assert p.length >= shortest_path((400.0, 400.0), single).length - 1e-9  # more zones: never shorter
    assert not _enters(p.waypoints, triple, rel_tol=1e-6)
    np.testing.assert_allclose(p.waypoints[0], (400.0, 400.0))
    np.testing.assert_allclose(p.waypoints[-1], triple.goal)
    # the polygon that stands in for the arcs follows the circles: length within 1e-4
    assert _polyline_length(p.waypoints) == pytest.approx(p.length, rel=1e-4)
    assert _polyline_length(p.waypoints) >= p.length - 1e-9


def test_waypoints_densely_follow_the_arcs(single):
    p = shortest_path((200.0, 400.0), single)
    wp = p.waypoints
    assert len(wp) > 30
    gaps = np.linalg.norm(np.diff(wp, axis=0), axis=-1)
    on_arc = np.abs(np.linalg.norm(wp, axis=-1) - R) < 0.1
    assert on_arc.sum() > 30
    assert gaps[1:-1].max() <= 5.0 + 1e-9  # between the two tangent segments: pieces of <= 5 units


def _sampled_visibility_length(sc: Scenario, start, m: int = 240) -> float:
    """Shortest path through points sampled just outside the circles (an upper bound that converges)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from pathrl.baselines.tangent_graph import _segments_free

    c = np.array([z[:2] for z in sc.zones])
    r = np.array([z[2] for z in sc.zones])
    a = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    pts = [np.asarray(start, float), np.asarray(sc.goal, float)]
    for ci, ri in zip(c, r):
        ring = ci + 1.0005 * ri * np.stack((np.cos(a), np.sin(a)), -1)
        pts.extend(ring[(np.linalg.norm(ring[:, None] - c[None], axis=-1) >= r).all(1)])
    p = np.array(pts)
    i, j = np.triu_indices(len(p), 1)
    free = _segments_free(p[i], p[j], c, r)
    w = np.linalg.norm(p[i] - p[j], axis=-1)
    mat = csr_matrix((w[free], (i[free], j[free])), shape=(len(p), len(p)))
    return float(dijkstra(mat, directed=False, indices=0)[1])


def test_overlapping_zones_against_a_sampled_visibility_graph():
    # two overlapping zones form a wall (arcs inside the other zone must be dropped)
    sc = Scenario(
        name="wall", zones=[(0.0, 0.0, 150.0), (180.0, 60.0, 120.0), (-200.0, 300.0, 80.0)], goal=(50.0, -400.0)
    )
    g = TangentGraph(sc)
    for start in ((60.0, 400.0), (400.0, 100.0), (-350.0, 150.0)):
        p = g.query(start)
        ref = _sampled_visibility_length(sc, start)
        assert p.length <= ref + 1e-9
        assert p.length == pytest.approx(ref, rel=2e-3)
        assert not _enters(p.waypoints, sc, rel_tol=1e-6)


def test_walled_in_start_is_infeasible():
    # four overlapping zones around the start: no path
    ring = [(150.0 * math.cos(k * math.pi / 2), 150.0 * math.sin(k * math.pi / 2), 120.0) for k in range(4)]
    sc = Scenario(name="cage", zones=ring, goal=(0.0, -500.0))
    p = TangentGraph(sc).query((0.0, 0.0))
    assert not p.feasible and p.length == math.inf


# --------------------------------------------------------------------------- pseudo-spectral
@pytest.fixture(scope="module")
def planner_single(single):
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

    return PseudoSpectralPlanner(single)


@pytest.mark.parametrize("start", [(400.0, 400.0), (200.0, 400.0), (-400.0, 450.0)])
def test_pseudo_spectral_single_close_to_the_tangent_graph(planner_single, single, start):
    res = planner_single.solve(start)
    tg = shortest_path(start, single).length
    assert res.success, res.status
    assert not res.enters_zone and not _enters(res.path, single)
    np.testing.assert_allclose(res.path[0], start, atol=1e-9)
    np.testing.assert_allclose(res.path[-1], single.goal, atol=1e-6)
    assert res.length >= tg * (1 - 1e-6)  # the tangent graph is the lower bound
    assert res.path_length >= tg * (1 - 1e-6)
    assert res.length <= tg * 1.01
    assert np.abs(res.controls).max() <= planner_single.max_rate * (1 + 1e-6)
    assert res.resim_error < 1.0
    assert res.guess_length == pytest.approx(tg)


def test_pseudo_spectral_builds_once(planner_single):
    solver = planner_single._solver
    planner_single.solve((-480.0, -100.0))
    planner_single.solve((0.0, 480.0))
    assert planner_single.builds == 1 and planner_single._solver is solver


def test_pseudo_spectral_given_initial_heading(planner_single, single):
    free = planner_single.solve((400.0, 400.0))
    fixed = planner_single.solve((400.0, 400.0), heading0=0.0)  # due east: away from the goal
    assert fixed.success, fixed.status
    assert fixed.headings[0] == pytest.approx(0.0, abs=1e-9)
    assert fixed.length >= free.length - 1e-6
    assert not _enters(fixed.path, single)


def test_pseudo_spectral_triple_from_400_400(triple):
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

    res = PseudoSpectralPlanner(triple).solve((400.0, 400.0))
    tg = shortest_path((400.0, 400.0), triple).length
    assert res.success, res.status
    assert not _enters(res.path, triple)
    assert tg * (1 - 1e-6) <= res.length <= tg * 1.01


def test_pseudo_spectral_bad_starts(planner_single):
    with pytest.raises(ConfigError, match="start .* inside no-go zone 0"):
        planner_single.solve((0.0, 0.0))
    with pytest.raises(ConfigError, match="start .* outside scenario.world"):
        planner_single.solve((900.0, 0.0))


def test_pseudo_spectral_start_on_a_circle(planner_single, single):
    # the inflated keep-out radius cannot hold at the start itself: the first chord must point outwards
    start = (R * math.cos(math.pi / 4), R * math.sin(math.pi / 4))
    res = planner_single.solve(start)
    assert res.success, res.status
    assert not _enters(res.path, single, rel_tol=1e-12)
    assert res.length >= shortest_path(start, single).length * (1 - 1e-6)
