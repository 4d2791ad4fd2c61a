"""Kill it anywhere, resume, same result (pathrl/checkpoint.py).

A smoke run is killed with SIGKILL at a chosen moment — in the middle of collecting a batch, of a
periodic evaluation, of writing a checkpoint — and continued with ``resume=<run dir>``; it must end
with the outcomes and steps of the uninterrupted run of the same command, a ``policy.pt2`` giving the
same actions, metric CSVs without duplicated rows and one MCAP log. The kill is real: the training
process runs ``pathrl.train`` under a small wrapper that sends itself SIGKILL at the chosen call.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parent.parent
# stages of 2048 + 1024 frames, batches of 256, evaluations every 1024 frames, checkpoints every 512
ARGS = ["debug=smoke", "seed=3", "training.checkpoint_every_frames=512"]

# the wrapper: SIGKILL at the n-th call of a function, after `part` of its work where that applies
KILLER = textwrap.dedent("""
    import os, signal, sys
    what, n = sys.argv[1], int(sys.argv[2])
    sys.argv = [sys.argv[0]] + sys.argv[3:]
    calls = {"n": 0}

    def die_on(n_calls):
        calls["n"] += 1
        if calls["n"] == n_calls:
            os.kill(os.getpid(), signal.SIGKILL)

    if what == "collect":  # mid-collection: inside the env's step of the n-th step call
        from pathrl.env import PathPlanningEnv
        step = PathPlanningEnv._step
        def _step(self, td):
            out = step(self, td)
            if self.batch_size[0] == 16:  # the training env (evaluation envs are larger)
                die_on(n)
            return out
        PathPlanningEnv._step = _step
    elif what == "evaluate":  # mid-evaluation: after the n-th evaluation's rollout, before its results are used
        import pathrl.feasible_set as fs
        fly = fs.fly
        def _fly(*a, **k):
            out = fly(*a, **k)
            die_on(n)
            return out
        fs.fly = _fly
    elif what == "checkpoint":  # mid-checkpoint write: the n-th last.pt half written, never renamed
        import pathrl.run_dir as rd
        save = rd.RunDir._torch_save
        def _save(self, obj, path):
            if path.name == "last.pt":
                calls["n"] += 1
                if calls["n"] == n:
                    tmp = path.with_name(f".{path.name}.tmp")
                    tmp.write_bytes(b"half a checkpoint")
                    os.kill(os.getpid(), signal.SIGKILL)
            return save(self, obj, path)
        rd.RunDir._torch_save = _save
    import runpy
    runpy.run_module("pathrl.train", run_name="__main__", alter_sys=True)  # as python -m pathrl.train
