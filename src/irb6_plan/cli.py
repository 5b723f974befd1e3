"""The command line: ``irb6-plan plan | servo | study | dialog | view | plot | demo | bench``.

Bad input of any kind ends with one line on stderr naming the file, the key and the value,
and exit status 2; nothing is written. ``plan --strict`` ends with exit status 3, and writes
nothing, when the plan is not executable as it stands. Heavy modules (Pinocchio, toppra) load
only in the commands that use them.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .errors import PlanError

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_STRICT = 3
EXIT_INTERRUPTED = 130
OUTPUT_SUFFIXES = (".csv", ".json", ".npz")


def _die(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"irb6-plan: error: {msg}", file=sys.stderr)
    return code


class _Terminated(Exception):
    pass


def _on_sigterm(signum, frame):  # pragma: no cover - exercised by a subprocess test
    raise _Terminated()


def _check_output(path: str, suffixes: tuple[str, ...] = OUTPUT_SUFFIXES) -> Path:
    """The output path, if its format is known and its folder exists (else a PlanError)."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise PlanError(f"output {path}: unknown format {p.suffix!r}; use {', '.join(suffixes[:-1])} or {suffixes[-1]}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise PlanError(f"output {path}: folder {str(parent)!r} does not exist")
    return p


def _progress_bar(quiet: bool):
    if quiet:
        return None, None
    from tqdm import tqdm

    bar = {"t": None}

    def progress(done: int, total: int) -> None:
        if bar["t"] is None:
            bar["t"] = tqdm(total=total, unit="segment", file=sys.stderr, leave=False,
                            disable=None, mininterval=0.5)
        bar["t"].update(1)

    def close() -> None:
        if bar["t"] is not None:
            bar["t"].close()

    return progress, close


def _plan_task(task, quiet: bool, chooser=None):
    from .plan2 import plan

    progress, close = _progress_bar(quiet)
    try:
        return plan(task, chooser=chooser, progress=progress)
    finally:
        if close:
            close()


def strict_failures(traj, feas) -> list[str]:
    """Why a plan is not executable as it stands (empty if it is): infeasible at its times,
    corrected into the working space, or an orientation error above DF."""
    import numpy as np

    out = []
    if not feas.feasible:
        q, axis, ratio, index, t = feas.worst
        out.append(f"the motors cannot follow it at its times (axis {axis} {q.replace('_', ' ')} "
                   f"{ratio:.3g} x its limit at fulcrum {index}, t = {t:.6g} s)")
    if bool(np.any(traj.corrected)):
        out.append(f"{int(np.sum(traj.corrected))} fulcrum(s) were corrected into the working space")
    df = traj.task.generation.df_deg
    worst = float(np.rad2deg(np.max(traj.orientation_error_rad))) if len(traj) else 0.0
    if worst > df:
        k = int(np.argmax(traj.orientation_error_rad)) + 1
        out.append(f"the orientation error {worst:.4g} deg at fulcrum {k} exceeds DF = {df:g} deg")
    return out


def _run_plan(task, output: Path | None, quiet: bool, chooser=None, strict: bool = False) -> int:
    from .servo import feasibility, format_feasibility
    from .trajectory import format_summary

    traj = _plan_task(task, quiet, chooser)
    feas = feasibility(traj)
    if strict:
        why = strict_failures(traj, feas)
        if why:
            if not quiet:
                print(format_summary(traj.summary))
                print(format_feasibility(feas))
            print(f"irb6-plan: strict: {task.source}: not written: " + "; ".join(why), file=sys.stderr)
            return EXIT_STRICT
    if output is not None:
        traj.write(output)
    if not quiet:
        print(format_summary(traj.summary))
        print(format_feasibility(feas))
        if output is not None:
            print(f"wrote {output} ({len(traj)} fulcrums)")
    return 0


def cmd_plan(args) -> int:
    from .task import load_task

    out = _check_output(args.output)
    task = load_task(args.task)
    return _run_plan(task, out, args.quiet, strict=args.strict)


