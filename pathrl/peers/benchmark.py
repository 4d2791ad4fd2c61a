"""Benchmarks against the tools users would pick instead.

    python -m pathrl.bench peers minutes=1,3,6,10 seeds=0,1,2 jobs=2
    python -m pathrl.bench peers quick=true                 # a few seconds a method (the test)
    python -m pathrl.bench peers methods=sb3-td3,pathrl-td3 seeds=0 scenario.goal_radius=25

``peers`` trains pathrl's DDPG and TD3 (``pathrl.train``) and Stable-Baselines3's DDPG
and TD3 (on :class:`pathrl.peers.sb3_env.PathPlanningVecEnv`, pathrl's own batched env)
from one composed Hydra config, so that all four see the same world, reward,
observation scaling, action bound, networks, learning rates, batch, buffer, noise
stages, update ratio and seed (config overrides, ``a.b=value``, apply to all four).

Every method gets the same model selection and stage rules, pathrl's own objects
(:class:`pathrl.schedule.Schedule`, :class:`~pathrl.schedule.BestKeeper`,
:class:`~pathrl.schedule.CheckpointMinutes`): a deterministic evaluation on the coarse grid
(``evaluation.periodic_grid``) every ``evaluation.every_frames`` frames keeps the best policy
so far by ``evaluation.keep_best`` (ties go to the newer one). At each wall-clock
checkpoint (``minutes``, and every ``every`` minutes for the time-to-coverage
columns) the best policy so far is saved; training time is the run's clock (collection,
updates and the periodic evaluations' rollouts). The last noise stage has no frame budget: a run
ends at the last checkpoint, or earlier when a periodic evaluation reaches that stage's ``until_coverage`` (the best
policy then stands for the later checkpoints). After training,
each saved policy is evaluated on the feasible-set grid (``grid``, default
``evaluation.grid``), outside the clock.

Each (method, seed) runs in its own process (``python -m pathrl.bench run ...``),
at most ``jobs`` at a time, with ``threads`` torch threads. Outputs under
``out``: ``<method>_s<seed>/`` (pathrl's run directory, or SB3's), its
``result.json``, ``results.csv`` (one row per method, seed and checkpoint),
``summary.md`` (the table, the machine load and the command).
"""

from __future__ import annotations

import csv
import json
import math
import os
import shlex
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import torch

from pathrl.cli import Arg, boolean, parse, positive_int, usage, wants_help
from pathrl.errors import ConfigError, one_line_errors

__all__ = [
    "METHODS",
    "bench_cfg",
    "checkpoint_minutes",
    "run_method",
    "time_to",
    "frames_to",
    "summarize",
    "markdown_table",
]

from pathrl.peers.setup import LONG_STAGE, METHODS, bench_cfg, two_learning_rates  # noqa: F401 (the API)


def checkpoint_minutes(minutes, every: float | None) -> list[float]:
    """The reported ``minutes`` plus every ``every`` minutes up to the last (for time-to-coverage)."""
    out = {round(float(m), 6) for m in minutes}
    if every:
        k = 1
        while k * every < max(out) - 1e-9:
            out.add(round(k * every, 6))
            k += 1
    return sorted(out)


# ----------------------------------------------------------------------------- one run
def _evaluate(cfg, policy, grid: int):
    """The feasible set of ``policy`` on a ``grid``, in the evaluation env every pathrl tool uses."""
    from pathrl.build import eval_env_factory, make_reward, make_scenario
    from pathrl.feasible_set import evaluate_feasible_set

    scenario = make_scenario(cfg)
    with torch.no_grad():
        return evaluate_feasible_set(
            policy, eval_env_factory(cfg, scenario, make_reward(cfg, scenario)), grid=grid, keep_paths=False
        )


