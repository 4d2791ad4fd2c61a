"""The default sweep objective, ``area_frames_path`` (docs/sweeps.md, *The default objective*): trials ranked
by feasible-set area first, then by training frames, then by median path ratio, as one number.

The ranking is checked by hand (numbers worked out here from the stated scale, 2**23 frames to one
grid start), through hand-made studies (best.yaml follows it) and through a smoke sweep, whose
trials all reach the same area on the same frames and are told apart by their paths.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import optuna
import pytest
import yaml
from optuna.trial import TrialState

from pathrl.errors import ConfigError
from pathrl.sweep import objectives as obj

ROOT = Path(__file__).resolve().parents[1]
STUDY = "single_apf_delta_smoke"  # the default study of debug=smoke: area_frames_path adds no suffix
SCALE = 2**23  # frames per grid start: area_frames_path = cells - (frames + 1 - 1/ratio) / 2**23

optuna.logging.set_verbosity(optuna.logging.WARNING)


def by_hand(cells: int, frames: int, ratio: float | None) -> float:
    """The documented formula, written out: the path term is ``1 - 1/ratio``, ``1 - 2**-12`` without a path."""
    term = 1.0 - 2.0**-12 if ratio is None else 1.0 - 1.0 / ratio
    return cells - (frames + term) / SCALE


# ----------------------------------------------------------------------------- the ranking by hand
def test_the_scale_by_hand():
    """Values worked out by hand: 2**20 frames are an eighth of a start; a median path 1.25 x the optimum
    is a path term of 0.2 (1 - 1/1.25), worth 0.2 / 2**23 of a start."""
    assert obj.rank_value(10, 2**20, 1.25) == pytest.approx(10 - 0.125 - 0.2 / 8388608, abs=1e-14)
    assert obj.rank_value(10, 2**20, 1.25) == pytest.approx(9.874999976158142, abs=1e-14)
    assert obj.rank_value(8412, 0, 1.0) == 8412.0  # no frames, the exact optimum: the area alone
    assert obj.path_term(1.0) == 0.0 and obj.path_term(1.25) == pytest.approx(0.2, abs=1e-15)
    assert obj.path_term(0.999) == 0.0  # a hair below the optimum (float rounding): the optimum
    assert obj.path_term(None) == obj.path_term(math.inf) == obj.PATH_WORST == 1.0 - 1.0 / 4096
    assert obj.path_term(1e6) == obj.PATH_WORST  # 4096 and more: tied with no path at all
    assert obj.FRAMES_CAP == SCALE - 1
    # the largest possible subtrahend stays below one start
    assert obj.rank_value(8412, obj.FRAMES_CAP, None) > 8411.0
    assert obj.rank_value(8412, 10**9, None) == obj.rank_value(8412, obj.FRAMES_CAP, None)  # frames beyond the cap tie
    for cells, frames, ratio in ((7, 3072, 1.0164338757733828), (8412, 245760, 1.018), (57, 1, None)):
        assert obj.rank_value(cells, frames, ratio) == by_hand(cells, frames, ratio)


def test_equal_areas_fewer_frames_win():
    """The same area (8,412 starts): 245,760 frames beat 262,144, whatever the paths."""
    fast_crooked = obj.rank_value(8412, 245760, 1.5)
    slow_straight = obj.rank_value(8412, 262144, 1.0)
    assert fast_crooked > slow_straight
    # by hand: 16,384 frames apart, 1/512 of a start, less the path terms' difference (1/3) / 2**23
    assert fast_crooked - slow_straight == pytest.approx(16384 / SCALE - (1 / 3) / SCALE, rel=1e-6)


def test_a_larger_area_beats_a_faster_run():
    """One start more (the area of one grid cell) outranks the fastest, straightest run with one start fewer."""
    bigger_slowest = obj.rank_value(8412, obj.FRAMES_CAP, None)
    smaller_fastest = obj.rank_value(8411, 0, 1.0)
    assert bigger_slowest > smaller_fastest == 8411.0
    assert math.ceil(bigger_slowest) == 8412 and math.ceil(obj.rank_value(8411, 1, 1.0)) == 8411


def test_equal_area_and_frames_the_shorter_median_path_wins():
    assert obj.rank_value(8412, 245760, 1.0123) > obj.rank_value(8412, 245760, 1.0124) > obj.rank_value(8412, 245760, 2)
    assert obj.rank_value(8412, 245760, 3.0) > obj.rank_value(8412, 245760, None)  # no path: behind every path
    # told apart at 1e-4 on a 10,000-start grid (the stated resolution, about 1e-5)
    assert obj.rank_value(10000, 10**6, 1.0001) > obj.rank_value(10000, 10**6, 1.0002)


# ----------------------------------------------------------------------------- a run directory
def fake_run(run_dir: Path, successes: int, starts: int, frames: int, free_area: float = 819044.263153228) -> Path:
    """A finished run's files as pathrl.train writes them (feasible_set.json, the elapsed_s metric), no policy."""
    (run_dir / "metrics" / "scalars" / "time").mkdir(parents=True)
    coverage = 100.0 * successes / starts
    doc = {
        "coverage": coverage,
        "feasible_area": coverage / 100.0 * free_area,
        "free_area": free_area,
        "grid": {"n": 101, "points": 10201, "starts": starts},
        "counts": {"success": successes, "collision": starts - successes},
        "outcomes": ["success"] * successes + ["collision"] * (starts - successes),
    }
    (run_dir / "feasible_set.json").write_text(json.dumps(doc))
    rows = f"{frames // 2},10.5\n{frames},21.25\n"
    (run_dir / "metrics" / "scalars" / "time" / "elapsed_s.csv").write_text(rows)
    return run_dir


