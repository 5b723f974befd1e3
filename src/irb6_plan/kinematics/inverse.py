"""The one-step closed-form inverse kinematics of the IRb-6, with every alternative solution."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field, fields

import numpy as np

from .. import _native, params
from ..errors import KinematicsInputError
from .arrays import as_array, in_chunks, real_array
from .constraint import CONSTRAINT_TOL_M, ROTATION_TOL, constraint_residual, rotation_error
from .forward import Tool
from .reasons import IKReason, branch_reasons, describe_reasons
from .singular import SingularState, singular_states

__all__ = ["IKResult", "LIMIT_TOL_RAD", "inverse_kinematics", "inverse_kinematics_array", "inverse_kinematics_batch"]

LIMIT_TOL_RAD = 1e-9
"""Default widening of the joint limits [rad] in the validity test (rounding of limit poses)."""


@dataclass(frozen=True, slots=True)
class IKResult:
    """Result of :func:`inverse_kinematics` for poses of shape (...).

    - ``theta`` (..., 5) [rad]: the preferred solution, the first valid one of ``solutions``
      (or, where none is valid, the first geometric one; see ``valid``).
    - ``valid`` (...): a valid solution exists: the pose is a rigid transform (to
      :data:`ROTATION_TOL`, see ``rotation_error``), reachable, inside the limits, constraint
      satisfied to ``constraint_tol``; where it is False, ``reason`` says why.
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
    - ``branch_flags`` (..., 8), ``reasons``, ``reason``: why each branch, and the pose, is not
      valid (:class:`IKReason`; computed when asked, from the fields above).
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
    limit_tol: float = field(default=LIMIT_TOL_RAD, repr=False)

    @property
    def n_valid(self) -> np.ndarray:
        """Number of admissible alternative solutions (...)."""
        return np.sum(self.solutions_valid, axis=-1)

    @property
    def branch_flags(self) -> np.ndarray:
        """:class:`IKReason` flags (..., 8) of ``solutions``: 0 where a branch is valid (inside
        the limits, reachable, the pose rigid and on the constraint)."""
        return branch_reasons(self.solutions, self.reachable, self.residual_m, self.rotation_error, self.limits,
                              self.constraint_tol, self.limit_tol)

    def _words(self, flags: int, idx: tuple, k: int) -> str:
        return describe_reasons(flags, theta=self.solutions[idx + (k,)], limits=self.limits,
                                residual_m=float(np.asarray(self.residual_m)[idx]), constraint_tol=self.constraint_tol)

    @property
    def reasons(self):
        """Why each branch is not valid, in words ("" where it is): a tuple of 8 strings for one
        pose, an array (..., 8) of them for a batch."""
        flags = self.branch_flags
        words = np.empty(flags.shape, dtype=object)
        for idx in np.ndindex(flags.shape[:-1]):
            for k in range(flags.shape[-1]):
                words[idx + (k,)] = self._words(int(flags[idx + (k,)]), idx, k)
        return tuple(words) if flags.ndim == 1 else words

    @property
    def reason(self):
        """Why ``valid`` is False, in words ("" where it is True): the reasons of the branch
        that misses by the fewest conditions. A string for one pose, an array (...) for a batch."""
        flags = self.branch_flags
        count = np.zeros(flags.shape, dtype=np.int64)
        for bit in IKReason:
            count += (flags & int(bit)) != 0
        best = np.argmin(count, axis=-1)
        words = np.empty(flags.shape[:-1], dtype=object)
        for idx in np.ndindex(flags.shape[:-1]):
            ok = bool(np.asarray(self.valid)[idx])
            words[idx] = "" if ok else self._words(int(flags[idx + (int(best[idx]),)]), idx, int(best[idx]))
        return words[()] if flags.ndim == 1 else words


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
        inv = 1.0 / np.where(on_axis, 1.0, rho)  # the other poses as below: a pose's Θ' is its own
        c1 = np.where(on_axis, np.where(use_a, a[0] / safe_ah, 1.0), wx * inv)
        s1 = np.where(on_axis, np.where(use_a, a[1] / safe_ah, 0.0), wy * inv)
        rho = np.where(on_axis, 0.0, rho)
        rho2 = np.where(on_axis, 0.0, rho2)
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


