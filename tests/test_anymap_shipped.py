"""The any-map policy shipped in the package (pathrl/policies/any_map, docs/anymap.md): planning with no run."""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from pathrl.anymap.planning import map_planner, named_scenario
from pathrl.plan import plan
from pathrl.plan.cli import main
from pathrl.policies import ANY_MAP, any_map_run

STARTS = [[400, 400], [-450, -450], [450, -100], [-100, 450]]
# map_planner on the source run's files (python -m pathrl.train experiment=any_map, seed 0: source.txt), torch
SOURCE = {
    "triple": ([106, 24, 70, 88], [1051.2408443558827, 239.92965744065978, 699.9187666538987, 870.3355745076898]),
    "random": ([87, 80, 37, 105], [868.5726251458342, 790.7700250280047, 362.16983439846706, 1041.6154242853106]),
}


def _segment_distance(p, q, c) -> float:
    (px, py), (qx, qy), (cx, cy) = p, q, c
    dx, dy = qx - px, qy - py
    t = max(0.0, min(1.0, ((cx - px) * dx + (cy - py) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px + t * dx - cx, py + t * dy - cy)


@pytest.mark.parametrize("name", ["triple", "random"])
def test_shipped_policy_plans_to_the_goal_as_the_source_run(name):
    result = map_planner(None, name)(STARTS)
    steps, lengths = SOURCE[name]
    assert result.outcomes == ["success"] * 4
    assert result.steps.tolist() == steps
    np.testing.assert_allclose(result.lengths, lengths, rtol=0, atol=1e-9)
    sc = named_scenario(name)  # by hand: the last segment enters the goal disc, no segment enters a zone
    for path in result.paths:
        assert _segment_distance(path[-2], path[-1], sc.goal) <= sc.goal_radius
        clear = min(_segment_distance(p, q, z[:2]) - z[2] for p, q in zip(path, path[1:]) for z in sc.zones)
        assert clear >= 0
        assert math.dist(path[0], path[1]) == pytest.approx(40 * 0.25, abs=1e-4)  # env.speed * env.dt a step


@pytest.mark.skipif(not os.environ.get("PATHRL_ANYMAP_SOURCE"), reason="PATHRL_ANYMAP_SOURCE: the source run dir")
@pytest.mark.parametrize("name", ["triple", "random"])
def test_shipped_files_fly_the_source_runs_paths(name):
    source = map_planner(os.environ["PATHRL_ANYMAP_SOURCE"], name)(STARTS)
    shipped = map_planner(None, name)(STARTS)
    assert shipped.outcomes == source.outcomes
    assert all(np.array_equal(a, b) for a, b in zip(shipped.paths, source.paths))


def test_shipped_files_are_those_source_txt_names():
    text = (ANY_MAP / "source.txt").read_text()
    assert "python -m pathrl.train experiment=any_map" in text
    for name in ("config.yaml", "policy.pt2", "policy.onnx"):
        digest = hashlib.sha256((ANY_MAP / name).read_bytes()).hexdigest()
        assert f"{digest}  {name}" in text, name
    cfg = any_map_run().load_config()
    assert cfg.seed == 0 and cfg.any_map.keep == "last" and cfg.scenario.layout_seed == 500000


def test_shipped_onnx_gives_the_programs_actions():
    pytest.importorskip("onnxruntime")
    from pathrl.plan.backends import load_backend_policy

    rd = any_map_run()
    obs = map_planner(None, "triple").policy  # MapInputPolicy: the [N, 30] observations of real states
    g = torch.Generator().manual_seed(0)
    xy = torch.rand(64, 2, generator=g) * 1000 - 500
    raw = torch.cat((xy, torch.rand(64, 1, generator=g) * 6 - 3, torch.zeros(64, 1)), -1)
    full = torch.cat((raw, obs.columns(raw[:, 0], raw[:, 1])), -1)
    a_pt2 = load_backend_policy(rd, "torch", 1)(full).detach()
    a_onnx = load_backend_policy(rd, "onnx", 1)(full)
    assert a_pt2.shape == (64, 1) and float(a_pt2.abs().max()) > 0
    torch.testing.assert_close(a_onnx, a_pt2, rtol=0, atol=1e-5)


def test_plan_function_with_no_run():
    p = plan(None, [[400, 400]], scenario="triple")
    assert p.outcomes == ["success"] and p.steps.tolist() == SOURCE["triple"][0][:1]


def test_cli_no_run_plans_with_the_shipped_policy(tmp_path, capsys):
    out = tmp_path / "plan.json"
    main(["scenario=triple", "starts=[[400,400],[-450,-450]]", f"json={out}"])
    text = capsys.readouterr().out
    assert "2/2 success" in text and "the shipped any-map policy on triple" in text
    doc = json.loads(out.read_text())
    assert doc["run"] is None and doc["scenario"] == "triple" and doc["steps"] == SOURCE["triple"][0][:2]


@pytest.fixture
def own_map_run(tmp_path):
    """The shipped files as a run of one map (no any_map group): scenario= is refused for it."""
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    cfg = yaml.safe_load((ANY_MAP / "config.yaml").read_text())
    del cfg["any_map"]
    (run / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    shutil.copy(ANY_MAP / "policy.pt2", run / "policy.pt2")
    return run


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["start=[400,400]"], "pathrl.plan: give run=<run dir>, or scenario=<a map> for the shipped any-map policy"),
        (["scenario=nope", "start=[400,400]"], "scenario=nope is not a known scenario (choose from "),
        (["scenario=triple", "start=[0,0]"], "start [0.0, 0.0] lies inside a no-go zone"),
        (["scenario=triple", "start=[400,400]", "backend=c"], "backend=c: an any-map run"),
        (["run=OWN", "scenario=triple", "start=[400,400]"], "scenario= needs an any-map run (experiment=any_map)"),
    ],
)
def test_cli_shipped_bad_input_is_one_line(own_map_run, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main([a.replace("OWN", str(own_map_run)) for a in argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1, err


def test_package_data_names_the_shipped_files():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    data = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    patterns = data["tool"]["setuptools"]["package-data"]["pathrl.policies"]
    shipped = {p.name for p in ANY_MAP.iterdir()}
    assert shipped == {"config.yaml", "policy.pt2", "policy.onnx", "source.txt"}
    assert all(any(Path("any_map", n).match(p) for p in patterns) for n in shipped)
