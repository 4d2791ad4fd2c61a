"""The error types of pathrl and the CLI wrapper that prints them in one line (docs/errors.md).

* :class:`ConfigError`: bad input (a config value, a tool argument, a start point, a run directory
  that is not one); ``error: ...`` on stderr, exit status 2, before any work.
* :class:`RunFault`: a fault of the machine met while running (a read-only or full disk, a file
  where a directory belongs); exit status 1. :class:`TrainingDiverged` (a NaN or infinite loss or
  episode return) is one.

``PATHRL_TRACEBACK=1`` shows the traceback instead of the one line.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import NoReturn

__all__ = [
    "ConfigError",
    "RunFault",
    "TrainingDiverged",
    "EXIT_BAD_INPUT",
    "EXIT_FAULT",
    "check_writable",
    "exit_code",
    "from_hydra",
    "from_os_error",
    "one_line",
    "one_line_errors",
    "report",
    "show_tracebacks",
]

EXIT_BAD_INPUT = 2
EXIT_FAULT = 1


class ConfigError(ValueError):
    """Bad input: a config value, a start point, a run directory, a log file.

    The message names the key (or file) and the bad value, in one line.
    """


class RunFault(RuntimeError):
    """A fault met while running, not of the input: the file system refused a write (read-only, full,
    a file where a directory belongs), or training diverged. The message names the path or what failed."""


class TrainingDiverged(RunFault):
    """A loss or an episode return became NaN or infinite; the message names the frame and the quantity.

    Under pathrl's Optuna sweeper it is a failed trial with this reason (docs/sweeps.md)."""


PROBE_NAME = ".pathrl-write-probe"


def check_writable(path: str | os.PathLike, key: str) -> None:
    """``path`` is a directory that takes a file (a 4 KiB probe, written, synced and removed), or does not
    exist yet and the nearest existing directory above it may be written (and its disk is not full).

    Raises:
        RunFault: ``<key>=<path>: <what is wrong>`` (a file in the way, read-only, no space left).
    """
    path = Path(path)
    where = path
    while not where.exists() and not where.is_symlink() and where != where.parent:
        where = where.parent
    if not where.is_dir():
        raise RunFault(f"{key}={path}: {where} is not a directory")
    if where != path:  # made later (by Hydra, by the tool): writable, with room
        if not os.access(where, os.W_OK | os.X_OK):
            raise RunFault(f"{key}={path}: cannot create it, {where} is not writable")
        st = os.statvfs(where)
        if st.f_blocks and st.f_bavail == 0 and st.f_bfree == 0:
            raise RunFault(f"{key}={path}: cannot create it, no space left on the device of {where}")
        return
    probe = path / PROBE_NAME
    try:
        with open(probe, "wb") as f:
            f.write(b"\0" * 4096)
            f.flush()
            os.fsync(f.fileno())
    except OSError as err:
        raise RunFault(f"{key}={path}: cannot write into it ({err.strerror or err})") from None
    finally:
        try:
            probe.unlink()
        except OSError:
            pass


def show_tracebacks() -> bool:
    """``PATHRL_TRACEBACK`` is set (to anything but ``0`` or the empty string)."""
    return os.environ.get("PATHRL_TRACEBACK", "") not in ("", "0")


def one_line(err: BaseException | str) -> str:
    """The message of ``err`` flattened to one line (blank lines dropped, the rest joined with ``; ``)."""
    lines = [ln.strip() for ln in str(err).strip().splitlines() if ln.strip()]
    return "; ".join(lines) or type(err).__name__


def from_os_error(err: OSError, where: str | os.PathLike | None = None) -> RunFault:
    """``err`` as a :class:`RunFault` naming its path (``where`` when the error names none)."""
    path = err.filename if err.filename is not None else where
    what = err.strerror or one_line(err)
    if err.filename2 is not None:
        path = f"{path} -> {err.filename2}"
    return RunFault(f"{path}: {what}" if path is not None else what)


def from_hydra(err: Exception) -> ConfigError | None:
    """A one-line :class:`ConfigError` for Hydra's composition and override errors, None for others.

    Hydra's messages span several lines (the override, a hint, the key, the object type); the key and
    what is wrong are kept.
    """
    import re

    from hydra.errors import HydraException, MissingConfigException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    if not isinstance(err, (HydraException, OmegaConfBaseException)):
        return None
    text = str(err)
    cause = "" if err.__cause__ is None else str(err.__cause__)
    if isinstance(err, OmegaConfBaseException) and getattr(err, "full_key", None):
        return ConfigError(f"{err.full_key}: {one_line(text.split('full_key:')[0])}")
    if isinstance(err, MissingConfigException):
        m = re.search(r"Could not find '([^']+)/([^'/]+)'", text)
        options = list(getattr(err, "options", None) or []) or re.findall(
            r"^\t(\S+)$", text.split("Config search")[0], re.M
        )
        if m:
            group, name = m.groups()
            choices = f" (choose from {', '.join(options)})" if options else ""
            return ConfigError(f"{group}={name} is not a known {group}{choices}")
        return ConfigError(one_line(text.split("Config search path")[0]))
    if isinstance(err, OverrideParseException):
        m = re.search(r"string: (.*) out of \[", text) or re.search(r"Error parsing override '([^']*)'", text)
        lines = [ln for ln in text.splitlines()[1:] if ln.strip() and not ln.startswith(("See ", "Error parsing"))]
        detail = one_line("\n".join(lines)) or "syntax error"
        where = m.group(1) if m else "an override"
        return ConfigError(f"{where}: not a valid override ({detail}; Hydra's override grammar)")
    m = re.search(r"Could not override '([^']+)'", text)
    if m and ("not in struct" in cause or "Key not found" in cause):
        return ConfigError(f"{m.group(1)} is not a config key")
    m = re.search(r"An item is already at '([^']+)'", text)
    if m:
        return ConfigError(f"{m.group(1)} is already a config key: set it without the + prefix")
    m = re.search(r"Could not delete from config\. '([^']+)' does not exist", text)
    if m:
        return ConfigError(f"{m.group(1)} is not a config key (nothing to delete)")
    m = re.search(r"full_key: (\S+)", cause)
    if m:
        return ConfigError(f"{m.group(1)}: {one_line(cause.split('full_key:')[0])}")
    return ConfigError(one_line(text) + (f" ({one_line(cause)})" if cause else ""))


def exit_code(err: BaseException) -> int | None:
    """2 for bad input, 1 for a fault met while running, None for anything else (a bug: its traceback)."""
    if isinstance(err, ConfigError):
        return EXIT_BAD_INPUT
    if isinstance(err, (RunFault, OSError)):
        return EXIT_FAULT
    return None


def report(err: BaseException) -> NoReturn:
    """Print ``error: <one line>`` on stderr and exit with :func:`exit_code` of ``err``."""
    if isinstance(err, OSError):
        err = from_os_error(err)
    print(f"error: {one_line(err)}", file=sys.stderr, flush=True)
    sys.exit(exit_code(err) or EXIT_FAULT)


def one_line_errors(main):
    """Decorate a CLI entry point: a :class:`ConfigError` becomes ``error: ...`` on stderr, exit 2; a
    :class:`RunFault` or an ``OSError`` (naming its path), exit 1 (docs/errors.md).

    Set ``PATHRL_TRACEBACK=1`` to see the traceback instead.
    """

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except (ConfigError, RunFault, OSError) as err:
            if show_tracebacks() or isinstance(err, BrokenPipeError):
                raise
            report(err)

    return wrapper
