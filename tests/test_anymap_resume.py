"""Kill an any-map run anywhere, resume, same result: each agent's map is part of the checkpoint.

A small ``experiment=any_map`` run (``debug=smoke``, 64 training maps) is killed with SIGKILL in the middle of
collecting a batch and continued with ``resume=<run dir>``; it must end with the outcomes and steps of the
uninterrupted run and a ``policy.pt2`` giving the same actions. Without the maps in the checkpoint the resumed
agents fly freshly drawn maps and the training, hence the policy, differs.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from test_resume import outcomes_and_steps, raw_observations

from pathrl.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
# stages of 2048 + 1024 frames, batches of 256 from 16 agents, checkpoints every 512 frames, 64 maps
ARGS = [
    "experiment=any_map",
    "debug=smoke",
    "any_map.maps=64",
    "seed=3",
    "training.checkpoint_every_frames=512",
    "evaluation.every_frames=1024",
    "evaluation.grid=7",
]

# SIGKILL inside the training env's n-th step (AnyMapEnv._step; the evaluation envs are larger)
KILLER = textwrap.dedent("""
    import os, signal, sys
    n = int(sys.argv[1])
    sys.argv = [sys.argv[0]] + sys.argv[2:]
    calls = {"n": 0}
    from pathrl.anymap.env import AnyMapEnv
    step = AnyMapEnv._step
    def _step(self, td):
        out = step(self, td)
        if self.batch_size[0] == 16:
            calls["n"] += 1
            if calls["n"] == n:
                os.kill(os.getpid(), signal.SIGKILL)
        return out
    AnyMapEnv._step = _step
    import runpy
    runpy.run_module("pathrl.train", run_name="__main__", alter_sys=True)
""")


def train_cli(*args: str, kill: int | None = None):
    cmd = [sys.executable, "-m", "pathrl.train", *args]
    if kill is not None:
        cmd = [sys.executable, "-c", KILLER, str(kill), *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)


def actions(run: Path) -> torch.Tensor:
    """The exported policy's actions on 200 observations of 30 columns (a map of three zones in the slots)."""
    policy = torch.export.load(str(run / "policy.pt2")).module()
    g = torch.Generator().manual_seed(0)
    head = torch.cat([raw_observations(g), torch.rand(200, 6, generator=g) * 1000 - 500], 1)
    slots = torch.tensor([[0.0, 0.0, 200.0, 1.0], [300.0, 200.0, 80.0, 1.0], [-300.0, 100.0, 60.0, 1.0]])
    empty = torch.tensor([[1.0e4, 1.0e4, 0.0, 0.0]] * 2)
    return policy(torch.cat([head, torch.cat([slots, empty]).flatten().expand(200, 20)], 1))


def losses(run: Path) -> list[str]:
    return [p.read_text() for p in sorted((run / "metrics" / "scalars" / "loss").glob("*.csv"))]


@pytest.mark.slow  # make test-slow (.ci/run runs it): two small any-map runs and a resume, ~60 s on 2 cores
def test_a_killed_any_map_run_resumes_to_the_same_result(tmp_path):
    reference = tmp_path / "reference"
    out = train_cli(*ARGS, f"hydra.run.dir={reference}")
    assert out.returncode == 0, out.stderr[-2000:]
    run = tmp_path / "run"
    # step 100 of the training env: frame 1,600, after the checkpoint at 1,536 (its agents mid-episode on their maps)
    killed = train_cli(*ARGS, f"hydra.run.dir={run}", kill=100)
    assert killed.returncode == -9, killed.stderr[-2000:]
    assert not (run / "feasible_set.json").exists()
    saved = torch.load(run / "checkpoints" / "last.pt", weights_only=False)
    assert saved["counters"]["frames"] == 1536
    resumed = train_cli(f"resume={run}")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert losses(run) == losses(reference)
    assert outcomes_and_steps(run) == outcomes_and_steps(reference)
    assert torch.equal(actions(run), actions(reference))


def _env(maps: int, seed: int):
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.config import compose

    cfg = compose(["experiment=any_map", f"any_map.maps={maps}", "env.num_envs=8", f"seed={seed}"])
    scenario = make_scenario(cfg)
    return make_env(cfg, scenario, make_reward(cfg, scenario))


def test_the_maps_state_restores_each_agents_map():
    """map_state names each agent's pool row (its map's zones are that row's); loaded into an env of the same pool
    but another seed (other maps drawn at its reset), the next steps from the same positions give the same
    observations, rewards and outcomes; an env of another pool refuses it."""
    a = _env(12, seed=0)
    a.reset()
    act = torch.full((8, 1), 0.3)
    for _ in range(5):
        a.step(TensorDict({"action": act}, [8]))
    state = a.map_state()
    idx = state["_map_idx"]
    assert idx.min() >= 0 and idx.max() < 12
    pool = a.layouts
    z = torch.where(pool.mask[idx].unsqueeze(-1), pool.zones[idx], torch.tensor([1.0e4, 1.0e4, 0.0]))
    assert torch.equal(state["_zx"], z[..., 0]) and torch.equal(state["_zr"], z[..., 2])
    assert torch.equal(state["_gx"], pool.goal[idx, 0])
    b = _env(12, seed=1)
    b.reset()
    assert not torch.equal(b.map_state()["_map_idx"], idx)  # seed 1 drew other maps
    b.load_map_state(state)
    for k in ("_x", "_y", "_phi", "_t", "_v"):
        setattr(b, k, getattr(a, k).clone())
    for _ in range(3):
        ta, tb = a.step(TensorDict({"action": act}, [8]))["next"], b.step(TensorDict({"action": act}, [8]))["next"]
        for key in ("observation", "reward", "outcome"):
            assert torch.equal(ta[key], tb[key]), key
    with pytest.raises(ConfigError, match="another pool"):
        _env(13, seed=0).load_map_state(state)
