"""The task's records: frozen dataclasses that check themselves, and the declaration of every key.

A task is the paper's input to PLAN2: the tool (l6, λ6), the main fulcrums (position [m],
time [s], orientation in degrees as the paper gives it), one segment between each pair of
neighbouring fulcrums (shape, ΔT [s]) and the generation parameters (kind, DP [m], DF and
DFW [deg], the singular-state policy). Files speak degrees; the dataclasses keep the
file's numbers (degrees) and offer radians where the planner needs them. Reading and writing
the TOML file is :mod:`irb6_plan.task_io`'s (:func:`~irb6_plan.task_io.load_task`,
:func:`~irb6_plan.task_io.task_to_toml`).

Every problem is a :class:`~irb6_plan.errors.TaskError` naming the key and the value (the
file's reader adds the file and names the file's key), so that the command line can print
one line and exit with status 2. Values are bounded where the formulas need it: lengths [m]
within ±:data:`LENGTH_LIMIT_M`, Euler angles within ±:data:`EULER_LIMIT_DEG` (reduced to one
turn exactly, by ``math.fmod`` in degrees), ``max_fulcrums`` at most
:data:`MAX_FULCRUMS_LIMIT`, numbers within the float range, at most :data:`MAX_OBSTACLES`
obstacles.

Every key of a task file is declared once, as a :class:`Key` of its table's declaration
(:data:`TOOL_KEYS`, :data:`GENERATION_KEYS`, :data:`FULCRUM_KEYS`, :data:`EULER_KEYS`,
:data:`PSI_KEYS`, :data:`SEGMENT_KEYS`, :data:`FRAME_KEYS`, :data:`OBSTACLE_KEYS`,
:data:`LIMITS_KEYS`, :data:`ROBOT_KEYS`): its name in the file, the record's field, its kind
(:data:`FormName`: how it is read, written and held), its check, its default, when it is
written back and the comment (its unit) after it. A record is valid, and as the file's reader
gives it, by construction: its ``__post_init__`` runs its keys' checks and holds its numbers
as the reader does (floats, Euler angles within one turn, Φ "auto"'s hint from the position),
once, as it is built, by the file's reader or by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, ClassVar, Literal, get_args

from .errors import TaskError, escape
from .kinematics.forward import Tool
from .limit_quantities import JERK_QUANTITIES, LIMIT_QUANTITIES, period_problem
from .params import CONTROLLER_LIMITS, IRB6, MotionLimits, Robot

__all__ = [
    "EULER_KEYS",
    "FRAME_KEYS",
    "FRAMES",
    "FULCRUM_KEYS",
    "FormName",
    "GENERATION_KEYS",
    "Key",
    "LIMITS_KEYS",
    "OBSTACLE_KEYS",
    "PSI_KEYS",
    "REQUIRED",
    "ROBOT_KEYS",
    "SEGMENT_KEYS",
    "TABLES",
    "TOOL_KEYS",
    "GENERATION_KINDS",
    "DefinedOrientation",
    "FrameName",
    "Generation",
    "GenerationKind",
    "MainFulcrum",
    "NondefinedOrientation",
    "OBSTACLE_ATTACHMENTS",
    "OBSTACLE_SHAPES",
    "Obstacle",
    "ObstacleAttachment",
    "ObstacleShape",
    "Orientation",
    "SHAPES",
    "SINGULAR_POLICIES",
    "SegmentShape",
    "SingularPolicy",
    "WINDOW_POLICIES",
    "Segment",
    "TOOL_RADIUS_M",
    "Task",
    "WindowPolicy",
    "WorkpieceFrame",
    "validate_task",
]

SegmentShape = Literal["line", "cylindrical", "spherical"]
FrameName = Literal["cartesian", "cylindrical", "spherical"]
GenerationKind = Literal["free", "rough", "accurate"]
SingularPolicy = Literal["nearest", "first", "error"]
WindowPolicy = Literal["jump", "stay", "error"]
ObstacleShape = Literal["box", "sphere", "cylinder"]
ObstacleAttachment = Literal["base", "workpiece"]
SHAPES = get_args(SegmentShape)
FRAMES = get_args(FrameName)
GENERATION_KINDS = get_args(GenerationKind)
SINGULAR_POLICIES = get_args(SingularPolicy)
WINDOW_POLICIES = get_args(WindowPolicy)
OBSTACLE_SHAPES = get_args(ObstacleShape)
OBSTACLE_ATTACHMENTS = get_args(ObstacleAttachment)
TOOL_RADIUS_M = 0.008
"""Default radius [m] of the tool's collision cylinder (and of the tool drawn by the viewer)."""
MIN_MFP, MAX_MFP = 2, 50
DEFAULT_MAX_FULCRUMS = 1_000_000
MAX_FULCRUMS_LIMIT = 10**10
"""The largest ``max_fulcrums`` accepted (no machine holds more; the memory check refuses far less)."""
LENGTH_LIMIT_M = 100.0
"""Positions, tool offsets and tolerances [m] beyond this are refused (the arm reaches ~1.5 m)."""
EULER_LIMIT_DEG = 1.0e6
"""Euler angles [deg] beyond this are refused: up to it floats resolve 1.2e-10 deg, and the
angle is reduced to one turn exactly (``math.fmod``); beyond it the reduction would be noise."""


