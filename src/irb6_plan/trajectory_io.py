"""Writing and reading trajectory files: the CSV (with its ``OUT.csv.meta.json`` sidecar), JSON
and NPZ formats (:func:`write_trajectory`, :func:`read_trajectory`, the one reader
:func:`read_trajectory_file` behind it), the metadata's keys (:class:`MetaKey`, the setpoint
files' too), and the atomic writes every output of the package goes through. The columns are
:mod:`irb6_plan.trajectory_columns`' declaration; the CSV's bulk text is
:mod:`irb6_plan.formatting`'s. The record, :class:`~irb6_plan.trajectory.Trajectory`, knows
nothing of its files.

Outputs are written to a temporary file in the target folder and renamed, so a failed or
interrupted run leaves no partial file (:func:`atomic_write`: short temporary names, the umask
respected as ``open()`` would, an existing file's mode kept); an output never follows a
symbolic link nor writes through a FIFO, a device or a socket: those are refused
(:func:`refuse_link_or_special`). A CSV and its sidecar are written as a pair, the sidecar
carrying the CSV's digest (:data:`PAIR_KEY`), which the readers check (:func:`check_pair`).
Every file is read within a bound (:data:`~irb6_plan.guards.MAX_TABLE_BYTES`,
:data:`~irb6_plan.guards.MAX_SIDECAR_BYTES`) and every table read, whatever its format, is
validated by one function (:func:`check_table`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import secrets
import signal
import stat
import tomllib
import zipfile
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .actuators import controller_arrays
from .errors import STOP_SIGNAL_NAMES, PlanError, ResourceError, escape, show_value
from .formatting import write_csv_columns
from .guards import (
    JSON_BYTES_PER_FULCRUM,
    MAX_SIDECAR_BYTES,
    MAX_TABLE_BYTES,
    check_memory,
    file_kind,
    format_bytes,
    read_regular,
)
from .summary import FORMAT_VERSION, KIND_AFP, KIND_AIFP, KIND_MFP, Summary, summary_from_json
from .task import LENGTH_LIMIT_M, Task
from .task_io import parse_task, task_to_toml
from .trajectory import Trajectory
from .trajectory_columns import TRAJECTORY_COLUMNS, cell_type, degree_columns, names_of, record_arrays

FULCRUM_KINDS = (KIND_MFP, KIND_AFP, KIND_AIFP)
"""The values of a trajectory file's ``kind`` column."""

__all__ = ["COORDINATE_COLUMNS", "CSV_ROWS_PER_BLOCK", "FULCRUM_KINDS", "NPZ_MEMBERS_MAX", "MetaKey", "OutputError",
           "PAIR_KEY", "SETPOINTS_FORMAT", "TRAJECTORY_FORMAT", "TrajectoryFile", "atomic_write", "atomic_write_text",
           "check_pair", "check_table", "check_writable", "json_ready", "meta_path", "parse_csv", "read_csv",
           "read_sidecar", "read_trajectory", "read_trajectory_file", "refuse_link_or_special", "require_columns",
           "require_coordinates", "sidecar_fits", "task_from_meta", "task_meta", "trajectory_csv_text",
           "trajectory_json_text", "trajectory_meta", "write_task", "write_trajectory", "write_with_sidecar"]

TRAJECTORY_FORMAT = "irb6_plan trajectory"
"""The ``format`` of a trajectory file's metadata (``irb6-plan plan``)."""
SETPOINTS_FORMAT = "irb6_plan setpoints"
"""The ``format`` of a setpoint file's metadata (``irb6-plan servo``)."""


class MetaKey:
    """The keys of a file's metadata (a CSV's sidecar, a trajectory JSON's ``meta``, an NPZ's
    ``meta_json``) and of the containers that hold it, each named once: every writer and reader
    of the trajectory and setpoint files uses these."""

    FORMAT = "format"
    """:data:`TRAJECTORY_FORMAT` or :data:`SETPOINTS_FORMAT`."""
    FORMAT_VERSION = "format_version"
    """The trajectory format's version (:data:`irb6_plan.summary.FORMAT_VERSION`)."""
    TASK_SOURCE = "task_source"
    """The task file's path, as the task records it."""
    TASK_TOML = "task_toml"
    """The task as TOML text (:func:`irb6_plan.task.task_to_toml`)."""
    DP = "DP_m"
    """The task's DP [m]."""
    DF = "DF_deg"
    """DF [deg] as planned."""
    TOOL = "tool"
    """The tool: ``{L6: l6 [m], LAMBDA6: λ6 [m]}``."""
    L6 = "l6_m"
    LAMBDA6 = "lambda6_m"
    SUMMARY = "summary"
    """The summary, ``dataclasses.asdict`` of its record (:func:`json_ready`)."""
    LIMITS = "limits"
    """A setpoint file's motion limits [deg, s] (``dataclasses.asdict``)."""
    PERIOD = "period_s"
    """A setpoint file's servo period [s]."""
    JSON_COLUMNS, JSON_DATA, JSON_META = "columns", "data", "meta"
    """A trajectory JSON's members beside :data:`SUMMARY`: the column names, column -> values, the metadata."""
    NPZ_META, NPZ_SUMMARY = "meta_json", "summary_json"
    """A trajectory NPZ's members beside its columns: the metadata and the summary, as JSON text."""


