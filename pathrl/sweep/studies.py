"""An Optuna study as pathrl's sweeps keep it: storage, stale trials, the trial count, heartbeats.

Which trials count towards ``n_trials`` (docs/sweeps.md, *Resume*): every trial in the study
except the waiting ones (enqueued, not asked for yet), those that never produced a result
because their sweep was interrupted (killed, machine lost), those closed unrun as surplus
when workers raced past the total, and those that stopped the sweep with a config error
every trial would share. A failed trial (the training raised or diverged) counts: it was
evaluated.

An interrupted trial whose run directory already holds its result (``feasible_set.json``, and
the second objective of a two-objective study, :mod:`pathrl.sweep.objectives`) is completed with
those values instead; an interrupted trial that was enqueued (``hydra.sweeper.enqueue``, e.g.
the paper's weights) is enqueued again.

A study's objectives are its Optuna metric names (``study.metric_names``, set when a
two-objective study is created); a single-objective study has none: ``feasible_area``.

Trial user attributes written by the sweeper (:data:`SWEEPER_ATTRS`):
``worker_host``, ``worker_pid``, ``worker_start`` (the process that asked for it),
``run_dir`` (its Hydra run directory), ``fail_reason`` (one line, for every failed trial),
``interrupted`` / ``surplus`` / ``config_error`` (true on the failed trials that do not count),
``completed_from`` (the ``feasible_set.json`` an interrupted trial was completed from),
``requeued_from`` (the number of the interrupted trial an enqueued trial repeats),
``criteria`` (``area_frames_path``'s area, frames and median path ratio, :func:`pathrl.sweep.objectives.rank_criteria`).
"""

from __future__ import annotations

import contextlib
import datetime
import logging
import random
import threading
import time
import warnings
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path

import optuna
from optuna.trial import FrozenTrial, TrialState

from pathrl.errors import ConfigError
from pathrl.sweep import HOST, process_start
from pathrl.sweep.objectives import DEFAULT_TOLERANCE, FIRST, RANK, ObjectiveUnavailable, pick_from_front, read_all
from pathrl.sweep.objectives import shown as _shown
from pathrl.sweep.storage import _sqlite_path, _unreadable, check_sqlite, check_storage, safe_url

__all__ = [
    "make_storage",
    "check_sqlite",
    "load_or_create",
    "objective_names",
    "best_single",
    "is_feasible",
    "derive_seed",
    "fail_stale",
    "close_interrupted",
    "fail_stopped",
    "requeue",
    "result_in_run_dir",
    "counted_trials",
    "is_counted",
    "fail_reason",
    "heartbeats",
    "summary",
    "safe_url",
    "SWEEPER_ATTRS",
]

_log = logging.getLogger("pathrl.sweep")

# a RUNNING trial that no sweep process claimed this long after it started is stale
UNCLAIMED_AFTER_S = 600.0

# the user attributes the sweeper writes (the others are the fixed overrides of hydra.sweeper.params)
SWEEPER_ATTRS = frozenset(
    {
        "worker_host",
        "worker_pid",
        "worker_start",
        "run_dir",
        "fail_reason",
        "interrupted",
        "surplus",
        "config_error",
        "completed_from",
        "requeued_from",
        "criteria",
    }
)


def _retry(what: str, fn, tries: int = 6, log: logging.Logger = _log, sqlite: Path | None = None):
    """Call ``fn`` until it succeeds: workers that start at once race to create tables and studies.

    On an SQLite file (``sqlite``), an error that says the file is not a sound database is
    not retried: it is a :class:`ConfigError` naming the file. A lock (``OperationalError``) and a
    duplicate row (``IntegrityError``: another process created the same schema or study first) are retried.
    """
    import sqlalchemy.exc

    for i in range(tries):
        try:
            return fn()
        except (sqlalchemy.exc.SQLAlchemyError, optuna.exceptions.StorageInternalError) as err:
            cause = err if isinstance(err, sqlalchemy.exc.SQLAlchemyError) else err.__cause__
            if (
                sqlite is not None
                and isinstance(cause, sqlalchemy.exc.DatabaseError)
                # locked or busy (OperationalError), or a row another process inserted first (IntegrityError:
                # two processes stamping a new file's schema version at once) is a race, retried
                and not isinstance(cause, (sqlalchemy.exc.OperationalError, sqlalchemy.exc.IntegrityError))
            ):
                raise _unreadable(sqlite, cause.orig if getattr(cause, "orig", None) else cause) from None
            if i == tries - 1:
                raise
            wait = 0.2 * 2**i * (1 + random.random())
            log.info(f"{what}: {type(err).__name__} ({str(err).splitlines()[0][:120]}); retrying in {wait:.1f} s")
            time.sleep(wait)


