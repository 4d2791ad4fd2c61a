"""Actor and critic networks (TorchRL modules); ``pathrl.build.make_agent`` puts them in TorchRL's losses.

The networks take the *raw* observation ``(x, y, phi_prev [rad], t [steps])``
and scale it inside (SPEC section 10)::

    (x / L, y / L, cos phi, sin phi, 2 t / T - 1)

so that an exported policy needs no pre-processing. With ``agent.features=relative`` (the default) the
networks also compute, from the same raw observation, the goal's and each zone's bearing from the heading
and distance (:class:`RelativeFeatures`), and with ``agent.near_scale`` (50 in the default, TD3) their
nearness ``exp(-distance / 50)``. The actor's last layer is
``max_turn * tanh``: its output is always within the action bound.
"""

from __future__ import annotations

import math  # noqa: F401  (the doctests use it)
from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.objectives import DDPGLoss, SoftUpdate, TD3Loss

from pathrl.errors import ConfigError

__all__ = [
    "ObservationScaler",
    "PolicyNet",
    "QNet",
    "feature_kwargs",
    "make_actor",
    "make_critic",
    "FastDDPGLoss",
    "FastSoftUpdate",
    "FastTD3Loss",
    "FirstCriticTD3Loss",
    "features_of",
    "network_scales",
]


class DirectTensorDictModule(TensorDictModule):
    """A ``TensorDictModule`` that writes its tensor outputs straight into the input TensorDict.

    tensordict 0.14.3 passes every output through ``TensorDict.from_any``, which calls
    ``importlib.util.find_spec("pandas")`` on each call (~0.1 ms): five times per
    DDPG loss evaluation. Outputs here are plain tensors, so they are set directly.
    """

    def _write_to_tensordict(self, tensordict, tensors, tensordict_out=None, out_keys=None):
        if tensordict_out is None and self.inplace is True:
            for key, value in zip(out_keys if out_keys is not None else self.out_keys_source, tensors):
                if key != "_":
                    tensordict.set(key, value)
            return tensordict
        return super()._write_to_tensordict(tensordict, tensors, tensordict_out, out_keys)


class FirstCriticTD3Loss(TD3Loss):
    """TorchRL's ``TD3Loss`` whose actor loss evaluates only the first critic.

    TD3's actor loss is ``-Q1(s, pi(s))`` (Fujimoto et al. 2018, and TorchRL's: ``loss_actor`` is
    ``-(q[0])``), but ``TD3Loss.actor_loss`` computes both twins through ``torch.vmap`` over the stacked
    critic parameters and keeps the first: half of that forward, and its backward, is discarded. Here the
    first critic's (detached) parameters are put into the critic module with TensorDict's ``to_module``,
    as ``TD3Loss`` does for the actor, and only that critic runs. ``value_loss``, the target policy
    smoothing, the delayed updates and every key are TorchRL's, unchanged. The loss and the actor's
    gradient are those of ``TD3Loss`` to rounding (tests/test_td3.py); ``state_action_value_actor`` in the
    loss's output is the first critic's value, ``[B]``, instead of both twins', ``[2, B]``. The cost saved:
    docs/results.md, "TD3's update".
    """

    def actor_loss(self, tensordict) -> tuple[torch.Tensor, dict]:
        weights = self._maybe_get_priority_weight(tensordict)
        td = tensordict.select(*self.actor_network.in_keys, strict=False)
        with self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
            td = self.actor_network(td)
        td = td.select(*self.qvalue_network.in_keys, strict=False)
        with self._cached_detach_qvalue_network_params[0].to_module(self.qvalue_network, preserve_module_state=False):
            q1 = self.qvalue_network(td).get(self.tensor_keys.state_action_value).squeeze(-1)
        loss_actor = self._reduce_loss(-q1, tensordict=tensordict, weights=weights)
        self._clear_weakrefs(
            tensordict,
            "actor_network_params",
            "qvalue_network_params",
            "target_actor_network_params",
            "target_qvalue_network_params",
        )
        return loss_actor, {"state_action_value_actor": q1.detach()}


