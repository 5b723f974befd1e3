"""The placement study's cells, a block of placements at a time (docs/workcell.md, "The
placement study").

Each placement's geometry goes through the planner's own stages (``resolve_mfps`` ->
``main_fulcrums`` -> ``check_corrections`` -> ``insert_aifps`` -> ``check_timestamps`` ->
``check_collisions`` with collisions reported), so its fulcrums are the ones ``plan()`` gives;
what ``plan()`` adds for a trajectory and its summary and the table does not use (the Pinocchio
verification, the chord distances, the motors' columns, the feasibility at the task's times,
the summary, the other Θ'5 window policy) is not computed. The checks of every placement of the
block then run as one batch over all their fulcrums: the singular states and the analytic
Jacobian's smallest singular value w.r.t. the URDF angles (Pinocchio's ``sigma_min``, which a
test holds equal).

With ``cycle``, each feasible placement is planned as ``irb6-plan servo`` plans it (without the
Pinocchio verification, which changes no fulcrum) and its ``servo(timing="fastest")`` duration
[s] is the cycle time: the setpoints within the task's limits and its tube DP/2.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import PlanError, TaskError, printable
from .guards import check_timestamps
from .kinematics import jacobian, singular_states
from .pinocchio_model import DEFAULT_SIGMA_TOL, singular_values
from .plan2 import plan
from .plan2.generate import _Run, check_corrections, insert_aifps, main_fulcrums, resolve_mfps
from .summary import KIND_AIFP
from .task import Obstacle, Task, WorkpieceFrame
from .urdf import link_to_urdf, urdf_to_link
from .workcell import (
    ARM_BODIES,
    TOOL_ARM_BODIES,
    Distances,
    Workcell,
    check_motion,
    fulcrums_in_frames,
    obstacle_matrix,
)

__all__ = ["CYCLE_COLUMNS", "decimals", "error_text", "evaluate_cells", "is_feasible", "not_planned", "placed_task",
           "sigma_min_q",
           "singular_mask"]

LOWER_BOUND_MARGIN_M = 1e-6
"""A fulcrum's distance is computed exactly (coal) unless a lower bound of it exceeds the
clearance (and certifies its intervals) by more than this [m]: far more than the rounding of
the bounds and coal's GJK tolerance, far less than any clearance a task asks for."""
DECIMALS_RTOL = 1e-12
"""A grid value or a cycle time is written with the fewest decimals (at most 15) that move no
value by more than this times max(1, |value|) [relative]: 0.6, not linspace's
0.6000000000000001; 3.752 s, not 3.7520000000000002 (1876 periods of 2 ms)."""
COVER_SPHERES = 8
"""Spheres that cover each collision primitive for the lower bounds of its distances [count]."""
MM_LAID_OUT_MIN = 64
"""Leading elements [count] from which :func:`_mm` lays its operands out over them (below it,
numpy's broadcast over the small axes costs fewer calls than the layout saves)."""
CYCLE_COLUMNS = ("cycle_s", "cycle_limit")
"""The columns ``--cycle`` adds after :data:`irb6_plan.study.STUDY_COLUMNS`: the fastest
servo duration [s] of a feasible placement, and the limit that bounds it (as the setpoint
summary's ``limiting.constraint`` names it); empty where the placement is not feasible."""


def decimals(v) -> np.ndarray:
    """``v`` (an array) rounded to the fewest decimals that keep every value within
    :data:`DECIMALS_RTOL` of itself (``v`` as it is where no count up to 15 does)."""
    v = np.asarray(v, dtype=float)
    for digits in range(16):
        r = np.round(v, digits) + 0.0  # + 0.0: -0.0 is written 0.0
        if np.all(np.abs(r - v) <= DECIMALS_RTOL * np.maximum(1.0, np.abs(v))):
            return r
    return v


def placed_task(task: Task, cell) -> Task:
    """``task`` with its workpiece frame at ``cell`` = (x, y, z [m], yaw [deg]), the roll and
    pitch of the task's frame kept."""
    return replace(task, frame=_placed_frame(task, cell))


def _placed_frame(task: Task, cell) -> WorkpieceFrame:
    """The workpiece frame of :func:`placed_task`."""
    x, y, z, yaw = (float(v) for v in cell)
    base = task.frame or WorkpieceFrame()
    return WorkpieceFrame((x, y, z), (base.rpy_deg[0], base.rpy_deg[1], yaw))


