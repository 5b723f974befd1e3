"""The tables' columns, each declared once: its name in the files (with its unit), the record's
field it comes from (in radians, metres, seconds, counts and flags), its cells' type and how the
field's values become the file's (radians to degrees, flags to 0/1, singular-state flags to
their names) and back.

The columns the trajectory (:data:`TRAJECTORY_COLUMNS`, the
:class:`~irb6_plan.trajectory.Trajectory`'s) and the setpoint stream (:data:`SETPOINT_TABLE`,
the :class:`~irb6_plan.setpoints.Setpoints`') share (the time, the tool point, Θ', Θa, the
segment, the path distance, the controller's motors and joints) are declared once here and
placed in each table with that table's role (:func:`placed`). The CSV's header and cells, the
JSON's and the NPZ's members (:func:`file_columns`), the readers' expectations
(:func:`record_arrays`, :func:`cell_type`) and the plots' names (:func:`names_of`,
:func:`name_of`) are all derived from them. A record's module: it imports neither a record's
files nor the planner.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from .kinematics import SingularState
from .limit_quantities import LIMIT_QUANTITIES

__all__ = ["COLUMNS", "CONTROLLER_COLUMNS", "Codec", "Column", "EXTRA_COLUMNS", "SETPOINT_TABLE", "TRAJECTORY_COLUMNS",
           "cell_type", "columns_of", "degree_columns", "file_columns", "name_of", "names_of", "off_path", "placed",
           "record_arrays", "state_names"]

Cells = Literal["float", "int", "text"]
Group = Literal["pinned", "extra", "controller"]


def state_names(states) -> np.ndarray:
    """The ``singular_states`` column: each fulcrum's :class:`SingularState` names joined by
    '+' (empty if none), the array ``np.array(["+".join(SingularState.describe(int(f))) for f
    in states])`` gives, each distinct flag value named once."""
    s = np.asarray(states)
    if s.size == 0:
        return np.array([])
    u, inv = np.unique(s, return_inverse=True)
    table = np.array(["+".join(SingularState.describe(int(f))) for f in u.tolist()])
    return table[inv.reshape(s.shape)]


def _states_from_names(v: np.ndarray) -> np.ndarray:
    return np.array([int(SingularState.from_names(str(x))) for x in v], dtype=np.int64)


@dataclass(frozen=True)
class Codec:
    """How a field's values [the record's units] become a column's cells [the file's] and back."""

    to_file: Callable[[np.ndarray], np.ndarray]
    from_file: Callable[[np.ndarray], np.ndarray]


_FLOAT = Codec(lambda v: np.asarray(v, dtype=float), lambda v: np.asarray(v, dtype=float))
_DEGREES = Codec(np.rad2deg, lambda v: np.deg2rad(np.asarray(v, dtype=float)))
_COUNT = Codec(lambda v: v, lambda v: np.asarray(v).astype(int))
_TEXT = Codec(lambda v: v, lambda v: np.asarray(v).astype(str))
_FLAG = Codec(lambda v: v.astype(int), lambda v: np.asarray(v).astype(int).astype(bool))
_STATES = Codec(state_names, _states_from_names)
_CODECS = {"m": _FLOAT, "s": _FLOAT, "rad": _FLOAT, "1": _FLOAT, "deg": _DEGREES, "deg_s": _DEGREES,
           "deg_s2": _DEGREES, "count": _COUNT, "text": _TEXT, "flag": _FLAG, "states": _STATES}
_CELLS: dict[str, Cells] = {"count": "int", "flag": "int", "text": "text", "states": "text"}


@dataclass(frozen=True)
class Column:
    """One column of a table's files.

    What it is (declared once, whatever the table): ``name``, its name in the files; ``field``,
    the record's field it is made from, ``index`` the component of an (n, k) field (None: an
    (n,) field); ``unit``, the file's unit ("m", "s", "deg", "deg_s", "deg_s2", "rad", "1": a
    pure number) or what the cells are ("count", "flag": 0/1, "text", "states": singular-state
    names joined by '+'); ``symbol``, the plots' label; ``quantity``, the motion-limit quantity
    it is the rate of (or None).

    Its role in one table (:func:`placed`): ``group``, ``pinned`` (the first columns, exactly),
    ``extra`` or ``controller`` (only for an arm whose controller counts motors from the
    encoder index); ``optional``, the column whose absence from a file leaves the field
    ``fill`` (older files, the IRb-6; ``fill`` None: the field is left out, the record's
    default); ``derived``, the record's builder computes the field itself (not read back)."""

    name: str
    field: str
    unit: str
    index: int | None = None
    symbol: str = ""
    quantity: str | None = None
    doc: str = ""
    group: Group = "pinned"
    optional: str | None = None
    fill: float | None = None
    derived: bool = False

    @property
    def codec(self) -> Codec:
        return _CODECS[self.unit]

    @property
    def cells(self) -> Cells:
        """The CSV cells' type: ``float``, ``int`` or ``text``."""
        return _CELLS.get(self.unit, "float")


