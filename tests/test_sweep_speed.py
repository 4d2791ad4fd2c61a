"""The speed study's pieces (conf/search/speed.yaml): the ``time_to_coverage`` objective, a study with one
objective that is not ``feasible_area``, and ``hydra.sweeper.constraints`` (Optuna's ``set_constraint``)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
import yaml
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState

ROOT = Path(__file__).resolve().parents[1]


def fake_run(path: Path, coverage: float, elapsed: list[float], max_minutes) -> Path:
    """A run directory with what the readers read: feasible_set.json, the elapsed_s rows, the config."""
    (path / "metrics" / "scalars" / "time").mkdir(parents=True)
    (path / ".hydra").mkdir()
    (path / "feasible_set.json").write_text(json.dumps({"coverage": coverage, "feasible_area": 9.0e5}))
    rows = "".join(f"{32768 * (i + 1)},{v}\n" for i, v in enumerate(elapsed))
    (path / "metrics" / "scalars" / "time" / "elapsed_s.csv").write_text(rows)
    (path / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"training": {"max_minutes": max_minutes}}))
    return path


@pytest.mark.parametrize(
    ("coverage", "elapsed", "max_minutes", "expected"),
    [
        (99.5, [10.0, 24.5], 1, 24.5),  # at the target: its training time (the last row)
        (99.93, [31.0], None, 31.0),
        (99.0, [10.0, 61.25], 1, 2 * 61.25 + 0.5),  # below: 2 x max(61.25, 60) + 0.5
        (97.5, [20.0], 1, 2 * 60.0 + 2.0),  # stopped early below the target: the budget, not its 20 s
        (90.0, [20.0], None, 2 * 20.0 + 9.5),  # no budget: its own time
    ],
)
def test_time_to_coverage_by_hand(tmp_path, coverage, elapsed, max_minutes, expected):
    from pathrl.sweep.objectives import read

    run = fake_run(tmp_path / "run", coverage, elapsed, max_minutes)
    assert read("time_to_coverage", run) == pytest.approx(expected, rel=1e-12)
    assert read("training_s", run) == elapsed[-1]


def test_every_miss_ranks_behind_every_hit(tmp_path):
    """A run below 99.5 % at 10 s is worse than any run at the target within its budget, and a nearer miss is better."""
    from pathrl.sweep.objectives import read

    hit = read("time_to_coverage", fake_run(tmp_path / "a", 99.6, [59.9], 1))
    near = read("time_to_coverage", fake_run(tmp_path / "b", 99.4, [10.0], 1))
    far = read("time_to_coverage", fake_run(tmp_path / "c", 95.0, [10.0], 1))
    assert hit < near < far


def test_time_to_coverage_of_a_half_written_run(tmp_path):
    from pathrl.sweep.objectives import ObjectiveUnavailable, read

    run = fake_run(tmp_path / "run", 99.9, [10.0], 1)
    (run / "feasible_set.json").write_text('{"coverage": ')
    with pytest.raises(ObjectiveUnavailable, match=r"feasible_set.json: no coverage \(JSONDecodeError\)"):
        read("time_to_coverage", run)


def test_constraint_keys_are_checked():
    from pathrl.errors import ConfigError
    from pathrl.sweep.objectives import resolve_constraints

    assert resolve_constraints(None) == {}
    assert resolve_constraints({"median_path_ratio": 1.02}) == {"median_path_ratio": 1.02}
    bad = [
        ([1.02], "hydra.sweeper.constraints must be a mapping"),
        ({"speed": 1.0}, "hydra.sweeper.constraints.speed: not an objective"),
        ({"median_path_ratio": "low"}, "hydra.sweeper.constraints.median_path_ratio must be a finite number"),
        ({"median_path_ratio": float("inf")}, "hydra.sweeper.constraints.median_path_ratio must be a finite"),
        ({"training_s": True}, "hydra.sweeper.constraints.training_s must be a finite number"),
    ]
    for value, start in bad:
        with pytest.raises(ConfigError) as err:
            resolve_constraints(value)
        assert str(err.value).startswith(start) and "\n" not in str(err.value), (value, str(err.value))


def test_constraint_values_read_and_unreadable(tmp_path):
    from pathrl.sweep.objectives import UNREADABLE, constraint_values

    run = fake_run(tmp_path / "run", 99.9, [42.0], 1)
    got = constraint_values({"training_s": 45.0, "median_path_ratio": 1.02}, run)
    assert got["training_s"] == (42.0, -3.0, "")  # feasible: 42 - 45 <= 0
    value, violation, why = got["median_path_ratio"]  # no policy.pt2 in a hand-made run
    assert value is None and violation == UNREADABLE and why


# (time_to_coverage, median_path_ratio) by hand; trial 3 failed. Constraint: ratio <= 1.02.
HAND = [(30.0, 1.10), (45.0, 1.015), (25.0, 1.30), None, (40.0, 1.02), (20.0, 1.05)]


def _constrained_study(hand, limit=1.02) -> optuna.Study:
    from optuna.trial import create_trial

    from pathrl.sweep import studies

    study = studies.load_or_create(
        optuna.storages.InMemoryStorage(), "speed", "minimize", objectives=["time_to_coverage"]
    )
    dist = {"agent.tau": FloatDistribution(0.001, 0.05, log=True)}
    for i, v in enumerate(hand):
        params = {"agent.tau": 0.001 * (i + 1)}
        if v is None:
            study.add_trial(create_trial(state=TrialState.FAIL, params=params, distributions=dist))
            continue
        trial = create_trial(
            value=v[0],
            params=params,
            distributions=dist,
            user_attrs={"constraints": {"median_path_ratio": v[1]}},
            system_attrs={"constraints:median_path_ratio": v[1] - limit},
        )
        study.add_trial(trial)
    return study


def test_best_yaml_is_the_fastest_feasible_trial(tmp_path):
    """best.yaml: the smallest time among trials with ratio <= 1.02 (trial 4 at 40 s; trials 5 and 2 are faster
    but violate it); trials.csv has the constraint's value and a feasible column."""
    from pathrl.sweep import studies
    from pathrl.sweep.outputs import write_outputs

    study = _constrained_study(HAND)
    assert studies.objective_names(study) == ["time_to_coverage"]
    doc = write_outputs(study, tmp_path, plots=False)
    text = (tmp_path / "best.yaml").read_text()
    assert yaml.safe_load(text) == doc
    assert doc["trial"] == 4 and doc["value"] == 40.0 and doc["objective"] == "time_to_coverage"
    assert doc["feasible"] is True and doc["constraints"] == {"median_path_ratio": 1.02}
    assert "(minimise time_to_coverage)" in text.splitlines()[0] and "meets the constraints" in text
    with open(tmp_path / "trials.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["feasible"] for r in table] == ["0", "1", "0", "", "1", "0"]
    assert [r["median_path_ratio"] for r in table] == ["1.1", "1.015", "1.3", "", "1.02", "1.05"]
    assert "best time_to_coverage 40 at trial 4" in studies.summary(study)


def test_best_yaml_says_when_no_trial_meets_the_constraints(tmp_path):
    from pathrl.sweep import studies
    from pathrl.sweep.outputs import write_outputs

    study = _constrained_study([(30.0, 1.10), (25.0, 1.30), (20.0, 1.05)])
    doc = write_outputs(study, tmp_path, plots=False)
    assert doc["trial"] == 2 and doc["feasible"] is False
    assert "NO trial meets the constraints" in (tmp_path / "best.yaml").read_text()
    assert "(no trial meets the constraints: the best of all)" in studies.summary(study)


def test_speed_search_composes_and_its_enqueued_trial_is_in_its_space():
    """pathrl/conf/search/speed.yaml: selected with search=speed; its enqueued trial 0 sets every searched key but
    the fixed ones, each to a value inside that key's range (a choice among its options, an interval's bounds), and
    every searched key exists in the config; every trial ends at 99.5 % (the default waits for 100 %) and pins the
    nearness inputs, path rule and keeper off."""
    import re

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(ROOT / "pathrl" / "conf")):
        cfg = compose("config", overrides=["hydra/sweeper=optuna", "search=speed"], return_hydra_config=True)
        default = compose("config")
    sweeper = cfg.hydra.sweeper
    assert sweeper.direction == "minimize" and list(sweeper.objectives) == ["time_to_coverage"]
    assert OmegaConf.to_container(sweeper.constraints) == {"median_path_ratio_all": 1.02}
    (trial0,) = OmegaConf.to_container(sweeper.enqueue)
    pinned = {"agent.near_scale": 0, "training.until_path_ratio": None, "evaluation.keep_best": "coverage_then_steps"}
    fixed = {"training.max_minutes", "training.until_coverage", *pinned}
    assert set(trial0) == set(sweeper.params) - fixed
    for key, value in trial0.items():
        assert OmegaConf.select(default, key) is not None, key
        space = str(sweeper.params[key])
        if (choice := re.fullmatch(r"choice\((.*)\)", space)) is not None:
            assert value in [float(x) for x in choice.group(1).split(",")], (key, value, space)
        else:
            low, high = map(float, re.search(r"interval\(([^,]+),([^)]+)\)", space).groups())
            assert low <= value <= high, (key, value, space)
    assert (sweeper.params["training.until_coverage"], default.training.until_coverage) == (99.5, 100.0)
    for key, value in pinned.items():
        assert sweeper.params[key] == value and OmegaConf.select(default, key) != value, key


