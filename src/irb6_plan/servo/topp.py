"""Time-optimal path parametrisation by reachability analysis, in numpy (docs/servo.md).

The method of TOPP-RA (Pham & Pham 2018): on a grid s_0 < ... < s_N of the path parameter,
the unknowns are x_i = ṡ² at the grid points and u_i = s̈ on each interval, x_(i+1) = x_i +
2 Δ_i u_i. Every constraint is |c·u + e·x| ≤ a (a row), and a speed bound x ≤ x_max. With
the *interpolation* discretisation the acceleration rows of an interval hold at both its
ends: at s_i, c = p'_i, e = p''_i; at s_(i+1), c = p'_(i+1) + 2Δ p''_(i+1), e = p''_(i+1).

Each stage is a 2-variable LP. For a given x a row bounds u between two lines in x
(α x + β_lo ≤ u ≤ α x + β_up, α = −e/c, β = ∓a/|c|), so x is feasible exactly when every lower
line lies below every upper line: one linear inequality in x per pair. The pairs that do not
involve the next stage are evaluated for every stage at once; the backward pass (the largest
controllable x_i given the next stage's) and the greedy forward pass (the largest u_i) then
run once over the stages. Rest at both ends: x_0 = x_N = 0.

Where the optional C module ``irb6_plan._topp`` is built and in use (:mod:`irb6_plan._native`;
``pure_python("_topp")`` sets it aside) :func:`reachability` runs the same algorithm there, a
stage at a time; this numpy code is the reference it is tested against (tests/test_topp.py).
"""

from __future__ import annotations

import numpy as np

from .. import _native

__all__ = ["interval_rows", "reachability"]

_TINY = 1e-300
_NO_BOUND = 1e30
"""ṡ² [1/s²] standing for no speed bound (a finite start for the Newton steps)."""
_NEWTON_STEPS = 60
_SETTLED = 1e-12
"""A Newton step is taken while the lines' overlap exceeds this fraction of x."""
_AT = (0.0, 0.5, 1.0)
"""Where on [0, top] the candidate lines of a stage are the lowest (:func:`_candidates`)."""

_C = _native.load("_topp")
"""The passes in C (irb6_plan/_topp.c says why: its measured ratio), or None where not built."""
if _C is not None:
    _C.configure(_TINY, _NO_BOUND, _NEWTON_STEPS, _SETTLED, _AT)


def interval_rows(d1: np.ndarray, d2: np.ndarray, ds: np.ndarray):
    """The rows (c, e) (N, 2k) of the interpolation discretisation from the path's first and
    second derivatives d1, d2 (N + 1, k) at the grid points and the grid steps ds (N,):
    each coordinate's acceleration at the interval's start, then at its end."""
    c_end = d1[1:] + 2 * ds[:, None] * d2[1:]
    return np.hstack([d1[:-1], c_end]), np.hstack([d2[:-1], d2[1:]])


def _lines(c: np.ndarray, e: np.ndarray, a: np.ndarray):
    """Each row's lines u = α x + β_lo and u = α x + β_up; a row with c = 0 bounds x alone
    (returned as x_only (N,)), its lines at ±inf."""
    valid = np.abs(c) > _TINY
    cc = np.where(valid, c, 1.0)
    alpha = np.where(valid, -e / cc, 0.0)
    width = np.where(valid, a / np.abs(cc), np.inf)
    ee = np.abs(np.where(valid, 0.0, e))
    x_only = np.min(np.where(ee > _TINY, a / np.where(ee > _TINY, ee, 1.0), np.inf), axis=1)
    return alpha, -width, width, x_only


def _static_bound(alpha, width, half_inv, start):
    """Per stage, the largest x ≤ ``start`` that the lines not involving the next stage allow:
    every row's lower line α x − w and the floor x_(i+1) ≥ 0 (the line u = −x/2Δ) below every
    row's upper line α x + w. F(x) = max(lower lines) − min(upper lines) is convex and negative
    at x = 0, so Newton's steps from above reach its root exactly, in a few steps (F is
    piecewise linear)."""
    a_lo = np.hstack([alpha, -half_inv[:, None]])
    b_lo = np.hstack([-width, np.zeros((len(alpha), 1))])
    x = start.copy()
    live = np.arange(len(x))  # the stages still stepping (most settle in a step or two)
    for _ in range(_NEWTON_STEPS):
        xl, al, bl, alp, wl = x[live], a_lo[live], b_lo[live], alpha[live], width[live]
        lo = al * xl[:, None] + bl
        up = alp * xl[:, None] + wl
        rows = np.arange(len(live))
        lm, um = np.argmax(lo, axis=1), np.argmin(up, axis=1)
        f = lo[rows, lm] - up[rows, um]
        slope = al[rows, lm] - alp[rows, um]
        act = (f > _SETTLED * np.abs(xl)) & (slope > 0)
        if not act.any():
            break
        live = live[act]
        x[live] = np.maximum(xl[act] - f[act] / slope[act], 0.0)
    return x


