"""The batched env (SPEC sections 1-5): specs, dynamics, outcomes, resets, seeding.

One step of the dynamics is checked against a plain-``math`` re-implementation;
outcomes against hand-placed starts (the arithmetic is in the comments).
"""

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs, step_mdp

from pathrl.env import PathPlanningEnv, make_env
from pathrl.errors import ConfigError
from pathrl.geometry import smart_heading, wrap_angle
from pathrl.rewards import APFReward, Outcome
from pathrl.scenario import Scenario

MAX_TURN = math.radians(15.0)


def given(env, starts):
    """Reset ``env`` at the given starts."""
    starts = torch.as_tensor(starts, dtype=torch.float32)
    return env.reset(TensorDict({"start": starts}, [starts.shape[0]]))


def step(env, td, action):
    td["action"] = torch.as_tensor(action, dtype=torch.float32).reshape(-1, 1).expand(env.batch_size[0], 1).clone()
    td = env.step(td)
    return td["next"], step_mdp(td)


def tiny_zone_env(**kw):
    """One zone of radius 3 (smaller than half a 10-unit step) at the origin, the goal far away."""
    scenario = Scenario("tiny", zones=[(0.0, 0.0, 3.0)], goal=(500.0, 500.0))
    reward = APFReward(
        "apf_delta",
        5000,
        10,
        0.1,
        [[57600, 100], [100, 57600]],
        [[57100, 100], [100, 57100]],
        goal=scenario.goal,
        centers=[(0.0, 0.0)],
    )
    return PathPlanningEnv(scenario, reward, **kw)


# ---------------------------------------------------------------- specs
@pytest.mark.parametrize("num_envs", [1, 64])
@pytest.mark.parametrize("scenario,reward,terms", [("single", "apf_delta", False), ("triple", "apf_multi", True)])
def test_check_env_specs(num_envs, scenario, reward, terms):
    env = make_env(scenario, reward, num_envs=num_envs, seed=0, reward_terms=terms)
    check_env_specs(env, seed=None)


def test_output_keys_and_shapes():
    env = make_env("single", "apf_delta", num_envs=5, seed=0, reward_terms=True)
    td = env.rollout(3)
    assert td.batch_size == torch.Size([5, 3])
    nxt = td["next"]
    assert nxt["observation"].shape == (5, 3, 4) and nxt["observation"].dtype == torch.float32
    assert nxt["reward"].shape == (5, 3, 1)
    for key in ("done", "terminated", "truncated"):
        assert nxt[key].shape == (5, 3, 1) and nxt[key].dtype == torch.bool
    assert nxt["outcome"].shape == (5, 3) and nxt["outcome"].dtype == torch.int64
    assert sorted(nxt["terms"].keys()) == ["attractive", "energy", "repulsive", "step", "terminal"]
    # the step count in the observation: 1, 2, 3
    assert nxt["observation"][0, :, 3].tolist() == [1.0, 2.0, 3.0]


# ---------------------------------------------------------------- dynamics
def test_one_step_matches_the_motion_equations():
    # phi1 = wrap(phi0 + A), P1 = P0 + V Ts [cos phi1, sin phi1], V Ts = 40 * 0.25 = 10 (SPEC section 1)
    env = make_env("single", "apf_delta", num_envs=3, smart_heading=False, initial_heading=30.0)
    starts = [[100.0, 400.0], [-300.0, -300.0], [450.0, -100.0]]
    td = given(env, starts)
    assert td["observation"].tolist() == [pytest.approx([x, y, math.radians(30.0), 0.0]) for x, y in starts]
    actions = [0.1, -0.2, 0.0]
    td["action"] = torch.tensor(actions).unsqueeze(-1)
    obs = env.step(td)["next", "observation"]
    for (x, y), a, row in zip(starts, actions, obs.tolist()):
        phi = math.radians(30.0) + a
        assert row == pytest.approx([x + 10 * math.cos(phi), y + 10 * math.sin(phi), phi, 1.0], rel=1e-6, abs=1e-4)


