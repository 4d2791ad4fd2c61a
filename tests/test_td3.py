"""agent=td3: TorchRL's TD3Loss beside DDPG — smoke run, target updates, delayed actor steps."""

from __future__ import annotations

import copy
import json
import math
import warnings

import pytest
import torch

from pathrl.errors import ConfigError

from conftest import smoke_cfg


def td3_parts(policy_delay: int = 2):
    from pathrl.build import TRANSITION_KEYS, make_agent, make_env, make_replay_buffer, make_reward, make_scenario

    cfg = smoke_cfg("agent=td3", "agent.hidden=[16]", "agent.tau=0.1", f"agent.policy_delay={policy_delay}")
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), seed=0)
    torch.manual_seed(0)
    agent = make_agent(cfg.agent, env)
    buffer = make_replay_buffer(cfg)
    buffer.extend(env.rollout(20, break_when_any_done=False).reshape(-1).select(*TRANSITION_KEYS))
    return agent.loss, lambda: agent.update(buffer)


def snapshot(params) -> dict:
    return {k: v.detach().clone() for k, v in params.items(True, True) if v.requires_grad or v.dtype.is_floating_point}


def changed(before: dict, params) -> bool:
    return any(not torch.equal(before[k], params.get(k)) for k in before)


def test_td3_smoke_run_writes_every_artifact(td3_run):
    run, area = td3_run
    for name in (
        "feasible_set.json",
        "policy.pt2",
        "checkpoints/last.pt",
        "checkpoints/best_at_0.001min.pt",
        "checkpoints/best_at_100min.pt",
    ):
        assert (run / name).exists(), name
    for metric in ("eval/coverage", "loss/value", "loss/actor", "time/updates_per_s"):
        assert (run / "metrics" / "scalars" / f"{metric}.csv").is_file(), metric
    fs = json.loads((run / "feasible_set.json").read_text())
    # the share of the grid's starts reached, times the free start area (the 1000 x 1000 square less the zone)
    free = 1000.0**2 - math.pi * 240.0**2
    assert area == pytest.approx(fs["outcomes"].count("success") / len(fs["outcomes"]) * free)
    state = torch.load(run / "checkpoints" / "last.pt", weights_only=False)
    assert state["config"]["agent"]["name"] == "td3"
    # the loop's rule: updates_per_batch updates after each batch once the frames pass the random ones and the
    # buffer holds a minibatch (the config's numbers; a count the loop keeps on its own)
    t, c = state["config"]["training"], state["counters"]
    fpb, batches = t["frames_per_batch"], c["frames"] // t["frames_per_batch"]
    assert c["frames"] == batches * fpb
    due = [
        k * fpb > t["init_random_frames"] and k * fpb >= state["config"]["agent"]["batch_size"]
        for k in range(1, batches + 1)
    ]
    assert c["updates"] == t["updates_per_batch"] * sum(due) >= t["updates_per_batch"], (c, t)
    # the twin critics: stacked parameters with a leading dim of 2
    assert state["loss"]["qvalue_network_params.module.mlp.0.weight"].shape[0] == 2
    late = torch.load(run / "checkpoints" / "best_at_100min.pt", weights_only=False)
    assert late["best"]["coverage"] == state["best"]["coverage"]
    early = torch.load(run / "checkpoints" / "best_at_0.001min.pt", weights_only=False)
    assert early["counters"]["frames"] <= late["counters"]["frames"]


