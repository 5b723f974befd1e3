"""The IRp-6's roll window: the Θ'5 twins in corrections, the
Python way to choose the arm, and irb6_plan.checked()'s reasons. Expected values come from
MRROC++'s constants (github.com/ptroja/mrrocpp, commit 88872f46, kinematic_model_irp6p_with_wrist.cc:
k4 = −128, motor 5's synchro position 314.665 rad (kinematic_model_irp6p_5dof.cc:42) and its
limits [−80, 490] rad (ww.cc:230–242)) and the roll ratio k5 = 0.6 of ``IRP6P``, computed here
from the link coordinates and not by the package's own motor functions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import irb6_plan
from irb6_plan import IRB6, IRP6P

ROOT = Path(__file__).resolve().parents[1]
K4, K5, SYNCHRO5, LOW5, HIGH5 = -128.0, 0.6, 314.665, -80.0, 490.0


def motor5(theta):
    """Motor 5 [rad from the encoder index] of link coordinates (..., 5) [rad], by hand."""
    theta = np.asarray(theta)
    return SYNCHRO5 + K4 * (K5 * theta[..., 4] + theta[..., 3])


def correction_free(tmp_path, psi, window):
    text = (ROOT / "examples" / "correction_free.toml").read_text()
    text = text.replace("psi = 0.0", f"psi = {psi}").replace('singular = "nearest"',
                                                            f'singular = "nearest"\nwindow = "{window}"')
    path = tmp_path / f"corr_{psi}_{window}.toml"
    path.write_text('[robot]\nmodel = "irp6p"\n' + text)
    return path


def roll_fits_with(theta):
    """Whole-turn shifts k (−3..3) for which the continuous roll (Θ'5 unwrapped along the
    fulcrums, the same poses) plus k turns keeps motor 5 inside [−80, 490] rad everywhere: a
    brute force over Θ'5 + k·360° independent of the planner."""
    u = np.unwrap(theta[:, 4])
    out = []
    for k in range(-3, 4):
        shifted = theta.copy()
        shifted[:, 4] = u + 2 * math.pi * k
        m = motor5(shifted)
        if np.all((m >= LOW5) & (m <= HIGH5)):
            out.append(k)
    return out


@pytest.mark.parametrize("psi", [0.0, 10.0, -30.0])
def test_a_correction_that_runs_motor5_out_jumps_once_to_the_twin(tmp_path, psi):
    """The cases: the correction along motor 2's lower limit turns the roll until motor 5
    reaches 490 rad. The default window policy (jump) plans: Θ'5 jumps by exactly one turn (the
    same pose) once, where the continuous roll from the first fulcrum leaves motor 5's range."""
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "jump")), alternatives=False)
    th = traj.link_rad
    m = motor5(th)
    assert np.all((m >= LOW5) & (m <= HIGH5))
    d5 = np.diff(th[:, 4])
    jumps = np.flatnonzero(np.abs(d5) > math.pi)
    assert len(jumps) == 1
    j = int(jumps[0])
    assert abs(abs(d5[j]) - 2 * math.pi) < math.radians(1.0)  # a whole turn, give or take the step
    assert np.max(np.abs(np.diff(th[:, :4], axis=0)[j])) < math.radians(1.0)  # the pose is continuous there
    assert HIGH5 - m[j] < 3.0  # motor 5 next to its upper limit just before
    # Independent: the roll kept continuous from the first fulcrum does not fit (shift 0), one a turn on does.
    assert 0 not in roll_fits_with(th)
    assert 1 in roll_fits_with(th)


@pytest.mark.parametrize("psi", [0.0, 10.0, -30.0])
def test_window_error_names_motor5_at_its_limit(tmp_path, psi):
    with pytest.raises(irb6_plan.PlanError) as err:
        irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "error")), alternatives=False)
    text = str(err.value)
    assert "motor 5 = 490.000 rad, at its upper motor position limit 490 rad" in text
    assert "generation.window = 'error'" in text
    assert "equally near" not in text


def test_window_stay_turns_the_roll_the_other_way_inside_motor5(tmp_path):
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, 0.0, "stay")), alternatives=False)
    th = traj.link_rad
    m = motor5(th)
    assert np.all((m >= LOW5) & (m <= HIGH5))
    assert not np.any(np.abs(np.diff(th[:, 4])) > math.pi)  # no jump
    assert abs(abs(th[-1, 4] - th[0, 4]) - 2 * math.pi) < math.radians(5.0)  # the roll turned a full circle


@pytest.mark.parametrize("psi", [30.0, 60.0])
def test_where_motor5_suffices_there_is_no_jump(tmp_path, psi):
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "error")), alternatives=False)
    th = traj.link_rad
    assert not np.any(np.abs(np.diff(th[:, 4])) > math.pi)
    assert 0 in roll_fits_with(th)


# ----------------------------------------------------------------------------- robot= in Python

