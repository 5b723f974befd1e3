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

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import PlanError, printable
from .guards import check_timestamps
from .kinematics import jacobian, singular_states
from .pinocchio_model import DEFAULT_SIGMA_TOL, singular_values
from .plan2.generate import _Run, check_corrections, insert_aifps, main_fulcrums, resolve_mfps
from .summary import KIND_AIFP
from .task import Obstacle, Task, WorkpieceFrame
from .urdf import link_to_urdf, urdf_to_link
from .workcell import ARM_BODIES, TOOL_ARM_BODIES, Distances, Workcell, check_motion, obstacle_matrix

__all__ = ["CYCLE_COLUMNS", "decimals", "evaluate_cells", "is_feasible", "not_planned", "placed_task", "sigma_min_q",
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
    x, y, z, yaw = (float(v) for v in cell)
    base = task.frame or WorkpieceFrame()
    return replace(task, frame=WorkpieceFrame((x, y, z), (base.rpy_deg[0], base.rpy_deg[1], yaw)))


@dataclass
class _Placed:
    """One placement's geometry: its row so far, and (where it planned) its fulcrums' link
    coordinates [rad] (n, 5), the rows of its MFPs and AFPs, and its task."""

    row: dict
    link_rad: np.ndarray | None = None
    main: np.ndarray | None = None
    task: Task | None = None


def not_planned(row: dict, exc: PlanError) -> dict:
    """``row`` of a placement that could not be planned: counts empty, the error's class and message."""
    row.update(feasible=0, corrections="", collisions="", window_jumps="", min_sigma=math.nan,
               min_clearance_m=math.nan, fulcrums=0, singular_fulcrums="",
               error=printable(f"{type(exc).__name__}: {exc}"))  # a file name may hold ESC
    return row


def _signed_distance(p: np.ndarray, ob: Obstacle, m: np.ndarray) -> np.ndarray:
    """Signed distance [m] (n,) of points ``p`` (n, 3) [m] to the obstacle ``ob`` at pose ``m``
    (4, 4) (negative inside)."""
    local = (p - m[:3, 3]) @ m[:3, :3]  # R^T (p - t), row by row
    if ob.shape == "sphere":
        return np.linalg.norm(local, axis=-1) - ob.radius_m
    if ob.shape == "box":
        q = np.abs(local) - 0.5 * np.asarray(ob.size_m)
    else:  # a cylinder along its own z
        q = np.stack([np.hypot(local[:, 0], local[:, 1]) - ob.radius_m, np.abs(local[:, 2]) - 0.5 * ob.length_m], -1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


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
        base = rot[:, parent] @ np.asarray(jp.rotation)
        rot[:, j] = base @ turn
        pos[:, j] = pos[:, parent] + rot[:, parent] @ np.asarray(jp.translation)
    return rot, pos


def lower_bounds(cell: Workcell, link_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower bounds [m] (n,) of :meth:`Workcell.distances` at link coordinates (n, 5) [rad]: of
    the obstacle distance, each moving body's covering spheres (:func:`_cover`) against each
    obstacle's own shape; of the tool–arm distance, the two bodies' bounding spheres (+inf
    where there is no pair)."""
    names = [g.name for g in cell.geom.geometryObjects]
    movers = [b for b in (*ARM_BODIES, "tool") if b in names]
    bodies = movers + [b for b in TOOL_ARM_BODIES if b not in movers]
    objects = [cell.geom.geometryObjects[names.index(b)] for b in bodies]
    covers = [_cover(go.geometry) for go in objects]
    local = np.stack([c @ np.asarray(go.placement.rotation).T + np.asarray(go.placement.translation)
                      for go, (c, _) in zip(objects, covers, strict=True)])  # (bodies, spheres, 3)
    q = link_to_urdf(np.asarray(link_rad, dtype=float)).reshape(-1, 5)
    rot, pos = _joint_frames(cell.model, q)
    joint = [go.parentJoint for go in objects]
    spheres = (rot[:, joint, None] * local[None, :, :, None, :]).sum(-1) + pos[:, joint, None]  # base frame
    m_ = len(movers)
    mover_r = np.repeat([r for _, r in covers[:m_]], local.shape[1])
    lb_o = np.full(len(q), np.inf)
    for ob in cell.task.obstacles:
        d = _signed_distance(spheres[:, :m_].reshape(-1, 3), ob, obstacle_matrix(ob, cell.frame))
        lb_o = np.minimum(lb_o, (d.reshape(len(q), -1) - mover_r).min(axis=1))
    spheres = list(np.swapaxes(spheres, 0, 1))
    lb_t = np.full(len(q), np.inf)
    for _, b in cell.tool_arm_pairs:  # bounding spheres: the tool is seldom near the arm
        t, k = bodies.index("tool"), bodies.index(b)
        apart = np.sqrt(np.sum((spheres[t].mean(axis=1) - spheres[k].mean(axis=1)) ** 2, axis=-1))
        lb_t = np.minimum(lb_t, apart - _radius(cell, "tool") - _radius(cell, b))
    return lb_o, lb_t


def _radius(cell: Workcell, body: str) -> float:
    """The bounding sphere's radius [m] of a body's primitive, about its centre."""
    return max(r for _, r in cell.pieces[body])


def _fulcrum_distances(cell: Workcell, link: np.ndarray, clearance_m: float) -> tuple[Distances, float]:
    """The fulcrums' distances for :func:`~irb6_plan.workcell.check_motion`: coal's where a
    fulcrum could be a violation, an end of an interval its lower bounds do not certify, or the
    nearest fulcrum; the lower bounds elsewhere, where they decide the same. With the smallest
    fulcrum distance to an obstacle [m] (exact)."""
    lb_o, lb_t = lower_bounds(cell, link)
    above = clearance_m + LOWER_BOUND_MARGIN_M
    need = (lb_o <= above) | (lb_t <= above)
    if len(link) > 1:
        delta = cell.bound_m(np.diff(link, axis=0))
        fail = (0.5 * (lb_o[:-1] + lb_o[1:] - delta) <= above) | (0.5 * (lb_t[:-1] + lb_t[1:] - 2 * delta) <= above)
        need[:-1] |= fail
        need[1:] |= fail
    do, dt = lb_o.copy(), lb_t.copy()
    po, pt = np.zeros(len(link), dtype=np.int64), np.zeros(len(link), dtype=np.int64)

    def exact(rows) -> None:
        d = cell.distances(link[rows])
        do[rows], po[rows], dt[rows], pt[rows] = d.obstacle_m, d.obstacle_pair, d.tool_arm_m, d.tool_arm_pair
        need[rows] = True

    exact(np.flatnonzero(need))
    best = float(do[need].min()) if need.any() else math.inf
    while True:  # the nearest fulcrum: exact wherever a bound is not above the nearest found
        rows = np.flatnonzero(~need & (lb_o <= best))
        if not len(rows):
            return Distances(do, po, dt, pt), best
        if best == math.inf:  # none yet: the lowest bound's first
            rows = rows[np.argmin(lb_o[rows])][None]
        exact(rows)
        best = min(best, float(do[rows].min()))


def _collisions(placed: Task, table) -> tuple[int, float]:
    """The violations [count] of every fulcrum and motion (as ``plan(on_collision="report")``
    finds them) and the smallest fulcrum clearance [m]."""
    cell = Workcell(placed)
    c = placed.generation.clearance_m
    fd, best = _fulcrum_distances(cell, table.link_rad, c)
    return len(check_motion(cell, table.t_s, table.link_rad, c, fulcrum=fd).violations), best


def _geometry(task: Task, cell) -> _Placed:
    """The planner's stages for one placement (as ``plan(verify=False, alternatives=False,
    on_collision="report")`` runs them), the counts that need the run's own records."""
    placed = placed_task(task, cell)
    row = {"x_m": float(cell[0]), "y_m": float(cell[1]), "z_m": float(cell[2]), "yaw_deg": float(cell[3])}
    try:
        run = _Run(placed, None, list(placed.generation.choices))
        mfps = resolve_mfps(run)
        main = main_fulcrums(run, mfps, None)
        check_corrections(run, main)
        table, _ = insert_aifps(run, main, mfps)
        check_timestamps(placed, table.t_s, table.segment)
        collisions, clearance = _collisions(placed, table) if placed.obstacles else (0, math.nan)
    except PlanError as exc:
        return _Placed(not_planned(row, exc))
    row.update(corrections=int(np.sum(table.corrected)), collisions=collisions, min_clearance_m=clearance,
               fulcrums=len(table), error="")
    return _Placed(row, table.link_rad, np.flatnonzero(table.kind != KIND_AIFP), placed)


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
    from .plan2 import plan  # the whole planner: a Trajectory for servo()
    from .servo import servo  # servo (toppra, scipy): only a study with --cycle needs it

    p.row.update(cycle_s="", cycle_limit="")
    if not p.row["feasible"]:
        return
    try:
        sp = servo(plan(p.task, verify=False, alternatives=False, on_collision="report"), timing="fastest")
    except PlanError as exc:
        p.row["error"] = printable(f"servo: {type(exc).__name__}: {exc}")
        return
    p.row.update(cycle_s=float(decimals([sp.summary.duration_s])[0]), cycle_limit=sp.summary.limiting.constraint)


def evaluate_cells(task: Task, cells, cycle: bool = False) -> list[dict]:
    """One row per cell of ``cells`` (k, 4): x, y, z [m], yaw [deg] (in order), the block's
    checks batched; with ``cycle`` the :data:`CYCLE_COLUMNS` too."""
    block = [_geometry(task, c) for c in np.asarray(cells, dtype=float).reshape(-1, 4)]
    _checks(block, task.tool, task.robot)
    if cycle:
        for p in block:
            _cycle(p)
    return [p.row for p in block]
