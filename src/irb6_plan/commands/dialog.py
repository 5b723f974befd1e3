"""``irb6-plan dialog``: the paper's questions; writes the task file, then plans it and prints
plan's summary (the motors' feasibility at the task's times and each alarm's next step too)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from .. import dialog  # through the module: a test's monkeypatch of its questions reaches the command
from ..errors import PlanError, escape
from ..feasibility import feasibility
from ..plan2 import plan
from ..report import format_feasibility, format_summary
from ..task_io import task_to_toml
from ..trajectory_io import atomic_write_text, check_output, check_writable, same_file
from .common import robot_option, write_trajectory_noting


def run(args) -> int:
    if same_file(args.output, args.task_out):
        raise PlanError(f"output {escape(args.output, 4096)}: is also --task-out; the trajectory would replace "
                        "the task file: give two names")
    out = check_output(args.output, inputs=(args.task_out,), sidecar=True)
    tpath = Path(args.task_out)
    check_writable(tpath)
    _, robot = robot_option(args.robot)
    ask = dialog.bounded_input()  # each answer line and the whole input bounded: /dev/zero has no line end
    task, _ = dialog.run_dialog(input_fn=ask, print_fn=print, robot=robot)
    task = replace(task, source=str(tpath), robot=robot)  # the task file then has [robot] (not for the IRb-6)
    # The answers are kept before the planning, which may refuse the task: its errors name this file.
    atomic_write_text(tpath, task_to_toml(task))
    print(f"wrote task file {escape(str(tpath), 4096)}")
    try:
        traj = plan(task, chooser=dialog.ask_chooser(ask, print))
    except EOFError:  # the planner's questions come after the file is written: it is kept
        raise PlanError(f"input ended at a question of the planner; the task file {escape(str(tpath), 4096)} "
                        f"holds every answer before it: plan it with `irb6-plan plan {escape(str(tpath), 4096)} "
                        "-o OUT.csv` (its generation.window answers the Θ'5 window's question)") from None
    # The answers at singular states go into the task file too, so that planning it again
    # gives this trajectory.
    answers = tuple(c.chosen for c in traj.summary.choices if c.by == "user")
    if answers:
        task = replace(task, generation=replace(task.generation, choices=answers))
        atomic_write_text(tpath, task_to_toml(task))
        print(f"wrote the answers at singular states into {escape(str(tpath), 4096)}")
    write_trajectory_noting(traj, out)
    if not args.quiet:
        print(format_summary(traj.summary))
        print(format_feasibility(feasibility(traj), task.source))
        print(f"wrote {escape(str(out), 4096)} ({len(traj)} fulcrums)")
    return 0
