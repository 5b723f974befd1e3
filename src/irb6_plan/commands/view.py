"""``irb6-plan view``: the meshcat scene of a task, a trajectory, setpoints or one pose, live
(on this machine only) or as one offline HTML file."""

from __future__ import annotations

import math
import sys
import time

from ..actuators import limit_violations
from ..errors import PlanError, Terminated, show_value
from ..trajectory_io import check_output
from ..viewer import Scene, SceneData, format_readout, legend_text, pose_readout, write_html
from ..viewer_server import start
from . import err
from .common import is_setpoints, load_for_face, parse_pose, robot_option, tool_option

MAX_VIEW_SECONDS = 1.0e7
"""``view --seconds`` at most this [s] (116 days)."""


def check_seconds(seconds) -> None:
    """``--seconds``: a finite number from 0 to :data:`MAX_VIEW_SECONDS`."""
    if seconds is not None and not (math.isfinite(seconds) and 0 <= seconds <= MAX_VIEW_SECONDS):
        raise PlanError(f"--seconds {show_value(seconds)}: must be a finite number of seconds from 0 to "
                        f"{MAX_VIEW_SECONDS:g}")


def run(args) -> int:
    check_seconds(args.seconds)  # before the server starts
    out = check_output(args.html, (".html", ".htm"), inputs=(args.source,)) if args.html else None
    if args.pose is not None:
        data = _pose_scene(args)
        animate = False
    else:
        if args.source is None:
            raise PlanError("view: give a task file (.toml), a trajectory (.csv) or --pose")
        data = scene_of(load_for_face(args.source, args.dp, robot=args.robot), args.dp)
        animate = not args.no_animation
    if out is not None:
        write_html(data, out, title=f"irb6_plan: {args.source or 'pose ' + args.pose} on the {data.arm.name}",
                   animate=animate)
        print(f"wrote {out}")
        return 0
    return _serve_scene(data, animate, args.seconds)


def _pose_scene(args):
    """The scene of ``--pose``: alone with ``--tool``, or with a file's tool and path; a note
    where the pose is outside the arm's working space."""
    th = parse_pose(args.pose)
    tool = tool_option(args.tool)
    if args.source is not None:  # the pose with the task's (or trajectory's) tool and path
        source = load_for_face(args.source, args.dp, robot=args.robot)
        if args.tool:
            raise PlanError("view: --tool and a task file both give the tool; give one")
        data = scene_of(source, args.dp).with_pose(th)
        robot = data.arm
        print(f"showing the pose with the tool and the path of {args.source}")
    else:
        _, robot = robot_option(args.robot)
        data = SceneData.single_pose(th, tool, robot=robot)
    if not bool(robot.limits.contains(th)):
        why = "; ".join(limit_violations(th, robot=robot)) or "a limit of its working space"
        err(f"note: this pose is outside the {robot.name}'s working space: {why}")
    return data


def scene_of(source, dp: float | None):
    """The scene of what :func:`~irb6_plan.commands.common.load_for_face` read: a trajectory's,
    or setpoints' (``dp``, if given, replaces their task's DP)."""
    if is_setpoints(source):
        return SceneData.from_setpoints(source, dp)
    return SceneData.from_trajectory(source)


def _serve_scene(data, animate: bool, seconds: float | None) -> int:
    """The live viewer: the scene on a loopback-only meshcat server (irb6_plan.viewer_server)
    until Ctrl-C, a termination signal or ``seconds``; the server stops with it."""
    import meshcat  # the live viewer's client (zmq, tornado): only view without --html needs it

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
        print(legend_text(scene, colour=sys.stdout.isatty()))  # meshcat's page has no legend: the terminal
        first = pose_readout(data.link_rad[0], data.tool, robot=data.arm)
        print("readout at the first frame:\n" + format_readout(first), flush=True)
        if seconds is not None:
            time.sleep(seconds)
            return 0
        while True:
            time.sleep(1.0)
    except (KeyboardInterrupt, Terminated):  # the documented way to stop it: not an error
        print("viewer stopped", flush=True)
        return 0
    finally:
        server.stop()
