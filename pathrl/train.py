"""Train TD3 or DDPG on the batched path-planning env and measure its feasible set.

    python -m pathrl.train reward=apf_delta
    python -m pathrl.train reward=apf_static env.smart_heading=false
    python -m pathrl.train resume=logs/runs/<run>

:func:`train` reads as TorchRL's sota DDPG script does: :func:`build` (the builders of
:mod:`pathrl.build`, the state restored on resume), then the loop over collector batches
(collect, extend the buffer, update, :func:`evaluate_and_keep` on the coarse grid, checkpoint)
under the paper's two stages (:mod:`pathrl.schedule`), then :func:`end_training` and
:func:`finish` (the final evaluation of the best policy and the artifacts), all written through
:class:`pathrl.run_dir.RunDir`. It returns ``feasible_area``, the quantity the Optuna sweep
maximises. The config is checked once a run (:func:`check_run`): by :func:`precheck` on the
command line, before Hydra writes anything, else by :func:`train` itself (a sweep's trial).
"""

from __future__ import annotations

import logging
import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pathrl.early import compose_train, exit_on_bad_input, sweep_without_multirun

if __name__ == "__main__":  # a bad key or value: one line before torch and TorchRL are imported (pathrl.early)
    exit_on_bad_input(sys.argv[1:])

import hydra  # noqa: E402
import torch  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from pathrl.build import (  # noqa: E402
    TRANSITION_KEYS,
    eval_env_factory,
    make_agent,
    make_collector,
    make_env,
    make_mcap_logger,
    make_metrics_logger,
    make_noise,
    make_replay_buffer,
    resolve_device,
)
from pathrl.checkpoint import Checkpointer, ResumePoint, check_resume, resumed_config  # noqa: E402
from pathrl.errors import (  # noqa: E402
    ConfigError,
    RunFault,
    TrainingDiverged,
    from_hydra,
    from_os_error,
    one_line,
    show_tracebacks,
)
from pathrl.lock import RunLocked, holds_run, lock_run, release_run  # noqa: E402
from pathrl.outcomes import Outcome  # noqa: E402
from pathrl.plots import import_matplotlib, plot_feasible_set  # noqa: E402
from pathrl.run_dir import ForkedWrite, RunDir, check_writable, register_resolvers  # noqa: E402
from pathrl.schedule import BestKeeper, CheckpointMinutes, EpisodeStats, Schedule, TrainState  # noqa: E402
from pathrl.validation import SCHEMA, validate_cfg  # noqa: E402

__all__ = ["main", "precheck", "task", "train"]

register_resolvers()  # hydra.run.dir is ${pathrl_run_dir:${resume},<new dir>}


def train(cfg: DictConfig, run_dir: str | Path, checked: Checked | None = None) -> float:
    """Train, evaluate and save one run in ``run_dir``; return its ``feasible_area``. The run directory's
    lock (:mod:`pathrl.lock`) is held from before the first write to the end.

    ``checked``: :func:`check_run`'s result for this ``cfg`` (the command line's :func:`precheck` has it);
    None: ``cfg`` is checked here, before any work.
    """
    try:
        return _train(cfg, run_dir, checked)
    finally:
        release_run(run_dir)


