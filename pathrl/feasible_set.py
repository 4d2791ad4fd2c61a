"""The feasible set (SPEC section 7): the starts from which the deterministic policy succeeds.

The starts of a grid over ``scenario.start_region`` (grid points inside a zone
are not starts) fly the policy in one batched rollout; a start is feasible when
its first episode ends in ``success``.

* ``coverage`` = feasible starts / starts, in percent;
* ``feasible_area`` = coverage x (start-square area minus zone area inside it).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from pathrl.env import PathPlanningEnv
from pathrl.errors import ConfigError
from pathrl.metrics import lengths_to_goal_disc, optimum_lengths, path_ratios
from pathrl.outcomes import Outcome

__all__ = [
    "grid_starts",
    "fly",
    "FeasibleSet",
    "evaluate_feasible_set",
    "evaluate_policy",
    "random_policy",
    "GridPathRatio",
]


def grid_starts(scenario, n: int) -> tuple[torch.Tensor, dict]:
    """The ``n x n`` grid over the start square without the points inside a zone.

    Returns ``(starts [M, 2], spec)`` where ``spec`` records the grid.
    """
    (x0, x1), (y0, y1) = scenario.start_region
    xs = torch.linspace(x0, x1, n)
    ys = torch.linspace(y0, y1, n)
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    pts = torch.stack((gx.reshape(-1), gy.reshape(-1)), -1)
    keep = ~scenario.inside_zone(pts) & scenario.inside_world(pts)
    spec = {"n": n, "x": [x0, x1], "y": [y0, y1], "points": n * n, "starts": int(keep.sum())}
    return pts[keep], spec


def random_policy(max_turn: float, seed: int = 0) -> Callable[[torch.Tensor], torch.Tensor]:
    """A policy that turns uniformly at random within the bound (the baseline to beat)."""
    g = torch.Generator().manual_seed(seed)

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return (torch.rand(obs.shape[0], 1, generator=g) * 2 - 1) * max_turn

    return policy


@torch.no_grad()
def fly(
    policy: Callable[[torch.Tensor], torch.Tensor],
    env: PathPlanningEnv,
    starts: torch.Tensor,
    keep_rollout: bool = False,
):
    """Fly the first episode from each start, all starts in one batched rollout.

    Args:
        policy: raw observation ``[N, 4]`` -> action ``[N, 1]`` (a ``PolicyNet``, the
            module of ``policy.pt2``, or any callable).
        env: a :class:`PathPlanningEnv` with ``num_envs == len(starts)``.
        starts: ``[N, 2]``.
        keep_rollout: also return the stacked ``[N, T]`` TensorDict of the steps
            (for the MCAP log).

    Returns:
        ``(outcomes [N] long, steps [N] long, headings0 [N], paths [T+1, N, 2], rollout or None)``;
        ``paths`` stays at the end point after an episode ends. The tensors are on the CPU (the rollout
        on the env's device).
    """
    n = starts.shape[0]
    td = env.reset(TensorDict({"start": starts}, batch_size=[n]))
    obs = td["observation"]
    headings0 = obs[:, 2].clone()
    outcome = torch.zeros(n, dtype=torch.long, device=env.device)
    steps = torch.zeros(n, dtype=torch.long, device=env.device)
    paths = [obs[:, :2].clone()]
    tds = []
    rows_policy = _RowsPolicy.of(policy, obs)
    for _ in range(env.max_steps):
        td["action"] = policy(obs) if rows_policy is None else rows_policy(obs, outcome == Outcome.RUNNING)
        td = env.step(td)
        nxt = td["next"]
        new = nxt["outcome"]
        running = outcome == Outcome.RUNNING
        first = running & (new != Outcome.RUNNING)
        outcome = torch.where(first, new, outcome)
        steps = torch.where(running, steps + 1, steps)
        paths.append(torch.where(running.unsqueeze(-1), nxt["observation"][:, :2], paths[-1]))
        if keep_rollout:  # the reset's extra keys (outcome, done, ...) only on the first step: keep the common ones
            tds.append(td.select("observation", "action", "next"))
        if (outcome != Outcome.RUNNING).all():
            break
        obs = nxt["observation"]
        td = nxt.select("observation")
    rollout = torch.stack(tds, 1) if keep_rollout else None
    return outcome.cpu(), steps.cpu(), headings0.cpu(), torch.stack(paths).cpu(), rollout


class _RowsPolicy:
    """A :class:`~pathrl.agents.PolicyNet`'s actions for :func:`fly` with its hidden layers on the rows still
    flying only: the actions of those rows are the bits of ``policy(obs)`` on every row; the finished rows' are
    any within the bound (an episode's steps after its end are not used).

    On the CPU a row's hidden layers (every linear layer but the last, and their ReLUs) come out of the matrix
    products with the same bits in a batch of any other rows, from 4 rows on (with 1 to 3 the kernel differs;
    ``tests/test_grid_rows.py``); the last layer (to 1 output) does not: its bits depend on the row's place in
    the batch. So the features are computed on every row (elementwise, cheap), the hidden layers on the flying
    rows (at least :attr:`MIN_ROWS`, padded with finished ones) into a buffer of every row, and the last layer,
    ``tanh`` and the bound on all of it. Made only for a ``PolicyNet`` on the CPU whose first step gives
    ``policy(obs)``'s bits (:meth:`of`); the policy's own call otherwise.
    """

    MIN_ROWS = 32

    def __init__(self, policy) -> None:
        self.features, self.hidden_layers = policy.scaler, torch.nn.Sequential(*policy.mlp[:-1])
        self.last, self.max_turn = policy.mlp[-1], policy.max_turn
        self.hidden: torch.Tensor | None = None
        self.first: tuple[torch.Tensor, torch.Tensor] | None = None  # the checked first step: (obs, action)

    @classmethod
    def of(cls, policy, obs: torch.Tensor) -> _RowsPolicy | None:
        """The rows' policy of ``policy`` for a rollout starting at ``obs``, or None (the policy's own call)."""
        from pathrl.agents import PolicyNet

        if type(policy) is not PolicyNet or obs.device.type != "cpu" or obs.shape[0] < 2 * cls.MIN_ROWS:
            return None
        mlp = policy.mlp
        if not (isinstance(mlp, torch.nn.Sequential) and len(mlp) > 1 and isinstance(mlp[-1], torch.nn.Linear)):
            return None
        if any(m._forward_hooks or m._forward_pre_hooks for m in policy.modules()):
            return None
        rows = cls(policy)
        action = rows(obs, None)
        if not torch.equal(action, policy(obs)):  # its arithmetic is the policy's forward
            return None
        rows.first = (obs, action)
        return rows

    def __call__(self, obs: torch.Tensor, flying: torch.Tensor | None) -> torch.Tensor:
        if self.first is not None:
            first, self.first = self.first, None
            if first[0] is obs:
                return first[1]
        n = obs.shape[0]
        features = self.features(obs)
        rows = None if flying is None or self.hidden is None else flying.nonzero().squeeze(-1)
        if rows is None or rows.numel() == n:
            self.hidden = self.hidden_layers(features)
        else:  # some rows finished: the hidden layers of the others
            if rows.numel() < self.MIN_ROWS:
                rows = torch.cat((rows, (~flying).nonzero().squeeze(-1)[: self.MIN_ROWS - rows.numel()]))
            self.hidden.index_copy_(0, rows, self.hidden_layers(features.index_select(0, rows)))
        return self.max_turn * torch.tanh(self.last(self.hidden))


@dataclass
class FeasibleSet:
    """The result of a feasible-set evaluation (the fields of ``feasible_set.json``)."""

    starts: torch.Tensor
    headings0: torch.Tensor
    outcomes: torch.Tensor
    steps: torch.Tensor
    grid: dict
    free_area: float
    paths: torch.Tensor | None = field(default=None, repr=False)
    rollout: object = field(default=None, repr=False)

    @property
    def feasible(self) -> torch.Tensor:
        return self.outcomes == Outcome.SUCCESS

    @property
    def coverage(self) -> float:
        return 100.0 * self.feasible.float().mean().item() if len(self.outcomes) else 0.0

    @property
    def feasible_area(self) -> float:
        return self.coverage / 100.0 * self.free_area

    def counts(self) -> dict[str, int]:
        return {Outcome.name(c): int((self.outcomes == c).sum()) for c in range(1, len(Outcome.NAMES))}

    def to_json(self) -> dict:
        return {
            "coverage": self.coverage,
            "feasible_area": self.feasible_area,
            "free_area": self.free_area,
            "grid": self.grid,
            "counts": self.counts(),
            "starts": [[round(v, 4) for v in p] for p in self.starts.tolist()],
            "headings0": [round(v, 6) for v in self.headings0.tolist()],
            "outcomes": [Outcome.name(c) for c in self.outcomes.tolist()],
            "steps": self.steps.tolist(),
        }

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_json()))
        return path

    @staticmethod
    def load(path: str | Path) -> dict:
        """The mapping stored in a ``feasible_set.json`` (for figures and comparisons)."""
        path = Path(path)
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ConfigError(f"{path}: not a feasible_set.json ({err})") from None


def evaluate_feasible_set(
    policy: Callable[[torch.Tensor], torch.Tensor],
    env_factory: Callable[[int], PathPlanningEnv],
    grid: int = 101,
    keep_paths: bool = True,
    keep_rollout: bool = False,
) -> FeasibleSet:
    """Measure the feasible set of ``policy`` on a ``grid x grid`` grid of starts.

    Args:
        policy: raw observation -> action (deterministic).
        env_factory: ``num_envs -> PathPlanningEnv`` (the scenario, reward and vehicle).
        grid: points per side.
        keep_paths: keep the ``[T+1, M, 2]`` positions (for the map's example paths).
        keep_rollout: keep the stacked TensorDict (for the MCAP log).
    """
    probe = env_factory(1)
    starts, spec = grid_starts(probe.scenario, grid)
    env = env_factory(starts.shape[0])
    outcomes, steps, headings0, paths, rollout = fly(policy, env, starts, keep_rollout=keep_rollout)
    return FeasibleSet(
        starts=starts,
        headings0=headings0,
        outcomes=outcomes,
        steps=steps,
        grid=spec,
        free_area=probe.scenario.free_start_area(),
        paths=paths if keep_paths else None,
        rollout=rollout,
    )


def evaluate_policy(
    policy_net: torch.nn.Module, env_factory: Callable[[int], PathPlanningEnv], grid: int, keep_rollout: bool = False
) -> FeasibleSet:
    """:func:`evaluate_feasible_set` of a training actor: in eval mode, without gradients, deterministic
    (TorchRL's ``ExplorationType.DETERMINISTIC``), keeping the paths; back in train mode afterwards."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    policy_net.eval()
    try:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            return evaluate_feasible_set(policy_net, env_factory, grid=grid, keep_paths=True, keep_rollout=keep_rollout)
    finally:
        policy_net.train()


class GridPathRatio:
    """The median, over a feasible-set evaluation's starts, of the length flown to the goal disc over the
    exact shortest one (:class:`~pathrl.baselines.tangent_graph.TangentGraph`, SPEC section 8); a start
    not reached counts as an infinitely long path, so below 50 % coverage the median is ``inf``.

    The periodic evaluations' ``eval/path_ratio`` and ``training.until_path_ratio``. The optimum of each
    grid start is computed once (the grid does not change between evaluations).
    """

    def __init__(self, scenario) -> None:
        self.scenario = scenario
        self._starts: torch.Tensor | None = None
        self._optimum = None

    def optimum(self, starts: torch.Tensor):
        """The grid's exact shortest lengths to the goal disc (computed again only for another grid)."""
        from pathrl.baselines.tangent_graph import TangentGraph

        if self._starts is None or self._starts.shape != starts.shape or not torch.equal(self._starts, starts):
            self._optimum = optimum_lengths(TangentGraph(self.scenario), starts)
            self._starts = starts.clone()
        return self._optimum

    def reachable_coverage(self, fs: FeasibleSet) -> float:
        """The coverage of the starts the tangent graph finds a path from (all of them on a map without an
        enclosed pocket), in percent: the coverage ``training.until_coverage`` and ``training.plateau_evals``
        judge, since no policy reaches a start that has no path."""
        reachable = torch.from_numpy(np.isfinite(self.optimum(fs.starts.cpu())))
        n = int(reachable.sum())
        if n == len(fs.starts):
            return fs.coverage
        return 100.0 * float((fs.feasible.cpu() & reachable).sum()) / n if n else 0.0

    def __call__(self, fs: FeasibleSet) -> float:
        if fs.paths is None or len(fs.starts) == 0:
            raise ValueError("GridPathRatio needs an evaluation with its paths (keep_paths=True)")
        sc = self.scenario
        codes = fs.outcomes.cpu().numpy()
        flown = lengths_to_goal_disc(fs.paths.cpu().numpy(), fs.steps.cpu().numpy(), codes, sc.goal, sc.goal_radius)
        ratio = path_ratios(flown, self.optimum(fs.starts.cpu()), codes)
        return float(np.median(np.where(np.isnan(ratio), np.inf, ratio)))  # a start not reached: infinitely long
