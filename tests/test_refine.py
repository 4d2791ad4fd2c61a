"""refine=ocp (pathrl.plan.refine): the policy's flown path seeds the minimum-time solve, the heading fixed.

The policy is tests/data/refine_single (the default single-zone run, seed 0: 99.95 % coverage; its config and
policy.pt2 only). The refined paths are checked here independently of the solver's own constraints: 20 points
per node segment against every zone, the length against the tangent-graph bound and the flown length.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from pathrl.baselines.tangent_graph import TangentGraph
from pathrl.errors import ConfigError
from pathrl.plan import Planner, plan

RUN = Path(__file__).parent / "data" / "refine_single"

# found with benchmarks/refine_search.py run=tests/data/refine_single: 25 units from the zone (r = 240), heading
# 64 deg, ~33 deg off its centre: the tangent-graph seed's solve reports a local infeasibility, the policy's
# flown path (352.7 units to the goal disc) seeds a solve that succeeds
INTO_ZONE = ([-183.7, -212.5], 64.0)


@pytest.fixture(scope="module")
def planner():
    torch.set_num_threads(1)
    return Planner.from_run(RUN, backend="numpy")  # the env's rules in Python floats: no torch.export load


def enters_zone(path: np.ndarray, zones, per_segment: int = 20) -> bool:
    """Any of ``per_segment`` points on each segment of ``path`` closer to a centre than ``r (1 - 1e-6)``."""
    f = np.linspace(0.0, 1.0, per_segment + 1)[:, None, None]
    pts = (path[:-1][None] * (1 - f) + path[1:][None] * f).reshape(-1, 2)
    return any(bool((np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) < r * (1 - 1e-6)).any()) for cx, cy, r in zones)


def polyline(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum())


def check_refined(r, i: int, zones, goal, bound: float) -> None:
    path = r.paths[i]
    assert not enters_zone(path, zones)
    assert np.allclose(path[0], r.plan.starts[i]) and np.allclose(path[-1], goal)
    # V T is at least the node polyline (chords) and at least the turn-free shortest path
    assert r.lengths[i] >= bound * (1 - 1e-4)
    assert r.lengths[i] >= polyline(path) * (1 - 1e-6)
    # the first chord leaves along the fixed heading: within half the turn bound over one node interval
    h = r.times[i] / (path.shape[0] - 1)
    d = path[1] - path[0]
    off = abs(math.remainder(math.atan2(d[1], d[0]) - r.headings0[i], 2 * math.pi))
    assert off <= 0.5 * math.radians(60.0) * h + 1e-3


def test_policy_seed_solves_a_start_heading_into_the_zone_where_the_tangent_seed_fails(planner):
    start, deg = INTO_ZONE
    h0 = math.radians(deg)
    ps = planner.pseudo_spectral()
    today = ps.solve(start, h0)  # today's seed: the tangent-graph path
    assert not today.success and today.seed == "tangent"
    r = planner.refine([start], headings0=h0, seeds=("policy",))
    assert r.plan.outcomes == ["success"]
    assert r.success.tolist() == [True] and r.seeds == ["policy"] and r.status == ["Solve_Succeeded"]
    sc = planner.scenario
    bound = TangentGraph(sc).query(np.array(start)).length
    assert bound == pytest.approx(r.bounds[0])
    # the bound by hand: the goal is in sight (the segment's closest point to the centre is 243.6 > 240 away),
    # so the bound is the straight distance, 188.21
    a, b = np.array(start), np.array([-200.0, -400.0])
    t = float(np.clip(-a @ (b - a) / ((b - a) @ (b - a)), 0, 1))
    assert np.linalg.norm(a + t * (b - a)) > 240.0
    assert bound == pytest.approx(math.dist(start, (-200, -400)))
    check_refined(r, 0, sc.zones, sc.goal, bound)
    assert r.lengths[0] <= r.policy_lengths[0]
    # the API's one-call form gives the same refined path
    same = plan(RUN, [start], headings0=h0, refine="ocp", backend="numpy")
    assert same.seeds == ["policy"] and same.lengths[0] == pytest.approx(r.lengths[0], rel=1e-9)


def test_refined_paths_stay_out_of_the_zone_between_the_bound_and_the_flown_length(planner):
    sc = planner.scenario
    rng = np.random.default_rng(11)
    starts = []
    while len(starts) < 6:
        p = rng.uniform(-500, 500, 2)
        if math.hypot(*p) > 250 and math.dist(p, sc.goal) > 30:
            starts.append(p.round(1).tolist())
    r = planner.refine(starts)  # the smart heading
    assert r.plan.success.all() and r.success.all() and set(r.seeds) == {"policy"}
    graph = TangentGraph(sc)
    for i, s in enumerate(starts):
        bound = graph.query(np.array(s)).length
        check_refined(r, i, sc.zones, sc.goal, bound)
        assert r.lengths[i] <= r.policy_lengths[i] + 1e-6  # no longer than the flown path it refines
        assert r.policy_lengths[i] >= r.plan.lengths[i]  # to the point, past the disc's edge
        assert r.times[i] == pytest.approx(r.lengths[i] / 40.0)


def test_given_heading_refined_length_and_the_discrete_first_turn(planner):
    """With a given heading the flown vehicle turns up to 15 deg before its first step, the continuous one
    cannot: a refined path may be a few units longer than the flown one, never more than a step (10 units)."""
    sc = planner.scenario
    starts = [[300.0, -100.0], [-300.0, -300.0], [50.0, 400.0], [400.0, 300.0]]
    heads = np.radians([-45.0, 180.0, 100.0, -150.0])
    r = planner.refine(starts, headings0=heads)
    assert r.success.all()
    graph = TangentGraph(sc)
    for i, s in enumerate(starts):
        check_refined(r, i, sc.zones, sc.goal, graph.query(np.array(s)).length)
        assert r.lengths[i] <= r.policy_lengths[i] + 10.0


def test_failed_solve_returns_the_policy_path_and_says_why(planner):
    # heading 110 deg, 22 units from the zone: the policy collides at its second step, no seed solves
    r = planner.refine([[92.9, -239.9]], headings0=math.radians(110.0))
    assert r.plan.outcomes == ["collision"] and not r.success[0] and r.seeds == ["none"]
    assert r.status[0].startswith("failed: policy collision (no policy seed); tangent: ")
    # the full-rate first turns: the four whose arcs end outside the zone are solved too, none succeeds
    assert r.status[0].endswith("; turn seeds: 4 tried, none solved")
    assert np.array_equal(r.paths[0], r.plan.paths[0]) and math.isnan(r.lengths[0])


# heading 58.5 deg: the policy loops round (1,551 units); its seed's solve converges to a path through the zone,
# the tangent seed's reports a local infeasibility; a full-rate first turn seeds the 641-unit solve
LOOPED = ([-277.5, 57.7], 1.021)


def test_turn_seeds_solve_where_the_policy_and_tangent_seeds_fail(planner):
    start, h0 = LOOPED
    sc = planner.scenario
    bare = planner.refine([start], headings0=h0, retry=False)
    assert bare.plan.outcomes == ["success"] and not bare.success[0]
    assert bare.status[0] == ("failed: policy: Solve_Succeeded (enters a zone); tangent: Infeasible_Problem_Detected")
    r = planner.refine([start], headings0=h0)  # retry=True, the default
    assert r.success.tolist() == [True] and r.seeds == ["turn"]
    bound = TangentGraph(sc).query(np.array(start)).length
    check_refined(r, 0, sc.zones, sc.goal, bound)
    assert r.lengths[0] < 0.5 * r.policy_lengths[0]  # well short of the policy's loop


def test_turn_seeds_arcs_by_hand(planner):
    """A quarter turn (1.5 s at 60 deg/s) of radius 40 / (pi / 3) = 38.197 from heading 0 ends at the start plus
    (R, R) to the left and (R, -R) to the right, heading +-90 deg; the seed then follows the tangent graph."""
    ps = planner.pseudo_spectral()
    start = np.array([300.0, -300.0])
    left, right = ps.turn_seeds(start, 0.0, seconds=(1.5,))
    big_r = 40.0 / (math.pi / 3.0)
    assert left.name == right.name == "turn"
    np.testing.assert_allclose(left.points[40], start + [big_r, big_r], atol=1e-9)
    np.testing.assert_allclose(right.points[40], start + [big_r, -big_r], atol=1e-9)
    arc = left.points[:41] - (start + [0.0, big_r])  # every arc point on the turn circle
    np.testing.assert_allclose(np.hypot(arc[:, 0], arc[:, 1]), big_r, rtol=1e-12)
    rest = TangentGraph(planner.scenario).query(start + [big_r, -big_r]).waypoints
    np.testing.assert_allclose(right.points[41:], rest[1:])
    np.testing.assert_allclose(right.points[-1], planner.scenario.goal)


def test_a_start_both_full_turns_cannot_escape_solves_only_with_heading_slack():
    """17.7 units from the zone heading -154.2 deg: both full-rate arcs (radius 40 / (pi / 3) = 38.2) enter the
    zone, so no seed solves the fixed-heading problem; with the heading free within +-3 deg it solves."""
    from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner
    from pathrl.scenario import Scenario

    sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
    ps = PseudoSpectralPlanner(sc)
    start, h0 = np.array([257.7, -2.6]), math.radians(-154.2)
    big_r = 40.0 / (math.pi / 3.0)
    for side in (1.0, -1.0):  # a quarter turn each way, by hand
        ph = h0 + side * np.linspace(0.0, math.pi / 2, 200)
        arc = start + side * big_r * np.stack((np.sin(ph) - math.sin(h0), math.cos(h0) - np.cos(ph)), -1)
        assert np.hypot(arc[:, 0], arc[:, 1]).min() < 240.0 - 1.0
    seeds = ["tangent", "line", *ps.turn_seeds(start, h0)]
    assert not any(ps.solve(start, h0, seed=s).success for s in seeds)
    r = ps.solve(start, h0, heading_tol=math.radians(3.0))
    assert r.success and not enters_zone(r.path, sc.zones)
    assert abs(math.remainder(r.headings[0] - h0, 2 * math.pi)) <= math.radians(3.0) + 1e-6
    assert r.length >= TangentGraph(sc).query(start).length


def test_workers_solve_the_same_paths(planner):
    starts = [[300.0, -100.0], [-300.0, -300.0], [50.0, 400.0]]
    one = planner.refine(starts, headings0=0.3)
    two = planner.refine(starts, headings0=0.3, workers=2)
    assert two.workers == 2 and one.seeds == two.seeds
    np.testing.assert_allclose(two.lengths, one.lengths, rtol=1e-9)


def test_cli_refine(capsys, tmp_path):
    from pathrl.plan import main

    out = tmp_path / "r.json"
    main([f"run={RUN}", "start=[-183.7,-212.5]", "heading0=64", "refine=ocp", "backend=numpy", f"json={out}"])
    text = capsys.readouterr().out
    assert "refine=ocp: 1/1 solved (policy, tangent, pick first, retry: turn seeds)" in text
    import json

    doc = json.loads(out.read_text())
    assert doc["headings0"][0] == pytest.approx(math.radians(64.0), abs=1e-6)
    assert doc["refined"]["seeds"] == ["policy"] and doc["refined"]["success"] == [True]


def test_cli_plot_draws_the_refined_paths_beside_the_flown_ones(tmp_path, monkeypatch, capsys):
    import json

    import pathrl.plots
    from pathrl.plan import main

    drawn = {}
    save = pathrl.plots._save

    def spy(plt, fig, ax, path, title):
        drawn["lines"] = [(ln.get_xydata().copy(), ln.get_linestyle(), ln.get_color()) for ln in ax.get_lines()]
        drawn["title"] = title
        return save(plt, fig, ax, path, title)

    monkeypatch.setattr(pathrl.plots, "_save", spy)
    png, out = tmp_path / "p.png", tmp_path / "p.json"
    starts = "starts=[[-183.7,-212.5],[300,-100]]"
    main([f"run={RUN}", starts, "heading0=64", "refine=ocp", "backend=numpy", f"plot={png}", f"json={out}"])
    assert png.stat().st_size > 0 and f"wrote {png}" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    dashed = [xy for xy, ls, col in drawn["lines"] if ls == "--" and col == "k"]
    solid = [xy for xy, ls, col in drawn["lines"] if ls == "-" and len(xy) > 1]  # not the goal's marker
    assert doc["refined"]["success"] == [True, True] and len(dashed) == 2 and len(solid) == 2
    for xy, path in zip(dashed, doc["refined"]["paths"]):
        np.testing.assert_allclose(xy, np.asarray(path))
    for xy, path in zip(solid, doc["paths"]):  # the flown paths, solid, as without refine=
        np.testing.assert_allclose(xy, np.asarray(path))
    assert drawn["title"].endswith("2/2 success, 2 refined")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["refine=qp"], "refine must be ocp"),
        (["refine=ocp", "seeds=[policy,bogus]"], "seeds must be a list of policy, tangent, line"),
        (["refine=ocp", "workers=0"], "workers must be a positive integer"),
        (["heading0=north"], "heading0 must be an angle in degrees"),
        (["refine=ocp", "pick=best"], "pick must be first or shortest"),
        (["refine=ocp", "retry=maybe"], "retry must be true or false"),
    ],
)
def test_cli_bad_refine_arguments(argv, message, capsys):
    from pathrl.plan import main

    with pytest.raises(SystemExit) as exc:
        main([f"run={RUN}", "start=[400,400]", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_api_bad_refine_arguments(planner):
    with pytest.raises(ConfigError, match="refine must be ocp"):
        plan(RUN, [400, 400], refine="qp")
    with pytest.raises(ConfigError, match="seeds must be"):
        planner.refine([400, 400], seeds=("bogus",))
    with pytest.raises(ConfigError, match="workers must be"):
        planner.refine([400, 400], workers=0)
    with pytest.raises(ConfigError, match="seed must be one of tangent, line"):
        planner.pseudo_spectral().solve([400, 400], seed="bogus")
