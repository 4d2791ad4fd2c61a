"""The ``device`` key: where the env, networks, replay buffer, collector and evaluation envs live.

These run on the CPU (the machine has no accelerator): ``device=cpu`` and ``device=auto`` reproduce the
stored fingerprint, ``device=cuda`` without CUDA is a one-line error naming ``device``, the objects'
tensors are on the key's device, and ``experiment=gpu`` shrunk by ``debug=smoke`` trains.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictSequential

import pathrl.train as train_module
from pathrl.build import (
    TRANSITION_KEYS,
    eval_env_factory,
    make_agent,
    make_collector,
    make_env,
    make_noise,
    make_replay_buffer,
    make_reward,
    make_scenario,
    resolve_device,
)
from pathrl.config import compose
from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome

from conftest import smoke_cfg

ROOT = Path(__file__).resolve().parents[1]
CPU = torch.device("cpu")
STORED = json.loads((Path(__file__).parent / "data" / "fingerprints.json").read_text())  # tests/test_fingerprint.py


def fingerprint(run: Path) -> tuple[str, list[int]]:
    """The outcome codes and steps of a run's ``feasible_set.json`` (as tests/test_fingerprint.py reads them)."""
    fs = json.loads((run / "feasible_set.json").read_text())
    return "".join(str(Outcome.code(o)) for o in fs["outcomes"]), fs["steps"]


