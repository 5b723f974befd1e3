"""The run's summary as typed records: frozen dataclasses, one field per fact, built once by
:func:`irb6_plan.report.build_summary` and never changed afterwards; and the servo stage's
:class:`SetpointSummary`, built once by :func:`irb6_plan.report.build_setpoint_summary` for
:func:`irb6_plan.servo.servo`. The motion-limit records (:class:`LimitsDeg`, :class:`PeakRatios`,
:class:`FeasibilityCheck` and its :class:`SpeedPeaks` and :class:`AccelerationPeaks`, one record
in two units) are made from the declaration of the four quantities
(:data:`irb6_plan.limit_quantities.LIMIT_QUANTITIES`), their fields in its order.

Field names are the JSON keys of the files (a plan's JSON, NPZ and CSV sidecar carry
``dataclasses.asdict`` of a :class:`Summary`, non-finite floats as null), so that what a file
says and what the API gives are the same words. Fulcrums are named by their 1-based CSV
``index`` (and an MFP also by ``fulcrum``, its 0-based place in the task file, as the file's
key ``fulcrum[i]``); lengths are [m], angles [deg] (the summary is a file's view), times [s].

:func:`summary_from_json` reads such a dict back into the records (:meth:`Trajectory.read`):
every field round-trips; a non-finite float reads back as NaN, except where a field may be
None (``max_tube_distance_m`` of a free plan, say), where JSON's null reads back as None.

Files carry the version of this format (:data:`FORMAT_VERSION`, the metadata's
``format_version``; files of release 0.2.0 and before have none, version 0). A summary of
this version is read strictly: a key too many or too few is damage and an error. An older or
newer one is read loosely, so that every file irb6-plan wrote stays readable:

- a missing key takes the record field's default where it has one, else: None where the field
  may be None, NaN for a float, ``()`` for a list, a record read loosely from ``{}`` for a
  record, ``RobotCheck(model=robot)`` for ``robot`` (:func:`summary_from_json`'s argument;
  files before the key had it only in their task), and None for a missing str, int or bool;
- an unknown key (a newer version's) is ignored: it is not kept in the record.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from dataclasses import dataclass, field

from .limit_quantities import CONSTRAINT_NAMES, JERK_NAMES, JERK_QUANTITIES, LIMIT_QUANTITIES, quantity

__all__ = [
    "AIFPDivisions",
    "AccelerationPeaks",
    "Clearance",
    "Correction",
    "Counts",
    "DivisionTerms",
    "FastestLimiting",
    "FeasibilityCheck",
    "JerkRatios",
    "KIND_AFP",
    "KIND_AIFP",
    "KIND_MFP",
    "LimitsDeg",
    "MFPConstraint",
    "MotorLimitsCheck",
    "MotorRange",
    "PeakRatios",
    "PinocchioCheck",
    "Refinements",
    "RobotCheck",
    "SegmentDivision",
    "ServoLimiting",
    "SetpointSummary",
    "SingularChoice",
    "SingularEvent",
    "SingularFulcrum",
    "SpeedPeaks",
    "Stretch",
    "Summary",
    "Violation",
    "WINDOW_JUMP_STATE",
    "WindowAlternative",
    "WindowAlternativeRefused",
    "WindowCrossing",
    "WindowJump",
    "WorstPeak",
    "FORMAT_VERSION",
    "record_from_json",
    "summary_from_json",
]

FORMAT_VERSION = 1
"""The version of the trajectory files' metadata and summary (``format_version``, written since
release 0.3.0; absent, version 0, in the files of release 0.2.0 and before)."""

KIND_MFP, KIND_AFP, KIND_AIFP = "MFP", "AFP", "AIFP"
"""The fulcrum kinds, as the CSV's ``kind`` column and :class:`Counts` name them."""


@dataclass(frozen=True)
class Counts:
    """How many fulcrums of each kind the trajectory has, and in all."""

    MFP: int
    AFP: int
    AIFP: int
    total: int


@dataclass(frozen=True)
class DivisionTerms:
    """Each term of formula (1) as a count of pieces: |ΔΦ|, |ΔΘ|, |ΔΨ| over 2·DF, |ΔT| over
    2·ΔT, and the pieces the sagitta needs within DP/2 (0 if one piece keeps it)."""

    phi: float
    theta: float
    psi: float
    time: float
    sagitta: float


