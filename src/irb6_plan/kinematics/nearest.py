"""The admissible pose nearest to a requested one (PLAN2's corrections) and clamping into the limits."""

from __future__ import annotations

import numpy as np

from .. import params
from ..rotations import rot_y, rot_z, rotation_angle, rotation_vector
from .arrays import as_array
from .constraint import project_to_constraint
from .forward import Tool, forward_kinematics
from .inverse import inverse_kinematics
from .singular import jacobian

__all__ = ["NEAREST_ITERATIONS", "ORIENTATION_WEIGHT_M", "clamp_into_limits", "nearest_admissible",
           "nearest_admissible_pose"]

ORIENTATION_WEIGHT_M = 1e-4
"""Weight [m/rad] of the orientation change in the nearest admissible pose: a turn of 1 rad
costs as much as a tool-point distance of 0.1 mm, so the distance comes first and the
orientation changes only as far as it must (docs/plan2.md, "Corrections")."""
NEAREST_ITERATIONS = 30
"""Largest number of Levenberg–Marquardt steps of :func:`nearest_admissible`."""


def clamp_into_limits(solutions, requested_pose, tool: Tool = Tool(), *,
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


def _global_starts(T: np.ndarray, tool: Tool, limits: params.JointLimits, robot: params.Robot) -> np.ndarray:
    """Starts (..., 48, 5) [rad] for the nearest admissible pose: the closed-form branches of
    the requested pose and of the same tool point with five other roll-axis directions (the
    distance comes first, so a far orientation may be the nearest pose)."""
    out = [inverse_kinematics(T, tool, limits=limits, robot=robot).solutions]
    az = np.arctan2(T[..., 1, 3], T[..., 0, 3])
    for ax in _START_AXES[:5]:
        tilt = np.arctan2(ax[0], ax[2])  # turn of z towards x
        R = rot_z(az) @ rot_y(np.full(az.shape, tilt))
        Tk = T.copy()
        Tk[..., :3, :3] = R
        out.append(inverse_kinematics(Tk, tool, limits=limits, robot=robot).solutions)
    return np.concatenate(out, axis=-2)


def _lm_stage(x, tgt, tool: Tool, w: float, lo, hi, iterations: int, robot: params.Robot):
    """Projected Levenberg–Marquardt on |ΔO6|² + w²·|log(R·R_tᵀ)|² from x (n, 5) [rad]."""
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
        J = J * scale[:, None]
        g = np.einsum("nki,nk->ni", J, ri)
        # Joints at a limit whose gradient pushes outward are held (projected method).
        held = ((xi <= lo + 1e-12) & (g > 0)) | ((xi >= hi - 1e-12) & (g < 0))
        Jf = J * ~held[:, None, :]
        H = np.einsum("nki,nkj->nij", Jf, Jf)
        diag = np.einsum("nii->ni", H)
        H = H + (mu[idx, None] * (diag + 1e-12) + held)[:, :, None] * np.eye(5)
        step = -np.linalg.solve(H, (g * ~held)[:, :, None])[:, :, 0]
        xn = np.clip(xi + step, lo, hi)
        rn, _ = _pose_residual(xn, tgt[idx], tool, w, robot)
        cn = np.sum(rn * rn, axis=-1)
        better = cn < cost[idx]
        b = idx[better]
        x[b], r[b], cost[b] = xn[better], rn[better], cn[better]
        mu[idx] = np.where(better, mu[idx] * 0.2, mu[idx] * 10.0)
        small = np.max(np.abs(xn - xi), axis=-1) < 1e-13
        active[idx[(better & small) | (mu[idx] > 1e8)]] = False
    return x, cost


def nearest_admissible(pose, tool: Tool = Tool(), starts=None, *,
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


def nearest_admissible_pose(pose, tool: Tool = Tool(), *, limits: params.JointLimits | None = None,
                            robot: params.Robot = params.IRB6):
    """The admissible pose nearest to one pose (4x4), for error messages: the constraint is
    enforced first (:func:`project_to_constraint`), then :func:`nearest_admissible`.
    Returns the pose and its link coordinates [rad]."""
    T = as_array(pose, (4, 4), "pose")
    Tp, _, _ = project_to_constraint(T, tool)
    theta, near, _, _ = nearest_admissible(Tp, tool, limits=limits, robot=robot)
    return near, theta
