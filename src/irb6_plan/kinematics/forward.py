"""Forward kinematics of the IRb-6: Θ'1..Θ'5 [rad] to tool poses (..., 4, 4) [m], and the tool."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .. import params
from ..errors import KinematicsInputError
from ..rotations import cos_sin
from .arrays import as_array, in_chunks

__all__ = ["ANGLE_SLIP_TURNS", "FLANGE", "TOOL_LENGTH_MAX_M", "Tool", "tool_length_slip", "angle_bounds",
           "check_link_angles",
           "controller_frame", "controller_tool", "flange_position_and_rotation", "forward_kinematics",
           "from_controller_frame"]

TOOL_LENGTH_MAX_M = max(r.l1 + r.l2 + r.l3 + r.lambda5 for r in params.ROBOTS.values())
"""Largest |l6|, |λ6| [m] a :class:`Tool` takes: the whole arm stretched out (l1 + l2 + l3 + λ5,
1.92 m); a longer tool could not be held, and is almost surely a length in millimetres."""


def tool_length_slip(v: float, written: str, *, mm_only: bool = False) -> str | None:
    """Why a tool length ``v`` [m] is a unit slip: longer than the whole arm
    (:data:`TOOL_LENGTH_MAX_M`), with, where ``v`` would be a tool in millimetres, the length in
    metres as ``written`` spells it (``"write {}"``, ``"Tool.l6 = {}"``); None for a length that
    fits, and with ``mm_only`` also for one too long to be millimetres (the caller's own bounds
    then name it). The one rule of the API's :class:`Tool`, a task file's ``[tool]`` and ``--tool``."""
    in_mm = TOOL_LENGTH_MAX_M < abs(v) <= 1000 * TOOL_LENGTH_MAX_M
    if abs(v) <= TOOL_LENGTH_MAX_M or (mm_only and not in_mm):
        return None
    hint = f" (if you meant {v:g} mm, {written.format(f'{v / 1000:g}')})" if in_mm else ""
    return f"is longer than the whole arm ({TOOL_LENGTH_MAX_M:.2f} m): the tool is in metres{hint}"


@dataclass(frozen=True)
class Tool:
    """The task's tool: ``l6`` along the flange's x5 axis and ``lambda6`` along the roll axis
    beyond the flange [m]. The tool point is O6 = p5 + R5·(l6, 0, λ6). A numpy scalar is
    kept as the Python float of its value."""

    l6: float = 0.0
    lambda6: float = 0.0

    def __post_init__(self) -> None:
        for name in ("l6", "lambda6"):
            v = getattr(self, name)
            if isinstance(v, (np.floating, np.integer)):  # a numpy scalar: its value as a float
                v = float(v)
                object.__setattr__(self, name, v)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise KinematicsInputError(f"Tool.{name} must be a finite number [m], got {v!r}")
            slip = tool_length_slip(v, f"Tool.{name} = {{}}")
            if slip:
                raise KinematicsInputError(f"Tool.{name} = {v!r} m {slip}")

    @property
    def offset(self) -> np.ndarray:
        """The tool point in the flange frame, (l6, 0, λ6) [m]."""
        return np.array([self.l6, 0.0, self.lambda6])


FLANGE = Tool(0.0, 0.0)
"""No tool: the tool point is the flange's centre O5. The kinematics functions take a tool
without a default, so that a pose planned with a tool is never read as the flange's by an
argument left out; pass ``FLANGE`` where the flange is meant."""


ANGLE_SLIP_TURNS = 2
"""How many turns outside its joint's limits a link angle may lie before it is taken for
degrees (:func:`angle_bounds`): Θ'5's ±360° twins and windows moved by a turn stay inside,
while a pose typed in degrees (tens of degrees a joint) lies far beyond."""


@functools.lru_cache(maxsize=8)
def angle_bounds(limits: params.JointLimits) -> tuple[np.ndarray, np.ndarray]:
    """The link angles (lower (5,), upper (5,)) [rad] beyond which a value is no joint angle of
    the arm: its limits widened by :data:`ANGLE_SLIP_TURNS` turns (Θ'5 from the whole coupled
    interval of the IRp-6). Outside them a value is almost surely in degrees."""
    wide = ANGLE_SLIP_TURNS * 2 * np.pi
    lo, hi = limits.lower_array - wide, limits.upper_array + wide
    c = limits.roll_coupling
    if c:
        t4 = np.array([limits.lower[3], limits.upper[3]])
        lo[4] = limits.lower[4] - np.max(c * t4) - wide
        hi[4] = limits.upper[4] - np.min(c * t4) + wide
    lo.setflags(write=False)  # cached: shared by every call
    hi.setflags(write=False)
    return lo, hi


def check_link_angles(t: np.ndarray, robot: params.Robot, name: str = "theta") -> None:
    """Raise :class:`KinematicsInputError` where Θ' (n, 5) [rad] lies outside
    :func:`angle_bounds`: the API takes radians, and such a value is almost surely degrees."""
    lo, hi = angle_bounds(robot.limits)
    bad = (t < lo) | (t > hi)
    if bad.any():
        row, j = np.argwhere(bad)[0]
        lo_deg, hi_deg = np.rad2deg(robot.limits.lower[j]), np.rad2deg(robot.limits.upper[j])
        raise KinematicsInputError(
            f"{name}: Θ'{j + 1} = {t[row, j]:.6g} rad is no angle of the joint (more than "
            f"{ANGLE_SLIP_TURNS * 360} deg outside its limits [{lo_deg:.0f}, {hi_deg:.0f}] deg): the API "
            f"takes radians; for angles in degrees pass np.radians(...)")


def flange_position_and_rotation(theta: np.ndarray, *, robot: params.Robot = params.IRB6
                                 ) -> tuple[np.ndarray, np.ndarray]:
    """Flange origin p5 (..., 3) [m] and rotation R5 (..., 3, 3) for Θ' (..., 5) [rad]
    (:func:`forward_kinematics` with :data:`FLANGE`)."""
    T = forward_kinematics(theta, FLANGE, robot=robot)
    return T[..., :3, 3], T[..., :3, :3]


def _turn_z(pose, angle: float) -> np.ndarray:
    T = np.array(pose, dtype=float)
    if angle == 0.0:
        return T
    c, s = np.cos(angle), np.sin(angle)
    x, y = T[..., :3, 0].copy(), T[..., :3, 1].copy()
    T[..., :3, 0] = c * x + s * y
    T[..., :3, 1] = -s * x + c * y
    return T


def controller_frame(pose, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """The tool pose (..., 4, 4) [m] in the robot's controller convention, T·Rz(end_frame_rz):
    for the IRp-6 (``robot=IRP6P``, MRROC++) the x and y axes reversed, the roll axis and the
    origin the same; for the IRb-6 (the default, whose frame is R5) the pose itself. This
    package's poses (tasks, forward kinematics) use R5 for every variant."""
    return _turn_z(pose, robot.end_frame_rz_rad)


