"""The package's import graph (docs/architecture.md): every ``pathrl`` module parsed with ``ast``, its imports at
module level and inside functions alike, and no cycle among them."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "pathrl"


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package (a package is its ``__init__.py``)."""
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _owner(name: str, known: dict[str, Path]) -> str | None:
    """The module that ``name`` (a module or a name in one) belongs to: its longest known prefix."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The pathrl modules ``name`` imports anywhere in its file (``from pathrl.x import y`` counts ``pathrl.x.y``
    when that is a module, else ``pathrl.x``; relative imports resolved). A submodule's implicit import of its
    parent package is not counted: a package that imports its submodules is not a cycle."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(_owner(a.name, known) for a in node.names if a.name.split(".")[0] == "pathrl")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "pathrl":
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                found.add(full if full in known else _owner(source, known))
    found.discard(None)
    found.discard(name)
    return found


def import_graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_parser_sees_every_kind_of_import(tmp_path):
    known = {n: tmp_path / "x.py" for n in ("pathrl", "pathrl.a", "pathrl.b", "pathrl.b.c", "pathrl.d", "pathrl.e")}
    src = tmp_path / "x.py"
    src.write_text(
        "import os\nimport pathrl.a\nfrom pathrl.b import c, helper\n"
        "def f():\n    from pathrl import d\n    from . import e\n    import numpy\n"
    )
    assert imports_of("pathrl.x", src, known) == {"pathrl.a", "pathrl.b.c", "pathrl.b", "pathrl.d", "pathrl.e"}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_covers_the_modules_that_were_in_a_cycle():
    graph = import_graph()
    assert {"pathrl.dynamics", "pathrl.metrics", "pathrl.program", "pathrl.plots", "pathrl.plan.planner"} <= set(graph)
    assert "pathrl.dynamics" in graph["pathrl.env"] and "pathrl.dynamics" in graph["pathrl.plan.planner"]
    assert "pathrl.metrics" in graph["pathrl.feasible_set"] and "pathrl.program" in graph["pathrl.scalar"]


def test_no_import_cycle():
    found = cycles(import_graph())
    assert not found, f"import cycles among pathrl modules: {found}"


def test_run_dir_draws_nothing():
    """RunDir reads and writes a run's files; figures are drawn by pathrl.plots (and pathrl.figures)."""
    drawing = {"pathrl.plots", "pathrl.figures", "pathrl.plan"}
    assert not import_graph()["pathrl.run_dir"] & drawing
    source = (ROOT / "run_dir.py").read_text()
    assert "matplotlib" not in source and "def plot" not in source


if __name__ == "__main__":  # the graph's summary: each module and the pathrl modules it imports
    g = import_graph()
    for name in sorted(g):
        print(f"{name} -> {', '.join(sorted(g[name])) or '-'}")
    print(f"{len(g)} modules, {sum(map(len, g.values()))} imports, cycles: {cycles(g) or 'none'}")
