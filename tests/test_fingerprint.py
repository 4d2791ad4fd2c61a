"""The redesign of the training loop must not change results: stored fingerprints of runs.

``tests/data/fingerprints.json`` holds the outcome codes (``pathrl.outcomes``: 1 success,
2 collision, 3 out_of_bounds, 4 timeout) and steps of every start of ``feasible_set.json``,
recorded with the loop as it was before the redesign (``train()`` with closures, commit
a9d9f6b) for the commands stored beside them. The runs here must reproduce them exactly, with
the CPU build of torch 2.13.0 (docs/results.md, "The redesign changed no result"); the full
default run's result differs between kinds of CPU, and one is recorded for each kind seen.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pathrl.outcomes import Outcome
from pathrl.train import train

from conftest import PAPER_SCHEDULE, PAPER_SETTINGS, full_cfg, smoke_cfg

STORED = json.loads((Path(__file__).parent / "data" / "fingerprints.json").read_text())


def fingerprint(run: Path) -> tuple[str, list[int]]:
    fs = json.loads((run / "feasible_set.json").read_text())
    return "".join(str(Outcome.code(o)) for o in fs["outcomes"]), fs["steps"]


def test_the_paper_reward_smoke_run_is_unchanged(tmp_path):
    stored = STORED["paper_reward_smoke"]
    train(smoke_cfg("experiment=paper_reward", "seed=0"), tmp_path)
    outcomes, steps = fingerprint(tmp_path)
    assert outcomes == stored["outcomes"]
    assert steps == stored["steps"]


def test_the_td3_smoke_run_is_unchanged(td3_run):
    # td3_run is agent=td3 debug=smoke seed=0 on the paper's settings with wall-clock checkpoints that do not end
    # it early
    stored = STORED["td3_smoke"]
    outcomes, steps = fingerprint(td3_run[0])
    assert outcomes == stored["outcomes"]
    assert steps == stored["steps"]


@pytest.mark.slow
def test_the_default_run_is_unchanged(tmp_path):
    """The full command of the paper's DDPG on the settings of the paper overlays (the fingerprint's command), seed 0
    (about 4 minutes on 2 cores)."""
    import hashlib

    recorded = STORED["default_seed0"]["recorded"]
    train(full_cfg("agent=ddpg", *PAPER_SETTINGS, *PAPER_SCHEDULE, "seed=0", "logging.progress=false"), tmp_path)
    outcomes, steps = fingerprint(tmp_path)
    got = (hashlib.sha256(f"{outcomes}|{steps}".encode()).hexdigest(), outcomes.count("1"))
    # one result per kind of machine: the full run's larger matrix products round differently on another CPU
    # (the smoke runs above agree on every machine seen); a change of the code changes it on each
    assert got in [(r["sha256"], r["successes"]) for r in recorded], (
        f"{got} is none of the results recorded on "
        + "; ".join(r["machine"] for r in recorded)
        + f" (this CPU: {cpu_kind()}; a new kind of machine: record its result with the loop before the redesign,"
        " commit a9d9f6b, and add it to tests/data/fingerprints.json)"
    )


def cpu_kind() -> str:
    """The CPU's vendor and model name and torch's vector capability (what the rounding depends on)."""
    import platform

    import torch

    name = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            name = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), name)
    except OSError:
        pass
    return f"{name}, {torch.backends.cpu.get_cpu_capability()}"
