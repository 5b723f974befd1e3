"""The package's import graph: no module imports another that imports it back, directly or
through others, whether the import stands at the top of the module or inside a function; and
every import inside a function says on its line why it is there (a heavy optional module, or
one the command line's start-up must not load)."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import irb6_plan

PACKAGE = Path(irb6_plan.__file__).parent


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = p.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _targets(mods: dict[str, Path], here: str, node: ast.AST) -> list[str]:
    """The package's modules an import statement in module ``here`` names."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = here.split(".") if mods[here].name == "__init__.py" else here.split(".")[:-1]
        if node.level:
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        names = [f"{target}.{a.name}" if f"{target}.{a.name}" in mods else target for a in node.names]
    out = []
    for t in names:
        while t and t not in mods:
            t = t.rpartition(".")[0]
        if t and t != here:
            out.append(t)
    return out


@functools.cache
def _parsed(path: Path) -> tuple[str, ast.Module]:
    """A module's text and syntax tree, read once for all the tests here."""
    text = path.read_text(encoding="utf-8")
    return text, ast.parse(text)


def import_graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for node in ast.walk(_parsed(p)[1]):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[m].update(_targets(mods, m, node))
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_imports_inside_functions():
    graph = import_graph()
    assert "irb6_plan.kinematics.forward" in graph["irb6_plan.kinematics.inverse"]
    assert len(graph) > 30


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def imports_inside_functions(source: str, tree: ast.Module | None = None) -> list[tuple[int, str]]:
    """(line, text) of each import statement inside a function of ``source`` (parsed: ``tree``),
    once each."""
    lines = source.splitlines()
    found: dict[int, str] = {}
    for fn in ast.walk(ast.parse(source) if tree is None else tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    found[node.lineno] = lines[node.lineno - 1]
    return sorted(found.items())


def uncommented(source: str, tree: ast.Module | None = None) -> list[int]:
    """The lines of the imports inside functions that carry no comment on their (first) line."""
    return [n for n, text in imports_inside_functions(source, tree) if "#" not in text]


def test_the_comment_check_tells_a_bare_import_from_a_commented_one():
    source = ("import os\n\n\ndef f():\n    import json\n    from . import x  # x: heavy, only f needs it\n\n\n"
              "class C:\n    def m(self):\n        def g():\n            from .y import (\n                z,\n"
              "            )\n")
    assert uncommented(source) == [5, 12]
    assert [n for n, _ in imports_inside_functions(source)] == [5, 6, 12]


def test_every_import_inside_a_function_says_why():
    bare = [f"{p.relative_to(PACKAGE.parent)}:{n}" for p in sorted(PACKAGE.rglob("*.py"))
            for n in uncommented(*_parsed(p))]
    assert bare == [], "imports inside functions without a comment on their line: " + ", ".join(bare)
