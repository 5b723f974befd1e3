"""Formulas (2) and (3): additional internal fulcrums (AIFPs) in the actuator space.

Each range of actuator coordinates between neighbouring fulcrums is divided into N + 1 equal
parts. Rough generation starts from formula (2),

    N = E(2·XX / |k4 (1 − k5)·DFW|),   XX = max_i |Θa_i,k − Θa_i,p|   [deg],

accurate generation from formula (3) with each term in its own units,

    N = E(max(XX / (½·|k4 (1 − k5)·DFW|),  XL / (DP / (2 R2)))),
    XL = max_i |Θ'_i,k − Θ'_i,p|   [rad],
    R2 = √((l2 cos 40°)² + (l2 sin 40° + l3)²) + √((λ5 + λ6)² + l6²).

The paper writes N = E(XX / XY), XY = min(½|k4 (1 − k5) DFW|, DP/(2R2)), comparing actuator
degrees with DP/(2R2), which is an angle of a link in radians: a link turning by DP/(2R2)
moves the tool point by at most DP/2. Here actuator angles are compared with actuator angles
(the DFW term, the same as formula (2)) and link angles with link angles (the DP term), so the
structure stays (min of XY = max of the two ratios) and accurate generation never divides an
interval less than rough generation does (docs/plan2.md). Then N is raised by 2 until every AIFP lies in the cylinder of
diameter DP around the chord between the two fulcrums (a sphere of diameter DP around the
fulcrum when they differ in orientation only). AIFP time is linear in the actuator coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import params
from ..actuators import from_actuators
from ..errors import FulcrumBoundError
from ..kinematics import Tool, forward_kinematics
from ..paths import distance_to_chord

__all__ = [
    "AIFPBatch",
    "ORIENTATION_RATIO",
    "initial_divisions_accurate",
    "initial_divisions_rough",
    "orientation_ratio",
    "r2_m",
    "subdivide",
]

def orientation_ratio(robot: params.Robot = params.IRB6) -> float:
    """|k4 (1 − k5)|: the smallest ratio of actuator to orientation angle (formula (2)); 52 for
    the IRb-6, 51.2 for the IRp-6."""
    return abs(robot.k4 * (1.0 - robot.k5))


ORIENTATION_RATIO: float = orientation_ratio(params.IRB6)
"""|k4 (1 − k5)| = 52 of the IRb-6 (:func:`orientation_ratio`)."""

LINEAR_ROUNDS = 16
"""Rounds of the paper's "N += 2" before the search speeds up (same result where the tube test
is monotonic in N; see subdivide)."""


def r2_m(tool: Tool, *, robot: params.Robot = params.IRB6) -> float:
    """R2 of formula (3) [m]: the longest effective turning radius of the task (Figure 4)."""
    a = math.radians(robot.r2_lower_arm_angle_deg)
    arm = math.hypot(robot.l2 * math.cos(a), robot.l2 * math.sin(a) + robot.l3)
    return arm + math.hypot(robot.lambda5 + tool.lambda6, tool.l6)


def _floor(x: np.ndarray) -> np.ndarray:
    # E(·): the integer part. A relative 1e-12 guard keeps exact quotients (523.0) from
    # rounding down to 522 through floating point. Quotients past N_CAP (a tiny DFW: inf)
    # are N_CAP, so that the fulcrum bound, not int64 wrap-around, decides.
    q = np.asarray(x) * (1 + 1e-12) + 1e-12
    return np.floor(np.minimum(np.nan_to_num(q, nan=N_CAP), N_CAP)).astype(np.int64)


N_CAP = float(2**52)
"""The largest N formulas (2) and (3) return: far beyond any fulcrum bound, exact in float and int64."""


def initial_divisions_rough(xx_deg, dfw_deg: float, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Formula (2): N = E(2 XX / |k4 (1 − k5) DFW|); XX and DFW in degrees."""
    return _floor(2.0 * np.asarray(xx_deg, dtype=float) / (orientation_ratio(robot) * dfw_deg))


def initial_divisions_accurate(xx_deg, link_steps_rad, dfw_deg: float, dp_m: float, tool: Tool, *,
                               robot: params.Robot = params.IRB6) -> np.ndarray:
    """Formula (3) in consistent units: N = E(max(XX / (½|k4 (1 − k5)| DFW), XL / (DP / (2 R2)))),
    XX [deg] the largest actuator change of each interval (M,), ``link_steps_rad`` (M, 5) the
    link changes [rad] whose largest is XL; DFW [deg], DP [m]."""
    orientation = np.asarray(xx_deg, dtype=float) / (0.5 * orientation_ratio(robot) * dfw_deg)
    xl = np.max(np.abs(np.asarray(link_steps_rad, dtype=float)), axis=-1)
    position = xl / (dp_m / (2.0 * r2_m(tool, robot=robot)))
    return _floor(np.maximum(orientation, position))


@dataclass(frozen=True)
class AIFPBatch:
    """AIFPs of M intervals, flattened in interval order.

    ``divisions`` (M,): the final N of each interval; ``initial`` (M,): formula (2)/(3)'s N;
    ``interval`` (K,): which interval each AIFP belongs to; ``fraction`` (K,): k/(N+1);
    ``actuators`` and ``link`` (K, 5) [rad]; ``pose`` (K, 4, 4); ``tube_distance_m`` (K,).
    """

    divisions: np.ndarray
    initial: np.ndarray
    interval: np.ndarray
    fraction: np.ndarray
    actuators: np.ndarray
    link: np.ndarray
    pose: np.ndarray
    tube_distance_m: np.ndarray


EVALUATE_CHUNK = 32768
"""AIFPs evaluated at a time: the temporaries of interpolation, forward kinematics and the
chord distance stay a few MB however many AIFPs a run makes."""


