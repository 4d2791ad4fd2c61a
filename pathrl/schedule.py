"""The training loop's rules and state: the paper's stages, the best-policy keeper, one ``TrainState``.

The paper trains in two stages (SPEC section 6): exploration with a larger noise sigma until
a threshold or a budget, then retraining with a smaller one, from the same networks and
buffer. :class:`Schedule` holds those rules (a stage ends when its frame budget is spent or
at a periodic evaluation whose coverage reaches its ``until_coverage``; the whole training ends
at a periodic evaluation whose coverage reaches ``training.until_coverage``, whatever the stage;
an evaluation every ``evaluation.every_frames``), :class:`BestKeeper` keeps the best evaluated policy by
``evaluation.keep_best``, and :class:`TrainState` is everything the loop changes. Both
``pathrl.train`` and the Stable-Baselines3 benchmark (``pathrl.peers``) drive these objects,
so the two follow the same rules.

Examples:
    >>> s = Schedule([Stage("explore", 2048, 5.0, 98.0), Stage("retrain", 1024, 2.0)], every_frames=1024)
    >>> state = TrainState()
    >>> state.frames = 1024
    >>> s.evaluation_due(state), s.stage(state).name
    (True, 'explore')
    >>> s.after_evaluation(state, coverage=99.0)   # 99 % >= until_coverage: the retrain stage starts
    'stage explore ends at frame 1024: periodic coverage 99.0% >= until_coverage 98.0'
    >>> s.stage(state).name, state.stage_start, state.next_eval, state.done
    ('retrain', 1024, 2048, False)
    >>> s = Schedule([Stage("explore", 2048, 5.0, 98.0), Stage("retrain", 1024, 2.0)], 1024, until_coverage=99.5)
    >>> state = TrainState(frames=1024)
    >>> s.after_evaluation(state, coverage=99.6), state.done   # the run's target: no stage runs on
    ('training ends at frame 1024: periodic coverage 99.6% >= training.until_coverage 99.5', True)
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import torch
from omegaconf import OmegaConf

from pathrl.errors import ConfigError

if TYPE_CHECKING:
    from pathrl.feasible_set import FeasibleSet

__all__ = ["Stage", "Schedule", "BestKeeper", "CheckpointMinutes", "EpisodeStats", "TrainState", "KEEP_BEST"]

KEEP_BEST = ("coverage", "coverage_then_steps", "coverage_then_path", "start")


@dataclass(frozen=True)
class Stage:
    """One noise stage: ``frames`` to collect at ``sigma_deg``; ends early at ``until_coverage`` (%)."""

    name: str
    frames: int
    sigma_deg: float
    until_coverage: float | None = None


@dataclass
class EpisodeStats:
    """Training episodes finished since the last evaluation (success rate, mean return), and the
    running return of each agent's current episode."""

    running_return: torch.Tensor
    episodes: int = 0
    success: int = 0
    return_sum: float = 0.0

    def add_batch(self, reward: torch.Tensor, done: torch.Tensor, outcome: torch.Tensor, success_code: int) -> int:
        """Add a collector batch (``[N, T]`` each); returns the number of episodes that ended in it."""
        ended_total = 0
        for k in range(reward.shape[1]):  # loops over the batch's few time steps, not over agents
            self.running_return += reward[:, k]
            ended = done[:, k]
            if ended.any():
                n = int(ended.sum())
                ended_total += n
                self.episodes += n
                self.success += int((outcome[:, k][ended] == success_code).sum())
                self.return_sum += float(self.running_return[ended].sum())
                self.running_return[ended] = 0.0
        return ended_total

    def metrics(self) -> dict[str, float]:
        """``train/success_rate`` (%) and ``train/episode_return`` over the window, then a new window."""
        if not self.episodes:
            return {}
        out = {
            "train/success_rate": 100.0 * self.success / self.episodes,
            "train/episode_return": self.return_sum / self.episodes,
        }
        self.episodes, self.success, self.return_sum = 0, 0, 0.0
        return out