MAX_OBSTACLES = 1000
"""The most ``[[obstacle]]`` tables a task may have [count]: a workstation has tens; at 1,000
the paper's example plans in 4.4 s (2.7 s without obstacles; the clearance check is linear in
the obstacles), and each cell of a study plans it again."""

_EULER_UNIT = " deg (beyond it floats cannot resolve the angle to the precision the tube needs)"

# --------------------------------------------------------------------------- the checks
# Each names the key (the record's: "generation.DP"; the reader renames it by the file's key,
# "fulcrum[1].T") and the value. Every key's bound is one of these, declared with its key below.

Check = Callable[[str, object], None]


def _finite(key: str, value, limit: float | None = None, unit: str = "") -> float:
    """A number field checked as the file's reader does: a number, finite, within ±limit."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskError("must be a number", key=key, value=value)
    try:
        float(value)
    except OverflowError:  # an integer past the float range (math.isfinite would raise it)
        raise TaskError("is beyond the range of floating-point numbers (about ±1.8e308)", key=key,
                        value=value) from None
    if not math.isfinite(value):
        raise TaskError("must be finite", key=key, value=value)
    if limit is not None and abs(value) > limit:
        raise TaskError(f"must be within ±{limit:g}{unit}", key=key, value=value)
    return value


def _at_least_zero(key: str, value, limit: float | None = None) -> None:
    if _finite(key, value, limit) < 0:
        raise TaskError("must be >= 0", key=key, value=value)


def _vector(key: str, value, limit: float | None = None, unit: str = "", *, positive: bool = False) -> None:
    """A 3-vector field: a tuple of three finite numbers (each > 0 if ``positive``)."""
    if not isinstance(value, tuple) or len(value) != 3:
        raise TaskError("must be a list of 3 numbers", key=key, value=list(value) if isinstance(value, list) else value)
    for i, x in enumerate(value):
        _finite(f"{key}[{i}]", x, limit, unit)
        if positive and not x > 0:
            raise TaskError("must be > 0", key=f"{key}[{i}]", value=x)


def _one_of(key: str, value, options) -> None:
    """A record's enumerated field checked as the file's key would be (TaskError: key, value)."""
    if value not in options:
        raise TaskError(f"must be one of {', '.join(repr(o) for o in options)}", key=key, value=value)


def _positive(key: str, value, *, limit: float | None = None, upper: float | None = None) -> None:
    """A field that must be a finite number > 0 (within ±limit, at most upper)."""
    if not _finite(key, value) > 0:
        raise TaskError("must be > 0", key=key, value=value)
    if limit is not None and value > limit:
        raise TaskError(f"must be within ±{limit:g}", key=key, value=value)
    if upper is not None and value > upper:
        raise TaskError(f"must be <= {upper:g}", key=key, value=value)


def _servo_period(key: str, value) -> None:
    """The servo period [s], within :data:`~irb6_plan.limit_quantities.PERIOD_BOUNDS_S`."""
    why = period_problem(_finite(key, value))  # "must be finite" first, from _finite
    if why:
        raise TaskError(why, key=key, value=value)


def _number(limit: float | None = None, unit: str = "") -> Check:
    return lambda key, v: _finite(key, v, limit, unit)


def _nonneg(limit: float | None = None) -> Check:
    return lambda key, v: _at_least_zero(key, v, limit)


def _over_zero(limit: float | None = None, upper: float | None = None) -> Check:
    return lambda key, v: _positive(key, v, limit=limit, upper=upper)


def _three(limit: float | None = None, unit: str = "", positive: bool = False) -> Check:
    return lambda key, v: _vector(key, v, limit, unit, positive=positive)


def _option(options) -> Check:
    return lambda key, v: _one_of(key, v, options)


def _or_none(check: Check) -> Check:
    """``check``, for a key whose None means "not given"."""
    return lambda key, v: None if v is None else check(key, v)


def _fulcrum_bound(key: str, m) -> None:
    if isinstance(m, bool) or not isinstance(m, int) or not 2 <= m <= MAX_FULCRUMS_LIMIT:
        raise TaskError(f"must be an integer from 2 to {MAX_FULCRUMS_LIMIT:.0e}", key=key, value=m)


def _answers(key: str, c) -> None:
    if not isinstance(c, tuple) or any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < 100 for x in c):
        raise TaskError("must be a list of alternative numbers (integers 0..99), one per singular-state "
                        "question in the order they are asked", key=key, value=list(c) if isinstance(c, tuple) else c)


def _name(key: str, v) -> None:
    if not isinstance(v, str) or (v and not v.strip()):
        raise TaskError("must be a non-empty string", key=key, value=v)


def _an_orientation(key: str, v) -> None:
    if not isinstance(v, (DefinedOrientation, NondefinedOrientation)):
        raise TaskError("must be a DefinedOrientation or a NondefinedOrientation", key=key, value=v)


def _each_positive(key: str, v) -> None:
    for i, x in enumerate(v):
        if not x > 0:
            raise TaskError("must be > 0", key=f"{key}[{i}]", value=x)


# --------------------------------------------------------------------------- the keys


REQUIRED = object()
"""The default of a key the file must give."""
Keep = Literal["always", "set", "data"]
FormName = Literal["number", "angle", "vector3", "angles", "option", "integer", "integers", "label", "degrees5",
                   "robot", "orientation"]
"""A key's kind: how the file's reader reads it and the writer writes it
(:data:`irb6_plan.task_io.FORMS`), and how a record holds it (:data:`HELD`)."""


def _one_turn(x) -> float:
    """An angle [deg] as a float within one turn, (−360, 360): exact (``math.fmod``)."""
    return math.fmod(float(x), 360.0)


HELD: dict[str, Callable[[object], object]] = {
    "number": float,
    "angle": _one_turn,
    "vector3": lambda v: tuple(float(x) for x in v),
    "angles": lambda v: tuple(_one_turn(x) for x in v),
}
"""How a record holds a key of each numeric kind, checked, as the file's reader gives it
(floats, Euler angles within one turn): a hand-built record holds what a file's would."""


