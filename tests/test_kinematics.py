"""Analytic kinematics: reference values, round trips, constraint, singular states, errors."""

import math

import numpy as np
import pytest
from helpers import agree, on_each_path
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from irb6_plan import (
    FLANGE,
    IRB6,
    KinematicsInputError,
    SingularState,
    Tool,
    constraint_residual,
    euler_zyz_to_matrix,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    nearest_admissible_pose,
    project_to_constraint,
    singular_states,
    solve_phi_for_constraint,
)
from irb6_plan.kinematics import flange_position_and_rotation

PAPER_TOOL = Tool(l6=0.0, lambda6=0.16)
LO, HI = IRB6.limits.lower_array, IRB6.limits.upper_array


def pose(position, euler_deg):
    T = np.eye(4)
    T[:3, :3] = euler_zyz_to_matrix(np.deg2rad(euler_deg))
    T[:3, 3] = position
    return T


def test_home_pose_of_model_md():
    T = forward_kinematics(np.deg2rad([0, -90, 0, 0, 0]), FLANGE)
    assert T[:3, 3] == pytest.approx([0.765, 0.0, 1.155], abs=1e-12)
    assert T[:3, 2] == pytest.approx([1, 0, 0], abs=1e-12)  # roll axis along +x0


def test_hand_computed_pose():
    """Θ' = (30°, −60°, 10°, 20°, 0°), computed with the docs/model.md formulas by hand."""
    d = math.radians
    r = 0.455 * math.cos(d(-60)) + 0.670 * math.cos(d(10)) + 0.095 * math.cos(d(20))
    z = 0.7 - 0.455 * math.sin(d(-60)) - 0.670 * math.sin(d(10)) - 0.095 * math.sin(d(20))
    T = forward_kinematics(np.deg2rad([30, -60, 10, 20, 0]), Tool(0.0, 0.1))
    a = np.array([math.cos(d(30)) * math.cos(d(20)), math.sin(d(30)) * math.cos(d(20)), -math.sin(d(20))])
    expected = np.array([math.cos(d(30)) * r, math.sin(d(30)) * r, z]) + 0.1 * a
    assert T[:3, 3] == pytest.approx(expected, abs=1e-12)
    assert T[:3, 2] == pytest.approx(a, abs=1e-12)


def test_euler_angles_are_link_angles_for_l6_zero():
    """docs/model.md: with l6 = 0, Φ = Θ'1, Θ = 90° + Θ'4, Ψ = Θ'5."""
    th = np.deg2rad([40, -80, 5, -30, 60])
    T = forward_kinematics(th, PAPER_TOOL)
    assert T[:3, :3] == pytest.approx(euler_zyz_to_matrix(np.deg2rad([40, 60, 60])), abs=1e-12)


def test_paper_point_P_is_inside_the_limits_with_theta4_minus_91(ik_path):
    T = pose([-0.60, 0.60, 1.0], [135.0, 359.0, 0.0])
    ik = inverse_kinematics(T, PAPER_TOOL)
    assert ik.valid
    assert np.rad2deg(ik.theta[0]) == pytest.approx(135.0, abs=1e-9)
    assert np.rad2deg(ik.theta[3]) == pytest.approx(-91.0, abs=1e-9)
    assert forward_kinematics(ik.theta, PAPER_TOOL) == pytest.approx(T, abs=1e-12)


def test_paper_point_K_needs_the_rounding_tolerance(ik_path):
    """K's Φ = 137.29° is the azimuth 137.2906° rounded: a residual of about 1.6e-7 m, inside
    the default tolerance (10 µm), outside a tight one, which then names the constraint."""
    T = pose([-0.65, 0.60, 1.0], [137.29, 1.0, 180.0])
    az = math.degrees(math.atan2(0.6, -0.65))
    hand = math.sin(math.radians(1.0)) * math.hypot(0.65, 0.6) * math.sin(math.radians(137.29 - az))
    res = constraint_residual(T, PAPER_TOOL)
    assert res == pytest.approx(hand, rel=1e-9)
    assert 1e-7 < abs(res) < 2e-7
    assert inverse_kinematics(T, PAPER_TOOL).valid
    tight = inverse_kinematics(T, PAPER_TOOL, constraint_tol=1e-9)
    assert not tight.valid and "constraint" in tight.reason
    Tp, delta, ok = project_to_constraint(T, PAPER_TOOL)
    assert ok and math.degrees(delta) == pytest.approx(az - 137.29, abs=1e-9)
    ik = inverse_kinematics(Tp, PAPER_TOOL)
    assert ik.valid
    assert np.rad2deg(ik.theta[[0, 3, 4]]) == pytest.approx([az, -89.0, 180.0], abs=1e-9)


