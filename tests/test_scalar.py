"""pathrl.scalar and ``backend=numpy``: the actor in numpy, the initial heading and one path in Python scalars,
against the PyTorch actor, pathrl.geometry's smart heading, the batched loop and paths worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pathrl.build import make_scenario
from pathrl.config import compose
from pathrl.errors import ConfigError
from pathrl.geometry import smart_heading
from pathrl.outcomes import Outcome
from pathrl.plan import Planner, main, plan
from pathrl.scalar import NumpyPolicy, World, fly_one, heading0

from conftest import NEAR_GOAL, finished_smoke_run, random_obs


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A finished smoke run and the checkpoint's best actor (conftest.finished_smoke_run)."""
    return finished_smoke_run(tmp_path_factory.mktemp("scalar_smoke"))


class Constant:
    """A policy that always turns by ``turn`` rad, with the two faces the planners call."""

    def __init__(self, turn: float) -> None:
        self.turn = turn

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.full((obs.shape[0], 1), self.turn)

    def decide(self, x: float, y: float, phi: float, t: float) -> float:
        return self.turn


# ----------------------------------------------------------------------------- the actor
def test_numpy_policy_matches_the_pytorch_actor(run):
    from pathrl.agents import PolicyNet

    path, _, net = run
    policy = NumpyPolicy.from_file(path / "policy.pt2")
    # the default's relative inputs with their nearness: 5 + 4 x (goal + 1 zone)
    assert policy.relative and policy.near_scale == 50.0 and policy.n_in == 13
    # a second net: absolute inputs, three hidden layers of other widths, other weights
    torch.manual_seed(1)
    other = PolicyNet(500.0, 300, math.radians(15), hidden=(64, 48, 32)).eval()
    other_np = NumpyPolicy(other.state_dict())
    assert not other_np.relative and len(other_np.weights) == 4
    # a third: relative inputs without the nearness (the runs saved before agent.near_scale)
    older = PolicyNet(500.0, 300, math.radians(15), (24,), "relative", (-200, -400), [[0, 0, 240]]).eval()
    older_np = NumpyPolicy(older.state_dict())
    assert older_np.relative and older_np.near_scale == 0 and older_np.n_in == 11
    for n, seed in ((1, 0), (7, 1), (500, 2)):
        obs = random_obs(n, seed)
        for torch_net, np_net in ((net, policy), (other, other_np), (older, older_np)):
            with torch.no_grad():
                want = torch_net(torch.from_numpy(obs)).numpy()
            got = np_net(obs)
            assert got.shape == (n, 1) and got.dtype == np.float32
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
            one = [np_net.decide(*(float(v) for v in o)) for o in obs]
            np.testing.assert_allclose(np.array(one)[:, None], want, rtol=0, atol=1e-5)
    assert abs(policy(random_obs(2000, 3))).max() <= math.radians(15) + 1e-7


def test_numpy_policy_bad_inputs(run, tmp_path):
    path, _, net = run
    with pytest.raises(ConfigError, match="^not a PolicyNet state dict"):
        NumpyPolicy({"mlp.0.weight": np.zeros((4, 5))})
    sd = dict(net.state_dict())
    sd["mlp.0.weight"] = sd["mlp.0.weight"][:, :5]  # 5 inputs where the relative features give 13
    with pytest.raises(ConfigError, match="first layer takes 13 inputs"):
        NumpyPolicy(sd)
    bad = tmp_path / "policy.pt2"
    bad.write_bytes((path / "policy.pt2").read_bytes()[:1000])
    with pytest.raises(ConfigError, match=f"^{bad}: cannot load the exported policy"):
        NumpyPolicy.from_file(bad)


# ----------------------------------------------------------------------------- the initial heading
@pytest.mark.parametrize("scenario", ["single", "triple"])
def test_heading0_matches_smart_heading(scenario):
    cfg = compose([f"scenario={scenario}"])
    sc = make_scenario(cfg)
    world = World(sc)
    starts = sc.sample_free_starts(400, torch.Generator().manual_seed(7))
    for inflate in (1.0, 1.05):
        want = smart_heading(starts, sc.goal_tensor, sc.centers, sc.radii, inflate).double().numpy()
        got = np.array([heading0(world, x, y, inflate=inflate) for x, y in starts.double().tolist()])
        diff = np.angle(np.exp(1j * (got - want)))  # across the +-pi seam too
        assert np.abs(diff).max() < 1e-4  # float64 here, float32 there
        assert (got > -math.pi).all() and (got <= math.pi).all()
    assert heading0(world, 100.0, 200.0, smart=False, initial_heading=30) == pytest.approx(math.radians(30))
    assert heading0(world, 100.0, 200.0, smart=False, initial_heading=540) == pytest.approx(math.pi)
    gx, gy = sc.goal
    assert heading0(world, 100.0, 200.0, smart=False, initial_heading="goal") == pytest.approx(
        math.atan2(gy - 200.0, gx - 100.0)
    )


