"""The run's report: :func:`build_summary` makes the :class:`~irb6_plan.summary.Summary` of a
plan from its arrays and the planner's records, once; :func:`format_summary` prints it as the
command line does, :func:`format_feasibility` the feasibility at the task's times. For the servo
stage, :func:`build_setpoint_summary` makes the :class:`~irb6_plan.summary.SetpointSummary` of a
setpoint stream and :func:`format_servo_summary` prints it."""

from __future__ import annotations

import dataclasses
import math
import shlex

import numpy as np

from .actuators import motor_positions, motors_from_actuators
from .errors import escape, fixed
from .kinematics import SingularState
from .limit_quantities import ACTIVE, CONSTRAINT_NAMES, JERK_NAMES, JERK_QUANTITIES, LIMIT_QUANTITIES, QUANTITIES
from .params import IRB6, MOTOR_LIMIT_MARGIN_RAD, ROBOTS
from .pinocchio_model import DEFAULT_SIGMA_TOL
from .summary import (
    KIND_AFP,
    KIND_AIFP,
    KIND_MFP,
    WINDOW_JUMP_STATE,
    AIFPDivisions,
    Clearance,
    Correction,
    Counts,
    FastestLimiting,
    FeasibilityCheck,
    JerkRatios,
    LimitsDeg,
    MFPConstraint,
    MotorLimitsCheck,
    MotorRange,
    PeakRatios,
    PinocchioCheck,
    RobotCheck,
    SegmentDivision,
    ServoLimiting,
    SetpointSummary,
    SingularEvent,
    SingularFulcrum,
    Stretch,
    Summary,
    WindowAlternative,
    WindowAlternativeRefused,
    WindowCrossing,
    WindowJump,
)
from .trajectory_columns import off_path

__all__ = ["CORRECTIONS_SHOWN", "NEXT", "SINGULAR_LISTED", "SINGULAR_SHOWN", "build_setpoint_summary", "build_summary",
           "format_clearance", "format_corrections", "format_feasibility", "format_robot", "format_servo_summary",
           "format_summary", "format_window", "robot_check"]
__all__ += ["FEASIBILITY_CHECKED", "STRETCHES_SHOWN", "format_timing_verdict"]  # plan --strict's verdict lines

SINGULAR_LISTED = 200
"""How many fulcrums at a singular state the summary lists (the count is always complete)."""
SINGULAR_SHOWN = 5
"""How many of them the printed summary shows (the first)."""
CORRECTIONS_SHOWN = 10
"""How many corrections the printed summary tabulates (the largest; the count is complete)."""
STRETCHES_SHOWN = 3
"""How many stretched spans the strict verdict's line names (the count is complete)."""
FEASIBILITY_CHECKED = ("checked: each straight span's speed and each interior fulcrum's velocity jump, not the "
                       "ramps from and to rest (--strict counts them)")
"""What :func:`format_feasibility`'s first line says it measured: it does not decide ``plan --strict``."""


CORRECTION_TIE_M = 1e-9
"""Corrections whose sizes [m] agree to this are listed in path order (the file bound of the
agreement rule: the nearest-pose search's sizes differ from CPU to CPU by more than the
kinematics' 1e-12). The summary's largest correction is the largest size itself."""

def _f(x) -> float:
    return float(x) if np.isfinite(x) else float("nan")


def robot_check(robot, link: np.ndarray | None = None, *, motor_rad: np.ndarray | None = None
                ) -> RobotCheck | MotorLimitsCheck:
    """The arm, and for a robot with motor position limits the check of every row of link
    coordinates ``link`` (n, 5) [rad] (or of motor positions ``motor_rad`` (n, 5) [rad from the
    encoder index], as a file writes them) against them (like the joint limits; the planner keeps
    every fulcrum inside, so this is the margin): each motor's range and its limits [rad from
    the encoder index]. ``inside_motor_limits`` is the limits themselves, no tolerance: it holds
    exactly where every margin is >= 0 (the working space ends
    :data:`~irb6_plan.params.MOTOR_LIMIT_MARGIN_RAD` inside them)."""
    if robot.motor_limits is None:
        return RobotCheck(robot.name)
    if motor_rad is None:
        motor_rad = motor_positions(link, robot=robot)
    m = np.asarray(motor_rad, dtype=float)
    lo, hi = np.array(robot.motor_limits.lower), np.array(robot.motor_limits.upper)
    mn, mx = m.min(axis=0), m.max(axis=0)
    margin = np.minimum(mn - lo, hi - mx)
    motors = tuple(MotorRange(i + 1, _f(mn[i]), _f(mx[i]), float(lo[i]), float(hi[i]), _f(margin[i]))
                   for i in range(5))
    return MotorLimitsCheck(robot.name, motors, bool(np.all(margin >= 0.0)))


