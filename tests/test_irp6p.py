"""The IRp-6 variant (``IRP6P``) against the numbers of MRROC++ (ptroja/mrrocpp 88872f46,
src/robot/irp6p_m/kinematic_model_irp6p_{with_wrist,5dof}.cc) and hand calculations."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import IRP6P_LINE_BODY, assert_agree

import irb6_plan
from irb6_plan import (
    IRB6,
    IRP6P,
    TaskError,
    Tool,
    forward_kinematics,
    inverse_kinematics,
    read_trajectory,
    to_actuators,
    write_trajectory,
)
from irb6_plan.actuators import controller_joints, motor_limit_check, motor_positions
from irb6_plan.kinematics import controller_frame, controller_tool
from irb6_plan.urdf import build_urdf, urdf_path

ROOT = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(15)


def _poses(n=2000):
    lo, hi = IRP6P.limits.box()
    th = RNG.uniform(lo, hi, (n, 5))
    return th[IRP6P.limits.contains(th)]


def test_motor5_is_minus_128_times_0_6_theta5_plus_theta4():
    th = RNG.uniform(-3, 3, (500, 5))
    assert np.allclose(to_actuators(th, robot=IRP6P)[:, 4], -128.0 * (0.6 * th[:, 4] + th[:, 3]), atol=1e-12)
    # the synchro position of the 5-DOF model's roll motor, 314.665 rad (5dof.cc:42)
    assert np.allclose(motor_positions(th, robot=IRP6P)[:, 4], 314.665 - 128.0 * (0.6 * th[:, 4] + th[:, 3]),
                       atol=1e-10)
    # the IRb-6 keeps the paper's 19/32
    assert np.allclose(to_actuators(th)[:, 4], -128.0 * (19 / 32 * th[:, 4] + th[:, 3]), atol=1e-12)


def test_motors_1_and_4_and_the_synchro_positions():
    th = RNG.uniform(-1, 1, (200, 5))
    m = motor_positions(th, robot=IRP6P)
    assert np.allclose(m[:, 0], -15.9 - 158.0 * th[:, 0], atol=1e-10)
    assert np.allclose(m[:, 3], 151.31 - 128.0 * th[:, 3], atol=1e-10)
    home = np.deg2rad([0, -90, 0, 0, 0])
    assert np.allclose(motor_positions(home, robot=IRP6P), [-15.9, -5.0, -8.527, 151.31, 314.665], atol=1e-4)
    with pytest.raises(ValueError, match="synchro"):
        motor_positions(home, robot=IRB6)


def test_motors_2_and_3_count_from_the_rounded_screw_lengths():
    # Hand calculation: L2(−90°) = √(77895.25 − 29346.68) = √48548.57 = 220.33740037 mm, MRROC++ counts
    # from 220.3374 mm: (2π/5)·3.659e-7 = 4.598e-7 rad; L3(0) = √(77895.25 − 44100) = √33795.25 =
    # 183.83484436 mm against 183.8348 mm: (2π/5)·4.436e-5 = 5.574e-5 rad.
    home = np.deg2rad([0, -90, 0, 0, 0])
    a = to_actuators(home, robot=IRP6P)
    assert a[1] == pytest.approx(4.598e-7, abs=1e-10)
    assert a[2] == pytest.approx(5.574e-5, abs=1e-8)
    assert to_actuators(home)[1:3] == pytest.approx([0, 0], abs=1e-12)
    th = RNG.uniform(np.deg2rad([-170, -130, -25, -90, -90]), np.deg2rad([170, -50, 40, 92, 270]), (300, 5))
    d = to_actuators(th)[:, 1:3] - to_actuators(th, robot=IRP6P)[:, 1:3]  # IRb-6 minus IRp-6: constants
    assert np.allclose(d[:, 0], -4.598e-7, atol=1e-10) and np.allclose(d[:, 1], -5.574e-5, atol=1e-8)
    assert np.allclose(irb6_plan.from_actuators(to_actuators(th, robot=IRP6P), robot=IRP6P), th, atol=1e-9)


def _range_deg(j, theta4=0.0, step=0.005):
    """Brute force: the Θ'j values [deg] (others at home, Θ'4 = theta4 [deg]) inside the motor limits,
    over half a turn either side of home (the screw lengths repeat every turn) and ±400° for Θ'5."""
    home = [0.0, -90.0, 0.0, theta4, 0.0]
    grid = np.arange(-400.0, 400.0, step) if j == 4 else np.arange(home[j] - 180.0, home[j] + 180.0, step)
    th = np.tile(np.deg2rad(home), (grid.size, 1))
    th[:, j] = np.deg2rad(grid)
    ok = motor_limit_check(th, robot=IRP6P, tol=0.0)
    k = int(np.argmin(np.abs(grid - home[j])))  # the connected range that holds home (a screw's
    assert ok[k]                                 # length takes each value twice a turn)
    a = k - int(np.argmin(ok[k::-1])) + 1 if not ok[: k + 1].all() else 0
    b = k + int(np.argmin(ok[k:])) - 1 if not ok[k:].all() else len(grid) - 1
    return grid[a], grid[b]


