"""env.start_margin: the training starts of a random-start map drawn over the start square widened."""

from __future__ import annotations

import torch

from pathrl.build import make_env, make_reward, make_scenario
from pathrl.config import compose


def _starts(*overrides: str, n: int = 4096) -> torch.Tensor:
    cfg = compose(["scenario=triple", *overrides])
    scenario = make_scenario(cfg)
    return make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=n, seed=0).sample_starts(n), scenario


def test_start_margin_widens_the_training_starts_inside_the_world():
    starts, scenario = _starts("env.start_margin=200")
    assert bool((starts.abs() <= 700).all()) and not bool(scenario.inside_zone(starts).any())
    # by hand: the 1400 x 1400 box (1.96e6) less the zones (pi (240^2 + 100^2 + 150^2) = 283,529, all inside it)
    # is free; outside the 1000 x 1000 square lie 0.96e6 of it less the zone at (200, -400)'s part beyond
    # y = -500 (7,744): 952,256 / 1,676,471 = 56.8 % of the free starts (+/- 2.3 % at 3 sigma over 4096)
    outside = (starts.abs() > 500).any(-1).float().mean().item()
    assert 0.545 < outside < 0.591
    # a margin past the world's edge (750) stops at it
    wide, _ = _starts("env.start_margin=400")
    assert bool((wide.abs() <= 750).all()) and wide.abs().max().item() > 740


def test_no_margin_keeps_the_start_square():
    starts, _ = _starts()
    assert bool((starts.abs() <= 500).all())
