"""The servo stage's time law on PLAN2's own path, checked against independent arithmetic and
against toppra (the TOPP-RA library, kept as the oracle in the test extra).

- the blended path: through its MFP knots, cutting the other corners by what it says, its
  closed-form derivatives against finite differences, its acceleration-order derivative
  continuous, no third derivative where evenly spaced knots turn alike;
- the time-optimal law (vel/acc only) against toppra on the same path at the same fine grid
  (>= 4,000 points), and on line tasks against a bound by hand: each straight segment from
  rest to rest, each axis alone, at its speed and acceleration limits;
- the jerk: the written stream's third differences at the servo period within the limits, its
  acceleration continuous and zero at both ends.

Tolerances: the time laws agree with toppra to 0.5 % of the duration (the target); the finite
differences of the CSV to 1e-6 of a limit (its %.17g rounding, as tests/test_servo.py says).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from irb6_plan.actuators import link_derivatives
from irb6_plan.params import CONTROLLER_LIMITS
from irb6_plan.servo import certificate, timelaw
from irb6_plan.servo.path import BlendedPath, widest_blends
from irb6_plan.servo.smooth import Smoothed, with_plateaus
from irb6_plan.setpoints_io import read_setpoints
from irb6_plan.task_io import load_task
from irb6_plan.trajectory_io import read_csv

DATA = Path(__file__).parent / "data"
TASKS = {name: DATA / f"servo_{name}.toml" for name in ("corner", "line_slow", "arc")}
LINE_TASKS = ("corner", "line_slow")
FD_TOL = 1e-6
TOPPRA_RTOL = 0.005


@pytest.fixture(scope="module")
def planned():
    """The three tasks planned, with their certified geometry (planned once per module)."""
    from irb6_plan.plan2 import plan

    out = {}
    for name, path in TASKS.items():
        traj = plan(load_task(path))
        tube = certificate.Tube(traj)
        out[name] = traj, certificate.certify_geometry(certificate.geometry(traj), tube, traj.task.tool, name)
    return out


# ---------------------------------------------------------------------------- the path


def test_blended_path_passes_its_through_knots_with_exact_derivatives(rng):
    s = np.cumsum(np.r_[0.0, rng.uniform(0.5, 1.5, 8)])
    s /= s[-1]
    q = rng.normal(size=(9, 5))
    through = np.zeros(9, dtype=bool)
    through[[0, 4, 8]] = True
    path = BlendedPath(s, q, widest_blends(s, through), through)
    np.testing.assert_allclose(path(s[through]), q[through], rtol=0, atol=1e-12)
    x = np.linspace(0.0, 1.0, 200_001)
    h = x[1] - x[0]
    for nu in (0, 1):  # q' and q'' against central differences of q and q' (smooth everywhere)
        f, df = path(x, nu), path(x, nu + 1)
        fd = (f[2:] - f[:-2]) / (2 * h)
        assert np.abs(fd - df[1:-1]).max() <= 1e-4 * np.abs(df).max()
    # q'' is continuous (C2): its steps between neighbours are those of a bounded q'''.
    assert np.abs(np.diff(path(x, 2), axis=0)).max() <= 1.01 * h * np.abs(path(x, 3)).max()
    # q''' against differences of q'' away from where it steps (a blend's ends and its knot).
    d = path.blend
    steps = np.concatenate([s, s - d, s + d])
    away = np.min(np.abs(x[1:-1, None] - steps[None, :]), axis=1) > 3 * h
    f, df = path(x, 2), path(x, 3)
    fd = (f[2:] - f[:-2]) / (2 * h)
    assert np.abs(fd - df[1:-1])[away].max() <= 1e-4 * np.abs(df).max()


def test_a_cut_corner_misses_its_knot_by_a_sixth_of_turn_times_half_width(rng):
    s = np.array([0.0, 0.4, 1.0])
    q = rng.normal(size=(3, 5))
    d = 0.1
    path = BlendedPath(s, q, np.array([0.0, d, 0.0]))
    turn = (q[2] - q[1]) / 0.6 - (q[1] - q[0]) / 0.4
    np.testing.assert_allclose(path(s[1:2])[0] - q[1], turn * d / 6, rtol=0, atol=1e-12)


def test_evenly_spaced_equal_turns_make_no_third_derivative():
    """Knots evenly spaced along a curve that turns alike at each (a parabola): the cut blends'
    curvatures sum to a constant between the first and last blends, q''' = 0 there."""
    k = np.arange(11.0)
    s = k / 10
    q = np.outer(k * k, [1.0, -2.0, 0.5, 0.0, 3.0]) * 1e-2
    path = BlendedPath(s, q, widest_blends(s))
    x = np.linspace(0.2, 0.8, 601)
    turn = np.linalg.norm(path.turn[1])
    assert np.abs(path(x, 3)).max() <= 1e-9 * turn / 0.1**2
    np.testing.assert_allclose(path(x, 2), np.broadcast_to(path.turn[1] / 0.1, (len(x), 5)), rtol=1e-9, atol=0)


def test_blended_path_is_the_polyline_outside_its_blends(rng):
    s = np.array([0.0, 0.3, 0.5, 1.0])
    q = rng.normal(size=(4, 5))
    blend = np.array([0.0, 0.05, 0.05, 0.0])
    path = BlendedPath(s, q, blend)
    x = np.array([0.1, 0.2, 0.4, 0.7, 0.9])
    k = np.searchsorted(s, x) - 1
    chord = q[k] + (x - s[k])[:, None] * (q[k + 1] - q[k]) / (s[k + 1] - s[k])[:, None]
    np.testing.assert_allclose(path(x), chord, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- the law against toppra


def _toppra_duration(geom, sa, sb, grid, limits=CONTROLLER_LIMITS):
    """toppra's time-optimal duration [s] from rest to rest on the path's s in [sa, sb], at the
    grid points ``grid``, its path built from the path's q, q', q'' and the link map."""
    toppra = pytest.importorskip("toppra")
    import toppra.algorithm as ta
    import toppra.constraint as tc
    from toppra.interpolator import AbstractGeometricPath

    length = sb - sa

    class Path10(AbstractGeometricPath):
        dof = 10
        path_interval = np.array([0.0, 1.0])

        def __call__(self, sigma, order=0):
            x = sa + np.atleast_1d(sigma) * length
            p = geom.path
            q, q1, q2 = p(x), p(x, 1) * length, p(x, 2) * length**2
            th, l1, l2 = link_derivatives(q, q1, q2, robot=geom.robot)
            return [np.hstack([q, th]), np.hstack([q1, l1]), np.hstack([q2, l2])][order]

    assert toppra  # the library itself, imported above
    sigma = (grid - sa) / length
    inst = ta.TOPPRA([tc.JointVelocityConstraint(limits.velocity_array()),
                      tc.JointAccelerationConstraint(limits.acceleration_array())],
                     Path10(), gridpoints=sigma, solver_wrapper="seidel")
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    return float(np.sum(2 * np.diff(sigma) / (sd[:-1] + sd[1:])))


def _own_law(geom, limits=CONTROLLER_LIMITS):
    """The package's vel/acc law over the whole path (no jerk filter) and its final grid."""
    law, grid = timelaw._optimal(geom, 0, len(geom.s) - 1, limits, "test")
    assert len(grid) >= timelaw.GRID_POINTS
    return law, grid


@pytest.mark.parametrize("name", ["line_slow", "arc"])
def test_the_time_law_is_toppras_on_the_same_path(planned, name):
    """A line and an arc, on the law's own grid (at least GRID_POINTS = 4,000 intervals): toppra's
    per-point loop is what the test costs (about 0.4 s a task here; the corner's 12,000 points
    take 1.3 s, and agree to 0.13 %)."""
    _, geom = planned[name]
    law, grid = _own_law(geom)
    theirs = _toppra_duration(geom, grid[0], grid[-1], grid)
    assert law.duration <= (1 + TOPPRA_RTOL) * theirs
    assert law.duration >= (1 - TOPPRA_RTOL) * theirs


ALL_EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))


@pytest.mark.parametrize("example", ALL_EXAMPLES + [TASKS["corner"]], ids=lambda p: p.stem)
def test_every_examples_time_law_is_toppras(example):
    """toppra is the oracle of the package's own TOPP-RA: on every shipped example (and the
    corner), with the task's own limits, on the law's own grid (at least 4,000 intervals), the
    durations agree within 0.5 %."""
    from irb6_plan.plan2 import plan

    task = load_task(example)
    traj = plan(task)
    geom = certificate.certify_geometry(certificate.geometry(traj), certificate.Tube(traj), task.tool, example.stem)
    law, grid = _own_law(geom, task.limits)
    theirs = _toppra_duration(geom, grid[0], grid[-1], grid, task.limits)
    assert abs(law.duration - theirs) <= TOPPRA_RTOL * theirs, (law.duration, theirs)


def _rest_to_rest_s(travel, vmax, amax):
    """The shortest rest-to-rest time [s] over ``travel`` at speed vmax and acceleration amax:
    a trapezoid, or a triangle where the speed is not reached."""
    travel = np.abs(travel)
    tri = 2 * np.sqrt(travel / amax)
    return np.where(travel >= vmax**2 / amax, travel / vmax + vmax / amax, tri)


def _line_bound_s(traj, limits=CONTROLLER_LIMITS):
    """Each straight segment from rest to rest, each axis alone, on the exact line (the plan's
    fulcrums, on it to DP): per segment and axis the trapezoid time of the axis's travel (its
    total variation along the segment), motors and links; the slowest axis; summed."""
    rows = np.flatnonzero(np.asarray(traj.kind) == "MFP")
    act = np.asarray(traj.actuator_rad)
    link = np.asarray(traj.link_rad)
    total = 0.0
    for a, b in zip(rows[:-1], rows[1:], strict=True):
        t_m = _rest_to_rest_s(np.abs(np.diff(act[a:b + 1], axis=0)).sum(0), np.array(limits.motor_velocity_rad_s),
                              np.array(limits.motor_acceleration_rad_s2))
        t_l = _rest_to_rest_s(np.abs(np.diff(link[a:b + 1], axis=0)).sum(0), np.array(limits.link_velocity_rad_s),
                              np.array(limits.link_acceleration_rad_s2))
        total += float(max(t_m.max(), t_l.max()))
    return total


@pytest.mark.parametrize("name", LINE_TASKS)
def test_fastest_on_a_line_task_is_near_the_rest_to_rest_bound(planned, name):
    """The setpoints ``fastest`` writes (smooth to the jerk, in the tube) take at most 1.10 x the
    bound that stops at every MFP and lets each axis move alone at its speed and acceleration
    limits (measured: the slow line 1.060, the corner 1.097)."""
    from irb6_plan.servo import servo

    traj, _ = planned[name]
    stream = servo(traj, timing="fastest")
    duration = float(stream.t_s[-1] - stream.t_s[0])
    bound = _line_bound_s(traj)
    assert duration <= 1.10 * bound, (duration, bound)


def test_fastest_says_where_it_stops_and_is_at_rest_there(planned):
    """The corner's MFP is passed so slowly that ``fastest`` stops there: the summary names it
    (``stopped_at_mfps``, printed as MFP 2), and the written stream is at rest when it reaches
    it (every motor's velocity column within 1e-9 rad/s at the setpoint of its arrival time)."""
    from irb6_plan.report import format_servo_summary
    from irb6_plan.servo import servo

    traj, _ = planned["corner"]
    stream = servo(traj, timing="fastest")
    assert stream.summary.stopped_at_mfps == (1,)
    k = int(np.argmin(np.abs(stream.t_s - stream.t_s[0] - stream.summary.mfp_times_s[1])))
    assert np.abs(stream.actuator_velocity_rad_s[k]).max() < 1e-9
    assert "stops: at rest at MFP 2 (" in format_servo_summary(stream.summary)


# ---------------------------------------------------------------------------- the jerk filter


def test_the_moving_average_makes_the_acceleration_continuous():
    """A bang-bang law s(t) filtered over tf: s̈ continuous, zero at both ends, s⃛ within
    the steps of s̈ over tf; the motion takes tf longer and ends where the law does."""
    s = np.linspace(0.0, 1.0, 401)
    sd = np.sqrt(np.minimum(s, 1 - s) * 2.0)  # s̈ = ±1: ṡ² = 2·s up, 2·(1 − s) down
    base = timelaw._Law(s, sd)
    tf = 0.1
    sm = Smoothed(base, tf)
    assert sm.duration == pytest.approx(base.duration + tf, rel=1e-12)
    t = np.linspace(0.0, sm.duration, 20_001)
    ss, v, a = sm.sample(t)
    assert ss[0] == 0.0 and ss[-1] == pytest.approx(1.0, abs=1e-12) and np.all(np.diff(ss) >= -1e-15)
    assert abs(a[0]) < 1e-9 and abs(a[-1]) < 1e-9 and abs(v[0]) < 1e-12 and abs(v[-1]) < 1e-9
    dt = t[1] - t[0]
    assert np.abs(np.diff(a)).max() <= (2.0 / tf) * dt * 1.01  # |s⃛| <= (max s̈ − min s̈) / tf
    np.testing.assert_allclose(np.gradient(ss, dt)[5:-5], v[5:-5], rtol=0, atol=1e-6)


def test_a_cruise_at_the_peak_halves_the_window_of_a_bang_bang_law():
    """s from 0 to 1 at s̈ = ±1 takes T0 = 2; cut flat to cruise for tf at its peak it takes
    √(T0² + tf²) (the cruise speed v solves v² + tf·v − 1 = 0), and averaged over tf alone
    its s⃛ stays within 1/tf (one step of s̈ at a time), half the 2/tf of the peak left sharp."""
    s = np.linspace(0.0, 1.0, 401)
    base = timelaw._Law(s, np.sqrt(np.minimum(s, 1 - s) * 2.0))
    tf = 0.1
    cut = with_plateaus(base, tf)
    # to 1e-6: the cut cruises 1e-6 longer than asked, so that rounding never leaves it short
    assert cut.duration == pytest.approx(math.sqrt(4.0 + tf * tf), rel=1e-6)
    v = (-tf + math.sqrt(tf * tf + 4.0)) / 2
    assert cut.sd.max() == pytest.approx(v, rel=1e-6)
    sm = Smoothed(cut, tf)
    t = np.linspace(0.0, sm.duration, 40_001)
    assert np.abs(sm.jerk(t)).max() <= (1.0 / tf) * (1 + 1e-9)
    assert np.abs(Smoothed(base, tf).jerk(t)).max() == pytest.approx(2.0 / tf, rel=1e-9)


def _third_differences(x, h):
    pad = np.vstack([x[:1], x[:1], x, x[-1:], x[-1:]])
    return np.diff(pad, 3, axis=0) / h**3


def _stream_checks(csv, limits=CONTROLLER_LIMITS):
    cols = read_csv(csv)
    t = cols["t_s"]
    h = float(t[1] - t[0])
    act = np.deg2rad(np.stack([cols[f"act{i}_deg"] for i in range(1, 6)], -1))
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    acc = np.stack([cols[f"acc{i}_deg_s2"] for i in range(1, 6)], -1)
    assert np.all(acc[0] == 0.0) and np.all(np.abs(acc[-1]) <= 1e-9)
    peaks = dataclasses.asdict(read_setpoints(csv).summary.peak_jerk_ratio)
    for x, jmax, coordinate in ((act, limits.jerk_array()[:5], "motor"), (link, limits.jerk_array()[5:], "link")):
        j = np.abs(_third_differences(x, h))
        assert np.all(j <= np.array(jmax) * (1 + FD_TOL)), j.max(0) / jmax
        # the summary's jerk peaks are these third differences' (to the CSV's rounding)
        said = np.array([peaks[f"{coordinate}{i}_jerk"] for i in range(1, 6)])
        np.testing.assert_allclose(said, j.max(0) / jmax, rtol=0, atol=FD_TOL)
    # No acceleration step at the servo period: the second differences of the positions (the
    # acceleration a controller sees) change by at most jerk limit x period between setpoints,
    # which is the third-difference bound above, restated on the accelerations.
    for x, jmax in ((act, limits.jerk_array()[:5]), (link, limits.jerk_array()[5:])):
        a2 = np.diff(np.vstack([x[:1], x, x[-1:]]), 2, axis=0) / h**2
        assert np.all(np.abs(np.diff(a2, axis=0)) <= np.array(jmax) * h * (1 + FD_TOL))
    return float(t[-1] - t[0])


@pytest.mark.parametrize("name", list(TASKS))
def test_the_written_stream_is_smooth_to_the_jerk(tmp_path, name):
    from irb6_plan.cli import main
    from irb6_plan.report import format_servo_summary

    out = tmp_path / "sp.csv"
    assert main(["servo", str(TASKS[name]), "-o", str(out), "--timing", "fastest", "-q"]) == 0
    _stream_checks(out)
    peaks = dataclasses.asdict(read_setpoints(out).summary.peak_jerk_ratio)
    line = next(x for x in format_servo_summary(read_setpoints(out).summary).splitlines() if "jerk limit" in x)
    for kind in ("motor", "link"):  # each quantity's largest use, named by its axis
        axis = max((k for k in peaks if k.startswith(kind)), key=peaks.get)
        assert f"{kind} jerk {peaks[axis]:.4f} ({axis.replace('_', ' ')})" in line, line


def test_the_rest_to_rest_bound_by_hand():
    """The helper's trapezoid and triangle: 1 rad at 1 rad/s and 1 rad/s² takes 2 s; 0.25 rad 1 s."""
    np.testing.assert_allclose(_rest_to_rest_s(np.array([1.0, 0.25, 4.0]), 1.0, 1.0), [2.0, 1.0, 5.0])
    assert math.isclose(float(_rest_to_rest_s(np.array(2.0), 2.0, 1.0)), 2 * math.sqrt(2))


EXAMPLES = [Path(__file__).parent.parent / "examples" / f"{name}.toml"
            for name in ("correction_free", "spherical_accurate")]
"""Two examples (each CLI run costs seconds): one that stops at corners beside its working-space
corrections, one whose corners are all blended."""


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_an_example_streams_smooth_to_the_jerk(tmp_path, example):
    """An example's servo stream (task timing, the default): acceleration zero at both ends,
    no step at the period, jerk within the limits, by differences of the written CSV."""
    from irb6_plan.cli import main

    out = tmp_path / "sp.csv"
    assert main(["servo", str(example), "-o", str(out), "-q"]) == 0
    _stream_checks(out, load_task(example).limits)


def test_jerk_ratios_by_hand_and_of_an_empty_stream():
    """Third differences of a stream at rest before and after: a step d of motor 1 at the third
    of three setpoints gives |Δ³| = 0, d, 2d, d between the padded points, so each setpoint's
    larger neighbour: d, 2d, 2d (over h³ and the motor's jerk limit); nothing else moves."""
    from helpers import assert_agree

    h, d = 0.002, 1e-3
    q, th = np.zeros((3, 5)), np.zeros((3, 5))
    q[2, 0] = d
    r = timelaw.jerk_ratios(q, th, h, CONTROLLER_LIMITS)
    want = np.zeros((3, 10))
    want[:, 0] = np.array([d, 2 * d, 2 * d]) / h**3 / CONTROLLER_LIMITS.jerk_array()[0]
    assert_agree(r, want, "a step of motor 1")
    assert timelaw.jerk_ratios(q[:0], th[:0], h, CONTROLLER_LIMITS).shape == (0, 10)
