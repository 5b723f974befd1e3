"""The package's surface: the study's plot leaves matplotlib's backend alone, the kinematics
package lists every name it re-exports, and irb6_plan.trajectory still offers the names it
offered before the split."""

import importlib

import pytest


def test_plot_study_leaves_the_backend_alone(tmp_path):
    matplotlib = pytest.importorskip("matplotlib")
    from irb6_plan.study import plot_study

    before = matplotlib.get_backend()
    matplotlib.use("svg")  # a notebook's choice, say
    try:
        rows = [{"x_m": str(x), "y_m": str(y), "feasible": str(int(x > 0)), "min_clearance_m": str(0.1 + x)}
                for x in (0.0, 0.5) for y in (0.0, 0.5)]
        plot_study(rows, tmp_path / "s.png")
        assert matplotlib.get_backend() == "svg"
        assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    finally:
        matplotlib.use(before)


def test_kinematics_lists_every_name_it_reexports():
    k = importlib.import_module("irb6_plan.kinematics")
    for name in ("flange_position_and_rotation", "LIMIT_TOL_RAD", "CONSTRAINT_TOL_M", "ROTATION_TOL",
                 "rotation_error", "NEAREST_ITERATIONS", "ORIENTATION_WEIGHT_M", "PARALLEL_MIN"):
        assert name in k.__all__, name
    public = {n for n, v in vars(k).items() if not n.startswith("_") and not isinstance(v, type(k))}
    assert public <= set(k.__all__)


def test_trajectory_still_offers_what_it_did():
    from irb6_plan.errors import show_value
    from irb6_plan.kinematics import SingularState
    from irb6_plan.trajectory import SingularState as S
    from irb6_plan.trajectory import show_value as sv

    assert S is SingularState and sv is show_value


def test_dead_code_is_gone():
    from irb6_plan import study
    from irb6_plan.paths import SegmentPath
    from irb6_plan.plan2.workspace import Choice

    assert not hasattr(study, "read_study_csv") and not hasattr(SegmentPath, "distance_to_path")
    assert "extra" not in Choice.__dataclass_fields__
