"""One writer per run directory (pathrl/lock.py), with real processes.

A smoke run is paused inside its second checkpoint (a small wrapper around ``python -m pathrl.train``
sleeps there, holding the run's lock as any training does); while it holds it, a ``resume=<run>`` and a
new run with ``hydra.run.dir=<run>`` are each refused in one line, exit status 2, and the run directory is
byte for byte what it was. Killed, the holder's lock goes with it: the resume then trains to the result of
the uninterrupted run.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pathrl.lock import LOCK_NAME, RunLocked, holder, lock_run, release_run

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["debug=smoke", "seed=3", "training.checkpoint_every_frames=512", "logging.progress=false"]

# the wrapper: after the n-th checkpoint, touch a file and sleep (holding the lock) until killed
PAUSER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    marker, n = Path(sys.argv[1]), int(sys.argv[2])
    sys.argv = [sys.argv[0]] + sys.argv[3:]
    import pathrl.run_dir as rd
    save = rd.RunDir.save_checkpoint
    calls = {"n": 0}
    def _save(self, state):
        out = save(self, state)
        calls["n"] += 1
        if calls["n"] == n:
            marker.write_text("paused")
            time.sleep(300)
        return out
    rd.RunDir.save_checkpoint = _save
    import runpy
    runpy.run_module("pathrl.train", run_name="__main__", alter_sys=True)
""")


