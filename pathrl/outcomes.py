"""Episode outcomes (SPEC section 3): their integer codes, names and one colour palette.

Every figure, log and table of pathrl takes its outcome names and colours from here.

Examples:
    >>> Outcome.name(Outcome.COLLISION), PALETTE["success"], rgba("timeout")[3]
    ('collision', '#2ca02c', 1.0)
"""

from __future__ import annotations

__all__ = ["Outcome", "NAMES", "OUTCOMES", "PALETTE", "rgba"]


class Outcome:
    """Integer outcome codes carried by the env (``0`` while an episode runs)."""

    RUNNING = 0
    SUCCESS = 1
    COLLISION = 2
    OUT_OF_BOUNDS = 3
    TIMEOUT = 4
    NAMES = ("running", "success", "collision", "out_of_bounds", "timeout")

    @classmethod
    def name(cls, code: int) -> str:
        return cls.NAMES[int(code)]

    @classmethod
    def code(cls, name: str) -> int:
        return cls.NAMES.index(name)


NAMES = Outcome.NAMES
OUTCOMES = NAMES[1:]  # the outcomes of a finished episode: success, collision, out_of_bounds, timeout

# one palette (matplotlib's tab10 colours) for every figure and the MCAP scene
PALETTE = {
    "running": "#7f7f7f",
    "success": "#2ca02c",
    "collision": "#d62728",
    "out_of_bounds": "#9467bd",
    "timeout": "#ff7f0e",
}


def rgba(name: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """``PALETTE[name]`` as an ``(r, g, b, a)`` tuple of floats in [0, 1]."""
    h = PALETTE[name].lstrip("#")
    return (int(h[0:2], 16) / 255.0, int(h[2:4], 16) / 255.0, int(h[4:6], 16) / 255.0, float(alpha))
