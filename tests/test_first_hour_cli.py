"""A user's first hour at the command line: the dialog keeps every answer, the summary's alarms
name their next step, the shipped examples and a template start a task anywhere, and `ik` and
`fk` are the workbench's first two commands. Each through the command line (cli.main, in
process: fast), against values typed from the paper, docs/model.md or Pinocchio."""

import json
import math
import shlex
import tomllib

import numpy as np
import pytest
from helpers import PAPER_PATH, assert_agree

from irb6_plan.cli import main

EXAMPLE_NAMES = ["correction_free", "cylindrical_arc_free", "mixed_rough", "paper_example", "spherical_accurate",
                 "workcell_table"]


def cli(capsys, *argv, stdin=None, monkeypatch=None):
    if stdin is not None:
        import io

        monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(rc, err, *fragments):
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in err, (f, err)


# ----------------------------------------------------------------------------- the dialog

# A pose whose Φ misses the constraint by 3e-4 m: more than DP/2 = 2.5e-4 m (DP = 5e-4 m), less
# than the 1e-3 m the dialog once checked with, which took it and failed only after every answer.
NEAR_PHI = ["0.9 -0.05 1.1", "0", "yes", "no", "-3.16 90 30"]


def test_an_mfp_beyond_dp_over_2_is_asked_again_at_once_and_auto_is_taken():
    from irb6_plan.dialog import run_dialog

    answers = iter(["0", "0.16", "0.0005", "2", *NEAR_PHI,
                    "0.9 -0.05 1.1", "0", "yes", "no", "auto 90 30", "line", "0.05",
                    "0.9 0.05 1.1", "1", "yes", "no", "AUTO 90 30", "30", "free"])
    said: list[str] = []
    task, text = run_dialog(input_fn=lambda p: (said.append(p), next(answers))[1],
                            print_fn=lambda *a: said.append(" ".join(map(str, a))))
    refused = [s for s in said if "not accepted" in s]
    assert len(refused) == 1 and "tolerance 2.500e-04 m" in refused[0] and "give Phi as auto" in refused[0]
    assert refused[0].endswith("MFP 1 again")
    assert all(f.orientation.phi_auto for f in task.fulcrums)
    assert tomllib.loads(text)["fulcrum"][0]["orientation"]["euler"] == ["auto", 90.0, 30.0]


def test_enter_takes_every_default_the_paper_example():
    """Each question shows its [default]; Enter to all of them is the paper's example."""
    from irb6_plan.dialog import run_dialog

    prompts: list[str] = []
    task, text = run_dialog(input_fn=lambda p: (prompts.append(p), "")[1], print_fn=lambda *a: None)
    assert "lambda6, tool length along the roll axis [m] [0.16]: " in prompts
    assert any(p.startswith("  Euler angles Phi Theta Psi [deg]") and p.endswith("[135 359 0]: ") for p in prompts)
    assert not any("coordinate system" in p for p in prompts)  # plain words, not the paper's
    paper = tomllib.loads(PAPER_PATH.read_text())
    mine = tomllib.loads(text)
    assert mine["tool"] == paper["tool"] and mine["fulcrum"] == paper["fulcrum"] and mine["segment"] == paper["segment"]
    assert mine["generation"] == paper["generation"]


def test_a_df_too_small_for_an_mfp_is_asked_again():
    """DF is checked against every MFP's turn of Φ as it is typed, not by the planner afterwards."""
    from irb6_plan.dialog import run_dialog

    answers = iter(["0", "0.16", "0.01", "2", "0.9 -0.05 1.1", "0", "yes", "no", "-3.18 90 30", "line", "0.05",
                    "0.9 0.05 1.1", "1", "yes", "no", "auto 90 30", "0.0001", "30", "free"])
    said: list[str] = []
    task, _ = run_dialog(input_fn=lambda p: next(answers), print_fn=lambda *a: said.append(" ".join(map(str, a))))
    assert any("not accepted: MFP 1: satisfying the constraint equation" in s and "more than DF = 0.0001 deg" in s
               for s in said)
    assert task.generation.df_deg == 30.0


def test_a_dp_typed_in_millimetres_is_asked_again_as_the_task_file_would_refuse_it():
    """DP = 0.2 (meant as 0.2 mm) is a 20 cm tube, wider than a twentieth of the reach (6.1 cm):
    the dialog says so at once and takes the next answer, as loading the task file would refuse it."""
    from irb6_plan.dialog import run_dialog

    answers = iter(["", "", "0.2", "0.0002"])
    said: list[str] = []
    task, _ = run_dialog(input_fn=lambda p: next(answers, ""), print_fn=lambda *a: said.append(" ".join(map(str, a))))
    assert any("generation.DP = 0.2 is a tube wider" in s and "write 0.0002" in s for s in said)
    assert task.generation.dp_m == 0.0002