@dataclass
class TrainState:
    """Everything the training loop changes; a checkpoint saves it and a resume restores it."""

    frames: int = 0  # frames collected
    updates: int = 0  # gradient steps
    episodes: int = 0  # training episodes finished
    elapsed_s: float = 0.0  # training time (the periodic evaluations' rollouts included), seconds
    stage: int = 0  # index into the schedule's stages
    stage_start: int = 0  # frames at the start of the current stage
    next_eval: int = 0  # frames at which the next periodic evaluation is due (0: set by the schedule)
    done: bool = False  # training is over (the last stage ended, or a time limit)
    init_random: int = 0  # frames of uniform random actions at the start of the run
    paths_wait_from: int = -1  # frames of the first evaluation whose coverage would end training but paths did not
    plateau_coverage: float = -1.0  # training.plateau_evals: the best periodic coverage so far (%)
    plateau_path: float = math.inf  # ... the shortest median path at that coverage
    plateau_since: int = 0  # ... frames of the evaluation that last improved on them
    best: dict[str, Any] = field(default_factory=dict)  # the keeper's best: coverage, score, frames, actor
    loss: dict[str, float] = field(default_factory=lambda: {"loss/actor": math.nan, "loss/value": math.nan})

    def counters(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("frames", "updates", "episodes", "elapsed_s", "stage", "stage_start")}


