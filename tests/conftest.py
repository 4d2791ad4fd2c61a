"""Shared test set-up: one compose helper and the suite's smoke runs (each trained once per suite).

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


# The paper overlays' settings (experiment=paper_reward, paper_fig_*) as overrides of the default, with which the
# stored fingerprints (tests/data/fingerprints.json) were recorded: the inputs, reward form and model selection
# (PAPER_SETTINGS; debug=smoke keeps them), and the agents, collector, update ratio, cadence and stages
# (PAPER_SCHEDULE; debug=smoke sets its own). agent=ddpg or agent=td3 goes beside them.
PAPER_SETTINGS = (
    "agent.features=absolute",
    "reward.shaping_gamma=null",
    "reward.w4=0",
    "evaluation.keep_best=coverage",
    "training.until_path_ratio=null",
)
PAPER_SCHEDULE = (
    "env.num_envs=64",
    "evaluation.every_frames=32768",
    "training.frames_per_batch=1024",
    "training.updates_per_batch=64",
    "training.stages.0.sigma_deg=5.0",
    "training.stages.0.until_coverage=98.0",
    "training.stages.1.sigma_deg=2.0",
    "training.until_coverage=null",
    "training.plateau_evals=null",
)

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
    """``agent=td3 debug=smoke`` on :data:`PAPER_SETTINGS` with learning rates 1e-3 and tau 0.005 (its stored
    fingerprint was recorded with them), with a wall-clock checkpoint early in the run and one after its end."""
    from pathrl.train import train

    run = tmp_path_factory.mktemp("td3")
    td3_lr = ("agent.actor_lr=1e-3", "agent.critic_lr=1e-3", "agent.tau=0.005")
    cfg = smoke_cfg("agent=td3", *PAPER_SETTINGS, *td3_lr, "evaluation.checkpoint_minutes=[0.001,100]")
    area = train(cfg, run)
    return run, area
