"""The one-step closed-form inverse kinematics of the IRb-6, with every alternative solution."""

from __future__ import annotations

import math
import struct
import threading
from dataclasses import dataclass, field

import numpy as np

from .. import _native, params
from ..errors import KinematicsInputError
from .arrays import as_array, in_chunks, real_array
from .constraint import CONSTRAINT_TOL_M, ROTATION_TOL, constraint_residual, rotation_error
from .forward import Tool
from .singular import SingularState, singular_states

__all__ = ["IKResult", "LIMIT_TOL_RAD", "inverse_kinematics", "inverse_kinematics_array", "inverse_kinematics_batch"]

LIMIT_TOL_RAD = 1e-9
"""Default widening of the joint limits [rad] in the validity test (rounding of limit poses)."""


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
      the upper of the value in the window and its ± 360° twin, the same pose). For a 360°
      window (the IRb-6) both are admissible only at its edges; for a coupled Θ'5 interval
      wider than a turn (the IRp-6, 425°: ``limits.theta5_bounds``) both are wherever the
      value lies in the interval's first 65°, about a third of the poses (``n_valid`` counts
      them; ``theta`` is the lower).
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
    limits: params.JointLimits = field(default=params.IRB6.limits, repr=False)
    pose: np.ndarray | None = field(default=None, repr=False)
    tool: Tool = field(default=Tool(), repr=False)
    constraint_tol: float = field(default=CONSTRAINT_TOL_M, repr=False)
    rotation_error: np.ndarray | None = field(default=None, repr=False)
    robot: params.Robot = field(default=params.IRB6, repr=False)

    @property
    def n_valid(self) -> np.ndarray:
        """Number of admissible alternative solutions (...)."""
        return np.sum(self.solutions_valid, axis=-1)


def _wrist(o, x, a, tool: Tool, lambda5: float):
    """Wrist centre w = O6 − l6·x − (λ5 + λ6)·a [m], as three arrays."""
    k = lambda5 + tool.lambda6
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


def _arm(rho, rho2, h, elbow: int, l2: float, l3: float):
    """Θ'2, Θ'3 of the planar two-link triangle l2(c2, s2) + l3(c3, s3) = (ρ, h), and reach."""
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


def _wrist_angles(c1, s1, x, a, lower5: float, coupling: float = 0.0):
    """Θ'4 = atan2(−az, a·u1) and Θ'5 in [lower5, lower5 + 2π); with a ``coupling`` c the
    window's lower edge is lower5 − c·Θ'4 (the IRp-6: JointLimits.roll_coupling)."""
    u = c1 * a[0] + s1 * a[1]
    th4 = np.arctan2(-a[2], u)
    # Normalise (u, −az): it is a unit vector only where the constraint holds exactly.
    inv_n = 1.0 / np.maximum(np.sqrt(u * u + a[2] * a[2]), 1e-300)
    s5 = c1 * x[1] - s1 * x[0]
    c5 = (a[2] * (c1 * x[0] + s1 * x[1]) - u * x[2]) * inv_n
    th5 = np.arctan2(s5, c5)  # in (−π, π]; shift into [lower5, lower5 + 2π)
    if coupling:
        edge = lower5 - coupling * th4
        th5 = np.where(th5 < edge, th5 + 2 * np.pi, th5)
        return th4, np.where(th5 >= edge + 2 * np.pi, th5 - 2 * np.pi, th5)
    if lower5 > -np.pi:
        th5 = np.where(th5 < lower5, th5 + 2 * np.pi, th5)
    if lower5 + 2 * np.pi <= np.pi:
        th5 = np.where(th5 >= lower5 + 2 * np.pi, th5 - 2 * np.pi, th5)
    return th4, th5


