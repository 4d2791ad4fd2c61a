"""An Optuna study as pathrl's sweeps keep it: storage, stale trials, the trial count, heartbeats.

Which trials count towards ``n_trials``: every trial in the study except those that
never produced a result because their sweep was interrupted (killed, machine lost) and
those closed unrun as surplus when workers raced past the total. A failed trial (the
training raised or diverged) counts: it was evaluated.

Trial user attributes written by the sweeper:
``worker_host``, ``worker_pid``, ``worker_start`` (the process that asked for it),
``run_dir`` (its Hydra run directory), ``fail_reason`` (one line, for every failed trial),
``interrupted`` / ``surplus`` (true on the trials that do not count).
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

import optuna
from optuna.trial import FrozenTrial, TrialState

from pathrl.errors import ConfigError
from pathrl.sweep import HOST, process_start

__all__ = ["make_storage", "load_or_create", "derive_seed", "fail_stale", "fail_interrupted", "counted_trials", "is_counted",
           "fail_reason", "heartbeats", "summary", "safe_url"]

_log = logging.getLogger("pathrl.sweep")

# a RUNNING trial that no sweep process claimed this long after it started is stale
UNCLAIMED_AFTER_S = 600.0


def safe_url(url: str) -> str:
    """The storage URL with its password hidden (for logs)."""
    try:
        import sqlalchemy.engine.url

        return sqlalchemy.engine.url.make_url(url).render_as_string(hide_password=True)
    except Exception:
        return url


def _retry(what: str, fn, tries: int = 6, log: logging.Logger = _log):
    """Call ``fn`` until it succeeds: workers that start at once race to create tables and studies."""
    import sqlalchemy.exc

    for i in range(tries):
        try:
            return fn()
        except (sqlalchemy.exc.SQLAlchemyError, optuna.exceptions.StorageInternalError) as err:
            if i == tries - 1:
                raise
            wait = 0.2 * 2**i * (1 + random.random())
            log.info(f"{what}: {type(err).__name__} ({str(err).splitlines()[0][:120]}); retrying in {wait:.1f} s")
            time.sleep(wait)


def make_storage(url: str, heartbeat_interval: int | None = 60, grace_period: int | None = None,
                 log: logging.Logger = _log) -> optuna.storages.RDBStorage:
    """An :class:`optuna.storages.RDBStorage` for ``url`` (creating its tables), with heartbeats.

    A trial whose heartbeat stops for ``grace_period`` seconds (default twice the interval)
    is failed by :func:`fail_stale`: its worker died.
    """
    if not isinstance(url, str) or "://" not in url:
        raise ConfigError(f"hydra.sweeper.storage must be a database URL (sqlite:///path or "
                          f"postgresql+psycopg2://user@host/db), got {url!r}")
    if url.startswith("sqlite:///"):
        from pathlib import Path

        Path(url[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)

    def stale(study, trial):
        log.warning(f"trial {trial.number}: no heartbeat for more than {grace_period or 2 * heartbeat_interval} s "
                    f"(its worker died); marked failed")

    kw = {}
    if heartbeat_interval:
        kw = dict(heartbeat_interval=int(heartbeat_interval), grace_period=grace_period,
                  heartbeat_stale_trial_callback=stale)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return _retry("creating the storage", lambda: optuna.storages.RDBStorage(url, **kw), log=log)


def load_or_create(storage, study_name: str, direction: str = "maximize", sampler=None,
                   log: logging.Logger = _log) -> optuna.Study:
    """The study ``study_name``, created when missing (safe when several workers start at once)."""
    study = _retry(f"creating study {study_name!r}", lambda: optuna.create_study(
        storage=storage, study_name=study_name, direction=direction, sampler=sampler, load_if_exists=True), log=log)
    if study.direction.name.lower() != str(direction).lower():
        raise ConfigError(f"study {study_name!r} exists with direction {study.direction.name.lower()}, "
                          f"not hydra.sweeper.direction={direction}")
    return study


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
    return str(trial.user_attrs.get("fail_reason") or
               "interrupted: failed outside the sweep loop (no heartbeat: its worker died)")


def is_counted(trial: FrozenTrial) -> bool:
    """Whether a trial counts towards ``n_trials`` (see the module docstring)."""
    if trial.user_attrs.get("interrupted") or trial.user_attrs.get("surplus"):
        return False
    if trial.state == TrialState.FAIL and "fail_reason" not in trial.user_attrs:
        return False  # failed by Optuna's heartbeat check
    return True


def counted_trials(trials: Iterable[FrozenTrial]) -> list[FrozenTrial]:
    return [t for t in trials if is_counted(t)]


def _fail(storage, trial: FrozenTrial, reason: str, **attrs) -> bool:
    try:
        for k, v in attrs.items():
            storage.set_trial_user_attr(trial._trial_id, k, v)
        storage.set_trial_user_attr(trial._trial_id, "fail_reason", reason)
        return bool(storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL))
    except optuna.exceptions.UpdateFinishedTrialError:
        return False  # another worker got there first


def fail_interrupted(study: optuna.Study, trial, reason: str) -> None:
    """Close a trial this process will not finish as failed and ``interrupted`` (it does not count)."""
    _fail(study._storage, trial, reason, interrupted=True)


def fail_stale(study: optuna.Study, log: logging.Logger = _log) -> int:
    """Mark the trials left RUNNING by a dead sweep as failed (``interrupted``); return how many.

    A trial asked by a process on this machine that is gone (or whose pid now belongs to
    another process) is stale at once; a trial of another machine once its heartbeat has
    stopped for the grace period (Optuna's heartbeat check).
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
        if _fail(study._storage, t, reason, interrupted=True):
            n += 1
            log.warning(f"trial {t.number}: {reason}; marked failed (it does not count towards n_trials)")
    before = len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
    return n + len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,))) - before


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


def summary(study: optuna.Study) -> str:
    """``"12 trials: 10 complete, 2 failed; best 231,000 at trial 7 {...}"``."""
    trials = study.get_trials(deepcopy=False)
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.state.name.lower()] = counts.get(t.state.name.lower(), 0) + 1
    text = f"{len(trials)} trials: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    if complete:
        best = study.best_trial
        text += f"; best feasible_area {best.value:,.0f} at trial {best.number} {best.params}"
    else:
        text += "; no trial completed"
    return text
