"""The placement study (the paper's "analysis of the kinematic possibilities of realization of
trajectories set by the IRb-6, being a result of a designed robot's work station"): the task's
workpiece frame placed at every point of a grid of x, y, z [m] and yaw [deg], each placement
planned, and a table of what each gives (docs/workcell.md, "The placement study").

A cell is **feasible** when it plans without an error and has no working-space correction, no
collision, no Θ'5 window jump and no fulcrum at a singular state (neither a state of
:func:`irb6_plan.singular_states` nor a Jacobian singular value below
:data:`irb6_plan.pinocchio_model.DEFAULT_SIGMA_TOL`). Each cell is planned as
``irb6-plan plan`` plans it, without the Pinocchio verification (``verify=False``) and the
window alternative; ``min_sigma`` is the smallest singular value of the analytic 6x5 Jacobian
w.r.t. the URDF angles (:func:`irb6_plan.jacobian` times ∂Θ'/∂q), which is what Pinocchio's
``sigma_min`` column is (a test holds them equal).

The cells run in-process by default, on a Dask LocalCluster of N processes with ``workers``,
or on a running Dask cluster with ``scheduler``; the table is the same either way.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import PlanError
from .task import Task, WorkpieceFrame

__all__ = ["CHUNK", "STUDY_COLUMNS", "GridAxis", "cell_frames", "evaluate_cell", "parse_axis", "plot_study",
           "run_study", "study_csv_text"]

STUDY_COLUMNS = ("x_m", "y_m", "z_m", "yaw_deg", "feasible", "corrections", "collisions", "window_jumps",
                 "min_sigma", "min_clearance_m", "fulcrums")
"""The first columns of a study CSV, exactly; ``singular_fulcrums`` and ``error`` follow."""
EXTRA_STUDY_COLUMNS = ("singular_fulcrums", "error")
CHUNK = 16
"""Cells per task sent to a Dask worker [count]."""


@dataclass(frozen=True)
class GridAxis:
    """One axis of the grid: N values from A to B inclusive (N = 1: A alone)."""

    name: str
    start: float
    stop: float
    n: int

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.n) if self.n > 1 else np.array([self.start])


def parse_axis(option: str, text: str) -> GridAxis:
    """``A:B:N`` (A, B finite numbers, N an integer ≥ 1) for the option ``option``; a
    :class:`PlanError` naming the option and the value otherwise."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise PlanError(f"{option} {text!r}: give A:B:N (from A to B in N steps, e.g. 0.2:0.6:5)") from None
    if not (math.isfinite(a) and math.isfinite(b)) or n < 1:
        raise PlanError(f"{option} {text!r}: A and B must be finite and N an integer >= 1")
    if n == 1 and a != b:
        raise PlanError(f"{option} {text!r}: N = 1 needs A = B")
    return GridAxis(option.lstrip("-"), a, b, n)


def cell_frames(task: Task, x: GridAxis, y: GridAxis, z: GridAxis | None = None,
                yaw: GridAxis | None = None) -> np.ndarray:
    """The grid's cells (k, 4): x, y, z [m], yaw [deg], x varying slowest, yaw fastest. Without
    ``z`` or ``yaw`` the task frame's own (0 without a ``[frame]``)."""
    f = task.frame or WorkpieceFrame()
    zs = z.values if z is not None else np.array([f.position_m[2]])
    yaws = yaw.values if yaw is not None else np.array([f.rpy_deg[2]])
    g = np.meshgrid(x.values, y.values, zs, yaws, indexing="ij")
    return np.stack([a.ravel() for a in g], -1)


def _sigma_min_q(link_rad: np.ndarray, tool) -> np.ndarray:
    """Smallest singular value (n,) of the analytic tool Jacobian w.r.t. the URDF angles q
    (Pinocchio's frame Jacobian, LOCAL_WORLD_ALIGNED)."""
    from .kinematics import jacobian
    from .urdf import urdf_to_link

    dtheta_dq = urdf_to_link(np.eye(5)).T
    j = jacobian(link_rad, tool) @ dtheta_dq
    return np.linalg.svd(j, compute_uv=False)[..., -1]


def evaluate_cell(task: Task, cell) -> dict:
    """Plan ``task`` with its workpiece frame at ``cell`` = (x, y, z [m], yaw [deg]) (roll and
    pitch of the task's frame kept) and count what makes it infeasible."""
    from .kinematics import singular_states
    from .pinocchio_model import DEFAULT_SIGMA_TOL
    from .plan2 import plan

    x, y, z, yaw = (float(v) for v in cell)
    base = task.frame or WorkpieceFrame()
    placed = replace(task, frame=WorkpieceFrame((x, y, z), (base.rpy_deg[0], base.rpy_deg[1], yaw)))
    row = {"x_m": x, "y_m": y, "z_m": z, "yaw_deg": yaw}
    try:
        traj = plan(placed, verify=False, alternatives=False, on_collision="report")
    except PlanError as exc:
        row.update(feasible=0, corrections="", collisions="", window_jumps="", min_sigma=math.nan,
                   min_clearance_m=math.nan, fulcrums=0, singular_fulcrums="",
                   error=f"{type(exc).__name__}: {exc}")
        return row
    s = traj.summary
    sigma = _sigma_min_q(traj.link_rad, task.tool)
    singular = int(np.sum((singular_states(traj.link_rad) != 0) | (sigma < DEFAULT_SIGMA_TOL)))
    clearance = s.clearance
    row.update(
        corrections=int(np.sum(traj.corrected)),
        collisions=len(clearance.violations) if clearance else 0,
        window_jumps=sum(1 for e in s.singular_events if e.state == "theta5_window_jump"),
        min_sigma=float(sigma.min()),
        min_clearance_m=float(np.min(traj.clearance_m)) if clearance else math.nan,
        fulcrums=len(traj), singular_fulcrums=singular, error="")
    row["feasible"] = int(row["corrections"] == 0 and row["collisions"] == 0 and row["window_jumps"] == 0
                          and singular == 0)
    return row


