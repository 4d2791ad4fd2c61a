"""Episodes logged to MCAP, crash-safe, drawn by Foxglove (issue 5; SPEC section 9).

A run directory's ``episodes.mcap`` holds JSON messages with ``jsonschema``
schemas on four topics:

* ``/step`` (``pathrl.Step``): one message per step of a logged episode: the
  episode id and stage, the step number ``step`` (1..steps), the simulated time
  ``time`` since the episode began (s), the state after the step ``x, y, phi``
  (rad), the applied ``action`` (rad), the ``reward`` and each of its ``terms``,
  the ``outcome`` code (:class:`~pathrl.rewards.Outcome`) and the ``done``,
  ``terminated``, ``truncated`` flags.
* ``/episode`` (``pathrl.Episode``): one summary per logged episode: ``episode``
  (id), ``stage`` (``train``, ``eval``, ``grid``), ``index`` (its ordinal among
  the stage's episodes), ``row`` (the env row), ``start`` ``[x, y]``, ``phi0``,
  ``outcome`` (name), ``steps``, ``return``, ``path_length``, ``has_steps``,
  its time window and ``info`` (whatever the caller passed as ``info``).
* ``/scene`` (``foxglove.SceneUpdate``): each episode's path as a line strip and
  its start as a sphere, coloured by outcome.
* ``/world`` (``foxglove.SceneUpdate``): the zones (discs and circles) and the
  goal, sent at the start of every time window.

Metadata records: ``pathrl`` (format version, speed, dt, train_every, ...),
``scenario`` and ``config`` (the resolved config, flattened to dotted keys with
JSON values; :func:`read_log` nests it back).

Time: log times are simulated, from the wall-clock instant the log was opened.
Each logged training episode gets its own time window; the episodes of one
``eval`` or ``grid`` call ran side by side, so they share one window and
Foxglove's 3D panel draws them together.

Crash safety: :meth:`EpisodeLogger.log_rollout` ends with ``Writer.flush()``,
which closes the chunk in progress and writes it to the file, so a process
killed with SIGKILL keeps every episode that a finished ``log_rollout`` call
logged. :func:`read_log` reads such a file (it has no summary section) to its
last complete chunk and says how much it recovered.

What is logged: every ``eval`` and ``grid`` episode; every ``train_every``-th
training episode (:data:`DEFAULT_TRAIN_EVERY`). ``grid`` episodes get a summary
and a path, and per-step messages only with ``grid_steps=True`` (10,000 episodes
of up to 300 steps is millions of step messages; see ``docs/mcap.md``).
"""

from __future__ import annotations

import atexit
import json
import math
import os
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from pathrl.errors import ConfigError

# The same as pathrl.rewards.Outcome.NAMES and pathrl.rewards.TERM_NAMES (a test checks it),
# written out so that reading a log (``python -m pathrl.inspect``) does not import torch.
OUTCOME_NAMES = ("running", "success", "collision", "out_of_bounds", "timeout")
TERM_NAMES = ("attractive", "repulsive", "energy", "step", "terminal")

__all__ = [
    "DEFAULT_TRAIN_EVERY",
    "OUTCOME_NAMES",
    "TERM_NAMES",
    "EpisodeLogger",
    "LogData",
    "STAGES",
    "TOPICS",
    "read_log",
    "resolve_log_path",
    "scene_update_schema",
]

STAGES = ("train", "eval", "grid")
TOPICS = {"step": "/step", "episode": "/episode", "scene": "/scene", "world": "/world"}
LOG_NAME = "episodes.mcap"
FORMAT_VERSION = 1
#: Log every k-th training episode. Measured by ``benchmarks/mcap_overhead.py``:
#: logging every episode costs several times the env's own rollout time; k = 50
#: keeps the cost under 5% of the rollout time alone (without any DDPG update).
DEFAULT_TRAIN_EVERY = 50

_JSON = {"separators": (",", ":"), "allow_nan": True}
_NS = 1_000_000_000
_OUTCOME_COLORS = {  # by outcome code: running, success, collision, out_of_bounds, timeout
    0: (0.6, 0.6, 0.6, 1.0),
    1: (0.13, 0.63, 0.27, 1.0),
    2: (0.85, 0.15, 0.15, 1.0),
    3: (0.95, 0.55, 0.05, 1.0),
    4: (0.45, 0.45, 0.75, 1.0),
}


# ---------------------------------------------------------------- schemas
def _props(names: str, kind: str = "number") -> dict:
    return {k: {"type": kind} for k in names.split()}


def _object(title: str, properties: dict, required: Sequence[str] | None = None) -> dict:
    out = {"title": title, "type": "object", "properties": properties}
    out["required"] = list(properties) if required is None else list(required)
    return out


def _array(items: dict) -> dict:
    return {"type": "array", "items": items}


def _enum(title: str, names: Sequence[str]) -> dict:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


