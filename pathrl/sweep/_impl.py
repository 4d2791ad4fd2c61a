"""The sweep loop of pathrl's sweeper (the Hydra plugin ``hydra_plugins.pathrl_sweeper``,
docs/sweeps.md), imported when a sweep starts.

It reuses hydra-optuna-sweeper's parsing of the search space (``OptunaSweeperImpl``) and
replaces its loop: ask a batch, launch it, tell the results, write the study's outputs,
until the study holds ``n_trials`` trials. What it checks before any work (docs/sweeps.md,
*Validation*): the sweeper's keys, the search ranges, the storage; a trial's config error
that names no searched parameter stops the sweep (every trial would fail the same way).
With two objectives (``hydra.sweeper.directions`` and ``objectives``, docs/sweeps.md *Two
objectives*), the second is read from the trial's run directory once the task has returned
(:mod:`pathrl.sweep.objectives`) and the study is told both values. The default objective,
``area_frames_path``, is read the same way: its criteria (area, frames, median path ratio) are
stored with the trial (user attribute ``criteria``) and logged, and the study is told the one number.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import re
import traceback
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import optuna
from hydra.core.utils import JobReturn, JobStatus
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState

from hydra_plugins.hydra_optuna_sweeper._impl import OptunaSweeperImpl, create_params_from_overrides
from pathrl.errors import ConfigError
from pathrl.sweep import HOST, process_start, storage_for, studies, study_dir_for, study_name_for
from pathrl.sweep import objectives as obj
from pathrl.sweep.outputs import write_outputs
from pathrl.sweep.storage import check_storage, check_storage_key

log = logging.getLogger("pathrl.sweep")

# what hydra-optuna-sweeper lets a sampler config instantiate
SAMPLER_WHITELIST = ("hydra_plugins.hydra_optuna_sweeper.*", "optuna.samplers.*")


def _positive_int(key: str, value: Any, null: bool = False) -> int | None:
    """``value`` as an int when it is a positive integer (or null, with ``null``), else :class:`ConfigError`."""
    if value is None and null:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{key} must be a positive integer{' or null' if null else ''}, got {value!r}")
    return int(value)


class SweeperImpl(OptunaSweeperImpl):
    """See :class:`hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper` for the arguments."""

    def __init__(
        self,
        sampler: Any,
        direction: Any,
        storage: str | None,
        study_name: str | None,
        n_trials: int,
        n_jobs: int | None,
        params: DictConfig | None,
        custom_search_space: str | None,
        enqueue: Any,
        heartbeat_interval: int | None,
        grace_period: int | None,
        plots: bool,
        directions: Any = None,
        objectives: Any = None,
        pareto_tolerance: Any = obj.DEFAULT_TOLERANCE,
        constraints: Any = None,
    ) -> None:
        n_trials = _positive_int("hydra.sweeper.n_trials", n_trials)
        n_jobs = _positive_int("hydra.sweeper.n_jobs", n_jobs, null=True)
        heartbeat_interval = _positive_int("hydra.sweeper.heartbeat_interval", heartbeat_interval, null=True)
        grace_period = _positive_int("hydra.sweeper.grace_period", grace_period, null=True)
        super().__init__(
            sampler=None,
            direction=direction,
            storage=storage,
            study_name=study_name,
            n_trials=n_trials,
            n_jobs=1,
            max_failure_rate=1.0,
            custom_search_space=custom_search_space,
            params=params,
        )
        self.sampler_cfg = sampler
        self.n_jobs_cfg = n_jobs
        self.enqueue = (
            []
            if enqueue is None
            else OmegaConf.to_container(enqueue, resolve=True)
            if OmegaConf.is_config(enqueue)
            else list(enqueue)
        )
        self.heartbeat_interval = heartbeat_interval
        self.grace_period = grace_period
        self.plots = bool(plots)
        # checked in init_paths, which knows the command line (direction and directions both given)
        self.objectives_cfg = (direction, directions, objectives, pareto_tolerance)
        self.directions: list[str] = []
        self.objectives: list[str] = []
        self.tolerance = obj.DEFAULT_TOLERANCE
        self.constraints_cfg = constraints
        self.constraints: dict[str, float] = {}

    @classmethod
    def from_config(cls, config: DictConfig) -> SweeperImpl:
        """The sweeper of a composed config (``python -m pathrl.sweep``), without a launcher."""
        check_storage_key(config.hydra.sweeper)  # before its values are resolved below
        kw = {k: v for k, v in config.hydra.sweeper.items() if k not in ("_target_", "defaults")}
        impl = cls(**kw)
        impl.config = config
        impl.init_paths(config)
        return impl

    def setup(self, *, hydra_context, task_function, config: DictConfig) -> None:
        super().setup(hydra_context=hydra_context, task_function=task_function, config=config)
        self.init_paths(config)

    def init_paths(self, config: DictConfig) -> None:
        """The objectives (checked), the study's name, directory and storage of ``config``."""
        check_storage_key(config.hydra.sweeper)  # no password in the URL Hydra saves: before any file is written
        given = {
            o.lstrip("+").split("=", 1)[0]
            for o in (config.hydra.get("overrides", {}).get("hydra") or [])
            if not o.startswith("~")
        }
        direction, directions, names, tolerance = (
            OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v for v in self.objectives_cfg
        )
        self.directions, self.objectives, self.tolerance = obj.resolve(direction, directions, names, tolerance, given)
        c = self.constraints_cfg
        c = OmegaConf.to_container(c, resolve=True) if OmegaConf.is_config(c) else c
        self.constraints = obj.resolve_constraints(c)
        for key, read in (("objectives", self.objectives), ("constraints", list(self.constraints))):
            timed = [n for n in read if n in ("training_s", "training_frames", "time_to_coverage", obj.RANK)]
            if timed and not config.get("logging", {}).get("csv", True):
                raise ConfigError(
                    f"hydra.sweeper.{key}: {timed[0]} is read from metrics/scalars/time/elapsed_s.csv, "
                    "which logging.csv=false does not write"
                )
        self.study_name = study_name_for(config)
        self.study_dir = study_dir_for(config)
        self.storage = storage_for(config)

    # ------------------------------------------------------------------ helpers
    def _batch_size(self) -> int:
        """``n_jobs``, or the launcher's ``n_jobs`` (joblib: -1 is every CPU), or 1."""
        if self.n_jobs_cfg is not None:
            return int(self.n_jobs_cfg)
        n = self.config.hydra.launcher.get("n_jobs") if "launcher" in self.config.hydra else None
        if n is None:
            return 1
        n = int(n)
        cpus = os.cpu_count() or 1
        return max(1, n if n > 0 else cpus + 1 + n)

    def _make_sampler(self, n_stored: int):
        seed = self.sampler_cfg.get("seed") if self.sampler_cfg is not None else None
        derived = studies.derive_seed(seed, n_stored, distributed=not self.storage.startswith("sqlite"))
        sampler = (
            instantiate(self.sampler_cfg, seed=derived, _execution_whitelist_=SAMPLER_WHITELIST)
            if self.sampler_cfg is not None
            else optuna.samplers.TPESampler(seed=derived)
        )
        if isinstance(sampler, functools.partial):
            raise ConfigError("hydra/sweeper/sampler=grid is not supported by pathrl's sweeper (continuous weights)")
        if len(self.directions) > 1 and isinstance(sampler, optuna.samplers.CmaEsSampler):
            raise ConfigError(
                "hydra/sweeper/sampler=cmaes is single-objective: with hydra.sweeper.directions use tpe, gp or random"
            )
        return sampler, seed, derived

    def _enqueue(self, study: optuna.Study, space: dict) -> None:
        for i, entry in enumerate(self.enqueue):
            if not isinstance(entry, dict):
                raise ConfigError(f"hydra.sweeper.enqueue[{i}] must be a mapping key: value, got {entry!r}")
            params = {}
            for key, value in entry.items():
                if key not in space:
                    raise ConfigError(
                        f"hydra.sweeper.enqueue[{i}].{key} is not in the search space "
                        f"(hydra.sweeper.params: {', '.join(space)})"
                    )
                number = isinstance(value, (int, float)) and not isinstance(value, bool)
                # a float range's value as a float; a choice's (or an int range's) as given: 256 stays an int
                params[key] = float(value) if number and isinstance(space[key], FloatDistribution) else value
            if not self._enqueued_before(study, params):
                study.enqueue_trial(params)

    @staticmethod
    def _enqueued_before(study: optuna.Study, params: dict) -> bool:
        """Whether the study holds a trial of ``params`` that is waiting, running or counted.

        An enqueued trial that was interrupted (or stopped by a config error) before its
        result does not count: it is enqueued again (``studies.requeue`` does so when it
        closes one; this covers studies of earlier versions).
        """

        def same(a: Any, b: Any) -> bool:
            if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
                return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0) or a == b
            return a == b

        for t in study.get_trials(deepcopy=False):
            p = t.system_attrs.get("fixed_params", t.params)
            if (
                p.keys() == params.keys()
                and all(same(p[k], v) for k, v in params.items())
                and (t.state in (TrialState.WAITING, TrialState.RUNNING) or studies.is_counted(t))
            ):
                return True
        return False

    def _trial_subdir(self, number: int) -> str:
        return f"{self.study_name}/trials/{number}"

    def _claim(self, trial: optuna.Trial) -> None:
        """Mark a trial as this process's: what tells a stale trial from a running one.

        ``worker_host`` is written last: another worker reads a trial as claimed only once it is there.
        """
        trial.set_user_attr("worker_pid", os.getpid())
        trial.set_user_attr("worker_start", process_start(os.getpid()))
        trial.set_user_attr(
            "run_dir", str(Path(str(self.config.hydra.sweep.dir)).absolute() / self._trial_subdir(trial.number))
        )
        trial.set_user_attr("worker_host", HOST)

    # ------------------------------------------------------------------ the sweep
    def search_space(self, arguments: list[str]) -> tuple[dict, dict, list]:
        """``(distributions, fixed params, fixed overrides)`` from ``params`` and the command line.

        A search range that Optuna refuses (``interval(10, 1)``, a log scale from 0) is a
        :class:`ConfigError` naming its key.
        """
        self._process_searchspace_config()
        # hydra-optuna-sweeper writes a fixed null (training.max_minutes: null) as "key=None", the string 'None'
        from_params = [f"{k!s}=null" if v is None else f"{k!s}={v}" for k, v in (self.params or {}).items()]
        params_conf = from_params + list(arguments)
        for i, override in enumerate(params_conf):
            try:
                create_params_from_overrides([override])
            except Exception as err:  # Optuna's ValueError, Hydra's parse error, an assertion
                key = override.split("=", 1)[0]
                key = f"hydra.sweeper.params.{key}" if i < len(from_params) else key
                msg = (str(err).strip().splitlines() or [type(err).__name__])[0]
                raise ConfigError(
                    f"{key}: invalid search range {override.split('=', 1)[-1]!r} ({type(err).__name__}: {msg})"
                ) from None
        space, fixed_params, fixed_overrides = create_params_from_overrides(params_conf)
        self._check_keys([*space, *fixed_params])
        for name in fixed_params:
            space.pop(name, None)
        fixed_params = {k: "null" if v is None else v for k, v in fixed_params.items()}  # the same in the trials
        if not space and self.custom_search_space_extender is None:
            raise ConfigError(
                "hydra.sweeper.params has no search space (e.g. reward.w1: tag(log, interval(500.0, 50000.0)))"
            )
        return space, fixed_params, fixed_overrides

    def _check_keys(self, names) -> None:
        """Each searched or fixed key is a key of the config or a config group: a typo would fail every trial."""
        missing = object()
        choices = OmegaConf.select(self.config, "hydra.runtime.choices", default=None) or {}
        for name in map(str, names):
            if name.startswith(("+", "~", "hydra.")) or "/" in name or name in choices:
                continue
            if OmegaConf.select(self.config, name, default=missing, throw_on_resolution_failure=False) is missing:
                raise ConfigError(f"{name} is not a config key (every trial would fail; a new key is +{name})")

    def open_study(self, space: dict):
        """Storage and study, created when missing; stale trials failed; ``enqueue`` added once.

        Returns ``(storage, study, n_stored)``, ``n_stored`` counted before the enqueued trials.
        """
        storage = studies.make_storage(self.storage, self.heartbeat_interval, self.grace_period, log=log)
        study = studies.load_or_create(
            storage,
            self.study_name,
            self.directions[0] if len(self.directions) == 1 else self.directions,
            log=log,
            objectives=self.objectives,
        )
        studies.fail_stale(study, log=log)
        n_stored = len(study.get_trials(deepcopy=False))
        self._enqueue(study, space)
        return storage, study, n_stored

    def sweep(self, arguments: list[str]) -> None:
        assert self.config is not None and self.launcher is not None
        space, fixed_params, fixed_overrides = self.search_space(arguments)
        check_storage(self.storage)  # a bad URL or dialect, no server, a damaged or locked study.db: before any work
        self.study_dir.mkdir(parents=True, exist_ok=True)
        log_file = logging.FileHandler(self.study_dir / "sweep.log")
        log_file.setFormatter(logging.Formatter(f"%(asctime)s [{HOST}:{os.getpid()}] %(levelname)s %(message)s"))
        log.addHandler(log_file)
        if log.getEffectiveLevel() > logging.INFO:
            log.setLevel(logging.INFO)
        try:
            self._sweep(space, fixed_params, fixed_overrides)
        finally:
            log.removeHandler(log_file)
            log_file.close()

    def _sweep(self, space: dict, fixed_params: dict, fixed_overrides: list) -> None:
        storage, study, n_stored = self.open_study(space)
        sampler, seed, derived = self._make_sampler(n_stored)
        study = optuna.load_study(study_name=self.study_name, storage=storage, sampler=sampler)
        batch = self._batch_size()
        log.info(
            f"study {self.study_name!r} in {studies.safe_url(self.storage)}: {n_stored} trials stored, "
            f"{self.n_trials} asked for in total; {type(sampler).__name__} seed {derived}"
            + (f" (from seed {seed} and the {n_stored} stored trials)" if derived != seed else "")
            + f"; {batch} trial(s) per batch; outputs in {self.study_dir}"
            + (
                ""
                if self.objectives == [obj.FIRST]
                else f"; objective {self.objectives[0]} ({self.directions[0]})"
                + (f": {obj.RANK_RULE}" if self.objectives == [obj.RANK] else "")
                if len(self.objectives) == 1
                else "; objectives "
                + ", ".join(f"{n} ({d})" for n, d in zip(self.objectives, self.directions))
                + f"; best.yaml: {obj.rule_text(self.objectives, self.tolerance)}"
            )
            + "".join(f"; constraint {n} <= {v:g}" for n, v in self.constraints.items())
        )

        while True:
            studies.fail_stale(study, log=log)
            counted = studies.counted_trials(study.get_trials(deepcopy=False))
            remaining = self.n_trials - len(counted)
            if remaining <= 0:
                break
            trials = []
            for _ in range(min(batch, remaining)):
                with warnings.catch_warnings():  # "Heartbeat of storage is supposed to be used with Study.optimize"
                    warnings.simplefilter("ignore", UserWarning)
                    trial = study.ask()
                self._claim(trial)
                if studies.is_surplus(study, trial, self.n_trials):
                    studies.close_surplus(study, trial, self.n_trials)
                    log.info(f"trial {trial.number}: not run, the study already has {self.n_trials} trials")
                    continue
                trials.append(trial)
            if not trials:
                continue
            overrides = self._configure_trials(trials, space, fixed_params, fixed_overrides)
            overrides = [
                tuple(o) + (f"hydra.sweep.subdir={self._trial_subdir(t.number)}",) for o, t in zip(overrides, trials)
            ]
            try:
                with studies.heartbeats(storage, [t._trial_id for t in trials], self.heartbeat_interval, log=log):
                    returns = self.launcher.launch(overrides, initial_job_idx=trials[0].number)
            except KeyboardInterrupt:  # Ctrl-C: the batch did not finish; a rerun resumes
                for trial in trials:
                    studies.close_interrupted(
                        study, trial, "interrupted: the sweep was stopped (KeyboardInterrupt)", log=log
                    )
                raise
            except Exception as err:  # the launcher itself failed, e.g. a joblib worker killed for memory
                reason = f"the launcher failed: {type(err).__name__}: {str(err).strip().splitlines()[0][:300]}"
                for trial in trials:
                    trial.set_user_attr("fail_reason", reason)
                    study.tell(trial, state=TrialState.FAIL)
                    log.warning(f"trial {trial.number} failed: {reason}; the sweep goes on")
                returns = []
            stop = [err for trial, ret in zip(trials, returns) if (err := self._tell(study, trial, ret, space))]
            self._write_outputs(study)
            if stop:
                raise stop[0]

        self._write_outputs(study)
        summary = studies.summary(study, self.tolerance)
        log.info(f"study {self.study_name!r} done: {summary}")

    def _tell(self, study: optuna.Study, trial: optuna.Trial, ret: JobReturn, space: dict) -> ConfigError | None:
        """Tell the study a trial's outcome; the :class:`ConfigError` that stops the sweep, if it is one.

        With two objectives the second is read from the trial's run directory; when it cannot be
        read, the trial is failed with the reason (``training_s: ...: no such file``).
        """
        value, reason, err = job_outcome(ret)
        run_dir_attr = trial.user_attrs.get("run_dir")
        values, details = [value], {}
        if reason is None and self.objectives != [obj.FIRST]:
            try:
                values = obj.read_all(self.objectives, run_dir_attr, known={obj.FIRST: value}, details=details)
            except obj.ObjectiveUnavailable as why:
                reason = f"its objectives could not be read: {why}"[:500]
        crit = details.get("criteria")
        if reason is None:
            known = {obj.FIRST: value, **dict(zip(self.objectives, values))}
            if crit is not None:  # area_frames_path's criteria: stored with the trial (trials.csv, best.yaml)
                trial.set_user_attr("criteria", crit)
                known.update({k: crit[k] for k in ("median_path_ratio", "training_s") if crit[k] is not None})
                known.update(training_frames=float(crit["frames"]))
            checked = obj.constraint_values(self.constraints, run_dir_attr, known)
            for name, (_, violation, why) in checked.items():
                trial.set_constraint(name, violation)  # Optuna: feasible when <= 0
                if why:
                    trial.set_user_attr(f"constraint_reason:{name}", why[:300])
            if checked:
                trial.set_user_attr("constraints", {n: v for n, (v, _, _) in checked.items()})
            study.tell(trial, values[0] if len(values) == 1 else values)
            if crit is not None:
                shown = f"{obj.RANK} {obj.shown(obj.RANK, values[0])} ({obj.criteria_text(crit)})"
            else:
                shown = ", ".join(f"{n} {obj.shown(n, v)}" for n, v in known.items())
            shown += "".join(
                f"; {n} {'unreadable' if v is None else f'{v:.4g}'} ({'met' if c <= 0 else 'violated'}: <= "
                f"{self.constraints[n]:g})"
                for n, (v, c, _) in checked.items()
            )
            log.info(f"trial {trial.number}: {shown} with {trial.params}")
            return None
        run_dir = Path(run_dir_attr or "")
        if err is not None and run_dir.is_dir():
            (run_dir / "error.txt").write_text("".join(traceback.format_exception(err)))
        if isinstance(err, ConfigError) and not names_searched_key(str(err), {*space, *trial.params}):
            log.error(
                f"trial {trial.number} failed: {reason}; the error names no searched parameter "
                f"({', '.join(space)}): every trial would fail the same way, the sweep stops"
            )
            studies.fail_stopped(
                study, trial, f"{reason} (a config error every trial would share: the sweep stopped)", log=log
            )
            first = (str(err).strip().splitlines() or [""])[0]
            return ConfigError(
                f"{first} (trial {trial.number} of study {self.study_name!r}; every trial would "
                f"fail the same way: the sweep stopped)"
            )
        trial.set_user_attr("fail_reason", reason)
        study.tell(trial, state=TrialState.FAIL)
        log.warning(f"trial {trial.number} failed: {reason} ({trial.params}); the sweep goes on")
        return None

    def _write_outputs(self, study: optuna.Study) -> None:
        try:
            write_outputs(study, self.study_dir, plots=self.plots, tolerance=self.tolerance)
        except Exception as err:  # outputs are a view of the study: never stop the sweep for them
            log.warning(f"could not write the study's outputs in {self.study_dir}: {type(err).__name__}: {err}")


def names_searched_key(message: str, space: Iterable[str]) -> bool:
    """Whether a config error's message names a searched parameter (``reward.w1 must be finite``):
    then it depends on the sampled point, and the sweep goes on; otherwise every trial shares it."""
    return any(re.search(rf"(?<![\w.]){re.escape(k)}(?![\w])", message) for k in space)


def job_outcome(ret: JobReturn) -> tuple[float | None, str | None, BaseException | None]:
    """``(value, None, None)`` for a finite return value, else ``(None, reason, exception or None)``."""
    if ret.status == JobStatus.FAILED:
        err = ret._return_value
        msg = str(err).strip().splitlines()
        return None, f"{type(err).__name__}: {msg[0] if msg else ''}"[:500], err
    try:
        value = float(ret.return_value)
    except (TypeError, ValueError):
        return None, f"the task returned {ret.return_value!r}, not a number", None
    if not math.isfinite(value):
        return None, f"the task returned {value} (training diverged)", None
    return value, None, None
