"""The faces and the command line with the IRp-6 variant: each of
these is tested (plot drew the IRb-6's bands, view read setpoints as the IRb-6's, --robot missing on plan,
plot and study, argparse errors on two lines, no ``python -m irb6_plan``)."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import IRP6P_LINE_BODY

from irb6_plan import read_trajectory
from irb6_plan.cli import main
from irb6_plan.params import IRB6, IRP6P

ROOT = Path(__file__).resolve().parents[1]

TASK = "{robot}" + IRP6P_LINE_BODY
IRP6P_TABLE = '[robot]\nmodel = "irp6p"\n\n'


def _task(tmp_path, name="t.toml", robot=IRP6P_TABLE) -> Path:
    p = tmp_path / name
    p.write_text(TASK.format(robot=robot))
    return p


def _page(html: str) -> dict:
    return json.loads(re.search(r"var IRB6_PAGE = (\{.*?\});\n", html, re.S).group(1))


def _axis(fig, name: str):
    return [ax for ax in fig.axes if ax.get_label() == name][0]


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("irb6-plan: error: "), err
    return lines[0]


# ------------------------------------------------------------------------------------- plot


def _captured_plot(monkeypatch, argv) -> object:
    """Run ``plot`` in-process and return the matplotlib Figure it saved."""
    from irb6_plan import plots

    seen = {}

    def save(fig, path):
        seen["fig"] = fig
        return Path(path)

    monkeypatch.setattr(plots, "_save", save)
    assert main(argv) == 0
    return seen["fig"]


def test_plot_draws_the_irp6p_working_space_and_its_moving_roll_band(tmp_path, monkeypatch):
    """docs/model.md "IRp-6 variant": with the motor limits Θ'2 ∈ [−125.37°, −51.93°], Θ'4 ∈
    [−90°, 92°], and Θ'5's interval moves with Θ'4: [−130.8°, 294.4°] at Θ'4 = 0 (Θ'5 + Θ'4/0.6
    in [−2.28301, 5.13887] rad). The IRb-6's bands would be [−130°, −50°], ±92°, [−90°, 270°]."""
    task = _task(tmp_path)
    csv = tmp_path / "p.csv"
    assert main(["plan", str(task), "-o", str(csv), "-q"]) == 0
    fig = _captured_plot(monkeypatch, ["plot", str(csv), "-o", str(tmp_path / "f.png"), "-q"])
    assert "[-125.37" in _axis(fig, "link2").get_title() and "-51.92" in _axis(fig, "link2").get_title()
    assert "[-90°, 92°]" in _axis(fig, "link4").get_title()
    ax5 = _axis(fig, "link5")
    assert "move with Θ'4" in ax5.get_title()
    from irb6_plan.trajectory_io import read_csv

    cols = read_csv(csv)  # the band's edges, as drawn, against the documented Θ'5 + Θ'4/0.6 range
    t4 = np.deg2rad(cols["link4_deg"])
    lo_line, hi_line = ax5.lines[0], ax5.lines[1]
    assert np.asarray(lo_line.get_ydata()) == pytest.approx(np.rad2deg(-2.28301 - t4 / 0.6), abs=1e-3)
    assert np.asarray(hi_line.get_ydata()) == pytest.approx(np.rad2deg(5.13887 - t4 / 0.6), abs=1e-3)
    # the same task on the IRb-6 keeps its own bands
    irb = _task(tmp_path, "b.toml", robot="")
    assert main(["plan", str(irb), "-o", str(tmp_path / "b.csv"), "-q"]) == 0
    fig = _captured_plot(monkeypatch, ["plot", str(tmp_path / "b.csv"), "-o", str(tmp_path / "g.png"), "-q"])
    assert "[-130°, -50°]" in _axis(fig, "link2").get_title()
    assert "[-90°, 270°]" in _axis(fig, "link5").get_title()


