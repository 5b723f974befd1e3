"""The servo stage's outputs for controllers and its one verdict with ``plan --strict``: a
sidecar beside every setpoint file (the CSV, the ROS 2 JointTrajectory JSON, the ROS 2 bag),
no ``-0.0`` in any of them, the bag read back with rosbags, and ``plan --strict`` passing the
motors exactly when ``servo --timing task`` keeps every MFP's time."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import FILE_ATOL, FILE_RTOL, assert_agree, line_task

from irb6_plan import PlanError, load_task, plan
from irb6_plan.cli import main
from irb6_plan.report import format_servo_summary, format_timing_verdict
from irb6_plan.servo import servo
from irb6_plan.setpoints_io import mcap_bytes, ros_missing, write_setpoints
from irb6_plan.strict import TimingVerdict, strict_failures, timing_verdict
from irb6_plan.trajectory_io import check_pair, meta_path, read_csv

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
SPHERICAL = ROOT / "examples" / "spherical_accurate.toml"  # 815 setpoints fastest: cheap
FIRST_COLUMNS = ("t_s,act1_deg,act2_deg,act3_deg,act4_deg,act5_deg,vel1_deg_s,vel2_deg_s,vel3_deg_s,vel4_deg_s,"
                 "vel5_deg_s,acc1_deg_s2,acc2_deg_s2,acc3_deg_s2,acc4_deg_s2,acc5_deg_s2,link1_deg,link2_deg,"
                 "link3_deg,link4_deg,link5_deg,x_m,y_m,z_m")
"""docs/servo.md's first columns of the setpoint CSV, written out by hand."""
SLOW_LINE = dict(p0=(0.6, 0.3, 1.0), p1=(0.6, 0.22, 1.0), t1=2.0, dt=0.02, dp=0.001)
"""8 cm in 2 s: far below every limit, ramps included."""
MOTORS_REFUSED = ("cannot follow", "makes no stream")
"""The phrases of strict mode's motors reason (strict.timing_reason)."""


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The spherical example's fastest stream, written as CSV, JSON and bag."""
    d = tmp_path_factory.mktemp("out")
    sp = servo(plan(load_task(SPHERICAL)), timing="fastest")
    for suffix in ("csv", "json", "mcap"):
        write_setpoints(sp, d / f"sp.{suffix}")
    return d, sp


def _negative_zeros(obj) -> int:
    if isinstance(obj, dict):
        return sum(_negative_zeros(v) for v in obj.values())
    if isinstance(obj, list):
        return sum(_negative_zeros(v) for v in obj)
    return int(isinstance(obj, float) and obj == 0.0 and math.copysign(1.0, obj) < 0)


@pytest.mark.parametrize("suffix", ["csv", "json", "mcap"])
def test_every_setpoint_file_has_its_sidecar(written, suffix):
    """Limits [deg], period [s], the arm and the task beside each file, bound to its bytes."""
    d, sp = written
    p = d / f"sp.{suffix}"
    meta = json.loads(meta_path(p).read_text())
    assert meta["format"] == "irb6_plan setpoints"
    assert meta["period_s"] == 0.002
    assert meta["limits"]["motor_velocity_deg_s"] == pytest.approx([math.degrees(200.0)] * 5, rel=1e-12)
    assert meta["summary"]["robot"]["model"] == "irb6"
    assert meta["task_source"] == str(SPHERICAL) and "[[fulcrum]]" in meta["task_toml"]
    check_pair(p, p.read_bytes(), meta)  # the sidecar's digest is this file's
    assert meta["csv_digest"]["rows"] == len(sp)  # its data rows: the setpoints, whatever the format
    with pytest.raises(PlanError, match="does not match its sidecar"):
        check_pair(p, p.read_bytes() + b" ", meta)


