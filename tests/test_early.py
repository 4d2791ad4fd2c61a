"""pathrl.early: the command line's first check, before torch is imported, reports an error only where
pathrl.train.precheck reports the same one (the precheck is the independent path: it composes again and runs
the whole validate_cfg, with torch)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from test_bad_inputs import CASES, ROOT

from pathrl.early import early_error
from pathrl.errors import ConfigError, one_line

# the training cases of test_bad_inputs that need no prepared directory, and a few more
ARGVS = [
    ["debug=smoke", *c.args]
    for c in CASES
    if c.tool == "train"
    and c.setup is None
    and not c.slow  # one more value of a rule a kept case checks
    and not any("{" in a and "}" in a for a in c.args)
    and "-m" not in c.args
] + [
    ["nosuch.key=1"],
    ["env.nosuch=1"],
    ["agent=nosuch"],
    ["training.frames_per_batch=abc"],
    ["seed=1.5"],
    ["threads=-2"],
    ["env.speed=-1"],
    ["env.start_mix=2"],
    ["logging.tensorboard=maybe"],
    ["resume="],
    ["env.num_envs=8"],  # no error
    ["resume=/no/such/run"],  # resume: the precheck decides
    # a multirun of the basic sweeper: its first job (the precheck names the job when there are several)
    ["-m", "seed=abc"],
    ["-m", "seed=abc,1"],
    ["-m", "seed=0,abc"],  # the second job: the precheck decides
    ["-m", "seed=0,1", "env.nosuch=1"],
    ["-m", "seed=0,1", "env.num_envs=0"],
    ["--multirun", "agent=ddpg,td3", "agent.tau=0"],
    ["-m", "scenario=quad"],
    ["-m", "seed=0,1", "evaluation.keep_best=start"],  # a rule with the scenario (torch): the precheck
    ["-m", "hydra/sweeper=optuna", "env.num_envs=0"],  # another sweeper: the precheck
    ["--cfg", "job", "env.num_envs=0"],  # another flag: Hydra
]


def _precheck_error(argv: list[str], tmp) -> str | None:
    from pathrl.train import precheck

    try:
        precheck([*argv, f"hydra.run.dir={tmp}/run", f"hydra.sweep.dir={tmp}/multi"])
    except ConfigError as err:
        return one_line(err)
    return None


@pytest.mark.parametrize("argv", ARGVS, ids=[" ".join(a) or "none" for a in ARGVS])
def test_an_early_error_is_the_prechecks(argv, tmp_path):
    early = early_error([*argv, f"hydra.run.dir={tmp_path}/run", f"hydra.sweep.dir={tmp_path}/multi"])
    full = _precheck_error(argv, tmp_path)
    if early is not None:
        assert one_line(early) == full
    assert not (tmp_path / "run").exists() and not (tmp_path / "multi").exists()


def test_the_early_check_decides_most_bad_keys_and_values():
    decided = [a for a in ARGVS if early_error(a) is not None]
    assert len(decided) >= 40, len(decided)
    assert early_error(["env.num_envs=8"]) is None
    assert one_line(early_error(["-m", "seed=0,1", "env.num_envs=0"])) == (
        "env.num_envs must be a positive int, got 0 (job 0 of the multirun: seed=0 env.num_envs=0)"
    )
    assert early_error(["-m", "seed=0,abc"]) is None  # the second job: the precheck's
    assert early_error(["-m", "hydra/sweeper=optuna", "env.num_envs=0"]) is None
    assert early_error(["evaluation.keep_best=start"]) is None  # a rule with the scenario (torch)
    assert early_error(["resume=/no/such/run"]) is None


def test_python_m_pathrl_train_reports_before_importing_torch(tmp_path):
    code = (
        "import runpy, sys\n"
        "sys.argv = ['pathrl.train', 'env.num_envs=0']\n"
        "try:\n"
        "    runpy.run_module('pathrl.train', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as e:\n"
        "    print(e.code, 'torch' in sys.modules, 'torchrl' in sys.modules)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.stdout.split() == ["2", "False", "False"], p.stdout + p.stderr
    assert p.stderr.strip() == "error: env.num_envs must be a positive int, got 0"


@pytest.mark.parametrize(
    "tool, args, line",
    [
        ("evaluate", ["run={run}", "env.num_envs=0"], "error: env.num_envs must be a positive int, got 0"),
        ("evaluate", ["run={run}", "env.nosuch=1"], "error: env.nosuch is not a config key of this run"),
        ("evaluate", ["run={run}/nope"], "error: run={run}/nope: no such run directory"),
        ("export", ["run={run}", "out={run}"], "error: out={run}: a directory, not the ONNX file to write"),
    ],
)
def test_evaluate_and_export_report_before_importing_torch(tool, args, line, tmp_path):
    """pathrl.evaluate checks the run, its config and the overrides' keys and values with OmegaConf and pathrl's
    key rules only (pathrl.evaluate.checked_config); pathrl.export its arguments: neither imports torch first."""
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / "policy.pt2").write_bytes(b"not read")
    (run / ".hydra" / "config.yaml").write_text(_saved_config())
    argv = [a.replace("{run}", str(run)) for a in args]
    code = (
        "import runpy, sys\n"
        f"sys.argv = ['pathrl.{tool}', *{argv!r}]\n"
        "try:\n"
        f"    runpy.run_module('pathrl.{tool}', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as e:\n"
        "    print(e.code, 'torch' in sys.modules, 'torchrl' in sys.modules)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.stdout.split() == ["2", "False", "False"], p.stdout + p.stderr
    assert p.stderr.strip() == line.replace("{run}", str(run))


def _saved_config() -> str:
    from omegaconf import OmegaConf

    from pathrl.config import compose

    return OmegaConf.to_yaml(compose(["debug=smoke"]))