joint = st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LO, HI, strict=True)])
tools = st.builds(Tool, st.floats(-0.1, 0.1), st.floats(0.0, 0.3))


@given(joint, tools)
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])  # ik_path: one path a run
def test_inverse_of_forward_contains_theta(ik_path, theta, tool):
    th = np.array(theta)
    T = forward_kinematics(th, tool)
    ik = inverse_kinematics(T, tool)
    assert abs(ik.residual_m) < 1e-12
    assert ik.reachable
    err = np.min(np.max(np.abs(ik.solutions - th), axis=-1))
    if np.all(singular_states(th) & (SingularState.COLUMN_ROLL_ALIGNED | SingularState.FLANGE_ON_AXIS) == 0):
        assert err < 1e-7
        assert ik.valid
    # Every valid solution reproduces the pose.
    for k in np.flatnonzero(ik.solutions_valid):
        assert forward_kinematics(ik.solutions[k], tool) == pytest.approx(T, abs=1e-9)


def test_seeded_round_trip_over_the_working_space(rng):
    tool = Tool(0.05, 0.12)
    th = rng.uniform(LO, HI, (20000, 5))
    T = forward_kinematics(th, tool)
    ik = inverse_kinematics(T, tool)
    assert ik.valid.all()
    assert np.abs(ik.theta - th).max() < 1e-9
    assert np.abs(forward_kinematics(ik.theta, tool) - T).max() < 1e-12


def test_batched_shapes(rng):
    th = rng.uniform(LO, HI, (3, 4, 5))
    T = forward_kinematics(th, FLANGE)
    assert T.shape == (3, 4, 4, 4)
    ik = inverse_kinematics(T, FLANGE)
    assert ik.theta.shape == (3, 4, 5) and ik.solutions.shape == (3, 4, 8, 5)
    assert ik.valid.shape == (3, 4)
    assert forward_kinematics(th[1, 2], FLANGE) == pytest.approx(T[1, 2])


def test_elbow_branches_both_reproduce_the_pose(ik_path):
    th = np.deg2rad([10, -70, 20, 10, 30])
    T = forward_kinematics(th, FLANGE)
    ik = inverse_kinematics(T, FLANGE, limits=IRB6.limits)
    other = ik.solutions[2]  # Θ'1 azimuth branch, other elbow
    assert not np.allclose(other, th)
    assert forward_kinematics(other, FLANGE) == pytest.approx(T, abs=1e-12)
    assert not ik.solutions_valid[2]  # outside Θ'2's limits


def test_theta5_at_window_edge_has_two_solutions(ik_path):
    th = np.deg2rad([10, -70, 20, 10, -90])
    ik = inverse_kinematics(forward_kinematics(th, FLANGE), FLANGE)
    assert ik.n_valid == 2
    valid5 = np.rad2deg(ik.solutions[ik.solutions_valid][:, 4])
    assert sorted(valid5) == pytest.approx([-90.0, 270.0])
    assert singular_states(th) & SingularState.THETA5_DOUBLE


def test_unreachable_and_out_of_limits_are_results_not_exceptions(ik_path):
    far = pose([3.0, 0.0, 1.0], [0, 90, 0])
    ik = inverse_kinematics(far, FLANGE)
    assert not ik.reachable and not ik.valid
    behind = forward_kinematics(np.deg2rad([175, -90, 0, 0, 0]), FLANGE)  # Θ'1 beyond 170°
    ik = inverse_kinematics(behind, FLANGE)
    assert ik.reachable and not ik.valid


def test_constraint_general_l6_and_projection(rng):
    tool = Tool(0.07, 0.1)
    th = rng.uniform(LO, HI, (500, 5))
    T = forward_kinematics(th, tool)
    assert np.abs(constraint_residual(T, tool)).max() < 1e-15
    # The same poses violate the l6 = 0 constraint (l6·y_z ≠ 0): the l6 term matters.
    assert np.abs(constraint_residual(T, Tool(0.0, 0.1))).max() > 1e-3
    # Turn the orientation about z0 by a random angle: the projection finds the way back.
    from irb6_plan.rotations import rot_z

    Tb = T.copy()
    Tb[:, :3, :3] = rot_z(rng.uniform(-0.05, 0.05, 500)) @ T[:, :3, :3]
    Tp, delta, ok = project_to_constraint(Tb, tool)
    assert ok.all()
    assert np.abs(constraint_residual(Tp, tool)).max() < 1e-12
    assert np.abs(Tp - T).max() < 1e-9


