"""The servo stage's geometry and its certificate (docs/servo.md).

The path is PLAN2's own: linear in the actuator coordinates Θa [rad of motor] between the
fulcrums, over their chord length, the path parameter s in [0, 1], each corner blended C2
(:class:`Geometry`, :mod:`irb6_plan.servo.path`). Every tool point of the path is checked by
forward kinematics to lie in the tube around the ideal path (DP/2 [m]; beside a working-space
correction, around the chord of the corrected fulcrums) and inside the joint (and motor
position) limits; the blends are narrowed where it does not (:meth:`Geometry.shrink`,
:func:`certify_geometry`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import params
from ..actuators import from_actuators, motors_from_actuators
from ..errors import ServoError
from ..kinematics import forward_kinematics
from ..paths import SegmentPath
from .path import BlendedPath, clip_blends, distinct, widest_blends

__all__ = ["BLEND_FLOOR", "COLLINEAR_RAD", "DENSE", "MAX_REFINEMENTS", "Certificate", "Geometry", "Intervals", "Tube",
           "certify_geometry", "check_between_setpoints", "check_points", "geometry"]

DENSE = 8
"""Certification samples per knot interval (the knots included), and per blend."""
MAX_REFINEMENTS = 40
"""How many times the blends may be narrowed (here and in the servo stage's loop)."""
SHRINK = 1.5
BLEND_FLOOR = 1e-5
"""A blend narrowed below this half-width [of s] is removed: the path keeps the plan's own corner
there and the time law stops at it (velocity zero, so no curvature is needed; a blend that
narrow would make the path's third derivative ~ 1/d^2 and the motion crawl through it anyway)."""
COLLINEAR_RAD = 1e-6
"""A fulcrum whose two chords turn by less than this [rad, in actuator coordinates] lies on
its neighbours' chord: PLAN2's AIFPs do to ~1e-8 rad, its AFPs turn by degrees."""
"""A blend found outside the tube is narrowed by this factor (its deviation from the chords with it)."""


@dataclass(frozen=True, eq=False)
class Intervals:
    """Per knot interval (m − 1 rows): its segment, whether it lies beside a working-space
    correction (the tube is then the fulcrums' chord ``a`` -> ``b`` [m], (m − 1, 3)), and the
    admissible distance from the ideal path ``tol`` [m] (None before :func:`certify_geometry`)."""

    seg: np.ndarray
    beside: np.ndarray
    a: np.ndarray
    b: np.ndarray
    tol: np.ndarray | None = None

    def split(self, rows: np.ndarray, parts: int) -> Intervals:
        """Each interval of ``rows`` cut into ``parts``: its row repeated, every array alike."""
        pos = np.repeat(rows + 1, parts - 1)

        def cut(x):
            return None if x is None else np.insert(x, pos, x[rows].repeat(parts - 1, axis=0), axis=0)

        return Intervals(**{f.name: cut(getattr(self, f.name)) for f in dataclasses.fields(self)})


@dataclass(frozen=True, eq=False)
class Geometry:
    """Knots of the actuator-space path: their chord-length parameter ``s`` (m,) in [0, 1],
    their coordinates ``q`` (m, 5) [rad of motor], the :class:`Intervals` between them, the knot
    of each MFP, the robot (its transmissions map the path to link coordinates), and what the
    certificate found: the intervals whose bound is widened to 1.1 x the plan's own distance
    and that largest distance [m] (NaN before :func:`certify_geometry`); ``blend`` (m,) the
    corners' half-widths [of s] (None: the widest the chords allow)."""

    s: np.ndarray
    q: np.ndarray
    intervals: Intervals
    mfp: np.ndarray
    robot: params.Robot = params.IRB6
    widened: int = 0
    plan_distance: float = float("nan")
    blend: np.ndarray | None = None

    @cached_property
    def path(self) -> BlendedPath:
        """Θa(s) and its derivatives: the chords through the knots, each corner blended (through
        the MFPs, cutting the other corners)."""
        return BlendedPath(self.s, self.q, self.blends, self.through)

    @property
    def through(self) -> np.ndarray:
        """(m,) the knots the path passes (the MFPs); it cuts the other corners."""
        out = np.zeros(len(self.s), dtype=bool)
        out[self.mfp] = True
        return out

    @cached_property
    def memo(self) -> dict:
        """Evaluations of the path kept by the servo stage's time law (this geometry's alone)."""
        return {}

    @property
    def blends(self) -> np.ndarray:
        """(m,) the corners' half-widths [of s]."""
        through = self.through
        return widest_blends(self.s, through) if self.blend is None else clip_blends(self.s, self.blend, through)

    def shrink(self, intervals: np.ndarray) -> Geometry:
        """The geometry with the blends at both ends of each interval of ``intervals`` narrowed
        :data:`SHRINK` times (the path moves towards the chords, the plan's own motion), and removed
        below :data:`BLEND_FLOOR`."""
        blend = self.blends.copy()
        k = np.asarray(intervals, dtype=int)
        blend[k] /= SHRINK
        blend[np.minimum(k + 1, len(blend) - 1)] /= SHRINK
        blend[blend < BLEND_FLOOR] = 0.0  # a corner stopped at (BLEND_FLOOR)
        return dataclasses.replace(self, blend=blend)

    def stopped_at(self, knots) -> Geometry:
        """The geometry with no blend at the knots ``knots`` (MFPs the motion stops at: at rest the
        path may turn on the spot, and their neighbours' cuts may reach them)."""
        blend = self.blends.copy()
        blend[np.asarray(knots, dtype=int)] = 0.0
        return dataclasses.replace(self, blend=blend)

    @property
    def tol(self) -> np.ndarray:
        """(m − 1,) the admissible distance from the ideal path [m] of each interval."""
        return self.intervals.tol

    def samples(self, per: int = DENSE) -> np.ndarray:
        """Path parameters (sorted): ``per`` per knot interval (the knots included) and ``per``
        across each blend, so that a narrow blend is measured too."""
        f = np.arange(per) / per
        s = np.append((self.s[:-1, None] + f * np.diff(self.s)[:, None]).ravel(), self.s[-1])
        d = self.blends
        j = np.flatnonzero(d > 0)
        across = (self.s[j, None] + d[j, None] * (2 * np.arange(1, per) / per - 1)).ravel()
        return distinct(s, across)

    def interval_of(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)

    def refine(self, intervals: np.ndarray, parts: int = 4) -> Geometry:
        """The geometry with each interval of ``intervals`` and its neighbours cut into ``parts``
        along its chord (the plan's own motion, linear in the actuator coordinates)."""
        bad = np.zeros(len(self.s) - 1, dtype=bool)
        for d in (-1, 0, 1):
            k = np.clip(intervals + d, 0, len(bad) - 1)
            bad[k] = True
        rows = np.flatnonzero(bad)
        f = np.arange(1, parts) / parts
        s_new = (self.s[rows, None] + f * (self.s[rows + 1] - self.s[rows])[:, None]).ravel()
        q_new = (self.q[rows, None, :] + f[:, None] * (self.q[rows + 1] - self.q[rows])[:, None, :]).reshape(-1, 5)
        pos = np.repeat(rows + 1, parts - 1)
        blend = None if self.blend is None else np.insert(self.blend, pos, np.inf)
        return dataclasses.replace(
            self, s=np.insert(self.s, pos, s_new), q=np.insert(self.q, pos, q_new, axis=0), blend=blend,
            intervals=self.intervals.split(rows, parts),
            mfp=self.mfp + (parts - 1) * np.searchsorted(rows, self.mfp, side="left"))


@dataclass(frozen=True)
class Certificate:
    """What the certificate of a setpoint stream found, as :class:`~irb6_plan.summary.SetpointSummary`
    names it: the largest distance from the ideal path [m] against DP [m], the setpoints beside
    a correction, the widened intervals and the plan's own largest distance [m], the knots."""

    max_path_distance_m: float
    DP_m: float
    setpoints_beside_corrections: int
    widened_intervals: int
    plan_largest_distance_m: float
    knots: int
    knots_added: int


def _collinear(q: np.ndarray, keep: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Of the fulcrums ``keep`` (bool), those not ``fixed`` whose two chords (to the kept
    neighbours, in actuator coordinates) turn by less than :data:`COLLINEAR_RAD`."""
    idx = np.flatnonzero(keep)
    d = np.diff(q[idx], axis=0)
    d /= np.linalg.norm(d, axis=1)[:, None]
    turn = np.arccos(np.clip(np.sum(d[:-1] * d[1:], axis=1), -1.0, 1.0))
    out = np.zeros(len(q), dtype=bool)
    out[idx[1:-1]] = (turn < COLLINEAR_RAD) & ~fixed[idx[1:-1]]
    return out


def geometry(traj) -> Geometry:
    """The path's knots at the trajectory's fulcrums: a repeated pose dropped, and a fulcrum
    on the chord of its neighbours (an AIFP of PLAN2, collinear in the actuator coordinates
    to ~1e-8 rad: :func:`_collinear`) dropped, so that a corner's blend may be as wide as its
    whole chords; every MFP and every corrected fulcrum stays a knot."""
    q = np.asarray(traj.actuator_rad, dtype=float)
    is_mfp = np.asarray(traj.kind) == "MFP"
    corrected = np.asarray(traj.corrected, dtype=bool)
    chord = np.linalg.norm(np.diff(q, axis=0), axis=1)
    keep = np.concatenate([[True], chord > 1e-12])  # a repeated pose adds nothing to the path
    if not chord.sum() > 0:
        raise ServoError(f"{traj.task.source}: the trajectory does not move the motors; nothing to servo")
    if keep.sum() > 2:
        keep &= ~_collinear(q, keep, is_mfp | corrected)
    knot_of = np.cumsum(keep) - 1  # each fulcrum's knot (at or before it)
    seg_f = np.cumsum(is_mfp) - 1  # fulcrum k..k+1 lies in segment seg_f[k]
    kq = q[keep]
    ks = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(kq, axis=0), axis=1))])
    starts = np.flatnonzero(keep)[:-1]  # first fulcrum of each knot interval
    ends = np.flatnonzero(keep)[1:]
    seg = np.minimum(seg_f[ends - 1], len(traj.task.segments) - 1)
    beside = corrected[ends] | corrected[ends - 1] | corrected[starts]
    pos = np.asarray(traj.position_m, dtype=float)
    return Geometry(s=ks / ks[-1], q=kq, intervals=Intervals(seg=seg, beside=beside, a=pos[starts], b=pos[ends]),
                    mfp=knot_of[np.flatnonzero(is_mfp)], robot=getattr(traj.task, "robot", params.IRB6))


class Tube:
    """Distance of tool points from each segment's ideal path [m] (an upper bound)."""

    def __init__(self, traj) -> None:
        task = traj.task
        mfp_rows = np.flatnonzero(np.asarray(traj.kind) == "MFP")
        self.dp_m = task.generation.dp_m
        paths = []
        for i, seg in enumerate(task.segments):
            p0, p1 = traj.position_m[mfp_rows[i]], traj.position_m[mfp_rows[i + 1]]
            path = SegmentPath(seg.shape, p0, p1)
            if seg.shape == "line" or path.length_m == 0:
                paths.append((p0, p1, 0.0))
            else:
                # A polyline whose pieces stay within DP/100 of the path; that bound is added.
                n = path.pieces_for_sagitta(self.dp_m / 100, 16, 4096)
                n = min(n, 4096)
                poly = path.point(path.s_at_length_fraction(np.linspace(0.0, 1.0, n + 1)))
                paths.append((poly[:-1], poly[1:], path.max_sagitta(n)))
        self.paths = tuple(paths)

    def distance(self, points: np.ndarray, seg: np.ndarray) -> np.ndarray:
        out = np.empty(len(points))
        for i, (a, b, sag) in enumerate(self.paths):
            sel = np.flatnonzero(seg == i)
            if not len(sel):
                continue
            pts = points[sel]
            if np.ndim(a) == 1:
                out[sel] = _distance_to_piece(pts, a, b)
                continue
            best = np.full(len(pts), np.inf)
            for c in range(0, len(pts), 512):
                chunk = pts[c:c + 512]
                best[c:c + 512] = _distance_to_piece(chunk[:, None, :], a[None], b[None]).min(axis=1)
            out[sel] = best + sag
        return out


def _distance_to_piece(points, a, b) -> np.ndarray:
    """Distance [m] from points to the closed segment from a to b (a point where a = b)."""
    d = b - a
    dd = np.sum(d * d, axis=-1)
    t = np.clip(np.sum((points - a) * d, axis=-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[..., None] * d), axis=-1)


def _tube_distance(geom: Geometry, tube: Tube, pos: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Distance [m] of tool points in intervals k from the ideal path; beside a working-space
    correction (PLAN2 moved those fulcrums off the path, to the nearest admissible pose), from
    the chord of the interval's corrected fulcrums, the tube PLAN2 keeps there."""
    iv = geom.intervals
    dist = tube.distance(pos, iv.seg[k])
    near = iv.beside[k]
    if near.any():
        dist[near] = _distance_to_piece(pos[near], iv.a[k[near]], iv.b[k[near]])
    return dist


def check_points(geom: Geometry, tube: Tube, tool, s: np.ndarray):
    """Tool points (n, 3) [m], tube distances (n,) [m], link coordinates (n, 5) [rad] and the
    failing intervals at the path parameters s (n,)."""
    k = geom.interval_of(s)
    q = geom.path(s)
    th = from_actuators(q, robot=geom.robot)
    pos = forward_kinematics(th, tool, robot=geom.robot)[..., :3, 3]
    dist = _tube_distance(geom, tube, pos, k)
    bad = (dist > geom.tol[k]) | ~geom.robot.limits.contains(th)
    motors = geom.robot.motor_limits
    if motors is not None:  # the positions a controller reads, against its limits themselves (no tolerance)
        bad |= ~motors.contains(motors_from_actuators(q, robot=geom.robot), tol=0.0)
    return pos, dist, th, distinct(k[bad])


def check_between_setpoints(geom: Geometry, tube: Tube, tool, s, q, period_s: float, source: str) -> None:
    """A controller moves between two setpoints; the motion linear in the actuator coordinates
    between neighbours must stay in the tube too (a long ``period_s`` would cut corners)."""
    if len(s) < 2:
        return
    f = np.arange(1, DENSE) / DENSE
    mid = (q[:-1, None, :] + f[:, None] * (q[1:] - q[:-1])[:, None, :]).reshape(-1, 5)
    pos = forward_kinematics(from_actuators(mid, robot=geom.robot), tool, robot=geom.robot)[..., :3, 3]
    k = geom.interval_of((s[:-1, None] + f * (s[1:] - s[:-1])[:, None]).ravel())
    dist = _tube_distance(geom, tube, pos, k)
    over = dist > geom.tol[k] * (1 + 1e-9)
    if over.any():
        i = int(np.argmax(dist - geom.tol[k]))
        j = i // len(f)
        raise ServoError(
            f"{source}: with a servo period of {period_s:g} s the motion between setpoints {j + 1} and {j + 2} "
            f"(linear in the actuator coordinates) strays {dist[i]:.3g} m from the path, more than the tube's "
            f"{geom.tol[k[i]]:.3g} m: use a shorter --period")


def _with_bounds(geom: Geometry, tube: Tube, tool) -> Geometry:
    """The geometry with each interval's bound: DP/2, or where the plan's own motion (linear in
    the actuator coordinates) strays further, as free generation may between its AFPs, 1.1
    times the plan's own largest distance in that interval (counted as widened)."""
    frac = np.arange(DENSE) / DENSE
    q = (geom.q[:-1, None, :] + frac[:, None] * np.diff(geom.q, axis=0)[:, None, :]).reshape(-1, 5)
    pos = forward_kinematics(from_actuators(q, robot=geom.robot), tool, robot=geom.robot)[..., :3, 3]
    own = _tube_distance(geom, tube, pos, np.repeat(np.arange(len(geom.s) - 1), DENSE)).reshape(-1, DENSE).max(axis=1)
    tol = np.where(own <= tube.dp_m / 2, tube.dp_m / 2, 1.1 * own)
    return dataclasses.replace(geom, intervals=dataclasses.replace(geom.intervals, tol=tol),
                               widened=int(np.sum(own > tube.dp_m / 2)), plan_distance=float(own.max()))


def certify_geometry(geom: Geometry, tube: Tube, tool, source: str) -> Geometry:
    """The geometry's blends narrowed until its samples (:meth:`Geometry.samples`) are in the tube and the joint
    limits (and the motor position limits, for a robot that has them), with its bounds
    (:func:`_with_bounds`). The tube is DP/2 around the ideal path."""
    geom = _with_bounds(geom, tube, tool)
    for _ in range(MAX_REFINEMENTS):
        _, _, _, bad = check_points(geom, tube, tool, geom.samples())
        if not len(bad):
            return geom
        geom = geom.shrink(bad)
    raise ServoError(
        f"{source}: the blended actuator path cannot be kept within DP/2 = {tube.dp_m / 2:g} m of the "
        f"ideal path and inside the joint{' and motor' if geom.robot.motor_limits is not None else ''} limits "
        f"near path parameter {geom.s[bad[0]]:.6f} "
        f"(after narrowing its blends {MAX_REFINEMENTS} times)")
