"""The meshcat face: the IRb-6 through Pinocchio's MeshcatVisualizer, the ideal path, the tube,
the fulcrums and the tool frame, animated in real time; live in a browser or as one
self-contained HTML file that opens offline.

meshcat and Pinocchio's visualizer are imported here only. Offline scenes are recorded by
:class:`RecordingWindow` (it stands in for meshcat's server connection and keeps every
command) and replayed in order by the HTML file, with meshcat's own viewer script inlined.

The HTML page adds what an engineer needs beside the 3-D scene: a legend of the markers, a
readout of the time, the link and actuator coordinates and σ_min that follows meshcat's
animation clock (playing or scrubbed), and two camera views, the path (the default: the
paper's 5 cm line fills the frame) and the whole arm (key ``A``, back with ``P``, or the
buttons in the legend). :func:`pose_readout` computes the readout, for the page and for the
teach-pendant notebook alike.
"""

from __future__ import annotations

import base64
import html as html_lib
import json
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import umsgpack

from .actuators import motor_positions, to_actuators
from .errors import printable
from .kinematics import FLANGE, SingularState, Tool, forward_kinematics, singular_states
from .params import IRB6
from .paths import SegmentPath
from .pinocchio_model import IRb6Pinocchio
from .rotations import matrix_to_euler_zyz
from .trajectory_io import atomic_write_text
from .urdf import link_to_urdf, urdf_path
from .workcell import frame_matrix, obstacle_matrix

__all__ = ["RecordingWindow", "Scene", "SceneData", "format_readout", "legend_text", "pose_readout", "scene_html",
           "workcell_legend", "write_html"]

COLOURS = {"MFP": 0xD62728, "AFP": 0x1F77B4, "AIFP": 0x2CA02C, "SETPOINT": 0x9467BD, "path": 0x222222,
           "tube": 0xF5C518}
MIN_DRAWN_TUBE_RADIUS_M = 0.004
"""The tube is drawn at least this thick [m] (scaled up from DP/2 so that it can be seen), on a
path of :data:`FULL_SIZE_PATH_M` or more; markers and the tube shrink with a smaller path."""
FULL_SIZE_PATH_M = 0.5
"""A path this long (bounding-box diagonal) [m] or longer has markers at their full size."""
PATH_FILL = 0.6
"""The path view puts the path's bounding sphere in this share of the frame's height."""
CAMERA_FOV_DEG = 75.0
"""meshcat's default camera: vertical field of view [deg]."""
VIEW_SHIFTED = ("/meshcat", "/Grid", "/Axes")
"""The scene's nodes moved by a camera view (see :meth:`Scene.set_view`)."""
COLUMN_TOP_M = 1.2
"""Height of the arm's shoulder region [m], for the whole-arm view."""
MAX_TUBE_PIECES = 400
MAX_FRAMES = 900


class RecordingWindow:
    """A stand-in for meshcat's ViewerWindow that records every command instead of sending it."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        self.commands.append(umsgpack.packb(command.lower()))


@dataclass
class SceneData:
    """What a scene shows: fulcrums (kinds, times [s], positions [m], link coordinates [rad]),
    the tool, DP [m] (None: no tube) and the ideal path as a polyline (k, 3) [m]."""

    kind: np.ndarray
    t_s: np.ndarray
    position_m: np.ndarray
    link_rad: np.ndarray
    tool: Tool
    dp_m: float | None
    path_m: np.ndarray
    task: object = None
    """The task (its obstacles and workpiece frame are drawn), if known."""
    clearance_m: np.ndarray | None = None
    """Each fulcrum's clearance to the obstacles [m] (colours the fulcrums), if known."""
    robot: object = None
    """The arm (:data:`irb6_plan.IRB6`, :data:`irb6_plan.IRP6P`); None: the task's, else the IRb-6."""

    @property
    def arm(self):
        """The robot shown: ``robot``, else the task's, else :data:`irb6_plan.IRB6`."""
        return self.robot or getattr(self.task, "robot", None) or IRB6

    @classmethod
    def from_trajectory(cls, traj) -> "SceneData":
        task = traj.task
        mfp = traj.position_m[traj.kind == "MFP"]
        pieces = [SegmentPath(s.shape, mfp[i], mfp[i + 1]).point(np.linspace(0, 1, 64))
                  for i, s in enumerate(task.segments)]
        return cls(traj.kind, traj.t_s, traj.position_m, traj.link_rad, task.tool,
                   task.generation.dp_m, np.vstack(pieces), task, getattr(traj, "clearance_m", None))

    @classmethod
    def from_setpoints(cls, setpoints, dp_m: float | None = None) -> "SceneData":
        """From a :class:`~irb6_plan.servo.Setpoints` (:func:`irb6_plan.setpoints_io.read_setpoints`):
        every servo sample, animated at its own times (a Θ'5 window jump then takes as long as
        the motors need for it); the setpoints' tool points are the path drawn. The tool, the
        robot (its transmissions give the readout's Θa) and DP (``dp_m`` overrides it) are its
        task's."""
        task = setpoints.task
        pos = setpoints.position_m
        return cls(np.full(len(pos), "SETPOINT"), setpoints.t_s, pos, setpoints.link_rad, task.tool,
                   task.generation.dp_m if dp_m is None else dp_m, pos, task)

    def with_pose(self, theta_rad) -> "SceneData":
        """This scene's path, tube and markers, with the arm shown at one pose Θ' (5,) [rad]
        (a first row of kind "POSE", which draws no marker; for a static scene)."""
        th = np.asarray(theta_rad, dtype=float).reshape(1, 5)
        p = forward_kinematics(th, self.tool, robot=self.arm)[:, :3, 3]
        return replace(self, kind=np.concatenate([["POSE"], self.kind]), t_s=np.concatenate([[self.t_s[0]], self.t_s]),
                       position_m=np.vstack([p, self.position_m]), link_rad=np.vstack([th, self.link_rad]))

    @classmethod
    def single_pose(cls, theta_rad, tool: Tool, robot=None) -> "SceneData":
        robot = IRB6 if robot is None else robot
        th = np.asarray(theta_rad, dtype=float).reshape(1, 5)
        p = forward_kinematics(th, tool, robot=robot)[:, :3, 3]
        return cls(np.array(["MFP"]), np.zeros(1), p, th, tool, None, p, robot=robot)


