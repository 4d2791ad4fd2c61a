"""Every ``make_*(cfg)`` builder of a run, in the order ``pathrl.train`` calls them.

Scenario, reward, the training env and the evaluation env (its seed rule, :func:`eval_seed`,
is written here once), the agent (actor, critic, TorchRL loss, optimisers and update rule:
the ddpg/td3 choice is made here once), exploration noise, collector, replay buffer and
the metric and MCAP loggers. A key's default lives in ``conf/`` only: the builders read
``cfg.<group>.<key>`` and never supply a fallback of their own.

Examples:
    >>> from pathrl.config import compose
    >>> cfg = compose(["debug=smoke"])
    >>> scenario = make_scenario(cfg)
    >>> env = make_env(cfg, scenario, make_reward(cfg, scenario))
    >>> agent = make_agent(cfg.agent, env)
    >>> type(agent.loss).__name__, env.batch_size[0] == cfg.env.num_envs
    ('DDPGLoss', True)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from pathrl.errors import ConfigError

__all__ = [
    "TRANSITION_KEYS",
    "ENV_KEYS",
    "Agent",
    "eval_seed",
    "make_scenario",
    "make_reward",
    "make_env",
    "make_eval_env",
    "make_agent",
    "make_noise",
    "make_collector",
    "make_replay_buffer",
    "make_metrics_logger",
    "make_mcap_logger",
]

# what the replay buffer stores of a transition (fewer keys: cheaper sampling)
TRANSITION_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
)
ENV_KEYS = (
    "num_envs",
    "speed",
    "dt",
    "max_turn_deg",
    "max_steps",
    "smart_heading",
    "initial_heading",
    "heading_inflate",
    "start_mix",
)


def _plain(node) -> Any:
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node


# ----------------------------------------------------------------------------- the world
def eval_seed(cfg) -> int:
    """The evaluation env's seed: ``seed + 1`` (the training env has ``seed``), for every tool."""
    return int(cfg.seed) + 1


def make_scenario(cfg):
    """The :class:`~pathrl.scenario.Scenario` of ``cfg.scenario``."""
    from pathrl.scenario import Scenario

    return Scenario.from_config(_plain(cfg.scenario))


def make_reward(cfg, scenario):
    """The :class:`~pathrl.rewards.APFReward` of ``cfg.reward`` for ``scenario``'s goal and zones."""
    from pathrl.rewards import APFReward

    return APFReward.from_config(
        _plain(cfg.reward),
        goal=scenario.goal,
        centers=[z[:2] for z in scenario.zones],
        radii=[z[2] for z in scenario.zones],
    )


def make_env(cfg, scenario, reward, num_envs: int | None = None, seed: int | None = None, **overrides):
    """The batched env of the ``env`` group (``num_envs`` overrides ``env.num_envs``; ``seed``
    defaults to ``cfg.seed``)."""
    from pathrl.env import PathPlanningEnv

    kw = _plain(cfg.env)
    unknown = sorted(set(kw) - set(ENV_KEYS))
    if unknown:
        raise ConfigError(f"env.{unknown[0]} is not an env key")
    if num_envs is not None:
        kw["num_envs"] = num_envs
    kw.update(overrides)
    return PathPlanningEnv(scenario, reward, seed=int(cfg.seed) if seed is None else seed, **kw)


def make_eval_env(cfg, scenario, reward, num_envs: int, **overrides):
    """An evaluation env of ``num_envs`` agents, seeded with :func:`eval_seed`."""
    return make_env(cfg, scenario, reward, num_envs=num_envs, seed=eval_seed(cfg), **overrides)


def eval_env_factory(cfg, scenario, reward, **overrides) -> Callable[[int], Any]:
    """``n -> make_eval_env(cfg, scenario, reward, n)``: the factory
    :func:`~pathrl.feasible_set.evaluate_feasible_set` takes."""
    return lambda n: make_eval_env(cfg, scenario, reward, n, **overrides)


