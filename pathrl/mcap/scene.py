"""The Foxglove ``SceneUpdate`` messages of an episode log (``docs/mcap.md``, "Open a run's log in Foxglove").

* :func:`world_update` (``/world``): the zones as red discs and rings, the goal
  as a blue disc and sphere, the start square and the world box as grey outlines.
* :func:`path_update` (``/scene``): one episode's path as a line strip and its
  start as a sphere, coloured by outcome with the project's one palette
  (:data:`pathrl.outcomes.PALETTE`, the colours of every figure).

Everything is in the ``world`` frame, in the scenario's units, at ``z = 0``.

Examples:
    >>> from pathrl.outcomes import rgba
    >>> ent = path_update(0, 10, {"episode": 3, "stage": "eval", "start": [1.0, 2.0], "outcome": "collision",
    ...                           "steps": 1, "return": -1.0}, [[1.0, 2.0], [3.0, 4.0]], 2)["entities"][0]
    >>> ent["id"], ent["lines"][0]["color"] == color(rgba("collision"))
    ('eval/3', True)
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from pathrl.mcap.schema import JSON, NS
from pathrl.outcomes import NAMES, rgba

__all__ = ["OUTCOME_RGBA", "color", "path_update", "path_update_bytes", "points_texts", "world_update"]

#: ``(r, g, b, a)`` by outcome code (running, success, collision, out_of_bounds, timeout), from PALETTE
OUTCOME_RGBA = {code: rgba(name) for code, name in enumerate(NAMES)}
_ZONE = (0.85, 0.15, 0.15)
_GOAL = (0.1, 0.35, 0.9)
_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def _stamp(ns: int) -> dict:
    return {"sec": int(ns // NS), "nsec": int(ns % NS)}


def color(rgba_: Sequence[float]) -> dict:
    """``(r, g, b, a)`` -> ``foxglove.Color``."""
    r, g, b, a = rgba_
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(x: float, y: float, z: float = 0.0) -> dict:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _entity(ns: int, ident: str, lifetime_ns: int, metadata: Mapping[str, str] | None = None, **prims) -> dict:
    out = {
        "timestamp": _stamp(ns),
        "frame_id": "world",
        "id": ident,
        "lifetime": _stamp(lifetime_ns),
        "frame_locked": False,
        "metadata": [{"key": k, "value": v} for k, v in (metadata or {}).items()],
    }
    for k in _PRIMITIVES:
        out[k] = prims.get(k, [])
    return out


def _line(points_xy: Iterable[Sequence[float]], rgba_, kind: int = 0, thickness: float = 2.0) -> dict:
    return {
        "type": kind,
        "pose": _IDENTITY,
        "thickness": thickness,
        "scale_invariant": True,
        "points": [{"x": x, "y": y, "z": 0.0} for x, y in points_xy],
        "color": color(rgba_),
        "colors": [],
        "indices": [],
    }


def _circle(cx: float, cy: float, r: float, n: int = 72) -> list[tuple[float, float]]:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return list(zip((cx + r * np.cos(a)).round(3).tolist(), (cy + r * np.sin(a)).round(3).tolist()))


def world_update(scenario, ns: int) -> dict:
    """The ``/world`` message at log time ``ns``: zones, goal, start square and world box of ``scenario``."""
    zones_disc = [
        {
            "pose": _pose(float(cx), float(cy), -0.5),
            "size": {"x": 2 * r, "y": 2 * r, "z": 1.0},
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": color((*_ZONE, 0.25)),
        }
        for cx, cy, r in scenario.zones
    ]
    rings = [_line(_circle(cx, cy, r), (*_ZONE, 1.0), kind=1) for cx, cy, r in scenario.zones]
    gx, gy = scenario.goal
    gr = float(scenario.goal_radius)
    rings.append(_line(_circle(gx, gy, gr, 36), (*_GOAL, 1.0), kind=1))
    (x0, x1), (y0, y1) = scenario.start_region
    rings.append(_line([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], (0.5, 0.5, 0.5, 0.6), kind=1, thickness=1.0))
    (w0, w1), (v0, v1) = scenario.world
    rings.append(_line([(w0, v0), (w1, v0), (w1, v1), (w0, v1)], (0.2, 0.2, 0.2, 0.8), kind=1, thickness=1.0))
    goal = {
        "pose": _pose(float(gx), float(gy)),
        "size": {"x": 2 * gr, "y": 2 * gr, "z": 2 * gr},
        "color": color((*_GOAL, 0.6)),
    }
    world = _entity(ns, "world", 0, {"scenario": str(scenario.name)}, cylinders=zones_disc, lines=rings, spheres=[goal])
    return {"deletions": [], "entities": [world]}


def path_update(ns: int, lifetime_ns: int, summary: Mapping, xy, outcome: int) -> dict:
    """The ``/scene`` message of one episode: its path ``xy`` ``[steps + 1, 2]`` (start included) and start.

    ``summary`` is the episode's ``/episode`` message (id, stage, start, outcome, steps, return:
    the entity's id and metadata); ``outcome`` its code, which picks the colour.
    """
    rgba_ = OUTCOME_RGBA.get(int(outcome), OUTCOME_RGBA[0])
    sx, sy = summary["start"]
    start = {"pose": _pose(float(sx), float(sy)), "size": {"x": 12.0, "y": 12.0, "z": 12.0}, "color": color(rgba_)}
    meta = {
        "episode": str(summary["episode"]),
        "stage": summary["stage"],
        "outcome": summary["outcome"],
        "steps": str(summary["steps"]),
        "return": f"{summary['return']:.3f}",
    }
    ent = _entity(
        ns,
        f"{summary['stage']}/{summary['episode']}",
        lifetime_ns,
        meta,
        lines=[_line(np.round(np.asarray(xy, dtype=np.float64), 2).tolist(), rgba_)],  # to 0.01, in float64
        spheres=[start],
    )
    return {"deletions": [], "entities": [ent]}


_POINT = '{"x":%r,"y":%r,"z":0.0}'
_POINT_TEXT = '{"x":%s,"y":%s,"z":0.0}'
_HUNDREDTHS = 100_000  # the table below covers -1000.00 ... 1000.00 (the world box and a step beyond it)
_TEXT: list = []  # repr(k / 100) for k in -_HUNDREDTHS ... _HUNDREDTHS, built at the first path


def _rounded_text(pts: np.ndarray) -> list[str] | None:
    """``repr`` of each value of ``np.round(pts, 2)`` (float64), flat, by table: numpy rounds as
    ``rint(x * 100) / 100``, and that float is ``k / 100`` for the integer ``k = rint(x * 100)``, so its ``repr`` is
    the table's (``-0.0`` where ``k`` is a negative zero). None where a value is beyond the table (then each is
    formatted)."""
    k = np.rint(pts.ravel() * 100.0)
    if k.size and float(np.abs(k).max()) > _HUNDREDTHS:
        return None
    if not _TEXT:
        _TEXT.append(np.array([repr(i / 100) for i in range(-_HUNDREDTHS, _HUNDREDTHS + 1)], dtype=object))
    out = _TEXT[0][k.astype(np.int64) + _HUNDREDTHS]
    negative_zero = (k == 0) & np.signbit(k)
    if negative_zero.any():
        out[negative_zero] = "-0.0"
    return out.tolist()


_TABLE_BYTES: list = []  # _TEXT as ASCII rows ([rows, 8] uint8) and their lengths, "-0.0" the last row
_POINT_PIECES = (b'{"x":', b',"y":', b',"z":0.0}')


def _table_bytes() -> tuple[np.ndarray, np.ndarray]:
    """``repr(k / 100)`` for ``k`` in ``-_HUNDREDTHS ... _HUNDREDTHS`` as ASCII rows ``[rows, 8]`` (NUL-padded) and
    their lengths, then ``-0.0``; built once a process from the digits of ``k``: ``repr`` of such a float is its
    shortest round-trip decimal, the integer part, a point and the hundredths without a trailing zero (one digit
    at least; tests/test_mcap_bulk.py compares every row with ``repr``)."""
    if not _TABLE_BYTES:
        k = np.arange(-_HUNDREDTHS, _HUNDREDTHS + 1)
        a = np.abs(k)
        whole, cents = a // 100, a % 100
        digits = np.maximum(1, np.floor(np.log10(np.maximum(whole, 1))).astype(np.int64) + 1)
        width = int(digits.max())
        rows = np.zeros((len(k) + 1, 8), dtype=np.uint8)
        neg = (k < 0).astype(np.int64)
        at = np.arange(len(k))
        rows[at[k < 0], 0] = ord("-")
        for d in range(width):  # the integer part's digits, most significant first
            place = digits - 1 - d
            ok = place >= 0
            rows[at[ok], (neg + d)[ok]] = ord("0") + (whole[ok] // 10 ** place[ok]) % 10
        point = neg + digits
        rows[at, point] = ord(".")
        rows[at, point + 1] = ord("0") + cents // 10
        two = cents % 10 != 0
        rows[at[two], (point + 2)[two]] = ord("0") + cents[two] % 10
        rows[-1, :4] = np.frombuffer(b"-0.0", dtype=np.uint8)
        lengths = np.append(point + 2 + two, 4)
        _TABLE_BYTES[:] = [rows, lengths]
    return _TABLE_BYTES[0], _TABLE_BYTES[1]


def points_texts(paths: Sequence[np.ndarray]) -> list[str | None]:
    """For each path ``[n, 2]``, the text :func:`path_update_bytes` with ``table=True`` writes between
    ``"points":[`` and ``]``, all paths' points assembled at once in numpy (the same characters: each value's
    text from :func:`_rounded_text`'s table); None for a path it formats otherwise (``n <= 8``, a value that is
    not finite or beyond the table), which the caller leaves to :func:`path_update_bytes`."""
    out: list[str | None] = [None] * len(paths)
    picked = [i for i, p in enumerate(paths) if len(p) > 8]
    if not picked:
        return out
    pts = np.concatenate([np.asarray(paths[i]).reshape(-1, 2) for i in picked]).astype(np.float64)
    sizes = np.array([len(paths[i]) for i in picked])
    first = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    k = np.rint(pts * 100.0)
    bad = ~np.isfinite(k).all(1)
    k[bad] = 0.0
    bad |= (np.abs(k) > _HUNDREDTHS).any(1)
    bad_path = np.logical_or.reduceat(bad, first)
    table, lengths = _table_bytes()
    idx = k.astype(np.int64) + _HUNDREDTHS
    idx[(k == 0) & np.signbit(k)] = len(lengths) - 1  # a negative zero: "-0.0"
    lx, ly = lengths[idx[:, 0]], lengths[idx[:, 1]]
    a, b, c = _POINT_PIECES
    last = np.zeros(len(pts), dtype=bool)
    last[first + sizes - 1] = True
    # each point as a fixed-width record, a value's unused columns NUL (which JSON text never holds), a comma
    # after every point but a path's last; the text is the records with the NULs taken out
    cut = np.cumsum([0, len(a), 8, len(b), 8, len(c), 1])
    rec = np.zeros((len(pts), int(cut[-1])), dtype=np.uint8)
    for j, piece in ((0, a), (2, b), (4, c)):
        rec[:, cut[j] : cut[j + 1]] = np.frombuffer(piece, dtype=np.uint8)
    rec[:, cut[1] : cut[2]] = table[idx[:, 0]]
    rec[:, cut[3] : cut[4]] = table[idx[:, 1]]
    rec[~last, cut[5]] = ord(",")
    size = len(a) + lx + len(b) + ly + len(c) + ~last  # a point's characters
    offset = np.concatenate(([0], np.cumsum(size)[:-1]))
    flat = rec.ravel()
    buf = flat[flat != 0]
    text = buf.tobytes().decode("ascii")
    ends = offset[first + sizes - 1] + size[first + sizes - 1] - ~last[first + sizes - 1]
    for j, i in enumerate(picked):
        if not bad_path[j]:
            out[i] = text[offset[first[j]] : ends[j]]
    return out


# sentinels for the template of path_update's message: digits that no colour or constant of it contains
_SENTINELS = {
    "sec": ('"sec":192837465564,"nsec":837465529', '"sec":%(sec)d,"nsec":%(nsec)d'),
    "life": ('"sec":293847561782,"nsec":746352918', '"sec":%(lsec)d,"nsec":%(lnsec)d'),
    "episode": ("918273645546", "%(episode)d"),
    "steps": ("564738291019", "%(steps)d"),
    "return": ("7261539.125", "%(ret).3f"),
    "sx": ("8162534.5", "%(sx)r"),
    "sy": ("3748596.25", "%(sy)r"),
    "points": ('"points":[]', '"points":[%(points)s]'),
}
_TEMPLATES: dict[tuple, str | None] = {}


def _path_template(stage: str, outcome_name: str, outcome: int) -> str | None:
    """path_update's compact JSON for one (stage, outcome) with %-placeholders for what varies between episodes;
    None where a sentinel does not occur as expected (then the message is written by json.dumps)."""
    key = (stage, outcome_name, int(outcome))
    if key not in _TEMPLATES:
        summary = {
            "episode": 918273645546,
            "stage": stage,
            "start": [8162534.5, 3748596.25],
            "outcome": outcome_name,
            "steps": 564738291019,
            "return": 7261539.125,
        }
        text = json.dumps(
            path_update(
                192837465564 * NS + 837465529, 293847561782 * NS + 746352918, summary, np.zeros((0, 2)), outcome
            ),
            **JSON,
        ).replace("%", "%%")
        expected = {"episode": 2}  # the entity's id and its metadata
        for name, (mark, placeholder) in _SENTINELS.items():
            if text.count(mark) != expected.get(name, 1):
                text = None
                break
            text = text.replace(mark, placeholder)
        _TEMPLATES[key] = text
    return _TEMPLATES[key]


def path_update_bytes(
    ns: int, lifetime_ns: int, summary: Mapping, xy, outcome: int, table: bool = False, points: str | None = None
) -> bytes:
    """``json.dumps(path_update(...))`` as the log writes it (compact): the same bytes, sooner.

    One template per stage and outcome (:func:`path_update`'s own message, with placeholders), the path's
    points formatted in one operation (``float.__repr__`` is what ``json`` writes for a finite float). A
    message with a NaN or infinite coordinate, or fields of other types, goes through ``json.dumps`` whole.
    The final grid's 8,412 paths took 6.7 s of a run's finish through ``json.dumps`` of a dict per point, 4.0 s
    this way (benchmarks/finish_cost.py; docs/results.md, "The finish after training"). With ``table`` (the
    writer's ``grid`` episodes, thousands at once) a path of more than 8 points takes its coordinates' text from a
    table of ``repr(k / 100)`` (:func:`_rounded_text`, built once a process, ~0.1 s), not one ``repr`` a value;
    ``points`` is that text (the same as the points rounded and formatted one at a time) when the caller has it
    already (:func:`points_texts`: the writer's ``eval`` and ``grid`` paths, every path of a call at once).
    """
    pts = np.asarray(xy)
    sx, sy = summary["start"]
    ints = (summary["episode"], summary["steps"], ns, lifetime_ns)
    typed = all(isinstance(v, int) for v in ints) and isinstance(summary["return"], float)
    tmpl = _path_template(summary["stage"], summary["outcome"], outcome) if typed else None
    # points_texts gives text only for [n, 2] paths of finite values
    finite = points is not None or (pts.ndim == 2 and pts.shape[-1] == 2 and bool(np.isfinite(pts).all()))
    if not (tmpl is not None and finite and math.isfinite(float(sx)) and math.isfinite(float(sy))):
        return json.dumps(path_update(ns, lifetime_ns, summary, xy, outcome), **JSON).encode()
    if points is not None:
        pass
    elif (text := _rounded_text(pts.astype(np.float64)) if table and len(pts) > 8 else None) is not None:
        points = ",".join([_POINT_TEXT] * len(pts)) % tuple(text)
    else:
        pts = np.round(pts.astype(np.float64), 2)
        points = ",".join([_POINT] * len(pts)) % tuple(pts.ravel().tolist()) if len(pts) else ""
    values = {
        "sec": ns // NS,
        "nsec": ns % NS,
        "lsec": lifetime_ns // NS,
        "lnsec": lifetime_ns % NS,
        "episode": summary["episode"],
        "steps": summary["steps"],
        "ret": summary["return"],
        "sx": float(sx),
        "sy": float(sy),
        "points": points,
    }
    return (tmpl % values).encode()