def task_meta(task: Task) -> dict:
    """The metadata's task: its source and its TOML text (:data:`MetaKey.TASK_SOURCE`, :data:`MetaKey.TASK_TOML`)."""
    return {MetaKey.TASK_SOURCE: task.source, MetaKey.TASK_TOML: task_to_toml(task)}


def task_from_meta(meta: dict, source: str | None = None) -> Task:
    """The task a file's metadata carries (:func:`task_meta`), its source the metadata's (else
    ``source``; None: the metadata must have one, a KeyError). ValueError if its TOML text is
    not text; the task's own errors are PlanErrors."""
    toml = meta.get(MetaKey.TASK_TOML)
    if not isinstance(toml, str):
        raise ValueError(f"its {MetaKey.TASK_TOML} is {show_value(toml)}, not the task file's text")
    given = meta[MetaKey.TASK_SOURCE] if source is None else meta.get(MetaKey.TASK_SOURCE, source)
    return parse_task(tomllib.loads(toml), given)


class OutputError(OSError):
    """Writing an output failed; ``filename`` is the user's path, never the temporary name."""


def refuse_link_or_special(path: str | Path) -> None:
    """The rule of every output: it never follows a symbolic link nor writes through a special
    file. A PlanError (exit 2) naming ``path`` if it is a link (whatever it points at: a file,
    ``/dev/stdout``, nothing) or a FIFO, a device or a socket; nothing is written then. A new
    name, a regular file or a folder (which the write refuses, an OS error) pass."""
    p = Path(path)
    try:
        st = os.lstat(p)
    except OSError:  # a new file (or a folder the OS refuses: the write says so)
        return
    shown = escape(p, 4096)
    if stat.S_ISLNK(st.st_mode):
        try:
            to = escape(os.readlink(p), 4096)
        except OSError:  # pragma: no cover - removed meanwhile
            to = "?"
        raise PlanError(f"output {shown}: is a symbolic link (to {to}); an output never writes through a link "
                        "(nor replaces one): nothing was written; give the file's own path, or remove the link")
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise PlanError(f"output {shown}: is {file_kind(st.st_mode)}, not a regular file; an output is only "
                        "written to a regular file (never through a FIFO, a device or a socket): nothing was written; "
                        "give a file name")


def check_writable(path: str | Path) -> None:
    """Fail now if ``path`` cannot be written: a link or a special file (a PlanError,
    :func:`refuse_link_or_special`), or its folder refuses a new file (read-only, permission),
    or it is a folder (:class:`OutputError`, with the OS's reason). Nothing is left behind."""
    p = Path(path)
    refuse_link_or_special(p)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(21, "is a folder, not a file", str(path))
    made: list[Path] = []
    try:
        with _signals_held():
            fd, _ = _new_temporary(folder, 0o600, made)
            os.close(fd)
    except OSError as exc:
        raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
    finally:
        for probe in made:
            try:
                os.unlink(probe)
            except OSError:
                pass


_held = [0]
"""How deep the writers are in :func:`_signals_held` blocks (0: not holding)."""
_deferred: list[BaseException] = []
"""The interrupt a signal handler deferred (:func:`defer_signal`) while the writers held the signals."""


def defer_signal(exc: BaseException) -> bool:
    """For a signal handler (the command line's): while a writer holds the signals, keep
    ``exc`` (KeyboardInterrupt, a termination) to be raised when it lets go, and say True;
    otherwise False (raise it now). Python runs handlers in the main thread whatever thread
    the signal came to, so a signal mask alone cannot keep one out of a block."""
    if _held[0]:
        _deferred.append(exc)
        return True
    return False


@contextmanager
def _signals_held():
    """The termination signals (:data:`~irb6_plan.errors.STOP_SIGNAL_NAMES`) held back while
    the block runs, acted on when it ends: masked in this thread, and an interrupt that a
    cooperating handler defers (:func:`defer_signal`) raised at the end, so that the renames
    of a pair are done both or neither and no temporary file's name is lost (a no-op mask
    where the platform has none)."""
    held = {getattr(signal, n) for n in STOP_SIGNAL_NAMES if hasattr(signal, n)}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, ValueError, OSError):  # pragma: no cover - no pthread_sigmask
        old = None
    _held[0] += 1
    try:
        yield
    finally:
        _held[0] -= 1  # first: a handler may raise as soon as the mask is lifted
        exc = _deferred.pop() if not _held[0] and _deferred else None
        if exc is not None:
            _deferred.clear()
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if exc is not None:
            raise exc


def _new_temporary(folder: Path, mode: int, names: list | None = None) -> tuple[int, Path]:
    """A new file ``.irb6-XXXXXXXX.tmp`` in ``folder`` (short: a 255-character output name
    works), opened for writing: (descriptor, name). Its name is added to ``names`` before the
    file is made (and taken off again if the name was taken), so that whatever interrupts
    the call, the caller's clean-up knows every file it made."""
    names = [] if names is None else names
    for _ in range(100):
        name = folder / f".irb6-{secrets.token_hex(4)}.tmp"
        names.append(name)
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode), name
        except FileExistsError:
            names.pop()
            continue
    raise FileExistsError(17, "no free temporary name", str(folder))  # pragma: no cover


