"""The task file: frozen dataclasses, TOML loading and validation, and writing it back.

A task is the paper's input to PLAN2: the tool (l6, λ6), the main fulcrums (position [m],
time [s], orientation in degrees as the paper gives it), one segment between each pair of
neighbouring fulcrums (shape, ΔT [s]) and the generation parameters (kind, DP [m], DF and
DFW [deg], the singular-state policy). Files speak degrees; the dataclasses keep the
file's numbers (degrees) and offer radians where the planner needs them.

Every problem is a :class:`~irb6_plan.errors.TaskError` naming the file, the key and the
value, so that the command line can print one line and exit with status 2. Values are bounded
where the formulas need it: lengths [m] within ±:data:`LENGTH_LIMIT_M`, Euler angles within
±:data:`EULER_LIMIT_DEG` (reduced to one turn exactly, by ``math.fmod`` in degrees),
``max_fulcrums`` at most :data:`MAX_FULCRUMS_LIMIT`, integers within the float range, at most
:data:`MAX_OBSTACLES` obstacles; a task file is read up to :data:`MAX_TASK_BYTES`, and its TOML
nests at most :data:`MAX_TOML_DEPTH` deep (checked before it is parsed).

Every key of a task file is declared once, as a :class:`Key` of its table's declaration
(:data:`TOOL_KEYS`, :data:`GENERATION_KEYS`, :data:`FULCRUM_KEYS`, :data:`EULER_KEYS`,
:data:`PSI_KEYS`, :data:`SEGMENT_KEYS`, :data:`FRAME_KEYS`, :data:`OBSTACLE_KEYS`,
:data:`LIMITS_KEYS`, :data:`ROBOT_KEYS`): its name in the file, the record's field, how it is
read and written (its :class:`Form`), its check, its default, when it is written back and the
comment (its unit) after it. The records' ``__post_init__`` run the checks, once, as a record
is built (by the file's reader or by hand); the reader (:func:`parse_task`), :func:`task_data`,
:func:`task_to_toml` and :func:`validate_task` go through the declarations.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, ClassVar, Literal, get_args

from .errors import TaskError, escape
from .guards import read_regular
from .kinematics import Tool
from .limit_quantities import LIMIT_QUANTITIES, period_problem
from .params import CONTROLLER_LIMITS, IRB6, ROBOTS, MotionLimits, Robot, robot_named

__all__ = [
    "EULER_KEYS",
    "FRAME_KEYS",
    "FRAMES",
    "FULCRUM_KEYS",
    "Form",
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
    "LIMIT_KEYS",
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
    "load_task",
    "parse_task",
    "task_data",
    "task_to_toml",
    "validate_task",
    "with_robot",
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
MAX_TASK_BYTES = 2**20
"""A task file is read up to this size [bytes] (1 MiB: a task of 1,000 obstacles and 50 fulcrums is about
100 kB, and Python's TOML parser takes about 10 s a MiB of small tables)."""
LENGTH_LIMIT_M = 100.0
"""Positions, tool offsets and tolerances [m] beyond this are refused (the arm reaches ~1.5 m)."""
EULER_LIMIT_DEG = 1.0e6
"""Euler angles [deg] beyond this are refused: up to it floats resolve 1.2e-10 deg, and the
angle is reduced to one turn exactly (``math.fmod``); beyond it the reduction would be noise."""


MAX_OBSTACLES = 1000
"""The most ``[[obstacle]]`` tables a task may have [count]: a workstation has tens; at 1,000
the paper's example plans in 4.4 s (2.7 s without obstacles; the clearance check is linear in
the obstacles), and each cell of a study plans it again."""
MAX_TOML_DEPTH = 32
"""The deepest a task file's TOML may nest [levels]: table-header and key parts (dots) plus
open ``[`` and ``{``. The format needs 3 (``[[fulcrum]]``, its ``orientation = { euler = [...] }``);
Python's TOML parser takes a time that grows with the square of the depth (a 400,000-deep
dotted header ran for minutes), so deeper files are refused before they are parsed."""


_EULER_UNIT = " deg (beyond it floats cannot resolve the angle to the precision the tube needs)"

# --------------------------------------------------------------------------- the checks
# Each names the key (the record's: "generation.DP"; the reader renames it by the file's key,
# "fulcrum[1].T") and the value. Every key's bound is one of these, declared with its key below.

Check = Callable[[str, object], None]


def _finite(key: str, value, limit: float | None = None, unit: str = "") -> float:
    """A number field checked as the file's reader does: a number, finite, within ±limit."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskError("must be a number", key=key, value=value)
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


def _plain(x):
    """numpy scalars as Python numbers, so that a hand-built task is written like a file's."""
    return x.item() if hasattr(x, "item") and hasattr(x, "dtype") and getattr(x, "ndim", 1) == 0 else x


def _fmt(x: float) -> str:
    return repr(float(x))


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(text, ensure_ascii=False)


def _list_text(values, fmt=_fmt) -> str:
    return f"[{', '.join(fmt(v) for v in values)}]"


@dataclass(frozen=True)
class Form:
    """How a key's value is read and written: ``convert(reader, value, path)`` gives the field's
    value from the file's (or from a record's own, for :func:`validate_task`: numbers as floats),
    refusing what cannot be converted (a TaskError naming the file's key ``path``); ``data``
    gives the value of the dict a TOML file parses to, ``text`` its TOML text. ``convert`` None:
    the key is read by its table's own code (the fulcrum's orientation, an inline table)."""

    convert: Callable[[_Reader, object, str], object] | None
    data: Callable[[object], object]
    text: Callable[[object], str]


_NUMBER = Form(lambda rd, v, path: rd.float(path, v), _plain, _fmt)
_VECTOR3 = Form(lambda rd, v, path: rd.vector(v, path, 3), lambda v: [_plain(x) for x in v], _list_text)
_OPTION = Form(lambda rd, v, path: v, lambda v: v, _toml_string)  # the record checks the option
_INTEGER = Form(lambda rd, v, path: v, _plain, str)
_INTEGERS = Form(lambda rd, v, path: tuple(v) if isinstance(v, list) else v, lambda v: [_plain(c) for c in v],
                 lambda v: _list_text(v, str))
_NAME = Form(lambda rd, v, path: rd.fail(path, v, "must be a non-empty string") if v == "" else v, lambda v: v,
             _toml_string)  # "" names no obstacle in a file (a record's "" is "unnamed": obstacle[i])
_DEGREES5 = Form(lambda rd, v, path: rd.vector(v, path, 5), lambda v: [math.degrees(x) for x in v],
                 lambda v: _list_text(math.degrees(x) for x in v))  # radians in the record
_ROBOT = Form(lambda rd, v, path: ROBOTS[rd.option(v, path, tuple(ROBOTS))], lambda r: r.name,
              lambda r: _toml_string(r.name))
_ORIENTATION = Form(None, lambda o: _orientation_data(o), lambda o: _orientation_text(o))

REQUIRED = object()
"""The default of a key the file must give."""
Keep = Literal["always", "set", "data"]


@dataclass(frozen=True)
class Key:
    """One key of a task file, declared once: ``toml`` its name in the file, ``field`` the
    record's field (``tool.l6``: the task's tool's), ``form`` how it is read and written, ``check``
    its bound (run when the record is built; TaskError naming the key and the value),
    ``default`` the value of a key the file leaves out (:data:`REQUIRED`: it must not),
    ``keep`` when it is written back (``always``; ``set``: unless it has its default, in the
    dict and in the TOML text; ``data``: always in the dict, in the text unless default),
    ``comment`` what follows its value in the TOML text (the unit), ``shapes`` the obstacle
    shapes that have the key and need it (empty: every shape has it)."""

    toml: str
    field: str
    form: Form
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
    Key("l6", "tool.l6", _NUMBER, _number(LENGTH_LIMIT_M), comment="          # m"),
    Key("lambda6", "tool.lambda6", _NUMBER, _nonneg(LENGTH_LIMIT_M), comment="     # m"),
    Key("radius", "tool_radius_m", _NUMBER, _over_zero(limit=LENGTH_LIMIT_M), TOOL_RADIUS_M, "set",
        "     # m, the tool's collision cylinder"),
)
GENERATION_KEYS = (
    Key("kind", "kind", _OPTION, _option(GENERATION_KINDS)),
    Key("DP", "dp_m", _NUMBER, _over_zero(limit=LENGTH_LIMIT_M), comment="       # m"),
    Key("DF", "df_deg", _NUMBER, _over_zero(upper=360.0), comment="       # deg"),
    Key("DFW", "dfw_deg", _NUMBER, _or_none(_over_zero(upper=360.0)), None, "set", "      # deg"),
    Key("singular", "singular", _OPTION, _option(SINGULAR_POLICIES), "nearest"),
    Key("max_fulcrums", "max_fulcrums", _INTEGER, _fulcrum_bound, DEFAULT_MAX_FULCRUMS, "data"),
    Key("constraint_tol", "constraint_tol_m", _NUMBER, _or_none(_over_zero(limit=LENGTH_LIMIT_M)), None, "set", _M),
    Key("window", "window", _OPTION, _option(WINDOW_POLICIES), "jump", "data"),
    Key("max_correction", "max_correction_m", _NUMBER, _or_none(_nonneg()), None, "set", _M),
    Key("choices", "choices", _INTEGERS, _answers, (), "data", "   # answers to the singular-state questions"),
    Key("clearance", "clearance_m", _NUMBER, _nonneg(), 0.0, "set", _M),
)
FULCRUM_KEYS = (
    Key("position", "position_m", _VECTOR3, _three(LENGTH_LIMIT_M, " m"), comment=_M),
    Key("T", "time_s", _NUMBER, _nonneg(), comment=_S),
    Key("orientation", "orientation", _ORIENTATION, _an_orientation),
)
EULER_KEYS = (  # orientation = { euler = [Φ, Θ, Ψ], frame = "..." } (Φ may be "auto")
    Key("euler", "euler_deg", _VECTOR3, _three(EULER_LIMIT_DEG, _EULER_UNIT), comment=_DEG),
    Key("frame", "frame", _OPTION, _option(FRAMES), "cartesian", "data"),
)
PSI_KEYS = (  # orientation = { psi = Ψ }
    Key("psi", "psi_deg", _NUMBER, _number(EULER_LIMIT_DEG, _EULER_UNIT), comment=f"{_DEG}, nondefined"),
)
SEGMENT_KEYS = (
    Key("shape", "shape", _OPTION, _option(SHAPES)),
    Key("dT", "dt_s", _NUMBER, _over_zero(), comment=_S),
)
FRAME_KEYS = (
    Key("position", "position_m", _VECTOR3, _three(LENGTH_LIMIT_M, " m"), comment=_M),
    Key("rpy_deg", "rpy_deg", _VECTOR3, _three(EULER_LIMIT_DEG, _EULER_UNIT), (0.0, 0.0, 0.0), comment=_DEG),
)
OBSTACLE_KEYS = (
    Key("shape", "shape", _OPTION, _option(OBSTACLE_SHAPES)),
    Key("name", "name", _NAME, _name, ""),
    Key("position", "position_m", _VECTOR3, _three(), comment=_M),
    Key("rpy_deg", "rpy_deg", _VECTOR3, _three(), (0.0, 0.0, 0.0), comment=_DEG),
    Key("size", "size_m", _VECTOR3, _three(positive=True), None, "set", _M, shapes=("box",)),
    Key("radius", "radius_m", _NUMBER, _over_zero(), None, "set", _M, shapes=("sphere", "cylinder")),
    Key("length", "length_m", _NUMBER, _over_zero(), None, "set", _M, shapes=("cylinder",)),
    Key("attached", "attached", _OPTION, _option(OBSTACLE_ATTACHMENTS), "base", "data"),
)
LIMITS_KEYS = (  # degrees in the file, radians in params.MotionLimits (which checks in its own words)
    *(Key(q.file_field, q.api_field, _DEGREES5, _each_positive, getattr(CONTROLLER_LIMITS, q.api_field))
      for q in LIMIT_QUANTITIES),
    Key("period_s", "period_s", _NUMBER, _servo_period, CONTROLLER_LIMITS.period_s),
)
ROBOT_KEYS = (Key("model", "robot", _ROBOT, default=IRB6),)
TABLES = {"tool": True, "generation": True, "fulcrum": True, "segment": True, "limits": False, "obstacle": False,
          "frame": False, "robot": False}
