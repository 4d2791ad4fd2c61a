"""Compare a trained policy (DDPG or TD3: "policy" in the outputs) with the reference solutions (SPEC section 8).

    python -m pathrl.compare run=logs/exp/pen_s0
    python -m pathrl.compare run=logs/exp/pen_s0 starts=50 seed=1 out=logs/compare/pen_s0
    python -m pathrl.compare runs=logs/exp/pen_s0,logs/exp/pen_s1     # several seeds: mean +/- std
    python -m pathrl.compare run=logs/exp/pen_s0 env.max_steps=400    # a config override of the run

Arguments (``key=value``, :mod:`pathrl.cli`): ``run`` or ``runs``, ``starts`` (200), ``seed`` (0),
``out``, ``decisions`` (20: states re-planned from for the time per decision). Every other
``a.b=value`` (or ``group=name``) overrides the run's config, as in ``pathrl.evaluate``.

Starts: ``starts`` uniform in ``scenario.start_region`` outside every zone, drawn with
``torch.Generator().manual_seed(seed)`` (:func:`random_starts`), plus (400, 400). Each
method (:data:`METHODS`) flies from every start and gives one :class:`MethodResult`:

* **the policy** (DDPG or TD3; ``ddpg_single``, ``ddpg_batched``): the run's ``policy.pt2`` (deterministic,
  nothing is retrained) in the run's evaluation env (its initial heading: smart or not).
  Timed twice: one path at a time (a loop of single-agent steps, the policy on ``[1, 4]``)
  and all starts in one batched rollout (:func:`pathrl.feasible_set.fly`).
* **pseudo-spectral** (``pseudo_spectral``, ``pseudo_spectral_heading``;
  :class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner`): minimum time with the
  turn bound; once with the initial heading free, once fixed at the heading the DDPG agent
  starts with.
* **tangent graph** (``tangent_graph``; :class:`~pathrl.baselines.tangent_graph.TangentGraph`):
  the exact shortest path (no turn bound), the lower bound of every length.

Path length ratios: DDPG succeeds as soon as a step comes within ``goal_radius``
of the goal, so its length (the flown segments, the last one cut where it enters
the goal disc) is divided by the exact optimum *to the goal disc*
(``ShortestPath.length_to_goal_disc``); the pseudo-spectral path ends at the goal
point, so its length is divided by the optimum *to the point* (``ShortestPath.length``).

Time per decision: one policy forward on one observation (median over many) against
one pseudo-spectral re-plan from a current state (position and heading a quarter of
the way along DDPG's successful paths, the heading fixed).

Writes ``compare.md`` (the tables), ``compare.csv`` (one row per method),
``compare_starts.csv`` (one row per start) and ``compare_paths.png`` (the paths of
every method from several starts) into ``out`` (default ``<run>/compare/``). With
``runs=a,b,...`` each run gets its own subfolder of ``out`` (default
``<common parent>/compare/``) and ``compare.md`` / ``compare.csv`` there hold the
mean +/- std over the runs.

Modules: :mod:`~pathrl.compare.starts` (the starts), :mod:`~pathrl.compare.methods` (flying and
solving), :mod:`~pathrl.compare.results` (:class:`MethodResult`, :class:`Comparison`),
:mod:`~pathrl.compare.report` (tables, CSV, figure), :mod:`~pathrl.compare.run` (the comparison, the CLI).
"""

from pathrl.compare.methods import (
    decision_times,
    flown_lengths,
    fly_ddpg,
    fly_pseudo_spectral,
    fly_references,
    fly_tangent_graph,
    make_planner,
    replan_states,
)
from pathrl.compare.report import (
    SEED_METRICS,
    example_starts,
    markdown_table,
    plot_compare_paths,
    write_outputs,
    write_seed_table,
    write_starts_csv,
)
from pathrl.compare.results import METHODS, OPTIMA, Comparison, Method, MethodResult
from pathrl.compare.run import compare_run, compare_runs, default_out, main
from pathrl.compare.starts import EXTRA_STARTS, random_starts

__all__ = [
    "EXTRA_STARTS",
    "METHODS",
    "OPTIMA",
    "SEED_METRICS",
    "Comparison",
    "Method",
    "MethodResult",
    "compare_run",
    "compare_runs",
    "decision_times",
    "default_out",
    "example_starts",
    "flown_lengths",
    "fly_ddpg",
    "fly_pseudo_spectral",
    "fly_references",
    "fly_tangent_graph",
    "main",
    "make_planner",
    "markdown_table",
    "plot_compare_paths",
    "random_starts",
    "replan_states",
    "write_outputs",
    "write_seed_table",
    "write_starts_csv",
]
