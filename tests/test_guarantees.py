"""Guarantees a user can rely on whatever the input, each tested the way a user meets it."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import pytest

PAPER = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))


def test_text_from_a_file_cannot_inject_script_into_the_html(tmp_path):
    """A task whose path holds HTML: the offline scene embeds it escaped, never as markup."""
    evil = tmp_path / "x</script><svg onload=alert(1)>\x1b[31m"  # and an ESC for the <title>
    evil.mkdir(parents=True)  # "x<" and, inside it, "script><svg onload=alert(1)>"
    shutil.copy(PAPER, evil / "t.toml")
    out = tmp_path / "v.html"
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "view", str(evil / "t.toml"), "--html", str(out),
                        "--no-animation"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    page = out.read_text()
    assert "<svg onload" not in page and "</script><svg" not in page
    assert page.count("</script>") == page.count("<script>")  # every element closes where it was meant to
    assert "\x1b" not in page and "\\x1b[31m" in page[:page.index("</title>")]


def test_script_json_round_trips_and_has_no_markup():
    import json

    from irb6_plan.viewer import script_json

    for text in ("x</script><svg onload=alert(1)>", "<!-- a & b -->", "line\u2028sep\u2029", "plain"):
        lit = script_json({"t": text})
        assert json.loads(lit) == {"t": text}
        assert not set("<>&\u2028\u2029") & set(lit)


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _listening_addresses(pid: int) -> set[str]:
    """The local addresses (host:port) on which process ``pid`` listens, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for row in Path(table).read_text().splitlines()[1:]:
            f = row.split()
            if f[3] == "0A" and f[9] in inodes:  # 0A: LISTEN
                host, port = f[1].split(":")
                if width == 8:
                    host = ".".join(str(int(host[i:i + 2], 16)) for i in (6, 4, 2, 0))
                found.add(f"{host}:{int(port, 16)}")
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the listening sockets from Linux's /proc")
def test_the_live_viewer_listens_on_loopback_only_and_dies_with_its_parent():
    """`irb6-plan view TASK` serves the scene on 127.0.0.1 alone (web page and ZeroMQ), and its
    server stops by itself when the viewer is killed with SIGKILL."""
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan", "view", str(PAPER), "--no-animation", "--seconds", "120"],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = ""
        deadline = time.monotonic() + 90
        while "meshcat scene at" not in line and time.monotonic() < deadline and p.poll() is None:
            line = p.stdout.readline()
        assert "http://127.0.0.1:" in line, (line, p.poll())
        servers = _children(p.pid)
        assert len(servers) == 1
        addrs = _listening_addresses(servers[0])
        assert len(addrs) == 2 and all(a.startswith("127.0.0.1:") for a in addrs), addrs
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        p.stdout.close()
    deadline = time.monotonic() + 10
    while Path(f"/proc/{servers[0]}").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    gone = not Path(f"/proc/{servers[0]}").exists() or "Z" in Path(f"/proc/{servers[0]}/stat").read_text().split()[2]
    assert gone, "the viewer's server outlived the viewer"


def test_text_from_a_file_is_escaped_where_it_is_printed(tmp_path):
    """An obstacle's name and a task's file name holding ESC, OSC or U+202E reach the summary
    escaped (as \\x1b, \\u202e), never as raw control characters."""
    cell = Path(str(resources.files("irb6_plan") / "data" / "examples" / "workcell_table.toml")).read_text()
    evil_name = "pil\x1b[31mlar\u202e"
    task = tmp_path / "t\x1b]0;owned\x07.toml"
    task.write_text(cell.replace('name = "pillar"', 'name = "pil\\u001b[31mlar\\u202e"'))  # the nearest one
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "plan", str(task), "-o", str(tmp_path / "o.csv")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "\x1b" not in r.stdout and "\x07" not in r.stdout and "\u202e" not in r.stdout
    assert "\\x1b]0;owned\\x07.toml" in r.stdout  # the file name, escaped
    assert evil_name not in r.stdout and "pil\\x1b[31mlar\\u202e" in r.stdout  # the obstacle's name, escaped