def _train(cfg: DictConfig, run_dir: str | Path, checked: Checked | None = None) -> float:
    t_start = time.perf_counter()
    run = RunDir(run_dir)
    checked = check_run(cfg) if checked is None else checked  # a ConfigError before any work, nothing written
    key = "resume" if checked.resume is not None else "hydra.run.dir"
    if run.path.is_dir():
        lock_run(run.path, key)  # one writer per run (pathrl.lock): a second is a RunLocked, having written nothing
    run.check_writable(key)  # a RunFault (exit 1) before any work
    run.path.mkdir(parents=True, exist_ok=True)
    lock_run(run.path, key)
    p = build(cfg, run, checked, t_start)
    state, schedule = p.state, p.schedule
    if _MAIN_AT:  # the command line (main()): the interpreter and imports, then its check and Hydra's start
        p.timing["import"], p.timing["precheck"] = _MAIN_AT[0], t_start - _MAIN_AT[1]
        _MAIN_AT.clear()  # once: a multirun's later jobs have neither
    p.timing["setup"] = p.clock.t - t_start  # time/setup_s: validation and the builders

    # --- the loop: collect, extend the buffer, update, evaluate and keep the best, checkpoint
    stop = None
    for data in p.collector:
        if "first_batch" not in p.timing:  # time/first_batch_s (part of the training time): the collector's start
            p.timing["first_batch"] = time.perf_counter() - p.clock.t
        data = data.reshape(-1) if data.ndim > 1 else data
        state.frames += data.numel()
        transitions = data.select(*TRANSITION_KEYS)
        p.buffer.extend(transitions)
        p.checkpoints.add(transitions)
        n = p.env.batch_size[0]
        if p.mcap is not None:
            p.mcap.log_rollout(data.reshape(n, -1), "train", info={"frames": state.frames})
        state.episodes += p.stats.add_batch(
            data["next", "reward"].reshape(n, -1),
            data["next", "done"].reshape(n, -1),
            data["next", "outcome"].reshape(n, -1),
            Outcome.SUCCESS,
        )
        check_finite(state, {"the episode return": p.stats.return_sum})
        if state.frames > state.init_random and len(p.buffer) >= int(cfg.agent.batch_size):
            for _ in range(int(cfg.training.updates_per_batch)):
                losses = p.agent.update(p.buffer)
                state.updates += 1
            state.loss = {"loss/actor": losses["loss_actor"].item(), "loss/value": losses["loss_value"].item()}
            check_finite(state, state.loss)
        p.progress.batch(state, schedule.stage(state).name)
        stop = evaluate_and_keep(cfg, p) if schedule.evaluation_due(state) else None
        if state.done or stop:
            break
        if p.checkpoints.due(state.frames):
            p.clock.lap()
            p.checkpoints.save(cfg, state, p.agent, p.env, p.collector, p.stats, p.mcap)
    t_end = time.perf_counter()
    end_training(cfg, p, stop)
    p.timing["end_training"] = time.perf_counter() - t_end

    # --- finish: the feasible set of the best evaluated policy on the full grid, the artifacts, policy.pt2 last
    return finish(cfg, run, p, t_start)


# ----------------------------------------------------------------------------- the run's steps
@dataclass(frozen=True)
class Checked:
    """A run's config, checked: the scenario and the reward built to check it, and where a resume continues."""

    scenario: Any
    reward: Any
    resume: ResumePoint | None


def check_run(cfg: DictConfig) -> Checked:
    """Every check of a run's config before any work, once a run (:func:`precheck` for the command line,
    :func:`train` for a config it is handed unchecked, e.g. a sweep's trial): every key's type and range
    and the core objects' rules (:func:`~pathrl.validation.validate_cfg`, docs/errors.md), and with
    ``resume`` the run it continues (:func:`~pathrl.checkpoint.check_resume`).

    Raises:
        ConfigError: the first bad key or value, in one line.
    """
    built = validate_cfg(cfg)
    return Checked(built.scenario, built.reward, check_resume(cfg) if cfg.resume else None)


@dataclass
class Parts:
    """What :func:`build` makes for the loop, :func:`evaluate_and_keep` and :func:`finish`."""

    scenario: Any
    schedule: Schedule
    keeper: BestKeeper
    resumed: bool
    device: torch.device
    env: Any
    eval_envs: Any  # n -> an evaluation env (the periodic grid)
    grid_envs: Any  # n -> an evaluation env (the final grid)
    agent: Any
    grid_ratio: Any
    noise: Any
    state: TrainState
    buffer: Any
    stats: EpisodeStats
    checkpoints: Checkpointer
    focus: tuple[float, float]
    log: Any
    mcap: Any
    minutes: CheckpointMinutes
    deadline: float | None
    collector: Any
    progress: Progress
    clock: Clock
    timing: dict[str, float] = field(default_factory=dict)  # seconds by part: the time/*_s metrics of the end


