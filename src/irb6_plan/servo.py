"""Servo-rate actuator setpoints within the motors' and links' limits (docs/servo.md).

Two things live here:

- :func:`feasibility`: can the motors follow a PLAN2 trajectory *at the task's own times*?
  PLAN2's motion between fulcrums is linear in the actuator coordinates, so each span between
  two fulcrums has one constant motor velocity; the acceleration is impulsive at the fulcrums
  and is reported as the velocity change over the mean of the two adjacent spans (the motion
  starts and ends at rest). Link coordinates are taken at the fulcrums the same way.
- :func:`servo`: a setpoint stream at the servo period that the arm can execute on the planned
  path. The fulcrums' actuator coordinates are joined by a C2 cubic spline over their
  chord length; every setpoint's tool point is checked by forward kinematics to lie within DP/2
  of the ideal path and inside the joint limits (knots are added where it does not); TOPP-RA
  (``toppra``) finds the time law under the motor and link speed and acceleration limits.

Angles are radians [rad], speeds [rad/s], accelerations [rad/s²], times [s] and lengths [m];
the files speak degrees. ``toppra`` (and through it scipy) is imported inside the functions.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import params
from .actuators import from_actuators, motors_from_actuators, to_actuators
from .errors import ServoError
from .feasibility import FEASIBILITY_CHUNK, Feasibility, feasibility, format_feasibility  # noqa: F401 (servo API)
from .kinematics import forward_kinematics
from .limit_quantities import ACTIVE, CONSTRAINT_NAMES, LIMIT_QUANTITIES, QUANTITIES, RATIO_QUANTITIES
from .params import CONTROLLER_LIMITS, IRB6, MotionLimits
from .paths import SegmentPath
from .report import format_robot, robot_check
from .setpoints import SETPOINT_COLUMNS, SETPOINT_EXTRA_COLUMNS, Setpoints  # noqa: F401 (servo API)
from .setpoints_io import limits_from_meta  # noqa: F401 (servo API)
from .summary import (
    FastestLimiting,
    LimitsDeg,
    PeakRatios,
    ServoLimiting,
    SetpointSummary,
    Stretch,
)

__all__ = [
    "CONSTRAINT_NAMES",
    "QUANTITIES",
    "SETPOINT_COLUMNS",
    "Feasibility",
    "Setpoints",
    "actuator_derivatives",
    "feasibility",
    "format_feasibility",
    "format_servo_summary",
    "link_derivatives",
    "servo",
]

TIMINGS = ("task", "fastest")
SAFETY = 1.0 - 1e-3
"""TOPP-RA is given the limits times this factor: its constraints hold at its grid points, and
the margin absorbs what the spline does between them (the result is measured and, if need be,
slowed down uniformly until every limit holds: see :func:`_fix_ratio`)."""
DENSE = 8
"""Certification samples per spline interval (the knots included)."""
MAX_REFINEMENTS = 40
MAX_SETPOINTS = 5_000_000
GRID_PER_INTERVAL = 1
"""TOPP-RA grid points per spline interval."""


# --------------------------------------------------------------------------- link map


def _screw_derivatives(drive: params.ScrewDrive, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dΘ/dΘa [rad/rad] and d²Θ/dΘa² [1/rad] of a ball-screw link at link angle θ [rad]."""
    c = np.deg2rad(drive.deg_per_mm)  # rad of motor per mm
    f = drive.a_mm2 + drive.b_mm2 * np.cos(theta) + drive.c_mm2 * np.sin(theta)
    f1 = -drive.b_mm2 * np.sin(theta) + drive.c_mm2 * np.cos(theta)
    f2 = -drive.b_mm2 * np.cos(theta) - drive.c_mm2 * np.sin(theta)
    length = np.sqrt(f)
    l1 = f1 / (2 * length)
    l2 = (f2 - 2 * l1 * l1) / (2 * length)
    da = c * l1  # dΘa/dθ
    dda = c * l2
    return 1.0 / da, -dda / da**3


