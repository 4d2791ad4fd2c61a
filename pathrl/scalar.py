"""One path at a time, in Python scalars and numpy: the fastest way to plan a single path (``backend=numpy``).

:class:`pathrl.plan.Planner` flies paths in batched torch tensors; for one start that costs a torch
call per operation (~25 of them a step, and ~0.5 ms for the smart heading), far more than the arithmetic.
Here the same rules are written for one path in ``math`` scalars (float64), and the actor's forward in
numpy on float32 arrays made once (:class:`NumpyPolicy`, read from the run's ``policy.pt2``):

* :class:`NumpyPolicy`: the deterministic actor (``pathrl.agents.PolicyNet``: the features, the MLP, the
  bound), ``[N, 4] -> [N, 1]`` (:meth:`~NumpyPolicy.__call__`) and one observation -> a float
  (:meth:`~NumpyPolicy.decide`);
* :func:`heading0`: the env's initial heading of one start (:func:`pathrl.geometry.smart_heading`, or
  ``env.initial_heading``);
* :func:`fly_one`: the vehicle's step (SPEC section 1) and the outcome rules (SPEC section 3, their
  precedence: collision, success, out of bounds, timeout) for one path.

A port: the rules are :mod:`pathrl.dynamics`'s (the env's and the batched planner's), written again for
Python floats; ``pathrl/native/plan.c`` is the same port in C. They compute the same step in float64 here
and float32 there, so a path agrees with the batched loop's to rounding, and its outcome and steps are the
same but where a path passes within rounding of a zone's or the goal's edge (tests/test_dynamics.py checks
one step from random states against the module, tests/test_scalar.py whole paths against the batched loop).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

import numpy as np

from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome

__all__ = ["NumpyPolicy", "heading0", "fly_one", "World"]

_TWO_PI = 2.0 * math.pi


class NumpyPolicy:
    """The deterministic actor in numpy (float32 weights; no torch call when it runs).

    Built from a ``PolicyNet``'s state dict (:meth:`from_state_dict`), e.g. that of a run's ``policy.pt2``
    (:meth:`from_file`): ``scaler.*`` (the features: ``absolute``, or ``relative`` with ``scaler.points``),
    ``mlp.<i>.weight`` / ``mlp.<i>.bias`` (Linear, ReLU, ..., Linear) and ``max_turn``. Each layer's bias is
    folded into its weight matrix (a last column, against a constant 1 kept at the end of each input
    buffer), so a hidden layer is one ``numpy.dot`` and one ``numpy.maximum`` into buffers made once (20-29 us a
    decision on the 2-core machine of docs/results.md, against 67-131 us for onnxruntime).

    Args:
        state_dict: name -> tensor or array.

    Raises:
        ConfigError: a state dict that is not a ``PolicyNet``'s.
    """

    def __init__(self, state_dict: Mapping) -> None:
        sd = {
            k: np.asarray(v.detach().cpu() if hasattr(v, "detach") else v, dtype=np.float32)
            for k, v in state_dict.items()
        }
        try:
            self.relative = "scaler.points" in sd
            base = "scaler.base." if self.relative else "scaler."
            self.inv_length = float(sd[base + "inv_length"])
            self.time_scale = float(sd[base + "time_scale"])
            self.points = [tuple(float(v) for v in p) for p in sd["scaler.points"].tolist()] if self.relative else []
            self.inv_edge = float(sd["scaler.inv_length"]) if self.relative else 0.0
            self.near_scale = float(sd["scaler.near_scale"]) if "scaler.near_scale" in sd else 0.0  # agent.near_scale
            self.max_turn = float(sd["max_turn"])
            idx = sorted({int(k.split(".")[1]) for k in sd if k.startswith("mlp.")})
            weights = [(sd[f"mlp.{i}.weight"], sd[f"mlp.{i}.bias"]) for i in idx]
        except (KeyError, ValueError, IndexError, TypeError):
            raise ConfigError("not a PolicyNet state dict (scaler.*, mlp.<i>.weight/bias, max_turn)") from None
        self.n_in = 5 + (4 if self.near_scale else 3) * len(self.points)
        if not weights or weights[0][0].shape[1] != self.n_in or weights[-1][0].shape[0] != 1:
            raise ConfigError(f"not a PolicyNet state dict (first layer takes {self.n_in} inputs, one output)")
        self.weights = weights  # for the batched forward
        # the single-observation forward: [W | b] against [x, 1]
        self._x = np.ones(self.n_in + 1, np.float32)
        self._hidden = []
        for w, b in weights[:-1]:
            out = np.ones(w.shape[0] + 1, np.float32)
            wb = np.ascontiguousarray(np.concatenate((w, b[:, None]), 1))
            self._hidden.append((wb, out, out[:-1], np.zeros(w.shape[0], np.float32)))
        w, b = weights[-1]
        self._out = np.ascontiguousarray(np.concatenate((w[0], b)))

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> NumpyPolicy:
        """The actor of an exported ``policy.pt2`` (its weights and buffers, read once by
        :func:`pathrl.program.load_program`, with its errors for a missing or damaged file)."""
        from pathrl.program import load_program

        program = load_program(path)  # a missing or damaged file: its one-line error
        try:
            return cls(program.state_dict)
        except ConfigError as err:
            raise ConfigError(f"{path}: {err}") from None

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The network's input of raw observations ``[N, 4]`` (``pathrl.agents`` ``ObservationScaler`` or
        ``RelativeFeatures``), ``[N, n_in]`` float32."""
        obs = np.asarray(obs, np.float32)
        x, y, phi, t = obs[:, 0:1], obs[:, 1:2], obs[:, 2:3], obs[:, 3:4]
        c, s = np.cos(phi), np.sin(phi)
        parts = [
            x * np.float32(self.inv_length),
            y * np.float32(self.inv_length),
            c,
            s,
            t * np.float32(self.time_scale) - 1,
        ]
        if self.relative:
            pts = np.array(self.points, np.float32)
            dx, dy = pts[:, 0] - x, pts[:, 1] - y
            dist = np.sqrt(dx * dx + dy * dy + np.float32(1e-6))
            gap = dist - pts[:, 2]
            parts += [(c * dx + s * dy) / dist, (c * dy - s * dx) / dist, gap * np.float32(self.inv_edge)]
            if self.near_scale:
                parts.append(np.exp(-gap / np.float32(self.near_scale)))
        return np.concatenate(parts, 1)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Heading changes ``[N, 1]`` rad (float32) of raw observations ``[N, 4]``, as ``policy.pt2`` gives them."""
        h = self.features(obs)
        for w, b in self.weights[:-1]:
            h = np.maximum(h @ w.T + b, 0)
        w, b = self.weights[-1]
        return (np.float32(self.max_turn) * np.tanh(h @ w.T + b)).astype(np.float32)

    def decide(self, x: float, y: float, phi: float, t: float) -> float:
        """The heading change (rad) for one observation ``(x, y, phi, t)``: :meth:`__call__` for ``N = 1``."""
        c, s = math.cos(phi), math.sin(phi)
        f = [x * self.inv_length, y * self.inv_length, c, s, t * self.time_scale - 1.0]
        if self.relative:
            cr, sr, ed, nr = [], [], [], []
            for px, py, r in self.points:
                dx, dy = px - x, py - y
                d = math.sqrt(dx * dx + dy * dy + 1e-6)
                cr.append((c * dx + s * dy) / d)
                sr.append((c * dy - s * dx) / d)
                ed.append((d - r) * self.inv_edge)
                if self.near_scale:
                    nr.append(math.exp(-(d - r) / self.near_scale))
            f += cr + sr + ed + nr
        h = self._x
        h[: self.n_in] = f
        dot, relu = np.dot, np.maximum
        for w, out, view, zero in self._hidden:
            dot(w, h, view)
            relu(view, zero, out=view)  # against an array of zeros: half the cost of the scalar 0 here
            h = out
        return self.max_turn * math.tanh(float(dot(self._out, h)))


class World:
    """A scenario's geometry as Python floats: zones ``[(cx, cy, r), ...]``, the goal, its radius, the world box."""

    def __init__(self, scenario) -> None:
        self.zones = [
            (float(cx), float(cy), float(r)) for (cx, cy), r in zip(scenario.centers.tolist(), scenario.radii.tolist())
        ]
        self.goal = tuple(float(v) for v in scenario.goal_tensor.tolist())
        self.goal_radius = float(scenario.goal_radius)
        (self.x0, self.x1), (self.y0, self.y1) = ((float(a), float(b)) for a, b in scenario.world)


