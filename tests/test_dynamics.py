"""pathrl.dynamics: the vehicle's step and the outcome rules (the env's and the planner's), against steps and
outcomes worked out by hand, pathrl.geometry's other segment distance, and the two ports (pathrl.scalar's
Python floats and pathrl/native/plan.c) on random states."""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest
import torch

from pathrl import dynamics
from pathrl.build import make_env, make_reward, make_scenario
from pathrl.config import compose
from pathrl.geometry import segment_circle_distance
from pathrl.outcomes import Outcome
from pathrl.scalar import NumpyPolicy, World, fly_one

HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None or bool(os.environ.get("CI"))


def test_step_by_hand():
    # heading 170 deg + 15 deg (the clamp of 0.5 rad) wraps to -175 deg; -90 deg - 10 deg; 0 + 0
    x, y = torch.tensor([0.0, 100.0, -5.0], dtype=torch.float64), torch.tensor([0.0, 50.0, 3.0], dtype=torch.float64)
    phi = torch.tensor([math.radians(170), math.radians(-90), 0.0], dtype=torch.float64)
    a = torch.tensor([0.5, math.radians(-10), 0.0], dtype=torch.float64)
    x1, y1, phi1, dx, dy, a1 = dynamics.step(x, y, phi, a, 10.0, math.radians(15))
    want_phi = [math.radians(-175), math.radians(-100), 0.0]
    np.testing.assert_allclose(phi1.numpy(), want_phi, atol=1e-12)
    np.testing.assert_allclose(a1.numpy(), [math.radians(15), math.radians(-10), 0.0], atol=1e-12)
    want_x = [10 * math.cos(p) + x0 for p, x0 in zip(want_phi, (0.0, 100.0, -5.0))]
    want_y = [10 * math.sin(p) + y0 for p, y0 in zip(want_phi, (0.0, 50.0, 3.0))]
    np.testing.assert_allclose(x1.numpy(), want_x, atol=1e-9)
    np.testing.assert_allclose(y1.numpy(), want_y, atol=1e-9)
    np.testing.assert_allclose((x1 - x).numpy(), dx.numpy(), atol=1e-12)
    # over +pi and under -pi wrap by one turn; +pi stays (the interval (-pi, pi])
    phi = torch.tensor([math.pi - 0.05, -math.pi + 0.05, math.pi], dtype=torch.float64)
    turn = torch.tensor([0.1, -0.1, 0.0], dtype=torch.float64)
    edge = dynamics.step(torch.zeros(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64), phi, turn, 1.0, 1.0)
    np.testing.assert_allclose(edge[2].numpy(), [-math.pi + 0.05, math.pi - 0.05, math.pi], atol=1e-12)


def test_initial_headings_by_hand():
    goal, centers, radii = torch.tensor([0.0, -500.0]), torch.zeros(1, 2), torch.tensor([240.0])
    starts = torch.tensor([[0.0, 500.0], [500.0, -500.0]])
    h = dynamics.initial_headings(starts, goal, centers, radii, smart=True, inflate=1.0)
    # the first start aims past the zone (P1: -90 deg - asin(240 / 500)); the second sees the goal straight ahead
    assert h.tolist() == pytest.approx([math.radians(-90) - math.asin(240 / 500), math.pi], abs=1e-5)
    h = dynamics.initial_headings(starts, goal, centers, radii, smart=False, initial_heading="goal")
    assert h.tolist() == pytest.approx([-math.pi / 2, math.pi], abs=1e-6)
    h = dynamics.initial_headings(starts, goal, centers, radii, smart=False, initial_heading=540.0)  # 540 deg: pi
    assert h.tolist() == pytest.approx([math.pi, math.pi], abs=1e-6)


