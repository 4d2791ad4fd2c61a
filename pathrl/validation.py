"""Validation of a composed config before any work: one pass over every key, one-line errors (docs/errors.md).

:data:`SCHEMA` lists every key of the config (SPEC section 9) with its type, its range and whether
null is allowed; :func:`validate_cfg` checks the composed config against it (a missing key, a key
that is not in it, a value of the wrong type or out of range: a :class:`ConfigError` naming the
key and the value), then has the core objects check their groups' deeper rules
(:class:`~pathrl.scenario.Scenario`: zones, goal, boxes; :class:`~pathrl.rewards.APFReward`: the
covariances), then the rules between keys (``training.frames_per_batch`` a multiple of
``env.num_envs``, a replay buffer that holds a batch, ``evaluation.keep_best=start`` with a
``scenario.start``). Every tool calls it on the config it runs with (docs/errors.md lists them); it returns
the scenario and the reward it built to check them (:class:`Built`), so that a run builds them once.

Examples:
    >>> from pathrl.config import compose
    >>> built = validate_cfg(compose(["debug=smoke"]))
    >>> built.scenario.name, type(built.reward).__name__
    ('single', 'APFReward')
    >>> validate_cfg(compose(["env.num_envs=0"]))
    Traceback (most recent call last):
    ...
    pathrl.errors.ConfigError: env.num_envs must be a positive int, got 0
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

from pathrl.errors import ConfigError
from pathrl.keys import ENV_KEYS

__all__ = ["SCHEMA", "Built", "Key", "TOOL_GROUPS", "groups_of", "check_keys", "validate_cfg", "schema_table"]

FLOAT32_MAX = 3.4028234663852886e38
MAX_STEPS = 100_000  # env.max_steps: a full grid's positions over so many steps take gigabytes
KEEP_BEST = (
    "coverage",
    "coverage_then_steps",
    "coverage_then_path",
    "start",
)  # pathrl.schedule.KEEP_BEST (no torch import here)
STAGE_KEYS = ("name", "frames", "sigma_deg", "until_coverage")
# the groups a tool that flies a saved policy reads (evaluate reads more when given overrides: all)
TOOL_GROUPS = ("seed", "threads", "scenario", "reward", "env", "evaluation")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class Key:
    """One key's rule: ``kind`` (``int``, ``number``, ``bool``, ``str``, ``choice``, ``ints``, ``numbers``,
    ``path``, ``owned``), its bounds, null allowed or not, and the words of the error message.

    ``owned`` keys are checked by their core object (their rule is ``says``); ``only`` names the
    ``agent.name`` the key belongs to (TD3's keys); an ``optional`` key may be left out of its group.
    """

    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    null: bool = False
    choices: tuple = ()
    says: str = ""
    only: str | None = None
    optional: bool = False

    @property
    def rule(self) -> str:
        """The rule in words: ``an integer >= 2``, ``a number in (0, 1]``, ``true or false``, ..."""
        if self.says:
            return self.says  # its own words, null included where null is allowed
        if self.kind == "bool":
            text = "true or false"
        elif self.kind == "choice":
            text = "one of " + ", ".join(self.choices)
        elif self.kind == "str":
            text = "a non-empty string"
        elif self.kind == "finite":
            text = "a finite number"
        elif self.kind == "path":
            text = "a run directory (a path)"
        else:
            noun = {"int": "an integer", "number": "a number", "ints": "a non-empty list of integers"}.get(
                self.kind, "a list of numbers"
            )
            text = noun + self._range()
        return text + (" or null" if self.null else "")

    def _range(self) -> str:
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            return f" in {'(' if self.low_open else '['}{lo:g}, {hi:g}{')' if self.high_open else ']'}"
        if lo is not None:
            return f" {'>' if self.low_open else '>='} {lo:g}"
        if hi is not None:
            return f" {'<' if self.high_open else '<='} {hi:g}"
        return ""

    def _in_range(self, v: float) -> bool:
        if not math.isfinite(v):
            return False
        if self.low is not None and (v <= self.low if self.low_open else v < self.low):
            return False
        return not (self.high is not None and (v >= self.high if self.high_open else v > self.high))

    def check(self, key: str, v: Any) -> None:
        """Raise :class:`ConfigError` naming ``key`` unless ``v`` follows the rule."""
        if v is None:
            if self.null or self.kind == "owned":
                return
            raise ConfigError(f"{key} must be {self.rule}, got null")
        ok = True
        if self.kind == "int":
            ok = _is_int(v) and self._in_range(v)
        elif self.kind == "number":
            ok = _is_number(v) and self._in_range(float(v))
        elif self.kind == "finite":  # the words of APFReward, which checks these again
            if not _is_number(v):
                raise ConfigError(f"{key} must be a number, got {_show(v)}")
            if not math.isfinite(float(v)):
                raise ConfigError(f"{key} must be finite, got {_show(v)}")
        elif self.kind == "bool":
            ok = isinstance(v, bool)
        elif self.kind == "choice":
            ok = isinstance(v, str) and v in self.choices
        elif self.kind == "str":
            ok = isinstance(v, str) and v.strip() != ""
        elif self.kind == "path":
            ok = isinstance(v, str) and v.strip() != ""
        elif self.kind == "ints":
            ok = isinstance(v, list) and bool(v) and all(_is_int(x) and self._in_range(x) for x in v)
        elif self.kind == "numbers":
            ok = isinstance(v, list) and all(_is_number(x) and self._in_range(float(x)) for x in v)
        if not ok:
            raise ConfigError(f"{key} must be {self.rule}, got {_show(v)}")


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def Int(low=None, high=None, null=False, says="") -> Key:  # noqa: N802 (a rule's constructor, like a type)
    return Key("int", low, high, null=null, says=says)


def Num(low=None, high=None, low_open=False, high_open=False, null=False, says="") -> Key:  # noqa: N802
    return Key("number", low, high, low_open, high_open, null=null, says=says)


BOOL = Key("bool")
POSITIVE = Num(0, low_open=True)
OWNED_SCENARIO = "checked by pathrl.scenario.Scenario"
FINITE = Key("finite")

# Every key of the composed config (conf/), in the order it is checked. The env keys' words are
# those of pathrl.env (the env checks them again when it is built).
SCHEMA: dict[str, Key] = {
    "seed": Int(0, 2**63 - 1, says="an integer >= 0 (below 2**63)"),
    "threads": Int(1),
    "resume": Key("path", null=True),
    "device": Key("owned", says="auto, cpu, cuda or cuda:<index> (pathrl.build.resolve_device)"),
    # scenario (SPEC section 2): the deeper rules (a goal or fixed start inside a zone, boxes) are Scenario's
    "scenario.name": Key("str"),
    "scenario.zones": Key("owned", says="a list of {center: [x, y], radius: r > 0} (null with scenario.n_zones)"),
    "scenario.goal": Key("owned", says="a point [x, y] outside every zone, inside scenario.world (null with n_zones)"),
    "scenario.goal_radius": Num(0, low_open=True, says="a number > 0"),
    "scenario.start_region": Key("owned", says="a box [[xmin, xmax], [ymin, ymax]] inside scenario.world"),
    "scenario.world": Key("owned", says="a box [[xmin, xmax], [ymin, ymax]] around the goal"),
    "scenario.start": Key("owned", says="null or a point [x, y] outside every zone, inside scenario.world"),
    "scenario.start_spread": Num(0, says="a number >= 0"),
    # a random layout's keys (scenario=random; pathrl.scenario.random_layout), in no other map
    "scenario.n_zones": Key("int", 1, null=True, optional=True, says="an integer >= 1 (zones drawn) or null"),
    "scenario.layout_seed": Key("int", 0, 2**63 - 1, null=True, optional=True, says="an integer >= 0 or null"),
    "scenario.radius_range": Key("numbers", 0, low_open=True, optional=True, says="[min, max] with 0 < min <= max"),
    "scenario.min_gap": Key("finite", optional=True),
    # reward (SPEC section 4): APFReward checks every term (finite numbers, covariances)
    "reward.name": Key("choice", choices=("apf_delta", "apf_static", "apf_multi")),
    "reward.w1": FINITE,
    "reward.w2": FINITE,
    "reward.w3": FINITE,
    "reward.S1": Key("owned", says="a symmetric positive definite 2x2 matrix whose inverse is finite in float32"),
    "reward.S2": Key("owned", says="a symmetric positive definite 2x2 matrix whose inverse is finite in float32"),
    "reward.step_penalty": FINITE,
    "reward.goal_bonus": FINITE,
    "reward.collision_penalty": FINITE,
    "reward.out_of_bounds_penalty": FINITE,
    "reward.timeout_penalty": FINITE,
    "reward.w4": Key("owned", says="a number >= 0, 0 with apf_static (the navigation potential; APFReward)"),
    "reward.scale": Num(0, low_open=True, says="a number > 0 (it multiplies every term)"),
    "reward.shaping_gamma": Num(0, 1, low_open=True, null=True, says="a number in (0, 1] or null, not with apf_static"),
    # env (SPEC section 1)
    "env.num_envs": Int(1, says="a positive int"),
    "env.speed": Num(0, low_open=True, says="a positive float"),
    "env.dt": Num(0, low_open=True, says="a positive float"),
    "env.max_turn_deg": Num(0, 180, low_open=True, says="a positive float <= 180"),
    "env.max_steps": Int(1, MAX_STEPS, says=f"a positive int <= {MAX_STEPS} (an evaluation keeps every step)"),
    "env.smart_heading": BOOL,
    "env.initial_heading": Key("owned", says="'goal' or an angle in degrees"),
    "env.heading_inflate": Num(1, says="a number >= 1"),
    "env.start_mix": Num(0, 1),
    "env.start_margin": Key("number", 0, optional=True, says="a number >= 0 (world units)"),
    "env.random_heading_share": Key("number", 0, 1, optional=True),  # a run saved without it resumes
    # agent (pathrl.build.make_agent)
    "agent.name": Key("choice", choices=("ddpg", "td3")),
    "agent.hidden": Key("ints", 1),
    "agent.features": Key("choice", choices=("absolute", "relative")),
    "agent.near_scale": Num(0, says="a number >= 0 (0: off; used with agent.features=relative)"),
    "agent.actor_lr": POSITIVE,
    "agent.critic_lr": POSITIVE,
    "agent.gamma": Num(0, 1, low_open=True),
    "agent.tau": Num(0, 1, low_open=True),
    "agent.batch_size": Int(1),
    "agent.loss_function": Key("choice", choices=("l2", "l1", "smooth_l1")),
    "agent.compile": BOOL,
    "agent.compile_cache": Key("path", null=True, says="a directory or null"),
    "agent.policy_noise_deg": Key("number", 0, only="td3"),
    "agent.noise_clip_deg": Key("number", 0, only="td3"),
    "agent.policy_delay": Key("int", 1, only="td3", says="a positive integer"),
    # training (SPEC section 6)
    "training.frames_per_batch": Int(1, says="a positive integer"),
    "training.updates_per_batch": Int(1, says="a positive integer (updates after each collected batch)"),
    "training.init_random_frames": Int(0),
    "training.buffer_size": Int(1, says="a positive integer"),
    "training.stages": Key("owned", says="a non-empty list of {name, frames, sigma_deg[, until_coverage]}"),
    "training.until_coverage": Num(0, 100, null=True),
    "training.until_path_ratio": Num(1, null=True),
    "training.path_wait_frames": Int(0, null=True, says="frames >= 0 or null (wait for the paths without a limit)"),
    # optional: a run saved without them (pathrl 0.2.0) resumes and evaluates without the plateau rule
    "training.plateau_evals": Key("int", 1, null=True, optional=True, says="a positive integer or null (off)"),
    "training.plateau_coverage": Key("number", 0, 100, optional=True),
    "training.focus_failures": Num(0, 1, high_open=True),
    "training.focus_spread": POSITIVE,
    "training.max_minutes": Num(0, low_open=True, null=True),
    "training.checkpoint_every_s": POSITIVE,
    "training.checkpoint_every_frames": Int(1, null=True),
    # evaluation (SPEC section 7)
    "evaluation.grid": Int(2),
    "evaluation.periodic_grid": Int(2),
    "evaluation.every_frames": Int(1),
    "evaluation.examples": Int(0),
    "evaluation.keep_best": Key("choice", choices=KEEP_BEST),
    "evaluation.checkpoint_minutes": Key("numbers", 0, low_open=True, says="a list of numbers > 0 (minutes)"),
    # logging (docs/metrics.md, docs/mcap.md)
    "logging.csv": BOOL,
    "logging.tensorboard": BOOL,
    "logging.progress": BOOL,
    "logging.mcap": BOOL,
    "logging.mcap_train_every": Int(1),
    "logging.mcap_grid_steps": BOOL,
    "logging.mcap_eval_steps": BOOL,
    "logging.onnx": BOOL,
    # experiment=any_map's group (pathrl/anymap/build.py, docs/anymap.md); other configs have none
    "any_map.max_zones": Key("int", 1, 32, optional=True),
    "any_map.nearest": Key("int", 1, optional=True, says="an integer in [1, any_map.max_zones]"),
    "any_map.subgoal": Key("bool", optional=True),
    "any_map.maps": Key("int", 1, optional=True),
    "any_map.first_seed": Key("int", 0, 2**63 - 1, optional=True, says="an integer >= 0"),
    "any_map.min_zones": Key("int", 1, optional=True, says="an integer in [1, any_map.max_zones]"),
    "any_map.keep": Key("choice", choices=("best", "last"), optional=True),
}
GROUPS = tuple(dict.fromkeys(k.split(".")[0] for k in SCHEMA if "." in k))
OWNER_KEYS_CHECKED = ("reward",)  # groups whose owner names unknown and missing keys (APFReward.from_config)
STAGE_SCHEMA = {
    "name": Key("str"),
    "frames": Int(0),
    "sigma_deg": Num(0, says="a number >= 0"),
    "until_coverage": Num(0, 100, null=True),
}


def schema_table() -> str:
    """:data:`SCHEMA` as a markdown table (key, rule), the one in docs/errors.md."""
    rows = ["| key | must be |", "|---|---|"]
    for key, rule in SCHEMA.items():
        only = f" (agent.name={rule.only} only)" if rule.only else " (optional)" if rule.optional else ""
        rows.append(f"| `{key}` | {rule.rule}{only} |")
    for key, rule in STAGE_SCHEMA.items():
        rows.append(f"| `training.stages[i].{key}` | {rule.rule}{' (optional)' if key == 'until_coverage' else ''} |")
    return "\n".join(rows)


# ----------------------------------------------------------------------------- the pass
def _plain(cfg: Any) -> dict:
    """The config as plain Python (interpolations resolved: a broken one is a ConfigError naming its key)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if not OmegaConf.is_config(cfg):
        return dict(cfg)
    try:
        return OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None) or "the config"
        msg = str(err).splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(f"{key}: cannot resolve its value ({msg})") from None


