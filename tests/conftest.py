"""Shared test set-up: one compose helper and the session's smoke runs (each trained once per suite).

``smoke_cfg(*overrides)`` composes the real config (``conf/``) shrunk by ``debug=smoke``, as
``python -m pathrl.train debug=smoke OVERRIDES`` would; MCAP logging stays on, as it is by default.
"""

from __future__ import annotations

import pytest
import torch

from pathrl.config import compose

# The tests use small batches; one thread is faster than two on the shared 2-core machine.
torch.set_num_threads(1)


def smoke_cfg(*overrides: str):
    """The root config with ``debug=smoke`` and ``overrides`` (a new DictConfig each call)."""
    return compose(["debug=smoke", *overrides])


def full_cfg(*overrides: str):
    """The root config as the default command composes it, with ``overrides``."""
    return compose(list(overrides))


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """``python -m pathrl.train debug=smoke`` (seed 0, MCAP on), trained once: ``(run dir, feasible_area)``."""
    from pathrl.train import train

    run = tmp_path_factory.mktemp("smoke")
    area = train(smoke_cfg(), run)
    return run, area


@pytest.fixture(scope="session")
def td3_run(tmp_path_factory):
    """``agent=td3 debug=smoke`` on the inputs, reward and model selection of ``experiment=previous_default`` (its
    stored fingerprint was recorded with them), with a wall-clock checkpoint early in the run and one after its end."""
    from pathrl.train import train

    run = tmp_path_factory.mktemp("td3")
    cfg = smoke_cfg("experiment=previous_default", "agent=td3", "evaluation.checkpoint_minutes=[0.001,100]")
    area = train(cfg, run)
    return run, area