def actuator_derivatives(theta, velocity, acceleration, *, robot: params.Robot = IRB6):
    """Actuator coordinates Θa (..., 5) [rad] and their first and second derivatives from the
    link coordinates Θ' (..., 5) [rad] and theirs (time [s] or the path parameter): the inverse
    direction of :func:`link_derivatives`; Θ̈a = h''(Θ')·Θ̇'² + h'(Θ')·Θ̈' on the screw axes.
    ``robot``: the variant's transmissions (default the IRb-6)."""
    th = np.asarray(theta, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    q = to_actuators(th, robot=robot)
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    qv = np.empty_like(v)
    qa = np.empty_like(a)
    qv[..., 0], qa[..., 0] = k1 * v[..., 0], k1 * a[..., 0]
    for i in (2, 3):
        g1, g2 = _screw_derivatives(robot.screws[i], th[..., i - 1])
        h1, h2 = 1.0 / g1, -g2 / g1**3  # dΘa/dθ, d²Θa/dθ²
        qv[..., i - 1] = h1 * v[..., i - 1]
        qa[..., i - 1] = h2 * v[..., i - 1] ** 2 + h1 * a[..., i - 1]
    qv[..., 3], qa[..., 3] = k4 * v[..., 3], k4 * a[..., 3]
    qv[..., 4] = k4 * (k5 * v[..., 4] + v[..., 3])
    qa[..., 4] = k4 * (k5 * a[..., 4] + a[..., 3])
    return q, qv, qa


def link_derivatives(theta_a, velocity, acceleration, *, robot: params.Robot = IRB6):
    """Link coordinates Θ' (..., 5) [rad] and their first and second derivatives from the
    actuator coordinates Θa (..., 5) [rad] and their derivatives (any parameter: time [s] or the
    path parameter). The screw axes 2 and 3 map non-linearly: Θ̈' = g''(Θa)·Θ̇a² + g'(Θa)·Θ̈a."""
    qa = np.asarray(theta_a, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    th = from_actuators(qa, robot=robot)
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    lv = np.empty_like(v)
    la = np.empty_like(a)
    lv[..., 0], la[..., 0] = v[..., 0] / k1, a[..., 0] / k1
    for i in (2, 3):
        g1, g2 = _screw_derivatives(robot.screws[i], th[..., i - 1])
        lv[..., i - 1] = g1 * v[..., i - 1]
        la[..., i - 1] = g2 * v[..., i - 1] ** 2 + g1 * a[..., i - 1]
    lv[..., 3], la[..., 3] = v[..., 3] / k4, a[..., 3] / k4
    lv[..., 4] = (v[..., 4] / k4 - lv[..., 3]) / k5
    la[..., 4] = (a[..., 4] / k4 - la[..., 3]) / k5
    return th, lv, la


@dataclass(eq=False)
class _Geometry:
    """Knots of the actuator-space spline, their chord-length parameter and bookkeeping."""

    s: np.ndarray  # (m,) in [0, 1]
    q: np.ndarray  # (m, 5) [rad of motor]
    seg: np.ndarray  # (m - 1,) segment of each interval
    beside: np.ndarray  # (m - 1,) next to a working-space correction: the tube is the fulcrums' chord
    a: np.ndarray  # (m - 1, 3) [m] the chord of each interval's fulcrums (used beside a correction)
    b: np.ndarray
    mfp: np.ndarray  # knot index of each MFP
    tol: np.ndarray = None  # (m - 1,) admissible distance from the ideal path [m]
    spline: object = None
    robot: params.Robot = IRB6

    def build(self) -> None:
        from scipy.interpolate import CubicSpline

        self.spline = CubicSpline(self.s, self.q, bc_type="natural")
        self.spline.robot = self.robot  # the transmissions that map it to link coordinates

    def interval_of(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)

    def refine(self, intervals: np.ndarray, parts: int = 4) -> int:
        """Cut each interval and its neighbours into ``parts`` along its chord (the plan's own
        motion, linear in the actuator coordinates); returns how many knots were added."""
        bad = np.zeros(len(self.s) - 1, dtype=bool)
        for d in (-1, 0, 1):
            k = np.clip(intervals + d, 0, len(bad) - 1)
            bad[k] = True
        rows = np.flatnonzero(bad)
        f = np.arange(1, parts) / parts
        s_new = (self.s[rows, None] + f * (self.s[rows + 1] - self.s[rows])[:, None]).ravel()
        q_new = (self.q[rows, None, :] + f[:, None] * (self.q[rows + 1] - self.q[rows])[:, None, :]).reshape(-1, 5)
        pos = np.repeat(rows + 1, parts - 1)
        self.s = np.insert(self.s, pos, s_new)
        self.q = np.insert(self.q, pos, q_new, axis=0)
        self.seg = np.insert(self.seg, pos, self.seg[rows].repeat(parts - 1))
        self.beside = np.insert(self.beside, pos, self.beside[rows].repeat(parts - 1))
        self.a = np.insert(self.a, pos, self.a[rows].repeat(parts - 1, axis=0), axis=0)
        self.b = np.insert(self.b, pos, self.b[rows].repeat(parts - 1, axis=0), axis=0)
        self.tol = np.insert(self.tol, pos, self.tol[rows].repeat(parts - 1))
        self.mfp = self.mfp + (parts - 1) * np.searchsorted(rows, self.mfp, side="left")
        self.build()
        return len(s_new)


def _geometry(traj) -> _Geometry:
    q = np.asarray(traj.actuator_rad, dtype=float)
    is_mfp = np.asarray(traj.kind) == "MFP"
    corrected = np.asarray(traj.corrected, dtype=bool)
    chord = np.linalg.norm(np.diff(q, axis=0), axis=1)
    keep = np.concatenate([[True], chord > 1e-12])  # a repeated pose adds nothing to the path
    knot_of = np.cumsum(keep) - 1  # each fulcrum's knot
    seg_f = np.cumsum(is_mfp) - 1  # fulcrum k..k+1 lies in segment seg_f[k]
    kq = q[keep]
    ks = np.concatenate([[0.0], np.cumsum(chord[keep[1:]])])
    total = ks[-1]
    if not total > 0:
        raise ServoError(f"{traj.task.source}: the trajectory does not move the motors; nothing to servo")
    starts = np.flatnonzero(keep)[:-1]  # first fulcrum of each knot interval
    ends = np.flatnonzero(keep)[1:]
    seg = np.minimum(seg_f[ends - 1], len(traj.task.segments) - 1)
    beside = corrected[ends] | corrected[ends - 1] | corrected[starts]
    pos = np.asarray(traj.position_m, dtype=float)
    g = _Geometry(s=ks / total, q=kq, seg=seg, beside=beside, a=pos[starts], b=pos[ends],
                  mfp=knot_of[np.flatnonzero(is_mfp)], robot=getattr(traj.task, "robot", IRB6))
    g.build()
    return g


class _Tube:
    """Distance of tool points from each segment's ideal path [m] (an upper bound)."""

    def __init__(self, traj) -> None:
        task = traj.task
        mfp_rows = np.flatnonzero(np.asarray(traj.kind) == "MFP")
        self.dp_m = task.generation.dp_m
        self.paths = []
        for i, seg in enumerate(task.segments):
            p0, p1 = traj.position_m[mfp_rows[i]], traj.position_m[mfp_rows[i + 1]]
            path = SegmentPath(seg.shape, p0, p1)
            if seg.shape == "line" or path.length_m == 0:
                self.paths.append((p0, p1, 0.0))
            else:
                # A polyline whose pieces stay within DP/100 of the path; that bound is added.
                n = path.pieces_for_sagitta(self.dp_m / 100, 16, 4096)
                n = min(n, 4096)
                poly = path.point(path.s_at_length_fraction(np.linspace(0.0, 1.0, n + 1)))
                self.paths.append((poly[:-1], poly[1:], path.max_sagitta(n)))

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


def _tube_distance(geom: _Geometry, tube: _Tube, pos: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Distance [m] of tool points in intervals k from the ideal path; beside a working-space
    correction (PLAN2 moved those fulcrums off the path, to the nearest admissible pose), from
    the chord of the interval's corrected fulcrums, the tube PLAN2 keeps there."""
    dist = tube.distance(pos, geom.seg[k])
    near = geom.beside[k]
    if near.any():
        dist[near] = _distance_to_piece(pos[near], geom.a[k[near]], geom.b[k[near]])
    return dist


def _check_points(geom: _Geometry, tube: _Tube, tool, s: np.ndarray):
    """Tool points, tube distances and the failing intervals at parameters s."""
    k = geom.interval_of(s)
    q = geom.spline(s)
    th = from_actuators(q, robot=geom.robot)
    pos = forward_kinematics(th, tool, robot=geom.robot)[..., :3, 3]
    dist = _tube_distance(geom, tube, pos, k)
    bad = (dist > geom.tol[k]) | ~geom.robot.limits.contains(th)
    motors = geom.robot.motor_limits
    if motors is not None:  # the positions a controller reads, against its limits themselves (no tolerance)
        bad |= ~motors.contains(motors_from_actuators(q, robot=geom.robot), tol=0.0)
    return pos, dist, th, np.unique(k[bad])


def _check_between_setpoints(geom: _Geometry, tube: _Tube, tool, s, q, period_s: float, source: str) -> None:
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


def _certify_geometry(geom: _Geometry, tube: _Tube, tool, source: str) -> int:
    """Refine the spline until DENSE samples per interval are in the tube and the joint limits
    (and the motor position limits, for a robot that has them).

    The tube is DP/2 around the ideal path. Where the plan's own motion (linear in the actuator
    coordinates) strays further, as free generation may between its AFPs, the bound is 1.1 times
    the plan's own largest distance in that interval (reported as widened)."""
    added = 0
    frac = np.arange(DENSE) / DENSE
    q = (geom.q[:-1, None, :] + frac[:, None] * np.diff(geom.q, axis=0)[:, None, :]).reshape(-1, 5)
    pos = forward_kinematics(from_actuators(q, robot=geom.robot), tool, robot=geom.robot)[..., :3, 3]
    own = _tube_distance(geom, tube, pos, np.repeat(np.arange(len(geom.s) - 1), DENSE)).reshape(-1, DENSE).max(axis=1)
    geom.tol = np.where(own <= tube.dp_m / 2, tube.dp_m / 2, 1.1 * own)
    geom.widened = int(np.sum(own > tube.dp_m / 2))
    geom.plan_distance = float(own.max())
    start = len(geom.s)
    for _ in range(MAX_REFINEMENTS):
        s = np.concatenate([(geom.s[:-1, None] + frac * np.diff(geom.s)[:, None]).ravel(), geom.s[-1:]])
        _, _, _, bad = _check_points(geom, tube, tool, s)
        if not len(bad):
            return added
        added += geom.refine(bad)
        if len(geom.s) > 20 * start + 10_000:
            break
    raise ServoError(
        f"{source}: the smoothed actuator path cannot be kept within DP/2 = {tube.dp_m / 2:g} m of the "
        f"ideal path and inside the joint{' and motor' if geom.robot.motor_limits is not None else ''} limits "
        f"near path parameter {geom.s[bad[0]]:.6f} "
        f"(after {MAX_REFINEMENTS} refinements)")


# --------------------------------------------------------------------------- time law


class _Path:
    """The spline restricted to [sa, sb], as TOPP-RA sees it: σ in [0, 1], 10 coordinates
    (Θa1..Θa5 [rad], Θ'1..Θ'5 [rad]) and their exact first and second σ-derivatives."""

    def __init__(self, spline, sa: float, sb: float) -> None:
        self.spline, self.sa, self.length = spline, sa, sb - sa
        self._cache: dict = {}

    @property
    def dof(self) -> int:
        return 10

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, 1.0])

    def _eval(self, sigma):
        key = (sigma.tobytes(),)
        if key not in self._cache:
            s = self.sa + sigma * self.length
            q, q1, q2 = self.spline(s), self.spline(s, 1) * self.length, self.spline(s, 2) * self.length**2
            th, l1, l2 = link_derivatives(q, q1, q2, robot=self.spline.robot)
            self._cache = {key: (np.hstack([q, th]), np.hstack([q1, l1]), np.hstack([q2, l2]))}
        return self._cache[key]

    def __call__(self, sigma, order: int = 0) -> np.ndarray:
        sig = np.atleast_1d(np.asarray(sigma, dtype=float))
        out = self._eval(sig)[order]
        return out if np.ndim(sigma) else out[0]


@dataclass(eq=False)
class _Law:
    """A time law s(t) from TOPP-RA: path parameter s at grid points and ṡ [1/s] there, with
    constant s̈ between them (x = ṡ² linear in s)."""

    s: np.ndarray
    sd: np.ndarray

    def __post_init__(self) -> None:
        ds = np.diff(self.s)
        x = self.sd**2
        self.u = (x[1:] - x[:-1]) / (2 * ds)
        den = self.sd[:-1] + self.sd[1:]
        if np.any(den <= 0):
            raise ServoError("TOPP-RA stopped the motion inside the path")
        self.dt = 2 * ds / den
        self.t = np.concatenate([[0.0], np.cumsum(self.dt)])

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def scaled(self, c: float) -> _Law:
        """The same path c times slower (speeds / c, accelerations / c²)."""
        return _Law(self.s, self.sd / c)

    def sample(self, t: np.ndarray):
        """s, ṡ [1/s] and s̈ [1/s²] at times t [s] from the law's start (clipped to its ends)."""
        t = np.clip(t, 0.0, self.duration)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.dt) - 1)
        tau = np.minimum(t - self.t[i], self.dt[i])
        sd = np.maximum(self.sd[i] + self.u[i] * tau, 0.0)
        s = np.clip(self.s[i] + self.sd[i] * tau + 0.5 * self.u[i] * tau * tau, self.s[i], self.s[i + 1])
        sdd = self.u[i].copy()
        end = t >= self.duration
        s[end], sd[end], sdd[end] = self.s[-1], 0.0, 0.0
        return s, sd, sdd

    def dense(self, per: int = 4):
        """s, ṡ, s̈ and the time weight at ``per`` points of each grid interval (exact: x is linear
        in s there), for measuring the law between TOPP-RA's grid points."""
        f = np.arange(per) / per
        ds = np.diff(self.s)
        s = (self.s[:-1, None] + f * ds[:, None]).ravel()
        x = (self.sd[:-1, None] ** 2 + 2 * self.u[:, None] * f * ds[:, None]).ravel()
        sdd = np.repeat(self.u, per)
        w = np.repeat(self.dt / per, per)
        return (np.append(s, self.s[-1]), np.sqrt(np.maximum(np.append(x, self.sd[-1] ** 2), 0.0)),
                np.append(sdd, 0.0), np.append(w, 0.0))


