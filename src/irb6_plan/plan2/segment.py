"""One segment, MFP to MFP: formula (1)'s AFPs, their working-space corrections, the Θ'5 window
policy and the refinements that keep the corrections continuous, the AFPs' Euler steps within
2·DF and the motion linear in actuator coordinates inside the tube (docs/plan2.md, section 2).

Every refinement halves AFP intervals, putting new AFPs on the ideal path at the midpoints of
the length fractions; only the new fulcrums are computed, so a refinement costs what it adds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..actuators import motor_positions, to_actuators
from ..errors import CorrectionError, FulcrumBoundError, SingularStateError, TubeError, fixed
from ..guards import check_memory
from ..kinematics import Tool, inverse_kinematics, nearest_admissible, singular_states
from ..kinematics.arrays import row_max
from ..params import IRB6, Robot
from ..paths import SegmentPath
from ..rotations import matrix_to_euler_zyz
from ..summary import DivisionTerms, Refinements, SegmentDivision, WindowCrossing
from .afp import AFPDivision, afp_divisions, afp_external, euler_steps_exceed, euler_travel
from .aifp import probe_tube
from .continuation import CONTINUATION_FACTOR, continuation_bound, continued_pose, same_pose
from .mfp import ResolvedMFP, pose_matrix, unique_rows
from .workspace import SingularQuestion, nearest_solution

__all__ = ["JUMP_RAD", "MAX_HALVINGS", "WINDOW_OPTIONS", "Samples", "SegmentJob", "SegmentResult", "locate_window",
           "plan_segment", "several_solutions"]

MAX_HALVINGS = 30
"""How often an AFP interval may be halved (continuity, Euler steps, the tube) [count]."""
JUMP_RAD = math.radians(1.0)
"""Beside a corrected fulcrum, an interval whose link coordinates change by more than this
[rad] is halved until they do not: a change that does not shrink is a jump, and the correction
is not continuous there."""
WINDOW_OPTIONS = ("jump", "stay", "stop")
POLICY_OPTION = {"jump": "jump", "stay": "stay", "error": "stop"}
"""The option of :data:`WINDOW_OPTIONS` each ``generation.window`` policy takes where nobody answers."""


@dataclass(frozen=True)
class SegmentJob:
    """What one segment needs: its index, path and end MFPs, the tool, the link coordinates
    [rad] the arm arrives with, and the generation's settings."""

    index: int
    path: SegmentPath
    a: ResolvedMFP
    b: ResolvedMFP
    dt_s: float
    tool: Tool
    start_theta: np.ndarray
    kind: str
    dp_m: float
    df_rad: float
    window: str
    max_fulcrums: int
    fulcrums_before: int
    source: str
    robot: Robot = IRB6
    max_correction_m: float | None = None

    def where(self, t0: float | None = None, t1: float | None = None) -> str:
        span = "" if t0 is None else f" between t = {_span(t0, t1)}"
        return f"{self.source}: segment[{self.index}]{span}"


@dataclass(frozen=True)
class Samples:
    """The segment's fulcrums at length fractions ``f`` (k,), both MFPs included: ideal points
    and orientations, times, the link coordinates, and the corrected pose where one was needed;
    ``several`` (k,) says where the closed form gives the ideal pose several admissible branches
    (a degenerate state: :func:`several_solutions` solves those rows again for the choice; never
    at the MFPs' rows)."""

    f: np.ndarray
    s: np.ndarray
    ideal_m: np.ndarray
    ideal_euler_rad: np.ndarray
    t_s: np.ndarray
    theta: np.ndarray
    position_m: np.ndarray
    euler_rad: np.ndarray
    corrected: np.ndarray
    turned_rad: np.ndarray
    several: np.ndarray
    continued: np.ndarray
    """(k,) whether the row's correction was continued from its neighbour's pose rather than the
    nearest (``_continue_across``)."""

    def merged(self, other: Samples) -> Samples:
        order = np.argsort(np.concatenate([self.f, other.f]), kind="stable")
        return Samples(**{k: np.concatenate([getattr(self, k), getattr(other, k)])[order]
                          for k in self.__dataclass_fields__})



@dataclass(frozen=True)
class SegmentResult:
    """The segment's samples, its division and window decision, and ``other``: where the window
    was met on the initial samples and the other Θ'5 window policy has a way, that way's
    (Euler travel [rad] (3,), division, initial samples), which :func:`plan_segment`'s ``way``
    plans without deciding again (None otherwise; drop it once used: it is a segment's samples)."""

    samples: Samples
    division: SegmentDivision
    window: WindowCrossing | None
    other: tuple | None = None


