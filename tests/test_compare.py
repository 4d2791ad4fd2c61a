"""DDPG against the reference solutions (pathrl.compare) and the paper's figures from saved outputs (pathrl.figures)."""

from __future__ import annotations

import csv
import json
import math
import shutil

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pathrl import compare, figures
from pathrl.baselines import TangentGraph
from pathrl.config import CONF_DIR, load_group
from pathrl.env import make_env
from pathrl.scenario import Scenario
from pathrl.train import train


def smoke_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), job_name="test"):
        return compose(config_name="config", overrides=["debug=smoke", "logging.mcap=false", *overrides])


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """A finished smoke run with its config where Hydra puts it (.hydra/config.yaml)."""
    run = tmp_path_factory.mktemp("smoke")
    cfg = smoke_cfg()
    train(cfg, run)
    (run / ".hydra").mkdir(exist_ok=True)
    OmegaConf.save(cfg, run / ".hydra" / "config.yaml")
    return run


@pytest.fixture(scope="module")
def comparison(smoke_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    return compare.compare_run(smoke_run, starts=5, seed=0, out=out, decisions=2, repeats=50, examples=3), out


# ----------------------------------------------------------------------------- pathrl.compare
def test_compare_runs_end_to_end_on_a_smoke_run(comparison):
    cmp, out = comparison
    for name in ("compare.md", "compare.csv", "compare_starts.csv", "compare_paths.png"):
        assert (out / name).is_file(), name
    assert (out / "compare_paths.png").stat().st_size < 300_000
    rows = {r["key"]: r for r in csv.DictReader(open(out / "compare.csv"))}
    assert set(rows) == {
        "ddpg_single",
        "ddpg_batched",
        "planner_single",
        "planner_batched",
        "pseudo_spectral",
        "pseudo_spectral_heading",
        "refined_policy",
        "tangent_graph",
        "policy_decision",
        "replan_decision",
        "planner_decision",
    }
    assert all(int(rows[k]["starts"]) == 6 for k in ("ddpg_batched", "pseudo_spectral", "tangent_graph"))
    # the reference: the pseudo-spectral planner solves every start within 0.5 % of the exact optimum
    assert float(rows["pseudo_spectral"]["success"]) == 100.0
    assert 1.0 - 1e-6 <= float(rows["pseudo_spectral"]["ratio_max"]) < 1.005
    # batched and one-at-a-time fly the same deterministic policy: the same outcomes
    starts = list(csv.DictReader(open(out / "compare_starts.csv")))
    assert len(starts) == 6 and [float(starts[-1]["x"]), float(starts[-1]["y"])] == [400.0, 400.0]
    assert [s["ddpg_outcome"] for s in starts] == [s["ddpg_single_outcome"] for s in starts]
    ok = [s for s in starts if s["ddpg_outcome"] == "success"]
    assert float(rows["ddpg_batched"]["success"]) == pytest.approx(100.0 * len(ok) / 6)
    for s in ok:  # no path is shorter than the exact optimum to the goal disc
        assert float(s["ddpg_ratio"]) >= 1.0 - 1e-4
    assert set(starts[0]) == set(STARTS_COLUMNS)
    md = (out / "compare.md").read_text()
    assert "time per decision" in md and "pseudo-spectral" in md and "to the goal disc" in md
    assert cmp.decision["policy_s"] > 0 and cmp.decision["replans"] <= 2
    # one MethodResult per method, the rows built from them in the tables' order
    assert list(cmp.methods) == list(compare.METHODS) == [r["key"] for r in cmp.rows]
    for key, res in cmp.methods.items():
        assert isinstance(res, compare.MethodResult) and len(res.success) == len(res.paths) == 6, key
        assert float(rows[key]["success"]) == pytest.approx(res.success_percent())
    assert cmp.methods["ddpg_batched"].outcomes is not None and cmp.methods["pseudo_spectral"].outcomes is None
    tg = cmp.methods["tangent_graph"]
    assert [float(s["tg_length"]) for s in starts] == pytest.approx(tg.lengths.tolist(), abs=1e-4)
    assert (tg.lengths_to_disc <= tg.lengths).all()
    # the refined policy: a solve seeded with the policy's path where it reached the goal, never shorter than
    # the exact optimum to the point
    ref = cmp.methods["refined_policy"]
    for i, s in enumerate(starts):
        assert (ref.seeds[i] == "policy") <= (s["ddpg_outcome"] == "success")
        if ref.success[i]:
            assert ref.lengths[i] >= tg.lengths[i] * (1 - 1e-4)
    assert "Refined policy (refine=ocp)" in md


def test_compare_times_the_shipped_planner_and_names_its_backend(comparison):
    """The headline ratio is pseudo-spectral's solve over pathrl.plan's time a path, the fastest backend's, named."""
    from pathrl.plan import BACKENDS

    cmp, out = comparison
    b, s = cmp.methods["ddpg_batched"], cmp.summary
    times = cmp.decision["backends"]
    for key, per in (("planner_batched", times["batched_s"]), ("planner_single", times["single_s"])):
        res = cmp.methods[key]
        assert res.backend in BACKENDS and res.backend == min(per, key=per.get), key  # the fastest, named
        assert {"torch", "numpy"} <= set(per) <= set(BACKENDS)  # every backend that loads here was timed
        # the same policy and rules as the env: the same outcomes and steps, lengths to rounding
        assert torch.equal(res.outcomes, b.outcomes) and torch.equal(res.steps, b.steps), key
        np.testing.assert_allclose(res.lengths, b.lengths, rtol=1e-4)
    batched = cmp.methods["planner_batched"]
    assert batched.seconds[0] == pytest.approx(times["batched_s"][batched.backend])  # the batch's time / starts
    assert s["ps_over_planner"] == pytest.approx(s["ps_ms"] / (1e3 * batched.seconds[0]))
    assert cmp.decision["planner_backend"] == min(times["decision_s"], key=times["decision_s"].get)
    md = (out / "compare.md").read_text()
    assert f"a ratio of {s['ps_over_planner']:.0f} x" in md and f"call (backend={batched.backend})" in md
    assert f"one decision, the fastest backend (backend={cmp.decision['planner_backend']})" in md
    rows = {r["key"]: r for r in csv.DictReader(open(out / "compare.csv"))}
    assert rows["planner_batched"]["backend"] == batched.backend
    assert rows["planner_single"]["method"].endswith(f"(backend={cmp.methods['planner_single'].backend})")


def test_the_planner_timing_is_the_planner_rollout(smoke_run):
    """fly_planner times Planner.rollout itself: a backend made 30 ms slower a call is timed so and not chosen."""
    import time

    from pathrl.build import make_scenario
    from pathrl.compare.methods import fly_planner, shipped_planners
    from pathrl.run_dir import RunDir

    cfg = RunDir(smoke_run).load_config()
    sc = make_scenario(cfg)
    planners, _ = shipped_planners(smoke_run, cfg, sc)
    real = planners["numpy"]

    class Slow:  # numpy's planner, 30 ms slower a call
        backend, scenario, policy = "slow", real.scenario, real.policy

        def rollout(self, starts, headings0=None):
            time.sleep(0.03)
            return real.rollout(starts, headings0)

    starts = compare.random_starts(sc, 3, seed=0)
    one, per = fly_planner({"numpy": real, "slow": Slow()}, starts, batched=False, probe=2)
    assert one.backend == "numpy" and per["slow"] >= 0.03 > per["numpy"]
    slow, per = fly_planner({"slow": Slow()}, starts, batched=False)
    assert slow.backend == "slow" and (slow.seconds >= 0.03).all() and slow.wall_s >= 0.03 * len(starts)
    assert torch.equal(slow.outcomes, one.outcomes) and torch.equal(slow.steps, one.steps)
    batch, per = fly_planner({"slow": Slow()}, starts, batched=True, repeats=2)
    assert batch.wall_s >= 0.03 and batch.seconds == pytest.approx(np.full(len(starts), batch.wall_s / len(starts)))
    assert per["slow"] == pytest.approx(batch.wall_s / len(starts))


STARTS_COLUMNS = (
    "x",
    "y",
    "heading0",
    "tg_length",
    "tg_length_disc",
    "ddpg_outcome",
    "ddpg_steps",
    "ddpg_length",
    "ddpg_ratio",
    "ddpg_single_outcome",
    "ddpg_single_ms",
    "plan_single_outcome",
    "plan_single_ms",
    "plan_outcome",
    "plan_steps",
    "plan_ratio",
    "ps_success",
    "ps_length",
    "ps_ratio",
    "ps_ms",
    "psh_success",
    "psh_length",
    "psh_ratio",
    "psh_ms",
    "ref_success",
    "ref_length",
    "ref_ratio",
    "ref_ms",
    "ref_seed",
    "tg_ms",
)


def _result(success, lengths, **kw):
    n = len(success)
    return compare.MethodResult(
        success=np.asarray(success, bool),
        lengths=np.asarray(lengths, float),
        seconds=np.full(n, 0.002),
        cpu_seconds=np.full(n, 0.001),
        paths=[np.zeros((2, 2))] * n,
        wall_s=0.002 * n,
        cpu_s=0.001 * n,
        **kw,
    )


def test_rows_are_built_from_one_result_per_method(tmp_path):
    """Each method's row: its success share, its lengths over the optimum its paths are comparable with."""
    tg = _result([True, True], [200.0, 400.0], lengths_to_disc=np.array([180.0, 380.0]))
    codes = torch.tensor([1, 2])  # success, collision
    ddpg = _result(
        [True, False], [198.0, math.nan], outcomes=codes, steps=torch.tensor([20, 7]), headings0=torch.zeros(2)
    )
    ps = _result([True, False], [202.0, math.nan])
    cmp = compare.Comparison(
        tmp_path,
        torch.tensor([[1.0, 2.0], [3.0, 4.0]]),
        {"tangent_graph": tg, "pseudo_spectral": ps, "ddpg_batched": ddpg},
        decision={},
        seed=0,
    )
    assert list(cmp.methods) == ["ddpg_batched", "pseudo_spectral", "tangent_graph"]  # the tables' order
    rows = {r["key"]: r for r in cmp.rows}
    assert rows["ddpg_batched"]["ratio_median"] == pytest.approx(198.0 / 180.0)  # to the goal disc
    assert rows["pseudo_spectral"]["ratio_max"] == pytest.approx(202.0 / 200.0)  # to the goal point
    assert rows["tangent_graph"]["ratio_max"] == 1.0 and rows["tangent_graph"]["optimum"] == "itself"
    assert [rows[k]["success"] for k in ("ddpg_batched", "pseudo_spectral", "tangent_graph")] == [50.0, 50.0, 100.0]
    assert rows["ddpg_batched"]["failures"] == "collision 1" and rows["pseudo_spectral"]["failures"] == "not solved 1"
    assert rows["pseudo_spectral"]["ms_per_path"] == pytest.approx(2.0)
    compare.write_starts_csv(cmp, tmp_path / "starts.csv")
    head, first, _ = list(csv.reader(open(tmp_path / "starts.csv")))
    cells = dict(zip(head, first))
    assert head[:5] == ["x", "y", "heading0", "tg_length", "tg_length_disc"]
    assert (cells["ddpg_outcome"], cells["ddpg_ratio"], cells["ps_ratio"]) == ("success", "1.100000", "1.010000")
    assert cells["tg_ms"] == "2.0000" and cells["ps_ms"] == "2.000"
    with pytest.raises(ValueError, match="tangent_graph"):
        compare.Comparison(tmp_path, torch.zeros(2, 2), {"pseudo_spectral": ps}, decision={}, seed=0)


def test_several_runs_give_mean_and_std(comparison, tmp_path):
    cmp, _ = comparison
    compare.write_seed_table([cmp, cmp], ["a", "b"], tmp_path)
    rows = {r["metric"]: r for r in csv.DictReader(open(tmp_path / "compare.csv"))}
    ps = rows["ps_success"]
    assert float(ps["a"]) == float(ps["mean"]) == 100.0 and float(ps["std"]) == 0.0
    assert "mean ± std" in (tmp_path / "compare.md").read_text()


def test_straight_line_success_has_length_ratio_one():
    env_factory = lambda n: make_env("single", "apf_delta", num_envs=n, smart_heading=True)  # noqa: E731
    sc = env_factory(1).scenario
    start = torch.tensor([[-505.0, -400.0]])  # line of sight to the goal (-200, -400): 305 to the point
    res = compare.fly_ddpg(lambda obs: torch.zeros(obs.shape[0], 1), env_factory, start, repeats=1)
    assert int(res.steps[0]) == 29  # the 29th 10-unit step passes within 20 of the goal
    opt = TangentGraph(sc).query((-505.0, -400.0))
    assert opt.length_to_goal_disc == pytest.approx(285.0)
    # the flown length stops where the last segment enters the goal disc: 285, not 290
    assert res.lengths[0] / opt.length_to_goal_disc == pytest.approx(1.0, abs=1e-5)


def test_random_starts_are_seeded_free_and_end_with_the_specialised_start():
    sc = Scenario.from_config(load_group("scenario", "triple"))
    a, b = compare.random_starts(sc, 50, seed=3), compare.random_starts(sc, 50, seed=3)
    assert torch.equal(a, b) and a.shape == (51, 2)
    assert not torch.equal(a, compare.random_starts(sc, 50, seed=4))
    assert not sc.inside_zone(a).any()
    assert a[:-1].abs().max() <= 500 and a[-1].tolist() == [400.0, 400.0]


def test_compare_cli_rejects_a_bad_run_dir_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        compare.main([f"run={tmp_path / 'nope'}"])
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert msg.startswith("error: run=") and "nope" in msg and "\n" not in msg
    with pytest.raises(SystemExit):
        compare.main([f"run={tmp_path}", "starts=zero"])
    assert "starts" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:  # the --option spelling: a deprecation note, then the same error
        compare.main(["--run", str(tmp_path / "nope")])
    assert err.value.code == 2
    note, msg = capsys.readouterr().err.strip().splitlines()
    assert note.startswith("note: pathrl.compare:") and "run=" in note and msg.startswith("error: run=")
    with pytest.raises(SystemExit):
        compare.main([f"run={tmp_path}", f"runs={tmp_path}"])
    assert "one of them" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:  # no arguments: an error, not the usage
        compare.main([])
    assert err.value.code == 2
    msg = capsys.readouterr().err
    assert msg == "error: pathrl.compare: run=... is required (python -m pathrl.compare --help shows the arguments)\n"
    compare.main(["--help"])  # the usage, exit 0
    assert "arguments of pathrl.compare (key=value):" in capsys.readouterr().out


def test_compare_cli_passes_config_overrides_to_the_run(smoke_run, capsys):
    with pytest.raises(SystemExit) as err:  # checked against the run's config before any work
        compare.main([str(smoke_run), "env.no_such_key=1"])
    assert err.value.code == 2
    assert "env.no_such_key is not a config key" in capsys.readouterr().err
    compare.main(["--help"])
    assert "decisions" in capsys.readouterr().out


# ----------------------------------------------------------------------------- pathrl.figures
def test_heatmap_is_eq_reward2_with_w3_zero_at_a_hand_checked_point(tmp_path):
    sc = Scenario.from_config(load_group("scenario", "single"))
    rcfg = load_group("reward", "apf_static")
    # at the goal (-200, -400): w1 * 1 - w2 * Ñ(goal, Pc = (0, 0), S2), S2 = [[57100, 100], [100, 57100]]
    a, c = 57100.0, 100.0
    dx, dy = -200.0, -400.0
    q = (a * dx * dx - 2 * c * dx * dy + a * dy * dy) / (a * a - c * c)  # d^T S2^-1 d
    expected = 5000.0 - 10.0 * math.exp(-0.5 * q)
    assert expected == pytest.approx(4998.26, abs=0.01)
    value = float(figures.reward2_field(torch.tensor([[-200.0, -400.0]]), sc, rcfg)[0])
    assert value == pytest.approx(expected, rel=1e-12)
    xs, ys, vals = figures.heatmap_grid(sc, rcfg, n=201)
    i, j = int(np.argmin(abs(xs + 200))), int(np.argmin(abs(ys + 400)))
    assert (xs[i], ys[j]) == (-200.0, -400.0)
    assert vals[j, i] == pytest.approx(expected, rel=1e-12) and vals[j, i] == vals.max()
    path = figures.plot_heatmap(tmp_path / "p1_heatmap.png", n=101)
    assert path.is_file() and path.stat().st_size < 300_000


def test_feasible_map_needs_only_the_json_and_the_config(smoke_run, tmp_path):
    saved = tmp_path / "saved"
    (saved / ".hydra").mkdir(parents=True)
    shutil.copy(smoke_run / ".hydra" / "config.yaml", saved / ".hydra" / "config.yaml")
    shutil.copy(smoke_run / "feasible_set.json", saved / "feasible_set.json")
    path = figures.plot_feasible(saved, saved, tmp_path / "feasible.png")
    assert path.is_file() and path.stat().st_size < 300_000
    fs = json.loads((saved / "feasible_set.json").read_text())
    img, extent = figures.outcome_image(fs)
    n = fs["grid"]["n"]
    assert img.shape == (n, n, 4) and int(img[..., 3].sum()) == len(fs["starts"])
    x, y = fs["starts"][0]
    i = round((x - extent[0]) / (extent[1] - extent[0]) * n - 0.5)
    j = round((y - extent[2]) / (extent[3] - extent[2]) * n - 0.5)
    assert tuple(img[j, i, :3]) == figures.OUTCOME_RGB[fs["outcomes"][0]]


def test_example_paths_are_reflown_from_the_saved_policy(smoke_run, tmp_path):
    path = figures.plot_paths(smoke_run, examples=2, out_dir=tmp_path)
    assert path.name == "paths_smart_heading.png" and path.stat().st_size < 300_000
    fs = json.loads((smoke_run / "feasible_set.json").read_text())
    idx = figures._pick_examples(fs, 2, seed=0)
    names, paths, _ = figures.refly(smoke_run, np.asarray(fs["starts"])[idx])
    assert names == [fs["outcomes"][i] for i in idx]  # deterministic: the json's outcomes
    assert [len(p) - 1 for p in paths] == [fs["steps"][i] for i in idx]


def test_three_zone_map_from_a_saved_json(tmp_path):
    from pathrl.build import make_env, make_reward, make_scenario
    from pathrl.feasible_set import evaluate_feasible_set, random_policy

    cfg = smoke_cfg("scenario=triple", "scenario.start=[400,400]", "scenario.start_spread=100")
    sc = make_scenario(cfg)
    rw = make_reward(cfg, sc)
    fs = evaluate_feasible_set(
        random_policy(math.radians(15), seed=0), lambda n: make_env(cfg, sc, rw, num_envs=n), grid=9
    )
    (tmp_path / ".hydra").mkdir()
    OmegaConf.save(cfg, tmp_path / ".hydra" / "config.yaml")
    fs.save(tmp_path / "feasible_set.json")
    path = figures.plot_triple(tmp_path, tmp_path / "training4.png")  # no policy.pt2: no example paths
    assert path.is_file() and path.stat().st_size < 300_000
    # what the map shows: the 9 x 9 grid (steps of 125) less the points inside the three zones (9 of the
    # zone at the origin, 4 of the one at (200, -400), 3 of the one at (-300, 200)), one pixel each in its
    # outcome's colour
    data = json.loads((tmp_path / "feasible_set.json").read_text())
    zones = [(0.0, 0.0, 240.0), (200.0, -400.0, 150.0), (-300.0, 200.0, 100.0)]
    side = [-500.0 + 125.0 * k for k in range(9)]
    outside = [[x, y] for y in side for x in side if all((x - cx) ** 2 + (y - cy) ** 2 >= r * r for cx, cy, r in zones)]
    assert data["starts"] == outside and len(outside) == 81 - 16 == 65
    img, _ = figures.outcome_image(data)
    assert img.shape == (9, 9, 4) and int(img[..., 3].sum()) == 65
    for (x, y), name in zip(data["starts"], data["outcomes"]):
        assert tuple(img[round((y + 500) / 125), round((x + 500) / 125), :3]) == figures.OUTCOME_RGB[name], (x, y)


def test_figures_cli_rejects_a_bad_run_dir_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        figures.main(["paths", f"run={tmp_path / 'nope'}", f"out={tmp_path}"])
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert msg.startswith("error: run=") and "\n" not in msg
    # the argparse spelling of earlier versions (--run repeatable): a deprecation note, then the same error
    with pytest.raises(SystemExit) as err:
        figures.main(["paths", "--run", str(tmp_path / "nope"), "--run", str(tmp_path / "b"), "--out", str(tmp_path)])
    assert err.value.code == 2
    note, msg = capsys.readouterr().err.strip().splitlines()
    assert note.startswith("note: pathrl.figures paths:") and f"run={tmp_path / 'nope'},{tmp_path / 'b'}" in note
    assert msg.startswith("error: run=") and "nope" in msg
    for argv, words in (
        (["heatmap", "n=1"], "n must be an integer >= 2"),
        (["feasible", "static=a"], "delta=..."),
        (["nope"], "not a figure"),
        (["paths", "runs=a"], "runs is not an argument"),
    ):
        with pytest.raises(SystemExit) as err:
            figures.main(argv)
        assert err.value.code == 2 and words in capsys.readouterr().err, argv