class Built(NamedTuple):
    """What :func:`validate_cfg` built to check a config: its :class:`~pathrl.scenario.Scenario` and
    :class:`~pathrl.rewards.APFReward` (None where ``groups`` leaves their group out)."""

    scenario: Any = None
    reward: Any = None


def validate_cfg(cfg, groups: Iterable[str] | None = None, saved: bool = False) -> Built:
    """Check every key a run needs before any work; raise :class:`ConfigError` naming the first bad key.

    Returns the scenario and the reward it built from ``cfg`` (:class:`Built`), for the run to use.

    Args:
        cfg: the composed config (``DictConfig`` or a plain mapping).
        groups: the top-level entries to check (``seed``, ``env``, ...; :data:`TOOL_GROUPS` for a tool
            that flies a saved policy); default every one, and no other top-level key is allowed.
        saved: ``cfg`` is a saved run's config (a tool re-reads it): a key it lacks (a run of an older
            pathrl, before the key existed) is not an error; every key it has is checked.
    """
    c = _plain(cfg)
    wanted = None if groups is None else set(groups)
    _check_keys(c, wanted, saved)
    built = _check_objects(c, wanted)
    _check_between(c, wanted)
    return built


def check_keys(cfg: Mapping, groups: Iterable[str] | None = None, saved: bool = False) -> None:
    """:func:`validate_cfg`'s first pass over a config (every key's name, type and range; ``groups`` and
    ``saved`` as there), without the core objects' checks and the rules between keys: no torch import
    (``python -m pathrl.train`` and ``pathrl.evaluate`` run it before importing torch). An error it raises is
    the one :func:`validate_cfg` raises first.

    Examples:
        >>> from pathrl.config import compose
        >>> check_keys(compose(["reward.scale=0"]))
        Traceback (most recent call last):
        ...
        pathrl.errors.ConfigError: reward.scale must be a number > 0 (it multiplies every term), got 0
    """
    _check_keys(_plain(cfg), None if groups is None else set(groups), saved)


