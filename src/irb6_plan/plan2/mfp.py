"""Main fulcrums: Euler angles (defined, in a frame of Figure 1, or nondefined), T5ref, the
constraint check and the closed-form inverse (the first block of the paper's Figure 5)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..actuators import limit_violations
from ..errors import ConstraintError, UnreachableError
from ..kinematics import (
    Tool,
    constraint_residual,
    inverse_kinematics,
    nearest_admissible_pose,
    nearest_constraint_pose,
    solve_phi_for_constraint,
)
from ..params import IRB6
from ..rotations import euler_zyz_to_matrix, local_frame, matrix_to_euler_zyz, pose_from_xyz_euler, wrap_angle
from ..task import MainFulcrum

__all__ = ["ResolvedMFP", "mfp_euler", "pose_matrix", "resolve_mfp"]


pose_matrix = pose_from_xyz_euler
"""Homogeneous matrices (..., 4, 4) from positions (..., 3) [m] and ZYZ angles (..., 3) [rad]."""


def mfp_euler(f: MainFulcrum) -> np.ndarray:
    """The MFP's Euler angles Φ, Θ, Ψ [rad] before the constraint is enforced.

    Defined in ``cartesian``: the user's angles. In ``cylindrical`` or ``spherical``: the
    angles of local_frame(p)·R(user's angles), taken in the representation nearest to the
    user's angles. Nondefined: Φ = atan2(y, x), Θ = atan2(√(x² + y²), z) (the roll axis along
    the position vector from the base origin), Ψ as given.
    """
    p = np.array(f.position_m)
    o = f.orientation
    if not o.defined:
        return np.array([np.arctan2(p[1], p[0]), np.arctan2(np.hypot(p[0], p[1]), p[2]), np.deg2rad(o.psi_deg)])
    e = np.deg2rad(np.array(o.euler_deg))
    if o.frame == "cartesian":
        return e
    R = local_frame(p, o.frame) @ euler_zyz_to_matrix(e)
    return matrix_to_euler_zyz(R, reference=e)


@dataclass(frozen=True)
class ResolvedMFP:
    """An MFP after the constraint check and the inverse: external and link coordinates."""

    number: int
    position_m: np.ndarray
    time_s: float
    euler_rad: np.ndarray
    pose: np.ndarray
    alternatives: np.ndarray  # (k, 5) admissible link coordinates [rad]
    residual_m: float
    phi_change_rad: float

    tool: Tool

    @property
    def t5ref(self) -> np.ndarray:
        """The paper's T5ref: the flange pose (4, 4) that puts the tool at ``pose``,
        T6·Trans(−l6, 0, −λ6) (frame axes shared, origin moved back along the tool)."""
        back = np.eye(4)
        back[:3, 3] = -self.tool.offset
        return self.pose @ back


def _fmt_pose(T: np.ndarray, reference: np.ndarray | None = None) -> str:
    """A pose for a message: position [m] and ZYZ angles [deg], the angles in the form nearest
    to ``reference`` [rad] (the user's: each shifted by whole turns, or the twin (Φ + 180°, −Θ,
    Ψ + 180°) where that is nearer), fixed-point."""
    e = np.round(np.rad2deg(matrix_to_euler_zyz(T[:3, :3], reference=reference)), 4) + 0.0  # no "-0.0000"
    p = np.round(T[:3, 3], 6) + 0.0
    return (f"position = [{p[0]:.6f}, {p[1]:.6f}, {p[2]:.6f}] m, "
            f"euler = [{e[0]:.4f}, {e[1]:.4f}, {e[2]:.4f}] deg")


def _fmt_deg(theta_rad: np.ndarray) -> str:
    """Link coordinates [rad] as fixed-point degrees, '[135.000, -54.650, ...]'."""
    return "[" + ", ".join(f"{v:.3f}" for v in np.round(np.rad2deg(theta_rad), 3) + 0.0) + "]"


def unique_rows(a: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Rows of ``a`` (k, 5) with near-duplicates (max difference <= tol) removed, order kept."""
    out: list[np.ndarray] = []
    for row in a:
        if not any(np.max(np.abs(row - r)) <= tol for r in out):
            out.append(row)
    return np.array(out).reshape(-1, a.shape[-1])


