"""The task file: reading a task's TOML into its records, and writing the records back.

The records and their keys' declarations are :mod:`irb6_plan.task`'s (each key's name, field,
kind, check, default, when it is written back); this module says how each kind of key is read
from a file and written to one (its :class:`Form`), reads a file (:func:`load_task`,
:func:`parse_task`: the tables, unknown and missing keys, a value's type, list lengths and the
range of floats, every problem a :class:`~irb6_plan.errors.TaskError` naming the file, the key
and the value) and writes a task back (:func:`task_data`, :func:`task_to_toml`). The bounds
are the records' (their ``__post_init__`` run the keys' checks as they are built, by the
reader or by hand): a task is checked once, when it is built. A task file is read up to
:data:`MAX_TASK_BYTES`, and its TOML nests at most :data:`MAX_TOML_DEPTH` deep (checked before
it is parsed).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import TaskError, escape
from .guards import read_regular
from .kinematics.forward import TOOL_LENGTH_MAX_M, Tool, tool_length_slip
from .params import CONTROLLER_LIMITS, IRB6, ROBOTS, MotionLimits, Robot, robot_named
from .task import (
    _EULER_UNIT,
    EULER_KEYS,
    EULER_LIMIT_DEG,
    FRAME_KEYS,
    FRAMES,
    FULCRUM_KEYS,
    GENERATION_KEYS,
    LIMITS_KEYS,
    OBSTACLE_KEYS,
    OBSTACLE_SHAPES,
    PSI_KEYS,
    REQUIRED,
    ROBOT_KEYS,
    SEGMENT_KEYS,
    TABLES,
    TOOL_KEYS,
    DefinedOrientation,
    Generation,
    Key,
    MainFulcrum,
    NondefinedOrientation,
    Obstacle,
    Orientation,
    Segment,
    Task,
    WorkpieceFrame,
    _default,
    fulcrum_count,
    obstacle_count,
)

__all__ = ["DP_REACH_FRACTION", "EXAMPLES", "FORMS", "MAX_TASK_BYTES", "MAX_TOML_DEPTH", "POSITION_REACH_M", "Form",
           "dp_bound_m", "dp_problem", "example_path", "load_task", "parse_task", "task_data", "task_to_toml",
           "toml_depth", "with_robot"]

EXAMPLES = ("data", "examples")
"""Where the package ships its example task files (``<name>.toml``), inside the package."""

MAX_TASK_BYTES = 2**20
"""A task file is read up to this size [bytes] (1 MiB: a task of 1,000 obstacles and 50 fulcrums is about
100 kB, and Python's TOML parser takes about 10 s a MiB of small tables)."""
MAX_TOML_DEPTH = 32
"""The deepest a task file's TOML may nest [levels]: table-header and key parts (dots) plus
open ``[`` and ``{``. The format needs 3 (``[[fulcrum]]``, its ``orientation = { euler = [...] }``);
Python's TOML parser takes a time that grows with the square of the depth (a 400,000-deep
dotted header ran for minutes), so deeper files are refused before they are parsed."""

POSITION_REACH_M = 2 * TOOL_LENGTH_MAX_M
"""Largest |coordinate| [m] of a fulcrum's (or the frame's) position a task file takes: the whole
arm stretched out with the longest tool :class:`~irb6_plan.kinematics.Tool` takes (3.84 m). No
arm reaches beyond it; such a number is almost surely millimetres, and the error says so."""
DP_REACH_FRACTION = 1 / 20
"""Largest DP a rough or accurate task file takes, as a fraction of the arm's reach l2 + l3 + λ5
(:func:`dp_bound_m`, 6.1 cm for both arms): a tube wider than that is no tolerance of a path (the
examples' DP are 0.2 mm to 2 cm), while a DP meant in millimetres (0.2, 0.5) lies far beyond it.
Free generation keeps no tube, and a DP of a metre there (fulcrums only where the path bends
that much) is a choice: it is not bounded."""


def dp_bound_m(robot: Robot) -> float:
    """The largest DP [m] a task file of ``robot`` takes (:data:`DP_REACH_FRACTION` of its reach)."""
    return DP_REACH_FRACTION * (robot.l2 + robot.l3 + robot.lambda5)


def dp_problem(dp_m: float, kind: str, robot: Robot) -> str | None:
    """Why ``DP`` = ``dp_m`` [m] is refused for a ``kind`` of generation on ``robot`` (a tube
    wider than :func:`dp_bound_m`, almost surely millimetres), or None."""
    if kind == "free" or not dp_m > dp_bound_m(robot):  # free keeps no tube: a wide DP is a choice
        return None
    return (f"is a tube wider than a twentieth of the arm's reach ({dp_bound_m(robot):.3f} m): DP is in metres "
            f"(if you meant {dp_m:g} mm, write {dp_m / 1000:g})")


def _in_metres(rd: "_Reader", key: str, position) -> None:
    """A TaskError naming millimetres where a coordinate of ``position`` [m] is beyond
    :data:`POSITION_REACH_M` but within it as millimetres (larger ones: the records' bound)."""
    for i, x in enumerate(position):
        if isinstance(x, float) and POSITION_REACH_M < abs(x) <= 1000 * POSITION_REACH_M:
            rd.fail(f"{key}[{i}]", x, f"is beyond any reach of the arm (|x| <= {POSITION_REACH_M:.2f} m): positions "
                                      f"are in metres (if you meant {x:g} mm, write {x / 1000:g})")


# --------------------------------------------------------------------------- the forms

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
    """How a kind of key (:attr:`irb6_plan.task.Key.form`) is read and written:
    ``convert(reader, value, path)`` gives the field's value from the file's, refusing what
    cannot be converted (a TaskError naming the file's key ``path``); ``data`` gives the value
    of the dict a TOML file parses to, ``text`` its TOML text. ``convert`` None: the key is
    read by its table's own code (the fulcrum's orientation, an inline table)."""

    convert: Callable[[_Reader, object, str], object] | None
    data: Callable[[object], object]
    text: Callable[[object], str]


_NUMBER = Form(lambda rd, v, path: rd.float(path, v), _plain, _fmt)
_VECTOR3 = Form(lambda rd, v, path: rd.vector(v, path, 3), lambda v: [_plain(x) for x in v], _list_text)
FORMS = {
    "number": _NUMBER,
    "angle": replace(_NUMBER, convert=lambda rd, v, path: rd.angle(v, path)),
    "vector3": _VECTOR3,
    "angles": replace(_VECTOR3, convert=lambda rd, v, path: rd.angles(v, path)),
    "option": Form(lambda rd, v, path: v, lambda v: v, _toml_string),  # the record checks the option
    "integer": Form(lambda rd, v, path: v, _plain, str),
    "integers": Form(lambda rd, v, path: tuple(v) if isinstance(v, list) else v, lambda v: [_plain(c) for c in v],
                     lambda v: _list_text(v, str)),
    "label": Form(lambda rd, v, path: rd.fail(path, v, "must be a non-empty string") if v == "" else v, lambda v: v,
                 _toml_string),  # "" names no obstacle in a file (a record's "" is "unnamed": obstacle[i])
    "degrees5": Form(lambda rd, v, path: rd.vector(v, path, 5), lambda v: [math.degrees(x) for x in v],
                     lambda v: _list_text(math.degrees(x) for x in v)),  # radians in the record
    "robot": Form(lambda rd, v, path: ROBOTS[rd.option(v, path, tuple(ROBOTS))], lambda r: r.name,
                  lambda r: _toml_string(r.name)),
    "orientation": Form(None, lambda o: _orientation_data(o), lambda o: _orientation_text(o)),
}
"""Each kind of key (:attr:`irb6_plan.task.Key.form`) and how it is read and written."""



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
        return {k.field: FORMS[k.form].convert(self, data[k.toml], f"{path}.{k.toml}") if k.toml in data else k.default
                for k in keys if FORMS[k.form].convert is not None}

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
        """Three angles [deg] within ±EULER_LIMIT_DEG (the record reduces each to one turn)."""
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            self.fail(path, v, "must be a list of 3 numbers")
        return tuple(self.angle(x, f"{path}[{i}]", shown=x) for i, x in enumerate(v))

    def angle(self, v, path: str, shown=None) -> float:
        """An angle [deg] within ±EULER_LIMIT_DEG (``shown``: the value an error shows, default
        the number; the record's own check would show the float of a file's integer). The
        record reduces it to one turn."""
        x = self.float(path, v)
        if abs(x) > EULER_LIMIT_DEG:
            self.fail(path, x if shown is None else shown, f"must be within ±{EULER_LIMIT_DEG:g}{_EULER_UNIT}")
        return x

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
        if k.form != "degrees5":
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
    robot = _parse_robot(rd, data)
    why = dp_problem(generation.dp_m, generation.kind, robot)
    if why:
        rd.fail("generation.DP", generation.dp_m, why)
    return rd.built("", Task, _tool(rd, tool["tool.l6"], tool["tool.lambda6"]), generation, fulcrums,
                    segments, source, limits=_parse_limits(rd, data), obstacles=_parse_obstacles(rd, data),
                    frame=_parse_frame(rd, data), tool_radius_m=tool["tool_radius_m"], robot=robot)


def _tool(rd: "_Reader", l6: float, lambda6: float) -> Tool:
    """The ``[tool]``'s lengths [m] as a Tool: one longer than the whole arm, but not as
    millimetres, named as millimetres; then the keys' own checks (the task's bounds)."""
    for k, v in zip(TOOL_KEYS[:2], (l6, lambda6), strict=True):
        slip = tool_length_slip(v, "write {}", mm_only=True) if isinstance(v, float) else None
        if slip:
            rd.fail(f"tool.{k.toml}", v, slip)
        rd.built("", k.check, f"tool.{k.toml}", v)
    return Tool(l6, lambda6)


def _parse_fulcrums(rd: _Reader, data: dict) -> tuple[MainFulcrum, ...]:
    """The ``[[fulcrum]]`` tables: position [m], T [s] and the orientation's inline table."""
    items = rd.array(data, "fulcrum")
    rd.built("", fulcrum_count, len(items))
    out = []
    for p, f in items:
        v = rd.keys(f, p, FULCRUM_KEYS)
        _in_metres(rd, f"{p}.position", v["position_m"])
        ori = _read_orientation(rd, f["orientation"], p)
        out.append(rd.built(f"{p}.", MainFulcrum, v["position_m"], v["time_s"], ori, strip="fulcrum."))
    return tuple(out)


def _read_orientation(rd: _Reader, o, p: str) -> Orientation:
    """Fulcrum ``p``'s ``orientation = { euler = [Φ, Θ, Ψ], frame = ... }`` (Φ may be "auto":
    the fulcrum's record gives it the azimuth of its position as its hint) or ``{ psi = Ψ }``
    [deg]."""
    path = f"{p}.orientation"
    if not isinstance(o, dict):
        rd.fail(path, o, "must be a table: { euler = [...] } or { psi = ... }")
    if "euler" in o:
        rd.table(o, path, {k.toml for k in EULER_KEYS}, {k.toml for k in EULER_KEYS if k.default is REQUIRED})
        raw = o["euler"]
        auto = isinstance(raw, list) and len(raw) == 3 and raw[0] == "auto"
        e = rd.angles([0.0, *raw[1:]] if auto else raw, f"{path}.euler")
        frame = o.get("frame", _default(EULER_KEYS, "frame"))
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
    v = rd.keys(data["frame"], "frame", FRAME_KEYS)
    _in_metres(rd, "frame.position", v["position_m"])
    return rd.built("", WorkpieceFrame, **v)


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
    return {k.toml: FORMS[k.form].data(v) for k, v in _items(record, keys, text=False)}


def _table_text(header: str, record, keys) -> list[str]:
    return [header, *(f"{k.toml} = {FORMS[k.form].text(v)}{k.comment}" for k, v in _items(record, keys, text=True))]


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
    items = [f"{k.toml} = {FORMS[k.form].text(v)}" for k, v in _items(o, keys, text=True)]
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


def example_path(name: str) -> Path:
    """The shipped example task ``name`` (``paper_example``, ``mixed_rough``, ...) as a path
    (:data:`EXAMPLES`); with ``name`` "" the folder that holds them."""
    from importlib import resources  # 13-36 ms to import: only a run that reads an example needs it

    folder = Path(str(resources.files("irb6_plan").joinpath(*EXAMPLES)))
    return folder / f"{name}.toml" if name else folder
