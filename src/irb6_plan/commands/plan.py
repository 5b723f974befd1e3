"""``irb6-plan plan TASK -o OUT``: plan a task file and write the trajectory."""

from __future__ import annotations

import contextlib
from pathlib import Path

from ..errors import EXIT_STRICT, escape
from ..feasibility import feasibility
from ..report import format_feasibility, format_summary, format_timing_verdict
from ..strict import strict_failures, timing_verdict
from ..summary import WINDOW_JUMP_STATE
from ..task_io import load_task
from ..trajectory_io import check_output
from . import err
from .common import plan_task, progress_bar, robot_option, write_trajectory_noting


def run(args) -> int:
    out = check_output(args.output, inputs=(args.task,), sidecar=True)
    task, _ = robot_option(args.robot, load_task(args.task), args.task)
    return run_plan(task, out, args.quiet, strict=args.strict)


def run_plan(task, output: Path | None, quiet: bool, chooser=None, strict: bool = False) -> int:
    """Plan ``task``, refuse it under ``strict`` (exit 3, nothing written), write ``output``,
    print the summary and the feasibility line unless ``quiet``; under ``strict`` also the
    servo stage's verdict on the motors (:func:`~irb6_plan.strict.timing_verdict`), the one
    ``servo --timing task`` gives."""
    bar = progress_bar(quiet, early=chooser is None)  # open through the writing, closed before the summary
    try:
        traj = plan_task(task, quiet, chooser, bar)
        return _report(traj, task, output, quiet, strict, bar)
    finally:
        if bar[2]:
            bar[2]()


def _report(traj, task, output: Path | None, quiet: bool, strict: bool, bar) -> int:
    """:func:`run_plan` once the plan is made: the strict refusal, the file (the bar saying so),
    then the summary."""
    progress, stage, close = bar
    feas = feasibility(traj)
    verdict = timing_verdict(traj) if strict else None
    jumps = tuple(e.between for e in traj.summary.singular_events if e.state == WINDOW_JUMP_STATE)
    lines = [format_feasibility(feas, task.source, strict, None if output is None else str(output), jumps)]
    lines += [format_timing_verdict(verdict)] if strict else []
    if strict:
        why = strict_failures(traj, verdict)
        if why:
            if close:
                close()
            if not quiet:
                print(format_summary(traj.summary))
                print("\n".join(lines))
            err(f"irb6-plan: strict: {escape(task.source, 4096)}: not written: " + "; ".join(why))
            return EXIT_STRICT
    if output is not None:
        with stage("write") if stage else contextlib.nullcontext():
            write_trajectory_noting(traj, output)
    if close:
        close()
    if not quiet:
        print(format_summary(traj.summary))
        print("\n".join(lines))
        if output is not None:
            print(f"wrote {output} ({len(traj)} fulcrums)")
    return 0
