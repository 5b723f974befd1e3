"""Servo setpoints within the motors' and links' limits, checked from the written files with
independent arithmetic.

Speeds and accelerations are checked by finite differences of the written setpoints: a
difference quotient of a motion is the mean of its derivative over the step, so it stays within
a limit the continuous motion keeps. The tolerance, 1e-6 of the limit, covers the rounding of
the CSV's %.17g numbers (positions up to 3e4 deg: 1e-11 deg, over a 2 ms step squared 3e-6
deg/s², against limits of 401 deg/s² and more) and nothing else.
"""

import dataclasses
import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from helpers import KERNEL_ATOL, PAPER_PATH, PAPER_TEXT, assert_agree

from irb6_plan import IRB6, Tool, forward_kinematics
from irb6_plan.params import CONTROLLER_LIMITS
from irb6_plan.rotations import matrix_to_euler_zyz
from irb6_plan.servo.smooth import window_s
from irb6_plan.task_io import parse_task, task_to_toml
from irb6_plan.trajectory_io import read_csv

ROOT = Path(__file__).parent.parent
HEADER = ("t_s,act1_deg,act2_deg,act3_deg,act4_deg,act5_deg,vel1_deg_s,vel2_deg_s,vel3_deg_s,vel4_deg_s,"
          "vel5_deg_s,acc1_deg_s2,acc2_deg_s2,acc3_deg_s2,acc4_deg_s2,acc5_deg_s2,link1_deg,link2_deg,"
          "link3_deg,link4_deg,link5_deg,x_m,y_m,z_m")
FD_TOL = 1e-6
TOOL = Tool(0.0, 0.16)


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def pose(link_deg, tool=TOOL):
    T = forward_kinematics(np.deg2rad(link_deg), tool)
    return T[:3, 3].tolist(), np.rad2deg(matrix_to_euler_zyz(T[:3, :3])).tolist()


def task_text(links_deg, times, shape, dp=0.0002, kind="rough", dt=0.01, extra=""):
    lines = ["[tool]", "l6 = 0.0", "lambda6 = 0.16", "", "[generation]", f'kind = "{kind}"', f"DP = {dp!r}",
             "DF = 60.0", "DFW = 2.0", ""]
    for i, (th, t) in enumerate(zip(links_deg, times, strict=True)):
        p, e = pose(th)
        lines += ["[[fulcrum]]", f"position = [{', '.join(repr(v) for v in p)}]", f"T = {t!r}",
                  f"orientation = {{ euler = [{', '.join(repr(v) for v in e)}] }}", ""]
        if i < len(times) - 1:
            lines += ["[[segment]]", f'shape = "{shape}"', f"dT = {dt!r}", ""]
    return "\n".join(lines) + extra


def columns(path):
    cols = read_csv(path)
    act = np.deg2rad(np.stack([cols[f"act{i}_deg"] for i in range(1, 6)], -1))
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    pos = np.stack([cols["x_m"], cols["y_m"], cols["z_m"]], -1)
    return cols, act, link, pos


def finite_differences(x, h):
    """Speeds of each step and accelerations at each setpoint, at rest before and after."""
    xx = np.vstack([x[:1], x, x[-1:]])
    v = np.diff(xx, axis=0) / h
    a = np.diff(v, axis=0) / h
    return v, a


def assert_within_limits(act, link, h, limits=CONTROLLER_LIMITS):
    for x, vmax, amax in ((act, limits.motor_velocity_rad_s, limits.motor_acceleration_rad_s2),
                          (link, limits.link_velocity_rad_s, limits.link_acceleration_rad_s2)):
        v, a = finite_differences(x, h)
        assert np.all(np.abs(v) <= np.array(vmax) * (1 + FD_TOL)), np.abs(v).max(0) / vmax
        assert np.all(np.abs(a) <= np.array(amax) * (1 + FD_TOL)), np.abs(a).max(0) / amax


