"""Agent-steps per second of the batched env, beside the same step as raw tensor arithmetic.

Run from the repository root::

    .venv/bin/python benchmarks/env_throughput.py              # N = 1, 64, 1024, 16384, 1 thread
    .venv/bin/python benchmarks/env_throughput.py --threads 2 --sizes 16384

Columns: million agent-steps per second; each cell is the best of ``--repeats`` timed runs of
about ``--seconds`` each.

Timings are wall-clock; on a shared machine the best of several short runs is the one least
disturbed by other processes (the load average is printed with the table).

* ``raw``: one step of the dynamics, the segment tests (zones, goal, world box), the outcome codes
  and the apf_delta reward, written below as plain PyTorch arithmetic on plain tensors: no
  TorchRL, no TensorDict, no pathrl: a plain eager-PyTorch write-up of the same work (it also keeps
  the potential of the current position), against which the other columns show what the env's
  structure and TorchRL cost.
* ``env._step``: pathrl's own step (the same work, plus building the output TensorDict).
* ``env.step``: the public TorchRL call (adds TorchRL's bookkeeping: the ``"next"`` entry, done
  completion, shape checks).
* ``step_and_maybe_reset``: the call a collector makes each step; it also resets the agents that
  finished (a partial reset), which with the fixed action below happens on most steps at large N.
* ``rollout``: ``env.rollout(T, policy, break_when_any_done=False)`` with a fixed-action policy,
  including TorchRL's stacking of the ``[N, T]`` result.

The fixed action is a constant left turn of 2 degrees a step. Collision tests are on (the
scenario's zones are tested every step), rewards are ``apf_delta``, the scenario is ``single``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import torch
from tensordict.nn import TensorDictModule

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pathrl.env import make_env  # noqa: E402

ACTION = math.radians(2.0)


# ---------------------------------------------------------------- the raw step
class RawStep:
    """The env's step for ``n`` agents as raw tensor arithmetic (apf_delta, any zones).

    State: 1-D tensors ``x, y, phi, t`` and ``v`` (the potential at the current position).
    """

    def __init__(self, env):
        sc, rw = env.scenario, env.reward_fn
        self.step_len, self.max_turn, self.max_steps = env.step_length, env.max_turn, env.max_steps
        self.world = sc.world
        self.goal = sc.goal
        self.goal_r2 = sc.goal_radius**2
        self.zones = [(cx, cy, r * r) for cx, cy, r in sc.zones]
        s1 = torch.linalg.inv(torch.tensor(rw.S1, dtype=torch.float64))
        s2 = torch.linalg.inv(torch.tensor(rw.S2, dtype=torch.float64))
        # -0.5 (P - mu)^T S^-1 (P - mu) = kxx dx^2 + kxy dx dy + kyy dy^2
        self.k1 = (-0.5 * s1[0, 0].item(), -s1[0, 1].item(), -0.5 * s1[1, 1].item())
        self.k2 = (-0.5 * s2[0, 0].item(), -s2[0, 1].item(), -0.5 * s2[1, 1].item())
        self.w1, self.w2 = rw.w1, rw.w2
        self.k_energy = -rw.w3 * (180.0 / math.pi) ** 2
        self.step_penalty = rw.step_penalty
        self.terminal = torch.tensor(
            [0.0, rw.goal_bonus, -rw.collision_penalty, -rw.out_of_bounds_penalty, -rw.timeout_penalty]
        )  # by outcome code
        self.scale = rw.scale

    def potential(self, x, y):
        def gauss(mx, my, k):
            dx, dy = x - mx, y - my
            return torch.exp(k[0] * dx * dx + k[1] * dx * dy + k[2] * dy * dy)

        v = self.w1 * gauss(*self.goal, self.k1)
        for cx, cy, _ in self.zones:
            v = v - self.w2 * gauss(cx, cy, self.k2)
        return v

    def near2(self, x1, y1, dx, dy, cx, cy):
        """Squared distance from each segment (x1 - dx, y1 - dy) -> (x1, y1) to (cx, cy)."""
        ex, ey = x1 - cx, y1 - cy
        s = ((ex * dx + ey * dy) / (self.step_len * self.step_len)).clamp(0.0, 1.0)
        fx, fy = ex - s * dx, ey - s * dy
        return fx * fx + fy * fy

    def reset(self, x, y, phi):
        self.x, self.y, self.phi = x.clone(), y.clone(), phi.clone()
        self.t = torch.zeros_like(x)
        self.v = self.potential(self.x, self.y)

    def step(self, action):
        a = action.clamp(-self.max_turn, self.max_turn)
        phi = self.phi + a
        phi = torch.where(phi > math.pi, phi - 2 * math.pi, phi)
        phi = torch.where(phi <= -math.pi, phi + 2 * math.pi, phi)
        dx, dy = self.step_len * torch.cos(phi), self.step_len * torch.sin(phi)
        x1, y1, t = self.x + dx, self.y + dy, self.t + 1
        (wx0, wx1), (wy0, wy1) = self.world
        oob = (x1 < wx0) | (x1 > wx1) | (y1 < wy0) | (y1 > wy1)
        success = self.near2(x1, y1, dx, dy, *self.goal) <= self.goal_r2
        hit = torch.zeros_like(oob)
        for cx, cy, r2 in self.zones:
            hit = hit | (self.near2(x1, y1, dx, dy, cx, cy) < r2)
        timeout = t >= self.max_steps
        outcome = torch.zeros(x1.shape, dtype=torch.int64)
        outcome[timeout], outcome[oob], outcome[success], outcome[hit] = 4, 3, 1, 2
        terminated = hit | success | oob
        truncated = timeout & ~terminated
        v1 = self.potential(x1, y1)
        reward = v1 - self.v + self.k_energy * a * a - self.step_penalty * (~success) + self.terminal[outcome]
        reward = reward * self.scale
        obs = torch.stack((x1, y1, phi, t), -1)
        self.x, self.y, self.phi, self.t, self.v = x1, y1, phi, t, v1
        return obs, reward, outcome, terminated, truncated


# ---------------------------------------------------------------- timing
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
clock = time.perf_counter


def rate(fn, n_agents, seconds, repeats, steps_per_call=1):
    """Best agent-steps/s over ``repeats`` runs of ``fn`` lasting about ``seconds`` each."""
    fn()
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-6)
    calls = max(3, int(seconds / once))
    best = 0.0
    for _ in range(repeats):
        t0 = clock()
        for _ in range(calls):
            fn()
        elapsed = max(clock() - t0, 1e-9)
        best = max(best, calls * n_agents * steps_per_call / elapsed)
    return best


def bench(n, args):
    env = make_env(args.scenario, args.reward, num_envs=n, seed=0)
    action = torch.full((n, 1), ACTION)

    # the raw step, from the env's own starts; check once that it agrees with env.step
    td = env.reset()
    obs0 = td["observation"]
    raw = RawStep(env)
    raw.reset(obs0[:, 0], obs0[:, 1], obs0[:, 2])
    raw_obs, raw_reward, raw_outcome, _, _ = raw.step(action[:, 0])
    td["action"] = action
    nxt = env.step(td)["next"]
    assert torch.allclose(raw_obs, nxt["observation"], atol=1e-3), "raw step and env.step disagree (observation)"
    assert torch.equal(raw_outcome, nxt["outcome"]), "raw step and env.step disagree (outcome)"
    assert torch.allclose(raw_reward, nxt["reward"][:, 0], rtol=1e-4, atol=1e-2), (
        "raw step and env.step disagree (reward)"
    )

    out = {}
    raw.reset(obs0[:, 0], obs0[:, 1], obs0[:, 2])
    a1 = action[:, 0].clone()
    out["raw"] = rate(lambda: raw.step(a1), n, args.seconds, args.repeats)

    td = env.reset()
    td["action"] = action
    out["env._step"] = rate(lambda: env._step(td), n, args.seconds, args.repeats)

    def public_step():
        td.pop("next", None)  # as after step_mdp: a "next" already there would be merged into the new one
        env.step(td)

    out["env.step"] = rate(public_step, n, args.seconds, args.repeats)

    state = {"td": env.reset()}

    def collector_step():
        td_ = state["td"]
        td_["action"] = action
        _, state["td"] = env.step_and_maybe_reset(td_)

    out["step_and_maybe_reset"] = rate(collector_step, n, args.seconds, args.repeats)

    policy = TensorDictModule(lambda obs: action, in_keys=["observation"], out_keys=["action"])
    env.reset()
    out["rollout"] = rate(
        lambda: env.rollout(args.rollout_steps, policy, break_when_any_done=False),
        n,
        args.seconds,
        args.repeats,
        steps_per_call=args.rollout_steps,
    )
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 16384])
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads (default 1)")
    p.add_argument("--seconds", type=float, default=0.3, help="length of one timed run")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per cell; the best is kept")
    p.add_argument("--rollout-steps", type=int, default=50)
    p.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="wall: elapsed time (default); cpu: this process's CPU time, which leaves out the time "
        "other processes held the cores (an estimate for an idle machine)",
    )
    p.add_argument("--scenario", default="single")
    p.add_argument("--reward", default="apf_delta")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    global clock
    clock = CLOCKS[args.clock]

    print(f"# env throughput: scenario={args.scenario} reward={args.reward}, collision tests on")
    print(
        f"# torch {torch.__version__}, threads {torch.get_num_threads()}, "
        f"{platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    print(
        f"# million agent-steps/s ({args.clock} clock), best of {args.repeats} runs of ~{args.seconds:g} s; "
        f"rollout T={args.rollout_steps}"
    )
    cols = ["raw", "env._step", "env.step", "step_and_maybe_reset", "rollout"]
    print("| N | " + " | ".join(cols) + " | env.step / raw | env.step, us a call |")
    print("|---:|" + "---:|" * (len(cols) + 2))
    for n in args.sizes:
        r = bench(n, args)
        cells = " | ".join(f"{r[c] / 1e6:.3g}" for c in cols)
        print(f"| {n} | {cells} | {r['env.step'] / r['raw']:.0%} | {n / r['env.step'] * 1e6:.0f} |", flush=True)


if __name__ == "__main__":
    main()
