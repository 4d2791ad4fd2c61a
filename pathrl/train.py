"""Train DDPG on the batched path-planning env and measure its feasible set.

    python -m pathrl.train reward=apf_delta
    python -m pathrl.train reward=apf_static env.smart_heading=false
    python -m pathrl.train resume=logs/runs/<run>

:func:`train` reads as TorchRL's sota DDPG script does: the builders of :mod:`pathrl.build`,
then the loop over collector batches (collect, extend the buffer, update, evaluate on the
coarse grid and keep the best policy, checkpoint) under the paper's two stages
(:mod:`pathrl.schedule`), then the final evaluation of the best policy and the artifacts,
all written through :class:`pathrl.run_dir.RunDir`. It returns ``feasible_area``, the
quantity the Optuna sweep maximises.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import hydra
import torch
from omegaconf import DictConfig

from pathrl.build import (
    TRANSITION_KEYS,
    eval_env_factory,
    make_agent,
    make_collector,
    make_env,
    make_mcap_logger,
    make_metrics_logger,
    make_noise,
    make_replay_buffer,
    make_reward,
    make_scenario,
)
from pathrl.checkpoint import Checkpointer, check_resume, resumed_config
from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome
from pathrl.run_dir import RunDir, register_resolvers
from pathrl.schedule import BestKeeper, CheckpointMinutes, EpisodeStats, Schedule, TrainState
from pathrl.validation import validate_cfg

__all__ = ["main", "train"]

register_resolvers()  # hydra.run.dir is ${pathrl_run_dir:${resume},<new dir>}


def train(cfg: DictConfig, run_dir: str | Path) -> float:
    """Train, evaluate and save one run in ``run_dir``; return its ``feasible_area``."""
    from tensordict.nn import TensorDictSequential
    from tqdm import tqdm

    from pathrl.feasible_set import evaluate_policy

    t_start = time.perf_counter()
    run = RunDir(run_dir)

    # --- validate everything before any work (a resume is checked against its run, nothing written)
    validate_cfg(cfg)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    schedule = Schedule.from_config(cfg)
    keeper = BestKeeper.from_config(cfg, scenario)
    resume = check_resume(cfg) if cfg.resume else None
    saved = None if resume is None else resume.checkpoint
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))

    # --- build
    mcap_on = bool(cfg.logging.mcap)
    env = make_env(cfg, scenario, reward, reward_terms=mcap_on)
    eval_envs = eval_env_factory(cfg, scenario, reward, reward_terms=mcap_on)
    agent = make_agent(cfg.agent, env)
    noise = make_noise(env, schedule.stages[0].sigma_deg)
    explore_policy = TensorDictSequential(agent.actor, noise)
    state = TrainState(best=BestKeeper.initial(agent.policy.state_dict()))
    buffer = make_replay_buffer(cfg)
    stats = EpisodeStats(torch.zeros(env.batch_size[0]))
    checkpoints = Checkpointer(cfg, run)
    fpb = int(cfg.training.frames_per_batch)
    if saved is not None:
        checkpoints.restore(saved, state, agent, env, buffer, stats)
    else:
        state.init_random = (
            min(int(cfg.training.init_random_frames), math.ceil(schedule.remaining_frames(state) / fpb) * fpb) // fpb
        ) * fpb
    schedule.start(state)
    remaining = math.ceil(schedule.remaining_frames(state) / fpb) * fpb if not state.done else 0
    total_frames = state.frames + schedule.remaining_frames(state)
    if resume is not None:
        checkpoints.discard_after(saved)  # the first write of a resumed run
    log = make_metrics_logger(cfg, run.path)
    mcap = make_mcap_logger(
        cfg, run.mcap_path, scenario, env, resume=resume is not None, state=None if saved is None else saved["mcap"]
    )
    minutes = CheckpointMinutes(
        cfg.evaluation.checkpoint_minutes,
        state.elapsed_s,
        lambda m, elapsed: run.save_best_at(
            m, {"minutes": m, "saved_at_elapsed_s": elapsed, "counters": state.counters(), "best": state.best}
        ),
    )
    deadline = (
        None
        if cfg.training.max_minutes is None
        else (t_start + 60.0 * float(cfg.training.max_minutes) - state.elapsed_s)
    )
    collector = (
        make_collector(env, explore_policy, cfg, remaining, max(0, state.init_random - state.frames))
        if remaining
        else []
    )
    if saved is not None:
        checkpoints.restore_rollout(saved, env, collector)
    bar = tqdm(
        total=total_frames,
        initial=state.frames,
        unit="fr",
        disable=not cfg.logging.progress,
        dynamic_ncols=True,
        desc="train",
    )
    set_sigma(noise, schedule.stage(state).sigma_deg)

    # --- the loop: collect, extend, update, evaluate, checkpoint
    t_loop = time.perf_counter()
    for data in collector:
        data = data.reshape(-1) if data.ndim > 1 else data
        state.frames += data.numel()
        transitions = data.select(*TRANSITION_KEYS)
        buffer.extend(transitions)
        checkpoints.add(transitions)
        n = env.batch_size[0]
        if mcap is not None:
            mcap.log_rollout(data.reshape(n, -1), "train", info={"frames": state.frames})
        state.episodes += stats.add_batch(
            data["next", "reward"].reshape(n, -1),
            data["next", "done"].reshape(n, -1),
            data["next", "outcome"].reshape(n, -1),
            Outcome.SUCCESS,
        )
        if state.frames > state.init_random and len(buffer) >= int(cfg.agent.batch_size):
            for _ in range(int(cfg.training.updates_per_batch)):
                losses = agent.update(buffer)
                state.updates += 1
            state.loss = {"loss/actor": losses["loss_actor"].item(), "loss/value": losses["loss_value"].item()}
            if not all(math.isfinite(v) for v in state.loss.values()):
                raise FloatingPointError(f"training diverged at frame {state.frames}: {state.loss}")
        bar.update(data.numel())
        bar.set_postfix(
            stage=schedule.stage(state).name,
            best=f"{state.best['coverage']:.1f}%",
            lv=f"{state.loss['loss/value']:.3g}",
            refresh=False,
        )
        stop = None
        if schedule.evaluation_due(state):
            elapsed = state.elapsed_s + time.perf_counter() - t_loop
            fs = evaluate_policy(
                agent.policy, eval_envs, int(cfg.evaluation.periodic_grid), keep_rollout=mcap is not None
            )
            if mcap is not None:  # summaries and paths; per-step messages with logging.mcap_eval_steps=true
                mcap.log_rollout(
                    fs.rollout, "eval", info={"frames": state.frames}, steps=bool(cfg.logging.mcap_eval_steps)
                )
            minutes.save_due(elapsed)  # the best of the evaluations before this one
            state.best = keeper.offer(state.best, fs, state.frames, agent.policy.state_dict)
            log(periodic_metrics(state, fs, elapsed, schedule.stage(state).sigma_deg) | stats.metrics(), state.frames)
            state.elapsed_s = elapsed
            t_loop = time.perf_counter()
            message = schedule.after_evaluation(state, fs.coverage)
            if message:
                bar.write(message)
                set_sigma(noise, schedule.stage(state).sigma_deg)
            if minutes.all_saved:
                stop = f"evaluation.checkpoint_minutes: the last ({minutes.last:g} min) is saved"
            elif deadline is not None and time.perf_counter() >= deadline:
                stop = f"training.max_minutes={cfg.training.max_minutes} reached at frame {state.frames}"
        if state.done or stop:
            break
        if checkpoints.due(state.frames):
            state.elapsed_s += time.perf_counter() - t_loop
            t_loop = time.perf_counter()
            checkpoints.save(cfg, state, agent, env, collector, stats, mcap)
    if stop:
        bar.write(stop)
    bar.close()
    if hasattr(collector, "shutdown"):
        collector.shutdown()
    state.elapsed_s += time.perf_counter() - t_loop
    state.done = True
    checkpoints.save(cfg, state, agent, env, collector, stats, mcap)
    minutes.save_rest(state.elapsed_s)

    # --- finish: the feasible set of the best evaluated policy, on the full grid; policy.pt2 last
    agent.policy.load_state_dict(state.best["actor"])
    fs = evaluate_policy(agent.policy, eval_envs, int(cfg.evaluation.grid), keep_rollout=mcap is not None)
    if mcap is not None:
        mcap.log_rollout(fs.rollout, "grid", info={"frames": state.frames, "best_from_frame": state.best["frames"]})
        mcap.close()
    run.save_feasible_set(fs)
    heading = "on" if cfg.env.smart_heading else "off"
    run.plot_feasible_set(
        fs,
        scenario,
        examples=int(cfg.evaluation.examples),
        title=f"{scenario.name} / {cfg.reward.name}, smart heading {heading}: coverage {fs.coverage:.1f}%",
    )
    total_s = time.perf_counter() - t_start
    log(
        {"eval/final_coverage": fs.coverage, "eval/feasible_area": fs.feasible_area, "time/total_s": total_s},
        state.frames,
    )
    if cfg.logging.onnx:  # policy.onnx beside policy.pt2 (the onnx extra; skipped without it)
        from pathrl.export import export_onnx

        export_onnx(agent.policy, run.path / "policy.onnx", missing_ok=True)
    run.export_policy(agent.policy)  # last: a run with policy.pt2 is finished
    print(
        f"feasible set: coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f}; "
        f"best policy from frame {state.best['frames']}; {state.updates} updates; {total_s:.0f} s; "
        f"run dir {run.path}"
    )
    return float(fs.feasible_area)


# ----------------------------------------------------------------------------- the loop's pieces
def set_sigma(noise, sigma_deg: float) -> None:
    """The exploration noise of the current stage (TorchRL's AdditiveGaussianModule, constant sigma)."""
    sigma = math.radians(float(sigma_deg))
    for buf in (noise.sigma, noise.sigma_init, noise.sigma_end):
        buf.fill_(sigma)


def periodic_metrics(state: TrainState, fs, elapsed: float, sigma_deg: float) -> dict[str, float]:
    """What a periodic evaluation logs (docs/metrics.md)."""
    return dict(state.loss) | {
        "eval/coverage": fs.coverage,
        "eval/best_coverage": state.best["coverage"],
        "time/elapsed_s": elapsed,
        "time/updates_per_s": state.updates / max(elapsed, 1e-9),
        "train/updates": state.updates,
        "train/episodes": state.episodes,
        "train/sigma_deg": float(sigma_deg),
    }


# ----------------------------------------------------------------------------- the Hydra task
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


def _sweeper_target() -> str | None:
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get().sweeper.get("_target_")


def _discard_stub(run_dir: Path) -> None:
    """A run that failed its checks wrote nothing: remove the stub Hydra made for it (``.hydra``, the log)."""
    import shutil

    if run_dir.is_dir() and {p.name for p in run_dir.iterdir()} <= {".hydra", "train.log"}:
        shutil.rmtree(run_dir, ignore_errors=True)


@hydra.main(config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> Any:
    """The Hydra task: returns ``feasible_area`` (the Optuna sweep's objective)."""
    from hydra.core.hydra_config import HydraConfig

    run_dir = _run_dir()
    try:
        if cfg.resume:  # the run's own config, with what may change on resume (pathrl/checkpoint.py)
            cfg = resumed_config(cfg, list(HydraConfig.get().overrides.task))
        return train(cfg, run_dir)
    except ConfigError as err:
        if not cfg.resume:
            _discard_stub(run_dir)
        if _is_multirun() and _sweeper_target() == "hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper":
            raise  # pathrl's sweeper records it as a failed trial, or stops the sweep (docs/sweeps.md)
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