def _kept_mode(path: Path) -> int | None:
    """The mode of the regular file ``path`` replaced (kept by its new content), or None."""
    try:
        st = os.lstat(path)
    except OSError:
        return None
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else None


def _write_all(outputs) -> None:
    """Write each ``(path, emit)`` of ``outputs`` (``emit(binary file)``) to a temporary file
    beside its path, in order, then rename them all into place, with the signals held, so that
    an interrupt or a failure leaves every old file as it was and no temporary file behind."""
    temps: list[Path] = []  # the temporary files made and not yet renamed, in the order of outputs
    try:
        for path, _ in outputs:
            refuse_link_or_special(path)
        for path, emit in outputs:
            folder = path.parent if str(path.parent) else Path(".")
            mode = _kept_mode(path)
            try:
                with _signals_held():
                    fd, _ = _new_temporary(folder, 0o666, temps)  # the umask applies, as open() does
                with os.fdopen(fd, "wb") as fh:
                    if mode is not None:
                        os.fchmod(fh.fileno(), mode)
                    emit(fh)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OutputError:
                raise
            except OSError as exc:
                raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
        with _signals_held():
            for path, _ in outputs:
                try:
                    os.replace(temps[0], path)  # a link made meanwhile is replaced itself, never followed
                except OSError as exc:
                    raise OutputError(exc.errno, exc.strerror or str(exc), str(path)) from None
                temps.pop(0)
    finally:
        for tmp in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def atomic_write(path: Path, emit) -> Path:
    """Call ``emit(binary file)`` on a temporary file beside ``path``, then rename it into
    place; on any failure (or an interrupt) the temporary file is removed and nothing appears.

    The temporary name is short (``.irb6-XXXXXXXX.tmp``, so a 255-character output name works);
    a new file gets mode 0o666 less the umask, as ``open()`` gives; an existing file keeps its
    mode. A symbolic link, a FIFO, a device or a socket at ``path`` is refused, a PlanError
    (:func:`refuse_link_or_special`). OS errors are :class:`OutputError` naming ``path``."""
    path = Path(path)
    _write_all([(path, emit)])
    return path


PAIR_KEY = "csv_digest"
"""The sidecar's key that binds it to its file (a CSV, or setpoints' JSON or bag; the key's
name is older than those): ``{"sha256": the file's bytes' SHA-256 (hex), "rows": its data
rows (a CSV's lines after the header; the setpoints of a JSON or bag)}``, computed while the
file is written. A reader refuses a pair whose
CSV does not have that digest (a cut CSV, or a CSV and a sidecar of two runs). Sidecars
written before it was introduced have no such key: their pairs are read unchecked."""


DIGEST_THREAD_BYTES = 4 << 20
"""Bytes a file written with a sidecar has reached when its SHA-256 moves to a thread of its own
(hashlib releases the GIL on large buffers): each block is hashed while the next is formatted
and written. A smaller file is hashed as it is written (a thread's start would cost more)."""
DIGEST_PENDING = 4
"""Blocks handed to the hashing thread and not yet hashed, at most (the writer waits)."""
WRITEBACK_BYTES = 16 << 20
"""Bytes written with a sidecar after which, each time, the file's data written so far is sent
to the device on a thread of its own (``os.fdatasync``, the GIL released), while the next rows
are formatted and hashed: the closing ``fsync`` then waits only for the last of them."""


class _Digesting:
    """A binary file that also takes the SHA-256 (and, with ``count_lines``, the line count) of
    what is written to it; from :data:`DIGEST_THREAD_BYTES` on, ``bytes`` blocks are hashed on
    a thread, in order (:meth:`hexdigest` waits for them). Use it as a context manager, so that
    the thread ends whatever the writer raises."""

    def __init__(self, fh, count_lines: bool = True) -> None:
        self._fh, self.sha, self.lines, self._count = fh, hashlib.sha256(), 0, count_lines
        self._written, self._pool, self._pending = 0, None, deque()
        self._synced, self._syncer, self._sync = 0, None, None

    def write(self, data) -> int:
        self._written += len(data)
        if self._pool is None and self._written >= DIGEST_THREAD_BYTES and isinstance(data, bytes):
            # stdlib, 12-31 ms to import (threading, queue): only a file this large needs it
            from concurrent.futures import ThreadPoolExecutor  # 12-31 ms: see the comment above

            self._pool = ThreadPoolExecutor(1)  # one worker: the blocks are hashed in order
        if self._pool is not None and isinstance(data, bytes):  # immutable: safe to hash later
            self._pending.append(self._pool.submit(self.sha.update, data))
            if len(self._pending) > DIGEST_PENDING:
                self._pending.popleft().result()
        else:
            self._drain()
            self.sha.update(data)
        if self._count:
            self.lines += bytes(data).count(b"\n")
        n = self._fh.write(data)
        if self._written - self._synced >= WRITEBACK_BYTES:
            self._write_back()
        return n

    def _write_back(self) -> None:
        """Send what is written so far to the device on the syncing thread (:data:`WRITEBACK_BYTES`),
        unless the last one is still under way; an error of the last one is raised here."""
        if self._sync is not None:
            if not self._sync.done():
                return
            self._sync.result()  # its OSError, once: the closing fsync might not see it again
        fdatasync = getattr(os, "fdatasync", None)
        try:
            fd = self._fh.fileno() if fdatasync is not None else None
        except (OSError, ValueError, AttributeError):  # a file in memory: nothing to sync
            fd = None
        self._synced = self._written if fd is not None else float("inf")
        if fd is None:
            return
        if self._syncer is None:
            from concurrent.futures import ThreadPoolExecutor  # stdlib, 12-31 ms: only a file this large needs it

            self._syncer = ThreadPoolExecutor(1)
        self._fh.flush()
        self._sync = self._syncer.submit(fdatasync, fd)

    def _drain(self) -> None:
        while self._pending:
            self._pending.popleft().result()

    def hexdigest(self) -> str:
        """The SHA-256 (hex) of everything written, once every block is hashed (and the data
        sent to the device so far is there: an OSError of that is raised)."""
        self._drain()
        if self._sync is not None:
            self._sync.result()
        return self.sha.hexdigest()

    def __enter__(self) -> _Digesting:
        return self

    def __exit__(self, *exc) -> None:
        # Before the file is closed, the syncing thread first (no fdatasync of a closed fd, even
        # where a second interrupt ends the wait for the hashing thread), each in its own finally.
        try:
            if self._syncer is not None:
                self._syncer.shutdown(wait=True, cancel_futures=True)
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)