def test_criteria_of_a_run_directory(tmp_path, monkeypatch):
    """The area in starts from feasible_set.json's counts, the frames from elapsed_s.csv's last row; without
    policy.pt2 the median path cannot be measured: the worst path term, with the reason."""
    run = fake_run(tmp_path / "run", successes=8411, starts=8412, frames=245760)
    crit = obj.rank_criteria(run)
    assert crit["area_cells"] == 8411 and crit["starts"] == 8412 and crit["frames"] == 245760
    assert crit["feasible_area"] == pytest.approx(8411 / 8412 * 819044.263153228)
    assert crit["cell_area"] == pytest.approx(819044.263153228 / 8412)  # 97.4: about one 10 x 10 grid cell
    assert crit["training_s"] == 21.25 and crit["median_path_ratio"] is None
    assert "policy.pt2" in crit["path_reason"] or "no such file" in crit["path_reason"], crit["path_reason"]
    assert crit["area_frames_path"] == by_hand(8411, 245760, None)
    assert obj.read(obj.RANK, run) == crit["area_frames_path"]
    assert obj.read("training_frames", run) == 245760.0
    details = {}
    assert obj.read_all([obj.RANK], run, details=details) == [crit["area_frames_path"]]
    assert details["criteria"] == crit

    monkeypatch.setattr(obj, "_median_path_ratio", lambda run_dir: 1.25)
    assert obj.rank_criteria(run)["area_frames_path"] == 8411 - (245760 + 0.2) / SCALE

    (run / "metrics" / "scalars" / "time" / "elapsed_s.csv").unlink()
    with pytest.raises(obj.ObjectiveUnavailable, match="elapsed_s.csv: no such file"):
        obj.read_all([obj.RANK], run)


# ----------------------------------------------------------------------------- hand-made studies
# (cells, frames, median path ratio) by hand; None: a failed trial
HAND = {
    "slow": (100, 8192, 1.01),  # same area as fast, twice the frames
    "fast": (100, 4096, 1.05),  # beats slow
    "straight": (100, 4096, 1.02),  # same area and frames as fast, a shorter path: beats fast
    "failed": None,
    "big": (101, obj.FRAMES_CAP, None),  # one start more: beats all, slowest and without a path
}


def hand_study(names: list[str], storage: str | None = None) -> optuna.Study:
    from optuna.distributions import FloatDistribution
    from optuna.trial import create_trial

    from pathrl.sweep import studies

    storage = storage or optuna.storages.InMemoryStorage()
    study = studies.load_or_create(storage, "by_hand", "maximize", objectives=[obj.RANK])
    dist = {"reward.w1": FloatDistribution(500.0, 50000.0, log=True)}
    for i, name in enumerate(names):
        params = {"reward.w1": 1000.0 + i}
        if HAND[name] is None:
            study.add_trial(create_trial(state=TrialState.FAIL, params=params, distributions=dist))
            continue
        cells, frames, ratio = HAND[name]
        crit = {
            "feasible_area": cells * 97.5,
            "area_cells": cells,
            "frames": frames,
            "median_path_ratio": ratio,
            "training_s": frames / 1000.0,
        }
        value = obj.rank_value(cells, frames, ratio)
        study.add_trial(
            create_trial(value=value, params=params, distributions=dist, user_attrs={"criteria": crit, "run_dir": name})
        )
    return study


