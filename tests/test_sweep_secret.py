"""A sweep's database password never reaches a file pathrl or Hydra writes (docs/sweeps.md, *The database password*).

Hydra saves the command line's overrides and the config, unresolved, in every trial's ``.hydra/``: a password
in ``hydra.sweeper.storage`` would be in each of them. pathrl refuses a URL with a literal password before
anything is written (pathrl.sweep.storage.check_no_password); the password comes from libpq (``PGPASSWORD``,
``~/.pgpass``) or from ``${oc.env:PATHRL_DB_PASSWORD}``, which the saved files keep as that text. The slow test
runs a sweep both ways against a real PostgreSQL server that asks for the password and searches every byte
the sweep wrote, inside the MCAP logs' compressed chunks and zip archives too.
"""

from __future__ import annotations

import io
import secrets
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from test_sweep import STUDY, TINY, _env, _free_port, postgres_root, postgres_stop

from pathrl.errors import ConfigError
from pathrl.sweep.storage import check_no_password, check_storage_key

ENV_URL = "${oc.env:PATHRL_DB_PASSWORD}"


# ----------------------------------------------------------------------------- the check itself
@pytest.mark.parametrize(
    "url",
    [
        "postgresql+psycopg2://me:hunter2@host:5432/db",
        "postgresql://me:hunter2${oc.env:MORE}@host/db",  # a literal part beside an interpolation
        "mysql+pymysql://${oc.env:DB_USER}:hunter2@host/db",
        "postgresql://me:p%40ss@host/db",
    ],
)
def test_a_literal_password_is_refused_with_a_pointer(url):
    with pytest.raises(ConfigError) as err:
        check_no_password(url)
    text = str(err.value)
    assert text.startswith("hydra.sweeper.storage=") and ":***@host" in text, text
    assert "hunter2" not in text and "p%40ss" not in text and "\n" not in text
    assert "PGPASSWORD" in text and ENV_URL in text and "docs/sweeps.md" in text


@pytest.mark.parametrize(
    "url",
    [
        f"postgresql+psycopg2://me:{ENV_URL}@host:5432/db",
        "postgresql+psycopg2://me@host/db",  # libpq: PGPASSWORD or ~/.pgpass
        "postgresql://me:${oc.env:A}${oc.env:B,x}@host/db",  # only interpolations
        "${oc.env:PATHRL_STORAGE}",  # the whole URL from the environment
        "sqlite:///sweeps/study.db",
        None,
    ],
)
def test_a_url_without_literal_password_passes(url):
    check_no_password(url)


def test_the_config_key_is_checked_unresolved_and_resolved(monkeypatch):
    """check_storage_key reads the text Hydra saves (a password behind an interpolation passes), then resolves it."""
    node = OmegaConf.create({"storage": f"postgresql://me:{ENV_URL}@host/db"})
    monkeypatch.setenv("PATHRL_DB_PASSWORD", "hunter2")
    check_storage_key(node)  # the resolved URL has the password, the saved text does not
    monkeypatch.delenv("PATHRL_DB_PASSWORD")
    with pytest.raises(ConfigError, match="^hydra.sweeper.storage: environment variable 'PATHRL_DB_PASSWORD' is not"):
        check_storage_key(node)
    with pytest.raises(ConfigError, match="a password in the URL"):
        check_storage_key(OmegaConf.create({"storage": "postgresql://me:hunter2@host/db"}))
    check_storage_key(OmegaConf.create({"storage": None}))


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() if p.is_file() else b"" for p in sorted(root.rglob("*"))}