def test_solve_phi_for_constraint_matches_projection(rng):
    tool = Tool(0.04, 0.16)
    th = rng.uniform(LO, HI, (200, 5))
    T = forward_kinematics(th, tool)
    from irb6_plan.rotations import matrix_to_euler_zyz

    e = matrix_to_euler_zyz(T[:, :3, :3])
    phi, ok = solve_phi_for_constraint(T[:, :3, 3], e[:, 1], e[:, 2], tool, phi_hint=e[:, 0] + 0.01)
    assert ok.all()
    assert np.abs(((phi - e[:, 0]) + np.pi) % (2 * np.pi) - np.pi).max() < 1e-9


def test_singular_states_by_formula():
    base = np.deg2rad([10, -70, 20, 10, 30])
    assert singular_states(base) == SingularState.NONE
    stretched = np.deg2rad([10, -70, -70, 10, 30])
    assert singular_states(stretched) & SingularState.STRETCHED
    vertical = np.deg2rad([10, -70, 20, -90, 30])
    assert singular_states(vertical) == SingularState.ROLL_VERTICAL
    # Flange on the column axis: r = l2 c2 + l3 c3 + λ5 c4 = 0 with the roll vertical.
    c2 = -(0.670 * math.cos(math.radians(60))) / 0.455
    on_axis = np.array([0.3, math.acos(c2), math.radians(60), -math.pi / 2, 0.1])
    flags = singular_states(on_axis)
    assert flags & SingularState.COLUMN_ROLL_ALIGNED and flags & SingularState.FLANGE_ON_AXIS
    assert SingularState.describe(flags) == ["column_roll_aligned", "roll_vertical", "flange_on_axis"]


def test_jacobian_matches_finite_differences(rng):
    tool = Tool(0.03, 0.15)
    for th in rng.uniform(LO, HI, (20, 5)):
        J = jacobian(th, tool)
        h = 1e-6
        T0 = forward_kinematics(th, tool)
        for k in range(5):
            dt = np.zeros(5)
            dt[k] = h
            Tp, Tm = forward_kinematics(th + dt, tool), forward_kinematics(th - dt, tool)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            assert J[:3, k] == pytest.approx(v, abs=1e-7)
            assert J[3:, k] == pytest.approx(w, abs=1e-7)


def test_nearest_admissible_pose_is_inside():
    far = pose([1.8, 0.2, 1.0], [0, 90, 0])
    T, th = nearest_admissible_pose(far, FLANGE)
    assert IRB6.limits.contains(th)
    assert inverse_kinematics(T, FLANGE).valid
    # Against a brute-force sample of the working space: no sampled point is much nearer.
    grid = np.random.default_rng(1).uniform(LO, HI, (200000, 5))
    sampled = np.linalg.norm(forward_kinematics(grid, FLANGE)[:, :3, 3] - far[:3, 3], axis=-1).min()
    assert np.linalg.norm(T[:3, 3] - far[:3, 3]) < sampled + 0.02


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros(4), r"theta must have shape \(\.\.\., 5\), got \(4,\)"),
        (np.array([0, 0, np.nan, 0, 0]), r"theta must be finite; theta\[2\] = nan"),
    ],
)
def test_forward_errors(bad, match):
    with pytest.raises(KinematicsInputError, match=match):
        forward_kinematics(bad, FLANGE)


def test_inverse_errors():
    with pytest.raises(KinematicsInputError, match=r"pose must have shape \(\.\.\., 4, 4\)"):
        inverse_kinematics(np.eye(3), FLANGE)
    T = np.eye(4)
    T[0, 3] = np.inf
    with pytest.raises(KinematicsInputError, match=r"pose\[0, 3\] = inf"):
        inverse_kinematics(T, FLANGE)
    with pytest.raises(KinematicsInputError, match="Tool.l6 must be a finite number"):
        Tool(l6=float("nan"))


