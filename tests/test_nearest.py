"""The nearest admissible pose against a brute-force search written here.

For a tool point on the roll axis (l6 = 0) the tool point is Rz(Θ'1)·(r, 0, z) with r, z in the
arm's plane functions of Θ'2..Θ'4 alone (r > 0 inside the limits), and the orientation is
Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5) (docs/model.md). So the search here: Θ'1 is the admissible angle
nearest round the circle to the point's azimuth; the planar distance is minimised on a grid of
Θ'2..Θ'4 (every 2.5°, both limits included) refined by a projected Gauss–Newton; where the point
is reachable (distance 0) the poses that reach it are swept along Θ'4 (the two elbows solved
in closed form, the limits checked) for the least turn; the roll Θ'5 (any angle: the window is a
whole turn) is the closed-form best. The planner's answer must be as near (within 1 + 1e-6, or
1e-9 m) and turn at most 0.1° more.
"""

import numpy as np
import pytest

from irb6_plan import params
from irb6_plan.kinematics import Tool, forward_kinematics, inverse_kinematics, nearest_admissible_pose
from irb6_plan.rotations import rotation_angle

ROBOT = params.IRB6
LO, HI = np.array(ROBOT.limits.lower), np.array(ROBOT.limits.upper)
DIST_RTOL, DIST_ATOL_M = 1e-6, 1e-9
"""The planner's tool-point distance may exceed the brute force's by this ratio and this [m]."""
TURN_ATOL_DEG = 0.1
"""The planner's orientation change may exceed the brute force's by this [deg]."""


def outside_poses(rng, n: int, tool: Tool) -> np.ndarray:
    """n tool poses (n, 4, 4) that satisfy the constraint (forward kinematics of link coordinates
    drawn beyond the limits) and have no closed-form solution inside the working space."""
    lo = np.deg2rad([-180.0, -150.0, -50.0, -180.0, -180.0])
    hi = np.deg2rad([180.0, -30.0, 65.0, 180.0, 180.0])
    T = forward_kinematics(rng.uniform(lo, hi, (4 * n, 5)), tool)
    T = T[~inverse_kinematics(T, tool).valid]
    assert len(T) >= n
    return T[:n]


def _planar(t2, t3, t4, lam):
    """The tool point (r, z) [m] in the arm's plane for Θ'2, Θ'3, Θ'4 [rad], λ5 + λ6 = lam [m]."""
    r = ROBOT.l2 * np.cos(t2) + ROBOT.l3 * np.cos(t3) + lam * np.cos(t4)
    z = ROBOT.l1 - ROBOT.l2 * np.sin(t2) - ROBOT.l3 * np.sin(t3) - lam * np.sin(t4)
    return r, z


def _refine(x, tr, tz, lam, iterations=100):
    """Projected Gauss–Newton (damped) on the planar distance² from Θ'2..Θ'4 starts x (n, 3)."""
    lo, hi = LO[1:4], HI[1:4]
    mu = np.full(len(x), 1e-3)

    def res(y):
        r, z = _planar(y[:, 0], y[:, 1], y[:, 2], lam)
        return np.stack([r - tr, z - tz], -1)

    f = res(x)
    c = np.sum(f * f, -1)
    for _ in range(iterations):
        s, co = np.sin(x), np.cos(x)
        J = np.stack([-s * [ROBOT.l2, ROBOT.l3, lam], -co * [ROBOT.l2, ROBOT.l3, lam]], -2)
        g = np.einsum("nki,nk->ni", J, f)
        held = ((x <= lo + 1e-14) & (g > 0)) | ((x >= hi - 1e-14) & (g < 0))
        Jf = J * ~held[:, None, :]
        H = np.einsum("nki,nkj->nij", Jf, Jf)
        H = H + (mu[:, None] * (np.einsum("nii->ni", H) + 1e-9) + held)[:, :, None] * np.eye(3)
        xn = np.clip(x - np.linalg.solve(H, (g * ~held)[..., None])[..., 0], lo, hi)
        fn = res(xn)
        cn = np.sum(fn * fn, -1)
        b = cn < c
        x[b], f[b], c[b] = xn[b], fn[b], cn[b]
        mu = np.minimum(np.where(b, mu * 0.3, mu * 10), 1e12)
    return x, np.sqrt(c)


