"""The singular states of the IRb-6 and its geometric Jacobian."""

from __future__ import annotations

import enum

import numpy as np

from .. import params
from .arrays import as_array
from .forward import Tool, forward_kinematics

__all__ = ["SingularState", "jacobian", "singular_states"]


class SingularState(enum.IntFlag):
    """Bit flags of the singular states (docs/model.md), as returned by :func:`singular_states`.

    Rank loss of the 6x5 Jacobian: ``STRETCHED`` (Θ'3 − Θ'2 = 0° or 180°, the elbow
    solutions merge) and ``COLUMN_ROLL_ALIGNED`` (the roll axis on the column axis).
    Degenerate inverse formulas with full rank: ``ROLL_VERTICAL`` (Θ'4 = ±90°: only Φ + Ψ is
    defined), ``FLANGE_ON_AXIS`` (Θ'1 fixed by the roll axis only) and ``THETA5_DOUBLE``
    (Θ'5 on an edge of its window with its twin Θ'5 ± 360° admissible too: the roll can go on
    only by a turn of the roll motor, a choice; on the IRb-6's 360° window that is Θ'5 = −90°
    ≡ 270°; inside the IRp-6's 425° window, where a third of the poses have an admissible twin
    and the roll's continuity picks one, it is not flagged). ``SingularState(4)`` is ROLL_VERTICAL.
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

def singular_states(theta, tol: float = 1e-6, *, limits: params.JointLimits | None = None,
                    robot: params.Robot = params.IRB6):
    """:class:`SingularState` flags (...) of link coordinates Θ' (..., 5) [rad].

    ``tol`` is the distance from a state: [rad] for angles, [m] for the flange's distance
    from the column axis. ``limits`` (default ``robot.limits``) place the Θ'5 interval of
    THETA5_DOUBLE (at the pose's own Θ'4 where it is coupled): Θ'5 within ``tol`` of an edge
    of it, with Θ'5 ± 360° inside it.
    """
    limits = robot.limits if limits is None else limits
    t = np.asarray(theta, dtype=float)
    c = np.cos(t)
    r = robot.l2 * c[..., 1] + robot.l3 * c[..., 2] + robot.lambda5 * c[..., 3]
    flags = np.zeros(t.shape[:-1], dtype=np.int64)
    stretched = np.abs(np.sin(t[..., 2] - t[..., 1])) < tol
    roll_vertical = np.abs(c[..., 3]) < tol
    on_axis = np.abs(r) < tol
    lo, hi = limits.theta5_bounds(t[..., 3])
    t5 = t[..., 4]
    double = (((t5 + 2 * np.pi <= hi + tol) & (np.abs(t5 - lo) <= tol))
              | ((t5 - 2 * np.pi >= lo - tol) & (np.abs(t5 - hi) <= tol)))
    flags |= np.where(stretched, SingularState.STRETCHED, 0)
    flags |= np.where(roll_vertical & on_axis, SingularState.COLUMN_ROLL_ALIGNED, 0)
    flags |= np.where(roll_vertical, SingularState.ROLL_VERTICAL, 0)
    flags |= np.where(on_axis, SingularState.FLANGE_ON_AXIS, 0)
    flags |= np.where(double, SingularState.THETA5_DOUBLE, 0)
    return flags


def jacobian(theta, tool: Tool, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Geometric Jacobian (..., 6, 5) of the tool frame w.r.t. Θ'1..Θ'5 (absolute angles).

    Rows: linear velocity of the tool point [m/rad], then angular velocity [rad/rad], both in
    base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED). Because the upper arm and the wrist are
    driven through parallelograms, Θ'2 and Θ'3 translate the links beyond them without turning
    them (their angular part is zero); Θ'4 turns the wrist about y1 = (−s1, c1, 0).
    """
    t = as_array(theta, (5,), "theta")
    c, s = np.cos(t), np.sin(t)
    T = forward_kinematics(t, tool, robot=robot)
    o6 = T[..., :3, 3]
    a = T[..., :3, 2]
    zeros = np.zeros(t.shape[:-1])
    z0 = np.stack([zeros, zeros, zeros + 1.0], axis=-1)
    y1 = np.stack([-s[..., 0], c[..., 0], zeros], axis=-1)
    arm2 = robot.l2 * np.stack([c[..., 0] * c[..., 1], s[..., 0] * c[..., 1], -s[..., 1]], axis=-1)
    arm3 = robot.l3 * np.stack([c[..., 0] * c[..., 2], s[..., 0] * c[..., 2], -s[..., 2]], axis=-1)
    wrist = np.array([0.0, 0.0, robot.l1]) + arm2 + arm3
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
