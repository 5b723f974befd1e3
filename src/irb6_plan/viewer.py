"""The meshcat face: the IRb-6 through Pinocchio's MeshcatVisualizer, the ideal path, the tube,
the fulcrums and the tool frame, animated in real time; live in a browser or as one
self-contained HTML file that opens offline.

meshcat and Pinocchio's visualizer are imported here only. Offline scenes are recorded by
:class:`RecordingWindow` (it stands in for meshcat's server connection and keeps every
command) and replayed in order by the HTML file, with meshcat's own viewer script inlined.
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .kinematics import Tool, forward_kinematics
from .urdf import link_to_urdf, urdf_path

__all__ = ["RecordingWindow", "Scene", "SceneData", "scene_html", "write_html"]

COLOURS = {"MFP": 0xD62728, "AFP": 0x1F77B4, "AIFP": 0x2CA02C, "SETPOINT": 0x9467BD, "path": 0x222222,
           "tube": 0xF5C518}
MIN_DRAWN_TUBE_RADIUS_M = 0.004
"""The tube is drawn at least this thick [m] (scaled up from DP/2 so that it can be seen)."""
MAX_TUBE_PIECES = 400
MAX_FRAMES = 900


class RecordingWindow:
    """A stand-in for meshcat's ViewerWindow that records every command instead of sending it."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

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

    @classmethod
    def from_trajectory(cls, traj) -> "SceneData":
        from .paths import SegmentPath

        task = traj.task
        mfp = traj.position_m[traj.kind == "MFP"]
        pieces = [SegmentPath(s.shape, mfp[i], mfp[i + 1]).point(np.linspace(0, 1, 64))
                  for i, s in enumerate(task.segments)]
        return cls(traj.kind, traj.t_s, traj.position_m, traj.link_rad, task.tool,
                   task.generation.dp_m, np.vstack(pieces), task, getattr(traj, "clearance_m", None))

    @classmethod
    def from_csv(cls, path: str | Path, dp_m: float | None = None) -> "SceneData":
        """From a trajectory CSV. The tool is recovered from the rows (O6 = p5 + R5·(l6, 0, λ6));
        the ideal path is drawn through the MFPs and AFPs, which lie on it."""
        from .trajectory import read_csv

        cols = read_csv(path)
        pos, link, tool = _rows_and_tool(cols)
        on_path = cols["kind"] != "AIFP"
        return cls(cols["kind"], cols["t_s"], pos, link, tool, dp_m, pos[on_path])

    @classmethod
    def from_setpoints(cls, path: str | Path, dp_m: float | None = None) -> "SceneData":
        """From a setpoint CSV of ``irb6-plan servo``: every servo sample, animated at its own
        times (a Θ'5 window jump then takes as long as the motors need for it); the setpoints'
        tool points are the path drawn."""
        from .trajectory import read_csv

        cols = read_csv(path)
        pos, link, tool = _rows_and_tool(cols)
        return cls(np.full(len(pos), "SETPOINT"), cols["t_s"], pos, link, tool, dp_m, pos)

    def with_pose(self, theta_rad) -> "SceneData":
        """This scene's path, tube and markers, with the arm shown at one pose Θ' (5,) [rad]
        (a first row of kind "POSE", which draws no marker; for a static scene)."""
        from dataclasses import replace

        th = np.asarray(theta_rad, dtype=float).reshape(1, 5)
        p = forward_kinematics(th, self.tool)[:, :3, 3]
        return replace(self, kind=np.concatenate([["POSE"], self.kind]), t_s=np.concatenate([[self.t_s[0]], self.t_s]),
                       position_m=np.vstack([p, self.position_m]), link_rad=np.vstack([th, self.link_rad]))

    @classmethod
    def single_pose(cls, theta_rad, tool: Tool = Tool()) -> "SceneData":
        th = np.asarray(theta_rad, dtype=float).reshape(1, 5)
        p = forward_kinematics(th, tool)[:, :3, 3]
        return cls(np.array(["MFP"]), np.zeros(1), p, th, tool, None, p)


