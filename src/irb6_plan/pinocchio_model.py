"""Pinocchio on the URDF: the independent check of the analytic kinematics.

Loads ``robots/irb6.urdf`` into Pinocchio, adds the task's tool as an operational frame
``tool`` at (l6, 0, λ6) in the flange frame, and offers forward kinematics, the 6x5 frame
Jacobian (LOCAL_WORLD_ALIGNED: linear velocity of the tool point and angular velocity, base
axes), its singular values, a general Jacobian singularity detector that works for any
Pinocchio model, and :meth:`IRb6Pinocchio.verify`.

Pinocchio is imported here only, so ``import irb6_plan`` stays light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import Tool
from .rotations import rotation_angle
from .urdf import FLANGE_FRAME, link_to_urdf, urdf_path

__all__ = ["IRb6Pinocchio", "JacobianReport", "Verification", "jacobian_singularity"]

DEFAULT_SIGMA_TOL = 1e-6
"""Smallest singular value [mixed m, rad] below which a Jacobian is called singular."""


@dataclass(frozen=True)
class JacobianReport:
    """Singular values (..., k) of a frame Jacobian, the smallest, the condition number and
    whether it is singular (smallest singular value below ``sigma_tol``)."""

    singular_values: np.ndarray
    sigma_min: np.ndarray
    condition: np.ndarray
    singular: np.ndarray


def jacobian_singularity(model, data, q, frame_id: int, sigma_tol: float = DEFAULT_SIGMA_TOL):
    """Jacobian-based singularity detection for any Pinocchio model.

    ``q`` (..., nq) configurations; the frame Jacobian of ``frame_id`` in LOCAL_WORLD_ALIGNED
    is computed for each and its singular values reported (:class:`JacobianReport`). A
    configuration is singular where the smallest singular value is below ``sigma_tol``.
    """
    import pinocchio as pin

    qq = np.asarray(q, dtype=float)
    flat = qq.reshape(-1, qq.shape[-1])
    jac = np.empty((flat.shape[0], 6, model.nv))
    for i, qi in enumerate(flat):
        jac[i] = pin.computeFrameJacobian(model, data, qi, frame_id, pin.LOCAL_WORLD_ALIGNED)
    sv = np.linalg.svd(jac, compute_uv=False).reshape(qq.shape[:-1] + (-1,))
    smin = sv[..., -1]
    with np.errstate(divide="ignore"):
        cond = np.where(smin > 0, sv[..., 0] / np.where(smin > 0, smin, 1.0), np.inf)
    return JacobianReport(sv, smin, cond, smin < sigma_tol)


@dataclass(frozen=True)
class Verification:
    """Largest differences between the analytic model and Pinocchio over a batch."""

    max_position_error_m: float
    max_orientation_error_rad: float
    position_error_m: np.ndarray
    orientation_error_rad: np.ndarray


class IRb6Pinocchio:
    """The IRb-6 URDF in Pinocchio, with the task's tool frame ``tool``.

    ``model`` is constant; ``data`` is the workspace. Methods take link natural coordinates
    Θ' [rad] (the API's coordinates) and map them to the URDF's joint angles themselves.
    """

    def __init__(self, tool: Tool = Tool(), urdf: str | None = None) -> None:
        import pinocchio as pin

        self._pin = pin
        self.tool = tool
        self.model = pin.buildModelFromUrdf(str(urdf or urdf_path()))
        flange = self.model.getFrameId(FLANGE_FRAME)
        parent = self.model.frames[flange].parentJoint
        placement = self.model.frames[flange].placement * pin.SE3(np.eye(3), tool.offset)
        self.tool_frame = self.model.addFrame(
            pin.Frame("tool", parent, flange, placement, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()

    def forward_kinematics(self, theta) -> np.ndarray:
        """Tool-frame matrices (..., 4, 4) for link coordinates Θ' (..., 5) [rad]."""
        pin = self._pin
        t = np.asarray(theta, dtype=float)
        q = link_to_urdf(t).reshape(-1, 5)
        out = np.empty((q.shape[0], 4, 4))
        for i, qi in enumerate(q):
            pin.framesForwardKinematics(self.model, self.data, qi)
            out[i] = self.data.oMf[self.tool_frame].homogeneous
        return out.reshape(t.shape[:-1] + (4, 4))

    def frame_jacobian(self, theta) -> np.ndarray:
        """Pinocchio's 6x5 frame Jacobian (..., 6, 5) of ``tool`` w.r.t. the URDF angles q."""
        pin = self._pin
        t = np.asarray(theta, dtype=float)
        q = link_to_urdf(t).reshape(-1, 5)
        out = np.empty((q.shape[0], 6, 5))
        for i, qi in enumerate(q):
            out[i] = pin.computeFrameJacobian(
                self.model, self.data, qi, self.tool_frame, pin.LOCAL_WORLD_ALIGNED
            )
        return out.reshape(t.shape[:-1] + (6, 5))

    def jacobian_link(self, theta) -> np.ndarray:
        """The frame Jacobian w.r.t. the link coordinates Θ' (..., 6, 5): J_q · ∂q/∂Θ'."""
        dq_dtheta = link_to_urdf(np.eye(5)).T  # columns: images of unit Θ' steps
        return self.frame_jacobian(theta) @ dq_dtheta

    def singularity(self, theta, sigma_tol: float = DEFAULT_SIGMA_TOL) -> JacobianReport:
        """:func:`jacobian_singularity` of the tool frame at link coordinates Θ' [rad]."""
        t = np.asarray(theta, dtype=float)
        return jacobian_singularity(self.model, self.data, link_to_urdf(t), self.tool_frame, sigma_tol)

    def verify(self, theta, pose) -> Verification:
        """Compare tool poses (..., 4, 4) with Pinocchio's forward kinematics at Θ' (..., 5).

        Returns the largest tool-point distance [m] and the largest rotation angle between the
        two orientations [rad] (the angle of R_analyticᵀ·R_pinocchio).
        """
        fk = self.forward_kinematics(theta)
        T = np.asarray(pose, dtype=float)
        dp = np.linalg.norm(fk[..., :3, 3] - T[..., :3, 3], axis=-1)
        ang = rotation_angle(T[..., :3, :3], fk[..., :3, :3])
        return Verification(
            float(np.max(dp)) if dp.size else 0.0,
            float(np.max(ang)) if ang.size else 0.0,
            dp,
            ang,
        )
