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
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from helpers import FILE_ATOL, FILE_RTOL, assert_agree

from irb6_plan import PlanError, plan
from irb6_plan.errors import CollisionError, TaskError, UnreachableError, printable
from irb6_plan.pinocchio_model import DEFAULT_SIGMA_TOL
from irb6_plan.study import STUDY_COLUMNS, cell_frames, evaluate_cell, parse_axis, run_study, study_csv_text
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


EXAMPLES = Path(str(resources.files("irb6_plan") / "data" / "examples"))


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
        except CollisionError as exc:  # the batched distances find the same violations
            assert row["feasible"] == 0 and row["error"] == ""
            assert row["collisions"] == len(exc.violations) > 0
            continue
        except PlanError as exc:  # the study's text is plan()'s without the nearest pose plan() prints
            assert row["feasible"] == 0
            message = printable(f"{type(exc).__name__}: {exc}")
            assert row["error"] and message.startswith(row["error"])
            if isinstance(exc, UnreachableError):
                assert message[len(row["error"]):].startswith(
                    "; the nearest admissible pose (in the arm's base frame): position = [")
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
    (["--x", "0:1:2", "--y", "0:0:1", "--plot", "m.png", "--figure", "cycle_s"], "give --cycle too"),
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
    # the grid's own decimals: 0.6, not linspace's 0.6000000000000001; 1/3 steps keep 12 decimals at most
    assert parse_axis("--x", "0.2:0.6:5").values.tolist() == [0.2, 0.3, 0.4, 0.5, 0.6]
    assert parse_axis("--x", "0:1:11").values.tolist() == [k / 10 for k in range(11)]
    assert repr(float(parse_axis("--y", "-0.4:0.4:9").values[4])) == "0.0"  # not -0.0
    from irb6_plan.study_batch import decimals

    assert decimals([3.7520000000000002, 1876 * 0.002])[0] == 3.752  # a cycle of 1876 periods of 2 ms
    third = parse_axis("--z", "0:1:4").values
    assert_agree(third, np.array([0.0, 1 / 3, 2 / 3, 1.0]), "1/3 steps", atol=1e-12, rtol=0)
    assert parse_axis("--yaw", "-30:-30:1").values.tolist() == [-30.0]
    assert math.isclose(parse_axis("--z", "1:0:3").values[1], 0.5)


def test_a_task_without_a_frame_is_refused_naming_the_file_and_the_table(tmp_path):
    text = STUDY_TASK.replace("[frame]\nposition = [0.6, 0.0, 0.0]\n", "")
    assert "[frame]" not in text
    task = parse_task(tomllib.loads(text), "noframe.toml")
    with pytest.raises(TaskError, match=r"^noframe\.toml: missing table \[frame\]"):
        cell_frames(task, parse_axis("--x", "0.3:0.8:3"), parse_axis("--y", "-0.4:0.4:3"))
    task_file = tmp_path / "noframe.toml"
    task_file.write_text(text)
    out = tmp_path / "s.csv"
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "study", str(task_file), "--x", "0.3:0.8:3",
                        "--y", "0:0:1", "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "noframe.toml" in r.stderr and "missing table [frame]" in r.stderr
    assert not out.exists()


def test_the_csv_holds_the_grid_values_as_typed(study):
    _, _, rows = study
    xs = [line.split(",")[0] for line in study_csv_text(rows).splitlines()[1:]]
    assert xs == ["0.3"] * 3 + ["0.55"] * 3 + ["0.8"] * 3


def test_the_blocks_agree_with_one_plan_call_per_placement(study):
    """The batched rows (blocks of placements, distances from bounds where they decide the
    same) against evaluate_cell, which plans each placement with one plan() call."""
    task, cells, rows = study
    alone = [evaluate_cell(task, c) for c in cells[[0, 2, 4, 8]]]  # out of reach, the pillar, feasible
    got = [rows[k] for k in (0, 2, 4, 8)]
    assert {r["feasible"] for r in alone} == {0, 1} and any(r["error"] for r in alone)
    assert any(isinstance(r["collisions"], int) and r["collisions"] > 0 for r in alone)
    names = (*STUDY_COLUMNS, "singular_fulcrums", "error")
    assert_rows_agree(_rows(study_csv_text(got)), _rows(study_csv_text(alone)), names)


