"""fly's PolicyNet path: the hidden layers on the rows still flying only, the same bits as the policy on every row.

``pathrl.feasible_set._RowsPolicy`` relies on a row's hidden layers having the same bits in a batch of other
rows (from 4 rows on) and computes the last layer on every row, where the bits depend on the row's place. Here:
that property on this machine for several actors' shapes, and fly's outcomes, steps, initial headings and paths
against fly of the same policy through a plain function (the policy's own call on every row every step).
"""

from __future__ import annotations

import math

import pytest
import torch

from pathrl.agents import PolicyNet
from pathrl.config import load_group
from pathrl.env import make_env
from pathrl.feasible_set import _RowsPolicy, fly, grid_starts
from pathrl.scenario import Scenario

SCENARIO = Scenario.from_config(load_group("scenario", "single"))
GOAL, ZONES = SCENARIO.goal, SCENARIO.zones

NETS = [
    {"features": "absolute", "hidden": (64, 48)},
    {"features": "relative", "hidden": (128, 128), "goal": GOAL, "zones": ZONES, "near_scale": 50.0},
    {"features": "relative", "hidden": (256, 256, 64), "goal": GOAL, "zones": ZONES},
]


def _net(seed: int, kwargs: dict) -> PolicyNet:
    torch.manual_seed(seed)
    net = PolicyNet(500.0, 300, math.radians(15), **kwargs).eval()
    with torch.no_grad():  # turns of a trained actor's size: paths that end at many different steps
        net.mlp[-1].weight.mul_(8.0)
    return net


@pytest.mark.parametrize("kwargs", NETS)
def test_a_rows_hidden_layers_have_the_same_bits_in_any_batch(kwargs):
    net = _net(0, kwargs)
    g = torch.Generator().manual_seed(1)
    u = torch.rand(3000, 4, generator=g)
    obs = torch.stack((u[:, 0] * 1500 - 750, u[:, 1] * 1500 - 750, (u[:, 2] * 2 - 1) * math.pi, u[:, 3] * 300), -1)
    rows = _RowsPolicy(net)
    with torch.no_grad():
        features = rows.features(obs)
        full = rows.hidden_layers(features)
        for m in [*range(_RowsPolicy.MIN_ROWS, _RowsPolicy.MIN_ROWS + 40), 100, 257, 1000, 2999]:
            idx = torch.randperm(len(obs), generator=g)[:m].sort().values
            assert torch.equal(rows.hidden_layers(features[idx]), full[idx]), m


@pytest.mark.parametrize("kwargs", NETS)
def test_fly_gives_the_policys_own_outcomes_steps_and_paths(kwargs):
    net = _net(2, kwargs)
    starts, _ = grid_starts(SCENARIO, 41)
    env = make_env(SCENARIO, "apf_delta", num_envs=len(starts), seed=0)
    with torch.no_grad():
        assert _RowsPolicy.of(net, env.reset()["observation"]) is not None  # the rows' path is taken
        ours = fly(net, env, starts)
        plain = fly(lambda obs: net(obs), env, starts)  # not a PolicyNet: its own call on every row
    for a, b in zip(ours[:4], plain[:4]):
        assert torch.equal(a, b)
    steps = ours[1]
    assert len(set(steps.tolist())) > 20 and int(steps.min()) < int(steps.max()) / 4  # rows end at many steps


def test_other_policies_take_their_own_call():
    net = _net(3, NETS[0])
    obs = torch.zeros(200, 4)
    assert _RowsPolicy.of(lambda o: net(o), obs) is None
    assert _RowsPolicy.of(net, obs[: 2 * _RowsPolicy.MIN_ROWS - 1]) is None  # a small batch
    handle = net.mlp[0].register_forward_hook(lambda module, args, out: out * 2)
    try:
        assert _RowsPolicy.of(net, obs) is None  # a hook the rows' path would skip
    finally:
        handle.remove()
    assert _RowsPolicy.of(net, obs) is not None