@dataclass(frozen=True)
class Refinements:
    """How many AFP intervals of a segment were halved, and why: for a continuous correction,
    for an Euler step above 2·DF, for the tube; Euler steps left above 2·DF at the halving
    bound; and ``continued``, how often the nearest poses jumped and the correction was
    continued from the neighbouring fulcrum's pose instead (docs/plan2.md)."""

    continuity: int
    euler: int
    tube: int
    euler_unresolved: int
    continued: int = 0


@dataclass(frozen=True)
class SegmentDivision:
    """Formula (1) on one segment: ``n`` AFP intervals, the term that set it, and ``n_final``
    intervals after the refinements."""

    segment: int
    shape: str
    n: int
    limiting: str
    terms: DivisionTerms
    length_m: float
    refinements: Refinements
    n_final: int


@dataclass(frozen=True)
class AIFPDivisions:
    """Formulas (2), (3) over all intervals: the N they asked for and the N after the tube test."""

    intervals: int
    initial_N_total: int
    final_N_total: int
    raised_intervals: int
    max_N: int


@dataclass(frozen=True)
class MFPConstraint:
    """An MFP's constraint residual [m] and the turn of Φ [deg] that satisfies it; ``fulcrum``
    is its place in the task file (0-based), ``index`` its CSV number."""

    fulcrum: int
    index: int
    residual_m: float
    phi_change_deg: float


@dataclass(frozen=True)
class Correction:
    """A fulcrum moved into the working space: how far [m], how much turned [deg], the joints
    (1..5) it left at a limit, and, in the same order, which limit binds each: ``"Θ'2"`` for a
    joint limit, ``"motor 2"`` for a motor position limit (a robot with motor limits; files
    written before this field read as empty)."""

    index: int
    kind: str
    segment: int
    t_s: float
    moved_m: float
    turned_deg: float
    joints_at_limit: tuple[int, ...]
    limits_at: tuple[str, ...] = ()


@dataclass(frozen=True)
class WindowCrossing:
    """Where the roll would cross the Θ'5 window's edge in a segment (between the times
    ``t_s``: for a jump, the two main fulcrums it lies between, as the summary's
    :class:`WindowJump` has them), what was done (``jump`` or ``stay``) and by whom, the jump of
    Θ'5 [deg], whether staying inside the window was possible (else why not), the edge of Θ'5's
    interval the roll would pass [deg] and the tilt Θ'4 [deg] it was taken at (the edge moves
    with Θ'4 on the IRp-6; None in files written before they were recorded)."""

    segment: int
    t_s: tuple[float, float]
    chosen: str
    by: str
    link5_jump_deg: tuple[float, float]
    stay_possible: bool
    stay_reason: str
    edge_deg: float | None = None
    theta4_deg: float | None = None


@dataclass(frozen=True)
class WindowAlternative:
    """The other Θ'5 window policy, planned: its fulcrum count and the range of Θ'5 and Θa5 [deg]."""

    window: str
    planned: bool = field(default=True, init=False)
    fulcrums: int
    theta5_range_deg: tuple[float, float]
    act5_range_deg: tuple[float, float]


@dataclass(frozen=True)
class WindowAlternativeRefused:
    """The other Θ'5 window policy cannot be planned: the planner's reason."""

    window: str
    planned: bool = field(default=False, init=False)
    reason: str


@dataclass(frozen=True)
class RobotCheck:
    """The arm the trajectory was planned for (``params.Robot.name``: "irb6", "irp6p")."""

    model: str


@dataclass(frozen=True)
class MotorRange:
    """One motor's range over the trajectory and its position limits [rad from the encoder
    index], and the smaller margin to them [rad]."""

    motor: int
    min_rad: float
    max_rad: float
    lower_rad: float
    upper_rad: float
    margin_rad: float


@dataclass(frozen=True)
class MotorLimitsCheck(RobotCheck):
    """For an arm with motor position limits (the IRp-6): every fulcrum against them, as the
    joint limits are (the planner keeps every fulcrum inside, so this is the margin)."""

    motors: tuple[MotorRange, ...]
    inside_motor_limits: bool


