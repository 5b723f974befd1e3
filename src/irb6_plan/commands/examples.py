"""``irb6-plan examples [NAME] [-o DIR] [--force]``: the task files the package ships
(:func:`irb6_plan.task_io.example_path`), each with the first sentence of its leading comment;
with a NAME (or ``all``), or with ``-o DIR``, copies them into DIR (default: the current
folder). An existing file is not overwritten without ``--force`` (exit 2, nothing written)."""

from __future__ import annotations

from pathlib import Path

from ..errors import PlanError, escape
from ..task_io import example_path
from ..trajectory_io import atomic_write_text, check_output

ALL = "all"
"""The NAME that copies every example."""
DESCRIPTION_CHARS = 100
"""A description longer than this [characters] is cut at its first colon."""


def names() -> list[str]:
    """The shipped examples' names, sorted."""
    return sorted(p.stem for p in example_path("").glob("*.toml"))


def description(path: Path) -> str:
    """The first sentence of a task file's leading comment (shortened at its first colon where
    it is long)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    first = text.split(". ")[0].rstrip(".")
    if len(first) > DESCRIPTION_CHARS and ":" in first:
        first = first.split(":")[0]
    return first


def copy_plan(which: str | None, folder: str, force: bool) -> list[tuple[Path, Path]]:
    """(example, target) pairs, every target checked by the output rules before any is written."""
    known = names()
    chosen = known if which in (None, ALL) else [which]
    if chosen[0] not in known:
        raise PlanError(f"examples: no example {escape(which, 80)!r}; the examples: {', '.join(known)} (or {ALL})")
    if not Path(folder).is_dir():
        raise PlanError(f"examples -o {escape(folder, 4096)}: no such folder")
    pairs = []
    for name in chosen:
        target = check_output(str(Path(folder) / f"{name}.toml"), (".toml",))
        if target.exists() and not force:
            raise PlanError(f"examples: {escape(str(target), 4096)} exists; nothing was written (--force "
                            "overwrites it)")
        pairs.append((example_path(name), target))
    return pairs


def run(args) -> int:
    if args.name is None and args.output is None:
        width = max(map(len, names()))
        for name in names():
            print(f"{name:<{width}}  {description(example_path(name))}")
        print(f"copy one with `irb6-plan examples NAME`, all with `irb6-plan examples {ALL}` (-o DIR: into DIR)")
        return 0
    for src, target in copy_plan(args.name, args.output or ".", args.force):
        atomic_write_text(target, src.read_text(encoding="utf-8"))
        print(f"wrote {escape(str(target), 4096)}")
    return 0
