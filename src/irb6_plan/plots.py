"""The paper's figures as matplotlib plots, of a :class:`~irb6_plan.trajectory.Trajectory`
(:func:`plot_trajectory`) or of a :class:`~irb6_plan.servo.Setpoints` (:func:`plot_setpoints`);
:func:`write_plot` writes either's sheet. DP, the arm's limits and the motion limits are the
object's own; :func:`plot_columns` and :func:`plot_servo_columns` draw from columns.

One sheet: on the left Figure 7a (x, y, z against t), the deviation of each fulcrum from the
ideal path per axis (position − ideal: Figure 7a's 5 cm ramp is flat on a 1.6 m axis, its
deviations are not), Figure 7b (Φ, Θ, Ψ), Figure 8 (Θa1..Θa5) and the distance of each fulcrum
from the ideal path against the tube radius DP/2 and, under them, the smallest Jacobian singular
value along the path from 0; on the right the link coordinates Θ'1..Θ'5, each in the band of its
limits and titled with its distance from its nearest limit. Every panel has the same time axis,
labelled under each column's bottom panel. σ_min has the singular states as thin bars beneath
it (they do not hide the curve when every fulcrum is singular). MFPs, AFPs and AIFPs have their own markers.

This module imports matplotlib (pyplot, for the figures) and leaves its backend alone (a
notebook keeps its inline figures); the command line chooses Agg itself.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .errors import printable
from .limit_quantities import LIMIT_QUANTITIES
from .params import IRB6
from .setpoints import SETPOINT_RATE_COLUMNS, Setpoints
from .setpoints_io import setpoint_limits
from .summary import KIND_AFP, KIND_AIFP, KIND_MFP
from .trajectory_columns import SETPOINT_TABLE, columns_of, name_of, names_of
from .trajectory_io import atomic_write

__all__ = ["plot_columns", "plot_servo_columns", "plot_setpoints", "plot_trajectory", "write_plot",
           "write_servo_plot"]

MARKERS = {KIND_MFP: ("o", 36, "#d62728"), KIND_AFP: ("s", 10, "#1f77b4"), KIND_AIFP: (".", 4, "#2ca02c")}
_TIME, _KIND, _TUBE, _PATH, _SIGMA = (name_of(f) for f in ("t_s", "kind", "tube_distance_m", "path_distance_m",
                                                            "sigma_min"))
"""The columns the sheet draws by name (:mod:`irb6_plan.trajectory_columns`: the record's fields)."""
STATE_BAR = 0.045
"""Height of one singular state's bar on the σ_min panel, as a share of the panel's height."""
STATE_COLOURS = {"stretched": "#d62728", "column_roll_aligned": "#8c564b", "roll_vertical": "#9467bd",
                 "flange_on_axis": "#e377c2", "theta5_double": "#17becf"}


def plot_columns(cols: dict, dp_m: float | None = None, title: str = "", limits=None):
    """A matplotlib Figure of the sheet for CSV-like columns (the trajectory's columns,
    :data:`irb6_plan.trajectory_columns.TRAJECTORY_COLUMNS`). ``limits``: the
    :class:`~irb6_plan.params.JointLimits` drawn as bands (default the IRb-6's, ``IRB6.limits``).
    Axes are named by their label (``fig.axes[i].get_label()``): position, deviation,
    orientation, actuators, distance, link1..link5, sigma."""
    import matplotlib.pyplot as plt  # matplotlib: slow to import, only plots need it

    limits = IRB6.limits if limits is None else limits
    # Six panels on the left, five on the right, all on one time axis of the same width (each
    # column labels it under its bottom panel): 30 mosaic rows, 5 a left panel, 6 a right one.
    left = ["position", "deviation", "orientation", "actuators", "distance", "sigma"]
    right = [f"link{i}" for i in range(1, 6)]
    mosaic = [[left[r // 5], right[r // 6]] for r in range(30)]
    fig, ax_of = plt.subplot_mosaic(mosaic, figsize=(15, 18), sharex=True, constrained_layout=True,
                                    gridspec_kw={"width_ratios": [3, 2]})
    for name, ax in ax_of.items():
        ax.set_label(name)
    if title:
        fig.suptitle(printable(title))  # a file name may hold ESC
    _lines(ax_of["position"], cols, "position_m", "position [m]")
    ax_of["position"].set_title("Figure 7a: task position x, y, z")
    _deviation(ax_of["deviation"], cols, dp_m)
    _lines(ax_of["orientation"], cols, "euler_rad", "orientation [deg]", unwrap=True)
    ax_of["orientation"].set_title("Figure 7b: task orientation Φ, Θ, Ψ (unwrapped: whole turns added for continuity)")
    _lines(ax_of["actuators"], cols, "actuator_rad", "actuators [deg]")
    ax_of["actuators"].set_title("Figure 8: actuator natural coordinates Θa1..Θa5")
    _distance_panel(ax_of["distance"], cols, dp_m)
    _link_panels(ax_of, cols, limits)
    _sigma_panel(ax_of["sigma"], cols)
    return fig


def _lines(ax, cols: dict, field: str, unit: str, unwrap: bool = False) -> None:
    """The columns of the trajectory's ``field`` against t, each labelled with its symbol."""
    for c in columns_of(field):
        y = np.unwrap(cols[c.name], period=360.0) if unwrap else cols[c.name]
        ax.plot(cols[_TIME], y, lw=1, label=c.symbol)
    ax.set_ylabel(unit)
    ax.legend(loc="best", fontsize=8)


def _distance_panel(ax, cols: dict, dp_m: float | None) -> None:
    """Each fulcrum's distance from the ideal path [m] (an AIFP's from its chord), log scale,
    against the tube radius DP/2."""
    t, kind = cols[_TIME], cols[_KIND]
    floor = 1e-15  # exact zeros (AFPs lie on the path by construction) are drawn here
    d = np.maximum(np.where(kind == KIND_AIFP, cols[_TUBE], cols[_PATH]), floor)
    for k, (m, size, colour) in MARKERS.items():
        sel = kind == k
        if sel.any():
            ax.scatter(t[sel], d[sel], s=size, marker=m, color=colour, label=k)
    if dp_m is not None:
        ax.axhline(dp_m / 2, color="k", ls="--", lw=1, label="tube radius DP/2")
    ax.set_yscale("log")
    ax.set_ylabel("distance [m]")
    ax.set_title("distance from the ideal path (AIFPs: from their chord; 0 drawn at 1e-15 m)")
    ax.legend(loc="best", fontsize=8)


def _link_panels(ax_of: dict, cols: dict, limits) -> None:
    """Θ'1..Θ'5 in the bands of ``limits`` (the IRp-6's Θ'5 band moves with Θ'4)."""
    t = cols[_TIME]
    link = names_of("link_rad")
    for i in range(4):
        _link_panel(ax_of[f"link{i + 1}"], t, cols[link[i]], i,
                    np.rad2deg(limits.lower_array[i]), np.rad2deg(limits.upper_array[i]))
    if limits.roll_coupling:  # the IRp-6: Θ'5's interval moves with Θ'4 (JointLimits.theta5_bounds)
        lo5, hi5 = limits.theta5_bounds(np.deg2rad(np.asarray(cols[link[3]], dtype=float)))
        _link_panel(ax_of["link5"], t, cols[link[4]], 4, np.rad2deg(lo5), np.rad2deg(hi5),
                    coupled=(limits.roll_coupling, np.rad2deg(limits.lower[4]), np.rad2deg(limits.upper[4])))
    else:
        _link_panel(ax_of["link5"], t, cols[link[4]], 4, np.rad2deg(limits.lower[4]),
                    np.rad2deg(limits.upper[4]))


def _deviation(ax, cols: dict, dp_m: float | None) -> None:
    """Position − ideal point per axis [mm], with ±DP/2."""
    names = names_of("ideal_m")
    ax.set_title("deviation from the ideal path per axis: position − ideal point")
    if not all(n in cols for n in names):
        ax.text(0.5, 0.5, f"no {', '.join(names)} columns in this file", ha="center", va="center",
                transform=ax.transAxes)
        return
    t = cols[_TIME]
    dev = np.stack([cols[p] - cols[i] for p, i in zip(names_of("position_m"), names, strict=True)], -1) * 1e3
    for k, (axis, colour) in enumerate(zip("xyz", ("C0", "C1", "C2"), strict=True)):
        ax.plot(t, dev[:, k], lw=1, color=colour, label=f"Δ{axis}")
    if len(dev):
        ax.set_title("deviation from the ideal path per axis: position − ideal point "
                     f"(largest {np.abs(dev).max():.3g} mm)")
    if dp_m is not None:
        for sign in (-1, 1):
            ax.axhline(sign * dp_m / 2 * 1e3, color="k", ls="--", lw=0.8, label="± DP/2" if sign > 0 else None)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_ylabel("deviation [mm]")
    ax.legend(loc="best", fontsize=8)


def _link_panel(ax, t, y_deg, i: int, lo, hi, coupled=None) -> None:
    """Θ'i against t inside the band of its limits [deg], with the nearest approach to a limit.
    ``lo``, ``hi``: numbers, or arrays over t for a band that moves (``coupled`` = (c, lower,
    upper): Θ'5 + c·Θ'4 in [lower, upper] [deg])."""
    lo_t = np.broadcast_to(np.asarray(lo, dtype=float), np.shape(t))
    hi_t = np.broadcast_to(np.asarray(hi, dtype=float), np.shape(t))
    if coupled is None:
        ax.axhspan(float(lo), float(hi), color="#2ca02c", alpha=0.10, lw=0, label="within the limits")
        for v in (lo, hi):
            ax.axhline(v, color="#2ca02c", ls="--", lw=0.8)
    else:
        ax.fill_between(t, lo_t, hi_t, color="#2ca02c", alpha=0.10, lw=0,
                        label="within the limits (they move with Θ'4)")
        for v in (lo_t, hi_t):
            ax.plot(t, v, color="#2ca02c", ls="--", lw=0.8)
    ax.plot(t, y_deg, lw=1.2, color="C0", label=f"Θ'{i + 1}")
    if len(t):
        low, high = float(np.min(lo_t)), float(np.max(hi_t))
        pad = 0.06 * (high - low)
        ax.set_ylim(min(low, float(np.min(y_deg))) - pad, max(high, float(np.max(y_deg))) + pad)
        margin = float(min(np.min(y_deg - lo_t), np.min(hi_t - y_deg)))
        shown = f"{margin:.3g}° from its nearest limit" if margin >= 0 else f"BEYOND a limit by {-margin:.3g}°"
    else:
        shown = "no rows"
    if coupled is None:
        ax.set_title(f"Θ'{i + 1} in its limits [{float(lo):g}°, {float(hi):g}°]: {shown}", fontsize=9)
    else:
        c, a, b = coupled
        ax.set_title(f"Θ'{i + 1} in its limits, which move with Θ'4 (Θ'5 + {c:.4g}·Θ'4 in [{a:.6g}°, {b:.6g}°]):\n"
                     f"{shown}", fontsize=9)
    ax.set_ylabel(f"Θ'{i + 1} [deg]")
    if i == 4:
        ax.set_xlabel("t [s]")
    ax.ticklabel_format(axis="y", useOffset=False)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) row of each run of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(int)
    starts = np.flatnonzero(np.diff(m) == 1)
    ends = np.flatnonzero(np.diff(m) == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _sigma_panel(ax, cols: dict) -> None:
    """σ_min from 0 (no offset notation), the Θ'5 window jumps shaded, and each singular state
    as a thin bar along the bottom over the fulcrums that have it (from the middles to their
    neighbours, so a lone fulcrum has a visible width)."""
    t = cols[_TIME]
    sig = cols[_SIGMA]
    ax.plot(t, sig, lw=1, color="#444444", label="σ_min of the 6x5 Jacobian")
    kind = cols[_KIND]
    main = np.flatnonzero(kind != KIND_AIFP)
    big = np.abs(np.diff(cols[names_of("link_rad")[4]][main])) > 180.0
    for k, (a, b) in enumerate(zip(main[:-1][big], main[1:][big], strict=True)):
        ax.axvspan(t[a], t[b], color="#ff7f0e", alpha=0.4, label="Θ'5 window jump" if k == 0 else None)
    states = cols.get(names_of("states")[0])
    if states is not None and len(t):
        names = [str(s).split("+") if s else [] for s in states]
        present = [n for n in STATE_COLOURS if any(n in row for row in names)]
        order = np.argsort(t, kind="stable")
        ts = t[order]
        edges = np.concatenate([[ts[0]], 0.5 * (ts[1:] + ts[:-1]), [ts[-1]]])
        for level, state in enumerate(present):
            mask = np.array([state in names[j] for j in order])
            spans = [(edges[a], max(edges[b + 1] - edges[a], 1e-9)) for a, b in _runs(mask)]
            ax.broken_barh(spans, (level * STATE_BAR * 1.2, STATE_BAR), transform=ax.get_xaxis_transform(),
                           color=STATE_COLOURS[state], label=f"singular: {state.replace('_', ' ')}")
        unknown = sorted({n for row in names for n in row} - set(STATE_COLOURS))
        if unknown:
            ax.text(0.99, 0.98, "also: " + ", ".join(unknown), ha="right", va="top", transform=ax.transAxes)
    top = float(np.nanmax(sig)) if len(sig) else 1.0
    ax.set_ylim(0.0, 1.12 * top if top > 0 else 1.0)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_ylabel("σ_min")
    ax.set_xlabel("t [s]")
    ax.set_title("smallest Jacobian singular value (Pinocchio), from 0; singular states as bars beneath")
    ax.legend(loc="upper right", fontsize=8)


def _jerk_deg_s3(cols: dict):
    """The stream's jerk as a controller sees it: the third differences of the positions at the
    period, (p[k+1] − 3 p[k] + 3 p[k−1] − p[k−2]) / h³ [deg/s³], at the middle of its four
    setpoints; motors (Θa, ``act*_deg``) and links (Θ', ``link*_deg``), each (m − 3, 5), and their
    times [s]."""
    t = np.asarray(cols[name_of("t_s", SETPOINT_TABLE)], dtype=float)
    h = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    out = []
    for field in ("actuator_rad", "link_rad"):
        p = np.stack([np.asarray(cols[n], dtype=float) for n in names_of(field, SETPOINT_TABLE)], axis=-1)
        out.append(np.diff(p, n=3, axis=0) / h**3)
    return 0.5 * (t[:-3] + t[3:]), out[0], out[1]


def _jerk_limits_deg(limits):
    """The motor and link jerk limits [deg/s³] (2, 5) of ``limits``, or None where it has none."""
    jerk = getattr(limits, "jerk_array", None)
    return None if jerk is None else np.rad2deg(np.asarray(jerk(), dtype=float)).reshape(2, 5)


def _jerk_panel(ax, tj, jerks, lim, i: int) -> None:
    """Axis ``i``'s motor and link jerk (:func:`_jerk_deg_s3`) as signed fractions of their
    limits ``lim`` (2, 5) [deg/s³], or in deg/s³ where there are none."""
    for k, (colour, label) in enumerate((("#1f77b4", f"motor Θa{i + 1}"), ("#ff7f0e", f"link Θ'{i + 1}"))):
        if lim is None:
            ax.plot(tj, jerks[k][:, i], lw=1, color=colour, label=f"{label} [deg/s³]")
        else:
            ax.plot(tj, jerks[k][:, i] / lim[k, i], lw=1, color=colour,
                    label=f"{label} (limit {lim[k, i]:.6g} deg/s³)")
    if lim is not None:
        for y in (-1.0, 1.0):
            ax.axhline(y, color="k", ls="--", lw=0.8)
    ax.set_ylabel(f"axis {i + 1}: / limit" if lim is not None else f"axis {i + 1}: deg/s³")
    ax.legend(loc="lower right", fontsize=7)


def plot_servo_columns(cols: dict, limits, title: str = ""):
    """A Figure of a setpoint stream (columns of ``irb6-plan servo``'s CSV): for each axis, its
    motor and link speed (left), acceleration (middle) and jerk (right: third differences of the
    positions at the period, :func:`_jerk_deg_s3`), each as a signed fraction of its limit
    (``limits``: a :class:`~irb6_plan.params.MotionLimits`), so that the limits are the lines ±1;
    the jerk in deg/s³ where ``limits`` has no jerk limits."""
    import matplotlib.pyplot as plt  # matplotlib: slow to import, only plots need it

    t = cols[name_of("t_s", SETPOINT_TABLE)]
    fig, axes = plt.subplots(5, 3, figsize=(17, 13), sharex=True, constrained_layout=True)
    if title:
        fig.suptitle(f"{title}: speed, acceleration and jerk of each axis against its limits")
    for j, order in enumerate((1, 2)):  # speeds left, accelerations in the middle
        motor, link = (next(q for q in LIMIT_QUANTITIES if q.order == order and q.coordinate == c)
                       for c in ("motor", "link"))
        for i in range(5):
            ax = axes[i, j]
            for q, colour, label in ((motor, "#1f77b4", f"motor Θa{i + 1}"), (link, "#ff7f0e", f"link Θ'{i + 1}")):
                name = SETPOINT_RATE_COLUMNS[q.name][i]
                lim_deg = np.rad2deg(limits.of(q)[i])
                if name in cols:  # a link rate column may be missing in an older file
                    ax.plot(t, cols[name] / lim_deg, lw=1, color=colour,
                            label=f"{label} (limit {lim_deg:.6g} {q.shown_unit})")
            for y in (-1.0, 1.0):
                ax.axhline(y, color="k", ls="--", lw=0.8)
            ax.set_ylabel(f"axis {i + 1}: / limit")
            ax.legend(loc="lower right", fontsize=7)
    tj, *jerks = _jerk_deg_s3(cols)
    lim = _jerk_limits_deg(limits)
    for i in range(5):
        _jerk_panel(axes[i, 2], tj, jerks, lim, i)
    for ax, what in zip(axes[0], ("speed", "acceleration", "jerk"), strict=True):
        ax.set_title(f"{what} / its limit" if what != "jerk" or lim is not None else "jerk (no limit given)")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def plot_trajectory(traj, dp_m: float | None = None, title: str = "", limits=None):
    """The sheet (:func:`plot_columns`) of a :class:`~irb6_plan.trajectory.Trajectory`: its task's
    DP (``dp_m`` overrides it) and its robot's joint limits (``limits`` overrides them)."""
    task = traj.task
    return plot_columns(traj.columns(), task.generation.dp_m if dp_m is None else dp_m, title,
                        task.robot.limits if limits is None else limits)


def plot_setpoints(setpoints, limits=None, title: str = ""):
    """The speed and acceleration sheet (:func:`plot_servo_columns`) of a
    :class:`~irb6_plan.servo.Setpoints`, against the limits it was made with (``limits``, a
    :class:`~irb6_plan.params.MotionLimits`, overrides them)."""
    return plot_servo_columns(setpoints.columns(), setpoint_limits(setpoints) if limits is None else limits, title)


def write_servo_plot(setpoints, path: str | Path, limits=None, title: str = "") -> Path:
    """Write :func:`plot_setpoints` to ``path`` (PNG, PDF or SVG by suffix), atomically."""
    return _save(plot_setpoints(setpoints, limits, title), path)


def write_plot(source, path: str | Path, title: str = "", dp_m: float | None = None, limits=None) -> Path:
    """Write the sheet of a :class:`~irb6_plan.trajectory.Trajectory` (:func:`plot_trajectory`;
    ``dp_m``, ``limits``: :class:`~irb6_plan.params.JointLimits`) or of a
    :class:`~irb6_plan.servo.Setpoints` (:func:`write_servo_plot`; ``limits``:
    :class:`~irb6_plan.params.MotionLimits`) to ``path`` (PNG, PDF or SVG by suffix), atomically."""
    if isinstance(source, Setpoints):
        return write_servo_plot(source, path, limits, title=title)
    return _save(plot_trajectory(source, dp_m, title, limits), path)


def _save(fig, path) -> Path:

    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    import matplotlib.pyplot as plt  # matplotlib: slow to import, only plots need it

    plt.close(fig)
    return atomic_write(p, lambda fh: fh.write(buf.getvalue()))