def _run_pathrl(cfg, run_dir: Path, minutes: list[float]) -> dict:
    from omegaconf import open_dict

    from pathrl.agents import feature_kwargs, make_actor
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.run_dir import RunDir
    from pathrl.train import train

    with open_dict(cfg):
        cfg.evaluation.checkpoint_minutes = list(minutes)
    train(cfg, run_dir)
    run = RunDir(run_dir)
    last = run.load_checkpoint()
    scenario = make_scenario(cfg)
    env = make_env(cfg, scenario, make_reward(cfg, scenario), num_envs=1)
    # the PolicyNet that train() built
    net = make_actor(env, list(cfg.agent.hidden), **feature_kwargs(cfg.agent)).module.eval()
    checkpoints = []
    for m in minutes:
        st = run.load_best_at(m)
        checkpoints.append(
            {
                "minutes": m,
                "actor": st["best"]["actor"],
                "coarse_best": st["best"]["coverage"],
                "policy_frames": st["best"]["frames"],
                "frames": st["counters"]["frames"],
                "updates": st["counters"]["updates"],
                "elapsed_s": st["saved_at_elapsed_s"],
            }
        )

    def policy_of(state):
        net.load_state_dict(state)
        return net

    c = last["counters"]
    return {
        "checkpoints": checkpoints,
        "policy_of": policy_of,
        "frames": c["frames"],
        "updates": c["updates"],
        "elapsed_s": c["elapsed_s"],
    }


def _batch_gaussian_noise(n: int, sigma: float):
    """SB3 action noise for all ``n`` envs in one draw, in SB3's [-1, 1] action units.

    A ``VectorizedActionNoise`` (else SB3 wraps it in one, with one generator call per env);
    Gaussian noise has no state to reset. ``.sigma`` may be changed between draws.
    """
    import numpy as np
    from stable_baselines3.common.noise import VectorizedActionNoise

    class BatchGaussianNoise(VectorizedActionNoise):
        def __init__(self) -> None:  # no per-env copies
            self.n_envs, self.sigma = n, float(sigma)

        def __call__(self):
            return np.random.normal(0.0, self.sigma, size=(self.n_envs, 1)).astype(np.float32)

        def reset(self, indices=None) -> None:
            pass

        def __repr__(self) -> str:
            return f"BatchGaussianNoise(n_envs={self.n_envs}, sigma={self.sigma})"

    return BatchGaussianNoise()


def check_sb3_cfg(cfg) -> None:
    """What SB3's DDPG and TD3 cannot take from a pathrl config: a :class:`ConfigError` naming the key."""
    if cfg.agent.loss_function != "l2":
        raise ConfigError(f"agent.loss_function: SB3's critic loss is l2, got {cfg.agent.loss_function!r}")


