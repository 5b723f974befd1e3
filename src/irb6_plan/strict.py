"""Strict mode: whether a plan is executable as it stands, and why not.

``irb6-plan plan --strict`` refuses (exit 3, nothing written) a plan for which
:func:`strict_failures` gives any reason; the command line only prints them. A plan is not
executable as it stands where the motors cannot follow it at its own times, where a fulcrum
was corrected into the working space, or where the orientation error exceeds DF.
"""

from __future__ import annotations

import numpy as np

__all__ = ["strict_failures"]


def strict_failures(traj, feas) -> list[str]:
    """Why the trajectory ``traj`` is not executable as it stands (empty if it is), one phrase
    a reason: infeasible at its times (``feas``, its :func:`~irb6_plan.feasibility.feasibility`,
    names the worst ratio), corrected into the working space, or an orientation error [deg]
    above DF."""
    out = []
    if not feas.feasible:
        q, axis, ratio, index, t = feas.worst
        out.append(f"the motors cannot follow it at its times (axis {axis} {q.replace('_', ' ')} "
                   f"{ratio:.3g} x its limit at fulcrum {index}, t = {t:.6g} s)")
    if bool(np.any(traj.corrected)):
        out.append(f"{int(np.sum(traj.corrected))} fulcrum(s) were corrected into the working space")
    df = traj.task.effective_df_deg
    worst = float(np.rad2deg(np.max(traj.orientation_error_rad))) if len(traj) else 0.0
    if worst > df:
        k = int(np.argmax(traj.orientation_error_rad)) + 1
        out.append(f"the orientation error {worst:.4g} deg at fulcrum {k} exceeds DF = {df:g} deg")
    return out
