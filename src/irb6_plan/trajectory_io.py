"""Writing and reading trajectory files: the CSV (with its ``OUT.csv.meta.json`` sidecar), JSON
and NPZ formats, the one reader :func:`read_trajectory_file` (behind :meth:`Trajectory.read`,
which builds the record from what it reads: this module does not import the record), and the
atomic writes every output of the package goes through. The columns are
:mod:`irb6_plan.trajectory_columns`' declaration; the CSV's bulk text is
:mod:`irb6_plan.formatting`'s.

Outputs are written to a temporary file in the target folder and renamed, so a failed or
interrupted run leaves no partial file (:func:`atomic_write`: short temporary names, the umask
respected as ``open()`` would, an existing file's mode kept).
"""

from __future__ import annotations

import json
import os
import secrets
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import PlanError, show_value
from .guards import MAX_SIDECAR_BYTES, read_regular
from .summary import FORMAT_VERSION, Summary, summary_from_json
from .task import LENGTH_LIMIT_M, Task, parse_task
from .trajectory_columns import cell_type, degree_columns, names_of, record_arrays

__all__ = ["COORDINATE_COLUMNS", "OutputError", "SETPOINTS_FORMAT", "TrajectoryFile", "atomic_write", "read_sidecar",
           "atomic_write_text", "check_writable", "json_ready", "meta_path", "read_csv", "read_trajectory_file",
           "require_columns", "require_coordinates", "sidecar_fits", "write_with_sidecar"]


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


def read_sidecar(side: str | Path):
    """A sidecar's JSON, parsed: read as a regular file of at most
    :data:`~irb6_plan.guards.MAX_SIDECAR_BYTES` (a FIFO or a device is refused, a ValueError,
    as is text that is not UTF-8 JSON; OS errors are the OS's)."""
    return json.loads(read_regular(side, MAX_SIDECAR_BYTES, "sidecar").decode("utf-8"))


def meta_path(csv_path: str | Path) -> Path:
    """The sidecar of a trajectory CSV: ``OUT.csv`` -> ``OUT.csv.meta.json``."""
    p = Path(csv_path)
    return p.with_name(p.name + ".meta.json")


@dataclass(frozen=True)
class TrajectoryFile:
    """What a trajectory file holds, read (:func:`read_trajectory_file`): its task (from the TOML
    text, with its source), its :class:`~irb6_plan.summary.Summary`, the record's fields
    (``arrays``: field name -> array in radians, metres, ..., :func:`~irb6_plan.trajectory_columns.record_arrays`;
    :class:`~irb6_plan.trajectory.Trajectory` is built from them) and the file's own columns
    (``columns``: name -> array in the file's units, the degree columns as floats)."""

    task: Task
    summary: Summary
    arrays: dict
    columns: dict


def read_trajectory_file(path: str | Path, *, meta: dict | None = None) -> TrajectoryFile:
    """The contents of a trajectory file written by ``Trajectory.write`` (CSV with its sidecar,
    JSON or NPZ): the same arrays (to the last bit of the files' %.17g degrees), the task and the
    summary (:func:`~irb6_plan.summary.summary_from_json`: strictly for a file of this format
    version, loosely for an older one, release 0.2.0's say, or a newer one). Anything else is a
    PlanError saying why. ``meta``: a CSV's sidecar, already parsed by the caller (so that it is
    read once). :func:`irb6_plan.trajectory.read_trajectory` builds the record from it."""
    p = Path(path)
    try:
        cols, meta = _file_columns(p, meta)
        _refuse_setpoints(p, meta)
        task = parse_task(tomllib.loads(meta["task_toml"]), meta.get("task_source", str(p)))
        # this version's summary strictly (a key too many or too few is damage); an older or a
        # newer one loosely (irb6_plan.summary: missing keys defaulted, unknown ones ignored)
        summary = summary_from_json(meta["summary"], loose=meta.get("format_version", 0) != FORMAT_VERSION,
                                    robot=task.robot.name)
        arrays = record_arrays(cols)
        degrees = set(degree_columns())
        cols = {k: np.asarray(v, dtype=float) if k in degrees else v for k, v in cols.items()}
    except PlanError:
        raise
    except FileNotFoundError as exc:
        raise PlanError(f"{p}: cannot read {exc.filename}: no such file (a CSV needs its sidecar "
                        f"{meta_path(p).name}, written with it)") from None
    except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
        raise PlanError(f"{p}: not a trajectory written by irb6-plan ({type(exc).__name__}: {exc})") from None
    return TrajectoryFile(task, summary, arrays, cols)


