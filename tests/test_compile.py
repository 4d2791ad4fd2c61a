"""``agent.compile``: TorchRL's loss under ``torch.compile`` gives the eager update's results to rounding.

The first compiled update compiles (about a minute cold on the 2-core machine); the kernels are kept in
``agent.compile_cache`` (``~/.cache/pathrl/inductor``), so a rerun of these tests compiles in seconds
(docs/results.md, "Compiled updates").
"""

from __future__ import annotations

import os

import pytest
import torch

from pathrl.build import TRANSITION_KEYS, make_agent, make_env, make_replay_buffer, make_reward, make_scenario
from pathrl.errors import ConfigError

from conftest import smoke_cfg


def _world(cfg):
    scenario = make_scenario(cfg)
    return make_env(cfg, scenario, make_reward(cfg, scenario))


@pytest.mark.parametrize("name", ["ddpg", pytest.param("td3", marks=pytest.mark.slow)])  # td3: make test-slow
def test_compiled_updates_match_eager(name, monkeypatch):
    """Six updates from the same networks and the same random state: eager and compiled parameters (with
    their targets) agree to 1e-5; TD3 covers three actor steps and three critic-only steps."""
    monkeypatch.delenv("TORCHINDUCTOR_CACHE_DIR", raising=False)  # agent.compile_cache sets it for this test
    cfg = smoke_cfg(f"agent={name}")
    env = _world(cfg)
    buffer = make_replay_buffer(cfg)
    torch.manual_seed(0)
    buffer.extend(env.rollout(40, break_when_any_done=False).reshape(-1).select(*TRANSITION_KEYS))
    agents = {}
    for compiled in (False, True):
        cfg.agent.compile = compiled
        torch.manual_seed(1)  # the same initial networks
        agents[compiled] = make_agent(cfg.agent, env)
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"] == os.path.expanduser(cfg.agent.compile_cache)
    initial = {k: v.clone() for k, v in agents[False].loss.state_dict().items()}
    for i in range(6):
        losses = {}
        for compiled, agent in agents.items():
            torch.manual_seed(100 + i)  # the same sample (and TD3's target-policy noise)
            losses[compiled] = agent.update(buffer)
        for key in ("loss_actor", "loss_value"):
            torch.testing.assert_close(losses[True][key], losses[False][key], rtol=1e-5, atol=1e-5)
    eager, compiled = (agents[c].loss.state_dict() for c in (False, True))
    assert eager.keys() == compiled.keys()
    for key, value in eager.items():
        torch.testing.assert_close(compiled[key], value, rtol=1e-5, atol=1e-5, msg=lambda m, k=key: f"{k}: {m}")
    moved = [k for k, v in eager.items() if not torch.equal(v, initial[k])]
    layers = [k for k in eager if ".mlp." in k]  # the Linear weights and biases (the rest: the features' buffers)
    # the updates changed the networks (not a comparison of untouched ones), and only their layers
    assert len(moved) > len(layers) // 2 and set(moved) <= set(layers)


def test_compile_cache_is_the_inductor_cache_unless_set(tmp_path, monkeypatch):
    cfg = smoke_cfg("agent.compile=true", f"agent.compile_cache={tmp_path / 'inductor'}")
    env = _world(cfg)
    monkeypatch.delenv("TORCHINDUCTOR_CACHE_DIR", raising=False)
    make_agent(cfg.agent, env)  # compiles nothing yet: the first update does
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "inductor")
    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", str(tmp_path / "mine"))
    make_agent(cfg.agent, env)
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "mine")  # the user's own wins
    monkeypatch.delenv("TORCHINDUCTOR_CACHE_DIR")
    make_agent(smoke_cfg().agent, env)  # compile off: the cache is not touched
    assert "TORCHINDUCTOR_CACHE_DIR" not in os.environ


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("agent.compile=yes", "agent.compile"),
        ("agent.compile=1", "agent.compile"),
        ("agent.compile_cache=''", "agent.compile_cache"),
    ],
)
def test_bad_compile_keys_are_config_errors(override, key):
    cfg = smoke_cfg(override)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        make_agent(cfg.agent, _world(cfg))


@pytest.mark.slow  # make test-slow (.ci/run runs it): keeps make test under 10 minutes
def test_a_compiled_smoke_run_trains(tmp_path, monkeypatch):
    """``python -m pathrl.train debug=smoke agent.compile=true``: the run finishes and its feasible set is what its
    exported policy flies (its updates differ from the eager run's by rounding, so its outcomes need not be the
    stored fingerprint's)."""
    import json

    from omegaconf import OmegaConf

    from pathrl.plan import plan
    from pathrl.train import train

    monkeypatch.delenv("TORCHINDUCTOR_CACHE_DIR", raising=False)
    cfg = smoke_cfg("agent.compile=true", "logging.mcap=false")
    train(cfg, tmp_path)
    fs = json.loads((tmp_path / "feasible_set.json").read_text())
    # the exported policy flown again from every grid start, one path at a time in numpy (pathrl.scalar, not
    # the batched loop that wrote feasible_set.json): the same outcomes and steps, and the coverage their share
    (tmp_path / ".hydra").mkdir()
    OmegaConf.save(cfg, tmp_path / ".hydra" / "config.yaml")
    again = plan(tmp_path, fs["starts"], backend="numpy", reference=False)
    assert again.outcomes == fs["outcomes"] and again.steps.tolist() == fs["steps"]
    assert fs["coverage"] == pytest.approx(100.0 * again.outcomes.count("success") / len(fs["starts"]))