def test_classify_against_the_segment_distance_from_the_start():
    """The rules (the end-point form of the segment distance, pathrl.geometry.segment_point_dist2) against the
    same rules written with pathrl.geometry.segment_circle_distance (the start-point form): equal but within
    1e-3 of a circle's edge (float32 rounding of the same distance in another order is ~1e-5 there)."""

    def by_distance(sc, p0, p1, t, max_steps):
        dist = segment_circle_distance(p0, p1, torch.cat((sc.centers, sc.goal_tensor.reshape(1, 2))))
        code = torch.where(t >= max_steps, Outcome.TIMEOUT, Outcome.RUNNING)
        code = torch.where(sc.inside_world(p1), code, Outcome.OUT_OF_BOUNDS)
        code = torch.where(dist[:, -1] <= sc.goal_radius, Outcome.SUCCESS, code)
        return torch.where((dist[:, :-1] < sc.radii).any(-1), Outcome.COLLISION, code)

    for name in ("single", "triple"):
        cfg = compose(["debug=smoke", f"scenario={name}"])
        sc = make_scenario(cfg)
        env = make_env(cfg, sc, make_reward(cfg, sc), num_envs=1)
        g = torch.Generator().manual_seed(0)
        n = 50_000
        p0 = torch.rand(n, 2, generator=g) * 1600 - 800
        ang = torch.rand(n, generator=g) * 2 * math.pi
        p1 = torch.stack((p0[:, 0] + torch.cos(ang) * 10, p0[:, 1] + torch.sin(ang) * 10), 1)
        t = torch.randint(0, env.max_steps + 5, (n,), generator=g).float()
        ours = dynamics.classify(sc, p0, p1, t, env.max_steps)
        assert torch.equal(ours, env.classify(p0, p1, t))  # the env calls these rules
        assert torch.equal(ours, by_distance(sc, p0, p1, t, env.max_steps))
        assert set(ours.tolist()) == set(range(5))  # every outcome, running included, occurs
        # segments passing each circle (zones and goal disc) at r + off, |off| <= 1 unit
        for cx, cy, r in [*sc.zones, (*sc.goal, sc.goal_radius)]:
            th, s = torch.rand(n, generator=g) * 2 * math.pi, torch.rand(n, generator=g)
            off = torch.rand(n, generator=g) * 2 - 1
            u = torch.stack((-torch.sin(th), torch.cos(th)), 1)  # the segment's direction, tangent to the circle
            q = torch.stack((cx + (r + off) * torch.cos(th), cy + (r + off) * torch.sin(th)), 1)
            a = q - (s * 10).unsqueeze(1) * u
            b = a + 10 * u
            t0 = torch.zeros(n)
            ours = dynamics.classify(sc, a, b, t0, env.max_steps)
            clear = off.abs() > 1e-3
            assert torch.equal(ours[clear], by_distance(sc, a, b, t0, env.max_steps)[clear])
            inside = clear & (off < 0)
            expected = Outcome.SUCCESS if r == sc.goal_radius else Outcome.COLLISION
            assert (ours[inside] == expected).all()


# ----------------------------------------------------------------------------- the ports
def random_states(sc, n: int, seed: int):
    """``n`` states (x, y, phi, action) in float64: a third near the zones' and the goal's edges, a third near
    the world's border, a third anywhere; actions up to 1.5 x the 15 deg bound (the clamp is tested)."""
    g = np.random.default_rng(seed)
    circles = [*sc.zones, (*sc.goal, sc.goal_radius)]
    (wx0, wx1), (wy0, wy1) = sc.world
    k = n // 3
    pick = g.integers(len(circles), size=k)
    ang = g.uniform(-math.pi, math.pi, k)
    rad = np.array([circles[i][2] for i in pick]) + g.uniform(-3, 12, k)
    cx, cy = np.array([circles[i][0] for i in pick]), np.array([circles[i][1] for i in pick])
    near = np.stack((cx + rad * np.cos(ang), cy + rad * np.sin(ang)), 1)
    border = np.stack((g.uniform(wx0, wx1, k), g.choice([wy0, wy1], k) + g.uniform(-8, 8, k)), 1)
    anywhere = np.stack((g.uniform(wx0, wx1, n - 2 * k), g.uniform(wy0, wy1, n - 2 * k)), 1)
    xy = np.concatenate((near, border, anywhere))
    phi = g.uniform(-math.pi, math.pi, n)
    action = g.uniform(-1.5, 1.5, n) * math.radians(15)
    return xy[:, 0], xy[:, 1], phi, action


def edge_margin(sc, x, y, x1, y1) -> np.ndarray:
    """Each step's smallest distance to a decision edge (a circle's radius, the world's border), float64."""
    margins = [np.minimum.reduce([np.abs(x1 - sc.world[0][0]), np.abs(x1 - sc.world[0][1])])]
    margins.append(np.minimum(np.abs(y1 - sc.world[1][0]), np.abs(y1 - sc.world[1][1])))
    a, b = torch.from_numpy(np.stack((x, y), 1)), torch.from_numpy(np.stack((x1, y1), 1))
    for cx, cy, r in [*sc.zones, (*sc.goal, sc.goal_radius)]:
        d = segment_circle_distance(a, b, torch.tensor([[cx, cy]], dtype=torch.float64))[:, 0].numpy()
        margins.append(np.abs(d - r))
    return np.minimum.reduce(margins)


def torch_step(sc, x, y, phi, action, step, max_turn, max_steps):
    """One step of the torch module in float64: ``(outcome codes, x1, y1)`` as numpy arrays."""
    f64 = torch.float64
    x1, y1, _, dx, dy, _ = dynamics.step(
        torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(phi), torch.from_numpy(action), step, max_turn
    )
    code = dynamics.Outcomes(sc, max_steps)(x1, y1, dx, dy, 1.0 / (step * step), torch.ones(len(x), dtype=f64))[0]
    return code.numpy(), x1.numpy(), y1.numpy()