def _mlp_layers(module, kind: str) -> list | None:
    """The ``(weight, bias)`` keys, in order, of the ``nn.Linear`` layers of pathrl's network ``module`` (in the
    loss's parameters, ``("module", "mlp", i, ...)``), where ``module`` computes exactly ``max_turn *
    tanh(mlp(scaler(obs)))`` (``kind`` "policy": :class:`PolicyNet`, ``MapPolicyNet``) or ``mlp(cat(scaler(obs),
    action * inv_turn))`` ("q": :class:`QNet`, ``MapQNet``) with ``mlp`` Linear, ReLU, ..., Linear and a
    ``scaler`` without parameters; None for any other module."""
    if getattr(type(module), "plain_form", None) != kind:
        return None
    mlp, scaler = getattr(module, "mlp", None), getattr(module, "scaler", None)
    if type(mlp) is not nn.Sequential or scaler is None or any(True for _ in scaler.parameters()):
        return None
    layers = list(mlp)
    if len(layers) % 2 != 1 or any(
        type(layer) is not (nn.Linear if i % 2 == 0 else nn.ReLU) for i, layer in enumerate(layers)
    ):
        return None
    return [(("module", "mlp", str(i), "weight"), ("module", "mlp", str(i), "bias")) for i in range(0, len(layers), 2)]


