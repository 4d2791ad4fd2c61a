"""The Optuna sweep (`python -m pathrl.train -m hydra/sweeper=optuna`), run as the user runs it.

Every sweep here is a real subprocess on `debug=smoke` trials (a few seconds each), with
its study in `tmp_path`. The PostgreSQL test starts a throwaway server (Debian's
`postgresql` package) and skips when its binaries are missing. What is tested is described
in docs/sweeps.md (resume, interrupted trials, validation, failures).
"""

from __future__ import annotations

import csv
import glob
import json
import math
import os
import pwd
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import optuna
import pytest
import yaml
from optuna.trial import TrialState

ROOT = Path(__file__).resolve().parents[1]
STUDY = "single_apf_delta_smoke"  # the default study name under debug=smoke
PAPER = {"reward.w1": 5000.0, "reward.w2": 10.0, "reward.w3": 0.1}
# MCAP episode logs are not part of what a sweep is tested for here; off keeps trials short
SMOKE = ["debug=smoke", "logging.mcap=false"]
# shorter still, where only the sweep's bookkeeping is tested: 1.5k frames, no plots
TINY = ["training.stages.0.frames=1024", "training.stages.1.frames=512", "hydra.sweeper.plots=false"]
PLUGIN = "hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper"
# Hydra's plugin scan warns about an editable install's namespace path unless pathrl declares its plugins as
# `hydra.plugins` entry points (test_no_plugin_scan_warning checks it does); kept out of the other tests' stderr
SCAN_WARNING = "Hydra could not discover plugins"

optuna.logging.set_verbosity(optuna.logging.WARNING)


def sweep_cmd(sweep_dir: Path, *overrides: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "pathrl.train",
        "-m",
        "hydra/sweeper=optuna",
        *SMOKE,
        f"hydra.sweep.dir={sweep_dir}",
        *overrides,
    ]


def _env() -> dict:
    return {
        **os.environ,
        "OMP_NUM_THREADS": "1",
        "PYTHONUNBUFFERED": "1",
        "PYTHONWARNINGS": f"ignore:{SCAN_WARNING}:UserWarning",
    }


