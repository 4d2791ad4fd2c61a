"""Where an update's time goes: the replay buffer's sample, the loss forward and backward, the whole update, for
TorchRL's own loss methods, pathrl's fast losses through ``torch.func.functional_call`` (and ``torch.vmap``
for the twin critics) and pathrl's fast losses running its networks layer by layer (the default).

    python benchmarks/update_parts.py                 # td3 and ddpg, the default config's networks and batch
    python benchmarks/update_parts.py --rounds 12 --seconds 1.0 --algos td3

Each variant's loss is built by ``pathrl.build.make_agent`` on the same env and holds the same state; the loss parts
run on one fixed batch (and clear the gradients), the sample on two buffers holding the same transitions (TorchRL's
``LazyTensorStorage`` and ``pathrl.replay.GatherTensorStorage``), the whole update (``Agent.update``: sample, loss,
backward, Adam steps, soft update; TD3's actor every ``agent.policy_delay``-th call) on the variant's buffer
(TorchRL's storage for TorchRL's loss methods). The variants take turns in each round, each for ``seconds``; the
table gives the median milliseconds a call over rounds and the ratio to TorchRL's. One torch thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from unittest import mock

import torch


def _loss_variants(cfg, env):
    from torchrl.objectives import DDPGLoss

    from pathrl.agents import FirstCriticTD3Loss
    from pathrl.build import make_agent

    torch.manual_seed(0)
    with (
        mock.patch("pathrl.agents.FastTD3Loss", FirstCriticTD3Loss),
        mock.patch("pathrl.agents.FastDDPGLoss", DDPGLoss),
    ):
        torchrl = make_agent(cfg.agent, env)
    functional = make_agent(cfg.agent, env)
    layers = make_agent(cfg.agent, env)
    for agent in (functional, layers):
        agent.loss.load_state_dict(torchrl.loss.state_dict())
    return {"TorchRL's loss methods": torchrl, "functional_call + vmap": functional, "layer by layer": layers}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--algos", nargs="+", default=["td3", "ddpg"])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=0.5, help="seconds a variant and part, each round")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from pathrl.build import make_env, make_replay_buffer, make_reward, make_scenario
    from pathrl.peers.setup import bench_cfg
    from pathrl.peers.updates import _transitions

    load0 = os.getloadavg()[0]
    for algo in args.algos:
        cfg = bench_cfg(f"pathrl-{algo}", 0, ["device=cpu"])
        scenario = make_scenario(cfg)
        env = make_env(cfg, scenario, make_reward(cfg, scenario), device=torch.device("cpu"))
        data = _transitions(cfg, env, 20_000)
        gather = make_replay_buffer(cfg, device=torch.device("cpu"))
        lazy = TensorDictReplayBuffer(
            storage=LazyTensorStorage(int(cfg.training.buffer_size)), batch_size=int(cfg.agent.batch_size)
        )
        for rb in (gather, lazy):
            rb.extend(data)
        batch = gather.sample()
        agents = _loss_variants(cfg, env)
        value_key = "loss_qvalue" if algo == "td3" else "loss_value"

        def whole(agent, batch=batch, value_key=value_key):
            losses = agent.loss(batch.clone())
            (losses[value_key] + losses["loss_actor"]).backward()
            agent.optim_actor.zero_grad(set_to_none=True)
            agent.optim_critic.zero_grad(set_to_none=True)

        def critic_only(agent, batch=batch):
            agent.loss.value_loss(batch.clone())[0].backward()
            agent.optim_critic.zero_grad(set_to_none=True)

        parts = {}
        for name, agent in agents.items():
            parts[(name, "loss forward + backward (actor step)")] = lambda a=agent: whole(a)
            if algo == "td3":
                parts[(name, "value loss forward + backward (critic-only step)")] = lambda a=agent: critic_only(a)
        parts[("TorchRL's LazyTensorStorage", "sample")] = lazy.sample
        parts[("GatherTensorStorage", "sample")] = gather.sample
        for name, agent in agents.items():  # the whole update, as pathrl.train runs it (the TorchRL variant on
            # TorchRL's storage)
            rb = lazy if name == "TorchRL's loss methods" else gather
            parts[(name, "whole update (agent.update)")] = lambda a=agent, rb=rb: a.update(rb)
        for call in parts.values():
            call()
            call()
        agents["functional_call + vmap"].loss._nets.plain = False  # its _Nets exists now: the functional path
        times = {k: [] for k in parts}
        for r in range(args.rounds):
            order = list(parts) if r % 2 == 0 else list(parts)[::-1]
            for k in order:
                n, t0 = 0, time.perf_counter()
                while (dt := time.perf_counter() - t0) < args.seconds:
                    parts[k]()
                    n += 1
                times[k].append(dt / n * 1e3)
        print(f"\n### {algo}, batch {cfg.agent.batch_size}, networks {list(cfg.agent.hidden)}, {cfg.agent.features}")
        print("| part | variant | ms a call (median) | vs TorchRL's |\n|---|---|---:|---:|")
        for (variant, part), v in sorted(times.items(), key=lambda kv: kv[0][1]):
            ref = times.get(("TorchRL's LazyTensorStorage" if part == "sample" else "TorchRL's loss methods", part))
            ratio = f"{statistics.median(a / b for a, b in zip(v, ref)):.2f}" if ref else ""
            print(f"| {part} | {variant} | {statistics.median(v):.3f} | {ratio} |")
    print(f"\n1-min load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after; torch threads 1")


if __name__ == "__main__":
    main()
