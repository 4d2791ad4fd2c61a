"""env.random_heading_share: a share of the training starts begins at a uniform random heading (issue 30 part 1)."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from pathrl.env import make_env
from pathrl.errors import ConfigError


def headings(env) -> torch.Tensor:
    return env.reset()["observation"][:, 2].double()


def test_share_zero_draws_nothing_and_keeps_the_smart_heading():
    a = make_env("single", "apf_delta", num_envs=500, seed=3)
    b = make_env("single", "apf_delta", num_envs=500, seed=3, random_heading_share=0.0)
    obs_a, obs_b = a.reset()["observation"], b.reset()["observation"]
    assert torch.equal(obs_a, obs_b)
    assert torch.equal(a.sample_starts(7), b.sample_starts(7))  # the generator is where it was
    starts = obs_a[:, :2]
    assert torch.allclose(obs_a[:, 2], a.initial_headings(starts))


def test_share_one_gives_uniform_headings_on_drawn_starts_only():
    env = make_env("single", "apf_delta", num_envs=4000, seed=0, random_heading_share=1.0)
    obs = env.reset()["observation"].double()
    smart = env.initial_headings(obs[:, :2].float()).double()
    h = obs[:, 2]
    assert ((h > -math.pi) & (h <= math.pi)).all()
    assert float((h - smart).abs().lt(1e-6).double().mean()) < 0.01
    # uniform on the circle: the mean of cos and sin within 4 standard errors (sqrt(1/2 / 4000) = 0.0112) of 0,
    # and each quarter holds 1/4 within 4 standard errors (0.0068)
    assert abs(float(torch.cos(h).mean())) < 0.045 and abs(float(torch.sin(h).mean())) < 0.045
    quarter = torch.floor((h + math.pi) / (math.pi / 2)).clamp(max=3)
    for q in range(4):
        assert abs(float((quarter == q).double().mean()) - 0.25) < 0.028
    # the starts a reset is given (evaluation, the feasible set) keep the smart heading
    given = env.reset(TensorDict({"start": obs[:, :2].float()}, batch_size=[4000]))["observation"]
    assert torch.allclose(given[:, 2], smart.float())


def test_share_half_replaces_about_half():
    env = make_env("single", "apf_delta", num_envs=4000, seed=1, random_heading_share=0.5)
    obs = env.reset()["observation"]
    same = (obs[:, 2] - env.initial_headings(obs[:, :2])).abs() < 1e-6
    # 2000 expected kept; a random heading equal to the smart one has probability ~0; 4 sd = 4 sqrt(1000) = 126
    assert abs(int(same.sum()) - 2000) < 127


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_share_out_of_range_is_an_error_naming_the_key(bad):
    with pytest.raises(ConfigError, match="env.random_heading_share must be in"):
        make_env("single", "apf_delta", num_envs=4, seed=0, random_heading_share=bad)
