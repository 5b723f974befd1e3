"""The command line as a user runs it: real subprocesses, files, exit codes, signals."""

import json
import os
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from helpers import default_signals, wait_for_handlers

from irb6_plan.trajectory import COLUMNS
from irb6_plan.trajectory_io import read_csv

PAPER = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))
HEADER = ("index,kind,segment,t_s,x_m,y_m,z_m,phi_deg,theta_deg,psi_deg,link1_deg,link2_deg,"
          "link3_deg,link4_deg,link5_deg,act1_deg,act2_deg,act3_deg,act4_deg,act5_deg")


def run(*args, input=None, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], input=input,
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)


def test_plan_paper_example_csv(tmp_path):
    out = tmp_path / "paper.csv"
    r = run("plan", str(PAPER), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "fulcrums: 898" in r.stdout
    assert "Pinocchio check" in r.stdout
    text = out.read_text()
    assert text.splitlines()[0].startswith(HEADER + ",")
    assert ",".join(COLUMNS) == HEADER
    cols = read_csv(out)
    assert len(cols["index"]) == 898 and cols["index"][0] == 1
    assert set(cols["kind"]) == {"MFP", "AFP", "AIFP"}
    assert cols["segment"].max() == 0


def test_json_and_npz_hold_the_same_data(tmp_path):
    rc = run("plan", str(PAPER), "-o", str(tmp_path / "a.csv"), "-q")
    rj = run("plan", str(PAPER), "-o", str(tmp_path / "a.json"), "-q")
    rn = run("plan", str(PAPER), "-o", str(tmp_path / "a.npz"), "-q")
    assert rc.returncode == rj.returncode == rn.returncode == 0
    assert rc.stdout == ""  # --quiet
    csv = read_csv(tmp_path / "a.csv")
    text = (tmp_path / "a.json").read_text()
    assert "NaN" not in text and "Infinity" not in text  # strict JSON
    js = json.loads(text)
    assert js["columns"][:20] == COLUMNS
    assert js["summary"]["counts"]["total"] == 898
    npz = np.load(tmp_path / "a.npz")
    for name in ("t_s", "x_m", "act5_deg"):
        assert np.array_equal(csv[name], np.array(js["data"][name]))
        assert np.array_equal(csv[name], npz[name])
    assert json.loads(str(npz["summary_json"]))["counts"]["AIFP"] == 772


def test_same_task_gives_byte_identical_csv(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("plan", str(PAPER), "-o", str(a), "-q").returncode == 0
    assert run("plan", str(PAPER), "-o", str(b), "-q").returncode == 0
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("args, fragment", [
    (["plan", "missing.toml", "-o", "x.csv"], "missing.toml: no such file"),
    (["plan", "PAPER", "-o", "x.txt"], "unknown format '.txt'"),
    (["plan", "PAPER", "-o", "nodir/x.csv"], "folder 'nodir' does not exist"),
    (["plan", ".", "-o", "x.csv"], "is a folder, not a regular file"),
])
def test_cli_errors(tmp_path, args, fragment):
    args = [str(PAPER) if a == "PAPER" else a for a in args]
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert fragment in r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_demo():
    r = run("demo")
    assert r.returncode == 0
    assert "[0.765 0.    1.155]" in r.stdout


DIALOG = "\n".join([
    "0", "0.16", "0.0002", "2",
    "-0.6 0.6 1", "0", "yes", "no", "135 359 0", "line", "0.004",
    "-0.65,0.6,1", "-1", "1", "yes", "no", "137.29 1 180",
    "60", "rough", "2",
    "0",  # at the Θ'5 window's edge: jump, as the paper's program does
]) + "\n"


def test_dialog_writes_the_task_and_plans_it(tmp_path):
    r = run("dialog", "-o", "d.csv", "--task-out", "d.toml", input=DIALOG, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "not accepted: '-1' must be >= 0" in r.stdout  # the time -1 was asked again
    assert "fulcrums: 898" in r.stdout
    assert "[1] stay: roll the other way round" in r.stdout  # the window's alternatives are offered
    assert "choices = [0]" in (tmp_path / "d.toml").read_text()  # the answer is recorded
    again = run("plan", "d.toml", "-o", "e.csv", "-q", cwd=tmp_path)
    assert again.returncode == 0
    assert (tmp_path / "d.csv").read_bytes() == (tmp_path / "e.csv").read_bytes()


def test_dialog_records_the_stay_answer_and_replays_it(tmp_path):
    """Answering 'stay' at the window's edge gives the other trajectory, and the task file it
    writes replays that answer (not the policy's default)."""
    r = run("dialog", "-o", "d.csv", "--task-out", "d.toml", input=DIALOG[:-2] + "1\n", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "choices = [1]" in (tmp_path / "d.toml").read_text()
    again = run("plan", "d.toml", "-o", "e.csv", "-q", cwd=tmp_path)
    assert again.returncode == 0
    assert (tmp_path / "d.csv").read_bytes() == (tmp_path / "e.csv").read_bytes()
    assert "fulcrums: 898" not in r.stdout


def test_dialog_asks_at_a_singular_state(tmp_path):
    answers = DIALOG.replace("135 359 0", "135 359 200").replace("137.29 1 180", "137.29 1 270")
    answers = answers + "0\n"  # the choice among the two admissible Θ'5
    r = run("dialog", "-o", "d.csv", "--task-out", "d.toml", input=answers, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "singular state at d.toml: fulcrum[1]: theta5_double" in r.stdout
    assert "which link coordinates are to be accepted" in r.stdout
    assert "(user)" in r.stdout


def test_dialog_eof_is_a_clear_error(tmp_path):
    r = run("dialog", "-o", "d.csv", input="0\n0.16\n", cwd=tmp_path)
    assert r.returncode == 2
    assert "input ended before the dialog was complete" in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_leaves_no_file(tmp_path, sig):
    big = tmp_path / "big.toml"
    big.write_text(PAPER.read_text().replace("DFW = 2.0", "DFW = 0.002\nmax_fulcrums = 5000000"))
    out = tmp_path / "big.csv"
    p = subprocess.Popen([sys.executable, "-m", "irb6_plan.cli", "plan", str(big), "-o", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)
    wait_for_handlers(p.pid)  # a signal before the interpreter runs the package's code: nothing can help
    time.sleep(2.0)  # into the planning
    assert p.poll() is None, "the run ended before the signal; make it bigger"
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130
    assert "interrupted; no output file was written" in err
    assert "Traceback" not in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["big.toml"]


def test_import_is_light():
    code = "import sys, irb6_plan; print('pinocchio' in sys.modules, 'matplotlib' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ)
    assert r.stdout.split() == ["False", "False"]


def test_dialog_checks_each_mfp_when_entered_and_computes_frame_orientations():
    """An MFP out of reach is refused right after its questions and asked again; "the axes of a
    frame at the point" takes the tool frame from the frame of Figure 1 and asks no angles; a
    word where a number belongs is told plainly."""
    from irb6_plan.dialog import run_dialog

    answers = iter([
        "0", "0.16", "0.001", "2",
        "3 0 1", "0", "no", "0",  # MFP 1 out of reach: refused at once
        "abc 0.6 1",  # not a number
        "-0.6 0.6 1", "0", "yes", "no", "135 359 0", "line", "0.004",
        "-0.65 0.6 1", "1", "yes", "yes", "spherical",  # the axes of a frame: no angles asked
        "60", "free",
    ])
    out: list[str] = []
    task, text = run_dialog(input_fn=lambda prompt: (out.append(prompt), next(answers))[1],
                            print_fn=lambda *a: out.append(" ".join(map(str, a))))
    said = "\n".join(out)
    assert "not accepted: MFP 1: out of reach" in said and "MFP 1 again" in said
    assert "'abc' is not a number" in said and "could not convert" not in said
    assert sum("Euler angles Phi Theta Psi" in line for line in out) == 1  # only the defined, given MFP
    f = task.fulcrums[1].orientation
    assert f.defined and f.frame == "spherical" and f.euler_deg == (0.0, 0.0, 0.0)


class _Terminal(__import__("io").StringIO):
    """A stderr that says it is a terminal, so that tqdm draws its bar there."""

    def isatty(self) -> bool:
        return True


def test_the_progress_bar_names_each_stage_of_the_plan(monkeypatch, tmp_path):
    """After the last segment the check and the file can take as long as the planning: the bar
    is there from the first stage, says which stage runs (every one of plan2.STAGES has its
    words) and that the file is being written; the file is the same as without it."""
    from irb6_plan.commands.common import STAGE_WORDS
    from irb6_plan.commands.plan import run_plan
    from irb6_plan.plan2.generate import STAGES
    from irb6_plan.task_io import example_path, load_task

    assert set(STAGES) <= set(STAGE_WORDS)
    task = load_task(example_path("paper_example"))
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert run_plan(task, tmp_path / "bar.csv", quiet=False) == 0
    shown = err.getvalue()
    for name in ("resolve_mfps", "main_fulcrums", "verify_table", "feasibility", "write"):
        assert STAGE_WORDS[name] in shown, (name, shown[-300:])
    assert shown.index(STAGE_WORDS["resolve_mfps"]) < shown.index("1/1")  # drawn before a segment is done
    assert run_plan(task, tmp_path / "quiet.csv", quiet=True) == 0
    assert (tmp_path / "bar.csv").read_bytes() == (tmp_path / "quiet.csv").read_bytes()