def make_storage(
    url: str, heartbeat_interval: int | None = 60, grace_period: int | None = None, log: logging.Logger = _log
) -> optuna.storages.RDBStorage:
    """An :class:`optuna.storages.RDBStorage` for ``url`` (creating its tables), with heartbeats.

    A trial whose heartbeat stops for ``grace_period`` seconds (default twice the interval)
    is failed by :func:`fail_stale`: its worker died.
    """
    if not isinstance(url, str) or "://" not in url:
        raise ConfigError(
            f"hydra.sweeper.storage must be a database URL (sqlite:///path or "
            f"postgresql+psycopg2://user@host/db), got {url!r}"
        )
    check_storage(url)  # a bad dialect, a server that does not answer, a locked file: one line, in seconds
    sqlite = _sqlite_path(url)
    if sqlite is not None:
        check_sqlite(url)
        sqlite.parent.mkdir(parents=True, exist_ok=True)

    def stale(study, trial):
        log.warning(
            f"trial {trial.number}: no heartbeat for more than {grace_period or 2 * heartbeat_interval} s "
            f"(its worker died); marked failed"
        )

    kw = {}
    if heartbeat_interval:
        kw = dict(
            heartbeat_interval=int(heartbeat_interval), grace_period=grace_period, heartbeat_stale_trial_callback=stale
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return _retry("creating the storage", lambda: optuna.storages.RDBStorage(url, **kw), log=log, sqlite=sqlite)


def load_or_create(
    storage,
    study_name: str,
    direction: str | list[str] = "maximize",
    sampler=None,
    log: logging.Logger = _log,
    objectives: list[str] | None = None,
) -> optuna.Study:
    """The study ``study_name``, created when missing (safe when several workers start at once).

    ``direction``: one direction, or a list (two objectives, named ``objectives``: the study's
    metric names). An existing study must have the same directions and objectives.
    """
    url = getattr(storage, "url", None)
    directions = [str(direction)] if isinstance(direction, str) else [str(d) for d in direction]
    study = _retry(
        f"creating study {study_name!r}",
        lambda: optuna.create_study(
            storage=storage, study_name=study_name, directions=directions, sampler=sampler, load_if_exists=True
        ),
        log=log,
        sqlite=_sqlite_path(str(url)) if url else None,
    )
    have = [d.name.lower() for d in study.directions]
    if have != [d.lower() for d in directions]:
        key = f"hydra.sweeper.direction{'s' if len(directions) > 1 else ''}="
        key += directions[0] if len(directions) == 1 else f"[{','.join(directions)}]"
        raise ConfigError(
            f"study {study_name!r} exists with direction{'s' if len(have) > 1 else ''} "
            f"{have[0] if len(have) == 1 else have}, not {key} (give this sweep its own hydra.sweeper.study_name)"
        )
    names = list(objectives or [])
    if names == [RANK] and study.metric_names is None and study.get_trials(deepcopy=False):
        raise ConfigError(  # a single-objective study without names: its values are feasible areas
            f"study {study_name!r} exists with objective {FIRST}, not hydra.sweeper.objectives=[{RANK}] "
            f"(resume it with hydra.sweeper.objectives=[{FIRST}] hydra.sweeper.study_name={study_name}, "
            f"or give this sweep its own hydra.sweeper.study_name)"
        )
    if len(directions) == 1 and names in ([], [FIRST]) and study.metric_names not in (None, [FIRST]):
        raise ConfigError(
            f"study {study_name!r} exists with objectives {list(study.metric_names)}, not "
            f"hydra.sweeper.objectives=[{FIRST}] (give this sweep its own hydra.sweeper.study_name)"
        )
    if len(directions) > 1 or (names and names != [FIRST]):
        if study.metric_names is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                study.set_metric_names(names)
        elif list(study.metric_names) != names:
            raise ConfigError(
                f"study {study_name!r} exists with objectives {list(study.metric_names)}, not "
                f"hydra.sweeper.objectives={names} (give this sweep its own hydra.sweeper.study_name)"
            )
    return study


def objective_names(study: optuna.Study) -> list[str]:
    """The study's objectives: its metric names, or ``[feasible_area]`` for a single-objective study."""
    names = study.metric_names
    if names:
        return list(names)
    return [FIRST] if len(study.directions) == 1 else [f"objective_{i}" for i in range(len(study.directions))]


def is_feasible(trial: FrozenTrial) -> bool:
    """Whether every constraint of ``trial`` is met (Optuna: a value at or below 0); True without constraints."""
    return all(v <= 0 for v in trial.constraints.values())


def best_single(study: optuna.Study, complete: list[FrozenTrial]) -> tuple[FrozenTrial, bool]:
    """``(trial, feasible)``: a single-objective study's best trial, the best feasible one when the trials
    have constraints (Optuna's ``best_trial``); when none meets them, the best of all, ``feasible`` False."""
    try:
        return study.best_trial, True
    except ValueError:  # "No feasible trials are completed yet."
        sign = 1 if study.direction == optuna.study.StudyDirection.MINIMIZE else -1
        return min(complete, key=lambda t: (sign * t.value, t.number)), False


def derive_seed(seed: int | None, n_stored: int, distributed: bool = False) -> int | None:
    """The sampler seed of a sweep that starts on a study holding ``n_stored`` trials.

    A fresh study on an SQLite file gets ``seed`` itself; a resumed one a seed derived
    from ``(seed, n_stored)``, so it does not sample the points of the first run again. On a
    server storage (several workers) the host and process are mixed in too, so workers
    started at the same moment do not sample the same points.
    """
    if seed is None:
        return None
    if n_stored == 0 and not distributed:
        return int(seed)
    import os

    import numpy as np

    entropy = [int(seed), int(n_stored)] + ([zlib.crc32(HOST.encode()), os.getpid()] if distributed else [])
    return int(np.random.SeedSequence(entropy).generate_state(1)[0] % (2**31 - 1))


def fail_reason(trial: FrozenTrial) -> str:
    """Why a trial failed (empty for a trial that did not fail)."""
    if trial.state != TrialState.FAIL:
        return ""
    return str(
        trial.user_attrs.get("fail_reason")
        or "interrupted: failed outside the sweep loop (no heartbeat: its worker died)"
    )


def is_counted(trial: FrozenTrial) -> bool:
    """Whether a trial counts towards ``n_trials`` (see the module docstring)."""
    if trial.state == TrialState.WAITING:  # enqueued, not run yet: it counts once it is asked for
        return False
    if any(trial.user_attrs.get(k) for k in ("interrupted", "surplus", "config_error")):
        return False
    if trial.state == TrialState.FAIL and "fail_reason" not in trial.user_attrs:
        return False  # failed by Optuna's heartbeat check
    return True


def counted_trials(trials: Iterable[FrozenTrial]) -> list[FrozenTrial]:
    return [t for t in trials if is_counted(t)]


def result_in_run_dir(
    trial: FrozenTrial, names: list[str] | None = None, details: dict | None = None
) -> tuple[list[float], Path]:
    """``(values, path)``: the objectives ``names`` (default ``[feasible_area]``) read from the trial's
    run directory (:func:`pathrl.sweep.objectives.read_all`, ``details`` its), ``path`` its ``feasible_set.json``: the
    training had finished and written its result. :class:`ObjectiveUnavailable` when one cannot be read
    (missing, half written, not a result)."""
    run_dir = trial.user_attrs.get("run_dir")
    values = read_all(names or [FIRST], run_dir, details=details)
    return values, Path(run_dir) / "feasible_set.json"


def _fail(storage, trial: FrozenTrial, reason: str, **attrs) -> bool:
    try:
        for k, v in attrs.items():
            storage.set_trial_user_attr(trial._trial_id, k, v)
        storage.set_trial_user_attr(trial._trial_id, "fail_reason", reason)
        return bool(storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL))
    except optuna.exceptions.UpdateFinishedTrialError:
        return False  # another worker got there first


