"""Read a pathrl MCAP episode log, tolerating a cut file (SPEC section 9, ``docs/mcap.md``).

:func:`read_log` returns a :class:`LogData`: the episode summaries, the steps and
paths asked for, the metadata (config, scenario, the logger's settings). It
reads through :class:`pathrl.mcap._fastscan.Scan`, which opens only the chunks
that may hold what is asked for: the summaries alone take seconds on a log of
hundreds of megabytes.

Examples:
    >>> import tempfile
    >>> from pathrl.mcap import EpisodeLogger
    >>> from pathrl.scenario import Scenario
    >>> tmp = tempfile.mkdtemp()
    >>> EpisodeLogger(tmp, Scenario(name="single", zones=[(0.0, 0.0, 240.0)], goal=(-200.0, -400.0))).close()
    >>> data = read_log(tmp)
    >>> data.episodes, data.recovered, data.scenario["name"]
    ([], False, 'single')
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from pathrl.errors import ConfigError
from pathrl.mcap._fastscan import MAGIC, Scan
from pathrl.mcap.schema import LOG_NAME, NS, TOPICS

__all__ = ["LogData", "read_log", "resolve_log_path"]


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
        head = f.read(len(MAGIC))
    if head != MAGIC:
        raise ConfigError(f"{p} is not an MCAP file (it does not start with the MCAP magic bytes)")
    return p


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


def read_log(path: str | os.PathLike, steps: bool | Iterable[int] = True,
             scenes: bool | Iterable[int] | None = None) -> LogData:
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
    scan = Scan(p)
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
        raise ConfigError(f"{p} is an MCAP file but not a pathrl episode log"
                          " (no pathrl metadata, no /episode messages)")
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
