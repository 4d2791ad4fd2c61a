"""Every ``make_*(cfg)`` builder of a run, in the order ``pathrl.train`` calls them.

Scenario, reward, the training env and the evaluation env (its seed rule, :func:`eval_seed`,
is written here once), the agent (actor, critic, TorchRL loss, optimisers and update rule:
the ddpg/td3 choice is made here once), exploration noise, collector, replay buffer and
the metric and MCAP loggers. A key's default lives in ``conf/`` only: the builders read
``cfg.<group>.<key>`` and never supply a fallback of their own.

The ``device`` key is read once, by :func:`resolve_device`; ``pathrl.train`` hands the device to
the env builders and the replay buffer, and the agent, the noise and the collector follow the env's
device. Without a device argument every builder stays on the CPU: the tools fly the CPU
``policy.pt2`` of a run (docs/architecture.md, "What flows between them").

Examples:
    >>> from pathrl.config import compose
    >>> cfg = compose(["debug=smoke"])
    >>> scenario = make_scenario(cfg)
    >>> env = make_env(cfg, scenario, make_reward(cfg, scenario))
    >>> agent = make_agent(cfg.agent, env)  # agent=td3, the default
    >>> type(agent.loss).__name__, env.batch_size[0] == cfg.env.num_envs
    ('FastTD3Loss', True)
    >>> type(make_agent(compose(["debug=smoke", "agent=ddpg"]).agent, env).loss).__name__
    'FastDDPGLoss'
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from pathrl.errors import ConfigError
from pathrl.keys import ENV_KEYS  # the keys PathPlanningEnv takes

__all__ = [
    "TRANSITION_KEYS",
    "ENV_KEYS",
    "Agent",
    "resolve_device",
    "eval_seed",
    "make_scenario",
    "make_reward",
    "make_env",
    "make_eval_env",
    "make_agent",
    "compile_options",
    "compile_loss",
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


def _plain(node) -> Any:
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node


# ----------------------------------------------------------------------------- the device
DEVICE_VALUES = "auto, cpu, cuda or cuda:<index>"


def resolve_device(cfg) -> torch.device:
    """The torch device of the top-level ``device`` key: ``auto`` (CUDA when available, else the CPU),
    ``cpu``, ``cuda`` or ``cuda:<index>``.

    Raises:
        ConfigError: naming ``device``: another value, or a CUDA device this machine does not have.

    Examples:
        >>> from pathrl.config import compose
        >>> resolve_device(compose(["device=cpu"]))
        device(type='cpu')
    """
    value = cfg.device
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"device must be {DEVICE_VALUES}, got {value!r}")
    text = value.strip().lower()
    if text == "auto":
        text = "cuda" if torch.cuda.is_available() else "cpu"
    try:
        device = torch.device(text)
    except (RuntimeError, ValueError):
        raise ConfigError(f"device must be {DEVICE_VALUES}, got {value!r}") from None
    if device.type == "cpu":
        return torch.device("cpu")
    if device.type != "cuda":
        raise ConfigError(f"device must be {DEVICE_VALUES}, got {value!r}")
    if not torch.cuda.is_available():
        build = "a CPU-only build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}, no device found"
        raise ConfigError(
            f"device={value}: CUDA is not available here (torch {torch.__version__}, {build}); use device=cpu"
        )
    count = torch.cuda.device_count()
    index = torch.cuda.current_device() if device.index is None else device.index
    if index >= count:
        raise ConfigError(f"device={value}: this machine has {count} CUDA device(s), cuda:0 to cuda:{count - 1}")
    return torch.device("cuda", index)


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


def make_env(cfg, scenario, reward, num_envs: int | None = None, seed: int | None = None, device=None, **overrides):
    """The batched env of the ``env`` group (``num_envs`` overrides ``env.num_envs``; ``seed``
    defaults to ``cfg.seed``) on ``device`` (``pathrl.train`` passes :func:`resolve_device`; None: the CPU).
    With an ``any_map`` group (``experiment=any_map``): :func:`pathrl.anymap.build.make_any_map_env`, its maps
    drawn at each reset (``fixed=True``: ``scenario``'s map in every slot, the evaluation envs')."""
    from pathrl.env import PathPlanningEnv

    kw = _plain(cfg.env)
    unknown = sorted(set(kw) - set(ENV_KEYS))
    if unknown:
        raise ConfigError(f"env.{unknown[0]} is not an env key")
    if num_envs is not None:
        kw["num_envs"] = num_envs
    kw.update(overrides)
    fixed = kw.pop("fixed", False)  # an evaluation env's (make_eval_env): the any-map env flies scenario's map
    if device is not None:
        kw["device"] = device
    if cfg.get("any_map") is not None:
        from pathrl.anymap.build import make_any_map_env

        return make_any_map_env(cfg, scenario, reward, seed=int(cfg.seed) if seed is None else seed, fixed=fixed, **kw)
    return PathPlanningEnv(scenario, reward, seed=int(cfg.seed) if seed is None else seed, **kw)


def make_eval_env(cfg, scenario, reward, num_envs: int, device=None, **overrides):
    """An evaluation env of ``num_envs`` agents, seeded with :func:`eval_seed`, on ``device`` (None: the CPU)."""
    seed = eval_seed(cfg)
    return make_env(cfg, scenario, reward, num_envs=num_envs, seed=seed, device=device, fixed=True, **overrides)


def eval_env_factory(cfg, scenario, reward, device=None, **overrides) -> Callable[[int], Any]:
    """``n -> make_eval_env(cfg, scenario, reward, n, device)``: the factory
    :func:`~pathrl.feasible_set.evaluate_feasible_set` takes."""
    return lambda n: make_eval_env(cfg, scenario, reward, n, device=device, **overrides)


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


def _actor_and_critic_step(optim_actor, optim_critic, target_updater) -> None:
    """Both Adam steps, their gradients cleared, then the soft update of the targets."""
    optim_critic.step()
    optim_actor.step()
    optim_critic.zero_grad(set_to_none=True)
    optim_actor.zero_grad(set_to_none=True)
    target_updater.step()


def _ddpg_update(loss_module, optim_actor, optim_critic, target_updater):
    """One DDPG gradient step: sample, TorchRL's loss, one backward, both Adam steps, soft update.

    ``loss_module`` is ``DDPGLoss`` or its compiled forward (:func:`compile_loss`)."""

    def update(buffer):
        losses = loss_module(buffer.sample())
        # one backward: DDPGLoss detaches the critic's parameters in the actor's loss
        (losses["loss_value"] + losses["loss_actor"]).backward()
        _actor_and_critic_step(optim_actor, optim_critic, target_updater)
        return {"loss_actor": losses["loss_actor"], "loss_value": losses["loss_value"]}

    return update


def _td3_update(loss_module, optim_actor, optim_critic, target_updater, policy_delay: int, value_loss=None):
    """One TD3 gradient step: the twin critics every call; the actor's Adam step and the soft
    update of both targets only every ``policy_delay``-th call (TD3's delayed policy update).

    Between actor steps only ``TD3Loss.value_loss`` runs (as in the TD3 paper's code and SB3).
    The first call is an actor step; ``loss_actor`` is that of the latest actor step.
    ``loss_module`` and ``value_loss`` are ``TD3Loss`` and its ``value_loss``, or their compiled
    forms (:func:`compile_loss`).
    """
    state = {"calls": 0, "loss_actor": None}
    value_loss = loss_module.value_loss if value_loss is None else value_loss

    def update(buffer):
        sample = buffer.sample()
        state["calls"] += 1
        if (state["calls"] - 1) % policy_delay:  # a critic-only step
            loss_value = value_loss(sample)[0]
            loss_value.backward()
            optim_critic.step()
            optim_critic.zero_grad(set_to_none=True)
            return {"loss_actor": state["loss_actor"], "loss_value": loss_value.detach()}
        losses = loss_module(sample)
        # one backward: TD3Loss detaches the critics' parameters in the actor's loss
        (losses["loss_qvalue"] + losses["loss_actor"]).backward()
        _actor_and_critic_step(optim_actor, optim_critic, target_updater)
        state["loss_actor"] = losses["loss_actor"].detach()
        return {"loss_actor": state["loss_actor"], "loss_value": losses["loss_qvalue"].detach()}

    update.state = state  # the delay counter, saved with a checkpoint
    return update


def compile_options(agent_cfg) -> bool:
    """Whether ``agent.compile`` is on (a ConfigError naming the key unless true or false); when on, the
    directory ``agent.compile_cache`` becomes the inductor cache, ``TORCHINDUCTOR_CACHE_DIR``, so that a
    rerun reuses the compiled kernels (not over a directory of the user's own: torch sets the variable
    itself, to its default ``/tmp/torchinductor_$USER``, when ``torch._dynamo`` is imported; that one is
    replaced)."""
    on = agent_cfg.compile
    if not isinstance(on, bool):
        raise ConfigError(f"agent.compile must be true or false, got {on!r}")
    cache = agent_cfg.compile_cache
    if cache is not None and (not isinstance(cache, str) or not cache.strip()):
        raise ConfigError(f"agent.compile_cache must be a directory or null, got {cache!r}")
    if on and cache is not None:
        from torch._inductor.runtime.cache_dir_utils import default_cache_dir

        current = os.environ.get("TORCHINDUCTOR_CACHE_DIR")
        if current is None or os.path.abspath(current) == os.path.abspath(default_cache_dir()):
            os.environ["TORCHINDUCTOR_CACHE_DIR"] = os.path.abspath(os.path.expanduser(cache))
    return on


def compile_loss(loss) -> tuple[Callable, Callable | None]:
    """TorchRL's loss under ``torch.compile(fullgraph=True)``: its forward and, for ``TD3Loss``, its
    ``value_loss`` (TD3's critic-only steps), as ``(forward, value_loss or None)``.

    The loss forward is one graph for ``DDPGLoss`` and ``TD3Loss`` (as TorchRL's own benchmarks compile
    them); the backward runs the graph AOTAutograd compiled with it. The rest of the update stays eager:
    ``Tensor.backward()`` inside a graph needs Dynamo's ``trace_autograd_ops``, and then
    ``Optimizer.step`` breaks the graph on purpose (and ``fused=True`` Adam is ``torch.compiler.disable``'d).
    ``fallback_random``: TD3's target-policy noise draws from torch's generator as in eager mode, so a
    compiled run follows the eager run's random streams and differs from it by rounding only
    (tests/test_compile.py; docs/results.md, "Compiled updates").
    """
    from torchrl.objectives import TD3Loss

    loss.in_keys  # noqa: B018 (set lazily on the first call: reading it here spares a recompilation)
    options = {"fallback_random": True}
    forward = torch.compile(loss, fullgraph=True, options=options)
    value_loss = torch.compile(loss.value_loss, fullgraph=True, options=options) if isinstance(loss, TD3Loss) else None
    return forward, value_loss


def make_agent(agent_cfg, env) -> Agent:
    """Actor and critic (``agent.hidden``) on the env's device, TorchRL's ``DDPGLoss`` or ``TD3Loss``
    (``agent.name``) with a TD(0) value estimator, soft-updated targets, Adam for each, and the update
    rule (with ``agent.compile``: on the loss compiled by :func:`compile_loss`)."""
    from torchrl.objectives import DDPGLoss, ValueEstimators

    from pathrl.agents import (
        FastDDPGLoss,
        FastSoftUpdate,
        FastTD3Loss,
        FirstCriticTD3Loss,
        feature_kwargs,
        make_actor,
        make_critic,
    )

    compiled = compile_options(agent_cfg)
    hidden = list(agent_cfg.hidden)
    features = feature_kwargs(agent_cfg)
    if getattr(env, "any_map", False):  # experiment=any_map: the map inputs (pathrl.anymap.features)
        from pathrl.anymap.features import make_actor, make_critic

        features = {"nearest": env.nearest, "near_scale": features["near_scale"]}
    actor = make_actor(env, hidden, **features).to(env.device)
    critic = make_critic(env, hidden, **features).to(env.device)
    name = agent_cfg.name
    if name == "ddpg":
        # TorchRL's DDPGLoss, its losses on plain tensors (FastDDPGLoss: the same values bitwise; compiled: its own)
        loss = (DDPGLoss if compiled else FastDDPGLoss)(
            actor, critic, loss_function=agent_cfg.loss_function, delay_actor=True, delay_value=True
        )
        critic_params = loss.value_network_params
    elif name == "td3":
        policy_delay = agent_cfg.policy_delay
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ConfigError(f"agent.policy_delay must be a positive integer, got {policy_delay!r}")
        # TorchRL's TD3Loss, its actor loss on the first critic only (pathrl.agents.FirstCriticTD3Loss), its value
        # loss on plain tensors (FastTD3Loss: the same values bitwise; compiled, TorchRL's own is compiled)
        loss = (FirstCriticTD3Loss if compiled else FastTD3Loss)(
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
    forward, value_loss = compile_loss(loss) if compiled else (loss, None)
    if name == "td3":
        update = _td3_update(forward, optim_actor, optim_critic, target_updater, policy_delay, value_loss)
    else:
        update = _ddpg_update(forward, optim_actor, optim_critic, target_updater)
    return Agent(actor, critic, loss, target_updater, optim_actor, optim_critic, update)


# ----------------------------------------------------------------------------- data
def make_noise(env, sigma_deg: float):
    """TorchRL's ``AdditiveGaussianModule`` at a constant ``sigma_deg`` (the schedule sets it per stage)."""
    from torchrl.modules import AdditiveGaussianModule

    sigma = math.radians(float(sigma_deg))
    return AdditiveGaussianModule(spec=env.action_spec, sigma_init=sigma, sigma_end=sigma, device=env.device)


def make_collector(env, policy, cfg, total_frames: int, init_random_frames: int):
    """TorchRL's ``Collector`` over the one batched env (``training.frames_per_batch``), on the env's device
    (env, policy and the collected batches)."""
    from torchrl.collectors import Collector

    return Collector(
        env,
        policy,
        frames_per_batch=int(cfg.training.frames_per_batch),
        total_frames=total_frames,
        init_random_frames=init_random_frames,
        auto_register_policy_transforms=False,
        device=env.device,
    )


def make_replay_buffer(cfg, device=None):
    """TorchRL's ``TensorDictReplayBuffer`` on a ``LazyTensorStorage`` (:class:`pathrl.replay.GatherTensorStorage`:
    a sampled batch gathered directly) of ``training.buffer_size`` on ``device`` (``pathrl.train`` passes
    :func:`resolve_device`; None: the CPU)."""
    from torchrl.data import TensorDictReplayBuffer

    from pathrl.replay import GatherTensorStorage

    return TensorDictReplayBuffer(
        storage=GatherTensorStorage(int(cfg.training.buffer_size), device="cpu" if device is None else device),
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
