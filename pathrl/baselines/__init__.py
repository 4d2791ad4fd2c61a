"""Reference solutions for comparisons, not for training (SPEC section 8).

* :mod:`pathrl.baselines.tangent_graph`: the exact shortest path around the
  circles (tangent segments and arcs, Dijkstra), ignoring the turn bound; the
  lower bound for every method's path length.
* :mod:`pathrl.baselines.pseudo_spectral`: the paper's comparison method, a
  minimum-time optimal-control solve (CasADi + IPOPT) with the turn bound,
  seeded from the tangent-graph path. Imported lazily (it needs CasADi).
"""

from pathrl.baselines.tangent_graph import ShortestPath, TangentGraph, shortest_path

__all__ = ["ShortestPath", "TangentGraph", "shortest_path", "PseudoSpectralPlanner", "PlannerResult"]


def __getattr__(name):
    if name in ("PseudoSpectralPlanner", "PlannerResult"):
        from pathrl.baselines import pseudo_spectral

        return getattr(pseudo_spectral, name)
    raise AttributeError(f"module 'pathrl.baselines' has no attribute {name!r}")
