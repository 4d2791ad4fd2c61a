"""pathrl.plan (the env's dynamics in plain tensors) and pathrl.export (policy.onnx).

One smoke run, trained once for the module, is planned from random starts and compared with
:func:`pathrl.feasible_set.fly` through the TorchRL env; its actor is exported to ONNX and run
with onnxruntime, in this process and in a fresh one that imports neither pathrl nor torch.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from pathrl.build import make_eval_env, make_reward, make_scenario
from pathrl.errors import ConfigError
from pathrl.outcomes import Outcome
from pathrl.plan import Planner, lengths_to_goal_disc, main, plan
from pathrl.run_dir import RunDir

from conftest import finished_smoke_run

ort = pytest.importorskip("onnxruntime")

# starts near the goal (-200, -400): the smoke policy (3 % coverage) reaches it from some of them
NEAR_GOAL = [[-250.0, -350.0], [-200.0, -300.0], [-150.0, -420.0], [-260.0, -440.0], [-120.0, -380.0]]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A finished smoke run with its config where Hydra puts it, its actor and ``policy.onnx`` beside ``policy.pt2``.

    ``(run dir, cfg, PolicyNet)``; the net is the best actor of the checkpoint, the one exported.
    """
    from pathrl.export import export_onnx

    path, cfg, net = finished_smoke_run(tmp_path_factory.mktemp("plan_smoke"))
    # what the training run's finish does: policy.onnx from the same actor as policy.pt2
    assert export_onnx(net, path / "policy.onnx") == path / "policy.onnx"
    return path, cfg, net


def random_starts(cfg, n: int, seed: int) -> torch.Tensor:
    sc = make_scenario(cfg)
    return sc.sample_free_starts(n, torch.Generator().manual_seed(seed))