@dataclass
class _Placed:
    """One placement's geometry: its row so far, and (where it planned) its fulcrums' link
    coordinates [rad] (n, 5), the rows of its MFPs and AFPs, its task with the MFPs in the base
    frame (no frame: it plans as the task placed does), its workpiece frame and its fulcrums'
    times [s] (n,)."""

    row: dict
    link_rad: np.ndarray | None = None
    main: np.ndarray | None = None
    task: Task | None = None
    frame: WorkpieceFrame | None = None
    t_s: np.ndarray | None = None


def not_planned(row: dict, exc: PlanError) -> dict:
    """``row`` of a placement that could not be planned: counts empty, the error's class and message."""
    row.update(feasible=0, corrections="", collisions="", window_jumps="", min_sigma=math.nan,
               min_clearance_m=math.nan, fulcrums=0, singular_fulcrums="",
               error=error_text(exc))
    return row


def error_text(exc: PlanError) -> str:
    """The ``error`` cell of a placement that did not plan: the error's class and its reason
    (an unreachable MFP's without the nearest admissible pose, a search the table does not
    need: ``irb6-plan plan`` of that placement prints it), non-printable characters escaped (a
    file name may hold ESC)."""
    return printable(f"{type(exc).__name__}: {getattr(exc, 'reason', exc)}")


def _obstacle_distance(local: np.ndarray, ob: Obstacle) -> np.ndarray:
    """Signed distance [m] (...) of points ``local`` (..., 3) [m], in the obstacle ``ob``'s own
    frame, to it (negative inside)."""
    flat = local.reshape(-1, 3)
    if ob.shape == "sphere":
        d = _local_distance(flat, "sphere", ob.radius_m)
    elif ob.shape == "box":
        d = _local_distance(flat, "box", 0.5 * np.asarray(ob.size_m))
    else:
        d = _local_distance(flat, "cylinder", (ob.radius_m, 0.5 * ob.length_m))
    return d.reshape(local.shape[:-1])


def _local_distance(local: np.ndarray, shape: str, half) -> np.ndarray:
    """Signed distance [m] (n,) of points ``local`` (n, 3) [m], in a primitive's own frame, to
    the primitive: a sphere (``half`` its radius), a box (its half sides), a cylinder along its
    own z (radius, half length)."""
    x, y, z = local[:, 0], local[:, 1], local[:, 2]  # column by column: numpy reduces an axis of 3 slowly
    if shape == "sphere":
        return np.sqrt(x * x + y * y + z * z) - half
    if shape == "box":
        q = (np.abs(x) - half[0], np.abs(y) - half[1], np.abs(z) - half[2])
    else:
        q = (np.hypot(x, y) - half[0], np.abs(z) - half[1])
    out = sum(np.maximum(c, 0.0) ** 2 for c in q)
    return np.sqrt(out) + np.minimum(functools.reduce(np.maximum, q), 0.0)


def _primitive_distance(local: np.ndarray, shape) -> np.ndarray:
    """:func:`_local_distance` to a coal primitive (a URDF's collision geometry)."""
    import coal  # coal (Pinocchio's collision library): only a workcell needs it

    if isinstance(shape, coal.Sphere):
        return _local_distance(local, "sphere", float(shape.radius))
    if isinstance(shape, coal.Box):
        return _local_distance(local, "box", np.asarray(shape.halfSide, dtype=float))
    return _local_distance(local, "cylinder", (float(shape.radius), float(shape.halfLength)))