def _branch(o, x, a, tool: Tool, lower5: float, flip: bool, elbow: int, robot: params.Robot,
            coupling: float = 0.0):
    """One closed-form branch, algebraically (five atan2, three square roots a pose).

    ``o``, ``x``, ``a``: tool point and the tool frame's x and z axes, tuples of three arrays.
    ``flip``: Θ'1 = azimuth of the wrist + π; ``elbow`` +1 is the IRb-6's working elbow
    (Θ'2 = φ − α), −1 the other. Returns (Θ'1..Θ'5 arrays [rad], reachable mask); Θ'5 lies in
    [lower5 − c·Θ'4, lower5 − c·Θ'4 + 2π) (``coupling`` c, 0 for the IRb-6). ``robot``: its lengths.
    """
    wx, wy, wz = _wrist(o, x, a, tool, robot.lambda5)
    c1, s1, rho, rho2 = _azimuth(wx, wy, a, flip)
    th2, th3, reach = _arm(rho, rho2, robot.l1 - wz, elbow, robot.l2, robot.l3)
    th4, th5 = _wrist_angles(c1, s1, x, a, lower5, coupling)
    return (np.arctan2(s1, c1), th2, th3, th4, th5), reach


def _working_branch_scalar(T: np.ndarray, tool: Tool, limits: params.JointLimits,
                           constraint_tol: float, limit_tol: float, robot: params.Robot = params.IRB6):
    """:func:`_branch` (Θ'1 = azimuth, working elbow) for one pose with ``math`` floats:
    the same formulas without numpy's per-call overhead (tests compare the two)."""
    import math

    ox, oy, oz = float(T[0, 3]), float(T[1, 3]), float(T[2, 3])
    xx, xy, xz = float(T[0, 0]), float(T[1, 0]), float(T[2, 0])
    ax, ay, az = float(T[0, 2]), float(T[1, 2]), float(T[2, 2])
    l1, l2, l3 = robot.l1, robot.l2, robot.l3
    k = robot.lambda5 + tool.lambda6
    wx, wy, wz = ox - tool.l6 * xx - k * ax, oy - tool.l6 * xy - k * ay, oz - tool.l6 * xz - k * az
    rho = math.hypot(wx, wy)
    if rho < 1e-12:
        ah = math.hypot(ax, ay)
        c1, s1 = (ax / ah, ay / ah) if ah > 1e-12 else (1.0, 0.0)
        rho = 0.0
    else:
        c1, s1 = wx / rho, wy / rho
    h = l1 - wz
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
    coupling = limits.roll_coupling
    shift5 = coupling * math.atan2(v, u) if coupling else 0.0  # Θ'5's window moves with Θ'4
    lower5 = limits.lower[4] - shift5
    th5 = (math.atan2(-s1 * xx + c1 * xy, -(s4 * (c1 * xx + s1 * xy) + c4 * xz)) - lower5) % (2 * math.pi) + lower5
    th = np.array([math.atan2(s1, c1), math.atan2(s2, c2), math.atan2(h - l2 * s2, rho - l2 * c2),
                   math.atan2(v, u), th5])
    res = ox * ay - oy * ax + tool.l6 * float(T[2, 1])
    lo4, hi4 = limits.lower[:4], limits.upper[:4]
    ok = reach and abs(res) <= constraint_tol and all(
        lo - limit_tol <= t <= hi + limit_tol for t, lo, hi in zip(th[:4], lo4, hi4, strict=True))
    ok = ok and limits.lower[4] - limit_tol <= th[4] + shift5 <= limits.upper[4] + limit_tol
    return th, bool(ok)


def _plain(x):
    """A numpy float64 scalar as the Python float of its value (the same arithmetic; the C
    paths take plain floats), anything else as given."""
    return float(x) if type(x) is np.float64 else x


def _rotation_error_terms(rows: list) -> tuple:
    """The ten terms of :func:`rotation_error` for one pose's rows (``T.tolist()``) in plain
    floats, in its order: |x|² − 1, |z|² − 1, x·z, y − z × x, the bottom row's difference from
    (0, 0, 0, 1), each in absolute value."""
    (x0, y0, a0, _), (x1, y1, a1, _), (x2, y2, a2, _), (b0, b1, b2, b3) = rows
    cx, cy, cz = a1 * x2 - a2 * x1, a2 * x0 - a0 * x2, a0 * x1 - a1 * x0
    return (abs(x0 * x0 + x1 * x1 + x2 * x2 - 1.0), abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0),
            abs(x0 * a0 + x1 * a1 + x2 * a2), abs(y0 - cx), abs(y1 - cy), abs(y2 - cz),
            abs(b0), abs(b1), abs(b2), abs(b3 - 1.0))


