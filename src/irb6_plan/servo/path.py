"""PLAN2's own path in actuator coordinates, its corners blended (docs/servo.md).

PLAN2's motion between neighbouring fulcrums is linear in the actuator coordinates Θa [rad of
motor]: a polyline through the knots, parametrised by its chord length s in [0, 1]. At a knot
where the direction changes, the two chords L1 (before) and L2 (after, both extended) are
blended over [s_k − d, s_k + d]:

    q(s) = L1(s) + (L2(s) − L1(s)) · φ((s − s_k + d) / (2d)),  φ(x) = 6x⁵ − 15x⁴ + 10x³,

φ the quintic smooth step (φ', φ'' zero at both ends), so the path is C2, passes through the
knot itself (L1 = L2 there), and strays about |ΔD| d / 4 from the polyline (ΔD the change of
the chords' slopes). A blend's half-width d is at most half of each neighbouring chord (no two
blends overlap); the certificate shrinks it where the tube asks. The derivatives q', q'', q'''
(in s) are in closed form. Pure numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BlendedPath", "clip_blends", "widest_blends"]


def widest_blends(s: np.ndarray) -> np.ndarray:
    """The widest half-widths (m,) the knots s (m,) allow: half of the shorter neighbouring
    chord at an interior knot, 0 at the ends."""
    ds = np.diff(s)
    out = np.zeros(len(s))
    out[1:-1] = 0.5 * np.minimum(ds[:-1], ds[1:])
    return out


def clip_blends(s: np.ndarray, blend: np.ndarray) -> np.ndarray:
    """``blend`` (m,) clipped to :func:`widest_blends` of the knots s."""
    return np.minimum(blend, widest_blends(s))


def _phi(x: np.ndarray, nu: int) -> np.ndarray:
    """The quintic smooth step φ(x) = 6x⁵ − 15x⁴ + 10x³ and its derivatives of order nu."""
    if nu == 0:
        return x**3 * (10 + x * (-15 + 6 * x))
    if nu == 1:
        return 30 * x**2 * (x - 1) ** 2
    if nu == 2:
        return 60 * x * (x - 1) * (2 * x - 1)
    return 60 * (6 * x * x - 6 * x + 1)


class BlendedPath:
    """Θa(s) (n, 5) [rad] on the polyline through knots ``s`` (m,) in [0, 1], ``q`` (m, 5), with
    the corner at each knot blended over the half-width ``blend`` (m,) [of s]. Called as
    ``path(s, nu)`` (like a spline): the derivative of order nu = 0..3 in s."""

    def __init__(self, s: np.ndarray, q: np.ndarray, blend: np.ndarray) -> None:
        self.s, self.q = np.asarray(s, float), np.asarray(q, float)
        self.blend = clip_blends(self.s, np.asarray(blend, float))
        self.slope = np.diff(self.q, axis=0) / np.diff(self.s)[:, None]  # (m − 1, 5) dΘa/ds per chord
        self.turn = np.zeros_like(self.q)  # ΔD at each knot (0 at the ends)
        self.turn[1:-1] = self.slope[1:] - self.slope[:-1]

    def __call__(self, s, nu: int = 0) -> np.ndarray:
        s = np.asarray(s, float)
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        # The blend containing s, if any: around knot k (just after it) or knot k + 1 (just before it).
        nxt = np.minimum(k + 1, len(self.s) - 1)
        d = self.blend
        j = np.where(np.abs(s - self.s[k]) < d[k], k, np.where(np.abs(self.s[nxt] - s) < d[nxt], nxt, -1))
        inside = j >= 0
        # Outside a blend the chord k; inside the blend of knot j, the chord before j (line L1) plus the blend.
        k = np.where(inside, j - 1, k)
        knot = np.where(inside, j, k)
        u = s - self.s[knot]
        out = (self.q[knot] + u[:, None] * self.slope[k]) if nu == 0 else (
            self.slope[k].copy() if nu == 1 else np.zeros((len(s), 5)))
        sel = np.flatnonzero(inside)
        if len(sel):
            jj = j[sel]
            out[sel] += self._blend_term(u[sel], self.blend[jj], self.turn[jj], nu)
        return out

    @staticmethod
    def _blend_term(u, d, turn, nu: int) -> np.ndarray:
        """What the blend adds to the line before the knot (u = s − s_k, |u| ≤ d):
        ΔD · u · φ(x), x = (u + d) / 2d, and its derivatives in s of order nu."""
        w = 2 * d
        x = np.clip((u + d) / np.where(w > 0, w, 1.0), 0.0, 1.0)
        if nu == 0:
            f = u * _phi(x, 0)
        elif nu == 1:
            f = _phi(x, 0) + u * _phi(x, 1) / w
        elif nu == 2:
            f = (2 * _phi(x, 1) + u * _phi(x, 2) / w) / w
        else:
            f = (3 * _phi(x, 2) + u * _phi(x, 3) / w) / (w * w)
        return turn * f[:, None]
