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

import asyncio
import csv
import io
import logging
import math
import os
import socket
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from .errors import PlanError, TaskError
from .pinocchio_model import DEFAULT_SIGMA_TOL
from .plan2 import plan
from .study_batch import (
    CYCLE_COLUMNS,
    decimals,
    evaluate_cells,
    is_feasible,
    not_planned,
    placed_task,
    sigma_min_q,
    singular_mask,
)
from .study_plot import PLOT_FIGURES, plot_study
from .summary import WINDOW_JUMP_STATE
from .task import Task

__all__ = ["CHUNK", "CYCLE_COLUMNS", "LOCAL_START_METHOD", "MAX_STUDY_CELLS", "MAX_WORKERS_PER_CPU", "PLOT_FIGURES",
           "SCHEDULER_SCHEMES", "SCHEDULER_TIMEOUT_S", "STUDY_COLUMNS", "GridAxis", "best_cycle", "cell_frames",
           "check_study", "describe_best_cycle", "evaluate_cell", "evaluate_cells", "max_workers", "parse_axis",
           "plot_study", "run_study", "study_csv_text"]

STUDY_COLUMNS = ("x_m", "y_m", "z_m", "yaw_deg", "feasible", "corrections", "collisions", "window_jumps",
                 "min_sigma", "min_clearance_m", "fulcrums")
"""The first columns of a study CSV, exactly; with ``--cycle`` :data:`CYCLE_COLUMNS` follow them,
then ``singular_fulcrums`` and ``error``."""
EXTRA_STUDY_COLUMNS = ("singular_fulcrums", "error")
CHUNK = 16
"""Cells a block [count]: the cells whose checks run as one batch, in-process and in each task
sent to a Dask worker (the task itself is sent to every worker once)."""

MAX_STUDY_CELLS = 100_000
"""The most cells a study plans [count] (the product of the N of --x, --y, --z, --yaw): each
cell plans the task (the workcell example: about 0.1 s), so 100,000 cells are hours of work
on one core, and their table about 100 MB of memory; more is a mistyped N."""
MAX_WORKERS_PER_CPU = 1
"""``--workers`` at most this many processes per CPU this process may use [count]: each cell
is CPU-bound on one thread, so a worker beyond the CPUs adds no speed, only a process of its
own (about 30 MB at its start, far more once it has planned)."""
LOCAL_START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"
"""How ``--workers`` starts its worker processes: on Linux forked from the study's process,
which has imported numpy, Pinocchio, coal and the planner already; elsewhere Dask's default,
spawn (macOS's system libraries are not safe to fork), which has each worker import them again
(measured on 2 cores, 200 placements: the cluster's start 4.7 s spawned against 0.4 s forked,
the workers' CPU time 11.0 s against 8.6 s, for about 6 s of planning)."""
SCHEDULER_SCHEMES = ("tcp",)
"""The address schemes ``--scheduler`` accepts (``tcp://HOST:PORT``, or ``HOST:PORT``): tls://
needs certificates and ucx:// a UCX installation, which the command line has no options for."""
SCHEDULER_TIMEOUT_S = 10.0
"""How long [s] the connection to a ``--scheduler`` may take, its greeting included, before
the study stops: a scheduler on a local network answers in milliseconds."""


@dataclass(frozen=True)
class GridAxis:
    """One axis of the grid: N values from A to B inclusive (N = 1: A alone)."""

    name: str
    start: float
    stop: float
    n: int

    @property
    def values(self) -> np.ndarray:
        """The N values [m or deg], with the grid's own decimals (:func:`~irb6_plan.study_batch.decimals`)."""
        return decimals(np.linspace(self.start, self.stop, self.n) if self.n > 1 else np.array([self.start]))


def parse_axis(option: str, text: str) -> GridAxis:
    """``A:B:N`` (A, B finite numbers, N an integer ≥ 1) for the option ``option``; a
    :class:`PlanError` naming the option and the value otherwise."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise PlanError(f"{option} {text!r}: give A:B:N (N values from A to B, e.g. 0.2:0.6:5)") from None
    if not (math.isfinite(a) and math.isfinite(b)) or n < 1:
        raise PlanError(f"{option} {text!r}: A and B must be finite and N an integer >= 1")
    if n == 1 and a != b:
        raise PlanError(f"{option} {text!r}: N = 1 needs A = B")
    if n > MAX_STUDY_CELLS:
        raise PlanError(f"{option} {text!r}: N = {n} is more than the {MAX_STUDY_CELLS} cells a study plans "
                        "(MAX_STUDY_CELLS)")
    return GridAxis(option.lstrip("-"), a, b, n)


def max_workers() -> int:
    """The most ``--workers`` [count]: :data:`MAX_WORKERS_PER_CPU` per CPU this process may use."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cpus = os.cpu_count() or 1
    return MAX_WORKERS_PER_CPU * max(cpus, 1)


