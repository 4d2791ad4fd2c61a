"""What an episode log holds (SPEC section 9, ``docs/mcap.md``): topics, schemas, names, constants.

A run directory's ``episodes.mcap`` holds JSON messages with ``jsonschema``
schemas on four topics:

* ``/step`` (``pathrl.Step``, :data:`STEP_SCHEMA`): one message per step of a
  logged episode: the episode id and stage, the step number ``step`` (1..steps),
  the simulated time ``time`` since the episode began (s), the state after the
  step ``x, y, phi`` (rad), the applied ``action`` (rad), the ``reward`` and each
  of its ``terms``, the ``outcome`` code (:class:`pathrl.outcomes.Outcome`, SPEC
  section 3) and the ``done``, ``terminated``, ``truncated`` flags.
* ``/episode`` (``pathrl.Episode``, :data:`EPISODE_SCHEMA`): one summary per
  logged episode: ``episode`` (id), ``stage`` (``train``, ``eval``, ``grid``),
  ``index`` (its ordinal among the stage's episodes), ``row`` (the env row),
  ``start`` ``[x, y]``, ``phi0``, ``outcome`` (name), ``steps``, ``return``,
  ``path_length``, ``has_steps``, its time window and ``info`` (whatever the
  caller passed as ``info``).
* ``/scene`` (``foxglove.SceneUpdate``, :func:`scene_update_schema`): each
  episode's path as a line strip and its start as a sphere, coloured by outcome
  (:mod:`pathrl.mcap.scene`).
* ``/world`` (``foxglove.SceneUpdate``): the zones (discs and circles) and the
  goal, sent at the start of every time window.

Metadata records: ``pathrl`` (format version, speed, dt, train_every, ...),
``scenario``, ``config`` (the resolved config, flattened to dotted keys with
JSON values; :func:`pathrl.mcap.read_log` nests it back) and ``part`` (which part
of the log the file is, :func:`part_path`).

A resumed run's log is one log in parts (``docs/mcap.md``, "Resumed runs: one log
in parts"): ``episodes.mcap``, then ``episodes.part1.mcap``, ``episodes.part2.mcap``, ...

This module imports neither torch nor the ``mcap`` library: reading a log
(``python -m pathrl.inspect``) stays light.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from glob import escape as glob_escape
from pathlib import Path

from pathrl.outcomes import NAMES as OUTCOME_NAMES

__all__ = [
    "EPISODE_SCHEMA",
    "FORMAT_VERSION",
    "LOG_NAME",
    "OUTCOME_NAMES",
    "STAGES",
    "STEP_SCHEMA",
    "TERM_NAMES",
    "TOPICS",
    "WRITER_CHANNELS",
    "existing_parts",
    "part_number",
    "part_path",
    "scene_update_schema",
]

# The same as pathrl.rewards.TERM_NAMES (tests/test_mcap.py checks it), written out so that
# reading a log does not import torch. OUTCOME_NAMES is pathrl.outcomes.NAMES (SPEC section 3).
TERM_NAMES = ("attractive", "repulsive", "energy", "step", "terminal")

STAGES = ("train", "eval", "grid")
TOPICS = {"step": "/step", "episode": "/episode", "scene": "/scene", "world": "/world"}
# the channel ids pathrl's writer gives its topics (registered in this order; the reader assumes them for the
# messages of a damaged log whose channel records were lost)
WRITER_CHANNELS = {1: TOPICS["world"], 2: TOPICS["scene"], 3: TOPICS["step"], 4: TOPICS["episode"]}
LOG_NAME = "episodes.mcap"
FORMAT_VERSION = 1


def part_path(base: Path, k: int) -> Path:
    """Part ``k`` of the log whose first part is ``base``: ``base`` itself for 0, else ``<stem>.part<k>.mcap``."""
    return base if k == 0 else base.with_name(f"{base.stem}.part{int(k)}{base.suffix}")


def part_number(base: Path, path: Path) -> int | None:
    """``k`` if ``path`` is part ``k`` of the log whose first part is ``base`` (:func:`part_path`), else None."""
    if path.parent != base.parent:
        return None
    if path.name == base.name:
        return 0
    m = re.fullmatch(re.escape(base.stem) + r"\.part([1-9][0-9]*)" + re.escape(base.suffix), path.name)
    return int(m.group(1)) if m else None


def existing_parts(base: Path) -> dict[int, Path]:
    """The parts of the log whose first part is ``base`` that exist on disk, by part number (any gaps kept)."""
    found = {0: base} if base.exists() else {}
    for p in base.parent.glob(f"{glob_escape(base.stem)}.part*{glob_escape(base.suffix)}"):
        k = part_number(base, p)
        if k:
            found[k] = p
    return dict(sorted(found.items()))


#: keyword arguments of ``json.dumps`` for every message: compact, NaN allowed
JSON = {"separators": (",", ":"), "allow_nan": True}
#: log times are nanoseconds
NS = 1_000_000_000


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
        "arrows": _object(
            "foxglove.ArrowPrimitive",
            {
                "pose": pose,
                "shaft_length": num,
                "shaft_diameter": num,
                "head_length": num,
                "head_diameter": num,
                "color": color,
            },
        ),
        "cubes": _object("foxglove.CubePrimitive", {"pose": pose, "size": vec3, "color": color}),
        "spheres": _object("foxglove.SpherePrimitive", {"pose": pose, "size": vec3, "color": color}),
        "cylinders": _object(
            "foxglove.CylinderPrimitive",
            {"pose": pose, "size": vec3, "bottom_scale": num, "top_scale": num, "color": color},
        ),
        "lines": _object(
            "foxglove.LinePrimitive",
            {
                "type": _enum("foxglove.LineType", ("LINE_STRIP", "LINE_LOOP", "LINE_LIST")),
                "pose": pose,
                "thickness": num,
                "scale_invariant": boolean,
                "points": _array(point3),
                "color": color,
                "colors": colors,
                "indices": indices,
            },
        ),
        "triangles": _object(
            "foxglove.TriangleListPrimitive",
            {"pose": pose, "points": _array(point3), "color": color, "colors": colors, "indices": indices},
        ),
        "texts": _object(
            "foxglove.TextPrimitive",
            {
                "pose": pose,
                "billboard": boolean,
                "font_size": num,
                "scale_invariant": boolean,
                "color": color,
                "text": string,
            },
        ),
        "models": _object(
            "foxglove.ModelPrimitive",
            {
                "pose": pose,
                "scale": vec3,
                "color": color,
                "override_color": boolean,
                "url": string,
                "media_type": string,
                "data": {"type": "string", "contentEncoding": "base64"},
            },
        ),
    }
    entity = _object(
        "foxglove.SceneEntity",
        {
            "timestamp": stamp,
            "frame_id": string,
            "id": string,
            "lifetime": duration,
            "frame_locked": boolean,
            "metadata": _array(_object("foxglove.KeyValuePair", _props("key value", "string"))),
            **{k: _array(v) for k, v in prims.items()},
        },
    )
    deletion = _object(
        "foxglove.SceneEntityDeletion",
        {"timestamp": stamp, "type": _enum("foxglove.SceneEntityDeletionType", ("MATCHING_ID", "ALL")), "id": string},
    )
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
        "x": {"type": "number"},
        "y": {"type": "number"},
        "phi": {"type": "number", "description": "heading after the step, rad, in (-pi, pi]"},
        "action": {"type": "number", "description": "applied heading change, rad"},
        "reward": {"type": "number"},
        "terms": {
            "type": "object",
            "additionalProperties": {"type": "number"},
            "properties": {k: {"type": "number"} for k in TERM_NAMES},
        },
        "outcome": {
            "type": "integer",
            "minimum": 0,
            "maximum": len(OUTCOME_NAMES) - 1,
            "description": "0 running, 1 success, 2 collision, 3 out_of_bounds, 4 timeout",
        },
        "done": {"type": "boolean"},
        "terminated": {"type": "boolean"},
        "truncated": {"type": "boolean"},
    },
    "required": [
        "episode",
        "stage",
        "step",
        "time",
        "x",
        "y",
        "phi",
        "action",
        "reward",
        "terms",
        "outcome",
        "done",
        "terminated",
        "truncated",
    ],
}
EPISODE_SCHEMA = {
    "title": "pathrl.Episode",
    "description": "Summary of one logged episode",
    "type": "object",
    "properties": {
        "episode": {"type": "integer", "minimum": 0},
        "stage": _STAGE,
        "index": {
            "type": "integer",
            "minimum": 0,
            "description": "train: ordinal among all training episodes started, logged or not; "
            "eval, grid: ordinal among the stage's logged episodes",
        },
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
    "required": [
        "episode",
        "stage",
        "index",
        "row",
        "start",
        "phi0",
        "outcome",
        "steps",
        "return",
        "path_length",
        "has_steps",
        "t_start",
        "t_end",
        "info",
    ],
}
