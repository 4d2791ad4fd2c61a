"""Time of :mod:`pathrl.plan` (the env's dynamics in plain tensors) against :func:`pathrl.feasible_set.fly`
through the TorchRL env (``EnvBase``), for 1 start and for 201 starts (200 random ones and (400, 400)).

For each method: the wall time of one batched rollout (median over ``repeats``), the policy decisions of
the loop (its time steps: both stop when the last path ends, so the counts agree), the time per decision
and per path. ``plan`` is timed on ``Planner.rollout`` (the loop alone) and on the whole call (with the
exact optimum of every start from the tangent graph); ``fly`` on the rollout alone, its env built once
beforehand (the build is printed apart). ``plan backend=onnx`` runs ``policy.onnx`` with onnxruntime
(exported into a temporary copy of the run from the checkpoint's best actor; the run is only read).

Usage::

    .venv/bin/python benchmarks/plan_timing.py [run=<run dir>] [repeats=5] [seed=0]

Without ``run=`` a smoke run is trained first (``debug=smoke``, seconds) in a temporary directory.
One torch thread and one onnxruntime thread.
"""

from __future__ import annotations

import importlib.metadata
import math
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf

from pathrl.build import make_env, make_eval_env, make_reward, make_scenario
from pathrl.cli import Arg, parse
from pathrl.feasible_set import fly
from pathrl.plan import Planner
from pathrl.run_dir import RunDir


def smoke_run(where: Path) -> Path:
    from pathrl.config import compose
    from pathrl.train import train

    cfg = compose(["debug=smoke", "logging.mcap=false"])
    train(cfg, where)
    (where / ".hydra").mkdir(exist_ok=True)
    OmegaConf.save(cfg, where / ".hydra" / "config.yaml")
    return where


def best_actor(run: Path) -> torch.nn.Module:
    """The ``PolicyNet`` of ``run``'s checkpoint's best policy (what ``policy.pt2`` holds), in eval mode."""
    from pathrl.agents import feature_kwargs, make_actor

    rd = RunDir(run)
    cfg = rd.load_config()
    sc = make_scenario(cfg)
    env = make_env(cfg, sc, make_reward(cfg, sc), num_envs=1)
    net = make_actor(env, list(cfg.agent.hidden), **feature_kwargs(cfg.agent)).module  # as train() built it
    net.load_state_dict(rd.load_checkpoint()["best"]["actor"])
    return net.eval()


def with_onnx(run: Path, where: Path) -> Path | None:
    """A copy of ``run``'s config and policy with ``policy.onnx`` of its checkpoint's best actor (None: no extra)."""
    from pathrl.export import export_onnx, onnx_available

    if not onnx_available():
        return None
    rd = RunDir(run)
    (where / ".hydra").mkdir(parents=True, exist_ok=True)
    shutil.copy(rd.config_path, where / ".hydra" / "config.yaml")
    shutil.copy(rd.policy_path, where / "policy.pt2")
    shutil.copy(rd.feasible_set_path, where / "feasible_set.json")
    export_onnx(best_actor(run), where / "policy.onnx")
    return where


def interleaved(fns: dict, repeats: int) -> tuple[dict, dict]:
    """Median wall time of each function, the functions taking turns (the machine's load falls on all alike)."""
    out = {name: fn() for name, fn in fns.items()}  # warm-up
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t = time.perf_counter()
            out[name] = fn()
            times[name].append(time.perf_counter() - t)
    return {name: statistics.median(v) for name, v in times.items()}, out


@torch.no_grad()
def time_case(starts: torch.Tensor, planners: dict, policy, env, repeats: int) -> None:
    """Print one block of the table: every method from ``starts``."""
    n = starts.shape[0]
    obs = torch.cat((starts, torch.zeros(n, 2)), 1)
    fns = {name: (lambda p=planner: p.rollout(starts)) for name, planner in planners.items()}
    fns["fly (EnvBase)"] = lambda: fly(policy, env, starts)
    fns["plan() with optimum"] = lambda: planners["plan (torch)"](starts)
    fns["policy.pt2 alone"] = lambda: policy(obs)
    if "plan (onnx)" in planners:
        fns["policy.onnx alone"] = lambda: planners["plan (onnx)"].policy(obs)
    sec, out = interleaved(fns, repeats)
    codes, steps, _, _, decisions = out["plan (torch)"]
    outcome, fly_steps, *_ = out["fly (EnvBase)"]
    assert outcome.tolist() == codes.tolist() and fly_steps.tolist() == steps.tolist()
    assert int(fly_steps.max()) == decisions  # both loops stop when the last path ends
    for name, s in sec.items():
        k = 1 if name.endswith("alone") else decisions
        per_path = s / n * 1e3 if k > 1 else math.nan
        print(f"{n:4d} {name:<24} {k:9d} {s * 1e3:11.2f} {s / k * 1e6:12.1f} {per_path:9.3f}")
    print(f"     fly / plan (torch): {sec['fly (EnvBase)'] / sec['plan (torch)']:.2f} x")


def main(argv=None) -> None:
    args, _ = parse(
        sys.argv[1:] if argv is None else argv,
        [
            Arg("run", str, None, "a finished run (default: train a smoke run)"),
            Arg("repeats", int, 5, "timed repeats (median)"),
            Arg("seed", int, 0, "seed of the starts"),
        ],
        tool="plan_timing",
    )
    torch.set_num_threads(1)
    tmp = Path(tempfile.mkdtemp(prefix="plan_timing_"))
    try:
        run = Path(args["run"]) if args["run"] else smoke_run(tmp / "smoke")
        rd = RunDir(run)
        cfg = rd.load_config()
        sc = make_scenario(cfg)
        reward = make_reward(cfg, sc)
        policy = rd.load_policy()
        planners = {"plan (torch)": Planner.from_run(rd)}
        onnx_run = with_onnx(run, tmp / "onnx")
        if onnx_run is not None:
            planners["plan (onnx)"] = Planner.from_run(onnx_run, backend="onnx", threads=1)
        ort = importlib.metadata.version("onnxruntime") if onnx_run is not None else "not installed"
        print(
            f"python {platform.python_version()}, torch {torch.__version__}, onnxruntime {ort}, "
            f"{platform.machine()}, 1 thread; run {run} "
            f"(hidden {list(cfg.agent.hidden)}, max_steps {cfg.env.max_steps}); median of {args['repeats']}"
        )
        random = sc.sample_free_starts(200, torch.Generator().manual_seed(args["seed"]))
        cases = (torch.tensor([[400.0, 400.0]]), torch.cat((torch.tensor([[400.0, 400.0]]), random)))
        print(f"{'N':>4} {'method':<24} {'decisions':>9} {'ms/rollout':>11} {'us/decision':>12} {'ms/path':>9}")
        for starts in cases:
            time_case(
                starts, planners, policy, make_eval_env(cfg, sc, reward, num_envs=starts.shape[0]), args["repeats"]
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