def test_no_file_holds_a_negative_zero(written, monkeypatch, tmp_path):
    """The stream with -0.0 put into it: the CSV cells, the JSON and sidecar numbers and the bag's
    values are all +0.0."""
    import dataclasses

    _, sp = written
    neg = {f: np.where(getattr(sp, f) == 0.0, -0.0, getattr(sp, f)) for f in
           ("link_rad", "link_velocity_rad_s", "link_acceleration_rad_s2", "actuator_velocity_rad_s")}
    zeros = sum(int(np.sum(np.signbit(v) & (v == 0))) for v in neg.values())
    assert zeros > 10  # the stream starts and ends at rest
    sp = dataclasses.replace(sp, **neg)
    for suffix in ("csv", "json", "mcap"):
        write_setpoints(sp, tmp_path / f"z.{suffix}")
    cells = (tmp_path / "z.csv").read_text()
    assert not re.search(r"(^|,)-0(\.0*)?(e[-+]?\d+)?(,|$)", cells, re.M)
    for name in ("z.json", "z.csv.meta.json", "z.json.meta.json", "z.mcap.meta.json"):
        assert _negative_zeros(json.loads((tmp_path / name).read_text())) == 0, name
    for _, _, msg in _bag(tmp_path / "z.mcap"):
        for values in ((msg.position, msg.velocity) if hasattr(msg, "position") else
                       [a for p in msg.points for a in (p.positions, p.velocities, p.accelerations)]):
            assert not np.any(np.signbit(values) & (values == 0))


def test_the_csvs_first_columns_stay(written):
    d, _ = written
    assert (d / "sp.csv").read_text().split("\n", 1)[0].startswith(FIRST_COLUMNS + ",")


def _bag(path):
    """(topic, time [ns], message) of each message of a bag, read back with rosbags."""
    from rosbags.highlevel import AnyReader  # the optional extra `ros`

    with AnyReader([path]) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def _urdf_joints(cols, kind: str) -> np.ndarray:
    """The URDF's joints [rad] (n, 5) from the CSV's link columns of ``kind`` ("link", "link_vel"),
    by hand: q1 = Θ'1, q2 = Θ'2, q3 = Θ'3 − Θ'2, q4 = Θ'4 − Θ'3, q5 = Θ'5."""
    unit = {"link": "deg", "link_vel": "deg_s"}[kind]
    th = np.deg2rad(np.stack([cols[f"{kind}{i}_{unit}"] for i in range(1, 6)], -1))
    return np.stack([th[:, 0], th[:, 1], th[:, 2] - th[:, 1], th[:, 3] - th[:, 2], th[:, 4]], -1)


def test_the_bag_round_trips_through_rosbags(written):
    """/joint_trajectory once, with every setpoint; /joint_states one a setpoint, stamped k x 2 ms
    (the bag's time and the header's), its positions and velocities the CSV's in the URDF's joints."""
    d, sp = written
    cols = read_csv(d / "sp.csv")
    n = len(cols["t_s"])
    got = _bag(d / "sp.mcap")
    traj = [m for topic, _, m in got if topic == "/joint_trajectory"]
    states = [(t, m) for topic, t, m in got if topic == "/joint_states"]
    assert len(traj) == 1 and len(states) == n == len(traj[0].points)
    assert traj[0].joint_names == ["joint1", "joint2", "joint3", "joint4", "joint5"]
    stamps = np.array([t for t, _ in states])
    assert np.array_equal(stamps, np.arange(n) * 2_000_000)  # ns, exact
    assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t for t, m in states)
    assert all(m.name == traj[0].joint_names for _, m in states)
    assert_agree(np.array([m.position for _, m in states]), _urdf_joints(cols, "link"), "positions",
                 atol=FILE_ATOL, rtol=FILE_RTOL)
    assert_agree(np.array([m.velocity for _, m in states]), _urdf_joints(cols, "link_vel"), "velocities",
                 atol=FILE_ATOL, rtol=FILE_RTOL)
    last = traj[0].points[-1].time_from_start
    assert last.sec * 10**9 + last.nanosec == (n - 1) * 2_000_000


def test_a_bag_without_rosbags_is_one_line_naming_the_extra(written, monkeypatch):
    import importlib.util

    _, sp = written
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "rosbags" else real(name, *a))
    line = ros_missing("out/sp.mcap")
    assert line.startswith("out/sp.mcap: ") and "pip install 'irb6_plan[ros]'" in line and "\n" not in line
    assert ros_missing("out/sp.csv") is None
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)  # an import of it fails
    with pytest.raises(PlanError, match=r"irb6_plan\[ros\]"):
        mcap_bytes(sp)


