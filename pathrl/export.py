"""The deterministic actor as ONNX (``policy.onnx``, beside ``policy.pt2``; SPEC section 9).

``policy.onnx`` has the same input and output as ``policy.pt2``: input ``obs``, a float32
``[N, 4]`` raw observation ``(x, y, phi_prev [rad], t [steps])`` with a dynamic batch
dimension ``N``; output ``action``, the ``[N, 1]`` heading change in rad, already within the
bound. It runs with onnxruntime alone (no PyTorch, no pathrl); README "Plan with onnxruntime
alone (no PyTorch)" shows the loop.

Needs the optional extra ``onnx`` (``pip install -e ".[onnx]"``: onnx, onnxruntime and
onnxscript, which ``torch.onnx.export`` uses). Exported with the ``torch.export``-based
exporter (``dynamo=True``, opset 20); the weights are stored inside the file.

Usage::

    from pathrl.export import export_onnx
    export_onnx(agent.policy, run.path / "policy.onnx", missing_ok=True)

A training run's finish exports from its ``policy.pt2`` program in a second process instead
(:func:`start_export_onnx`), while it evaluates the full grid. A program of a
:class:`~pathrl.agents.PolicyNet` is translated by :mod:`pathrl.onnx_program` (milliseconds); another
(the any-map policy's) by ``torch.onnx``, whose imports and translation take ~5 s of one core
(docs/results.md, "The finish after training"). ``python -m pathrl.export run=<run>`` writes a finished
run's ``policy.onnx`` later.
"""

from __future__ import annotations

import contextlib
import copy
import importlib.util
import io
import logging
import os
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from pathrl.errors import ConfigError, RunFault, check_writable, one_line, one_line_errors

if TYPE_CHECKING:
    import torch  # imported where it is used: python -m pathrl.export checks its arguments without it

__all__ = [
    "ONNX_NAME",
    "INPUT_NAME",
    "OUTPUT_NAME",
    "onnx_available",
    "export_onnx",
    "export_program_onnx",
    "start_export_onnx",
    "OnnxExport",
    "load_onnx",
]

ONNX_NAME = "policy.onnx"
INPUT_NAME = "obs"
OUTPUT_NAME = "action"
_NEEDED = ("onnx", "onnxscript", "onnxruntime")


_QUIET_LOGGERS = ("torch.onnx", "onnxscript", "onnx_ir")


def onnx_available() -> bool:
    """Whether the optional extra ``onnx`` is installed (onnx, onnxscript and onnxruntime)."""
    return all(importlib.util.find_spec(name) is not None for name in _NEEDED)


def export_onnx(policy_net: torch.nn.Module, path: str | os.PathLike, *, missing_ok: bool = False) -> Path | None:
    """Write ``policy_net`` (raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad) to ``path`` as ONNX.

    The file is written through a temporary file and renamed, so a kill never leaves a half-written
    ``policy.onnx``. The network is copied and put in eval mode; ``policy_net`` itself is unchanged.

    Args:
        policy_net: the deterministic actor (a ``PolicyNet``, or any module of that signature).
        path: the output file (a run's ``policy.onnx``).
        missing_ok: without the ``onnx`` extra, return None instead of raising.

    Returns:
        ``path``, or None when the extra is missing and ``missing_ok``.

    Raises:
        ConfigError: the ``onnx`` extra is not installed (and not ``missing_ok``).
    """
    if not onnx_available():
        if missing_ok:
            return None
        raise ConfigError(f'{path}: exporting ONNX needs the onnx extra (pip install -e ".[onnx]")')
    import torch

    path = Path(path)
    net = copy.deepcopy(policy_net).cpu().eval()
    _write(net, path, ({0: torch.export.Dim("batch", min=1)},))
    return path


def export_program_onnx(program_path: str | os.PathLike, path: str | os.PathLike) -> Path:
    """``policy.onnx`` from an exported ``policy.pt2`` program (its dynamic batch dimension kept): the actions of
    :func:`export_onnx` of the actor it was exported from. What ``python -m pathrl.export run=<run>`` runs.

    Raises:
        ConfigError: no such program file, a damaged one, or the ``onnx`` extra is not installed.
    """
    if not Path(program_path).is_file():
        raise ConfigError(f"{program_path}: no such program (a run's policy.pt2)")
    if not onnx_available():
        raise ConfigError(f'{path}: exporting ONNX needs the onnx extra (pip install -e ".[onnx]")')
    from pathrl.program import load_program  # a truncated or foreign file: one line naming it

    path = Path(path)
    _write(load_program(program_path), path, None)
    return path