class Scene:
    """A meshcat scene of the IRb-6 and a trajectory, on a live server or recorded."""

    def __init__(self, data: SceneData, viewer=None) -> None:
        import meshcat  # meshcat: slow to import, only the viewer needs it
        import pinocchio as pin  # pinocchio: slow to import, only the viewer needs it
        from pinocchio.visualize import MeshcatVisualizer  # pinocchio: slow to import, only the viewer needs it

        self.data = data
        self.window = None
        if viewer is None:
            self.window = RecordingWindow()
            viewer = meshcat.Visualizer(window=self.window)
        self.vis = viewer
        model, collision, visual = pin.buildModelsFromUrdf(str(urdf_path(data.arm)))
        self._add_tool_visual(pin, model, visual, data.tool)
        self.model = model
        self.viz = MeshcatVisualizer(model, collision, visual)
        self.viz.initViewer(viewer=viewer)
        self.viz.loadViewerModel(rootNodeName="irb6")
        self.viz.display(link_to_urdf(data.link_rad[0]))
        self.tube_scale = 1.0
        self.marker_scale = _marker_scale(data.path_m)
        self.frame_t_s = data.t_s[:1] - data.t_s[0]
        self.frame_link_rad = data.link_rad[:1]
        self.frame_rate = 0.0
        self._draw_static()
        self.views = camera_views(data.path_m, data.position_m, arm_points(data.link_rad, data.arm))
        self.view = "path" if _extent(data.path_m) > 1e-3 else "arm"
        self.set_view(self.view)
        draw_workcell(self.vis, data)

    @staticmethod
    def _add_tool_visual(pin, model, visual, tool: Tool) -> None:
        """A thin cylinder from the flange to the tool point, so the tool can be seen."""
        length = float(np.hypot(tool.l6, tool.lambda6))
        if length <= 0:
            return
        import coal  # coal (Pinocchio's collision library): slow to import, only a workcell needs it

        flange = model.getFrameId("flange")
        fr = model.frames[flange]
        rot = _align(np.array([0.0, 0.0, 1.0]), np.array([tool.l6, 0.0, tool.lambda6]) / length)
        placement = fr.placement * pin.SE3(rot, 0.5 * np.array([tool.l6, 0.0, tool.lambda6]))
        geom = pin.GeometryObject("tool", fr.parentJoint, placement, coal.Cylinder(0.003, length))
        geom.meshColor = np.array([0.1, 0.1, 0.1, 1.0])
        visual.addGeometryObject(geom)

    def _draw_static(self) -> None:
        import meshcat.geometry as g  # meshcat: slow to import, only the viewer needs it

        d = self.data
        k = self.marker_scale
        root = self.vis["trajectory"]
        if len(d.path_m) >= 2:
            root["ideal_path"].set_object(g.Line(g.PointsGeometry(d.path_m.T.astype(np.float32)),
                                                 g.LineBasicMaterial(color=COLOURS["path"], linewidth=2)))
        for kind, size in (("SETPOINT", 0.003), ("AIFP", 0.004), ("AFP", 0.007), ("MFP", 0.02)):
            sel = d.kind == kind
            if sel.any():
                pts = d.position_m[sel].T.astype(np.float32)
                root[f"{kind}s"].set_object(g.Points(g.PointsGeometry(pts, color=None),
                                                     g.PointsMaterial(size=size * k, color=COLOURS[kind])))
        for i, p in enumerate(d.position_m[d.kind == "MFP"]):
            root[f"MFP_spheres/{i}"].set_object(g.Sphere(0.012 * k), g.MeshLambertMaterial(color=COLOURS["MFP"]))
            T = np.eye(4)
            T[:3, 3] = p
            root[f"MFP_spheres/{i}"].set_transform(T)
        if d.dp_m is not None and len(d.path_m) >= 2:
            radius = d.dp_m / 2
            self.tube_scale = max(1.0, MIN_DRAWN_TUBE_RADIUS_M * max(k, 0.25) / radius)
            pts = d.path_m
            step = max(1, int(np.ceil((len(pts) - 1) / MAX_TUBE_PIECES)))
            pts = np.vstack([pts[::step], pts[-1:]])
            mat = g.MeshLambertMaterial(color=COLOURS["tube"], opacity=0.35, transparent=True)
            for i in range(len(pts) - 1):
                a, b = pts[i], pts[i + 1]
                length = float(np.linalg.norm(b - a))
                if length < 1e-9:
                    continue
                node = root[f"tube/{i}"]
                node.set_object(g.Cylinder(length, radius * self.tube_scale), mat)
                node.set_transform(_cylinder_pose(a, b))
        root["tool_frame"].set_object(g.triad(max(0.12 * k, 0.02)))
        root["tool_frame"].set_transform(forward_kinematics(d.link_rad[0], d.tool, robot=d.arm))

    def set_view(self, name: str) -> None:
        """Point the camera at the path (``"path"``) or at the whole arm (``"arm"``); see
        :func:`camera_views`. meshcat's camera (0.3.2) always looks at the world origin, so
        the scene (the robot and trajectory under ``/meshcat``, the grid and the axes) is
        shifted to bring the view's centre there, and the camera is placed at the view's
        offset from it; orbiting then turns about that centre. Works on a live server as in
        the page (whose keys P and A send the same two views)."""
        centre, offset = self.views[name]
        self.view = name
        for node in VIEW_SHIFTED:
            self.vis[node].set_transform(_translation(-np.asarray(centre)))
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", _y_up(offset))

    def show_pose(self, theta_rad) -> None:
        """Move the robot and the tool frame to link coordinates Θ' (5,) [rad] (the teach
        pendant's sliders call this)."""
        th = np.asarray(theta_rad, dtype=float).reshape(5)
        self.viz.display(link_to_urdf(th))
        self.vis["trajectory/tool_frame"].set_transform(forward_kinematics(th, self.data.tool, robot=self.data.arm))

    def legend(self) -> list[dict]:
        """What the scene shows, for the page's legend: label, CSS colour and shape of each
        marker kind present, the ideal path, the tube (with DP and how much it is thickened)
        and the tool frame; the workcell's obstacles, frame and clearance colours where drawn."""
        d = self.data
        names = {"MFP": "MFP: main fulcrum (task point)", "AFP": "AFP: fulcrum on the ideal path",
                 "AIFP": "AIFP: fulcrum between AFPs, in the tube", "SETPOINT": "SETPOINT: servo sample"}
        items = [{"label": names[kind], "colour": f"#{COLOURS[kind]:06x}", "shape": "dot"}
                 for kind in ("MFP", "AFP", "AIFP", "SETPOINT") if np.any(d.kind == kind)]
        if len(d.path_m) >= 2:
            items.append({"label": "ideal path" if "SETPOINT" not in d.kind else "setpoint path",
                          "colour": f"#{COLOURS['path']:06x}", "shape": "line"})
        if d.dp_m is not None and len(d.path_m) >= 2:
            drawn = f", drawn {self.tube_scale:.3g}× thicker" if self.tube_scale > 1 else ""
            items.append({"label": f"tube: DP = {d.dp_m * 1e3:.4g} mm{drawn}", "colour": f"#{COLOURS['tube']:06x}",
                          "shape": "band"})
        items.append({"label": "tool frame: x red, y green, z blue", "colour": "#d62728", "shape": "triad"})
        return items + workcell_legend(d)

    def animate(self, fps: int = 30) -> int:
        """Record the trajectory as a meshcat animation in real time (play, scrub, loop with
        meshcat's controls). Returns the number of frames."""
        import meshcat.animation as ma  # meshcat: slow to import, only the viewer needs it

        d = self.data
        if len(d.t_s) < 2 or d.t_s[-1] <= d.t_s[0]:
            return 0
        duration = float(d.t_s[-1] - d.t_s[0])
        frames = int(min(MAX_FRAMES, max(2, np.ceil(duration * fps) + 1)))
        rate = (frames - 1) / duration
        times = d.t_s[0] + np.arange(frames) / rate
        q = np.stack([np.interp(times, d.t_s, d.link_rad[:, j]) for j in range(5)], -1)
        anim = ma.Animation(default_framerate=rate)
        live = self.viz.viewer
        tool_T = forward_kinematics(q, d.tool, robot=d.arm)
        for k in range(frames):
            with anim.at_frame(self.vis, k) as frame:
                self.viz.viewer = frame
                self.viz.display(link_to_urdf(q[k]))
                frame["trajectory/tool_frame"].set_transform(tool_T[k])
        self.viz.viewer = live
        self.vis.set_animation(anim, play=True, repetitions=0)
        self.frame_t_s, self.frame_link_rad, self.frame_rate = times - d.t_s[0], q, rate
        return frames

    def readout(self) -> dict:
        """The page's readout, one entry per animation frame (one for a still scene): time from
        the start [s] and :func:`pose_readout` of the frame's link coordinates."""
        out = pose_readout(self.frame_link_rad, self.data.tool, robot=self.data.arm)
        out["t_s"] = self.frame_t_s
        out["t0_s"] = float(self.data.t_s[0])
        out["rate_hz"] = self.frame_rate
        return out


