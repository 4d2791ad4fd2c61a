"""The wheel test: pathrl as a user installs it, away from the checkout (`make wheel-test`, in .ci/run).

1. Builds the wheel from a copy of the checkout's files (tracked and not ignored, so a stale ``build/``
   or an ignored file cannot slip in) and checks what it holds: every ``pathrl/conf/**/*.yaml``,
   ``pathrl/native/plan.c``, every module, and ``hydra_plugins/pathrl_sweeper`` and
   ``hydra_plugins/pathrl_searchpath`` as a namespace package (no ``hydra_plugins/__init__.py``).
2. Installs it into a fresh virtual environment: ``torch==2.13.0`` first (as the Makefile does, a CPU
   wheel here), then ``<wheel>[onnx]`` with its dependencies; no editable install, no ``PYTHONPATH``.
   ``pathrl`` and both plugins must import from that environment, never from the checkout.
3. From an empty directory whose ``conf/scenario/my_map.yaml`` is a map of its own:
   ``pathrl.train debug=smoke scenario=my_map``, then with ``$PATHRL_CONFIG_DIR`` naming another
   ``my_map.yaml`` (searched before ``./conf``) and an ``apf_delta.yaml`` that replaces the shipped one
   (that run also exports ``policy.onnx``), ``pathrl.evaluate``, ``pathrl.inspect``,
   ``pathrl.plan`` (backend c, compiled from the installed ``plan.c``, and torch) on the first run,
   ``pathrl.plan scenario=triple start=[400,400]`` with no run (the shipped any-map policy),
   and a 2-trial smoke sweep (``-m hydra/sweeper=optuna``, pathrl's sweeper) on the user's map.

Each step checks a number computed here in plain Python or by another tool: the grid's free starts
counted from the user's zones, the final evaluation's outcomes against the MCAP log's, the C port's
outcomes against the training's, the last segment of a planned path against the goal disc, each
trial's objective in the study database against its run directory.

    .venv/bin/python .ci/wheel_test.py            # KEEP=1 keeps the temporary directory
"""

from __future__ import annotations

import csv
import json
import math
import os
import resource
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import Counter
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PY = os.environ.get("PY", "python3")  # the interpreter the fresh environment is made from
TORCH = "torch==2.13.0"  # the Makefile's pin, installed first (a CPU wheel on the CI machine)
SCAN_WARNING = "Hydra could not discover plugins"
# the user's maps: two zones in ./conf; the same name with a third zone in $PATHRL_CONFIG_DIR
MY_MAP = {
    "name": "my_map",
    "zones": [{"center": [0, 0], "radius": 150}, {"center": [-260, 240], "radius": 110}],
    "goal": [-250, -400],
    "goal_radius": 20,
    "start_region": [[-500, 500], [-500, 500]],
    "world": [[-750, 750], [-750, 750]],
    "start": None,
    "start_spread": 0,
}
MY_MAP_ENV = {**MY_MAP, "zones": [*MY_MAP["zones"], {"center": [300, 300], "radius": 90}]}
T0 = time.monotonic()


class Failed(AssertionError):
    pass


def check(cond: bool, what: str) -> None:
    if not cond:
        raise Failed(what)
    print(f"  ok: {what}")


def cpu_seconds() -> float:
    """The CPU time of this script's finished child processes (a measure that a busy machine does not inflate)."""
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def step(title: str) -> None:
    print(f"[{time.monotonic() - T0:6.1f} s, CPU {cpu_seconds():5.1f} s] {title}", flush=True)


def run(cmd: list[str], cwd: Path, env: dict | None = None, timeout: float = 300) -> str:
    """``cmd`` in ``cwd``; its stdout + stderr, or :class:`Failed` with their tail."""
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise Failed(f"exit {proc.returncode}: {' '.join(map(str, cmd))}\n{out[-4000:]}")
    return out


def free_starts(scenario: dict, n: int) -> list[tuple[float, float]]:
    """The ``n x n`` grid over the start square without the points strictly inside a zone or outside the world."""
    (x0, x1), (y0, y1) = scenario["start_region"]
    (wx0, wx1), (wy0, wy1) = scenario["world"]
    pts = []
    for j in range(n):
        for i in range(n):
            x, y = x0 + (x1 - x0) * i / (n - 1), y0 + (y1 - y0) * j / (n - 1)
            inside = any(math.dist((x, y), z["center"]) < z["radius"] for z in scenario["zones"])
            if not inside and wx0 <= x <= wx1 and wy0 <= y <= wy1:
                pts.append((x, y))
    return pts