def check_study(axes, workers: int | None = None, scheduler: str | None = None) -> int:
    """The number of cells of the grid ``axes`` (GridAxis or None each: --x, --y, --z, --yaw),
    checked with ``workers`` and ``scheduler`` before any work: at most
    :data:`MAX_STUDY_CELLS` cells, 1 to :func:`max_workers` workers, a scheduler address of
    :data:`SCHEDULER_SCHEMES`. A :class:`PlanError` naming the option otherwise."""
    given = [a for a in axes if a is not None]
    cells = math.prod(a.n for a in given)
    if cells > MAX_STUDY_CELLS:
        sizes = " x ".join(str(a.n) for a in given)
        raise PlanError(f"study: {', '.join('--' + a.name for a in given)} give {sizes} = {cells} cells, more than "
                        f"the {MAX_STUDY_CELLS} a study plans (MAX_STUDY_CELLS): take fewer steps")
    if workers is not None and not 1 <= workers <= max_workers():
        raise PlanError(f"--workers {workers}: give 1 to {max_workers()} processes ({MAX_WORKERS_PER_CPU} per CPU "
                        "this process may use, MAX_WORKERS_PER_CPU)")
    if scheduler is not None:
        scheme = scheduler.split("://", 1)[0] if "://" in scheduler else "tcp"
        if scheme not in SCHEDULER_SCHEMES:
            raise PlanError(f"--scheduler {scheduler}: scheme {scheme!r} is not supported; give "
                            f"{' or '.join(f'{s}://HOST:PORT' for s in SCHEDULER_SCHEMES)} (or HOST:PORT)")
    return cells


def cell_frames(task: Task, x: GridAxis, y: GridAxis, z: GridAxis | None = None,
                yaw: GridAxis | None = None) -> np.ndarray:
    """The grid's cells (k, 4): x, y, z [m], yaw [deg], x varying slowest, yaw fastest. Without
    ``z`` or ``yaw`` the task frame's own. At most :data:`MAX_STUDY_CELLS` (:func:`check_study`,
    before anything is allocated). A task without a ``[frame]`` is a :class:`TaskError`: its MFPs
    are in the base frame, and moving a frame they are not given in would change nothing."""
    check_study((x, y, z, yaw))
    if task.frame is None:
        raise TaskError("missing table [frame]: the placement study moves the workpiece frame, and this task "
                        "gives its MFPs in the base frame; add [frame] (position = [x, y, z] in m) and give the "
                        "MFPs in it", file=task.source)
    f = task.frame
    zs = z.values if z is not None else np.array([f.position_m[2]])
    yaws = yaw.values if yaw is not None else np.array([f.rpy_deg[2]])
    g = np.meshgrid(x.values, y.values, zs, yaws, indexing="ij")
    return np.stack([a.ravel() for a in g], -1)


def evaluate_cell(task: Task, cell) -> dict:
    """Plan ``task`` with its workpiece frame at ``cell`` = (x, y, z [m], yaw [deg]) (roll and
    pitch of the task's frame kept) with one ``plan()`` call and count what makes it
    infeasible: the row of one placement alone, which :func:`evaluate_cells` gives batched."""
    x, y, z, yaw = (float(v) for v in cell)
    placed = placed_task(task, cell)
    row = {"x_m": x, "y_m": y, "z_m": z, "yaw_deg": yaw}
    try:
        traj = plan(placed, verify=False, alternatives=False, on_collision="report")
    except PlanError as exc:
        return not_planned(row, exc)
    s = traj.summary
    sigma = sigma_min_q(traj.link_rad, task.tool, task.robot)
    singular = int(np.sum(singular_mask(traj.link_rad, sigma, task.robot)))
    clearance = s.clearance
    row.update(
        corrections=int(np.sum(traj.corrected)),
        collisions=len(clearance.violations) if clearance else 0,
        window_jumps=sum(1 for e in s.singular_events if e.state == WINDOW_JUMP_STATE),
        min_sigma=float(sigma.min()),
        min_clearance_m=float(np.min(traj.clearance_m)) if clearance else math.nan,
        fulcrums=len(traj), singular_fulcrums=singular, error="")
    row["feasible"] = is_feasible(row)
    return row


