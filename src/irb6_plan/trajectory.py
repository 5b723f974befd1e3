"""The planned trajectory: named arrays, its summary and the CSV / JSON / NPZ writers.

Rows are fulcrums in path order. The CSV starts with exactly these columns::

    index,kind,segment,t_s,x_m,y_m,z_m,phi_deg,theta_deg,psi_deg,
    link1_deg,...,link5_deg,act1_deg,...,act5_deg

``index`` numbers every fulcrum from 1 in one sequence, as the paper numbers them (its
fulcrums 377 and 900); ``kind`` is MFP, AFP or AIFP; ``segment`` counts from 0 (an MFP
belongs to the segment it starts; the last one to the last segment). Further columns follow:
see :data:`EXTRA_COLUMNS`. Outputs are written to a temporary file in the target folder and
renamed, so a failed or interrupted run leaves no partial file (:func:`atomic_write`: short
temporary names, the umask respected as ``open()`` would, an existing file's mode kept).
"""

from __future__ import annotations

import io
import json
import os
import secrets
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import show_value
from .formatting import state_names, write_csv_columns
from .kinematics import SingularState

__all__ = ["COLUMNS", "CONTROLLER_COLUMNS", "EXTRA_COLUMNS",
           "KIND_AFP", "KIND_AIFP", "KIND_MFP", "Trajectory", "atomic_write",
           "atomic_write_text", "read_csv", "require_columns"]