def write_with_sidecar(path: Path, emit, meta: dict, rows: int | None = None) -> Path:
    """A CSV (``emit(binary file)``) and its sidecar (``meta`` as JSON, with :data:`PAIR_KEY`:
    the CSV's digest, taken while it is written), atomically as a pair: both are written to
    temporary files, then both renamed, with the signals held; an interrupt or a failure
    leaves the old pair as it was. Two runs writing one name at once can still leave one's
    CSV beside the other's sidecar: the digest makes a reader refuse that pair. ``rows``: the
    file's data rows where the writer knows them (a CSV's table, or the setpoints of a file
    that is no CSV); default: the CSV's lines after its header, counted as it is written."""
    path = Path(path)
    digest: dict = {}

    def emit_csv(fh) -> None:
        with _Digesting(fh, count_lines=rows is None) as out:
            emit(out)
            digest.update(sha256=out.hexdigest(), rows=max(out.lines - 1, 0) if rows is None else int(rows))

    def emit_side(fh) -> None:
        fh.write((json.dumps({**meta, PAIR_KEY: digest}, indent=1, allow_nan=False) + "\n").encode())

    _write_all([(path, emit_csv), (meta_path(path), emit_side)])
    return path


def check_pair(csv_path: str | Path, raw: bytes, meta) -> None:
    """PlanError naming both files unless the CSV's bytes ``raw`` are those its sidecar's
    ``meta`` was written with (:data:`PAIR_KEY`); a sidecar without the key (an older file's)
    is not checked."""
    record = meta.get(PAIR_KEY) if isinstance(meta, dict) else None
    if record is None:
        return
    csv, side = escape(csv_path, 4096), escape(meta_path(csv_path).name, 4096)
    if not (isinstance(record, dict) and isinstance(record.get("sha256"), str)
            and isinstance(record.get("rows"), int)):
        raise PlanError(f"{csv}: its sidecar {side} has a damaged {PAIR_KEY!r}: {show_value(record)}")
    sha = hashlib.sha256(raw).hexdigest()
    if sha != record["sha256"]:
        lines = max(raw.count(b"\n") - 1, 0)
        rows = f"{lines} rows " if Path(csv_path).suffix.lower() == ".csv" else ""
        raise PlanError(f"{csv}: does not match its sidecar {side}, which was written with a file of "
                        f"{record['rows']} rows (sha256 {escape(record['sha256'], 16)}…); this one has {rows}"
                        f"(sha256 {sha[:16]}…): a cut file, or a file and a sidecar of two runs; plan again")


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write text atomically (see :func:`atomic_write`)."""
    return atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def write_task(task: Task, path: str | Path) -> Path:
    """Write ``task`` as a task file (:func:`~irb6_plan.task_io.task_to_toml`, what ``load_task``
    reads back) atomically at ``path``; returns the path. It lives beside the atomic writer
    (task_io, which this module imports, cannot import it back)."""
    return atomic_write_text(path, task_to_toml(task))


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
    as is text that is not UTF-8 JSON, or nested too deeply; OS errors are the OS's)."""
    return _json(read_regular(side, MAX_SIDECAR_BYTES, "sidecar"))


def _json(raw: bytes):
    """Parsed JSON text; a ValueError for anything else (not UTF-8, nested too deeply)."""
    try:
        return json.loads(raw.decode("utf-8"))
    except RecursionError:
        raise ValueError("JSON nested too deeply") from None


def meta_path(csv_path: str | Path) -> Path:
    """The sidecar of a trajectory CSV: ``OUT.csv`` -> ``OUT.csv.meta.json``."""
    p = Path(csv_path)
    return p.with_name(p.name + ".meta.json")