def _evaluate(act_p, act_k, pos_p, pos_k, n, tool, keep: bool = True, robot: params.Robot = params.IRB6):
    """AIFPs of intervals with divisions n (M,), flattened; returns arrays and per-interval max d.

    Computed in chunks of :data:`EVALUATE_CHUNK` AIFPs (elementwise, so the values do not
    depend on the chunk). With ``keep`` False only the per-interval maximum is returned (the
    other entries None): a search round then holds no (K, 4, 4) poses."""
    m = len(n)
    interval = np.repeat(np.arange(m), n)
    starts = np.cumsum(n) - n
    k = np.arange(interval.size) - np.repeat(starts, n) + 1
    frac = k / (n[interval] + 1.0)
    total = interval.size
    step = max(1, min(EVALUATE_CHUNK, total))
    if keep:
        act, link, pose, d = np.empty((total, 5)), np.empty((total, 5)), np.empty((total, 4, 4)), np.empty(total)
    else:
        pose_buf, d = np.empty((step, 4, 4)), np.empty(total)
    for a in range(0, total, step):
        b = min(a + step, total)
        iv, fr = interval[a:b], frac[a:b]
        act_c = act_p[iv] + fr[:, None] * (act_k[iv] - act_p[iv])
        link_c = from_actuators(act_c, robot=robot)
        pose_c = pose[a:b] if keep else pose_buf[: b - a]
        forward_kinematics(link_c, tool, out=pose_c, robot=robot)
        d[a:b] = distance_to_chord(pose_c[:, :3, 3], pos_p[iv], pos_k[iv])
        if keep:
            act[a:b], link[a:b] = act_c, link_c
    worst = np.zeros(m)
    np.maximum.at(worst, interval, d)
    if not keep:
        return interval, frac, None, None, None, d, worst
    return interval, frac, act, link, pose, d, worst


PROBE_SAMPLES = 15
"""Interior points at which the motion linear in actuator coordinates is probed per interval."""


def probe_tube(act_p, act_k, pos_p, pos_k, dp_m: float, tool: Tool, *,
               robot: params.Robot = params.IRB6) -> np.ndarray:
    """Which intervals (M,) leave the tube: the motion linear in actuator coordinates between
    two fulcrums, sampled at PROBE_SAMPLES interior points, strays more than DP/2 from their
    chord. No number of AIFPs on that motion can then lie in the tube (they lie on it)."""
    n = np.full(len(act_p), PROBE_SAMPLES, dtype=np.int64)
    *_, worst = _evaluate(act_p, act_k, pos_p, pos_k, n, tool, keep=False, robot=robot)
    return worst > dp_m / 2.0 * (1 + 1e-12)


def subdivide(act_p, act_k, pos_p, pos_k, n0, dp_m: float, tool: Tool, budget: int,
              where: str = "", *, robot: params.Robot = params.IRB6) -> AIFPBatch:
    """Divide each actuator range (M intervals: (M, 5) [rad] ends, chord ends (M, 3) [m]) into
    N + 1 parts, N from ``n0`` (M,) raised by 2 until every AIFP lies within DP/2 of the chord.

    The paper raises N by 2 and tests again; that is done for LINEAR_ROUNDS rounds, then the
    step doubles until the test passes and a bisection over the even steps finds the smallest
    passing N0 + 2m. ``budget`` bounds the total number of AIFPs: FulcrumBoundError beyond it
    (its message starts with ``where``, the task file). Every interval is tested, next to a
    corrected fulcrum too (its chord joins the corrected points).
    """
    radius = dp_m / 2.0
    n0 = np.asarray(n0, dtype=np.int64)
    n = n0.copy()
    lo = np.full(n.shape, -1, dtype=np.int64)  # largest m known to fail (-1: none)
    hi = np.full(n.shape, -1, dtype=np.int64)  # smallest m known to pass (-1: unknown)
    step = np.ones(n.shape, dtype=np.int64)
    rounds = 0
    # Intervals with N = 0 have no AIFP to test (the paper tests the AIFPs it makes).
    hi[n == 0] = 0
    todo = np.flatnonzero(hi < 0)
    while todo.size:
        if int(np.sum(n)) > budget:
            raise FulcrumBoundError(
                f"{where}{': ' if where else ''}the AIFPs would exceed generation.max_fulcrums "
                f"({budget} left for AIFPs; the division "
                f"needs at least {int(np.sum(n))}): raise generation.max_fulcrums or DP, DFW"
            )
        *_, worst = _evaluate(act_p[todo], act_k[todo], pos_p[todo], pos_k[todo], n[todo], tool, keep=False,
                              robot=robot)
        m_now = (n[todo] - n0[todo]) // 2
        passed = worst <= radius * (1 + 1e-12)
        hi[todo[passed]] = m_now[passed]
        lo[todo[~passed]] = m_now[~passed]
        rounds += 1
        done = (hi[todo] >= 0) & (hi[todo] - lo[todo] <= 1)
        n[todo[done]] = n0[todo[done]] + 2 * hi[todo[done]]
        up = todo[~done & (hi[todo] < 0)]  # still searching upward
        if rounds > LINEAR_ROUNDS:
            step[up] *= 2
        n[up] = n0[up] + 2 * (lo[up] + step[up])
        bis = todo[~done & (hi[todo] >= 0)]  # bisection between a failing and a passing m
        n[bis] = n0[bis] + 2 * ((lo[bis] + hi[bis]) // 2)
        todo = todo[~done]
    interval, frac, act, link, pose, d, _ = _evaluate(act_p, act_k, pos_p, pos_k, n, tool, robot=robot)
    return AIFPBatch(n, n0, interval, frac, act, link, pose, d)
