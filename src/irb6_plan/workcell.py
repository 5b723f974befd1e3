"""The workcell: the arm's collision geometry and the tool (a Pinocchio GeometryModel), the
obstacles (fixed coal shapes beside it) and the workpiece frame (docs/workcell.md).

:class:`Workcell` answers, per configuration and batched over fulcrums, the smallest distance
[m] of any moving link or the tool to any obstacle, and of the tool to the arm (the links not
adjacent to it), and which pair is nearest. :func:`check_motion` certifies the motion between
neighbouring fulcrums (linear in actuator coordinates) with the displacement bound

    |x(b) − x(a)| ≤ Σ_i R_i·|Θ'_i(b) − Θ'_i(a)|

for every point x of the arm and the tool, each R_i [m/rad] a bound on |∂x/∂Θ'_i| over the
whole geometry and every configuration (:func:`displacement_radii`; derived in
docs/workcell.md). Pinocchio and coal are imported only when a :class:`Workcell` is built.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass

import numpy as np

from . import params
from .actuators import from_actuators, to_actuators
from .errors import TaskError
from .rotations import euler_zyz_to_matrix, matrix_to_euler_zyz
from .task import DefinedOrientation, MainFulcrum, Obstacle, Task, WorkpieceFrame
from .urdf import link_to_urdf, urdf_path

__all__ = [
    "ARM_BODIES",
    "MAX_HALVINGS",
    "MotionCheck",
    "Distances",
    "Workcell",
    "check_motion",
    "displacement_radii",
    "frame_matrix",
    "fulcrums_in_base",
    "fulcrums_in_frames",
    "rpy_matrix",
    "shape_distance",
]

ARM_BODIES = ("link1", "link2", "link3", "link4", "link5", "flange")
"""The moving links whose collision primitives are checked against the obstacles (the base
stands on the floor and does not move: it is not checked)."""
TOOL_ARM_BODIES = ("base", "link1", "link2", "link3")
"""The links the tool is checked against (not link4, link5, the flange: it is fixed to them)."""
BROAD_PHASE_SLACK_M = 1e-4
"""Margin [m] of the broad phase of the obstacle distances: a pair is computed unless its
bounding spheres are further apart than the nearest pair's centres plus this (coal's distances
are good to far less, so no pair that coal would find nearest is skipped)."""
GJK_TOLERANCE_M = 1e-10
"""Convergence tolerance of coal's GJK for every distance here (obstacles, tool–arm,
:func:`shape_distance`). Coal's default, 1e-6, leaves distances up to about 1e-6 m too large
(measured against exact distances on examples/workcell_table.toml: 9.5e-7 m), more than the
1e-9 m to which the outputs are promised; at 1e-10 they are within 1e-10 m, at no measurable
cost. GJK starts from coal's default guess, not the previous configuration's result, so a
distance does not depend on what was computed before it."""
MAX_HALVINGS = 40
"""How often an interval between fulcrums may be halved before its clearance counts as not
certified [count]."""


# ----------------------------------------------------------------------------- frames


def rpy_matrix(rpy_rad) -> np.ndarray:
    """Rotation (3, 3) of roll, pitch, yaw [rad] as URDF has it: Rz(yaw)·Ry(pitch)·Rx(roll)."""
    r, p, y = (float(v) for v in rpy_rad)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def frame_matrix(position_m, rpy_deg) -> np.ndarray:
    """Homogeneous matrix (4, 4) of a position [m] and roll, pitch, yaw [deg]."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(np.deg2rad(rpy_deg))
    T[:3, 3] = position_m
    return T


def fulcrums_in_base(task: Task, frame: WorkpieceFrame | None = None) -> tuple[MainFulcrum, ...]:
    """The task's MFPs in the base frame: each position p_W and Cartesian orientation R_W given
    in the workpiece frame {W} becomes p = R_Wb·p_W + t_Wb and R = R_Wb·R_W (``frame``: the
    task's own ``[frame]`` unless given). Orientations in the cylindrical or spherical frames of
    Figure 1 and nondefined ones are the robot's (they follow the position about the column
    axis): only their position moves. Φ = "auto" takes the hint of the base-frame azimuth."""
    frame = task.frame if frame is None else frame
    if frame is None:
        return task.fulcrums
    out = fulcrums_in_frames(task, [frame])[0]
    if isinstance(out, TaskError):
        raise out
    return out