def _least_turn(t1, t4, Rt):
    """The least angle [rad] between Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5) and Rt (..., 3, 3) over Θ'5:
    tr(Rtᵀ·A·Rz(t)) = (m00 + m11)·cos t + (m01 − m10)·sin t + m22, m = Rtᵀ·A, at most
    hypot(m00 + m11, m01 − m10) + m22."""
    t1, t4 = np.broadcast_arrays(t1, t4)
    c1, s1, c4, s4 = np.cos(t1), np.sin(t1), np.cos(t4), np.sin(t4)
    A = np.stack([np.stack([-c1 * s4, -s1, c1 * c4], -1),
                  np.stack([-s1 * s4, c1, s1 * c4], -1),
                  np.stack([-c4, np.zeros_like(c4), -s4], -1)], -2)
    m = np.swapaxes(Rt, -1, -2) @ A
    tr = np.hypot(m[..., 0, 0] + m[..., 1, 1], m[..., 0, 1] - m[..., 1, 0]) + m[..., 2, 2]
    return np.arccos(np.clip((tr - 1) / 2, -1, 1))


def _elbows(wr, wh):
    """Θ'2, Θ'3 (2, ...) [rad] of both elbows that put the wrist at (r, l1 − z) = (wr, wh), and
    whether each exists inside the limits: l2·(c2, s2) + l3·(c3, s3) = (wr, wh)."""
    l2, l3 = ROBOT.l2, ROBOT.l3
    cd = (wr**2 + wh**2 - l2**2 - l3**2) / (2 * l2 * l3)
    d = np.stack([1, -1])[(slice(None),) + (None,) * np.ndim(wr)] * np.arccos(np.clip(cd, -1, 1))  # Θ'2 − Θ'3
    t2 = np.arctan2(wh, wr) - np.arctan2(-l3 * np.sin(d), l2 + l3 * np.cos(d))
    t2 = (t2 + np.pi) % (2 * np.pi) - np.pi
    t3 = (t2 - d + np.pi) % (2 * np.pi) - np.pi
    ok = (np.abs(cd) <= 1) & (t2 >= LO[1]) & (t2 <= HI[1]) & (t3 >= LO[2]) & (t3 <= HI[2])
    return t2, t3, ok


def _reachable_least_turn(t1, tr, tz, lam, Rt, step_deg=0.2, fine=100):
    """Where the tool point (in the plane: tr, tz) is reachable: the least turn [rad] over the
    poses that reach it, swept along Θ'4 (every ``step_deg``, then ``fine`` steps across the
    best coarse step's neighbours), each (n,)."""
    def sweep(t4):
        _, _, ok = _elbows(tr[:, None] - lam * np.cos(t4), ROBOT.l1 - tz[:, None] - lam * np.sin(t4))
        turn = _least_turn(t1[:, None], t4, Rt[:, None])
        return np.where(ok.any(0), turn, np.inf)

    t4 = np.linspace(LO[3], HI[3], int(np.ceil((HI[3] - LO[3]) / np.deg2rad(step_deg))) + 1)
    coarse = sweep(np.broadcast_to(t4, (len(tr), len(t4))))
    k = np.argmin(coarse, -1)
    h = t4[1] - t4[0]
    t4f = np.clip(t4[k][:, None] + np.linspace(-h, h, 2 * fine + 1), LO[3], HI[3])
    return np.minimum(coarse[np.arange(len(k)), k], np.min(sweep(t4f), -1))


BANDS = 8
"""Bands of Θ'4 (each split in two halves of Θ'3) whose best grid points start the refinement."""


def _band_minima(d: np.ndarray, band: np.ndarray) -> np.ndarray:
    """The index (n, bands) of the least of ``d`` (n, G) among the grid points of each band (G,)."""
    return np.stack([np.flatnonzero(band == b)[np.argmin(d[:, band == b], -1)] for b in np.unique(band)], -1)