def _span(t0: float, t1: float | None) -> str:
    """'a s and b s' with as many digits as it takes to tell them apart."""
    if t1 is None:
        return f"{t0:.6f} s"
    for digits in (6, 9, 12, 15, 17):
        a, b = f"{t0:.{digits}g}", f"{t1:.{digits}g}"
        if a != b:
            return f"{a} s and {b} s"
    return f"{t0!r} s and {t1!r} s (equal in floating point)"


# ----------------------------------------------------------------------------- sampling


EVALUATE_CHUNK = 4096
"""AFPs evaluated at a time (:func:`_evaluate`: row by row the same arithmetic, the inverse's
temporaries bounded)."""


def _evaluate(job: SegmentJob, travel, f, left=None, right=None, continued=None, ends: bool = False) -> Samples:
    """:func:`_evaluate_block` on :data:`EVALUATE_CHUNK` fractions at a time, each block
    written into the whole arrays (no second copy of them); with ``ends``, the arrays have a
    row before and after ``f``'s for the segment's MFPs (:func:`_with_ends` fills them)."""
    pad = int(ends)
    if len(f) <= EVALUATE_CHUNK and not pad:
        return _evaluate_block(job, travel, f, left, right, continued)
    out: dict = {}
    for a in range(0, max(len(f), 1), EVALUATE_CHUNK):
        rows = slice(a, a + EVALUATE_CHUNK)
        part = _evaluate_block(job, travel, f[rows],
                               *(None if x is None else x[rows] for x in (left, right, continued)))
        for k in Samples.__dataclass_fields__:
            v = getattr(part, k)
            if k not in out:
                out[k] = np.zeros((len(f) + 2 * pad,) + v.shape[1:], v.dtype)
            out[k][pad + a:pad + a + len(v)] = v
    return Samples(**out)


def _evaluate_block(job: SegmentJob, travel, f, left=None, right=None, continued=None) -> Samples:
    """AFPs at interior fractions ``f``: ideal pose, the closed-form inverse, and for poses
    outside the working space the nearest admissible pose (starts: the neighbours' link
    coordinates ``left``/``right`` (k, 5) first, for continuity, then the clamped branches);
    where ``continued`` (k,) says a neighbour's correction was continued, the correction is
    continued from ``left`` too (:func:`~irb6_plan.plan2.continuation.continued_pose`)."""
    a, b, tool = job.a, job.b, job.tool
    s, p, e, t, _ok = afp_external(job.path, a.euler_rad, travel, a.time_s, b.time_s, f, tool)
    T = pose_matrix(p, e)
    ik = inverse_kinematics(T, tool, robot=job.robot)
    theta = ik.theta.copy()
    pos, eul = p.copy(), e.copy()
    bad = ~ik.valid
    turned = np.zeros(len(f))
    if bad.any():
        # Between two fulcrums already placed, their link coordinates and the pose's own branches
        # are the starts; the first time, a wider set (the same point with other tool directions).
        starts = [x[bad][:, None] for x in (left, right) if x is not None]
        th, fk, _d, turn = nearest_admissible(T[bad], tool, np.concatenate(starts, axis=1) if starts else None,
                                              robot=job.robot,
                                              global_starts=not starts)
        theta[bad] = th
        pos[bad] = fk[:, :3, 3]
        eul[bad] = matrix_to_euler_zyz(fk[:, :3, :3], reference=e[bad])
        turned[bad] = turn
    if job.robot.limits.roll_coupling and left is not None:  # the roll continues from the fulcrum before
        theta = _nearest_twin(job, theta, left[:, 4])
    cont = np.zeros(len(f), dtype=bool)
    if continued is not None and (continued & bad).any():  # between continued corrections: continue
        c = continued & bad
        th, fk, _d, turn = continued_pose(T[c], left[c], tool, job.robot)
        theta[c], pos[c], turned[c], cont[c] = th, fk[:, :3, 3], turn, True
        eul[c] = matrix_to_euler_zyz(fk[:, :3, :3], reference=e[c])
    several = np.count_nonzero(ik.solutions_valid, axis=-1) > 1
    return Samples(f, s, p, e, t, theta, pos, eul, bad, turned, several & ik.valid, cont)


def roll_twins_only(alternatives: np.ndarray) -> bool:
    """Whether admissible link coordinates (k, 5) [rad] differ only by whole turns of Θ'5 (the
    same pose with the roll motor a turn apart: the IRp-6's coupled Θ'5 interval is wider than
    a turn)."""
    a = np.asarray(alternatives)
    turns = (a[:, 4] - a[0, 4]) / (2 * math.pi)
    return bool(np.all(np.abs(a[:, :4] - a[0, :4]) < 1e-12) and np.all(np.abs(turns - np.round(turns)) < 1e-9))


