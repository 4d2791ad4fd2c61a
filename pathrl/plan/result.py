"""The result of a planning call: :class:`Plan` (numpy arrays, one entry per start), its table and JSON."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pathrl.outcomes import Outcome

__all__ = ["Plan"]


@dataclass
class Plan:
    """Paths planned from ``N`` starts (numpy arrays, one entry per start).

    Attributes:
        starts: ``[N, 2]``. headings0: ``[N]`` initial headings, rad.
        outcomes: ``success``, ``collision``, ``out_of_bounds`` or ``timeout`` per start
            (:mod:`pathrl.outcomes`); codes: the same as :class:`~pathrl.outcomes.Outcome` codes.
        steps: ``[N]`` steps flown (the step that ended the path included).
        lengths: ``[N]`` length flown up to the goal disc, NaN unless ``success``.
        optimum: ``[N]`` the exact shortest length to the goal disc (``inf``: no path; NaN: not computed).
        ratio: ``lengths / optimum``, NaN unless ``success`` (1 for a start already in the goal disc).
        paths: ``N`` arrays ``[steps + 1, 2]``, from the start to the last point flown.
        backend: ``torch``, ``onnx``, ``numpy`` or ``c``. max_steps: the episode limit used.
        decisions: policy calls of the batched loop (its time steps; ``numpy``, ``c``: of all the paths, each
            flown alone). seconds: the loop's wall time.
    """

    starts: np.ndarray
    headings0: np.ndarray
    outcomes: list[str]
    codes: np.ndarray
    steps: np.ndarray
    lengths: np.ndarray
    optimum: np.ndarray
    ratio: np.ndarray
    paths: list[np.ndarray] = field(repr=False)
    backend: str = "torch"
    max_steps: int = 0
    decisions: int = 0
    seconds: float = 0.0

    def __len__(self) -> int:
        return len(self.outcomes)

    @property
    def success(self) -> np.ndarray:
        return self.codes == Outcome.SUCCESS

    def to_json(self) -> dict:
        """A JSON-ready mapping (``null`` for NaN and ``inf``)."""

        def num(v) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "backend": self.backend,
            "max_steps": self.max_steps,
            "starts": self.starts.tolist(),
            "headings0": self.headings0.tolist(),
            "outcomes": list(self.outcomes),
            "codes": self.codes.tolist(),
            "steps": self.steps.tolist(),
            "lengths": [num(v) for v in self.lengths],
            "optimum": [num(v) for v in self.optimum],
            "ratio": [num(v) for v in self.ratio],
            "paths": [p.tolist() for p in self.paths],
            "decisions": self.decisions,
            "seconds": self.seconds,
        }

    def table(self) -> str:
        """One line per start: outcome, steps, length, optimum, ratio."""
        head = (
            ("start", 20),
            ("heading0", 9),
            ("outcome", 13),
            ("steps", 5),
            ("length", 9),
            ("optimum", 9),
            ("ratio", 7),
        )
        lines = [" ".join(name.rjust(width) for name, width in head)]
        for i in range(len(self)):
            x, y = self.starts[i]
            opt = self.optimum[i]
            lines.append(
                f"{f'[{x:g}, {y:g}]':>20} {math.degrees(self.headings0[i]):8.1f}d {self.outcomes[i]:>13} "
                f"{int(self.steps[i]):5d} {_fmt(self.lengths[i], '9.1f')} {_fmt(opt, '9.1f')} "
                f"{_fmt(self.ratio[i], '7.3f')}"
            )
        return "\n".join(lines)


def _fmt(v: float, spec: str) -> str:
    width = int(spec.split(".")[0])
    return format(v, spec) if math.isfinite(v) else ("-" if math.isnan(v) else "inf").rjust(width)
