"""The package's import graph: its layers (:data:`LAYERS`), and no import from a lower layer up
to a higher one; no module imports another that imports it back, directly or through others;
whether the import stands at the top of the module or inside a function, or names its module
by a string (``importlib.import_module``, the package's lazy names); and every import inside a
function says on its line why it is there (a heavy optional module, or one the command line's
start-up must not load)."""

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


DYNAMIC = {"irb6_plan._native": "the optional C modules (_check, _csv17, _ik1, _topp): no Python module of the graph"}
"""The modules allowed an ``import_module`` whose module the graph cannot read, and why."""


def _string_names(arg: ast.expr, tables: dict[str, list[str]]) -> list[str] | None:
    """The module names an ``import_module`` argument spells: a constant, or an f-string around
    one lookup in a module-level dict of names (``f".{_LAZY[name]}"``: each of its values); None
    for anything else."""
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return [arg.value]
    if not isinstance(arg, ast.JoinedStr):
        return None
    looked = [v.value for v in arg.values if isinstance(v, ast.FormattedValue)]
    if len(looked) != 1 or not (isinstance(looked[0], ast.Subscript) and isinstance(looked[0].value, ast.Name)
                                and looked[0].value.id in tables):
        return None
    text = [v.value if isinstance(v, ast.Constant) else None for v in arg.values]
    k = text.index(None)
    head, tail = "".join(text[:k]), "".join(text[k + 1:])
    return [head + v + tail for v in tables[looked[0].value.id]]


def _string_targets(mods: dict[str, Path], here: str, tree: ast.Module) -> list[str]:
    """The package's modules that ``import_module`` calls in module ``here`` name by a string
    (:func:`_string_names`; a relative name is taken from ``here``'s package)."""
    tables = {t.id: [v.value for v in node.value.values if isinstance(v, ast.Constant) and isinstance(v.value, str)]
              for node in tree.body if isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict)
              for t in node.targets if isinstance(t, ast.Name)}
    package = here if mods[here].name == "__init__.py" else here.rpartition(".")[0]
    out = []
    for call in ast.walk(tree):
        if not (isinstance(call, ast.Call) and call.args
                and getattr(call.func, "id", getattr(call.func, "attr", None)) == "import_module"):
            continue
        names = _string_names(call.args[0], tables)
        assert names is not None or here in DYNAMIC, (
            f"{here}, line {call.lineno}: an import_module whose module the import graph cannot read")
        for name in names or ():
            full = package + name if name.startswith(".") else name
            if full in mods and full != here:
                out.append(full)
    return out


def import_graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        tree = _parsed(p)[1]
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[m].update(_targets(mods, m, node))
        graph[m].update(_string_targets(mods, m, tree))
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


LAYERS: tuple[tuple[str, frozenset[str]], ...] = (
    ("base", frozenset({"_version", "_native", "errors", "limit_quantities", "rotations", "params", "guards"})),
    ("kinematics", frozenset({"kinematics", "kinematics.arrays", "kinematics.constraint", "kinematics.forward",
                              "kinematics.inverse", "kinematics.nearest", "kinematics.reasons", "kinematics.singular",
                              "actuators", "urdf",
                              "paths", "pinocchio_model", "diagnose"})),
    ("records", frozenset({"task", "summary", "trajectory_columns", "trajectory", "setpoints"})),
    ("formats", frozenset({"formatting", "task_io", "trajectory_io", "setpoints_io"})),
    ("checks and report", frozenset({"feasibility", "report"})),
    ("stages", frozenset({"plan2", "plan2.afp", "plan2.aifp", "plan2.continuation", "plan2.generate", "plan2.mfp",
                          "strict",  # plan --strict's verdict: the servo stage's task timing
                          "plan2.segment", "plan2.table", "plan2.workspace", "servo", "servo.certificate",
                          "servo.path", "servo.smooth", "servo.timelaw", "servo.topp", "workcell", "study",
                          "study_batch", "study_plot", "dialog", "plots", "viewer", "viewer_server"})),
    ("command line", frozenset({"", "__main__", "cli", "bench", "commands", "commands.common", "commands.plan",
                                "commands.servo", "commands.study", "commands.dialog", "commands.demo",
                                "commands.view", "commands.plot", "commands.bench", "commands.examples",
                                "commands.init", "commands.ik", "commands.fk"})),
)
"""The package's layers, lowest first (module names without ``irb6_plan.``; "" the package
itself, whose lazy names reach every layer): a module imports only from its own layer or a
lower one. The records know nothing of their files, the formats nothing of the stages that
make the records, the stages nothing of the command line."""

def _layer_of() -> dict[str, int]:
    return {("irb6_plan." + m).rstrip("."): k for k, (_, mods) in enumerate(LAYERS) for m in mods}


def upward_imports(graph: dict[str, set[str]], layer: dict[str, int]) -> list[str]:
    """Each import that runs from a lower layer up to a higher one: ``"a -> b (records -> formats)"``."""
    return [f"{m} -> {t} ({LAYERS[layer[m]][0]} -> {LAYERS[layer[t]][0]})"
            for m in sorted(graph) for t in sorted(graph[m]) if layer[t] > layer[m]]


def test_every_module_has_one_layer():
    names = [m for _, mods in LAYERS for m in mods]
    assert len(names) == len(set(names))
    assert set(_layer_of()) == set(_modules())


def test_the_layer_check_finds_an_upward_import():
    layer = {"a": 0, "b": 1}
    assert upward_imports({"a": {"b"}, "b": set()}, layer) == [f"a -> b ({LAYERS[0][0]} -> {LAYERS[1][0]})"]
    assert upward_imports({"a": set(), "b": {"a"}}, layer) == []


def test_no_import_runs_from_a_lower_layer_up():
    assert upward_imports(import_graph(), _layer_of()) == []


def test_the_graph_sees_the_packages_lazy_names():
    graph = import_graph()
    assert {"irb6_plan.trajectory_io", "irb6_plan.plan2", "irb6_plan.actuators"} <= graph["irb6_plan"]
    source = "from importlib import import_module\nT = {'a': 'x'}\nimport_module(f'.{T[n]}', __name__)\n"
    mods = {"p": Path("p/__init__.py"), "p.x": Path("p/x.py")}
    assert _string_targets(mods, "p", ast.parse(source)) == ["p.x"]