def test_the_dialog_writes_the_task_file_then_plans_and_prints_the_motor_line(tmp_path, capsys, monkeypatch):
    answers = "\n".join(["", "", "0.0005", "", *NEAR_PHI,  # refused, asked again
                         "0.9 -0.05 1.1", "0", "yes", "no", "auto 90 30", "line", "0.05",
                         "0.9 0.05 1.1", "2", "yes", "no", "auto 90 30", "30", "free"]) + "\n"
    rc, out, err = cli(capsys, "dialog", "-o", tmp_path / "d.csv", "--task-out", tmp_path / "d.toml",
                       stdin=answers, monkeypatch=monkeypatch)
    assert rc == 0, err
    assert out.index(f"wrote task file {tmp_path / 'd.toml'}") < out.index("fulcrums: ")  # the file first
    assert "motors at the task's times: " in out  # plan's own feasibility line
    assert (tmp_path / "d.csv").is_file()
    rc, again, _ = cli(capsys, "plan", tmp_path / "d.toml", "-o", tmp_path / "e.csv", "-q")
    assert rc == 0 and (tmp_path / "d.csv").read_bytes() == (tmp_path / "e.csv").read_bytes()


def test_a_task_the_planner_refuses_is_kept_and_its_error_names_the_written_file(tmp_path, capsys, monkeypatch):
    """Enter to every question but DFW = 1e-5 deg (formula (2) then asks for 1.6e8 AIFPs): the
    planner refuses, and the error names the task file, which holds every answer."""
    from irb6_plan.task_io import load_task

    tpath = tmp_path / "d.toml"
    rc, out, err = cli(capsys, "dialog", "-o", tmp_path / "d.csv", "--task-out", tpath,
                       stdin="\n" * 18 + "0.00001\n0\n", monkeypatch=monkeypatch)  # 0: jump, at the window
    one_line_error(rc, err, f"{tpath}: formula (2) asks for", "generation.max_fulcrums")
    assert load_task(tpath).generation.dfw_deg == 1e-5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]


# ----------------------------------------------------------------------------- the alarms