def test_flange_pose_is_model_md_composition(rng):
    """R5 = Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5) and p5 of docs/model.md, composed here from elementary
    rotations, against the multiplied-out forward kinematics."""
    from irb6_plan.rotations import rot_y, rot_z

    th = rng.uniform(LO - 0.5, HI + 0.5, (200, 5))
    p5, r5 = flange_position_and_rotation(th)
    c, s = np.cos(th), np.sin(th)
    r = 0.455 * c[:, 1] + 0.670 * c[:, 2] + 0.095 * c[:, 3]
    expect_p = np.stack([c[:, 0] * r, s[:, 0] * r, 0.7 - 0.455 * s[:, 1] - 0.670 * s[:, 2] - 0.095 * s[:, 3]], -1)
    expect_r = rot_z(th[:, 0]) @ rot_y(math.pi / 2 + th[:, 3]) @ rot_z(th[:, 4])
    assert np.abs(p5 - expect_p).max() < 1e-15
    assert np.abs(r5 - expect_r).max() < 1e-15


@given(joint)
def test_near_singular_roll_vertical_round_trip(theta):
    th = np.array(theta)
    th[3] = -math.pi / 2 + 1e-10  # within 1e-9 of the roll-vertical state
    assume(abs(math.sin(th[2] - th[1])) > 1e-3)
    T = forward_kinematics(th, PAPER_TOOL)
    ik = inverse_kinematics(T, PAPER_TOOL)
    assert ik.valid
    assert forward_kinematics(ik.theta, PAPER_TOOL) == pytest.approx(T, abs=1e-9)
    assert ik.states & SingularState.ROLL_VERTICAL


def test_checked_raises_clear_errors():
    from irb6_plan import ConstraintError, UnreachableError, checked

    good = forward_kinematics(np.deg2rad([10, -70, 20, 10, 30]), FLANGE)
    assert checked(inverse_kinematics(good, FLANGE)) == pytest.approx(np.deg2rad([10, -70, 20, 10, 30]))
    with pytest.raises(UnreachableError, match=r"pose is out of reach of the arm"):
        checked(inverse_kinematics(pose([3.0, 0.0, 1.0], [0, 90, 0]), FLANGE))
    behind = forward_kinematics(np.deg2rad([175, -90, 0, 0, 0]), FLANGE)
    with pytest.raises(UnreachableError, match=r"needs Θ'1 = 175\.0000 deg, outside \[-170, 170\] deg"):
        checked(inverse_kinematics(behind, FLANGE))
    bent = pose([0.8, 0.1, 1.0], [30.0, 60.0, 0.0])  # the roll axis out of the arm plane
    batch = np.stack([good, bent])
    with pytest.raises(ConstraintError, match=r"poses\[1\] violates the constraint equation: residual") as e:
        checked(inverse_kinematics(batch, FLANGE), "poses")
    assert abs(constraint_residual(e.value.nearest, FLANGE)) < 1e-12


@pytest.fixture(params=["c", "numpy"])
def batch_path(request):
    """A test of inverse_kinematics_batch on both paths: the C passes of irb6_plan._ik1 (a
    failure where the module is not built, unless IRB6_PLAN_PURE_PYTHON is set) and numpy's
    (``_native.pure_python("_ik1")``)."""
    yield from on_each_path(request.param, "numpy", "_ik1", required=True,
                            missing="irb6_plan._ik1 is not built (tests/test_native.py says how)")


def test_batch_ik_equals_full_ik_and_single_pose_path(rng, batch_path):
    from irb6_plan import inverse_kinematics_batch

    tool = Tool(0.05, 0.16)
    th = rng.uniform(LO, HI, (3000, 5))
    T = forward_kinematics(th, tool)
    q, ok = inverse_kinematics_batch(T, tool, chunk=512, threads=2)
    full = inverse_kinematics(T, tool)
    assert ok.all() and np.array_equal(ok, full.valid)
    assert np.abs(q - full.theta).max() < 1e-12
    for k in range(50):  # the scalar path of one pose gives the same numbers
        q1, ok1 = inverse_kinematics_batch(T[k], tool)
        assert ok1 and np.abs(q1 - q[k]).max() < 1e-12
    far = pose([3.0, 0.0, 1.0], [0, 90, 0])
    assert not inverse_kinematics_batch(far, FLANGE)[1]
    assert not inverse_kinematics_batch(far[None], FLANGE)[1][0]
    behind = forward_kinematics(np.deg2rad([175, -90, 0, 0, 0]), FLANGE)
    assert not inverse_kinematics_batch(behind, FLANGE)[1]


