"""The command line: ``irb6-plan plan | servo | study | dialog | view | plot | demo | bench``.

Exit statuses: 0 ok; 2 bad input of any kind, or a task that cannot be planned (one line on
stderr naming the file, the key and the value; nothing is written); 3 ``plan --strict`` refused
a plan that is not executable as it stands (nothing is written); 4 the operating system refused
an output (disk full, read-only folder, permission; the message names the user's path, checked
before any work where it can be); 130 interrupted (SIGINT, SIGTERM, SIGHUP, SIGQUIT; nothing
is written, no temporary file is left); 1 an internal error (a bug: please report it). Stopping
the live viewer with Ctrl-C is not an error (0). Heavy modules (numpy, Pinocchio, toppra) load
only inside :func:`main`, after the signal handlers, so that Ctrl-C during start-up is an
interruption too (before :func:`main`, :mod:`irb6_plan.__main__` guards the process's start).
Importing this module changes nothing in the process: :func:`main` installs its handlers for
its run and restores them after it.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

from . import __version__
from .errors import (
    ERROR_PREFIX,
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    EXIT_STRICT,
    INTERRUPTED,
    STOP_SIGNAL_NAMES,
    PlanError,
    TaskError,
    escape,
    printable,
    show_value,
)
from .limit_quantities import PERIOD_BOUNDS_S, period_problem

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_OS_ERROR", "EXIT_STRICT", "main"]

STOP_SIGNALS = tuple(getattr(signal, n) for n in STOP_SIGNAL_NAMES if hasattr(signal, n))
"""The termination signals a shell or a supervisor sends; each ends a run cleanly (exit 130)."""
MAX_VIEW_SECONDS = 1.0e7
"""``view --seconds`` at most this [s] (116 days)."""


def _err(line: str) -> None:
    """One line on stderr, if there is a stderr (``2>&-`` leaves none): never raises."""
    stream = sys.stderr
    if stream is None:
        return
    try:
        print(line, file=stream)
        stream.flush()
    except (OSError, ValueError):
        pass


def _die(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    _err(f"{ERROR_PREFIX}{msg}")
    return code


class _Terminated(Exception):
    """A termination signal (SIGTERM, SIGHUP, SIGQUIT) arrived."""


_stopping: list[int] = []


def _on_signal(signum, frame):  # pragma: no cover - exercised by subprocess tests
    if _stopping:  # already stopping: let the clean-up (temporary files) finish
        return
    _stopping.append(signum)
    exc = KeyboardInterrupt() if signum == signal.SIGINT else _Terminated(signum)
    # the writers' module may be half imported when the signal comes: no defer_signal yet, and
    # no writer holding the signals either
    defer = getattr(sys.modules.get("irb6_plan.trajectory_io"), "defer_signal", None)
    if defer is not None and defer(exc):  # a writer's renames: acted on after them
        return
    raise exc


def _ignore_stop_signals() -> None:
    """An interrupted command line ends with 130 whatever signals follow: they are ignored until
    the process has exited (Python's finalization restores the default action of a handled
    signal, under which a second SIGTERM in its last milliseconds would end it with 143; an
    ignored one it leaves ignored). Only for the command line's own process
    (:func:`command_line`), never for a program that calls :func:`main`."""
    for sig in STOP_SIGNALS:
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # pragma: no cover - not the main thread
            pass


def _check_output(path: str, suffixes: tuple[str, ...] | None = None, inputs: tuple = (),
                  sidecar: bool = False) -> Path:
    """:func:`irb6_plan.trajectory_io.check_output`: the library's rules for an output path."""
    from .trajectory_io import check_output  # numpy-using: loaded when the command runs, not for --help

    return check_output(path, suffixes, inputs=inputs, sidecar=sidecar)


def _progress_bar(quiet: bool):
    stream = sys.stderr
    if quiet or stream is None:
        return None, None
    try:
        if not stream.writable():
            return None, None
    except (OSError, ValueError, AttributeError):
        return None, None
    from tqdm import tqdm  # tqdm: only a run that shows its progress bar needs it

    bar = {"t": None, "broken": False}

    def progress(done: int, total: int) -> None:
        if bar["broken"]:
            return
        try:
            if bar["t"] is None:
                bar["t"] = tqdm(total=total, unit="segment", file=stream, leave=False,
                                disable=None, mininterval=0.5)
            bar["t"].update(1)
        except (OSError, ValueError):  # stderr closed or broken: plan on without the bar
            bar["broken"] = True

    def close() -> None:
        if bar["t"] is not None:
            try:
                bar["t"].close()
            except (OSError, ValueError):
                pass

    return progress, close