@pytest.mark.slow  # make test-slow (.ci/run runs it): keeps make test under 10 minutes
def test_speed_sweep_smoke(tmp_path):
    """Two smoke trials of the speed study through pathrl.train -m: each completes with its time_to_coverage
    and its median_path_ratio constraint stored (what the real 40-trial study runs, shrunk)."""
    out = tmp_path / "sw"
    proc = subprocess.run(
        [sys.executable, "-m", "pathrl.train", "-m", "hydra/sweeper=optuna", "search=speed", "debug=smoke",
         "hydra.sweeper.n_trials=2", f"hydra.sweep.dir={out}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    study = optuna.load_study(
        study_name="single_apf_delta_smoke_time_to_coverage",
        storage=f"sqlite:///{out}/single_apf_delta_smoke_time_to_coverage/study.db",
    )
    import numpy as np

    from pathrl.build import make_scenario
    from pathrl.compare import random_starts
    from pathrl.plan import plan
    from pathrl.run_dir import RunDir
    from pathrl.sweep.objectives import UNREADABLE

    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 2
    for t in trials:
        run = Path(t.user_attrs["run_dir"])
        coverage = json.loads((run / "feasible_set.json").read_text())["coverage"]
        rows = (run / "metrics" / "scalars" / "time" / "elapsed_s.csv").read_text().split()
        seconds = float(rows[-1].split(",")[1])
        # the formula of the docs, by hand: smoke runs stay far below 99.5 %, within the 1-minute budget
        assert coverage < 99.5 and seconds < 60
        assert t.value == pytest.approx(2 * 60.0 + (99.5 - coverage), rel=1e-12)
        # the constraint by hand from pathrl.plan: failures count as infinitely long paths
        starts = random_starts(make_scenario(RunDir(run).load_config()), 200, seed=0)
        result = plan(run, starts)
        ok = np.array(result.outcomes) == "success"
        lengths = np.where(ok, result.ratio, np.inf)
        if ok.sum() > len(starts) / 2:
            expected = float(np.median(lengths))
            assert t.user_attrs["constraints"] == {"median_path_ratio_all": pytest.approx(expected, rel=1e-6)}
            assert t.constraints == {"median_path_ratio_all": pytest.approx(expected - 1.02, rel=1e-6)}
        else:  # smoke policies reach few starts: unreadable, a violation of UNREADABLE, with the reason
            assert t.user_attrs["constraints"] == {"median_path_ratio_all": None}
            assert t.constraints == {"median_path_ratio_all": UNREADABLE}
            why = t.user_attrs["constraint_reason:median_path_ratio_all"]
            fails = int((~ok).sum())
            assert why == f"{fails} of the 201 starts are not reached: the median over all starts is infinite"
    assert trials[0].params["agent.batch_size"] == 256 and isinstance(trials[0].params["agent.batch_size"], int)


def test_a_fixed_null_reaches_the_trial_as_null():
    """``training.max_minutes: null`` among the search config's fixed params is the override ``=null`` (Hydra's
    null), not ``=None`` (the string 'None', which the trial's validation refuses): conf/search/triple.yaml."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from pathrl.sweep.__main__ import compose_sweep_config
    from pathrl.sweep._impl import SweeperImpl

    impl = SweeperImpl.from_config(compose_sweep_config(["search=triple", "experiment=triple_paper"]))
    space, fixed, _ = impl.search_space([])
    assert set(space) == {"reward.w1", "reward.w2", "reward.w3"}
    assert fixed["training.max_minutes"] == "null"
    (override,) = OverridesParser.create().parse_overrides(["training.max_minutes=" + fixed["training.max_minutes"]])
    assert override.value() is None
    assert (fixed["training.stages.0.frames"], fixed["training.stages.1.frames"]) == ("250000", "250000")
    assert "training.stages" not in fixed and "evaluation.every_frames" not in fixed  # the default's stop rule