class Scene:
    """A meshcat scene of the IRb-6 and a trajectory, on a live server or recorded."""

    def __init__(self, data: SceneData, viewer=None) -> None:
        import meshcat
        import pinocchio as pin
        from pinocchio.visualize import MeshcatVisualizer

        self.data = data
        self.window = None
        if viewer is None:
            self.window = RecordingWindow()
            viewer = meshcat.Visualizer(window=self.window)
        self.vis = viewer
        model, collision, visual = pin.buildModelsFromUrdf(str(urdf_path()))
        self._add_tool_visual(pin, model, visual, data.tool)
        self.model = model
        self.viz = MeshcatVisualizer(model, collision, visual)
        self.viz.initViewer(viewer=viewer)
        self.viz.loadViewerModel(rootNodeName="irb6")
        self.viz.display(link_to_urdf(data.link_rad[0]))
        self.tube_scale = 1.0
        self._draw_static()
        draw_workcell(self.vis, data)
        self._set_camera()

    @staticmethod
    def _add_tool_visual(pin, model, visual, tool: Tool) -> None:
        """A thin cylinder from the flange to the tool point, so the tool can be seen."""
        length = float(np.hypot(tool.l6, tool.lambda6))
        if length <= 0:
            return
        import coal

        flange = model.getFrameId("flange")
        fr = model.frames[flange]
        rot = _align(np.array([0.0, 0.0, 1.0]), np.array([tool.l6, 0.0, tool.lambda6]) / length)
        placement = fr.placement * pin.SE3(rot, 0.5 * np.array([tool.l6, 0.0, tool.lambda6]))
        geom = pin.GeometryObject("tool", fr.parentJoint, placement, coal.Cylinder(0.008, length))
        geom.meshColor = np.array([0.1, 0.1, 0.1, 1.0])
        visual.addGeometryObject(geom)

    def _draw_static(self) -> None:
        import meshcat.geometry as g

        d = self.data
        root = self.vis["trajectory"]
        if len(d.path_m) >= 2:
            root["ideal_path"].set_object(g.Line(g.PointsGeometry(d.path_m.T.astype(np.float32)),
                                                 g.LineBasicMaterial(color=COLOURS["path"], linewidth=2)))
        for kind, size in (("SETPOINT", 0.003), ("AIFP", 0.004), ("AFP", 0.007), ("MFP", 0.02)):
            sel = d.kind == kind
            if sel.any():
                pts = d.position_m[sel].T.astype(np.float32)
                root[f"{kind}s"].set_object(g.Points(g.PointsGeometry(pts, color=None),
                                                     g.PointsMaterial(size=size, color=COLOURS[kind])))
        for k, p in enumerate(d.position_m[d.kind == "MFP"]):
            root[f"MFP_spheres/{k}"].set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=COLOURS["MFP"]))
            T = np.eye(4)
            T[:3, 3] = p
            root[f"MFP_spheres/{k}"].set_transform(T)
        if d.dp_m is not None and len(d.path_m) >= 2:
            radius = d.dp_m / 2
            self.tube_scale = max(1.0, MIN_DRAWN_TUBE_RADIUS_M / radius)
            pts = d.path_m
            step = max(1, int(np.ceil((len(pts) - 1) / MAX_TUBE_PIECES)))
            pts = np.vstack([pts[::step], pts[-1:]])
            mat = g.MeshLambertMaterial(color=COLOURS["tube"], opacity=0.35, transparent=True)
            for k in range(len(pts) - 1):
                a, b = pts[k], pts[k + 1]
                length = float(np.linalg.norm(b - a))
                if length < 1e-9:
                    continue
                node = root[f"tube/{k}"]
                node.set_object(g.Cylinder(length, radius * self.tube_scale), mat)
                node.set_transform(_cylinder_pose(a, b))
        root["tool_frame"].set_object(g.triad(0.12))
        root["tool_frame"].set_transform(forward_kinematics(d.link_rad[0], d.tool))

    def _set_camera(self) -> None:
        """Look at the middle between the column and the task from the side of the arm's
        plane (90° from the task's azimuth), 1.2 m above it. meshcat's camera offset is given
        as (x, z, −y) in its y-up frame."""
        task = self.data.position_m.mean(axis=0)
        centre = 0.5 * (task + np.array([0.0, 0.0, 0.6]))
        side = np.arctan2(task[1], task[0]) - 0.5 * np.pi
        dx, dy = 2.5 * np.cos(side), 2.5 * np.sin(side)
        self.vis["/Cameras/default"].set_transform(_translation(centre))
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [float(dx), 1.2, float(-dy)])

    def animate(self, fps: int = 30) -> int:
        """Record the trajectory as a meshcat animation in real time (play, scrub, loop with
        meshcat's controls). Returns the number of frames."""
        import meshcat.animation as ma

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
        tool_T = forward_kinematics(q, d.tool)
        for k in range(frames):
            with anim.at_frame(self.vis, k) as frame:
                self.viz.viewer = frame
                self.viz.display(link_to_urdf(q[k]))
                frame["trajectory/tool_frame"].set_transform(tool_T[k])
        self.viz.viewer = live
        self.vis.set_animation(anim, play=True, repetitions=0)
        return frames