def test_action_is_clamped_to_the_turn_bound():
    env = make_env("single", "apf_delta", num_envs=2, smart_heading=False, initial_heading=0.0)
    td = given(env, [[-400.0, 400.0], [-400.0, 400.0]])
    td["action"] = torch.tensor([[1.0], [-1.0]])  # 57 deg each way; the bound is 15 deg
    obs = env.step(td)["next", "observation"]
    assert obs[:, 2].tolist() == pytest.approx([MAX_TURN, -MAX_TURN])
    assert obs[0, :2].tolist() == pytest.approx([-400.0 + 10 * math.cos(MAX_TURN), 400.0 + 10 * math.sin(MAX_TURN)])


def test_heading_wraps_to_minus_pi_pi():
    # 175 deg + 15 deg = 190 deg -> -170 deg; -175 deg - 15 deg = -190 deg -> 170 deg
    env = make_env("single", "apf_delta", num_envs=1, smart_heading=False, initial_heading=175.0)
    td = given(env, [[400.0, 400.0]])
    nxt, _ = step(env, td, MAX_TURN)
    assert nxt["observation"][0, 2].item() == pytest.approx(math.radians(-170.0), abs=1e-6)
    env = make_env("single", "apf_delta", num_envs=1, smart_heading=False, initial_heading=-175.0)
    td = given(env, [[400.0, 400.0]])
    nxt, _ = step(env, td, -MAX_TURN)
    assert nxt["observation"][0, 2].item() == pytest.approx(math.radians(170.0), abs=1e-6)


@pytest.mark.parametrize("heading,expected", [(-180.0, math.pi), (270.0, -math.pi / 2), (540.0, math.pi)])
def test_initial_heading_is_wrapped(heading, expected):
    env = make_env("single", "apf_delta", num_envs=1, smart_heading=False, initial_heading=heading)
    assert given(env, [[400.0, 400.0]])["observation"][0, 2].item() == pytest.approx(expected)


def test_heading_stays_in_range_while_circling():
    # turning at the bound every step: 24 steps make a full circle of radius 10 / (2 sin 7.5 deg) = 38.3
    env = make_env("single", "apf_delta", num_envs=2, smart_heading=False, initial_heading=0.0, max_steps=300)
    td = given(env, [[-500.0, 500.0], [500.0, -500.0]])
    phis = []
    for _ in range(100):
        nxt, td = step(env, td, [MAX_TURN, -MAX_TURN])
        phis.append(nxt["observation"][:, 2])
        assert not nxt["done"].any()
    phis = torch.stack(phis)
    assert ((phis > -math.pi) & (phis <= math.pi)).all()
    # after k steps the heading is wrap(+-k * 15 deg)
    k = torch.arange(1, 101, dtype=torch.float64) * MAX_TURN
    assert wrap_angle(phis[:, 0].double() - k).abs().max() < 1e-4
    assert wrap_angle(phis[:, 1].double() + k).abs().max() < 1e-4


# ---------------------------------------------------------------- outcomes
def test_out_of_bounds_terminates():
    # x = 745 + 10 = 755 > 750, the world edge
    env = make_env("single", "apf_delta", num_envs=2, smart_heading=False, initial_heading=0.0)
    td = given(env, [[745.0, 0.0], [735.0, 0.0]])
    nxt, _ = step(env, td, 0.0)
    assert nxt["outcome"].tolist() == [Outcome.OUT_OF_BOUNDS, Outcome.RUNNING]
    assert nxt["terminated"][:, 0].tolist() == [True, False]
    assert nxt["truncated"][:, 0].tolist() == [False, False]
    assert nxt["done"][:, 0].tolist() == [True, False]


def test_timeout_is_truncated_not_terminated():
    env = make_env("single", "apf_delta", num_envs=1, smart_heading=False, initial_heading=90.0, max_steps=3)
    td = given(env, [[-600.0, 0.0]])
    for k in range(1, 4):
        nxt, td = step(env, td, 0.0)
        assert nxt["done"].item() == (k == 3)
    assert nxt["outcome"].item() == Outcome.TIMEOUT
    assert nxt["truncated"].item() and not nxt["terminated"].item()


