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

import logging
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
    resolve_device,
)
from pathrl.checkpoint import Checkpointer, check_resume, resumed_config
from pathrl.errors import (
    ConfigError,
    RunFault,
    TrainingDiverged,
    from_hydra,
    from_os_error,
    one_line,
    show_tracebacks,
)
from pathrl.lock import RunLocked, holds_run, lock_run, release_run
from pathrl.outcomes import Outcome
from pathrl.plots import plot_feasible_set
from pathrl.run_dir import RunDir, check_writable, register_resolvers
from pathrl.schedule import BestKeeper, CheckpointMinutes, EpisodeStats, Schedule, TrainState
from pathrl.validation import SCHEMA, validate_cfg

__all__ = ["main", "precheck", "task", "train"]

register_resolvers()  # hydra.run.dir is ${pathrl_run_dir:${resume},<new dir>}


def train(cfg: DictConfig, run_dir: str | Path) -> float:
    """Train, evaluate and save one run in ``run_dir``; return its ``feasible_area``. The run directory's
    lock (:mod:`pathrl.lock`) is held from before the first write to the end."""
    try:
        return _train(cfg, run_dir)
    finally:
        release_run(run_dir)


def _train(cfg: DictConfig, run_dir: str | Path) -> float:
    from tensordict.nn import TensorDictSequential
    from tqdm import tqdm

    from pathrl.feasible_set import GridPathRatio, evaluate_policy

    t_start = time.perf_counter()
    run = RunDir(run_dir)

    # --- validate everything before any work (a resume is checked against its run, nothing written)
    validate_cfg(cfg)  # every key's type and range, the core objects' rules (docs/errors.md)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    schedule = Schedule.from_config(cfg)
    keeper = BestKeeper.from_config(cfg, scenario)
    resume = check_resume(cfg) if cfg.resume else None
    key = "resume" if resume is not None else "hydra.run.dir"
    if run.path.is_dir():
        lock_run(run.path, key)  # one writer per run (pathrl.lock): a second is a RunLocked, having written nothing
    run.check_writable(key)  # a RunFault (exit 1) before any work
    run.path.mkdir(parents=True, exist_ok=True)
    lock_run(run.path, key)
    saved = None if resume is None else resume.checkpoint
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))
    # TorchRL logs at INFO when the replay buffer's storage is first filled (one coloured line a run, in the
    # console and train.log); its warnings and errors still show
    logging.getLogger("torchrl").setLevel(max(logging.getLogger("torchrl").level, logging.WARNING))

    # --- build
    mcap_on = bool(cfg.logging.mcap)
    device = resolve_device(cfg)  # the agent, noise and collector follow the env's device
    env = make_env(cfg, scenario, reward, reward_terms=mcap_on, device=device)
    focus = (float(cfg.training.focus_failures), float(cfg.training.focus_spread))
    env.set_focus(None, *focus)
    # the reward's terms only where the log writes per-step messages (summaries and paths need none)
    eval_envs = eval_env_factory(
        cfg, scenario, reward, reward_terms=mcap_on and bool(cfg.logging.mcap_eval_steps), device=device
    )
    grid_envs = eval_env_factory(
        cfg, scenario, reward, reward_terms=mcap_on and bool(cfg.logging.mcap_grid_steps), device=device
    )
    agent = make_agent(cfg.agent, env)
    grid_ratio = GridPathRatio(scenario)  # eval/path_ratio and training.until_path_ratio
    noise = make_noise(env, schedule.stages[0].sigma_deg)
    explore_policy = TensorDictSequential(agent.actor, noise)
    state = TrainState(best=BestKeeper.initial(agent.policy.state_dict()))
    buffer = make_replay_buffer(cfg, device=device)
    stats = EpisodeStats(torch.zeros(env.batch_size[0], device=device))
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
    t_loop, stop = time.perf_counter(), None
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
        check_finite(state, {"the episode return": stats.return_sum})
        if state.frames > state.init_random and len(buffer) >= int(cfg.agent.batch_size):
            for _ in range(int(cfg.training.updates_per_batch)):
                losses = agent.update(buffer)
                state.updates += 1
            state.loss = {"loss/actor": losses["loss_actor"].item(), "loss/value": losses["loss_value"].item()}
            check_finite(state, state.loss)
        bar.update(data.numel())
        bar.set_postfix(
            stage=schedule.stage(state).name,
            best=f"{state.best['coverage']:.1f}%",
            lv=f"{state.loss['loss/value']:.3g}",
            refresh=False,
        )
        stop = None
        if schedule.evaluation_due(state):
            fs = evaluate_policy(
                agent.policy, eval_envs, int(cfg.evaluation.periodic_grid), keep_rollout=mcap is not None
            )
            # training time: collection, updates and the periodic evaluations' rollouts, this one included
            # (their logging, path-ratio metric and the checkpoints not counted)
            elapsed = state.elapsed_s + time.perf_counter() - t_loop
            if mcap is not None:  # summaries and paths; per-step messages with logging.mcap_eval_steps=true
                mcap.log_rollout(
                    fs.rollout, "eval", info={"frames": state.frames}, steps=bool(cfg.logging.mcap_eval_steps)
                )
            minutes.save_due(elapsed)  # the best of the evaluations before this one
            ratio = grid_ratio(fs)
            state.best = keeper.offer(state.best, fs, state.frames, agent.policy.state_dict, ratio)
            if focus[0] > 0:  # training.focus_failures: later starts near this evaluation's failing grid starts
                env.set_focus(fs.starts[~fs.feasible], *focus)
            metrics = periodic_metrics(state, fs, elapsed, schedule.stage(state).sigma_deg) | stats.metrics()
            log(metrics | {"eval/path_ratio": ratio}, state.frames)
            state.elapsed_s = elapsed
            t_loop = time.perf_counter()
            message = schedule.after_evaluation(state, fs.coverage, ratio)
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
    from copy import deepcopy

    agent.policy.load_state_dict(state.best["actor"])
    cpu_policy = deepcopy(agent.policy).cpu()  # the exported programs run on the CPU, whatever cfg.device
    program = run.stage_policy(cpu_policy)  # policy.pt2's program, not yet under its name
    onnx_job = None
    if cfg.logging.onnx:  # policy.onnx beside policy.pt2 (the onnx extra; skipped without it), in a forked
        from pathrl.export import start_export_onnx  # process while this one evaluates the full grid

        onnx_job = start_export_onnx(program, run.path / "policy.onnx", inline=device.type != "cpu")
    try:
        fs = evaluate_policy(agent.policy, grid_envs, int(cfg.evaluation.grid), keep_rollout=mcap is not None)
        if mcap is not None:
            mcap.log_rollout(fs.rollout, "grid", info={"frames": state.frames, "best_from_frame": state.best["frames"]})
            mcap.close()
        run.save_feasible_set(fs)
        heading = "on" if cfg.env.smart_heading else "off"
        plot_feasible_set(
            fs,
            scenario,
            run.figure_path,
            examples=int(cfg.evaluation.examples),
            title=f"{scenario.name} / {cfg.reward.name}, smart heading {heading}: coverage {fs.coverage:.1f}%",
        )
        total_s = time.perf_counter() - t_start
        log(
            {"eval/final_coverage": fs.coverage, "eval/feasible_area": fs.feasible_area, "time/total_s": total_s},
            state.frames,
        )
        if onnx_job is not None:
            onnx_job.wait()  # its RunFault names policy.onnx
            onnx_job = None
    finally:
        if onnx_job is not None:  # the finish failed or was interrupted: no export left running
            onnx_job.cancel()
    run.commit_policy()  # last: a run with policy.pt2 is finished
    print(
        f"feasible set: coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f}; "
        f"best policy from frame {state.best['frames']}; {state.updates} updates; {total_s:.0f} s; "
        f"run dir {run.path}"
    )
    return float(fs.feasible_area)


