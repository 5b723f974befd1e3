"""PLAN2's own path in actuator coordinates, its corners blended (docs/servo.md).

PLAN2's motion between neighbouring fulcrums is linear in the actuator coordinates Θa [rad of
motor]: a polyline P(s) through the knots, parametrised by its chord length s in [0, 1]. Each
corner k (the chords' slopes change by ΔD_k there) adds a correction C_k to it, zero outside
[s_k − d_k, s_k + d_k] (d_k its half-width, x = (s − s_k + d_k) / 2d_k in [0, 1], u = s − s_k):

- a knot the path must pass (an MFP, ``through``): the two chords L1, L2 (extended) blended by
  the quintic smooth step φ(x) = 6x⁵ − 15x⁴ + 10x³, q = L1 + (L2 − L1) φ(x), that is
  C_k = ΔD_k (u φ(x) − max(u, 0)), zero at the knot; d_k at most half of each neighbouring
  chord;
- any other corner is cut: the slope turns from one chord's to the next's with a curvature
  q'' = ΔD_k · hat(x) / 2d_k (hat(x) = 4 min(x, 1 − x), of unit area), so
  C_k = ΔD_k · (4/3) d_k · min(x, 1 − x)³: it misses the knot by |ΔD_k| d_k / 6, q'' peaks at
  |ΔD_k| / d_k, and q''' = ±|ΔD_k| / d_k² steps at the blend's ends and middle. d_k at most the
  shorter neighbouring chord: neighbouring blends overlap (the corrections add), and where the
  knots are evenly spaced along a curve PLAN2 sampled, the hats sum to a curvature linear between
  the knots (a partition of unity): q''' is then the change of the turn from knot to knot, not
  the turn itself, and the motion is not jerked at every fulcrum.

The path is C2 (q'' continuous, q''' bounded). Support ends at the neighbouring knots at most, so
an interval between two knots is touched by its two ends' corrections alone. The derivatives
q', q'', q''' (in s) are in closed form. Pure numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BlendedPath", "clip_blends", "distinct", "widest_blends"]


def distinct(*arrays: np.ndarray) -> np.ndarray:
    """The distinct values of the arrays, sorted: ``np.union1d`` / ``np.unique`` without them
    (numpy 2 loads ``numpy.ma`` for those, a fifth of a second of the command's start-up here)."""
    x = np.sort(np.concatenate([np.ravel(a) for a in arrays]))
    return x[np.concatenate([[True], x[1:] != x[:-1]])] if len(x) else x


def widest_blends(s: np.ndarray, through: np.ndarray | None = None) -> np.ndarray:
    """The widest half-widths (m,) the knots s (m,) allow: the shorter neighbouring chord at an
    interior knot, half of it where ``through`` (m,) (None: no knot), 0 at the ends."""
    ds = np.diff(s)
    out = np.zeros(len(s))
    out[1:-1] = np.minimum(ds[:-1], ds[1:])
    if through is not None:
        out[np.asarray(through, bool)] *= 0.5
    out[[0, -1]] = 0.0
    return out


def clip_blends(s: np.ndarray, blend: np.ndarray, through: np.ndarray | None = None) -> np.ndarray:
    """``blend`` (m,) clipped to :func:`widest_blends` of the knots s."""
    return np.minimum(blend, widest_blends(s, through))


def _phi(x: np.ndarray, nu: int) -> np.ndarray:
    """The quintic smooth step φ(x) = 6x⁵ − 15x⁴ + 10x³ and its derivatives of order nu."""
    if nu == 0:
        return x**3 * (10 + x * (-15 + 6 * x))
    if nu == 1:
        return 30 * x**2 * (x - 1) ** 2
    if nu == 2:
        return 60 * x * (x - 1) * (2 * x - 1)
    return 60 * (6 * x * x - 6 * x + 1)


def _through(u, w, x, nu: int) -> np.ndarray:
    """The through blend's correction / ΔD and its derivatives in s: u φ(x) − max(u, 0)."""
    if nu == 0:
        return u * _phi(x, 0) - np.maximum(u, 0.0)
    if nu == 1:
        return _phi(x, 0) + u * _phi(x, 1) / w - (u >= 0)
    if nu == 2:
        return (2 * _phi(x, 1) + u * _phi(x, 2) / w) / w
    return (3 * _phi(x, 2) + u * _phi(x, 3) / w) / (w * w)


def _cut(w, m, side, nu: int) -> np.ndarray:
    """The cut blend's correction / ΔD and its derivatives in s: (2/3) w min(x, 1 − x)³, given
    m = min(x, 1 − x) and ``side`` = +1 before the blend's middle (x < 1/2), −1 from it on."""
    if nu == 0:
        return (2.0 / 3.0) * w * m**3
    if nu == 1:
        return 2 * side * m * m
    if nu == 2:
        return 4 * m / w
    return 4 * side / (w * w)


class BlendedPath:
    """Θa(s) (n, 5) [rad] on the polyline through knots ``s`` (m,) in [0, 1], ``q`` (m, 5), with
    the corner at each knot blended over the half-width ``blend`` (m,) [of s], clipped to
    :func:`widest_blends`: through the knot where ``through`` (m,) is True (None: at no knot),
    cut elsewhere. Called as ``path(s, nu)`` (like a spline): the derivative of order nu = 0..3;
    :meth:`derivatives` gives several orders at the same s in one pass."""

    def __init__(self, s: np.ndarray, q: np.ndarray, blend: np.ndarray, through: np.ndarray | None = None) -> None:
        self.s, self.q = np.asarray(s, float), np.asarray(q, float)
        self.through = np.zeros(len(self.s), bool) if through is None else np.asarray(through, bool)
        self.blend = clip_blends(self.s, np.asarray(blend, float), self.through)
        self.slope = np.diff(self.q, axis=0) / np.diff(self.s)[:, None]  # (m − 1, 5) dΘa/ds per chord
        self.turn = np.zeros_like(self.q)  # ΔD at each knot (0 at the ends)
        self.turn[1:-1] = self.slope[1:] - self.slope[:-1]

    def __call__(self, s, nu: int = 0) -> np.ndarray:
        return self.derivatives(s, (nu,))[0]

    def derivatives(self, s, orders=(0, 1, 2)) -> list[np.ndarray]:
        """Θa and its derivatives in s of the ``orders`` (each 0..3) at s (n,) [rad, per unit s^nu],
        in one pass: one search for the chords, each chord end's blend found once and its forms of
        every order evaluated together; a list of (n, 5) arrays, one an order."""
        s = np.asarray(s, float)
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        outs = [self._chord(k, s, nu) for nu in orders]
        for j in (k, k + 1):  # the chord's two ends: no other corner's correction reaches it
            d = self.blend[j]
            u = s - self.s[j]
            inside = (d > 0) & (-d <= u) & (u < d)  # right-continuous q''' where it steps
            if not inside.any():
                continue
            w = np.where(inside, 2 * d, 1.0)  # every point's form, zero outside its blend
            x = np.clip((u + d) / w, 0.0, 1.0)
            m, side = np.minimum(x, 1.0 - x) * inside, np.where(x < 0.5, 1.0, -1.0)
            turn = np.take(self.turn, j, axis=0)  # (n, 5); take is faster than turn[j] here
            at = np.flatnonzero(inside & self.through[j])  # the few MFPs: their own form
            for out, nu in zip(outs, orders, strict=True):
                f = _cut(w, m, side, nu) if nu < 3 else np.where(inside, _cut(w, m, side, nu), 0.0)
                if len(at):
                    f[at] = _through(u[at], w[at], x[at], nu)
                out += turn * f[:, None]
        return outs

    def _chord(self, k: np.ndarray, s: np.ndarray, nu: int) -> np.ndarray:
        """The polyline's derivative of order nu (n, 5) at s (n,) on the chords k (n,)."""
        if nu == 0:
            return np.take(self.q, k, axis=0) + (s - self.s[k])[:, None] * np.take(self.slope, k, axis=0)
        return np.take(self.slope, k, axis=0) if nu == 1 else np.zeros((len(s), 5))  # take copies
