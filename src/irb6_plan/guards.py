"""Guards of a run: the memory it will need, checked before the work, and timestamps that
floating point can tell apart.

Memory. The planner's peak grows with the number of fulcrums: its fulcrum table (about
180 B per fulcrum), the trajectory's arrays and the temporaries of formulas (2) and (3) and of
the Pinocchio check. Measured (peak RSS above the loaded libraries, the paper's example with
a small DFW): 878 B per fulcrum at 3.1·10⁵ fulcrums (1.5 kB at 7.8·10⁴, where fixed costs
weigh more); the CSV writer, which formats blocks of rows, adds 77 B, NPZ nothing measurable,
JSON 4.5 kB (Python lists of every column). Where the planner knows how many fulcrums a stage
will make (formula (1)'s AFP count, formula (2)'s or (3)'s AIFP count) it calls
:func:`check_memory`, which refuses, with the estimate in the message, when the estimate
exceeds the memory available to this process (``MemAvailable`` of /proc/meminfo, and the
cgroup's ``memory.max`` where one is set); the JSON writer checks again before it starts.
"""

from __future__ import annotations

import math
import os
import stat

import numpy as np

from .errors import ResourceError, TaskError, escape

__all__ = ["BYTES_PER_FULCRUM", "MAX_SIDECAR_BYTES", "MAX_TABLE_BYTES", "READ_BYTES_PER_BYTE", "file_kind",
           "read_regular", "JSON_BYTES_PER_FULCRUM", "available_memory_bytes", "check_memory", "check_read_memory",
           "check_timestamps", "format_bytes"]

BYTES_PER_FULCRUM = 1000
"""Peak bytes per fulcrum of ``plan`` with the CSV or NPZ writer (measured 878 + 77 B, rounded up)."""
CHECK_ABOVE_BYTES = 16 * 2**20
"""Estimates below this [bytes] are not checked against the system (no /proc read per stage)."""
JSON_BYTES_PER_FULCRUM = 6000
"""Peak bytes per fulcrum of ``plan`` with the JSON writer (measured 5.3 kB, rounded up)."""


def format_bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _read_int(path: str) -> int | None:
    try:
        with open(path) as fh:
            text = fh.read(64).strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available_memory_bytes() -> int | None:
    """The memory this process can still use [bytes], or None where it cannot be told:
    Linux's ``MemAvailable``, bounded by a cgroup v2 ``memory.max`` (minus its current use)."""
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        avail = None
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = None
    limit = _read_int("/sys/fs/cgroup/memory.max")
    used = _read_int("/sys/fs/cgroup/memory.current")
    if limit is not None and used is not None:
        room = max(0, limit - used)
        avail = room if avail is None else min(avail, room)
    return avail


def check_memory(fulcrums: float, what: str, where: str, per_fulcrum: float = BYTES_PER_FULCRUM) -> None:
    """Refuse (:class:`ResourceError`) when ``fulcrums`` fulcrums would need more memory than
    is available; ``what`` says where the count comes from, ``where`` starts the message."""
    need = float(fulcrums) * per_fulcrum
    if need < CHECK_ABOVE_BYTES:  # small runs: no need to ask the system
        return
    avail = available_memory_bytes()
    if math.isfinite(need) and (avail is None or need <= avail):
        return
    raise ResourceError(
        f"{where}: {what}: about {fulcrums:.4g} fulcrums, which need about {format_bytes(need)} of memory "
        f"({per_fulcrum:.0f} B per fulcrum), more than the {format_bytes(avail or 0)} available: "
        "raise DP, DF, DFW or dT, or split the task")


def check_read_memory(size_bytes: int, path, what: str) -> None:
    """Refuse (:class:`ResourceError`, naming ``path``) a ``what`` of ``size_bytes`` whose
    reading would need more memory than is available (:data:`READ_BYTES_PER_BYTE` a byte)."""
    need = float(size_bytes) * READ_BYTES_PER_BYTE
    if need < CHECK_ABOVE_BYTES:
        return
    avail = available_memory_bytes()
    if avail is None or need <= avail:
        return
    raise ResourceError(
        f"{escape(path, 4096)}: reading this {what} of {format_bytes(size_bytes)} needs about {format_bytes(need)} "
        f"of memory, more than the {format_bytes(avail)} available: read it on a larger machine, or write the "
        "plan as .npz (the most compact to read)")