""")


def train_cli(*args: str, cwd: Path = ROOT, kill: tuple[str, int] | None = None):
    cmd = [sys.executable, "-m", "pathrl.train", *args]
    if kill is not None:
        cmd = [sys.executable, "-c", KILLER, kill[0], str(kill[1]), *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=300)


def outcomes_and_steps(run: Path):
    fs = json.loads((run / "feasible_set.json").read_text())
    return fs["outcomes"], fs["steps"]


def raw_observations(g: torch.Generator, n: int = 200) -> torch.Tensor:
    """``n`` raw observations ``(x, y, heading, step)`` drawn from ``g``: ``[n, 4]``."""
    return torch.cat(
        [
            torch.rand(n, 2, generator=g) * 1000 - 500,
            torch.rand(n, 1, generator=g) * 6 - 3,
            torch.randint(0, 120, (n, 1), generator=g).float(),
        ],
        1,
    )


def actions(run: Path) -> torch.Tensor:
    policy = torch.export.load(str(run / "policy.pt2")).module()
    return policy(raw_observations(torch.Generator().manual_seed(0)))


def tree_hashes(run: Path) -> dict[str, str]:
    return {
        p.relative_to(run).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(run.rglob("*"))
        if p.is_file()
    }


def kill_and_resume(args: list[str], run: Path, reference: Path) -> None:
    """Train ``args`` into ``run``, SIGKILLed mid-collection, resume it: the outcomes, steps and actions of
    ``reference`` (the uninterrupted run of ``args``)."""
    killed = train_cli(*args, f"hydra.run.dir={run}", kill=("collect", 100))
    assert killed.returncode == -9, killed.stderr[-2000:]
    resumed = train_cli(f"resume={run}")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert outcomes_and_steps(run) == outcomes_and_steps(reference)
    assert torch.equal(actions(run), actions(reference))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("uninterrupted") / "run"
    out = train_cli(*ARGS, f"hydra.run.dir={run}")
    assert out.returncode == 0, out.stderr
    return run


PROCESS_TIMINGS = {"import_s.csv", "precheck_s.csv", "setup_s.csv", "first_batch_s.csv", "end_training_s.csv"}


@pytest.mark.parametrize(
    "moment",
    [
        ("collect", 100),
        ("evaluate", 2),
        ("checkpoint", 3),
        pytest.param(("collect", 5), marks=pytest.mark.slow),  # make test-slow (.ci/run runs it)
        pytest.param(("evaluate", 4), marks=pytest.mark.slow),
    ],
    ids=["mid-collection", "mid-evaluation", "mid-checkpoint-write", "before-first-checkpoint", "mid-final-evaluation"],
)
def test_a_killed_run_resumes_to_the_same_result(moment, reference, tmp_path):
    run = tmp_path / "run"
    killed = train_cli(*ARGS, f"hydra.run.dir={run}", kill=moment)
    assert killed.returncode == -9, killed.stderr[-2000:]
    assert not (run / "feasible_set.json").exists()
    resumed = train_cli(f"resume={run}")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert outcomes_and_steps(run) == outcomes_and_steps(reference)
    assert torch.equal(actions(run), actions(reference))
    # the metrics continue: the same frames, once each, as in the uninterrupted run (the finishing process's own
    # timings aside: a resume of a run killed after its training collects no first batch)
    for csv in (reference / "metrics" / "scalars").rglob("*.csv"):
        if csv.parent.name == "finish" or csv.name in PROCESS_TIMINGS:
            continue
        mine = (run / csv.relative_to(reference)).read_text().splitlines()
        frames = [ln.split(",")[0] for ln in mine]
        assert len(frames) == len(set(frames)), csv.name
        theirs = [ln.split(",")[0] for ln in csv.read_text().splitlines()]
        assert frames == theirs, csv.name


@pytest.mark.slow  # make test-slow (.ci/run runs it): two smoke runs and a resume
def test_a_killed_run_waiting_for_the_paths_resumes_the_wait(tmp_path):
    """training.path_wait_frames: the wait's start is part of the saved state. Every evaluation has the coverage
    (until_coverage 0) but not the paths (ratio 1.0: the smoke policy's grid median is infinite), so the wait starts
    at the evaluation at 1,024 frames and ends the run at the one at 2,048; killed at ~1,600 frames (after the
    checkpoint at 1,536), the resumed run must stop there too (it would wait from 2,048 and run its whole 3,072
    frames if the start were lost)."""
    args = [*ARGS, "training.until_coverage=0", "training.until_path_ratio=1.0", "training.path_wait_frames=1024"]
    reference = tmp_path / "reference"
    out = train_cli(*args, f"hydra.run.dir={reference}")
    assert out.returncode == 0, out.stderr[-2000:]

    def evaluated(run):
        return [r.split(",")[0] for r in (run / "metrics" / "scalars" / "eval" / "coverage.csv").read_text().split()]

    assert evaluated(reference) == ["1024", "2048"]
    assert "after training.path_wait_frames 1024 (from frame 1024)" in out.stdout + out.stderr
    run = tmp_path / "run"
    kill_and_resume(args, run, reference)
    assert evaluated(run) == ["1024", "2048"]


@pytest.mark.slow  # make test-slow (.ci/run runs it): four smoke runs, ~100 s
def test_a_killed_run_with_a_focus_resumes_to_the_same_result(tmp_path):
    """training.focus_failures: the starts drawn near the last evaluation's failures are part of the saved state
    (killed after the evaluation at 1,024 frames and the checkpoint at 1,536, before the next evaluation)."""
    args = [*ARGS, "training.focus_failures=0.5"]
    reference = tmp_path / "reference"
    assert train_cli(*args, f"hydra.run.dir={reference}").returncode == 0
    plain = tmp_path / "plain"
    assert train_cli(*ARGS, f"hydra.run.dir={plain}").returncode == 0
    # the focus changed the training (the losses after the first evaluation; the best policy of a smoke run is
    # that of its first evaluation, before any focus, so its feasible set is the same)
    losses = sorted((reference / "metrics" / "scalars" / "loss").glob("*.csv"))
    assert losses and [p.read_text() for p in losses] != [
        (plain / p.relative_to(reference)).read_text() for p in losses
    ]
    run = tmp_path / "run"
    kill_and_resume(args, run, reference)
    assert [p.read_text() for p in losses] == [(run / p.relative_to(reference)).read_text() for p in losses]


@pytest.mark.slow  # make test-slow (.ci/run runs it): keeps make test under 10 minutes
def test_the_resumed_log_reads_as_one(reference, tmp_path):
    from pathrl.mcap import read_log

    run = tmp_path / "run"
    assert train_cli(*ARGS, f"hydra.run.dir={run}", kill=("collect", 100)).returncode == -9
    assert train_cli(f"resume={run}").returncode == 0
    mine, theirs = read_log(run, steps=False), read_log(reference, steps=False)
    ids = [ep["episode"] for ep in mine.episodes]
    assert ids == list(range(len(ids)))  # episode ids continue, none twice
    assert len(mine.episodes) == len(theirs.episodes)
    key = ("stage", "index", "row", "outcome", "steps", "return")
    assert [tuple(ep[k] for k in key) for ep in mine.episodes] == [tuple(ep[k] for k in key) for ep in theirs.episodes]


@pytest.fixture
def killed_run(tmp_path):
    run = tmp_path / "run"
    assert train_cli(*ARGS, f"hydra.run.dir={run}", kill=("collect", 150)).returncode == -9
    assert (run / "checkpoints" / "last.pt").is_file()
    return run


@pytest.mark.parametrize(
    "change, needle",
    [
        (["scenario=triple"], "scenario 'single'"),
        (["agent.hidden=[64,64]"], "agent.hidden"),
        (["env.speed=80"], "env.speed"),
        ([], "cannot read the checkpoint"),
    ],
    ids=["another-scenario", "another-network", "another-speed", "truncated-checkpoint"],
)
def test_a_rejected_resume_leaves_the_run_directory_byte_identical(change, needle, killed_run):
    if not change:  # a truncated checkpoint
        ckpt = killed_run / "checkpoints" / "last.pt"
        ckpt.write_bytes(ckpt.read_bytes()[:1000])
    before = tree_hashes(killed_run)
    out = train_cli(f"resume={killed_run}", *change)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert lines[-1].startswith("error:") and needle in lines[-1] and "Traceback" not in out.stderr
    assert tree_hashes(killed_run) == before


def test_a_finished_run_is_not_trained_again(reference):
    before = tree_hashes(reference)
    out = train_cli(f"resume={reference}", "logging.progress=false")
    assert out.returncode == 2
    assert "is finished" in out.stderr and "pathrl.evaluate" in out.stderr
    assert tree_hashes(reference) == before


@pytest.mark.slow  # make test-slow (.ci/run runs it): two smoke runs and a resume, ~40 s
def test_a_killed_run_on_a_random_map_resumes_on_the_same_map(tmp_path):
    """``scenario=random``: the map is drawn again from the saved keys on resume; the resumed run must fly the same
    map to the same result (a different layout would change the outcomes of the grid starts)."""
    args = [*ARGS, "scenario=random", "scenario.n_zones=3", "scenario.layout_seed=7"]
    reference = tmp_path / "reference"
    assert train_cli(*args, f"hydra.run.dir={reference}").returncode == 0
    kill_and_resume(args, tmp_path / "run", reference)