def _run_sb3(cfg, run_dir: Path, minutes: list[float], algo: str) -> dict:
    from stable_baselines3 import DDPG, TD3
    from stable_baselines3.common.callbacks import BaseCallback

    from pathrl.agents import feature_kwargs
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.peers.sb3_env import PathPlanningVecEnv, sb3_policy_kwargs
    from pathrl.schedule import BestKeeper, CheckpointMinutes, Schedule, TrainState

    torch.set_num_threads(int(cfg.threads))
    a, t = cfg.agent, cfg.training
    check_sb3_cfg(cfg)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    env = make_env(cfg, scenario, reward)
    n = int(env.batch_size[0])
    max_turn_deg = float(cfg.env.max_turn_deg)
    schedule = Schedule.from_config(cfg)
    keeper = BestKeeper.from_config(cfg, scenario)
    noise = _batch_gaussian_noise(n, schedule.stages[0].sigma_deg / max_turn_deg)
    common = dict(
        learning_rate=float(a.actor_lr),
        buffer_size=int(t.buffer_size),
        learning_starts=int(t.init_random_frames),
        batch_size=int(a.batch_size),
        tau=float(a.tau),
        gamma=float(a.gamma),
        train_freq=(int(t.frames_per_batch) // n, "step"),
        gradient_steps=int(t.updates_per_batch),
        action_noise=noise,
        policy_kwargs=sb3_policy_kwargs(env, list(a.hidden), **feature_kwargs(a)),
        seed=int(cfg.seed),
        device="cpu",
    )
    venv = PathPlanningVecEnv(env)
    algorithm = two_learning_rates(TD3 if algo == "td3" else DDPG, float(a.actor_lr), float(a.critic_lr))
    if algo == "td3":
        model = algorithm(
            "MlpPolicy",
            venv,
            policy_delay=int(a.policy_delay),
            target_policy_noise=float(a.policy_noise_deg) / max_turn_deg,
            target_noise_clip=float(a.noise_clip_deg) / max_turn_deg,
            **common,
        )
    else:
        model = algorithm("MlpPolicy", venv, **common)
    max_turn = env.max_turn

    def policy(obs):
        return model.actor(obs) * max_turn

    history = []
    checkpoints = []

    class Checkpoints(BaseCallback):
        """pathrl's loop rules for SB3: after a batch's updates, the schedule's evaluation, the keeper's
        best policy, the stage hand-over (the noise sigma) and the wall-clock checkpoints."""

        def _on_training_start(self) -> None:
            self.t_loop = time.perf_counter()
            self.state = TrainState(best=BestKeeper.initial(model.actor.state_dict()))
            schedule.start(self.state)
            self.minutes = CheckpointMinutes(minutes, 0.0, self._save)
            self.stop = False

        def _save(self, m: float, elapsed: float) -> None:
            best = self.state.best
            checkpoints.append(
                {
                    "minutes": m,
                    "actor": best["actor"],
                    "coarse_best": best["coverage"],
                    "policy_frames": best["frames"],
                    "frames": int(model.num_timesteps),
                    "updates": int(model._n_updates),
                    "elapsed_s": elapsed,
                }
            )

        def _on_rollout_start(self) -> None:  # after the previous batch's gradient steps
            st = self.state
            st.frames, st.updates = int(model.num_timesteps), int(model._n_updates)
            if st.frames == 0 or not schedule.evaluation_due(st):
                return
            # the evaluation pathrl's runs get (same grid, same env seed), counted in the training time as theirs
            fs = _evaluate(cfg, policy, int(cfg.evaluation.periodic_grid))
            st.elapsed_s += time.perf_counter() - self.t_loop
            self.minutes.save_due(st.elapsed_s)  # the best of the evaluations before this one
            st.best = keeper.offer(st.best, fs, st.frames, model.actor.state_dict)
            history.append(
                {"frames": st.frames, "elapsed_s": st.elapsed_s, "coverage": fs.coverage, "updates": st.updates}
            )
            if schedule.after_evaluation(st, fs.coverage) and not st.done:
                noise.sigma = schedule.stage(st).sigma_deg / max_turn_deg
            self.stop = st.done or self.minutes.all_saved
            self.t_loop = time.perf_counter()

        def _on_step(self) -> bool:
            return not self.stop

    cb = Checkpoints()
    model.learn(total_timesteps=sum(s.frames for s in schedule.stages), callback=cb)
    cb.minutes.save_rest(cb.state.elapsed_s)  # training ended before these minutes: its final best stands for them
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "history.json").write_text(json.dumps(history))

    def policy_of(state):
        model.actor.load_state_dict(state)
        return policy

    return {
        "checkpoints": checkpoints,
        "policy_of": policy_of,
        "frames": int(model.num_timesteps),
        "updates": int(model._n_updates),
        "elapsed_s": cb.state.elapsed_s,
    }


