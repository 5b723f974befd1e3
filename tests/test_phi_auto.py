"""Φ = "auto" in a task file: Φ from the constraint equation, so the user need not compute it."""

import math
import tomllib

import pytest
from helpers import K_EULER, PAPER_TEXT, paper_variant

from irb6_plan import TaskError, plan
from irb6_plan.task import parse_task, task_to_toml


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


def test_validation_of_a_task_keeps_every_field():
    """plan() re-validates the task it is given; that must keep Φ = "auto", the workcell's
    obstacles and frame, and the tool's radius (a check on the validation, not the planner)."""
    from irb6_plan.task import load_task, validate_task

    for path in ("examples/workcell_table.toml", "examples/paper_example.toml"):
        task = load_task(path)
        assert validate_task(task) == task
    auto = paper_variant((K_EULER, 'orientation = { euler = ["auto", 1.0, 180.0] }'), name="auto.toml")
    assert validate_task(auto) == auto


def test_a_task_file_with_a_utf8_bom_loads(tmp_path):
    from irb6_plan.task import load_task

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + PAPER_TEXT.encode())
    assert load_task(p).fulcrums == load_task("examples/paper_example.toml").fulcrums


def test_records_refuse_what_the_file_would():
    """A misspelt kind through dataclasses.replace is a TaskError naming the key, as in a file."""
    from dataclasses import replace

    from irb6_plan.task import load_task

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
