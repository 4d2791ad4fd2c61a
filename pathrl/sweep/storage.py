"""``hydra.sweeper.storage`` checked before any work: one line, in seconds, instead of a retried traceback.

:func:`check_storage` parses the URL, loads its dialect and driver and, for a server database, connects
once with a short timeout (:data:`CONNECT_TIMEOUT_S`); an SQLite file is checked by
:func:`pathrl.sweep.studies.check_sqlite` (a truncated or foreign file) and :func:`check_sqlite_lock`
(another process holds a lock on it for longer than :data:`LOCK_WAIT_S`).

Examples:
    >>> try:
    ...     check_storage("nosuchdb://host/db")
    ... except ConfigError as err:
    ...     print(err)
    hydra.sweeper.storage=nosuchdb://host/db: unknown database dialect 'nosuchdb' (e.g. sqlite:///path, postgresql://...)
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from pathrl.errors import ConfigError, RunFault

__all__ = ["CONNECT_TIMEOUT_S", "LOCK_WAIT_S", "check_storage", "check_sqlite_lock"]

KEY = "hydra.sweeper.storage"
CONNECT_TIMEOUT_S = 5
LOCK_WAIT_S = 5.0


def _safe(url: str) -> str:
    from pathrl.sweep.studies import safe_url

    return safe_url(url)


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
        from pathrl.sweep.studies import check_sqlite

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