def run_study(task: Task, cells: np.ndarray, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, cycle: bool = False) -> list[dict]:
    """One row per cell (in the order of ``cells``), :data:`CHUNK` cells a block
    (:func:`evaluate_cells`; with ``cycle`` the fastest servo duration of each feasible one):
    in-process, on a Dask LocalCluster of ``workers`` processes, or on the Dask scheduler at
    ``scheduler``; a tqdm bar on stderr unless ``progress`` is False."""
    cells = np.asarray(cells, dtype=float).reshape(-1, 4)
    if len(cells) > MAX_STUDY_CELLS:
        raise PlanError(f"study: {len(cells)} cells, more than the {MAX_STUDY_CELLS} a study plans (MAX_STUDY_CELLS)")
    check_study((), workers, scheduler)
    bar = tqdm(total=len(cells), unit="cell", file=sys.stderr, disable=not progress or None, mininterval=0.5,
               leave=False)
    try:
        if workers is None and scheduler is None:
            rows = []
            for i in range(0, len(cells), CHUNK):
                rows.extend(evaluate_cells(task, cells[i:i + CHUNK], cycle))
                bar.update(len(cells[i:i + CHUNK]))
            return rows
        return _run_dask(task, cells, workers, scheduler, bar, cycle)
    finally:
        bar.close()


def _run_dask(task: Task, cells: np.ndarray, workers: int | None, scheduler: str | None, bar,
              cycle: bool) -> list[dict]:
    try:
        from distributed import Client, LocalCluster, as_completed  # distributed (optional): only a study on a cluster
    except ImportError:
        raise PlanError("--workers and --scheduler need Dask's distributed scheduler: pip install "
                        "'irb6_plan[study]'") from None
    import psutil  # psutil: 60-120 ms to import, optional (distributed's dependency): the workers, to stop them

    before = {c.pid for c in psutil.Process().children(recursive=True)}
    cluster = client = None
    try:
        if scheduler is None:
            cluster = _local_cluster(LocalCluster, workers)
            client = Client(cluster)
        else:
            _probe_scheduler(scheduler)
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        try:
            task_f = client.scatter(task, broadcast=True)
        except TimeoutError as exc:  # Dask's "No valid workers found": the cluster, not an OS error
            where = f"--scheduler {scheduler}: the scheduler" if scheduler else "the Dask cluster"
            raise PlanError(f"{where} has no workers ({exc}); start some with `dask worker ADDRESS`") from None
        starts = range(0, len(cells), CHUNK)
        futures = {client.submit(evaluate_cells, task_f, cells[i:i + CHUNK], cycle, pure=False): i for i in starts}
        out: dict[int, list[dict]] = {}
        for fut in as_completed(futures):
            i = futures[fut]
            out[i] = _block_result(fut, scheduler)
            bar.update(len(out[i]))
        return [r for i in starts for r in out[i]]
    except BaseException:  # a signal, an error: the worker processes end now, not after Dask's goodbyes
        _end_processes({c for c in psutil.Process().children(recursive=True) if c.pid not in before})
        raise
    finally:
        if client is not None:
            client.close(timeout=SCHEDULER_TIMEOUT_S)
        if cluster is not None:
            cluster.close(timeout=SCHEDULER_TIMEOUT_S)


def _local_cluster(local_cluster, workers: int):
    """A LocalCluster of ``workers`` processes, one thread each, started by
    :data:`LOCAL_START_METHOD`, without Dask's per-worker profiler (a sample of the thread's
    stack every 10 ms); no dashboard, the scheduler's HTTP routes on a free loopback port (by
    default they take 8787, and a second cluster on the machine warns and moves)."""
    import dask  # dask (optional, with distributed): its configuration, only a study on a cluster

    with dask.config.set({"distributed.worker.multiprocessing-method": LOCAL_START_METHOD,
                          "distributed.worker.profile.enabled": False}):
        return local_cluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                             scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})


def _block_result(fut, scheduler: str | None) -> list[dict]:
    """A block's rows from its Dask future; a :class:`PlanError` where the cluster could not
    read the block's task (Dask's "Error during deserialization": another irb6_plan there)."""
    try:
        return fut.result()
    except RuntimeError as exc:
        if "deserializ" not in str(exc):
            raise
        where = f"--scheduler {scheduler}" if scheduler else "the Dask cluster"
        raise PlanError(f"{where}: the cluster could not read the study's tasks (Dask: error during "
                        "deserialization): its scheduler and workers need this irb6_plan version installed") from None


def _end_processes(procs) -> None:
    """Terminate ``procs`` (psutil processes: a LocalCluster's), then kill any still there after
    1 s; Dask's logging is silenced first (it would report the workers it lost)."""
    import psutil  # psutil: 60-120 ms to import, optional (distributed's dependency): only a study on a cluster

    logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)
    for proc in procs:
        try:
            proc.terminate()
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(list(procs), timeout=1.0)
    for proc in alive:
        try:
            proc.kill()
        except psutil.Error:
            pass