@dataclass(frozen=True)
class SingularEvent:
    """A singular state passed between two neighbouring fulcrums (``between``, their CSV
    numbers, at the times ``t_s``): ``roll_vertical``, or a :class:`WindowJump`."""

    state: str
    between: tuple[int, int]
    t_s: tuple[float, float]


WINDOW_JUMP_STATE = "theta5_window_jump"
"""The ``state`` of a :class:`WindowJump` in a summary's ``singular_events``."""


@dataclass(frozen=True)
class WindowJump(SingularEvent):
    """A Θ'5 window jump (``state`` :data:`WINDOW_JUMP_STATE`) between two main fulcrums:
    Θ'5 and Θa5 [deg] on either side."""

    link5_deg: tuple[float, float]
    act5_deg: tuple[float, float]


@dataclass(frozen=True)
class SingularFulcrum:
    """A fulcrum at a singular state: its states and link coordinates Θ'1..Θ'5 [deg]."""

    index: int
    kind: str
    t_s: float
    states: tuple[str, ...]
    link_deg: tuple[float, ...]


@dataclass(frozen=True)
class SingularChoice:
    """A choice among admissible solutions: where (fulcrums by their CSV number), the states,
    the alternatives' link coordinates [deg], the one chosen and by whom."""

    where: str
    states: tuple[str, ...]
    alternatives_deg: tuple[tuple[float, ...], ...]
    chosen: int
    by: str


@dataclass(frozen=True)
class PinocchioCheck:
    """Every fulcrum against Pinocchio on the URDF: the largest differences [m, deg], the
    smallest Jacobian singular value and where, and the fulcrums below its tolerance (the
    count complete, the list at most :data:`irb6_plan.report.SINGULAR_LISTED`). NaN where the
    check did not run (``verified`` false)."""

    verified: bool
    max_position_error_m: float
    max_orientation_error_deg: float
    min_sigma: float
    min_sigma_index: int | None
    jacobian_singular_count: int
    jacobian_singular_fulcrums: tuple[int, ...]


@dataclass(frozen=True)
class WorstPeak:
    """The largest peak/limit ratio: which quantity, axis (1..5), where (CSV index) and when [s]."""

    quantity: str
    axis: int
    ratio: float
    index: int
    t_s: float


def _record(name: str, fields: list[tuple], doc: str) -> type:
    """A frozen record of this module named ``name`` with ``fields`` [(name, type[, field])] in order,
    made from a declaration (its fields are not written out here)."""
    return dataclasses.make_dataclass(name, fields, frozen=True, namespace={"__module__": __name__, "__doc__": doc})


def _peaks(name: str, q) -> type:
    """The per-axis peaks of the quantities of ``q``'s time derivative (a
    :class:`~irb6_plan.limit_quantities.LimitQuantity`), their fields ending in its file unit:
    the peak and its limit, their ratio, where (the CSV index) and when [s]."""
    what = q.words.split()[-1]
    return _record(name, [(f"peak_{q.file_unit}", tuple[float, ...]), (f"limit_{q.file_unit}", tuple[float, ...]),
                          ("ratio", tuple[float, ...]), ("index", tuple[int, ...]), ("t_s", tuple[float, ...])],
                   f"Per axis: the peak {what} and its limit [{q.shown_unit}], their ratio, where and when.")


SpeedPeaks = _peaks("SpeedPeaks", quantity("motor_velocity"))
AccelerationPeaks = _peaks("AccelerationPeaks", quantity("motor_acceleration"))
PEAKS_OF_ORDER = {1: SpeedPeaks, 2: AccelerationPeaks}
"""The peaks record of a quantity by its time derivative (:attr:`LimitQuantity.order`)."""

FeasibilityCheck = _record(
    "FeasibilityCheck",
    [("feasible", bool), ("worst", WorstPeak)] + [(q.name, PEAKS_OF_ORDER[q.order]) for q in LIMIT_QUANTITIES],
    """The plan's motion at its own times against the task's limits
    (:func:`irb6_plan.feasibility.feasibility`), in degrees: the verdict, the worst peak and one
    :class:`SpeedPeaks` or :class:`AccelerationPeaks` per quantity of
    :data:`~irb6_plan.limit_quantities.LIMIT_QUANTITIES` (``motor_velocity``, ...).""")


@dataclass(frozen=True)
class Violation:
    """A fulcrum or a motion closer to an obstacle (or the tool to the arm) than the clearance:
    ``where`` ("fulcrum" or "motion"), ``rows`` the CSV numbers of its fulcrum (twice) or of
    the motion's two, when [s], the two bodies (None: a motion that could not be certified
    clear), what the first was near ("obstacle" or "arm"; None with the pair), how near [m]."""

    where: str
    rows: tuple[int, int]
    t_s: float
    pair: tuple[str, str] | None
    against: str | None
    distance_m: float
    certified: bool


@dataclass(frozen=True)
class Clearance:
    """The workcell's clearances [m]: the smallest at a fulcrum (where, when, between which
    bodies), the certified lower bound over the motion between fulcrums, the tool against the
    arm, the joint-space radii [m/rad] of the bound, the configurations evaluated, and the
    violations found."""

    clearance_m: float
    min_m: float
    min_index: int
    min_t_s: float
    min_pair: tuple[str, str]
    motion_min_m: float | None
    motion_min_between: tuple[int, int] | None
    tool_arm_min_m: float | None
    tool_arm_min_index: int | None
    tool_arm_min_pair: tuple[str, str] | None
    radii_m_per_rad: tuple[float, ...]
    evaluations: int
    violations: tuple[Violation, ...]


@dataclass(frozen=True)
class Summary:
    """What a PLAN2 run made and met: counts, the generation parameters (DP [m], DF [deg] as
    planned and as the file gave it: 360 where an orientation is nondefined, DFW [deg]), the
    largest distances and errors, the divisions, the MFPs' constraint, the corrections (all,
    the largest first), the Θ'5 window, the arm (and its motor limits), singular states and
    choices, the Pinocchio check, the feasibility at the task's times and the clearances (None
    without obstacles)."""

    task: str
    generation: str
    counts: Counts
    DP_m: float
    DF_deg: float
    DF_deg_given: float
    DFW_deg: float | None
    window: str
    duration_s: float
    max_path_distance_m: float
    max_tube_distance_m: float | None
    max_orientation_error_deg: float | None
    max_orientation_error_index: int | None
    afp_divisions: tuple[SegmentDivision, ...]
    aifp_divisions: AIFPDivisions | None
    mfp_constraint: tuple[MFPConstraint, ...]
    corrections_count: int
    max_correction_m: float
    corrections: tuple[Correction, ...]
    window_crossings: tuple[WindowCrossing, ...]
    window_alternative: WindowAlternative | WindowAlternativeRefused | None
    robot: RobotCheck | MotorLimitsCheck
    singular_events: tuple[SingularEvent | WindowJump, ...]
    singular_fulcrum_count: int
    singular_fulcrums: tuple[SingularFulcrum, ...]
    choices: tuple[SingularChoice, ...]
    pinocchio: PinocchioCheck
    feasibility: FeasibilityCheck
    clearance: Clearance | None
    off_path_count: int | None = None
    """Fulcrums farther than DP/2 from the ideal path (the trajectory's ``off_path`` column):
    the corrected ones and the AIFPs between them; None in files written before it."""


# ----------------------------------------------------------------------------- the servo stage


@dataclass(frozen=True)
class ServoLimiting:
    """What limits a setpoint stream with task timing, measured on the stream written: the
    constraint at >= the active level (:data:`irb6_plan.limit_quantities.ACTIVE`) of its limit for the
    largest share of the time, that share, and the TOPP grid points used. Where no limit reaches
    the active level the share is 0 and the constraint is the one used most (as
    ``largest_peak_ratio`` has it): the task's times are slower than the limits allow, or a
    stretched span's time-optimal law was rounded up to the period or slowed uniformly."""

    constraint: str
    active_fraction: float
    grid_points: int


@dataclass(frozen=True)
class FastestLimiting:
    """What limits a time-optimal (``fastest``) stream: as :class:`ServoLimiting` (measured on
    the stream written), and the optimal duration [s] before rounding up to the period."""

    constraint: str
    active_fraction: float
    optimal_duration_s: float
    grid_points: int