def _nearest_twin(job: SegmentJob, theta: np.ndarray, reference5: np.ndarray) -> np.ndarray:
    """Θ' (k, 5) [rad] with Θ'5 turned by whole turns to the admissible twin (same pose) nearest
    to ``reference5`` (k,) [rad]; unchanged where no other twin is admissible."""
    out = np.array(theta, dtype=float)
    limits = job.robot.limits
    best = out[:, 4].copy()
    for turns in (-2, -1, 1, 2):  # the coupled interval is less than two turns wide
        cand = out.copy()
        cand[:, 4] += turns * 2 * math.pi
        better = limits.contains(cand) & (np.abs(cand[:, 4] - reference5) < np.abs(best - reference5))
        best = np.where(better, cand[:, 4], best)
    out[:, 4] = best
    return out


def _roll_continuity(job: SegmentJob, inner: Samples) -> None:
    """For a robot whose Θ'5 interval moves with Θ'4 (the IRp-6), each interior sample,
    corrected or not, in path order, takes the Θ'5 twin (± whole turns, same pose, both
    admissible) nearest to the sample before it: the roll stays continuous as long as the
    motor range allows; only where no twin continues it does the Θ'5 window policy decide."""
    if not job.robot.limits.roll_coupling:
        return
    prev = job.start_theta
    for r in range(len(inner.f)):
        inner.theta[r] = _nearest_twin(job, inner.theta[r][None], np.array([prev[4]]))[0]
        prev = inner.theta[r]


def _with_ends(job: SegmentJob, travel, sm: Samples) -> Samples:
    """The interior samples (rows 1 to k − 2 of ``sm``) between the two MFPs, which rows 0 and
    k − 1 receive (in place); the end MFP takes the admissible link coordinates nearest to the
    last fulcrum before it."""
    inner = Samples(**{k: getattr(sm, k)[1:-1] for k in Samples.__dataclass_fields__})  # views
    _roll_continuity(job, inner)
    a, b = job.a, job.b
    last = inner.theta[-1] if len(inner.f) else job.start_theta
    end_theta = nearest_solution(b.alternatives, last)
    end_euler = a.euler_rad + travel  # whole turns chosen to continue the segment
    for r, (f, m, e, th) in ((0, (0.0, a, a.euler_rad, job.start_theta)), (-1, (1.0, b, end_euler, end_theta))):
        sm.f[r] = sm.s[r] = f
        sm.ideal_m[r] = sm.position_m[r] = m.position_m
        sm.ideal_euler_rad[r] = sm.euler_rad[r] = e
        sm.t_s[r], sm.theta[r] = m.time_s, th
        sm.corrected[r] = sm.several[r] = sm.continued[r] = False
        sm.turned_rad[r] = 0.0
    return sm


def _initial(job: SegmentJob, travel) -> tuple[AFPDivision, Samples]:
    a, b = job.a, job.b
    div = afp_divisions(job.path, travel, a.time_s, b.time_s, job.dt_s, job.df_rad, job.dp_m, job.max_fulcrums)
    _check_bound(job, div.n, f"formula (1) asks for {div.n} AFP intervals (limited by {div.limiting})",
                 "raise DP, DF or dT")
    f = np.arange(1, div.n) / div.n
    return div, _with_ends(job, travel, _evaluate(job, travel, f, ends=True))


def _check_bound(job: SegmentJob, intervals: int, what: str, advice: str) -> None:
    if intervals >= 2**62:
        what = what.replace(str(intervals), "more than 10^18")
    if job.fulcrums_before + intervals > job.max_fulcrums:
        raise FulcrumBoundError(
            f"{job.where()}: {what}; with the {job.fulcrums_before} fulcrums before it that exceeds "
            f"generation.max_fulcrums = {job.max_fulcrums}: raise it, or {advice}")
    check_memory(job.fulcrums_before + intervals, what, job.where())


# ----------------------------------------------------------------------------- Θ'5 window


def _twin_steps(sm: Samples, rows: np.ndarray | None = None) -> np.ndarray:
    """Largest change of the link coordinates (n − 1,) [rad] between neighbouring samples with
    Θ'5's change taken modulo a turn (a Θ'5 twin is the same pose); with ``rows``, only the
    intervals starting there."""
    d = np.diff(sm.theta, axis=0) if rows is None else sm.theta[rows + 1] - sm.theta[rows]
    d[:, 4] = np.remainder(d[:, 4] + math.pi, 2 * math.pi) - math.pi
    return row_max(np.abs(d, out=d))


