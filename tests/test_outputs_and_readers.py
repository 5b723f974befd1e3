"""Outputs that cannot betray and readers that refuse: an output never follows a link nor writes
through a special file; a CSV and its sidecar carry a shared digest; every read is bounded,
validated the same way whatever the format, and fails with a PlanError naming the file; an
interrupt leaves no temporary file and ends with 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import default_signals
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from irb6_plan import (
    KinematicsInputError,
    PlanError,
    forward_kinematics,
    load_task,
    plan,
    read_trajectory,
    trajectory_io,
    write_trajectory,
)
from irb6_plan.cli import main
from irb6_plan.errors import ResourceError, Terminated
from irb6_plan.trajectory_io import PAIR_KEY, atomic_write_text, meta_path

SMALL = Path(__file__).parent / "data" / "v0_2_0" / "small.toml"
"""A 21-fulcrum line: its files are small, so that reading them hundreds of times is quick."""


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict:
    """The small task's trajectory as CSV (with its sidecar), JSON and NPZ, and its setpoint CSV."""
    from irb6_plan.servo import servo
    from irb6_plan.setpoints_io import write_setpoints

    d = tmp_path_factory.mktemp("files")
    traj = plan(load_task(SMALL), verify=False, alternatives=False)
    out = {"traj": traj, "dir": d}
    for suffix in ("csv", "json", "npz"):
        out[suffix] = write_trajectory(traj, d / f"t.{suffix}")
    out["sp"] = write_setpoints(servo(traj, period_s=0.01), d / "sp.csv")
    return out


def _err(capsys, *argv) -> tuple[int, str]:
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    return rc, err


# ----------------------------------------------------------------------------- outputs


def test_an_output_that_is_a_link_is_refused_and_its_target_kept(tmp_path, capsys):
    """`ln -s important.txt o.csv; irb6-plan plan t.toml -o o.csv` leaves important.txt as it was:
    a link as any output (or as a CSV's sidecar) is refused, exit 2 naming it, before any work."""
    important = tmp_path / "important.txt"
    important.write_text("keep me\n")
    cases = [("plan", SMALL, "-o", "{}.csv"), ("servo", SMALL, "-o", "{}.csv"), ("plot", SMALL, "-o", "{}.png"),
             ("view", SMALL, "--html", "{}.html"), ("study", SMALL, "--x", "0:1:2", "--y", "0:1:2", "-o", "{}.csv"),
             ("dialog", "-o", "d.csv", "--task-out", "{}.toml"), ("bench", "--quick", "--json", "{}.json"),
             ("study", SMALL, "--x", "0:1:2", "--y", "0:1:2", "-o", "st.csv", "--plot", "{}.png")]
    for k, case in enumerate(cases):
        link = tmp_path / f"o{k}"
        argv = [str(a).format(link) for a in case]
        out = Path(next(a for a in argv if a.startswith(str(link))))
        out.symlink_to(important)
        rc, err = _err(capsys, *argv)
        assert rc == 2 and f"output {out}: is a symbolic link (to {important})" in err, (case, err)
    side = tmp_path / "s.csv.meta.json"
    side.symlink_to(important)
    rc, err = _err(capsys, "plan", SMALL, "-o", tmp_path / "s.csv", "-q")
    assert rc == 2 and f"output {side}: is a symbolic link" in err and not (tmp_path / "s.csv").exists()
    with pytest.raises(PlanError, match="is a symbolic link"):  # the library's writers: the same rule
        atomic_write_text(tmp_path / "o0.csv", "x\n")
    assert important.read_text() == "keep me\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".irb6-")]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_an_output_that_is_a_fifo_or_a_device_is_refused(tmp_path, capsys, files):
    """An output that is a FIFO (nobody reads it: the run would block for ever) or a device
    (/dev/null behind a name) is refused at once (exit 2), by the library's writers too."""
    fifo = tmp_path / "o.csv"
    os.mkfifo(fifo)
    rc, err = _err(capsys, "plan", SMALL, "-o", fifo, "-q")
    assert rc == 2 and f"output {fifo}: is a FIFO, not a regular file" in err
    with pytest.raises(PlanError, match="is a FIFO"):
        write_trajectory(files["traj"], fifo)
    for special in ("/dev/null", "/dev/stdout"):
        if os.path.exists(special):
            with pytest.raises(PlanError, match="is a (device|symbolic link)"):
                atomic_write_text(special, "x\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv"]


def test_a_name_that_is_not_utf8_is_refused_with_exit_2(tmp_path, capsys):
    name = os.fsdecode(os.fsencode(str(tmp_path)) + b"/\xff.csv")
    rc, err = _err(capsys, "plan", SMALL, "-o", name, "-q")
    assert rc == 2 and "its name is not UTF-8 text" in err and list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- the pair