def cmd_servo(args) -> int:
    import math

    from .task import load_task

    out = _check_output(args.output, (".csv", ".json"))
    if args.period is not None and not (math.isfinite(args.period) and args.period > 0):
        raise PlanError(f"--period {args.period!r}: the servo period must be a finite number > 0 [s]")
    task = load_task(args.task)
    traj = _plan_task(task, args.quiet)
    from .servo import feasibility, format_feasibility, format_servo_summary, servo

    sp = servo(traj, period_s=args.period, timing=args.timing)
    sp.write(out)
    if not args.quiet:
        print(f"plan: {len(traj)} fulcrums over {traj.summary['duration_s']:.6g} s")
        print(format_feasibility(feasibility(traj)))
        print(format_servo_summary(sp.summary))
        print(f"wrote {out} ({len(sp)} setpoints)")
    return 0


def cmd_demo(args) -> int:
    import numpy as np

    from . import forward_kinematics, inverse_kinematics, to_actuators
    from .params import HOME_LINK_DEG
    from .pinocchio_model import IRb6Pinocchio

    home = np.deg2rad(HOME_LINK_DEG)
    T = forward_kinematics(home)
    print("home pose Θ' =", HOME_LINK_DEG, "deg")
    print("flange position [m]:", np.round(T[:3, 3], 9), " roll axis:", np.round(T[:3, 2], 9))
    th = np.deg2rad([30.0, -70.0, 15.0, -40.0, 100.0])
    ik = inverse_kinematics(forward_kinematics(th))
    print("IK round trip of Θ' = [30, -70, 15, -40, 100] deg ->", np.round(np.rad2deg(ik.theta), 9),
          f"(valid: {bool(ik.valid)}, {int(ik.n_valid)} admissible solution(s))")
    print("actuators Θa [deg]:", np.round(np.rad2deg(to_actuators(th)), 6))
    v = IRb6Pinocchio().verify(th, forward_kinematics(th))
    print(f"Pinocchio check: {v.max_position_error_m:.1e} m, {v.max_orientation_error_rad:.1e} rad")
    return 0


def cmd_dialog(args) -> int:
    from dataclasses import replace

    from .dialog import ask_chooser, run_dialog
    from .plan2 import plan
    from .task import task_to_toml
    from .trajectory import atomic_write_text, format_summary

    out = _check_output(args.output)
    tpath = Path(args.task_out)
    task, _ = run_dialog(input_fn=input, print_fn=print)
    task = replace(task, source=str(tpath))
    traj = plan(task, chooser=ask_chooser(input, print))
    # The answers at singular states go into the task file, so that planning it again
    # gives this trajectory.
    answers = tuple(c["chosen"] for c in traj.summary["choices"] if c["by"] == "user")
    task = replace(task, generation=replace(task.generation, choices=answers))
    atomic_write_text(tpath, task_to_toml(task))
    print(f"wrote task file {tpath}")
    traj.write(out)
    if not args.quiet:
        print(format_summary(traj.summary))
        print(f"wrote {out} ({len(traj)} fulcrums)")
    return 0


def _load_for_face(source: str, dp: float | None, quiet: bool = True):
    """A task file (planned now) or a trajectory CSV: (columns, DP or None, SceneData loader)."""
    import math

    if dp is not None and not (math.isfinite(dp) and dp > 0):
        raise PlanError(f"--dp {dp!r}: the tube diameter must be a finite number > 0 [m]")
    p = Path(source)
    if p.suffix.lower() == ".toml":
        from .plan2 import plan
        from .task import load_task

        traj = plan(load_task(p))
        return traj.columns(), traj.task.generation.dp_m if dp is None else dp, traj
    if p.suffix.lower() in (".csv", ".json", ".npz"):
        from .trajectory import Trajectory, meta_path, read_csv

        if not p.is_file():
            raise PlanError(f"{source}: no such file")
        if p.suffix.lower() == ".csv" and not meta_path(p).is_file():
            # A setpoint CSV of `servo`, or a plan CSV without its sidecar: the columns alone.
            try:
                cols = read_csv(p)
            except (ValueError, IndexError, KeyError) as exc:
                raise PlanError(f"{source}: not a trajectory CSV written by irb6-plan ({exc})") from None
            return cols, dp, None
        traj = Trajectory.read(p)
        return traj.columns(), traj.task.generation.dp_m if dp is None else dp, traj
    raise PlanError(f"{source}: give a task file (.toml) or a trajectory (.csv, .json, .npz)")