@pytest.mark.parametrize("j, lo, hi", [(0, -168.95, 164.67), (1, -125.37, -51.93), (2, -25.32, 36.57),
                                       (4, -130.8, 294.4)])
def test_the_motor_limits_narrow_the_one_dimensional_ranges(j, lo, hi):
    blo, bhi = _range_deg(j)
    tol = 0.05 if j == 4 else 0.011  # the roll's ends are given to 0.1°
    assert blo == pytest.approx(lo, abs=tol) and bhi == pytest.approx(hi, abs=tol)
    # the working space the kinematics use is the joint limits narrowed by those
    wl, wh = np.rad2deg(IRP6P.limits.lower[j]), np.rad2deg(IRP6P.limits.upper[j])
    assert wl == pytest.approx(max(lo, -25.0) if j == 2 else lo, abs=tol)
    assert wh == pytest.approx(hi, abs=tol)


def test_the_roll_interval_moves_with_the_tilt():
    # −394.665 <= −76.8·Θ'5 − 128·Θ'4 <= 175.335 rad: at Θ'4 = 30° the interval shifts by −(128/76.8)·30° = −50°
    lo, hi = _range_deg(4, theta4=30.0)
    assert lo == pytest.approx(-130.8 - 50.0, abs=0.05) and hi == pytest.approx(294.4 - 50.0, abs=0.05)
    b = np.rad2deg(IRP6P.limits.theta5_bounds(math.radians(30.0)))
    assert b == pytest.approx([lo, hi], abs=0.006)
    # the ±10 rad joint limit of Θ'5 never binds inside Θ'4's range
    box = IRP6P.limits.box()
    assert -10.0 < box[0][4] and box[1][4] < 10.0


def test_inverse_lists_both_roll_twins_and_refuses_what_the_controller_refuses(ik_path):
    th = np.deg2rad([20.0, -80.0, 10.0, 0.0, -100.0])  # Θ'5 + 360° = 260° is inside [−130.8°, 294.4°] too
    ik = inverse_kinematics(forward_kinematics(th, robot=IRP6P), robot=IRP6P)
    sols = ik.solutions[ik.solutions_valid]
    assert len(sols) == 2 and np.allclose(np.rad2deg(sols[:, 4]), [-100.0, 260.0])
    assert np.allclose(ik.theta, th)
    th2 = np.deg2rad([20.0, -80.0, 10.0, 0.0, 100.0])  # 100° − 360° is below the interval: one solution
    assert int(inverse_kinematics(forward_kinematics(th2, robot=IRP6P), robot=IRP6P).n_valid) == 1
    # Θ'4 = −91° (the paper's P) is inside the IRb-6's limits, outside the IRp-6's [−90°, 92°]
    p = np.deg2rad([135.0, -54.0, 29.0, -91.0, 0.0])
    assert bool(inverse_kinematics(forward_kinematics(p)).valid)
    assert not bool(inverse_kinematics(forward_kinematics(p, robot=IRP6P), robot=IRP6P).valid)
    # the batch and the one-pose paths agree with the batched inverse on random poses
    poses = _poses(400)
    T = forward_kinematics(poses, robot=IRP6P)
    full = inverse_kinematics(T, robot=IRP6P)
    b, ok = irb6_plan.inverse_kinematics_batch(T, robot=IRP6P)
    assert full.valid.all() and ok.all()
    assert_agree(b, full.theta, "the batch against all branches")  # other code paths: the agreement rule
    for i in range(0, len(T), 23):
        one = inverse_kinematics(T[i], robot=IRP6P)
        assert_agree(one.solutions, full.solutions[i], f"pose {i} alone against the batch")
        assert np.array_equal(one.solutions_valid, full.solutions_valid[i])


