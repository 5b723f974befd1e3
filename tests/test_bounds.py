"""Every count a user controls has a bound, checked before the work starts and named in the
message (obstacles, TOML depth, study cells, workers, dialog answers, frame angles), and every
network wait has a timeout. Each test shows the refusal itself (the message, the exit status,
that the work was not started), never a wall-clock time."""

from __future__ import annotations

import io
import math
import os
import signal
import socket
import subprocess
import sys
import threading
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import TaskError
from irb6_plan.cli import main
from irb6_plan.task import MAX_OBSTACLES, Obstacle, WorkpieceFrame
from irb6_plan.task_io import MAX_TOML_DEPTH, load_task, toml_depth

EXAMPLES = Path(str(resources.files("irb6_plan") / "data" / "examples"))
PAPER_TEXT = (EXAMPLES / "paper_example.toml").read_text()
SRC = str(Path(__file__).resolve().parents[1] / "src")


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("irb6-plan: error: "), lines[0]
    return lines[0]


def run_main(capsys, *argv) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _boxes(n: int, x0: float = 3.0) -> str:
    box = '\n[[obstacle]]\nshape = "box"\nposition = [{!r}, 3.0, 0.0]\nsize = [0.01, 0.01, 0.01]\n'
    return "".join(box.format(x0 + 0.01 * i) for i in range(n))


# ----------------------------------------------------------------------------- obstacles


def test_the_obstacle_count_is_bounded_in_files_and_records(tmp_path):
    f = tmp_path / "many.toml"
    f.write_text(PAPER_TEXT + _boxes(MAX_OBSTACLES + 1))
    with pytest.raises(TaskError) as exc:
        load_task(f)
    msg = str(exc.value)
    assert str(f) in msg and "key 'obstacle'" in msg and f"{MAX_OBSTACLES + 1} obstacles" in msg
    assert f"at most {MAX_OBSTACLES} obstacles (MAX_OBSTACLES)" in msg
    ok = load_task(EXAMPLES / "workcell_table.toml")
    from dataclasses import replace

    too_many = tuple(Obstacle("sphere", (3.0, 0.01 * i, 0.0), radius_m=0.001) for i in range(MAX_OBSTACLES + 1))
    with pytest.raises(TaskError, match="MAX_OBSTACLES"):
        replace(ok, obstacles=too_many)


def test_obstacles_stay_out_of_the_geometry_model_and_few_pairs_are_computed(monkeypatch):
    """Pinocchio's addGeometryObject costs time with the square of the geometries: the
    obstacles are not added to the GeometryModel, and the broad phase computes only the pairs
    near the nearest one (a far row of 300 boxes and one near ball: a handful per pose)."""
    from dataclasses import replace

    from irb6_plan.workcell import Workcell

    task = load_task(EXAMPLES / "workcell_table.toml")
    far = tuple(Obstacle("box", (3.0 + 0.01 * i, 3.0, 0.0), size_m=(0.01, 0.01, 0.01), name=f"b{i}")
                for i in range(300))
    task = replace(task, obstacles=task.obstacles + far)
    cell = Workcell(task)
    assert len(cell.geom.geometryObjects) == 8  # the URDF's 7 primitives and the tool
    import coal

    calls = []

    class Counting:
        def __getattr__(self, name):
            return getattr(coal, name)

        @staticmethod
        def distance(*args):
            calls.append(1)
            return coal.distance(*args)

    cell._coal = Counting()
    theta = np.deg2rad([[0.0, -90.0, 0.0, 0.0, 0.0], [20.0, -80.0, 10.0, -40.0, 30.0]])
    d = cell.distances(theta)
    assert len(calls) < 0.1 * len(cell.obstacle_pairs) * len(theta)
    assert np.all(np.isfinite(d.obstacle_m))