def _window_crossings(sm: Samples) -> np.ndarray:
    """Intervals across which Θ'5 wraps (a change of more than half a turn) between uncorrected
    fulcrums, or beside a correction whose pose is continuous (the change within ``JUMP_RAD``
    modulo a turn of Θ'5): the correction reaches the window's edge (the end of motor 5's range
    on the IRp-6), and the window policy decides there, not the continuity of the correction."""
    wraps = np.flatnonzero(np.abs(np.diff(sm.theta[:, 4])) > math.pi)  # few: the other tests only there
    plain = ~(sm.corrected[wraps] | sm.corrected[wraps + 1]) | (_twin_steps(sm, wraps) <= JUMP_RAD)
    return wraps[plain]


def _other_way(job: SegmentJob, travel) -> tuple[np.ndarray, AFPDivision, Samples, str]:
    """The segment with the roll turned the other way round (Ψ's change ± 360°): the one of
    the two that keeps Θ'5 inside the window, or the reason why neither does."""
    best = None
    ways = []
    for sign in (1.0, -1.0):
        alt = travel.copy()
        alt[2] += sign * 2 * math.pi
        ways.append(alt)
    for alt in sorted(ways, key=lambda w: abs(w[2])):  # the shorter turn first (stable: + on a tie)
        div, sm = _initial(job, alt)
        if len(_window_crossings(sm)) == 0:  # the shorter way that keeps Θ'5 inside: the longer is not needed
            best = (alt, div, sm)
            break
        del sm  # the first way's samples go before the second's come
    if best is None:
        return travel, None, None, "turning the roll the other way round still crosses the window's edge"
    return (*best, "")


def _edge(job: SegmentJob, sm: Samples, k: int) -> tuple[float, float]:
    """The edge of Θ'5's interval [deg] that the roll passes between samples k and k + 1 (the
    upper where Θ'5 wraps downwards), at the tilt Θ'4 [deg] of sample k."""
    t4 = float(sm.theta[k, 3])
    lo, hi = job.robot.limits.theta5_bounds(t4)
    up = sm.theta[k + 1, 4] < sm.theta[k, 4]
    return float(np.rad2deg(hi if up else lo)), float(np.rad2deg(t4))


def _edge_text(job: SegmentJob, sm: Samples, k: int) -> str:
    """'its lower edge … deg at Θ'4 = … deg' for the crossing between samples k and k + 1; for a
    robot with motor position limits also the roll motor there, at the end of its range."""
    edge, t4 = _edge(job, sm, k)
    side = "upper" if sm.theta[k + 1, 4] < sm.theta[k, 4] else "lower"
    text = f"its {side} edge {fixed(edge)} deg at Θ'4 = {fixed(t4)} deg"
    motors = job.robot.motor_limits
    if motors is not None and job.robot.synchro_rad is not None:
        at_edge = sm.theta[k].copy()
        at_edge[4] = math.radians(edge)
        m5 = float(motor_positions(at_edge, robot=job.robot)[4])
        lo, hi = motors.lower[4], motors.upper[4]
        bound, which = (hi, "upper") if abs(m5 - hi) <= abs(m5 - lo) else (lo, "lower")
        text += f": motor 5 = {fixed(m5)} rad, at its {which} motor position limit {bound:g} rad"
    return text


def _paper_note(robot: Robot) -> str:
    """' (the paper's behaviour)' for the paper's IRb-6, else nothing."""
    return " (the paper's behaviour)" if robot is IRB6 else ""


def locate_window(job: SegmentJob, sm: Samples, crossing: WindowCrossing) -> WindowCrossing:
    """The window crossing placed on the segment's final samples (after the refinements and
    the choices at degenerate states, which may move a jump by a fulcrum): a jump's times, Θ'5
    on either side and the edge passed, between the fulcrums where Θ'5 wraps. A ``stay`` (no
    wrap) is returned as it is."""
    wraps = _window_crossings(sm)
    if crossing.chosen != "jump" or not len(wraps):
        return crossing
    k = int(wraps[0])
    edge, t4 = _edge(job, sm, k)
    return replace(crossing, t_s=(float(sm.t_s[k]), float(sm.t_s[k + 1])),
                   link5_jump_deg=(float(np.rad2deg(sm.theta[k, 4])), float(np.rad2deg(sm.theta[k + 1, 4]))),
                   edge_deg=edge, theta4_deg=t4)


