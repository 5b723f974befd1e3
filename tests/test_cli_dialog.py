"""The dialog (``irb6-plan dialog``, :mod:`irb6_plan.dialog`): every answer is checked as it is
typed, as the task file would be, and kept; Enter takes each default (the paper's example); the
written task plans, and input ending early keeps the file and says how to plan it. Through the
command line in process (fast), against values typed from the paper."""

import tomllib

from helpers import PAPER_PATH, cli, one_line_error

from irb6_plan.dialog import run_dialog
from irb6_plan.task_io import load_task

# A pose whose Φ misses the constraint by 3e-4 m: more than DP/2 = 2.5e-4 m (DP = 5e-4 m), less
# than the 1e-3 m the dialog once checked with, which took it and failed only after every answer.
NEAR_PHI = ["0.9 -0.05 1.1", "0", "yes", "no", "-3.16 90 30"]


def test_an_mfp_beyond_dp_over_2_is_asked_again_at_once_and_auto_is_taken():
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
    tpath = tmp_path / "d.toml"
    rc, out, err = cli(capsys, "dialog", "-o", tmp_path / "d.csv", "--task-out", tpath,
                       stdin="\n" * 18 + "0.00001\n0\n", monkeypatch=monkeypatch)  # 0: jump, at the window
    one_line_error(rc, err, f"{tpath}: formula (2) asks for", "generation.max_fulcrums")
    assert load_task(tpath).generation.dfw_deg == 1e-5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]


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
