"""DDPG updates per second: pathrl's TorchRL pipeline beside a plain-PyTorch update.

    python benchmarks/update_throughput.py [--threads 1] [--seconds 10] [--batch 256]

Both update the same networks (pathrl.agents PolicyNet/QNet, 2x128) on the same
batch size, interleaved in one process so that machine load hits both alike:

* ``plain``: sample indices from a tensor buffer, TD(0) target with target nets,
  MSE critic loss, actor loss -Q(s, pi(s)), one backward, two Adam steps,
  Polyak update with ``torch._foreach_lerp_``;
* ``torchrl``: what ``pathrl.train`` runs: ``TensorDictReplayBuffer.sample()``,
  ``DDPGLoss``, one backward, two Adam steps, ``SoftUpdate.step()``
  (``pathrl.build.make_agent``'s update — the same function the training loop calls).
"""

from __future__ import annotations

import argparse
import copy
import math
import time

import torch
import torch.nn.functional as F


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=10.0, help="per method, split over rounds")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    from omegaconf import OmegaConf

    from pathrl.agents import PolicyNet, QNet
    from pathrl.build import TRANSITION_KEYS, make_agent, make_replay_buffer
    from pathrl.config import load_group
    from pathrl.env import make_env

    env = make_env("single", "apf_delta", num_envs=64, seed=0)
    cfg = OmegaConf.create({"agent": load_group("agent", "ddpg"), "training": load_group("training", "default")})
    cfg.agent.batch_size = args.batch

    # a buffer of real transitions
    data = env.rollout(160, break_when_any_done=False).reshape(-1)  # 10240 frames

    # --- torchrl pipeline
    agent = make_agent(cfg.agent, env)
    buffer = make_replay_buffer(cfg)
    buffer.extend(data.select(*TRANSITION_KEYS))

    def update():
        return agent.update(buffer)

    # --- plain pytorch, same networks
    L, T, M = 500.0, env.max_steps, env.max_turn
    pi, q = PolicyNet(L, T, M), QNet(L, T, M)
    pi_t, q_t = copy.deepcopy(pi), copy.deepcopy(q)
    opa = torch.optim.Adam(pi.parameters(), lr=1e-3, fused=True)
    opc = torch.optim.Adam(q.parameters(), lr=1e-3, fused=True)
    obs, act = data["observation"], data["action"]
    nobs, rew = data["next", "observation"], data["next", "reward"]
    term = data["next", "terminated"].float()
    src = list(pi.parameters()) + list(q.parameters())
    dst = list(pi_t.parameters()) + list(q_t.parameters())

    def plain_update():
        idx = torch.randint(0, obs.shape[0], (args.batch,))
        o, a, no, r, d = obs[idx], act[idx], nobs[idx], rew[idx], term[idx]
        with torch.no_grad():
            target = r + 0.99 * (1 - d) * q_t(no, pi_t(no))
        lv = F.mse_loss(q(o, a), target)
        for p in q.parameters():
            p.requires_grad_(False)
        la = -q(o, pi(o)).mean()
        for p in q.parameters():
            p.requires_grad_(True)
        (lv + la).backward()
        opc.step()
        opa.step()
        opc.zero_grad(set_to_none=True)
        opa.zero_grad(set_to_none=True)
        with torch.no_grad():
            torch._foreach_lerp_(dst, src, 0.005)

    methods = {"plain": plain_update, "torchrl": update}
    for f in methods.values():  # warm-up
        for _ in range(20):
            f()
    counts = {k: 0 for k in methods}
    times = {k: 0.0 for k in methods}
    per = args.seconds / args.rounds
    for _ in range(args.rounds):
        for k, f in methods.items():
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < per:
                f()
                counts[k] += 1
            times[k] += time.perf_counter() - t0
    rate = {k: counts[k] / times[k] for k in methods}
    print(f"threads={args.threads} batch={args.batch} torch={torch.__version__}")
    print("| update | updates/s | ms/update | vs plain |")
    print("|---|---|---|---|")
    for k in methods:
        print(f"| {k} | {rate[k]:.0f} | {1000 / rate[k]:.2f} | {rate[k] / rate['plain']:.2f} |")
    _ = math


if __name__ == "__main__":
    main()
