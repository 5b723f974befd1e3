"""The optional C speedups of irb6_plan (everything else is in pyproject.toml).

Each extension is ``optional``: where it does not compile (no C compiler, no Python headers)
pip warns and installs the package without it, and the pure-Python code it mirrors runs
instead: the CSV writer's text is the same to the byte, the kinematics' discrete outcomes the
same and their floats within docs/performance.md's bounds ("What is exact and what agrees";
tests/test_native.py, tests/test_speedups.py). ``-ffp-contract=off`` keeps the compiler from
fusing a multiply and an add, so that the arithmetic is the same IEEE operations, in the same
order, as the Python code (only the transcendental functions are libm's rather than numpy's).
"""

import os
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

_NAMES = tuple(sorted(p.stem for p in Path(__file__).parent.joinpath("src", "irb6_plan").glob("_*.c")))
"""The compiled modules: every src/irb6_plan/_<name>.c (irb6_plan._native.MODULES names the same)."""
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]


def _extension(name: str) -> Extension:
    return Extension(f"irb6_plan.{name}", [f"src/irb6_plan/{name}.c"], optional=True, extra_compile_args=_FLAGS)


class _BuildExt(build_ext):
    """build_ext that removes a module built before (in build/ or, in place, beside its
    source) first: where the compiler then fails, the optional module is absent from the
    install, not a stale copy built from older source."""

    def build_extension(self, ext):
        target = self.get_ext_fullpath(ext.name)
        if os.path.exists(target):
            os.remove(target)
        super().build_extension(ext)


setup(ext_modules=[_extension(name) for name in _NAMES], cmdclass={"build_ext": _BuildExt})