def _parse_pose(text: str):
    import numpy as np

    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise PlanError(f"--pose {text!r}: give five link angles in degrees, e.g. '0,-90,0,0,0'") from None
    if len(vals) != 5 or not all(np.isfinite(vals)):
        raise PlanError(f"--pose {text!r}: give five finite link angles in degrees, e.g. '0,-90,0,0,0'")
    return np.deg2rad(vals)


def cmd_view(args) -> int:
    from .viewer import Scene, SceneData, write_html

    out = _check_output(args.html, (".html", ".htm")) if args.html else None
    if args.pose is not None:
        from .kinematics import Tool
        from .params import LIMITS

        th = _parse_pose(args.pose)
        if not bool(LIMITS.contains(th)):
            print("note: this pose is outside the joint limits", file=sys.stderr)
        tool = Tool(*args.tool) if args.tool else Tool()
        if args.source is not None:  # the pose with the task's (or trajectory's) tool and path
            _, dp, traj = _load_for_face(args.source, args.dp)
            if traj is None:
                raise PlanError(f"view {args.source} --pose: give a task file or a trajectory with its metadata")
            if args.tool:
                raise PlanError("view: --tool and a task file both give the tool; give one")
            data = SceneData.from_trajectory(traj).with_pose(th)
            print(f"showing the pose with the tool and the path of {args.source}")
        else:
            data = SceneData.single_pose(th, tool)
        animate = False
    else:
        if args.source is None:
            raise PlanError("view: give a task file (.toml), a trajectory (.csv) or --pose")
        cols, dp, traj = _load_for_face(args.source, args.dp)
        if traj is not None:
            data = SceneData.from_trajectory(traj)
        elif "vel1_deg_s" in cols and "kind" not in cols:  # a setpoint CSV of irb6-plan servo
            data = SceneData.from_setpoints(args.source, dp)
        else:
            data = SceneData.from_csv(args.source, dp)
        animate = not args.no_animation
    if out is not None:
        write_html(data, out, title=f"irb6_plan: {args.source or 'pose ' + args.pose}", animate=animate)
        print(f"wrote {out}")
        return 0
    import meshcat

    vis = meshcat.Visualizer()
    scene = Scene(data, viewer=vis)
    if animate:
        scene.animate()
    print(f"meshcat scene at {vis.url()} (Ctrl-C to stop)")
    if args.seconds is not None:
        import time

        time.sleep(args.seconds)
        return 0
    import time

    while True:  # pragma: no cover - interactive
        time.sleep(1.0)


def cmd_plot(args) -> int:
    from .plots import write_plot

    out = _check_output(args.output, (".png", ".pdf", ".svg"))
    cols, dp, _ = _load_for_face(args.source, args.dp)
    if "vel1_deg_s" in cols and "kind" not in cols:  # a setpoint CSV of irb6-plan servo
        from .params import CONTROLLER_LIMITS
        from .plots import write_servo_plot

        limits = CONTROLLER_LIMITS
        if args.task is not None:
            from .task import load_task

            limits = load_task(args.task).limits
        write_servo_plot(cols, out, limits, title=str(args.source))
        if not args.quiet:
            print(f"wrote {out}")
        return 0
    write_plot(cols, out, dp, title=str(args.source))
    if not args.quiet:
        print(f"wrote {out}")
    return 0