def _complete(storage, trial: FrozenTrial, values: list[float], path: Path, **attrs) -> bool:
    try:
        for k, v in attrs.items():
            storage.set_trial_user_attr(trial._trial_id, k, v)
        storage.set_trial_user_attr(trial._trial_id, "completed_from", str(path))
        return bool(storage.set_trial_state_values(trial._trial_id, state=TrialState.COMPLETE, values=values))
    except optuna.exceptions.UpdateFinishedTrialError:
        return False  # another worker got there first


def requeue(study: optuna.Study, trial, log: logging.Logger = _log) -> bool:
    """Enqueue an enqueued trial (``hydra.sweeper.enqueue``) again: it ended without a result that counts.

    The new trial has the same fixed parameters and ``requeued_from: <number>``; a sampled
    trial is not repeated. Returns whether a trial was enqueued.
    """
    frozen = study._storage.get_trial(trial._trial_id)
    params = frozen.system_attrs.get("fixed_params")
    if not params:
        return False
    study.enqueue_trial(dict(params), user_attrs={"requeued_from": frozen.number})
    log.warning(f"trial {frozen.number} was an enqueued trial (hydra.sweeper.enqueue): enqueued again, {params}")
    return True


def close_interrupted(study: optuna.Study, trial, reason: str, log: logging.Logger = _log) -> str:
    """Close a trial whose sweep process will not finish it (killed, stopped, machine lost).

    Its run directory holds its result (``feasible_set.json``: the training had finished; and
    the study's second objective, when it has two): the trial is completed with those values
    (``"complete"``). Otherwise it is failed as ``interrupted`` with ``reason`` (it does not count;
    ``"failed"``) and, when it was an enqueued trial, enqueued again. ``""``: another worker closed
    it first.
    """
    frozen = study._storage.get_trial(trial._trial_id)
    names, details = objective_names(study), {}
    try:
        values, path = result_in_run_dir(frozen, names, details)
    except ObjectiveUnavailable as err:
        why = f" (no result to complete it from: {err})" if len(names) > 1 else ""
        if not _fail(study._storage, frozen, reason, interrupted=True):
            return ""
        log.warning(f"trial {frozen.number}: {reason}; marked failed (it does not count towards n_trials){why}")
        requeue(study, frozen, log=log)
        return "failed"
    if not _complete(study._storage, frozen, values, path, **details):
        return ""
    shown = ", ".join(f"{n} {_shown(n, v)}" for n, v in zip(names, values))
    log.warning(f"trial {frozen.number}: {reason}, after its training had finished; completed from {path} ({shown})")
    return "complete"