def test_end_frame_and_tool_mapping():
    th = _poses(50)
    T = forward_kinematics(th, robot=IRP6P)
    C = controller_frame(T, robot=IRP6P)
    assert np.allclose(C[:, :3, 0], -T[:, :3, 0]) and np.allclose(C[:, :3, 1], -T[:, :3, 1])
    assert np.array_equal(C[:, :3, 2], T[:, :3, 2]) and np.array_equal(C[:, :3, 3], T[:, :3, 3])
    tx, tz = 0.03, 0.16  # a MRROC++ tool translation (tx, 0, tz) in its end frame
    tool = controller_tool(tx, tz, robot=IRP6P)
    assert (tool.l6, tool.lambda6) == (-tx, tz)
    point = C[:, :3, 3] + C[:, :3, :3] @ np.array([tx, 0.0, tz])
    assert np.allclose(forward_kinematics(th, tool, robot=IRP6P)[:, :3, 3], point, atol=1e-15)


def test_controller_joints_are_relative():
    th = np.deg2rad([10.0, -80.0, 15.0, -30.0, 40.0])
    q = controller_joints(th, robot=IRP6P)
    assert np.rad2deg(q) == pytest.approx([10.0, -80.0, 15.0 + 80.0 - 90.0, -45.0, 40.0])


def test_packaged_irp6p_urdf_is_the_generated_one_and_irb6_unchanged():
    assert urdf_path(IRP6P).read_text() == build_urdf(IRP6P)
    assert (ROOT / "robots" / "irp6p.urdf").read_text() == build_urdf(IRP6P)
    assert urdf_path().read_text() == build_urdf()
    assert '<robot name="irp6p">' in build_urdf(IRP6P)


def test_pinocchio_on_the_irp6p_urdf_agrees_with_the_analytic_kinematics():
    from irb6_plan.pinocchio_model import IRb6Pinocchio

    th = _poses(300)
    tool = Tool(0.05, 0.16)
    v = IRb6Pinocchio(tool, robot=IRP6P).verify(th, forward_kinematics(th, tool, robot=IRP6P))
    assert v.max_position_error_m < 1e-12 and v.max_orientation_error_rad < 1e-12


TASK = '[robot]\nmodel = "{model}"\n\n' + IRP6P_LINE_BODY


def test_task_robot_key_round_trip_and_bad_value(tmp_path):
    from irb6_plan.task_io import load_task, task_to_toml

    p = tmp_path / "t.toml"
    p.write_text(TASK.format(model="irp6p"))
    task = load_task(p)
    assert task.robot is IRP6P
    q = tmp_path / "back.toml"
    q.write_text(task_to_toml(task))
    assert load_task(q).robot is IRP6P
    p.write_text(TASK.format(model="irb7"))
    with pytest.raises(TaskError) as e:
        load_task(p)
    msg = str(e.value)
    assert "robot.model" in msg and "irb7" in msg and str(p) in msg