def test_straight_through_a_step_that_clips_a_circle_is_a_collision():
    # zone (0, 0) r 3; the step (-5, 2) -> (5, 2) has both ends sqrt(25 + 4) = 5.39 away but passes 2 from
    # the centre: a collision. (-5, 4) -> (5, 4) passes 4 away: no collision.
    env = tiny_zone_env(num_envs=2, smart_heading=False, initial_heading=0.0)
    td = given(env, [[-5.0, 2.0], [-5.0, 4.0]])
    nxt, _ = step(env, td, 0.0)
    assert nxt["observation"][:, :2].tolist() == [pytest.approx([5.0, 2.0]), pytest.approx([5.0, 4.0])]
    assert nxt["outcome"].tolist() == [Outcome.COLLISION, Outcome.RUNNING]
    assert nxt["terminated"][:, 0].tolist() == [True, False]


def test_success_tests_the_segment_and_collision_wins_a_tie():
    # goal (0, 22), radius 20; zone (0, 0) r 5. The step (-5, 3) -> (5, 3):
    # passes 19 from the goal (success) and 3 from the zone centre (collision): a collision.
    # The step (-30, 40) -> (-20, 40) ends hypot(20, 18) = 26.9 from the goal: running;
    # (-10, 33) -> (0, 33) ends 11 from it: success.
    scenario = Scenario("tie", zones=[(0.0, 0.0, 5.0)], goal=(0.0, 22.0))
    reward = APFReward(
        "apf_delta",
        5000,
        10,
        0.1,
        [[57600, 100], [100, 57600]],
        [[57100, 100], [100, 57100]],
        goal=scenario.goal,
        centers=[(0.0, 0.0)],
    )
    env = PathPlanningEnv(scenario, reward, num_envs=3, smart_heading=False, initial_heading=0.0)
    td = given(env, [[-5.0, 3.0], [-30.0, 40.0], [-10.0, 33.0]])
    nxt, _ = step(env, td, 0.0)
    assert nxt["outcome"].tolist() == [Outcome.COLLISION, Outcome.RUNNING, Outcome.SUCCESS]
    # a success ends the episode as a termination (no bootstrapping past the goal)
    assert nxt["terminated"][:, 0].tolist() == [True, False, True]


def test_classify_takes_any_segments():
    # the public classify: segments of any length, [N, 2] end points (same cases as above, plus a
    # 100-unit segment (-50, 0) -> (50, 0) straight through the zone and a zero-length one at the goal)
    scenario = Scenario("tie", zones=[(0.0, 0.0, 5.0)], goal=(0.0, 22.0))
    reward = APFReward(
        "apf_delta",
        5000,
        10,
        0.1,
        [[57600, 100], [100, 57600]],
        [[57100, 100], [100, 57100]],
        goal=scenario.goal,
        centers=[(0.0, 0.0)],
    )
    env = PathPlanningEnv(scenario, reward, num_envs=1, max_steps=10)
    p0 = torch.tensor(
        [[-5.0, 3.0], [-30.0, 40.0], [-10.0, 33.0], [-50.0, 0.0], [0.0, 22.0], [740.0, 0.0], [100.0, 100.0]]
    )
    p1 = torch.tensor([[5.0, 3.0], [-20.0, 40.0], [0.0, 33.0], [50.0, 0.0], [0.0, 22.0], [760.0, 0.0], [100.0, 110.0]])
    t = torch.tensor([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10.0])
    assert env.classify(p0, p1, t).tolist() == [
        Outcome.COLLISION,
        Outcome.RUNNING,
        Outcome.SUCCESS,
        Outcome.COLLISION,
        Outcome.SUCCESS,
        Outcome.OUT_OF_BOUNDS,
        Outcome.TIMEOUT,
    ]
    # at the step limit every other outcome still wins over the timeout
    assert env.classify(p0, p1, torch.full((7,), 10.0)).tolist() == [
        Outcome.COLLISION,
        Outcome.TIMEOUT,
        Outcome.SUCCESS,
        Outcome.COLLISION,
        Outcome.SUCCESS,
        Outcome.OUT_OF_BOUNDS,
        Outcome.TIMEOUT,
    ]