def _corrections(task, arrays: dict) -> tuple[Correction, ...]:
    """Every corrected fulcrum, the largest correction first (1-based CSV fulcrum numbers)."""
    limits = task.robot.limits
    rows = np.flatnonzero(arrays["corrected"])
    link = arrays["link_rad"][rows]  # the corrected rows only: no (n, 5) temporaries
    lo = np.broadcast_to(limits.lower_array, link.shape).copy()
    hi = np.broadcast_to(limits.upper_array, link.shape).copy()
    lo[:, 4], hi[:, 4] = limits.theta5_bounds(link[:, 3])  # a coupled Θ'5: its interval at Θ'4
    at_lo, at_hi = np.abs(link - lo) < 1e-9, np.abs(link - hi) < 1e-9
    # The bound is a motor's where the working space's bound is narrower than the joint limit
    # (Θ'5's, coupled, is always motor 5's); elsewhere the joint limit itself binds.
    joint = task.robot.joint_limits
    coupled = bool(limits.roll_coupling)
    motor_lo = np.append(np.asarray(limits.lower_array[:4]) > np.asarray(joint.lower_array[:4]), coupled)
    motor_hi = np.append(np.asarray(limits.upper_array[:4]) < np.asarray(joint.upper_array[:4]), coupled)

    def bound(i: int, k: int) -> str:
        motor = (at_lo[i, k] and motor_lo[k]) or (at_hi[i, k] and motor_hi[k])
        return f"motor {k + 1}" if motor else f"Θ'{k + 1}"

    out = []
    for i, j in enumerate(rows):
        ks = np.flatnonzero(at_lo[i] | at_hi[i])
        out.append(Correction(int(j + 1), str(arrays["kind"][j]), int(arrays["segment"][j]), _f(arrays["t_s"][j]),
                              _f(arrays["correction_m"][j]), _f(np.rad2deg(arrays["turned_rad"][j])),
                              tuple(int(k) + 1 for k in ks), tuple(bound(i, int(k)) for k in ks)))
    return _largest_first(out)


def _largest_first(corrections: list[Correction]) -> tuple[Correction, ...]:
    """Largest first; each correction within :data:`CORRECTION_TIE_M` of the largest one not yet
    listed is a tie with it, and ties go in path order, so that the last bits of one CPU's
    arithmetic cannot reorder a symmetric path's equal corrections (docs/performance.md). A tie
    is measured from its group's largest (not rounded to a grid, whose cell edges two equal
    sizes can straddle): only sizes that differ by CORRECTION_TIE_M itself, to the last bits,
    could group otherwise on another machine."""
    size = [c.moved_m if math.isfinite(c.moved_m) else -math.inf for c in corrections]
    ordered = sorted(range(len(corrections)), key=lambda i: (-size[i], corrections[i].index))
    out: list[Correction] = []
    k = 0
    while k < len(ordered):
        lead = size[ordered[k]]
        end = k + 1
        while end < len(ordered) and lead - size[ordered[end]] <= CORRECTION_TIE_M:
            end += 1
        out.extend(sorted((corrections[i] for i in ordered[k:end]), key=lambda c: c.index))
        k = end
    return tuple(out)


def _events(arrays: dict) -> tuple[SingularEvent, ...]:
    """States passed between neighbouring fulcrums: roll vertical, Θ'5 window jumps."""
    kind, link, t = arrays["kind"], arrays["link_rad"], arrays["t_s"]
    events: list[SingularEvent] = []
    c4 = np.cos(link[:, 3])
    for j in np.flatnonzero(np.sign(c4[:-1]) * np.sign(c4[1:]) < 0):
        events.append(SingularEvent("roll_vertical", (int(j + 1), int(j + 2)), (_f(t[j]), _f(t[j + 1]))))
    main = np.flatnonzero(kind != KIND_AIFP)
    d5 = np.diff(link[main, 4])
    act5 = arrays["actuator_rad"][:, 4]
    for k in np.flatnonzero(np.abs(d5) > np.pi):
        a, b = main[k], main[k + 1]
        events.append(WindowJump(WINDOW_JUMP_STATE, (int(a + 1), int(b + 1)), (_f(t[a]), _f(t[b])),
                                 (_f(np.rad2deg(link[a, 4])), _f(np.rad2deg(link[b, 4]))),
                                 (_f(np.rad2deg(act5[a])), _f(np.rad2deg(act5[b])))))
    return tuple(events)


