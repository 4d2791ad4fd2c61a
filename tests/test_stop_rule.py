"""The every-map stop rule: ``training.plateau_evals`` and the coverage of the reachable starts."""

from __future__ import annotations

import math

import torch

from pathrl.feasible_set import FeasibleSet, GridPathRatio, grid_starts
from pathrl.outcomes import Outcome
from pathrl.scenario import Scenario
from pathrl.schedule import Schedule, Stage, TrainState


def _run(schedule: Schedule, evaluations: list[tuple[float, float]], every: int = 1024) -> list[str | None]:
    """The messages of ``after_evaluation`` over evaluations of (coverage, path ratio), one every ``every``
    frames, until the training ends."""
    state, messages = TrainState(), []
    for coverage, path in evaluations:
        state.frames += every
        messages.append(schedule.after_evaluation(state, coverage, path))
        if state.done:
            break
    return messages


def test_plateau_ends_after_evaluations_without_improvement():
    s = Schedule([Stage("explore", 10**6, 5.0)], 1024, 100.0, 1.02, None, plateau_evals=2, plateau_coverage=99.0)
    # 98 -> 99.5 (better) -> the same coverage, a shorter path above 1.02 (better) -> two worse: ends at the 5th
    messages = _run(s, [(98.0, 1.1), (99.5, 1.05), (99.5, 1.03), (99.5, 1.04), (99.0, 1.01), (99.9, 1.0)])
    assert messages[:4] == [None] * 4 and len(messages) == 5
    assert messages[4] == (
        "training ends at frame 5120: no better periodic coverage or path in 2 evaluations "
        "(training.plateau_evals 2) since frame 3072: coverage 99.5% >= training.plateau_coverage 99, "
        "median path 1.0300"
    )


def test_plateau_a_shorter_path_within_the_target_is_no_improvement():
    s = Schedule([Stage("explore", 10**6, 5.0)], 1024, 100.0, 1.02, None, plateau_evals=2, plateau_coverage=99.0)
    # the best path 1.01 is already within until_path_ratio: 1.005 and 1.001 do not reset the count
    messages = _run(s, [(99.5, 1.01), (99.5, 1.005), (99.5, 1.001), (99.9, 1.0)])
    assert len(messages) == 3 and messages[2].startswith("training ends at frame 3072: no better")


def test_plateau_waits_for_its_coverage_and_is_off_by_default():
    on = Schedule([Stage("explore", 10**6, 5.0)], 1024, 100.0, 1.02, None, plateau_evals=1, plateau_coverage=99.0)
    off = Schedule([Stage("explore", 10**6, 5.0)], 1024, 100.0, 1.02, None)
    stuck = [(98.9, 1.01)] * 6  # below plateau_coverage: runs on
    assert _run(on, stuck) == [None] * 6 and _run(off, stuck) == [None] * 6
    assert _run(on, [(99.0, 1.01), (99.0, 1.01)])[-1].startswith("training ends at frame 2048")
    assert _run(off, [(99.0, 1.01)] * 6) == [None] * 6
    # the full coverage's own rule says its own reason
    assert _run(on, [(100.0, 1.01)]) == [
        "training ends at frame 1024: periodic coverage 100.0% >= training.until_coverage 100, "
        "median path 1.0100 <= training.until_path_ratio 1.02"
    ]


def _pocket() -> Scenario:
    """Eight zones of radius 80 in a ring of radius 150 around (300, 300): neighbours overlap (their centres
    are 2 * 150 * sin(22.5 deg) = 114.8 apart, less than 160), and the centre is a free pocket no path leaves."""
    zones = [(300 + 150 * math.cos(k * math.pi / 4), 300 + 150 * math.sin(k * math.pi / 4), 80.0) for k in range(8)]
    return Scenario(name="pocket", zones=zones, goal=(-200.0, -400.0))


def test_the_stop_rule_judges_the_reachable_starts():
    scenario = _pocket()
    starts, _ = grid_starts(scenario, 11)  # spacing 100: (300, 300) is the only grid start in the pocket
    pocket = (starts == torch.tensor([300.0, 300.0])).all(-1)
    assert int(pocket.sum()) == 1
    # the grid points inside a zone: those within 80 of a ring centre, counted here by hand over the 121 points
    inside = sum(
        any(math.hypot(x - cx, y - cy) < r for cx, cy, r in scenario.zones)
        for x in range(-500, 501, 100)
        for y in range(-500, 501, 100)
    )
    assert len(starts) == 121 - inside
    # a policy that reaches every start but the pocket's
    outcomes = torch.where(pocket, Outcome.TIMEOUT, Outcome.SUCCESS)
    n = len(starts)
    steps = torch.full((n,), 10)
    fs = FeasibleSet(starts, torch.zeros(n), outcomes, steps, {"n": 11}, scenario.free_start_area())
    assert math.isclose(fs.coverage, 100.0 * (n - 1) / n, rel_tol=1e-6)
    assert GridPathRatio(scenario).reachable_coverage(fs) == 100.0
    # ... so training.until_coverage=100 ends the training on that map
    s = Schedule([Stage("explore", 10**6, 5.0)], 1024, until_coverage=100.0)
    state = TrainState(frames=1024)
    assert s.after_evaluation(state, GridPathRatio(scenario).reachable_coverage(fs)) is not None and state.done
    # a reachable start missed counts against it
    fs.outcomes = torch.where(pocket | (torch.arange(n) == 0), Outcome.TIMEOUT, Outcome.SUCCESS)
    assert math.isclose(GridPathRatio(scenario).reachable_coverage(fs), 100.0 * (n - 2) / (n - 1))
