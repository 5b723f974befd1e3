"""PLAN2 from a validated task to a trajectory: the master segment of the paper's Figure 5,
as a short pipeline of named stages over a :class:`~irb6_plan.plan2.table.FulcrumTable`:

    resolve_mfps (the workpiece frame to the base frame) -> main_fulcrums (per segment: AFPs by
    formula (1), corrections, the Θ'5 window policy, refinements) -> check_corrections ->
    insert_aifps (formulas (2), (3), the tube test) -> check_collisions (only with obstacles:
    every fulcrum and the motion between them, docs/workcell.md) -> verify (Pinocchio) -> the
    trajectory and its summary.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field, fields, replace
from typing import Callable, Literal

import numpy as np

from ..actuators import controller_arrays, to_actuators
from ..errors import CollisionError, CorrectionError, FulcrumBoundError, PlanError, TaskError
from ..feasibility import feasibility_of
from ..guards import check_memory, check_timestamps
from ..kinematics import SingularState, singular_states
from ..params import Robot
from ..paths import SegmentPath, distance_to_chord
from ..pinocchio_model import IRb6Pinocchio
from ..report import build_summary
from ..rotations import euler_zyz_to_matrix, matrix_to_euler_zyz, rotation_angle, wrap_angle
from ..summary import (
    KIND_AFP,
    KIND_AIFP,
    KIND_MFP,
    Clearance,
    SegmentDivision,
    Violation,
    WindowAlternative,
    WindowAlternativeRefused,
    WindowCrossing,
)
from ..task import Task, validate_task
from ..task_io import with_robot
from ..trajectory import Trajectory
from ..workcell import Workcell, check_motion, fulcrums_in_base
from .aifp import initial_divisions_accurate, initial_divisions_rough, subdivide
from .mfp import ResolvedMFP, resolve_mfp
from .segment import SegmentJob, SegmentResult, locate_window, plan_segment, roll_twins_only, several_solutions
from .table import FulcrumTable
from .workspace import Choice, Chooser, SingularQuestion, choose_solution, nearest_solution

__all__ = ["STAGES", "StageHook", "aifp_orientation", "check_collisions", "check_corrections", "insert_aifps",
           "main_fulcrums", "merge_path_order", "nearest_points", "plan", "resolve_mfps", "verify_table"]

Progress = Callable[[int, int], None]
StageHook = Callable[[str], contextlib.AbstractContextManager]
"""Called with a stage's name (one of :data:`STAGES`), it returns the context manager that
:func:`plan` runs the stage inside (a benchmark measures each stage's memory with it)."""
STAGES = ("resolve_mfps", "main_fulcrums", "check_corrections", "window_alternative", "insert_aifps",
          "check_collisions", "verify_table", "feasibility", "build_summary")
"""The stages of :func:`plan`, in the order it runs them; ``window_alternative`` (the other Θ'5
window policy's plan, only where the window was met) and ``check_collisions`` (only with
obstacles) may not run."""


def _no_hook(name: str) -> contextlib.AbstractContextManager:
    return contextlib.nullcontext()


@dataclass
class _Run:
    """The plain state of one run: the task, who answers questions, and what was decided."""

    task: Task
    chooser: Chooser | None
    replay: list[int]
    choices: list[Choice] = field(default_factory=list)
    divisions: list[SegmentDivision] = field(default_factory=list)
    windows: list[WindowCrossing] = field(default_factory=list)
    planned: list = field(default_factory=list)  # each segment's _Planned (main_fulcrums)

    @property
    def src(self) -> str:
        return self.task.source

    def ask(self, question: SingularQuestion):
        """(answer, by) from the task's recorded choices, then the chooser; (None, "") leaves
        the question to the policy."""
        if self.replay:
            k = self.replay.pop(0)
            if not 0 <= k < len(question.alternatives):
                raise TaskError(f"answers {question.where} ({', '.join(question.states)}), which has only "
                                f"alternatives 0..{len(question.alternatives) - 1}", file=self.src,
                                key="generation.choices", value=k)
            return k, "task choices"
        if self.chooser is not None:
            return int(self.chooser(question)), getattr(self.chooser, "by", "user")
        return None, ""

    def choose(self, alternatives, previous, where, flags, mfp: int | None = None) -> np.ndarray:
        run = self

        def answer(q):
            k, by = run.ask(q)
            answer.by = by
            return k

        answer.by = "user"
        th, ch = choose_solution(alternatives, previous, self.task.generation.singular, where,
                                 SingularState.describe(flags), answer)
        self.choices.append(replace(ch, mfp=mfp))
        return th


def plan(task: Task, *, chooser: Chooser | None = None, progress: Progress | None = None,
         verify: bool = True, alternatives: bool = True,
         on_collision: Literal["error", "report"] = "error", robot: Robot | str | None = None,
         stage_hook: StageHook | None = None) -> Trajectory:
    """Run PLAN2 on ``task`` and return the :class:`~irb6_plan.trajectory.Trajectory`.

    ``robot`` (a :class:`~irb6_plan.params.Robot` or its name, "irb6" or "irp6p"): the arm of
    a task that does not name one (no ``[robot]`` in its file, or a hand-built task on the
    default IRb-6); a task whose file names another arm is a :class:`~irb6_plan.errors.TaskError`
    (:func:`~irb6_plan.task_io.with_robot`, the rule of the command line's ``--robot``).

    ``chooser`` answers singular-state questions interactively (after the task's recorded
    ``generation.choices``; else the task's policies); ``progress(done, total)`` is called per
    segment; ``verify`` runs the Pinocchio check of every fulcrum (forward kinematics and the
    smallest Jacobian singular value); ``alternatives`` plans, where the Θ'5 window was met,
    the other window policy too, so that the summary can say what it would change;
    ``on_collision`` is what a fulcrum or a motion closer to an obstacle than the clearance does:
    ``"error"`` (:class:`~irb6_plan.errors.CollisionError`) or ``"report"`` (listed in the
    summary's ``clearance.violations``; the placement study counts them). ``stage_hook(name)``
    gives the context manager each stage of :data:`STAGES` runs inside (none by default).
    Raises the package's errors (:class:`~irb6_plan.errors.PlanError` subclasses) only.
    """
    if on_collision not in ("error", "report"):
        raise TaskError("plan()'s argument must be 'error' or 'report'", key="on_collision", value=on_collision)
    task = with_robot(validate_task(task), robot)  # a Task is valid as built; validate_task refuses a non-Task
    run = _Run(task, chooser, list(task.generation.choices))
    stage = stage_hook or _no_hook
    with stage("resolve_mfps"):
        mfps = resolve_mfps(run)
    other = _OtherPolicy(task) if alternatives and _OtherPolicy.applies(task, chooser) else None
    with stage("main_fulcrums"):
        main = main_fulcrums(run, mfps, progress, other)
    with stage("check_corrections"):
        check_corrections(run, main)
    window_alt = None  # the other window policy's plan, before this run's AIFPs: its peak is not added to theirs
    if alternatives and run.windows:
        with stage("window_alternative"):
            window_alt = _window_alternative(task, run, mfps, main, other)
    del other
    with stage("insert_aifps"):
        table, aifp_info = insert_aifps(run, main, mfps)
        del main
    check_timestamps(task, table.t_s, table.segment)
    fulcrum_clearance_m, clearance = np.full(len(table), np.nan), None
    if task.obstacles:
        with stage("check_collisions"):
            fulcrum_clearance_m, clearance = check_collisions(run, table, on_collision)
    with stage("verify_table"):
        arrays = {**verify_table(table, task, verify), "clearance_m": fulcrum_clearance_m}
        del table
        arrays.update(controller_arrays(task.robot, arrays["link_rad"]))  # the record is built whole
    with stage("feasibility"):
        feasible = _feasibility(task, arrays)
    with stage("build_summary"):
        summary = build_summary(task, arrays, mfps, run.divisions, run.choices, aifp_info, run.windows, window_alt,
                                feasible, clearance)
    return Trajectory(task=task, summary=summary, **arrays)


def _feasibility(task: Task, arrays: dict):
    """Each axis's peak speed and acceleration at the task's own times against the limits
    (:func:`irb6_plan.feasibility.feasibility`), for the summary."""
    return feasibility_of(arrays["t_s"], arrays["actuator_rad"], arrays["link_rad"], task.limits).record()


# ----------------------------------------------------------------------------- stages


def resolve_mfps(run: _Run) -> list[ResolvedMFP]:
    """Each MFP's Euler angles, the constraint check and its admissible link coordinates."""
    g = run.task.generation
    return [resolve_mfp(i, f, run.task.tool, g.effective_constraint_tol_m, f"{run.src}: fulcrum[{i}]",
                        np.deg2rad(run.task.effective_df_deg), robot=run.task.robot)
            for i, f in enumerate(fulcrums_in_base(run.task))]


def _pick_mfp(run: _Run, m: ResolvedMFP, previous: np.ndarray) -> np.ndarray:
    if len(m.alternatives) == 1:
        return m.alternatives[0]
    if run.task.robot.limits.roll_coupling and roll_twins_only(m.alternatives):  # the IRp-6's Θ'5 twins
        return nearest_solution(m.alternatives, previous)
    return run.choose(m.alternatives, previous, f"{run.src}: fulcrum[{m.number}]",
                      int(singular_states(m.alternatives[0], robot=run.task.robot)), mfp=m.number)


def _rows(seg: int, res: SegmentResult, end_seg: int, key0: float) -> FulcrumTable:
    """Table rows of a segment's samples: its interior AFPs and its end MFP (views of the
    samples' rows 1 on: :meth:`FulcrumTable.concat` copies them)."""
    sm = res.samples
    rows = slice(1, len(sm.f))
    n = len(sm.f) - 1
    last = np.zeros(n, dtype=np.intp)
    last[-1] = 1
    kinds = np.array([KIND_AFP, KIND_MFP])[last]
    segs = np.where(last == 1, end_seg, seg).astype(np.int64)
    return FulcrumTable(kind=kinds, segment=segs, t_s=sm.t_s[rows], position_m=sm.position_m[rows],
                        ideal_m=sm.ideal_m[rows], euler_rad=sm.euler_rad[rows], link_rad=sm.theta[rows],
                        corrected=sm.corrected[rows], turned_rad=sm.turned_rad[rows], orientation_error_rad=np.zeros(n),
                        s=sm.s[rows], key=key0 + np.arange(1, n + 1, dtype=float))


@dataclass(frozen=True)
class _Planned:
    """One segment as planned: its arrival link coordinates [rad] (5,), its rows [start, stop)
    of the main table (its AFPs and end MFP) and its window decision."""

    start_theta: np.ndarray
    rows: tuple[int, int]
    window: WindowCrossing | None


def _segment_job(run: _Run, mfps: list[ResolvedMFP], i: int, theta: np.ndarray, total: int) -> SegmentJob:
    task, g = run.task, run.task.generation
    a, b, seg = mfps[i], mfps[i + 1], task.segments[i]
    return SegmentJob(i, SegmentPath(seg.shape, a.position_m, b.position_m), a, b, seg.dt_s, task.tool, theta, g.kind,
                      g.dp_m, np.deg2rad(task.effective_df_deg), g.window, g.max_fulcrums, total, run.src, task.robot,
                      g.max_correction_m)


def _plan_one(run: _Run, mfps: list[ResolvedMFP], job: SegmentJob, way=None) -> SegmentResult:
    """Segment ``job.index`` planned (:func:`plan_segment`), its choices made in path order and
    its end MFP picked (into its samples' last row); the window event recorded in ``run``."""
    task = run.task
    res = plan_segment(job, run.ask, way)
    if res.window is not None:  # the question's place in the record of choices; its times below
        run.choices.append(Choice("", ["theta5_window"], [], ("jump", "stay").index(res.window.chosen), res.window.by))
        window_choice = len(run.choices) - 1
    sm = res.samples
    for r, alts, flags in several_solutions(job, sm):  # degenerate states: choose in path order
        if task.robot.limits.roll_coupling and roll_twins_only(alts):  # the IRp-6's Θ'5 twins: continuity
            sm.theta[r] = nearest_solution(alts, sm.theta[r - 1])
            continue
        sm.theta[r] = run.choose(alts, sm.theta[r - 1], f"{job.where(float(sm.t_s[r]))} (AFP)", flags)
    sm.theta[-1] = _pick_mfp(run, mfps[job.index + 1], sm.theta[-2])
    if res.window is not None:  # one span for the event: where the final fulcrums wrap
        window = locate_window(job, sm, res.window)
        run.windows.append(window)
        run.choices[window_choice] = replace(run.choices[window_choice], where=job.where(*window.t_s))
    sm.euler_rad[-1] = mfps[job.index + 1].euler_rad  # the MFP as given (the samples continue it by whole turns)
    run.divisions.append(res.division)
    return res


def main_fulcrums(run: _Run, mfps: list[ResolvedMFP], progress: Progress | None,
                  other: _OtherPolicy | None = None) -> FulcrumTable:
    """MFPs and AFPs in path order, segment by segment (:func:`plan_segment`); each segment's
    record (:class:`_Planned`) into ``run.planned``, and into ``other`` (the other window
    policy's plan, kept beside) where given."""
    task = run.task
    theta = _pick_mfp(run, mfps[0], run.task.robot.home_rad)
    m0 = mfps[0]
    parts = [FulcrumTable(kind=np.array([KIND_MFP]), segment=np.array([0]), t_s=np.array([m0.time_s]),
                          position_m=m0.position_m[None], ideal_m=m0.position_m[None], euler_rad=m0.euler_rad[None],
                          link_rad=theta[None], corrected=np.array([False]), turned_rad=np.zeros(1),
                          orientation_error_rad=np.zeros(1), s=np.zeros(1), key=np.zeros(1))]
    total, nseg = 1, len(task.segments)
    for i in range(nseg):
        res = _plan_one(run, mfps, _segment_job(run, mfps, i, theta, total))
        way, res = res.other, replace(res, other=None)
        sm = res.samples
        rec = _Planned(theta, (total, total + len(sm.f) - 1), res.window)
        run.planned.append(rec)
        if other is not None:  # before this segment's rows come: the other way's samples go first
            other.segment(mfps, i, rec, sm, way)
        del way
        parts.append(_rows(i, res, min(i + 1, nseg - 1), float(total)))
        theta = sm.theta[-1].copy()
        total += len(sm.f) - 1
        del res, sm  # the segment's samples go before the next segment's (or the concatenation) come
        if progress is not None:
            progress(i + 1, nseg)
    return FulcrumTable.concat(parts)


def check_corrections(run: _Run, main: FulcrumTable) -> None:
    """Stop where the largest correction exceeds ``generation.max_correction`` [m]."""
    limit = run.task.generation.max_correction_m
    if limit is None or not main.corrected.any():
        return
    moved = np.linalg.norm(main.position_m - main.ideal_m, axis=-1)
    k = int(np.argmax(moved))
    if moved[k] > limit:
        raise CorrectionError(
            f"{run.src}: segment[{int(main.segment[k])}]: the working-space correction at t = {main.t_s[k]:.6f} s "
            f"moves the tool point {moved[k]:.6g} m from the ideal path, more than generation.max_correction = "
            f"{limit:g} m ({int(main.corrected.sum())} fulcrums corrected)")


def check_collisions(run: _Run, table: FulcrumTable, on_collision: str = "error") -> tuple[np.ndarray, Clearance]:
    """Every fulcrum and the motion between neighbouring fulcrums (linear in actuator
    coordinates) against the obstacles and ``generation.clearance``, certified
    (:func:`irb6_plan.workcell.check_motion`). A violation stops the run
    (:class:`CollisionError`, naming the obstacle, the link and the time) unless
    ``on_collision`` is "report". Fulcrums are not moved around obstacles: the corrections of
    the joint limits know nothing of them (docs/workcell.md). Returns each fulcrum's clearance
    [m] (n,) and the summary's record of them."""
    task = run.task
    c = task.generation.clearance_m
    cell = Workcell(task)
    mc = check_motion(cell, table.t_s, table.link_rad, c)
    fd = mc.fulcrum
    if mc.violations and on_collision == "error":
        v = mc.violations[0]
        raise CollisionError(f"{run.src}: {_describe_violation(table, v, c)}"
                             + (f" ({len(mc.violations) - 1} more)" if len(mc.violations) > 1 else "")
                             + "; the planner does not move fulcrums around obstacles: move the path, the "
                             "workpiece frame or the obstacle", violations=mc.violations)
    k = int(np.argmin(fd.obstacle_m))
    kt = int(np.argmin(fd.tool_arm_m))
    m = int(np.argmin(mc.interval_lower_m)) if len(mc.interval_lower_m) else None
    arm = bool(cell.tool_arm_pairs)
    return fd.obstacle_m, Clearance(
        clearance_m=c,
        min_m=float(fd.obstacle_m[k]), min_index=k + 1, min_t_s=float(table.t_s[k]),
        min_pair=tuple(cell.obstacle_pairs[int(fd.obstacle_pair[k])]),
        motion_min_m=float(mc.interval_lower_m[m]) if m is not None else None,
        motion_min_between=(m + 1, m + 2) if m is not None else None,
        tool_arm_min_m=float(fd.tool_arm_m[kt]) if arm else None,
        tool_arm_min_index=kt + 1 if arm else None,
        tool_arm_min_pair=tuple(cell.tool_arm_pairs[int(fd.tool_arm_pair[kt])]) if arm else None,
        radii_m_per_rad=tuple(cell.radii_m_per_rad.tolist()),
        evaluations=mc.evaluations,
        violations=tuple(Violation(v["where"], tuple(r + 1 for r in v["rows"]), v["t_s"],
                                   None if v["pair"] is None else tuple(v["pair"]), v.get("against"),
                                   v["distance_m"], v["certified"]) for v in mc.violations),
    )


def _describe_violation(table: FulcrumTable, v: dict, clearance: float) -> str:
    r0, r1 = v["rows"]
    who = ("the motion cannot be certified clear" if v["pair"] is None else
           f"{v['pair'][0]} is {v['distance_m']:.4g} m from "
           + (f"obstacle '{v['pair'][1]}'" if v["against"] == "obstacle" else f"the arm's {v['pair'][1]}"))
    if v["where"] == "fulcrum":
        where = f"fulcrum {r0 + 1} ({table.kind[r0]}, t = {v['t_s']:.6f} s)"
    else:
        where = (f"the motion between fulcrums {r0 + 1} and {r1 + 1} (t = {table.t_s[r0]:.6f} s and "
                 f"{table.t_s[r1]:.6f} s), at t ≈ {v['t_s']:.6f} s")
    return f"{where}: {who}, closer than generation.clearance = {clearance:g} m (a collision)"


def insert_aifps(run: _Run, main: FulcrumTable, mfps) -> tuple[FulcrumTable, dict | None]:
    """Rough and accurate generation: AIFPs by formula (2) or (3) and the tube test, on every
    interval, corrected or not; they are merged into path order."""
    task, g = run.task, run.task.generation
    if g.kind == "free":
        return main, None
    act = to_actuators(main.link_rad, robot=task.robot)
    dxx = np.abs(np.diff(act, axis=0))
    xx = np.rad2deg(np.max(dxx, axis=-1))
    if g.kind == "rough":
        n0 = initial_divisions_rough(xx, g.dfw_deg, robot=task.robot)
    else:
        n0 = initial_divisions_accurate(xx, np.abs(np.diff(main.link_rad, axis=0)), g.dfw_deg, g.dp_m, task.tool,
                                        robot=task.robot)
    budget = g.max_fulcrums - len(main)
    if int(n0.sum()) > budget:
        raise FulcrumBoundError(
            f"{run.src}: formula ({'2' if g.kind == 'rough' else '3'}) asks for {int(n0.sum())} AIFPs; with "
            f"{len(main)} MFPs and AFPs that exceeds generation.max_fulcrums = {g.max_fulcrums}: raise it, or "
            "raise DFW (and DP for accurate generation)")
    check_memory(len(main) + int(n0.sum()), f"formula ({'2' if g.kind == 'rough' else '3'}) asks for "
                 f"{int(n0.sum())} AIFPs", run.src)
    batch = subdivide(act[:-1], act[1:], main.position_m[:-1], main.position_m[1:], n0, g.dp_m, task.tool,
                      budget, run.src, robot=task.robot)
    m, f = batch.interval, batch.fraction
    outside = ~task.robot.limits.contains(batch.link)
    if outside.any():  # cannot happen between admissible ends (docs/plan2.md); a guard, not a correction
        raise PlanError(f"{run.src}: an AIFP left the joint limits between admissible fulcrums (a bug; please report)")
    ref = main.euler_rad[m] + f[:, None] * wrap_angle(main.euler_rad[m + 1] - main.euler_rad[m])
    seg = main.segment[m]  # an MFP row carries the segment it starts
    s_lo = np.where(main.kind[m] == KIND_MFP, 0.0, main.s[m])
    s_hi = np.where(main.kind[m + 1] == KIND_MFP, 1.0, main.s[m + 1])
    ideal = np.empty((len(m), 3))
    # The AIFPs are in interval order, so each segment's are one run of rows: slices, not gathers.
    if np.all(seg[1:] >= seg[:-1]):
        b = np.searchsorted(seg, np.arange(len(task.segments) + 1))
        runs = [slice(b[k], b[k + 1]) if b[k] < b[k + 1] else None for k in range(len(task.segments))]
    else:  # not in segment order (a guard): the rows of each segment by mask
        runs = [(seg == k) if (seg == k).any() else None for k in range(len(task.segments))]
    for k, (sg, sel) in enumerate(zip(task.segments, runs, strict=True)):
        if sel is None:
            continue
        path = SegmentPath(sg.shape, mfps[k].position_m, mfps[k + 1].position_m)
        ideal[sel] = nearest_points(path, batch.pose[sel, :3, 3], s_lo[sel], s_hi[sel])
    del s_lo, s_hi
    euler, ori_err = aifp_orientation(batch.pose, ref)
    del ref
    aifps = {"segment": seg, "position_m": batch.pose[:, :3, 3].copy(), "ideal_m": ideal, "euler_rad": euler,
             "link_rad": batch.link, "orientation_error_rad": ori_err}
    info = {"initial_N": batch.initial, "final_N": batch.divisions}
    del batch, euler, ori_err, ideal, seg  # the (K, 4, 4) poses and actuator rows go before the other columns come
    aifps.update({
        "kind": np.full(len(m), KIND_AIFP), "t_s": main.t_s[m] + f * (main.t_s[m + 1] - main.t_s[m]),
        "corrected": np.zeros(len(m), dtype=bool), "turned_rad": np.zeros(len(m)), "s": np.full(len(m), np.nan),
        "key": main.key[m] + f})
    return merge_path_order(main, aifps), info


AIFP_CHUNK = 16384
"""AIFPs whose Euler angles and orientation errors are computed at a time (bounded temporaries)."""


def aifp_orientation(pose: np.ndarray, ref: np.ndarray, chunk: int = AIFP_CHUNK) -> tuple[np.ndarray, np.ndarray]:
    """The AIFPs' Euler angles (K, 3) [rad] (the representation nearest the interpolated
    ``ref`` (K, 3) [rad]) and their angle [rad] from the interpolated orientation, from the
    tool poses (K, 4, 4): ``matrix_to_euler_zyz(R, reference=ref)`` and ``rotation_angle(R,
    euler_zyz_to_matrix(ref))``, row by row the same arithmetic, ``chunk`` rows at a time so
    that their (K, 3, 3) temporaries stay a few MB (tested against the whole to 1e-12)."""
    k = len(pose)
    euler, err = np.empty((k, 3)), np.empty(k)
    for a in range(0, k, max(1, int(chunk))):
        b = min(a + max(1, int(chunk)), k)
        rot = pose[a:b, :3, :3]
        euler[a:b] = matrix_to_euler_zyz(rot, reference=ref[a:b])
        err[a:b] = rotation_angle(rot, euler_zyz_to_matrix(ref[a:b]))
    return euler, err


def nearest_points(path: SegmentPath, points: np.ndarray, s_lo: np.ndarray, s_hi: np.ndarray,
                   chunk: int = AIFP_CHUNK) -> np.ndarray:
    """``path.nearest_point(points, s_lo, s_hi)`` (K, 3) [m], ``chunk`` rows at a time: the
    row-wise arithmetic is the same, the (K, 16, 3) polyline temporaries stay a few MB.
    ``points`` may be a strided view (the AIFPs' poses): each block is copied contiguous, as a
    gather would give it, so that numpy takes the same loops."""
    out = np.empty((len(points), 3))
    step = max(1, int(chunk))
    for a in range(0, len(points), step):
        b = min(a + step, len(points))
        out[a:b] = path.nearest_point(np.ascontiguousarray(points[a:b]), np.ascontiguousarray(s_lo[a:b]),
                                      np.ascontiguousarray(s_hi[a:b]))
    return out


def merge_path_order(main: FulcrumTable, aifps: dict) -> FulcrumTable:
    """``FulcrumTable.concat([main, FulcrumTable(**aifps)])`` in path order (stable by
    ``key``), one column at a time: each AIFP column is dropped from ``aifps`` once merged, so
    the merge holds one table and a column, not two tables."""
    order = np.argsort(np.concatenate([main.key, aifps["key"]]), kind="stable")
    merged = {}
    for fl in fields(FulcrumTable):
        merged[fl.name] = np.concatenate([getattr(main, fl.name), aifps.pop(fl.name)])[order]
    return FulcrumTable(**merged)


def verify_table(table: FulcrumTable, task: Task, verify: bool) -> dict:
    """The trajectory's arrays, each fulcrum checked with Pinocchio (forward kinematics of the
    URDF against the fulcrum's external coordinates, and the smallest Jacobian singular value)."""
    aifp = table.kind == KIND_AIFP
    robot = task.robot
    path_d = _by_rows(lambda p, q: np.linalg.norm(p - q, axis=-1), table.position_m, table.ideal_m)
    return {
        "kind": table.kind, "segment": table.segment, "t_s": table.t_s, "position_m": table.position_m,
        "euler_rad": table.euler_rad, "link_rad": table.link_rad,
        "actuator_rad": _by_rows(lambda t: to_actuators(t, robot=robot), table.link_rad),
        "corrected": table.corrected, "ideal_m": table.ideal_m,
        "correction_m": np.where(table.corrected, path_d, 0.0),
        "path_distance_m": path_d, "tube_distance_m": _chord_distances(table, aifp),
        "orientation_error_rad": table.orientation_error_rad, "turned_rad": table.turned_rad,
        "states": _by_rows(lambda t: singular_states(t, robot=robot), table.link_rad),
        **_pinocchio_checks(table, task, verify),
    }


PINOCCHIO_COLUMNS = {"pinocchio_position_error_m": "position_error_m",
                     "pinocchio_orientation_error_rad": "orientation_error_rad", "sigma_min": "sigma_min"}
"""The trajectory's columns of the Pinocchio check, each with its field of the check's
:class:`~irb6_plan.pinocchio_model.Verification`."""


def _pinocchio_checks(table: FulcrumTable, task: Task, verify: bool) -> dict:
    """The Pinocchio check's columns (:data:`PINOCCHIO_COLUMNS`), one pass a fulcrum,
    :data:`~irb6_plan.pinocchio_model.VERIFY_CHUNK` fulcrums at a time (bounded temporaries);
    NaN without ``verify``."""
    n = len(table)
    if not verify:
        return {k: np.full(n, np.nan) for k in PINOCCHIO_COLUMNS}
    model = IRb6Pinocchio(task.tool, robot=task.robot)
    checked = model.verify_zyz(table.link_rad, table.position_m, table.euler_rad, sigma_min=True)
    return {k: getattr(checked, f) for k, f in PINOCCHIO_COLUMNS.items()}


TABLE_CHUNK = 8192
"""Rows a block of :func:`verify_table`'s row-wise functions (actuator coordinates, singular
states, distances): their temporaries stay a few MB, whatever the fulcrum count."""


def _by_rows(fn, *arrays: np.ndarray, chunk: int | None = None) -> np.ndarray:
    """``fn(*arrays)`` block by block: ``fn`` acts row by row, so the result is the whole
    arrays' to the last bit, with temporaries of a block's size (the blocks concatenated)."""
    chunk = TABLE_CHUNK if chunk is None else chunk
    n = len(arrays[0])
    return np.concatenate([fn(*(x[a:a + chunk] for x in arrays)) for a in range(0, n, chunk)])


def _chord_distances(table: FulcrumTable, aifp: np.ndarray, chunk: int | None = None) -> np.ndarray:
    """Each fulcrum's distance [m] from the chord between the MFP/AFP rows around it (0 at an
    MFP or AFP: the chord's end), a block of AIFPs at a time."""
    chunk = TABLE_CHUNK if chunk is None else chunk
    main_rows = np.flatnonzero(~aifp)
    rows = np.flatnonzero(aifp)
    pos = table.position_m

    def block(r: np.ndarray) -> np.ndarray:
        k = np.searchsorted(main_rows, r)
        return distance_to_chord(pos[r], pos[main_rows[k - 1]], pos[main_rows[k]])

    if not len(rows):
        return np.zeros(len(table))
    distances = np.concatenate([block(rows[a:a + chunk]) for a in range(0, len(rows), chunk)])
    return np.bincount(rows, weights=distances, minlength=len(table))  # 0 + each AIFP's distance: exact


def _window_alternative(task: Task, run: _Run, mfps: list[ResolvedMFP], main: FulcrumTable,
                        other: _OtherPolicy | None = None) -> WindowAlternative | WindowAlternativeRefused:
    """What the other Θ'5 window policy would give: its fulcrum count and Θ'5 range, or why
    it cannot be planned: from ``other`` (:class:`_OtherPolicy`, kept beside the run) where it
    was, else ``plan()`` of the task with that policy."""
    chosen = {w.chosen for w in run.windows}
    policy = "stay" if "jump" in chosen else "jump"
    alt_task = replace(task, generation=replace(task.generation, window=policy, choices=()))
    try:
        quick = other.result(mfps, main) if other is not None else None
        if quick is not None:
            return WindowAlternative(policy, *quick)
        alt = plan(alt_task, verify=False, alternatives=False)
    except PlanError as exc:
        return WindowAlternativeRefused(policy, str(exc))
    link5 = np.rad2deg(alt.link_rad[:, 4])
    return WindowAlternative(policy, len(alt), (float(link5.min()), float(link5.max())),
                             (float(np.rad2deg(alt.actuator_rad[:, 4].min())),
                              float(np.rad2deg(alt.actuator_rad[:, 4].max()))))


class _OtherPolicy:
    """The other Θ'5 window policy's plan of a free run without obstacles that the policies
    decide (no chooser, no recorded choices), kept beside the run's own, segment by segment:
    a segment that starts as the run's did and met no window has its rows; one that met the
    window on its initial samples is planned the other way from the samples that decided
    (``SegmentResult.other``); from the first segment that starts otherwise on, the segments
    are planned again, after the run's (:meth:`result`). Only the summary's figures are kept."""

    def __init__(self, task: Task):
        policy = "stay" if task.generation.window == "jump" else "jump"
        self.task = replace(task, generation=replace(task.generation, window=policy, choices=()))
        self.run = _Run(self.task, None, [])
        self.theta, self.total, self.resume = None, 1, None
        self.pieces: list = []  # in path order: rows (start, stop) of the run's table, or an _AltRows
        self.refused: PlanError | None = None

    @staticmethod
    def applies(task: Task, chooser: Chooser | None) -> bool:
        g = task.generation
        return chooser is None and not g.choices and g.kind == "free" and not task.obstacles and g.window != "error"

    def segment(self, mfps: list[ResolvedMFP], i: int, rec: _Planned, sm, way) -> None:
        """Segment ``i`` of the run planned (``rec``, its final samples ``sm``; ``way``: its
        ``SegmentResult.other``): the other policy's segment, where it can be had now."""
        if self.theta is None:
            self.theta = rec.start_theta.copy()
        if self.refused is not None or self.resume is not None:
            return
        if not (np.array_equal(self.theta, rec.start_theta) and self.total <= rec.rows[0]) or (
                rec.window is not None and way is None):
            self.resume = i
            return
        if rec.window is None:
            self.pieces.append(rec.rows)
            self.theta, self.total = sm.theta[-1].copy(), self.total + rec.rows[1] - rec.rows[0]
            return
        policy = self.task.generation.window
        self._plan(mfps, i, (replace(rec.window, chosen=policy, by=f"policy {policy}"), way))

    def _plan(self, mfps: list[ResolvedMFP], i: int, way=None) -> None:
        try:
            sm = _plan_one(self.run, mfps, _segment_job(self.run, mfps, i, self.theta, self.total), way).samples
        except PlanError as exc:
            self.refused = exc
            return
        self.pieces.append(_AltRows(sm.theta[1:], sm.position_m[1:], sm.ideal_m[1:], sm.t_s[1:], sm.corrected[1:],
                                    self.task.robot))
        self.theta, self.total = sm.theta[-1].copy(), self.total + len(sm.f) - 1

    def result(self, mfps: list[ResolvedMFP], main: FulcrumTable):
        """(fulcrum count, Θ'5 range [deg], motor 5 range [deg]) of ``plan(self.task,
        verify=False)``, after the run's segments (``main``: its table); raises its PlanError;
        None where that plan would refuse after its segments (a correction beyond
        ``generation.max_correction``, times that do not increase): ``plan()`` says why."""
        for i in range(self.resume if self.resume is not None else len(self.task.segments), len(self.task.segments)):
            if self.refused is None:
                self._plan(mfps, i)
        if self.refused is not None:
            raise self.refused
        r = slice(0, 1)
        acc = _AltRows(main.link_rad[r], main.position_m[r], main.ideal_m[r], main.t_s[r], main.corrected[r],
                       self.task.robot)
        for piece in self.pieces:
            if isinstance(piece, tuple):
                r = slice(*piece)
                piece = _AltRows(main.link_rad[r], main.position_m[r], main.ideal_m[r], main.t_s[r],
                                 main.corrected[r], self.task.robot)
            acc.join(piece)
        limit = self.task.generation.max_correction_m
        if not acc.increasing or (limit is not None and acc.corrected and acc.moved_m > limit):
            return None
        return acc.count, acc.link5_deg, acc.motor5_deg


class _AltRows:
    """Rows of a table (link coordinates, positions, ideal points, times, corrected), kept as
    their count, Θ'5 and motor 5 ranges [rad], largest correction [m] and time order
    (:class:`_OtherPolicy`); :meth:`join` appends the rows after them."""

    def __init__(self, link, position, ideal, t_s, corrected, robot: Robot):
        m5 = _by_rows(lambda t: to_actuators(t, robot=robot)[:, 4], link)
        moved = _by_rows(lambda p, q: np.linalg.norm(p - q, axis=-1), position, ideal)
        self.count = len(t_s)
        self.lo5, self.hi5 = float(link[:, 4].min()), float(link[:, 4].max())
        self.lo_m5, self.hi_m5 = float(m5.min()), float(m5.max())
        self.moved_m, self.corrected = float(moved.max()), bool(corrected.any())
        self.first_t, self.last_t = float(t_s[0]), float(t_s[-1])
        self.increasing = bool(np.all(np.diff(t_s) > 0))

    def join(self, after: _AltRows) -> None:
        self.increasing = self.increasing and after.increasing and after.first_t > self.last_t
        self.count, self.last_t = self.count + after.count, after.last_t
        self.lo5, self.hi5 = min(self.lo5, after.lo5), max(self.hi5, after.hi5)
        self.lo_m5, self.hi_m5 = min(self.lo_m5, after.lo_m5), max(self.hi_m5, after.hi_m5)
        self.moved_m, self.corrected = max(self.moved_m, after.moved_m), self.corrected or after.corrected

    @property
    def link5_deg(self) -> tuple[float, float]:
        return float(np.rad2deg(self.lo5)), float(np.rad2deg(self.hi5))

    @property
    def motor5_deg(self) -> tuple[float, float]:
        return float(np.rad2deg(self.lo_m5)), float(np.rad2deg(self.hi_m5))