def _singular_fulcrums(arrays: dict, rows: np.ndarray) -> tuple[SingularFulcrum, ...]:
    return tuple(SingularFulcrum(int(j + 1), str(arrays["kind"][j]), _f(arrays["t_s"][j]),
                                 tuple(SingularState.describe(int(arrays["states"][j]))),
                                 tuple(np.round(np.rad2deg(arrays["link_rad"][j]), 9).tolist()))
                 for j in rows[:SINGULAR_LISTED])


def _pinocchio(arrays: dict) -> PinocchioCheck:
    sig = arrays["sigma_min"]
    verified = bool(np.isfinite(arrays["pinocchio_position_error_m"]).any())
    some_sigma = bool(np.isfinite(sig).any())
    return PinocchioCheck(
        verified=verified,
        max_position_error_m=_f(np.nanmax(arrays["pinocchio_position_error_m"])) if verified else float("nan"),
        max_orientation_error_deg=(_f(np.rad2deg(np.nanmax(arrays["pinocchio_orientation_error_rad"])))
                                   if verified else float("nan")),
        min_sigma=_f(np.nanmin(sig)) if some_sigma else float("nan"),
        min_sigma_index=int(np.nanargmin(sig) + 1) if some_sigma else None,
        jacobian_singular_count=int(np.sum(sig < DEFAULT_SIGMA_TOL)),
        jacobian_singular_fulcrums=tuple(int(j + 1) for j in np.flatnonzero(sig < DEFAULT_SIGMA_TOL)
                                         [:SINGULAR_LISTED]))


def _aifp_divisions(aifp_info: dict | None) -> AIFPDivisions | None:
    if aifp_info is None:
        return None
    n0, n1 = aifp_info["initial_N"], aifp_info["final_N"]
    return AIFPDivisions(int(len(n1)), int(np.sum(n0)), int(np.sum(n1)), int(np.sum(n1 > n0)),
                         int(np.max(n1)) if len(n1) else 0)


def build_summary(task, arrays: dict, mfps, divisions: list[SegmentDivision], choices, aifp_info: dict | None,
                  windows: list[WindowCrossing], window_alt: WindowAlternative | WindowAlternativeRefused | None,
                  feasibility: FeasibilityCheck, clearance: Clearance | None) -> Summary:
    """The run's summary: counts, errors, corrections, singular states and choices, Pinocchio,
    the feasibility and the clearances. ``arrays`` are the trajectory's; ``mfps`` the resolved
    MFPs; ``choices`` the planner's :class:`~irb6_plan.plan2.workspace.Choice` records."""
    kind = arrays["kind"]
    aifp = kind == KIND_AIFP
    mfp_rows = np.flatnonzero(kind == KIND_MFP)
    mfp_index = {k: int(r) + 1 for k, r in enumerate(mfp_rows)}
    singular_rows = np.flatnonzero(arrays["states"] != 0)
    ori = arrays["orientation_error_rad"]
    corrections = _corrections(task, arrays)
    g = task.generation
    return Summary(
        task=task.source,
        generation=g.kind,
        counts=Counts(*(int(np.sum(kind == k)) for k in (KIND_MFP, KIND_AFP, KIND_AIFP)), len(kind)),
        DP_m=g.dp_m,
        DF_deg=task.effective_df_deg,
        DF_deg_given=g.df_deg,
        DFW_deg=g.dfw_deg,
        window=g.window,
        duration_s=_f(arrays["t_s"][-1] - arrays["t_s"][0]),
        max_path_distance_m=_f(np.max(arrays["path_distance_m"])),
        max_tube_distance_m=_f(np.max(arrays["tube_distance_m"][aifp])) if aifp.any() else None,
        max_orientation_error_deg=_f(np.rad2deg(np.max(ori[aifp]))) if aifp.any() else None,
        max_orientation_error_index=int(np.flatnonzero(aifp)[np.argmax(ori[aifp])] + 1) if aifp.any() else None,
        afp_divisions=tuple(divisions),
        aifp_divisions=_aifp_divisions(aifp_info),
        mfp_constraint=tuple(MFPConstraint(m.number, int(row + 1), float(m.residual_m),
                                           float(np.rad2deg(m.phi_change_rad)))
                             for m, row in zip(mfps, mfp_rows, strict=True)),
        corrections_count=len(corrections),
        max_correction_m=max((c.moved_m for c in corrections), default=0.0),
        corrections=corrections,
        window_crossings=tuple(windows),
        window_alternative=window_alt,
        robot=robot_check(task.robot, arrays["link_rad"]),
        singular_events=_events(arrays),
        singular_fulcrum_count=int(len(singular_rows)),
        singular_fulcrums=_singular_fulcrums(arrays, singular_rows),
        choices=tuple(c.record(mfp_index) for c in choices),
        pinocchio=_pinocchio(arrays),
        feasibility=feasibility,
        clearance=clearance,
        off_path_count=int(np.sum(off_path(arrays["path_distance_m"], g.dp_m))),
    )


