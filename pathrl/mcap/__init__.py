"""Episodes logged to MCAP, crash-safe, drawn by Foxglove (SPEC section 9, ``docs/mcap.md``).

* :mod:`pathrl.mcap.schema`: topics, JSON schemas, stage, term and outcome names;
* :mod:`pathrl.mcap.scene`: the Foxglove ``SceneUpdate`` messages (world, paths);
* :mod:`pathrl.mcap.writer`: :class:`EpisodeLogger`, which writes ``episodes.mcap`` and,
  through :meth:`~EpisodeLogger.state_dict` and :meth:`~EpisodeLogger.resume`, continues it
  after a resume in ``episodes.part<k>.mcap``;
* :mod:`pathrl.mcap.reader`: :func:`read_log` and :class:`LogData`, through the
  chunk scanner of :mod:`pathrl.mcap._fastscan`; a resumed run's log in parts
  (:func:`log_parts`) is read as one log.

Nothing here imports torch: ``python -m pathrl.inspect`` reads a log without it.
"""

from __future__ import annotations

from pathrl.mcap.reader import LogData, LogPart, log_parts, read_log, resolve_log_path
from pathrl.mcap.schema import LOG_NAME, OUTCOME_NAMES, STAGES, TERM_NAMES, TOPICS, scene_update_schema
from pathrl.mcap.writer import DEFAULT_TRAIN_EVERY, EpisodeLogger

__all__ = [
    "DEFAULT_TRAIN_EVERY",
    "LOG_NAME",
    "OUTCOME_NAMES",
    "STAGES",
    "TERM_NAMES",
    "TOPICS",
    "EpisodeLogger",
    "LogData",
    "LogPart",
    "log_parts",
    "read_log",
    "resolve_log_path",
    "scene_update_schema",
]