# ----------------------------------------------------------------------------- the agent
@dataclass
class Agent:
    """The networks, TorchRL's loss, the optimisers and one gradient step (``update(buffer)``).

    ``policy`` is the deterministic ``PolicyNet`` (raw observation -> heading change), the
    module that is evaluated and exported.
    """

    actor: Any
    critic: Any
    loss: Any
    target_updater: Any
    optim_actor: torch.optim.Optimizer
    optim_critic: torch.optim.Optimizer
    update: Callable[[Any], dict]

    @property
    def policy(self) -> torch.nn.Module:
        return self.actor.module

    def state_dict(self) -> dict:
        """The networks with their targets (TorchRL's loss module), the optimisers and the update rule's
        own state (TD3's delay counter)."""
        update_state = getattr(self.update, "state", None)
        return {
            "loss": self.loss.state_dict(),
            "optim_actor": self.optim_actor.state_dict(),
            "optim_critic": self.optim_critic.state_dict(),
            "update_state": None if update_state is None else dict(update_state),
        }

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optim_actor.load_state_dict(state["optim_actor"])
        self.optim_critic.load_state_dict(state["optim_critic"])
        if state.get("update_state") is not None:
            self.update.state.update(state["update_state"])


def _ddpg_update(loss_module, optim_actor, optim_critic, target_updater):
    """One DDPG gradient step: sample, TorchRL's loss, one backward, both Adam steps, soft update."""

    def update(buffer):
        losses = loss_module(buffer.sample())
        # one backward: DDPGLoss detaches the critic's parameters in the actor's loss
        (losses["loss_value"] + losses["loss_actor"]).backward()
        optim_critic.step()
        optim_actor.step()
        optim_critic.zero_grad(set_to_none=True)
        optim_actor.zero_grad(set_to_none=True)
        target_updater.step()
        return {"loss_actor": losses["loss_actor"], "loss_value": losses["loss_value"]}

    return update


def _td3_update(loss_module, optim_actor, optim_critic, target_updater, policy_delay: int):
    """One TD3 gradient step: the twin critics every call; the actor's Adam step and the soft
    update of both targets only every ``policy_delay``-th call (TD3's delayed policy update).

    Between actor steps only ``TD3Loss.value_loss`` runs (as in the TD3 paper's code and SB3).
    The first call is an actor step; ``loss_actor`` is that of the latest actor step.
    """
    state = {"calls": 0, "loss_actor": None}

    def update(buffer):
        sample = buffer.sample()
        state["calls"] += 1
        if (state["calls"] - 1) % policy_delay:  # a critic-only step
            loss_value = loss_module.value_loss(sample)[0]
            loss_value.backward()
            optim_critic.step()
            optim_critic.zero_grad(set_to_none=True)
            return {"loss_actor": state["loss_actor"], "loss_value": loss_value.detach()}
        losses = loss_module(sample)
        # one backward: TD3Loss detaches the critics' parameters in the actor's loss
        (losses["loss_qvalue"] + losses["loss_actor"]).backward()
        optim_critic.step()
        optim_actor.step()
        optim_critic.zero_grad(set_to_none=True)
        optim_actor.zero_grad(set_to_none=True)
        target_updater.step()
        state["loss_actor"] = losses["loss_actor"].detach()
        return {"loss_actor": state["loss_actor"], "loss_value": losses["loss_qvalue"].detach()}

    update.state = state  # the delay counter, saved with a checkpoint
    return update


