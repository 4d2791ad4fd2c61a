"""The paper's world as one batched TorchRL environment (SPEC sections 1-5).

:class:`PathPlanningEnv` holds ``N`` agents in one :class:`~torchrl.envs.EnvBase`
with ``batch_size=[N]``: every per-agent quantity is a tensor whose first
dimension is the batch, and no Python code loops over agents.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pathrl.errors import ConfigError
from pathrl.geometry import point_segment_distance, segment_hits_circle, smart_heading, wrap_angle
from pathrl.rewards import TERM_NAMES, APFReward, Outcome
from pathrl.scenario import Scenario

__all__ = ["PathPlanningEnv", "make_env"]


class PathPlanningEnv(EnvBase):
    """``N`` vehicles flying around circular no-go zones toward one destination.

    State of agent ``n``: position ``P = (x, y)``, heading ``phi`` (rad), step ``t``.
    Action: a signed heading change ``A`` (rad), ``|A| <= max_turn``. Motion
    (SPEC section 1)::

        phi_{t+1} = wrap(phi_t + A_t)
        P_{t+1}   = P_t + speed * dt * [cos phi_{t+1}, sin phi_{t+1}]

    Keys of the output:

    * ``observation`` ``[N, 4]``: raw ``(x, y, phi_prev [rad], t [steps])``; networks
      scale it themselves. At reset it is ``(x0, y0, phi0, 0)``.
    * ``reward`` ``[N, 1]``; ``done``, ``terminated``, ``truncated`` ``[N, 1]``.
    * ``outcome`` ``[N]`` int64, an :class:`~pathrl.rewards.Outcome` code: 0 while the
      episode runs, then ``success``, ``collision``, ``out_of_bounds`` (terminations)
      or ``timeout`` (a truncation: the critic bootstraps through it).
    * with ``reward_terms=True``, ``terms`` holds each reward term ``[N]``
      (``attractive``, ``repulsive``, ``energy``, ``step``, ``terminal``).

    Collision and success test the whole segment ``P_t -> P_{t+1}``; a step that
    does both counts as a collision.

    Reset: ``env.reset()`` draws random starts (uniform in ``scenario.start_region``
    outside every zone, or within ``scenario.start_spread`` of ``scenario.start``)
    with the env's private generator; ``env.reset(TensorDict({"start": xy}, [N]))``
    starts from given points (validated). A partial reset honours ``"_reset"``.

    Args:
        scenario: the world.
        reward: the reward (its goal and centres must be the scenario's).
        num_envs: ``N``, the number of agents.
        speed: units per second. dt: seconds per step.
        max_turn_deg: the bound on ``|A|``, degrees per step.
        max_steps: episode limit (truncation).
        smart_heading: start at the paper's smart initial heading (SPEC section 5);
            otherwise at ``initial_heading``.
        initial_heading: ``"goal"`` (straight at the destination) or an angle in degrees.
        heading_inflate: radius factor of the circle the smart heading aims past.
        reward_terms: add the ``terms`` entry to every step's output.
        seed: seed of the private generator.

    Examples:
        >>> from pathrl.env import make_env
        >>> env = make_env("single", "apf_delta", num_envs=8, seed=0)
        >>> td = env.rollout(5)
        >>> td.batch_size, td["next", "reward"].shape
        (torch.Size([8, 5]), torch.Size([8, 5, 1]))
    """

    batch_locked = True

    def __init__(
        self,
        scenario: Scenario,
        reward: APFReward,
        num_envs: int = 64,
        speed: float = 40.0,
        dt: float = 0.25,
        max_turn_deg: float = 15.0,
        max_steps: int = 300,
        smart_heading: bool = True,
        initial_heading: Any = 0.0,
        heading_inflate: float = 1.05,
        reward_terms: bool = False,
        seed: int | None = None,
        device: Any = "cpu",
    ) -> None:
        _check_env_args(num_envs, speed, dt, max_turn_deg, max_steps, initial_heading, heading_inflate)
        super().__init__(batch_size=torch.Size([int(num_envs)]), device=device)
        self.scenario = scenario
        self.reward_fn = reward
        self.speed, self.dt = float(speed), float(dt)
        self.max_turn = math.radians(float(max_turn_deg))
        self.max_steps = int(max_steps)
        self.smart_heading = bool(smart_heading)
        self.initial_heading = initial_heading
        self.heading_inflate = float(heading_inflate)
        self.reward_terms = bool(reward_terms)
        n = self.batch_size
        dev = self.device

        self.register_buffer("_centers", scenario.centers.to(dev), persistent=False)
        self.register_buffer("_radii", scenario.radii.to(dev), persistent=False)
        self.register_buffer("_goal", scenario.goal_tensor.to(dev), persistent=False)
        self.register_buffer("_pos", torch.zeros(*n, 2, device=dev), persistent=False)
        self.register_buffer("_phi", torch.zeros(*n, device=dev), persistent=False)
        self.register_buffer("_t", torch.zeros(*n, device=dev), persistent=False)

        obs = Composite(
            observation=Unbounded(shape=(*n, 4), device=dev),
            outcome=Bounded(0, len(Outcome.NAMES) - 1, shape=n, dtype=torch.int64, device=dev),
            shape=n,
        )
        if self.reward_terms:
            obs["terms"] = Composite({k: Unbounded(shape=n, device=dev) for k in TERM_NAMES}, shape=n)
        self.observation_spec = obs
        self.action_spec = Bounded(-self.max_turn, self.max_turn, shape=(*n, 1), device=dev)
        self.reward_spec = Unbounded(shape=(*n, 1), device=dev)
        self.full_done_spec = Composite(
            done=Categorical(2, shape=(*n, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=(*n, 1), dtype=torch.bool, device=dev),
            truncated=Categorical(2, shape=(*n, 1), dtype=torch.bool, device=dev),
            shape=n,
        )
        self._rng = torch.Generator()
        self._set_seed(seed)

    # ---------------------------------------------------------------- helpers
    @property
    def step_length(self) -> float:
        return self.speed * self.dt

    def sample_starts(self, n: int) -> torch.Tensor:
        """``n`` random starts outside every zone, from the private generator."""
        sc = self.scenario
        if sc.start is not None:
            lo = torch.tensor(sc.start) - sc.start_spread
            hi = torch.tensor(sc.start) + sc.start_spread
        else:
            (x0, x1), (y0, y1) = sc.start_region
            lo, hi = torch.tensor([x0, y0]), torch.tensor([x1, y1])
        out = lo + (hi - lo) * torch.rand(n, 2, generator=self._rng)
        bad = sc.inside_zone(out) | ~sc.inside_world(out)
        for _ in range(1000):  # rejection sampling: loops over redraws, not agents
            if not bad.any():
                break
            k = int(bad.sum())
            out[bad] = lo + (hi - lo) * torch.rand(k, 2, generator=self._rng)
            bad = sc.inside_zone(out) | ~sc.inside_world(out)
        else:
            raise ConfigError("scenario.start_region has (almost) no free area outside the zones")
        return out.to(self.device)

    def initial_headings(self, starts: torch.Tensor) -> torch.Tensor:
        """The heading each start begins with, ``[N]`` rad (smart or default)."""
        if self.smart_heading:
            return smart_heading(starts, self._goal, self._centers, self._radii, self.heading_inflate)
        if self.initial_heading == "goal":
            g = self._goal
            return torch.atan2(g[1] - starts[:, 1], g[0] - starts[:, 0])
        return torch.full((starts.shape[0],), math.radians(float(self.initial_heading)), device=starts.device)

    def _observation(self) -> torch.Tensor:
        return torch.cat((self._pos, self._phi.unsqueeze(-1), self._t.unsqueeze(-1)), -1)

    # ---------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = None
        starts = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
            starts = tensordict.get("start", None)
        if starts is not None:
            starts = starts.to(self.device, torch.float32).reshape(n, 2)
            check = starts if mask is None else starts[mask.reshape(n)]
            self.scenario.check_starts(check.cpu(), key="start")
        else:
            starts = self.sample_starts(n)
        phi0 = self.initial_headings(starts)
        if mask is None:
            self._pos = starts
            self._phi = phi0
            self._t = torch.zeros_like(self._t)
        else:
            m = mask.reshape(n)
            self._pos = torch.where(m.unsqueeze(-1), starts, self._pos)
            self._phi = torch.where(m, phi0, self._phi)
            self._t = torch.where(m, torch.zeros_like(self._t), self._t)
        out = {
            "observation": self._observation(),
            "outcome": torch.zeros(n, dtype=torch.int64, device=self.device),
            "done": torch.zeros(n, 1, dtype=torch.bool, device=self.device),
            "terminated": torch.zeros(n, 1, dtype=torch.bool, device=self.device),
            "truncated": torch.zeros(n, 1, dtype=torch.bool, device=self.device),
        }
        if self.reward_terms:
            z = torch.zeros(n, device=self.device)
            out["terms"] = {k: z for k in TERM_NAMES}
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(-1).clamp(-self.max_turn, self.max_turn)
        p0 = self._pos
        phi = wrap_angle(self._phi + action)
        p1 = p0 + self.step_length * torch.stack((torch.cos(phi), torch.sin(phi)), -1)
        t = self._t + 1
        outcome = self.classify(p0, p1, t)
        terminated = (outcome == Outcome.SUCCESS) | (outcome == Outcome.COLLISION) | (outcome == Outcome.OUT_OF_BOUNDS)
        truncated = outcome == Outcome.TIMEOUT
        self._pos, self._phi, self._t = p1, phi, t
        out = {
            "observation": self._observation(),
            "outcome": outcome,
            "done": (terminated | truncated).unsqueeze(-1),
            "terminated": terminated.unsqueeze(-1),
            "truncated": truncated.unsqueeze(-1),
        }
        if self.reward_terms:
            terms = self.reward_fn.terms(p0, p1, action, outcome)
            out["terms"] = terms
            out["reward"] = sum(terms.values()).unsqueeze(-1)
        else:
            out["reward"] = self.reward_fn(p0, p1, action, outcome).unsqueeze(-1)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def classify(self, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Outcome code of the steps ``p0 -> p1`` ending at step count ``t``, ``[N]``."""
        code = torch.where(t >= self.max_steps, Outcome.TIMEOUT, Outcome.RUNNING)
        (x0, x1), (y0, y1) = self.scenario.world
        out = (p1[:, 0] < x0) | (p1[:, 0] > x1) | (p1[:, 1] < y0) | (p1[:, 1] > y1)
        code = torch.where(out, Outcome.OUT_OF_BOUNDS, code)
        success = point_segment_distance(p0, p1, self._goal) <= self.scenario.goal_radius
        code = torch.where(success, Outcome.SUCCESS, code)
        if self._radii.numel():
            hit = segment_hits_circle(p0, p1, self._centers, self._radii).any(-1)
            code = torch.where(hit, Outcome.COLLISION, code)
        return code

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self._rng.manual_seed(int(seed))


def _check_env_args(num_envs, speed, dt, max_turn_deg, max_steps, initial_heading, heading_inflate) -> None:
    def positive(value, key, kind=float):
        try:
            v = kind(value)
        except (TypeError, ValueError):
            raise ConfigError(f"env.{key} must be a number, got {value!r}") from None
        if not (math.isfinite(v) and v > 0) or (kind is int and v != value):
            raise ConfigError(f"env.{key} must be a positive {kind.__name__}, got {value!r}")
        return v

    positive(num_envs, "num_envs", int)
    positive(speed, "speed")
    positive(dt, "dt")
    mt = positive(max_turn_deg, "max_turn_deg")
    if mt > 180:
        raise ConfigError(f"env.max_turn_deg must be <= 180, got {max_turn_deg!r}")
    positive(max_steps, "max_steps", int)
    if initial_heading != "goal":
        try:
            if not math.isfinite(float(initial_heading)):
                raise ValueError
        except (TypeError, ValueError):
            raise ConfigError(f"env.initial_heading must be 'goal' or an angle in degrees, got {initial_heading!r}") from None
    if not (math.isfinite(float(heading_inflate)) and float(heading_inflate) >= 1.0):
        raise ConfigError(f"env.heading_inflate must be >= 1, got {heading_inflate!r}")


def make_env(
    scenario: Scenario | Mapping[str, Any] | str,
    reward: APFReward | Mapping[str, Any] | str,
    **env_kwargs,
) -> PathPlanningEnv:
    """Build the env from objects, config mappings, or the names of the shipped config files.

    ``scenario`` and ``reward`` may be a :class:`Scenario` / :class:`APFReward`, a
    mapping with the config group's keys, or a name of a file in ``conf/scenario``
    / ``conf/reward`` (``"single"``, ``"apf_delta"``). ``env_kwargs`` are the
    ``env`` group's keys.
    """
    from pathrl.config import load_group

    if isinstance(scenario, str):
        scenario = load_group("scenario", scenario)
    if not isinstance(scenario, Scenario):
        scenario = Scenario.from_config(scenario)
    if isinstance(reward, str):
        reward = load_group("reward", reward)
    if not isinstance(reward, APFReward):
        reward = APFReward.from_config(reward, goal=scenario.goal, centers=[z[:2] for z in scenario.zones])
    return PathPlanningEnv(scenario, reward, **env_kwargs)