def one_step_of(fly, x, y, phi, max_steps):
    """``(code, x1, y1)`` of a port's first step: its code when the path ended there, else running."""
    code, k, points = fly(x, y, phi, max_steps)
    return (code if k == 1 else Outcome.RUNNING), points[1][0], points[1][1]


@pytest.mark.parametrize("port", ["scalar", pytest.param("c", marks=pytest.mark.skipif(not HAS_CC, reason="no cc"))])
@pytest.mark.parametrize("name", ["single", "triple"])
def test_ports_match_the_module_on_random_states(name, port):
    """pathrl.scalar.fly_one and pathrl/native/plan.c's pathrl_fly, one step from random states (the episode
    limit 1, a timeout, or 300, running): the same next positions (to float64 rounding: libm's cos and sin
    against torch's) and outcomes, but within 1e-9 of a decision edge."""
    cfg = compose(["debug=smoke", f"scenario={name}"])
    sc = make_scenario(cfg)
    world = World(sc)
    step, max_turn = float(cfg.env.speed) * float(cfg.env.dt), math.radians(float(cfg.env.max_turn_deg))
    n = 3000 if port == "scalar" else 600
    x, y, phi, action = random_states(sc, n, seed=len(name))
    if port == "c":
        from pathrl.native import NativePolicy

        def constant(a):  # an actor with one Linear layer of zero weights: max_turn * tanh(bias) = a
            sd = {"scaler.inv_length": np.float32(0.002), "scaler.time_scale": np.float32(1 / 150), "max_turn": 1.0}
            sd["mlp.0.weight"], sd["mlp.0.bias"] = np.zeros((1, 5)), np.array([math.atanh(a)])
            return NativePolicy(NumpyPolicy(sd))

        nets = [constant(a) for a in action]
        action = np.array([net.decide(0.0, 0.0, 0.0, 0.0) for net in nets])  # the action C flies (float32 bias)
        fly = [
            lambda x0, y0, p0, m, net=net: net.fly(world, x0, y0, p0, step=step, max_turn=max_turn, max_steps=m)
            for net in nets
        ]
    else:
        fly = [
            lambda x0, y0, p0, m, a=a: fly_one(
                world, lambda *_: a, x0, y0, p0, step=step, max_turn=max_turn, max_steps=m
            )
            for a in action
        ]
    for max_steps in (1, 300):
        want, x1, y1 = torch_step(sc, x, y, phi, action, step, max_turn, max_steps)
        got = np.array([one_step_of(f, *s, max_steps) for f, *s in zip(fly, x, y, phi)])
        np.testing.assert_allclose(got[:, 1], x1, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got[:, 2], y1, rtol=0, atol=1e-9)
        clear = edge_margin(sc, x, y, x1, y1) > 1e-9
        assert clear.mean() > 0.99
        np.testing.assert_array_equal(got[clear, 0].astype(np.int64), want[clear])
        outcomes = set(want.tolist())
        assert outcomes >= {Outcome.SUCCESS, Outcome.COLLISION, Outcome.OUT_OF_BOUNDS}
        assert (Outcome.TIMEOUT if max_steps == 1 else Outcome.RUNNING) in outcomes


@pytest.mark.parametrize("name", ["single", "triple"])
@pytest.mark.parametrize("smart", [True, False])
def test_the_planner_flies_the_env_s_paths_to_the_bit(name, smart):
    """pathrl.plan.Planner's batched loop and the env (pathrl.feasible_set.fly) call the same rules: with a
    policy whose output for a row does not depend on the batch (elementwise), every outcome, step count,
    initial heading and point of the 41 x 41 grid's paths is the same float32 number."""
    from pathrl.feasible_set import fly, grid_starts
    from pathrl.plan import Planner

    cfg = compose(["debug=smoke", f"scenario={name}", f"env.smart_heading={str(smart).lower()}"])
    sc = make_scenario(cfg)

    def policy(obs):  # a smooth field of turns, row by row
        x, y, phi, t = obs.unbind(1)
        return (0.3 * torch.sin(0.011 * x + 0.007 * y + phi) + 0.002 * t).unsqueeze(1)

    starts, _ = grid_starts(sc, 41)
    env = make_env(cfg, sc, make_reward(cfg, sc), num_envs=starts.shape[0])
    e = cfg.env
    planner = Planner(
        sc,
        policy,
        speed=e.speed,
        dt=e.dt,
        max_turn_deg=e.max_turn_deg,
        max_steps=e.max_steps,
        smart_heading=e.smart_heading,
        initial_heading=e.initial_heading,
        heading_inflate=e.heading_inflate,
    )
    codes, steps, headings0, paths, _ = planner.rollout(starts)
    want = fly(policy, env, starts)
    assert set(want[0].tolist()) >= {Outcome.SUCCESS, Outcome.COLLISION, Outcome.OUT_OF_BOUNDS}
    assert torch.equal(codes, want[0]) and torch.equal(steps, want[1]) and torch.equal(headings0, want[2])
    assert torch.equal(paths, want[3][: paths.shape[0]])