@dataclass(frozen=True)
class Key:
    """One key of a task file, declared once: ``toml`` its name in the file, ``field`` the
    record's field (``tool.l6``: the task's tool's), ``form`` its kind (:data:`FormName`), ``check``
    its bound (run when the record is built; TaskError naming the key and the value),
    ``default`` the value of a key the file leaves out (:data:`REQUIRED`: it must not),
    ``keep`` when it is written back (``always``; ``set``: unless it has its default, in the
    dict and in the TOML text; ``data``: always in the dict, in the text unless default),
    ``comment`` what follows its value in the TOML text (the unit), ``shapes`` the obstacle
    shapes that have the key and need it (empty: every shape has it)."""

    toml: str
    field: str
    form: FormName
    check: Check | None = None
    default: object = REQUIRED
    keep: Keep = "always"
    comment: str = ""
    shapes: tuple[str, ...] = ()

    def value(self, record):
        """The key's value in ``record`` (a dotted ``field`` goes through the records on its way)."""
        for name in self.field.split("."):
            record = getattr(record, name)
        return record

    def written(self, value, *, text: bool) -> bool:
        """Whether ``value`` is written back, in the TOML text (``text``) or the dict."""
        if self.keep == "always" or (self.keep == "data" and not text):
            return True
        return value is not None and value != self.default


