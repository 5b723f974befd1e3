"""The optional C speedups: which are built, and the switch that turns them off.

Each compiled module (``irb6_plan._csv17``, ...) mirrors a pure-Python function and is used
where it imports: the CSV writer gives the same text (formatting a given float is exact), the
kinematics the same discrete outcomes and floats within the bounds of docs/performance.md
("What is exact and what agrees"). Set the environment variable ``IRB6_PLAN_PURE_PYTHON=1`` (read
at import) to run the pure-Python code only, e.g. to compare the two.
"""

from __future__ import annotations

import importlib
import os

__all__ = ["MODULES", "PURE_PYTHON", "load", "status"]

#: The compiled modules the package can use (setup.py builds each, optionally).
MODULES: tuple[str, ...] = ("_csv17", "_ik1")

#: True where ``IRB6_PLAN_PURE_PYTHON`` is set to anything but "" or "0".
PURE_PYTHON = os.environ.get("IRB6_PLAN_PURE_PYTHON", "") not in ("", "0")


def load(name: str):
    """The compiled module ``irb6_plan.<name>``, or None if it was not built (or
    ``IRB6_PLAN_PURE_PYTHON`` is set)."""
    if PURE_PYTHON:
        return None
    try:
        return importlib.import_module(f"irb6_plan.{name}")
    except ImportError:
        return None


def status() -> dict[str, bool]:
    """Each compiled module's name -> whether it is in use."""
    return {name: load(name) is not None for name in MODULES}
