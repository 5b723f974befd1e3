"""The servo stage's time law along the certified path (docs/servo.md).

:func:`schedule` gives each span between MFPs (``timing="task"``) or the whole path
(``"fastest"``) its time-optimal law s(t) under the motor and link speed and acceleration
limits (:mod:`irb6_plan.servo.topp`, on a grid of :data:`GRID_POINTS` and every blend), made
smooth to the jerk (:mod:`irb6_plan.servo.smooth`) and kept to the task's duration where the
motors can make it; :func:`sample` takes the setpoints at the servo period; :func:`ratios`
and :func:`jerk_ratios` measure them against the limits
(:data:`~irb6_plan.limit_quantities.CONSTRAINT_NAMES`, :data:`~irb6_plan.limit_quantities.JERK_QUANTITIES`).
Times [s], the path parameter s in [0, 1], angles [rad]. numpy (the law's passes in C where
``irb6_plan._topp`` is built).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..actuators import link_derivatives
from ..errors import ServoError
from ..limit_quantities import ACTIVE, AXES, CONSTRAINT_NAMES, LIMIT_QUANTITIES
from ..params import MotionLimits
from ..summary import FastestLimiting, ServoLimiting, Stretch
from . import topp
from .certificate import Geometry
from .path import distinct
from .smooth import Smoothed, _signs, window_s, with_plateaus

__all__ = ["BLEND_TURN", "GRID_MERGE", "GRID_MIN", "GRID_PER_BLEND", "GRID_POINTS", "GRID_ROUNDS", "JERK_CAP",
           "MAX_SETPOINTS", "SAFETY", "SMOOTH_GRID_ROUNDS", "SMOOTH_ROUNDS", "Schedule", "Span", "derivatives",
           "jerk_ratios", "mfp_arrival", "motion", "ratios", "sample", "schedule", "slow_overshooting_spans", "stops"]

SAFETY = 1.0 - 1e-6
"""The time law is given the limits times this factor (its constraints hold at its grid points;
the result is measured between them and, if need be, slowed down uniformly until every limit
holds: see :func:`_fix_ratio`)."""
MAX_SETPOINTS = 5_000_000
GRID_POINTS = 4000
"""Grid intervals of the time law over the whole path (uniform in s; the knots and the blends
are added to them)."""
GRID_MIN = 200
"""Grid intervals at least in one span between MFPs (task timing)."""
GRID_MERGE = 1e-9
"""Grid points closer than this fraction of the span are merged: an interval of 1e-14 beside a
knot let the law's s̈ swing there and the refinement chase it (correction_free: 5 % slower)."""
GRID_PER_BLEND = 4
"""Grid intervals across each blend that turns the path (:data:`BLEND_TURN`)."""
BLEND_TURN = 1e-4
"""A blend turns the path where its chords' slopes differ by more than this fraction of the
path's largest slope; the collinear AIFPs' blends (1e-8 and less) need no grid of their own."""
GRID_ROUNDS = 3
"""How many times the grid is cut finer where the law exceeds a limit between its points (the
vel/acc law alone, :func:`_optimal`)."""
SMOOTH_GRID_POINTS = 2000
"""Grid intervals of the law smoothed to the jerk over the whole path (:func:`_smooth_optimal`;
the vel/acc law's are :data:`GRID_POINTS`): its setpoints are measured between the grid points
anyway. Measured on the six examples and the three tasks of the tests against 4,000: durations
-0.2 %..+0.1 % (correction_free +1.3 %, 8.314 s -> 8.424 s), 40 % less time to compute them."""
SMOOTH_GRID_ROUNDS = 0
"""The same for the law smoothed to the jerk (:func:`_smooth_optimal`): its smoothing rounds cap it
where it exceeds anyway. Measured on the six examples: 0 rounds instead of 3 moves the durations by
-0.5 %..+1.3 % (mixed_rough 7.086 s -> 7.182 s, workcell_table 3.076 s -> 3.130 s, the rest within
0.1 %) and halves the time to compute them (paper example 0.87 s -> 0.45 s of CPU)."""
SMOOTH_ROUNDS = 3
"""How many times the law is capped where its smoothed form exceeds a limit."""
JERK_CAP = 2.0
"""The law starts held to |p‴|·ṡ³ ≤ JERK_CAP × each jerk limit (the path's own third derivative;
the other terms of the jerk are measured and capped where they bind). Measured with the window
rule of :func:`_window` (fastest, the tests' tasks and two examples): 1.0 gives the slow line
1.024 s, correction_free 8.744 s; 2.0 gives 0.978 s and 8.324 s; 3.0 0.986 s and 8.788 s (the
corner and workcell_table alike for all three)."""