def _check_keys(c: dict, wanted: set | None, saved: bool) -> None:
    if wanted is None:
        unknown = sorted(k for k in c if k not in SCHEMA and k not in GROUPS and k != "hydra")
        if unknown:
            raise ConfigError(
                f"{unknown[0]} is not a config key (top level: {', '.join(k for k in SCHEMA if '.' not in k)}, "
                f"and the groups {', '.join(GROUPS)})"
            )
    for group in GROUPS:
        if wanted is not None and group not in wanted:
            continue
        if group not in c:
            if all(r.optional for k, r in SCHEMA.items() if k.startswith(group + ".")):
                continue  # a group of optional keys only (any_map: experiment=any_map's)
            raise ConfigError(f"{group} is missing (a config group)")
        if not isinstance(c[group], Mapping):
            raise ConfigError(f"{group} must be a config group (a mapping), got {_show(c[group])}")
        _check_group(group, c[group], saved)
    for key, rule in SCHEMA.items():
        if "." in key or (wanted is not None and key not in wanted):
            continue
        if key not in c:
            if saved:
                continue
            raise ConfigError(f"{key} is missing")
        rule.check(key, c[key])


def groups_of(overrides: Iterable[str], base: Iterable[str] = TOOL_GROUPS) -> tuple[str, ...]:
    """``base`` and the top-level entries that ``key=value`` / ``group=name`` overrides name."""
    named = [o.split("=", 1)[0].lstrip("+~").split(".")[0] for o in overrides]
    return tuple(dict.fromkeys([*base, *(g for g in named if g in GROUPS or g in SCHEMA)]))


