"""pathrl.replay.GatherTensorStorage against TorchRL's LazyTensorStorage: the same sampled batches."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from pathrl.replay import GatherTensorStorage


def _transitions(n: int, start: int = 0) -> TensorDict:
    i = torch.arange(start, start + n)
    return TensorDict(
        {
            "observation": torch.stack([i * 1.0, i * 2.0, -i * 1.0, i % 7 * 1.0], -1),
            "action": (i * 0.5).unsqueeze(-1),
            ("next", "observation"): torch.stack([i + 1.0, i * 2.0 + 2, -i - 1.0, i % 7 + 1.0], -1),
            ("next", "reward"): (i * -0.25).unsqueeze(-1),
            ("next", "done"): (i % 5 == 0).unsqueeze(-1),
            ("next", "terminated"): (i % 10 == 0).unsqueeze(-1),
        },
        [n],
    )


def _same(a: TensorDict, b: TensorDict) -> None:
    assert a.batch_size == b.batch_size and a.device == b.device
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    for key in b.keys(True, True):
        x, y = a.get(key), b.get(key)
        assert x.dtype == y.dtype and x.shape == y.shape and torch.equal(x, y), key
    assert a.get("next").batch_size == b.get("next").batch_size


def _pair(size: int):
    return (
        TensorDictReplayBuffer(storage=GatherTensorStorage(size), batch_size=32),
        TensorDictReplayBuffer(storage=LazyTensorStorage(size), batch_size=32),
    )


def test_sampled_batches_are_torchrl_batches_while_filling_and_after_wrapping():
    # the same transitions written in the same order, the same generator state before each sample: the same
    # batches (indices, every key), before the buffer is full and after the ring has wrapped over old rows
    ours, theirs = _pair(100)
    written = 0
    for chunk in (40, 30, 50, 70):  # 40, 70, full at 100 (wrapped by 20), wrapped again
        for rb in (ours, theirs):
            rb.extend(_transitions(chunk, written))
        written += chunk
        torch.manual_seed(chunk)
        a = ours.sample()
        torch.manual_seed(chunk)
        b = theirs.sample()
        _same(a, b)
        assert a["index"].max() < min(written, 100)
    # after wrapping, row 5 holds transition 205 (written 190 -> rows 0-89 rewritten by 100-189, then ...)
    row = ours.storage.get(torch.tensor([5]))
    assert row["action"].item() == theirs.storage.get(torch.tensor([5]))["action"].item()
    assert row["action"].item() == 0.5 * [t for t in range(written) if t % 100 == 5][-1]


@pytest.mark.parametrize("index", [torch.tensor([-1, 2]), torch.tensor([[0, 1], [2, 3]]), slice(0, 3), 4])
def test_other_indices_are_torchrl_get(index):
    ours, theirs = _pair(50)
    for rb in (ours, theirs):
        rb.extend(_transitions(10))
    _same(ours.storage.get(index), theirs.storage.get(index))


def test_an_index_past_the_filled_rows_is_an_error_as_in_torchrl():
    ours, theirs = _pair(50)
    for rb in (ours, theirs):
        rb.extend(_transitions(10))
    for rb in (ours, theirs):
        with pytest.raises(IndexError):
            rb.storage.get(torch.tensor([3, 10]))


def test_a_storage_loaded_from_a_state_dict_is_gathered_from_its_new_tensors():
    ours, theirs = _pair(50)
    ours.extend(_transitions(10))
    ours.storage.get(torch.tensor([1]))  # structure cached
    theirs.extend(_transitions(20, 1000))
    ours.storage.load_state_dict(theirs.storage.state_dict())
    idx = torch.tensor([0, 5, 19])
    _same(ours.storage.get(idx), theirs.storage.get(idx))
    assert ours.storage.get(idx)["action"].tolist() == [[500.0], [502.5], [509.5]]