@dataclass(frozen=True, eq=False)
class _Law:
    """A time-optimal law s(t): path parameter s at grid points and ṡ [1/s] there, with
    constant s̈ ``u`` [1/s²] between them (x = ṡ² linear in s), each interval's duration ``dt``
    and the grid points' times ``t`` [s]."""

    s: np.ndarray
    sd: np.ndarray
    u: np.ndarray = field(init=False)
    dt: np.ndarray = field(init=False)
    t: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        ds = np.diff(self.s)
        x = self.sd**2
        den = self.sd[:-1] + self.sd[1:]
        if np.any(den <= 0):
            raise ServoError("the time law stops the motion inside the path")
        dt = 2 * ds / den
        for name, value in (("u", (x[1:] - x[:-1]) / (2 * ds)), ("dt", dt),
                            ("t", np.concatenate([[0.0], np.cumsum(dt)]))):
            object.__setattr__(self, name, value)  # derived from s and sd, at construction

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
        in s there), for measuring the law between its grid points."""
        f = np.arange(per) / per
        ds = np.diff(self.s)
        s = (self.s[:-1, None] + f * ds[:, None]).ravel()
        x = (self.sd[:-1, None] ** 2 + 2 * self.u[:, None] * f * ds[:, None]).ravel()
        sdd = np.repeat(self.u, per)
        w = np.repeat(self.dt / per, per)
        return (np.append(s, self.s[-1]), np.sqrt(np.maximum(np.append(x, self.sd[-1] ** 2), 0.0)),
                np.append(sdd, 0.0), np.append(w, 0.0))


@dataclass(frozen=True, eq=False)
class Span:
    """One span of the schedule in turn: its law (None: wait at rest at the path parameter
    ``hold``) scaled to ``duration_s`` [s], and which span between MFPs it is part of (task
    timing; a span between MFPs with stopped corners has one Span a piece between them)."""

    law: _Law | None
    duration_s: float
    hold: float = 0.0
    mfp_span: int = 0


@dataclass(frozen=True, eq=False)
class Schedule:
    """The spans in order, the stretched spans (task timing), what limits the laws and where they
    would rather stop."""

    spans: tuple[Span, ...]
    stretches: tuple[Stretch, ...]
    limiting: ServoLimiting | FastestLimiting
    stop_at: tuple[int, ...] = ()
    """MFP knots the laws pass so slowly that the motion should stop there instead (``fastest``;
    :data:`STOP_BELOW`): the schedule is to be made again on the geometry stopped at them."""

    @property
    def duration_s(self) -> float:
        return sum(sp.duration_s for sp in self.spans)


# --------------------------------------------------------------------------- the motion and its limits


def derivatives(geom: Geometry, s: np.ndarray):
    """Θa (n, 5) [rad], Θ' (n, 5) [rad] and the 10 coordinates' (Θa, then Θ') first and second
    derivatives in s (n, 10) at the path parameters s: velocities are p'·ṡ, accelerations
    p''·ṡ² + p'·s̈ (the chain rule, exact for the links too)."""
    memo = geom.memo  # the time laws are measured again and again at the same s (a grid, its dense points)
    key = s.tobytes()
    if key not in memo:
        q, q1, q2 = geom.path.derivatives(s)
        th, l1, l2 = link_derivatives(q, q1, q2, robot=geom.robot)
        if len(memo) >= 8:
            memo.clear()
        memo[key] = (q, th, np.concatenate([q1, l1], axis=1), np.concatenate([q2, l2], axis=1))
    return memo[key]


def _rates(geom: Geometry, s, sd, sdd):
    """Θa, Θ' (n, 5) [rad] and the 10 coordinates' velocities (n, 10) [rad/s] and accelerations
    (n, 10) [rad/s²] at the path parameters s, ṡ [1/s], s̈ [1/s²]."""
    q, th, d1, d2 = derivatives(geom, s)
    v = d1 * sd[:, None]
    a = d2 * (sd * sd)[:, None]
    a += d1 * sdd[:, None]
    return q, th, v, a


def motion(geom: Geometry, s, sd, sdd):
    """Actuator and link positions, velocities and accelerations along the path."""
    q, th, v, a = _rates(geom, s, sd, sdd)
    return q, v[:, :5], a[:, :5], th, v[:, 5:], a[:, 5:]


def ratios(geom: Geometry, s, sd, sdd, limits: MotionLimits) -> np.ndarray:
    """|rate| / limit per point (n, 20), the columns :data:`CONSTRAINT_NAMES` (the quantities
    of :data:`~irb6_plan.limit_quantities.LIMIT_QUANTITIES` in turn, each axis 1..5)."""
    _, _, v, a = _rates(geom, s, sd, sdd)
    out = np.empty((len(s), len(CONSTRAINT_NAMES)))
    lim = np.empty(len(CONSTRAINT_NAMES))
    vel, acc = limits.velocity_array(), limits.acceleration_array()
    for dst, src, order in _BLOCKS:
        out[:, dst], lim[dst] = (v[:, src], vel[src]) if order == 1 else (a[:, src], acc[src])
    np.abs(out, out=out)
    out /= lim
    return out


def jerk_ratios(q: np.ndarray, th: np.ndarray, h: float, limits: MotionLimits) -> np.ndarray:
    """|jerk| / limit per setpoint (n, 10: motors, links), the jerk measured as a controller
    sees it: third differences of the positions q, th (n, 5) [rad] at the period h [s], the
    stream at rest before and after; each setpoint gets the larger of the two differences
    it is the middle of (an empty stream: (0, 10))."""
    n = len(q)
    if n == 0:
        return np.empty((0, 2 * AXES))
    pad = np.empty((n + 4, 2 * AXES))  # motors then links, each end held twice more
    for cols, x in ((slice(0, AXES), q), (slice(AXES, 2 * AXES), th)):
        pad[2:-2, cols], pad[:2, cols], pad[-2:, cols] = x, x[0], x[-1]
    j = np.diff(pad, 3, axis=0)  # (n + 1, 10)
    np.abs(j, out=j)
    j /= h**3
    j /= limits.jerk_array()
    return np.maximum(j[:-1], j[1:])


def _columns():
    """Each quantity's block of :func:`ratios`' columns (destination slice, source slice in the
    motors-then-links layout of velocity_array / acceleration_array, its order), and which
    columns are speeds and which accelerations: by each quantity's coordinate and order."""
    blocks, speeds, accelerations = [], [], []
    for k, q in enumerate(LIMIT_QUANTITIES):
        start = 0 if q.coordinate == "motor" else AXES
        blocks.append((slice(k * AXES, (k + 1) * AXES), slice(start, start + AXES), q.order))
        (speeds if q.order == 1 else accelerations).extend(range(k * AXES, (k + 1) * AXES))
    return tuple(blocks), np.array(speeds), np.array(accelerations)


_BLOCKS, _SPEEDS, _ACCELERATIONS = _columns()
"""The blocks of :func:`ratios`' columns, and which columns are speeds, and accelerations."""


def _slowdown(r: np.ndarray) -> np.ndarray:
    """Per point of the peak/limit ratios r (n, 20), the uniform slow-down c that brings it within
    every limit (speeds scale as 1/c, accelerations as 1/c²): max(speed ratios, √acceleration ratios)."""
    return np.maximum(r[:, _SPEEDS].max(axis=1), np.sqrt(r[:, _ACCELERATIONS].max(axis=1)))


def _fix_ratio(law: _Law, geom: Geometry, limits: MotionLimits) -> _Law:
    """Slow the law uniformly until no speed or acceleration limit is exceeded between its grid points."""
    for _ in range(4):
        s, sd, sdd, _ = law.dense(4)
        r = ratios(geom, s, sd, sdd, limits)
        c = max(float(r[:, _SPEEDS].max()), math.sqrt(float(r[:, _ACCELERATIONS].max())))
        if c <= 1.0:
            return law
        law = law.scaled(c * (1 + 1e-9))
    return law


def _limiting(law: _Law, geom: Geometry, limits: MotionLimits) -> tuple[str, float]:
    """The limit active for the longest time, and that fraction of the law's duration (where none
    is active, the one used most, with the fraction 0)."""
    s, sd, sdd, w = law.dense()
    r = ratios(geom, s, sd, sdd, limits)
    time = ((r >= ACTIVE) * w[:, None]).sum(axis=0)
    j = int(np.argmax(time)) if time.max() > 0 else int(np.argmax(r.max(axis=0)))
    return CONSTRAINT_NAMES[j], float(time[j] / law.duration) if law.duration > 0 else 0.0


# --------------------------------------------------------------------------- the time-optimal law


def _grid(geom: Geometry, a: int, b: int, points: int = GRID_POINTS) -> np.ndarray:
    """The grid from knot a to knot b: ``points`` intervals over the whole path (at least
    :data:`GRID_MIN` in any span), the knots, and :data:`GRID_PER_BLEND` intervals across each
    blend that turns the path (its curvature is where the limits bind)."""
    knots = geom.s[a:b + 1]
    sa, sb = float(knots[0]), float(knots[-1])
    n = max(GRID_MIN, math.ceil(points * (sb - sa) / (geom.s[-1] - geom.s[0])))
    d = geom.blends[a:b + 1]
    turn = np.linalg.norm(geom.path.turn[a:b + 1], axis=1)
    j = np.flatnonzero((d > 0) & (turn > BLEND_TURN * np.linalg.norm(geom.path.slope, axis=1).max()))
    across = (knots[j, None] + d[j, None] * (2 * np.arange(GRID_PER_BLEND + 1) / GRID_PER_BLEND - 1)).ravel()
    grid = distinct(np.linspace(sa, sb, n + 1), knots, across[(across > sa) & (across < sb)])
    gap = GRID_MERGE * (sb - sa)  # points closer than this are one (a knot beside a uniform point)
    keep = np.concatenate([[True], np.diff(grid) > gap])
    keep[-1] = True
    keep[:-1] &= grid[:-1] < sb - gap
    return grid[keep]


def _split(grid: np.ndarray, rows: np.ndarray, parts: int) -> np.ndarray:
    """The grid with intervals ``rows`` (and their neighbours) cut into ``parts`` pieces."""
    mark = np.zeros(len(grid) - 1, dtype=bool)
    for d in (-1, 0, 1):
        mark[np.clip(rows + d, 0, len(mark) - 1)] = True
    r = np.flatnonzero(mark)
    f = np.arange(1, parts) / parts
    new = (grid[r, None] + f * (grid[r + 1] - grid[r])[:, None]).ravel()
    return distinct(grid, new)


def _optimal(geom: Geometry, a: int, b: int, limits: MotionLimits, source: str, cap=None,
             grid: np.ndarray | None = None, rounds: int = GRID_ROUNDS) -> tuple[_Law, np.ndarray]:
    """The time-optimal law from rest at knot a to rest at knot b, and its grid (by default
    :func:`_grid`'s; ``cap``: a bound on ṡ² as a function of s, :func:`_topp`).

    The constraints hold at the grid points (:mod:`irb6_plan.servo.topp`); where the law,
    measured exactly between them, exceeds a limit, those grid intervals are cut in four and
    the problem solved again (``rounds`` times at most); what little may remain is
    removed by a uniform slow-down (:func:`_fix_ratio`)."""
    grid = _grid(geom, a, b) if grid is None else grid
    if not rounds:  # measured by its caller (the law smoothed to the jerk is, after smoothing)
        return _topp(geom, grid, limits, source, cap), grid
    per = 4
    for attempt in range(rounds + 1):
        law = _topp(geom, grid, limits, source, cap)
        s, sd, sdd, _ = law.dense(per)
        over = _slowdown(ratios(geom, s, sd, sdd, limits)) > 1.0
        if not over.any() or attempt == rounds:
            break
        grid = _split(grid, distinct(np.minimum(np.flatnonzero(over) // per, len(grid) - 2)), 4)
    return (_fix_ratio(law, geom, limits) if over.any() else law), grid


def _smooth_optimal(geom: Geometry, a: int, b: int, limits: MotionLimits, source: str,
                    h: float) -> tuple[Smoothed, int]:
    """The time-optimal law from knot a to knot b (:func:`_optimal`) smoothed to the jerk
    (:class:`~irb6_plan.servo.smooth.Smoothed`), and its grid size. The law is first held to
    ṡ² ≤ (JERK_CAP·J / |p‴|)^(2/3) (the jerk of the path's own third derivative, J each
    limit), then refined (:func:`_refined`) as it is and, where a cruise at every peak of ṡ
    promises to end sooner (:func:`_flat_pays`), with those cruises; the one that ends sooner
    once its setpoints' jerk is within the limits is kept."""
    cap = _jerk_cap(geom, limits)
    rise = window_s(limits)
    law, grid = _optimal(geom, a, b, limits, source, cap, _grid(geom, a, b, SMOOTH_GRID_POINTS), SMOOTH_GRID_ROUNDS)
    best = None
    for flat in (False, True) if _flat_pays(law, geom, limits, h, rise) else (False,):
        smooth, final_grid, c = _refined(geom, a, b, limits, source, h, (law, grid, cap), flat)
        if best is None or smooth.duration * c < best[0]:  # a jerk c³ over its limit costs c
            best = (smooth.duration * c, smooth, final_grid)
    return best[1], len(best[2])


def _refined(geom: Geometry, a: int, b: int, limits: MotionLimits, source: str, h: float, first, flat: bool):
    """The law ``first`` (the law, its grid, its cap on ṡ²) smoothed: ``flat``, with a cruise at
    every peak (:func:`~irb6_plan.servo.smooth.with_plateaus`) and sharp valley
    (:func:`_valley_cap`) of ṡ; averaged over its window (:func:`_window`); where the result,
    measured every period h [s], still exceeds a limit, capped there (:func:`_local_cap`) and
    made again, :data:`SMOOTH_ROUNDS` times at most; the speeds and accelerations then brought
    within the limits by a uniform slow-down. The law, its grid and the slow-down its jerk still
    needs (≥ 1; the setpoints get it: :func:`slow_overshooting_spans`)."""
    law, grid, cap = first
    rise = window_s(limits)
    for attempt in range(SMOOTH_ROUNDS + 1):
        if attempt:  # the grid of the first round is reused as it is (refining it each round cost 3x the time)
            law, grid = _optimal(geom, a, b, limits, source, cap, grid, 0)
        for _ in range(VALLEY_ROUNDS if flat else 0):
            valley = _valley_cap(with_plateaus(law, rise), geom, limits, h, rise)
            if valley is None:
                break
            cap = _both(cap, valley)
            law, grid = _optimal(geom, a, b, limits, source, cap, grid, 0)
        law = with_plateaus(law, rise) if flat else law
        smooth = Smoothed(law, _window(law, geom, limits, h, rise))
        cap, c = _local_cap(smooth, geom, limits, h, cap, last=attempt == SMOOTH_ROUNDS)
        if c <= 1.0 + LOCAL_TOL:
            break
    return _fix_ratio(smooth, geom, limits), grid, max(c, 1.0)


def _steps(law: _Law, geom: Geometry, limits: MotionLimits, h: float, rise: float) -> np.ndarray:
    """How much each coordinate's acceleration changes over ``rise`` [s] (n, 10), in jerk limits
    × ``rise``, sampled every period h [s] over the law, at rest before and after it."""
    s, sd, sdd = law.sample(np.arange(0.0, law.duration + h, h))
    k = max(int(round(rise / h)), 1)
    acc = np.zeros((len(s) + 2 * k, 2 * AXES))  # at rest k periods before and after
    acc[k:-k] = _rates(geom, s, sd, sdd)[3]
    return np.abs(acc[k:] - acc[:-k]) / (limits.jerk_array() * rise)


def _window(law: _Law, geom: Geometry, limits: MotionLimits, h: float, rise: float) -> float:
    """The moving average's window T_f [s] for the law: over any time ``rise`` [s] (the longest
    acceleration / jerk) each coordinate's acceleration changes by Δ_i at most (sampled every
    period h [s]); T_f = max_i Δ_i / J_i (J_i its jerk limit), at least one period. A law
    that swings an acceleration from −limit to +limit within ``rise`` gets 2·``rise`` (the
    worst case); with a cruise at every peak of ṡ (:func:`with_plateaus`) a law on a line
    steps by one limit at a time, and T_f = ``rise``. The setpoints are measured afterwards
    (:func:`_local_cap`, :func:`slow_overshooting_spans`): the window is not taken on trust."""
    return max(float(_steps(law, geom, limits, h, rise).max()) * rise, h)


def _flat_pays(law: _Law, geom: Geometry, limits: MotionLimits, h: float, rise: float) -> bool:
    """Whether the law with a cruise at every peak of ṡ (:func:`~irb6_plan.servo.smooth.with_plateaus`),
    averaged over its own window, ends sooner than the law averaged over its (:func:`_window`).
    One peak (a line from rest to rest) gains: T0 + 2·rise becomes about √(T0² + rise²) + rise;
    a law with many peaks and valleys (a curved path) loses, each peak's cruise costing time
    while its valleys keep the window long."""
    cut = with_plateaus(law, rise)
    if cut is law:
        return False
    return cut.duration + _window(cut, geom, limits, h, rise) < law.duration + _window(law, geom, limits, h, rise)


def stops(geom: Geometry, a: int, b: int) -> np.ndarray:
    """The knots strictly between knots a and b whose corner has no blend (the certificate removed
    it: :data:`~irb6_plan.servo.certificate.BLEND_FLOOR`): the motion stops there."""
    inner = np.arange(a + 1, b)
    return inner[geom.blends[inner] <= 0]


def _jerk_cap(geom: Geometry, limits: MotionLimits):
    """ṡ² ≤ (JERK_CAP·J / |p‴|)^(2/3) for each of the 10 coordinates p (links: p‴ by a central
    difference of their exact p''), as a function of s (evaluated at the grid's points)."""
    path = geom.path
    step = 1e-7 * (geom.s[-1] - geom.s[0])  # a central difference of the exact Θ''

    def link_second(x):
        return link_derivatives(*path.derivatives(x), robot=geom.robot)[2]

    seen: dict = {}  # the smoothing rounds ask again at the same grid

    def cap(s):
        key = s.tobytes()
        if key not in seen:
            seen.clear()
            seen[key] = bound(s)
        return seen[key]

    def bound(s):
        hi, lo = np.minimum(s + step, geom.s[-1]), np.maximum(s - step, geom.s[0])
        d3 = np.hstack([path(s, 3), (link_second(hi) - link_second(lo)) / (hi - lo)[:, None]])
        with np.errstate(divide="ignore"):
            return np.minimum(np.min((JERK_CAP * limits.jerk_array() / np.abs(d3)) ** (2 / 3), axis=1), _NO_BOUND)

    return cap


_NO_BOUND = 1e30
"""ṡ² [1/s²] standing for no bound in :func:`_bound_of_s` (finite, so that interpolating
next to it stays finite)."""


def _bound_of_s(s: np.ndarray, x: np.ndarray):
    """The bound x (n,) on ṡ² at the path parameters s (n,, non-decreasing) as a function of s,
    linear between them: at a repeated s the smallest x."""
    first = np.flatnonzero(np.concatenate([[True], s[1:] != s[:-1]]))  # s is sorted
    u = s[first]
    xs = np.minimum.reduceat(np.minimum(x, _NO_BOUND), first)
    return lambda grid: np.interp(grid, u, xs)


VALLEY_ROUNDS = 2
"""How many times the law is made again with a cruise at the valleys of ṡ that need one."""


def _valley_cap(law: _Law, geom: Geometry, limits: MotionLimits, h: float, rise: float):
    """The valleys of ṡ (slowing down, perhaps a cruise, speeding up) across which some
    coordinate's acceleration swings by more than one limit within ``rise`` [s]: a cap ṡ² ≤ the
    valley's [1/s²] over it and √x·rise/2 on each side (a cruise of ``rise`` at least, which the
    moving average then sees alone while it passes the valley); None if no valley needs it."""
    sg = _signs(law.u)
    nz = np.flatnonzero(sg)
    k = np.flatnonzero((sg[nz[:-1]] < 0) & (sg[nz[1:]] > 0))
    if not len(k):
        return None
    lo, hi = nz[k] + 1, nz[k + 1]
    d = _steps(law, geom, limits, h, rise)
    k_rise = max(int(round(rise / h)), 1)
    bad = (np.flatnonzero(d.max(axis=1) > 1.0 + 1e-6) - k_rise) * h  # the time the swing ends
    if not len(bad):
        return None
    near = np.array([np.any((bad >= law.t[a] - rise) & (bad <= law.t[b] + 2 * rise))
                     for a, b in zip(lo, hi, strict=True)])
    if not near.any():
        return None
    x = law.sd**2
    xv = np.array([x[a:b + 1].min() for a, b in zip(lo[near], hi[near], strict=True)])
    m = np.sqrt(xv) * rise * 0.55
    starts, ends = law.s[lo[near]] - m, law.s[hi[near]] + m

    def cap(grid):
        out = np.full(len(grid), _NO_BOUND)
        for a, b, v in zip(starts, ends, xv, strict=True):
            sel = (grid >= a) & (grid <= b)
            out[sel] = np.minimum(out[sel], v)
        return out

    return cap


def _both(cap, other):
    """The smaller of two caps on ṡ² (functions of s; ``cap`` may be None)."""
    return other if cap is None else (lambda grid: np.minimum(cap(grid), other(grid)))


LOCAL_TOL = 1e-3
"""The smoothed law is capped locally (:func:`_local_cap`) where it exceeds a limit by more than this
fraction; less is left to the uniform slow-downs (:func:`_fix_ratio`, and on the setpoints
:func:`slow_overshooting_spans`), which cost at most that fraction of the duration."""


def _local_cap(smooth: Smoothed, geom: Geometry, limits: MotionLimits, h: float, cap, last: bool = False):
    """Where the smoothed law, sampled every h [s], uses more than a limit (c > 1: speeds / c,
    accelerations / c², jerks / c³ bring it back), the law's ṡ² over the window that was
    averaged there, divided by c² and a margin: the new cap (a function of s; the old one if no
    limit is exceeded by more than :data:`LOCAL_TOL`, or if ``last``), and the largest c."""
    t = np.arange(0.0, smooth.duration + h, h)
    s, sd, sdd = smooth.sample(t)
    q, th = derivatives(geom, s)[:2]
    c = np.maximum(_slowdown(ratios(geom, s, sd, sdd, limits)), np.cbrt(jerk_ratios(q, th, h, limits).max(axis=1)))
    worst = float(c.max())
    if last or not worst > 1.0 + LOCAL_TOL:
        return cap, worst
    w = max(int(round(smooth.tf / h)) + 1, 1)
    reach = np.lib.stride_tricks.sliding_window_view(np.concatenate([c, np.ones(w)]), w).max(axis=1)[:len(t)]
    sb, sdb, _ = smooth.base.sample(t)  # the base law over [t, t + tf] is averaged into c's samples there
    inside = (t > 0) & (t < smooth.base.duration)  # at rest outside: nothing to cap
    sb, sdb, reach = sb[inside], sdb[inside], reach[inside]
    own = _bound_of_s(sb, np.where(reach > 1.0, sdb**2 / (reach * 1.02) ** 2, np.inf))

    def new_cap(grid):
        return own(grid) if cap is None else np.minimum(own(grid), cap(grid))

    return new_cap, worst


def _topp(geom: Geometry, grid_s: np.ndarray, limits: MotionLimits, source: str, cap=None) -> _Law:
    """The reachability analysis from rest to rest on the grid ``grid_s`` of the path parameter,
    under the 10 coordinates' speed and acceleration limits (times :data:`SAFETY`) and, if
    given, ṡ² ≤ ``cap(s)`` [1/s²]."""
    ds = np.diff(grid_s)
    _, _, d1, d2 = derivatives(geom, grid_s)
    vel, acc = SAFETY * limits.velocity_array(), SAFETY * limits.acceleration_array()
    with np.errstate(divide="ignore"):
        x_max = np.min(vel**2 / (d1 * d1), axis=1)
    if cap is not None:
        x_max = np.minimum(x_max, cap(grid_s))
    c, e = topp.interval_rows(d1, d2, ds)
    x = topp.reachability(c, e, np.tile(acc, 2), x_max, ds)
    sd = np.sqrt(x)
    if not np.all(np.isfinite(sd)) or np.any(sd[1:-2] + sd[2:-1] <= 0):
        raise ServoError(f"{source}: no time law along the path (path parameter {grid_s[0]:.6f}.."
                         f"{grid_s[-1]:.6f}): the motion stops inside it")
    return _Law(grid_s, sd)


# --------------------------------------------------------------------------- the schedule


def _ceil_period(d: float, h: float) -> float:
    """The duration d [s] rounded up to a whole number of periods h [s]."""
    return math.ceil(d / h - 1e-9) * h


STOP_BELOW = 0.25
"""``fastest`` timing stops at an MFP that its law passes slower than this fraction of the lower
of the two neighbouring spans' peak speeds: a corner taken that slowly costs more than a stop (the
moving average sees the swing of the law's acceleration through it; from rest to rest each side
costs one window). Measured on the corner task of the tests (two lines at 90°, the MFP passed at
0.14 of the peaks): 1.95 s passed, 1.61 s stopped."""


def _slow_mfps(law: Smoothed, geom: Geometry, a: int, b: int) -> list[int]:
    """The MFP knots strictly between knots a and b that ``law`` passes slower than
    :data:`STOP_BELOW` of the peak speeds on either side (up to the neighbouring MFPs)."""
    base = law.base
    knots = [int(k) for k in geom.mfp if a <= k <= b]
    ends = sorted({a, *knots, b})
    if len(ends) < 3:
        return []
    at = np.interp(geom.s[ends], base.s, base.sd)
    peak = [float(base.sd[(base.s >= geom.s[p]) & (base.s <= geom.s[q])].max(initial=0.0))
            for p, q in zip(ends[:-1], ends[1:], strict=True)]
    return [ends[i] for i in range(1, len(ends) - 1) if at[i] < STOP_BELOW * min(peak[i - 1], peak[i])]


def _pieces(geom: Geometry, a: int, b: int, lim: MotionLimits, source: str, h: float):
    """The time-optimal laws from knot a to knot b, one from rest to rest between each two stopped
    corners (:func:`stops`), each smoothed on its own (:func:`_smooth_optimal`): the laws, their
    grid sizes in all, the limit active longest over them with that fraction of their time, and
    the MFPs they pass too slowly (:func:`_slow_mfps`)."""
    ends = [a, *stops(geom, a, b).tolist(), b]
    laws, grids, best, slow = [], 0, ("", -1.0), []
    for pa, pb in zip(ends[:-1], ends[1:], strict=False):
        law, grid = _smooth_optimal(geom, pa, pb, lim, source, h)
        slow += _slow_mfps(law, geom, pa, pb)
        name, frac = _limiting(law, geom, lim)
        laws.append(law)
        grids += grid
        if frac * law.duration > best[1]:
            best = (name, frac * law.duration)
    total = sum(law.duration for law in laws)
    return laws, grids, (best[0], best[1] / total if total else 0.0), tuple(slow)


def schedule(geom: Geometry, lim: MotionLimits, h: float, timing: str, mfp_t: np.ndarray, source: str) -> Schedule:
    """The laws in order, the stretched spans and the limiting constraint: ``"fastest"`` one law
    over the whole path; ``"task"`` laws for each span between MFPs at its task duration, or
    stretched to its shortest (rounded up to the period h [s]) where the motors cannot make it.
    A path with stopped corners has one law (one :class:`Span`) from rest to rest between each
    two of them (:func:`_pieces`), each slowed on its own where its setpoints need it."""
    if timing == "fastest":
        laws, grids, (name, frac), slow = _pieces(geom, 0, len(geom.s) - 1, lim, source, h)
        total = sum(law.duration for law in laws)
        return Schedule(tuple(Span(law, _ceil_period(law.duration, h)) for law in laws), (),
                        FastestLimiting(name, frac, total, grids), slow)
    spans, stretches, best, grids = [], [], ("", -1.0), 0
    for i in range(len(mfp_t) - 1):
        a, b = int(geom.mfp[i]), int(geom.mfp[i + 1])
        wanted = float(mfp_t[i + 1] - mfp_t[i])
        if b <= a:  # the two MFPs share their actuator coordinates: wait there
            spans.append(Span(None, wanted, float(geom.s[a]), i))
            continue
        laws, grid, (name, frac), _ = _pieces(geom, a, b, lim, source, h)  # every MFP a stop already
        grids += grid
        shortest = sum(law.duration for law in laws)
        if shortest <= wanted:  # each piece slowed alike to the task's duration
            spans += [Span(law, law.duration * wanted / shortest, 0.0, i) for law in laws]
        else:
            parts = [Span(law, _ceil_period(law.duration, h), 0.0, i) for law in laws]
            spans += parts
            stretches.append(Stretch(i, (i, i + 1), wanted, sum(p.duration_s for p in parts), shortest, name))
        if frac * shortest > best[1]:
            best = (name, frac * shortest)
    total = sum(sp.duration_s for sp in spans)
    return Schedule(tuple(spans), tuple(stretches), ServoLimiting(best[0], best[1] / total if total else 0.0, grids))


def sample(plan: Schedule, geom: Geometry, h: float, source: str):
    """The setpoint times tk [s from the first MFP] at the period h [s] and the path parameter
    s, ṡ, s̈ there, each span's time law (scaled to its duration) or rest in turn; the last
    setpoint at the end of the path, at rest, one more period held where the laws' total is
    not a whole number of periods. Raises ServoError above :data:`MAX_SETPOINTS`."""
    total = plan.duration_s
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
    for span in plan.spans:
        sel = (tk >= start - 1e-12) & ~filled
        if span.law is None:  # wait at rest
            s[sel] = span.hold
        else:
            ss, ssd, ssdd = span.law.scaled(span.duration_s / span.law.duration).sample(tk[sel] - start)
            s[sel], sd[sel], sdd[sel] = ss, ssd, ssdd
        filled |= sel & (tk <= start + span.duration_s + 1e-12)
        start += span.duration_s
    s[-1], sd[-1], sdd[-1] = geom.s[-1], 0.0, 0.0
    return tk, s, sd, sdd


def slow_overshooting_spans(plan: Schedule, r: np.ndarray, tk, h: float, timing: str,
                            mfp_t: np.ndarray, rj: np.ndarray | None = None) -> Schedule | None:
    """The setpoints themselves within every limit: a span whose law, sampled at tk, uses more
    than its limits (its setpoints' peak/limit ratios r (n, 20), :func:`ratios`; between the
    points measured in _fix_ratio) is slowed by that factor (its duration rounded up to the
    period). The new schedule, with task timing the span between MFPs that holds a span so
    slowed listed as a stretch ("between-grid peak"); None if no span overshoots. ``rj`` (n, 10):
    the setpoints' jerk ratios (:func:`jerk_ratios`; a motion slowed by c has jerks / c³)."""
    over = _slowdown(r) if rj is None else np.maximum(_slowdown(r), np.cbrt(rj.max(axis=1)))
    if not over.max() > 1.0:
        return None
    span = np.clip(np.searchsorted(np.cumsum([sp.duration_s for sp in plan.spans]), tk, side="left"), 0,
                   len(plan.spans) - 1)
    slowed = list(plan.spans)
    overshooting = [int(k) for k in distinct(span[over > 1.0])]
    for k in overshooting:
        c = float(over[span == k].max()) * (1 + 1e-6)
        slowed[k] = dataclasses.replace(slowed[k], duration_s=_ceil_period(slowed[k].duration_s * c, h))

    def span_s(i):  # the duration [s] of the span i between MFPs, all its pieces
        return sum(sp.duration_s for sp in slowed if sp.mfp_span == i)

    hit = {slowed[k].mfp_span for k in overshooting}
    stretches = tuple(dataclasses.replace(st, duration_s=span_s(st.span)) if st.span in hit
                      else st for st in plan.stretches)
    if timing == "task":
        listed = {st.span for st in stretches}
        stretches += tuple(Stretch(i, (i, i + 1), float(mfp_t[i + 1] - mfp_t[i]), span_s(i), span_s(i),
                                   "between-grid peak") for i in sorted(hit - listed))
    return dataclasses.replace(plan, spans=tuple(slowed), stretches=stretches)


def mfp_arrival(plan: Schedule, geom: Geometry, t0: float, timing: str) -> list[float]:
    """When the setpoint stream reaches each MFP [s] (task timing: their T or stretched; fastest:
    passed on the way, in the piece that holds it)."""
    out = [t0]
    if timing == "fastest":
        start, mfp_s, done = t0, geom.s[geom.mfp], 1
        for span in plan.spans:
            law = span.law
            inside = mfp_s[done:] <= law.base.s[-1] + 1e-15
            n = int(np.sum(np.cumprod(inside)))
            if n:
                out += (start + law.time_at(mfp_s[done:done + n]) * (span.duration_s / law.duration)).tolist()
                done += n
            start += span.duration_s
        out[-1] = start
        return out
    for i in range(len(geom.mfp) - 1):
        out.append(out[-1] + sum(sp.duration_s for sp in plan.spans if sp.mfp_span == i))
    return out