KIND_MFP, KIND_AFP, KIND_AIFP = "MFP", "AFP", "AIFP"
COLUMNS = (
    ["index", "kind", "segment", "t_s", "x_m", "y_m", "z_m", "phi_deg", "theta_deg", "psi_deg"]
    + [f"link{i}_deg" for i in range(1, 6)]
    + [f"act{i}_deg" for i in range(1, 6)]
)
EXTRA_COLUMNS = [
    "ideal_x_m",  # the point of the ideal path that the fulcrum stands for (an AIFP: the nearest
    "ideal_y_m",  # point of the path between its two fulcrums)
    "ideal_z_m",
    "correction_m",  # distance of a corrected fulcrum from its ideal point (0 if not corrected)
    "turned_deg",  # the orientation change of a correction (0 if not corrected)
    "path_distance_m",  # distance from the ideal point (AFPs: 0 unless corrected; AIFPs: in the tube)
    "tube_distance_m",  # AIFP: distance from the chord of its two fulcrums (the tube test)
    "orientation_error_deg",  # AIFP: angle from the linearly interpolated orientation
    "corrected",  # 1 where the working-space check moved the fulcrum
    "singular_states",  # SingularState names joined by '+', empty if none
    "sigma_min",  # smallest singular value of Pinocchio's 6x5 tool Jacobian
    "pinocchio_position_error_m",
    "pinocchio_orientation_error_deg",
    "clearance_m",  # smallest distance of a link or the tool to an obstacle (nan: the task has none)
]
CONTROLLER_COLUMNS = [f"motor{i}_rad" for i in range(1, 6)] + [f"joint{i}_rad" for i in range(1, 6)]
"""Written after the pinned columns for a robot whose controller counts motors from the encoder
index (the IRp-6, ``[robot] model = "irp6p"``): MRROC++'s motor positions [rad of motor shaft,
synchro position + Θa, no wraps] and its relative joints q [rad] (docs/model.md)."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A PLAN2 trajectory: one row per fulcrum, arrays named with their units.

    Shapes: (n,) for scalars, (n, 3) for ``position_m`` and ``euler_rad`` (Φ, Θ, Ψ),
    (n, 5) for ``link_rad`` (Θ'1..Θ'5) and ``actuator_rad`` (Θa1..Θa5).
    """

    task: object
    summary: dict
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
    index: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", np.arange(1, len(self.kind) + 1))
        if self.clearance_m is None:
            object.__setattr__(self, "clearance_m", np.full(len(self.kind), np.nan))
        robot = getattr(self.task, "robot", None)
        if self.motor_rad is None and getattr(robot, "synchro_rad", None) is not None:
            from .actuators import controller_joints, motor_positions

            object.__setattr__(self, "motor_rad", motor_positions(self.link_rad, robot=robot))
            object.__setattr__(self, "controller_joint_rad", controller_joints(self.link_rad))

    def __len__(self) -> int:
        return len(self.kind)

    def __repr__(self) -> str:
        c = self.summary.get("counts", {})
        span = f"{self.t_s[0]:.6g}..{self.t_s[-1]:.6g} s" if len(self) else "empty"
        return (f"Trajectory({getattr(self.task, 'source', '?')!r}, {len(self)} fulcrums: MFP {c.get('MFP')}, "
                f"AFP {c.get('AFP')}, AIFP {c.get('AIFP')}; t = {span}; {int(np.sum(self.corrected))} corrected)")

    def meta(self) -> dict:
        """What a reader needs besides the rows: the task (as TOML text, and its source), DP [m],
        DF [deg], the tool [m] and the summary. CSV files carry it in a sidecar
        ``OUT.csv.meta.json``; JSON and NPZ files inside."""
        from .task import task_to_toml

        t = self.task
        return {"format": "irb6_plan trajectory", "task_source": t.source, "task_toml": task_to_toml(t),
                "DP_m": t.generation.dp_m, "DF_deg": t.generation.df_deg,
                "tool": {"l6_m": t.tool.l6, "lambda6_m": t.tool.lambda6}, "summary": json_ready(self.summary)}

    @classmethod
    def read(cls, path: str | Path) -> "Trajectory":
        """Load a trajectory written by :meth:`write` (CSV with its sidecar, JSON or NPZ): the same
        arrays (to the last bit of the files' %.17g degrees), the task and the summary."""
        return _read_trajectory(Path(path))

    def columns(self) -> dict[str, np.ndarray]:
        """The table in file units (degrees), column name -> array, CSV order."""
        deg = np.rad2deg
        out: dict[str, np.ndarray] = {
            "index": self.index, "kind": self.kind, "segment": self.segment, "t_s": self.t_s,
            "x_m": self.position_m[:, 0], "y_m": self.position_m[:, 1], "z_m": self.position_m[:, 2],
            "phi_deg": deg(self.euler_rad[:, 0]), "theta_deg": deg(self.euler_rad[:, 1]),
            "psi_deg": deg(self.euler_rad[:, 2]),
        }
        for i in range(5):
            out[f"link{i + 1}_deg"] = deg(self.link_rad[:, i])
        for i in range(5):
            out[f"act{i + 1}_deg"] = deg(self.actuator_rad[:, i])
        for i, axis in enumerate("xyz"):
            out[f"ideal_{axis}_m"] = self.ideal_m[:, i]
        out["correction_m"] = self.correction_m
        out["turned_deg"] = deg(self.turned_rad)
        out["path_distance_m"] = self.path_distance_m
        out["tube_distance_m"] = self.tube_distance_m
        out["orientation_error_deg"] = deg(self.orientation_error_rad)
        out["corrected"] = self.corrected.astype(int)
        out["singular_states"] = state_names(self.states)
        out["sigma_min"] = self.sigma_min
        out["pinocchio_position_error_m"] = self.pinocchio_position_error_m
        out["pinocchio_orientation_error_deg"] = deg(self.pinocchio_orientation_error_rad)
        out["clearance_m"] = np.asarray(self.clearance_m, dtype=float)
        if self.motor_rad is not None:
            for i in range(5):
                out[f"motor{i + 1}_rad"] = self.motor_rad[:, i]
            for i in range(5):
                out[f"joint{i + 1}_rad"] = self.controller_joint_rad[:, i]
        return out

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
            from .guards import JSON_BYTES_PER_FULCRUM, check_memory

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
        return write_with_sidecar(p, emit, json.dumps(self.meta(), indent=1, allow_nan=False) + "\n")


class OutputError(OSError):
    """Writing an output failed; ``filename`` is the user's path, never the temporary name."""


def _target(path: Path) -> Path:
    """The file to replace: a symbolic link's target (the link is kept, as ``sed -i`` does not)."""
    try:
        if path.is_symlink():
            return Path(os.path.realpath(path))
    except OSError:
        pass
    return path