def _cli(*args, cwd, stdin=subprocess.DEVNULL):
    return subprocess.run([sys.executable, "-m", "irb6_plan", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, stdin=stdin)


def test_a_sidecar_never_replaces_an_input(tmp_path):
    """`plan o.csv.meta.json -o o.csv` and `dialog -o d.csv --task-out d.csv.meta.json` are
    refused before any work (exit 2): the CSV's sidecar would have replaced the task file."""
    task = tmp_path / "o.csv.meta.json"
    task.write_text(PAPER.read_text())
    r = _cli("plan", task.name, "-o", "o.csv", "-q", cwd=tmp_path)
    assert r.returncode == 2 and "its sidecar o.csv.meta.json is o.csv.meta.json" in r.stderr
    assert task.read_text() == PAPER.read_text() and sorted(p.name for p in tmp_path.iterdir()) == [task.name]
    r = _cli("servo", task.name, "-o", "o.csv", "-q", cwd=tmp_path)
    assert r.returncode == 2 and task.read_text() == PAPER.read_text()
    r = _cli("dialog", "-o", "d.csv", "--task-out", "d.csv.meta.json", cwd=tmp_path)
    assert r.returncode == 2 and "its sidecar d.csv.meta.json" in r.stderr and r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == [task.name]


def test_a_sidecar_that_is_not_a_regular_file_is_refused_before_any_work(tmp_path):
    """A sidecar path that is a folder is an OS refusal (exit 4), a link (to /dev/full) a refused
    output (exit 2), each found before planning: the old CSV is left as it was."""
    (tmp_path / "x.csv.meta.json").mkdir()
    r = _cli("plan", PAPER, "-o", "x.csv", "-q", cwd=tmp_path)
    assert r.returncode == 4 and "x.csv.meta.json: the sidecar is not a regular file" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    if Path("/dev/full").exists():
        (tmp_path / "y.csv").write_text("old\n")
        (tmp_path / "y.csv.meta.json").symlink_to("/dev/full")
        r = _cli("plan", PAPER, "-o", "y.csv", "-q", cwd=tmp_path)
        assert r.returncode == 2 and "y.csv.meta.json: is a symbolic link" in r.stderr
        assert (tmp_path / "y.csv").read_text() == "old\n"


def test_the_servo_period_is_bounded_where_it_is_given(tmp_path):
    """A servo period outside [1e-5, 1] s is refused before any work (exit 2), naming the
    option or the key and the bound (1e12 s would give one setpoint at t = 0, the end pose)."""
    from irb6_plan.limit_quantities import PERIOD_BOUNDS_S

    assert PERIOD_BOUNDS_S == (1e-5, 1.0)
    for period in ("1e12", "5e-324", "1.5", "0"):
        r = _cli("servo", PAPER, "-o", "s.csv", "--period", period, "-q", cwd=tmp_path)
        assert r.returncode == 2 and "--period" in r.stderr and "within [1e-05, 1] s" in r.stderr, (period, r.stderr)
    task = tmp_path / "t.toml"
    task.write_text(PAPER.read_text() + "\n[limits]\nperiod_s = 1e300\n")
    r = _cli("servo", task, "-o", "s.csv", "-q", cwd=tmp_path)
    assert r.returncode == 2 and "'limits.period_s' = 1e+300" in r.stderr and "within [1e-05, 1] s" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_inputs_are_regular_files_checked_before_they_are_read(tmp_path):
    """A FIFO as the task file or as a CSV's sidecar, or a sidecar linked to /dev/zero, is
    refused at once (exit 2, naming why) instead of waiting for a writer or reading forever."""
    os.mkfifo(tmp_path / "fifo.toml")
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "plan", "fifo.toml", "-o", "o.csv"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)  # a hang fails here instead of blocking the suite
    assert r.returncode == 2 and "fifo.toml: is a FIFO, not a regular file" in r.stderr
    assert _cli("plan", PAPER, "-o", "t.csv", "-q", cwd=tmp_path).returncode == 0
    side = tmp_path / "t.csv.meta.json"
    for make in (lambda: os.mkfifo(side), lambda: side.symlink_to("/dev/zero")):
        side.unlink()
        make()
        r = subprocess.run([sys.executable, "-m", "irb6_plan", "plot", "t.csv", "-o", "t.png"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "not a regular file: a sidecar is read from a file" in r.stderr, r.stderr
        assert not (tmp_path / "t.png").exists()


def test_a_stream_that_keeps_answering_wrong_ends_the_dialog(tmp_path):
    """`yes | irb6-plan dialog` is not asked for ever (unbounded, 107 MB of output in 20 s): after
    dialog.MAX_ANSWERS unaccepted answers to one question it stops, exit 2, nothing written."""
    from irb6_plan.dialog import MAX_ANSWERS

    r = subprocess.run([sys.executable, "-m", "irb6_plan", "dialog", "-o", "y.csv", "--task-out", "y.toml"],
                       input="y\n" * 10_000, capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and f"{MAX_ANSWERS} answers in a row were not accepted" in r.stderr
    assert r.stdout.count("not accepted") == MAX_ANSWERS and list(tmp_path.iterdir()) == []


def test_each_written_guarantee_names_tests_that_exist():
    """docs/guide.md's "7. Guarantees" is the one place the rules are written: each rule names
    the tests that keep it, and each named test is defined in tests/ (a renamed or deleted test
    fails here, not silently in the docs)."""
    root = Path(__file__).resolve().parents[1]
    guide = (root / "docs" / "guide.md").read_text()
    section = guide[guide.index("## 7. Guarantees"):]
    section = section[:section.index("\nNext:")]
    rules = [r for r in section.split("\n- **")[1:]]
    assert len(rules) == 8, len(rules)
    defined = set()
    for f in (root / "tests").glob("test_*.py"):
        defined |= set(re.findall(r"^def (test_\w+)", f.read_text(), re.M))
    for rule in rules:
        named = re.findall(r"\b(test_\w+)", rule)
        assert named, f"a guarantee names no test: {rule[:60]!r}"
        missing = [t for t in named if t not in defined]
        assert not missing, f"{rule[:50]!r} names tests that do not exist: {missing}"


def test_a_file_name_holding_escapes_is_escaped_in_the_study_table_and_the_figure(monkeypatch):
    """The study's ``error`` column and a figure's title are written from text that holds the
    task's file name: an ESC or a U+202E there is escaped, as on the terminal."""
    import matplotlib

    matplotlib.use("Agg")
    import irb6_plan.plan2 as plan2
    from irb6_plan import PlanError, load_task, study
    from irb6_plan.plots import plot_columns
    from irb6_plan.study import evaluate_cell

    task = load_task(PAPER)
    traj = plan2.plan(task)  # verified: the σ_min panel has values

    def refuse(*args, **kwargs):
        raise PlanError("t\x1b[31m.toml: \u202eno")

    monkeypatch.setattr(study, "plan", refuse)
    row = evaluate_cell(task, (0.6, 0.0, 0.0, 0.0))
    assert "\x1b" not in row["error"] and "\u202e" not in row["error"] and "\\x1b[31m" in row["error"]
    fig = plot_columns(traj.columns(), title="t\x1b[31m.toml")
    assert "\x1b" not in fig._suptitle.get_text() and "\\x1b" in fig._suptitle.get_text()


def test_a_signal_while_the_writers_module_is_half_imported_is_an_interrupt(monkeypatch):
    """The command line's handler asks the writers' module whether a pair's renames hold the
    signal; while that module is still importing it has no such function yet: the signal is an
    interrupt (exit 130), not an AttributeError (exit 1)."""
    import types

    from irb6_plan import cli

    monkeypatch.setitem(sys.modules, "irb6_plan.trajectory_io", types.ModuleType("irb6_plan.trajectory_io"))
    monkeypatch.setattr(cli, "_stopping", [])
    with pytest.raises(KeyboardInterrupt):
        cli._on_signal(signal.SIGINT, None)