def test_plot_nearest_limit_is_zero_on_the_irp6p_motor_2_limit():
    """A fulcrum on motor 2's lower limit (Θ'2 = −125.374°, docs/model.md) is 0° from its limit
    on the IRp-6 (the IRb-6's −130° would say 4.63°)."""
    from irb6_plan.plots import plot_columns

    lo2 = math.degrees(IRP6P.limits.lower[1])
    assert lo2 == pytest.approx(-125.374, abs=5e-4)
    n = 5
    cols = {"t_s": np.linspace(0, 1, n), "kind": np.array(["MFP"] + ["AFP"] * (n - 2) + ["MFP"]),
            "x_m": np.zeros(n), "y_m": np.zeros(n), "z_m": np.zeros(n), "phi_deg": np.zeros(n),
            "theta_deg": np.zeros(n), "psi_deg": np.zeros(n), "path_distance_m": np.zeros(n),
            "tube_distance_m": np.zeros(n), "sigma_min": np.ones(n), "singular_states": np.array([""] * n)}
    for i, v in enumerate((0.0, lo2, 0.0, 0.0, 0.0)):
        cols[f"link{i + 1}_deg"] = np.full(n, v)
        cols[f"act{i + 1}_deg"] = np.zeros(n)
    fig = plot_columns(cols, limits=IRP6P.limits)
    assert ": 0° from its nearest limit" in _axis(fig, "link2").get_title()
    assert ": 4.63° from its nearest limit" in _axis(plot_columns(cols, limits=IRB6.limits), "link2").get_title()


