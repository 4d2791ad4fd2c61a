"""The replay buffer's storage: TorchRL's ``LazyTensorStorage`` with a direct gather for a sampled batch.

``LazyTensorStorage.get`` of a sampled index indexes its TensorDict twice while the storage is not full (the
filled rows ``[:len]``, then the index), each a walk over every entry of the TensorDict: 0.45-0.58 ms a sample of
128-256 transitions on a loaded 2-core CPU, where the gather below takes 0.26-0.37 ms, of a 9.5-11 ms update
(``benchmarks/update_parts.py``). :class:`GatherTensorStorage`
gathers each stored tensor with one ``torch.index_select`` instead and builds the batch's TensorDict from them:
the same keys, values, dtypes, batch size and device (tests/test_replay.py). Anything else (a slice, an int, a
negative or out-of-range index, an index on an accelerator, a storage of other than plain tensors) is TorchRL's
own ``get``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage

__all__ = ["GatherTensorStorage"]


class GatherTensorStorage(LazyTensorStorage):
    """``LazyTensorStorage`` whose ``get`` of a 1-D integer index tensor is one ``index_select`` per stored tensor.

    The stored tensors are found once per storage TensorDict (``LazyTensorStorage`` allocates them at its first
    write and writes into them in place afterwards).

    Examples:
        >>> from tensordict import TensorDict
        >>> s = GatherTensorStorage(10)
        >>> s.set(torch.arange(4), TensorDict({"a": torch.arange(4.0), ("n", "b"): torch.ones(4, 2)}, [4]))
        >>> s.get(torch.tensor([3, 0]))["a"].tolist(), s.get(torch.tensor([3, 0]))["n", "b"].shape
        ([3.0, 0.0], torch.Size([2, 2]))
    """

    _tree = None  # (the storage TensorDict, its structure: [(key, tensor | subtree)], batch dims after the first)

    @staticmethod
    def _structure(td) -> list | None:
        entries = []
        for key, value in td.items():
            if type(value) is TensorDict:
                sub = GatherTensorStorage._structure(value)
                if sub is None:
                    return None
                entries.append((key, (sub, value.batch_size[1:])))
            elif type(value) is torch.Tensor:
                entries.append((key, value))
            else:  # non-tensor data, lazy stacks, tensorclasses: TorchRL's own get
                return None
        return entries

    def _gather(self, entries, index: torch.Tensor, batch: torch.Size, device) -> TensorDict:
        out = {}
        for key, value in entries:
            if isinstance(value, tuple):
                sub, rest = value
                out[key] = self._gather(sub, index, torch.Size((*batch, *rest)), device)
            else:
                out[key] = torch.index_select(value, 0, index)
        return TensorDict(out, batch_size=batch, device=device)

    def get(self, index):
        storage = getattr(self, "_storage", None)
        if (
            not isinstance(index, torch.Tensor)
            or index.dim() != 1
            or index.dtype not in (torch.int64, torch.int32)
            or not self.initialized
            or type(storage) is not TensorDict
            or storage.batch_dims != 1
            or index.device.type != "cpu"  # the bounds check below would wait for an accelerator every sample
        ):
            return super().get(index)
        if self._tree is None or self._tree[0] is not storage:
            self._tree = (storage, self._structure(storage))
        entries = self._tree[1]
        n = self._len_along_dim0 if not self._is_full else storage.shape[0]
        if entries is None or index.numel() == 0:
            return super().get(index)
        lo, hi = torch.aminmax(index)
        if int(lo) < 0 or int(hi) >= n:  # TorchRL's get: negative indices from the end of the filled rows, errors
            return super().get(index)
        return self._gather(entries, index, torch.Size((index.shape[0],)), storage.device)
