"""Hostile input: every number, file, signal and stream a user can throw at it.

The task-file items are files in tests/data/bad (test_bad_input.py runs each); the rest are
here: streams, signals, outputs (modes, names, OS errors, over the input), trajectory CSVs,
the viewer, the API (IK on non-rotations, chunk, hand-built tasks), bounded reads, memory, and
a fuzz test of every key. The promise, everywhere: exit 0 with the output, or one line on
stderr naming the file (and the key and value for a task), the exit status of its kind, no
output file and no temporary file.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import signal
import stat
import subprocess
import sys
import threading
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from helpers import caught_signals, default_signals

from irb6_plan import KinematicsInputError, TaskError, Tool, checked, forward_kinematics, inverse_kinematics
from irb6_plan.cli import main
from irb6_plan.kinematics import ROTATION_TOL, inverse_kinematics_batch
from irb6_plan.task_io import load_task, parse_task

PAPER = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))
PAPER_TEXT = PAPER.read_text()
SRC = str(Path(__file__).resolve().parents[1] / "src")


def run(*args, cwd=None, env=None, timeout=120, **kw):
    e = dict(os.environ, PYTHONPATH=SRC, **(env or {}))
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=e, timeout=timeout, **kw)


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("irb6-plan: error: "), lines[0]
    return lines[0]


def in_process(capsys, *argv) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def paper_csv(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("csv") / "paper.csv"
    assert main(["plan", str(PAPER), "-o", str(out), "-q"]) == 0
    return out


# ----------------------------------------------------------------------------- streams


def test_closed_stderr_still_plans(tmp_path):
    """2>&- without --quiet: the progress bar has nowhere to go; the plan is written, exit 0."""
    out = tmp_path / "p.csv"
    q = shlex.quote
    cmd = f"exec {q(sys.executable)} -m irb6_plan.cli plan {q(str(PAPER))} -o {q(str(out))} 2>&-"
    r = subprocess.run(["sh", "-c", cmd], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONPATH=SRC))
    assert r.returncode == 0, r
    assert out.exists() and "wrote" in r.stdout


def test_ascii_stdout_prints_the_summary(tmp_path):
    r = run("plan", str(PAPER), "-o", str(tmp_path / "p.csv"), env={"PYTHONIOENCODING": "ascii"})
    assert r.returncode == 0, r.stderr
    assert "\\u0398'5 window" in r.stdout  # Θ escaped, not a UnicodeEncodeError


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("moment", ["handlers installed", "numpy loading", "pinocchio loading"])
def test_ctrl_c_during_start_up_is_an_interruption(tmp_path, moment):
    """SIGINT while the imports run: the one-line message and 130, no KeyboardInterrupt traceback.
    The signal is sent once the process is provably in irb6_plan's start-up: its handlers are in
    place (SIGHUP caught, which Python alone does not), or numpy's or Pinocchio's libraries are
    being mapped. (Before the interpreter runs any of the package's code, nothing can help.)"""
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan.cli", "plan", str(PAPER), "-o", str(tmp_path / "p.csv")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONPATH=SRC), preexec_fn=default_signals)
    try:
        lib = {"numpy loading": "numpy", "pinocchio loading": "pinocchio"}.get(moment)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and p.poll() is None:
            try:
                ready = caught_signals(p.pid) & (1 << (signal.SIGHUP - 1)) and (
                    lib is None or lib in Path(f"/proc/{p.pid}/maps").read_text())
            except OSError:
                ready = False
            if ready:
                break
            time.sleep(0.002)
        assert p.poll() is None, "the run ended before the signal"
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert one_line(err).endswith("interrupted; no output file was written")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- signals, outputs


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGTERM, signal.SIGINT])
def test_signal_while_writing_leaves_nothing(tmp_path, capsys, monkeypatch, sig, default_signal_dispositions):
    """A termination signal in the middle of the write: exit 130, no output, no temporary file."""
    from irb6_plan import trajectory_io

    real = trajectory_io._write_trajectory_csv

    def slow(traj, fh):
        fh.write(b"index,kind\n" * 1000)
        signal.pthread_kill(threading.get_ident(), sig)  # to this thread: os.kill may reach another
        time.sleep(0.5)  # the handler runs here (or where the writer lets go of the signals)
        real(traj, fh)

    monkeypatch.setattr(trajectory_io, "_write_trajectory_csv", slow)
    rc, _, err = in_process(capsys, "plan", str(PAPER), "-o", str(tmp_path / "p.csv"), "-q")
    assert rc == 130
    assert one_line(err).endswith("interrupted; no output file was written")
    assert list(tmp_path.iterdir()) == []