def fulcrums_in_frames(task: Task, frames) -> list:
    """:func:`fulcrums_in_base` at each workpiece frame of ``frames``, the conversions of all
    of them in one batch (a placement study's block): per frame the MFPs in the base frame, or
    the :class:`TaskError` of the first one that frame places out of bounds."""
    T = np.stack([frame_matrix(f.position_m, f.rpy_deg) for f in frames])  # (frames, 4, 4)
    fulcrums = task.fulcrums
    p = np.swapaxes(T[:, :3, :3] @ np.array([f.position_m for f in fulcrums]).reshape(-1, 3).T, 1, 2) \
        + T[:, None, :3, 3]  # (frames, n, 3)
    cart = [i for i, f in enumerate(fulcrums)
            if isinstance(f.orientation, DefinedOrientation) and f.orientation.frame == "cartesian"]
    e_base = {}
    if cart:
        e = np.deg2rad(np.array([fulcrums[i].orientation.euler_deg for i in cart]))  # (k, 3)
        yaw = np.array([math.atan2(t[1, 0], t[0, 0]) for t in T])
        ref = e[None] + np.stack([yaw, np.zeros_like(yaw), np.zeros_like(yaw)], -1)[:, None]
        euler = np.rad2deg(matrix_to_euler_zyz(T[:, None, :3, :3] @ euler_zyz_to_matrix(e)[None], reference=ref))
        e_base = {i: euler[:, k] for k, i in enumerate(cart)}
    return [_placed_fulcrums(task, frame, p[k], {i: v[k] for i, v in e_base.items()})
            for k, frame in enumerate(frames)]


def _placed_fulcrums(task: Task, frame: WorkpieceFrame, p: np.ndarray, e_base: dict):
    """The MFPs at base-frame positions ``p`` (n, 3) [m] with the Euler angles ``e_base[i]``
    [deg] of the Cartesian ones, or the TaskError of the first out of bounds."""
    out = []
    for i, f in enumerate(task.fulcrums):
        o = f.orientation
        if i in e_base:
            e = e_base[i].copy()
            if o.phi_auto:
                e[0] = math.degrees(math.atan2(p[i, 1], p[i, 0]))
            o = DefinedOrientation(tuple(float(v) for v in e), "cartesian", o.phi_auto)
        try:
            out.append(MainFulcrum(tuple(float(v) for v in p[i]), f.time_s, o))
        except TaskError as exc:  # the frame placed it out of bounds: name the file and both keys
            return TaskError(f"placed by [frame] (position {list(frame.position_m)} m, rpy_deg "
                             f"{list(frame.rpy_deg)}), it is at {[float(v) for v in p[i]]} m in the base frame: "
                             f"{exc.reason}", file=str(task.source), key=f"fulcrum[{i}].position",
                             value=list(f.position_m))
    return tuple(out)


def obstacle_matrix(ob: Obstacle, frame: WorkpieceFrame | None) -> np.ndarray:
    """The obstacle's pose (4, 4) in the base frame (through the workpiece frame if attached)."""
    T = frame_matrix(ob.position_m, ob.rpy_deg)
    if ob.attached == "workpiece" and frame is not None:
        T = frame_matrix(frame.position_m, frame.rpy_deg) @ T
    return T


# ----------------------------------------------------------------------------- the bound


def _bounding_sphere(shape: str, dims: tuple[float, ...]) -> float:
    """Radius [m] of the sphere about a primitive's centre that holds it."""
    if shape == "box":
        return 0.5 * math.sqrt(sum(d * d for d in dims))
    if shape == "cylinder":
        r, length = dims
        return math.hypot(r, 0.5 * length)
    return float(dims[0])


def displacement_radii(pieces: dict[str, list[tuple[np.ndarray, float]]], l2: float = params.IRB6.l2,
                       l3: float = params.IRB6.l3) -> np.ndarray:
    """R_i [m/rad] (5,): for every point x of the arm's and the tool's collision geometry and
    every configuration, |∂x/∂Θ'_i| ≤ R_i (docs/workcell.md, "The certified bound").

    ``pieces[body]`` lists (centre, radius) bounding spheres of the body's primitives, the centre
    in the frame of the body's joint (a point on that joint's axis at the origin). Θ' are
    absolute angles: Θ'1 turns everything about the column axis; Θ'2 turns link2 about the
    shoulder and, through the parallelograms, only translates the links beyond it, by l2 per
    radian; Θ'3 likewise turns link3 and translates the wrist by l3 per radian; Θ'4 turns the
    wrist (link4, link5, flange, tool) about the tilt axis; Θ'5 turns link5, the flange and the
    tool about the roll axis. A point's speed about an axis is at most its distance from any
    point of the axis.
    """

    def reach(body: str) -> float:
        return max((float(np.linalg.norm(c)) + r for c, r in pieces.get(body, [])), default=0.0)

    def off_roll(body: str) -> float:  # distance from the roll axis (x of joint 5's frame)
        return max((float(math.hypot(c[1], c[2])) + r for c, r in pieces.get(body, [])), default=0.0)

    wrist = max(reach(b) for b in ("link4", "link5", "flange", "tool"))
    r1 = max(reach("link1"), reach("link2"), l2 + reach("link3"), l2 + l3 + wrist)
    r2 = max(reach("link2"), l2)
    r3 = max(reach("link3"), l3)
    r4 = wrist
    r5 = max(off_roll(b) for b in ("link5", "flange", "tool"))
    return np.array([r1, r2, r3, r4, r5])


# ----------------------------------------------------------------------------- the workcell


@dataclass(frozen=True)
class Distances:
    """Per configuration (n,): the smallest distance [m] of a moving link or the tool to an
    obstacle (``obstacle_m``; +inf without obstacles) and its pair (``obstacle_pair``, an index
    into :attr:`Workcell.obstacle_pairs`), and the smallest distance of the tool to the arm
    (``tool_arm_m``; +inf without a tool) and its pair (into :attr:`Workcell.tool_arm_pairs`).
    A negative distance is a penetration depth (coal's signed distance)."""

    obstacle_m: np.ndarray
    obstacle_pair: np.ndarray
    tool_arm_m: np.ndarray
    tool_arm_pair: np.ndarray


class Workcell:
    """The arm's collision primitives (from the URDF) and the task's tool as a cylinder from the
    flange to the tool point (radius ``task.tool_radius_m``), in a Pinocchio GeometryModel with
    the tool–arm pairs; and the task's obstacles, fixed coal shapes. ``frame`` places the
    workpiece frame (default: the task's).

    The obstacles are kept out of the GeometryModel (Pinocchio's ``addGeometryObject`` costs a
    time that grows with the square of the geometries already there: 2,000 obstacles took 27 s
    to add). Each configuration's obstacle distances go through a broad phase first: a pair
    whose bounding spheres are further apart than the nearest pair's centres
    (:data:`BROAD_PHASE_SLACK_M` added) cannot be the nearest and is not computed; the others
    are coal's distances. The time is linear in the number of obstacles."""

    def __init__(self, task: Task, frame: WorkpieceFrame | None = None) -> None:
        import coal  # coal (Pinocchio's collision library): slow to import, only a workcell needs it
        import pinocchio as pin  # pinocchio: slow to import, only a workcell needs it

        self._pin, self._coal = pin, coal
        self.task = task
        self.frame = task.frame if frame is None else frame
        model, geom = _robot()
        self.model, self.geom = model, geom.copy()
        self.data = self.model.createData()
        for g in self.geom.geometryObjects:  # "link2_0" -> "link2": one primitive per link
            g.name = g.name.rsplit("_", 1)[0]
        self.pieces: dict[str, list[tuple[np.ndarray, float]]] = {}
        for g in self.geom.geometryObjects:
            self.pieces.setdefault(g.name, []).append((np.array(g.placement.translation),
                                                       _coal_sphere(g.geometry)))
        self._add_tool(task)
        ids = {g.name: k for k, g in enumerate(self.geom.geometryObjects)}
        movers = [b for b in (*ARM_BODIES, "tool") if b in ids]
        self._movers = [ids[b] for b in movers]
        self._mover_radius = np.array([_coal_sphere(self.geom.geometryObjects[k].geometry) for k in self._movers])
        self.obstacle_names = [ob.name for ob in task.obstacles]
        self._obstacle_shapes = [_coal_shape(coal, ob) for ob in task.obstacles]
        self._functors: dict = {}
        self._place_obstacles()
        self.obstacle_pairs = [(b, n) for n in self.obstacle_names for b in movers]
        self.tool_arm_pairs = [("tool", b) for b in TOOL_ARM_BODIES] if self.has_tool else []
        for a, b in self.tool_arm_pairs:
            self.geom.addCollisionPair(pin.CollisionPair(ids[a], ids[b]))
        self.gdata = pin.GeometryData(self.geom)
        self._request = _distance_request(coal)
        for k in range(len(self.gdata.distanceRequests)):  # Pinocchio's warm-start from the last pose
            self.gdata.distanceRequests[k] = _distance_request(coal)
        self.radii_m_per_rad = displacement_radii(self.pieces)

    def _place_obstacles(self) -> None:
        self._obstacles = [_Fixed(ob, self.frame, self._coal, shape)
                           for ob, shape in zip(self.task.obstacles, self._obstacle_shapes, strict=True)]
        self._obs_centre = np.array([o.centre for o in self._obstacles]).reshape(-1, 3)
        self._obs_radius = np.array([o.radius for o in self._obstacles])

    @property
    def obstacle_matrices(self) -> list[np.ndarray]:
        """Each obstacle's pose (4, 4) in the base frame, at this workcell's workpiece frame."""
        return [o.matrix for o in self._obstacles]

    def at(self, frame: WorkpieceFrame | None) -> Workcell:
        """This workcell with the workpiece frame at ``frame``: the obstacles attached to the
        workpiece moved, the arm, the tool and their Pinocchio models shared (a placement
        study's placements, one after another; not for two threads at once)."""
        other = copy.copy(self)
        other.frame = frame
        other._place_obstacles()
        return other

    def _add_tool(self, task: Task) -> None:
        """The tool's cylinder, from the flange to the tool point, if the tool has a length."""
        import coal  # coal (Pinocchio's collision library): slow to import, only a workcell needs it

        pin = self._pin
        tool = task.tool
        length = float(math.hypot(tool.l6, tool.lambda6))
        self.has_tool = length > 0
        if self.has_tool:
            fr = self.model.frames[self.model.getFrameId("flange")]
            d = np.array([tool.l6, 0.0, tool.lambda6]) / length
            placement = fr.placement * pin.SE3(_align_z(d), 0.5 * length * d)
            go = pin.GeometryObject("tool", fr.parentJoint, placement, coal.Cylinder(task.tool_radius_m, length))
            self.geom.addGeometryObject(go)
            self.pieces["tool"] = [(np.array(placement.translation), math.hypot(task.tool_radius_m, 0.5 * length))]

    def placements(self, theta) -> dict[str, np.ndarray]:
        """Every geometry's pose (4, 4) in the base frame at link coordinates Θ' (5,) [rad]: the
        arm's and the tool's by name, the obstacles' as ``obstacle:NAME``."""
        pin = self._pin
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                     link_to_urdf(np.asarray(theta, dtype=float)))
        out = {g.name: self.gdata.oMg[k].homogeneous.copy() for k, g in enumerate(self.geom.geometryObjects)}
        out.update({f"obstacle:{o.name}": o.matrix.copy() for o in self._obstacles})
        return out

    def distances(self, theta, obstacles: bool = True) -> Distances:
        """:class:`Distances` at link coordinates Θ' (..., 5) [rad], flattened to (n,); without
        ``obstacles`` the tool–arm ones alone (the obstacle distances +inf)."""
        pin = self._pin
        q = link_to_urdf(np.asarray(theta, dtype=float)).reshape(-1, 5)
        n = len(q)
        do, po = np.full(n, np.inf), np.zeros(n, dtype=np.int64)
        dt = np.empty((n, len(self.tool_arm_pairs)))
        for i, qi in enumerate(q):
            if self.tool_arm_pairs:
                pin.computeDistances(self.model, self.data, self.geom, self.gdata, qi)
                dt[i] = [r.min_distance for r in self.gdata.distanceResults]
            else:
                pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, qi)
            if self._obstacles and obstacles:
                do[i], po[i] = self._nearest_obstacle()
        inf = np.full(n, np.inf)
        zero = np.zeros(n, dtype=np.int64)
        return Distances(do, po, dt.min(axis=1) if dt.shape[1] else inf, dt.argmin(axis=1) if dt.shape[1] else zero)

    def _candidates(self, within_m: float | None) -> tuple[np.ndarray, np.ndarray, list]:
        """The pairs (indices into :attr:`obstacle_pairs`, ascending) at the placements in
        ``gdata`` whose bounding spheres come within ``within_m`` [m] (None: within the nearest
        pair's centre distance, plus :data:`BROAD_PHASE_SLACK_M`), their bounding spheres'
        distances [m], and the movers' coal transforms."""
        coal = self._coal
        oMg = self.gdata.oMg
        tfs = [coal.Transform3s(oMg[k].rotation, oMg[k].translation) for k in self._movers]
        centres = np.array([oMg[k].translation for k in self._movers])
        diff = self._obs_centre[:, None, :] - centres[None, :, :]
        apart = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))  # (obstacles, movers)
        lower = (apart - self._mover_radius[None, :] - self._obs_radius[:, None]).ravel()
        if within_m is None:  # centres lie inside their shapes: no pair is further apart than its centres
            within_m = float(apart.min()) + BROAD_PHASE_SLACK_M
        cand = np.flatnonzero(lower <= within_m)
        return cand, lower[cand], tfs

    def _nearest_obstacle(self) -> tuple[float, int]:
        """The smallest distance [m] of a mover to an obstacle at the placements in ``gdata``
        and its pair (the first of equal ones, in :attr:`obstacle_pairs` order). The candidates
        are taken nearest bounding sphere first, until one's sphere is further than the
        nearest distance found (plus :data:`BROAD_PHASE_SLACK_M`)."""
        coal = self._coal
        cand, lower, tfs = self._candidates(None)
        m = len(self._movers)
        best, best_k = math.inf, 0
        for i in np.argsort(lower, kind="stable"):
            if lower[i] > best + BROAD_PHASE_SLACK_M:
                break
            k = int(cand[i])
            j, b = divmod(k, m)
            ob = self._obstacles[j]
            d = float(coal.distance(self.geom.geometryObjects[self._movers[b]].geometry, tfs[b], ob.shape, ob.tf,
                                    self._request, coal.DistanceResult()))
            if d < best or (d == best and k < best_k):
                best, best_k = d, k
        return best, best_k

    def nearest_obstacles(self, rot: np.ndarray, pos: np.ndarray, lower_m: np.ndarray,
                          exact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The smallest distance [m] (n,) of a mover to an obstacle and its pair (n,) (as
        :meth:`distances` gives them), the movers' geometries placed at ``rot`` (n, movers, 3, 3)
        and ``pos`` (n, movers, 3) [m] in the base frame (movers in :data:`ARM_BODIES` order, the
        tool last), with lower bounds ``lower_m`` (n, pairs) [m] of each pair's distance (in
        :attr:`obstacle_pairs` order) as the broad phase: a pair is computed unless its bound is
        above the nearest distance found (plus :data:`BROAD_PHASE_SLACK_M`), and every pair
        whose bound is not above zero (the deepest penetration, not only the first found).
        Coal's distance functor of each pair (the same distances as ``coal.distance``, in half
        the time), one transform a mover, set for each configuration; where ``exact`` (n, pairs)
        is set, ``lower_m`` is the pair's distance and coal is not asked."""
        coal = self._coal
        m = len(self._movers)
        tfs, result = [coal.Transform3s() for _ in range(m)], coal.DistanceResult()
        best_m, best_pair = np.full(len(rot), np.inf), np.zeros(len(rot), dtype=np.int64)
        known = np.zeros(lower_m.shape, dtype=bool) if exact is None else exact
        for i, order in enumerate(np.argsort(lower_m, axis=1, kind="stable").tolist()):
            best, best_k, placed, low, given = math.inf, 0, set(), lower_m[i].tolist(), known[i].tolist()
            for k in order:
                if low[k] > max(best, 0.0) + BROAD_PHASE_SLACK_M:
                    break
                if given[k]:  # the bound is the distance itself
                    d = low[k]
                else:
                    j, b = divmod(k, m)
                    if b not in placed:
                        tfs[b].setRotation(rot[i, b])
                        tfs[b].setTranslation(pos[i, b])
                        placed.add(b)
                    result.clear()
                    d = float(self._functor(k)(tfs[b], self._obstacles[j].tf, self._request, result))
                if d < best or (d == best and k < best_k):
                    best, best_k = d, k
            best_m[i], best_pair[i] = best, best_k
        return best_m, best_pair

    def _functor(self, k: int):
        """Coal's distance functor of obstacle pair ``k`` (mover, obstacle shape), made once and
        shared by the workcells :meth:`at` gives (their obstacles' shapes are this one's)."""
        f = self._functors.get(k)
        if f is None:
            j, b = divmod(k, len(self._movers))
            f = self._functors[k] = self._coal.ComputeDistance(
                self.geom.geometryObjects[self._movers[b]].geometry, self._obstacle_shapes[j])
        return f

    def collisions(self, theta) -> np.ndarray:
        """Mask (n,) of configurations Θ' (..., 5) [rad] where coal reports a contact of any
        checked pair (obstacles and tool–arm)."""
        pin, coal = self._pin, self._coal
        q = link_to_urdf(np.asarray(theta, dtype=float)).reshape(-1, 5)
        m = len(self._movers)
        out = np.zeros(len(q), dtype=bool)
        for i, qi in enumerate(q):
            out[i] = bool(pin.computeCollisions(self.model, self.data, self.geom, self.gdata, qi, False))
            if out[i] or not self._obstacles:
                continue
            cand, _, tfs = self._candidates(BROAD_PHASE_SLACK_M)  # only overlapping bounding spheres can touch
            for k in cand:
                j, b = divmod(int(k), m)
                ob = self._obstacles[j]
                if coal.collide(self.geom.geometryObjects[self._movers[b]].geometry, tfs[b], ob.shape, ob.tf,
                                coal.CollisionRequest(), coal.CollisionResult()):
                    out[i] = True
                    break
        return out

    def bound_m(self, dtheta) -> np.ndarray:
        """Σ_i R_i·|ΔΘ'_i| [m] (...,): the largest displacement of any point of the arm and the
        tool over a motion whose link coordinates change monotonically by ``dtheta`` (..., 5)."""
        return np.abs(np.asarray(dtheta, dtype=float)) @ self.radii_m_per_rad