# The optional C module (irb6_plan/_ik1.c): the formulas of _branch, inverse_kinematics_array
# and singular_states for one pose at a time (libm's atan2 for one pose, numpy's for a chunk of
# inverse_kinematics_batch); None where it is not built (or IRB6_PLAN_PURE_PYTHON is set), and
# set aside inside irb6_plan._native.pure_python(). Its results agree with numpy's by
# docs/performance.md's rule. For one pose it returns the finished IKResult, made as the
# dataclass's __init__ makes it (the same fields; configure checks their names).
_ik1 = _native.load("_ik1")
if _ik1 is not None:
    _ik1.configure(ROTATION_TOL, *(int(s) for s in (SingularState.STRETCHED, SingularState.COLUMN_ROLL_ALIGNED,
                                                     SingularState.ROLL_VERTICAL, SingularState.FLANGE_ON_AXIS,
                                                     SingularState.THETA5_DOUBLE)),
                   IKResult, tuple(f.name for f in fields(IKResult)), np.ndarray, np.float64, np.bool_, np.int64)


def _columns(T: np.ndarray):
    return ((T[..., 0, 3], T[..., 1, 3], T[..., 2, 3]),
            (T[..., 0, 0], T[..., 1, 0], T[..., 2, 0]),
            (T[..., 0, 2], T[..., 1, 2], T[..., 2, 2]))