def _check_group(group: str, values: Mapping, saved: bool = False) -> None:
    agent = values.get("name") if group == "agent" else None
    known = {k.split(".", 1)[1]: r for k, r in SCHEMA.items() if k.startswith(group + ".")}
    names = set(known) | set(_owner_keys(group))
    for name in values:
        if group in OWNER_KEYS_CHECKED:
            break  # the owner names its unknown keys (APFReward.from_config)
        rule = known.get(name)
        if name not in names:
            raise ConfigError(f"{group}.{name} is not a key of the {group} group (known: {', '.join(sorted(names))})")
        if rule is not None and rule.only is not None and agent in ("ddpg", "td3") and agent != rule.only:
            raise ConfigError(
                f"{group}.{name} is a key of agent.name={rule.only}, not of {agent} (choose the agent with agent=...)"
            )
    for name, rule in known.items():
        key = f"{group}.{name}"
        if name not in values:
            if (rule.only is not None and agent != rule.only) or group in OWNER_KEYS_CHECKED or saved or rule.optional:
                continue
            hint = f" (agent.name={agent} needs it: choose the agent with agent={agent})" if rule.only else ""
            raise ConfigError(f"{key} is missing{hint}")
        rule.check(key, values[name])
    if group == "env" and "initial_heading" in values:
        _check_initial_heading(values["initial_heading"])
    if group == "training" and "stages" in values:
        _check_stages(values["stages"])