def _plan_task(task, quiet: bool, chooser=None):
    from .plan2 import plan  # numpy-using: loaded when the command runs, not for --help

    progress, close = _progress_bar(quiet)
    try:
        return plan(task, chooser=chooser, progress=progress)
    finally:
        if close:
            close()


def _run_plan(task, output: Path | None, quiet: bool, chooser=None, strict: bool = False) -> int:
    from .feasibility import feasibility  # numpy-using: loaded when the command runs, not for --help
    from .report import format_feasibility, format_summary  # numpy-using: loaded when the command runs
    from .strict import strict_failures  # numpy-using: loaded when the command runs, not for --help

    traj = _plan_task(task, quiet, chooser)
    feas = feasibility(traj)
    if strict:
        why = strict_failures(traj, feas)
        if why:
            if not quiet:
                print(format_summary(traj.summary))
                print(format_feasibility(feas))
            _err(f"irb6-plan: strict: {escape(task.source, 4096)}: not written: " + "; ".join(why))
            return EXIT_STRICT
    if output is not None:
        _write_trajectory(traj, output)
    if not quiet:
        print(format_summary(traj.summary))
        print(format_feasibility(feas))
        if output is not None:
            print(f"wrote {output} ({len(traj)} fulcrums)")
    return 0


def _write_trajectory(traj, output: Path) -> None:
    """Write the trajectory; say so where a CSV's name leaves no room for its sidecar."""
    from .trajectory_io import (  # numpy-using: loaded when the command runs, not for --help
        sidecar_fits,
        write_trajectory,
    )

    write_trajectory(traj, output)
    if output.suffix.lower() == ".csv" and not sidecar_fits(output):
        _err(f"note: {escape(output.name, 80)} leaves no room in a file name for its metadata sidecar; "
             "view and plot will need --dp (or write .json or .npz)")


def cmd_plan(args) -> int:
    from .task_io import load_task  # numpy-using: loaded when the command runs, not for --help

    out = _check_output(args.output, inputs=(args.task,), sidecar=True)
    task, _ = _robot_option(args.robot, load_task(args.task), args.task)
    return _run_plan(task, out, args.quiet, strict=args.strict)


def _robot_option(name: str | None, task=None, task_path: str | None = None, traj=None, source: str | None = None,
                  planned: bool = False):
    """``--robot`` applied to a task or a trajectory by the library's rules: a task file's by
    :func:`irb6_plan.task.with_robot`, a file made for an arm's (a trajectory; ``planned``:
    ``task`` is the one a file was made from, a setpoint sidecar's) by
    :func:`irb6_plan.params.planned_robot`; a conflict names the file (``task_path``, else
    ``source``). Returns the task (or None) with the robot set, and the robot."""
    from .params import IRB6, ROBOTS, planned_robot  # numpy-using: loaded when the command runs, not for --help
    from .task_io import with_robot  # numpy-using: loaded when the command runs, not for --help

    if task is None and traj is not None:
        task = traj.task
    planned = planned or traj is not None
    if name is None:
        return task, getattr(task, "robot", IRB6)
    robot = ROBOTS[name]
    if task is None:
        return None, robot
    if not planned:  # a task file: the rule of load_task(path, robot=)
        toml = task_path is not None and str(task_path).lower().endswith(".toml")
        return with_robot(task, robot, named=None if toml else True, option="--robot",
                          where=task_path if task_path is not None else source), robot
    return task, planned_robot(task.robot, robot, where=source or task.source, option="--robot")


