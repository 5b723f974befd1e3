"""The workbench, ``irb6-plan ik`` and ``fk``: the pose of link coordinates, every IK branch of a
pose and why the others are not valid, ``--tool`` in its one form, and one-line refusals of bad
numbers. Through the command line in process (fast), against docs/model.md and Pinocchio."""

import json
import math

import numpy as np
import pytest
from helpers import assert_agree, cli, one_line_error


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


def test_fk_and_ik_take_their_coordinates_as_one_comma_separated_word(capsys):
    """``fk -10,-90,0,0,0`` as ``--pose`` takes it (a first word starting with '-' too), and
    ``ik X,Y,Z,PHI,THETA,PSI``: the same answer as the separate words; a comma word that gives
    too few or too many is refused by the command, saying how many it gave."""
    assert fk_json(capsys, "-10,-90,0,0,0") == fk_json(capsys, -10, -90, 0, 0, 0)
    assert fk_json(capsys, "30,", "-70,", "15,", "-40,", "100", "--tool", "0.05,0.16") == \
        fk_json(capsys, 30, -70, 15, -40, 100, "--tool", "0.05,0.16")
    assert ik_json(capsys, "0.5,0,1,auto,90,0") == ik_json(capsys, 0.5, 0, 1, "auto", 90, 0)
    assert ik_json(capsys, "0.5, 0, 1, auto, 90, 0") == ik_json(capsys, 0.5, 0, 1, "auto", 90, 0)
    for first, same in (("-1e-3", "-0.001"), ("-10.", "-10")):  # argparse alone takes the first for an option
        assert fk_json(capsys, f"{first},-90,0,0,0") == fk_json(capsys, same, -90, 0, 0, 0)
        assert fk_json(capsys, first, -90, 0, 0, 0) == fk_json(capsys, same, -90, 0, 0, 0)
    for word, count in (("1,2,3", 3), ("0,-90,0,0,0,", 6), (",0,-90,0,0,0", 6)):
        rc, _, err = cli(capsys, "fk", word)
        assert rc == 2 and f"fk: {word!r}: {count} coordinates; give the 5 TH1 TH2 TH3 TH4 TH5" in err, err
    rc, _, err = cli(capsys, "fk", "0,-90,0,0,0,", "--robot", "irp6p")  # an option's value is no coordinate
    assert rc == 2 and "'0,-90,0,0,0,': 6 coordinates" in err, err
    rc, _, err = cli(capsys, "fk", "10,,20,30,40")  # an empty field: refused by its name, as --pose does
    assert rc == 2 and "TH2 '': not a number [deg]" in err
    rc, _, err = cli(capsys, "ik", "0.5,0,1,auto,90,0", "--tol", "1,2")
    assert rc == 2 and "--tol '1,2'" in err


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
    (["ik", "-0.6", "0.6", "1", "autox", "359", "0"], ["PHI 'autox': not a number [deg]; or give PHI as auto"]),
    (["fk", "0", "-90", "0", "0", "1000"], ["TH5 '1000'", "±360 deg", "degrees"]),
    (["fk", "0", "-90", "0", "0", "0", "--tool", "0.16"], ["--tool '0.16'", "L6,LAMBDA6"]),
    (["fk", "0", "-90", "0", "0", "0", "--tool", "0,-0.16"], ["--tool '0,-0.16'", "lambda6"]),
    (["ik", "-0.6", "0.6", "1", "135", "359", "0", "--tol", "0"], ["--tol '0'", "> 0"]),
])
def test_bad_numbers_are_one_line_errors(capsys, argv, fragments):
    rc, out, err = cli(capsys, *argv)
    one_line_error(rc, err, *fragments)
    assert out == ""


@pytest.mark.parametrize("words", [["0.05,0.16"], ["0.05", "0.16"], ["0.05, 0.16"]])
def test_the_tool_is_one_word_or_two(capsys, words):
    """``--tool L6,LAMBDA6`` and ``--tool L6 LAMBDA6`` are the same tool, a negative l6 included
    (l6 = -0.05 m is a tool bent back, within the task file's bound)."""
    r = fk_json(capsys, 30, -70, 15, -40, 100, "--tool", *words)
    assert r["tool_m"] == {"l6": 0.05, "lambda6": 0.16}
    negative = [w.replace("0.05", "-0.05", 1) for w in words]
    r = fk_json(capsys, 30, -70, 15, -40, 100, "--tool", *negative)
    assert r["tool_m"] == {"l6": -0.05, "lambda6": 0.16}
    assert ik_json(capsys, -0.6, 0.6, 1, "auto", 359, 0, "--tool", *negative)["tool_m"]["l6"] == -0.05


