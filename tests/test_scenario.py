"""Maps: random layouts (pathrl.scenario.random_layout, scenario=random), a map's one-line errors, a user's own
scenario file, and the map a run's MCAP log and figures draw."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from pathrl.baselines.tangent_graph import TangentGraph
from pathrl.config import compose, load_group
from pathrl.errors import ConfigError
from pathrl.maps import check_reachable
from pathrl.scenario import Scenario, random_layout
from pathrl.validation import validate_cfg

torch.set_num_threads(1)

SQUARE, WORLD = ((-500.0, 500.0), (-500.0, 500.0)), ((-750.0, 750.0), (-750.0, 750.0))


def grid_points(box, n):
    (x0, x1), (y0, y1) = box
    return [(x, y) for x in np.linspace(x0, x1, n) for y in np.linspace(y0, y1, n)]


def free(point, zones):
    return all(math.hypot(point[0] - cx, point[1] - cy) >= r for cx, cy, r in zones)


# ----------------------------------------------------------------------------- random layouts
def test_the_same_layout_seed_gives_the_same_map_pinned_to_its_numbers():
    a = random_layout(7, 4)
    assert a == random_layout(7, 4) == random_layout(np.random.Generator(np.random.PCG64(7)), 4, name="random4_s7")
    # PCG64's raw stream is fixed by the seed (numpy keeps its bit generators' streams): these numbers hold on
    # every machine; a change to the generator that moves them changes every scenario=random map
    assert a.name == "random4_s7"
    assert a.zones == [(125.0, 397.0, 200.0), (-275.0, -200.0, 217.0), (-495.0, 321.0, 203.0), (417.0, 129.0, 153.0)]
    assert a.goal == (-3.0, -252.0)
    assert random_layout(8, 4).zones != a.zones


@pytest.mark.parametrize("n_zones", [1, 2, 3, 4, 5])
def test_every_generated_layout_keeps_its_guarantees(n_zones):
    """200 layout seeds per count: radii and centres in range, gaps, zones inside the world, the goal's clearance,
    the share of the start square covered, each checked here in plain math."""
    for seed in range(200):
        sc = random_layout(seed, n_zones)
        assert len(sc.zones) == n_zones and sc.name == f"random{n_zones}_s{seed}"
        for i, (cx, cy, r) in enumerate(sc.zones):
            assert 60 <= r <= 240 and -500 <= cx <= 500 and -500 <= cy <= 500
            assert min(cx - r + 750, 750 - cx - r, cy - r + 750, 750 - cy - r) >= 20  # min_gap from the world's edge
            for ox, oy, orad in sc.zones[i + 1 :]:
                assert math.hypot(cx - ox, cy - oy) - r - orad >= 20
            assert math.hypot(sc.goal[0] - cx, sc.goal[1] - cy) - r >= 40  # 2 goal radii clear
        assert -500 <= sc.goal[0] <= 500 and -500 <= sc.goal[1] <= 500
        pts = grid_points(SQUARE, 21)
        assert sum(free(p, sc.zones) for p in pts) >= 0.45 * len(pts)  # at most half covered (on a 41-grid)


@pytest.mark.parametrize("n_zones", [1, 2, 3, 4, 5])
def test_the_goal_of_every_layout_is_reached_from_every_free_start_by_the_tangent_graph(n_zones):
    """40 layout seeds per count: the tangent graph (an independent path: Dijkstra over tangents and arcs) finds
    a path from every free start of a 6 x 6 grid over the start square, and from every tangent point it has."""
    for seed in range(40):
        sc = random_layout(seed, n_zones)
        graph = TangentGraph(sc)
        assert np.isfinite(graph.dist_to_goal).all(), f"layout {seed}: a tangent point cut off from the goal"
        for p in grid_points(SQUARE, 6):
            if free(p, sc.zones):
                assert graph.query(p).feasible, f"layout {seed}: no path from {p}"


def test_overlapping_layouts_never_wall_off_a_pocket():
    """min_gap < 0: zones overlap (some layouts here do), never in a ring, and the goal is reached from every
    free start of an 8 x 8 grid."""
    overlapping = 0
    for seed in range(30):
        sc = random_layout(seed, 5, min_gap=-100.0, radius_range=(100, 240))
        pairs = [(a, b) for i, a in enumerate(sc.zones) for b in sc.zones[i + 1 :]]
        overlapping += any(math.hypot(a[0] - b[0], a[1] - b[1]) < a[2] + b[2] for a, b in pairs)
        assert all(math.hypot(a[0] - b[0], a[1] - b[1]) - a[2] - b[2] >= -100 for a, b in pairs)
        graph = TangentGraph(sc)
        for p in grid_points(SQUARE, 8):
            if free(p, sc.zones):
                assert graph.query(p).feasible, f"layout {seed}: no path from {p}"
    assert overlapping >= 10


def test_a_fixed_start_is_kept_clear_of_the_zones():
    for seed in range(50):
        sc = random_layout(seed, 5, start=(400.0, 400.0), start_spread=30.0)
        assert all(math.hypot(400 - cx, 400 - cy) - r >= math.sqrt(2) * 30 for cx, cy, r in sc.zones)


# ----------------------------------------------------------------------------- the config
def test_scenario_random_builds_the_layout_of_its_keys_and_names_it():
    cfg = compose(["scenario=random", "scenario.n_zones=3", "scenario.layout_seed=11", "scenario.min_gap=50"])
    sc = validate_cfg(cfg).scenario
    assert sc == random_layout(11, 3, min_gap=50.0) and sc.name == "random3_s11"


def test_the_run_directory_is_named_after_the_map():
    from omegaconf import OmegaConf

    from pathrl.early import compose_train
    from pathrl.run_dir import register_resolvers

    register_resolvers()  # as pathrl.train does
    cfg = compose_train(["scenario=random", "scenario.n_zones=4", "scenario.layout_seed=7"])
    run_dir = OmegaConf.to_container(cfg.hydra.run, resolve=True)["dir"]
    assert run_dir.endswith("_random4_s7_apf_delta_s0"), run_dir


def test_a_saved_config_rebuilds_the_same_map(tmp_path):
    """What evaluate, plan, compare, inspect and resume read: the run's .hydra/config.yaml (saved unresolved, as
    Hydra saves it), through RunDir.load_config and the builders."""
    from omegaconf import OmegaConf

    from pathrl.build import make_scenario
    from pathrl.run_dir import RunDir
    from pathrl.validation import TOOL_GROUPS

    cfg = compose(["scenario=random", "scenario.n_zones=5", "scenario.layout_seed=123"])
    (tmp_path / ".hydra").mkdir()
    OmegaConf.save(cfg, tmp_path / ".hydra" / "config.yaml")
    assert "${.n_zones}" in (tmp_path / ".hydra" / "config.yaml").read_text()
    saved = RunDir(tmp_path).load_config()
    assert validate_cfg(saved, groups=TOOL_GROUPS, saved=True).scenario == random_layout(123, 5)
    assert make_scenario(saved) == random_layout(123, 5)


@pytest.mark.parametrize(
    "override, words",
    [
        ("scenario.n_zones=0", "scenario.n_zones must be an integer >= 1 (zones drawn) or null, got 0"),
        ("scenario.layout_seed=-1", "scenario.layout_seed must be an integer >= 0 or null, got -1"),
        ("scenario.layout_seed=1.5", "scenario.layout_seed must be an integer >= 0 or null, got 1.5"),
        ("scenario.radius_range=[0,100]", "scenario.radius_range must be [min, max] with 0 < min <= max, got [0, 100]"),
        ("scenario.min_gap=abc", "scenario.min_gap must be a number, got 'abc'"),
    ],
)
def test_a_bad_layout_key_is_one_line_before_torch_and_after(override, words):
    from pathrl.early import early_error

    with pytest.raises(ConfigError) as info:
        validate_cfg(compose(["scenario=random", override]))
    assert str(info.value) == words
    assert str(early_error(["scenario=random", override])) == words  # the early check says the same first


@pytest.mark.parametrize(
    "override, words",
    [
        ("scenario.radius_range=[200,100]", "scenario.radius_range must be [min, max] with 0 < min <= max, got"),
        ("scenario.radius_range=[100]", "scenario.radius_range must be [min, max], got [100]"),
        ("scenario.zones=[{center:[0,0],radius:50}]", "scenario.zones must be null with scenario.n_zones set"),
        ("scenario.goal=[0,0]", "scenario.goal must be null with scenario.n_zones set"),
        ("scenario.layout_seed=null", "scenario.layout_seed must be an integer >= 0 with scenario.n_zones set"),
        ("scenario.n_zones=40", "scenario.n_zones=40: no layout with radii in [60.0, 240.0] and min_gap 20 fits"),
    ],
)
def test_a_layout_that_cannot_be_drawn_is_one_line(override, words):
    with pytest.raises(ConfigError) as info:
        validate_cfg(compose(["scenario=random", override]))
    assert str(info.value).startswith(words) and "\n" not in str(info.value), str(info.value)


def test_layout_keys_without_n_zones_are_an_error():
    with pytest.raises(ConfigError, match=r"^scenario.layout_seed is set but scenario.n_zones is null"):
        Scenario.from_config(dict(load_group("scenario", "single"), layout_seed=3))


# ----------------------------------------------------------------------------- maps that cannot work
RING = [(200 * math.cos(k * math.pi / 3), 200 * math.sin(k * math.pi / 3), 120.0) for k in range(6)]  # overlapping


def fixed_map(zones, goal, **keys):
    return dict(name="m", zones=[{"center": [cx, cy], "radius": r} for cx, cy, r in zones], goal=list(goal), **keys)


@pytest.mark.parametrize(
    "zones, goal, keys, words",
    [
        ([(0, 0, 240)], (0, 100), {}, "scenario.goal [0.0, 100.0] lies inside scenario.zones[0]"),
        ([(0, 0, 240)], (0, -240), {}, "scenario.goal [0.0, -240.0] lies on the edge of scenario.zones[0]"),
        ([(0, 0, 240)], (800, 0), {}, "scenario.goal [800.0, 0.0] lies outside scenario.world"),
        (
            [(0, 0, 240), (900, 0, 100)],
            (-200, -400),
            {},
            "scenario.zones[1] (center [900.0, 0.0], radius 100.0) lies entirely outside scenario.world",
        ),
        (
            [(0, 0, 240)],
            (-200, -400),
            {"start_region": [[-800, 500], [-500, 500]]},
            "scenario.start_region ((-800.0, 500.0), (-500.0, 500.0)) must lie inside scenario.world",
        ),
        (
            [(0, 0, 800)],
            (740, 740),
            {},
            "scenario.start_region ((-500.0, 500.0), (-500.0, 500.0)) lies entirely inside scenario.zones",
        ),
        (
            RING,
            (0, 0),
            {"start_region": [[-500, 500], [250, 500]]},
            "scenario.goal [0.0, 0.0] cannot be reached from scenario.start_region: the zones wall it in",
        ),
        (RING, (-450, -450), {"start": [0, 0]}, "scenario.goal [-450.0, -450.0] cannot be reached from scenario.start"),
    ],
    ids=[
        "goal_inside",
        "goal_on_edge",
        "goal_outside_world",
        "zone_outside_world",
        "start_region_beyond_world",
        "start_region_inside_zones",
        "goal_walled_in",
        "start_walled_in",
    ],
)
def test_a_map_that_cannot_work_is_one_line_naming_the_key(zones, goal, keys, words):
    """Scenario's own checks, then the reachability check the validation adds (pathrl.maps.check_reachable)."""
    with pytest.raises(ConfigError) as info:
        check_reachable(Scenario.from_config(fixed_map(zones, goal, **keys)))
    assert str(info.value).startswith(words) and "\n" not in str(info.value), str(info.value)


