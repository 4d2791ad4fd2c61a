"""The planner: the env's dynamics and outcomes (:mod:`pathrl.dynamics`) without an env, for one policy and world.

:class:`Planner` flies every start at once in ``[N]`` float32 tensors (``backend`` ``torch`` or ``onnx``), or
each start alone through a port (``numpy``: :func:`pathrl.scalar.fly_one`, ``c``: :mod:`pathrl.native`), and
measures each path (:mod:`pathrl.metrics`); :func:`plan` is the planner of a finished run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from pathrl import dynamics
from pathrl.errors import ConfigError
from pathrl.geometry import wrap_angle
from pathrl.metrics import lengths_to_goal_disc, optimum_lengths, path_ratios
from pathrl.outcomes import Outcome
from pathrl.plan.backends import ONE_BY_ONE, check_backend, load_backend_policy
from pathrl.plan.result import Plan

__all__ = ["Planner", "plan"]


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
        self.speed, self.dt = float(speed), float(dt)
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
        self._outcomes = dynamics.Outcomes(scenario, self.max_steps)
        self._world = None  # backends numpy and c: the scenario as Python floats (pathrl.scalar.World)
        if backend in ONE_BY_ONE:
            from pathrl.scalar import World

            self._world = World(scenario)
        self._graph = None
        self._ocp = {}  # nodes -> the PseudoSpectralPlanner of this world and vehicle (refine)

    @classmethod
    def from_run(
        cls, run, *, max_steps: int | None = None, backend: str = "torch", threads: int | None = 1, scenario=None
    ):
        """The planner of a finished run: its config's scenario and ``env`` keys, its policy.

        ``scenario``: another map for an any-map run (``experiment=any_map``; a
        :class:`~pathrl.scenario.Scenario` or a name, ``"triple"`` or ``random<n>_s<seed>``); ``run=None``: the
        any-map policy shipped in the package (:func:`pathrl.policies.any_map_run`) on ``scenario``.

        ``backend="torch"``: ``policy.pt2``; ``"onnx"``: ``policy.onnx`` with onnxruntime
        (``threads`` intra-op threads); ``"numpy"``: ``policy.pt2``'s weights in numpy
        (:class:`~pathrl.scalar.NumpyPolicy`); ``"c"``: in C (:class:`~pathrl.native.NativePolicy`).
        ``max_steps`` overrides ``env.max_steps``.
        """
        from pathrl.build import make_scenario
        from pathrl.run_dir import RunDir

        check_backend(backend)
        if run is None:
            from pathrl.policies import any_map_run

            if scenario is None:
                raise ConfigError("run=None plans with the shipped any-map policy and needs a scenario")
            rd = any_map_run()
        else:
            rd = run if isinstance(run, RunDir) else RunDir(run)
        rd.require_finished()
        cfg = rd.load_config()
        if scenario is None:
            scenario = make_scenario(cfg)
        else:
            if cfg.get("any_map") is None:
                raise ConfigError(f"{rd.path}: not an any-map run (experiment=any_map): it plans on its own map only")
            if isinstance(scenario, str):
                from pathrl.anymap.plan import named_scenario

                scenario = named_scenario(scenario)
        if cfg.get("any_map") is not None:  # experiment=any_map: the map's inputs beside (x, y, phi, t)
            from pathrl.anymap.plan import map_policy

            policy = map_policy(lambda: load_backend_policy(rd, backend, threads), scenario, cfg, backend)
        else:
            policy = load_backend_policy(rd, backend, threads)
        return cls.from_env_config(cfg.env, scenario, policy, backend=backend, max_steps=max_steps)

    @classmethod
    def from_env_config(cls, env, scenario, policy, *, backend: str = "torch", max_steps: int | None = None):
        """The planner of ``policy`` on ``scenario`` with a config's ``env`` keys (the vehicle, the episode
        limit unless ``max_steps``, the initial heading)."""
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
        return dynamics.initial_headings(
            starts,
            sc.goal_tensor,
            sc.centers,
            sc.radii,
            smart=self.smart_heading,
            initial_heading=self.initial_heading,
            inflate=self.heading_inflate,
        )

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
        if self.backend in ONE_BY_ONE:
            return self.rollout_one_by_one(starts, headings0)
        n = starts.shape[0]
        p = starts.to(torch.float32)
        x, y = p[:, 0].clone(), p[:, 1].clone()
        phi = (self.initial_headings(starts) if headings0 is None else torch.as_tensor(headings0)).to(torch.float32)
        headings0 = phi.clone()
        codes = torch.zeros(n, dtype=torch.int64)
        steps = torch.zeros(n, dtype=torch.int64)
        paths = torch.empty(self.max_steps + 1, n, 2)
        paths[0] = p
        step, turn = self.step_length, self.max_turn
        inv_len2 = 1.0 / (step * step)
        outcomes = self._outcomes
        # only the paths still running are flown: ``rows`` are their indices, ``x``, ``y``, ``phi`` their state
        # (a row's arithmetic does not depend on the others', so each path is the one the env flies)
        rows = torch.arange(n)
        decisions = 0
        for k in range(self.max_steps):
            t = torch.full((rows.shape[0],), float(k))
            obs = torch.stack((x, y, phi, t), 1)
            action = self.policy(obs).reshape(-1)
            decisions += 1
            x, y, phi, dx, dy, _ = dynamics.step(x, y, phi, action, step, turn)  # the env's step and outcomes
            code = outcomes(x, y, dx, dy, inv_len2, t + 1)[0]
            paths[k + 1] = paths[k]  # an ended path stays at its end point (as in pathrl.feasible_set.fly)
            paths[k + 1, rows, 0] = x
            paths[k + 1, rows, 1] = y
            running = code == Outcome.RUNNING
            if not bool(running.all()):
                ended = rows[~running]
                codes[ended] = code[~running]
                steps[ended] = k + 1
                rows, x, y, phi = rows[running], x[running], y[running], phi[running]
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

    def pseudo_spectral(self, nodes: int = 121):
        """The :class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner` of this world and vehicle (built
        once per ``nodes``)."""
        if nodes not in self._ocp:
            from pathrl.baselines.pseudo_spectral import PseudoSpectralPlanner

            kw = dict(speed=self.speed, max_turn_deg=math.degrees(self.max_turn), dt=self.dt, nodes=int(nodes))
            self._ocp[nodes] = PseudoSpectralPlanner(self.scenario, **kw)
        return self._ocp[nodes]

    def refine(self, starts: Any, **kwargs):
        """Fly the policy from ``starts``, then refine each path with the minimum-time solve seeded by it
        (:func:`pathrl.plan.refine.refine_plan`: ``headings0``, ``seeds``, ``workers``, ``nodes``, ``key``)."""
        from pathrl.plan.refine import refine_plan

        return refine_plan(self, starts, **kwargs)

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


def plan(
    run,
    starts,
    *,
    max_steps: int | None = None,
    backend: str = "torch",
    headings0=None,
    key: str = "start",
    reference: bool = True,
    refine: str | None = None,
    workers: int = 1,
    scenario=None,
):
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
        refine: ``None`` (a :class:`Plan`) or ``"ocp"``: each flown path refined by the minimum-time solve
            it seeds, the initial heading fixed (a :class:`~pathrl.plan.refine.Refined`, :mod:`pathrl.plan.refine`).
        workers: with ``refine="ocp"``, processes solving in parallel.
        scenario: another map (a :class:`~pathrl.scenario.Scenario` or a name, ``"triple"``) for an any-map
            run, or with ``run=None`` for the shipped any-map policy (:meth:`Planner.from_run`).

    Returns:
        A :class:`Plan`, or with ``refine="ocp"`` a :class:`~pathrl.plan.refine.Refined` (its ``plan`` the flight).

    Raises:
        ConfigError: not a finished run, a bad start (naming ``key``), a bad ``max_steps``, ``backend`` or
            ``refine``.

    Examples:
        >>> p = plan("logs/runs/<run>", [[400, 400], [-300, 100]])            # doctest: +SKIP
        >>> p.outcomes, p.steps, p.ratio                                        # doctest: +SKIP
    """
    if refine not in (None, "ocp"):
        raise ConfigError(f"refine must be ocp or null, got {refine!r}")
    if run is None and scenario is None:
        raise ConfigError("plan: run=None plans with the shipped any-map policy and needs a scenario")
    planner = Planner.from_run(run, max_steps=max_steps, backend=backend, scenario=scenario)
    if refine == "ocp":
        return planner.refine(starts, headings0=headings0, key=key, workers=workers)
    return planner(starts, headings0=headings0, key=key, reference=reference)
