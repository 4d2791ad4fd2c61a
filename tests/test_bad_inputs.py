"""Bad input, run as the user runs it: one line ``error: ...`` naming the key or path, exit status 2 (bad
input) or 1 (a fault met while running), no traceback, nothing written (docs/errors.md).

Every case of :data:`CASES` is its own process, ``python -m pathrl.<tool> ARGS`` (training cases with
``debug=smoke`` and ``hydra.run.dir=<tmp>/run``, unless the case says otherwise). Starting Python with
torch, TorchRL and Hydra costs 4-6 s a process on the busy 2-core machine, so the processes are forked
from one server that has imported them (:data:`SERVER`): each case is still a fresh process running the
tool's ``__main__`` with its own argv, working directory, environment, stdout, stderr and exit status.
The cases marked ``spawn`` (one or more per tool, the one without ``hydra.run.dir`` among them) always
start a new interpreter with ``python -m``; ``PATHRL_BAD_INPUTS_SPAWN=1`` runs every case that way.

Each case checks: the exit status; that the last non-empty line of stderr starts with ``error:`` and
holds the case's ``needle`` (the key or path); no ``Traceback`` on stderr; and that no file was created,
changed or removed in the case's temporary directory, the shared finished run, the checkout's top level
and its ``logs/runs`` and ``logs/multiruns`` (the cases that train until a fault instead check that no
half-written temporary file is left).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPAWN_ALL = os.environ.get("PATHRL_BAD_INPUTS_SPAWN", "") not in ("", "0")
TIMEOUT = 300
# a case fails before any work, within a few seconds even on the loaded 2-core machine: one that runs this long
# has started work (a check that did not fire), and is killed (exit status -14, SIGALRM)
CASE_TIMEOUT = 60

# A fork server: imports what the tools import (no torch op runs, no thread starts), then forks one process a
# request; the child runs the tool's __main__ as `python -m` would and exits with its exit status.
SERVER = r"""
import json, os, runpy, signal, sys, traceback
import torch, torchrl, tensordict, hydra, omegaconf, matplotlib  # noqa: F401 (the cost of an interpreter start)
import pathrl.build, pathrl.train, pathrl.evaluate, pathrl.compare.run, pathrl.plan, pathrl.figures  # noqa: F401
import pathrl.inspect, pathrl.peers.benchmark, pathrl.sweep._impl  # noqa: F401
PRELOADED = {m for m in sys.modules if m.startswith("pathrl")}
print("ready", flush=True)
for line in sys.stdin:
    req = json.loads(line)
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        signal.alarm(req["timeout"])  # a case that starts work instead of failing before it: killed (SIGALRM)
        try:
            os.chdir(req["cwd"])
            os.environ.clear()
            os.environ.update(req["env"])
            null = os.open(os.devnull, os.O_RDONLY)
            os.dup2(null, 0)
            for fd, path in ((1, req["out"]), (2, req["err"])):
                os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
            for m in PRELOADED:  # the tools' modules run afresh, as in a new interpreter (torch stays loaded)
                sys.modules.pop(m, None)
            sys.argv = [req["module"], *req["args"]]
            try:
                runpy.run_module(req["module"], run_name="__main__", alter_sys=True)
                code = 0
            except SystemExit as e:
                if e.code is None or isinstance(e.code, int):
                    code = e.code or 0
                else:
                    print(e.code, file=sys.stderr)
                    code = 1
            except BaseException:
                traceback.print_exc()
                code = 1
        finally:
            try:  # what a normal interpreter exit runs: atexit (multiprocessing's finalizers among them), flush
                import atexit
                atexit._run_exitfuncs()
                sys.stdout.flush(); sys.stderr.flush()
            finally:
                os._exit(code)
    _, status = os.waitpid(pid, 0)
    print(json.dumps({"code": os.waitstatus_to_exitcode(status)}), flush=True)
