"""PLAN2 from a validated task to a trajectory: the master segment of the paper's Figure 5.

MFPs (constraint check, closed-form inverse) -> AFPs of each segment (formula (1), the
constraint for Φ, working-space check and correction) -> actuator coordinates -> AIFPs for
rough and accurate generation (formulas (2), (3) and the tube test) -> the trajectory, each
fulcrum verified with Pinocchio.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..actuators import to_actuators
from ..errors import FulcrumBoundError, TubeError
from ..kinematics import (
    SingularState,
    clamp_into_limits,
    forward_kinematics,
    inverse_kinematics,
    singular_states,
)
from ..params import HOME_LINK_DEG, LIMITS
from ..paths import SegmentPath
from ..rotations import euler_zyz_to_matrix, matrix_to_euler_zyz, rotation_angle, wrap_angle
from ..task import Task
from ..trajectory import KIND_AFP, KIND_AIFP, KIND_MFP, Trajectory, build_summary
from .afp import afp_divisions, afp_external
from .aifp import initial_divisions_accurate, initial_divisions_rough, probe_tube, subdivide
from .mfp import pose_matrix, resolve_mfp, unique_rows
from .workspace import Chooser, choose_solution, nearest_solution

__all__ = ["plan"]

Progress = Callable[[int, int], None]

MAX_HALVINGS = 30
"""How often an AFP interval may be halved to keep the actuator-space motion in the tube."""


def plan(task: Task, *, chooser: Chooser | None = None, progress: Progress | None = None,
         verify: bool = True) -> Trajectory:
    """Run PLAN2 on ``task`` and return the :class:`~irb6_plan.trajectory.Trajectory`.

    ``chooser`` answers singular-state questions interactively (else the task's policy);
    ``progress(done, total)`` is called per segment; ``verify`` runs the Pinocchio check of
    every fulcrum (forward kinematics and the smallest Jacobian singular value).
    Raises the package's errors (:class:`~irb6_plan.errors.PlanError` subclasses) only.
    """
    tool, g = task.tool, task.generation
    src = task.source
    max_f = g.max_fulcrums
    df_rad = np.deg2rad(g.df_deg)
    mfps = [resolve_mfp(i, f, tool, g.constraint_tolerance_m, f"{src}: fulcrum[{i}]")
            for i, f in enumerate(task.fulcrums)]
    choices = []
    corrections = []
    # Rows of the main fulcrums (MFP and AFP) in path order.
    kind: list[np.ndarray] = []
    seg_of: list[np.ndarray] = []
    t_s: list[np.ndarray] = []
    pos: list[np.ndarray] = []
    ideal: list[np.ndarray] = []
    eul: list[np.ndarray] = []
    link: list[np.ndarray] = []
    corrected: list[np.ndarray] = []
    divisions = []

    def pick_mfp(m, previous):
        where = f"{src}: fulcrum[{m.number}]"
        if len(m.alternatives) == 1:
            return m.alternatives[0]
        flags = int(singular_states(m.alternatives[0]))
        th, ch = choose_solution(m.alternatives, previous, g.singular, where,
                                 SingularState.describe(flags), chooser)
        choices.append(ch)
        return th

    prev = np.deg2rad(np.array(HOME_LINK_DEG))
    th0 = pick_mfp(mfps[0], prev)
    kind.append(np.array([KIND_MFP]))
    seg_of.append(np.array([0]))
    t_s.append(np.array([mfps[0].time_s]))
    pos.append(mfps[0].position_m[None])
    ideal.append(mfps[0].position_m[None])
    eul.append(mfps[0].euler_rad[None])
    link.append(th0[None])
    corrected.append(np.array([False]))
    prev = th0
    interval_seg: list[np.ndarray] = []
    interval_s: list[np.ndarray] = []
    total = 1
    nseg = len(task.segments)
    for i, seg in enumerate(task.segments):
        a, b = mfps[i], mfps[i + 1]
        path = SegmentPath(seg.shape, a.position_m, b.position_m)
        div = afp_divisions(path, a.euler_rad, b.euler_rad, a.time_s, b.time_s, seg.dt_s,
                            df_rad, g.dp_m, max_f)
        if total + div.n > max_f:
            raise FulcrumBoundError(
                f"{src}: segment[{i}]: formula (1) asks for {div.n} AFP intervals (limited by "
                f"{div.limiting}); with the {total} fulcrums before it that exceeds "
                f"generation.max_fulcrums = {max_f}: raise it, or raise DP, DF or dT"
            )
        divisions.append({"segment": i, "shape": seg.shape, "n": div.n, "limiting": div.limiting,
                          "terms": div.terms, "length_m": path.length_m})
        fractions = np.arange(div.n + 1) / div.n
        refined = 0
        while True:
            s, p, e, t, th, fixed, pos_out, e_out, seg_corr, ik = _segment_fulcrums(
                path, a, b, fractions, tool, i)
            if g.kind == "free":
                break
            th_b = nearest_solution(b.alternatives, th[-1] if len(th) else prev)
            ends = np.vstack([link[-1][-1:], th, th_b[None]])
            pts = np.vstack([pos[-1][-1:], pos_out, b.position_m[None]])
            act = to_actuators(ends)
            leaves = probe_tube(act[:-1], act[1:], pts[:-1], pts[1:], g.dp_m, tool)
            # Next to a corrected fulcrum (off the path) there is no tube to keep.
            off = np.concatenate([[False], fixed, [False]])
            leaves &= ~(off[:-1] | off[1:])
            if not leaves.any():
                break
            width = np.diff(fractions)[leaves]
            if width.min() < (1.0 / div.n) / 2.0**MAX_HALVINGS:
                k = int(np.flatnonzero(leaves)[np.argmin(width)])
                raise TubeError(
                    f"{src}: segment[{i}]: between t = {t[k]:.9f} s and {t[k + 1]:.9f} s the "
                    f"motion linear in the actuator coordinates leaves the tube of diameter DP = "
                    f"{g.dp_m:g} m however close the fulcrums are ({MAX_HALVINGS} halvings); a "
                    f"Θ'5 window jump with l6 ≠ 0 does this: change the task's Ψ or the tool"
                )
            mids = 0.5 * (fractions[:-1][leaves] + fractions[1:][leaves])
            fractions = np.sort(np.concatenate([fractions, mids]))
            refined += len(mids)
            if total + len(fractions) - 1 > max_f:
                raise FulcrumBoundError(
                    f"{src}: segment[{i}]: keeping the actuator-space motion in the tube needs more "
                    f"than {len(fractions) - 1} AFP intervals; that exceeds generation.max_fulcrums "
                    f"= {max_f}: raise it, or raise DP"
                )
        divisions[-1]["tube_refinements"] = refined
        divisions[-1]["n_final"] = len(fractions) - 1
        corrections.extend(seg_corr)
        n_afp = len(fractions) - 1
        # Several admissible solutions (degenerate states): choose in path order.
        for row in np.flatnonzero(ik.valid & (ik.n_valid > 1)):
            alts = unique_rows(ik.solutions[row][ik.solutions_valid[row]])
            if len(alts) > 1:
                where = f"{src}: segment[{i}] AFP {row + 1} (t = {t[row + 1]:.6f} s)"
                th[row], ch = choose_solution(alts, th[row - 1] if row else prev, g.singular, where,
                                              SingularState.describe(int(ik.states[row])), chooser)
                choices.append(ch)
        th_end = pick_mfp(b, th[-1] if len(th) else prev)
        kind.append(np.array([KIND_AFP] * (n_afp - 1) + [KIND_MFP]))
        end_seg = min(i + 1, nseg - 1)
        seg_of.append(np.array([i] * (n_afp - 1) + [end_seg]))
        t_s.append(t[1:])
        pos.append(np.vstack([pos_out, b.position_m[None]]))
        ideal.append(p[1:])
        eul.append(np.vstack([e_out, b.euler_rad[None]]))
        link.append(np.vstack([th, th_end[None]]))
        corrected.append(np.concatenate([fixed, [False]]))
        interval_seg.append(np.full(n_afp, i))
        interval_s.append(np.stack([s[:-1], s[1:]], -1))
        prev = th_end
        total += n_afp
        if progress is not None:
            progress(i + 1, nseg)

    kind_a = np.concatenate(kind)
    seg_a = np.concatenate(seg_of)
    t_a = np.concatenate(t_s)
    pos_a = np.vstack(pos)
    ideal_a = np.vstack(ideal)
    eul_a = np.vstack(eul)
    link_a = np.vstack(link)
    corr_a = np.concatenate(corrected)
    iseg = np.concatenate(interval_seg)
    is_ = np.vstack(interval_s)
    act_a = to_actuators(link_a)
    path_d = np.linalg.norm(pos_a - ideal_a, axis=-1)
    tube_d = np.zeros(len(kind_a))
    ori_err = np.zeros(len(kind_a))  # MFPs and AFPs: as planned (corrections report their turn)
    paths = [SegmentPath(sg.shape, mfps[k].position_m, mfps[k + 1].position_m)
             for k, sg in enumerate(task.segments)]
    aifp_info = None
    order_key = np.arange(len(kind_a), dtype=float)
    if g.kind in ("rough", "accurate"):
        xx = np.rad2deg(np.max(np.abs(np.diff(act_a, axis=0)), axis=-1))
        if g.kind == "rough":
            n0 = initial_divisions_rough(xx, g.dfw_deg)
        else:
            n0 = initial_divisions_accurate(xx, g.dfw_deg, g.dp_m, tool)
        budget = max_f - len(kind_a)
        if int(n0.sum()) > budget:
            raise FulcrumBoundError(
                f"{src}: formula ({'2' if g.kind == 'rough' else '3'}) asks for {int(n0.sum())} "
                f"AIFPs; with {len(kind_a)} MFPs and AFPs that exceeds generation.max_fulcrums = "
                f"{max_f}: raise it, or raise DFW (and DP for accurate generation)"
            )
        enforce = ~(corr_a[:-1] | corr_a[1:])
        batch = subdivide(act_a[:-1], act_a[1:], pos_a[:-1], pos_a[1:], n0, g.dp_m, tool, budget, src,
                          enforce)
        m = batch.interval
        f = batch.fraction
        b_link, b_pose, b_act = batch.link, batch.pose, batch.actuators
        outside = ~LIMITS.contains(b_link)
        if outside.any():  # cannot happen between admissible ends (docs/plan2.md); kept as a guard
            b_link = np.clip(b_link, LIMITS.lower_array, LIMITS.upper_array)
            b_pose = forward_kinematics(b_link, tool)
            b_act = to_actuators(b_link)
            for r in np.flatnonzero(outside):
                corrections.append({"segment": int(iseg[m[r]]), "interval": int(m[r]), "kind": KIND_AIFP,
                                    "moved_m": float(np.linalg.norm(b_pose[r, :3, 3] - batch.pose[r, :3, 3])),
                                    "turned_deg": float(np.rad2deg(
                                        rotation_angle(b_pose[r, :3, :3], batch.pose[r, :3, :3]))),
                                    "clamped_joints": []})
        ref = eul_a[m] + f[:, None] * wrap_angle(eul_a[m + 1] - eul_a[m])
        a_eul = matrix_to_euler_zyz(b_pose[:, :3, :3], reference=ref)
        a_t = t_a[m] + f * (t_a[m + 1] - t_a[m])
        a_pos = b_pose[:, :3, 3]
        a_path = np.zeros(len(m))
        for k, pth in enumerate(paths):
            sel = iseg[m] == k
            if sel.any():
                a_path[sel] = pth.distance_to_path(a_pos[sel], is_[m[sel], 0], is_[m[sel], 1])
        a_ori = rotation_angle(b_pose[:, :3, :3], euler_zyz_to_matrix(ref))
        kind_a = np.concatenate([kind_a, np.full(len(m), KIND_AIFP)])
        seg_a = np.concatenate([seg_a, iseg[m]])
        t_a = np.concatenate([t_a, a_t])
        pos_a = np.vstack([pos_a, a_pos])
        eul_a = np.vstack([eul_a, a_eul])
        link_a = np.vstack([link_a, b_link])
        act_a = np.vstack([act_a, b_act])
        corr_a = np.concatenate([corr_a, outside])
        path_d = np.concatenate([path_d, a_path])
        tube_d = np.concatenate([tube_d, batch.tube_distance_m])
        ori_err = np.concatenate([ori_err, a_ori])
        order_key = np.concatenate([order_key, m + f])
        aifp_info = {"initial_N": batch.initial, "final_N": batch.divisions,
                     "tube_exempt": int(np.sum(~enforce))}
    order = np.argsort(order_key, kind="stable")
    traj_arrays = {
        "kind": kind_a[order],
        "segment": seg_a[order],
        "t_s": t_a[order],
        "position_m": pos_a[order],
        "euler_rad": eul_a[order],
        "link_rad": link_a[order],
        "actuator_rad": act_a[order],
        "corrected": corr_a[order],
        "path_distance_m": path_d[order],
        "tube_distance_m": tube_d[order],
        "orientation_error_rad": ori_err[order],
    }
    T_ext = pose_matrix(traj_arrays["position_m"], traj_arrays["euler_rad"])
    traj_arrays["states"] = singular_states(traj_arrays["link_rad"])
    if verify:
        from ..pinocchio_model import IRb6Pinocchio

        model = IRb6Pinocchio(tool)
        v = model.verify(traj_arrays["link_rad"], T_ext)
        traj_arrays["pinocchio_position_error_m"] = v.position_error_m
        traj_arrays["pinocchio_orientation_error_rad"] = v.orientation_error_rad
        traj_arrays["sigma_min"] = model.singularity(traj_arrays["link_rad"]).sigma_min
    else:
        n = len(order)
        traj_arrays["pinocchio_position_error_m"] = np.full(n, np.nan)
        traj_arrays["pinocchio_orientation_error_rad"] = np.full(n, np.nan)
        traj_arrays["sigma_min"] = np.full(n, np.nan)
    summary = build_summary(task, traj_arrays, mfps, divisions, corrections, choices, aifp_info)
    return Trajectory(task=task, summary=summary, **traj_arrays)


def _segment_fulcrums(path, a, b, fractions, tool, i):
    """AFPs of one segment at ``fractions``: external coordinates, the closed-form inverse and
    the working-space correction. Returns the arrays and the corrections made."""
    s, p, e, t, _ok = afp_external(path, a.euler_rad, b.euler_rad, a.time_s, b.time_s, fractions, tool)
    n = len(fractions) - 1
    inner = slice(1, n)
    T = pose_matrix(p[inner], e[inner])
    ik = inverse_kinematics(T, tool)
    th = ik.theta.copy()
    bad = ~ik.valid
    fixed = np.zeros(len(th), dtype=bool)
    pos_out = p[inner].copy()
    e_out = e[inner].copy()
    corr = []
    if bad.any():
        ct, cpose, clamp = clamp_into_limits(ik.solutions[bad], T[bad], tool)
        th[bad] = ct
        pos_out[bad] = cpose[:, :3, 3]
        e_out[bad] = matrix_to_euler_zyz(cpose[:, :3, :3], reference=e_out[bad])
        fixed[bad] = True
        for j, row in enumerate(np.flatnonzero(bad)):
            corr.append({
                "segment": i, "afp": int(row + 1), "t_s": float(t[row + 1]), "kind": KIND_AFP,
                "moved_m": float(np.linalg.norm(cpose[j, :3, 3] - T[row, :3, 3])),
                "turned_deg": float(np.rad2deg(rotation_angle(cpose[j, :3, :3], T[row, :3, :3]))),
                "clamped_joints": [int(k) + 1 for k in np.flatnonzero(clamp[j])],
            })
    return s, p, e, t, th, fixed, pos_out, e_out, corr, ik
