"""The planner subgoal: the next waypoints of the exact shortest path (:class:`pathrl.baselines.tangent_graph.
TangentGraph`) from each agent's position on its own map, batched in torch.

:class:`~pathrl.baselines.tangent_graph.TangentGraph` runs Dijkstra once a map (its nodes: the tangent points on
each circle, with their distance to the goal); a query from a point adds the point's own tangents. Its Python
query costs about 0.45 ms a point on a 2-core CPU (60 ms an env step of 128 agents), so the query is written
here again over tensors: the map's nodes on each circle are stored per agent (``ring_ang [N, Z, M]`` angles,
``ring_dist [N, Z, M]`` distances to the goal, ``ring_pt [N, Z, M, 2]``; an empty entry's distance is inf), and
for each point the cost of every (zone, tangent, direction, node) is ``|P - T| + r |arc| + dist(node)``, the
least over them (and the direct line, where it is free) the shortest length.

Arcs are not checked against other zones: the maps here have disjoint zones (``scenario.min_gap >= 0``), where
every arc on a circle is free (:func:`ring_tensors` refuses a graph with a blocked arc). The result:

* ``waypoint``: the tangent point where the shortest path from ``P`` first touches a circle (the goal where the
  line to it is free; the arc's end when ``P`` already lies on the circle, within :data:`ON_CIRCLE`);
* ``exit``: the node where the path leaves that circle (the goal where the line is free);
* ``length``: the shortest length to the goal (inf where none was found).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from pathrl.errors import ConfigError

__all__ = ["ON_CIRCLE", "ring_tensors", "next_waypoints"]

#: a point within this of its tangent point (world units) is on the circle: its waypoint is the arc's end
ON_CIRCLE = 1.0
#: relative tolerance of "a segment touches a circle" in float32 (the tangent graph's is 1e-6 in float64)
FREE_TOL = 1e-4
TWO_PI = 2.0 * math.pi


def ring_tensors(graph, max_zones: int, max_nodes: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(ang [Z_max, M], dist [Z_max, M], pt [Z_max, M, 2])`` of a :class:`TangentGraph`'s nodes on each circle
    (angles in ``[0, 2 pi)``; an empty entry: distance inf)."""
    if any(graph._blocked):
        raise ConfigError("any_map: the subgoal needs disjoint zones (scenario.min_gap >= 0)")
    ang = torch.zeros(max_zones, max_nodes, dtype=torch.float64)
    dist = torch.full((max_zones, max_nodes), math.inf, dtype=torch.float64)
    pt = torch.zeros(max_zones, max_nodes, 2, dtype=torch.float64)
    for i, (nodes, angles) in enumerate(zip(graph._ring_nodes, graph._ring_angles)):
        m = len(nodes)
        if m > max_nodes:
            raise ConfigError(f"any_map: a circle has {m} tangent-graph nodes, more than {max_nodes}")
        if m:
            ang[i, :m] = torch.from_numpy(np.asarray(angles, dtype=np.float64))
            dist[i, :m] = torch.from_numpy(graph.dist_to_goal[nodes])
            pt[i, :m] = torch.from_numpy(graph.points[nodes])
    return ang.float(), dist.float(), pt.float()


def _free(x, y, tx, ty, zx, zy, zr) -> torch.Tensor:
    """Whether each segment ``(x, y) [N] -> (tx, ty) [N, S]`` stays out of every zone ``[N, Z]``, ``[N, S]``."""
    abx, aby = (tx - x.unsqueeze(1)).unsqueeze(-1), (ty - y.unsqueeze(1)).unsqueeze(-1)  # [N, S, 1]
    acx, acy = (zx - x.unsqueeze(1)).unsqueeze(1), (zy - y.unsqueeze(1)).unsqueeze(1)  # [N, 1, Z]
    len2 = (abx * abx + aby * aby).clamp_min(1e-12)
    u = ((acx * abx + acy * aby) / len2).clamp(0.0, 1.0)
    ex, ey = acx - u * abx, acy - u * aby
    lim = zr.unsqueeze(1) * (1.0 - FREE_TOL)
    return (ex * ex + ey * ey >= lim * lim).all(-1)