def _motion(spline, s, sd, sdd):
    """Actuator and link positions, velocities and accelerations along the spline."""
    q, q1, q2 = spline(s), spline(s, 1), spline(s, 2)
    v = q1 * sd[:, None]
    a = q2 * (sd * sd)[:, None] + q1 * sdd[:, None]
    th, lv, la = link_derivatives(q, v, a, robot=spline.robot)
    return q, v, a, th, lv, la


def _ratios(spline, s, sd, sdd, limits: MotionLimits) -> np.ndarray:
    """|speed| / limit (10 columns) and |acceleration| / limit (10), per point: CONSTRAINT_NAMES."""
    _, v, a, _, lv, la = _motion(spline, s, sd, sdd)
    rates = {("motor", 1): v, ("link", 1): lv, ("motor", 2): a, ("link", 2): la}
    return np.hstack([np.abs(rates[q.coordinate, q.order]) / np.array(limits.of(q)) for q in RATIO_QUANTITIES])


_SPEEDS = slice(0, sum(len(q.constraint_names) for q in RATIO_QUANTITIES if q.order == 1))
_ACCELERATIONS = slice(_SPEEDS.stop, len(CONSTRAINT_NAMES))
"""The columns of :func:`_ratios` (CONSTRAINT_NAMES: the speeds first) that are speeds, and accelerations."""