def _decide_window(job: SegmentJob, travel, div, sm: Samples, ask) -> tuple[WindowCrossing, tuple]:
    """Announce the window crossing, offer jump / stay / stop, and apply the answer."""
    k = int(_window_crossings(sm)[0])
    t0, t1 = float(sm.t_s[k]), float(sm.t_s[k + 1])
    jump = (float(np.rad2deg(sm.theta[k, 4])), float(np.rad2deg(sm.theta[k + 1, 4])))
    edge, t4 = _edge(job, sm, k)
    edge_text = _edge_text(job, sm, k)
    alt, alt_div, alt_sm, reason = _other_way(job, travel)
    stay_ok = alt_sm is not None
    where = job.where(t0, t1)
    stay_row = alt_sm.theta[np.searchsorted(alt_sm.f, sm.f[k + 1])] if stay_ok else np.full(5, np.nan)
    question = SingularQuestion(
        where, ["theta5_window"], np.stack([sm.theta[k + 1], stay_row, np.full(5, np.nan)]), sm.theta[k],
        labels=(f"jump: Θ'5 {fixed(jump[0])} -> {fixed(jump[1])} deg, the roll motor turns a full circle"
                f"{_paper_note(job.robot)}",
                "stay: roll the other way round, inside the window" + ("" if stay_ok else f" (impossible: {reason})"),
                "stop: plan nothing, and say where (as generation.window = 'error')"),
        default=WINDOW_OPTIONS.index(POLICY_OPTION[job.window]))
    answer, by = ask(question)
    if answer is None:
        answer, by = question.default, f"policy {job.window}"
    chosen = WINDOW_OPTIONS[answer]
    if chosen == "stay" and not stay_ok:
        raise SingularStateError(f"{where}: Θ'5 would cross its window's edge ({edge_text}; {fixed(jump[0])} -> "
                                 f"{fixed(jump[1])} deg) and generation.window = 'stay', but {reason}; choose 'jump'",
                                 where=where)
    if chosen == "stop":
        who = "generation.window = 'error'" if by.startswith("policy") else f"the answer was 'stop' ({by})"
        raise SingularStateError(
            f"{where}: Θ'5 would cross its window's edge ({edge_text}; {fixed(jump[0])} -> {fixed(jump[1])} deg; "
            f"the roll motor turns a full circle) and {who}; alternatives: 'jump'{_paper_note(job.robot)}"
            + (", 'stay' (roll the other way round)" if stay_ok else f" ('stay' is impossible: {reason})"),
            where=where, alternatives=question.alternatives[:2])
    decision = WindowCrossing(job.index, (t0, t1), chosen, by, jump, stay_ok, reason, edge, t4)
    if chosen == "stay":
        return decision, (alt, alt_div, alt_sm), (travel, div, sm)
    return decision, (travel, div, sm), ((alt, alt_div, alt_sm) if stay_ok else None)


# ----------------------------------------------------------------------------- refinement


def _criteria(job: SegmentJob, sm: Samples) -> dict[str, np.ndarray]:
    """Which intervals each refinement wants halved."""
    corrected_end = sm.corrected[:-1] | sm.corrected[1:]
    step = _twin_steps(sm)  # a Θ'5 twin is the same pose: its wrap is the window's (_window_crossings)
    out = {"continuity": corrected_end & (step > JUMP_RAD),
           "euler": euler_steps_exceed(sm.ideal_euler_rad, job.df_rad)}
    if job.kind != "free":
        act = to_actuators(sm.theta, robot=job.robot)
        out["tube"] = probe_tube(act[:-1], act[1:], sm.position_m[:-1], sm.position_m[1:], job.dp_m, job.tool,
                                 robot=job.robot)
    return out