def cmd_study(args) -> int:
    import time

    from .study import cell_frames, parse_axis, plot_study, run_study, study_csv_text
    from .task import load_task
    from .trajectory import atomic_write_text

    out = _check_output(args.output, (".csv",))
    plot = _check_output(args.plot, (".png", ".pdf", ".svg")) if args.plot else None
    axes = {k: parse_axis(f"--{k}", getattr(args, k)) if getattr(args, k) is not None else None
            for k in ("x", "y", "z", "yaw")}
    if args.workers is not None and args.scheduler is not None:
        raise PlanError("study: give --workers or --scheduler, not both")
    if args.figure is not None and plot is None:
        raise PlanError("study: --figure chooses what --plot maps; give --plot too")
    from .study import PLOT_FIGURES

    figure = args.figure or "min_clearance_m"
    if figure not in PLOT_FIGURES:
        raise PlanError(f"--figure {figure!r}: choose one of {', '.join(PLOT_FIGURES)}")
    task = load_task(args.task)
    cells = cell_frames(task, axes["x"], axes["y"], axes["z"], axes["yaw"])
    t0 = time.perf_counter()
    rows = run_study(task, cells, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet)
    elapsed = time.perf_counter() - t0
    atomic_write_text(out, study_csv_text(rows))
    if plot is not None:
        plot_study(rows, plot, figure, title=f"{task.source}: {figure}")
    if not args.quiet:
        feasible = sum(r["feasible"] for r in rows)
        errors = sum(1 for r in rows if r["error"])
        print(f"study of {task.source}: {len(rows)} placements, {feasible} feasible, {errors} not planned "
              f"(an error), {elapsed:.3g} s ({1e3 * elapsed / max(len(rows), 1):.3g} ms per placement)")
        print(f"wrote {out}" + (f" and {plot}" if plot is not None else ""))
    return 0