def brute_force(T: np.ndarray, tool: Tool):
    """The least tool-point distance (n,) [m] and, of the poses that reach it, the least turn
    (n,) [rad], for poses T (n, 4, 4) and a tool on the roll axis."""
    assert tool.l6 == 0
    lam = ROBOT.lambda5 + tool.lambda6
    p = T[:, :3, 3]
    az, rho = np.arctan2(p[:, 1], p[:, 0]), np.hypot(p[:, 0], p[:, 1])
    cand = np.stack([np.clip(az, LO[0], HI[0]), np.full_like(az, LO[0]), np.full_like(az, HI[0])], -1)
    t1 = cand[np.arange(len(az)), np.argmax(np.cos(cand - az[:, None]), -1)]
    tr, e, tz = rho * np.cos(t1 - az), rho * np.sin(t1 - az), p[:, 2]  # in the plane; off it
    axes = [np.linspace(LO[i], HI[i], int(np.ceil((HI[i] - LO[i]) / np.deg2rad(2.5))) + 1) for i in (1, 2, 3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    gr, gz = _planar(grid[:, 0], grid[:, 1], grid[:, 2], lam)
    # Starts: the best grid point in each band of Θ'4 (and each half of Θ'3): one in every basin.
    band = (np.digitize(grid[:, 2], np.linspace(LO[3], HI[3], BANDS + 1)[1:-1]) * 2
            + (grid[:, 1] > 0.5 * (LO[2] + HI[2])))
    starts = np.concatenate([_band_minima((gr - tr[a:a + 64, None])**2 + (gz - tz[a:a + 64, None])**2, band)
                             for a in range(0, len(p), 64)])
    k = starts.shape[1]
    x, dp = _refine(grid[starts].reshape(-1, 3), np.repeat(tr, k), np.repeat(tz, k), lam)
    best = np.argmin(dp.reshape(-1, k), -1) + k * np.arange(len(p))
    dp, t4 = dp[best], x[best, 2]
    turn = _least_turn(t1, t4, T[:, :3, :3])
    reach = dp < 1e-9
    turn[reach] = np.minimum(turn[reach], _reachable_least_turn(t1[reach], tr[reach], tz[reach], lam,
                                                                T[reach, :3, :3]))
    return np.hypot(dp, e), turn


def test_the_brute_force_model_is_the_forward_kinematics(rng):
    """The planar model and the least-turn formula written here agree with forward_kinematics."""
    th = rng.uniform(LO, HI, (50, 5))
    tool = Tool(0.0, 0.13)
    T = forward_kinematics(th, tool)
    r, z = _planar(th[:, 1], th[:, 2], th[:, 3], ROBOT.lambda5 + tool.lambda6)
    assert np.allclose(T[:, :3, 3], np.stack([np.cos(th[:, 0]) * r, np.sin(th[:, 0]) * r, z], -1), atol=1e-12)
    assert np.all(_least_turn(th[:, 0], th[:, 3], T[:, :3, :3]) < 1e-6)


@pytest.mark.parametrize("lambda6", [0.0, 0.16])
def test_nearest_admissible_pose_against_brute_force(lambda6):
    """500 random poses outside the working space per tool (1,000 in all): as near as the
    brute force, within 1 + 1e-6 (or 1e-9 m), and turning at most 0.1° more."""
    tool = Tool(0.0, lambda6)
    T = outside_poses(np.random.default_rng(24 + int(lambda6 * 100)), 500, tool)
    near, theta = nearest_admissible_pose(T, tool)
    assert np.all(ROBOT.limits.contains(theta))
    assert np.allclose(forward_kinematics(theta, tool), near, atol=1e-12)
    dist = np.linalg.norm(near[:, :3, 3] - T[:, :3, 3], axis=-1)
    turn = rotation_angle(near[:, :3, :3], T[:, :3, :3])
    bf_dist, bf_turn = brute_force(T, tool)
    far = np.flatnonzero(dist > bf_dist * (1 + DIST_RTOL) + DIST_ATOL_M)
    assert far.size == 0, [(int(i), dist[i], bf_dist[i]) for i in far[:5]]
    worse = np.flatnonzero(np.rad2deg(turn - bf_turn) > TURN_ATOL_DEG)
    assert worse.size == 0, [(int(i), np.rad2deg(turn[i]), np.rad2deg(bf_turn[i])) for i in worse[:5]]


@pytest.mark.parametrize("l6", [-0.05, 0.05, 0.2])
def test_nearest_pose_with_a_tool_offset_keeps_the_roll_an_angle(l6):
    """With l6 != 0 the roll moves the tool point, and the free roll of the search once ran off
    by turns (Θ'5 = 31.5 rad for the paper's first MFP with l6 = -0.05), which the forward
    kinematics refuses as an angle in degrees: the nearest pose must come back inside the joint
    limits, its pose the forward kinematics of its link coordinates."""
    from irb6_plan.rotations import pose_from_xyz_euler_deg

    tool = Tool(l6=l6, lambda6=0.16)
    T = pose_from_xyz_euler_deg([-0.60, 0.60, 1.0], [135.0, 359.0, 0.0])
    near, theta = nearest_admissible_pose(T, tool)
    lim = params.IRB6.limits
    assert np.all(theta >= lim.lower_array - 1e-9) and np.all(theta <= lim.upper_array + 1e-9), np.degrees(theta)
    np.testing.assert_allclose(forward_kinematics(theta, tool), near, atol=1e-12)
    # no farther than the requested point's distance to the pose the IK clamps into the limits
    assert np.linalg.norm(near[:3, 3] - T[:3, 3]) < 0.05


def test_an_unreachable_error_prints_when_its_nearest_pose_search_fails():
    """The nearest pose is searched when the message is read; if that search fails, the message
    still prints (the reason, and why no nearest pose is given) instead of raising from str()."""
    from irb6_plan.errors import KinematicsInputError, UnreachableError

    def fails():
        raise KinematicsInputError("theta: no angle")

    e = UnreachableError("fulcrum[0]: outside the joint limits", find_nearest=fails)
    assert str(e) == "fulcrum[0]: outside the joint limits; no nearest admissible pose was found (theta: no angle)"
    assert e.nearest is None and e.reason == "fulcrum[0]: outside the joint limits"