def random_obs(n: int, seed: int, max_steps: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    u = torch.rand(n, 4, generator=g)
    return torch.stack(
        (
            u[:, 0] * 1500 - 750,
            u[:, 1] * 1500 - 750,
            (u[:, 2] * 2 - 1) * math.pi,
            torch.floor(u[:, 3] * (max_steps + 1)),
        ),
        1,
    )


# ----------------------------------------------------------------------------- plan against the env
def test_plan_matches_fly_through_the_env(run):
    from pathrl.compare import flown_lengths
    from pathrl.feasible_set import fly

    path, cfg, _ = run
    starts = torch.cat((random_starts(cfg, 50, seed=3), torch.tensor(NEAR_GOAL)))
    result = plan(path, starts)
    sc = make_scenario(cfg)
    env = make_eval_env(cfg, sc, make_reward(cfg, sc), num_envs=starts.shape[0])
    outcome, steps, headings0, paths, _ = fly(RunDir(path).load_policy(), env, starts)

    names = set(result.outcomes)
    assert "success" in names and len(names) >= 3  # a comparison of several kinds of ending
    assert result.codes.tolist() == outcome.tolist()
    assert result.outcomes == [Outcome.name(c) for c in outcome.tolist()]
    assert result.steps.tolist() == steps.tolist()
    np.testing.assert_array_equal(result.headings0, headings0.double().numpy())
    for i, p in enumerate(result.paths):
        k = int(steps[i])
        assert p.shape == (k + 1, 2)
        np.testing.assert_allclose(p, paths[: k + 1, i].double().numpy(), rtol=0, atol=1e-4)
    # the flown lengths: the same as pathrl.compare's, NaN exactly where the path did not succeed
    ref = flown_lengths(paths, steps, outcome, sc.goal, sc.goal_radius)
    np.testing.assert_allclose(result.lengths, ref, rtol=1e-9, atol=1e-6, equal_nan=True)
    assert np.isnan(result.lengths).tolist() == (outcome != Outcome.SUCCESS).tolist()
    # the optimum is a lower bound of every successful path
    ok = result.success
    assert (result.ratio[ok] >= 1 - 1e-9).all(), result.ratio[ok]
    np.testing.assert_allclose(result.ratio[ok], result.lengths[ok] / result.optimum[ok])
    assert np.isnan(result.ratio[~ok]).all()
    assert result.decisions == int(steps.max())  # the loop ends when the last path ends


def test_optimum_by_hand(run):
    path, cfg, _ = run
    # in line of sight of the goal (-200, -400), the optimum is the distance less goal_radius 20: from (-200, -300)
    # the segment stays 360.6 from the zone's centre (0, 0) (radius 240), from (+-400, -400) and (-600, -400) 400
    result = plan(path, [[-200.0, -300.0], [400.0, -400.0], [-600.0, -400.0]], max_steps=3)
    np.testing.assert_allclose(result.optimum, [80.0, 580.0, 380.0], rtol=0, atol=1e-9)
    assert result.max_steps == 3 and result.steps.max() <= 3
    # from (400, 400) the zone blocks the straight line (length 1000): the optimum is longer
    far = plan(path, [400.0, 400.0], max_steps=1)
    assert far.optimum[0] > math.hypot(600.0, 800.0) - 20.0


def test_lengths_to_goal_disc_by_hand():
    # two paths along the x axis, 10 a step; goal (35, 0) radius 20: the disc begins at x = 15
    paths = np.zeros((4, 2, 2))
    paths[:, 0, 0] = [0.0, 10.0, 20.0, 20.0]  # success in step 2, entering at x = 15: length 10 + 5
    paths[:, 1, 0] = [0.0, 10.0, 20.0, 30.0]  # not a success: NaN
    out = lengths_to_goal_disc(paths, np.array([2, 3]), np.array([Outcome.SUCCESS, Outcome.TIMEOUT]), (35.0, 0.0), 20.0)
    assert out[0] == pytest.approx(15.0, abs=1e-12) and math.isnan(out[1])
    # a diagonal last step from (0, 0) to (6, 8) towards the goal (12, 16), 20 away, radius 15: enters at s = 1/2
    diag = np.array([[[-3.0, -4.0]], [[0.0, 0.0]], [[6.0, 8.0]]])
    out = lengths_to_goal_disc(diag, np.array([2]), np.array([Outcome.SUCCESS]), (12.0, 16.0), 15.0)
    assert out[0] == pytest.approx(5.0 + 5.0, abs=1e-12)
    # a start already in the disc, success in step 1: length 0
    inside = np.array([[[1.0, 0.0]], [[11.0, 0.0]]])
    assert lengths_to_goal_disc(inside, np.array([1]), np.array([Outcome.SUCCESS]), (0.0, 0.0), 5.0)[0] == 0.0


# ----------------------------------------------------------------------------- the command line
def test_cli_spellings_json_and_plot(run, tmp_path, capsys):
    path, _, _ = run
    new, old = tmp_path / "new.json", tmp_path / "old.json"
    png = tmp_path / "paths.png"
    main([f"run={path}", "starts=[[-250,-350],[400,400]]", f"json={new}", f"plot={png}"])
    printed = capsys.readouterr()
    main([str(path), "--starts", "[[-250,-350],[400,400]]", "--json", str(old)])  # positional run, --option
    printed_old = capsys.readouterr()
    assert "deprecated" in printed_old.err and "deprecated" not in printed.err

    doc, doc_old = json.loads(new.read_text()), json.loads(old.read_text())
    for d in (doc, doc_old):
        d.pop("seconds")
    assert doc == doc_old
    ref = plan(path, [[-250.0, -350.0], [400.0, 400.0]])
    assert doc["run"] == str(path) and doc["backend"] == "torch" and doc["max_steps"] == ref.max_steps
    assert doc["outcomes"] == ref.outcomes and doc["steps"] == ref.steps.tolist()
    assert doc["starts"] == [[-250.0, -350.0], [400.0, 400.0]]
    assert [len(p) for p in doc["paths"]] == (ref.steps + 1).tolist()
    np.testing.assert_allclose(np.array(doc["paths"][1]), ref.paths[1], rtol=0, atol=0)
    for key in ("lengths", "optimum", "ratio"):  # NaN / inf are null in the JSON
        assert doc[key] == [float(v) if math.isfinite(v) else None for v in getattr(ref, key)]
    # the printed table: one row per start with its outcome and steps, then the summary
    rows = printed.out.splitlines()[1:3]
    for row, name, k in zip(rows, ref.outcomes, ref.steps.tolist()):
        assert row.split()[3:5] == [name, str(k)]
    assert f"{int(ref.success.sum())}/2 success" in printed.out
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    main([f"run={path}", "start=-250,-350", "max_steps=4"])  # one start, without brackets
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[:2] == ["[-250,", "-350]"] and int(out[1].split()[4]) <= 4
    main([f"run={path}", "start=[-250,-350]", "backend=onnx"])
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[3:5] == [ref.outcomes[0], str(ref.steps[0])] and out[2].endswith("(onnx)")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["start=[0,0]"], "start [0.0, 0.0] lies inside a no-go zone"),
        (["start=[900,0]"], "start [900.0, 0.0] lies outside scenario.world"),
        (["starts=[[400,400],[10,20]]"], "starts [10.0, 20.0] lies inside a no-go zone"),
        (["start=[1,2,3]"], "pathrl.plan: start must be a point [x, y], got '[1,2,3]'"),
        (["start=[1e9,0]"], "start [1000000000.0, 0.0] lies outside scenario.world"),
        (["start=[-1E+9,0]"], "start [-1000000000.0, 0.0] lies outside scenario.world"),
        (["start=[nan,0]"], "pathrl.plan: start must be finite, got [nan, 0.0]"),
        (["start=[0,-inf]"], "pathrl.plan: start must be finite, got [0.0, -inf]"),
        (["starts=[[400,400],[inf,0]]"], "pathrl.plan: starts[1] must be finite, got [inf, 0.0]"),
        (["starts=[[400,400],[0,1e9]]"], "starts [0.0, 1000000000.0] lies outside scenario.world"),
        (["start=[400,abc]"], "pathrl.plan: start must be a point [x, y], got '[400,abc]'"),
        (["start=[400,true]"], "pathrl.plan: start must be a point [x, y], got '[400,true]'"),
        (["start=[400,400]", "plot=/no/such/dir/p.png"], "plot=/no/such/dir/p.png: the directory /no/such/dir does"),
        (["start=[400,400]", "json=/no/such/dir/p.json"], "json=/no/such/dir/p.json: the directory /no/such/dir do"),
        (["start=[400,400]", "starts=[[400,400]]"], "give start=[x,y] or starts=[[x,y],...] (one of them)"),
        ([], "give start=[x,y] or starts=[[x,y],...] (one of them)"),
        (["start=[400,400]", "backend=jax"], "pathrl.plan: backend must be torch, onnx, numpy or c, got 'jax'"),
        (["start=[400,400]", "max_steps=0"], "pathrl.plan: max_steps must be a positive integer, got '0'"),
    ],
)
def test_cli_bad_input_is_one_line(run, capsys, argv, message):
    path, _, _ = run
    with pytest.raises(SystemExit) as exc:
        main([f"run={path}", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1, err


def test_plan_function_errors(run, tmp_path):
    path, _, _ = run
    with pytest.raises(ConfigError, match=r"^start \[0.0, 0.0\] lies inside a no-go zone"):
        plan(path, [0.0, 0.0])
    with pytest.raises(ConfigError, match=r"^start must be \[x, y\]"):
        plan(path, [[1.0, 2.0, 3.0]])
    with pytest.raises(ConfigError, match=r"^start must be \[x, y\]"):
        plan(path, [math.nan, 0.0])
    with pytest.raises(ConfigError, match="not a finished pathrl run"):
        plan(tmp_path, [400.0, 400.0])
    # a run without policy.onnx (trained before it was written, or without the onnx extra)
    shutil.copytree(path / ".hydra", tmp_path / ".hydra")
    shutil.copy(path / "policy.pt2", tmp_path / "policy.pt2")
    assert plan(tmp_path, [400.0, 400.0], max_steps=2).backend == "torch"
    with pytest.raises(ConfigError, match=r"policy.onnx: no such ONNX policy"):
        plan(tmp_path, [400.0, 400.0], backend="onnx")


# ----------------------------------------------------------------------------- ONNX
def test_onnx_matches_the_pytorch_actor(run, tmp_path):
    from pathrl.agents import PolicyNet
    from pathrl.export import export_onnx, load_onnx

    path, cfg, net = run
    onnx_model = load_onnx(path / "policy.onnx")
    pt2 = RunDir(path).load_policy()
    # a second net with other weights and sizes: the export is not specific to one network
    torch.manual_seed(1)
    other = PolicyNet(500.0, 300, math.radians(15), hidden=(64, 48))
    other_model = load_onnx(export_onnx(other, tmp_path / "other.onnx"))
    for n, seed in ((1, 0), (7, 1), (300, 2), (4096, 3)):
        obs = random_obs(n, seed, int(cfg.env.max_steps))
        got = onnx_model.run(["action"], {"obs": obs.numpy()})[0]
        assert got.shape == (n, 1) and got.dtype == np.float32
        with torch.no_grad():
            np.testing.assert_allclose(got, net(obs).numpy(), rtol=0, atol=1e-5)
            np.testing.assert_allclose(got, pt2(obs).numpy(), rtol=0, atol=1e-5)
            np.testing.assert_allclose(
                other_model.run(["action"], {"obs": obs.numpy()})[0], other(obs).numpy(), rtol=0, atol=1e-5
            )
        assert np.abs(got).max() <= math.radians(float(cfg.env.max_turn_deg)) + 1e-7
    (inp,), (out,) = onnx_model.get_inputs(), onnx_model.get_outputs()
    assert (inp.name, inp.shape[1], inp.type) == ("obs", 4, "tensor(float)")
    assert isinstance(inp.shape[0], str) and inp.shape[0] == out.shape[0]  # a symbolic (dynamic) batch dimension
    assert (out.name, out.shape[1], out.type) == ("action", 1, "tensor(float)")


def test_the_finish_exports_onnx_from_the_program_in_a_forked_process(run, tmp_path):
    # what the training run's finish does: policy.onnx from policy.pt2's program, in a child process while the
    # parent evaluates the grid (or inline); the same actions as the actor; an export that fails is a RunFault
    # naming the file, and nothing is left behind
    from pathrl.errors import RunFault
    from pathrl.export import OnnxExport, load_onnx, start_export_onnx

    path, cfg, net = run
    program = torch.export.load(path / "policy.pt2")
    obs = random_obs(257, 4, int(cfg.env.max_steps))
    with torch.no_grad():
        want = net(obs).numpy()
    for inline in (False, True):
        job = start_export_onnx(program, tmp_path / f"inline_{inline}" / "policy.onnx", inline=inline)
        assert isinstance(job, OnnxExport) and (job._proc is None) == inline
        out = job.wait()
        onnx_model = load_onnx(out)
        np.testing.assert_allclose(onnx_model.run(["action"], {"obs": obs.numpy()})[0], want, rtol=0, atol=1e-5)
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the export's directory would be")
    job = start_export_onnx(program, blocked / "policy.onnx")
    with pytest.raises(RunFault, match=r"blocked/policy.onnx: cannot write it \("):
        job.wait()
    left = sorted(p.name for p in tmp_path.iterdir())
    assert job._proc is None and left == ["blocked", "inline_False", "inline_True"]
    job = start_export_onnx(program, tmp_path / "cancelled" / "policy.onnx")
    job.cancel()  # a finish that failed: the child is stopped
    assert job._proc is None
    # the command line: a run's policy.onnx later, and a run without its program in one line naming it (exit status 2)
    out = subprocess.run(
        [sys.executable, "-m", "pathrl.export", f"run={path}", f"out={tmp_path / 'cli' / 'policy.onnx'}"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0 and (tmp_path / "cli" / "policy.onnx").is_file(), out.stderr
    (tmp_path / "empty").mkdir()
    out = subprocess.run(
        [sys.executable, "-m", "pathrl.export", f"run={tmp_path / 'empty'}"], capture_output=True, text=True
    )
    assert out.returncode == 2 and out.stderr.strip().splitlines() == [
        f"error: {tmp_path / 'empty' / 'policy.pt2'}: no such program (a run's policy.pt2)"
    ]
    assert list((tmp_path / "empty").iterdir()) == []
    import multiprocessing

    me = multiprocessing.current_process()
    me._config["daemon"] = True  # as inside a multiprocessing.Pool worker, which may not start children
    try:
        job = start_export_onnx(program, tmp_path / "daemon" / "policy.onnx")
        assert job._proc is None and job.wait().is_file()  # exported inline
    finally:
        me._config.pop("daemon")


def test_plan_with_the_onnx_backend(run):
    path, cfg, _ = run
    starts = torch.cat((random_starts(cfg, 20, seed=5), torch.tensor(NEAR_GOAL)))
    a, b = plan(path, starts), plan(path, starts, backend="onnx")
    assert b.backend == "onnx" and a.outcomes == b.outcomes and a.steps.tolist() == b.steps.tolist()
    # the actions agree to ~1e-8 rad (float32 rounding in another order of operations); fed back through up to
    # 120 steps of 10 units at positions ~500 (float32 spacing 6e-5) the paths drift apart by up to ~3e-4
    for pa, pb in zip(a.paths, b.paths):
        np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-3)


def test_planning_loop_with_onnxruntime_and_numpy_only(run, tmp_path):
    """docs/usage.md, "Plan with onnxruntime alone": a fresh process with numpy and onnxruntime, no pathrl, no torch."""
    path, cfg, _ = run
    starts = [[-250.0, -350.0], [400.0, 400.0], [-120.0, -380.0]]
    ref = plan(path, starts, backend="onnx")  # the same network arithmetic: only the loop's own differs
    assert "success" in ref.outcomes and ref.outcomes == plan(path, starts).outcomes
    sc = make_scenario(cfg)
    spec = {
        "onnx": str(path / "policy.onnx"),
        "starts": starts,
        "headings0": ref.headings0.tolist(),
        "step": float(cfg.env.speed) * float(cfg.env.dt),
        "max_steps": int(cfg.env.max_steps),
        "goal": list(sc.goal),
        "goal_radius": sc.goal_radius,
        "zones": [list(z) for z in sc.zones],
        "world": [list(w) for w in sc.world],
    }
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    script = textwrap.dedent("""
        import json, math, sys
        import numpy as np
        import onnxruntime as ort

        spec = json.load(open(sys.argv[1]))
        onnx_model = ort.InferenceSession(spec["onnx"], providers=["CPUExecutionProvider"])
        goal, big_r = np.array(spec["goal"]), spec["goal_radius"]
        (wx0, wx1), (wy0, wy1) = spec["world"]

        def dist(a, b, c):  # distance from the segment a -> b to the point c
            d = b - a
            s = np.clip(np.dot(c - a, d) / np.dot(d, d), 0.0, 1.0)
            return float(np.linalg.norm(a + s * d - c))

        out = []
        for (x, y), phi in zip(spec["starts"], spec["headings0"]):
            x, y, phi = np.float32(x), np.float32(y), np.float32(phi)
            path, outcome = [[float(x), float(y)]], "timeout"
            for t in range(spec["max_steps"]):
                obs = np.array([[x, y, phi, t]], dtype=np.float32)
                phi = phi + onnx_model.run(["action"], {"obs": obs})[0][0, 0]
                phi = np.float32(phi - 2 * np.pi if phi > np.pi else phi + 2 * np.pi if phi <= -np.pi else phi)
                a = np.array([x, y], dtype=np.float64)
                x = np.float32(x + np.float32(np.cos(phi)) * np.float32(spec["step"]))
                y = np.float32(y + np.float32(np.sin(phi)) * np.float32(spec["step"]))
                b = np.array([x, y], dtype=np.float64)
                path.append([float(x), float(y)])
                if any(dist(a, b, np.array([cx, cy])) < r for cx, cy, r in spec["zones"]):
                    outcome = "collision"
                elif dist(a, b, goal) <= big_r:
                    outcome = "success"
                elif not (wx0 <= x <= wx1 and wy0 <= y <= wy1):
                    outcome = "out_of_bounds"
                else:
                    continue
                break
            out.append({"outcome": outcome, "path": path})
        assert "torch" not in sys.modules and "pathrl" not in sys.modules
        print(json.dumps(out))
    """)
    done = subprocess.run(
        [sys.executable, "-I", "-c", script, str(tmp_path / "spec.json")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    for got, name, want in zip(json.loads(done.stdout), ref.outcomes, ref.paths):
        assert got["outcome"] == name
        np.testing.assert_allclose(np.array(got["path"]), want, rtol=0, atol=1e-4)


def test_planner_without_a_run_directory(run):
    """Planner takes any policy callable: a fixed left turn flies a circle of radius step / (2 sin(turn / 2))."""
    _, cfg, _ = run
    sc = make_scenario(cfg)
    turn = math.radians(15.0)
    planner = Planner(sc, lambda obs: torch.full((obs.shape[0], 1), 1.0), max_steps=24, max_turn_deg=15.0)
    result = planner([[400.0, -200.0]], headings0=[0.0], reference=False)
    p = result.paths[0]
    assert result.outcomes == ["timeout"] and result.steps.tolist() == [24]  # 24 x 15 deg: a full circle
    assert np.isnan(result.optimum).all()
    # the polygon of a constant turn has its vertices on a circle (the first one, the start, lies on it too)
    radius = 10.0 / (2 * math.sin(turn / 2))
    center = np.array([400.0, -200.0]) + radius * np.array([-math.sin(turn / 2), math.cos(turn / 2)])
    np.testing.assert_allclose(np.linalg.norm(p - center, axis=1), radius, rtol=0, atol=1e-3)
    np.testing.assert_allclose(p[-1], p[0], rtol=0, atol=1e-3)
    # a heading given outside (-pi, pi] is wrapped into it first: 2 pi flies the same circle
    again = planner([[400.0, -200.0]], headings0=2 * math.pi, reference=False)
    assert again.headings0[0] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(again.paths[0], p, rtol=0, atol=1e-3)
    with pytest.raises(ConfigError, match="^headings0 must be one angle or one per start"):
        planner([[400.0, -200.0], [300.0, -300.0]], headings0=[0.0, 1.0, 2.0])
    with pytest.raises(ConfigError, match="^max_steps must be a positive integer, got 'many'"):
        Planner(sc, planner.policy, max_steps="many")