def test_plot_robot_option_and_its_contradiction(tmp_path, capsys):
    task = _task(tmp_path, robot="")
    csv = tmp_path / "p.csv"
    assert main(["plan", str(task), "-o", str(csv), "-q", "--robot", "irp6p"]) == 0
    assert "motor1_rad" in csv.read_text().splitlines()[0]  # planned for the IRp-6
    capsys.readouterr()
    assert main(["plot", str(csv), "-o", str(tmp_path / "f.png"), "--robot", "irb6"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert str(csv) in line and "drop --robot or use --robot irp6p" in line
    assert not (tmp_path / "f.png").exists()
    assert main(["plot", str(csv), "-o", str(tmp_path / "f.png"), "--robot", "irp6p", "-q"]) == 0


# ------------------------------------------------------------------------------------- view


def test_view_of_setpoints_takes_the_arm_from_their_sidecar(tmp_path, capsys):
    """The readout's Θa5 of IRp-6 setpoints is k4·(0.6·Θ'5 + Θ'4), k4 = −128 (MRROC++
    gear[4] = −76.8 = −128·0.6), not the IRb-6's 19/32."""
    task = _task(tmp_path)
    sp = tmp_path / "sp.csv"
    assert main(["servo", str(task), "-o", str(sp), "-q"]) == 0
    html = tmp_path / "v.html"
    assert main(["view", str(sp), "--html", str(html)]) == 0
    r = _page(html.read_text())["readout"]
    link = np.array(r["link_deg"])
    act = np.array(r["actuator_deg"])
    assert act[:, 4] == pytest.approx(-128.0 * (0.6 * link[:, 4] + link[:, 3]), abs=0.05)  # the readout's rounding
    assert not act[:, 4] == pytest.approx(-128.0 * (19 / 32 * link[:, 4] + link[:, 3]), abs=1.0)
    capsys.readouterr()
    assert main(["view", str(sp), "--html", str(html), "--robot", "irb6"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert str(sp) in line and "drop --robot or use --robot irp6p" in line
    assert main(["view", str(sp), "--html", str(html), "--robot", "irp6p"]) == 0
    # and plot still accepts the setpoint file (its speeds against its limits)
    assert main(["plot", str(sp), "-o", str(tmp_path / "sp.png"), "-q"]) == 0


def test_setpoints_without_sidecar_are_refused_even_with_robot_option(tmp_path, capsys):
    """The rows of a setpoint CSV do not say its tool or its arm, so without its sidecar
    view and plot refuse it (they took --robot and guessed the tool by a fit before), naming the
    missing sidecar; nothing is written."""
    task = _task(tmp_path)
    sp = tmp_path / "sp.csv"
    assert main(["servo", str(task), "-o", str(sp), "-q"]) == 0
    (tmp_path / "sp.csv.meta.json").unlink()
    html = tmp_path / "v.html"
    for argv in (["view", str(sp), "--html", str(html), "--robot", "irp6p"],
                 ["plot", str(sp), "-o", str(tmp_path / "f.png"), "--robot", "irp6p"]):
        capsys.readouterr()
        assert main(argv) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert str(sp) in line and "sp.csv.meta.json is missing" in line and "irb6-plan servo" in line
    assert sorted(q.name for q in tmp_path.iterdir()) == ["sp.csv", "t.toml"]


# ------------------------------------------------------------------------------------- --robot


def test_plan_and_study_take_robot_and_refuse_a_contradiction(tmp_path, capsys):
    bare = _task(tmp_path, "bare.toml", robot="")
    irp = _task(tmp_path, "irp.toml")
    out = tmp_path / "o.json"
    assert main(["plan", str(bare), "-o", str(out), "-q", "--robot", "irp6p"]) == 0
    assert 'model = "irp6p"' in json.loads(out.read_text())["meta"]["task_toml"]
    capsys.readouterr()
    assert main(["plan", str(irp), "-o", str(tmp_path / "x.csv"), "--robot", "irb6"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert str(irp) in line and "drop --robot or use --robot irp6p" in line and 'model = "irp6p"' in line
    assert not (tmp_path / "x.csv").exists()
    assert main(["study", str(irp), "--x", "0:0:1", "--y", "0:0:1", "-o", str(tmp_path / "s.csv"),
                 "--robot", "irb6", "-q"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "drop --robot or use --robot irp6p" in line
    assert not (tmp_path / "s.csv").exists()


def test_servo_conflict_names_the_file(tmp_path, capsys):
    irp = _task(tmp_path, "line_irp6p.toml")
    assert main(["servo", str(irp), "-o", str(tmp_path / "e.csv"), "--robot", "irb6"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert str(irp) in line and "drop --robot or use --robot irp6p" in line


def test_dialog_robot_option_writes_the_robot_table(tmp_path, monkeypatch):
    import tomllib

    from irb6_plan import dialog
    from irb6_plan.task_io import load_task, parse_task

    def fake(input_fn, print_fn, robot=None):
        return parse_task(tomllib.loads(TASK.format(robot="")), "dialog"), None

    monkeypatch.setattr(dialog, "run_dialog", fake)
    monkeypatch.setattr(dialog, "ask_chooser", lambda input_fn, print_fn: None)  # the window's default
    out, tout = tmp_path / "d.csv", tmp_path / "d.toml"
    assert main(["dialog", "-o", str(out), "--task-out", str(tout), "-q", "--robot", "irp6p"]) == 0
    assert load_task(tout).robot is IRP6P
    assert "motor1_rad" in out.read_text().splitlines()[0]


@pytest.mark.parametrize("argv", [
    ["demo", "--robot", "foo"], ["servo", "t.toml", "-o", "s.csv", "--robot", "foo"],
    ["view", "--robot", "foo"], ["plan", "t.toml", "-o", "p.csv", "--robot", "irb7"],
    ["plot", "p.csv"], ["plan", "t.toml", "-o", "p.csv", "--bogus"], [], ["view", "--seconds", "abc"]])
def test_argparse_errors_are_one_line(argv, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert "--help" in line and captured.out == ""
    if "foo" in argv:
        assert "'foo'" in line and "irb6" in line and "irp6p" in line


def test_robot_choices_are_the_robots():
    from irb6_plan.cli import build_parser
    from irb6_plan.params import ROBOTS

    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        if name in ("bench", "examples", "init"):  # no arm: benchmarks, and task files copied or written
            continue
        robot = [a for a in sp._actions if a.dest == "robot"]
        assert robot and tuple(robot[0].choices) == tuple(ROBOTS), name


# ------------------------------------------------------------------------------------- -m, read


def test_python_m_irb6_plan_runs_the_command_line(tmp_path):
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "demo", "--robot", "irp6p"], capture_output=True,
                       text=True, cwd=tmp_path, env=env, timeout=300)
    assert r.returncode == 0 and "robot: irp6p" in r.stdout, r.stderr
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "demo", "--robot", "foo"], capture_output=True,
                       text=True, cwd=tmp_path, env=env, timeout=300)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and "Traceback" not in r.stderr


def test_trajectory_read_of_a_setpoint_file_says_what_it_is(tmp_path):
    from irb6_plan.errors import PlanError

    task = _task(tmp_path)
    for name in ("sp.csv", "sp.json"):
        sp = tmp_path / name
        assert main(["servo", str(task), "-o", str(sp), "-q"]) == 0
        with pytest.raises(PlanError, match="setpoint file written by irb6-plan servo") as e:
            read_trajectory(sp)
        assert str(sp) in str(e.value) and "KeyError" not in str(e.value)


# ------------------------------------------------------------------------------------- nits


def test_top_level_help_names_both_arms(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "IRb-6" in out and "IRp-6" in out


def test_package_namespace_holds_no_import_helper():
    import irb6_plan

    assert not hasattr(irb6_plan, "import_module")
    assert "import_module" not in dir(irb6_plan)


def test_controller_tool_of_zero_offset_has_no_negative_zero():
    from irb6_plan.kinematics import controller_tool

    tool = controller_tool(0.0, 0.25, robot=IRP6P)
    assert math.copysign(1.0, tool.l6) == 1.0 and tool.lambda6 == 0.25
    assert controller_tool(0.1, 0.25, robot=IRP6P).l6 == -0.1  # R5·Rz(180°): x reversed
