"""Why an inverse-kinematics branch or pose is not valid: flags, and the words for them."""

from __future__ import annotations

import enum

import numpy as np

from .. import params
from .constraint import ROTATION_TOL

__all__ = ["IKReason", "branch_reasons", "describe_reasons"]


class IKReason(enum.IntFlag):
    """Why a solution of :func:`~irb6_plan.kinematics.inverse_kinematics` is not valid (0:
    it is). ``NOT_RIGID``: the pose is no rigid transform; ``UNREACHABLE``: its wrist centre is
    beyond the arm's reach; ``CONSTRAINT``: the 5-DOF arm's constraint residual exceeds the
    tolerance (no orientation of the arm has that roll axis there); ``LIMIT_1`` ..
    ``LIMIT_5``: the branch's Θ'j is outside its joint limit (Θ'5: its interval at the
    branch's Θ'4)."""

    NOT_RIGID = 1
    UNREACHABLE = 2
    CONSTRAINT = 4
    LIMIT_1 = 8
    LIMIT_2 = 16
    LIMIT_3 = 32
    LIMIT_4 = 64
    LIMIT_5 = 128


_LIMIT_SHIFT = 3  # LIMIT_j = 1 << (j - 1 + _LIMIT_SHIFT)


def branch_reasons(solutions: np.ndarray, reachable, residual_m, rotation_error, limits: params.JointLimits,
                   constraint_tol: float, limit_tol: float) -> np.ndarray:
    """:class:`IKReason` flags (..., k) of branches ``solutions`` (..., k, 5) [rad] of poses
    whose reach, constraint residual [m] and rotation error (...) are given: 0 where valid."""
    sols = np.asarray(solutions, dtype=float)
    t = sols.copy()
    if limits.roll_coupling:
        t[..., 4] = t[..., 4] + limits.roll_coupling * t[..., 3]
    out = (t < limits.lower_array - limit_tol) | (t > limits.upper_array + limit_tol)  # (..., k, 5)
    flags = np.sum(out * (1 << (np.arange(5) + _LIMIT_SHIFT)), axis=-1).astype(np.int64)
    pose = np.zeros(np.shape(reachable), dtype=np.int64)
    pose |= np.where(np.asarray(reachable), 0, int(IKReason.UNREACHABLE))
    pose |= np.where(np.abs(np.asarray(residual_m)) <= constraint_tol, 0, int(IKReason.CONSTRAINT))
    if rotation_error is not None:
        pose |= np.where(np.asarray(rotation_error) <= ROTATION_TOL, 0, int(IKReason.NOT_RIGID))
    # out of reach, a branch's angles are those of the stretched arm: its limits say nothing
    flags = np.where((pose & int(IKReason.UNREACHABLE))[..., None] != 0, 0, flags)
    return flags | pose[..., None]


def describe_reasons(flags: int, *, theta=None, residual_m: float | None = None, constraint_tol: float | None = None,
                     limits: params.JointLimits | None = None) -> str:
    """The words for :class:`IKReason` ``flags`` of one branch ("" where 0), with the branch's
    Θ' [rad], the residual [m] and the limits where given."""
    words = []
    f = IKReason(int(flags))
    if IKReason.NOT_RIGID in f:
        words.append("the pose is not a rigid transform")
    if IKReason.UNREACHABLE in f:
        words.append("the wrist centre is beyond the arm's reach")
    if IKReason.CONSTRAINT in f:
        tail = "" if residual_m is None else f" {residual_m:.3e} m > tolerance {constraint_tol:.1e} m"
        words.append(f"the 5-DOF constraint's residual{tail} (project_to_constraint(pose, tool) gives the nearest "
                     "pose that satisfies it)")
    for j in range(5):
        if IKReason(1 << (j + _LIMIT_SHIFT)) in f:
            if theta is None or limits is None:
                words.append(f"Θ'{j + 1} outside its limits")
                continue
            lo, hi = limits.lower[j], limits.upper[j]
            if j == 4 and limits.roll_coupling:
                lo, hi = limits.theta5_bounds(float(theta[3]))
            words.append(f"Θ'{j + 1} = {np.rad2deg(theta[j]):.4f} deg outside [{np.rad2deg(lo):.4g}, "
                         f"{np.rad2deg(hi):.4g}] deg")
    return "; ".join(words)
