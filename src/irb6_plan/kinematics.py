"""Analytic kinematics of the IRb-6 in link natural coordinates Θ'1..Θ'5 (docs/model.md).

Forward kinematics, the one-step closed-form inverse with every alternative solution, the
constraint equation of the 5-DOF arm (general tool offset l6), its closed-form projection,
the geometric Jacobian and the singular states. Batched over leading dimensions; radians
[rad] and metres [m] throughout.

Forward kinematics (s_i = sin Θ'i, c_i = cos Θ'i)::

    r  = l2 c2 + l3 c3 + λ5 c4
    p5 = (c1 r, s1 r, l1 − l2 s2 − l3 s3 − λ5 s4)
    R5 = Rz(Θ'1) · Ry(90° + Θ'4) · Rz(Θ'5)
    O6 = p5 + R5 · (l6, 0, λ6)

The tool frame has the axes of R5 (its z axis is the roll axis) and its origin at O6.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from . import params
from .errors import KinematicsInputError
from .rotations import cos_sin, rot_z, rotation_vector

__all__ = [
    "IKResult",
    "SingularState",
    "Tool",
    "constraint_residual",
    "forward_kinematics",
    "inverse_kinematics",
    "clamp_into_limits",
    "inverse_kinematics_batch",
    "jacobian",
    "nearest_admissible",
    "nearest_admissible_pose",
    "nearest_constraint_pose",
    "project_to_constraint",
    "singular_states",
    "solve_phi_for_constraint",
]

CONSTRAINT_TOL_M = 1e-9
"""Default largest constraint residual [m] for a pose to count as satisfying it (IK validity)."""
LIMIT_TOL_RAD = 1e-9
"""Default widening of the joint limits [rad] in the validity test (rounding of limit poses)."""
ORIENTATION_WEIGHT_M = 1e-4
"""Weight [m/rad] of the orientation change in the nearest admissible pose: a turn of 1 rad
costs as much as a tool-point distance of 0.1 mm, so the distance comes first and the
orientation changes only as far as it must (docs/plan2.md, "Corrections")."""
ROTATION_TOL = 1e-6
"""Largest deviation of a pose from a rigid transform for IK validity: every entry of
RᵀR − I (via |x|² − 1, |z|² − 1, x·z and y − z × x, which also fixes det R = +1) and of the
bottom row from (0, 0, 0, 1), in absolute terms. Poses rounded to 7 decimals pass."""
NEAREST_ITERATIONS = 30
"""Largest number of Levenberg–Marquardt steps of :func:`nearest_admissible`."""


@dataclass(frozen=True)
class Tool:
    """The task's tool: ``l6`` along the flange's x5 axis and ``lambda6`` along the roll axis
    beyond the flange [m]. The tool point is O6 = p5 + R5·(l6, 0, λ6)."""

    l6: float = 0.0
    lambda6: float = 0.0

    def __post_init__(self) -> None:
        for name in ("l6", "lambda6"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not np.isfinite(v):
                raise KinematicsInputError(f"Tool.{name} must be a finite number [m], got {v!r}")

    @property
    def offset(self) -> np.ndarray:
        """The tool point in the flange frame, (l6, 0, λ6) [m]."""
        return np.array([self.l6, 0.0, self.lambda6])


class SingularState(enum.IntFlag):
    """Bit flags of the singular states (docs/model.md), as returned by :func:`singular_states`.

    Rank loss of the 6x5 Jacobian: ``STRETCHED`` (Θ'3 − Θ'2 = 0° or 180°, the elbow
    solutions merge) and ``COLUMN_ROLL_ALIGNED`` (the roll axis on the column axis).
    Degenerate inverse formulas with full rank: ``ROLL_VERTICAL`` (Θ'4 = ±90°: only Φ + Ψ is
    defined), ``FLANGE_ON_AXIS`` (Θ'1 fixed by the roll axis only) and ``THETA5_DOUBLE``
    (Θ'5 and Θ'5 ± 360° both inside the window). ``SingularState(4)`` is ROLL_VERTICAL.
    """

    NONE = 0
    STRETCHED = 1
    COLUMN_ROLL_ALIGNED = 2
    ROLL_VERTICAL = 4
    FLANGE_ON_AXIS = 8
    THETA5_DOUBLE = 16
    RANK_LOSS = STRETCHED | COLUMN_ROLL_ALIGNED

    @classmethod
    def describe(cls, flags: int) -> list[str]:
        """The names of the states set in ``flags``, lower case (as in the CSV)."""
        return [s.name.lower() for s in _SINGLE_STATES if int(flags) & s]

    @classmethod
    def from_names(cls, names: str) -> "SingularState":
        """The flags of names joined by '+' (the CSV's ``singular_states`` cell)."""
        out = cls.NONE
        for n in filter(None, names.split("+")):
            out |= cls[n.upper()]
        return out


_SINGLE_STATES = (SingularState.STRETCHED, SingularState.COLUMN_ROLL_ALIGNED, SingularState.ROLL_VERTICAL,
                  SingularState.FLANGE_ON_AXIS, SingularState.THETA5_DOUBLE)


def _as_array(x, last: tuple[int, ...], name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim < len(last) or a.shape[a.ndim - len(last):] != last:
        raise KinematicsInputError(
            f"{name} must have shape (..., {', '.join(map(str, last))}), got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise KinematicsInputError(
            f"{name} must be finite; {name}[{', '.join(map(str, bad))}] = {a[tuple(bad)]}"
        )
    return a


def flange_position_and_rotation(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flange origin p5 (..., 3) [m] and rotation R5 (..., 3, 3) for Θ' (..., 5) [rad]
    (:func:`forward_kinematics` without a tool)."""
    T = forward_kinematics(theta)
    return T[..., :3, 3], T[..., :3, :3]


def _fk_into(t: np.ndarray, tool: Tool, out: np.ndarray) -> None:
    """Forward kinematics of Θ' (n, 5) into ``out`` (n, 4, 4), entry by entry.

    R5 = Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5) multiplied out: with Ry(90° + Θ'4) = [[−s4, 0, c4],
    [0, 1, 0], [−c4, 0, −s4]], R5 = [[−c1s4c5 − s1s5, c1s4s5 − s1c5, c1c4],
    [−s1s4c5 + c1s5, s1s4s5 + c1c5, s1c4], [−c4c5, c4s5, −s4]].
    """
    c, s = cos_sin(t)
    c1, c2, c3, c4, c5 = c.T
    s1, s2, s3, s4, s5 = s.T
    s4c5, s4s5 = s4 * c5, s4 * s5
    r00 = -c1 * s4c5 - s1 * s5
    r10 = -s1 * s4c5 + c1 * s5
    r20 = -c4 * c5
    r02, r12, r22 = c1 * c4, s1 * c4, -s4
    out[:, 0, 0] = r00
    out[:, 0, 1] = c1 * s4s5 - s1 * c5
    out[:, 0, 2] = r02
    out[:, 1, 0] = r10
    out[:, 1, 1] = s1 * s4s5 + c1 * c5
    out[:, 1, 2] = r12
    out[:, 2, 0] = r20
    out[:, 2, 1] = c4 * s5
    out[:, 2, 2] = r22
    r = params.L2 * c2 + params.L3 * c3 + params.LAMBDA5 * c4
    l6, lam6 = tool.l6, tool.lambda6
    out[:, 0, 3] = c1 * r + l6 * r00 + lam6 * r02
    out[:, 1, 3] = s1 * r + l6 * r10 + lam6 * r12
    out[:, 2, 3] = (params.L1 - params.L2 * s2 - params.L3 * s3 - params.LAMBDA5 * s4
                    + l6 * r20 + lam6 * r22)
    out[:, 3, :3] = 0.0
    out[:, 3, 3] = 1.0


PARALLEL_MIN = 65536
"""Batches at least this large are split into chunks over the machine's cores."""


def _in_chunks(n: int, chunk: int, work, threads: int | None = None) -> None:
    """Call ``work(start, stop)`` over [0, n) in chunks, on threads when it pays."""
    import os

    starts = range(0, n, chunk)
    workers = threads or os.cpu_count() or 1
    if workers == 1 or n < PARALLEL_MIN:
        for s0 in starts:
            work(s0, min(s0 + chunk, n))
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(workers) as ex:
        list(ex.map(lambda s0: work(s0, min(s0 + chunk, n)), starts))


def forward_kinematics(theta, tool: Tool = Tool(), *, out: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous matrices (..., 4, 4) of the tool frame in the base frame {0}.

    ``theta``: link natural coordinates Θ'1..Θ'5 (..., 5) [rad]; ``tool``: l6, λ6 [m].
    Large batches run in chunks on all cores. ``out``: an array of shape (..., 4, 4) to fill
    (saves the allocation, and its page faults, on repeated large batches).
    """
    t = _as_array(theta, (5,), "theta")
    flat = t.reshape(-1, 5)
    if out is None:
        result = np.empty(t.shape[:-1] + (4, 4))
    elif out.shape != t.shape[:-1] + (4, 4) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise KinematicsInputError(f"out must be a C-contiguous float64 array of shape {t.shape[:-1] + (4, 4)}")
    else:
        result = out
    out = result.reshape(-1, 4, 4)  # a view: contiguous

    def work(a: int, b: int) -> None:
        _fk_into(flat[a:b], tool, out[a:b])

    _in_chunks(flat.shape[0], 16384, work)
    return result


def constraint_residual(pose, tool: Tool = Tool()) -> np.ndarray:
    """The constraint equation of the 5-DOF arm, evaluated at tool poses (..., 4, 4) [m].

    The wrist centre w = O6 − l6·x − (λ5 + λ6)·a and the roll axis a must lie in one
    vertical plane through the column axis: (w × a)·z0 = 0. Since a × a = 0 and
    x × a = −y (a = z of the tool frame), this is

        g = O6x·ay − O6y·ax + l6·yz = 0,

    independent of λ6. For l6 = 0 it reduces to docs/model.md's p5x·ay − p5y·ax = 0 (p5 and O6
    differ by a multiple of a). g is a length [m]: the distance of w from the vertical plane
    containing a, times the horizontal part |a_h| of the roll axis.
    """
    T = _as_array(pose, (4, 4), "pose")
    o = T[..., :3, 3]
    a = T[..., :3, 2]
    y = T[..., :3, 1]
    return o[..., 0] * a[..., 1] - o[..., 1] * a[..., 0] + tool.l6 * y[..., 2]


def solve_phi_for_constraint(position, theta, psi, tool: Tool = Tool(), phi_hint=None, vertical: str = "hint"):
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


def project_to_constraint(pose, tool: Tool = Tool()):
    """The nearest pose that satisfies the constraint, turning the orientation about z0.

    The position is kept and the rotation is pre-multiplied by Rz(δ) with the smallest |δ|
    that zeroes :func:`constraint_residual` (in Euler terms: Φ changes by δ, Θ and Ψ stay).
    Returns (projected poses (..., 4, 4), δ (...) [rad], ok (...)); ok is False where no
    rotation about z0 satisfies the constraint (then δ brings it as close as it can).
    """
    T = _as_array(pose, (4, 4), "pose")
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


def nearest_constraint_pose(pose, tool: Tool = Tool(), iterations: int = 50) -> tuple[np.ndarray, float]:
    """The pose nearest in orientation to ``pose`` (4, 4) that satisfies the constraint, the
    position kept: the rotation turned by the smallest rotation found (minimum-norm Newton
    steps on the rotation vector, left-composed), and the angle [rad] it is turned by.

    Unlike :func:`project_to_constraint` (a turn about z0, that is a change of Φ alone) this
    may tilt the roll axis: near a vertical roll axis a tiny tilt satisfies the constraint
    where Φ alone would turn by up to 90°."""
    from .rotations import rotation_angle

    T = _as_array(pose, (4, 4), "pose")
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


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`inverse_kinematics` for poses of shape (...).

    - ``theta`` (..., 5) [rad]: the preferred solution, the first valid one of ``solutions``
      (or, where none is valid, the first geometric one; see ``valid``).
    - ``valid`` (...): a valid solution exists: the pose is a rigid transform (to
      :data:`ROTATION_TOL`, see ``rotation_error``), reachable, inside the limits, constraint
      satisfied to ``constraint_tol``.
    - ``residual_m`` (...): the constraint residual [m] (:func:`constraint_residual`).
    - ``reachable`` (...): the wrist centre is within the arm's reach.
    - ``solutions`` (..., 8, 5) [rad]: every closed-form solution, ordered
      (Θ'1 branch: azimuth, azimuth + π) × (elbow: working, other) × (Θ'5: the lower, then
      the upper of the value in the window and its ± 360° twin; both are admissible only at
      the window's edges).
    - ``solutions_valid`` (..., 8): which of them are inside the limits (and reachable).
    - ``states`` (...): :class:`SingularState` flags of ``theta``.
    - ``rotation_error`` (...): :func:`rotation_error` of each pose; above :data:`ROTATION_TOL`
      the pose is not a rotation and ``valid`` is False.
    """

    theta: np.ndarray
    valid: np.ndarray
    residual_m: np.ndarray
    reachable: np.ndarray
    solutions: np.ndarray
    solutions_valid: np.ndarray
    states: np.ndarray
    limits: params.JointLimits = field(default=params.LIMITS, repr=False)
    pose: np.ndarray | None = field(default=None, repr=False)
    tool: Tool = field(default=Tool(), repr=False)
    constraint_tol: float = field(default=CONSTRAINT_TOL_M, repr=False)
    rotation_error: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_valid(self) -> np.ndarray:
        """Number of admissible alternative solutions (...)."""
        return np.sum(self.solutions_valid, axis=-1)

    def checked(self, name: str = "pose") -> np.ndarray:
        """``theta`` where every pose has a valid solution; otherwise raise for the first one
        that has none: :class:`ConstraintError` (with the residual and the nearest pose that
        satisfies the constraint) or :class:`UnreachableError` (out of reach, or which joint
        limit is crossed, with the nearest admissible pose)."""
        from .errors import ConstraintError, UnreachableError

        bad = np.argwhere(~np.atleast_1d(self.valid))
        if bad.size == 0:
            return self.theta
        idx = tuple(bad[0]) if np.ndim(self.valid) else ()
        label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
        T = self.pose[idx] if self.pose is not None else None
        if self.rotation_error is not None and not float(np.asarray(self.rotation_error)[idx]) <= ROTATION_TOL:
            raise KinematicsInputError(
                f"{label} is not a rigid transform: its rotation is not orthonormal with det +1 (or its bottom row "
                f"is not 0 0 0 1): deviation {float(np.asarray(self.rotation_error)[idx]):.3e} > tolerance "
                f"{ROTATION_TOL:.0e} (kinematics.ROTATION_TOL)")
        res = float(np.asarray(self.residual_m)[idx])
        if abs(res) > self.constraint_tol:
            near = project_to_constraint(T, self.tool)[0] if T is not None else None
            raise ConstraintError(
                f"{label} violates the constraint equation: residual {res:.3e} m > tolerance "
                f"{self.constraint_tol:.1e} m; the nearest pose that satisfies it (turned about "
                f"z0) is project_to_constraint(pose)[0]:\n{np.array2string(near, precision=6)}",
                residual_m=res, nearest=near, where=label,
            )
        near = nearest_admissible_pose(T, self.tool, limits=self.limits)[0] if T is not None else None
        if not bool(np.asarray(self.reachable)[idx]):
            reach = params.L2 + params.L3
            wrist = f"out of reach of the arm (its wrist at most l2 + l3 = {reach:g} m from the shoulder)"
            raise UnreachableError(f"{label} is {wrist}; nearest admissible pose:\n"
                                   f"{np.array2string(near, precision=6)}", nearest=near, where=label)
        th = np.rad2deg(self.solutions[idx][0])
        lo, hi = np.rad2deg(self.limits.lower_array), np.rad2deg(self.limits.upper_array)
        j = int(np.argmax(np.maximum(lo - th, th - hi)))
        raise UnreachableError(
            f"{label} needs Θ'{j + 1} = {th[j]:.4f} deg, outside [{lo[j]:g}, {hi[j]:g}] deg "
            f"(no branch is inside the limits); nearest admissible pose:\n"
            f"{np.array2string(near, precision=6)}", nearest=near, where=label,
        )


def _wrist(o, x, a, tool: Tool):
    """Wrist centre w = O6 − l6·x − (λ5 + λ6)·a [m], as three arrays."""
    k = params.LAMBDA5 + tool.lambda6
    wx = o[0] - k * a[0]
    wy = o[1] - k * a[1]
    wz = o[2] - k * a[2]
    if tool.l6 != 0.0:
        wx = wx - tool.l6 * x[0]
        wy = wy - tool.l6 * x[1]
        wz = wz - tool.l6 * x[2]
    return wx, wy, wz


def _azimuth(wx, wy, a, flip: bool):
    """cos, sin of Θ'1 and the wrist's signed distance ρ from the column axis (and ρ²)."""
    rho2 = wx * wx + wy * wy
    rho = np.sqrt(rho2)
    on_axis = rho < 1e-12
    if np.any(on_axis):  # Θ'1 from the roll axis (or 0 if it is vertical too)
        ah = np.hypot(a[0], a[1])
        use_a = on_axis & (ah > 1e-12)
        safe_ah = np.where(use_a, ah, 1.0)
        c1 = np.where(on_axis, np.where(use_a, a[0] / safe_ah, 1.0), wx / np.where(on_axis, 1.0, rho))
        s1 = np.where(on_axis, np.where(use_a, a[1] / safe_ah, 0.0), wy / np.where(on_axis, 1.0, rho))
        rho = np.where(on_axis, 0.0, rho)
        rho2 = rho * rho
    else:
        inv = 1.0 / rho
        c1 = wx * inv
        s1 = wy * inv
    if flip:
        c1, s1, rho = -c1, -s1, -rho
    return c1, s1, rho, rho2


def _arm(rho, rho2, h, elbow: int):
    """Θ'2, Θ'3 of the planar two-link triangle l2(c2, s2) + l3(c3, s3) = (ρ, h), and reach."""
    l2, l3 = params.L2, params.L3
    d2 = rho2 + h * h
    inv_d = 1.0 / np.maximum(np.sqrt(d2), 1e-300)
    cos_al = (d2 + (l2 * l2 - l3 * l3)) * (inv_d * (0.5 / l2))
    reach = np.abs(cos_al) <= 1.0 + 1e-12  # d = 0 gives |cos α| = inf: unreachable
    cos_al = np.clip(cos_al, -1.0, 1.0)
    sin_al = np.sqrt(1.0 - cos_al * cos_al)
    cphi = rho * inv_d
    sphi = h * inv_d
    if elbow < 0:
        sin_al = -sin_al
    c2 = cphi * cos_al + sphi * sin_al
    s2 = sphi * cos_al - cphi * sin_al
    return np.arctan2(s2, c2), np.arctan2(h - l2 * s2, rho - l2 * c2), reach


def _wrist_angles(c1, s1, x, a, lower5: float):
    """Θ'4 = atan2(−az, a·u1) and Θ'5 in [lower5, lower5 + 2π)."""
    u = c1 * a[0] + s1 * a[1]
    th4 = np.arctan2(-a[2], u)
    # Normalise (u, −az): it is a unit vector only where the constraint holds exactly.
    inv_n = 1.0 / np.maximum(np.sqrt(u * u + a[2] * a[2]), 1e-300)
    s5 = c1 * x[1] - s1 * x[0]
    c5 = (a[2] * (c1 * x[0] + s1 * x[1]) - u * x[2]) * inv_n
    th5 = np.arctan2(s5, c5)  # in (−π, π]; shift into [lower5, lower5 + 2π)
    if lower5 > -np.pi:
        th5 = np.where(th5 < lower5, th5 + 2 * np.pi, th5)
    if lower5 + 2 * np.pi <= np.pi:
        th5 = np.where(th5 >= lower5 + 2 * np.pi, th5 - 2 * np.pi, th5)
    return th4, th5


def _branch(o, x, a, tool: Tool, lower5: float, flip: bool, elbow: int):
    """One closed-form branch, algebraically (five atan2, three square roots a pose).

    ``o``, ``x``, ``a``: tool point and the tool frame's x and z axes, tuples of three arrays.
    ``flip``: Θ'1 = azimuth of the wrist + π; ``elbow`` +1 is the IRb-6's working elbow
    (Θ'2 = φ − α), −1 the other. Returns (Θ'1..Θ'5 arrays [rad], reachable mask); Θ'5 lies in
    [lower5, lower5 + 2π).
    """
    wx, wy, wz = _wrist(o, x, a, tool)
    c1, s1, rho, rho2 = _azimuth(wx, wy, a, flip)
    th2, th3, reach = _arm(rho, rho2, params.L1 - wz, elbow)
    th4, th5 = _wrist_angles(c1, s1, x, a, lower5)
    return (np.arctan2(s1, c1), th2, th3, th4, th5), reach


def _working_branch_scalar(T: np.ndarray, tool: Tool, limits: params.JointLimits,
                           constraint_tol: float, limit_tol: float):
    """:func:`_branch` (Θ'1 = azimuth, working elbow) for one pose with ``math`` floats:
    the same formulas without numpy's per-call overhead (tests compare the two)."""
    import math

    ox, oy, oz = float(T[0, 3]), float(T[1, 3]), float(T[2, 3])
    xx, xy, xz = float(T[0, 0]), float(T[1, 0]), float(T[2, 0])
    ax, ay, az = float(T[0, 2]), float(T[1, 2]), float(T[2, 2])
    k = params.LAMBDA5 + tool.lambda6
    wx, wy, wz = ox - tool.l6 * xx - k * ax, oy - tool.l6 * xy - k * ay, oz - tool.l6 * xz - k * az
    rho = math.hypot(wx, wy)
    if rho < 1e-12:
        ah = math.hypot(ax, ay)
        c1, s1 = (ax / ah, ay / ah) if ah > 1e-12 else (1.0, 0.0)
        rho = 0.0
    else:
        c1, s1 = wx / rho, wy / rho
    h = params.L1 - wz
    l2, l3 = params.L2, params.L3
    d2 = rho * rho + h * h
    d = math.sqrt(d2)
    if d == 0.0:
        return None, False
    cos_al = (l2 * l2 + d2 - l3 * l3) / (2.0 * l2 * d)
    reach = abs(cos_al) <= 1.0 + 1e-12
    cos_al = min(1.0, max(-1.0, cos_al))
    sin_al = math.sqrt(1.0 - cos_al * cos_al)
    cphi, sphi = rho / d, h / d
    c2 = cphi * cos_al + sphi * sin_al
    s2 = sphi * cos_al - cphi * sin_al
    u, v = c1 * ax + s1 * ay, -az
    n = math.hypot(u, v) or 1.0
    s4, c4 = v / n, u / n
    lower5 = limits.lower[4]
    th5 = (math.atan2(-s1 * xx + c1 * xy, -(s4 * (c1 * xx + s1 * xy) + c4 * xz)) - lower5) % (2 * math.pi) + lower5
    th = np.array([math.atan2(s1, c1), math.atan2(s2, c2), math.atan2(h - l2 * s2, rho - l2 * c2),
                   math.atan2(v, u), th5])
    res = ox * ay - oy * ax + tool.l6 * float(T[2, 1])
    ok = reach and abs(res) <= constraint_tol and all(
        lo - limit_tol <= t <= hi + limit_tol for t, lo, hi in zip(th, limits.lower, limits.upper, strict=True))
    return th, bool(ok)


def _inverse_kinematics_scalar(T: np.ndarray, tool: Tool, limits: params.JointLimits, constraint_tol: float,
                               limit_tol: float) -> IKResult | None:
    """:func:`inverse_kinematics` of one pose (4, 4) with ``math`` floats: every operation of
    the batched path (:func:`_wrist`, :func:`_azimuth`, :func:`_wrist_angles`, :func:`_arm`,
    :func:`singular_states`) in the same order, without numpy's per-call overhead; the same
    values (tests compare the two on many poses). None if an entry is not finite (the batched
    path then raises its error)."""
    import math

    (x0, y0, a0, o0), (x1, y1, a1, o1), (x2, y2, a2, o2), _ = T.tolist()
    if not math.isfinite(x0 + y0 + a0 + o0 + x1 + y1 + a1 + o1 + x2 + y2 + a2 + o2 + sum(_)):
        return None
    two_pi, pi = 2.0 * math.pi, math.pi
    sqrt = math.sqrt
    lo, hi = limits.lower, limits.upper
    lo_t = [v - limit_tol for v in lo]
    hi_t = [v + limit_tol for v in hi]
    k = params.LAMBDA5 + tool.lambda6
    wx, wy, wz = o0 - k * a0, o1 - k * a1, o2 - k * a2
    l6 = tool.l6
    if l6 != 0.0:
        wx, wy, wz = wx - l6 * x0, wy - l6 * x1, wz - l6 * x2
    h = params.L1 - wz
    l2, l3 = params.L2, params.L3
    rho2 = wx * wx + wy * wy
    rho = sqrt(rho2)
    if rho < 1e-12:  # Θ'1 from the roll axis (or 0 if it is vertical too)
        ah = float(np.hypot(a0, a1))
        c1, s1 = (a0 / ah, a1 / ah) if ah > 1e-12 else (1.0, 0.0)
        rho = 0.0
        rho2 = rho * rho
    else:
        inv = 1.0 / rho
        c1, s1 = wx * inv, wy * inv
    d2 = rho2 + h * h
    inv_d = 1.0 / max(sqrt(d2), 1e-300)
    cos_al = (d2 + (l2 * l2 - l3 * l3)) * (inv_d * (0.5 / l2))
    reach = abs(cos_al) <= 1.0 + 1e-12
    cos_al = min(1.0, max(-1.0, cos_al))
    sin_al = sqrt(1.0 - cos_al * cos_al)
    lower5 = lo[4]
    # Every atan2 argument first, then one np.arctan2 call: the same atan2 as the batched
    # path (numpy's SIMD atan2 and libm's math.atan2 differ in the last bit now and then).
    ys: list[float] = []
    xs: list[float] = []
    for flip in (False, True):
        if flip:
            c1, s1, rho = -c1, -s1, -rho
        u = c1 * a0 + s1 * a1
        inv_n = 1.0 / max(sqrt(u * u + a2 * a2), 1e-300)
        ys += (s1, -a2, c1 * x1 - s1 * x0)
        xs += (c1, u, (a2 * (c1 * x0 + s1 * x1) - u * x2) * inv_n)
        cphi, sphi = rho * inv_d, h * inv_d
        for sa in (sin_al, -sin_al):
            c2 = cphi * cos_al + sphi * sa
            s2 = sphi * cos_al - cphi * sa
            ys += (s2, h - l2 * s2)
            xs += (c2, rho - l2 * c2)
    yx = np.array(ys + xs)
    angles = np.arctan2(yx[:14], yx[14:]).tolist()
    sols: list[float] = []
    ok: list[bool] = []
    for th1, th4, th5, th2, th3, th2b, th3b in (angles[:7], angles[7:]):
        if lower5 > -pi and th5 < lower5:
            th5 = th5 + two_pi
        if lower5 + two_pi <= pi and th5 >= lower5 + two_pi:
            th5 = th5 - two_pi
        alt5 = th5 + two_pi if th5 < lower5 + pi else th5 - two_pi
        t5a, t5b = min(th5, alt5), max(th5, alt5)
        ok14 = reach and lo_t[0] <= th1 <= hi_t[0] and lo_t[3] <= th4 <= hi_t[3]
        ok5a, ok5b = lo_t[4] <= t5a <= hi_t[4], lo_t[4] <= t5b <= hi_t[4]
        for t2, t3 in ((th2, th3), (th2b, th3b)):
            ok123 = ok14 and lo_t[1] <= t2 <= hi_t[1] and lo_t[2] <= t3 <= hi_t[2]
            sols += (th1, t2, t3, th4, t5a, th1, t2, t3, th4, t5b)
            ok += (ok123 and ok5a, ok123 and ok5b)
    residual = o0 * a1 - o1 * a0 + l6 * y2
    # rotation_error(T), in plain floats: not a rigid transform -> no solution is valid
    cx, cy, cz = a1 * x2 - a2 * x1, a2 * x0 - a0 * x2, a0 * x1 - a1 * x0
    b0, b1, b2, b3 = _
    rot_err = max(abs(x0 * x0 + x1 * x1 + x2 * x2 - 1.0), abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0),
                  abs(x0 * a0 + x1 * a1 + x2 * a2), abs(y0 - cx), abs(y1 - cy), abs(y2 - cz),
                  abs(b0), abs(b1), abs(b2), abs(b3 - 1.0))
    if not rot_err <= ROTATION_TOL:
        ok = (False,) * len(ok)
    any_ok = True in ok
    pick = ok.index(True) if any_ok else 0
    theta = sols[5 * pick:5 * pick + 5]
    # singular_states(theta), in plain floats
    tol = 1e-6
    t1, t2, t3, t4 = theta[1], theta[2], theta[3], theta[4]
    c3 = math.cos(t3)
    r = params.L2 * math.cos(t1) + params.L3 * math.cos(t2) + params.LAMBDA5 * c3
    on_axis, roll_vertical = abs(r) < tol, abs(c3) < tol
    double = (t4 + two_pi <= hi[4] + tol and t4 >= lo[4] - tol) or (t4 - two_pi >= lo[4] - tol and t4 <= hi[4] + tol)
    flags = ((SingularState.STRETCHED if abs(math.sin(t2 - t1)) < tol else 0)
             | (SingularState.COLUMN_ROLL_ALIGNED if roll_vertical and on_axis else 0)
             | (SingularState.ROLL_VERTICAL if roll_vertical else 0)
             | (SingularState.FLANGE_ON_AXIS if on_axis else 0)
             | (SingularState.THETA5_DOUBLE if double else 0))
    return IKResult(
        theta=np.array(theta),
        valid=np.bool_(any_ok and abs(residual) <= constraint_tol),
        residual_m=np.float64(residual),
        reachable=np.bool_(reach),
        solutions=np.array(sols).reshape(8, 5),
        solutions_valid=np.array(ok),
        states=np.array(flags, dtype=np.int64),
        limits=limits,
        pose=T,
        tool=tool,
        constraint_tol=constraint_tol,
        rotation_error=np.float64(rot_err),
    )


def _columns(T: np.ndarray):
    return ((T[..., 0, 3], T[..., 1, 3], T[..., 2, 3]),
            (T[..., 0, 0], T[..., 1, 0], T[..., 2, 0]),
            (T[..., 0, 2], T[..., 1, 2], T[..., 2, 2]))


def inverse_kinematics(
    pose,
    tool: Tool = Tool(),
    *,
    limits: params.JointLimits = params.LIMITS,
    constraint_tol: float = CONSTRAINT_TOL_M,
    limit_tol: float = LIMIT_TOL_RAD,
) -> IKResult:
    """Closed-form inverse kinematics (one step, no iteration) of tool poses (..., 4, 4).

    Steps: wrist centre w = O6 − l6·x − (λ5 + λ6)·a; Θ'1 = atan2(wy, wx) (or + π);
    Θ'2, Θ'3 from the planar two-link triangle in the arm plane (both elbows);
    Θ'4 = atan2(−az, a·u1) with u1 = (c1, s1, 0); Θ'5 = atan2(x·y1, −(s4·x·u1 + c4·xz)),
    which is Rz(Θ'5) = Ry(90° + Θ'4)ᵀ·Rz(Θ'1)ᵀ·R read off, wrapped into the Θ'5 window, with
    Θ'5 ± 360° as the alternative. Where the wrist is on the column axis Θ'1 is taken from the
    roll axis (or 0 if that is vertical too).

    ``constraint_tol`` [m] bounds |constraint residual| for ``valid``; ``limit_tol`` [rad]
    widens the joint limits. Returns an :class:`IKResult`. For large batches where only the
    solution in the working space is wanted, :func:`inverse_kinematics_batch` is faster.
    """
    T = np.asarray(pose, dtype=float)
    if T.shape == (4, 4):  # one pose: plain floats, ten times faster than numpy on size-1 arrays
        res = _inverse_kinematics_scalar(T, tool, limits, constraint_tol, limit_tol)
        if res is not None:
            return res
    return _inverse_kinematics_array(T, tool, limits, constraint_tol, limit_tol)


def _inverse_kinematics_array(pose, tool: Tool, limits: params.JointLimits, constraint_tol: float,
                              limit_tol: float) -> IKResult:
    """:func:`inverse_kinematics` with numpy, batched over the leading dimensions."""
    T = _as_array(pose, (4, 4), "pose")
    o, x, a = _columns(T)
    lo = limits.lower_array
    hi = limits.upper_array
    shape = T.shape[:-2]
    sols = np.empty(shape + (8, 5))
    reach_all = np.empty(shape + (8,), dtype=bool)
    wx, wy, wz = _wrist(o, x, a, tool)  # shared by all eight branches
    h = params.L1 - wz
    for i1, flip in enumerate((False, True)):
        c1, s1, rho, rho2 = _azimuth(wx, wy, a, flip)
        th1 = np.arctan2(s1, c1)
        th4, th5 = _wrist_angles(c1, s1, x, a, lo[4])
        alt5 = np.where(th5 < lo[4] + np.pi, th5 + 2 * np.pi, th5 - 2 * np.pi)
        for ie, elbow in enumerate((1, -1)):
            th2, th3, reach = _arm(rho, rho2, h, elbow)
            for i5, t5 in enumerate((np.minimum(th5, alt5), np.maximum(th5, alt5))):
                k = i1 * 4 + ie * 2 + i5
                sols[..., k, 0] = th1
                sols[..., k, 1] = th2
                sols[..., k, 2] = th3
                sols[..., k, 3] = th4
                sols[..., k, 4] = t5
                reach_all[..., k] = reach
    in_lim = np.all((sols >= lo - limit_tol) & (sols <= hi + limit_tol), axis=-1)
    residual = constraint_residual(T, tool)
    rot_err = rotation_error(T)
    sol_valid = in_lim & reach_all & (rot_err <= ROTATION_TOL)[..., None]
    valid = np.any(sol_valid, axis=-1) & (np.abs(residual) <= constraint_tol)
    first_valid = np.argmax(sol_valid, axis=-1)
    pick = np.where(np.any(sol_valid, axis=-1), first_valid, 0)
    theta = np.take_along_axis(sols, pick[..., None, None], axis=-2)[..., 0, :]
    return IKResult(
        theta=theta,
        valid=valid,
        residual_m=residual,
        reachable=np.any(reach_all, axis=-1),
        solutions=sols,
        solutions_valid=sol_valid,
        states=singular_states(theta, limits=limits),
        limits=limits,
        pose=T,
        tool=tool,
        constraint_tol=constraint_tol,
        rotation_error=rot_err,
    )


def inverse_kinematics_batch(
    pose,
    tool: Tool = Tool(),
    *,
    limits: params.JointLimits = params.LIMITS,
    constraint_tol: float = CONSTRAINT_TOL_M,
    limit_tol: float = LIMIT_TOL_RAD,
    chunk: int = 16384,
    threads: int | None = None,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The working-space solution only, for large batches: (Θ' (..., 5) [rad], valid (...)).

    Inside the IRb-6's limits only one branch can be admissible (the other elbow has
    Θ'3 − Θ'2 < 0, the other Θ'1 reaches backwards), so this computes that branch alone, in
    cache-sized chunks on ``threads`` threads (default: the machine's cores; numpy releases
    the GIL). ``valid`` means as in :func:`inverse_kinematics`; where Θ'5 sits on the window's
    edge its ± 360° twin is also admissible and only :func:`inverse_kinematics` lists it.
    ``out``: a C-contiguous float64 array (..., 5) to fill with Θ'. ``chunk`` (>= 1) and
    ``threads`` (>= 1, or None) are checked (KinematicsInputError). A pose that is not a
    rigid transform (:data:`ROTATION_TOL`) is not valid.
    """
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise KinematicsInputError(f"chunk must be an integer >= 1 (poses per chunk), got {chunk!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or threads < 1):
        raise KinematicsInputError(f"threads must be an integer >= 1 or None, got {threads!r}")
    T = _as_array(pose, (4, 4), "pose")
    if T.ndim == 2:  # one pose: plain floats are ten times faster than numpy here
        th, ok = _working_branch_scalar(T, tool, limits, constraint_tol, limit_tol)
        ok = ok and float(rotation_error(T)) <= ROTATION_TOL
        return (np.zeros(5) if th is None else th), np.bool_(ok)
    flat = T.reshape(-1, 4, 4)
    n = flat.shape[0]
    if out is None:
        result = np.empty(T.shape[:-2] + (5,))
    elif out.shape != T.shape[:-2] + (5,) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise KinematicsInputError(f"out must be a C-contiguous float64 array of shape {T.shape[:-2] + (5,)}")
    else:
        result = out
    out = result.reshape(n, 5)
    valid = np.empty(n, dtype=bool)
    mid = 0.5 * (limits.lower_array + limits.upper_array)
    half = 0.5 * (limits.upper_array - limits.lower_array) + limit_tol
    mid[np.abs(mid) < 1e-15] = 0.0
    # Θ'5 is wrapped into its window by _branch: with a 360° window it needs no test.
    tested = range(4) if limits.upper[4] - limits.lower[4] >= 2 * np.pi else range(5)

    def work(start: int, stop: int) -> None:
        blk = flat[start:stop]
        o, x, a = _columns(blk)
        th, reach = _branch(o, x, a, tool, limits.lower[4], False, 1)
        res = o[0] * a[1] - o[1] * a[0] + tool.l6 * blk[:, 2, 1]
        ok = reach & (np.abs(res) <= constraint_tol) & (rotation_error(blk) <= ROTATION_TOL)
        for j in tested:
            ok &= np.abs(th[j] - mid[j] if mid[j] else th[j]) <= half[j]
        dst = out[start:stop]
        for j in range(5):
            dst[:, j] = th[j]
        valid[start:stop] = ok

    _in_chunks(n, chunk, work, threads)
    return result, valid.reshape(T.shape[:-2])


def singular_states(theta, tol: float = 1e-6, *, limits: params.JointLimits = params.LIMITS):
    """:class:`SingularState` flags (...) of link coordinates Θ' (..., 5) [rad].

    ``tol`` is the distance from a state: [rad] for angles, [m] for the flange's distance
    from the column axis.
    """
    t = np.asarray(theta, dtype=float)
    c = np.cos(t)
    r = params.L2 * c[..., 1] + params.L3 * c[..., 2] + params.LAMBDA5 * c[..., 3]
    flags = np.zeros(t.shape[:-1], dtype=np.int64)
    stretched = np.abs(np.sin(t[..., 2] - t[..., 1])) < tol
    roll_vertical = np.abs(c[..., 3]) < tol
    on_axis = np.abs(r) < tol
    lo, hi = limits.lower[4], limits.upper[4]
    double = ((t[..., 4] + 2 * np.pi <= hi + tol) & (t[..., 4] >= lo - tol)) | (
        (t[..., 4] - 2 * np.pi >= lo - tol) & (t[..., 4] <= hi + tol)
    )
    flags |= np.where(stretched, SingularState.STRETCHED, 0)
    flags |= np.where(roll_vertical & on_axis, SingularState.COLUMN_ROLL_ALIGNED, 0)
    flags |= np.where(roll_vertical, SingularState.ROLL_VERTICAL, 0)
    flags |= np.where(on_axis, SingularState.FLANGE_ON_AXIS, 0)
    flags |= np.where(double, SingularState.THETA5_DOUBLE, 0)
    return flags


def jacobian(theta, tool: Tool = Tool()) -> np.ndarray:
    """Geometric Jacobian (..., 6, 5) of the tool frame w.r.t. Θ'1..Θ'5 (absolute angles).

    Rows: linear velocity of the tool point [m/rad], then angular velocity [rad/rad], both in
    base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED). Because the upper arm and the wrist are
    driven through parallelograms, Θ'2 and Θ'3 translate the links beyond them without turning
    them (their angular part is zero); Θ'4 turns the wrist about y1 = (−s1, c1, 0).
    """
    t = _as_array(theta, (5,), "theta")
    c, s = np.cos(t), np.sin(t)
    T = forward_kinematics(t, tool)
    o6 = T[..., :3, 3]
    a = T[..., :3, 2]
    zeros = np.zeros(t.shape[:-1])
    z0 = np.stack([zeros, zeros, zeros + 1.0], axis=-1)
    y1 = np.stack([-s[..., 0], c[..., 0], zeros], axis=-1)
    arm2 = params.L2 * np.stack([c[..., 0] * c[..., 1], s[..., 0] * c[..., 1], -s[..., 1]], axis=-1)
    arm3 = params.L3 * np.stack([c[..., 0] * c[..., 2], s[..., 0] * c[..., 2], -s[..., 2]], axis=-1)
    wrist = np.array([0.0, 0.0, params.L1]) + arm2 + arm3
    j = np.zeros(t.shape[:-1] + (6, 5))
    j[..., :3, 0] = np.cross(z0, o6)
    j[..., 3:, 0] = z0
    j[..., :3, 1] = np.cross(y1, arm2)
    j[..., :3, 2] = np.cross(y1, arm3)
    j[..., :3, 3] = np.cross(y1, o6 - wrist)
    j[..., 3:, 3] = y1
    j[..., :3, 4] = np.cross(a, o6 - wrist)
    j[..., 3:, 4] = a
    return j


def clamp_into_limits(solutions, requested_pose, tool: Tool = Tool(), *,
                      limits: params.JointLimits = params.LIMITS):
    """Clamp every closed-form branch (..., 8, 5) [rad] into the joint limits and keep, for
    each pose, the one whose tool point lies nearest to the requested one (..., 4, 4).

    Returns (link coordinates (..., 5) [rad], their poses (..., 4, 4), which joints were
    clamped (..., 5)). This is how a pose outside the working space is corrected (PLAN2) and how
    the nearest admissible pose of an error message is found.
    """
    sols = np.asarray(solutions, dtype=float)
    clamped = np.clip(sols, limits.lower_array, limits.upper_array)
    fk = forward_kinematics(clamped, tool)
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


def _pose_residual(theta, target, tool: Tool, weight: float) -> np.ndarray:
    """(tool-point difference [m], weight·rotation vector of R·R_targetᵀ [m]) (..., 6)."""
    T = forward_kinematics(theta, tool)
    rot = rotation_vector(T[..., :3, :3] @ np.swapaxes(target[..., :3, :3], -1, -2))
    return np.concatenate([T[..., :3, 3] - target[..., :3, 3], weight * rot], axis=-1), T


_START_AXES = ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.7071, 0.0, 0.7071), (0.7071, 0.0, -0.7071))
"""Roll-axis directions (in the frame turned by the point's azimuth) of the extra starts of
:func:`nearest_admissible`: the same position with the tool up, down, outward, and at 45°."""


def _global_starts(T: np.ndarray, tool: Tool, limits: params.JointLimits) -> np.ndarray:
    """Starts (..., 48, 5) [rad] for the nearest admissible pose: the closed-form branches of
    the requested pose and of the same tool point with five other roll-axis directions (the
    distance comes first, so a far orientation may be the nearest pose)."""
    from .rotations import rot_y

    out = [inverse_kinematics(T, tool, limits=limits).solutions]
    az = np.arctan2(T[..., 1, 3], T[..., 0, 3])
    for ax in _START_AXES[:5]:
        tilt = np.arctan2(ax[0], ax[2])  # turn of z towards x
        R = rot_z(az) @ rot_y(np.full(az.shape, tilt))
        Tk = T.copy()
        Tk[..., :3, :3] = R
        out.append(inverse_kinematics(Tk, tool, limits=limits).solutions)
    return np.concatenate(out, axis=-2)


def _lm_stage(x, tgt, tool: Tool, w: float, lo, hi, iterations: int):
    """Projected Levenberg–Marquardt on |ΔO6|² + w²·|log(R·R_tᵀ)|² from x (n, 5) [rad]."""
    x = x.copy()
    scale = np.array([1.0, 1.0, 1.0, w, w, w])
    r, _ = _pose_residual(x, tgt, tool, w)
    cost = np.sum(r * r, axis=-1)
    mu = np.full(len(x), 1e-3)
    active = np.ones(len(x), dtype=bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xi, ri = x[idx], r[idx]
        J = jacobian(xi, tool)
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
        rn, _ = _pose_residual(xn, tgt[idx], tool, w)
        cn = np.sum(rn * rn, axis=-1)
        better = cn < cost[idx]
        b = idx[better]
        x[b], r[b], cost[b] = xn[better], rn[better], cn[better]
        mu[idx] = np.where(better, mu[idx] * 0.2, mu[idx] * 10.0)
        small = np.max(np.abs(xn - xi), axis=-1) < 1e-13
        active[idx[(better & small) | (mu[idx] > 1e8)]] = False
    return x, cost


def nearest_admissible(pose, tool: Tool = Tool(), starts=None, *,
                       limits: params.JointLimits = params.LIMITS,
                       orientation_weight_m: float = ORIENTATION_WEIGHT_M,
                       iterations: int = NEAREST_ITERATIONS, global_starts: bool | None = True):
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

    Returns (Θ' (..., 5) [rad], poses (..., 4, 4), tool-point distance (...) [m],
    orientation change (...) [rad]).
    """
    T = _as_array(pose, (4, 4), "pose")
    lo, hi = limits.lower_array, limits.upper_array
    if global_starts is None:
        x = np.asarray(starts, dtype=float)
    else:
        own = _global_starts(T, tool, limits) if global_starts else inverse_kinematics(T, tool, limits=limits).solutions
        x = own if starts is None else np.concatenate([np.asarray(starts, dtype=float), own], axis=-2)
    x = np.clip(x, lo, hi)  # (..., k, 5)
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
        x, cost = _lm_stage(x, tgt, tool, w, lo, hi, iterations)
    x = x.reshape(shape + (5,))
    cost = cost.reshape(shape)
    # Ties (within 1e-9 relative, as the Θ'5 twins at the window's edge are): the first start.
    near_best = cost <= np.min(cost, axis=-1, keepdims=True) * (1 + 1e-9) + 1e-18
    best = np.argmax(near_best, axis=-1)
    theta = np.take_along_axis(x, best[..., None, None], axis=-2)[..., 0, :]
    fk = forward_kinematics(theta, tool)
    dist = np.linalg.norm(fk[..., :3, 3] - T[..., :3, 3], axis=-1)
    from .rotations import rotation_angle

    turn = rotation_angle(fk[..., :3, :3], T[..., :3, :3])
    return theta, fk, dist, turn


def nearest_admissible_pose(pose, tool: Tool = Tool(), *, limits: params.JointLimits = params.LIMITS):
    """The admissible pose nearest to one pose (4x4), for error messages: the constraint is
    enforced first (:func:`project_to_constraint`), then :func:`nearest_admissible`.
    Returns the pose and its link coordinates [rad]."""
    T = _as_array(pose, (4, 4), "pose")
    Tp, _, _ = project_to_constraint(T, tool)
    theta, near, _, _ = nearest_admissible(Tp, tool, limits=limits)
    return near, theta
