"""A time law made smooth to the jerk by a moving average of s(t) (docs/servo.md).

The time-optimal law is bang-bang in s̈: its acceleration steps. Averaging s(t) over a window
T_f (a FIR filter, as Biagiotti & Melchiorri build jerk-limited profiles),

    s_f(t) = (1/T_f) ∫_(t−T_f)^t s(τ) dτ,   ṡ_f = (s(t) − s(t−T_f)) / T_f,   s̈_f = (ṡ(t) − ṡ(t−T_f)) / T_f,

makes s̈_f continuous, zero at both ends (the law rests before and after), and its derivative
s⃛_f = (s̈(t) − s̈(t−T_f)) / T_f bounded. Only the time law is filtered: the setpoints stay on
the path. The motion takes T_f longer. Times [s], the path parameter s dimensionless.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PLATEAU_ROUNDS", "Smoothed", "window_s", "with_plateaus"]

PLATEAU_ROUNDS = 4
"""How many times :func:`with_plateaus` looks again for peaks of ṡ whose cruise is too short
(a cruise that reaches a neighbouring peak's slope merges the two)."""


def window_s(limits) -> float:
    """The shortest window T_f [s] the filter may use: the longest time any of the 10 coordinates
    needs to reach its acceleration limit from zero at its jerk limit (acceleration / jerk).
    A window that long keeps the jerk within its limit where the law's acceleration steps by
    at most one limit, which :func:`with_plateaus` makes so at every peak of ṡ."""
    return float(np.max(limits.acceleration_array() / limits.jerk_array()))


def _signs(u: np.ndarray) -> np.ndarray:
    """Per interval of a law: +1 where it speeds up, -1 where it slows down, 0 where it cruises."""
    eps = 1e-9 * max(float(np.abs(u).max(initial=0.0)), 1e-300)
    return np.where(u > eps, 1, np.where(u < -eps, -1, 0))


def _short_peaks(law, tf: float):
    """The peaks of ṡ (speeding up, then perhaps a cruise, then slowing down) whose cruise lasts
    less than tf [s]: for each, the grid points of its left slope's foot, of its top's first
    and last point and of its right slope's foot (x = ṡ² monotone on each slope)."""
    sg = _signs(law.u)
    idx = np.arange(len(sg))
    nz = np.flatnonzero(sg)
    k = np.flatnonzero((sg[nz[:-1]] > 0) & (sg[nz[1:]] < 0))
    top_a, top_b = nz[k] + 1, nz[k + 1]
    keep = law.t[top_b] - law.t[top_a] < tf
    top_a, top_b = top_a[keep], top_b[keep]
    last_down = np.maximum.accumulate(np.where(sg < 0, idx, -1))  # the last interval slowing down, so far
    next_up = np.minimum.accumulate(np.where(sg > 0, idx, len(sg))[::-1])[::-1]
    return last_down[top_a - 1] + 1, top_a, top_b, next_up[top_b]


def _cruise_level(s, x, foot_a, a, b, foot_b, tf: float) -> float:
    """The ṡ² [1/s²] at which a peak cut flat cruises for tf [s]: the cruise runs from the left
    slope to the right one, (s_hi − s_lo)/√x_c = tf, both slopes linear in x between their points;
    the higher foot's x when even that cruise is shorter (the cut then reaches the next slope)."""
    xl, sl = x[foot_a:a + 1], s[foot_a:a + 1]
    xr, sr = x[b:foot_b + 1][::-1], s[b:foot_b + 1][::-1]
    cand = np.sort(np.concatenate([xl, xr]))
    cand = cand[(cand >= max(xl[0], xr[0])) & (cand <= min(xl[-1], xr[-1]))]
    span = np.interp(cand, xr, sr) - np.interp(cand, xl, sl)
    with np.errstate(divide="ignore"):
        dur = np.where(cand > 0, span / np.sqrt(np.maximum(cand, 1e-300)), np.inf)
    ok = np.flatnonzero(dur >= tf)
    if not len(ok):
        return float(cand[0]) if len(cand) else float(x[a])
    j = int(ok[-1])
    if j == len(cand) - 1:
        return float(cand[j])
    x0, x1 = float(cand[j]), float(cand[j + 1])  # span linear in x between: α + β x = tf √x
    beta = (span[j + 1] - span[j]) / (x1 - x0) if x1 > x0 else 0.0
    alpha = span[j] - beta * x0
    if beta >= 0.0:
        return x0
    y = (tf - np.sqrt(tf * tf - 4 * alpha * beta)) / (2 * beta)
    return float(np.clip(y * y, x0, x1))


def with_plateaus(law, tf: float):
    """The law with every peak of ṡ cut flat so that it cruises (s̈ = 0) for tf [s] at least
    where s̈ changes sign from speeding up to slowing down: its acceleration then steps by at
    most one limit at a time, and a moving average over tf keeps its jerk within the limit.
    The slopes are the law's own, up to where they meet the cruise (the cut's ends are added
    to its grid); a law of the same class as ``law`` (its constructor takes s and ṡ)."""
    for _ in range(PLATEAU_ROUNDS):
        feet_a, tops_a, tops_b, feet_b = _short_peaks(law, tf * (1 + 1e-6))
        if not len(tops_a):
            return law
        s, x = law.s, law.sd**2
        cut, new_s = x.copy(), []
        for fa, a, b, fb in zip(feet_a, tops_a, tops_b, feet_b, strict=True):
            xc = _cruise_level(s, x, fa, a, b, fb, tf * (1 + 1e-6))
            lo = float(np.interp(xc, x[fa:a + 1], s[fa:a + 1]))
            hi = float(np.interp(xc, x[b:fb + 1][::-1], s[b:fb + 1][::-1]))
            inside = (s > lo) & (s < hi)
            cut[inside] = np.minimum(cut[inside], xc)
            new_s += [(lo, xc), (hi, xc)]
        extra = np.array(new_s)
        gap = 1e-12 * (s[-1] - s[0])
        near = np.abs(s[np.clip(np.searchsorted(s, extra[:, 0]), 0, len(s) - 1)] - extra[:, 0]) <= gap
        near |= np.abs(s[np.clip(np.searchsorted(s, extra[:, 0]) - 1, 0, len(s) - 1)] - extra[:, 0]) <= gap
        extra = extra[~near]
        order = np.argsort(np.concatenate([s, extra[:, 0]]), kind="stable")
        law = type(law)(np.concatenate([s, extra[:, 0]])[order], np.sqrt(np.concatenate([cut, extra[:, 1]])[order]))
    return law


class Smoothed:
    """The law ``base`` (a :class:`~irb6_plan.servo.timelaw` law: grid ``s``, ``sd``, constant
    s̈ ``u`` per interval of duration ``dt`` from the times ``t``) averaged over ``tf`` [s]."""

    def __init__(self, base, tf: float) -> None:
        self.base, self.tf = base, float(tf)
        dt = base.dt
        piece = base.s[:-1] * dt + base.sd[:-1] * dt**2 / 2 + base.u * dt**3 / 6
        self._integral = np.concatenate([[0.0], np.cumsum(piece)])  # ∫_0^t_i s dτ

    @property
    def duration(self) -> float:
        return self.base.duration + self.tf

    def scaled(self, c: float) -> Smoothed:
        """The same motion c times slower (speeds / c, accelerations / c², jerks / c³)."""
        return Smoothed(self.base.scaled(c), self.tf * c)

    def _raw(self, t: np.ndarray):
        """The base law at times t, held at rest outside it: ∫_0^t s, s, ṡ, s̈."""
        b = self.base
        d = b.duration
        tc = np.clip(t, 0.0, d)
        i = np.clip(np.searchsorted(b.t, tc, side="right") - 1, 0, len(b.dt) - 1)
        tau = tc - b.t[i]
        s, sd, sdd = b.sample(tc)
        integral = self._integral[i] + b.s[i] * tau + b.sd[i] * tau**2 / 2 + b.u[i] * tau**3 / 6
        integral = integral + np.where(t < 0, t, 0.0) * b.s[0] + np.where(t > d, t - d, 0.0) * b.s[-1]
        out = (t < 0) | (t > d)
        sd, sdd = np.where(out, 0.0, sd), np.where(out, 0.0, sdd)
        return integral, s, sd, sdd

    def sample(self, t):
        """s, ṡ [1/s] and s̈ [1/s²] at times t [s] from the start (clipped to its ends)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        i1, s1, v1, _ = self._raw(t)
        i0, s0, v0, _ = self._raw(t - self.tf)
        s = np.clip((i1 - i0) / self.tf, s0, s1)
        return s, (s1 - s0) / self.tf, (v1 - v0) / self.tf

    def jerk(self, t) -> np.ndarray:
        """s⃛ [1/s³] at times t [s] (a step where the base law's s̈ steps)."""
        t = np.asarray(t, dtype=float)
        return (self._raw(t)[3] - self._raw(t - self.tf)[3]) / self.tf

    def dense(self, per: int = 4):
        """s, ṡ, s̈ and the time weight at times uniform over the law, ``per`` per interval of
        the base law's grid on average, for measuring it."""
        n = per * len(self.base.dt)
        t = np.linspace(0.0, self.duration, n + 1)
        s, sd, sdd = self.sample(t)
        w = np.full(n + 1, self.duration / n)
        w[-1] = 0.0
        return s, sd, sdd, w

    def time_at(self, s) -> np.ndarray:
        """When the law reaches the path parameters s [s from its start]."""
        t = np.linspace(0.0, self.duration, 16 * len(self.base.dt) + 1)
        return np.interp(s, self.sample(t)[0], t)
