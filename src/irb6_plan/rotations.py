"""Elementary rotations, ZYZ Euler angles (Paul's convention) and the frames of Figure 1.

All functions are batched over leading dimensions and work in radians [rad].
R = Rz(Φ)·Ry(Θ)·Rz(Ψ); the rotated frame's z axis is the roll (approach) axis.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cos_sin",
    "euler_zyz_to_matrix",
    "local_frame",
    "matrix_to_euler_zyz",
    "pose_from_xyz_euler",
    "pose_from_xyz_euler_deg",
    "rot_y",
    "rotation_angle",
    "rotation_vector",
    "rot_z",
    "wrap_angle",
    "wrap_to_window",
]

TWO_PI = 2.0 * np.pi


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles [rad] to [−π, π). An exact half turn maps to −π."""
    a = np.asarray(angle, dtype=float)
    return (a + np.pi) % TWO_PI - np.pi


def wrap_to_window(angle: np.ndarray | float, lower: float) -> np.ndarray:
    """Wrap angles [rad] into the 2π-wide window [lower, lower + 2π)."""
    a = np.asarray(angle, dtype=float)
    return (a - lower) % TWO_PI + lower


def cos_sin(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of ``angle`` [rad] from one tangent of the half angle:
    u = tan(θ/2), cos θ = (1 − u²)/(1 + u²), sin θ = 2u/(1 + u²).

    Same values as np.cos, np.sin to 2.3e-16 (tested), about four times faster on this
    project's machines: numpy vectorises tan, while its float64 sin and cos run a scalar loop
    on many CPUs. At θ = ±π (u ≈ ±1.6e16) the formulas still give −1 and ±1.2e−16.
    """
    u = np.tan(0.5 * np.asarray(angle, dtype=float))
    u2 = u * u
    inv = 1.0 / (1.0 + u2)
    return (1.0 - u2) * inv, 2.0 * u * inv


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about z by ``angle`` (...) [rad]."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about y by ``angle`` (...) [rad]."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def euler_zyz_to_matrix(euler: np.ndarray) -> np.ndarray:
    """R = Rz(Φ)·Ry(Θ)·Rz(Ψ) (..., 3, 3) from ``euler`` (..., 3) = (Φ, Θ, Ψ) [rad].

    Any real angles are accepted: Θ = 359° is the same rotation as Θ = −1°.
    """
    e = np.asarray(euler, dtype=float)
    cf, sf = np.cos(e[..., 0]), np.sin(e[..., 0])
    ct, st = np.cos(e[..., 1]), np.sin(e[..., 1])
    cp, sp = np.cos(e[..., 2]), np.sin(e[..., 2])
    r = np.empty(e.shape[:-1] + (3, 3))
    r[..., 0, 0] = cf * ct * cp - sf * sp
    r[..., 0, 1] = -cf * ct * sp - sf * cp
    r[..., 0, 2] = cf * st
    r[..., 1, 0] = sf * ct * cp + cf * sp
    r[..., 1, 1] = -sf * ct * sp + cf * cp
    r[..., 1, 2] = sf * st
    r[..., 2, 0] = -st * cp
    r[..., 2, 1] = st * sp
    r[..., 2, 2] = ct
    return r


def pose_from_xyz_euler(xyz_m, phi_theta_psi_rad) -> np.ndarray:
    """The tool pose (..., 4, 4): position ``xyz_m`` (..., 3) [m], rotation
    Rz(Φ)·Ry(Θ)·Rz(Ψ) of ``phi_theta_psi_rad`` (..., 3) [rad] (ZYZ, Paul's convention, as the
    task files' Φ, Θ, Ψ in the base frame). Leading dimensions broadcast. The twin in degrees
    is :func:`pose_from_xyz_euler_deg`."""
    p = np.asarray(xyz_m, dtype=float)
    e = np.asarray(phi_theta_psi_rad, dtype=float)
    if p.shape[-1:] != (3,) or e.shape[-1:] != (3,):
        raise ValueError(f"xyz_m and the Euler angles need 3 values each (..., 3), got shapes {p.shape} and {e.shape}")
    shape = np.broadcast_shapes(p.shape[:-1], e.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = euler_zyz_to_matrix(e)
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def pose_from_xyz_euler_deg(xyz_m, phi_theta_psi_deg) -> np.ndarray:
    """:func:`pose_from_xyz_euler` with Φ, Θ, Ψ in degrees [deg] (position still in metres
    [m]), as a task file or the command line gives them."""
    return pose_from_xyz_euler(xyz_m, np.deg2rad(np.asarray(phi_theta_psi_deg, dtype=float)))


def matrix_to_euler_zyz(
    rotation: np.ndarray,
    reference: np.ndarray | None = None,
    degenerate_tol: float = 1e-12,
) -> np.ndarray:
    """ZYZ Euler angles (..., 3) [rad] of rotation matrices (..., 3, 3).

    A rotation has two ZYZ representations, (Φ, Θ, Ψ) with Θ ∈ [0, π] and
    (Φ + π, −Θ, Ψ + π). Without ``reference`` the first is returned, Φ and Ψ in [−π, π).
    With ``reference`` (..., 3) [rad] the one nearer to it is returned, each angle shifted by
    whole turns to lie within π of the reference (so Θ = 359° stays near 359°).
    Where sin Θ ≈ 0 (|sin Θ| < ``degenerate_tol``) only Φ ± Ψ is defined: Φ is taken from the
    reference (or 0) and Ψ carries the rest.
    """
    r = np.asarray(rotation, dtype=float)
    st = np.hypot(r[..., 0, 2], r[..., 1, 2])
    theta = np.arctan2(st, r[..., 2, 2])
    phi = np.arctan2(r[..., 1, 2], r[..., 0, 2])
    psi = np.arctan2(r[..., 2, 1], -r[..., 2, 0])
    degenerate = st < degenerate_tol
    if reference is None:
        ref = None
        phi_d = np.zeros_like(phi)
    else:
        ref = np.broadcast_to(np.asarray(reference, dtype=float), r.shape[:-2] + (3,))
        phi_d = ref[..., 0]
    # Degenerate: Θ is 0 or π, Φ is chosen, Ψ = angle of Ry(Θ)ᵀ·Rz(Φ)ᵀ·R = Rz(Ψ).
    theta_d = np.where(r[..., 2, 2] > 0, 0.0, np.pi)
    m = np.swapaxes(rot_z(phi_d) @ rot_y(theta_d), -1, -2) @ r
    psi_d = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    phi = np.where(degenerate, phi_d, phi)
    psi = np.where(degenerate, psi_d, psi)
    theta = np.where(degenerate, theta_d, theta)
    first = np.stack([phi, theta, psi], axis=-1)
    if ref is None:
        return np.stack([wrap_angle(phi), theta, wrap_angle(psi)], axis=-1)
    second = np.stack([phi + np.pi, -theta, psi + np.pi], axis=-1)
    second = np.where(degenerate[..., None], first, second)
    a = ref + wrap_angle(first - ref)
    b = ref + wrap_angle(second - ref)
    da = np.sum(np.abs(a - ref), axis=-1)
    db = np.sum(np.abs(b - ref), axis=-1)
    return np.where((db < da)[..., None], b, a)


def local_frame(position: np.ndarray, frame: str) -> np.ndarray:
    """The local frame of Figure 1 at ``position`` (..., 3) [m], as rotations (..., 3, 3).

    ``cartesian``: the base axes. ``cylindrical``: the base frame turned about z0 by the
    point's azimuth atan2(y, x). ``spherical``: additionally turned about the new y axis by the
    point's polar angle atan2(√(x²+y²), z), so that its z axis points along the position vector.
    """
    p = np.asarray(position, dtype=float)
    azimuth = np.arctan2(p[..., 1], p[..., 0])
    if frame == "cartesian":
        return np.broadcast_to(np.eye(3), p.shape[:-1] + (3, 3)).copy()
    if frame == "cylindrical":
        return rot_z(azimuth)
    if frame == "spherical":
        polar = np.arctan2(np.hypot(p[..., 0], p[..., 1]), p[..., 2])
        return rot_z(azimuth) @ rot_y(polar)
    raise ValueError(f"unknown frame {frame!r}; valid: 'cartesian', 'cylindrical', 'spherical'")


def rotation_angle(ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """The angle [rad] of the rotation taking ``ra`` to ``rb`` (..., 3, 3): of raᵀ·rb.

    atan2 of the skew part's norm and the trace term keeps full precision near 0 and π
    (arccos of the trace alone loses half the digits near 0).
    """
    rel = np.swapaxes(ra, -1, -2) @ rb
    cos_angle = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    skew = np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
                     rel[..., 1, 0] - rel[..., 0, 1]], axis=-1)
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), cos_angle)


def rotation_vector(rot: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, angle in [0, π]) of rotations (..., 3, 3) [rad]:
    the logarithm map of SO(3), through the quaternion (Shepperd's branch choice keeps full
    precision near 0 and near π)."""
    r = np.asarray(rot, dtype=float)
    tr = np.trace(r, axis1=-2, axis2=-1)
    d = np.stack([tr, r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]], axis=-1)
    k = np.argmax(d, axis=-1)
    q = np.empty(r.shape[:-2] + (4,))  # (w, x, y, z)
    # The largest of 4w², 4x², 4y², 4z² is computed from the diagonal, the others from it.
    for case in range(4):
        m = k == case
        if not np.any(m):
            continue
        a = r[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + a[:, 0, 0] + a[:, 1, 1] + a[:, 2, 2])
            q[m] = np.stack([0.25 * s, (a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s,
                             (a[:, 1, 0] - a[:, 0, 1]) / s], -1)
        elif case == 1:
            s = 2.0 * np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2])
            q[m] = np.stack([(a[:, 2, 1] - a[:, 1, 2]) / s, 0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s,
                             (a[:, 0, 2] + a[:, 2, 0]) / s], -1)
        elif case == 2:
            s = 2.0 * np.sqrt(1.0 - a[:, 0, 0] + a[:, 1, 1] - a[:, 2, 2])
            q[m] = np.stack([(a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s,
                             (a[:, 1, 2] + a[:, 2, 1]) / s], -1)
        else:
            s = 2.0 * np.sqrt(1.0 - a[:, 0, 0] - a[:, 1, 1] + a[:, 2, 2])
            q[m] = np.stack([(a[:, 1, 0] - a[:, 0, 1]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s,
                             (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s], -1)
    q = np.where(q[..., :1] < 0, -q, q)  # w >= 0: the angle in [0, π]
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, q[..., 0])
    scale = np.where(n > 1e-300, angle / np.where(n > 1e-300, n, 1.0), 2.0)
    return v * scale[..., None]