def _owner_keys(group: str) -> tuple[str, ...]:
    """Keys a core object reads beyond :data:`SCHEMA` (added there without a rule here: the owner checks them)."""
    if group == "env":
        return ENV_KEYS
    return ()


def _check_initial_heading(v: Any) -> None:
    if v == "goal" or (_is_number(v) and math.isfinite(float(v))):
        return
    raise ConfigError(f"env.initial_heading must be 'goal' or an angle in degrees, got {_show(v)}")


def _check_stages(stages: Any) -> None:
    if not isinstance(stages, list) or not stages:
        raise ConfigError(
            f"training.stages must list at least one stage {{name, frames, sigma_deg}}, got {_show(stages)}"
        )
    for i, st in enumerate(stages):
        where = f"training.stages[{i}]"
        if not isinstance(st, Mapping):
            raise ConfigError(f"{where} must be a mapping {{name, frames, sigma_deg[, until_coverage]}}, got {st!r}")
        unknown = sorted(set(st) - set(STAGE_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]} is not a stage key ({', '.join(STAGE_KEYS)})")
        for k in STAGE_KEYS[:3]:
            if k not in st:
                raise ConfigError(f"{where}.{k} is missing")
        for k, rule in STAGE_SCHEMA.items():
            if k in st:
                rule.check(f"{where}.{k}", st[k])


