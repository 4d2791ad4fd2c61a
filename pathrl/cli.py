"""One command-line convention for every pathrl tool: Hydra-style ``key=value``.

    python -m pathrl.evaluate run=logs/runs/<run> evaluation.grid=201
    python -m pathrl.inspect run=logs/runs/<run> episodes=3-5 plot=true
    python -m pathrl.figures paths run=logs/runs/<run>

A tool declares its own arguments (:class:`Arg`); every other ``a.b=value`` is a config
override, passed on when the tool takes overrides (``evaluate``, ``compare``, ``bench``) and
an error otherwise. A bare first word that is not ``key=value`` is the tool's positional
argument where it has one (``pathrl.inspect <run>``). The argparse spellings of earlier
versions (``--run X``, ``--episodes 5-2``, ``--plot``) still work and print a one-line
deprecation notice on stderr.

Examples:
    >>> args, rest = parse(["run=logs/x", "grid=5", "env.speed=30"], [Arg("run", str), Arg("grid", int, 3)],
    ...                    tool="demo", overrides=True)
    >>> args["run"], args["grid"], rest
    ('logs/x', 5, ['env.speed=30'])
    >>> parse(["--grid", "7"], [Arg("grid", int, 3)], tool="demo", warn=False)[0]
    {'grid': 7}
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pathrl.errors import ConfigError

__all__ = ["Arg", "parse", "boolean", "positive_int", "usage", "wants_help"]

_NO = object()


def positive_int(text: str) -> int:
    """a positive integer"""
    v = int(text)
    if v < 1:
        raise ValueError("")
    return v


def boolean(text: str) -> bool:
    """``true/false``, ``yes/no``, ``on/off``, ``1/0`` (any case)."""
    v = str(text).strip().lower()
    if v in ("true", "yes", "on", "1"):
        return True
    if v in ("false", "no", "off", "0"):
        return False
    raise ValueError(text)


_KINDS = {int: "an integer", float: "a number", boolean: "true or false", str: "a string"}


@dataclass(frozen=True)
class Arg:
    """One argument of a tool: ``name=value``, converted by ``type`` (``int``, ``float``, :func:`boolean`,
    ``str`` or any callable that raises ``ValueError``); ``default=_NO`` makes it required."""

    name: str
    type: Callable[[str], Any] = str
    default: Any = _NO
    help: str = ""

    @property
    def required(self) -> bool:
        return self.default is _NO

    def convert(self, text: str, tool: str) -> Any:
        try:
            return self.type(text)
        except (ValueError, TypeError) as err:
            kind = _KINDS.get(self.type, getattr(self.type, "__doc__", None) or "a valid value")
            detail = f" ({err})" if self.type not in _KINDS and str(err) and str(err) != text else ""
            raise ConfigError(f"{tool}: {self.name} must be {kind}, got {text!r}{detail}") from None


def usage(tool: str, args: Sequence[Arg], doc: str = "") -> str:
    lines = [doc.strip(), "", f"arguments of {tool} (key=value):"] if doc else [f"arguments of {tool} (key=value):"]
    for a in args:
        dflt = "required" if a.required else f"default {a.default!r}"
        lines.append(f"  {a.name:<14} {a.help} ({dflt})")
    return "\n".join(lines)


def _modernise(argv: Sequence[str], by_name: dict[str, Arg], tool: str, warn: bool) -> list[str]:
    """``--key value`` / ``--key=value`` / ``--flag`` -> ``key=value`` (with a deprecation notice)."""
    out: list[str] = []
    old: list[str] = []
    i = 0
    argv = list(argv)
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and len(a) > 2 and a not in ("--help",):
            key, eq, value = a[2:].partition("=")
            key = key.replace("-", "_")
            arg = by_name.get(key)
            if arg is None:
                raise ConfigError(f"{tool}: {a} is not an argument (arguments: {', '.join(by_name) or 'none'})")
            if not eq:
                if arg.type is boolean:
                    value = "true"
                elif i + 1 < len(argv):
                    i += 1
                    value = argv[i]
                else:
                    raise ConfigError(f"{tool}: {a} needs a value")
            out.append(f"{key}={value}")
            old.append(a if eq or arg.type is boolean else f"{a} {value}")
        else:
            out.append(a)
        i += 1
    if old and warn:
        new = " ".join(o for o in out if not o.startswith("-"))
        print(f"note: {tool}: the --option spelling is deprecated; write key=value ({new})", file=sys.stderr)
    return out


def parse(
    argv: Sequence[str],
    args: Sequence[Arg],
    tool: str,
    positional: str | None = None,
    overrides: bool = False,
    warn: bool = True,
) -> tuple[dict[str, Any], list[str]]:
    """Parse ``argv`` into ``({name: value}, [config overrides])``.

    Args:
        argv: the words after the tool's name.
        args: the tool's own arguments.
        tool: its name, for the error messages (``pathrl.inspect``).
        positional: the argument a bare first word stands for (e.g. ``run``), or None.
        overrides: whether other ``a.b=value`` words are config overrides (else an error).
        warn: print the deprecation notice for ``--option`` spellings.

    Raises:
        ConfigError: an unknown or repeated argument, a missing required one, a value of the wrong type.
    """
    by_name = {a.name: a for a in args}
    words = _modernise(argv, by_name, tool, warn)
    values: dict[str, Any] = {}
    rest: list[str] = []
    for j, w in enumerate(words):
        if "=" not in w:
            if j == 0 and positional is not None and positional not in values:
                values[positional] = by_name[positional].convert(w, tool)
                continue
            raise ConfigError(f"{tool}: {w!r} is not key=value")
        key, value = w.split("=", 1)
        if key in by_name:
            if key in values:
                raise ConfigError(f"{tool}: {key} is given twice")
            values[key] = by_name[key].convert(value, tool)
        elif overrides:
            rest.append(w)
        else:
            raise ConfigError(f"{tool}: {key} is not an argument (arguments: {', '.join(by_name) or 'none'})")
    for a in args:
        if a.name not in values:
            if a.required:
                raise ConfigError(f"{tool}: {a.name}=... is required")
            values[a.name] = a.default
    return values, rest


def wants_help(argv: Sequence[str]) -> bool:
    return any(a in ("-h", "--help", "help") for a in argv[:1]) or any(a in ("-h", "--help") for a in argv)