def _vector(names, field: str, unit: str, symbols=None, **kw) -> tuple[Column, ...]:
    symbols = symbols or [""] * len(names)
    return tuple(Column(n, field, unit, index=i, symbol=s, **kw)
                 for i, (n, s) in enumerate(zip(names, symbols, strict=True)))


def placed(columns: tuple[Column, ...], group: Group = "pinned", *, optional: bool = False,
           fill: float | None = None, derived: bool = False) -> tuple[Column, ...]:
    """``columns`` (one field's) with a table's role: ``group``; ``optional``: a file may lack
    them (the first one's absence leaves the field ``fill``); ``derived``: not read back."""
    first = columns[0].name if optional else None
    return tuple(dataclasses.replace(c, group=group, optional=first, fill=fill, derived=derived) for c in columns)


_AXES = range(1, 6)
NAN = float("nan")

# ------------------------------------------------------------------ the columns both tables have
TIME = (Column("t_s", "t_s", "s", symbol="t"),)
POSITION = _vector(["x_m", "y_m", "z_m"], "position_m", "m", ["x", "y", "z"])
LINK = _vector([f"link{i}_deg" for i in _AXES], "link_rad", "deg", [f"Θ'{i}" for i in _AXES])
ACTUATOR = _vector([f"act{i}_deg" for i in _AXES], "actuator_rad", "deg", [f"Θa{i}" for i in _AXES])
SEGMENT = (Column("segment", "segment", "count", doc="the segment, from 0 (an MFP: the one it starts)"),)
PATH_DISTANCE = (Column("path_distance_m", "path_distance_m", "m",
                        doc="distance from the ideal path (a trajectory's AFPs: 0 unless corrected; AIFPs: in "
                            "the tube; beside a working-space correction: from the corrected fulcrums' chord)"),)
MOTOR = _vector([f"motor{i}_rad" for i in _AXES], "motor_rad", "rad",
                doc="the controller's motor positions [rad of motor shaft, synchro position + Θa]")
CONTROLLER_JOINT = _vector([f"joint{i}_rad" for i in _AXES], "controller_joint_rad", "rad",
                           doc="the controller's relative joints q [rad]")