def pose_readout(theta_rad, tool: Tool, model=None, *, robot=None) -> dict:
    """What the readout shows at link coordinates Θ' (n, 5) or (5,) [rad]: the tool point
    ``position_m``, the ZYZ Euler angles ``euler_deg`` (Φ, Θ, Ψ), ``link_deg`` Θ'1..Θ'5,
    ``actuator_deg`` Θa1..Θa5, ``sigma_min`` of Pinocchio's 6x5 tool Jacobian and
    ``singular`` (the names of the singular states, a list per pose). ``model``: an
    :class:`~irb6_plan.pinocchio_model.IRb6Pinocchio` of ``tool`` to reuse (built if None).
    Arrays are (n, ...) for (n, 5) input and unbatched for (5,). ``robot``: the arm (default
    the IRb-6); for one with synchro positions (the IRp-6) also ``motor_rad``, the controller's
    motor positions [rad from the encoder index]."""
    robot = IRB6 if robot is None else robot
    th = np.asarray(theta_rad, dtype=float)
    one = th.ndim == 1
    th = th.reshape(-1, 5)
    T = forward_kinematics(th, tool, robot=robot)
    model = IRb6Pinocchio(tool, robot=robot) if model is None else model
    out = {
        "position_m": T[:, :3, 3],
        "rotation": T[:, :3, :3],
        "euler_deg": np.rad2deg(matrix_to_euler_zyz(T[:, :3, :3])),
        "link_deg": np.rad2deg(th),
        "actuator_deg": np.rad2deg(to_actuators(th, robot=robot)),
        "sigma_min": model.singularity(th).sigma_min,
        "singular": [SingularState.describe(int(f)) for f in np.atleast_1d(singular_states(th, robot=robot))],
    }
    if robot.synchro_rad is not None:  # an arm whose controller counts motor positions (the IRp-6)
        out["motor_rad"] = motor_positions(th, robot=robot)
    if one:
        out = {k: v[0] for k, v in out.items()}
    return out