def test_the_broad_phase_finds_the_pair_every_pair_would(rng):
    """Against coal's distance of every pair (the test's own loop): the same smallest distance
    (to 1e-12 m: the same coal call) and the same pair, on random poses among random obstacles."""
    from dataclasses import replace

    import coal

    from irb6_plan import IRB6
    from irb6_plan.workcell import Workcell, _coal_shape, obstacle_matrix

    task = load_task(EXAMPLES / "workcell_table.toml")
    obs = tuple(Obstacle("sphere", tuple(rng.uniform([-1.2, -1.2, 0.0], [1.2, 1.2, 1.6])), radius_m=float(r),
                         name=f"s{i}") for i, r in enumerate(rng.uniform(0.01, 0.1, 40)))
    task = replace(task, obstacles=obs)
    cell = Workcell(task)
    poses = rng.uniform(IRB6.limits.lower_array, IRB6.limits.upper_array, (12, 5))
    d = cell.distances(poses)
    ids = {g.name: k for k, g in enumerate(cell.geom.geometryObjects)}
    for i, th in enumerate(poses):
        pl = cell.placements(th)
        every = []
        for body, name in cell.obstacle_pairs:
            ob = next(o for o in task.obstacles if o.name == name)
            T, M = pl[body], obstacle_matrix(ob, task.frame)
            every.append(coal.distance(cell.geom.geometryObjects[ids[body]].geometry,
                                       coal.Transform3s(T[:3, :3], T[:3, 3]), _coal_shape(coal, ob),
                                       coal.Transform3s(M[:3, :3], M[:3, 3]), coal.DistanceRequest(),
                                       coal.DistanceResult()))
        assert abs(d.obstacle_m[i] - min(every)) <= 1e-12
        assert int(d.obstacle_pair[i]) == int(np.argmin(every))


# ----------------------------------------------------------------------------- TOML depth


def test_toml_depth_is_refused_before_parsing(tmp_path, monkeypatch):
    import irb6_plan.task_io as task_module

    def no_parse(text):
        raise AssertionError("parsed")

    monkeypatch.setattr(task_module.tomllib, "loads", no_parse)
    deep = tmp_path / "deep.toml"
    deep.write_text(PAPER_TEXT + "\n[" + ".".join(["a"] * 400_000) + "]\n")  # 0.8 MB
    for text in ("\n[" + ".".join(["a"] * 400_000) + "]\n", "x = " + "[" * 40, "x = " + "{ a = " * 40,
                 "x = { y = 1, " + ".".join("b" * 40) + " = 2 }"):
        deep.write_text(PAPER_TEXT + text)
        with pytest.raises(TaskError) as exc:
            load_task(deep)
        assert str(deep) in str(exc.value) and f"at most {MAX_TOML_DEPTH} (MAX_TOML_DEPTH)" in str(exc.value)


def test_toml_depth_counts_structure_not_strings_or_comments():
    for f in EXAMPLES.glob("*.toml"):
        assert toml_depth(f.read_text()) <= 3, f.name  # the format nests 3 deep
    assert toml_depth('a = "' + "[{." * 100 + '"\nb = \'[[[[\' # [[[[[[[[\n') == 0
    assert toml_depth('s = """\n' + "[." * 100 + '\n"""\n') == 0
    assert toml_depth("[a.b.c]\nx.y = 1.5\n") == 3  # the header: one [ and two dots
    assert toml_depth("x = [" + ", ".join(["1.5"] * 1000) + "]") == 2  # a float's dot, once
    assert toml_depth("x = " + "[" * 40) == 40


def test_a_file_at_the_depth_bound_is_parsed(tmp_path):
    f = tmp_path / "at.toml"
    # [[fulcrum]] opens 2; a header of MAX_TOML_DEPTH - 1 parts has 2 fewer dots: 32 in all
    f.write_text(PAPER_TEXT + "\n[" + ".".join(["a"] * (MAX_TOML_DEPTH - 1)) + "]\n")
    with pytest.raises(TaskError) as exc:
        load_task(f)
    assert "unknown key" in str(exc.value) and "MAX_TOML_DEPTH" not in str(exc.value)


# ----------------------------------------------------------------------------- the study