def scene_update_schema() -> dict:
    """The JSON schema of ``foxglove.SceneUpdate`` (``@foxglove/schemas`` 2.1.0), without descriptions.

    Registered with every ``/scene`` and ``/world`` channel. ``tests/test_mcap.py``
    checks that it equals the published schema (``tests/data/SceneUpdate.json``)
    once descriptions are stripped.
    """
    vec3 = _object("foxglove.Vector3", _props("x y z"))
    quat = _object("foxglove.Quaternion", _props("x y z w"))
    pose = _object("foxglove.Pose", {"position": vec3, "orientation": quat})
    color = _object("foxglove.Color", _props("r g b a"))
    point3 = _object("foxglove.Point3", _props("x y z"))
    colors = _array(color)
    indices = _array({"type": "integer", "minimum": 0})
    nsec = {"type": "integer", "minimum": 0, "maximum": 999999999}
    stamp = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": nsec}}
    duration = {"type": "object", "title": "duration", "properties": {"sec": {"type": "integer"}, "nsec": nsec}}
    num, boolean, string = {"type": "number"}, {"type": "boolean"}, {"type": "string"}
    prims = {
        "arrows": _object("foxglove.ArrowPrimitive", {
            "pose": pose, "shaft_length": num, "shaft_diameter": num, "head_length": num,
            "head_diameter": num, "color": color}),
        "cubes": _object("foxglove.CubePrimitive", {"pose": pose, "size": vec3, "color": color}),
        "spheres": _object("foxglove.SpherePrimitive", {"pose": pose, "size": vec3, "color": color}),
        "cylinders": _object("foxglove.CylinderPrimitive", {
            "pose": pose, "size": vec3, "bottom_scale": num, "top_scale": num, "color": color}),
        "lines": _object("foxglove.LinePrimitive", {
            "type": _enum("foxglove.LineType", ("LINE_STRIP", "LINE_LOOP", "LINE_LIST")),
            "pose": pose, "thickness": num, "scale_invariant": boolean, "points": _array(point3),
            "color": color, "colors": colors, "indices": indices}),
        "triangles": _object("foxglove.TriangleListPrimitive", {
            "pose": pose, "points": _array(point3), "color": color, "colors": colors, "indices": indices}),
        "texts": _object("foxglove.TextPrimitive", {
            "pose": pose, "billboard": boolean, "font_size": num, "scale_invariant": boolean,
            "color": color, "text": string}),
        "models": _object("foxglove.ModelPrimitive", {
            "pose": pose, "scale": vec3, "color": color, "override_color": boolean, "url": string,
            "media_type": string, "data": {"type": "string", "contentEncoding": "base64"}}),
    }
    entity = _object("foxglove.SceneEntity", {
        "timestamp": stamp, "frame_id": string, "id": string, "lifetime": duration, "frame_locked": boolean,
        "metadata": _array(_object("foxglove.KeyValuePair", _props("key value", "string"))),
        **{k: _array(v) for k, v in prims.items()},
    })
    deletion = _object("foxglove.SceneEntityDeletion", {
        "timestamp": stamp, "type": _enum("foxglove.SceneEntityDeletionType", ("MATCHING_ID", "ALL")), "id": string})
    return _object("foxglove.SceneUpdate", {"deletions": _array(deletion), "entities": _array(entity)})


_STAGE = {"type": "string", "enum": list(STAGES)}
STEP_SCHEMA = {
    "title": "pathrl.Step",
    "description": "One step of a logged episode: the state after the step, its action, reward and outcome",
    "type": "object",
    "properties": {
        "episode": {"type": "integer", "minimum": 0},
        "stage": _STAGE,
        "step": {"type": "integer", "minimum": 1, "description": "step number, 1..steps"},
        "time": {"type": "number", "description": "simulated seconds since the episode began (step * dt)"},
        "x": {"type": "number"}, "y": {"type": "number"},
        "phi": {"type": "number", "description": "heading after the step, rad, in (-pi, pi]"},
        "action": {"type": "number", "description": "applied heading change, rad"},
        "reward": {"type": "number"},
        "terms": {"type": "object", "additionalProperties": {"type": "number"},
                  "properties": {k: {"type": "number"} for k in TERM_NAMES}},
        "outcome": {"type": "integer", "minimum": 0, "maximum": len(OUTCOME_NAMES) - 1,
                    "description": "0 running, 1 success, 2 collision, 3 out_of_bounds, 4 timeout"},
        "done": {"type": "boolean"}, "terminated": {"type": "boolean"}, "truncated": {"type": "boolean"},
    },
    "required": ["episode", "stage", "step", "time", "x", "y", "phi", "action", "reward", "terms",
                 "outcome", "done", "terminated", "truncated"],
}
EPISODE_SCHEMA = {
    "title": "pathrl.Episode",
    "description": "Summary of one logged episode",
    "type": "object",
    "properties": {
        "episode": {"type": "integer", "minimum": 0},
        "stage": _STAGE,
        "index": {"type": "integer", "minimum": 0,
                  "description": "train: ordinal among all training episodes started, logged or not; "
                                 "eval, grid: ordinal among the stage's logged episodes"},
        "row": {"type": "integer", "minimum": 0, "description": "row of the batched env"},
        "start": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
        "phi0": {"type": "number"},
        "outcome": {"type": "string", "enum": list(OUTCOME_NAMES)},
        "steps": {"type": "integer", "minimum": 1},
        "return": {"type": "number"},
        "path_length": {"type": "number", "minimum": 0},
        "has_steps": {"type": "boolean", "description": "whether /step holds this episode's steps"},
        "t_start": {"type": "integer", "description": "log time of the episode's first step, ns"},
        "t_end": {"type": "integer", "description": "log time of its last step, ns"},
        "info": {"type": "object"},
    },
    "required": ["episode", "stage", "index", "row", "start", "phi0", "outcome", "steps", "return",
                 "path_length", "has_steps", "t_start", "t_end", "info"],
}