def _slowdown(r: np.ndarray) -> np.ndarray:
    """Per point of the peak/limit ratios r (n, 20), the uniform slow-down c that brings it within
    every limit (speeds scale as 1/c, accelerations as 1/c²): max(speed ratios, √acceleration ratios)."""
    return np.maximum(r[:, _SPEEDS].max(axis=1), np.sqrt(r[:, _ACCELERATIONS].max(axis=1)))


def _fix_ratio(law: _Law, spline, limits: MotionLimits) -> _Law:
    """Slow the law uniformly until no limit is exceeded between TOPP-RA's grid points."""
    for _ in range(4):
        s, sd, sdd, _ = law.dense(8)
        r = _ratios(spline, s, sd, sdd, limits)
        c = max(float(r[:, _SPEEDS].max()), math.sqrt(float(r[:, _ACCELERATIONS].max())))
        if c <= 1.0:
            return law
        law = law.scaled(c * (1 + 1e-9))
    return law


def _limiting(law: _Law, spline, limits: MotionLimits) -> tuple[str, float]:
    """The limit active for the longest time, and that fraction of the law's duration (where none
    is active, the one used most, with the fraction 0)."""
    s, sd, sdd, w = law.dense()
    r = _ratios(spline, s, sd, sdd, limits)
    time = ((r >= ACTIVE) * w[:, None]).sum(axis=0)
    j = int(np.argmax(time)) if time.max() > 0 else int(np.argmax(r.max(axis=0)))
    return CONSTRAINT_NAMES[j], float(time[j] / law.duration) if law.duration > 0 else 0.0