@pytest.mark.parametrize("grid", [["--x", "0:1:50000000", "--y", "0:0:1"], ["--x", "0:1:1000", "--y", "0:1:1000"],
                                  ["--x", "0:1:10000000000000000000", "--y", "0:0:1"],
                                  ["--x", "0:1:100", "--y", "0:1:100", "--z", "0:1:100"]])
def test_study_cells_are_bounded_before_the_task_is_read(tmp_path, capsys, grid):
    from irb6_plan.study import MAX_STUDY_CELLS

    rc, _, err = run_main(capsys, "study", str(tmp_path / "absent.toml"), *grid, "-o", str(tmp_path / "s.csv"))
    line = one_line(err)
    assert rc == 2 and f"{MAX_STUDY_CELLS}" in line and "MAX_STUDY_CELLS" in line and "absent" not in line
    assert ("--x" in line) and list(tmp_path.iterdir()) == []


def test_study_api_refuses_a_grid_before_allocating_it():
    from irb6_plan.study import MAX_STUDY_CELLS, GridAxis, cell_frames

    task = load_task(EXAMPLES / "workcell_table.toml")
    with pytest.raises(Exception, match="MAX_STUDY_CELLS"):
        cell_frames(task, GridAxis("x", 0.0, 1.0, MAX_STUDY_CELLS), GridAxis("y", 0.0, 1.0, 2))


@pytest.mark.parametrize("workers", ["0", "1000", "-3"])
def test_workers_are_bounded_before_the_task_is_read(tmp_path, capsys, workers):
    from irb6_plan.study import max_workers

    rc, _, err = run_main(capsys, "study", str(tmp_path / "absent.toml"), "--x", "0:1:2", "--y", "0:0:1",
                          "--workers", workers, "-o", str(tmp_path / "s.csv"))
    line = one_line(err)
    assert rc == 2 and f"--workers {workers}: give 1 to {max_workers()} processes" in line
    assert "MAX_WORKERS_PER_CPU" in line


@pytest.mark.parametrize("address", ["ucx://127.0.0.1:8786", "tls://127.0.0.1:8786", "inproc://x"])
def test_unsupported_scheduler_schemes_are_refused_up_front(tmp_path, capsys, address):
    rc, _, err = run_main(capsys, "study", str(tmp_path / "absent.toml"), "--x", "0:1:2", "--y", "0:0:1",
                          "--scheduler", address, "-o", str(tmp_path / "s.csv"))
    line = one_line(err)
    assert rc == 2 and f"--scheduler {address}" in line and "give tcp://HOST:PORT" in line