class Schedule:
    """The stages and the evaluation cadence (``training.stages``, ``evaluation.every_frames``)."""

    def __init__(
        self,
        stages: list[Stage],
        every_frames: int,
        until_coverage: float | None = None,
        until_path_ratio: float | None = None,
        path_wait_frames: int | None = None,
        plateau_evals: int | None = None,
        plateau_coverage: float = 0.0,
    ) -> None:
        if not stages:
            raise ConfigError("training.stages must list at least one stage {name, frames, sigma_deg}")
        self.stages = list(stages)
        self.every_frames = int(every_frames)
        self.until_coverage = None if until_coverage is None else float(until_coverage)
        self.until_path_ratio = None if until_path_ratio is None else float(until_path_ratio)
        self.path_wait_frames = None if path_wait_frames is None else int(path_wait_frames)
        self.plateau_evals = None if plateau_evals is None else int(plateau_evals)
        self.plateau_coverage = float(plateau_coverage)

    @classmethod
    def from_config(cls, cfg) -> Schedule:
        raw = (
            OmegaConf.to_container(cfg.training.stages, resolve=True)
            if OmegaConf.is_config(cfg.training.stages)
            else list(cfg.training.stages)
        )
        stages = [
            Stage(
                str(s["name"]),
                int(s["frames"]),
                float(s["sigma_deg"]),
                None if s.get("until_coverage") is None else float(s["until_coverage"]),
            )
            for s in raw
        ]
        # training.until_coverage, until_path_ratio, path_wait_frames: a run saved before the keys existed had none
        return cls(
            stages,
            int(cfg.evaluation.every_frames),
            cfg.training.get("until_coverage"),
            cfg.training.get("until_path_ratio"),
            cfg.training.get("path_wait_frames"),
            cfg.training.get("plateau_evals"),
            cfg.training.get("plateau_coverage") or 0.0,
        )

    def stage(self, state: TrainState) -> Stage:
        return self.stages[state.stage]

    def start(self, state: TrainState) -> None:
        """Set ``next_eval`` and, on resume, hand over a stage that had spent its budget."""
        while (
            state.stage + 1 < len(self.stages) and state.frames - state.stage_start >= self.stages[state.stage].frames
        ):
            state.stage += 1
            state.stage_start = state.frames
        state.next_eval = self._next_eval(state.frames)

    def remaining_frames(self, state: TrainState) -> int:
        """Frames still to collect: the rest of this stage's budget and the later stages' budgets."""
        budget = state.stage_start + sum(s.frames for s in self.stages[state.stage :])
        return max(0, budget - state.frames)

    def _next_eval(self, frames: int) -> int:
        return (frames // self.every_frames + 1) * self.every_frames

    def stage_spent(self, state: TrainState) -> bool:
        return state.frames - state.stage_start >= self.stage(state).frames

    def evaluation_due(self, state: TrainState) -> bool:
        """A periodic evaluation after this batch: its cadence, or the end of the stage's budget."""
        return state.frames >= state.next_eval or self.stage_spent(state)

    def after_evaluation(self, state: TrainState, coverage: float, path_ratio: float | None = None) -> str | None:
        """Advance after a periodic evaluation of ``coverage`` % (and the median ``path_ratio`` of its
        starts, :class:`pathrl.feasible_set.GridPathRatio`): the next evaluation, and the hand-over to the
        next stage (or ``state.done`` after the last, or at ``training.until_coverage``). With
        ``training.until_path_ratio`` set, a coverage that would end the training (``training.until_coverage``,
        or the last stage's ``until_coverage``) ends it only with ``path_ratio`` at most that too, or, with
        ``training.path_wait_frames``, at the first such coverage that many frames or more after the first
        evaluation that had the coverage but not the paths (the keeper then has the best of those evaluated).
        Returns the hand-over's message, or None."""
        state.next_eval = self._next_eval(state.frames)
        short = self.until_path_ratio is None or (path_ratio is not None and path_ratio <= self.until_path_ratio)
        st = self.stage(state)
        last = state.stage + 1 >= len(self.stages)
        run_stop = self.until_coverage is not None and coverage >= self.until_coverage
        stage_stop = st.until_coverage is not None and coverage >= st.until_coverage
        waited = ""
        if (run_stop or (last and stage_stop)) and not short:
            if state.paths_wait_from < 0:
                state.paths_wait_from = state.frames
            if self.path_wait_frames is not None and state.frames - state.paths_wait_from >= self.path_wait_frames:
                short = True
                ratio = "(none)" if path_ratio is None else f"{path_ratio:.4f}"
                waited = (
                    f"; the median path {ratio} > training.until_path_ratio {self.until_path_ratio:g} after "
                    f"training.path_wait_frames {self.path_wait_frames} (from frame {state.paths_wait_from})"
                )
        plateau = self._plateau(state, coverage, path_ratio)
        if plateau and not (run_stop and short):
            state.done = True
            return f"training ends at frame {state.frames}: {plateau}"
        if run_stop and short:
            state.done = True
            if waited:
                paths = waited
            elif self.until_path_ratio is None:
                paths = ""
            else:
                paths = f", median path {path_ratio:.4f} <= training.until_path_ratio {self.until_path_ratio:g}"
            return (
                f"training ends at frame {state.frames}: periodic coverage {coverage:.1f}% "
                f">= training.until_coverage {self.until_coverage:g}{paths}"
            )
        if self.stage_spent(state):
            reason = f"its budget of {st.frames} frames is spent"
        elif stage_stop and (short or not last):  # the last stage's end waits for the paths too
            reason = f"periodic coverage {coverage:.1f}% >= until_coverage {st.until_coverage}{waited}"
        else:
            return None
        message = f"stage {st.name} ends at frame {state.frames}: {reason}"
        if last:
            state.done = True
        else:
            state.stage += 1
            state.stage_start = state.frames
        return message

    def _plateau(self, state: TrainState, coverage: float, path_ratio: float | None) -> str | None:
        """``training.plateau_evals``: track the best coverage and, at it, the shortest median path (a
        shorter path counts only while the best's is above ``training.until_path_ratio``); the reason the
        training ends when none of the last ``plateau_evals`` evaluations improved on them and the best
        coverage is at least ``training.plateau_coverage``, else None."""
        if self.plateau_evals is None:
            return None
        path = math.inf if path_ratio is None else float(path_ratio)
        target = 1.0 if self.until_path_ratio is None else self.until_path_ratio
        better = coverage > state.plateau_coverage or (
            coverage == state.plateau_coverage and path < state.plateau_path and state.plateau_path > target
        )
        if better:
            state.plateau_coverage, state.plateau_path, state.plateau_since = coverage, path, state.frames
            return None
        evals = (state.frames - state.plateau_since) // self.every_frames
        if evals < self.plateau_evals or state.plateau_coverage < self.plateau_coverage:
            return None
        return (
            f"no better periodic coverage or path in {evals} evaluations (training.plateau_evals "
            f"{self.plateau_evals}) since frame {state.plateau_since}: coverage {state.plateau_coverage:.1f}% "
            f">= training.plateau_coverage {self.plateau_coverage:g}, median path {state.plateau_path:.4f}"
        )


class BestKeeper:
    """Keeps the best evaluated policy by ``evaluation.keep_best``; a higher score wins, ties go to the
    newer policy.

    ``coverage``: the coarse grid's coverage. ``coverage_then_steps``: coverage
    minus the mean steps of the successful starts over ``env.max_steps`` (worth less than 1 % of
    coverage: it decides between policies of about the same coverage, for the shorter paths).
    ``coverage_then_path``: coverage minus a thousandth of the grid's median path ratio above 1
    (:class:`pathrl.feasible_set.GridPathRatio`, capped at 1: worth less than one start's share of a grid
    of up to 100,000 starts), so that between policies of the same coverage the one with the shorter median path wins
    (without a ratio, e.g. in ``pathrl.bench peers``, coverage alone); the default (``evaluation.keep_best``).
    ``start`` (the specialised agent): the path from the grid point nearest ``scenario.start``
    first (success, then fewer steps: the shorter path, e.g. through the passage rather than
    around a zone), then coverage.
    """

    def __init__(self, mode: str, max_steps: int, start=None) -> None:
        if mode not in KEEP_BEST or (mode == "start" and start is None):
            raise ConfigError(
                "evaluation.keep_best must be 'coverage', 'coverage_then_steps', 'coverage_then_path' or 'start' "
                f"(with scenario.start set), got {mode!r}"
            )
        self.mode = mode
        self.max_steps = int(max_steps)
        self.start = None if start is None else torch.tensor(start, dtype=torch.float32)

    @classmethod
    def from_config(cls, cfg, scenario) -> BestKeeper:
        return cls(cfg.evaluation.keep_best, int(cfg.env.max_steps), scenario.start)

    def score(self, fs: FeasibleSet, path_ratio: float | None = None) -> float:
        if self.mode == "coverage" or (self.mode == "coverage_then_path" and path_ratio is None):
            return fs.coverage
        if self.mode == "coverage_then_path":
            return fs.coverage - 0.001 * min(max(path_ratio - 1.0, 0.0), 1.0)
        if self.mode == "coverage_then_steps":
            ok = fs.feasible
            mean_steps = float(fs.steps[ok].float().mean()) if bool(ok.any()) else float(self.max_steps)
            return fs.coverage - mean_steps / self.max_steps
        i = int(torch.linalg.vector_norm(fs.starts - self.start, dim=-1).argmin())
        if not bool(fs.feasible[i]):
            return fs.coverage  # <= 100: below every policy that succeeds from the start
        return 1000.0 * (self.max_steps - int(fs.steps[i]) + 1) + fs.coverage

    @staticmethod
    def initial(actor_state: dict) -> dict[str, Any]:
        """The best before any evaluation: the initial actor, beaten by every evaluation."""
        return {"coverage": -1.0, "score": -math.inf, "frames": 0, "actor": copy.deepcopy(actor_state)}

    def offer(
        self,
        best: dict[str, Any],
        fs: FeasibleSet,
        frames: int,
        actor_state: Callable[[], dict],
        path_ratio: float | None = None,
    ) -> dict:
        """The new best after an evaluation ``fs`` at ``frames`` (``actor_state()`` is copied only if it wins);
        ``path_ratio``: its grid's median path ratio (``coverage_then_path``)."""
        score = self.score(fs, path_ratio)
        if score >= best["score"]:
            return {"coverage": fs.coverage, "score": score, "frames": frames, "actor": copy.deepcopy(actor_state())}
        return best


class CheckpointMinutes:
    """``evaluation.checkpoint_minutes`` (e.g. ``[1, 3, 6, 10]``, for ``pathrl.bench``): the best policy as
    of ``m`` minutes of training is handed to ``save(m, elapsed_s)``; the run ends after the last.

    At each periodic evaluation, :meth:`save_due` saves the minutes that have passed (with the best of
    the evaluations before this one); :meth:`save_rest` saves those the run ended before.
    """

    def __init__(self, minutes, elapsed_s: float, save: Callable[[float, float], None]) -> None:
        self.all = sorted(float(m) for m in (minutes or []))
        self.pending = [m for m in self.all if 60.0 * m > elapsed_s]
        self.save = save

    @property
    def last(self) -> float:
        return self.all[-1]

    @property
    def all_saved(self) -> bool:
        return bool(self.all) and not self.pending

    def save_due(self, elapsed_s: float) -> None:
        while self.pending and elapsed_s >= 60.0 * self.pending[0]:
            self.save(self.pending.pop(0), elapsed_s)

    def save_rest(self, elapsed_s: float) -> None:
        for m in self.pending:
            self.save(m, elapsed_s)
        self.pending = []
