"""Array checks and the chunked thread pool of the batched kinematics."""

from __future__ import annotations

import os

import numpy as np

from ..errors import KinematicsInputError

__all__ = ["PARALLEL_MIN", "as_array", "in_chunks", "row_any", "row_max"]


def real_array(x, name: str) -> np.ndarray:
    """``x`` as a float array; complex numbers are a :class:`KinematicsInputError` naming
    ``name`` (converting them would drop their imaginary parts silently)."""
    if type(x) is np.ndarray and x.dtype == np.float64:  # already real floats: a third of one pose's IK
        return x
    if np.iscomplexobj(x):
        raise KinematicsInputError(f"{name} must be real numbers, got complex ones")
    return np.asarray(x, dtype=float)


def as_array(x, last: tuple[int, ...], name: str) -> np.ndarray:
    """``x`` as a float array whose trailing shape is ``last``, finite; otherwise
    :class:`KinematicsInputError` naming ``name``, the shape or the first bad entry."""
    a = real_array(x, name)
    if a.ndim < len(last) or a.shape[a.ndim - len(last):] != last:
        raise KinematicsInputError(
            f"{name} must have shape (..., {', '.join(map(str, last))}), got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise KinematicsInputError(
            f"{name} must be finite; {name}[{', '.join(map(str, bad))}] = {a[tuple(bad)]}"
        )
    return a


PARALLEL_MIN = 65536
"""Batches at least this large are split into chunks over the machine's cores."""


def in_chunks(n: int, chunk: int, work, threads: int | None = None) -> None:
    """Call ``work(start, stop)`` over [0, n) in chunks, on threads when it pays."""
    starts = range(0, n, chunk)
    workers = 1 if n < PARALLEL_MIN else threads or os.cpu_count() or 1  # cpu_count: ~10 us a call
    if workers == 1:
        for s0 in starts:
            work(s0, min(s0 + chunk, n))
        return
    # stdlib, but 12-31 ms to import (threading, queue, logging): only a batch large enough to
    # split needs it, and the kinematics import stays close to numpy's own
    from concurrent.futures import ThreadPoolExecutor  # 12-31 ms: see the comment above

    with ThreadPoolExecutor(workers) as ex:
        list(ex.map(lambda s0: work(s0, min(s0 + chunk, n)), starts))


def row_max(a: np.ndarray) -> np.ndarray:
    """``np.max(a, axis=-1)`` of an array (..., k), k ≥ 1, by k − 1 elementwise maxima of its
    columns: the same values (a NaN where a row has one), about ten times faster for a short last
    axis (numpy reduces it row by row)."""
    a = np.asarray(a)
    if a.ndim < 2 or a.shape[-1] < 2:  # one row (a 0-d result) or one column: numpy's own
        return np.max(a, axis=-1)
    out = np.maximum(a[..., 0], a[..., 1])
    for j in range(2, a.shape[-1]):
        np.maximum(out, a[..., j], out=out)
    return out


def row_any(a: np.ndarray) -> np.ndarray:
    """``np.any(a, axis=-1)`` of a boolean array (..., k), k ≥ 1, by k − 1 elementwise ors of its
    columns (the same values, a few times faster for a short last axis)."""
    a = np.asarray(a, dtype=bool)
    if a.ndim < 2 or a.shape[-1] < 2:  # one row (a 0-d result) or one column: numpy's own
        return np.any(a, axis=-1)
    out = a[..., 0] | a[..., 1]
    for j in range(2, a.shape[-1]):
        np.logical_or(out, a[..., j], out=out)
    return out
