"""Time from start to the one-line error for bad command-line inputs of ``python -m pathrl.train``,
``python -m pathrl.evaluate`` and ``python -m pathrl.export``.

Each input runs as a fresh process ``--repeats`` times; the table gives the median wall time,
the exit status and the error line, for:

- ``early``: ``python -m pathrl.train ARGS``, where :mod:`pathrl.early` checks the keys before
  torch and TorchRL are imported;
- ``precheck only``: the same :func:`pathrl.train.main` called after a plain ``import pathrl.train``
  (the early check runs only when the module is ``__main__``): the time without the early check,
  with the same error line;

then ``pathrl.evaluate`` and ``pathrl.export`` on a run directory made here (a smoke config and a stand-in
``policy.pt2``: every error below comes before the policy is read): they check the run, its config and the
overrides' keys and values before torch is imported (:func:`pathrl.evaluate.checked_config`);

and the floors: Python itself, the imports the early check needs (Hydra, OmegaConf, pathrl.validation)
and one composition of the config. An input the early check cannot decide (a scenario's deeper rule,
checked by the core objects, which need torch) shows the fall-through cost.

Usage::

    .venv/bin/python benchmarks/error_latency.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

INPUTS = [
    ["nosuch.key=1"],
    ["env.nosuch=1"],
    ["env.num_envs=0"],
    ["reward.scale=0"],
    ["training.frames_per_batch=abc"],
    ["agent=nosuch"],
    ["seed=1,2"],
    ["evaluation.keep_best=start"],  # a rule with the scenario: the core objects (torch)
    ["-m", "seed=0,1", "env.num_envs=0"],  # a multirun of the basic sweeper: its first job
]
TOOL_INPUTS = [  # {run}: the run directory made by main()
    ("evaluate", ["run={run}", "env.nosuch=1"]),
    ("evaluate", ["run={run}", "env.num_envs=0"]),
    ("evaluate", ["run={run}", "scenario=nosuch"]),
    ("evaluate", ["run={run}/nope"]),
    ("evaluate", []),
    ("export", ["run={run}", "out={run}"]),
    ("export", ["run={run}/nope"]),
]
FLOORS = {
    "python -c pass": "pass",
    "import hydra, omegaconf, pathrl.validation": (
        "import hydra, omegaconf, hydra.core.override_parser.overrides_parser, pathrl.validation, pathrl.config"
    ),
    "... and compose the config": "from pathrl.early import compose_train; compose_train([])",
    "import torch": "import torch",
}


def timed(cmd: list[str], repeats: int) -> tuple[float, int, str]:
    """Median wall seconds, exit status and the last stderr line of ``cmd`` over ``repeats`` runs."""
    times, rc, line = [], 0, ""
    env = {k: v for k, v in os.environ.items() if k not in ("PATHRL_TRACEBACK", "HYDRA_FULL_ERROR")}
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
        times.append(time.perf_counter() - t0)
        rc, lines = p.returncode, p.stderr.strip().splitlines()
        line = lines[-1] if lines else ""
    return statistics.median(times), rc, line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    print(f"# median wall seconds of {args.repeats} fresh processes\n")
    print("| input | early (s) | precheck only (s) | exit | error line |")
    print("|---|---|---|---|---|")
    for argv in INPUTS:
        early, rc, line = timed([py, "-m", "pathrl.train", *argv], args.repeats)
        code = f"import sys; import pathrl.train as t; sys.argv = ['pathrl.train', *{argv!r}]; t.main()"
        late, rc_late, line_late = timed([py, "-c", code], args.repeats)
        same = "" if (rc, line) == (rc_late, line_late) else f" (precheck only: {rc_late}, {line_late!r})"
        print(f"| `{' '.join(argv)}` | {early:.2f} | {late:.2f} | {rc} | {line[:90]}{same} |")
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        (run / ".hydra").mkdir(parents=True)
        (run / "policy.pt2").write_bytes(b"a stand-in: no error below reads it")
        saved = "from omegaconf import OmegaConf; from pathrl.config import compose; "
        saved += f"OmegaConf.save(compose(['debug=smoke']), {str(run / '.hydra' / 'config.yaml')!r})"
        subprocess.run([py, "-c", saved], check=True)
        print("\n| tool input | s | exit | error line |")
        print("|---|---|---|---|")
        for tool, argv in TOOL_INPUTS:
            argv = [a.replace("{run}", str(run)) for a in argv]
            t, rc, line = timed([py, "-m", f"pathrl.{tool}", *argv], args.repeats)
            shown = " ".join(a.replace(str(run), "RUN") for a in argv)
            print(f"| `{tool} {shown}` | {t:.2f} | {rc} | {line.replace(str(run), 'RUN')[:90]} |")
    print("\n| floor | s |")
    print("|---|---|")
    for name, code in FLOORS.items():
        t, rc, line = timed([py, "-c", code], args.repeats)
        print(f"| {name} | {t:.2f}{'' if rc == 0 else f' (exit {rc}: {line})'} |")


if __name__ == "__main__":
    main()
