"""Starting a task anywhere: ``irb6-plan examples`` lists and copies the shipped tasks, ``init``
writes a template that plans as written, and every alarm ``plan`` prints for the paper's example
names a next step that runs as printed. Through the command line in process (fast)."""

import shlex

import pytest
from helpers import PAPER_PATH, cli, one_line_error

EXAMPLE_NAMES = ["correction_free", "cylindrical_arc_free", "mixed_rough", "paper_example", "spherical_accurate",
                 "workcell_table"]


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
    # the worst peak is at the Θ'5 window jump: no later time removes it, the window policy does
    jump = "Θ'5 window jump between fulcrums 187 and 712"  # as the summary's event line names it
    assert any(line.startswith(jump) for line in lines)
    assert motors + 3 in nxt and f"{jump}: generation.window = 'stay'" in lines[motors + 3]
    assert "later times T" not in after
    # the step runs as printed
    words = shlex.split(after.split("`")[1])
    assert words[0] == "irb6-plan"
    rc, _, err = cli(capsys, *words[1:], "-q")
    assert rc == 0 and (tmp_path / "setpoints.csv").is_file(), err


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
    assert "--strict -o " in out and "mine.csv` also counts the ramps from and to rest" in out  # runnable as printed
    rc, _, err = cli(capsys, "init", task)
    one_line_error(rc, err, "exists; nothing was written")
    rc, _, err = cli(capsys, "init", tmp_path / "mine.txt")
    one_line_error(rc, err, "unknown format '.txt'")
    assert cli(capsys, "init", task, "--force")[0] == 0