def run_method(
    method: str, seed: int, out: Path, minutes: list[float], grid: int | None = None, overrides=(), quick: bool = False
) -> dict:
    """Train one method on one seed with checkpoints at ``minutes``; evaluate them; write ``result.json``."""
    cfg = bench_cfg(method, seed, overrides, quick)
    torch.set_num_threads(int(cfg.threads))
    run_dir = Path(out) / f"{method}_s{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    lib, algo = method.split("-", 1)
    res = _run_pathrl(cfg, run_dir, minutes) if lib == "pathrl" else _run_sb3(cfg, run_dir, minutes, algo)
    grid = int(grid or cfg.evaluation.grid)
    rows = []
    for c in res["checkpoints"]:
        cov = _evaluate(cfg, res["policy_of"](c["actor"]), grid).coverage
        rows.append({k: v for k, v in c.items() if k != "actor"} | {"coverage": cov})
    elapsed = max(res["elapsed_s"], 1e-9)
    result = {
        "method": method,
        "seed": seed,
        "grid": grid,
        "checkpoints": rows,
        "frames": res["frames"],
        "updates": res["updates"],
        "elapsed_s": res["elapsed_s"],
        "updates_per_s": res["updates"] / elapsed,
        "frames_per_s": res["frames"] / elapsed,
        "load_start": load0,
        "load_end": os.getloadavg(),
        "overrides": list(overrides),
        "quick": quick,
    }
    (run_dir / "result.json").write_text(json.dumps(result, indent=1))
    return result


# ----------------------------------------------------------------------------- the table
def _first_reaching(result: dict, level: float) -> dict | None:
    """The first checkpoint whose reported (best-so-far) policy reaches ``level`` % on the grid."""
    return next((c for c in result["checkpoints"] if c["coverage"] >= level - 1e-9), None)


def time_to(result: dict, level: float) -> float | None:
    """Minutes until the reported (best-so-far) policy first reaches ``level`` % on the grid, or None."""
    c = _first_reaching(result, level)
    return None if c is None else c["minutes"]


def frames_to(result: dict, level: float) -> int | None:
    """Frames collected when the policy reported at the first checkpoint reaching ``level`` % was
    snapshotted (its periodic evaluation), or None. With one config for every method (same frames
    per gradient step) this compares learning per update, apart from updates per second."""
    c = _first_reaching(result, level)
    return None if c is None else c.get("policy_frames")


def summarize(results: list[dict], minutes: list[float]) -> list[dict]:
    """One row per method and seed, then a median row per method."""
    rows = []
    for method in METHODS:
        mine = sorted((r for r in results if r["method"] == method), key=lambda r: r["seed"])
        if not mine:
            continue
        for r in mine:
            cov = {c["minutes"]: c["coverage"] for c in r["checkpoints"]}
            rows.append(
                {
                    "method": method,
                    "seed": str(r["seed"]),
                    **{m: cov.get(m) for m in minutes},
                    "t95": time_to(r, 95.0),
                    "t99": time_to(r, 99.0),
                    "f99": frames_to(r, 99.0),
                    "updates_per_s": r["updates_per_s"],
                    "frames_per_s": r["frames_per_s"],
                }
            )
        if len(mine) > 1:
            seeds = rows[-len(mine) :]
            med = {"method": method, "seed": "median"}
            for k in [*minutes, "updates_per_s", "frames_per_s"]:
                vals = [s[k] for s in seeds if s[k] is not None]
                med[k] = statistics.median(vals) if vals else None
            for k in ("t95", "t99", "f99"):  # a seed that never got there counts as infinitely late
                vals = [math.inf if s[k] is None else s[k] for s in seeds]
                m = statistics.median(vals)
                med[k] = None if math.isinf(m) else m
            rows.append(med)
    return rows


