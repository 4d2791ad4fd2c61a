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
    if c.tool == "train" and c.setup is None and not any("{" in a and "}" in a for a in c.args) and "-m" not in c.args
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
    ["-m", "seed=abc"],  # a flag: the precheck decides
    ["resume=/no/such/run"],  # resume: the precheck decides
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
    assert early_error(["-m", "seed=abc"]) is None  # the precheck's (a multirun)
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
