"""One writer per run directory: an exclusive ``fcntl.flock`` on ``<run>/.lock``, held for the run's life.

``python -m pathrl.train`` takes it before anything is written (a resume before Hydra writes into the run;
a new run in an existing directory too), :func:`pathrl.train.train` takes it otherwise; the kernel releases
it when the process ends, killed or not, so a killed run resumes. A second writer gets :class:`RunLocked`
(a one-line :class:`~pathrl.errors.ConfigError`, exit status 2) naming the directory and the holder's pid,
and has written nothing: it only opens the lock file that the holder made.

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

__all__ = ["LOCK_NAME", "RunLocked", "holder", "lock_run", "release_run", "holds_run"]

LOCK_NAME = ".lock"
_HELD: dict[Path, int] = {}  # run directory (resolved) -> the open lock file this process holds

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
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError:
        try:
            fd = os.open(lock, os.O_RDONLY | os.O_CLOEXEC)  # flock works on a read-only file too
        except OSError:
            return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        os.close(fd)
        if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise RunFault(f"{lock}: cannot lock it ({err.strerror or err})") from None
        pid = holder(where)
        by = f"another process (pid {pid})" if pid is not None else "another process"
        raise RunLocked(
            f"{key}={path}: the run directory is being written by {by}; wait for it to end, or stop it and "
            f"resume with resume={path}"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
    except OSError:
        pass  # a read-only lock file: the lock holds, its pid is not recorded
    _HELD[where] = fd
    return True


def release_run(path: str | os.PathLike) -> None:
    """Release the lock this process holds on ``path`` (nothing when it holds none). The lock file stays."""
    fd = _HELD.pop(Path(path).resolve(), None)
    if fd is not None:
        os.close(fd)  # closing the file releases the flock