def cmd_servo(args) -> int:
    from .feasibility import feasibility  # numpy-using: loaded when the command runs, not for --help
    from .report import format_feasibility, format_servo_summary  # numpy-using: loaded when the command runs
    from .servo import servo  # numpy-using: loaded when the command runs, not for --help
    from .setpoints_io import write_setpoints  # numpy-using: loaded when the command runs, not for --help
    from .task_io import load_task  # numpy-using: loaded when the command runs, not for --help

    out = _check_output(args.output, (".csv", ".json"), inputs=(args.task,), sidecar=True)
    # servo() checks the period too; here it is checked before the task is planned (seconds to minutes)
    why = period_problem(args.period) if args.period is not None else None
    if why:
        raise PlanError(f"--period {args.period!r}: {why}")
    task, _ = _robot_option(args.robot, load_task(args.task), args.task)
    traj = _plan_task(task, args.quiet)
    sp = servo(traj, period_s=args.period, timing=args.timing)
    write_setpoints(sp, out)
    if not args.quiet:
        print(f"plan: {len(traj)} fulcrums over {traj.summary.duration_s:.6g} s")
        print(format_feasibility(feasibility(traj)))
        print(format_servo_summary(sp.summary))
        print(f"wrote {out} ({len(sp)} setpoints)")
    return 0


def cmd_demo(args) -> int:
    import numpy as np  # numpy: loaded when the command runs, not for --help

    from . import (  # numpy-using: loaded when the command runs, not for --help
        forward_kinematics,
        inverse_kinematics,
        to_actuators,
    )
    from .actuators import (  # numpy-using: loaded when the command runs, not for --help
        controller_joints,
        motor_positions,
    )
    from .pinocchio_model import IRb6Pinocchio  # numpy-using: loaded when the command runs, not for --help

    _, robot = _robot_option(args.robot)
    home = robot.home_rad
    T = forward_kinematics(home, robot=robot)
    print(f"robot: {robot.name} ({robot.title})")
    print("home pose Θ' =", robot.home_deg, "deg")
    print("flange position [m]:", np.round(T[:3, 3], 9), " roll axis:", np.round(T[:3, 2], 9))
    th = np.deg2rad([30.0, -70.0, 15.0, -40.0, 100.0])
    ik = inverse_kinematics(forward_kinematics(th, robot=robot), robot=robot)
    print("IK round trip of Θ' = [30, -70, 15, -40, 100] deg ->", np.round(np.rad2deg(ik.theta), 9),
          f"(valid: {bool(ik.valid)}, {int(ik.n_valid)} admissible solution(s))")
    print("actuators Θa [deg]:", np.round(np.rad2deg(to_actuators(th, robot=robot)), 6))
    if robot.synchro_rad is not None:
        print("controller motors [rad from the encoder index]:", np.round(motor_positions(th, robot=robot), 6))
        print("controller joints q [rad]:", np.round(controller_joints(th, robot=robot), 9))
    v = IRb6Pinocchio(robot=robot).verify(th, forward_kinematics(th, robot=robot))
    print(f"Pinocchio check: {v.max_position_error_m:.1e} m, {v.max_orientation_error_rad:.1e} rad")
    return 0


def cmd_dialog(args) -> int:
    from .dialog import (  # numpy-using: loaded when the command runs, not for --help
        ask_chooser,
        bounded_input,
        run_dialog,
    )
    from .plan2 import plan  # numpy-using: loaded when the command runs, not for --help
    from .report import format_summary  # numpy-using: loaded when the command runs, not for --help
    from .task_io import task_to_toml  # numpy-using: loaded when the command runs, not for --help
    from .trajectory_io import (  # numpy-using: loaded when the command runs, not for --help
        atomic_write_text,
        check_writable,
        same_file,
    )

    if same_file(args.output, args.task_out):
        raise PlanError(f"output {escape(args.output, 4096)}: is also --task-out; the trajectory would replace "
                        "the task file: give two names")
    out = _check_output(args.output, inputs=(args.task_out,), sidecar=True)
    tpath = Path(args.task_out)
    check_writable(tpath)
    _, robot = _robot_option(args.robot)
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
    _write_trajectory(traj, out)
    if not args.quiet:
        print(format_summary(traj.summary))
        print(f"wrote {out} ({len(traj)} fulcrums)")
    return 0


