"""How fast a trained policy plans: one decision, one whole path, and batched planning against the prebuilt
pseudo-spectral solve, all in one process (issue 14, part 4).

    .venv/bin/python benchmarks/plan_speed.py [run=<run dir>] [batch=8192] [paths=20] [solves=10] [repeats=5] [rounds=3]

Without ``run=`` a smoke run is trained first (``debug=smoke``, seconds) in a temporary directory; the
published figures use a default run (``python -m pathrl.train seed=600``). The run is only read.

* **one decision** (a ``[1, 4]`` observation, µs a call, median over ``repeats`` rounds of 2,000 calls and the
  best round, one thread): the eager actor (the checkpoint's best ``PolicyNet``), ``policy.pt2``, ``policy.onnx`` with
  ``InferenceSession.run``, the same model with an I/O binding made once (``run_with_iobinding``), and
  ``backend=numpy``'s :meth:`pathrl.scalar.NumpyPolicy.decide` (the features in ``math`` scalars, the layers
  as float32 ``numpy.dot`` into buffers) and ``backend=c``'s :meth:`pathrl.native.NativePolicy.decide` (the
  same in C, through ctypes); every variant's action is checked against the actor's to 1e-5;
* **one whole path** (ms a path, median over ``paths`` random starts and (400, 400), planned one at a time,
  one thread; the median of ``repeats`` rounds and the best): :class:`pathrl.plan.Planner`'s rollout with
  ``policy.pt2``, with ``policy.onnx`` (torch tensors, batched), with ``backend=numpy`` (the path flown
  alone in Python scalars, the initial heading included) and ``backend=c`` (the flight in C, the initial
  heading in Python), and a plain Python loop (``math``; the env's step and outcome rules) deciding with the
  bound onnxruntime model (docs/usage.md, "Plan with onnxruntime alone"); the five must give the same
  outcome and steps (printed);
* **batched** (``batch`` random starts in one :meth:`~pathrl.plan.Planner.rollout`, µs a path, one and two
  threads, ``policy.pt2`` and ``policy.onnx``; ``backend=c``: each start flown alone in C, the whole batch in one
  ``rollout``, and the batch in halves on two threads, two planners, the GIL released in C) against **pseudo-spectral**
  (:class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner`, its NLP built once as ``pathrl.compare``
  builds it; ms a solve, median over ``solves`` random starts): in ``rounds`` rounds, each a rollout of every
  variant then the solves, the ratio taken within the round (the machine's load falls on both sides alike).

Prints the tables and the ratios issue 14 sets targets on. Starts: ``pathrl.compare``'s random starts
(uniform outside the zones, seeded).
"""

from __future__ import annotations

import importlib.metadata
import math
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from pathrl.cli import Arg, parse
from pathrl.outcomes import Outcome
from pathrl.plan import Planner
from pathrl.run_dir import RunDir

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_timing import best_actor, smoke_run, with_onnx  # noqa: E402


def per_call(fn, calls: int, repeats: int) -> tuple[float, float]:
    """Seconds a call of ``fn`` over ``repeats`` rounds of ``calls`` calls (after a warm-up round): the median round
    and the best (this machine's per-call times swing 1.5-2 x from one second to the next)."""
    for _ in range(min(calls, 200)):
        fn()
    rounds = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        rounds.append((time.perf_counter() - t) / calls)
    return statistics.median(rounds), min(rounds)


def median_time(fn, items, rounds: int = 1) -> tuple[float, list, float]:
    """Median seconds of ``fn(item)`` over ``items`` (one warm-up call first), and the results of the first round;
    with ``rounds`` > 1 the median and, last, the best of the rounds' medians."""
    fn(items[0])
    medians, out = [], []
    for r in range(rounds):
        secs = []
        for item in items:
            t = time.perf_counter()
            res = fn(item)
            secs.append(time.perf_counter() - t)
            if r == 0:
                out.append(res)
        medians.append(statistics.median(secs))
    return statistics.median(medians), out, min(medians)


class BoundModel:
    """``policy.onnx`` in onnxruntime with an I/O binding made once: a ``[1, 4]`` input and a ``[1, 1]`` output."""

    def __init__(self, onnx_model) -> None:
        import onnxruntime as ort

        from pathrl.export import INPUT_NAME, OUTPUT_NAME

        self.model = onnx_model
        self.x = np.zeros((1, 4), np.float32)
        self.y = np.zeros((1, 1), np.float32)
        self.binding = onnx_model.io_binding()
        self.x_value = ort.OrtValue.ortvalue_from_numpy(self.x)
        self.y_value = ort.OrtValue.ortvalue_from_numpy(self.y)
        self.binding.bind_ortvalue_input(INPUT_NAME, self.x_value)
        self.binding.bind_ortvalue_output(OUTPUT_NAME, self.y_value)

    def __call__(self, obs: np.ndarray) -> float:
        self.x_value.update_inplace(obs)
        self.model.run_with_iobinding(self.binding)
        return float(self.y_value.numpy()[0, 0])