def legend_text(scene: "Scene", colour: bool = False) -> str:
    """The scene's legend (:meth:`Scene.legend`) as lines of text, for the live viewer's terminal
    (meshcat's own page has no room for it): each row's colour as a hex code, or with ``colour``
    as a coloured block (ANSI 24-bit colour, for a terminal)."""
    lines = []
    for item in scene.legend():
        css = item["colour"]
        hexes = [css[i:i + 7] for i in range(len(css)) if css[i] == "#"][:2]
        if colour:
            mark = "".join(f"\x1b[38;2;{int(h[1:3], 16)};{int(h[3:5], 16)};{int(h[5:7], 16)}m██\x1b[0m" for h in hexes)
        else:
            mark = "..".join(hexes)
        lines.append(f"  {mark}  {item['label']}")
    return "\n".join(["legend:", *lines])


def format_readout(r: dict) -> str:
    """One pose of :func:`pose_readout` as lines of text (the teach pendant's readout)."""
    def row(values, fmt):  # + 0.0: no "-0.000"
        return ", ".join(format(float(np.round(v, 6)) + 0.0, fmt) for v in values)

    lines = [
        # a pose typed back at these decimals (1 µm, 1e-4°) is within IK's CONSTRAINT_TOL_M
        "tool point  x, y, z   = " + row(r["position_m"], "+.6f") + " m",
        "Euler ZYZ   Φ, Θ, Ψ   = " + row(r["euler_deg"], "+9.4f") + " deg",
        "link        Θ'1..Θ'5  = " + row(r["link_deg"], "+8.3f") + " deg",
        "actuator    Θa1..Θa5  = " + row(r["actuator_deg"], "+9.2f") + " deg",
        *(["motor       1..5      = " + row(r["motor_rad"], "+9.3f") + " rad from the encoder index"]
          if "motor_rad" in r else []),
        f"σ_min of the 6x5 tool Jacobian = {r['sigma_min']:.4f}",
        "singular states: " + (", ".join(r["singular"]) or "none"),
    ]
    return "\n".join(lines)


def _extent(points: np.ndarray) -> float:
    """Bounding-box diagonal [m] of points (k, 3)."""
    return float(np.linalg.norm(np.ptp(points, axis=0))) if len(points) else 0.0