def check_writable(path: str | Path) -> None:
    """Fail now (:class:`OutputError`, with the OS's reason) if ``path`` cannot be written: its
    folder refuses a new file (read-only, permission), or it is a folder. Nothing is left behind."""
    p = _target(Path(path))
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(21, "is a folder, not a file", str(path))
    if p.exists() and not p.is_file():
        if not os.access(p, os.W_OK):
            raise OutputError(13, "Permission denied", str(path))
        return  # a device or a FIFO: written in place
    probe = folder / f".irb6-{secrets.token_hex(4)}.tmp"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
    os.close(fd)
    os.unlink(probe)


def atomic_write(path: Path, emit) -> Path:
    """Call ``emit(binary file)`` on a temporary file beside ``path``, then rename it into
    place; on any failure (or an interrupt) the temporary file is removed and nothing appears.

    The temporary name is short (``.irb6-XXXXXXXX.tmp``, so a 255-character output name works);
    a new file gets mode 0o666 less the umask, as ``open()`` gives; an existing file keeps its
    mode; a symbolic link keeps pointing at the replaced file; a device or a FIFO (``/dev/full``
    behind a link) is written in place. OS errors are :class:`OutputError` naming ``path``."""
    path = Path(path)
    target = _target(path)
    if target.exists() and not target.is_file() and not target.is_dir():
        try:
            with open(target, "wb") as fh:
                emit(fh)
        except OSError as exc:
            raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
        return path
    folder = target.parent if str(target.parent) else Path(".")
    mode = None
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode) if target.is_file() else None
    except OSError:
        mode = None
    tmp = None
    try:
        for _ in range(100):
            name = folder / f".irb6-{secrets.token_hex(4)}.tmp"
            try:
                fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
            except FileExistsError:
                continue
            tmp = name
            break
        else:  # pragma: no cover
            raise FileExistsError(17, "no free temporary name", str(folder))
        with os.fdopen(fd, "wb") as fh:
            if mode is not None:
                os.fchmod(fh.fileno(), mode)
            emit(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        tmp = None
    except OutputError:
        raise  # already names its own file (the CSV written inside its sidecar's write)
    except OSError as exc:
        raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def write_with_sidecar(path: Path, emit, meta_text: str) -> Path:
    """A CSV and its sidecar, each atomically, so that an interrupt leaves the old pair as it
    was: the sidecar's temporary file is open while the CSV is written and renamed, and is
    renamed itself only after (a new CSV beside its old sidecar needs an interrupt in that
    last, small write)."""

    def emit_side(fh) -> None:
        atomic_write(path, emit)
        fh.write(meta_text.encode())

    atomic_write(meta_path(path), emit_side)
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write text atomically (see :func:`atomic_write`)."""
    return atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def sidecar_fits(csv_path: str | Path) -> bool:
    """Whether the folder takes the sidecar's longer name (file names are at most 255 bytes)."""
    p = Path(csv_path)
    try:
        limit = os.pathconf(p.parent if str(p.parent) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    return len(meta_path(p).name.encode()) <= limit


def meta_path(csv_path: str | Path) -> Path:
    """The sidecar of a trajectory CSV: ``OUT.csv`` -> ``OUT.csv.meta.json``."""
    p = Path(csv_path)
    return p.with_name(p.name + ".meta.json")


def _read_trajectory(p: Path) -> "Trajectory":
    import tomllib

    from .errors import PlanError
    from .task import parse_task

    suffix = p.suffix.lower()
    try:
        if suffix == ".csv":
            cols = read_csv(p)
            meta = json.loads(meta_path(p).read_text())
        elif suffix == ".json":
            doc = json.loads(p.read_text())
            cols = {k: np.array([np.nan if v is None else v for v in vals]) if vals and not isinstance(vals[0], str)
                    else np.array(vals) for k, vals in doc["data"].items()}
            meta = dict(doc["meta"], summary=doc["summary"])
        elif suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                cols = {k: z[k] for k in z.files if k not in ("meta_json", "summary_json")}
                meta = dict(json.loads(str(z["meta_json"])), summary=json.loads(str(z["summary_json"])))
        else:
            raise PlanError(f"{p}: unknown trajectory format {suffix!r}; use .csv, .json or .npz")
        task = parse_task(tomllib.loads(meta["task_toml"]), meta["task_source"])
        rad = np.deg2rad

        def stack(names):
            return np.stack([np.asarray(cols[n], dtype=float) for n in names], -1)

        arrays = dict(
            kind=np.asarray(cols["kind"]).astype(str), segment=np.asarray(cols["segment"]).astype(int),
            t_s=np.asarray(cols["t_s"], dtype=float), position_m=stack(["x_m", "y_m", "z_m"]),
            euler_rad=rad(stack(["phi_deg", "theta_deg", "psi_deg"])),
            link_rad=rad(stack([f"link{i}_deg" for i in range(1, 6)])),
            actuator_rad=rad(stack([f"act{i}_deg" for i in range(1, 6)])),
            corrected=np.asarray(cols["corrected"]).astype(int).astype(bool),
            ideal_m=stack(["ideal_x_m", "ideal_y_m", "ideal_z_m"]),
            correction_m=np.asarray(cols["correction_m"], dtype=float),
            turned_rad=rad(np.asarray(cols["turned_deg"], dtype=float)),
            path_distance_m=np.asarray(cols["path_distance_m"], dtype=float),
            tube_distance_m=np.asarray(cols["tube_distance_m"], dtype=float),
            orientation_error_rad=rad(np.asarray(cols["orientation_error_deg"], dtype=float)),
            states=np.array([int(SingularState.from_names(str(v))) for v in cols["singular_states"]], dtype=np.int64),
            pinocchio_position_error_m=np.asarray(cols["pinocchio_position_error_m"], dtype=float),
            pinocchio_orientation_error_rad=rad(np.asarray(cols["pinocchio_orientation_error_deg"], dtype=float)),
            sigma_min=np.asarray(cols["sigma_min"], dtype=float),
            clearance_m=np.asarray(cols["clearance_m"], dtype=float) if "clearance_m" in cols else None)
        if "motor1_rad" in cols:
            arrays["motor_rad"] = stack([f"motor{i}_rad" for i in range(1, 6)])
            arrays["controller_joint_rad"] = stack([f"joint{i}_rad" for i in range(1, 6)])
    except PlanError:
        raise
    except FileNotFoundError as exc:
        raise PlanError(f"{p}: cannot read {exc.filename}: no such file (a CSV needs its sidecar "
                        f"{meta_path(p).name}, written with it)") from None
    except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
        raise PlanError(f"{p}: not a trajectory written by irb6-plan ({type(exc).__name__}: {exc})") from None
    return Trajectory(task=task, summary=meta["summary"], **arrays)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory (or setpoint) CSV written by irb6-plan back into named columns.

    Raises ValueError, saying what is wrong (no header, a cut row, a cell that is not a number,
    no rows, times that are not finite or decrease), for anything else."""
    try:
        text = Path(path).read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text (byte {exc.start})") from None
    if not text or not text[0].strip():
        raise ValueError("no header line")
    names = text[0].split(",")
    if len(set(names)) != len(names) or not all(n and n.replace("_", "").isalnum() for n in names):
        raise ValueError(f"a malformed header: {show_value(text[0])}")
    rows = [r.split(",") for r in text[1:] if r]
    if not rows:
        raise ValueError("a header but no rows")
    for k, r in enumerate(rows):
        if len(r) != len(names):
            raise ValueError(f"row {k + 1} has {len(r)} fields, the header {len(names)} (a cut or damaged file?)")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        vals = [r[j] for r in rows]
        try:
            if name in ("kind", "singular_states"):
                out[name] = np.array(vals)
            elif name in ("index", "segment", "corrected"):
                out[name] = np.array(vals, dtype=int)
            else:
                out[name] = np.array(vals, dtype=float)
        except ValueError:
            bad = next(k for k, v in enumerate(vals) if not _parses(v, name))
            raise ValueError(f"column {show_value(name)}, row {bad + 1}: {show_value(vals[bad])} "
                             "is not a number") from None
    if "t_s" in out:
        t = out["t_s"]
        if not np.all(np.isfinite(t)):
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ValueError(f"column 't_s', row {k + 1}: {t[k]!r} is not a finite time")
        if np.any(np.diff(t) < 0):
            k = int(np.flatnonzero(np.diff(t) < 0)[0])
            raise ValueError(f"column 't_s': the time decreases at row {k + 2}")
    return out


def _parses(v: str, name: str) -> bool:
    try:
        int(v) if name in ("index", "segment", "corrected") else float(v)
    except ValueError:
        return False
    return True


def require_columns(cols: dict, names, what: str, finite=()) -> None:
    """ValueError unless ``cols`` has every column of ``names`` (and ``finite`` ones finite)."""
    missing = [n for n in names if n not in cols]
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise ValueError(f"the column {missing[0]!r}{more} of {what} is missing")
    for n in finite:
        v = cols[n]
        if v.dtype.kind == "f" and not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~np.isfinite(v))[0])
            raise ValueError(f"column {n!r}, row {k + 1}: {v[k]!r} is not finite")


def json_ready(obj):
    """``obj`` (a summary: dicts, lists, numbers) with non-finite floats as None and numpy
    scalars as Python numbers, so that its JSON is strict."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _f(x) -> float:
    return float(x) if np.isfinite(x) else float("nan")


def _robot_report(robot, link: np.ndarray) -> dict:
    """The arm, and for a robot with motor position limits the check of every fulcrum against
    them (like the joint limits; the planner keeps every fulcrum inside, so this is the margin):
    each motor's range over the trajectory and its limits [rad from the encoder index]."""
    out: dict = {"model": robot.name}
    if robot.motor_limits is None:
        return out
    from .actuators import motor_positions

    m = motor_positions(link, robot=robot)
    lo, hi = np.array(robot.motor_limits.lower), np.array(robot.motor_limits.upper)
    mn, mx = m.min(axis=0), m.max(axis=0)
    out["motors"] = [{"motor": i + 1, "min_rad": _f(mn[i]), "max_rad": _f(mx[i]), "lower_rad": float(lo[i]),
                      "upper_rad": float(hi[i]), "margin_rad": _f(min(mn[i] - lo[i], hi[i] - mx[i]))}
                     for i in range(5)]
    out["inside_motor_limits"] = bool(np.all(robot.motor_limits.contains(m)))
    return out


def _corrections(task, arrays: dict) -> list[dict]:
    """Every corrected fulcrum, the largest correction first (1-based CSV fulcrum numbers)."""
    limits = task.robot.limits
    rows = np.flatnonzero(arrays["corrected"])
    link = arrays["link_rad"]
    lo = np.broadcast_to(limits.lower_array, link.shape).copy()
    hi = np.broadcast_to(limits.upper_array, link.shape).copy()
    lo[:, 4], hi[:, 4] = limits.theta5_bounds(link[:, 3])  # a coupled Θ'5: its interval at Θ'4
    at_limit = (np.abs(link - lo) < 1e-9) | (np.abs(link - hi) < 1e-9)
    out = [{"index": int(j + 1), "kind": str(arrays["kind"][j]), "segment": int(arrays["segment"][j]),
            "t_s": _f(arrays["t_s"][j]), "moved_m": _f(arrays["correction_m"][j]),
            "turned_deg": _f(np.rad2deg(arrays["turned_rad"][j])),
            "joints_at_limit": [int(k) + 1 for k in np.flatnonzero(at_limit[j])]} for j in rows]
    return sorted(out, key=lambda c: -c["moved_m"])


def _events(arrays: dict) -> list[dict]:
    """States passed between neighbouring fulcrums: roll vertical, Θ'5 window jumps."""
    kind, link = arrays["kind"], arrays["link_rad"]
    events = []
    c4 = np.cos(link[:, 3])
    for j in np.flatnonzero(np.sign(c4[:-1]) * np.sign(c4[1:]) < 0):
        events.append({"state": "roll_vertical", "between": [int(j + 1), int(j + 2)],
                       "t_s": [_f(arrays["t_s"][j]), _f(arrays["t_s"][j + 1])]})
    main = np.flatnonzero(kind != KIND_AIFP)
    d5 = np.diff(link[main, 4])
    for k in np.flatnonzero(np.abs(d5) > np.pi):
        a, b = main[k], main[k + 1]
        events.append({
            "state": "theta5_window_jump",
            "between": [int(a + 1), int(b + 1)],
            "t_s": [_f(arrays["t_s"][a]), _f(arrays["t_s"][b])],
            "link5_deg": [_f(np.rad2deg(link[a, 4])), _f(np.rad2deg(link[b, 4]))],
            "act5_deg": [_f(np.rad2deg(arrays["actuator_rad"][a, 4])), _f(np.rad2deg(arrays["actuator_rad"][b, 4]))],
        })
    return events


SINGULAR_LISTED = 200
"""How many fulcrums at a singular state the summary lists (the count is always complete)."""


def build_summary(task, arrays: dict, mfps, divisions, choices, aifp_info, windows=(), window_alt=None) -> dict:
    """The run's summary: counts, errors, corrections, singular states and choices, Pinocchio."""
    kind = arrays["kind"]
    link = arrays["link_rad"]
    n = len(kind)
    counts = {k: int(np.sum(kind == k)) for k in (KIND_MFP, KIND_AFP, KIND_AIFP)}
    counts["total"] = n
    aifp = kind == KIND_AIFP
    mfp_index = {k: int(r) + 1 for k, r in enumerate(np.flatnonzero(kind == KIND_MFP))}
    singular_rows = np.flatnonzero(arrays["states"] != 0)
    at_states = []
    for j in singular_rows[:SINGULAR_LISTED]:
        at_states.append({"index": int(j + 1), "kind": str(kind[j]), "t_s": _f(arrays["t_s"][j]),
                          "states": SingularState.describe(int(arrays["states"][j])),
                          "link_deg": np.round(np.rad2deg(link[j]), 9).tolist()})
    sig = arrays["sigma_min"]
    from .pinocchio_model import DEFAULT_SIGMA_TOL

    verified = bool(np.isfinite(arrays["pinocchio_position_error_m"]).any())
    ori = arrays["orientation_error_rad"]
    corrections = _corrections(task, arrays)
    summary = {
        "task": task.source,
        "generation": task.generation.kind,
        "counts": counts,
        "DP_m": task.generation.dp_m,
        "DF_deg": task.generation.df_deg,
        "DF_deg_given": task.generation.df_deg_given,
        "DFW_deg": task.generation.dfw_deg,
        "window": task.generation.window,
        "duration_s": _f(arrays["t_s"][-1] - arrays["t_s"][0]),
        "max_path_distance_m": _f(np.max(arrays["path_distance_m"])),
        "max_tube_distance_m": _f(np.max(arrays["tube_distance_m"][aifp])) if aifp.any() else None,
        "max_orientation_error_deg": _f(np.rad2deg(np.max(ori[aifp]))) if aifp.any() else None,
        "max_orientation_error_index": int(np.flatnonzero(aifp)[np.argmax(ori[aifp])] + 1) if aifp.any() else None,
        "afp_divisions": divisions,
        "aifp_divisions": None if aifp_info is None else {
            "intervals": int(len(aifp_info["final_N"])),
            "initial_N_total": int(np.sum(aifp_info["initial_N"])),
            "final_N_total": int(np.sum(aifp_info["final_N"])),
            "raised_intervals": int(np.sum(aifp_info["final_N"] > aifp_info["initial_N"])),
            "max_N": int(np.max(aifp_info["final_N"])) if len(aifp_info["final_N"]) else 0,
        },
        "mfp_constraint": [
            {"fulcrum": m.number, "index": None, "residual_m": m.residual_m,
             "phi_change_deg": float(np.rad2deg(m.phi_change_rad))}
            for m in mfps
        ],
        "corrections_count": len(corrections),
        "max_correction_m": corrections[0]["moved_m"] if corrections else 0.0,
        "corrections": corrections,
        "window_crossings": [
            {"segment": w.segment, "t_s": list(w.t_s), "chosen": w.chosen, "by": w.by,
             "link5_jump_deg": list(w.link5_jump_deg), "stay_possible": w.stay_possible,
             "stay_reason": w.stay_reason} for w in windows],
        "window_alternative": window_alt,
        "robot": _robot_report(task.robot, link),
        "singular_events": _events(arrays),
        "singular_fulcrum_count": int(len(singular_rows)),
        "singular_fulcrums": at_states,
        "choices": [c.as_dict(mfp_index) for c in choices],
        "pinocchio": {
            "verified": verified,
            "max_position_error_m": _f(np.nanmax(arrays["pinocchio_position_error_m"])) if verified else float("nan"),
            "max_orientation_error_deg": (_f(np.rad2deg(np.nanmax(arrays["pinocchio_orientation_error_rad"])))
                                          if verified else float("nan")),
            "min_sigma": _f(np.nanmin(sig)) if np.isfinite(sig).any() else float("nan"),
            "min_sigma_index": int(np.nanargmin(sig) + 1) if np.isfinite(sig).any() else None,
            "jacobian_singular_count": int(np.sum(sig < DEFAULT_SIGMA_TOL)),
            "jacobian_singular_fulcrums": [int(j + 1) for j in np.flatnonzero(sig < DEFAULT_SIGMA_TOL)
                                           ][:SINGULAR_LISTED],
        },
    }
    mfp_rows = np.flatnonzero(kind == KIND_MFP)
    for m, row in zip(summary["mfp_constraint"], mfp_rows, strict=True):
        m["index"] = int(row + 1)
    return summary


def _jump_note(summary: dict) -> str:
    k = summary["max_orientation_error_index"]
    for e in summary["singular_events"]:
        if e["state"] == "theta5_window_jump" and e["between"][0] < k < e["between"][1]:
            return "; it lies in a Θ'5 window jump, where the roll turns a full circle"
    return ""


CORRECTIONS_SHOWN = 10
"""How many corrections the printed summary tabulates (the largest; the count is complete)."""


def format_corrections(summary: dict) -> list[str]:
    """The corrections as a short table, the largest first."""
    corr = summary["corrections"]
    lines = [f"corrections into the working space: {len(corr)}"
             + (f" (largest {summary['max_correction_m']:.4g} m)" if corr else "")]
    if corr:
        lines.append("  fulcrum  kind  segment  t [s]        moved [m]    turned [deg]  joints at a limit")
        for c in corr[:CORRECTIONS_SHOWN]:
            joints = ",".join(f"Θ'{j}" for j in c["joints_at_limit"]) or "-"
            lines.append(f"  {c['index']:>7}  {c['kind']:<4}  {c['segment']:>7}  {c['t_s']:<11.6f}  "
                         f"{c['moved_m']:<11.4e}  {c['turned_deg']:<12.4f}  {joints}")
        if len(corr) > CORRECTIONS_SHOWN:
            lines.append(f"  ... and {len(corr) - CORRECTIONS_SHOWN} more (all in the JSON summary)")
    return lines


def format_window(summary: dict) -> list[str]:
    """The Θ'5 window crossings, what was chosen and what the alternative would change."""
    lines = []
    for w in summary["window_crossings"]:
        what = {"jump": "the roll jumps a full circle (the paper's behaviour)",
                "stay": "the roll turns the other way round, inside the window"}[w["chosen"]]
        lines.append(f"Θ'5 window edge in segment {w['segment']} (t = {w['t_s'][0]:.4f}..{w['t_s'][1]:.4f} s): "
                     f"{w['chosen']} ({w['by']}): {what}")
    alt = summary["window_alternative"]
    if alt is not None:
        if alt["planned"]:
            lo, hi = alt["theta5_range_deg"]
            lines.append(f"  alternative: generation.window = '{alt['window']}' gives {alt['fulcrums']} fulcrums "
                         f"(this run {summary['counts']['total']}), Θ'5 in [{lo:.3f}, {hi:.3f}] deg")
        else:
            lines.append(f"  alternative generation.window = '{alt['window']}' cannot be planned: {alt['reason']}")
    return lines


def format_clearance(summary: dict) -> list[str]:
    """The workcell's clearances: the smallest at a fulcrum and where, the certified bound over
    the motion, the tool against the arm, and the collisions found (none without obstacles)."""
    c = summary.get("clearance")
    if not c:
        return []
    lines = [f"smallest clearance to an obstacle: {c['min_m']:.4g} m at fulcrum {c['min_index']} "
             f"(t = {c['min_t_s']:.6f} s, {c['min_pair'][0]} to '{c['min_pair'][1]}'); required > "
             f"{c['clearance_m']:g} m"]
    if c["motion_min_m"] is not None:
        lines.append(f"  between fulcrums (certified lower bound): {c['motion_min_m']:.4g} m, fulcrums "
                     f"{c['motion_min_between'][0]}..{c['motion_min_between'][1]} "
                     f"({c['evaluations']} configurations checked)")
    if c["tool_arm_min_m"] is not None:
        lines.append(f"  tool to the arm: {c['tool_arm_min_m']:.4g} m at fulcrum {c['tool_arm_min_index']} "
                     f"({c['tool_arm_min_pair'][1]})")
    for v in c["violations"][:CORRECTIONS_SHOWN]:
        pair = "not certified" if v["pair"] is None else f"{v['pair'][0]} to {v['pair'][1]}"
        lines.append(f"  collision ({v['where']}, fulcrums {v['rows'][0]}..{v['rows'][1]}, t ≈ {v['t_s']:.6f} s): "
                     f"{pair}, {v['distance_m']:.4g} m")
    return lines


def format_summary(summary: dict) -> str:
    """A human-readable summary, as the CLI prints it."""
    c = summary["counts"]
    pin = summary["pinocchio"]
    lines = [
        f"task: {summary['task']}  ({summary['generation']} generation)",
        f"fulcrums: {c['total']}  (MFP {c['MFP']}, AFP {c['AFP']}, AIFP {c['AIFP']}), "
        f"duration {summary['duration_s']:.6g} s",
        f"largest distance from the ideal path: {summary['max_path_distance_m']:.3e} m"
        f" (tube radius DP/2 = {summary['DP_m'] / 2:.3e} m)",
    ]
    if c["AIFP"]:
        lines += [
            f"largest AIFP distance from its chord: {summary['max_tube_distance_m']:.3e} m",
            f"largest AIFP orientation error: {summary['max_orientation_error_deg']:.4g} deg "
            f"(fulcrum {summary['max_orientation_error_index']}, against the orientation interpolated "
            f"between its fulcrums{_jump_note(summary)})",
        ]
    if summary["DF_deg"] != summary["DF_deg_given"]:
        lines.append(f"DF set to {summary['DF_deg']:g} deg (an orientation is nondefined; "
                     f"the file said {summary['DF_deg_given']:g})")
    for m in summary["mfp_constraint"]:
        if m["phi_change_deg"] != 0.0:
            lines.append(f"fulcrum {m['index']} (MFP): constraint residual {m['residual_m']:.3e} m, "
                         f"Φ adjusted by {m['phi_change_deg']:.6f} deg")
    lines += format_corrections(summary)
    lines += format_window(summary)
    for e in summary["singular_events"]:
        if e["state"] == "theta5_window_jump":
            lines.append(
                f"Θ'5 window jump between fulcrums {e['between'][0]} and {e['between'][1]} "
                f"(t = {e['t_s'][0]:.4f}..{e['t_s'][1]:.4f} s): Θ'5 {e['link5_deg'][0]:.3f} -> "
                f"{e['link5_deg'][1]:.3f} deg, Θa5 {e['act5_deg'][0]:.3f} -> {e['act5_deg'][1]:.3f} deg")
        else:
            lines.append(f"singular state {e['state']} passed between fulcrums "
                         f"{e['between'][0]} and {e['between'][1]} (t ≈ {e['t_s'][0]:.4f} s)")
    if summary["singular_fulcrum_count"]:
        lines.append(f"fulcrums at a singular state: {summary['singular_fulcrum_count']}")
        for f in summary["singular_fulcrums"][:5]:
            lines.append(f"  fulcrum {f['index']} ({f['kind']}, t = {f['t_s']:.6f} s): {'+'.join(f['states'])}, "
                         f"link coordinates {' '.join(f'{v:.4f}' for v in f['link_deg'])} deg")
    for ch in summary["choices"]:
        lines.append(f"choice at {ch['where']}: {ch['states']} -> alternative {ch['chosen']} ({ch['by']})")
    lines += format_clearance(summary)
    lines.append(
        f"Pinocchio check: largest difference {pin['max_position_error_m']:.2e} m, "
        f"{pin['max_orientation_error_deg']:.2e} deg; smallest Jacobian singular value "
        f"{pin['min_sigma']:.4g} at fulcrum {pin['min_sigma_index']}"
    )
    return "\n".join(lines)