@pytest.mark.parametrize("words, fragment", [
    (["0", "-0.1"], "lambda6 must be >= 0"),
    (["0,nan"], "lambda6 must be finite"),
    (["1e300", "0.1"], "l6 must be within ±100"),
    (["0", "160"], "lambda6 = 160 is longer than the whole arm (1.92 m): the tool is in metres "
                   "(if you meant 160 mm, write 0.16)"),  # a task file's words for the same slip
    (["0,abc"], "lambda6 'abc' is not a number [m]"),
    (["0,1,2"], "give L6,LAMBDA6 [m], two numbers"),
])
def test_every_command_refuses_a_bad_tool_with_the_same_line(tmp_path, capsys, words, fragment):
    """``view``, ``ik`` and ``fk`` parse ``--tool`` alike: the same one line, naming the option,
    the tool as one word and the task file's bound it breaks."""
    lines = set()
    for argv in (["fk", 0, -90, 0, 0, 0], ["ik", -0.6, 0.6, 1, "auto", 359, 0],
                 ["view", "--pose", "0,-90,0,0,0", "--html", tmp_path / "pose.html"]):
        rc, out, err = cli(capsys, *argv, "--tool", *words)
        one_line_error(rc, err, f"--tool '{','.join(words)}': ", fragment)
        lines.add(err)
    assert len(lines) == 1 and not (tmp_path / "pose.html").exists()


def test_ik_says_a_point_beyond_the_arm_is_out_of_reach(capsys):
    """x = 3 m is beyond the whole arm (1.92 m, docs/model.md): every branch says so, not only
    which joint limit the closed form's nearest answer breaks."""
    r = ik_json(capsys, 3, 0, 1, "auto", 90, 0)
    assert not r["valid"] and r["valid_branches"] == []
    assert all(any("beyond the arm's reach" in w for w in b["reasons"]) for b in r["branches"])


@pytest.mark.parametrize("words", [["-10", "-90", "0", "0", "0"], ["-10,", "-90,", "0,", "0,", "0"]])
def test_the_pose_is_one_word_or_five(tmp_path, capsys, words):
    """``view --pose`` takes the five angles as ``--tool`` takes its two: one word with commas,
    or a word each; and it bounds them as ``fk`` does (±360°, with fk's words)."""
    rc, _, err = cli(capsys, "view", "--pose", *words, "--html", tmp_path / "pose.html")
    assert rc == 0, err
    assert (tmp_path / "pose.html").stat().st_size > 0
    rc, out, err = cli(capsys, "view", "--pose", "10,-90,0,0,500", "--html", tmp_path / "far.html")
    one_line_error(rc, err, "--pose TH5 '500': must be within ±360 deg (the command line takes degrees)")
    assert not (tmp_path / "far.html").exists()


def test_a_usage_error_names_the_program_once_and_the_command(capsys):
    """argparse's refusals are one line with the program named once, and the command whose
    words they are with its own help: ``irb6-plan: error: irb6-plan fk: unrecognized arguments:
    0.2 (see irb6-plan fk --help)``; a word that is no command, with the program's help."""
    rc, _, err = cli(capsys, "fk", "0", "-90", "0", "0", "0", "--tool", "0.05", "0.16", "0.2")
    one_line_error(rc, err, "irb6-plan: error: irb6-plan fk: unrecognized arguments: 0.2 (see irb6-plan fk --help)")
    rc, _, err = cli(capsys, "ik", "1", "2")
    one_line_error(rc, err, "irb6-plan ik: the following arguments are required")
    rc, _, err = cli(capsys, "frobnicate")
    one_line_error(rc, err, "irb6-plan: error: argument command: invalid choice: 'frobnicate'")
    assert err.count("irb6-plan") == 2  # the prefix and the help to read