def build(cfg: DictConfig, run: RunDir, checked: Checked, t_start: float) -> Parts:
    """The builders of :mod:`pathrl.build` in order, the state restored on resume (the first write of a
    resumed run discards what came after its checkpoint), the stage's noise and the training clock."""
    from tensordict.nn import TensorDictSequential

    from pathrl.feasible_set import GridPathRatio

    scenario, reward, resume = checked.scenario, checked.reward, checked.resume
    schedule = Schedule.from_config(cfg)
    keeper = BestKeeper.from_config(cfg, scenario)
    saved = None if resume is None else resume.checkpoint
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))
    # TorchRL logs at INFO when the replay buffer's storage is first filled (one coloured line a run, in the
    # console and train.log); its warnings and errors still show
    logging.getLogger("torchrl").setLevel(max(logging.getLogger("torchrl").level, logging.WARNING))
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
    max_minutes = cfg.training.max_minutes
    deadline = None if max_minutes is None else (t_start + 60.0 * float(max_minutes) - state.elapsed_s)
    collector = (
        make_collector(env, explore_policy, cfg, remaining, max(0, state.init_random - state.frames))
        if remaining
        else []
    )
    if saved is not None:
        checkpoints.restore_rollout(saved, env, collector)
    progress = Progress(bool(cfg.logging.progress), state, schedule)
    set_sigma(noise, schedule.stage(state).sigma_deg)
    return Parts(
        scenario, schedule, keeper, resume is not None, device, env, eval_envs, grid_envs, agent, grid_ratio, noise,
        state, buffer, stats, checkpoints, focus, log, mcap, minutes, deadline, collector, progress, Clock(state),
    )  # fmt: skip


def evaluate_and_keep(cfg: DictConfig, p: Parts) -> str | None:
    """The periodic evaluation on the coarse grid (``evaluation.periodic_grid``): log it, keep the best
    policy (``evaluation.keep_best``), aim the training starts at its failures (``training.focus_failures``),
    hand over the stage. Returns why the run stops here (``evaluation.checkpoint_minutes``,
    ``training.max_minutes``), or None (the schedule's own end is ``state.done``)."""
    from pathrl.feasible_set import evaluate_policy

    state, mcap = p.state, p.mcap
    fs = evaluate_policy(p.agent.policy, p.eval_envs, int(cfg.evaluation.periodic_grid), keep_rollout=mcap is not None)
    # training time: collection, updates and the periodic evaluations' rollouts, this one included
    # (their logging, path-ratio metric and the checkpoints not counted)
    elapsed = p.clock.now()
    if mcap is not None:  # summaries and paths; per-step messages with logging.mcap_eval_steps=true
        mcap.log_rollout(fs.rollout, "eval", info={"frames": state.frames}, steps=bool(cfg.logging.mcap_eval_steps))
    p.minutes.save_due(elapsed)  # the best of the evaluations before this one
    ratio = p.grid_ratio(fs)
    state.best = p.keeper.offer(state.best, fs, state.frames, p.agent.policy.state_dict, ratio)
    if p.focus[0] > 0:  # training.focus_failures: later starts near this evaluation's failing grid starts
        p.env.set_focus(fs.starts[~fs.feasible], *p.focus)
    stage = p.schedule.stage(state)
    metrics = periodic_metrics(state, fs, elapsed, stage.sigma_deg) | p.stats.metrics()
    p.log(metrics | {"eval/path_ratio": ratio}, state.frames)
    p.clock.lap(elapsed)
    p.progress.evaluation(state, fs.coverage, elapsed, stage.name)
    message = p.schedule.after_evaluation(state, p.grid_ratio.reachable_coverage(fs), ratio)
    if message:
        p.progress.write(message)
        set_sigma(p.noise, p.schedule.stage(state).sigma_deg)
    if p.minutes.all_saved:
        return f"evaluation.checkpoint_minutes: the last ({p.minutes.last:g} min) is saved"
    if p.deadline is not None and time.perf_counter() >= p.deadline:
        return f"training.max_minutes={cfg.training.max_minutes} reached at frame {state.frames}"
    return None


