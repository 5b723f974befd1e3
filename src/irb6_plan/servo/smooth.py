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

__all__ = ["Smoothed", "window_s"]


def window_s(limits) -> float:
    """The filter's window T_f [s]: the longest time any of the 10 coordinates needs to swing
    its acceleration from −limit to +limit at its jerk limit (2 · acceleration / jerk)."""
    return float(np.max(2 * limits.acceleration_array() / limits.jerk_array()))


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