def segment_distance(x0: float, y0: float, x1: float, y1: float, cx: float, cy: float) -> float:
    """Distance from the segment ``(x0, y0) -> (x1, y1)`` to the point ``(cx, cy)``."""
    dx, dy = x1 - x0, y1 - y0
    dd = dx * dx + dy * dy
    s = min(max(((cx - x0) * dx + (cy - y0) * dy) / dd, 0.0), 1.0) if dd > 0 else 0.0
    return math.hypot(x0 + s * dx - cx, y0 + s * dy - cy)


def python_path(policy, planner: Planner, start, max_steps: int) -> tuple[int, int]:
    """One path in plain Python (``math``), ``policy`` (a ``[1, 4]`` float32 array -> a float, rad) deciding
    each step: ``(outcome code, steps)``.

    The env's step and outcome rules (SPEC sections 1, 3) written again in float64 scalars, as docs/usage.md's
    "Plan with onnxruntime alone" does; the planner gives only the world, the initial heading and the step.
    The caller compares its outcomes and steps with the planner's."""
    sc = planner.scenario
    x, y = float(start[0]), float(start[1])
    phi = float(planner.initial_headings(torch.tensor([start], dtype=torch.float32))[0])
    step, turn = planner.step_length, planner.max_turn
    (gx, gy), r_goal = (float(v) for v in sc.goal_tensor), float(sc.goal_radius)
    zones = [(float(cx), float(cy), float(r)) for (cx, cy), r in zip(sc.centers.tolist(), sc.radii.tolist())]
    (wx0, wx1), (wy0, wy1) = sc.world
    obs = np.zeros((1, 4), np.float32)
    for t in range(max_steps):
        obs[0] = (x, y, phi, t)
        a = min(max(policy(obs), -turn), turn)
        phi += a
        if phi > math.pi:
            phi -= 2 * math.pi
        elif phi <= -math.pi:
            phi += 2 * math.pi
        x1, y1 = x + step * math.cos(phi), y + step * math.sin(phi)
        # collision beats success beats leaving the world (the env's precedence)
        if any(segment_distance(x, y, x1, y1, cx, cy) < r for cx, cy, r in zones):
            return Outcome.COLLISION, t + 1
        if segment_distance(x, y, x1, y1, gx, gy) <= r_goal:
            return Outcome.SUCCESS, t + 1
        if not (wx0 <= x1 <= wx1 and wy0 <= y1 <= wy1):
            return Outcome.OUT_OF_BOUNDS, t + 1
        x, y = x1, y1
    return Outcome.TIMEOUT, max_steps