def test_fast_soft_update_moves_td3_targets_like_torchrl_soft_update():
    from torchrl.objectives import SoftUpdate

    from pathrl.agents import FastSoftUpdate

    loss, _ = td3_parts()
    ref = copy.deepcopy(loss)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast, slow = FastSoftUpdate(loss, tau=0.1), SoftUpdate(ref, tau=0.1)
    with torch.no_grad():  # move the sources away from the targets, identically in both copies
        for lm in (loss, ref):
            g = torch.Generator().manual_seed(1)
            for name in ("actor_network_params", "qvalue_network_params"):
                for v in getattr(lm, name).values(True, True):
                    if v.requires_grad:
                        v.add_(torch.randn(v.shape, generator=g))
    before = {n: snapshot(getattr(loss, n)) for n in ("target_actor_network_params", "target_qvalue_network_params")}
    for _ in range(3):
        fast.step()
        slow.step()
    for name in before:
        mine, theirs = getattr(loss, name), getattr(ref, name)
        assert changed(before[name], mine), name  # the targets moved ...
        for k, v in mine.items(True, True):  # ... exactly as TorchRL's SoftUpdate moves them
            assert torch.allclose(v, theirs.get(k), atol=1e-6), (name, k)


def test_td3_update_delays_the_actor_and_the_targets():
    loss, update = td3_parts(policy_delay=2)
    w = loss.qvalue_network_params["module", "mlp", "0", "weight"]
    assert not torch.equal(w[0], w[1])  # two independently initialised critics
    names = (
        "actor_network_params",
        "qvalue_network_params",
        "target_actor_network_params",
        "target_qvalue_network_params",
    )
    moved = []
    for _ in range(4):
        before = {n: snapshot(getattr(loss, n)) for n in names}
        losses = update()
        assert torch.isfinite(losses["loss_actor"]) and torch.isfinite(losses["loss_value"])
        moved.append({n: changed(before[n], getattr(loss, n)) for n in names})
    # calls 1 and 3 step the actor and soft-update both targets; calls 2 and 4 step the critics only
    for i, m in enumerate(moved):
        actor_step = i % 2 == 0
        assert m["qvalue_network_params"], i
        assert m["actor_network_params"] == actor_step, i
        assert m["target_actor_network_params"] == actor_step, i
        assert m["target_qvalue_network_params"] == actor_step, i


@pytest.mark.parametrize("bad", [0, -1, 1.5, "'2'"])
def test_a_bad_policy_delay_is_a_config_error(bad):
    from pathrl.build import make_agent, make_env, make_reward, make_scenario

    cfg = smoke_cfg("agent=td3", f"agent.policy_delay={bad}")
    scenario = make_scenario(cfg)
    with pytest.raises(ConfigError, match="agent.policy_delay"):
        make_agent(cfg.agent, make_env(cfg, scenario, make_reward(cfg, scenario)))


def test_first_critic_actor_loss_is_torchrl_td3_actor_loss():
    # pathrl's TD3 actor loss runs only the first critic (pathrl.agents.FirstCriticTD3Loss); TorchRL's runs both
    # through vmap and keeps the first. Same batch, same parameters: the same loss and actor gradient, and the
    # loss is -mean Q1(s, pi(s)) computed here with plain module calls on the first critic's parameters.
    import math

    from torchrl.objectives import TD3Loss

    from pathrl.agents import FirstCriticTD3Loss, make_actor, make_critic
    from pathrl.build import make_env, make_reward, make_scenario

    cfg = smoke_cfg("agent=td3", "agent.hidden=[16]")
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), seed=0)
    torch.manual_seed(0)
    data = env.rollout(8, break_when_any_done=False).reshape(-1)
    actor, critic = make_actor(env, [16]), make_critic(env, [16])
    spec = env.action_spec[(0,) * (len(env.action_spec.shape) - 1)]
    kw = dict(action_spec=spec, num_qvalue_nets=2, policy_noise=math.radians(3), noise_clip=math.radians(7.5))
    theirs, ours = TD3Loss(actor, critic, **kw), FirstCriticTD3Loss(actor, critic, **kw)
    with torch.no_grad():  # make the twins differ a lot, so that keeping the wrong one would show
        theirs.qvalue_network_params.apply_(lambda p: p.copy_(torch.randn_like(p)))
    ours.load_state_dict(theirs.state_dict())

    def grads(loss):
        value, meta = loss.actor_loss(data.clone())
        params = [p for p in loss.actor_network_params.flatten_keys().values() if p.requires_grad]
        return value, meta, torch.autograd.grad(value, params)

    (l_t, m_t, g_t), (l_o, m_o, g_o) = grads(theirs), grads(ours)
    torch.testing.assert_close(l_o, l_t, rtol=1e-6, atol=1e-7)
    for a, b in zip(g_o, g_t):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
    torch.testing.assert_close(m_o["state_action_value_actor"], m_t["state_action_value_actor"][0])
    assert not torch.allclose(m_t["state_action_value_actor"][0], m_t["state_action_value_actor"][1])
    # independently: the first critic's own parameters in a copy of the critic module, no loss module
    q1_net, pi_net = copy.deepcopy(critic.module), copy.deepcopy(actor.module)
    q1_net.load_state_dict(
        {k.replace("module.", "", 1): v[0] for k, v in theirs.qvalue_network_params.flatten_keys(".").items()}
    )
    pi_net.load_state_dict(
        {k.replace("module.", "", 1): v for k, v in theirs.actor_network_params.flatten_keys(".").items()}
    )
    obs = data["observation"]
    expected = -q1_net(obs, pi_net(obs)).mean()
    torch.testing.assert_close(l_o, expected, rtol=1e-5, atol=1e-6)