"""


class Forker:
    """The fork server (:data:`SERVER`): ``run(module, args, cwd, env, tmp)`` -> ``(exit status, stdout, stderr)``."""

    def __init__(self) -> None:
        env = _clean_env()
        self.proc = subprocess.Popen(
            [sys.executable, "-c", SERVER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT, env=env
        )
        assert self.proc.stdout.readline().strip() == "ready"

    def run(
        self, module: str, args: list[str], cwd: Path, env: dict, tmp: Path, timeout: int = CASE_TIMEOUT
    ) -> tuple[int, str, str]:
        out, err = tmp.parent / f".{tmp.name}.out", tmp.parent / f".{tmp.name}.err"
        request = {"module": module, "args": args, "cwd": str(cwd), "env": env, "out": str(out), "err": str(err)}
        request["timeout"] = timeout
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        code = json.loads(self.proc.stdout.readline())["code"]
        texts = out.read_text(), err.read_text()
        out.unlink()
        err.unlink()
        return code, *texts

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def _clean_env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PATHRL_TRACEBACK", "HYDRA_FULL_ERROR")}
    env.update(OMP_NUM_THREADS="1", PYTHONWARNINGS="ignore::DeprecationWarning", **extra)
    return env


def spawn(module: str, args: list[str], cwd: Path, env: dict) -> tuple[int, str, str]:
    proc = subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=TIMEOUT
    )
    return proc.returncode, proc.stdout, proc.stderr


def execute(forker: Forker | None, module: str, args: list[str], env: dict, tmp: Path) -> tuple[int, str, str]:
    """``python -m module args`` in the checkout: forked from the server, or spawned when ``forker`` is None."""
    return spawn(module, args, ROOT, env) if forker is None else forker.run(module, args, ROOT, env, tmp)


# ----------------------------------------------------------------------------- what a case must not change
def tree(path: Path) -> dict[str, str]:
    """Every entry under ``path``: a file's sha256, a symlink's target, ``dir`` for a directory."""
    out: dict[str, str] = {}
    if not path.exists():
        return out
    for p in sorted(path.rglob("*")):
        rel = p.relative_to(path).as_posix()
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def checkout_state() -> dict[str, object]:
    """The checkout's top level and Hydra's default run and sweep directories (logs/runs, logs/multiruns)."""
    return {
        "top": sorted(p.name for p in ROOT.iterdir()),
        "logs": sorted(p.name for p in (ROOT / "logs").iterdir()) if (ROOT / "logs").is_dir() else [],
        "runs": tree(ROOT / "logs" / "runs"),
        "multiruns": tree(ROOT / "logs" / "multiruns"),
    }


# ----------------------------------------------------------------------------- the cases
@dataclass(frozen=True)
class Case:
    """``python -m pathrl.<tool> <args>`` must exit ``code`` with ``needle`` in its last stderr line.

    ``{tmp}`` in ``args`` and ``needle`` is the case's temporary directory, ``{run}`` the shared finished run
    (:func:`finished_run`), ``{ro}`` a read-only directory, ``{trunc}`` a run whose ``policy.pt2`` is cut,
    ``{nojson}`` a finished run without ``feasible_set.json``. ``setup`` names a preparation of ``{tmp}``
    (:func:`prepare`); ``works``: the case trains until the fault, so its run directory may hold work (checked
    for half-written files instead); ``run_dir``: a training case's ``hydra.run.dir`` (None: Hydra's default,
    under the checkout's logs/); ``slow``: one more value of a rule that a default case checks already (the key
    rules are one code path, pathrl.validation.Key.check: one case a group by default, the rest with -m slow).
    """

    id: str
    tool: str
    args: tuple[str, ...]
    code: int
    needle: str
    setup: str | None = None
    works: bool = False
    run_dir: str | None = "{tmp}/run"
    spawn: bool = False
    slow: bool = False


def T(id, *args, needle, code=2, **kw) -> Case:  # noqa: N802 (a training case)
    return Case(id, "train", args, code, needle, **kw)


def C(id, tool, *args, needle, code=2, **kw) -> Case:  # noqa: N802 (another tool's case)
    return Case(id, tool, args, code, needle, **kw)


CASES = [
    # --- tracebacks before (division by zero, int('abc'), a degenerate covariance)
    T("num_envs_zero", "env.num_envs=0", needle="env.num_envs"),
    T("num_envs_zero_default_run_dir", "env.num_envs=0", needle="env.num_envs", run_dir=None, spawn=True),
    T("every_frames_zero", "evaluation.every_frames=0", needle="evaluation.every_frames"),
    T("seed_abc", "seed=abc", needle="seed must be an integer"),
    T("max_minutes_abc", "training.max_minutes=abc", needle="training.max_minutes"),
    T("stage_frames_abc", "training.stages=[{name:a,frames:abc,sigma_deg:1}]", needle="training.stages[0].frames"),
    T("batch_size_zero", "agent.batch_size=0", needle="agent.batch_size"),
    T("covariance_degenerate", "reward.S1=[[1e-300,0],[0,1e-300]]", needle="reward.S1 is degenerate"),
    T("covariance_not_symmetric", "reward.S2=[[1,2],[3,4]]", needle="reward.S2 must be symmetric"),
    T("resume_not_a_path", "resume=123", needle="resume must be"),
    # --- silent and wrong before
    T("max_minutes_negative", "training.max_minutes=-1", needle="training.max_minutes"),
    T("mcap_train_every_zero", "logging.mcap_train_every=0", needle="logging.mcap_train_every"),
    T("buffer_smaller_than_batch", "training.buffer_size=32", needle="training.buffer_size (32)"),
    T("init_random_negative", "training.init_random_frames=-1", needle="training.init_random_frames"),
    T("examples_negative", "evaluation.examples=-1", needle="evaluation.examples"),
    T("threads_zero", "threads=0", needle="threads must be"),
    T("checkpoint_every_s_zero", "training.checkpoint_every_s=0", needle="training.checkpoint_every_s"),
    T("checkpoint_every_frames_zero", "training.checkpoint_every_frames=0", needle="training.checkpoint_every_frames"),
    T("checkpoint_minutes_zero", "evaluation.checkpoint_minutes=[0,1]", needle="evaluation.checkpoint_minutes"),
    T("checkpoint_minutes_text", "evaluation.checkpoint_minutes=abc", needle="evaluation.checkpoint_minutes"),
    T("keep_best_unknown", "evaluation.keep_best=best", needle="evaluation.keep_best"),
    T("keep_best_start_without_start", "evaluation.keep_best=start", needle="scenario.start"),
    T("smart_heading_text", "env.smart_heading=maybe", needle="env.smart_heading"),
    T("initial_heading_text", "env.initial_heading=north", needle="env.initial_heading"),
    T("max_turn_too_large", "env.max_turn_deg=200", needle="env.max_turn_deg"),
    T("frames_per_batch_not_multiple", "training.frames_per_batch=100", needle="training.frames_per_batch (100)"),
    T("stages_empty", "training.stages=[]", needle="training.stages"),
    T("stage_unknown_key", "training.stages=[{name:a,frames:1,sigma_deg:1,x:1}]", needle="training.stages[0].x"),
    T(
        "until_coverage_above_100",
        "training.stages=[{name:a,frames:1,sigma_deg:1,until_coverage:101}]",
        needle="training.stages[0].until_coverage",
    ),
    T("run_until_coverage_above_100", "training.until_coverage=101", needle="training.until_coverage"),
    T("until_path_ratio_below_1", "training.until_path_ratio=0.9", needle="training.until_path_ratio"),
    T("path_wait_frames_negative", "training.path_wait_frames=-5", needle="training.path_wait_frames"),
    T("path_wait_frames_text", "training.path_wait_frames=soon", needle="training.path_wait_frames"),
    T("near_scale_negative", "agent.near_scale=-50", needle="agent.near_scale"),
    T("agent_name_unknown", "agent.name=sac", needle="agent.name"),
    T("agent_name_td3_without_its_keys", "agent=ddpg", "agent.name=td3", needle="agent.policy_noise_deg is missing"),
    T("policy_delay_zero", "agent=td3", "agent.policy_delay=0", needle="agent.policy_delay"),
    T("hidden_empty", "agent.hidden=[]", needle="agent.hidden"),
    T("gamma_above_one", "agent.gamma=1.5", needle="agent.gamma"),
    T("loss_function_unknown", "agent.loss_function=l3", needle="agent.loss_function"),
    T("w1_infinite", "reward.w1=inf", needle="reward.w1 must be finite"),
    T("scale_zero", "reward.scale=0", needle="reward.scale"),
    T("shaping_with_apf_static", "reward=apf_static", "reward.shaping_gamma=0.9", needle="reward.shaping_gamma"),
    T("zone_unknown_key", "scenario.zones=[{center:[0,0],radius:5,x:1}]", needle="scenario.zones[0].x"),
    T("goal_radius_text", "scenario.goal_radius=abc", needle="scenario.goal_radius"),
    T("start_outside_world", "scenario.start=[900,0]", needle="scenario.start"),
    # --- unknown keys, Hydra's own errors in one line
    T("unknown_key_struct", "training.foo=1", needle="training.foo"),
    T("unknown_key_added_training", "+training.foo=1", needle="training.foo"),
    T("unknown_key_added_agent", "+agent.foo=1", needle="agent.foo"),
    T("unknown_key_added_evaluation", "+evaluation.foo=1", needle="evaluation.foo"),
    T("unknown_key_added_logging", "+logging.foo=1", needle="logging.foo"),
    T("unknown_key_added_env", "+env.foo=1", needle="env.foo"),
    T("unknown_key_added_top_level", "+foo=1", needle="foo is not a config key"),
    T("existing_key_added", "+env.speed=3", needle="env.speed"),
    T("unknown_group_option", "scenario=quad", needle="scenario=quad"),
    T("override_syntax", "seed=[1,", needle="seed=[1,"),
    T("sweep_without_multirun", "seed=0,1", needle="seed=0,1"),
    T("run_dir_empty", "hydra.run.dir=", needle="hydra.run.dir", run_dir=None),
    T("resume_missing_dir", "resume={tmp}/nope", needle="resume={tmp}/nope"),
    T(
        "multirun_second_job_bad",
        "-m",
        "seed=0,abc",
        "hydra.sweep.dir={tmp}/multi",
        needle="job 1",
        run_dir=None,
        spawn=True,
    ),
    # --- the machine: exit status 1, before any work where it can be seen before
    T("run_dir_read_only", needle="hydra.run.dir={ro}", code=1, setup="ro_run", run_dir="{ro}"),
    T("run_dir_parent_read_only", needle="{ro}/run", code=1, setup="ro_parent", run_dir="{ro}/run"),
    T("checkpoints_is_a_file", needle="{tmp}/run/checkpoints", code=1, setup="checkpoints_file"),
    T("run_dir_under_a_file", needle="{tmp}/file", code=1, setup="file", run_dir="{tmp}/file/run"),
    T("disk_full_at_start", needle="No space left on device", code=1, setup="probe_full"),
    T(
        "disk_full_at_a_checkpoint",
        "training.checkpoint_every_frames=256",
        needle="{tmp}/run/checkpoints/last.pt",
        code=1,
        setup="checkpoint_full",
        works=True,
    ),
    T("diverging_run", "reward.w1=1e39", needle="training diverged at frame", code=1, works=True, spawn=True),
    # --- pathrl.evaluate: a saved run's config with overrides is validated before any work
    C(
        "evaluate_grid_one",
        "evaluate",
        "run={run}",
        "evaluation.grid=1",
        "out={tmp}/e",
        needle="evaluation.grid",
        spawn=True,
    ),
    C("evaluate_grid_zero", "evaluate", "run={run}", "evaluation.grid=0", "out={tmp}/e", needle="evaluation.grid"),
    C("evaluate_num_envs_zero", "evaluate", "run={run}", "env.num_envs=0", "out={tmp}/e", needle="env.num_envs"),
    C("evaluate_seed_abc", "evaluate", "run={run}", "seed=abc", "out={tmp}/e", needle="seed"),
    C("evaluate_unknown_key", "evaluate", "run={run}", "env.no_such_key=1", needle="env.no_such_key"),
    C("evaluate_unknown_group_option", "evaluate", "run={run}", "scenario=quad", needle="scenario=quad"),
    C("evaluate_covariance", "evaluate", "run={run}", "reward.S1=[[1e-300,0],[0,1e-300]]", needle="reward.S1"),
    C("evaluate_truncated_policy", "evaluate", "run={trunc}", "out={tmp}/e", needle="{trunc}/policy.pt2"),
    C("evaluate_no_run_dir", "evaluate", "run={tmp}/nope", needle="run={tmp}/nope"),
    C("evaluate_run_missing", "evaluate", "out={tmp}/e", needle="run=... is required"),
    C("evaluate_not_key_value", "evaluate", "run={run}", "bogus", needle="'bogus' is not key=value"),
    C(
        "evaluate_out_is_a_file",
        "evaluate",
        "run={run}",
        "out={tmp}/file",
        needle="out={tmp}/file",
        code=1,
        setup="file",
    ),
    C("evaluate_out_read_only", "evaluate", "run={run}", "out={ro}/e", needle="out={ro}/e", code=1, setup="ro_parent"),
    # --- pathrl.compare
    C("compare_starts_zero", "compare", "run={run}", "starts=0", needle="starts"),
    C("compare_seed_negative", "compare", "run={run}", "seed=-1", needle="seed"),
    C("compare_max_steps_zero", "compare", "run={run}", "env.max_steps=0", "out={tmp}/c", needle="env.max_steps"),
    C("compare_runs_one_missing", "compare", "runs={run},{tmp}/nope", "out={tmp}/c", needle="run={tmp}/nope"),
    C("compare_run_and_runs", "compare", "run={run}", "runs={run}", needle="one of them"),
    C("compare_out_read_only", "compare", "run={run}", "out={ro}/c", needle="out={ro}/c", code=1, setup="ro_parent"),
    # --- pathrl.plan
    C("plan_start_inside_zone", "plan", "run={run}", "start=[0,0]", needle="start [0.0, 0.0]"),
    C("plan_start_three_numbers", "plan", "run={run}", "start=[1,2,3]", needle="start"),
    C("plan_max_steps_zero", "plan", "run={run}", "start=[400,400]", "max_steps=0", needle="max_steps"),
    C("plan_backend_unknown", "plan", "run={run}", "start=[400,400]", "backend=jax", needle="backend"),
    C("plan_no_start", "plan", "run={run}", needle="start=[x,y]"),
    C("plan_json_is_a_directory", "plan", "run={run}", "start=[400,400]", "json={tmp}", needle="json={tmp}"),
    C(
        "plan_json_read_only",
        "plan",
        "run={run}",
        "start=[400,400]",
        "json={ro}/p.json",
        needle="json={ro}",
        code=1,
        setup="ro_run",
    ),
    # --- pathrl.inspect
    C("inspect_no_such_run", "inspect", "{tmp}/nope", needle="{tmp}/nope", spawn=True),
    C("inspect_not_mcap", "inspect", "{run}/policy.pt2", needle="not an MCAP file"),
    C("inspect_reversed_range", "inspect", "{run}", "episodes=5-2", needle="episodes"),
    C("inspect_plot_dir_missing", "inspect", "{run}", "plot={tmp}/no/p.png", needle="plot={tmp}/no/p.png"),
    C("inspect_plot_read_only", "inspect", "{run}", "plot={ro}/p.png", needle="plot={ro}", code=1, setup="ro_run"),
    # --- pathrl.figures
    C("figures_n_one", "figures", "heatmap", "n=1", needle="n must be an integer >= 2"),
    C("figures_unknown_figure", "figures", "nope", needle="'nope' is not a figure"),
    C("figures_no_run_dir", "figures", "paths", "run={tmp}/nope", "out={tmp}/f", needle="run={tmp}/nope"),
    C("figures_no_json", "figures", "paths", "run={nojson}", "out={tmp}/f", needle="{nojson}/feasible_set.json"),
    C(
        "figures_delta_missing",
        "figures",
        "feasible",
        "static={run}",
        "delta={tmp}/nope",
        "out={tmp}/f",
        needle="run={tmp}/nope",
    ),
    C(
        "figures_out_read_only",
        "figures",
        "heatmap",
        "n=5",
        "out={ro}/f",
        needle="out={ro}/f",
        code=1,
        setup="ro_parent",
    ),
    # --- pathrl.bench
    C("bench_methods_unknown", "bench", "peers", "methods=x", needle="methods"),
    C("bench_every_negative", "bench", "peers", "every=-1", needle="every"),
    C("bench_seeds_negative", "bench", "peers", "seeds=-1", needle="seeds"),
    C("bench_config_override", "bench", "peers", "quick=true", "env.num_envs=0", "out={tmp}/b", needle="env.num_envs"),
    C(
        "bench_sb3_loss",
        "bench",
        "peers",
        "methods=sb3-td3",
        "quick=true",
        "agent.loss_function=smooth_l1",
        "out={tmp}/b",
        needle="agent.loss_function",
    ),
    C(
        "bench_unknown_key",
        "bench",
        "run",
        "method=pathrl-ddpg",
        "seed=0",
        "minutes=0.01",
        "out={tmp}/b",
        "quick=true",
        "training.foo=1",
        needle="training.foo",
    ),
    C("bench_unknown_command", "bench", "nope", needle="'nope' is not a command"),
    # --- pathrl.sweep
    C("sweep_no_command", "sweep", needle="command", spawn=True),
    C("sweep_unknown_command", "sweep", "nope", needle="'nope'"),
    C("sweep_create_unknown_key", "sweep", "create", "training.foo=1", needle="training.foo"),
    C("sweep_best_no_study", "sweep", "best", "{tmp}/nope", needle="{tmp}/nope"),
    C("sweep_report_bad_n_trials", "sweep", "report", "hydra.sweeper.n_trials=abc", needle="hydra.sweeper.n_trials"),
    # --- issue 31: damaged files, storages that cannot work, a directory that holds a run
    C("export_truncated_policy", "export", "run={trunc}", needle="{trunc}/policy.pt2: cannot load"),
    C("sweep_create_unknown_dialect", "sweep", "create", "hydra.sweeper.storage=nosuchdb://h/db", needle="nosuchdb"),
    T(
        "sweep_storage_unknown_dialect",
        "-m",
        "hydra/sweeper=optuna",
        "hydra.sweeper.storage=nosuchdb://user@localhost/db",
        "hydra.sweep.dir={tmp}/sweep",
        needle="hydra.sweeper.storage=nosuchdb://user@localhost/db: unknown database dialect",
        run_dir=None,
    ),
    T(
        "sweep_storage_closed_port",
        "-m",
        "hydra/sweeper=optuna",
        "hydra.sweeper.storage=postgresql+psycopg2://user@127.0.0.1:1/db",
        "hydra.sweep.dir={tmp}/sweep",
        needle="user@127.0.0.1:1/db: cannot connect to the database",
        run_dir=None,
    ),
    T(
        "sweep_storage_literal_password",
        "-m",
        "hydra/sweeper=optuna",
        "hydra.sweeper.storage=postgresql+psycopg2://user:secret@127.0.0.1:1/db",
        "hydra.sweep.dir={tmp}/sweep",
        needle="user:***@127.0.0.1:1/db: a password in the URL would be written",
        run_dir=None,
    ),
    T(
        "sweep_over_a_key_that_does_not_exist",
        "-m",
        "hydra/sweeper=optuna",
        "reward.w99=interval(1.0,2.0)",
        "hydra.sweep.dir={tmp}/sweep",
        needle="reward.w99 is not a config key",
        run_dir=None,
    ),
    T("new_run_on_a_finished_run", needle="hydra.run.dir={run}: the directory holds a run already", run_dir="{run}"),
    T("resume_a_file", "resume={tmp}/file", needle="resume={tmp}/file: a file, not a run directory", setup="file"),
    C("evaluate_run_a_file", "evaluate", "run={tmp}/file", needle="run={tmp}/file: a file, not a run", setup="file"),
    C("export_out_read_only", "export", "run={run}", "out={ro}/p.onnx", needle="out={ro}", code=1, setup="ro_parent"),
    C("export_out_a_directory", "export", "run={run}", "out={tmp}", needle="out={tmp}: a directory"),
    C("export_run_a_file", "export", "run={tmp}/file", needle="run={tmp}/file: a file, not a run", setup="file"),
    # --- issue 31, the rest: values that trained (or grew memory) before, files a tool reads that are damaged
    T("max_steps_huge", "env.max_steps=10000000000000000000", needle="env.max_steps must be a positive int <= "),
    T("speed_huge", "env.speed=1e30", needle="env.speed (1e+30) x env.dt (0.25) is a step of 2.5e+29 units"),
    T("updates_per_batch_zero", "training.updates_per_batch=0", needle="training.updates_per_batch"),
    C("evaluate_no_arguments", "evaluate", needle="pathrl.evaluate: run=... is required"),
    C("export_no_arguments", "export", needle="pathrl.export: run=... is required"),
    C(
        "export_out_under_a_file",
        "export",
        "run={run}",
        "out={tmp}/file/p.onnx",
        needle="out={tmp}/file/p.onnx: ",
        code=1,
        setup="file",
    ),
    C("sweep_create_bad_value", "sweep", "create", "env.num_envs=0", needle="env.num_envs"),
    C(
        "sweep_create_sqlite_missing_dir",
        "sweep",
        "create",
        "hydra.sweeper.storage=sqlite:///{tmp}/no/dir/study.db",
        needle="the directory {tmp}/no/dir does not exist",
    ),
    C(
        "sweep_report_sqlite_missing_dir",
        "sweep",
        "report",
        "hydra.sweeper.storage=sqlite:///{tmp}/no/dir/study.db",
        needle="the directory {tmp}/no/dir does not exist",
    ),
    T(
        "sweep_sqlite_missing_dir",
        "-m",
        "hydra/sweeper=optuna",
        "hydra.sweeper.storage=sqlite:///{tmp}/no/dir/study.db",
        "hydra.sweep.dir={tmp}/sweep",
        needle="the directory {tmp}/no/dir does not exist",
        run_dir=None,
    ),
    C(
        "sweep_create_sqlite_corrupt",
        "sweep",
        "create",
        "hydra.sweeper.storage=sqlite:///{tmp}/file",
        needle="{tmp}/file: not a readable Optuna study database",
        setup="file",
    ),
    C(
        "inspect_garbage_after_magic",
        "inspect",
        "{tmp}/bad.mcap",
        needle="{tmp}/bad.mcap: not an MCAP log",
        setup="mcap_garbage",
    ),
    C("inspect_empty_file", "inspect", "{tmp}/empty.mcap", needle="{tmp}/empty.mcap is empty", setup="mcap_empty"),
    C("inspect_mcap_a_directory", "inspect", "{tmp}/d.mcap", needle="{tmp}/d.mcap is a directory", setup="mcap_dir"),
    C(
        "inspect_run_without_log",
        "inspect",
        "{tmp}/empty",
        needle="{tmp}/empty is a directory without episodes.mcap",
        setup="empty_dir",
    ),
    C(
        "evaluate_run_empty_dir",
        "evaluate",
        "run={tmp}/empty",
        needle="run={tmp}/empty: not a finished pathrl run",
        setup="empty_dir",
    ),
    C(
        "evaluate_config_corrupt",
        "evaluate",
        "run={tmp}/bad",
        needle="{tmp}/bad/.hydra/config.yaml: cannot read",
        setup="bad_config",
    ),
    C(
        "evaluate_config_a_list",
        "evaluate",
        "run={tmp}/bad",
        needle="{tmp}/bad/.hydra/config.yaml: not a pathrl config",
        setup="list_config",
    ),
    C(
        "evaluate_policy_a_directory",
        "evaluate",
        "run={tmp}/bad",
        needle="run={tmp}/bad: not a finished",
        setup="policy_dir",
    ),
    C(
        "evaluate_out_under_a_file",
        "evaluate",
        "run={run}",
        "out={tmp}/file/e",
        needle="out={tmp}/file/e: ",
        code=1,
        setup="file",
    ),
    C(
        "export_no_policy",
        "export",
        "run={tmp}/empty",
        needle="{tmp}/empty/policy.pt2: no such program",
        setup="empty_dir",
    ),
    C(
        "export_policy_a_directory",
        "export",
        "run={tmp}/bad",
        needle="{tmp}/bad/policy.pt2: no such program",
        setup="policy_dir",
    ),
    C("compare_truncated_policy", "compare", "run={trunc}", "out={tmp}/c", needle="{trunc}/policy.pt2: cannot load"),
    C("plan_truncated_policy", "plan", "run={trunc}", "start=[400,400]", needle="{trunc}/policy.pt2: cannot load"),
    T(
        "resume_a_directory_without_a_run",
        "resume={tmp}/empty",
        needle="resume={tmp}/empty: not a pathrl run",
        setup="empty_dir",
    ),
    T("run_dir_is_a_file", needle="hydra.run.dir={tmp}/file: ", code=1, setup="file", run_dir="{tmp}/file"),
    # --- every group's keys: names, types and ranges (before torch is imported, pathrl.early), deeper rules
    T("seed_float", "seed=1.5", needle="seed must be"),
    T("seed_too_large", "seed=9223372036854775808", needle="seed must be", slow=True),
    T("threads_negative", "threads=-2", needle="threads must be", slow=True),
    T("device_unknown", "device=tpu", needle="device must be"),
    T("interpolation_broken", "seed=${nosuch}", needle="seed: cannot resolve its value"),
    T("debug_unknown", "debug=nosuch", needle="debug=nosuch is not a known debug", slow=True),
    T("experiment_unknown", "experiment=nosuch", needle="experiment=nosuch is not a known experiment", slow=True),
    # experiment=any_map: the subgoal needs zones that do not overlap; the zone slots hold every map's zones
    T("any_map_zones_overlap", "experiment=any_map", "scenario.min_gap=-10", needle="scenario.min_gap (-10)"),
    T("any_map_nearest_above_slots", "experiment=any_map", "any_map.nearest=7", needle="any_map.nearest", slow=True),
    T("any_map_zones_above_slots", "experiment=any_map", "scenario.n_zones=6", needle="any_map.max_zones", slow=True),
    T("speed_negative", "env.speed=-1", needle="env.speed must be"),
    T("dt_zero", "env.dt=0", needle="env.dt must be", slow=True),
    T("max_turn_negative", "env.max_turn_deg=-5", needle="env.max_turn_deg must be", slow=True),
    T("num_envs_huge", "env.num_envs=100000000000", needle="env.num_envs (100000000000)", slow=True),
    T("required_key_deleted", "~env.speed", needle="env.speed is missing"),
    T("agent_group_unknown", "agent=nosuch", needle="agent=nosuch is not a known agent", slow=True),
    T("tau_zero", "agent.tau=0", needle="agent.tau must be"),
    T("tau_above_one", "agent.tau=1.5", needle="agent.tau must be", slow=True),
    T("actor_lr_zero", "agent.actor_lr=0", needle="agent.actor_lr must be", slow=True),
    T("critic_lr_negative", "agent.critic_lr=-1e-3", needle="agent.critic_lr must be", slow=True),
    T("features_unknown", "agent.features=polar", needle="agent.features must be one of", slow=True),
    T("hidden_text", "agent.hidden=[64,abc]", needle="agent.hidden must be", slow=True),
    T("hidden_zero_width", "agent.hidden=[64,0]", needle="agent.hidden must be"),
    T("frames_per_batch_text", "training.frames_per_batch=abc", needle="training.frames_per_batch must be"),
    T("buffer_size_text", "training.buffer_size=big", needle="training.buffer_size must be", slow=True),
    T("max_minutes_inf", "training.max_minutes=inf", needle="training.max_minutes must be", slow=True),
    T("stages_not_a_list", "training.stages=5", needle="training.stages must", slow=True),
    T(
        "stage_sigma_text",
        "training.stages=[{name:a,frames:1,sigma_deg:x}]",
        needle="training.stages[0].sigma_deg",
        slow=True,
    ),
    T("stage_frames_missing", "training.stages=[{name:a,sigma_deg:1}]", needle="training.stages[0].frames is missing"),
    T("periodic_grid_one", "evaluation.periodic_grid=1", needle="evaluation.periodic_grid must be"),
    T("tensorboard_text", "logging.tensorboard=maybe", needle="logging.tensorboard must be"),
    T("mcap_text", "logging.mcap=sometimes", needle="logging.mcap must be", slow=True),
    T("progress_number", "logging.progress=2", needle="logging.progress must be", slow=True),
    T("onnx_text", "logging.onnx=maybe", needle="logging.onnx must be", slow=True),
    T("reward_group_unknown", "reward=nosuch", needle="reward=nosuch is not a known reward", slow=True),
    T("w2_nan", "reward.w2=nan", needle="reward.w2 must be finite"),
    T("covariance_text", "reward.S1=abc", needle="reward.S1 must be", slow=True),
    T("covariance_not_positive", "reward.S1=[[-1,0],[0,-1]]", needle="reward.S1 must be positive definite"),
    T("reward_unknown_key_added", "+reward.w9=1", needle="reward.w9 is not a reward key", slow=True),
    T("zones_not_a_list", "scenario.zones=5", needle="scenario.zones must be", slow=True),
    T(
        "zone_radius_negative",
        "scenario.zones=[{center:[0,0],radius:-5}]",
        needle="scenario.zones[0].radius",
        slow=True,
    ),
    T("zone_center_text", "scenario.zones=[{center:abc,radius:5}]", needle="scenario.zones[0].center"),
    T("goal_three_numbers", "scenario.goal=[1,2,3]", needle="scenario.goal must be", slow=True),
    T("goal_nan", "scenario.goal=[nan,0]", needle="scenario.goal must be finite"),
    T("goal_radius_zero", "scenario.goal_radius=0", needle="scenario.goal_radius must be", slow=True),
    T("world_not_a_box", "scenario.world=5", needle="scenario.world must be", slow=True),
    T("start_nan", "scenario.start=[nan,0]", needle="scenario.start must be finite", slow=True),
    # --- the tools' own arguments and the run's config they override
    C("evaluate_threads_zero", "evaluate", "run={run}", "threads=0", "out={tmp}/e", needle="threads must be"),
    C("evaluate_goal_one_number", "evaluate", "run={run}", "scenario.goal=[1]", "out={tmp}/e", needle="scenario.goal"),
    C("evaluate_unknown_group_key", "evaluate", "run={run}", "nosuch.key=1", needle="nosuch.key is not a config key"),
    C("evaluate_out_twice", "evaluate", "run={run}", "out={tmp}/a", "out={tmp}/b", needle="out is given twice"),
    C("evaluate_max_steps_huge", "evaluate", "run={run}", "env.max_steps=10000000000000000000", needle="env.max_steps"),
    C("evaluate_group_unknown_option", "evaluate", "run={run}", "reward=nosuch", needle="reward=nosuch"),
    C("compare_starts_text", "compare", "run={run}", "starts=abc", needle="starts must be"),
    C("compare_no_run_dir", "compare", "run={tmp}/nope", needle="run={tmp}/nope: no such run directory"),
    C("compare_decisions_negative", "compare", "run={run}", "decisions=-1", needle="decisions must be"),
    C("compare_unknown_key", "compare", "run={run}", "env.nosuch=1", "out={tmp}/c", needle="env.nosuch"),
    C("plan_start_nan", "plan", "run={run}", "start=[nan,0]", needle="pathrl.plan: start must be finite"),
    C("plan_start_far", "plan", "run={run}", "start=[1e9,0]", needle="start [1000000000.0, 0.0] lies outside"),
    C("plan_start_inf", "plan", "run={run}", "start=[inf,0]", needle="pathrl.plan: start must be finite"),
    C("plan_starts_nan", "plan", "run={run}", "starts=[[400,400],[nan,0]]", needle="starts[1] must be finite"),
    C("plan_starts_far", "plan", "run={run}", "starts=[[400,400],[0,1e9]]", needle="scenario.world"),
    C(
        "plan_plot_no_such_dir",
        "plan",
        "run={run}",
        "start=[400,400]",
        "plot={tmp}/nope/p.png",
        needle="plot={tmp}/nope/p.png: the directory {tmp}/nope does not exist",
    ),
    C("plan_json_no_such_dir", "plan", "run={run}", "start=[400,400]", "json={tmp}/nope/p.json", needle="{tmp}/nope"),
    C("compare_no_arguments", "compare", needle="pathrl.compare: run=... is required", spawn=True),
    C("plan_starts_empty", "plan", "run={run}", "starts=[]", needle="pathrl.plan: starts must be"),
    C("plan_no_run_dir", "plan", "run={tmp}/nope", "start=[400,400]", needle="run={tmp}/nope: no such run directory"),
    C("plan_heading_nan", "plan", "run={run}", "start=[400,400]", "heading0=nan", needle="heading0 must be"),
    C("plan_refine_unknown", "plan", "run={run}", "start=[400,400]", "refine=lbfgs", needle="refine must be"),
    C("plan_workers_zero", "plan", "run={run}", "start=[400,400]", "workers=0", needle="workers must be"),
    C("inspect_episodes_text", "inspect", "{run}", "episodes=abc", needle="episodes must be"),
    C("inspect_episode_text", "inspect", "{run}", "episode=abc", needle="episode must be an integer"),
    C("inspect_stage_unknown", "inspect", "{run}", "stage=nosuch", needle="stage must be one of"),
    C("inspect_json_text", "inspect", "{run}", "json=maybe", needle="json must be true or false"),
    C("inspect_unknown_arg", "inspect", "{run}", "nosuch=1", needle="nosuch is not an argument"),
    C("figures_n_text", "figures", "heatmap", "n=abc", needle="n must be"),
    C("figures_unknown_arg", "figures", "heatmap", "nosuch=1", needle="nosuch is not an argument"),
    C("export_no_such_run", "export", "run={tmp}/nope", needle="run={tmp}/nope: no such run directory"),
    C("export_unknown_arg", "export", "run={run}", "nosuch=1", needle="nosuch is not an argument"),
    C("sweep_best_a_file", "sweep", "best", "{tmp}/file", needle="{tmp}/file: no trial has completed", setup="file"),
    C("bench_minutes_negative", "bench", "run", "method=pathrl-ddpg", "seed=0", "minutes=-1", needle="minutes must be"),
]
MODULES = {"bench": "pathrl.bench", "compare": "pathrl.compare", "sweep": "pathrl.sweep"}


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def forker():
    server = None if SPAWN_ALL else Forker()
    yield server
    if server is not None:
        server.close()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A finished run (a smoke config, an untrained actor's ``policy.pt2``, a 3 x 3 ``feasible_set.json``), a copy
    whose ``policy.pt2`` is cut in half, and one without ``feasible_set.json``."""
    import torch
    from omegaconf import OmegaConf

    from pathrl.agents import make_actor
    from pathrl.build import eval_env_factory, make_env, make_reward, make_scenario
    from pathrl.config import compose
    from pathrl.feasible_set import evaluate_feasible_set
    from pathrl.run_dir import RunDir

    base = tmp_path_factory.mktemp("runs")
    cfg = compose(["debug=smoke"])
    run = RunDir(base / "run")
    run.config_path.parent.mkdir(parents=True)
    OmegaConf.save(cfg, run.config_path)
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    torch.manual_seed(0)
    net = make_actor(make_env(cfg, scenario, reward, num_envs=1), list(cfg.agent.hidden)).module
    run.export_policy(net)
    with torch.no_grad():
        fs = evaluate_feasible_set(net, eval_env_factory(cfg, scenario, reward), grid=3)
    run.save_feasible_set(fs)
    trunc, nojson = base / "trunc", base / "nojson"
    shutil.copytree(run.path, trunc)
    data = (trunc / "policy.pt2").read_bytes()
    (trunc / "policy.pt2").write_bytes(data[: len(data) // 2])
    shutil.copytree(run.path, nojson)
    (nojson / "feasible_set.json").unlink()
    return {"run": run.path, "trunc": trunc, "nojson": nojson}


def _immutable(path: Path, on: bool) -> bool:
    """Make ``path`` read-only even for root (``chattr +i``; ``chmod`` otherwise); whether it worked."""
    if os.geteuid() != 0:
        path.chmod(0o555 if on else 0o755)
        return True
    if shutil.which("chattr") is None:
        return False
    return subprocess.run(["chattr", "+i" if on else "-i", str(path)], capture_output=True).returncode == 0


def prepare(setup: str | None, tmp: Path, ro: Path) -> None:
    """The state of ``tmp`` (and ``ro``) a case needs; ``ro`` is made read-only afterwards by the caller."""
    if setup == "checkpoints_file":
        (tmp / "run").mkdir()
        (tmp / "run" / "checkpoints").write_text("a file where the run keeps its checkpoints\n")
    elif setup == "file":
        (tmp / "file").write_text("a file\n")
    elif setup == "probe_full":  # the run directory's probe file writes into /dev/full: no space left
        (tmp / "run").mkdir()
        (tmp / "run" / ".pathrl-write-probe").symlink_to("/dev/full")
    elif setup == "checkpoint_full":  # the first checkpoint writes into /dev/full, after a batch of training
        (tmp / "run" / "checkpoints").mkdir(parents=True)
        (tmp / "run" / "checkpoints" / ".last.pt.tmp").symlink_to("/dev/full")
    elif setup == "mcap_garbage":  # MCAP's magic, then no MCAP record
        (tmp / "bad.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 40)
    elif setup == "mcap_empty":
        (tmp / "empty.mcap").write_bytes(b"")
    elif setup == "mcap_dir":
        (tmp / "d.mcap").mkdir()
    elif setup == "empty_dir":
        (tmp / "empty").mkdir()
    elif setup in ("bad_config", "list_config", "policy_dir"):  # a run whose config or policy is damaged
        (tmp / "bad" / ".hydra").mkdir(parents=True)
        (tmp / "bad" / "policy.pt2").write_bytes(b"PK\x03\x04 not a program")
        config = {"bad_config": "seed: [1\n  env: {\n", "list_config": "- 1\n- 2\n"}.get(setup, "seed: 0\n")
        (tmp / "bad" / ".hydra" / "config.yaml").write_text(config)
        if setup == "policy_dir":
            (tmp / "bad" / "policy.pt2").unlink()
            (tmp / "bad" / "policy.pt2").mkdir()
    elif setup == "ro_run":
        (ro / "keep").write_text("the read-only directory's own file\n")


def fill(text: str, tmp: Path, ro: Path, runs: dict) -> str:
    """``{tmp}``, ``{ro}``, ``{run}``, ``{trunc}``, ``{nojson}`` replaced (other braces are the config's)."""
    for name, path in {"tmp": tmp, "ro": ro, **runs}.items():
        text = text.replace("{" + name + "}", str(path))
    return text


def command(case: Case, tmp: Path, ro: Path, runs: dict) -> tuple[str, list[str]]:
    args = [fill(a, tmp, ro, runs) for a in case.args]
    if case.tool == "train":
        flags = [a for a in args if a.startswith("-")]
        words = ["debug=smoke", *(a for a in args if not a.startswith("-"))]
        if case.run_dir is not None:
            words.append(f"hydra.run.dir={fill(case.run_dir, tmp, ro, runs)}")
        args = [*flags, *words]
    return MODULES.get(case.tool, f"pathrl.{case.tool}"), args


# ----------------------------------------------------------------------------- the table
# the cases that train until their fault (seconds of work each) and the further values of a group's key rules: slow
PARAMS = [pytest.param(c, id=c.id, marks=[pytest.mark.slow] if c.works or c.slow else []) for c in CASES]


@pytest.mark.parametrize("case", PARAMS)
def test_bad_input_is_one_line_and_writes_nothing(case, tmp_path, runs, forker):
    ro = tmp_path / "ro"
    ro.mkdir()
    prepare(case.setup, tmp_path, ro)
    if case.setup in ("ro_run", "ro_parent") and not _immutable(ro, True):
        pytest.skip("cannot make a directory read-only here (root without chattr)")
    try:
        module, args = command(case, tmp_path, ro, runs)
        needle = fill(case.needle, tmp_path, ro, runs)
        shared = {k: tree(v) for k, v in runs.items()}
        before, checkout = tree(tmp_path), checkout_state()
        code, out, err = execute(None if case.spawn else forker, module, args, _clean_env(), tmp_path)
        after = tree(tmp_path)
    finally:
        _immutable(ro, False)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    shown = f"exit {code}\n--- stderr\n{err[-3000:]}\n--- stdout\n{out[-1000:]}"
    assert code == case.code, shown
    assert lines and lines[-1].startswith("error: "), shown
    assert needle in lines[-1], shown
    assert "Traceback" not in err, shown
    assert {k: tree(v) for k, v in runs.items()} == shared, "the shared runs changed"
    assert checkout_state() == checkout, "a file appeared in the checkout (logs/runs, logs/multiruns, top level)"
    if case.works:  # it trained until the fault: its work stays, no half-written temporary file
        assert not [p for p in after if Path(p).name.startswith(".") and ".tmp" in Path(p).name], sorted(after)
    elif case.setup == "probe_full":  # the probe removed its own (here: the symlink into /dev/full)
        assert {k: v for k, v in before.items() if not k.endswith(".pathrl-write-probe")} == after
    else:
        assert after == before, "files written: " + ", ".join(sorted(set(after) ^ set(before)))


def test_the_table_is_large_and_covers_every_tool():
    assert len(CASES) >= 200 and len({c.id for c in CASES}) == len(CASES)
    tools = {"train", "evaluate", "compare", "plan", "inspect", "figures", "bench", "sweep", "export"}
    assert {c.tool for c in CASES} == tools
    assert {c.code for c in CASES} == {1, 2}


# ----------------------------------------------------------------------------- the traceback switches
@pytest.mark.parametrize("switch", ["PATHRL_TRACEBACK", "HYDRA_FULL_ERROR"])
def test_the_switch_shows_the_traceback(switch, tmp_path, forker):
    args = ["debug=smoke", "env.num_envs=0", f"hydra.run.dir={tmp_path}/run"]
    code, _, err = execute(forker, "pathrl.train", args, _clean_env(**{switch: "1"}), tmp_path)
    assert code == 1 and "Traceback (most recent call last)" in err, err
    assert "ConfigError: env.num_envs must be a positive int, got 0" in err, err
    assert not (tmp_path / "run").exists()


def test_a_tool_shows_the_traceback_with_the_switch(tmp_path, forker):
    env = _clean_env(PATHRL_TRACEBACK="1")
    code, _, err = execute(forker, "pathrl.evaluate", [f"run={tmp_path}/nope"], env, tmp_path)
    assert code == 1 and "Traceback (most recent call last)" in err and "ConfigError: run=" in err, err


# ----------------------------------------------------------------------------- a full disk, for real
@pytest.fixture
def tiny_disk(tmp_path, request):
    """A tmpfs of ``request.param`` bytes (``mount -t tmpfs``: root only; skipped elsewhere)."""
    where = tmp_path / "disk"
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    out = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={request.param}", "tmpfs", str(where)], capture_output=True
    )
    if out.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({out.stderr.decode().strip()})")
    yield where
    subprocess.run(["umount", str(where)], check=True)


@pytest.mark.slow
@pytest.mark.parametrize("tiny_disk", ["120k", "200k", "450k"], indirect=True)
def test_a_full_disk_is_one_line_naming_the_file(tiny_disk):
    """A smoke run on a disk too small for it (a real tmpfs; the sizes fill it at the first metrics and episode
    log writes, inside the first checkpoint's replay-buffer chunk, at its last.pt): one line naming the file
    that could not be written, exit status 1, no traceback (at interpreter exit neither), no half-written
    temporary file; the smoke run needs about 740 KB."""
    run = tiny_disk / "run"
    args = ["debug=smoke", "logging.progress=false", f"hydra.run.dir={run}"]
    code, out, err = spawn("pathrl.train", args, ROOT, _clean_env())
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1, f"exit {code}\n{err[-3000:]}"
    assert "Traceback" not in err, err[-3000:]
    assert len(lines) == 1 and lines[0].startswith(f"error: {run}/"), err[-3000:]
    assert "No space left on device" in lines[0] or "cannot write it" in lines[0], lines
    assert not [p for p in run.rglob(".*") if ".tmp" in p.name], sorted(run.rglob("*"))
