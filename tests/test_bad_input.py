"""The corpus of bad task files (tests/data/bad): each exits 2 with one clear line, no output.

Each file's first line says what its message must contain (``# expect: ...``).
"""

from pathlib import Path

import pytest

from irb6_plan.cli import main

BAD = sorted((Path(__file__).parent / "data" / "bad").glob("*.toml"))


def expectation(path: Path) -> str:
    first = path.read_bytes().split(b"\n", 1)[0].decode("utf-8", "replace")
    assert first.startswith("# expect: "), path
    return first[len("# expect: "):]


def test_corpus_is_large():
    assert len(BAD) >= 40


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_task_exits_2_with_one_message(path, tmp_path, capsys):
    out = tmp_path / "out.csv"
    rc = main(["plan", str(path), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("irb6-plan: error: ")
    assert str(path) in lines[0]  # names the file
    assert expectation(path) in lines[0], lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary file left either