def _refine(job: SegmentJob, div: AFPDivision, travel, sm: Samples, window: WindowCrossing | None, ask):
    """Halve intervals until no criterion asks for it; an interval that cannot shrink further
    is a discontinuous correction (CorrectionError) or a tube that cannot be kept (TubeError);
    Euler steps that do not shrink (Φ turning half round) are counted and left. A correction
    may reach the window's edge (the end of motor 5's range on the IRp-6) only on refined
    samples: the window policy is applied there (``_decide_window``), as between uncorrected
    fulcrums. Returns (samples, counts, window)."""
    counts = {"continuity": 0, "euler": 0, "tube": 0, "euler_unresolved": 0, "continued": 0}
    min_width = (1.0 / div.n) / 2.0**MAX_HALVINGS
    tried: set[float] = set()
    marches: dict[float, _March | None] = {}
    while True:
        if len(_window_crossings(sm)):
            if window is None:
                window, (new_travel, new_div, new_sm), _other = _decide_window(job, travel, div, sm, ask)
                if window.chosen == "stay":
                    return _refine(job, new_div, new_travel, new_sm, window, ask)
            elif window.chosen == "stay":
                _raise_stay_crosses(job, sm, window)
        want = _criteria(job, sm)
        small = np.diff(sm.f) < min_width
        jumps = want["continuity"] & (np.diff(sm.f) < min_width * 2.0**(MAX_HALVINGS - CONTINUE_AFTER_HALVINGS))
        k = next((int(i) for i in np.flatnonzero(jumps) if float(sm.f[i]) not in tried), None)
        failed = any(m is not None and not m.ok for m in marches.values())  # a jump no continuation removes
        if k is not None and counts["continued"] < MAX_CONTINUATIONS and not failed:  # continuity before nearness
            tried.add(float(sm.f[k]))
            new_sm, marches[float(sm.f[k])] = _continue_across(job, sm, k, job.max_correction_m)
            if new_sm is not None:
                sm, counts["continued"] = new_sm, counts["continued"] + 1
                continue
        if (want["continuity"] & small).any():
            k = int(np.flatnonzero(want["continuity"] & small)[0])
            _raise_discontinuous(job, sm, k, _nearest_march(marches, float(sm.f[k])))
        if "tube" in want and (want["tube"] & small).any():
            _raise_tube(job, sm, int(np.flatnonzero(want["tube"] & small)[0]), window)
        counts["euler_unresolved"] = int(np.sum(want["euler"] & small))
        want["euler"] &= ~small
        split = np.zeros(len(sm.f) - 1, dtype=bool)
        for name, mask in want.items():
            counts[name] += int(np.sum(mask & ~split))
            split |= mask
        if not split.any():
            return sm, counts, window
        _check_bound(job, len(sm.f) - 1 + int(split.sum()),
                     f"keeping the corrections continuous, the AFPs' Euler steps within 2·DF and the motion "
                     f"in the tube needs more than {len(sm.f) - 1} AFP intervals", "raise DP or DF")
        k = np.flatnonzero(split)
        mids = 0.5 * (sm.f[k] + sm.f[k + 1])
        cont = sm.continued[k] | sm.continued[k + 1]
        sm = sm.merged(_evaluate(job, travel, mids, sm.theta[k], sm.theta[k + 1], cont))


CONTINUE_AFTER_HALVINGS = 10
"""An interval beside a correction still changing by more than ``JUMP_RAD`` after this many
halvings is taken as the nearest poses' jump: the correction is continued from a neighbour
there (``_continue_across``) [count]."""
MAX_CONTINUATIONS = 8
"""How often one segment's corrections may be continued from a neighbour (``_continue_across``)
before a jump that recurs is refused [count]."""


@dataclass(frozen=True)
class _March:
    """A correction continued row by row from a fulcrum's pose: the rows (m,), their link
    coordinates (m, 5) [rad], poses (m, 4, 4), distances (m,) [m] and turns (m,) [rad], its bound
    [m] and how it ended (``MARCH_ENDS``); ``ok`` whether it joins the poses beyond it within the
    bound."""

    rows: np.ndarray
    theta: np.ndarray
    fk: np.ndarray
    dist_m: np.ndarray
    turned_rad: np.ndarray
    bound_m: float
    end: str

    @property
    def largest_m(self) -> float:
        return float(self.dist_m.max(initial=0.0))

    @property
    def joins(self) -> bool:
        """Whether it is a continuous correction: it rejoins the poses already there or reaches
        the MFP (however far it moves the tool on the way)."""
        return self.end in ("rejoined", "mfp")

    @property
    def ok(self) -> bool:
        return self.joins and self.largest_m <= self.bound_m


MARCH_ENDS = ("rejoined", "mfp", "missed", "max_correction")
"""How a continued correction ends: it rejoins the nearest (or the closed form's) poses, reaches
the MFP's pose, reaches the MFP's row without its pose, or moves the tool farther than
``generation.max_correction`` (where it stops: the run refuses such a correction anyway)."""


def _march(job: SegmentJob, sm: Samples, start: int, step: int, max_correction_m: float | None) -> _March:
    """The correction continued from row ``start`` in the direction ``step`` (±1) until it
    rejoins the pose already there (the nearest, or the closed form's), reaches the MFP, or
    moves the tool farther than ``max_correction_m``. It goes on beyond the bound, so that a
    refusal can say how far the continuous correction would move the tool."""
    T = pose_matrix(sm.ideal_m, sm.ideal_euler_rad)
    nearest_m = np.linalg.norm(sm.position_m - sm.ideal_m, axis=-1)
    prev, r, got, end = sm.theta[start], start + step, [], "rejoined"
    while True:
        th, fk, d, turn = (x[0] for x in continued_pose(T[r][None], prev[None], job.tool, job.robot))
        if same_pose(th, sm.theta[r]):
            break
        if r in (0, len(sm.f) - 1):  # an MFP is reached exactly, or the continuation fails there
            end = "missed" if d > SAME_POSITION_M else "mfp"
            if end == "missed":
                got.append((r, th, fk, d, turn))
            break
        got.append((r, th, fk, d, turn))
        if max_correction_m is not None and d > max_correction_m:
            end = "max_correction"
            break
        prev, r = th, r + step
    rows = np.array([g[0] for g in got], dtype=int)
    bound = continuation_bound(float(nearest_m[rows].max(initial=0.0)), job.dp_m, max_correction_m)
    return _March(rows, np.array([g[1] for g in got]).reshape(-1, 5), np.array([g[2] for g in got]).reshape(-1, 4, 4),
                  np.array([g[3] for g in got]), np.array([g[4] for g in got]), bound, end)


