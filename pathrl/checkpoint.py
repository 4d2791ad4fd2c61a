"""Exact resume: what a checkpoint holds, when it is taken, and the checks before a resume writes anything.

A checkpoint is taken at a collector-batch boundary (after the batch's updates and evaluation),
every ``training.checkpoint_every_s`` seconds of training (or every
``training.checkpoint_every_frames`` frames when that is set), and once when training ends. It holds
everything the rest of the run depends on, so that ``resume=<run dir>`` ends exactly as the
uninterrupted run (the same ``feasible_set.json``, the same ``policy.pt2`` actions):

- the networks, their targets and the optimisers (``Agent.state_dict``, with TD3's delay counter);
- :class:`~pathrl.schedule.TrainState` (counters, stage, next evaluation, the best policy so far, the last
  losses) and the episode statistics of the current metrics window;
- every RNG: torch's global generator (noise, random actions, replay sampling) and the env's private one;
- the env's in-flight episodes (positions, headings, step counts, potentials) and the collector's carrier
  (the next observation); an any-map env's per-agent maps (pool indices, map tensors, the subgoal's rings,
  the pool's digest: :meth:`pathrl.anymap.env.AnyMapEnv.map_state`);
- the replay buffer, as chunks: each checkpoint writes only the transitions collected since the previous
  one (``checkpoints/buffer/<first>-<last>/``, tensordict's memory-mapped format) and lists the chunks it
  needs, so a checkpoint costs the new data, not the whole buffer; a resume extends the buffer with them
  in order, which rebuilds TorchRL's ring storage exactly;
- the MCAP logger's position (:meth:`pathrl.mcap.EpisodeLogger.state_dict`).

Every file is written atomically (a temporary name, then a rename; ``last.pt`` last), so a kill during a
checkpoint keeps the previous one. Keys that may change on resume: :data:`RESUMABLE_KEYS`.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from pathrl.errors import ConfigError, RunFault
from pathrl.run_dir import RunDir

__all__ = ["RESUMABLE_KEYS", "ResumePoint", "check_resume", "resumed_config", "first_difference", "Checkpointer"]

# what a resume may change (docs/architecture.md; docs/usage.md, "Kill it anywhere, resume, same result"): how
# the run is watched and limited, never what it computes
RESUMABLE_KEYS = (
    "resume",
    "threads",
    "logging.progress",
    "training.max_minutes",
    "training.checkpoint_every_s",
    "training.checkpoint_every_frames",
)


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for k, v in node.items():
            out.update(_flat(v, f"{prefix}{k}."))
        if not node and prefix:
            out[prefix[:-1]] = {}
        return out
    return {prefix[:-1]: node}


def first_difference(saved: dict, mine: dict, allowed=RESUMABLE_KEYS) -> tuple[str, Any, Any] | None:
    """The first dotted key (sorted) whose value differs between two plain configs, outside ``allowed``
    (and outside Hydra's own node), as ``(key, saved value, this value)``; None when they agree."""
    a, b = _flat(saved), _flat(mine)
    for key in sorted(set(a) | set(b)):
        if key.split(".")[0] == "hydra" or any(key == k or key.startswith(k + ".") for k in allowed):
            continue
        if a.get(key, "<absent>") != b.get(key, "<absent>"):
            return key, a.get(key, "<absent>"), b.get(key, "<absent>")
    return None


@dataclass
class ResumePoint:
    """Where a resumed run continues: its checkpoint (None: from the start) and its saved config."""

    run: RunDir
    checkpoint: dict | None
    config: dict


def check_resume(cfg) -> ResumePoint:
    """Every check of ``resume=<run dir>`` against this command's config, before anything is written.

    Raises:
        ConfigError: no such run; a finished run (``pathrl.evaluate`` re-evaluates it); an unreadable
            checkpoint; a config that differs from the run's outside :data:`RESUMABLE_KEYS`.
    """
    run = RunDir(cfg.resume)
    if not run.path.is_dir():
        raise ConfigError(f"resume={run.path}: {'a file, not a' if run.path.exists() else 'no such'} run directory")
    if run.is_finished:
        raise ConfigError(
            f"resume={run.path}: the run is finished (feasible_set.json and policy.pt2 are written); "
            f"re-evaluate it with: python -m pathrl.evaluate run={run.path}"
        )
    if run.checkpoint_path.is_file():
        checkpoint = run.load_checkpoint()
        saved = checkpoint["config"]
    elif run.config_path.is_file():  # killed before its first checkpoint: it starts again
        checkpoint, saved = None, OmegaConf.to_container(run.load_config(key="resume"), resolve=True)
    else:
        raise ConfigError(
            f"resume={run.path}: not a pathrl run directory (no checkpoints/last.pt, no .hydra/config.yaml)"
        )
    mine = OmegaConf.to_container(cfg, resolve=True)
    _reject(run, saved, mine, first_difference(saved, mine))
    return ResumePoint(run, checkpoint, saved)


def _reject(run: RunDir, saved: dict, mine: dict, diff) -> None:
    if diff is None:
        return
    key, was, now = diff
    if key.startswith("scenario."):
        raise ConfigError(
            f"resume={run.path}: its checkpoint is for scenario {saved['scenario'].get('name')!r}, "
            f"not for this run's scenario {mine['scenario'].get('name')!r} ({key} differs)"
        )
    raise ConfigError(
        f"resume={run.path}: {key} is {now!r} here but {was!r} in the run; only "
        f"{', '.join(RESUMABLE_KEYS[1:])} may change on resume"
    )


def resumed_config(cfg, overrides=()):
    """The config a ``resume=<run dir>`` command continues with: the run's own (its checkpoint's, or
    ``.hydra/config.yaml`` before the first checkpoint) with this command's :data:`RESUMABLE_KEYS`.

    ``overrides`` are the command's own (``key=value``, ``group=option``): each must agree with the run
    (``experiment=``/``debug=`` overlays: the whole config), else a one-line error naming the key. Nothing
    is written.
    """
    run = RunDir(cfg.resume)
    if not run.path.is_dir():
        raise ConfigError(f"resume={run.path}: {'a file, not a' if run.path.exists() else 'no such'} run directory")
    if run.checkpoint_path.is_file():
        saved = run.load_checkpoint()["config"]
    elif run.config_path.is_file():
        saved = OmegaConf.to_container(run.load_config(key="resume"), resolve=True)
    else:
        raise ConfigError(
            f"resume={run.path}: not a pathrl run directory (no checkpoints/last.pt, no .hydra/config.yaml)"
        )
    mine = OmegaConf.to_container(cfg, resolve=True)
    for item in overrides:
        key = item.split("=", 1)[0].lstrip("+~")
        if key.split(".")[0] in ("hydra", "experiment", "debug"):
            if key.split(".")[0] != "hydra":
                _reject(run, saved, mine, first_difference(saved, mine))
            continue
        if any(key == k or key.startswith(k + ".") for k in RESUMABLE_KEYS):
            continue
        a = {k: v for k, v in _flat(saved).items() if k == key or k.startswith(key + ".")}
        b = {k: v for k, v in _flat(mine).items() if k == key or k.startswith(key + ".")}
        _reject(run, saved, mine, first_difference(a, b))
    _check_saved(run, saved)
    named = [item.split("=", 1)[0].lstrip("+~") for item in overrides]
    out = OmegaConf.create(saved)
    for key in RESUMABLE_KEYS:  # the run's own value unless this command names the key (or the run lacks it)
        given = key == "resume" or any(n == key or n.startswith(key + ".") for n in named)
        if not given and OmegaConf.select(out, key, default="<absent>") != "<absent>":
            continue
        if OmegaConf.select(cfg, key, default="<absent>") != "<absent>":
            OmegaConf.update(out, key, OmegaConf.select(cfg, key), force_add=True)
    return out


def _check_saved(run: RunDir, saved: dict) -> None:
    """The run's saved config has the keys of this pathrl's (an unknown or renamed key is named, with the file),
    and ``.hydra/config.yaml`` the keys of the checkpoint's config that the resume continues with."""
    from pathrl.validation import validate_cfg

    source = run.checkpoint_path if run.checkpoint_path.is_file() else run.config_path
    checked = {k: v for k, v in saved.items() if k not in ("hydra", "resume")}
    try:
        validate_cfg({**checked, "resume": None})
    except ConfigError as err:
        raise ConfigError(f"resume={run.path}: the run's config ({source}) does not fit this pathrl: {err}") from None
    if source == run.checkpoint_path and run.config_path.is_file():
        written = OmegaConf.to_container(run.load_config(key="resume"), resolve=False)
        a, b = set(_flat(saved)) - {"resume"}, set(_flat(written)) - {"resume"}
        odd = [k for k in (*sorted(b - a), *sorted(a - b)) if k.split(".")[0] != "hydra"]  # the file's own first
        if odd:
            where = run.config_path if odd[0] in b else source
            raise ConfigError(
                f"resume={run.path}: {odd[0]} is in {where} but not in "
                f"{source if where == run.config_path else run.config_path} (an unknown or renamed key)"
            )


def _check_room(path: Path, nbytes: int) -> None:
    """The buffer chunk ``path`` of ``nbytes`` fits on its disk: tensordict writes it through memory maps, and a
    write into a map beyond a full disk is a SIGBUS that kills the process without a word (tmpfs, quotas).

    Raises:
        RunFault: ``<path>: cannot write it (No space left on device: <n> bytes needed, <m> free)``.
    """
    import os

    st = os.statvfs(path.parent)
    free = st.f_bavail * st.f_frsize
    need = nbytes + 64 * 1024  # the chunk's metadata files
    if st.f_blocks and need > free:
        raise RunFault(f"{path}: cannot write it (No space left on device: {need:,} bytes needed, {free:,} free)")


class Checkpointer:
    """Takes the checkpoints of one run on their own clock and restores a resumed run from one."""

    def __init__(self, cfg, run: RunDir) -> None:
        t = cfg.training
        self.every_frames = None if t.checkpoint_every_frames is None else int(t.checkpoint_every_frames)
        self.every_s = float(t.checkpoint_every_s)
        self.run = run
        self.chunks: list[str] = []  # buffer chunk directories the next checkpoint lists
        self.pending: list[Any] = []  # transitions extended since the last checkpoint
        self.stored = 0  # transitions in the listed chunks
        self.last_frames = 0
        self.last_time = time.perf_counter()

    @property
    def buffer_dir(self) -> Path:
        return self.run.checkpoint_dir / "buffer"

    def add(self, transitions) -> None:
        """Remember the transitions just added to the replay buffer (saved by the next checkpoint)."""
        self.pending.append(transitions)

    def due(self, frames: int) -> bool:
        if self.every_frames is not None:
            return frames - self.last_frames >= self.every_frames
        return time.perf_counter() - self.last_time >= self.every_s

    def _save_chunk(self) -> None:
        if not self.pending:
            return
        data = torch.cat(self.pending) if len(self.pending) > 1 else self.pending[0]
        name = f"{self.stored:012d}-{self.stored + data.numel():012d}"
        tmp = self.buffer_dir / f".{name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        _check_room(self.buffer_dir / name, sum(t.numel() * t.element_size() for t in data.values(True, True)))
        data.memmap(prefix=str(tmp))
        tmp.rename(self.buffer_dir / name)
        self.chunks.append(name)
        self.stored += data.numel()
        self.pending = []

    def save(self, cfg, state, agent, env, collector, stats, mcap) -> Path:
        """Write the checkpoint (buffer chunk first, ``last.pt`` last, each atomically)."""
        self.buffer_dir.mkdir(parents=True, exist_ok=True)
        self._save_chunk()
        carrier = getattr(collector, "_carrier", None)
        path = self.run.save_checkpoint(
            {
                "config": OmegaConf.to_container(cfg, resolve=True),
                **agent.state_dict(),
                "counters": state.counters(),
                "state": {
                    k: getattr(state, k)
                    for k in (
                        "next_eval",
                        "done",
                        "init_random",
                        "loss",
                        "paths_wait_from",
                        "plateau_coverage",
                        "plateau_path",
                        "plateau_since",
                    )
                },
                "best": state.best,
                "stats": {
                    "running_return": stats.running_return.clone(),
                    "episodes": stats.episodes,
                    "success": stats.success,
                    "return_sum": stats.return_sum,
                },
                "torch_rng": torch.get_rng_state(),
                "env_rng": env._rng.get_state(),
                "env_state": {k: getattr(env, k).clone() for k in ("_x", "_y", "_phi", "_t", "_v")},
                "env_focus": env._focus.clone(),  # training.focus_failures: the last evaluation's failing starts
                "env_maps": env.map_state() if hasattr(env, "map_state") else None,  # an any-map env's maps
                "carrier": None if carrier is None else carrier.clone(),
                "buffer_chunks": list(self.chunks),
                "mcap": None if mcap is None else mcap.state_dict(),
            }
        )
        self.last_frames, self.last_time = state.frames, time.perf_counter()
        return path

    # --- resume
    def restore(self, saved: dict, state, agent, env, buffer, stats) -> None:
        """The networks, optimisers, training state, statistics and replay buffer of a checkpoint."""
        from tensordict import TensorDict

        try:
            agent.load_state_dict(saved)
        except (RuntimeError, KeyError) as err:
            raise ConfigError(
                f"{self.run.checkpoint_path}: does not fit this agent ({str(err).splitlines()[0]})"
            ) from None
        if saved.get("env_maps") is not None:  # an any-map env's pool, drawn again from its seeds: the same maps
            env.check_map_state(saved["env_maps"], source=str(self.run.checkpoint_path))  # before any write
        for k, v in saved["counters"].items():
            setattr(state, k, v)
        for k, v in saved["state"].items():
            setattr(state, k, v)
        state.best = saved["best"]
        s = saved["stats"]
        stats.running_return.copy_(s["running_return"].to(stats.running_return.device))
        stats.episodes, stats.success, stats.return_sum = s["episodes"], s["success"], s["return_sum"]
        self.chunks = list(saved["buffer_chunks"])
        for name in self.chunks:
            path = self.buffer_dir / name
            if not path.is_dir():
                raise ConfigError(f"{path}: a replay-buffer chunk of the checkpoint is missing")
            chunk = TensorDict.load_memmap(str(path)).clone()  # into memory: the buffer's own storage
            buffer.extend(chunk)
            self.stored += chunk.numel()
        self.last_frames = state.frames

    def restore_rollout(self, saved: dict, env, collector) -> None:
        """The env's in-flight episodes, the collector's carrier and every RNG (after the collector is built:
        building it resets the env)."""
        for k, v in saved["env_state"].items():  # the checkpoint is loaded on the CPU: back to the env's device
            setattr(env, k, v.to(env.device, copy=True))
        env._rng.set_state(saved["env_rng"])
        if "env_focus" in saved:  # a checkpoint of a pathrl without training.focus_failures has none: no focus
            env._focus = saved["env_focus"].clone()
        if saved.get("env_maps") is not None:  # an any-map env: each agent's map (pathrl.anymap.env)
            env.load_map_state(saved["env_maps"], source=str(self.run.checkpoint_path))
        if saved.get("carrier") is not None and hasattr(collector, "_carrier"):
            carrier, device = saved["carrier"], collector._carrier.device
            collector._carrier = (carrier if device is None else carrier.to(device)).clone()
        torch.set_rng_state(saved["torch_rng"])

    def discard_after(self, saved: dict | None) -> None:
        """Remove what a killed process wrote after the checkpoint: unlisted buffer chunks, metric rows of
        later frames (and the final rows), or, resuming from the start, every output of the first attempt."""
        listed = set(saved["buffer_chunks"]) if saved is not None else set()
        if self.buffer_dir.is_dir():
            for p in self.buffer_dir.iterdir():
                if p.name not in listed:
                    shutil.rmtree(p, ignore_errors=True)
        frames = saved["counters"]["frames"] if saved is not None else -1
        self.run.truncate_metrics(frames, drop=("eval/final_coverage", "eval/feasible_area", "time/total_s"))