def _check_objects(c: dict, wanted: set | None) -> Built:
    """The core objects' own checks of their groups (after the types are known to be right), through the
    builders every run uses (:func:`pathrl.build.make_scenario`, :func:`~pathrl.build.make_reward`)."""
    from omegaconf import OmegaConf

    from pathrl.build import make_reward, make_scenario

    if "device" in c and (wanted is None or "device" in wanted):
        from pathrl.build import resolve_device

        resolve_device(OmegaConf.create({"device": c["device"]}))
    if wanted is not None and "scenario" not in wanted:
        return Built()
    zones = c["scenario"]["zones"]
    if not isinstance(zones, list) and not (zones is None and c["scenario"].get("n_zones") is not None):
        raise ConfigError(f"scenario.zones must be a list of {{center: [x, y], radius: r}}, got {_show(zones)}")
    for i, zone in enumerate(zones or []):
        extra = sorted(set(zone) - {"center", "radius"}) if isinstance(zone, Mapping) else []
        if extra:
            raise ConfigError(f"scenario.zones[{i}].{extra[0]} is not a zone key (center, radius)")
    cfg = OmegaConf.create({k: c[k] for k in ("scenario", "reward") if k in c})
    scenario, reward = make_scenario(cfg), None
    if c["scenario"].get("n_zones") is None:  # a random layout's goal is reachable by construction
        from pathrl.maps import check_reachable

        check_reachable(scenario)
    if wanted is None or "reward" in wanted:
        for key in ("S1", "S2"):
            if key in c["reward"]:
                _check_covariance_inverse(c["reward"][key], f"reward.{key}")
        reward = make_reward(cfg, scenario)
    keep_best = c.get("evaluation", {}).get("keep_best") if wanted is None or "evaluation" in wanted else None
    if keep_best == "start" and not scenario.start:
        raise ConfigError(
            "evaluation.keep_best=start needs a fixed start (scenario.start=[x, y], e.g. experiment=triple_specialised)"
        )
    return Built(scenario, reward)


def _check_covariance_inverse(value: Any, key: str) -> None:
    """A positive definite covariance whose inverse overflows float32 (e.g. ``[[1e-300, 0], [0, 1e-300]]``)
    is degenerate: the reward's Gaussians could not be computed. Other faults are APFReward's to name."""
    try:
        (a, b), (c, d) = ((float(x) for x in row) for row in value)
    except (TypeError, ValueError):
        return
    if not all(math.isfinite(v) for v in (a, b, c, d)) or b != c:
        return
    # the smaller eigenvalue of [[a, b], [b, d]], without the determinant (it underflows for tiny entries)
    smallest = (a + d) / 2 - math.hypot((a - d) / 2, b)
    if smallest > 0 and 1.0 / smallest >= FLOAT32_MAX:
        raise ConfigError(
            f"{key} is degenerate: its smallest eigenvalue {smallest:.3g} makes its inverse overflow float32, "
            f"got {[[a, b], [c, d]]}"
        )


