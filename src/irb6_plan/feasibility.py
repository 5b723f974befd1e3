"""PLAN2's motion against the motors: peak speeds and accelerations at the task's own times.

The measure that the planner's summary carries (``summary.feasibility``) and ``irb6-plan plan``
prints (:func:`irb6_plan.report.format_feasibility`). Between neighbouring fulcrums the motion
is linear in the actuator coordinates, so each span has one velocity and each interior fulcrum
one velocity jump (docs/servo.md). It does not count the ramps from and to rest and decides
nothing: ``--strict`` asks the servo stage's task timing instead
(:func:`irb6_plan.strict.timing_verdict`, the one verdict with ``servo --timing task``). Radians
[rad, rad/s, rad/s²] in the API, degrees in the record.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .limit_quantities import LIMIT_QUANTITIES, QUANTITIES
from .params import CONTROLLER_LIMITS, MotionLimits
from .summary import PEAKS_OF_ORDER, FeasibilityCheck, WorstPeak

__all__ = ["FEASIBILITY_CHUNK", "QUANTITIES", "Feasibility", "feasibility", "feasibility_of"]

# QUANTITIES (limit_quantities): the rows of Feasibility.peak, what each limit bounds.


@dataclass(frozen=True, eq=False)
class Feasibility:
    """Peaks of a trajectory's motion at the task's times against the limits.

    ``peak``, ``limit``, ``index`` and ``t_s`` have shape (4, 5): rows :data:`QUANTITIES`
    (motor speed [rad/s], motor acceleration [rad/s²], link speed [rad/s], link acceleration
    [rad/s²]), columns axes 1..5. ``index`` is the 1-based fulcrum (the CSV's ``index``) where
    the peak lies: for a speed, the fulcrum that starts the span; ``t_s`` its time [s].
    """

    limits: MotionLimits
    peak: np.ndarray
    limit: np.ndarray
    index: np.ndarray
    t_s: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """peak / limit (4, 5): above 1 the motors cannot follow the plan at its times."""
        return self.peak / self.limit

    @property
    def feasible(self) -> bool:
        """Every peak within its limit."""
        return bool(np.all(self.ratio <= 1.0))

    @property
    def worst(self) -> tuple[str, int, float, int, float]:
        """(quantity, axis 1..5, ratio, fulcrum index, time [s]) of the largest ratio."""
        r = self.ratio
        k, j = np.unravel_index(int(np.argmax(r)), r.shape)
        return QUANTITIES[k], int(j) + 1, float(r[k, j]), int(self.index[k, j]), float(self.t_s[k, j])

    def record(self) -> FeasibilityCheck:
        """For the summary and JSON, in file units (degrees)."""
        q, axis, ratio, index, t = self.worst
        deg, ratios = np.rad2deg, self.ratio
        rows = {qq.name: PEAKS_OF_ORDER[qq.order](
                    tuple(deg(self.peak[k]).tolist()), tuple(deg(self.limit[k]).tolist()), tuple(ratios[k].tolist()),
                    tuple(self.index[k].astype(int).tolist()), tuple(self.t_s[k].tolist()))
                for k, qq in enumerate(LIMIT_QUANTITIES)}
        return FeasibilityCheck(self.feasible, WorstPeak(q, axis, ratio, index, t), **rows)

    def as_dict(self) -> dict:
        """:meth:`record` as a dict (``dataclasses.asdict``), for JSON."""
        return dataclasses.asdict(self.record())


FEASIBILITY_CHUNK = 16384
"""Spans a block of :func:`feasibility`'s differences: its temporaries stay a few MB."""


def _fold_argmax(best, x: np.ndarray, offset: int):
    """``(x[j], j + offset)`` per column with j = np.argmax(x, axis=0), folded into ``best``
    (the same of earlier rows) as one argmax over all rows would give: the first NaN, else
    the first largest value."""
    j = np.argmax(x, axis=0)
    val = x[j, np.arange(x.shape[1])]
    if best is None:
        return val, j + offset
    bval, bj = best
    take = (val > bval) | (np.isnan(val) & ~np.isnan(bval))
    return np.where(take, val, bval), np.where(take, j + offset, bj)


def _span_peaks(t: np.ndarray, coords: np.ndarray, chunk: int):
    """(peak |v| a column, its span) and (peak |a| a column, its fulcrum) of :func:`feasibility`,
    ``chunk`` spans at a time: each block takes one fulcrum before it, so that the corner at its
    first fulcrum sees the span before. The same arithmetic element by element as the whole
    arrays: v_k = ΔΘ_k / Δt_k, a at fulcrum k = (v_k − v_(k−1)) / ((Δt_(k−1) + Δt_k)/2), and 0
    at the first fulcrum (no corner); a two-fulcrum plan has no interior corner."""
    spans = len(coords) - 1
    best_v = best_a = None
    for a in range(0, max(spans, 1), chunk):
        b = min(a + chunk, spans)
        lo = max(a - 1, 0)
        dt = np.diff(t[lo:b + 1])
        v = np.diff(coords[lo:b + 1], axis=0) / dt[:, None]  # spans lo .. b - 1
        acc = np.diff(v, axis=0) / (0.5 * (dt[:-1] + dt[1:]))[:, None]  # fulcrums lo + 1 .. b - 1
        if a == 0:
            acc = np.vstack([np.zeros((1, coords.shape[1])), acc])  # row k is fulcrum k
        best_v = _fold_argmax(best_v, np.abs(v[a - lo:]), a)
        best_a = _fold_argmax(best_a, np.abs(acc), a)
    return best_v, best_a


def feasibility(traj, limits: MotionLimits | None = None) -> Feasibility:
    """Peak motor and link speeds and accelerations of a trajectory at its own times.

    PLAN2's motion is linear in the actuator coordinates between neighbouring fulcrums: span k
    has the constant velocity v_k = ΔΘa_k / Δt_k [rad/s]. At fulcrum k the velocity jumps from
    v_(k−1) to v_k; as an acceleration [rad/s²] this is (v_k − v_(k−1)) / ((Δt_(k−1) + Δt_k)/2),
    what a servo sampling at the fulcrum times would see. Accelerations are taken at the
    interior fulcrums: starting from rest and stopping at the ends is the servo stage's
    (:func:`servo` ramps up and down within the limits), not a property of the plan's times.
    Link coordinates Θ' are taken at the fulcrums the same way (their span velocity is the
    mean over the span). ``limits`` defaults to the task's.
    """
    lim = limits if limits is not None else getattr(traj.task, "limits", CONTROLLER_LIMITS)
    return feasibility_of(traj.t_s, traj.actuator_rad, traj.link_rad, lim)


def feasibility_of(t_s, actuator_rad, link_rad, limits: MotionLimits) -> Feasibility:
    """:func:`feasibility` of the arrays themselves: times (n,) [s], actuator and link
    coordinates (n, 5) [rad], against ``limits``."""
    lim = limits
    t = np.asarray(t_s, dtype=float)
    # (peak, where) of the speeds and of the accelerations of each coordinate
    found = {name: _span_peaks(t, np.asarray(coords), FEASIBILITY_CHUNK)
             for name, coords in (("motor", actuator_rad), ("link", link_rad))}
    peak = np.array([found[q.coordinate][q.order - 1][0] for q in LIMIT_QUANTITIES])
    idx = np.array([found[q.coordinate][q.order - 1][1] for q in LIMIT_QUANTITIES])
    limit = np.array([lim.of(q) for q in LIMIT_QUANTITIES])
    return Feasibility(limits=lim, peak=peak, limit=limit, index=idx + 1, t_s=t[idx])


# --------------------------------------------------------------------------- geometry
