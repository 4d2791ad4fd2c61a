"""The Hydra ``Sweeper`` class of pathrl's Optuna sweep (docs/sweeps.md, *Sweeper keys*).

Hydra imports this module in every Hydra app while it scans for plugins, so it stays light:
the sweep (Optuna, SQLAlchemy) is imported in :meth:`PathrlSweeper.setup`, when a sweep starts.
"""

from __future__ import annotations

from typing import Any

from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig

from pathrl.errors import one_line_errors

__all__ = ["PathrlSweeper"]


class PathrlSweeper(Sweeper):
    """hydra-optuna-sweeper's keys and search-space syntax, resumable and distributable.

    Args:
        sampler: the sampler config (``hydra/sweeper/sampler``: tpe, gp, cmaes, random, ...),
            instantiated when the sweep starts, with the seed derived for a resumed study.
        direction: ``maximize`` (``feasible_area``), one objective; ``minimize`` with
            ``objectives: [time_to_coverage]`` (or ``[training_s]``, ``[median_path_ratio]``).
        storage: an SQLAlchemy URL, or null for ``sqlite:///<study dir>/study.db``.
        study_name: or null for ``<scenario>_<reward>[_<experiment>][_<debug>]``.
        n_trials: trials in the study in total, a positive integer (trials interrupted by a
            kill, or stopped by a config error, not counted).
        n_jobs: trials launched per batch; null: the launcher's ``n_jobs`` (joblib), else 1.
        params: the search space, ``key: tag(log, interval(lo, hi))``, and fixed overrides.
        custom_search_space: as in hydra-optuna-sweeper.
        enqueue: trials to run first, once per study (``[{reward.w1: 5000, ...}]``); one
            interrupted before its result is enqueued again.
        heartbeat_interval: seconds between a running trial's heartbeats (null: off).
        grace_period: a running trial without a heartbeat for this long is stale
            (null: twice the interval).
        plots: draw Optuna's plots after each batch.
        directions: two objectives instead of ``direction``: ``[maximize, minimize]``, with
        objectives: what each reports, ``[feasible_area, training_s]`` or
            ``[feasible_area, median_path_ratio]`` (the second read from the trial's run directory).
        pareto_tolerance: best.yaml's rule for two objectives: the largest ``feasible_area`` among
            the Pareto-optimal trials whose second objective is at most this fraction above the
            front's best (docs/sweeps.md, *Two objectives*).
        constraints: ``{objective: upper limit}`` (e.g. ``{median_path_ratio: 1.02}``), read from
            each finished trial's run directory and given to Optuna (``Trial.set_constraint``):
            the samplers that support constraints (TPE, GP, NSGA-II) steer to feasible trials and
            best.yaml is the best feasible one (docs/sweeps.md, *Constraints*).

    A :class:`pathrl.errors.ConfigError` (a bad sweeper key, search range or storage, or a
    trial's config error that every trial would share) ends the sweep as one line on stderr,
    ``error: ...``, exit status 2; ``PATHRL_TRACEBACK=1`` shows the traceback instead.
    """

    def __init__(
        self,
        sampler: Any,
        direction: Any = "maximize",
        storage: str | None = None,
        study_name: str | None = None,
        n_trials: Any = 30,
        n_jobs: Any = None,
        params: DictConfig | None = None,
        custom_search_space: str | None = None,
        enqueue: Any = None,
        heartbeat_interval: Any = 60,
        grace_period: Any = None,
        plots: bool = True,
        directions: Any = None,
        objectives: Any = None,
        pareto_tolerance: Any = 0.1,
        constraints: Any = None,
    ) -> None:
        # only stored: Hydra wraps what __init__ raises; setup() validates (a ConfigError stays one)
        self.kwargs = dict(
            sampler=sampler,
            direction=direction,
            storage=storage,
            study_name=study_name,
            n_trials=n_trials,
            n_jobs=n_jobs,
            params=params,
            custom_search_space=custom_search_space,
            enqueue=enqueue,
            heartbeat_interval=heartbeat_interval,
            grace_period=grace_period,
            plots=plots,
            directions=directions,
            objectives=objectives,
            pareto_tolerance=pareto_tolerance,
            constraints=constraints,
        )
        self.impl: Any = None

    @one_line_errors
    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        from pathrl.sweep._impl import SweeperImpl

        self.impl = SweeperImpl(**self.kwargs)
        self.impl.setup(hydra_context=hydra_context, task_function=task_function, config=config)

    @one_line_errors
    def sweep(self, arguments: list[str]) -> Any:
        assert self.impl is not None, "setup() first"
        return self.impl.sweep(arguments)