# ----------------------------------------------------------------------------- the printed summary


NEXT = "  next: "
"""How the line that names an alarm's next step begins (every alarm of the summary has one)."""


def _command(*words: str) -> str:
    """A command line the user can paste: each word quoted for the shell, a file name shown
    printably (:func:`~irb6_plan.errors.escape`)."""
    return "irb6-plan " + " ".join(shlex.quote(escape(w, 200)) for w in words)


def _jump_note(summary: Summary) -> str:
    k = summary.max_orientation_error_index
    for e in summary.singular_events:
        if isinstance(e, WindowJump) and e.between[0] < k < e.between[1]:
            return "; it lies in a Θ'5 window jump, where the roll turns a full circle"
    return ""


def _jump_next(summary: Summary) -> list[str]:
    """The orientation error of a Θ'5 window jump: how to keep the roll inside the window."""
    if not _jump_note(summary):
        return []
    alt = summary.window_alternative
    if isinstance(alt, WindowAlternativeRefused):
        return [f"{NEXT}the roll cannot stay inside the window here ({alt.reason}); move the MFPs' Ψ "
                "so that Θ'5 need not pass its edge"]
    other = alt.window if isinstance(alt, WindowAlternative) else "stay"
    return [f"{NEXT}to roll the other way round, inside the Θ'5 window, without the jump: set "
            f"generation.window = \"{other}\" in the task file (the alternative below)"]


def format_corrections(summary: Summary) -> list[str]:
    """The corrections as a short table, the largest first."""
    corr = summary.corrections
    lines = [f"corrections into the working space: {len(corr)}"
             + (f" (largest {summary.max_correction_m:.4g} m)" if corr else "")]
    if corr:
        lines.append("  fulcrum  kind  segment  t [s]        moved [m]    turned [deg]  at a limit (joint or motor)")
        for c in corr[:CORRECTIONS_SHOWN]:
            joints = ",".join(c.limits_at or [f"Θ'{j}" for j in c.joints_at_limit]) or "-"
            lines.append(f"  {c.index:>7}  {c.kind:<4}  {c.segment:>7}  {c.t_s:<11.6f}  "
                         f"{c.moved_m:<11.4e}  {c.turned_deg:<12.4f}  {joints}")
        if len(corr) > CORRECTIONS_SHOWN:
            lines.append(f"  ... and {len(corr) - CORRECTIONS_SHOWN} more (all in the JSON summary)")
        plot = _command("plot", summary.task, "-o", "tube.png")
        lines.append(f"{NEXT}the path leaves the working space there; `{plot}` "
                     "draws each fulcrum's distance from the path against DP/2 (the CSV's corrected column flags the "
                     "rows), and generation.max_correction [m] refuses a plan whose correction is larger")
    return lines


def format_window(summary: Summary) -> list[str]:
    """The Θ'5 window crossings, what was chosen and what the alternative would change."""
    paper = ROBOTS.get(summary.robot.model) is IRB6
    lines = []
    for w in summary.window_crossings:
        what = {"jump": "the roll jumps a full circle" + (" (the paper's behaviour)" if paper else
                                                          " back, as the roll motor reaches its position limit"),
                "stay": "the roll turns the other way round, inside the window"}[w.chosen]
        edge = ""
        if w.edge_deg is not None and w.theta4_deg is not None:
            side = "upper" if w.link5_jump_deg[1] < w.link5_jump_deg[0] else "lower"
            passes = "would pass" if w.chosen == "stay" else "passes"  # under stay it turns away before the edge
            edge = (f" Θ'5 {passes} its {side} edge {fixed(w.edge_deg)} deg (at Θ'4 = {fixed(w.theta4_deg)} deg"
                    + ("" if paper else "; the edge moves with Θ'4") + "):")
        lines.append(f"Θ'5 window edge in segment {w.segment} (t = {w.t_s[0]:.4f}..{w.t_s[1]:.4f} s):{edge} "
                     f"{w.chosen} ({w.by}): {what}")
    alt = summary.window_alternative
    if isinstance(alt, WindowAlternative):
        lo, hi = alt.theta5_range_deg
        lines.append(f"  alternative: generation.window = '{alt.window}' gives {alt.fulcrums} fulcrums "
                     f"(this run {summary.counts.total}), Θ'5 in [{fixed(lo)}, {fixed(hi)}] deg")
    elif alt is not None:
        lines.append(f"  alternative generation.window = '{alt.window}' cannot be planned: {alt.reason}")
    return lines