def _study_on(capsys, tmp_path, address: str):
    """``irb6-plan study`` of the workcell example on a two-cell grid at ``--scheduler address``,
    writing into ``tmp_path``: (status, stdout, stderr)."""
    return run_main(capsys, "study", str(EXAMPLES / "workcell_table.toml"), "--x", "0.5:0.6:2", "--y", "0:0:1",
                    "--scheduler", address, "-o", str(tmp_path / "s.csv"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_closed_scheduler_port_is_an_os_error_naming_it(tmp_path, capsys):
    pytest.importorskip("distributed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    rc, _, err = _study_on(capsys, tmp_path, address)
    line = one_line(err)
    assert rc == 4 and f"--scheduler {address}" in line and "refused" in line.lower()
    assert list(tmp_path.iterdir()) == []


def test_a_scheduler_that_never_answers_times_out(tmp_path, capsys, monkeypatch):
    """A port that accepts and says nothing: Dask's own connect would wait for its greeting
    for ever; the study stops after SCHEDULER_TIMEOUT_S (made short here)."""
    pytest.importorskip("distributed")
    from irb6_plan import study

    monkeypatch.setattr(study, "SCHEDULER_TIMEOUT_S", 0.5)
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    held = []
    t = threading.Thread(target=lambda: held.append(server.accept()), daemon=True)
    t.start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        rc, _, err = _study_on(capsys, tmp_path, address)
    finally:
        server.close()
        for conn, _ in held:
            conn.close()
    line = one_line(err)
    assert rc == 2 and f"--scheduler {address}: no Dask scheduler answered within 0.5 s" in line
    assert list(tmp_path.iterdir()) == []


def test_sigterm_ends_a_dask_study_and_its_workers(tmp_path):
    """--workers 2, SIGTERM once both workers run: exit 130, no output, and no worker left."""
    psutil = pytest.importorskip("psutil")
    pytest.importorskip("distributed")
    out = tmp_path / "s.csv"
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan.cli", "study", str(EXAMPLES / "workcell_table.toml"),
                          "--x", "0.4:0.8:20", "--y", "-0.2:0.2:20", "-o", str(out), "-q", "--workers", "2"],
                         env=dict(os.environ, PYTHONPATH=SRC), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        proc, workers = psutil.Process(p.pid), []
        while p.poll() is None and len(workers) < 2:  # the LocalCluster's worker processes, forked or spawned
            workers = [c for c in proc.children(recursive=True)
                       if c.cmdline() == proc.cmdline() or "spawn_main" in " ".join(c.cmdline())]
            threading.Event().wait(0.1)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)  # a hang guard, not a measured time
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130 and "interrupted" in one_line(err)
    assert len(workers) == 2 and not out.exists()
    for w in workers:
        assert not w.is_running() or w.status() == psutil.STATUS_ZOMBIE


# ----------------------------------------------------------------------------- the dialog


def test_the_dialog_bounds_an_answer_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO("\0" * 10**6))  # /dev/zero's kind: no line end
    rc, _, err = run_main(capsys, "dialog", "-o", str(tmp_path / "d.csv"), "--task-out", str(tmp_path / "d.toml"))
    assert rc == 2 and "longer than 1000 characters (MAX_ANSWER_CHARS)" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_the_dialog_bounds_its_whole_input():
    from irb6_plan.dialog import MAX_ANSWER_CHARS, MAX_DIALOG_CHARS, bounded_input
    from irb6_plan.errors import PlanError

    line = "1" * (MAX_ANSWER_CHARS - 1) + "\n"
    ask = bounded_input(io.StringIO(line * (MAX_DIALOG_CHARS // len(line) + 2)), io.StringIO())
    answers = 0
    with pytest.raises(PlanError, match="MAX_DIALOG_CHARS"):
        while True:
            assert ask("q: ") == line[:-1]
            answers += 1
    assert answers == MAX_DIALOG_CHARS // len(line)
    with pytest.raises(EOFError):
        bounded_input(io.StringIO(""), io.StringIO())("q: ")


# ----------------------------------------------------------------------------- the frame, bench


def test_frame_rpy_is_bounded_like_an_angle(tmp_path):
    f = tmp_path / "rpy.toml"
    f.write_text(PAPER_TEXT + "\n[frame]\nposition = [0.0, 0.0, 0.0]\nrpy_deg = [1e300, 0.0, 0.0]\n")
    with pytest.raises(TaskError) as exc:
        load_task(f)
    assert str(f) in str(exc.value) and "frame.rpy_deg[0]" in str(exc.value) and "±1e+06 deg" in str(exc.value)
    with pytest.raises(TaskError, match="frame.rpy_deg"):
        WorkpieceFrame((0.0, 0.0, 0.0), (0.0, math.inf, 0.0))


def test_a_fulcrum_placed_out_of_range_by_the_frame_names_the_file_and_the_fulcrum(tmp_path, capsys):
    from dataclasses import replace

    from irb6_plan.workcell import fulcrums_in_base

    f = tmp_path / "far.toml"
    f.write_text(PAPER_TEXT.replace("[-0.60, 0.60, 1.0]", "[0.6, 0.6, 1.0]") + "\n[frame]\nposition = [99.9, 0, 0]\n")
    rc, _, err = run_main(capsys, "plan", str(f), "-o", str(tmp_path / "o.csv"))
    line = one_line(err)  # a task file's frame that far is refused as millimetres, before it places anything
    assert rc == 2 and str(f) in line and "key 'frame.position[0]' = 99.9" in line and "write 0.0999" in line
    # a frame that a program builds (a record's bound, not a file's) places the fulcrum out of range
    f.write_text(PAPER_TEXT.replace("[-0.60, 0.60, 1.0]", "[0.6, 0.6, 1.0]"))
    task = replace(load_task(f), frame=WorkpieceFrame((99.9, 0.0, 0.0)))  # fulcrum[0] at x = 100.5 m
    with pytest.raises(TaskError, match=r"placed by \[frame\]") as exc:
        fulcrums_in_base(task)
    assert exc.value.key == "fulcrum[0].position"
    f.write_text(PAPER_TEXT + "\n[frame]\nposition = [1e300, 0, 0]\n")
    rc, _, err = run_main(capsys, "plan", str(f), "-o", str(tmp_path / "o.csv"))
    assert rc == 2 and str(f) in one_line(err) and "key 'frame.position[0]'" in err


def test_bench_json_is_checked_before_the_benchmark(tmp_path, capsys, monkeypatch):
    from irb6_plan import bench

    def no_run(quick=False):
        raise AssertionError("the benchmark ran")

    monkeypatch.setattr(bench, "run", no_run)
    target = tmp_path / "missing" / "b.json"
    rc, out, err = run_main(capsys, "bench", "--quick", "--json", str(target))
    assert rc == 4 and str(target) in one_line(err) and out == ""


def test_the_docs_state_the_declared_bounds():
    from irb6_plan.dialog import MAX_ANSWER_CHARS, MAX_DIALOG_CHARS
    from irb6_plan.study import MAX_STUDY_CELLS, SCHEDULER_TIMEOUT_S

    docs = Path(__file__).resolve().parents[1] / "docs"
    guide, workcell = (docs / "guide.md").read_text(), (docs / "workcell.md").read_text()
    for text in (f"at most {MAX_TOML_DEPTH} deep", f"at most {MAX_OBSTACLES} `[[obstacle]]`",
                 f"at most {MAX_STUDY_CELLS} cells", f"at most {MAX_ANSWER_CHARS} characters",
                 f"{MAX_DIALOG_CHARS // 2**20} MiB in all"):
        assert text in " ".join(guide.split()), text
    for text in (f"at most {MAX_STUDY_CELLS}", f"within {SCHEDULER_TIMEOUT_S:g} s", f"up to {MAX_OBSTACLES}"):
        assert text in " ".join(workcell.split()), text


@pytest.mark.parametrize("reply", [b"HTTP/1.1 400 Bad Request\r\n\r\n", b"\xff" * 64,
                                   b"\x01" + b"\x00" * 12 + b"\x01\x00\x00"], ids=["http", "noise", "short-frame"])
def test_a_peer_that_is_not_a_dask_scheduler_is_named_so(tmp_path, capsys, reply):
    """A port that answers with bytes Dask cannot decode (an HTTP server, noise): one line
    saying it is not a Dask scheduler, exit 2 (not an out-of-memory message, nor exit 1)."""
    pytest.importorskip("distributed")
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)

    def answer():
        for _ in range(4):
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                conn.sendall(reply * 4)

    threading.Thread(target=answer, daemon=True).start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        rc, _, err = _study_on(capsys, tmp_path, address)
    finally:
        server.close()
    line = one_line(err)
    assert rc == 2 and f"--scheduler {address}: " in line, line
    assert "not as a Dask scheduler" in line or "no Dask scheduler answered" in line, line
    assert list(tmp_path.iterdir()) == []


def test_a_scheduler_without_workers_is_named_so(tmp_path):
    """A running scheduler with no worker: the study says so (exit 2), where Dask's "No valid
    workers found" (a TimeoutError, so an OSError) was reported as an OS error on the output."""
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        r = subprocess.run([sys.executable, "-m", "irb6_plan", "study", str(EXAMPLES / "workcell_table.toml"),
                            "--x", "0.5:0.6:2", "--y", "0:0:1", "--scheduler", cluster.scheduler_address, "-o",
                            str(tmp_path / "s.csv")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "the scheduler has no workers" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []
