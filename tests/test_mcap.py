"""The MCAP episode log (SPEC section 9, docs/mcap.md): round trip, dynamics, crash safety, readers, inspector,
Foxglove schema, palette."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from pathrl.env import make_env
from pathrl.errors import ConfigError
from pathrl.geometry import wrap_angle
from pathrl.mcap import OUTCOME_NAMES, TERM_NAMES, EpisodeLogger, read_log, scene_update_schema
from pathrl.rewards import TERM_NAMES as REWARD_TERM_NAMES
from pathrl.rewards import Outcome

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
ENV_KW = dict(num_envs=16, seed=0, reward_terms=True, max_steps=80)
T = 240  # rollout length: several episodes a row
BATCH = 16  # collector-like batch length: episodes span batches


# ---------------------------------------------------------------- helpers
class Mixed(torch.nn.Module):
    """Even rows steer at the goal, odd rows turn at random (seeded): every outcome occurs."""

    def __init__(self, goal, max_turn, seed=0):
        super().__init__()
        self.goal, self.max_turn = goal, max_turn
        self.g = torch.Generator().manual_seed(seed)

    def forward(self, obs):
        d = self.goal - obs[:, :2]
        seek = wrap_angle(torch.atan2(d[:, 1], d[:, 0]) - obs[:, 2])
        rnd = (torch.rand(obs.shape[0], generator=self.g) * 2 - 1) * self.max_turn
        even = torch.arange(obs.shape[0]) % 2 == 0
        return torch.where(even, seek, rnd).clamp(-self.max_turn, self.max_turn).unsqueeze(-1)


def make_rollout(seed=0, steps=T):
    env = make_env("single", "apf_delta", **{**ENV_KW, "seed": seed})
    pol = TensorDictModule(Mixed(env.scenario.goal_tensor, env.max_turn, seed), ["observation"], ["action"])
    with torch.no_grad():
        td = env.rollout(steps, pol, break_when_any_done=False)
    return env, td


def reference_episodes(td):
    """Every complete episode of a rollout, found by a plain loop: (row, first, last) index triples."""
    t = td["observation"][..., 3].numpy()
    done = td["next", "done"].squeeze(-1).numpy()
    out = []
    for row in range(t.shape[0]):
        start = None
        for i in range(t.shape[1]):
            if t[row, i] == 0:
                start = i
            if done[row, i] and start is not None:
                out.append((row, start, i))
                start = None
    return out


def arrays(td, row, a, e):
    s = slice(a, e + 1)
    nxt = td["next", "observation"][row, s].numpy()
    return {
        "x": nxt[:, 0],
        "y": nxt[:, 1],
        "phi": nxt[:, 2],
        "action": td["action"][row, s, 0].numpy(),
        "reward": td["next", "reward"][row, s, 0].numpy(),
        "outcome": td["next", "outcome"][row, s].numpy(),
        "done": td["next", "done"][row, s, 0].numpy(),
        **{k: td["next", "terms", k][row, s].numpy() for k in TERM_NAMES},
    }


def logged(steps, key):
    if key in TERM_NAMES:
        return np.array([s["terms"][key] for s in steps], dtype=np.float32)
    dtype = {"outcome": np.int64, "done": bool}.get(key, np.float32)
    return np.array([s[key] for s in steps], dtype=dtype)


def write_log(path, env, td, train_every=1, **kw):
    with EpisodeLogger.from_env(path, env, {"seed": 0, "env": {"max_steps": 80}}, train_every=train_every, **kw) as log:
        eval_ids = log.log_rollout(td, "eval", info={"frames": 0})
        train_ids = []
        for part in td.split(BATCH, dim=1):
            train_ids += log.log_rollout(part, "train")
    return eval_ids, train_ids


def run_cli(*args, timeout=60):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("PATHRL_TRACEBACK", None)
    return subprocess.run(
        [sys.executable, "-m", "pathrl.inspect", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    env, td = make_rollout()
    path = tmp_path_factory.mktemp("run")
    eval_ids, train_ids = write_log(path, env, td)
    return {
        "env": env,
        "td": td,
        "dir": path,
        "file": path / "episodes.mcap",
        "eval_ids": eval_ids,
        "train_ids": train_ids,
        "data": read_log(path),
    }


# ---------------------------------------------------------------- round trip
def test_constants_match_rewards():
    assert OUTCOME_NAMES == Outcome.NAMES
    assert TERM_NAMES == REWARD_TERM_NAMES


def test_round_trip_eval_is_each_rows_first_episode(run):
    td, data = run["td"], run["data"]
    ref = {}
    for row, a, e in reference_episodes(td):
        ref.setdefault(row, (a, e))
    evals = [ep for ep in data.episodes if ep["stage"] == "eval"]
    assert [ep["row"] for ep in evals] == sorted(ref)
    assert [ep["episode"] for ep in evals] == run["eval_ids"]
    for ep in evals:
        a, e = ref[ep["row"]]
        want, steps = arrays(td, ep["row"], a, e), data.steps[ep["episode"]]
        assert ep["steps"] == e - a + 1 == len(steps)
        assert [s["step"] for s in steps] == list(range(1, ep["steps"] + 1))
        for key, value in want.items():
            np.testing.assert_array_equal(logged(steps, key), value, err_msg=key)
        x0, y0, phi0 = td["observation"][ep["row"], a, :3].tolist()
        assert ep["start"] == [x0, y0] and ep["phi0"] == phi0
        assert ep["outcome"] == OUTCOME_NAMES[int(want["outcome"][-1])]
        assert ep["return"] == pytest.approx(float(want["reward"].astype(np.float64).sum()), rel=1e-9)
        assert ep["info"] == {"frames": 0}


def test_round_trip_train_logs_episodes_that_span_batches_whole(run):
    td, data = run["td"], run["data"]
    ref = sorted(reference_episodes(td), key=lambda r: (r[2], r[0]))  # logged in the order they end
    trains = [ep for ep in data.episodes if ep["stage"] == "train"]
    assert len(trains) == len(ref) == len(run["train_ids"])
    assert any(a // BATCH != e // BATCH for _, a, e in ref)  # some do span batches
    for ep, (row, a, e) in zip(trains, ref):
        assert (ep["row"], ep["steps"]) == (row, e - a + 1)
        want, steps = arrays(td, row, a, e), data.steps[ep["episode"]]
        for key in ("x", "y", "phi", "action", "reward", "outcome", "attractive", "repulsive"):
            np.testing.assert_array_equal(logged(steps, key), want[key], err_msg=key)


def test_logged_steps_equal_the_envs_trajectory_for_the_same_seed(run):
    """A fresh env and policy with the same seed fly the logged trajectories again, bit for bit."""
    _, td2 = make_rollout(seed=0)
    data = run["data"]
    for ep in data.episodes:
        if ep["stage"] != "eval":
            continue
        steps = data.steps[ep["episode"]]
        nxt = td2["next", "observation"][ep["row"], : ep["steps"]].numpy()
        np.testing.assert_array_equal(logged(steps, "x"), nxt[:, 0])
        np.testing.assert_array_equal(logged(steps, "y"), nxt[:, 1])
        rew = td2["next", "reward"][ep["row"], : ep["steps"], 0].numpy()
        np.testing.assert_array_equal(logged(steps, "reward"), rew)


def test_replaying_logged_actions_from_logged_starts_gives_the_logged_steps(run):
    env, data = run["env"], run["data"]
    evals = [ep for ep in data.episodes if ep["stage"] == "eval"]
    n = env.batch_size[0]
    assert len(evals) == n
    starts = torch.tensor([ep["start"] for ep in evals], dtype=torch.float32)
    td = env.reset(TensorDict({"start": starts}, [n]))
    np.testing.assert_array_equal(td["observation"][:, 2].numpy(), np.float32([ep["phi0"] for ep in evals]))
    longest = max(ep["steps"] for ep in evals)
    for k in range(longest):
        act = [data.steps[ep["episode"]][k]["action"] if k < ep["steps"] else 0.0 for ep in evals]
        td["action"] = torch.tensor(act, dtype=torch.float32).unsqueeze(-1)
        out = env.step(td)["next"]
        for i, ep in enumerate(evals):
            if k < ep["steps"]:
                s = data.steps[ep["episode"]][k]
                assert out["observation"][i, :3].tolist() == pytest.approx([s["x"], s["y"], s["phi"]], abs=1e-4)
                assert float(out["reward"][i]) == pytest.approx(s["reward"], abs=1e-3)
                assert int(out["outcome"][i]) == s["outcome"]
        td = out.clone()


def test_logged_steps_obey_the_dynamics(run):
    env, data = run["env"], run["data"]
    sc = env.scenario
    (wx0, wx1), (wy0, wy1) = sc.world
    centers = np.array([z[:2] for z in sc.zones])
    radii = np.array([z[2] for z in sc.zones])
    seen = Counter()
    for ep in data.episodes:
        steps = data.steps[ep["episode"]]
        xy = data.path_xy(ep["episode"])
        phi = np.array([ep["phi0"]] + [s["phi"] for s in steps])
        # each step moves speed * dt
        np.testing.assert_allclose(np.linalg.norm(np.diff(xy, axis=0), axis=1), env.speed * env.dt, atol=2e-3)
        # each heading change is within the bound and is the logged action
        dphi = np.angle(np.exp(1j * np.diff(phi)))
        assert np.all(np.abs(dphi) <= env.max_turn + 1e-5)
        np.testing.assert_allclose(dphi, [s["action"] for s in steps], atol=1e-5)
        # each logged outcome agrees with the geometry of its segment
        for k, s in enumerate(steps):
            p0, p1 = xy[k], xy[k + 1]
            seg = p1 - p0
            u = np.clip(((centers - p0) @ seg) / (seg @ seg), 0, 1)
            zone_d = np.linalg.norm(p0 + u[:, None] * seg - centers, axis=1) - radii
            ug = np.clip(((np.array(sc.goal) - p0) @ seg) / (seg @ seg), 0, 1)
            goal_d = np.linalg.norm(p0 + ug * seg - np.array(sc.goal)) - sc.goal_radius
            if min(abs(zone_d).min(), abs(goal_d)) < 1e-3:
                continue  # too close to call in float32
            if (zone_d < 0).any():
                want = Outcome.COLLISION
            elif goal_d < 0:
                want = Outcome.SUCCESS
            elif not (wx0 <= p1[0] <= wx1 and wy0 <= p1[1] <= wy1):
                want = Outcome.OUT_OF_BOUNDS
            elif s["step"] >= env.max_steps:
                want = Outcome.TIMEOUT
            else:
                want = Outcome.RUNNING
            assert s["outcome"] == want, (ep["episode"], s["step"])
            assert s["done"] == (want != Outcome.RUNNING) == (k == len(steps) - 1)
            assert s["truncated"] == (want == Outcome.TIMEOUT)
        seen[ep["outcome"]] += 1
        assert ep["path_length"] == pytest.approx(ep["steps"] * env.speed * env.dt, rel=1e-5)
    assert set(seen) == {"success", "collision", "out_of_bounds", "timeout"}, seen


def test_train_every_k_keeps_every_kth_episode_in_start_order(tmp_path):
    env, td = make_rollout()
    _, train_ids = write_log(tmp_path, env, td, train_every=3)
    t = td["observation"][..., 3].numpy()
    starts = [(i, row) for i in range(t.shape[1]) for row in range(t.shape[0]) if t[row, i] == 0]
    kept = {starts[j] for j in range(0, len(starts), 3)}
    ref = sorted((e, row, a) for row, a, e in reference_episodes(td) if (a, row) in kept)
    data = read_log(tmp_path)
    trains = [ep for ep in data.episodes if ep["stage"] == "train"]
    assert [(ep["row"], ep["steps"]) for ep in trains] == [(row, e - a + 1) for e, row, a in ref]
    assert [ep["index"] for ep in trains] == [starts.index((a, row)) for e, row, a in ref]
    assert len(train_ids) == len(trains)


def test_grid_logs_summaries_and_paths_and_only_the_first_episode_of_each_row(tmp_path):
    env, td = make_rollout(steps=120)
    with EpisodeLogger.from_env(tmp_path, env) as log:
        ids = log.log_rollout(td, "grid")
    data = read_log(tmp_path)
    ref = {}
    for row, a, e in reference_episodes(td):
        ref.setdefault(row, (a, e))
    assert len(ids) == len(data.episodes) == len(ref)
    assert data.steps == {}  # no /step messages for grid episodes by default
    for ep in data.episodes:
        a, e = ref[ep["row"]]
        assert ep["stage"] == "grid" and not ep["has_steps"] and ep["steps"] == e - a + 1
        xy = np.concatenate(
            [td["observation"][ep["row"], a : a + 1, :2], td["next", "observation"][ep["row"], a : e + 1, :2]]
        )
        np.testing.assert_allclose(data.path_xy(ep["episode"]), xy, atol=0.006)  # drawn at 0.01 units
        want = td["next", "reward"][ep["row"], a : e + 1].double().sum().item()
        assert ep["return"] == pytest.approx(want, rel=1e-9)
        assert ep["outcome"] == OUTCOME_NAMES[int(td["next", "outcome"][ep["row"], e])]
    part = read_log(tmp_path, steps=[0, 5])  # only these two paths, found in the shared window
    assert part.steps == {} and set(part.scenes) == {0, 5}
    for eid in (0, 5):
        np.testing.assert_array_equal(part.path_xy(eid), data.path_xy(eid))


def test_config_and_scenario_are_metadata(run, tmp_path):
    from omegaconf import OmegaConf

    data = run["data"]
    assert data.config == {"seed": 0, "env": {"max_steps": 80}}
    assert data.scenario["zones"] == [[0.0, 0.0, 240.0]] and data.scenario["name"] == "single"
    assert data.settings["train_every"] == 1 and data.settings["dt"] == 0.25
    cfg = OmegaConf.create({"reward": {"S1": [[1, 0], [0, 1]], "w1": 5000}, "tag": "${reward.w1}"})
    with EpisodeLogger(tmp_path / "x.mcap", run["env"].scenario, cfg):
        pass
    assert read_log(tmp_path / "x.mcap").config == {"reward": {"S1": [[1, 0], [0, 1]], "w1": 5000}, "tag": 5000}


# ---------------------------------------------------------------- crash safety
def test_recovery_from_a_file_cut_in_the_middle(run, tmp_path):
    full = run["data"]
    raw = run["file"].read_bytes()
    counts = []
    for frac in (0.002, 0.25, 0.5, 0.75, 0.97):
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(raw[: int(len(raw) * frac)])
        data = read_log(cut)
        n = len(data.episodes)
        assert data.recovered
        assert data.notice.startswith(f"recovered {n} episode") and f"from a truncated file {cut}" in data.notice
        assert data.episodes == full.episodes[:n]  # a prefix of the whole log, nothing invented
        for ep in data.episodes:
            assert data.steps[ep["episode"]] == full.steps[ep["episode"]]
        if n:
            some = read_log(cut, steps=[0, n - 1])  # the summary pass, then a search for two episodes
            assert some.recovered and some.episodes == data.episodes
            assert some.steps == {0: full.steps[0], n - 1: full.steps[n - 1]}
        counts.append(n)
    assert counts == sorted(counts) and counts[0] == 0 and 0 < counts[2] < len(full.episodes)


def test_every_finished_rollout_is_on_disk_before_close(tmp_path):
    env, td = make_rollout(steps=120)
    log = EpisodeLogger.from_env(tmp_path, env, train_every=1)
    ids = log.log_rollout(td[:, :60], "train")
    ids += log.log_rollout(td[:, 60:], "train")
    snapshot = tmp_path / "snapshot.mcap"
    shutil.copyfile(log.path, snapshot)  # what a SIGKILL would leave: no footer
    log.close()
    data = read_log(snapshot)
    assert data.recovered and [ep["episode"] for ep in data.episodes] == ids
    assert data.episodes == read_log(tmp_path).episodes


def test_a_run_killed_with_sigkill_keeps_every_finished_episode(tmp_path):
    script = textwrap.dedent(f"""
        import torch
        torch.set_num_threads(1)
        from pathrl.env import make_env
        from pathrl.mcap import EpisodeLogger
        env = make_env("single", "apf_delta", num_envs=8, seed=0, reward_terms=True, max_steps=60)
        log = EpisodeLogger.from_env({str(tmp_path)!r}, env, train_every=1)
        total = 0
        while True:
            total += len(log.log_rollout(env.rollout(60, break_when_any_done=False), "eval"))
            print(total, flush=True)
    """)
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        reported = 0
        deadline = time.monotonic() + 60
        while reported < 24 and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            reported = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert reported >= 24
    data = read_log(tmp_path)
    assert data.recovered and len(data.episodes) >= reported
    assert [ep["episode"] for ep in data.episodes] == list(range(len(data.episodes)))
    assert all(len(data.steps[ep["episode"]]) == ep["steps"] for ep in data.episodes)


# ---------------------------------------------------------------- resumed runs: one log in parts
FROZEN_NS = 1_800_000_000 * 1_000_000_000  # a frozen wall clock: log times start here in every log of a test
CFG = {"seed": 0, "env": {"max_steps": 80}}
N_ROWS = ENV_KW["num_envs"]


def logger_kw(env, train_every=3):
    return dict(
        scenario=env.scenario, config=CFG, speed=env.speed, dt=env.dt, max_turn=env.max_turn, train_every=train_every
    )


def resume_calls(td):
    """The logger calls of a small run, ``(stage, rollout, info)``, in four groups A, B, C, D.

    A and B come before the checkpoint, C and D after it: training batches of ``BATCH`` steps (episodes span
    them, and span the checkpoint), an evaluation in A and in C, the final grid in D.
    """
    batches = td.split(BATCH, dim=1)
    assert len(batches) == 15

    def frames(i):
        return (i + 1) * N_ROWS * BATCH

    def train(i):
        return ("train", batches[i], {"frames": frames(i)})

    a = [train(i) for i in range(4)] + [("eval", td[:, :120], {"frames": frames(3)})]
    b = [train(i) for i in range(4, 8)]
    c = [train(i) for i in range(8, 11)] + [("eval", td[:, 120:], {"frames": frames(10)})]
    d = [train(i) for i in range(11, 15)] + [("grid", td[:, :120], {"frames": frames(14)})]
    return a, b, c, d


def log_calls(log, calls):
    ids = []
    for stage, rollout, info in calls:
        ids += log.log_rollout(rollout, stage, info=info)
    return ids


def library_read(path):
    """Every message ``(topic, log time, data)`` and the metadata of one file, read by ``mcap.reader.make_reader``."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        msgs = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    meta["pathrl"].pop("created")  # the wall-clock date the file was opened
    return msgs, meta