def cmd_bench(args) -> int:
    from .bench import main as bench_main

    return bench_main((["--quick"] if args.quick else []) + (["--json", args.json] if args.json else []))


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="irb6-plan", description="PLAN2 reference trajectories for the ASEA IRb-6.")
    p.add_argument("--version", action="version", version=f"irb6-plan {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    pp = sub.add_parser("plan", help="plan a task file and write the trajectory")
    pp.add_argument("task", help="task file (TOML)")
    pp.add_argument("-o", "--output", required=True, help="output file: .csv, .json or .npz")
    pp.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pp.add_argument("--strict", action="store_true",
                    help="exit 3 and write nothing if the motors cannot follow the plan at its times, a "
                         "fulcrum was corrected, or the orientation error exceeds DF")
    pp.set_defaults(func=cmd_plan)
    ps = sub.add_parser("servo", help="plan a task, then write setpoints at the servo period within the limits")
    ps.add_argument("task", help="task file (TOML)")
    ps.add_argument("-o", "--output", required=True, help="setpoints: .csv, or .json (ROS 2 JointTrajectory)")
    ps.add_argument("--period", type=float, default=None,
                    help="servo period [s] (default: the task's [limits] period_s, else 0.002)")
    ps.add_argument("--timing", choices=("task", "fastest"), default="task",
                    help="task: keep each MFP's time where the motors can, stretch the rest; "
                         "fastest: time-optimal under the limits")
    ps.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    ps.set_defaults(func=cmd_servo)
    pt = sub.add_parser("study", help="the placement study: the task's workpiece frame at every grid point, planned")
    pt.add_argument("task", help="task file (TOML)")
    pt.add_argument("--x", required=True, metavar="A:B:N", help="x of the workpiece frame [m]: N values from A to B")
    pt.add_argument("--y", required=True, metavar="A:B:N", help="y of the workpiece frame [m]")
    pt.add_argument("--z", metavar="A:B:N", help="z [m] (default: the task frame's)")
    pt.add_argument("--yaw", metavar="A:B:N", help="yaw about z0 [deg] (default: the task frame's)")
    pt.add_argument("-o", "--output", required=True, help="the study table: .csv")
    pt.add_argument("--plot", help="map of feasibility and a figure over x, y: .png, .pdf or .svg")
    pt.add_argument("--figure", help="what --plot maps beside feasibility: min_clearance_m (default), min_sigma, "
                    "fulcrums, corrections, collisions")
    pt.add_argument("--workers", type=int, help="run on a Dask LocalCluster of N processes")
    pt.add_argument("--scheduler", help="run on the Dask cluster whose scheduler is at ADDRESS")
    pt.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pt.set_defaults(func=cmd_study)
    pd = sub.add_parser("dialog", help="the paper's question sequence; writes the task file and plans it")
    pd.add_argument("-o", "--output", default="dialog.csv", help="trajectory output (.csv, .json, .npz)")
    pd.add_argument("--task-out", default="dialog_task.toml", help="where to write the task file")
    pd.add_argument("-q", "--quiet", action="store_true")
    pd.set_defaults(func=cmd_dialog)
    pm = sub.add_parser("demo", help="print the home pose and an IK round trip")
    pm.set_defaults(func=cmd_demo)
    pv = sub.add_parser("view", help="meshcat scene of a trajectory (.csv), a task (.toml) or one pose")
    pv.add_argument("source", nargs="?", help="trajectory CSV or task TOML")
    pv.add_argument("--pose", help="show one pose: five link angles in degrees, 'th1,th2,th3,th4,th5'")
    pv.add_argument("--tool", type=float, nargs=2, metavar=("L6", "LAMBDA6"), help="tool for --pose [m]")
    pv.add_argument("--html", help="write the scene (animation included) to one offline HTML file")
    pv.add_argument("--dp", type=float, help="tube diameter DP [m] for a CSV (a task file has its own)")
    pv.add_argument("--no-animation", action="store_true", help="static scene")
    pv.add_argument("--seconds", type=float, help="live mode: serve this long, then stop")
    pv.set_defaults(func=cmd_view)
    pl = sub.add_parser("plot", help="the paper's Figures 7a, 7b, 8, tube and singularity panels; or a setpoint "
                        "CSV's speeds and accelerations against the limits")
    pl.add_argument("source", help="trajectory CSV or task TOML")
    pl.add_argument("-o", "--output", required=True, help="figure file: .png, .pdf or .svg")
    pl.add_argument("--dp", type=float, help="tube diameter DP [m] for a CSV (a task file has its own)")
    pl.add_argument("--task", help="for a setpoint CSV: the task whose [limits] to draw (default MRROC++'s)")
    pl.add_argument("-q", "--quiet", action="store_true")
    pl.set_defaults(func=cmd_plot)
    pb = sub.add_parser("bench", help="run the benchmarks and print the table")
    pb.add_argument("--quick", action="store_true", help="small sizes")
    pb.add_argument("--json", default=None, help="also write the results to this JSON file")
    pb.set_defaults(func=cmd_bench)
    return p


def _join_option_values(argv: list[str]) -> list[str]:
    """``--pose -10,-90,0,0,0`` as ``--pose=-10,-90,0,0,0``: argparse takes a value that starts
    with '-' for an option, and half the working space has a negative Θ'1."""
    out, it = [], iter(argv)
    for a in it:
        if a in ("--pose", "--x", "--y", "--z", "--yaw"):
            nxt = next(it, None)
            out.append(a if nxt is None else f"{a}={nxt}")
        else:
            out.append(a)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_option_values(sys.argv[1:] if argv is None else list(argv)))
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except PlanError as exc:
        return _die(str(exc))
    except (KeyboardInterrupt, _Terminated):
        return _die("interrupted; no output file was written", EXIT_INTERRUPTED)
    except EOFError:
        return _die("input ended before the dialog was complete; nothing was written")
    except OSError as exc:
        return _die(f"{exc.filename or ''}: {exc.strerror or exc}")
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
