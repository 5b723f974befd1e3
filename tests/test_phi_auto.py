"""Φ = "auto" in a task file: Φ from the constraint equation, so the user need not compute it."""

import math
import tomllib

import pytest
from helpers import K_EULER, PAPER_TEXT, paper_variant

from irb6_plan import TaskError, plan
from irb6_plan.task_io import parse_task, task_to_toml


def test_phi_auto_takes_the_constraints_value():
    """For l6 = 0 the constraint puts the roll axis in the plane of the column axis and the tool
    point: Φ = atan2(y, x) = atan2(0.6, −0.65) = 137.2906° at K (by hand), exactly satisfied."""
    task = paper_variant((K_EULER, 'orientation = { euler = ["auto", 1.0, 180.0] }'), name="auto.toml")
    traj = plan(task, verify=False)
    k = traj.summary.mfp_constraint[1]
    assert abs(k.residual_m) < 1e-15 and k.phi_change_deg == 0.0
    assert math.degrees(traj.euler_rad[-1, 0]) == pytest.approx(math.degrees(math.atan2(0.6, -0.65)), abs=1e-12)
    assert len(traj) == 898
    again = parse_task(tomllib.loads(task_to_toml(task)), "again.toml")  # written back as "auto"
    assert again.fulcrums[1].orientation.phi_auto and again.fulcrums[1] == task.fulcrums[1]


def test_phi_auto_is_for_the_cartesian_frame_only():
    text = PAPER_TEXT.replace(K_EULER, 'orientation = { euler = ["auto", 1.0, 180.0], frame = "spherical" }')
    with pytest.raises(TaskError, match=r"euler' = \['auto', 1.0, 180.0\]: Φ = \"auto\" is for"):
        parse_task(tomllib.loads(text), "bad.toml")
    with pytest.raises(TaskError, match=r"euler\[0\]' = 'AUTO': must be a number"):
        parse_task(tomllib.loads(PAPER_TEXT.replace(K_EULER, 'orientation = { euler = ["AUTO", 1.0, 180.0] }')), "b")


def test_phi_auto_takes_its_hint_from_the_fulcrum_as_built():
    """Φ = "auto"'s hint is the azimuth of the fulcrum's position, set by the fulcrum's record: a
    hand-built fulcrum, or one moved with dataclasses.replace, has the hint a file would give."""
    from dataclasses import replace

    from irb6_plan.task import DefinedOrientation, MainFulcrum

    auto = paper_variant((K_EULER, 'orientation = { euler = ["auto", 1.0, 180.0] }'), name="auto.toml")
    f = auto.fulcrums[1]
    assert f.orientation.euler_deg[0] == math.degrees(math.atan2(0.6, -0.65))
    hand = MainFulcrum(f.position_m, f.time_s, DefinedOrientation((123.0, 1.0, 180.0), phi_auto=True))
    assert hand == f
    moved = replace(f, position_m=(0.0, 0.7, f.position_m[2]))
    assert moved.orientation.euler_deg == (90.0, 1.0, 180.0) and moved.orientation.phi_auto


def test_a_task_file_with_a_utf8_bom_loads(tmp_path):
    from irb6_plan.task_io import load_task

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + PAPER_TEXT.encode())
    assert load_task(p).fulcrums == load_task("examples/paper_example.toml").fulcrums


def test_records_refuse_what_the_file_would():
    """A misspelt kind through dataclasses.replace is a TaskError naming the key, as in a file."""
    from dataclasses import replace

    from irb6_plan.task_io import load_task

    task = load_task("examples/paper_example.toml")
    g = task.generation
    with pytest.raises(TaskError, match=r"key 'generation.kind' = 'acurate': must be one of"):
        replace(task, generation=replace(g, kind="acurate"))
    with pytest.raises(TaskError, match=r"key 'generation.window' = 'sideways'"):
        replace(g, window="sideways")
    with pytest.raises(TaskError, match=r"key 'generation.DP' = -1"):
        replace(g, dp_m=-1)
    with pytest.raises(TaskError, match=r"key 'segment.shape' = 'zigzag'"):
        replace(task.segments[0], shape="zigzag")


def test_an_orientation_is_one_of_two_records():
    """Defined (Euler angles, a frame, Φ = "auto" or not) or nondefined (Ψ only): no flag with
    fields that mean nothing; Φ = "auto" outside the cartesian frame is refused by the record."""
    from dataclasses import replace

    from irb6_plan.task import DefinedOrientation, NondefinedOrientation
    from irb6_plan.task_io import load_task

    task = load_task("examples/mixed_rough.toml")
    kinds = [type(f.orientation) for f in task.fulcrums]
    assert DefinedOrientation in kinds and NondefinedOrientation in kinds
    nd = next(f.orientation for f in task.fulcrums if isinstance(f.orientation, NondefinedOrientation))
    assert not nd.defined and not hasattr(nd, "euler_deg") and not hasattr(nd, "frame")
    d = next(f.orientation for f in task.fulcrums if isinstance(f.orientation, DefinedOrientation))
    assert d.defined and not hasattr(d, "psi_deg")
    with pytest.raises(TaskError, match=r"key 'orientation.euler' = 'spherical': Φ = \"auto\" is for"):
        replace(d, phi_auto=True, frame="spherical")


def test_one_df_in_the_file_and_the_one_the_planner_uses():
    """mixed_rough.toml says DF = 30 and has a nondefined MFP: the file's DF is kept (and written
    back), the planner takes 360° (the paper), and the summary says both. A defined task's DF
    changed with dataclasses.replace is the DF planned (an older field once undid it)."""
    from dataclasses import replace

    from irb6_plan.task_io import load_task

    task = load_task("examples/mixed_rough.toml")
    assert task.generation.df_deg == 30.0 and task.effective_df_deg == 360.0
    assert "DF = 30.0" in task_to_toml(task)
    s = plan(task, verify=False, alternatives=False).summary
    assert (s.DF_deg, s.DF_deg_given) == (360.0, 30.0)
    paper = parse_task(tomllib.loads(PAPER_TEXT), "paper.toml")
    wide = replace(paper, generation=replace(paper.generation, df_deg=20.0))
    assert paper.effective_df_deg == 60.0 and wide.effective_df_deg == 20.0
