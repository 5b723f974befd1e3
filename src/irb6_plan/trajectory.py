"""The planned trajectory: named arrays with units, its summary and the task it came from.

Rows are fulcrums in path order. The CSV starts with exactly these columns::

    index,kind,segment,t_s,x_m,y_m,z_m,phi_deg,theta_deg,psi_deg,
    link1_deg,...,link5_deg,act1_deg,...,act5_deg

``index`` numbers every fulcrum from 1 in one sequence, as the paper numbers them (its
fulcrums 377 and 900); ``kind`` is MFP, AFP or AIFP; ``segment`` counts from 0 (an MFP
belongs to the segment it starts; the last one to the last segment). Further columns follow:
see :data:`EXTRA_COLUMNS`. Every column is declared once, in
:mod:`irb6_plan.trajectory_columns`; :meth:`Trajectory.columns` and the reader follow it.

The summary's records live in :mod:`irb6_plan.summary`, how it is built and printed in
:mod:`irb6_plan.report`, the file formats and the one reader of their contents in
:mod:`irb6_plan.trajectory_io` (which does not import this module: :func:`read_trajectory`
builds the record here from what it reads). The names this module offered before that split
are still importable from here.
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .actuators import controller_joints, motor_positions
from .formatting import write_csv_columns
from .guards import JSON_BYTES_PER_FULCRUM, check_memory
from .summary import FORMAT_VERSION, Summary
from .task import Task
from .task_io import task_to_toml
from .trajectory_columns import COLUMNS, CONTROLLER_COLUMNS, EXTRA_COLUMNS, degree_columns, file_columns
from .trajectory_io import atomic_write, json_ready, read_trajectory_file, sidecar_fits, write_with_sidecar

__all__ = ["COLUMNS", "CONTROLLER_COLUMNS", "EXTRA_COLUMNS", "Trajectory", "read_trajectory"]

# Names this module offered before the summary, its report and the files' code moved to their own
# modules (and the two it used to import): still importable from here, each from the module that
# defines it, on first use (PEP 562), so that code written against the old layout keeps working.
_MOVED = {
    "CORRECTIONS_SHOWN": "report", "SINGULAR_LISTED": "report", "build_summary": "report",
    "format_clearance": "report", "format_corrections": "report", "format_summary": "report",
    "format_window": "report",
    "KIND_AFP": "summary", "KIND_AIFP": "summary", "KIND_MFP": "summary",
    "OutputError": "trajectory_io", "atomic_write_text": "trajectory_io", "check_writable": "trajectory_io",
    "meta_path": "trajectory_io", "read_csv": "trajectory_io", "require_columns": "trajectory_io",
    "SingularState": "kinematics", "show_value": "errors", "state_names": "formatting",
}


def __getattr__(name: str):
    if name in _MOVED:
        from importlib import import_module  # here, so that it is no name of the module

        value = getattr(import_module(f".{_MOVED[name]}", __package__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A PLAN2 trajectory: one row per fulcrum, arrays named with their units.

    Shapes: (n,) for scalars, (n, 3) for ``position_m`` and ``euler_rad`` (Φ, Θ, Ψ),
    (n, 5) for ``link_rad`` (Θ'1..Θ'5) and ``actuator_rad`` (Θa1..Θa5, each motor's travel from
    the home pose [rad of motor shaft]). For an arm whose controller counts motors from the
    encoder index (the IRp-6), ``motor_rad`` (n, 5) holds the controller's motor positions
    [rad of motor shaft, synchro position + Θa: what its motor limits bound] and
    ``controller_joint_rad`` (n, 5) its relative joints q [rad], q = (Θ'1, Θ'2, Θ'3 − Θ'2 − 90°,
    Θ'4 − Θ'3, Θ'5) (docs/model.md "IRp-6 variant"); both are None for the IRb-6. In the CSV they are the
    columns ``motor1_rad..motor5_rad`` and ``joint1_rad..joint5_rad``.
    """

    task: Task
    summary: Summary
    kind: np.ndarray
    segment: np.ndarray
    t_s: np.ndarray
    position_m: np.ndarray
    euler_rad: np.ndarray
    link_rad: np.ndarray
    actuator_rad: np.ndarray
    corrected: np.ndarray
    ideal_m: np.ndarray
    correction_m: np.ndarray
    turned_rad: np.ndarray
    path_distance_m: np.ndarray
    tube_distance_m: np.ndarray
    orientation_error_rad: np.ndarray
    states: np.ndarray
    pinocchio_position_error_m: np.ndarray
    pinocchio_orientation_error_rad: np.ndarray
    sigma_min: np.ndarray
    clearance_m: np.ndarray | None = None
    """Smallest distance [m] of any moving link or the tool to any obstacle (NaN: no obstacles)."""
    motor_rad: np.ndarray | None = None
    """(n, 5) the controller's motor positions [rad from the encoder index]; None for a robot
    without synchro positions (the IRb-6). Computed from ``link_rad`` unless given (a file's)."""
    controller_joint_rad: np.ndarray | None = None
    """(n, 5) the controller's relative joints q [rad] (with ``motor_rad``)."""
    file_deg: dict[str, np.ndarray] | None = field(default=None, repr=False)
    """The degree columns as a file gave them (:func:`read_trajectory` passes them; None for a
    planned trajectory): written again instead of the radians converted back, wherever the
    radians are still those of the file's degrees (checked at each write, so a trajectory built
    from this one with other radians writes its own), so that a read trajectory is written byte
    for byte as it was."""
    index: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", np.arange(1, len(self.kind) + 1))
        if self.clearance_m is None:
            object.__setattr__(self, "clearance_m", np.full(len(self.kind), np.nan))
        robot = self.task.robot
        if self.motor_rad is None and robot.synchro_rad is not None:
            object.__setattr__(self, "motor_rad", motor_positions(self.link_rad, robot=robot))
            object.__setattr__(self, "controller_joint_rad", controller_joints(self.link_rad, robot=robot))

    def __len__(self) -> int:
        return len(self.kind)

    def __repr__(self) -> str:
        c = self.summary.counts
        span = f"{self.t_s[0]:.6g}..{self.t_s[-1]:.6g} s" if len(self) else "empty"
        return (f"Trajectory({self.task.source!r}, {len(self)} fulcrums: MFP {c.MFP}, AFP {c.AFP}, AIFP {c.AIFP}; "
                f"t = {span}; {int(np.sum(self.corrected))} corrected)")

    def meta(self) -> dict:
        """What a reader needs besides the rows: the format's version
        (:data:`irb6_plan.summary.FORMAT_VERSION`), the task (as TOML text, and its source), DP [m],
        DF [deg] as planned, the tool [m] and the summary (``dataclasses.asdict`` of the record,
        non-finite floats as null). CSV files carry it in a sidecar ``OUT.csv.meta.json``; JSON
        and NPZ files inside."""
        t = self.task
        return {"format": "irb6_plan trajectory", "format_version": FORMAT_VERSION,
                "task_source": t.source, "task_toml": task_to_toml(t),
                "DP_m": t.generation.dp_m, "DF_deg": t.effective_df_deg,
                "tool": {"l6_m": t.tool.l6, "lambda6_m": t.tool.lambda6},
                "summary": json_ready(asdict(self.summary))}

    @classmethod
    def read(cls, path: str | Path) -> "Trajectory":
        """Load a trajectory written by :meth:`write` (CSV with its sidecar, JSON or NPZ), the task
        and the summary (:func:`read_trajectory`; files of older versions too, their summaries
        read loosely).

        What round-trips bit for bit: writing the read trajectory again in its own format gives
        the same bytes (CSV, its sidecar, JSON; NPZ the same arrays and metadata) for a file of
        this version, since the file's degree columns are kept (:attr:`file_deg`) and written
        again; every column of :meth:`columns` is the file's, exactly; the arrays in metres,
        seconds, counts and flags are the written trajectory's exactly; the radian arrays are the
        file's degrees converted (``np.deg2rad``), within 1 ulp of the written trajectory's
        (the files keep degrees, not radians); the task equals the written one (its source too)
        and the summary the written one (NaN for NaN)."""
        return read_trajectory(path)

    def _file_degrees(self, name: str, rad: np.ndarray) -> np.ndarray | None:
        """Degree column ``name`` as its file gave it, if read and ``rad`` is still its value, else None."""
        kept = self.file_deg.get(name) if self.file_deg else None
        if kept is not None and kept.shape == rad.shape and np.array_equal(np.deg2rad(kept), rad, equal_nan=True):
            return kept
        return None

    def columns(self) -> dict[str, np.ndarray]:
        """The table in file units (degrees), column name -> array, in the files' order
        (:data:`irb6_plan.trajectory_columns.TRAJECTORY_COLUMNS`; the controller's columns only
        where :attr:`motor_rad` is not None)."""
        return file_columns(self, self._file_degrees)

    # ------------------------------------------------------------------ writers
    def to_csv_text(self) -> str:
        """The CSV text (floats as %.17g: exact and byte-identical run to run)."""
        buf = io.BytesIO()
        self._write_csv(buf)
        return buf.getvalue().decode()

    CSV_ROWS_PER_BLOCK = 4096

    def _write_csv(self, fh) -> None:
        """The CSV into a binary file, a block of rows at a time (a 10⁶-fulcrum file needs no
        more memory than its columns), each block formatted in bulk
        (:func:`irb6_plan.formatting.write_csv_columns`)."""
        write_csv_columns(fh, self.columns(), self.CSV_ROWS_PER_BLOCK)

    def to_json_text(self) -> str:
        """JSON: ``{"columns": [...], "data": {column: [values]}, "summary": {...}}``."""
        cols = self.columns()
        data = {k: (np.where(np.isfinite(v), v, None).tolist() if v.dtype.kind == "f" else v.tolist())
                for k, v in cols.items()}
        meta = self.meta()
        return json.dumps({"columns": list(cols), "data": data, "summary": meta.pop("summary"), "meta": meta},
                          indent=1, allow_nan=False) + "\n"

    def write(self, path: str | Path) -> Path:
        """Write by suffix: ``.csv``, ``.json`` or ``.npz``; atomically (temporary + rename)."""
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix not in (".csv", ".json", ".npz"):
            raise ValueError(f"output {p}: unknown format {suffix!r}; use .csv, .json or .npz")

        if suffix == ".json":
            check_memory(len(self), "the JSON writer holds every column as Python lists", str(p),
                         per_fulcrum=JSON_BYTES_PER_FULCRUM)

        def emit(fh) -> None:
            if suffix == ".csv":
                self._write_csv(fh)
            elif suffix == ".json":
                fh.write(self.to_json_text().encode())
            else:
                meta = self.meta()
                np.savez(fh, summary_json=np.array(json.dumps(meta.pop("summary"), allow_nan=False)),
                         meta_json=np.array(json.dumps(meta, allow_nan=False)), **self.columns())

        if suffix != ".csv":
            return atomic_write(p, emit)
        if not sidecar_fits(p):  # the name leaves no room: the CSV alone (the CLI says so)
            return atomic_write(p, emit)
        return write_with_sidecar(p, emit, self.meta())


def read_trajectory(path: str | Path, *, with_columns: bool = False, meta: dict | None = None):
    """The :class:`Trajectory` written to ``path`` by its :meth:`~Trajectory.write` (CSV with its
    sidecar, JSON or NPZ; :func:`irb6_plan.trajectory_io.read_trajectory_file` reads it, a
    PlanError saying why a file is not one), its degree columns kept as the file gave them
    (:attr:`Trajectory.file_deg`). ``with_columns``: ``(trajectory, the file's columns)``.
    ``meta``: a CSV's sidecar, already parsed by the caller (so that it is read once)."""
    f = read_trajectory_file(path, meta=meta)
    traj = Trajectory(task=f.task, summary=f.summary, **f.arrays,
                      file_deg={k: f.columns[k] for k in degree_columns() if k in f.columns})
    return (traj, f.columns) if with_columns else traj
