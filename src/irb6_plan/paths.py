"""Segment shapes of the tool point's path between two MFPs, their lengths and sagittas.

- ``line`` (Cartesian): p(s) = p0 + s·(p1 − p0).
- ``cylindrical``: (r, φ, z) of the tool point linear in s, φ the shorter way round.
- ``spherical``: (ρ, φ, ϑ) linear in s (ϑ the polar angle from z0), φ the shorter way.

s ∈ [0, 1] is the shape's own parameter. The planner spaces AFPs evenly in arc length
(the paper's Δl), so a table of arc length against s is kept for curved shapes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import wrap_angle

__all__ = ["SegmentPath", "distance_to_chord"]

_TABLE = 4097  # samples of the arc-length table of a curved segment
_SAG_SAMPLES = 17  # samples per AFP interval for the sagitta test


def _cyl(p: np.ndarray) -> np.ndarray:
    return np.stack([np.hypot(p[..., 0], p[..., 1]), np.arctan2(p[..., 1], p[..., 0]), p[..., 2]], -1)


def _sph(p: np.ndarray) -> np.ndarray:
    r = np.linalg.norm(p, axis=-1)
    return np.stack(
        [r, np.arctan2(p[..., 1], p[..., 0]), np.arctan2(np.hypot(p[..., 0], p[..., 1]), p[..., 2])], -1
    )


def distance_to_chord(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] of ``points`` (..., 3) from the straight line through a and b (..., 3).

    Where a and b coincide (an orientation-only step) it is the distance from a: the paper's
    sphere of diameter DP.
    """
    d = b - a
    dd = np.sum(d * d, axis=-1)
    v = points - a
    with np.errstate(invalid="ignore", divide="ignore"):
        along = np.where(dd > 0, np.sum(v * d, axis=-1) / np.where(dd > 0, dd, 1.0), 0.0)
    return np.linalg.norm(v - along[..., None] * d, axis=-1)


@dataclass(frozen=True)
class SegmentPath:
    """The ideal path of one segment from p0 to p1 [m] with the given shape."""

    shape: str
    p0: np.ndarray
    p1: np.ndarray
    _table_s: np.ndarray = field(init=False, repr=False)
    _table_l: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.shape not in ("line", "cylindrical", "spherical"):
            raise ValueError(f"unknown shape {self.shape!r}; valid: 'line', 'cylindrical', 'spherical'")
        object.__setattr__(self, "p0", np.asarray(self.p0, dtype=float))
        object.__setattr__(self, "p1", np.asarray(self.p1, dtype=float))
        if self.shape == "line":
            s = np.array([0.0, 1.0])
            length = np.array([0.0, float(np.linalg.norm(self.p1 - self.p0))])
        else:
            s = np.linspace(0.0, 1.0, _TABLE)
            pts = self.point(s)
            length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=-1))])
        object.__setattr__(self, "_table_s", s)
        object.__setattr__(self, "_table_l", length)

    def _coords(self):
        if self.shape == "cylindrical":
            c0, c1 = _cyl(self.p0), _cyl(self.p1)
        else:
            c0, c1 = _sph(self.p0), _sph(self.p1)
        # On the z axis the azimuth is free: take the other end's.
        if c0[0] == 0 or (self.shape == "spherical" and np.hypot(*self.p0[:2]) == 0):
            c0[1] = c1[1]
        if c1[0] == 0 or (self.shape == "spherical" and np.hypot(*self.p1[:2]) == 0):
            c1[1] = c0[1]
        d = c1 - c0
        d[1] = wrap_angle(d[1])
        return c0, d

    def point(self, s) -> np.ndarray:
        """Points p(s) (..., 3) [m] for shape parameters s (...) in [0, 1]."""
        s = np.asarray(s, dtype=float)
        if self.shape == "line":
            return self.p0 + s[..., None] * (self.p1 - self.p0)
        c0, d = self._coords()
        c = c0 + s[..., None] * d
        if self.shape == "cylindrical":
            r, phi, z = c[..., 0], c[..., 1], c[..., 2]
            return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)
        rho, phi, pol = c[..., 0], c[..., 1], c[..., 2]
        return np.stack([rho * np.sin(pol) * np.cos(phi), rho * np.sin(pol) * np.sin(phi), rho * np.cos(pol)], -1)

    @property
    def length_m(self) -> float:
        """Arc length l of the segment [m] (exact for a line, a 4096-chord sum otherwise)."""
        return float(self._table_l[-1])

    def s_at_length_fraction(self, fraction) -> np.ndarray:
        """Shape parameters s where the arc length is ``fraction``·l (fraction in [0, 1])."""
        f = np.asarray(fraction, dtype=float)
        if self.length_m == 0 or self.shape == "line":
            return f.copy()
        return np.interp(f * self.length_m, self._table_l, self._table_s)

    def max_sagitta(self, n: int) -> float:
        """Largest distance [m] of the path from the chords of n equal-length pieces."""
        if self.shape == "line" or self.length_m == 0:
            return 0.0
        f = np.linspace(0.0, 1.0, n + 1)
        s = self.s_at_length_fraction(f)
        frac = np.linspace(0.0, 1.0, _SAG_SAMPLES)
        inner = s[:-1, None] + frac[None, :] * (s[1:] - s[:-1])[:, None]
        pts = self.point(inner)
        ends = self.point(s)
        return float(distance_to_chord(pts, ends[:-1, None, :], ends[1:, None, :]).max())

    def pieces_for_sagitta(self, sagitta_m: float, n_start: int, n_max: int) -> int:
        """Smallest n ≥ n_start (or n_max + 1 if none up to n_max) whose pieces keep the path
        within ``sagitta_m`` [m] of their chords: the Δl(d ≤ DP/2) term of formula (1)."""
        if self.max_sagitta(n_start) <= sagitta_m:
            return n_start
        lo, hi = n_start, max(n_start, 1)
        while self.max_sagitta(hi) > sagitta_m:
            lo, hi = hi, hi * 2
            if hi > n_max:
                if self.max_sagitta(n_max) > sagitta_m:
                    return n_max + 1
                hi = n_max
                break
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if self.max_sagitta(mid) <= sagitta_m:
                hi = mid
            else:
                lo = mid
        return hi

    def nearest_point(self, points, s_lo, s_hi, samples: int = 17) -> np.ndarray:
        """The point (..., 3) [m] of the path between shape parameters s_lo and s_hi (...)
        nearest to each of ``points`` (..., 3): exact for a line, on a ``samples``-point
        polyline otherwise."""
        pts = np.asarray(points, dtype=float)
        frac = np.linspace(0.0, 1.0, 2 if self.shape == "line" else samples)
        s = np.asarray(s_lo)[..., None] + frac * (np.asarray(s_hi) - np.asarray(s_lo))[..., None]
        poly = self.point(s)  # (..., samples, 3)
        a, b = poly[..., :-1, :], poly[..., 1:, :]
        d = b - a
        dd = np.maximum(np.sum(d * d, -1), 1e-300)
        t = np.clip(np.sum((pts[..., None, :] - a) * d, -1) / dd, 0.0, 1.0)
        closest = a + t[..., None] * d
        k = np.argmin(np.linalg.norm(pts[..., None, :] - closest, axis=-1), axis=-1)
        return np.take_along_axis(closest, k[..., None, None], axis=-2)[..., 0, :]
