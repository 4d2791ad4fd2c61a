"""experiment=any_map through the training pipeline's builders, its key checks, and its exported programs."""

from __future__ import annotations

import pytest
import torch

from pathrl.anymap.env import AnyMapEnv
from pathrl.build import make_agent, make_env, make_eval_env, make_reward, make_scenario
from pathrl.config import compose
from pathrl.errors import ConfigError

SMALL = ["experiment=any_map", "any_map.maps=6", "env.num_envs=8", "agent.hidden=[16,16]"]


def _built(extra=()):
    cfg = compose(SMALL + list(extra))
    scenario = make_scenario(cfg)
    return cfg, scenario, make_reward(cfg, scenario)


def test_training_and_evaluation_envs():
    """The training env draws the training maps (seeds 1,000,000-1,000,005, 1-5 zones then 1); the evaluation
    env flies scenario's map (random3_s500000) in every slot; the agent reads the map inputs."""
    cfg, scenario, reward = _built()
    env = make_env(cfg, scenario, reward)
    assert isinstance(env, AnyMapEnv) and env.layouts.seeds == list(range(1_000_000, 1_000_006))
    assert env.layouts.mask.sum(1).tolist() == [1, 2, 3, 4, 5, 1]
    ev = make_eval_env(cfg, scenario, reward, 4)
    assert len(ev.layouts) == 1 and ev.layouts.mask[0].sum() == 3
    assert torch.equal(ev.layouts.goal[0], torch.tensor(scenario.goal, dtype=torch.float32))
    agent = make_agent(cfg.agent, env)
    assert type(agent.policy).__name__ == "MapPolicyNet"
    td = env.rollout(3, agent.actor)
    assert td["observation"].shape == (8, 3, 30)
    # a plain run is untouched: PathPlanningEnv
    plain = compose(["debug=smoke"])
    assert type(make_env(plain, make_scenario(plain), make_reward(plain, make_scenario(plain)))).__name__ == (
        "PathPlanningEnv"
    )


@pytest.mark.parametrize(
    "override, message",
    [
        ("any_map.nearest=6", "any_map.nearest must be an integer in \\[1, 5\\]"),
        ("any_map.maps=0", "any_map.maps must be an integer >= 1"),
        ("any_map.subgoal=1", "any_map.subgoal must be true or false"),
        ("+any_map.colour=3", "any_map.colour is not a key of the any_map group"),
    ],
)
def test_bad_keys(override, message):
    cfg, scenario, reward = _built([override])
    with pytest.raises(ConfigError, match=message):
        make_env(cfg, scenario, reward)


def test_a_map_the_subgoal_cannot_fly_is_refused_before_any_work():
    """pathrl.validation (every tool's check before any work): a training pool with overlapping zones
    (scenario.min_gap < 0) or an evaluation map whose zones overlap, with the subgoal on; the same maps pass
    with any_map.subgoal=false (the subgoal is what needs disjoint zones)."""
    from omegaconf import OmegaConf

    from pathrl.validation import validate_cfg

    cfg = OmegaConf.to_container(compose(["experiment=any_map"]), resolve=True)
    validate_cfg({**cfg, "scenario": {**cfg["scenario"], "min_gap": 0}})  # touching zones: the subgoal flies them
    with pytest.raises(ConfigError, match=r"^scenario.min_gap \(-1\) with any_map.subgoal=true"):
        validate_cfg({**cfg, "scenario": {**cfg["scenario"], "min_gap": -1}})
    triple = OmegaConf.to_container(compose(["scenario=triple"]), resolve=True)["scenario"]
    validate_cfg({**cfg, "scenario": triple})  # disjoint: 20.6 units between zones 0 and 2
    # zone 1 moved from (200, -400) to (200, -300): 360.6 between centres, radii 240 + 150
    triple["zones"][1]["center"] = [200, -300]
    with pytest.raises(ConfigError, match=r"^scenario.zones: zones 0 and 1 of scenario 'triple' overlap"):
        validate_cfg({**cfg, "scenario": triple})
    validate_cfg({**cfg, "scenario": triple, "any_map": {**cfg["any_map"], "subgoal": False}})


