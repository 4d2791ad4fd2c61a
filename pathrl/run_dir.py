"""One owner of a run directory: every file of a run is read and written through :class:`RunDir`.

A run directory (``logs/runs/<date>_<scenario>_<reward>_s<seed>/``, Hydra's output dir) holds:

==================================  =====================================================
``.hydra/config.yaml``              the resolved config (written by Hydra)
``feasible_set.json`` / ``.png``    the final feasible set of the best policy (SPEC section 7)
``policy.pt2``                      the best deterministic actor, ``torch.export``-ed (SPEC section 9)
``checkpoints/last.pt``             the training state: ``resume=<run dir>`` continues from it
``checkpoints/best_at_<m>min.pt``   the best policy as of ``m`` minutes (``evaluation.checkpoint_minutes``)
``metrics/scalars/<ns>/<name>.csv`` metrics (TorchRL's ``CSVLogger``; docs/metrics.md)
``episodes.mcap``                   the episode log (docs/mcap.md)
``eval/<tag>/``                     re-evaluations by ``pathrl.evaluate`` (never over the run's own files)
==================================  =====================================================

Every write is atomic (a temporary file renamed over the target), so a kill never leaves a
half-written file.

Examples:
    >>> import tempfile
    >>> run = RunDir(tempfile.mkdtemp())
    >>> run.feasible_set_path.name, run.checkpoint_path.relative_to(run.path).as_posix()
    ('feasible_set.json', 'checkpoints/last.pt')
    >>> run.is_finished
    False
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
import pickle
import re
import sys
import threading
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from pathrl.errors import ConfigError, RunFault, check_writable, one_line
from pathrl.program import load_policy

__all__ = [
    "ForkedWrite",
    "RunDir",
    "atomic_write",
    "check_writable",
    "register_resolvers",
    "CHECKPOINT_FORMAT",
]

CHECKPOINT_FORMAT = "pathrl-checkpoint-1"


def atomic_write(path: Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)
    return path


class RunDir:
    """The files of one run directory (see the module docstring for the layout)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def __fspath__(self) -> str:
        return str(self.path)

    # --- paths
    @property
    def config_path(self) -> Path:
        return self.path / ".hydra" / "config.yaml"

    @property
    def feasible_set_path(self) -> Path:
        return self.path / "feasible_set.json"

    @property
    def figure_path(self) -> Path:
        return self.path / "feasible_set.png"

    @property
    def policy_path(self) -> Path:
        return self.path / "policy.pt2"

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / "checkpoints"

    @property
    def checkpoint_path(self) -> Path:
        return self.checkpoint_dir / "last.pt"

    def best_at_path(self, minutes: float) -> Path:
        return self.checkpoint_dir / f"best_at_{minutes:g}min.pt"

    @property
    def mcap_path(self) -> Path:
        return self.path / "episodes.mcap"

    @property
    def metrics_dir(self) -> Path:
        return self.path / "metrics" / "scalars"

    def eval_dir(self, overrides=()) -> Path:
        """``eval/<tag>``: where ``pathrl.evaluate`` writes a re-evaluation with these overrides."""
        tag = re.sub(r"[^A-Za-z0-9_.=-]+", "_", ",".join(overrides)) or "default"
        return self.path / "eval" / tag

    @property
    def is_finished(self) -> bool:
        """Training ended and its outputs are written (``feasible_set.json`` and ``policy.pt2``)."""
        return self.feasible_set_path.is_file() and self.policy_path.is_file()

    # --- reading
    def _require_dir(self, key: str = "run") -> None:
        if not self.path.is_dir():
            what = "a file, not a" if self.path.exists() else "no such"
            raise ConfigError(f"{key}={self.path}: {what} run directory")

    def load_config(self, key: str = "run") -> DictConfig:
        """The run's resolved config (``.hydra/config.yaml``)."""
        self._require_dir(key)
        if not self.config_path.is_file():
            raise ConfigError(f"{key}={self.path}: no .hydra/config.yaml (not a pathrl run directory)")
        try:
            cfg = OmegaConf.load(self.config_path)
        except Exception as err:  # yaml errors of a damaged file
            raise ConfigError(f"{self.config_path}: cannot read the config ({type(err).__name__})") from None
        if not isinstance(cfg, DictConfig):
            raise ConfigError(f"{self.config_path}: not a pathrl config")
        return cfg

    def require_finished(self, key: str = "run") -> None:
        self._require_dir(key)
        if not (self.config_path.is_file() and self.policy_path.is_file()):
            raise ConfigError(f"{key}={self.path}: not a finished pathrl run (needs .hydra/config.yaml and policy.pt2)")

    def load_policy(self) -> torch.nn.Module:
        """``policy.pt2`` as a module: raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad
        (:func:`pathrl.program.load_policy`)."""
        return load_policy(self.policy_path)

    def load_feasible_set(self, keys=("starts", "outcomes", "grid", "coverage")) -> dict:
        """``feasible_set.json`` as a mapping, checked for ``keys``."""
        from pathrl.feasible_set import FeasibleSet

        fs = FeasibleSet.load(self.feasible_set_path)
        if not isinstance(fs, dict):
            raise ConfigError(f"{self.feasible_set_path}: not a feasible_set.json")
        for key in keys:
            if key not in fs:
                raise ConfigError(f"{self.feasible_set_path}: no {key!r} (not a feasible_set.json)")
        return fs

    def load_checkpoint(self, path: Path | None = None, key: str = "resume") -> dict:
        """``checkpoints/last.pt`` (or ``path``), checked to be a pathrl checkpoint."""
        self._require_dir(key)
        path = self.checkpoint_path if path is None else Path(path)
        if not path.is_file():
            raise ConfigError(f"{key}={self.path}: not a pathrl run directory (no {path.relative_to(self.path)})")
        try:
            state = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as err:  # a corrupt or foreign file
            raise ConfigError(f"{path}: cannot read the checkpoint ({type(err).__name__}: {err})") from None
        if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
            raise ConfigError(f"{path}: not a pathrl checkpoint")
        return state

    def load_best_at(self, minutes: float) -> dict:
        return torch.load(self.best_at_path(minutes), map_location="cpu", weights_only=False)

    # --- writing
    # what a run writes, by kind: a directory (or a file) of this name that is the other kind is in the way
    WRITTEN_DIRS = (".hydra", "checkpoints", "checkpoints/buffer", "metrics", "metrics/scalars", "eval")
    WRITTEN_FILES = ("feasible_set.json", "feasible_set.png", "policy.pt2", "policy.onnx", "episodes.mcap")

    def check_writable(self, key: str = "run") -> None:
        """Before any work: the run directory takes files (a probe file is written and removed; when it does
        not exist yet, the directory it will be made in must be writable), and nothing is in the way of
        what the run writes (``checkpoints`` a file, ``policy.pt2`` a directory, ...).

        Raises:
            RunFault: naming the path (exit status 1: a fault of the machine, not of the input; docs/errors.md).
        """
        check_writable(self.path, key)
        if not self.path.is_dir():
            return
        for name in self.WRITTEN_DIRS:
            p = self.path / name
            if p.exists() and not p.is_dir():
                raise RunFault(f"{p}: a file where the run writes a directory ({key}={self.path})")
            if p.is_dir() and name in ("checkpoints", "metrics"):
                check_writable(p, key)
        for name in (*self.WRITTEN_FILES, "checkpoints/last.pt"):
            p = self.path / name
            if p.is_dir():
                raise RunFault(f"{p}: a directory where the run writes a file ({key}={self.path})")

    def truncate_metrics(self, frames: int, drop=()) -> None:
        """Drop the metric rows logged after ``frames`` (a resumed run logs them again) and every row of
        the metrics named in ``drop``; each CSV is rewritten atomically, untouched when nothing changes."""
        if not self.metrics_dir.is_dir():
            return
        for path in sorted(self.metrics_dir.rglob("*.csv")):
            name = path.relative_to(self.metrics_dir).with_suffix("").as_posix()
            lines = path.read_text().splitlines(keepends=True)
            keep = [] if name in drop else [ln for ln in lines if ln.strip() and int(float(ln.split(",")[0])) <= frames]
            if keep != lines:
                atomic_write(path, "".join(keep))

    def _torch_save(self, obj: Any, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        with _write_faults(path, tmp):
            torch.save(obj, tmp)
        tmp.replace(path)  # atomic: a kill during the save keeps the previous file
        return path

    def save_checkpoint(self, state: dict) -> Path:
        return self._torch_save({"format": CHECKPOINT_FORMAT, **state}, self.checkpoint_path)

    def save_best_at(self, minutes: float, state: dict) -> Path:
        return self._torch_save(state, self.best_at_path(minutes))

    def save_feasible_set(self, fs, out: Path | None = None) -> Path:
        """``fs`` (a :class:`~pathrl.feasible_set.FeasibleSet`) as ``feasible_set.json`` in the run or ``out``."""
        return atomic_write((out or self.path) / "feasible_set.json", json.dumps(fs.to_json()))

    def export_policy(self, policy_net: torch.nn.Module) -> Path:
        """``policy.pt2``: the deterministic actor via ``torch.export`` (SPEC section 9).

        Loadable with ``torch.export.load(path).module()`` without pathrl; maps a float32
        ``[N, 4]`` raw observation to a ``[N, 1]`` heading change in rad within the bound.
        :meth:`stage_policy` then :meth:`commit_policy`.
        """
        self.stage_policy(policy_net)
        return self.commit_policy()

    @property
    def staged_policy_path(self) -> Path:
        """Where :meth:`stage_policy` writes the program before :meth:`commit_policy` names it ``policy.pt2``."""
        return self.policy_path.with_name(".policy.tmp.pt2")

    def stage_policy(self, policy_net: torch.nn.Module):
        """The program of ``policy.pt2`` (returned: an ``ExportedProgram``) written to :attr:`staged_policy_path`
        (hidden; the run is not finished by it): the finish exports ``policy.onnx`` from it while it evaluates
        the full grid."""
        net = copy.deepcopy(policy_net).eval()
        example = torch.zeros(2, getattr(net, "obs_dim", 4))  # obs_dim: an any-map policy's (pathrl.anymap)
        batch = torch.export.Dim("batch", min=1)
        program = torch.export.export(net, (example,), dynamic_shapes={"obs": {0: batch}})
        tmp = self.staged_policy_path
        with _write_faults(self.policy_path, tmp):
            torch.export.save(program, str(tmp))
        return program

    def commit_policy(self) -> Path:
        """The staged program renamed ``policy.pt2`` (atomic): last, a run with ``policy.pt2`` is finished."""
        self.staged_policy_path.replace(self.policy_path)
        return self.policy_path

    def start_policy_files(self, policy_net: torch.nn.Module, onnx: bool, inline: bool = False) -> ForkedWrite:
        """:meth:`stage_policy`, then with ``onnx`` ``policy.onnx`` from its program (:mod:`pathrl.export`; none
        without the onnx extra), in a forked child while the finish evaluates the full grid (:class:`ForkedWrite`;
        ``inline``: at :meth:`ForkedWrite.wait`). :meth:`commit_policy` after its ``wait``."""
        net = copy.deepcopy(policy_net).cpu().eval()
        return ForkedWrite(lambda: self._policy_files(net, onnx), self.policy_path, inline=inline)

    def _policy_files(self, net: torch.nn.Module, onnx: bool) -> None:
        program = self.stage_policy(net)
        if not onnx:
            return
        from pathrl.export import ONNX_NAME, start_export_onnx

        path = self.path / ONNX_NAME
        job = start_export_onnx(program, path, inline=True)  # in this process (the forked child's)
        if job is None:  # no onnx extra: no file
            return
        try:
            job.wait()
        except RunFault:
            raise
        except Exception as err:  # the exporter's error: one line naming the file
            raise RunFault(f"{path}: cannot write it ({one_line(err)[:300]})") from err


class ForkedWrite:
    """``write()`` (a part of a run's finish that writes files) in a forked child process, started now; its
    error at :meth:`wait`, a :class:`RunFault` (the child's own, or one naming ``path``).

    On Linux the child is forked (it inherits the imports and the objects ``write`` uses, and runs on the other
    core while this process goes on); elsewhere, inside a daemonic process (a ``multiprocessing.Pool`` worker may
    have no children), or with ``inline=True`` (a CUDA process must not fork), ``write`` runs in :meth:`wait`.
    :meth:`cancel` stops the child (a finish that fails leaves nothing running). The child ends with ``os._exit``:
    the parent's exit handlers (the MCAP log's close) never run in it.

    With ``prepare``, the child runs ``prepare()`` at once (the figure's imports, while this process
    evaluates the grid), then ``write(*args)`` with the arguments of :meth:`send` (pickled; sent from a thread,
    so that this process does not wait for ``prepare`` to end).
    """

    def __init__(self, write, path: Path, inline: bool = False, prepare=None) -> None:
        import multiprocessing as mp

        self.path = Path(path)
        self._write = write
        self._proc = self._conn = self._sender = None
        self._args: tuple | None = None if prepare is not None else ()
        if inline or "fork" not in mp.get_all_start_methods() or sys.platform == "darwin":
            return
        if mp.current_process().daemon:
            return
        ctx = mp.get_context("fork")
        for stream in (sys.stdout, sys.stderr):  # nothing buffered for the child to write again
            if stream is not None:
                stream.flush()
        self._conn, child_end = ctx.Pipe(duplex=prepare is not None)
        self._proc = ctx.Process(target=_forked_child, args=(write, child_end, prepare, self._conn), daemon=True)
        self._proc.start()
        child_end.close()
        self._write = None

    def send(self, *args) -> None:
        """``write``'s arguments, for a ForkedWrite made with ``prepare`` (once)."""
        if self._proc is None:
            self._args = args
            return
        data = pickle.dumps(args, protocol=pickle.HIGHEST_PROTOCOL)
        self._sender = threading.Thread(target=_send_bytes, args=(self._conn, data), daemon=True)
        self._sender.start()

    def wait(self) -> None:
        if self._proc is None:
            if self._write is not None:
                write, self._write = self._write, None
                if self._args is None:
                    raise RuntimeError("ForkedWrite.wait before send: write's arguments are missing")
                write(*self._args)
            return
        if self._sender is not None:
            self._sender.join()
            self._sender = None
        try:
            answer = self._conn.recv() if self._conn.poll(None) else (False, "no answer")
        except EOFError:
            answer = None
        finally:
            self._proc.join()
        code = self._proc.exitcode
        self._close()
        if answer is None and code != 0:
            answer = (False, f"the process ended with status {code}")
        if answer is not None:
            own, message = answer
            raise RunFault(message if own else f"{self.path}: cannot write it ({message[:300]})")

    def cancel(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        if self._sender is not None:  # its send ends with the child's end of the pipe
            self._sender.join()
            self._sender = None
        self._close()
        self._write = None

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._proc = None


def _send_bytes(conn, data: bytes) -> None:
    """:meth:`ForkedWrite.send`'s thread: ``data`` to the child (a child that has ended: its status at ``wait``)."""
    try:
        conn.send_bytes(data)
    except (OSError, ValueError):
        pass


def _forked_child(write, conn, prepare=None, parent_end=None) -> None:
    """:class:`ForkedWrite`'s child: ``prepare()`` and the arguments sent, ``write(*args)``, then its error to the
    parent (nothing on success). The parent's end of the pipe, inherited by the fork, is closed first: a parent
    killed before it sends the arguments (SIGKILL mid-grid) is an end of file here, and the child ends instead of
    waiting for ever (holding the run's console)."""
    if parent_end is not None:
        parent_end.close()
    answer = None
    try:
        args = ()
        if prepare is not None:
            prepare()
            args = pickle.loads(conn.recv_bytes())
        write(*args)
    except RunFault as err:
        answer = (True, one_line(err))
    except BaseException as err:  # noqa: BLE001 (one line for the parent's RunFault)
        answer = (False, one_line(err) or type(err).__name__)
    try:
        if answer is not None:
            conn.send(answer)
    finally:
        conn.close()


@contextlib.contextmanager
def _write_faults(path: Path, tmp: Path):
    """torch's writers report a full or read-only disk as a ``RuntimeError``: a :class:`RunFault` naming
    ``path`` (exit status 1, docs/errors.md), and the half-written temporary ``tmp`` removed."""
    try:
        yield
    except (OSError, RuntimeError) as err:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        detail = err.strerror if isinstance(err, OSError) and err.strerror else one_line(err)[:200]
        raise RunFault(f"{path}: cannot write it ({detail})") from err


def register_resolvers() -> None:
    """``${pathrl_run_dir:${resume},<new dir>}`` (``hydra.run.dir``): a ``resume=<run dir>`` continues in that
    directory, else a new one."""
    if not OmegaConf.has_resolver("pathrl_run_dir"):
        OmegaConf.register_resolver(
            "pathrl_run_dir", lambda resume, default: resume if resume and Path(resume).is_dir() else default
        )
    # hydra.output_subdir: a resumed run keeps its own .hydra/ (Hydra writes nothing into it)
    if not OmegaConf.has_resolver("pathrl_output_subdir"):
        OmegaConf.register_resolver("pathrl_output_subdir", lambda resume: None if resume else ".hydra")