def end_training(cfg: DictConfig, p: Parts, stop: str | None) -> None:
    """The loop's end: why it stopped (if not by the schedule), the collector shut down, the last checkpoint
    (``state.done``) and the ``evaluation.checkpoint_minutes`` the run ended before."""
    if stop:
        p.progress.write(stop)
    p.progress.close()
    if hasattr(p.collector, "shutdown"):
        p.collector.shutdown()
    p.clock.lap()
    p.state.done = True
    p.checkpoints.save(cfg, p.state, p.agent, p.env, p.collector, p.stats, p.mcap)
    p.minutes.save_rest(p.state.elapsed_s)


def finish(cfg: DictConfig, run: RunDir, p: Parts, t_start: float) -> float:
    """The feasible set of the best evaluated policy on the full grid (``evaluation.grid``): the MCAP grid
    rollout, ``feasible_set.json`` and its figure, the final metrics, ``policy.onnx`` (``logging.onnx``)
    and ``policy.pt2`` last (a run with it is finished); returns ``feasible_area``.

    The program's export (and ``policy.onnx`` from it) and the figure are written by forked processes
    (:class:`~pathrl.run_dir.ForkedWrite`) while this one evaluates the grid and writes its MCAP paths."""
    from pathrl.feasible_set import evaluate_policy

    state, mcap, scenario = p.state, p.mcap, p.scenario
    lap = _Laps(p.timing, "finish/")  # time/finish/<part>_s
    if cfg.get("any_map") is None or cfg.any_map.get("keep") != "last":  # any_map.keep=last: the last networks
        p.agent.policy.load_state_dict(state.best["actor"])
    inline = p.device.type != "cpu"  # a CUDA process does not fork: each part in turn, at its wait
    # policy.pt2's program (not yet under its name), then policy.onnx (logging.onnx; skipped without the onnx
    # extra); the exported programs run on the CPU, whatever cfg.device
    files = run.start_policy_files(p.agent.policy, bool(cfg.logging.onnx), inline=inline)
    examples = int(cfg.evaluation.examples)
    # the figure's process imports matplotlib while the grid is evaluated, then draws what it is sent
    figure = ForkedWrite(
        lambda fs, title: plot_feasible_set(fs, scenario, run.figure_path, examples=examples, title=title),
        run.figure_path,
        inline=inline,
        prepare=import_matplotlib,
    )
    lap("start_export")
    try:
        fs = evaluate_policy(p.agent.policy, p.grid_envs, int(cfg.evaluation.grid), keep_rollout=mcap is not None)
        lap("grid")
        heading = "on" if cfg.env.smart_heading else "off"
        title = f"{scenario.name} / {cfg.reward.name}, smart heading {heading}: coverage {fs.coverage:.1f}%"
        figure.send(replace(fs, rollout=None), title)
        lap("start_figure")
        if mcap is not None:
            mcap.log_rollout(fs.rollout, "grid", info={"frames": state.frames, "best_from_frame": state.best["frames"]})
            mcap.close()
            lap("mcap_grid")
        run.save_feasible_set(fs)
        lap("feasible_set_json")
        figure.wait()  # its RunFault names feasible_set.png
        figure = None
        lap("figure_wait")
        total_s = time.perf_counter() - t_start
        p.log(
            {"eval/final_coverage": fs.coverage, "eval/feasible_area": fs.feasible_area, "time/total_s": total_s},
            state.frames,
        )
        files.wait()  # its RunFault names policy.pt2 or policy.onnx
        files = None
        lap("export_wait")
    finally:
        for job in (figure, files):  # the finish failed or was interrupted: nothing left running
            if job is not None:
                job.cancel()
    p.log({f"time/{k}_s": v for k, v in p.timing.items()}, state.frames)  # docs/metrics.md, "time/"
    run.commit_policy()  # last: a run with policy.pt2 is finished
    print(
        f"feasible set: coverage {fs.coverage:.2f}% ({fs.counts()}), feasible_area {fs.feasible_area:,.0f}; "
        f"best policy from frame {state.best['frames']}; {state.updates} updates; {total_s:.0f} s; "
        f"run dir {run.path}"
    )
    return float(fs.feasible_area)