def next_waypoints(x, y, gx, gy, zx, zy, zr, ring_ang, ring_dist, ring_pt):
    """``(waypoint [N, 2], exit [N, 2], length [N])`` from the points ``(x, y) [N]`` on each agent's map (module
    docstring): goals ``[N]``, zones ``[N, Z]`` (an empty slot: radius 0, no nodes), the rings ``[N, Z, M]``."""
    n, z = zx.shape
    goal = torch.stack((gx, gy), -1)
    # the direct line
    direct_free = _free(x, y, gx.unsqueeze(1), gy.unsqueeze(1), zx, zy, zr)[:, 0]
    direct = torch.where(direct_free, torch.hypot(gx - x, gy - y), math.inf)
    # the two tangent points from P on each circle (a point on or inside a circle: its foot on the circle)
    rx, ry = x.unsqueeze(1) - zx, y.unsqueeze(1) - zy  # [N, Z]
    d2 = (rx * rx + ry * ry).clamp_min(1e-12)
    r2 = zr * zr
    k = r2 / d2
    h = zr / d2 * torch.sqrt((d2 - r2).clamp_min(0.0))
    tx = torch.stack((zx + k * rx - h * ry, zx + k * rx + h * ry), -1)  # [N, Z, 2] (-ry, rx) is the normal
    ty = torch.stack((zy + k * ry + h * rx, zy + k * ry - h * rx), -1)
    inside = d2 < r2
    scale = (zr / torch.sqrt(d2)).unsqueeze(-1)
    tx = torch.where(inside.unsqueeze(-1), (zx + rx * scale[..., 0]).unsqueeze(-1).expand_as(tx), tx)
    ty = torch.where(inside.unsqueeze(-1), (zy + ry * scale[..., 0]).unsqueeze(-1).expand_as(ty), ty)
    seg = torch.hypot(tx - x.view(n, 1, 1), ty - y.view(n, 1, 1))  # [N, Z, 2]
    free = _free(x, y, tx.reshape(n, 2 * z), ty.reshape(n, 2 * z), zx, zy, zr).reshape(n, z, 2)
    th = torch.remainder(torch.atan2(ty - zy.unsqueeze(-1), tx - zx.unsqueeze(-1)), TWO_PI)  # [N, Z, 2]
    # every node of the same circle, both ways round: [N, Z, 2 tangents, 2 directions, M]
    diff = ring_ang.unsqueeze(2) - th.unsqueeze(-1)  # [N, Z, 2, M]
    arcs = torch.stack((torch.remainder(diff, TWO_PI), torch.remainder(-diff, TWO_PI)), 3)
    cost = seg[..., None, None] + zr[..., None, None, None] * arcs + ring_dist[:, :, None, None, :]
    cost = torch.where(free[..., None, None], cost, math.inf)
    best, flat = cost.reshape(n, -1).min(-1)
    m = ring_ang.shape[-1]
    zone, rest = flat // (4 * m), flat % (4 * m)
    side, node = rest // (2 * m), rest % m
    rows = torch.arange(n, device=x.device)
    exit_pt = ring_pt[rows, zone, node]
    tangent = torch.stack((tx[rows, zone, side], ty[rows, zone, side]), -1)
    on_circle = seg[rows, zone, side] < ON_CIRCLE
    waypoint = torch.where(on_circle.unsqueeze(-1), exit_pt, tangent)
    use_direct = direct <= best
    length = torch.minimum(direct, best)
    waypoint = torch.where(use_direct.unsqueeze(-1), goal, waypoint)
    exit_pt = torch.where(use_direct.unsqueeze(-1), goal, exit_pt)
    none = ~torch.isfinite(length)  # no path found: the goal
    waypoint = torch.where(none.unsqueeze(-1), goal, waypoint)
    exit_pt = torch.where(none.unsqueeze(-1), goal, exit_pt)
    return waypoint, exit_pt, length
