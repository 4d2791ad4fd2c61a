"""``hydra.sweeper.storage`` checked before any work: one line, in seconds, instead of a retried traceback.

:func:`check_storage` parses the URL, loads its dialect and driver and, for a server database, connects
once with a short timeout (:data:`CONNECT_TIMEOUT_S`); an SQLite file is checked by
:func:`check_sqlite` (a truncated or foreign file) and :func:`check_sqlite_lock`
(another process holds a lock on it for longer than :data:`LOCK_WAIT_S`). :func:`check_storage_key`, before
Hydra writes a file, refuses a password written into the URL (:func:`check_no_password`) and names an
interpolation that does not resolve.

Examples:
    >>> try:
    ...     check_storage("nosuchdb://host/db")
    ... except ConfigError as err:
    ...     print(err)
    hydra.sweeper.storage=nosuchdb://host/db: unknown database dialect 'nosuchdb' (e.g. sqlite:///path, postgresql://...)
"""

from __future__ import annotations

import re
import sqlite3
from pathlib import Path

from pathrl.errors import ConfigError, RunFault

__all__ = [
    "CONNECT_TIMEOUT_S",
    "LOCK_WAIT_S",
    "check_no_password",
    "check_storage_key",
    "check_storage",
    "check_sqlite",
    "check_sqlite_lock",
    "safe_url",
]

KEY = "hydra.sweeper.storage"
CONNECT_TIMEOUT_S = 5
LOCK_WAIT_S = 5.0


def _safe(url: str) -> str:
    return safe_url(url)


def safe_url(url: str) -> str:
    """The storage URL with its password hidden (for logs)."""
    try:
        import sqlalchemy.engine.url

        return sqlalchemy.engine.url.make_url(url).render_as_string(hide_password=True)
    except Exception:
        return url


_HOLE = "PATHRLINTERPOLATION"  # stands for an ``${...}`` while the URL's text is parsed


def _holes(text: str) -> str:
    """``text`` with each outermost ``${...}`` interpolation replaced by :data:`_HOLE`."""
    out, depth, i = [], 0, 0
    while i < len(text):
        if text.startswith("${", i):
            out.append(_HOLE if depth == 0 else "")
            depth, i = depth + 1, i + 2
        elif depth and text[i] == "}":
            depth, i = depth - 1, i + 1
        else:
            out.append("" if depth else text[i])
            i += 1
    return "".join(out)


def check_no_password(text: object) -> None:
    """``hydra.sweeper.storage`` as the config holds it (interpolations unresolved) has no literal password.

    Hydra saves the command line's overrides and the config unresolved in every trial's ``.hydra/``: a password
    typed into the URL would be on disk in every run directory.
    The password is given by libpq (``PGPASSWORD``, ``~/.pgpass``) or by an interpolation that stays unresolved
    in the saved files, ``${oc.env:PATHRL_DB_PASSWORD}`` (docs/sweeps.md, *The database password*).

    Raises:
        ConfigError: the URL's password holds literal text, before any file is written.

    Examples:
        >>> check_no_password("postgresql+psycopg2://me:${oc.env:PATHRL_DB_PASSWORD}@host/db")
        >>> check_no_password("postgresql+psycopg2://me@host/db")
        >>> try:
        ...     check_no_password("postgresql+psycopg2://me:hunter2@host/db")
        ... except ConfigError as err:
        ...     print(str(err).split(": ")[0], "PGPASSWORD" in str(err))
        hydra.sweeper.storage=postgresql+psycopg2://me:***@host/db True
    """
    if not isinstance(text, str) or "://" not in text:
        return
    try:
        from sqlalchemy.engine.url import make_url

        parsed = make_url(_holes(text))
    except Exception:  # not a URL: check_storage names it once resolved
        return
    if parsed.password is None or not str(parsed.password).replace(_HOLE, ""):
        return
    shown = parsed.render_as_string(hide_password=True).replace(_HOLE, "${...}")
    raise ConfigError(
        f"{KEY}={shown}: a password in the URL would be written into every trial's .hydra/hydra.yaml; leave it out "
        "and give it in PGPASSWORD or ~/.pgpass, or as ${oc.env:PATHRL_DB_PASSWORD} in the URL "
        "(docs/sweeps.md, The database password)"
    )


def check_storage_key(sweeper: object) -> None:
    """``hydra.sweeper.storage`` of a composed config (its ``hydra.sweeper`` node): no literal password
    (:func:`check_no_password`, on the unresolved text), its interpolations resolve, and an SQLite file's
    directory exists.

    Raises:
        ConfigError: a literal password; an interpolation that does not resolve, e.g. an unset variable
            (``hydra.sweeper.storage: environment variable 'PATHRL_DB_PASSWORD' is not set ...``); an SQLite
            file in a directory that does not exist.
    """
    from omegaconf import OmegaConf

    if not OmegaConf.is_config(sweeper) or "storage" not in sweeper:
        return
    check_no_password(OmegaConf.to_container(sweeper, resolve=False).get("storage"))
    try:
        url = sweeper.get("storage")
    except Exception as err:  # omegaconf's InterpolationResolutionError, several lines
        msg = _first_line(err)
        unset = re.search(r"Environment variable '([^']+)' not found", msg)
        if unset:
            raise ConfigError(
                f"{KEY}: environment variable {unset[1]!r} is not set (export it; docs/sweeps.md, "
                "The database password)"
            ) from None
        raise ConfigError(f"{KEY}: {msg}") from None
    path = _sqlite_path(url) if isinstance(url, str) else None
    if path is not None and str(path) not in ("", ":memory:") and not path.parent.is_dir():
        raise ConfigError(  # a given file's directory is not made (a typo would scatter studies); null's is
            f"{KEY}={url}: the directory {path.parent} does not exist (make it, or leave {KEY} null: "
            "<hydra.sweep.dir>/<study_name>/study.db)"
        )


