"""The constraint equation of the 5-DOF arm, its closed-form projections and the rigid check."""

from __future__ import annotations

import numpy as np

from ..rotations import rot_z, rotation_angle
from .arrays import as_array
from .forward import Tool

__all__ = ["CONSTRAINT_TOL_M", "ROTATION_TOL", "constraint_residual", "nearest_constraint_pose",
           "project_to_constraint", "rotation_error", "solve_phi_for_constraint"]

CONSTRAINT_TOL_M = 1e-5
"""Default largest constraint residual [m] for a pose to count as satisfying it (IK validity):
10 µm. A pose typed at the precision this package prints its angles (4 decimals of a degree,
an error up to 5e-5° = 8.7e-7 rad in Φ) has a residual up to ρ·8.7e-7 m, 1.7e-6 m at the
whole arm's length (1.92 m); 10 µm takes it with a margin of 5, and a pose within it is
reached to about that distance, well inside any task's tube (DP/2). Beyond it, IK says why
(:class:`~irb6_plan.kinematics.IKReason` ``CONSTRAINT``, ``IKResult.reason``)."""
ROTATION_TOL = 1e-6
"""Largest deviation of a pose from a rigid transform for IK validity: every entry of
RᵀR − I (via |x|² − 1, |z|² − 1, x·z and y − z × x, which also fixes det R = +1) and of the
bottom row from (0, 0, 0, 1), in absolute terms. Poses rounded to 7 decimals pass."""


def constraint_residual(pose, tool: Tool) -> np.ndarray:
    """The constraint equation of the 5-DOF arm, evaluated at tool poses (..., 4, 4) [m].

    The wrist centre w = O6 − l6·x − (λ5 + λ6)·a and the roll axis a must lie in one
    vertical plane through the column axis: (w × a)·z0 = 0. Since a × a = 0 and
    x × a = −y (a = z of the tool frame), this is

        g = O6x·ay − O6y·ax + l6·yz = 0,

    independent of λ6. For l6 = 0 it reduces to docs/model.md's p5x·ay − p5y·ax = 0 (p5 and O6
    differ by a multiple of a). g is a length [m]: the distance of w from the vertical plane
    containing a, times the horizontal part |a_h| of the roll axis.
    """
    T = as_array(pose, (4, 4), "pose")
    o = T[..., :3, 3]
    a = T[..., :3, 2]
    y = T[..., :3, 1]
    return o[..., 0] * a[..., 1] - o[..., 1] * a[..., 0] + tool.l6 * y[..., 2]


