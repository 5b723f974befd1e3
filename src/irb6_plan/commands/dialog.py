"""``irb6-plan dialog``: the paper's question sequence; writes the task file and plans it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..dialog import ask_chooser, bounded_input, run_dialog
from ..errors import PlanError, escape
from ..plan2 import plan
from ..report import format_summary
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
    ask = bounded_input()  # each answer line and the whole input bounded: /dev/zero has no line end
    task, _ = run_dialog(input_fn=ask, print_fn=print, robot=robot)
    task = replace(task, source=str(tpath), robot=robot)  # the task file then has [robot] (not for the IRb-6)
    traj = plan(task, chooser=ask_chooser(ask, print))
    # The answers at singular states go into the task file, so that planning it again
    # gives this trajectory.
    answers = tuple(c.chosen for c in traj.summary.choices if c.by == "user")
    task = replace(task, generation=replace(task.generation, choices=answers))
    atomic_write_text(tpath, task_to_toml(task))
    print(f"wrote task file {tpath}")
    write_trajectory_noting(traj, out)
    if not args.quiet:
        print(format_summary(traj.summary))
        print(f"wrote {out} ({len(traj)} fulcrums)")
    return 0
