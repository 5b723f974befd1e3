"""Trajectory.read round-trips Trajectory.write in all three formats: the same arrays, the task
(tool, DP, source) and the summary."""

import tomllib
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import PlanError, Trajectory, load_task, plan, read_trajectory, trajectory_io, write_trajectory
from irb6_plan.task_io import parse_task
from irb6_plan.trajectory_columns import TRAJECTORY_COLUMNS
from irb6_plan.trajectory_io import meta_path

EXACT = {"kind", "segment", "corrected", "states", "index", "t_s", "position_m", "ideal_m", "correction_m",
         "path_distance_m", "tube_distance_m", "pinocchio_position_error_m", "sigma_min"}


@pytest.fixture(scope="module")
def traj():
    return plan(load_task("examples/mixed_rough.toml"))


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_write_then_read_gives_the_same_trajectory(tmp_path, traj, suffix):
    out = tmp_path / f"t{suffix}"
    write_trajectory(traj, out)
    back = read_trajectory(out)
    assert back.task == traj.task and back.task.source == traj.task.source
    assert back.task.tool == traj.task.tool and back.task.generation.dp_m == traj.task.generation.dp_m
    assert back.summary.counts == traj.summary.counts
    assert traj.file_deg is None and set(back.file_deg) <= {c.name for c in TRAJECTORY_COLUMNS}  # the file's degrees
    for f in fields(Trajectory):
        if f.name in ("task", "summary", "file_deg"):
            continue
        a, b = getattr(traj, f.name), getattr(back, f.name)
        if a is None:  # the controller columns of a robot without synchro positions (the IRb-6)
            assert b is None, f.name
            continue
        assert a.shape == b.shape, f.name
        if a.dtype.kind not in "fc":
            assert np.array_equal(a, b), f.name
        elif f.name in EXACT:  # metres and seconds are written exactly (%.17g)
            assert np.array_equal(a, b, equal_nan=True), f.name
        else:  # radians go through degrees: a rounding of the last bit
            assert np.allclose(a, b, rtol=1e-15, atol=1e-15, equal_nan=True), f.name


def test_a_csv_without_its_sidecar_is_a_clear_error(tmp_path, traj):
    out = tmp_path / "t.csv"
    write_trajectory(traj, out)
    assert meta_path(out).is_file()
    meta_path(out).unlink()
    with pytest.raises(PlanError, match=r"needs its sidecar t\.csv\.meta\.json"):
        read_trajectory(out)


def test_repr_is_short(traj):
    text = repr(traj)
    assert len(text) < 200 and "mixed_rough.toml" in text and str(len(traj)) in text


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_view_and_plot_read_every_format_and_draw_the_tube(tmp_path, traj, suffix):
    from test_faces import _commands

    from irb6_plan.cli import main

    out = tmp_path / f"t{suffix}"
    write_trajectory(traj, out)
    assert main(["view", str(out), "--html", str(tmp_path / "v.html")]) == 0
    paths = {c.get("path", "") for c in _commands((tmp_path / "v.html").read_text())}
    assert any("/meshcat/trajectory/tube/" in p for p in paths)  # DP came from the file, no --dp
    assert main(["plot", str(out), "-o", str(tmp_path / "f.png"), "-q"]) == 0


def test_view_pose_takes_a_negative_first_angle(tmp_path, capsys):
    from irb6_plan.cli import main

    assert main(["view", "--pose", "-10,-90,0,0,0", "--html", str(tmp_path / "p.html")]) == 0
    assert (tmp_path / "p.html").is_file()


def test_view_task_and_pose_shows_the_pose_with_the_tasks_tool_and_path(tmp_path, capsys):
    from test_faces import _commands

    from irb6_plan.cli import main

    out = tmp_path / "tp.html"
    assert main(["view", "examples/paper_example.toml", "--pose", "135,-54.16,28.90,-91,0", "--html", str(out)]) == 0
    assert "showing the pose with the tool and the path of examples/paper_example.toml" in capsys.readouterr().out
    cmds = _commands(out.read_text())
    paths = {c.get("path", "") for c in cmds}
    assert any("/meshcat/trajectory/tube/" in p for p in paths)
    assert not [c for c in cmds if c["type"] == "set_animation"]  # one pose: static


