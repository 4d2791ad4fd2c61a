"""The deterministic actor as ONNX (``policy.onnx``, beside ``policy.pt2``; SPEC section 9).

``policy.onnx`` has the same input and output as ``policy.pt2``: input ``obs``, a float32
``[N, 4]`` raw observation ``(x, y, phi_prev [rad], t [steps])`` with a dynamic batch
dimension ``N``; output ``action``, the ``[N, 1]`` heading change in rad, already within the
bound. It runs with onnxruntime alone (no PyTorch, no pathrl); README "Plan with onnxruntime
alone (no PyTorch)" shows the loop.

Needs the optional extra ``onnx`` (``pip install -e ".[onnx]"``: onnx, onnxruntime and
onnxscript, which ``torch.onnx.export`` uses). Exported with the ``torch.export``-based
exporter (``dynamo=True``, opset 20); the weights are stored inside the file.

Usage (what the training run's finish calls)::

    from pathrl.export import export_onnx
    export_onnx(agent.policy, run.path / "policy.onnx", missing_ok=True)
"""

from __future__ import annotations

import contextlib
import copy
import importlib.util
import io
import logging
import os
import warnings
from pathlib import Path

import torch

from pathrl.errors import ConfigError

__all__ = ["ONNX_NAME", "INPUT_NAME", "OUTPUT_NAME", "onnx_available", "export_onnx", "load_onnx"]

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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    net = copy.deepcopy(policy_net).cpu().eval()
    batch = torch.export.Dim("batch", min=1)
    tmp = path.with_name(f".{path.stem}.tmp.onnx")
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
                net,
                (torch.zeros(2, 4),),
                str(tmp),
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_shapes=({0: batch},),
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
    return path


def load_onnx(path: str | os.PathLike, threads: int | None = 1):
    """An onnxruntime ``InferenceSession`` of ``path`` on the CPU (``threads`` intra-op threads; None: its default).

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
        session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:  # onnxruntime's errors of a damaged or foreign file
        raise ConfigError(f"{path}: cannot load the ONNX policy ({type(err).__name__})") from None
    names = ([i.name for i in session.get_inputs()], [o.name for o in session.get_outputs()])
    if names != ([INPUT_NAME], [OUTPUT_NAME]):
        raise ConfigError(f"{path}: not a pathrl policy (inputs, outputs {names}; expected obs, action)")
    return session