def _file_columns(p: Path, meta: dict | None) -> tuple[dict, dict]:
    """A trajectory file's columns (name -> array) and its metadata (the sidecar's, or the
    JSON's or NPZ's own, with the summary under ``summary``), by suffix."""
    suffix = p.suffix.lower()
    if suffix == ".csv":
        cols = read_csv(p)
        if meta is None:
            meta = read_sidecar(meta_path(p))
    elif suffix == ".json":
        doc = json.loads(p.read_text())
        if isinstance(doc, dict) and "joint_names" in doc and "points" in doc and "meta" not in doc:
            _refuse_setpoints(p, {"format": SETPOINTS_FORMAT})
        cols = {k: np.array([np.nan if v is None else v for v in vals]) if vals and not isinstance(vals[0], str)
                else np.array(vals) for k, vals in doc["data"].items()}
        meta = dict(doc["meta"], summary=doc["summary"])
    elif suffix == ".npz":
        with np.load(p, allow_pickle=False) as z:
            cols = {k: z[k] for k in z.files if k not in ("meta_json", "summary_json")}
            meta = dict(json.loads(str(z["meta_json"])), summary=json.loads(str(z["summary_json"])))
    else:
        raise PlanError(f"{p}: unknown trajectory format {suffix!r}; use .csv, .json or .npz")
    return cols, meta


SETPOINTS_FORMAT = "irb6_plan setpoints"
"""The ``format`` of a setpoint file's metadata (``irb6-plan servo``; a trajectory's is
``"irb6_plan trajectory"``)."""


def _refuse_setpoints(path: Path, meta) -> None:
    """A PlanError saying what a setpoint file is and how to read it, if ``meta`` is one's."""
    if isinstance(meta, dict) and meta.get("format") == SETPOINTS_FORMAT:
        how = ("read it (with its sidecar) with irb6_plan.setpoints_io.read_setpoints; irb6-plan view and plot "
               "show it" if path.suffix.lower() == ".csv" else
               "it is a ROS 2 JointTrajectory: read it with json (the setpoint CSV is what view and plot show)")
        raise PlanError(f"{path}: this is a setpoint file written by irb6-plan servo, not a trajectory; {how}")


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
            cells = cell_type(name)
            if cells == "text":
                out[name] = np.array(vals)
            elif cells == "int":
                out[name] = np.array(vals, dtype=int)
            else:
                out[name] = np.array(vals, dtype=float)
        except ValueError:
            bad = next(k for k, v in enumerate(vals) if not _parses(v, name))
            raise ValueError(f"column {show_value(name)}, row {bad + 1}: {show_value(vals[bad])} "
                             "is not a number") from None
    (time,) = names_of("t_s")  # the time column (a setpoint CSV's too)
    if time in out:
        t = out[time]
        if not np.all(np.isfinite(t)):
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ValueError(f"column {time!r}, row {k + 1}: {t[k]!r} is not a finite time")
        if np.any(np.diff(t) < 0):
            k = int(np.flatnonzero(np.diff(t) < 0)[0])
            raise ValueError(f"column {time!r}: the time decreases at row {k + 2}")
    return out


def _parses(v: str, name: str) -> bool:
    try:
        int(v) if cell_type(name) == "int" else float(v)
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


COORDINATE_COLUMNS = tuple(names_of("t_s") + names_of("position_m") + names_of("link_rad"))
"""The columns a trajectory or setpoint CSV needs finite for view and plot: time, tool point, Θ'."""


def require_coordinates(cols: dict, names, what: str) -> None:
    """:func:`require_columns` with :data:`COORDINATE_COLUMNS` finite, and the tool point within
    the task files' length bound (``task.LENGTH_LIMIT_M``): ValueError saying which fails."""
    require_columns(cols, names, what, finite=COORDINATE_COLUMNS)
    for name in names_of("position_m"):
        if float(abs(cols[name]).max()) > LENGTH_LIMIT_M:
            raise ValueError(f"column {name!r} holds a position beyond ±{LENGTH_LIMIT_M:g} m")


def json_ready(obj):
    """``obj`` (a record's ``dataclasses.asdict``: dicts, lists, tuples, numbers) with
    non-finite floats as None and numpy scalars as Python numbers, so that its JSON is strict."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