def test_an_interrupted_overwrite_keeps_the_old_csv_and_its_sidecar(tmp_path, traj, monkeypatch):
    """A signal in the middle of writing a new CSV over an old one: the old CSV and its sidecar
    are both still there and still read back (both are written beside them first and renamed into
    place together, with the signals held)."""
    out = tmp_path / "t.csv"
    write_trajectory(traj, out)
    before = (out.read_bytes(), meta_path(out).read_bytes())

    def interrupted(traj, fh):
        fh.write(b"index,kind\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(trajectory_io, "_write_trajectory_csv", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_trajectory(traj, out)
    assert (out.read_bytes(), meta_path(out).read_bytes()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.csv.meta.json"]
    monkeypatch.undo()
    assert len(read_trajectory(out)) == len(traj)


def _same(a, b, where="summary"):
    """a and b equal record by record, field by field (NaN equal to NaN), and of the same types."""
    import dataclasses
    import math

    assert type(a) is type(b), (where, type(a), type(b))
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, (where, a, b)


@pytest.fixture(scope="module")
def summaries(traj):
    """Plans whose summaries between them fill every record: the paper's example (a window jump,
    the other policy planned, a choice), the workcell (clearances), a corrected free plan without
    the Pinocchio check (NaN and None fields), one whose other window policy cannot be planned,
    and one on the IRp-6 (its motor limits)."""
    from helpers import K_EULER, P_EULER, paper_variant

    paper = plan(load_task("examples/paper_example.toml"))
    cell = plan(load_task("examples/workcell_table.toml"))
    free = plan(load_task("examples/correction_free.toml"), verify=False)
    # l6 ≠ 0: rolling the other way plans; the jump leaves the tube (test_limits' case).
    refused = plan(paper_variant(("l6 = 0.0", "l6 = 0.02"), (K_EULER, "orientation = { psi = 180.0 }"),
                                 (P_EULER, "orientation = { psi = 0.0 }"),
                                 ('singular = "nearest"', 'singular = "nearest"\nwindow = "stay"'), name="stay.toml"))
    from test_irp6p import TASK

    irp6p = plan(parse_task(tomllib.loads(TASK.format(model="irp6p")), "irp6p.toml"))  # the motor-limit check
    return {"mixed": traj, "paper": paper, "cell": cell, "free": free, "refused": refused, "irp6p": irp6p}


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_the_summary_reads_back_as_the_same_records(tmp_path, summaries, suffix):
    from irb6_plan.summary import MotorLimitsCheck, Summary, WindowAlternative, WindowAlternativeRefused, WindowJump

    s = {k: v.summary for k, v in summaries.items()}
    assert isinstance(s["paper"].window_alternative, WindowAlternative)
    assert isinstance(s["refused"].window_alternative, WindowAlternativeRefused)
    assert any(isinstance(e, WindowJump) for e in s["paper"].singular_events)
    assert s["cell"].clearance is not None and s["free"].corrections and not s["free"].pinocchio.verified
    assert isinstance(s["irp6p"].robot, MotorLimitsCheck) and type(s["paper"].robot) is not MotorLimitsCheck
    for name, t in summaries.items():
        out = tmp_path / f"{name}{suffix}"
        write_trajectory(t, out)
        back = read_trajectory(out).summary
        assert isinstance(back, Summary)
        _same(t.summary, back, name)


def test_a_summary_with_an_unknown_key_is_not_read(tmp_path, traj):
    import json

    out = tmp_path / "t.json"
    write_trajectory(traj, out)
    doc = json.loads(out.read_text())
    doc["summary"]["counts"]["MFPs"] = 3
    out.write_text(json.dumps(doc))
    with pytest.raises(PlanError, match=r"not a trajectory written by irb6-plan .*unknown key 'MFPs'"):
        read_trajectory(out)


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_a_read_trajectory_is_written_again_byte_for_byte(tmp_path, traj, suffix):
    first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    write_trajectory(traj, first)
    back = read_trajectory(first)
    write_trajectory(back, second)
    if suffix == ".npz":
        with np.load(first) as a, np.load(second) as b:
            assert a.files == b.files
            for k in a.files:
                assert a[k].dtype == b[k].dtype and a[k].tobytes() == b[k].tobytes(), k
    else:
        assert first.read_bytes() == second.read_bytes()
    if suffix == ".csv":
        assert meta_path(first).read_bytes() == meta_path(second).read_bytes()
    # the degrees written are the file's, and the radians within 1 ulp of the planner's
    assert np.array_equal(back.columns()["link3_deg"], read_trajectory(second).columns()["link3_deg"])
    assert np.all(np.abs(back.link_rad - traj.link_rad) <= np.spacing(np.abs(traj.link_rad)))


def test_a_changed_read_trajectory_writes_its_new_radians(tmp_path, traj):
    from dataclasses import replace

    write_trajectory(traj, tmp_path / "a.csv")
    back = read_trajectory(tmp_path / "a.csv")
    moved = replace(back, link_rad=back.link_rad + 0.5)
    assert np.array_equal(moved.columns()["link1_deg"], np.rad2deg(back.link_rad[:, 0] + 0.5))


def _imports(path):
    """Every module ``path`` imports (at its top or inside a function), as absolute names."""
    import ast

    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = "irb6_plan" if node.level == 1 else ""
            out.add(f"{base}.{node.module}" if base and node.module else node.module or base)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_the_record_does_not_import_its_files():
    """trajectory_io.py (the formats) imports trajectory.py (the record), never the other way
    round, not even inside a function; nor does the columns' declaration import either, and the
    record imports no helper of the planner (actuators) and no file code (formatting, guards)."""
    import subprocess
    import sys

    record_imports = _imports("src/irb6_plan/trajectory.py")
    columns_imports = _imports("src/irb6_plan/trajectory_columns.py")
    assert not {"irb6_plan.trajectory_io", "irb6_plan.actuators", "irb6_plan.formatting",
                "irb6_plan.guards"} & record_imports
    assert not {"irb6_plan.trajectory", "irb6_plan.trajectory_io", "irb6_plan.formatting"} & columns_imports
    assert "irb6_plan.trajectory" in _imports("src/irb6_plan/trajectory_io.py")
    code = "import sys, irb6_plan.trajectory; print('irb6_plan.trajectory_io' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False"


def test_every_column_is_declared_once(tmp_path, traj):
    """The CSV header, the JSON's and the NPZ's members, the public column lists and the reader's
    expectations all come from the one declaration."""
    import ast
    import json

    from irb6_plan import trajectory_columns as tc
    from irb6_plan.trajectory import COLUMNS, CONTROLLER_COLUMNS, EXTRA_COLUMNS
    from irb6_plan.trajectory_io import read_csv

    names = [c.name for c in tc.TRAJECTORY_COLUMNS]
    assert len(set(names)) == len(names)
    assert COLUMNS + EXTRA_COLUMNS + CONTROLLER_COLUMNS == names
    assert COLUMNS[:4] == ["index", "kind", "segment", "t_s"] and "clearance_m" in EXTRA_COLUMNS
    irb6 = [n for n in names if n not in CONTROLLER_COLUMNS]  # the IRb-6 has no controller columns
    write_trajectory(traj, tmp_path / "t.csv")
    write_trajectory(traj, tmp_path / "t.json")
    write_trajectory(traj, tmp_path / "t.npz")
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == ",".join(irb6)
    assert json.loads((tmp_path / "t.json").read_text())["columns"] == irb6
    with np.load(tmp_path / "t.npz") as z:
        assert [k for k in z.files if not k.endswith("_json")] == irb6
    cols = read_csv(tmp_path / "t.csv")
    for c in tc.TRAJECTORY_COLUMNS:
        if c.name in cols:
            assert {"int": "i", "float": "f", "text": "U"}[c.cells] == cols[c.name].dtype.kind, c.name
    # the reader expects every declared column that is not derived or optional: each one dropped is named
    for c in tc.TRAJECTORY_COLUMNS:
        if c.derived or c.optional:
            continue
        with pytest.raises(KeyError, match=repr(c.name)):
            tc.record_arrays({k: v for k, v in cols.items() if k != c.name})
    # and no module of the trajectory spells a column's name itself (where it is not also the
    # record's field's name, as t_s is)
    only_columns = set(names) - {f.name for f in fields(Trajectory)}
    for module in ("trajectory", "trajectory_io", "plots"):
        tree = ast.parse(Path(f"src/irb6_plan/{module}.py").read_text(encoding="utf-8"))
        spelled = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in only_columns}
        assert not spelled, (module, spelled)


def test_a_record_is_built_whole(traj):
    """The record computes nothing through the planner's helpers: its builder gives the
    controller's arrays (actuators.controller_arrays), and a record of an arm with a controller
    model built without them (or of the IRb-6 with them) is refused."""
    from dataclasses import replace

    from irb6_plan import IRP6P
    from irb6_plan.actuators import controller_arrays, controller_joints, motor_positions

    assert controller_arrays(traj.task.robot, traj.link_rad) == {}
    with pytest.raises(ValueError, match="controller"):
        replace(traj, task=replace(traj.task, robot=IRP6P))
    with pytest.raises(ValueError, match="controller"):
        replace(traj, motor_rad=traj.link_rad, controller_joint_rad=traj.link_rad)
    given = controller_arrays(IRP6P, traj.link_rad)
    assert np.array_equal(given["motor_rad"], motor_positions(traj.link_rad, robot=IRP6P))
    assert np.array_equal(given["controller_joint_rad"], controller_joints(traj.link_rad, robot=IRP6P))
    assert replace(traj, task=replace(traj.task, robot=IRP6P), **given).motor_rad is given["motor_rad"]


def test_a_setpoint_table_is_told_from_a_trajectorys_by_the_declarations():
    from irb6_plan.setpoints import SETPOINT_COLUMNS, is_setpoint_table
    from irb6_plan.trajectory_columns import COLUMNS, EXTRA_COLUMNS

    assert is_setpoint_table(SETPOINT_COLUMNS) and not is_setpoint_table(COLUMNS + EXTRA_COLUMNS)
    assert not is_setpoint_table([*SETPOINT_COLUMNS, "kind"]) and not is_setpoint_table(["t_s", "x_m"])


def test_a_large_files_digest_taken_on_a_thread_is_its_bytes(tmp_path):
    """Past DIGEST_THREAD_BYTES the sidecar's SHA-256 is taken on a thread, block by block, in
    order: it is still the file's own (hashlib over the bytes read back), a mutable block
    (hashed at once, after the pending ones) included; the rows are the ones given, or the
    lines counted where none are."""
    import hashlib
    import json

    rng = np.random.default_rng(3)
    blocks = [rng.integers(0, 256, 300_000, dtype=np.uint8).tobytes() + b"\n" for _ in range(20)]
    total = sum(map(len, blocks))
    assert total > 1.4 * trajectory_io.DIGEST_THREAD_BYTES  # some blocks hashed each way

    def emit(fh):
        for i, b in enumerate(blocks):
            fh.write(bytearray(b) if i == 17 else b)  # a bytearray, which may change: hashed at once

    for rows in (None, 7):
        out = trajectory_io.write_with_sidecar(tmp_path / "big.csv", emit, {"k": 1}, rows=rows)
        raw = out.read_bytes()
        digest = json.loads(meta_path(out).read_text())[trajectory_io.PAIR_KEY]
        assert len(raw) == total and digest["sha256"] == hashlib.sha256(raw).hexdigest()
        assert digest["rows"] == (raw.count(b"\n") - 1 if rows is None else 7)


def test_a_large_file_failing_mid_write_leaves_the_old_pair_and_no_hashing_thread(tmp_path):
    """A writer that raises after DIGEST_THREAD_BYTES (the digest on its thread, blocks pending)
    leaves the previous CSV and sidecar as they were, no temporary file, and no thread behind;
    the error is the writer's own."""
    import threading

    old = trajectory_io.write_with_sidecar(tmp_path / "big.csv", lambda fh: fh.write(b"a,b\n1,2\n"), {"k": 1})
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    block = b"x" * (1 << 20) + b"\n"
    threads = set(threading.enumerate())

    def emit(fh):
        for _ in range(trajectory_io.DIGEST_THREAD_BYTES // len(block) + 3):
            fh.write(block)
        raise RuntimeError("the writer failed")

    with pytest.raises(RuntimeError, match="the writer failed"):
        trajectory_io.write_with_sidecar(old, emit, {"k": 2})
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert set(threading.enumerate()) <= threads  # the hashing thread has ended (others may have too)


def test_a_large_file_is_sent_to_the_device_while_it_is_written(tmp_path, monkeypatch):
    """Every WRITEBACK_BYTES the data written so far goes to the device on a thread of its own
    (os.fdatasync of the temporary file, while the writer goes on): the file and its digest are
    the same; an error there is the write's error, naming the file, and leaves the old pair."""
    import errno
    import hashlib
    import json
    import os
    import threading

    synced = []
    real = os.fdatasync

    def record(fd):
        synced.append((os.fstat(fd).st_size, threading.current_thread() is not threading.main_thread()))
        real(fd)

    monkeypatch.setattr(trajectory_io, "WRITEBACK_BYTES", 1 << 20)
    monkeypatch.setattr(os, "fdatasync", record)
    block = b"y" * (1 << 19) + b"\n"

    def emit(fh):
        for _ in range(12):
            fh.write(block)

    out = trajectory_io.write_with_sidecar(tmp_path / "big.csv", emit, {"k": 1})
    raw = out.read_bytes()
    assert raw == block * 12
    assert json.loads(meta_path(out).read_text())[trajectory_io.PAIR_KEY]["sha256"] == hashlib.sha256(raw).hexdigest()
    assert synced and all(size >= (1 << 20) and off_main for size, off_main in synced)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    threads = threading.active_count()

    def short(fh):  # one sync only: its error reaches the writer through the digest's wait alone
        fh.write(block * 3)

    for writer in (emit, short):  # the first sync fails, the later ones (if any) succeed
        calls = []

        def fails(fd, calls=calls):
            calls.append(fd)
            if len(calls) == 1:
                raise OSError(errno.ENOSPC, "No space left on device")
            real(fd)

        monkeypatch.setattr(os, "fdatasync", fails)
        with pytest.raises(trajectory_io.OutputError, match="big.csv"):
            trajectory_io.write_with_sidecar(out, writer, {"k": 2})
        assert calls, writer
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before, writer
        assert threading.active_count() == threads, writer  # the hashing and syncing threads have ended