class _Fixed:
    """An obstacle placed in the base frame: its name, pose ``matrix`` (4, 4) and coal ``tf``,
    coal ``shape``, and bounding sphere (``centre`` [m], ``radius`` [m])."""

    def __init__(self, ob: Obstacle, frame: WorkpieceFrame | None, coal, shape) -> None:
        self.name = ob.name
        self.matrix = obstacle_matrix(ob, frame)
        self.tf = coal.Transform3s(self.matrix[:3, :3], self.matrix[:3, 3])
        self.shape = shape
        self.centre = self.matrix[:3, 3].copy()
        self.radius = _coal_sphere(self.shape)


@functools.lru_cache(maxsize=1)
def _robot():
    """The URDF's model and collision GeometryModel, parsed once per process (a Workcell copies
    the geometry before adding its tool and obstacles; the model is only read)."""
    import pinocchio as pin  # pinocchio: slow to import, only a workcell needs it

    model, geom, _ = pin.buildModelsFromUrdf(str(urdf_path()))
    return model, geom


def shape_distance(a: Obstacle, b: Obstacle, frame: WorkpieceFrame | None = None) -> float:
    """Coal's distance [m] between two obstacles (negative: penetration depth), ``frame``
    placing those attached to the workpiece."""
    import coal  # coal (Pinocchio's collision library): slow to import, only a workcell needs it

    def tf(ob):
        T = obstacle_matrix(ob, frame)
        return coal.Transform3s(T[:3, :3], T[:3, 3])

    return float(coal.distance(_coal_shape(coal, a), tf(a), _coal_shape(coal, b), tf(b), _distance_request(coal),
                               coal.DistanceResult()))


