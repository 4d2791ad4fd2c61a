"""Flying one any-map policy over many maps at once: each map's grid starts, all maps in one batched
:class:`~pathrl.anymap.env.AnyMapEnv`, measured against each map's exact shortest paths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict

from pathrl.anymap.env import AnyMapEnv
from pathrl.anymap.layouts import LayoutPool
from pathrl.feasible_set import fly, grid_starts
from pathrl.metrics import lengths_to_goal_disc, optimum_lengths, path_ratios
from pathrl.outcomes import Outcome

__all__ = ["MapResult", "evaluate_maps"]


@dataclass
class MapResult:
    """One map's grid: ``starts`` of the grid, their ``outcomes`` and path ``ratios`` (flown over the exact
    shortest length to the goal disc; NaN where the goal was not reached)."""

    name: str
    starts: torch.Tensor
    outcomes: np.ndarray
    ratios: np.ndarray

    @property
    def success(self) -> float:
        return float((self.outcomes == Outcome.SUCCESS).mean()) if len(self.outcomes) else 1.0


@torch.no_grad()
def evaluate_maps(policy, scenarios, reward, grid: int, max_zones: int, chunk: int = 20000, **env_kwargs):
    """Each scenario's ``grid x grid`` free starts flown by ``policy`` (observation -> action), maps batched
    together (``chunk`` agents at most at once); a :class:`MapResult` per scenario."""
    from pathrl.baselines.tangent_graph import TangentGraph

    rows = []  # (map index, starts)
    for i, sc in enumerate(scenarios):
        starts, _ = grid_starts(sc, grid)
        rows.append((i, starts))
    pool = LayoutPool.from_scenarios(scenarios, max_zones)
    results = [None] * len(scenarios)
    batch: list = []

    def run(batch):
        idx = torch.cat([torch.full((len(s),), i, dtype=torch.long) for i, s in batch])
        starts = torch.cat([s for _, s in batch])
        n = len(starts)
        env = AnyMapEnv(scenarios[0], reward, num_envs=n, max_zones=max_zones, seed=0, **env_kwargs)
        maps = {"zones": pool.zones[idx], "zone_mask": pool.mask[idx], "goal": pool.goal[idx], "start": starts}
        rings = dict(zip(("ang", "dist", "pt"), (t[idx] for t in pool.rings)))
        env.reset(TensorDict({**maps, "rings": TensorDict(rings, [n])}, [n]))
        outcomes, steps, _, paths, _ = fly(policy, env, starts)
        at = 0
        for i, s in batch:
            k = len(s)
            sc = scenarios[i]
            codes = outcomes[at : at + k].numpy()
            flown = lengths_to_goal_disc(paths[:, at : at + k].numpy(), steps[at : at + k].numpy(), codes, sc.goal,
                                         sc.goal_radius)  # fmt: skip
            ratios = path_ratios(flown, optimum_lengths(TangentGraph(sc), s), codes)
            results[i] = MapResult(sc.name, s, codes, ratios)
            at += k

    size = 0
    for i, s in rows:
        if batch and size + len(s) > chunk:
            run(batch)
            batch, size = [], 0
        batch.append((i, s))
        size += len(s)
    if batch:
        run(batch)
    return results