def _marker_scale(path_m: np.ndarray) -> float:
    """Marker sizes relative to their full size: the path's extent over FULL_SIZE_PATH_M, in
    [0.08, 1], so that a 5 cm line's markers do not hide it in the path view."""
    return float(np.clip(_extent(path_m) / FULL_SIZE_PATH_M, 0.08, 1.0))


def _y_up(v) -> list[float]:
    """A world vector (x, y, z) in meshcat's y-up camera frame: (x, z, −y)."""
    return [float(v[0]), float(v[2]), float(-v[1])]


def arm_points(link_rad: np.ndarray, robot, poses: int = 3, per_link: int = 8) -> np.ndarray:
    """Points (k, 3) [m] along the arm's links (column, lower arm, upper arm, wrist to the
    flange) at ``poses`` of the rows of ``link_rad`` (n, 5) [rad] (first, middle, last): what
    may stand between a camera and the path."""
    th = np.asarray(link_rad, dtype=float).reshape(-1, 5)
    if not len(th):
        return np.zeros((0, 3))
    th = th[np.unique(np.linspace(0, len(th) - 1, poses).round().astype(int))]
    c, s = np.cos(th), np.sin(th)
    shoulder = np.stack([np.zeros(len(th)), np.zeros(len(th)), np.full(len(th), robot.l1)], -1)
    elbow = shoulder + robot.l2 * np.stack([c[:, 0] * c[:, 1], s[:, 0] * c[:, 1], -s[:, 1]], -1)
    wrist = elbow + robot.l3 * np.stack([c[:, 0] * c[:, 2], s[:, 0] * c[:, 2], -s[:, 2]], -1)
    flange = forward_kinematics(th, FLANGE, robot=robot)[:, :3, 3]
    u = np.linspace(0.0, 1.0, per_link)[:, None, None]
    chain = [np.zeros_like(shoulder), shoulder, elbow, wrist, flange]
    return np.concatenate([(a + u * (b - a)).reshape(-1, 3) for a, b in zip(chain[:-1], chain[1:], strict=True)])


def _occlusion(view: np.ndarray, centre: np.ndarray, distance: float, arm: np.ndarray) -> float:
    """How much of the arm (points ``arm``) is in the frame seen from ``centre + distance·view``:
    each point within the field of view weighs by how near the frame's middle it is and by how
    near the camera (a link near the camera fills the frame, behind the path or not), three
    times over where it stands in front of the path."""
    if not len(arm):
        return 0.0
    rel = arm - (centre + distance * view)
    depth = -rel @ view  # along the line of sight, from the camera
    seen = depth > 0.05 * distance
    off = np.linalg.norm(rel + depth[:, None] * view, axis=-1) / np.maximum(depth, 1e-9)
    half = np.tan(np.deg2rad(CAMERA_FOV_DEG) / 2)
    near = np.where(depth < distance, 3.0, 1.0)
    return float(np.sum(np.where(seen & (off < 1.2 * half), near, 0.0)))


def _path_view(centre: np.ndarray, distance: float, preferred: np.ndarray, longest, arm: np.ndarray) -> np.ndarray:
    """The path view's direction: ``preferred`` unless the arm stands in front of the path
    there; then the direction of least occlusion among azimuths every 15° and elevations of
    20°..70°, the nearest to ``preferred`` of equals (and square to the path where it can be)."""
    best, score = preferred, _occlusion(preferred, centre, distance, arm)
    if score == 0.0:
        return preferred
    for el in np.deg2rad([20.0, 35.0, 50.0, 70.0]):
        for az in np.deg2rad(np.arange(0.0, 360.0, 15.0)):
            v = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
            along = 0.0 if longest is None else abs(float(v @ longest))
            sc = _occlusion(v, centre, distance, arm) + 0.3 * along + 0.1 * (1.0 - float(v @ preferred))
            if v[2] < 0 or sc >= score:
                continue
            best, score = v, sc
    return best


