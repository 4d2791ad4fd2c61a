"""The three-zone overlays (docs/results.md, three zones): each composes and trains on the smoke config; the
specialised agent, trained with its overlay, flies from (400, 400) to the goal."""

from __future__ import annotations

import json
import math

import pytest
import torch

from pathrl.build import make_env, make_reward, make_scenario
from pathrl.schedule import BestKeeper
from pathrl.train import train

from conftest import full_cfg

OVERLAYS = ("triple_specialised", "triple_generalist", "triple_paper")


def overlay_cfg(name: str, *overrides: str):
    return full_cfg(f"experiment={name}", "logging.mcap=false", *overrides)


@pytest.mark.parametrize("name", OVERLAYS)
def test_overlay_composes_the_triple_scenario(name):
    cfg = overlay_cfg(name)
    assert cfg.scenario.name == "triple" and len(cfg.scenario.zones) == 3
    if name == "triple_generalist":  # the default on the three zones
        assert cfg == full_cfg("scenario=triple", "logging.mcap=false")
    else:
        assert cfg.reward.name == "apf_multi" and list(cfg.scenario.start) == [400, 400]


@pytest.mark.parametrize("name", OVERLAYS)
def test_overlay_smoke_run_completes(name, tmp_path):
    area = train(overlay_cfg(name, "debug=smoke"), tmp_path)
    fs = json.loads((tmp_path / "feasible_set.json").read_text())
    # the free start area by hand: the 1000 x 1000 square less the zones of radius 240 and 100 (inside it) and the
    # part inside it of the zone of radius 150 at (200, -400), 100 from the edge y = -500, whose segment beyond the
    # edge is 150^2 acos(100/150) - 100 sqrt(150^2 - 100^2) = 7743.7: 724,686.2 in all (Scenario.free_start_area
    # counts a 2001 x 2001 grid for a zone that crosses the square's edge: 724,953.6, 0.04 % more)
    free = 1000.0**2 - math.pi * (240.0**2 + 100.0**2) - (math.pi * 150.0**2 - 7743.71)
    successes = fs["outcomes"].count("success")
    assert area == pytest.approx(fs["feasible_area"]) == pytest.approx(successes / len(fs["outcomes"]) * free, rel=5e-4)
    assert (tmp_path / "policy.pt2").is_file() and (tmp_path / "feasible_set.png").is_file()


@pytest.mark.slow
def test_specialised_agent_flies_from_400_400_to_the_goal(tmp_path):
    """The paper's section 4 result: the deterministic path from (400, 400) reaches the goal
    without entering a zone (training with the overlay, a few minutes on 2 CPU cores)."""
    from pathrl.feasible_set import fly
    from pathrl.rewards import Outcome

    cfg = overlay_cfg("triple_specialised", "logging.progress=false", "evaluation.grid=31")
    train(cfg, tmp_path)
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=1, seed=0)
    policy = torch.export.load(str(tmp_path / "policy.pt2")).module()
    outcome, steps, _, paths, _ = fly(policy, env, torch.tensor([[400.0, 400.0]]))
    assert Outcome.name(int(outcome[0])) == "success"
    path = paths[: int(steps[0]) + 1, 0]
    # no point of the path inside a zone (the env also tests every segment)
    d = torch.cdist(path, scenario.centers)
    assert (d >= scenario.radii).all()


def test_keep_best_start_ranks_success_then_shorter_path_then_coverage():
    """evaluation.keep_best=start: a policy that succeeds from the start beats any that does not,
    whatever the coverage; among those that succeed the shorter path from the start wins."""
    from pathrl.feasible_set import FeasibleSet
    from pathrl.rewards import Outcome

    cfg = overlay_cfg("triple_specialised")
    scenario = make_scenario(cfg)
    starts = torch.tensor([[400.0, 400.0], [0.0, 400.0], [-400.0, 0.0], [400.0, -100.0]])
    S, C = Outcome.SUCCESS, Outcome.COLLISION

    def fs(outcomes, steps):
        return FeasibleSet(starts, torch.zeros(4), torch.tensor(outcomes), torch.tensor(steps), {}, 1.0)

    fails_from_start_full_elsewhere = fs([C, S, S, S], [5, 100, 100, 100])  # coverage 75
    around_the_zone = fs([S, C, C, C], [180, 5, 5, 5])  # coverage 25, 180 steps
    through_the_passage = fs([S, C, C, C], [110, 5, 5, 5])  # coverage 25, 110 steps
    through_the_passage_wider = fs([S, S, C, C], [110, 100, 5, 5])  # coverage 50
    score = [
        BestKeeper.from_config(cfg, scenario).score(f)
        for f in (fails_from_start_full_elsewhere, around_the_zone, through_the_passage, through_the_passage_wider)
    ]
    assert score == sorted(score) and len(set(score)) == 4
    assert score[0] == 75.0
    # the coverage mode ranks by coverage alone
    plain = overlay_cfg("triple_specialised", "evaluation.keep_best=coverage")
    assert BestKeeper.from_config(plain, scenario).score(fails_from_start_full_elsewhere) == 75.0
    assert BestKeeper.from_config(plain, scenario).score(around_the_zone) == 25.0