CSV_ROWS_PER_BLOCK = 4096
"""Rows the trajectory CSV formats at a time (a 10⁶-fulcrum file needs no more memory than its columns)."""
TRAJECTORY_SUFFIXES = (".csv", ".json", ".npz")
"""The trajectory files' formats, by suffix."""


def trajectory_meta(traj: Trajectory) -> dict:
    """What a reader needs besides the rows (:class:`MetaKey`): the format and its version
    (:data:`irb6_plan.summary.FORMAT_VERSION`), the task (as TOML text, and its source), DP [m],
    DF [deg] as planned, the tool [m] and the summary (``dataclasses.asdict`` of the record,
    non-finite floats as null). CSV files carry it in a sidecar ``OUT.csv.meta.json``; JSON
    and NPZ files inside."""
    t = traj.task
    return {MetaKey.FORMAT: TRAJECTORY_FORMAT, MetaKey.FORMAT_VERSION: FORMAT_VERSION, **task_meta(t),
            MetaKey.DP: t.generation.dp_m, MetaKey.DF: t.effective_df_deg,
            MetaKey.TOOL: {MetaKey.L6: t.tool.l6, MetaKey.LAMBDA6: t.tool.lambda6},
            MetaKey.SUMMARY: json_ready(dataclasses.asdict(traj.summary))}


def _write_trajectory_csv(traj: Trajectory, fh) -> None:
    """The trajectory's CSV into a binary file, :data:`CSV_ROWS_PER_BLOCK` rows at a time, each
    block formatted in bulk (:func:`irb6_plan.formatting.write_csv_columns`; floats as %.17g:
    exact and byte-identical run to run)."""
    write_csv_columns(fh, traj.columns(), CSV_ROWS_PER_BLOCK)


def trajectory_csv_text(traj: Trajectory) -> str:
    """The trajectory's CSV text (the rows :func:`write_trajectory` writes to a ``.csv``)."""
    buf = io.BytesIO()
    _write_trajectory_csv(traj, buf)
    return buf.getvalue().decode()


def trajectory_json_text(traj: Trajectory) -> str:
    """The trajectory's JSON: ``{"columns": [...], "data": {column: [values]}, "summary": {...},
    "meta": {...}}`` (:class:`MetaKey`; non-finite floats as null)."""
    cols = traj.columns()
    data = {k: (np.where(np.isfinite(v), v, None).tolist() if v.dtype.kind == "f" else v.tolist())
            for k, v in cols.items()}
    meta = trajectory_meta(traj)
    return json.dumps({MetaKey.JSON_COLUMNS: list(cols), MetaKey.JSON_DATA: data,
                       MetaKey.SUMMARY: meta.pop(MetaKey.SUMMARY), MetaKey.JSON_META: meta},
                      indent=1, allow_nan=False) + "\n"


def _write_trajectory_npz(traj: Trajectory, fh) -> None:
    """The trajectory's NPZ into a binary file: its columns, the metadata and the summary as JSON text."""
    meta = trajectory_meta(traj)
    np.savez(fh, **{MetaKey.NPZ_SUMMARY: np.array(json.dumps(meta.pop(MetaKey.SUMMARY), allow_nan=False)),
                    MetaKey.NPZ_META: np.array(json.dumps(meta, allow_nan=False))}, **traj.columns())


