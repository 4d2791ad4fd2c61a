"""The paper's artificial-potential-field rewards, batched (SPEC section 4).

Three formulas, selected by name:

* ``apf_delta`` (eq. e:reward, the paper's proposal)::

    w1 [Ñ(P_{t+1},Pf,S1) - Ñ(P_t,Pf,S1)] - w2 sum_i [Ñ(P_{t+1},P_i,S2) - Ñ(P_t,P_i,S2)] - w3 |A|^2 - 10

* ``apf_static`` (eq. e:reward2, the paper's baseline)::

    w1 Ñ(P_t,Pf,S1) - w2 sum_i Ñ(P_t,P_i,S2) - w3 |A|^2

* ``apf_multi`` (eq. e:reward1, three zones)::

    w1 [Ñ(P_{t+1},Pf,S1) - Ñ(P_t,Pf,S1)] - w2 sum_i Ñ(P_{t+1},P_i,S2) - w3 |A|^2 - 10

``Ñ(P, mu, S) = exp(-0.5 (P-mu)^T S^-1 (P-mu))`` is the Gaussian divided by its peak.
``|A|`` in the energy term is in degrees (SPEC section 4). The ``-10`` step
penalty applies to every step that does not reach the destination.

Terminal terms are not in the paper and default to 0: ``goal_bonus`` on
success, ``collision_penalty``, ``out_of_bounds_penalty`` and
``timeout_penalty`` on the matching failure. ``scale`` multiplies the total
(and every term) so that the critic sees values of order one; it does not
change which policy is optimal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import torch

from pathrl.errors import ConfigError

__all__ = ["APFReward", "REWARD_NAMES", "TERM_NAMES", "Outcome", "normalized_gaussian"]

REWARD_NAMES = ("apf_delta", "apf_static", "apf_multi")
TERM_NAMES = ("attractive", "repulsive", "energy", "step", "terminal")


class Outcome:
    """Integer outcome codes carried by the env (``0`` while an episode runs)."""

    RUNNING = 0
    SUCCESS = 1
    COLLISION = 2
    OUT_OF_BOUNDS = 3
    TIMEOUT = 4
    NAMES = ("running", "success", "collision", "out_of_bounds", "timeout")

    @classmethod
    def name(cls, code: int) -> str:
        return cls.NAMES[int(code)]


def normalized_gaussian(points: torch.Tensor, mu: torch.Tensor, s_inv: torch.Tensor) -> torch.Tensor:
    """``Ñ`` of ``points [N, 2]`` for each mean ``mu [M, 2]``: ``[N, M]`` in (0, 1]."""
    diff = points.unsqueeze(1) - mu.unsqueeze(0)  # [N, M, 2]
    q = torch.einsum("nmi,ij,nmj->nm", diff, s_inv, diff)
    return torch.exp(-0.5 * q)


def _covariance(value: Any, key: str) -> torch.Tensor:
    try:
        m = torch.tensor([[float(v) for v in row] for row in value], dtype=torch.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be a 2x2 list of numbers, got {value!r}") from None
    if m.shape != (2, 2) or not torch.isfinite(m).all():
        raise ConfigError(f"{key} must be a finite 2x2 matrix, got {value!r}")
    if not torch.allclose(m, m.T):
        raise ConfigError(f"{key} must be symmetric, got {m.tolist()}")
    if torch.linalg.eigvalsh(m).min() <= 0:
        raise ConfigError(f"{key} must be positive definite, got {m.tolist()}")
    return m


def _finite(value: Any, key: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{key} must be finite, got {value!r}")
    return v


@dataclass
class APFReward:
    """An artificial-potential-field reward, evaluated for a batch of steps.

    Args:
        name: ``apf_delta``, ``apf_static`` or ``apf_multi``.
        w1, w2, w3: attraction, repulsion and energy weights.
        S1, S2: 2x2 covariance matrices of the attractive and repulsive fields.
        goal: destination ``[2]``; centers: zone centres ``[Z, 2]``.
        step_penalty: subtracted on every step that does not reach the goal
            (the paper's ``-10``; 0 for ``apf_static``).
        goal_bonus, collision_penalty, out_of_bounds_penalty, timeout_penalty:
            terminal terms (not in the paper), added (bonus) or subtracted (penalties).
        scale: multiplies every term.

    Examples:
        >>> r = APFReward("apf_delta", 5000, 10, 0.1, [[57600, 100], [100, 57600]],
        ...               [[57100, 100], [100, 57100]], goal=[-200., -400.], centers=[[0., 0.]])
        >>> p0, p1 = torch.tensor([[300., 300.]]), torch.tensor([[290., 300.]])
        >>> terms = r.terms(p0, p1, torch.zeros(1), torch.zeros(1, dtype=torch.long))
        >>> sorted(terms)
        ['attractive', 'energy', 'repulsive', 'step', 'terminal']
    """

    name: str
    w1: float
    w2: float
    w3: float
    S1: Sequence[Sequence[float]]
    S2: Sequence[Sequence[float]]
    goal: Sequence[float]
    centers: Sequence[Sequence[float]]
    step_penalty: float = 10.0
    goal_bonus: float = 0.0
    collision_penalty: float = 0.0
    out_of_bounds_penalty: float = 0.0
    timeout_penalty: float = 0.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        if self.name not in REWARD_NAMES:
            raise ConfigError(f"reward.name must be one of {', '.join(REWARD_NAMES)}, got {self.name!r}")
        for key in ("w1", "w2", "w3", "step_penalty", "goal_bonus", "collision_penalty",
                    "out_of_bounds_penalty", "timeout_penalty", "scale"):
            setattr(self, key, _finite(getattr(self, key), f"reward.{key}"))
        s1 = _covariance(self.S1, "reward.S1")
        s2 = _covariance(self.S2, "reward.S2")
        self._s1_inv = torch.linalg.inv(s1).float()
        self._s2_inv = torch.linalg.inv(s2).float()
        self._goal = torch.as_tensor(self.goal, dtype=torch.float32).reshape(1, 2)
        self._centers = torch.as_tensor(self.centers, dtype=torch.float32).reshape(-1, 2)
        self._terminal = torch.tensor(
            [0.0, self.goal_bonus, -self.collision_penalty, -self.out_of_bounds_penalty, -self.timeout_penalty]
        )

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], goal, centers) -> "APFReward":
        """Build from the ``reward`` config group and the scenario's goal and zone centres."""
        known = {"name", "w1", "w2", "w3", "S1", "S2", "step_penalty", "goal_bonus", "collision_penalty",
                 "out_of_bounds_penalty", "timeout_penalty", "scale"}
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ConfigError(f"reward.{unknown[0]} is not a reward key (known: {', '.join(sorted(known))})")
        if "name" not in cfg:
            raise ConfigError(f"reward.name is missing (one of {', '.join(REWARD_NAMES)})")
        for key in ("w1", "w2", "w3", "S1", "S2"):
            if key not in cfg:
                raise ConfigError(f"reward.{key} is missing")
        return cls(goal=goal, centers=centers, **{k: cfg[k] for k in cfg})

    def terms(self, p0: torch.Tensor, p1: torch.Tensor, action_rad: torch.Tensor, outcome: torch.Tensor) -> dict[str, torch.Tensor]:
        """Each term of the reward for steps ``p0 -> p1``, ``[N]`` each (already scaled).

        Args:
            p0: positions before the step ``[N, 2]``.
            p1: positions after the step ``[N, 2]``.
            action_rad: heading change of the step, rad, ``[N]``.
            outcome: :class:`Outcome` code after the step, ``[N]`` long.
        """
        goal, centers = self._goal.to(p0), self._centers.to(p0)
        s1, s2 = self._s1_inv.to(p0), self._s2_inv.to(p0)
        if self.name == "apf_static":
            attractive = self.w1 * normalized_gaussian(p0, goal, s1)[:, 0]
            repulsive = -self.w2 * normalized_gaussian(p0, centers, s2).sum(-1)
        else:
            both = torch.cat((p0, p1), 0)
            g = normalized_gaussian(both, goal, s1)[:, 0]
            n = p0.shape[0]
            attractive = self.w1 * (g[n:] - g[:n])
            if self.name == "apf_delta":
                c = normalized_gaussian(both, centers, s2).sum(-1)
                repulsive = -self.w2 * (c[n:] - c[:n])
            else:  # apf_multi
                repulsive = -self.w2 * normalized_gaussian(p1, centers, s2).sum(-1)
        energy = -self.w3 * torch.rad2deg(action_rad) ** 2
        step = torch.where(outcome == Outcome.SUCCESS, 0.0, -self.step_penalty).to(p0.dtype)
        terminal = self._terminal.to(p0)[outcome]
        out = {"attractive": attractive, "repulsive": repulsive, "energy": energy, "step": step, "terminal": terminal}
        if self.scale != 1.0:
            out = {k: v * self.scale for k, v in out.items()}
        return out

    def __call__(self, p0, p1, action_rad, outcome) -> torch.Tensor:
        """The total reward ``[N]``."""
        t = self.terms(p0, p1, action_rad, outcome)
        return t["attractive"] + t["repulsive"] + t["energy"] + t["step"] + t["terminal"]