def _wrap(phi: float) -> float:
    """:func:`pathrl.geometry.wrap_angle` of one angle: into ``(-pi, pi]``."""
    w = math.fmod(phi + math.pi, _TWO_PI)
    if w < 0.0:
        w += _TWO_PI
    w -= math.pi
    return math.pi if w == -math.pi else w


def _segment_distance(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> tuple[float, float, float]:
    """``pathrl.geometry._closest`` for one segment and centre: the distance, the unclamped fraction, the
    squared length (floored at 1e-12)."""
    abx, aby = bx - ax, by - ay
    acx, acy = cx - ax, cy - ay
    len2 = max(abx * abx + aby * aby, 1e-12)
    proj = (acx * abx + acy * aby) / len2
    u = min(max(proj, 0.0), 1.0)
    return math.hypot(acx - u * abx, acy - u * aby), proj, len2


def heading0(
    world: World, x: float, y: float, *, smart: bool = True, initial_heading=0.0, inflate: float = 1.05
) -> float:
    """The env's initial heading of the start ``(x, y)``, rad in ``(-pi, pi]``: :func:`pathrl.geometry.smart_heading`
    (``smart``), else ``env.initial_heading`` (degrees, or ``"goal"``)."""
    gx, gy = world.goal
    direct = math.atan2(gy - y, gx - x)
    if not smart:
        return _wrap(direct) if initial_heading == "goal" else _wrap(math.radians(float(initial_heading)))
    first, zone = math.inf, None
    for cx, cy, r in world.zones:  # the first zone the segment start -> goal enters (segment_entry_fraction)
        dist, proj, len2 = _segment_distance(x, y, gx, gy, cx, cy)
        if dist < r:
            acx, acy = cx - x, cy - y
            d2 = acx * acx + acy * acy - proj * proj * len2
            entry = max(proj - math.sqrt(max(r * r - d2, 0.0) / len2), 0.0)
            if entry < first:
                first, zone = entry, (cx, cy, r)
    if zone is None:
        return _wrap(direct)
    cx, cy, r = zone
    vx, vy = cx - x, cy - y
    d = math.hypot(vx, vy)
    half = math.asin(min(min(r * inflate, d * (1.0 - 1e-6)) / d, 1.0))
    toward = math.atan2(vy, vx)
    return _wrap(toward - half if _wrap(toward - direct) >= 0 else toward + half)


def fly_one(
    world: World,
    decide,
    x: float,
    y: float,
    phi: float,
    *,
    step: float,
    max_turn: float,
    max_steps: int,
) -> tuple[int, int, list[tuple[float, float]]]:
    """Fly one path from ``(x, y)`` with initial heading ``phi``: ``(outcome code, steps, points)``.

    ``decide(x, y, phi_prev, t) -> rad`` is the policy (:meth:`NumpyPolicy.decide`); ``points`` runs from the
    start to the last point flown (``steps + 1`` of them). :func:`pathrl.dynamics.step`, operation for
    operation, and the outcome of each step (:class:`pathrl.dynamics.Outcomes`' rules; the segment's distance
    measured from its start, as :func:`pathrl.geometry.segment_circle_distance` does).
    """
    zones, (gx, gy), r_goal = world.zones, world.goal, world.goal_radius
    wx0, wx1, wy0, wy1 = world.x0, world.x1, world.y0, world.y1
    cos, sin, hypot, pi = math.cos, math.sin, math.hypot, math.pi
    points = [(x, y)]
    for k in range(max_steps):
        a = decide(x, y, phi, float(k))
        a = -max_turn if a < -max_turn else (max_turn if a > max_turn else a)
        phi += a
        if phi > pi:
            phi -= _TWO_PI
        if phi <= -pi:
            phi += _TWO_PI
        x1, y1 = x + cos(phi) * step, y + sin(phi) * step
        points.append((x1, y1))
        abx, aby = x1 - x, y1 - y
        len2 = max(abx * abx + aby * aby, 1e-12)
        code = Outcome.RUNNING
        for cx, cy, r in zones:  # collision beats success beats leaving the world beats the time limit
            acx, acy = cx - x, cy - y
            u = min(max((acx * abx + acy * aby) / len2, 0.0), 1.0)
            if hypot(acx - u * abx, acy - u * aby) < r:
                code = Outcome.COLLISION
                break
        if code == Outcome.RUNNING:
            acx, acy = gx - x, gy - y
            u = min(max((acx * abx + acy * aby) / len2, 0.0), 1.0)
            if hypot(acx - u * abx, acy - u * aby) <= r_goal:
                code = Outcome.SUCCESS
            elif not (wx0 <= x1 <= wx1 and wy0 <= y1 <= wy1):
                code = Outcome.OUT_OF_BOUNDS
            elif k + 1 >= max_steps:
                code = Outcome.TIMEOUT
        if code != Outcome.RUNNING:
            return int(code), k + 1, points
        x, y = x1, y1
    return int(Outcome.TIMEOUT), max_steps, points
