"""Continuity before nearness: a working-space correction continued from the neighbouring
fulcrum's pose (docs/plan2.md, "Continuity before nearness").

Where the nearest admissible pose flips the tool over between two neighbouring fulcrums (Θ'4 or
Θ'5 jumping) a continuous correction may still exist a little farther from the path: the local
minimum reached from the neighbour's link coordinates. :func:`continued_pose` finds it by a
local search from those coordinates alone (the nearest pose's cost, at its own weight from the
first step), inside the joint limits, with the roll measured as
an angle (Θ'5 free during the search, then turned by whole turns into its window: a roll that
reaches the window's edge is a window crossing, which the window policy decides).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..kinematics import ORIENTATION_WEIGHT_M, Tool, forward_kinematics, jacobian
from ..params import Robot
from ..rotations import rotation_angle, rotation_vector, wrap_angle

__all__ = ["CONTINUATION_FACTOR", "continuation_bound", "continued_pose", "same_pose"]

CONTINUATION_FACTOR = 2.0
"""A correction continued from the neighbour is taken where the nearest pose would jump, if it
moves the tool point at most this many times as far as the nearest poses of the same fulcrums
do (or at most DP/2, or at most ``generation.max_correction``) [count]. Twice: the flips met
gain a few per cent of the distance (0.3 mm of 5.8 mm), while a continuation through the
column axis or behind the column moves the tool ever farther."""
SAME_POSE_RAD = 1e-6
"""Link coordinates closer than this [rad] (Θ'5 modulo a turn) are one pose: a continuation
that reaches the nearest pose has rejoined it."""


def continuation_bound(nearest_m: float, dp_m: float, max_correction_m: float | None) -> float:
    """The largest distance [m] a continued correction may move the tool point, where the
    nearest poses of the same fulcrums move it ``nearest_m`` [m] at most: the largest of
    ``CONTINUATION_FACTOR``·``nearest_m``, the tube radius DP/2 and ``max_correction``."""
    return max(CONTINUATION_FACTOR * nearest_m, 0.5 * dp_m, max_correction_m or 0.0)


def _free_roll(robot: Robot):
    """The robot's joint limits with Θ'5 unbounded where its window is a plain interval at least
    a turn wide (any roll then has a representative inside); the coupled IRp-6's search frees
    it itself (:func:`~irb6_plan.kinematics.nearest_admissible`)."""
    lim = robot.limits
    if lim.roll_coupling or lim.upper[4] - lim.lower[4] < 2 * math.pi:
        return lim
    big = 8 * math.pi  # a search from inside the window turns the roll by less than a turn
    return replace(lim, lower=(*lim.lower[:4], lim.lower[4] - big), upper=(*lim.upper[:4], lim.upper[4] + big))


def continued_pose(pose: np.ndarray, start: np.ndarray, tool: Tool, robot: Robot):
    """The admissible pose reached from the link coordinates ``start`` (k, 5) [rad] for each
    requested pose (k, 4, 4): the nearest pose's search (:func:`nearest_admissible`) from that
    start alone, Θ'5 measured as an angle and turned into its window afterwards.

    Returns (Θ' (k, 5) [rad], poses (k, 4, 4), tool-point distance (k,) [m], orientation
    change (k,) [rad])."""
    theta = robot.limits.turn5_inside(_local_search(pose, np.asarray(start, dtype=float), tool, robot))
    # the same roll, inside the window
    fk = forward_kinematics(theta, tool, robot=robot)
    return (theta, fk, np.linalg.norm(fk[:, :3, 3] - pose[:, :3, 3], axis=-1),
            rotation_angle(fk[:, :3, :3], pose[:, :3, :3]))


LOCAL_ITERATIONS = 60
"""Largest number of damped Gauss–Newton steps of a continuation's local search [count]."""


def _residual(theta, pose, tool: Tool, robot: Robot, w: float) -> np.ndarray:
    """(tool-point difference [m], w·rotation vector of R·R_poseᵀ [m]) (k, 6)."""
    fk = forward_kinematics(theta, tool, robot=robot)
    rot = rotation_vector(fk[:, :3, :3] @ np.swapaxes(pose[:, :3, :3], -1, -2))
    return np.concatenate([fk[:, :3, 3] - pose[:, :3, 3], w * rot], axis=-1)


def _local_search(pose, x, tool: Tool, robot: Robot, w: float = ORIENTATION_WEIGHT_M):
    """Damped Gauss–Newton (Levenberg–Marquardt) on |ΔO6|² + w²·|log(R·R_poseᵀ)|² from ``x``
    (k, 5) [rad] at the nearest pose's own weight from the first step (no well-conditioned
    stage first: that would pull the roll towards the requested orientation, across a flip),
    inside Θ'1..Θ'4's limits and Θ'5 free. Returns the link coordinates (k, 5) [rad]."""
    lim = _free_roll(robot)
    lo, hi = lim.lower_array, lim.upper_array
    x = np.clip(x, lo, hi)
    r = _residual(x, pose, tool, robot, w)
    cost, mu = np.sum(r * r, axis=-1), np.full(len(x), 1e-3)
    for _ in range(LOCAL_ITERATIONS):
        J = jacobian(x, tool, robot=robot)
        J[:, 3:, :] *= w
        g = np.einsum("nki,nk->ni", J, r)
        held = ((x <= lo + 1e-12) & (g > 0)) | ((x >= hi - 1e-12) & (g < 0))
        Jf = J * ~held[:, None, :]
        H = np.einsum("nki,nkj->nij", Jf, Jf)
        H = H + (mu[:, None] * (np.einsum("nii->ni", H) + 1e-12) + held)[:, :, None] * np.eye(5)
        xn = np.clip(x - np.linalg.solve(H, (g * ~held)[:, :, None])[:, :, 0], lo, hi)
        rn = _residual(xn, pose, tool, robot, w)
        cn = np.sum(rn * rn, axis=-1)
        better = cn < cost
        done = (mu > 1e8) | (np.max(np.abs(xn - x), axis=-1) < 1e-13)
        x, r, cost = np.where(better[:, None], xn, x), np.where(better[:, None], rn, r), np.where(better, cn, cost)
        mu = np.where(better, mu * 0.2, mu * 10.0)
        if np.all(done):
            break
    return x


def same_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether link coordinates (..., 5) [rad] are one pose (within ``SAME_POSE_RAD``, Θ'5
    modulo a turn)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[..., 4] = wrap_angle(d[..., 4])
    return np.max(np.abs(d), axis=-1) < SAME_POSE_RAD
