"""Guarantees a user can rely on whatever the input, each tested the way a user meets it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path

PAPER = Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml"))


def test_text_from_a_file_cannot_inject_script_into_the_html(tmp_path):
    """A task whose path holds HTML: the offline scene embeds it escaped, never as markup."""
    evil = tmp_path / "x</script><svg onload=alert(1)>"
    evil.mkdir(parents=True)  # "x<" and, inside it, "script><svg onload=alert(1)>"
    shutil.copy(PAPER, evil / "t.toml")
    out = tmp_path / "v.html"
    r = subprocess.run([sys.executable, "-m", "irb6_plan", "view", str(evil / "t.toml"), "--html", str(out),
                        "--no-animation"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    page = out.read_text()
    assert "<svg onload" not in page and "</script><svg" not in page
    assert page.count("</script>") == page.count("<script>")  # every element closes where it was meant to


def test_script_json_round_trips_and_has_no_markup():
    import json

    from irb6_plan.viewer import script_json

    for text in ("x</script><svg onload=alert(1)>", "<!-- a & b -->", "line\u2028sep\u2029", "plain"):
        lit = script_json({"t": text})
        assert json.loads(lit) == {"t": text}
        assert not set("<>&\u2028\u2029") & set(lit)