def test_output_over_the_input_is_refused(tmp_path, capsys):
    task = tmp_path / "task.csv"
    task.write_text(PAPER_TEXT)
    rc, _, err = in_process(capsys, "plan", str(task), "-o", str(task), "-q")
    assert rc == 2 and "is the input" in one_line(err)
    assert task.read_text() == PAPER_TEXT
    rc, _, err = in_process(capsys, "servo", str(task), "-o", str(task), "-q")
    assert rc == 2 and "is the input" in one_line(err)
    rc, _, err = in_process(capsys, "dialog", "-o", str(tmp_path / "x.csv"), "--task-out", str(tmp_path / "x.csv"))
    assert rc == 2 and "is also --task-out" in one_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.csv"]


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_outputs_respect_the_umask(tmp_path, capsys, paper_csv, umask):
    old = os.umask(umask)
    try:
        for name in ("p.csv", "p.json", "p.npz"):
            assert main(["plan", str(PAPER), "-o", str(tmp_path / name), "-q"]) == 0
        assert main(["plot", str(paper_csv), "-o", str(tmp_path / "f.png"), "-q"]) == 0
        from irb6_plan.trajectory_io import atomic_write_text

        atomic_write_text(tmp_path / "t.toml", PAPER_TEXT)  # dialog's task file, the HTML: the same writer
    finally:
        os.umask(old)
    for p in tmp_path.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p.name


