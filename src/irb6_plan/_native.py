"""The optional C speedups: which are built, and the switches that turn them off.

Each compiled module (``irb6_plan._csv17``, ...) mirrors a pure-Python function and is used
where it imports: the CSV writer gives the same text (formatting a given float is exact), the
kinematics the same discrete outcomes and floats within the bounds of docs/performance.md
("What is exact and what agrees"). Two switches run the pure-Python code instead:

- the environment variable ``IRB6_PLAN_PURE_PYTHON=1`` (read at import): for the whole process;
- ``with pure_python():`` (or ``pure_python("_ik1")``, the modules named): for the calls made
  inside the block, in this thread (a :mod:`contextvars` variable, so threads and asyncio tasks
  started elsewhere are not affected), e.g. to time or compare the two paths in one process,
  as ``irb6-plan bench`` and the tests do. The code that uses a module asks :func:`in_use`
  once a call (the single-pose and batched inverse kinematics, the CSV writer, the Pinocchio
  check, the servo's time-optimal law).
"""

from __future__ import annotations

import contextlib
import contextvars
import importlib
import os

__all__ = ["MODULES", "PURE_PYTHON", "in_use", "load", "pure_python", "status"]

#: The compiled modules the package can use (setup.py builds each, optionally).
MODULES: tuple[str, ...] = ("_check", "_csv17", "_ik1", "_topp")

#: True where ``IRB6_PLAN_PURE_PYTHON`` is set to anything but "" or "0".
PURE_PYTHON = os.environ.get("IRB6_PLAN_PURE_PYTHON", "") not in ("", "0")

_SET_ASIDE: contextvars.ContextVar[frozenset[str]] = contextvars.ContextVar("irb6_plan_pure_python",
                                                                            default=frozenset())


def load(name: str):
    """The compiled module ``irb6_plan.<name>``, or None if it was not built (or
    ``IRB6_PLAN_PURE_PYTHON`` is set)."""
    if PURE_PYTHON:
        return None
    try:
        return importlib.import_module(f"irb6_plan.{name}")
    except ImportError:
        return None


def in_use(name: str) -> bool:
    """Whether code that has the compiled module ``name`` loaded runs it now: False inside
    :func:`pure_python` (for ``name``)."""
    return name not in _SET_ASIDE.get()


@contextlib.contextmanager
def pure_python(*names: str):
    """The pure-Python code for the calls made inside the block: the compiled modules ``names``
    (default: every one of :data:`MODULES`) are set aside, in this thread, and used again after
    it. A name not in :data:`MODULES` is a ValueError. Blocks nest."""
    unknown = sorted(set(names) - set(MODULES))
    if unknown:
        raise ValueError(f"pure_python: no compiled module {', '.join(unknown)} (the modules: {', '.join(MODULES)})")
    token = _SET_ASIDE.set(_SET_ASIDE.get() | frozenset(names or MODULES))
    try:
        yield
    finally:
        _SET_ASIDE.reset(token)


def status() -> dict[str, bool]:
    """Each compiled module's name -> whether it is in use (built, not turned off)."""
    return {name: load(name) is not None and in_use(name) for name in MODULES}
