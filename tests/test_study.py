"""The placement study: its table, its cells against planning each placement alone, the Dask
run against the in-process one, the map, and the command line's bad input."""

import csv
import io
import math
import socket
import subprocess
import sys
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from helpers import FILE_ATOL, FILE_RTOL, assert_agree

from irb6_plan import PlanError, plan
from irb6_plan.pinocchio_model import DEFAULT_SIGMA_TOL
from irb6_plan.study import STUDY_COLUMNS, cell_frames, parse_axis, run_study, study_csv_text
from irb6_plan.task import WorkpieceFrame
from irb6_plan.task_io import parse_task

STUDY_TASK = """
[tool]
l6 = 0.0
lambda6 = 0.16

[generation]
kind = "rough"
DP = 0.001
DF = 20.0
DFW = 2.0
clearance = 0.01

[frame]
position = [0.6, 0.0, 0.0]

[[fulcrum]]
position = [0.0, -0.1, 0.8]
T = 0.0
orientation = { euler = ["auto", 150.0, 0.0] }

[[segment]]
shape = "line"
dT = 0.05

[[fulcrum]]
position = [0.0, 0.1, 0.8]
T = 1.0
orientation = { euler = ["auto", 150.0, 0.0] }

[[obstacle]]
shape = "box"
name = "table"
position = [0.0, 0.0, 0.65]
size = [0.4, 0.4, 0.05]
attached = "workpiece"

[[obstacle]]
shape = "cylinder"
name = "pillar"
position = [0.6, 0.4, 0.5]
radius = 0.08
length = 1.0
"""


def assert_rows_agree(got: list[dict], want: list[dict], columns) -> None:
    """Study rows (CSV cells as text) in ``columns``: numbers by the files' rule (another process
    may differ in the last bits: docs/performance.md), text exactly."""
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        for name in columns:
            try:
                x, y = float(g[name]), float(w[name])
            except ValueError:
                assert g[name] == w[name], name
                continue
            assert_agree(x, y, name, atol=FILE_ATOL, rtol=FILE_RTOL)


def _rows(text: str) -> list[dict]:
    return list(csv.DictReader(io.StringIO(text)))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    task = parse_task(tomllib.loads(STUDY_TASK), "study.toml")
    cells = cell_frames(task, parse_axis("--x", "0.3:0.8:3"), parse_axis("--y", "-0.4:0.4:3"))
    return task, cells, run_study(task, cells, progress=False)


def test_the_grid_and_the_columns(study):
    task, cells, rows = study
    assert cells.shape == (9, 4)
    assert cells[:, 0].tolist() == [0.3] * 3 + [0.55] * 3 + [0.8] * 3
    assert cells[:3, 1].tolist() == [-0.4, 0.0, 0.4]
    assert (cells[:, 2] == 0).all() and (cells[:, 3] == 0).all()  # the task frame's z and yaw
    text = study_csv_text(rows)
    header = text.splitlines()[0].split(",")
    assert header[:11] == ["x_m", "y_m", "z_m", "yaw_deg", "feasible", "corrections", "collisions",
                           "window_jumps", "min_sigma", "min_clearance_m", "fulcrums"]
    assert tuple(header[:11]) == STUDY_COLUMNS
    back = list(csv.DictReader(io.StringIO(text)))
    assert len(back) == 9 and {r["feasible"] for r in back} == {"0", "1"}
    # The grid has each kind of cell: feasible, colliding with the pillar, out of reach.
    assert any(r["feasible"] == 1 for r in rows)
    assert any(r["collisions"] not in ("", 0) for r in rows)
    assert any(r["error"] for r in rows)


def test_every_cell_agrees_with_planning_that_placement_alone(study):
    """Each cell planned one by one as `irb6-plan plan` plans it (Pinocchio verification on,
    a collision an error): a feasible cell plans cleanly, an infeasible one does not."""
    task, cells, rows = study
    for cell, row in zip(cells, rows, strict=True):
        placed = replace(task, frame=WorkpieceFrame(tuple(cell[:3]), (0.0, 0.0, cell[3])))
        try:
            traj = plan(placed)
        except PlanError as exc:
            assert row["feasible"] == 0
            assert row["error"].startswith(type(exc).__name__) or row["collisions"] > 0
            continue
        s = traj.summary
        clean = (not traj.corrected.any() and s.singular_fulcrum_count == 0
                 and not any(e.state == "theta5_window_jump" for e in s.singular_events)
                 and s.pinocchio.jacobian_singular_count == 0 and s.clearance.min_m > 0.01)
        assert row["feasible"] == int(clean), cell
        assert row["fulcrums"] == len(traj)
        # min_sigma (analytic Jacobian w.r.t. the URDF angles) is Pinocchio's sigma_min.
        assert row["min_sigma"] == pytest.approx(float(np.min(traj.sigma_min)), abs=1e-9)
        assert row["min_clearance_m"] == pytest.approx(s.clearance.min_m, abs=1e-12)
        assert traj.sigma_min.min() > DEFAULT_SIGMA_TOL


