"""pathrl's batched env as a Stable-Baselines3 ``VecEnv`` (for the peer benchmark, :mod:`pathrl.peers.benchmark`).

Needs the optional ``bench`` extra (``pip install -e .[bench]``: stable-baselines3, gymnasium).

:class:`PathPlanningVecEnv` gives SB3 the very world pathrl trains on: one
:class:`~pathrl.env.PathPlanningEnv` with ``batch_size=[N]`` is SB3's ``N`` envs.

* Observation: the env's *raw* ``(x, y, phi_prev [rad], t [steps])``, float32 ``[N, 4]``.
  SB3's networks scale it with :class:`ScaledObservation`, a features extractor that is
  pathrl's own network inputs (:func:`~pathrl.agents.make_features`, ``agent.features``): both libraries' MLPs see the
  same inputs (by default the 5 of ``(x/L, y/L, cos phi, sin phi, 2t/T - 1)``).
* Action: ``Box(-max_turn, max_turn, (1,))`` in rad. SB3 squashes its actor with tanh into
  [-1, 1] and rescales to the box (pathrl's actor is ``max_turn * tanh``); SB3's critic
  takes the [-1, 1] action, as pathrl's critic takes ``action / max_turn``.
* Reward: the env's reward, with its scale and terminal penalties, unchanged.
* Episode ends: the env's auto-reset, through TorchRL's ``step_and_maybe_reset`` (what
  pathrl's collector calls). A finished row reports ``terminal_observation`` and
  ``TimeLimit.truncated`` (true for a timeout, so SB3 bootstraps through it as pathrl
  does) in its info, with ``outcome`` (the :class:`~pathrl.rewards.Outcome` name) and
  ``is_success``; the returned observation of that row is the new episode's first.
* Seeding: ``seed(s)`` reseeds the env's private generator with ``s`` at the next
  ``reset()`` (SB3 calls it with the model's seed): the starts are those pathrl's
  collector draws from an env built with ``seed=s``.

Examples:
    A zero turn flies each agent one step of 10 (the env's speed) along its initial heading:

    >>> from pathrl.env import make_env
    >>> venv = PathPlanningVecEnv(make_env("single", "apf_delta", num_envs=4, seed=0))
    >>> obs = venv.reset()
    >>> obs.shape, venv.action_space.shape, round(float(np.degrees(venv.action_space.high[0])), 4)
    ((4, 4), (1,), 15.0)
    >>> nxt, reward, done, infos = venv.step(np.zeros((4, 1), np.float32))
    >>> one_step = obs[:, :2] + 10 * np.stack([np.cos(obs[:, 2]), np.sin(obs[:, 2])], 1)
    >>> bool(np.allclose(nxt[:, :2], one_step, atol=1e-3)), nxt[:, 3].tolist(), done.tolist()
    (True, [1.0, 1.0, 1.0, 1.0], [False, False, False, False])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv

from pathrl.agents import landmarks, make_features, network_scales
from pathrl.env import PathPlanningEnv
from pathrl.rewards import Outcome

__all__ = ["PathPlanningVecEnv", "ScaledObservation", "sb3_policy_kwargs"]


class PathPlanningVecEnv(VecEnv):
    """SB3 ``VecEnv`` over the ``N`` agents of one :class:`PathPlanningEnv` (see the module docstring).

    Args:
        env: the batched env; its ``batch_size[0]`` is ``num_envs``.
    """

    def __init__(self, env: PathPlanningEnv) -> None:
        self.env = env
        n = int(env.batch_size[0])
        observation_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        action_space = spaces.Box(-env.max_turn, env.max_turn, shape=(1,), dtype=np.float32)
        super().__init__(n, observation_space, action_space)
        self._td = None
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ VecEnv
    def reset(self) -> np.ndarray:
        seed = self._seeds[0]
        if seed is not None:
            self.env.set_seed(int(seed))
        self._reset_seeds()
        self._td = self.env.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._td["observation"].numpy().copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        td = self._td
        td.set("action", torch.as_tensor(np.asarray(self._actions, dtype=np.float32)).reshape(self.num_envs, 1))
        td, root = self.env.step_and_maybe_reset(td)
        nxt = td["next"]
        reward = nxt["reward"].reshape(-1).numpy().copy()
        done = nxt["done"].reshape(-1).numpy().copy()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            next_obs = nxt["observation"].numpy()
            timeout = (nxt["truncated"] & ~nxt["terminated"]).reshape(-1).numpy()
            outcome = nxt["outcome"].numpy()
            for i in np.flatnonzero(done):  # the rows whose episode just ended, not every agent
                infos[i] = {
                    "terminal_observation": next_obs[i].copy(),
                    "TimeLimit.truncated": bool(timeout[i]),
                    "outcome": Outcome.name(outcome[i]),
                    "is_success": bool(outcome[i] == Outcome.SUCCESS),
                }
        self._td = root.select("observation")
        return root["observation"].numpy().copy(), reward, done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = None if attr_name == "render_mode" else getattr(self.env, attr_name)  # nothing to render
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"PathPlanningVecEnv: cannot set {attr_name!r} on one batched env per index")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.env, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class ScaledObservation(BaseFeaturesExtractor):
    """SB3 features extractor: pathrl's network inputs (:func:`~pathrl.agents.make_features`): with
    ``features="absolute"`` its :class:`~pathrl.agents.ObservationScaler` (raw ``[B, 4]`` -> ``[B, 5]``), with
    ``"relative"`` its :class:`~pathrl.agents.RelativeFeatures` (``agent.features``).

    Args:
        observation_space: the raw observation box.
        length_scale: ``L``, half the start square's width. max_steps: ``T``.
        features, goal, zones, near_scale: as :func:`~pathrl.agents.make_features`.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        length_scale: float = 500.0,
        max_steps: int = 300,
        features: str = "absolute",
        goal=None,
        zones=(),
        near_scale: float = 0.0,
    ) -> None:
        scaler, n_out = make_features(length_scale, max_steps, features, goal, zones, near_scale)
        super().__init__(observation_space, features_dim=n_out)
        self.scaler = scaler

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.scaler(observations)


def sb3_policy_kwargs(
    env: PathPlanningEnv, hidden: Sequence[int], features: str = "absolute", near_scale: float = 0.0
) -> dict:
    """``policy_kwargs`` for SB3's DDPG/TD3: pathrl's MLP sizes on pathrl's network inputs (``agent.features``,
    ``agent.near_scale``)."""
    length_scale, max_steps, _ = network_scales(env)  # the scales of pathrl's own networks
    return {
        "net_arch": list(hidden),
        "features_extractor_class": ScaledObservation,
        "features_extractor_kwargs": {
            "length_scale": length_scale,
            "max_steps": max_steps,
            "features": features,
            "near_scale": near_scale,
            **landmarks(env),
        },
    }
