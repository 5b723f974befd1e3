"""Pinocchio on the URDF: the independent check of the analytic kinematics.

Loads ``robots/irb6.urdf`` (or a variant's, ``robot=``: ``robots/irp6p.urdf``) into
Pinocchio, adds the task's tool as an operational frame
``tool`` at (l6, 0, λ6) in the flange frame, and offers forward kinematics, the 6x5 frame
Jacobian (LOCAL_WORLD_ALIGNED: linear velocity of the tool point and angular velocity, base
axes), its singular values, a general Jacobian singularity detector that works for any
Pinocchio model, and :meth:`IRb6Pinocchio.verify`.

Pinocchio is imported here only, so ``import irb6_plan`` stays light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _native
from .errors import KinematicsInputError
from .kinematics import Tool
from .params import IRB6
from .rotations import euler_zyz_to_matrix, rotation_angle
from .urdf import FLANGE_FRAME, link_to_urdf, urdf_path

_C = _native.load("_check")
"""The optional C module whose two loops the check uses where it is in use (``singular_values``,
``call_rows``; :mod:`irb6_plan._native`: ``pure_python("_check")`` sets it aside)."""

__all__ = ["IRb6Pinocchio", "JacobianReport", "Verification", "jacobian_singularity", "singular_values"]

DEFAULT_SIGMA_TOL = 1e-6
"""Smallest singular value [mixed m, rad] below which a Jacobian is called singular."""
VERIFY_CHUNK = 2048
"""Configurations a chunk in :meth:`IRb6Pinocchio.verify_frames` (about 2.5 MB of temporaries:
Pinocchio's per-call arrays and the Gram matrices; a small chunk keeps a small task's peak low)."""


@dataclass(frozen=True)
class JacobianReport:
    """Singular values (..., k) of a frame Jacobian, the smallest, the condition number and
    whether it is singular (smallest singular value below ``sigma_tol``)."""

    singular_values: np.ndarray
    sigma_min: np.ndarray
    condition: np.ndarray
    singular: np.ndarray


SIGMA_AGREEMENT = 1e-14
"""Largest difference [mixed m, rad] between :func:`singular_values` and LAPACK's SVD."""
_EPS = float(np.finfo(float).eps)
_EIG_K = 1.6
"""Twice the largest measured |√λ_min(JᵀJ) − σ_min|·σ_min / (eps·tr JᵀJ) (0.80, 40,000 IRb-6
Jacobians, a fifth of them within 1e-15 of a singular state)."""
_RAYLEIGH_K = 0.8
"""Twice the largest measured |‖J·v_min‖ − σ_min|·σ_2 / (eps·tr JᵀJ) (0.37, the same sample)."""


SV_C_MAX = _C.SV_MAX if _C is not None else 0
"""The largest matrix side (rows and columns) the C singular values take (the module's ``SV_MAX``);
larger ones go to numpy."""


def singular_values(jac) -> np.ndarray:
    """Singular values (..., p), largest first, of matrices (..., m, k), p = min(m, k); the
    values of ``np.linalg.svd(jac, compute_uv=False)`` to :data:`SIGMA_AGREEMENT` (1e-14) for
    matrices of the IRb-6's Jacobians' size (entries up to a few m or rad).

    Where the C module is in use (``_check.singular_values``; sides up to :data:`SV_C_MAX`), by
    one-sided Jacobi rotations of each matrix's columns until they are orthogonal: orthogonal
    rotations of the matrix itself, so the error is a few eps times the largest value whatever
    the conditioning (measured against LAPACK's SVD: 2.4e-15 on the IRb-6's Jacobians, 1.3e-15
    of the largest value on random and nearly rank-deficient matrices); a matrix it leaves (an
    entry not finite, or beyond 2^±200, or no convergence) goes to the numpy path. That path,
    the reference, is :func:`_gram_singular_values`'s three tiers.
    """
    J = np.asarray(jac, dtype=float)
    m, k = J.shape[-2:]
    A = J.reshape(-1, m, k)
    if k > m:
        A = np.swapaxes(A, -1, -2)
    p = A.shape[-1]
    if A.shape[0] == 0 or p == 0:
        return np.zeros(J.shape[:-2] + (p,))
    if _C is None or not _native.in_use("_check") or A.shape[1] > SV_C_MAX:
        return _gram_singular_values(A).reshape(J.shape[:-2] + (p,))
    sv = np.empty((A.shape[0], p))
    left = _C.singular_values(np.ascontiguousarray(A), sv)
    if left:
        sv[left] = _gram_singular_values(A[left])
    return sv.reshape(J.shape[:-2] + (p,))