def _rigid_scalar(T: np.ndarray) -> bool:
    """``rotation_error(T) <= ROTATION_TOL`` for one pose (4, 4) in plain floats: a NaN term is
    not within the tolerance, as numpy's maximum propagates it; without numpy's per-call
    overhead (a few µs instead of ~30)."""
    tol = ROTATION_TOL
    return all(e <= tol for e in _rotation_error_terms(T.tolist()))


# The scalar path's names, looked up once (module globals, not attribute chains).
_isfinite, _sqrt, _cos, _sin = math.isfinite, math.sqrt, math.cos, math.sin
_array, _arctan2, _float64, _int64 = np.array, np.arctan2, np.float64, np.int64
_TRUE, _FALSE, _bool = np.True_, np.False_, np.bool_
# floats to an array through struct: a third of np.array's time on a list of Python floats
_frombuffer, _pack28, _pack45 = np.frombuffer, struct.Struct("28d").pack, struct.Struct("45d").pack
_PI, _TWO_PI = math.pi, 2.0 * math.pi
_STRETCHED, _COLUMN_ROLL_ALIGNED, _ROLL_VERTICAL, _FLANGE_ON_AXIS, _THETA5_DOUBLE = (
    int(SingularState.STRETCHED), int(SingularState.COLUMN_ROLL_ALIGNED), int(SingularState.ROLL_VERTICAL),
    int(SingularState.FLANGE_ON_AXIS), int(SingularState.THETA5_DOUBLE))
_ndarray, _F8, _B1 = np.ndarray, np.dtype(np.float64), np.dtype(np.bool_)
_SHAPE5, _SHAPE85, _SHAPE8 = (5,), (8, 5), (8,)
# the optional C module (irb6_plan/_ik1.c): this file's arithmetic around numpy's arctan2,
# the same values to the last bit (tests/test_fast.py); None where it is not built
_ik1 = _native.load("_ik1")
if _ik1 is not None:
    _ik1.configure(ROTATION_TOL, _STRETCHED, _COLUMN_ROLL_ALIGNED, _ROLL_VERTICAL, _FLANGE_ON_AXIS, _THETA5_DOUBLE)


def _ik_result(theta, valid, residual, reach, solutions, solutions_valid, flags: int, rot_err: float,
               limits, T, tool, constraint_tol, robot) -> IKResult:
    """The single-pose :class:`IKResult` (both the C and the Python path's), without the frozen
    dataclass's ``__init__`` (one ``object.__setattr__`` a field: a third of a single pose's
    time). IKResult has no ``__post_init__`` and no slots, so the instance is the same."""
    res = object.__new__(IKResult)
    res.__dict__.update({
        "theta": theta,
        "valid": _TRUE if valid else _FALSE,
        "residual_m": _float64(residual),
        "reachable": _TRUE if reach else _FALSE,
        "solutions": solutions,
        "solutions_valid": solutions_valid,
        "states": _array(flags, dtype=_int64),
        "limits": limits,
        "pose": T,
        "tool": tool,
        "constraint_tol": constraint_tol,
        "rotation_error": _float64(rot_err),
        "robot": robot,
    })
    return res


