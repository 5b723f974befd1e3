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
``max_fulcrums`` at most :data:`MAX_FULCRUMS_LIMIT`, integers within the float range; a task
file is read up to :data:`MAX_TASK_BYTES`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar, Literal, get_args

from .errors import TaskError, escape
from .kinematics import Tool
from .params import CONTROLLER_LIMITS, IRB6, ROBOTS, MotionLimits, Robot, robot_named

__all__ = [
    "FRAMES",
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
MAX_TASK_BYTES = 4 * 2**20
"""A task file is read up to this size [bytes] (4 MiB; a task is at most a few hundred kB)."""
LENGTH_LIMIT_M = 100.0
"""Positions, tool offsets and tolerances [m] beyond this are refused (the arm reaches ~1.5 m)."""
EULER_LIMIT_DEG = 1.0e6
"""Euler angles [deg] beyond this are refused: up to it floats resolve 1.2e-10 deg, and the
angle is reduced to one turn exactly (``math.fmod``); beyond it the reduction would be noise."""


@dataclass(frozen=True)
class DefinedOrientation:
    """A defined MFP orientation (``orientation = { euler = [...] }``): Euler angles Φ, Θ, Ψ
    [deg] in a ``frame`` of Figure 1. ``phi_auto``: the file gave Φ as "auto" (Cartesian frame
    only): Φ comes from the constraint equation and ``euler_deg[0]`` is only a hint, the azimuth
    of the point."""

    euler_deg: tuple[float, float, float]
    frame: FrameName = "cartesian"
    phi_auto: bool = False
    defined: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _vector("orientation.euler", self.euler_deg, EULER_LIMIT_DEG, _EULER_UNIT)
        _one_of("orientation.frame", self.frame, FRAMES)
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
        _finite("orientation.psi", self.psi_deg, EULER_LIMIT_DEG, _EULER_UNIT)


Orientation = DefinedOrientation | NondefinedOrientation
"""An MFP's orientation: one of the two records (``isinstance`` tells which; so does ``.defined``)."""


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


_EULER_UNIT = " deg (beyond it floats cannot resolve the angle to the precision the tube needs)"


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


@dataclass(frozen=True)
class MainFulcrum:
    """A main fulcrum (MFP): tool-point position [m], reference time T [s], orientation."""

    position_m: tuple[float, float, float]
    time_s: float
    orientation: DefinedOrientation | NondefinedOrientation

    def __post_init__(self) -> None:
        _vector("fulcrum.position", self.position_m, LENGTH_LIMIT_M, " m")
        _at_least_zero("fulcrum.T", self.time_s)
        if not isinstance(self.orientation, (DefinedOrientation, NondefinedOrientation)):
            raise TaskError("must be a DefinedOrientation or a NondefinedOrientation", key="fulcrum.orientation",
                            value=self.orientation)


@dataclass(frozen=True)
class Segment:
    """The trajectory segment between two neighbouring MFPs: its shape and ΔT [s]."""

    shape: SegmentShape
    dt_s: float

    def __post_init__(self) -> None:
        _one_of("segment.shape", self.shape, SHAPES)
        _positive("segment.dT", self.dt_s)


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
    singular: SingularPolicy = "nearest"
    max_fulcrums: int = DEFAULT_MAX_FULCRUMS
    constraint_tol_m: float | None = None
    window: WindowPolicy = "jump"
    max_correction_m: float | None = None
    choices: tuple[int, ...] = ()
    clearance_m: float = 0.0
    """Smallest admitted distance [m] of any link or the tool to an obstacle, and of the tool to
    the arm (``generation.clearance``; only checked where the task has obstacles)."""

    def __post_init__(self) -> None:
        # The records check what names an option or must be positive, so that a task changed with
        # dataclasses.replace fails as its file would; plan() checks the rest (validate_task).
        _one_of("generation.kind", self.kind, GENERATION_KINDS)
        _one_of("generation.singular", self.singular, SINGULAR_POLICIES)
        _one_of("generation.window", self.window, WINDOW_POLICIES)
        _positive("generation.DP", self.dp_m, limit=LENGTH_LIMIT_M)
        _positive("generation.DF", self.df_deg, upper=360.0)
        if self.kind != "free" and self.dfw_deg is None:
            raise TaskError(f"missing: {self.kind} generation needs DFW [deg]", key="generation.DFW")
        if self.dfw_deg is not None:
            _positive("generation.DFW", self.dfw_deg, upper=360.0)
        m = self.max_fulcrums
        if isinstance(m, bool) or not isinstance(m, int) or not 2 <= m <= MAX_FULCRUMS_LIMIT:
            raise TaskError(f"must be an integer from 2 to {MAX_FULCRUMS_LIMIT:.0e}", key="generation.max_fulcrums",
                            value=m)
        if self.constraint_tol_m is not None:
            _positive("generation.constraint_tol", self.constraint_tol_m, limit=LENGTH_LIMIT_M)
        if self.max_correction_m is not None:
            _at_least_zero("generation.max_correction", self.max_correction_m)
        c = self.choices
        if not isinstance(c, tuple) or any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < 100
                                           for x in c):
            raise TaskError("must be a list of alternative numbers (integers 0..99), one per singular-state "
                            "question in the order they are asked", key="generation.choices",
                            value=list(c) if isinstance(c, tuple) else c)
        _at_least_zero("generation.clearance", self.clearance_m)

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
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _vector("frame.position", self.position_m)
        _vector("frame.rpy_deg", self.rpy_deg)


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
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size_m: tuple[float, float, float] | None = None
    radius_m: float | None = None
    length_m: float | None = None
    name: str = ""
    attached: ObstacleAttachment = "base"

    def __post_init__(self) -> None:
        _one_of("obstacle.shape", self.shape, OBSTACLE_SHAPES)
        _vector("obstacle.position", self.position_m)
        _vector("obstacle.rpy_deg", self.rpy_deg)
        if self.shape == "box":
            if self.size_m is None:
                raise TaskError("missing required key", key="obstacle.size")
            _vector("obstacle.size", self.size_m, positive=True)
        else:
            if self.radius_m is None:
                raise TaskError("missing required key", key="obstacle.radius")
            _positive("obstacle.radius", self.radius_m)
            if self.shape == "cylinder":
                if self.length_m is None:
                    raise TaskError("missing required key", key="obstacle.length")
                _positive("obstacle.length", self.length_m)
        if not isinstance(self.name, str) or (self.name and not self.name.strip()):
            raise TaskError("must be a non-empty string", key="obstacle.name", value=self.name)
        _one_of("obstacle.attached", self.attached, OBSTACLE_ATTACHMENTS)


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
    tool_radius_m: float = TOOL_RADIUS_M
    """Radius [m] of the tool's collision cylinder, flange to tool point (``tool.radius``)."""
    robot: Robot = IRB6
    """The arm (``[robot] model``): :data:`irb6_plan.IRB6` (default) or :data:`irb6_plan.IRP6P`."""

    def __post_init__(self) -> None:
        _typed("tool", self.tool, Tool)
        _at_least_zero("tool.lambda6", self.tool.lambda6, LENGTH_LIMIT_M)
        _finite("tool.l6", self.tool.l6, LENGTH_LIMIT_M)
        _positive("tool.radius", self.tool_radius_m, limit=LENGTH_LIMIT_M)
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


