"""The package's surface: the study's plot leaves matplotlib's backend alone, the kinematics
package lists every name it re-exports, irb6_plan.trajectory offers the record types and
helpers it re-exports from their own modules, removed names stay removed, and docs/plan2.md's
"where it lives" table names every module of the package and no module that does not exist."""

import importlib
import re
from pathlib import Path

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


def test_removed_names_stay_removed():
    from irb6_plan import study
    from irb6_plan.paths import SegmentPath
    from irb6_plan.plan2.workspace import Choice

    assert not hasattr(study, "read_study_csv") and not hasattr(SegmentPath, "distance_to_path")
    assert "extra" not in Choice.__dataclass_fields__
    import irb6_plan
    from irb6_plan import params

    for name in ("L1", "L2", "L3", "LAMBDA5", "K1", "K4", "K5", "ACTUATOR_SCREW", "LIMITS", "HOME_LINK_DEG",
                 "R2_LOWER_ARM_ANGLE_DEG"):  # each number is read from its arm's record (IRB6.l1, IRB6.limits...)
        assert not hasattr(params, name), name
    assert "LIMITS" not in irb6_plan.__all__ and not hasattr(irb6_plan, "LIMITS")
    # the trajectory module is the record alone: its files are irb6_plan.trajectory_io's, and the
    # names it offered before the record's summary, report and files had modules of their own are gone
    from irb6_plan import trajectory
    from irb6_plan.trajectory import Trajectory

    assert not {"write", "read", "meta", "to_csv_text", "to_json_text"} & set(vars(Trajectory))
    assert not {"read_trajectory", "read_csv", "format_summary", "SingularState", "show_value"} & set(vars(trajectory))


ROOT = Path(__file__).parent.parent


def _where_it_lives_paths() -> set[str]:
    """The file paths (``irb6_plan/...``, ``benchmarks/...``) in the "where it lives" column of
    docs/plan2.md's table."""
    lines = (ROOT / "docs" / "plan2.md").read_text(encoding="utf-8").splitlines()
    start = lines.index("| step | where it lives |")
    paths = set()
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        where = line.rstrip().rstrip("|").rsplit(" | ", 1)[-1]
        paths |= set(re.findall(r"`((?:irb6_plan|benchmarks)/[\w/]+\.(?:py|c))`", where))
    return paths


def test_where_it_lives_names_every_module_and_only_modules_that_exist():
    named = _where_it_lives_paths()
    src = ROOT / "src"
    modules = {p.relative_to(src).as_posix() for p in src.glob("irb6_plan/**/*") if p.suffix in (".py", ".c")}
    modules |= {p.relative_to(ROOT).as_posix() for p in (ROOT / "benchmarks").glob("*.py")}
    assert modules, "no modules found under src/irb6_plan"
    assert sorted(modules - named) == [], "modules docs/plan2.md's table does not name"
    assert sorted(named - modules) == [], "docs/plan2.md's table names files that do not exist"