# ----------------------------------------------------------------------------- the loop's pieces
def check_finite(state: TrainState, values: dict[str, float]) -> None:
    """Raise :class:`~pathrl.errors.TrainingDiverged` naming the frame and each NaN or infinite value."""
    bad = {k: v for k, v in values.items() if not math.isfinite(v)}
    if bad:
        what = ", ".join(f"{k} is {v}" for k, v in bad.items())
        raise TrainingDiverged(
            f"training diverged at frame {state.frames}: {what} (too large reward weights or learning rates?)"
        )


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
PATHRL_SWEEPER = "hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper"
_FAILED_JOBS: list[str] = []  # jobs of a basic multirun that ended with a fault (main() exits 1 after the rest)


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


def _launcher_target() -> str | None:
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get().launcher.get("_target_")


def _tracebacks() -> bool:
    """``PATHRL_TRACEBACK=1`` or ``HYDRA_FULL_ERROR=1``: show the traceback instead of the one line."""
    import os

    return show_tracebacks() or os.environ.get("HYDRA_FULL_ERROR", "") not in ("", "0")


def _discard_stub(run_dir: Path) -> None:
    """A run that failed before any work wrote nothing: remove the stub Hydra made for it (``.hydra``, the
    empty log) and the parent directories Hydra made for it (empty ones, up to the working directory)."""
    import shutil

    if not (run_dir.is_dir() and {p.name for p in run_dir.iterdir()} <= {".hydra", "train.log", ".lock"}):
        return
    if run_dir.resolve() in _EXISTING:  # the directory was there before: only what Hydra wrote into it
        shutil.rmtree(run_dir / ".hydra", ignore_errors=True)
        (run_dir / "train.log").unlink(missing_ok=True)
        if run_dir.resolve() not in _LOCK_BEFORE:
            (run_dir / ".lock").unlink(missing_ok=True)
        return
    shutil.rmtree(run_dir, ignore_errors=True)
    stop = {Path.cwd().resolve(), *_EXISTING}
    parent = run_dir.resolve().parent
    while parent not in stop and parent != parent.parent:
        try:
            parent.rmdir()  # only an empty one
        except OSError:
            break
        parent = parent.parent


