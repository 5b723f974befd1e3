"""The optional C speedups of irb6_plan (everything else is in pyproject.toml).

Each extension is ``optional``: where it does not compile (no C compiler, no Python headers)
pip warns and installs the package without it, and the pure-Python code it mirrors runs
instead, with the same results to the last bit (tests/test_native.py). ``-ffp-contract=off``
keeps the compiler from fusing a multiply and an add, so that the arithmetic is the same
IEEE operations, in the same order, as the Python code.
"""

import sys

from setuptools import Extension, setup

_NAMES: tuple[str, ...] = ("_csv17", "_ik1")  # the compiled modules, each src/irb6_plan/<name>.c
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]


def _extension(name: str) -> Extension:
    return Extension(f"irb6_plan.{name}", [f"src/irb6_plan/{name}.c"], optional=True, extra_compile_args=_FLAGS)


setup(ext_modules=[_extension(name) for name in _NAMES])
