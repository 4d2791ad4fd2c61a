"""pathrl.native and ``backend=c``: the actor and one path's flight in C, against the PyTorch actor, the numpy
backend, and straight lines and circles worked out by hand; its compiler errors and its cache."""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest
import torch

import pathrl.native as native
from pathrl.agents import PolicyNet
from pathrl.build import make_scenario
from pathrl.config import compose
from pathrl.errors import ConfigError
from pathrl.native import NativePolicy
from pathrl.outcomes import Outcome
from pathrl.plan import Planner, main, plan
from pathrl.scalar import NumpyPolicy, World

from conftest import NEAR_GOAL, finished_smoke_run, random_obs

# CI has a compiler (Debian's gcc): there a missing one fails the tests instead of skipping them
pytestmark = pytest.mark.skipif(
    shutil.which(os.environ.get("CC") or "cc") is None and not os.environ.get("CI"),
    reason="no C compiler (cc or $CC): backend=c is not available",
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A finished smoke run and the checkpoint's best actor (conftest.finished_smoke_run)."""
    return finished_smoke_run(tmp_path_factory.mktemp("native_smoke"))


def constant_net(turn: float | None) -> NumpyPolicy:
    """A relative-input actor whose output layer is zero (it never turns: ``turn=None``) or has a bias so
    large that tanh saturates (it always turns by its bound, 15 deg, to the left)."""
    torch.manual_seed(0)
    zones = [(0.0, 0.0, 240.0)]
    net = PolicyNet(500.0, 300, math.radians(15), hidden=(32, 30), features="relative", goal=(-200, -400), zones=zones)
    with torch.no_grad():
        net.mlp[-1].weight.zero_()
        net.mlp[-1].bias.fill_(0.0 if turn is None else 50.0)
    return NumpyPolicy(net.state_dict())


def test_decide_matches_the_pytorch_actor(run):
    path, _, net = run
    policy = NativePolicy.from_file(path / "policy.pt2")
    # a second net: absolute inputs (5: one past the 4 a pass), hidden widths not multiples of 4
    torch.manual_seed(1)
    other = PolicyNet(500.0, 300, math.radians(15), hidden=(64, 50, 33)).eval()
    other_c = NativePolicy(NumpyPolicy(other.state_dict()))
    # a third: relative inputs without the nearness (the runs saved before agent.near_scale; the run's have it)
    older = PolicyNet(500.0, 300, math.radians(15), (24,), "relative", (-200, -400), [[0, 0, 240]]).eval()
    older_c = NativePolicy(NumpyPolicy(older.state_dict()))
    assert policy.policy.near_scale == 50.0 and older_c.policy.near_scale == 0
    for torch_net, c_net in ((net, policy), (other, other_c), (older, older_c)):
        obs = random_obs(500, 2)
        with torch.no_grad():
            want = torch_net(torch.from_numpy(obs)).numpy()[:, 0]
        got = np.array([c_net.decide(*(float(v) for v in o)) for o in obs])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert policy.max_turn == pytest.approx(math.radians(15))


def test_fly_by_hand():
    """Straight lines of an actor that never turns, ending in each way (tests/test_scalar.py's cases, counted on
    the single zone (0, 0) r 240, the goal (-200, -400) r 20, the world [-750, 750]^2), and a circle."""
    world = World(make_scenario(compose([])))
    straight = NativePolicy(constant_net(None))
    assert straight.decide(400.0, 0.0, 1.0, 3.0) == 0.0

    def fly(policy, x, y, phi, max_steps=300):
        return policy.fly(world, x, y, phi, step=10.0, max_turn=math.radians(15), max_steps=max_steps)

    code, steps, points = fly(straight, 400.0, 0.0, math.pi)  # west: the 17th step enters the zone
    assert (code, steps) == (Outcome.COLLISION, 17) and points[-1][0] == pytest.approx(230.0)
    assert fly(straight, -200.0, -300.0, -math.pi / 2)[:2] == (Outcome.SUCCESS, 8)
    assert fly(straight, 700.0, 300.0, 0.0)[:2] == (Outcome.OUT_OF_BOUNDS, 6)
    code, steps, points = fly(straight, 700.0, 300.0, math.pi / 2, max_steps=4)
    assert (code, steps, points.shape) == (Outcome.TIMEOUT, 4, (5, 2))
    np.testing.assert_allclose(points, [[700.0, 300.0 + 10 * k] for k in range(5)], atol=1e-9)

    # always 15 deg left: a circle of radius step / (2 sin(7.5 deg)) through both loops of the heading
    turning = NativePolicy(constant_net(1.0))
    turn = math.radians(15.0)
    assert turning.decide(400.0, -200.0, 0.0, 0.0) == pytest.approx(turn)
    code, steps, points = fly(turning, 400.0, -200.0, 0.0, max_steps=24)
    radius = 10.0 / (2 * math.sin(turn / 2))
    center = np.array([400.0, -200.0]) + radius * np.array([-math.sin(turn / 2), math.cos(turn / 2)])
    assert (code, steps) == (Outcome.TIMEOUT, 24)
    np.testing.assert_allclose(np.linalg.norm(points - center, axis=1), radius, rtol=0, atol=1e-6)


def test_c_backend_matches_the_numpy_backend(run):
    path, cfg, _ = run
    sc = make_scenario(cfg)
    starts = torch.cat((sc.sample_free_starts(60, torch.Generator().manual_seed(3)), torch.tensor(NEAR_GOAL)))
    a, b = plan(path, starts, backend="numpy"), plan(path, starts, backend="c")
    assert "success" in a.outcomes and len(set(a.outcomes)) >= 3  # several kinds of ending compared
    assert b.outcomes == a.outcomes and b.steps.tolist() == a.steps.tolist() and b.backend == "c"
    np.testing.assert_array_equal(b.headings0, a.headings0)  # the same Python heading0
    for pa, pb in zip(a.paths, b.paths):  # the same double flight; the forwards differ in float32 rounding
        assert pa.shape == pb.shape
        np.testing.assert_allclose(pb, pa, rtol=0, atol=1e-2)
    np.testing.assert_allclose(b.lengths, a.lengths, rtol=1e-4, equal_nan=True)
    assert b.decisions == a.decisions == int(b.steps.sum())
    with pytest.raises(ConfigError, match="^backend c needs a policy with fly"):
        Planner(sc, NumpyPolicy.from_file(path / "policy.pt2"), backend="c")


def test_cli_c_backend(run, capsys):
    path, _, _ = run
    main([str(path), "starts=[[-200,-300],[-250,-350]]", "backend=c"])
    out = capsys.readouterr().out.splitlines()
    want = plan(path, [[-200.0, -300.0], [-250.0, -350.0]])
    assert [line.split()[3] for line in out[1:3]] == want.outcomes
    assert out[3].endswith("(c)") and "flown one at a time" in out[3]


def test_compiled_once_then_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("PATHRL_NATIVE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(native, "_LIB", None)
    native.library()
    (so,) = (tmp_path / "cache").iterdir()  # one library, no temporary file left
    assert so.name.startswith("pathrl_plan_") and so.suffix == ".so"
    stamp = so.stat().st_mtime_ns
    monkeypatch.setattr(native, "_LIB", None)  # as a new process would: found, not compiled again
    native.library()
    assert so.stat().st_mtime_ns == stamp and len(list((tmp_path / "cache").iterdir())) == 1


def test_no_compiler_or_a_failing_one(tmp_path, monkeypatch):
    monkeypatch.setenv("PATHRL_NATIVE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(ConfigError, match=r"^backend c needs a C compiler \('no-such-compiler-here'.*backend=numpy"):
        native.library()
    assert not (tmp_path / "cache").exists()  # nothing written
    monkeypatch.setenv("CC", "false")  # a compiler that fails
    with pytest.raises(ConfigError, match=r"^backend c: .*false could not compile .*plan\.c.*use backend=numpy"):
        native.library()
    assert list((tmp_path / "cache").iterdir()) == []  # its temporary output removed