def format_clearance(summary: Summary) -> list[str]:
    """The workcell's clearances: the smallest at a fulcrum and where, the certified bound over
    the motion, the tool against the arm, and the collisions found (none without obstacles)."""
    c = summary.clearance
    if not c:
        return []
    lines = [f"smallest clearance to an obstacle: {c.min_m:.4g} m at fulcrum {c.min_index} "
             f"(t = {c.min_t_s:.6f} s, {c.min_pair[0]} to '{c.min_pair[1]}'); required > "
             f"{c.clearance_m:g} m"]
    if c.motion_min_m is not None:
        lines.append(f"  between fulcrums (certified lower bound): {c.motion_min_m:.4g} m, fulcrums "
                     f"{c.motion_min_between[0]}..{c.motion_min_between[1]} "
                     f"({c.evaluations} configurations checked)")
    if c.tool_arm_min_m is not None:
        lines.append(f"  tool to the arm: {c.tool_arm_min_m:.4g} m at fulcrum {c.tool_arm_min_index} "
                     f"({c.tool_arm_min_pair[1]})")
    for v in c.violations[:CORRECTIONS_SHOWN]:
        pair = "not certified" if v.pair is None else f"{v.pair[0]} to {v.pair[1]}"
        lines.append(f"  collision ({v.where}, fulcrums {v.rows[0]}..{v.rows[1]}, t ≈ {v.t_s:.6f} s): "
                     f"{pair}, {v.distance_m:.4g} m")
    if c.violations:
        lines.append(f"{NEXT}move the workpiece ([frame]) or the obstacles; `{_command('study', summary.task)} "
                     "--x A:B:N --y A:B:N -o STUDY.csv` tries placements of [frame]")
    return lines


def _format_event(e: SingularEvent) -> str:
    if isinstance(e, WindowJump):
        return (f"Θ'5 window jump between fulcrums {e.between[0]} and {e.between[1]} "
                f"(t = {e.t_s[0]:.4f}..{e.t_s[1]:.4f} s): Θ'5 {fixed(e.link5_deg[0])} -> "
                f"{fixed(e.link5_deg[1])} deg, Θa5 {fixed(e.act5_deg[0])} -> {fixed(e.act5_deg[1])} deg")
    return (f"singular state {e.state} passed between fulcrums "
            f"{e.between[0]} and {e.between[1]} (t ≈ {e.t_s[0]:.4f} s)")


def format_robot(check: RobotCheck | MotorLimitsCheck) -> list[str]:
    """The arm (its name and title), and for one with motor position limits one line per motor:
    its range, its limits and the margin [rad from the encoder index]."""
    known = ROBOTS.get(check.model)
    lines = [f"robot: {check.model}" + (f" ({known.title})" if known is not None else "")]
    if isinstance(check, MotorLimitsCheck):
        verdict = "inside" if check.inside_motor_limits else "NOT inside"
        lines.append(f"  motor positions [rad from the encoder index]: {verdict} the motor position limits "
                     f"(the working space ends {MOTOR_LIMIT_MARGIN_RAD:g} rad inside each)")
        for m in check.motors:
            lines.append(f"  motor {m.motor}: range {m.min_rad:.6f} .. {m.max_rad:.6f}, limits {m.lower_rad:g} .. "
                         f"{m.upper_rad:g}, margin {m.margin_rad:.4g}")
        if not check.inside_motor_limits:
            lines.append(f"{NEXT}the motors with a negative margin pass their limits: move the MFPs (or their Ψ) "
                         "so that those motors turn less")
    return lines