GRAM_RANGE = 2.0**200
"""Matrices with an entry beyond this magnitude, or all nonzero entries below its inverse, are
left to the SVD by :func:`_gram_singular_values` (LAPACK scales them): AᵀA would overflow or
lose its digits (entries of 1e154 made ``eigvalsh`` fail to converge)."""


def _gram_singular_values(A: np.ndarray) -> np.ndarray:
    """Singular values (n, p), largest first, of matrices A (n, m, p), m >= p, n >= 1: numpy's
    path of :func:`singular_values`, within :data:`SIGMA_AGREEMENT` of the SVD.

    From the eigenvalues of the p x p Gram matrix G = AᵀA, about 2.5 times faster than the SVD
    for 6x5 Jacobians. Forming G squares the condition: √λ_min has an error of about
    eps·tr(G)/σ_min, which is large next to a singular state. So in three tiers, each used
    only where its error bound is within 1e-14:

    1. σ = √λ(G) (``np.linalg.eigvalsh``), where 1.6·eps·tr(G) ≤ 1e-14·σ_min;
    2. else σ_i = ‖A·v_i‖ with the eigenvectors v_i of G (``np.linalg.eigh``): the Rayleigh
       quotient's error is second order in the eigenvector's, about eps·tr(G)/σ_2, so it stays
       accurate at σ_min → 0 unless σ_2 is small too; used where 0.8·eps·tr(G) ≤ 1e-14·σ_2;
    3. else (two small singular values at once) the SVD itself.

    A matrix out of :data:`GRAM_RANGE` goes to the SVD whole; one with an entry not finite has
    NaN singular values (the SVD would not converge either).
    """
    p = A.shape[-1]
    scale = np.max(np.abs(A), axis=(-2, -1))
    odd = ~(scale <= GRAM_RANGE) | ((scale > 0) & (scale < 1.0 / GRAM_RANGE))  # NaN too
    if odd.any():  # out of the Gram matrix's range: NaN where an entry is not finite, else the SVD
        sv = np.full((A.shape[0], p), np.nan)
        finite = odd & np.isfinite(scale)
        sv[finite] = np.linalg.svd(A[finite], compute_uv=False)
        if not odd.all():
            sv[~odd] = _gram_singular_values(A[~odd])
        return sv
    G = np.swapaxes(A, -1, -2) @ A
    sv = np.sqrt(np.maximum(np.linalg.eigvalsh(G)[:, ::-1], 0.0))
    bound = _EPS * np.trace(G, axis1=-2, axis2=-1)
    loose = np.flatnonzero(_EIG_K * bound > SIGMA_AGREEMENT * sv[:, -1])
    if loose.size:
        Al = A[loose]
        _, V = np.linalg.eigh(G[loose])
        s2 = sv[loose, -2] if p > 1 else np.full(loose.size, np.inf)
        sv[loose] = np.sort(np.linalg.norm(Al @ V, axis=-2), axis=-1)[:, ::-1]
        hard = _RAYLEIGH_K * bound[loose] > SIGMA_AGREEMENT * s2
        if hard.any():
            sv[loose[hard]] = np.linalg.svd(Al[hard], compute_uv=False)
    return sv


def _frame_errors(p, q, ra, rb, dp: np.ndarray, ang: np.ndarray) -> None:
    """The distances [m] of points p and q (n, 3) into dp (n,), and the angles [rad] of the
    rotations taking ra to rb (n, 3, 3) into ang (n,) (:func:`~irb6_plan.rotations.rotation_angle`,
    the reference): in ``_check.frame_errors`` where the C module is in use (the same formulas,
    floats within docs/performance.md's rule), else numpy."""
    if _C is not None and _native.in_use("_check"):
        c = np.ascontiguousarray
        _C.frame_errors(c(p, dtype=float), c(q, dtype=float), c(ra, dtype=float), c(rb, dtype=float), dp, ang)
        return
    dp[...] = np.linalg.norm(np.asarray(p) - q, axis=-1)
    ang[...] = rotation_angle(ra, rb)


def _rows(theta, position):
    """Θ' (..., 5) [rad] as rows (n, 5), the tool points (..., 3) [m] broadcast to them as rows
    (n, 3), and the batch shape (...): what the checks of :class:`IRb6Pinocchio` take."""
    t = np.asarray(theta, dtype=float)
    shape = t.shape[:-1]
    return t.reshape(-1, 5), np.broadcast_to(np.asarray(position, dtype=float), shape + (3,)).reshape(-1, 3), shape