SAME_POSITION_M = 1e-9
"""A continuation that reaches an MFP's position within this [m] has reached the MFP."""


def _continue_across(job: SegmentJob, sm: Samples, k: int, max_correction_m: float | None):
    """Continuity before nearness: where the nearest poses jump between rows k and k + 1, the
    correction continued from row k onwards, or from row k + 1 backwards, whichever moves the
    tool point less (within its bound, ``continuation_bound``). Returns (samples, the march)
    with ``samples`` None where neither continuation holds (then the march that tells why:
    one that joins but moves the tool too far, before one that stops at max_correction,
    before one that misses the MFP)."""
    marches = [_march(job, sm, k, 1, max_correction_m), _march(job, sm, k + 1, -1, max_correction_m)]
    good = [m for m in marches if m.ok and len(m.rows)]
    if not good and any(m.ok for m in marches):  # the nearest poses continue already from one side
        return None, next(m for m in marches if m.ok)
    if not good:
        return None, min(marches, key=lambda m: (0 if m.joins else 1 if m.end == "max_correction" else 2,
                                                 m.largest_m))
    m = min(good, key=lambda m: m.largest_m)
    out = Samples(**{name: getattr(sm, name).copy() for name in sm.__dataclass_fields__})
    r = m.rows
    out.theta[r], out.position_m[r], out.turned_rad[r] = m.theta, m.fk[:, :3, 3], m.turned_rad
    out.euler_rad[r] = matrix_to_euler_zyz(m.fk[:, :3, :3], reference=sm.ideal_euler_rad[r])
    out.corrected[r] = out.continued[r] = True
    return out, m


def _nearest_march(marches: dict, f: float):
    """The continuation tried at the interval starting nearest to the fraction ``f`` (None if none)."""
    tried = [m for m in marches.values() if m is not None]
    if not tried:
        return None
    return marches[min((g for g, m in marches.items() if m is not None), key=lambda g: abs(g - f))]


def _raise_discontinuous(job: SegmentJob, sm: Samples, k: int, march: _March | None = None) -> None:
    d = sm.theta[k + 1] - sm.theta[k]
    j = int(np.argmax(np.abs(d)))
    limits = job.robot.limits
    lo, hi = np.rad2deg(limits.lower[j]), np.rad2deg(limits.upper[j])
    if j == 4 and limits.roll_coupling:  # Θ'5's interval at the left end's Θ'4
        lo, hi = np.rad2deg(limits.theta5_bounds(float(sm.theta[k, 3])))
    ends = np.rad2deg(sm.theta[k:k + 2, j])
    raise CorrectionError(
        f"{job.where(float(sm.t_s[k]), float(sm.t_s[k + 1]))}: the path leaves the working space and no "
        f"continuous correction exists: the nearest admissible poses on either side need Θ'{j + 1} = "
        f"{fixed(ends[0])} deg and {fixed(ends[1])} deg (its limits [{lo:g}, {hi:g}] deg), a jump that no closer "
        f"fulcrum spacing removes; {_why_discontinuous(job, sm, k, march)}")


