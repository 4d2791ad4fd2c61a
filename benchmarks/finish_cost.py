"""What a training run's finish costs after its last evaluation: the serial finish against the forked one.

    python benchmarks/finish_cost.py run=<a finished run> [--rounds 3]

The finish (pathrl/train.py, after the loop): the best policy's feasible set on the full grid, its paths in
the MCAP log, ``feasible_set.json`` and ``.png``, ``policy.onnx`` and ``policy.pt2``. Each variant runs in a
fresh process (as a run's finish does: the ONNX exporter's imports are paid once a process), the two
alternating for ``--rounds`` rounds, into a temporary directory (the run is only read):

* ``before`` (the serial finish): the grid, the log's path messages through ``json.dumps`` of a dict
  per point (the float32 values rounded to 0.01, as then), the figure, ``export_onnx`` of the actor in the
  process, then ``policy.pt2``;
* ``now``: ``policy.pt2``'s program first, ``policy.onnx`` exported from it in a forked process
  (``pathrl.export.start_export_onnx``) while this one evaluates the grid, logs its paths (one template a
  stage and outcome: ``pathrl.mcap.scene.path_update_bytes``) and draws the figure, then waits for it.

Prints each part's seconds (median over rounds) and the finish's wall time per variant.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _old_scene_bytes(ns, lifetime_ns, summary, xy, outcome) -> bytes:
    """The serial finish's ``/scene`` message: ``path_update``'s, the points rounded in their own dtype (float32),
    through ``json.dumps`` of the whole message."""
    import numpy as np

    from pathrl.mcap.scene import path_update
    from pathrl.mcap.schema import JSON

    msg = path_update(ns, lifetime_ns, summary, np.asarray(xy)[:0], outcome)  # the points set once, below
    msg["entities"][0]["lines"][0]["points"] = [{"x": x, "y": y, "z": 0.0} for x, y in np.round(xy, 2).tolist()]
    return json.dumps(msg, **JSON).encode()


def one_finish(run: str, variant: str) -> dict[str, float]:
    """One finish of ``run``'s policy into a temporary directory; seconds by part."""
    import torch

    torch.set_num_threads(1)
    from copy import deepcopy

    from pathrl.build import eval_env_factory, make_agent, make_env, make_mcap_logger, make_reward, make_scenario
    from pathrl.feasible_set import evaluate_policy
    from pathrl.mcap import writer
    from pathrl.plots import plot_feasible_set
    from pathrl.run_dir import RunDir

    src = RunDir(run)
    cfg = src.load_config()
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    env = make_env(cfg, scenario, reward)
    agent = make_agent(cfg.agent, env)
    agent.policy.load_state_dict(torch.export.load(str(src.policy_path)).state_dict)
    grid_envs = eval_env_factory(cfg, scenario, reward, reward_terms=False)
    times: dict[str, float] = {}

    def part(name, fn, *args, **kwargs):
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        times[name] = times.get(name, 0.0) + time.perf_counter() - t
        return out

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = RunDir(Path(tmp))
        mcap = make_mcap_logger(cfg, run_dir.mcap_path, scenario, env)
        if variant == "before":
            writer.path_update_bytes = _old_scene_bytes
        t0 = time.perf_counter()
        job = None
        cpu_policy = deepcopy(agent.policy).cpu()
        if variant == "now":
            from pathrl.export import start_export_onnx

            program = part("policy.pt2 program", run_dir.stage_policy, cpu_policy)
            job = part("start the ONNX process", start_export_onnx, program, run_dir.path / "policy.onnx")
        fs = part("grid evaluation", evaluate_policy, agent.policy, grid_envs, int(cfg.evaluation.grid), True)
        part("MCAP grid paths", mcap.log_rollout, fs.rollout, "grid", info={"frames": 0})
        mcap.close()
        part("feasible_set.json", run_dir.save_feasible_set, fs)
        examples = int(cfg.evaluation.examples)
        part("feasible_set.png", plot_feasible_set, fs, scenario, run_dir.figure_path, "finish_cost", examples)
        if variant == "before":
            from pathrl.export import export_onnx

            part("policy.onnx", export_onnx, cpu_policy, run_dir.path / "policy.onnx")
            part("policy.pt2 program", run_dir.stage_policy, cpu_policy)
        else:
            part("policy.onnx (wait)", job.wait)
        run_dir.commit_policy()
        times["finish (wall)"] = time.perf_counter() - t0
        assert (run_dir.path / "policy.onnx").is_file() and run_dir.policy_path.is_file()
    return times


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", help="run=<a finished run directory>")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--variant", choices=("before", "now"), help="one finish in this process (what the rounds run)")
    args = ap.parse_args()
    run = args.run.removeprefix("run=")
    if args.variant:
        print(json.dumps(one_finish(run, args.variant)))
        return
    results: dict[str, list[dict]] = {"before": [], "now": []}
    for r in range(args.rounds):
        for variant in ("before", "now"):
            out = subprocess.run(
                [sys.executable, __file__, f"run={run}", "--variant", variant],
                capture_output=True,
                text=True,
                check=True,
            )
            results[variant].append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(f"round {r + 1} {variant}: finish {results[variant][-1]['finish (wall)']:.2f} s", flush=True)
    names = list(dict.fromkeys(k for v in results.values() for t in v for k in t))
    print(f"\n| part (median of {args.rounds}, s) | before | now |\n|---|---:|---:|")
    for k in names:
        cells = [f"{statistics.median(t[k] for t in results[v]):.2f}" if k in results[v][0] else "" for v in results]
        print(f"| {k} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