def write_trajectory(traj: Trajectory, path: str | Path) -> Path:
    """Write ``traj`` by suffix: ``.csv`` (with its sidecar ``OUT.csv.meta.json``, written as a
    pair: :func:`write_with_sidecar`; the CSV alone where the folder's names leave no room for
    the sidecar's: :func:`sidecar_fits`), ``.json`` or ``.npz``; atomically (temporary +
    rename). ValueError for another suffix; :func:`read_trajectory` reads each back."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in TRAJECTORY_SUFFIXES:
        raise ValueError(f"output {p}: unknown format {suffix!r}; use .csv, .json or .npz")
    if suffix == ".json":
        check_memory(len(traj), "the JSON writer holds every column as Python lists", str(p),
                     per_fulcrum=JSON_BYTES_PER_FULCRUM)
        return atomic_write(p, lambda fh: fh.write(trajectory_json_text(traj).encode()))
    if suffix == ".npz":
        return atomic_write(p, lambda fh: _write_trajectory_npz(traj, fh))
    if not sidecar_fits(p):  # the name leaves no room: the CSV alone (the CLI says so)
        return atomic_write(p, lambda fh: _write_trajectory_csv(traj, fh))
    return write_with_sidecar(p, lambda fh: _write_trajectory_csv(traj, fh), trajectory_meta(traj), rows=len(traj))


@dataclass(frozen=True)
class TrajectoryFile:
    """What a trajectory file holds, read (:func:`read_trajectory_file`; :func:`read_trajectory`
    builds the record from it): its task (from the TOML
    text, with its source), its :class:`~irb6_plan.summary.Summary`, the record's fields
    (``arrays``: field name -> array in radians, metres, ..., :func:`~irb6_plan.trajectory_columns.record_arrays`;
    :class:`~irb6_plan.trajectory.Trajectory` is built from them) and the file's own columns
    (``columns``: name -> array in the file's units, the degree columns as floats)."""

    task: Task
    summary: Summary
    arrays: dict
    columns: dict


_READ_ERRORS = (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError, EOFError, RecursionError,
                zipfile.BadZipFile, NotImplementedError)
"""What reading a damaged file can raise (in numpy, zipfile, tomllib and json too; zipfile raises
NotImplementedError for a member whose header names an unknown compression method): each
becomes a PlanError naming the file (MemoryError a ResourceError)."""


def read_trajectory_file(path: str | Path, *, meta: dict | None = None) -> TrajectoryFile:
    """The contents of a trajectory file written by :func:`write_trajectory` (CSV with its sidecar,
    JSON or NPZ): the same arrays (to the last bit of the files' %.17g degrees), the task and the
    summary (:func:`~irb6_plan.summary.summary_from_json`: strictly for a file of this format
    version, loosely for an older one, release 0.2.0's say, or a newer one). The file is read
    within its bound (:data:`~irb6_plan.guards.MAX_TABLE_BYTES`), a CSV checked against its
    sidecar's digest (:func:`check_pair`) and the table by :func:`check_table`, whatever the
    format. Anything else is a PlanError saying why. ``meta``: a CSV's sidecar, already parsed by
    the caller (so that it is read once). :func:`read_trajectory` builds the record from it."""
    p = Path(path)
    try:
        cols, meta = _file_columns(p, meta)
        _refuse_setpoints(p, meta)
        check_table(cols, _REQUIRED, "a trajectory file")
        task = task_from_meta(meta, str(p))
        # this version's summary strictly (a key too many or too few is damage); an older or a
        # newer one loosely (irb6_plan.summary: missing keys defaulted, unknown ones ignored)
        summary = summary_from_json(meta[MetaKey.SUMMARY], loose=meta.get(MetaKey.FORMAT_VERSION, 0) != FORMAT_VERSION,
                                    robot=task.robot.name)
        arrays = record_arrays(cols)
        degrees = set(degree_columns())
        cols = {k: np.asarray(v, dtype=float) if k in degrees else v for k, v in cols.items()}
    except PlanError:
        raise
    except FileNotFoundError as exc:
        raise PlanError(f"{escape(p, 4096)}: cannot read {escape(exc.filename, 4096)}: no such file (a CSV needs its "
                        f"sidecar {escape(meta_path(p).name, 4096)}, written with it)") from None
    except MemoryError:
        raise ResourceError(f"{escape(p, 4096)}: not enough memory to read this trajectory file") from None
    except _READ_ERRORS as exc:
        raise PlanError(f"{escape(p, 4096)}: not a trajectory written by irb6-plan ({type(exc).__name__}: "
                        f"{escape(exc, 200)})") from None
    return TrajectoryFile(task, summary, arrays, cols)


def read_trajectory(path: str | Path, *, with_columns: bool = False, meta: dict | None = None):
    """The :class:`~irb6_plan.trajectory.Trajectory` written to ``path`` by :func:`write_trajectory`
    (CSV with its sidecar, JSON or NPZ; :func:`read_trajectory_file` reads it, a PlanError
    saying why a file is not one), the task and the summary (files of older versions too, their
    summaries read loosely), its degree columns kept as the file gave them
    (:attr:`~irb6_plan.trajectory.Trajectory.file_deg`), the controller's arrays computed where
    an older file of the IRp-6 lacks them. ``with_columns``: ``(trajectory, the file's
    columns)``. ``meta``: a CSV's sidecar, already parsed by the caller (so that it is read once).

    What round-trips bit for bit: writing the read trajectory again in its own format gives
    the same bytes (CSV, its sidecar, JSON; NPZ the same arrays and metadata) for a file of
    this version, since the file's degree columns are kept and written again; every column of
    ``columns()`` is the file's, exactly; the arrays in metres, seconds, counts and flags are the
    written trajectory's exactly; the radian arrays are the file's degrees converted
    (``np.deg2rad``), within 1 ulp of the written trajectory's (the files keep degrees, not
    radians); the task equals the written one (its source too) and the summary the written one
    (NaN for NaN)."""
    f = read_trajectory_file(path, meta=meta)
    arrays = f.arrays if "motor_rad" in f.arrays else {**f.arrays, **controller_arrays(f.task.robot,
                                                                                         f.arrays["link_rad"])}
    traj = Trajectory(task=f.task, summary=f.summary, **arrays,
                      file_deg={k: f.columns[k] for k in degree_columns() if k in f.columns})
    return (traj, f.columns) if with_columns else traj


def _file_columns(p: Path, meta: dict | None) -> tuple[dict, dict]:
    """A trajectory file's columns (name -> array) and its metadata (the sidecar's, or the
    JSON's or NPZ's own, with the summary under ``summary``), by suffix."""
    suffix = p.suffix.lower()
    if suffix not in TRAJECTORY_SUFFIXES:
        raise PlanError(f"{escape(p, 4096)}: unknown trajectory format {show_value(suffix)}; use .csv, .json or .npz")
    raw = read_regular(p, MAX_TABLE_BYTES, f"trajectory {suffix[1:].upper()}", memory=True)
    if suffix == ".csv":
        cols = parse_csv(raw)
        if meta is None:
            meta = read_sidecar(meta_path(p))
        check_pair(p, raw, meta)
        return cols, meta
    if suffix == ".json":
        return _json_columns(p, _json(raw))
    return _npz_columns(raw)


def _json_columns(p: Path, doc) -> tuple[dict, dict]:
    """The columns and the metadata of a trajectory JSON's parsed document ``doc``."""
    if isinstance(doc, dict) and "joint_names" in doc and "points" in doc and MetaKey.JSON_META not in doc:
        _refuse_setpoints(p, {MetaKey.FORMAT: SETPOINTS_FORMAT})
    if not isinstance(doc, dict):
        raise ValueError(f"its document is {type(doc).__name__}, not an object")
    for key in (MetaKey.JSON_DATA, MetaKey.JSON_META, MetaKey.SUMMARY):
        if not isinstance(doc.get(key), dict):
            raise ValueError(f"its {key!r} is {show_value(doc.get(key))}, not an object")
    cols = {}
    for k, vals in doc[MetaKey.JSON_DATA].items():
        if not isinstance(vals, list) or not vals:
            raise ValueError(f"column {show_value(k)} is {show_value(vals)}, not a list of values")
        try:
            cols[k] = np.array(vals) if isinstance(vals[0], str) else np.array([np.nan if v is None else v
                                                                               for v in vals])
        except (ValueError, TypeError, OverflowError):  # lists of unequal lengths, say
            raise ValueError(f"column {show_value(k)}: its values are not one number or text each") from None
    return cols, {**doc[MetaKey.JSON_META], MetaKey.SUMMARY: doc[MetaKey.SUMMARY]}


NPZ_MEMBERS_MAX = 2 * (len(TRAJECTORY_COLUMNS) + 2)
"""The most members a trajectory NPZ may have: twice what this version writes (its columns and
``meta_json``, ``summary_json``), so that a newer file with more columns is still read."""


def _npz_columns(raw: bytes) -> tuple[dict, dict]:
    """The columns and the metadata of a trajectory NPZ's bytes, its members counted and their
    uncompressed sizes bounded (:data:`NPZ_MEMBERS_MAX`, :data:`~irb6_plan.guards.MAX_TABLE_BYTES`)
    before any is loaded (a zip bomb is refused); no pickles."""
    if not raw:
        raise ValueError("an empty file")
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        infos = zf.infolist()
    if len(infos) > NPZ_MEMBERS_MAX:
        raise ValueError(f"{len(infos)} members, more than the {NPZ_MEMBERS_MAX} a trajectory has")
    size = sum(i.file_size for i in infos)
    if size > MAX_TABLE_BYTES:
        raise ValueError(f"its members hold {format_bytes(size)} uncompressed, more than the "
                         f"{MAX_TABLE_BYTES / 2**30:g} GiB a trajectory file is read")
    with np.load(io.BytesIO(raw), allow_pickle=False) as z:
        cols = {k: z[k] for k in z.files if k not in (MetaKey.NPZ_META, MetaKey.NPZ_SUMMARY)}
        meta = {**_json(str(z[MetaKey.NPZ_META]).encode()),
                MetaKey.SUMMARY: _json(str(z[MetaKey.NPZ_SUMMARY]).encode())}
    return cols, meta


def _refuse_setpoints(path: Path, meta) -> None:
    """A PlanError saying what a setpoint file is and how to read it, if ``meta`` is one's."""
    if isinstance(meta, dict) and meta.get(MetaKey.FORMAT) == SETPOINTS_FORMAT:
        how = ("read it (with its sidecar) with irb6_plan.setpoints_io.read_setpoints; irb6-plan view and plot "
               "show it" if path.suffix.lower() == ".csv" else
               "it is a ROS 2 JointTrajectory: read it with json (the setpoint CSV is what view and plot show)")
        raise PlanError(f"{escape(path, 4096)}: this is a setpoint file written by irb6-plan servo, not a trajectory; "
                        f"{how}")


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory (or setpoint) CSV written by irb6-plan back into named columns: the
    file read within :data:`~irb6_plan.guards.MAX_TABLE_BYTES` (a FIFO, a device or a larger
    file refused), then :func:`parse_csv`. Raises ValueError, saying what is wrong, for
    anything else; OS errors are the OS's."""
    return parse_csv(read_regular(path, MAX_TABLE_BYTES, "CSV", memory=True))


def parse_csv(raw: bytes) -> dict[str, np.ndarray]:
    """The named columns of a CSV's bytes. Raises ValueError, saying what is wrong (no header, a
    cut row, a cell that is not a number, no rows, times that are not finite or decrease)."""
    try:
        text = raw.decode("utf-8").splitlines()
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
    _check_times(out)
    return out


def _check_times(cols: dict) -> None:
    """ValueError unless the time column (if any) is finite and does not decrease."""
    (time,) = names_of("t_s")  # the time column (a setpoint CSV's too)
    if time in cols:
        t = cols[time]
        if not np.all(np.isfinite(t)):
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ValueError(f"column {time!r}, row {k + 1}: {t[k]!r} is not a finite time")
        if np.any(np.diff(t) < 0):
            k = int(np.flatnonzero(np.diff(t) < 0)[0])
            raise ValueError(f"column {time!r}: the time decreases at row {k + 2}")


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
_REQUIRED = tuple(c.name for c in TRAJECTORY_COLUMNS if not c.derived and c.optional is None)
"""The columns every trajectory file has (the derived ``index`` and the optional ones aside)."""
_DTYPE_KINDS = {"float": "fiu", "int": "iub", "text": "U"}
"""The numpy dtype kinds a column of each cell type may have when read (no complex, no objects)."""


def check_table(cols: dict, names, what: str) -> None:
    """The one validation of a table read from a file, whatever its format (CSV, JSON, NPZ;
    trajectory or setpoints): every column of ``names`` there, every column one-dimensional,
    all of one length (at least one row), of its cells' type (real numbers, integers, text: no
    complex numbers, no objects), the time finite and not decreasing, the coordinates
    (:data:`COORDINATE_COLUMNS`) finite, the tool point within the task files' length bound
    (``task.LENGTH_LIMIT_M``) and a ``kind`` MFP, AFP or AIFP. ValueError saying which fails."""
    lengths = set()
    for name, v in cols.items():
        v = np.asarray(v)
        if v.ndim != 1 or v.dtype.kind not in _DTYPE_KINDS[cell_type(name)]:
            raise ValueError(f"column {show_value(name)} holds {v.dtype.name} of shape {v.shape}, not one "
                             f"{cell_type(name)} a row")
        lengths.add(len(v))
    if len(lengths) > 1 or 0 in lengths:
        raise ValueError(f"its columns have {sorted(lengths)[:4]} rows: one length of at least 1 is needed")
    require_coordinates(cols, names, what)
    _check_times(cols)
    if "kind" in cols:
        bad = np.flatnonzero(~np.isin(cols["kind"], FULCRUM_KINDS))
        if bad.size:
            raise ValueError(f"column 'kind', row {bad[0] + 1}: {show_value(str(cols['kind'][bad[0]]))} is none of "
                             f"{', '.join(FULCRUM_KINDS)}")


def require_coordinates(cols: dict, names, what: str) -> None:
    """:func:`require_columns` with :data:`COORDINATE_COLUMNS` finite, and the tool point within
    the task files' length bound (``task.LENGTH_LIMIT_M``): ValueError saying which fails."""
    require_columns(cols, names, what, finite=COORDINATE_COLUMNS)
    for name in names_of("position_m"):
        if float(abs(cols[name]).max()) > LENGTH_LIMIT_M:
            raise ValueError(f"column {name!r} holds a position beyond ±{LENGTH_LIMIT_M:g} m")


def json_ready(obj):
    """``obj`` (a record's ``dataclasses.asdict``: dicts, lists, tuples, numbers) with
    non-finite floats as None, ``-0.0`` as 0.0 and numpy scalars as Python numbers, so that its
    JSON is strict."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) + 0.0 if np.isfinite(obj) else None  # + 0.0: no -0.0 in a file
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name one file (or would: the same resolved path where either is new)."""
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
        return os.path.realpath(a) == os.path.realpath(b)
    except OSError:
        return False


def check_output(path: str, suffixes: tuple[str, ...] | None = None, inputs: tuple = (),
                 sidecar: bool | tuple[str, ...] = False) -> Path:
    """The output path, if its format is known, its folder exists and takes a new file, and it
    is none of ``inputs`` (else a PlanError, or an OutputError for what the OS refuses). With
    ``sidecar``, a CSV's sidecar (``OUT.csv.meta.json``) is checked alike, before any work: it
    must not be an input either, and it must be a regular file or new (``sidecar`` a tuple of
    suffixes: the formats that have one, as every setpoint file has). ``suffixes``: the
    formats taken (default :data:`TRAJECTORY_SUFFIXES`)."""
    suffixes = TRAJECTORY_SUFFIXES if suffixes is None else suffixes
    p = Path(path)
    shown = escape(path, 4096)
    try:
        path.encode("utf-8")
    except UnicodeEncodeError as exc:  # a byte that is not UTF-8 (os.fsdecode gives it as a surrogate)
        raise PlanError(f"output {shown}: its name is not UTF-8 text (character {exc.start + 1}): give a UTF-8 "
                        "name") from None
    if p.suffix.lower() not in suffixes:
        raise PlanError(f"output {shown}: unknown format {show_value(p.suffix)}; "
                        f"use {', '.join(suffixes[:-1])} or {suffixes[-1]}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise PlanError(f"output {shown}: folder {show_value(str(parent))} does not exist")
    for src in inputs:
        if src is not None and same_file(p, src):
            raise PlanError(f"output {shown}: is the input {escape(src, 4096)}; writing it would replace the "
                            "input: give another output name")
    check_writable(p)
    beside = (".csv",) if sidecar is True else tuple(sidecar or ())
    if p.suffix.lower() in beside and sidecar_fits(p):  # else the file is written alone, said so
        side = meta_path(p)
        for src in inputs:
            if src is not None and same_file(side, src):
                raise PlanError(f"output {shown}: its sidecar {escape(str(side), 4096)} is {escape(src, 4096)}, "
                                "which this run reads or writes: give another output name")
        refuse_link_or_special(side)  # a link or a FIFO: exit 2, as for the output itself
        if side.exists() and not side.is_file():
            raise OutputError(21 if side.is_dir() else 22, "the sidecar is not a regular file", str(side))
        check_writable(side)
    return p
