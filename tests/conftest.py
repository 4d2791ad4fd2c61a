"""Shared test set-up: one compose helper and the session's smoke runs (each trained once per suite).

``smoke_cfg(*overrides)`` composes the real config (``conf/``) shrunk by ``debug=smoke``, as
``python -m pathrl.train debug=smoke OVERRIDES`` would; MCAP logging stays on, as it is by default.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pathrl.config import compose

# The tests use small batches; one thread is faster than two on the shared 2-core machine.
torch.set_num_threads(1)


# starts near the goal (-200, -400): the smoke policy (3 % coverage) reaches it from some of them
NEAR_GOAL = [[-250.0, -350.0], [-200.0, -300.0], [-150.0, -420.0], [-260.0, -440.0], [-120.0, -380.0]]


def random_obs(n: int, seed: int) -> np.ndarray:
    """``n`` raw observations ``[x, y, phi, t]`` across the world, headings and times, float32."""
    g = np.random.default_rng(seed)
    return g.uniform([-750, -750, -math.pi, 0], [750, 750, math.pi, 300], (n, 4)).astype(np.float32)


def smoke_cfg(*overrides: str):
    """The root config with ``debug=smoke`` and ``overrides`` (a new DictConfig each call)."""
    return compose(["debug=smoke", *overrides])


def full_cfg(*overrides: str):
    """The root config as the default command composes it, with ``overrides``."""
    return compose(list(overrides))


def finished_smoke_run(path):
    """Train ``debug=smoke`` (MCAP off) into ``path`` with its config saved where Hydra puts it (a finished run
    for pathrl.plan): ``(path, cfg, PolicyNet)``, the net built and loaded as train() builds it, with the
    checkpoint's best actor (the one exported to ``policy.pt2``; read from the checkpoint, not from that file)."""
    from omegaconf import OmegaConf

    from pathrl.agents import feature_kwargs, make_actor
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.run_dir import RunDir
    from pathrl.train import train

    cfg = compose(["debug=smoke", "logging.mcap=false"])
    train(cfg, path)
    (path / ".hydra").mkdir(exist_ok=True)
    OmegaConf.save(cfg, path / ".hydra" / "config.yaml")
    sc = make_scenario(cfg)
    env = make_env(cfg, sc, make_reward(cfg, sc), num_envs=1)
    net = make_actor(env, list(cfg.agent.hidden), **feature_kwargs(cfg.agent)).module
    net.load_state_dict(RunDir(path).load_checkpoint()["best"]["actor"])
    net.eval()
    return path, cfg, net


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """``python -m pathrl.train debug=smoke`` (seed 0, MCAP on), trained once: ``(run dir, feasible_area)``."""
    from pathrl.train import train

    run = tmp_path_factory.mktemp("smoke")
    area = train(smoke_cfg(), run)
    return run, area


@pytest.fixture(scope="session")
def td3_run(tmp_path_factory):
    """``agent=td3 debug=smoke`` on the inputs, reward and model selection of ``experiment=previous_default`` and
    TD3's learning settings of then (its stored fingerprint was recorded with them), with a wall-clock checkpoint
    early in the run and one after its end."""
    from pathrl.train import train

    run = tmp_path_factory.mktemp("td3")
    # agent=td3's learning rates and tau as they were when the fingerprint was stored (the seventh session's default
    # changed them: experiment=previous_td3)
    td3_then = ("agent.actor_lr=1e-3", "agent.critic_lr=1e-3", "agent.tau=0.005")
    cfg = smoke_cfg("experiment=previous_default", "agent=td3", *td3_then, "evaluation.checkpoint_minutes=[0.001,100]")
    area = train(cfg, run)
    return run, area