def from_controller_frame(pose, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """The inverse of :func:`controller_frame`: a controller's tool pose (..., 4, 4) in R5."""
    return _turn_z(pose, -robot.end_frame_rz_rad)


def controller_tool(tx_m: float, tz_m: float, *, robot: params.Robot = params.IRB6) -> Tool:
    """The :class:`Tool` of a controller's tool translation (tx, 0, tz) [m] in its end frame:
    for the IRp-6 (``robot=IRP6P``, MRROC++, R5·Rz(180°)) ``Tool(l6 = −tx, lambda6 = tz)``; for
    the IRb-6 (the default, R5) ``Tool(l6 = tx, lambda6 = tz)``."""
    c = float(np.cos(robot.end_frame_rz_rad))
    if abs(abs(c) - 1.0) > 1e-12:
        raise KinematicsInputError("controller_tool: the end frame must be turned by 0 or 180 deg about the roll axis")
    return Tool(l6=round(c) * float(tx_m) + 0.0, lambda6=float(tz_m) + 0.0)  # + 0.0: no -0.0 of tx = 0


def _fk_into(t: np.ndarray, tool: Tool, out: np.ndarray, robot: params.Robot) -> None:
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
    l1, l2, l3, lam5 = robot.l1, robot.l2, robot.l3, robot.lambda5
    r = l2 * c2 + l3 * c3 + lam5 * c4
    l6, lam6 = tool.l6, tool.lambda6
    out[:, 0, 3] = c1 * r + l6 * r00 + lam6 * r02
    out[:, 1, 3] = s1 * r + l6 * r10 + lam6 * r12
    out[:, 2, 3] = (l1 - l2 * s2 - l3 * s3 - lam5 * s4
                    + l6 * r20 + lam6 * r22)
    out[:, 3, :3] = 0.0
    out[:, 3, 3] = 1.0

def forward_kinematics(theta, tool: Tool, *, out: np.ndarray | None = None,
                       robot: params.Robot = params.IRB6) -> np.ndarray:
    """Homogeneous matrices (..., 4, 4) of the tool frame in the base frame {0}.

    ``theta``: link natural coordinates Θ'1..Θ'5 (..., 5) [rad] (a value more than two turns
    outside its joint's limits is refused as degrees, :func:`check_link_angles`); ``tool``:
    l6, λ6 [m], required (:data:`FLANGE` for none);
    ``robot``: the variant (:data:`irb6_plan.IRB6`, :data:`irb6_plan.IRP6P`), whose lengths
    are used; the frame is R5 for every variant (:func:`controller_frame` gives the
    controller's).
    Large batches run in chunks on all cores. ``out``: an array of shape (..., 4, 4) to fill
    (saves the allocation, and its page faults, on repeated large batches).
    """
    t = as_array(theta, (5,), "theta")
    flat = t.reshape(-1, 5)
    if out is None:
        result = np.empty(t.shape[:-1] + (4, 4))
    elif out.shape != t.shape[:-1] + (4, 4) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise KinematicsInputError(f"out must be a C-contiguous float64 array of shape {t.shape[:-1] + (4, 4)}")
    else:
        result = out
    out = result.reshape(-1, 4, 4)  # a view: contiguous

    if not isinstance(tool, Tool):
        raise KinematicsInputError(f"tool must be a Tool (FLANGE for none), got {tool!r}")

    def work(a: int, b: int) -> None:
        check_link_angles(flat[a:b], robot)  # in the chunk: its floats are in cache
        _fk_into(flat[a:b], tool, out[a:b], robot)

    in_chunks(flat.shape[0], 16384, work)
    return result