def _inverse_kinematics_scalar(T: np.ndarray, tool: Tool, limits: params.JointLimits, constraint_tol: float,
                               limit_tol: float, robot: params.Robot = params.IRB6) -> IKResult | None:
    """:func:`inverse_kinematics` of one pose (4, 4) with ``math`` floats: every operation of
    the batched path (:func:`_wrist`, :func:`_azimuth`, :func:`_wrist_angles`, :func:`_arm`,
    :func:`singular_states`) in the same order, without numpy's per-call overhead; the same
    values (tests compare the two on many poses). None if an entry is not finite (the batched
    path then raises its error). The eight branches are written out, the flags are plain
    ints and the result is filled without the dataclass's ``__init__`` (tests compare this
    with the loop it replaced). Where the C module ``_ik1`` is built it does this function's
    arithmetic (everything but numpy's arctan2 and the record), with the same discrete
    outcomes and floats within 1e-12 (docs/performance.md, "What is exact and what agrees");
    inputs it does not mirror exactly run the code below."""
    ik1 = _ik1
    if ik1 is not None:
        state = ik1.prepare(T, tool, limits, robot, constraint_tol, limit_tol)
        if state is None:
            return None
        if state is not NotImplemented:
            yx = _frombuffer(state, _F8, 28)
            buf, valid, residual, reach, flags, rot_err = ik1.finish(_arctan2(yx[:14], yx[14:]), state)
            # three views of one writable buffer: 45 floats, then 8 bools
            return _ik_result(_ndarray(_SHAPE5, _F8, buf, 320), valid, residual, reach, _ndarray(_SHAPE85, _F8, buf),
                              _ndarray(_SHAPE8, _B1, buf, 360), flags, rot_err, limits, T, tool, constraint_tol,
                              robot)
    rows = T.tolist()
    (x0, y0, a0, o0), (x1, y1, a1, o1), (x2, y2, a2, o2), bottom = rows
    if not _isfinite(x0 + y0 + a0 + o0 + x1 + y1 + a1 + o1 + x2 + y2 + a2 + o2 + sum(bottom)):
        return None
    sqrt = _sqrt
    lo0, lo1, lo2, lo3, lo5 = limits.lower
    hi0, hi1, hi2, hi3, hi5 = limits.upper
    coupling = limits.roll_coupling
    l1, l2, l3, lam5 = robot.l1, robot.l2, robot.l3, robot.lambda5
    l6 = tool.l6
    k = lam5 + tool.lambda6
    wx, wy, wz = o0 - k * a0, o1 - k * a1, o2 - k * a2
    if l6 != 0.0:
        wx, wy, wz = wx - l6 * x0, wy - l6 * x1, wz - l6 * x2
    h = l1 - wz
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
    nsin_al = -sin_al
    # Every atan2 argument first, then one np.arctan2 call: the same atan2 as the batched
    # path (numpy's SIMD atan2 and libm's math.atan2 differ in the last bit now and then).
    # Θ'1 = azimuth (c1, s1, ρ), then azimuth + π (−c1, −s1, −ρ); each: Θ'1, Θ'4, Θ'5, then
    # Θ'2, Θ'3 of the working elbow (+ sin α) and of the other (− sin α).
    u = c1 * a0 + s1 * a1
    inv_n = 1.0 / max(sqrt(u * u + a2 * a2), 1e-300)
    cphi, sphi = rho * inv_d, h * inv_d
    c2a, s2a = cphi * cos_al + sphi * sin_al, sphi * cos_al - cphi * sin_al
    c2b, s2b = cphi * cos_al + sphi * nsin_al, sphi * cos_al - cphi * nsin_al
    fc1, fs1, frho = -c1, -s1, -rho
    fu = fc1 * a0 + fs1 * a1
    finv_n = 1.0 / max(sqrt(fu * fu + a2 * a2), 1e-300)
    fcphi = frho * inv_d
    fc2a, fs2a = fcphi * cos_al + sphi * sin_al, sphi * cos_al - fcphi * sin_al
    fc2b, fs2b = fcphi * cos_al + sphi * nsin_al, sphi * cos_al - fcphi * nsin_al
    yx = _frombuffer(_pack28(
        s1, -a2, c1 * x1 - s1 * x0, s2a, h - l2 * s2a, s2b, h - l2 * s2b,
        fs1, -a2, fc1 * x1 - fs1 * x0, fs2a, h - l2 * fs2a, fs2b, h - l2 * fs2b,
        c1, u, (a2 * (c1 * x0 + s1 * x1) - u * x2) * inv_n, c2a, rho - l2 * c2a, c2b, rho - l2 * c2b,
        fc1, fu, (a2 * (fc1 * x0 + fs1 * x1) - fu * x2) * finv_n, fc2a, frho - l2 * fc2a, fc2b, frho - l2 * fc2b,
    ))
    angles = _arctan2(yx[:14], yx[14:]).tolist()
    lo_t0, lo_t1, lo_t2, lo_t3, lo_t5 = (lo0 - limit_tol, lo1 - limit_tol, lo2 - limit_tol, lo3 - limit_tol,
                                         lo5 - limit_tol)
    hi_t0, hi_t1, hi_t2, hi_t3, hi_t5 = (hi0 + limit_tol, hi1 + limit_tol, hi2 + limit_tol, hi3 + limit_tol,
                                         hi5 + limit_tol)
    two_pi = _TWO_PI
    sols: list[float] = []
    ok: list[bool] = []
    lower5 = lo5
    for th1, th4, th5, th2, th3, th2b, th3b in (angles[:7], angles[7:]):
        shift5 = 0.0
        if coupling:  # Θ'5's window moves with Θ'4: its lower edge lo5 − c·Θ'4
            shift5 = coupling * th4
            lower5 = lo5 - shift5
            if th5 < lower5:
                th5 = th5 + two_pi
            elif th5 >= lower5 + two_pi:
                th5 = th5 - two_pi
        elif lower5 > -_PI and th5 < lower5:
            th5 = th5 + two_pi
        elif lower5 + two_pi <= _PI and th5 >= lower5 + two_pi:
            th5 = th5 - two_pi
        alt5 = th5 + two_pi if th5 < lower5 + _PI else th5 - two_pi
        t5a, t5b = (th5, alt5) if th5 <= alt5 else (alt5, th5)
        ok14 = reach and lo_t0 <= th1 <= hi_t0 and lo_t3 <= th4 <= hi_t3
        ok5a, ok5b = lo_t5 <= t5a + shift5 <= hi_t5, lo_t5 <= t5b + shift5 <= hi_t5
        ok1 = ok14 and lo_t1 <= th2 <= hi_t1 and lo_t2 <= th3 <= hi_t2
        ok2 = ok14 and lo_t1 <= th2b <= hi_t1 and lo_t2 <= th3b <= hi_t2
        sols += (th1, th2, th3, th4, t5a, th1, th2, th3, th4, t5b,
                 th1, th2b, th3b, th4, t5a, th1, th2b, th3b, th4, t5b)
        ok += (ok1 and ok5a, ok1 and ok5b, ok2 and ok5a, ok2 and ok5b)
    residual = o0 * a1 - o1 * a0 + l6 * y2
    # rotation_error(T), in plain floats: not a rigid transform -> no solution is valid
    rot_err = max(_rotation_error_terms(rows))
    if not rot_err <= ROTATION_TOL:
        ok = [False] * 8
    any_ok = True in ok
    pick = ok.index(True) if any_ok else 0
    # singular_states(theta), in plain floats (its flags as ints)
    tol = 1e-6
    theta = sols[5 * pick:5 * pick + 5]
    _, t1, t2, t3, t4 = theta
    c3 = _cos(t3)
    r = l2 * _cos(t1) + l3 * _cos(t2) + lam5 * c3
    on_axis, roll_vertical = abs(r) < tol, abs(c3) < tol
    lo4, hi4 = (lo5 - coupling * t3, hi5 - coupling * t3) if coupling else (lo5, hi5)
    double = ((t4 + two_pi <= hi4 + tol and abs(t4 - lo4) <= tol)
              or (t4 - two_pi >= lo4 - tol and abs(t4 - hi4) <= tol))  # at an edge, the twin inside
    flags = ((_STRETCHED if abs(_sin(t2 - t1)) < tol else 0)
             | (_COLUMN_ROLL_ALIGNED if roll_vertical and on_axis else 0)
             | (_ROLL_VERTICAL if roll_vertical else 0)
             | (_FLANGE_ON_AXIS if on_axis else 0)
             | (_THETA5_DOUBLE if double else 0))
    # the solutions and Θ' as two views of one writable buffer (one copy of the floats)
    buf = _frombuffer(bytearray(_pack45(*sols, *theta)))
    return _ik_result(buf[40:], any_ok and abs(residual) <= constraint_tol, residual, reach, buf[:40].reshape(8, 5),
                      _array(ok, dtype=_bool), flags, rot_err, limits, T, tool, constraint_tol, robot)


