"""The planner's four backends: where the policy comes from and how the paths are flown.

* ``torch``: the run's ``policy.pt2`` (:func:`pathrl.program.load_policy`), the batched loop;
* ``onnx``: its ``policy.onnx`` in onnxruntime (:func:`pathrl.export.load_onnx`, :func:`onnx_policy`), the
  batched loop;
* ``numpy``: ``policy.pt2``'s weights in numpy (:class:`pathrl.scalar.NumpyPolicy`), each path flown alone
  in Python scalars (:func:`pathrl.scalar.fly_one`);
* ``c``: the same in C (:class:`pathrl.native.NativePolicy`, compiled on first use).

Examples:
    >>> BACKENDS, ONE_BY_ONE
    (('torch', 'onnx', 'numpy', 'c'), ('numpy', 'c'))
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from pathrl.errors import ConfigError

__all__ = ["BACKENDS", "ONE_BY_ONE", "check_backend", "load_backend_policy", "onnx_policy"]

BACKENDS = ("torch", "onnx", "numpy", "c")
ONE_BY_ONE = ("numpy", "c")  # each start flown alone (Planner.rollout_one_by_one)


def check_backend(backend: str) -> str:
    """``backend`` when it is one of :data:`BACKENDS`, else a :class:`ConfigError` naming ``backend``."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return backend


def load_backend_policy(run, backend: str, threads: int | None = 1):
    """The policy of the finished run ``run`` (a :class:`~pathrl.run_dir.RunDir`) for ``backend``: a callable
    on ``[N, 4]`` tensors (``torch``, ``onnx``: ``threads`` intra-op threads), a
    :class:`~pathrl.scalar.NumpyPolicy` (``numpy``) or a :class:`~pathrl.native.NativePolicy` (``c``)."""
    check_backend(backend)
    if backend == "torch":
        return run.load_policy()
    if backend == "numpy":
        from pathrl.scalar import NumpyPolicy

        return NumpyPolicy.from_file(run.policy_path)
    if backend == "c":
        from pathrl.native import NativePolicy

        return NativePolicy.from_file(run.policy_path)
    from pathrl.export import ONNX_NAME, load_onnx

    return onnx_policy(load_onnx(run.path / ONNX_NAME, threads=threads))


def onnx_policy(model) -> Callable[[torch.Tensor], torch.Tensor]:
    """``policy.onnx`` loaded in onnxruntime (:func:`pathrl.export.load_onnx`) as a policy on tensors."""
    from pathrl.export import INPUT_NAME, OUTPUT_NAME

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(model.run([OUTPUT_NAME], {INPUT_NAME: obs.numpy()})[0])

    return policy