def test_maps_that_work_pass():
    # a zone partly outside the world (a wall), a goal whose disc overlaps a zone
    check_reachable(Scenario.from_config(fixed_map([(0, 0, 240), (760, 0, 100)], (-200, -400))))
    check_reachable(Scenario.from_config(fixed_map([(0, 0, 240)], (0, -250))))
    # a pocket walled off inside the start square (its starts fail; the goal is reached from the rest)
    check_reachable(Scenario.from_config(fixed_map(RING, (-450, -450))))
    for name in ("single", "triple"):
        check_reachable(Scenario.from_config(load_group("scenario", name)))


def test_the_validation_checks_that_the_goal_can_be_reached():
    zones = ",".join(f"{{center:[{x:.3f},{y:.3f}],radius:{r:g}}}" for x, y, r in RING)
    overrides = [f"scenario.zones=[{zones}]", "scenario.goal=[-450,-450]", "scenario.start=[0,0]"]
    with pytest.raises(ConfigError, match=r"^scenario.goal \[-450.0, -450.0\] cannot be reached from scenario.start "):
        validate_cfg(compose(overrides))


def test_the_example_user_map_passes():
    root = Path(__file__).resolve().parents[1]
    from omegaconf import OmegaConf

    sc = Scenario.from_config(OmegaConf.to_container(OmegaConf.load(root / "conf" / "scenario" / "four_zones.yaml")))
    check_reachable(sc)