# ---------------------------------------------------------------- scene builders
def _stamp(ns: int) -> dict:
    return {"sec": int(ns // _NS), "nsec": int(ns % _NS)}


_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _color(rgba) -> dict:
    r, g, b, a = rgba
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(x: float, y: float, z: float = 0.0) -> dict:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _entity(ns: int, ident: str, lifetime_ns: int, metadata: Mapping[str, str] | None = None, **prims) -> dict:
    out = {
        "timestamp": _stamp(ns), "frame_id": "world", "id": ident, "lifetime": _stamp(lifetime_ns),
        "frame_locked": False, "metadata": [{"key": k, "value": v} for k, v in (metadata or {}).items()],
    }
    for k in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[k] = prims.get(k, [])
    return out


def _line(points_xy: Iterable[Sequence[float]], rgba, kind: int = 0, thickness: float = 2.0) -> dict:
    return {
        "type": kind, "pose": _IDENTITY, "thickness": thickness, "scale_invariant": True,
        "points": [{"x": x, "y": y, "z": 0.0} for x, y in points_xy],
        "color": _color(rgba), "colors": [], "indices": [],
    }


def _circle(cx: float, cy: float, r: float, n: int = 72) -> list[tuple[float, float]]:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return list(zip((cx + r * np.cos(a)).round(3).tolist(), (cy + r * np.sin(a)).round(3).tolist()))


def _world_update(scenario, ns: int) -> dict:
    zones_disc = [
        {"pose": _pose(float(cx), float(cy), -0.5), "size": {"x": 2 * r, "y": 2 * r, "z": 1.0},
         "bottom_scale": 1.0, "top_scale": 1.0, "color": _color((0.85, 0.15, 0.15, 0.25))}
        for cx, cy, r in scenario.zones
    ]
    rings = [_line(_circle(cx, cy, r), (0.85, 0.15, 0.15, 1.0), kind=1) for cx, cy, r in scenario.zones]
    gx, gy = scenario.goal
    gr = float(scenario.goal_radius)
    rings.append(_line(_circle(gx, gy, gr, 36), (0.1, 0.35, 0.9, 1.0), kind=1))
    (x0, x1), (y0, y1) = scenario.start_region
    rings.append(_line([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], (0.5, 0.5, 0.5, 0.6), kind=1, thickness=1.0))
    (w0, w1), (v0, v1) = scenario.world
    rings.append(_line([(w0, v0), (w1, v0), (w1, v1), (w0, v1)], (0.2, 0.2, 0.2, 0.8), kind=1, thickness=1.0))
    goal = {"pose": _pose(float(gx), float(gy)), "size": {"x": 2 * gr, "y": 2 * gr, "z": 2 * gr},
            "color": _color((0.1, 0.35, 0.9, 0.6))}
    world = _entity(ns, "world", 0, {"scenario": str(scenario.name)}, cylinders=zones_disc, lines=rings, spheres=[goal])
    return {"deletions": [], "entities": [world]}


def _path_update(ns: int, lifetime_ns: int, summary: dict, xy: np.ndarray, outcome: int) -> dict:
    rgba = _OUTCOME_COLORS.get(int(outcome), _OUTCOME_COLORS[0])
    sx, sy = summary["start"]
    start = {"pose": _pose(float(sx), float(sy)), "size": {"x": 12.0, "y": 12.0, "z": 12.0}, "color": _color(rgba)}
    meta = {"episode": str(summary["episode"]), "stage": summary["stage"], "outcome": summary["outcome"],
            "steps": str(summary["steps"]), "return": f"{summary['return']:.3f}"}
    ent = _entity(ns, f"{summary['stage']}/{summary['episode']}", lifetime_ns, meta,
                  lines=[_line(np.round(xy, 2).tolist(), rgba)], spheres=[start])
    return {"deletions": [], "entities": [ent]}


# ---------------------------------------------------------------- writer
def _flatten(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in cfg.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = json.dumps(v, default=str)
    return out


def _unflatten(flat: Mapping[str, str]) -> dict:
    out: dict = {}
    for key, text in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        try:
            node[leaf] = json.loads(text)
        except ValueError:
            node[leaf] = text
    return out


def _plain_config(config: Any) -> dict | None:
    if config is None:
        return None
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(config):
            try:
                config = OmegaConf.to_container(config, resolve=True)
            except Exception:  # a missing (???) or unresolvable value: store it unresolved
                config = OmegaConf.to_container(config, resolve=False)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if not isinstance(config, Mapping):
        raise ConfigError(f"the MCAP logger's config must be a mapping, got {type(config).__name__}")
    return dict(config)


@dataclass
class _Partial:
    """A training episode in progress in one env row, carried across collector batches."""

    index: int
    start: tuple[float, float, float]
    parts: list[dict] = field(default_factory=list)


class EpisodeLogger:
    """Write episodes to an MCAP file (``episodes.mcap`` in the run directory).

    Args:
        path: the ``.mcap`` file, or a run directory (``episodes.mcap`` in it); parents are created.
        scenario: the :class:`~pathrl.scenario.Scenario` (drawn on ``/world``, stored as metadata).
        config: the resolved config (a mapping or an OmegaConf node), stored as the ``config`` metadata.
        speed, dt: the env's speed (units/s) and step (s); ``dt`` sets the log times.
        max_turn: the env's bound on ``|action|`` (rad): logged actions are clamped to it,
            as the env applies them. ``None`` logs the action as given.
        train_every: log every k-th training episode (counted in the order episodes start).
        grid_steps: also write ``/step`` messages for ``grid`` episodes (off by default: heavy).
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: bytes after which the writer closes a chunk on its own.

    Call :meth:`log_rollout` with every batch whose episodes should be logged, and
    :meth:`close` at the end (or use the logger as a context manager).

    Examples:
        >>> import tempfile, torch
        >>> from pathrl.env import make_env
        >>> env = make_env("single", "apf_delta", num_envs=4, seed=0, reward_terms=True)
        >>> tmp = tempfile.mkdtemp()
        >>> with EpisodeLogger.from_env(tmp, env) as log:
        ...     ids = log.log_rollout(env.rollout(300, break_when_any_done=False), "eval")
        >>> log_data = read_log(tmp)
        >>> len(log_data.episodes), log_data.recovered
        (4, False)
    """

    def __init__(
        self,
        path: str | os.PathLike,
        scenario,
        config: Any = None,
        *,
        speed: float = 40.0,
        dt: float = 0.25,
        max_turn: float | None = None,
        train_every: int = DEFAULT_TRAIN_EVERY,
        grid_steps: bool = False,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
    ) -> None:
        from mcap.well_known import MessageEncoding, SchemaEncoding
        from mcap.writer import CompressionType, Writer

        if isinstance(train_every, bool) or not isinstance(train_every, int) or train_every < 1:
            raise ConfigError(f"logging.train_every must be a positive integer, got {train_every!r}")
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in kinds:
            raise ConfigError(f"logging.compression must be one of {', '.join(kinds)}, got {compression!r}")
        if not (float(dt) > 0 and math.isfinite(float(dt))):
            raise ConfigError(f"env.dt must be a positive number, got {dt!r}")
        path = Path(path)
        if path.suffix != ".mcap":
            path = path / LOG_NAME
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.scenario = scenario
        self.speed, self.dt = float(speed), float(dt)
        self.max_turn = None if max_turn is None else float(max_turn)
        self.train_every = int(train_every)
        self.grid_steps = bool(grid_steps)
        self.episode_id = 0  #: the id the next logged episode gets
        self.counts = {s: 0 for s in STAGES}  #: episodes seen (started, for train) per stage
        self.logged = {s: 0 for s in STAGES}  #: episodes logged per stage
        self.seconds = 0.0  #: time spent inside log_rollout, s
        self._dt_ns = int(round(self.dt * _NS))
        self._clock = time.time_ns()  # start of the next time window
        self._partial: dict[int, _Partial] = {}
        self._summaries: list[tuple[int, bytes]] = []
        self._closed = False

        self._file = open(path, "wb")
        self._writer = Writer(self._file, chunk_size=int(chunk_size), compression=kinds[compression])
        self._writer.start(profile="", library="pathrl (mcap-python)")
        sid_scene = self._writer.register_schema(
            "foxglove.SceneUpdate", SchemaEncoding.JSONSchema, json.dumps(scene_update_schema(), **_JSON).encode())
        sid_step = self._writer.register_schema("pathrl.Step", SchemaEncoding.JSONSchema, json.dumps(STEP_SCHEMA).encode())
        sid_ep = self._writer.register_schema("pathrl.Episode", SchemaEncoding.JSONSchema, json.dumps(EPISODE_SCHEMA).encode())
        enc = MessageEncoding.JSON
        self._ch = {
            "world": self._writer.register_channel(TOPICS["world"], enc, sid_scene),
            "scene": self._writer.register_channel(TOPICS["scene"], enc, sid_scene),
            "step": self._writer.register_channel(TOPICS["step"], enc, sid_step),
            "episode": self._writer.register_channel(TOPICS["episode"], enc, sid_ep),
        }
        self._writer.add_metadata("pathrl", {
            "format_version": str(FORMAT_VERSION), "speed": repr(self.speed), "dt": repr(self.dt),
            "max_turn": json.dumps(self.max_turn), "train_every": str(self.train_every),
            "grid_steps": json.dumps(self.grid_steps), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "topics": json.dumps(TOPICS),
        })
        self._writer.add_metadata("scenario", {
            "name": str(scenario.name), "zones": json.dumps([list(z) for z in scenario.zones]),
            "goal": json.dumps(list(scenario.goal)), "goal_radius": repr(float(scenario.goal_radius)),
            "start_region": json.dumps(scenario.start_region), "world": json.dumps(scenario.world),
        })
        cfg = _plain_config(config)
        if cfg is not None:
            self._writer.add_metadata("config", _flatten(cfg))
        self._writer.flush()
        atexit.register(self.close)

    @classmethod
    def from_env(cls, path, env, config: Any = None, **kwargs) -> "EpisodeLogger":
        """A logger with ``scenario``, ``speed``, ``dt`` and ``max_turn`` taken from a :class:`PathPlanningEnv`."""
        return cls(path, env.scenario, config, speed=env.speed, dt=env.dt, max_turn=env.max_turn, **kwargs)

    # ---------------------------------------------------------------- public
    def log_rollout(self, td, stage: str, info: Mapping[str, Any] | None = None, steps: bool | None = None) -> list[int]:
        """Log the finished episodes of a ``[N, T]`` (or ``[T]``) rollout; returns their ids.

        ``td`` is a TorchRL tensordict from the env (``env.rollout``) or a collector,
        with ``observation``, ``action``, ``("next", "observation")``,
        ``("next", "reward")``, ``("next", "outcome")``, ``("next", "done")`` and,
        if the env has ``reward_terms=True``, ``("next", "terms", k)``. An episode
        starts where the observation's step count ``t`` is 0 and ends at the first
        ``done`` after it.

        * ``stage="train"``: collector batches. Each row's episode in progress is
          carried to the next call, so an episode that spans batches is logged
          whole; only every ``train_every``-th episode (in the order episodes start)
          is kept, and the others cost no Python work.
        * ``stage="eval"`` / ``"grid"``: the first episode of each row (steps after
          its ``done``, padding or later episodes, are ignored); rows whose episode
          does not finish within ``T`` are not logged. All of them share one time
          window. ``grid`` writes ``/step`` messages only with ``grid_steps=True``.

        ``info`` (JSON-serialisable) is stored in each summary, e.g. ``{"frames": 12000}``.
        ``steps`` overrides whether ``eval``/``grid`` episodes get ``/step`` messages
        (default: ``eval`` yes, ``grid`` only with ``grid_steps=True``).
        The call ends with a flush: its episodes survive a SIGKILL.
        """
        if self._closed:
            raise ConfigError(f"the MCAP log {self.path} is closed")
        if stage not in STAGES:
            raise ConfigError(f"stage must be one of {', '.join(STAGES)}, got {stage!r}")
        t0 = time.perf_counter()
        info = dict(info or {})
        batch = _Batch(td)
        if stage == "train":
            ids = self._log_train(batch, info)
        else:
            ids = self._log_first_episodes(batch, stage, info, steps)
        if ids:
            self._writer.flush()  # closes the chunk of steps and scenes
            # summaries get chunks of their own: the inspector reads them without the steps
            for ns, data in self._summaries:
                self._writer.add_message(self._ch["episode"], ns, data, ns)
            self._summaries.clear()
            self._writer.flush()
        self.seconds += time.perf_counter() - t0
        return ids

    def flush(self) -> None:
        """Write everything logged so far to the file (``log_rollout`` already does)."""
        if not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Finish the file (summary section, footer). Idempotent; also runs at interpreter exit."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "EpisodeLogger":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------- train
    def _log_train(self, b: "_Batch", info: dict) -> list[int]:
        n_rows, T = b.shape
        start = b.t == 0  # [N, T]
        done = b.done
        ids: list[int] = []
        finished: list[tuple[int, int, _Partial, int, int]] = []  # (end index, row, partial, first, last)

        # episodes carried over from the previous batch continue at index 0 of their row
        for row, part in list(self._partial.items()):
            if row >= n_rows or start[row, 0]:  # the row was reset: the carried episode is lost
                del self._partial[row]
                continue
            hits = np.flatnonzero(done[row])
            if hits.size:
                finished.append((int(hits[0]), row, part, 0, int(hits[0])))
                del self._partial[row]
            else:
                part.parts.append(b.slice(row, 0, T - 1))

        # new episodes, numbered in the order they start (time-major, then row)
        ts, rows = np.nonzero(start.T)
        if ts.size:
            seq = self.counts["train"] + np.arange(ts.size)
            self.counts["train"] += int(ts.size)
            keep = (seq % self.train_every) == 0
            if keep.any():
                nxt = b.next_done()
                for t_i, row, index in zip(ts[keep].tolist(), rows[keep].tolist(), seq[keep].tolist()):
                    part = _Partial(index=index, start=b.start_state(row, t_i))
                    end = int(nxt[row, t_i])
                    if end < T:
                        finished.append((end, row, part, t_i, end))
                    else:
                        part.parts.append(b.slice(row, t_i, T - 1))
                        self._partial[row] = part
        finished.sort(key=lambda f: (f[0], f[1]))
        for _, row, part, first, last in finished:
            part.parts.append(b.slice(row, first, last))
            ep = _concat(part.parts)
            window = self._clock
            ids.append(self._write_episode(ep, "train", part.index, row, part.start, window, True, info))
            self._clock = window + (len(ep["reward"]) + 1) * self._dt_ns
        return ids

    # ---------------------------------------------------------------- eval / grid
    def _log_first_episodes(self, b: "_Batch", stage: str, info: dict, steps: bool | None = None) -> list[int]:
        n_rows, T = b.shape
        start = b.t == 0
        has_start = start.any(1)
        first = np.where(has_start, start.argmax(1), 0)
        end = b.next_done()[np.arange(n_rows), first]
        ok = has_start & (end < T)
        rows = np.flatnonzero(ok)
        self.counts[stage] += int(n_rows)
        if rows.size == 0:
            return []
        first, end = first[rows], end[rows]
        # vectorised summaries: returns and path lengths by cumulative sums
        cs_r = np.cumsum(b.reward.astype(np.float64), axis=1)
        seg = np.linalg.norm((b.next_xy - b.xy).astype(np.float64), axis=-1)
        cs_l = np.cumsum(seg, axis=1)

        def span(cs, r, a, e):
            return cs[r, e] - np.where(a > 0, cs[r, np.maximum(a - 1, 0)], 0.0)

        returns = span(cs_r, rows, first, end)
        lengths = span(cs_l, rows, first, end)
        window = self._clock
        steps_max = int((end - first).max()) + 1
        lifetime = (steps_max + 1) * self._dt_ns  # every path of the call stays drawn for the whole window
        with_steps = (stage == "eval" or self.grid_steps) if steps is None else bool(steps)
        self._world(window)
        ids = []
        index0 = self.logged[stage]
        for i, (row, a, e) in enumerate(zip(rows.tolist(), first.tolist(), end.tolist())):
            ep = b.slice(row, a, e) if with_steps else b.slice(row, a, e, xy_only=True)
            ids.append(self._write_episode(
                ep, stage, index0 + i, row, b.start_state(row, a), window, with_steps, info,
                ret=float(returns[i]), length=float(lengths[i]), lifetime=lifetime))
        self._clock = window + lifetime
        return ids

    # ---------------------------------------------------------------- messages
    def _world(self, ns: int) -> None:
        data = json.dumps(_world_update(self.scenario, ns), **_JSON).encode()
        self._writer.add_message(self._ch["world"], ns, data, ns)

    def _write_episode(self, ep: dict, stage: str, index: int, row: int, start, window: int,
                       with_steps: bool, info: dict, ret: float | None = None, length: float | None = None,
                       lifetime: int | None = None) -> int:
        eid = self.episode_id
        self.episode_id += 1
        self.logged[stage] += 1
        n = len(ep["outcome"])
        x0, y0, phi0 = start
        xy = np.concatenate((np.array([[x0, y0]], dtype=np.float32), ep["xy"]), 0)
        if length is None:
            length = float(np.linalg.norm(np.diff(xy.astype(np.float64), axis=0), axis=-1).sum())
        if ret is None:
            ret = float(ep["reward"].astype(np.float64).sum())
        outcome = int(ep["outcome"][-1])
        dt_ns = self._dt_ns
        t_end = window + n * dt_ns
        summary = {
            "episode": eid, "stage": stage, "index": int(index), "row": int(row), "start": [x0, y0], "phi0": phi0,
            "outcome": OUTCOME_NAMES[outcome], "steps": n, "return": ret, "path_length": length,
            "has_steps": bool(with_steps), "t_start": window + dt_ns, "t_end": t_end, "info": info,
        }
        w = self._writer
        if lifetime is None:  # a window of its own: the world, then the path for the episode's duration
            self._world(window)
            lifetime = t_end + dt_ns - window
        scene = _path_update(window, lifetime, summary, xy, outcome)
        w.add_message(self._ch["scene"], window, json.dumps(scene, **_JSON).encode(), window)
        if with_steps:
            ch = self._ch["step"]
            act = ep["action"]
            if self.max_turn is not None:
                act = np.clip(act, -self.max_turn, self.max_turn)
            for k, data in enumerate(_step_messages(eid, stage, self.dt, {**ep, "action": act}), start=1):
                ts = window + k * dt_ns
                w.add_message(ch, ts, data, ts)
        self._summaries.append((t_end, json.dumps(summary, **_JSON).encode()))
        return eid


def _step_messages(eid: int, stage: str, dt: float, ep: dict) -> list[bytes]:
    """The ``/step`` messages of one episode, compact JSON (the same bytes as ``json.dumps``).

    Formatted with one template per episode, about twice as fast as ``json.dumps`` of a
    dict per step; ``float.__repr__`` is what ``json`` writes for a finite float. An
    episode with a NaN or infinite value goes through ``json.dumps`` instead.
    """
    names = list(ep["terms"])
    floats = [ep["xy"][:, 0], ep["xy"][:, 1], ep["phi"], ep["action"], ep["reward"], *(ep["terms"][k] for k in names)]
    cols = [c.tolist() for c in floats]
    n = len(cols[0])
    flags = [[("false", "true")[bool(v)] for v in ep[k].tolist()] for k in ("done", "terminated", "truncated")]
    outcome = ep["outcome"].tolist()
    if all(np.isfinite(c).all() for c in floats):
        terms = ",".join(f"{json.dumps(k)}:%r" for k in names)
        tmpl = (f'{{"episode":{int(eid)},"stage":{json.dumps(stage)},"step":%d,"time":%r,"x":%r,"y":%r,"phi":%r,'
                f'"action":%r,"reward":%r,"terms":{{{terms}}},"outcome":%d,"done":%s,"terminated":%s,"truncated":%s}}')
        return [(tmpl % (k + 1, (k + 1) * dt, *(c[k] for c in cols), outcome[k], flags[0][k], flags[1][k],
                         flags[2][k])).encode() for k in range(n)]
    out = []
    for k in range(n):
        x, y, phi, a, r, *tv = (c[k] for c in cols)
        msg = {"episode": int(eid), "stage": stage, "step": k + 1, "time": (k + 1) * dt, "x": x, "y": y, "phi": phi,
               "action": a, "reward": r, "terms": dict(zip(names, tv)), "outcome": outcome[k],
               "done": flags[0][k] == "true", "terminated": flags[1][k] == "true", "truncated": flags[2][k] == "true"}
        out.append(json.dumps(msg, **_JSON).encode())
    return out


def _concat(parts: list[dict]) -> dict:
    if len(parts) == 1:
        return parts[0]
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0] if k != "terms"}
    out["terms"] = {k: np.concatenate([p["terms"][k] for p in parts]) for k in parts[0]["terms"]}
    return out


class _Batch:
    """The arrays of one ``[N, T]`` rollout as numpy, converted once and only when needed."""

    def __init__(self, td) -> None:
        if td.batch_dims == 1:
            td = td.unsqueeze(0)
        if td.batch_dims != 2:
            raise ConfigError(f"log_rollout takes a [N, T] or [T] tensordict, got batch size {list(td.batch_size)}")
        self.td = td
        self.shape = tuple(td.batch_size)
        try:
            self.t = _np(td.get("observation")[..., 3])
            self.done = _np(td.get(("next", "done"))).reshape(self.shape).astype(bool)
        except KeyError as err:
            raise ConfigError(f"log_rollout needs the key {err} in the rollout") from None
        self._cache: dict[str, Any] = {}
        self._next_done = None

    def next_done(self) -> np.ndarray:
        """``[N, T]``: index of the first ``done`` at or after each step (``T`` if none)."""
        if self._next_done is None:
            T = self.shape[1]
            idx = np.where(self.done, np.arange(T), T)
            self._next_done = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
        return self._next_done

    def _get(self, name: str) -> Any:
        if name not in self._cache:
            td = self.td
            shape = self.shape
            if name == "obs":
                v = _np(td.get("observation"))
            elif name == "next_obs":
                v = _np(td.get(("next", "observation")))
            elif name == "action":
                v = _np(td.get("action")).reshape(shape)
            elif name == "reward":
                v = _np(td.get(("next", "reward"))).reshape(shape)
            elif name == "outcome":
                v = _np(td.get(("next", "outcome"))).reshape(shape)
            elif name in ("terminated", "truncated"):
                v = td.get(("next", name), None)
                v = self.done if v is None else _np(v).reshape(shape).astype(bool)
            elif name == "terms":
                terms = td.get(("next", "terms"), None)
                v = {} if terms is None else {k: _np(terms.get(k)).reshape(shape) for k in terms.keys()}
            else:  # pragma: no cover
                raise KeyError(name)
            self._cache[name] = v
        return self._cache[name]

    @property
    def reward(self) -> np.ndarray:
        return self._get("reward")

    @property
    def xy(self) -> np.ndarray:
        return self._get("obs")[..., :2]

    @property
    def next_xy(self) -> np.ndarray:
        return self._get("next_obs")[..., :2]

    def start_state(self, row: int, i: int) -> tuple[float, float, float]:
        x, y, phi = self._get("obs")[row, i, :3].tolist()
        return x, y, phi

    def slice(self, row: int, a: int, e: int, xy_only: bool = False) -> dict:
        """Copies of the steps ``a..e`` (inclusive) of one row (a collector may reuse its buffers)."""
        s = slice(a, e + 1)
        nxt = self._get("next_obs")[row, s]
        out = {"xy": nxt[:, :2].copy(), "outcome": self._get("outcome")[row, s].copy()}
        if xy_only:
            return out
        out.update(phi=nxt[:, 2].copy(), action=self._get("action")[row, s].copy(),
                   reward=self._get("reward")[row, s].copy(), done=self.done[row, s].copy(),
                   terminated=self._get("terminated")[row, s].copy(), truncated=self._get("truncated")[row, s].copy(),
                   terms={k: v[row, s].copy() for k, v in self._get("terms").items()})
        return out


def _np(t) -> np.ndarray:
    return t.detach().cpu().numpy()


# ---------------------------------------------------------------- reader
_MAGIC = b"\x89MCAP0\r\n"


def resolve_log_path(path: str | os.PathLike) -> Path:
    """The ``.mcap`` file of a run directory or file path; :class:`ConfigError` if it is missing or empty."""
    p = Path(path)
    if p.is_dir():
        if not (p / LOG_NAME).exists():
            raise ConfigError(f"{p} is a directory without {LOG_NAME} (give a run directory or an .mcap file)")
        p = p / LOG_NAME
    if not p.exists():
        raise ConfigError(f"{p}: no such file or run directory")
    if not p.is_file():
        raise ConfigError(f"{p} is not a regular file")
    size = p.stat().st_size
    if size == 0:
        raise ConfigError(f"{p} is empty (0 bytes): not an MCAP log")
    with open(p, "rb") as f:
        head = f.read(len(_MAGIC))
    if head != _MAGIC:
        raise ConfigError(f"{p} is not an MCAP file (it does not start with the MCAP magic bytes)")
    return p


@dataclass
class _ChunkRef:
    offset: int  # file offset of the chunk record (its opcode byte)
    length: int  # length of the whole record, header included
    start: int
    end: int
    channels: set[int] | None  # channel ids with messages in it; None: unknown


class _Scan:
    """The chunks and metadata of one log file: from its summary section, else by a linear pass.

    A finished file is read through its summary section (chunk indexes say which
    channels and times each chunk holds, so unneeded chunks are never read). A file
    without one (a writer killed before ``finish()``) is scanned record by record up
    to the first incomplete record, as a non-seeking reader would.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.f = open(path, "rb")
        self.size = os.fstat(self.f.fileno()).st_size
        self.channels: dict[int, str] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.chunks: list[_ChunkRef] = []
        self.complete = False
        self.error: str | None = None
        try:
            self._from_summary()
        except Exception:  # no footer / summary: a cut file
            self.channels, self.metadata, self.chunks = {}, {}, []
            self._linear()

    def close(self) -> None:
        self.f.close()

    def _from_summary(self) -> None:
        from mcap.reader import SeekingReader

        reader = SeekingReader(self.f)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("no summary section")
        self.channels = {cid: ch.topic for cid, ch in summary.channels.items()}
        for ix in summary.chunk_indexes:
            self.chunks.append(_ChunkRef(ix.chunk_start_offset, ix.chunk_length, ix.message_start_time,
                                         ix.message_end_time, set(ix.message_index_offsets)))
        for md in reader.iter_metadata():
            self.metadata[md.name] = dict(md.metadata)
        self.complete = True

    def _linear(self) -> None:
        from io import BytesIO

        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Channel, Metadata

        f, size = self.f, self.size
        f.seek(len(_MAGIC))
        last: _ChunkRef | None = None
        while True:
            pos = f.tell()
            hdr = f.read(9)
            if len(hdr) < 9 or pos + 9 + struct.unpack("<BQ", hdr)[1] > size:
                self.error = (f"the file ends inside a record at byte {pos} of {size}" if hdr
                              else f"the file ends after {size} bytes without a footer")
                if last is not None:  # the cut may have taken some of its message indexes
                    last.channels = None
                return
            op, length = struct.unpack("<BQ", hdr)
            if op == Opcode.CHUNK:
                start, end = struct.unpack("<QQ", f.read(16))
                last = _ChunkRef(pos, 9 + length, start, end, set())
                self.chunks.append(last)
                f.seek(pos + 9 + length)
                continue
            if op == Opcode.MESSAGE_INDEX and last is not None:
                (cid,) = struct.unpack("<H", f.read(2))
                last.channels.add(cid)
                f.seek(pos + 9 + length)
                continue
            last = None
            if op == Opcode.FOOTER:
                self.complete = True
                return
            if op in (Opcode.METADATA, Opcode.CHANNEL):
                stream = ReadDataStream(BytesIO(f.read(length)))
                if op == Opcode.METADATA:
                    md = Metadata.read(stream)
                    self.metadata[md.name] = dict(md.metadata)
                else:
                    ch = Channel.read(stream)
                    self.channels[ch.id] = ch.topic
            f.seek(pos + 9 + length)

    def _chunks(self, topics: set[str], windows: list[tuple[int, int]] | None) -> Iterator[bytes]:
        """The decompressed records of each chunk that may hold messages on ``topics`` within ``windows``."""
        for ref in self.chunks:
            # without message indexes (or with some cut off) a chunk may hold anything: decode it
            known = bool(ref.channels) and ref.channels <= set(self.channels)
            if known:
                if not {self.channels[c] for c in ref.channels} & topics:
                    continue
                if windows is not None and not any(a <= ref.end and ref.start <= b for a, b in windows):
                    continue
            try:
                self.f.seek(ref.offset)
                raw = self.f.read(ref.length)
                yield _chunk_records(raw)
            except Exception as err:  # a damaged chunk: keep what came before it
                self.error = f"the chunk at byte {ref.offset} is damaged ({type(err).__name__}: {err})"
                self.complete = False
                return

    def messages(self, topics: set[str], windows: list[tuple[int, int]] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """``(topic, log_time, data)`` of the wanted topics, in file order, reading only chunks that may hold them."""
        for data in self._chunks(topics, windows):
            pos, n = 0, len(data)
            while pos + 9 <= n:
                op, length = _HEADER.unpack_from(data, pos)
                body, pos = pos + 9, pos + 9 + length
                if op == _OP_MESSAGE:
                    cid, _, log_time = _MESSAGE.unpack_from(data, body)
                    topic = self.channels.get(cid)
                    if topic in topics:
                        yield topic, log_time, data[body + _MESSAGE_HEAD : pos]
                elif op == _OP_CHANNEL:
                    cid, _, tlen = _CHANNEL.unpack_from(data, body)
                    self.channels[cid] = data[body + 8 : body + 8 + tlen].decode()

    def find(self, topic: str, prefixes: dict[bytes, int], windows: list[tuple[int, int]]) -> Iterator[tuple[int, bytes]]:
        """``(key, data)`` of the messages on ``topic`` whose data starts with one of ``prefixes``.

        Searches each chunk's bytes for the prefixes (C speed) instead of walking its
        records: how one episode's steps are found among thousands that share a time window.
        """
        cids = {c for c, t in self.channels.items() if t == topic}
        for data in self._chunks({topic}, windows):
            for prefix, key in prefixes.items():
                at = data.find(prefix)
                while at >= 0:
                    rec = at - 9 - _MESSAGE_HEAD
                    if rec >= 0 and data[rec] == _OP_MESSAGE:
                        (length,) = struct.unpack_from("<Q", data, rec + 1)
                        (cid,) = struct.unpack_from("<H", data, rec + 9)
                        if cid in cids:
                            yield key, data[at : rec + 9 + length]
                    at = data.find(prefix, at + 1)


_HEADER = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQ")  # channel id, sequence, log time (then publish time, data)
_MESSAGE_HEAD = 2 + 4 + 8 + 8
_CHANNEL = struct.Struct("<HHI")  # id, schema id, topic length
_OP_MESSAGE, _OP_CHANNEL = 0x05, 0x04


def _chunk_records(raw: bytes) -> bytes:
    """The records inside one chunk record (opcode and length included), decompressed and CRC-checked."""
    import zlib

    op, length = _HEADER.unpack_from(raw, 0)
    if op != 0x06 or len(raw) != 9 + length:
        raise ValueError("not a whole chunk record")
    _, _, usize, crc, clen = struct.unpack_from("<QQQII", raw, 9)
    compression = raw[9 + 32 : 9 + 32 + clen].decode()
    at = 9 + 32 + clen
    (dlen,) = struct.unpack_from("<Q", raw, at)
    body = raw[at + 8 : at + 8 + dlen]
    if len(body) != dlen:
        raise ValueError("chunk data cut short")
    if compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(body, max_output_size=usize)
    elif compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(body)
    elif compression == "":
        data = body
    else:
        raise ValueError(f"unsupported chunk compression {compression!r}")
    if len(data) != usize or (crc and zlib.crc32(data) != crc):
        raise ValueError("chunk CRC mismatch")
    return data


@dataclass
class LogData:
    """What :func:`read_log` found in a log.

    Attributes:
        path: the file read.
        episodes: episode summaries (``/episode`` messages), by episode id.
        steps: ``{episode id: [step message, ...]}`` for the episodes whose steps were read.
        scenes: ``{episode id: [[x, y], ...]}``, each path as drawn on ``/scene`` (start included).
        metadata: MCAP metadata records by name (string values, as stored).
        recovered: the file was not finished (no footer) or is damaged; what came before the damage was read.
        notice: one line saying what was recovered, when ``recovered``.
        dropped: episodes whose steps were written but whose summary was lost in the cut.
    """

    path: Path
    episodes: list[dict]
    steps: dict[int, list[dict]]
    scenes: dict[int, list[list[float]]]
    metadata: dict[str, dict[str, str]]
    recovered: bool
    notice: str | None = None
    dropped: int = 0

    @property
    def config(self) -> dict | None:
        """The resolved config, nested back from the ``config`` metadata."""
        md = self.metadata.get("config")
        return None if md is None else _unflatten(md)

    @property
    def scenario(self) -> dict | None:
        """The scenario: ``name``, ``zones`` ``[[cx, cy, r], ...]``, ``goal``, ``goal_radius``, ``start_region``, ``world``."""
        md = self.metadata.get("scenario")
        return None if md is None else {k: (v if k == "name" else json.loads(v)) for k, v in md.items()}

    @property
    def settings(self) -> dict:
        """The logger's settings (``speed``, ``dt``, ``train_every``, ...)."""
        out = {}
        for k, v in self.metadata.get("pathrl", {}).items():
            try:
                out[k] = json.loads(v)
            except ValueError:
                out[k] = v
        return out

    def episode(self, eid: int) -> dict:
        """The summary of episode ``eid``; :class:`ConfigError` if it is not in the log."""
        for ep in self.episodes:
            if ep["episode"] == eid:
                return ep
        ids = [e["episode"] for e in self.episodes]
        span = f"ids {min(ids)}-{max(ids)}" if ids else "no episodes"
        raise ConfigError(f"episode {eid} is not in {self.path} ({span})")

    def path_xy(self, eid: int) -> np.ndarray:
        """``[steps + 1, 2]`` positions of episode ``eid``, start included (from ``/step``, else ``/scene``)."""
        ep = self.episode(eid)
        if eid in self.steps:
            pts = [ep["start"]] + [[s["x"], s["y"]] for s in self.steps[eid]]
            return np.asarray(pts, dtype=np.float64)
        if eid in self.scenes:
            return np.asarray(self.scenes[eid], dtype=np.float64)
        raise ConfigError(f"the path of episode {eid} was not read from {self.path}")


def read_log(path: str | os.PathLike, steps: bool | Iterable[int] = True, scenes: bool | Iterable[int] | None = None) -> LogData:
    """Read a pathrl MCAP log (a run directory or an ``.mcap`` file), tolerating a cut file.

    Args:
        path: run directory (its ``episodes.mcap``) or ``.mcap`` file.
        steps: ``True`` reads every ``/step`` message, ``False`` none (summaries only: fast),
            or an iterable of episode ids whose steps to read.
        scenes: the same for the paths drawn on ``/scene``; by default every path with
            ``steps=True``, none with ``False``, and with a list of ids the paths of those
            that have no ``/step`` messages (grid episodes), so that :meth:`LogData.path_xy`
            works for every episode asked for.

    A file without a footer (the writer was killed) or with a damaged chunk is read up
    to the last complete chunk: ``recovered`` is set and ``notice`` says how many
    episodes were recovered. A missing, empty or non-MCAP file raises :class:`ConfigError`.
    """
    p = resolve_log_path(path)
    scan = _Scan(p)
    episodes: list[dict] = []
    step_msgs: dict[int, list[dict]] = {}
    scene_xy: dict[int, list[list[float]]] = {}

    def take_scene(data: bytes, ids: set[int] | None) -> None:
        for ent in json.loads(data)["entities"]:
            meta = {kv["key"]: kv["value"] for kv in ent["metadata"]}
            eid = int(meta.get("episode", -1))
            if eid >= 0 and (ids is None or eid in ids) and ent["lines"]:
                scene_xy[eid] = [[pt["x"], pt["y"]] for pt in ent["lines"][0]["points"]]

    try:
        if steps is True or scenes is True:  # one pass over everything
            topics = {TOPICS["episode"], TOPICS["step"], TOPICS["scene"]}
            for topic, _, data in scan.messages(topics):
                if topic == TOPICS["episode"]:
                    episodes.append(json.loads(data))
                elif topic == TOPICS["step"] and steps is True:
                    s = json.loads(data)
                    step_msgs.setdefault(s["episode"], []).append(s)
                elif topic == TOPICS["scene"] and scenes is not False:
                    take_scene(data, None if scenes in (True, None) else {int(i) for i in scenes})
            if steps not in (True, False):
                keep = {int(i) for i in steps}
                step_msgs = {k: v for k, v in step_msgs.items() if k in keep}
        else:
            episodes = [json.loads(data) for _, _, data in scan.messages({TOPICS["episode"]})]
            want_steps = set() if steps is False else {int(i) for i in steps}
            by_id = {e["episode"]: e for e in episodes}
            if scenes is None:
                want_scenes = {i for i in want_steps if i in by_id and not by_id[i]["has_steps"]}
            else:
                want_scenes = set() if scenes is False else {int(i) for i in scenes}
            dt_ns = int(round(float(scan.metadata.get("pathrl", {}).get("dt", "0.25")) * _NS))

            def windows(ids):
                return [(by_id[i]["t_start"] - dt_ns, by_id[i]["t_end"]) for i in sorted(ids) if i in by_id]

            stepped = {i for i in want_steps if i in by_id and by_id[i]["has_steps"]}
            if stepped:
                prefixes = {b'{"episode":%d,' % i: i for i in stepped}
                for eid, data in scan.find(TOPICS["step"], prefixes, windows(stepped)):
                    step_msgs.setdefault(eid, []).append(json.loads(data))
            if want_scenes and windows(want_scenes):
                for _, _, data in scan.messages({TOPICS["scene"]}, windows(want_scenes)):
                    take_scene(data, want_scenes)
    finally:
        scan.close()

    if scan.complete and "pathrl" not in scan.metadata and not episodes:
        raise ConfigError(f"{p} is an MCAP file but not a pathrl episode log (no pathrl metadata, no /episode messages)")
    episodes.sort(key=lambda e: e["episode"])
    known = {e["episode"] for e in episodes}
    dropped = len(set(step_msgs) - known)
    step_msgs = {k: v for k, v in step_msgs.items() if k in known}
    scene_xy = {k: v for k, v in scene_xy.items() if k in known}
    for v in step_msgs.values():
        v.sort(key=lambda s: s["step"])
    recovered = not scan.complete
    notice = None
    if recovered:
        notice = (f"recovered {len(episodes)} episode{'s' if len(episodes) != 1 else ''} from a truncated file {p}"
                  f" ({scan.error})")
        if dropped:
            notice += f"; {dropped} partly written episode{'s' if dropped != 1 else ''} dropped"
    return LogData(p, episodes, step_msgs, scene_xy, scan.metadata, recovered, notice, dropped)
