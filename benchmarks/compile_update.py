"""Compiled against eager updates (``agent.compile``): updates/s, the compile time cold and warm, break-even.

    python benchmarks/compile_update.py [--agents ddpg td3] [--seconds 20] [--rounds 5] [--batch 256] [--threads 1]

For DDPG and TD3 with the default 2 x 128 networks and batch 256, on real transitions (64 agents x 160 steps):

* updates/s: ``Agent.update(buffer)`` (``pathrl.build.make_agent``, the function the training loop calls:
  sampling, TorchRL's loss, backward, both Adam steps, soft update) eager and with ``agent.compile=true``,
  interleaved in one process so that the machine's load hits both alike;
* compile time: the first compiled updates (until every compiled graph exists: the loss forward, and TD3's
  ``value_loss`` on its first critic-only step), less as many steady updates, in a fresh process each:
  cold (an empty ``TORCHINDUCTOR_CACHE_DIR``), then warm (the same directory again, a second process);
* break-even: the updates after which the compiled run has caught up the compile time, and whether a
  one-minute run of updates does more of them compiled than eager.

It prints figures (markdown tables); it is not a test. docs/results.md, "Compiled updates", has a run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

FIRST_CALLS = 4  # TD3 compiles value_loss on its 2nd call (policy_delay 2); more calls: no new graph


def build(name: str, batch: int, compiled: bool, cache: str | None):
    """An agent of ``agent=name`` (the default networks) and a buffer of real transitions."""
    import torch

    from pathrl.build import TRANSITION_KEYS, make_agent, make_env, make_replay_buffer, make_reward, make_scenario
    from pathrl.config import compose

    cfg = compose([f"agent={name}", f"agent.batch_size={batch}", f"agent.compile={str(compiled).lower()}"])
    if cache is not None:
        cfg.agent.compile_cache = cache
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=64)
    torch.manual_seed(0)
    buffer = make_replay_buffer(cfg)
    buffer.extend(env.rollout(160, break_when_any_done=False).reshape(-1).select(*TRANSITION_KEYS))
    torch.manual_seed(1)
    return make_agent(cfg.agent, env), buffer


def child(name: str, batch: int, cache: str) -> None:
    """Print the seconds of the first compiled updates and of a steady one (JSON), in this fresh process."""
    os.environ["TORCHINDUCTOR_CACHE_DIR"] = cache
    agent, buffer = build(name, batch, True, cache)
    first = []
    for _ in range(FIRST_CALLS):
        t0 = time.perf_counter()
        agent.update(buffer)
        first.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(50):
        agent.update(buffer)
    steady = (time.perf_counter() - t0) / 50
    print(json.dumps({"first": first, "steady": steady}))


def compile_seconds(name: str, batch: int, threads: int, cache: str) -> dict:
    cmd = [sys.executable, __file__, "--child", name, "--batch", str(batch), "--threads", str(threads)]
    out = subprocess.run([*cmd, "--cache", cache], capture_output=True, text=True, check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    result["compile"] = sum(result["first"]) - FIRST_CALLS * result["steady"]
    return result


def rates(name: str, batch: int, cache: str, seconds: float, rounds: int) -> dict[str, float]:
    """Updates/s of the eager and the compiled update, interleaved (each warmed up first)."""
    updates = {}
    for compiled in (False, True):
        agent, buffer = build(name, batch, compiled, cache)
        updates["compiled" if compiled else "eager"] = (agent, buffer)
    for agent, buffer in updates.values():
        for _ in range(20):
            agent.update(buffer)
    counts = dict.fromkeys(updates, 0)
    times = dict.fromkeys(updates, 0.0)
    for _ in range(rounds):
        for key, (agent, buffer) in updates.items():
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < seconds / rounds:
                agent.update(buffer)
                counts[key] += 1
            times[key] += time.perf_counter() - t0
    return {key: counts[key] / times[key] for key in updates}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--agents", nargs="+", default=["ddpg", "td3"])
    ap.add_argument("--seconds", type=float, default=20.0, help="per update kind and agent, split over rounds")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--run-seconds", type=float, default=60.0, help="the run length of the break-even question")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--cache", help=argparse.SUPPRESS)
    args = ap.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    if args.child:
        child(args.child, args.batch, args.cache)
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"torch {torch.__version__}, threads={args.threads}, batch={args.batch}, 2 x 128 networks, "
        f"{os.cpu_count()} CPUs, load average {load:.1f}"
    )
    rows = []
    for name in args.agents:
        with tempfile.TemporaryDirectory(prefix="pathrl-inductor-") as cache:
            cold = compile_seconds(name, args.batch, args.threads, cache)
            warm = compile_seconds(name, args.batch, args.threads, cache)  # a second process, the same cache
            rate = rates(name, args.batch, cache, args.seconds, args.rounds)
        saved = 1.0 / rate["eager"] - 1.0 / rate["compiled"]  # seconds per update
        row = {"agent": name, **rate, "cold": cold["compile"], "warm": warm["compile"], "saved": saved}
        for kind in ("cold", "warm"):
            c = row[kind]
            row[f"{kind}_break_even"] = c / saved if saved > 0 else float("inf")
            compiled_updates = max(0.0, args.run_seconds - c) * rate["compiled"]
            row[f"{kind}_pays"] = compiled_updates > args.run_seconds * rate["eager"]
            row[f"{kind}_updates"] = compiled_updates
        rows.append(row)
        print(
            f"{name}: first compiled updates (s) cold {[round(x, 2) for x in cold['first']]}, "
            f"warm {[round(x, 2) for x in warm['first']]}"
        )
    print("\n| agent | eager updates/s | compiled updates/s | speed-up | compile, cold (s) | compile, warm (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['agent']} | {r['eager']:.0f} | {r['compiled']:.0f} | {r['compiled'] / r['eager']:.2f} | "
            f"{r['cold']:.1f} | {r['warm']:.1f} |"
        )
    m = args.run_seconds
    print(
        f"\n| agent | break-even, cold (updates) | break-even, warm (updates) | updates in {m:g} s: eager | "
        f"compiled, cold | compiled, warm |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['agent']} | {r['cold_break_even']:,.0f} | {r['warm_break_even']:,.0f} | {m * r['eager']:,.0f} | "
            f"{r['cold_updates']:,.0f} ({'pays' if r['cold_pays'] else 'does not pay'}) | "
            f"{r['warm_updates']:,.0f} ({'pays' if r['warm_pays'] else 'does not pay'}) |"
        )


if __name__ == "__main__":
    main()
