"""One reader for view and plot: setpoints are read back into a
:class:`~irb6_plan.servo.Setpoints` (the task, and so the exact tool and robot, and the limits
from the sidecar), view and plot take a Trajectory or a Setpoints, each file is read once, and
a CSV without its sidecar is refused instead of its tool being guessed by a fit."""

import dataclasses
import json
import os
import pathlib
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import PlanError, load_task, plan, read_trajectory, write_trajectory
from irb6_plan.cli import main
from irb6_plan.servo import Setpoints, servo
from irb6_plan.setpoints_io import read_setpoints, setpoint_limits, write_setpoints

ROOT = Path(__file__).resolve().parents[1]
MIXED = ROOT / "examples" / "mixed_rough.toml"  # a tool with l6 = 0.05, lambda6 = 0.12


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The mixed example's plan and its setpoints, written as CSVs with their sidecars."""
    d = tmp_path_factory.mktemp("sp")
    traj = plan(load_task(MIXED))
    sp = servo(traj)
    write_trajectory(traj, d / "p.csv")
    write_setpoints(sp, d / "sp.csv")
    write_setpoints(sp, d / "sp.json")
    return d, traj, sp


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("irb6-plan: error: ") and "Traceback" not in err, err
    return lines[0]


def test_read_setpoints_round_trips_write(made):
    d, _, sp = made
    back = read_setpoints(d / "sp.csv")
    assert isinstance(back, Setpoints)
    assert back.task == sp.task and back.task.source == sp.task.source
    assert back.task.tool == sp.task.tool and back.task.robot is sp.task.robot
    assert json.dumps(dataclasses.asdict(back.summary)) == json.dumps(dataclasses.asdict(sp.summary))
    lim = setpoint_limits(back)
    assert lim.period_s == sp.summary.period_s
    assert np.rad2deg(lim.motor_velocity_rad_s) == pytest.approx(sp.summary.limits.motor_velocity_deg_s, rel=1e-15)
    for f in fields(Setpoints):
        if f.name in ("task", "summary"):
            continue
        a, b = getattr(sp, f.name), getattr(back, f.name)
        if a is None:  # the IRb-6's controller arrays
            assert b is None, f.name
            continue
        assert a.shape == b.shape, f.name
        if a.dtype.kind != "f":
            assert np.array_equal(a, b), f.name
        else:  # the file's %.17g degrees are exact; degrees to radians rounds in the last bit
            assert np.allclose(a, b, rtol=4e-16, atol=0), f.name


def test_read_setpoints_refuses_what_it_cannot_read_exactly(made, tmp_path):
    d, _, _ = made
    for name in ("sp.json", "sp.mcap"):  # the URDF's joints only: the CSV is named instead
        with pytest.raises(PlanError, match="JointTrajectory records neither the task.*setpoint CSV"):
            read_setpoints(d / name)
    lone = tmp_path / "lone.csv"
    lone.write_text((d / "sp.csv").read_text())
    with pytest.raises(PlanError, match=r"its sidecar lone\.csv\.meta\.json is missing") as e:
        read_setpoints(lone)
    assert str(lone) in str(e.value)
    (tmp_path / "lone.csv.meta.json").write_text((d / "p.csv.meta.json").read_text())  # a plan's sidecar
    with pytest.raises(PlanError, match="not a setpoint sidecar"):
        read_setpoints(lone)


def test_view_of_setpoints_takes_tool_dp_and_task_from_the_sidecar(made, tmp_path):
    """The scene of setpoints has the task's exact tool and DP (the tube is drawn without --dp;
    the tool was a median fit to the rows and the tube needed --dp before)."""
    from test_faces import _commands

    from irb6_plan.viewer import SceneData

    d, _, sp = made
    data = SceneData.from_setpoints(read_setpoints(d / "sp.csv"))
    assert data.tool == sp.task.tool and data.dp_m == sp.task.generation.dp_m and data.task == sp.task
    assert data.arm is sp.task.robot
    assert SceneData.from_setpoints(sp, 0.01).dp_m == 0.01
    assert not hasattr(SceneData, "from_csv")
    html = tmp_path / "v.html"
    assert main(["view", str(d / "sp.csv"), "--html", str(html), "--no-animation"]) == 0
    assert any("/meshcat/trajectory/tube/" in c.get("path", "") for c in _commands(html.read_text()))


def _count_reads(monkeypatch):
    seen: dict[str, int] = {}
    real_text, real_bytes = pathlib.Path.read_text, pathlib.Path.read_bytes

    def read_text(self, *a, **k):
        seen[self.name] = seen.get(self.name, 0) + 1
        return real_text(self, *a, **k)

    def read_bytes(self, *a, **k):
        seen[self.name] = seen.get(self.name, 0) + 1
        return real_bytes(self, *a, **k)

    real_open = os.open

    def os_open(path, flags, *a, **k):  # the bounded reads (guards.read_regular) open the file themselves
        if not flags & (os.O_WRONLY | os.O_RDWR):
            name = pathlib.Path(path).name
            seen[name] = seen.get(name, 0) + 1
        return real_open(path, flags, *a, **k)

    monkeypatch.setattr(pathlib.Path, "read_text", read_text)
    monkeypatch.setattr(pathlib.Path, "read_bytes", read_bytes)
    monkeypatch.setattr(os, "open", os_open)
    return seen