def _load_for_face(source: str, dp: float | None, robot: str | None = None):
    """What ``view`` and ``plot`` show, read once: a task file planned now or a trajectory
    file (a :class:`~irb6_plan.trajectory.Trajectory`), or a setpoint CSV of ``servo`` (a
    :class:`~irb6_plan.servo.Setpoints`). The arm, the tool and DP are the object's (its task's);
    a task without ``[robot]`` takes ``--robot``, and a ``--robot`` that contradicts the file is a
    PlanError naming it. A CSV without its sidecar is refused: the tool is never guessed."""
    if dp is not None and not (math.isfinite(dp) and dp > 0):
        raise PlanError(f"--dp {dp!r}: the tube diameter must be a finite number > 0 [m]")
    p = Path(source)
    suffix = p.suffix.lower()
    from .plan2 import plan  # numpy-using: loaded when the command runs, not for --help
    from .setpoints_io import read_setpoints  # numpy-using: loaded when the command runs, not for --help
    from .task_io import load_task  # numpy-using: loaded when the command runs, not for --help
    from .trajectory_io import (  # numpy-using: loaded when the command runs, not for --help
        SETPOINTS_FORMAT,
        MetaKey,
        meta_path,
        read_trajectory,
    )

    if suffix == ".toml":
        task, _ = _robot_option(robot, load_task(p), str(p))
        return plan(task)
    if suffix in (".csv", ".json", ".npz"):
        if not p.is_file():
            raise PlanError(f"{escape(source, 4096)}: no such file")
        side = _sidecar(meta_path(p)) if suffix == ".csv" else None
        if isinstance(side, dict) and side.get(MetaKey.FORMAT) == SETPOINTS_FORMAT:  # setpoints of `servo`
            sp = read_setpoints(p, meta=side)
            _robot_option(robot, task=sp.task, planned=True, source=source)  # a conflict is an error
            return sp
        if suffix != ".csv" or meta_path(p).exists():
            traj = read_trajectory(p, meta=side if isinstance(side, dict) else None)  # the sidecar read once
            _robot_option(robot, traj=traj, source=source)  # a conflict is an error
            return traj
        _refuse_without_sidecar(p)
    raise PlanError(f"{source}: give a task file (.toml) or a trajectory (.csv, .json, .npz)")


def _refuse_without_sidecar(p: Path) -> None:
    """A CSV without its sidecar: a damaged file says what is wrong with it; a sound one is
    refused, naming the missing sidecar and what to do (its tool and arm are not in the rows)."""
    from .setpoints import SETPOINT_COLUMNS, is_setpoint_table  # numpy-using: loaded when the command runs
    from .setpoints_io import missing_sidecar  # numpy-using: loaded when the command runs, not for --help
    from .trajectory_columns import COLUMNS, EXTRA_COLUMNS  # numpy-using: loaded when the command runs, not for --help
    from .trajectory_io import check_table, read_csv  # numpy-using: loaded when the command runs, not for --help

    try:
        cols = read_csv(p)
        setpoints = is_setpoint_table(cols)
        if setpoints:
            check_table(cols, SETPOINT_COLUMNS, "a setpoint CSV")
        else:
            check_table(cols, COLUMNS + EXTRA_COLUMNS, "a trajectory CSV")
    except (ValueError, IndexError, KeyError) as exc:
        raise PlanError(f"{escape(p, 4096)}: not a trajectory CSV written by irb6-plan ({escape(exc, 200)})") from None
    raise PlanError(missing_sidecar(p, setpoints=setpoints))


def _sidecar(side: Path):
    """A CSV's sidecar, parsed (a plan's trajectory or servo setpoints name their ``format``),
    or None if there is none or it is not JSON."""
    from .trajectory_io import read_sidecar  # numpy-using: loaded when the command runs, not for --help

    try:
        return read_sidecar(side)
    except (OSError, ValueError):
        return None


def _parse_pose(text: str):
    import numpy as np  # numpy: loaded when the command runs, not for --help

    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise PlanError(f"--pose {show_value(text)}: give five link angles in degrees, e.g. '0,-90,0,0,0'") from None
    if len(vals) != 5 or not all(np.isfinite(vals)) or max(abs(v) for v in vals) > 1e6:
        raise PlanError(f"--pose {show_value(text)}: give five finite link angles in degrees (within ±1e6), "
                        "e.g. '0,-90,0,0,0'")
    return np.deg2rad(vals)


