"""A map beyond a :class:`~pathrl.scenario.Scenario`'s own checks: is its goal reachable (the tangent graph),
and a map written out as a scenario file.

:func:`check_reachable` is the check :func:`pathrl.validation.validate_cfg` runs on every fixed map (a random
layout's goal is reachable by construction, :func:`pathrl.scenario.random_layout`).

``python -m pathrl.maps OVERRIDES`` writes the map of ``python -m pathrl.train OVERRIDES`` on stdout as a
scenario file (:meth:`~pathrl.scenario.Scenario.to_yaml`: every key, the zones and the goal as numbers), e.g. a
random layout to keep and edit::

    python -m pathrl.maps scenario=random scenario.n_zones=4 scenario.layout_seed=7 > conf/scenario/my_map.yaml
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from pathrl.baselines.tangent_graph import TangentGraph
from pathrl.errors import ConfigError, from_hydra, one_line_errors
from pathrl.scenario import Scenario, _grid

__all__ = ["REACH_GRID", "check_reachable", "main"]

#: Points per side of the grid over ``start_region`` whose free starts :func:`check_reachable` tries.
REACH_GRID = 21


def check_reachable(scenario: Scenario) -> None:
    """Raise :class:`ConfigError` when no path around the zones reaches the goal from the fixed ``start`` (when
    set), or from any free point of a :data:`REACH_GRID` x :data:`REACH_GRID` grid over ``start_region`` (the
    zones wall the goal in), by the tangent graph (:class:`~pathrl.baselines.tangent_graph.TangentGraph`, which
    ignores the world's edge). A part of the start region walled off from the goal is allowed: its starts fail.

    Examples:
        >>> ring = [(200.0 * c, 200.0 * s, 120.0) for c, s in ((1, 0), (0.5, 0.866), (-0.5, 0.866), (-1, 0),
        ...                                                    (-0.5, -0.866), (0.5, -0.866))]
        >>> check_reachable(Scenario("ring", ring, goal=(0.0, 0.0), start_region=((-500, 500), (250, 500))))
        Traceback (most recent call last):
        ...
        pathrl.errors.ConfigError: scenario.goal [0.0, 0.0] cannot be reached from scenario.start_region: the zones wall it in (no free start of a 21 x 21 grid reaches it)
    """  # noqa: E501 (the doctest's one-line error)
    if not scenario.zones:
        return
    graph = TangentGraph(scenario)
    if scenario.start is not None and not graph.query(scenario.start).feasible:
        raise ConfigError(
            f"scenario.goal {list(scenario.goal)} cannot be reached from scenario.start {list(scenario.start)}: "
            "the zones wall one of them in"
        )
    pts = _grid(scenario.start_region, REACH_GRID)
    for p in pts[~scenario.inside_zone(pts)].double().tolist():
        if graph.query(p).feasible:
            return
    raise ConfigError(
        f"scenario.goal {list(scenario.goal)} cannot be reached from scenario.start_region: the zones wall it in "
        f"(no free start of a {REACH_GRID} x {REACH_GRID} grid reaches it)"
    )


@one_line_errors
def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pathrl.maps OVERRIDES``: the map of those config overrides on stdout, as a scenario file."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a in ("-h", "--help", "help") for a in argv):
        print(__doc__.strip())
        return 0
    from pathrl.config import compose, to_dict

    try:
        cfg = compose(argv)
    except Exception as err:
        converted = from_hydra(err)
        if converted is None:
            raise
        raise converted from None
    scenario = Scenario.from_config(to_dict(cfg.scenario))
    check_reachable(scenario)
    print(f"# python -m pathrl.maps {' '.join(argv)}".rstrip())
    print(scenario.to_yaml())
    return 0


if __name__ == "__main__":
    sys.exit(main())