def test_terminal_penalty_and_bonus_are_paid_on_the_last_step():
    cfg = {
        "name": "apf_delta",
        "w1": 5000,
        "w2": 10,
        "w3": 0.1,
        "S1": [[57600, 100], [100, 57600]],
        "S2": [[57100, 100], [100, 57100]],
        "goal_bonus": 100,
        "collision_penalty": 50,
        "out_of_bounds_penalty": 30,
        "timeout_penalty": 7,
    }
    env = make_env(
        "single", cfg, num_envs=4, smart_heading=False, initial_heading=-90.0, max_steps=1, reward_terms=True
    )
    # (-205, -385) -> (-205, -395): 5 from the goal, success; (0, 245) -> (0, 235): inside the zone;
    # (0, -745) -> (0, -755): out of the world; (-600, 0) -> (-600, -10): the 1-step limit
    td = given(env, [[-205.0, -385.0], [0.0, 245.0], [0.0, -745.0], [-600.0, 0.0]])
    nxt, _ = step(env, td, 0.0)
    assert nxt["outcome"].tolist() == [Outcome.SUCCESS, Outcome.COLLISION, Outcome.OUT_OF_BOUNDS, Outcome.TIMEOUT]
    assert nxt["terms", "terminal"].tolist() == [100.0, -50.0, -30.0, -7.0]
    assert nxt["terms", "step"].tolist() == [0.0, -10.0, -10.0, -10.0]
    total = sum(nxt["terms", k] for k in ("attractive", "repulsive", "energy", "step", "terminal"))
    assert torch.allclose(nxt["reward"][:, 0], total)


# ---------------------------------------------------------------- the paper's behaviour
# each start's line to the goal (-200, -400) passes within the zone: from (x, y) with direction
# (dx, dy) = goal - start, the distance to the centre is |x dy - y dx| / |(dx, dy)|, e.g. (400, 400): 80;
# (0, 450): 103; (450, 0): 236; (300, -50): 213; (-100, 300): 141; (250, 250): 63, all < 240.
STARTS_ACROSS = [[400.0, 400.0], [0.0, 450.0], [450.0, 0.0], [300.0, -50.0], [-100.0, 300.0], [250.0, 250.0]]


def test_straight_line_through_the_zone_collides():
    # from (400, 400) the line to the goal passes 80 from the centre of the r 240 zone (and likewise
    # for the other starts): flying it without turning collides.
    n = len(STARTS_ACROSS)
    env = make_env("single", "apf_delta", num_envs=n, smart_heading=False, initial_heading="goal")
    td = given(env, STARTS_ACROSS)
    outcome = torch.zeros(n, dtype=torch.long)
    for _ in range(150):
        nxt, td = step(env, td, 0.0)
        outcome = torch.where(outcome == 0, nxt["outcome"], outcome)
    assert outcome.tolist() == [Outcome.COLLISION] * n


def test_tangent_detour_reaches_the_goal():
    # a proportional controller that aims at the current smart heading (the tangent point of the
    # inflated circle, then along the circle, then straight at the goal), clamped to the bound
    n = len(STARTS_ACROSS)
    env = make_env("single", "apf_delta", num_envs=n, smart_heading=True)
    td = given(env, STARTS_ACROSS)
    sc = env.scenario
    outcome = torch.zeros(n, dtype=torch.long)
    for _ in range(env.max_steps):
        obs = td["observation"]
        want = smart_heading(obs[:, :2], sc.goal_tensor, sc.centers, sc.radii, inflate=1.05)
        td["action"] = wrap_angle(want - obs[:, 2]).clamp(-MAX_TURN, MAX_TURN).unsqueeze(-1)
        td = env.step(td)
        outcome = torch.where(outcome == 0, td["next", "outcome"], outcome)
        td = step_mdp(td)
        if (outcome != 0).all():
            break
    assert outcome.tolist() == [Outcome.SUCCESS] * n


def test_reset_heading_is_the_smart_heading():
    env = make_env("single", "apf_delta", num_envs=2, smart_heading=True, heading_inflate=1.0)
    obs = given(env, [[400.0, 400.0], [-500.0, -500.0]])["observation"]
    # the tangent point nearer the goal (test_geometry), and straight at the goal when the line is clear
    assert obs[:, 2].tolist() == pytest.approx([math.atan2(-481.675, -174.325), math.atan2(100.0, 300.0)], abs=1e-4)
    assert torch.allclose(env.initial_headings(obs[:, :2]), obs[:, 2])


# ---------------------------------------------------------------- resets and seeds
def test_given_starts_are_used():
    env = make_env("triple", "apf_multi", num_envs=3, smart_heading=False, initial_heading="goal")
    starts = [[400.0, 400.0], [-450.0, -450.0], [100.0, 400.0]]
    obs = given(env, starts)["observation"]
    assert obs[:, :2].tolist() == starts
    assert obs[:, 2].tolist() == pytest.approx([math.atan2(-400 - y, -200 - x) for x, y in starts])
    assert obs[:, 3].tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("bad", [[0.0, 100.0], [800.0, 0.0]], ids=["inside_zone", "outside_world"])
