"""The ``any_map`` group's builder: its keys checked, the training maps drawn once, the env made.

``any_map`` keys (``pathrl/conf/experiment/any_map.yaml``):

* ``max_zones``: ``Z_max``, the zone slots of every agent (an integer in [1, 32]);
* ``nearest``: ``K``, the zone slots the networks see, nearest first (an integer in [1, max_zones]);
* ``subgoal``: the exact shortest path's next waypoints in the observation (true), or the goal there (false);
* ``maps``: the training maps, ``random_layout(first_seed + i, min_zones + i % (max_zones - min_zones + 1))``
  for ``i < maps`` (an integer >= 1), with ``scenario``'s ``radius_range``, ``min_gap`` (when it has them),
  world, start square and goal radius; ``first_seed`` (an integer >= 0), ``min_zones`` (in [1, max_zones]);
* ``keep``: the policy a run ends with (``policy.pt2``): ``last``, the networks at the end of the training, or
  ``best``, the kept one (``evaluation.keep_best`` on ``scenario``'s one map, as any run).

The periodic and final evaluations fly ``scenario``'s own map in every slot (``fixed=True``).
"""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

from pathrl.errors import ConfigError

__all__ = ["ANY_MAP_KEYS", "check_any_map", "training_seeds", "make_any_map_env"]

ANY_MAP_KEYS = ("max_zones", "nearest", "subgoal", "maps", "first_seed", "min_zones", "keep")
_POOLS: dict = {}  # the training maps of a process, by their keys (drawn once: ~7 ms a map with its graph)


def _int(c: dict, key: str, low: int, high: int | None = None) -> int:
    v = c.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < low or (high is not None and v > high):
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ConfigError(f"any_map.{key} must be an integer {rng}, got {v!r}")
    return v


def check_any_map(cfg) -> dict:
    """The ``any_map`` group as a plain dict, every key checked (a :class:`ConfigError` naming it)."""
    node = cfg.get("any_map")
    c = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)
    unknown = sorted(set(c) - set(ANY_MAP_KEYS))
    if unknown:
        raise ConfigError(f"any_map.{unknown[0]} is not a key of the any_map group (known: {', '.join(ANY_MAP_KEYS)})")
    c.setdefault("keep", "best")  # a run saved before any_map.keep kept the best policy
    for key in ANY_MAP_KEYS:
        if key not in c:
            raise ConfigError(f"any_map.{key} is missing")
    z = _int(c, "max_zones", 1, 32)
    _int(c, "nearest", 1, z)
    _int(c, "maps", 1)
    _int(c, "first_seed", 0)
    _int(c, "min_zones", 1, z)
    if not isinstance(c["subgoal"], bool):
        raise ConfigError(f"any_map.subgoal must be true or false, got {c['subgoal']!r}")
    if c["keep"] not in ("best", "last"):
        raise ConfigError(f"any_map.keep must be best or last, got {c['keep']!r}")
    return c


def training_seeds(c: dict) -> tuple[list[int], list[int]]:
    """``(seeds, zones)`` of the training maps of a checked ``any_map`` group."""
    lo, hi = c["min_zones"], c["max_zones"]
    seeds = [c["first_seed"] + i for i in range(c["maps"])]
    return seeds, [lo + i % (hi - lo + 1) for i in range(c["maps"])]


def layout_keys(cfg) -> dict:
    """``radius_range`` and ``min_gap`` of ``cfg.scenario`` where it has them (``scenario=random``)."""
    sc = cfg.scenario
    return {k: (list(sc[k]) if k == "radius_range" else sc[k]) for k in ("radius_range", "min_gap") if k in sc}


def make_any_map_env(cfg, scenario, reward, seed: int, fixed: bool = False, **env_kwargs: Any):
    """The :class:`~pathrl.anymap.env.AnyMapEnv` of ``cfg`` (``env_kwargs``: the ``env`` group's, as
    :func:`pathrl.build.make_env` hands them): with ``fixed``, ``scenario``'s map in every slot; else the
    training maps (drawn once a process)."""
    from pathrl.anymap.env import AnyMapEnv
    from pathrl.anymap.layouts import draw_pool

    c = check_any_map(cfg)
    env_kwargs.pop("reward_terms", None)  # the any-map env logs no reward terms (logging.mcap=false)
    pool = None
    if not fixed:
        key = (tuple(sorted(c.items())), repr(layout_keys(cfg)), repr(scenario.world), repr(scenario.start_region))
        if key not in _POOLS:
            seeds, zones = training_seeds(c)
            _POOLS.clear()
            _POOLS[key] = draw_pool(seeds, zones, scenario, c["max_zones"], **layout_keys(cfg))
        pool = _POOLS[key]
    env = AnyMapEnv(
        scenario, reward, layouts=pool, max_zones=c["max_zones"], subgoal=c["subgoal"], seed=seed, **env_kwargs
    )
    env.nearest = c["nearest"]
    return env