def camera_views(path_m: np.ndarray, position_m: np.ndarray, arm_m: np.ndarray | None = None) -> dict:
    """Two camera views, each (centre [m], camera offset from it [m], world frame):

    ``"path"`` looks at the centre of the path's bounding box from a distance that puts its
    bounding sphere in PATH_FILL of the frame's height, from outside the arm (away from the
    column) and 30° above, turned square to the path's longest direction, so that the arm
    stands behind the path rather than in front of it; where points of the arm's links
    (``arm_m``, :func:`arm_points`) would still stand in front of it there, from the direction
    where the fewest do (:func:`_path_view`);
    ``"arm"`` frames the column and the task from the side of the arm's plane, the whole arm.
    """
    pts = path_m if len(path_m) else position_m
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.01)
    distance = radius / (PATH_FILL * np.tan(np.deg2rad(CAMERA_FOV_DEG) / 2))
    outward = np.array([centre[0], centre[1], 0.0])
    outward = outward / np.linalg.norm(outward) if np.linalg.norm(outward) > 1e-6 else np.array([1.0, 0.0, 0.0])
    view = np.cos(np.deg2rad(30.0)) * outward + np.array([0.0, 0.0, np.sin(np.deg2rad(30.0))])
    centred = pts - centre
    longest = None
    if len(pts) >= 2 and np.linalg.norm(centred) > 0:
        longest = np.linalg.svd(centred, full_matrices=False)[2][0]
        square = view - (view @ longest) * longest  # look across the path, not along it
        if np.linalg.norm(square) > 0.3:
            view = square
    view = view / np.linalg.norm(view)
    if arm_m is not None:
        view = _path_view(centre, distance, view, longest, arm_m)
    task = position_m.mean(axis=0)
    arm_lo = np.minimum(np.minimum(position_m.min(axis=0), 0.0), [0.0, 0.0, COLUMN_TOP_M])
    arm_hi = np.maximum(np.maximum(position_m.max(axis=0), 0.0), [0.0, 0.0, COLUMN_TOP_M])
    arm_centre = 0.5 * (arm_lo + arm_hi)
    arm_radius = 0.5 * float(np.linalg.norm(arm_hi - arm_lo))
    side = np.arctan2(task[1], task[0]) - 0.5 * np.pi
    arm_view = np.array([np.cos(side), np.sin(side), 0.45])
    arm_view = arm_view / np.linalg.norm(arm_view)
    arm_distance = arm_radius / (0.85 * np.tan(np.deg2rad(CAMERA_FOV_DEG) / 2))
    return {"path": (centre, distance * view), "arm": (arm_centre, arm_distance * arm_view)}


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _align(axis: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) taking the unit ``axis`` onto the unit direction ``d``
    (Rodrigues: I + [v]× + [v]×²/(1 + c), v = axis × d, c = axis·d; a half turn about a
    perpendicular axis where d = −axis)."""
    v = np.cross(axis, d)
    c = float(axis @ d)
    if c < -1 + 1e-12:
        perp = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _cylinder_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose of a meshcat cylinder (axis along y, centred) from a to b."""
    T = np.eye(4)
    T[:3, :3] = _align(np.array([0.0, 1.0, 0.0]), (b - a) / np.linalg.norm(b - a))
    T[:3, 3] = 0.5 * (a + b)
    return T


def _page_data(scene: Scene) -> dict:
    """What the page's overlays need, as JSON-ready values: the camera views (centre and
    offset in meshcat's frames), the initial view, the legend and the per-frame readout."""
    r = scene.readout()
    views = {name: {"shift": _translation(-np.asarray(c)).T.flatten().tolist(), "position": _y_up(o)}
             for name, (c, o) in scene.views.items()}

    def rows(a, digits):
        return np.round(np.asarray(a, dtype=float), digits).tolist()

    readout = {"rate_hz": r["rate_hz"], "t0_s": r["t0_s"], "t_s": rows(r["t_s"], 6),
               "position_m": rows(r["position_m"], 6), "link_deg": rows(r["link_deg"], 4),
               "actuator_deg": rows(r["actuator_deg"], 3), "sigma_min": rows(r["sigma_min"], 6),
               "singular": [", ".join(s) for s in r["singular"]]}
    if "motor_rad" in r:
        readout["motor_rad"] = rows(r["motor_rad"], 4)
    arm = scene.data.arm
    return {"arm": f"{arm.name}: {arm.title}", "views": views, "view": scene.view,
            "shifted": [n.strip("/") for n in VIEW_SHIFTED],
            "legend": scene.legend(), "readout": readout}


_PAGE_CSS = """
body { margin: 0; font-family: system-ui, sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
.irb6-panel { position: absolute; background: rgba(255, 255, 255, 0.86); color: #111; border-radius: 4px;
  padding: 6px 9px; font-size: 12px; line-height: 1.35; box-shadow: 0 1px 4px rgba(0, 0, 0, 0.3); }
#irb6-readout { top: 8px; left: 8px; font-family: ui-monospace, monospace; white-space: pre; }
#irb6-legend { bottom: 8px; left: 8px; }
#irb6-legend .row { display: flex; align-items: center; gap: 6px; }
#irb6-legend .swatch { width: 18px; height: 10px; flex: none; }
#irb6-legend button { margin: 4px 4px 0 0; font-size: 12px; }
"""

