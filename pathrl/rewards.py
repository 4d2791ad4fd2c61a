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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch

from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome  # noqa: F401  (re-exported: pathrl.rewards.Outcome)

__all__ = ["APFReward", "REWARD_NAMES", "TERM_NAMES", "Outcome", "normalized_gaussian"]

REWARD_NAMES = ("apf_delta", "apf_static", "apf_multi")
TERM_NAMES = ("attractive", "repulsive", "energy", "step", "terminal")


def normalized_gaussian(points: torch.Tensor, mu: torch.Tensor, s_inv: torch.Tensor) -> torch.Tensor:
    """``Ñ`` of ``points [N, 2]`` for each mean ``mu [M, 2]``: ``[N, M]`` in (0, 1].

    ``s_inv`` is the inverse covariance ``[2, 2]``. The quadratic form is written out
    per component (an einsum over the 2x2 matrix is several times slower on CPU).
    """
    dx = points[:, 0:1] - mu[:, 0]  # [N, M]
    dy = points[:, 1:2] - mu[:, 1]
    q = s_inv[0, 0] * dx * dx + (s_inv[0, 1] + s_inv[1, 0]) * dx * dy + s_inv[1, 1] * dy * dy
    return torch.exp(-0.5 * q)


def _gaussian_coefficients(s_inv: torch.Tensor) -> tuple[float, float, float]:
    """``(kxx, kxy, kyy)`` with ``-0.5 d^T S^-1 d = kxx dx^2 + kxy dx dy + kyy dy^2``."""
    m = s_inv.double()
    return -0.5 * m[0, 0].item(), -0.5 * (m[0, 1] + m[1, 0]).item(), -0.5 * m[1, 1].item()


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
        shaping_gamma: ``None`` (the paper) or a discount ``gamma``: the difference
            terms become ``gamma * Ñ(P_{t+1}) - Ñ(P_t)``, i.e. potential-based shaping
            (Ng, Harada, Russell 1999). With the paper's plain difference and a
            discounted critic, each step near the goal earns about ``(1 - gamma) w1``
            (50 a step for w1 = 5000, gamma = 0.99), more than the step penalty:
            agents learn to circle the goal before entering it. With ``gamma``
            equal to the critic's discount the field terms no longer reward lingering.

    Examples:
        A step from (100, 0) onto the goal at the origin, a zone at (100, 100), both fields of standard
        deviation 100 (``S = 100^2 I``), a 2 degree turn, the episode still running (code 0):
        attractive ``5000 (Ñ(P1) - Ñ(P0)) = 5000 (1 - e^-0.5) = 1967.347``, repulsive
        ``-10 (e^-1 - e^-0.5) = 2.387`` (the step moves away from the zone), energy ``-0.1 x 2^2 = -0.4``,
        the step penalty -10:

        >>> r = APFReward("apf_delta", 5000, 10, 0.1, [[1e4, 0], [0, 1e4]], [[1e4, 0], [0, 1e4]],
        ...               goal=[0., 0.], centers=[[100., 100.]])
        >>> p0, p1, a = torch.tensor([[100., 0.]]), torch.tensor([[0., 0.]]), torch.tensor([math.radians(2)])
        >>> terms = r.terms(p0, p1, a, torch.zeros(1, dtype=torch.long))
        >>> {k: round(float(v), 3) for k, v in terms.items()}
        {'attractive': 1967.347, 'repulsive': 2.387, 'energy': -0.4, 'step': -10.0, 'terminal': 0.0}
        >>> round(float(r(p0, p1, a, torch.zeros(1, dtype=torch.long))), 2)  # their sum
        1959.33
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
    shaping_gamma: float | None = None
    w4: float = 0.0
    radii: Sequence[float] = ()

    def __post_init__(self) -> None:
        if self.name not in REWARD_NAMES:
            raise ConfigError(f"reward.name must be one of {', '.join(REWARD_NAMES)}, got {self.name!r}")
        for key in (
            "w1",
            "w2",
            "w3",
            "step_penalty",
            "goal_bonus",
            "collision_penalty",
            "out_of_bounds_penalty",
            "timeout_penalty",
            "scale",
            "w4",
        ):
            setattr(self, key, _finite(getattr(self, key), f"reward.{key}"))
        if self.w4 < 0:
            raise ConfigError(f"reward.w4 must be >= 0, got {self.w4!r}")
        if self.w4 and self.name == "apf_static":
            raise ConfigError("reward.w4 (the navigation potential) applies to apf_delta and apf_multi, not apf_static")
        if self.w4 and len(self.radii) != len(self.centers):
            raise ConfigError(f"reward.w4 needs the zones' radii ({len(self.centers)} zones, {len(self.radii)} radii)")
        if self.shaping_gamma is not None:
            g = _finite(self.shaping_gamma, "reward.shaping_gamma")
            if not 0.0 < g <= 1.0:
                raise ConfigError(f"reward.shaping_gamma must be in (0, 1] or null, got {self.shaping_gamma!r}")
            if self.name == "apf_static":
                raise ConfigError(
                    "reward.shaping_gamma applies to the difference rewards (apf_delta, apf_multi), not apf_static"
                )
            self.shaping_gamma = g
        self._gamma1 = 1.0 if self.shaping_gamma is None else self.shaping_gamma
        s1 = _covariance(self.S1, "reward.S1")
        s2 = _covariance(self.S2, "reward.S2")
        self._s1_inv = torch.linalg.inv(s1).float()
        self._s2_inv = torch.linalg.inv(s2).float()
        self._goal = torch.as_tensor(self.goal, dtype=torch.float32).reshape(1, 2)
        self._centers = torch.as_tensor(self.centers, dtype=torch.float32).reshape(-1, 2)
        self._zones = [(float(cx), float(cy), float(r)) for (cx, cy), r in zip(self._centers.tolist(), self.radii)]
        self._terminal = torch.tensor(
            [0.0, self.goal_bonus, -self.collision_penalty, -self.out_of_bounds_penalty, -self.timeout_penalty]
        )
        self._setup_potentials(torch.linalg.inv(s1), torch.linalg.inv(s2))

    def _setup_potentials(self, s1_inv: torch.Tensor, s2_inv: torch.Tensor) -> None:
        """Constants of :meth:`potentials` and :meth:`from_potentials` (all scaled by ``scale``).

        Every formula's field part is ``u(P_{t+1}) - v(P_t)`` with ``u`` and ``v`` weighted sums
        of ``g = Ñ(P, Pf, S1)`` and ``c = sum_i Ñ(P, P_i, S2)``:

        * apf_delta: ``u = v = w1 g - w2 c`` (``u = gamma (w1 g - w2 c)`` with ``shaping_gamma``);
        * apf_multi: ``u = w1 g - w2 c``, ``v = w1 g`` (``u = gamma w1 g - w2 c`` with ``shaping_gamma``);
        * apf_static: ``u = 0``, ``v = -(w1 g - w2 c)``.
        """
        s, w1, w2 = self.scale, self.w1, self.w2
        self._means = [(float(self._goal[0, 0]), float(self._goal[0, 1]), _gaussian_coefficients(s1_inv))]
        k2 = _gaussian_coefficients(s2_inv)
        self._means += [(float(cx), float(cy), k2) for cx, cy in self._centers.tolist()]
        k = self._gamma1
        weights = {
            "apf_delta": ((k * w1, -k * w2), (w1, -w2)),
            "apf_multi": ((k * w1, -w2), (w1, 0.0)),
            "apf_static": ((0.0, 0.0), (-w1, w2)),
        }[self.name]
        (self._ug, self._uc), (self._vg, self._vc) = ((a * s, b * s) for a, b in weights)
        # the navigation potential -w4 D(P) (D: navigation_distance), in u with the shaping factor
        self._ud, self._vd = (-k * self.w4 * s, -self.w4 * s)
        # -w3 |A[deg]|^2 = k_energy A[rad]^2
        self._k_energy = -self.w3 * (180.0 / math.pi) ** 2 * s
        # step penalty and terminal term by outcome code (no step penalty on success)
        self._offsets = (self._terminal - self.step_penalty * torch.tensor([1.0, 0.0, 1.0, 1.0, 1.0])) * s

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], goal, centers, radii=()) -> APFReward:
        """Build from the ``reward`` config group and the scenario's goal, zone centres and radii."""
        known = {
            "name",
            "w1",
            "w2",
            "w3",
            "S1",
            "S2",
            "step_penalty",
            "goal_bonus",
            "collision_penalty",
            "out_of_bounds_penalty",
            "timeout_penalty",
            "scale",
            "shaping_gamma",
            "w4",
        }
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ConfigError(f"reward.{unknown[0]} is not a reward key (known: {', '.join(sorted(known))})")
        if "name" not in cfg:
            raise ConfigError(f"reward.name is missing (one of {', '.join(REWARD_NAMES)})")
        for key in ("w1", "w2", "w3", "S1", "S2"):
            if key not in cfg:
                raise ConfigError(f"reward.{key} is missing")
        return cls(goal=goal, centers=centers, radii=list(radii), **{k: cfg[k] for k in cfg})

    # ------------------------------------------------------------ fast path (the env's step)
    def potentials(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(u, v)`` at the points ``(x, y)`` (``[N]`` each), with the field part of the
        reward of a step ``P_t -> P_{t+1}`` equal to ``u(P_{t+1}) - v(P_t)`` (scaled).

        The env keeps ``v`` of each agent's position, so each step evaluates the
        Gaussians once, at the new position. See :meth:`_setup_potentials` for ``u, v``.
        """
        g = c = None
        for i, (mx, my, (kxx, kxy, kyy)) in enumerate(self._means):
            dx, dy = x - mx, y - my
            q = torch.mul(dx, dx).mul_(kxx).addcmul_(dx, dy, value=kxy).addcmul_(dy, dy, value=kyy).exp_()
            if i == 0:
                g = q
            elif c is None:
                c = q
            else:
                c += q
        if c is None:  # no zones
            c = torch.zeros_like(g)
        u = torch.mul(g, self._ug).add_(c, alpha=self._uc)
        if self.w4:
            d = self.navigation_distance(x, y)
            u.add_(d, alpha=self._ud)
        if (self._ug, self._uc, self._ud) == (self._vg, self._vc, self._vd):
            return u, u
        v = torch.mul(g, self._vg).add_(c, alpha=self._vc)
        return u, (v.add_(d, alpha=self._vd) if self.w4 else v)

    def navigation_distance(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """``D(P)``, ``[N]``: the length of the shortest path from ``P`` to the goal around each zone alone
        (straight when the segment to the goal misses the zone, else tangent, arc, tangent), the largest
        over the zones: exact with one zone (the tangent graph's length, SPEC section 8), a lower bound of
        it with several. The potential ``-w4 D`` of the navigation term (:class:`APFReward`, ``w4``)."""
        gx, gy = self.goal[0], self.goal[1]
        dxg, dyg = gx - x, gy - y
        straight = torch.sqrt(dxg * dxg + dyg * dyg)
        out = straight
        seg2 = (dxg * dxg + dyg * dyg).clamp_min(1e-12)
        for cx, cy, r in self._zones:
            ax, ay = x - cx, y - cy  # P - C
            bx, by = gx - cx, gy - cy  # G - C
            # distance from C to the segment P -> G
            t = ((-ax) * dxg + (-ay) * dyg).div(seg2).clamp(0.0, 1.0)
            qx, qy = ax + t * dxg, ay + t * dyg
            blocked = (qx * qx + qy * qy) < r * r
            da = torch.sqrt(ax * ax + ay * ay).clamp_min(r * (1 + 1e-6))
            db = math.sqrt(bx * bx + by * by)
            cos = ((ax * bx + ay * by) / (da * db)).clamp(-1.0, 1.0)
            arc = torch.acos(cos) - torch.acos(r / da) - math.acos(min(1.0, r / db))
            around = torch.sqrt(da * da - r * r) + math.sqrt(max(db * db - r * r, 0.0)) + r * arc.clamp_min(0.0)
            out = torch.maximum(out, torch.where(blocked, around, straight))
        return out

    def from_potentials(
        self, u1: torch.Tensor, v0: torch.Tensor, action_rad: torch.Tensor, outcome: torch.Tensor
    ) -> torch.Tensor:
        """The total reward ``[N]`` from ``u(P_{t+1})``, ``v(P_t)`` (:meth:`potentials`),
        the heading change (rad) and the outcome code; equal to :meth:`__call__`."""
        r = torch.sub(u1, v0).addcmul_(action_rad, action_rad, value=self._k_energy)
        return r.add_(self._offsets.to(r).index_select(0, outcome))

    # ------------------------------------------------------------ reference path
    def terms(
        self, p0: torch.Tensor, p1: torch.Tensor, action_rad: torch.Tensor, outcome: torch.Tensor
    ) -> dict[str, torch.Tensor]:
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
            k = self._gamma1  # 1 (the paper) or shaping_gamma
            attractive = self.w1 * (
                k * normalized_gaussian(p1, goal, s1)[:, 0] - normalized_gaussian(p0, goal, s1)[:, 0]
            )
            if self.w4:  # the navigation potential -w4 D(P), shaped like the Gaussians
                d0 = self.navigation_distance(p0[:, 0], p0[:, 1])
                d1 = self.navigation_distance(p1[:, 0], p1[:, 1])
                attractive = attractive - self.w4 * (k * d1 - d0)
            if self.name == "apf_delta":
                repulsive = -self.w2 * (
                    k * normalized_gaussian(p1, centers, s2).sum(-1) - normalized_gaussian(p0, centers, s2).sum(-1)
                )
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