def _discard_partial(run_dir: Path) -> None:
    """The temporary files of a write that a fault cut short (``.<name>.tmp``, ``.policy.tmp.pt2``, ...)."""
    import shutil

    if not run_dir.is_dir():
        return
    for p in sorted(run_dir.rglob(".*.tmp*"), reverse=True):
        try:
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
        except OSError:
            pass


@hydra.main(config_path="conf", config_name="config")
def task(cfg: DictConfig) -> Any:
    """The Hydra task: returns ``feasible_area`` (the Optuna sweep's objective).

    Bad input is ``error: ...`` on stderr and exit status 2, a fault met while running (a file system
    that refuses a write, a diverging run) exit status 1, each in one line (docs/errors.md); under
    pathrl's sweeper both are raised, so that the trial fails with its reason (docs/sweeps.md).
    """
    from hydra.core.hydra_config import HydraConfig

    run_dir = _run_dir()
    own = bool(cfg.resume) and Path(str(cfg.resume)).resolve() == run_dir.resolve()  # the resumed run's own dir
    try:
        if cfg.resume:  # the run's own config, with what may change on resume (pathrl/checkpoint.py)
            cfg = resumed_config(cfg, list(HydraConfig.get().overrides.task))
        return train(cfg, run_dir)
    except (ConfigError, RunFault, OSError) as err:
        if isinstance(err, OSError):
            err = from_os_error(err, where=run_dir)
        if not own and not isinstance(err, RunLocked):  # a locked directory is another process's
            _discard_stub(run_dir)
        if not isinstance(err, ConfigError):
            _discard_partial(run_dir)
        sweeper = _is_multirun() and _sweeper_target() == PATHRL_SWEEPER
        if sweeper or _tracebacks():
            raise err  # pathrl's sweeper records it as a failed trial, or stops the sweep (docs/sweeps.md)
        if isinstance(err, ConfigError):
            print(f"error: {one_line(err)}", file=sys.stderr)
            sys.exit(2)
        if _is_multirun() and _launcher_target() == "hydra._internal.core_plugins.basic_launcher.BasicLauncher":
            job = HydraConfig.get().job
            message = f"job {job.num} ({job.override_dirname or 'no overrides'}): {one_line(err)}"
            print(f"error: {message}", file=sys.stderr)
            _FAILED_JOBS.append(message)  # the other jobs go on; main() exits 1 at the end
            return None
        if _is_multirun():
            raise err  # another launcher: it reports the failed job
        print(f"error: {one_line(err)}", file=sys.stderr)
        sys.exit(1)