def _face_distance(shape, rot: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """The distance [m] (k,) of a coal primitive (a cylinder along its own z, a box, a sphere) at
    rotations ``rot`` (k, 3, 3) and centres ``centre`` (k, 3) [m] in a box's frame to the box
    (half sides ``half`` [m]), exact where the box's face its centre lies farthest beyond (in
    half sides) separates them and the primitive's support point towards that face lies over
    it: every point of the primitive is at least that far from the face's plane, the whole box
    behind it, and the point of the face below the support point is that far. NaN elsewhere
    (coal's to compute)."""
    import coal  # coal (Pinocchio's collision library): only a workcell needs it

    k = np.arange(len(rot))
    i = np.argmax(np.abs(centre) / half, axis=1)  # the face of outward normal sign·e_i
    sign = np.where(centre[k, i] >= 0, 1.0, -1.0)
    if isinstance(shape, coal.Sphere):  # the support towards the face, in direction u = −sign·e_i
        s = centre.copy()
        s[k, i] -= sign * float(shape.radius)
    elif isinstance(shape, coal.Box):
        s = centre - sum(float(h) * np.sign(sign * rot[k, i, c])[:, None] * rot[:, :, c]
                         for c, h in enumerate(shape.halfSide))
    else:
        a = rot[:, :, 2]  # the cylinder's axis
        au = -sign * a[k, i]
        w = -au[:, None] * a
        w[k, i] -= sign
        norm = np.sqrt(w[:, 0] ** 2 + w[:, 1] ** 2 + w[:, 2] ** 2)
        w *= (float(shape.radius) / np.where(norm > 0, norm, 1.0) * (norm > 0))[:, None]
        s = centre + float(shape.halfLength) * np.sign(au)[:, None] * a + w
    gap = sign * s[k, i] - half[i]
    j, m = (i + 1) % 3, (i + 2) % 3
    over = (gap > 0) & (np.abs(s[k, j]) <= half[j]) & (np.abs(s[k, m]) <= half[m])
    return np.where(over, gap, np.nan)


def _cover(shape) -> tuple[np.ndarray, float]:
    """Sphere centres (k, 3) in a coal primitive's own frame and one radius [m] whose spheres
    hold it: :data:`COVER_SPHERES` equal slabs along its longest axis (a box's, a cylinder's
    z), each in the sphere about its centre through its corners."""
    import coal  # coal (Pinocchio's collision library): only a workcell needs it

    k = COVER_SPHERES
    if isinstance(shape, coal.Sphere):
        return np.zeros((1, 3)), float(shape.radius)
    if isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide, dtype=float)
        axis = int(np.argmax(half))
        rest = np.delete(half, axis)
        h, perp = float(half[axis]), float(np.hypot(*rest))
    else:  # a cylinder along its own z
        axis, h, perp = 2, float(shape.halfLength), float(shape.radius)
    centres = np.zeros((k, 3))
    centres[:, axis] = -h + (2 * np.arange(k) + 1) * h / k
    return centres, float(np.hypot(perp, h / k))