def distance_to_segment(p, a, b):
    d = b - a
    t = np.clip((p - a) @ d / (d @ d), 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


# ---------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """The paper's example: its plan CSV and the fastest setpoints as CSV and JSON."""
    d = tmp_path_factory.mktemp("paper")
    assert run("plan", str(PAPER_PATH), "-o", str(d / "plan.csv"), "-q").returncode == 0
    r = run("servo", str(PAPER_PATH), "-o", str(d / "sp.csv"), "--timing", "fastest")
    assert r.returncode == 0, r.stderr
    rj = run("servo", str(PAPER_PATH), "-o", str(d / "sp.json"), "--timing", "fastest", "-q")
    assert rj.returncode == 0 and rj.stdout == "", rj.stderr
    return d, r.stdout


SLOW_LINKS = ([135.0, -54.16, 28.90, -91.0, 0.0], [135.0, -53.3, 28.2, -91.0, 0.0], [135.0, -52.5, 27.5, -91.0, 0.0])


@pytest.fixture(scope="module")
def slow(tmp_path_factory):
    """Two straight lines of about 1 cm each, 2.5 s each: every span is feasible."""
    d = tmp_path_factory.mktemp("slow")
    (d / "slow.toml").write_text(task_text(SLOW_LINKS, [0.0, 2.5, 5.0], "line"))
    r = run("servo", "slow.toml", "-o", "sp.csv", cwd=d)
    assert r.returncode == 0, r.stderr
    return d, r.stdout


# ---------------------------------------------------------------------------- limits as data


def test_controller_limits_are_mrrocpp_defaults():
    lim = CONTROLLER_LIMITS
    assert lim.motor_velocity_rad_s == (200.0,) * 5 and lim.motor_acceleration_rad_s2 == (150.0,) * 5
    assert lim.link_velocity_rad_s == (1.5,) * 5 and lim.link_acceleration_rad_s2 == (7.0,) * 5
    assert lim.period_s == 0.002
    assert "ecp_g_newsmooth.cc" in (ROOT / "src/irb6_plan/params.py").read_text()


def test_limits_table_is_read_in_degrees_and_written_back():
    text = PAPER_TEXT + ("\n[limits]\nmotor_velocity_deg_s = [100, 100, 100, 100, 50]\n"
                         "link_acceleration_deg_s2 = [180, 180, 180, 180, 180]\nperiod_s = 0.001\n")
    task = parse_task(tomllib.loads(text), "t.toml")
    assert task.limits.motor_velocity_rad_s[4] == pytest.approx(math.pi * 50 / 180)
    assert task.limits.link_acceleration_rad_s2 == pytest.approx((math.pi,) * 5)
    assert task.limits.motor_acceleration_rad_s2 == (150.0,) * 5  # not given: the default
    assert task.limits.period_s == 0.001
    again = parse_task(tomllib.loads(task_to_toml(task)), "t.toml")
    assert again.limits == task.limits
    assert "[limits]" not in task_to_toml(parse_task(tomllib.loads(PAPER_TEXT), "p.toml"))


def test_jerk_limits_are_read_in_degrees_or_derived_from_the_accelerations():
    """[limits] motor_jerk_deg_s3 / link_jerk_deg_s3: read in degrees; left out, each axis's
    acceleration limit over 50 ms (here 5000 deg/s² -> 100000 deg/s³, by hand), and not written
    back; given, written back as given."""
    only_acc = parse_task(tomllib.loads(PAPER_TEXT + "\n[limits]\nmotor_acceleration_deg_s2 = [5000, 5000, 5000, "
                                                     "5000, 5000]\n"), "a.toml")
    assert only_acc.limits.motor_jerk_rad_s3 is None and only_acc.limits.link_jerk_rad_s3 is None
    np.testing.assert_allclose(only_acc.limits.jerk_array()[:5], math.radians(100_000.0), rtol=1e-12)
    np.testing.assert_allclose(only_acc.limits.jerk_array()[5:], 140.0, rtol=1e-12)  # 7 rad/s² / 50 ms
    assert "jerk" not in task_to_toml(only_acc)
    text = PAPER_TEXT + ("\n[limits]\nmotor_jerk_deg_s3 = [1e5, 1e5, 1e5, 1e5, 2e5]\n"
                         "link_jerk_deg_s3 = [9000, 9000, 9000, 9000, 9000]\n")
    task = parse_task(tomllib.loads(text), "j.toml")
    assert task.limits.motor_jerk_rad_s3[4] == pytest.approx(math.radians(2e5))
    assert task.limits.link_jerk_rad_s3 == pytest.approx((math.radians(9000),) * 5)
    assert task.limits.motor_acceleration_rad_s2 == (150.0,) * 5  # not given: the default
    again = parse_task(tomllib.loads(task_to_toml(task)), "j.toml")
    assert again.limits == task.limits


@pytest.mark.parametrize("value, shown", [("[1e5, 1e5, 0, 1e5, 1e5]", "'limits.motor_jerk_deg_s3[2]' = 0"),
                                          ("[1e5, 1e5]", "'limits.motor_jerk_deg_s3' = [100000.0, 100000.0]"),
                                          ('"fast"', "'limits.motor_jerk_deg_s3' = 'fast'")])
def test_a_bad_jerk_limit_is_bad_input(tmp_path, capsys, value, shown):
    from irb6_plan.cli import main

    (tmp_path / "bad.toml").write_text(PAPER_TEXT + f"\n[limits]\nmotor_jerk_deg_s3 = {value}\n")
    assert main(["servo", str(tmp_path / "bad.toml"), "-o", str(tmp_path / "sp.csv"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.toml" in err and shown in err, err
    assert not (tmp_path / "sp.csv").exists()


def test_a_sidecar_without_jerk_limits_derives_them_from_its_accelerations():
    """A setpoint sidecar written before the jerk limits: its accelerations over 50 ms (by hand)."""
    from irb6_plan.setpoints_io import limits_from_meta

    old = {"limits": {"motor_velocity_deg_s": [1000.0] * 5, "motor_acceleration_deg_s2": [2000.0] * 5,
                      "link_velocity_deg_s": [50.0] * 5, "link_acceleration_deg_s2": [100.0] * 5}, "period_s": 0.002}
    np.testing.assert_allclose(limits_from_meta(old).jerk_array(), np.radians([40_000.0] * 5 + [2000.0] * 5),
                               rtol=1e-12)


def test_the_four_motion_limit_quantities_have_one_declaration():
    """MotionLimits, LimitsDeg, the feasibility rows and records, the servo stage's 20 constraint
    names and PeakRatios all list LIMIT_QUANTITIES, in its order (the 20 constraints: motor
    speeds, motor accelerations, link speeds, link accelerations, each axis 1..5; JerkRatios the
    motors' then the links' jerks), spelled here by hand."""
    from irb6_plan import feasibility, summary
    from irb6_plan.limit_quantities import CONSTRAINT_NAMES, JERK_QUANTITIES, LIMIT_QUANTITIES, QUANTITIES
    from irb6_plan.params import MotionLimits
    from irb6_plan.setpoints import SETPOINT_RATE_COLUMNS

    names = ["motor_velocity", "motor_acceleration", "link_velocity", "link_acceleration"]
    assert [q.name for q in LIMIT_QUANTITIES] == names and list(QUANTITIES) == names
    assert feasibility.QUANTITIES is QUANTITIES
    assert [f.name for f in dataclasses.fields(MotionLimits)] == [
        "motor_velocity_rad_s", "motor_acceleration_rad_s2", "link_velocity_rad_s", "link_acceleration_rad_s2",
        "period_s", "motor_jerk_rad_s3", "link_jerk_rad_s3"]
    assert [(q.api_field, q.file_field, q.words) for q in JERK_QUANTITIES] == [
        ("motor_jerk_rad_s3", "motor_jerk_deg_s3", "motor jerk"), ("link_jerk_rad_s3", "link_jerk_deg_s3", "link jerk")]
    assert [f.name for f in dataclasses.fields(summary.LimitsDeg)] == [
        "motor_velocity_deg_s", "motor_acceleration_deg_s2", "link_velocity_deg_s", "link_acceleration_deg_s2",
        "motor_jerk_deg_s3", "link_jerk_deg_s3"]
    check = [f.name for f in dataclasses.fields(summary.FeasibilityCheck)]
    assert check == ["feasible", "worst", *names]
    assert [f.name for f in dataclasses.fields(summary.SpeedPeaks)] == [
        "peak_deg_s", "limit_deg_s", "ratio", "index", "t_s"]
    assert [f.name for f in dataclasses.fields(summary.AccelerationPeaks)] == [
        "peak_deg_s2", "limit_deg_s2", "ratio", "index", "t_s"]
    by_hand = [f"{c}{i}_{d}" for c, d in (("motor", "velocity"), ("motor", "acceleration"), ("link", "velocity"),
                                          ("link", "acceleration")) for i in range(1, 6)]
    assert list(CONSTRAINT_NAMES) == by_hand
    assert [f.name for f in dataclasses.fields(summary.PeakRatios)] == by_hand
    jerks = [f"{c}{i}_jerk" for c in ("motor", "link") for i in range(1, 6)]
    assert [f.name for f in dataclasses.fields(summary.JerkRatios)] == jerks
    assert SETPOINT_RATE_COLUMNS == {
        "motor_velocity": tuple(f"vel{i}_deg_s" for i in range(1, 6)),
        "motor_acceleration": tuple(f"acc{i}_deg_s2" for i in range(1, 6)),
        "link_velocity": tuple(f"link_vel{i}_deg_s" for i in range(1, 6)),
        "link_acceleration": tuple(f"link_acc{i}_deg_s2" for i in range(1, 6))}
    lim = CONTROLLER_LIMITS
    assert lim.velocity_array().tolist() == [200.0] * 5 + [1.5] * 5
    assert lim.acceleration_array().tolist() == [150.0] * 5 + [7.0] * 5
    # The default jerk: each axis reaches its acceleration limit in 50 ms.
    assert lim.jerk_array().tolist() == [3000.0] * 5 + [140.0] * 5


def test_the_servo_stage_imports_neither_toppra_nor_scipy():
    """toppra (and scipy, matplotlib) are slow to import: the servo stage, its time law and its
    records are numpy alone (toppra is the tests' oracle)."""
    code = ("import sys, irb6_plan.servo, irb6_plan.setpoints_io, irb6_plan.report, irb6_plan.servo.timelaw; "
            "print(*(m in sys.modules for m in ('toppra', 'scipy', 'matplotlib')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False", "False"]


def test_setpoint_columns_are_declared_once():
    """The CSV header (by hand), the reader's required columns and the written columns of an
    IRp-6 stream come from SETPOINT_TABLE in that order; a column the setpoint and the
    trajectory tables share (by hand) is one declaration: the same field, unit, conversion and
    label in both."""
    from irb6_plan.setpoints import SETPOINT_COLUMNS, SETPOINT_EXTRA_COLUMNS
    from irb6_plan.trajectory_columns import SETPOINT_TABLE, TRAJECTORY_COLUMNS

    axes = range(1, 6)
    assert ",".join(SETPOINT_COLUMNS) == HEADER
    assert SETPOINT_EXTRA_COLUMNS == ([f"link_vel{i}_deg_s" for i in axes] + [f"link_acc{i}_deg_s2" for i in axes]
                                      + ["path_distance_m", "segment", "path_parameter"])
    motors = [f"motor{i}_rad" for i in axes] + [f"joint{i}_rad" for i in axes]
    assert [c.name for c in SETPOINT_TABLE] == SETPOINT_COLUMNS + SETPOINT_EXTRA_COLUMNS + motors
    degrees = [c.name for c in SETPOINT_TABLE if c.codec.to_file is np.rad2deg]
    assert degrees == [n for n in SETPOINT_COLUMNS + SETPOINT_EXTRA_COLUMNS if "_deg" in n]
    trajectory = {c.name: c for c in TRAJECTORY_COLUMNS}
    shared = [c for c in SETPOINT_TABLE if c.name in trajectory]
    assert [c.name for c in shared] == (["t_s"] + [f"act{i}_deg" for i in axes] + [f"link{i}_deg" for i in axes]
                                        + ["x_m", "y_m", "z_m", "path_distance_m", "segment"] + motors)
    for c in shared:
        t = trajectory[c.name]
        assert (c.field, c.unit, c.index, c.symbol, c.doc, c.codec) == (t.field, t.unit, t.index, t.symbol, t.doc,
                                                                        t.codec), c.name


def test_link_derivatives_match_finite_differences(rng):
    from irb6_plan import from_actuators, to_actuators
    from irb6_plan.actuators import link_derivatives

    lo, hi = IRB6.limits.lower_array, IRB6.limits.upper_array
    th0 = lo + (hi - lo) * rng.uniform(0.1, 0.9, (50, 5))
    q0 = to_actuators(th0)
    v = rng.normal(0, 20, (50, 5))
    a = rng.normal(0, 50, (50, 5))
    step = 1e-4

    def q(t):  # a motion Θa(t) with velocity v and acceleration a at t = 0
        return q0 + v * t + 0.5 * a * t * t

    th, lv, la = link_derivatives(q0, v, a)
    assert np.allclose(th, from_actuators(q0), atol=1e-12)
    fd_v = (from_actuators(q(step)) - from_actuators(q(-step))) / (2 * step)
    fd_a = (from_actuators(q(step)) - 2 * from_actuators(q0) + from_actuators(q(-step))) / step**2
    assert np.allclose(lv, fd_v, rtol=1e-6, atol=1e-8)
    assert np.allclose(la, fd_a, rtol=1e-3, atol=1e-4)


# ---------------------------------------------------------------------------- the path's fused evaluation


def _blend_oracle(s_knots, q, blend, through, x, nu):
    """Θa's derivative of order nu at x, summing every corner's correction (no chord search, no
    locality): the forms of servo/path.py's docstring, differentiated by hand (w = 2d, x_b the
    blend's own coordinate, m = min(x_b, 1 − x_b)); each blend's support [s − d, s + d)."""
    slope = np.diff(q, axis=0) / np.diff(s_knots)[:, None]
    k = np.clip(np.searchsorted(s_knots, x, side="right") - 1, 0, len(s_knots) - 2)
    out = [q[k] + (x - s_knots[k])[:, None] * slope[k], slope[k], np.zeros_like(q[k]), np.zeros_like(q[k])][nu]
    for j in range(1, len(s_knots) - 1):
        d, u = blend[j], x - s_knots[j]
        inside = (d > 0) & (-d <= u) & (u < d)
        if not inside.any():
            continue
        w, xb = 2 * d, (u[inside] + d) / (2 * d)
        ui = u[inside]
        if through[j]:
            phi = [xb**3 * (10 - 15 * xb + 6 * xb**2), 30 * xb**2 * (xb - 1) ** 2,
                   60 * xb * (xb - 1) * (2 * xb - 1), 60 * (6 * xb**2 - 6 * xb + 1)]
            f = [ui * phi[0] - np.maximum(ui, 0.0), phi[0] + ui * phi[1] / w - (ui >= 0),
                 (2 * phi[1] + ui * phi[2] / w) / w, (3 * phi[2] + ui * phi[3] / w) / w**2][nu]
        else:
            m, side = np.minimum(xb, 1 - xb), np.where(xb < 0.5, 1.0, -1.0)
            f = [2 / 3 * w * m**3, 2 * side * m**2, 4 * m / w, 4 * side / w**2][nu]
        out[inside] += np.outer(f, slope[j] - slope[j - 1])  # the turn ΔD at knot j
    return out


def test_the_fused_path_evaluation_is_path_of_each_order(rng):
    """BlendedPath.derivatives (Θa, Θa', Θa'' at the same s in one pass) equals path(s, nu) for
    nu = 0, 1, 2, and both a sum over every corner, by tolerance: through and cut blends
    (overlapping, one narrowed, one removed), at the knots, the blends' ends and middles
    exactly, and q''' right-continuous where it steps (at a blend's start it is the blend's,
    at its end the next interval's)."""
    from irb6_plan.servo.path import BlendedPath, widest_blends

    s = np.cumsum([0, 2, 3, 1, 2, 3, 2, 1, 2]) / 16  # dyadic: s ± d and s − s_k exact, the ends hit exactly
    q = rng.normal(size=(9, 5))
    through = np.zeros(9, dtype=bool)
    through[[0, 3, 8]] = True
    blend = widest_blends(s, through)
    blend[5] *= 0.5  # its ends inside the chords
    blend[6] = 0.0  # a corner stopped at
    path = BlendedPath(s, q, blend, through)
    d = path.blend
    edges = np.concatenate([s, s - d, s + d])
    x = np.clip(np.concatenate([edges, s[1:-1] + 0.3 * d[1:-1], rng.uniform(0, 1, 400)]), 0.0, 1.0)
    fused = path.derivatives(x)
    assert len(fused) == 3
    for nu in range(4):
        one = path(x, nu)
        scale = np.abs(one).max()
        if nu < 3:
            assert_agree(fused[nu], one, f"order {nu}", atol=KERNEL_ATOL * scale)
        assert_agree(one, _blend_oracle(s, q, d, through, x, nu), f"order {nu} vs every corner",
                     atol=KERNEL_ATOL * scale)
    for got, nu in zip(path.derivatives(x, (3, 0)), (3, 0), strict=True):  # orders in any order
        assert_agree(got, path(x, nu), f"order {nu} asked with another", atol=KERNEL_ATOL * np.abs(got).max())
    # right-continuous q''': at each blend's ends the value just after it, not just before
    ends = np.concatenate([(s - d)[d > 0], (s + d)[d > 0]])
    ends = ends[(ends > 0) & (ends < 1)]
    eps = 1e-9 * d[d > 0].min()
    q3 = path(ends, 3)
    scale = np.abs(q3).max()
    assert np.abs(q3 - path(ends + eps, 3)).max() <= 1e-6 * scale
    assert np.abs(q3 - path(ends - eps, 3)).max() > 0.1 * scale


# ---------------------------------------------------------------------------- the paper's example


def test_paper_setpoints_keep_the_limits_by_finite_differences(paper):
    d, _ = paper
    cols, act, link, _ = columns(d / "sp.csv")
    h = 0.002
    assert np.allclose(np.diff(cols["t_s"]), h, rtol=0, atol=1e-12)
    assert_within_limits(act, link, h)
    # The reported actuator velocities and accelerations also stay within the limits.
    vel = np.deg2rad(np.stack([cols[f"vel{i}_deg_s"] for i in range(1, 6)], -1))
    acc = np.deg2rad(np.stack([cols[f"acc{i}_deg_s2"] for i in range(1, 6)], -1))
    assert np.abs(vel).max() <= 200.0 and np.abs(acc).max() <= 150.0
    # ... and agree with the positions: central differences of act against vel.
    fd = (act[2:] - act[:-2]) / (2 * h)
    assert np.abs(fd - vel[1:-1]).max() < 0.01 * 200.0


def test_paper_setpoints_stay_in_the_tube_and_the_joint_limits(paper):
    from irb6_plan.pinocchio_model import IRb6Pinocchio

    d, _ = paper
    cols, act, link, pos = columns(d / "sp.csv")
    assert np.all(IRB6.limits.contains(link))
    # Independent forward kinematics: Pinocchio on the URDF, from the CSV's link coordinates.
    model = IRb6Pinocchio(TOOL)
    rows = np.arange(0, len(link), 3)
    p_pin = model.forward_kinematics(link[rows])[..., :3, 3]
    assert np.abs(p_pin - pos[rows]).max() < 1e-9
    a, b = np.array([-0.60, 0.60, 1.0]), np.array([-0.65, 0.60, 1.0])
    assert distance_to_segment(pos, a, b).max() <= 0.0002 / 2


def test_paper_setpoints_start_and_end_at_rest_at_the_mfps(paper):
    d, _ = paper
    plan = read_csv(d / "plan.csv")
    cols, act, _, _ = columns(d / "sp.csv")
    for row, k in ((0, 0), (-1, -1)):
        for i in range(1, 6):
            assert cols[f"vel{i}_deg_s"][row] == 0.0
            assert cols[f"act{i}_deg"][row] == pytest.approx(plan[f"act{i}_deg"][k], abs=1e-9)


def test_paper_fastest_duration_and_axis_against_a_hand_bound(paper):
    """Θ'5 turns -89.28°, +358.56°, -89.28° (docs/paper-example.md), stopping where it reverses;
    each stroke needs at least D/v + v/a with v = 1.5 rad/s (link speed) and a = 150/76 rad/s²
    (the roll motor: Θa5 = -76·Θ'5 + const at constant Θ'4)."""
    d, out = paper
    plan = read_csv(d / "plan.csv")
    t = read_csv(d / "sp.csv")["t_s"]
    duration = t[-1] - t[0]
    link5 = np.deg2rad(plan["link5_deg"])
    turns = np.flatnonzero(np.diff(np.sign(np.diff(link5))) != 0) + 1
    ends = np.concatenate([[0], turns, [len(link5) - 1]])
    strokes = np.abs(np.diff(link5[ends]))
    strokes = strokes[strokes > 1e-6]
    v, a = 1.5, 150.0 / (128 * 19 / 32)
    bound = sum(D / v + v / a if D > v * v / a else 2 * math.sqrt(D / a) for D in strokes)
    assert len(strokes) == 3 and bound == pytest.approx(8.53, abs=0.01)
    # The jerk limits (the default: each acceleration limit reached in 50 ms) cost 1.5 % here
    # (8.66 s): the moving average's window and the roll motor's reversals, corners cut in the tube.
    assert bound <= duration <= 1.03 * bound
    assert "limiting: link5 velocity" in out
    doc = (ROOT / "docs" / "paper-example.md").read_text()
    m = re.search(r"fastest` runs \*\*([0-9.]+) s\*\*", doc)
    assert m, "docs/paper-example.md states the fastest duration"
    assert float(m.group(1)) == pytest.approx(duration, abs=0.01)
    assert "link 5" in doc[m.start():m.start() + 600]


def test_json_is_a_joint_trajectory_that_pinocchio_maps_to_the_csv(paper):
    import pinocchio as pin

    from irb6_plan.urdf import urdf_path

    d, _ = paper
    js = json.loads((d / "sp.json").read_text())
    cols, _, link, pos = columns(d / "sp.csv")
    model = pin.buildModelFromUrdf(str(urdf_path()))
    data = model.createData()
    assert js["joint_names"] == list(model.names)[1:]
    pts = js["points"]
    assert len(pts) == len(cols["t_s"])
    flange = model.getFrameId("flange")
    for k in range(0, len(pts), 7):
        q = np.array(pts[k]["positions"])
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[flange]
        p = M.translation + M.rotation @ np.array([0.0, 0.0, 0.16])
        assert np.abs(p - pos[k]).max() < 1e-9
        tf = pts[k]["time_from_start"]
        assert tf["sec"] + tf["nanosec"] * 1e-9 == pytest.approx(cols["t_s"][k] - cols["t_s"][0], abs=1e-9)
    # Velocities in the URDF's relative joints: q3 = Θ'3 − Θ'2, q4 = Θ'4 − Θ'3.
    lv = np.deg2rad(np.stack([cols[f"link_vel{i}_deg_s"] for i in range(1, 6)], -1))
    qv = np.array([p["velocities"] for p in pts])
    assert np.allclose(qv[:, 2], lv[:, 2] - lv[:, 1], atol=1e-12)
    assert np.allclose(qv[:, 3], lv[:, 3] - lv[:, 2], atol=1e-12)
    assert np.allclose(qv[:, [0, 1, 4]], lv[:, [0, 1, 4]], atol=1e-12)


def test_servo_csv_header_and_summary(paper):
    d, out = paper
    first = (d / "sp.csv").read_text().split("\n", 1)[0]
    assert first.startswith(HEADER + ",")
    assert "NOT feasible" in out and "worst: axis 5" in out
    assert "servo setpoints:" in out and "(fastest timing)" in out


# ---------------------------------------------------------------------------- task timing


def test_task_timing_keeps_feasible_times_exactly(slow):
    d, out = slow
    cols, act, link, pos = columns(d / "sp.csv")
    t = cols["t_s"]
    assert "stretched" not in out
    assert t[0] == 0.0 and t[-1] == pytest.approx(5.0, abs=1e-12)
    h = 0.002
    assert_within_limits(act, link, h)
    for k, (th, T) in enumerate(zip(SLOW_LINKS, (0.0, 2.5, 5.0), strict=True)):
        row = int(np.argmin(np.abs(t - T)))
        assert abs(t[row] - T) < 1e-9
        assert np.linalg.norm(pos[row] - np.array(pose(th)[0])) < 1e-9, k
        assert all(cols[f"vel{i}_deg_s"][row] == pytest.approx(0.0, abs=1e-9) for i in range(1, 6))
    for i, (a, b) in enumerate(((0, 1), (1, 2))):
        sel = (t >= (0.0, 2.5)[i]) & (t <= (2.5, 5.0)[i])
        pa, pb = np.array(pose(SLOW_LINKS[a])[0]), np.array(pose(SLOW_LINKS[b])[0])
        assert distance_to_segment(pos[sel], pa, pb).max() <= 0.0001


def test_task_timing_stretches_and_reports_an_infeasible_span(tmp_path):
    (tmp_path / "fast.toml").write_text(task_text(SLOW_LINKS, [0.0, 2.5, 2.6], "line"))
    r = run("servo", "fast.toml", "-o", "sp.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # the second span (MFP 2 -> 3, 0.1 s) is stretched, the first (2.5 s) is not: numbered from 1
    assert "span 2 (MFP 2 -> 3) stretched from 0.1 s to" in r.stdout
    assert "span 1 (MFP 1 -> 2)" not in r.stdout and "span 0" not in r.stdout
    cols, _, _, pos = columns(tmp_path / "sp.csv")
    t = cols["t_s"]
    row = int(np.argmin(np.abs(t - 2.5)))
    assert abs(t[row] - 2.5) < 1e-9 and np.linalg.norm(pos[row] - np.array(pose(SLOW_LINKS[1])[0])) < 1e-9


# ---------------------------------------------------------------------------- a single-axis bound


def test_fastest_single_axis_move_is_near_the_bang_coast_bang_time(tmp_path):
    """Only Θ'1 turns, by 120°: the column motor Θa1 = K1·Θ'1 moves D = 158·2.094 rad at most
    200 rad/s and 150 rad/s² (the link limits, 1.5·158 and 7·158, are looser), so no motion
    can take less than D/v + v/a = 2.988 s."""
    links = ([-60.0, -70.0, 10.0, -40.0, 30.0], [60.0, -70.0, 10.0, -40.0, 30.0])
    (tmp_path / "arc.toml").write_text(task_text(links, [0.0, 0.5], "cylindrical", dp=0.001, kind="free"))
    r = run("servo", "arc.toml", "-o", "sp.csv", "--timing", "fastest", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    cols, act, link, _ = columns(tmp_path / "sp.csv")
    D, v, a = abs(IRB6.k1) * math.radians(120.0), 200.0, 150.0
    bound = D / v + v / a
    assert bound == pytest.approx(2.988, abs=1e-3)
    duration = cols["t_s"][-1] - cols["t_s"][0]
    # The jerk filter adds its window (0.1 s by default) to a rest-to-rest move.
    assert bound <= duration <= 1.03 * bound + window_s(CONTROLLER_LIMITS)
    assert "limiting: motor1" in r.stdout
    assert_within_limits(act, link, 0.002)
    assert np.ptp(link[:, 1:], axis=0).max() < 1e-6  # the other links stay put


# ---------------------------------------------------------------------------- the command line


@pytest.mark.parametrize("args, fragment", [
    (["--period", "0"], "--period 0.0: the servo period must be within [1e-05, 1] s"),
    (["--period", "nan"], "--period nan"),
    (["--period", "-0.002"], "--period -0.002"),
])
def test_servo_bad_period_is_bad_input(tmp_path, args, fragment):
    r = run("servo", str(PAPER_PATH), "-o", "sp.csv", *args, cwd=tmp_path)
    assert r.returncode == 2
    assert fragment in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_servo_unknown_suffix_is_bad_input(tmp_path):
    r = run("servo", str(PAPER_PATH), "-o", "sp.npz", cwd=tmp_path)
    assert r.returncode == 2 and "unknown format '.npz'" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_plan_strict_exits_3_and_writes_nothing(tmp_path):
    r = run("plan", str(PAPER_PATH), "-o", "p.csv", "--strict", "-q", cwd=tmp_path)
    assert r.returncode == 3
    assert "not written" in r.stderr and "cannot follow" in r.stderr and "exceeds DF" in r.stderr
    assert list(tmp_path.iterdir()) == []
    normal = run("plan", str(PAPER_PATH), "-o", "p.csv", cwd=tmp_path)
    assert normal.returncode == 0 and "motors at the task's times: NOT feasible" in normal.stdout


def test_plot_recognises_setpoints(paper, tmp_path):
    d, _ = paper
    r = run("plot", str(d / "sp.csv"), "-o", str(tmp_path / "f.png"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_feasibility_worst_span_is_the_window_jump(paper):
    """The plan's fastest motor move is the roll motor inside the Θ'5 window jump (fulcrums 187 to
    712), at 27252.6° in 8 ms split into 525 parts: hand arithmetic from the plan CSV."""
    from irb6_plan.plan2 import plan
    from irb6_plan.servo import feasibility
    from irb6_plan.task_io import load_task

    d, _ = paper
    f = feasibility(plan(load_task(PAPER_PATH)))
    csv = read_csv(d / "plan.csv")
    speed = np.abs(np.diff(np.deg2rad(csv["act5_deg"])) / np.diff(csv["t_s"]))
    assert f.peak[0, 4] == pytest.approx(speed.max(), rel=1e-12)
    assert 187 <= f.index[0, 4] < 712 and not f.feasible
    assert f.as_dict()["worst"]["axis"] == 5


def test_setpoints_beside_corrections_stay_in_the_corrected_chords_tube(tmp_path):
    """A line dipping 5 cm inside the column's unreachable cylinder: PLAN2 corrects its middle.
    Every setpoint there lies within DP/2 of the polyline of the planned fulcrums (no exemption),
    checked here by forward kinematics of the setpoints' own link columns."""
    from helpers import line_task

    task, text = line_task((0.4, 0.16, 1.0), (-0.4, 0.16, 1.0), dp=0.002)
    (tmp_path / "dip.toml").write_text(text)
    assert run("plan", "dip.toml", "-o", "plan.csv", "-q", cwd=tmp_path).returncode == 0
    r = run("servo", "dip.toml", "-o", "sp.csv", "--timing", "fastest", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "setpoints beside a correction" in r.stdout
    plan_cols = read_csv(tmp_path / "plan.csv")
    fp = np.stack([plan_cols["x_m"], plan_cols["y_m"], plan_cols["z_m"]], -1)
    assert plan_cols["corrected"].any()
    _, _, link, _ = columns(tmp_path / "sp.csv")
    p = forward_kinematics(link, Tool(0.0, 0.16))[:, :3, 3]
    d = np.min([distance_to_segment(p, fp[j], fp[j + 1]) for j in range(len(fp) - 1)
                if np.linalg.norm(fp[j + 1] - fp[j]) > 0], axis=0)
    assert d.max() <= 0.001 * (1 + 1e-6)
    assert np.all(IRB6.limits.contains(link))


def test_the_plans_summary_carries_its_feasibility():
    """The paper's example at its own times: the roll motor turns 27252.608° (18306.304° to
    −8946.304°) in the 8 ms between AFPs 62 and 63, uniformly over 525 AIFP spans: 3,406,576°/s,
    297 times the controller's 200 rad/s (by hand)."""
    from irb6_plan.plan2 import plan
    from irb6_plan.task_io import load_task

    f = plan(load_task(PAPER_PATH), verify=False).summary.feasibility
    assert f.feasible is False
    assert f.motor_velocity.peak_deg_s[4] == pytest.approx(27252.608 / 0.008, rel=1e-6)
    assert f.motor_velocity.ratio[4] == pytest.approx(27252.608 / 0.008 / math.degrees(200), rel=1e-6)


def test_a_slow_plan_is_feasible_and_strict_writes_it(tmp_path):
    """8 cm in 2 s: every motor far below its limits at the plan's own times (the ramps from and
    to rest are the servo stage's), so --strict writes the file; servo keeps the task's time."""
    from helpers import line_task

    _, text = line_task((0.6, 0.3, 1.0), (0.6, 0.22, 1.0), t1=2.0, dt=0.02, dp=0.001)
    (tmp_path / "one.toml").write_text(text)
    r = run("plan", "one.toml", "-o", "one.csv", "--strict", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "motors at the task's times: feasible" in r.stdout and (tmp_path / "one.csv").is_file()
    assert "also counts the ramps" not in r.stdout  # --strict printed its verdict: no next step to it


def test_a_period_too_long_for_the_tube_is_refused(tmp_path):
    """Setpoints 0.7 s apart on a 7 cm line, then an 8 cm drop with the tool turning: the
    straight motion between two setpoints would stray from the path by more than DP/2, so the
    stream is refused (exit 2, no file)."""
    text = PAPER_TEXT.replace("[-0.65, 0.60, 1.0]", "[-0.55, 0.55, 1.0]").replace("T = 1.0", "T = 2.0")
    text = text.replace("[137.29, 1.0, 180.0]", "[135.0, 359.0, 0.0]")
    text += ('\n[[segment]]\nshape = "line"\ndT = 0.004\n\n[[fulcrum]]\nposition = [-0.55, 0.55, 0.92]\n'
             'T = 4.5\norientation = { euler = [135.0, 1.0, 10.0] }\n')
    (tmp_path / "slow.toml").write_text(text)
    r = run("servo", "slow.toml", "-o", "sp.csv", "--period", "0.7", cwd=tmp_path)
    assert r.returncode == 2 and "use a shorter --period" in r.stderr, r.stdout + r.stderr
    assert not (tmp_path / "sp.csv").exists()
    assert run("servo", "slow.toml", "-o", "sp.csv", cwd=tmp_path).returncode == 0  # 2 ms: fine


def test_a_widened_tube_is_reported(tmp_path):
    """Free generation: the plan's own motion between AFPs strays beyond DP/2 (no AIFPs); the
    servo bound there is the plan's own distance, and the summary says so."""
    example = PAPER_PATH.parent / "correction_free.toml"
    r = run("servo", str(example), "-o", str(tmp_path / "cf.csv"), "--timing", "fastest")
    assert r.returncode == 0, r.stderr
    assert re.search(r"the plan itself strays up to [0-9.e-]+ m .* in \d+ of the path's intervals", r.stdout)


def test_a_setpoint_csv_carries_its_limits_to_the_plot(tmp_path):
    """Setpoints made with tighter [limits] record them beside the CSV, the jerks too; plot
    measures against those without --task (it used the controller's defaults before), and view
    still reads it."""
    text = PAPER_TEXT + ("\n[limits]\nmotor_velocity_deg_s = [3000, 3000, 3000, 3000, 3000]\n"
                         "motor_jerk_deg_s3 = [4e5, 4e5, 4e5, 4e5, 4e5]\n")
    (tmp_path / "tight.toml").write_text(text)
    assert run("servo", "tight.toml", "-o", "sp.csv", "--timing", "fastest", "-q", cwd=tmp_path).returncode == 0
    meta = json.loads((tmp_path / "sp.csv.meta.json").read_text())
    assert meta["format"] == "irb6_plan setpoints" and meta["limits"]["motor_velocity_deg_s"] == [3000.0] * 5
    from irb6_plan.setpoints_io import limits_from_meta

    assert limits_from_meta(meta).motor_velocity_rad_s == pytest.approx((math.radians(3000),) * 5)
    # The task's own jerks: the motors' as given, the links' derived (7 rad/s² / 50 ms = 140 rad/s³).
    assert meta["limits"]["motor_jerk_deg_s3"] == [4e5] * 5
    assert limits_from_meta(meta).jerk_array() == pytest.approx([math.radians(4e5)] * 5 + [140.0] * 5)
    assert run("plot", "sp.csv", "-o", "f.png", "-q", cwd=tmp_path).returncode == 0
    assert run("view", "sp.csv", "--html", "v.html", cwd=tmp_path).returncode == 0
    import irb6_plan.plots as plots
    from irb6_plan.cli import main

    seen = []
    real = plots.write_servo_plot
    plots.write_servo_plot = lambda cols, out, limits, **kw: seen.append(limits)
    try:
        assert main(["plot", str(tmp_path / "sp.csv"), "-o", str(tmp_path / "g.png"), "-q"]) == 0
    finally:
        plots.write_servo_plot = real
    assert seen[0].motor_velocity_rad_s == pytest.approx((math.radians(3000),) * 5)
    assert seen[0].motor_jerk_rad_s3 == pytest.approx((math.radians(4e5),) * 5)


def test_the_setpoints_sidecar_is_the_summary_record(paper, slow):
    """The sidecar's summary has exactly the keys of SetpointSummary and its parts (a key too
    many or too few fails the reading), and reads back to the same JSON; the fastest timing's
    limiting record has the optimal duration, the task timing's not."""
    import dataclasses
    import json

    from irb6_plan.summary import FastestLimiting, ServoLimiting, SetpointSummary, record_from_json
    from irb6_plan.trajectory_io import json_ready

    for (d, _), kind in ((paper, FastestLimiting), (slow, ServoLimiting)):
        meta = json.loads((d / "sp.csv.meta.json").read_text())
        back = record_from_json(SetpointSummary, meta["summary"])
        assert type(back.limiting) is kind
        assert json_ready(dataclasses.asdict(back)) == meta["summary"]
        assert meta["limits"] == json_ready(dataclasses.asdict(back.limits)) and meta["period_s"] == back.period_s


def test_refining_the_geometry_builds_a_new_one_whole():
    """Geometry.refine cuts an interval and its neighbours into four along the chord and returns
    a new geometry: every per-interval array cut alike, the MFPs' knots moved, the old one as it
    was (records are built whole)."""
    from irb6_plan.plan2 import plan
    from irb6_plan.servo.certificate import Tube, certify_geometry, geometry
    from irb6_plan.task_io import load_task

    traj = plan(load_task(PAPER_PATH), verify=False)
    old = certify_geometry(geometry(traj), Tube(traj), traj.task.tool, "paper")
    s0, q0, tol0, mfp0 = old.s.copy(), old.q.copy(), old.tol.copy(), old.mfp.copy()
    new = old.refine(np.array([1]))  # intervals 0, 1, 2: three cut in four, nine knots more
    assert np.array_equal(old.s, s0) and np.array_equal(old.q, q0) and np.array_equal(old.tol, tol0)
    assert len(new.s) == len(s0) + 9 and np.all(np.diff(new.s) > 0)
    for name in ("seg", "beside", "a", "b", "tol"):
        assert len(getattr(new.intervals, name)) == len(new.s) - 1, name
    assert new.s[1] == pytest.approx(s0[0] + 0.25 * (s0[1] - s0[0]), abs=1e-15)
    assert np.allclose(new.q[2], q0[0] + 0.5 * (q0[1] - q0[0]), rtol=0, atol=1e-12)
    assert np.array_equal(new.tol[:12], np.repeat(tol0[:3], 4)) and np.array_equal(new.tol[12:], tol0[3:])
    assert new.mfp[0] == mfp0[0] == 0 and np.array_equal(new.mfp[1:], mfp0[1:] + 9)
    assert new.widened == old.widened and new.plan_distance == old.plan_distance
