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

from .errors import ResourceError, TaskError

__all__ = ["BYTES_PER_FULCRUM", "MAX_SIDECAR_BYTES", "read_regular", "JSON_BYTES_PER_FULCRUM", "available_memory_bytes",
           "check_memory",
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


def check_timestamps(task, t_s, segment) -> None:
    """Every fulcrum's time later than the one before, else a :class:`TaskError` naming the
    segment's end time: MFP times that are valid but too close for floating point near their
    magnitude (T = 1e9 s and 1e9 + 1e-6 s) cannot give the segment's fulcrums distinct times."""
    import numpy as np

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
"""The most a sidecar (``OUT.csv.meta.json``) is read [bytes]: its task text (at most 4 MiB)
and its summary, whose lists (corrections, singular events) grow with the task: a plan of
10^6 corrections writes about 200 MB."""


def read_regular(path, limit_bytes: int, what: str) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit_bytes``; ``what`` names it in the
    message. Anything else is refused before it is read, with a ValueError that says why: a FIFO
    (reading it would wait for a writer), a device (``/dev/zero`` never ends), a folder, or a
    file larger than the bound (by its size, before reading). OS errors are the OS's."""
    import stat

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO's open would block without it
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device"
            raise ValueError(f"is {kind}, not a regular file: a {what} is read from a file")
        if st.st_size > limit_bytes:
            raise ValueError(f"larger than {limit_bytes / 2**20:g} MiB, the most a {what} is read "
                             f"({format_bytes(st.st_size)}): not a {what}?")
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            raw = fh.read(limit_bytes + 1)
    finally:
        if fd >= 0:
            os.close(fd)
    if len(raw) > limit_bytes:  # it grew while read
        raise ValueError(f"larger than {limit_bytes / 2**20:g} MiB, the most a {what} is read: not a {what}?")
    return raw
