"""The paper's world as one batched TorchRL environment (SPEC sections 1-5).

:class:`PathPlanningEnv` holds ``N`` agents in one :class:`~torchrl.envs.EnvBase`
with ``batch_size=[N]``: every per-agent quantity is a tensor whose first
dimension is the batch, and no Python code loops over agents.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pathrl import dynamics
from pathrl.errors import ConfigError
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
    does both counts as a collision. The step and the outcome rules are :mod:`pathrl.dynamics`'s
    (the planner, :class:`pathrl.plan.Planner`, calls the same).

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
        start_mix: with ``scenario.start`` set, the fraction of random starts drawn over
            ``scenario.start_region`` instead (0: all near the start, the paper's specialised
            agent). Not in the paper: early episodes near the goal teach the critic its value.
        random_heading_share: the fraction of random starts (those :meth:`sample_starts` draws, not the
            starts a reset is given) that begin at a heading drawn uniformly in ``(-pi, pi]`` instead of the
            smart or default one (0: none, no draw). Not in the paper: a policy for any current heading.
        start_margin: without ``scenario.start``, random starts are drawn over ``scenario.start_region``
            widened by this on every side (world units, kept inside ``scenario.world``; 0: the region itself).
            Not in the paper: states just outside the start square that its starts' shortest paths cross.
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
        start_mix: float = 0.0,
        random_heading_share: float = 0.0,
        start_margin: float = 0.0,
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
        self.start_mix = float(start_mix)
        if not 0.0 <= self.start_mix <= 1.0:
            raise ConfigError(f"env.start_mix must be in [0, 1], got {start_mix!r}")
        self.random_heading_share = float(random_heading_share)
        if not 0.0 <= self.random_heading_share <= 1.0:
            raise ConfigError(f"env.random_heading_share must be in [0, 1], got {random_heading_share!r}")
        self.start_margin = float(start_margin)
        if not (math.isfinite(self.start_margin) and self.start_margin >= 0.0):
            raise ConfigError(f"env.start_margin must be a number >= 0, got {start_margin!r}")
        self.reward_terms = bool(reward_terms)
        n = self.batch_size
        dev = self.device

        self.register_buffer("_centers", scenario.centers.to(dev), persistent=False)
        self.register_buffer("_radii", scenario.radii.to(dev), persistent=False)
        self.register_buffer("_goal", scenario.goal_tensor.to(dev), persistent=False)
        # State of each agent, one contiguous [N] tensor per quantity (the step works on the
        # components: on CPU that is several times faster than [N, 2] arithmetic).
        # _v is the reward's potential v(P_t) at the current position (APFReward.potentials).
        for name in ("_x", "_y", "_phi", "_t", "_v"):
            self.register_buffer(name, torch.zeros(*n, device=dev), persistent=False)
        # starts to draw some resets near (set_focus: the failing grid starts of the last periodic evaluation)
        self._focus = torch.zeros(0, 2)
        self.focus_fraction, self.focus_spread = 0.0, 0.0
        self.outcomes = dynamics.Outcomes(scenario, self.max_steps, device=dev)  # the outcome rules (SPEC 3)
        # where random starts are drawn: boxes (low corner, size) around scenario.start and over
        # scenario.start_region, and whether a draw can fall outside the world
        (wx0, wx1), (wy0, wy1) = scenario.world
        boxes = [scenario.start_region]
        if self.start_margin > 0 and scenario.start is None:
            ((x0, x1), (y0, y1)), m = scenario.start_region, self.start_margin
            boxes = [((max(wx0, x0 - m), min(wx1, x1 + m)), (max(wy0, y0 - m), min(wy1, y1 + m)))]
        if scenario.start is not None:
            (sx, sy), w = scenario.start, scenario.start_spread
            boxes.insert(0, ((sx - w, sx + w), (sy - w, sy + w)))
        self._start_boxes = [(torch.tensor([x0, y0]), torch.tensor([x1 - x0, y1 - y0])) for (x0, x1), (y0, y1) in boxes]
        self._starts_check_world = any(
            not (wx0 <= x0 and x1 <= wx1 and wy0 <= y0 and y1 <= wy1)
            for (x0, x1), (y0, y1) in boxes[: 1 if self.start_mix == 0 else 2]
        )
        self._starts_from = (
            f"scenario.start {list(scenario.start)} +/- scenario.start_spread {scenario.start_spread}"
            if scenario.start is not None
            else f"scenario.start_region {scenario.start_region}"
        )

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
        """``n`` random starts outside every zone, from the private generator.

        :meth:`Scenario.sample_free_starts` (rejection sampling: each round draws about 1.5x
        the starts still missing, one round is usually enough) over the env's start box, with
        ``env.start_mix`` of the draws redrawn over ``scenario.start_region``; then, with a focus
        (:meth:`set_focus`), each start is replaced with probability ``focus_fraction`` by one drawn
        uniformly within ``focus_spread`` (a square) of a focus point picked uniformly, kept where it lies in
        the env's start box, inside the world and outside every zone.
        """
        wide = self.scenario.start is not None and self.start_mix > 0
        starts = self.scenario.sample_free_starts(
            n,
            self._rng,
            box=self._start_boxes[0],
            wide_box=self._start_boxes[1] if wide else None,
            wide_fraction=self.start_mix if wide else 0.0,
            check_world=self._starts_check_world,
            where=self._starts_from,
        )
        if self._focus.shape[0] and self.focus_fraction > 0:
            starts = self._near_focus(starts)
        return starts.to(self.device)

    def _random_headings(self, phi0: torch.Tensor) -> torch.Tensor:
        """``phi0`` with each heading replaced, with probability ``env.random_heading_share``, by one drawn
        uniformly in ``(-pi, pi]`` (the private generator)."""
        k, g = phi0.shape[0], self._rng
        pick = torch.rand(k, generator=g) < self.random_heading_share
        h = math.pi - torch.rand(k, generator=g, dtype=torch.float64) * (2 * math.pi)  # (-pi, pi]
        return torch.where(pick.to(phi0.device), h.to(phi0.device, phi0.dtype), phi0)

    def set_focus(self, points: torch.Tensor | None, fraction: float, spread: float) -> None:
        """Draw ``fraction`` of later random starts within ``spread`` of ``points`` (``[K, 2]``; None or
        empty: uniform starts only): ``training.focus_failures``, the failing starts of a periodic
        evaluation. Saved in checkpoints with the env's state."""
        if not 0.0 <= float(fraction) < 1.0:
            raise ConfigError(f"training.focus_failures must be in [0, 1), got {fraction!r}")
        if not float(spread) > 0.0:
            raise ConfigError(f"training.focus_spread must be a number > 0, got {spread!r}")
        self._focus = torch.zeros(0, 2) if points is None else points.detach().to("cpu", torch.float32).reshape(-1, 2)
        self.focus_fraction, self.focus_spread = float(fraction), float(spread)

    def _near_focus(self, starts: torch.Tensor) -> torch.Tensor:
        n, g = starts.shape[0], self._rng
        pick = (torch.rand(n, generator=g) < self.focus_fraction).nonzero().squeeze(-1)
        if pick.numel() == 0:
            return starts
        k = pick.numel()
        idx = torch.randint(self._focus.shape[0], (k,), generator=g)
        cand = self._focus[idx] + (torch.rand(k, 2, generator=g) * 2 - 1) * self.focus_spread
        low, size = self._start_boxes[0]
        ok = ((cand >= low) & (cand <= low + size)).all(-1) & ~self.scenario.inside_zone(cand)
        ok &= self.scenario.inside_world(cand)  # a box round scenario.start may reach outside the world
        starts = starts.clone()
        starts[pick[ok]] = cand[ok]
        return starts

    def initial_headings(self, starts: torch.Tensor) -> torch.Tensor:
        """The heading each start begins with, ``[N]`` rad in ``(-pi, pi]`` (smart or default)."""
        return dynamics.initial_headings(
            starts,
            self._goal,
            self._centers,
            self._radii,
            smart=self.smart_heading,
            initial_heading=self.initial_heading,
            inflate=self.heading_inflate,
        )

    def _observation(self) -> torch.Tensor:
        """A new ``[N, 4]`` tensor ``(x, y, phi, t)``: column copies (a stack along dim 1 is slower)."""
        obs = torch.empty(*self.batch_size, 4, device=self.device)
        for j, column in enumerate((self._x, self._y, self._phi, self._t)):
            obs[:, j].copy_(column)
        return obs

    # ---------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = starts = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
            starts = tensordict.get("start", None)
        rows = None  # None: every row; else the indices of the rows to reset
        sampled = False  # the starts drawn here (env.random_heading_share applies to them only)
        if mask is not None and not bool(mask.all()):
            rows = mask.reshape(n).nonzero().squeeze(-1)
        if starts is not None:
            starts = starts.to(self.device, torch.float32).reshape(n, 2)
            if rows is not None:
                starts = starts[rows]
            self.scenario.check_starts(starts.cpu(), key="start")
        else:
            starts = self.sample_starts(n if rows is None else rows.numel())
            sampled = True
        if rows is None or rows.numel():
            x0, y0 = starts[:, 0].clone(), starts[:, 1].clone()
            phi0 = self.initial_headings(starts)
            if sampled and self.random_heading_share > 0:
                phi0 = self._random_headings(phi0)
            v0 = self.reward_fn.potentials(x0, y0)[1]
            if rows is None:
                self._x, self._y, self._phi, self._v = x0, y0, phi0, v0
                self._t = torch.zeros_like(x0)
            else:  # a partial reset: only the masked rows change
                for state, new in ((self._x, x0), (self._y, y0), (self._phi, phi0), (self._v, v0)):
                    state.index_copy_(0, rows, new)
                self._t.index_fill_(0, rows, 0.0)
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
        # The hot path: [N] component tensors, in-place ops where a result is private, and
        # the reward's potential at P_t kept from the previous step (see APFReward.potentials).
        step = self.step_length
        x0, y0 = self._x, self._y
        action = tensordict.get("action").reshape(-1)
        x1, y1, phi, dx, dy, action = dynamics.step(x0, y0, self._phi, action, step, self.max_turn)
        t = self._t + 1
        # forward, not the module's call: a few microseconds less a step (no hooks to run)
        outcome, terminated, truncated = self.outcomes.forward(x1, y1, dx, dy, 1.0 / (step * step), t)
        u1, v1 = self.reward_fn.potentials(x1, y1)
        out = {}
        if self.reward_terms:
            terms = self.reward_fn.terms(torch.stack((x0, y0), -1), torch.stack((x1, y1), -1), action, outcome)
            out["terms"] = terms
            reward = sum(terms.values())
        else:
            reward = self.reward_fn.from_potentials(u1, self._v, action, outcome)
        self._x, self._y, self._phi, self._t, self._v = x1, y1, phi, t, v1
        out["observation"] = self._observation()
        out["outcome"] = outcome
        out["reward"] = reward.unsqueeze(-1)
        out["done"] = (terminated | truncated).unsqueeze(-1)
        out["terminated"] = terminated.unsqueeze(-1)
        out["truncated"] = truncated.unsqueeze(-1)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def classify(self, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Outcome code of the steps ``p0 -> p1`` ending at step count ``t``, ``[N]``
        (:meth:`pathrl.dynamics.Outcomes.classify`)."""
        return self.outcomes.classify(p0, p1, t)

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
            raise ConfigError(
                f"env.initial_heading must be 'goal' or an angle in degrees, got {initial_heading!r}"
            ) from None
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
        reward = APFReward.from_config(
            reward, goal=scenario.goal, centers=[z[:2] for z in scenario.zones], radii=[z[2] for z in scenario.zones]
        )
    return PathPlanningEnv(scenario, reward, **env_kwargs)
