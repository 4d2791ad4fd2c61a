"""agent.features=relative: the goal's and zones' bearing and distance as network inputs (pathrl.agents)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pathrl.agents import PolicyNet, RelativeFeatures
from pathrl.errors import ConfigError

from conftest import smoke_cfg

GOAL, ZONES = [-200.0, -400.0], [[0.0, 0.0, 240.0]]


def test_relative_features_by_hand():
    f = RelativeFeatures(500.0, 300, GOAL, ZONES)
    # at (-200, -300) heading south (-90 deg): the goal 100 ahead; the zone's centre (0, 0) at distance 360.56,
    # its direction (200, 300) / 360.56; heading (0, -1): cos = -300 / 360.56, sin = (0 * 300 - (-1) * 200) / 360.56
    # (positive: to the left, east when flying south); edge distance (360.56 - 240) / 500.
    # at (0, 300) heading east: the goal at (-200, -700) / 728.01 (cos -0.2747, sin -0.9615: right, behind),
    # the zone straight to the right, 300 away (cos 0, sin -1), edge 60 / 500.
    obs = torch.tensor([[-200.0, -300.0, -math.pi / 2, 0.0], [0.0, 300.0, 0.0, 150.0]])
    out = f(obs)
    d = math.hypot(200, 300)
    g = math.hypot(200, 700)
    base = [[-0.4, -0.6, 0.0, -1.0, -1.0], [0.0, 0.6, 1.0, 0.0, 0.0]]
    # columns: base 5, cos (goal, zone), sin (goal, zone), edge (goal, zone)
    expected = [
        base[0] + [1.0, -300 / d, 0.0, 200 / d, 100 / 500, (d - 240) / 500],
        base[1] + [-200 / g, 0.0, -700 / g, -1.0, g / 500, 60 / 500],
    ]
    assert out.shape == (2, 11) and f.n_out == 11
    torch.testing.assert_close(out, torch.tensor(expected), atol=2e-6, rtol=0)


def test_nearness_inputs_by_hand():
    # agent.near_scale = 50: the same 11 inputs, then exp(-e / 50) of the goal's and the zone's distance e
    f = RelativeFeatures(500.0, 300, GOAL, ZONES, near_scale=50.0)
    plain = RelativeFeatures(500.0, 300, GOAL, ZONES)
    # (-200, -300): the goal 100 away, the zone's edge 120.56 away; (0, 250): the goal 680.07, the edge 10
    obs = torch.tensor([[-200.0, -300.0, -math.pi / 2, 0.0], [0.0, 250.0, 0.0, 150.0]])
    out = f(obs)
    assert out.shape == (2, 13) and f.n_out == 13
    torch.testing.assert_close(out[:, :11], plain(obs), atol=0, rtol=0)
    d, g = math.hypot(200, 300), math.hypot(200, 650)
    expected = [[math.exp(-2.0), math.exp(-(d - 240) / 50)], [math.exp(-g / 50), math.exp(-0.2)]]
    torch.testing.assert_close(out[:, 11:], torch.tensor(expected), atol=1e-6, rtol=1e-5)
    # in the state dict (the numpy and C planners read it there); without it, the older runs' 11 inputs
    assert float(f.state_dict()["near_scale"]) == 50.0 and "near_scale" not in plain.state_dict()


def test_relative_policy_takes_the_raw_observation_and_its_bound():
    net = PolicyNet(500.0, 300, math.radians(15), hidden=(16,), features="relative", goal=GOAL, zones=ZONES)
    a = net(torch.tensor([[400.0, 400.0, 0.0, 0.0], [-210.0, -390.0, 1.0, 3.0]]))
    assert a.shape == (2, 1) and bool(a.abs().max() <= math.radians(15))
    assert net.mlp[0].in_features == 11


def test_a_bad_features_value_is_a_config_error_naming_the_key(tmp_path):
    from pathrl.train import train

    with pytest.raises(ConfigError, match="agent.features"):
        train(smoke_cfg("agent.features=polar", "logging.mcap=false"), tmp_path / "run")
    assert not (tmp_path / "run" / "policy.pt2").exists()


def test_a_relative_smoke_run_exports_policies_that_match_its_actor(tmp_path):
    # the exported policy.pt2 and policy.onnx take the same raw [N, 4] input and compute the features inside
    from pathrl.export import onnx_available
    from pathrl.train import train

    cfg = smoke_cfg("agent.features=relative", "logging.mcap=false", f"logging.onnx={str(onnx_available()).lower()}")
    train(cfg, tmp_path)
    state = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    net = PolicyNet(
        500.0,
        int(cfg.env.max_steps),
        math.radians(15),
        list(cfg.agent.hidden),
        "relative",
        GOAL,
        ZONES,
        near_scale=float(cfg.agent.near_scale),
    )
    assert net.mlp[0].in_features == 13  # the default's nearness inputs
    net.load_state_dict(state["best"]["actor"])
    obs = torch.tensor([[400.0, 400.0, 0.3, 0.0], [-300.0, 100.0, -2.0, 17.0], [0.0, -450.0, 3.1, 119.0]])
    with torch.no_grad():
        expected = net(obs)
    exported = torch.export.load(tmp_path / "policy.pt2").module()
    torch.testing.assert_close(exported(obs), expected, atol=1e-6, rtol=0)
    if onnx_available():
        from pathrl.export import load_onnx

        onnx_model = load_onnx(tmp_path / "policy.onnx")
        (onnx_out,) = onnx_model.run(None, {onnx_model.get_inputs()[0].name: obs.numpy()})
        np.testing.assert_allclose(onnx_out, expected.numpy(), atol=1e-5)
