"""What TorchRL's ``TD3Loss`` costs per call, and what ``pathrl.agents.FirstCriticTD3Loss`` saves.

    python benchmarks/td3_update_cost.py [--threads 1] [--seconds 4] [--rounds 5] [--batch 256]

In one process, on the same networks (2 x 128) and a buffer of real transitions, interleaved in rounds so
that machine load hits every variant alike, each timed for ``--seconds / --rounds`` per round:

* ``actor_loss``: forward and backward of the actor's loss, TorchRL's ``TD3Loss.actor_loss`` (both twin
  critics through ``torch.vmap``, the first kept) against ``FirstCriticTD3Loss.actor_loss`` (the first
  critic only);
* ``value_loss``: forward and backward of ``TD3Loss.value_loss`` (the twin critics and their targets;
  the same code in both classes);
* ``update``: pathrl's whole TD3 update (``pathrl.build.make_agent``: sample, loss, one backward, the Adam
  steps, the soft update; the actor and the targets every ``policy_delay`` = 2nd call), with either loss,
  and pathrl's DDPG update beside them.

Prints milliseconds per call (median over rounds) and updates per second.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch


def _timed(fn, seconds: float) -> float:
    """Milliseconds per call of ``fn`` over about ``seconds`` (after two warm-up calls)."""
    fn()
    fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return 1000.0 * dt / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=4.0, help="per variant, split over the rounds")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--batch", type=int, default=256)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    from omegaconf import OmegaConf
    from torchrl.objectives import TD3Loss

    import pathrl.agents
    from pathrl.build import TRANSITION_KEYS, make_agent, make_replay_buffer
    from pathrl.config import load_group
    from pathrl.env import make_env

    env = make_env("single", "apf_delta", num_envs=64, seed=0)
    data = env.rollout(160, break_when_any_done=False).reshape(-1)  # 10,240 real transitions

    def config(name: str):
        cfg = OmegaConf.create({"agent": load_group("agent", name), "training": load_group("training", "default")})
        cfg.agent.batch_size = args.batch
        return cfg

    def agent_and_buffer(name: str, loss_class=None):
        cfg = config(name)
        if loss_class is None:
            agent = make_agent(cfg.agent, env)
        else:  # the same make_agent with TorchRL's own TD3Loss in place of pathrl's subclass
            keep = pathrl.agents.FirstCriticTD3Loss
            pathrl.agents.FirstCriticTD3Loss = loss_class
            try:
                agent = make_agent(cfg.agent, env)
            finally:
                pathrl.agents.FirstCriticTD3Loss = keep
        buffer = make_replay_buffer(cfg)
        buffer.extend(data.select(*TRANSITION_KEYS))
        return agent, buffer

    torchrl_td3, buf_a = agent_and_buffer("td3", TD3Loss)
    first_td3, buf_b = agent_and_buffer("td3")
    first_td3.loss.load_state_dict(torchrl_td3.loss.state_dict())
    ddpg, buf_c = agent_and_buffer("ddpg")
    assert type(torchrl_td3.loss) is TD3Loss and type(first_td3.loss) is pathrl.agents.FirstCriticTD3Loss
    sample = buf_a.sample()

    def actor_call(loss):
        def call():
            loss.actor_loss(sample)[0].backward()
            loss.zero_grad(set_to_none=True)

        return call

    def value_call(loss):
        def call():
            loss.value_loss(sample)[0].backward()
            loss.zero_grad(set_to_none=True)

        return call

    variants = {
        "actor_loss, TorchRL TD3Loss (both critics, vmap)": actor_call(torchrl_td3.loss),
        "actor_loss, FirstCriticTD3Loss (first critic)": actor_call(first_td3.loss),
        "value_loss, TD3Loss (twin critics and targets)": value_call(torchrl_td3.loss),
        "update, TD3 with TorchRL TD3Loss": lambda: torchrl_td3.update(buf_a),
        "update, TD3 with FirstCriticTD3Loss": lambda: first_td3.update(buf_b),
        "update, DDPG (DDPGLoss)": lambda: ddpg.update(buf_c),
    }
    per_round = args.seconds / args.rounds
    ms = {k: [] for k in variants}
    for _ in range(args.rounds):
        for name, fn in variants.items():
            ms[name].append(_timed(fn, per_round))
    print(f"threads {args.threads}, batch {args.batch}, {args.rounds} rounds of {per_round:.2f} s per variant")
    print(f"{'variant':56s} {'ms/call':>8s} {'calls/s':>8s}  (rounds: min-max ms)")
    for name, v in ms.items():
        m = statistics.median(v)
        print(f"{name:56s} {m:8.3f} {1000 / m:8.0f}  ({min(v):.3f}-{max(v):.3f})")
    a, b = (statistics.median(ms[k]) for k in list(ms)[:2])
    u, w = (statistics.median(ms[k]) for k in list(ms)[3:5])
    print(f"actor loss: FirstCriticTD3Loss / TD3Loss = {b / a:.2f}")
    print(f"TD3 update: {w / u:.2f} of the time ({1000 / u:.0f} -> {1000 / w:.0f} updates/s)")


if __name__ == "__main__":
    main()
