"""Strict mode: whether a plan is executable as it stands, and why not.

``irb6-plan plan --strict`` refuses (exit 3, nothing written) a plan for which
:func:`strict_failures` gives any reason; the command line only prints them. A plan is not
executable as it stands where the motors cannot follow it at its own times, where a fulcrum
was corrected into the working space, or where the orientation error exceeds DF.

Whether the motors can follow it is one decision, the servo stage's: :func:`timing_verdict`
runs :func:`irb6_plan.servo.servo` with ``timing="task"`` (rest at every MFP, the ramps from and
to rest included) and the plan passes exactly when that stream keeps every MFP's time, no span
stretched. ``irb6-plan servo --timing task`` writes the same stream, so the two commands cannot
disagree. (:func:`irb6_plan.feasibility.feasibility`, the peaks of PLAN2's straight spans at the
task's times, is what every ``plan`` prints; it does not decide.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import servo as servo_stage
from .errors import ServoError

__all__ = ["TimingVerdict", "strict_failures", "timing_verdict"]


@dataclass(frozen=True)
class TimingVerdict:
    """The servo stage's answer for a plan at the task's times (``timing="task"``): the spans it
    stretches (:class:`~irb6_plan.summary.Stretch` records, 0-based), or, where it cannot make a
    stream at all, ``refused``: its one-line reason (the :class:`~irb6_plan.errors.ServoError`)."""

    stretches: tuple = ()
    refused: str | None = None

    @property
    def kept(self) -> bool:
        """Every MFP's time kept: no stretch, and a stream was made."""
        return not self.stretches and self.refused is None


def timing_verdict(traj, limits=None) -> TimingVerdict:
    """:class:`TimingVerdict` of the trajectory ``traj`` under ``limits`` (default: the task's,
    as :func:`~irb6_plan.servo.servo` takes them), from the stream that ``servo --timing task``
    writes (its summary's ``stretches``)."""
    try:
        sp = servo_stage.servo(traj, limits=limits, timing="task")
    except ServoError as exc:
        return TimingVerdict(refused=str(exc))
    return TimingVerdict(stretches=tuple(sp.summary.stretches))


def _stretch_words(st) -> str:
    """One stretch as the summaries print it: spans and MFPs from 1, durations [s]."""
    return (f"span {st.span + 1} (MFP {st.mfps[0] + 1} -> {st.mfps[1] + 1}) from {st.task_duration_s:.6g} s "
            f"to {st.duration_s:.6g} s ({st.limiting.replace('_', ' ')})")


def timing_reason(verdict: TimingVerdict) -> str | None:
    """Why the motors cannot follow the plan at its times, by ``verdict`` (None: they can)."""
    if verdict.refused is not None:
        return f"servo --timing task makes no stream of it ({verdict.refused})"
    if not verdict.stretches:
        return None
    more = len(verdict.stretches) - 1
    return ("the motors cannot follow it at its times: servo --timing task, ramps from and to rest included, "
            f"stretches {_stretch_words(verdict.stretches[0])}" + (f" and {more} more span(s)" if more else ""))


def strict_failures(traj, verdict: TimingVerdict | None = None) -> list[str]:
    """Why the trajectory ``traj`` is not executable as it stands (empty if it is), one phrase
    a reason: the servo stage stretches it (``verdict``, its :func:`timing_verdict`, made here
    if not given), corrected into the working space, or an orientation error [deg] above DF."""
    out = []
    why = timing_reason(timing_verdict(traj) if verdict is None else verdict)
    if why:
        out.append(why)
    if bool(np.any(traj.corrected)):
        out.append(f"{int(np.sum(traj.corrected))} fulcrum(s) were corrected into the working space")
    df = traj.task.effective_df_deg
    worst = float(np.rad2deg(np.max(traj.orientation_error_rad))) if len(traj) else 0.0
    if worst > df:
        k = int(np.argmax(traj.orientation_error_rad)) + 1
        out.append(f"the orientation error {worst:.4g} deg at fulcrum {k} exceeds DF = {df:g} deg")
    return out
