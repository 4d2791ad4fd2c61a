"""Updates per second: pathrl's DDPG and TD3 updates (TorchRL's losses) beside Stable-Baselines3's, in one process.

    python -m pathrl.bench updates                              # td3 and ddpg, 6 rounds of 1 s a method
    python -m pathrl.bench updates algos=td3 seconds=12 rounds=12 agent.batch_size=512
    python -m pathrl.bench updates torchrl_losses=true             # TorchRL's own loss methods beside pathrl's

The four updaters are built from one composed config (:func:`pathrl.peers.benchmark.bench_cfg`, overrides apply to
all): the same networks (``agent.hidden``, ``agent.features``), batch, learning rates, ``tau``, ``gamma`` and, for
TD3, policy delay and target smoothing. Both replay buffers hold the same transitions (``fill`` of them, flown by
the env with uniform random turns). One call is what a training loop runs after a collector batch:
``training.updates_per_batch`` gradient steps (pathrl: ``Agent.update`` that many times, as ``pathrl.train`` does,
and the loss read once; SB3: ``model.train(gradient_steps, batch_size)``, what ``learn`` calls). With
``torchrl_losses=true`` pathrl's update with TorchRL's own loss methods runs beside them (what
:class:`~pathrl.agents.FastTD3Loss` and :class:`~pathrl.agents.FastDDPGLoss` save). The methods take turns in each
round (machine load hits all alike), each for ``seconds / rounds``; the table gives the median updates per second
over rounds and, per algorithm, the median of the rounds' paired ratios pathrl / SB3 and the two-sided Wilcoxon
signed-rank test of the paired rounds. The training runs' own
``updates_per_s`` (``python -m pathrl.bench peers``) divide by the whole training time (collection and evaluations
too); this measures the updates alone.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import torch

__all__ = ["build_updaters", "measure_updates", "updates_table"]


def _transitions(cfg, env, n: int):
    """``n`` transitions flown by ``env`` with uniform random turns (TorchRL's random policy), flat."""
    from pathrl.build import TRANSITION_KEYS

    rows = int(env.batch_size[0])
    steps = max(1, -(-n // rows))
    td = env.rollout(steps, break_when_any_done=False)  # [rows, steps], auto-reset inside
    return td.reshape(-1)[:n].select(*TRANSITION_KEYS)


def _pathrl_updater(cfg, env, data, torchrl_losses: bool = False):
    from pathrl.build import make_agent, make_replay_buffer

    if torchrl_losses:  # make_agent with TorchRL's own loss classes where pathrl's Fast* ones go
        from unittest import mock

        from torchrl.objectives import DDPGLoss

        from pathrl.agents import FirstCriticTD3Loss

        with (
            mock.patch("pathrl.agents.FastTD3Loss", FirstCriticTD3Loss),
            mock.patch("pathrl.agents.FastDDPGLoss", DDPGLoss),
        ):
            agent = make_agent(cfg.agent, env)
    else:
        agent = make_agent(cfg.agent, env)
    buffer = make_replay_buffer(cfg, device=torch.device("cpu"))
    buffer.extend(data)
    k = int(cfg.training.updates_per_batch)

    def call() -> int:
        for _ in range(k):
            losses = agent.update(buffer)
        losses["loss_value"].item()  # what the loop reads once a batch
        return k

    return call


def _sb3_updater(cfg, env, data, algo: str):
    from stable_baselines3 import DDPG, TD3
    from stable_baselines3.common.logger import configure

    from pathrl.agents import feature_kwargs
    from pathrl.peers.sb3_env import PathPlanningVecEnv, sb3_policy_kwargs
    from pathrl.peers.setup import two_learning_rates

    a, t = cfg.agent, cfg.training
    max_turn_deg = float(cfg.env.max_turn_deg)
    common = dict(
        learning_rate=float(a.actor_lr),
        buffer_size=int(t.buffer_size),
        batch_size=int(a.batch_size),
        tau=float(a.tau),
        gamma=float(a.gamma),
        policy_kwargs=sb3_policy_kwargs(env, list(a.hidden), **feature_kwargs(a)),
        seed=int(cfg.seed),
        device="cpu",
    )
    base = TD3 if algo == "td3" else DDPG
    extra = {}
    if algo == "td3":
        extra = dict(
            policy_delay=int(a.policy_delay),
            target_policy_noise=float(a.policy_noise_deg) / max_turn_deg,
            target_noise_clip=float(a.noise_clip_deg) / max_turn_deg,
        )
    model = two_learning_rates(base, float(a.actor_lr), float(a.critic_lr))(
        "MlpPolicy", PathPlanningVecEnv(env), **common, **extra
    )
    model.set_logger(configure(None, []))
    rb = model.replay_buffer
    n_envs = rb.n_envs
    n = (len(data) // n_envs) * n_envs
    rows = n // n_envs

    def put(name, value):
        arr = getattr(rb, name)
        arr[:rows] = value[:n].reshape(rows, n_envs, *arr.shape[2:]).astype(arr.dtype)

    max_turn = float(env.max_turn)
    put("observations", data["observation"].numpy())
    put("next_observations", data["next", "observation"].numpy())
    put("actions", (data["action"] / max_turn).numpy())  # SB3's actions are in [-1, 1]
    put("rewards", data["next", "reward"].numpy().reshape(-1))
    put("dones", data["next", "terminated"].numpy().reshape(-1).astype(np.float32))  # truncations bootstrap
    put("timeouts", np.zeros(n, np.float32))
    rb.pos, rb.full = rows, False
    k = int(t.updates_per_batch)

    def call() -> int:
        model.train(gradient_steps=k, batch_size=int(a.batch_size))
        return k

    return call


def build_updaters(
    algos=("td3", "ddpg"), overrides=(), fill: int = 20_000, seed: int = 0, torchrl_losses: bool = False
) -> dict:
    """``{"pathrl-td3": call, "sb3-td3": call, ...}``: each ``call()`` runs one batch's updates, returns how many.
    ``torchrl_losses``: also ``"pathrl-td3 (TorchRL's loss methods)"``, pathrl's update with TorchRL's own
    ``TD3Loss.value_loss`` (and ``FirstCriticTD3Loss.actor_loss``) or ``DDPGLoss``'s, for comparison."""
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.peers.setup import bench_cfg

    out = {}
    for algo in algos:
        cfg = bench_cfg(f"pathrl-{algo}", seed, [*overrides, "device=cpu"])
        torch.set_num_threads(int(cfg.threads))
        torch.manual_seed(int(cfg.seed))
        scenario = make_scenario(cfg)
        env = make_env(cfg, scenario, make_reward(cfg, scenario), device=torch.device("cpu"))
        data = _transitions(cfg, env, fill)
        out[f"pathrl-{algo}"] = _pathrl_updater(cfg, env, data)
        if torchrl_losses:
            out[f"pathrl-{algo} (TorchRL's loss methods)"] = _pathrl_updater(cfg, env, data, torchrl_losses=True)
        out[f"sb3-{algo}"] = _sb3_updater(cfg, env, data, algo)
    return out


def measure_updates(updaters: dict, seconds: float = 6.0, rounds: int = 6) -> dict[str, list[float]]:
    """Updates per second of each updater, one value a round; the updaters take turns in each round."""
    for call in updaters.values():  # warm-up: the first calls build TorchRL's lazy state, SB3's too
        call()
        call()
    per = seconds / rounds
    rates: dict[str, list[float]] = {m: [] for m in updaters}
    for r in range(rounds):
        order = list(updaters) if r % 2 == 0 else list(updaters)[::-1]
        for m in order:
            n, t0 = 0, time.perf_counter()
            while (dt := time.perf_counter() - t0) < per:
                n += updaters[m]()
            rates[m].append(n / dt)
    return rates


def updates_table(rates: dict[str, list[float]]) -> str:
    """The markdown table: median updates/s per method, and per algorithm the median paired ratio pathrl / SB3 with
    the two-sided Wilcoxon signed-rank test of the rounds' paired rates (a p below 0.05: the rates differ)."""
    from scipy.stats import wilcoxon

    lines = [
        "| method | updates/s (median) | range | pathrl / SB3 (median of rounds) | Wilcoxon p (rounds) |",
        "|---|---:|---:|---:|---:|",
    ]
    for m, v in rates.items():
        ratio = p = ""
        algo = m.split("-", 1)[1].split(" ")[0]
        if m.startswith("pathrl") and f"sb3-{algo}" in rates:
            other = rates[f"sb3-{algo}"]
            ratio = f"{statistics.median(a / b for a, b in zip(v, other)):.3f}"
            if len(v) >= 6:  # fewer pairs cannot reach 0.05
                p = f"{wilcoxon(v, other[: len(v)], alternative='two-sided').pvalue:.2g}"
        lines.append(f"| {m} | {statistics.median(v):.1f} | {min(v):.1f}-{max(v):.1f} | {ratio} | {p} |")
    return "\n".join(lines)
