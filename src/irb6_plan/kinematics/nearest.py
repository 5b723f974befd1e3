"""The admissible pose nearest to a requested one (PLAN2's corrections) and clamping into the limits."""

from __future__ import annotations

import numpy as np

from .. import params
from ..rotations import TWO_PI, rot_y, rot_z, rotation_angle, rotation_vector, wrap_angle, wrap_to_window
from .arrays import as_array
from .constraint import project_to_constraint
from .forward import Tool, forward_kinematics
from .inverse import inverse_kinematics
from .singular import jacobian

__all__ = ["NEAREST_ITERATIONS", "NEAR_TIE_M", "ORIENTATION_WEIGHT_M", "PRUNE_M", "RESTORE_STEPS", "TURN_TIE_RAD",
           "clamp_into_limits", "nearest_admissible", "nearest_admissible_pose", "nearest_by_distance_then_turn"]

ORIENTATION_WEIGHT_M = 1e-4
"""Weight [m/rad] of the orientation change in the nearest admissible pose: a turn of 1 rad
costs as much as a tool-point distance of 0.1 mm, so the distance comes first and the
orientation changes only as far as it must (docs/plan2.md, "Corrections")."""
NEAREST_ITERATIONS = 30
"""Largest number of Levenberg–Marquardt steps of :func:`nearest_admissible`."""


def clamp_into_limits(solutions, requested_pose, tool: Tool, *,
                      limits: params.JointLimits | None = None, robot: params.Robot = params.IRB6):
    """Clamp every closed-form branch (..., 8, 5) [rad] into the joint limits and keep, for
    each pose, the one whose tool point lies nearest to the requested one (..., 4, 4).

    Returns (link coordinates (..., 5) [rad], their poses (..., 4, 4), which joints were
    clamped (..., 5)). This is how a pose outside the working space is corrected (PLAN2) and how
    the nearest admissible pose of an error message is found. ``limits`` default to
    ``robot.limits``; a coupled Θ'5 is clipped into its interval at the clipped Θ'4.
    """
    limits = robot.limits if limits is None else limits
    sols = np.asarray(solutions, dtype=float)
    if limits.roll_coupling:
        clamped = limits.clip(sols)
    else:
        clamped = np.clip(sols, limits.lower_array, limits.upper_array)
    fk = forward_kinematics(clamped, tool, robot=robot)
    cost = np.linalg.norm(fk[..., :3, 3] - np.asarray(requested_pose)[..., None, :3, 3], axis=-1)
    k = np.argmin(cost, axis=-1)[..., None, None]
    theta = np.take_along_axis(clamped, k, axis=-2)[..., 0, :]
    pose = np.take_along_axis(fk, k[..., None], axis=-3)[..., 0, :, :]
    orig = np.take_along_axis(sols, k, axis=-2)[..., 0, :]
    return theta, pose, theta != orig


def _left_jacobian_inverse(e: np.ndarray) -> np.ndarray:
    """J_l⁻¹(e) (..., 3, 3) of SO(3): log(exp(ω)·exp(e)) ≈ e + J_l⁻¹(e)·ω for small ω."""
    a = np.linalg.norm(e, axis=-1)
    K = np.zeros(e.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -e[..., 2], e[..., 1], -e[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = e[..., 2], -e[..., 1], e[..., 0]
    small = a < 1e-6
    safe = np.where(small, 1.0, a)
    sin = np.sin(np.minimum(safe, np.pi - 1e-9))
    c = np.where(small, 1.0 / 12.0, 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * sin))
    return np.eye(3) - 0.5 * K + c[..., None, None] * (K @ K)


def _pose_residual(theta, target, tool: Tool, weight: float, robot: params.Robot) -> np.ndarray:
    """(tool-point difference [m], weight·rotation vector of R·R_targetᵀ [m]) (..., 6)."""
    T = forward_kinematics(theta, tool, robot=robot)
    rot = rotation_vector(T[..., :3, :3] @ np.swapaxes(target[..., :3, :3], -1, -2))
    return np.concatenate([T[..., :3, 3] - target[..., :3, 3], weight * rot], axis=-1), T


_START_AXES = ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.7071, 0.0, 0.7071), (0.7071, 0.0, -0.7071))
"""Roll-axis directions (in the frame turned by the point's azimuth) of the extra starts of
:func:`nearest_admissible`: the same position with the tool up, down, outward, and at 45°."""