def _report(sv: np.ndarray, sigma_tol: float) -> JacobianReport:
    smin = sv[..., -1]
    with np.errstate(divide="ignore"):
        cond = np.where(smin > 0, sv[..., 0] / np.where(smin > 0, smin, 1.0), np.inf)
    return JacobianReport(sv, smin, cond, smin < sigma_tol)


def jacobian_singularity(model, data, q, frame_id: int, sigma_tol: float = DEFAULT_SIGMA_TOL):
    """Jacobian-based singularity detection for any Pinocchio model.

    ``q`` (..., nq) configurations; the frame Jacobian of ``frame_id`` in LOCAL_WORLD_ALIGNED
    is computed for each and its singular values reported (:class:`JacobianReport`, values
    from :func:`singular_values`). A configuration is singular where the smallest singular
    value is below ``sigma_tol``.
    """
    import pinocchio as pin  # pinocchio: slow to import, only the model checks need it

    qq = np.asarray(q, dtype=float)
    flat = qq.reshape(-1, qq.shape[-1])
    jac = np.empty((flat.shape[0], 6, model.nv))
    cfj, lwa = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
    for i, qi in enumerate(flat):
        jac[i] = cfj(model, data, qi, frame_id, lwa)
    return _report(singular_values(jac).reshape(qq.shape[:-1] + (-1,)), sigma_tol)


@dataclass(frozen=True)
class Verification:
    """Largest differences between the analytic model and Pinocchio over a batch."""

    max_position_error_m: float
    max_orientation_error_rad: float
    position_error_m: np.ndarray
    orientation_error_rad: np.ndarray
    sigma_min: np.ndarray | None = None
    """Smallest singular value of Pinocchio's 6x5 tool Jacobian (...), if asked for."""


