"""The IRp-6 in the servo's limiting line, the plot sheet, the summary's tables and the faces.
Expected values are independent: finite differences of the written CSV against the limits in
its sidecar, MRROC++'s motor limits (github.com/ptroja/mrrocpp, commit 88872f46,
kinematic_model_irp6p_with_wrist.cc:230-242), or hand calculations in the docstrings."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# "corr180": examples/correction_free.toml with the tool rolled 180° on the IRp-6.
# Its line's middle is corrected onto Θ'2's IRp-6 bound (motor 2 at −110 rad, Θ'2 = −125.374°):
# a corner in motor space where the time-optimal motion nearly stops.
CORR180 = (ROOT / "examples" / "correction_free.toml").read_text().replace("psi = 0.0", "psi = 180.0") + \
    '\n[robot]\nmodel = "irp6p"\n'


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}, timeout=600)


def finite_difference_use(csv: Path, order: int = 2) -> float:
    """The largest |difference of ``order``| / period^order of the motor columns over their
    acceleration (2) or jerk (3) limits, from the CSV and its sidecar alone (at rest before and
    after, for the jerk)."""
    d = np.genfromtxt(csv, delimiter=",", names=True)
    limits = json.loads(Path(str(csv) + ".meta.json").read_text())["limits"]
    h = d["t_s"][1] - d["t_s"][0]
    q = np.column_stack([d[f"act{i}_deg"] for i in range(1, 6)])
    if order == 3:
        q = np.vstack([q[:1], q[:1], q, q[-1:], q[-1:]])
    a = np.diff(q, order, axis=0) / h**order
    key = "motor_acceleration_deg_s2" if order == 2 else "motor_jerk_deg_s3"
    return float((np.abs(a) / np.asarray(limits[key])).max())


def test_a_time_optimal_stream_through_a_motor_limit_corner_uses_its_limits(tmp_path):
    """Fastest timing is time-optimal: some motor's acceleration or jerk (the moving average's
    window of one rise time makes the jerk bind where the acceleration turns), measured by finite
    differences of the written stream, reaches its limit (to within the 1e-3 safety margin, the
    period's rounding and the finite difference), not a stream slowed uniformly (by 2.65 %: 9.752 s
    instead of 9.51 s, using 0.9486 of the limit); and the line never says "the task's times set
    the pace", which fastest timing has not."""
    (tmp_path / "c.toml").write_text(CORR180)
    for timing in ("fastest", "task"):
        r = cli("servo", "c.toml", "--timing", timing, "-o", f"{timing}.csv", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        use = finite_difference_use(tmp_path / f"{timing}.csv")
        jerk = finite_difference_use(tmp_path / f"{timing}.csv", 3)
        assert use <= 1.0 + 1e-3 and jerk <= 1.0 + 1e-3 and max(use, jerk) >= 0.99, (timing, use, jerk)
        assert "the task's times set the pace" not in r.stdout
        side = json.loads((tmp_path / f"{timing}.csv.meta.json").read_text())["summary"]
        assert max(side["largest_peak_ratio"], *side["peak_jerk_ratio"].values()) >= 0.99
        line = next(x for x in r.stdout.splitlines() if x.startswith("limiting: "))
        worded = "(at >= 99%" if side["limiting"]["active_fraction"] > 0 else "(the most used"
        assert line.startswith(f"limiting: {side['limiting']['constraint'].replace('_', ' ')} {worded}")
        if timing == "task":  # the stretch names a limit the stream uses to >= 99 %, or its most used
            st = side["stretches"][0]
            assert side["peak_ratio"][st["limiting"]] >= min(0.99, side["largest_peak_ratio"]), st


def test_fastest_timing_below_99_percent_does_not_blame_the_task_times(tmp_path):
    """The summary's wording when a time-optimal stream stays under 99 % (as a uniformly
    slowed corr180 stream does, at 0.9486): it names the limit used most and why, never the task's times."""
    import dataclasses

    from irb6_plan.report import format_servo_summary
    from irb6_plan.setpoints_io import read_setpoints

    (tmp_path / "c.toml").write_text(CORR180)
    assert cli("servo", "c.toml", "--timing", "fastest", "-o", "f.csv", cwd=tmp_path).returncode == 0
    summary = read_setpoints(tmp_path / "f.csv").summary
    below = dataclasses.replace(summary, limiting=dataclasses.replace(summary.limiting, active_fraction=0.0),
                                largest_peak_ratio=0.9486)
    text = format_servo_summary(below)
    assert "the task's times set the pace" not in text
    worst = max(dataclasses.asdict(summary.peak_ratio).items(), key=lambda kv: kv[1])[0]
    assert f"limiting: {worst.replace('_', ' ')} (the most used, at 95%" in text


def test_the_plot_sheet_has_one_time_axis_labelled_under_each_column(tmp_path):
    """Every panel spans the same times over the same width of its column; the bottom panel of
    each column (σ_min on the left; on the right the motors' panel, which the IRp-6's sheet adds
    under Θ'5) shows the time tick labels; no title runs
    past its column; the Θ'i titles give a distance from the nearest limit. corr180's Θ'2 lies
    on its bound (motor 2 at −110 rad) in the middle: 0° from it."""
    import matplotlib

    matplotlib.use("Agg")
    from irb6_plan.plan2 import plan
    from irb6_plan.plots import plot_trajectory
    from irb6_plan.task_io import load_task

    (tmp_path / "c.toml").write_text(CORR180)
    fig = plot_trajectory(plan(load_task(tmp_path / "c.toml")))
    fig.canvas.draw()
    ax = {a.get_label(): a for a in fig.axes}
    left = ["position", "deviation", "orientation", "actuators", "distance", "sigma"]
    for name in left[1:]:
        assert ax[name].get_position().x0 == ax["position"].get_position().x0
        assert ax[name].get_position().x1 == ax["position"].get_position().x1
    for name in ax:
        assert ax[name].get_xlim() == ax["position"].get_xlim()
    renderer = fig.canvas.get_renderer()
    for bottom in ("sigma", "motors"):
        shown = [t for t in ax[bottom].get_xticklabels() if t.get_visible() and t.get_text()]
        assert len(shown) >= 3, bottom
        assert ax[bottom].get_xlabel() == "t [s]"
    width = fig.bbox.width
    for name in [f"link{i}" for i in range(1, 6)]:
        box = ax[name].title.get_window_extent(renderer)
        assert box.x0 >= ax["position"].get_window_extent(renderer).x1 and box.x1 <= width, name
        assert "° from its nearest limit" in ax[name].get_title() and "nearest limit " not in ax[name].get_title()
    assert ax["link2"].get_title().endswith(": 0° from its nearest limit")


def test_the_corrections_table_names_motor_2_and_the_singular_list_says_how_many_more(tmp_path):
    """corr180's corrections put motor 2 on its lower limit, −110 rad (MRROC++'s ww.cc:230-242),
    which is Θ'2 = −125.374°, not Θ'2's −130° joint limit: the table says "motor 2", and each
    such fulcrum's motor2_rad in the CSV is −110 rad to within the 1e-6 rad margin. Θ'4 is on
    its own joint limit −90°. 59 fulcrums are singular, 5 are printed: "... and 54 more". The
    IRb-6 has no motor limits: its table names joints only."""
    from irb6_plan.trajectory_io import read_csv

    (tmp_path / "c.toml").write_text(CORR180)
    r = cli("plan", "c.toml", "-o", "c.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    cols = read_csv(tmp_path / "c.csv")
    rows = [line.split() for line in r.stdout.splitlines() if line.strip().endswith("motor 2,Θ'4")]
    assert len(rows) == 10
    for row in rows:
        k = int(row[0]) - 1
        assert abs(cols["motor2_rad"][k] - (-110.0)) <= 1.1e-6 and cols["link4_deg"][k] == -90.0
    count = int(re.search(r"fulcrums at a singular state: (\d+)", r.stdout).group(1))
    shown = len(re.findall(r"^  fulcrum \d+ \(", r.stdout, flags=re.M))
    assert shown == 5 and f"  ... and {count - 5} more" in r.stdout
    r = cli("plan", str(ROOT / "examples" / "correction_free.toml"), "-o", "b.csv", cwd=tmp_path)
    assert "motor " not in r.stdout.split("corrections into the working space")[1].split("Pinocchio")[0]


def test_the_dialog_names_its_arm_and_checks_each_mfp_on_it():
    """``dialog --robot irp6p``: the banner names the IRp-6, and the paper's P (Θ = 359°) is
    refused as soon as it is entered because on the IRp-6 it needs Θ'4 = −91° < −90° (the
    IRb-6 takes it: its Θ'4 goes to −92°, tests/test_cli.py); the task is the IRp-6's."""
    from irb6_plan import IRP6P
    from irb6_plan.dialog import run_dialog

    answers = iter(["0", "0.16", "0.0005", "2",
                    "-0.6 0.6 1", "0", "yes", "no", "135 359 0",  # refused on the IRp-6
                    "0.90 -0.05 1.10", "0", "yes", "no", "-3.1798 90 30", "line", "0.05",
                    "0.90 0.05 1.10", "1", "yes", "no", "3.1798 90 30",
                    "30", "free"])
    out: list[str] = []
    task, text = run_dialog(input_fn=lambda prompt: (out.append(prompt), next(answers))[1],
                            print_fn=lambda *a: out.append(" ".join(map(str, a))), robot=IRP6P)
    assert out[0].startswith("PLAN2 for the irp6p (IRp-6 (postument)")
    said = "\n".join(out)
    assert "not accepted: MFP 1: outside the irp6p's" in said and "Θ'4 = -91.000° < -90°" in said
    assert task.robot is IRP6P and 'model = "irp6p"' in text


def test_view_pose_outside_the_working_space_names_the_limit_and_the_value(tmp_path):
    """Θ' = (0, −90, 0, −91, 0)° on the IRp-6: Θ'4 = −91° is below its −90° joint limit
    (MRROC++ ww.cc), and at Θ'4 = −91° Θ'5 must be at least −130.807° + 91°/0.6 = 20.86°
    (the roll motor's limit, docs/model.md), so Θ'5 = 0 puts motor 5 past its limit too."""
    r = cli("view", "--pose", "0,-90,0,-91,0", "--robot", "irp6p", "--html", "v.html", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "outside the irp6p's working space: Θ'4 = -91.000° < -90° (lower joint limit)" in r.stderr
    assert "motor 5 = " in r.stderr and "motor position limit" in r.stderr


def test_the_html_page_names_the_arm_and_shows_the_irp6_motor_positions(tmp_path):
    """The page of an IRp-6 plan names the arm (its title, its legend's data) and its readout
    carries the motor positions, the CSV's motor1_rad..motor5_rad at the first fulcrum."""
    from irb6_plan.trajectory_io import read_csv

    (tmp_path / "c.toml").write_text(CORR180)
    assert cli("plan", "c.toml", "-o", "c.csv", "-q", cwd=tmp_path).returncode == 0
    r = cli("view", "c.csv", "--html", "c.html", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "c.html").read_text()
    assert "<title>irb6_plan: c.csv on the irp6p</title>" in text
    page = json.loads(text.split("var IRB6_PAGE = ", 1)[1].split(";\n", 1)[0].replace("<\\/", "</"))
    assert page["arm"].startswith("irp6p: IRp-6 (postument)")
    cols = read_csv(tmp_path / "c.csv")
    first = [cols[f"motor{i}_rad"][0] for i in range(1, 6)]
    assert np.allclose(page["readout"]["motor_rad"][0], first, atol=1e-4)


def test_setpoints_carry_the_controllers_motor_positions_and_joints(tmp_path):
    """Setpoints.motor_rad / controller_joint_rad are the CSV's motor*_rad / joint*_rad columns
    (as Trajectory's are); None on the IRb-6, whose setpoints are refused with them (the record
    is built whole by its builder). q3 = Θ'3 − Θ'2 − 90° checked from the links."""
    from irb6_plan.setpoints_io import read_setpoints

    (tmp_path / "c.toml").write_text(CORR180)
    assert cli("servo", "c.toml", "--timing", "fastest", "-o", "s.csv", "-q", cwd=tmp_path).returncode == 0
    sp = read_setpoints(tmp_path / "s.csv")
    d = np.genfromtxt(tmp_path / "s.csv", delimiter=",", names=True)
    assert np.allclose(sp.motor_rad, np.column_stack([d[f"motor{i}_rad"] for i in range(1, 6)]), atol=1e-9)
    q3 = np.deg2rad(d["link3_deg"] - d["link2_deg"] - 90.0)
    assert np.allclose(sp.controller_joint_rad[:, 2], q3, atol=1e-12)
    import dataclasses

    from irb6_plan import IRB6
    irb6 = dataclasses.replace(sp.task, robot=IRB6)
    with pytest.raises(ValueError, match="controller"):
        dataclasses.replace(sp, task=irb6)
    bare = dataclasses.replace(sp, task=irb6, motor_rad=None, controller_joint_rad=None)
    assert "motor1_rad" not in bare.columns() and "motor1_rad" in sp.columns()


def test_the_irp6_urdf_comment_and_the_help_texts(tmp_path):
    """The IRp-6's URDF speaks of the IRp-6's torques; the IRb-6's file is unchanged (its
    generator's test); plot and view list every input they accept."""
    assert "the IRp-6's joint torques" in (ROOT / "robots" / "irp6p.urdf").read_text()
    assert "the IRb-6's joint torques" in (ROOT / "robots" / "irb6.urdf").read_text()
    for cmd in ("plot", "view"):
        r = cli(cmd, "--help", cwd=tmp_path)
        flat = " ".join(r.stdout.split())
        assert ".toml" in flat and ".csv, .json or .npz" in flat and "setpoint CSV" in flat, cmd


def test_the_docs_describe_the_tool_not_its_history():
    """No "earlier version", "old camera" or superseded measurement in the docs; the angle rule
    matches the task reader (360° is accepted: any angle within ±1e6°, reduced to one turn); the
    README names every command that takes --robot (from the CLI's own parser)."""
    import argparse

    from irb6_plan.cli import build_parser
    from irb6_plan.task_io import parse_task

    docs = {p.name: p.read_text() for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]}
    for name, text in docs.items():
        flat = " ".join(text.split())
        for phrase in ("An earlier version", "an earlier version", "with the old", "it was 1378 MB",
                       "(44 s before)", "used to run"):
            assert phrase not in flat, (name, phrase)
    assert "[0°, 360°)" not in docs["model.md"]
    assert "any angle within ±10⁶°; it is reduced to one turn" in " ".join(docs["model.md"].split())
    task = parse_task({"tool": {"l6": 0.0, "lambda6": 0.16}, "generation": {"kind": "free", "DP": 0.001, "DF": 20.0},
                       "fulcrum": [{"position": [-0.6, 0.6, 1.0], "T": 0.0, "orientation": {"euler": [135, 360, 0]}},
                                   {"position": [-0.65, 0.6, 1.0], "T": 1.0, "orientation": {"euler": [135, 361, 0]}}],
                       "segment": [{"shape": "line", "dT": 0.5}]})
    assert task.fulcrums[0].orientation.euler_deg[1] == 0.0 and task.fulcrums[1].orientation.euler_deg[1] == 1.0
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    takes = [name for name, p in sub.choices.items() if any("--robot" in a.option_strings for a in p._actions)]
    readme = " ".join(docs["README.md"].split())
    sentence = readme.split("take `--robot`")[0].rsplit("file;", 1)[1]
    assert sorted(re.findall(r"`([a-z]+)`", sentence)) == sorted(takes)