def _two_threads(planners, first: torch.Tensor, second: torch.Tensor):
    """``planners[0].rollout(first)`` and ``planners[1].rollout(second)`` in two threads, joined as one batch's
    ``(codes, steps, headings0, paths, decisions)``."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(lambda job: job[0].rollout(job[1]), ((planners[0], first), (planners[1], second)))
    t = max(a[3].shape[0], b[3].shape[0])
    pad = [torch.cat((p, p[-1:].expand(t - p.shape[0], -1, -1))) for p in (a[3], b[3])]
    return torch.cat((a[0], b[0])), torch.cat((a[1], b[1])), torch.cat((a[2], b[2])), torch.cat(pad, 1), a[4] + b[4]


def main(argv=None) -> None:
    args, _ = parse(
        sys.argv[1:] if argv is None else argv,
        [
            Arg("run", str, None, "a finished run (default: train a smoke run)"),
            Arg("batch", int, 8192, "starts in the batched rollout"),
            Arg("paths", int, 20, "starts planned one at a time"),
            Arg("solves", int, 10, "pseudo-spectral solves"),
            Arg("repeats", int, 5, "rounds of the decision timings (median)"),
            Arg("rounds", int, 3, "rounds of the batched rollouts and the solves (median)"),
            Arg("seed", int, 0, "seed of the starts"),
        ],
        tool="plan_speed",
    )
    from pathrl.agents import features_of
    from pathrl.build import make_scenario
    from pathrl.compare.methods import make_planner
    from pathrl.compare.starts import random_starts
    from pathrl.export import load_onnx

    torch.set_num_threads(1)
    tmp = Path(tempfile.mkdtemp(prefix="plan_speed_"))
    try:
        run = Path(args["run"]) if args["run"] else smoke_run(tmp / "smoke")
        rd = RunDir(run)
        cfg = rd.load_config()
        sc = make_scenario(cfg)
        onnx_run = with_onnx(run, tmp / "onnx")  # policy.onnx of the checkpoint's best actor (the run is only read)
        if onnx_run is None:
            raise SystemExit("error: plan_speed needs the onnx extra (pip install -e '.[onnx]')")
        onnx_model = load_onnx(onnx_run / "policy.onnx", threads=1)
        bound = BoundModel(onnx_model)
        actor = best_actor(run)
        pt2 = rd.load_policy()
        torch_planner = Planner.from_run(rd)
        onnx_planner = Planner.from_run(onnx_run, backend="onnx", threads=1)
        numpy_planner = Planner.from_run(rd, backend="numpy")
        numpy_policy = numpy_planner.policy
        c_planner = Planner.from_run(rd, backend="c")  # compiles pathrl/native/plan.c on first use (cached)
        c_policy = c_planner.policy
        print(
            f"python {platform.python_version()}, torch {torch.__version__}, "
            f"onnxruntime {importlib.metadata.version('onnxruntime')}, {platform.machine()}; run {run} "
            f"(hidden {list(cfg.agent.hidden)}, features {features_of(cfg.agent)}, max_steps {cfg.env.max_steps})"
        )

        # ---- one decision
        obs = np.array([[400.0, 400.0, -2.6, 0.0]], np.float32)
        obs_t = torch.from_numpy(obs)
        from pathrl.export import INPUT_NAME, OUTPUT_NAME

        with torch.no_grad():
            reference = float(actor(obs_t)[0, 0])
            checks = {
                "eager actor": lambda: float(actor(obs_t)[0, 0]),
                "policy.pt2": lambda: float(pt2(obs_t)[0, 0]),
                "onnxruntime run": lambda: float(onnx_model.run([OUTPUT_NAME], {INPUT_NAME: obs})[0][0, 0]),
                "onnxruntime, bound I/O": lambda: bound(obs),
                "NumpyPolicy.decide (numpy)": lambda: numpy_policy.decide(400.0, 400.0, -2.6, 0.0),
                "NativePolicy.decide (c)": lambda: c_policy.decide(400.0, 400.0, -2.6, 0.0),
            }
            decision, best_d = {}, {}
            for name, fn in checks.items():
                assert abs(fn() - reference) <= 1e-5, name  # every path computes the same action
                decision[name], best_d[name] = per_call(fn, 2000, args["repeats"])
        print(f"\none decision ([1, 4] observation, one thread; median of {args['repeats']} rounds, the best round)")
        for name, s in decision.items():
            print(f"  {name:<26} {s * 1e6:9.1f} us ({best_d[name] * 1e6:.1f})")

        # ---- one whole path, one at a time
        starts = random_starts(sc, args["paths"], seed=args["seed"])
        max_steps = int(cfg.env.max_steps)
        reps = args["repeats"]
        s_torch, r_torch, b_torch = median_time(lambda s: torch_planner.rollout(s.reshape(1, 2)), list(starts), reps)
        s_onnx, r_onnx, b_onnx = median_time(lambda s: onnx_planner.rollout(s.reshape(1, 2)), list(starts), reps)
        s_py, r_py, b_py = median_time(
            lambda s: python_path(bound, torch_planner, s.tolist(), max_steps), list(starts), reps
        )
        s_np, r_np, b_np = median_time(lambda s: numpy_planner.rollout(s.reshape(1, 2)), list(starts), reps)
        s_c, r_c, b_c = median_time(lambda s: c_planner.rollout(s.reshape(1, 2)), list(starts), reps)
        same = sum(
            (int(c), int(k)) == (int(c2), int(k2)) == (int(c3), int(k3)) == (int(c4), int(k4)) == (int(c5), int(k5))
            for (c, k, *_), (c2, k2, *_), (c3, k3), (c4, k4, *_), (c5, k5, *_) in zip(r_torch, r_onnx, r_py, r_np, r_c)
        )
        steps = [int(r[1]) for r in r_torch]
        one = {
            "Planner, policy.pt2": s_torch,
            "Planner, policy.onnx": s_onnx,
            "Python loop, bound onnxruntime": s_py,
            "Planner, backend=numpy (scalars)": s_np,
            "Planner, backend=c": s_c,
        }
        best_p = dict(zip(one, (b_torch, b_onnx, b_py, b_np, b_c)))
        print(
            f"\none whole path (median over {len(starts)} starts, {statistics.median(steps):.0f} steps median; "
            f"median of {reps} rounds, the best round; the five loops give the same outcome and steps on {same} "
            f"of {len(starts)})"
        )
        for name, s in one.items():
            print(f"  {name:<42} {s * 1e3:8.2f} ms a path ({best_p[name] * 1e3:.2f})")

        # ---- batched, against the pseudo-spectral solve: in rounds (a rollout of each variant, then the solves),
        # the ratio taken within each round, so that the machine's load falls on both sides of it alike
        many = random_starts(sc, args["batch"], seed=args["seed"] + 1, extra=())
        t = time.perf_counter()
        ps = make_planner(cfg, sc)
        build = time.perf_counter() - t
        solve_starts = [s.tolist() for s in random_starts(sc, args["solves"], seed=args["seed"] + 2, extra=())]
        ps.solve(solve_starts[0])
        variants = {}
        for threads in (1, 2):
            variants[f"Planner, policy.pt2, {threads} thread{'s' if threads > 1 else ''}"] = (
                torch_planner.rollout,
                threads,
            )
            onnx_t = Planner.from_run(onnx_run, backend="onnx", threads=threads)
            variants[f"Planner, policy.onnx, {threads} thread{'s' if threads > 1 else ''}"] = (onnx_t.rollout, threads)
        # backend=c: every start flown alone in C (pathrl.plan backend=c with the whole batch), and the batch split
        # between two planners in two threads (ctypes releases the GIL during each path's flight in C)
        variants["Planner, backend=c, 1 thread"] = (c_planner.rollout, 1)
        c_planners = (c_planner, Planner.from_run(rd, backend="c"))
        half = many.shape[0] // 2
        variants["Planner, backend=c, 2 threads (the batch in halves)"] = (
            lambda starts: _two_threads(c_planners, starts[:half], starts[half:]),
            2,
        )
        per_path = {name: [] for name in variants}
        ratios = {name: [] for name in variants}
        solve_s = []
        reference = torch_planner.rollout(many)[:2]
        for name, (rollout, _) in variants.items():  # every variant flies the same outcomes and steps
            got = rollout(many)[:2]
            same = int(((got[0] == reference[0]) & (got[1] == reference[1])).sum())
            print(f"  {name}: the outcome and steps of policy.pt2's batched rollout on {same} of {many.shape[0]}")
        for _ in range(args["rounds"]):
            round_s = {}
            for name, (rollout, threads) in variants.items():
                torch.set_num_threads(threads)
                t = time.perf_counter()
                codes, steps_b, _, _, decisions = rollout(many)
                round_s[name] = (time.perf_counter() - t) / many.shape[0]
            torch.set_num_threads(1)
            s_ps = median_time(ps.solve, solve_starts)[0]
            solve_s.append(s_ps)
            for name, v in round_s.items():
                per_path[name].append(v)
                ratios[name].append(s_ps / v)
        success = float((codes == Outcome.SUCCESS).double().mean())
        print(
            f"\nbatched: {many.shape[0]} starts in one rollout ({decisions} decisions, the mean path "
            f"{float(steps_b.double().mean()):.0f} steps, {100 * success:.2f} % success); medians of "
            f"{args['rounds']} rounds"
        )
        for name in variants:
            v = per_path[name]
            print(f"  {name:<32} {statistics.median(v) * 1e6:8.1f} us a path ({min(v) * 1e6:.0f}-{max(v) * 1e6:.0f})")
        print(
            f"\npseudo-spectral: built once in {build:.2f} s; {statistics.median(solve_s) * 1e3:.2f} ms a solve "
            f"(median of {len(solve_starts)} starts a round; rounds {min(solve_s) * 1e3:.1f}-{max(solve_s) * 1e3:.1f})"
        )

        # every variant is shipped: pathrl's code and docs/usage.md's recipe (the Python loop on onnxruntime)
        fastest_decision = min(decision, key=decision.get)
        fastest_path = min(one, key=one.get)
        ort_d = min(v for k, v in decision.items() if "onnxruntime" in k)
        print("\nagainst issue 14's targets")
        print(
            f"  one decision <= 20 us: {decision[fastest_decision] * 1e6:.1f} us ({fastest_decision}; best round "
            f"{best_d[fastest_decision] * 1e6:.1f}): {'met' if decision[fastest_decision] <= 20e-6 else 'MISSED'} "
            f"(onnxruntime {ort_d * 1e6:.1f} us)"
        )
        print(
            f"  one whole path <= 2 ms, one thread: {one[fastest_path] * 1e3:.2f} ms ({fastest_path}; best round "
            f"{best_p[fastest_path] * 1e3:.2f}): {'met' if one[fastest_path] <= 2e-3 else 'MISSED'} "
            f"(onnxruntime's loop {s_py * 1e3:.2f} ms)"
        )
        for name, r in ratios.items():
            m = statistics.median(r)
            print(
                f"  batched ({many.shape[0]} starts; {name}) >= 300 x cheaper a path than a solve: "
                f"{m:.0f} x (rounds {min(r):.0f}-{max(r):.0f}): {'met' if m >= 300 else 'MISSED'}"
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