def _columns(T: np.ndarray):
    return ((T[..., 0, 3], T[..., 1, 3], T[..., 2, 3]),
            (T[..., 0, 0], T[..., 1, 0], T[..., 2, 0]),
            (T[..., 0, 2], T[..., 1, 2], T[..., 2, 2]))


def inverse_kinematics(
    pose,
    tool: Tool = Tool(),
    *,
    limits: params.JointLimits | None = None,
    constraint_tol: float = CONSTRAINT_TOL_M,
    limit_tol: float = LIMIT_TOL_RAD,
    robot: params.Robot = params.IRB6,
) -> IKResult:
    """Closed-form inverse kinematics (one step, no iteration) of tool poses (..., 4, 4).

    Steps: wrist centre w = O6 − l6·x − (λ5 + λ6)·a; Θ'1 = atan2(wy, wx) (or + π);
    Θ'2, Θ'3 from the planar two-link triangle in the arm plane (both elbows);
    Θ'4 = atan2(−az, a·u1) with u1 = (c1, s1, 0); Θ'5 = atan2(x·y1, −(s4·x·u1 + c4·xz)),
    which is Rz(Θ'5) = Ry(90° + Θ'4)ᵀ·Rz(Θ'1)ᵀ·R read off, wrapped into the Θ'5 window, with
    Θ'5 ± 360° as the alternative. Where the wrist is on the column axis Θ'1 is taken from the
    roll axis (or 0 if that is vertical too).

    ``constraint_tol`` [m] bounds |constraint residual| for ``valid``; ``limit_tol`` [rad]
    widens the joint limits. ``robot``: the variant (lengths; ``limits`` defaults to its
    working space ``robot.limits``). Where Θ'5's interval is coupled with Θ'4 (the IRp-6) the
    window is [its lower edge at Θ'4, + 360°) and the twin is Θ'5 + 360°, admissible where it is
    still below the upper edge. Returns an :class:`IKResult`. For large batches where only the
    solution in the working space is wanted, :func:`inverse_kinematics_batch` is faster.
    """
    limits = robot.limits if limits is None else limits
    constraint_tol, limit_tol = _plain(constraint_tol), _plain(limit_tol)
    T = real_array(pose, "pose")
    if T.shape == (4, 4):  # one pose: plain floats, ten times faster than numpy on size-1 arrays
        res = _inverse_kinematics_scalar(T, tool, limits, constraint_tol, limit_tol, robot)
        if res is not None:
            return res
    return inverse_kinematics_array(T, tool, limits, constraint_tol, limit_tol, robot=robot)