def test_a_cut_csv_or_another_runs_sidecar_is_refused(tmp_path, capsys, files):
    """A CSV cut at a row boundary, or beside a sidecar written with another CSV, is not read
    as if whole: the sidecar's digest (PAIR_KEY) refuses the pair, exit 2 naming both files."""
    text = files["csv"].read_bytes()
    side = meta_path(files["csv"]).read_bytes()
    assert json.loads(side)[PAIR_KEY]["rows"] == len(files["traj"])
    cut = tmp_path / "cut.csv"
    cut.write_bytes(b"".join(text.splitlines(keepends=True)[:-5]))  # five whole rows fewer
    meta_path(cut).write_bytes(side)
    other = tmp_path / "other.csv"
    other.write_bytes(text.replace(b",MFP,", b",AFP,", 1))  # another run's rows, equally well formed
    meta_path(other).write_bytes(side)
    for bad in (cut, other):
        with pytest.raises(PlanError, match=f"does not match its sidecar {meta_path(bad).name}"):
            read_trajectory(bad)
        for argv in (("plot", bad, "-o", tmp_path / "p.png"), ("view", bad, "--html", tmp_path / "v.html")):
            rc, err = _err(capsys, *argv)
            assert rc == 2 and f"{bad}: does not match its sidecar" in err, err
    sp = files["sp"].read_bytes()
    spcut = tmp_path / "spcut.csv"
    spcut.write_bytes(b"".join(sp.splitlines(keepends=True)[:-3]))
    meta_path(spcut).write_bytes(meta_path(files["sp"]).read_bytes())
    rc, err = _err(capsys, "plot", spcut, "-o", tmp_path / "p.png")
    assert rc == 2 and "does not match its sidecar spcut.csv.meta.json" in err
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "v.html").exists()


def test_a_sidecar_without_the_digest_is_read_unchecked(tmp_path, files):
    """Sidecars written before the digest existed (release 0.2.0's: tests/test_old_files.py) are
    read as they were, their pair unchecked; the key's absence is the only way to be one."""
    meta = json.loads(meta_path(files["csv"]).read_text())
    del meta[PAIR_KEY]
    p = tmp_path / "old.csv"
    p.write_bytes(files["csv"].read_bytes())
    meta_path(p).write_text(json.dumps(meta))
    assert len(read_trajectory(p)) == len(files["traj"])


# ----------------------------------------------------------------------------- bounds


def test_an_npz_is_bounded_by_its_members_before_they_are_loaded(tmp_path, monkeypatch, files):
    """A small NPZ whose members inflate beyond the bound (a zip bomb), or has more members than
    a trajectory could, is refused from its directory, before anything is decompressed."""
    monkeypatch.setattr(trajectory_io, "MAX_TABLE_BYTES", 2**20)  # the bound, small, for a quick bomb
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("x_m.npy", b"\0" * (2 * 2**20))
    assert bomb.stat().st_size < 2**14
    with pytest.raises(PlanError, match="uncompressed, more than"):
        read_trajectory(bomb)
    many = tmp_path / "many.npz"
    np.savez(many, **{f"c{k}": np.zeros(1) for k in range(trajectory_io.NPZ_MEMBERS_MAX + 1)})
    with pytest.raises(PlanError, match="members, more than"):
        read_trajectory(many)


def test_a_file_too_large_for_its_bound_or_the_memory_is_refused_before_it_is_read(tmp_path, monkeypatch):
    """A 2 GB CSV is refused before it is read (parsing it would take 4.2 GB): its size is checked first,
    against the bound and against the memory its parsing needs (ResourceError naming it)."""
    from irb6_plan import guards

    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:
        fh.truncate(4 * 2**20)  # sparse: nothing is written or read
    monkeypatch.setattr(guards, "available_memory_bytes", lambda: 2**20)
    with pytest.raises(ResourceError, match=f"{big}: reading this trajectory CSV of 4.19 MB needs about"):
        read_trajectory(big)
    monkeypatch.setattr(trajectory_io, "MAX_TABLE_BYTES", 2**20)
    with pytest.raises(PlanError, match="larger than 1 MiB, the most a trajectory CSV is read"):
        read_trajectory(big)


def test_reading_a_small_csv_needs_little_memory(files):
    """The sidecar's reader does not reserve its whole bound (256 MiB) for every read: a 10 kB
    trajectory CSV and its sidecar take less than 4 MB (peak of Python's allocations)."""
    read_trajectory(files["csv"])
    tracemalloc.start()
    try:
        read_trajectory(files["csv"])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4e6, peak


