"""The trajectory's columns, each declared once (:data:`TRAJECTORY_COLUMNS`): its name in the
files (with its unit), the :class:`~irb6_plan.trajectory.Trajectory` field it comes from (in
radians, metres, seconds, counts and flags), its cells' type and how the field's values become
the file's (radians to degrees, flags to 0/1, singular-state flags to their names) and back.

The CSV's header and cells, the JSON's and the NPZ's members (:meth:`Trajectory.columns`), the
reader's expectations (:func:`record_arrays`, :func:`cell_type`) and the plots' names
(:func:`names_of`) are all derived from it. The lowest layer of the trajectory's modules: it
imports neither the record nor its reader.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from .formatting import state_names
from .kinematics import SingularState

__all__ = ["COLUMNS", "CONTROLLER_COLUMNS", "Codec", "Column", "EXTRA_COLUMNS", "TRAJECTORY_COLUMNS", "cell_type",
           "columns_of", "degree_columns", "file_columns", "names_of", "off_path", "record_arrays"]

Cells = Literal["float", "int", "text"]
Group = Literal["pinned", "extra", "controller"]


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
_CODECS = {"m": _FLOAT, "s": _FLOAT, "rad": _FLOAT, "1": _FLOAT, "deg": _DEGREES, "count": _COUNT,
           "text": _TEXT, "flag": _FLAG, "states": _STATES}
_CELLS: dict[str, Cells] = {"count": "int", "flag": "int", "text": "text", "states": "text"}


@dataclass(frozen=True)
class Column:
    """One column of a trajectory file.

    ``name``: its name in the files; ``field``: the :class:`~irb6_plan.trajectory.Trajectory`
    field it is made from, ``index`` the component of an (n, k) field (None: an (n,) field);
    ``unit``: the file's unit ("m", "s", "deg", "rad", "1": a pure number) or what the cells
    are ("count", "flag": 0/1, "text", "states": singular-state names joined by '+');
    ``group``: ``pinned`` (the first columns, exactly), ``extra`` or ``controller`` (only for
    an arm whose controller counts motors from the encoder index); ``optional``: the column
    whose absence from a file leaves the field None (older files, the IRb-6); ``derived``: the
    record computes the field itself (not read back); ``symbol``: the plots' label."""

    name: str
    field: str
    unit: str
    index: int | None = None
    group: Group = "pinned"
    optional: str | None = None
    derived: bool = False
    symbol: str = ""
    doc: str = ""

    @property
    def codec(self) -> Codec:
        return _CODECS[self.unit]

    @property
    def cells(self) -> Cells:
        """The CSV cells' type: ``float``, ``int`` or ``text``."""
        return _CELLS.get(self.unit, "float")


def _vector(names, field: str, unit: str, symbols=None, **kw) -> list[Column]:
    symbols = symbols or [""] * len(names)
    return [Column(n, field, unit, index=i, symbol=s, **kw) for i, (n, s) in enumerate(zip(names, symbols,
                                                                                              strict=True))]


_AXES = range(1, 6)
TRAJECTORY_COLUMNS: tuple[Column, ...] = (
    Column("index", "index", "count", derived=True, doc="every fulcrum from 1 in one sequence (the paper's)"),
    Column("kind", "kind", "text", doc="MFP, AFP or AIFP"),
    Column("segment", "segment", "count", doc="the segment, from 0 (an MFP: the one it starts)"),
    Column("t_s", "t_s", "s", symbol="t"),
    *_vector(["x_m", "y_m", "z_m"], "position_m", "m", ["x", "y", "z"]),
    *_vector(["phi_deg", "theta_deg", "psi_deg"], "euler_rad", "deg", ["Φ", "Θ", "Ψ"]),
    *_vector([f"link{i}_deg" for i in _AXES], "link_rad", "deg", [f"Θ'{i}" for i in _AXES]),
    *_vector([f"act{i}_deg" for i in _AXES], "actuator_rad", "deg", [f"Θa{i}" for i in _AXES]),
    *_vector(["ideal_x_m", "ideal_y_m", "ideal_z_m"], "ideal_m", "m", group="extra",
             doc="the point of the ideal path the fulcrum stands for (an AIFP: the nearest point of the path "
                 "between its two fulcrums)"),
    Column("correction_m", "correction_m", "m", group="extra",
           doc="distance of a corrected fulcrum from its ideal point (0 if not corrected)"),
    Column("turned_deg", "turned_rad", "deg", group="extra", doc="the orientation change of a correction"),
    Column("path_distance_m", "path_distance_m", "m", group="extra",
           doc="distance from the ideal point (AFPs: 0 unless corrected; AIFPs: in the tube)"),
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
    *_vector([f"motor{i}_rad" for i in _AXES], "motor_rad", "rad", group="controller", optional="motor1_rad",
             doc="the controller's motor positions [rad of motor shaft, synchro position + Θa]"),
    *_vector([f"joint{i}_rad" for i in _AXES], "controller_joint_rad", "rad", group="controller",
             optional="motor1_rad", doc="the controller's relative joints q [rad]"),
)
"""Every column of a trajectory file, in the files' order."""