def _evaluate_chunk(task: Task, cells: np.ndarray) -> list[dict]:
    return [evaluate_cell(task, c) for c in cells]


def run_study(task: Task, cells: np.ndarray, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True) -> list[dict]:
    """One row per cell (in the order of ``cells``): in-process, on a Dask LocalCluster of
    ``workers`` processes, or on the Dask scheduler at ``scheduler``; a tqdm bar on stderr
    unless ``progress`` is False."""
    import sys

    from tqdm import tqdm

    cells = np.asarray(cells, dtype=float).reshape(-1, 4)
    bar = tqdm(total=len(cells), unit="cell", file=sys.stderr, disable=not progress or None, mininterval=0.5,
               leave=False)
    try:
        if workers is None and scheduler is None:
            rows = []
            for c in cells:
                rows.append(evaluate_cell(task, c))
                bar.update(1)
            return rows
        return _run_dask(task, cells, workers, scheduler, bar)
    finally:
        bar.close()


def _run_dask(task: Task, cells: np.ndarray, workers: int | None, scheduler: str | None, bar) -> list[dict]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise PlanError("--workers and --scheduler need Dask's distributed scheduler: pip install "
                        "'irb6_plan[study]'") from None
    if workers is not None and workers < 1:
        raise PlanError(f"--workers {workers}: give a number of processes >= 1")
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise PlanError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        task_f = client.scatter(task, broadcast=True)
        starts = range(0, len(cells), CHUNK)
        futures = {client.submit(_evaluate_chunk, task_f, cells[i:i + CHUNK], pure=False): i for i in starts}
        out: dict[int, list[dict]] = {}
        for fut in as_completed(futures):
            i = futures[fut]
            out[i] = fut.result()
            bar.update(len(out[i]))
        return [r for i in starts for r in out[i]]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _cell_text(v) -> str:
    if isinstance(v, float):
        return repr(v)  # the shortest text that reads back to the same float; "nan" for NaN
    return str(v)


def study_csv_text(rows: list[dict]) -> str:
    """The study as CSV text: :data:`STUDY_COLUMNS`, then ``singular_fulcrums`` and ``error``
    (empty where the cell planned; counts are empty where it did not; floats as the shortest
    text that reads back to the same number)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = (*STUDY_COLUMNS, *EXTRA_STUDY_COLUMNS)
    w.writerow(names)
    for r in rows:
        w.writerow([_cell_text(r[k]) for k in names])
    return buf.getvalue()


PLOT_FIGURES = ("min_clearance_m", "min_sigma", "fulcrums", "corrections", "collisions")


def plot_study(rows: list[dict], path, figure: str = "min_clearance_m", title: str = "") -> None:
    """A map over the grid's x and y [m]: feasible cells (left) and ``figure`` (right; the
    smallest value over z and yaw where the grid has them). matplotlib is imported here; the
    figure is a ``matplotlib.figure.Figure`` drawn without pyplot, so that no backend is chosen
    or changed (a notebook keeps its own)."""
    from matplotlib.figure import Figure

    from .trajectory_io import atomic_write

    if figure not in PLOT_FIGURES:
        raise PlanError(f"--figure {figure!r}: choose one of {', '.join(PLOT_FIGURES)}")

    def num(v):
        try:
            return float(v)
        except (TypeError, ValueError):
            return math.nan

    xs = sorted({num(r["x_m"]) for r in rows})
    ys = sorted({num(r["y_m"]) for r in rows})
    feas = np.zeros((len(ys), len(xs)))
    val = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i, j = ys.index(num(r["y_m"])), xs.index(num(r["x_m"]))
        feas[i, j] = max(feas[i, j], num(r["feasible"]))
        v = num(r[figure])
        if math.isfinite(v):
            val[i, j] = v if math.isnan(val[i, j]) else min(val[i, j], v)

    def edges(v):
        v = np.asarray(v)
        if len(v) == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax = fig.subplots(1, 2)
    ex, ey = edges(xs), edges(ys)
    ax[0].pcolormesh(ex, ey, feas, cmap="RdYlGn", vmin=0, vmax=1)
    ax[0].set_title("feasible (green): some z, yaw of the cell")
    m = ax[1].pcolormesh(ex, ey, val, cmap="viridis")
    fig.colorbar(m, ax=ax[1], label=figure)
    ax[1].set_title(f"{figure} (smallest over z, yaw)")
    for a in ax:
        a.set_xlabel("x of the workpiece frame [m]")
        a.set_ylabel("y [m]")
        a.set_aspect("equal")
    if title:
        fig.suptitle(title)
    from pathlib import Path

    p = Path(path)
    atomic_write(p, lambda fh: fig.savefig(fh, format=p.suffix.lstrip(".").lower() or "png"))