def fail_stopped(study: optuna.Study, trial, reason: str, log: logging.Logger = _log) -> None:
    """Fail a trial whose config error stops the sweep (every trial would fail the same way).

    It is marked ``config_error`` (it does not count: the study is not at fault) and, when it
    was an enqueued trial, enqueued again, so a rerun with the config fixed runs it.
    """
    if _fail(study._storage, study._storage.get_trial(trial._trial_id), reason, config_error=True):
        requeue(study, trial, log=log)


def _stale_by_heartbeat(study: optuna.Study) -> list[int] | None:
    """Ids of the RUNNING trials whose heartbeat stopped for the grace period; None: ask Optuna to fail them."""
    storage = study._storage
    interval = getattr(storage, "get_heartbeat_interval", lambda: None)()
    if not interval:
        return []
    get = getattr(storage, "_get_stale_trial_ids", None)  # what optuna.storages.fail_stale_trials uses
    return None if get is None else list(get(study._study_id))


def fail_stale(study: optuna.Study, log: logging.Logger = _log) -> int:
    """Close the trials left RUNNING by a dead sweep (:func:`close_interrupted`); return how many.

    A trial asked by a process on this machine that is gone (or whose pid now belongs to
    another process) is stale at once; a trial of another machine once its heartbeat has
    stopped for the grace period.
    """
    n = 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        host, pid = t.user_attrs.get("worker_host"), t.user_attrs.get("worker_pid")
        if host is None or pid is None:  # killed between asking for the trial and claiming it
            age = (datetime.datetime.now() - t.datetime_start).total_seconds() if t.datetime_start else 0.0
            if age < UNCLAIMED_AFTER_S:
                continue
            reason = f"interrupted: never claimed by a sweep process in {age:.0f} s"
        elif host != HOST or process_start(pid) == t.user_attrs.get("worker_start"):
            continue
        else:
            reason = f"interrupted: its sweep process (pid {pid} on {host}) is gone"
        n += bool(close_interrupted(study, t, reason, log=log))
    stale = _stale_by_heartbeat(study)
    if stale is None:  # an Optuna storage without the private helper: Optuna fails them (they do not count)
        before = len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)
        return n + len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,))) - before
    if not stale:  # none, or heartbeats off (heartbeat_interval: null)
        return n
    backend = getattr(study._storage, "_backend", study._storage)  # a study's RDBStorage is wrapped in a cache
    grace = getattr(backend, "grace_period", None) or 2 * study._storage.get_heartbeat_interval()
    for tid in stale:
        t = study._storage.get_trial(tid)
        if t.state != TrialState.RUNNING:
            continue
        where = f" on {t.user_attrs['worker_host']}" if t.user_attrs.get("worker_host") else ""
        n += bool(
            close_interrupted(
                study, t, f"interrupted: no heartbeat for more than {grace} s (its worker{where} died)", log=log
            )
        )
    return n