NEAR_TIE_M = 1e-9
"""Tool-point distances [m] within this of the nearest are equally near in
:func:`nearest_by_distance_then_turn`: of those poses, the one that turns the least is kept."""
PRUNE_M = 1e-4
"""A start whose tool point, brought as near as it goes, stays this much [m] farther than the
nearest start's is dropped before the orientation stages of :func:`nearest_by_distance_then_turn`."""
RESTORE_STEPS = 1
"""Steps on the distance alone after each trial step of the orientation stages of
:func:`nearest_by_distance_then_turn` (:func:`_lm_stage`'s ``restore``)."""
TURN_TIE_RAD = 1e-6
"""Orientation changes [rad] within this of the least are alike in
:func:`nearest_by_distance_then_turn` (the same pose, reached from several starts): of those,
the first start's is kept."""


def _roll_is_free(limits: params.JointLimits) -> bool:
    """Whether Θ'5's interval is a turn or wider at every Θ'4 (then every roll is admissible)."""
    return limits.upper[4] - limits.lower[4] >= 2 * np.pi * (1 - 1e-12)


def _search_box(limits: params.JointLimits) -> tuple[np.ndarray, np.ndarray]:
    """The box (lower (5,), upper (5,)) [rad] of the search: the joint limits, with Θ'5 free
    (±inf) where its interval is a turn or wider, else its interval (Θ'5 alone, c = 0)."""
    lo, hi = limits.lower_array, limits.upper_array
    if _roll_is_free(limits):
        lo[4], hi[4] = -np.inf, np.inf
    elif limits.roll_coupling:
        raise ValueError("nearest_by_distance_then_turn: a coupled Θ'5 interval must be at least a turn wide")
    return lo, hi