def _distance_request(coal):
    """Coal's distance request with GJK converged to :data:`GJK_TOLERANCE_M` from its default
    initial guess."""
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE_M
    return request


def _coal_sphere(shape) -> float:
    import coal  # coal (Pinocchio's collision library): slow to import, only a workcell needs it

    if isinstance(shape, coal.Box):
        return _bounding_sphere("box", tuple(2 * np.asarray(shape.halfSide)))
    if isinstance(shape, coal.Cylinder):
        return _bounding_sphere("cylinder", (shape.radius, 2 * shape.halfLength))
    if isinstance(shape, coal.Sphere):
        return float(shape.radius)
    raise TypeError(f"no bounding sphere for {type(shape).__name__}")  # pragma: no cover - URDF has these only


def _coal_shape(coal, ob: Obstacle):
    if ob.shape == "box":
        return coal.Box(*ob.size_m)
    if ob.shape == "sphere":
        return coal.Sphere(ob.radius_m)
    return coal.Cylinder(ob.radius_m, ob.length_m)


def _align_z(d: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) taking z onto the unit vector d (d in the x–z plane, d_z ≥ 0 or not)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(z @ d)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


# ----------------------------------------------------------------------------- the motion


@dataclass(frozen=True)
class MotionCheck:
    """The clearance of a run: at each fulcrum (``fulcrum``, n), and over every interval
    between neighbouring fulcrums a certified lower bound (``interval_lower_m``, n − 1), for
    obstacles and for tool–arm; the violations found (``violations``: dicts with the rows, the
    time [s], the pair and the distance [m]); ``evaluations`` the number of configurations
    whose distances were computed (fulcrums and subdivision points)."""

    fulcrum: Distances
    interval_lower_m: np.ndarray
    interval_tool_arm_lower_m: np.ndarray
    violations: list
    evaluations: int