@dataclass(frozen=True)
class Stretch:
    """A span between two MFPs (0-based, as ``span`` is) that the motors cannot make in its
    task duration [s]: the duration it gets, the shortest possible, and the limit that sets it."""

    span: int
    mfps: tuple[int, int]
    task_duration_s: float
    duration_s: float
    shortest_s: float
    limiting: str


PeakRatios = _record(
    "PeakRatios", [(name, float) for name in CONSTRAINT_NAMES],
    """Each of the 20 limits' largest use over the stream (peak/limit), in the order of
    :data:`irb6_plan.limit_quantities.CONSTRAINT_NAMES` (``motor1_velocity``, ...).""")

JerkRatios = _record(
    "JerkRatios", [(name, float) for name in JERK_NAMES],
    """Each of the 10 jerk limits' largest use over the stream (peak/limit), the jerk measured as
    the setpoints' checks measure it (third differences of the positions at the servo period), in
    the order of :data:`irb6_plan.limit_quantities.JERK_NAMES` (``motor1_jerk``, ...).""")

LimitsDeg = _record(
    "LimitsDeg", [(q.file_field, tuple[float, ...]) for q in LIMIT_QUANTITIES]
    + [(q.file_field, tuple[float, ...] | None, dataclasses.field(default=None)) for q in JERK_QUANTITIES],
    """The motion limits a stream was made with, per axis, in file units [deg/s, deg/s², deg/s³]:
    one field per quantity of :data:`~irb6_plan.limit_quantities.LIMIT_QUANTITIES`
    (``motor_velocity_deg_s``, ...), then the jerks of
    :data:`~irb6_plan.limit_quantities.JERK_QUANTITIES` (``motor_jerk_deg_s3``, ...; None in a
    file written before they were: derived from the accelerations, as the stream was).""")


@dataclass(frozen=True)
class SetpointSummary:
    """What :func:`irb6_plan.servo.servo` made: the setpoints at the period [s], the timing
    and durations [s], what limits it and the spans stretched, when each MFP is reached [s]
    (and its task time), the largest use of each limit, the largest distance from the ideal
    path [m] against DP [m], the spline's knots, the limits used, and the arm with its motor
    ranges. A setpoint CSV's sidecar carries ``dataclasses.asdict`` of it."""

    task: str
    timing: str
    period_s: float
    setpoints: int
    duration_s: float
    task_duration_s: float
    limiting: ServoLimiting | FastestLimiting
    stretches: tuple[Stretch, ...]
    mfp_times_s: tuple[float, ...]
    task_mfp_times_s: tuple[float, ...]
    peak_ratio: PeakRatios
    largest_peak_ratio: float
    max_path_distance_m: float
    DP_m: float
    setpoints_beside_corrections: int
    widened_intervals: int
    plan_largest_distance_m: float
    knots: int
    knots_added: int
    limits: LimitsDeg
    robot: RobotCheck | MotorLimitsCheck | None = None
    """The arm, and for one with motor position limits every setpoint's motor positions (as the
    CSV's ``motor1_rad..motor5_rad`` hold them) against them; None in files written before it."""
    peak_jerk_ratio: JerkRatios | None = None
    """The jerk limits' largest use (:class:`JerkRatios`); None in files written before it."""
    stopped_at_mfps: tuple[int, ...] = ()
    """The interior MFPs (numbered from 0) where the stream comes to rest: with ``task`` timing
    every one; with ``fastest``, those whose corner is too sharp to blend and those its law would
    pass slower than a stop pays (:data:`irb6_plan.servo.timelaw.STOP_BELOW`). Empty in files
    written before it."""


# ----------------------------------------------------------------------------- reading back


def summary_from_json(data: dict, *, loose: bool = False, robot: str = "irb6") -> Summary:
    """A :class:`Summary` from the dict its JSON parses to: strictly (``loose`` false, a file of
    :data:`FORMAT_VERSION`) or loosely (an older or newer file; ``robot`` names the arm a
    summary without a ``robot`` key was planned for). See the module docstring."""
    if loose and isinstance(data, dict) and "robot" not in data:
        data = {**data, "robot": {"model": robot}}
    return record_from_json(Summary, data, loose=loose)


