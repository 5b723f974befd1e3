"""What the kinematics API takes: angles in radians and lengths in metres (a slip in degrees or
millimetres is refused, naming the unit), the tool always given (never the flange by an argument
left out), poses built from a position and Euler angles, the teach pendant's readout typed back,
and an invalid pose's reasons, for one pose and a batch."""

import math
import re

import numpy as np
import pytest
from helpers import agree

import irb6_plan as ip
from irb6_plan import FLANGE, IKReason, KinematicsInputError, Tool
from irb6_plan.viewer import format_readout, pose_readout

PAPER_TOOL = Tool(0.0, 0.16)
P_DEG = [135.0, -54.16, 28.90, -91.0, 0.0]
"""The link coordinates of the paper's P in degrees, where the API takes radians."""


def test_angles_in_degrees_are_refused_naming_radians():
    with pytest.raises(KinematicsInputError, match=r"Θ'1 = 135 rad .*radians.*np\.radians"):
        ip.forward_kinematics(P_DEG, PAPER_TOOL)
    with pytest.raises(KinematicsInputError, match=r"np\.radians"):
        ip.forward_kinematics(np.array([P_DEG] * 3), PAPER_TOOL, robot=ip.IRP6P)
    ok = ip.forward_kinematics(np.radians(P_DEG), PAPER_TOOL)  # the same pose in radians
    assert ok.shape == (4, 4)
    # Θ'5's ±360° twins, and angles a turn or two off the limits, are still angles
    ip.forward_kinematics(np.radians([0.0, -90.0, 0.0, 0.0, 270.0 + 700.0]), PAPER_TOOL)


def test_a_tool_in_millimetres_is_refused_naming_metres():
    with pytest.raises(KinematicsInputError, match=r"Tool\.lambda6 = 160 m .*metres.*Tool\.lambda6 = 0\.16"):
        Tool(lambda6=160)
    with pytest.raises(KinematicsInputError, match=r"Tool\.l6 = -50"):
        Tool(l6=-50.0)
    assert Tool(0.0, 1.5).lambda6 == 1.5  # long, but not longer than the arm


def test_the_tool_is_never_the_flange_by_an_argument_left_out():
    T = np.eye(4)
    for call in (lambda: ip.forward_kinematics(np.zeros(5)), lambda: ip.inverse_kinematics(T),
                 lambda: ip.inverse_kinematics_batch(T), lambda: ip.jacobian(np.zeros(5)),
                 lambda: ip.constraint_residual(T)):
        with pytest.raises(TypeError, match="tool"):
            call()
    from irb6_plan.pinocchio_model import IRb6Pinocchio

    with pytest.raises(TypeError, match="tool"):
        IRb6Pinocchio()
    with pytest.raises(KinematicsInputError, match="FLANGE"):
        IRb6Pinocchio(None)
    # FLANGE is the flange: the tool point 0.16 m nearer along the roll axis
    th = np.radians([135.0, -54.16, 28.90, -60.0, 10.0])
    a = ip.forward_kinematics(th, PAPER_TOOL)
    b = ip.forward_kinematics(th, FLANGE)
    assert agree(a[:3, 3] - b[:3, 3], 0.16 * b[:3, 2])


def test_a_pose_typed_at_four_decimals_is_valid_and_a_tighter_tolerance_says_why():
    """Φ = 14.0362° (the point's azimuth atan2(0.25, 1) = 14.03624…° at 4 decimals)."""
    assert math.degrees(math.atan2(0.25, 1.0)) == pytest.approx(14.0362, abs=5e-5)
    T = ip.pose_from_xyz_euler_deg([1.0, 0.25, 0.6], [14.0362, 150.0, 0.0])
    ik = ip.inverse_kinematics(T, PAPER_TOOL)
    assert 1e-7 < abs(float(ik.residual_m)) < ip.kinematics.CONSTRAINT_TOL_M
    assert ik.valid and ik.reason == "" and ik.reasons[0] == ""
    tight = ip.inverse_kinematics(T, PAPER_TOOL, constraint_tol=1e-9)
    assert not tight.valid
    assert "constraint" in tight.reason and "project_to_constraint" in tight.reason
    assert int(tight.branch_flags[0]) == IKReason.CONSTRAINT
    _, ok, why = ip.inverse_kinematics_batch(np.stack([T, T]), PAPER_TOOL, constraint_tol=1e-9, reasons=True)
    assert not ok.any() and list(why) == [IKReason.CONSTRAINT] * 2
    _, ok, why = ip.inverse_kinematics_batch(T, PAPER_TOOL, reasons=True)
    assert ok and why == 0