def format_summary(summary: Summary) -> str:
    """A human-readable summary, as the CLI prints it."""
    c = summary.counts
    pin = summary.pinocchio
    lines = [
        f"task: {summary.task}  ({summary.generation} generation)",
        *format_robot(summary.robot),
        f"fulcrums: {c.total}  (MFP {c.MFP}, AFP {c.AFP}, AIFP {c.AIFP}), duration {summary.duration_s:.6g} s",
        f"largest distance from the ideal path: {summary.max_path_distance_m:.3e} m"
        f" (tube radius DP/2 = {summary.DP_m / 2:.3e} m)",
    ]
    if summary.off_path_count:
        lines.append(f"fulcrums farther than DP/2 from the ideal path: {summary.off_path_count} "
                     f"(flagged in the off_path column)")
        lines.append(f"{NEXT}they lie beside corrections at the edge of the working space: "
                     f"`{_command('plot', summary.task, '-o', 'tube.png')}` draws where; move the MFPs there farther "
                     "inside the arm's reach")
    if c.AIFP:
        lines += [
            f"largest AIFP distance from its chord: {summary.max_tube_distance_m:.3e} m",
            f"largest AIFP orientation error: {summary.max_orientation_error_deg:.4g} deg "
            f"(fulcrum {summary.max_orientation_error_index}, against the orientation interpolated "
            f"between its fulcrums{_jump_note(summary)})",
            *_jump_next(summary),
        ]
    if summary.DF_deg != summary.DF_deg_given:
        lines.append(f"DF set to {summary.DF_deg:g} deg (an orientation is nondefined; "
                     f"the file said {summary.DF_deg_given:g})")
    for m in summary.mfp_constraint:
        if m.phi_change_deg != 0.0:
            lines.append(f"fulcrum {m.index} (MFP): constraint residual {m.residual_m:.3e} m, "
                         f"Φ adjusted by {m.phi_change_deg:.6f} deg")
    lines += format_corrections(summary)
    lines += format_window(summary)
    lines += [_format_event(e) for e in summary.singular_events]
    if summary.singular_fulcrum_count:
        lines.append(f"fulcrums at a singular state: {summary.singular_fulcrum_count}")
        for f in summary.singular_fulcrums[:SINGULAR_SHOWN]:
            lines.append(f"  fulcrum {f.index} ({f.kind}, t = {f.t_s:.6f} s): {'+'.join(f.states)}, "
                         f"link coordinates {' '.join(f'{v:.4f}' for v in f.link_deg)} deg")
        if summary.singular_fulcrum_count > SINGULAR_SHOWN:
            listed = len(summary.singular_fulcrums)
            where = ("all in the JSON summary" if listed >= summary.singular_fulcrum_count else
                     f"the first {listed} in the JSON summary, every one in the singular_states column")
            lines.append(f"  ... and {summary.singular_fulcrum_count - SINGULAR_SHOWN} more ({where})")
    for ch in summary.choices:
        lines.append(f"choice at {ch.where}: {list(ch.states)} -> alternative {ch.chosen} ({ch.by})")
    lines += format_clearance(summary)
    lines.append(
        f"Pinocchio check: largest difference {pin.max_position_error_m:.2e} m, "
        f"{pin.max_orientation_error_deg:.2e} deg; smallest Jacobian singular value "
        f"{pin.min_sigma:.4g} at fulcrum {pin.min_sigma_index}"
    )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the servo stage


def _stream_limiting(r: np.ndarray, jerk: np.ndarray) -> dict:
    """What limits the written stream, from its setpoints' peak/limit ratios r (n, 20) and jerk
    ratios (n, 10) (the setpoints are a period apart, so a share of them is a share of the
    time): the constraint, a jerk's included, at >= :data:`~irb6_plan.limit_quantities.ACTIVE`
    of its limit for the most setpoints, and that share; where none reaches it (task timing
    slower than the limits allow), the speed or acceleration used most, with the share 0."""
    names = CONSTRAINT_NAMES + JERK_NAMES
    active = (np.concatenate([r, jerk], axis=1) >= ACTIVE).mean(axis=0)
    j = int(np.argmax(active)) if active.max() > 0 else int(np.argmax(r.max(axis=0)))
    return {"constraint": names[j], "active_fraction": float(active[j])}