def _width(model) -> int:
    """The observation's width of a policy or a program: 4, or an any-map policy's ``obs_dim`` (pathrl.anymap)."""
    example = getattr(model, "example_inputs", None)
    if getattr(model, "obs_dim", None):
        return int(model.obs_dim)
    return int(example[0][0].shape[-1]) if example and example[0] else 4


def _write(model, path: Path, dynamic_shapes) -> None:
    """``torch.onnx.export`` of a module (with ``dynamic_shapes``) or an ``ExportedProgram`` (None: its own)
    to ``path``, through a temporary file renamed at the end, the exporter's output silenced. A program whose
    operators :func:`pathrl.onnx_program.program_onnx_bytes` knows (a :class:`~pathrl.agents.PolicyNet`'s) is
    written by it instead: the same nodes, in milliseconds, without the exporter's imports."""
    import torch

    from pathrl.onnx_program import program_onnx_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.onnx")
    data = program_onnx_bytes(model, INPUT_NAME, OUTPUT_NAME) if dynamic_shapes is None else None
    if data is not None:
        try:
            tmp.write_bytes(data)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        tmp.replace(path)
        return
    # the exporter prints its progress on stdout and logs the operators it skips (torchvision's) as
    # warnings, and its optimiser (onnxscript, onnx_ir) logs each pass at INFO (50 lines in a run's
    # train.log under Hydra); a training run's log needs none of them
    logs = [logging.getLogger(name) for name in _QUIET_LOGGERS]
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            # torch's own deprecation inside the exporter (a pytree LeafSpec check), not pathrl's to fix
            warnings.filterwarnings("ignore", message=".*LeafSpec.*", category=FutureWarning)
            torch.onnx.export(
                model,
                (torch.zeros(2, _width(model)),),
                str(tmp),
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_shapes=dynamic_shapes,
                dynamo=True,
                external_data=False,
                verbose=False,
            )
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        for log, level in zip(logs, levels):
            log.setLevel(level)
    tmp.replace(path)