# ----------------------------------------------------------------------------- the command line
_EXISTING: set[Path] = set()  # directories that existed before this command (never removed by _discard_stub)
_CHECKED_FLAGS = ("-m", "--multirun", "-r", "--run")  # with other flags (--help, --cfg, -cn, ...) Hydra checks


def _existing_ancestors(path: Path) -> set[Path]:
    p = path.resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    return {p}


def _compose(overrides: list[str]):
    """The config ``python -m pathrl.train OVERRIDES`` composes, with its ``hydra`` node; one-line errors."""
    from hydra import compose

    from pathrl.config import initialize

    try:
        with initialize(job_name="train"):
            return compose(config_name="config", overrides=overrides, return_hydra_config=True)
    except Exception as err:
        converted = from_hydra(err)
        if converted is None:
            raise
        raise converted from None


def _check_job(overrides: list[str], what: str = "", multirun: bool = False) -> DictConfig:
    """Compose one job's config, validate it as :func:`train` will, and check where its run directory goes
    (a multirun's jobs go under ``hydra.sweep.dir``, checked by :func:`precheck`)."""
    from omegaconf import open_dict

    cfg = _compose(overrides)
    hydra_node = cfg.hydra
    with open_dict(cfg):
        del cfg["hydra"]
    try:
        SCHEMA["resume"].check("resume", cfg.resume)  # before resumed_config reads it
        if cfg.resume:
            task_overrides = [o for o in overrides if not o.lstrip("+~").startswith(("hydra.", "hydra/"))]
            cfg = resumed_config(cfg, task_overrides)
        validate_cfg(cfg)
        if cfg.resume:
            check_resume(cfg)
            if not multirun:  # before Hydra appends to its train.log
                _lock(Path(str(cfg.resume)), "resume")
    except ConfigError as err:
        raise ConfigError(f"{one_line(err)}{what}") from None
    if not (cfg.resume or multirun):
        run_dir = _hydra_dir(hydra_node, "run.dir")
        mark = holds_run(run_dir) if run_dir.is_dir() else None
        if mark is not None:  # before Hydra writes its .hydra/ over the run's
            raise ConfigError(
                f"hydra.run.dir={run_dir}: the directory holds a run already ({mark}); continue an unfinished "
                f"run with resume={run_dir}, or choose another directory"
            )
        if run_dir.is_dir():
            _lock(run_dir, "hydra.run.dir")
        RunDir(run_dir).check_writable("hydra.run.dir")
        _EXISTING.update(_existing_ancestors(run_dir))
    return hydra_node


_LOCK_BEFORE: set[Path] = set()  # run directories whose .lock file existed before this command


def _lock(run_dir: Path, key: str) -> None:
    """The run directory's lock (pathrl.lock), taken before Hydra writes into it and held until train() ends."""
    if (run_dir / ".lock").exists():
        _LOCK_BEFORE.add(run_dir.resolve())
    lock_run(run_dir, key)