"""The task file's top-level tables, each with whether the file must have it."""
LIMIT_KEYS = tuple(k.toml for k in LIMITS_KEYS[:4])
"""The ``[limits]`` table's five-number keys [deg/s, deg/s²]; ``period_s`` [s] is the sixth key."""


def _default(keys, toml: str):
    """The declared default of key ``toml`` of ``keys`` (a record's field default)."""
    return next(k.default for k in keys if k.toml == toml)


def _check_keys(record, keys, table: str) -> None:
    """Every key's declared check on ``record``'s value, named ``table.key``."""
    for k in keys:
        if k.check is not None and (not k.shapes or record.shape in k.shapes):
            k.check(f"{table}.{k.toml}", k.value(record))


# --------------------------------------------------------------------------- the records


@dataclass(frozen=True)
class DefinedOrientation:
    """A defined MFP orientation (``orientation = { euler = [...] }``): Euler angles Φ, Θ, Ψ
    [deg] in a ``frame`` of Figure 1. ``phi_auto``: the file gave Φ as "auto" (Cartesian frame
    only): Φ comes from the constraint equation and ``euler_deg[0]`` is only a hint, the azimuth
    of the point."""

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
    """A main fulcrum (MFP): tool-point position [m], reference time T [s], orientation."""

    position_m: tuple[float, float, float]
    time_s: float
    orientation: DefinedOrientation | NondefinedOrientation

    def __post_init__(self) -> None:
        _check_keys(self, FULCRUM_KEYS, "fulcrum")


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
    """Motor and link speed and acceleration limits and the servo period (the ``[limits]`` table)."""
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
        _typed("generation", self.generation, Generation)
        _typed("robot", self.robot, Robot, "params.Robot (irb6_plan.IRB6 or irb6_plan.IRP6P)")
        _typed("limits", self.limits, MotionLimits)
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

    @property
    def effective_df_deg(self) -> float:
        """The DF [deg] the planner uses: 360 where any MFP's orientation is nondefined (the paper
        "arbitrarily accepts DF = 360°"), else the file's ``generation.df_deg``."""
        if any(isinstance(f.orientation, NondefinedOrientation) for f in self.fulcrums):
            return 360.0
        return self.generation.df_deg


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