def _nearest_admissible(pose: np.ndarray, tool: Tool, robot, reference: np.ndarray) -> tuple[np.ndarray, str]:
    """The nearest admissible pose (4, 4) of an unreachable MFP's ``pose`` and the words that
    name it in the error (a search: only when the message is read)."""
    near, near_theta = nearest_admissible_pose(pose, tool, robot=robot)
    return near, (f"; the nearest admissible pose (in the arm's base frame): {_fmt_pose(near, reference)} "
                  f"at link coordinates {_fmt_deg(near_theta)} deg")


def resolve_mfp(number: int, f: MainFulcrum, tool: Tool, constraint_tol_m: float, where: str,
                df_rad: float | None = None, *, robot=None) -> ResolvedMFP:
    """Euler angles, constraint check (error beyond ``constraint_tol_m`` [m], projection by Φ
    within it; a nondefined orientation is always projected), T5ref and every admissible
    closed-form solution of MFP ``number``. The projection takes the nearest admissible Φ; a
    defined orientation whose Φ would turn by more than ``df_rad`` (DF) is an error, with the
    nearest pose that satisfies the constraint (near a vertical roll axis: a tiny tilt)."""
    robot = IRB6 if robot is None else robot
    p = np.array(f.position_m)
    e = mfp_euler(f)
    T = pose_matrix(p, e)
    residual = float(constraint_residual(T, tool))
    phi, ok = solve_phi_for_constraint(p, e[1], e[2], tool, phi_hint=e[0])
    projected = e.copy()
    projected[0] = float(phi)
    # Φ = "auto" and a nondefined orientation are the planner's to choose: always projected.
    if not ok or (f.orientation.defined and not f.orientation.phi_auto and abs(residual) > constraint_tol_m):
        near = pose_matrix(p, projected)
        raise ConstraintError(
            f"{where}: violates the constraint equation of the 5-DOF arm: residual {residual:.3e} m "
            f"> tolerance {constraint_tol_m:.3e} m; the nearest pose that satisfies it (Φ turned by "
            f"{np.rad2deg(wrap_angle(projected[0] - e[0])):.6f} deg): {_fmt_pose(near, e)}",
            residual_m=residual, nearest=near, where=where,
        )
    turn = float(wrap_angle(projected[0] - e[0]))
    if f.orientation.defined and df_rad is not None and abs(turn) > df_rad * (1 + 1e-9):
        near, angle = nearest_constraint_pose(T, tool)
        raise ConstraintError(
            f"{where}: satisfying the constraint equation within its tolerance turns Φ by "
            f"{np.rad2deg(turn):.6f} deg, more than DF = {np.rad2deg(df_rad):g} deg (residual {residual:.3e} m); "
            f"the nearest pose that satisfies it is {np.rad2deg(angle):.6g} deg away: {_fmt_pose(near, e)}",
            residual_m=residual, nearest=near, where=where,
        )
    Tp = pose_matrix(p, projected)
    ik = inverse_kinematics(Tp, tool, robot=robot)
    if not ik.valid:
        limits = "the joint limits" if robot.motor_limits is None else f"the {robot.name}'s joint and motor limits"
        why = "out of reach (no closed-form solution inside the working space)"
        if ik.reachable:  # the working branch (azimuth, working elbow): its Θ'5 twin nearer the limits
            broken = min((limit_violations(sol, robot=robot) for sol in ik.solutions[:2]), key=len)
            why = f"outside {limits} (no closed-form solution inside the working space)" + (
                f": {'; '.join(broken)}" if broken else "")
        raise UnreachableError(f"{where}: {why}", where=where,
                               find_nearest=functools.partial(_nearest_admissible, Tp, tool, robot, projected))
    alts = unique_rows(ik.solutions[ik.solutions_valid])
    return ResolvedMFP(number, p, f.time_s, projected, Tp, alts, residual,
                       float(wrap_angle(projected[0] - e[0])), tool)