TASK = """{robot}[tool]
l6 = 0.0
lambda6 = 0.16
[generation]
kind = "free"
DP = 0.001
DF = 20.0
[[fulcrum]]
position = [0.60, 0.30, 1.0]
T = 0.0
orientation = {{ psi = 30.0 }}
[[segment]]
shape = "line"
dT = 0.1
[[fulcrum]]
position = [0.60, -0.30, 1.0]
T = 1.0
orientation = {{ psi = 30.0 }}
"""


def test_load_task_and_plan_take_robot_for_a_task_without_one(tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text(TASK.format(robot=""))
    assert irb6_plan.load_task(bare).robot is IRB6
    for robot in (IRP6P, "irp6p"):
        assert irb6_plan.load_task(bare, robot=robot).robot is IRP6P
    traj = irb6_plan.plan(irb6_plan.load_task(bare), robot="irp6p", verify=False, alternatives=False)
    assert traj.task.robot is IRP6P and traj.motor_rad is not None
    # the motors of the first fulcrum, by hand: motor 5 = 314.665 − 128·(0.6·Θ'5 + Θ'4)
    assert traj.motor_rad[0, 4] == pytest.approx(motor5(traj.link_rad[0]), abs=1e-9)
    hand_built = irb6_plan.load_task(bare)
    assert irb6_plan.plan(hand_built, robot=IRP6P, verify=False, alternatives=False).task.robot is IRP6P


def test_a_task_that_names_the_other_arm_is_a_task_error(tmp_path):
    named = tmp_path / "named.toml"
    named.write_text(TASK.format(robot='[robot]\nmodel = "irb6"\n'))
    with pytest.raises(irb6_plan.TaskError) as err:
        irb6_plan.load_task(named, robot=IRP6P)
    assert str(named) in str(err.value) and "is a task for the irb6" in str(err.value)
    task = irb6_plan.load_task(named)
    with pytest.raises(irb6_plan.TaskError, match="is a task for the irb6"):
        irb6_plan.plan(task, robot="irp6p", verify=False)
    assert irb6_plan.load_task(named, robot="irb6").robot is IRB6  # the same arm is no conflict
    with pytest.raises(irb6_plan.TaskError, match="unknown robot model 'irp7'"):
        irb6_plan.load_task(named, robot="irp7")


def test_controller_joints_takes_robot_like_motor_positions():
    th = np.deg2rad([10.0, -80.0, 15.0, -30.0, 40.0])
    q = irb6_plan.controller_joints(th, robot=IRP6P)
    assert np.rad2deg(q) == pytest.approx([10.0, -80.0, 15.0 + 80.0 - 90.0, -30.0 - 15.0, 40.0])
    with pytest.raises(ValueError, match="no controller model"):
        irb6_plan.controller_joints(th)  # the IRb-6 has none, as motor_positions says
    with pytest.raises(TypeError):
        irb6_plan.controller_joints(th, IRP6P)  # keyword-only


# ------------------------------------------------------------------------------ irb6_plan.checked()


def screw2_motor(theta2_deg):
    """Motor 2 [rad from the encoder index] by hand: −5 + (2π/5 mm)·(L2(Θ'2) − L2(−90°)),
    L2(θ) = √(77895.25 + 60902.55 cos θ + 29346.68 sin θ) mm (ww.cc:115–122)."""
    def length(t):
        t = math.radians(t)
        return math.sqrt(77895.25 + 60902.55 * math.cos(t) + 29346.68 * math.sin(t))

    return -5.0 + 2 * math.pi / 5.0 * (length(theta2_deg) - length(-90.0))


def test_checked_names_the_binding_limit_as_plan_does():
    from irb6_plan.plan2.mfp import pose_matrix

    tool = irb6_plan.Tool(0.0, 0.16)
    P = pose_matrix(np.array([-0.60, 0.60, 1.0]), np.deg2rad([135.0, 359.0, 0.0]))  # the paper's P: Θ'4 = −91°
    assert len(irb6_plan.checked(irb6_plan.inverse_kinematics(P, tool))) == 5  # inside the IRb-6's ±92°
    with pytest.raises(irb6_plan.UnreachableError) as err:
        irb6_plan.checked(irb6_plan.inverse_kinematics(P, tool, robot=IRP6P))
    text = str(err.value)
    assert "Θ'4 = -91.000° < -90° (lower joint limit)" in text
    assert "motor 5" not in text  # its twin Θ'5 + 360° keeps motor 5 inside: Θ'4 alone binds
    th = np.deg2rad([30.0, -51.5, 10.0, -20.0, 100.0])  # inside Θ'2's joint limit −50°, beyond motor 2's 100 rad
    T = irb6_plan.forward_kinematics(th, tool, robot=IRP6P)
    with pytest.raises(irb6_plan.UnreachableError) as err:
        irb6_plan.checked(irb6_plan.inverse_kinematics(T, tool, robot=IRP6P))
    expected = screw2_motor(-51.5)
    assert expected > 100.0
    assert f"motor 2 = {expected:.3f} rad > 100 rad (upper motor position limit)" in str(err.value)
    assert "Θ'2" not in str(err.value).splitlines()[0]