def _rows_and_tool(cols: dict):
    """Tool points (n, 3) [m] and link coordinates (n, 5) [rad] of CSV columns, and the tool
    recovered from them (O6 = p5 + R5·(l6, 0, λ6), the median over the rows)."""
    from .kinematics import flange_position_and_rotation

    pos = np.stack([cols["x_m"], cols["y_m"], cols["z_m"]], -1)
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    p5, r5 = flange_position_and_rotation(link)
    local = np.einsum("nji,nj->ni", r5, pos - p5)
    return pos, link, Tool(float(np.median(local[:, 0])), float(np.median(local[:, 2])))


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


# ----------------------------------------------------------------------------- the workcell

OBSTACLE_COLOUR = 0xB03030
CLEARANCE_SCALE_M = 0.1
"""Fulcrums are coloured from red (at the clearance) to green (this much [m] beyond it)."""


def clearance_colours(clearance_m: np.ndarray, required_m: float = 0.0) -> np.ndarray:
    """RGB colours (3, n) in [0, 1]: red at or below ``required_m`` [m], yellow half way, green
    ``CLEARANCE_SCALE_M`` beyond it and further (a NaN clearance: grey)."""
    d = np.asarray(clearance_m, dtype=float)
    u = np.clip((d - required_m) / CLEARANCE_SCALE_M, 0.0, 1.0)
    rgb = np.stack([np.clip(2 * (1 - u), 0, 1), np.clip(2 * u, 0, 1), np.zeros_like(u)])
    rgb[:, ~np.isfinite(d)] = 0.5
    return rgb


def draw_workcell(vis, data: SceneData) -> None:
    """Draw the task's obstacles (translucent red), its workpiece frame (a triad) and, where the
    clearances are known, the fulcrums coloured by clearance (``trajectory/clearance``)."""
    task = data.task
    if task is None:
        return
    import meshcat.geometry as g

    from .workcell import frame_matrix, obstacle_matrix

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


def scene_html(scene: Scene, title: str = "irb6_plan") -> str:
    """One self-contained HTML file: meshcat's viewer script inlined, then every recorded
    command replayed in order (no server, no network)."""
    from importlib import resources

    if scene.window is None:
        raise ValueError("scene_html needs a recorded scene (Scene(data) without a viewer)")
    js = (Path(str(resources.files("meshcat"))) / "viewer" / "dist" / "main.min.js").read_text()
    cmds = json.dumps([base64.b64encode(c).decode("ascii") for c in scene.window.commands])
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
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
document.title = {json.dumps(title)} + " (" + commands.length + " commands)";
</script>
</body>
</html>
"""


def write_html(data: SceneData, path: str | Path, *, title: str = "irb6_plan", animate: bool = True) -> Path:
    """Record the scene of ``data`` (animated unless ``animate`` is False) and write it as one
    HTML file (atomically)."""
    from .trajectory import atomic_write_text

    scene = Scene(data)
    if animate:
        scene.animate()
    return atomic_write_text(path, scene_html(scene, title))
