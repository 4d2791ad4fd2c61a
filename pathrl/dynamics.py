"""The vehicle's step and the outcome of a step (SPEC sections 1, 3, 5): the one definition in torch.

:class:`~pathrl.env.PathPlanningEnv` (training, evaluation, :func:`pathrl.feasible_set.fly`) and
:class:`pathrl.plan.Planner` (paths from a saved run, without an env) both call these functions, so a
path flown by either is the same to the bit. Two ports write the same rules for one path at a time:
:func:`pathrl.scalar.fly_one` (Python floats) and ``pathrl/native/plan.c`` (C); tests/test_dynamics.py
checks both against this module on random states.

Motion of each vehicle, in ``[N]`` component tensors (on CPU several times faster than ``[N, 2]``
arithmetic)::

    A_t       = clamp(A, +/- max_turn)
    phi_{t+1} = wrap(phi_t + A_t)                                   in (-pi, pi]
    P_{t+1}   = P_t + speed * dt * [cos phi_{t+1}, sin phi_{t+1}]

Outcome of the step ``P_t -> P_{t+1}`` ending at step count ``t`` (:class:`Outcomes`), with this
precedence: **collision** when the segment comes strictly within a zone's radius, else **success** when it
comes within ``goal_radius`` of the goal, else **out of bounds** when ``P_{t+1}`` leaves the world box,
else **timeout** at ``t >= max_steps``, else ``running`` (0). The segment's distance to a point is
:func:`pathrl.geometry.segment_point_dist2`.

The initial heading (:func:`initial_headings`): the smart heading (:func:`pathrl.geometry.smart_heading`),
else ``"goal"`` (straight at the goal) or a fixed angle in degrees.

Examples:
    >>> from pathrl.scenario import Scenario
    >>> sc = Scenario("one", zones=[(0.0, 0.0, 5.0)], goal=(0.0, 22.0))
    >>> x, y, phi = torch.tensor([-30.0, -5.0]), torch.tensor([40.0, 3.0]), torch.tensor([0.0, 0.0])
    >>> x1, y1, phi1, dx, dy, a = step(x, y, phi, torch.tensor([0.1, 0.0]), 10.0, math.radians(15))
    >>> [round(v, 3) for v in x1.tolist()], [round(v, 3) for v in y1.tolist()]
    ([-20.05, 5.0], [40.998, 3.0])
    >>> outcome, terminated, truncated = Outcomes(sc, max_steps=300)(x1, y1, dx, dy, 0.01, torch.ones(2))
    >>> [Outcome.name(c) for c in outcome.tolist()], terminated.tolist()
    (['running', 'collision'], [False, True])
"""

from __future__ import annotations

import math
from typing import Any

import torch

from pathrl.geometry import segment_point_dist2, smart_heading, wrap_angle
from pathrl.outcomes import Outcome

__all__ = ["step", "initial_headings", "Outcomes", "outcome_table", "classify"]


