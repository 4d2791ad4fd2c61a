"""The feasible set of a hand-built policy, worked out from the geometry (SPEC sections 1, 3, 5 and 7).

The policy never turns, so each path is a straight line from its start along its initial heading: where it
ends (collision, success, out of bounds, timeout) and after how many 10-unit steps follows from where that
line meets the zone, the goal disc and the world's edge, computed here in plain ``math``; the coverage and
the feasible area are then counts of those outcomes. The goal is moved off the grid's lattice, to
(-213, -388), so that no path ends within rounding of a step boundary (checked).
"""

from __future__ import annotations

import math

import pytest
import torch

from pathrl.config import load_group
from pathrl.env import make_env
from pathrl.feasible_set import evaluate_feasible_set
from pathrl.outcomes import Outcome

GOAL, GOAL_RADIUS = (-213.0, -388.0), 20.0
ZONE = (0.0, 0.0, 240.0)
STEP, MAX_STEPS, WORLD = 10.0, 300, 750.0  # env defaults: 40 units/s x 0.25 s; the world is +-750
FREE_AREA = 1000.0**2 - math.pi * 240.0**2  # the start square less the zone


def no_turn(obs: torch.Tensor) -> torch.Tensor:
    return torch.zeros(obs.shape[0], 1)


def _first_step_within(start, u, cx, cy, r) -> float | None:
    """The step (fractional: ray length / STEP) at which the line from ``start`` along ``u`` first comes
    within ``r`` of ``(cx, cy)``, or None."""
    s = (cx - start[0]) * u[0] + (cy - start[1]) * u[1]
    d2 = (cx - start[0]) ** 2 + (cy - start[1]) ** 2 - s * s
    if d2 >= r * r or s + math.sqrt(r * r - d2) < 0:
        return None
    return max(0.0, s - math.sqrt(r * r - d2)) / STEP


def straight_flight(start, phi) -> tuple[str, int, float]:
    """``(outcome, steps, margin)`` of the path that never turns: the first step whose segment enters the
    zone (collision) or the goal disc (success), or whose end leaves the world (out of bounds), else the
    timeout; collision before success before out of bounds on the same step (the env's precedence).
    ``margin``: the distance, in steps, of the deciding event from a step boundary."""
    u = (math.cos(phi), math.sin(phi))
    events = []
    for name, (cx, cy, r) in (("collision", ZONE), ("success", (*GOAL, GOAL_RADIUS))):
        t = _first_step_within(start, u, cx, cy, r)
        if t is not None:
            margin = abs(t - round(t)) if t > 0 else 1.0  # t = 0: the start is in the disc, step 1 ends there
            events.append((max(1, math.ceil(t)), len(events), name, margin))
    leave = min(((WORLD if c > 0 else -WORLD) - p) / c for p, c in zip(start, u) if abs(c) > 1e-12) / STEP
    events.append((math.floor(leave) + 1, 2, "out_of_bounds", abs(leave - round(leave))))
    events.append((MAX_STEPS, 3, "timeout", 1.0))
    k, _, name, margin = min(events)
    return name, k, margin


def fly_grid(**env_kwargs):
    scenario = dict(load_group("scenario", "single"), goal=list(GOAL))
    return evaluate_feasible_set(
        no_turn, lambda n: make_env(scenario, "apf_delta", num_envs=n, seed=0, **env_kwargs), 11
    )


@pytest.mark.parametrize(
    ("env_kwargs", "kinds", "reached"),
    [
        ({}, {"success", "out_of_bounds"}, 64),  # the smart heading: around the zone, past the goal when blocked
        ({"smart_heading": False, "initial_heading": "goal"}, {"success", "collision"}, 64),  # straight at the goal
    ],
    ids=["smart_heading", "straight_at_the_goal"],
)
def test_a_policy_that_never_turns(env_kwargs, kinds, reached):
    fs = fly_grid(**env_kwargs)
    starts = fs.starts.tolist()
    # the 11 x 11 grid (steps of 100) less the 21 points inside the zone of radius 240
    assert len(starts) == 121 - sum(
        x * x + y * y < 240.0**2 for x in range(-500, 501, 100) for y in range(-500, 501, 100)
    )
    assert len(starts) == 100
    want = [straight_flight(s, h) for s, h in zip(starts, fs.headings0.tolist())]
    assert min(m for _, _, m in want) > 1e-3  # no path ends within rounding of a step boundary
    assert [Outcome.name(int(o)) for o in fs.outcomes] == [w[0] for w in want]
    assert fs.steps.tolist() == [w[1] for w in want]
    assert {w[0] for w in want} == kinds
    # the headings: at the goal where nothing is in the way (always, without the smart heading); past the
    # circle 1.05 times the zone's radius where the zone blocks the line
    for (x, y), h, (name, _, _) in zip(starts, fs.headings0.tolist(), want):
        at_goal = math.atan2(GOAL[1] - y, GOAL[0] - x)
        if name == "success" or env_kwargs:
            assert math.remainder(h - at_goal, 2 * math.pi) == pytest.approx(0.0, abs=1e-5), (x, y)
        else:  # the line's distance from the zone's centre: 1.05 x 240
            assert abs(x * math.sin(h) - y * math.cos(h)) == pytest.approx(1.05 * 240.0, abs=1e-2), (x, y)
    # coverage: the share of successes; the feasible area: that share of the free start area
    assert sum(w[0] == "success" for w in want) == reached
    assert fs.coverage == pytest.approx(100.0 * reached / 100)
    assert fs.feasible_area == pytest.approx(reached / 100 * FREE_AREA)
