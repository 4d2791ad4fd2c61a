"""How much the MCAP episode log costs, and how fast ``pathrl.inspect`` reads a big one (``docs/mcap.md``).

Usage::

    .venv/bin/python benchmarks/mcap_overhead.py            # ~3 minutes on 2 cores
    .venv/bin/python benchmarks/mcap_overhead.py --quick    # smaller sizes, ~1 minute

(a) Training stage: a TorchRL ``Collector`` (64 agents, random actions, 1024 frames a
    batch) with and without ``EpisodeLogger.log_rollout(batch, "train")`` for several
    ``train_every`` values, rounds interleaved in one process. Once with collection
    alone (the worst case: no learning at all), once with 64 DDPG-style updates per
    batch (2x128 MLPs, batch 256, plain PyTorch: a stand-in for ``pathrl.train``,
    the update-to-data ratio of SPEC section 10).
(b) Feasible-set grid: one batched rollout of ~10,000 starts x 300 steps with a
    goal-seeking policy, then ``log_rollout(td, "grid")`` with the default (summaries +
    paths) and with ``grid_steps=True``.
(c) A ~100 MB log (eval episodes with every step), and the wall-clock time of
    ``python -m pathrl.inspect`` on it (summary, one episode, a plot, a cut copy).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pathrl.env import make_env  # noqa: E402
from pathrl.geometry import wrap_angle  # noqa: E402
from pathrl.mcap import DEFAULT_TRAIN_EVERY, EpisodeLogger, read_log  # noqa: E402


class Seek(torch.nn.Module):
    """Steer at the goal (a fixed policy: paths that succeed or collide)."""

    def __init__(self, goal, max_turn):
        super().__init__()
        self.goal, self.max_turn = goal, max_turn

    def forward(self, obs):
        d = self.goal - obs[:, :2]
        return wrap_angle(torch.atan2(d[:, 1], d[:, 0]) - obs[:, 2]).clamp(-self.max_turn, self.max_turn).unsqueeze(-1)


class Updates:
    """``n`` DDPG-style actor-critic updates on random data: the cost of learning per batch."""

    def __init__(self, n: int):
        self.n = n
        mlp = lambda i, o: torch.nn.Sequential(  # noqa: E731
            torch.nn.Linear(i, 128),
            torch.nn.ReLU(),
            torch.nn.Linear(128, 128),
            torch.nn.ReLU(),
            torch.nn.Linear(128, o),
        )
        self.actor, self.critic = mlp(5, 1), mlp(6, 1)
        self.opt_a = torch.optim.Adam(self.actor.parameters(), 3e-4)
        self.opt_c = torch.optim.Adam(self.critic.parameters(), 1e-3)
        self.obs, self.act, self.y = torch.randn(256, 5), torch.randn(256, 1), torch.randn(256, 1)

    def __call__(self):
        for _ in range(self.n):
            q = self.critic(torch.cat((self.obs, self.act), -1))
            loss_c = ((q - self.y) ** 2).mean()
            self.opt_c.zero_grad()
            loss_c.backward()
            self.opt_c.step()
            loss_a = -self.critic(torch.cat((self.obs, self.actor(self.obs)), -1)).mean()
            self.opt_a.zero_grad()
            loss_a.backward()
            self.opt_a.step()


def train_stage(tmp: Path, batches: int, rounds: int, ks, updates: int) -> None:
    from torchrl.collectors import Collector

    env = make_env("single", "apf_delta", num_envs=64, seed=0, reward_terms=True)
    col = Collector(env, None, frames_per_batch=1024, total_frames=-1)
    it = iter(col)
    upd = Updates(updates) if updates else None
    next(it)  # warm-up
    if upd:
        upd()
    variants = [None, *ks]
    total = {v: 0.0 for v in variants}
    logt = {v: 0.0 for v in variants}
    episodes = {v: [0, 0] for v in variants}
    for r in range(rounds):
        for v in variants:
            log = (
                None
                if v is None
                else EpisodeLogger.from_env(tmp / f"train_k{v}_{updates}_{r}.mcap", env, train_every=v)
            )
            t0 = time.perf_counter()
            for _ in range(batches):
                batch = next(it)
                if log is not None:
                    log.log_rollout(batch, "train")
                if upd:
                    upd()
            total[v] += time.perf_counter() - t0
            if log is not None:
                logt[v] += log.seconds
                episodes[v][0] += log.logged["train"]
                episodes[v][1] += log.counts["train"]
                log.close()
    col.shutdown()
    frames = rounds * batches * 1024
    what = f"collection + {updates} updates a batch" if updates else "collection alone (no learning)"
    print(f"\n(a) training stage, {what}: {frames} frames per variant, {rounds} interleaved rounds")
    print(f"{'variant':<26}{'wall s':>8}{'log s':>8}{'log/wall':>10}{'wall vs none':>14}{'logged':>14}")
    base = total[None]
    for v in variants:
        name = "no logging" if v is None else f"train_every={v}" + (" (default)" if v == DEFAULT_TRAIN_EVERY else "")
        lg = f"{episodes[v][0]}/{episodes[v][1]}" if v is not None else "-"
        frac = f"{100 * logt[v] / total[v]:.1f}%" if v is not None else "-"
        print(f"{name:<26}{total[v]:>8.2f}{logt[v]:>8.3f}{frac:>10}{100 * (total[v] / base - 1):>+13.1f}%{lg:>14}")
    if ks:
        k1 = ks[0]
        print(f"cost of one logged episode (train_every={k1}): {1e3 * logt[k1] / max(episodes[k1][0], 1):.2f} ms")


def grid_rollout(n_side: int, steps: int = 300):
    probe = make_env("single", "apf_delta", num_envs=1, seed=0)
    g = torch.linspace(-495.0, 495.0, n_side)
    xy = torch.stack(torch.meshgrid(g, g, indexing="xy"), -1).reshape(-1, 2)
    xy = xy[~probe.scenario.inside_zone(xy)]
    env = make_env("single", "apf_delta", num_envs=xy.shape[0], seed=0, reward_terms=True)
    pol = TensorDictModule(Seek(env.scenario.goal_tensor, env.max_turn), ["observation"], ["action"])
    t0 = time.perf_counter()
    with torch.no_grad():
        td0 = env.reset(TensorDict({"start": xy}, [xy.shape[0]]))
        td = env.rollout(steps, pol, break_when_any_done=False, auto_reset=False, tensordict=td0)
    return env, td, time.perf_counter() - t0


def grid_stage(tmp: Path, n_side: int):
    env, td, t_roll = grid_rollout(n_side)
    n = env.batch_size[0]
    print(f"\n(b) feasible-set grid: {n} starts x {td.batch_size[1]} steps, rollout {t_roll:.2f} s")
    for steps in (False, True):
        path = tmp / f"grid_{steps}.mcap"
        with EpisodeLogger.from_env(path, env, grid_steps=steps) as log:
            t0 = time.perf_counter()
            ids = log.log_rollout(td, "grid")
            t = time.perf_counter() - t0
        mean_steps = sum(e["steps"] for e in read_log(path, steps=False).episodes) / len(ids)
        print(
            f"grid_steps={steps!s:<5}: {len(ids)} episodes (mean {mean_steps:.0f} steps), log {t:.2f} s "
            f"= {t / t_roll:.2f}x the rollout, {path.stat().st_size / 1e6:.1f} MB"
        )
    return env, td


def big_log(tmp: Path, env, td, size_mb: float) -> Path:
    path = tmp / "big" / "episodes.mcap"
    t0 = time.perf_counter()
    with EpisodeLogger.from_env(path.parent, env, {"note": "benchmark"}) as log:
        while path.stat().st_size < size_mb * 1e6:
            log.log_rollout(td, "eval")
        n = log.episode_id
    t = time.perf_counter() - t0
    print(f"\n(c) log of {path.stat().st_size / 1e6:.1f} MB: {n} eval episodes with every step, written in {t:.1f} s")
    return path


def timed_cli(*args) -> tuple[float, str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-m", "pathrl.inspect", *map(str, args)], capture_output=True, text=True, env=env, cwd=ROOT
    )
    return time.perf_counter() - t0, r.stdout, r.stderr


def inspect_stage(path: Path, tmp: Path) -> None:
    n = len(read_log(path, steps=False).episodes)
    mid = n // 2
    cut = tmp / "cut.mcap"
    with open(path, "rb") as f, open(cut, "wb") as g:
        g.write(f.read(path.stat().st_size // 2))
    cases = [
        ("summary table", (path,)),
        ("summary json=true", (path, "json=true")),
        (f"episode={mid}", (path, f"episode={mid}")),
        ("plot= (last 20)", (path, f"plot={tmp / 'plot.png'}")),
        ("summary of a copy cut at 50%", (cut,)),
    ]
    print("python -m pathrl.inspect on it (wall clock, Python start-up included):")
    for name, args in cases:
        t, out, err = timed_cli(*args)
        first = (err.strip().splitlines() or out.strip().splitlines() or [""])[0]
        print(f"  {name:<30} {t:6.2f} s   {first[:110]}")
    t, _, _ = timed_cli(path)
    print(f"  {'summary table (again, warm)':<30} {t:6.2f} s")
    t0 = time.perf_counter()
    data = read_log(path, steps=True)
    t = time.perf_counter() - t0
    print(f"  read_log(steps=True): every one of {sum(len(v) for v in data.steps.values())} step messages in {t:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs, 1 torch thread")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.quick:
            train_stage(tmp, batches=10, rounds=2, ks=[1, DEFAULT_TRAIN_EVERY], updates=0)
            train_stage(tmp, batches=4, rounds=1, ks=[DEFAULT_TRAIN_EVERY], updates=64)
            env, td = grid_stage(tmp, 50)
            path = big_log(tmp, env, td, 10)
        else:
            train_stage(tmp, batches=20, rounds=3, ks=[1, 10, DEFAULT_TRAIN_EVERY, 200], updates=0)
            train_stage(tmp, batches=10, rounds=2, ks=[10, DEFAULT_TRAIN_EVERY], updates=64)
            env, td = grid_stage(tmp, 104)
            path = big_log(tmp, env, td, 100)
        inspect_stage(path, tmp)


if __name__ == "__main__":
    main()
