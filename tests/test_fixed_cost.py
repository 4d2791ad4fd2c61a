"""The parts of a run's finish written by forked processes (pathrl.run_dir.ForkedWrite) and the command's end."""

from __future__ import annotations

import os
import sys
import time

import pytest

from pathrl.errors import RunFault
from pathrl.run_dir import ForkedWrite, RunDir

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the finish forks on Linux only")


def test_a_forked_write_runs_in_a_child_and_inline_in_wait(tmp_path):
    def write(name):
        return lambda: (tmp_path / name).write_text(str(os.getpid()))

    job = ForkedWrite(write("forked"), tmp_path / "forked")
    job.wait()
    assert int((tmp_path / "forked").read_text()) != os.getpid()  # another process wrote it
    job = ForkedWrite(write("inline"), tmp_path / "inline", inline=True)
    assert not (tmp_path / "inline").exists()  # not before wait
    job.wait()
    assert int((tmp_path / "inline").read_text()) == os.getpid()


def test_a_forked_write_that_fails_is_a_run_fault_naming_its_file(tmp_path):
    def fails():
        raise ValueError("no room\nsecond line")

    def own_fault():
        raise RunFault(f"{tmp_path / 'x.pt2'}: cannot write it (Disk quota exceeded)")

    for inline in (False, True):
        with pytest.raises((RunFault, ValueError)) as err:
            ForkedWrite(fails, tmp_path / "figure.png", inline=inline).wait()
        if not inline:  # the child's error in one line, naming the file
            assert str(err.value) == f"{tmp_path / 'figure.png'}: cannot write it (no room; second line)"
    with pytest.raises(RunFault) as err:
        ForkedWrite(own_fault, tmp_path / "policy.pt2").wait()
    assert str(err.value) == f"{tmp_path / 'x.pt2'}: cannot write it (Disk quota exceeded)"  # passed on as it is


def test_a_cancelled_forked_write_is_stopped(tmp_path):
    job = ForkedWrite(lambda: (time.sleep(30), (tmp_path / "late").write_text("x")), tmp_path / "late")
    t = time.perf_counter()
    job.cancel()
    assert time.perf_counter() - t < 10 and not (tmp_path / "late").exists()


def test_the_policy_files_of_a_forked_export_are_the_inline_ones(tmp_path):
    # policy.pt2's program staged by a child: the same program (weights and outputs) as the one staged inline
    import torch

    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.body = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))

        def forward(self, obs):
            return self.body(obs)

    net = Net()
    runs = [RunDir(tmp_path / "forked"), RunDir(tmp_path / "inline")]
    for run, inline in zip(runs, (False, True)):
        run.path.mkdir()
        run.start_policy_files(net, onnx=False, inline=inline).wait()
        run.commit_policy()
    obs = torch.randn(7, 4)
    a, b = (torch.export.load(str(r.policy_path)) for r in runs)
    assert torch.equal(a.module()(obs), b.module()(obs)) and torch.equal(a.module()(obs), net(obs))
    assert not (tmp_path / "forked" / ".policy.tmp.pt2").exists()


def test_a_prepared_forked_write_gets_its_arguments_without_waiting_for_the_child(tmp_path):
    # the figure's process: prepare() (matplotlib's imports) at once, then write(*args) with what send() passes; a
    # payload larger than a pipe holds is sent from a thread, so send() returns while the child still prepares
    import torch

    payload = torch.arange(3_000_000, dtype=torch.float32)  # 12 MB

    def prepare():
        time.sleep(1.5)
        (tmp_path / "prepared").write_text(str(os.getpid()))

    def write(values, name):
        (tmp_path / name).write_text(f"{os.getpid()} {float(values.sum())}")

    for inline in (False, True):
        job = ForkedWrite(write, tmp_path / "out", inline=inline, prepare=prepare)
        t = time.perf_counter()
        job.send(payload, f"out_{inline}")
        assert time.perf_counter() - t < 1.0  # not blocked by the child's prepare
        job.wait()
        pid, total = (tmp_path / f"out_{inline}").read_text().split()
        assert float(total) == float(payload.sum()) and (int(pid) == os.getpid()) == inline
    assert not (tmp_path / "prepared").exists() or int((tmp_path / "prepared").read_text()) != os.getpid()
    job = ForkedWrite(write, tmp_path / "never", prepare=prepare)
    job.send(payload, "never")
    job.cancel()  # stopped while it prepares: the sending thread ends too, nothing written
    assert job._sender is None and not (tmp_path / "never").exists()


def test_a_prepared_child_ends_when_its_parent_is_killed_before_sending(tmp_path):
    # a run killed mid-grid (SIGKILL) never sends the figure's arguments: the child sees the end of its pipe and
    # ends (it used to wait for ever on the parent's end it had inherited, holding the run's console open)
    import signal
    import subprocess

    code = f"""
import os, signal, sys, time
sys.path.insert(0, {str(os.getcwd())!r})
from pathrl.run_dir import ForkedWrite
job = ForkedWrite(lambda *a: None, {str(tmp_path / "out")!r}, prepare=lambda: None)
print(job._proc.pid, flush=True)
time.sleep(0.5)
os.kill(os.getpid(), signal.SIGKILL)
"""
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert time.perf_counter() - t < 30  # the child's copy of stdout closed too: run() did not wait for it
    child = int(proc.stdout.split()[0])
    for _ in range(100):
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"the child {child} outlived its killed parent")
    assert not (tmp_path / "out").exists()
