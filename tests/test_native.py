"""The optional C modules are built: a failed build must not hide behind the pure-Python
fallback (which gives the same results, only slower)."""

from __future__ import annotations

import pytest

from irb6_plan import _native


def test_ik1_is_built():
    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert _native.load("_ik1") is not None, (
        "irb6_plan._ik1 (the C module of one pose's inverse kinematics) is not built: it needs a C "
        "compiler and the Python headers (reinstall, or `python setup.py build_ext --inplace` in a "
        "source tree); or set IRB6_PLAN_PURE_PYTHON=1 to run the pure-Python code only")
    from irb6_plan.kinematics import inverse

    assert inverse._ik1 is _native.load("_ik1")  # and the kinematics use it
