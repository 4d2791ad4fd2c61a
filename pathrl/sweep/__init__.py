"""The Optuna sweep over the reward weights: ``python -m pathrl.train -m hydra/sweeper=optuna``.

    python -m pathrl.train -m hydra/sweeper=optuna                          # 30 trials, seeded TPE
    python -m pathrl.train -m hydra/sweeper=optuna debug=smoke hydra.sweeper.n_trials=4
    python -m pathrl.train -m hydra/sweeper=optuna hydra/launcher=joblib    # trials in parallel
    python -m pathrl.sweep create hydra.sweeper.storage=postgresql+psycopg2://user@host/db  # then workers
    python -m pathrl.sweep report                                           # redraw best.yaml, trials.csv, plots

:class:`~hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper`, the Hydra plugin (found by
Hydra's scan of the ``hydra_plugins`` namespace package, docs/sweeps.md *Plugin registration*), is
hydra-optuna-sweeper's sweeper (same keys, same search-space syntax) with what a long,
resumable, distributed sweep needs; this package is its implementation:

- ``n_trials`` is the total of the study: a rerun resumes it and runs only the missing trials;
- a trial left RUNNING by a killed sweep (its sweep process is gone, or its heartbeat stopped)
  is completed from its run directory when that holds its result, else marked failed, not
  counted towards the total, and enqueued again when it was an enqueued trial (the baseline);
- the sampler seed of a resumed sweep is derived from the seed and the trials already
  stored, so it does not sample the same points again;
- bad sweeper keys, search ranges and storage files are one-line :class:`pathrl.errors.ConfigError`
  before any work;
- a trial that raises or returns NaN is a failed trial with its reason stored
  (``fail_reason``); the sweep goes on, unless it is a config error that names no searched
  parameter (every trial would share it): then the sweep stops at it;
- ``best.yaml``, ``trials.csv`` and Optuna's plots are rewritten as trials finish
  (:mod:`pathrl.sweep.outputs`);
- two objectives (``hydra.sweeper.directions``, ``hydra.sweeper.objectives``): the second is
  read from each trial's run directory, and ``best.yaml`` is picked from the Pareto front
  (:mod:`pathrl.sweep.objectives`).

The search space is ``conf/search/optuna.yaml``; the sweeper's own keys are
``conf/hydra/sweeper/optuna.yaml``. This module stays light (no Optuna, no :mod:`pathrl.train`):
Optuna is imported when a sweep starts (:mod:`pathrl.sweep._impl`).
"""

from __future__ import annotations

import os
import re
import socket
from pathlib import Path

from omegaconf import DictConfig

__all__ = ["study_name_for", "study_dir_for", "storage_for", "process_start", "HOST"]

HOST = socket.gethostname()


def study_name_for(cfg: DictConfig) -> str:
    """``hydra.sweeper.study_name``, or, when null,
    ``<scenario>_<reward>[_<experiment>][_<debug>][_vs_<objective>|_<objective>]``.

    The debug and experiment choices are part of the default name, so that a smoke sweep
    never adds its trials to the real study; so is the second objective of a two-objective
    sweep (``hydra.sweeper.directions``), whose study cannot hold the single-objective trials, and
    the one objective of a study that is not the default ``area_frames_path``
    (``single_apf_delta_time_to_coverage``, ``single_apf_delta_feasible_area``; objectives null: ``feasible_area``).
    """
    sweeper = cfg.hydra.sweeper
    name = sweeper.get("study_name")
    if name:
        return str(name)
    choices = cfg.hydra.runtime.get("choices") or {}
    parts = [str(cfg.scenario.name), str(cfg.reward.name)]
    parts += [str(choices[g]) for g in ("experiment", "debug") if choices.get(g)]
    objectives = sweeper.get("objectives")
    if sweeper.get("directions") is not None and not isinstance(objectives, str) and objectives:
        parts += ["vs", *map(str, list(objectives)[1:])]
    else:  # one objective: its own study, unless it is the default area_frames_path (null: feasible_area)
        name = str(list(objectives)[0]) if objectives and not isinstance(objectives, str) else "feasible_area"
        parts += [] if name == "area_frames_path" else [name]
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", "_".join(parts))


def study_dir_for(cfg: DictConfig) -> Path:
    """``<hydra.sweep.dir>/<study_name>``: the study's outputs and its trials' run directories."""
    return Path(str(cfg.hydra.sweep.dir)) / study_name_for(cfg)


def storage_for(cfg: DictConfig) -> str:
    """``hydra.sweeper.storage``, or ``sqlite:///<study dir>/study.db`` when null."""
    url = cfg.hydra.sweeper.get("storage")
    if url:
        return str(url)
    return f"sqlite:///{study_dir_for(cfg) / 'study.db'}"


def process_start(pid: int) -> str | None:
    """A token of the process ``pid`` on this machine (its start time), or None when it is gone.

    A zombie counts as gone; comparing tokens tells a reused pid from the original process.
    Without ``/proc`` the token is ``"alive"`` for any existing pid.
    """
    try:
        fields = Path(f"/proc/{int(pid)}/stat").read_text().rsplit(")", 1)[1].split()
        return None if fields[0] in ("Z", "X") else fields[19]
    except FileNotFoundError:
        return None
    except (OSError, IndexError):
        pass
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return "alive"