def test_servo_to_a_bag_without_rosbags_is_refused_before_planning(monkeypatch, tmp_path, capsys):
    """Exit 2, one line naming the extra, nothing written, the task not planned."""
    import importlib.util

    import irb6_plan.commands.servo as command

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "rosbags" else real(name, *a))
    monkeypatch.setattr(command, "plan_task", lambda *a, **k: pytest.fail("planned"))
    out = tmp_path / "sp.mcap"
    assert main(["servo", str(SPHERICAL), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0] and "irb6_plan[ros]" in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- the one verdict


def _at_mfps(sp) -> bool:
    """Whether the stream is at rest on each MFP at the MFP's task time, measured on its
    setpoints: at the setpoint of time T (T − T_first a whole number of periods), every motor at
    rest (1e-6 rad/s) and the tool point within DP/2 of the MFP's position."""
    task, h = sp.task, sp.summary.period_s
    for f in task.fulcrums:
        k = int(round((f.time_s - task.fulcrums[0].time_s) / h))
        if k >= len(sp) or abs(sp.t_s[k] - f.time_s) > 1e-9:
            return False
        at_rest = np.max(np.abs(sp.actuator_velocity_rad_s[k])) <= 1e-6
        if not (at_rest and np.linalg.norm(sp.position_m[k] - f.position_m) <= task.generation.dp_m / 2):
            return False
    return True


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_strict_refuses_the_motors_exactly_when_servo_task_misses_an_mfp_time(example, monkeypatch):
    """On every example: strict mode's motors reason is there exactly when the stream of servo
    --timing task (the one strict mode asked, recorded here) is not at rest on each MFP at its
    time. The issue measured spherical_accurate and cylindrical_arc_free stretched (63 % and 29 %)
    while plan --strict passed them: both are refused now."""
    import irb6_plan.servo as servo_module

    made = []

    def recording(*a, **k):
        made.append(servo(*a, **k))
        return made[-1]

    monkeypatch.setattr(servo_module, "servo", recording)
    traj = plan(load_task(example))
    why = strict_failures(traj)
    refused = any(p in w for w in why for p in MOTORS_REFUSED)
    assert len(made) == 1 and made[0].summary.timing == "task"
    assert refused == (not _at_mfps(made[0])), why
    servo_says = format_servo_summary(made[0].summary)
    assert ("(plan --strict refuses the plan)" in servo_says) == refused
    assert ("MFP times: every one kept (plan --strict accepts the motors)" in servo_says) == (not refused)
    if example.stem in ("spherical_accurate", "cylindrical_arc_free"):
        assert refused


def test_a_slow_line_passes_both():
    traj = plan(line_task(**SLOW_LINE)[0])
    v = timing_verdict(traj)
    assert v == TimingVerdict() and v.kept and strict_failures(traj, v) == []
    assert _at_mfps(servo(traj, timing="task"))
    assert format_timing_verdict(v).endswith("ramps from and to rest included): every MFP's time kept")
    assert format_timing_verdict(TimingVerdict(refused="x: use a shorter --period")).endswith(
        "no stream (x: use a shorter --period)")


def test_a_verdict_given_is_not_made_again(monkeypatch):
    """strict_failures takes the verdict it is given (the command prints the same one)."""
    import irb6_plan.servo as servo_module

    monkeypatch.setattr(servo_module, "servo", lambda *a, **k: pytest.fail("servo ran again"))
    traj = plan(line_task(**SLOW_LINE)[0])
    assert strict_failures(traj, TimingVerdict(refused="no")) == ["servo --timing task makes no stream of it (no)"]


def test_the_command_line_gives_one_verdict(tmp_path):
    """plan --strict on the spherical example: exit 3, nothing written, naming the stretch; the
    feasibility line says what it checked and the servo verdict's line follows it. servo writes
    that stream as a bag, with its sidecar."""
    r = run("plan", str(SPHERICAL), "-o", "p.csv", "--strict", cwd=tmp_path)
    assert r.returncode == 3 and "stretches span 1 (MFP 1 -> 2) from 1 s to" in r.stderr, r.stderr
    assert "checked: each straight span's speed" in r.stdout
    assert "motors (servo --timing task, ramps from and to rest included): 1 span(s) stretched: span 1" in r.stdout
    assert not (tmp_path / "p.csv").exists()
    s = run("servo", str(SPHERICAL), "-o", "sp.mcap", "-q", cwd=tmp_path)
    assert s.returncode == 0, s.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sp.mcap", "sp.mcap.meta.json"]
    assert len([m for topic, _, m in _bag(tmp_path / "sp.mcap") if topic == "/joint_states"]) > 800


def test_the_setpoint_plot_draws_the_jerk_against_its_limits():
    """Positions c·t³ [deg] at 2 ms: the third differences are exactly 6c deg/s³ (a cubic's), drawn
    over the jerk limit where the limits have one, in deg/s³ where not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from irb6_plan import plots
    from irb6_plan.params import CONTROLLER_LIMITS
    from irb6_plan.trajectory_columns import SETPOINT_TABLE

    t = np.arange(50) * 0.002
    cols = {c.name: np.zeros_like(t) for c in SETPOINT_TABLE}
    cols["t_s"] = t
    for i in range(1, 6):
        cols[f"act{i}_deg"], cols[f"link{i}_deg"] = 10.0 * i * t**3, -2.0 * i * t**3
    fig = plots.plot_servo_columns(cols, CONTROLLER_LIMITS)
    assert len(fig.axes) == 15 and fig.axes[2].get_title().startswith("jerk")
    jerk_lim = getattr(CONTROLLER_LIMITS, "jerk_array", None)
    for i in range(5):
        motor, link = fig.axes[3 * i + 2].lines[:2]
        assert len(motor.get_xdata()) == len(t) - 3
        assert_agree(motor.get_xdata(), (t[:-3] + t[3:]) / 2, "the jerk's times", atol=1e-15, rtol=0)
        expect = np.array([60.0 * (i + 1), -12.0 * (i + 1)])  # deg/s³, 6c
        if jerk_lim is not None:
            expect = expect / np.rad2deg(np.asarray(jerk_lim()).reshape(2, 5)[:, i])
        assert_agree(np.array([motor.get_ydata(), link.get_ydata()]), expect[:, None] * np.ones((2, len(t) - 3)),
                     f"axis {i + 1}", atol=1e-6, rtol=1e-6)
    plt.close(fig)


def test_the_limiting_constraint_counts_the_jerk_limits():
    """A stream whose speeds and accelerations stay below the active level (0.99) but whose
    motor-2 jerk reaches it at one setpoint in four is limited by that jerk; where nothing is
    active, the speed or acceleration used most is named with the share 0."""
    from irb6_plan.limit_quantities import CONSTRAINT_NAMES, JERK_NAMES
    from irb6_plan.report import _stream_limiting

    r = np.full((4, len(CONSTRAINT_NAMES)), 0.5)
    r[:, CONSTRAINT_NAMES.index("motor4_acceleration")] = 0.98
    jerk = np.zeros((4, len(JERK_NAMES)))
    jerk[1, JERK_NAMES.index("motor2_jerk")] = 0.9985
    assert _stream_limiting(r, jerk) == {"constraint": "motor2_jerk", "active_fraction": 0.25}
    assert _stream_limiting(r, np.zeros_like(jerk)) == {"constraint": "motor4_acceleration", "active_fraction": 0.0}


def test_the_limiting_line_gives_a_share_below_one_percent_in_words(written):
    """A constraint active at fewer than half a percent of the setpoints (a jerk's short ramps)
    reads "under 1%" of the time, not "0%"; at a half percent and above, the share rounded."""
    import dataclasses

    from irb6_plan.report import format_servo_summary

    _, sp = written
    lim = sp.summary.limiting
    line = {share: next(x for x in format_servo_summary(dataclasses.replace(
        sp.summary, limiting=dataclasses.replace(lim, constraint="motor2_jerk", active_fraction=share))).splitlines()
        if x.startswith("limiting:")) for share in (0.004, 0.006, 0.25)}
    assert line[0.004] == "limiting: motor2 jerk (at >= 99% of its limit for under 1% of the time)"
    assert line[0.006] == "limiting: motor2 jerk (at >= 99% of its limit for 1% of the time)"
    assert line[0.25].endswith("for 25% of the time)")
