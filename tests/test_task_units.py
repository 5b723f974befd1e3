"""A task in metres: a task file in millimetres is refused naming metres, the bounds that catch
it come from the arm's size, free generation still takes a wide tube, and a taught pose is
appended to a task, written and read back in the file's units (degrees, metres)."""

from pathlib import Path

import numpy as np
import pytest
from helpers import FILE_ATOL, FILE_RTOL, agree

import irb6_plan as ip
from irb6_plan import TaskError
from irb6_plan.task import DefinedOrientation, MainFulcrum, Segment
from irb6_plan.task_io import POSITION_REACH_M, dp_bound_m, load_task

EXAMPLES = Path(ip.__file__).parent / "data" / "examples"


@pytest.mark.parametrize("line, new, key, hint", [
    ("DP = 0.0002", "DP = 0.5", "generation.DP", "write 0.0005"),
    ("lambda6 = 0.16", "lambda6 = 160", "tool.lambda6", "write 0.16"),
    ("position = [-0.60, 0.60, 1.0]", "position = [-600, 600, 1000]", r"fulcrum\[0\].position\[0\]", "write -0.6"),
])
def test_a_task_file_in_millimetres_is_refused_naming_metres(tmp_path, line, new, key, hint):
    text = (EXAMPLES / "paper_example.toml").read_text()
    assert line in text
    (tmp_path / "t.toml").write_text(text.replace(line, new, 1))
    with pytest.raises(TaskError, match=rf"t\.toml: key '{key}' = .*metres.*{hint}"):
        load_task(tmp_path / "t.toml")


def test_the_unit_bounds_come_from_the_arm():
    for robot in (ip.IRB6, ip.IRP6P):
        reach = robot.l2 + robot.l3 + robot.lambda5
        assert dp_bound_m(robot) == pytest.approx(reach / 20)
        assert dp_bound_m(robot) > 0.05  # the largest DP of the package's tests and examples
    assert POSITION_REACH_M == pytest.approx(2 * max(r.l1 + r.l2 + r.l3 + r.lambda5 for r in (ip.IRB6, ip.IRP6P)))


def test_a_taught_pose_is_appended_written_and_read_back(tmp_path):
    task = load_task(EXAMPLES / "paper_example.toml")
    th = np.radians([140.0, -60.0, 25.0, -80.0, 10.0])
    T = ip.forward_kinematics(th, task.tool)
    euler = tuple(np.degrees(ip.matrix_to_euler_zyz(T[:3, :3])).tolist())
    mfp = MainFulcrum(tuple(T[:3, 3].tolist()), task.fulcrums[-1].time_s + 1.0, DefinedOrientation(euler))
    taught = task.with_fulcrum(mfp)
    assert len(taught.fulcrums) == 3 and len(task.fulcrums) == 2  # the task itself unchanged
    assert taught.segments[-1] == task.segments[-1]
    path = ip.write_task(taught, tmp_path / "taught.toml")
    back = load_task(path)
    assert back.fulcrums[-1].position_m == mfp.position_m and back.fulcrums[-1].time_s == mfp.time_s
    assert agree(np.array(back.fulcrums[-1].orientation.euler_deg), np.array(euler), atol=FILE_ATOL, rtol=FILE_RTOL)
    assert ip.inverse_kinematics(ip.pose_from_xyz_euler_deg(back.fulcrums[-1].position_m, euler), task.tool).valid
    arc = task.with_fulcrum(mfp, Segment("cylindrical", 0.002))
    assert arc.segments[-1].shape == "cylindrical"
    with pytest.raises(TaskError, match="times must increase"):
        task.with_fulcrum(MainFulcrum(mfp.position_m, 0.5, mfp.orientation))


def test_free_generation_takes_a_wide_dp(tmp_path):
    text = (EXAMPLES / "paper_example.toml").read_text().replace('kind = "rough"', 'kind = "free"', 1)
    (tmp_path / "free.toml").write_text(text.replace("DP = 0.0002", "DP = 1.0", 1))
    assert load_task(tmp_path / "free.toml").generation.dp_m == 1.0