def test_given_start_inside_a_zone_or_outside_the_world_raises(bad):
    env = make_env("single", "apf_delta", num_envs=2)
    with pytest.raises(ConfigError, match="start"):
        given(env, [[400.0, 400.0], bad])


def test_focus_draws_a_share_of_the_starts_near_the_failures():
    """training.focus_failures: with fraction 0.5 and spread 5 round (400, 400), half the starts fall in that 10 x 10
    square (binomial: 2,000 of 4,000, sd 32; the uniform draws put ~0.5 there), and the others are the uniform draws
    of the same seed, unchanged; focus points whose square lies inside the zone or outside the start box give none."""
    plain = make_env("single", "apf_delta", num_envs=1, seed=5).sample_starts(4000)
    env = make_env("single", "apf_delta", num_envs=1, seed=5)
    env.set_focus(torch.tensor([[400.0, 400.0]]), 0.5, 5.0)
    starts = env.sample_starts(4000)
    near = ((starts - torch.tensor([400.0, 400.0])).abs() <= 5.0).all(-1)
    assert 1880 <= int(near.sum()) <= 2120
    assert torch.equal(starts[~near], plain[~near])
    # inside the zone (the centre, spread 5) every candidate is rejected: the uniform draws, to the bit
    inside = make_env("single", "apf_delta", num_envs=1, seed=5)
    inside.set_focus(torch.tensor([[0.0, 0.0]]), 0.5, 5.0)
    assert torch.equal(inside.sample_starts(4000), plain)
    # at the start box's corner (500, 500) only the quarter of the square inside the box is kept
    corner = make_env("single", "apf_delta", num_envs=1, seed=5)
    corner.set_focus(torch.tensor([[500.0, 500.0]]), 0.5, 20.0)
    xy = corner.sample_starts(4000)
    assert (xy.abs() <= 500).all()
    assert 400 <= int(((xy - 500.0).abs() <= 20.0).all(-1).sum()) <= 600  # ~4000 x 0.5 x 1/4 = 500, sd 21
    for fraction, spread, key in (
        (1.0, 5.0, "focus_failures"),
        (-0.1, 5.0, "focus_failures"),
        (0.5, 0.0, "focus_spread"),
    ):
        with pytest.raises(ConfigError, match=f"^training.{key} must be"):
            env.set_focus(None, fraction, spread)


def test_random_starts_are_in_the_region_and_outside_the_zones():
    env = make_env("triple", "apf_multi", num_envs=4096, seed=1)
    xy = env.reset()["observation"][:, :2]
    assert (xy.abs() <= 500).all()
    assert not env.scenario.inside_zone(xy).any()


def test_fixed_start_with_spread():
    scenario = Scenario(
        "spec", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0), start=(400.0, 400.0), start_spread=25.0
    )
    env = make_env(scenario, "apf_delta", num_envs=256, seed=0)
    xy = env.reset()["observation"][:, :2]
    assert ((xy - torch.tensor([400.0, 400.0])).abs() <= 25.0).all()
    assert xy.std(0).min() > 5.0  # spread, not a single point


def test_start_mix_draws_some_starts_over_the_start_region():
    scenario = Scenario(
        "spec", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0), start=(400.0, 400.0), start_spread=25.0
    )
    env = make_env(scenario, "apf_delta", num_envs=2000, seed=0, start_mix=0.5)
    xy = env.reset()["observation"][:, :2]
    near = ((xy - torch.tensor([400.0, 400.0])).abs() <= 25.0).all(-1)
    # about half near the fixed start (plus the few wide draws that land there), the rest over the square
    assert 0.4 < near.float().mean().item() < 0.6
    assert (xy.abs() <= 500).all() and not env.scenario.inside_zone(xy).any()