def _candidates(slope: np.ndarray, offset: np.ndarray, top: np.ndarray) -> list:
    """Per stage, the three lines y = slope·z + offset (N, R) lowest at z = 0, top/2 and top
    (N,): the lower envelope's lines on [0, top], which the sequential passes evaluate (the
    law is measured between its grid points afterwards, whatever it uses), as rows
    (slope0, slope1, slope2, offset0, offset1, offset2) of plain floats."""
    z = top[:, None, None] * np.array(_AT)[None, None, :]
    with np.errstate(invalid="ignore"):
        y = np.nan_to_num(slope[:, :, None] * z + offset[:, :, None], nan=np.inf)
    low = np.argmin(y, axis=1)  # (N, 3), a line may repeat
    return np.hstack([np.take_along_axis(slope, low, axis=1), np.take_along_axis(offset, low, axis=1)]).tolist()


def reachability(c: np.ndarray, e: np.ndarray, a: np.ndarray, x_max: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """x = ṡ² (N + 1,) at the grid points of the time-optimal law from rest to rest.

    ``c``, ``e`` (N, R) the rows of each interval, ``a`` (R,) their bounds (> 0), ``x_max``
    (N + 1,) the speed bound at each grid point, ``ds`` (N,) the grid steps (> 0)."""
    if _C is not None and _native.in_use("_topp"):
        f8 = [np.ascontiguousarray(v, dtype=np.float64) for v in (c, e, np.broadcast_to(a, np.shape(c)[1:]), x_max, ds)]
        return np.frombuffer(_C.reachability(*f8), dtype=np.float64)
    alpha, lo, up, x_only = _lines(c, e, np.broadcast_to(a, c.shape))
    half_inv = 1.0 / (2 * ds)
    start = np.clip(np.minimum(x_max[:-1], x_only), 0.0, _NO_BOUND)
    static = _static_bound(alpha, up, half_inv, start)
    # The upper line u = (h − x)/2Δ (x_(i+1) ≤ h, the next stage's bound) against each lower line.
    kd = alpha + half_inv[:, None]
    pos = kd > 0
    g = np.where(pos, half_inv[:, None] / np.where(pos, kd, 1.0), 0.0)
    b = np.where(pos, -lo / np.where(pos, kd, 1.0), np.inf)
    top = np.minimum(np.append(static[1:], 0.0), np.finfo(float).max)
    hi = _backward(static.tolist(), _candidates(g, b, top))
    return _forward(hi, _candidates(alpha, up, np.minimum(static, np.finfo(float).max)), (2 * ds).tolist())


def _backward(static: list, lines: list) -> list:
    """The controllable sets' upper ends, from rest at the end (plain floats: the loop is
    sequential, and numpy's per-call cost would dominate it)."""
    n = len(static)
    hi = [0.0] * (n + 1)
    h = 0.0
    for i in range(n - 1, -1, -1):
        g0, g1, g2, b0, b1, b2 = lines[i]
        h = min(static[i], g0 * h + b0, g1 * h + b1, g2 * h + b2)
        h = hi[i] = h if h > 0.0 else 0.0
    return hi


def _forward(hi: list, lines: list, two_ds: list) -> np.ndarray:
    """The greedy forward pass from rest: at each stage the largest u that keeps x_(i+1)
    controllable (x_(i+1) ≤ hi_(i+1)) and the rows of the stage."""
    n = len(two_ds)
    x = [0.0] * (n + 1)
    xi = 0.0
    for i in range(n):
        a0, a1, a2, u0, u1, u2 = lines[i]
        step = two_ds[i]
        u = min(a0 * xi + u0, a1 * xi + u1, a2 * xi + u2, (hi[i + 1] - xi) / step)
        xn = xi + step * u
        xi = x[i + 1] = min(xn if xn > 0.0 else 0.0, hi[i + 1])
    x[-1] = 0.0
    return np.array(x)
