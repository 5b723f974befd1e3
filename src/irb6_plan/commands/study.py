"""``irb6-plan study TASK --x A:B:N --y A:B:N -o TABLE [--cycle]``: the placement study, the
task's workpiece frame at every grid point, planned (with ``--cycle``, each feasible placement's
fastest servo duration, and the shortest named)."""

from __future__ import annotations

import time

from .. import study
from ..errors import PlanError
from ..study import PLOT_FIGURES, cell_frames, check_study, describe_best_cycle, parse_axis, plot_study, study_csv_text
from ..task_io import load_task
from ..trajectory_io import atomic_write_text, check_output
from .common import robot_option


def run(args) -> int:
    out = check_output(args.output, (".csv",))
    plot = check_output(args.plot, (".png", ".pdf", ".svg")) if args.plot else None
    axes = {k: parse_axis(f"--{k}", getattr(args, k)) if getattr(args, k) is not None else None
            for k in ("x", "y", "z", "yaw")}
    if args.workers is not None and args.scheduler is not None:
        raise PlanError("study: give --workers or --scheduler, not both")
    check_study(axes.values(), args.workers, args.scheduler)  # cells, workers, scheduler: before any work
    if args.figure is not None and plot is None:
        raise PlanError("study: --figure chooses what --plot maps; give --plot too")
    figure = args.figure or "min_clearance_m"
    if figure not in PLOT_FIGURES:
        raise PlanError(f"--figure {figure!r}: choose one of {', '.join(PLOT_FIGURES)}")
    if figure == "cycle_s" and not args.cycle:
        raise PlanError("study: --figure cycle_s maps the cycle times; give --cycle too")
    task, _ = robot_option(args.robot, load_task(args.task), args.task)
    cells = cell_frames(task, axes["x"], axes["y"], axes["z"], axes["yaw"])
    t0 = time.perf_counter()
    rows = study.run_study(task, cells, workers=args.workers, scheduler=args.scheduler,  # looked up at the call
                           progress=not args.quiet, cycle=args.cycle)
    elapsed = time.perf_counter() - t0
    atomic_write_text(out, study_csv_text(rows))
    if plot is not None:
        plot_study(rows, plot, figure, title=f"{task.source}: {figure}", task=task)
    if not args.quiet:
        feasible = sum(r["feasible"] for r in rows)
        errors = sum(1 for r in rows if r["error"])
        n = len(rows)
        print(f"study of {task.source}: {n} placement{'s' if n != 1 else ''}, {feasible} feasible, "
              f"{n - feasible - errors} planned but not feasible, {errors} not planned (an error), "
              f"{elapsed:.3g} s ({1e3 * elapsed / max(n, 1):.0f} ms per placement)")
        if args.cycle:
            print(describe_best_cycle(rows, task.generation.clearance_m))
        print(f"wrote {out}" + (f" and {plot}" if plot is not None else ""))
    return 0