def test_plan_irp6p_writes_controller_columns_inside_the_motor_limits(tmp_path):
    from irb6_plan.task_io import load_task
    from irb6_plan.trajectory import COLUMNS, CONTROLLER_COLUMNS, EXTRA_COLUMNS

    p = tmp_path / "t.toml"
    p.write_text(TASK.format(model="irp6p"))
    traj = irb6_plan.plan(load_task(p))
    cols = traj.columns()
    assert list(cols) == COLUMNS + EXTRA_COLUMNS + CONTROLLER_COLUMNS
    m = np.stack([cols[f"motor{i}_rad"] for i in range(1, 6)], -1)
    th = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    assert np.allclose(m[:, 4], 314.665 - 128.0 * (0.6 * th[:, 4] + th[:, 3]), atol=1e-9)
    assert IRP6P.motor_limits.contains(m).all() and traj.summary.robot.inside_motor_limits
    # the roll is continuous (no 360° jump: the twin inside the moving interval is taken)
    assert np.max(np.abs(np.diff(th[:, 4]))) < math.radians(30)
    for suffix in (".csv", ".json", ".npz"):
        out = write_trajectory(traj, tmp_path / f"o{suffix}")
        back = read_trajectory(out)
        assert back.task.robot is IRP6P
        for k in CONTROLLER_COLUMNS:
            assert np.array_equal(back.columns()[k], cols[k]), (suffix, k)
    # the same task on the IRb-6: no controller columns
    irb = irb6_plan.plan(replace(load_task(p), robot=IRB6))
    assert list(irb.columns()) == COLUMNS + EXTRA_COLUMNS


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}, timeout=300)


def test_cli_robot_option_conflict_is_an_error(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(TASK.format(model="irb6"))
    r = _cli("servo", str(p), "-o", str(tmp_path / "s.csv"), "--robot", "irp6p", cwd=tmp_path)
    assert r.returncode == 2 and "--robot irp6p" in r.stderr and 'model = "irb6"' in r.stderr, r.stderr
    assert not (tmp_path / "s.csv").exists()
    r = _cli("demo", "--robot", "irp6p", cwd=tmp_path)
    assert r.returncode == 0 and "irp6p" in r.stdout and "controller motors" in r.stdout
    p.write_text(TASK.format(model="bad"))
    r = _cli("servo", str(p), "-o", str(tmp_path / "s.csv"), cwd=tmp_path)
    assert r.returncode == 2 and "robot.model" in r.stderr and "Traceback" not in r.stderr


def test_servo_setpoints_carry_the_controller_columns(tmp_path):
    from irb6_plan.servo import servo
    from irb6_plan.task_io import load_task

    p = tmp_path / "t.toml"
    p.write_text(TASK.format(model="irp6p"))
    traj = irb6_plan.plan(load_task(p))
    sp = servo(traj)
    cols = sp.columns()
    m = np.stack([cols[f"motor{i}_rad"] for i in range(1, 6)], -1)
    th = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    assert np.allclose(m[:, 4], 314.665 - 128.0 * (0.6 * th[:, 4] + th[:, 3]), atol=1e-8)
    assert np.allclose(m[:, 0], -15.9 - 158.0 * th[:, 0], atol=1e-8)
    assert IRP6P.motor_limits.contains(m).all()
    assert "motor1_rad" not in servo(irb6_plan.plan(replace(load_task(p), robot=IRB6))).columns()


def test_motors_from_actuators_are_the_synchro_positions_plus_the_travel():
    """The servo stage's motor columns come from its spline's Θa: the controller's synchro
    positions (MRROC++ kinematic_model_irp6p_with_wrist.cc:208-211, 5dof.cc:42) plus Θa."""
    from irb6_plan.actuators import motors_from_actuators

    synchro = np.array([-15.9, -5.0, -8.527, 151.31, 314.665])
    assert np.array_equal(motors_from_actuators(np.zeros(5), robot=IRP6P), synchro)
    ta = np.array([[1.0, -2.0, 0.5, 3.0, -4.0]])
    assert np.array_equal(motors_from_actuators(ta, robot=IRP6P), synchro + ta)
    with pytest.raises(ValueError, match="synchro"):
        motors_from_actuators(ta)
