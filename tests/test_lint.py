"""The linter can fail the build: ruff with the settings of pyproject.toml, and no function in src/
(Python or C) longer than MAX_FUNCTION_LINES."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_ruff_is_clean():
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    r = subprocess.run([ruff, "check", "src", "tests", "benchmarks"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


#: The longest a function in src/ may be, in lines from its signature (or first decorator) to its end.
MAX_FUNCTION_LINES = 60


def _python_function_lengths(path: Path):
    import ast

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            yield node.name, node.end_lineno - first + 1


_C_TOKEN = re.compile(r'/\*.*?\*/|//[^\n]*|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'|[{};]', re.S)


def c_function_lengths(text: str):
    """(name, lines) of each function defined in C source ``text``: a brace at depth 0 whose head
    (the text since the last ';' or '}' at depth 0) holds '(' and no '=' (not an initialiser);
    its lines run from the head's first line to the closing brace. Comments and literals are skipped."""
    depth, head_at, found = 0, 0, []
    start = name = None
    for tok in _C_TOKEN.finditer(text):
        t = tok.group()
        if t in (";", "}") and depth == 0:
            head_at = tok.end()
        elif t == "{":
            if depth == 0:
                head = _C_TOKEN.sub(" ", text[head_at:tok.start()]).strip()
                is_function = "(" in head and "=" not in head
                head_lines = [ln for ln in head.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
                if is_function and head_lines:
                    name = re.findall(r"(\w+)\s*\(", head)[0]
                    start = text.count("\n", 0, text.index(head_lines[0].strip(), head_at)) + 1
                else:
                    start = None
            depth += 1
        elif t == "}":
            depth -= 1
            if depth == 0:
                if start is not None:
                    found.append((name, text.count("\n", 0, tok.start()) + 1 - start + 1))
                head_at = tok.end()
    return found


def test_c_function_lengths_are_counted():
    src = "#define X 1\nstatic const int t[2] = {\n1, 2,\n};\n/* f() { */\nstatic int f(int a)\n{\n"
    src += "    if (a) {\n        return '}';\n    }\n    return 0;\n}\n"
    assert c_function_lengths(src) == [("f", 7)]


def test_no_function_in_src_is_longer_than_the_limit():
    long = []
    for path in sorted((ROOT / "src").rglob("*.py")):
        long += [f"{path.relative_to(ROOT)}: {n} {k} lines" for n, k in _python_function_lengths(path)
                 if k > MAX_FUNCTION_LINES]
    c_files = sorted((ROOT / "src").rglob("*.c"))
    assert c_files, "no C sources found under src/"
    for path in c_files:
        long += [f"{path.relative_to(ROOT)}: {n} {k} lines"
                 for n, k in c_function_lengths(path.read_text(encoding="utf-8")) if k > MAX_FUNCTION_LINES]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: " + "; ".join(long)


# ----------------------------------------------------------------------------- imports inside functions

#: The heavy optional modules an import inside a function may load without more reason than its
#: comment: each costs a second or more to import, or is an optional extra that may be missing.
HEAVY_MODULES = frozenset({
    "pinocchio", "coal", "toppra", "matplotlib", "meshcat",
    "tornado",  # meshcat's server (the live viewer)
    "dask", "distributed",  # the study on a cluster (extra `study`)
    "rosbags",  # the ROS 2 bag (extra `ros`)
})

#: A comment that measures: a figure with a time unit ("24 ms", "0.5-1.3 ms", "1 s").
MEASURED = re.compile(r"\d(?:[\d.]*)(?:\s*[-–]\s*[\d.]+)?\s*(?:ms|µs|s)\b")

def _inner_imports(source: str):
    """(line, imported module as written, comment) of each import inside a function of ``source``
    (one walk of the tree, each node once)."""
    import ast

    lines = source.splitlines()
    found = []
    stack = [(node, False) for node in ast.parse(source).body]
    while stack:
        node, inside = stack.pop()
        if inside and isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif inside and isinstance(node, ast.ImportFrom) and node.module is None:  # from . import x
            names = ["." * node.level + a.name for a in node.names]
        elif inside and isinstance(node, ast.ImportFrom):
            names = ["." * node.level + node.module]
        else:
            inside = inside or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            stack.extend((child, inside) for child in ast.iter_child_nodes(node))
            continue
        comment = lines[node.lineno - 1].partition("#")[2].strip()
        found += [(node.lineno, name, comment) for name in names]
    return sorted(found)


def unjustified_imports(source: str, pending: tuple[str, ...] = ()) -> list[tuple[int, str]]:
    """(line, module) of each import inside a function that is not of a heavy optional module
    (:data:`HEAVY_MODULES`, with a comment) nor carries a measured cost in its comment
    (:data:`MEASURED`), other than the modules ``pending``."""
    bad = []
    for n, name, comment in _inner_imports(source):
        heavy = name.split(".")[0] in HEAVY_MODULES
        if name in pending or (comment and (heavy or MEASURED.search(comment))):
            continue
        bad.append((n, name))
    return bad


def test_the_import_check_tells_a_heavy_or_measured_import_from_a_bad_reason():
    source = ("import os\n\n\ndef f():\n    import json  # only f needs it\n"
              "    import pinocchio as pin  # pinocchio: slow, only f needs it\n"
              "    from matplotlib import pyplot  # only plots\n"
              "    from tqdm import tqdm  # tqdm: 57-130 ms to import, only a progress bar needs it\n"
              "    from .servo import servo  # the servo stage\n"
              "    import coal\n"
              "    from concurrent.futures import ThreadPoolExecutor  # 24 ms\n"
              "    from . import study, workcell  # the study\n")
    bad = [(5, "json"), (9, ".servo"), (10, "coal"), (12, ".study"), (12, ".workcell")]
    assert unjustified_imports(source) == bad
    assert unjustified_imports(source, pending=(".servo", ".workcell")) == [(5, "json"), (10, "coal"), (12, ".study")]


def test_every_import_inside_a_function_is_heavy_or_measured():
    """An import inside a function in src/ is of a heavy optional module, or its comment gives
    the start-up cost that keeps it there (python -X importtime)."""
    package = ROOT / "src" / "irb6_plan"
    bad = []
    for path in sorted(package.rglob("*.py")):
        bad += [f"{path.relative_to(ROOT)}:{n} ({name})"
                for n, name in unjustified_imports(path.read_text(encoding="utf-8"))]
    assert not bad, ("imports inside functions neither of a heavy optional module nor with a measured cost "
                     "(move them to the top of the module, or give the figure): " + ", ".join(bad))