@pytest.mark.parametrize(
    ("names", "expected"),
    [
        (["slow", "fast"], "fast"),  # equal areas: the fewer frames
        (["fast", "slow"], "fast"),  # whatever the order
        (["slow", "fast", "straight"], "straight"),  # equal areas and frames: the shorter path
        (["slow", "failed", "fast", "straight", "big"], "big"),  # one start more beats every faster run
        (["big", "straight"], "big"),
    ],
)
def test_best_yaml_follows_the_ranking(tmp_path, names, expected):
    from pathrl.sweep import studies
    from pathrl.sweep.outputs import write_outputs

    study = hand_study(names)
    doc = write_outputs(study, tmp_path, plots=False)
    text = (tmp_path / "best.yaml").read_text()
    best = yaml.safe_load(text)
    assert best == doc and best["trial"] == names.index(expected) and best["run_dir"] == expected
    assert best["objective"] == "area_frames_path" and best["direction"] == "maximize"
    cells, frames, ratio = HAND[expected]
    assert best["value"] == by_hand(cells, frames, ratio)
    assert best["criteria"]["area_cells"] == cells and best["criteria"]["frames"] == frames
    assert best["criteria"]["median_path_ratio"] == ratio
    assert "fixed" in best and "criteria" not in best["fixed"]
    assert "# Ranked by the most feasible grid starts, then the fewest training frames" in text
    assert f"best area_frames_path {best['value']!r} at trial {best['trial']}" in studies.summary(study)
    with open(tmp_path / "trials.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert list(table[0])[:8] == [
        "number",
        "state",
        "area_frames_path",
        "feasible_area",
        "area_cells",
        "frames",
        "median_path_ratio",
        "training_s",
    ]
    for row, name in zip(table, names):
        if HAND[name] is None:
            assert row["state"] == "FAIL" and row["area_frames_path"] == row["frames"] == row["area_cells"] == ""
            continue
        cells, frames, ratio = HAND[name]
        assert float(row["area_frames_path"]) == by_hand(cells, frames, ratio)
        assert (int(row["area_cells"]), int(row["frames"])) == (cells, frames)
        assert row["median_path_ratio"] == ("" if ratio is None else repr(ratio))
    # the order of the table's values is the ranking's
    ranked = sorted((r for r in table if r["state"] == "COMPLETE"), key=lambda r: -float(r["area_frames_path"]))
    assert ranked[0]["number"] == str(names.index(expected))


def test_the_keys_and_the_study_names():
    """area_frames_path: maximised, a study's one objective, the default study's name unchanged; the area alone
    is a study of its own name; a study of the one objective is not resumed with the other."""
    from pathrl.sweep import storage_for, studies, study_name_for
    from pathrl.sweep.__main__ import compose_sweep_config

    assert obj.resolve("maximize", None, ["area_frames_path"], 0.1) == (["maximize"], ["area_frames_path"], 0.1)
    with pytest.raises(ConfigError, match="direction must be maximize for area_frames_path, got 'minimize'"):
        obj.resolve("minimize", None, ["area_frames_path"], 0.1)
    with pytest.raises(ConfigError, match=r"area_frames_path is a study's one objective \(it ranks by feasible_area"):
        obj.resolve(None, ["maximize", "maximize"], ["feasible_area", "area_frames_path"], 0.1)

    cfg = compose_sweep_config(["debug=smoke"])
    assert list(cfg.hydra.sweeper.objectives) == ["area_frames_path"]  # the default, conf/hydra/sweeper/optuna.yaml
    assert study_name_for(cfg) == STUDY and storage_for(cfg).endswith(f"{STUDY}/study.db")
    assert study_name_for(compose_sweep_config(["hydra.sweeper.objectives=[feasible_area]"])) == (
        "single_apf_delta_feasible_area"
    )
    assert study_name_for(compose_sweep_config(["hydra.sweeper.objectives=null"])) == "single_apf_delta_feasible_area"

    storage = optuna.storages.InMemoryStorage()
    old = studies.load_or_create(storage, "old", "maximize")  # a feasible_area study: no metric names
    old.enqueue_trial({"reward.w1": 5000.0})
    with pytest.raises(ConfigError, match=r"study 'old' exists with objective feasible_area, not hydra.sweeper.obj"):
        studies.load_or_create(storage, "old", "maximize", objectives=[obj.RANK])
    assert studies.load_or_create(storage, "old", "maximize").metric_names is None  # resumed as it was
    ranked = studies.load_or_create(storage, "ranked", "maximize", objectives=[obj.RANK])
    assert ranked.metric_names == [obj.RANK] and studies.objective_names(ranked) == [obj.RANK]
    with pytest.raises(ConfigError, match=r"exists with objectives \['area_frames_path'\], not hydra.sweeper.obj"):
        studies.load_or_create(storage, "ranked", "maximize", objectives=["feasible_area"])