def _parse_tool(values):
    """--tool L6 LAMBDA6 [m], checked by the task file's own bounds of ``tool.l6`` and
    ``tool.lambda6`` (:data:`irb6_plan.task.TOOL_KEYS`)."""
    from .kinematics import Tool  # numpy-using: loaded when the command runs, not for --help
    from .task import TOOL_KEYS  # numpy-using: loaded when the command runs, not for --help

    if not values:
        return Tool()
    checks = {k.toml: k.check for k in TOOL_KEYS}
    for name, value in zip(("l6", "lambda6"), values, strict=True):
        try:
            checks[name](name, value)
        except TaskError as exc:
            raise PlanError(f"--tool {name.upper()} = {show_value(value)}: {exc.reason} (a length [m], bounded "
                            f"as a task file's tool.{name})") from None
    return Tool(*values)


def _check_seconds(seconds) -> None:
    if seconds is not None and not (math.isfinite(seconds) and 0 <= seconds <= MAX_VIEW_SECONDS):
        raise PlanError(f"--seconds {show_value(seconds)}: must be a finite number of seconds from 0 to "
                        f"{MAX_VIEW_SECONDS:g}")


def cmd_view(args) -> int:
    _check_seconds(args.seconds)  # before the server starts
    out = _check_output(args.html, (".html", ".htm"), inputs=(args.source,)) if args.html else None
    from .actuators import limit_violations  # numpy-using: loaded when the command runs, not for --help
    from .viewer import SceneData, write_html  # numpy-using: loaded when the command runs, not for --help

    if args.pose is not None:
        th = _parse_pose(args.pose)
        tool = _parse_tool(args.tool)
        if args.source is not None:  # the pose with the task's (or trajectory's) tool and path
            source = _load_for_face(args.source, args.dp, robot=args.robot)
            if args.tool:
                raise PlanError("view: --tool and a task file both give the tool; give one")
            data = _scene_of(source, args.dp).with_pose(th)
            robot = data.arm
            print(f"showing the pose with the tool and the path of {args.source}")
        else:
            _, robot = _robot_option(args.robot)
            data = SceneData.single_pose(th, tool, robot=robot)
        if not bool(robot.limits.contains(th)):
            why = "; ".join(limit_violations(th, robot=robot)) or "a limit of its working space"
            _err(f"note: this pose is outside the {robot.name}'s working space: {why}")
        animate = False
    else:
        if args.source is None:
            raise PlanError("view: give a task file (.toml), a trajectory (.csv) or --pose")
        data = _scene_of(_load_for_face(args.source, args.dp, robot=args.robot), args.dp)
        animate = not args.no_animation
    if out is not None:
        write_html(data, out, title=f"irb6_plan: {args.source or 'pose ' + args.pose} on the {data.arm.name}",
                   animate=animate)
        print(f"wrote {out}")
        return 0
    return _serve_scene(data, animate, args.seconds)


def _serve_scene(data, animate: bool, seconds: float | None) -> int:
    """The live viewer: the scene on a loopback-only meshcat server (irb6_plan.viewer_server)
    until Ctrl-C, a termination signal or ``seconds``; the server stops with it."""
    import meshcat  # the live viewer's client

    from .viewer import Scene  # numpy-using: loaded when the command runs, not for --help
    from .viewer_server import start  # the live viewer's server: only view without --html needs it

    try:
        server = start()
    except RuntimeError as exc:
        raise PlanError(f"view: {exc}") from None
    try:
        vis = meshcat.Visualizer(zmq_url=server.zmq_url)
        scene = Scene(data, viewer=vis)
        if animate:
            scene.animate()
        print(f"meshcat scene at {vis.url()} (Ctrl-C to stop; this machine only)", flush=True)
        if seconds is not None:
            time.sleep(seconds)
            return 0
        while True:
            time.sleep(1.0)
    except (KeyboardInterrupt, _Terminated):  # the documented way to stop it: not an error
        print("viewer stopped", flush=True)
        return 0
    finally:
        server.stop()


