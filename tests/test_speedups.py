"""The fast paths agree with independent references by the rule (tests/helpers.py; docs/performance.md,
"What is exact and what agrees"): Pinocchio's check in bulk against Pinocchio's own calls one
configuration at a time and numpy's SVD; the CSV writers (the pure-Python blocks and the C rows)
against the CSV formatted one cell at a time, byte for byte (formatting a float is exact); stages
run in blocks or chunks against the same stage on whole arrays; ``import irb6_plan`` and
``--help`` without numpy; one-pose inverse kinematics and the C kernel of the batch against the
numpy batch."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import agree, assert_agree

from irb6_plan import FLANGE, IRB6, Tool, forward_kinematics, params, trajectory_csv_text
from irb6_plan.kinematics.constraint import ROTATION_TOL
from irb6_plan.pinocchio_model import SIGMA_AGREEMENT, IRb6Pinocchio, jacobian_singularity, singular_values
from irb6_plan.rotations import rotation_angle
from irb6_plan.urdf import link_to_urdf

LO, HI = IRB6.limits.lower_array, IRB6.limits.upper_array
TOOL = Tool(0.05, 0.16)


# ----------------------------------------------------------------- Pinocchio in bulk and row by row
# The references below call Pinocchio once per configuration (framesForwardKinematics,
# computeFrameJacobian) and take numpy's SVD: an independent oracle for the bulk pass
# (IRb6Pinocchio.verify, tool_frames_bulk) and the closed-form singular values, which share
# none of their code.


def _row_by_row_forward_kinematics(m: IRb6Pinocchio, theta) -> np.ndarray:
    q = link_to_urdf(np.asarray(theta, dtype=float)).reshape(-1, 5)
    out = np.empty((q.shape[0], 4, 4))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(m.model, m.data, qi)
        out[i] = m.data.oMf[m.tool_frame].homogeneous
    return out


def _row_by_row_verify(m: IRb6Pinocchio, theta, pose):
    fk = _row_by_row_forward_kinematics(m, theta)
    T = np.asarray(pose, dtype=float)
    dp = np.linalg.norm(fk[..., :3, 3] - T[..., :3, 3], axis=-1)
    ang = rotation_angle(T[..., :3, :3], fk[..., :3, :3])
    return dp, ang


def _svd_singular_values(m: IRb6Pinocchio, theta):
    q = link_to_urdf(np.asarray(theta, dtype=float)).reshape(-1, 5)
    jac = np.empty((q.shape[0], 6, 5))
    for i, qi in enumerate(q):
        jac[i] = pin.computeFrameJacobian(m.model, m.data, qi, m.tool_frame, pin.LOCAL_WORLD_ALIGNED)
    return np.linalg.svd(jac, compute_uv=False)


def _hard_configurations(rng, n: int) -> np.ndarray:
    """Random link coordinates (the formulas hold beyond the limits too), a fifth each within
    1e-15..1e-1 of: stretched, roll vertical, both at once; a hundred at each limit corner."""
    th = rng.uniform(LO, HI, (n, 5))
    k = n // 5
    tiny = lambda: 10.0 ** rng.uniform(-15, -1, k) * rng.choice([-1.0, 1.0], k)  # noqa: E731
    th[:k, 2] = th[:k, 1] + tiny()
    th[k:2 * k, 3] = np.pi / 2 * rng.choice([-1.0, 1.0], k) + tiny()
    th[2 * k:3 * k, 2] = th[2 * k:3 * k, 1] + tiny()
    th[2 * k:3 * k, 3] = np.pi / 2 + tiny()
    th[3 * k:3 * k + 100] = LO
    th[3 * k + 100:3 * k + 200] = HI
    th[3 * k + 200:3 * k + 210, 2] = th[3 * k + 200:3 * k + 210, 1]  # exactly stretched
    return th  # not clipped: the singular states lie partly beyond the limits


@pytest.fixture(scope="module")
def model():
    return IRb6Pinocchio(TOOL)


@pytest.fixture(params=["c", "python"])
def check_path(request):
    """A test of the Pinocchio check on both paths: the C loops of ``_check`` (``call_rows``,
    ``singular_values``; a failure where the module was not built) and the numpy path, the
    reference (``_native.pure_python("_check")``)."""
    from helpers import on_each_path

    yield from on_each_path(request.param, "python", "_check", required=True, missing=(
        "irb6_plan._check is not built: install with a C compiler and Python's headers, "
        "or set IRB6_PLAN_PURE_PYTHON=1 to test the pure-Python code only"))


def test_verify_agrees_with_the_two_loops(model, rng):
    th = _hard_configurations(rng, 6000)
    T = forward_kinematics(th, TOOL)
    T[::7, :3, 3] += 1e-7  # some wrong poses too
    dp0, ang0 = _row_by_row_verify(model, th, T)
    for chunk in (1, 333, 8192):
        v = model.verify(th, T, chunk=chunk)
        assert agree(v.position_error_m, dp0) and agree(v.orientation_error_rad, ang0)
        assert v.sigma_min is None
        w = model.verify(th, T, sigma_min=True, chunk=chunk)
        assert agree(w.position_error_m, dp0) and agree(w.orientation_error_rad, ang0)
    assert agree(model.forward_kinematics(th), _row_by_row_forward_kinematics(model, th))
    assert v.max_position_error_m == float(dp0.max())


def _axis_angle_matrices(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues' rotations (n, 3, 3) of unit axes (n, 3) by angles (n,) [rad]."""
    k = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    K = np.zeros((len(k), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K -= np.swapaxes(K, -1, -2)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def test_frame_errors_are_the_distances_and_the_rotation_angles(rng, check_path):
    """The check's errors (``_check.frame_errors`` on the C path, numpy's on the other) against
    frames made a known distance and angle apart: angles from 1e-12 rad to π, where an arccos
    of the trace alone would lose half the digits."""
    from irb6_plan.pinocchio_model import _frame_errors

    n = 3000
    angle = np.concatenate([10.0 ** rng.uniform(-12, 0, n // 3), rng.uniform(0, np.pi, n // 3),
                            np.pi - 10.0 ** rng.uniform(-9, 0, n - 2 * (n // 3))])
    angle[:3] = 0.0, np.pi, 1e-300
    ra = _axis_angle_matrices(rng.standard_normal((n, 3)), rng.uniform(0, np.pi, n))
    rb = ra @ _axis_angle_matrices(rng.standard_normal((n, 3)), angle)
    p = rng.uniform(-2, 2, (n, 3))
    shift = rng.standard_normal((n, 3)) * 10.0 ** rng.uniform(-15, 0, (n, 1))
    dp, ang = np.empty(n), np.empty(n)
    _frame_errors(p + shift, p, ra, rb, dp, ang)
    assert_agree(dp, np.linalg.norm(shift, axis=-1), "distance", atol=1e-15)
    assert_agree(ang, angle, "angle", atol=1e-12)
    assert_agree(ang, rotation_angle(ra, rb), "angle against rotation_angle", atol=1e-15)


def test_frame_errors_in_c_refuses_what_it_cannot_take():
    from irb6_plan import _native

    if not _native.status()["_check"] or _native.PURE_PYTHON:
        pytest.skip("irb6_plan._check is not in use")
    from irb6_plan import _check

    p, R, d = np.zeros((4, 3)), np.zeros((4, 3, 3)), np.empty(4)
    _check.frame_errors(p, p, R, R, d, d.copy())
    with pytest.raises(ValueError, match=r"\(n, 3\).*n = 4"):
        _check.frame_errors(p, p[:3], R, R, d, d.copy())
    with pytest.raises(TypeError, match="float64"):
        _check.frame_errors(p, p, R, R.astype(np.float32), d, d.copy())
    for args in ((np.zeros((4, 2)), p, R, R, d, d.copy()), (p, p, np.zeros((4, 3, 2)), R, d, d.copy()),
                 (p, p, np.zeros((4, 9, 1)), R, d, d.copy()), (p, p, R, R, np.empty(5), d.copy())):
        with pytest.raises(ValueError, match=r"\(n, 3\)"):  # each side's shape, not its size alone
            _check.frame_errors(*args)
    with pytest.raises(ValueError, match="read-only|writable"):
        d.flags.writeable = False
        _check.frame_errors(p, p, R, R, d, d.copy())


def test_sigma_min_equals_the_svd_to_1e_14(model, rng, check_path):
    th = _hard_configurations(rng, 20000)
    sv0 = _svd_singular_values(model, th)
    w = model.verify(th, forward_kinematics(th, TOOL), sigma_min=True)
    assert np.abs(w.sigma_min - sv0[:, -1]).max() <= SIGMA_AGREEMENT
    rep = model.singularity(th)
    assert np.abs(rep.singular_values - sv0).max() <= SIGMA_AGREEMENT
    assert agree(rep.sigma_min, w.sigma_min)
    assert agree(rep.singular, sv0[:, -1] < 1e-6)
    assert rep.singular.sum() > 100  # the sample does reach singular states


def test_singular_values_tiers_and_shapes(rng, check_path):
    # Random Gram-badly-conditioned matrices, wide and tall, batched in two dimensions.
    for m, k in ((6, 5), (6, 8), (3, 3), (6, 1)):
        J = rng.normal(size=(4, 50, m, k))
        J[0, :, :, 0] = J[0, :, :, -1] * (1 + 1e-13)  # nearly rank-deficient
        if k > 2:
            J[1, :, :, 1] = J[1, :, :, 0] * (1 - 1e-9)  # a second small singular value
        ref = np.linalg.svd(J, compute_uv=False)
        got = singular_values(J)
        assert got.shape == ref.shape
        assert np.abs(got - ref).max() <= SIGMA_AGREEMENT * max(1.0, float(ref.max()) ** 2)
    assert singular_values(np.zeros((0, 6, 5))).shape == (0, 5)


def test_singular_values_near_rank_deficiency_and_odd_entries(rng, check_path):
    """Matrices U·diag(σ)·Vᵀ with σ spread over 1e-16..3 and, in a third, the two smallest
    10⁻¹⁰ times smaller again (the Gram tiers' hard case), against the SVD; entries that are
    not finite or far out of scale (which the C rotations leave to numpy) fare as on numpy's
    path."""
    n = 3000
    U = np.linalg.qr(rng.normal(size=(n, 6, 6)))[0][:, :, :5]
    V = np.linalg.qr(rng.normal(size=(n, 5, 5)))[0]
    s = np.sort(10.0 ** rng.uniform(-16, 0.5, (n, 5)), axis=1)[:, ::-1]
    s[: n // 3, -2:] *= 1e-10
    A = (U * s[:, None, :]) @ V
    A[6] *= 1e-300  # squares that underflow (the C rotations leave it to numpy)
    ref = np.linalg.svd(A, compute_uv=False)
    got = singular_values(A)
    scale = np.maximum(1.0, ref[:, :1])
    assert np.all(np.abs(got - ref) <= SIGMA_AGREEMENT * scale)
    few = singular_values(A[1:8])  # 7 rows: the C path's four side by side, then three, row 6 left
    assert np.all(np.abs(few - ref[1:8]) <= SIGMA_AGREEMENT * scale[1:8])
    bad = A[:4].copy()
    bad[0, 2, 3], bad[1, 0, 0], bad[2, 5, 4] = np.nan, np.inf, -np.inf
    with np.errstate(invalid="ignore"):
        got = singular_values(bad)  # an entry not finite: NaN values, the other rows unchanged
    assert np.isnan(got[:3]).all() and np.all(np.abs(got[3] - ref[3]) <= SIGMA_AGREEMENT * scale[3])
    for k in (-440, -300, -254, -100, 100, 254, 300, 440):  # powers of two: the SVD's values scale exactly
        got, want = singular_values(A[7:40] * 2.0**k), ref[7:40] * 2.0**k
        assert np.all(np.abs(got - want) <= SIGMA_AGREEMENT * np.maximum(1.0, want[:, :1])), k


def test_singular_values_clustered_and_repeated(rng, check_path):
    """U·diag(σ)·Vᵀ with repeated and clustered values, σ = (2, 1, 1, 1e-3, 1e-9) and (1, 1, 1,
    1, 1e-12) within 1e-8 of each other: the rotations' orthogonality tolerance decides when a
    cluster is done (a tolerance 10⁶ times looser is 1.9e-12 off here), against the SVD."""
    n = 400
    U = np.linalg.qr(rng.normal(size=(n, 6, 6)))[0][:, :, :5]
    V = np.linalg.qr(rng.normal(size=(n, 5, 5)))[0]
    s = np.where(np.arange(n)[:, None] % 2 == 0, [2.0, 1.0, 1.0, 1e-3, 1e-9], [1.0, 1.0, 1.0, 1.0, 1e-12])
    s = s * (1.0 + 1e-8 * rng.uniform(-1, 1, (n, 5)))
    A = (U * s[:, None, :]) @ V
    ref = np.linalg.svd(A, compute_uv=False)
    assert np.all(np.abs(singular_values(A) - ref) <= SIGMA_AGREEMENT * np.maximum(1.0, ref[:, :1]))


def test_the_c_rotations_take_every_planner_jacobian(model):
    """The C path leaves none of the planner's Jacobians to numpy (a C that gave up on every
    matrix would pass the agreement tests on numpy's values)."""
    from irb6_plan import _native, plan
    from irb6_plan.task_io import example_path, load_task

    if not _native.status()["_check"]:
        pytest.skip("irb6_plan._check is not in use")
    from irb6_plan import _check

    traj = plan(load_task(example_path("paper_example")), verify=False, alternatives=False)
    _, _, J = model.tool_pass(link_to_urdf(traj.link_rad))
    assert _check.singular_values(np.ascontiguousarray(J), np.empty((len(J), 5))) == []


def test_generic_detector_matches_the_svd_on_ur5():
    erd = pytest.importorskip("example_robot_data")
    robot = erd.load("ur5")
    model, data = robot.model, robot.data
    fid = model.getFrameId("tool0")
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, (300, model.nq))
    q[:50, 4] = 10.0 ** rng.uniform(-15, -3, 50)
    jac = np.array([pin.computeFrameJacobian(model, data, qi, fid, pin.LOCAL_WORLD_ALIGNED) for qi in q])
    ref = np.linalg.svd(jac, compute_uv=False)
    rep = jacobian_singularity(model, data, q, fid)
    assert np.abs(rep.singular_values - ref).max() <= SIGMA_AGREEMENT


def test_planner_verification_agrees_with_pinocchio_row_by_row():
    """plan()'s Pinocchio columns agree with Pinocchio row by row on the shipped examples."""
    from irb6_plan import load_task
    from irb6_plan.plan2 import plan
    from irb6_plan.plan2.mfp import pose_matrix

    for name in ("paper_example", "mixed_rough", "spherical_accurate"):
        from irb6_plan.bench import example_path

        task = load_task(example_path(name))
        traj = plan(task)
        m = IRb6Pinocchio(task.tool)
        dp0, ang0 = _row_by_row_verify(m, traj.link_rad, pose_matrix(traj.position_m, traj.euler_rad))
        assert agree(traj.pinocchio_position_error_m, dp0)
        assert agree(traj.pinocchio_orientation_error_rad, ang0)
        assert np.abs(traj.sigma_min - _svd_singular_values(m, traj.link_rad)[:, -1]).max() <= SIGMA_AGREEMENT


# ----------------------------------------------------------------- the CSV writers, cell by cell


def _cellwise_csv(cols: dict) -> str:
    """The CSV of ``cols`` by its definition, one cell at a time: the header, then each row's
    cells (``'%.17g' % x`` of a float through np.char.mod, ``str`` of anything else) joined by
    ',' and ended by a newline. An independent oracle: it shares no code with the block writers
    (formatting.write_csv_columns' one ``%`` over a block's row format, its constant blocks,
    and the C rows of _csv17)."""
    cells = [np.char.mod("%.17g", v) if v.dtype.kind == "f" else v.astype(str) for v in cols.values()]
    rows = [",".join(r) for r in zip(*cells, strict=True)]
    return ",".join(cols) + "\n" + "\n".join(rows) + "\n"


@pytest.mark.parametrize("name,verify", [("paper_example", True), ("correction_free", True),
                                         ("mixed_rough", False)])
def test_csv_writer_is_the_csv_cell_by_cell(name, verify, csv_writer):
    """The paper's example (singular states), a shipped example with corrections, and one
    unverified (NaN columns)."""
    from irb6_plan import load_task
    from irb6_plan.bench import example_path
    from irb6_plan.plan2 import plan

    traj = plan(load_task(example_path(name)), verify=verify)
    if name == "paper_example":
        assert traj.summary.singular_fulcrum_count > 0
    if name == "correction_free":
        assert traj.summary.corrections_count > 0
    assert trajectory_csv_text(traj) == _cellwise_csv(traj.columns())


def test_csv_writer_is_the_csv_cell_by_cell_on_odd_values_and_many_rows(csv_writer):
    """More rows than a formatting block, and -0.0, inf, nan, subnormals, huge and tiny values."""
    from dataclasses import replace

    from irb6_plan.bench import scale_task
    from irb6_plan.plan2 import plan

    traj = plan(scale_task(8, 1e-5), verify=False)
    assert len(traj) > 4096
    t = traj.t_s.copy()
    odd = [-0.0, np.inf, -np.inf, np.nan, 5e-324, -2.2250738585072014e-308, 1e300, 1e16, 1e17,
           123456789012345678.0, 1e-5, 0.0001, 0.1, 1 / 3, -2.5, 3.0]
    t[: len(odd)] = odd
    odd_traj = replace(traj, t_s=t)
    assert trajectory_csv_text(odd_traj) == _cellwise_csv(odd_traj.columns())
    assert trajectory_csv_text(traj) == _cellwise_csv(traj.columns())


# ----------------------------------------------------------------- start-up


def _run_python(code: str) -> str:
    import os
    import subprocess
    import sys
    from pathlib import Path

    import irb6_plan

    src = str(Path(irb6_plan.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                          env=env).stdout


def test_help_and_import_do_not_import_numpy():
    out = _run_python(
        "import sys, contextlib, io\n"
        "import irb6_plan\n"
        "print('numpy' in sys.modules, irb6_plan.__version__)\n"
        "from irb6_plan.cli import main\n"
        "buf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n"
        "    try:\n"
        "        main(['--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print('numpy' in sys.modules, 'usage: irb6-plan' in buf.getvalue())\n")
    import irb6_plan

    assert out.split() == ["False", irb6_plan.__version__, "False", "True"]


def test_lazy_public_names_are_the_modules_objects():
    import tomllib
    from pathlib import Path

    import irb6_plan
    from irb6_plan import kinematics, params, rotations

    assert irb6_plan.forward_kinematics is kinematics.forward_kinematics
    assert irb6_plan.IRB6 is params.IRB6 and irb6_plan.wrap_angle is rotations.wrap_angle
    for name in irb6_plan.__all__:
        assert getattr(irb6_plan, name) is not None
        assert name in dir(irb6_plan)
    ns: dict = {}
    exec("from irb6_plan import *", ns)
    assert set(irb6_plan.__all__) <= set(ns)
    assert irb6_plan.trajectory.Trajectory  # submodules load on attribute access
    with pytest.raises(AttributeError):
        irb6_plan.no_such_name  # noqa: B018
    pyproject = Path(irb6_plan.__file__).resolve().parents[2] / "pyproject.toml"
    if pyproject.is_file():  # a source tree: the version is read from _version.py
        meta = tomllib.loads(pyproject.read_text())
        assert meta["project"]["dynamic"] == ["version"]
        assert meta["tool"]["setuptools"]["dynamic"]["version"]["attr"] == "irb6_plan._version.__version__"
    out = _run_python("import irb6_plan, sys; from irb6_plan import forward_kinematics; "
                      "print(irb6_plan.forward_kinematics is forward_kinematics, 'numpy' in sys.modules)")
    assert out.split() == ["True", "True"]


# ----------------------------------------------------------------- one pose, all branches


def _edge_poses(rng, n: int, tool: Tool, limits) -> np.ndarray:
    """Poses (n, 4, 4): random in the limits, at limit corners and faces, at singular states
    (stretched, roll vertical, wrist on the column axis, Θ'5 at the window's edges), out of
    reach, off the constraint, and with random rotations."""
    from irb6_plan.rotations import euler_zyz_to_matrix

    lo, hi = limits.lower_array, limits.upper_array
    th = rng.uniform(lo - 0.2, hi + 0.2, (n, 5))
    k = n // 10
    corners = rng.integers(0, 2, (k, 5))
    th[:k] = np.where(corners, hi, lo)
    face = rng.integers(0, 5, k)
    th[k:2 * k][np.arange(k), face] = np.where(rng.integers(0, 2, k), hi[face], lo[face])
    th[2 * k:3 * k, 2] = th[2 * k:3 * k, 1] + rng.choice([0.0, 1e-13, np.pi], k)
    th[3 * k:4 * k, 3] = rng.choice([-np.pi / 2, np.pi / 2], k) + rng.choice([0.0, 1e-12, 1e-7], k)
    th[4 * k:5 * k, 4] = rng.choice([lo[4], hi[4], lo[4] + 2 * np.pi, hi[4] - 2 * np.pi, 0.0], k)
    T = forward_kinematics(th, tool)
    # The wrist on the column axis: the flange straight above the shoulder (l6 = 0 only).
    T[5 * k:6 * k] = forward_kinematics(np.tile([0.3, -np.pi / 2, -np.pi / 2, 0.4, 1.0], (k, 1)), tool)
    T[5 * k:6 * k:2] = forward_kinematics(np.tile([0.3, -np.pi / 2, -np.pi / 2, np.pi / 2, 1.0], (k, 1))[::2], tool)
    T[6 * k:7 * k, :3, 3] *= rng.uniform(1.5, 3.0, (k, 1))  # out of reach
    T[7 * k:8 * k, :3, :3] = euler_zyz_to_matrix(rng.uniform(-np.pi, np.pi, (k, 3)))  # any rotation
    T[8 * k:8 * k + 5, :3, 3] = 0.0  # the tool point at the base origin
    return T


def _theta_ties(s: np.ndarray, limits, ltol: float = 1e-9, eps: float = 1e-10) -> np.ndarray:
    """Which of the sets of solutions Θ' ``s`` (..., k, 5) [rad] hold a tie (docs/performance.md,
    "What is exact and what agrees"): a Θ' within ``eps`` of a joint limit (± ``ltol``), or Θ'5
    within ``eps`` of its window's edges or of the twins' switch (edge + π)."""
    t = s.copy()
    c = limits.roll_coupling
    if c:
        t[..., 4] = t[..., 4] + c * t[..., 3]
    lo, hi = limits.lower_array, limits.upper_array
    with np.errstate(invalid="ignore"):
        at_limit = ((np.abs(t - (lo - ltol)) <= eps) | (np.abs(t - (hi + ltol)) <= eps)).any(axis=(-1, -2))
        w = np.mod(s[..., 4] - (lo[4] - c * s[..., 3]), np.pi)  # 0 or π: an edge, or the twins' switch
        return at_limit | (np.minimum(w, np.pi - w) <= eps).any(axis=-1)


def _ties(ref, limits, ctol: float = 1e-9, ltol: float = 1e-9, eps: float = 1e-10) -> np.ndarray:
    """Poses (n,) of a batched IKResult ``ref`` where a discrete outcome is a tie: a solution's
    (:func:`_theta_ties`), the residual within ``eps`` [m] of ``ctol``, the rotation error within
    ``eps`` of ROTATION_TOL, or a singular state's test within ``eps`` of its bound."""
    from irb6_plan.kinematics import singular_states

    with np.errstate(invalid="ignore"):
        at_tol = (np.abs(np.abs(ref.residual_m) - ctol) <= eps) | (np.abs(ref.rotation_error - ROTATION_TOL) <= eps)
    kw = {"limits": limits, "robot": ref.robot}
    at_state = singular_states(ref.theta, 1e-6 - eps, **kw) != singular_states(ref.theta, 1e-6 + eps, **kw)
    return _theta_ties(ref.solutions, limits, ltol, eps) | at_tol | at_state


_FIELDS = ("theta", "valid", "residual_m", "reachable", "solutions", "solutions_valid", "states", "rotation_error")


def _one_by_one(T, tool, limits, robot, ctol: float = 1e-9, ltol: float = 1e-9) -> dict:
    """inverse_kinematics of each pose (n, 4, 4) alone, its fields stacked (n, ...); each result
    also checked to be an ordinary IKResult of the pose, with the types of the batched path's."""
    from irb6_plan import inverse_kinematics

    out = {name: [] for name in _FIELDS}
    for Ti in T:
        r = inverse_kinematics(Ti, tool, limits=limits, constraint_tol=ctol, limit_tol=ltol, robot=robot)
        assert r.pose is Ti and r.tool is tool and r.limits is limits and r.robot is robot
        for name in _FIELDS:
            out[name].append(getattr(r, name))
    assert type(r.valid) is np.bool_ and type(r.residual_m) is np.float64 and type(r.rotation_error) is np.float64
    assert r.states.dtype == np.int64 and r.states.shape == () and r.solutions_valid.dtype == bool
    assert r.theta.flags.writeable and r.solutions.flags.writeable
    return {name: np.array(v) for name, v in out.items()}


def _assert_agree_off_ties(one: dict, ref, ties: np.ndarray, what: str) -> None:
    """The stacked single-pose fields ``one`` against the batched IKResult ``ref`` by the rule
    (helpers.agree: floats within KERNEL_ATOL/RTOL, NaN as NaN, the rest exactly) on every pose
    that is not at a tie."""
    off = ~ties
    for name in _FIELDS:
        assert_agree(one[name][off], np.asarray(getattr(ref, name))[off], f"{what}: {name}")


def _single_pose_cases():
    from irb6_plan.params import IRB6, IRP6P, JointLimits

    narrow = JointLimits(IRB6.limits.lower[:4] + (-2.0,), IRB6.limits.upper[:4] + (3.5,))  # a Θ'5 window off ±π
    wide5 = JointLimits(IRB6.limits.lower[:4] + (-4.0,), IRB6.limits.upper[:4] + (4.0,))  # Θ'5 twins inside
    half_turns = JointLimits(IRB6.limits.lower[:4] + (-np.pi,), IRB6.limits.upper[:4] + (np.pi,))  # Θ'5 in [−π, π)
    return [(IRB6, IRB6.limits, Tool()), (IRB6, IRB6.limits, Tool(0.05, 0.16)), (IRB6, narrow, Tool(-0.12, 0.03)),
            (IRB6, wide5, Tool(0.05, 0.16)), (IRB6, half_turns, Tool(0.05, 0.16)), (IRP6P, IRP6P.limits, Tool()),
            (IRP6P, IRP6P.limits, Tool(0.07, 0.1))]


@pytest.mark.parametrize("case", range(7))
def test_single_pose_ik_agrees_with_the_batched_path(case, rng, ik_path):
    """One pose alone (the C kernel, or the numpy path without it) against the same poses in one
    batched numpy call, by the rule: both robots (the IRp-6's coupled Θ'5 window), Θ'5 windows
    off ±π and wider than a turn, tools with l6 and λ6; limit corners and faces, singular
    states, the wrist on the column axis, Θ'5 at its window's edges, exact zeros in atan2,
    unreachable, not rigid, overflowing and tiny poses. Every discrete outcome is the same off
    the ties (which the generators hit on purpose and which are counted, not compared)."""
    import warnings

    from irb6_plan.kinematics.inverse import inverse_kinematics_array

    robot, limits, tool = _single_pose_cases()[case]
    T = np.concatenate([_edge_poses(rng, 600, tool, limits), _huge_poses(rng, 60),
                        _column_axis_poses(rng, 90, tool, robot), _theta5_edge_poses(rng, 150, tool, limits),
                        _odd_poses(rng, 200), _planar_poses(rng, 90)])
    if ik_path == "python":  # numpy's path pose by pose is slow: one in four of the poses
        T = T[::4]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warns where a pose's arithmetic overflows
        one = _one_by_one(T, tool, limits, robot)
        ref = inverse_kinematics_array(T, tool, limits, 1e-9, 1e-9, robot=robot)
    ties = _ties(ref, limits)
    _assert_agree_off_ties(one, ref, ties, f"{robot.name}, {limits}, {tool}")
    assert ties.mean() < 0.4  # most poses are compared (the generators aim at the Θ'5 edges)
    off = ~ties
    share = len(T) / 1190  # the python path compares a quarter of the poses
    for seen, least in ((ref.valid[off].sum(), 100), ((~ref.reachable[off]).sum(), 50),
                        ((ref.rotation_error[off] > ROTATION_TOL).sum(), 50), ((ref.states[off] != 0).sum(), 50),
                        (np.isnan(ref.solutions[off]).any(axis=(-1, -2)).sum(), 3)):
        assert seen >= int(least * share), (seen, least)


@pytest.mark.parametrize("case", range(7))
def test_batched_ik_in_the_c_module_agrees_with_numpy(case, rng):
    """A batch of poses through inverse_kinematics (the C module's eight branches around numpy's
    arctan2, in chunks) against the numpy reference, inverse_kinematics_array, on the cases of
    the single-pose test (both robots, Θ'5 windows, tools), by the rule off the ties; strided
    poses and a batch of shape (a, b, 4, 4) too."""
    import warnings

    from irb6_plan import _native, inverse_kinematics
    from irb6_plan.kinematics import inverse

    if not _native.status()["_ik1"]:
        pytest.skip("irb6_plan._ik1 is not in use (tests/test_native.py says why)")
    robot, limits, tool = _single_pose_cases()[case]
    T = np.concatenate([_edge_poses(rng, 600, tool, limits), _huge_poses(rng, 60),
                        _column_axis_poses(rng, 90, tool, robot), _theta5_edge_poses(rng, 150, tool, limits),
                        _odd_poses(rng, 200), _planar_poses(rng, 90)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warns where a pose's arithmetic overflows
        ref = inverse.inverse_kinematics_array(T, tool, limits, 1e-9, 1e-9, robot=robot)
        got = inverse_kinematics(T, tool, limits=limits, constraint_tol=1e-9, limit_tol=1e-9, robot=robot)
        big = np.zeros((len(T), 8, 8))
        big[:, ::2, 1::2] = T
        strided = inverse_kinematics(big[:, ::2, 1::2], tool, limits=limits, constraint_tol=1e-9, limit_tol=1e-9,
                                     robot=robot)
        shaped = inverse_kinematics(T[:1188].reshape(4, 297, 4, 4), tool, limits=limits, constraint_tol=1e-9,
                                    limit_tol=1e-9, robot=robot)
    ties = _ties(ref, limits)
    for res in (got, strided):
        _assert_agree_off_ties({name: np.asarray(getattr(res, name)) for name in _FIELDS}, ref, ties, f"case {case}")
    assert shaped.theta.shape == (4, 297, 5) and shaped.solutions.shape == (4, 297, 8, 5)
    assert_agree(shaped.theta.reshape(-1, 5), got.theta[:1188], "a (4, 297) batch")
    assert ties.mean() < 0.4


def test_single_pose_ik_tolerances_strides_and_number_types(rng, ik_path):
    """One pose with other tolerances (0 as an int, wide, NaN: nothing valid), strided and
    Fortran-ordered poses, numpy scalars in the limits and the tolerances, and tools whose
    lengths overflow the arithmetic: the batched numpy path's results by the rule."""
    import warnings
    from dataclasses import replace

    from irb6_plan.kinematics.inverse import inverse_kinematics_array
    from irb6_plan.params import IRB6, IRP6P, JointLimits

    T = np.concatenate([_edge_poses(rng, 150, TOOL, IRB6.limits), _theta5_edge_poses(rng, 30, TOOL, IRB6.limits)])
    P = np.concatenate([_huge_poses(rng, 40), _odd_poses(rng, 40)])
    if ik_path == "python":  # numpy's path pose by pose is slow: one in four of the poses
        T, P = T[::4], P[::4]
    for ctol, ltol in ((0, 0), (1e-3, 0.02), (float("nan"), 1e-9), (np.float64(1e-6), np.float32(1e-9))):
        one = _one_by_one(T, TOOL, IRB6.limits, IRB6, ctol, ltol)
        ref = inverse_kinematics_array(T, TOOL, IRB6.limits, ctol, ltol)
        _assert_agree_off_ties(one, ref, _ties(ref, IRB6.limits, ctol, ltol), f"tolerances {ctol}, {ltol}")
        assert one["valid"].any() == (ctol == ctol)  # a NaN tolerance: nothing is valid
    big = np.zeros((len(T), 8, 8))
    big[:, ::2, 1::2] = T
    ref = inverse_kinematics_array(T, TOOL, IRB6.limits, 1e-9, 1e-9)
    for S in (big[:, ::2, 1::2], np.asfortranarray(T.transpose(1, 2, 0)).transpose(2, 0, 1)):
        assert not S[0].flags.c_contiguous
        _assert_agree_off_ties(_one_by_one(S, TOOL, IRB6.limits, IRB6), ref, _ties(ref, IRB6.limits), "strided")
    np_limits = JointLimits(tuple(np.float64(v) for v in IRB6.limits.lower), IRB6.limits.upper)
    coupled = replace(IRP6P.limits, roll_coupling=np.float64(IRP6P.limits.roll_coupling))
    for limits, robot in ((np_limits, IRB6), (coupled, IRP6P)):
        ref = inverse_kinematics_array(T, TOOL, limits, 1e-9, 1e-9, robot=robot)
        _assert_agree_off_ties(_one_by_one(T, TOOL, limits, robot), ref, _ties(ref, limits), "numpy scalars")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for tool in (_unchecked_tool(1e300, -1e300), _unchecked_tool(-1.7e308, 1e-320),
                     _unchecked_tool(5e-324, 1.7e308)):
            ref = inverse_kinematics_array(P, tool, IRB6.limits, 1e-9, 1e-9)
            _assert_agree_off_ties(_one_by_one(P, tool, IRB6.limits, IRB6), ref, _ties(ref, IRB6.limits), f"{tool}")


def test_single_pose_ik_keeps_the_errors_and_list_input(ik_path):
    from irb6_plan import KinematicsInputError, inverse_kinematics

    T = forward_kinematics(np.deg2rad([10, -70, 20, 10, 30]), TOOL)
    assert agree(inverse_kinematics(T.tolist(), TOOL).theta, inverse_kinematics(T, TOOL).theta)
    bad = T.copy()
    bad[1, 2] = np.nan
    with pytest.raises(KinematicsInputError, match="finite"):
        inverse_kinematics(bad, FLANGE)
    with pytest.raises(KinematicsInputError, match="shape"):
        inverse_kinematics(np.eye(3), FLANGE)
    big = T.copy()
    big[3, :3] = [1e308, 1e308, 0.0]  # finite, but its sum overflows: the batched path decides
    assert inverse_kinematics(big, TOOL).solutions.shape == (8, 5)


# ----------------------------------------------------------------- bounded AIFP evaluation


def test_aifp_evaluation_in_chunks_agrees_by_the_rule(monkeypatch):
    from irb6_plan import load_task
    from irb6_plan.bench import example_path
    from irb6_plan.plan2 import aifp, plan

    task = load_task(example_path("spherical_accurate"))
    small = plan(task, verify=False)
    monkeypatch.setattr(aifp, "EVALUATE_CHUNK", 10**9)
    whole = plan(task, verify=False)
    assert (small.kind == "AIFP").sum() > 1000 // 20
    for name in ("t_s", "position_m", "euler_rad", "link_rad", "tube_distance_m", "orientation_error_rad"):
        assert agree(getattr(small, name), getattr(whole, name)), name
    monkeypatch.setattr(aifp, "EVALUATE_CHUNK", 7)
    tiny = plan(task, verify=False)
    assert agree(tiny.link_rad, whole.link_rad) and agree(tiny.position_m, whole.position_m)


# ----------------------------------------------------------------- the planner's bulk passes


def test_pinocchio_bulk_pass_agrees_with_the_row_loop(model, rng, check_path):
    """tool_frames_bulk (the C loop, or one placement lookup and lists stacked) against
    tool_frames_into (row stores): the same Pinocchio calls, the same values."""
    theta = _hard_configurations(rng, 3000)
    q = link_to_urdf(theta)
    p, R, J = np.empty((len(q), 3)), np.empty((len(q), 3, 3)), np.empty((len(q), 6, 5))
    model.tool_frames_into(q, p, R, J)
    H, Jb = model.tool_frames_bulk(q)
    assert agree(Jb, J) and agree(H[:, :3, :3], R) and agree(H[:, :3, 3], p)
    assert agree(H[:, 3], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (len(q), 4)))
    H0, J0 = model.tool_frames_bulk(q[:0])
    assert H0.shape == (0, 4, 4) and J0.shape == (0, 6, 5)
    p1, R1, J1 = model.tool_pass(q[7:8])
    assert agree(p1, p[7:8]) and agree(R1, R[7:8]) and agree(J1, J[7:8])
    v = model.verify(theta, forward_kinematics(theta, model.tool), sigma_min=True)
    dp0, ang0 = _row_by_row_verify(model, theta, forward_kinematics(theta, model.tool))
    assert agree(v.position_error_m, dp0) and agree(v.orientation_error_rad, ang0)


def test_state_names_equal_the_row_by_row_names():
    from irb6_plan.kinematics import SingularState
    from irb6_plan.trajectory_columns import state_names

    flags = np.array([0, 1, 2, 3, 4, 8, 16, 31, 0, 5, 31, 1], dtype=np.int64)
    want = np.array(["+".join(SingularState.describe(int(f))) for f in flags])  # one row at a time
    got = state_names(flags)
    assert got.dtype == want.dtype and agree(got, want)
    assert state_names(np.zeros(4, dtype=np.int64)).dtype == np.array(["", "", "", ""]).dtype
    empty = state_names(np.zeros(0, dtype=np.int64))
    assert empty.dtype == np.array([]).dtype and empty.size == 0


def test_csv_constant_columns_are_the_csv_cell_by_cell(rng, csv_writer):
    """Constant blocks (0.0 beside -0.0, NaNs of two payloads, '%' in a text), all-constant
    rows, blocks of one row, and a varying column, against the CSV cell by cell."""
    import io

    from irb6_plan.formatting import write_csv_columns

    n = 50
    nan2 = np.frombuffer(np.array([0x7FF8000000000001], dtype=np.int64).tobytes(), dtype=np.float64)[0]
    cols = {
        "zero": np.zeros(n), "mixed_zero": np.where(np.arange(n) < 20, 0.0, -0.0),
        "nan": np.full(n, np.nan), "nans": np.where(np.arange(n) % 7 == 0, nan2, np.nan),
        "pct": np.array(["a%sb"] * n), "pct2": np.array(["%d" if i % 2 else "%%" for i in range(n)]),
        "int": np.full(n, 3, dtype=np.int64), "x": rng.normal(size=n), "one_third": np.full(n, 1 / 3),
    }
    for block in (1, 3, 20, 4096):
        buf = io.BytesIO()
        write_csv_columns(buf, cols, block)
        assert buf.getvalue().decode() == _cellwise_csv(cols), block
        const = {k: v for k, v in cols.items() if k in ("zero", "pct", "int", "one_third")}
        buf = io.BytesIO()
        write_csv_columns(buf, const, block)
        assert buf.getvalue().decode() == _cellwise_csv(const), block
    buf = io.BytesIO()
    write_csv_columns(buf, {k: v[:0] for k, v in cols.items()})
    assert buf.getvalue().decode() == _cellwise_csv({k: v[:0] for k, v in cols.items()})


def test_chunked_aifp_stages_agree_by_the_rule(monkeypatch):
    """The AIFPs' Euler angles, orientation errors and nearest ideal points in chunks (and
    the column-wise merge) against one whole-array call, on line, cylindrical and spherical
    segments."""
    from irb6_plan import load_task
    from irb6_plan.bench import example_path, scale_task
    from irb6_plan.plan2 import generate, plan
    from irb6_plan.plan2.table import FulcrumTable

    def sorted_merge(main, aifps):  # the merge by its definition: concatenate, then a stable sort
        table = FulcrumTable.concat([main, FulcrumTable(**aifps)])
        return table.take(np.argsort(table.key, kind="stable"))

    for task in (load_task(example_path("spherical_accurate")), scale_task(6, 1e-5)):
        small = plan(task, verify=False)
        monkeypatch.setattr(generate, "merge_path_order", sorted_merge)
        whole = plan(task, verify=False)
        monkeypatch.undo()
        assert (whole.kind == "AIFP").sum() > 2 * 17  # more than two chunks below
        for name in ("t_s", "position_m", "ideal_m", "euler_rad", "link_rad", "orientation_error_rad", "kind"):
            assert agree(getattr(small, name), getattr(whole, name)), name
        monkeypatch.setattr(generate, "AIFP_CHUNK", 17)
        monkeypatch.setattr(generate.aifp_orientation, "__defaults__", (17,))
        monkeypatch.setattr(generate.nearest_points, "__defaults__", (17,))
        tiny = plan(task, verify=False)
        monkeypatch.undo()
        monkeypatch.setattr(generate.aifp_orientation, "__defaults__", (10**9,))
        monkeypatch.setattr(generate.nearest_points, "__defaults__", (10**9,))
        big = plan(task, verify=False)
        monkeypatch.undo()
        for name in ("ideal_m", "euler_rad", "orientation_error_rad"):
            assert agree(getattr(tiny, name), getattr(big, name)), name
            assert agree(getattr(small, name), getattr(big, name)), name


# ----------------------------------------------------------------- poses for the single-pose comparisons


def _huge_poses(rng, n: int) -> np.ndarray:
    """Finite poses whose products overflow (inf, then NaN inside the formulas) and tiny ones."""
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3] = rng.normal(size=(n, 3, 4)) * 10.0 ** rng.uniform(-300, 300, (n, 3, 4)) * (rng.random((n, 3, 4)) < 0.3)
    T[: n // 2, :3, :3] += np.eye(3)
    return T


def _column_axis_poses(rng, n: int, tool: Tool, robot) -> np.ndarray:
    """Poses whose wrist centre is on the column axis (x = y = 0, or within 1e-13 of it): any
    rotation, a third with the roll axis vertical (then Θ'1 = 0) or nearly so."""
    from irb6_plan.rotations import euler_zyz_to_matrix

    R = euler_zyz_to_matrix(rng.uniform(-np.pi, np.pi, (n, 3)))
    k = n // 3
    tilt = rng.choice([0.0, np.pi, 1e-13, 1e-12, 5e-12], k)  # a vertical roll axis, or nearly
    R[:k] = euler_zyz_to_matrix(np.stack([rng.uniform(-np.pi, np.pi, k), tilt, rng.uniform(-np.pi, np.pi, k)], -1))
    w = np.zeros((n, 3))
    w[:, 2] = rng.uniform(-0.5, 1.5, n)
    w[::2, :2] = rng.choice([0.0, 1e-13, -3e-13], (len(w[::2]), 2))
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = w + tool.l6 * R[:, :, 0] + (robot.lambda5 + tool.lambda6) * R[:, :, 2]
    return T


def _unchecked_tool(l6: float, lambda6: float) -> Tool:
    """A Tool past the bound Tool itself refuses (longer than the arm): the kernels' arithmetic
    on overflowing tools, which the API no longer takes but the kernels still must not split on."""
    tool = object.__new__(Tool)
    object.__setattr__(tool, "l6", l6)
    object.__setattr__(tool, "lambda6", lambda6)
    return tool


def _theta5_edge_poses(rng, n: int, tool: Tool, limits) -> np.ndarray:
    """Poses with Θ'5 at its window's edges (coupled with Θ'4 on the IRp-6), exactly, one ulp
    off, or a turn away."""
    th = rng.uniform(limits.lower_array, limits.upper_array, (n, 5))
    lo5, hi5 = limits.theta5_bounds(th[:, 3])
    edge = np.where(rng.integers(0, 2, n), lo5, hi5)
    th[:, 4] = edge + rng.choice([0.0, 4e-16, -4e-16, 2 * np.pi, -2 * np.pi, 1e-9, -1e-9], n)
    return forward_kinematics(th, tool)


def _planar_poses(rng, n: int) -> np.ndarray:
    """Poses in the x-z plane (tool point, x and z axes: y components exactly 0), turned
    about y by multiples of 90° or at random: atan2 meets exact zeros (Θ'1 = 0 or π,
    Θ'5 = 0 or ±π, the ends of a (−π, π] window)."""
    beta = rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2, 1e-13], n)
    beta[::3] = rng.uniform(-np.pi, np.pi, len(beta[::3]))
    c, s = np.cos(beta), np.sin(beta)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = c, s, -s, c
    T[1::2, :3, :3] = T[1::2, :3, :3] @ np.diag([-1.0, -1.0, 1.0])  # turned about z by π
    T[:, 0, 3] = rng.choice([-1.0, 1.0], n) * rng.uniform(0.0, 1.3, n)
    T[:, 2, 3] = rng.uniform(-0.5, 1.5, n)
    return T


def _odd_poses(rng, n: int) -> np.ndarray:
    """Random rotations anywhere in a 4 m box (mostly unreachable and off the constraint),
    rotations that are not (scaled, sheared, a bottom row not 0 0 0 1), tiny values, and
    finite entries whose sum overflows."""
    from irb6_plan.rotations import euler_zyz_to_matrix

    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = euler_zyz_to_matrix(rng.uniform(-np.pi, np.pi, (n, 3)))
    T[:, :3, 3] = rng.uniform(-2.0, 2.0, (n, 3))
    k = n // 4
    T[:k, :3, :3] *= rng.choice([1.0 + 1e-7, 0.5, 1.0 - 1e-12, -1.0], (k, 1, 1))
    T[k:2 * k, :3, :3] += rng.normal(size=(k, 3, 3)) * 10.0 ** rng.uniform(-12, -3, (k, 1, 1))
    T[2 * k:3 * k, 3] += rng.normal(size=(k, 4)) * (rng.random((k, 4)) < 0.5) * 1e-6
    T[3 * k:, :3, 3] *= 10.0 ** rng.uniform(-320, -290, (n - 3 * k, 1))
    rows, cols = rng.integers(0, 4, (2, 20)), rng.integers(0, 4, (2, 20))  # finite, their sum is not
    T[-20:][np.arange(20), rows[0], cols[0]] = 1.5e308
    T[-20:][np.arange(20), rows[1], (cols[0] + 1 + cols[1] % 3) % 4] = 1.5e308
    return T


# ----------------------------------------------------------------- bounded peak memory: blocks against whole arrays
# The references below compute each quantity on the whole arrays at once, by its definition
# (finite differences, the chord test, the limit test on every row): independent of the
# block loops under test, which split the rows and carry the running maxima.


def _whole_array_peaks(t, coords_list):
    """The peak speeds and accelerations of each of ``coords_list`` over times ``t`` [s] and
    their rows, from finite differences of the whole arrays."""
    peaks, where = [], []
    for coords in coords_list:
        dt = np.diff(t)
        v = np.diff(coords, axis=0) / dt[:, None]
        a = np.diff(v, axis=0) / (0.5 * (dt[:-1] + dt[1:]))[:, None]
        if len(a) == 0:
            a = np.zeros((1, 5))
        else:
            a = np.vstack([np.zeros((1, 5)), a])
        for x in (np.abs(v), np.abs(a)):
            j = np.argmax(x, axis=0)
            peaks.append(x[j, np.arange(5)])
            where.append(j)
    return np.array(peaks), np.array(where)


def test_feasibility_in_blocks_agrees_by_the_rule(monkeypatch, rng):
    """Blocks of 1, 2, 17 spans and one block, against the whole-array code: on a plan, on
    two and three fulcrums, on ties (the first largest wins), and on repeated times (inf and
    NaN: the first NaN wins, as np.argmax says)."""
    from types import SimpleNamespace

    from irb6_plan import feasibility as feasibility_module
    from irb6_plan import load_task, servo
    from irb6_plan.bench import example_path
    from irb6_plan.plan2 import plan

    traj = plan(load_task(example_path("paper_example")), verify=False)
    cases = [(traj.t_s, traj.actuator_rad, traj.link_rad)]
    for n in (2, 3, 40):
        t = np.cumsum(rng.uniform(0.001, 0.01, n))
        cases.append((t, rng.normal(size=(n, 5)), np.round(rng.normal(size=(n, 5)), 1)))  # rounded: ties
    t = np.cumsum(rng.uniform(0.001, 0.01, 60))
    t[30] = t[29]  # a zero span: inf speeds, and NaN where the coordinate stays (0 / 0)
    q = rng.normal(size=(60, 5))
    q[30, 0] = q[29, 0]
    cases.append((t, q, q.copy()))
    for t, act, link in cases:
        view = SimpleNamespace(task=traj.task, t_s=t, actuator_rad=act, link_rad=link)
        with np.errstate(divide="ignore", invalid="ignore"):  # the repeated times
            peak, idx = _whole_array_peaks(np.asarray(t, dtype=float), (act, link))
            for chunk in (1, 2, 17, 10**9):
                monkeypatch.setattr(feasibility_module, "FEASIBILITY_CHUNK", chunk)
                f = servo.feasibility(view)
                assert agree(f.peak, peak) and agree(f.index, idx + 1), (len(t), chunk)
                assert f.index.dtype == (idx + 1).dtype and agree(f.t_s, np.asarray(t)[idx])
    assert np.isnan(peak).any() and np.isinf(peak).any()  # the last case has NaN and inf peaks


def _whole_array_chord_distance(table, aifp):
    """Each AIFP's distance [m] to the chord between the main fulcrums around it."""
    from irb6_plan.paths import distance_to_chord

    main_rows = np.flatnonzero(~aifp)
    rows = np.flatnonzero(aifp)
    after = main_rows[np.searchsorted(main_rows, rows)]
    before = main_rows[np.searchsorted(main_rows, rows) - 1]
    return distance_to_chord(table.position_m[rows], table.position_m[before], table.position_m[after])


def _joints_at_limit_on_every_row(task, arrays):
    """The corrected rows' joints at a limit (1-based, as the summary has them): the limit test
    on every row, then the corrected rows taken."""
    limits = task.robot.limits
    rows = np.flatnonzero(arrays["corrected"])
    link = arrays["link_rad"]
    lo = np.broadcast_to(limits.lower_array, link.shape).copy()
    hi = np.broadcast_to(limits.upper_array, link.shape).copy()
    lo[:, 4], hi[:, 4] = limits.theta5_bounds(link[:, 3])
    at_limit = (np.abs(link - lo) < 1e-9) | (np.abs(link - hi) < 1e-9)
    return {int(j + 1): tuple(int(k) + 1 for k in np.flatnonzero(at_limit[j])) for j in rows}


@pytest.mark.parametrize("name", ["spherical_accurate", "correction_free", "mixed_rough"])
def test_trajectory_columns_in_blocks_agree_by_the_rule(monkeypatch, name):
    """verify_table's row-wise columns (actuator coordinates, distances, singular states, the
    AIFPs' chord distances) in blocks of 17 rows against the whole arrays; the corrections'
    joints at a limit from the corrected rows against the test on every row."""
    from irb6_plan import load_task
    from irb6_plan.actuators import to_actuators
    from irb6_plan.bench import example_path
    from irb6_plan.kinematics import singular_states
    from irb6_plan.plan2 import generate, plan
    from irb6_plan.plan2.table import FulcrumTable
    from irb6_plan.summary import KIND_AIFP

    task = load_task(example_path(name))
    tables = []
    real_verify = generate.verify_table
    monkeypatch.setattr(generate, "verify_table", lambda table, *a: tables.append(table) or real_verify(table, *a))
    monkeypatch.setattr(generate, "TABLE_CHUNK", 17)
    traj = plan(task, verify=False)
    table: FulcrumTable = tables[0]
    aifp = table.kind == KIND_AIFP
    assert len(traj) > 3 * 17 and (aifp.sum() > 17 or name == "correction_free")
    path_d = np.linalg.norm(table.position_m - table.ideal_m, axis=-1)
    tube_d = np.zeros(len(table))
    if aifp.any():
        tube_d[aifp] = _whole_array_chord_distance(table, aifp)
    want = {"actuator_rad": to_actuators(table.link_rad, robot=task.robot), "path_distance_m": path_d,
           "correction_m": np.where(table.corrected, path_d, 0.0), "tube_distance_m": tube_d,
           "states": singular_states(table.link_rad, robot=task.robot)}
    for k, v in want.items():
        new = getattr(traj, k)
        assert new.dtype == v.dtype and new.shape == v.shape and agree(new, v), k
    at_limit = _joints_at_limit_on_every_row(task, vars(traj))
    assert {c.index: c.joints_at_limit for c in traj.summary.corrections} == at_limit
    assert (len(at_limit) > 100) == (name == "correction_free")


# ------------------------------------------------- the optional C kernel of inverse_kinematics_batch


def _batch_both(T, tool, **kw):
    """inverse_kinematics_batch on the C path (irb6_plan._ik1's kernel) and on the numpy
    path (``_native.pure_python("_ik1")``), warnings of overflowing poses silenced on both."""
    import warnings

    from irb6_plan import _native
    from irb6_plan.kinematics import inverse

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = inverse.inverse_kinematics_batch(T, tool, **kw)
        with _native.pure_python("_ik1"):
            want = inverse.inverse_kinematics_batch(T, tool, **kw)
    return got, want


def _batch_poses(rng, n: int, tool: Tool, robot) -> np.ndarray:
    """Poses (n, 4, 4) for the batch comparison: _edge_poses' (limits, singular states, Θ'5 at
    its window's edges, unreachable, any rotation) of ``robot``, and then some with the wrist
    exactly on the column axis, not rigid, reflected, overflowing, and Θ'5 at the coupled
    window's edge (Θ'5 + c·Θ'4 at the bounds)."""
    limits = robot.limits
    T = _edge_poses(rng, n, tool, limits)
    lo, hi = limits.lower_array, limits.upper_array
    k = n // 20
    th = rng.uniform(lo, hi, (k, 5))
    if limits.roll_coupling:
        th[:, 4] = np.where(rng.integers(0, 2, k), lo[4], hi[4]) - limits.roll_coupling * th[:, 3]
        th[:, 4] = np.nextafter(th[:, 4], th[:, 4] + rng.choice([-1.0, 0.0, 1.0], k))
    T[:k] = forward_kinematics(th, tool, robot=robot)
    R = forward_kinematics(rng.uniform(lo, hi, (k, 5)), tool, robot=robot)
    kk = robot.lambda5 + tool.lambda6
    R[:, :2, 3] = kk * R[:, :2, 2] + tool.l6 * R[:, :2, 0]  # the wrist on the column axis, ρ ~ 1e-17
    T[k:2 * k:997] = R[::997]  # sparse: some chunks have one (numpy then computes that chunk)
    T[2 * k:3 * k, :3, :3] += rng.normal(size=(k, 3, 3)) * rng.choice([1e-9, 4e-7, 1e-3], (k, 1, 1))
    T[3 * k:4 * k, :3, 1] *= -1  # det R = -1
    T[4 * k:5 * k, 3, :3] = rng.normal(size=(k, 3)) * 1e-8
    T[5 * k:6 * k] *= 10.0 ** rng.uniform(150, 300, (k, 1, 1))  # inf, inf - inf, NaN angles
    T[6 * k:7 * k, :3, 3] *= 10.0 ** rng.uniform(150, 300, (k, 1))
    return T[rng.permutation(n)]


def test_batch_c_module_is_in_use():
    """The C kernel runs unless IRB6_PLAN_PURE_PYTHON is set: a missing module fails here
    (tests/test_native.py: test_ik1_is_built says how to build it)."""
    from irb6_plan import _native
    from irb6_plan.kinematics import inverse

    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert inverse._ik1 is not None and {"solve", "batch_prepare", "batch_finish"} <= set(dir(inverse._ik1))


@pytest.mark.parametrize("robot", [params.IRB6, params.IRP6P], ids=lambda r: r.name)
def test_batch_c_path_agrees_with_numpys(rng, robot):
    """inverse_kinematics_batch with the C kernel against the numpy code on 60,000 poses of
    every kind (_batch_poses), three tools, chunks of 16384, 4096 and 7 poses (3,000), one and
    two threads, with and without ``out``: Θ' (NaNs included) and ``valid`` by the rule, off
    the ties (Θ'5 on its window's edge, where the two atan2 may put it a turn apart)."""
    from irb6_plan import _native
    from irb6_plan.kinematics import inverse

    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert inverse._ik1 is not None, "irb6_plan._ik1 is not built (tests/test_native.py says how)"
    for tool in (Tool(0.05, 0.16), Tool(), Tool(-0.03, 0.0)):
        T = _batch_poses(rng, 20_000, tool, robot)
        for chunk, threads, use_out in ((16384, 1, False), (4096, 2, True), (7, 2, False)):
            kw = {"chunk": chunk, "threads": threads, "robot": robot}
            P = T if chunk > 7 else T[:3000]  # numpy's chunks of 7 are slow
            if use_out:
                (q, ok), (q0, ok0) = _batch_both(P, tool, out=np.empty((len(P), 5)), **kw)
            else:
                (q, ok), (q0, ok0) = _batch_both(P, tool, **kw)
            off = ~_theta_ties(q0[:, None], robot.limits)  # Θ'5 on the coupled window's edge: a tie
            assert_agree(q[off], q0[off], "Θ'")
            assert_agree(ok[off], ok0[off], "valid")
            assert 0.1 < ok.mean() < 0.9 and np.isnan(q).any() and off.mean() > 0.75


def test_batch_c_path_other_limits_tolerances_and_shapes(rng):
    """The C kernel with other limits (a Θ'5 window narrower than a turn, so Θ'5 is tested; one
    that does not start below −π; a coupled one), other tolerances, chunks of one pose, and
    leading shapes: the numpy path's results by the rule (off the ties)."""
    from irb6_plan import KinematicsInputError, _native
    from irb6_plan.kinematics import inverse

    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert inverse._ik1 is not None, "irb6_plan._ik1 is not built (tests/test_native.py says how)"
    lo, hi = list(IRB6.limits.lower), list(IRB6.limits.upper)
    narrow = params.JointLimits(tuple(lo[:4] + [-2.0]), tuple(hi[:4] + [2.5]))
    shifted = params.JointLimits(tuple(lo[:4] + [-1.0]), tuple(hi[:4] + [-1.0 + 2 * np.pi]))
    above = params.JointLimits(tuple(lo[:4] + [-4.0]), tuple(hi[:4] + [-4.0 + 2 * np.pi]))
    coupled = params.JointLimits(tuple(lo[:4] + [-1.5]), tuple(hi[:4] + [3.0]), roll_coupling=0.5)
    tool = Tool(0.02, 0.1)
    T = _batch_poses(rng, 10_000, tool, params.IRB6)
    for limits in (narrow, shifted, above, coupled):
        for tols in ({}, {"constraint_tol": 1e-3, "limit_tol": 1e-6}, {"constraint_tol": 0.0, "limit_tol": 0.0}):
            (q, ok), (q0, ok0) = _batch_both(T, tool, limits=limits, **tols)
            off = ~_theta_ties(q0[:, None], limits, tols.get("limit_tol", 1e-9))
            assert agree(q[off], q0[off]) and agree(ok[off], ok0[off]) and off.mean() > 0.75
    (q, ok), (q0, ok0) = _batch_both(T[:1000], tool, chunk=1, threads=2)
    assert agree(q, q0) and agree(ok, ok0)
    S = np.swapaxes(T[:6000].reshape(20, 300, 4, 4), 0, 1)  # not contiguous, leading shape (300, 20)
    (q, ok), (q0, ok0) = _batch_both(S, tool, chunk=1000)
    assert q.shape == (300, 20, 5) and agree(q, q0) and agree(ok, ok0)
    bad = T[:10].copy()
    bad[3, 1, 1] = np.nan
    with pytest.raises(KinematicsInputError, match="must be finite"):  # refused before either path
        inverse.inverse_kinematics_batch(bad, tool)


def test_batch_c_path_at_the_tolerances_edges(rng):
    """Where a test sits exactly on its bound the C kernel decides as numpy does (the same
    arithmetic before the atan2, so these are no ties): poses whose
    |x|² − 1, |z|² − 1 or x·z lands within an ulp of ROTATION_TOL (so that the order of the
    three-term sums decides; numpy sums left to right), a residual exactly ``constraint_tol``
    and a joint exactly at its limit (``limit_tol`` 0)."""
    from irb6_plan import _native
    from irb6_plan.kinematics import inverse

    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert inverse._ik1 is not None, "irb6_plan._ik1 is not built (tests/test_native.py says how)"
    tool = Tool(0.02, 0.1)
    th = rng.uniform(IRB6.limits.lower_array, IRB6.limits.upper_array, (60_000, 5))
    T = forward_kinematics(th, tool)
    # scale x (or z) to |·|² ≈ 1 + ROTATION_TOL, a few ulps either way; x·z ≈ ±ROTATION_TOL by a tilt
    s = np.sqrt(1.0 + ROTATION_TOL) * (1.0 + rng.integers(-8, 9, 60_000) * 2.0**-53)
    T[:20_000, :3, 0] *= s[:20_000, None]
    T[20_000:40_000, :3, 2] *= s[20_000:40_000, None]
    eps = ROTATION_TOL * (1.0 + rng.integers(-8, 9, 20_000) * 2.0**-52)
    T[40_000:, :3, 2] += eps[:, None] * T[40_000:, :3, 0]
    x, z = T[:, :3, 0], T[:, :3, 2]
    sums = [(v[:, 0] * w[:, 0] + v[:, 1] * w[:, 1]) + v[:, 2] * w[:, 2] for v, w in ((x, x), (z, z), (x, z))]
    other = [v[:, 0] * w[:, 0] + (v[:, 1] * w[:, 1] + v[:, 2] * w[:, 2]) for v, w in ((x, x), (z, z), (x, z))]
    for k, (a, b) in enumerate(zip(sums, other, strict=True)):  # the order decides for some poses
        sl = slice(20_000 * k, 20_000 * (k + 1))
        d = np.abs(a - (k < 2))[sl] <= ROTATION_TOL
        assert (d != (np.abs(b - (k < 2))[sl] <= ROTATION_TOL)).sum() > 100
    (q, ok), (q0, ok0) = _batch_both(T, tool)
    assert agree(q, q0) and agree(ok, ok0)
    assert 0.2 < ok0.mean() < 0.8
    # a residual exactly the tolerance, and a joint exactly at its limit
    P = forward_kinematics(th[:2000], tool)
    res = P[:, 0, 3] * P[:, 1, 2] - P[:, 1, 3] * P[:, 0, 2] + tool.l6 * P[:, 2, 1]
    q0, ok0 = inverse.inverse_kinematics_batch(P, tool)
    i = int(np.argmax(np.abs(res) * ok0))
    (q, ok), (q0, ok0) = _batch_both(P, tool, constraint_tol=float(abs(res[i])))
    assert ok0[i] and agree(q, q0) and agree(ok, ok0)
    lo, hi = list(IRB6.limits.lower), list(IRB6.limits.upper)
    for j in range(4):
        for i in range(10):  # a pose whose Θ'j is on the lower edge exactly, with mid and half as the function has them
            e = float(q0[i, j])
            if ok0[i] and abs(e - 0.5 * (e + (e + 2.0))) == 0.5 * ((e + 2.0) - e):
                break
        else:
            raise AssertionError("no pose to put on a limit")
        lim = params.JointLimits(tuple(lo[:j] + [e] + lo[j + 1:]), tuple(hi[:j] + [e + 2.0] + hi[j + 1:]))
        (q, ok), (q0j, ok0j) = _batch_both(P, tool, limits=lim, limit_tol=0.0)
        assert ok0j[i] and agree(q, q0j) and agree(ok, ok0j)


def test_batch_c_path_at_the_reach_and_bottom_row_edges(rng):
    """The reach test |cos α| <= 1 + 1e-12 and the bottom row's |b| <= ROTATION_TOL decided as
    numpy does where they hold with equality: wrist centres placed (to the ulp) at the distance
    where cos α = 1 + 1e-12, and bottom rows of exactly ± ROTATION_TOL."""
    from irb6_plan import _native
    from irb6_plan.kinematics import inverse

    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert inverse._ik1 is not None, "irb6_plan._ik1 is not built (tests/test_native.py says how)"
    robot, tool, n = params.IRB6, Tool(0.02, 0.1), 60_000
    T = forward_kinematics(rng.uniform(IRB6.limits.lower_array, IRB6.limits.upper_array, (n, 5)), tool)
    l1, l2, l3 = robot.l1, robot.l2, robot.l3
    c = 1.0 + 1e-12
    d = l2 * c + np.sqrt(l2 * l2 * c * c - (l2 * l2 - l3 * l3))  # cos α = c at the distance d
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = u * (d * (1.0 + rng.integers(-40, 41, (n, 1)) * 2.0**-53))
    k = robot.lambda5 + tool.lambda6
    T[:, :3, 3] = w + [0.0, 0.0, l1] + k * T[:, :3, 2] + tool.l6 * T[:, :3, 0]
    wx, wy, wz = (T[:, i, 3] - k * T[:, i, 2] - tool.l6 * T[:, i, 0] for i in range(3))
    h = l1 - wz
    d2 = (wx * wx + wy * wy) + h * h
    cos_al = (d2 + (l2 * l2 - l3 * l3)) * ((1.0 / np.sqrt(d2)) * (0.5 / l2))
    assert (np.abs(cos_al) == 1.0 + 1e-12).sum() > 20  # on the edge exactly
    T[:3000, 3, 0] = ROTATION_TOL * rng.choice([-1.0, 1.0], 3000)
    T[3000:6000, 3, 1] = ROTATION_TOL
    T[6000:9000, 3, 2] = -ROTATION_TOL
    lim = IRB6.limits
    wide = params.JointLimits((-4.0, -4.0, -4.0, -4.0, lim.lower[4]), (4.0, 4.0, 4.0, 4.0, lim.upper[4]))
    (q, ok), (q0, ok0) = _batch_both(T, tool, constraint_tol=1.0, limits=wide)
    assert agree(q, q0) and agree(ok, ok0)
    edge = np.abs(cos_al) == 1.0 + 1e-12
    assert ok0[edge].any() and ok0[:9000].any()