# --------------------------------------------------------------------------- helpers


class _Reader:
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

    def _float(self, path: str, v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(path, v, "must be a number")
        try:
            x = float(v)
        except OverflowError:
            self.fail(path, v, "is beyond the range of floating-point numbers (about ±1.8e308)")
        if not math.isfinite(x):
            self.fail(path, v, "must be finite")
        return x

    def number(self, data: dict, key: str, path: str, *, positive=False, nonneg=False,
               upper: float | None = None, default=None, limit: float | None = None) -> float:
        if key not in data:
            if default is not None:
                return default
            self.fail(path, None, "missing required key")
        v = self._float(path, data[key])
        if limit is not None and abs(v) > limit:
            self.fail(path, v, f"must be within ±{limit:g}")
        if positive and not v > 0:
            self.fail(path, v, "must be > 0")
        if nonneg and v < 0:
            self.fail(path, v, "must be >= 0")
        if upper is not None and v > upper:
            self.fail(path, v, f"must be <= {upper:g}")
        return v

    def vector(self, data: dict, key: str, path: str, n: int, limit: float | None = None,
               what: str = "") -> tuple[float, ...]:
        if key not in data:
            self.fail(path, None, "missing required key")
        v = data[key]
        if not isinstance(v, list) or len(v) != n:
            self.fail(path, v, f"must be a list of {n} numbers")
        out = []
        for i, x in enumerate(v):
            f = self._float(f"{path}[{i}]", x)
            if limit is not None and abs(f) > limit:
                self.fail(f"{path}[{i}]", x, f"must be within ±{limit:g}{what}")
            out.append(f)
        return tuple(out)

    def angle(self, data: dict, key: str, path: str) -> float:
        """An angle [deg] within ±EULER_LIMIT_DEG, reduced to (−360, 360) exactly."""
        v = self.number(data, key, path)
        if abs(v) > EULER_LIMIT_DEG:
            self.fail(path, v, f"must be within ±{EULER_LIMIT_DEG:g} deg (beyond it floats cannot "
                      "resolve the angle to the precision the tube needs)")
        return math.fmod(v, 360.0)

    def choice(self, data: dict, key: str, path: str, options: tuple[str, ...], default=None) -> str:
        if key not in data:
            if default is not None:
                return default
            self.fail(path, None, f"missing required key (one of {', '.join(options)})")
        v = data[key]
        if v not in options:
            self.fail(path, v, f"must be one of {', '.join(repr(o) for o in options)}")
        return v


def parse_task(data: dict, source: str = "<task>") -> Task:
    """Validate a task given as the dict a TOML file parses to; see :func:`load_task`.

    The reader checks what a file's text can get wrong (tables, keys, numbers, list lengths,
    angles before their reduction to one turn); the records' ``__post_init__`` check every
    bound (positive, within limits, an option of a ``Literal``, times increasing, ...), and
    their errors are named here by the file's key (``fulcrum[1].T``)."""
    rd = _Reader(source)
    rd.table(data, "", {"tool", "generation", "fulcrum", "segment", "limits", "obstacle", "frame", "robot"},
             {"tool", "generation", "fulcrum", "segment"})
    tool_t = rd.table(data["tool"], "tool", {"l6", "lambda6", "radius"}, {"l6", "lambda6"})
    tool = Tool(rd.number(tool_t, "l6", "tool.l6"), rd.number(tool_t, "lambda6", "tool.lambda6"))
    tool_radius = rd.number(tool_t, "radius", "tool.radius", default=TOOL_RADIUS_M)

    fl = data["fulcrum"]
    if not isinstance(fl, list):
        rd.fail("fulcrum", fl, "must be an array of tables [[fulcrum]]")
    rd.built("", fulcrum_count, len(fl))
    fulcrums = []
    for i, f in enumerate(fl):
        p = f"fulcrum[{i}]"
        rd.table(f, p, {"position", "T", "orientation"}, {"position", "T", "orientation"})
        pos = rd.vector(f, "position", f"{p}.position", 3)
        t = rd.number(f, "T", f"{p}.T")
        o = f["orientation"]
        if not isinstance(o, dict):
            rd.fail(f"{p}.orientation", o, "must be a table: { euler = [...] } or { psi = ... }")
        if "euler" in o:
            rd.table(o, f"{p}.orientation", {"euler", "frame"}, {"euler"})
            raw = o["euler"]
            auto = isinstance(raw, list) and len(raw) == 3 and raw[0] == "auto"
            e = rd.vector({"euler": [0.0, *raw[1:]] if auto else raw}, "euler", f"{p}.orientation.euler", 3,
                          EULER_LIMIT_DEG, _EULER_UNIT)
            e = tuple(math.fmod(x, 360.0) for x in e)  # exact: the same angle within one turn
            frame = o.get("frame", "cartesian")
            if auto and frame == "cartesian":
                e = (math.degrees(math.atan2(pos[1], pos[0])), *e[1:])
            ori = rd.built(f"{p}.", DefinedOrientation, e, frame, phi_auto=auto,
                           value=raw if auto and frame != "cartesian" and frame in FRAMES else None)
        elif "psi" in o:
            rd.table(o, f"{p}.orientation", {"psi"}, {"psi"})
            ori = NondefinedOrientation(rd.angle(o, "psi", f"{p}.orientation.psi"))
        else:
            rd.fail(f"{p}.orientation", o, "needs 'euler' (defined) or 'psi' (nondefined)")
        fulcrums.append(rd.built(f"{p}.", MainFulcrum, pos, t, ori, strip="fulcrum."))

    sg = data["segment"]
    if not isinstance(sg, list):
        rd.fail("segment", sg, "must be an array of tables [[segment]]")
    segments = []
    for i, s in enumerate(sg):
        p = f"segment[{i}]"
        rd.table(s, p, {"shape", "dT"}, {"shape", "dT"})
        segments.append(rd.built(f"{p}.", Segment, s["shape"], rd.number(s, "dT", f"{p}.dT"), strip="segment."))

    g = rd.table(data["generation"], "generation",
                 {"kind", "DP", "DF", "DFW", "singular", "max_fulcrums", "constraint_tol", "window",
                  "max_correction", "choices", "clearance"},
                 {"kind", "DP", "DF"})
    choices = g.get("choices", [])
    generation = rd.built(
        "", Generation, g["kind"], rd.number(g, "DP", "generation.DP"), rd.number(g, "DF", "generation.DF"),
        rd.number(g, "DFW", "generation.DFW") if "DFW" in g else None,
        singular=g.get("singular", "nearest"), max_fulcrums=g.get("max_fulcrums", DEFAULT_MAX_FULCRUMS),
        constraint_tol_m=rd.number(g, "constraint_tol", "generation.constraint_tol") if "constraint_tol" in g else None,
        window=g.get("window", "jump"),
        max_correction_m=rd.number(g, "max_correction", "generation.max_correction") if "max_correction" in g
        else None,
        choices=tuple(choices) if isinstance(choices, list) else choices,
        clearance_m=rd.number(g, "clearance", "generation.clearance", default=0.0))
    return rd.built("", Task, tool, generation, tuple(fulcrums), tuple(segments), source,
                    limits=_parse_limits(rd, data), obstacles=_parse_obstacles(rd, data), frame=_parse_frame(rd, data),
                    tool_radius_m=tool_radius, robot=_parse_robot(rd, data))


def _parse_robot(rd: _Reader, data: dict) -> Robot:
    """The optional ``[robot]`` table: ``model = "irb6" | "irp6p"`` (default the IRb-6)."""
    if "robot" not in data:
        return IRB6
    rt = rd.table(data["robot"], "robot", {"model"}, {"model"})
    return ROBOTS[rd.choice(rt, "model", "robot.model", tuple(ROBOTS))]


def _parse_frame(rd: _Reader, data: dict) -> WorkpieceFrame | None:
    """The optional ``[frame]`` table: ``position`` [m] (required) and ``rpy_deg`` [deg]."""
    if "frame" not in data:
        return None
    ft = rd.table(data["frame"], "frame", {"position", "rpy_deg"}, {"position"})
    rpy = rd.vector(ft, "rpy_deg", "frame.rpy_deg", 3) if "rpy_deg" in ft else (0.0, 0.0, 0.0)
    return rd.built("", WorkpieceFrame, rd.vector(ft, "position", "frame.position", 3), rpy)


_OBSTACLE_KEYS = {"box": {"size"}, "sphere": {"radius"}, "cylinder": {"radius", "length"}}


def _parse_obstacles(rd: _Reader, data: dict) -> tuple[Obstacle, ...]:
    """The optional ``[[obstacle]]`` array: shape, position [m], rpy_deg [deg], size / radius /
    length [m] as the shape needs (each > 0), an optional name and what it is attached to."""
    if "obstacle" not in data:
        return ()
    obs = data["obstacle"]
    if not isinstance(obs, list):
        rd.fail("obstacle", obs, "must be an array of tables [[obstacle]]")
    out = []
    for i, o in enumerate(obs):
        p = f"obstacle[{i}]"
        if not isinstance(o, dict):
            rd.fail(p, o, "must be a table")
        shape = rd.choice(o, "shape", f"{p}.shape", OBSTACLE_SHAPES)
        need = _OBSTACLE_KEYS[shape]
        rd.table(o, p, {"shape", "position", "rpy_deg", "name", "attached", *need}, {"shape", "position", *need})
        pos = rd.vector(o, "position", f"{p}.position", 3)
        rpy = rd.vector(o, "rpy_deg", f"{p}.rpy_deg", 3) if "rpy_deg" in o else (0.0, 0.0, 0.0)
        size = tuple(rd.vector(o, "size", f"{p}.size", 3)) if "size" in need else None
        radius = rd.number(o, "radius", f"{p}.radius") if "radius" in need else None
        length = rd.number(o, "length", f"{p}.length") if "length" in need else None
        name = o.get("name", "")  # unnamed: the task names it obstacle[i]
        if "name" in o and name == "":
            rd.fail(f"{p}.name", name, "must be a non-empty string")
        out.append(rd.built(f"{p}.", Obstacle, shape, pos, rpy, size, radius, length, name, o.get("attached", "base"),
                            strip="obstacle."))
    return tuple(out)


LIMIT_KEYS = ("motor_velocity_deg_s", "motor_acceleration_deg_s2", "link_velocity_deg_s", "link_acceleration_deg_s2")
"""The ``[limits]`` table's five-number keys [deg/s, deg/s²]; ``period_s`` [s] is the sixth key."""


def _parse_limits(rd: _Reader, data: dict) -> MotionLimits:
    """The optional ``[limits]`` table (degrees, like every file); missing keys keep the defaults."""
    if "limits" not in data:
        return CONTROLLER_LIMITS
    lt = rd.table(data["limits"], "limits", {*LIMIT_KEYS, "period_s"}, set())
    d = CONTROLLER_LIMITS
    values = {}
    for key, default in zip(LIMIT_KEYS, (d.motor_velocity_rad_s, d.motor_acceleration_rad_s2,
                                         d.link_velocity_rad_s, d.link_acceleration_rad_s2), strict=True):
        if key not in lt:
            values[key] = default
            continue
        vec = rd.vector(lt, key, f"limits.{key}", 5)
        for i, x in enumerate(vec):
            if not x > 0:
                rd.fail(f"limits.{key}[{i}]", x, "must be > 0")
            if not math.radians(x) > 0:  # a subnormal in degrees is 0 in radians
                rd.fail(f"limits.{key}[{i}]", x, "is too small to be a limit (0 in rad)")
        values[key] = tuple(math.radians(x) for x in vec)
    period = rd.number(lt, "period_s", "limits.period_s", positive=True, default=d.period_s)
    return MotionLimits(*values.values(), period_s=period)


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


def load_task(path: str | Path, *, robot: Robot | str | None = None) -> Task:
    """Load and validate a task TOML file. Raises :class:`TaskError` naming file, key, value.
    ``robot`` (a :class:`~irb6_plan.params.Robot` or its name): the arm of a task without
    ``[robot]``; a file whose ``[robot]`` names another arm is a TaskError (:func:`with_robot`)."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_TASK_BYTES + 1)  # bounded: /dev/zero or a 10 GB file is refused
        if len(raw) > MAX_TASK_BYTES:
            raise TaskError(f"larger than {MAX_TASK_BYTES // 2**20} MiB, the most a task file is read "
                            "(a task is at most a few hundred kB): not a task file?", file=str(p))
        text = raw.decode("utf-8-sig")  # a byte-order mark (some editors write one) is not part of the text
    except FileNotFoundError:
        raise TaskError("no such file", file=str(p)) from None
    except IsADirectoryError:
        raise TaskError("is a directory, not a task file", file=str(p)) from None
    except UnicodeDecodeError as exc:
        raise TaskError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", file=str(p)) from None
    except OSError as exc:
        raise TaskError(f"cannot read: {exc.strerror}", file=str(p)) from None
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise TaskError("malformed TOML: values nested too deeply", file=str(p)) from None
    except (ValueError, MemoryError) as exc:  # TOMLDecodeError, or an integer of > 4300 digits
        raise TaskError(f"malformed TOML: {escape(exc, 200)}", file=str(p)) from None
    return with_robot(parse_task(data, str(p)), robot, named=isinstance(data, dict) and "robot" in data)


def _plain(x):
    """numpy scalars as Python numbers, so that a hand-built task is checked like a file."""
    return x.item() if hasattr(x, "item") and hasattr(x, "dtype") and getattr(x, "ndim", 1) == 0 else x


def task_data(task: Task) -> dict:
    """The task as the dict its TOML file parses to (degrees, as in files), values unchanged."""
    g = task.generation
    gen = {"kind": g.kind, "DP": _plain(g.dp_m),
           "DF": _plain(g.df_deg),
           "singular": g.singular, "max_fulcrums": _plain(g.max_fulcrums), "window": g.window,
           "choices": [_plain(c) for c in g.choices]}
    if g.dfw_deg is not None:
        gen["DFW"] = _plain(g.dfw_deg)
    if g.constraint_tol_m is not None:
        gen["constraint_tol"] = _plain(g.constraint_tol_m)
    if g.max_correction_m is not None:
        gen["max_correction"] = _plain(g.max_correction_m)
    if g.clearance_m != 0.0:
        gen["clearance"] = _plain(g.clearance_m)
    fulcrums = []
    for f in task.fulcrums:
        o = f.orientation
        if isinstance(o, DefinedOrientation):
            ori = {"euler": [_plain(x) for x in o.euler_deg], "frame": o.frame}
            if o.phi_auto:
                ori["euler"][0] = "auto"
        else:
            ori = {"psi": _plain(o.psi_deg)}
        fulcrums.append({"position": [_plain(x) for x in f.position_m], "T": _plain(f.time_s), "orientation": ori})
    data = {"tool": {"l6": _plain(task.tool.l6), "lambda6": _plain(task.tool.lambda6)}, "generation": gen,
            "fulcrum": fulcrums, "segment": [{"shape": s.shape, "dT": _plain(s.dt_s)} for s in task.segments]}
    if task.tool_radius_m != TOOL_RADIUS_M:
        data["tool"]["radius"] = _plain(task.tool_radius_m)
    if task.frame is not None:
        data["frame"] = {"position": [_plain(x) for x in task.frame.position_m],
                         "rpy_deg": [_plain(x) for x in task.frame.rpy_deg]}
    if task.obstacles:
        data["obstacle"] = []
        for ob in task.obstacles:
            d = {"shape": ob.shape, "name": ob.name, "position": [_plain(x) for x in ob.position_m],
                 "rpy_deg": [_plain(x) for x in ob.rpy_deg], "attached": ob.attached}
            if ob.size_m is not None:
                d["size"] = [_plain(x) for x in ob.size_m]
            if ob.radius_m is not None:
                d["radius"] = _plain(ob.radius_m)
            if ob.length_m is not None:
                d["length"] = _plain(ob.length_m)
            data["obstacle"].append(d)
    if task.robot is not IRB6:
        data["robot"] = {"model": task.robot.name}
    lm = task.limits
    if lm != CONTROLLER_LIMITS:
        data["limits"] = {key: [math.degrees(x) for x in v] for key, v in zip(
            LIMIT_KEYS, (lm.motor_velocity_rad_s, lm.motor_acceleration_rad_s2, lm.link_velocity_rad_s,
                         lm.link_acceleration_rad_s2), strict=True)}
        data["limits"]["period_s"] = lm.period_s
    return data


def validate_task(task: Task) -> Task:
    """``task`` checked by the same rules as a task file (:func:`parse_task` of
    :func:`task_data`): a hand-built :class:`Task` with decreasing times, NaN tolerances or an
    unknown shape raises :class:`TaskError` naming the key and the value. Returns the task as
    the loader would give it (Euler angles reduced to one turn; the limits as given)."""
    source = str(getattr(task, "source", "<task>"))
    try:
        data = task_data(task)
    except (AttributeError, TypeError, ValueError, OverflowError) as exc:
        raise TaskError(f"not a valid Task object ({escape(exc, 120)})", file=source) from None
    checked = parse_task(data, source)
    return replace(checked, limits=task.limits) if "limits" in data else checked


def _fmt(x: float) -> str:
    return repr(float(x))


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    import json

    return json.dumps(text, ensure_ascii=False)


def task_to_toml(task: Task) -> str:
    """The task as TOML text in the documented format (what ``irb6-plan dialog`` writes)."""
    g = task.generation
    lines = [*([f'[robot]\nmodel = "{task.robot.name}"\n'] if task.robot is not IRB6 else []),
        "[tool]",
        f"l6 = {_fmt(task.tool.l6)}          # m",
        f"lambda6 = {_fmt(task.tool.lambda6)}     # m",
        *([f"radius = {_fmt(task.tool_radius_m)}     # m, the tool's collision cylinder"]
          if task.tool_radius_m != TOOL_RADIUS_M else []),
        "",
        "[generation]",
        f'kind = "{g.kind}"',
        f"DP = {_fmt(g.dp_m)}       # m",
        f"DF = {_fmt(g.df_deg)}       # deg",
    ]
    if g.dfw_deg is not None:
        lines.append(f"DFW = {_fmt(g.dfw_deg)}      # deg")
    lines.append(f'singular = "{g.singular}"')
    if g.max_fulcrums != DEFAULT_MAX_FULCRUMS:
        lines.append(f"max_fulcrums = {g.max_fulcrums}")
    if g.constraint_tol_m is not None:
        lines.append(f"constraint_tol = {_fmt(g.constraint_tol_m)}   # m")
    if g.window != "jump":
        lines.append(f'window = "{g.window}"')
    if g.max_correction_m is not None:
        lines.append(f"max_correction = {_fmt(g.max_correction_m)}   # m")
    if g.choices:
        lines.append(f"choices = [{', '.join(str(c) for c in g.choices)}]   # answers to the singular-state questions")
    if g.clearance_m != 0.0:
        lines.append(f"clearance = {_fmt(g.clearance_m)}   # m")
    if task.frame is not None:
        lines += ["", "[frame]", f"position = [{', '.join(_fmt(v) for v in task.frame.position_m)}]   # m",
                  f"rpy_deg = [{', '.join(_fmt(v) for v in task.frame.rpy_deg)}]   # deg"]
    for ob in task.obstacles:
        lines += ["", "[[obstacle]]", f'shape = "{ob.shape}"', f"name = {_toml_string(ob.name)}",
                  f"position = [{', '.join(_fmt(v) for v in ob.position_m)}]   # m",
                  f"rpy_deg = [{', '.join(_fmt(v) for v in ob.rpy_deg)}]   # deg"]
        if ob.size_m is not None:
            lines.append(f"size = [{', '.join(_fmt(v) for v in ob.size_m)}]   # m")
        if ob.radius_m is not None:
            lines.append(f"radius = {_fmt(ob.radius_m)}   # m")
        if ob.length_m is not None:
            lines.append(f"length = {_fmt(ob.length_m)}   # m")
        if ob.attached != "base":
            lines.append(f'attached = "{ob.attached}"')
    for i, f in enumerate(task.fulcrums):
        lines += ["", "[[fulcrum]]", f"position = [{', '.join(_fmt(v) for v in f.position_m)}]   # m",
                  f"T = {_fmt(f.time_s)}   # s"]
        o = f.orientation
        if isinstance(o, DefinedOrientation):
            frame = "" if o.frame == "cartesian" else f', frame = "{o.frame}"'
            vals = ['"auto"' if o.phi_auto else _fmt(o.euler_deg[0])] + [_fmt(v) for v in o.euler_deg[1:]]
            lines.append(f"orientation = {{ euler = [{', '.join(vals)}]{frame} }}   # deg")
        else:
            lines.append(f"orientation = {{ psi = {_fmt(o.psi_deg)} }}   # deg, nondefined")
        if i < len(task.segments):
            s = task.segments[i]
            lines += ["", "[[segment]]", f'shape = "{s.shape}"', f"dT = {_fmt(s.dt_s)}   # s"]
    if task.limits != CONTROLLER_LIMITS:
        lm = task.limits
        lines += ["", "[limits]"]
        for key, v in zip(LIMIT_KEYS, (lm.motor_velocity_rad_s, lm.motor_acceleration_rad_s2,
                                       lm.link_velocity_rad_s, lm.link_acceleration_rad_s2), strict=True):
            lines.append(f"{key} = [{', '.join(_fmt(math.degrees(x)) for x in v)}]")
        lines.append(f"period_s = {_fmt(lm.period_s)}")
    return "\n".join(lines) + "\n"