def _sweep(cwd: Path, sweep_dir: Path, *overrides: str, env: dict, timeout: float = 120) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pathrl.train", "-m", "hydra/sweeper=optuna", "debug=smoke"]
    return subprocess.run(
        [*cmd, f"hydra.sweep.dir={sweep_dir}", *overrides],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize("given", ["literal", "unset variable"])
def test_a_sweep_with_a_literal_password_or_an_unset_variable_writes_nothing(tmp_path, given):
    """The sweep and `pathrl.sweep create` refuse it in one line, exit 2, before a file or directory is made."""
    pytest.importorskip("psycopg2")
    password = "pw" + secrets.token_hex(12)
    port = _free_port()  # nothing listens there: neither command gets as far as connecting
    if given == "literal":
        url = f"postgresql+psycopg2://pathrl:{password}@127.0.0.1:{port}/pathrl"
        expected = f"error: hydra.sweeper.storage=postgresql+psycopg2://pathrl:***@127.0.0.1:{port}/pathrl: "
        expected += "a password in the URL would be written into every trial's .hydra/hydra.yaml; leave it out "
        expected += f"and give it in PGPASSWORD or ~/.pgpass, or as {ENV_URL} in the URL"
        env = {**_env(), "PATHRL_DB_PASSWORD": password}
    else:
        url = f"postgresql+psycopg2://pathrl:{ENV_URL}@127.0.0.1:{port}/pathrl"
        expected = "error: hydra.sweeper.storage: environment variable 'PATHRL_DB_PASSWORD' is not set"
        env = {k: v for k, v in _env().items() if k != "PATHRL_DB_PASSWORD"}
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    before = _tree(tmp_path)
    create = [sys.executable, "-m", "pathrl.sweep", "create", "debug=smoke", f"hydra.sweep.dir={tmp_path / 'sweeps'}"]
    runs = [
        _sweep(cwd, tmp_path / "sweeps", f"hydra.sweeper.storage={url}", env=env),
        subprocess.run(
            [*create, f"hydra.sweeper.storage={url}"], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
        ),
    ]
    for proc in runs:
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert len(lines) == 1 and lines[0].startswith(expected), proc.stderr
        assert "docs/sweeps.md" in lines[0] and password not in proc.stdout + proc.stderr
    assert _tree(tmp_path) == before


# ----------------------------------------------------------------------------- a real server, a real sweep
@pytest.fixture(scope="module")
def password_server():
    """A throwaway PostgreSQL server on 127.0.0.1 whose TCP logins need a password (scram-sha-256): role
    ``pathrl`` owning database ``pathrl``. Yields ``(url without password, password)``."""
    bindir, root, as_user = postgres_root("pathrl-pgpw-")
    data, port, password = root / "data", _free_port(), "pw" + secrets.token_hex(12)

    def run(*cmd):
        proc = subprocess.run([*as_user, *map(str, cmd)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, f"{cmd}: {proc.stdout}{proc.stderr}"

    started = False
    try:
        # the superuser through the socket in `root` without a password; every TCP login with one
        run(bindir / "initdb", "-D", data, "-U", "postgres", "--auth-local=trust", "--auth-host=scram-sha-256")
        opts = f"-p {port} -k {root} -c listen_addresses=127.0.0.1"
        run(bindir / "pg_ctl", "-D", data, "-l", root / "server.log", "-w", "-t", "30", "-o", opts, "start")
        started = True
        sql = f"CREATE ROLE pathrl LOGIN PASSWORD '{password}'"
        run(bindir / "psql", "-h", root, "-p", port, "-U", "postgres", "-d", "postgres", "-c", sql)
        run(bindir / "createdb", "-h", root, "-p", port, "-U", "postgres", "-O", "pathrl", "pathrl")
        yield f"postgresql+psycopg2://pathrl@127.0.0.1:{port}/pathrl", password
    finally:
        postgres_stop(bindir, root, data, as_user, started)


def _contents(path: Path):
    """The file's bytes, and what it holds compressed: an MCAP file's records (chunks decompressed, metadata,
    attachments) and a zip archive's members (``policy.pt2``, checkpoints)."""
    data = path.read_bytes()
    yield data
    if data[:8] == b"\x89MCAP0\r\n":
        from mcap.stream_reader import StreamReader

        for record in StreamReader(io.BytesIO(data)).records:
            yield repr(record).encode()
            for field in ("data", "metadata", "name"):
                value = getattr(record, field, None)
                yield value if isinstance(value, bytes) else repr(value).encode()
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as z:
            for name in z.namelist():
                yield name.encode() + z.read(name)


def _without_password(env: dict) -> dict:
    env = {k: v for k, v in env.items() if k not in ("PGPASSWORD", "PGPASSFILE", "PATHRL_DB_PASSWORD")}
    return {**env, "PGPASSFILE": "/nonexistent/pgpass"}  # no ~/.pgpass of this machine's user either


@pytest.mark.slow  # make test-slow (.ci/run runs it): two sweeps, 3 smoke trials, 35-45 s on the 2-core machine
def test_a_sweep_on_postgresql_writes_its_password_nowhere(tmp_path, password_server):
    """Two trials with ``${oc.env:PATHRL_DB_PASSWORD}`` in the URL, then one more with PGPASSWORD and a URL
    without password; no byte of any file under the sweep directory or the working directory holds the
    password (its run directories, .hydra/, sweep.log, best.yaml, trials.csv, MCAP, CSV metrics)."""
    import optuna
    import psycopg2
    from optuna.trial import TrialState

    url, password = password_server
    base = _without_password(_env())
    with pytest.raises(psycopg2.OperationalError, match="password"):  # the server does ask for it
        psycopg2.connect(
            url.replace("postgresql+psycopg2", "postgresql"), connect_timeout=5, passfile="/nonexistent"
        ).close()
    with_env_url = url.replace("pathrl@", f"pathrl:{ENV_URL}@")
    cwd, sweep_dir = tmp_path / "cwd", tmp_path / "sweeps"
    cwd.mkdir()
    first = _sweep(
        cwd,
        sweep_dir,
        f"hydra.sweeper.storage={with_env_url}",
        "hydra.sweeper.n_trials=2",
        *TINY,
        env={**base, "PATHRL_DB_PASSWORD": password},
        timeout=300,
    )
    assert first.returncode == 0, (first.stdout + first.stderr)[-4000:]
    second = _sweep(
        cwd,
        sweep_dir,
        f"hydra.sweeper.storage={url}",
        "hydra.sweeper.n_trials=3",
        *TINY,
        env={**base, "PGPASSWORD": password},
        timeout=300,
    )
    assert second.returncode == 0, (second.stdout + second.stderr)[-4000:]
    for proc in (first, second):
        assert password not in proc.stdout + proc.stderr

    storage = url.replace("pathrl@", f"pathrl:{password}@")
    trials = optuna.load_study(study_name=STUDY, storage=storage).get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 3, [(t.state, t.user_attrs) for t in trials]

    study_dir = sweep_dir / STUDY
    files = [p for p in sorted(tmp_path.rglob("*")) if p.is_file()]
    names = {str(p.relative_to(study_dir)) for p in files if p.is_relative_to(study_dir)}
    for n in range(3):  # what is searched is there: every trial's Hydra files, logs and metrics
        for f in (".hydra/config.yaml", ".hydra/hydra.yaml", ".hydra/overrides.yaml", "episodes.mcap"):
            assert f"trials/{n}/{f}" in names, sorted(names)
        assert any(x.startswith(f"trials/{n}/metrics/") and x.endswith(".csv") for x in names), sorted(names)
    assert {"sweep.log", "best.yaml", "trials.csv"} <= names, sorted(names)
    # the storage does land in Hydra's files: the interpolation as it was typed, the other URL as it is
    for n, text in ((0, with_env_url), (2, url)):
        hydra_yaml = (study_dir / f"trials/{n}/.hydra/hydra.yaml").read_text()
        assert hydra_yaml.count(text) == 2, hydra_yaml  # hydra.sweeper.storage and hydra.overrides.hydra
    leaks = [str(p) for p in files if any(password.encode() in part for part in _contents(p))]
    assert leaks == [], leaks