_M, _DEG, _S = "   # m", "   # deg", "   # s"
TOOL_KEYS = (
    Key("l6", "tool.l6", "number", _number(LENGTH_LIMIT_M), comment="          # m"),
    Key("lambda6", "tool.lambda6", "number", _nonneg(LENGTH_LIMIT_M), comment="     # m"),
    Key("radius", "tool_radius_m", "number", _over_zero(limit=LENGTH_LIMIT_M), TOOL_RADIUS_M, "set",
        "     # m, the tool's collision cylinder"),
)
GENERATION_KEYS = (
    Key("kind", "kind", "option", _option(GENERATION_KINDS)),
    Key("DP", "dp_m", "number", _over_zero(limit=LENGTH_LIMIT_M), comment="       # m"),
    Key("DF", "df_deg", "number", _over_zero(upper=360.0), comment="       # deg"),
    Key("DFW", "dfw_deg", "number", _or_none(_over_zero(upper=360.0)), None, "set", "      # deg"),
    Key("singular", "singular", "option", _option(SINGULAR_POLICIES), "nearest"),
    Key("max_fulcrums", "max_fulcrums", "integer", _fulcrum_bound, DEFAULT_MAX_FULCRUMS, "data"),
    Key("constraint_tol", "constraint_tol_m", "number", _or_none(_over_zero(limit=LENGTH_LIMIT_M)), None, "set", _M),
    Key("window", "window", "option", _option(WINDOW_POLICIES), "jump", "data"),
    Key("max_correction", "max_correction_m", "number", _or_none(_nonneg()), None, "set", _M),
    Key("choices", "choices", "integers", _answers, (), "data", "   # answers to the singular-state questions"),
    Key("clearance", "clearance_m", "number", _nonneg(), 0.0, "set", _M),
)
FULCRUM_KEYS = (
    Key("position", "position_m", "vector3", _three(LENGTH_LIMIT_M, " m"), comment=_M),
    Key("T", "time_s", "number", _nonneg(), comment=_S),
    Key("orientation", "orientation", "orientation", _an_orientation),
)
EULER_KEYS = (  # orientation = { euler = [Φ, Θ, Ψ], frame = "..." } (Φ may be "auto")
    Key("euler", "euler_deg", "angles", _three(EULER_LIMIT_DEG, _EULER_UNIT), comment=_DEG),
    Key("frame", "frame", "option", _option(FRAMES), "cartesian", "data"),
)
PSI_KEYS = (  # orientation = { psi = Ψ }
    Key("psi", "psi_deg", "angle", _number(EULER_LIMIT_DEG, _EULER_UNIT), comment=f"{_DEG}, nondefined"),
)
SEGMENT_KEYS = (
    Key("shape", "shape", "option", _option(SHAPES)),
    Key("dT", "dt_s", "number", _over_zero(), comment=_S),
)
FRAME_KEYS = (
    Key("position", "position_m", "vector3", _three(LENGTH_LIMIT_M, " m"), comment=_M),
    Key("rpy_deg", "rpy_deg", "vector3", _three(EULER_LIMIT_DEG, _EULER_UNIT), (0.0, 0.0, 0.0), comment=_DEG),
)
OBSTACLE_KEYS = (
    Key("shape", "shape", "option", _option(OBSTACLE_SHAPES)),
    Key("name", "name", "label", _name, ""),
    Key("position", "position_m", "vector3", _three(), comment=_M),
    Key("rpy_deg", "rpy_deg", "vector3", _three(), (0.0, 0.0, 0.0), comment=_DEG),
    Key("size", "size_m", "vector3", _three(positive=True), None, "set", _M, shapes=("box",)),
    Key("radius", "radius_m", "number", _over_zero(), None, "set", _M, shapes=("sphere", "cylinder")),
    Key("length", "length_m", "number", _over_zero(), None, "set", _M, shapes=("cylinder",)),
    Key("attached", "attached", "option", _option(OBSTACLE_ATTACHMENTS), "base", "data"),
)
LIMITS_KEYS = (  # degrees in the file, radians in params.MotionLimits (which checks in its own words)
    *(Key(q.file_field, q.api_field, "degrees5", _each_positive, getattr(CONTROLLER_LIMITS, q.api_field))
      for q in LIMIT_QUANTITIES),
    *(Key(q.file_field, q.api_field, "degrees5", _each_positive, None, "set")
      for q in JERK_QUANTITIES),  # None: each acceleration limit / JERK_RISE_S (MotionLimits.of)
    Key("period_s", "period_s", "number", _servo_period, CONTROLLER_LIMITS.period_s),
)
ROBOT_KEYS = (Key("model", "robot", "robot", default=IRB6),)
TABLES = {"tool": True, "generation": True, "fulcrum": True, "segment": True, "limits": False, "obstacle": False,
          "frame": False, "robot": False}