def test_exported_program_takes_the_map(tmp_path):
    """policy.pt2's program (RunDir.stage_policy) and policy.onnx on observations of several maps: the training
    network's actions, and the features are inside (a different map, the same position: another action)."""
    from pathrl.run_dir import RunDir

    cfg, scenario, reward = _built()
    env = make_env(cfg, scenario, reward)
    policy = make_agent(cfg.agent, env).policy
    obs = env.reset()["observation"]
    program = RunDir(tmp_path).stage_policy(policy).module()
    with torch.no_grad():
        assert torch.allclose(program(obs), policy(obs), atol=1e-6)
        other = obs.clone()
        other[:, 10:] = obs.roll(1, 0)[:, 10:]  # another agent's zones
        assert not torch.allclose(program(other), program(obs))
    from pathrl.export import export_onnx, onnx_available

    if onnx_available():  # policy.onnx: one input [batch, 30], the same actions
        import onnxruntime as ort

        session = ort.InferenceSession(str(export_onnx(policy, tmp_path / "policy.onnx")))
        (inp,) = session.get_inputs()
        assert inp.shape[1] == 30
        with torch.no_grad():
            out = session.run(None, {inp.name: obs.numpy()})[0]
            assert torch.allclose(torch.from_numpy(out), policy(obs), atol=1e-5)


@pytest.mark.slow
def test_a_trained_run_plans_and_evaluates_on_other_maps(tmp_path):
    """A smoke run of experiment=any_map (about 25 s): its policy.pt2 flies scenario=triple through
    pathrl.evaluate, the planner (map_planner) and the batched evaluation with the same outcomes; the numpy
    backend is refused in one line."""
    from omegaconf import OmegaConf

    from pathrl.anymap.evaluate import evaluate_maps
    from pathrl.anymap.planning import map_planner
    from pathrl.config import load_group
    from pathrl.evaluate import evaluate_run
    from pathrl.feasible_set import grid_starts
    from pathrl.plan import Planner
    from pathrl.run_dir import RunDir
    from pathrl.scenario import Scenario
    from pathrl.train import train

    run = tmp_path / "run"
    cfg = compose(["experiment=any_map", "debug=smoke", "any_map.maps=10", "logging.csv=true"])
    train(cfg, run)
    (run / ".hydra").mkdir()
    OmegaConf.save(cfg, run / ".hydra" / "config.yaml")  # as Hydra's app writes it
    rd = RunDir(run)
    triple = Scenario.from_config(load_group("scenario", "triple"))
    starts, _ = grid_starts(triple, 11)
    plan = map_planner(rd, "triple")(starts, reference=False)
    keys = ("speed", "dt", "max_turn_deg", "max_steps", "smart_heading", "initial_heading", "heading_inflate")
    batched = evaluate_maps(
        rd.load_policy(), [triple], make_reward(cfg, triple), 11, 5, **{k: cfg.env[k] for k in keys}
    )
    assert plan.codes.tolist() == batched[0].outcomes.tolist()
    fs, _ = evaluate_run(run, ["scenario=triple", "evaluation.grid=11"], out=tmp_path / "eval")
    assert torch.equal(fs.starts, starts) and fs.outcomes.tolist() == plan.codes.tolist()
    with pytest.raises(ConfigError, match="backend=numpy: an any-map run"):
        Planner.from_run(rd, backend="numpy")
    # pathrl.compare with scenario=triple: its shipped-planner rows fly triple (the env's outcomes and steps, and
    # map_planner's), the decision is timed with the map's columns (a [1, 4] state would not fit the program)
    from pathrl.compare.run import compare_run
    from pathrl.compare.starts import random_starts

    cmp = compare_run(run, starts=6, decisions=1, repeats=5, overrides=["scenario=triple"], out=tmp_path / "cmp")
    pts = random_starts(triple, 6, 0)
    ref = map_planner(rd, "triple")(pts, reference=False)
    for name in ("ddpg_batched", "planner_batched", "planner_single"):
        assert cmp.methods[name].outcomes.tolist() == ref.codes.tolist(), name
        assert cmp.methods[name].steps.tolist() == ref.steps.tolist(), name
    assert cmp.methods["planner_batched"].backend in ("torch", "onnx")