def solve_phi_for_constraint(position, theta, psi, tool: Tool, phi_hint=None, vertical: str = "hint"):
    """Φ [rad] that makes the pose (position, Rz(Φ)Ry(Θ)Rz(Ψ)) satisfy the constraint.

    With the ZYZ matrix, g = sin Θ·(ρ·sin(Φ − φ_p) + l6·sin Ψ), where ρ and φ_p are the
    horizontal distance and azimuth of the tool point. So Φ = φ_p + asin(−l6 sin Ψ / ρ) or
    Φ = φ_p + π − asin(−l6 sin Ψ / ρ). Of the two, the one nearer to ``phi_hint`` (default:
    φ_p's branch) is returned, shifted by whole turns to lie within π of the hint.
    Where sin Θ = 0 any Φ satisfies it: ``vertical = "hint"`` returns the hint there (an MFP
    keeps the user's Φ), ``"limit"`` the same closed form as beside it, its limit as Θ → 0
    (an AFP stays continuous with its neighbours). Returns (Φ, ok) where ok is False where
    no Φ exists (|l6 sin Ψ| > ρ).
    """
    p = np.asarray(position, dtype=float)
    th = np.asarray(theta, dtype=float)
    ps = np.asarray(psi, dtype=float)
    rho = np.hypot(p[..., 0], p[..., 1])
    az = np.arctan2(p[..., 1], p[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(rho > 0, -tool.l6 * np.sin(ps) / rho, np.where(tool.l6 * np.sin(ps) == 0, 0.0, np.inf))
    ok = np.abs(ratio) <= 1.0
    delta = np.arcsin(np.clip(ratio, -1.0, 1.0))
    cand1 = az + delta
    cand2 = az + np.pi - delta
    hint = cand1 if phi_hint is None else np.asarray(phi_hint, dtype=float)
    c1 = hint + (cand1 - hint + np.pi) % (2 * np.pi) - np.pi
    c2 = hint + (cand2 - hint + np.pi) % (2 * np.pi) - np.pi
    phi = np.where(np.abs(c2 - hint) < np.abs(c1 - hint), c2, c1)
    free = np.abs(np.sin(th)) < 1e-15
    if vertical == "hint":
        phi = np.where(free, hint, phi)
    else:
        phi = np.where(free & ~ok, hint, phi)
    return phi, ok | free


def project_to_constraint(pose, tool: Tool):
    """The nearest pose that satisfies the constraint, turning the orientation about z0.

    The position is kept and the rotation is pre-multiplied by Rz(δ) with the smallest |δ|
    that zeroes :func:`constraint_residual` (in Euler terms: Φ changes by δ, Θ and Ψ stay).
    Returns (projected poses (..., 4, 4), δ (...) [rad], ok (...)); ok is False where no
    rotation about z0 satisfies the constraint (then δ brings it as close as it can).
    """
    T = as_array(pose, (4, 4), "pose")
    o = T[..., :3, 3]
    a = T[..., :3, 2]
    yz = T[..., 2, 1]
    rho = np.hypot(o[..., 0], o[..., 1])
    ah = np.hypot(a[..., 0], a[..., 1])
    # g(δ) = ρ·|a_h|·sin(φ_a + δ − φ_p) + l6·y_z ; y_z does not change under Rz(δ).
    beta = np.arctan2(a[..., 1], a[..., 0]) - np.arctan2(o[..., 1], o[..., 0])
    denom = rho * ah
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(denom > 0, -tool.l6 * yz / denom, 0.0)
    ok = (np.abs(ratio) <= 1.0) | (denom == 0)
    s = np.arcsin(np.clip(ratio, -1.0, 1.0))
    d1 = (s - beta + np.pi) % (2 * np.pi) - np.pi
    d2 = (np.pi - s - beta + np.pi) % (2 * np.pi) - np.pi
    delta = np.where(np.abs(d2) < np.abs(d1), d2, d1)
    delta = np.where(denom > 0, delta, 0.0)
    out = T.copy()
    out[..., :3, :3] = rot_z(delta) @ T[..., :3, :3]
    return out, delta, ok


def _exp_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation (3, 3) by the rotation vector ``w`` (3,) [rad]."""
    th = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * (K @ K)


def nearest_constraint_pose(pose, tool: Tool, iterations: int = 50) -> tuple[np.ndarray, float]:
    """The pose nearest in orientation to ``pose`` (4, 4) that satisfies the constraint, the
    position kept: the rotation turned by the smallest rotation found (minimum-norm Newton
    steps on the rotation vector, left-composed), and the angle [rad] it is turned by.

    Unlike :func:`project_to_constraint` (a turn about z0, that is a change of Φ alone) this
    may tilt the roll axis: near a vertical roll axis a tiny tilt satisfies the constraint
    where Φ alone would turn by up to 90°."""
    T = as_array(pose, (4, 4), "pose")
    o = T[:3, 3]
    c = np.array([-o[1], o[0], 0.0])  # ∂g/∂a
    R = T[:3, :3].copy()
    for _ in range(iterations):
        a, y = R[:, 2], R[:, 1]
        g = float(c @ a + tool.l6 * y[2])
        if abs(g) < 1e-15:
            break
        J = np.cross(a, c) + tool.l6 * np.cross(y, [0.0, 0.0, 1.0])
        nj = float(J @ J)
        if nj < 1e-30:
            break
        d = -g * J / nj
        R = _exp_so3(d) @ R
    out = T.copy()
    out[:3, :3] = R
    return out, float(rotation_angle(R, T[:3, :3]))


def rotation_error(pose) -> np.ndarray:
    """How far poses (..., 4, 4) are from rigid transforms (...): the largest of |x|² − 1,
    |z|² − 1, x·z, the entries of y − z × x (x, y, z the rotation's columns; this also rules
    out det R = −1) and the bottom row's difference from (0, 0, 0, 1), in absolute value."""
    T = np.asarray(pose, dtype=float)
    x, y, z = T[..., :3, 0], T[..., :3, 1], T[..., :3, 2]
    cx = z[..., 1] * x[..., 2] - z[..., 2] * x[..., 1]
    cy = z[..., 2] * x[..., 0] - z[..., 0] * x[..., 2]
    cz = z[..., 0] * x[..., 1] - z[..., 1] * x[..., 0]
    err = np.abs(np.sum(x * x, axis=-1) - 1.0)
    err = np.maximum(err, np.abs(np.sum(z * z, axis=-1) - 1.0))
    err = np.maximum(err, np.abs(np.sum(x * z, axis=-1)))
    for d in (y[..., 0] - cx, y[..., 1] - cy, y[..., 2] - cz, T[..., 3, 0], T[..., 3, 1], T[..., 3, 2],
              T[..., 3, 3] - 1.0):
        err = np.maximum(err, np.abs(d))
    return err