"""The task file's top-level tables, each with whether the file must have it."""


def _default(keys, toml: str):
    """The declared default of key ``toml`` of ``keys`` (a record's field default)."""
    return next(k.default for k in keys if k.toml == toml)


def _applies(record, k: Key) -> bool:
    """Whether ``record`` has key ``k`` (an obstacle has the keys of its shape)."""
    return not k.shapes or record.shape in k.shapes


def _check_keys(record, keys, table: str) -> None:
    """Every key's declared check on ``record``'s value, named ``table.key``; then the record's
    own fields held as the file's reader gives them (:func:`_held`)."""
    for k in keys:
        if k.check is not None and _applies(record, k):
            k.check(f"{table}.{k.toml}", k.value(record))
    for name, value in _held(record, keys).items():
        if "." not in name:  # a field of another record (the task's tool's): the task holds it
            object.__setattr__(record, name, value)  # frozen: set once, as it is built


def _held(record, keys) -> dict:
    """field -> the value a checked numeric key of ``keys`` holds as the reader gives it
    (:data:`HELD`), for those of ``record`` that are not so already (an int, an angle beyond a turn)."""
    given = ((k.field, k.value(record), HELD[k.form]) for k in keys if k.form in HELD and _applies(record, k))
    return {name: held for name, v, hold in given if v is not None and not _same(held := hold(v), v)}


def _same(a, b) -> bool:
    """``a`` and ``b`` equal to the type of every value (1 and 1.0 differ: the reader gives floats)."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_same, a, b))
    return type(a) is type(b) and a == b


# --------------------------------------------------------------------------- the records


@dataclass(frozen=True)
class DefinedOrientation:
    """A defined MFP orientation (``orientation = { euler = [...] }``): Euler angles Φ, Θ, Ψ
    [deg] in a ``frame`` of Figure 1. ``phi_auto``: the file gave Φ as "auto" (Cartesian frame
    only): Φ comes from the constraint equation and ``euler_deg[0]`` is only a hint, the azimuth
    of the point (its :class:`MainFulcrum` sets it). The angles are held within one turn."""

    euler_deg: tuple[float, float, float]
    frame: FrameName = _default(EULER_KEYS, "frame")
    phi_auto: bool = False
    defined: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _check_keys(self, EULER_KEYS, "orientation")
        if self.phi_auto and self.frame != "cartesian":
            raise TaskError('Φ = "auto" is for Euler angles in the cartesian frame', key="orientation.euler",
                            value=self.frame)


@dataclass(frozen=True)
class NondefinedOrientation:
    """A nondefined MFP orientation (``orientation = { psi = ... }``): only Ψ [deg] is given; Φ
    and Θ follow the position, and the task is planned with DF = 360° (the paper)."""

    psi_deg: float
    defined: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _check_keys(self, PSI_KEYS, "orientation")


Orientation = DefinedOrientation | NondefinedOrientation
"""An MFP's orientation: one of the two records (``isinstance`` tells which; so does ``.defined``)."""