TRAJECTORY_COLUMNS: tuple[Column, ...] = (
    Column("index", "index", "count", derived=True, doc="every fulcrum from 1 in one sequence (the paper's)"),
    Column("kind", "kind", "text", doc="MFP, AFP or AIFP"),
    *SEGMENT,
    *TIME,
    *POSITION,
    *_vector(["phi_deg", "theta_deg", "psi_deg"], "euler_rad", "deg", ["Φ", "Θ", "Ψ"]),
    *LINK,
    *ACTUATOR,
    *_vector(["ideal_x_m", "ideal_y_m", "ideal_z_m"], "ideal_m", "m", group="extra",
             doc="the point of the ideal path the fulcrum stands for (an AIFP: the nearest point of the path "
                 "between its two fulcrums)"),
    Column("correction_m", "correction_m", "m", group="extra",
           doc="distance of a corrected fulcrum from its ideal point (0 if not corrected)"),
    Column("turned_deg", "turned_rad", "deg", group="extra", doc="the orientation change of a correction"),
    *placed(PATH_DISTANCE, "extra"),
    Column("tube_distance_m", "tube_distance_m", "m", group="extra",
           doc="AIFP: distance from the chord of its two fulcrums (the tube test)"),
    Column("orientation_error_deg", "orientation_error_rad", "deg", group="extra",
           doc="AIFP: angle from the linearly interpolated orientation"),
    Column("corrected", "corrected", "flag", group="extra", doc="1 where the working-space check moved the fulcrum"),
    Column("singular_states", "states", "states", group="extra", doc="SingularState names joined by '+'"),
    Column("sigma_min", "sigma_min", "1", group="extra", symbol="σ_min",
           doc="smallest singular value of Pinocchio's 6x5 tool Jacobian"),
    Column("pinocchio_position_error_m", "pinocchio_position_error_m", "m", group="extra"),
    Column("pinocchio_orientation_error_deg", "pinocchio_orientation_error_rad", "deg", group="extra"),
    Column("clearance_m", "clearance_m", "m", group="extra", optional="clearance_m",
           doc="smallest distance of a link or the tool to an obstacle (nan: the task has none)"),
    Column("off_path", "off_path", "flag", group="extra", derived=True,
           doc="1 where the fulcrum lies farther than DP/2 from the ideal path (path_distance_m > DP/2: "
               "corrected fulcrums, and AIFPs between them, which are not corrected themselves)"),
    *placed(MOTOR, "controller", optional=True),
    *placed(CONTROLLER_JOINT, "controller", optional=True),
)
"""Every column of a trajectory file, in the files' order (:class:`~irb6_plan.trajectory.Trajectory`'s fields)."""


def _rates(coordinate: str, group: Group = "pinned", **place) -> tuple[Column, ...]:
    """The columns of the speeds, then the accelerations, of the motors' or the links' axes,
    each quantity's stem, unit and record field as :data:`LIMIT_QUANTITIES` declares them, each
    quantity :func:`placed` with ``group`` and ``place``."""
    return tuple(col for q in LIMIT_QUANTITIES if q.coordinate == coordinate
                 for col in placed(_vector([f"{q.column_stem}{i}_{q.file_unit}" for i in _AXES], q.series_field,
                                           q.file_unit, quantity=q.name), group, **place))


SETPOINT_TABLE: tuple[Column, ...] = (
    *TIME,
    *ACTUATOR,
    *_rates("motor"),
    *LINK,
    *POSITION,
    *_rates("link", "extra", optional=True, fill=NAN),
    *placed(PATH_DISTANCE, "extra", optional=True, fill=NAN),
    *placed(SEGMENT, "extra", optional=True, fill=-1),
    *placed((Column("path_parameter", "path_parameter", "1", doc="the path parameter s in [0, 1]"),), "extra",
            optional=True, fill=NAN),
    *placed(MOTOR, "controller", derived=True),
    *placed(CONTROLLER_JOINT, "controller", derived=True),
)
"""Every column of a setpoint CSV, in its order (:class:`~irb6_plan.setpoints.Setpoints`' fields):
the pinned ones first (the actuators' velocities and accelerations ``vel``/``acc``), then the
link speeds and accelerations, the path distance, the segment and the path parameter, which
files written before them lack; then, for a robot with a controller model, its motors and
joints, computed from the stream (not read back)."""


def off_path(path_distance_m: np.ndarray, dp_m: float) -> np.ndarray:
    """The ``off_path`` flags (n,): the rows whose distance from the ideal path (``path_distance_m``
    (n,) [m]) exceeds the tube radius DP/2 (``dp_m`` [m])."""
    return np.asarray(path_distance_m) > dp_m / 2