def inverse_kinematics_array(pose, tool: Tool, limits: params.JointLimits, constraint_tol: float,
                              limit_tol: float, *, robot: params.Robot = params.IRB6) -> IKResult:
    """:func:`inverse_kinematics` with numpy, batched over the leading dimensions."""
    T = as_array(pose, (4, 4), "pose")
    o, x, a = _columns(T)
    lo = limits.lower_array
    hi = limits.upper_array
    shape = T.shape[:-2]
    sols = np.empty(shape + (8, 5))
    reach_all = np.empty(shape + (8,), dtype=bool)
    wx, wy, wz = _wrist(o, x, a, tool, robot.lambda5)  # shared by all eight branches
    h = robot.l1 - wz
    coupling = limits.roll_coupling
    for i1, flip in enumerate((False, True)):
        c1, s1, rho, rho2 = _azimuth(wx, wy, a, flip)
        th1 = np.arctan2(s1, c1)
        th4, th5 = _wrist_angles(c1, s1, x, a, lo[4], coupling)
        edge = lo[4] - coupling * th4 if coupling else lo[4]
        alt5 = np.where(th5 < edge + np.pi, th5 + 2 * np.pi, th5 - 2 * np.pi)
        for ie, elbow in enumerate((1, -1)):
            th2, th3, reach = _arm(rho, rho2, h, elbow, robot.l2, robot.l3)
            for i5, t5 in enumerate((np.minimum(th5, alt5), np.maximum(th5, alt5))):
                k = i1 * 4 + ie * 2 + i5
                sols[..., k, 0] = th1
                sols[..., k, 1] = th2
                sols[..., k, 2] = th3
                sols[..., k, 3] = th4
                sols[..., k, 4] = t5
                reach_all[..., k] = reach
    if coupling:
        in_lim = limits.contains(sols, tol=limit_tol)
    else:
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
        states=singular_states(theta, limits=limits, robot=robot),
        limits=limits,
        pose=T,
        tool=tool,
        constraint_tol=constraint_tol,
        rotation_error=rot_err,
        robot=robot,
    )