_PAGE_JS = r"""
(function () {
  var page = IRB6_PAGE, r = page.readout;
  function setView(name) {
    var v = page.views[name];
    page.shifted.forEach(function (node) { viewer.set_transform([node], v.shift); });
    viewer.set_transform(["Cameras", "default"], [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    viewer.camera.position.set(v.position[0], v.position[1], v.position[2]);
    viewer.controls.target.set(0, 0, 0);
    viewer.controls.update();
    viewer.set_dirty();
    document.body.setAttribute("data-view", name);
  }
  window.irb6SetView = setView;
  var legend = document.getElementById("irb6-legend");
  var html = "<div><b>arm</b> " + page.arm + "</div><b>legend</b>";
  page.legend.forEach(function (item) {
    var sw = item.shape === "dot" ? "border-radius: 50%; width: 10px; margin: 0 4px;" :
             item.shape === "line" ? "height: 2px;" : item.shape === "band" ? "opacity: 0.6;" :
             item.shape === "gradient" ? "width: 36px;" :
             "background: linear-gradient(90deg, #d62728 33%, #2ca02c 33% 66%, #1f77b4 66%) !important;";
    html += '<div class="row"><span class="swatch" style="background: ' + item.colour + "; " + sw +
            '"></span>' + item.label + "</div>";
  });
  html += '<div><button id="irb6-path" title="key P">frame the path [P]</button>' +
          '<button id="irb6-arm" title="key A">whole arm [A]</button></div>';
  legend.innerHTML = html;
  document.getElementById("irb6-path").onclick = function () { setView("path"); };
  document.getElementById("irb6-arm").onclick = function () { setView("arm"); };
  document.addEventListener("keydown", function (e) {
    if (e.target && e.target.tagName === "INPUT") return;
    if (e.key === "a" || e.key === "A") setView("arm");
    if (e.key === "p" || e.key === "P") setView("path");
  });
  var start = location.hash.replace("#", "");
  setView(page.views[start] ? start : page.view);
  function f(v, d, w) { var s = v.toFixed(d); while (s.length < w) s = " " + s; return s; }
  var out = document.getElementById("irb6-readout"), shown = -1, updates = 0;
  function show(k) {
    var p = r.position_m[k];
    out.textContent =
      "t      " + f(r.t0_s + r.t_s[k], 3, 8) + " s   (frame " + (k + 1) + " of " + r.t_s.length + ")\n" +
      "x y z  " + p.map(function (v) { return f(v, 4, 8); }).join(" ") + " m\n" +
      "Θ'1..5 " + r.link_deg[k].map(function (v) { return f(v, 2, 8); }).join(" ") + " deg\n" +
      "Θa1..5 " + r.actuator_deg[k].map(function (v) { return f(v, 1, 9); }).join(" ") + " deg\n" +
      (r.motor_rad ? "motor  " + r.motor_rad[k].map(function (v) { return f(v, 2, 9); }).join(" ") +
                     " rad from the encoder index\n" : "") +
      "σ_min  " + f(r.sigma_min[k], 4, 8) + "   singular: " + (r.singular[k] || "none");
    out.setAttribute("data-frame", k);
    out.setAttribute("data-shown", ++updates);
    shown = k;
  }
  // meshcat's animator: its actions' time is the clip time [s], playing or scrubbed (its time
  // slider calls seek); the row shown is the frame nearest to it.
  function update() {
    var a = viewer.animator, t = 0;
    if (a && a.actions.length) t = a.actions.reduce(function (m, x) { return Math.max(m, x.time); }, 0);
    var k = r.rate_hz > 0 ? Math.round(t * r.rate_hz) : 0;
    k = Math.max(0, Math.min(r.t_s.length - 1, k));
    if (k !== shown) show(k);
    return k;
  }
  window.irb6Readout = update;
  function tick() { update(); requestAnimationFrame(tick); }
  show(0);
  tick();
})();
"""


# ----------------------------------------------------------------------------- the workcell

OBSTACLE_COLOUR = 0x9AA5B1
"""Obstacles are a translucent blue-grey: no marker's colour (the MFPs are red), nor the arm's."""
CLEARANCE_SCALE_M = 0.1
"""Fulcrums are coloured from magenta (at the clearance) to cyan (this much [m] beyond it)."""
CLEARANCE_NEAR_RGB = (0.85, 0.0, 0.75)
"""Magenta: a fulcrum at the required clearance or nearer (not the MFPs' red)."""
CLEARANCE_FAR_RGB = (0.0, 0.75, 0.85)
"""Cyan: :data:`CLEARANCE_SCALE_M` or more beyond it (not the AIFPs' green)."""


def clearance_colours(clearance_m: np.ndarray, required_m: float = 0.0) -> np.ndarray:
    """RGB colours (3, n) in [0, 1]: :data:`CLEARANCE_NEAR_RGB` at or below ``required_m`` [m],
    :data:`CLEARANCE_FAR_RGB` ``CLEARANCE_SCALE_M`` beyond it and further, linearly between
    (a NaN clearance: grey)."""
    d = np.asarray(clearance_m, dtype=float)
    u = np.clip((d - required_m) / CLEARANCE_SCALE_M, 0.0, 1.0)
    near, far = np.asarray(CLEARANCE_NEAR_RGB)[:, None], np.asarray(CLEARANCE_FAR_RGB)[:, None]
    rgb = near * (1 - u) + far * u
    rgb[:, ~np.isfinite(d)] = 0.5
    return rgb


def _css(rgb) -> str:
    return "#" + "".join(f"{round(255 * v):02x}" for v in rgb)


