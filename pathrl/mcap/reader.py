"""Read a pathrl MCAP episode log, tolerating a cut file (SPEC section 9, ``docs/mcap.md``).

:func:`read_log` returns a :class:`LogData`: the episode summaries, the steps and
paths asked for, the metadata (config, scenario, the logger's settings). It
reads through :class:`pathrl.mcap._fastscan.Scan`, which opens only the chunks
that may hold what is asked for: the summaries alone take seconds on a log of
hundreds of megabytes.

A resumed run's log is one log in parts (``episodes.mcap``, ``episodes.part1.mcap``,
...; ``docs/mcap.md``, "Resumed runs: one log in parts"): given a run directory or
its ``episodes.mcap``, :func:`read_log` reads every part, in order, as one log.

Examples:
    >>> import tempfile
    >>> from pathrl.mcap import EpisodeLogger
    >>> from pathrl.scenario import Scenario
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     EpisodeLogger(tmp, Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))).close()
    ...     data = read_log(tmp)
    >>> data.episodes, data.recovered, data.scenario["name"], data.scenario["zones"]
    ([], False, 'single', [[0.0, 0.0, 240.0]])
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pathrl.errors import ConfigError
from pathrl.mcap._fastscan import MAGIC, Scan
from pathrl.mcap.schema import LOG_NAME, NS, TOPICS, WRITER_CHANNELS, existing_parts

__all__ = ["LogData", "LogPart", "log_parts", "read_log", "resolve_log_path"]

_PART_NAME = re.compile(r"\.part[1-9][0-9]*\.mcap$")


def resolve_log_path(path: str | os.PathLike) -> Path:
    """The ``.mcap`` file of a run directory or file path; :class:`ConfigError` if it is missing or empty.

    For a run directory this is its ``episodes.mcap``, the first part of the log
    (:func:`log_parts` lists them all).
    """
    p = Path(path)
    if p.is_dir():
        if not (p / LOG_NAME).exists():
            raise ConfigError(f"{p} is a directory without {LOG_NAME} (give a run directory or an .mcap file)")
        p = p / LOG_NAME
    if not p.exists():
        raise ConfigError(f"{p}: no such file or run directory")
    _check_mcap(p, empty_ok=False)
    return p


def _check_mcap(p: Path, empty_ok: bool) -> None:
    if not p.is_file():
        raise ConfigError(f"{p} is not a regular file")
    size = p.stat().st_size
    if size == 0 and not empty_ok:
        raise ConfigError(f"{p} is empty (0 bytes): not an MCAP log")
    with open(p, "rb") as f:
        head = f.read(len(MAGIC))
    if not MAGIC.startswith(head) or (len(head) < len(MAGIC) and not empty_ok):
        raise ConfigError(f"{p} is not an MCAP file (it does not start with the MCAP magic bytes)")


def log_parts(path: str | os.PathLike) -> list[Path]:
    """The files of the log at ``path``, in order (``docs/mcap.md``, "Resumed runs: one log in parts").

    A run directory or its ``episodes.mcap`` gives ``episodes.mcap``, ``episodes.part1.mcap``,
    ``episodes.part2.mcap``, ... (every part, checked to be contiguous); any other ``.mcap``
    file (such as one part named on its own) gives itself. A later part may be empty or cut
    inside its first bytes: the writer was killed as it opened it.

    Raises:
        ConfigError: as :func:`resolve_log_path`, or a part is missing between two others.
    """
    first = resolve_log_path(path)
    if _PART_NAME.search(first.name):  # a later part, named on its own
        return [first]
    found = existing_parts(first)
    numbers = sorted(found)
    if numbers != list(range(len(numbers))):
        gap = next(k for k in range(len(numbers) + 1) if k not in found)
        raise ConfigError(
            f"{first}: the log's part {gap} ({first.stem}.part{gap}{first.suffix}) is missing, "
            f"but part {numbers[-1]} is there"
        )
    for k in numbers[1:]:
        _check_mcap(found[k], empty_ok=True)
    return [found[k] for k in numbers]


@dataclass
class LogPart:
    """One file of a log (``docs/mcap.md``, "Resumed runs: one log in parts").

    Attributes:
        path: the file.
        number: the part number (0 for ``episodes.mcap``), from its ``part`` metadata or its name.
        episodes: how many episode summaries were read from it.
        complete: it was read to its footer without damage.
        error: what stopped the reading early, or None.
        continues_from_frame: the frame count the run had when this part began (None for the first part).
        metadata: the part's ``part`` metadata (JSON values, as stored).
        damage: the damage found and skipped (chunks whose CRC fails, other damaged records), or None.
        lost: episode summaries lost to the damage or the cut (the summary's message count less those read;
            without a summary, the gaps in the episode ids).
    """

    path: Path
    number: int
    episodes: int
    complete: bool
    error: str | None = None
    continues_from_frame: int | None = None
    metadata: dict[str, str] | None = None
    damage: str | None = None
    lost: int = 0


def _unflatten(flat: Mapping[str, str]) -> dict:
    """The ``config`` metadata (dotted keys, JSON values; ``writer._flatten``) nested back."""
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


@dataclass
class LogData:
    """What :func:`read_log` found in a log.

    Attributes:
        path: the file read; for a log in parts, its first part (``episodes.mcap``).
        episodes: episode summaries (``/episode`` messages), by episode id, from every part.
        steps: ``{episode id: [step message, ...]}`` for the episodes whose steps were read.
        scenes: ``{episode id: [[x, y], ...]}``, each path as drawn on ``/scene`` (start included).
        metadata: MCAP metadata records by name (string values, as stored), of the first part
            (each part repeats ``pathrl``, ``scenario`` and ``config``; ``parts`` has each one's ``part``).
        recovered: a part was not finished (no footer) or is damaged; what came before the damage was read.
        notice: one line saying what was recovered, when ``recovered``.
        dropped: episodes whose steps were written but whose summary was lost in the cut.
        parts: the files of the log, in order (:class:`LogPart`; one for a log that was never resumed).
        damaged: a part has damage (a chunk whose CRC fails, another damaged record): skipped, the rest read.
        lost: episode summaries lost to damage or cuts, every part (:attr:`LogPart.lost`).
    """

    path: Path
    episodes: list[dict]
    steps: dict[int, list[dict]]
    scenes: dict[int, list[list[float]]]
    metadata: dict[str, dict[str, str]]
    recovered: bool
    notice: str | None = None
    dropped: int = 0
    parts: list[LogPart] = field(default_factory=list)
    damaged: bool = False
    lost: int = 0

    @property
    def config(self) -> dict | None:
        """The resolved config, nested back from the ``config`` metadata."""
        md = self.metadata.get("config")
        return None if md is None else _unflatten(md)

    @property
    def scenario(self) -> dict | None:
        """The scenario: ``name``, ``zones`` ``[[cx, cy, r], ...]``, ``goal``, ``goal_radius``, ``start_region``,
        ``world``."""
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


def read_log(
    path: str | os.PathLike,
    steps: bool | Iterable[int] = True,
    scenes: bool | Iterable[int] | None = None,
    validate_crcs: bool = True,
) -> LogData:
    """Read a pathrl MCAP log (a run directory or an ``.mcap`` file), tolerating a cut file.

    Args:
        path: run directory (its ``episodes.mcap``) or ``.mcap`` file. A log in parts (a resumed
            run, :func:`log_parts`) is read whole, part after part, from its directory or its
            ``episodes.mcap``; a later part named on its own is read alone.
        steps: ``True`` reads every ``/step`` message, ``False`` none (summaries only: fast),
            or an iterable of episode ids whose steps to read.
        scenes: the same for the paths drawn on ``/scene``; by default every path with
            ``steps=True``, none with ``False``, and with a list of ids the paths of those
            that have no ``/step`` messages (grid episodes), so that :meth:`LogData.path_xy`
            works for every episode asked for.
        validate_crcs: check every chunk's CRC (each chunk is read once more than the summary needs),
            so that damage anywhere in the file is found; False checks only the chunks read.

    A file without a footer (the writer was killed) is read up to the last complete chunk: ``recovered``
    is set and ``notice`` says how many episodes were recovered. A damaged chunk (its CRC fails) is skipped
    and the reading goes on with the next one, a damaged record between chunks is passed over
    (:class:`~pathrl.mcap._fastscan.Scan`): ``damaged`` is set, ``notice`` names the file, the chunks'
    byte offsets and how many episodes were lost. A missing, empty or non-MCAP file (the MCAP magic followed
    by no MCAP record among them) raises :class:`ConfigError`, and so do parts whose episode ids overlap
    (they are not one log).
    """
    files = log_parts(path)
    if not isinstance(steps, bool):
        steps = {int(i) for i in steps}
    if scenes is not None and not isinstance(scenes, bool):
        scenes = {int(i) for i in scenes}
    episodes: list[dict] = []
    step_msgs: dict[int, list[dict]] = {}
    scene_xy: dict[int, list[list[float]]] = {}
    parts: list[LogPart] = []
    metadata: dict[str, dict[str, str]] = {}
    notices: list[str] = []
    dropped = 0
    lost_total, damaged = 0, False
    for k, p in enumerate(files):
        eps, st, sc, meta, complete, error, damage, expected = _read_file(p, steps, scenes, validate_crcs)
        if k == 0:
            metadata = meta
        ids = [e["episode"] for e in eps]
        seen = episodes[-1]["episode"] if episodes else -1
        # lost summaries: the file's own count (its summary's statistics), else the gaps in the ids
        lost = max(0, expected - len(eps)) if expected is not None else (ids[-1] - seen - len(ids) if ids else 0)
        if ids and ids[0] <= seen:
            raise ConfigError(
                f"{p} repeats episode ids of the parts before it ({ids[0]} <= {seen}): "
                f"the parts {', '.join(f.name for f in files)} are not one log"
            )
        known = set(ids)
        dropped += len(set(st) - known)
        episodes += eps
        step_msgs.update((i, v) for i, v in st.items() if i in known)
        scene_xy.update((i, v) for i, v in sc.items() if i in known)
        pm = meta.get("part") or {}
        parts.append(
            LogPart(
                p,
                int(pm.get("part", k)),
                len(eps),
                complete,
                error,
                _json_or(pm.get("continues_from_frame"), None),
                pm or None,
                damage,
                lost,
            )
        )
        lost_total += lost
        n = f"{len(eps)} episode{'s' if len(eps) != 1 else ''}"
        if damage:
            damaged = True
            cut = f"; it ends early ({error})" if error else ""
            notices.append(
                f"recovered {n} from a damaged file {p}: {damage}, {lost} episode{'s' if lost != 1 else ''} lost{cut}"
            )
        elif not complete:
            notices.append(f"recovered {n} from a truncated file {p} ({error})")
    for v in step_msgs.values():
        v.sort(key=lambda s: s["step"])
    recovered = bool(notices)
    notice = "; ".join(notices) if notices else None
    if notice and dropped:
        notice += f"; {dropped} partly written episode{'s' if dropped != 1 else ''} dropped"
    return LogData(
        files[0], episodes, step_msgs, scene_xy, metadata, recovered, notice, dropped, parts, damaged, lost_total
    )


def _json_or(text: str | None, default):
    try:
        return default if text is None else json.loads(text)
    except ValueError:
        return default


def _read_file(p: Path, steps: bool | set[int], scenes: bool | set[int] | None, validate_crcs: bool = True):
    """One file's ``(episodes by id, steps, scenes, metadata, complete, error, damage, episodes written)``;
    ``steps``/``scenes`` as read_log's."""
    scan = Scan(p, validate_crcs=validate_crcs, assumed=WRITER_CHANNELS)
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
                    take_scene(data, None if scenes in (True, None) else scenes)
            if steps is not True and steps is not False:
                step_msgs = {k: v for k, v in step_msgs.items() if k in steps}
        else:
            episodes = [json.loads(data) for _, _, data in scan.messages({TOPICS["episode"]})]
            want_steps = set() if steps is False else steps
            by_id = {e["episode"]: e for e in episodes}
            if scenes is None:
                want_scenes = {i for i in want_steps if i in by_id and not by_id[i]["has_steps"]}
            else:
                want_scenes = set() if scenes is False else {i for i in scenes if i in by_id}
            dt_ns = int(round(float(scan.metadata.get("pathrl", {}).get("dt", "0.25")) * NS))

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
        raise ConfigError(
            f"{p} is an MCAP file but not a pathrl episode log (no pathrl metadata, no /episode messages)"
        )
    episodes.sort(key=lambda e: e["episode"])
    expected = None if scan.counts is None else scan.counts.get(TOPICS["episode"], 0)
    return episodes, step_msgs, scene_xy, scan.metadata, scan.complete, scan.error, scan.damage, expected
