"""The peer benchmark: SB3 sees pathrl's world step by step, and the benchmark's table."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3")
pytest.importorskip("gymnasium")

from pathrl.env import make_env  # noqa: E402
from pathrl.peers.sb3_env import PathPlanningVecEnv, sb3_policy_kwargs  # noqa: E402
from pathrl.rewards import Outcome  # noqa: E402

N, T, MAX_STEPS = 8, 90, 30


def test_the_wrapper_gives_sb3_pathrls_observations_rewards_and_outcomes():
    """Same seed, same actions: SB3's view equals pathrl's env (its own auto-reset) at every step."""
    ref = make_env("single", "apf_delta", num_envs=N, max_steps=MAX_STEPS, seed=3)
    venv = PathPlanningVecEnv(make_env("single", "apf_delta", num_envs=N, max_steps=MAX_STEPS, seed=99))
    venv.seed(3)  # what SB3 does with the model's seed: reseeds the env at the next reset
    g = torch.Generator().manual_seed(0)
    actions = (torch.rand(T, N, 1, generator=g) * 2 - 1) * ref.max_turn
    it = iter(actions)
    roll = ref.rollout(T, policy=lambda td: td.set("action", next(it)), break_when_any_done=False)

    obs = venv.reset()
    assert obs.dtype == np.float32 and obs.shape == (N, 4)
    np.testing.assert_array_equal(obs, roll[:, 0]["observation"].numpy())
    seen = set()
    for k in range(T):
        obs, reward, done, infos = venv.step(actions[k].numpy())
        nxt = roll[:, k]["next"]
        np.testing.assert_array_equal(reward, nxt["reward"].reshape(-1).numpy())
        np.testing.assert_array_equal(done, nxt["done"].reshape(-1).numpy())
        for i in range(N):
            if not done[i]:
                assert infos[i] == {}
                continue
            info = infos[i]
            outcome = Outcome.name(int(nxt["outcome"][i]))
            seen.add(outcome)
            assert info["outcome"] == outcome
            assert info["is_success"] == (outcome == "success")
            # a timeout is a truncation: SB3 bootstraps through it, as pathrl's critic does
            assert info["TimeLimit.truncated"] == bool(nxt["truncated"][i]) == (outcome == "timeout")
            np.testing.assert_array_equal(info["terminal_observation"], nxt["observation"][i].numpy())
        if k + 1 < T:  # after a done, the row holds the next episode's first observation
            np.testing.assert_array_equal(obs, roll[:, k + 1]["observation"].numpy())
    assert "timeout" in seen and len(seen) >= 2, seen  # the rollout crossed episode ends of several kinds


def test_sb3_networks_see_pathrls_inputs_and_bound():
    """pathrl's actor weights in SB3's actor give pathrl's actions (scaled observation, tanh, bound)."""
    from stable_baselines3 import TD3

    from pathrl.agents import PolicyNet

    env = make_env("single", "apf_delta", num_envs=4, seed=0)
    venv = PathPlanningVecEnv(env)
    assert venv.action_space.high[0] == pytest.approx(env.max_turn)
    model = TD3("MlpPolicy", venv, policy_kwargs=sb3_policy_kwargs(env, [16, 16]), device="cpu", seed=0)
    net = PolicyNet(500.0, env.max_steps, env.max_turn, hidden=(16, 16))
    linears = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for mine, theirs in zip([m for m in net.mlp if isinstance(m, torch.nn.Linear)], linears, strict=True):
            theirs.weight.copy_(mine.weight)
            theirs.bias.copy_(mine.bias)
    obs = np.array(
        [[400.0, 400.0, 0.3, 0.0], [-300.0, 100.0, -2.0, 17.0], [0.0, -450.0, 3.1, 299.0], [-600.0, 20.0, 1.0, 150.0]],
        dtype=np.float32,
    )
    sb3_action, _ = model.predict(obs, deterministic=True)
    with torch.no_grad():
        ours = net(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(sb3_action, ours, atol=1e-6)
    assert np.abs(sb3_action).max() <= env.max_turn + 1e-6


def test_a_quick_sb3_run_is_evaluated_on_pathrls_grid(tmp_path):
    from pathrl.peers.benchmark import bench_cfg, run_method

    res = run_method("sb3-ddpg", 0, tmp_path, [0.01, 0.02], grid=7, quick=True)
    assert [c["minutes"] for c in res["checkpoints"]] == [0.01, 0.02]
    # the coverage counts the 7 x 7 grid's starts (steps of 1000/6) outside the zone (radius 240 at the
    # origin): 49 less the 3 x 3 block around it (its corners 235.7 from the centre), a whole number of 40
    free = 40
    for c in res["checkpoints"]:
        reached = c["coverage"] / 100.0 * free
        assert abs(reached - round(reached)) < 1e-6, (c["coverage"], free)
    # SB3's rule on pathrl's batches (train_freq = frames_per_batch / num_envs steps): updates_per_batch gradient
    # steps after each batch that ends past the random frames; the callback stops the run at the first step of
    # the next batch (one step of every env)
    cfg = bench_cfg("sb3-ddpg", 0, quick=True)
    t, n = cfg.training, cfg.env.num_envs
    batches = res["frames"] // t.frames_per_batch
    assert res["frames"] == batches * t.frames_per_batch + n, (res["frames"], t.frames_per_batch, n)
    due = sum(k * t.frames_per_batch > t.init_random_frames for k in range(1, batches + 1))
    assert res["updates"] == t.updates_per_batch * due >= t.updates_per_batch, (res["updates"], batches)
    assert res["updates_per_s"] == pytest.approx(res["updates"] / res["elapsed_s"])
    assert res["frames_per_s"] == pytest.approx(res["frames"] / res["elapsed_s"])
    assert (tmp_path / "sb3-ddpg_s0" / "result.json").is_file()


@pytest.mark.parametrize("algo", ["TD3", "DDPG"])
def test_sb3_takes_pathrls_two_learning_rates(algo):
    """agent.actor_lr for SB3's actor, agent.critic_lr for its critic (the default's differ): Adam's first
    step moves each weight by its learning rate (m / sqrt(v) = sign of the gradient)."""
    import stable_baselines3

    from pathrl.peers.benchmark import two_learning_rates

    actor_lr, critic_lr = 1e-3, 3e-3
    venv = PathPlanningVecEnv(make_env("single", "apf_delta", num_envs=4, max_steps=MAX_STEPS, seed=0))
    extra = {"policy_delay": 1} if algo == "TD3" else {}
    model = two_learning_rates(getattr(stable_baselines3, algo), actor_lr, critic_lr)(
        "MlpPolicy",
        venv,
        learning_rate=actor_lr,
        learning_starts=10**6,
        batch_size=8,
        policy_kwargs=sb3_policy_kwargs(venv.env, [16, 16]),
        device="cpu",
        seed=0,
        **extra,
    )
    model.learn(total_timesteps=64)  # fills the buffer; no update before learning_starts
    before = {
        name: [p.detach().clone() for p in net.parameters()]
        for name, net in (("actor", model.actor), ("critic", model.critic))
    }
    model.train(gradient_steps=1, batch_size=8)
    for name, net, lr in (("actor", model.actor, actor_lr), ("critic", model.critic, critic_lr)):
        steps = torch.cat([(p.detach() - b).abs().reshape(-1) for p, b in zip(net.parameters(), before[name])])
        moved = steps[steps > 0]
        assert moved.numel() > steps.numel() // 2, name  # (ReLU units inactive on the batch: no gradient)
        assert torch.median(moved).item() == pytest.approx(lr, rel=1e-3), name


def test_the_table_reports_time_to_coverage_and_medians():
    from pathrl.peers.benchmark import markdown_table, summarize

    def result(seed, covs):
        cps = [
            {"minutes": m, "coverage": c, "policy_frames": f}
            for m, c, f in zip((0.5, 1.0, 1.5, 3.0), covs, (20480, 40960, 53248, 98304))
        ]
        return {"method": "sb3-td3", "seed": seed, "checkpoints": cps, "updates_per_s": 200.0, "frames_per_s": 3200.0}

    results = [result(0, [50, 96, 99.5, 100]), result(1, [97, 99, 100, 100]), result(2, [10, 20, 30, 40])]
    rows = summarize(results, [1.0, 3.0])
    assert [r["seed"] for r in rows] == ["0", "1", "2", "median"]
    assert (rows[0]["t95"], rows[0]["t99"]) == (1.0, 1.5)
    assert (rows[1]["t95"], rows[1]["t99"]) == (0.5, 1.0)
    assert rows[2]["t99"] is None and rows[2]["f99"] is None  # never reached
    assert (rows[0]["f99"], rows[1]["f99"]) == (53248, 40960)  # the 99 % policy's frames, not the checkpoint's
    med = rows[3]
    assert med[1.0] == 96 and med[3.0] == 100 and med["t99"] == 1.5 and med["t95"] == 1.0 and med["f99"] == 53248
    table = markdown_table(rows, [1.0, 3.0], 3.0)
    assert "| sb3-td3 | 2 | 20.0 | 40.0 | > 3 | > 3 | — | 200 | 3200 |" in table
    assert "| sb3-td3 | 0 | 96.0 | 100.0 | 1 | 1.5 | 53 | 200 | 3200 |" in table
    assert math.isclose(med["updates_per_s"], 200.0)


def test_the_updates_benchmark_fills_both_buffers_alike_and_counts_each_gradient_step():
    # python -m pathrl.bench updates: SB3's replay buffer holds the transitions pathrl's holds (SB3's actions in
    # [-1, 1], terminations as dones), each call is training.updates_per_batch gradient steps of both libraries
    from pathrl.peers import updates

    overrides = ["debug=smoke", "agent.hidden=[16]", "training.updates_per_batch=3"]
    calls = updates.build_updaters(("td3",), overrides, fill=400, torchrl_losses=True)
    assert list(calls) == ["pathrl-td3", "pathrl-td3 (TorchRL's loss methods)", "sb3-td3"]
    plain = calls.pop("pathrl-td3 (TorchRL's loss methods)")
    assert plain() == 3

    def loss_of(call):
        return next(c.cell_contents for c in call.__closure__ if hasattr(c.cell_contents, "loss")).loss

    assert (type(loss_of(plain)).__name__, type(loss_of(calls["pathrl-td3"])).__name__) == (
        "FirstCriticTD3Loss",
        "FastTD3Loss",
    )
    assert calls["pathrl-td3"]() == 3 and calls["sb3-td3"]() == 3
    sb3 = calls["sb3-td3"].__closure__  # the model is in the closure: its counter moved by 3 per call
    model = next(c.cell_contents for c in sb3 if hasattr(c.cell_contents, "_n_updates"))
    assert model._n_updates == 3
    rb = model.replay_buffer
    rows = rb.pos
    assert rows * rb.n_envs <= 400 and rows > 0
    assert np.abs(rb.actions[:rows]).max() <= 1.0 + 1e-6
    rates = updates.measure_updates(calls, seconds=0.2, rounds=2)
    assert {m: len(v) for m, v in rates.items()} == {"pathrl-td3": 2, "sb3-td3": 2}
    table = updates.updates_table(rates)
    assert table.count("\n| ") == 2 and "| pathrl-td3 |" in table


def test_updates_table_pairs_the_rounds_and_tests_them():
    # 6 rounds, pathrl faster in every one: the median of the paired ratios and the exact two-sided Wilcoxon
    # signed-rank p of 6 pairs all of one sign, 2 / 2**6 = 0.03125; 5 rounds cannot reach 0.05 (no p printed)
    from pathrl.peers import updates

    rates = {"pathrl-td3": [110, 120, 130, 105, 90, 150], "sb3-td3": [100, 100, 100, 100, 80, 100]}
    rows = {r.split("|")[1].strip(): r.split("|") for r in updates.updates_table(rates).splitlines()[2:]}
    # ratios 1.1, 1.2, 1.3, 1.05, 1.125, 1.5: median (1.125 + 1.2) / 2
    assert rows["pathrl-td3"][4].strip() == "1.163" and rows["pathrl-td3"][5].strip() == "0.031"
    assert rows["sb3-td3"][4].strip() == "" and rows["sb3-td3"][2].strip() == "100.0"
    five = {m: v[:5] for m, v in rates.items()}
    assert updates.updates_table(five).splitlines()[2].split("|")[5].strip() == ""