# ----------------------------------------------------------------------------- the loop's pieces
class _Laps:
    """``timing[prefix + name]`` = the seconds since the previous lap (or since it was made), at each call."""

    def __init__(self, timing: dict[str, float], prefix: str = "") -> None:
        self.timing, self.prefix, self.t = timing, prefix, time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.timing[self.prefix + name] = self.timing.get(self.prefix + name, 0.0) + now - self.t
        self.t = now


def _process_age() -> float | None:
    """Seconds since this process started (Linux: /proc, to 0.01 s), else None."""
    import os

    try:
        with open("/proc/self/stat") as f:
            started = int(f.read().rsplit(")", 1)[1].split()[19]) / os.sysconf("SC_CLK_TCK")
        with open("/proc/uptime") as f:
            return float(f.read().split()[0]) - started
    except (OSError, ValueError, IndexError):
        return None


class Clock:
    """Training time, ``state.elapsed_s``: the collection, the updates and the periodic evaluations'
    rollouts (the logging, the path-ratio metric and the checkpoints between laps not counted)."""

    def __init__(self, state: TrainState) -> None:
        self.state, self.t = state, time.perf_counter()

    def now(self) -> float:
        """The training time so far, this lap included."""
        return self.state.elapsed_s + time.perf_counter() - self.t

    def lap(self, elapsed: float | None = None) -> None:
        """``state.elapsed_s`` = ``elapsed`` (default: :meth:`now`); the next lap starts now."""
        self.state.elapsed_s = self.now() if elapsed is None else elapsed
        self.t = time.perf_counter()