@pytest.mark.parametrize("command", ["view", "plot"])
def test_view_and_plot_read_each_csv_once(made, tmp_path, monkeypatch, command):
    """A plan's CSV and a setpoint CSV are read once (view read a setpoint CSV twice and guessed
    its tool; plot read its sidecar twice); each sidecar once."""
    d, _, _ = made
    for name in ("p.csv", "sp.csv"):
        out = tmp_path / (f"{name}.png" if command == "plot" else f"{name}.html")
        seen = _count_reads(monkeypatch)
        argv = [command, str(d / name)] + (["-o", str(out), "-q"] if command == "plot" else ["--html", str(out)])
        assert main(argv) == 0
        monkeypatch.undo()
        assert seen[name] == 1, (name, seen)
        assert seen[f"{name}.meta.json"] == 1, seen  # the plan's sidecar too (it was read twice)


def test_plot_takes_a_trajectory_or_setpoints(made, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from irb6_plan import plots

    d, traj, sp = made
    fig = plots.plot_trajectory(traj)
    titles = [ax.get_title() for ax in fig.axes if ax.get_label() == "link2"]
    assert "[-130°, -50°]" in titles[0]  # the IRb-6's band: the task's robot
    dev = [ax for ax in fig.axes if ax.get_label() == "deviation"][0]
    assert any(line.get_label() == "± DP/2" for line in dev.lines)  # the task's DP, not given here
    fig = plots.plot_setpoints(sp)
    label = fig.axes[0].get_legend_handles_labels()[1][0]
    assert f"{np.rad2deg(setpoint_limits(sp).motor_velocity_rad_s[0]):.6g} deg/s" in label
    assert plots.write_plot(sp, tmp_path / "sp.png").read_bytes()[:4] == b"\x89PNG"
    assert plots.write_plot(traj, tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("command", ["view", "plot"])
def test_a_plan_csv_without_its_sidecar_is_refused(made, tmp_path, capsys, command):
    """Its rows do not say the tool exactly (view fitted one by the median before): one line
    naming the missing sidecar and what to do, exit 2, nothing written."""
    d, _, _ = made
    lone = tmp_path / "lone.csv"
    lone.write_text((d / "p.csv").read_text())
    out = tmp_path / ("f.png" if command == "plot" else "f.html")
    capsys.readouterr()
    argv = [command, str(lone)] + (["-o", str(out)] if command == "plot" else ["--html", str(out)])
    assert main(argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(lone) in line and "lone.csv.meta.json is missing" in line
    assert "plan the task again" in line and "task file (.toml)" in line
    assert not out.exists()


def test_view_and_plot_refuse_the_setpoint_json_in_one_line(made, tmp_path, capsys):
    d, _, _ = made
    for argv in (["view", str(d / "sp.json"), "--html", str(tmp_path / "v.html")],
                 ["plot", str(d / "sp.json"), "-o", str(tmp_path / "f.png")]):
        capsys.readouterr()
        assert main(argv) == 2
        line = _one_line(capsys.readouterr().err)
        assert str(d / "sp.json") in line and "JointTrajectory" in line and "setpoint CSV" in line
    assert not (tmp_path / "v.html").exists() and not (tmp_path / "f.png").exists()


def test_view_pose_over_setpoints_uses_their_tool(made, tmp_path):
    d, _, sp = made
    html = tmp_path / "p.html"
    assert main(["view", str(d / "sp.csv"), "--pose", "0,-90,0,0,0", "--html", str(html)]) == 0


def test_trajectory_read_points_a_setpoint_csv_at_read_setpoints(made):
    d, _, _ = made
    with pytest.raises(PlanError, match="read_setpoints"):
        read_trajectory(d / "sp.csv")


def test_read_setpoints_refuses_absurd_positions(made, tmp_path):
    """The same coordinate check as a trajectory CSV's: a tool point beyond the task files'
    ±100 m is damage, named by its column."""
    import shutil

    d, _, _ = made
    lines = (d / "sp.csv").read_text().splitlines()
    j = lines[0].split(",").index("x_m")
    rows = [r.split(",") for r in lines[1:]]
    rows[2][j] = "1e300"
    far = tmp_path / "far.csv"
    far.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    shutil.copy(d / "sp.csv.meta.json", tmp_path / "far.csv.meta.json")
    with pytest.raises(PlanError, match=r"column 'x_m' holds a position beyond ±100 m"):
        read_setpoints(far)