def test_same_seed_gives_the_same_starts():
    a = make_env("single", "apf_delta", num_envs=32, seed=7)
    b = make_env("single", "apf_delta", num_envs=32, seed=7)
    c = make_env("single", "apf_delta", num_envs=32, seed=8)
    first = a.reset()["observation"]
    assert torch.equal(first, b.reset()["observation"])
    assert not torch.equal(first, c.reset()["observation"])
    # successive resets draw new starts, identically for both
    assert torch.equal(a.reset()["observation"], b.reset()["observation"])
    # set_seed restarts the sequence
    a.set_seed(7)
    assert torch.equal(a.reset()["observation"], first)


def test_partial_reset_changes_only_the_masked_rows():
    n = 6
    mask = torch.tensor([True, False, False, True, False, False])
    a = make_env("single", "apf_delta", num_envs=n, seed=3)
    b = make_env("single", "apf_delta", num_envs=n, seed=3)  # the twin is never partially reset
    ta, tb = a.reset(), b.reset()
    for _ in range(4):
        _, ta = step(a, ta, 0.05)
        _, tb = step(b, tb, 0.05)
    before = ta["observation"].clone()
    ta.set("_reset", mask.unsqueeze(-1))
    ta = a.reset(ta)
    after = ta["observation"]
    assert torch.equal(after[~mask], before[~mask])
    assert (after[mask, 3] == 0).all() and (before[mask, 3] == 4).all()
    assert not torch.equal(after[mask, :2], before[mask, :2])
    assert not a.scenario.inside_zone(after[mask, :2]).any()
    # the untouched rows carry on exactly as the twin's
    na, _ = step(a, ta, 0.05)
    nb, _ = step(b, tb, 0.05)
    assert torch.equal(na["observation"][~mask], nb["observation"][~mask])
    assert torch.equal(na["reward"][~mask], nb["reward"][~mask])
    assert (na["observation"][mask, 3] == 1).all()
    # the restarted rows' reward is that of their first step (the env keeps the potential at P_t)
    p0, p1 = after[:, :2], na["observation"][:, :2]
    ref = a.reward_fn(p0, p1, torch.full((n,), 0.05), na["outcome"])
    assert torch.allclose(na["reward"][:, 0], ref, rtol=1e-4, atol=1e-4)


def test_partial_reset_with_given_starts():
    env = make_env("single", "apf_delta", num_envs=3, seed=0, smart_heading=False, initial_heading=0.0)
    td = env.reset()
    before = td["observation"].clone()
    # the start of an unmasked row is not used, nor checked (this one lies inside the zone)
    starts = torch.tensor([[0.0, 0.0], [-400.0, 450.0], [0.0, 0.0]])
    td.set("start", starts)
    td.set("_reset", torch.tensor([[False], [True], [False]]))
    td = env.reset(td)
    obs = td["observation"]
    assert obs[1].tolist() == [-400.0, 450.0, 0.0, 0.0]
    assert torch.equal(obs[[0, 2]], before[[0, 2]])


def test_step_and_maybe_reset_restarts_finished_agents():
    env = make_env("single", "apf_delta", num_envs=2, smart_heading=False, initial_heading=0.0, seed=0)
    td = given(env, [[745.0, 0.0], [-600.0, 0.0]])
    td["action"] = torch.zeros(2, 1)
    out, td_next = env.step_and_maybe_reset(td)
    assert out["next", "done"][:, 0].tolist() == [True, False]
    # the finished agent starts again (t = 0, inside the start square); the other carries on
    assert td_next["observation"][0, 3].item() == 0.0 and (td_next["observation"][0, :2].abs() <= 500).all()
    assert td_next["observation"][1].tolist() == pytest.approx(out["next", "observation"][1].tolist())
    assert not td_next["done"].any()
    # the transition kept the terminal observation
    assert out["next", "observation"][0, :2].tolist() == pytest.approx([755.0, 0.0])


def test_rollout_with_autoreset_runs_past_episode_ends():
    env = make_env("single", "apf_delta", num_envs=16, seed=0, max_steps=20)
    td = env.rollout(45, break_when_any_done=False)
    assert td.batch_size == torch.Size([16, 45])
    # no episode is longer than 20 steps, so in 45 steps every agent finished at least twice
    assert (td["next", "done"].sum(1) >= 2).all()
    assert (td["observation"][..., 3] <= 19).all()
    # after each end the next step starts from t = 0
    ends = td["next", "done"][:, :-1, 0]
    assert (td["observation"][:, 1:, 3][ends] == 0).all()