def _hydra_dir(hydra_node, key: str) -> Path:
    """``hydra.<key>`` (``run.dir``, ``sweep.dir``) as a path: a ConfigError when it does not resolve or is empty."""
    from omegaconf import OmegaConf

    try:
        value = OmegaConf.select(hydra_node, key)
    except Exception as err:
        raise (from_hydra(err) or err) from None
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"hydra.{key} must be a directory path, got {value!r}")
    return Path(value)


def precheck(argv: list[str]) -> None:
    """Before Hydra writes anything: parse the overrides, compose and validate every job's config (a
    multirun of Hydra's basic sweeper: each job; pathrl's Optuna sweeper: the composition, its trials are
    validated by the sweep, docs/sweeps.md) and check that its run or sweep directory can be written.

    Raises:
        ConfigError: bad input (exit status 2). RunFault: a directory that cannot be written (exit status 1).
    """
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    flags = [a for a in argv if a.startswith("-")]
    if any(f not in _CHECKED_FLAGS for f in flags):
        return  # --help, --cfg, -cn, -cd, ...: Hydra's own business
    words = [a for a in argv if not a.startswith("-")]
    multirun = any(f in ("-m", "--multirun") for f in flags)
    try:
        parsed = OverridesParser.create().parse_overrides(words)
    except Exception as err:
        raise (from_hydra(err) or err) from None
    sweeps = [o for o in parsed if o.is_sweep_override()]
    if sweeps and not multirun:
        o = sweeps[0]
        raise ConfigError(
            f"{o.input_line}: a sweep needs -m (--multirun); a list is {o.get_key_element()}=[a,b], "
            f"a string {o.get_key_element()}='a,b'"
        )
    if not multirun:
        _check_job(words)
        return
    sweeper = next((o.value() for o in parsed if o.get_key_element() == "hydra/sweeper"), "basic")
    if sweeper != "basic":  # pathrl's sweeper (optuna): the composition; trials are validated one by one
        hydra_node = _compose([o.input_line for o in parsed if not o.is_sweep_override()]).hydra
        check_writable(_hydra_dir(hydra_node, "sweep.dir"), "hydra.sweep.dir")
        return
    try:
        jobs = BasicSweeper.split_arguments(parsed, None)[0]
    except Exception as err:
        raise (from_hydra(err) or err) from None
    hydra_node = None
    for i, job in enumerate(jobs):
        what = f" (job {i} of the multirun: {' '.join(job)})" if len(jobs) > 1 else ""
        hydra_node = _check_job(list(job), what, multirun=True)
    if hydra_node is not None:
        sweep_dir = _hydra_dir(hydra_node, "sweep.dir")
        check_writable(sweep_dir, "hydra.sweep.dir")
        _EXISTING.update(_existing_ancestors(sweep_dir))


def main() -> None:
    """``python -m pathrl.train [-m] [OVERRIDES]``: :func:`precheck`, then the Hydra :func:`task`.

    ``error: ...`` in one line on stderr: exit status 2 for bad input, 1 for a fault met while running;
    ``PATHRL_TRACEBACK=1`` or ``HYDRA_FULL_ERROR=1`` shows the traceback instead (docs/errors.md).
    """
    try:
        precheck(sys.argv[1:])
    except (ConfigError, RunFault, OSError) as err:
        if _tracebacks():
            raise
        if isinstance(err, OSError):
            err = from_os_error(err)
        print(f"error: {one_line(err)}", file=sys.stderr)
        sys.exit(2 if isinstance(err, ConfigError) else 1)
    task()
    if _FAILED_JOBS:
        n = len(_FAILED_JOBS)
        print(
            f"error: {n} job{'s' if n > 1 else ''} of the multirun failed; the first: {_FAILED_JOBS[0]}",
            file=sys.stderr,
        )
        sys.exit(1)


if __name__ == "__main__":
    main()