@dataclass(frozen=True)
class MainFulcrum:
    """A main fulcrum (MFP): tool-point position [m], reference time T [s], orientation. An
    orientation with Φ = "auto" gets the azimuth of the position as its hint."""

    position_m: tuple[float, float, float]
    time_s: float
    orientation: DefinedOrientation | NondefinedOrientation

    def __post_init__(self) -> None:
        _check_keys(self, FULCRUM_KEYS, "fulcrum")
        o = self.orientation
        if isinstance(o, DefinedOrientation) and o.phi_auto:  # the cartesian frame (the orientation checks)
            hint = math.degrees(math.atan2(self.position_m[1], self.position_m[0]))
            if o.euler_deg[0] != hint:
                object.__setattr__(self, "orientation", replace(o, euler_deg=(hint, *o.euler_deg[1:])))


@dataclass(frozen=True)
class Segment:
    """The trajectory segment between two neighbouring MFPs: its shape and ΔT [s]."""

    shape: SegmentShape
    dt_s: float

    def __post_init__(self) -> None:
        _check_keys(self, SEGMENT_KEYS, "segment")


@dataclass(frozen=True)
class Generation:
    """Generation parameters: kind, DP [m], DF and DFW [deg], policy and bounds, as the file's
    ``[generation]`` table gives them (a key the file may leave out is None here).

    ``df_deg`` is the file's DF; the planner uses :attr:`Task.effective_df_deg` (360° where an
    orientation is nondefined, as the paper says). ``constraint_tol_m`` is the file's
    ``constraint_tol`` (None: DP/2, :attr:`effective_constraint_tol_m`). ``window`` is the
    policy where the roll would cross the Θ'5 window's edge: ``jump`` (the paper's behaviour),
    ``stay`` (roll the other way round, inside the window) or ``error``. ``max_correction_m``
    [m] (None: unbounded) stops a run whose largest working-space correction exceeds it.
    ``choices`` answers the singular-state questions in the order they are asked (what the
    dialog's user chose), before the policies.
    """

    kind: GenerationKind
    dp_m: float
    df_deg: float
    dfw_deg: float | None
    singular: SingularPolicy = _default(GENERATION_KEYS, "singular")
    max_fulcrums: int = _default(GENERATION_KEYS, "max_fulcrums")
    constraint_tol_m: float | None = _default(GENERATION_KEYS, "constraint_tol")
    window: WindowPolicy = _default(GENERATION_KEYS, "window")
    max_correction_m: float | None = _default(GENERATION_KEYS, "max_correction")
    choices: tuple[int, ...] = _default(GENERATION_KEYS, "choices")
    clearance_m: float = _default(GENERATION_KEYS, "clearance")
    """Smallest admitted distance [m] of any link or the tool to an obstacle, and of the tool to
    the arm (``generation.clearance``; only checked where the task has obstacles)."""

    def __post_init__(self) -> None:
        # Every key's bound (GENERATION_KEYS), so that a task changed with dataclasses.replace
        # fails as its file would.
        _check_keys(self, GENERATION_KEYS, "generation")
        if self.kind != "free" and self.dfw_deg is None:
            raise TaskError(f"missing: {self.kind} generation needs DFW [deg]", key="generation.DFW")

    @property
    def effective_constraint_tol_m(self) -> float:
        """Largest constraint residual accepted at an MFP [m]: the key or DP/2 (the tube radius)."""
        return self.constraint_tol_m if self.constraint_tol_m is not None else self.dp_m / 2