def test_fast_value_loss_is_torchrl_td3_value_loss_bitwise():
    # pathrl.agents.FastTD3Loss runs TD3Loss.value_loss's operations on plain tensors: the same loss, metadata and
    # gradients bit for bit, with the same noise from torch's generator; terminal transitions (no bootstrap) and
    # twins made to differ are in the batch. Checked independently: the target is r + gamma (1 - terminated) min Q'.
    import math

    from torchrl.objectives import TD3Loss, ValueEstimators

    from pathrl.agents import FastTD3Loss, make_actor, make_critic
    from pathrl.build import make_env, make_reward, make_scenario

    cfg = smoke_cfg("agent=td3", "agent.hidden=[16]")
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), seed=0)
    torch.manual_seed(0)
    data = env.rollout(40, break_when_any_done=False).reshape(-1)
    terminated = data["next", "terminated"].squeeze(-1)
    assert terminated.any() and not terminated.all()
    actor, critic = make_actor(env, [16]), make_critic(env, [16])
    spec = env.action_spec[(0,) * (len(env.action_spec.shape) - 1)]
    kw = dict(action_spec=spec, num_qvalue_nets=2, policy_noise=math.radians(3), noise_clip=math.radians(7.5))
    theirs, ours = TD3Loss(actor, critic, **kw), FastTD3Loss(actor, critic, **kw)
    for loss in (theirs, ours):
        loss.make_value_estimator(ValueEstimators.TD0, gamma=0.9)
    with torch.no_grad():
        theirs.qvalue_network_params.apply_(lambda p: p.copy_(torch.randn_like(p)))
        theirs.target_qvalue_network_params.apply_(lambda p: p.copy_(torch.randn_like(p)))
        theirs.target_actor_network_params.apply_(lambda p: p.copy_(torch.randn_like(p)))
    ours.load_state_dict(theirs.state_dict())

    def run(loss):
        torch.manual_seed(7)
        value, meta = loss.value_loss(data.clone())
        params = [p for p in loss.qvalue_network_params.flatten_keys().values() if p.requires_grad]
        return value, meta, torch.autograd.grad(value, params), torch.rand(1)

    from unittest import mock

    l_t, m_t, g_t, r_t = run(theirs)
    with mock.patch.object(TD3Loss, "value_loss", side_effect=AssertionError("TorchRL's value_loss ran")):
        l_o, m_o, g_o, r_o = run(ours)  # its own path, not the fallback
    assert torch.equal(l_o, l_t) and torch.equal(r_o, r_t)  # the same random stream after it
    assert set(m_o) == set(m_t) and all(torch.equal(m_o[k], m_t[k]) for k in m_t)
    assert all(torch.equal(a, b) for a, b in zip(g_o, g_t))
    q = m_t["next_state_value"]  # min over the target twins
    expected = data["next", "reward"].squeeze(-1) + 0.9 * (~terminated).float() * q
    torch.testing.assert_close(m_o["target_value"], expected, rtol=1e-6, atol=1e-5)
    assert not torch.equal(m_o["pred_value"][0], m_o["pred_value"][1])