def _mlp_apply(h: torch.Tensor, layers) -> torch.Tensor:
    """``nn.Sequential(Linear, ReLU, ..., Linear)`` on ``layers`` ``[(weight, bias), ...]``: ``F.linear`` for one
    network, and for ``n`` stacked ones (``weight [n, out, in]``, ``h [n, B, in]``) the batched product
    ``h @ weight^T + bias`` that ``torch.vmap`` of ``F.linear`` dispatches to."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        h = (
            torch.nn.functional.linear(h, w, b)
            if w.dim() == 2
            else torch.matmul(h, w.transpose(-1, -2)) + b.unsqueeze(-2)
        )
        if i < last:
            h = torch.relu(h)
    return h


class _Nets:
    """A fast loss's actor and critic evaluated on a parameter set of the loss, named by attribute (``name`` or
    ``(name, index)`` of stacked ones).

    pathrl's own networks (:func:`_mlp_layers`) run directly: their feature module and output scale with the
    network's own buffers (the env's constants: the same in every parameter set of the loss, which is checked
    for each set at its first use) and their layers on the named parameters, whose tensors are looked up once
    (the optimisers and the soft update change them in place; ``load_state_dict`` copies into them, and it and
    ``Module.to`` make the loss look them up again); the twin critics as one batched product on the inputs
    expanded to the twins, the operations TorchRL's ``torch.vmap`` runs. Other modules, or a parameter set
    whose buffers differ from the network's: ``torch.func.functional_call`` (and ``torch.vmap`` for stacked
    twins), the parameters' names found once (:func:`_functional`).
    """

    def __init__(self, loss, critic_network) -> None:
        self.loss = loss
        self.actor, self.critic = loss.actor_network.module, critic_network.module
        self.layer_keys = {"policy": _mlp_layers(self.actor, "policy"), "q": _mlp_layers(self.critic, "q")}
        self.plain = None not in self.layer_keys.values()
        self._layers: dict = {}  # name -> [(weight, bias), ...]
        self.shared = self.plain and _alike(self.actor.scaler, self.critic.scaler)
        self._seen: list = []  # [(observation tensor, its version, its features)], the latest two

    def _features(self, net, obs: torch.Tensor) -> torch.Tensor:
        """``net.scaler(obs)``. Where the actor's and the critic's feature modules are alike (:func:`_alike`),
        an observation tensor's features are computed once and kept while the tensor is unchanged (its version):
        DDPG's two losses read the batch's observations three times and the next ones twice."""
        if not self.shared or obs.requires_grad:
            return net.scaler(obs)
        for seen, version, feats in self._seen:
            if seen is obs and seen._version == version:
                return feats
        feats = net.scaler(obs)
        self._seen = [(obs, obs._version, feats), *self._seen[:1]]
        return feats

    def _check(self, name, kind: str) -> None:
        """Look up the layers of parameter set ``name`` once; where its buffers are not the network's own, every
        set is evaluated through ``functional_call`` from then on."""
        attr, index = (name, None) if isinstance(name, str) else name
        params = getattr(self.loss, attr)
        module = self.actor if kind == "policy" else self.critic
        layer_keys = self.layer_keys[kind]
        leaves = {k for pair in layer_keys for k in pair}
        for key in params.keys(True, True):
            if key in leaves:
                continue
            value = params.get(key)
            try:
                own = module.get_buffer(".".join(key[1:])) if key[0] == "module" else None
            except AttributeError:  # not a buffer of the network
                own = None
            if own is None or not all(torch.equal(v, own) for v in (value if value.dim() > own.dim() else [value])):
                self.plain = False
                return
        pairs = [(params.get(w), params.get(b)) for w, b in layer_keys]
        self._layers[name] = pairs if index is None else [(w[index], b[index]) for w, b in pairs]

    def ready(self, kinds: dict) -> bool:
        """Whether every named parameter set (``kind`` "policy" or "q" each) can be evaluated here (else the loss
        falls back to TorchRL's)."""
        for name, kind in kinds.items():
            if self.plain and name not in self._layers:
                self._check(name, kind)
        if self.plain:
            return True
        return all(_functional(self.loss, *_name_index(n)) is not None for n in kinds)

    def policy(self, name, obs: torch.Tensor) -> torch.Tensor:
        """The actor on parameter set ``name`` at ``obs``: ``[B, 1]``."""
        if self.plain:
            net = self.actor
            return net.max_turn * torch.tanh(_mlp_apply(self._features(net, obs), self._layers[name]))
        from torch.func import functional_call

        return functional_call(self.actor, _functional(self.loss, name), (obs,))

    def q(self, name, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """One critic (``name`` or ``(name, index)`` of the stacked twins) at ``(obs, action)``: ``[B, 1]``."""
        if self.plain:
            net = self.critic
            return _mlp_apply(torch.cat((self._features(net, obs), action * net.inv_turn), -1), self._layers[name])
        from torch.func import functional_call

        return functional_call(self.critic, _functional(self.loss, *_name_index(name)), (obs, action))

    def q_stacked(self, name, obs: torch.Tensor, action: torch.Tensor, n: int) -> torch.Tensor:
        """``[n, B]``: each of the ``n`` stacked critics of ``name`` at ``(obs, action)``, as TorchRL's vmap."""
        obs, action = obs.expand(n, *obs.shape), action.expand(n, *action.shape)
        if self.plain:
            net = self.critic
            h = torch.cat((net.scaler(obs), action * net.inv_turn), -1)
            return _mlp_apply(h, self._layers[name]).squeeze(-1)
        from torch.func import functional_call

        module = self.critic

        def one(p, o, a):
            return functional_call(module, p, (o, a))

        batched = torch.vmap(one, (0, 0, 0), randomness=self.loss.vmap_randomness)
        return batched(_functional(self.loss, name), obs, action).squeeze(-1)


def _alike(a: nn.Module, b: nn.Module) -> bool:
    """Whether two feature modules compute the same function: the same classes, settings and buffers, module by
    module (the actor's and the critic's, both built from the env)."""
    ma, mb = list(a.modules()), list(b.modules())
    if len(ma) != len(mb):
        return False
    for x, y in zip(ma, mb):
        public = [{k: v for k, v in vars(m).items() if not k.startswith("_")} for m in (x, y)]
        if type(x) is not type(y) or public[0] != public[1] or any(True for _ in x.parameters(recurse=False)):
            return False
        bx, by = dict(x.named_buffers(recurse=False)), dict(y.named_buffers(recurse=False))
        if bx.keys() != by.keys() or not all(bx[k].dtype == by[k].dtype and torch.equal(bx[k], by[k]) for k in bx):
            return False
    return True


def _detached(t: torch.Tensor) -> torch.Tensor:
    """``t.detach()``, or ``t`` itself where it needs no gradient (the same tensor object, whose features
    :class:`_Nets` keeps)."""
    return t.detach() if t.requires_grad else t


def _name_index(name) -> tuple:
    return (name, None) if isinstance(name, str) else tuple(name)


def _nets(loss, critic_network) -> _Nets:
    if loss._nets is None:
        loss._nets = _Nets(loss, critic_network)
    return loss._nets


class _FastLoss:
    """What both fast losses share: their :class:`_Nets` and the parameters' names, looked up again after
    ``load_state_dict`` and ``Module.to`` (``_apply``)."""

    _names: dict | None = None
    _nets: _Nets | None = None

    def _forget(self) -> None:
        self._names, self._nets = None, None

    def _apply(self, *args, **kwargs):
        self._forget()
        return super()._apply(*args, **kwargs)

    def load_state_dict(self, *args, **kwargs):
        self._forget()
        return super().load_state_dict(*args, **kwargs)


def _functional(loss, name: str, index: int | None = None, prefix: str = "module"):
    """``getattr(loss, name)`` (a TensorDict of a module's parameters and buffers; ``[index]`` of stacked ones) as
    ``torch.func.functional_call``'s dict, its keys found once a loss; None where they are not the module's
    (``prefix.<path>``)."""
    params = getattr(loss, name)
    if index is not None:
        params = params[index]
    if loss._names is None:
        loss._names = {}
    if name not in loss._names:
        keys = list(params.keys(True, True))
        loss._names[name] = None if any(k[0] != prefix for k in keys) else (keys, [".".join(k[1:]) for k in keys])
    if loss._names[name] is None:
        return None
    keys, names = loss._names[name]
    return {n: params.get(k) for k, n in zip(keys, names)}


def _plain_keys(loss, action_key) -> bool:
    """pathrl's networks' keys: the actor reads ``observation``, the critic ``observation`` and the action."""
    critic = loss.qvalue_network if hasattr(loss, "qvalue_network") else loss.value_network
    return (
        tuple(loss.actor_network.in_keys) == ("observation",)
        and tuple(loss.actor_network.out_keys) == (action_key,)
        and tuple(critic.in_keys) == ("observation", action_key)
    )


class FastTD3Loss(_FastLoss, FirstCriticTD3Loss):
    """:class:`FirstCriticTD3Loss` whose ``value_loss`` runs TorchRL's operations on plain tensors.

    ``TD3Loss.value_loss`` evaluates the twin critics (and their targets) with ``torch.vmap`` over a TensorDict:
    the vmap of TensorDict's ``to_module`` and of the TensorDictModule's key lookups, the batch dimension added
    to and removed from every entry, ``step_mdp`` and a shallow clone of the batch cost about as much as the
    critics' own arithmetic (``python -m pathrl.bench updates`` on a 2-core CPU). Here the networks run on the
    loss's parameters directly (:class:`_Nets`): pathrl's own networks layer by layer, the twins as one batched
    product over their stacked parameters, the kernels TorchRL's ``vmap`` dispatches to on the same expanded
    inputs, so the values and gradients are bitwise TorchRL's (tests/test_td3.py); other modules through
    ``torch.func.functional_call`` (and ``torch.vmap`` for the twins). The target is TorchRL's ``TD0Estimator``
    formula, ``r + gamma * (1 - terminated) * min(Q1', Q2')``, and the loss its ``distance_loss`` summed over the
    twins and reduced by ``_reduce_loss``. The noise is drawn at the same point of torch's random stream. Another
    value estimator, averaged rewards or ``steps_to_next_obs`` in the batch: TorchRL's own ``value_loss``.
    """

    def actor_loss(self, tensordict) -> tuple[torch.Tensor, dict]:
        """:class:`FirstCriticTD3Loss`'s on plain tensors (bitwise the same)."""
        nets = _nets(self, self.qvalue_network)
        ready = nets.ready({"actor_network_params": "policy", ("_cached_detach_qvalue_network_params", 0): "q"})
        if not ready or not _plain_keys(self, self.tensor_keys.action):
            return super().actor_loss(tensordict)
        weights = self._maybe_get_priority_weight(tensordict)
        obs = tensordict.get("observation")
        action = nets.policy("actor_network_params", obs)
        q1 = nets.q(("_cached_detach_qvalue_network_params", 0), obs, action).squeeze(-1)
        loss_actor = self._reduce_loss(-q1, tensordict=tensordict, weights=weights)
        return loss_actor, {"state_action_value_actor": q1.detach()}

    def value_loss(self, tensordict) -> tuple[torch.Tensor, dict]:
        from torchrl.objectives.utils import distance_loss
        from torchrl.objectives.value import TD0Estimator

        est = self.value_estimator
        ek, keys = est.tensor_keys, self.tensor_keys
        nets = _nets(self, self.qvalue_network)
        if (
            type(est) is not TD0Estimator
            or est.average_rewards
            or not nets.ready(
                {
                    "target_qvalue_network_params": "q",
                    "qvalue_network_params": "q",
                    "target_actor_network_params": "policy",
                }
            )
            or not _plain_keys(self, keys.action)
            or ek.steps_to_next_obs in tensordict.keys()
        ):
            return super().value_loss(tensordict)
        weights = self._maybe_get_priority_weight(tensordict)
        act = tensordict.get(keys.action)
        obs = tensordict.get("observation")
        nxt = tensordict.get("next")
        noise = (torch.randn_like(act) * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)  # TorchRL's order
        n = self.num_qvalue_nets
        with torch.no_grad():
            next_obs = nxt.get("observation")
            next_action = nets.policy("target_actor_network_params", next_obs)
            next_action = (next_action + noise).clamp(self.min_action, self.max_action)
            next_target_q1q2 = nets.q_stacked("target_qvalue_network_params", next_obs, next_action, n)
        next_target_qvalue = next_target_q1q2.min(0)[0]
        current_qvalue = nets.q_stacked("qvalue_network_params", obs, act, n)
        reward = nxt.get(ek.reward)
        gamma = est.gamma
        if gamma.device != reward.device:
            est.gamma = gamma = gamma.to(reward.device)
        done = nxt.get(ek.done)
        terminated = nxt.get(ek.terminated, default=done)
        next_value = next_target_qvalue.unsqueeze(-1)
        if not (next_value.shape == reward.shape == terminated.shape):
            return super().value_loss(tensordict)
        target_value = (reward + gamma * (~terminated).int() * next_value).squeeze(-1)  # td0_return_estimate
        td_error = (current_qvalue - target_value).pow(2)
        loss_qval = distance_loss(
            current_qvalue, target_value.expand_as(current_qvalue), loss_function=self.loss_function
        ).sum(0)
        metadata = {
            "td_error": td_error,
            "next_state_value": next_target_qvalue.detach(),
            "pred_value": current_qvalue.detach(),
            "target_value": target_value.detach(),
        }
        loss_qval = self._reduce_loss(loss_qval, tensordict=tensordict, weights=weights)
        return loss_qval, metadata


class FastDDPGLoss(_FastLoss, DDPGLoss):
    """TorchRL's ``DDPGLoss`` with its ``loss_value`` and ``loss_actor`` on plain tensors: the networks run on the
    loss's (target) parameters directly (:class:`_Nets`: pathrl's own networks layer by layer, other modules
    through ``torch.func.functional_call``) instead of TensorDict's ``to_module`` and ``step_mdp``; the target is
    its ``TD0Estimator`` formula ``r + gamma (1 - terminated) Q'(s', pi'(s'))`` (no gradient), the loss its
    ``distance_loss`` reduced by ``_reduce_loss``, the priority written into the batch as TorchRL does. The same
    operations on the same tensors: bitwise TorchRL's losses and gradients (tests/test_td3.py). Another value
    estimator, averaged rewards, ``steps_to_next_obs`` or other keys: TorchRL's own.
    """

    _PARAMS = {
        "value_network_params": "q",
        "target_value_network_params": "q",
        "target_actor_network_params": "policy",
        "actor_network_params": "policy",
        "_cached_detached_value_params": "q",
    }

    def _fast(self, tensordict) -> _Nets | None:
        from torchrl.objectives.value import TD0Estimator

        est = self.value_estimator
        nets = _nets(self, self.value_network)
        if (
            type(est) is TD0Estimator
            and not est.average_rewards
            and nets.ready(self._PARAMS)
            and _plain_keys(self, "action")
            and est.tensor_keys.steps_to_next_obs not in tensordict.keys()
        ):
            return nets
        return None

    def loss_value(self, tensordict) -> tuple[torch.Tensor, dict]:
        nets = self._fast(tensordict)
        if nets is None:
            return super().loss_value(tensordict)
        from torchrl.objectives.utils import distance_loss

        est, keys = self.value_estimator, self.tensor_keys
        ek = est.tensor_keys
        weights = self._maybe_get_priority_weight(tensordict)
        obs = _detached(tensordict.get("observation"))
        act = _detached(tensordict.get("action"))
        pred_val = nets.q("value_network_params", obs, act).squeeze(-1)
        nxt = tensordict.get("next")
        reward = nxt.get(ek.reward)
        with torch.no_grad():
            next_obs = nxt.get("observation")
            next_action = nets.policy("target_actor_network_params", next_obs)
            next_value = nets.q("target_value_network_params", next_obs, next_action)
            gamma = est.gamma
            if gamma.device != reward.device:
                est.gamma = gamma = gamma.to(reward.device)
            done = nxt.get(ek.done)
            terminated = nxt.get(ek.terminated, default=done)
            if not (next_value.shape == reward.shape == terminated.shape):
                return super().loss_value(tensordict)
            target_value = (reward + gamma * (~terminated).int() * next_value).squeeze(-1)  # td0_return_estimate
        loss_value = distance_loss(pred_val, target_value, loss_function=self.loss_function)
        td_error = (pred_val - target_value).pow(2)
        td_error = td_error.detach()
        if tensordict.device is not None:
            td_error = td_error.to(tensordict.device)
        tensordict.set(keys.priority, td_error, inplace=True)
        with torch.no_grad():
            metadata = {
                "td_error": td_error,
                "pred_value": pred_val,
                "target_value": target_value,
                "target_value_max": target_value.max(),
                "pred_value_max": pred_val.max(),
            }
        loss_value = self._reduce_loss(loss_value, tensordict=tensordict, weights=weights)
        return loss_value, metadata

    def loss_actor(self, tensordict) -> tuple[torch.Tensor, dict]:
        nets = self._fast(tensordict)
        if nets is None:
            return super().loss_actor(tensordict)
        weights = self._maybe_get_priority_weight(tensordict)
        obs = _detached(tensordict.get("observation"))
        action = nets.policy("actor_network_params", obs)
        q = nets.q("_cached_detached_value_params", obs, action)
        loss_actor = self._reduce_loss(-q.squeeze(-1), tensordict=tensordict, weights=weights)
        return loss_actor, {}


class FastSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` with the Polyak step done by one ``torch._foreach_lerp_``.

    Same targets and arithmetic as ``SoftUpdate.step`` (``target.lerp_(source, 1 - eps)``),
    one fused call instead of a TensorDict walk per parameter group.
    """

    _pairs = None

    def step(self) -> None:
        if self._pairs is None:
            src, tgt = [], []
            for key, params in self._sources.items():
                target = self._targets.get(f"target_{key}")
                for k, v in params.items(True, True):
                    src.append(v.data)
                    tgt.append(target.get(k).data)
            self._pairs = (src, tgt)
        with torch.no_grad():
            torch._foreach_lerp_(self._pairs[1], self._pairs[0], 1.0 - self.eps)


class ObservationScaler(nn.Module):
    """Raw ``[..., 4]`` observation to the ``[..., 5]`` network input.

    Args:
        length_scale: ``L``, divides positions (half the start square's width).
        max_steps: ``T``, the episode limit.
    """

    def __init__(self, length_scale: float, max_steps: int) -> None:
        super().__init__()
        self.register_buffer("inv_length", torch.tensor(1.0 / float(length_scale)))
        self.register_buffer("time_scale", torch.tensor(2.0 / float(max_steps)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        xy = obs[..., 0:2] * self.inv_length
        phi = obs[..., 2:3]
        t = obs[..., 3:4] * self.time_scale - 1.0
        return torch.cat((xy, torch.cos(phi), torch.sin(phi), t), -1)


class RelativeFeatures(nn.Module):
    """Raw ``[..., 4]`` observation to :class:`ObservationScaler`'s 5 inputs and, for the goal and each
    zone, where it lies as seen from the vehicle: the cosine and sine of its bearing relative to the
    heading and its distance (to a zone's edge), over ``L``; ``[..., 5 + 3 (1 + Z)]``.

    With ``h = (cos phi, sin phi)`` and ``u`` the unit vector to the point: ``cos = h . u``,
    ``sin = h x u`` (positive: to the left). Computed from the raw observation with products and one
    square root per point (no ``atan2``), so the exported policy takes the same ``[N, 4]`` input.

    With ``near_scale = s > 0`` (``agent.near_scale``) each point adds a fourth input, ``exp(-e / s)`` of its
    distance ``e`` (to a zone's edge, to the goal): 1 at the edge, falling off within a few ``s``. The linear
    ``e / L`` changes by 0.02 over ten units, this by ~0.2 near the edge: a policy that follows a zone's edge
    (as the shortest paths do) or enters the goal disc sees where it is at the scale it must steer at.
    ``[..., 5 + 4 (1 + Z)]``; the buffer ``near_scale`` is in the state dict only then (older runs have none).

    Args:
        length_scale: ``L``. max_steps: ``T``.
        goal: ``[x, y]``. zones: ``[[cx, cy, r], ...]``. near_scale: ``s`` (0: no such input).
    """

    def __init__(
        self, length_scale: float, max_steps: int, goal: Sequence[float], zones, near_scale: float = 0.0
    ) -> None:
        super().__init__()
        self.base = ObservationScaler(length_scale, max_steps)
        pts = [[float(goal[0]), float(goal[1]), 0.0]] + [[float(a) for a in z] for z in zones]
        self.register_buffer("points", torch.tensor(pts, dtype=torch.float32))  # [1 + Z, 3]: x, y, radius
        self.register_buffer("inv_length", torch.tensor(1.0 / float(length_scale)))
        self.near = float(near_scale) > 0
        if self.near:
            self.register_buffer("near_scale", torch.tensor(float(near_scale)))

    @property
    def n_out(self) -> int:
        return 5 + (4 if self.near else 3) * int(self.points.shape[0])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        base = self.base(obs)
        c, s = base[..., 2:3], base[..., 3:4]
        dx = self.points[:, 0] - obs[..., 0:1]  # [..., 1 + Z]
        dy = self.points[:, 1] - obs[..., 1:2]
        dist = torch.sqrt(dx * dx + dy * dy + 1e-6)
        cos_rel = (c * dx + s * dy) / dist
        sin_rel = (c * dy - s * dx) / dist
        gap = dist - self.points[:, 2]
        edge = gap * self.inv_length
        if self.near:
            return torch.cat((base, cos_rel, sin_rel, edge, torch.exp(-gap / self.near_scale)), -1)
        return torch.cat((base, cos_rel, sin_rel, edge), -1)


def features_of(agent_cfg) -> str:
    """``agent.features`` of a config; a run saved by a pathrl without the key was ``absolute``."""
    return agent_cfg.get("features", "absolute")


def feature_kwargs(agent_cfg) -> dict:
    """``features`` and ``near_scale`` of a config, for :func:`make_actor` / :func:`make_critic`; a run saved
    by a pathrl without ``agent.near_scale`` had none (0)."""
    return {"features": features_of(agent_cfg), "near_scale": float(agent_cfg.get("near_scale", 0) or 0)}


def make_features(
    length_scale: float, max_steps: int, features: str = "absolute", goal=None, zones=(), near_scale: float = 0.0
):
    """``agent.features``: ``absolute`` (:class:`ObservationScaler`, 5 inputs) or ``relative``
    (:class:`RelativeFeatures`: also the goal's and each zone's bearing and distance, and with
    ``near_scale`` (``agent.near_scale``) the nearness to each)."""
    if features == "absolute":  # near_scale applies to the relative inputs only
        return ObservationScaler(length_scale, max_steps), 5
    if features == "relative":
        if goal is None:
            raise ConfigError("agent.features=relative needs the scenario's goal and zones")
        f = RelativeFeatures(length_scale, max_steps, goal, zones, near_scale)
        return f, f.n_out
    raise ConfigError(f"agent.features must be absolute or relative, got {features!r}")


def _mlp(n_in: int, hidden: Sequence[int], n_out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(n_in, h), nn.ReLU()]
        n_in = h
    layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


class PolicyNet(nn.Module):
    """Deterministic actor: raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad.

    ``features``, ``goal``, ``zones``: the network's inputs (:func:`make_features`; ``agent.features``).

    Examples:
        The output is ``max_turn * tanh(mlp(features))``: with the last layer's weights zero and its bias
        ``atanh(0.5)``, every observation gets half the bound, 7.5 degrees; a bias of 100 saturates at 15:

        >>> net = PolicyNet(length_scale=500, max_steps=300, max_turn=math.radians(15), hidden=(8,))
        >>> obs = torch.tensor([[400., 400., 0., 0.], [-300., 100., 2., 17.]])
        >>> with torch.no_grad():
        ...     _ = net.mlp[-1].weight.zero_(), net.mlp[-1].bias.fill_(math.atanh(0.5))
        >>> a = net(obs)
        >>> a.shape, [round(math.degrees(v), 4) for v in a.flatten().tolist()]
        (torch.Size([2, 1]), [7.5, 7.5])
        >>> with torch.no_grad():
        ...     _ = net.mlp[-1].bias.fill_(100.0)
        >>> [round(math.degrees(v), 4) for v in net(obs).flatten().tolist()]
        [15.0, 15.0]
    """

    plain_form = "policy"  # the fast losses evaluate it layer by layer (pathrl.agents._mlp_layers)

    def __init__(
        self,
        length_scale: float,
        max_steps: int,
        max_turn: float,
        hidden: Sequence[int] = (128, 128),
        features: str = "absolute",
        goal=None,
        zones=(),
        near_scale: float = 0.0,
    ) -> None:
        super().__init__()
        self.scaler, n_in = make_features(length_scale, max_steps, features, goal, zones, near_scale)
        self.mlp = _mlp(n_in, hidden, 1)
        self.register_buffer("max_turn", torch.tensor(float(max_turn)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.max_turn * torch.tanh(self.mlp(self.scaler(obs)))


class QNet(nn.Module):
    """Critic: ``Q(observation, action)``, raw observation and action in rad."""

    plain_form = "q"  # the fast losses evaluate it layer by layer (pathrl.agents._mlp_layers)

    def __init__(
        self,
        length_scale: float,
        max_steps: int,
        max_turn: float,
        hidden: Sequence[int] = (128, 128),
        features: str = "absolute",
        goal=None,
        zones=(),
        near_scale: float = 0.0,
    ) -> None:
        super().__init__()
        self.scaler, n_in = make_features(length_scale, max_steps, features, goal, zones, near_scale)
        self.mlp = _mlp(n_in + 1, hidden, 1)
        self.register_buffer("inv_turn", torch.tensor(1.0 / float(max_turn)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat((self.scaler(obs), action * self.inv_turn), -1))


def network_scales(env) -> tuple[float, int, float]:
    """``(L, T, max_turn)`` that pathrl's networks scale by: half the start square's width, the
    episode limit, the action bound (rad). Other libraries' networks (pathrl.sb3_wrapper) use them too."""
    (x0, x1), (y0, y1) = env.scenario.start_region
    return max(x1 - x0, y1 - y0) / 2.0, env.max_steps, env.max_turn


def landmarks(env) -> dict:
    """The goal and the zones ``[[cx, cy, r], ...]`` of the env's scenario (``agent.features=relative``)."""
    sc = env.scenario
    zones = [[float(cx), float(cy), float(r)] for (cx, cy), r in zip(sc.centers.tolist(), sc.radii.tolist())]
    return {"goal": [float(v) for v in sc.goal_tensor.reshape(-1).tolist()], "zones": zones}


def make_actor(
    env, hidden: Sequence[int] = (128, 128), features: str = "absolute", near_scale: float = 0.0
) -> TensorDictModule:
    """The actor as a TensorDictModule reading ``observation`` and writing ``action`` (inputs:
    :func:`make_features`; :func:`feature_kwargs` gives a config's)."""
    length, steps, turn = network_scales(env)
    net = PolicyNet(length, steps, turn, hidden, features, near_scale=near_scale, **landmarks(env))
    return DirectTensorDictModule(net, in_keys=["observation"], out_keys=["action"])


def make_critic(
    env, hidden: Sequence[int] = (128, 128), features: str = "absolute", near_scale: float = 0.0
) -> TensorDictModule:
    """The critic reading ``observation``, ``action`` and writing ``state_action_value``."""
    length, steps, turn = network_scales(env)
    net = QNet(length, steps, turn, hidden, features, near_scale=near_scale, **landmarks(env))
    return DirectTensorDictModule(net, in_keys=["observation", "action"], out_keys=["state_action_value"])