def build_setpoint_summary(task, limits, *, timing: str, period_s: float, t_s: np.ndarray,
                           mfp_times_s, stretches: tuple[Stretch, ...], limiting: ServoLimiting | FastestLimiting,
                           ratios: np.ndarray, jerk_ratios: np.ndarray, certificate, actuator_rad: np.ndarray,
                           link_rad: np.ndarray, stopped_at_mfps: tuple[int, ...] = ()) -> SetpointSummary:
    """The :class:`SetpointSummary` of a setpoint stream: its timing, its setpoint times ``t_s``
    (n,) [s from the first MFP] at the period [s], when it reaches each MFP [s], the stretched
    spans and the time law's limiting record (its constraint and share measured here on the
    stream), the peak/limit ratios (n, 20) of its setpoints (columns
    :data:`~irb6_plan.limit_quantities.CONSTRAINT_NAMES`) and of their jerks (n, 10; columns
    :data:`~irb6_plan.limit_quantities.JERK_NAMES`, the checks' third differences), the path's certificate (an object
    with the fields of :class:`irb6_plan.servo.certificate.Certificate`), the limits
    (:class:`~irb6_plan.params.MotionLimits`) and the arm's check of the actuator and link
    coordinates (n, 5) [rad]; ``stopped_at_mfps``: the interior MFPs (from 0) where it is at rest."""
    peak = {name: float(ratios[:, j].max()) for j, name in enumerate(CONSTRAINT_NAMES)}
    robot = task.robot
    motors = motors_from_actuators(actuator_rad, robot=robot) if robot.synchro_rad is not None else None
    mfp_t = [f.time_s for f in task.fulcrums]
    return SetpointSummary(
        task=task.source, timing=timing, period_s=period_s, setpoints=int(len(t_s)), duration_s=float(t_s[-1]),
        task_duration_s=float(mfp_t[-1] - mfp_t[0]),
        limiting=dataclasses.replace(limiting, **_stream_limiting(ratios, jerk_ratios)),
        stretches=tuple(stretches), mfp_times_s=tuple(mfp_times_s), task_mfp_times_s=tuple(mfp_t),
        peak_ratio=PeakRatios(**peak), largest_peak_ratio=max(peak.values()),
        **dataclasses.asdict(certificate),
        limits=LimitsDeg(**{q.file_field: q.to_file(limits.of(q)) for q in LIMIT_QUANTITIES + JERK_QUANTITIES}),
        robot=robot_check(robot, link_rad, motor_rad=motors),
        peak_jerk_ratio=JerkRatios(**{name: float(jerk_ratios[:, j].max()) for j, name in enumerate(JERK_NAMES)}),
        stopped_at_mfps=tuple(int(i) for i in stopped_at_mfps),
    )


def format_servo_summary(summary: SetpointSummary) -> str:
    """A human-readable summary of a setpoint stream, as the CLI prints it. Spans and MFPs are
    numbered from 1 (the records count them from 0)."""
    lim = summary.limiting
    ratios = dataclasses.asdict(summary.peak_ratio)
    worst = max(ratios, key=ratios.get)
    lines = [
        f"servo setpoints: {summary.setpoints} at {summary.period_s * 1e3:g} ms "
        f"({summary.timing} timing), duration {summary.duration_s:.6g} s against the task's "
        f"{summary.task_duration_s:.6g} s",
    ]
    if summary.robot is not None:
        lines += format_robot(summary.robot)
    if lim.active_fraction > 0:
        share = f"{lim.active_fraction:.0%}" if lim.active_fraction >= 0.005 else "under 1%"  # a jerk's ramps are short
        lines.append(f"limiting: {lim.constraint.replace('_', ' ')} (at >= {ACTIVE:.0%} of its limit for "
                     f"{share} of the time)")
    elif summary.timing == "task" and not summary.stretches:
        lines.append(f"limiting: none (no limit is used to {ACTIVE:.0%}: the task's times set the pace; "
                     f"the nearest is {worst.replace('_', ' ')} at {summary.largest_peak_ratio:.0%})")
    else:  # time-optimal spans that, rounded up to the period or slowed to hold the limits, stay below
        lines.append(f"limiting: {worst.replace('_', ' ')} (the most used, at {summary.largest_peak_ratio:.0%}; "
                     f"no speed or acceleration limit is used to {ACTIVE:.0%}: the law is smoothed to the "
                     "jerk limits, slowed where the jerk would pass them, and rounded up to whole periods)")
    if summary.timing == "fastest" and summary.stopped_at_mfps:  # why fastest may equal task timing
        lines.append(f"stops: at rest at MFP {', '.join(str(i + 1) for i in summary.stopped_at_mfps)} (a corner too "
                     "sharp to blend, or one the law would pass so slowly that stopping there is faster)")
    if summary.timing == "task":  # the one verdict: plan --strict decides the motors by this stream
        lines.append("MFP times: every one kept (plan --strict accepts the motors)" if not summary.stretches else
                     f"MFP times: {len(summary.stretches)} span(s) stretched (plan --strict refuses the plan)")
    for st in summary.stretches:
        lines.append(f"  span {st.span + 1} (MFP {st.mfps[0] + 1} -> {st.mfps[1] + 1}) stretched from "
                     f"{st.task_duration_s:.6g} s to {st.duration_s:.6g} s by {st.limiting.replace('_', ' ')}")
    lines.append(f"largest use of a limit: {summary.largest_peak_ratio:.4f} ({worst.replace('_', ' ')})")
    if summary.peak_jerk_ratio is not None:
        jerks = dataclasses.asdict(summary.peak_jerk_ratio)
        most = {q: max(q.constraint_names, key=jerks.get) for q in JERK_QUANTITIES}  # each quantity's axis
        lines.append("largest use of a jerk limit: " + ", ".join(
            f"{q.words} {jerks[n]:.4f} ({n.replace('_', ' ')})" for q, n in most.items()))
    dist = summary.max_path_distance_m
    lines.append(f"largest distance from the ideal path: {dist:.3e} m (DP/2 = {summary.DP_m / 2:.3e} m)"
                 + (f"; {summary.setpoints_beside_corrections} setpoints beside a correction, measured "
                    "from the corrected fulcrums' chord" if summary.setpoints_beside_corrections else ""))
    if summary.widened_intervals:
        lines.append(f"  the plan itself strays up to {summary.plan_largest_distance_m:.3e} m from the path between "
                     f"its fulcrums (free generation has no AIFPs): in {summary.widened_intervals} of the "
                     f"path's intervals the bound is 1.1 x the plan's own distance, not DP/2")
    return "\n".join(lines)


