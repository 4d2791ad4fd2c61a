"""Compare a trained policy (DDPG or TD3) with the reference solutions (SPEC section 8): ``python -m pathrl.compare``.

The arguments, the starts, the methods and the outputs: :mod:`pathrl.compare.run`.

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
    fly_refined,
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
    "fly_refined",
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
