"""The README: two fresh-machine commands first, and its Python example runs."""

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()


def steps_of(block: str) -> list[str]:
    return [s.strip() for s in block.split("&&")]


def test_readme_opens_with_the_two_commands():
    blocks = re.findall(r"```sh\n(.*?)\n```", README, re.S)
    assert len(blocks) >= 2
    install_run, install_test = blocks[0], blocks[1]
    assert "\n" not in install_run and "\n" not in install_test
    assert "pip install ." in install_run and "irb6-plan plan examples/paper_example.toml" in install_run
    assert 'pip install ".[test]"' in install_test and "pytest" in install_test
    # The first command leaves `irb6-plan` on the PATH of the shell it ran in, so that the
    # guide's bare `irb6-plan` works next: the venv is activated before the command is used.
    for block in (install_run, install_test):
        steps = steps_of(block)
        assert steps[:2] == ["python3 -m venv .venv", ". .venv/bin/activate"], block
        assert not any(s.startswith(".venv/bin/") for s in steps), block
    assert steps_of(install_run)[-1].startswith("irb6-plan plan ")
    # Nothing but the title and one sentence before them.
    head = README[: README.index("```sh")]
    assert head.count("\n\n") <= 3


def test_readme_python_example_runs(monkeypatch, tmp_path):
    code = re.search(r"```python\n(.*?)\n```", README, re.S).group(1)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["ik"].valid and namespace["ok"].all()
    assert len(namespace["traj"]) == 898 and (tmp_path / "paper_example.npz").is_file()


def test_every_readme_command_line_is_a_command_with_those_options():
    """Each line of the command list names a subcommand whose parser knows every option on it."""
    from irb6_plan.cli import build_parser

    block = re.search(r"## The command line\n\n```text\n(.*?)\n```", README, re.S).group(1)
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for line in block.splitlines():
        words = line.split("#")[0].split()
        assert words[0] == "irb6-plan", line
        cmd = sub.choices[words[1]]
        known = {o for a in cmd._actions for o in a.option_strings}
        for w in words[2:]:
            opt = w.strip("[]").split("=")[0]
            if opt.startswith("-"):
                assert opt in known, (line, opt)