def _probe_scheduler(address: str) -> None:
    """Connect to the Dask scheduler at ``address`` and take its greeting within
    :data:`SCHEDULER_TIMEOUT_S` (Dask's own connect waits for the greeting without a timeout:
    a port that accepts and never answers would hang the study). An OSError naming the address
    (exit 4) where the system refuses the connection; a PlanError (exit 2) where nothing answers."""
    from distributed.comm import connect  # distributed (optional): only a study on a cluster
    from distributed.comm.addressing import parse_address, parse_host_port  # distributed (optional): cluster only

    where = f"--scheduler {address}"
    try:
        host, port = parse_host_port(parse_address(address if "://" in address else f"tcp://{address}")[1])
    except ValueError as exc:
        raise PlanError(f"{where}: not an address ({exc}); give tcp://HOST:PORT") from None
    try:  # the system's answer first: a closed port is refused at once
        socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT_S).close()
    except TimeoutError:
        raise PlanError(f"{where}: no answer within {SCHEDULER_TIMEOUT_S:g} s (SCHEDULER_TIMEOUT_S)") from None
    except OSError as exc:
        raise OSError(exc.errno, f"cannot connect to the Dask scheduler ({exc.strerror or exc})", where) from None

    async def greet():
        comm = await asyncio.wait_for(connect(address, timeout=SCHEDULER_TIMEOUT_S), SCHEDULER_TIMEOUT_S)
        await comm.close()

    with ThreadPoolExecutor(1) as pool:  # its own event loop, in a notebook's too
        try:
            pool.submit(asyncio.run, greet()).result()
        except (TimeoutError, asyncio.TimeoutError, OSError) as exc:
            raise PlanError(f"{where}: no Dask scheduler answered within {SCHEDULER_TIMEOUT_S:g} s "
                            f"(SCHEDULER_TIMEOUT_S; {type(exc).__name__})") from None
        except Exception as exc:  # a peer's bytes Dask cannot decode (a MemoryError from a length too)
            raise PlanError(f"{where}: answered, but not as a Dask scheduler ({type(exc).__name__}); "
                            "give the address `dask scheduler` printed") from None


def _cell_text(v) -> str:
    if isinstance(v, float):
        return repr(v)  # the shortest text that reads back to the same float; "nan" for NaN
    return str(v)


def study_csv_text(rows: list[dict]) -> str:
    """The study as CSV text: :data:`STUDY_COLUMNS`, :data:`CYCLE_COLUMNS` where the rows have
    them, then ``singular_fulcrums`` and ``error`` (empty where the cell planned; counts are
    empty where it did not; floats as the shortest text that reads back to the same number)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cycle = CYCLE_COLUMNS if any(CYCLE_COLUMNS[0] in r for r in rows) else ()
    names = (*STUDY_COLUMNS, *cycle, *EXTRA_STUDY_COLUMNS)
    w.writerow(names)
    for r in rows:
        w.writerow([_cell_text(r[k]) for k in names])
    return buf.getvalue()


def best_cycle(rows: list[dict]) -> dict | None:
    """The feasible row with the shortest ``cycle_s`` (the first of equal ones in the grid's
    order), or None where no feasible row has one."""
    timed = [r for r in rows if r["feasible"] and isinstance(r.get(CYCLE_COLUMNS[0]), float)]
    return min(timed, key=lambda r: r[CYCLE_COLUMNS[0]]) if timed else None


def describe_best_cycle(rows: list[dict], clearance_m: float) -> str:
    """One line naming the placement of :func:`best_cycle` and the margins that bind there:
    its cycle [s] and the limit that sets it, its smallest clearance [m] against the task's
    ``clearance_m``, and its σ_min against :data:`~irb6_plan.pinocchio_model.DEFAULT_SIGMA_TOL`."""
    r = best_cycle(rows)
    if r is None:
        return "shortest cycle: no feasible placement"
    where = f"x = {r['x_m']:g} m, y = {r['y_m']:g} m, z = {r['z_m']:g} m, yaw = {r['yaw_deg']:g} deg"
    c = r["min_clearance_m"]
    room = (f"clearance {c:.4g} m ({c - clearance_m:.3g} m beyond generation.clearance = {clearance_m:g} m)"
            if math.isfinite(c) else "no obstacles")
    return (f"shortest cycle: {r['cycle_s']:.6g} s at {where}, limited by {r['cycle_limit']}; there {room}, "
            f"σ_min {r['min_sigma']:.4g} (singular below {DEFAULT_SIGMA_TOL:g})")
