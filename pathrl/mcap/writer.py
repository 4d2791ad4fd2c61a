"""Write episodes to an MCAP log, crash-safe (SPEC section 9, ``docs/mcap.md``).

:class:`EpisodeLogger` writes a run directory's ``episodes.mcap``: the topics,
schemas and metadata of :mod:`pathrl.mcap.schema`, the Foxglove scenes of
:mod:`pathrl.mcap.scene`.

Time: log times are simulated, from the wall-clock instant the log was opened.
Each logged training episode gets its own time window; the episodes of one
``eval`` or ``grid`` call ran side by side, so they share one window and
Foxglove's 3D panel draws them together.

Crash safety: :meth:`EpisodeLogger.log_rollout` ends with ``Writer.flush()``,
which closes the chunk in progress and writes it to the file, so a process
killed with SIGKILL keeps every episode that a finished ``log_rollout`` call
logged. :func:`pathrl.mcap.read_log` reads such a file (it has no summary
section) to its last complete chunk and says how much it recovered.

Resume (``docs/mcap.md``, "Resumed runs: one log in parts"): :meth:`EpisodeLogger.state_dict`
flushes and returns the writer's state for a checkpoint; :meth:`EpisodeLogger.resume` cuts the
part it names back to the size it had then, ends that part with a footer, and continues the same
log in the next part (``episodes.part<k>.mcap``) with the same episode ids, counters and clock.

What is logged: every ``eval`` and ``grid`` episode; every ``train_every``-th
training episode (:data:`DEFAULT_TRAIN_EVERY`). ``grid`` episodes get a summary
and a path, and per-step messages only with ``grid_steps=True`` (10,000 episodes
of up to 300 steps is millions of step messages; see ``docs/mcap.md``).
"""

from __future__ import annotations

import atexit
import inspect
import json
import math
import os
import struct
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pathrl.errors import ConfigError, RunFault
from pathrl.mcap._fastscan import MAGIC
from pathrl.mcap.scene import path_update_bytes, points_texts, world_update
from pathrl.mcap.schema import (
    EPISODE_SCHEMA,
    FORMAT_VERSION,
    JSON,
    LOG_NAME,
    NS,
    OUTCOME_NAMES,
    STAGES,
    STEP_SCHEMA,
    TOPICS,
    existing_parts,
    part_path,
    scene_update_schema,
)

__all__ = ["DEFAULT_TRAIN_EVERY", "STATE_FORMAT", "EpisodeLogger"]

#: the version of :meth:`EpisodeLogger.state_dict`'s layout
STATE_FORMAT = 1

#: Log every k-th training episode. Measured by ``benchmarks/mcap_overhead.py``:
#: logging every episode costs several times the env's own rollout time; k = 50
#: keeps the cost under 5% of the rollout time alone (without any DDPG update).
DEFAULT_TRAIN_EVERY = 50


