"""Training end to end on the smoke config: artifacts, determinism, export, resume, errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from pathrl.train import train

from conftest import full_cfg, smoke_cfg

ROOT = Path(__file__).resolve().parents[1]


def test_smoke_run_writes_every_artifact(smoke_run):
    run, area = smoke_run
    for name in ("feasible_set.json", "feasible_set.png", "policy.pt2", "checkpoints/last.pt", "episodes.mcap"):
        assert (run / name).exists(), name
    for metric in (
        "eval/coverage",
        "eval/best_coverage",
        "loss/value",
        "loss/actor",
        "train/success_rate",
        "train/episode_return",
        "time/updates_per_s",
    ):
        assert (run / "metrics" / "scalars" / f"{metric}.csv").is_file(), metric
    fs = json.loads((run / "feasible_set.json").read_text())
    n = len(fs["starts"])
    assert len(fs["outcomes"]) == len(fs["steps"]) == len(fs["headings0"]) == n
    assert set(fs["outcomes"]) <= {"success", "collision", "out_of_bounds", "timeout"}
    # coverage is the share of successes, feasible_area = coverage x free area (SPEC 7)
    assert fs["coverage"] == pytest.approx(100.0 * fs["outcomes"].count("success") / n)
    assert fs["feasible_area"] == pytest.approx(fs["coverage"] / 100 * (1000 * 1000 - torch.pi * 240**2), rel=1e-6)
    assert area == pytest.approx(fs["feasible_area"])
    # the 11 x 11 smoke grid without the points inside the zone (r = 240 at the origin)
    xs = torch.linspace(-500, 500, 11)
    inside = sum(1 for x in xs for y in xs if x * x + y * y < 240**2)
    assert n == 121 - inside


def test_exported_policy_matches_the_actor_without_pathrl(smoke_run, tmp_path):
    run, _ = smoke_run
    state = torch.load(run / "checkpoints" / "last.pt", weights_only=False)
    from pathrl.agents import PolicyNet

    # the default network inputs: relative (the goal's and the zone's bearing, distance and nearness, inside)
    net = PolicyNet(
        500.0, 120, torch.deg2rad(torch.tensor(15.0)).item(), (32, 32), "relative", [-200.0, -400.0], [[0, 0, 240.0]],
        near_scale=50.0,
    )  # fmt: skip
    net.load_state_dict(state["best"]["actor"])
    obs = torch.tensor([[400.0, 400.0, 0.3, 0.0], [-300.0, 100.0, -2.0, 17.0], [0.0, -450.0, 3.1, 119.0]])
    # a fresh interpreter that never imports pathrl
    code = (
        "import sys, torch; m = torch.export.load(sys.argv[1]).module(); "
        "x = torch.tensor(eval(sys.argv[2])); print(m(x).tolist())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(run / "policy.pt2"), str(obs.tolist())],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    )
    exported = torch.tensor(eval(out.stdout))
    assert exported.shape == (3, 1)
    assert torch.allclose(exported, net(obs), atol=1e-6)
    assert exported.abs().max() <= torch.deg2rad(torch.tensor(15.0)) + 1e-6


@pytest.mark.slow  # make test-slow (.ci/run runs it): 38 s, keeps make test under 10 minutes
def test_smoke_agent_beats_a_random_policy(tmp_path):  # MCAP off here: the smoke run tests it
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.feasible_set import evaluate_feasible_set, random_policy

    # the default networks and update ratio, for up to 32768 frames (about 2000 updates), ending at the first
    # evaluation at 90 % on the 11 x 11 grid (training.until_coverage; the default ends at a full coarse grid)
    cfg = smoke_cfg(
        "training.until_coverage=90",
        "env.num_envs=64",
        "env.max_steps=300",
        "agent.hidden=[128,128]",
        "agent.batch_size=256",
        "training.frames_per_batch=1024",
        "training.updates_per_batch=64",
        "training.init_random_frames=4096",
        "training.stages=[{name: explore, frames: 32768, sigma_deg: 5.0}]",
        "evaluation.grid=15",
        "evaluation.periodic_grid=11",
        "evaluation.every_frames=8192",
    )
    train(cfg, tmp_path)
    trained = json.loads((tmp_path / "feasible_set.json").read_text())["coverage"]
    scenario = make_scenario(cfg)
    reward = make_reward(cfg, scenario)
    fs = evaluate_feasible_set(
        random_policy(torch.deg2rad(torch.tensor(15.0)).item(), seed=0),
        lambda n: make_env(cfg, scenario, reward, num_envs=n, seed=1),
        grid=15,
    )
    assert trained > fs.coverage + 20.0, (trained, fs.coverage)


def test_same_seed_gives_the_same_feasible_set(smoke_run, tmp_path):
    run, _ = smoke_run
    train(smoke_cfg(), tmp_path)
    assert (tmp_path / "feasible_set.json").read_text() == (run / "feasible_set.json").read_text()


def run_cli(*args: str, cwd: Path = ROOT):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=cwd, timeout=120)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["pathrl.train", "debug=smoke", "resume=/nonexistent/run"], "resume=/nonexistent/run"),
        (["pathrl.train", "debug=smoke", "reward.S1=[[1,2],[3,4]]"], "reward.S1"),
        (["pathrl.train", "debug=smoke", "env.max_turn_deg=0"], "env.max_turn_deg"),
        (["pathrl.train", "debug=smoke", "scenario.goal=[0,0]"], "scenario.goal"),
        (["pathrl.evaluate", "run=/nonexistent/run"], "run=/nonexistent/run"),
    ],
)
def test_bad_input_is_a_one_line_error(args, needle, tmp_path):
    out = run_cli(*args, f"hydra.run.dir={tmp_path}" if args[0] == "pathrl.train" else "out=" + str(tmp_path))
    assert out.returncode == 2, out.stderr
    lines = [ln for ln in out.stderr.strip().splitlines() if ln.strip()]
    assert lines[-1].startswith("error:") and needle in lines[-1], out.stderr
    assert "Traceback" not in out.stderr


def test_the_cli_run_with_onnx_prints_each_line_once_and_leaves_no_temporary_file(tmp_path):
    # the finish forks the ONNX export: output buffered before the fork is not written twice, the child's end
    # runs none of the parent's exit handlers (the MCAP log stays readable), and only the run's files remain
    from pathrl.export import onnx_available
    from pathrl.mcap import read_log

    if not onnx_available():
        pytest.skip("the onnx extra is not installed")
    out = run_cli("pathrl.train", "debug=smoke", "logging.onnx=true", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.strip()]
    assert len(lines) == len(set(lines)) and sum(ln.startswith("feasible set:") for ln in lines) == 1, out.stdout
    assert {p.name for p in tmp_path.iterdir() if p.is_file()} == {
        ".lock", "episodes.mcap", "feasible_set.json", "feasible_set.png", "policy.onnx", "policy.pt2", "train.log",
    }  # fmt: skip
    log = read_log(tmp_path / "episodes.mcap", steps=False)
    assert not log.recovered
    # one summary per start of the final grid, in the grid's order, with feasible_set.json's outcome and steps
    fs = json.loads((tmp_path / "feasible_set.json").read_text())
    grid = [e for e in log.episodes if e["stage"] == "grid"]
    assert [e["outcome"] for e in grid] == fs["outcomes"] and [e["steps"] for e in grid] == fs["steps"]
    assert [c for e in grid for c in e["start"][:2]] == pytest.approx([c for xy in fs["starts"] for c in xy])


def test_evaluate_reevaluates_a_saved_run_on_another_scenario(smoke_run, tmp_path):
    run, _ = smoke_run
    (run / ".hydra").mkdir(exist_ok=True)
    from omegaconf import OmegaConf

    OmegaConf.save(smoke_cfg(), run / ".hydra" / "config.yaml")
    out = run_cli("pathrl.evaluate", f"run={run}", "scenario=triple", "evaluation.grid=9", f"out={tmp_path}")
    assert out.returncode == 0, out.stderr
    fs = json.loads((tmp_path / "feasible_set.json").read_text())
    assert fs["grid"]["n"] == 9
    assert (tmp_path / "feasible_set.png").is_file()
    # three zones remove more grid points than one
    assert len(fs["starts"]) < 81 - 4


def test_keep_best_coverage_then_steps_prefers_shorter_paths_only_at_equal_coverage():
    """evaluation.keep_best=coverage_then_steps: coverage decides; between equal coverages the
    policy whose successful paths take fewer steps on average wins; a 1 % coverage gain beats
    any path length."""
    from pathrl.build import make_scenario
    from pathrl.feasible_set import FeasibleSet
    from pathrl.rewards import Outcome
    from pathrl.schedule import BestKeeper

    cfg = full_cfg("evaluation.keep_best=coverage_then_steps")
    keeper = BestKeeper.from_config(cfg, make_scenario(cfg))
    S, C = Outcome.SUCCESS, Outcome.COLLISION
    starts = torch.zeros(100, 2)

    def fs(n_success, steps):
        outcomes = torch.tensor([S] * n_success + [C] * (100 - n_success))
        return FeasibleSet(starts, torch.zeros(100), outcomes, torch.full((100,), steps), {}, 1.0)

    long99, short99, long100, short100 = fs(99, 290), fs(99, 40), fs(100, 290), fs(100, 40)
    score = {
        k: keeper.score(v)
        for k, v in {"long99": long99, "short99": short99, "long100": long100, "short100": short100}.items()
    }
    # by hand: coverage - mean steps / max_steps (300)
    assert score["short100"] == pytest.approx(100 - 40 / 300)
    assert score["long99"] == pytest.approx(99 - 290 / 300)
    assert score["long99"] < score["short99"] < score["long100"] < score["short100"]


def test_keep_best_coverage_then_path_prefers_the_shorter_median_path_only_at_equal_coverage():
    """evaluation.keep_best=coverage_then_path: coverage - 0.001 x (median path ratio - 1, capped at 1); the
    newer policy wins a tie; without a ratio (the peers benchmark) coverage alone."""
    from pathrl.build import make_scenario
    from pathrl.feasible_set import FeasibleSet
    from pathrl.rewards import Outcome
    from pathrl.schedule import BestKeeper

    cfg = full_cfg("evaluation.keep_best=coverage_then_path")
    keeper = BestKeeper.from_config(cfg, make_scenario(cfg))

    def fs(n_success):
        outcomes = torch.tensor([Outcome.SUCCESS] * n_success + [Outcome.COLLISION] * (800 - n_success))
        return FeasibleSet(torch.zeros(800, 2), torch.zeros(800), outcomes, torch.full((800,), 90), {}, 1.0)

    full, one_short = fs(800), fs(799)  # 100 % and 99.875 % (one start of 800)
    assert keeper.score(full, 1.03) == pytest.approx(100 - 0.001 * 0.03)
    assert keeper.score(full, float("inf")) == pytest.approx(100 - 0.001)
    assert keeper.score(one_short, 1.0) < keeper.score(full, float("inf"))  # coverage first
    assert keeper.score(full, 1.012) > keeper.score(full, 1.015) and keeper.score(full) == 100.0
    best = BestKeeper.initial({"w": torch.zeros(1)})
    best = keeper.offer(best, full, 1024, lambda: {"w": torch.ones(1)}, 1.015)
    best = keeper.offer(best, full, 2048, lambda: {"w": torch.full((1,), 2.0)}, 1.028)  # longer: kept 1024's
    assert best["frames"] == 1024
    best = keeper.offer(best, full, 3072, lambda: {"w": torch.full((1,), 3.0)}, 1.012)
    assert best["frames"] == 3072 and float(best["actor"]["w"]) == 3.0


def test_short_paths_overlay_composes_and_its_smoke_run_completes(tmp_path):
    cfg = full_cfg("experiment=short_paths")
    smoke = smoke_cfg("experiment=short_paths", "logging.mcap=false")
    assert cfg.reward.name == "apf_delta" and cfg.reward.shaping_gamma == cfg.agent.gamma == 0.99
    assert [s.sigma_deg for s in cfg.training.stages] == [5.0, 2.0, 0.5]
    assert cfg.evaluation.keep_best == "coverage_then_steps"
    area = train(smoke, tmp_path)
    # the grid's share of successes times the free start area (the 1000 x 1000 square less the zone of radius 240)
    outcomes = json.loads((tmp_path / "feasible_set.json").read_text())["outcomes"]
    assert area == pytest.approx(outcomes.count("success") / len(outcomes) * (1000.0**2 - math.pi * 240.0**2))


def test_training_until_coverage_ends_the_run_at_its_first_evaluation_that_reaches_it(tmp_path):
    # debug=smoke: 256-frame batches, 256 random frames first, 4 updates a batch, an evaluation every 1024
    # frames, stages of 2048 + 1024 frames. Any coverage reaches 0 %: the run ends at the first evaluation,
    # frame 1024, after the batches at 512, 768 and 1024 updated (3 x 4 = 12 updates), in the explore stage.
    # (The coverage alone: the default's training.until_path_ratio would also wait for the paths, the test below.)
    train(smoke_cfg("training.until_coverage=0", "training.until_path_ratio=null", "logging.mcap=false"), tmp_path)
    rows = (tmp_path / "metrics" / "scalars" / "eval" / "coverage.csv").read_text().split()
    assert [r.split(",")[0] for r in rows] == ["1024"]
    assert (tmp_path / "metrics" / "scalars" / "train" / "updates.csv").read_text().split() == ["1024,12.0"]
    saved = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    assert (saved["counters"]["frames"], saved["counters"]["stage"], saved["state"]["done"]) == (1024, 0, True)


def test_training_time_counts_the_periodic_evaluations(tmp_path, monkeypatch):
    """time/elapsed_s at an evaluation includes the periodic evaluations' rollouts, that one too (docs/metrics.md;
    the speed study's objective): each periodic evaluation here is the real one plus 0.4 s, so the k-th row is at
    least 0.4 k s; the final 101 x 101 evaluation (the smoke's 11 x 11) is not training time."""
    import time

    import pathrl.feasible_set as feasible_set

    real, calls = feasible_set.evaluate_policy, []

    def slowed(*args, **kwargs):
        calls.append(time.perf_counter())
        time.sleep(0.4)
        return real(*args, **kwargs)

    monkeypatch.setattr(feasible_set, "evaluate_policy", slowed)
    train(smoke_cfg("training.until_coverage=null", "logging.mcap=false"), tmp_path)
    rows = [r.split(",") for r in (tmp_path / "metrics" / "scalars" / "time" / "elapsed_s.csv").read_text().split()]
    assert [r[0] for r in rows] == ["1024", "2048", "3072"]  # three periodic evaluations, then the final one
    assert len(calls) == 4
    for k, (_, value) in enumerate(rows, start=1):
        assert float(value) >= 0.4 * k, (k, value)
    total = float((tmp_path / "metrics" / "scalars" / "time" / "total_s.csv").read_text().split(",")[1])
    assert total >= float(rows[-1][1]) + 0.4  # the final evaluation: in the run's total, not its training time


def test_until_path_ratio_waits_for_the_grid_paths_too(tmp_path):
    """With training.until_path_ratio the coverage stop also needs the grid's median path: the smoke policy's
    coverage (a few %) makes that median infinite, so a stop that until_coverage=0 alone takes at the first
    evaluation (the test above) is not taken, and every evaluation logs eval/path_ratio."""
    train(smoke_cfg("training.until_coverage=0", "training.until_path_ratio=1.5", "logging.mcap=false"), tmp_path)
    scalars = tmp_path / "metrics" / "scalars" / "eval"
    rows = [r.split(",") for r in (scalars / "path_ratio.csv").read_text().split()]
    assert [r[0] for r in rows] == ["1024", "2048", "3072"]  # the stages' whole 3072 frames
    coverage = [float(r.split(",")[1]) for r in (scalars / "coverage.csv").read_text().split()]
    assert all(c < 50 for c in coverage) and all(float(r[1]) == float("inf") for r in rows)


def test_schedule_until_path_ratio():
    from pathrl.schedule import Schedule, Stage, TrainState

    s = Schedule([Stage("explore", 10_000, 5.0)], 1024, until_coverage=99.5, until_path_ratio=1.02)
    state = TrainState(frames=1024)
    assert s.after_evaluation(state, coverage=100.0, path_ratio=1.05) is None and not state.done
    assert s.after_evaluation(state, coverage=99.0, path_ratio=1.01) is None and not state.done
    assert s.after_evaluation(state, coverage=100.0) is None and not state.done  # no ratio given: not met
    # a last stage's until_coverage waits for the paths too; an earlier stage's does not
    staged = Schedule([Stage("explore", 10_000, 5.0, 98.0), Stage("retrain", 10_000, 2.0, 100.0)], 1024, None, 1.02)
    other = TrainState(frames=1024)
    assert staged.after_evaluation(other, coverage=99.0, path_ratio=1.5).startswith("stage explore ends")
    assert staged.after_evaluation(other, coverage=100.0, path_ratio=1.03) is None and not other.done
    assert staged.after_evaluation(other, coverage=100.0, path_ratio=1.01).startswith("stage retrain ends")
    assert other.done
    message = s.after_evaluation(state, coverage=99.6, path_ratio=1.02)
    assert state.done and message == (
        "training ends at frame 1024: periodic coverage 99.6% >= training.until_coverage 99.5, "
        "median path 1.0200 <= training.until_path_ratio 1.02"
    )


def test_schedule_path_wait_frames():
    """training.path_wait_frames: the coverage stop without the paths waits at most this many frames, counted from
    the first evaluation that had the coverage and not the paths; an evaluation below the coverage does not stop."""
    from pathrl.schedule import Schedule, Stage, TrainState

    s = Schedule(
        [Stage("explore", 100_000, 5.0)], 1024, until_coverage=100.0, until_path_ratio=1.02, path_wait_frames=3072
    )
    state = TrainState(frames=1024)
    assert s.after_evaluation(state, coverage=99.0, path_ratio=1.05) is None and state.paths_wait_from == -1
    for frames in (2048, 3072, 4096):  # covered, paths long: the wait starts at 2048
        state.frames = frames
        assert s.after_evaluation(state, coverage=100.0, path_ratio=1.05) is None and not state.done
    assert state.paths_wait_from == 2048
    state.frames = 5120  # 3072 after 2048, but below the coverage: no stop
    assert s.after_evaluation(state, coverage=99.0, path_ratio=1.01) is None and not state.done
    state.frames = 6144
    message = s.after_evaluation(state, coverage=100.0, path_ratio=1.04)
    assert state.done and message == (
        "training ends at frame 6144: periodic coverage 100.0% >= training.until_coverage 100; the median path "
        "1.0400 > training.until_path_ratio 1.02 after training.path_wait_frames 3072 (from frame 2048)"
    )
    # short paths end it at once, whatever the wait; without path_wait_frames the wait has no limit
    quick = TrainState(frames=2048, paths_wait_from=1024)
    assert s.after_evaluation(quick, coverage=100.0, path_ratio=1.01).endswith("<= training.until_path_ratio 1.02")
    endless = Schedule([Stage("explore", 100_000, 5.0)], 1024, until_coverage=100.0, until_path_ratio=1.02)
    late = TrainState(frames=90_000, paths_wait_from=1024)
    assert endless.after_evaluation(late, coverage=100.0, path_ratio=1.05) is None and not late.done
    # the last stage's until_coverage waits the same way
    staged = Schedule([Stage("retrain", 100_000, 2.0, 100.0)], 1024, None, 1.02, path_wait_frames=1024)
    other = TrainState(frames=1024)
    assert staged.after_evaluation(other, coverage=100.0, path_ratio=1.03) is None
    other.frames = 2048
    assert staged.after_evaluation(other, coverage=100.0, path_ratio=1.03).startswith("stage retrain ends")
    assert other.done


def test_grid_path_ratio_by_hand():
    """Three paths from (100, -400), 300 east of the goal (-200, -400) r 20 in line of sight (the optimum 280):
    straight west (28 steps of 10: ratio 1), 100 north then straight to (-180, -400) on the disc's edge
    (100 + sqrt(280^2 + 100^2) = 397.32: ratio 1.4190), and one that collides (inf)."""
    import math

    from pathrl.build import make_scenario
    from pathrl.config import compose
    from pathrl.feasible_set import FeasibleSet, GridPathRatio
    from pathrl.outcomes import Outcome

    sc = make_scenario(compose([]))
    paths = torch.empty(29, 3, 2)
    paths[:, 0] = torch.stack((100.0 - 10.0 * torch.arange(29.0), torch.full((29,), -400.0)), 1)
    paths[0, 1] = torch.tensor([100.0, -400.0])
    paths[1, 1] = torch.tensor([100.0, -300.0])
    paths[2:, 1] = torch.tensor([-180.0, -400.0])  # an ended path stays at its end point
    paths[0, 2] = torch.tensor([100.0, -400.0])
    paths[1:, 2] = torch.tensor([90.0, -400.0])
    starts = torch.tensor([[100.0, -400.0]] * 3)
    outcomes = torch.tensor([Outcome.SUCCESS, Outcome.SUCCESS, Outcome.COLLISION])
    steps = torch.tensor([28, 2, 1])

    def fs(n):
        return FeasibleSet(starts[:n], torch.zeros(n), outcomes[:n], steps[:n], {}, 1.0, paths=paths[:, :n])

    ratio = GridPathRatio(sc)
    detour = (100.0 + math.hypot(280.0, 100.0)) / 280.0
    assert ratio(fs(3)) == pytest.approx(detour, rel=1e-6)  # the median of 1, 1.419, inf
    assert ratio(fs(2)) == pytest.approx((1.0 + detour) / 2, rel=1e-6)  # a new grid: its optimum again
    assert GridPathRatio(sc)(fs(1)) == pytest.approx(1.0, rel=1e-6)


def test_the_command_line_checks_a_run_once(tmp_path, monkeypatch):
    """``python -m pathrl.train`` validates the config and builds its scenario and reward once: main's
    precheck does, and the run's train() uses what it built; each builder's calls are counted."""
    from collections import Counter

    import pathrl.build
    import pathrl.train as train_module

    calls: Counter = Counter()
    counted_builders = (train_module, "validate_cfg"), (pathrl.build, "make_scenario"), (pathrl.build, "make_reward")
    for module, name in counted_builders:
        real = getattr(module, name)

        def counted(*args, _real=real, _name=name, **kwargs):
            calls[_name] += 1
            return _real(*args, **kwargs)

        monkeypatch.setattr(module, name, counted)
    run = tmp_path / "run"
    monkeypatch.setattr(sys, "argv", ["pathrl.train", "debug=smoke", "logging.mcap=false", f"hydra.run.dir={run}"])
    train_module.main()
    assert (run / "policy.pt2").is_file()
    assert calls == {"validate_cfg": 1, "make_scenario": 1, "make_reward": 1}