class IRb6Pinocchio:
    """An arm's URDF in Pinocchio, with the task's tool frame ``tool``.

    ``robot``: the arm (:data:`~irb6_plan.params.IRB6`, the default, or
    :data:`~irb6_plan.params.IRP6P`); its packaged URDF (``robots/irb6.urdf``,
    ``robots/irp6p.urdf``) is loaded unless ``urdf`` names another file; :attr:`robot` keeps it.
    ``model`` is constant; ``data`` is the workspace. Methods take link natural coordinates
    Θ' [rad] (the API's coordinates) and map them to the URDF's joint angles themselves.
    ``tool`` is required (:data:`~irb6_plan.kinematics.FLANGE` for none), so that a plan made
    with a tool is never verified at the flange by an argument left out.
    """

    def __init__(self, tool: Tool, urdf: str | None = None, *, robot=None) -> None:
        if not isinstance(tool, Tool):  # before pinocchio's import: a slip is named at once
            raise KinematicsInputError(f"IRb6Pinocchio: tool must be a Tool (FLANGE for none), got {tool!r}")
        import pinocchio as pin  # pinocchio: slow to import, only the model checks need it

        self._pin = pin
        self.tool = tool
        self.robot = IRB6 if robot is None else robot
        self.model = pin.buildModelFromUrdf(str(urdf or urdf_path(self.robot)))
        flange = self.model.getFrameId(FLANGE_FRAME)
        parent = self.model.frames[flange].parentJoint
        placement = self.model.frames[flange].placement * pin.SE3(np.eye(3), tool.offset)
        self.tool_frame = self.model.addFrame(
            pin.Frame("tool", parent, flange, placement, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()

    def tool_frames_into(self, q: np.ndarray, p: np.ndarray, R: np.ndarray, J: np.ndarray | None) -> None:
        """Pinocchio's tool pose (and, if ``J`` is given, its frame Jacobian) at URDF angles
        q (n, 5) into p (n, 3), R (n, 3, 3), J (n, 6, 5): one Pinocchio call a configuration
        (computeFrameJacobian runs the forward kinematics of the chain and places the frame)."""
        pin = self._pin
        model, data, fid = self.model, self.data, self.tool_frame
        oMf = data.oMf
        if J is None:
            fk = pin.framesForwardKinematics
            for i, qi in enumerate(q):
                fk(model, data, qi)
                M = oMf[fid]
                R[i] = M.rotation
                p[i] = M.translation
            return
        cfj, lwa = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        for i, qi in enumerate(q):
            J[i] = cfj(model, data, qi, fid, lwa)
            M = oMf[fid]
            R[i] = M.rotation
            p[i] = M.translation

    def tool_frames_bulk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tool_frames_into` with the Jacobian, the per-call costs cut: Pinocchio's tool poses
        (n, 4, 4) and frame Jacobians (n, 6, 5) at URDF angles q (n, 5), the same calls and
        the same values (tested against :meth:`tool_frames_into` to 1e-12); see :meth:`tool_pass`."""
        p, R, J = self.tool_pass(q)
        H = np.zeros((len(p), 4, 4))
        H[:, :3, :3], H[:, :3, 3], H[:, 3, 3] = R, p, 1.0
        return H, J

    def tool_pass(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio's tool points (n, 3) [m], rotations (n, 3, 3) and frame Jacobians (n, 6, 5)
        at URDF angles q (n, 5): one ``computeFrameJacobian`` call a configuration (it runs the
        chain's forward kinematics and places the frame in ``data.oMf``), what is around it cut.

        Where the C module is in use, the loop is ``_check.call_rows``: it calls Pinocchio for
        each row and copies the returned Jacobian and the tool frame's translation and rotation,
        read through the arrays Pinocchio's bindings give as views of ``data.oMf`` (updated in
        place, call after call; checked on the first and last rows of each pass). Else in
        Python: the frame's placement looked up once, its 4x4 ``homogeneous`` read once a call,
        the results collected in lists and stacked in one copy."""
        q = np.ascontiguousarray(q, dtype=float)
        if len(q) and _C is not None and _native.in_use("_check"):
            got = self._c_pass(q)
            if got is not None:
                return got
        return self._python_pass(q)

    def _c_pass(self, q: np.ndarray):
        """:meth:`tool_pass` by ``_check.call_rows``, or None where the placement's arrays turn
        out not to be views of Pinocchio's own (the bindings changed): then the Python loop."""
        pin = self._pin
        model, data, fid = self.model, self.data, self.tool_frame
        placement = data.oMf[fid]
        n = len(q)
        p, R, J = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6, 5))
        x = np.empty(q.shape[1])
        call = (model, data, x, fid, pin.LOCAL_WORLD_ALIGNED)
        _C.call_rows(pin.computeFrameJacobian, call, x, q, J, ((placement.translation, p), (placement.rotation, R)))
        last = placement.homogeneous  # a copy, of the last row's call
        pin.computeFrameJacobian(model, data, q[0], fid, pin.LOCAL_WORLD_ALIGNED)
        first = placement.homogeneous
        if not (np.array_equal(last[:3, :3], R[-1]) and np.array_equal(last[:3, 3], p[-1])
                and np.array_equal(first[:3, :3], R[0]) and np.array_equal(first[:3, 3], p[0])):
            return None
        return p, R, J

    def _python_pass(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`tool_pass` in Python."""
        pin = self._pin
        model, data, fid = self.model, self.data, self.tool_frame
        cfj, lwa = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        placement = data.oMf[fid]
        jac: list = []
        pose: list = []
        add_j, add_h = jac.append, pose.append
        for qi in q:
            add_j(cfj(model, data, qi, fid, lwa))
            add_h(placement.homogeneous)
        if not jac:
            return np.empty((0, 3)), np.empty((0, 3, 3)), np.empty((0, 6, 5))
        H, J = np.concatenate(pose).reshape(-1, 4, 4), np.concatenate(jac).reshape(-1, 6, 5)
        return np.ascontiguousarray(H[:, :3, 3]), np.ascontiguousarray(H[:, :3, :3]), J

    def forward_kinematics(self, theta) -> np.ndarray:
        """Tool-frame matrices (..., 4, 4) for link coordinates Θ' (..., 5) [rad]."""
        t = np.asarray(theta, dtype=float)
        q = link_to_urdf(t).reshape(-1, 5)
        out = np.zeros((q.shape[0], 4, 4))
        p, R = np.empty((q.shape[0], 3)), np.empty((q.shape[0], 3, 3))
        self.tool_frames_into(q, p, R, None)
        out[:, :3, :3] = R
        out[:, :3, 3] = p
        out[:, 3, 3] = 1.0
        return out.reshape(t.shape[:-1] + (4, 4))

    def frame_jacobian(self, theta) -> np.ndarray:
        """Pinocchio's 6x5 frame Jacobian (..., 6, 5) of ``tool`` w.r.t. the URDF angles q."""
        pin = self._pin
        t = np.asarray(theta, dtype=float)
        q = link_to_urdf(t).reshape(-1, 5)
        out = np.empty((q.shape[0], 6, 5))
        cfj, lwa = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        for i, qi in enumerate(q):
            out[i] = cfj(self.model, self.data, qi, self.tool_frame, lwa)
        return out.reshape(t.shape[:-1] + (6, 5))

    def jacobian_link(self, theta) -> np.ndarray:
        """The frame Jacobian w.r.t. the link coordinates Θ' (..., 6, 5): J_q · ∂q/∂Θ'."""
        dq_dtheta = link_to_urdf(np.eye(5)).T  # columns: images of unit Θ' steps
        return self.frame_jacobian(theta) @ dq_dtheta

    def singularity(self, theta, sigma_tol: float = DEFAULT_SIGMA_TOL) -> JacobianReport:
        """:func:`jacobian_singularity` of the tool frame at link coordinates Θ' [rad]."""
        t = np.asarray(theta, dtype=float)
        return _report(singular_values(self.frame_jacobian(t)), sigma_tol)

    def verify(self, theta, pose, *, sigma_min: bool = False, chunk: int = VERIFY_CHUNK) -> Verification:
        """Compare tool poses (..., 4, 4) with Pinocchio's forward kinematics at Θ' (..., 5).

        Returns the largest tool-point distance [m] and the largest rotation angle between the
        two orientations [rad] (the angle of R_analyticᵀ·R_pinocchio); with ``sigma_min``, also
        the smallest singular value of Pinocchio's Jacobian at each (:func:`singular_values`),
        from the same Pinocchio pass. See :meth:`verify_frames`.
        """
        T = np.asarray(pose, dtype=float)
        return self.verify_frames(theta, T[..., :3, 3], T[..., :3, :3], sigma_min=sigma_min, chunk=chunk)

    def verify_frames(self, theta, position, rotation, *, sigma_min: bool = False,
                      chunk: int = VERIFY_CHUNK) -> Verification:
        """:meth:`verify` of tool points (..., 3) [m] and rotations (..., 3, 3) given apart.

        Pinocchio computes every configuration's pose (and Jacobian), one call each, in chunks
        of ``chunk`` configurations (:meth:`tool_pass`), so the temporaries stay a few MB
        whatever the batch size.
        """
        flat, pos, shape = _rows(theta, position)
        rot = np.broadcast_to(np.asarray(rotation, dtype=float), shape + (3, 3)).reshape(-1, 3, 3)
        return self._verify(flat, pos, lambda a, b: rot[a:b], shape, sigma_min, chunk)

    def verify_zyz(self, theta, position, euler, *, sigma_min: bool = False, chunk: int = VERIFY_CHUNK) -> Verification:
        """:meth:`verify_frames` of tool points (..., 3) [m] and ZYZ Euler angles (..., 3) = (Φ, Θ, Ψ)
        [rad] (:func:`~irb6_plan.rotations.euler_zyz_to_matrix`), each chunk's rotations made
        in turn (a few MB whatever the batch size)."""
        flat, pos, shape = _rows(theta, position)
        eul = np.broadcast_to(np.asarray(euler, dtype=float), shape + (3,)).reshape(-1, 3)
        return self._verify(flat, pos, lambda a, b: euler_zyz_to_matrix(eul[a:b]), shape, sigma_min, chunk)

    def _verify(self, flat, pos, rot_at, shape, sigma_min: bool, chunk: int) -> Verification:
        """:meth:`verify_frames` of Θ' (n, 5) [rad], points (n, 3) [m] and ``rot_at(a, b)``, the
        rotations (b − a, 3, 3) of rows a to b, the result shaped ``shape``."""
        n = flat.shape[0]
        dp, ang = np.empty(n), np.empty(n)
        smin = np.empty(n) if sigma_min else None
        step = max(1, min(int(chunk), n))
        if not sigma_min:
            p, R = np.empty((step, 3)), np.empty((step, 3, 3))
        for a in range(0, n, step):
            b = min(a + step, n)
            if not sigma_min:
                self.tool_frames_into(link_to_urdf(flat[a:b]), p[:b - a], R[:b - a], None)
                pm, Rm = p[:b - a], R[:b - a]
            else:  # the pose and the Jacobian from one Pinocchio call a configuration
                pm, Rm, Jm = self.tool_pass(link_to_urdf(flat[a:b]))
                smin[a:b] = singular_values(Jm)[:, -1]
            _frame_errors(pm, pos[a:b], rot_at(a, b), Rm, dp[a:b], ang[a:b])
        return Verification(
            float(np.max(dp)) if dp.size else 0.0,
            float(np.max(ang)) if ang.size else 0.0,
            dp.reshape(shape),
            ang.reshape(shape),
            None if smin is None else smin.reshape(shape),
        )