def _group(group: Group, table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> list[str]:
    return [c.name for c in table if c.group == group]


COLUMNS = _group("pinned")
"""The columns every trajectory file starts with, exactly, in this order."""
EXTRA_COLUMNS = _group("extra")
"""The columns after :data:`COLUMNS` (see each :class:`Column`'s ``doc``)."""
CONTROLLER_COLUMNS = _group("controller")
"""Written after the pinned columns for a robot whose controller counts motors from the encoder
index (the IRp-6, ``[robot] model = "irp6p"``): MRROC++'s motor positions [rad of motor shaft,
synchro position + Θa, no wraps] and its relative joints q [rad] (docs/model.md)."""


@functools.cache
def _by_field(table: tuple[Column, ...]) -> dict[str, list[Column]]:
    """A table's columns by the record's field, in the table's order."""
    out: dict[str, list[Column]] = {}
    for c in table:
        out.setdefault(c.field, []).append(c)
    return out


_BY_NAME = {c.name: c for c in SETPOINT_TABLE + TRAJECTORY_COLUMNS}  # a shared column: one declaration


def names_of(field: str, table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> list[str]:
    """The columns made from the record's ``field`` (``"position_m"`` -> x_m, y_m, z_m)."""
    return [c.name for c in _by_field(table)[field]]


def name_of(field: str, table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> str:
    """The one column made from the (n,) field ``field`` (``"t_s"`` -> t_s)."""
    (name,) = names_of(field, table)
    return name


def columns_of(field: str, table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> list[Column]:
    """The declarations of the columns made from ``field``."""
    return list(_by_field(table)[field])


def cell_type(name: str) -> Cells:
    """The CSV cells' type of column ``name`` (of either table); an undeclared one is float."""
    c = _BY_NAME.get(name)
    return "float" if c is None else c.cells


def degree_columns() -> list[str]:
    """The trajectory's columns in degrees (those a read trajectory keeps as the file gave them)."""
    return [c.name for c in TRAJECTORY_COLUMNS if c.unit == "deg"]


def record_arrays(cols: dict, table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> dict[str, np.ndarray]:
    """The record's fields (radians, metres, ...) from a file's columns (degrees, ...): a KeyError
    names the first missing column; a field whose ``optional`` column is absent is its ``fill``
    (left out if None); a ``derived`` one is left out (its builder computes it)."""
    out: dict[str, np.ndarray] = {}
    n = len(next(iter(cols.values()))) if cols else 0
    for field, group in _by_field(table).items():
        first = group[0]
        if first.derived:
            continue
        if first.optional is not None and first.optional not in cols:
            if first.fill is not None:
                shape = (n,) if first.index is None else (n, len(group))
                out[field] = np.full(shape, first.fill, dtype=int if first.cells == "int" else float)
            continue
        parts = [c.codec.from_file(cols[c.name]) for c in group]
        out[field] = parts[0] if first.index is None else np.stack(parts, -1)
    return out


def file_columns(record, kept: Callable[[str, np.ndarray], np.ndarray | None] | None = None,
                 table: tuple[Column, ...] = TRAJECTORY_COLUMNS) -> dict[str, np.ndarray]:
    """The columns of ``record`` (a :class:`~irb6_plan.trajectory.Trajectory`, a
    :class:`~irb6_plan.setpoints.Setpoints` with ``table=SETPOINT_TABLE``, or anything with
    their fields) in file units, in the table's order; a field that is None (the controller's of
    the IRb-6) gives no columns. ``kept(name, radians)``: a degree column's values as its file
    gave them, or None (converted), so that a read trajectory writes its file's degrees again."""
    out: dict[str, np.ndarray] = {}
    for c in table:
        v = getattr(record, c.field)
        if v is None:
            continue
        if c.index is not None:
            v = v[:, c.index]
        own = kept(c.name, v) if kept is not None and c.unit == "deg" else None
        out[c.name] = c.codec.to_file(v) if own is None else own
    return out