def test_every_alarm_of_the_paper_example_names_its_next_step(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the next steps' outputs are relative names
    rc, out, err = cli(capsys, "plan", PAPER_PATH, "-o", tmp_path / "p.csv")
    assert rc == 0, err
    lines = out.splitlines()
    nxt = [i for i, line in enumerate(lines) if line.startswith("  next: ")]
    motors = next(i for i, line in enumerate(lines) if "motors at the task's times: NOT feasible" in line)
    orient = next(i for i, line in enumerate(lines) if line.startswith("largest AIFP orientation error: 179.7 deg"))
    assert orient + 1 in nxt and 'generation.window = "stay"' in lines[orient + 1]
    after = lines[motors + 2]  # the verdict, the ratios, then the next step
    assert motors + 2 in nxt and f"`irb6-plan servo {PAPER_PATH} --timing fastest -o setpoints.csv`" in after
    # the step runs as printed
    words = shlex.split(after.split("`")[1])
    assert words[0] == "irb6-plan"
    rc, _, err = cli(capsys, *words[1:], "-q")
    assert rc == 0 and (tmp_path / "setpoints.csv").is_file(), err


# ----------------------------------------------------------------------------- examples and init


def test_examples_lists_each_shipped_task_with_its_comment(capsys):
    rc, out, err = cli(capsys, "examples")
    assert rc == 0, err
    listed = [line.split()[0] for line in out.splitlines()[:-1]]
    assert listed == EXAMPLE_NAMES
    assert "The paper's example (Section 3): a straight line from P to K, rough generation" in out


def test_examples_copies_one_or_all_and_never_overwrites(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "examples", "paper_example")
    assert rc == 0, err
    assert (tmp_path / "paper_example.toml").read_bytes() == PAPER_PATH.read_bytes()
    (tmp_path / "paper_example.toml").write_text("mine")
    rc, out, err = cli(capsys, "examples", "paper_example")
    one_line_error(rc, err, "paper_example.toml exists; nothing was written", "--force")
    assert (tmp_path / "paper_example.toml").read_text() == "mine"
    (tmp_path / "all").mkdir()
    rc, out, err = cli(capsys, "examples", "-o", tmp_path / "all")
    assert rc == 0, err
    assert sorted(p.stem for p in (tmp_path / "all").iterdir()) == EXAMPLE_NAMES
    rc, out, err = cli(capsys, "examples", "all", "--force")
    assert rc == 0 and (tmp_path / "paper_example.toml").read_bytes() == PAPER_PATH.read_bytes()


@pytest.mark.parametrize("argv, fragments", [
    (["examples", "nosuch"], ["no example 'nosuch'", "paper_example"]),
    (["examples", "paper_example", "-o", "missing_dir"], ["missing_dir", "no such folder"]),
])
def test_examples_refusals_are_one_line(tmp_path, capsys, monkeypatch, argv, fragments):
    monkeypatch.chdir(tmp_path)
    rc, _, err = cli(capsys, *argv)
    one_line_error(rc, err, *fragments)
    assert list(tmp_path.iterdir()) == []


def test_init_writes_a_commented_template_that_plans_as_written(tmp_path, capsys):
    task = tmp_path / "mine.toml"
    rc, out, err = cli(capsys, "init", task)
    assert rc == 0, err
    text = task.read_text()
    assert sum(line.lstrip().startswith("#") for line in text.splitlines()) >= 5
    rc, out, err = cli(capsys, "plan", task, "-o", tmp_path / "mine.csv")
    assert rc == 0, err
    assert "motors at the task's times: feasible" in out
    rc, _, err = cli(capsys, "init", task)
    one_line_error(rc, err, "exists; nothing was written")
    rc, _, err = cli(capsys, "init", tmp_path / "mine.txt")
    one_line_error(rc, err, "unknown format '.txt'")
    assert cli(capsys, "init", task, "--force")[0] == 0


# ----------------------------------------------------------------------------- ik and fk


def fk_json(capsys, *argv):
    rc, out, err = cli(capsys, "fk", *argv, "--json")
    assert rc == 0, err
    return json.loads(out)


def ik_json(capsys, *argv):
    rc, out, err = cli(capsys, "ik", *argv, "--json")
    assert rc == 0, err
    return json.loads(out)


def test_fk_at_home_is_the_models_flange_and_says_the_tool(capsys):
    """docs/model.md: the flange at home Θ' = (0, −90, 0, 0, 0)° is at (0.765, 0, 1.155) m."""
    rc, out, err = cli(capsys, "fk", 0, -90, 0, 0, 0)
    assert rc == 0, err
    assert "tool: l6 = 0 m, lambda6 = 0 m (the flange" in out
    assert "pose: x y z = 0.765000000 0.000000000 1.155000000 m" in out
    assert "inside the working space: yes" in out


def test_fk_euler_angles_are_the_link_angles_for_l6_zero_and_agree_with_pinocchio(capsys):
    """docs/model.md: with l6 = 0, Φ = Θ'1, Θ = 90° + Θ'4, Ψ = Θ'5; the position is Pinocchio's."""
    from irb6_plan.kinematics import Tool
    from irb6_plan.pinocchio_model import IRb6Pinocchio

    r = fk_json(capsys, 40, -80, 5, -30, 60, "--tool", "0,0.16")
    assert_agree(np.array(r["euler_deg"]), np.array([40.0, 60.0, 60.0]), "Euler angles [deg]", atol=1e-9)
    T = IRb6Pinocchio(Tool(0.0, 0.16)).forward_kinematics(np.deg2rad([40, -80, 5, -30, 60]))
    assert_agree(np.array(r["position_m"]), T[:3, 3], "tool point [m]", atol=1e-12)


def test_ik_of_the_papers_p_lists_eight_branches_and_why(capsys):
    """P = (−0.6, 0.6, 1) m, (135, 359, 0)°: Θ'1 = 135° and Θ'4 = −91° (Θ = 90° + Θ'4) in the
    planner's branch, and every other branch names what it breaks."""
    r = ik_json(capsys, -0.6, 0.6, 1, 135, 359, 0, "--tool", "0,0.16")
    assert r["valid"] and len(r["branches"]) == 8
    first = r["branches"][r["valid_branches"][0] - 1]
    assert_agree(np.array(first["link_deg"])[[0, 3]], np.array([135.0, -91.0]), "Θ'1, Θ'4 [deg]", atol=1e-9)
    for b in r["branches"]:
        assert b["valid"] == (not b["reasons"])
    assert all(b["reasons"] for b in r["branches"] if b["branch"] not in r["valid_branches"])


def test_ik_round_trips_fk_as_printed(capsys):
    """The pose `fk` prints, typed into `ik`, gives the link coordinates back (to the 6 decimals printed)."""
    rc, out, _ = cli(capsys, "fk", 30, -70, 15, -40, 100, "--tool", "0.05,0.16")
    words = next(line for line in out.splitlines() if line.startswith("pose:")).replace(";", "").split()
    x, y, z, phi, theta, psi = words[5:8] + words[13:16]
    r = ik_json(capsys, x, y, z, phi, theta, psi, "--tool", "0.05,0.16")
    assert r["valid"]
    assert_agree(np.array(r["branches"][r["valid_branches"][0] - 1]["link_deg"]),
                 np.array([30.0, -70.0, 15.0, -40.0, 100.0]), "Θ' [deg]", atol=1e-5)


def test_ik_on_the_irp6p_gives_motors_and_names_the_joint_limit(capsys):
    """P needs Θ'4 = −91°, below the IRp-6's −90° (MRROC++): refused, with the limit named."""
    r = ik_json(capsys, -0.6, 0.6, 1, 135, 359, 0, "--tool", "0,0.16", "--robot", "irp6p")
    assert not r["valid"]
    assert any("Θ'4 = -91.0000 deg outside [-90," in why for b in r["branches"] for why in b["reasons"])
    assert all(len(b["motor_rad"]) == 5 for b in r["branches"] if b["actuator_deg"] is not None)


def test_ik_names_the_constraint_and_auto_satisfies_it(capsys):
    """K's Φ = 137.29° is the azimuth rounded, 1.6e-7 m off the constraint (tests/test_kinematics.py):
    within the default --tol, refused at --tol 1e-9 in every branch, and `auto` meets it."""
    assert ik_json(capsys, -0.65, 0.6, 1, 137.29, 1, 180, "--tool", "0,0.16")["valid"]
    tight = ik_json(capsys, -0.65, 0.6, 1, 137.29, 1, 180, "--tool", "0,0.16", "--tol", "1e-9")
    assert not tight["valid"]
    assert all(any("constraint's residual" in w for w in b["reasons"]) for b in tight["branches"])
    auto = ik_json(capsys, -0.65, 0.6, 1, "auto", 1, 180, "--tool", "0,0.16", "--tol", "1e-9")
    assert auto["valid"] and auto["phi_auto"]
    assert auto["euler_deg"][0] == pytest.approx(math.degrees(math.atan2(0.6, -0.65)), abs=1e-9)


def test_ik_text_shows_each_branch(capsys):
    rc, out, err = cli(capsys, "ik", -0.6, 0.6, 1, 135, 359, 0, "--tool", "0,0.16")
    assert rc == 0, err
    assert out.count("\nbranch ") == 8 and "link coordinates Θ' [deg]:" in out
    assert "actuator coordinates Θa [deg]:" in out


@pytest.mark.parametrize("argv, fragments", [
    (["ik", "abc", "0.6", "1", "135", "359", "0"], ["X 'abc': not a number [m]"]),
    (["ik", "-0.6", "0.6", "1", "135", "nan", "0"], ["THETA 'nan': must be a finite number [deg]"]),
    (["ik", "600", "0.6", "1", "135", "359", "0"], ["X '600'", "±100 m", "metres"]),
    (["fk", "0", "-90", "0", "0", "1000"], ["TH5 '1000'", "±360 deg", "degrees"]),
    (["fk", "0", "-90", "0", "0", "0", "--tool", "0.16"], ["--tool '0.16'", "L6,LAMBDA6"]),
    (["fk", "0", "-90", "0", "0", "0", "--tool", "0,-0.16"], ["--tool '0,-0.16'", "lambda6"]),
    (["ik", "-0.6", "0.6", "1", "135", "359", "0", "--tol", "0"], ["--tol '0'", "> 0"]),
])
def test_bad_numbers_are_one_line_errors(capsys, argv, fragments):
    rc, out, err = cli(capsys, *argv)
    one_line_error(rc, err, *fragments)
    assert out == ""


def test_ik_says_a_point_beyond_the_arm_is_out_of_reach(capsys):
    """x = 3 m is beyond the whole arm (1.92 m, docs/model.md): every branch says so, not only
    which joint limit the closed form's nearest answer breaks."""
    r = ik_json(capsys, 3, 0, 1, "auto", 90, 0)
    assert not r["valid"] and r["valid_branches"] == []
    assert all(any("beyond the arm's reach" in w for w in b["reasons"]) for b in r["branches"])


def test_enter_at_the_window_question_takes_the_policy_and_input_ending_there_keeps_the_file(
        tmp_path, capsys, monkeypatch):
    """The Θ'5 window's question offers the task's policy as its [default] (the paper's example:
    window = "jump", answer 0); input ending at it says the task file is kept and how to plan it."""
    tpath = tmp_path / "d.toml"
    rc, out, err = cli(capsys, "dialog", "-o", tmp_path / "d.csv", "--task-out", tpath,
                       stdin="\n" * 19, monkeypatch=monkeypatch)
    assert "which alternative is to be accepted [0]: " in out
    one_line_error(rc, err, "input ended at a question of the planner", f"irb6-plan plan {tpath}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]
    rc, out, err = cli(capsys, "dialog", "-o", tmp_path / "d.csv", "--task-out", tpath,
                       stdin="\n" * 20, monkeypatch=monkeypatch)
    assert rc == 0, err
