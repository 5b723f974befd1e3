"""docs/guide.md runs: its task file, every command and its Python block, in a fresh folder."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

GUIDE = (Path(__file__).parent.parent / "docs" / "guide.md").read_text()


def test_the_guide_runs_as_written(tmp_path, monkeypatch):
    """Slow (about 30 s on a quiet 2-core machine): fourteen commands in fresh processes, each
    importing numpy (and most Pinocchio), as a user types them."""
    toml = re.search(r"```toml\n(.*?)\n```", GUIDE, re.S).group(1)
    (tmp_path / "first.toml").write_text(toml + "\n")
    commands = [line for block in re.findall(r"```sh\n(.*?)\n```", GUIDE, re.S) for line in block.splitlines()]
    assert len(commands) == 14
    said = {}
    for line in commands:
        words = shlex.split(line)
        assert words[0] == "irb6-plan"
        r = subprocess.run([sys.executable, "-m", "irb6_plan.cli", *words[1:]], capture_output=True, text=True,
                           cwd=tmp_path)
        assert r.returncode == 0, (line, r.stderr)
        said[line] = r.stdout
    for name in ("first.csv", "first.csv.meta.json", "first.html", "first.png", "first_setpoints.csv",
                 "first_speeds.png", "first_irp6p.csv", "first_irp6p.png", "paper_example.toml", "mine.toml",
                 "mine.csv"):
        assert (tmp_path / name).is_file(), name
    # section 8: fk of the paper's P (its link coordinates, rounded in the paper to 0.01°) is
    # P = (-0.6, 0.6, 1) m within a millimetre, and ik finds it again
    fk = next(out for line, out in said.items() if line.startswith("irb6-plan fk"))
    x, y, z = map(float, re.search(r"pose: x y z = (\S+) (\S+) (\S+) m", fk).groups())
    assert max(abs(x + 0.6), abs(y - 0.6), abs(z - 1.0)) < 1e-3, fk
    ik = next(out for line, out in said.items() if line.startswith("irb6-plan ik -0.6"))
    assert "valid branches: 1" in ik, ik
    assert json.loads(said[commands[-1]])["robot"] == "irp6p"
    code = re.search(r"```python\n(.*?)\n```", GUIDE, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "docs/guide.md", "exec"), ns)
    assert len(ns["same"]) == len(ns["traj"]) and ns["traj"].summary.corrections_count == 0
    # section 6: the IRp-6's CSV carries the controller's columns
    assert "motor1_rad" in (tmp_path / "first_irp6p.csv").read_text().splitlines()[0]