def _fast_loss_batch():
    from pathrl.build import make_env, make_reward, make_scenario

    cfg = smoke_cfg("agent.hidden=[16]")
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), seed=0)
    torch.manual_seed(0)
    data = env.rollout(40, break_when_any_done=False).reshape(-1)
    assert data["next", "terminated"].any() and not data["next", "terminated"].all()
    return env, data


def test_fast_td3_actor_loss_and_fast_ddpg_losses_are_torchrl_bitwise():
    # FastTD3Loss.actor_loss (FirstCriticTD3Loss's, functional_call for to_module) and FastDDPGLoss's two losses: the
    # same losses, metadata, priorities and gradients bit for bit as TorchRL's DDPGLoss (and FirstCriticTD3Loss),
    # through their own paths (TorchRL's methods patched to fail)
    import math
    from unittest import mock

    from torchrl.objectives import DDPGLoss, ValueEstimators

    from pathrl.agents import FastDDPGLoss, FastTD3Loss, FirstCriticTD3Loss, make_actor, make_critic

    env, data = _fast_loss_batch()
    actor, critic = make_actor(env, [16]), make_critic(env, [16])
    spec = env.action_spec[(0,) * (len(env.action_spec.shape) - 1)]
    kw = dict(action_spec=spec, num_qvalue_nets=2, policy_noise=math.radians(3), noise_clip=math.radians(7.5))
    pairs = [
        (FirstCriticTD3Loss(actor, critic, **kw), FastTD3Loss(actor, critic, **kw), ["actor_loss"], FirstCriticTD3Loss),
        (
            DDPGLoss(actor, critic, delay_actor=True, delay_value=True),
            FastDDPGLoss(actor, critic, delay_actor=True, delay_value=True),
            ["loss_value", "loss_actor"],
            DDPGLoss,
        ),
    ]
    for theirs, ours, methods, base in pairs:
        for loss in (theirs, ours):
            loss.make_value_estimator(ValueEstimators.TD0, gamma=0.9)
        with torch.no_grad():  # targets unlike the online networks, so that mixing them up would show
            state = theirs.state_dict()  # tensors sharing the loss's storage
            targets = [k for k in state if "target" in k and state[k].is_floating_point()]
            assert targets
            for key in targets:
                state[key].copy_(torch.randn_like(state[key]))
        ours.load_state_dict(theirs.state_dict())
        for method in methods:

            def run(loss, method=method):
                batch = data.clone()
                value, meta = getattr(loss, method)(batch)
                ps = [p for p in loss.parameters() if p.requires_grad]
                grads = torch.autograd.grad(value, ps, allow_unused=True)
                return value, meta, grads, batch.get("td_error", None)

            l_t, m_t, g_t, p_t = run(theirs)
            with mock.patch.object(base, method, side_effect=AssertionError(f"TorchRL's {method} ran")):
                l_o, m_o, g_o, p_o = run(ours)
            assert torch.equal(l_o, l_t), (type(ours).__name__, method)
            assert set(m_o) == set(m_t) and all(torch.equal(m_o[k], m_t[k]) for k in m_t)
            assert len(g_o) == len(g_t) and any(g is not None for g in g_o)
            assert all((a is None and b is None) or torch.equal(a, b) for a, b in zip(g_o, g_t))
            assert (p_o is None and p_t is None) or torch.equal(p_o, p_t)