def mine(saved: dict, user: dict) -> bool:
    """Whether a run's saved config group holds the user's file's values (defaults may add keys)."""
    return all(key in saved and saved[key] == value for key, value in user.items())


def segment_distance(p, q, c) -> float:
    """The distance from point ``c`` to the segment ``p -> q``."""
    (px, py), (qx, qy), (cx, cy) = p, q, c
    dx, dy = qx - px, qy - py
    t = 0.0 if dx == dy == 0 else max(0.0, min(1.0, ((cx - px) * dx + (cy - py) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px + t * dx - cx, py + t * dy - cy)


def check_flown(path: list, scenario: dict, goal: str) -> None:
    """A flown path of ``scenario`` (its ``goal``, ``goal_radius``, ``zones``) ends in the goal disc, named ``goal``
    in the report, and no segment enters a zone."""
    gap = segment_distance(path[-2], path[-1], scenario["goal"])
    check(gap <= scenario["goal_radius"], f"its path's last segment enters {goal} ({gap:.1f} from the goal)")
    zones = scenario["zones"]
    clear = min(segment_distance(p, q, z["center"]) - z["radius"] for p, q in zip(path, path[1:]) for z in zones)
    check(clear >= 0, f"and no segment enters a zone (closest {clear:.1f} outside)")


def build_wheel(tmp: Path) -> Path:
    step("build the wheel from the checkout's files")
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.decode()
    src = tmp / "src"
    for rel in filter(None, listed.split("\0")):
        if (ROOT / rel).is_file():  # a tracked file deleted in the work tree is not copied
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, src / rel)
    pip = ROOT / ".venv" / "bin" / "pip"
    # the build backend is .venv's setuptools (the Makefile installs pyproject's build-system requirement)
    build = ["wheel", "-q", "--no-deps", "--no-build-isolation", "--check-build-dependencies"]
    run([str(pip), *build, str(src), "-w", str(tmp / "W")], cwd=tmp)
    (wheel,) = (tmp / "W").glob("pathrl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    print(f"  {wheel.name}: {len(names)} files")
    confs = {p.relative_to(src).as_posix() for p in (src / "pathrl" / "conf").rglob("*.yaml")}
    check(len(confs) > 20 and confs <= names, f"the wheel holds every pathrl/conf/**/*.yaml ({len(confs)})")
    modules = {p.relative_to(src).as_posix() for p in (src / "pathrl").rglob("*.py")}
    check(modules <= names, f"the wheel holds every pathrl module ({len(modules)}): missing {sorted(modules - names)}")
    check("pathrl/native/plan.c" in names, "the wheel holds pathrl/native/plan.c")
    check("pathrl/py.typed" in names, "the wheel holds pathrl/py.typed (PEP 561: pathrl's type hints)")
    shipped = {f"pathrl/policies/any_map/{n}" for n in ("config.yaml", "policy.pt2", "policy.onnx", "source.txt")}
    check(shipped <= names, f"the wheel holds the shipped any-map policy: missing {sorted(shipped - names)}")
    for plugin in ("pathrl_sweeper", "pathrl_searchpath"):
        check(f"hydra_plugins/{plugin}/{plugin}.py" in names, f"the wheel holds hydra_plugins/{plugin}")
    check("hydra_plugins/__init__.py" not in names, "hydra_plugins is a namespace package (no __init__.py)")
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    check(tops == {"pathrl", "hydra_plugins"}, f"nothing else at the wheel's top level: {sorted(tops)}")
    entry = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
    check("pathrl_sweeper" in entry and "pathrl_searchpath" in entry, "both plugins are hydra.plugins entry points")
    return wheel


def install(tmp: Path, wheel: Path) -> Path:
    step(f"a fresh virtual environment: {TORCH}, then {wheel.name}[onnx] with its dependencies")
    t = time.monotonic()
    venv = tmp / "venv"
    run([PY, "-m", "venv", str(venv)], cwd=tmp)
    # --no-compile: no .pyc of torch's 10,000 modules ahead of time (Python writes those it imports)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-compile", "--disable-pip-version-check"]
    run([*pip, TORCH], cwd=tmp, timeout=600)
    t_torch = time.monotonic() - t
    run([*pip, f"{wheel}[onnx]"], cwd=tmp, timeout=600)
    print(f"  installed in {time.monotonic() - t:.0f} s ({t_torch:.0f} s of it torch)")
    return venv / "bin" / "python"


def user_env(tmp: Path, **extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PATHRL_CONFIG_DIR", "VIRTUAL_ENV")}
    # the C backend's library is compiled from the installed plan.c into this directory
    env.update(OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1", PATHRL_NATIVE_DIR=str(tmp / "native"), **extra)
    return env


def check_isolation(python: Path, work: Path, env: dict) -> Path:
    """The installed ``pathrl`` package's directory, after checking that it is the fresh environment's."""
    step("the installed pathrl, not the checkout's")
    probe = (
        "import json, sys, importlib.metadata as m, pathrl, hydra_plugins, hydra_plugins.pathrl_sweeper as s,"
        " hydra_plugins.pathrl_searchpath as p;"
        "print(json.dumps({'files': [pathrl.__file__, s.__file__, p.__file__], 'ns': list(hydra_plugins.__path__),"
        " 'path': sys.path, 'direct_url': m.distribution('pathrl').read_text('direct_url.json')}))"
    )
    info = json.loads(run([str(python), "-c", probe], cwd=work, env=env).strip().splitlines()[-1])
    site = python.parents[1].resolve()
    files = [Path(f).resolve() for f in info["files"]]
    check(all(site in f.parents for f in files), f"pathrl and both plugins import from {site}: {info['files']}")
    inside = [e for e in info["path"] + info["ns"] if e and (Path(e).resolve() == ROOT or ROOT in Path(e).parents)]
    check(not inside, f"the checkout is not on sys.path nor in hydra_plugins' path: {inside}")
    check("editable" not in (info["direct_url"] or ""), "not an editable install")
    return files[0].parent


def train_with_user_map(python: Path, work: Path, tmp: Path) -> Path:
    step("python -m pathrl.train debug=smoke scenario=my_map (./conf/scenario/my_map.yaml)")
    out = run([str(python), "-m", "pathrl.train", "debug=smoke", "scenario=my_map"], cwd=work, env=user_env(tmp))
    check(SCAN_WARNING not in out, "no plugin-scan warning")
    (run_dir,) = (work / "logs" / "runs").iterdir()
    check(run_dir.name.endswith("_my_map_apf_delta_s0"), f"the run directory is under ./logs/runs: {run_dir.name}")
    cfg = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())
    check(mine(cfg["scenario"], MY_MAP), "the run's saved scenario is the user's my_map.yaml, zones and all")
    fs = json.loads((run_dir / "feasible_set.json").read_text())
    starts = free_starts(MY_MAP, fs["grid"]["n"])
    check(
        [tuple(s) for s in fs["starts"]] == starts,
        f"its {len(fs['starts'])} grid starts are the free points of the user's map (counted here: {len(starts)})",
    )
    counts = Counter(fs["outcomes"])
    check(counts == Counter({k: v for k, v in fs["counts"].items() if v}), f"its counts are its outcomes': {counts}")
    check(abs(fs["coverage"] - 100 * counts["success"] / len(starts)) < 1e-6, f"coverage {fs['coverage']:.2f} %")
    check(f"coverage {fs['coverage']:.2f}%" in out, "the run printed that coverage")
    return run_dir


def train_with_config_dir(python: Path, work: Path, tmp: Path, package: Path) -> None:
    step("the same with $PATHRL_CONFIG_DIR: its my_map.yaml (three zones) before ./conf's (two)")
    config_dir = tmp / "elsewhere"
    (config_dir / "scenario").mkdir(parents=True)
    (config_dir / "scenario" / "my_map.yaml").write_text(yaml.safe_dump(MY_MAP_ENV, sort_keys=False))
    # and a file named like a shipped one replaces it: the default reward, w2 doubled
    shipped = yaml.safe_load((package / "conf" / "reward" / "apf_delta.yaml").read_text())
    reward = {**shipped, "w2": 2 * shipped["w2"]}
    (config_dir / "reward").mkdir()
    (config_dir / "reward" / "apf_delta.yaml").write_text(yaml.safe_dump(reward, sort_keys=False))
    run_dir = tmp / "run_config_dir"
    # logging.onnx: policy.onnx exported at the finish by the installed pathrl.export (a forked process)
    short = ["training.stages.0.frames=512", "training.stages.1.frames=512", "logging.mcap=false", "logging.onnx=true"]
    cmd = [str(python), "-m", "pathrl.train", "debug=smoke", "scenario=my_map", f"hydra.run.dir={run_dir}", *short]
    run(cmd, cwd=work, env=user_env(tmp, PATHRL_CONFIG_DIR=str(config_dir)))
    cfg = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())
    check(mine(cfg["scenario"], MY_MAP_ENV), "the run's saved scenario is $PATHRL_CONFIG_DIR's my_map.yaml")
    check(mine(cfg["reward"], reward), f"and its reward the user's apf_delta.yaml (w2 {reward['w2']})")
    fs = json.loads((run_dir / "feasible_set.json").read_text())
    check(len(fs["starts"]) == len(free_starts(MY_MAP_ENV, fs["grid"]["n"])), "its grid avoids the third zone")
    size = (run_dir / "policy.onnx").stat().st_size if (run_dir / "policy.onnx").is_file() else 0
    check(size > 1000, f"it wrote policy.onnx ({size:,} bytes)")


def evaluate(python: Path, work: Path, tmp: Path, run_dir: Path) -> None:
    step("python -m pathrl.evaluate run=<run> evaluation.grid=21 (its points include the run's 11 x 11)")
    run([str(python), "-m", "pathrl.evaluate", f"run={run_dir}", "evaluation.grid=21"], cwd=work, env=user_env(tmp))
    out = run_dir / "eval" / "evaluation.grid=21" / "feasible_set.json"
    check(out.is_file(), f"wrote {out.relative_to(work)}")
    ev, fs = json.loads(out.read_text()), json.loads((run_dir / "feasible_set.json").read_text())
    check([tuple(s) for s in ev["starts"]] == free_starts(MY_MAP, 21), f"{len(ev['starts'])} free starts of 441")
    at = dict(zip(map(tuple, ev["starts"]), ev["outcomes"]))
    same = sum(at[tuple(s)] == o for s, o in zip(fs["starts"], fs["outcomes"]))
    check(same == len(fs["starts"]), f"the run's outcome at each of its {len(fs['starts'])} starts: {same} agree")


def inspect(python: Path, work: Path, tmp: Path, run_dir: Path) -> None:
    step("python -m pathrl.inspect <run> (the MCAP log)")
    text = run([str(python), "-m", "pathrl.inspect", str(run_dir)], cwd=work, env=user_env(tmp))
    check(all(f"\n{s} " in text for s in ("train", "eval", "grid", "all")), "its summary lists the episodes by stage")
    text = run([str(python), "-m", "pathrl.inspect", str(run_dir), "json=true"], cwd=work, env=user_env(tmp))
    summary = json.loads(text)
    fs = json.loads((run_dir / "feasible_set.json").read_text())
    grid = summary["stages"]["grid"]
    check(summary["scenario"] == "my_map", "the log's scenario is my_map")
    check(
        grid["episodes"] == len(fs["starts"]) and grid["outcomes"] == fs["counts"],
        f"the log's grid episodes are feasible_set.json's: {grid['episodes']}, {grid['outcomes']}",
    )


def plan(python: Path, work: Path, tmp: Path, run_dir: Path) -> None:
    fs = json.loads((run_dir / "feasible_set.json").read_text())
    starts = json.dumps(fs["starts"]).replace(" ", "")
    backend = "c" if shutil.which(os.environ.get("CC", "cc")) else "numpy"
    step(f"python -m pathrl.plan <run> starts=<its {len(fs['starts'])} grid starts> backend={backend}")
    out = tmp / f"plan_{backend}.json"
    cmd = [str(python), "-m", "pathrl.plan", f"run={run_dir}", f"starts={starts}", f"backend={backend}", f"json={out}"]
    run(cmd, cwd=work, env=user_env(tmp))
    if backend == "c":
        check(any((tmp / "native").glob("*.so")), "the C backend compiled the installed plan.c")
    ported = json.loads(out.read_text())
    same = sum(a == b for a, b in zip(ported["outcomes"], fs["outcomes"]))
    check(same == len(fs["outcomes"]), f"its outcomes are the training's evaluation's: {same} of {len(fs['outcomes'])}")
    check(ported["steps"] == fs["steps"], "and so are its steps")
    successes = [s for s, o in zip(fs["starts"], fs["outcomes"]) if o == "success"]
    check(bool(successes), f"the run has successful starts ({len(successes)})")
    start = json.dumps(successes[0]).replace(" ", "")
    step(f"python -m pathrl.plan <run> start={start} (torch)")
    out = tmp / "plan_one.json"
    cmd = [str(python), "-m", "pathrl.plan", f"run={run_dir}", f"start={start}", f"json={out}"]
    text = run(cmd, cwd=work, env=user_env(tmp))
    check("1/1 success" in text, "it prints a success")
    check_flown(json.loads(out.read_text())["paths"][0], MY_MAP, "the goal disc")


def sweep(python: Path, work: Path, tmp: Path) -> None:
    step("python -m pathrl.train -m hydra/sweeper=optuna debug=smoke hydra.sweeper.n_trials=2 scenario=my_map")
    tiny = ["logging.mcap=false", "training.stages.0.frames=1024", "training.stages.1.frames=512"]
    cmd = [str(python), "-m", "pathrl.train", "-m", "hydra/sweeper=optuna", "debug=smoke", "hydra.sweeper.n_trials=2"]
    out = run([*cmd, "scenario=my_map", *tiny], cwd=work, env=user_env(tmp), timeout=400)
    check(SCAN_WARNING not in out, "no plugin-scan warning")
    study = work / "sweeps" / "my_map_apf_delta_smoke"
    for name in ("study.db", "best.yaml", "trials.csv", "optimization_history.png"):
        check((study / name).is_file(), f"pathrl's sweeper wrote {study.relative_to(work)}/{name}")
    db = sqlite3.connect(study / "study.db")
    values = dict(
        db.execute(
            "SELECT t.number, v.value FROM trials t JOIN trial_values v ON v.trial_id = t.trial_id"
            " WHERE t.state = 'COMPLETE' ORDER BY t.number"
        ).fetchall()
    )
    params = dict(
        db.execute(
            "SELECT p.param_name, p.param_value FROM trial_params p JOIN trials t ON p.trial_id = t.trial_id"
            " WHERE t.number = 0"
        ).fetchall()
    )
    db.close()
    check(sorted(values) == [0, 1], f"two complete trials in the study database: {values}")
    check(params == {"reward.w1": 5000.0, "reward.w2": 10.0, "reward.w3": 0.1}, f"trial 0 is the enqueued {params}")
    best = yaml.safe_load((study / "best.yaml").read_text())
    check(best["trial"] == max(values, key=values.get), f"best.yaml's trial {best['trial']} has the study's best value")
    with open(study / "trials.csv", newline="") as f:
        rows = {int(r["number"]): r for r in csv.DictReader(f)}
    objective = best.get("objective", "feasible_area")
    for number, value in values.items():
        trial = study / "trials" / str(number)
        area = json.loads((trial / "feasible_set.json").read_text())["feasible_area"]
        name = yaml.safe_load((trial / ".hydra" / "config.yaml").read_text())["scenario"]["name"]
        row = rows[number]
        check(
            name == "my_map" and math.isclose(float(row["feasible_area"]), area, rel_tol=1e-9),
            f"trial {number}: my_map, trials.csv's feasible_area is its run's {area:,.0f}",
        )
        check(math.isclose(float(row[objective]), value, rel_tol=1e-12), f"and its {objective} the study's {value}")
    words = run([str(python), "-m", "pathrl.sweep", "best", str(study)], cwd=work, env=user_env(tmp)).split()
    check(set(best["overrides"]) <= set(words), f"pathrl.sweep best prints best.yaml's overrides: {' '.join(words)}")


def plan_shipped(python: Path, work: Path, tmp: Path) -> None:
    step("python -m pathrl.plan scenario=triple start=[400,400] (no run: the shipped any-map policy)")
    out = tmp / "plan_shipped.json"
    cmd = [str(python), "-m", "pathrl.plan", "scenario=triple", "start=[400,400]", f"json={out}"]
    text = run(cmd, cwd=work, env=user_env(tmp))
    check("1/1 success" in text and "the shipped any-map policy on triple" in text, "it prints a success")
    triple = yaml.safe_load((ROOT / "pathrl" / "conf" / "scenario" / "triple.yaml").read_text())
    check_flown(json.loads(out.read_text())["paths"][0], triple, "triple's goal disc")


def main() -> int:
    tmp = Path(tempfile.mkdtemp(prefix="pathrl-wheel-"))
    print(f"wheel test in {tmp}")
    ok = False
    try:
        wheel = build_wheel(tmp)
        python = install(tmp, wheel)
        work = tmp / "work"  # the user's directory: nothing but their map
        (work / "conf" / "scenario").mkdir(parents=True)
        (work / "conf" / "scenario" / "my_map.yaml").write_text(yaml.safe_dump(MY_MAP, sort_keys=False))
        package = check_isolation(python, work, user_env(tmp))
        run_dir = train_with_user_map(python, work, tmp)
        train_with_config_dir(python, work, tmp, package)
        evaluate(python, work, tmp, run_dir)
        inspect(python, work, tmp, run_dir)
        plan(python, work, tmp, run_dir)
        plan_shipped(python, work, tmp)
        sweep(python, work, tmp)
        ok = True
    except (Failed, subprocess.TimeoutExpired) as err:
        print(f"FAILED: {err}", file=sys.stderr)
    finally:
        print(
            f"wheel test {'passed' if ok else 'FAILED'} in {time.monotonic() - T0:.0f} s"
            f" ({cpu_seconds():.0f} s of CPU in its processes)"
        )
        if ok and not os.environ.get("KEEP"):
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            print(f"kept {tmp}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
