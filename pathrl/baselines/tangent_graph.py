"""The exact shortest path around circular no-go zones (SPEC section 8).

Ignoring the vehicle's turn bound, the shortest path from a start to the
destination that never enters an (open) circular zone is made of straight
tangent segments and arcs along the circles. :class:`TangentGraph` builds the
tangent (visibility) graph of a scenario once:

* circle -> circle bitangents (external and internal), circle -> destination tangents;
* arcs along each circle between consecutive tangent points on it;
* a segment that crosses a zone, or an arc that runs inside another (overlapping)
  zone, is dropped;

and runs Dijkstra from the destination over it, so that each tangent point
knows its distance to the destination and its path there. A query then only
adds the start's own tangent lines (start -> circle tangents and the direct
line of sight to the destination) and splices them into the precomputed rings.
This path is the lower bound for every method's path length (DDPG, the
pseudo-spectral planner): with the minimum turn radius (38.2 units) below every
zone radius, the turn bound only matters near the start when the initial
heading is fixed.

Lengths are to the destination point itself. The env counts a success as soon
as a step comes within ``goal_radius`` of the destination: the shortest path to
that goal disc is ``length - goal_radius`` (exact when the disc touches no
zone, which holds for the shipped scenarios), given as
:attr:`ShortestPath.length_to_goal_disc`.

Numeric tolerance: a segment or arc is free when it stays at least
``r * (1 - 1e-6)`` from each zone centre (a tangent segment touches its circle
exactly; rounding must not drop it). A start within that tolerance of a circle
counts as lying on it; a start deeper inside is an error.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pathrl.errors import ConfigError
from pathrl.scenario import Scenario

__all__ = ["ShortestPath", "TangentGraph", "shortest_path"]

TWO_PI = 2.0 * math.pi
#: Relative tolerance on radii for "touches" versus "enters" a zone.
REL_TOL = 1e-6
#: Longest piece (in units) of the polygon that stands in for an arc in ``waypoints``.
ARC_STEP = 5.0
#: Largest angle (rad) of one piece of that polygon.
ARC_MAX_ANGLE = math.radians(2.0)


@dataclass(frozen=True)
class ShortestPath:
    """The shortest path from one start to the destination (tangent segments and arcs).

    Args:
        length: exact length of the path to the destination point, units (``inf`` when
            no path exists, e.g. a start walled in by overlapping zones).
        waypoints: ``[K, 2]`` polyline from the start to the destination. Each arc is
            replaced by a fine polygon circumscribed about its circle (pieces of at most
            ``ARC_STEP`` units / 2 degrees whose sides touch the circle), so the polyline
            follows the circle and never enters it; its length exceeds ``length`` by a
            hair (``r (tan h - h)`` per piece, ~1e-5 relative).
        feasible: a path exists.
        goal_radius: the scenario's goal neighbourhood radius.

    Examples:
        >>> sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
        >>> round(shortest_path((-600.0, -400.0), sc).length, 6)  # line of sight
        400.0
    """

    length: float
    waypoints: np.ndarray
    feasible: bool
    goal_radius: float = 0.0

    @property
    def length_to_goal_disc(self) -> float:
        """Length to the first point within ``goal_radius`` of the destination (the env's success)."""
        return max(self.length - self.goal_radius, 0.0)


# --------------------------------------------------------------------------- geometry (numpy, float64)
def _segments_free(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """``[M]`` bool: segment ``a[m] -> b[m]`` stays out of every open zone (with :data:`REL_TOL`)."""
    if centers.shape[0] == 0:
        return np.ones(a.shape[0], dtype=bool)
    ab = b - a  # [M, 2]
    ac = centers[None, :, :] - a[:, None, :]  # [M, Z, 2]
    len2 = np.maximum((ab * ab).sum(-1), 1e-300)[:, None]  # [M, 1]
    u = np.clip((ac * ab[:, None, :]).sum(-1) / len2, 0.0, 1.0)  # [M, Z]
    diff = ac - u[..., None] * ab[:, None, :]
    dist2 = (diff * diff).sum(-1)
    lim = radii * (1.0 - REL_TOL)
    return (dist2 >= lim * lim).all(-1)


def _tangents_from_point(p: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """The two tangent points on circle ``(c, r)`` seen from ``p`` (paper eq. generalTangetPoints), ``[2, 2]``.

    A point on the circle (within tolerance) returns its projection onto the circle twice.
    """
    rel = p - c
    d2 = float(rel @ rel)
    if d2 <= (r * (1.0 + REL_TOL)) ** 2:
        q = c + rel * (r / math.sqrt(d2))
        return np.stack((q, q))
    perp = np.array((-rel[1], rel[0]))
    base = c + (r * r / d2) * rel
    off = (r / d2) * math.sqrt(d2 - r * r) * perp
    return np.stack((base + off, base - off))


def _bitangents(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Tangent segments common to two circles: ``[(p_on_1, p_on_2), ...]`` (0, 2 or 4 of them)."""
    dvec = c2 - c1
    d = math.hypot(dvec[0], dvec[1])
    if d <= 0.0:
        return []
    v = dvec / d
    w = np.array((-v[1], v[0]))
    out = []
    # r2s = +r2: external tangents; r2s = -r2: internal (crossing) tangents
    for r2s in (r2, -r2):
        cos = (r1 - r2s) / d
        if abs(cos) >= 1.0:  # one circle inside the other (external) or overlapping (internal)
            continue
        sin = math.sqrt(1.0 - cos * cos)
        for s in (1.0, -1.0):
            n = v * cos + w * (s * sin)
            out.append((c1 + r1 * n, c2 + r2s * n))
    return out


def _arc_polygon(c: np.ndarray, r: float, theta0: float, delta: float) -> np.ndarray:
    """Polygon circumscribed about the arc from ``theta0`` by signed ``delta`` (rad, CCW positive).

    Returns ``[k + 1, 2]``: ``k`` outer vertices (radius ``r / cos h``) then the arc's end point
    on the circle; the start point (on the circle) is not repeated. Every side touches the circle.
    """
    total = abs(delta)
    end = c + r * np.array((math.cos(theta0 + delta), math.sin(theta0 + delta)))
    if total * r < 1e-9:
        return end[None, :]
    step = min(ARC_MAX_ANGLE, ARC_STEP / r)
    k = max(1, math.ceil(total / step))
    h = total / (2 * k)
    sign = 1.0 if delta >= 0 else -1.0
    ang = theta0 + sign * h * (2 * np.arange(k) + 1)
    rr = r / math.cos(h)
    verts = c + rr * np.stack((np.cos(ang), np.sin(ang)), -1)
    return np.vstack((verts, end[None, :]))


# --------------------------------------------------------------------------- the graph
class TangentGraph:
    """The tangent graph of one scenario, built once; :meth:`query` gives the shortest path from a start.

    Everything that depends only on the scenario (bitangents between circles,
    tangents from the destination, arcs, Dijkstra from the destination) is
    precomputed here; a query costs about 2 x (number of zones) tangent lines.

    Args:
        scenario: the zones and the destination (``goal``, ``goal_radius``).

    Examples:
        >>> sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(0.0, -400.0))
        >>> g = TangentGraph(sc)
        >>> # two tangents of sqrt(400^2 - 240^2) = 320 and an arc of 240 (pi - 2 acos 0.6)
        >>> round(g.query((0.0, 400.0)).length, 3)
        948.881
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        zones = np.asarray([z for z in scenario.zones], dtype=np.float64).reshape(-1, 3)
        self.centers = zones[:, :2].copy()
        self.radii = zones[:, 2].copy()
        self.goal = np.asarray(scenario.goal, dtype=np.float64)
        self.goal_radius = float(scenario.goal_radius)
        z = self.radii.shape[0]

        # nodes: (point, circle index or -1); node 0 is the destination
        pts: list[np.ndarray] = [self.goal]
        circ: list[int] = [-1]
        for i in range(z):  # destination on a circle: it is a point of that ring
            dg = math.hypot(*(self.goal - self.centers[i]))
            if abs(dg - self.radii[i]) <= REL_TOL * self.radii[i]:
                circ[0] = i
        edges: list[tuple[int, int, float]] = []  # straight edges (a, b, length)

        def add_segments(pairs: list[tuple[np.ndarray, int, np.ndarray, int]], fixed_a: int | None = None) -> None:
            if not pairs:
                return
            a = np.stack([p[0] for p in pairs])
            b = np.stack([p[2] for p in pairs])
            free = _segments_free(a, b, self.centers, self.radii)
            for (pa, ca, pb, cb), ok in zip(pairs, free):
                if not ok:
                    continue
                if fixed_a is None:
                    ia = len(pts)
                    pts.append(pa)
                    circ.append(ca)
                else:
                    ia = fixed_a
                ib = len(pts)
                pts.append(pb)
                circ.append(cb)
                edges.append((ia, ib, float(np.linalg.norm(pb - pa))))

        # destination -> circle tangents
        tang = []
        for i in range(z):
            if circ[0] == i:
                continue
            for t in _tangents_from_point(self.goal, self.centers[i], self.radii[i]):
                tang.append((self.goal, -1, t, i))
        add_segments(tang, fixed_a=0)
        # circle -> circle bitangents
        bit = []
        for i in range(z):
            for j in range(i + 1, z):
                for p1, p2 in _bitangents(self.centers[i], self.radii[i], self.centers[j], self.radii[j]):
                    bit.append((p1, i, p2, j))
        add_segments(bit)

        self.points = np.stack(pts)
        self.node_circle = np.asarray(circ, dtype=np.int64)
        n = len(pts)
        adj: list[list[tuple[int, float, int, float]]] = [[] for _ in range(n)]  # (nbr, cost, kind, delta)
        for a, b, ln in edges:
            adj[a].append((b, ln, 0, 0.0))
            adj[b].append((a, ln, 0, 0.0))

        # parts of each circle that lie inside another zone: (centre angle, half width)
        self._blocked: list[list[tuple[float, float]]] = [[] for _ in range(z)]
        for i in range(z):
            for j in range(z):
                if i == j:
                    continue
                dvec = self.centers[j] - self.centers[i]
                d = math.hypot(*dvec)
                ri, rj = self.radii[i], self.radii[j]
                if d >= ri + rj:  # apart or touching: no overlap
                    continue
                if d + rj <= ri:  # zone j inside circle i: the ring never meets it
                    continue
                if d + ri <= rj:  # circle i inside zone j: the whole ring is blocked
                    self._blocked[i].append((0.0, math.pi + 1.0))
                    continue
                cosw = (d * d + ri * ri - rj * rj) / (2 * d * ri)
                self._blocked[i].append((math.atan2(dvec[1], dvec[0]), math.acos(max(-1.0, min(1.0, cosw)))))

        # rings: the nodes on each circle sorted by angle, arcs between neighbours
        self._ring_nodes: list[np.ndarray] = []
        self._ring_angles: list[np.ndarray] = []
        for i in range(z):
            idx = np.nonzero(self.node_circle == i)[0]
            rel = self.points[idx] - self.centers[i]
            ang = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), TWO_PI)
            order = np.argsort(ang, kind="stable")
            idx, ang = idx[order], ang[order]
            self._ring_nodes.append(idx)
            self._ring_angles.append(ang)
            m = idx.shape[0]
            if m < 2:
                continue
            for k in range(m):
                a, b = int(idx[k]), int(idx[(k + 1) % m])
                delta = (ang[(k + 1) % m] - ang[k]) % TWO_PI  # CCW from a to b
                if self._arc_free(i, float(ang[k]), delta):
                    ln = self.radii[i] * delta
                    adj[a].append((b, ln, 1, delta))
                    adj[b].append((a, ln, 1, -delta))
        self._adj = adj

        # Dijkstra from the destination (the graph is undirected)
        dist = np.full(n, math.inf)
        nxt = np.full(n, -1, dtype=np.int64)
        nxt_kind = np.zeros(n, dtype=np.int64)
        nxt_delta = np.zeros(n)
        dist[0] = 0.0
        heap = [(0.0, 0)]
        while heap:
            dcur, u = heapq.heappop(heap)
            if dcur > dist[u]:
                continue
            for v, ln, kind, delta in adj[u]:
                nd = dcur + ln
                if nd < dist[v] - 1e-12:
                    dist[v] = nd
                    nxt[v] = u
                    nxt_kind[v] = kind
                    nxt_delta[v] = -delta  # adj[u] holds u -> v; travel is v -> u
                    heapq.heappush(heap, (nd, v))
        self.dist_to_goal = dist
        self._next = nxt
        self._next_kind = nxt_kind
        self._next_delta = nxt_delta
        self._polylines: list[np.ndarray | None] = [None] * n
        for v in range(n):
            self._polylines[v] = self._build_polyline(v)

    # ----------------------------------------------------------------- helpers
    def _arc_free(self, i: int, theta0: float, delta: float) -> bool:
        """The arc on circle ``i`` from ``theta0`` by signed ``delta`` stays out of the other zones."""
        if not self._blocked[i]:
            return True
        if delta < 0:
            theta0, delta = theta0 + delta, -delta
        for cen, half in self._blocked[i]:
            half -= REL_TOL
            if half <= 0:
                continue
            if half >= math.pi:
                return False
            s = (cen - half - theta0) % TWO_PI  # start of the blocked interval, in arc coordinates
            if s < delta or s + 2 * half > TWO_PI:
                return False
        return True

    def _build_polyline(self, v: int) -> np.ndarray | None:
        """Waypoints from node ``v`` (included) to the destination, or None when unreachable."""
        if not math.isfinite(self.dist_to_goal[v]):
            return None
        parts = [self.points[v][None, :]]
        u = v
        while u != 0:
            w = int(self._next[u])
            if self._next_kind[u] == 1:  # an arc along the circle of u (and w)
                i = int(self.node_circle[u])
                rel = self.points[u] - self.centers[i]
                th = math.atan2(rel[1], rel[0])
                parts.append(_arc_polygon(self.centers[i], self.radii[i], th, float(self._next_delta[u])))
            else:
                parts.append(self.points[w][None, :])
            u = w
        return np.vstack(parts)

    def check_start(self, start: Sequence[float]) -> np.ndarray:
        """The start as a float64 ``[2]`` array; :class:`ConfigError` when it lies inside a zone."""
        s = np.asarray(start, dtype=np.float64).reshape(-1)
        if s.shape != (2,) or not np.all(np.isfinite(s)):
            raise ConfigError(f"start must be a finite pair [x, y], got {start!r}")
        for i in range(self.radii.shape[0]):
            d = math.hypot(s[0] - self.centers[i, 0], s[1] - self.centers[i, 1])
            if d < self.radii[i] * (1.0 - REL_TOL):
                cx, cy = self.centers[i]
                raise ConfigError(
                    f"start {[float(s[0]), float(s[1])]} lies inside no-go zone {i} "
                    f"(center [{cx:g}, {cy:g}], radius {self.radii[i]:g})"
                )
        return s

    # ----------------------------------------------------------------- query
    def query(self, start: Sequence[float]) -> ShortestPath:
        """The shortest path from ``start`` to the destination.

        Args:
            start: ``(x, y)``, outside every zone (on a circle is allowed).

        Returns:
            A :class:`ShortestPath`; ``feasible=False`` and ``length=inf`` when no path exists.

        Raises:
            ConfigError: the start lies inside a zone.
        """
        s = self.check_start(start)
        g = self.goal
        best = math.inf
        best_plan = None  # (tangent point, circle, arc delta, node) or None for the direct line
        gap = g - s
        dgs = math.hypot(gap[0], gap[1])
        if _segments_free(s[None, :], g[None, :], self.centers, self.radii)[0]:
            best = dgs
        z = self.radii.shape[0]
        if z and best > 0.0:
            tps = np.concatenate([_tangents_from_point(s, self.centers[i], self.radii[i]) for i in range(z)])
            free = _segments_free(np.broadcast_to(s, tps.shape), tps, self.centers, self.radii)
            seg_len = np.linalg.norm(tps - s, axis=-1)
            for k in np.nonzero(free)[0]:
                i = int(k // 2)
                if seg_len[k] >= best:
                    continue
                nodes, angs = self._ring_nodes[i], self._ring_angles[i]
                if nodes.shape[0] == 0:
                    continue
                rel = tps[k] - self.centers[i]
                th = math.atan2(rel[1], rel[0]) % TWO_PI
                j = int(np.searchsorted(angs, th))
                m = nodes.shape[0]
                for nb in ((j % m), ((j - 1) % m)):  # CCW neighbour, then CW neighbour
                    node = int(nodes[nb])
                    if nb == j % m:
                        delta = (angs[nb] - th) % TWO_PI
                    else:
                        delta = -((th - angs[nb]) % TWO_PI)
                    cost = seg_len[k] + self.radii[i] * abs(delta) + self.dist_to_goal[node]
                    if cost < best and self._arc_free(i, th, delta):
                        best = cost
                        best_plan = (tps[k], i, th, delta, node)
        if not math.isfinite(best):
            return ShortestPath(math.inf, s[None, :].copy(), False, self.goal_radius)
        if best_plan is None:
            wps = np.stack((s, g))
        else:
            tp, i, th, delta, node = best_plan
            parts = [s[None, :]]
            if np.linalg.norm(tp - s) > 0.0:
                parts.append(tp[None, :])
            parts.append(_arc_polygon(self.centers[i], self.radii[i], th, delta)[:-1])
            parts.append(self._polylines[node])
            wps = np.vstack(parts)
        return ShortestPath(float(best), wps, True, self.goal_radius)


def shortest_path(start: Sequence[float], scenario: Scenario) -> ShortestPath:
    """The exact shortest path from ``start`` to ``scenario.goal`` around the zones (ignoring the turn bound).

    Builds a :class:`TangentGraph` each call; to query many starts, build it once
    and call :meth:`TangentGraph.query`.

    Args:
        start: ``(x, y)`` outside every zone.
        scenario: the world.

    Examples:
        >>> sc = Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))
        >>> p = shortest_path((400.0, -400.0), sc)
        >>> round(p.length, 6), round(p.length_to_goal_disc, 6), p.waypoints.shape
        (600.0, 580.0, (2, 2))
    """
    return TangentGraph(scenario).query(start)
