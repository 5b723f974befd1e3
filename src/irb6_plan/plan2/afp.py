"""Formula (1): additional fulcrums (AFPs) in the external space between two MFPs.

    Δl_j = min[ 2DF/|ΔΦ|·l, 2DF/|ΔΘ|·l, 2DF/|ΔΨ|·l, 2ΔT/|T_i − T_{i−1}|·l, Δl(d ≤ DP/2) ]

With n = l/Δl pieces this is n = max(|ΔΦ|/2DF, |ΔΘ|/2DF, |ΔΨ|/2DF, |ΔT|/2ΔT, n_sagitta),
rounded up, where the Euler differences are taken the shorter way round. When the two MFPs
differ in orientation only, l is replaced by the largest Euler-angle change: the same n.
AFPs are spaced evenly in arc length (time linear in l); Θ and Ψ change linearly and Φ comes
from the constraint equation (PLAN2-NOTES 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import Tool, solve_phi_for_constraint
from ..paths import SegmentPath
from ..rotations import wrap_angle

__all__ = ["AFPDivision", "afp_divisions", "afp_external"]


@dataclass(frozen=True)
class AFPDivision:
    """The number n of AFP intervals of a segment and each term of formula (1), as counts."""

    n: int
    terms: dict[str, float]

    @property
    def limiting(self) -> str:
        """The term of formula (1) that set n."""
        return max(self.terms, key=lambda k: self.terms[k])


def afp_divisions(path: SegmentPath, euler0, euler1, t0: float, t1: float, dt_s: float,
                  df_rad: float, dp_m: float, n_max: int) -> AFPDivision:
    """Formula (1) as a count of pieces (see the module docstring). ``n_max`` bounds the
    sagitta search; a result above it means the bound would be exceeded."""
    d = np.abs(wrap_angle(np.asarray(euler1, dtype=float) - np.asarray(euler0, dtype=float)))
    terms = {
        "phi": float(d[0] / (2 * df_rad)),
        "theta": float(d[1] / (2 * df_rad)),
        "psi": float(d[2] / (2 * df_rad)),
        "time": abs(t1 - t0) / (2 * dt_s),
    }
    n = max(1, math.ceil(max(terms.values()) - 1e-9))
    if n > n_max:
        return AFPDivision(n, terms | {"sagitta": 0.0})
    n_sag = path.pieces_for_sagitta(dp_m / 2, 1, n_max)
    terms["sagitta"] = float(n_sag) if n_sag > 1 else 0.0
    return AFPDivision(max(n, n_sag), terms)


def afp_external(path: SegmentPath, euler0, euler1, t0: float, t1: float, fractions, tool: Tool):
    """External coordinates of the fulcrums (MFP, AFPs, MFP) of one segment at the given
    fractions of its length (increasing, from 0 to 1; formula (1) gives j/n).

    Returns (s, positions (k, 3) [m], Euler (k, 3) [rad], times (k,) [s], constraint_ok (k,)).
    The end points keep the MFPs' own values exactly.
    """
    e0 = np.asarray(euler0, dtype=float)
    e1 = np.asarray(euler1, dtype=float)
    f = np.asarray(fractions, dtype=float)
    s = path.s_at_length_fraction(f)
    s[0], s[-1] = 0.0, 1.0
    pos = path.point(s)
    pos[0], pos[-1] = path.p0, path.p1
    de = wrap_angle(e1 - e0)
    lin = e0 + f[:, None] * de
    phi, ok = solve_phi_for_constraint(pos, lin[:, 1], lin[:, 2], tool, phi_hint=lin[:, 0])
    euler = np.stack([phi, lin[:, 1], lin[:, 2]], axis=-1)
    euler[0] = e0
    euler[-1] = e0 + de  # the end MFP, whole turns chosen to continue the segment
    ok[0] = ok[-1] = True
    t = t0 + f * (t1 - t0)
    t[-1] = t1
    return s, pos, euler, t, ok