def _why_discontinuous(job: SegmentJob, sm: Samples, k: int, march: _March | None) -> str:
    """Why no continued correction removes the jump between rows k and k + 1, and what to do."""
    if march is None:
        return ("two admissible poses are equally near there (beyond a joint limit, or on the column axis); "
                "move the path away from that limit or from the axis")
    if march.end == "missed":
        return (f"a correction continued from the neighbouring fulcrum's pose runs on to the MFP but does not "
                f"reach its pose ({march.dist_m[-1]:.3g} m away, turned otherwise): no continuous correction joins "
                f"the two MFPs there; move the path away from that limit")
    if march.end == "max_correction":
        return (f"a correction continued from the neighbouring fulcrum's pose moves the tool point more than "
                f"generation.max_correction = {job.max_correction_m:g} m from the path before it rejoins the "
                f"nearest poses; raise generation.max_correction, or move the path away from that limit")
    if march.ok:  # the continuation from one side slid onto the other side's pose
        return ("a correction continued from the fulcrum on either side ends on the other side's pose: the "
                "continuous correction ends there (at that limit); move the path away from that limit")
    turned = math.degrees(float(np.max(sm.turned_rad[k:k + 2])))
    return (f"a continuous correction exists (continued from the neighbouring fulcrum's pose), but it moves the "
            f"tool point up to {march.largest_m:.3g} m from the path, more than {march.bound_m:.3g} m (the larger "
            f"of {CONTINUATION_FACTOR:g} times the nearest poses' distance, DP/2 and generation.max_correction), "
            f"where the nearest poses turn the tool by up to {turned:.1f} deg instead; set "
            f"generation.max_correction = {_round_up(march.largest_m)} to take it, or move the path away from "
            f"that limit")


def _round_up(x_m: float) -> str:
    """``x_m`` [m] rounded up to two significant digits, as a user would write it in the task."""
    e = math.floor(math.log10(x_m)) - 1 if x_m > 0 else 0
    return f"{math.ceil(x_m / 10.0**e) * 10.0**e:.{max(0, -e)}f}"


def _raise_stay_crosses(job: SegmentJob, sm: Samples, window: WindowCrossing) -> None:
    """The roll turned the other way round ('stay') still reaches the window's edge (an end of
    motor 5's range on the IRp-6) where a correction runs along it (found on refined samples)."""
    k = int(_window_crossings(sm)[0])
    where = job.where(float(sm.t_s[k]), float(sm.t_s[k + 1]))
    inside = "motor 5 inside its range" if job.robot.motor_limits is not None else "Θ'5 inside its window"
    raise SingularStateError(
        f"{where}: Θ'5 would cross its window's edge ({_edge_text(job, sm, k)}) with the roll turned the other "
        f"way round ({window.by}: 'stay'), so neither way round keeps {inside} (the corrections turn the roll "
        f"there); 'jump' jumps there if the corrections are otherwise continuous, or move the path away from "
        f"the working space's edge", where=where)


def _raise_tube(job: SegmentJob, sm: Samples, k: int, window: WindowCrossing | None) -> None:
    hint = ""
    if window is not None and window.chosen == "jump" and job.tool.l6 != 0:
        hint = ("; the Θ'5 window jump swings the tool point round the roll axis by l6: "
                "generation.window = 'stay' rolls the other way round instead")
    raise TubeError(
        f"{job.where(float(sm.t_s[k]), float(sm.t_s[k + 1]))}: the motion linear in the actuator coordinates "
        f"leaves the tube of diameter DP = {job.dp_m:g} m however close the fulcrums are "
        f"({MAX_HALVINGS} halvings){hint}")


# ----------------------------------------------------------------------------- the stage


def plan_segment(job: SegmentJob, ask, way: tuple | None = None) -> SegmentResult:
    """The fulcrums of one segment (both MFPs included) after formula (1), the corrections,
    the window policy and the refinements. ``ask(question)`` returns (answer or None, by).
    ``way``: (the window decision, and another run's ``other``: (Euler travel [rad], division,
    initial samples)) known already: the segment is planned that way, as the decision would
    have planned it, from those samples (used up)."""
    other = None
    if way is not None:
        window, (travel, div, sm) = way
    else:
        travel = euler_travel(job.a.euler_rad, job.b.euler_rad)
        div, sm = _initial(job, travel)
        window = None
        if len(_window_crossings(sm)):
            window, (travel, div, sm), other = _decide_window(job, travel, div, sm, ask)
    sm, counts, window = _refine(job, div, travel, sm, window, ask)
    division = SegmentDivision(job.index, job.path.shape, div.n, div.limiting, DivisionTerms(**div.terms),
                               job.path.length_m, Refinements(**counts), len(sm.f) - 1)
    return SegmentResult(sm, division, window, other)


def several_solutions(job: SegmentJob, sm: Samples):
    """Interior AFPs (rows of ``sm``) with several admissible link coordinates, and those."""
    out = []
    inner = np.arange(1, len(sm.f) - 1)
    rows = inner[~sm.corrected[inner] & sm.several[inner]]
    if not len(rows):
        return out
    ik = inverse_kinematics(pose_matrix(sm.ideal_m[rows], sm.ideal_euler_rad[rows]), job.tool, robot=job.robot)
    for i, r in enumerate(rows):
        alts = unique_rows(ik.solutions[i][ik.solutions_valid[i]])
        if len(alts) > 1:
            out.append((int(r), alts, int(singular_states(sm.theta[r], robot=job.robot))))
    return out