class OnnxExport:
    """:func:`export_program_onnx`'s work started now, its result at :meth:`wait` (:func:`start_export_onnx`).

    On Linux, in a forked child process, which inherits the training process's imports (torch.export, Dynamo:
    the exporter's own imports and translation then take ~5 s of the other core) and runs while the
    finish evaluates the full grid; elsewhere, inside a daemonic process (a ``multiprocessing.Pool`` worker may
    have no children), or with ``inline=True``, the export runs in :meth:`wait`.
    :meth:`wait` returns the output path or raises a :class:`RunFault` naming it, with the child's error in
    one line; :meth:`cancel` stops the child (a finish that fails leaves no export running). The child
    ends with ``os._exit``: the parent's exit handlers (the MCAP log's close) never run in it.
    """

    def __init__(self, program, path: Path, inline: bool = False) -> None:
        import multiprocessing as mp

        self.path = Path(path)
        self._program = program
        self._proc = self._conn = None
        if inline or "fork" not in mp.get_all_start_methods() or sys.platform == "darwin":
            return
        if mp.current_process().daemon:  # a daemonic process (a multiprocessing.Pool worker) may not have children
            return
        ctx = mp.get_context("fork")
        for stream in (sys.stdout, sys.stderr):  # the child flushes them at its end: nothing buffered to repeat
            if stream is not None:
                stream.flush()
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_export_child, args=(program, self.path, child_end), daemon=True)
        self._proc.start()
        child_end.close()
        self._program = None

    def wait(self) -> Path:
        if self._proc is None:
            if self._program is not None:
                _write(self._program, self.path, None)
                self._program = None
            return self.path
        try:
            error = self._conn.recv() if self._conn.poll(None) else "no answer"
        except EOFError:
            error = None
        finally:
            self._proc.join()
        code = self._proc.exitcode
        self._close()
        if error is None and code != 0:
            error = f"the export process ended with status {code}"
        if error is not None:
            raise RunFault(f"{self.path}: cannot write it ({str(error)[:300]})")
        return self.path

    def cancel(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        self._close()
        self._program = None

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._proc = None


def _export_child(program, path: Path, conn) -> None:
    """The forked child of :class:`OnnxExport`: the export, then its error (or None, on success) to the parent."""
    import torch

    error = None
    try:
        torch.set_num_threads(1)
        _write(program, path, None)
    except BaseException as err:  # noqa: BLE001 (one line for the parent's RunFault)
        error = one_line(err) or type(err).__name__
    try:
        if error is not None:
            conn.send(error)
    finally:
        conn.close()


def start_export_onnx(program, path: str | os.PathLike, inline: bool = False) -> OnnxExport | None:
    """The ONNX file of ``program`` (an ``ExportedProgram``, e.g. :meth:`pathrl.run_dir.RunDir.stage_policy`'s)
    written to ``path``, started now (:class:`OnnxExport`); None without the onnx extra (no file)."""
    if not onnx_available():
        return None
    return OnnxExport(program, Path(path), inline=inline)


def load_onnx(path: str | os.PathLike, threads: int | None = 1):
    """``path`` loaded in onnxruntime on the CPU, ready to ``run`` (``threads`` intra-op threads; None: its default).

    With more than one thread (or None) the pool's threads do not spin between runs.

    Raises:
        ConfigError: no such file, onnxruntime not installed, or not a policy (input ``obs``, output ``action``).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such ONNX policy (pathrl.export.export_onnx writes it)")
    try:
        import onnxruntime as ort
    except ImportError:
        raise ConfigError(f'{path}: running ONNX needs onnxruntime (pip install -e ".[onnx]")') from None
    options = ort.SessionOptions()
    if threads is not None:
        options.intra_op_num_threads = int(threads)
        options.inter_op_num_threads = 1
    if threads != 1:
        # onnxruntime's pool threads spin between runs by default; in a rollout the torch steps between two runs
        # then compete with them for the cores (2 threads took twice 1 thread's time: docs/results.md)
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        model = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:  # onnxruntime's errors of a damaged or foreign file
        raise ConfigError(f"{path}: cannot load the ONNX policy ({type(err).__name__})") from None
    names = ([i.name for i in model.get_inputs()], [o.name for o in model.get_outputs()])
    if names != ([INPUT_NAME], [OUTPUT_NAME]):
        raise ConfigError(f"{path}: not a pathrl policy (inputs, outputs {names}; expected obs, action)")
    return model


@one_line_errors
def main(argv: list[str] | None = None) -> None:
    """``python -m pathrl.export run=<run> [out=<file>]``: the run's ``policy.onnx`` (or ``out``) from its
    ``policy.pt2``, e.g. for a run trained with ``logging.onnx=false`` or before the onnx extra was installed."""
    from pathrl.cli import Arg, parse, wants_help

    argv = list(sys.argv[1:] if argv is None else argv)
    spec = (
        Arg("run", str, help="the run directory"),
        Arg("out", str, None, help="the ONNX file (default: in the run)"),
    )
    if wants_help(argv):
        print(main.__doc__)
        return
    if not argv:
        raise ConfigError("pathrl.export: run=... is required (python -m pathrl.export --help shows the arguments)")
    args, _ = parse(argv, spec, tool="pathrl.export")
    run = Path(args["run"])
    if not run.is_dir():
        raise ConfigError(f"run={run}: {'a file, not a' if run.exists() else 'no such'} run directory")
    out = Path(args["out"] or run / ONNX_NAME)
    if out.is_dir():
        raise ConfigError(f"out={out}: a directory, not the ONNX file to write")
    if not (run / "policy.pt2").is_file():  # before the exporter's imports
        raise ConfigError(f"{run / 'policy.pt2'}: no such program (a run's policy.pt2)")
    if not onnx_available():
        raise ConfigError(f'{out}: exporting ONNX needs the onnx extra (pip install -e ".[onnx]")')
    from pathrl.lock import lock_inside, release_run

    locked = lock_inside(run, out)  # the ONNX file in the run: one writer (pathrl.lock), refused before any write
    try:
        try:
            check_writable(out.parent, "out")  # a RunFault (exit 1) before the program is loaded and exported
        except RunFault as err:  # named by the file given, out=<file>, not by its directory
            raise RunFault(str(err).replace(f"out={out.parent}:", f"out={out}:", 1)) from None
        import torch

        torch.set_num_threads(1)
        out = export_program_onnx(run / "policy.pt2", out)
    finally:
        if locked is not None:
            release_run(locked, remove=True)
    print(f"-> {out}")


if __name__ == "__main__":
    main()
