"""The paper's figures as matplotlib plots, from a trajectory's columns.

One sheet of five panels: Figure 7a (x, y, z against t), Figure 7b (Φ, Θ, Ψ against t),
Figure 8 (Θa1..Θa5 against t), the distance of each fulcrum from the ideal path against the
tube radius DP/2, and the smallest Jacobian singular value along the path with the singular
states marked. MFPs, AFPs and AIFPs have their own markers. matplotlib is imported here only
(with the non-interactive Agg backend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_columns", "plot_servo_columns", "write_plot", "write_servo_plot"]

MARKERS = {"MFP": ("o", 36, "#d62728"), "AFP": ("s", 10, "#1f77b4"), "AIFP": (".", 4, "#2ca02c")}


def plot_columns(cols: dict, dp_m: float | None = None, title: str = ""):
    """A matplotlib Figure of the five panels for CSV-like columns (see trajectory.COLUMNS)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = cols["t_s"]
    kind = cols["kind"]
    fig, axes = plt.subplots(5, 1, figsize=(9, 15), sharex=True, constrained_layout=True)
    if title:
        fig.suptitle(title)

    def lines(ax, names, labels, unit, unwrap=False):
        for name, label in zip(names, labels, strict=True):
            y = np.unwrap(cols[name], period=360.0) if unwrap else cols[name]
            ax.plot(t, y, lw=1, label=label)
        ax.set_ylabel(unit)
        ax.legend(loc="best", fontsize=8)

    lines(axes[0], ["x_m", "y_m", "z_m"], ["x", "y", "z"], "position [m]")
    axes[0].set_title("Figure 7a: task position x, y, z")
    lines(axes[1], ["phi_deg", "theta_deg", "psi_deg"], ["Φ", "Θ", "Ψ"], "orientation [deg]", unwrap=True)
    axes[1].set_title("Figure 7b: task orientation Φ, Θ, Ψ (unwrapped: whole turns added for continuity)")
    lines(axes[2], [f"act{i}_deg" for i in range(1, 6)], [f"Θa{i}" for i in range(1, 6)], "actuators [deg]")
    axes[2].set_title("Figure 8: actuator natural coordinates Θa1..Θa5")
    ax = axes[3]
    floor = 1e-15  # exact zeros (AFPs lie on the path by construction) are drawn here
    d = np.maximum(np.where(kind == "AIFP", cols["tube_distance_m"], cols["path_distance_m"]), floor)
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
    ax = axes[4]
    sig = cols["sigma_min"]
    ax.plot(t, sig, lw=1, color="#444444", label="σ_min of the 6x5 Jacobian")
    states = cols.get("singular_states")
    if states is not None:
        sel = np.array([bool(s) for s in states])
        if sel.any():
            ax.scatter(t[sel], sig[sel], s=20, color="#d62728", marker="x", label="at a singular state")
    main = np.flatnonzero(kind != "AIFP")
    jumps = main[:-1][np.abs(np.diff(cols["link5_deg"][main])) > 180.0]
    nxt = main[1:][np.abs(np.diff(cols["link5_deg"][main])) > 180.0]
    for k, (a, b) in enumerate(zip(jumps, nxt, strict=True)):
        ax.axvspan(t[a], t[b], color="#ff7f0e", alpha=0.4, label="Θ'5 window jump" if k == 0 else None)
    ax.set_ylabel("σ_min")
    ax.set_xlabel("t [s]")
    ax.set_title("smallest Jacobian singular value (Pinocchio)")
    ax.legend(loc="best", fontsize=8)
    return fig


def plot_servo_columns(cols: dict, limits, title: str = ""):
    """A Figure of a setpoint stream (columns of ``irb6-plan servo``'s CSV): for each axis, its
    motor and link speed (left) and acceleration (right), each as a signed fraction of its limit
    (``limits``: a :class:`~irb6_plan.params.MotionLimits`), so that the limits are the lines ±1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = cols["t_s"]
    fig, axes = plt.subplots(5, 2, figsize=(12, 13), sharex=True, constrained_layout=True)
    if title:
        fig.suptitle(f"{title}: speed and acceleration of each axis against its limits")
    rows = (("vel{}_deg_s", "link_vel{}_deg_s", limits.motor_velocity_rad_s, limits.link_velocity_rad_s, "deg/s"),
            ("acc{}_deg_s2", "link_acc{}_deg_s2", limits.motor_acceleration_rad_s2,
             limits.link_acceleration_rad_s2, "deg/s²"))
    for i in range(5):
        for j, (motor, link, mlim, llim, unit) in enumerate(rows):
            ax = axes[i, j]
            m_deg, l_deg = np.rad2deg(mlim[i]), np.rad2deg(llim[i])
            ax.plot(t, cols[motor.format(i + 1)] / m_deg, lw=1, color="#1f77b4",
                    label=f"motor Θa{i + 1} (limit {m_deg:.6g} {unit})")
            name = link.format(i + 1)
            if name in cols:
                ax.plot(t, cols[name] / l_deg, lw=1, color="#ff7f0e",
                        label=f"link Θ'{i + 1} (limit {l_deg:.6g} {unit})")
            for y in (-1.0, 1.0):
                ax.axhline(y, color="k", ls="--", lw=0.8)
            ax.set_ylabel(f"axis {i + 1}: / limit")
            ax.legend(loc="lower right", fontsize=7)
            if i == 0:
                ax.set_title("speed / its limit" if j == 0 else "acceleration / its limit")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def write_servo_plot(cols: dict, path: str | Path, limits, title: str = "") -> Path:
    """Write :func:`plot_servo_columns` to ``path`` (PNG, PDF or SVG by suffix), atomically."""
    return _save(plot_servo_columns(cols, limits, title), path)


def write_plot(cols: dict, path: str | Path, dp_m: float | None = None, title: str = "") -> Path:
    """Write the sheet to ``path`` (PNG, PDF or SVG by suffix), atomically."""
    return _save(plot_columns(cols, dp_m, title), path)


def _save(fig, path) -> Path:
    import io

    from .trajectory import atomic_write

    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return atomic_write(p, lambda fh: fh.write(buf.getvalue()))
