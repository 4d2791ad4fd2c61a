"""Loading an exported policy (``policy.pt2``, ``torch.export``): the program and its module.

:meth:`pathrl.run_dir.RunDir.load_policy` reads a run's through :func:`load_policy`; the tools and the
numpy and C backends (:meth:`pathrl.scalar.NumpyPolicy.from_file`) read any path through these. A
missing, truncated or foreign file is a one-line :class:`~pathrl.errors.ConfigError`.

Examples:
    >>> load_policy("no/such/policy.pt2")
    Traceback (most recent call last):
    ...
    pathrl.errors.ConfigError: no/such/policy.pt2: cannot load the exported policy (no such file: FileNotFoundError)
"""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path

import torch

from pathrl.errors import ConfigError

__all__ = ["load_policy", "load_program"]


def load_policy(path: str | os.PathLike) -> torch.nn.Module:
    """An exported ``policy.pt2`` as a module (raw observation ``[N, 4]`` -> heading change ``[N, 1]`` rad), with
    :func:`load_program`'s one-line errors."""
    return load_program(path).module()


def load_program(path: str | os.PathLike) -> torch.export.ExportedProgram:
    """An exported ``policy.pt2`` as torch.export's ``ExportedProgram`` (its weights: ``.state_dict``); a missing,
    truncated or foreign file is a one-line :class:`ConfigError` (torch's own warning and traceback of the failed
    read are silenced)."""
    logger = logging.getLogger("torch.export")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return torch.export.load(str(path))
    except Exception as err:
        kind = "a truncated or damaged file" if Path(path).is_file() else "no such file"
        raise ConfigError(f"{path}: cannot load the exported policy ({kind}: {type(err).__name__})") from None
    finally:
        logger.setLevel(level)
