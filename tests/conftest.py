"""Shared fixtures and hypothesis profiles."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", max_examples=60, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# The numerical tests: the kinematics, the C speedups against the pure-Python path, formatting,
# the URDF, the planner's and the servo stage's outputs. .ci/run runs them again with the C
# speedups off and with numpy's SIMD dispatch narrowed (docs/performance.md, "What is exact and
# what agrees"); `pytest -m numerics` selects them.
NUMERIC_MODULES = frozenset({
    "test_actuators", "test_speedups", "test_formulas", "test_irp6p", "test_kinematics", "test_limits",
    "test_native", "test_paper_numbers", "test_params_urdf", "test_phi_auto", "test_pinocchio",
    "test_plan2", "test_rotation_angle", "test_rotations", "test_servo", "test_trajectory_io",
    "test_old_files", "test_setpoints_io", "test_paths", "test_topp",
})


def pytest_configure(config):
    config.addinivalue_line("markers", "numerics: a numerical test, run again with the C speedups off and "
                            "with numpy's SIMD dispatch narrowed (.ci/run)")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.stem in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numerics)


@pytest.fixture
def default_signal_dispositions():
    """The termination signals at their defaults for one in-process test that sends them (SIGINT
    Python's KeyboardInterrupt, the others SIG_DFL), restored after it: the suite may have been
    started with some ignored (nohup, a background job), which irb6-plan keeps ignored."""
    import signal

    from helpers import STOP_SIGNALS

    saved = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL)
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(params=["compiled", "pure"])
def csv_writer(request):
    """Runs a test with the CSV rows formatted by the C module ``_csv17`` and again by the
    pure-Python writer (``_native.pure_python("_csv17")``). The compiled run fails where the module
    was not built and IRB6_PLAN_PURE_PYTHON is not set (and is skipped, saying so, where it is set)."""
    from helpers import on_each_path

    yield from on_each_path(request.param, "pure", "_csv17", required=True, missing=(
        "irb6_plan._csv17 is not built: install with a C compiler and Python's headers, "
        "or set IRB6_PLAN_PURE_PYTHON=1 to test the pure-Python code only"))


@pytest.fixture(params=["c", "python"])
def ik_path(request):
    """A single-pose inverse-kinematics test on both paths: the optional C kernel ``_ik1``
    (skipped where it is not in use; tests/test_native.py fails if it was not built) and the
    numpy path, the reference (``_native.pure_python("_ik1")``), which runs where the module is
    not built."""
    from helpers import on_each_path

    yield from on_each_path(request.param, "python", "_ik1", required=False,
                            missing="the C module irb6_plan._ik1 is not built (tests/test_native.py says why)")