def cmd_plot(args) -> int:
    import matplotlib  # matplotlib: slow to import (about 1 s), only plot needs it

    from .plots import write_plot  # numpy-using: loaded when the command runs, not for --help
    from .setpoints import Setpoints  # numpy-using: loaded when the command runs, not for --help
    from .setpoints_io import setpoint_limits  # numpy-using: loaded when the command runs, not for --help
    from .task_io import load_task  # numpy-using: loaded when the command runs, not for --help

    matplotlib.use("Agg")  # files only: no window (plots itself leaves a notebook's backend alone)
    out = _check_output(args.output, (".png", ".pdf", ".svg"))
    source = _load_for_face(args.source, args.dp, robot=args.robot)
    if isinstance(source, Setpoints):  # its speeds against the limits it was made with, or the --task's
        limits = setpoint_limits(source)
        if args.task is not None:
            limits = load_task(args.task).limits
        write_plot(source, out, title=str(args.source), limits=limits)
    else:  # the arm's joint limits: the file's robot
        write_plot(source, out, title=str(args.source), dp_m=args.dp, limits=source.task.robot.limits)
    if not args.quiet:
        print(f"wrote {out}")
    return 0


def _scene_of(source, dp: float | None):
    """The scene of what :func:`_load_for_face` read: a trajectory's, or setpoints' (``dp``, if
    given, replaces their task's DP)."""
    from .setpoints import Setpoints  # numpy-using: loaded when the command runs, not for --help
    from .viewer import SceneData  # numpy-using: loaded when the command runs, not for --help

    if isinstance(source, Setpoints):
        return SceneData.from_setpoints(source, dp)
    return SceneData.from_trajectory(source)


def cmd_study(args) -> int:
    from .study import (  # numpy-using: loaded when the command runs, not for --help
        PLOT_FIGURES,
        cell_frames,
        check_study,
        parse_axis,
        plot_study,
        run_study,
        study_csv_text,
    )
    from .task_io import load_task  # numpy-using: loaded when the command runs, not for --help
    from .trajectory_io import atomic_write_text  # numpy-using: loaded when the command runs, not for --help

    out = _check_output(args.output, (".csv",))
    plot = _check_output(args.plot, (".png", ".pdf", ".svg")) if args.plot else None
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
    task, _ = _robot_option(args.robot, load_task(args.task), args.task)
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
    from .bench import main as bench_main  # bench.main checks --json before its minutes of work

    return bench_main((["--quick"] if args.quick else []) + (["--json", args.json] if args.json else []))


_MEMORY_ADVICE = {
    None: "not enough memory while planning this task (raise DP, DF, DFW or dT, or split the task)",
    "study": "not enough memory for the study grid (give fewer grid points, or split the grid over several runs)",
    "bench": "not enough memory for the benchmarks (run them with --quick, or on a larger machine)",
    "view": "not enough memory to show this (a trajectory of fewer fulcrums, or --no-animation)",
}
"""What a MemoryError that nothing caught before says, by command (the readers name their file)."""

_ROBOT_CHOICES = ("irb6", "irp6p")
"""``--robot``'s values: the names of :data:`irb6_plan.params.ROBOTS` (a test keeps them equal)."""
_ROBOT_HELP = ("the arm: irb6 (the paper's IRb-6) or irp6p (the IRp-6 as WUT's MRROC++ models it); a task "
               "without [robot] takes it, a task, trajectory or setpoint file for the other arm is an error "
               "(default: the file's)")


class _UsageError(Exception):
    """A command line argparse refuses (an unknown option, a bad choice, a missing argument)."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (the README's promise for bad input): the message
    and where to read the usage, instead of the usage and the message on two or more lines."""

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


class _Version(argparse.Action):
    """``--version``: the version, then the optional C speedups in use (looked up only when
    asked, so that other runs do not load them for it)."""

    def __init__(self, option_strings, dest, version: str, **kwargs):
        super().__init__(option_strings, dest, default=argparse.SUPPRESS, **kwargs)
        self.version = version

    def __call__(self, parser, namespace, values, option_string=None):
        from . import _native  # the C speedups, looked up only for --version

        built = [name for name, used in _native.status().items() if used]
        why = "off (IRB6_PLAN_PURE_PYTHON)" if _native.PURE_PYTHON else ", ".join(built) or "none built"
        sys.stdout.write(f"{self.version}\nC speedups: {why}\n")
        parser.exit()


def _add_plan(sub) -> None:
    pp = sub.add_parser("plan", help="plan a task file and write the trajectory")
    pp.add_argument("task", help="task file (TOML)")
    pp.add_argument("-o", "--output", required=True, help="output file: .csv, .json or .npz")
    pp.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    pp.add_argument("--strict", action="store_true",
                    help="exit 3 and write nothing if the motors cannot follow the plan at its times, a "
                         "fulcrum was corrected, or the orientation error exceeds DF")
    pp.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)
    pp.set_defaults(func=cmd_plan)