# ----------------------------------------------------------------------------- a user's own scenario file
USER_MAP = "name: {name}\nzones:\n  - {{center: [0, 0], radius: 100}}\ngoal: [-300, -300]\ngoal_radius: 20\n"
USER_MAP += "start_region: [[-500, 500], [-500, 500]]\nworld: [[-750, 750], [-750, 750]]\n"
USER_MAP += "start: null\nstart_spread: 0\n"


def test_a_users_scenario_file_is_found_before_the_packaged_one(tmp_path, monkeypatch):
    """./conf/scenario/triple.yaml replaces the shipped triple; $PATHRL_CONFIG_DIR comes before ./conf."""
    local, env_dir = tmp_path / "conf" / "scenario", tmp_path / "mine" / "scenario"
    local.mkdir(parents=True)
    env_dir.mkdir(parents=True)
    (local / "triple.yaml").write_text(USER_MAP.format(name="local_triple"))
    (local / "my_map.yaml").write_text(USER_MAP.format(name="local_map"))
    (env_dir / "my_map.yaml").write_text(USER_MAP.format(name="env_map"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("PATHRL_CONFIG_DIR", raising=False)
    assert compose(["scenario=triple"]).scenario.name == "local_triple"
    assert load_group("scenario", "triple")["name"] == "local_triple"
    assert validate_cfg(compose(["scenario=my_map"])).scenario.zones == [(0.0, 0.0, 100.0)]
    assert compose(["scenario=my_map"]).scenario.name == "local_map"
    monkeypatch.setenv("PATHRL_CONFIG_DIR", str(tmp_path / "mine"))
    assert compose(["scenario=my_map"]).scenario.name == "env_map"
    assert load_group("scenario", "my_map")["name"] == "env_map"
    assert compose(["scenario=triple"]).scenario.name == "local_triple"  # ./conf still before the shipped one
    assert compose(["scenario=single"]).scenario.name == "single"


def test_a_printed_random_map_is_a_scenario_file_that_trains_the_same_map(tmp_path, monkeypatch, capsys):
    """python -m pathrl.maps ... > conf/scenario/my_map.yaml, then scenario=my_map: the same zones and goal."""
    from pathrl.maps import main

    assert main(["scenario=random", "scenario.n_zones=5", "scenario.layout_seed=42"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# python -m pathrl.maps scenario=random")
    (tmp_path / "conf" / "scenario").mkdir(parents=True)
    (tmp_path / "conf" / "scenario" / "my_map.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("PATHRL_CONFIG_DIR", raising=False)
    sc = validate_cfg(compose(["scenario=my_map"])).scenario
    assert sc == random_layout(42, 5) and "n_zones" not in compose(["scenario=my_map"]).scenario


# ----------------------------------------------------------------------------- what a run draws
def test_a_four_zone_maps_mcap_scene_and_figure_hold_its_four_zones(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mcap.reader import make_reader

    from pathrl.env import make_env
    from pathrl.mcap import EpisodeLogger
    from pathrl.mcap.reader import read_log
    from pathrl.plots import draw_world

    sc = random_layout(7, 4)
    env = make_env(sc, "apf_delta", num_envs=4, seed=0, max_steps=5)
    with torch.no_grad(), EpisodeLogger.from_env(tmp_path, env, train_every=1) as logger:
        logger.log_rollout(env.rollout(6, break_when_any_done=False), "eval", {"frames": 0})
    assert read_log(tmp_path).scenario["zones"] == [list(z) for z in sc.zones]
    with open(tmp_path / "episodes.mcap", "rb") as f:
        worlds = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/world"]
    assert worlds
    for msg in worlds:
        (entity,) = msg["entities"]
        at = [c["pose"]["position"] for c in entity["cylinders"]]
        discs = [(p["x"], p["y"], c["size"]["x"] / 2) for p, c in zip(at, entity["cylinders"])]
        assert discs == sc.zones and entity["metadata"][0]["value"] == "random4_s7"
    fig, ax = plt.subplots()
    draw_world(ax, sc)
    circles = [(p.center, p.radius) for p in ax.patches if isinstance(p, matplotlib.patches.Circle)]
    plt.close(fig)
    assert circles == [((cx, cy), r) for cx, cy, r in sc.zones] + [(sc.goal, sc.goal_radius)]


@pytest.mark.slow
def test_a_random_map_run_trains_and_its_tools_rebuild_the_map(tmp_path):
    """``python -m pathrl.train scenario=random ... debug=smoke`` end to end, then plan and evaluate on its saved
    config (about a minute on 2 cores)."""
    py = [sys.executable, "-m"]
    keys = ["scenario=random", "scenario.n_zones=4", "scenario.layout_seed=7"]
    subprocess.run([*py, "pathrl.train", *keys, "debug=smoke", "logging.progress=false"], cwd=tmp_path, check=True)
    (run,) = (tmp_path / "logs" / "runs").iterdir()
    assert run.name.endswith("_random4_s7_apf_delta_s0")
    from pathrl.plan import Planner

    assert Planner.from_run(run).scenario == random_layout(7, 4)
    out = subprocess.run(
        [*py, "pathrl.evaluate", f"run={run}", "evaluation.grid=3"], cwd=tmp_path, check=True, capture_output=True
    )
    assert "coverage" in out.stdout.decode()
