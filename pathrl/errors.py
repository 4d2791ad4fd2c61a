"""One error type for bad input, and the CLI wrapper that prints it in one line."""

from __future__ import annotations

import functools
import sys

__all__ = ["ConfigError", "one_line_errors"]


class ConfigError(ValueError):
    """Bad input: a config value, a start point, a run directory, a log file.

    The message names the key (or file) and the bad value, in one line.
    """


def one_line_errors(main):
    """Decorate a CLI entry point: a :class:`ConfigError` becomes ``error: ...`` on stderr, exit 2.

    Set ``PATHRL_TRACEBACK=1`` to see the traceback instead.
    """

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        import os

        try:
            return main(*args, **kwargs)
        except ConfigError as err:
            if os.environ.get("PATHRL_TRACEBACK"):
                raise
            print(f"error: {err}", file=sys.stderr)
            sys.exit(2)

    return wrapper