def _fake_cuda(monkeypatch, count: int = 2) -> None:
    """Make torch report ``count`` CUDA devices (no tensor is made on them)."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: count)
    monkeypatch.setattr(torch.cuda, "current_device", lambda: 0)


# ----------------------------------------------------------------------------- the key
def test_auto_is_the_cpu_without_cuda_and_cuda_with_it(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device(compose([])) == CPU  # the default is auto
    assert resolve_device(compose(["device=cpu"])) == CPU
    _fake_cuda(monkeypatch)
    assert resolve_device(compose([])) == torch.device("cuda", 0)
    assert resolve_device(compose(["device=cuda"])) == torch.device("cuda", 0)
    assert resolve_device(compose(["device=cuda:1"])) == torch.device("cuda", 1)
    assert resolve_device(compose(["device=cpu"])) == CPU


@pytest.mark.parametrize("value", ["cuda", "cuda:0", "cuda:1"])
def test_cuda_without_cuda_is_a_config_error(value, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ConfigError, match=rf"^device={value}: CUDA is not available here") as err:
        resolve_device(compose([f"device={value}"]))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("value", ["cuda:2", "gpu", "mps", "''", "0"])
def test_other_devices_are_config_errors(value, monkeypatch):
    _fake_cuda(monkeypatch, count=2)
    with pytest.raises(ConfigError, match=r"^device"):
        resolve_device(compose([f"device={value}"]))


@pytest.mark.skipif(torch.cuda.is_available(), reason="device=cuda is valid on this machine")
def test_device_cuda_on_a_cpu_machine_is_a_one_line_error(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "pathrl.train", "debug=smoke", "device=cuda", f"hydra.run.dir={run}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: device=cuda: CUDA is not available"), proc.stderr
    assert not run.exists()  # nothing written, the stub removed


# ----------------------------------------------------------------------------- the objects follow the key
def _devices(*things) -> set[torch.device]:
    out = set()
    for thing in things:
        if isinstance(thing, torch.nn.Module):
            out |= {t.device for t in (*thing.parameters(), *thing.buffers())}
        elif isinstance(thing, torch.Tensor):
            out.add(thing.device)
        else:  # a TensorDict
            out |= {t.device for t in thing.values(True, True)}
    return out


@pytest.mark.parametrize("override", ["device=cpu", "device=auto"])
def test_env_networks_buffer_collector_and_eval_env_are_on_the_device(override):
    cfg = smoke_cfg(override, "agent=td3")
    device = resolve_device(cfg)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    env = make_env(cfg, scenario, reward, device=device)
    assert env.device == device
    assert _devices(env.reset(), env._x, env._centers, env.action_spec.space.low) == {device}
    agent = make_agent(cfg.agent, env)
    assert _devices(agent.actor, agent.critic, agent.loss) == {device}  # with the targets and twin critics
    noise = make_noise(env, 5.0)
    assert _devices(noise) == {device}
    buffer = make_replay_buffer(cfg, device=device)
    collector = make_collector(env, TensorDictSequential(agent.actor, noise), cfg, 512, 256)
    batch = next(iter(collector))
    collector.shutdown()
    assert _devices(batch) == {device}
    buffer.extend(batch.reshape(-1).select(*TRANSITION_KEYS))
    assert buffer.storage.device == device
    assert _devices(buffer.storage._storage, buffer.sample()) == {device}
    agent.update(buffer)
    adam = [v for opt in (agent.optim_actor, agent.optim_critic) for st in opt.state.values() for v in st.values()]
    assert adam and _devices(agent.loss, *adam) == {device}
    eval_env = eval_env_factory(cfg, scenario, reward, device=device)(9)
    assert eval_env.device == device and eval_env.batch_size == torch.Size([9])


def test_the_builders_stay_on_the_cpu_without_a_device():
    """The tools build envs without a device argument: they fly the CPU ``policy.pt2``."""
    cfg = smoke_cfg()
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario))
    assert env.device == CPU
    assert make_replay_buffer(cfg).storage.device == CPU


# ----------------------------------------------------------------------------- training on the device
def _spy(monkeypatch, seen: dict) -> None:
    """Record the device argument ``train()`` hands each builder (and the devices of what they build)."""
    for name in ("make_env", "eval_env_factory", "make_replay_buffer"):
        real = getattr(train_module, name)

        def spy(*args, _real=real, _name=name, **kwargs):
            seen.setdefault(_name, []).append(kwargs.get("device"))
            return _real(*args, **kwargs)

        monkeypatch.setattr(train_module, name, spy)
    real_agent = train_module.make_agent

    def agent_spy(agent_cfg, env):
        agent = real_agent(agent_cfg, env)
        seen["agent"] = _devices(agent.loss)
        return agent

    monkeypatch.setattr(train_module, "make_agent", agent_spy)


@pytest.mark.parametrize("override", ["device=cpu", "device=auto"])
def test_a_run_on_the_cpu_reproduces_the_fingerprint(override, tmp_path, monkeypatch):
    """``experiment=paper_reward debug=smoke seed=0`` with ``device=cpu`` / ``device=auto`` (the default):
    the stored outcomes and steps exactly; ``train()`` hands the key's device to every builder, and the
    exported ``policy.pt2`` is a CPU program."""
    if override == "device=auto" and torch.cuda.is_available():
        pytest.skip("device=auto is CUDA here: the fingerprint is the CPU's")
    seen: dict = {}
    _spy(monkeypatch, seen)
    train_module.train(smoke_cfg("experiment=paper_reward", "seed=0", override), tmp_path)
    stored = STORED["paper_reward_smoke"]
    outcomes, steps = fingerprint(tmp_path)
    assert outcomes == stored["outcomes"]
    assert steps == stored["steps"]
    # two evaluation-env factories: the periodic evaluations' and the final grid's
    assert seen["make_env"] == [CPU] and seen["eval_env_factory"] == [CPU, CPU] and seen["make_replay_buffer"] == [CPU]
    assert seen["agent"] == {CPU}
    policy = torch.export.load(str(tmp_path / "policy.pt2")).module()
    assert _devices(policy) == {CPU}


def test_the_gpu_overlay_composes_and_its_smoke_version_trains_on_the_cpu(tmp_path):
    gpu = compose(["experiment=gpu"])
    assert gpu.env.num_envs >= 1024 and gpu.agent.batch_size >= 1024
    assert gpu.training.frames_per_batch % gpu.env.num_envs == 0
    assert gpu.training.frames_per_batch > compose([]).training.frames_per_batch
    assert gpu.device == "auto"
    train_module.train(smoke_cfg("experiment=gpu", "device=cpu", "logging.mcap=false"), tmp_path)
    fs = json.loads((tmp_path / "feasible_set.json").read_text())
    assert fs["grid"]["n"] == 11 and (tmp_path / "policy.pt2").is_file()