# --------------------------------------------------------------------------- the reader


class _Reader:
    """Converts a task file's values into the records' (its keys' forms), naming the file in
    every TaskError; the records check the bounds as they are built (their keys' checks), and
    :meth:`built` names their errors by the file's key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, value, message: str):
        raise TaskError(message, file=self.source, key=key, value=value)

    def table(self, data, key: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(data, dict):
            self.fail(key, data, "must be a table")
        unknown = sorted(set(data) - allowed)
        if unknown:
            self.fail(
                f"{key}.{unknown[0]}" if key else unknown[0], data[unknown[0]],
                f"unknown key; valid keys here: {', '.join(sorted(allowed))}",
            )
        missing = sorted(required - set(data))
        if missing:
            self.fail(f"{key}.{missing[0]}" if key else missing[0], None, "missing required key")
        return data

    def keys(self, data, path: str, keys, shape: str | None = None) -> dict:
        """Table ``data`` (the file's ``path``) checked against ``keys`` (those an obstacle of
        ``shape`` has) and read: field -> value, converted by each key's form, or its default."""
        keys = [k for k in keys if not k.shapes or shape in k.shapes]
        self.table(data, path, {k.toml for k in keys}, {k.toml for k in keys if k.default is REQUIRED or k.shapes})
        return {k.field: k.form.convert(self, data[k.toml], f"{path}.{k.toml}") if k.toml in data else k.default
                for k in keys if k.form.convert is not None}

    def array(self, data: dict, name: str) -> list[tuple[str, object]]:
        """The file's ``[[name]]`` tables, each with its key (``name[i]``)."""
        items = data[name]
        if not isinstance(items, list):
            self.fail(name, items, f"must be an array of tables [[{name}]]")
        return [(f"{name}[{i}]", x) for i, x in enumerate(items)]

    def built(self, prefix: str, make, *args, strip: str = "", value=None, **kwargs):
        """``make(*args, **kwargs)`` (a record); its TaskError named by the file's key: ``strip``
        (the record's own prefix, "fulcrum.") replaced by ``prefix`` ("fulcrum[1]."), or
        ``prefix`` put before it; ``value`` (if given) shown instead of the record's."""
        try:
            return make(*args, **kwargs)
        except TaskError as exc:
            key = exc.key
            if prefix and key:
                key = prefix + (key[len(strip):] if strip and key.startswith(strip) else key)
            self.fail(key, exc.value if value is None else value, exc.reason)

    def float(self, path: str, v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(path, v, "must be a number")
        try:
            x = float(v)
        except OverflowError:
            self.fail(path, v, "is beyond the range of floating-point numbers (about ±1.8e308)")
        if not math.isfinite(x):
            self.fail(path, v, "must be finite")
        return x

    def vector(self, v, path: str, n: int) -> tuple[float, ...]:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            self.fail(path, v, f"must be a list of {n} numbers")
        return tuple(self.float(f"{path}[{i}]", x) for i, x in enumerate(v))

    def angles(self, v, path: str) -> tuple[float, float, float]:
        """Three angles [deg] within ±EULER_LIMIT_DEG, each reduced to (−360, 360) exactly."""
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            self.fail(path, v, "must be a list of 3 numbers")
        return tuple(self.angle(x, f"{path}[{i}]", shown=x) for i, x in enumerate(v))

    def angle(self, v, path: str, shown=None) -> float:
        """An angle [deg] within ±EULER_LIMIT_DEG, reduced to (−360, 360) exactly (``shown``:
        the value an error shows, default the number)."""
        x = self.float(path, v)
        if abs(x) > EULER_LIMIT_DEG:
            self.fail(path, x if shown is None else shown, f"must be within ±{EULER_LIMIT_DEG:g}{_EULER_UNIT}")
        return math.fmod(x, 360.0)  # exact: the same angle within one turn

    def option(self, v, path: str, options: tuple[str, ...]) -> str:
        if v not in options:
            self.fail(path, v, f"must be one of {', '.join(repr(o) for o in options)}")
        return v

    def choice(self, data: dict, key: str, path: str, options: tuple[str, ...]) -> str:
        if key not in data:
            self.fail(path, None, f"missing required key (one of {', '.join(options)})")
        return self.option(data[key], path, options)

    def limit(self, k: Key, value, path: str):
        """A ``[limits]`` key's value for params.MotionLimits (which checks in its own words, in
        radians): the key's check on the file's value, then degrees to radians."""
        self.built("", k.check, path, value)
        if k.form is not _DEGREES5:
            return value
        for i, x in enumerate(value):
            if not math.radians(x) > 0:  # a subnormal in degrees is 0 in radians
                self.fail(f"{path}[{i}]", x, "is too small to be a limit (0 in rad)")
        return tuple(math.radians(x) for x in value)


def parse_task(data: dict, source: str = "<task>") -> Task:
    """Validate a task given as the dict a TOML file parses to; see :func:`load_task`.

    The reader converts what a file's text gives (tables, keys, numbers, list lengths, angles
    reduced to one turn: each key's form, :data:`GENERATION_KEYS` and the other tables'
    declarations); the records' ``__post_init__`` check every key's bound as they are built
    (the keys' checks: positive, within limits, an option of a ``Literal``, times increasing,
    ...), and their errors are named here by the file's key (``fulcrum[1].T``)."""
    rd = _Reader(source)
    rd.table(data, "", set(TABLES), {name for name, needed in TABLES.items() if needed})
    tool = rd.keys(data["tool"], "tool", TOOL_KEYS)
    fulcrums = _parse_fulcrums(rd, data)
    segments = tuple(rd.built(f"{p}.", Segment, **rd.keys(s, p, SEGMENT_KEYS), strip="segment.")
                     for p, s in rd.array(data, "segment"))
    generation = rd.built("", Generation, **rd.keys(data["generation"], "generation", GENERATION_KEYS))
    return rd.built("", Task, Tool(tool["tool.l6"], tool["tool.lambda6"]), generation, fulcrums, segments, source,
                    limits=_parse_limits(rd, data), obstacles=_parse_obstacles(rd, data), frame=_parse_frame(rd, data),
                    tool_radius_m=tool["tool_radius_m"], robot=_parse_robot(rd, data))


def _parse_fulcrums(rd: _Reader, data: dict) -> tuple[MainFulcrum, ...]:
    """The ``[[fulcrum]]`` tables: position [m], T [s] and the orientation's inline table."""
    items = rd.array(data, "fulcrum")
    rd.built("", fulcrum_count, len(items))
    out = []
    for p, f in items:
        v = rd.keys(f, p, FULCRUM_KEYS)
        ori = _read_orientation(rd, f["orientation"], p, v["position_m"])
        out.append(rd.built(f"{p}.", MainFulcrum, v["position_m"], v["time_s"], ori, strip="fulcrum."))
    return tuple(out)


def _read_orientation(rd: _Reader, o, p: str, position) -> Orientation:
    """Fulcrum ``p``'s ``orientation = { euler = [Φ, Θ, Ψ], frame = ... }`` (Φ may be "auto":
    the azimuth of ``position`` [m] as its hint) or ``{ psi = Ψ }`` [deg], reduced to one turn."""
    path = f"{p}.orientation"
    if not isinstance(o, dict):
        rd.fail(path, o, "must be a table: { euler = [...] } or { psi = ... }")
    if "euler" in o:
        rd.table(o, path, {k.toml for k in EULER_KEYS}, {k.toml for k in EULER_KEYS if k.default is REQUIRED})
        raw = o["euler"]
        auto = isinstance(raw, list) and len(raw) == 3 and raw[0] == "auto"
        e = rd.angles([0.0, *raw[1:]] if auto else raw, f"{path}.euler")
        frame = o.get("frame", _default(EULER_KEYS, "frame"))
        if auto and frame == "cartesian":
            e = (math.degrees(math.atan2(position[1], position[0])), *e[1:])
        return rd.built(f"{p}.", DefinedOrientation, e, frame, phi_auto=auto,
                        value=raw if auto and frame != "cartesian" and frame in FRAMES else None)
    if "psi" in o:
        rd.table(o, path, {k.toml for k in PSI_KEYS}, {k.toml for k in PSI_KEYS})
        return NondefinedOrientation(rd.angle(o["psi"], f"{path}.psi"))
    rd.fail(path, o, "needs 'euler' (defined) or 'psi' (nondefined)")


def _parse_robot(rd: _Reader, data: dict) -> Robot:
    """The optional ``[robot]`` table: ``model = "irb6" | "irp6p"`` (default the IRb-6)."""
    if "robot" not in data:
        return _default(ROBOT_KEYS, "model")
    return rd.keys(data["robot"], "robot", ROBOT_KEYS)["robot"]


def _parse_frame(rd: _Reader, data: dict) -> WorkpieceFrame | None:
    """The optional ``[frame]`` table: ``position`` [m] (required) and ``rpy_deg`` [deg]."""
    if "frame" not in data:
        return None
    return rd.built("", WorkpieceFrame, **rd.keys(data["frame"], "frame", FRAME_KEYS))


def _parse_obstacles(rd: _Reader, data: dict) -> tuple[Obstacle, ...]:
    """The optional ``[[obstacle]]`` array: shape, position [m], rpy_deg [deg], size / radius /
    length [m] as the shape needs (each > 0), an optional name and what it is attached to."""
    if "obstacle" not in data:
        return ()
    items = rd.array(data, "obstacle")
    rd.built("", obstacle_count, len(items))  # before any is read
    out = []
    for p, o in items:
        if not isinstance(o, dict):
            rd.fail(p, o, "must be a table")
        shape = rd.choice(o, "shape", f"{p}.shape", OBSTACLE_SHAPES)
        out.append(rd.built(f"{p}.", Obstacle, **rd.keys(o, p, OBSTACLE_KEYS, shape=shape), strip="obstacle."))
    return tuple(out)


def _parse_limits(rd: _Reader, data: dict) -> MotionLimits:
    """The optional ``[limits]`` table (degrees, like every file); missing keys keep the defaults."""
    if "limits" not in data:
        return CONTROLLER_LIMITS
    given = data["limits"]
    values = rd.keys(given, "limits", LIMITS_KEYS)
    for k in LIMITS_KEYS:
        if k.toml in given:
            values[k.field] = rd.limit(k, values[k.field], f"limits.{k.toml}")
    return MotionLimits(**values)


def _file_names_robot(task: Task) -> bool:
    """Whether ``task`` names its arm: its source task file has ``[robot]``; a task without a
    readable TOML file (hand-built) names it unless it has the default, the IRb-6."""
    source = str(getattr(task, "source", ""))
    if source.lower().endswith(".toml"):
        try:
            return "robot" in tomllib.loads(Path(source).read_text(encoding="utf-8-sig"))
        except (OSError, ValueError, RecursionError):
            pass
    return task.robot is not IRB6


def with_robot(task: Task, robot: Robot | str | None, *, named: bool | None = None, option: str = "robot",
               where: str | None = None) -> Task:
    """``task`` on the arm ``robot`` (a :class:`~irb6_plan.params.Robot` or its name, "irb6" or
    "irp6p"; None: the task as it is). A task that does not name its arm (no ``[robot]`` in its
    file) takes ``robot``; one that names another arm is a :class:`TaskError` naming the file,
    never silently overridden. ``named``: whether the task names its arm (None: its source file
    is read, see above); ``option``: how the caller spells the choice in the message
    (``"--robot"`` for the command line, else ``robot=``); ``where``: the file to name (default
    the task's source). The rule of :func:`load_task`'s and :func:`~irb6_plan.plan`'s
    ``robot=`` and of the command line's ``--robot``."""
    if robot is None:
        return task
    if isinstance(robot, Robot):
        chosen = robot
    else:
        try:
            chosen = robot_named(robot)
        except ValueError as exc:
            raise TaskError(str(exc), key=option, value=robot) from None
    if chosen is task.robot:
        return task
    if named is None:
        named = _file_names_robot(task)
    if named:
        def spell(name: str) -> str:
            return f"--robot {name}" if option == "--robot" else f"robot={name!r}"

        file = escape(where if where is not None else str(getattr(task, "source", "<task>")), 4096)
        raise TaskError(f"{spell(chosen.name)}: {file} is a task for the {task.robot.name} ([robot] model = "
                        f"\"{task.robot.name}\"); drop {option if option == '--robot' else 'robot='} or use "
                        f"{spell(task.robot.name)}")
    return replace(task, robot=chosen)


_TOML_SKIPPED = re.compile(r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*', re.S)
"""What cannot nest in TOML: strings (a key's quoted part is one part) and comments."""


def toml_depth(text: str) -> int:
    """An upper bound on how deep ``text`` (TOML) nests: the most ``[`` and ``{`` open at once
    plus the most dots of one key or table header (the dots before the first '=' of a piece
    of text between newlines, '{' and ','), outside strings and comments. Linear in the text
    and in C (``re`` and numpy), before it is parsed. Valid TOML is overrated only by
    brackets and dots that TOML does not nest in (an array's rows), which no task file has;
    malformed text is the parser's to refuse."""
    import numpy as np  # the package's own dependency, loaded by every command anyway

    code = np.frombuffer(_TOML_SKIPPED.sub('""', text).encode("utf-8", "surrogatepass"), dtype=np.uint8)
    if not len(code):
        return 0
    step = np.isin(code, (ord("["), ord("{"))).astype(np.int32) - np.isin(code, (ord("]"), ord("}")))
    brackets = int(np.cumsum(step, dtype=np.int32).max(initial=0))
    sep = np.isin(code, (ord("\n"), ord("{"), ord(",")))  # where a key may start
    piece = np.cumsum(sep, dtype=np.int32)
    eq_seen = np.cumsum(code == ord("="), dtype=np.int32)
    at_start = np.zeros(int(piece[-1]) + 1, dtype=np.int32)
    at_start[piece[sep]] = eq_seen[sep]
    key_dot = (code == ord(".")) & (eq_seen == at_start[piece])  # no '=' yet in its piece
    return brackets + int(np.bincount(piece, weights=key_dot).max())


def load_task(path: str | Path, *, robot: Robot | str | None = None) -> Task:
    """Load and validate a task TOML file. Raises :class:`TaskError` naming file, key, value.
    ``robot`` (a :class:`~irb6_plan.params.Robot` or its name): the arm of a task without
    ``[robot]``; a file whose ``[robot]`` names another arm is a TaskError (:func:`with_robot`)."""
    p = Path(path)
    try:
        raw = read_regular(p, MAX_TASK_BYTES, "task file")  # bounded: /dev/zero, a FIFO or 10 GB are refused
        text = raw.decode("utf-8-sig")  # a byte-order mark (some editors write one) is not part of the text
    except ValueError as exc:
        if isinstance(exc, UnicodeDecodeError):
            raise TaskError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", file=str(p)) from None
        raise TaskError(str(exc), file=str(p)) from None
    except FileNotFoundError:
        raise TaskError("no such file", file=str(p)) from None
    except IsADirectoryError:
        raise TaskError("is a directory, not a task file", file=str(p)) from None
    except UnicodeDecodeError as exc:
        raise TaskError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", file=str(p)) from None
    except OSError as exc:
        raise TaskError(f"cannot read: {exc.strerror}", file=str(p)) from None
    depth = toml_depth(text)
    if depth > MAX_TOML_DEPTH:
        raise TaskError(f"TOML nested {depth} levels deep (open [ and {{ and a key's or header's dots); a task "
                        f"file nests at most {MAX_TOML_DEPTH} (MAX_TOML_DEPTH)", file=str(p))
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise TaskError("malformed TOML: values nested too deeply", file=str(p)) from None
    except (ValueError, MemoryError) as exc:  # TOMLDecodeError, or an integer of > 4300 digits
        raise TaskError(f"malformed TOML: {escape(exc, 200)}", file=str(p)) from None
    return with_robot(parse_task(data, str(p)), robot, named=isinstance(data, dict) and "robot" in data)


# --------------------------------------------------------------------------- writing it back


def _items(record, keys, *, text: bool):
    """(key, value) of every key of ``record`` written back (in the TOML ``text`` or the dict)."""
    for k in keys:
        v = k.value(record)
        if k.written(v, text=text):
            yield k, v


def _table_data(record, keys) -> dict:
    return {k.toml: k.form.data(v) for k, v in _items(record, keys, text=False)}


def _table_text(header: str, record, keys) -> list[str]:
    return [header, *(f"{k.toml} = {k.form.text(v)}{k.comment}" for k, v in _items(record, keys, text=True))]


def _orientation_data(o: Orientation) -> dict:
    """An MFP's orientation as the file's inline table parses to (Φ "auto" as the string)."""
    if not isinstance(o, DefinedOrientation):
        return _table_data(o, PSI_KEYS)
    d = _table_data(o, EULER_KEYS)
    if o.phi_auto:
        d["euler"][0] = "auto"
    return d


def _auto_or_number(x) -> str:
    return _toml_string(x) if x == "auto" else _fmt(x)


def _orientation_text(o: Orientation) -> str:
    """An MFP's orientation as the file's inline table, with the unit's comment."""
    keys = EULER_KEYS if isinstance(o, DefinedOrientation) else PSI_KEYS
    items = [f"{k.toml} = {k.form.text(v)}" for k, v in _items(o, keys, text=True)]
    if isinstance(o, DefinedOrientation) and o.phi_auto:  # Φ written as "auto", the hint dropped
        items[0] = f"{keys[0].toml} = {_list_text(['auto', *o.euler_deg[1:]], _auto_or_number)}"
    return f"{{ {', '.join(items)} }}{keys[0].comment}"


def task_data(task: Task) -> dict:
    """The task as the dict its TOML file parses to (degrees, as in files), values unchanged."""
    data = {"tool": _table_data(task, TOOL_KEYS), "generation": _table_data(task.generation, GENERATION_KEYS),
            "fulcrum": [_table_data(f, FULCRUM_KEYS) for f in task.fulcrums],
            "segment": [_table_data(s, SEGMENT_KEYS) for s in task.segments]}
    if task.frame is not None:
        data["frame"] = _table_data(task.frame, FRAME_KEYS)
    if task.obstacles:
        data["obstacle"] = [_table_data(ob, OBSTACLE_KEYS) for ob in task.obstacles]
    if task.robot is not _default(ROBOT_KEYS, "model"):
        data["robot"] = _table_data(task, ROBOT_KEYS)
    if task.limits != CONTROLLER_LIMITS:
        data["limits"] = _table_data(task.limits, LIMITS_KEYS)
    return data


def task_to_toml(task: Task) -> str:
    """The task as TOML text in the documented format (what ``irb6-plan dialog`` writes): each
    table's keys in their declared order, those at their default left out (:attr:`Key.keep`)."""
    sections = []
    if task.robot is not _default(ROBOT_KEYS, "model"):
        sections.append(_table_text("[robot]", task, ROBOT_KEYS))
    sections += [_table_text("[tool]", task, TOOL_KEYS), _table_text("[generation]", task.generation, GENERATION_KEYS)]
    if task.frame is not None:
        sections.append(_table_text("[frame]", task.frame, FRAME_KEYS))
    sections += [_table_text("[[obstacle]]", ob, OBSTACLE_KEYS) for ob in task.obstacles]
    for i, f in enumerate(task.fulcrums):
        sections.append(_table_text("[[fulcrum]]", f, FULCRUM_KEYS))
        if i < len(task.segments):
            sections.append(_table_text("[[segment]]", task.segments[i], SEGMENT_KEYS))
    if task.limits != CONTROLLER_LIMITS:
        sections.append(_table_text("[limits]", task.limits, LIMITS_KEYS))
    return "\n\n".join("\n".join(s) for s in sections) + "\n"


# --------------------------------------------------------------------------- one validation


def _same(a, b) -> bool:
    """``a`` and ``b`` equal to the type of every value (1 and 1.0 differ: a file's reader gives floats)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        return len(a) == len(b) and all(map(_same, a, b))
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    return a == b


def _as_read(rd: _Reader, record, keys, path: str) -> dict:
    """The fields of ``record`` that a file's reader would give otherwise (its keys' forms:
    numbers as floats), field -> the reader's value; dotted fields (the task's tool's) too."""
    out = {}
    for k in keys:
        v = k.value(record)
        if k.form.convert is not None and v is not None:
            read = k.form.convert(rd, v, f"{path}.{k.toml}")
            if not _same(read, v):
                out[k.field] = read
    return out


def _rebuilt(rd: _Reader, record, prefix: str, changes: dict, strip: str = ""):
    """``record`` with ``changes`` (built again, so its checks run on them), or itself."""
    return rd.built(prefix, dataclasses.replace, record, **changes, strip=strip) if changes else record


def _fulcrum_as_read(rd: _Reader, f: MainFulcrum, p: str) -> MainFulcrum:
    changes = _as_read(rd, f, FULCRUM_KEYS, p)
    ori = _read_orientation(rd, _orientation_data(f.orientation), p, changes.get("position_m", f.position_m))
    if not _same(ori, f.orientation):
        changes["orientation"] = ori
    return _rebuilt(rd, f, f"{p}.", changes, strip="fulcrum.")


def validate_task(task: Task) -> Task:
    """``task`` as the loader would give it. Its keys were checked when its records were built
    (each record's ``__post_init__`` runs its keys' declared checks, as for a file's task), so
    they are not checked again: a hand-built :class:`Task` with decreasing times, NaN tolerances
    or an unknown shape never gets here (:class:`TaskError` naming the key and the value). What
    a file's reader does besides is done here: numbers become floats, Euler angles are reduced
    to one turn, Φ "auto" takes its hint from the position (each key's form, as the reader
    converts it); only a record that changes is built again (its checks run on the new
    values). The limits stay as given, but must be what a file can say (in degrees, finite)."""
    source = str(getattr(task, "source", "<task>"))
    if not isinstance(task, Task):
        missing = next((n for n in ("generation", "fulcrums", "tool") if not hasattr(task, n)), None)
        why = f"{type(task).__name__!r} object has no attribute {missing!r}" if missing else "not a Task"
        raise TaskError(f"not a valid Task object ({escape(why, 120)})", file=source)
    rd = _Reader(source)
    if task.limits != CONTROLLER_LIMITS:
        for k in LIMITS_KEYS:
            path = f"limits.{k.toml}"
            rd.limit(k, k.form.convert(rd, k.form.data(k.value(task.limits)), path), path)
    changes = _as_read(rd, task, TOOL_KEYS, "tool")
    tool = {f.split(".", 1)[1]: changes.pop(f) for f in list(changes) if f.startswith("tool.")}
    if tool:
        changes["tool"] = dataclasses.replace(task.tool, **tool)
    parts = {"generation": _rebuilt(rd, task.generation, "", _as_read(rd, task.generation, GENERATION_KEYS,
                                                                          "generation")),
             "fulcrums": tuple(_fulcrum_as_read(rd, f, f"fulcrum[{i}]") for i, f in enumerate(task.fulcrums)),
             "segments": tuple(_rebuilt(rd, s, f"segment[{i}].", _as_read(rd, s, SEGMENT_KEYS, f"segment[{i}]"),
                                        strip="segment.") for i, s in enumerate(task.segments)),
             "obstacles": tuple(_rebuilt(rd, ob, f"obstacle[{i}].", _as_read(rd, ob, OBSTACLE_KEYS, f"obstacle[{i}]"),
                                         strip="obstacle.") for i, ob in enumerate(task.obstacles)),
             "frame": None if task.frame is None else _rebuilt(rd, task.frame, "", _as_read(rd, task.frame,
                                                                                             FRAME_KEYS, "frame"))}
    changes.update({name: v for name, v in parts.items() if not _same(v, getattr(task, name))})
    return _rebuilt(rd, task, "", changes)