@dataclass(frozen=True)
class _Intervals:
    """The work list of sub-intervals of the motion: the row r of each (between fulcrums r and
    r + 1), its fractions f0, f1 of that row's motion, its ends in actuator (``a_act``,
    ``b_act``) and link coordinates (``a_th``, ``b_th``) [rad], and the distances [m] at its
    ends to the obstacles (``da_o``, ``db_o``) and tool to arm (``da_t``, ``db_t``)."""

    rows: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    a_act: np.ndarray
    b_act: np.ndarray
    a_th: np.ndarray
    b_th: np.ndarray
    da_o: np.ndarray
    db_o: np.ndarray
    da_t: np.ndarray
    db_t: np.ndarray

    @classmethod
    def between_fulcrums(cls, act: np.ndarray, link: np.ndarray, fd: Distances) -> _Intervals:
        n = len(link)
        return cls(np.arange(n - 1), np.zeros(n - 1), np.ones(n - 1), act[:-1], act[1:], link[:-1], link[1:],
                   fd.obstacle_m[:-1], fd.obstacle_m[1:], fd.tool_arm_m[:-1], fd.tool_arm_m[1:])

    def halves(self, sel: np.ndarray, mid_act: np.ndarray, mid_th: np.ndarray, md: Distances) -> _Intervals:
        """The two halves of the intervals ``sel``, split at their midpoint (``mid_act``,
        ``mid_th``, distances ``md``)."""
        fm = 0.5 * (self.f0[sel] + self.f1[sel])
        cat = np.concatenate
        return _Intervals(cat([self.rows[sel], self.rows[sel]]), cat([self.f0[sel], fm]), cat([fm, self.f1[sel]]),
                          cat([self.a_act[sel], mid_act]), cat([mid_act, self.b_act[sel]]),
                          cat([self.a_th[sel], mid_th]), cat([mid_th, self.b_th[sel]]),
                          cat([self.da_o[sel], md.obstacle_m]), cat([md.obstacle_m, self.db_o[sel]]),
                          cat([self.da_t[sel], md.tool_arm_m]), cat([md.tool_arm_m, self.db_t[sel]]))

    def time_s(self, t_s: np.ndarray, k: int, f: float) -> float:
        """The time [s] at fraction ``f`` of interval k's row."""
        r = int(self.rows[k])
        return float(t_s[r] + f * (t_s[r + 1] - t_s[r]))