def is_surplus(study: optuna.Study, trial: optuna.Trial, n_trials: int) -> bool:
    """Whether ``n_trials`` counted trials precede this one (workers raced past the total)."""
    before = [t for t in study.get_trials(deepcopy=False) if t.number < trial.number and is_counted(t)]
    return len(before) >= n_trials


def close_surplus(study: optuna.Study, trial: optuna.Trial, n_trials: int) -> None:
    trial.set_user_attr("surplus", True)
    trial.set_user_attr("fail_reason", f"not run: the study reached n_trials={n_trials} (workers raced)")
    study.tell(trial, state=TrialState.FAIL)


@contextlib.contextmanager
def heartbeats(storage, trial_ids: list[int], interval: int | None, log: logging.Logger = _log) -> Iterator[None]:
    """Record the trials' heartbeats every ``interval`` seconds while the block runs."""
    if not interval or not trial_ids:
        yield
        return
    stop = threading.Event()

    def beat() -> None:
        while True:
            for tid in trial_ids:
                try:
                    storage.record_heartbeat(tid)
                except Exception as err:  # a lost connection: the next beat retries
                    log.debug(f"heartbeat of trial id {tid}: {err}")
            if stop.wait(float(interval)):
                return

    thread = threading.Thread(target=beat, name="pathrl-sweep-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def summary(study: optuna.Study, tolerance: float = DEFAULT_TOLERANCE) -> str:
    """``"12 trials: 10 complete, 2 failed; best 231,000 at trial 7 {...}"``; with two objectives, the
    Pareto front's trials and best.yaml's pick (:func:`pathrl.sweep.objectives.pick_from_front`)."""
    trials = study.get_trials(deepcopy=False)
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.state.name.lower()] = counts.get(t.state.name.lower(), 0) + 1
    text = f"{len(trials)} trials: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    if not complete:
        return text + "; no trial completed"
    if len(study.directions) == 1:
        best, feasible = best_single(study, complete)
        name = objective_names(study)[0]
        shown = _shown(name, best.value)
        return (
            text
            + f"; best {name} {shown} at trial {best.number} {best.params}"
            + ("" if feasible else " (no trial meets the constraints: the best of all)")
        )
    names = objective_names(study)
    front = {t.number: t for t in study.best_trials}
    best = front[pick_from_front({n: t.values for n, t in front.items()}, tolerance)]
    return (
        text + f"; Pareto front: trials {sorted(front)}; picked trial {best.number} "
        f"({names[0]} {best.values[0]:,.0f}, {names[1]} {best.values[1]:.4g}) {best.params}"
    )
