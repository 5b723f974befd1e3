"""``irb6-plan servo TASK -o SETPOINTS``: plan a task, then write setpoints at the servo period
within the limits."""

from __future__ import annotations

from ..errors import PlanError
from ..feasibility import feasibility
from ..limit_quantities import period_problem
from ..report import format_feasibility, format_servo_summary
from ..servo import servo
from ..setpoints_io import SETPOINT_SUFFIXES, ros_missing, write_setpoints
from ..task_io import load_task
from ..trajectory_io import check_output
from .common import plan_task, robot_option


def run(args) -> int:
    out = check_output(args.output, SETPOINT_SUFFIXES, inputs=(args.task,), sidecar=SETPOINT_SUFFIXES)
    missing = ros_missing(out)  # a bag needs the optional rosbags: said before the task is planned
    if missing:
        raise PlanError(missing)
    # servo() checks the period too; here it is checked before the task is planned (seconds to minutes)
    why = period_problem(args.period) if args.period is not None else None
    if why:
        raise PlanError(f"--period {args.period!r}: {why}")
    task, _ = robot_option(args.robot, load_task(args.task), args.task)
    traj = plan_task(task, args.quiet)
    sp = servo(traj, period_s=args.period, timing=args.timing)
    write_setpoints(sp, out)
    if not args.quiet:
        print(f"plan: {len(traj)} fulcrums over {traj.summary.duration_s:.6g} s")
        print(format_feasibility(feasibility(traj)))
        print(format_servo_summary(sp.summary))
        print(f"wrote {out} ({len(sp)} setpoints)")
    return 0