def check_motion(cell: Workcell, t_s: np.ndarray, link_rad: np.ndarray, clearance_m: float,
                 max_halvings: int = MAX_HALVINGS, fulcrum: Distances | None = None) -> MotionCheck:
    """Every fulcrum and the motion between neighbouring fulcrums, linear in actuator
    coordinates, against ``clearance_m`` [m] (docs/workcell.md).

    An interval [a, b] is certified clear when (d_a + d_b − δ)/2 > c, δ = Σ R_i|ΔΘ'_i| (for
    tool–arm pairs, whose two sides both move, 2δ): at any point of the motion the distance is
    at least max(d_a − u, d_b − (δ − u)) ≥ (d_a + d_b − δ)/2. Each Θ'_i is monotone along a
    motion linear in Θa (Θ'1, Θ'4, Θ'5 linear in Θa, Θ'2 and Θ'3 through monotone screw
    lengths), so the bound holds with the end differences. An interval that is not certified
    is halved in actuator coordinates; a point closer than the clearance, or an interval that
    is still not certified after ``max_halvings`` halvings, is a violation.

    ``fulcrum``: the fulcrums' distances, if the caller has them (``cell.distances(link_rad)``,
    or lower bounds where those decide nothing: the placement study's).
    """
    link = np.asarray(link_rad, dtype=float)
    fd = cell.distances(link) if fulcrum is None else fulcrum
    evaluations = len(link)
    violations = [_violation(cell, "fulcrum", int(j), int(j), float(t_s[j]), fd, int(j))
                  for j in np.flatnonzero((fd.obstacle_m <= clearance_m) | (fd.tool_arm_m <= clearance_m))]
    n = len(link)
    lower, lower_t = np.full(max(n - 1, 0), np.inf), np.full(max(n - 1, 0), np.inf)
    work = _Intervals.between_fulcrums(to_actuators(link), link, fd)
    bad_rows: set[int] = {v["rows"][0] for v in violations} | {v["rows"][0] - 1 for v in violations}
    for depth in range(max_halvings + 1):
        delta = cell.bound_m(work.b_th - work.a_th)
        lo_o, lo_t = 0.5 * (work.da_o + work.db_o - delta), 0.5 * (work.da_t + work.db_t - 2 * delta)
        open_ = ((lo_o <= clearance_m) | (lo_t <= clearance_m)) & np.isin(work.rows, list(bad_rows), invert=True)
        leaf = ~open_ | (depth == max_halvings)  # a leaf's bound is the interval's; an open one is split
        np.minimum.at(lower, work.rows[leaf], lo_o[leaf])
        np.minimum.at(lower_t, work.rows[leaf], lo_t[leaf])
        if not open_.any():
            break
        if depth == max_halvings:
            for k in np.flatnonzero(open_):
                r = int(work.rows[k])
                t = work.time_s(t_s, k, 0.5 * (work.f0[k] + work.f1[k]))
                violations.append({"where": "motion", "rows": [r, r + 1], "t_s": t, "pair": None,
                                   "distance_m": float(min(lo_o[k], lo_t[k])), "certified": False})
                bad_rows.add(r)
            break
        sel = np.flatnonzero(open_)
        mid_act = 0.5 * (work.a_act[sel] + work.b_act[sel])
        mid_th = from_actuators(mid_act)
        md = cell.distances(mid_th)
        evaluations += len(sel)
        _midpoint_violations(cell, work, sel, md, t_s, clearance_m, violations, bad_rows)
        work = work.halves(sel, mid_act, mid_th, md)
    violations.sort(key=lambda v: v["t_s"])
    return MotionCheck(fd, lower, lower_t, violations, evaluations)


def _midpoint_violations(cell: Workcell, work: _Intervals, sel: np.ndarray, md: Distances, t_s: np.ndarray,
                         clearance_m: float, violations: list, bad_rows: set[int]) -> None:
    """Add to ``violations`` (and their rows to ``bad_rows``) each midpoint of the intervals
    ``sel`` closer than the clearance, one a row."""
    for k in np.flatnonzero((md.obstacle_m <= clearance_m) | (md.tool_arm_m <= clearance_m)):
        r = int(work.rows[sel[k]])
        if r in bad_rows:
            continue
        t = work.time_s(t_s, sel[k], 0.5 * (work.f0[sel[k]] + work.f1[sel[k]]))
        violations.append(_violation(cell, "motion", r, r + 1, t, md, int(k)))
        bad_rows.add(r)


def _violation(cell: Workcell, where: str, r0: int, r1: int, t: float, d: Distances, k: int) -> dict:
    if d.obstacle_m[k] <= d.tool_arm_m[k]:
        body, other = cell.obstacle_pairs[int(d.obstacle_pair[k])]
        dist, kind = float(d.obstacle_m[k]), "obstacle"
    else:
        body, other = cell.tool_arm_pairs[int(d.tool_arm_pair[k])]
        dist, kind = float(d.tool_arm_m[k]), "arm"
    return {"where": where, "rows": [r0, r1], "t_s": t, "pair": [body, other], "against": kind,
            "distance_m": dist, "certified": True}