def step(
    x: torch.Tensor, y: torch.Tensor, phi: torch.Tensor, action: torch.Tensor, step_length: float, max_turn: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """One step of ``N`` vehicles: ``(x1, y1, phi1, dx, dy, action)`` (``[N]`` each).

    Args:
        x, y, phi: positions and headings ``[N]`` (``phi`` in ``(-pi, pi]``).
        action: heading changes ``[N]`` rad, cast to ``phi``'s dtype and clamped to ``+/- max_turn``
            (the clamped one is returned: the reward's energy term reads it).
        step_length: ``speed * dt``. max_turn: rad, at most ``pi``.

    ``(dx, dy)`` is the displacement, ``x1 = x + dx``: the outcome's segment (:class:`Outcomes`).
    """
    action = action.to(phi.dtype).clamp(-max_turn, max_turn)
    phi = phi + action
    # wrap to (-pi, pi]: |A| <= pi and phi_t in (-pi, pi], so one correction suffices (and is exact)
    phi = torch.where(phi > math.pi, phi - 2 * math.pi, phi)
    phi = torch.where(phi <= -math.pi, phi + 2 * math.pi, phi)
    dx, dy = torch.cos(phi).mul_(step_length), torch.sin(phi).mul_(step_length)
    return x + dx, y + dy, phi, dx, dy, action


def initial_headings(
    starts: torch.Tensor,
    goal: torch.Tensor,
    centers: torch.Tensor,
    radii: torch.Tensor,
    *,
    smart: bool = True,
    initial_heading: Any = 0.0,
    inflate: float = 1.05,
) -> torch.Tensor:
    """The heading each start ``[N, 2]`` begins with, ``[N]`` rad in ``(-pi, pi]`` (SPEC section 5).

    ``smart``: :func:`~pathrl.geometry.smart_heading` past the first zone on the way (radius times
    ``inflate``); else ``initial_heading``: ``"goal"`` (straight at ``goal``) or an angle in degrees.
    """
    if smart:
        return smart_heading(starts, goal, centers, radii, inflate)
    if initial_heading == "goal":
        return wrap_angle(torch.atan2(goal[1] - starts[:, 1], goal[0] - starts[:, 0]))
    phi = wrap_angle(torch.tensor(math.radians(float(initial_heading)), dtype=torch.float64)).item()
    return torch.full((starts.shape[0],), phi, device=starts.device)


def outcome_table() -> torch.Tensor:
    """Outcome code by key ``timeout + 2 leaves + 4 success + 8 hit``, ``[16]`` int64.

    Collision beats success beats leaving the world beats the time limit.

    Examples:
        >>> [Outcome.name(c) for c in outcome_table()[[0, 1, 3, 7, 15]].tolist()]
        ['running', 'timeout', 'out_of_bounds', 'success', 'collision']
    """
    codes = []
    for key in range(16):
        timeout, leaves, success, hit = ((key >> bit) & 1 for bit in range(4))
        codes.append(
            Outcome.COLLISION
            if hit
            else Outcome.SUCCESS
            if success
            else Outcome.OUT_OF_BOUNDS
            if leaves
            else Outcome.TIMEOUT
            if timeout
            else Outcome.RUNNING
        )
    return torch.tensor(codes, dtype=torch.int64)


class Outcomes(torch.nn.Module):
    """The outcome rules of one world and episode limit (SPEC section 3), its constants made once.

    A module only to carry the code table as a buffer (it follows ``.to(device)``; not saved in a state dict).

    Args:
        scenario: the world (:class:`~pathrl.scenario.Scenario`).
        max_steps: the episode limit (``t >= max_steps`` is a timeout).
        device: where the code table lives (the positions' device).
    """

    def __init__(self, scenario, max_steps: int, device: Any = None) -> None:
        super().__init__()
        self.world = tuple(tuple(float(v) for v in side) for side in scenario.world)
        self.goal = tuple(float(v) for v in scenario.goal)
        self.goal_r2 = scenario.goal_radius**2
        self.zone_xyr2 = [(cx, cy, r * r) for cx, cy, r in scenario.zones]  # (x, y, squared radius) of each zone
        self.max_steps = int(max_steps)
        self.register_buffer("table", outcome_table().to(device), persistent=False)

    def forward(self, x1, y1, dx, dy, inv_len2, t) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(outcome [N] int64, terminated [N] bool, truncated [N] bool)`` of the segments
        ``(x1 - dx, y1 - dy) -> (x1, y1)`` ending at step counts ``t`` (``[N]``); ``inv_len2`` is
        ``1 / (dx^2 + dy^2)`` (a float for steps of one length, or ``[N]``).

        Collision, success and leaving the world terminate; the time limit alone truncates.
        """
        (wx0, wx1), (wy0, wy1) = self.world
        leaves = (x1 < wx0) | (x1 > wx1) | (y1 < wy0) | (y1 > wy1)
        gx, gy = self.goal
        success = segment_point_dist2(x1, y1, dx, dy, inv_len2, gx, gy) <= self.goal_r2
        terminated = success | leaves
        hit = None
        for cx, cy, r2 in self.zone_xyr2:
            h = segment_point_dist2(x1, y1, dx, dy, inv_len2, cx, cy) < r2
            hit = h if hit is None else hit.logical_or_(h)
        return self.code(leaves, success, hit, t, terminated)

    def code(self, leaves, success, hit, t, terminated) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`forward`'s result from the step's tests (``hit``: None without zones; ``terminated``:
        ``success | leaves``, updated in place): the precedence and the time limit (``t >= max_steps``)."""
        timeout = t >= self.max_steps
        # the code from a 4-bit key (timeout, leaves, success, hit) and a table: one lookup is
        # cheaper than four masked fills
        key = torch.add(timeout.view(torch.uint8), leaves.view(torch.uint8), alpha=2)
        key.add_(success.view(torch.uint8), alpha=4)
        if hit is not None:
            key.add_(hit.view(torch.uint8), alpha=8)
            terminated.logical_or_(hit)
        outcome = self.table.index_select(0, key.long())
        return outcome, terminated, timeout & ~terminated

    def classify(self, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Outcome code of the segments ``p0 -> p1`` (``[N, 2]``, any lengths) ending at step counts ``t``, ``[N]``."""
        x1, y1 = p1[:, 0].contiguous(), p1[:, 1].contiguous()
        dx, dy = x1 - p0[:, 0], y1 - p0[:, 1]
        inv_len2 = (dx * dx + dy * dy).clamp_min(1e-12).reciprocal_()
        return self(x1, y1, dx, dy, inv_len2, t)[0]


def classify(scenario, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor, max_steps: int) -> torch.Tensor:
    """Outcome code of the steps ``p0 -> p1`` (``[N, 2]``) ending at step counts ``t`` (``[N]``), ``[N]`` int64:
    :meth:`Outcomes.classify` of ``scenario`` and ``max_steps``."""
    return Outcomes(scenario, max_steps, device=p1.device).classify(p0, p1, t)