def test_an_existing_output_keeps_its_mode(tmp_path):
    out = tmp_path / "p.csv"
    out.write_text("old")
    out.chmod(0o640)
    assert main(["plan", str(PAPER), "-o", str(out), "-q"]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and out.read_text().startswith("index,")


def test_a_255_character_output_name_works(tmp_path):
    out = tmp_path / ("x" * 251 + ".csv")
    assert len(out.name) == 255
    assert main(["plan", str(PAPER), "-o", str(out), "-q"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_a_link_to_a_device_is_refused_naming_the_users_path(tmp_path, capsys):
    """An output never writes through a link (to /dev/full here): exit 2, naming the path; a
    full disk is an OS error (exit 4): test_disk_full_in_the_middle_of_a_write."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    link = tmp_path / "full.csv"
    link.symlink_to("/dev/full")
    rc, _, err = in_process(capsys, "plan", str(PAPER), "-o", str(link), "-q")
    assert rc == 2
    line = one_line(err)
    assert f"{link}: is a symbolic link (to /dev/full)" in line and ".tmp" not in line
    assert [p.name for p in tmp_path.iterdir()] == ["full.csv"]


def test_disk_full_in_the_middle_of_a_write(tmp_path, capsys, monkeypatch):
    import errno

    from irb6_plan import trajectory_io

    def full(traj, fh):
        fh.write(b"index,kind\n")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(trajectory_io, "_write_trajectory_csv", full)
    out = tmp_path / "p.csv"
    rc, _, err = in_process(capsys, "plan", str(PAPER), "-o", str(out), "-q")
    assert rc == 4 and f"{out}: No space left on device" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_read_only_folder_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    if os.geteuid() == 0:  # root writes through permissions: use a folder the kernel refuses
        folder = Path("/sys")
        try:
            os.close(os.open(folder / "irb6-probe", os.O_WRONLY | os.O_CREAT | os.O_EXCL))
            pytest.skip("/sys is writable here")
        except OSError:
            pass
    else:
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o555)
    from irb6_plan.commands import common  # the commands' planning: the name they call

    def no_plan(*args, **kwargs):
        raise AssertionError("planned before the output was checked")

    monkeypatch.setattr(common, "plan", no_plan)
    rc, out, err = in_process(capsys, "plan", str(PAPER), "-o", str(folder / "p.csv"))
    assert rc == 4
    line = one_line(err)
    assert str(folder / "p.csv") in line and ("Permission denied" in line or "Read-only" in line)
    assert out == ""  # nothing planned: the output is checked first


# ----------------------------------------------------------------------------- CSVs, the viewer


def _bad_csvs(paper_csv: Path, tmp: Path) -> dict[str, Path]:
    lines = paper_csv.read_text().splitlines()
    head = lines[0].split(",")
    j = head.index("x_m")
    files = {
        "missing_column": "\n".join(",".join(c for k, c in enumerate(r.split(",")) if k != j) for r in lines),
        "cut_header": "\n".join([lines[0][: len(lines[0]) // 2]] + lines[1:]),
        "only_header": lines[0] + "\n",
        "nan_times": "\n".join([lines[0]] + [",".join("nan" if k == head.index("t_s") else c
                                                      for k, c in enumerate(r.split(","))) for r in lines[1:]]),
        "empty": "",
        "not_numbers": "\n".join([lines[0]] + [r.replace("AFP", "AFP").replace(",0,", ",zero,", 1) for r in lines[1:]]),
    }
    out = {}
    for name, text in files.items():
        p = tmp / f"{name}.csv"
        p.write_text(text)
        out[name] = p
    return out


def test_view_refuses_absurd_positions_in_a_csv(tmp_path, capsys, paper_csv):
    lines = paper_csv.read_text().splitlines()
    j = lines[0].split(",").index("x_m")
    rows = [r.split(",") for r in lines[1:]]
    rows[3][j] = "1e300"
    bad = tmp_path / "far.csv"
    bad.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    rc, _, err = in_process(capsys, "view", str(bad), "--html", str(tmp_path / "far.html"))
    assert rc == 2 and "beyond ±100 m" in one_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["far.csv"]


@pytest.mark.parametrize("command", ["plot", "view"])
def test_bad_trajectory_csvs(tmp_path, capsys, paper_csv, command):
    for name, path in _bad_csvs(paper_csv, tmp_path).items():
        out = tmp_path / ("f.png" if command == "plot" else "f.html")
        args = ["plot", str(path), "-o", str(out)] if command == "plot" else ["view", str(path), "--html", str(out)]
        rc, _, err = in_process(capsys, *args)
        assert rc == 2, (name, err)
        line = one_line(err)
        assert str(path) in line and "not a trajectory CSV" in line, (name, line)
        assert not out.exists()


@pytest.mark.parametrize("seconds", ["-1", "nan", "inf", "1e300"])
def test_view_seconds_checked_before_the_server_starts(capsys, seconds):
    rc, out, err = in_process(capsys, "view", "--pose", "0,-90,0,0,0", "--seconds", seconds)
    assert rc == 2 and "--seconds" in one_line(err)
    assert "meshcat scene at" not in out  # refused before the server starts


@pytest.mark.parametrize("tool", [["0", "-0.1"], ["1e300", "0.1"], ["0", "1e300"], ["nan", "0.1"]])
def test_view_refuses_absurd_tools(tmp_path, capsys, tool):
    out = tmp_path / "pose.html"
    rc, _, err = in_process(capsys, "view", "--pose", "0,-90,0,0,0", "--tool", *tool, "--html", str(out))
    assert rc == 2 and "--tool" in one_line(err)
    assert not out.exists()


def test_ctrl_c_on_the_live_viewer_is_not_an_error():
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan.cli", "view", "--pose", "0,-90,0,0,0", "--no-animation"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONPATH=SRC), preexec_fn=default_signals)
    try:
        seen = []
        while not seen or "meshcat scene at" not in seen[-1]:
            seen.append(p.stdout.readline())
            assert seen[-1], (seen, p.poll())
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:  # a failure: SIGTERM first, so that meshcat's server is stopped too
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    assert p.returncode == 0, err
    assert "viewer stopped" in out and "error" not in err and "Traceback" not in err


# ----------------------------------------------------------------------------- the API


def _pose():
    return forward_kinematics(np.deg2rad([135, -54.16, 28.90, -91, 0]), Tool(0.0, 0.16))


@pytest.mark.parametrize("damage", ["scaled", "sheared", "reflected", "bottom_row"])
def test_ik_rejects_matrices_that_are_not_rotations(damage):
    tool = Tool(0.0, 0.16)
    T = _pose()
    B = T.copy()
    if damage == "scaled":
        B[:3, :3] *= 1.001
    elif damage == "sheared":
        B[0, 1] += 1e-3
    elif damage == "reflected":
        B[:3, 1] *= -1.0  # det −1: orthonormal columns, not a rotation
    else:
        B[3, 0] = 1e-3
    assert bool(inverse_kinematics(T, tool).valid)
    ik = inverse_kinematics(B, tool)
    assert not bool(ik.valid) and not ik.solutions_valid.any()
    assert ik.rotation_error > ROTATION_TOL
    with pytest.raises(KinematicsInputError, match="not a rigid transform"):
        checked(ik)
    assert not bool(inverse_kinematics_batch(B, tool)[1])
    assert not inverse_kinematics_batch(np.stack([B] * 3), tool)[1].any()
    assert inverse_kinematics_batch(np.stack([T] * 3), tool)[1].all()
    R = T.copy()
    R[:3, :3] += 1e-8  # rounding well inside ROTATION_TOL still counts as a rotation
    assert bool(inverse_kinematics(R, tool, constraint_tol=1e-6).valid)


@pytest.mark.parametrize("kw", [{"chunk": -1}, {"chunk": 0}, {"chunk": 1.5}, {"threads": 0}, {"threads": -2}])
def test_ik_batch_refuses_bad_chunks(kw):
    with pytest.raises(KinematicsInputError):
        inverse_kinematics_batch(np.stack([_pose()] * 4), Tool(0.0, 0.16), **kw)


def test_plan_validates_hand_built_tasks():
    from irb6_plan.plan2 import plan
    from irb6_plan.task import Segment

    task = load_task(PAPER)
    f0, f1 = task.fulcrums
    bad = [  # built and planned inside the check: the records refuse some of them themselves
        lambda: replace(task, fulcrums=(replace(f0, time_s=2.0), f1)),  # decreasing times
        lambda: replace(task, generation=replace(task.generation, dp_m=float("nan"))),
        lambda: replace(task, segments=(Segment("zigzag", 0.004),)),
        lambda: replace(task, segments=(Segment("line", "fast"),)),
        lambda: replace(task, fulcrums=(f0,)),
        lambda: replace(task, generation=replace(task.generation, max_fulcrums=10**30)),
    ]
    for make in bad:
        with pytest.raises(TaskError):
            plan(make())
    with pytest.raises(TaskError, match="times must increase"):
        plan(bad[0]())
    assert len(plan(replace(task, fulcrums=(replace(f0, time_s=np.float64(0.0)), f1)))) == 898


def test_euler_angles_are_reduced_exactly():
    data = {"tool": {"l6": 0.0, "lambda6": 0.16}, "generation": {"kind": "free", "DP": 2e-4, "DF": 60.0},
            "fulcrum": [{"position": [-0.6, 0.6, 1.0], "T": 0.0,
                         "orientation": {"euler": [135.0 + 360 * 2000, 359.0, -720.0]}},
                        {"position": [-0.65, 0.6, 1.0], "T": 1.0, "orientation": {"psi": 1e5 + 0.5}}],
            "segment": [{"shape": "line", "dT": 0.004}]}
    task = parse_task(data)
    assert task.fulcrums[0].orientation.euler_deg == (135.0, 359.0, -0.0)
    assert task.fulcrums[1].orientation.psi_deg == math.fmod(1e5 + 0.5, 360.0) == 280.5


def test_a_small_phi_adjustment_within_df_is_still_made_and_reported():
    from irb6_plan.plan2 import plan

    traj = plan(load_task(PAPER))
    k = traj.summary.mfp_constraint[1]
    assert 0.0006 < k.phi_change_deg < 0.0007  # the paper's K: within DF, reported


# ----------------------------------------------------------------------------- resources


def test_task_reads_are_bounded(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # a 10 GB sparse file: refused without reading it
        fh.truncate(10 * 2**30)
    for path in ("/dev/zero", str(big)):
        if not os.path.exists(path):
            continue
        rc, _, err = in_process(capsys, "plan", path, "-o", str(tmp_path / "o.csv"))
        why = "is a device, not a regular file" if path == "/dev/zero" else "larger than 1 MiB"
        assert rc == 2 and why in one_line(err) and path in err  # refused by its kind and size, unread
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.toml"]


def test_memory_estimate_refuses_before_the_work(tmp_path, capsys, monkeypatch):
    from irb6_plan import guards

    monkeypatch.setattr(guards, "available_memory_bytes", lambda: 50 * 10**6)
    task = tmp_path / "big.toml"
    task.write_text(PAPER_TEXT.replace("DFW = 2.0", "DFW = 0.01\nmax_fulcrums = 10000000000"))
    rc, _, err = in_process(capsys, "plan", str(task), "-o", str(tmp_path / "o.csv"))
    line = one_line(err)
    assert rc == 2 and str(task) in line  # the estimate, refused before the fulcrums are made
    assert "fulcrums, which need about 156 MB of memory (1000 B per fulcrum), more than the 50 MB available" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.toml"]
    monkeypatch.setattr(guards, "available_memory_bytes", lambda: 10**5)  # the formula (1) stage too
    monkeypatch.setattr(guards, "CHECK_ABOVE_BYTES", 0)
    rc, _, err = in_process(capsys, "plan", str(PAPER), "-o", str(tmp_path / "o.csv"))
    assert rc == 2 and "formula (1) asks for 125 AFP intervals" in one_line(err)


# ----------------------------------------------------------------------------- messages


def test_messages_escape_and_shorten(tmp_path, capsys):
    task = tmp_path / "t.toml"
    task.write_text(PAPER_TEXT.replace('kind = "rough"', 'kind = "' + "\\u001b[2J\\n" * 50000 + '"')
                    .replace("[tool]", '[tool]\n"\\u001b]0;pwned\\u0007" = 1', 1))
    rc, _, err = in_process(capsys, "plan", str(task), "-o", str(tmp_path / "o.csv"))
    line = one_line(err)
    assert rc == 2 and "\x1b" not in err and "\x07" not in err and len(line) < 400
    assert "\\x1b]0;pwned\\x07" in line
    task.write_text(PAPER_TEXT.replace('kind = "rough"', 'kind = "' + "\\u001b[2J\\n" * 50000 + '"'))
    rc, _, err = in_process(capsys, "plan", str(task), "-o", str(tmp_path / "o.csv"))
    line = one_line(err)
    assert rc == 2 and "(250000 characters)" in line and len(line) < 400


# ----------------------------------------------------------------------------- the fuzz test

HUGE_INT = "9" * 401
NUMBERS = [HUGE_INT, "-" + HUGE_INT, "1e308", "-1e308", "5e-324", "-0.0", "nan", "inf", "-inf"]
CONTROL = ["\x00", "\x1b[2J", "a\nb", "\r", "\u202e", "\x7f", "\t"]


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str) and v.startswith("RAW:"):
        return v[4:]
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string (\\uXXXX escapes) is a TOML basic string
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {_toml(x)}" for k, x in v.items()) + " }"


def _text(data: dict) -> str:
    out = []
    for table in ("tool", "generation", "limits"):
        if table in data:
            out.append(f"[{table}]")
            out += [f"{json.dumps(k)} = {_toml(v)}" for k, v in data[table].items()]
    for arr in ("fulcrum", "segment"):
        for item in data[arr]:
            out.append(f"[[{arr}]]")
            out += [f"{json.dumps(k)} = {_toml(v)}" for k, v in item.items()]
    return "\n".join(out) + "\n"


def _base() -> dict:
    return {"tool": {"l6": 0.0, "lambda6": 0.16},
            "generation": {"kind": "rough", "DP": 0.0002, "DF": 60.0, "DFW": 2.0, "singular": "nearest",
                           "window": "jump", "constraint_tol": 1e-4, "max_correction": 0.01, "max_fulcrums": 100000},
            "fulcrum": [{"position": [-0.6, 0.6, 1.0], "T": 0.0, "orientation": {"euler": [135.0, 359.0, 0.0]}},
                        {"position": [-0.65, 0.6, 1.0], "T": 1.0,
                         "orientation": {"euler": [137.29, 1.0, 180.0], "frame": "cartesian"}}],
            "segment": [{"shape": "line", "dT": 0.004}],
            "limits": {"motor_velocity_deg_s": [100.0] * 5, "period_s": 0.002}}


def _numeric_slots():
    """(name, setter) for every numeric key of the task format."""
    slots = [(f"tool.{k}", lambda d, v, k=k: d["tool"].__setitem__(k, v)) for k in ("l6", "lambda6")]
    for k in ("DP", "DF", "DFW", "constraint_tol", "max_correction", "max_fulcrums"):
        slots.append((f"generation.{k}", lambda d, v, k=k: d["generation"].__setitem__(k, v)))
    slots.append(("generation.choices[0]", lambda d, v: d["generation"].__setitem__("choices", [v])))
    for i in range(2):
        slots.append((f"fulcrum[{i}].T", lambda d, v, i=i: d["fulcrum"][i].__setitem__("T", v)))
    for j in range(3):
        slots.append((f"fulcrum[1].position[{j}]", lambda d, v, j=j: d["fulcrum"][1]["position"].__setitem__(j, v)))
        slots.append((f"fulcrum[0].orientation.euler[{j}]",
                      lambda d, v, j=j: d["fulcrum"][0]["orientation"]["euler"].__setitem__(j, v)))
    slots.append(("fulcrum[1].orientation.psi", lambda d, v: d["fulcrum"][1].__setitem__("orientation", {"psi": v})))
    slots.append(("segment[0].dT", lambda d, v: d["segment"][0].__setitem__("dT", v)))
    slots.append(("limits.period_s", lambda d, v: d["limits"].__setitem__("period_s", v)))
    slots.append(("limits.motor_velocity_deg_s[4]",
                  lambda d, v: d["limits"]["motor_velocity_deg_s"].__setitem__(4, v)))
    return slots


def _string_slots():
    return [("generation.kind", lambda d, v: d["generation"].__setitem__("kind", v)),
            ("generation.singular", lambda d, v: d["generation"].__setitem__("singular", v)),
            ("generation.window", lambda d, v: d["generation"].__setitem__("window", v)),
            ("segment[0].shape", lambda d, v: d["segment"][0].__setitem__("shape", v)),
            ("fulcrum[1].orientation.frame", lambda d, v: d["fulcrum"][1]["orientation"].__setitem__("frame", v)),
            ("an unknown key", lambda d, v: d["generation"].__setitem__(f"x{v}y", 1)),
            ("an unknown table", lambda d, v: d["fulcrum"][0].__setitem__(v, {"a": 1}))]


def _promise(tmp_path, capsys, data: dict, what: str) -> int:
    task = tmp_path / "fuzz.toml"
    task.write_text(_text(data))
    out = tmp_path / "fuzz.csv"
    rc, _, err = in_process(capsys, "plan", str(task), "-o", str(out), "-q")
    if rc == 0:
        assert out.exists() and err == "", (what, err)
        out.unlink()
        (tmp_path / "fuzz.csv.meta.json").unlink()  # the CSV's sidecar, written with it
    else:
        assert rc == 2, (what, rc, err)
        line = one_line(err)
        assert str(task) in line, (what, line)
        assert all(c.isprintable() for c in line), (what, line)
        assert len(line) < 1200, (what, len(line))
        assert not out.exists(), what
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fuzz.toml"], what
    return rc


def test_base_of_the_fuzz_test_plans(tmp_path, capsys):
    assert _promise(tmp_path, capsys, _base(), "base") == 0


@pytest.mark.parametrize("slot", _numeric_slots(), ids=lambda s: s[0])
def test_fuzz_every_numeric_key(tmp_path, capsys, slot):
    name, setter = slot
    for value in NUMBERS:
        data = _base()
        setter(data, "RAW:" + value)
        rc = _promise(tmp_path, capsys, data, f"{name} = {value[:20]}")
        if value.lstrip("-") == HUGE_INT or value in ("nan", "inf", "-inf"):
            assert rc == 2, (name, value)  # never planned as some other number


@pytest.mark.parametrize("slot", _string_slots(), ids=lambda s: s[0])
def test_fuzz_every_string_key(tmp_path, capsys, slot):
    name, setter = slot
    for value in CONTROL:
        data = _base()
        setter(data, value)
        assert _promise(tmp_path, capsys, data, f"{name} = {value!r}") == 2