def test_a_told_trial_stores_and_logs_each_criterion(tmp_path, caplog):
    """The sweeper's tell: the study gets the one number; the trial keeps area, frames and path (user attribute
    ``criteria``), and sweep.log's line names each."""
    from hydra.core.utils import JobReturn, JobStatus

    from pathrl.sweep import studies
    from pathrl.sweep._impl import SweeperImpl

    run = fake_run(tmp_path / "run", successes=7, starts=100, frames=3072, free_area=819044.0)
    study = studies.load_or_create(optuna.storages.InMemoryStorage(), "told", "maximize", objectives=[obj.RANK])
    impl = SweeperImpl(None, "maximize", None, None, 3, None, None, None, None, None, None, False)
    impl.directions, impl.objectives, impl.study_name = ["maximize"], [obj.RANK], "told"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        trial = study.ask()
    trial.set_user_attr("run_dir", str(run))
    ret = JobReturn()
    ret.status, ret._return_value = JobStatus.COMPLETED, 7 / 100 * 819044.0
    with caplog.at_level(logging.INFO, logger="pathrl.sweep"):
        assert impl._tell(study, trial, ret, {}) is None
    (t,) = study.get_trials()
    assert t.state == TrialState.COMPLETE and t.value == by_hand(7, 3072, None)
    assert t.user_attrs["criteria"]["area_cells"] == 7 and t.user_attrs["criteria"]["frames"] == 3072
    line = next(r.getMessage() for r in caplog.records if r.getMessage().startswith("trial 0:"))
    assert line.startswith(f"trial 0: area_frames_path {t.value!r} (feasible_area 57,333 (7 of 100 starts), ")
    assert "frames 3,072, median_path_ratio none (" in line and "training_s 21.25)" in line


# ----------------------------------------------------------------------------- a smoke sweep
@pytest.mark.slow  # 40 to 65 s on the 2-core machine, as loaded (make test-slow, .ci/run, runs it)
def test_smoke_sweep_trials_are_no_longer_tied(tmp_path):
    """3 smoke trials on the default objective: every trial reaches the same area on the same frames (7 of
    100 starts, 3,072 frames, as every smoke trial does), and their median paths, measured here with
    pathrl.plan, tell them apart: three different values, ordered as the paths; best.yaml is the shortest."""
    import numpy as np

    from pathrl.build import make_scenario
    from pathrl.compare import random_starts
    from pathrl.plan import plan
    from pathrl.run_dir import RunDir

    cmd = [
        sys.executable,
        "-m",
        "pathrl.train",
        "-m",
        "hydra/sweeper=optuna",
        "debug=smoke",
        "logging.mcap=false",
        "hydra.sweeper.plots=false",
        f"hydra.sweep.dir={tmp_path}",
        "hydra.sweeper.n_trials=3",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore:Hydra could not discover plugins"}
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    study_dir = tmp_path / STUDY
    study = optuna.load_study(study_name=STUDY, storage=f"sqlite:///{study_dir / 'study.db'}")
    assert study.metric_names == [obj.RANK]
    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 3
    log = (study_dir / "sweep.log").read_text()
    with open(study_dir / "trials.csv", newline="") as f:
        table = {int(r["number"]): r for r in csv.DictReader(f)}
    ratios = {}
    for t in trials:
        run_dir = Path(t.user_attrs["run_dir"])
        fs = json.loads((run_dir / "feasible_set.json").read_text())
        cells = fs["outcomes"].count("success")
        frames = int((run_dir / "metrics/scalars/time/elapsed_s.csv").read_text().split()[-1].split(",")[0])
        result = plan(run_dir, random_starts(make_scenario(RunDir(run_dir).load_config()), 200, seed=0))
        ratio = float(np.median(result.ratio[np.array(result.outcomes) == "success"]))
        ratios[t.number] = ratio
        assert t.value == pytest.approx(by_hand(cells, frames, ratio), abs=1e-12)
        assert math.ceil(t.value) == cells and t.user_attrs["criteria"]["frames"] == frames
        row = table[t.number]
        assert float(row["area_frames_path"]) == t.value and int(row["area_cells"]) == cells
        assert float(row["feasible_area"]) == fs["feasible_area"] and int(row["frames"]) == frames
        assert float(row["median_path_ratio"]) == pytest.approx(ratio, rel=1e-9)
        assert f"trial {t.number}: area_frames_path {t.value!r} (feasible_area {fs['feasible_area']:,.0f}" in log
        assert f"frames {frames:,}, median_path_ratio {ratio:.6g}" in log
    values = [t.value for t in trials]
    assert len(set(values)) == 3, values  # no longer tied
    assert len({math.ceil(v) for v in values}) == 1 and len({t.user_attrs["criteria"]["frames"] for t in trials}) == 1
    assert sorted(ratios, key=ratios.get) == sorted(ratios, key=lambda n: -trials[n].value)  # ordered as the paths
    best = yaml.safe_load((study_dir / "best.yaml").read_text())
    assert best["trial"] == min(ratios, key=ratios.get) == max(range(3), key=lambda n: values[n])
    assert best["value"] == max(values)
