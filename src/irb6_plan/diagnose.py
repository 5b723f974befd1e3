"""Why an inverse-kinematics result has no valid solution, in words a user can act on.

:func:`checked` takes an :class:`~irb6_plan.kinematics.IKResult` and returns its Θ' [rad] where
every pose has a valid solution; otherwise it raises for the first pose that has none, naming
the cause and the nearest pose that would do. It lives above the kinematics (it needs the
nearest admissible pose and the actuators' limits to say so), so that the result record imports
nothing but what it holds.
"""

from __future__ import annotations

import numpy as np

from .actuators import limit_violations
from .errors import ConstraintError, KinematicsInputError, UnreachableError
from .kinematics import ROTATION_TOL, IKResult, nearest_admissible_pose, project_to_constraint

__all__ = ["checked"]


def checked(ik: IKResult, name: str = "pose") -> np.ndarray:
    """``ik.theta`` [rad] where every pose has a valid solution; otherwise raise for the first
    one that has none: :class:`~irb6_plan.errors.KinematicsInputError` (not a rigid transform),
    :class:`~irb6_plan.errors.ConstraintError` (with the residual [m] and the nearest pose that
    satisfies the constraint) or :class:`~irb6_plan.errors.UnreachableError` (out of reach, or
    which joint limit is crossed, with the nearest admissible pose). For a robot with motor
    position limits (the IRp-6) the limits named are those that bind, as the planner names them
    (:func:`~irb6_plan.actuators.limit_violations`): "Θ'4 = -91.000° < -90° (lower joint limit)"
    or "motor 2 = 101.947 rad > 100 rad (upper motor position limit)". ``name`` labels the pose
    in the message (``pose``, ``poses[3]``)."""
    bad = np.argwhere(~np.atleast_1d(ik.valid))
    if bad.size == 0:
        return ik.theta
    idx = tuple(bad[0]) if np.ndim(ik.valid) else ()
    label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
    T = ik.pose[idx] if ik.pose is not None else None
    _refuse_not_rigid(ik, idx, label)
    _refuse_off_constraint(ik, idx, label, T)
    near = nearest_admissible_pose(T, ik.tool, limits=ik.limits, robot=ik.robot)[0] if T is not None else None
    shown = np.array2string(near, precision=6)
    if not bool(np.asarray(ik.reachable)[idx]):
        reach = ik.robot.l2 + ik.robot.l3
        raise UnreachableError(f"{label} is out of reach of the arm (its wrist at most l2 + l3 = {reach:g} m from "
                               f"the shoulder); nearest admissible pose:\n{shown}", nearest=near, where=label)
    raise UnreachableError(f"{label} needs {_binding_limits(ik, idx)}; nearest admissible pose:\n{shown}",
                           nearest=near, where=label)


def _refuse_not_rigid(ik: IKResult, idx: tuple, label: str) -> None:
    if ik.rotation_error is None:
        return
    err = float(np.asarray(ik.rotation_error)[idx])
    if not err <= ROTATION_TOL:
        raise KinematicsInputError(
            f"{label} is not a rigid transform: its rotation is not orthonormal with det +1 (or its bottom row "
            f"is not 0 0 0 1): deviation {err:.3e} > tolerance {ROTATION_TOL:.0e} (kinematics.ROTATION_TOL)")


def _refuse_off_constraint(ik: IKResult, idx: tuple, label: str, T) -> None:
    res = float(np.asarray(ik.residual_m)[idx])
    if abs(res) <= ik.constraint_tol:
        return
    near = project_to_constraint(T, ik.tool)[0] if T is not None else None
    raise ConstraintError(
        f"{label} violates the constraint equation: residual {res:.3e} m > tolerance "
        f"{ik.constraint_tol:.1e} m; the nearest pose that satisfies it (turned about "
        f"z0) is project_to_constraint(pose)[0]:\n{np.array2string(near, precision=6)}",
        residual_m=res, nearest=near, where=label,
    )


def _binding_limits(ik: IKResult, idx: tuple) -> str:
    """The limits a reachable pose's branches cross, as a phrase: the motor and joint limits
    that bind (a robot with motor position limits, at its own limits), else the joint limit the
    first branch is farthest outside."""
    if ik.robot.motor_limits is not None and ik.limits == ik.robot.limits:
        # the branch (Θ'5 twins included) that misses the working space by the fewest limits
        reasons = min((limit_violations(b, robot=ik.robot) for b in ik.solutions[idx]),
                      key=lambda r: len(r) if r else 99)
        if reasons:
            return f"{'; '.join(reasons)} (no branch is inside the {ik.robot.name}'s working space)"
    sol = ik.solutions[idx][0]
    th = np.rad2deg(sol)
    lo, hi = np.rad2deg(ik.limits.lower_array), np.rad2deg(ik.limits.upper_array)
    if ik.limits.roll_coupling:  # Θ'5's interval at this Θ'4
        lo[4], hi[4] = np.rad2deg(ik.limits.theta5_bounds(float(sol[3])))
    j = int(np.argmax(np.maximum(lo - th, th - hi)))
    return f"Θ'{j + 1} = {th[j]:.4f} deg, outside [{lo[j]:g}, {hi[j]:g}] deg (no branch is inside the limits)"