def workcell_legend(data: "SceneData") -> list[dict]:
    """The legend's rows of the workcell (those drawn): obstacles, the workpiece frame and the
    clearance colours with their scale [m]."""
    task, items = data.task, []
    if task is None:
        return items
    if getattr(task, "obstacles", ()):
        items.append({"label": "obstacle (translucent)", "colour": f"#{OBSTACLE_COLOUR:06x}", "shape": "band"})
    if getattr(task, "frame", None) is not None:
        items.append({"label": "workpiece frame: x red, y green, z blue", "colour": "#d62728", "shape": "triad"})
    c = data.clearance_m
    if c is not None and np.isfinite(c).any():
        req = task.generation.clearance_m
        items.append({"label": f"clearance to the obstacles: {req:g} m or less … {req + CLEARANCE_SCALE_M:g} m or more",
                      "colour": f"linear-gradient(90deg, {_css(CLEARANCE_NEAR_RGB)}, {_css(CLEARANCE_FAR_RGB)})",
                      "shape": "gradient"})
    return items


def draw_workcell(vis, data: SceneData) -> None:
    """Draw the task's obstacles (translucent blue-grey), its workpiece frame (a triad) and, where the
    clearances are known, the fulcrums coloured by clearance (``trajectory/clearance``)."""
    task = data.task
    if task is None:
        return
    import meshcat.geometry as g  # meshcat: slow to import, only the viewer needs it

    root = vis["workcell"]
    mat = g.MeshLambertMaterial(color=OBSTACLE_COLOUR, opacity=0.5, transparent=True)
    for ob in getattr(task, "obstacles", ()):
        T = obstacle_matrix(ob, task.frame)
        if ob.shape == "box":
            shape = g.Box(list(ob.size_m))
        elif ob.shape == "sphere":
            shape = g.Sphere(ob.radius_m)
        else:  # meshcat's cylinder is along its y axis, coal's (and the task's) along z
            shape = g.Cylinder(ob.length_m, ob.radius_m)
            T = T @ np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
        node = root[f"obstacles/{ob.name}"]
        node.set_object(shape, mat)
        node.set_transform(T)
    if getattr(task, "frame", None) is not None:
        root["workpiece_frame"].set_object(g.triad(0.15))
        root["workpiece_frame"].set_transform(frame_matrix(task.frame.position_m, task.frame.rpy_deg))
    c = data.clearance_m
    if c is not None and np.isfinite(c).any():
        colours = clearance_colours(c, task.generation.clearance_m).astype(np.float32)
        vis["trajectory/clearance"].set_object(g.Points(
            g.PointsGeometry(data.position_m.T.astype(np.float32), color=colours), g.PointsMaterial(size=0.008)))


def script_json(value) -> str:
    """``value`` as a JavaScript literal that is safe inside an HTML ``<script>`` element: JSON
    with ``<``, ``>`` and ``&`` (and the line separators JavaScript ends a line at) written as
    ``\\u`` escapes, so that no text from a file (a path, an obstacle's name) can close the
    element or open a comment."""
    text = json.dumps(value, ensure_ascii=False)
    for ch in ("<", ">", "&", "\u2028", "\u2029"):
        text = text.replace(ch, f"\\u{ord(ch):04x}")
    return text


def scene_html(scene: Scene, title: str = "irb6_plan") -> str:
    """One self-contained HTML file: meshcat's viewer script inlined, then every recorded
    command replayed in order (no server, no network); then the overlays: the legend with the
    camera buttons (keys P and A; ``#arm`` in the address opens the whole-arm view) and the
    readout, which follows meshcat's animation clock to the frame shown."""
    if scene.window is None:
        raise ValueError("scene_html needs a recorded scene (Scene(data) without a viewer)")
    js = (Path(str(resources.files("meshcat"))) / "viewer" / "dist" / "main.min.js").read_text()
    cmds = script_json([base64.b64encode(c).decode("ascii") for c in scene.window.commands])
    page = script_json(_page_data(scene))
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{html_lib.escape(printable(title))}</title>
<style>{_PAGE_CSS}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="irb6-readout" class="irb6-panel"></div>
<div id="irb6-legend" class="irb6-panel"></div>
<script>{js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = {cmds};
for (var i = 0; i < commands.length; i++) {{
  var bin = atob(commands[i]);
  var buf = new Uint8Array(bin.length);
  for (var j = 0; j < bin.length; j++) buf[j] = bin.charCodeAt(j);
  viewer.handle_command_bytearray(buf);
}}
document.title = {script_json(title)} + " (" + commands.length + " commands)";
</script>
<script>
var IRB6_PAGE = {page};
{_PAGE_JS}
</script>
</body>
</html>
"""


def write_html(data: SceneData, path: str | Path, *, title: str = "irb6_plan", animate: bool = True) -> Path:
    """Record the scene of ``data`` (animated unless ``animate`` is False) and write it as one
    HTML file (atomically)."""
    scene = Scene(data)
    if animate:
        scene.animate()
    return atomic_write_text(path, scene_html(scene, title))
