"""Servo-rate actuator setpoints within the motors' and links' limits (docs/servo.md).

Two things live here:

- :func:`feasibility` (:mod:`irb6_plan.feasibility`): can the motors follow a PLAN2 trajectory
  *at the task's own times*? PLAN2's motion between fulcrums is linear in the actuator
  coordinates, so each span between two fulcrums has one constant motor velocity; the
  acceleration is impulsive at the fulcrums and is reported as the velocity change over the
  mean of the two adjacent spans (the motion starts and ends at rest). Link coordinates are
  taken at the fulcrums the same way.
- :func:`servo`: a setpoint stream at the servo period that the arm can execute on the planned
  path. The path is PLAN2's own, linear in the actuator coordinates between the fulcrums, each
  corner blended C2 (:mod:`irb6_plan.servo.path`); every setpoint's tool point is checked by
  forward kinematics to lie within DP/2 of the ideal path and inside the joint limits (the
  blends are narrowed where it does not: :mod:`irb6_plan.servo.certificate`); a time-optimal
  law under the motor and link speed and acceleration limits, smoothed to their jerk limits,
  times it (:mod:`irb6_plan.servo.timelaw`).

The stream is a :class:`~irb6_plan.setpoints.Setpoints` (its columns:
:data:`irb6_plan.trajectory_columns.SETPOINT_TABLE`; its files: :mod:`irb6_plan.setpoints_io`),
its summary is built and printed by :mod:`irb6_plan.report` (as is the feasibility's,
:func:`irb6_plan.report.format_feasibility`). Angles are radians [rad], speeds
[rad/s], accelerations [rad/s²], times [s] and lengths [m]; the files speak degrees. numpy
alone: neither toppra nor scipy is imported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..actuators import controller_arrays
from ..errors import ServoError
from ..feasibility import Feasibility, feasibility
from ..limit_quantities import period_problem
from ..params import CONTROLLER_LIMITS, MotionLimits
from ..report import build_setpoint_summary
from ..setpoints import Setpoints
from . import timelaw
from .certificate import (
    MAX_REFINEMENTS,
    Certificate,
    Geometry,
    Tube,
    certify_geometry,
    check_between_setpoints,
    check_points,
    geometry,
)
from .timelaw import Schedule

__all__ = ["TIMINGS", "Feasibility", "Setpoints", "feasibility", "servo"]

TIMINGS = ("task", "fastest")


@dataclass(frozen=True, eq=False)
class _Pass:
    """A certified pass of the servo stage: the geometry, the time laws' schedule, the setpoint
    times tk [s from the first MFP] and the path parameter s, ṡ, s̈ there, their peak/limit
    ratios r (n, 20), the tool points [m] and their distances from the ideal path [m]."""

    geom: Geometry
    plan: Schedule
    tk: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    r: np.ndarray
    pos: np.ndarray
    dist: np.ndarray


def _certified_pass(geom: Geometry, tube: Tube, task, lim: MotionLimits, h: float, timing: str,
                    mfp_t: np.ndarray) -> _Pass:
    """Time laws, setpoints and their check, in turn, until every setpoint is within the limits
    (a span that overshoots is slowed) and in the tube (the knots are refined and the laws made
    again where a setpoint is not), at most :data:`MAX_REFINEMENTS` times."""

    plan = None
    for _ in range(MAX_REFINEMENTS):
        if plan is None:
            plan = timelaw.schedule(geom, lim, h, timing, mfp_t, task.source)
            if plan.stop_at:  # a corner at an MFP taken slower than a stop there: stop
                geom = certify_geometry(geom.stopped_at(plan.stop_at), tube, task.tool, task.source)
                plan = None
                continue
        tk, s, sd, sdd = timelaw.sample(plan, geom, h, task.source)
        r = timelaw.ratios(geom, s, sd, sdd, lim)
        q, _, _, th, _, _ = timelaw.motion(geom, s, sd, sdd)
        slowed = timelaw.slow_overshooting_spans(plan, r, tk, h, timing, mfp_t, timelaw.jerk_ratios(q, th, h, lim))
        if slowed is not None:
            plan = slowed
            continue
        pos, dist, _, bad = check_points(geom, tube, task.tool, s)
        if not len(bad):
            return _Pass(geom, plan, tk, s, sd, sdd, r, pos, dist)
        geom = geom.shrink(bad)
        plan = None
    raise ServoError(f"{task.source}: the setpoints could not be certified within DP/2 of the ideal path "
                     f"after {MAX_REFINEMENTS} refinements")


def servo(traj, limits: MotionLimits | None = None, period_s: float | None = None,
          timing: str = "task") -> Setpoints:
    """Setpoints at the servo period along a PLAN2 trajectory, within the motion limits.

    ``limits`` defaults to the task's (``[limits]``, else :data:`~irb6_plan.params.CONTROLLER_LIMITS`),
    ``period_s`` [s] to ``limits.period_s``. ``timing="fastest"``: time-optimal from rest at
    the first MFP to rest at the last. ``timing="task"``: at each MFP's time T the tool is at
    that MFP, at rest; a span between MFPs keeps its task duration where the motors can make it
    and is stretched to its shortest feasible duration (rounded up to the period) where not.
    Raises :class:`~irb6_plan.errors.ServoError` if the geometry cannot be certified.
    """

    task = traj.task
    lim = limits if limits is not None else getattr(task, "limits", CONTROLLER_LIMITS)
    h = lim.period_s if period_s is None else float(period_s)
    why = period_problem(h)
    if why:
        raise ServoError(f"period {period_s!r}: {why}")
    if timing not in TIMINGS:
        raise ServoError(f"timing {timing!r}: use 'task' or 'fastest'")
    start = geometry(traj)
    if timing == "task":  # at rest at every MFP: no blend there
        start = start.stopped_at(start.mfp[1:-1])
    tube = Tube(traj)
    mfp_t = np.array([f.time_s for f in task.fulcrums])
    p = _certified_pass(certify_geometry(start, tube, task.tool, task.source), tube, task, lim, h, timing, mfp_t)
    geom, k = p.geom, p.geom.interval_of(p.s)
    q, v, a, th, lv, la = timelaw.motion(geom, p.s, p.sd, p.sdd)
    check_between_setpoints(geom, tube, task.tool, p.s, q, h, task.source)
    dist = p.dist
    certificate = Certificate(
        max_path_distance_m=float(np.nanmax(dist)) if np.isfinite(dist).any() else float("nan"), DP_m=tube.dp_m,
        setpoints_beside_corrections=int(np.sum(geom.intervals.beside[k])), widened_intervals=int(geom.widened),
        plan_largest_distance_m=float(geom.plan_distance), knots=int(len(geom.s)),
        knots_added=int(len(geom.s) - len(start.s)))
    rest = timelaw.stops(geom, 0, len(geom.s) - 1)  # the interior knots the stream is at rest at
    summary = build_setpoint_summary(
        task, lim, timing=timing, period_s=h, t_s=p.tk, mfp_times_s=timelaw.mfp_arrival(p.plan, geom, mfp_t[0], timing),
        stretches=p.plan.stretches, limiting=p.plan.limiting, ratios=p.r,
        jerk_ratios=timelaw.jerk_ratios(q, th, h, lim), certificate=certificate,
        actuator_rad=q, link_rad=th,
        stopped_at_mfps=tuple(int(i) for i in np.flatnonzero(np.isin(geom.mfp, rest))))
    return Setpoints(task=task, summary=summary, t_s=mfp_t[0] + p.tk, actuator_rad=q, actuator_velocity_rad_s=v,
                     actuator_acceleration_rad_s2=a, link_rad=th, link_velocity_rad_s=lv,
                     link_acceleration_rad_s2=la, position_m=p.pos, path_distance_m=dist,
                     segment=geom.intervals.seg[k].astype(int), path_parameter=p.s,
                     **controller_arrays(task.robot, th, actuator_rad=q))  # the record is built whole