# ----------------------------------------------------------------------------- validation


def _json_with(files, tmp_path, name, change) -> Path:
    doc = json.loads(files["json"].read_text())
    change(doc)
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(doc))
    return p


def test_one_validation_of_a_read_table_whatever_its_format(tmp_path, files):
    """JSON trajectories get the CSV's checks (NaN or decreasing times, x = 1e300 and
    kind = 7 are refused), and so does a CSV with its sidecar (x_m = 1e300): one check for all."""

    def col(name, k, v):
        return lambda d: d["data"][name].__setitem__(k, v)

    bad = {"nan_time": (col("t_s", 3, None), "row 4: .* is not finite"),
           "decreasing": (col("t_s", 3, -1.0), "the time decreases at row 4"),
           "far": (col("x_m", 2, 1e300), "column 'x_m' holds a position beyond"),
           "kind7": (lambda d: d["data"].__setitem__("kind", [7] * len(d["data"]["kind"])), "column 'kind' holds int"),
           "kindX": (col("kind", 5, "X7"), "column 'kind', row 6: 'X7' is none of MFP, AFP, AIFP"),
           "unequal": (lambda d: d["data"]["y_m"].pop(), "one length of at least 1"),
           "data_list": (lambda d: d.__setitem__("data", [1]), "its 'data' is \\[1\\], not an object"),
           "nested": (col("z_m", 1, [1.0, 2.0]), "column 'z_m'")}
    for name, (change, why) in bad.items():
        with pytest.raises(PlanError, match=why):
            read_trajectory(_json_with(files, tmp_path, name, change))
    text = files["csv"].read_text().splitlines(keepends=True)
    cells = text[2].split(",")
    cells[4] = "1e300"  # x_m
    far = tmp_path / "far.csv"
    far.write_text("".join(text[:2] + [",".join(cells)] + text[3:]))
    meta = json.loads(meta_path(files["csv"]).read_text())
    del meta[PAIR_KEY]  # an older file's sidecar: its rows are still checked
    meta_path(far).write_text(json.dumps(meta))
    with pytest.raises(PlanError, match="column 'x_m' holds a position beyond"):
        read_trajectory(far)


def test_damaged_files_are_plan_errors_naming_them(tmp_path, capsys, files):
    """Trajectory.read raised RecursionError, EOFError or AttributeError on some damaged files,
    an empty .npz got the dialog's 'input ended', a sidecar's task_toml of 5 was an internal
    error (exit 1): each is a PlanError naming the file (exit 2)."""
    empty = tmp_path / "e.npz"
    empty.write_bytes(b"")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    toml5 = tmp_path / "toml5.csv"
    toml5.write_bytes(files["csv"].read_bytes())
    meta = json.loads(meta_path(files["csv"]).read_text())
    meta_path(toml5).write_text(json.dumps(dict(meta, task_toml=5)))
    complex_npz = tmp_path / "c.npz"
    with np.load(files["npz"]) as z:
        members = {k: z[k] for k in z.files}
    members["x_m"] = members["x_m"] + 1j
    np.savez(complex_npz, **members)
    for p, why in ((empty, "an empty file"), (deep, "nested too deeply"), (toml5, "its task_toml is 5"),
                   (complex_npz, "column 'x_m' holds complex128")):
        with pytest.raises(PlanError, match=why):
            read_trajectory(p)
        rc, err = _err(capsys, "plot", p, "-o", tmp_path / "p.png")
        assert rc == 2 and str(p) in err and "input ended" not in err, err


def test_running_out_of_memory_while_reading_says_so(tmp_path, capsys, monkeypatch, files):
    """Every MemoryError said 'raise DP, DF, DFW or dT', even for a file read: reading says what
    ran out, naming the file."""

    def no_memory(raw):
        raise MemoryError

    monkeypatch.setattr(trajectory_io, "parse_csv", no_memory)
    rc, err = _err(capsys, "plot", files["csv"], "-o", tmp_path / "p.png")
    assert rc == 2 and f"{files['csv']}: not enough memory to read this trajectory file" in err
    assert "DFW" not in err


def test_running_out_of_memory_in_a_study_says_it_is_the_grid(tmp_path, capsys, monkeypatch):
    from irb6_plan import study

    def no_memory(*args, **kw):
        raise MemoryError

    monkeypatch.setattr(study, "run_study", no_memory)
    framed = tmp_path.parent / f"{tmp_path.name}_framed.toml"  # the study needs a [frame]; outside tmp_path
    framed.write_text(SMALL.read_text() + "\n[frame]\nposition = [0.0, 0.0, 0.0]\n")
    rc, err = _err(capsys, "study", framed, "--x", "0:1:2", "--y", "0:1:2", "-o", tmp_path / "s.csv", "-q")
    assert rc == 2 and "not enough memory for the study grid" in err and "DFW" not in err
    assert list(tmp_path.iterdir()) == []