def test_the_distance_bounds_are_below_the_distances():
    """lower_bounds against coal's distances at the example's fulcrums and at random
    configurations inside the joint limits, and the batched joint frames against Pinocchio's."""
    import pinocchio as pin

    from irb6_plan import IRB6
    from irb6_plan.study_batch import _joint_frames, lower_bounds
    from irb6_plan.task_io import load_task
    from irb6_plan.urdf import link_to_urdf
    from irb6_plan.workcell import Workcell

    task = load_task(EXAMPLES / "workcell_table.toml")
    cell = Workcell(task)
    lo, hi = np.array(IRB6.limits.lower), np.array(IRB6.limits.upper)
    rng = np.random.default_rng(3)
    theta = lo + (hi - lo) * rng.random((150, 5))
    d = cell.distances(theta)
    lb_o, lb_t = lower_bounds(cell, theta)
    # where a box's face decides, the bound is the distance itself: coal's to within its tolerance
    assert np.all(lb_o <= np.maximum(d.obstacle_m, 0.0) + FILE_ATOL)
    assert np.all(lb_t <= np.maximum(d.tool_arm_m, 0.0))
    assert np.median(d.obstacle_m - lb_o) < 0.05  # bounds that decide: not far below
    q = link_to_urdf(theta[:5])
    rot, pos = _joint_frames(cell.model, q)
    data = cell.model.createData()
    for i in range(5):
        pin.forwardKinematics(cell.model, data, q[i])
        for j in range(cell.model.njoints):
            assert_agree(pos[i, j], np.array(data.oMi[j].translation), "joint origin")
            assert_agree(rot[i, j], np.array(data.oMi[j].rotation), "joint rotation")


def test_cycle_is_the_fastest_servo_duration_of_a_feasible_placement(study):
    from irb6_plan.servo import servo
    from irb6_plan.study import describe_best_cycle
    from irb6_plan.study_batch import evaluate_cells, placed_task

    task, cells, rows = study
    k = next(i for i, r in enumerate(rows) if r["feasible"])
    bad = next(i for i, r in enumerate(rows) if not r["feasible"])
    got = evaluate_cells(task, cells[[k, bad]], cycle=True)
    sp = servo(plan(placed_task(task, cells[k])), timing="fastest")
    assert_agree(got[0]["cycle_s"], float(sp.summary.duration_s), "cycle_s", atol=FILE_ATOL, rtol=FILE_RTOL)
    assert got[0]["cycle_limit"] == sp.summary.limiting.constraint
    assert got[1]["cycle_s"] == "" and got[1]["cycle_limit"] == ""
    header = study_csv_text(got).splitlines()[0].split(",")
    assert header[len(STUDY_COLUMNS):len(STUDY_COLUMNS) + 2] == ["cycle_s", "cycle_limit"]
    line = describe_best_cycle(got, 0.01)
    assert f"x = {cells[k][0]:g} m, y = {cells[k][1]:g} m" in line and sp.summary.limiting.constraint in line


def test_the_best_cycle_is_the_shortest_feasible_one():
    from irb6_plan.study import best_cycle, describe_best_cycle

    def row(x, feasible, cycle):
        return {"x_m": x, "y_m": 0.0, "z_m": 0.0, "yaw_deg": 0.0, "feasible": feasible, "cycle_s": cycle,
                "cycle_limit": "motor1_acceleration", "min_clearance_m": 0.0125, "min_sigma": 0.25}

    rows = [row(0.1, 1, 3.0), row(0.2, 0, ""), row(0.3, 1, 2.5), row(0.4, 1, 2.5), row(0.5, 0, "")]
    assert best_cycle(rows)["x_m"] == 0.3  # the first of equal ones
    line = describe_best_cycle(rows, 0.01)
    assert line.startswith("shortest cycle: 2.5 s at x = 0.3 m") and "motor1_acceleration" in line
    assert "clearance 0.0125 m (0.0025 m beyond generation.clearance = 0.01 m)" in line and "σ_min 0.25" in line
    assert describe_best_cycle(rows[1:2], 0.01) == "shortest cycle: no feasible placement"


def test_the_map_tells_the_three_kinds_of_cell_apart_and_draws_base_and_obstacles(study):
    from irb6_plan.study_plot import CELL_CLASSES, _grid, footprints

    task, _, rows = study
    _, _, cls, _ = _grid(rows, "min_clearance_m")
    assert set(np.unique(cls)) == {0.0, 1.0, 2.0}  # not planned, infeasible, feasible: each its own colour
    assert len({c for _, c in CELL_CLASSES}) == 3
    outlines = dict(footprints(task))
    assert set(outlines) == {"base", "pillar"}  # the table moves with the workpiece: no one place
    assert_agree(outlines["base"].max(axis=0), np.array([0.18, 0.18]), "base radius (URDF)", atol=1e-3, rtol=0)
    assert_agree(outlines["pillar"].min(axis=0), np.array([0.52, 0.32]), "pillar", atol=1e-3, rtol=0)
    assert_agree(outlines["pillar"].max(axis=0), np.array([0.68, 0.48]), "pillar", atol=1e-3, rtol=0)


