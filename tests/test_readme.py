"""The README: two fresh-machine commands first, and its Python example runs."""

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()


def test_readme_opens_with_the_two_commands():
    blocks = re.findall(r"```sh\n(.*?)\n```", README, re.S)
    assert len(blocks) >= 2
    install_run, install_test = blocks[0], blocks[1]
    assert "\n" not in install_run and "\n" not in install_test
    assert "pip install ." in install_run and "irb6-plan plan examples/paper_example.toml" in install_run
    assert 'pip install ".[test]"' in install_test and "pytest" in install_test
    # Nothing but the title and one sentence before them.
    head = README[: README.index("```sh")]
    assert head.count("\n\n") <= 3


def test_readme_python_example_runs(monkeypatch):
    code = re.search(r"```python\n(.*?)\n```", README, re.S).group(1)
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["ik"].valid and namespace["ok"].all()