def test_complex_poses_are_refused_not_cut_to_their_real_part():
    pose = forward_kinematics(np.deg2rad([10.0, -80.0, 10.0, -20.0, 5.0]))
    with pytest.raises(KinematicsInputError, match="complex"):
        forward_kinematics(np.deg2rad([10.0, -80.0, 10.0, -20.0, 5.0]) + 1e-3j)
    from irb6_plan import inverse_kinematics

    with pytest.raises(KinematicsInputError, match="complex"):
        inverse_kinematics(pose + 0j)


# ----------------------------------------------------------------------------- interrupts


def test_an_interrupt_between_creating_and_recording_a_temporary_leaves_nothing(tmp_path, monkeypatch):
    """A signal in the gap between os.open and recording the temporary name leaves no empty
    .irb6-*.tmp: the writers hold the termination signals across that gap (and across
    their renames), so the signal, sent from inside os.open here, arrives after it."""

    class Stop(Exception):
        pass

    def raise_stop(signum, frame):
        raise Stop

    real_open = os.open

    def open_then_signal(path, *args, **kw):
        fd = real_open(path, *args, **kw)
        if ".irb6-" in str(path):
            # to this thread, which holds the signal: pending until the mask is lifted. A
            # signal to the process (os.kill) may go to another of pytest's threads and be
            # acted on at any later moment, after the write even.
            signal.pthread_kill(threading.get_ident(), signal.SIGTERM)
        return fd

    saved = signal.signal(signal.SIGTERM, raise_stop)
    try:
        monkeypatch.setattr(os, "open", open_then_signal)
        with pytest.raises(Stop):
            atomic_write_text(tmp_path / "o.txt", "x\n")
    finally:
        monkeypatch.undo()
        signal.signal(signal.SIGTERM, saved)
    assert list(tmp_path.iterdir()) == []


def _signal_from_another_thread(sig):
    """Send ``sig`` as a terminal or a ``kill`` does to a process whose main thread holds it:
    another thread takes it (raise() there is synchronous), and Python runs the handler in the
    main thread at its next check, inside the held block. (A new thread inherits the mask.)"""

    def unblock_and_raise():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {sig})
        signal.raise_signal(sig)

    t = threading.Thread(target=unblock_and_raise)
    t.start()
    t.join()


def _wait_until(done, what, timeout_s=10.0):
    """Sleep in small steps (each lets the main thread run a pending handler) until ``done()``."""
    end = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > end:
            pytest.fail(f"waited {timeout_s} s for {what}")
        time.sleep(0.001)


def test_an_interrupt_between_the_renames_of_a_pair_is_acted_on_after_both(tmp_path, monkeypatch, files):
    """The command line's handler defers an interrupt that comes while a writer holds the
    signals: a SIGTERM after the CSV's rename does not leave it without its sidecar; both
    are renamed, then the run stops, and the pair reads."""
    from irb6_plan import cli

    real_replace = os.replace
    calls = []

    def replace_then_signal(src, dst):
        real_replace(src, dst)
        calls.append(dst)
        if len(calls) == 1:
            _signal_from_another_thread(signal.SIGTERM)
            _wait_until(lambda: cli._stopping, "the handler to run in the main thread")

    cli._stopping.clear()
    saved = signal.signal(signal.SIGTERM, cli._on_signal)
    try:
        monkeypatch.setattr(os, "replace", replace_then_signal)
        with pytest.raises(Terminated):
            write_trajectory(files["traj"], tmp_path / "o.csv")
    finally:
        monkeypatch.undo()
        signal.signal(signal.SIGTERM, saved)
        cli._stopping.clear()
    assert len(calls) == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["o.csv", "o.csv.meta.json"]
    assert len(read_trajectory(tmp_path / "o.csv")) == len(files["traj"])


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux's /proc")
def test_signals_that_follow_an_interrupt_still_end_with_130(tmp_path):
    """A second SIGTERM within ~50 ms of the first does not end the run with 143 (Python's
    finalization restores the default action): a burst of them, from the moment the run has
    loaded numpy (which only cli.main does, its handlers in place), ends it with 130."""
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan", "plan", str(SMALL), "-o", "o.csv", "-q"],
                         cwd=tmp_path, stderr=subprocess.PIPE, preexec_fn=default_signals)
    end = time.monotonic() + 60
    maps = Path(f"/proc/{p.pid}/maps")
    while p.poll() is None and time.monotonic() < end and "_multiarray_umath" not in maps.read_text():
        time.sleep(0.005)
    while p.poll() is None and time.monotonic() < end:
        p.send_signal(signal.SIGTERM)
        time.sleep(0.002)
    err = p.communicate(timeout=60)[1].decode()
    assert p.returncode == 130, (p.returncode, err)
    assert "interrupted; no output file was written" in err and list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- fuzz