def _flatten(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in cfg.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = json.dumps(v, default=str)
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
    :meth:`close` at the end (or use the logger as a context manager). For a run that can
    be resumed, store :meth:`state_dict` in each checkpoint and continue the log with
    :meth:`resume` (``docs/mcap.md``, "Resumed runs: one log in parts").

    Attributes:
        log_path: the log's first part (``episodes.mcap``), which names the whole log.
        path: the file being written: ``log_path``, or ``episodes.part<part>.mcap`` after a resume.
        part: the number of the part being written (0 for the first).

    Examples:
        >>> import tempfile, torch
        >>> from pathrl.mcap import read_log
        >>> from pathrl.env import make_env
        >>> env = make_env("single", "apf_delta", num_envs=4, seed=0, reward_terms=True)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     with EpisodeLogger.from_env(tmp, env) as log:
        ...         td = env.rollout(300, break_when_any_done=False)  # every episode ends by step 300
        ...         ids = log.log_rollout(td, "eval")
        ...     log_data = read_log(tmp)
        >>> len(log_data.episodes), log_data.recovered
        (4, False)

        ``eval`` logs each row's first episode: its steps are those up to the row's first ``done``, its
        return the sum of the rollout's rewards over them, its steps one ``/step`` message each:

        >>> first = (td["next", "done"][..., 0].int().argmax(1) + 1).tolist()
        >>> [e["steps"] for e in log_data.episodes] == first == [len(log_data.steps[i]) for i in ids]
        True
        >>> returns = [float(td["next", "reward"][row, :n].sum()) for row, n in enumerate(first)]
        >>> max(abs(e["return"] - r) for e, r in zip(log_data.episodes, returns)) < 1e-3
        True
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
        resuming = self.__dict__.pop("_resuming", None)  # set by resume(): (part number, state, previous part)
        path = _log_path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.log_path = path
        self.part = 0 if resuming is None else resuming[0]
        self.path = part_path(path, self.part)
        self.scenario = scenario
        self.speed, self.dt = float(speed), float(dt)
        self.max_turn = None if max_turn is None else float(max_turn)
        self.train_every = int(train_every)
        self.grid_steps = bool(grid_steps)
        self.episode_id = 0  #: the id the next logged episode gets
        self.counts = {s: 0 for s in STAGES}  #: episodes seen (started, for train) per stage
        self.logged = {s: 0 for s in STAGES}  #: episodes logged per stage
        self.seconds = 0.0  #: time spent inside log_rollout, s
        self._dt_ns = int(round(self.dt * NS))
        self._clock = time.time_ns()  # start of the next time window
        self._partial: dict[int, _Partial] = {}
        self._summaries: list[tuple[int, bytes]] = []
        self._frames: Any = None  # the last info["frames"] given to log_rollout
        self._closed = False
        part_meta = {"part": "0", "continues_from_frame": "null", "first_episode": "0", "previous": "null"}
        if resuming is not None:
            self._restore(resuming[1])
            part_meta = {
                "part": str(self.part),
                "continues_from_frame": json.dumps(self._frames),
                "first_episode": str(self.episode_id),
                "previous": json.dumps(resuming[2]),
            }

        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=int(chunk_size), compression=kinds[compression])
        self._writer.start(profile="", library="pathrl (mcap-python)")
        js = SchemaEncoding.JSONSchema
        sid_scene = self._writer.register_schema(
            "foxglove.SceneUpdate", js, json.dumps(scene_update_schema(), **JSON).encode()
        )
        sid_step = self._writer.register_schema("pathrl.Step", js, json.dumps(STEP_SCHEMA).encode())
        sid_ep = self._writer.register_schema("pathrl.Episode", js, json.dumps(EPISODE_SCHEMA).encode())
        enc = MessageEncoding.JSON
        self._ch = {
            "world": self._writer.register_channel(TOPICS["world"], enc, sid_scene),
            "scene": self._writer.register_channel(TOPICS["scene"], enc, sid_scene),
            "step": self._writer.register_channel(TOPICS["step"], enc, sid_step),
            "episode": self._writer.register_channel(TOPICS["episode"], enc, sid_ep),
        }
        self._writer.add_metadata(
            "pathrl",
            {
                "format_version": str(FORMAT_VERSION),
                "speed": repr(self.speed),
                "dt": repr(self.dt),
                "max_turn": json.dumps(self.max_turn),
                "train_every": str(self.train_every),
                "grid_steps": json.dumps(self.grid_steps),
                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "topics": json.dumps(TOPICS),
            },
        )
        self._writer.add_metadata(
            "scenario",
            {
                "name": str(scenario.name),
                "zones": json.dumps([list(z) for z in scenario.zones]),
                "goal": json.dumps(list(scenario.goal)),
                "goal_radius": repr(float(scenario.goal_radius)),
                "start_region": json.dumps(scenario.start_region),
                "world": json.dumps(scenario.world),
            },
        )
        cfg = _plain_config(config)
        if cfg is not None:
            self._writer.add_metadata("config", _flatten(cfg))
        self._writer.add_metadata("part", part_meta)
        self._writer.flush()
        atexit.register(self._close_at_exit)

    @classmethod
    def resume(cls, path: str | os.PathLike, state: Mapping[str, Any] | None, **kwargs) -> EpisodeLogger:
        """Continue the log of a run from a checkpoint's :meth:`state_dict` (``docs/mcap.md``).

        ``path`` is the run's ``episodes.mcap`` (or the run directory); ``kwargs`` are the
        constructor's (``scenario``, ``config``, ``speed``, ...). The part that ``state`` names
        is cut back to the size it had when the state was taken, dropping whatever a killed
        process logged after the checkpoint, and ended with a footer (no summary section);
        any later part (from a process killed before its first checkpoint) is removed. The
        log goes on in the next part, ``episodes.part<k>.mcap``, with the episode ids, the
        every-k counter, the training episodes in progress and the clock of ``state``.

        ``state=None`` (a run killed before its first checkpoint, resumed from the start)
        removes the log's existing parts and starts a fresh ``episodes.mcap``.

        Raises:
            ConfigError: ``state`` is not a logger state, a part it needs is missing or shorter
                than it was at the checkpoint, or ``train_every`` / ``dt`` differ from the log's.
        """
        base = _log_path(path)
        args = inspect.signature(cls.__init__).bind(None, base, **kwargs)  # a TypeError before any file is touched
        args.apply_defaults()
        if state is None:
            log = cls(base, **kwargs)  # overwrites episodes.mcap
            for k, p in existing_parts(base).items():
                if k:
                    p.unlink()
            return log
        if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
            raise ConfigError(f"resume of {base}: not an EpisodeLogger state (format {STATE_FORMAT})")
        k, size = int(state["part"]), int(state["size"])
        current = part_path(base, k)
        if state["file"] != current.name:
            raise ConfigError(f"resume of {base}: the state is of the log {state['file']}, not of a part of this one")
        for name, mine in (("train_every", int(args.arguments["train_every"])), ("dt", float(args.arguments["dt"]))):
            if state[name] != mine:
                raise ConfigError(
                    f"resume of {base}: the log was written with {name}={state[name]!r}, "
                    f"this logger has {name}={mine!r}; a resumed log must keep them"
                )
        parts = existing_parts(base)
        missing = [part_path(base, j).name for j in range(k + 1) if j not in parts]
        if missing:
            raise ConfigError(f"resume of {base}: the log's part {', '.join(missing)} is missing")
        have = current.stat().st_size
        if have < size:
            raise ConfigError(
                f"resume of {base}: {current.name} has {have} bytes, fewer than the {size} it had at "
                "the checkpoint (the file was changed after it)"
            )
        for j, p in parts.items():
            if j > k:  # written by a process killed before its first checkpoint
                p.unlink()
        with open(current, "r+b") as f:
            f.truncate(size)
            f.seek(size)
            f.write(_end_of_file())
        log = cls.__new__(cls)
        log._resuming = (k + 1, state, current.name)
        log.__init__(base, **kwargs)
        return log

    def state_dict(self) -> dict:
        """Flush, and return what :meth:`resume` needs to continue this log (for a checkpoint).

        The flush closes the chunk in progress, so the current part's first ``size`` bytes
        are a readable log; they are also fsync'ed, so that a checkpoint written after this
        call never points past what is on the disk. Plain Python and numpy values:

        * ``format`` (:data:`STATE_FORMAT`), ``file`` (the current part's name), ``part`` (its
          number), ``size`` (its bytes after the flush);
        * ``episode_id`` (the id of the next logged episode), ``counts`` (episodes seen by stage;
          ``counts["train"]`` numbers training episodes for the every-k choice), ``logged``
          (episodes logged by stage, the ``index`` of the next one), ``seconds``;
        * ``clock_ns`` (the start of the next time window), ``frames`` (the last
          ``info["frames"]`` given to :meth:`log_rollout`, or None);
        * ``partials``: the training episodes in progress, one dict per env row (``row``,
          ``index``, ``start``, ``parts``: the steps so far as arrays);
        * ``train_every``, ``dt``: the settings a resumed log must keep.
        """
        if self._closed:
            raise ConfigError(f"the MCAP log {self.path} is closed: it cannot be resumed")
        self._writer.flush()
        self._file.flush()
        os.fsync(self._file.fileno())
        partials = [
            {
                "row": int(row),
                "index": int(p.index),
                "start": tuple(float(v) for v in p.start),
                "parts": [_copy_part(q) for q in p.parts],
            }
            for row, p in self._partial.items()
        ]
        return {
            "format": STATE_FORMAT,
            "file": self.path.name,
            "part": self.part,
            "size": self._file.tell(),
            "episode_id": self.episode_id,
            "counts": dict(self.counts),
            "logged": dict(self.logged),
            "seconds": self.seconds,
            "clock_ns": self._clock,
            "frames": self._frames,
            "partials": partials,
            "train_every": self.train_every,
            "dt": self.dt,
        }

    def _restore(self, state: Mapping[str, Any]) -> None:
        self.episode_id = int(state["episode_id"])
        self.counts = {s: int(state["counts"].get(s, 0)) for s in STAGES}
        self.logged = {s: int(state["logged"].get(s, 0)) for s in STAGES}
        self.seconds = float(state["seconds"])
        self._clock = int(state["clock_ns"])
        self._frames = state["frames"]
        self._partial = {
            int(p["row"]): _Partial(
                index=int(p["index"]), start=tuple(p["start"]), parts=[_copy_part(q) for q in p["parts"]]
            )
            for p in state["partials"]
        }

    @classmethod
    def from_env(cls, path, env, config: Any = None, **kwargs) -> EpisodeLogger:
        """A logger with ``scenario``, ``speed``, ``dt`` and ``max_turn`` taken from a :class:`PathPlanningEnv`."""
        return cls(path, env.scenario, config, speed=env.speed, dt=env.dt, max_turn=env.max_turn, **kwargs)

    # ---------------------------------------------------------------- public
    def log_rollout(
        self, td, stage: str, info: Mapping[str, Any] | None = None, steps: bool | None = None
    ) -> list[int]:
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
        self._frames = info.get("frames", self._frames)
        batch = _Batch(td)
        if stage == "train":
            ids = self._log_train(batch, info)
        else:
            ids = self._log_first_episodes(batch, stage, info, steps)
        if ids:
            try:
                self._writer.flush()  # closes the chunk of steps and scenes
                # summaries get chunks of their own: the inspector reads them without the steps
                ch = self._ch["episode"]
                add_messages(self._writer, ((ch, ns, data) for ns, data in self._summaries))
                self._summaries.clear()
                self._writer.flush()
            except OSError as err:  # a full disk: the file named (the writer's OSError names none)
                raise RunFault(f"{self.path}: cannot write it ({err.strerror or err})") from None
        self.seconds += time.perf_counter() - t0
        return ids

    def flush(self) -> None:
        """Write everything logged so far to the file (``log_rollout`` already does)."""
        if not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Finish the file (summary section, footer). Idempotent; also runs at interpreter exit.

        Raises:
            RunFault: the file cannot be written (a full disk): ``<file>: cannot write it (...)``; what was
                flushed before stays, a cut log that :func:`pathrl.mcap.read_log` recovers.
        """
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self._close_at_exit)
        try:
            self._writer.finish()
            self._file.close()
        except OSError as err:
            try:
                self._file.close()  # closed even when its last flush fails
            except OSError:
                pass
            raise RunFault(f"{self.path}: cannot write it ({err.strerror or err})") from None

    def _close_at_exit(self) -> None:
        """:meth:`close` at interpreter exit: a fault is not reported again (the run has stopped with its one
        line, or has ended without closing the log); the file stays a cut log."""
        try:
            self.close()
        except RunFault:
            pass

    def __enter__(self) -> EpisodeLogger:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------- train
    def _log_train(self, b: _Batch, info: dict) -> list[int]:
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
    def _log_first_episodes(self, b: _Batch, stage: str, info: dict, steps: bool | None = None) -> list[int]:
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
        spans = list(zip(rows.tolist(), first.tolist(), end.tolist()))
        eps = [b.slice(row, a, e) if with_steps else b.slice(row, a, e, xy_only=True) for row, a, e in spans]
        starts = [b.start_state(row, a) for row, a, _ in spans]
        xys = [_with_start(ep["xy"], start) for ep, start in zip(eps, starts)]
        texts = points_texts(xys)  # every path's points' text assembled at once (the same characters)
        for i, ((row, _, _), ep, start) in enumerate(zip(spans, eps, starts)):
            ids.append(
                self._write_episode(
                    ep,
                    stage,
                    index0 + i,
                    row,
                    start,
                    window,
                    with_steps,
                    info,
                    ret=float(returns[i]),
                    length=float(lengths[i]),
                    lifetime=lifetime,
                    points=texts[i],
                    xy=xys[i],
                )
            )
        self._clock = window + lifetime
        return ids

    # ---------------------------------------------------------------- messages
    def _world(self, ns: int) -> None:
        data = json.dumps(world_update(self.scenario, ns), **JSON).encode()
        self._writer.add_message(self._ch["world"], ns, data, ns)

    def _write_episode(
        self,
        ep: dict,
        stage: str,
        index: int,
        row: int,
        start,
        window: int,
        with_steps: bool,
        info: dict,
        ret: float | None = None,
        length: float | None = None,
        lifetime: int | None = None,
        points: str | None = None,
        xy: np.ndarray | None = None,
    ) -> int:
        eid = self.episode_id
        self.episode_id += 1
        self.logged[stage] += 1
        n = len(ep["outcome"])
        x0, y0, phi0 = start
        xy = _with_start(ep["xy"], start) if xy is None else xy
        if length is None:
            length = float(np.linalg.norm(np.diff(xy.astype(np.float64), axis=0), axis=-1).sum())
        if ret is None:
            ret = float(ep["reward"].astype(np.float64).sum())
        outcome = int(ep["outcome"][-1])
        dt_ns = self._dt_ns
        t_end = window + n * dt_ns
        summary = {
            "episode": eid,
            "stage": stage,
            "index": int(index),
            "row": int(row),
            "start": [x0, y0],
            "phi0": phi0,
            "outcome": OUTCOME_NAMES[outcome],
            "steps": n,
            "return": ret,
            "path_length": length,
            "has_steps": bool(with_steps),
            "t_start": window + dt_ns,
            "t_end": t_end,
            "info": info,
        }
        w = self._writer
        if lifetime is None:  # a window of its own: the world, then the path for the episode's duration
            self._world(window)
            lifetime = t_end + dt_ns - window
        scene = path_update_bytes(window, lifetime, summary, xy, outcome, table=stage == "grid", points=points)
        messages = [(self._ch["scene"], window, scene)]
        if with_steps:
            ch = self._ch["step"]
            act = ep["action"]
            if self.max_turn is not None:
                act = np.clip(act, -self.max_turn, self.max_turn)
            for k, data in enumerate(_step_messages(eid, stage, self.dt, {**ep, "action": act}), start=1):
                messages.append((ch, window + k * dt_ns, data))
        add_messages(w, messages)
        self._summaries.append((t_end, json.dumps(summary, **JSON).encode()))
        return eid


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode 0x05, record length, channel, sequence, log and publish time


def add_messages(writer, messages: Iterable[tuple[int, int, bytes]]) -> None:
    """``writer.add_message(channel, t, data, t)`` for each ``(channel, t, data)`` in turn (sequence 0): the
    same bytes, indexes and statistics as mcap 1.6's ``Writer`` (``tests/test_mcap_bulk.py`` compares the
    files), with a third of its Python work a message (no ``Message`` object, one write of the record's head).
    A writer without those internals (another mcap, no chunks) gets its own ``add_message``."""
    cb = getattr(writer, "_Writer__chunk_builder", None)
    stats = getattr(writer, "_Writer__statistics", None)
    size = getattr(writer, "_Writer__chunk_size", None)
    finalize = getattr(writer, "_Writer__finalize_chunk", None)
    if cb is None or stats is None or not isinstance(size, int) or finalize is None:
        for ch, t, data in messages:
            writer.add_message(ch, t, data, t)
        return
    from mcap.records import MessageIndex

    counts, pack = stats.channel_message_counts, _MESSAGE_HEAD.pack
    for ch, t, data in messages:  # Writer.add_message, then ChunkBuilder.add_message
        if stats.message_count == 0 or t < stats.message_start_time:
            stats.message_start_time = t
        if t > stats.message_end_time:
            stats.message_end_time = t
        counts[ch] += 1
        stats.message_count += 1
        if cb.num_messages == 0 or t < cb.message_start_time:
            cb.message_start_time = t
        if t > cb.message_end_time:
            cb.message_end_time = t
        index = cb.message_indices.get(ch)
        if index is None:
            index = cb.message_indices[ch] = MessageIndex(channel_id=ch, records=[])
        buf = cb.record_writer._buffer
        index.records.append((t, buf.tell()))
        cb.num_messages += 1
        buf.write(pack(5, 22 + len(data), ch, 0, t, t))
        buf.write(data)
        if buf.tell() > size:  # Writer.__maybe_finalize_chunk
            finalize()


def _with_start(xy: np.ndarray, start) -> np.ndarray:
    """An episode's path: its start ``(x, y, ...)`` then the positions ``xy`` ``[n, 2]``, float32."""
    return np.concatenate((np.array([start[:2]], dtype=np.float32), xy), 0)


def _log_path(path: str | os.PathLike) -> Path:
    """The log's first part: ``path`` if it is an ``.mcap`` file name, else ``episodes.mcap`` in it."""
    path = Path(path)
    return path if path.suffix == ".mcap" else path / LOG_NAME


def _end_of_file() -> bytes:
    """A Data End record, a Footer without a summary section and the closing magic (MCAP spec, "Footer")."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import DataEnd, Footer

    rb = RecordBuilder()
    DataEnd(data_section_crc=0).write(rb)  # 0: no CRC
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(rb)  # 0: no summary section
    return rb.end() + MAGIC


def _copy_part(part: Mapping[str, Any]) -> dict:
    """A copy of one slice of a training episode in progress (``_Batch.slice``): arrays, and ``terms`` by name."""
    out = {k: np.array(v) for k, v in part.items() if k != "terms"}
    if "terms" in part:
        out["terms"] = {k: np.array(v) for k, v in part["terms"].items()}
    return out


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
        tmpl = (
            f'{{"episode":{int(eid)},"stage":{json.dumps(stage)},"step":%d,"time":%r,"x":%r,"y":%r,"phi":%r,'
            f'"action":%r,"reward":%r,"terms":{{{terms}}},"outcome":%d,"done":%s,"terminated":%s,"truncated":%s}}'
        )
        return [
            (
                tmpl % (k + 1, (k + 1) * dt, *(c[k] for c in cols), outcome[k], flags[0][k], flags[1][k], flags[2][k])
            ).encode()
            for k in range(n)
        ]
    out = []
    for k in range(n):
        x, y, phi, a, r, *tv = (c[k] for c in cols)
        msg = {
            "episode": int(eid),
            "stage": stage,
            "step": k + 1,
            "time": (k + 1) * dt,
            "x": x,
            "y": y,
            "phi": phi,
            "action": a,
            "reward": r,
            "terms": dict(zip(names, tv)),
            "outcome": outcome[k],
            "done": flags[0][k] == "true",
            "terminated": flags[1][k] == "true",
            "truncated": flags[2][k] == "true",
        }
        out.append(json.dumps(msg, **JSON).encode())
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
        out.update(
            phi=nxt[:, 2].copy(),
            action=self._get("action")[row, s].copy(),
            reward=self._get("reward")[row, s].copy(),
            done=self.done[row, s].copy(),
            terminated=self._get("terminated")[row, s].copy(),
            truncated=self._get("truncated")[row, s].copy(),
            terms={k: v[row, s].copy() for k, v in self._get("terms").items()},
        )
        return out


def _np(t) -> np.ndarray:
    return t.detach().cpu().numpy()
