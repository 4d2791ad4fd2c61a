"""A resume keeps the run's settings (pathrl/checkpoint.py ``resumed_config``), with real processes.

A smoke run with ``training.checkpoint_every_frames=512`` is killed (SIGKILL) right after its second
checkpoint (1,024 frames). Its replay-buffer chunks (``checkpoints/buffer/<first>-<last>``, one a
checkpoint) show the checkpoints the resumed process took: a plain ``resume=<run>`` keeps 512 (chunks
of 512 to the end, 3,072 frames: six), ``training.checkpoint_every_frames=1024`` on the resume command
wins (two chunks of 1,024 after the first two). A saved config with a key this pathrl does not know, or
a ``.hydra/config.yaml`` whose keys are not the checkpoint's (a renamed key), is refused in one line
naming the key and the file, exit status 2, the run untouched.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["debug=smoke", "seed=3", "training.checkpoint_every_frames=512", "logging.progress=false"]

KILLER = textwrap.dedent("""
    import os, signal, sys
    n = int(sys.argv[1])
    sys.argv = [sys.argv[0]] + sys.argv[2:]
    import pathrl.run_dir as rd
    save = rd.RunDir.save_checkpoint
    calls = {"n": 0}
    def _save(self, state):
        out = save(self, state)
        calls["n"] += 1
        if calls["n"] == n:
            os.kill(os.getpid(), signal.SIGKILL)
        return out
    rd.RunDir.save_checkpoint = _save
    import runpy
    runpy.run_module("pathrl.train", run_name="__main__", alter_sys=True)
""")


def train_cli(*args: str, kill_after: int | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pathrl.train", *args]
    if kill_after is not None:
        cmd = [sys.executable, "-c", KILLER, str(kill_after), *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)


def chunks(run: Path) -> list[tuple[int, int]]:
    return sorted(tuple(int(x) for x in p.name.split("-")) for p in (run / "checkpoints" / "buffer").iterdir())


def tree_hashes(run: Path) -> dict[str, str]:
    return {
        p.relative_to(run).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in run.rglob("*") if p.is_file()
    }


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("killed") / "run"
    out = train_cli(*ARGS, f"hydra.run.dir={run}", kill_after=2)
    assert out.returncode == -9, out.stderr[-2000:]
    assert chunks(run) == [(0, 512), (512, 1024)]
    return run


@pytest.fixture
def run(killed, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(killed, copy)
    return copy


def test_a_plain_resume_keeps_the_runs_checkpoint_interval(run):
    out = train_cli(f"resume={run}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert chunks(run) == [(i, i + 512) for i in range(0, 3072, 512)]
    saved = torch.load(run / "checkpoints" / "last.pt", map_location="cpu", weights_only=False)["config"]
    assert saved["training"]["checkpoint_every_frames"] == 512 and saved["resume"] == str(run)


def test_an_override_on_the_resume_wins(run):
    out = train_cli(f"resume={run}", "training.checkpoint_every_frames=1024", "logging.progress=false")
    assert out.returncode == 0, out.stderr[-2000:]
    assert chunks(run) == [(0, 512), (512, 1024), (1024, 2048), (2048, 3072)]


def refused(run: Path, *needles: str) -> None:
    before = tree_hashes(run)
    out = train_cli(f"resume={run}")
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert "Traceback" not in out.stderr and lines[-1].startswith(f"error: resume={run}:"), out.stderr[-2000:]
    for needle in needles:
        assert needle in lines[-1], lines[-1]
    assert tree_hashes(run) == before


def test_a_renamed_key_in_the_saved_config_is_named(run):
    config = run / ".hydra" / "config.yaml"
    text = config.read_text()
    assert text.count("\n  speed: ") == 1
    config.write_text(text.replace("\n  speed: ", "\n  velocity: "))
    refused(run, "env.velocity", str(config), "last.pt")


def test_an_unknown_key_in_the_checkpoints_config_is_named(run):
    path = run / "checkpoints" / "last.pt"
    state = torch.load(path, map_location="cpu", weights_only=False)
    state["config"]["training"]["warmup"] = 3
    torch.save(state, path)
    refused(run, "training.warmup", str(path))


def test_an_unknown_key_before_the_first_checkpoint_is_named(run):
    shutil.rmtree(run / "checkpoints")
    config = run / ".hydra" / "config.yaml"
    config.write_text(config.read_text().replace("\nenv:\n", "\nenv:\n  foo: 1\n"))
    refused(run, "env.foo", str(config))