_MUTATION = st.one_of(
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(0, 255)),
    st.tuples(st.just("cut"), st.floats(0, 1), st.just(0)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.integers(0, 255)),
    st.tuples(st.just("repeat"), st.floats(0, 1), st.integers(1, 400)),
)
READ_PEAK_BYTES = 64 * 2**20
"""The most Python may allocate to read one mutated small file (its CSV is 10 kB): a bound far
above the 1 MB a sound read takes, far below what an unbounded read of a damaged length takes."""


def _mutate(raw: bytes, mutations) -> bytes:
    b = bytearray(raw)
    for how, where, arg in mutations:
        k = min(int(where * len(b)), max(len(b) - 1, 0))
        if how == "flip" and b:
            b[k] = arg
        elif how == "cut":
            del b[k:]
        elif how == "insert":
            b[k:k] = bytes([arg])
        elif how == "repeat":
            b[k:k] = b[k:k + arg]
    return bytes(b)


def _read_or_refuse(path: Path) -> None:
    """Read ``path`` (a PlanError is a refusal), Python's allocations' peak under the bound
    (tracemalloc runs across the whole fuzz test: started and stopped once)."""
    tracemalloc.reset_peak()
    try:
        read_trajectory(path)
    except PlanError:
        pass
    peak = tracemalloc.get_traced_memory()[1]
    assert peak < READ_PEAK_BYTES, peak


def test_an_npz_whose_member_names_an_unknown_compression_is_refused(files, tmp_path):
    """A member whose header names an unknown compression method (zipfile raises
    NotImplementedError for it) is a PlanError naming the file, as every other damage is (the
    fuzz below found it)."""
    import struct

    raw = bytearray(files["npz"].read_bytes())
    for sig, at in ((b"PK\x01\x02", 10), (b"PK\x03\x04", 8)):  # central directory, local header
        i = raw.find(sig)
        raw[i + at:i + at + 2] = struct.pack("<H", 99)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(PlanError, match="bad.npz"):
        read_trajectory(bad)


@pytest.mark.parametrize("target", ["csv", "sidecar", "json", "npz"])
def test_fuzz_every_mutation_of_a_real_file_is_read_or_refused(files, tmp_path_factory, target):
    """Mutated real outputs (bytes flipped, inserted, repeated, the file cut): each is read or
    refused with a PlanError, within READ_PEAK_BYTES. The CSV is mutated beside a sidecar
    without the digest (an older file's), so that its parser is what meets the damage."""
    d = tmp_path_factory.mktemp(f"fuzz_{target}")
    src = files["csv"] if target in ("csv", "sidecar") else files[target]
    meta = json.loads(meta_path(files["csv"]).read_text())
    if target == "csv":
        del meta[PAIR_KEY]
    original = json.dumps(meta, indent=1).encode() if target == "sidecar" else src.read_bytes()
    path = d / ("t.csv" if target in ("csv", "sidecar") else src.name)
    if target in ("csv", "sidecar"):
        path.write_bytes(src.read_bytes())
        meta_path(path).write_text(json.dumps(meta, indent=1))
    mutated = meta_path(path) if target == "sidecar" else path

    @settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.lists(_MUTATION, min_size=1, max_size=4))
    def check(mutations):
        mutated.write_bytes(_mutate(original, mutations))
        _read_or_refuse(path)

    tracemalloc.start()
    try:
        check()
    finally:
        tracemalloc.stop()


def test_fuzz_setpoint_csvs_are_read_or_refused(files, tmp_path_factory):
    from irb6_plan.setpoints_io import read_setpoints

    d = tmp_path_factory.mktemp("fuzz_sp")
    original = files["sp"].read_bytes()
    meta = json.loads(meta_path(files["sp"]).read_text())
    del meta[PAIR_KEY]
    path = d / "sp.csv"
    meta_path(path).write_text(json.dumps(meta))

    @settings(max_examples=50, deadline=None)
    @given(st.lists(_MUTATION, min_size=1, max_size=3))
    def check(mutations):
        path.write_bytes(_mutate(original, mutations))
        try:
            read_setpoints(path)
        except PlanError:
            pass

    check()

