"""``irb6-plan plot SOURCE -o FIGURE``: the paper's figures of a task or trajectory, or a setpoint
stream's speeds and accelerations against its limits."""

from __future__ import annotations

from ..plots import write_plot
from ..setpoints_io import setpoint_limits
from ..task_io import load_task
from ..trajectory_io import check_output
from .common import is_setpoints, load_for_face


def run(args) -> int:
    import matplotlib  # matplotlib: slow to import (about 1 s), only plot needs it

    matplotlib.use("Agg")  # files only: no window (plots itself leaves a notebook's backend alone)
    out = check_output(args.output, (".png", ".pdf", ".svg"))
    source = load_for_face(args.source, args.dp, robot=args.robot)
    if is_setpoints(source):  # its speeds against the limits it was made with, or the --task's
        limits = setpoint_limits(source)
        if args.task is not None:
            limits = load_task(args.task).limits
        write_plot(source, out, title=str(args.source), limits=limits)
    else:  # the arm's joint limits: the file's robot
        write_plot(source, out, title=str(args.source), dp_m=args.dp, limits=source.task.robot.limits)
    if not args.quiet:
        print(f"wrote {out}")
    return 0
