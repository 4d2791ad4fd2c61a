"""The any-map env (pathrl.anymap): per-agent layouts against today's fixed-layout env, and its map draws."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from pathrl.anymap.env import AnyMapEnv, navigation_distance
from pathrl.anymap.layouts import FAR, draw_pool
from pathrl.env import make_env
from pathrl.feasible_set import grid_starts
from pathrl.outcomes import Outcome


def _pair(name: str, n: int, **kw):
    base = make_env(name, "apf_delta", num_envs=n, seed=3, **kw)
    return base, AnyMapEnv(base.scenario, base.reward_fn, num_envs=n, max_zones=5, seed=3, **kw)


@pytest.mark.parametrize("name", ["single", "triple"])
@pytest.mark.parametrize("smart", [True, False])
def test_same_layout_same_trajectories(name, smart):
    """One map in every slot: the same positions, headings, steps, outcomes (bitwise) and rewards (to float32
    rounding) as PathPlanningEnv under the same actions from the same grid starts, with the smart heading and
    with the heading straight at the goal."""
    starts, _ = grid_starts(make_env(name, "apf_delta", num_envs=1).scenario, 21)
    n = starts.shape[0]
    base, env = _pair(name, n, smart_heading=smart, initial_heading="goal")
    g = torch.Generator().manual_seed(0)
    td_a = base.reset(TensorDict({"start": starts}, [n]))
    td_b = env.reset(TensorDict({"start": starts}, [n]))
    assert torch.equal(td_a["observation"], td_b["observation"][:, :4])
    ended = torch.zeros(n, dtype=torch.bool)
    codes, diffs = set(), []
    for _ in range(120):
        a = (torch.rand(n, 1, generator=g) * 2 - 1) * base.max_turn
        # steer toward the goal half of the time: episodes that reach it, hit a zone and leave the world
        obs = td_a["observation"]
        to_goal = torch.atan2(-400 - obs[:, 1], -200 - obs[:, 0]) - obs[:, 2]
        to_goal = torch.remainder(to_goal + math.pi, 2 * math.pi) - math.pi
        a = torch.where(torch.arange(n).unsqueeze(1) % 2 == 0, to_goal.unsqueeze(1), a)
        td_a["action"], td_b["action"] = a, a.clone()
        out_a, out_b = base.step(td_a)["next"], env.step(td_b)["next"]
        live = ~ended
        assert torch.equal(out_a["observation"], out_b["observation"][:, :4])
        assert torch.equal(out_a["outcome"][live], out_b["outcome"][live])
        diffs.append((out_a["reward"][live] - out_b["reward"][live]).abs())
        codes |= set(out_a["outcome"][live].tolist())
        ended |= out_a["done"].reshape(-1)
        td_a, td_b = out_a.select("observation"), out_b.select("observation")
    assert {Outcome.SUCCESS, Outcome.COLLISION} <= codes
    # float32 rounding of the navigation distance (APFReward takes the goal's side in float64 Python floats;
    # acos near a zone's edge amplifies it): within 1e-3 (the step penalty is 0.1), nearly all within 2e-5
    diff = torch.cat(diffs)
    assert diff.max() < 1e-3 and (diff < 2e-5).float().mean() > 0.98, (diff.max(), (diff < 2e-5).float().mean())


def test_navigation_distance_by_hand():
    """One zone of radius 3 at the origin, the goal at (0, -5), the point at (0, 5): tangent 4, arc 3 (pi - 2
    acos(3/5)), tangent 4 = 8 + 3 (pi - 1.8546) = 11.8610; a slot left empty changes nothing; a point whose line
    misses the zone: straight."""
    x, y = torch.tensor([0.0, 10.0]), torch.tensor([5.0, 5.0])
    gx, gy = torch.tensor([0.0, 0.0]), torch.tensor([-5.0, -5.0])
    zx, zy = torch.tensor([[0.0, FAR], [0.0, FAR]]), torch.tensor([[0.0, FAR], [0.0, FAR]])
    zr = torch.tensor([[3.0, 0.0], [3.0, 0.0]])
    d = navigation_distance(x, y, gx, gy, zx, zy, zr)
    assert d[0].item() == pytest.approx(8 + 3 * (math.pi - 2 * math.acos(3 / 5)), abs=1e-4)
    assert d[1].item() == pytest.approx(math.hypot(10, 10), abs=1e-4)


def test_maps_per_agent_and_resets():
    """A pool of maps: each agent flies the map its observation shows, starts outside its own zones, and a
    partial reset changes the map of the agents reset only."""
    base = make_env("single", "apf_delta", num_envs=1)
    pool = draw_pool([11, 12, 13, 14], [1, 3, 5, 2], base.scenario, 5)
    assert pool.mask.sum(1).tolist() == [1, 3, 5, 2]
    env = AnyMapEnv(base.scenario, base.reward_fn, layouts=pool, num_envs=256, seed=0)
    obs = env.reset()["observation"]
    zones = obs[:, 10:].reshape(256, 5, 4)
    # every agent's map is one of the pool's, and its start lies outside that map's zones
    match = (zones[:, None, :, :3] == torch.cat((pool.zones, pool.mask[..., None]), -1)[None, :, :, :3]).all(-1)
    assert match.all(-1).any(-1).all()
    inside = ((obs[:, None, 0] - zones[..., 0]) ** 2 + (obs[:, None, 1] - zones[..., 1]) ** 2) < zones[..., 2] ** 2
    assert not inside.any()
    assert len({tuple(z) for z in zones[:, :, 2].tolist()}) == 4  # all four maps drawn among 256 agents
    reset = torch.zeros(256, dtype=torch.bool)
    reset[:128] = True
    before = env._map_observation()
    env.reset(TensorDict({"_reset": reset.unsqueeze(-1)}, [256]))
    after = env._map_observation()
    assert torch.equal(after[128:], before[128:])
    assert not torch.equal(after[:128, 10:], before[:128, 10:])
    assert (after[:128, 3] == 0).all()


def test_start_inside_own_zone_is_an_error():
    base, env = _pair("single", 2)
    from pathrl.errors import ConfigError

    with pytest.raises(ConfigError, match="inside a zone"):
        env.reset(TensorDict({"start": torch.tensor([[0.0, 0.0], [400.0, 400.0]])}, [2]))


def _rings_of(scenario):
    from pathrl.anymap.layouts import LayoutPool

    pool = LayoutPool.from_scenarios([scenario], 5)
    z = pool.zones[0].clone()
    z[~pool.mask[0]] = torch.tensor([FAR, FAR, 0.0])
    return z, pool.goal[0], [t[0] for t in pool.rings]


def _query(points, z, goal, rings):
    from pathrl.anymap.subgoal import next_waypoints

    n = points.shape[0]
    zs = [z[:, i].expand(n, -1) for i in range(3)]
    return next_waypoints(points[:, 0], points[:, 1], goal[0].expand(n), goal[1].expand(n), *zs,
                          *(t.expand(n, *t.shape) for t in rings))  # fmt: skip


def test_subgoal_by_hand():
    """One zone of radius 240 at the origin, the goal at (0, -400): from (0, 400) the tangent point is
    (r^2/d^2) (0, 400) +/- (r/d^2) sqrt(d^2 - r^2) (-400, 0) = (-/+192, 144), the exit the goal's tangent point
    (-/+192, -144) on the same side, the length 2 * 320 + 240 (pi - 2 acos 0.6) = 948.881; from (300, -400) the
    line to the goal is free: the goal, 300."""
    from pathrl.scenario import Scenario

    z, goal, rings = _rings_of(Scenario("one", zones=[(0.0, 0.0, 240.0)], goal=(0.0, -400.0)))
    waypoint, exit_pt, length = _query(torch.tensor([[0.0, 400.0], [300.0, -400.0]]), z, goal, rings)
    assert length.tolist() == pytest.approx([640 + 240 * (math.pi - 2 * math.acos(0.6)), 300.0], abs=1e-3)
    side = math.copysign(1.0, waypoint[0, 0].item())
    assert waypoint[0].tolist() == pytest.approx([192 * side, 144.0], abs=1e-3)
    assert exit_pt[0].tolist() == pytest.approx([192 * side, -144.0], abs=1e-3)
    assert waypoint[1].tolist() == exit_pt[1].tolist() == [0.0, -400.0]
    # on the circle (the foot of the tangent), the waypoint is the arc's end: the exit
    on = torch.tensor([[192.0 * side, 144.0]])
    waypoint, exit_pt, length = _query(on, z, goal, rings)
    assert waypoint[0].tolist() == pytest.approx([192 * side, -144.0], abs=1e-3)
    assert length.item() == pytest.approx(320 + 240 * (math.pi - 2 * math.acos(0.6)), abs=1e-3)


def test_subgoal_against_the_tangent_graph():
    """On seeded maps of 1 to 5 zones, from random free points: the length of TangentGraph.query to 1e-5 and its
    first waypoint (the tangent point, or the goal) to 0.05 units."""
    from pathrl.baselines.tangent_graph import TangentGraph
    from pathrl.scenario import random_layout

    for seed in range(5):
        sc = random_layout(seed + 900, 1 + seed)
        z, goal, rings = _rings_of(sc)
        pts = torch.rand(60, 2, generator=torch.Generator().manual_seed(seed)) * 1000 - 500
        inside = ((pts[:, None] - z[None, :, :2]) ** 2).sum(-1) < z[None, :, 2] ** 2
        pts = pts[~inside.any(-1)]
        waypoint, _, length = _query(pts, z, goal, rings)
        graph = TangentGraph(sc)
        for p, w, n in zip(pts.tolist(), waypoint, length.tolist()):
            q = graph.query(p)
            assert n == pytest.approx(q.length, rel=1e-5)
            assert math.dist(q.waypoints[1], w.tolist()) < 0.05
