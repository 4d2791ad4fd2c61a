"""Checkpoint time and size with a full 1M-transition replay buffer, and the time from resume to the first update.

    python benchmarks/checkpoint_cost.py [--transitions 1000000] [--every-s 60]

Fills the default config's buffer (``training.buffer_size``, 1,000,000) with transitions of the
default env, then times what a checkpoint at the default interval writes (pathrl/checkpoint.py): the
chunk of transitions collected since the previous checkpoint (at the default run's rate, measured
here) plus ``last.pt``; then the restore of a run whose buffer is full (loading every chunk) up to
its first gradient step. Prints the figures; nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pathrl.build import TRANSITION_KEYS, make_agent, make_env, make_replay_buffer, make_reward, make_scenario  # noqa: E402
from pathrl.checkpoint import Checkpointer  # noqa: E402
from pathrl.config import compose  # noqa: E402
from pathrl.run_dir import RunDir  # noqa: E402
from pathrl.schedule import EpisodeStats, TrainState  # noqa: E402


def du(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--transitions", type=int, default=1_000_000)
    p.add_argument("--every-s", type=float, default=60.0)
    p.add_argument(
        "--frames-per-s",
        type=float,
        default=3300.0,
        help="collection rate of the default run (docs/results.md: ~300k frames in ~90 s)",
    )
    a = p.parse_args()
    torch.set_num_threads(1)
    cfg = compose(["logging.mcap=false"])
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario))
    agent = make_agent(cfg.agent, env)
    batch = env.rollout(16, break_when_any_done=False).reshape(-1).select(*TRANSITION_KEYS)  # 1024 transitions
    per_ckpt = max(1, int(a.every_s * a.frames_per_s) // 1024) * 1024  # whole batches of 1024
    a.transitions = max(1024, a.transitions // 1024 * 1024)
    with tempfile.TemporaryDirectory() as d:
        run = RunDir(d)
        ck = Checkpointer(cfg, run)
        buffer = make_replay_buffer(cfg)
        state, stats = TrainState(best={"actor": agent.policy.state_dict()}), EpisodeStats(torch.zeros(64))
        times, sizes = [], []
        filled = 0
        while filled < a.transitions:
            n = min(per_ckpt, a.transitions - filled)
            for _ in range(n // 1024):
                buffer.extend(batch)
                ck.add(batch)
            filled += (n // 1024) * 1024
            state.frames = filled
            before = du(run.path) if run.path.exists() else 0
            t0 = time.perf_counter()
            ck.save(cfg, state, agent, env, None, stats, None)
            times.append(time.perf_counter() - t0)
            sizes.append(du(run.path) - before)
        print(
            f"buffer {len(buffer):,} transitions; {len(times)} checkpoints of {per_ckpt:,} new transitions "
            f"({a.every_s:g} s at {a.frames_per_s:g} frames/s)"
        )
        print(
            f"checkpoint time: median {sorted(times)[len(times) // 2]:.3f} s, max {max(times):.3f} s; "
            f"written per checkpoint: median {sorted(sizes)[len(sizes) // 2] / 1e6:.1f} MB; "
            f"run directory {du(run.path) / 1e6:.0f} MB; last.pt {run.checkpoint_path.stat().st_size / 1e6:.2f} MB"
        )
        print(f"share of training time at the default interval: {100 * max(times) / a.every_s:.2f} % (max)")
        saved = run.load_checkpoint()
        t0 = time.perf_counter()
        agent2 = make_agent(cfg.agent, env)
        buffer2 = make_replay_buffer(cfg)
        Checkpointer(cfg, run).restore(saved, TrainState(), agent2, env, buffer2, EpisodeStats(torch.zeros(64)))
        agent2.update(buffer2)
        print(
            f"resume to the first update (load last.pt, {len(saved['buffer_chunks'])} chunks, "
            f"{len(buffer2):,} transitions): {time.perf_counter() - t0:.2f} s"
        )


if __name__ == "__main__":
    main()