def check_timestamps(task, t_s, segment) -> None:
    """Every fulcrum's time later than the one before, else a :class:`TaskError` naming the
    segment's end time: MFP times that are valid but too close for floating point near their
    magnitude (T = 1e9 s and 1e9 + 1e-6 s) cannot give the segment's fulcrums distinct times."""
    t = np.asarray(t_s, dtype=float)
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size == 0:
        return
    j = int(bad[0])
    k = int(segment[j + 1]) if int(segment[j + 1]) < len(task.segments) else len(task.segments) - 1
    t0, t1 = task.fulcrums[k].time_s, task.fulcrums[k + 1].time_s
    ulp = math.ulp(max(abs(t0), abs(t1)))
    count = int(np.sum(np.asarray(segment) == k)) + 1
    raise TaskError(
        f"segment[{k}] from T = {t0!r} s needs {count} fulcrums with distinct times, but floating-point "
        f"numbers near {max(abs(t0), abs(t1)):g} s are {ulp:.3g} s apart, so its span of {t1 - t0:.3g} s holds "
        f"only {max(0, round((t1 - t0) / ulp)) + 1} distinct times (fulcrums {j + 1} and {j + 2} share "
        f"t = {float(t[j])!r} s): lengthen the span, or count the times from nearer 0",
        file=task.source, key=f"fulcrum[{k + 1}].T", value=t1)


MAX_SIDECAR_BYTES = 256 * 2**20
"""The most a sidecar (``OUT.csv.meta.json``) is read [bytes]: its task text (at most 1 MiB)
and its summary, whose lists (corrections, singular events) grow with the task: a plan of
10^6 corrections writes about 200 MB."""


MAX_TABLE_BYTES = 4 * 2**30
"""The most a trajectory or setpoint file (CSV, JSON, NPZ: its members uncompressed) is read
[bytes]: the largest the writers make is a setpoint CSV of the servo's 5·10⁶ setpoints (its
bound, ``servo.timelaw.MAX_SETPOINTS``) at about 710 B a row (measured), 3.6 GB; a plan of
``task.DEFAULT_MAX_FULCRUMS`` (10⁶) fulcrums writes about 0.5 GB of CSV (511 B a row,
measured), 0.65 GB of JSON."""
READ_BYTES_PER_BYTE = 8
"""Peak memory of reading a trajectory or setpoint file, per byte of the file (measured: a
trajectory CSV 6.0, a setpoint CSV 5.5, JSON 2.7, NPZ 2.6; rounded up): checked against the
memory available before a large file is read (:func:`check_read_memory`)."""


def file_kind(mode: int) -> str:
    """What a file that is not a regular one is, by its ``st_mode``: "a folder", "a FIFO",
    "a socket" or "a device" (the words of the messages that refuse it)."""
    if stat.S_ISDIR(mode):
        return "a folder"
    return "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device"


def read_regular(path, limit_bytes: int, what: str, memory: bool = False) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit_bytes``; ``what`` names it in the
    message. Anything else is refused before it is read, with a ValueError that says why: a FIFO
    (reading it would wait for a writer), a device (``/dev/zero`` never ends), a folder, or a
    file larger than the bound (by its size, before reading). ``memory``: also refuse, a
    :class:`ResourceError`, a file whose parsing needs more memory than is available
    (:func:`check_read_memory`). OS errors are the OS's."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO's open would block without it
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"is {file_kind(st.st_mode)}, not a regular file: a {what} is read from a file")
        if st.st_size > limit_bytes:
            raise ValueError(f"larger than {limit_bytes / 2**20:g} MiB, the most a {what} is read "
                             f"({format_bytes(st.st_size)}): not a {what}?")
        if memory:
            check_read_memory(st.st_size, path, what)
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            raw = fh.read(st.st_size + 1)  # its size, not the bound: read(n) reserves n bytes at once
            while len(raw) > st.st_size and len(raw) <= limit_bytes:  # it grows while read: up to the bound
                more = fh.read(min(2**20, limit_bytes + 1 - len(raw)))
                if not more:
                    break
                raw += more
    finally:
        if fd >= 0:
            os.close(fd)
    if len(raw) > limit_bytes:  # it grew while read
        raise ValueError(f"larger than {limit_bytes / 2**20:g} MiB, the most a {what} is read: not a {what}?")
    return raw