@dataclass(frozen=True)
class WorkpieceFrame:
    """The workpiece frame {W} in the base frame: ``position_m`` [m] and ``rpy_deg`` (roll,
    pitch, yaw [deg], URDF's convention R = Rz(yaw)·Ry(pitch)·Rx(roll)). The task's MFP
    positions and Cartesian orientations are given in {W}."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = _default(FRAME_KEYS, "rpy_deg")

    def __post_init__(self) -> None:
        _check_keys(self, FRAME_KEYS, "frame")


@dataclass(frozen=True)
class Obstacle:
    """An obstacle of the workcell: a ``box`` (``size_m``: its three edge lengths), a ``sphere``
    (``radius_m``) or a ``cylinder`` (``radius_m``, ``length_m`` along its own z axis), centred
    at ``position_m`` [m] and turned by ``rpy_deg`` [deg] (URDF's roll, pitch, yaw), in the base
    frame (``attached = "base"``) or in the workpiece frame (``"workpiece"``: it moves with
    the workpiece, in the placement study too). ``name`` "" (the default) is the obstacle's
    place in its task, ``obstacle[i]``, as the file's reader names an unnamed one (the
    :class:`Task` gives it)."""

    shape: ObstacleShape
    position_m: tuple[float, float, float]
    rpy_deg: tuple[float, float, float] = _default(OBSTACLE_KEYS, "rpy_deg")
    size_m: tuple[float, float, float] | None = None
    radius_m: float | None = None
    length_m: float | None = None
    name: str = _default(OBSTACLE_KEYS, "name")
    attached: ObstacleAttachment = _default(OBSTACLE_KEYS, "attached")

    def __post_init__(self) -> None:
        for k in OBSTACLE_KEYS:  # the keys its shape needs (an unknown shape needs none: refused below)
            if self.shape in k.shapes and k.value(self) is None:
                raise TaskError("missing required key", key=f"obstacle.{k.toml}")
        _check_keys(self, OBSTACLE_KEYS, "obstacle")


@dataclass(frozen=True)
class Task:
    """A validated PLAN2 task."""

    tool: Tool
    generation: Generation
    fulcrums: tuple[MainFulcrum, ...]
    segments: tuple[Segment, ...]
    source: str = field(default="<task>", compare=False)
    limits: MotionLimits = CONTROLLER_LIMITS
    """Motor and link speed, acceleration and jerk limits and the servo period (the ``[limits]`` table)."""
    obstacles: tuple[Obstacle, ...] = ()
    """The workcell's obstacles (``[[obstacle]]``), in the order of the file."""
    frame: WorkpieceFrame | None = None
    """The workpiece frame (``[frame]``); None: the MFPs are given in the base frame."""
    tool_radius_m: float = _default(TOOL_KEYS, "radius")
    """Radius [m] of the tool's collision cylinder, flange to tool point (``tool.radius``)."""
    robot: Robot = _default(ROBOT_KEYS, "model")
    """The arm (``[robot] model``): :data:`irb6_plan.IRB6` (default) or :data:`irb6_plan.IRP6P`."""

    def __post_init__(self) -> None:
        _typed("tool", self.tool, Tool)
        _check_keys(self, TOOL_KEYS, "tool")
        held = _held(self, TOOL_KEYS)  # the tool's lengths as floats, as the file's reader gives them
        tool = {name.split(".", 1)[1]: v for name, v in held.items() if name.startswith("tool.")}
        if tool:
            object.__setattr__(self, "tool", replace(self.tool, **tool))
        _typed("generation", self.generation, Generation)
        _typed("robot", self.robot, Robot, "params.Robot (irb6_plan.IRB6 or irb6_plan.IRP6P)")
        _typed("limits", self.limits, MotionLimits)
        _limits_in_degrees(self.limits)
        if self.frame is not None:
            _typed("frame", self.frame, WorkpieceFrame)
        fulcrum_count(len(self.fulcrums))
        for i, f in enumerate(self.fulcrums):
            _typed(f"fulcrum[{i}]", f, MainFulcrum)
            if i and not f.time_s > self.fulcrums[i - 1].time_s:
                raise TaskError(f"times must increase; the previous fulcrum has T = {self.fulcrums[i - 1].time_s!r}",
                                key=f"fulcrum[{i}].T", value=f.time_s)
        if len(self.segments) != len(self.fulcrums) - 1:
            raise TaskError(f"{len(self.fulcrums)} fulcrums need {len(self.fulcrums) - 1} segments", key="segment",
                            value=f"{len(self.segments)} segments")
        for i, sg in enumerate(self.segments):
            _typed(f"segment[{i}]", sg, Segment)
        obstacle_count(len(self.obstacles))
        names: set[str] = set()
        named = []
        for i, ob in enumerate(self.obstacles):
            _typed(f"obstacle[{i}]", ob, Obstacle)
            if not ob.name:  # unnamed: its place, as the file's reader names it
                ob = replace(ob, name=f"obstacle[{i}]")
            if ob.name in names:
                raise TaskError("another obstacle has this name", key=f"obstacle[{i}].name", value=ob.name)
            names.add(ob.name)
            named.append(ob)
        if tuple(named) != self.obstacles:
            object.__setattr__(self, "obstacles", tuple(named))

    def with_fulcrum(self, fulcrum: MainFulcrum, segment: Segment | None = None) -> "Task":
        """A new Task with ``fulcrum`` appended as its last MFP (its T [s] after the last one's),
        joined to the last one by ``segment`` (default: a copy of the task's last segment, its
        shape and dT). This task is unchanged; the new one is checked as any Task is (times
        increasing, at most MAX_MFP fulcrums). :func:`irb6_plan.write_task` writes it to a file."""
        _typed("fulcrum", fulcrum, MainFulcrum)
        seg = self.segments[-1] if segment is None else segment
        _typed("segment", seg, Segment)
        return replace(self, fulcrums=self.fulcrums + (fulcrum,), segments=self.segments + (seg,))

    @property
    def effective_df_deg(self) -> float:
        """The DF [deg] the planner uses: 360 where any MFP's orientation is nondefined (the paper
        "arbitrarily accepts DF = 360°"), else the file's ``generation.df_deg``."""
        if any(isinstance(f.orientation, NondefinedOrientation) for f in self.fulcrums):
            return 360.0
        return self.generation.df_deg


