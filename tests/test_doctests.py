"""Every module's ``>>>`` examples run as doctests, one test per module of ``pathrl/`` and ``hydra_plugins/``.

The modules are listed from the files (nothing is imported at collection); each test imports its module,
runs every example that :class:`doctest.DocTestFinder` finds in it (``ELLIPSIS`` on), and checks that the
finder saw every ``>>>`` line of the file (an example in a place doctest does not look, e.g. inside a
function body or a decorated object whose ``__module__`` is elsewhere, would otherwise never run). A module
that needs an optional extra (``[dev]``'s stable-baselines3 and gymnasium, ``[onnx]``) is skipped when that
extra is not installed.
"""

from __future__ import annotations

import doctest
import importlib
import io
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the packages of the extras in pyproject's [project.optional-dependencies]
OPTIONAL = {"stable_baselines3", "gymnasium", "onnx", "onnxruntime", "onnxscript"}


def _modules() -> list[tuple[str, Path]]:
    """``(dotted name, file)`` of every module under pathrl/ and hydra_plugins/ (``__main__`` left out)."""
    out = []
    for top in ("pathrl", "hydra_plugins"):
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__main__":
                continue
            out.append((".".join(parts[:-1] if parts[-1] == "__init__" else parts), path))
    return out


MODULES = _modules()


def _prompts(path: Path) -> int:
    """The number of ``>>>`` lines in ``path`` that hold code (a ``>>> # comment`` is no example)."""
    lines = (line.strip() for line in path.read_text().splitlines())
    return sum(line.startswith(">>>") and not line[3:].strip().startswith("#") for line in lines)


def test_the_modules_with_examples():
    """The listing finds the modules (the count is checked so that a wrong root cannot pass silently)."""
    with_examples = {name for name, path in MODULES if _prompts(path)}
    assert {"pathrl.geometry", "pathrl.baselines.tangent_graph", "pathrl.mcap.writer"} <= with_examples
    assert len(with_examples) >= 18, sorted(with_examples)


@pytest.mark.parametrize("name,path", MODULES, ids=[name for name, _ in MODULES])
def test_examples(name: str, path: Path):
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name and e.name.split(".")[0] in OPTIONAL:
            pytest.skip(f"{name} needs {e.name} (an optional extra)")
        raise
    tests = doctest.DocTestFinder().find(module, name)
    found = sum(len(t.examples) for t in tests)
    assert found == _prompts(path), f"{path.name}: doctest finds {found} of its {_prompts(path)} examples"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    report = io.StringIO()
    for test in tests:
        runner.run(test, out=report.write)
    assert runner.failures == 0, report.getvalue()