def run_sweep(sweep_dir: Path, *overrides: str, timeout: float = 240) -> str:
    proc = subprocess.run(
        sweep_cmd(sweep_dir, *overrides), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=timeout
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    return out


def run_failing(sweep_dir: Path, *overrides: str, timeout: float = 240) -> tuple[list[str], str]:
    """A sweep that must end with a config error: exit 2; ``(stderr lines, stdout + stderr)``."""
    proc = subprocess.run(
        sweep_cmd(sweep_dir, *overrides), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=timeout
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out[-4000:]
    assert "Traceback" not in out, out[-4000:]
    return proc.stderr.strip().splitlines(), out


def popen_sweep(sweep_dir: Path, *overrides: str) -> subprocess.Popen:
    """A sweep in the background, its output in ``<sweep_dir>/sweep_output.log`` (shown by :func:`kill_when`)."""
    with open(sweep_dir / "sweep_output.log", "wb") as out:
        proc = subprocess.Popen(
            sweep_cmd(sweep_dir, *overrides), cwd=ROOT, env=_env(), stdout=out, stderr=subprocess.STDOUT
        )
    proc.log = sweep_dir / "sweep_output.log"
    return proc


def kill_when(
    proc: subprocess.Popen, ready, timeout: float = 600, poll: float = 0.3, seen=lambda: "no poll details"
) -> None:
    """SIGKILL ``proc`` as soon as ``ready()`` is true; fail when it exits or stalls first.

    ``timeout`` is generous: a loaded 2-core CI machine runs these beside another slow test (the
    mid-trial kill takes ~40 s alone here, ~130 s beside three busy processes). The failure
    names how the sweep ended, ``seen()`` (what the poll saw) and the sweep's last output.
    """
    killed, start = False, time.time()
    try:
        deadline = start + timeout
        while time.time() < deadline and proc.poll() is None:
            time.sleep(poll)
            if ready():
                proc.send_signal(signal.SIGKILL)
                killed = True
                break
    finally:
        if proc.poll() is None and not killed:
            proc.kill()
        proc.wait()
    how = "stalled" if proc.returncode == -signal.SIGKILL else f"ended (exit {proc.returncode})"
    assert killed, (
        f"the sweep {how} after {time.time() - start:.0f} s, before it could be killed; {seen()}; its output ends:\n"
        + proc.log.read_text(errors="replace")[-3000:]
    )


def load(sweep_dir: Path, storage: str | None = None) -> optuna.Study:
    return optuna.load_study(study_name=STUDY, storage=storage or f"sqlite:///{sweep_dir / STUDY / 'study.db'}")


def rows(sweep_dir: Path) -> list[dict]:
    with open(sweep_dir / STUDY / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


def feasible_area(run_dir: str | Path) -> float:
    return json.loads((Path(run_dir) / "feasible_set.json").read_text())["feasible_area"]


def check_ranked(trial) -> None:
    """A trial's value is the default objective, area_frames_path (tests/test_sweep_rank.py): its ceiling is the
    run's feasible grid starts (feasible_set.json's outcomes), and its criteria hold the run's feasible area."""
    run_dir = Path(trial.user_attrs["run_dir"])
    outcomes = json.loads((run_dir / "feasible_set.json").read_text())["outcomes"]
    assert math.ceil(trial.value) == outcomes.count("success") and trial.value < outcomes.count("success")
    assert trial.user_attrs["criteria"]["feasible_area"] == pytest.approx(feasible_area(run_dir))


def test_search_config_only_with_the_optuna_sweeper():
    """`python -m pathrl.train` and `-m seed=0,1,2` compose as before; `hydra/sweeper=optuna` adds the search."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "pathrl" / "conf"), job_name="train"):
        basic = compose("config", overrides=["seed=1"], return_hydra_config=True)
        tuned = compose("config", overrides=["hydra/sweeper=optuna"], return_hydra_config=True)
    assert basic.hydra.sweeper._target_.endswith("BasicSweeper") and not basic.hydra.sweeper.params
    assert str(basic.hydra.sweep.dir).startswith("logs/multiruns/")
    assert tuned.hydra.sweeper._target_ == PLUGIN
    assert tuned.hydra.sweeper.direction == "maximize" and tuned.hydra.sweep.dir == "sweeps"
    assert {"reward.w1", "reward.w2", "reward.w3"} <= set(tuned.hydra.sweeper.params)
    assert all("log" in tuned.hydra.sweeper.params[k] for k in ("reward.w1", "reward.w2", "reward.w3"))
    assert tuned.hydra.sweeper.sampler._target_ == "optuna.samplers.TPESampler"
    assert tuned.hydra.sweeper.sampler.seed is not None
    assert {k: float(v) for k, v in tuned.hydra.sweeper.enqueue[0].items()} == PAPER


def test_sweeper_is_a_hydra_plugin_found_by_discovery(tmp_path):
    """Hydra's plugin scan finds the sweeper from any directory; `pathrl.sweep` does not import `pathrl.train`."""
    code = f"""if True:
        import sys
        from hydra.core.plugins import Plugins
        from hydra.plugins.sweeper import Sweeper
        found = [f"{{c.__module__}}.{{c.__name__}}" for c in Plugins.instance().discover(Sweeper)]
        assert {PLUGIN!r} in found, found
        import pathrl.sweep, pathrl.sweep._impl, pathrl.sweep.studies, pathrl.sweep.outputs, pathrl.sweep.__main__
        assert "pathrl.train" not in sys.modules, "pathrl.sweep imports pathrl.train"
        print("ok")
    """
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stdout + proc.stderr
    # the plugin module stays light: Hydra imports it in every Hydra app (Optuna comes with a sweep)
    code = (
        "import sys, hydra_plugins.pathrl_sweeper.pathrl_sweeper, pathrl.sweep; "
        "print(sorted(m for m in ('optuna', 'torch', 'sqlalchemy', 'pathrl.train') if m in sys.modules))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120
    )
    assert proc.stdout.strip() == "[]", proc.stdout + proc.stderr


# run in a fresh process from an empty directory: what Hydra finds there, and where from
_DISCOVER = """
import json, warnings
from importlib.metadata import entry_points
from hydra.core.plugins import Plugins
from hydra.plugins.search_path_plugin import SearchPathPlugin
from hydra.plugins.sweeper import Sweeper
found = [c.__module__ + "." + c.__name__ for k in (Sweeper, SearchPathPlugin) for c in Plugins.instance().discover(k)]
declared = {e.name: e.value for e in entry_points(group="hydra.plugins") if e.dist.name == "pathrl"}
print(json.dumps({"found": found, "declared": declared}))
"""


def test_no_plugin_scan_warning(tmp_path):
    """Each package under hydra_plugins/ is declared in pyproject's ``hydra.plugins`` entry points and found.

    In an editable install Hydra cannot enumerate the ``hydra_plugins`` namespace; a plugin not declared as an
    entry point is then not found at all (and Hydra warns about the namespace when pathrl declares none).
    """
    packages = sorted(p.name for p in (ROOT / "hydra_plugins").iterdir() if (p / "__init__.py").is_file())
    assert packages == ["pathrl_searchpath", "pathrl_sweeper"]  # a new plugin: add it here and to pyproject
    env = {k: v for k, v in _env().items() if k != "PYTHONWARNINGS"}
    proc = subprocess.run(
        [sys.executable, "-c", _DISCOVER], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and SCAN_WARNING not in proc.stderr, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    classes = {"pathrl_searchpath": "PathrlSearchPathPlugin", "pathrl_sweeper": "PathrlSweeper"}
    for name in packages:
        target = f"hydra_plugins.{name}.{name}:{classes[name]}"
        assert out["declared"].get(name) == target, (name, out["declared"])
        assert target.replace(":", ".") in out["found"], (name, out["found"])


@pytest.mark.slow  # make test-slow (.ci/run runs it): keeps make test under 10 minutes
def test_smoke_sweep_end_to_end_then_rerun_resumes(tmp_path):
    """Trials complete, best.yaml parses, values rank the trials' feasible areas first; a rerun keeps the total."""
    t0 = time.perf_counter()
    run_sweep(tmp_path, "hydra.sweeper.n_trials=3")
    elapsed = time.perf_counter() - t0
    study_dir = tmp_path / STUDY
    study = load(tmp_path)
    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 3, elapsed
    assert trials[0].params == PAPER  # the enqueued baseline runs first
    for t in trials:
        run_dir = Path(t.user_attrs["run_dir"])
        assert run_dir == (study_dir / "trials" / str(t.number)).absolute()
        assert (run_dir / "policy.pt2").is_file() and (run_dir / "feasible_set.png").is_file()
        assert (run_dir / ".hydra" / "config.yaml").is_file()
        check_ranked(t)
    best = yaml.safe_load((study_dir / "best.yaml").read_text())
    assert best["value"] == pytest.approx(max(t.value for t in trials))
    assert best["trial"] == study.best_trial.number and best["params"] == study.best_trial.params
    assert best["overrides"] == [f"{k}={v!r}" for k, v in study.best_trial.params.items()]
    table = rows(tmp_path)
    assert [int(r["number"]) for r in table] == [0, 1, 2]
    assert [float(r["area_frames_path"]) for r in table] == [t.value for t in trials]
    assert [float(r["feasible_area"]) for r in table] == pytest.approx(
        [feasible_area(study_dir / r["run_dir"]) for r in table]
    )
    for name in ("optimization_history", "param_importances", "slice"):
        assert (study_dir / f"{name}.png").stat().st_size > 1000, name
    out = subprocess.run(
        [sys.executable, "-m", "pathrl.sweep", "best", str(study_dir)], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == best["overrides"]

    # the same command again: the study has its 3 trials, nothing runs
    run_sweep(tmp_path, "hydra.sweeper.n_trials=3", "hydra.sweeper.plots=false")
    assert len(load(tmp_path).get_trials()) == 3
    # a larger total: only the missing trials run, at points not sampled before
    run_sweep(tmp_path, "hydra.sweeper.n_trials=5", "hydra.sweeper.plots=false")
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 5
    points = [tuple(sorted(t.params.items())) for t in trials]
    assert len(set(points)) == 5, points
    assert len(rows(tmp_path)) == 5


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_sigkill_mid_trial_then_resume(tmp_path):
    """A sweep killed during a trial: the rerun keeps the completed trials and fails the stale one."""
    db = tmp_path / STUDY / "study.db"
    # longer trials than smoke's (8k frames): the kill lands inside one
    longer = ["training.stages.0.frames=6144", "training.stages.1.frames=2048", "hydra.sweeper.plots=false"]
    proc = popen_sweep(tmp_path, "hydra.sweeper.n_trials=2", *longer)
    seen, killed = [], []

    def one_done_one_running() -> bool:
        if not db.is_file():
            return False
        try:
            trials = load(tmp_path).get_trials()
        except Exception:  # the study is being created
            return False
        seen[:] = [(t.number, t.state.name) for t in trials]
        done = [t for t in trials if t.state == TrialState.COMPLETE]
        # worker_host is the last claim attribute stored; polling may land between two of them
        running = [t for t in trials if t.state == TrialState.RUNNING and "worker_host" in t.user_attrs]
        if done and running and (Path(running[0].user_attrs["run_dir"]) / ".hydra").is_dir():
            killed.append(running[0].number)
            return True
        return False

    kill_when(proc, one_done_one_running, seen=lambda: f"trials seen {seen}")
    killed = killed[0]
    before = {t.number: t.value for t in load(tmp_path).get_trials() if t.state == TrialState.COMPLETE}
    assert load(tmp_path).get_trials()[killed].state == TrialState.RUNNING

    out = run_sweep(tmp_path, "hydra.sweeper.n_trials=2", *longer)
    trials = load(tmp_path).get_trials()
    stale = trials[killed]
    assert stale.state == TrialState.FAIL
    assert stale.user_attrs["fail_reason"].startswith("interrupted"), stale.user_attrs
    assert f"trial {killed}: interrupted" in out
    assert {t.number: t.value for t in trials if t.number in before} == before  # nothing completed is lost
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 2 and len(trials) == 3  # the stale trial does not count towards n_trials
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 3
    row = next(r for r in rows(tmp_path) if int(r["number"]) == killed)
    assert row["state"] == "FAIL" and row["fail_reason"].startswith("interrupted") and row["counted"] == "0"


@pytest.mark.slow  # make test-slow (.ci/run runs it): keeps make test under 10 minutes
def test_failing_trials_do_not_stop_the_sweep(tmp_path):
    """A diverging trial (w1=1e38: inf loss) and a raising one (w1=inf: ConfigError) fail; the rest run."""
    out = run_sweep(
        tmp_path, "hydra.sweeper.n_trials=3", *TINY, "hydra.sweeper.enqueue=[{reward.w1:1e38},{reward.w1:inf}]"
    )
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.FAIL, TrialState.COMPLETE]
    assert trials[0].user_attrs["fail_reason"].startswith("TrainingDiverged: training diverged")
    assert trials[1].user_attrs["fail_reason"].startswith("ConfigError: reward.w1 must be finite")
    assert "trial 0 failed: TrainingDiverged" in out and "trial 1 failed: ConfigError" in out
    assert "trial 0 failed: TrainingDiverged" in (tmp_path / STUDY / "sweep.log").read_text()
    table = rows(tmp_path)
    assert table[0]["fail_reason"].startswith("TrainingDiverged") and table[0]["feasible_area"] == ""
    assert table[1]["fail_reason"].startswith("ConfigError") and table[2]["fail_reason"] == ""
    assert "TrainingDiverged" in (Path(trials[0].user_attrs["run_dir"]) / "error.txt").read_text()
    best = yaml.safe_load((tmp_path / STUDY / "best.yaml").read_text())
    assert best["trial"] == 2 and best["n_failed"] == 2 and math.isfinite(best["value"])


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_sigkill_in_the_enqueued_baseline_enqueues_it_again(tmp_path):
    """The paper's weights (enqueued trial 0) killed mid-training: on resume it is enqueued and run again."""
    run0 = tmp_path / STUDY / "trials" / "0"
    proc = popen_sweep(tmp_path, "hydra.sweeper.n_trials=2", *TINY)
    kill_when(proc, lambda: (run0 / ".hydra").is_dir(), poll=0.1)  # trial 0 has started, long before its result
    assert not (run0 / "feasible_set.json").exists()
    (trial,) = load(tmp_path).get_trials()
    assert trial.state == TrialState.RUNNING and trial.params == PAPER

    out = run_sweep(tmp_path, "hydra.sweeper.n_trials=2", *TINY)
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.COMPLETE, TrialState.COMPLETE]
    assert trials[0].user_attrs["interrupted"] and trials[0].user_attrs["fail_reason"].startswith("interrupted")
    assert trials[1].params == PAPER and trials[1].user_attrs["requeued_from"] == 0  # the baseline, first again
    assert trials[2].params != PAPER
    assert "trial 0 was an enqueued trial (hydra.sweeper.enqueue): enqueued again" in out
    assert [r["counted"] for r in rows(tmp_path)] == ["0", "1", "1"]
    # a third run: the study is complete, the baseline is not enqueued again
    run_sweep(tmp_path, "hydra.sweeper.n_trials=2", *TINY)
    assert len(load(tmp_path).get_trials()) == 3


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_sigkill_after_the_result_is_written_completes_the_trial_from_its_run_dir(tmp_path):
    """Killed between writing feasible_set.json and telling the study: the trial is completed with that value."""
    run0 = tmp_path / STUDY / "trials" / "0"
    proc = popen_sweep(tmp_path, "hydra.sweeper.n_trials=2", *TINY)

    def written() -> bool:  # the whole file: it is not written atomically
        try:
            return "feasible_area" in json.loads((run0 / "feasible_set.json").read_text())
        except (OSError, ValueError):
            return False

    # the result is written before the plot and the exported policy: a window of about a second
    kill_when(proc, written, poll=0.01)
    (trial,) = load(tmp_path).get_trials()
    assert trial.state == TrialState.RUNNING, "the trial was told before the kill: the window was missed"
    assert not (run0 / "policy.pt2").exists()

    out = run_sweep(tmp_path, "hydra.sweeper.n_trials=2", *TINY)
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.COMPLETE]  # counted, not enqueued again
    assert trials[0].params == PAPER
    check_ranked(trials[0])  # its policy.pt2 was not written: the path is its criteria's worst
    assert trials[0].user_attrs["criteria"]["median_path_ratio"] is None
    assert trials[0].user_attrs["completed_from"] == str(run0.absolute() / "feasible_set.json")
    assert "interrupted" not in trials[0].user_attrs and trials[1].params != PAPER
    assert "trial 0: interrupted: its sweep process" in out and "completed from" in out
    assert [r["state"] for r in rows(tmp_path)] == ["COMPLETE", "COMPLETE"]


def test_stale_heartbeat_of_another_machine_closes_its_trials(tmp_path):
    """Another machine's trials whose heartbeat stopped: the enqueued one is failed and enqueued again; the one
    whose run directory (on a shared file system) holds its result is completed with that value."""
    from pathrl.sweep import studies

    storage = studies.make_storage(f"sqlite:///{tmp_path / 'study.db'}", heartbeat_interval=1, grace_period=1)
    study = studies.load_or_create(storage, STUDY)
    study.enqueue_trial(PAPER)
    with warnings.catch_warnings():  # "Heartbeat of storage is supposed to be used with Study.optimize"
        warnings.simplefilter("ignore", UserWarning)
        baseline, finished = study.ask(), study.ask()
    (tmp_path / "run1").mkdir()
    (tmp_path / "run1" / "feasible_set.json").write_text(json.dumps({"feasible_area": 123456.5, "coverage": 12.5}))
    for t, run_dir in ((baseline, tmp_path / "run0"), (finished, tmp_path / "run1")):
        for k, v in {"worker_pid": 1, "worker_start": "1", "run_dir": str(run_dir), "worker_host": "elsewhere"}.items():
            t.set_user_attr(k, v)
        storage.record_heartbeat(t._trial_id)
    assert studies.fail_stale(study) == 0  # heartbeats are fresh
    time.sleep(2.5)  # the database clock has a resolution of 1 s
    assert studies.fail_stale(study) == 2
    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.COMPLETE, TrialState.WAITING]
    reason = "interrupted: no heartbeat for more than 1 s (its worker on elsewhere died)"
    assert trials[0].user_attrs["fail_reason"] == reason and trials[0].user_attrs["interrupted"]
    assert trials[1].value == 123456.5 and trials[1].user_attrs["completed_from"].endswith("run1/feasible_set.json")
    assert trials[2].system_attrs["fixed_params"] == PAPER and trials[2].user_attrs["requeued_from"] == 0
    assert [t.number for t in studies.counted_trials(trials)] == [1]


@pytest.mark.parametrize("value", ["-3", "abc", "0"])
def test_n_trials_not_a_positive_integer_is_one_line_before_any_work(tmp_path, value):
    lines, _ = run_failing(tmp_path, f"hydra.sweeper.n_trials={value}")
    shown = repr(value) if value == "abc" else value
    assert lines == [f"error: hydra.sweeper.n_trials must be a positive integer, got {shown}"]
    assert not tmp_path.joinpath(STUDY).exists()  # no study, no trial


@pytest.mark.parametrize("override", ["reward.w1=tag(log, interval(0.0, 10.0))", "reward.w2=interval(10.0, 1.0)"])
def test_invalid_search_range_is_one_line_before_any_work(tmp_path, override):
    lines, _ = run_failing(tmp_path, override)
    key, value = override.split("=", 1)
    assert len(lines) == 1 and lines[0].startswith(f"error: {key}: invalid search range {value!r} (ValueError: "), lines
    assert not tmp_path.joinpath(STUDY).exists()


def test_corrupt_study_db_is_one_line_naming_the_file(tmp_path):
    """A truncated study.db: one line naming it, from the sweep and from `pathrl.sweep report`; the file is kept."""
    db = tmp_path / STUDY / "study.db"
    db.parent.mkdir(parents=True)
    study = optuna.create_study(storage=f"sqlite:///{db}", study_name=STUDY, direction="maximize")
    for w1 in (1000.0, 2000.0, 3000.0):
        study.enqueue_trial({"reward.w1": w1})
    del study
    size = db.stat().st_size
    with open(db, "r+b") as f:
        f.truncate(size // 2)
    lines, _ = run_failing(tmp_path, "hydra.sweeper.n_trials=2")
    assert len(lines) == 1 and lines[0].startswith(f"error: {db}: not a readable Optuna study database"), lines
    assert db.stat().st_size == size // 2 and not (db.parent / "trials").exists()
    proc = subprocess.run(
        [sys.executable, "-m", "pathrl.sweep", "report", *SMOKE, f"hydra.sweep.dir={tmp_path}"],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == lines, proc.stdout + proc.stderr


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_config_error_of_every_trial_stops_at_the_first(tmp_path):
    """`env.speed=-1` (a fixed override): trial 0 fails with it and the sweep stops there, exit 2, one line;
    the trial does not count and the baseline is enqueued again, so the fixed rerun starts with it."""
    lines, out = run_failing(tmp_path, "hydra.sweeper.n_trials=3", *TINY, "env.speed=-1")
    assert lines[-1] == (
        "error: env.speed must be a positive float, got -1 (trial 0 of study "
        f"'{STUDY}'; every trial would fail the same way: the sweep stopped)"
    ), lines
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.WAITING]  # one trial ran, not three
    assert trials[0].user_attrs["config_error"] and "env.speed must be" in trials[0].user_attrs["fail_reason"]
    assert trials[1].system_attrs["fixed_params"] == PAPER and trials[1].user_attrs["requeued_from"] == 0
    assert not (tmp_path / STUDY / "trials" / "1").exists()
    assert "the sweep stops" in (tmp_path / STUDY / "sweep.log").read_text()
    assert [r["counted"] for r in rows(tmp_path)] == ["0", "0"]

    run_sweep(tmp_path, "hydra.sweeper.n_trials=1", *TINY)
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.COMPLETE]
    assert trials[1].params == PAPER
    assert yaml.safe_load((tmp_path / STUDY / "best.yaml").read_text())["trial"] == 1


# ----------------------------------------------------------------------------- PostgreSQL
def _postgres_bindir() -> Path | None:
    dirs = sorted(
        glob.glob("/usr/lib/postgresql/*/bin"),
        key=lambda d: int(Path(d).parent.name) if Path(d).parent.name.isdigit() else 0,
    )
    for d in reversed(dirs):
        if (Path(d) / "initdb").is_file() and (Path(d) / "pg_ctl").is_file():
            return Path(d)
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb and shutil.which("pg_ctl") else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _skip_or_fail(reason: str) -> None:
    """Skip on a developer's machine; under CI (``CI=true``, .ci/run) the test must run, so fail."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true: {reason}")
    pytest.skip(reason)


def postgres_root(prefix: str) -> tuple[Path, Path, list[str]]:
    """Where a throwaway PostgreSQL server runs: the server binaries' folder, a new directory for its data
    (owned by ``postgres`` when this is root: the server refuses to run as root) and the command prefix that
    runs a server command as that user (skips, or fails under CI, when PostgreSQL is missing)."""
    bindir = _postgres_bindir()
    if bindir is None:
        _skip_or_fail("PostgreSQL server binaries (initdb, pg_ctl) not found: apt-get install -y postgresql")
    pytest.importorskip("psycopg2", reason="psycopg2 (pip install psycopg2-binary) is needed for PostgreSQL")
    as_user: list[str] = []
    root = Path(tempfile.mkdtemp(prefix=prefix))
    if os.geteuid() == 0:
        try:
            pw = pwd.getpwnam("postgres")
        except KeyError:
            shutil.rmtree(root)
            _skip_or_fail("running as root and there is no 'postgres' user to run the server")
        os.chown(root, pw.pw_uid, pw.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    return bindir, root, as_user


@pytest.fixture(scope="module")
def postgres_url():
    """A throwaway PostgreSQL server on 127.0.0.1 with an empty database; stopped afterwards."""
    bindir, root, as_user = postgres_root("pathrl-pg-")
    data, port = root / "data", _free_port()

    def run(*cmd):
        proc = subprocess.run([*as_user, *map(str, cmd)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, f"{cmd}: {proc.stdout}{proc.stderr}"

    started = False
    try:
        run(bindir / "initdb", "-D", data, "-U", "postgres", "--auth=trust", "-E", "UTF8", "--locale=C")
        run(
            bindir / "pg_ctl",
            "-D",
            data,
            "-l",
            root / "server.log",
            "-w",
            "-t",
            "30",
            "-o",
            f"-p {port} -k {root} -c listen_addresses=127.0.0.1",
            "start",
        )
        started = True
        run(bindir / "createdb", "-h", "127.0.0.1", "-p", port, "-U", "postgres", "pathrl")
        yield f"postgresql+psycopg2://postgres@127.0.0.1:{port}/pathrl"
    finally:
        postgres_stop(bindir, root, data, as_user, started)


def postgres_stop(bindir: Path, root: Path, data: Path, as_user: list[str], started: bool) -> None:
    """Stop a server :func:`postgres_root` made (when it started) and remove its directory."""
    if started:
        subprocess.run(
            [*as_user, str(bindir / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"],
            capture_output=True,
            timeout=60,
        )
    shutil.rmtree(root, ignore_errors=True)


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_two_workers_on_postgresql_store_every_trial_once(tmp_path, postgres_url):
    """`pathrl.sweep create`, then two workers on one study: n_trials trials, each stored and run once."""
    n_trials = 6
    common = [f"hydra.sweeper.storage={postgres_url}", f"hydra.sweeper.n_trials={n_trials}", *TINY]
    subprocess.run(
        [sys.executable, "-m", "pathrl.sweep", "create", *SMOKE, *common],
        cwd=ROOT,
        env=_env(),
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    workers = [
        subprocess.Popen(
            sweep_cmd(tmp_path / f"machine{i}", *common),
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for i in range(2)
    ]
    outs = [w.communicate(timeout=400)[0] for w in workers]
    for w, out in zip(workers, outs):
        assert w.returncode == 0, out[-4000:]

    trials = load(tmp_path, storage=postgres_url).get_trials()
    assert [t.number for t in trials if t.state == TrialState.COMPLETE] == list(range(n_trials)), [
        (t.number, t.state, t.user_attrs.get("fail_reason")) for t in trials
    ]
    assert all(t.user_attrs.get("surplus") for t in trials if t.state != TrialState.COMPLETE)
    pids = {w.pid for w in workers}
    by_worker = {p: [t.number for t in trials if t.user_attrs.get("worker_pid") == p] for p in pids}
    assert {t.user_attrs["worker_pid"] for t in trials} <= pids
    assert all(by_worker.values()), f"both workers should have run trials: {by_worker}"
    for t in trials:
        if t.state != TrialState.COMPLETE:
            continue
        found = [
            d
            for d in (tmp_path / "machine0", tmp_path / "machine1")
            if (d / STUDY / "trials" / str(t.number) / "feasible_set.json").is_file()
        ]
        assert len(found) == 1, (t.number, found)  # run once, by one worker
        assert t.user_attrs["run_dir"] == str((found[0] / STUDY / "trials" / str(t.number)).absolute())
        check_ranked(t)
    assert len({tuple(sorted(t.params.items())) for t in trials if t.state == TrialState.COMPLETE}) == n_trials
    # any machine can redraw the whole study's outputs from the server
    subprocess.run(
        [sys.executable, "-m", "pathrl.sweep", "report", *SMOKE, *common, f"hydra.sweep.dir={tmp_path / 'machine0'}"],
        cwd=ROOT,
        env=_env(),
        check=True,
        capture_output=True,
        timeout=120,
    )
    assert len([r for r in rows(tmp_path / "machine0") if r["state"] == "COMPLETE"]) == n_trials


# ----------------------------------------------------------------------------- two objectives
MO = ["hydra.sweeper.directions=[maximize,minimize]", "hydra.sweeper.objectives=[feasible_area,training_s]"]
STUDY_MO = "single_apf_delta_smoke_vs_training_s"  # the default name of a two-objective smoke study


def training_s(run_dir: str | Path) -> float:
    """The last row's value of the run's ``time/elapsed_s`` metric (rows ``frame,value``)."""
    with open(Path(run_dir) / "metrics" / "scalars" / "time" / "elapsed_s.csv", newline="") as f:
        table = [r for r in csv.reader(f) if r]
    return float(table[-1][1])


def front_and_pick(points: dict[int, tuple[float, float]], tolerance: float) -> tuple[list[int], int]:
    """The Pareto front (maximise the first value, minimise the second) by brute force, and the trial the
    documented rule picks: the largest first value among the front's trials whose second value is at most
    ``tolerance`` (a fraction) above the front's smallest; the lower number for equal values."""
    front = [
        k
        for k, (a, s) in points.items()
        if not any(a2 >= a and s2 <= s and (a2 > a or s2 < s) for j, (a2, s2) in points.items() if j != k)
    ]
    limit = min(points[k][1] for k in front) * (1 + tolerance)
    kept = [k for k in front if points[k][1] <= limit]
    best = max(points[k][0] for k in kept)
    return sorted(front), min(k for k in kept if points[k][0] == best)


# (feasible_area, training_s) by hand; trial 3 is dominated by 1, trial 5 failed, trials 2 and 6 tie.
# Pareto front: 0, 1, 2, 4, 6; the front's smallest training_s: 10.0.
HAND = [(100.0, 10.0), (150.0, 10.5), (200.0, 12.0), (120.0, 11.0), (210.0, 20.0), None, (200.0, 12.0)]


def rows_of(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _hand_made_study(storage: str | None = None) -> optuna.Study:
    """The trials of :data:`HAND`, parameters ``reward.w1 = 1000 + number``."""
    from optuna.distributions import FloatDistribution
    from optuna.trial import create_trial

    study = optuna.create_study(storage=storage, study_name="by_hand", directions=["maximize", "minimize"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names(["feasible_area", "training_s"])
    dist = {"reward.w1": FloatDistribution(500.0, 50000.0, log=True)}
    for i, v in enumerate(HAND):
        params = {"reward.w1": 1000.0 + i}
        if v is None:
            study.add_trial(create_trial(state=TrialState.FAIL, params=params, distributions=dist))
        else:
            study.add_trial(create_trial(values=list(v), params=params, distributions=dist))
    return study


@pytest.mark.parametrize(
    ("tolerance", "expected"),
    [
        (0.1, 1),  # limit 11.0: trials 0 (100), 1 (150); 3 (11.0) is dominated
        (0.2, 2),  # limit 12.0: 0, 1, 2, 6; 2 and 6 tie at 200: the lower number
        (0.0, 0),  # limit 10.0: the front's fastest
        (1.0, 4),  # limit 20.0: every Pareto-optimal trial, the largest area
    ],
)
def test_pareto_rule_on_hand_made_trials(tmp_path, tolerance, expected):
    """best.yaml, trials.csv and the summary of a hand-made two-objective study: the rule's pick, by hand."""
    from pathrl.sweep import objectives, studies
    from pathrl.sweep.outputs import write_outputs

    study = _hand_made_study()
    front = {t.number: t.values for t in study.best_trials}
    assert sorted(front) == [0, 1, 2, 4, 6]
    assert objectives.pick_from_front(front, tolerance) == expected
    doc = write_outputs(study, tmp_path, plots=False, tolerance=tolerance)
    text = (tmp_path / "best.yaml").read_text()
    best = yaml.safe_load(text)
    assert best == doc and best["trial"] == expected and best["pareto_front"] == [0, 1, 2, 4, 6]
    assert best["params"] == {"reward.w1": 1000.0 + expected}
    assert best["overrides"] == [f"reward.w1={1000.0 + expected}"]
    assert best["directions"] == ["maximize", "minimize"] and best["objectives"] == ["feasible_area", "training_s"]
    hand = HAND
    assert best["values"] == {"feasible_area": hand[expected][0], "training_s": hand[expected][1]}
    assert best["value"] == hand[expected][0] and best["n_failed"] == 1 and best["n_complete"] == 6
    header = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert f"at most {100 * tolerance:g}% above the front's smallest training_s" in header[1], header
    table = rows_of(tmp_path / "trials.csv")
    assert [r["state"] for r in table] == ["COMPLETE"] * 5 + ["FAIL", "COMPLETE"]
    assert [(r["feasible_area"], r["training_s"]) for r in table] == [
        ("", "") if v is None else (repr(v[0]), repr(v[1])) for v in hand
    ]
    assert [r["pareto_optimal"] for r in table] == ["1", "1", "1", "0", "1", "0", "1"]
    assert f"Pareto front: trials [0, 1, 2, 4, 6]; picked trial {expected} " in studies.summary(study, tolerance)
    assert front_and_pick({k: tuple(v) for k, v in enumerate(hand) if v}, tolerance) == ([0, 1, 2, 4, 6], expected)


def test_two_objectives_keys_are_checked():
    """One-line ConfigErrors naming the key, for each way the objective keys can be wrong."""
    from pathrl.errors import ConfigError
    from pathrl.sweep.objectives import resolve

    two = (["maximize", "minimize"], ["feasible_area", "training_s"])
    assert resolve("maximize", *two, 0.1) == (*two, 0.1)
    assert resolve(None, ["maximize", "minimize"], ["feasible_area", "median_path_ratio"], 0) == (
        ["maximize", "minimize"],
        ["feasible_area", "median_path_ratio"],
        0.0,
    )
    assert resolve("maximize", None, None, 0.1) == (["maximize"], ["feasible_area"], 0.1)
    # one objective that the task does not return: read from the run directory (the speed study)
    assert resolve("minimize", None, ["time_to_coverage"], 0.1) == (["minimize"], ["time_to_coverage"], 0.1)
    bad = [
        (("minimize", None, ["feasible_area"], 0.1), "hydra.sweeper.direction must be maximize for feasible_area"),
        (("minimize", None, None, 0.1), "hydra.sweeper.direction must be maximize for feasible_area, got 'minimize'"),
        (("maximize", None, ["time_to_coverage"], 0.1), "hydra.sweeper.direction must be minimize for time_to_cov"),
        (("minimize", None, ["speed"], 0.1), "hydra.sweeper.objectives[0] must be one of"),
        (("maximize", *two, 0.1, {"hydra.sweeper.direction"}), "hydra.sweeper.direction ('maximize') and hydra."),
        (("minimize", *two, 0.1), "hydra.sweeper.direction ('minimize') and hydra.sweeper.directions are both"),
        (("up", None, None, 0.1), "hydra.sweeper.direction must be maximize or minimize, got 'up'"),
        ((["maximize", "minimize"], None, None, 0.1), "hydra.sweeper.direction must be one direction, got"),
        (("maximize", ["maximize", "up"], two[1], 0.1), "hydra.sweeper.directions[1] must be maximize or minimize"),
        (("maximize", ["maximize"], ["feasible_area"], 0.1), "hydra.sweeper.directions must list two directions"),
        (("maximize", "maximize", two[1], 0.1), "hydra.sweeper.directions must be a list"),
        (("maximize", two[0], None, 0.1), "hydra.sweeper.objectives must name the two objectives"),
        (("maximize", two[0], ["feasible_area", "speed"], 0.1), "hydra.sweeper.objectives[1] must be one of"),
        (("maximize", two[0], ["training_s", "feasible_area"], 0.1), "hydra.sweeper.objectives[0] must be feasible"),
        (("maximize", ["maximize", "maximize"], two[1], 0.1), "hydra.sweeper.directions[1] must be minimize for"),
        (("maximize", None, two[1], 0.1), "hydra.sweeper.objectives has 2 names for one hydra.sweeper.direction"),
        (("maximize", *two, -0.5), "hydra.sweeper.pareto_tolerance must be a number >= 0, got -0.5"),
        (("maximize", *two, float("nan")), "hydra.sweeper.pareto_tolerance must be a number >= 0, got nan"),
    ]
    for args, start in bad:
        with pytest.raises(ConfigError) as err:
            resolve(*args)
        msg = str(err.value)
        assert msg.startswith(start) and "\n" not in msg, (args, msg)


@pytest.mark.parametrize(
    ("overrides", "line"),
    [
        (
            ["hydra.sweeper.direction=maximize", *MO],
            "error: hydra.sweeper.direction ('maximize') and hydra.sweeper.directions are both set: "
            "give one (directions for two objectives)",
        ),
        (
            ["hydra.sweeper.directions=[maximize,upward]", MO[1]],
            "error: hydra.sweeper.directions[1] must be maximize or minimize, got 'upward'",
        ),
        (
            [*MO, "logging.csv=false"],
            "error: hydra.sweeper.objectives: training_s is read from metrics/scalars/time/elapsed_s.csv, "
            "which logging.csv=false does not write",
        ),
    ],
)
def test_bad_objective_keys_are_one_line_before_any_work(tmp_path, overrides, line):
    lines, _ = run_failing(tmp_path, *overrides)
    assert lines == [line]
    assert not any(tmp_path.iterdir())  # no study directory, no trial


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_two_objective_smoke_sweep(tmp_path):
    """3 trials on (feasible_area, training_s): the study's directions, each trial's two values as its run
    directory holds them, trials.csv's columns, pareto_front.png, and best.yaml the trial the rule picks."""
    out = run_sweep(tmp_path, "hydra.sweeper.n_trials=3", *MO)
    study_dir = tmp_path / STUDY_MO
    study = optuna.load_study(study_name=STUDY_MO, storage=f"sqlite:///{study_dir / 'study.db'}")
    assert study.directions == [optuna.study.StudyDirection.MAXIMIZE, optuna.study.StudyDirection.MINIMIZE]
    assert study.metric_names == ["feasible_area", "training_s"]
    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 3, [t.user_attrs.get("fail_reason") for t in trials]
    assert trials[0].params == PAPER
    points = {}
    for t in trials:
        run_dir = Path(t.user_attrs["run_dir"])
        assert run_dir == (study_dir / "trials" / str(t.number)).absolute()
        assert t.values == [feasible_area(run_dir), training_s(run_dir)]
        assert 0 < t.values[1] < t.duration.total_seconds()  # training time, within the trial's wall time
        points[t.number] = tuple(t.values)
    front, pick = front_and_pick(points, 0.1)
    assert sorted(t.number for t in study.best_trials) == front
    text = (study_dir / "best.yaml").read_text()
    best = yaml.safe_load(text)
    assert best["trial"] == pick and best["pareto_front"] == front, (points, best)
    assert best["params"] == study.trials[pick].params and best["values"]["training_s"] == points[pick][1]
    assert "# among the Pareto-optimal trials, the largest feasible_area whose training_s is at most 10% above" in text
    table = rows_of(study_dir / "trials.csv")
    assert [int(r["number"]) for r in table] == [0, 1, 2]
    for r in table:
        n = int(r["number"])
        assert (float(r["feasible_area"]), float(r["training_s"])) == points[n]
        assert r["pareto_optimal"] == str(int(n in front))
    for name in ("pareto_front", "optimization_history", "param_importances", "slice"):
        assert (study_dir / f"{name}.png").stat().st_size > 1000, name
    assert f"Pareto front: trials {front}; picked trial {pick} " in out
    out = subprocess.run(
        [sys.executable, "-m", "pathrl.sweep", "best", str(study_dir)], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == best["overrides"]


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_median_path_ratio_objective(tmp_path):
    """2 trials on (feasible_area, median_path_ratio): each trial's second value is the median ratio of its
    successful paths from pathrl.compare's 201 random starts, computed here with pathrl.plan; a trial
    without a successful path is failed with that reason."""
    import numpy as np

    from pathrl.build import make_scenario
    from pathrl.compare import random_starts
    from pathrl.plan import plan
    from pathrl.run_dir import RunDir

    run_sweep(
        tmp_path,
        "hydra.sweeper.n_trials=2",
        "hydra.sweeper.plots=false",
        MO[0],
        "hydra.sweeper.objectives=[feasible_area,median_path_ratio]",
    )
    name = "single_apf_delta_smoke_vs_median_path_ratio"
    study = optuna.load_study(study_name=name, storage=f"sqlite:///{tmp_path / name / 'study.db'}")
    assert study.metric_names == ["feasible_area", "median_path_ratio"]
    trials = study.get_trials()
    assert len(trials) == 2 and trials[0].params == PAPER
    for t in trials:
        run_dir = Path(t.user_attrs["run_dir"])
        starts = random_starts(make_scenario(RunDir(run_dir).load_config()), 200, seed=0)
        assert len(starts) == 201
        result = plan(run_dir, starts)
        ratios = result.ratio[np.array(result.outcomes) == "success"]
        if len(ratios):
            assert t.state == TrialState.COMPLETE, t.user_attrs
            assert t.values[0] == feasible_area(run_dir)
            assert t.values[1] == pytest.approx(float(np.median(ratios)), rel=1e-6)
            assert t.values[1] >= 1.0 - 1e-6  # no path is shorter than the exact optimum
        else:
            assert t.state == TrialState.FAIL
            assert t.user_attrs["fail_reason"].startswith(
                "its objectives could not be read: median_path_ratio: no successful path from the 201 starts"
            )
    assert trials[0].state == TrialState.COMPLETE  # the paper's weights reach the goal from some starts


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_objectives_of_an_interrupted_or_unreadable_trial(tmp_path):
    """A killed two-objective trial is completed from its run directory only when both values are there;
    a trial whose task returned but whose second objective cannot be read is failed with the reason."""
    from hydra.core.utils import JobReturn, JobStatus

    from pathrl.errors import ConfigError
    from pathrl.sweep import HOST, studies
    from pathrl.sweep._impl import SweeperImpl

    storage = studies.make_storage(f"sqlite:///{tmp_path / 'study.db'}", heartbeat_interval=None)
    study = studies.load_or_create(storage, "two", ["maximize", "minimize"], objectives=["feasible_area", "training_s"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        done, half, told = study.ask(), study.ask(), study.ask()
    for name, area in (("done", 123456.5), ("half", 654321.0), ("told", 777.25)):
        (tmp_path / name / "metrics" / "scalars" / "time").mkdir(parents=True)
        (tmp_path / name / "feasible_set.json").write_text(json.dumps({"feasible_area": area, "coverage": 1.0}))
    (tmp_path / "done" / "metrics" / "scalars" / "time" / "elapsed_s.csv").write_text("1024,0.5\n2048,1.25\n")
    for t, name in ((done, "done"), (half, "half"), (told, "told")):
        attrs = {"worker_pid": os.getpid(), "worker_start": "another process", "run_dir": str(tmp_path / name)}
        for k, v in {**attrs, "worker_host": HOST}.items():  # this pid, another start: its sweep is gone
            t.set_user_attr(k, v)
    told.set_user_attr("worker_start", studies.process_start(os.getpid()))  # this process: alive
    assert studies.fail_stale(study) == 2
    trials = study.get_trials()
    assert trials[0].state == TrialState.COMPLETE and trials[0].values == [123456.5, 1.25]
    assert trials[0].user_attrs["completed_from"] == str(tmp_path / "done" / "feasible_set.json")
    assert trials[1].state == TrialState.FAIL and trials[1].user_attrs["interrupted"]
    assert trials[1].user_attrs["fail_reason"].startswith("interrupted: its sweep process")

    impl = SweeperImpl(None, "maximize", None, None, 3, None, None, None, None, None, None, False)
    impl.directions, impl.objectives, impl.study_name = ["maximize", "minimize"], ["feasible_area", "training_s"], "two"
    ret = JobReturn()
    ret.status, ret._return_value = JobStatus.COMPLETED, 777.25
    assert impl._tell(study, told, ret, {}) is None
    t = study.get_trials()[2]
    path = tmp_path / "told" / "metrics" / "scalars" / "time" / "elapsed_s.csv"
    assert t.state == TrialState.FAIL and t.values is None
    assert t.user_attrs["fail_reason"] == f"its objectives could not be read: training_s: {path}: no such file"
    path.write_text("1024,0.75\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        again = study.ask()
    again.set_user_attr("run_dir", str(tmp_path / "told"))
    assert impl._tell(study, again, ret, {}) is None
    assert study.get_trials()[3].values == [777.25, 0.75]
    with pytest.raises(ConfigError, match=r"exists with directions \['maximize', 'minimize'\], not hydra.sweeper.dir"):
        studies.load_or_create(storage, "two", "maximize")
    with pytest.raises(ConfigError, match=r"exists with objectives \['feasible_area', 'training_s'\]"):
        studies.load_or_create(storage, "two", ["maximize", "minimize"], objectives=["feasible_area", "x"])


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_a_joblib_sweep_runs_its_trials_in_parallel(tmp_path):
    """`hydra/launcher=joblib`: two trials launched at once in joblib's worker processes; both complete with the
    feasible area their run directories hold."""
    out = run_sweep(tmp_path, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweeper.n_trials=2", *TINY)
    assert "Joblib.Parallel(n_jobs=2" in out and "launching 2 jobs" in out
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.COMPLETE]
    for t in trials:
        check_ranked(t)


@pytest.mark.slow  # make test-slow (.ci/run runs it)
def test_a_submitit_sweep_runs_its_trials_as_jobs(tmp_path):
    """`hydra/launcher=submitit_local` (hydra-submitit-launcher's local executor, the SLURM launcher's twin): each
    trial is a submitit job with its own log; both complete with their run directories' feasible area."""
    out = run_sweep(
        tmp_path, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5", "hydra.sweeper.n_trials=2", *TINY
    )
    assert "Submitit 'local' sweep output dir" in out
    trials = load(tmp_path).get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.COMPLETE]
    for t in trials:
        check_ranked(t)
    assert list(tmp_path.rglob("*_log.out"))  # submitit's per-job logs