def _limits_in_degrees(limits: MotionLimits) -> None:
    """TaskError unless ``limits`` (radians, checked by MotionLimits itself) are what a task
    file's ``[limits]`` can say: each in degrees finite (1e307 rad/s is inf deg/s)."""
    if limits is CONTROLLER_LIMITS:
        return
    for k in LIMITS_KEYS:
        if k.form == "degrees5" and k.value(limits) is not None:  # a jerk left None is derived
            for i, x in enumerate(k.value(limits)):
                _finite(f"limits.{k.toml}[{i}]", math.degrees(x))


def _typed(key: str, value, cls, what: str = "") -> None:
    if not isinstance(value, cls):
        raise TaskError(f"must be a {what or cls.__name__}", key=key, value=value)


def fulcrum_count(n: int) -> None:
    """TaskError unless a task's ``n`` main fulcrums are within MIN_MFP..MAX_MFP."""
    if not MIN_MFP <= n <= MAX_MFP:
        raise TaskError(f"a task needs {MIN_MFP} to {MAX_MFP} main fulcrums", key="fulcrum", value=f"{n} fulcrums")


def obstacle_count(n: int) -> None:
    """TaskError unless a task's ``n`` obstacles are at most :data:`MAX_OBSTACLES`."""
    if n > MAX_OBSTACLES:
        raise TaskError(f"a task has at most {MAX_OBSTACLES} obstacles (MAX_OBSTACLES)", key="obstacle",
                        value=f"{n} obstacles")


def validate_task(task) -> Task:
    """``task`` if it is a :class:`Task`, else a TaskError naming what it is. A Task is valid
    by construction (its records' ``__post_init__`` check every key and hold their numbers as
    the file's reader gives them), so this is the one check :func:`~irb6_plan.plan` makes of
    a task: of an object that is not one, which has no ``__post_init__`` to run."""
    if not isinstance(task, Task):
        missing = next((n for n in ("generation", "fulcrums", "tool") if not hasattr(task, n)), None)
        why = f"{type(task).__name__!r} object has no attribute {missing!r}" if missing else "not a Task"
        raise TaskError(f"not a valid Task object ({escape(why, 120)})", file=str(getattr(task, "source", "<task>")))
    return task