def test_heading0_by_hand():
    """smart_heading's example: from (0, 500) to (0, -500) past a zone of radius 240 at the origin, both tangent
    points equally near: P1, at the centre's direction -90 deg less asin(240 / 500) (28.69 deg)."""
    sc = make_scenario(compose(["scenario.goal=[0,-500]"]))
    world = World(sc)
    assert math.degrees(heading0(world, 0.0, 500.0, inflate=1.0)) == pytest.approx(-118.69, abs=0.005)
    # in line of sight of the goal (0, -500) the heading is straight at it: west from (400, -500)
    assert heading0(world, 400.0, -500.0) == pytest.approx(math.pi)


# ----------------------------------------------------------------------------- one path
def test_fly_one_by_hand():
    """Straight lines (a policy that never turns) ending in each way, counted by hand on the single zone
    (centre (0, 0), radius 240), the goal (-200, -400) with radius 20 and the world [-750, 750]^2."""
    world = World(make_scenario(compose([])))

    def fly(x, y, phi, max_steps=300):
        return fly_one(world, lambda *_: 0.0, x, y, phi, step=10.0, max_turn=math.radians(15), max_steps=max_steps)

    # west from (400, 0): after 16 steps at (240, 0), 240 from the centre (not inside); the 17th enters
    code, steps, points = fly(400.0, 0.0, math.pi)
    assert (code, steps) == (Outcome.COLLISION, 17) and points[-1][0] == pytest.approx(230.0)
    # south from (-200, -300): the 8th step ends at (-200, -380), 20 from the goal (within goal_radius)
    assert fly(-200.0, -300.0, -math.pi / 2)[:2] == (Outcome.SUCCESS, 8)
    # east from (700, 300): (750, 300) after 5 steps is still inside the world; the 6th leaves it
    assert fly(700.0, 300.0, 0.0)[:2] == (Outcome.OUT_OF_BOUNDS, 6)
    code, steps, points = fly(700.0, 300.0, math.pi / 2, max_steps=4)  # north, 4 steps allowed
    assert (code, steps, len(points)) == (Outcome.TIMEOUT, 4, 5)
    np.testing.assert_allclose(points, [[700.0, 300.0 + 10 * k] for k in range(5)], atol=1e-9)


def test_constant_turn_with_both_loops():
    """A constant left turn flies a circle of radius step / (2 sin(turn / 2)): both loops, the actions clamped."""
    sc = make_scenario(compose([]))
    turn = math.radians(15.0)
    kw = dict(max_steps=24, max_turn_deg=15.0)
    batched = Planner(sc, Constant(1.0), **kw)([[400.0, -200.0]], headings0=[0.0], reference=False)
    alone = Planner(sc, Constant(1.0), backend="numpy", **kw)([[400.0, -200.0]], headings0=[0.0], reference=False)
    radius = 10.0 / (2 * math.sin(turn / 2))
    center = np.array([400.0, -200.0]) + radius * np.array([-math.sin(turn / 2), math.cos(turn / 2)])
    for result in (batched, alone):
        assert result.outcomes == ["timeout"] and result.steps.tolist() == [24]
        np.testing.assert_allclose(np.linalg.norm(result.paths[0] - center, axis=1), radius, rtol=0, atol=1e-3)
    assert alone.decisions == 24 and alone.backend == "numpy"
    with pytest.raises(ConfigError, match="^backend numpy needs a policy with decide"):
        Planner(sc, lambda obs: obs[:, :1], backend="numpy")


def test_numpy_backend_matches_the_batched_loop(run):
    path, cfg, _ = run
    sc = make_scenario(cfg)
    starts = torch.cat((sc.sample_free_starts(60, torch.Generator().manual_seed(3)), torch.tensor(NEAR_GOAL)))
    a, b = plan(path, starts), plan(path, starts, backend="numpy")
    assert "success" in a.outcomes and len(set(a.outcomes)) >= 3  # several kinds of ending compared
    assert b.outcomes == a.outcomes and b.steps.tolist() == a.steps.tolist()
    np.testing.assert_allclose(b.headings0, a.headings0, rtol=0, atol=1e-5)
    for pa, pb in zip(a.paths, b.paths):  # float64 against float32 through up to 300 steps of feedback
        assert pa.shape == pb.shape
        np.testing.assert_allclose(pb, pa, rtol=0, atol=1e-2)
    np.testing.assert_allclose(b.lengths, a.lengths, rtol=1e-4, equal_nan=True)
    np.testing.assert_array_equal(b.optimum, a.optimum)
    assert b.decisions == int(b.steps.sum()) and a.decisions == int(a.steps.max())


def test_cli_numpy_backend(run, capsys):
    path, _, _ = run
    main([str(path), "starts=[[-200,-300],[-250,-350]]", "backend=numpy"])
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["start", "heading0", "outcome", "steps", "length", "optimum", "ratio"]
    want = plan(path, [[-200.0, -300.0], [-250.0, -350.0]])
    assert [line.split()[3] for line in out[1:3]] == want.outcomes
    assert out[3].endswith("(numpy)") and "flown one at a time" in out[3]