def inverse_kinematics_batch(
    pose,
    tool: Tool = Tool(),
    *,
    limits: params.JointLimits | None = None,
    constraint_tol: float = CONSTRAINT_TOL_M,
    limit_tol: float = LIMIT_TOL_RAD,
    chunk: int = 16384,
    threads: int | None = None,
    out: np.ndarray | None = None,
    robot: params.Robot = params.IRB6,
) -> tuple[np.ndarray, np.ndarray]:
    """The working-space solution only, for large batches: (Θ' (..., 5) [rad], valid (...)).

    Inside the IRb-6's limits only one branch can be admissible (the other elbow has
    Θ'3 − Θ'2 < 0, the other Θ'1 reaches backwards), so this computes that branch alone, in
    cache-sized chunks on ``threads`` threads (default: the machine's cores; numpy releases
    the GIL). ``valid`` means as in :func:`inverse_kinematics`; where Θ'5 sits on the window's
    edge its ± 360° twin is also admissible and only :func:`inverse_kinematics` lists it.
    ``out``: a writable C-contiguous float64 array (..., 5) to fill with Θ'. ``chunk`` (>= 1) and
    ``threads`` (>= 1, or None) are checked (KinematicsInputError). A pose that is not a
    rigid transform (:data:`ROTATION_TOL`) is not valid. ``robot`` as in :func:`inverse_kinematics`.
    Where the optional C module ``_ik1`` is built, a chunk's arithmetic runs in it (two passes
    around numpy's arctan2, the GIL released): the same ``valid``, Θ' within 1e-12 rad, about three
    to four times as fast on large batches; chunks with a wrist centre on the column axis and
    numbers that are not plain floats run the numpy code. Numpy warns where a pose's arithmetic
    overflows (RuntimeWarning); the C passes do not.

    One pose (4, 4) is solved in plain floats (libm's ``atan2``): its Θ' can differ from the
    same pose's in a batch in the last bits (~1e-15 rad), and a chunk that holds a wrist centre
    on the column axis divides by ρ where the others multiply by 1/ρ (again ~1e-15 rad for its
    other poses); ``valid`` is the same.
    """
    limits = robot.limits if limits is None else limits
    constraint_tol, limit_tol = _plain(constraint_tol), _plain(limit_tol)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise KinematicsInputError(f"chunk must be an integer >= 1 (poses per chunk), got {chunk!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or threads < 1):
        raise KinematicsInputError(f"threads must be an integer >= 1 or None, got {threads!r}")
    T = as_array(pose, (4, 4), "pose")
    if T.ndim == 2:  # one pose: plain floats are ten times faster than numpy here
        th, ok = _working_branch_scalar(T, tool, limits, constraint_tol, limit_tol, robot)
        ok = ok and _rigid_scalar(T)
        return (np.zeros(5) if th is None else th), np.bool_(ok)
    flat = T.reshape(-1, 4, 4)
    n = flat.shape[0]
    if out is None:
        result = np.empty(T.shape[:-2] + (5,))
    elif (not isinstance(out, np.ndarray) or out.shape != T.shape[:-2] + (5,) or out.dtype != np.float64
          or not out.flags.c_contiguous or not out.flags.writeable):
        raise KinematicsInputError(f"out must be a C-contiguous float64 array of shape "
                                   f"{T.shape[:-2] + (5,)}, writable")
    else:
        result = out
    out = result.reshape(n, 5)
    valid = np.empty(n, dtype=bool)
    mid = 0.5 * (limits.lower_array + limits.upper_array)
    half = 0.5 * (limits.upper_array - limits.lower_array) + limit_tol
    mid[np.abs(mid) < 1e-15] = 0.0
    # Θ'5 is wrapped into its window by _branch: with a 360° window it needs no test (coupled
    # or not: the window's lower edge is that of Θ'5's interval at the pose's Θ'4).
    tested = range(4) if limits.upper[4] - limits.lower[4] >= 2 * np.pi else range(5)
    coupling = limits.roll_coupling

    def work(start: int, stop: int) -> None:
        blk = flat[start:stop]
        o, x, a = _columns(blk)
        th, reach = _branch(o, x, a, tool, limits.lower[4], False, 1, robot, coupling)
        res = o[0] * a[1] - o[1] * a[0] + tool.l6 * blk[:, 2, 1]
        ok = reach & (np.abs(res) <= constraint_tol) & (rotation_error(blk) <= ROTATION_TOL)
        for j in tested:
            tj = th[j] + coupling * th[3] if (j == 4 and coupling) else th[j]
            ok &= np.abs(tj - mid[j] if mid[j] else tj) <= half[j]
        dst = out[start:stop]
        for j in range(5):
            dst[:, j] = th[j]
        valid[start:stop] = ok

    kernel = _batch_kernel(tool, limits, robot, constraint_tol, mid, half, len(tested))
    if kernel is not None:  # the C module's two passes around numpy's arctan2, the same bits
        prepare, finish, pre, fin = kernel
        scratch = threading.local()  # each thread's (10, chunk) float64, freed with this call
        numpy_work = work

        def work(start: int, stop: int) -> None:  # noqa: F811 (the C path of the same chunk)
            m = stop - start
            buf = getattr(scratch, "buf", None)
            if buf is None or buf.size < 10 * m:
                buf = scratch.buf = np.empty(10 * m)
            S = buf[:10 * m].reshape(10, m)
            ok = valid[start:stop]
            if not prepare(flat[start:stop], S, ok, *pre):  # a wrist on the column axis
                numpy_work(start, stop)
                return
            np.arctan2(S[:5], S[5:], out=S[:5])
            finish(S, out[start:stop], ok, *fin)

    in_chunks(n, chunk, work, threads)
    return result, valid.reshape(T.shape[:-2])


def _batch_kernel(tool: Tool, limits: params.JointLimits, robot: params.Robot, constraint_tol: float,
                  mid: np.ndarray, half: np.ndarray, n_tested: int):
    """The C module's batch passes and their arguments for :func:`inverse_kinematics_batch`
    (``mid``, ``half`` [rad]: its limit test), or None where it is not built or a number is not
    a plain float (numpy's arithmetic with a numpy scalar may differ): numpy runs then."""
    ik1 = _ik1
    if ik1 is None:
        return None
    nums = (robot.l1, robot.l2, robot.l3, robot.lambda5, tool.l6, tool.lambda6, limits.lower[4],
            limits.roll_coupling, constraint_tol)
    if any(type(v) is not float for v in nums) or robot.l2 == 0.0:
        return None
    l2, l3, lower5, coupling = robot.l2, robot.l3, limits.lower[4], limits.roll_coupling
    two_pi = 2 * np.pi  # the Python floats _branch computes with, in its order
    pre = (robot.l1, robot.lambda5 + tool.lambda6, tool.l6, tool.l6 != 0.0, l2 * l2 - l3 * l3, 0.5 / l2, l2,
           constraint_tol)
    fin = (lower5, two_pi, lower5 + two_pi, lower5 > -np.pi, lower5 + two_pi <= np.pi, coupling,
           tuple(float(v) for v in mid), tuple(float(v) for v in half), n_tested)
    return ik1.batch_prepare, ik1.batch_finish, pre, fin
