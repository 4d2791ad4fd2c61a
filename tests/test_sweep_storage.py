"""``hydra.sweeper.storage`` is checked before any work (pathrl/sweep/storage.py): a URL whose dialect does
not exist, a server that does not answer, an SQLite study locked by another process are each one line, and
the sweep writes nothing.
"""

from __future__ import annotations

import hashlib
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from test_sweep import postgres_url  # noqa: F401 (a throwaway PostgreSQL server, the fixture)

from pathrl.errors import ConfigError, RunFault
from pathrl.sweep.storage import check_sqlite_lock, check_storage

ROOT = Path(__file__).resolve().parent.parent


def closed_port() -> int:
    """A local TCP port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unknown_dialect_is_named():
    with pytest.raises(ConfigError, match=r"^hydra.sweeper.storage=nosuchdb://u:\*\*\*@h/db: unknown database dialect"):
        check_storage("nosuchdb://u:secret@h/db")


def test_a_server_that_does_not_answer_is_named_without_its_password():
    pytest.importorskip("psycopg2")
    url = f"postgresql+psycopg2://user:secret@127.0.0.1:{closed_port()}/db"
    with pytest.raises(ConfigError) as err:
        check_storage(url)
    text = str(err.value)
    assert text.startswith("hydra.sweeper.storage=postgresql+psycopg2://user:***@127.0.0.1:") and "secret" not in text
    assert "cannot connect to the database" in text and "\n" not in text


def test_not_a_url():
    with pytest.raises(ConfigError, match="must be a database URL"):
        check_storage("study.db")


@pytest.fixture
def study_db(tmp_path) -> Path:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    path = tmp_path / "study.db"
    optuna.create_study(storage=f"sqlite:///{path}", study_name="s")
    return path


HOLD = """
import sqlite3, sys, time
con = sqlite3.connect(sys.argv[1], isolation_level=None)
con.execute(sys.argv[2])
print("locked", flush=True)
time.sleep(120)
"""


def hold(path: Path, how: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path), how], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


@pytest.mark.parametrize("how", ["BEGIN IMMEDIATE", "BEGIN EXCLUSIVE"])
def test_a_study_locked_by_another_process_is_named(study_db, how):
    holder = hold(study_db, how)
    try:
        with pytest.raises(RunFault, match=f"^{study_db}: the study database is locked by another process"):
            check_sqlite_lock(study_db, wait_s=0.5)
    finally:
        holder.kill()
        holder.wait()
    check_sqlite_lock(study_db, wait_s=0.5)  # released: fine
    check_storage(f"sqlite:///{study_db}")


def test_a_sweep_on_a_locked_study_is_one_line_and_writes_nothing(study_db, tmp_path):
    before = hashlib.sha256(study_db.read_bytes()).hexdigest()
    holder = hold(study_db, "BEGIN EXCLUSIVE")
    try:
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "pathrl.train",
                "-m",
                "hydra/sweeper=optuna",
                f"hydra.sweeper.storage=sqlite:///{study_db}",
                "debug=smoke",
                "hydra.sweeper.n_trials=1",
                f"hydra.sweep.dir={tmp_path}/sweep",
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=300,
        )
    finally:
        holder.kill()
        holder.wait()
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 1 and "Traceback" not in out.stderr, out.stderr[-3000:]
    assert lines[-1].startswith(f"error: {study_db}: the study database is locked by another process"), lines[-1]
    assert not (tmp_path / "sweep").exists()
    assert hashlib.sha256(study_db.read_bytes()).hexdigest() == before


def test_a_server_that_answers_passes(postgres_url):  # noqa: F811 (the fixture imported above)
    """A real PostgreSQL server (tests/test_sweep.py's fixture): the check connects and says nothing."""
    check_storage(postgres_url)


def _open_storage(url, barrier, answers):  # in a forked process: every worker opens the new file at once
    from pathrl.sweep.studies import load_or_create, make_storage

    barrier.wait()
    try:
        load_or_create(make_storage(url, heartbeat_interval=None), "race")
        answers.put("ok")
    except Exception as err:
        answers.put(f"{type(err).__name__}: {err}")


def test_workers_that_start_at_once_on_a_new_sqlite_file_all_open_it(tmp_path):
    """Four workers creating the same new study file at once race to create its tables and stamp its schema
    version (``table studies already exists``, ``UNIQUE constraint failed: alembic_version``): each retries,
    none takes the race for a damaged file."""
    import multiprocessing

    import optuna

    ctx = multiprocessing.get_context("fork")
    answers = []
    for k in range(6):  # a race: several new files (without the retry most of them fail one worker or more)
        url = f"sqlite:///{tmp_path}/study{k}.db"
        barrier, queue = ctx.Barrier(4), ctx.Queue()
        procs = [ctx.Process(target=_open_storage, args=(url, barrier, queue)) for _ in range(4)]
        for p in procs:
            p.start()
        answers += [queue.get(timeout=120) for _ in procs]
        for p in procs:
            p.join()
        assert [s.study_name for s in optuna.get_all_study_summaries(url)] == ["race"]
    assert answers == ["ok"] * 24, [a for a in answers if a != "ok"]
