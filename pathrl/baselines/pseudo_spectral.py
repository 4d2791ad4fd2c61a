"""The paper's comparison method: minimum-time optimal control with CasADi + IPOPT (SPEC section 8).

The vehicle of SPEC section 1 in continuous time::

    x' = V cos(phi),  y' = V sin(phi),  phi' = u,   |u| <= max_turn / dt  (60 deg/s)

with constant speed ``V``, free final time ``T`` (minimised, so the path is the
shortest one the turn bound allows), keep-out constraints
``(x - cx)^2 + (y - cy)^2 >= r^2`` at every node, the start fixed, the initial
heading free (default) or given, and the path ending **at the destination point
itself** (not anywhere in the goal disc), so its length compares directly with
the tangent graph's (:mod:`pathrl.baselines.tangent_graph`), which is a lower
bound for it.

Transcription: trapezoidal collocation on ``nodes`` equally spaced nodes in
normalised time. The NLP (CasADi ``nlpsol`` with IPOPT, exact Hessian) is built
**once per planner**; a query only changes numbers: the start (and a given
initial heading) enter as fixed variable bounds (IPOPT removes fixed variables,
so they act as parameters), the zone radii as NLP parameters. Positions are
scaled by 1/100 and time by 1/10. IPOPT converges to the homotopy class of its
initial guess; the seed (``solve(..., seed=)``) is by default the tangent-graph
path (resampled at the nodes, headings from its direction, ``T = length / V``),
else the straight line to the destination (``seed="line"``) or a given path
(:class:`Seed`: e.g. a policy's flown path with its headings and time,
:func:`pathrl.plan.refine`), resampled at the nodes by arc length.

Between nodes the polyline is a chord, which could cut into a circle by up to
``s^2 / (8 r)`` (node spacing ``s``, ~0.2 units for 120 nodes over 1300 units
around r = 100). The keep-out radius is therefore inflated by that sagitta
(times 1.5, from the guess's spacing); a start (or destination) on or within
that margin of a circle, where the inflated radius cannot hold, instead gets
the constraint that its first chord does not point inwards. After the solve the
node polyline is checked densely (every segment with
:func:`pathrl.geometry.segment_hits_circle`, and points every ``check_step``
units; "inside" means closer than ``r (1 - 1e-6)``, the tangent graph's
tolerance): a path that enters a zone is reported as ``success=False`` (one
retry with a 4x margin is made first). The reported ``length`` is ``V * T``.

Measured (benchmarks/baselines_timing.py, 2-core CPU): ~10-20 ms a solve once
built, lengths within 0.03% of the tangent graph with the heading free. With a
given initial heading IPOPT sometimes reports a (local) infeasibility, e.g.
when the start is close to a zone and heads into it; such a result has
``success=False``. :meth:`PseudoSpectralPlanner.turn_seeds` gives seeds that
turn away first (``refine=ocp`` solves them where its seeds fail); where both
full-rate turns enter a zone the fixed-heading problem has no solution (the
discrete vehicle, which turns up to 15 deg before its first step, can still
clear it: ``solve(heading_tol=)`` frees the heading within a bound).

Examples:
    >>> from pathrl.scenario import Scenario
    >>> sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
    >>> planner = PseudoSpectralPlanner(sc)
    >>> res = planner.solve((400.0, 400.0))
    >>> # the shortest path around the zone, a lower bound: tangents sqrt(565.69^2 - 240^2) = 512.250 and
    >>> # sqrt(447.21^2 - 240^2) = 377.359, an arc of 240 x 0.68287 = 163.888 between them: 1053.497
    >>> res.success, bool(1053.497 <= res.length < 1.0003 * 1053.497)  # within 0.03 %
    (True, True)
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from pathrl.baselines.tangent_graph import REL_TOL, TangentGraph
from pathrl.errors import ConfigError
from pathrl.geometry import segment_hits_circle
from pathrl.scenario import Scenario

__all__ = ["PlannerResult", "PseudoSpectralPlanner", "Seed", "SEEDS", "TURN_SECONDS"]

POS_SCALE = 100.0  # units per scaled unit
TIME_SCALE = 10.0  # seconds per scaled unit
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
SEEDS = ("tangent", "line")  # the seeds solve() makes itself; a Seed is a given path
TURN_SECONDS = (1.0, 2.0, 3.0, 4.0)  # turn_seeds(): how long each full-rate first turn lasts


@dataclass
class Seed:
    """A given initial guess: a path from the start to the destination, resampled at the nodes by arc length.

    Args:
        points: ``[M, 2]`` positions, the first the start; the last is replaced by the destination when it is
            not already there (a flown path ends inside the goal disc: the straight rest is appended).
        headings: ``[M]`` heading at each point, rad (default: from the path's direction); unwrapped here.
        final_time: the seed's ``T``, seconds (default: its length / ``V``, the appended rest included).
        name: a label for the result (``"policy"``).
    """

    points: np.ndarray
    headings: np.ndarray | None = None
    final_time: float | None = None
    name: str = "path"


@dataclass
class PlannerResult:
    """One pseudo-spectral solve.

    Args:
        success: IPOPT converged, the path ends at the destination and never enters a zone
            (dense check).
        path: ``[K, 2]`` positions at the collocation nodes, start to destination.
        headings: ``[K]`` heading at each node, rad, wrapped to ``(-pi, pi]``.
        controls: ``[K]`` heading rate ``u`` at each node, rad/s.
        final_time: ``T``, seconds.
        length: ``V * T``, units (the flown distance; the node polyline is a hair shorter).
        path_length: length of the node polyline ``path``, units.
        solve_time_s: wall time of the whole query (guess, IPOPT, checks), seconds.
        ipopt_time_s: wall time of the IPOPT call alone, seconds.
        status: IPOPT's return status (``Solve_Succeeded``, ...), or why no solve ran.
        iterations: IPOPT iterations.
        guess_length: the tangent-graph length (the lower bound; the default seed's length).
        enters_zone: the dense check found the path inside a zone.
        resim_error: distance from the destination of the end point of a fine
            re-simulation of the controls from the start (a discretisation check), units.
        margin: radius inflation used in the keep-out constraints, units.
        seed: the initial guess: ``tangent``, ``line`` or the given :class:`Seed`'s name.
    """

    success: bool
    path: np.ndarray
    headings: np.ndarray
    controls: np.ndarray
    final_time: float
    length: float
    path_length: float
    solve_time_s: float
    ipopt_time_s: float
    status: str
    iterations: int = 0
    guess_length: float = math.nan
    enters_zone: bool = False
    resim_error: float = math.nan
    margin: float = 0.0
    seed: str = "tangent"


class PseudoSpectralPlanner:
    """Minimum-time paths around the zones of one scenario, the NLP built once.

    Args:
        scenario: the world (zones, destination, world box).
        speed: ``V``, units per second.
        max_turn_deg: the turn bound per step, degrees; with ``dt`` the rate bound is
            ``max_turn_deg / dt`` degrees per second.
        dt: seconds per env step (only used for the rate bound).
        nodes: number of collocation nodes (intervals = nodes - 1).
        check_step: spacing of the dense zone check along the path, units.
        max_iter: IPOPT's iteration limit.
        control_weight: weight of a tiny ``h * sum(u^2)`` term added to the scaled final
            time; it removes the trapezoidal rule's zig-zag null space of ``u`` and
            changes ``T`` by far less than 0.1%.

    Examples:
        >>> from pathrl.scenario import Scenario
        >>> sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
        >>> p = PseudoSpectralPlanner(sc, nodes=81)
        >>> round(p.solve((-600.0, -400.0)).length, 3)  # line of sight
        400.0
    """

    def __init__(
        self,
        scenario: Scenario,
        speed: float = 40.0,
        max_turn_deg: float = 15.0,
        dt: float = 0.25,
        nodes: int = 121,
        check_step: float = 1.0,
        max_iter: int = 500,
        control_weight: float = 1e-4,
    ) -> None:
        if not (speed > 0 and dt > 0 and max_turn_deg > 0):
            raise ConfigError(f"speed, dt and max_turn_deg must be > 0, got {speed}, {dt}, {max_turn_deg}")
        if int(nodes) < 3:
            raise ConfigError(f"nodes must be >= 3, got {nodes}")
        self.scenario = scenario
        self.speed = float(speed)
        self.max_rate = math.radians(float(max_turn_deg)) / float(dt)  # rad/s
        self.nodes = int(nodes)
        self.check_step = float(check_step)
        self.max_iter = int(max_iter)
        self.control_weight = float(control_weight)
        self.graph = TangentGraph(scenario)
        self.builds = 0
        self._solver = None
        self._build()

    # ----------------------------------------------------------------- the NLP, once
    def _build(self) -> None:
        import casadi as ca

        n = self.nodes
        z = len(self.scenario.zones)
        h = 1.0 / (n - 1)
        v = self.speed * TIME_SCALE / POS_SCALE  # scaled speed
        X, Y, PHI, U = (ca.SX.sym(name, n) for name in ("x", "y", "phi", "u"))
        T = ca.SX.sym("T")  # scaled final time
        rho = ca.SX.sym("rho", z)  # scaled keep-out radii (zone radius + margin)
        w_start = ca.SX.sym("w_start", z)  # 1 where the start lies (nearly) on circle k, else 0
        w_goal = ca.SX.sym("w_goal", z)  # the same for the destination
        w = ca.vertcat(X, Y, PHI, U, T)
        c, s = ca.cos(PHI), ca.sin(PHI)
        ht = 0.5 * h * T
        g = [
            X[1:] - X[:-1] - ht * v * (c[1:] + c[:-1]),
            Y[1:] - Y[:-1] - ht * v * (s[1:] + s[:-1]),
            PHI[1:] - PHI[:-1] - ht * TIME_SCALE * (U[1:] + U[:-1]),
        ]
        # keep-out at every free node (the start and the destination are fixed and validated,
        # and may lie on a circle, where an inflated radius could not hold)
        for k, (cx, cy, _) in enumerate(self.scenario.zones):
            g.append((X[1:-1] - cx / POS_SCALE) ** 2 + (Y[1:-1] - cy / POS_SCALE) ** 2 - rho[k] ** 2)
        # an end point on (or within the margin of) a circle: its chord must not point inwards,
        # (P_1 - P_0) . (P_0 - C) >= 0, so it never dips inside; switched off (constant 1 >= 0)
        # by its weight elsewhere
        for k, (cx, cy, _) in enumerate(self.scenario.zones):
            cx, cy = cx / POS_SCALE, cy / POS_SCALE
            out0 = (X[1] - X[0]) * (X[0] - cx) + (Y[1] - Y[0]) * (Y[0] - cy)
            out1 = (X[-2] - X[-1]) * (X[-1] - cx) + (Y[-2] - Y[-1]) * (Y[-1] - cy)
            g.append(w_start[k] * out0 + (1 - w_start[k]))
            g.append(w_goal[k] * out1 + (1 - w_goal[k]))
        f = T + self.control_weight * h * ca.sumsqr(U)
        nlp = {"x": w, "f": f, "g": ca.vertcat(*g), "p": ca.vertcat(rho, w_start, w_goal)}
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.max_iter,
        }
        self._solver = ca.nlpsol("pseudo_spectral", "ipopt", nlp, opts)
        self._ng_dyn = 3 * (n - 1)
        self._ng = self._ng_dyn + z * (n - 2) + 2 * z
        self.builds += 1

    # ----------------------------------------------------------------- helpers
    def _seed_guess(self, seed: Seed) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """A given path resampled at the nodes by arc length: positions, unwrapped headings, rates, ``T``, length."""
        n = self.nodes
        pts = np.asarray(seed.points, dtype=np.float64).reshape(-1, 2)
        heads = None if seed.headings is None else np.unwrap(np.asarray(seed.headings, dtype=np.float64).reshape(-1))
        goal = np.asarray(self.scenario.goal, dtype=np.float64)
        rest = float(np.hypot(*(goal - pts[-1])))
        if rest > 1e-9:  # the straight rest to the destination point
            pts = np.vstack((pts, goal))
            if heads is not None:
                last = math.atan2(goal[1] - pts[-2, 1], goal[0] - pts[-2, 0])
                heads = np.append(heads, heads[-1] + math.remainder(last - heads[-1], 2 * math.pi))
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=-1)
        keep = np.concatenate(([True], seg > 1e-9))
        pts = pts[keep]
        heads = None if heads is None else heads[keep]
        cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=-1))))
        length = float(cum[-1])
        if length <= 0.0:
            pos = np.repeat(pts[:1], n, axis=0)
            phi = np.zeros(n) if heads is None else np.full(n, heads[0])
        else:
            s = np.linspace(0.0, length, n)
            pos = np.stack((np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])), -1)
            if heads is None:
                d = np.gradient(pos, axis=0)
                phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            else:
                phi = np.interp(s, cum, heads)
        t_final = seed.final_time if seed.final_time is not None else length / self.speed
        if seed.final_time is not None and rest > 1e-9:
            t_final += rest / self.speed
        t_final = max(float(t_final), 1e-6)
        rate = np.clip(np.gradient(phi) / (t_final / (n - 1)), -self.max_rate, self.max_rate)
        return pos, phi, rate, t_final, length

    def _guess(self, waypoints: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Tangent-graph path resampled at the nodes: positions, unwrapped headings, rates, ``T``."""
        n = self.nodes
        seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=-1)
        keep = np.concatenate(([True], seg > 1e-9))
        wp = waypoints[keep]
        cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=-1))))
        if cum[-1] <= 0.0:
            pos = np.repeat(wp[:1], n, axis=0)
        else:
            s = np.linspace(0.0, cum[-1], n)
            pos = np.stack((np.interp(s, cum, wp[:, 0]), np.interp(s, cum, wp[:, 1])), -1)
        d = np.gradient(pos, axis=0)
        phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        t_final = max(length, 1e-6) / self.speed
        rate = np.clip(np.gradient(phi) / (t_final / (n - 1)), -self.max_rate, self.max_rate)
        return pos, phi, rate, t_final

    def _enters_zone(self, path: np.ndarray) -> bool:
        """Dense check of the node polyline: any segment or fine sample inside a zone.

        Inside means closer than ``r (1 - REL_TOL)`` to a centre, the tangent graph's
        tolerance (a start exactly on a circle is not "inside" through rounding).
        """
        if not self.scenario.zones:
            return False
        cen = np.asarray([zz[:2] for zz in self.scenario.zones], dtype=np.float64)
        rad = np.asarray([zz[2] for zz in self.scenario.zones], dtype=np.float64) * (1.0 - REL_TOL)
        a = torch.as_tensor(path[:-1], dtype=torch.float64)
        b = torch.as_tensor(path[1:], dtype=torch.float64)
        if bool(segment_hits_circle(a, b, torch.as_tensor(cen), torch.as_tensor(rad)).any()):
            return True
        seg = np.linalg.norm(np.diff(path, axis=0), axis=-1)
        sub = max(1, int(math.ceil(seg.max() / self.check_step))) if seg.size else 1
        frac = np.linspace(0.0, 1.0, sub + 1)[:, None, None]
        pts = (path[:-1][None] * (1 - frac) + path[1:][None] * frac).reshape(-1, 2)
        dist = np.linalg.norm(pts[:, None, :] - cen[None], axis=-1)
        return bool((dist < rad).any())

    def _resimulate(
        self, start: np.ndarray, phi: np.ndarray, u: np.ndarray, t_final: float, sub: int = 20
    ) -> np.ndarray:
        """End point of the unicycle flown with the node controls (linear between nodes), fine midpoint steps."""
        n = self.nodes
        hk = t_final / (n - 1)
        p = start.astype(np.float64).copy()
        tau = (np.arange(sub) + 0.5) / sub  # midpoints inside an interval
        for k in range(n - 1):
            # heading from integrating the linear rate: phi_k + hk (u_k tau + (u_{k+1} - u_k) tau^2 / 2)
            ph = phi[k] + hk * (u[k] * tau + 0.5 * (u[k + 1] - u[k]) * tau * tau)
            p += (self.speed * hk / sub) * np.array((np.cos(ph).sum(), np.sin(ph).sum()))
        return p

    def turn_seeds(
        self, start: Sequence[float], heading0: float, seconds: Sequence[float] = TURN_SECONDS
    ) -> list[Seed]:
        """Seeds that first turn at the full rate, to the left and to the right, for each of ``seconds``, from
        ``start`` at ``heading0``, then follow the tangent-graph path from the arc's end (a search over the
        first turn, for a start heading into a zone that the other seeds fail from). An arc that ends inside a
        zone or outside the world gives no seed. Named ``turn``."""
        s = np.asarray(start, dtype=np.float64).reshape(2)
        (wx0, wx1), (wy0, wy1) = self.scenario.world
        radius = self.speed / self.max_rate
        out = []
        for side in (1.0, -1.0):
            for sec in seconds:
                ph = heading0 + side * self.max_rate * np.linspace(0.0, float(sec), 41)
                arc = s + side * radius * np.stack(
                    (np.sin(ph) - math.sin(heading0), math.cos(heading0) - np.cos(ph)), -1
                )
                end = arc[-1]
                if not (wx0 <= end[0] <= wx1 and wy0 <= end[1] <= wy1):
                    continue
                d = np.linalg.norm(end - self.graph.centers, axis=-1) if self.graph.radii.size else np.zeros(0)
                if (d < self.graph.radii).any():
                    continue
                rest = self.graph.query(end)
                if not rest.feasible:
                    continue
                out.append(Seed(points=np.vstack((arc, rest.waypoints[1:])), name="turn"))
        return out

    # ----------------------------------------------------------------- the query
    def solve(
        self,
        start: Sequence[float],
        heading0: float | None = None,
        seed: str | Seed = "tangent",
        heading_tol: float = 0.0,
    ) -> PlannerResult:
        """Minimum-time path from ``start`` to the destination.

        Args:
            start: ``(x, y)`` outside every zone.
            heading0: initial heading (rad); ``None`` (default) leaves it free.
            seed: the initial guess: ``"tangent"`` (the tangent-graph path), ``"line"`` (the straight line to
                the destination) or a :class:`Seed` (a given path, its first point ``start``).
            heading_tol: with ``heading0``, the initial heading may lie within ``+/- heading_tol`` rad of it
                (0, the default: fixed).

        Returns:
            A :class:`PlannerResult`.

        Raises:
            ConfigError: the start lies inside a zone or outside the world box.
        """
        t0 = time.perf_counter()
        s = self.graph.check_start(start)
        (wx0, wx1), (wy0, wy1) = self.scenario.world
        if not (wx0 <= s[0] <= wx1 and wy0 <= s[1] <= wy1):
            raise ConfigError(f"start {[float(s[0]), float(s[1])]} lies outside scenario.world {self.scenario.world}")
        ref = self.graph.query(s)
        n = self.nodes
        empty = np.zeros((0,))
        if not ref.feasible:
            return PlannerResult(
                False,
                s[None, :],
                empty,
                empty,
                math.nan,
                math.inf,
                math.inf,
                time.perf_counter() - t0,
                0.0,
                "no_path_in_tangent_graph",
                guess_length=math.inf,
                seed=seed.name if isinstance(seed, Seed) else str(seed),
            )
        if isinstance(seed, Seed):
            pos, phi, rate, t_guess, _ = self._seed_guess(seed)
            pos[0] = s  # the start, exactly
        elif seed == "tangent":
            pos, phi, rate, t_guess = self._guess(ref.waypoints, ref.length)
        elif seed == "line":
            line = np.stack((s, self.graph.goal))
            pos, phi, rate, t_guess = self._guess(line, float(np.linalg.norm(line[1] - line[0])))
        else:
            raise ConfigError(f"seed must be one of {', '.join(SEEDS)} or a Seed, got {seed!r}")
        if heading0 is not None:
            h0 = float(heading0)
            h0 += 2 * math.pi * round((phi[0] - h0) / (2 * math.pi))  # the branch nearest the guess
            phi = phi + (h0 - phi[0]) * np.exp(-np.arange(n) / 5.0)  # bend the guess's first nodes
        x0 = np.concatenate((pos[:, 0] / POS_SCALE, pos[:, 1] / POS_SCALE, phi, rate, [t_guess / TIME_SCALE]))

        inf = np.inf
        lbx = np.concatenate((np.full(n, wx0), np.full(n, wy0))) / POS_SCALE
        ubx = np.concatenate((np.full(n, wx1), np.full(n, wy1))) / POS_SCALE
        lbx = np.concatenate((lbx, np.full(n, -inf), np.full(n, -self.max_rate), [1e-4]))
        ubx = np.concatenate((ubx, np.full(n, inf), np.full(n, self.max_rate), [inf]))
        gx, gy = self.scenario.goal
        for idx, val in ((0, s[0]), (n, s[1]), (n - 1, gx), (2 * n - 1, gy)):  # start and destination fixed
            lbx[idx] = ubx[idx] = val / POS_SCALE
        if heading0 is not None:
            lbx[2 * n], ubx[2 * n] = phi[0] - heading_tol, phi[0] + heading_tol
        lbg = np.zeros(self._ng)
        ubg = np.concatenate((np.zeros(self._ng_dyn), np.full(self._ng - self._ng_dyn, inf)))

        spacing = ref.length / (n - 1)  # the same NLP whatever the seed
        radii = self.graph.radii
        margin = float(1.5 * spacing**2 / (8.0 * radii.min())) + 1e-6 * float(radii.max()) if radii.size else 0.0
        ipopt_time = 0.0
        iterations = 0
        for _attempt in range(2):
            rho = (radii + margin) / POS_SCALE
            d_start = np.linalg.norm(s - self.graph.centers, axis=-1)
            d_goal = np.linalg.norm(self.graph.goal - self.graph.centers, axis=-1)
            near_start = (d_start < radii + 2.0 * margin).astype(np.float64)
            near_goal = (d_goal < radii + 2.0 * margin).astype(np.float64)
            par = np.concatenate((rho, near_start, near_goal))
            t1 = time.perf_counter()
            sol = self._solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=par)
            ipopt_time += time.perf_counter() - t1
            stats = self._solver.stats()
            iterations += int(stats.get("iter_count", 0))
            status = str(stats.get("return_status", "unknown"))
            w = np.asarray(sol["x"]).reshape(-1)
            path = np.stack((w[:n], w[n : 2 * n]), -1) * POS_SCALE
            enters = self._enters_zone(path)
            if not enters or status not in SUCCESS_STATUSES:
                break
            margin *= 4.0  # the chords still clip a circle: inflate more and solve again
            x0 = w
        heads, u = w[2 * n : 3 * n], w[3 * n : 4 * n]
        t_final = float(w[-1]) * TIME_SCALE
        end = self._resimulate(s, heads, u, t_final)
        goal_err = float(np.hypot(path[-1, 0] - gx, path[-1, 1] - gy))
        success = status in SUCCESS_STATUSES and not enters and goal_err < 1e-3
        wrapped = np.remainder(heads + math.pi, 2 * math.pi) - math.pi
        wrapped = np.where(wrapped == -math.pi, math.pi, wrapped)
        return PlannerResult(
            success=bool(success),
            path=path,
            headings=wrapped,
            controls=u,
            final_time=t_final,
            length=self.speed * t_final,
            path_length=float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum()),
            solve_time_s=time.perf_counter() - t0,
            ipopt_time_s=ipopt_time,
            status=status,
            iterations=iterations,
            guess_length=ref.length,
            enters_zone=bool(enters),
            resim_error=float(np.hypot(end[0] - gx, end[1] - gy)),
            margin=margin,
            seed=seed.name if isinstance(seed, Seed) else seed,
        )