def _add_servo(sub) -> None:
    ps = sub.add_parser("servo", help="plan a task, then write setpoints at the servo period within the limits")
    ps.add_argument("task", help="task file (TOML)")
    ps.add_argument("-o", "--output", required=True, help="setpoints: .csv, or .json (ROS 2 JointTrajectory)")
    ps.add_argument("--period", type=float, default=None,
                    help=f"servo period [s], within [{PERIOD_BOUNDS_S[0]:g}, {PERIOD_BOUNDS_S[1]:g}] (default: the "
                         "task's [limits] period_s, else 0.002)")
    ps.add_argument("--timing", choices=("task", "fastest"), default="task",
                    help="task: keep each MFP's time where the motors can, stretch the rest; "
                         "fastest: time-optimal under the limits")
    ps.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    ps.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)
    ps.set_defaults(func=cmd_servo)

def _add_study(sub) -> None:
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
    pt.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)
    pt.set_defaults(func=cmd_study)

def _add_dialog(sub) -> None:
    pd = sub.add_parser("dialog", help="the paper's question sequence; writes the task file and plans it")
    pd.add_argument("-o", "--output", default="dialog.csv", help="trajectory output (.csv, .json, .npz)")
    pd.add_argument("--task-out", default="dialog_task.toml", help="where to write the task file")
    pd.add_argument("-q", "--quiet", action="store_true")
    pd.add_argument("--robot", choices=_ROBOT_CHOICES, default=None,
                    help="the arm the task is for: irb6 (the paper's IRb-6, default) or irp6p (the IRp-6 as "
                         "MRROC++ models it); the task file written then has [robot] model = \"irp6p\"")
    pd.set_defaults(func=cmd_dialog)

def _add_demo(sub) -> None:
    pm = sub.add_parser("demo", help="print the home pose and an IK round trip")
    pm.add_argument("--robot", choices=_ROBOT_CHOICES, default=None,
                    help="the arm: irb6 (the paper's IRb-6, default) or irp6p (the IRp-6 as MRROC++ models it)")
    pm.set_defaults(func=cmd_demo)

def _add_view(sub) -> None:
    pv = sub.add_parser("view", help="meshcat scene of a trajectory (.csv), a task (.toml) or one pose")
    pv.add_argument("source", nargs="?", help="a task (.toml), a trajectory (.csv, .json or .npz of irb6-plan plan) "
                    "or a setpoint CSV of irb6-plan servo (with its sidecar)")
    pv.add_argument("--pose", help="show one pose: five link angles in degrees, 'th1,th2,th3,th4,th5'")
    pv.add_argument("--tool", type=float, nargs=2, metavar=("L6", "LAMBDA6"), help="tool for --pose [m]")
    pv.add_argument("--html", help="write the scene (animation included) to one offline HTML file")
    pv.add_argument("--dp", type=float, help="tube diameter DP [m] for setpoints (default: their task's)")
    pv.add_argument("--no-animation", action="store_true", help="static scene")
    pv.add_argument("--seconds", type=float, help="live mode: serve this long, then stop")
    pv.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)
    pv.set_defaults(func=cmd_view)

def _add_plot(sub) -> None:
    pl = sub.add_parser("plot", help="the paper's Figures 7a, 7b, 8, tube and singularity panels; or a setpoint "
                        "CSV's speeds and accelerations against the limits")
    pl.add_argument("source", help="a task (.toml), a trajectory (.csv, .json or .npz of irb6-plan plan) or a "
                    "setpoint CSV of irb6-plan servo (with its sidecar: speeds and accelerations)")
    pl.add_argument("-o", "--output", required=True, help="figure file: .png, .pdf or .svg")
    pl.add_argument("--dp", type=float, help="tube diameter DP [m] drawn (default: the file's task's)")
    pl.add_argument("--task", help="for a setpoint CSV: the task whose [limits] to draw (default: its own)")
    pl.add_argument("-q", "--quiet", action="store_true")
    pl.add_argument("--robot", choices=_ROBOT_CHOICES, default=None, help=_ROBOT_HELP)
    pl.set_defaults(func=cmd_plot)