_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _joint_frames(model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every joint's rotation (n, joints, 3, 3) and origin (n, joints, 3) [m] in the base frame
    at URDF angles q (n, 5) [rad], batched: Pinocchio's forward kinematics of the model's chain
    (revolute joints about their x, y or z axes; a test holds them to Pinocchio's)."""
    n, nj = len(q), model.njoints
    rot, pos = np.empty((n, nj, 3, 3)), np.zeros((n, nj, 3))
    rot[:, 0] = np.eye(3)
    for j in range(1, nj):
        jp, parent = model.jointPlacements[j], model.parents[j]
        a = _AXES[model.joints[j].shortname()]
        c, s = np.cos(q[:, model.joints[j].idx_q]), np.sin(q[:, model.joints[j].idx_q])
        turn = np.zeros((n, 3, 3))
        i, k = [(1, 2), (2, 0), (0, 1)][a]
        turn[:, a, a] = 1.0
        turn[:, i, i], turn[:, i, k], turn[:, k, i], turn[:, k, k] = c, -s, s, c
        rot[:, j] = _mm(_mm(rot[:, parent], np.asarray(jp.rotation)), turn)
        pos[:, j] = pos[:, parent] + _mm(rot[:, parent], np.asarray(jp.translation)[:, None])[..., 0]
    return rot, pos


@dataclass(frozen=True)
class _Bodies:
    """The bodies whose distances the study bounds, read once from a :class:`Workcell`: the
    movers (:data:`ARM_BODIES`, the tool; the first ``movers``) and then the other bodies the
    tool is checked against; each one's parent joint, its primitive's placement in that joint's
    frame (``rot`` (b, 3, 3), ``pos`` (b, 3) [m]), its covering spheres' centres there
    (``local`` (b, spheres, 3) [m]), their radius (``radius`` (b,) [m]) and its coal shape."""

    names: tuple[str, ...]
    movers: int
    joint: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    local: np.ndarray
    radius: np.ndarray
    shapes: tuple

    @property
    def bound(self) -> np.ndarray:
        """Each primitive's bounding-sphere radius [m] (b,) about its centre: its covering
        spheres' farthest reach."""
        return (np.linalg.norm(self.local - self.pos[:, None], axis=-1) + self.radius[:, None]).max(axis=1)

    @classmethod
    def of(cls, cell: Workcell) -> _Bodies:
        names = [g.name for g in cell.geom.geometryObjects]
        movers = [b for b in (*ARM_BODIES, "tool") if b in names]
        bodies = movers + [b for b in TOOL_ARM_BODIES if b not in movers]
        objects = [cell.geom.geometryObjects[names.index(b)] for b in bodies]
        covers = [_cover(go.geometry) for go in objects]
        rot = np.stack([np.asarray(go.placement.rotation) for go in objects])
        pos = np.stack([np.asarray(go.placement.translation) for go in objects])
        local = np.stack([c @ r.T + p for (c, _), r, p in zip(covers, rot, pos, strict=True)])
        return cls(tuple(bodies), len(movers), np.array([go.parentJoint for go in objects]), rot, pos, local,
                   np.array([r for _, r in covers]), tuple(go.geometry for go in objects))

    def placed(self, cell: Workcell, link_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joints' frames at link coordinates (n, 5) [rad]: rotations (n, joints, 3, 3) and
        origins (n, joints, 3) [m] in the base frame (:func:`_joint_frames`)."""
        return _joint_frames(cell.model, link_to_urdf(np.asarray(link_rad, dtype=float)).reshape(-1, 5))

    def movers_at(self, rot: np.ndarray, pos: np.ndarray, bodies=None) -> tuple[np.ndarray, np.ndarray]:
        """The primitives' poses in the base frame at the joint frames ``rot``, ``pos``: of the
        movers (or of ``bodies``, indices into :attr:`names`), (n, b, 3, 3) and (n, b, 3) [m]."""
        b = np.arange(self.movers) if bodies is None else np.asarray(bodies)
        r = rot[:, self.joint[b]]
        return _apply(r, self.rot[b]), pos[:, self.joint[b]] + _apply(r, self.pos[b, :, None])[..., 0]

    def bounds(self, cell: Workcell, rot: np.ndarray, pos: np.ndarray, within_m=math.inf,
               poses: list[np.ndarray] | None = None, starts=(0,)) -> tuple[np.ndarray, np.ndarray]:
        """Lower bounds [m] at the joint frames ``rot``, ``pos``: of each mover–obstacle pair's
        distance (n, pairs, in :attr:`Workcell.obstacle_pairs` order) and of the tool–arm
        distance (n,; +inf where there is no pair). First each body's bounding sphere (about its
        primitive's centre) against the other's own shape; where that is not above
        ``within_m`` [m] beyond the clearance-or-nearest (the nearest pair's centre distance,
        an upper bound of the nearest distance), the body's covering spheres instead. Where two
        shapes overlap a bound is at most 0, not a bound of coal's penetration depth: every
        fulcrum and pair at or below the clearance is computed exactly.

        A batch of placements: ``starts`` their first rows (the nearest is each one's own),
        ``within_m`` one value or one a placement, ``poses`` each obstacle's pose at every row
        (n, 4, 4) (default: ``cell``'s, at every row). Third, (n, pairs): where the bound is
        the distance itself (a box's face decides it, :func:`_face_distance`; coal's to within
        its GJK tolerance)."""
        n, m, c = len(rot), self.movers, cell.task.generation.clearance_m
        obstacles = cell.task.obstacles
        if poses is None:
            poses = [np.broadcast_to(obstacle_matrix(ob, cell.frame), (n, 4, 4)) for ob in obstacles]
        starts = np.asarray(starts, dtype=np.int64)
        counts = np.diff(np.append(starts, n))
        within = np.repeat(np.broadcast_to(np.asarray(within_m, dtype=float), starts.shape), counts)
        t = self.centres(rot, pos)  # every primitive's centre
        lb_p, centre = np.zeros((n, m * len(obstacles))), np.full(n, np.inf)
        exact, local = np.zeros(lb_p.shape, dtype=bool), []
        for j, ob in enumerate(obstacles):
            local.append(_mm(t[:, :m] - poses[j][:, None, :3, 3], poses[j][:, :3, :3]))  # the centres in its frame
            d = _obstacle_distance(local[j], ob)
            lb_p[:, j * m:(j + 1) * m] = d - self.bound[:m]
            centre = np.minimum(centre, d.min(axis=1))
        near = np.repeat(np.maximum(np.minimum.reduceat(centre, starts), c), counts) + within if n else within
        for j, ob in enumerate(obstacles):
            rows, b = np.nonzero(lb_p[:, j * m:(j + 1) * m] <= near[:, None])
            pose = poses[j][rows]
            fine = _obstacle_distance(self.spheres(rot, pos, rows, b, pose[:, :3, :3], pose[:, :3, 3]), ob)
            lb_p[rows, j * m + b] = np.maximum(lb_p[rows, j * m + b], fine.min(axis=1) - self.radius[b])
            if ob.shape == "box":  # where a face decides, the distance itself
                self._faces(ob, rot, rows, b, pose, local[j][rows, b], lb_p[:, j * m:(j + 1) * m],
                            exact[:, j * m:(j + 1) * m])
        lb_t = np.full(n, np.inf)
        tool = self.names.index("tool") if cell.tool_arm_pairs else 0
        for _, body in cell.tool_arm_pairs:  # the tool against the arm body's own shape
            k = self.names.index(body)
            joint = rot[:, self.joint[k]]  # the tool's centre in the body's joint frame, then its primitive's
            local = _mm(_mm((t[:, tool] - t[:, k])[:, None], joint), self.rot[k])[:, 0]
            lb = _primitive_distance(local, self.shapes[k]) - self.bound[tool]
            rows = np.flatnonzero(lb <= c + within)
            if len(rows):  # the tool's covering spheres in the body's frame
                frame = _mm(joint[rows], self.rot[k])  # the body's primitive's rotation
                pts = self.spheres(rot, pos, rows, np.full(len(rows), tool), frame, t[rows, k])
                fine = _primitive_distance(pts.reshape(-1, 3), self.shapes[k]).reshape(pts.shape[:2])
                lb[rows] = np.maximum(lb[rows], fine.min(axis=1) - self.radius[tool])
            lb_t = np.minimum(lb_t, lb)
        return lb_p, lb_t, exact

    def _faces(self, ob: Obstacle, rot: np.ndarray, rows: np.ndarray, b: np.ndarray, pose: np.ndarray,
               centre: np.ndarray, lb: np.ndarray, exact: np.ndarray) -> None:
        """Set ``lb`` (n, movers) to the exact distance of mover ``b[i]`` at fulcrum ``rows[i]``
        to the box ``ob`` (at ``pose[i]``; the mover's centre there ``centre[i]``) where
        :func:`_face_distance` gives it, and mark those in ``exact``."""
        turn = _mm(_mm(np.swapaxes(pose[:, :3, :3], 1, 2), rot[rows, self.joint[b]]), self.rot[b])
        half = 0.5 * np.asarray(ob.size_m)
        for k in range(self.movers):
            sel = np.flatnonzero(b == k)
            d = _face_distance(self.shapes[k], turn[sel], centre[sel], half)
            ok = ~np.isnan(d)
            lb[rows[sel[ok]], k] = d[ok]
            exact[rows[sel[ok]], k] = True

    def centres(self, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Every primitive's centre (n, b, 3) [m] in the base frame at the joint frames ``rot``, ``pos``."""
        return pos[:, self.joint] + _apply(rot[:, self.joint], self.pos[:, :, None])[..., 0]

    def spheres(self, rot: np.ndarray, pos: np.ndarray, rows: np.ndarray, bodies: np.ndarray,
                to_rot: np.ndarray, to_pos: np.ndarray) -> np.ndarray:
        """The covering spheres' centres (k, spheres, 3) [m] of body ``bodies[i]`` at fulcrum
        ``rows[i]`` (joint frames ``rot``, ``pos``) in the frame of rotation ``to_rot[i]`` and
        origin ``to_pos[i]`` (an obstacle's, a body's): R^T (R_j x + t_j − t), the two
        rotations composed first."""
        j = self.joint[bodies]
        composed = _mm(np.swapaxes(rot[rows, j], 1, 2), to_rot)  # R_j^T R, as rows act on the right
        return _mm(self.local[bodies], composed) + _mm((pos[rows, j] - to_pos)[:, None], to_rot)


def _apply(r: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rotations ``r`` (n, b, 3, 3) applied to ``x`` (b, 3, k): (n, b, 3, k)."""
    return _mm(r, x[None])


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for a (..., i, 3) and b (..., 3, k), broadcast, as three products summed in
    order: the same bits in every process (BLAS's sums depend on its thread count, one in a
    Dask worker). Each element of the product is one pass over the leading axes, laid out
    last (numpy's product of many small matrices, or a broadcast over an inner axis of 3,
    loops a few elements at a time: 3-4 times slower on a block's fulcrums)."""
    lead = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    if math.prod(lead) < MM_LAID_OUT_MIN:  # few: numpy's broadcast, a dozen calls
        return a[..., :, 0, None] * b[..., None, 0, :] + a[..., :, 1, None] * b[..., None, 1, :] \
            + a[..., :, 2, None] * b[..., None, 2, :]
    at = np.ascontiguousarray(np.moveaxis(np.broadcast_to(a, lead + a.shape[-2:]), (-2, -1), (0, 1)))
    bt = np.ascontiguousarray(np.moveaxis(np.broadcast_to(b, lead + b.shape[-2:]), (-2, -1), (0, 1)))
    out = np.empty((a.shape[-2], b.shape[-1], *lead))
    for i in range(a.shape[-2]):
        for k in range(b.shape[-1]):
            out[i, k] = at[i, 0] * bt[0, k] + at[i, 1] * bt[1, k] + at[i, 2] * bt[2, k]
    return np.moveaxis(out, (0, 1), (-2, -1))


def lower_bounds(cell: Workcell, link_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower bounds [m] (n,) of :meth:`Workcell.distances` at link coordinates (n, 5) [rad]: of
    the obstacle distance, the smallest of :meth:`_Bodies.bounds`' pairs (+inf without
    obstacles); of the tool–arm distance, its bound."""
    bodies = _Bodies.of(cell)
    lb_p, lb_t, _ = bodies.bounds(cell, *bodies.placed(cell, link_rad))
    return (lb_p.min(axis=1) if lb_p.shape[1] else np.full(len(lb_t), np.inf)), lb_t


def _fulcrum_distances(moved: list[Workcell], bodies: _Bodies, link: np.ndarray, owner: np.ndarray,
                       frames: tuple[np.ndarray, np.ndarray], lower: tuple[np.ndarray, np.ndarray],
                       delta: np.ndarray, clearance_m: float) -> tuple[Distances, np.ndarray]:
    """The fulcrums' distances for :func:`~irb6_plan.workcell.check_motion`, of a block's
    placements at once (fulcrum i of placement ``owner[i]``, at its workcell ``moved[owner[i]]``):
    exact (coal's) where a fulcrum could be a violation, an end of an interval its lower bounds
    do not certify, or its placement's nearest fulcrum (a branch and bound: exact wherever a
    bound is not above the nearest distance found); the lower bounds elsewhere, where they
    decide the same. ``frames``: the joint frames at ``link``, ``lower``: their
    :meth:`_Bodies.bounds`, ``delta`` [m] :meth:`Workcell.bound_m` of each step to the next
    fulcrum. With each placement's smallest fulcrum distance to an obstacle [m] (exact)."""
    (rot, pos), (lb_p, lb_t, exact) = frames, lower
    lb_o = lb_p.min(axis=1)
    above = clearance_m + LOWER_BOUND_MARGIN_M
    need_o, need_t = lb_o <= above, lb_t <= above
    # an interval (within a placement) the bounds do not certify is check_motion's to halve, from exact ends
    fail = (owner[:-1] == owner[1:]) & ((0.5 * (lb_o[:-1] + lb_o[1:] - delta) <= above)
                                        | (0.5 * (lb_t[:-1] + lb_t[1:] - 2 * delta) <= above))
    # of the kind whose bounds could open a part of it: min(ends) − δ (tool–arm: 2δ) bounds every part's
    for need, lb, k in ((need_o, lb_o, 1), (need_t, lb_t, 2)):
        weak = fail & (np.minimum(lb[:-1], lb[1:]) - k * delta <= above)
        need[:-1] |= weak
        need[1:] |= weak
    do, dt = lb_o.copy(), lb_t.copy()
    po, pt = np.zeros(len(link), dtype=np.int64), np.zeros(len(link), dtype=np.int64)
    rows = np.flatnonzero(need_t)
    if len(rows):  # the tool near the arm: Pinocchio's tool–arm pairs (the obstacles' places change nothing)
        d = moved[0].distances(link[rows], obstacles=False)
        dt[rows], pt[rows] = d.tool_arm_m, d.tool_arm_pair
    best = np.full(len(moved), np.inf)
    idle = np.setdiff1d(np.arange(len(moved)), owner[need_o])  # none near: the lowest bound's first
    lowest = [i + int(np.argmin(lb_o[i:j])) for i, j in zip(np.searchsorted(owner, idle),
                                                            np.searchsorted(owner, idle + 1), strict=True)]
    rows = np.union1d(np.flatnonzero(need_o), np.array(lowest, dtype=np.int64))
    while len(rows):
        r, p = bodies.movers_at(rot[rows], pos[rows])
        for part in np.split(np.arange(len(rows)), np.flatnonzero(np.diff(owner[rows])) + 1):  # a placement's
            at = rows[part]
            do[at], po[at] = moved[owner[at[0]]].nearest_obstacles(r[part], p[part], lb_p[at], exact[at])
        need_o[rows] = True
        np.minimum.at(best, owner[rows], do[rows])
        rows = np.flatnonzero(~need_o & (lb_o <= best[owner]))
    return Distances(do, po, dt, pt), best


def _collisions(cell: Workcell, bodies: _Bodies, planned: list[_Placed]) -> None:
    """The violations [count] of every fulcrum and motion (as ``plan(on_collision="report")``
    finds them) and the smallest fulcrum clearance [m] of each placement of ``planned`` (in
    their rows), ``cell`` the task's workcell: the joint frames, the distance bounds and the
    exact distances of all their fulcrums in one batch, then each placement's motion check."""
    if not planned:
        return
    c = cell.task.generation.clearance_m
    moved = [cell.at(p.frame) for p in planned]
    counts = [len(p.link_rad) for p in planned]
    starts = np.cumsum([0, *counts[:-1]])
    owner = np.repeat(np.arange(len(planned)), counts)
    link = np.concatenate([p.link_rad for p in planned])
    rot, pos = bodies.placed(cell, link)
    delta = cell.bound_m(np.diff(link, axis=0))  # the last of each placement but the last: to the next one's first
    # the covering spheres where a bound within twice the largest motion of the clearance or the nearest could matter
    within = 2 * np.maximum.reduceat(np.where(owner[:-1] == owner[1:], delta, 0.0), starts) + LOWER_BOUND_MARGIN_M
    poses = [np.repeat(np.stack([w.obstacle_matrices[j] for w in moved]), counts, axis=0)
             for j in range(len(cell.task.obstacles))]
    lower = bodies.bounds(cell, rot, pos, within, poses, starts)
    fd, best = _fulcrum_distances(moved, bodies, link, owner, (rot, pos), lower, delta, c)
    for p, w, i, k, nearest in zip(planned, moved, starts, counts, best.tolist(), strict=True):
        s = slice(i, i + k)
        mine = Distances(fd.obstacle_m[s], fd.obstacle_pair[s], fd.tool_arm_m[s], fd.tool_arm_pair[s])
        p.row.update(collisions=len(check_motion(w, p.t_s, p.link_rad, c, fulcrum=mine).violations),
                     min_clearance_m=nearest)


def _geometry(task: Task, cell, frame: WorkpieceFrame, base) -> _Placed:
    """The planner's stages for one placement (as ``plan(verify=False, alternatives=False,
    on_collision="report")`` runs them), the counts that need the run's own records; ``base``:
    the placement's MFPs in the base frame (:func:`~irb6_plan.workcell.fulcrums_in_frames`, or
    its TaskError) at ``frame``, planned as the task without a frame. The collision check is
    :func:`_collisions`' (no collision and no clearance until it has run)."""
    row = {"x_m": float(cell[0]), "y_m": float(cell[1]), "z_m": float(cell[2]), "yaw_deg": float(cell[3])}
    try:
        if isinstance(base, TaskError):
            raise base
        in_base = replace(task, frame=None, fulcrums=base)
        run = _Run(in_base, None, list(in_base.generation.choices))
        mfps = resolve_mfps(run)
        main = main_fulcrums(run, mfps, None)
        check_corrections(run, main)
        table, _ = insert_aifps(run, main, mfps)
        check_timestamps(in_base, table.t_s, table.segment)
    except PlanError as exc:
        return _Placed(not_planned(row, exc))
    row.update(corrections=int(np.sum(table.corrected)), collisions=0, min_clearance_m=math.nan,
               fulcrums=len(table), error="")
    return _Placed(row, table.link_rad, np.flatnonzero(table.kind != KIND_AIFP), in_base, frame, table.t_s)


def _window_jumps(link_rad: np.ndarray, main: np.ndarray) -> int:
    """Θ'5 window jumps: main fulcrums whose Θ'5 differ by more than a half turn (the
    summary's ``theta5_window_jump`` events)."""
    return int(np.sum(np.abs(np.diff(link_rad[main, 4])) > np.pi))


def sigma_min_q(link_rad: np.ndarray, tool, robot) -> np.ndarray:
    """Smallest singular value (n,) of the analytic tool Jacobian w.r.t. the URDF angles q
    (Pinocchio's frame Jacobian, LOCAL_WORLD_ALIGNED) at link coordinates (n, 5) [rad]."""
    return singular_values(jacobian(link_rad, tool, robot=robot) @ urdf_to_link(np.eye(5)).T)[..., -1]


def singular_mask(link_rad: np.ndarray, sigma: np.ndarray, robot) -> np.ndarray:
    """The fulcrums (n,) at a singular state: one of :func:`irb6_plan.singular_states`, or σ_min
    below :data:`~irb6_plan.pinocchio_model.DEFAULT_SIGMA_TOL`."""
    return (singular_states(link_rad, robot=robot) != 0) | (sigma < DEFAULT_SIGMA_TOL)


def is_feasible(row: dict) -> int:
    """1 where a planned placement has no correction, collision, window jump or singular fulcrum."""
    return int(row["corrections"] == 0 and row["collisions"] == 0 and row["window_jumps"] == 0
               and row["singular_fulcrums"] == 0)


def _checks(block: list[_Placed], tool, robot) -> None:
    """The singular states and σ_min of every planned placement of ``block``, in one batch."""
    planned = [p for p in block if p.link_rad is not None]
    if not planned:
        return
    link = np.concatenate([p.link_rad for p in planned])
    sigma = sigma_min_q(link, tool, robot)
    singular = singular_mask(link, sigma, robot)
    ends = np.cumsum([len(p.link_rad) for p in planned])[:-1]
    for p, s, bad in zip(planned, np.split(sigma, ends), np.split(singular, ends), strict=True):
        p.row.update(window_jumps=_window_jumps(p.link_rad, p.main), min_sigma=float(s.min()),
                     singular_fulcrums=int(bad.sum()))
        p.row["feasible"] = is_feasible(p.row)


def _cycle(p: _Placed) -> None:
    """``cycle_s`` and ``cycle_limit`` of a feasible placement (empty otherwise)."""
    from .servo import servo  # servo: 0.2-0.5 s to import (measured), only a study with --cycle needs it

    p.row.update(cycle_s="", cycle_limit="")
    if not p.row["feasible"]:
        return
    try:
        # the fulcrums do not depend on the obstacles (the planner does not move them around
        # obstacles), and the collision check above has run: servo's trajectory is planned without it
        sp = servo(plan(replace(p.task, obstacles=()), verify=False, alternatives=False), timing="fastest")
    except PlanError as exc:
        p.row["error"] = printable(f"servo: {type(exc).__name__}: {exc}")
        return
    p.row.update(cycle_s=float(decimals([sp.summary.duration_s])[0]), cycle_limit=sp.summary.limiting.constraint)


def evaluate_cells(task: Task, cells, cycle: bool = False) -> list[dict]:
    """One row per cell of ``cells`` (k, 4): x, y, z [m], yaw [deg] (in order), the block's
    collision checks and checks batched; with ``cycle`` the :data:`CYCLE_COLUMNS` too."""
    cells = np.asarray(cells, dtype=float).reshape(-1, 4)
    frames = [_placed_frame(task, c) for c in cells]
    block = [_geometry(task, c, f, base) for c, f, base in zip(cells, frames, fulcrums_in_frames(task, frames),
                                                              strict=True)]
    if task.obstacles:  # one workcell for the block: each placement moves only its attached obstacles
        cell = Workcell(task)
        _collisions(cell, _Bodies.of(cell), [p for p in block if p.link_rad is not None])
    _checks(block, task.tool, task.robot)
    if cycle:
        for p in block:
            _cycle(p)
    return [p.row for p in block]
