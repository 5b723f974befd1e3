"""The IRp-6's motors in the core, the printed summaries and the servo messages. Expected
values are MRROC++'s numbers (github.com/ptroja/mrrocpp, commit 88872f46,
kinematic_model_irp6p_with_wrist.cc:230-242 for the motor limits), the documented
constants of params.py, or hand calculations in the docstrings."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import irb6_plan
from irb6_plan import IRB6, IRP6P, SingularState, UnreachableError, singular_states
from irb6_plan.trajectory_io import read_csv

ROOT = Path(__file__).resolve().parents[1]
MOTOR_LOWER = (-470.0, -110.0, -80.0, -70.0, -80.0)  # ww.cc:230-242 [rad from the encoder index]
MOTOR_UPPER = (450.0, 100.0, 100.0, 380.0, 490.0)

HEAD = """[robot]
model = "{model}"
[tool]
l6 = 0.0
lambda6 = 0.16
[generation]
kind = "rough"
DP = {dp}
DF = {df}
DFW = 2.0
{extra}
"""
FULCRUM = """[[fulcrum]]
position = [{p}]
T = {t}
orientation = {{ euler = [{e}] }}
"""
SEGMENT = """[[segment]]
shape = "line"
dT = 0.05
"""


def task_text(model, fulcrums, dp=0.0005, df=30.0, extra=""):
    """A task file: fulcrums (position, T, euler) joined by lines."""
    parts = [HEAD.format(model=model, dp=dp, df=df, extra=extra)]
    for i, (p, t, e) in enumerate(fulcrums):
        if i:
            parts.append(SEGMENT)
        parts.append(FULCRUM.format(p=p, t=t, e=e))
    return "\n".join(parts)


# A line across the front at z = 0.55 m with the tool tilted 30° from straight down: in its middle
# Θ'2 would pass below motor 2's lower limit, so PLAN2 corrects those fulcrums onto that bound.
CORR = task_text("irp6p", [("0.4596, 0.3857, 0.55", 0.0, '"auto", 150.0, 0.0'),
                           ("0.4596, -0.3857, 0.55", 2.0, '"auto", 150.0, 0.0')], dp=0.001, df=20.0)
LINE = task_text("irp6p", [("0.90, -0.05, 1.10", 0.0, '"auto", 90.0, 30.0'),
                           ("0.90, 0.05, 1.10", 1.0, '"auto", 90.0, 30.0')])
# The roll turns 0° -> 150° -> 300° down a vertical line (Θ'4 = 0): on the IRp-6 Θ'5 passes the
# 65° where its twin Θ'5 − 360° is admissible too, and beyond 294.4° it has to jump.
ROLL = [("0.90, 0.0, 1.10", 0.0, '"auto", 90.0, 0.0'), ("0.90, 0.0, 1.05", 1.0, '"auto", 90.0, 150.0'),
        ("0.90, 0.0, 1.00", 2.0, '"auto", 90.0, 300.0')]
# The paper's P (Θ = 359°: Θ'4 = −91°) and K.
PAPER = [("-0.60, 0.60, 1.0", 0.0, "135.0, 359.0, 0.0"), ("-0.65, 0.60, 1.0", 1.0, "137.29, 1.0, 180.0")]


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}, timeout=600)


def motors_of(cols) -> np.ndarray:
    return np.stack([cols[f"motor{i}_rad"] for i in range(1, 6)], -1)


# ----------------------------------------------------------------------------- item 3


def test_the_working_space_ends_a_stated_margin_inside_each_motor_limit():
    """Θ'2's working-space bounds come from motor 2's limits (−110, 100 rad) moved inwards by
    params.MOTOR_LIMIT_MARGIN_RAD = 1e-6 rad: a pose on a bound has motor 2 1e-6 rad inside."""
    from irb6_plan.actuators import motor_positions
    from irb6_plan.params import MOTOR_LIMIT_MARGIN_RAD

    assert MOTOR_LIMIT_MARGIN_RAD == 1e-6
    for bound, limit, sign in ((IRP6P.limits.lower[1], -110.0, 1.0), (IRP6P.limits.upper[1], 100.0, -1.0)):
        th = IRP6P.home_rad.copy()
        th[1] = bound
        m2 = float(motor_positions(th, robot=IRP6P)[1])
        assert sign * (m2 - limit) == pytest.approx(1e-6, abs=1e-11)


def test_a_correction_onto_a_motor_limit_stays_inside_it_in_every_file(tmp_path):
    """A line with 23 fulcrums corrected onto Θ'2's bound from motor 2. Every fulcrum and
    every servo setpoint has its motors within MRROC++'s limits, no tolerance (a correction onto the bound
    by rounding alone puts motor 2 at −110.00000000000004, its setpoints down to −110.0000000000091); the summaries'
    margins are >= 0 exactly where they say inside, and motor 2's is the stated 1e-6 rad."""
    (tmp_path / "corr.toml").write_text(CORR)
    r = cli("plan", "corr.toml", "-o", "corr.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = motors_of(read_csv(tmp_path / "corr.csv"))
    assert (m >= MOTOR_LOWER).all() and (m <= MOTOR_UPPER).all()
    assert m[:, 1].min() == pytest.approx(-110.0 + 1e-6, abs=1e-9)  # it does reach the bound
    rob = json.loads((tmp_path / "corr.csv.meta.json").read_text())["summary"]["robot"]
    assert rob["inside_motor_limits"] is True
    assert all(x["margin_rad"] >= 0 for x in rob["motors"])
    assert rob["motors"][1]["margin_rad"] == pytest.approx(1e-6, abs=1e-9)
    assert "motor 2: range -109.999999 .. " in r.stdout and "limits -110 .. 100, margin 1e-06" in r.stdout

    r = cli("servo", "corr.toml", "-o", "sp.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = motors_of(read_csv(tmp_path / "sp.csv"))
    assert (m >= MOTOR_LOWER).all() and (m <= MOTOR_UPPER).all()
    side = json.loads((tmp_path / "sp.csv.meta.json").read_text())["summary"]["robot"]
    assert side["inside_motor_limits"] is True and min(x["margin_rad"] for x in side["motors"]) >= 0
    assert side["motors"][1]["min_rad"] == m[:, 1].min()  # the sidecar reports the CSV's own numbers


def test_the_motor_check_says_inside_only_with_a_non_negative_margin():
    from irb6_plan.report import robot_check

    m = np.tile(np.array([0.0, -5.0, 0.0, 150.0, 300.0]), (3, 1))
    ok = robot_check(IRP6P, motor_rad=m)
    assert ok.inside_motor_limits and ok.motors[1].margin_rad == pytest.approx(105.0)
    m[1, 1] = -110.0 - 4e-14  # motor 2 beyond the limit by rounding
    bad = robot_check(IRP6P, motor_rad=m)
    assert not bad.inside_motor_limits and bad.motors[1].margin_rad < 0
    m[1, 1] = -110.0  # on the limit is inside
    assert robot_check(IRP6P, motor_rad=m).inside_motor_limits


# ----------------------------------------------------------------------------- items 4, 5, 6


def test_the_irp6p_joint_trajectory_names_urdf_and_controller_joints_apart(tmp_path):
    """The JSON's joint_names/points stay the URDF's (q3 = Θ'3 − Θ'2); its ``controller`` key
    carries MRROC++'s motors (motor 5 = 314.665 − 76.8·Θ'5 − 128·Θ'4, 5dof.cc:42, ww.cc:164-167)
    and relative joints (q3 = Θ'3 − Θ'2 − 90°), under names of their own, as the CSV has them."""
    (tmp_path / "l.toml").write_text(LINE)
    assert cli("servo", "l.toml", "-o", "sp.json", "-q", cwd=tmp_path).returncode == 0
    assert cli("servo", "l.toml", "-o", "sp.csv", "-q", cwd=tmp_path).returncode == 0
    js = json.loads((tmp_path / "sp.json").read_text())
    cols = read_csv(tmp_path / "sp.csv")
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    ctl = js["controller"]
    assert js["joint_names"] == [f"joint{i}" for i in range(1, 6)]
    assert ctl["model"] == "irp6p" and not set(ctl["joint_names"]) & set(js["joint_names"])
    assert ctl["motor_names"] == [f"motor{i}" for i in range(1, 6)]
    q = np.array([p["positions"] for p in js["points"]])
    assert np.allclose(q[:, 2], link[:, 2] - link[:, 1], atol=1e-12)  # the URDF's
    mj = np.array(ctl["motor_positions_rad"])
    cj = np.array(ctl["joint_positions_rad"])
    assert mj.shape == cj.shape == (len(js["points"]), 5)
    assert np.allclose(cj[:, 2], link[:, 2] - link[:, 1] - math.pi / 2, atol=1e-12)
    assert np.allclose(mj[:, 4], 314.665 - 76.8 * link[:, 4] - 128.0 * link[:, 3], atol=1e-8)
    assert np.array_equal(mj, motors_of(cols))
    assert np.array_equal(cj, np.stack([cols[f"joint{i}_rad"] for i in range(1, 6)], -1))


def test_the_irb6_joint_trajectory_keeps_its_keys(tmp_path):
    (tmp_path / "l.toml").write_text(LINE.replace('model = "irp6p"', 'model = "irb6"'))
    assert cli("servo", "l.toml", "-o", "sp.json", "-q", cwd=tmp_path).returncode == 0
    assert set(json.loads((tmp_path / "sp.json").read_text())) == {"header", "joint_names", "points"}


def test_plan_and_servo_name_the_arm_and_each_motor(tmp_path):
    (tmp_path / "l.toml").write_text(LINE)
    for cmd in ("plan", "servo"):
        r = cli(cmd, "l.toml", "-o", f"{cmd}.csv", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert "robot: irp6p (IRp-6" in r.stdout and "MRROC++" in r.stdout
        for i in range(5):
            assert re.search(rf"motor {i + 1}: range \S+ \.\. \S+, limits {MOTOR_LOWER[i]:g} \.\. "
                             rf"{MOTOR_UPPER[i]:g}, margin \S+", r.stdout), (cmd, i)
    r = cli("plan", str(ROOT / "examples" / "paper_example.toml"), "-o", str(tmp_path / "p.csv"), cwd=tmp_path)
    assert r.returncode == 0 and "robot: irb6 (ASEA IRb-6" in r.stdout and "motor 1: range" not in r.stdout


def test_task_timing_does_not_call_a_limit_limiting_that_the_stream_uses_at_47_percent(tmp_path):
    """That line at task timing uses at most 0.4713 of a limit (motor 1's acceleration):
    no limit is active (>= 99%), so nothing limits the stream, and the line does not say "motor1
    acceleration (at >= 99% of its limit for 39% of the time)", which is the time-optimal law's."""
    (tmp_path / "l.toml").write_text(LINE.replace('90.0, 30.0', '90.0, 0.0'))
    r = cli("servo", "l.toml", "-o", "sp.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    side = json.loads((tmp_path / "sp.csv.meta.json").read_text())["summary"]
    assert side["largest_peak_ratio"] < 0.99
    assert side["limiting"]["active_fraction"] == 0.0
    ratios = side["peak_ratio"]
    assert side["limiting"]["constraint"] == max(ratios, key=ratios.get)
    largest = re.search(r"largest use of a limit: ([0-9.]+) \((.+)\)", r.stdout)
    assert "limiting: none (no limit is used to 99%" in r.stdout
    assert f"the nearest is {largest.group(2)} at {float(largest.group(1)):.0%}" in r.stdout
    # the fastest timing is limited: its limiting constraint is the most used in the stream itself,
    # near its limit (the stream is smoothed to the jerk limits, which hold it a little below: 97 %)
    r = cli("servo", "l.toml", "-o", "f.csv", "--timing", "fastest", cwd=tmp_path)
    side = json.loads((tmp_path / "f.csv.meta.json").read_text())["summary"]
    ratios = side["peak_ratio"]
    assert side["limiting"]["constraint"] == max(ratios, key=ratios.get) and side["largest_peak_ratio"] >= 0.95
    assert "smoothed to the jerk limits" in r.stdout or side["limiting"]["active_fraction"] > 0


# ----------------------------------------------------------------------------- item 8


def test_refusals_name_the_joint_or_motor_and_print_euler_angles_near_the_users(tmp_path):
    """P (Θ = 359°) needs Θ'4 = −91° < −90° on the IRp-6; with P tilted to Θ = 0° K needs motor 2
    at 101.95 rad > 100 rad (docs/paper-example.md). On the IRb-6 Θ = 357° needs Θ'4 = −93° <
    −92°, and the nearest pose (Θ'4 = −92°) is Θ = 358° written as [135, 358, 0], not as its ZYZ
    twin [−45, 2, −180]."""
    (tmp_path / "p.toml").write_text(task_text("irp6p", PAPER, dp=0.0002, df=60.0))
    r = cli("plan", "p.toml", "-o", "p.csv", cwd=tmp_path)
    assert r.returncode == 2
    assert "fulcrum[0]" in r.stderr and "Θ'4 = -91.000° < -90° (lower joint limit)" in r.stderr
    assert "euler = [135.0000, 360.0000, 0.0000] deg" in r.stderr
    assert "at link coordinates [135.000, -54.650, 29.126, -90.000, 360.000] deg" in r.stderr
    tilted = [(PAPER[0][0], 0.0, "135.0, 0.0, 0.0"), PAPER[1]]
    (tmp_path / "k.toml").write_text(task_text("irp6p", tilted, dp=0.0002, df=60.0))
    r = cli("plan", "k.toml", "-o", "k.csv", cwd=tmp_path)
    assert r.returncode == 2 and "fulcrum[1]" in r.stderr
    assert re.search(r"motor 2 = 101\.9\d\d rad > 100 rad \(upper motor position limit\)", r.stderr), r.stderr
    assert "euler = [137.2906, 2.5978, 180.0000] deg" in r.stderr  # the user's Ψ = 180°, not −180°
    b = [(PAPER[0][0], 0.0, "135.0, 357.0, 0.0"), ("-0.65, 0.60, 1.0", 1.0, "137.29, 1.0, 180.0")]
    (tmp_path / "b.toml").write_text(task_text("irb6", b, dp=0.0002, df=60.0))
    r = cli("plan", "b.toml", "-o", "b.csv", cwd=tmp_path)
    assert r.returncode == 2 and "Θ'4 = -93.000° < -92° (lower joint limit)" in r.stderr
    assert "euler = [135.0000, 358.0000, 0.0000] deg" in r.stderr
    assert "e+0" not in r.stderr and "-0.000]" not in r.stderr and "-0.000," not in r.stderr


def test_limit_violations_of_a_pose():
    from irb6_plan.actuators import limit_violations

    th = np.deg2rad([0.0, -90.0, 0.0, -91.0, 0.0])
    assert limit_violations(th) == []  # inside the IRb-6's ±92°
    out = limit_violations(th, robot=IRP6P)
    assert "Θ'4 = -91.000° < -90° (lower joint limit)" in out
    th = np.deg2rad([0.0, -49.0, 0.0, 0.0, 0.0])
    out = limit_violations(th, robot=IRP6P)
    assert "Θ'2 = -49.000° > -50° (upper joint limit)" in out
    assert any(s.startswith("motor 2 = ") and s.endswith("rad > 100 rad (upper motor position limit)") for s in out)
    assert limit_violations(IRP6P.home_rad, robot=IRP6P) == []


def test_unreachable_error_keeps_the_nearest_pose():
    from irb6_plan.plan2.mfp import resolve_mfp
    from irb6_plan.task import DefinedOrientation, MainFulcrum

    f = MainFulcrum((-0.6, 0.6, 1.0), 0.0, DefinedOrientation((135.0, 359.0, 0.0)))
    with pytest.raises(UnreachableError, match=r"Θ'4 = -91\.000° < -90°") as e:
        resolve_mfp(0, f, irb6_plan.Tool(0.0, 0.16), 1e-9, "P", robot=IRP6P)
    assert e.value.nearest is not None


# ----------------------------------------------------------------------------- item 9


def test_theta5_double_is_the_window_edge_on_both_arms():
    """IRb-6: Θ'5 = −90° ≡ 270° (its 360° window's edges) is the state, −80° is not. IRp-6:
    Θ'5 = −100° at Θ'4 = 0 has an admissible twin (260° < 294.4°) but is no edge: not flagged;
    Θ'5 on the lower edge (theta5_bounds) is."""
    b = np.deg2rad([[0, -90, 0, 0, -90], [0, -90, 0, 0, 270], [0, -90, 0, 0, -80]])
    flags = singular_states(b)
    assert [bool(f & SingularState.THETA5_DOUBLE) for f in flags] == [True, True, False]
    lo5, _ = IRP6P.limits.theta5_bounds(0.0)
    p = np.deg2rad([[0, -90, 0, 0, -100], [0, -90, 0, 0, 0]])
    p = np.vstack([p, [0, -math.pi / 2, 0, 0, lo5]])
    flags = singular_states(p, robot=IRP6P)
    assert [bool(f & SingularState.THETA5_DOUBLE) for f in flags] == [False, False, True]
    # the one-pose inverse flags as the batched one
    for row in p:
        T = irb6_plan.forward_kinematics(row, irb6_plan.FLANGE, robot=IRP6P)
        one = irb6_plan.inverse_kinematics(T, irb6_plan.FLANGE, robot=IRP6P)
        many = irb6_plan.inverse_kinematics(T[None], irb6_plan.FLANGE, robot=IRP6P)
        assert int(one.states) == int(many.states[0])


def test_the_irp6p_roll_is_not_a_flood_of_singular_fulcrums(tmp_path):
    """A long roll: 169 fulcrums "at a singular state" before, all theta5_double in the
    twins' overlap; none needs a choice, so none is one now."""
    (tmp_path / "r.toml").write_text(task_text("irp6p", ROLL))
    r = cli("plan", "r.toml", "-o", "r.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "fulcrums at a singular state" not in r.stdout
    assert not any("theta5_double" in str(s) for s in read_csv(tmp_path / "r.csv")["singular_states"])


# ----------------------------------------------------------------------------- item 10


@pytest.mark.parametrize("model, edge", [("irb6", 270.0), ("irp6p", 294.435)])
def test_one_window_event_one_span_and_its_edge(tmp_path, model, edge):
    """The window crossing and the jump are one event with one time span; the message names
    the edge passed: 270° on the IRb-6, 294.435° on the IRp-6 at Θ'4 = 0 (docs/model.md:
    Θ'5 ∈ [−130.8°, 294.4°] there); "the paper's behaviour" only for the paper's arm."""
    (tmp_path / "r.toml").write_text(task_text(model, ROLL))
    r = cli("plan", "r.toml", "-o", "r.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    edge_line = re.search(r"window edge in segment 1 \(t = (\S+)\.\.(\S+) s\): Θ'5 passes its upper edge "
                          r"(\S+) deg \(at Θ'4 = 0\.000 deg", r.stdout)
    jump_line = re.search(r"window jump between fulcrums \d+ and \d+ \(t = (\S+)\.\.(\S+) s\)", r.stdout)
    assert edge_line and jump_line, r.stdout
    assert edge_line.group(1, 2) == jump_line.group(1, 2)
    assert float(edge_line.group(3)) == pytest.approx(edge, abs=1e-3)
    assert ("the paper's behaviour" in r.stdout) == (model == "irb6")
    meta = json.loads((tmp_path / "r.csv.meta.json").read_text())["summary"]
    w, = meta["window_crossings"]
    jump = [e for e in meta["singular_events"] if e["state"] == "theta5_window_jump"][0]
    assert w["t_s"] == jump["t_s"] and w["link5_jump_deg"] == jump["link5_deg"]
    assert w["edge_deg"] == pytest.approx(edge, abs=1e-3)


def test_a_summary_without_the_new_fields_still_reads():
    """Files written before a field was added (the window's edge, the setpoints' robot) read
    back with its default; an unknown key is still an error."""
    from irb6_plan.summary import WindowCrossing, record_from_json

    old = {"segment": 0, "t_s": [0.1, 0.2], "chosen": "jump", "by": "policy jump", "link5_jump_deg": [270.0, -75.0],
           "stay_possible": True, "stay_reason": ""}
    w = record_from_json(WindowCrossing, old)
    assert w.edge_deg is None and w.theta4_deg is None
    with pytest.raises(KeyError):
        record_from_json(WindowCrossing, dict(old, extra=1))
    with pytest.raises(KeyError):
        record_from_json(WindowCrossing, {k: v for k, v in old.items() if k != "chosen"})


# ----------------------------------------------------------------------------- item 15


def test_controller_functions_default_to_the_irb6_and_say_what_it_lacks():
    th = IRB6.home_rad
    with pytest.raises(ValueError, match="no synchro"):
        irb6_plan.motor_positions(th)
    with pytest.raises(ValueError, match="no motor position limits"):
        irb6_plan.motor_limit_check(th)
    T = irb6_plan.forward_kinematics(th, irb6_plan.FLANGE)
    assert np.array_equal(irb6_plan.controller_frame(T), T)  # the IRb-6's frame is R5
    assert np.array_equal(irb6_plan.from_controller_frame(T), T)
    assert irb6_plan.controller_tool(0.1, 0.2) == irb6_plan.Tool(0.1, 0.2)
    # the IRp-6's: R5·Rz(180°), Tool(l6 = −tx)
    C = irb6_plan.controller_frame(T, robot=IRP6P)
    assert np.allclose(C[:3, 0], -T[:3, 0]) and np.allclose(C[:3, 2], T[:3, 2])
    assert irb6_plan.controller_tool(0.1, 0.2, robot=IRP6P) == irb6_plan.Tool(-0.1, 0.2)
    assert irb6_plan.motor_limit_check(th, robot=IRP6P)
    for name in ("motor_positions", "motor_limit_check", "controller_joints", "controller_frame",
                 "from_controller_frame", "controller_tool"):
        assert name in irb6_plan.__all__
    with pytest.raises(TypeError):
        irb6_plan.controller_frame(T, IRP6P)  # robot= is keyword-only, as everywhere

