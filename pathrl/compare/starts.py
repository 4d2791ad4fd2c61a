"""The starts every method of :mod:`pathrl.compare` flies from (SPEC section 8)."""

from __future__ import annotations

from collections.abc import Sequence

import torch

__all__ = ["EXTRA_STARTS", "random_starts"]

EXTRA_STARTS = ((400.0, 400.0),)  # the paper's specialised start


def random_starts(scenario, n: int, seed: int = 0, extra: Sequence[Sequence[float]] = EXTRA_STARTS) -> torch.Tensor:
    """``n`` starts uniform in ``scenario.start_region`` outside every zone, then ``extra``; ``[n + E, 2]``.

    Drawn with ``torch.Generator().manual_seed(seed)`` by
    :meth:`~pathrl.scenario.Scenario.sample_free_starts` in rounds of ``max(n, 16)`` candidates,
    so the same scenario and seed give the same starts. ``extra`` points inside a zone or outside
    the world are dropped.
    """
    g = torch.Generator().manual_seed(int(seed))
    (x0, x1), (y0, y1) = scenario.start_region
    lo, hi = torch.tensor([x0, y0]), torch.tensor([x1, y1])
    # the box's size in float32 arithmetic and a fixed round size: the draws these starts always had
    out = scenario.sample_free_starts(n, g, box=(lo, hi - lo), round_size=max(n, 16))
    if extra:
        e = torch.tensor([list(p) for p in extra], dtype=torch.float32).reshape(-1, 2)
        e = e[~scenario.inside_zone(e) & scenario.inside_world(e)]
        out = torch.cat((out, e))
    return out
