"""Train DDPG on the batched path-planning env and measure its feasible set.

    python -m pathrl.train reward=apf_delta
    python -m pathrl.train reward=apf_static env.smart_heading=false
    python -m pathrl.train resume=logs/runs/<run>

The script reads top to bottom: builders (env, actor and critic, loss, collector,
replay buffer, optimisers), the loop over collector batches with the paper's two
stages and a periodic feasible-set evaluation that keeps the best policy, then
the final evaluation and the artifacts. It returns ``feasible_area``, the
quantity the Optuna sweep maximises.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from pathrl.errors import ConfigError
import pathrl.sweep  # noqa: F401  registers pathrl's Optuna sweeper with Hydra (-m hydra/sweeper=optuna)

if TYPE_CHECKING:
    from pathrl.feasible_set import FeasibleSet

__all__ = ["main", "train", "make_scenario", "make_reward", "make_env_from_cfg"]

# `resume=<run dir>` continues in that directory: hydra.run.dir is ${pathrl_run_dir:${resume},<new dir>}
if not OmegaConf.has_resolver("pathrl_run_dir"):
    OmegaConf.register_resolver("pathrl_run_dir", lambda resume, default: resume if resume and Path(resume).is_dir() else default)


# what the replay buffer stores of a transition (fewer keys: cheaper sampling)
TRANSITION_KEYS = ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
                   ("next", "terminated"))


# ----------------------------------------------------------------------------- builders
def make_scenario(cfg):
    from pathrl.scenario import Scenario

    return Scenario.from_config(OmegaConf.to_container(cfg.scenario, resolve=True))


def make_reward(cfg, scenario):
    from pathrl.rewards import APFReward

    return APFReward.from_config(
        OmegaConf.to_container(cfg.reward, resolve=True), goal=scenario.goal, centers=[z[:2] for z in scenario.zones]
    )


def make_env_from_cfg(cfg, scenario, reward, num_envs: int | None = None, seed: int | None = None, **overrides):
    """The batched env from the ``env`` group (``num_envs`` overrides ``env.num_envs``)."""
    from pathrl.env import PathPlanningEnv

    kw = OmegaConf.to_container(cfg.env, resolve=True)
    unknown = sorted(set(kw) - {"num_envs", "speed", "dt", "max_turn_deg", "max_steps", "smart_heading",
                                "initial_heading", "heading_inflate", "start_mix"})
    if unknown:
        raise ConfigError(f"env.{unknown[0]} is not an env key")
    if num_envs is not None:
        kw["num_envs"] = num_envs
    kw.update(overrides)
    return PathPlanningEnv(scenario, reward, seed=seed, **kw)


def make_collector(env, policy, cfg, total_frames: int, init_random_frames: int):
    from torchrl.collectors import Collector

    return Collector(
        env,
        policy,
        frames_per_batch=int(cfg.training.frames_per_batch),
        total_frames=total_frames,
        init_random_frames=init_random_frames,
        auto_register_policy_transforms=False,
    )


def make_replay_buffer(cfg):
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.training.buffer_size)),
        batch_size=int(cfg.agent.batch_size),
    )


def make_optimizers(cfg, loss):
    actor_params = list(loss.actor_network_params.flatten_keys().values())
    critic = loss.qvalue_network_params if cfg.agent.get("name", "ddpg") == "td3" else loss.value_network_params
    critic_params = list(critic.flatten_keys().values())  # TD3: both twins, stacked on a leading dim
    return (
        torch.optim.Adam(actor_params, lr=float(cfg.agent.actor_lr), fused=True),
        torch.optim.Adam(critic_params, lr=float(cfg.agent.critic_lr), fused=True),
    )


def make_update(loss_module, buffer, optim_actor, optim_critic, target_updater):
    """One DDPG gradient step: sample, TorchRL's loss, one backward, both Adam steps, soft update.

    Returns a function ``update() -> losses`` (a TensorDict with ``loss_actor``, ``loss_value``).
    """

    def update():
        sample = buffer.sample()
        losses = loss_module(sample)
        # one backward: DDPGLoss detaches the critic's parameters in the actor's loss
        (losses["loss_value"] + losses["loss_actor"]).backward()
        optim_critic.step()
        optim_actor.step()
        optim_critic.zero_grad(set_to_none=True)
        optim_actor.zero_grad(set_to_none=True)
        target_updater.step()
        return losses

    return update


def make_td3_update(loss_module, buffer, optim_actor, optim_critic, target_updater, policy_delay: int = 2):
    """One TD3 gradient step: the twin critics every call; the actor's Adam step and the soft
    update of both targets only every ``policy_delay``-th call (TD3's delayed policy update).

    Between actor steps only ``TD3Loss.value_loss`` runs (as in the TD3 paper's code and SB3).
    The first call is an actor step. Returns ``update() -> losses`` with ``loss_actor`` (of the
    latest actor step) and ``loss_value`` (the twin critics' loss).
    """
    if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
        raise ConfigError(f"agent.policy_delay must be a positive integer, got {policy_delay!r}")
    state = {"calls": 0, "loss_actor": None}

    def update():
        sample = buffer.sample()
        state["calls"] += 1
        if (state["calls"] - 1) % policy_delay:  # a critic-only step
            loss_value = loss_module.value_loss(sample)[0]
            loss_value.backward()
            optim_critic.step()
            optim_critic.zero_grad(set_to_none=True)
            return {"loss_actor": state["loss_actor"], "loss_value": loss_value.detach()}
        losses = loss_module(sample)
        # one backward: TD3Loss detaches the critics' parameters in the actor's loss
        (losses["loss_qvalue"] + losses["loss_actor"]).backward()
        optim_critic.step()
        optim_actor.step()
        optim_critic.zero_grad(set_to_none=True)
        optim_actor.zero_grad(set_to_none=True)
        target_updater.step()
        state["loss_actor"] = losses["loss_actor"].detach()
        return {"loss_actor": state["loss_actor"], "loss_value": losses["loss_qvalue"].detach()}

    return update


def make_metrics_logger(cfg, run_dir: Path):
    loggers = []
    if cfg.logging.get("csv", True):
        from torchrl.record.loggers.csv import CSVLogger

        loggers.append(CSVLogger(exp_name="metrics", log_dir=str(run_dir)))
    if cfg.logging.get("tensorboard", False):
        from torchrl.record.loggers.tensorboard import TensorboardLogger

        loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(run_dir)))

    def log(metrics: dict[str, float], step: int) -> None:
        for lg in loggers:
            for k, v in metrics.items():
                lg.log_scalar(k, float(v), step=step)

    return log


def validate_cfg(cfg) -> None:
    """Check every key a run needs before any work; raise :class:`ConfigError`."""
    t = cfg.training
    for key in ("frames_per_batch", "updates_per_batch", "buffer_size"):
        v = t.get(key)
        if not isinstance(v, int) or v <= 0 if key != "updates_per_batch" else not isinstance(v, int) or v < 0:
            raise ConfigError(f"training.{key} must be a positive integer, got {v!r}")
    if int(t.frames_per_batch) % int(cfg.env.num_envs):
        raise ConfigError(f"training.frames_per_batch ({t.frames_per_batch}) must be a multiple of env.num_envs ({cfg.env.num_envs})")
    if not t.get("stages"):
        raise ConfigError("training.stages must list at least one stage {name, frames, sigma_deg}")
    for i, st in enumerate(t.stages):
        for k in ("name", "frames", "sigma_deg"):
            if k not in st:
                raise ConfigError(f"training.stages[{i}].{k} is missing")
        unknown = sorted(set(st) - {"name", "frames", "sigma_deg", "until_coverage"})
        if unknown:
            raise ConfigError(f"training.stages[{i}].{unknown[0]} is not a stage key (name, frames, sigma_deg, until_coverage)")
        if int(st.frames) < 0:
            raise ConfigError(f"training.stages[{i}].frames must be >= 0, got {st.frames}")
        s = float(st.sigma_deg)
        if not (math.isfinite(s) and s >= 0):
            raise ConfigError(f"training.stages[{i}].sigma_deg must be >= 0, got {st.sigma_deg}")
    for key in ("actor_lr", "critic_lr", "gamma", "tau"):
        v = float(cfg.agent.get(key))
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"agent.{key} must be > 0, got {cfg.agent.get(key)!r}")
    for key in ("grid", "periodic_grid"):
        v = cfg.evaluation.get(key)
        if not isinstance(v, int) or v < 2:
            raise ConfigError(f"evaluation.{key} must be an integer >= 2, got {v!r}")


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(path: Path, state: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(path)  # atomic: a kill during the save keeps the previous checkpoint


def load_checkpoint(run: str | Path, cfg=None) -> dict:
    """``checkpoints/last.pt`` of a run directory, checked against ``cfg``'s scenario."""
    run = Path(run)
    if not run.is_dir():
        raise ConfigError(f"resume={run}: no such run directory")
    path = run / "checkpoints" / "last.pt"
    if not path.is_file():
        raise ConfigError(f"resume={run}: not a pathrl run directory (no checkpoints/last.pt)")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # a corrupt or foreign file
        raise ConfigError(f"{path}: cannot read the checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(state, dict) or state.get("format") != "pathrl-checkpoint-1":
        raise ConfigError(f"{path}: not a pathrl checkpoint")
    if cfg is not None:
        mine = OmegaConf.to_container(cfg.scenario, resolve=True)
        if state["config"]["scenario"] != mine:
            raise ConfigError(
                f"resume={run}: its checkpoint is for scenario {state['config']['scenario'].get('name')!r}, "
                f"not for this run's scenario {mine.get('name')!r}"
            )
    return state


def export_policy(policy_net: torch.nn.Module, path: Path) -> Path:
    """``policy.pt2``: the deterministic actor via ``torch.export`` (SPEC section 9).

    Loadable with ``torch.export.load(path).module()`` without pathrl; maps a float32
    ``[N, 4]`` raw observation to a ``[N, 1]`` heading change in rad within the bound.
    """
    net = copy.deepcopy(policy_net).eval()
    example = torch.zeros(2, 4)
    batch = torch.export.Dim("batch", min=1)
    program = torch.export.export(net, (example,), dynamic_shapes={"obs": {0: batch}})
    torch.export.save(program, str(path))
    return path


# ----------------------------------------------------------------------------- the run
def train(cfg: DictConfig, run_dir: str | Path) -> float:
    """Train, evaluate and save one run in ``run_dir``; return its ``feasible_area``."""
    from tensordict.nn import TensorDictSequential
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    from torchrl.modules import AdditiveGaussianModule
    from tqdm import tqdm

    from pathrl.agents import FastSoftUpdate, make_actor, make_critic, make_loss
    from pathrl.feasible_set import evaluate_feasible_set, plot_feasible_set
    from pathrl.rewards import Outcome

    run_dir = Path(run_dir)
    t_start = time.perf_counter()

    # --- validate everything before any work
    validate_cfg(cfg)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    resume_state = load_checkpoint(cfg.resume, cfg) if cfg.get("resume") else None
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))

    mcap_on = bool(cfg.logging.get("mcap", False))
    env = make_env_from_cfg(cfg, scenario, reward, seed=int(cfg.seed), reward_terms=mcap_on)

    def eval_env(n: int):
        return make_env_from_cfg(cfg, scenario, reward, num_envs=n, seed=int(cfg.seed) + 1, reward_terms=mcap_on)

    # --- agent
    hidden = list(cfg.agent.hidden)
    actor = make_actor(env, hidden)
    critic = make_critic(env, hidden)
    loss_module = make_loss(cfg.agent, actor, critic, env.action_spec)
    target_updater = FastSoftUpdate(loss_module, tau=float(cfg.agent.tau))
    optim_actor, optim_critic = make_optimizers(cfg, loss_module)
    stages = [dict(s) for s in OmegaConf.to_container(cfg.training.stages, resolve=True)]
    noise = AdditiveGaussianModule(
        spec=env.action_spec,
        sigma_init=math.radians(float(stages[0]["sigma_deg"])),
        sigma_end=math.radians(float(stages[0]["sigma_deg"])),
    )
    explore_policy = TensorDictSequential(actor, noise)
    policy_net = actor.module

    # --- counters, possibly from a checkpoint
    counters = {"frames": 0, "updates": 0, "episodes": 0, "elapsed_s": 0.0, "stage": 0, "stage_start": 0}
    keep_best_score = make_keep_best_score(cfg, scenario)  # a bad evaluation.keep_best fails here, before training
    best = {"coverage": -1.0, "score": -math.inf, "frames": 0, "actor": copy.deepcopy(policy_net.state_dict())}
    if resume_state is not None:
        loss_module.load_state_dict(resume_state["loss"])
        optim_actor.load_state_dict(resume_state["optim_actor"])
        optim_critic.load_state_dict(resume_state["optim_critic"])
        counters.update(resume_state["counters"])
        best = resume_state["best"]
        torch.set_rng_state(resume_state["torch_rng"])
        env._rng.set_state(resume_state["env_rng"])
        # a stage that had spent its budget when the run stopped hands over to the next one
        while (counters["stage"] + 1 < len(stages)
               and counters["frames"] - counters["stage_start"] >= int(stages[counters["stage"]]["frames"])):
            counters["stage"] += 1
            counters["stage_start"] = counters["frames"]

    fpb = int(cfg.training.frames_per_batch)
    # frames still to collect: the rest of this stage's budget and the later stages' budgets
    remaining = max(0, counters["stage_start"] + sum(int(s["frames"]) for s in stages[counters["stage"]:]) - counters["frames"])
    total_frames = counters["frames"] + remaining
    remaining = math.ceil(remaining / fpb) * fpb
    init_random = 0 if resume_state is not None else min(int(cfg.training.init_random_frames), remaining)
    init_random = (init_random // fpb) * fpb
    buffer = make_replay_buffer(cfg)
    if cfg.agent.get("name", "ddpg") == "td3":
        update = make_td3_update(loss_module, buffer, optim_actor, optim_critic, target_updater,
                                 cfg.agent.get("policy_delay", 2))
    else:
        update = make_update(loss_module, buffer, optim_actor, optim_critic, target_updater)
    log = make_metrics_logger(cfg, run_dir)
    mcap = _make_mcap_logger(cfg, run_dir, scenario, env) if mcap_on else None

    def set_sigma(stage: dict) -> None:
        sigma = math.radians(float(stage["sigma_deg"]))
        for buf in (noise.sigma, noise.sigma_init, noise.sigma_end):
            buf.fill_(sigma)

    def next_stage(reason: str) -> bool:
        """End the current stage; False when it was the last one (training is over)."""
        bar.write(f"stage {stages[counters['stage']]['name']} ends at frame {counters['frames']}: {reason}")
        if counters["stage"] + 1 >= len(stages):
            return False
        counters["stage"] += 1
        counters["stage_start"] = counters["frames"]
        set_sigma(stages[counters["stage"]])
        return True

    def evaluate(grid: int, keep_rollout: bool = False):
        policy_net.eval()
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            fs = evaluate_feasible_set(policy_net, eval_env, grid=grid, keep_paths=True, keep_rollout=keep_rollout)
        policy_net.train()
        return fs

    def checkpoint() -> None:
        save_checkpoint(
            run_dir / "checkpoints" / "last.pt",
            {
                "format": "pathrl-checkpoint-1",
                "config": OmegaConf.to_container(cfg, resolve=True),
                "loss": loss_module.state_dict(),
                "optim_actor": optim_actor.state_dict(),
                "optim_critic": optim_critic.state_dict(),
                "counters": dict(counters),
                "best": best,
                "torch_rng": torch.get_rng_state(),
                "env_rng": env._rng.get_state(),
            },
        )

    max_minutes = cfg.training.get("max_minutes")
    # evaluation.checkpoint_minutes (e.g. [1, 3, 6, 10], for pathrl.bench): the best policy as of m minutes
    # of training (periodic evaluation time not counted) -> checkpoints/best_at_<m>min.pt; the run ends
    # after the last one
    checkpoint_minutes = sorted(float(m) for m in (cfg.evaluation.get("checkpoint_minutes") or []))
    pending_minutes = [m for m in checkpoint_minutes if 60.0 * m > counters["elapsed_s"]]

    def save_best_at(minutes: float, elapsed: float) -> None:
        save_checkpoint(run_dir / "checkpoints" / f"best_at_{minutes:g}min.pt",
                        {"minutes": minutes, "saved_at_elapsed_s": elapsed, "counters": dict(counters), "best": best})
    deadline = None if max_minutes is None else t_start + 60.0 * float(max_minutes) - counters["elapsed_s"]
    running_return = torch.zeros(env.batch_size[0])
    window = {"episodes": 0, "success": 0, "return_sum": 0.0}
    next_eval = (counters["frames"] // int(cfg.evaluation.every_frames) + 1) * int(cfg.evaluation.every_frames)
    loss_vals = {"loss/actor": float("nan"), "loss/value": float("nan")}

    collector = make_collector(env, explore_policy, cfg, total_frames=remaining, init_random_frames=init_random) if remaining else []
    bar = tqdm(total=total_frames, initial=counters["frames"], unit="fr", disable=not cfg.logging.get("progress", True),
               dynamic_ncols=True, desc="train")
    set_sigma(stages[counters["stage"]])
    t_loop = time.perf_counter()
    for data in collector:
        st = stages[counters["stage"]]
        data = data.reshape(-1) if data.ndim > 1 else data
        # episode statistics (the collector's batch is [N, T]; flattened here)
        counters["frames"] += data.numel()
        buffer.extend(data.select(*TRANSITION_KEYS))
        done = data["next", "done"].reshape(-1)
        if mcap is not None:
            mcap.log_rollout(data.reshape(env.batch_size[0], -1), "train", info={"frames": counters["frames"]})
        rew = data["next", "reward"].reshape(env.batch_size[0], -1)
        dn = done.reshape(env.batch_size[0], -1)
        oc = data["next", "outcome"].reshape(env.batch_size[0], -1)
        for k in range(rew.shape[1]):  # loops over the batch's few time steps, not over agents
            running_return += rew[:, k]
            ended = dn[:, k]
            if ended.any():
                window["episodes"] += int(ended.sum())
                window["success"] += int((oc[:, k][ended] == Outcome.SUCCESS).sum())
                window["return_sum"] += float(running_return[ended].sum())
                running_return[ended] = 0.0
        counters["episodes"] += int(done.sum())

        # --- gradient steps
        if counters["frames"] > init_random and len(buffer) >= int(cfg.agent.batch_size):
            for _ in range(int(cfg.training.updates_per_batch)):
                losses = update()
                counters["updates"] += 1
            loss_vals = {"loss/actor": losses["loss_actor"].item(), "loss/value": losses["loss_value"].item()}
            if not all(math.isfinite(v) for v in loss_vals.values()):
                raise FloatingPointError(f"training diverged at frame {counters['frames']}: {loss_vals}")

        # --- metrics and progress
        bar.update(data.numel())
        if window["episodes"]:
            sr = 100.0 * window["success"] / window["episodes"]
            ret = window["return_sum"] / window["episodes"]
            bar.set_postfix(stage=st["name"], succ=f"{sr:.0f}%", ret=f"{ret:.1f}",
                            best=f"{best['coverage']:.1f}%", lv=f"{loss_vals['loss/value']:.3g}", refresh=False)

        # --- the paper's two stages: a stage ends when its frame budget is spent, or at an
        # evaluation that reaches its until_coverage (the paper's "reward threshold")
        stage_over = counters["frames"] - counters["stage_start"] >= int(st["frames"])
        if counters["frames"] >= next_eval or stage_over:
            next_eval = (counters["frames"] // int(cfg.evaluation.every_frames) + 1) * int(cfg.evaluation.every_frames)
            elapsed = counters["elapsed_s"] + time.perf_counter() - t_loop
            fs = evaluate(int(cfg.evaluation.periodic_grid), keep_rollout=mcap is not None)
            if mcap is not None:  # summaries and paths; per-step messages with logging.mcap_eval_steps=true
                mcap.log_rollout(fs.rollout, "eval", info={"frames": counters["frames"]},
                                 steps=bool(cfg.logging.get("mcap_eval_steps", False)))
            while pending_minutes and elapsed >= 60.0 * pending_minutes[0]:
                save_best_at(pending_minutes.pop(0), elapsed)  # the best of the evaluations before this one
            score = keep_best_score(fs)
            if score >= best["score"]:
                best = {"coverage": fs.coverage, "score": score, "frames": counters["frames"],
                        "actor": copy.deepcopy(policy_net.state_dict())}
            metrics = dict(loss_vals)
            metrics.update({"eval/coverage": fs.coverage, "eval/best_coverage": best["coverage"],
                            "time/elapsed_s": elapsed, "time/updates_per_s": counters["updates"] / max(elapsed, 1e-9),
                            "train/updates": counters["updates"], "train/episodes": counters["episodes"],
                            "train/sigma_deg": float(st["sigma_deg"])})
            if window["episodes"]:
                metrics["train/success_rate"] = 100.0 * window["success"] / window["episodes"]
                metrics["train/episode_return"] = window["return_sum"] / window["episodes"]
                window = {"episodes": 0, "success": 0, "return_sum": 0.0}
            log(metrics, counters["frames"])
            counters["elapsed_s"] = elapsed
            t_loop = time.perf_counter()
            until = st.get("until_coverage")
            if not stage_over and until is not None and fs.coverage >= float(until):
                stage_over = True
                reason = f"periodic coverage {fs.coverage:.1f}% >= until_coverage {until}"
            else:
                reason = f"its budget of {st['frames']} frames is spent"
            if stage_over and not next_stage(reason):
                checkpoint()
                break
            checkpoint()
            if checkpoint_minutes and not pending_minutes:
                bar.write(f"evaluation.checkpoint_minutes: the last ({checkpoint_minutes[-1]:g} min) is saved")
                break
            if deadline is not None and time.perf_counter() >= deadline:
                bar.write(f"training.max_minutes={max_minutes} reached at frame {counters['frames']}")
                break
    bar.close()
    if hasattr(collector, "shutdown"):
        collector.shutdown()
    counters["elapsed_s"] += time.perf_counter() - t_loop
    checkpoint()
    for m in pending_minutes:  # the run ended before these minutes: its final best stands for them
        save_best_at(m, counters["elapsed_s"])

    # --- the feasible set of the best evaluated policy, on the full grid
    policy_net.load_state_dict(best["actor"])
    fs = evaluate(int(cfg.evaluation.grid), keep_rollout=mcap is not None)
    if mcap is not None:
        mcap.log_rollout(fs.rollout, "grid", info={"frames": counters["frames"], "best_from_frame": best["frames"]})
        mcap.close()
    fs.save(run_dir / "feasible_set.json")
    plot_feasible_set(fs, scenario, run_dir / "feasible_set.png", examples=int(cfg.evaluation.examples),
                      title=f"{scenario.name} / {cfg.reward.name}, smart heading {'on' if cfg.env.smart_heading else 'off'}: "
                            f"coverage {fs.coverage:.1f}%")
    export_policy(policy_net, run_dir / "policy.pt2")
    total_s = time.perf_counter() - t_start
    log({"eval/final_coverage": fs.coverage, "eval/feasible_area": fs.feasible_area, "time/total_s": total_s},
        counters["frames"])
    print(f"feasible set: coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f}; "
          f"best policy from frame {best['frames']}; {counters['updates']} updates; {total_s:.0f} s; run dir {run_dir}")
    return float(fs.feasible_area)


def make_keep_best_score(cfg, scenario) -> Callable[[FeasibleSet], float]:
    """The score by which the periodic evaluation keeps the best policy (``evaluation.keep_best``);
    a higher score wins, ties go to the newer policy.

    ``coverage`` (the default): the coarse grid's coverage. ``coverage_then_steps``: coverage
    minus the mean steps of the successful starts over ``env.max_steps`` (worth less than 1 % of
    coverage: it decides between policies of about the same coverage, for the shorter paths).
    ``start`` (the specialised agent): the path from the grid point nearest ``scenario.start``
    first (success, then fewer steps: the shorter path, e.g. through the passage rather than
    around a zone), then coverage.
    """
    mode = cfg.evaluation.get("keep_best", "coverage")
    max_steps = int(cfg.env.max_steps)
    if mode == "coverage":
        return lambda fs: fs.coverage
    if mode == "coverage_then_steps":
        def score(fs: FeasibleSet) -> float:
            ok = fs.feasible
            mean_steps = float(fs.steps[ok].float().mean()) if bool(ok.any()) else float(max_steps)
            return fs.coverage - mean_steps / max_steps
        return score
    if mode != "start" or scenario.start is None:
        raise ConfigError("evaluation.keep_best must be 'coverage', 'coverage_then_steps' or 'start' "
                          f"(with scenario.start set), got {mode!r}")
    start = torch.tensor(scenario.start, dtype=torch.float32)

    def score(fs: FeasibleSet) -> float:
        i = int(torch.linalg.vector_norm(fs.starts - start, dim=-1).argmin())
        if not bool(fs.feasible[i]):
            return fs.coverage  # <= 100: below every policy that succeeds from the start
        return 1000.0 * (max_steps - int(fs.steps[i]) + 1) + fs.coverage
    return score


def _make_mcap_logger(cfg, run_dir: Path, scenario, env):
    """The MCAP episode logger: ``episodes.mcap`` (a resumed run starts ``episodes.resume<k>.mcap``)."""
    from pathrl.mcap_log import EpisodeLogger

    path = run_dir / "episodes.mcap"
    k = 1
    while path.exists() and cfg.get("resume"):
        path = run_dir / f"episodes.resume{k}.mcap"
        k += 1
    return EpisodeLogger(
        path,
        scenario=scenario,
        config=OmegaConf.to_container(cfg, resolve=True),
        speed=env.speed,
        dt=env.dt,
        max_turn=env.max_turn,
        train_every=int(cfg.logging.get("mcap_train_every", 50)),
        grid_steps=bool(cfg.logging.get("mcap_grid_steps", False)),
    )


def _run_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def _is_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:
        return False


@hydra.main(config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> Any:
    """The Hydra task: returns ``feasible_area`` (the Optuna sweep's objective)."""
    try:
        return train(cfg, _run_dir())
    except ConfigError as err:
        if _is_multirun():
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
