"""Formula (1): additional fulcrums (AFPs) in the external space between two MFPs.

    Δl_j = min[ 2DF/|ΔΦ|·l, 2DF/|ΔΘ|·l, 2DF/|ΔΨ|·l, 2ΔT/|T_i − T_{i−1}|·l, Δl(d ≤ DP/2) ]

With n = l/Δl pieces this is n = max(|ΔΦ|/2DF, |ΔΘ|/2DF, |ΔΨ|/2DF, |ΔT|/2ΔT, n_sagitta),
rounded up, where the Euler differences are taken the shorter way round. When the two MFPs
differ in orientation only, l is replaced by the largest Euler-angle change: the same n.
AFPs are spaced evenly in arc length (time linear in l); Θ and Ψ change linearly and Φ comes
from the constraint equation (docs/plan2.md, section 2).

The Euler differences here are the MFPs'; Φ of the AFPs comes from the constraint and is not
linear, so the planner then halves every AFP interval across which an Euler angle of the
AFPs themselves (Φ included) changes by more than 2·DF (:func:`euler_steps_exceed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import Tool, solve_phi_for_constraint
from ..kinematics.arrays import row_any
from ..paths import SegmentPath
from ..rotations import wrap_angle

__all__ = ["AFPDivision", "HALF_TURN_TIE_RAD", "afp_divisions", "afp_external", "euler_steps_exceed",
           "euler_travel"]

HALF_TURN_TIE_RAD = 1e-9
"""Euler differences within this of an exact half turn [rad] are ties: the shorter way is
undefined and the Θ'5 window policy decides (docs/plan2.md); the default goes the negative way."""


def euler_travel(euler0, euler1) -> np.ndarray:
    """The change of Φ, Θ, Ψ [rad] from one MFP to the next, the shorter way round; an exact
    half turn (within :data:`HALF_TURN_TIE_RAD`) is −π, whatever floating point gives."""
    d = wrap_angle(np.asarray(euler1, dtype=float) - np.asarray(euler0, dtype=float))
    return np.where(np.abs(np.abs(d) - np.pi) < HALF_TURN_TIE_RAD, -np.pi, d)


def euler_steps_exceed(euler, df_rad: float) -> np.ndarray:
    """Which intervals between neighbouring fulcrums (k − 1,) change an Euler angle (k, 3)
    [rad] by more than 2·DF (the bound of formula (1))."""
    step = np.abs(wrap_angle(np.diff(np.asarray(euler, dtype=float), axis=0)))
    return row_any(step > 2.0 * df_rad * (1 + 1e-9))


@dataclass(frozen=True)
class AFPDivision:
    """The number n of AFP intervals of a segment and each term of formula (1), as counts."""

    n: int
    terms: dict[str, float]

    @property
    def limiting(self) -> str:
        """The term of formula (1) that set n."""
        return max(self.terms, key=lambda k: self.terms[k])


def afp_divisions(path: SegmentPath, travel, t0: float, t1: float, dt_s: float,
                  df_rad: float, dp_m: float, n_max: int) -> AFPDivision:
    """Formula (1) as a count of pieces (see the module docstring); ``travel`` is the change
    of Φ, Θ, Ψ [rad] (:func:`euler_travel`, or the other way round where the Θ'5 window
    policy turns the roll back). ``n_max`` bounds the sagitta search; a result above it means
    the bound would be exceeded."""
    d = np.abs(np.asarray(travel, dtype=float))
    terms = {
        "phi": float(d[0] / (2 * df_rad)),
        "theta": float(d[1] / (2 * df_rad)),
        "psi": float(d[2] / (2 * df_rad)),
        "time": abs(t1 - t0) / (2 * dt_s),
    }
    top = max(terms.values())
    # A tiny DF or dT (or a huge time span) makes a term inf: that is more than any bound.
    n = max(1, math.ceil(top - 1e-9)) if top < 2.0**62 else 2**62
    if n > n_max:
        return AFPDivision(n, terms | {"sagitta": 0.0})
    n_sag = path.pieces_for_sagitta(dp_m / 2, 1, n_max)
    terms["sagitta"] = float(n_sag) if n_sag > 1 else 0.0
    return AFPDivision(max(n, n_sag), terms)


def afp_external(path: SegmentPath, euler0, travel, t0: float, t1: float, fractions, tool: Tool):
    """External coordinates of AFPs of one segment at fractions of its length in (0, 1)
    (formula (1) gives j/n; refinements add midpoints): the ideal points of the path, Θ and Ψ
    linear from the first MFP's ``euler0`` along ``travel`` [rad], Φ from the constraint
    (its continuous branch, also where Θ is exactly 0° or 180°), time linear in length.

    Returns (s, positions (k, 3) [m], Euler (k, 3) [rad], times (k,) [s], constraint_ok (k,)).
    """
    e0 = np.asarray(euler0, dtype=float)
    f = np.asarray(fractions, dtype=float)
    s = path.s_at_length_fraction(f)
    pos = path.point(s)
    lin = e0 + f[:, None] * np.asarray(travel, dtype=float)
    phi, ok = solve_phi_for_constraint(pos, lin[:, 1], lin[:, 2], tool, phi_hint=lin[:, 0], vertical="limit")
    euler = np.stack([phi, lin[:, 1], lin[:, 2]], axis=-1)
    t = t0 + f * (t1 - t0)
    return s, pos, euler, t, ok
