"""Why the paper's three-zone reward does not learn the passage: discounted returns of four
fixed behaviours from (400, 400), under reward variants, with no training.

    python benchmarks/triple_returns.py                 # gamma 0.99, the table of docs/results.md

Each behaviour is a sequence of 10-unit steps (the env's speed x dt) flown from (400, 400):

* ``passage``: the exact shortest path (``pathrl.baselines.tangent_graph``, zones 2 units wider)
  through the 57-unit passage between the zones at (0, 0) and (200, -400), until a step comes
  within the goal radius;
* ``south``: a detour east and south of the zone at (200, -400): (400, 400) -> (400, -600) ->
  (-200, -600) -> the destination;
* ``leave``: straight east until a step leaves the world box (out_of_bounds);
* ``loiter``: a circle of 5-degree turns around the start, forever (2000 steps; gamma^2000 ~ 2e-9).

Every step's outcome comes from the env's own segment tests (``PathPlanningEnv.classify``) and its
reward from pathrl's ``APFReward`` built from the composed config with the variant's overrides;
the heading change of a step is the turn between consecutive segments (the first is 0). The
return is ``sum_t gamma^t r_t`` in raw reward units (divided by ``reward.scale``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from pathrl.baselines.tangent_graph import shortest_path
from pathrl.build import make_env, make_reward, make_scenario
from pathrl.config import CONF_DIR
from pathrl.rewards import Outcome

START = (400.0, 400.0)
STEP = 10.0
MARGIN = 2.0

VARIANTS = [
    ("paper as printed (w2 120, no terminal terms)", ["experiment=triple_paper", "scenario.start_spread=0"]),
    ("pathrl default (w2 120, failure penalty 1000)", []),
    ("+ goal bonus 2000", ["reward.goal_bonus=2000"]),
    ("+ goal bonus 5000", ["reward.goal_bonus=5000"]),
    ("+ out-of-bounds penalty 2000", ["reward.out_of_bounds_penalty=2000"]),
    ("S1 (attraction) = 160000 I (sigma 400)", ["reward.S1=[[160000,0],[0,160000]]"]),
    ("S1 (attraction) = 250000 I (sigma 500)", ["reward.S1=[[250000,0],[0,250000]]"]),
    ("S1 = 250000 I + goal bonus 2000", ["reward.S1=[[250000,0],[0,250000]]", "reward.goal_bonus=2000"]),
    ("w2 = 30 (triple_specialised, triple_generalist)", ["reward.w2=30"]),
    ("w2 = 10", ["reward.w2=10"]),
    ("w2 = 0", ["reward.w2=0"]),
]


def resample(polyline: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` units of arc length along ``polyline``, and one step past its end
    along the last segment (that step reaches the goal disc)."""
    seg = np.diff(polyline, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(seg, axis=1))])
    s = np.arange(0.0, cum[-1] + step, step)
    xy = np.stack([np.interp(s, cum, polyline[:, 0]), np.interp(s, cum, polyline[:, 1])], axis=1)
    past = s > cum[-1]
    xy[past] = polyline[-1] + (seg[-1] / np.linalg.norm(seg[-1])) * (s[past] - cum[-1])[:, None]
    return xy


def behaviours(scenario) -> dict[str, np.ndarray]:
    # the shortest path around zones 2 units wider: a 10-unit chord of the exact path (which
    # touches the circles) cuts 0.05 units into a zone of radius 240
    wider = dataclasses.replace(scenario, zones=[(cx, cy, r + MARGIN) for cx, cy, r in scenario.zones])
    sp = shortest_path(START, wider)
    gx, gy = scenario.goal
    loiter_turn = math.radians(5.0)
    phi = math.radians(-90.0)
    pts = [START]
    for _ in range(2000):
        phi += loiter_turn
        pts.append((pts[-1][0] + STEP * math.cos(phi), pts[-1][1] + STEP * math.sin(phi)))
    return {
        "passage": resample(np.asarray(sp.waypoints, dtype=np.float64), STEP),
        "south": resample(np.array([START, (400.0, -600.0), (-200.0, -600.0), (gx, gy)]), STEP),
        "leave": np.array([(START[0] + STEP * k, START[1]) for k in range(0, 40)]),
        "loiter": np.array(pts),
    }


def discounted_return(cfg, points: np.ndarray, gamma: float) -> tuple[float, str, int]:
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    env = make_env(cfg, scenario, reward, num_envs=1, seed=0, max_steps=10**9)
    p = torch.as_tensor(points, dtype=torch.float32)
    p0, p1 = p[:-1], p[1:]
    t = torch.arange(1, len(p), dtype=torch.float32)
    outcome = env.classify(p0, p1, t)
    done = (outcome != Outcome.RUNNING).nonzero()
    end = int(done[0]) + 1 if len(done) else len(p0)  # the first step that ends the episode
    p0, p1, outcome = p0[:end], p1[:end], outcome[:end]
    d = p1 - p0
    heading = torch.atan2(d[:, 1], d[:, 0])
    action = torch.zeros(end)
    action[1:] = torch.atan2(torch.sin(heading[1:] - heading[:-1]), torch.cos(heading[1:] - heading[:-1]))
    r = reward(p0, p1, action, outcome) / reward.scale
    disc = gamma ** torch.arange(end, dtype=torch.float64)
    return float((r.double() * disc).sum()), Outcome.name(int(outcome[-1])), end


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gamma", type=float, default=0.99)
    args = ap.parse_args()
    with initialize_config_dir(config_dir=str(CONF_DIR), job_name="returns"):
        base = compose(config_name="config", overrides=["scenario=triple", "reward=apf_multi"])
    paths = behaviours(make_scenario(base))
    print(f"# discounted return (gamma {args.gamma}, raw units) of fixed behaviours from {START}, scenario triple")
    names = list(paths)
    rows = []
    for label, overrides in VARIANTS:
        with initialize_config_dir(config_dir=str(CONF_DIR), job_name="returns"):
            cfg = compose(config_name="config", overrides=["scenario=triple", "reward=apf_multi", *overrides])
        rows.append((label, [discounted_return(cfg, paths[n], args.gamma) for n in names]))
    info = rows[0][1]
    print("# steps / outcome: " + ", ".join(f"{n} {s} ({o})" for n, (_, o, s) in zip(names, info)))
    print("| reward | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    for label, vals in rows:
        best = max(range(len(vals)), key=lambda i: vals[i][0])
        cells = [f"**{v:.0f}**" if i == best else f"{v:.0f}" for i, (v, _, _) in enumerate(vals)]
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
