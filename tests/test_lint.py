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
