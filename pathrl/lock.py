"""One writer per run directory: an exclusive ``fcntl.flock`` on ``<run>/.lock``, held for the run's life.

``python -m pathrl.train`` takes it before anything is written (a resume before Hydra writes into the run;
a new run in an existing directory too), :func:`pathrl.train.train` takes it otherwise (a sweep's trial);
``pathrl.evaluate`` and ``pathrl.export`` take it when they write into the run (:func:`lock_inside`). The
kernel releases it when the process ends, killed or not, so a killed run resumes. A second writer gets
:class:`RunLocked` (a one-line :class:`~pathrl.errors.ConfigError`, exit status 2) naming the directory and
the holder's pid, and has written nothing: it only opens the lock file that the holder made.

Examples:
    >>> import tempfile
    >>> run = tempfile.mkdtemp()
    >>> lock_run(run, "resume")
    True
    >>> lock_run(run, "resume")  # this process holds it already
    True
    >>> holder(run) == os.getpid()
    True
    >>> release_run(run)
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from pathrl.errors import ConfigError, RunFault

__all__ = ["LOCK_NAME", "RunLocked", "holder", "lock_run", "lock_inside", "release_run", "holds_run"]

LOCK_NAME = ".lock"
_HELD: dict[Path, int] = {}  # run directory (resolved) -> the open lock file this process holds
_CREATED: set[Path] = set()  # the run directories of _HELD whose lock file this process made

# what only a run writes (a file, or a directory: "/" at the end): a directory with one of them holds a run
# (finished or not; Hydra writes .hydra/config.yaml as the run starts)
RUN_MARKS = (
    ".hydra/config.yaml",
    "checkpoints/last.pt",
    "metrics/scalars/",
    "episodes.mcap",
    "feasible_set.json",
    "policy.pt2",
)


class RunLocked(ConfigError):
    """Another process holds the run directory's lock (it is training, resuming or writing into the run)."""


def holds_run(path: str | os.PathLike) -> str | None:
    """The first of :data:`RUN_MARKS` that ``path`` holds (a run, finished or not), None when it holds none."""
    path = Path(path)
    for mark in RUN_MARKS:
        p = path / mark.rstrip("/")
        if p.is_dir() if mark.endswith("/") else p.is_file():
            return mark.rstrip("/")
    return None


def holder(path: str | os.PathLike) -> int | None:
    """The pid written in ``<path>/.lock`` by the process that took the lock last (None: unknown)."""
    try:
        return int((Path(path) / LOCK_NAME).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def lock_run(path: str | os.PathLike, key: str) -> bool:
    """Take the exclusive lock of the run directory ``path`` (it must exist) for this process.

    Returns False when the lock file can be neither created nor opened (a read-only directory: the caller's
    write check reports it); True when this process holds the lock (it may already have).

    Raises:
        RunLocked: another process holds it: ``<key>=<path>: ... by another process (pid <n>) ...``.
    """
    path = Path(path)
    where = path.resolve()
    if where in _HELD:
        return True
    lock = where / LOCK_NAME
    for _ in range(3):  # a lock file that its creator removed while this process waited: open the new one
        opened = _open(lock)
        if opened is None:
            return False
        fd, created = opened
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise RunFault(f"{lock}: cannot lock it ({err.strerror or err})") from None
            pid = holder(where)
            by = f"another process (pid {pid})" if pid is not None else "another process"
            then = f"stop it and resume with resume={path}" if key in ("resume", "hydra.run.dir") else "run this again"
            raise RunLocked(
                f"{key}={path}: the run directory is being written by {by}; wait for it to end, or {then}"
            ) from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    else:
        return False
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
    except OSError:
        pass  # a read-only lock file: the lock holds, its pid is not recorded
    _HELD[where] = fd
    if created:
        _CREATED.add(where)
    return True


def _open(lock: Path) -> tuple[int, bool] | None:
    """``lock`` opened (made if missing; read-only if it cannot be written: flock works on it too) and whether
    this call made it; None when it can be neither made nor opened."""
    for flags, created in ((os.O_RDWR | os.O_CREAT | os.O_EXCL, True), (os.O_RDWR, False), (os.O_RDONLY, False)):
        try:
            return os.open(lock, flags | os.O_CLOEXEC, 0o644), created
        except OSError:
            continue
    return None


def lock_inside(run: str | os.PathLike, target: str | os.PathLike, key: str = "run") -> Path | None:
    """The lock of the run directory ``run`` (:func:`lock_run`) when ``target``, a file or directory a tool
    writes (``pathrl.evaluate``'s ``out``, ``pathrl.export``'s ONNX file), lies inside it: the locked directory
    (release it with :func:`release_run`), or None: ``target`` is elsewhere, this process holds the lock
    already (its holder releases it), or the lock file cannot be made (the caller's write check reports it).

    Raises:
        RunLocked: another process holds the run's lock (``<key>=<run>: ... (pid <n>) ...``).
    """
    run = Path(run)
    where = run.resolve()
    if where in _HELD or not Path(target).resolve().is_relative_to(where):
        return None
    return run if lock_run(run, key) else None


def release_run(path: str | os.PathLike, remove: bool = False) -> None:
    """Release the lock this process holds on ``path`` (nothing when it holds none). The lock file stays,
    unless ``remove`` and this process made it (a tool that writes into a finished run leaves it as it was)."""
    where = Path(path).resolve()
    fd = _HELD.pop(where, None)
    if fd is None:
        return
    if remove and where in _CREATED:
        try:
            (where / LOCK_NAME).unlink()  # while held: a process that opened it sees it gone (lock_run's check)
        except OSError:
            pass
    _CREATED.discard(where)
    os.close(fd)  # closing the file releases the flock