def test_invalid_poses_carry_their_reasons_one_and_batched():
    far = ip.pose_from_xyz_euler_deg([3.0, 0.0, 1.0], [0.0, 90.0, 0.0])
    behind = ip.forward_kinematics(np.radians([175.0, -90.0, 0.0, 0.0, 0.0]), PAPER_TOOL)  # Θ'1 beyond 170°
    bent = far.copy()
    bent[0, 0] = 2.0  # not a rotation
    ik = ip.inverse_kinematics(far, PAPER_TOOL)
    assert not ik.valid and "beyond the arm's reach" in ik.reason
    ik = ip.inverse_kinematics(behind, PAPER_TOOL)
    assert not ik.valid and ik.reason.startswith("Θ'1 = 175.0000 deg outside [-170, 170] deg")
    assert "not a rigid transform" in ip.inverse_kinematics(bent, PAPER_TOOL).reason
    poses = np.stack([far, behind, bent, ip.forward_kinematics(np.radians([10, -70, 20, 10, 30]), PAPER_TOOL)])
    both = ip.inverse_kinematics(poses, PAPER_TOOL)
    assert list(both.valid) == [False, False, False, True] and both.reason[3] == ""
    assert both.reasons.shape == (4, 8) and "reach" in both.reasons[0, 0]
    _, ok, why = ip.inverse_kinematics_batch(poses, PAPER_TOOL, reasons=True)
    assert list(ok) == [False, False, False, True]
    assert IKReason.UNREACHABLE in IKReason(int(why[0])) and IKReason(int(why[1])) == IKReason.LIMIT_1
    assert IKReason.NOT_RIGID in IKReason(int(why[2])) and why[3] == 0


def test_pose_from_position_and_euler_angles_is_the_forward_kinematics_pose():
    th = np.radians([30.0, -70.0, 15.0, -40.0, 100.0])
    T = ip.forward_kinematics(th, PAPER_TOOL)
    euler = ip.matrix_to_euler_zyz(T[:3, :3])
    assert agree(ip.pose_from_xyz_euler(T[:3, 3], euler), T)
    assert agree(ip.pose_from_xyz_euler_deg(T[:3, 3], np.degrees(euler)), T)
    many = ip.pose_from_xyz_euler_deg(np.zeros((2, 3)), [[0.0, 90.0, 0.0], [90.0, 0.0, 0.0]])
    assert agree(many[0, :3, 2], np.array([1.0, 0.0, 0.0])) and agree(many[1, :3, 0], np.array([0.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="3 values"):
        ip.pose_from_xyz_euler([1.0, 2.0], [0.0, 0.0, 0.0])


def test_a_pose_typed_from_the_pendants_readout_is_valid():
    """The numbers the teach pendant prints (position, Euler angles), typed back, give a pose IK
    takes as the arm's: the readout's decimals are within the constraint's tolerance."""
    # at the 4 decimals of a metre and 3 of a degree printed before, both were refused (residuals 1.5e-5 m, 2.3e-5 m)
    for deg in ([-45.8, -50.9, -24.8, 10.8, 239.1], [63.4, -87.1, -14.2, 14.8, -31.4]):
        text = format_readout(pose_readout(np.radians(deg), PAPER_TOOL))
        xyz, euler = ([float(v) for v in re.search(rf"{key}.*= (.*) (m|deg)$", text, re.M).group(1).split(",")]
                      for key in ("tool point", "Euler ZYZ"))
        ik = ip.inverse_kinematics(ip.pose_from_xyz_euler_deg(xyz, euler), PAPER_TOOL)
        assert ik.valid, ik.reason
        assert agree(np.degrees(ik.theta), np.array(deg), atol=1e-3, rtol=0.0)