def test_the_command_line_with_cycle_names_the_shortest(tmp_path):
    task_file = tmp_path / "study.toml"
    task_file.write_text(STUDY_TASK)
    out, png = tmp_path / "s.csv", tmp_path / "map.png"
    r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", "study", str(task_file), "--x", "0.6:0.6:1",
                        "--y", "0:0:1", "--cycle", "-o", str(out), "--plot", str(png), "--figure", "cycle_s"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert list(rows[0])[len(STUDY_COLUMNS):len(STUDY_COLUMNS) + 2] == ["cycle_s", "cycle_limit"]
    feasible = [row for row in rows if row["feasible"] == "1"]
    assert feasible and all(float(row["cycle_s"]) > 0 and row["cycle_limit"] for row in feasible)
    assert all(row["cycle_s"] == "" for row in rows if row["feasible"] == "0")
    best = min(feasible, key=lambda row: float(row["cycle_s"]))
    assert f"shortest cycle: {float(best['cycle_s']):.6g} s at x = 0.6 m, y = {float(best['y_m']):g} m" in r.stdout


def test_a_running_scheduler_gives_the_same_table_with_cycle(study):
    """``scheduler=ADDRESS`` on a running cluster (here a LocalCluster with one in-process
    worker: a `dask scheduler` and `dask worker` started by hand answer the same protocol;
    docs/workcell.md has that run) gives the in-process table, cycle_s included."""
    distributed = pytest.importorskip("distributed")
    task, cells, rows = study
    few = cells[[0, next(i for i, r in enumerate(rows) if r["feasible"])]]  # out of reach, feasible
    here = run_study(task, few, progress=False, cycle=True)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  dashboard_address=None) as lc:
        there = run_study(task, few, scheduler=lc.scheduler_address, progress=False, cycle=True)
    text = study_csv_text(there)
    assert "cycle_s" in text.splitlines()[0]
    assert_rows_agree(_rows(text), _rows(study_csv_text(here)), text.splitlines()[0].split(","))


def test_a_moved_workcell_and_the_batched_exact_distances_agree_with_a_fresh_workcell():
    """Workcell.at(frame) (one workcell, the attached obstacles moved) and nearest_obstacles at
    the study's batched body poses against a Workcell built at that frame and its distances,
    at random configurations: the distances by the files' rule, the pairs exactly."""
    from irb6_plan import IRB6
    from irb6_plan.study_batch import _Bodies, placed_task
    from irb6_plan.task_io import load_task
    from irb6_plan.workcell import Workcell

    task = load_task(EXAMPLES / "workcell_table.toml")
    placed = placed_task(task, (0.55, 0.12, 0.0, 25.0))
    moved, fresh = Workcell(task).at(placed.frame), Workcell(placed)
    lo, hi = np.array(IRB6.limits.lower), np.array(IRB6.limits.upper)
    theta = lo + (hi - lo) * np.random.default_rng(5).random((60, 5))
    want = fresh.distances(theta)
    got = moved.distances(theta)
    assert_agree(got.obstacle_m, want.obstacle_m, "moved", atol=FILE_ATOL, rtol=FILE_RTOL)
    bodies = _Bodies.of(moved)
    rot, pos = bodies.placed(moved, theta)
    lb_p, _, exact = bodies.bounds(moved, rot, pos)
    assert np.all(lb_p.min(axis=1) <= np.maximum(want.obstacle_m, 0.0) + FILE_ATOL)  # overlapping: at most 0
    d, pair = moved.nearest_obstacles(*bodies.movers_at(rot, pos), lb_p, exact)
    assert (want.obstacle_m < 0).any() and (want.obstacle_m > 0.01).any()  # touching and clear poses
    assert_agree(d, want.obstacle_m, "batched", atol=FILE_ATOL, rtol=FILE_RTOL)
    assert np.array_equal(pair, want.obstacle_pair)


def test_a_box_face_distance_is_coals_where_it_is_given():
    """study_batch._face_distance (a mover's distance to a box where a face decides it) against
    coal's distance at random poses about a table-sized box, for the movers' shapes: within the
    files' rule where given, and given at some poses, not at others."""
    import coal

    from irb6_plan.study_batch import _face_distance
    from irb6_plan.workcell import GJK_TOLERANCE_M

    rng = np.random.default_rng(7)
    half = np.array([0.25, 0.2, 0.025])
    box, request = coal.Box(*(2 * half)), coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE_M
    for shape in (coal.Cylinder(0.01, 0.16), coal.Box(0.1, 0.05, 0.3), coal.Sphere(0.05)):
        q = rng.normal(size=(300, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        rot = np.array([coal.Quaternion(*v).toRotationMatrix() for v in q])
        centre = (rng.random((300, 3)) - 0.5) * np.array([0.8, 0.8, 0.6])
        d = _face_distance(shape, rot, centre, half)
        given = np.flatnonzero(~np.isnan(d))
        assert 0 < len(given) < len(d)
        want = [coal.distance(shape, coal.Transform3s(rot[i], centre[i]), box, coal.Transform3s(), request,
                              coal.DistanceResult()) for i in given]
        assert_agree(d[given], np.array(want), type(shape).__name__, atol=FILE_ATOL, rtol=FILE_RTOL)