def test_a_dask_local_cluster_gives_the_same_table(study):
    pytest.importorskip("distributed")
    task, cells, rows = study
    with socket.socket() as busy:  # Dask's usual HTTP port taken, as by another cluster: no warning
        try:
            busy.bind(("127.0.0.1", 8787))
            busy.listen()
        except OSError:  # taken already
            pass
        remote = run_study(task, cells, workers=2, progress=False)
    text = study_csv_text(remote)
    assert text.splitlines()[0] == study_csv_text(rows).splitlines()[0]
    assert_rows_agree(_rows(text), _rows(study_csv_text(rows)), text.splitlines()[0].split(","))


def test_the_command_line_writes_the_table_and_the_map(tmp_path, study):
    task_file = tmp_path / "study.toml"
    task_file.write_text(STUDY_TASK)
    out, png = tmp_path / "s.csv", tmp_path / "map.png"
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "study", str(task_file), "--x", "0.3:0.8:3",
                        "--y", "-0.4:0.4:3", "-o", str(out), "--plot", str(png), "--figure", "min_sigma"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "9 placements" in r.stdout and "ms per placement" in r.stdout
    _, _, rows = study
    # The same cells as the in-process study (the task's source differs only in the error text).
    got = list(csv.DictReader(io.StringIO(out.read_text())))
    want = list(csv.DictReader(io.StringIO(study_csv_text(rows))))
    assert_rows_agree(got, want, STUDY_COLUMNS)
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] > 400 and im.size[1] > 200


@pytest.mark.parametrize("args, needle", [
    (["--x", "0.3:0.8", "--y", "0:0:1"], "--x '0.3:0.8'"),
    (["--x", "a:1:3", "--y", "0:0:1"], "--x 'a:1:3'"),
    (["--x", "0:1:0", "--y", "0:0:1"], "N an integer >= 1"),
    (["--x", "0:1:2", "--y", "0:1:1"], "N = 1 needs A = B"),
    (["--x", "0:1:2", "--y", "-0.5:0.5:2", "--yaw", "0:nan:2"], "--yaw '0:nan:2'"),
    (["--x", "0:1:2", "--y", "0:0:1", "--workers", "2", "--scheduler", "tcp://x:1"], "not both"),
    (["--x", "0:1:2", "--y", "0:0:1", "--figure", "min_sigma"], "give --plot too"),
    (["--x", "0:1:2", "--y", "0:0:1", "--plot", "m.png", "--figure", "speed"], "--figure 'speed'"),
])
def test_bad_study_arguments_exit_2_with_one_line(tmp_path, args, needle):
    task_file = tmp_path / "study.toml"
    task_file.write_text(STUDY_TASK)
    out = tmp_path / "s.csv"
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "study", str(task_file), *args, "-o", str(out)],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_a_collision_ends_plan_with_exit_2_naming_obstacle_link_and_time(tmp_path):
    text = STUDY_TASK.replace("position = [0.6, 0.0, 0.0]", "position = [0.55, 0.4, 0.0]")
    task_file = tmp_path / "hit.toml"
    task_file.write_text(text)
    out = tmp_path / "hit.csv"
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "plan", str(task_file), "-o", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "obstacle 'pillar'" in line and "t = " in line
    assert any(f"{b} is" in line for b in ("link1", "link2", "link3", "link4", "link5", "flange", "tool"))
    assert not out.exists()


def test_parse_axis_values():
    assert parse_axis("--x", "0.2:0.6:5").values.tolist() == pytest.approx([0.2, 0.3, 0.4, 0.5, 0.6])
    assert parse_axis("--yaw", "-30:-30:1").values.tolist() == [-30.0]
    assert math.isclose(parse_axis("--z", "1:0:3").values[1], 0.5)