class Progress:
    """The run's progress on stderr (``logging.progress``; false: none).

    On a terminal, a tqdm bar of how the run ends: the last periodic coverage against the coverage that
    ends the training (``training.until_coverage``, else the last stage's ``until_coverage``), or without
    one the frames against the stages' budget; its stage, best coverage and value loss follow each batch.
    Elsewhere (a log file, CI, ``nohup``): one line a periodic evaluation, no carriage returns. The stage
    hand-overs and the stop are lines on stdout either way.

    Examples:
        >>> import io
        >>> from pathrl.schedule import Stage
        >>> schedule = Schedule([Stage("explore", 4096, 5.0), Stage("retrain", 4096, 2.0)], 1024, until_coverage=90)
        >>> log = io.StringIO()  # not a terminal
        >>> progress = Progress(True, TrainState(), schedule, stream=log)
        >>> progress.batch(TrainState(frames=512), "explore")  # nothing between evaluations
        >>> state = TrainState(frames=1024, best={"coverage": 42.5})
        >>> progress.evaluation(state, 42.5, 12.3, "explore")
        >>> progress.evaluation(TrainState(frames=2048, best={"coverage": 42.5}), 40.0, 25.0, "explore")
        >>> print(log.getvalue(), end="")
        train: frame 1,024, coverage 42.5% of 90% (best 42.5%), stage explore, 12 s
        train: frame 2,048, coverage 40.0% of 90% (best 42.5%), stage explore, 25 s
    """

    def __init__(self, on: bool, state: TrainState, schedule: Schedule, stream=None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.on = on
        last = schedule.stages[-1].until_coverage
        self.target = schedule.until_coverage if schedule.until_coverage is not None else last
        self.budget = state.frames + schedule.remaining_frames(state)
        self.frames, self.drawn = state.frames, 0.0
        self.bar = None
        if on and _is_terminal(self.stream):
            from tqdm import tqdm

            if self.target is None:
                self.bar = tqdm(
                    total=self.budget, initial=state.frames, unit="fr", desc="train", file=self.stream,
                    dynamic_ncols=True,
                )  # fmt: skip
            else:
                self.bar = tqdm(
                    total=self.target, initial=max(0.0, state.best.get("coverage", 0.0)), desc="coverage",
                    file=self.stream, dynamic_ncols=True,
                    bar_format="{desc} {n:.1f}% of {total:g}% |{bar}| {elapsed}{postfix}",
                )  # fmt: skip

    def batch(self, state: TrainState, stage: str) -> None:
        """After a collector batch: the terminal bar's frames and postfix, drawn at most every 0.1 s."""
        if self.bar is None:
            return
        self.bar.set_postfix(
            frame=f"{state.frames:,}",
            stage=stage,
            best=f"{state.best['coverage']:.1f}%",
            lv=f"{state.loss['loss/value']:.3g}",
            refresh=False,
        )
        if self.target is None:
            self.bar.update(state.frames - self.frames)  # tqdm draws at most every mininterval (0.1 s)
            self.frames = state.frames
        elif time.monotonic() - self.drawn >= self.bar.mininterval:  # the coverage moves only at evaluations
            self.bar.refresh()
            self.drawn = time.monotonic()

    def evaluation(self, state: TrainState, coverage: float, elapsed: float, stage: str) -> None:
        """After a periodic evaluation of ``coverage`` %: the terminal bar's coverage, or one line."""
        if not self.on:
            return
        if self.bar is not None:
            if self.target is not None:
                self.bar.n = min(float(coverage), self.target)
                self.bar.refresh()
            return
        of = f" of {self.target:g}%" if self.target is not None else ""
        frames = f"{state.frames:,}" + (f" of {self.budget:,}" if self.target is None else "")
        print(
            f"train: frame {frames}, coverage {coverage:.1f}%{of} (best {state.best['coverage']:.1f}%), "
            f"stage {stage}, {elapsed:.0f} s",
            file=self.stream,
            flush=True,
        )

    def write(self, message: str) -> None:
        """A line on stdout (above the bar on a terminal)."""
        if self.bar is not None:
            self.bar.write(message)
        else:
            print(message)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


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
        return train(cfg, run_dir, _CHECKED.pop(_config_key(cfg), None))  # None: not prechecked (a sweep's trial)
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
_MAIN_AT: list[float] = []  # main()'s start: the process's age then, time.perf_counter() (time/import_s)
_EXISTING: set[Path] = set()  # directories that existed before this command (never removed by _discard_stub)
_CHECKED: dict[str | None, Checked] = {}  # each prechecked job's check_run, by _config_key (task() takes it)
_CHECKED_FLAGS = ("-m", "--multirun", "-r", "--run")  # with other flags (--help, --cfg, -cn, ...) Hydra checks


def _existing_ancestors(path: Path) -> set[Path]:
    p = path.resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    return {p}


_compose = compose_train  # the config with its hydra node (pathrl.early: the command line's first check uses it)


def _check_job(overrides: list[str], what: str = "", multirun: bool = False) -> DictConfig:
    """Compose one job's config, check it (:func:`check_run`, kept for the job's :func:`train`), and check
    where its run directory goes (a multirun's jobs go under ``hydra.sweep.dir``, checked by :func:`precheck`)."""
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
        checked = check_run(cfg)
        if cfg.resume and not multirun:  # before Hydra appends to its train.log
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
        RunDir(run_dir).check_writable("hydra.run.dir")
        if run_dir.is_dir():  # after the write check: a directory that cannot take a file gets no .lock
            _lock(run_dir, "hydra.run.dir")
        _EXISTING.update(_existing_ancestors(run_dir))
    _CHECKED[_config_key(cfg)] = checked  # the task's train() uses it: the job is not checked twice
    return hydra_node


def _config_key(cfg: DictConfig) -> str | None:
    """The resolved config as YAML: the job :func:`task` runs is the one :func:`precheck` checked if equal."""
    from omegaconf import OmegaConf

    try:
        return OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # an unresolvable config was not prechecked: train() checks it and names the key
        return None


_LOCK_BEFORE: set[Path] = set()  # run directories whose .lock file existed before this command


def _lock(run_dir: Path, key: str) -> None:
    """The run directory's lock (pathrl.lock), taken before Hydra writes into it and held until train() ends."""
    if (run_dir / ".lock").exists():
        _LOCK_BEFORE.add(run_dir.resolve())
    lock_run(run_dir, key)


def _refuse_runs(hydra_node, sweep_dir: Path, n_jobs: int) -> None:
    """A multirun's job directories (``<hydra.sweep.dir>/<job number>``) hold no run, before Hydra writes."""
    from omegaconf import OmegaConf

    subdir = OmegaConf.to_container(hydra_node.sweep, resolve=False).get("subdir")
    if subdir != "${hydra.job.num}" or not sweep_dir.is_dir():
        return
    for i in range(n_jobs):
        mark = holds_run(sweep_dir / str(i))
        if mark is not None:
            raise ConfigError(
                f"hydra.sweep.dir={sweep_dir}: job {i}'s directory {sweep_dir / str(i)} holds a run already "
                f"({mark}); choose another hydra.sweep.dir"
            )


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
        raise sweep_without_multirun(sweeps[0])
    if not multirun:
        _check_job(words)
        return
    sweeper = next((o.value() for o in parsed if o.get_key_element() == "hydra/sweeper"), "basic")
    if sweeper != "basic":  # pathrl's sweeper (optuna): the composition; trials are validated one by one
        hydra_node = _compose([o.input_line for o in parsed if not o.is_sweep_override()]).hydra
        from pathrl.sweep.storage import check_storage_key

        check_storage_key(hydra_node.sweeper)  # no literal password, an unset variable: before Hydra resolves it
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
        _refuse_runs(hydra_node, sweep_dir, len(jobs))
        check_writable(sweep_dir, "hydra.sweep.dir")
        _EXISTING.update(_existing_ancestors(sweep_dir))


def main() -> None:
    """``python -m pathrl.train [-m] [OVERRIDES]``: :func:`precheck`, then the Hydra :func:`task`.

    ``error: ...`` in one line on stderr: exit status 2 for bad input, 1 for a fault met while running;
    ``PATHRL_TRACEBACK=1`` or ``HYDRA_FULL_ERROR=1`` shows the traceback instead (docs/errors.md).
    """
    age = _process_age()
    if age is not None:
        _MAIN_AT[:] = [age, time.perf_counter()]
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


def _exit_now() -> None:
    """The command's end without the interpreter's teardown of torch's and TorchRL's modules (2-5 s of one core
    on a loaded 2-core machine, measured by benchmarks/fixed_cost.py): the exit handlers run (logging's, the
    MCAP log's), the streams are flushed, then ``os._exit(0)``. Not while another thread runs (it would be cut)."""
    import atexit
    import os
    import threading

    if threading.active_count() > 1:
        return
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):  # no stream, a closed one
            pass
    os._exit(0)


if __name__ == "__main__":
    main()
    _exit_now()  # main() returned: the command succeeded (its errors exit through sys.exit)