def format_feasibility(f, task: str | None = None, strict: bool = False, output: str | None = None,
                       jumps: tuple[tuple[int, int], ...] = ()) -> str:
    """Two lines of a :class:`~irb6_plan.feasibility.Feasibility`: the verdict with the worst peak,
    and each quantity's largest ratio; where the plan's task file ``task`` is given, a third with
    the next step: where it is not feasible, the ``window`` policy if the worst peak is axis 5's
    at one of the Θ'5 window ``jumps`` (the fulcrums on either side, numbered as printed), else
    the servo stage's time-optimal timing; where it is feasible, the plan's ``output`` is given
    and ``strict`` (the verdict with the ramps follows) is not, ``plan TASK --strict -o OUTPUT``."""
    q, axis, ratio, index, t = f.worst
    k = QUANTITIES.index(q)
    unit = LIMIT_QUANTITIES[k].shown_unit
    where = (f"between fulcrums {index} and {index + 1}" if LIMIT_QUANTITIES[k].order == 1 else f"at fulcrum {index}")
    verdict = "feasible" if f.feasible else "NOT feasible"
    first = (f"motors at the task's times: {verdict}; worst: axis {axis} {LIMIT_QUANTITIES[k].words} "
             f"{np.rad2deg(f.peak[k, axis - 1]):.4g} {unit} = {ratio:.3g} x its limit "
             f"{np.rad2deg(f.limit[k, axis - 1]):.6g} {unit} {where} (t = {t:.6g} s); {FEASIBILITY_CHECKED}")
    parts = []
    for kk, qq in enumerate(LIMIT_QUANTITIES):
        j = int(np.argmax(f.ratio[kk]))
        parts.append(f"{qq.words} {f.ratio[kk, j]:.3g} (axis {j + 1})")
    text = first + "\n  largest peak/limit: " + ", ".join(parts)
    jump = next((j for j in jumps if axis == 5 and index in j), None)
    if not f.feasible and task is not None:
        text += (f"\n{NEXT}`{_command('servo', task, '--timing', 'fastest', '-o', 'setpoints.csv')}` writes setpoints "
                 "that keep every limit, as fast as the limits allow (docs/servo.md)"
                 + ("" if jump is not None else "; or give the MFPs later times T"))
        if jump is not None:  # no later time T removes a full turn of the roll between two fulcrums
            text += (f"\n{NEXT}the worst is at the Θ'5 window jump between fulcrums {jump[0]} and {jump[1]}: "
                     "generation.window = 'stay' keeps Θ'5 in its window (the alternative line above)")
    elif task is not None and output is not None and not strict:  # feasible between fulcrums: not yet the verdict
        text += (f"\n{NEXT}`{_command('plan', task, '--strict', '-o', output)}` also counts the ramps from and to rest "
                 "(the servo stage's task timing) and writes only a plan the motors can follow")
    return text


def format_timing_verdict(verdict) -> str:
    """The line of ``plan --strict``'s motors verdict (a :class:`~irb6_plan.strict.TimingVerdict`):
    the servo stage's task timing, ramps from and to rest included, keeps every MFP's time, or
    the spans it stretches (numbered from 1), or why it makes no stream."""
    head = "motors (servo --timing task, ramps from and to rest included): "
    if verdict.refused is not None:
        return head + f"no stream ({verdict.refused})"
    if not verdict.stretches:
        return head + "every MFP's time kept"
    spans = "; ".join(f"span {st.span + 1} (MFP {st.mfps[0] + 1} -> {st.mfps[1] + 1}) {st.task_duration_s:.6g} s "
                      f"-> {st.duration_s:.6g} s" for st in verdict.stretches[:STRETCHES_SHOWN])
    more = len(verdict.stretches) - STRETCHES_SHOWN
    return head + f"{len(verdict.stretches)} span(s) stretched: {spans}" + (f"; {more} more" if more > 0 else "")