def markdown_table(rows: list[dict], minutes: list[float], last: float) -> str:
    def cov(v):
        return "—" if v is None else f"{v:.1f}"

    def tt(v):
        return f"> {last:g}" if v is None else f"{v:g}"

    def kf(v):
        return "—" if v is None else f"{v / 1000:.0f}"

    head = [
        "method",
        "seed",
        *[f"{m:g} min" for m in minutes],
        "t95 (min)",
        "t99 (min)",
        "k-frames to 99 %",
        "updates/s",
        "env steps/s",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            r["method"],
            r["seed"],
            *[cov(r[m]) for m in minutes],
            tt(r["t95"]),
            tt(r["t99"]),
            kf(r.get("f99")),
            "—" if r["updates_per_s"] is None else f"{r['updates_per_s']:.0f}",
            "—" if r["frames_per_s"] is None else f"{r['frames_per_s']:.0f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the CLI
def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def peers(args) -> list[dict]:
    """Run every (method, seed) in its own process, at most ``args.jobs`` at once; write the table."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    methods = args.methods
    for m in methods:
        if m.startswith("sb3"):
            try:
                import stable_baselines3  # noqa: F401
            except ImportError:
                raise ConfigError("methods: sb3 methods need the bench extra: pip install -e .[bench]") from None
    seeds = args.seeds
    minutes = sorted(args.minutes)
    every = args.every
    # pathrl's and SB3's runs of one algorithm and seed run side by side: the same machine load
    jobs = [(m, s) for s in seeds for m in sorted(methods, key=lambda m: (m.split("-", 1)[1], m))]
    loads, stop = [], threading.Event()

    def sample_load():
        while not stop.is_set():
            loads.append(os.getloadavg()[0])
            stop.wait(10.0)

    sampler = threading.Thread(target=sample_load, daemon=True)
    sampler.start()
    uptime0 = _uptime()
    t0 = time.time()
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    running: list[tuple[subprocess.Popen, str, int]] = []
    results = []
    while jobs or running:
        while jobs and len(running) < args.jobs:
            m, s = jobs.pop(0)
            cmd = [
                sys.executable,
                "-m",
                "pathrl.bench",
                "run",
                f"method={m}",
                f"seed={s}",
                f"out={out}",
                "minutes=" + ",".join(f"{v:g}" for v in checkpoint_minutes(minutes, every)),
                f"grid={args.grid or ''}",
                f"quick={args.quick}",
                *args.overrides,
            ]
            log = open(out / f"{m}_s{s}.log", "w")
            running.append((subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env), m, s))
            print(f"started {m} seed {s}", flush=True)
        time.sleep(0.5)
        for item in list(running):
            proc, m, s = item
            if proc.poll() is not None:
                running.remove(item)
                path = out / f"{m}_s{s}" / "result.json"
                if proc.returncode or not path.is_file():
                    print(f"{m} seed {s} failed (exit {proc.returncode}); see {out / f'{m}_s{s}.log'}", flush=True)
                else:
                    results.append(json.loads(path.read_text()))
                    print(f"done {m} seed {s}", flush=True)
    stop.set()
    wall = time.time() - t0
    write_outputs(out, results, minutes, every, loads, uptime0, _uptime(), wall, args.command)
    print((out / "summary.md").read_text())
    return results


def write_outputs(out: Path, results, minutes, every, loads, uptime0, uptime1, wall, command) -> None:
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "method",
                "seed",
                "minutes",
                "coverage",
                "coarse_best",
                "policy_frames",
                "frames",
                "updates",
                "elapsed_s",
                "updates_per_s",
                "frames_per_s",
                "grid",
            ]
        )
        for r in sorted(results, key=lambda r: (r["method"], r["seed"])):
            for c in r["checkpoints"]:
                w.writerow(
                    [
                        r["method"],
                        r["seed"],
                        c["minutes"],
                        f"{c['coverage']:.3f}",
                        f"{c['coarse_best']:.3f}",
                        c.get("policy_frames", ""),
                        c["frames"],
                        c["updates"],
                        f"{c['elapsed_s']:.1f}",
                        f"{r['updates_per_s']:.1f}",
                        f"{r['frames_per_s']:.1f}",
                        r["grid"],
                    ]
                )
    rows = summarize(results, minutes)
    grids = sorted({r["grid"] for r in results})
    text = [
        f"Coverage (%) of the best-so-far policy on the {'/'.join(f'{g}x{g}' for g in grids)} feasible-set grid at "
        f"each wall-clock checkpoint (training time: collection, updates and the periodic evaluations); t95/t99: "
        f"the first checkpoint (every {every:g} min) at which it reaches 95/99%.",
        "",
        markdown_table(rows, minutes, max(minutes)),
        "",
        f"Machine load (1-min load average, sampled every 10 s): mean {statistics.mean(loads):.2f}, "
        f"max {max(loads):.2f} on {os.cpu_count()} cores."
        if loads
        else "Machine load: not sampled.",
        f"`uptime` before: {uptime0}",
        f"`uptime` after:  {uptime1}",
        f"Wall time {wall / 60:.1f} min. Command: `{command}`",
    ]
    (out / "summary.md").write_text("\n".join(text) + "\n")


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        la = os.getloadavg()
        return f"load average: {la[0]:.2f}, {la[1]:.2f}, {la[2]:.2f}"


def _methods(text: str) -> list[str]:
    """a comma-separated list of pathrl-ddpg, pathrl-td3, sb3-ddpg, sb3-td3"""
    out = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in out if m not in METHODS]
    if bad or not out:
        raise ValueError(f"{bad[0] if bad else text!r} is not one of {', '.join(METHODS)}")
    return out


def _seeds(text: str) -> list[int]:
    """a comma-separated list of integers >= 0"""
    out = [int(v) for v in text.split(",") if v.strip()]
    if not out or min(out) < 0:
        raise ValueError(text)
    return out


def _seed(text: str) -> int:
    """an integer >= 0"""
    v = int(text)
    if v < 0:
        raise ValueError(text)
    return v


def _positive_float(text: str) -> float:
    """a number > 0"""
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(text)
    return v


def _positive_floats(text: str) -> list[float]:
    """a comma-separated list of positive numbers"""
    out = _floats(text)
    if not out or any(not (math.isfinite(v) and v > 0) for v in out):
        raise ValueError(text)
    return out


def _optional_int(text: str) -> int | None:
    """an integer >= 2, or empty"""
    if text in ("", "None", "null"):
        return None
    v = int(text)
    if v < 2:
        raise ValueError(text)
    return v


PEERS_ARGS = (
    Arg("methods", _methods, list(METHODS), "methods, comma-separated"),
    Arg("seeds", _seeds, [0, 1, 2], "seeds, comma-separated"),
    Arg("minutes", _positive_floats, None, "reported checkpoints (default 1,3,6,10; quick: 0.05,0.1)"),
    Arg("every", _positive_float, None, "checkpoint spacing for t95/t99 (default 0.5 min)"),
    Arg("grid", _optional_int, None, "feasible-set grid (default evaluation.grid)"),
    Arg("jobs", positive_int, 2, "runs at once"),
    Arg("out", str, None, "output directory (default logs/bench/peers_<time>)"),
    Arg("quick", boolean, False, "debug=smoke config and seconds-long runs"),
)
RUN_ARGS = (
    Arg("method", lambda v: _methods(v)[0], help="one method"),
    Arg("seed", _seed, help="the seed"),
    Arg("minutes", _positive_floats, help="checkpoints"),
    Arg("grid", _optional_int, None, "feasible-set grid"),
    Arg("out", str, help="output directory"),
    Arg("quick", boolean, False, "debug=smoke"),
)


def _algos(text: str) -> list[str]:
    """td3 and/or ddpg, comma-separated"""
    out = [v.strip() for v in text.split(",") if v.strip()]
    if not out or any(v not in ("td3", "ddpg") for v in out):
        raise ValueError(text)
    return out


UPDATES_ARGS = (
    Arg("algos", _algos, ["td3", "ddpg"], "td3 and/or ddpg, comma-separated"),
    Arg("seconds", _positive_float, 6.0, "seconds a method, split over rounds"),
    Arg("rounds", positive_int, 6, "rounds (the methods take turns in each)"),
    Arg("fill", positive_int, 20_000, "transitions in the replay buffers"),
    Arg("torchrl_losses", boolean, False, "also pathrl's update with TorchRL's own loss methods"),
)


def _updates(argv) -> None:
    """``python -m pathrl.bench updates``: :mod:`pathrl.peers.updates`."""
    from pathrl.peers import updates

    if wants_help(argv):
        print(updates.__doc__)
        print(usage("pathrl.bench updates", UPDATES_ARGS))
        return
    values, overrides = parse(argv, UPDATES_ARGS, tool="pathrl.bench updates", overrides=True)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ConfigError("pathrl.bench updates: needs the bench extra: pip install -e .[bench]") from None
    _check_configs([f"pathrl-{a}" for a in values["algos"]], 0, overrides, False, ".")
    loads = os.getloadavg()
    updaters = updates.build_updaters(
        values["algos"], overrides, values["fill"], torchrl_losses=values["torchrl_losses"]
    )
    rates = updates.measure_updates(updaters, values["seconds"], values["rounds"])
    print(updates.updates_table(rates))
    print(
        f"\n1-min load average {loads[0]:.2f} before, {os.getloadavg()[0]:.2f} after; "
        f"torch threads {torch.get_num_threads()}"
    )


def _check_configs(methods, seed: int, overrides, quick: bool, out) -> None:
    """Before any run starts: every method's composed config with the overrides, validated as a run would
    validate it (docs/errors.md), and a writable ``out``."""
    from pathrl.errors import check_writable, from_hydra
    from pathrl.validation import validate_cfg

    for m in methods:
        if m.startswith("sb3"):
            try:
                import stable_baselines3  # noqa: F401
            except ImportError:
                raise ConfigError("methods: sb3 methods need the bench extra: pip install -e .[bench]") from None
        try:
            cfg = bench_cfg(m, seed, overrides, quick)
        except Exception as err:  # Hydra's composition errors: one line naming the key
            converted = from_hydra(err)
            if converted is None:
                raise
            raise converted from None
        validate_cfg(cfg)
        if m.startswith("sb3"):
            check_sb3_cfg(cfg)
    check_writable(Path(out), "out")


@one_line_errors
def main(argv=None) -> None:
    """``python -m pathrl.bench peers key=value ... [config overrides]`` (``run`` is what ``peers`` starts)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    raw = list(argv)
    if "--" in argv:  # the separator of earlier versions before the config overrides: not needed
        argv.remove("--")
    if not argv or wants_help(argv):
        print(__doc__)
        print(usage("pathrl.bench peers", PEERS_ARGS))
        return
    cmd, argv = argv[0], argv[1:]
    if cmd == "run":
        args, overrides = parse(argv, RUN_ARGS, tool="pathrl.bench run", overrides=True)
        _check_configs([args["method"]], args["seed"], overrides, args["quick"], args["out"])
        run_method(
            args["method"], args["seed"], Path(args["out"]), args["minutes"], args["grid"], overrides, args["quick"]
        )
        return
    if cmd == "updates":
        _updates(argv)
        return
    if cmd != "peers":
        raise ConfigError(f"pathrl.bench: {cmd!r} is not a command (peers, updates)")
    values, overrides = parse(argv, PEERS_ARGS, tool="pathrl.bench peers", overrides=True)
    args = SimpleNamespace(**values, overrides=overrides)
    if args.minutes is None:
        args.minutes = [0.05, 0.1] if args.quick else [1.0, 3.0, 6.0, 10.0]
    if args.every is None:
        args.every = 0.05 if args.quick else 0.5
    if args.grid is None and args.quick:
        args.grid = 11
    if args.out is None:
        args.out = time.strftime("logs/bench/peers_%Y-%m-%d_%H-%M-%S")
    _check_configs(args.methods, args.seeds[0], overrides, args.quick, args.out)
    args.command = "python -m pathrl.bench " + " ".join(shlex.quote(a) for a in raw)
    peers(args)


if __name__ == "__main__":
    main()