def _into_box(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Starts (..., 5) [rad] into the search box: Θ'1..Θ'4 clipped; a Θ'5 outside a narrower
    than a turn interval turned by whole turns to just above its lower edge and, if still
    beyond the upper, put at the edge nearer round the circle."""
    x = np.clip(np.asarray(x, dtype=float), lo, hi)
    if not np.isinf(hi[4]):
        r = wrap_to_window(x[..., 4], lo[4])
        x[..., 4] = np.where(r <= hi[4], r, np.where(r - hi[4] <= lo[4] + TWO_PI - r, hi[4], lo[4]))
    return x


def _global_starts(T: np.ndarray, tool: Tool, limits: params.JointLimits, robot: params.Robot,
                   twins: bool = True) -> np.ndarray:
    """Starts (..., 6·b, 5) [rad] for the nearest admissible pose: the closed-form branches
    (b of them: :func:`_branches`) of the requested pose and of the same tool point with five
    other roll-axis directions (the distance comes first, so a far orientation may be the
    nearest pose)."""
    out = [_branches(T, tool, limits, robot, twins)]
    az = np.arctan2(T[..., 1, 3], T[..., 0, 3])
    for ax in _START_AXES[:5]:
        tilt = np.arctan2(ax[0], ax[2])  # turn of z towards x
        R = rot_z(az) @ rot_y(np.full(az.shape, tilt))
        Tk = T.copy()
        Tk[..., :3, :3] = R
        out.append(_branches(Tk, tool, limits, robot, twins))
    return np.concatenate(out, axis=-2)


def _branches(T: np.ndarray, tool: Tool, limits: params.JointLimits, robot: params.Robot,
              twins: bool = True) -> np.ndarray:
    """The closed-form solutions (..., b, 5) [rad] of poses (..., 4, 4): all eight, or without
    ``twins`` where the roll is an angle free in the search, one of each pair of Θ'5 twins (the
    same roll, a turn apart)."""
    sols = inverse_kinematics(T, tool, limits=limits, robot=robot).solutions
    return sols if twins or not _roll_is_free(limits) else sols[..., ::2, :]


def _lm_stage(x, tgt, tool: Tool, w: float, lo, hi, iterations: int, robot: params.Robot, restore: int = 0):
    """Projected Levenberg–Marquardt on |ΔO6|² + w²·|log(R·R_tᵀ)|² from x (n, 5) [rad]; with
    ``restore``, each trial step is followed by that many steps on the distance alone
    (:func:`_restored`), so that a step along the poses that keep the tool point (curved in
    the link coordinates) is not refused for the distance it loses."""
    x = x.copy()
    scale = np.array([1.0, 1.0, 1.0, w, w, w])
    r, _ = _pose_residual(x, tgt, tool, w, robot)
    cost = np.sum(r * r, axis=-1)
    mu = np.full(len(x), 1e-3)
    active = np.ones(len(x), dtype=bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xi, ri = x[idx], r[idx]
        J = jacobian(xi, tool, robot=robot)
        J[:, 3:, :] = _left_jacobian_inverse(ri[:, 3:] / w) @ J[:, 3:, :]
        xn = _restored(_projected_step(xi, J * scale[:, None], ri, mu[idx], lo, hi), tgt[idx], tool, lo, hi,
                       robot, restore)
        rn, _ = _pose_residual(xn, tgt[idx], tool, w, robot)
        cn = np.sum(rn * rn, axis=-1)
        better = cn < cost[idx]
        b = idx[better]
        x[b], r[b], cost[b] = xn[better], rn[better], cn[better]
        mu[idx] = np.where(better, mu[idx] * 0.2, mu[idx] * 10.0)
        small = np.max(np.abs(xn - xi), axis=-1) < 1e-13
        active[idx[(better & small) | (mu[idx] > 1e8)]] = False
    return x, cost


def _restored(x, tgt, tool: Tool, lo, hi, robot: params.Robot, steps: int) -> np.ndarray:
    """x (n, 5) [rad] after ``steps`` projected Gauss–Newton steps (barely damped) on the
    tool-point distance alone to the targets (n, 4, 4)."""
    for _ in range(steps):
        r = forward_kinematics(x, tool, robot=robot)[:, :3, 3] - tgt[:, :3, 3]
        x = _projected_step(x, jacobian(x, tool, robot=robot)[:, :3, :], r, np.full(len(x), 1e-9), lo, hi, 1.0)
    return x


def _projected_step(x, J, r, mu, lo, hi, floor: float = 1e-12):
    """One projected Levenberg–Marquardt step from x (n, 5) [rad] on the residuals r (n, k) with
    Jacobian J (n, k, 5), damping mu (n,) times (the diagonal + ``floor``): joints at a limit
    whose gradient pushes outward are held, the step is clipped into the box."""
    g = np.einsum("nki,nk->ni", J, r)
    # Joints at a limit whose gradient pushes outward are held (projected method).
    held = ((x <= lo + 1e-12) & (g > 0)) | ((x >= hi - 1e-12) & (g < 0))
    Jf = J * ~held[:, None, :]
    H = np.einsum("nki,nkj->nij", Jf, Jf)
    diag = np.einsum("nii->ni", H)
    H = H + (mu[:, None] * (diag + floor) + held)[:, :, None] * np.eye(5)
    step = -np.linalg.solve(H, (g * ~held)[:, :, None])[:, :, 0]
    x = np.clip(x + step, lo, hi)
    if np.isinf(hi[4]):  # a free roll: the same pose a turn on, kept on [-π, π) so that steps never run it off by turns
        x[:, 4] = wrap_angle(x[:, 4])
    return x


def _distance_stage(x, tgt, tool: Tool, lo, hi, iterations: int, robot: params.Robot) -> np.ndarray:
    """The tool point brought as near to the target's as it goes from x (n, 5) [rad], the
    distance alone (projected Levenberg–Marquardt on |ΔO6|², small damped steps: the joints,
    and so the orientation, move only as far as the distance needs). The weighted stages leave
    the distance a little above its least where turning less costs a little distance (up to
    about 1e-7 m where the tool point is reachable); this takes that back."""
    x = x.copy()

    def residual(th, rows):
        return forward_kinematics(th, tool, robot=robot)[:, :3, 3] - tgt[rows, :3, 3]

    r = residual(x, slice(None))
    cost = np.sum(r * r, axis=-1)
    mu = np.full(len(x), 1e-6)
    active = cost > 0
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xi = x[idx]
        xn = _projected_step(xi, jacobian(xi, tool, robot=robot)[:, :3, :], r[idx], mu[idx], lo, hi, 1.0)
        rn = residual(xn, idx)
        cn = np.sum(rn * rn, axis=-1)
        better = cn < cost[idx]
        b = idx[better]
        x[b], r[b], cost[b] = xn[better], rn[better], cn[better]
        mu[idx] = np.where(better, np.maximum(mu[idx] * 0.2, 1e-9), mu[idx] * 10.0)
        small = np.max(np.abs(xn - xi), axis=-1) < 1e-13
        active[idx[(better & small) | (mu[idx] > 1e8) | (cn == 0)]] = False
    return x


def nearest_admissible(pose, tool: Tool, starts=None, *,
                       limits: params.JointLimits | None = None,
                       orientation_weight_m: float = ORIENTATION_WEIGHT_M,
                       iterations: int = NEAREST_ITERATIONS, global_starts: bool | None = True,
                       robot: params.Robot = params.IRB6):
    """The admissible pose nearest to each requested tool pose (..., 4, 4), and its link
    coordinates: the smallest tool-point distance, then the smallest change of orientation.

    It minimises |O6(Θ') − O6_req|² + w²·|log(R(Θ')·R_reqᵀ)|² over the box of the joint limits
    (w = ``orientation_weight_m`` [m/rad], small: the distance comes first) by a projected
    Levenberg–Marquardt method on the analytic Jacobian, from every start (..., k, 5) [rad]
    given, then from the closed-form branches of the pose (clamped into the limits) and, with
    ``global_starts``, of the same tool point with five other roll-axis directions
    (``global_starts=None``: the given starts alone, a continuation); it keeps the best.
    Where several starts reach the same cost (to 1e-12 m²) the first is kept, so a caller who
    wants continuity puts the previous fulcrum's coordinates first.

    ``robot``: the variant (lengths; ``limits`` default to ``robot.limits``). Where Θ'5's
    interval is coupled with Θ'4 and wider than a turn (the IRp-6), Θ'5 is free during the
    search (any roll has a representative inside) and is turned by whole turns into its
    interval at the final Θ'4 afterwards.

    Returns (Θ' (..., 5) [rad], poses (..., 4, 4), tool-point distance (...) [m],
    orientation change (...) [rad]).
    """
    limits = robot.limits if limits is None else limits
    T = as_array(pose, (4, 4), "pose")
    lo, hi = limits.lower_array, limits.upper_array
    coupled = bool(limits.roll_coupling)
    if coupled:
        if limits.upper[4] - limits.lower[4] < 2 * np.pi:
            raise ValueError("nearest_admissible: a coupled Θ'5 interval must be at least a turn wide")
        lo[4], hi[4] = -np.inf, np.inf
    x = np.clip(_all_starts(T, tool, starts, limits, global_starts, robot), lo, hi)  # (..., k, 5)
    target = np.broadcast_to(T[..., None, :, :], x.shape[:-1] + (4, 4))
    shape = x.shape[:-1]
    x = x.reshape(-1, 5).copy()
    tgt = target.reshape(-1, 4, 4)
    # Continuation in the weight: a well-conditioned problem first (w = 0.1 m/rad), then the
    # weight lowered tenfold at a time to the requested one, each stage warm-started.
    weights = [0.1]
    while weights[-1] > orientation_weight_m * 1.0001:
        weights.append(max(weights[-1] / 10.0, float(orientation_weight_m)))
    for w in weights:
        x, cost = _lm_stage(x, tgt, tool, w, lo, hi, iterations, robot)
    if coupled:
        x = limits.turn5_inside(x)
    theta = _first_best(x.reshape(shape + (5,)), cost.reshape(shape))
    fk = forward_kinematics(theta, tool, robot=robot)
    dist = np.linalg.norm(fk[..., :3, 3] - T[..., :3, 3], axis=-1)
    turn = rotation_angle(fk[..., :3, :3], T[..., :3, :3])
    return theta, fk, dist, turn


def nearest_by_distance_then_turn(pose, tool: Tool, *, limits: params.JointLimits | None = None,
                                  orientation_weight_m: float = ORIENTATION_WEIGHT_M,
                                  iterations: int = NEAREST_ITERATIONS, robot: params.Robot = params.IRB6):
    """The admissible pose nearest to each tool pose (..., 4, 4) and its link coordinates: the
    least tool-point distance, then, of the poses equally near (within :data:`NEAR_TIE_M`),
    the least change of orientation, the roll Θ'5 measured as an angle round the circle.

    From the closed-form branches of the pose and of the same tool point with five other
    roll-axis directions (clamped into the limits), a projected Levenberg–Marquardt method on
    the analytic Jacobian, inside the joint limits, brings the tool point as near as it goes
    (the distance alone); then it minimises |O6(Θ') − O6_req|² + w²·|log(R(Θ')·R_reqᵀ)|² (w
    lowered tenfold at a time from 0.01 m/rad to ``orientation_weight_m``) and brings the
    distance down once more (:func:`_search`). Of the results within :data:`NEAR_TIE_M` of the
    nearest, the one that turns least is kept (within :data:`TURN_TIE_RAD`: the first).

    Where Θ'5's interval is a turn or wider (the IRb-6's 360° window; the IRp-6's, coupled
    with Θ'4, 425°) every roll has a representative inside: Θ'5 is free during the search
    (with the tool point on the roll axis, l6 = 0, it is set to the best roll in closed form at
    the end) and is turned by whole turns into its interval at the final Θ'4. A narrower
    interval (c = 0 only) is an arc: a start outside it begins at the edge nearer round the
    circle. Unlike :func:`nearest_admissible` (the planner's corrections, continued from the
    neighbouring fulcrums) no start is preferred.

    Returns (Θ' (..., 5) [rad], poses (..., 4, 4), tool-point distance (...) [m],
    orientation change (...) [rad]).
    """
    limits = robot.limits if limits is None else limits
    T = as_array(pose, (4, 4), "pose")
    lo, hi = _search_box(limits)
    x = _into_box(_global_starts(T, tool, limits, robot, twins=False), lo, hi)  # (..., k, 5)
    shape = x.shape[:-1]
    tgt = np.broadcast_to(T[..., None, :, :], shape + (4, 4)).reshape(-1, 4, 4)
    x, keep = _search(x.reshape(-1, 5), tgt, shape, tool, lo, hi, float(orientation_weight_m), iterations, robot)
    if np.isinf(hi[4]):
        x = limits.turn5_inside(_best_roll(x, tgt, tool, robot) if tool.l6 == 0 else x)
    fk = forward_kinematics(x, tool, robot=robot)
    dist = np.linalg.norm(fk[:, :3, 3] - tgt[:, :3, 3], axis=-1).reshape(shape)
    turn = rotation_angle(fk[:, :3, :3], tgt[:, :3, :3]).reshape(shape)
    k = _nearest_then_least_turn(np.where(keep, dist, np.inf), turn)[..., None]
    theta = np.take_along_axis(x.reshape(shape + (5,)), k[..., None], axis=-2)[..., 0, :]
    pose_out = np.take_along_axis(fk.reshape(shape + (4, 4)), k[..., None, None], axis=-3)[..., 0, :, :]
    return (theta, pose_out, np.take_along_axis(dist, k, axis=-1)[..., 0],
            np.take_along_axis(turn, k, axis=-1)[..., 0])


def _search(x, tgt, shape, tool: Tool, lo, hi, weight: float, iterations: int, robot: params.Robot):
    """The search of :func:`nearest_admissible` from starts x (n, 5) [rad] (n = prod(shape),
    shape (..., k)) towards targets (n, 4, 4). The distance first (each start to its nearest
    tool point, the joints moved as little as that needs); starts left farther than
    :data:`PRUNE_M` from their pose's nearest, or at a pose an earlier start reached, go. Then
    the orientation: the weighted stages, each warm-started, and the distance once more.
    Returns (x (n, 5) [rad], the starts kept (..., k))."""
    x = _distance_stage(x, tgt, tool, lo, hi, iterations, robot)
    d0 = np.linalg.norm(forward_kinematics(x, tool, robot=robot)[:, :3, 3] - tgt[:, :3, 3], axis=-1).reshape(shape)
    keep = (d0 <= np.min(d0, axis=-1, keepdims=True) + PRUNE_M) & _first_of_alike(x.reshape(shape + (5,)))
    rows = keep.reshape(-1)
    xk, tk = x[rows], tgt[rows]
    weights = [min(0.01, weight)]
    while weights[-1] > weight * 1.0001:
        weights.append(max(weights[-1] / 10.0, weight))
    for w in weights:
        xk, _ = _lm_stage(xk, tk, tool, w, lo, hi, iterations, robot, RESTORE_STEPS)
    x[rows] = _distance_stage(xk, tk, tool, lo, hi, iterations, robot)
    return x, keep


def _best_roll(x: np.ndarray, tgt: np.ndarray, tool: Tool, robot: params.Robot) -> np.ndarray:
    """Θ' (n, 5) [rad] with Θ'5 turned to the roll nearest the target orientations (n, 4, 4),
    for a free roll and a tool point on the roll axis (l6 = 0: the roll turns the orientation
    alone). R(Θ'5 + δ) = R·Rz(δ), and tr(R_tᵀ·R·Rz(δ)) = (m00 + m11)·cos δ + (m01 − m10)·sin δ
    + m22 with m = R_tᵀ·R, largest at δ = atan2(m01 − m10, m00 + m11)."""
    R = forward_kinematics(x, tool, robot=robot)[:, :3, :3]
    m = np.swapaxes(tgt[:, :3, :3], -1, -2) @ R
    out = x.copy()
    out[:, 4] += np.arctan2(m[:, 0, 1] - m[:, 1, 0], m[:, 0, 0] + m[:, 1, 1])
    return out


def _first_of_alike(x: np.ndarray) -> np.ndarray:
    """Mask (..., k) of the link coordinates (..., k, 5) [rad] unlike every earlier one of their
    row (all five within 1e-7 rad, Θ'5 round the circle): the same pose from several starts."""
    d = x[..., :, None, :] - x[..., None, :, :]
    d[..., 4] = wrap_angle(d[..., 4])
    alike = np.all(np.abs(d) < 1e-7, axis=-1)
    return ~np.any(np.tril(alike, -1), axis=-1)


def _all_starts(T, tool: Tool, starts, limits: params.JointLimits, global_starts, robot: params.Robot):
    """The search's starts (..., k, 5) [rad]: the caller's, then (unless ``global_starts`` is
    None) the pose's closed-form branches, or with ``global_starts`` those of the same tool
    point with five other roll-axis directions."""
    if global_starts is None:
        return np.asarray(starts, dtype=float)
    own = (_global_starts(T, tool, limits, robot) if global_starts
           else inverse_kinematics(T, tool, limits=limits, robot=robot).solutions)
    return own if starts is None else np.concatenate([np.asarray(starts, dtype=float), own], axis=-2)


def _first_best(x: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """The start (..., k, 5) of least cost (..., k); ties (within 1e-9 relative, as the Θ'5
    twins at the window's edge are): the first start."""
    near_best = cost <= np.min(cost, axis=-1, keepdims=True) * (1 + 1e-9) + 1e-18
    best = np.argmax(near_best, axis=-1)
    return np.take_along_axis(x, best[..., None, None], axis=-2)[..., 0, :]


def _nearest_then_least_turn(dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The start (...) of each pose's results (..., k): of those within :data:`NEAR_TIE_M` of
    the nearest [m], the one of the least turn [rad]; within :data:`TURN_TIE_RAD` of it, the first."""
    near = dist <= np.min(dist, axis=-1, keepdims=True) + NEAR_TIE_M
    least = np.min(np.where(near, turn, np.inf), axis=-1, keepdims=True)
    return np.argmax(near & (turn <= least + TURN_TIE_RAD), axis=-1)


def nearest_admissible_pose(pose, tool: Tool, *, limits: params.JointLimits | None = None,
                            robot: params.Robot = params.IRB6):
    """The admissible pose nearest to a pose (4, 4) (or each of (..., 4, 4)), for error
    messages: the constraint is enforced first (:func:`project_to_constraint`), then
    :func:`nearest_by_distance_then_turn` (the least distance, then the least turn, the roll
    an angle round the circle).
    Returns the pose and its link coordinates [rad]."""
    T = as_array(pose, (4, 4), "pose")
    Tp, _, _ = project_to_constraint(T, tool)
    theta, near, _, _ = nearest_by_distance_then_turn(Tp, tool, limits=limits, robot=robot)
    return near, theta