def record_from_json(cls, data: dict, *, loose: bool = False):
    """The record ``cls`` (any of this module's) from the dict its JSON parses to: each field
    read as its annotation says (records within records, tuples, None where allowed; NaN for
    a null float). Strictly, a key too many or too few is an error (KeyError), except that a
    field with a default (one added after files were written) may be missing and takes it;
    ``loose``, any missing key takes its default and an unknown key is ignored (see the
    module docstring)."""
    if not isinstance(data, dict):
        raise TypeError(f"{cls.__name__}: expected an object, got {type(data).__name__}")
    hints = _hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    extra = set(data) - {f.name for f in dataclasses.fields(cls)}
    if extra and not loose:
        raise KeyError(f"{cls.__name__}: unknown key {sorted(extra)[0]!r}")
    values = {}
    for f in fields:
        if f.name in data:
            values[f.name] = _value(hints[f.name], data[f.name], loose)
        elif f.default is not dataclasses.MISSING:
            values[f.name] = f.default
        elif not loose:
            raise KeyError(f"{cls.__name__}: missing key {f.name!r}")
        else:
            values[f.name] = _missing(hints[f.name])
    return cls(**values)


@functools.cache
def _hints(cls) -> dict:
    """``typing.get_type_hints(cls)``, once a record class: it evaluates every annotation's
    text, two thirds of reading a sidecar's summary when done at each read."""
    return typing.get_type_hints(cls)


def _missing(tp):
    """The value of a key an older file lacks, read loosely (see the module docstring)."""
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(options) < len(typing.get_args(tp)):
            return None
        records = [a for a in options if dataclasses.is_dataclass(a)]
        return record_from_json(records[0], {}, loose=True) if records else None
    if dataclasses.is_dataclass(tp):
        return record_from_json(tp, {}, loose=True)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        return () if len(args) == 2 and args[1] is Ellipsis else None
    return math.nan if tp is float else None


def _value(tp, v, loose: bool = False):
    """``v`` (parsed JSON) as the annotated type ``tp``."""
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None and len(options) < len(typing.get_args(tp)):
            return None
        records = [a for a in options if dataclasses.is_dataclass(a)]
        if records:
            return _union_record(records, v, loose)
        return _value(options[0], v, loose)
    if dataclasses.is_dataclass(tp):
        return record_from_json(tp, v, loose=loose)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], x, loose) for x in v)
        if len(args) != len(v):
            raise ValueError(f"expected {len(args)} values, got {len(v)}")
        return tuple(_value(a, x, loose) for a, x in zip(args, v, strict=True))
    if tp is float:
        if v is None:
            return math.nan
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"expected a number, got {v!r}")
        return float(v)
    if tp is int or tp is bool or tp is str:
        if not isinstance(v, tp) or (tp is int and isinstance(v, bool)):
            raise TypeError(f"expected {tp.__name__}, got {v!r}")
        return v
    raise TypeError(f"cannot read a {tp!r}")  # pragma: no cover - every field's type is above


def _union_record(records, v, loose: bool):
    """The record of a union whose fields are the keys (WindowJump before SingularEvent, ...);
    loosely, the one sharing the most keys with ``v`` (the fewest missing on a tie)."""
    keys = set(v) if isinstance(v, dict) else set()
    fitting = [a for a in records if _discriminates(a, v if isinstance(v, dict) else {})]
    for a in sorted(fitting, key=lambda a: -len(dataclasses.fields(a))):
        if keys == {f.name for f in dataclasses.fields(a)}:
            return record_from_json(a, v, loose=loose)
    if loose and fitting:
        def fit(a):
            names = {f.name for f in dataclasses.fields(a)}
            return (len(keys & names), -len(names - keys))
        return record_from_json(max(fitting, key=fit), v, loose=True)
    raise KeyError(f"no record of {', '.join(a.__name__ for a in records)} has the keys {sorted(keys)}")


def _discriminates(cls, v: dict) -> bool:
    """A record with a constant field (``planned``) takes only data that has its value
    (loosely, data without the key too)."""
    return all(v.get(f.name, f.default) == f.default for f in dataclasses.fields(cls) if not f.init)
