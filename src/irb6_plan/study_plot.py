"""The placement study's map (docs/workcell.md, "The placement study"): two panels over the
x and y [m] of the workpiece frame, side by side on one y axis. Left, each grid cell
feasible (for some z and yaw of the cell), infeasible (planned, not feasible at any) or not
planned (no placement of the cell could be planned); right, a column of the table (the
smallest over z and yaw). Both panels draw the arm's base and the obstacles fixed in the base
frame as their outlines seen from above, so that the map shows where the cells lie among them.
matplotlib is imported only here, inside the function; the figure is drawn without pyplot, so
that no backend is chosen or changed (a notebook keeps its own)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import PlanError
from .trajectory_io import atomic_write
from .workcell import Workcell, obstacle_matrix

__all__ = ["CELL_CLASSES", "PLOT_FIGURES", "footprints", "plot_study"]

PLOT_FIGURES = ("min_clearance_m", "min_sigma", "fulcrums", "corrections", "collisions", "cycle_s")
"""The columns ``--figure`` maps beside feasibility (``cycle_s`` needs ``--cycle``)."""
CELL_CLASSES = (("not planned", "#bdbdbd"), ("infeasible", "#d7301f"), ("feasible", "#1a9850"))
"""The left panel's classes of a cell, in the order of their codes 0, 1, 2, with their colours."""
OUTLINE_POINTS = 48
"""Points on a circle of an outline (a sphere's, a cylinder's ends, the base) [count]."""


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull (k, 2) of points (n, 2), counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _shape_points(shape: str, size, radius, length) -> np.ndarray:
    """Points (n, 3) in a shape's own frame whose hull seen from above is its outline."""
    a = np.linspace(0.0, 2 * np.pi, OUTLINE_POINTS, endpoint=False)
    if shape == "box":
        h = 0.5 * np.asarray(size, dtype=float)
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros_like(a)], -1)
    if shape == "sphere":  # seen from above, a sphere is its equator's circle, whatever its turn
        return ring
    return np.concatenate([ring + [0.0, 0.0, -0.5 * length], ring + [0.0, 0.0, 0.5 * length]])


def footprints(task) -> list[tuple[str, np.ndarray]]:
    """(name, outline (k, 2) [m]) seen from above: the arm's base (its URDF collision
    cylinder), then each obstacle fixed in the base frame. An obstacle attached to the
    workpiece moves with each placement, so it has no one place on the map."""
    out = []
    base = next(g for g in Workcell(task).geom.geometryObjects if g.name == "base")
    ring = _shape_points("sphere", None, float(base.geometry.radius), None)
    out.append(("base", _hull(ring[:, :2] + np.asarray(base.placement.translation)[:2])))
    for ob in task.obstacles:
        if ob.attached != "base":
            continue
        m = obstacle_matrix(ob, task.frame)
        pts = _shape_points(ob.shape, ob.size_m, ob.radius_m, ob.length_m) @ m[:3, :3].T + m[:3, 3]
        if ob.shape == "sphere":
            pts = _shape_points("sphere", None, ob.radius_m, None) + m[:3, 3]
        out.append((ob.name, _hull(pts[:, :2])))
    return out


def _grid(rows: list[dict], figure: str):
    """The x and y values [m], the cells' classes (ny, nx) and the figure's smallest (ny, nx)."""
    xs = sorted({_num(r["x_m"]) for r in rows})
    ys = sorted({_num(r["y_m"]) for r in rows})
    cls = np.zeros((len(ys), len(xs)))
    val = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i, j = ys.index(_num(r["y_m"])), xs.index(_num(r["x_m"]))
        planned = not r.get("error") or _num(r.get("fulcrums")) > 0  # a row without them: planned
        cls[i, j] = max(cls[i, j], 2 if _num(r["feasible"]) == 1 else 1 if planned else 0)
        v = _num(r.get(figure))
        if math.isfinite(v):
            val[i, j] = v if math.isnan(val[i, j]) else min(val[i, j], v)
    return xs, ys, cls, val


def _edges(v) -> np.ndarray:
    v = np.asarray(v)
    if len(v) == 1:
        return np.array([v[0] - 0.05, v[0] + 0.05])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _draw_outlines(ax, outlines, patches) -> list:
    handles = []
    for k, (name, xy) in enumerate(outlines):
        colour = "black" if k == 0 else "#6a3d9a"
        ax.add_patch(patches.Polygon(xy, closed=True, fill=False, edgecolor=colour, linewidth=1.5,
                                     linestyle="-" if k == 0 else "--"))
        if len(xy):
            ax.annotate(name, xy.mean(axis=0), ha="center", va="center", fontsize=8, color=colour)
        handles.append(patches.Patch(fill=False, edgecolor=colour, linestyle="-" if k == 0 else "--",
                                     label="arm's base" if k == 0 else "obstacle (base frame)"))
    return handles[:1] + handles[1:2]


def plot_study(rows: list[dict], path, figure: str = "min_clearance_m", title: str = "", task=None) -> None:
    """The map of ``rows`` written to ``path`` (.png, .pdf, .svg): the cells' classes
    (:data:`CELL_CLASSES`, with their legend) and ``figure`` (one of :data:`PLOT_FIGURES`), the
    base and the base-frame obstacles of ``task`` (when given) drawn on both."""
    from matplotlib import patches  # matplotlib: slow to import, only plots need it
    from matplotlib.colors import BoundaryNorm, ListedColormap  # matplotlib: only plots need it
    from matplotlib.figure import Figure  # matplotlib: only plots need it

    if figure not in PLOT_FIGURES:
        raise PlanError(f"--figure {figure!r}: choose one of {', '.join(PLOT_FIGURES)}")
    xs, ys, cls, val = _grid(rows, figure)
    outlines = footprints(task) if task is not None else []
    fig = Figure(figsize=(10, 4.6), layout="constrained")
    fig.get_layout_engine().set(w_pad=0.02, wspace=0.0)
    ax = fig.subplots(1, 2, sharex=True, sharey=True)
    ex, ey = _edges(xs), _edges(ys)
    cmap = ListedColormap([c for _, c in CELL_CLASSES])
    ax[0].pcolormesh(ex, ey, cls, cmap=cmap, norm=BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N), edgecolors="white",
                     linewidth=0.3)
    ax[0].set_title("cells (some z, yaw of the cell)")
    m = ax[1].pcolormesh(ex, ey, val, cmap="viridis")
    fig.colorbar(m, ax=ax[1], label=figure, shrink=0.85)
    ax[1].set_title(f"{figure} (smallest over z, yaw)")
    handles = [patches.Patch(color=c, label=name) for name, c in reversed(CELL_CLASSES)]
    for a in ax:
        handles_out = _draw_outlines(a, outlines, patches)
        a.set_xlabel("x of the workpiece frame [m]")
        a.set_aspect("equal")
    ax[0].set_ylabel("y of the workpiece frame [m]")
    everything = np.concatenate([np.array([[ex[0], ey[0]], [ex[-1], ey[-1]]]), *[xy for _, xy in outlines]])
    pad = 0.03 * float(np.ptp(everything, axis=0).max())
    ax[0].set_xlim(everything[:, 0].min() - pad, everything[:, 0].max() + pad)
    ax[0].set_ylim(everything[:, 1].min() - pad, everything[:, 1].max() + pad)
    fig.legend(handles=handles + (handles_out if outlines else []), loc="outside lower center",
               ncol=len(handles) + 2, frameon=False)
    if title:
        fig.suptitle(title)
    p = Path(path)
    atomic_write(p, lambda fh: fig.savefig(fh, format=p.suffix.lstrip(".").lower() or "png"))
