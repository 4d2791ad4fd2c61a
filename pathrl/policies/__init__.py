"""Policies shipped inside the package, planned with no run of the user's own.

``any_map/``: the policy of ``python -m pathrl.train experiment=any_map`` (seed 0; docs/anymap.md), a policy
for every map: ``policy.pt2`` and ``policy.onnx`` (the ``[N, 30]`` observation, map included -> the heading
change), ``config.yaml`` (the run's resolved config, ``.hydra/config.yaml``) and ``source.txt`` (the command
and commit that made it). ``python -m pathrl.plan scenario=<a map> start=[x, y]`` and
``pathrl.anymap.planning.map_planner(None, scenario)`` plan with it.
"""

from __future__ import annotations

from pathlib import Path

from pathrl.run_dir import RunDir

__all__ = ["ANY_MAP", "ShippedRun", "any_map_run"]

ANY_MAP = Path(__file__).resolve().parent / "any_map"


class ShippedRun(RunDir):
    """A shipped policy's directory read as a finished run: ``config.yaml`` in place of ``.hydra/config.yaml``
    (the package holds no hidden directory), ``policy.pt2`` and ``policy.onnx``."""

    @property
    def config_path(self) -> Path:
        return self.path / "config.yaml"


def any_map_run() -> ShippedRun:
    """The shipped any-map policy (``pathrl/policies/any_map``) as a finished run."""
    return ShippedRun(ANY_MAP)