def _split(grid: np.ndarray, rows: np.ndarray, parts: int) -> np.ndarray:
    """The grid with intervals ``rows`` (and their neighbours) cut into ``parts`` pieces."""
    mark = np.zeros(len(grid) - 1, dtype=bool)
    for d in (-1, 0, 1):
        mark[np.clip(rows + d, 0, len(mark) - 1)] = True
    r = np.flatnonzero(mark)
    f = np.arange(1, parts) / parts
    new = (grid[r, None] + f * (grid[r + 1] - grid[r])[:, None]).ravel()
    return np.union1d(grid, new)


def _optimal(geom: _Geometry, a: int, b: int, limits: MotionLimits, source: str) -> tuple[_Law, int]:
    """The time-optimal law from rest at knot a to rest at knot b, and its grid size.

    TOPP-RA's constraints hold at its grid points; where the law, measured exactly between
    them, exceeds a limit, those grid intervals are cut in four and the problem solved again.
    What little may remain is removed by a uniform slow-down (:func:`_fix_ratio`)."""
    knots = geom.s[a:b + 1]
    f = np.arange(GRID_PER_INTERVAL) / GRID_PER_INTERVAL
    grid = np.append((knots[:-1, None] + f * np.diff(knots)[:, None]).ravel(), knots[-1])
    per = 8
    best = None
    for attempt in range(6):
        law = _topp(geom, grid, limits, source)
        s, sd, sdd, _ = law.dense(per)
        r = _ratios(geom.spline, s, sd, sdd, limits)
        use = _slowdown(r)
        if best is None or use.max() < best[0]:
            best = (float(use.max()), law, len(grid))
        over = use > 1.0
        if not over.any() or attempt == 5:
            break
        grid = _split(grid, np.unique(np.minimum(np.flatnonzero(over) // per, len(grid) - 2)), 4)
    # Near a point where the path almost stops (a corner in motor space), cutting the grid finer
    # can make the excess larger; the uniform slow-down then starts from the best law found.
    _, law, size = best
    return _fix_ratio(law, geom.spline, limits), size


def _topp(geom: _Geometry, grid_s: np.ndarray, limits: MotionLimits, source: str) -> _Law:
    """TOPP-RA from rest to rest on the grid ``grid_s`` of the path parameter."""
    import toppra.algorithm as ta
    import toppra.constraint as tc

    sa, sb = float(grid_s[0]), float(grid_s[-1])
    sigma = (grid_s - sa) / (sb - sa)
    sigma[0], sigma[-1] = 0.0, 1.0
    path = _Path(geom.spline, sa, sb)
    vel = tc.JointVelocityConstraint(SAFETY * limits.velocity_array())
    acc = tc.JointAccelerationConstraint(SAFETY * limits.acceleration_array())
    inst = ta.TOPPRA([vel, acc], path, gridpoints=sigma, solver_wrapper="seidel")
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise ServoError(f"{source}: TOPP-RA found no time law along the smoothed path "
                         f"(path parameter {sa:.6f}..{sb:.6f}): {inst.problem_data.return_code}")
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0) * (sb - sa)  # dσ/dt -> ds/dt
    sd[0] = sd[-1] = 0.0
    return _Law(grid_s, sd)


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
    source = task.source
    lim = limits if limits is not None else getattr(task, "limits", CONTROLLER_LIMITS)
    h = lim.period_s if period_s is None else float(period_s)
    if not (math.isfinite(h) and h > 0):
        raise ServoError(f"period {period_s!r}: the servo period must be a finite number > 0 [s]")
    if timing not in TIMINGS:
        raise ServoError(f"timing {timing!r}: use 'task' or 'fastest'")
    geom = _geometry(traj)
    tube = _Tube(traj)
    added = _certify_geometry(geom, tube, task.tool, source)
    mfp_t = np.array([f.time_s for f in task.fulcrums])
    laws = None
    for _ in range(MAX_REFINEMENTS):
        if laws is None:
            laws, stretches, limiting = _time_laws(geom, lim, h, timing, mfp_t, source)
        tk, s, sd, sdd = _sample_laws(laws, geom, h, source)
        r = _ratios(geom.spline, s, sd, sdd, lim)
        if _slow_overshooting_spans(laws, stretches, r, tk, h, timing, mfp_t):
            continue
        pos, dist, _, bad = _check_points(geom, tube, task.tool, s)
        if not len(bad):
            break
        added += geom.refine(bad)
        laws = None
    else:
        raise ServoError(f"{source}: the setpoints could not be certified within DP/2 of the ideal path "
                         f"after {MAX_REFINEMENTS} refinements")
    q, v, a, th, lv, la = _motion(geom.spline, s, sd, sdd)
    _check_between_setpoints(geom, tube, task.tool, s, q, h, source)
    summary = _setpoint_summary(task, timing, lim, h, geom, tube, laws, stretches, limiting, mfp_t, tk, s, r,
                                q, th, dist, added)
    return Setpoints(task=task, summary=summary, t_s=mfp_t[0] + tk, actuator_rad=q, actuator_velocity_rad_s=v,
                     actuator_acceleration_rad_s2=a, link_rad=th, link_velocity_rad_s=lv,
                     link_acceleration_rad_s2=la, position_m=pos, path_distance_m=dist,
                     segment=geom.seg[geom.interval_of(s)].astype(int), path_parameter=s)


def _sample_laws(laws: list, geom, h: float, source: str):
    """The setpoint times tk [s from the first MFP] at the period h [s] and the path parameter
    s, ṡ, s̈ there, each span's time law (scaled to its duration) or rest (None) in turn; the
    last setpoint at the end of the path, at rest, one more period held where the laws' total
    is not a whole number of periods. Raises ServoError above :data:`MAX_SETPOINTS`."""
    total = sum(d for _, d, _ in laws)
    n = int(math.floor(total / h + 1e-9)) + 1
    if total - (n - 1) * h > 1e-9 * max(1.0, total):
        n += 1  # hold the last MFP at rest until the next period
    if n > MAX_SETPOINTS:
        raise ServoError(f"{source}: {n} setpoints at the period {h:g} s exceed {MAX_SETPOINTS}; "
                         f"raise the period")
    tk = np.arange(n) * h
    s, sd, sdd = np.empty(n), np.zeros(n), np.zeros(n)
    start = 0.0
    filled = np.zeros(n, dtype=bool)
    for law, d, s_hold in laws:
        sel = (tk >= start - 1e-12) & ~filled
        if law is None:  # wait at rest
            s[sel] = s_hold
        else:
            ss, ssd, ssdd = law.scaled(d / law.duration).sample(tk[sel] - start)
            s[sel], sd[sel], sdd[sel] = ss, ssd, ssdd
        filled |= sel & (tk <= start + d + 1e-12)
        start += d
    s[-1], sd[-1], sdd[-1] = geom.s[-1], 0.0, 0.0
    return tk, s, sd, sdd


def _slow_overshooting_spans(laws: list, stretches: list, r: np.ndarray, tk, h: float, timing: str,
                             mfp_t: np.ndarray) -> bool:
    """The setpoints themselves within every limit: a span whose law, sampled at tk, uses more
    than its limits (its setpoints' peak/limit ratios r (n, 20), :func:`_ratios`; between the
    points measured in _fix_ratio) is slowed by that factor (its duration rounded up to the
    period), in ``laws`` and ``stretches`` in place; with task timing a span so slowed is listed
    as a stretch ("between-grid peak"). True if any was."""
    over = _slowdown(r)
    if not over.max() > 1.0:
        return False
    span = np.clip(np.searchsorted(np.cumsum([d for _, d, _ in laws]), tk, side="left"), 0, len(laws) - 1)
    for k in np.unique(span[over > 1.0]):
        law, d, hold = laws[k]
        c = float(over[span == k].max()) * (1 + 1e-6)
        laws[k] = (law, math.ceil(d * c / h - 1e-9) * h, hold)
        for st in stretches:
            if st["span"] == k:
                st["duration_s"] = laws[k][1]
    if timing == "task":
        for k in np.unique(span[over > 1.0]):
            if not any(st["span"] == k for st in stretches):
                stretches.append({"span": int(k), "mfps": [int(k), int(k) + 1],
                                  "task_duration_s": float(mfp_t[k + 1] - mfp_t[k]),
                                  "duration_s": laws[k][1], "shortest_s": laws[k][1],
                                  "limiting": "between-grid peak"})
    return True


def _setpoint_summary(task, timing: str, lim: MotionLimits, h: float, geom, tube, laws: list, stretches: list,
                      limiting, mfp_t: np.ndarray, tk, s, r: np.ndarray, q, th, dist, added: int) -> SetpointSummary:
    """The run's :class:`SetpointSummary`: timing, stretches, the MFPs' arrival times, the peak
    limit ratios r (n, 20) of the written stream, the path distances, the knots and the robot's
    check."""
    peak = {name: float(r[:, j].max()) for j, name in enumerate(CONSTRAINT_NAMES)}
    robot = getattr(task, "robot", IRB6)
    motors = motors_from_actuators(q, robot=robot) if robot.synchro_rad is not None else None
    deg = np.rad2deg
    return SetpointSummary(
        task=task.source,
        timing=timing,
        period_s=h,
        setpoints=int(len(tk)),
        duration_s=float(tk[-1]),
        task_duration_s=float(mfp_t[-1] - mfp_t[0]),
        limiting=dataclasses.replace(limiting, **_stream_limiting(r)),
        stretches=tuple(Stretch(**dict(st, mfps=tuple(st["mfps"]))) for st in stretches),
        mfp_times_s=tuple(_mfp_arrival(laws, geom, mfp_t[0])),
        task_mfp_times_s=tuple(mfp_t.tolist()),
        peak_ratio=PeakRatios(**peak),
        largest_peak_ratio=max(peak.values()),
        max_path_distance_m=float(np.nanmax(dist)) if np.isfinite(dist).any() else float("nan"),
        DP_m=tube.dp_m,
        setpoints_beside_corrections=int(np.sum(geom.beside[geom.interval_of(s)])),
        widened_intervals=int(geom.widened),
        plan_largest_distance_m=float(geom.plan_distance),
        knots=int(len(geom.s)),
        knots_added=int(added),
        limits=LimitsDeg(**{q.file_field: tuple(deg(lim.of(q)).tolist()) for q in LIMIT_QUANTITIES}),
        robot=robot_check(robot, th, motor_rad=motors),
    )


def _stream_limiting(r: np.ndarray) -> dict:
    """What limits the written stream, from its setpoints' peak/limit ratios r (n, 20) (the
    setpoints are a period apart, so a share of them is a share of the time): the constraint at
    >= :data:`ACTIVE` of its limit for the most setpoints, and that share; where none reaches
    it (task timing slower than the limits allow), the constraint used most, with the share 0."""
    active = (r >= ACTIVE).mean(axis=0)
    j = int(np.argmax(active)) if active.max() > 0 else int(np.argmax(r.max(axis=0)))
    return {"constraint": CONSTRAINT_NAMES[j], "active_fraction": float(active[j])}


def _time_laws(geom, lim, h, timing, mfp_t, source):
    """[(law or None, duration [s])] in order, the stretches and the limiting constraint."""
    if timing == "fastest":
        law, grid = _optimal(geom, 0, len(geom.s) - 1, lim, source)
        d = math.ceil(law.duration / h - 1e-9) * h
        name, frac = _limiting(law, geom.spline, lim)
        return [(law, d, 0.0)], [], FastestLimiting(name, frac, law.duration, grid)
    laws, stretches = [], []
    best = ("", -1.0)
    grids = 0
    for i in range(len(mfp_t) - 1):
        a, b = int(geom.mfp[i]), int(geom.mfp[i + 1])
        wanted = float(mfp_t[i + 1] - mfp_t[i])
        if b <= a:  # the two MFPs share their actuator coordinates: wait there
            laws.append((None, wanted, float(geom.s[a])))
            continue
        law, grid = _optimal(geom, a, b, lim, source)
        grids += grid
        name, frac = _limiting(law, geom.spline, lim)
        if law.duration <= wanted:
            laws.append((law, wanted, 0.0))
        else:
            d = math.ceil(law.duration / h - 1e-9) * h
            laws.append((law, d, 0.0))
            stretches.append({"span": i, "mfps": [i, i + 1], "task_duration_s": wanted, "duration_s": d,
                              "shortest_s": law.duration, "limiting": name})
        if frac * law.duration > best[1]:
            best = (name, frac * law.duration)
    total = sum(d for _, d, _ in laws)
    return laws, stretches, ServoLimiting(best[0], best[1] / total if total else 0.0, grids)


def _mfp_arrival(laws, geom, t0: float) -> list[float]:
    """When the setpoint stream reaches each MFP [s] (task timing: their T or stretched)."""
    if len(laws) == 1 and len(geom.mfp) > 2:  # fastest: MFPs are passed on the way
        law, d, _ = laws[0]
        c = d / law.duration
        times = np.interp(geom.s[geom.mfp], law.s, law.t * c)
        return (t0 + times).tolist()
    out = [t0]
    for _, d, _ in laws:
        out.append(out[-1] + d)
    return out


def format_servo_summary(summary: SetpointSummary) -> str:
    """A human-readable summary of a setpoint stream, as the CLI prints it. Spans and MFPs are
    numbered from 1 (the records count them from 0)."""
    lim = summary.limiting
    ratios = dataclasses.asdict(summary.peak_ratio)
    worst = max(ratios, key=ratios.get)
    lines = [
        f"servo setpoints: {summary.setpoints} at {summary.period_s * 1e3:g} ms "
        f"({summary.timing} timing), duration {summary.duration_s:.6g} s against the task's "
        f"{summary.task_duration_s:.6g} s",
    ]
    if summary.robot is not None:
        lines += format_robot(summary.robot)
    if lim.active_fraction > 0:
        lines.append(f"limiting: {lim.constraint.replace('_', ' ')} (at >= {ACTIVE:.0%} of its limit for "
                     f"{lim.active_fraction:.0%} of the time)")
    elif summary.timing == "task" and not summary.stretches:
        lines.append(f"limiting: none (no limit is used to {ACTIVE:.0%}: the task's times set the pace; "
                     f"the nearest is {worst.replace('_', ' ')} at {summary.largest_peak_ratio:.0%})")
    else:  # time-optimal spans that, rounded up to the period or slowed to hold the limits, stay below
        lines.append(f"limiting: {worst.replace('_', ' ')} (the most used, at {summary.largest_peak_ratio:.0%}; "
                     f"no limit is used to {ACTIVE:.0%} because the time-optimal law is slowed to a whole "
                     "number of periods and, where TOPP-RA's grid could not hold the limits, uniformly)")
    for st in summary.stretches:
        lines.append(f"  span {st.span + 1} (MFP {st.mfps[0] + 1} -> {st.mfps[1] + 1}) stretched from "
                     f"{st.task_duration_s:.6g} s to {st.duration_s:.6g} s by {st.limiting.replace('_', ' ')}")
    lines.append(f"largest use of a limit: {summary.largest_peak_ratio:.4f} ({worst.replace('_', ' ')})")
    dist = summary.max_path_distance_m
    lines.append(f"largest distance from the ideal path: {dist:.3e} m (DP/2 = {summary.DP_m / 2:.3e} m)"
                 + (f"; {summary.setpoints_beside_corrections} setpoints beside a correction, measured "
                    "from the corrected fulcrums' chord" if summary.setpoints_beside_corrections else ""))
    if summary.widened_intervals:
        lines.append(f"  the plan itself strays up to {summary.plan_largest_distance_m:.3e} m from the path between "
                     f"its fulcrums (free generation has no AIFPs): in {summary.widened_intervals} spline "
                     f"intervals the bound is 1.1 x the plan's own distance, not DP/2")
    return "\n".join(lines)
