"""pathrl's fast losses (pathrl.agents.FastTD3Loss, FastDDPGLoss) against TorchRL's own loss methods, bit for bit,
on the networks and batch sizes that pathrl trains: the one-zone default (TD3, relative inputs with nearness),
DDPG on absolute inputs and the any-map policy's networks. Their own path runs pathrl's networks layer by layer
(the twin critics as one batched product); TorchRL's runs them through TensorDict's ``to_module`` and ``vmap``."""

from __future__ import annotations

from unittest import mock

import pytest
import torch

from pathrl.config import compose

CASES = {
    "td3 default": [],
    "ddpg absolute": ["agent=ddpg", "agent.features=absolute"],
    "any_map": ["experiment=any_map", "any_map.maps=12", "env.num_envs=64"],
}


def _agents(overrides):
    """``(cfg, ours, theirs, batch)``: the agent ``make_agent`` builds and the same agent with TorchRL's own loss
    classes (``FirstCriticTD3Loss``: TorchRL's ``value_loss``; ``DDPGLoss``) holding the same state, targets made
    unlike the online networks, and one batch of ``agent.batch_size`` transitions flown by the env, every 7th made
    terminal."""
    from torchrl.objectives import DDPGLoss

    from pathrl.agents import FirstCriticTD3Loss
    from pathrl.build import make_agent, make_env, make_reward, make_scenario

    cfg = compose(["device=cpu", *overrides])
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), device=torch.device("cpu"))
    torch.manual_seed(0)
    ours = make_agent(cfg.agent, env).loss
    with (
        mock.patch("pathrl.agents.FastTD3Loss", FirstCriticTD3Loss),
        mock.patch("pathrl.agents.FastDDPGLoss", DDPGLoss),
    ):
        theirs = make_agent(cfg.agent, env).loss
    assert type(theirs) in (FirstCriticTD3Loss, DDPGLoss) and type(ours) is not type(theirs)
    with torch.no_grad():  # the layers of the targets unlike the online networks' (buffers are the env's constants)
        state = theirs.state_dict()
        layers = [k for k in state if "target" in k and ".mlp." in k]
        assert layers
        for key in layers:
            state[key].copy_(torch.randn_like(state[key]))
    ours.load_state_dict(theirs.state_dict())
    steps = -(-int(cfg.agent.batch_size) // int(env.batch_size[0])) + 30
    data = env.rollout(steps, break_when_any_done=False).reshape(-1)
    batch = data[torch.randperm(data.shape[0])[: int(cfg.agent.batch_size)]].clone()
    for key in ("terminated", "done"):  # terminal transitions (no bootstrap) among them
        batch["next", key][::7] = True
    return cfg, ours, theirs, batch


def _methods(loss):
    from torchrl.objectives import DDPGLoss

    return ("loss_value", "loss_actor") if isinstance(loss, DDPGLoss) else ("value_loss", "actor_loss")


def _run(loss, method, batch):
    batch = batch.clone()
    torch.manual_seed(7)
    value, meta = getattr(loss, method)(batch)
    ps = [p for p in loss.parameters() if p.requires_grad]
    grads = torch.autograd.grad(value, ps, allow_unused=True)
    return value, meta, grads, batch.get("td_error", None), torch.rand(1)


def _assert_same(a, b):
    l_o, m_o, g_o, p_o, r_o = a
    l_t, m_t, g_t, p_t, r_t = b
    assert torch.equal(l_o, l_t)
    assert torch.equal(r_o, r_t)  # the same random stream after it (TD3's target noise)
    assert set(m_o) == set(m_t) and all(torch.equal(m_o[k], m_t[k]) for k in m_t)
    assert len(g_o) == len(g_t) and sum(g is not None for g in g_o) >= 2
    assert all((x is None and y is None) or torch.equal(x, y) for x, y in zip(g_o, g_t))
    assert (p_o is None and p_t is None) or torch.equal(p_o, p_t)


@pytest.mark.parametrize("case", list(CASES))
def test_fast_losses_are_torchrl_losses_bitwise_on_the_trained_networks(case):
    cfg, ours, theirs, batch = _agents(CASES[case])
    for method in _methods(ours):
        reference = _run(theirs, method, batch)
        base = type(theirs)
        with (
            mock.patch.object(base, method, side_effect=AssertionError(f"TorchRL's {method} ran")),
            mock.patch("torch.func.functional_call", side_effect=AssertionError("functional_call ran")),
        ):
            mine = _run(ours, method, batch)  # pathrl's networks layer by layer
        assert ours._nets.plain is True
        _assert_same(mine, reference)


def test_a_parameter_set_whose_buffers_differ_is_run_through_functional_call_bitwise():
    # a buffer of the target critics changed (the networks' own stay the env's): the layer-by-layer path would use
    # the network's own value, so the loss evaluates every set through functional_call, still bitwise TorchRL's;
    # a load_state_dict of the original state makes it look again, and the layer-by-layer path is back
    cfg, ours, theirs, batch = _agents(CASES["td3 default"])
    clean = {k: v.clone() for k, v in theirs.state_dict().items()}
    key = next(k for k in clean if k.startswith("target_qvalue") and k.endswith("inv_turn"))
    with torch.no_grad():
        theirs.state_dict()[key].mul_(1.5)
    ours.load_state_dict(theirs.state_dict())
    for method in _methods(ours):
        reference = _run(theirs, method, batch)
        with mock.patch.object(type(theirs), method, side_effect=AssertionError("TorchRL's ran")):
            mine = _run(ours, method, batch)
        _assert_same(mine, reference)
    assert ours._nets.plain is False
    theirs.load_state_dict(clean)
    ours.load_state_dict(clean)
    _assert_same(_run(ours, "value_loss", batch), _run(theirs, "value_loss", batch))
    assert ours._nets.plain is True


def test_the_fast_loss_sees_parameters_moved_by_module_to():
    # Module.to (here a dtype round trip, which replaces every tensor) makes the loss look its parameters up again:
    # an update after it still changes what the loss computes
    cfg, ours, theirs, batch = _agents(CASES["ddpg absolute"])
    before = _run(ours, "loss_value", batch)[0]
    ours.double().float()
    with torch.no_grad():
        for p in ours.value_network_params.values(True, True):
            if p.requires_grad:
                p.add_(0.01)
    theirs.load_state_dict(ours.state_dict())
    after = _run(ours, "loss_value", batch)
    assert not torch.equal(after[0], before)
    _assert_same(after, _run(theirs, "loss_value", batch))


@pytest.mark.parametrize("case", list(CASES))
def test_a_whole_loss_forward_computes_each_observations_features_once_and_is_torchrl_bitwise(case):
    # the loss's forward on one batch (DDPG: loss_value then loss_actor; TD3: both twins' value loss and the actor
    # loss): DDPG's networks read the observations three times and the next ones twice, all from one feature
    # computation each; the losses and every parameter's gradient are TorchRL's to the bit
    cfg, ours, theirs, batch = _agents(CASES[case])
    scaler = type(ours.actor_network.module.scaler)
    calls = []
    original = scaler.forward

    def counted(self, obs):
        calls.append(tuple(obs.shape))
        return original(self, obs)

    def run(loss):
        b = batch.clone()
        torch.manual_seed(7)
        out = loss(b)
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        ps = [p for p in loss.parameters() if p.requires_grad]
        return out, torch.autograd.grad(total, ps, allow_unused=True)

    out_t, g_t = run(theirs)
    with mock.patch.object(scaler, "forward", counted):
        out_o, g_o = run(ours)
    assert ours._nets.shared is True
    keys = [k for k in out_t.keys() if k.startswith("loss_")]
    assert keys and all(torch.equal(out_o[k], out_t[k]) for k in keys)
    assert all((x is None and y is None) or torch.equal(x, y) for x, y in zip(g_o, g_t))
    b, d = int(cfg.agent.batch_size), int(batch["observation"].shape[-1])
    if cfg.agent.name == "ddpg":  # the observations, the next observations
        assert calls == [(b, d), (b, d)]
    else:  # the target actor's next observations, both twins' inputs expanded as TorchRL's vmap has them, and the
        # observations the actor and its critic share
        assert sorted(calls) == [(2, b, d), (2, b, d), (b, d), (b, d)]