KILLED_WRITER = """
import json, sys, time
import torch
torch.set_num_threads(1)
sys.path.insert(0, {tests!r})
import test_mcap as t
from pathrl.env import make_env
from pathrl.mcap import EpisodeLogger

args = json.loads(sys.argv[1])
td = torch.load(args["rollout"], weights_only=False)
kw = t.logger_kw(make_env("single", "apf_delta", **t.ENV_KW))
time.time_ns = lambda: t.FROZEN_NS  # the clock of the reference log
a, b, c, d = t.resume_calls(td)
if args["resume"]:
    log = EpisodeLogger.resume(args["run"], torch.load(args["state"], weights_only=False), **kw)
else:  # a fresh run: A and B, the checkpoint, then C
    log = EpisodeLogger(args["run"], **kw)
    t.log_calls(log, a + b)
    torch.save(log.state_dict(), args["state"])
print(len(t.log_calls(log, c)), flush=True)
time.sleep(600)  # killed here
"""


def run_killed_writer(tmp_path, run_dir, rollout, state, resume):
    """Run KILLED_WRITER and kill it with SIGKILL once it has logged C; returns how many episodes C logged."""
    script = KILLED_WRITER.format(tests=str(Path(__file__).resolve().parent))
    args = json.dumps({"run": str(run_dir), "rollout": str(rollout), "state": str(state), "resume": resume})
    err = tmp_path / f"writer{int(resume)}.err"
    with open(err, "w") as ferr:
        proc = subprocess.Popen(
            [sys.executable, "-c", script, args],
            stdout=subprocess.PIPE,
            stderr=ferr,
            text=True,
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        try:
            line = proc.stdout.readline()
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL and line.strip().isdigit(), err.read_text()
    return int(line)


@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    """A run logged A, B, took a checkpoint, logged C and was killed; resumed, it logged C again and was killed
    again before its next checkpoint; resumed from the same checkpoint, it logged C and D and closed. Next to it,
    the log of an uninterrupted logger given A, B, C, D, with the same frozen clock."""
    tmp = tmp_path_factory.mktemp("resume")
    env, td = make_rollout()
    rollout, state_file, run_dir, ref_dir = tmp / "rollout.pt", tmp / "state.pt", tmp / "run", tmp / "ref"
    torch.save(td, rollout)
    a, b, c, d = resume_calls(td)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(time, "time_ns", lambda: FROZEN_NS)
        with EpisodeLogger(ref_dir, **logger_kw(env)) as ref_log:
            ref_ids = [log_calls(ref_log, calls) for calls in (a, b, c, d)]

    out = {"env": env, "td": td, "dir": run_dir, "ref_dir": ref_dir, "ref_ids": ref_ids}
    out["c_logged_1"] = run_killed_writer(tmp, run_dir, rollout, state_file, resume=False)
    out["after_kill_1"] = read_log(run_dir)
    out["part0_at_kill_1"] = (run_dir / "episodes.mcap").read_bytes()
    state = torch.load(state_file, weights_only=False)
    out["state"] = state
    out["c_logged_2"] = run_killed_writer(tmp, run_dir, rollout, state_file, resume=True)
    out["after_kill_2"] = read_log(run_dir)
    log = EpisodeLogger.resume(run_dir, state, **logger_kw(env))
    out["ids"] = [log_calls(log, c), log_calls(log, d)]
    log.close()
    out["data"], out["ref"] = read_log(run_dir), read_log(ref_dir)
    return out


def test_state_dict_holds_the_counters_the_partials_and_the_clock(resumed):
    state, ref_ids, td = resumed["state"], resumed["ref_ids"], resumed["td"]
    n_ab = len(ref_ids[0]) + len(ref_ids[1])
    assert state["format"] == 1 and state["file"] == "episodes.mcap" and state["part"] == 0
    assert state["episode_id"] == n_ab and state["train_every"] == 3 and state["frames"] == 8 * N_ROWS * BATCH
    # training episodes that started in the first 8 batches, counted from the rollout itself
    t = td["observation"][..., 3].numpy()
    assert state["counts"]["train"] == int((t[:, : 8 * BATCH] == 0).sum())
    ref_ab = resumed["ref"].episodes[:n_ab]
    assert state["logged"] == {s: sum(ep["stage"] == s for ep in ref_ab) for s in ("train", "eval", "grid")}
    # the rows whose every-3rd episode is in progress at the end of batch 8
    kept = {(i, row) for j, (i, row) in enumerate(sorted(zip(*np.nonzero(t.T == 0)))) if j % 3 == 0}
    in_flight = {row: (a, row) for row, a, e in reference_episodes(td) if a < 8 * BATCH <= e and (a, row) in kept}
    assert in_flight and sorted(p["row"] for p in state["partials"]) == sorted(in_flight)
    for p in state["partials"]:
        a = in_flight[p["row"]][0]
        assert sum(len(q["reward"]) for q in p["parts"]) == 8 * BATCH - a
        assert p["start"] == tuple(td["observation"][p["row"], a, :3].tolist())
    assert os.path.getsize(resumed["dir"] / "episodes.mcap") >= state["size"]
    assert state["clock_ns"] > FROZEN_NS


def test_a_resumed_run_is_one_log_equal_to_the_uninterrupted_one(resumed):
    data, ref, state, ref_ids = resumed["data"], resumed["ref"], resumed["state"], resumed["ref_ids"]
    n_ab = len(ref_ids[0]) + len(ref_ids[1])
    # what the killed processes left: C logged after the checkpoint, and dropped on resume
    first = resumed["after_kill_1"]
    assert resumed["c_logged_1"] == resumed["c_logged_2"] == len(ref_ids[2]) > 0
    assert first.recovered and len(first.episodes) == n_ab + len(ref_ids[2])
    second = resumed["after_kill_2"]
    assert second.recovered and [p.path.name for p in second.parts] == ["episodes.mcap", "episodes.part1.mcap"]
    assert [p.complete for p in second.parts] == [True, False] and "episodes.part1.mcap" in second.notice
    assert second.episodes == first.episodes  # the second kill repeated C exactly, in part 1

    # the resumed log: ids continue, nothing twice, everything as the uninterrupted logger wrote it
    assert resumed["ids"] == ref_ids[2:]
    assert not data.recovered and data.notice is None and data.dropped == 0
    assert [ep["episode"] for ep in data.episodes] == list(range(sum(map(len, ref_ids))))
    assert data.episodes == ref.episodes  # summaries, log times (frozen clock), info included
    assert data.steps == ref.steps and data.scenes == ref.scenes
    assert data.metadata["config"] == ref.metadata["config"] and data.settings["train_every"] == 3
    # some training episode that started before the checkpoint was logged whole after it
    assert any(
        ep["stage"] == "train" and ep["episode"] >= n_ab and ep["index"] < state["counts"]["train"]
        for ep in data.episodes
    )
    assert [(p.path.name, p.number, p.episodes, p.complete, p.continues_from_frame) for p in data.parts] == [
        ("episodes.mcap", 0, n_ab, True, None),
        ("episodes.part1.mcap", 1, len(ref.episodes) - n_ab, True, 8 * N_ROWS * BATCH),
    ]
    # one episode's steps from each part, found by the search of the summary pass
    some = read_log(resumed["dir"], steps=[1, n_ab + 1])
    assert some.steps == {i: ref.steps[i] for i in (1, n_ab + 1)}

    # byte for byte, through the mcap library: the parts' messages are the uninterrupted log's
    part0, part1 = resumed["dir"] / "episodes.mcap", resumed["dir"] / "episodes.part1.mcap"
    assert sorted(p.name for p in resumed["dir"].iterdir()) == ["episodes.mcap", "episodes.part1.mcap"]
    raw = part0.read_bytes()
    assert raw[: state["size"]] == resumed["part0_at_kill_1"][: state["size"]]  # cut back, then a footer
    assert len(raw) == state["size"] + 13 + 29 + 8  # a Data End record (13 bytes), a Footer (29), the magic (8)
    assert raw.endswith(b"\x89MCAP0\r\n")
    (m0, meta0), (m1, meta1), (mref, metaref) = library_read(part0), library_read(part1), library_read(ref.path)
    assert m0 + m1 == mref
    assert {t for t, _, _ in m0} == {t for t, _, _ in m1} == {"/step", "/episode", "/scene", "/world"}
    assert meta0 == metaref
    assert meta1 == {
        **metaref,
        "part": {
            "part": "1",
            "continues_from_frame": str(8 * N_ROWS * BATCH),
            "first_episode": str(n_ab),
            "previous": '"episodes.mcap"',
        },
    }
    assert meta0["part"] == {"part": "0", "continues_from_frame": "null", "first_episode": "0", "previous": "null"}


def test_inspector_summarises_a_log_in_parts_once(resumed, capsys):
    from pathrl.inspect import main

    ref, n = resumed["ref"], len(resumed["ref"].episodes)
    n0 = len(resumed["ref_ids"][0]) + len(resumed["ref_ids"][1])
    assert main([str(resumed["dir"])]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{resumed['dir'] / 'episodes.mcap'}: {n} episodes (")
    assert lines[1] == "log: 2 parts (episodes.mcap, episodes.part1.mcap)"
    assert main([str(resumed["ref_dir"])]) == 0
    ref_lines = capsys.readouterr().out.splitlines()
    assert ref_lines[1] == "log: 1 part (episodes.mcap)" and lines[2:] == ref_lines[2:]  # the same table
    rows = {ln.split()[0]: int(ln.split()[1]) for ln in lines[3:]}
    assert rows == {**Counter(ep["stage"] for ep in ref.episodes), "all": n}

    assert main([str(resumed["dir"]), "json=true"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["all"]["episodes"] == n and not got["recovered"]
    assert [(Path(p["file"]).name, p["episodes"], p["continues_from_frame"]) for p in got["parts"]] == [
        ("episodes.mcap", n0, None),
        ("episodes.part1.mcap", n - n0, 8 * N_ROWS * BATCH),
    ]
    eid = n - 3  # an episode of the second part, with its steps
    assert main([str(resumed["dir"]), f"episode={eid}", "json=true"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["episode"] == ref.episode(eid) and got["steps"] == ref.steps.get(eid, [])


def test_resume_without_a_state_starts_the_log_again(run, tmp_path, monkeypatch):
    """A run killed before its first checkpoint resumes from the start: its old log files are removed."""
    monkeypatch.setattr(time, "time_ns", lambda: FROZEN_NS)
    env, td = run["env"], run["td"]
    a, b, _, _ = resume_calls(td)
    old = tmp_path / "run"
    with EpisodeLogger(old, **logger_kw(env)) as log:
        assert log_calls(log, a)
    raw = (old / "episodes.mcap").read_bytes()
    (old / "episodes.part1.mcap").write_bytes(raw[: len(raw) // 2])  # parts of an earlier resume, cut
    (old / "episodes.part2.mcap").write_bytes(b"")
    (old / "metrics.csv").write_text("not the log's\n")
    log = EpisodeLogger.resume(old, None, **logger_kw(env))
    assert log.path == old / "episodes.mcap" and log.part == 0
    ids = log_calls(log, b)
    log.close()
    with EpisodeLogger(tmp_path / "ref", **logger_kw(env)) as ref_log:
        ref_ids = log_calls(ref_log, b)
    assert ids == ref_ids == list(range(len(ref_ids))) and ids
    assert sorted(p.name for p in old.iterdir()) == ["episodes.mcap", "metrics.csv"]
    data, ref = read_log(old), read_log(tmp_path / "ref")
    assert data.episodes == ref.episodes and data.steps == ref.steps and len(data.parts) == 1
    assert library_read(old / "episodes.mcap") == library_read(tmp_path / "ref" / "episodes.mcap")


def test_a_log_resumed_from_successive_checkpoints_has_a_part_for_each(run, tmp_path, monkeypatch):
    """Checkpoints after A and after B, each followed by work that a resume drops; the log is A, B, C once."""
    monkeypatch.setattr(time, "time_ns", lambda: FROZEN_NS)
    env, td = run["env"], run["td"]
    a, b, c, d = resume_calls(td)
    kw = logger_kw(env)
    log = EpisodeLogger(tmp_path / "run", **kw)
    log_calls(log, a)
    first = log.state_dict()
    log_calls(log, d)  # after the checkpoint: dropped
    log.close()
    log = EpisodeLogger.resume(tmp_path / "run" / "episodes.mcap", first, **kw)
    log_calls(log, b)
    second = log.state_dict()
    assert (second["file"], second["part"]) == ("episodes.part1.mcap", 1)
    log_calls(log, d)
    log.close()
    log = EpisodeLogger.resume(tmp_path / "run", second, **kw)
    assert log.path == tmp_path / "run" / "episodes.part2.mcap" and log.part == 2
    log_calls(log, c)
    log.close()
    with EpisodeLogger(tmp_path / "ref", **kw) as ref_log:
        ref_ids = [log_calls(ref_log, calls) for calls in (a, b, c)]
    data, ref = read_log(tmp_path / "run"), read_log(tmp_path / "ref")
    assert [p.episodes for p in data.parts] == [len(i) for i in ref_ids]
    assert [p.continues_from_frame for p in data.parts] == [None, 4 * N_ROWS * BATCH, 8 * N_ROWS * BATCH]
    assert data.episodes == ref.episodes and data.steps == ref.steps and not data.recovered
    msgs = [library_read(tmp_path / "run" / f"episodes{s}.mcap")[0] for s in ("", ".part1", ".part2")]
    assert sum(msgs, []) == library_read(ref.path)[0]
    assert library_read(data.parts[2].path)[1]["part"]["previous"] == '"episodes.part1.mcap"'
    alone = read_log(data.parts[1].path)  # a later part named on its own is read alone
    assert [p.path for p in alone.parts] == [data.parts[1].path]
    assert alone.episodes == ref.episodes[len(ref_ids[0]) : len(ref_ids[0]) + len(ref_ids[1])]


def test_resume_refuses_a_state_that_does_not_fit_and_touches_nothing(run, tmp_path):
    env, td = run["env"], run["td"]
    a, _, _, _ = resume_calls(td)
    log = EpisodeLogger(tmp_path, **logger_kw(env))
    log_calls(log, a)
    state = log.state_dict()
    log.close()  # a finished log: resuming cuts its summary off again
    with pytest.raises(ConfigError, match="is closed: it cannot be resumed"):
        log.state_dict()
    path = tmp_path / "episodes.mcap"
    size = path.stat().st_size
    assert size > state["size"]
    cases = [
        ({**state, "size": size + 1}, {}, f"episodes.mcap has {size} bytes, fewer than the {size + 1}"),
        (state, {"train_every": 4}, "written with train_every=3, this logger has train_every=4"),
        (state, {"dt": 0.5}, "written with dt=0.25, this logger has dt=0.5"),
        ({**state, "format": 0}, {}, "not an EpisodeLogger state"),
        ({**state, "part": 1, "file": "episodes.part1.mcap"}, {}, "part episodes.part1.mcap is missing"),
        ({**state, "file": "other.mcap"}, {}, "the state is of the log other.mcap"),
    ]
    for bad, kw, words in cases:
        with pytest.raises(ConfigError, match=words):
            EpisodeLogger.resume(tmp_path, bad, **{**logger_kw(env), **kw})
    with pytest.raises(TypeError):  # no scenario
        EpisodeLogger.resume(tmp_path, state, train_every=3)
    assert path.stat().st_size == size and sorted(p.name for p in tmp_path.iterdir()) == ["episodes.mcap"]
    full = read_log(tmp_path)
    EpisodeLogger.resume(tmp_path, state, **logger_kw(env)).close()  # resumed at once: an empty second part
    data = read_log(tmp_path)
    assert data.episodes == full.episodes and [p.episodes for p in data.parts] == [len(full.episodes), 0]
    (tmp_path / "episodes.part3.mcap").write_bytes(b"")
    with pytest.raises(ConfigError, match=r"part 2 \(episodes.part2.mcap\) is missing, but part 3 is there"):
        read_log(tmp_path)
    (tmp_path / "episodes.part3.mcap").unlink()
    shutil.copyfile(tmp_path / "episodes.mcap", tmp_path / "episodes.part2.mcap")  # the same episodes again
    with pytest.raises(ConfigError, match="repeats episode ids of the parts before it"):
        read_log(tmp_path)


# ---------------------------------------------------------------- the fast reader against the mcap library
def fast_messages(path, topics=("/step", "/episode", "/scene", "/world")):
    from pathrl.mcap._fastscan import Scan

    scan = Scan(path)
    try:
        return [(topic, ns, bytes(data)) for topic, ns, data in scan.messages(set(topics))], scan
    finally:
        scan.close()


def test_fast_reader_yields_what_the_mcap_library_reads(run):
    """pathrl's chunk scanner and ``mcap.reader.make_reader``: the same messages, in the same order."""
    from mcap.reader import make_reader

    from pathrl.mcap._fastscan import Scan

    with open(run["file"], "rb") as f:
        ref = [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=False)]
    assert {t for t, _, _ in ref} == {"/step", "/episode", "/scene", "/world"}
    got, scan = fast_messages(run["file"])
    assert scan.complete and scan.error is None
    assert got == ref
    for topic in ("/episode", "/scene"):  # chunks without the topic are skipped; the rest is the same
        assert fast_messages(run["file"], [topic])[0] == [r for r in ref if r[0] == topic]
    # one episode's steps, found by searching the chunks of its time window for their prefix
    ep = run["data"].episodes[5]
    scan = Scan(run["file"])
    try:
        found = [d for _, d in scan.find("/step", {b'{"episode":5,': 5}, [(ep["t_start"], ep["t_end"])])]
    finally:
        scan.close()
    want = [d for t, _, d in ref if t == "/step" and json.loads(d)["episode"] == 5]
    assert found == want and len(want) == ep["steps"]


def test_fast_reader_on_a_cut_file_yields_what_the_mcap_streaming_reader_reads_before_the_cut(run, tmp_path):
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    raw = run["file"].read_bytes()
    sizes = []
    for frac in (0.3, 0.5, 0.9):
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(raw[: int(len(raw) * frac)])
        ref = []
        with open(cut, "rb") as f, pytest.raises(McapError):
            for _, ch, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                ref.append((ch.topic, m.log_time, m.data))
        got, scan = fast_messages(cut)
        assert not scan.complete and scan.error.startswith("the file ends inside a record")
        assert got == ref
        sizes.append(len(ref))
    assert 0 < sizes[0] < sizes[1] < sizes[2]


# ---------------------------------------------------------------- one palette
def test_scenes_inspector_and_feasible_set_share_the_outcome_palette(run):
    from mcap.reader import make_reader

    import pathrl.inspect
    from pathrl.outcomes import OUTCOMES, PALETTE, rgba
    from pathrl.plots import OUTCOME_COLORS

    assert OUTCOME_COLORS == {k: PALETTE[k] for k in OUTCOMES}
    assert pathrl.inspect.PALETTE is PALETTE
    by_outcome = {}
    with open(run["file"], "rb") as f:
        for _, _ch, m in make_reader(f).iter_messages(topics=["/scene"]):
            for ent in json.loads(m.data)["entities"]:
                outcome = {kv["key"]: kv["value"] for kv in ent["metadata"]}["outcome"]
                want = dict(zip("rgba", rgba(outcome)))
                assert ent["lines"][0]["color"] == ent["spheres"][0]["color"] == want
                by_outcome[outcome] = want
    assert set(by_outcome) == set(OUTCOMES)


# ---------------------------------------------------------------- inspector
def expected_table(td):
    """Counts and means by stage computed from the rollout itself, not from the log."""
    rew = td["next", "reward"][..., 0].double().numpy()
    out_code = td["next", "outcome"].numpy()
    eps = reference_episodes(td)
    first = {}
    for row, a, e in eps:
        first.setdefault(row, (row, a, e))
    table = {}
    for stage, group in (("eval", list(first.values())), ("train", eps)):
        outcomes = Counter(OUTCOME_NAMES[out_code[r, e]] for r, a, e in group)
        table[stage] = {
            "episodes": len(group),
            "outcomes": {k: outcomes.get(k, 0) for k in ("success", "collision", "out_of_bounds", "timeout")},
            "success_rate": outcomes.get("success", 0) / len(group),
            "mean_return": float(np.mean([rew[r, a : e + 1].sum() for r, a, e in group])),
            "mean_steps": float(np.mean([e - a + 1 for r, a, e in group])),
        }
    return table


def test_inspector_table_on_a_known_log(run, capsys):
    from pathrl.inspect import main

    want = expected_table(run["td"])
    assert main([str(run["dir"]), "json=true"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["recovered"] is False and got["scenario"] == "single" and got["train_every"] == 1
    for stage, w in want.items():
        g = got["stages"][stage]
        assert g["episodes"] == w["episodes"] and g["outcomes"] == w["outcomes"]
        assert g["success_rate"] == pytest.approx(w["success_rate"])
        assert g["mean_return"] == pytest.approx(w["mean_return"], rel=1e-6)
        assert g["mean_steps"] == pytest.approx(w["mean_steps"])
    assert got["all"]["episodes"] == want["eval"]["episodes"] + want["train"]["episodes"]

    assert main([f"run={run['file']}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "log: 1 part (episodes.mcap)"
    assert lines[2].split()[:6] == ["stage", "episodes", "success", "collision", "out_of_bounds", "timeout"]
    rows = {ln.split()[0]: ln.split() for ln in lines[3:]}
    for stage, w in want.items():
        r = rows[stage]
        assert [int(v) for v in r[1:6]] == [w["episodes"], *w["outcomes"].values()]
        assert r[6] == f"{100 * w['success_rate']:.1f}%"
        assert float(r[7]) == pytest.approx(w["mean_return"], abs=0.051)
        assert float(r[8]) == pytest.approx(w["mean_steps"], abs=0.051)


def test_inspector_episode_table_plot_and_json(run, tmp_path, capsys):
    from pathrl.inspect import main

    data = run["data"]
    ep = data.episodes[3]
    assert main([str(run["dir"]), "episode=3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"episode 3 ({ep['stage']} #{ep['index']}, row {ep['row']})")
    assert lines[1] == 'info: {"frames": 0}'  # eval episodes were logged with info
    assert len(lines) == ep["steps"] + 3 and lines[-1].split()[-1] == ep["outcome"]
    assert main([str(run["dir"]), "episode=3", "json=true"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["episode"] == ep and got["steps"] == data.steps[3]
    out = tmp_path / "paths.png"
    assert main([str(run["dir"]), f"plot={out}", "episodes=0-5,9"]) == 0
    assert f"wrote {out} (7 episodes)" in capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ConfigError, match="episode 9999 is not in"):
        read_log(run["dir"], steps=False).episode(9999)


def test_bad_files_give_one_line_errors_and_cut_files_a_notice(run, tmp_path):
    from mcap.writer import Writer

    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap file\n")
    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_message(w.register_channel("/chatter", "json", 0), 1, b"{}", 1)
        w.finish()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(run["file"].read_bytes()[: run["file"].stat().st_size // 2])
    (tmp_path / "rundir").mkdir()
    cases = {
        tmp_path / "missing.mcap": "no such file",
        empty: "is empty",
        text: "is not an MCAP file",
        other: "not a pathrl episode log",
        tmp_path / "rundir": "without episodes.mcap",
    }
    for path, words in cases.items():
        r = run_cli(path)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert lines[0].startswith("error: ") and words in lines[0] and str(path) in lines[0]
    r = run_cli(cut)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 0 and len(lines) == 1 and lines[0].startswith("notice: recovered "), r.stderr
    assert "Traceback" not in r.stderr and "episodes" in r.stdout.splitlines()[0]
    r = run_cli(run["dir"], "episode=100000")
    assert r.returncode == 2 and r.stderr.startswith("error: episode 100000 is not in")
    assert len(r.stderr.splitlines()) == 1


def test_inspector_keeps_the_old_argparse_spelling_with_a_notice(run, tmp_path, capsys):
    from pathrl.inspect import main

    assert main([str(run["dir"]), "episode=3", "json=true"]) == 0
    new = capsys.readouterr()
    out = tmp_path / "old.png"
    assert main([str(run["dir"]), "--episode", "3", "--json", "--plot", str(out), "--episodes", "0-2"]) == 0
    old = capsys.readouterr()
    assert old.err.startswith("note: pathrl.inspect: the --option spelling is deprecated; write key=value")
    assert len(old.err.splitlines()) == 1
    got = json.loads(old.out)
    assert got.pop("plot") == {"file": str(out), "episodes": [0, 1, 2]} and got == json.loads(new.out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and new.err == ""


@pytest.mark.parametrize(
    "argv, words",
    [
        (["{dir}", "episodes=5-2"], "episodes must be ids like 0-9,12 or 'all', got '5-2' (5-2 is a reversed range)"),
        (["{dir}", "--episodes", "5-2"], "got '5-2' (5-2 is a reversed range)"),
        (["{dir}", "episodes=-1"], "episodes must be ids like"),
        (["{dir}", "stage=test"], "stage must be one of train, eval, grid, got 'test'"),
        (["{dir}", "episode=three"], "episode must be an integer, got 'three'"),
        (["{dir}", "json=maybe"], "json must be true or false"),
        (["{dir}", "colour=red"], "colour is not an argument"),
        (["{dir}", "--colour", "red"], "--colour is not an argument"),
        (["{dir}", "{dir}"], "is not key=value"),
        (["{dir}", "run={dir}"], "run is given twice"),
        (["episode=3"], "run=... is required"),
        (["{dir}", "plot={tmp}/no/such/dir/p.png"], "the directory {tmp}/no/such/dir does not exist"),
        (["{dir}", "plot={tmp}/p.png", "episodes=9999"], "episode 9999 is not in"),
    ],
)
def test_inspector_argument_errors_are_one_line(run, tmp_path, capsys, monkeypatch, argv, words):
    from pathrl.inspect import main

    monkeypatch.delenv("PATHRL_TRACEBACK", raising=False)
    fill = {"dir": run["dir"], "tmp": tmp_path}
    with pytest.raises(SystemExit) as exc:
        main([a.format(**fill) for a in argv])
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("note: ")]
    assert exc.value.code == 2 and len(err) == 1, err
    assert err[0].startswith("error: ") and words.format(**fill) in err[0], err
    assert not (tmp_path / "p.png").exists()


def test_inspector_help(capsys):
    from pathrl.inspect import main

    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "arguments of python -m pathrl.inspect (key=value):" in out
    assert all(f"  {name} " in out for name in ("run", "episode", "plot", "episodes", "stage", "json"))


# ---------------------------------------------------------------- Foxglove
def test_scene_messages_validate_against_foxgloves_published_schema(run):
    """Read with the ``mcap`` library itself: schema names and encodings, and every message validates."""
    import jsonschema
    from mcap.reader import make_reader

    official = json.loads((DATA / "SceneUpdate.json").read_text())
    validator = jsonschema.validators.validator_for(official)(official)
    validator.check_schema(official)

    def strip(d):
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k not in ("description", "$comment")}
        return [strip(v) for v in d] if isinstance(d, list) else d

    assert scene_update_schema() == strip(official)
    seen = Counter()
    own = {}
    with open(run["file"], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            msg = json.loads(message.data)
            if channel.topic in ("/scene", "/world"):
                assert schema.name == "foxglove.SceneUpdate"
                assert json.loads(schema.data) == scene_update_schema()
                validator.validate(msg)
                for ent in msg["entities"]:
                    assert ent["frame_id"] == "world"
            else:
                v = own.setdefault(schema.name, jsonschema.Draft202012Validator(json.loads(schema.data)))
                v.validate(msg)
            seen[channel.topic] += 1
    n = len(run["data"].episodes)
    assert seen["/scene"] == seen["/episode"] == n and seen["/world"] >= 1
    assert seen["/step"] == sum(ep["steps"] for ep in run["data"].episodes)


def test_each_training_episode_gets_its_own_time_window(run):
    data = run["data"]
    trains = [ep for ep in data.episodes if ep["stage"] == "train"]
    dt_ns = 250_000_000
    for a, b in zip(trains, trains[1:]):
        assert b["t_start"] > a["t_end"]
    for ep in trains:
        assert ep["t_end"] - ep["t_start"] == (ep["steps"] - 1) * dt_ns
    evals = [ep for ep in data.episodes if ep["stage"] == "eval"]
    assert len({ep["t_start"] for ep in evals}) == 1  # side by side: one window
    assert max(ep["t_end"] for ep in evals) < trains[0]["t_start"]


def test_bad_arguments_raise_config_errors(run, tmp_path):
    env = run["env"]
    with pytest.raises(ConfigError, match="train_every"):
        EpisodeLogger.from_env(tmp_path, env, train_every=0)
    with EpisodeLogger.from_env(tmp_path, env) as log:
        with pytest.raises(ConfigError, match="stage must be one of"):
            log.log_rollout(run["td"], "test")
    with pytest.raises(ConfigError, match="is closed"):
        log.log_rollout(run["td"], "eval")


def test_step_messages_are_the_bytes_json_dumps_would_write():
    from pathrl.mcap.writer import _step_messages

    rng = np.random.default_rng(0)
    n = 5
    ep = {
        "xy": rng.normal(size=(n, 2)).astype(np.float32) * 300,
        "phi": rng.normal(size=n).astype(np.float32),
        "action": rng.normal(size=n).astype(np.float32) * 0.1,
        "reward": rng.normal(size=n).astype(np.float32),
        "terms": {k: rng.normal(size=n).astype(np.float32) for k in TERM_NAMES},
        "outcome": np.array([0, 0, 0, 0, 2]),
        "done": np.array([0, 0, 0, 0, 1], bool),
        "terminated": np.array([0, 0, 0, 0, 1], bool),
        "truncated": np.zeros(n, bool),
    }
    got = _step_messages(7, "eval", 0.25, ep)
    for k, data in enumerate(got):
        want = {
            "episode": 7,
            "stage": "eval",
            "step": k + 1,
            "time": (k + 1) * 0.25,
            "x": float(ep["xy"][k, 0]),
            "y": float(ep["xy"][k, 1]),
            "phi": float(ep["phi"][k]),
            "action": float(ep["action"][k]),
            "reward": float(ep["reward"][k]),
            "terms": {t: float(ep["terms"][t][k]) for t in TERM_NAMES},
            "outcome": int(ep["outcome"][k]),
            "done": bool(ep["done"][k]),
            "terminated": bool(ep["terminated"][k]),
            "truncated": False,
        }
        assert data == json.dumps(want, separators=(",", ":")).encode()
    ep["reward"][1] = np.nan  # not JSON's business, but it must not break the log
    assert math.isnan(json.loads(_step_messages(7, "eval", 0.25, ep)[1])["reward"])


def test_path_scene_is_the_bytes_json_dumps_would_write():
    from pathrl.mcap.scene import path_update, path_update_bytes

    rng = np.random.default_rng(1)
    summary = {"episode": 12, "stage": "grid", "start": [-0.0, 250.5], "outcome": "success", "steps": 3, "return": 1.5}
    paths = [
        rng.normal(size=(40, 2)).astype(np.float32) * 300,  # what the writer passes: float32, start included
        np.array([[-0.0, 250.5], [0.004, -0.004], [1e-7, 1234.5678]]),  # float64: -0.0 and roundings to 0
        [[1.0, 2.0]],  # a list, one point
    ]
    for xy in paths:
        want = json.dumps(path_update(5, 9, summary, xy, 1), separators=(",", ":")).encode()
        assert path_update_bytes(5, 9, summary, xy, 1) == want
    bad = np.array([[1.0, 2.0], [np.nan, np.inf]])  # not finite: json.dumps's NaN and Infinity, as before
    want = json.dumps(path_update(5, 9, summary, bad, 3), separators=(",", ":")).encode()
    assert path_update_bytes(5, 9, summary, bad, 3) == want and b"NaN" in want


def test_long_path_scenes_by_table_are_the_bytes_json_dumps_would_write():
    # paths of more than 8 points format their rounded coordinates from a table of k / 100 (pathrl.mcap.scene):
    # the bytes of json.dumps of path_update's message, with negative zeros, halves of a hundredth, float32
    # values, the table's edges and values beyond it (each then formatted)
    from pathrl.mcap import scene
    from pathrl.mcap.scene import path_update, path_update_bytes

    rng = np.random.default_rng(2)
    summary = {"episode": 3, "stage": "eval", "start": [10.0, -20.0], "outcome": "collision", "steps": 9}
    summary["return"] = -2.0
    halves = np.arange(-50, 50) / 100 + 0.005
    paths = [
        np.column_stack([halves, -halves]),
        np.array([[-0.004, 0.0]] * 5 + [[-0.0, -0.001]] * 5),  # negative zeros after rounding
        rng.uniform(-1000, 1000, size=(300, 2)).astype(np.float32),
        np.array([[999.994, -999.995]] * 9 + [[1000.0, -1000.0]]),  # the table's edges
        np.array([[0.0, 1.0]] * 9 + [[1000.006, 5e6]]),  # beyond it
    ]
    for xy in paths:
        want = json.dumps(path_update(1, 2, summary, xy, 2), separators=(",", ":")).encode()
        assert path_update_bytes(1, 2, summary, xy, 2, table=True) == want
        assert path_update_bytes(1, 2, summary, xy, 2) == want
    assert scene._rounded_text(np.array([[1000.006, 0.0]])) is None
    assert scene._rounded_text(np.array([[-0.001, 0.125]])) == ["-0.0", "0.12"]  # numpy rounds half to even