def _check_any_map_scenario(a: dict, sc: dict) -> None:
    """experiment=any_map (pathrl/anymap/, docs/anymap.md): the zone slots hold the nearest ones, the training
    maps' zones and the evaluation map's; the subgoal needs zones that do not overlap (``scenario.min_gap >= 0``,
    the training maps' and a random evaluation map's; a given map's zones pairwise)."""
    z = a.get("max_zones")
    for key in ("nearest", "min_zones"):
        if None not in (z, a.get(key)) and a[key] > z:
            raise ConfigError(f"any_map.{key} must be an integer in [1, any_map.max_zones] ({z}), got {a[key]}")
    zones = sc.get("zones") if isinstance(sc.get("zones"), list) else []
    count = len(zones) if zones else sc.get("n_zones")
    if z is not None and isinstance(count, int) and count > z:
        raise ConfigError(f"any_map.max_zones ({z}): scenario {sc.get('name')!r} has {count} zones, more than that")
    if a.get("subgoal") is not True:
        return
    gap = sc.get("min_gap")
    if isinstance(gap, (int, float)) and gap < 0:
        raise ConfigError(
            f"scenario.min_gap ({gap:g}) with any_map.subgoal=true: the subgoal needs zones that do not overlap "
            "(scenario.min_gap >= 0, or any_map.subgoal=false)"
        )
    try:
        circles = [(float(q["center"][0]), float(q["center"][1]), float(q["radius"])) for q in zones]
    except (KeyError, TypeError, ValueError, IndexError):
        return  # the Scenario's own checks name a malformed zone
    for i, (xi, yi, ri) in enumerate(circles):
        for j in range(i + 1, len(circles)):
            xj, yj, rj = circles[j]
            if math.hypot(xi - xj, yi - yj) < ri + rj:
                raise ConfigError(
                    f"scenario.zones: zones {i} and {j} of scenario {sc.get('name')!r} overlap, and "
                    "any_map.subgoal=true needs zones that do not overlap (or any_map.subgoal=false)"
                )


def _check_between(c: dict, wanted: set | None) -> None:
    """The rules between keys of different groups."""

    def has(*groups: str) -> bool:
        return wanted is None or all(g in wanted for g in groups)

    def get(key: str) -> Any:
        group, name = key.split(".")
        return c.get(group, {}).get(name)

    if has("training", "env") and None not in (get("training.frames_per_batch"), get("env.num_envs")):
        fpb, n = get("training.frames_per_batch"), get("env.num_envs")
        if fpb % n:
            raise ConfigError(f"training.frames_per_batch ({fpb}) must be a multiple of env.num_envs ({n})")
    if has("training", "agent") and None not in (get("training.buffer_size"), get("agent.batch_size")):
        size, batch = get("training.buffer_size"), get("agent.batch_size")
        if size < batch:
            raise ConfigError(
                f"training.buffer_size ({size}) must be >= agent.batch_size ({batch}): the buffer must hold a batch"
            )
    if has("env", "scenario") and None not in (get("env.speed"), get("env.dt")):
        step = float(get("env.speed")) * float(get("env.dt"))
        try:
            (x0, x1), (y0, y1) = c["scenario"]["world"]
            diagonal = math.hypot(float(x1) - float(x0), float(y1) - float(y0))
        except (KeyError, TypeError, ValueError):
            diagonal = math.inf  # Scenario checked the world; a layout without one has no such bound
        if step > diagonal:
            raise ConfigError(
                f"env.speed ({get('env.speed'):g}) x env.dt ({get('env.dt'):g}) is a step of {step:g} units, longer "
                f"than the world's diagonal ({diagonal:g}): every episode would leave the world at its first step"
            )
    if has("any_map", "scenario") and isinstance(c.get("any_map"), dict):
        _check_any_map_scenario(c["any_map"], c.get("scenario") or {})
    if has("logging") and get("logging.tensorboard"):
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise ConfigError("logging.tensorboard=true needs the tensorboard package (pip install tensorboard)")