def test_out_arrays(rng, batch_path):
    from irb6_plan import inverse_kinematics_batch

    th = rng.uniform(LO, HI, (70000, 5))  # above the parallel threshold
    buf = np.empty((70000, 4, 4))
    T = forward_kinematics(th, PAPER_TOOL, out=buf)
    assert T is buf and np.array_equal(T, forward_kinematics(th, PAPER_TOOL))
    q = np.empty((70000, 5))
    got, ok = inverse_kinematics_batch(T, PAPER_TOOL, out=q)
    assert got is q and ok.all() and np.abs(q - th).max() < 1e-9
    with pytest.raises(KinematicsInputError, match="out must be a C-contiguous float64 array of shape"):
        forward_kinematics(th, FLANGE, out=np.empty((10, 4, 4)))
    with pytest.raises(KinematicsInputError, match=r"shape \(70000, 5\)"):
        inverse_kinematics_batch(T, FLANGE, out=np.empty((70000, 4)))


def test_singular_state_is_an_int_flag():
    import enum

    assert issubclass(SingularState, enum.IntFlag)
    assert SingularState(4) is SingularState.ROLL_VERTICAL
    both = SingularState.STRETCHED | SingularState.THETA5_DOUBLE
    assert SingularState.describe(both) == ["stretched", "theta5_double"]
    assert SingularState.from_names("stretched+theta5_double") == both == 17


def test_tool_takes_numpy_scalars_as_floats():
    from irb6_plan import Tool
    from irb6_plan.errors import KinematicsInputError

    for v in (np.float32(0.25), np.float64(0.25), np.float16(0.25)):
        t = Tool(l6=v, lambda6=v)
        assert type(t.l6) is float and t.l6 == 0.25 and type(t.lambda6) is float
    assert Tool(l6=np.int64(0)).l6 == 0.0 and type(Tool(l6=np.int64(0)).l6) is float
    assert Tool(l6=np.float64(0.1)) == Tool(l6=0.1)
    assert type(Tool(l6=1).l6) is int  # a Python number is kept as given
    for bad in (np.float32("nan"), np.float64("inf"), np.array(0.0), "0.1"):
        with pytest.raises(KinematicsInputError, match="Tool.l6 must be a finite number"):
            Tool(l6=bad)


def test_batch_out_and_tolerances_are_checked_alike_on_both_paths():
    """A read-only or non-array ``out`` is a KinematicsInputError; numpy float64 tolerances
    give the results of the same Python floats; a bool tool length is refused."""
    from irb6_plan import Tool, forward_kinematics, inverse_kinematics, inverse_kinematics_batch
    from irb6_plan.errors import KinematicsInputError

    tool = Tool(0.0, 0.16)
    T = forward_kinematics(np.deg2rad([[135, -54.16, 28.90, -91, 0]] * 3), tool)
    ro = np.empty((3, 5))
    ro.flags.writeable = False
    for out in (ro, [[0.0] * 5] * 3):
        with pytest.raises(KinematicsInputError, match="out must be a C-contiguous float64 array of shape"):
            inverse_kinematics_batch(T, tool, out=out)
    a = inverse_kinematics_batch(T, tool, constraint_tol=1e-9, limit_tol=1e-9)
    b = inverse_kinematics_batch(T, tool, constraint_tol=np.float64(1e-9), limit_tol=np.float64(1e-9))
    assert agree(a[0], b[0]) and (a[1] == b[1]).all()
    r1 = inverse_kinematics(T[0], tool, constraint_tol=1e-9)
    r2 = inverse_kinematics(T[0], tool, constraint_tol=np.float64(1e-9))
    assert agree(r1.solutions, r2.solutions) and r2.constraint_tol == 1e-9 and r1.valid == r2.valid
    for bad in (True, False):
        with pytest.raises(KinematicsInputError, match="Tool.lambda6 must be a finite number"):
            Tool(0.0, bad)


def test_row_max_and_row_any_are_numpys_reductions_over_the_last_axis(rng):
    """The column-wise maxima and ors the planner uses on short rows give numpy's values exactly,
    NaN rows, signed zeros, one column, no rows and more dimensions included."""
    from irb6_plan.kinematics.arrays import row_any, row_max

    zeros = rng.choice([-0.0, 0.0], size=(300, 4))  # ±0 ties in every row: which one max keeps
    for a in [*(rng.normal(size=shape) for shape in ((500, 5), (500, 3), (7, 1), (0, 5), (4, 6, 3), (5,))), zeros]:
        if a.size and a is not zeros:
            a.reshape(-1)[::11] = np.nan
            a.reshape(-1)[1::13] = -0.0
        got, ref = row_max(a), np.max(a, axis=-1)
        assert got.shape == ref.shape and np.array_equal(got, ref, equal_nan=True)
        assert np.array_equal(np.signbit(got), np.signbit(ref))
        b = a > 0.8
        assert np.array_equal(row_any(b), np.any(b, axis=-1))