def _add_bench(sub) -> None:
    pb = sub.add_parser("bench", help="run the benchmarks and print the table")
    pb.add_argument("--quick", action="store_true", help="small sizes")
    pb.add_argument("--json", default=None, help="also write the results to this JSON file")
    pb.set_defaults(func=cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="irb6-plan", description="PLAN2 reference trajectories for the ASEA IRb-6 and the IRp-6 "
                "(as WUT's MRROC++ controller models it).")
    p.add_argument("--version", action=_Version, nargs=0, version=f"irb6-plan {__version__}",
                   help="show the version and which optional C speedups are in use, and exit")
    sub = p.add_subparsers(dest="command", required=True)
    for add in (_add_plan, _add_servo, _add_study, _add_dialog, _add_demo, _add_view, _add_plot, _add_bench):
        add(sub)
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


def _streams() -> None:
    """Standard streams that cannot fail on a character: a summary with Θ on an ASCII stdout
    (PYTHONIOENCODING=ascii, LANG=C) shows \\u0398 instead of raising."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):
            pass


class _Escaping:
    """Standard output for a run: every character that is not printable but a newline or a tab
    (ESC, OSC, U+202E, ...) is written escaped as repr writes it, so that text from a file (a
    task's path, an obstacle's name) cannot drive the terminal. Anything else is the stream's."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        self._stream.write(printable(text, keep="\n\t"))
        return len(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit status (see
    the module's docstring). The termination signals are handled for the run and restored after it."""
    return _run(argv, process=False)


def command_line() -> int:
    """The command line on ``sys.argv`` as this process's whole work (:mod:`irb6_plan.__main__`):
    :func:`main`, except that after an interruption the termination signals stay ignored until
    the process has exited, so that it ends with 130 whatever follows."""
    return _run(None, process=True)


def _run(argv: list[str] | None, process: bool) -> int:
    _stopping.clear()
    stdout = sys.stdout
    previous = {}
    command = None
    try:
        for sig in STOP_SIGNALS:
            if signal.getsignal(sig) is not signal.SIG_IGN:  # nohup, a background job: stay ignored
                previous[sig] = signal.signal(sig, _on_signal)
    except ValueError:  # not the main thread: leave the signals alone
        previous = {}
    try:
        _streams()
        if sys.stdout is not None:
            sys.stdout = _Escaping(sys.stdout)
        warnings.filterwarnings("ignore", category=RuntimeWarning)  # numpy's: the error says it better
        args = build_parser().parse_args(_join_option_values(sys.argv[1:] if argv is None else list(argv)))
        command = args.command
        return args.func(args)
    except PlanError as exc:
        return _die(escape(exc, 12000))
    except _UsageError as exc:
        return _die(escape(exc, 4096))
    except (KeyboardInterrupt, _Terminated):
        return _die(INTERRUPTED, EXIT_INTERRUPTED)
    except EOFError:
        return _die("input ended before the dialog was complete; nothing was written")
    except OSError as exc:
        if isinstance(exc, BrokenPipeError) and not exc.filename:
            # stdout closed by its reader (``| head``): stop quietly, as careful tools do
            try:
                sys.stdout = open(os.devnull, "w")  # so that the flush at exit cannot fail again
            except OSError:
                pass
            return EXIT_OS_ERROR
        where = escape(exc.filename, 4096) if exc.filename else "standard output or error"
        return _die(f"{where}: {exc.strerror or escape(exc, 200)}", EXIT_OS_ERROR)
    except MemoryError:  # the readers and the planner's estimates say more, where they know it
        return _die(_MEMORY_ADVICE.get(command, _MEMORY_ADVICE[None]))
    except RecursionError:
        return _die("input nested too deeply")
    except Exception as exc:  # a bug: still one line, no traceback
        return _die(f"internal error ({type(exc).__name__}: {escape(exc, 200)}); please report it", EXIT_INTERNAL)
    finally:
        if isinstance(sys.stdout, _Escaping):
            sys.stdout = stdout
        if process and _stopping:
            _ignore_stop_signals()  # not the handlers before the run: the run is over
        else:
            for sig, handler in previous.items():
                try:
                    signal.signal(sig, handler)
                except (ValueError, TypeError):
                    pass


if __name__ == "__main__":  # pragma: no cover - ``python -m irb6_plan.cli``, as ``python -m irb6_plan``
    sys.exit(command_line())
