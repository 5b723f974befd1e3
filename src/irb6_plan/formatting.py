"""Bulk text of a table's columns: the CSV rows a block at a time (the singular-state names are
:func:`irb6_plan.trajectory_columns.state_names`).

The CSV's floats are CPython's ``'%.17g' % x`` (exact and byte-identical run to run), about
half a microsecond a value: most of the CSV writer's time. :func:`write_csv_columns` formats
a block of rows as one ``%`` of a repeated row format, and a column that is the same value
(to the bit) over a whole block is formatted once and written into the block's row format
as text; every other cell still goes through ``'%.17g'``, so the bytes are those of the CSV
formatted one cell at a time (tests/test_speedups.py compares the two).

Where the optional C module ``irb6_plan._csv17`` is built (setup.py; see
:mod:`irb6_plan._native`, whose ``pure_python()`` sets it aside), the rows are formatted by it
instead: the same bytes, about eight times faster (its own ``'%.17g'``, exact, with CPython's
formatter for the values it does not settle; tests/test_native.py compares the two on
millions of values), and from :data:`PARALLEL_ROWS` rows on several blocks at once on threads.
Why hand-written C and not a well-kept writer (measured, docs/performance.md "The CSV writer"):
against polars' ``write_csv``, the fastest, the C rows are ×2.2 faster at 898 rows warm (×12 in a
command-line run), ×1.26 at 120k (×2.2 in a command-line run) and ×1.15 at 1M rows (×1.30); polars
would add a 176 MB dependency and write other text for the same numbers (shortest round trip).
"""

from __future__ import annotations

import itertools
import os
from collections import deque

import numpy as np

from . import _native

_CSV17 = _native.load("_csv17")

__all__ = ["C_BLOCK_ROWS", "PARALLEL_ROWS", "write_csv_columns"]

PARALLEL_ROWS = 65536
"""Tables of at least this many rows have their blocks formatted on the machine's cores at once
(the C rows only, which release the GIL; the text is the same)."""
C_BLOCK_ROWS = 1024
"""The most rows one call of the C rows formats (a smaller ``block`` is kept): its text, about
0.6 MB, stays in the CPU's cache until it is written (7 % faster than 4,096 rows, measured)."""


def _cell_format(v: np.ndarray) -> str:
    return "%.17g" if v.dtype.kind == "f" else "%s"


def _constant_text(v: np.ndarray, a: int, b: int, seq: list) -> str | None:
    """The one cell text of rows a..b of column ``v`` if every row holds the same value (for
    floats: the same bits, so -0.0 and 0.0, or NaNs of other payloads, are not merged), else
    None."""
    part = v[a:b]
    if v.dtype.kind == "f":
        if v.dtype.itemsize not in (2, 4, 8):  # no unsigned integer of a long double's width
            return None
        bits = part.view(f"u{v.dtype.itemsize}")  # the float's own width: each value's bits
        same = bool((bits == bits[0]).all())
    else:
        same = bool((part == part[0]).all())
    if not same:
        return None
    return (_cell_format(v) % seq[a]).replace("%", "%%")


def write_csv_columns(fh, cols: dict, block: int = 4096) -> None:
    """The CSV of ``cols`` (name -> (n,) array, every column n rows, else ValueError; floats as
    ``'%.17g'``, the others as ``'%s'`` of their ``str``) into the binary file ``fh``: the
    header, then ``block`` rows at a time, each block one ``%`` of its row format over the
    interleaved cells (the columns become lists of Python values once); a column constant over
    a block is one literal cell of the block's format instead."""
    n = _check_columns(cols)
    fh.write((",".join(cols) + "\n").encode())
    (_write_rows_c if _CSV17 is not None and _native.in_use("_csv17") else _write_rows_pure)(fh, cols, n, block)
    if n == 0:
        fh.write(b"\n")


def _write_rows_pure(fh, cols: dict, n: int, block: int) -> None:
    """The rows of :func:`write_csv_columns` in Python, ``block`` rows a ``%``."""
    arrays = list(cols.values())
    seqs = [v.tolist() if v.dtype.kind == "f" else v.astype(str).tolist() for v in arrays]
    for a in range(0, n, block):
        b = min(a + block, n)
        fmt, varying = [], []
        for v, q in zip(arrays, seqs, strict=True):
            text = _constant_text(v, a, b, q)
            if text is None:
                fmt.append(_cell_format(v))
                varying.append(q)
            else:
                fmt.append(text)
        row = ",".join(fmt) + "\n"
        if varying:
            cells = itertools.chain.from_iterable(zip(*(q[a:b] for q in varying), strict=True))
            fh.write(((row * (b - a)) % tuple(cells)).encode())
        else:
            fh.write((row.replace("%%", "%") * (b - a)).encode())


def _check_columns(cols: dict) -> int:
    """The rows of every column (0 without columns); ValueError unless every column is
    one-dimensional with the first column's length."""
    n = None
    for name, v in cols.items():
        if np.ndim(v) != 1:
            raise ValueError(f"CSV column {name!r}: {np.ndim(v)}-dimensional, not a column of rows")
        if n is None:
            n = len(v)
        elif len(v) != n:
            raise ValueError(f"CSV column {name!r}: {len(v)} rows, the first column has {n}")
    return 0 if n is None else n


def _write_rows_c(fh, cols: dict, n: int, block: int) -> None:
    """The rows of :func:`write_csv_columns` through ``_csv17.format_rows``: float64 and int64
    columns as arrays, every other column as the list of its cells' text (a float column of
    another precision as CPython's ``'%.17g'`` of its values, as the pure writer formats it).
    From :data:`PARALLEL_ROWS` rows on, the blocks are formatted on threads (a few blocks ahead
    of the one written, in order)."""
    cells = []
    for v in cols.values():
        if v.dtype == np.float64 or v.dtype == np.int64:
            cells.append(np.ascontiguousarray(v))
        elif v.dtype.kind == "f":
            cells.append(["%.17g" % x for x in v.tolist()])
        else:
            cells.append(v.astype(str).tolist())
    block = min(block, C_BLOCK_ROWS)
    starts = range(0, n, block)
    workers = min(os.cpu_count() or 1, len(starts))
    if workers < 2 or n < PARALLEL_ROWS:
        for a in starts:
            fh.write(_CSV17.format_rows(cells, a, min(a + block, n)))
        return
    # stdlib, but 12-31 ms to import (threading, queue, logging): only a table large enough to
    # split needs it, and a command's start stays close to numpy's own
    from concurrent.futures import ThreadPoolExecutor  # 12-31 ms: see the comment above

    with ThreadPoolExecutor(workers) as ex:
        pending: deque = deque()
        for a in starts:
            pending.append(ex.submit(_CSV17.format_rows, cells, a, min(a + block, n)))
            if len(pending) > 2 * workers:
                fh.write(pending.popleft().result())
        while pending:
            fh.write(pending.popleft().result())