def _sqlite_path(url: str) -> Path | None:
    return Path(url[len("sqlite:///") :]) if url.startswith("sqlite:///") else None


def _unreadable(path: Path, err: BaseException) -> ConfigError:
    msg = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
    return ConfigError(
        f"{path}: not a readable Optuna study database ({msg}); restore it, or move it away "
        f"to start a new study (hydra.sweeper.storage)"
    )


def check_sqlite(url: str) -> None:
    """Raise :class:`ConfigError` naming the file when ``url`` is an SQLite file that is not a sound
    database (truncated, overwritten): SQLite's ``PRAGMA quick_check``, read-only, before any work.

    A missing or empty file is fine (the storage creates it); a locked one is left to the storage.
    """
    import sqlite3

    path = _sqlite_path(url)
    if path is None or not path.is_file() or path.stat().st_size == 0:
        return
    try:
        con = sqlite3.connect(f"{path.absolute().as_uri()}?mode=ro", uri=True, timeout=LOCK_WAIT_S)
        try:
            rows = con.execute("PRAGMA quick_check").fetchall()
        finally:
            con.close()
    except sqlite3.OperationalError:  # locked, busy: not a sign of a bad file (check_sqlite_lock names a lock)
        return
    except sqlite3.DatabaseError as err:  # "file is not a database", "database disk image is malformed"
        raise _unreadable(path, err) from None
    if rows != [("ok",)]:
        raise _unreadable(path, ValueError(f"quick_check: {rows[0][0] if rows else 'no answer'}"))


def _first_line(err: BaseException) -> str:
    orig = getattr(err, "orig", None) or err
    return (str(orig).strip().splitlines() or [type(orig).__name__])[0][:200]


def check_storage(url: str) -> None:
    """``url`` is a database URL whose dialect and driver load, and whose server answers.

    Raises:
        ConfigError: not a URL, an unknown dialect, a driver that is not installed, a server that does not
            answer within :data:`CONNECT_TIMEOUT_S` or refuses the login; naming ``hydra.sweeper.storage``
            (its password hidden).
        RunFault: an SQLite file locked by another process (:func:`check_sqlite_lock`).
    """
    import sqlalchemy
    import sqlalchemy.exc
    from sqlalchemy.engine.url import make_url

    if not isinstance(url, str) or "://" not in url:
        raise ConfigError(f"{KEY} must be a database URL (sqlite:///path or postgresql+psycopg2://...), got {url!r}")
    try:
        parsed = make_url(url)
    except sqlalchemy.exc.ArgumentError as err:
        raise ConfigError(f"{KEY}={_safe(url)}: not a database URL ({_first_line(err)})") from None
    try:
        parsed.get_dialect()
    except sqlalchemy.exc.NoSuchModuleError:
        raise ConfigError(
            f"{KEY}={_safe(url)}: unknown database dialect {parsed.drivername!r} (e.g. sqlite:///path, postgresql://...)"
        ) from None
    except ImportError as err:
        raise ConfigError(f"{KEY}={_safe(url)}: its database driver is not installed ({err})") from None
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            check_sqlite_lock(Path(parsed.database))  # first: a locked file would hold up check_sqlite's read too
        check_sqlite(url)
        return
    timed = parsed.get_backend_name() in ("postgresql", "mysql")  # their drivers take connect_timeout (s)
    connect_args = {"connect_timeout": CONNECT_TIMEOUT_S} if timed else {}
    try:
        engine = sqlalchemy.create_engine(parsed, connect_args=connect_args, poolclass=sqlalchemy.pool.NullPool)
    except ImportError as err:
        raise ConfigError(f"{KEY}={_safe(url)}: its database driver is not installed ({err})") from None
    try:
        with engine.connect():
            pass
    except sqlalchemy.exc.DBAPIError as err:
        raise ConfigError(f"{KEY}={_safe(url)}: cannot connect to the database ({_first_line(err)})") from None
    finally:
        engine.dispose()


def check_sqlite_lock(path: Path, wait_s: float = LOCK_WAIT_S) -> None:
    """The SQLite file ``path`` (when it exists) can be locked for writing within ``wait_s`` seconds: a write
    transaction is begun and rolled back (nothing is written).

    Raises:
        RunFault: ``<path>: the study database is locked by another process ...`` (exit status 1).
    """
    if not path.is_file() or path.stat().st_size == 0:
        return
    try:
        con = sqlite3.connect(f"{path.absolute().as_uri()}?mode=rw", uri=True, timeout=wait_s, isolation_level=None)
        try:
            con.execute("BEGIN IMMEDIATE")
            con.execute("ROLLBACK")
        finally:
            con.close()
    except sqlite3.DatabaseError as err:  # a damaged file is check_sqlite's to name
        if isinstance(err, sqlite3.OperationalError) and ("locked" in str(err) or "busy" in str(err)):
            raise RunFault(
                f"{path}: the study database is locked by another process (for more than {wait_s:g} s); end it, "
                f"or give the sweep another {KEY}"
            ) from None