def inverse_kinematics(
    pose,
    tool: Tool,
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

    ``tool``: l6, λ6 [m], required (:data:`~irb6_plan.kinematics.FLANGE` for none).
    ``constraint_tol`` [m] bounds |constraint residual| for ``valid`` (the default
    :data:`CONSTRAINT_TOL_M`, 10 µm, takes a pose typed at 4 decimals); ``limit_tol`` [rad]
    widens the joint limits. ``robot``: the variant (lengths; ``limits`` defaults to its
    working space ``robot.limits``). Where Θ'5's interval is coupled with Θ'4 (the IRp-6) the
    window is [its lower edge at Θ'4, + 360°) and the twin is Θ'5 + 360°, admissible where it is
    still below the upper edge. Returns an :class:`IKResult`. For large batches where only the
    solution in the working space is wanted, :func:`inverse_kinematics_batch` is faster.

    One pose (4, 4) or a batch runs in the optional C module ``_ik1`` where it is built (libm's
    ``atan2`` for one pose, numpy's for a batch; ``irb6_plan._native.pure_python()`` sets it
    aside), else in numpy
    (:func:`inverse_kinematics_array`, the reference): the same discrete outcomes and floats
    within docs/performance.md's bounds ("What is exact and what agrees").
    """
    limits = robot.limits if limits is None else limits
    T = real_array(pose, "pose")
    if _ik1 is not None and _native.in_use("_ik1"):
        if T.shape == (4, 4):  # one pose: numpy's per-call overhead is most of its time
            res = _ik1.solve(T, tool, limits, robot, constraint_tol, limit_tol)
            if res is not None:  # None: an entry is not finite, the numpy path raises its error
                return res
        elif T.ndim > 2:
            return _solve_many(as_array(T, (4, 4), "pose"), tool, limits, constraint_tol, limit_tol, robot)
    return inverse_kinematics_array(T, tool, limits, constraint_tol, limit_tol, robot=robot)


SOLVE_CHUNK = 512
"""Poses of a batch :func:`inverse_kinematics` solves in the C module at a time: its (40, chunk)
float64 atan2 arguments (160 kB) stay in the cache between the three passes (measured: 512
poses a chunk take about half the time a pose of 8,192)."""


def _solve_many(T: np.ndarray, tool: Tool, limits: params.JointLimits, constraint_tol: float, limit_tol: float,
                robot: params.Robot) -> IKResult:
    """:func:`inverse_kinematics` of finite poses T (..., 4, 4) in the C module: per chunk, the
    four branches' atan2 arguments (``_ik1.many_prepare``), numpy's arctan2 of them (its SIMD
    loop, as :func:`inverse_kinematics_batch`), and the record's arrays (``_ik1.many_finish``)."""
    shape = T.shape[:-2]
    n = int(np.prod(shape, dtype=np.int64))
    flat = T.reshape(n, 4, 4)
    sols, ok, theta = np.empty((n, 8, 5)), np.empty((n, 8), dtype=bool), np.empty((n, 5))
    valid, reach, residual = np.empty(n, dtype=bool), np.empty(n, dtype=bool), np.empty(n)
    rot_err, states = np.empty(n), np.empty(n, dtype=np.int64)
    pre = (robot.l1, robot.l2, robot.l3, robot.lambda5 + tool.lambda6, tool.l6, limits.lower[4], limits.roll_coupling)
    fin = (robot.l2, robot.l3, robot.lambda5, limits.lower[4], limits.roll_coupling, tuple(limits.lower),
           tuple(limits.upper), constraint_tol, limit_tol)
    for a in range(0, n, SOLVE_CHUNK):
        r = slice(a, min(a + SOLVE_CHUNK, n))
        m = r.stop - a
        S, reach4 = np.empty((2, 20, m)), np.empty((m, 4), dtype=bool)
        _ik1.many_prepare(flat[r], S, reach4, residual[r], rot_err[r], *pre)
        np.arctan2(S[0], S[1], out=S[0])
        _ik1.many_finish(S[0], reach4, residual[r], rot_err[r], sols[r], ok[r], theta[r], valid[r], reach[r],
                         states[r], *fin)
    return IKResult(theta=theta.reshape(shape + (5,)), valid=valid.reshape(shape), residual_m=residual.reshape(shape),
                    reachable=reach.reshape(shape), solutions=sols.reshape(shape + (8, 5)),
                    solutions_valid=ok.reshape(shape + (8,)), states=states.reshape(shape), limits=limits, pose=T,
                    tool=tool, constraint_tol=constraint_tol, rotation_error=rot_err.reshape(shape), robot=robot,
                    limit_tol=limit_tol)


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
        limit_tol=limit_tol,
    )


def inverse_kinematics_batch(
    pose,
    tool: Tool,
    *,
    limits: params.JointLimits | None = None,
    constraint_tol: float = CONSTRAINT_TOL_M,
    limit_tol: float = LIMIT_TOL_RAD,
    chunk: int = 16384,
    threads: int | None = None,
    out: np.ndarray | None = None,
    robot: params.Robot = params.IRB6,
    reasons: bool = False,
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The working-space solution only, for large batches: (Θ' (..., 5) [rad], valid (...)),
    and with ``reasons=True`` a third array (...) of :class:`IKReason` flags, why the working
    branch is not valid (0 where it is; computed for those poses alone, after the batch).

    Inside the IRb-6's limits only one branch can be admissible (the other elbow has
    Θ'3 − Θ'2 < 0, the other Θ'1 reaches backwards), so this computes that branch alone, in
    cache-sized chunks on ``threads`` threads (default: the machine's cores; numpy and the C
    module release the GIL). ``valid`` means as in :func:`inverse_kinematics`; where Θ'5 sits
    on the window's edge its ± 360° twin is also admissible and only :func:`inverse_kinematics`
    lists it.
    ``out``: a writable C-contiguous float64 array (..., 5) to fill with Θ'. ``chunk`` (>= 1) and
    ``threads`` (>= 1, or None) are checked (KinematicsInputError). A pose that is not a
    rigid transform (:data:`ROTATION_TOL`) is not valid. ``robot`` as in :func:`inverse_kinematics`.
    Where the optional C module ``_ik1`` is built, each chunk runs in it (a loop over the poses
    before and one after numpy's ``arctan2`` of the chunk, the GIL released), else in numpy
    (:func:`_branch`): the same discrete outcomes and floats within docs/performance.md's
    bounds, a pose's results its own whatever the chunk holds. Numpy warns where a pose's
    arithmetic overflows (RuntimeWarning); the C module does not.
    """
    limits = robot.limits if limits is None else limits
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise KinematicsInputError(f"chunk must be an integer >= 1 (poses per chunk), got {chunk!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or threads < 1):
        raise KinematicsInputError(f"threads must be an integer >= 1 or None, got {threads!r}")
    T = as_array(pose, (4, 4), "pose")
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
    valid = np.empty(n, dtype=bool)
    in_chunks(n, chunk, _batch_work(flat, result.reshape(n, 5), valid, tool, limits, constraint_tol, limit_tol, robot),
              threads)
    shaped = valid[0] if T.ndim == 2 else valid.reshape(T.shape[:-2])
    if not reasons:
        return result, shaped
    why = _batch_reasons(flat, valid, tool, limits, constraint_tol, limit_tol, robot)
    return result, shaped, (why[0] if T.ndim == 2 else why.reshape(T.shape[:-2]))


def _batch_reasons(flat: np.ndarray, valid: np.ndarray, tool: Tool, limits: params.JointLimits,
                   constraint_tol: float, limit_tol: float, robot: params.Robot) -> np.ndarray:
    """:class:`IKReason` flags (n,) of the working branch of poses ``flat`` (n, 4, 4), 0 where
    ``valid``: the full IK of the others, its branches with Θ'1 towards the wrist and the working
    elbow (both Θ'5 twins): what neither twin avoids, else what each misses."""
    why = np.zeros(len(flat), dtype=np.int64)
    bad = np.flatnonzero(~valid)
    if bad.size:
        full = inverse_kinematics_array(flat[bad], tool, limits, constraint_tol, limit_tol, robot=robot)
        f0, f1 = full.branch_flags[:, 0], full.branch_flags[:, 1]
        why[bad] = np.where((f0 & f1) != 0, f0 & f1, f0 | f1)
    return why


def _batch_work(flat: np.ndarray, out: np.ndarray, valid: np.ndarray, tool: Tool, limits: params.JointLimits,
                constraint_tol: float, limit_tol: float, robot: params.Robot):
    """``work(start, stop)`` of :func:`inverse_kinematics_batch`: the working branch of poses
    ``flat`` (n, 4, 4) [start, stop) into ``out`` (n, 5) [rad] and ``valid`` (n,), by the C
    module where it is in use, else by numpy (:func:`_branch`)."""
    mid = 0.5 * (limits.lower_array + limits.upper_array)
    half = 0.5 * (limits.upper_array - limits.lower_array) + limit_tol
    mid[np.abs(mid) < 1e-15] = 0.0
    # Θ'5 is wrapped into its window by _branch: with a 360° window it needs no test (coupled
    # or not: the window's lower edge is that of Θ'5's interval at the pose's Θ'4).
    tested = range(4) if limits.upper[4] - limits.lower[4] >= 2 * np.pi else range(5)
    coupling = limits.roll_coupling
    if _ik1 is not None and _native.in_use("_ik1"):  # the C kernel around numpy's arctan2 of the chunk
        prepare, finish = _ik1.batch_prepare, _ik1.batch_finish
        pre = (robot.l1, robot.l2, robot.l3, robot.lambda5 + tool.lambda6, tool.l6, limits.lower[4], coupling,
               constraint_tol)
        fin = (limits.lower[4], coupling, tuple(mid), tuple(half), len(tested))
        scratch = threading.local()  # each thread's (10, chunk) float64, freed with the call

        def c_work(start: int, stop: int) -> None:
            m = stop - start
            buf = getattr(scratch, "buf", None)
            if buf is None or buf.size < 10 * m:
                buf = scratch.buf = np.empty(10 * m)
            S = buf[:10 * m].reshape(10, m)
            prepare(flat[start:stop], S, valid[start:stop], *pre)
            np.arctan2(S[:5], S[5:], out=S[:5])
            finish(S, out[start:stop], valid[start:stop], *fin)

        return c_work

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

    return work
