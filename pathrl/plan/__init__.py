"""Plan paths from given starts with a saved run's policy, without a TorchRL env (``python -m pathrl.plan``).

The dynamics and the outcome rules are the env's own (:mod:`pathrl.dynamics`, SPEC sections 1 and 3): all
starts in one batch of ``[N]`` float32 tensors and a loop over time steps only, ending when every path has
ended, so the paths and outcomes are those of :func:`pathrl.feasible_set.fly` through
:class:`~pathrl.env.PathPlanningEnv` (each step evaluates the policy on the paths still running only: a
batch of another size can round the policy's output differently in the last bit)::

    phi_{t+1} = wrap(phi_t + A_t),  A_t = clamp(policy(x_t, y_t, phi_t, t), +/- max_turn)
    P_{t+1}   = P_t + speed * dt * [cos phi_{t+1}, sin phi_{t+1}]

``backend=numpy`` flies each start alone with the same rules in float64 scalars (:func:`pathrl.scalar.fly_one`,
the actor as :class:`pathrl.scalar.NumpyPolicy`): no torch call per step, so one path costs a few milliseconds
instead of a hundred; its paths agree with the batched loop's to rounding (tests/test_scalar.py).
``backend=c`` flies them with the same rules in C (:class:`pathrl.native.NativePolicy`, tests/test_native.py):
a fraction of a millisecond a path. Both ports are checked against :mod:`pathrl.dynamics`
(tests/test_dynamics.py).

The initial heading is the env's (:func:`pathrl.dynamics.initial_headings`). Flown lengths end where the
last segment enters the goal disc, and the ratio divides them by the exact shortest length to that disc
(:mod:`pathrl.metrics`, :class:`~pathrl.baselines.tangent_graph.TangentGraph`, SPEC section 8).

``refine="ocp"`` (:mod:`pathrl.plan.refine`, :meth:`Planner.refine`) flies the policy, then solves the
minimum-time problem (:class:`~pathrl.baselines.pseudo_spectral.PseudoSpectralPlanner`) with the initial heading
fixed, seeded with the flown path; where the solve fails the policy's path is returned and the failure said.

Modules: :mod:`~pathrl.plan.result` (:class:`Plan`), :mod:`~pathrl.plan.planner` (:class:`Planner`,
:func:`plan`), :mod:`~pathrl.plan.refine` (:class:`Refined`), :mod:`~pathrl.plan.backends` (where each backend's
policy comes from), :mod:`~pathrl.plan.cli` (the command line). The figure is :func:`pathrl.plots.plot_plan`.

Examples:
    >>> p = plan("logs/runs/<run>", [[400, 400], [-300, 100]])            # doctest: +SKIP
    >>> p.outcomes, p.steps, p.ratio                                        # doctest: +SKIP
    >>> r = plan("logs/runs/<run>", [400, 400], headings0=0.5, refine="ocp")  # doctest: +SKIP
    >>> r.lengths, r.bounds, r.status, r.seconds                            # doctest: +SKIP
"""

from pathrl.metrics import lengths_to_goal_disc, optimum_lengths, path_ratios  # the planner's path metrics
from pathrl.plan.backends import BACKENDS, onnx_policy
from pathrl.plan.cli import main
from pathrl.plan.planner import Planner, plan
from pathrl.plan.refine import Refined, refine_plan
from pathrl.plan.result import Plan

__all__ = [
    "Plan",
    "Planner",
    "plan",
    "Refined",
    "refine_plan",
    "lengths_to_goal_disc",
    "optimum_lengths",
    "path_ratios",
    "onnx_policy",
    "main",
    "BACKENDS",
]