def off_path(path_distance_m: np.ndarray, dp_m: float) -> np.ndarray:
    """The ``off_path`` flags (n,): the rows whose distance from the ideal path (``path_distance_m``
    (n,) [m]) exceeds the tube radius DP/2 (``dp_m`` [m])."""
    return np.asarray(path_distance_m) > dp_m / 2


def _group(group: Group) -> list[str]:
    return [c.name for c in TRAJECTORY_COLUMNS if c.group == group]


COLUMNS = _group("pinned")
"""The columns every trajectory file starts with, exactly, in this order."""
EXTRA_COLUMNS = _group("extra")
"""The columns after :data:`COLUMNS` (see each :class:`Column`'s ``doc``)."""
CONTROLLER_COLUMNS = _group("controller")
"""Written after the pinned columns for a robot whose controller counts motors from the encoder
index (the IRp-6, ``[robot] model = "irp6p"``): MRROC++'s motor positions [rad of motor shaft,
synchro position + Θa, no wraps] and its relative joints q [rad] (docs/model.md)."""

_BY_NAME = {c.name: c for c in TRAJECTORY_COLUMNS}
_BY_FIELD: dict[str, list[Column]] = {}
for _c in TRAJECTORY_COLUMNS:
    _BY_FIELD.setdefault(_c.field, []).append(_c)


def names_of(field: str) -> list[str]:
    """The columns made from the record's ``field`` (``"position_m"`` -> x_m, y_m, z_m)."""
    return [c.name for c in _BY_FIELD[field]]


def columns_of(field: str) -> list[Column]:
    """The declarations of the columns made from ``field``."""
    return list(_BY_FIELD[field])


def cell_type(name: str) -> Cells:
    """The CSV cells' type of column ``name``; a column not declared here (a setpoint CSV's) is float."""
    c = _BY_NAME.get(name)
    return "float" if c is None else c.cells


def degree_columns() -> list[str]:
    """The columns in degrees (those a read trajectory keeps as the file gave them)."""
    return [c.name for c in TRAJECTORY_COLUMNS if c.unit == "deg"]


def record_arrays(cols: dict) -> dict[str, np.ndarray]:
    """The record's fields (radians, metres, ...) from a file's columns (degrees, ...): a KeyError
    names the first missing column; a field whose ``optional`` column is absent is left out."""
    out: dict[str, np.ndarray] = {}
    for field, group in _BY_FIELD.items():
        first = group[0]
        if first.derived or (first.optional is not None and first.optional not in cols):
            continue
        parts = [c.codec.from_file(cols[c.name]) for c in group]
        out[field] = parts[0] if first.index is None else np.stack(parts, -1)
    return out


def file_columns(record, kept: Callable[[str, np.ndarray], np.ndarray | None] | None = None) -> dict[str, np.ndarray]:
    """The columns of ``record`` (a :class:`~irb6_plan.trajectory.Trajectory`, or anything with
    its fields) in file units, in the files' order; a field that is None (the controller's of
    the IRb-6) gives no columns. ``kept(name, radians)``: a degree column's values as its file
    gave them, or None (converted), so that a read trajectory writes its file's degrees again."""
    out: dict[str, np.ndarray] = {}
    for c in TRAJECTORY_COLUMNS:
        v = getattr(record, c.field)
        if v is None:
            continue
        if c.index is not None:
            v = v[:, c.index]
        own = kept(c.name, v) if kept is not None and c.unit == "deg" else None
        out[c.name] = c.codec.to_file(v) if own is None else own
    return out