def train_cli(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pathrl.train", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)


def tree(run: Path) -> dict[str, tuple[str, int]]:
    """Every file under ``run`` with its hash and mtime (ns), and every directory."""
    out = {}
    for p in sorted(run.rglob("*")):
        key = p.relative_to(run).as_posix()
        out[key] = (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns) if p.is_file() else ("dir", 0)
    return out


def last_line(out: subprocess.CompletedProcess) -> str:
    lines = out.stderr.strip().splitlines()
    assert lines and "Traceback" not in out.stderr, out.stderr[-2000:]
    return lines[-1]


@pytest.mark.slow  # a real training run holds the lock (about 40 s on 2 loaded cores)
def test_a_second_writer_is_refused_while_the_first_trains(tmp_path):
    run, marker = tmp_path / "run", tmp_path / "paused"
    first = subprocess.Popen(
        [sys.executable, "-c", PAUSER, str(marker), "2", *ARGS, f"hydra.run.dir={run}"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 240
        while not marker.exists():
            assert first.poll() is None, first.stderr.read()[-2000:]
            assert time.monotonic() < deadline, "the first run never reached its second checkpoint"
            time.sleep(0.2)
        assert holder(run) == first.pid
        before = tree(run)
        resumed = train_cli(f"resume={run}", "logging.progress=false")
        assert resumed.returncode == 2
        line = last_line(resumed)
        assert line.startswith("error: resume=") and str(run) in line and f"pid {first.pid}" in line, line
        again = train_cli(*ARGS, f"hydra.run.dir={run}")
        assert again.returncode == 2
        line = last_line(again)
        assert line.startswith(f"error: hydra.run.dir={run}:") and "resume=" in line, line
        assert tree(run) == before  # neither wrote, renamed or touched a file
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(60)
    # the kernel released the killed holder's lock: the resume trains, to the uninterrupted run's result
    resumed = train_cli(f"resume={run}", "logging.progress=false")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    reference = tmp_path / "reference"
    assert train_cli(*ARGS, f"hydra.run.dir={reference}").returncode == 0
    mine, theirs = (json.loads((r / "feasible_set.json").read_text()) for r in (run, reference))
    assert (mine["outcomes"], mine["steps"]) == (theirs["outcomes"], theirs["steps"])
    for csv in (reference / "metrics" / "scalars").rglob("*.csv"):  # each row once, as in the reference
        frames = [ln.split(",")[0] for ln in (run / csv.relative_to(reference)).read_text().splitlines()]
        assert frames == [ln.split(",")[0] for ln in csv.read_text().splitlines()], csv.name
    assert holder(run) not in (None, first.pid)  # the resume held it last


def test_a_new_run_is_refused_on_a_finished_run(finished_run):
    path = finished_run
    before = tree(path)
    out = train_cli(*ARGS, f"hydra.run.dir={path}")
    assert out.returncode == 2
    line = last_line(out)
    assert line.startswith(f"error: hydra.run.dir={path}: the directory holds a run already"), line
    assert f"resume={path}" in line
    assert tree(path) == before


def test_a_new_run_in_an_empty_existing_directory_trains_and_leaves_its_lock(tmp_path):
    run = tmp_path / "mine"
    run.mkdir()
    out = train_cli(*ARGS, f"hydra.run.dir={run}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert (run / "policy.pt2").is_file() and (run / LOCK_NAME).is_file()


def test_the_lock_is_per_process(tmp_path):
    """This process holds the lock (twice is once); another process is refused, then takes it once released."""
    probe = "import sys; from pathrl.lock import lock_run; lock_run(sys.argv[1], 'resume')"
    assert lock_run(tmp_path, "resume") and lock_run(tmp_path, "resume")
    try:
        out = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 1 and RunLocked.__name__ in out.stderr
        assert f"resume={tmp_path}: the run directory is being written by another process (pid {os.getpid()})" in (
            out.stderr
        )
    finally:
        release_run(tmp_path)
    out = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


@pytest.fixture
def finished_run(tmp_path):
    run = tmp_path / "finished"
    out = train_cli(*ARGS, f"hydra.run.dir={run}")
    assert out.returncode == 0, out.stderr[-2000:]
    return run


def test_a_multirun_is_refused_on_a_sweep_directory_whose_jobs_hold_runs(tmp_path):
    sweep = tmp_path / "sweep"
    (sweep / "1" / ".hydra").mkdir(parents=True)  # job 1's directory holds a run (killed at its start)
    (sweep / "1" / ".hydra" / "config.yaml").write_text("seed: 0\n")
    before = tree(sweep)
    out = train_cli("-m", "seed=0,1", "debug=smoke", "logging.progress=false", f"hydra.sweep.dir={sweep}")
    assert out.returncode == 2
    line = last_line(out)
    assert line == (
        f"error: hydra.sweep.dir={sweep}: job 1's directory {sweep / '1'} holds a run already (.hydra/config.yaml); "
        "choose another hydra.sweep.dir"
    ), line
    assert tree(sweep) == before


# ----------------------------------------------------------------------------- the tools that write into a run
HOLD = "import sys; from pathrl.lock import lock_run; lock_run(sys.argv[1], 'test'); print('held', flush=True); input()"


@pytest.fixture(scope="module")
def untrained_run(tmp_path_factory):
    """A finished run without training: the smoke config, an untrained actor's ``policy.pt2``, a 3 x 3 grid."""
    import torch
    from omegaconf import OmegaConf

    from pathrl.agents import make_actor
    from pathrl.build import eval_env_factory, make_env, make_reward, make_scenario
    from pathrl.config import compose
    from pathrl.feasible_set import evaluate_feasible_set
    from pathrl.run_dir import RunDir

    cfg = compose(["debug=smoke", "evaluation.grid=3"])
    run = RunDir(tmp_path_factory.mktemp("untrained") / "run")
    run.config_path.parent.mkdir(parents=True)
    OmegaConf.save(cfg, run.config_path)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    torch.manual_seed(0)
    net = make_actor(make_env(cfg, scenario, reward, num_envs=1), list(cfg.agent.hidden)).module
    run.export_policy(net)
    with torch.no_grad():
        run.save_feasible_set(evaluate_feasible_set(net, eval_env_factory(cfg, scenario, reward), grid=3))
    return run.path


def tool(name: str, *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", f"pathrl.{name}", *args]
    env = {k: v for k, v in os.environ.items() if k != "PATHRL_TRACEBACK"}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300, env=env)


@pytest.mark.parametrize("name", ["evaluate", "export"])
def test_a_tool_writing_into_a_run_is_refused_while_another_process_holds_it(name, untrained_run, tmp_path):
    """evaluate (into <run>/eval/) and export (<run>/policy.onnx) while another process holds the run's lock:
    one line naming the holder's pid, exit 2, the run byte for byte as it was (before torch is imported)."""
    run = tmp_path / "run"
    shutil.copytree(untrained_run, run)
    held = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert held.stdout.readline().strip() == b"held"
        locked = tree(run)  # with the holder's .lock
        out = tool(name, f"run={run}")
        assert tree(run) == locked, "the refused tool wrote into the run"
    finally:
        held.stdin.close()
        held.wait(timeout=60)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0] == (
        f"error: run={run}: the run directory is being written by another process (pid {held.pid}); wait for it "
        "to end, or run this again"
    ), lines


def test_evaluate_writes_once_the_holder_has_ended_and_reads_only_when_writing_elsewhere(untrained_run, tmp_path):
    """In this process: while another process holds the run's lock, evaluate_run into the run is refused and
    into another directory runs; once the holder has ended (the kernel released its lock), evaluate_run writes
    into the run and removes the lock file it made."""
    from pathrl.evaluate import evaluate_run

    run = tmp_path / "run"
    shutil.copytree(untrained_run, run)
    before = tree(run)
    held = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert held.stdout.readline().strip() == b"held"
        locked = tree(run)
        with pytest.raises(RunLocked, match=rf"\(pid {held.pid}\)"):
            evaluate_run(run)
        fs, out = evaluate_run(run, out=tmp_path / "elsewhere")
        assert out == tmp_path / "elsewhere" and (out / "feasible_set.json").is_file()
        assert tree(run) == locked
    finally:
        held.stdin.close()
        held.wait(timeout=60)
    (run / LOCK_NAME).unlink()  # the holder's
    again, out = evaluate_run(run)
    assert out == run / "eval" / "default"
    assert set(tree(run)) - set(before) == {
        "eval",
        "eval/default",
        "eval/default/feasible_set.json",
        "eval/default/feasible_set.png",
        "eval/default/overrides.yaml",
    }
    assert again.outcomes.tolist() == fs.outcomes.tolist()  # the same policy on the same grid


@pytest.mark.slow
def test_export_writes_once_the_holder_has_ended(untrained_run, tmp_path):
    """python -m pathrl.export after a holder of the run's lock has ended: policy.onnx only (no .lock left)."""
    run = tmp_path / "run"
    shutil.copytree(untrained_run, run)
    before = tree(run)
    held = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert held.stdout.readline().strip() == b"held"
    held.stdin.close()
    held.wait(timeout=60)
    (run / LOCK_NAME).unlink()
    out = tool("export", f"run={run}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert set(tree(run)) - set(before) == {"policy.onnx"}
