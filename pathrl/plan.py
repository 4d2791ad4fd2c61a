"""Plan paths from given starts with a saved run's policy, in plain batched tensors (no TorchRL env).

    python -m pathrl.plan run=logs/runs/<run> start=[400,400]
    python -m pathrl.plan run=logs/runs/<run> starts=[[400,400],[-300,100]] plot=paths.png json=plan.json
    python -m pathrl.plan logs/runs/<run> start=[400,400] backend=onnx max_steps=400

Arguments (``key=value``, :mod:`pathrl.cli`; the bare first word is ``run``): ``run`` (a finished
run directory), ``start`` (one ``[x, y]``) or ``starts`` (``[[x, y], ...]``), ``max_steps``
(default the run's ``env.max_steps``), ``plot`` (``FILE.png``: the paths over the zones),
``json`` (``FILE``: the result), ``backend`` (``torch``: the run's ``policy.pt2``; ``onnx``: its
``policy.onnx`` with onnxruntime, :mod:`pathrl.export`; ``numpy``: ``policy.pt2``'s weights in numpy and
each path flown alone in Python scalars, :mod:`pathrl.scalar`; ``c``: the same rules in C, compiled on
first use with the system's C compiler, :mod:`pathrl.native`: the fastest for one or a few starts).

Prints each path's outcome, steps, flown length and its ratio to the exact optimum.

The dynamics are the env's (SPEC section 1), written out in ``[N]`` float32 tensors, all starts
in one batch and a loop over time steps only, ending when every path has ended::

    phi_{t+1} = wrap(phi_t + A_t),  A_t = clamp(policy(x_t, y_t, phi_t, t), +/- max_turn)
    P_{t+1}   = P_t + speed * dt * [cos phi_{t+1}, sin phi_{t+1}]

with the env's operations in the env's order, so the paths are those of
:func:`pathrl.feasible_set.fly` through :class:`~pathrl.env.PathPlanningEnv`. The outcome of a
step (SPEC section 3) is :func:`classify`: collision when the segment ``P_t -> P_{t+1}`` comes
within a zone's radius, else success when it comes within ``goal_radius`` of the goal, else
out of bounds when ``P_{t+1}`` leaves the world box, else timeout at ``max_steps``. It uses
:mod:`pathrl.geometry`'s segment tests: the env's own test (``PathPlanningEnv._outcomes``)
needs an env instance. The two agree (tests/test_plan.py) but for rounding at a circle's edge:
they compute the same distance in a different order of float32 operations.

``backend=numpy`` flies each start alone with the same rules in float64 scalars
(:func:`pathrl.scalar.fly_one`, the actor as :class:`pathrl.scalar.NumpyPolicy`): no torch call per
step, so one path costs a few milliseconds instead of a hundred; its paths agree with the batched loop's
to rounding (tests/test_scalar.py). ``backend=c`` flies them with the same rules in C
(:class:`pathrl.native.NativePolicy`, tests/test_native.py): a fraction of a millisecond a path.

The initial heading is the env's (``env.smart_heading``: :func:`pathrl.geometry.smart_heading`,
else ``env.initial_heading``). Flown lengths end where the last segment enters the goal disc,
and the ratio divides them by the exact shortest length to that disc
(:class:`~pathrl.baselines.tangent_graph.TangentGraph`, SPEC section 8).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pathrl.cli import Arg, parse, positive_int, usage, wants_help
from pathrl.errors import ConfigError, one_line_errors
from pathrl.geometry import segment_circle_distance, smart_heading, wrap_angle
from pathrl.outcomes import Outcome

__all__ = [
    "Plan",
    "Planner",
    "plan",
    "classify",
    "lengths_to_goal_disc",
    "optimum_lengths",
    "path_ratios",
    "plot_plan",
    "main",
    "BACKENDS",
]

BACKENDS = ("torch", "onnx", "numpy", "c")
_ONE_BY_ONE = ("numpy", "c")  # each start flown alone (Planner.rollout_one_by_one)


# ----------------------------------------------------------------------------- the result
@dataclass
class Plan:
    """Paths planned from ``N`` starts (numpy arrays, one entry per start).

    Attributes:
        starts: ``[N, 2]``. headings0: ``[N]`` initial headings, rad.
        outcomes: ``success``, ``collision``, ``out_of_bounds`` or ``timeout`` per start
            (:mod:`pathrl.outcomes`); codes: the same as :class:`~pathrl.outcomes.Outcome` codes.
        steps: ``[N]`` steps flown (the step that ended the path included).
        lengths: ``[N]`` length flown up to the goal disc, NaN unless ``success``.
        optimum: ``[N]`` the exact shortest length to the goal disc (``inf``: no path; NaN: not computed).
        ratio: ``lengths / optimum``, NaN unless ``success`` (1 for a start already in the goal disc).
        paths: ``N`` arrays ``[steps + 1, 2]``, from the start to the last point flown.
        backend: ``torch``, ``onnx``, ``numpy`` or ``c``. max_steps: the episode limit used.
        decisions: policy calls of the batched loop (its time steps; ``numpy``, ``c``: of all the paths, each
            flown alone). seconds: the loop's wall time.
    """

    starts: np.ndarray
    headings0: np.ndarray
    outcomes: list[str]
    codes: np.ndarray
    steps: np.ndarray
    lengths: np.ndarray
    optimum: np.ndarray
    ratio: np.ndarray
    paths: list[np.ndarray] = field(repr=False)
    backend: str = "torch"
    max_steps: int = 0
    decisions: int = 0
    seconds: float = 0.0

    def __len__(self) -> int:
        return len(self.outcomes)

    @property
    def success(self) -> np.ndarray:
        return self.codes == Outcome.SUCCESS

    def to_json(self) -> dict:
        """A JSON-ready mapping (``null`` for NaN and ``inf``)."""

        def num(v) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "backend": self.backend,
            "max_steps": self.max_steps,
            "starts": self.starts.tolist(),
            "headings0": self.headings0.tolist(),
            "outcomes": list(self.outcomes),
            "codes": self.codes.tolist(),
            "steps": self.steps.tolist(),
            "lengths": [num(v) for v in self.lengths],
            "optimum": [num(v) for v in self.optimum],
            "ratio": [num(v) for v in self.ratio],
            "paths": [p.tolist() for p in self.paths],
            "decisions": self.decisions,
            "seconds": self.seconds,
        }

    def table(self) -> str:
        """One line per start: outcome, steps, length, optimum, ratio."""
        head = (
            ("start", 20),
            ("heading0", 9),
            ("outcome", 13),
            ("steps", 5),
            ("length", 9),
            ("optimum", 9),
            ("ratio", 7),
        )
        lines = [" ".join(name.rjust(width) for name, width in head)]
        for i in range(len(self)):
            x, y = self.starts[i]
            opt = self.optimum[i]
            lines.append(
                f"{f'[{x:g}, {y:g}]':>20} {math.degrees(self.headings0[i]):8.1f}d {self.outcomes[i]:>13} "
                f"{int(self.steps[i]):5d} {_fmt(self.lengths[i], '9.1f')} {_fmt(opt, '9.1f')} "
                f"{_fmt(self.ratio[i], '7.3f')}"
            )
        return "\n".join(lines)


def _fmt(v: float, spec: str) -> str:
    width = int(spec.split(".")[0])
    return format(v, spec) if math.isfinite(v) else ("-" if math.isnan(v) else "inf").rjust(width)


# ----------------------------------------------------------------------------- one step's outcome
def classify(scenario, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor, max_steps: int) -> torch.Tensor:
    """Outcome code of the steps ``p0 -> p1`` (``[N, 2]``) ending at step count ``t`` (``[N]``), ``[N]`` int64.

    SPEC section 3, with the env's precedence: collision beats success beats leaving the world
    beats the time limit; 0 (``running``) when none applies.
    """
    return _Outcomes(scenario, max_steps)(p0, p1, t)


class _Outcomes:
    """:func:`classify` with its constants made once: the goal appended to the zone centres, so that one
    :func:`~pathrl.geometry.segment_circle_distance` call gives both the zone tests
    (:func:`~pathrl.geometry.segment_hits_circle`: distance ``< r``) and the goal's (distance ``<= goal_radius``,
    :func:`~pathrl.geometry.point_segment_distance`)."""

    def __init__(self, scenario, max_steps: int) -> None:
        self.scenario = scenario
        self.points = torch.cat((scenario.centers.reshape(-1, 2), scenario.goal_tensor.reshape(1, 2)))  # [Z + 1, 2]
        self.radii = scenario.radii
        self.zones = int(self.radii.numel())
        self.goal_radius = float(scenario.goal_radius)
        self.max_steps = int(max_steps)

    def __call__(self, p0: torch.Tensor, p1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        dist = segment_circle_distance(p0, p1, self.points.to(p1))  # [N, Z + 1]
        code = torch.where(t >= self.max_steps, Outcome.TIMEOUT, Outcome.RUNNING)
        code = torch.where(self.scenario.inside_world(p1), code, Outcome.OUT_OF_BOUNDS)
        code = torch.where(dist[:, self.zones] <= self.goal_radius, Outcome.SUCCESS, code)
        if self.zones:
            code = torch.where((dist[:, : self.zones] < self.radii.to(p1)).any(-1), Outcome.COLLISION, code)
        return code


def lengths_to_goal_disc(
    paths: np.ndarray, steps: np.ndarray, codes: np.ndarray, goal, goal_radius: float
) -> np.ndarray:
    """Length flown until success, ``[N]`` float64 (NaN where the path did not succeed).

    ``paths`` is ``[T+1, N, 2]`` (as :func:`pathrl.feasible_set.fly` returns them). The sum of the
    path's first ``steps - 1`` segments plus the part of the last one up to where it enters the
    goal disc: the first ``s`` in ``[0, 1]`` with ``|A + s (B - A) - G| = goal_radius`` (0 when
    ``A`` is already inside), the root of ``|d|^2 s^2 + 2 (f . d) s + |f|^2 - R^2``,
    ``d = B - A``, ``f = A - G``.
    """
    p = np.asarray(paths, dtype=np.float64)
    steps = np.asarray(steps, dtype=np.int64)
    t_max, n = p.shape[0] - 1, p.shape[1]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=-1)  # [T, N]
    before_last = np.arange(t_max)[:, None] < (steps - 1)[None, :]
    whole = np.where(before_last, seg, 0.0).sum(0)
    cols = np.arange(n)
    k = np.clip(steps, 1, t_max)
    a, b = p[k - 1, cols], p[k, cols]
    d, f = b - a, a - np.asarray(goal, dtype=np.float64)
    dd, fd, ff = (d * d).sum(-1), (f * d).sum(-1), (f * f).sum(-1)
    r2 = float(goal_radius) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        root = (-fd - np.sqrt(np.maximum(fd * fd - dd * (ff - r2), 0.0))) / dd
    s = np.where((ff <= r2) | (dd <= 0.0), 0.0, np.clip(np.nan_to_num(root), 0.0, 1.0))
    ok = (np.asarray(codes) == Outcome.SUCCESS) & (steps >= 1)
    return np.where(ok, whole + s * np.sqrt(dd), np.nan)


# ----------------------------------------------------------------------------- the planner
def optimum_lengths(graph, starts: torch.Tensor) -> np.ndarray:
    """The exact shortest length from each start ``[N, 2]`` to the goal disc (SPEC section 8), ``[N]``, with a
    :class:`~pathrl.baselines.tangent_graph.TangentGraph` (``inf``: no path)."""
    return np.array([graph.query(s).length_to_goal_disc for s in starts.double().tolist()])


def path_ratios(lengths: np.ndarray, optimum: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``lengths / optimum``: NaN unless the path succeeded; 1 for a start already in the goal disc."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(optimum > 0, lengths / optimum, np.where(lengths == 0.0, 1.0, np.nan))
    return np.where(np.asarray(codes) == Outcome.SUCCESS, ratio, np.nan)


def _check_starts(starts: Any, scenario, key: str) -> torch.Tensor:
    """``starts`` as a float32 ``[N, 2]`` tensor; :class:`ConfigError` naming ``key`` when it is not one,
    lies inside a zone or outside the world."""
    try:
        arr = np.asarray(starts.detach().cpu() if isinstance(starts, torch.Tensor) else starts, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} must be [x, y] or [[x, y], ...], got {starts!r}") from None
    given = arr.tolist()
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0 or not np.isfinite(arr).all():
        raise ConfigError(f"{key} must be [x, y] or [[x, y], ...] of finite numbers, got {given!r}")
    out = torch.from_numpy(arr).to(torch.float32)
    scenario.check_starts(out, key=key)
    return out


class Planner:
    """The env's dynamics and outcomes (SPEC sections 1, 3) in plain tensors, for one policy and world.

    Args:
        scenario: the world (:class:`~pathrl.scenario.Scenario`).
        policy: raw observation ``[N, 4]`` float32 -> heading change ``[N, 1]`` rad (a tensor); for
            ``backend="numpy"`` a :class:`~pathrl.scalar.NumpyPolicy` (its ``decide`` flies each path alone),
            for ``backend="c"`` a :class:`~pathrl.native.NativePolicy` (its ``fly`` flies each path in C).
        speed, dt, max_turn_deg, max_steps, smart_heading, initial_heading, heading_inflate:
            the ``env`` keys (SPEC section 9), as the env reads them.
        backend: ``torch`` or ``onnx`` (a label for the result: the batched loop), ``numpy`` (each path
            flown alone in Python scalars, :mod:`pathrl.scalar`) or ``c`` (the same in C, :mod:`pathrl.native`).
    """

    def __init__(
        self,
        scenario,
        policy: Callable[[torch.Tensor], torch.Tensor],
        *,
        speed: float = 40.0,
        dt: float = 0.25,
        max_turn_deg: float = 15.0,
        max_steps: int = 300,
        smart_heading: bool = True,
        initial_heading: Any = 0.0,
        heading_inflate: float = 1.05,
        backend: str = "torch",
    ) -> None:
        try:
            ok = not isinstance(max_steps, bool) and int(max_steps) == max_steps and int(max_steps) >= 1
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.scenario = scenario
        self.policy = policy
        self.step_length = float(speed) * float(dt)
        self.max_turn = math.radians(float(max_turn_deg))
        self.max_steps = int(max_steps)
        self.smart_heading = bool(smart_heading)
        self.initial_heading = initial_heading
        self.heading_inflate = float(heading_inflate)
        if backend == "numpy" and not callable(getattr(policy, "decide", None)):
            raise ConfigError("backend numpy needs a policy with decide(x, y, phi, t) (pathrl.scalar.NumpyPolicy)")
        if backend == "c" and not callable(getattr(policy, "fly", None)):
            raise ConfigError("backend c needs a policy with fly(world, x, y, phi, ...) (pathrl.native.NativePolicy)")
        self.backend = backend
        self._outcomes = _Outcomes(scenario, self.max_steps)
        self._world = None  # backends numpy and c: the scenario as Python floats (pathrl.scalar.World)
        if backend in _ONE_BY_ONE:
            from pathrl.scalar import World

            self._world = World(scenario)
        self._graph = None

    @classmethod
    def from_run(cls, run, *, max_steps: int | None = None, backend: str = "torch", threads: int | None = 1):
        """The planner of a finished run: its config's scenario and ``env`` keys, its policy.

        ``backend="torch"``: ``policy.pt2``; ``"onnx"``: ``policy.onnx`` with onnxruntime
        (``threads`` intra-op threads); ``"numpy"``: ``policy.pt2``'s weights in numpy
        (:class:`~pathrl.scalar.NumpyPolicy`); ``"c"``: in C (:class:`~pathrl.native.NativePolicy`).
        ``max_steps`` overrides ``env.max_steps``.
        """
        from pathrl.build import make_scenario
        from pathrl.run_dir import RunDir

        if backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        rd = run if isinstance(run, RunDir) else RunDir(run)
        rd.require_finished()
        cfg = rd.load_config()
        scenario = make_scenario(cfg)
        if backend == "torch":
            policy = rd.load_policy()
        elif backend == "numpy":
            from pathrl.scalar import NumpyPolicy

            policy = NumpyPolicy.from_file(rd.policy_path)
        elif backend == "c":
            from pathrl.native import NativePolicy

            policy = NativePolicy.from_file(rd.policy_path)
        else:
            from pathrl.export import ONNX_NAME, load_onnx

            policy = onnx_policy(load_onnx(rd.path / ONNX_NAME, threads=threads))
        env = cfg.env
        return cls(
            scenario,
            policy,
            speed=env.speed,
            dt=env.dt,
            max_turn_deg=env.max_turn_deg,
            max_steps=env.max_steps if max_steps is None else max_steps,
            smart_heading=env.smart_heading,
            initial_heading=env.initial_heading,
            heading_inflate=env.heading_inflate,
            backend=backend,
        )

    def initial_headings(self, starts: torch.Tensor) -> torch.Tensor:
        """The env's initial heading of each start, ``[N]`` rad (``PathPlanningEnv.initial_headings``)."""
        sc = self.scenario
        if self.smart_heading:
            return smart_heading(starts, sc.goal_tensor, sc.centers, sc.radii, self.heading_inflate)
        if self.initial_heading == "goal":
            g = sc.goal_tensor
            return wrap_angle(torch.atan2(g[1] - starts[:, 1], g[0] - starts[:, 0]))
        phi = wrap_angle(torch.tensor(math.radians(float(self.initial_heading)), dtype=torch.float64)).item()
        return torch.full((starts.shape[0],), phi)

    @torch.no_grad()
    def rollout(self, starts: torch.Tensor, headings0: torch.Tensor | None = None):
        """Fly every start at once until every path has ended (the time limit ends the last at ``max_steps``);
        each step evaluates the policy on the paths still running only.

        Args:
            starts: ``[N, 2]`` float32, checked (see :meth:`__call__`).
            headings0: ``[N]`` initial headings (default :meth:`initial_headings`).

        Returns:
            ``(codes [N], steps [N], headings0 [N], paths [T+1, N, 2], decisions)``: tensors;
            ``paths`` stays at the end point after a path ends (as in :func:`pathrl.feasible_set.fly`).

        ``backend="numpy"`` or ``"c"``: :meth:`rollout_one_by_one`.
        """
        if self.backend in _ONE_BY_ONE:
            return self.rollout_one_by_one(starts, headings0)
        n = starts.shape[0]
        p = starts.to(torch.float32).clone()
        phi = (self.initial_headings(starts) if headings0 is None else torch.as_tensor(headings0)).to(torch.float32)
        headings0 = phi.clone()
        codes = torch.zeros(n, dtype=torch.int64)
        steps = torch.zeros(n, dtype=torch.int64)
        paths = torch.empty(self.max_steps + 1, n, 2)
        paths[0] = p
        step, turn, two_pi = self.step_length, self.max_turn, 2 * math.pi
        outcomes = self._outcomes
        # only the paths still running are flown: ``rows`` are their indices, ``p`` and ``phi`` their state
        # (a row's arithmetic does not depend on the others', so each path is the one the env flies)
        rows = torch.arange(n)
        decisions = 0
        for k in range(self.max_steps):
            t = torch.full((rows.shape[0],), float(k))
            obs = torch.cat((p, phi.unsqueeze(1), t.unsqueeze(1)), 1)
            action = self.policy(obs).reshape(-1).to(torch.float32).clamp(-turn, turn)
            decisions += 1
            # the env's step, operation for operation (PathPlanningEnv._step)
            phi = phi + action
            phi = torch.where(phi > math.pi, phi - two_pi, phi)
            phi = torch.where(phi <= -math.pi, phi + two_pi, phi)
            p1 = p + torch.stack((torch.cos(phi), torch.sin(phi)), 1).mul_(step)
            code = outcomes(p, p1, t + 1)
            paths[k + 1] = paths[k]  # an ended path stays at its end point (as in pathrl.feasible_set.fly)
            paths[k + 1, rows] = p1
            running = code == Outcome.RUNNING
            if not bool(running.all()):
                ended = rows[~running]
                codes[ended] = code[~running]
                steps[ended] = k + 1
                rows, p, phi = rows[running], p1[running], phi[running]
            else:
                p = p1
            if rows.shape[0] == 0:
                break
        return codes, steps, headings0, paths[: decisions + 1], decisions

    def rollout_one_by_one(self, starts: torch.Tensor, headings0: torch.Tensor | None = None):
        """:meth:`rollout` with each start flown alone in Python scalars (:func:`pathrl.scalar.fly_one`; the
        initial heading :func:`pathrl.scalar.heading0`), the policy's ``decide`` (a
        :class:`~pathrl.scalar.NumpyPolicy`) deciding each step: the same returns, ``decisions`` the policy
        calls of all the paths."""
        from pathrl.scalar import fly_one, heading0

        world, decide = self._world, self.policy.decide
        xy = starts.double().tolist()
        if headings0 is None:
            smart, fixed, inflate = self.smart_heading, self.initial_heading, self.heading_inflate
            h = [heading0(world, x, y, smart=smart, initial_heading=fixed, inflate=inflate) for x, y in xy]
        else:
            h = torch.as_tensor(headings0).double().expand(len(xy)).tolist()
        step, turn, max_steps = self.step_length, self.max_turn, self.max_steps
        if self.backend == "c":  # the flight in C (pathrl.native.NativePolicy.fly: fly_one's rules)
            fly = self.policy.fly
        else:

            def fly(world, x, y, phi, **kw):
                return fly_one(world, decide, x, y, phi, **kw)

        flown = [fly(world, x, y, phi, step=step, max_turn=turn, max_steps=max_steps) for (x, y), phi in zip(xy, h)]
        steps = np.array([k for _, k, _ in flown], dtype=np.int64)
        paths = np.empty((int(steps.max()) + 1, len(xy), 2), dtype=np.float32)
        for i, (_, k, points) in enumerate(flown):
            paths[: k + 1, i] = points
            paths[k + 1 :, i] = paths[k, i]  # an ended path stays at its end point
        codes = torch.from_numpy(np.array([c for c, _, _ in flown], dtype=np.int64))
        headings = torch.from_numpy(np.array(h, dtype=np.float32))
        return codes, torch.from_numpy(steps), headings, torch.from_numpy(paths), int(steps.sum())

    def optimum(self, starts: torch.Tensor) -> np.ndarray:
        """The exact shortest length from each start to the goal disc (SPEC section 8), ``[N]``."""
        from pathrl.baselines.tangent_graph import TangentGraph

        if self._graph is None:
            self._graph = TangentGraph(self.scenario)
        return optimum_lengths(self._graph, starts)

    def __call__(self, starts: Any, *, headings0: Any = None, key: str = "start", reference: bool = True) -> Plan:
        """Plan from ``starts`` (``[x, y]`` or ``[[x, y], ...]``).

        Args:
            starts: one start or many.
            headings0: initial headings, rad (default the run's: smart heading or ``env.initial_heading``).
            key: the name a bad start's error gives it.
            reference: compute the exact optimum and the ratio (else NaN).

        Raises:
            ConfigError: a start that is not a pair of finite numbers, lies inside a zone or outside the world.
        """
        s = _check_starts(starts, self.scenario, key)
        if headings0 is not None:
            try:
                h = np.asarray(headings0, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                h = np.array([np.nan])
            if h.shape[0] not in (1, s.shape[0]) or not np.isfinite(h).all():
                raise ConfigError(f"headings0 must be one angle or one per start (rad), got {headings0!r}")
            headings0 = wrap_angle(torch.from_numpy(h)).to(torch.float32).expand(s.shape[0])  # in (-pi, pi]
        t0 = time.perf_counter()
        codes, steps, h0, paths, decisions = self.rollout(s, headings0)
        seconds = time.perf_counter() - t0
        codes_np, steps_np, paths_np = codes.numpy(), steps.numpy(), paths.numpy()
        sc = self.scenario
        lengths = lengths_to_goal_disc(paths_np, steps_np, codes_np, sc.goal, sc.goal_radius)
        optimum = self.optimum(s) if reference else np.full(s.shape[0], np.nan)
        ratio = path_ratios(lengths, optimum, codes_np)
        return Plan(
            starts=s.double().numpy(),
            headings0=h0.double().numpy(),
            outcomes=[Outcome.name(c) for c in codes_np.tolist()],
            codes=codes_np.astype(np.int64),
            steps=steps_np.astype(np.int64),
            lengths=lengths,
            optimum=optimum,
            ratio=ratio,
            paths=[paths_np[: int(k) + 1, i].astype(np.float64) for i, k in enumerate(steps_np.tolist())],
            backend=self.backend,
            max_steps=self.max_steps,
            decisions=decisions,
            seconds=seconds,
        )


def onnx_policy(session) -> Callable[[torch.Tensor], torch.Tensor]:
    """An onnxruntime session of ``policy.onnx`` as a policy on tensors (:func:`pathrl.export.load_onnx`)."""
    from pathrl.export import INPUT_NAME, OUTPUT_NAME

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(session.run([OUTPUT_NAME], {INPUT_NAME: obs.numpy()})[0])

    return policy


def plan(
    run,
    starts,
    *,
    max_steps: int | None = None,
    backend: str = "torch",
    headings0=None,
    key: str = "start",
    reference: bool = True,
) -> Plan:
    """Plan paths from ``starts`` with the finished run ``run``'s policy (module docstring).

    Args:
        run: a run directory (path or :class:`~pathrl.run_dir.RunDir`) with ``.hydra/config.yaml`` and
            ``policy.pt2`` (and ``policy.onnx`` for ``backend="onnx"``).
        starts: ``[x, y]`` or ``[[x, y], ...]`` (a list, array or tensor).
        max_steps: the episode limit (default the run's ``env.max_steps``).
        backend: ``torch`` (``policy.pt2``), ``onnx`` (``policy.onnx`` with onnxruntime), ``numpy``
            (``policy.pt2``'s weights in numpy, each path flown alone) or ``c`` (the same in C, compiled
            on first use: the fastest for a few starts; needs a C compiler, :mod:`pathrl.native`).
        headings0: initial headings, rad (default the run's).
        key: the name a bad start's error gives it.
        reference: compute the exact optimum (the tangent graph) and the ratio.

    Raises:
        ConfigError: not a finished run, a bad start (naming ``key``), a bad ``max_steps`` or ``backend``.

    Examples:
        >>> p = plan("logs/runs/<run>", [[400, 400], [-300, 100]])            # doctest: +SKIP
        >>> p.outcomes, p.steps, p.ratio                                        # doctest: +SKIP
    """
    planner = Planner.from_run(run, max_steps=max_steps, backend=backend)
    return planner(starts, headings0=headings0, key=key, reference=reference)


# ----------------------------------------------------------------------------- figure
def plot_plan(result: Plan, scenario, path: str | os.PathLike, title: str = "") -> Path:
    """The paths over the zones and goal, coloured by outcome (:data:`pathrl.outcomes.PALETTE`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from pathrl.feasible_set import draw_world
    from pathrl.outcomes import PALETTE

    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    draw_world(ax, scenario)
    for p, name in zip(result.paths, result.outcomes):
        ax.plot(p[:, 0], p[:, 1], color=PALETTE[name], lw=1.3)
        ax.plot(p[:1, 0], p[:1, 1], "o", color=PALETTE[name], ms=4)
    counts = {name: result.outcomes.count(name) for name in dict.fromkeys(result.outcomes)}
    handles = [Line2D([], [], color=PALETTE[k], label=f"{k} ({v})") for k, v in counts.items()]
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    (x0, x1), (y0, y1) = scenario.start_region
    pts = np.concatenate([np.array([[x0, y0], [x1, y1]]), *result.paths])
    (wx0, wx1), (wy0, wy1) = scenario.world
    pad = 0.05 * (x1 - x0)
    ax.set_xlim(max(wx0, pts[:, 0].min() - pad), min(wx1, pts[:, 0].max() + pad))
    ax.set_ylim(max(wy0, pts[:, 1].min() - pad), min(wy1, pts[:, 1].max() + pad))
    ax.set_title(title or f"{len(result)} path(s)")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


# ----------------------------------------------------------------------------- command line
def _numbers(text: str):
    import yaml

    text = text.strip()
    if not text.startswith("["):
        text = f"[{text}]"
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(str(err).splitlines()[0]) from None


def _start(text: str) -> list[float]:
    """a point [x, y]"""
    v = _numbers(text)
    if not (isinstance(v, list) and len(v) == 2 and all(_is_number(c) for c in v)):
        raise ValueError("")
    return [float(c) for c in v]


def _starts(text: str) -> list[list[float]]:
    """a list of points [[x, y], ...]"""
    v = _numbers(text)
    if not (
        isinstance(v, list)
        and v
        and all(isinstance(p, list) and len(p) == 2 and all(_is_number(c) for c in p) for p in v)
    ):
        raise ValueError("")
    return [[float(c) for c in p] for p in v]


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _backend(text: str) -> str:
    """torch, onnx, numpy or c"""
    if text not in BACKENDS:
        raise ValueError("")
    return text


ARGS = (
    Arg("run", str, help="a finished run directory (also the bare first word)"),
    Arg("start", _start, None, help="one start [x, y]"),
    Arg("starts", _starts, None, help="several starts [[x, y], ...]"),
    Arg("max_steps", positive_int, None, help="episode limit (default the run's env.max_steps)"),
    Arg("plot", str, None, help="FILE.png: draw the paths over the zones and goal"),
    Arg("json", str, None, help="FILE: write the result as JSON"),
    Arg(
        "backend",
        _backend,
        "torch",
        help="torch (policy.pt2), onnx (policy.onnx, onnxruntime), numpy (one path at a time) or c (the same in C, "
        "compiled on first use: fastest for a few)",
    ),
)


@one_line_errors
def main(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or wants_help(argv):
        print(usage("pathrl.plan", ARGS, __doc__.split("\n\n")[0]))
        return
    args, _ = parse(argv, ARGS, tool="pathrl.plan", positional="run")
    if (args["start"] is None) == (args["starts"] is None):
        raise ConfigError("pathrl.plan: give start=[x,y] or starts=[[x,y],...] (one of them)")
    key = "start" if args["start"] is not None else "starts"
    from pathrl.run_dir import RunDir, atomic_write, check_writable
    from pathrl.validation import TOOL_GROUPS, validate_cfg

    rd = RunDir(args["run"])
    rd.require_finished()
    cfg = rd.load_config()
    validate_cfg(cfg, groups=TOOL_GROUPS, saved=True)  # the run's config, as a run would check it (docs/errors.md)
    for name in ("json", "plot"):  # where the outputs go: writable, before any work
        if args[name]:
            if Path(args[name]).is_dir():
                raise ConfigError(f"pathrl.plan: {name}={args[name]} is a directory, not a file")
            check_writable(Path(args[name]).parent, name)
    torch.set_num_threads(int(cfg.threads))
    planner = Planner.from_run(rd, max_steps=args["max_steps"], backend=args["backend"])
    result = planner(args[key], key=key)
    print(result.table())
    ok = int(result.success.sum())
    loop = "flown one at a time" if args["backend"] in _ONE_BY_ONE else "of the batched loop"
    print(
        f"{ok}/{len(result)} success; {result.decisions} decisions {loop} in "
        f"{result.seconds * 1e3:.1f} ms ({args['backend']})"
    )
    if args["json"]:
        out = atomic_write(Path(args["json"]), json.dumps({"run": str(rd.path), **result.to_json()}))
        print(f"wrote {out}")
    if args["plot"]:
        out = plot_plan(result, planner.scenario, args["plot"], title=f"{rd.path.name}: {ok}/{len(result)} success")
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