def make_agent(agent_cfg, env) -> Agent:
    """Actor and critic (``agent.hidden``), TorchRL's ``DDPGLoss`` or ``TD3Loss`` (``agent.name``)
    with a TD(0) value estimator, soft-updated targets, Adam for each, and the update rule."""
    from torchrl.objectives import DDPGLoss, TD3Loss, ValueEstimators

    from pathrl.agents import FastSoftUpdate, make_actor, make_critic

    hidden = list(agent_cfg.hidden)
    actor = make_actor(env, hidden)
    critic = make_critic(env, hidden)
    name = agent_cfg.name
    if name == "ddpg":
        loss = DDPGLoss(actor, critic, loss_function=agent_cfg.loss_function, delay_actor=True, delay_value=True)
        critic_params = loss.value_network_params
    elif name == "td3":
        policy_delay = agent_cfg.policy_delay
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ConfigError(f"agent.policy_delay must be a positive integer, got {policy_delay!r}")
        loss = TD3Loss(
            actor,
            critic,
            # one agent's bound: the env's spec is batched ([N, 1]), the loss clamps [B, 1] target actions
            action_spec=env.action_spec[(0,) * (len(env.action_spec.shape) - 1)],
            num_qvalue_nets=2,
            loss_function=agent_cfg.loss_function,
            policy_noise=math.radians(float(agent_cfg.policy_noise_deg)),
            noise_clip=math.radians(float(agent_cfg.noise_clip_deg)),
        )
        critic_params = loss.qvalue_network_params  # both twins, stacked on a leading dim
    else:
        raise ConfigError(f"agent.name must be ddpg or td3, got {name!r}")
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(agent_cfg.gamma))
    target_updater = FastSoftUpdate(loss, tau=float(agent_cfg.tau))
    optim_actor = torch.optim.Adam(
        list(loss.actor_network_params.flatten_keys().values()), lr=float(agent_cfg.actor_lr), fused=True
    )
    optim_critic = torch.optim.Adam(
        list(critic_params.flatten_keys().values()), lr=float(agent_cfg.critic_lr), fused=True
    )
    if name == "td3":
        update = _td3_update(loss, optim_actor, optim_critic, target_updater, policy_delay)
    else:
        update = _ddpg_update(loss, optim_actor, optim_critic, target_updater)
    return Agent(actor, critic, loss, target_updater, optim_actor, optim_critic, update)


# ----------------------------------------------------------------------------- data
def make_noise(env, sigma_deg: float):
    """TorchRL's ``AdditiveGaussianModule`` at a constant ``sigma_deg`` (the schedule sets it per stage)."""
    from torchrl.modules import AdditiveGaussianModule

    sigma = math.radians(float(sigma_deg))
    return AdditiveGaussianModule(spec=env.action_spec, sigma_init=sigma, sigma_end=sigma)


def make_collector(env, policy, cfg, total_frames: int, init_random_frames: int):
    """TorchRL's ``Collector`` over the one batched env (``training.frames_per_batch``)."""
    from torchrl.collectors import Collector

    return Collector(
        env,
        policy,
        frames_per_batch=int(cfg.training.frames_per_batch),
        total_frames=total_frames,
        init_random_frames=init_random_frames,
        auto_register_policy_transforms=False,
    )


def make_replay_buffer(cfg):
    """TorchRL's ``TensorDictReplayBuffer`` on a ``LazyTensorStorage`` of ``training.buffer_size``."""
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.training.buffer_size)),
        batch_size=int(cfg.agent.batch_size),
    )


# ----------------------------------------------------------------------------- loggers
def make_metrics_logger(cfg, run_dir: Path) -> Callable[[dict, int], None]:
    """``log(metrics, frame)``: TorchRL's ``CSVLogger`` (``logging.csv``) and ``TensorboardLogger``
    (``logging.tensorboard``) under the run directory (docs/metrics.md lists the metrics)."""
    loggers = []
    if cfg.logging.csv:
        from torchrl.record.loggers.csv import CSVLogger

        loggers.append(CSVLogger(exp_name="metrics", log_dir=str(run_dir)))
    if cfg.logging.tensorboard:
        from torchrl.record.loggers.tensorboard import TensorboardLogger

        loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(run_dir)))

    def log(metrics: dict[str, float], step: int) -> None:
        for lg in loggers:
            for k, v in metrics.items():
                lg.log_scalar(k, float(v), step=step)

    return log


def make_mcap_logger(cfg, path: Path, scenario, env, resume: bool = False, state: dict | None = None):
    """The MCAP episode logger writing ``path`` (``logging.mcap_*``), or None with ``logging.mcap=false``.

    ``resume``: continue the run's log from a checkpoint's logger ``state`` (None: start it again).
    """
    if not cfg.logging.mcap:
        return None
    from pathrl.mcap import EpisodeLogger

    if resume:
        return EpisodeLogger.resume(path, state, **_mcap_kwargs(cfg, scenario, env))
    return EpisodeLogger(path, **_mcap_kwargs(cfg, scenario, env))


def _mcap_kwargs(cfg, scenario, env) -> dict:
    return dict(
        scenario=scenario,
        config=_plain(cfg),
        speed=env.speed,
        dt=env.dt,
        max_turn=env.max_turn,
        train_every=int(cfg.logging.mcap_train_every),
        grid_steps=bool(cfg.logging.mcap_grid_steps),
    )
