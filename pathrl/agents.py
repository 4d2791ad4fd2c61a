"""Actor and critic networks (TorchRL modules); ``pathrl.build.make_agent`` puts them in TorchRL's losses.

The networks take the *raw* observation ``(x, y, phi_prev [rad], t [steps])``
and scale it inside (SPEC section 10)::

    (x / L, y / L, cos phi, sin phi, 2 t / T - 1)

so that an exported policy needs no pre-processing. The actor's last layer is
``max_turn * tanh``: its output is always within the action bound.
"""

from __future__ import annotations

import math  # noqa: F401  (the doctests use it)
from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.objectives import SoftUpdate

__all__ = [
    "ObservationScaler",
    "PolicyNet",
    "QNet",
    "make_actor",
    "make_critic",
    "FastSoftUpdate",
    "network_scales",
]


class DirectTensorDictModule(TensorDictModule):
    """A ``TensorDictModule`` that writes its tensor outputs straight into the input TensorDict.

    tensordict 0.14.3 passes every output through ``TensorDict.from_any``, which calls
    ``importlib.util.find_spec("pandas")`` on each call (~0.1 ms): five times per
    DDPG loss evaluation. Outputs here are plain tensors, so they are set directly.
    """

    def _write_to_tensordict(self, tensordict, tensors, tensordict_out=None, out_keys=None):
        if tensordict_out is None and self.inplace is True:
            for key, value in zip(out_keys if out_keys is not None else self.out_keys_source, tensors):
                if key != "_":
                    tensordict.set(key, value)
            return tensordict
        return super()._write_to_tensordict(tensordict, tensors, tensordict_out, out_keys)


class FastSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` with the Polyak step done by one ``torch._foreach_lerp_``.

    Same targets and arithmetic as ``SoftUpdate.step`` (``target.lerp_(source, 1 - eps)``),
    one fused call instead of a TensorDict walk per parameter group.
    """

    _pairs = None

    def step(self) -> None:
        if self._pairs is None:
            src, tgt = [], []
            for key, params in self._sources.items():
                target = self._targets.get(f"target_{key}")
                for k, v in params.items(True, True):
                    src.append(v.data)
                    tgt.append(target.get(k).data)
            self._pairs = (src, tgt)
        with torch.no_grad():
            torch._foreach_lerp_(self._pairs[1], self._pairs[0], 1.0 - self.eps)


class ObservationScaler(nn.Module):
    """Raw ``[..., 4]`` observation to the ``[..., 5]`` network input.

    Args:
        length_scale: ``L``, divides positions (half the start square's width).
        max_steps: ``T``, the episode limit.
    """

    def __init__(self, length_scale: float, max_steps: int) -> None:
        super().__init__()
        self.register_buffer("inv_length", torch.tensor(1.0 / float(length_scale)))
        self.register_buffer("time_scale", torch.tensor(2.0 / float(max_steps)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        xy = obs[..., 0:2] * self.inv_length
        phi = obs[..., 2:3]
        t = obs[..., 3:4] * self.time_scale - 1.0
        return torch.cat((xy, torch.cos(phi), torch.sin(phi), t), -1)


def _mlp(n_in: int, hidden: Sequence[int], n_out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(n_in, h), nn.ReLU()]
        n_in = h
    layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


class PolicyNet(nn.Module):
    """Deterministic actor: raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad.

    Examples:
        >>> net = PolicyNet(length_scale=500, max_steps=300, max_turn=math.radians(15))
        >>> a = net(torch.tensor([[400., 400., 0., 0.]]))
        >>> a.shape, bool(a.abs().max() <= math.radians(15))
        (torch.Size([1, 1]), True)
    """

    def __init__(
        self, length_scale: float, max_steps: int, max_turn: float, hidden: Sequence[int] = (128, 128)
    ) -> None:
        super().__init__()
        self.scaler = ObservationScaler(length_scale, max_steps)
        self.mlp = _mlp(5, hidden, 1)
        self.register_buffer("max_turn", torch.tensor(float(max_turn)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.max_turn * torch.tanh(self.mlp(self.scaler(obs)))


class QNet(nn.Module):
    """Critic: ``Q(observation, action)``, raw observation and action in rad."""

    def __init__(
        self, length_scale: float, max_steps: int, max_turn: float, hidden: Sequence[int] = (128, 128)
    ) -> None:
        super().__init__()
        self.scaler = ObservationScaler(length_scale, max_steps)
        self.mlp = _mlp(6, hidden, 1)
        self.register_buffer("inv_turn", torch.tensor(1.0 / float(max_turn)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat((self.scaler(obs), action * self.inv_turn), -1))


def network_scales(env) -> tuple[float, int, float]:
    """``(L, T, max_turn)`` that pathrl's networks scale by: half the start square's width, the
    episode limit, the action bound (rad). Other libraries' networks (pathrl.sb3_wrapper) use them too."""
    (x0, x1), (y0, y1) = env.scenario.start_region
    return max(x1 - x0, y1 - y0) / 2.0, env.max_steps, env.max_turn


def make_actor(env, hidden: Sequence[int] = (128, 128)) -> TensorDictModule:
    """The actor as a TensorDictModule reading ``observation`` and writing ``action``."""
    length, steps, turn = network_scales(env)
    return DirectTensorDictModule(PolicyNet(length, steps, turn, hidden), in_keys=["observation"], out_keys=["action"])


def make_critic(env, hidden: Sequence[int] = (128, 128)) -> TensorDictModule:
    """The critic reading ``observation``, ``action`` and writing ``state_action_value``."""
    length, steps, turn = network_scales(env)
    return DirectTensorDictModule(
        QNet(length, steps, turn, hidden), in_keys=["observation", "action"], out_keys=["state_action_value"]
    )
