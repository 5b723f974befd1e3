"""Pinocchio on the URDF as the independent oracle of the analytic model."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from irb6_plan import IRB6, SingularState, Tool, forward_kinematics, jacobian, singular_states
from irb6_plan.pinocchio_model import IRb6Pinocchio, jacobian_singularity

LO, HI = IRB6.limits.lower_array, IRB6.limits.upper_array
TOOL = Tool(0.04, 0.16)


@pytest.fixture(scope="module")
def model():
    return IRb6Pinocchio(TOOL)


def test_home_pose_in_pinocchio():
    flange = IRb6Pinocchio(Tool())
    T = flange.forward_kinematics(np.deg2rad([0, -90, 0, 0, 0]))
    assert T[:3, 3] == pytest.approx([0.765, 0.0, 1.155], abs=1e-12)
    assert T[:3, 2] == pytest.approx([1, 0, 0], abs=1e-12)


def test_random_poses_agree_to_1e_9(model, rng):
    th = rng.uniform(LO - 0.3, HI + 0.3, (3000, 5))  # beyond the limits too: the formulas are general
    v = model.verify(th, forward_kinematics(th, TOOL))
    assert v.max_position_error_m < 1e-9
    assert v.max_orientation_error_rad < 1e-9


joint = st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LO, HI, strict=True)])


@settings(max_examples=100)
@given(joint, st.floats(-0.2, 0.2), st.floats(0, 0.3))
def test_hypothesis_poses_agree(theta, l6, lam6):
    tool = Tool(l6, lam6)
    m = IRb6Pinocchio(tool)
    th = np.array(theta)
    v = m.verify(th[None], forward_kinematics(th, tool)[None])
    assert v.max_position_error_m < 1e-9 and v.max_orientation_error_rad < 1e-9


def test_verify_detects_a_wrong_pose(model):
    th = np.deg2rad([10, -70, 20, 10, 30])
    T = forward_kinematics(th, TOOL)
    T[0, 3] += 1e-6
    assert model.verify(th, T).max_position_error_m == pytest.approx(1e-6, rel=1e-6)


def test_verify_zyz_is_verify_of_the_euler_angles_matrices(model, rng):
    """verify_zyz (the rotations made a chunk at a time from Φ, Θ, Ψ) against verify of the
    whole poses; a pose off by a known distance and angle is found, in any chunk."""
    from helpers import assert_agree

    from irb6_plan.rotations import euler_zyz_to_matrix, matrix_to_euler_zyz

    th = rng.uniform(LO, HI, (700, 5))
    T = forward_kinematics(th, TOOL)
    eul = matrix_to_euler_zyz(T[:, :3, :3])
    T[:, :3, :3] = euler_zyz_to_matrix(eul)  # the same rotations as the angles give, to the bit
    T[411, 0, 3] += 2e-6
    eul[523, 2] += 3e-6
    T[523, :3, :3] = euler_zyz_to_matrix(eul[523])
    ref = model.verify(th, T, sigma_min=True)
    for chunk in (1, 64, 5000):
        got = model.verify_zyz(th, T[:, :3, 3], eul, sigma_min=True, chunk=chunk)
        for f in ("position_error_m", "orientation_error_rad", "sigma_min"):
            assert_agree(getattr(got, f), getattr(ref, f), f, atol=1e-15)
        assert got.position_error_m[411] == pytest.approx(2e-6, rel=1e-6)
        assert got.orientation_error_rad[523] == pytest.approx(3e-6, rel=1e-6)
        assert np.delete(got.position_error_m, 411).max() < 1e-9
    assert model.verify_zyz(th[:3], T[:3, :3, 3], eul[:3]).sigma_min is None


def test_analytic_jacobian_equals_pinocchio(model, rng):
    th = rng.uniform(LO, HI, (500, 5))
    assert np.abs(jacobian(th, TOOL) - model.jacobian_link(th)).max() < 1e-12


def _on_axis_config(roll_deg):
    th3 = math.radians(60)
    c2 = -(0.670 * math.cos(th3) + 0.095 * math.cos(math.radians(roll_deg))) / 0.455
    return np.array([0.3, math.acos(c2), th3, math.radians(roll_deg), 0.1])


def test_jacobian_rank_loss_where_the_model_says(model):
    """Rank loss: stretched / folded elbow, and the roll axis on the column axis."""
    must = {
        "stretched": np.deg2rad([10, -70, -70, 10, 30]),
        "folded": np.deg2rad([10, -70, 110, 10, 30]),
        "column_roll_aligned": _on_axis_config(-90.0),
    }
    for name, th in must.items():
        rep = model.singularity(th)
        assert rep.singular, name
        assert singular_states(th) & SingularState.RANK_LOSS, name
    must_not = {
        "regular": np.deg2rad([10, -70, 20, 10, 30]),
        "roll_vertical_only": np.deg2rad([10, -70, 20, -90, 30]),
        "flange_on_axis_roll_tilted": _on_axis_config(-60.0),
        "theta5_double": np.deg2rad([10, -70, 20, 10, -90]),
    }
    for name, th in must_not.items():
        rep = model.singularity(th)
        assert rep.sigma_min > 1e-3, name
        assert not singular_states(th) & SingularState.RANK_LOSS, name


def test_no_rank_loss_inside_the_working_space(model, rng):
    th = rng.uniform(LO, HI, (2000, 5))
    rep = model.singularity(th)
    assert not rep.singular.any()
    assert not (singular_states(th) & SingularState.RANK_LOSS).any()


def test_detector_is_general_ur5():
    """On the UR5 of example-robot-data: the wrist singularity q5 = 0 must fire."""
    import example_robot_data as erd  # the test extra installs it; a missing one fails here
    import pinocchio as pin
    robot = erd.load("ur5")
    model, data = robot.model, robot.data
    fid = model.getFrameId("tool0")
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.5, 2.5, (200, model.nq))
    q[:, 2] = rng.uniform(0.5, 2.5, 200) * rng.choice([-1, 1], 200)  # elbow bent
    q[:, 4] = rng.uniform(0.5, 2.5, 200) * rng.choice([-1, 1], 200)  # wrist bent
    regular = jacobian_singularity(model, data, q, fid)
    qs = q.copy()
    qs[:, 4] = 0.0
    wrist = jacobian_singularity(model, data, qs, fid)
    assert wrist.singular.all()
    # Shoulder singularity needs geometry; elbow stretched: q3 = 0.
    qe = q.copy()
    qe[:, 2] = 0.0
    assert jacobian_singularity(model, data, qe, fid).singular.all()
    # Regular configurations: none flagged unless the wrist centre is over the shoulder axis.
    assert regular.singular.mean() < 0.02
    assert np.median(regular.sigma_min) > 1e-2
    assert pin.__version__
