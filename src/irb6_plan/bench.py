"""Benchmarks: the closed-form kinematics, PLAN2 end to end with its Pinocchio verification and
writers, the command line's start-up, the servo setpoints, and PLAN2's scaling, each target of
:data:`TARGETS` with its verdict. ``python -m irb6_plan.bench`` or ``irb6-plan bench``;
``--quick`` for a small run; ``--json PATH`` writes the results.

Speed is reported as throughput, times and ratios measured in one run on this machine; the
tests only check that the benchmark runs (never how fast). Other libraries (Pinocchio's damped
least squares, Robotics Toolbox, ikpy, numba) are measured by benchmarks/peers.py.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import _native, formatting, servo, study
from .formatting import write_csv_columns
from .kinematics import Tool, forward_kinematics, inverse_kinematics, inverse_kinematics_batch
from .kinematics.inverse import inverse_kinematics_array
from .params import IRB6
from .pinocchio_model import IRb6Pinocchio
from .plan2 import generate, plan
from .plan2.mfp import pose_matrix
from .rotations import matrix_to_euler_zyz
from .task import DefinedOrientation, Generation, MainFulcrum, Segment, Task
from .task_io import example_path, load_task
from .trajectory_columns import state_names
from .trajectory_io import CSV_ROWS_PER_BLOCK, atomic_write_text, check_writable, write_trajectory
from .urdf import link_to_urdf

__all__ = ["TARGETS", "Target", "main", "run"]

TOOL = (0.05, 0.16)


@dataclass(frozen=True)
class Target:
    """A target of the package's speed or size: ``res[section][key]`` against ``bound``, met when
    at most it (``at_most``) or at least it; printed times ``scale`` in ``unit``. A figure this
    run did not measure (a peer not installed) is None, its verdict "skipped"."""

    label: str
    section: str
    key: str
    bound: float
    at_most: bool
    unit: str
    scale: float = 1.0

    def measured(self, res: dict) -> float | None:
        v = res.get(self.section, {}).get(self.key)
        return None if v is None else float(v)

    def met(self, res: dict) -> bool | None:
        v = self.measured(res)
        if v is None:
            return None
        return v <= self.bound if self.at_most else v >= self.bound

    def figures(self, value: float) -> str:
        return f"{value * self.scale:.3g} {self.unit}"

    def skipped(self, res: dict) -> str:
        """Why this run has no figure (the section's ``skipped``, else "not measured")."""
        return str(res.get(self.section, {}).get("skipped", "not measured"))


TARGETS = (
    Target("IK largest position error (batched)", "kinematics", "ik_max_position_error_m", 1e-9, True, "m"),
    Target("paper example, rough + Pinocchio, in process", "paper_example", "plan_verified_s", 0.2, True, "ms", 1e3),
    Target("planner + CSV", "planner", "plan_csv_fulcrums_per_s", 2e5, False, "fulcrums/s"),
    Target("planner + NPZ", "planner", "plan_npz_fulcrums_per_s", 1e6, False, "fulcrums/s"),
    Target("peak memory of plan()", "planner", "peak_bytes_per_fulcrum", 400, True, "B/fulcrum"),
    Target("single pose, all eight branches", "single_pose", "ik_all_branches_single_s", 20e-6, True, "us", 1e6),
    Target("irb6-plan --help, bytecode cached", "paper_example", "help_s_compiled", 0.06, True, "ms", 1e3),
    Target("import irb6_plan, to import numpy", "paper_example", "import_ratio_to_numpy", 1.15, True, "x"),
    Target("paper example on the CLI, whole process, bytecode cached", "paper_example", "cli_run_s_compiled", 0.25,
           True, "ms", 1e3),
    Target("servo setpoints, paper example, in process", "servo", "servo_s", 0.5, True, "s"),
    Target("servo to plan, paper example, cold CLI processes", "servo_start", "ratio", 1.5, True, "x"),
    Target("free generation, peak memory of plan()", "free_line", "peak_bytes_per_fulcrum", 600, True,
           "B/fulcrum"),
    Target("free generation, plan + check + CSV, to the floor", "free_line", "end_to_end_to_floor", 3.0, True, "x"),
    Target("single pose against Robotics Toolbox's ik_LM (interleaved)", "peer_figures", "rtb_ik_LM_ratio", 5.0,
           False, "x"),
    Target("batched IK: numba's kernel of the same branch over ours", "peer_figures", "numba_ratio", 2.0, True, "x"),
    Target("batched IK against Pinocchio's CLIK, a pose", "peer_figures", "clik_speedup", 1000.0, False, "x"),
    Target("placement study, per placement / one plan() of the task", "study", "per_placement_to_plan", 0.2, True,
           "x"),
    Target("placement study, --cycle, per placement / plan() + servo fastest", "study",
           "per_placement_cycle_to_plan_servo", 0.2, True, "x"),
    Target("placement study of 200 placements, --workers 2 / in process", "study", "dask_to_in_process", 1.0, True,
           "x"),
)
"""The targets ``irb6-plan bench`` measures, each declared here once (benchmarks/peers.py reads
the bounds against other libraries from here); the results' ``targets`` and the printed table
say of each whether this run met it. The planner's are set on the paper example in accurate
generation (the full run); ``--quick`` measures them on its rough generation. The free
generation's are on the paper's line over 200 s (200,001 fulcrums; ``--quick``: 2 s). The
peers' (``peer_figures``) need benchmarks/peers.py and its optional libraries: without them
the verdict says skipped and why."""


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _median(fn, repeat: int) -> float:
    """Median wall time [s] of ``repeat`` calls (the machine is shared: medians, not means)."""
    ts = []
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _interleaved_medians(fns: dict, repeat: int) -> dict[str, float]:
    """Median wall time [s] of each of ``fns`` (name -> callable), called in turn in
    ``repeat`` rounds (at least one), so that the machine's load hits them alike."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(max(1, repeat)):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    return {k: float(np.median(v)) for k, v in times.items()}


def _per_call(fn, k: int, repeat: int = 5) -> float:
    """Median over ``repeat`` runs of the time [s] of one call, from ``k`` calls a run."""
    def loop():
        for _ in range(k):
            fn()
    return _median(loop, repeat) / k


def _poses(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(IRB6.limits.lower_array, IRB6.limits.upper_array, (n, 5))
    tool = Tool(*TOOL)
    return theta, forward_kinematics(theta, tool), tool


def bench_kinematics(n: int, repeat: int) -> dict:
    """Batched FK and IK of n reachable poses (tool included), a single pose, all branches."""
    theta, T, tool = _poses(n)
    t_fk = _best(lambda: forward_kinematics(theta, tool), repeat)
    buf_T = np.empty_like(T)
    buf_q = np.empty_like(theta)
    t_fk_out = _best(lambda: forward_kinematics(theta, tool, out=buf_T), repeat)
    t_ik_out = _best(lambda: inverse_kinematics_batch(T, tool, out=buf_q), repeat)
    t_ik = _best(lambda: inverse_kinematics_batch(T, tool), repeat)
    t_ik1 = _best(lambda: inverse_kinematics_batch(T, tool, threads=1), repeat)
    q, valid = inverse_kinematics_batch(T, tool)
    err = float(np.abs(forward_kinematics(q, tool)[:, :3, 3] - T[:, :3, 3]).max())
    m = min(n, 200_000)
    t_full = _best(lambda: inverse_kinematics(T[:m], tool), max(1, repeat - 1)) / m * n
    single = T[0]
    k = 2000
    t0 = time.perf_counter()
    for _ in range(k):
        inverse_kinematics(single, tool)
    t_single = (time.perf_counter() - t0) / k
    t0 = time.perf_counter()
    for _ in range(k):
        inverse_kinematics_batch(single, tool)
    t_single_b = (time.perf_counter() - t0) / k
    return {
        "poses": n,
        "fk_poses_per_s": n / t_fk,
        "fk_out_poses_per_s": n / t_fk_out,
        "ik_batch_out_poses_per_s": n / t_ik_out,
        "ik_batch_poses_per_s": n / t_ik,
        "ik_batch_1thread_poses_per_s": n / t_ik1,
        "ik_all_branches_poses_per_s": n / t_full,
        "ik_all_valid": bool(valid.all()),
        "ik_max_position_error_m": err,
        "ik_single_pose_s": t_single,
        "ik_single_pose_batch_api_s": t_single_b,
    }


def _paper_task():
    return load_task(example_path("paper_example"))


def bench_paper(repeat: int) -> dict:
    """The paper's example, rough generation, every fulcrum verified with Pinocchio."""
    task = _paper_task()
    plan(task)  # warm: imports, Pinocchio model load
    t_full = _best(lambda: plan(task), repeat)
    t_nover = _best(lambda: plan(task, verify=False), repeat)
    n = len(plan(task, verify=False))
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "p.csv"
        cmd = [sys.executable, "-m", "irb6_plan", "plan", str(_paper_example_path()), "-o", str(out), "-q"]
        cmds = {"import_irb6_plan_s": "import irb6_plan", "import_numpy_s": "import numpy",
                "import_kinematics_s": "from irb6_plan import forward_kinematics", "python_startup_s": "pass",
                "import_pinocchio_s": "import pinocchio"}
        cmds = {k: [sys.executable, "-c", c] for k, c in cmds.items()}
        cmds["help_s"] = [sys.executable, "-m", "irb6_plan", "--help"]
        cmds["cli_run_s"] = cmd
        start = _startup_times(cmds, max(3, repeat), Path(d))
    return {"fulcrums": n, "plan_verified_s": t_full, "plan_unverified_s": t_nover, **start,
            "import_ratio_to_numpy": start["import_irb6_plan_s"] / start["import_numpy_s"],
            "import_kinematics_ratio_to_numpy": start["import_kinematics_s"] / start["import_numpy_s"]}


def _startup_times(cmds: dict, repeat: int, scratch: Path) -> dict:
    """Median wall times [s] of the commands, interleaved; each also as ``<key>_compiled``
    with the bytecode cached (``PYTHONPYCACHEPREFIX`` in ``scratch``, warmed once), as pip
    leaves an installed package: a run under ``PYTHONDONTWRITEBYTECODE`` compiles every
    module of the package's source again at each start."""
    env_c = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env_c["PYTHONPYCACHEPREFIX"] = str(scratch / "pycache")
    runs = {**{k: (c, None) for k, c in cmds.items()}, **{f"{k}_compiled": (c, env_c) for k, c in cmds.items()}}
    for c, env in runs.values():
        if env is not None:
            subprocess.run(c, check=True, stdout=subprocess.DEVNULL, env=env)
    # interleaved medians: the ratios are what matter
    return _interleaved_medians({k: functools.partial(subprocess.run, c, check=True, stdout=subprocess.DEVNULL,
                                                      env=env) for k, (c, env) in runs.items()}, repeat)


def _paper_example_path() -> Path:
    return example_path("paper_example")


def scale_task(n_mfp: int, dp_m: float = 1e-5):
    """A task of n_mfp MFPs (2..50) mixing line, cylindrical and spherical segments."""
    tool = Tool(0.0, 0.16)
    s = np.linspace(0.0, 1.0, 50)[:n_mfp]
    roll = np.where(np.arange(n_mfp) % 2 == 0, -60.0, 240.0)  # the wrist rolls 300° a segment
    theta = np.stack([np.deg2rad(-150 + 300 * s), np.deg2rad(-85 + 20 * np.sin(6 * s)),
                      np.deg2rad(10 + 15 * np.cos(5 * s)), np.deg2rad(-30 + 40 * s),
                      np.deg2rad(roll)], axis=-1)
    T = forward_kinematics(theta, tool)
    eul = np.rad2deg(matrix_to_euler_zyz(T[:, :3, :3]))
    shapes = ("line", "cylindrical", "spherical")
    return Task(tool, Generation("rough", dp_m, 60.0, 2.0, max_fulcrums=5_000_000),
                tuple(MainFulcrum(tuple(T[k, :3, 3].tolist()), 0.4 * k, DefinedOrientation(tuple(eul[k].tolist())))
                      for k in range(n_mfp)),
                tuple(Segment(shapes[k % 3], 0.002) for k in range(n_mfp - 1)), f"<scale {n_mfp} MFPs>")


def bench_scale(sizes: list[int], dp_m: float) -> dict:
    """Fulcrums, time and peak memory for growing tasks; a linear fit of time on fulcrums."""
    rows = []
    for n_mfp in sizes:
        task = scale_task(n_mfp, dp_m)
        t0 = time.perf_counter()
        traj = plan(task)
        dt = time.perf_counter() - t0
        tracemalloc.start()  # a separate run: tracing allocations slows numpy down
        plan(task)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        t1 = time.perf_counter()
        plan(task, verify=False)
        dt_nover = time.perf_counter() - t1
        rows.append({"mfp": n_mfp, "fulcrums": len(traj), "time_s": dt, "time_unverified_s": dt_nover,
                     "peak_memory_mb": peak / 2**20, "us_per_fulcrum": dt / len(traj) * 1e6,
                     "max_tube_distance_m": traj.summary.max_tube_distance_m,
                     "max_pinocchio_error_m": traj.summary.pinocchio.max_position_error_m})
    x = np.array([r["fulcrums"] for r in rows], dtype=float)
    y = np.array([r["time_s"] for r in rows])
    A = np.stack([np.ones_like(x), x], -1)
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    pred = A @ np.array([a, b])
    r2 = 1 - np.sum((y - pred) ** 2) / max(np.sum((y - y.mean()) ** 2), 1e-300)
    return {"dp_m": dp_m, "rows": rows, "fit_intercept_s": float(a), "fit_s_per_fulcrum": float(b),
            "fit_r2": float(r2)}


def _pinocchio_floor(model, q) -> None:
    """The floor of the verification: a bare loop of the Pinocchio calls it makes for each
    fulcrum (the frame Jacobian, which runs the chain's forward kinematics and places the tool
    frame), with nothing stored."""
    import pinocchio as pin  # pinocchio: slow to import, only its own benchmarks need it

    for qi in q:
        pin.computeFrameJacobian(model.model, model.data, qi, model.tool_frame, pin.LOCAL_WORLD_ALIGNED)


def bench_verification(quick: bool, repeat: int) -> dict:
    """Pinocchio verification of the planner's fulcrums (the paper's example: accurate
    generation, 119,947 fulcrums; quick: rough, 898): ``verify`` (one Pinocchio pass for the
    pose and the Jacobian, the errors, σ_min), and that pass alone, against the floor (a bare
    loop of the same Pinocchio calls), interleaved in the same run."""

    task = _paper_task()
    if not quick:
        task = replace(task, generation=replace(task.generation, kind="accurate", max_fulcrums=10_000_000))
    traj = plan(task, verify=False)
    theta, T, tool = traj.link_rad, pose_matrix(traj.position_m, traj.euler_rad), task.tool
    n = len(theta)
    model = IRb6Pinocchio(tool)
    q = link_to_urdf(theta)
    fns = {
        "floor": lambda: _pinocchio_floor(model, q),
        "verify": lambda: model.verify(theta, T, sigma_min=True),
        "pass": lambda: model.tool_frames_bulk(q),
    }
    med = {k: v / n for k, v in _interleaved_medians(fns, repeat).items()}
    checked = model.verify(theta, T, sigma_min=True)
    return {
        "fulcrums": n,
        "floor_s_per_fulcrum": med["floor"], "verify_s_per_fulcrum": med["verify"],
        "verify_to_floor": med["verify"] / med["floor"],
        "pinocchio_pass_s_per_fulcrum": med["pass"],
        "max_position_error_m": float(checked.position_error_m.max()),
    }


def bench_planner(quick: bool, repeat: int) -> dict:
    """The planner end to end: plan (every fulcrum verified) and write CSV or NPZ, and its
    peak memory per fulcrum (tracemalloc). Full run: the paper's example in accurate
    generation (119,947 fulcrums); quick: in rough generation (898)."""

    task = _paper_task()
    if not quick:
        task = replace(task, generation=replace(task.generation, kind="accurate", max_fulcrums=10_000_000))
    traj = plan(task)
    n = len(traj)
    t_plan = _median(lambda: plan(task), repeat)
    with tempfile.TemporaryDirectory() as d:
        t_csv = _median(lambda: write_trajectory(traj, Path(d) / "p.csv"), repeat)
        t_npz = _median(lambda: write_trajectory(traj, Path(d) / "p.npz"), repeat)

    csv_new = _median(lambda: write_csv_columns(io.BytesIO(), traj.columns(), CSV_ROWS_PER_BLOCK), repeat)
    compiled = _native.status()["_csv17"]
    with _native.pure_python("_csv17"):
        csv_pure = _median(lambda: write_csv_columns(io.BytesIO(), traj.columns(), CSV_ROWS_PER_BLOCK),
                           repeat)
    same_c = not compiled or _csv_bytes(traj, pure=False) == _csv_bytes(traj, pure=True)
    names_new = _median(lambda: state_names(traj.states), repeat)
    kept = sum(v.nbytes for v in vars(traj).values() if isinstance(v, np.ndarray))
    traj = None  # free it before measuring the peak
    tracemalloc.start()
    plan(task)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    stages = plan_memory_by_stage(task)
    return {
        "task": f"paper example, {task.generation.kind}", "fulcrums": n, "plan_s": t_plan,
        "csv_write_s": t_csv, "npz_write_s": t_npz, "csv_rows_per_s": n / t_csv,
        "plan_csv_fulcrums_per_s": n / (t_plan + t_csv), "plan_npz_fulcrums_per_s": n / (t_plan + t_npz),
        "peak_bytes_per_fulcrum": peak / n, "kept_bytes_per_fulcrum": kept / n,
        "stage_peak_bytes_per_fulcrum": {k: v / n for k, v in stages.items()},
        "csv_text_s": csv_new,
        "csv_compiled": compiled, "csv_text_pure_python_s": csv_pure,
        "csv_compiled_byte_identical": bool(same_c),
        "state_names_s": names_new,
        "g17_s_per_value": _g17_cost(),
    }


def plan_memory_by_stage(task) -> dict[str, int]:
    """The ``tracemalloc`` peak [B] while each stage of one ``plan(task)`` runs (the memory
    held when it starts included), by the name :data:`~irb6_plan.plan2.generate.STAGES` gives
    it; ``window_alternative`` is the nested plan of the other Θ'5 window policy, whose own
    stages are not counted apart. Measured through ``plan``'s ``stage_hook``."""
    peaks: dict[str, int] = {}

    @contextlib.contextmanager
    def measured(name: str):
        tracemalloc.reset_peak()
        try:
            yield
        finally:
            peaks[name] = max(peaks.get(name, 0), tracemalloc.get_traced_memory()[1])

    tracemalloc.start()
    try:
        plan(task, stage_hook=measured)
    finally:
        tracemalloc.stop()
    return {name: peaks[name] for name in generate.STAGES if name in peaks}


def _csv_bytes(traj, pure: bool) -> bytes:
    """The CSV text of ``traj`` by the C rows (``_csv17``, where in use) or, ``pure``, by the
    pure-Python writer (:func:`irb6_plan._native.pure_python`)."""

    buf = io.BytesIO()
    with _native.pure_python("_csv17") if pure else contextlib.nullcontext():
        formatting.write_csv_columns(buf, traj.columns(), CSV_ROWS_PER_BLOCK)
    return buf.getvalue()


def _g17_cost() -> float:
    """CPython's ``'%.17g'`` [s a value] in a bulk ``%`` of 29 floats a row (the CSV's floats):
    the floor of a CSV writer that formats with it."""
    x = np.random.default_rng(1).normal(size=(4096, 29)).tolist()
    row = ",".join(["%.17g"] * 29) + "\n"
    flat = tuple(v for r in x for v in r)
    return _median(lambda: (row * 4096) % flat, 5) / (4096 * 29)


def bench_single_pose(k: int) -> dict:
    """One pose, all eight branches: ``inverse_kinematics`` against the batched numpy path on the
    same pose (benchmarks/peers.py compares it with other libraries).
    ``path`` names the code that ran ("C (_ik1)" where the optional C kernel is in use, else
    "numpy", the same code as the batched path); with the C kernel, ``numpy_path_s``, ``c_s`` [s]
    and ``c_speedup`` compare it with the numpy path in interleaved rounds (medians)."""
    theta, T, tool = _poses(64, seed=5)
    i = iter(range(10**9))
    ours = _per_call(lambda: inverse_kinematics(T[next(i) % 64], tool), k)
    batched = _per_call(lambda: inverse_kinematics_array(T[next(i) % 64], tool, IRB6.limits, 1e-9, 1e-9), k // 10)
    ik1 = _native.status()["_ik1"]
    out = {"ik_all_branches_single_s": ours, "numpy_batched_s": batched, "speedup": batched / ours,
           "path": "C (_ik1)" if ik1 else "numpy"}
    if ik1:  # the same calls without the C kernel (the numpy path), in alternating rounds
        rounds = []
        for _ in range(15):
            with _native.pure_python("_ik1"):
                p = _per_call(lambda: inverse_kinematics(T[next(i) % 64], tool), max(1, k // 5), 1)
            c = _per_call(lambda: inverse_kinematics(T[next(i) % 64], tool), max(1, k // 5), 1)
            rounds.append((p, c))
        out["numpy_path_s"] = float(np.median([p for p, _ in rounds]))
        out["c_s"] = float(np.median([c for _, c in rounds]))
        out["c_speedup"] = float(np.median([p / c for p, c in rounds]))
    return out


def bench_batch_ik_paths(n: int, repeat: int) -> dict:
    """inverse_kinematics_batch of n poses with the C kernel (``_ik1``) and with the numpy path
    (the module set aside by :func:`irb6_plan._native.pure_python`), alternated ``repeat``
    times in this run; whether Θ' and ``valid`` agree (the same ``valid``; the largest
    difference of Θ' [rad]). The target, within 2x of the best compiled kernel, is measured by
    benchmarks/peers.py (numba)."""
    _, T, tool = _poses(n)
    if not _native.status()["_ik1"]:
        return {"path": "numpy", "skipped": "the C module _ik1 is not in use (not built, or IRB6_PLAN_PURE_PYTHON)"}
    c_t, np_t = [], []
    for _ in range(max(1, repeat)):
        c_t.append(_median(lambda: inverse_kinematics_batch(T, tool), 1))
        with _native.pure_python("_ik1"):
            np_t.append(_median(lambda: inverse_kinematics_batch(T, tool), 1))
    a = inverse_kinematics_batch(T, tool)
    with _native.pure_python("_ik1"):
        b = inverse_kinematics_batch(T, tool)
    return {"path": "C (_ik1)", "c_poses_per_s": n / float(np.median(c_t)),
            "numpy_path_poses_per_s": n / float(np.median(np_t)), "valid_same": bool(np.array_equal(a[1], b[1])),
            "max_difference_rad": float(np.abs(a[0] - b[0]).max())}


def bench_servo(repeat: int) -> dict:
    """Servo setpoints of the paper's example at 2 ms, in process (after one warm-up call); and
    ``servo(timing="fastest")`` of the workcell example with the time law's C passes and with
    numpy's (``pure_python("_topp")``), interleaved (medians of ``repeat``, at most 3, rounds)."""
    traj = plan(_paper_task())
    sp = servo.servo(traj)
    t = _median(lambda: servo.servo(traj), repeat)
    cell = plan(load_task(example_path("workcell_table")), verify=False, alternatives=False)

    def numpy_law():
        with _native.pure_python("_topp"):
            servo.servo(cell, timing="fastest")

    law = _interleaved_medians({"c": lambda: servo.servo(cell, timing="fastest"), "numpy": numpy_law},
                               min(repeat, 3))
    return {"setpoints": len(sp), "servo_s": t, "us_per_setpoint": t / len(sp) * 1e6,
            "workcell_fastest_s": law["c"], "workcell_fastest_numpy_law_s": law["numpy"],
            "workcell_fastest_to_numpy_law": law["c"] / law["numpy"]}


def bench_servo_start(repeat: int) -> dict:
    """Cold CLI processes in one run, interleaved: ``irb6-plan servo`` against ``irb6-plan plan``
    on the paper's example (median wall times [s], bytecode cached; the servo stage's own
    start-up and work is the difference, its target at most 1.5 x plan)."""
    with tempfile.TemporaryDirectory() as d:
        base = [sys.executable, "-m", "irb6_plan.cli"]
        cmds = {c: [*base, c, str(_paper_example_path()), "-o", str(Path(d) / f"{c}.csv"), "-q"]
                for c in ("plan", "servo")}
        t = _startup_times(cmds, repeat, Path(d))
    return {"plan_cli_s": t["plan_compiled"], "servo_cli_s": t["servo_compiled"],
            "ratio": t["servo_compiled"] / t["plan_compiled"]}


FREE_LINE_DT_S = 0.0005
"""dT [s] of the free-generation benchmark: formula (1) gives T / (2·dT) AFP intervals."""


def free_line_task(duration_s: float) -> Task:
    """The paper's line (P to K of paper_example.toml) in free generation over ``duration_s``
    seconds at dT = :data:`FREE_LINE_DT_S`: duration_s / (2·dT) + 1 fulcrums (200,001 at 200 s)."""
    task = _paper_task()
    p, k = task.fulcrums
    return replace(task, fulcrums=(p, replace(k, time_s=p.time_s + duration_s)),
                   segments=tuple(replace(sg, dt_s=FREE_LINE_DT_S) for sg in task.segments),
                   generation=replace(task.generation, kind="free", max_fulcrums=10_000_000))


def bench_free_line(quick: bool, repeat: int) -> dict:
    """Free generation of the paper's line (:func:`free_line_task`, 200 s; quick: 2 s): the
    peak memory of ``plan()`` a fulcrum (tracemalloc) and by stage, and plan + check + CSV
    (``plan`` with the Pinocchio check, then ``write_trajectory`` to a CSV) a fulcrum against
    the floor, a bare loop of the check's Pinocchio calls on the same fulcrums
    (:func:`_pinocchio_floor`), interleaved in ``repeat`` rounds (medians); also ``plan``
    without the check, to split the time."""
    task = free_line_task(2.0 if quick else 200.0)
    traj = plan(task)
    n = len(traj)
    model = IRb6Pinocchio(task.tool, robot=task.robot)
    q = link_to_urdf(traj.link_rad)
    traj = None  # free it before measuring the peak
    tracemalloc.start()
    plan(task)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    stages = plan_memory_by_stage(task)
    with tempfile.TemporaryDirectory() as d:
        fns = {"end_to_end": lambda: write_trajectory(plan(task), Path(d) / "free.csv"),
               "unverified": lambda: plan(task, verify=False), "floor": lambda: _pinocchio_floor(model, q)}
        med = {k: v / n for k, v in _interleaved_medians(fns, repeat).items()}
    return {"task": f"the paper's line, free, {task.fulcrums[1].time_s - task.fulcrums[0].time_s:g} s",
            "fulcrums": n, "peak_bytes_per_fulcrum": peak / n,
            "stage_peak_bytes_per_fulcrum": {k: v / n for k, v in stages.items()},
            "end_to_end_s_per_fulcrum": med["end_to_end"], "unverified_s_per_fulcrum": med["unverified"],
            "floor_s_per_fulcrum": med["floor"], "end_to_end_to_floor": med["end_to_end"] / med["floor"]}


PEERS_SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "peers.py"
"""benchmarks/peers.py of the repository this module sits in (a source checkout or an editable
install); an installed wheel has no benchmarks/ (``--peers DIR`` names one)."""


def run_peers(script: Path | None, quick: bool) -> dict:
    """benchmarks/peers.py's ``run(quick)`` (the other libraries, each skipped where absent),
    loaded from ``script``; ``{"skipped": why}`` without it."""
    if script is None:
        return {"skipped": "not asked for (--no-peers)"}
    if not script.is_file():
        return {"skipped": f"{script} not found (a source checkout has benchmarks/peers.py; --peers DIR names it)"}

    spec = importlib.util.spec_from_file_location("irb6_plan_benchmark_peers", script)
    peers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(peers)
    res = peers.run(quick)
    return {**res, "table": peers.format_rows(res)}


def peer_figures(peers: dict) -> dict:
    """The peers' figures that :data:`TARGETS` bounds, each where its peer ran (else absent),
    with ``skipped`` naming the peers that did not."""
    if "skipped" in peers:
        return {"skipped": peers["skipped"]}
    lm, nb, c = peers["single_pose"].get("rtb_ik_LM", {}), peers["batch_ik_numba"], peers["clik"]
    out = {"rtb_ik_LM_ratio": lm.get("interleaved_ratio"), "numba_ratio": nb.get("ratio"),
           "clik_speedup": c.get("speedup_batch_vs_clik")}
    skipped = [v["skipped"].split(";")[0] for v in (lm, nb, c) if "skipped" in v]
    return {**{k: v for k, v in out.items() if v is not None}, **({"skipped": "; ".join(skipped)} if skipped else {})}


STUDY_ROUNDS = 7
"""Rounds of the study against ``plan()``, each timed in turn (medians): one ``plan()`` of the
workcell task varies by a third from call to call on a shared machine, the study of 25
placements less."""


def bench_study(quick: bool) -> dict:
    """The placement study of the workcell example (obstacles, the certified motion check) on
    a grid about its own placement, in-process, per placement, without and with ``--cycle``,
    against one ``plan()`` of the task (verified, as ``irb6-plan plan`` plans it), one
    ``plan()`` + ``servo(timing="fastest")``, and the same placements one ``plan()`` each, all
    in this run."""

    task = load_task(example_path("workcell_table"))
    x, y = (study.parse_axis("--x", "0.55:0.65:2"), study.parse_axis("--y", "-0.05:0.05:2")) if quick else (
        study.parse_axis("--x", "0.45:0.75:5"), study.parse_axis("--y", "-0.2:0.2:5"))
    cells = study.cell_frames(task, x, y)
    plan(task)  # warm-up: imports, the URDF
    rows = study.run_study(task, cells, progress=False)
    rounds = 1 if quick else STUDY_ROUNDS
    med = _interleaved_medians({"plan": lambda: plan(task),
                                "study": lambda: study.run_study(task, cells, progress=False)}, rounds)
    plan_s, per = med["plan"], med["study"] / len(cells)
    t0 = time.perf_counter()
    for c in cells:  # the same placements, one plan() each (the study before its blocks)
        study.evaluate_cell(task, c)
    per_alone = (time.perf_counter() - t0) / len(cells)
    few = cells[[k for k, r in enumerate(rows) if r["feasible"]][:1 if quick else 5]]
    servo.servo(plan(task), timing="fastest")  # warm-up: toppra, scipy
    plan_servo_s = _median(lambda: servo.servo(plan(task), timing="fastest"), 1 if quick else 3)
    t0 = time.perf_counter()
    timed = study.run_study(task, few, progress=False, cycle=True)
    per_cycle = (time.perf_counter() - t0) / len(few)
    dask = {} if quick else _bench_study_dask(study, task)
    return {**dask, "task": "workcell_table.toml", "placements": len(cells),
            "feasible": sum(r["feasible"] for r in rows),
            "plan_s": plan_s, "per_placement_s": per, "per_placement_to_plan": per / plan_s,
            "per_placement_plan_each_s": per_alone, "per_placement_to_plan_each": per / per_alone,
            "cycle_placements": len(few), "cycle_feasible": sum(r["feasible"] for r in timed),
            "plan_servo_s": plan_servo_s, "per_placement_cycle_s": per_cycle,
            "per_placement_cycle_to_plan": per_cycle / plan_s,
            "per_placement_cycle_to_plan_servo": per_cycle / plan_servo_s}


def _bench_study_dask(study, task: Task) -> dict:
    """A 20 × 10 study of the workcell (200 placements) in process and on a 2-process Dask
    LocalCluster (``--workers 2``, its start and close included), interleaved, best of two
    each; ``skipped`` without distributed."""
    try:
        import distributed  # noqa: F401  # distributed (optional): only this benchmark's Dask half
    except ImportError:
        return {"skipped": "Dask's distributed is not installed (pip install 'irb6_plan[study]')"}
    cells = study.cell_frames(task, study.parse_axis("--x", "0.4:0.95:20"), study.parse_axis("--y", "-0.3:0.3:10"))
    times: dict[str, list[float]] = {"in": [], "workers": []}
    for _ in range(2):
        for k, workers in (("in", None), ("workers", 2)):
            t0 = time.perf_counter()
            study.run_study(task, cells, workers=workers, progress=False)
            times[k].append(time.perf_counter() - t0)
    best = {k: min(v) for k, v in times.items()}
    return {"dask_placements": len(cells), "dask_in_process_s": best["in"], "dask_workers_s": best["workers"],
            "dask_to_in_process": best["workers"] / best["in"]}


def run(quick: bool = False, peers: Path | None = PEERS_SCRIPT) -> dict:
    """Run every benchmark; ``quick`` uses small sizes (for the test suite); ``peers``: the
    script of the other libraries' benchmarks (:data:`PEERS_SCRIPT`; None: not run). ``targets``
    lists each of :data:`TARGETS` with this run's figure and whether it met the bound."""
    n = 20_000 if quick else 1_000_000
    repeat = 2 if quick else 3
    res = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "numpy": np.__version__},
        "quick": quick,
        "kinematics": bench_kinematics(n, repeat),
        "paper_example": bench_paper(1 if quick else 5),
        "scale": bench_scale([4, 6] if quick else [8, 16, 32, 50], 1e-3 if quick else 1e-5),
        "verification": bench_verification(quick, 2 if quick else 5),
        "planner": bench_planner(quick, 1 if quick else 3),
        "single_pose": bench_single_pose(200 if quick else 5000),
        "batch_ik_paths": bench_batch_ik_paths(n, repeat + 2),
        "servo": bench_servo(1 if quick else 5),
        "servo_start": bench_servo_start(1 if quick else 3),
        "study": bench_study(quick),
        "free_line": bench_free_line(quick, 2 if quick else 3),
        "peers": run_peers(peers, quick),
    }
    res["peer_figures"] = peer_figures(res["peers"])
    res["targets"] = [{"target": t.label, "measured": t.measured(res), "bound": t.bound, "at_most": t.at_most,
                       "unit": t.unit, "scale": t.scale, "met": t.met(res),
                       **({"skipped": t.skipped(res)} if t.met(res) is None else {})} for t in TARGETS]
    return res


def format_verdicts(res: dict) -> list[str]:
    """The targets' table: each target of :data:`TARGETS`, this run's figure, the bound and
    the verdict (met, or missed by how much)."""
    rows = ["| target | this run | bound | verdict |", "| --- | --- | --- | --- |"]
    for t in TARGETS:
        v = t.measured(res)
        task = res.get(t.section, {}).get("task") if t.section in ("planner", "free_line") else None
        label = f"{t.label} ({task})" if task else t.label
        bound = f"{'<=' if t.at_most else '>='} {t.figures(t.bound)}"
        if v is None:
            rows.append(f"| {label} | | {bound} | skipped: {t.skipped(res)} |")
            continue
        if t.met(res):
            verdict = "met"
        else:
            short = v / t.bound if t.at_most else t.bound / v if v > 0 else float("inf")
            verdict = f"missed, x{short:.2f} from the bound"
        rows.append(f"| {label} | {t.figures(v)} | {bound} | {verdict} |")
    return rows


def _verification_rows(v: dict) -> list[str]:
    us = 1e6
    return [
        f"| verification, the planner's {v['fulcrums']:,} fulcrums (pose, errors, σ_min) | "
        f"{v['verify_s_per_fulcrum'] * us:.2f} us/fulcrum | the floor (a bare loop of its Pinocchio calls): "
        f"{v['floor_s_per_fulcrum'] * us:.2f} us | x{v['verify_to_floor']:.2f} of the floor |",
        f"| of which one Pinocchio pass (pose + Jacobian) | {v['pinocchio_pass_s_per_fulcrum'] * us:.2f} us | | |",
    ]


def _planner_rows(pl: dict) -> list[str]:
    return [
        f"| planner + CSV, {pl['task']} ({pl['fulcrums']:,} fulcrums) | {pl['plan_csv_fulcrums_per_s']:.3g} fulcrums/s "
        f"| | |",
        f"| planner + NPZ | {pl['plan_npz_fulcrums_per_s']:.3g} fulcrums/s | | |",
        f"| plan / CSV / NPZ write | {pl['plan_s']:.3f} / {pl['csv_write_s']:.3f} / {pl['npz_write_s']:.3f} s "
        f"({pl['csv_rows_per_s']:.3g} CSV rows/s) | | |",
        f"| singular-state names (CSV, NPZ, JSON) | {pl['state_names_s'] * 1e3:.1f} ms | | |",
        (f"| CSV text, C rows (`_csv17`) vs the pure-Python writer | {pl['csv_text_s']:.3f} s | "
         f"{pl['csv_text_pure_python_s']:.3f} s | x{pl['csv_text_pure_python_s'] / pl['csv_text_s']:.2f}, "
         f"byte-identical: {pl['csv_compiled_byte_identical']} |" if pl["csv_compiled"] else
         "| CSV text, C rows (`_csv17`) | not built (no C compiler at install, or IRB6_PLAN_PURE_PYTHON set): "
         "the pure-Python writer ran | | |"),
        f"| CPython '%.17g' in a bulk % | {pl['g17_s_per_value'] * 1e9:.0f} ns/value | | |",
        f"| peak memory of plan() | {pl['peak_bytes_per_fulcrum']:.0f} B/fulcrum (the trajectory keeps "
        f"{pl['kept_bytes_per_fulcrum']:.0f}) | | |",
        "| its peak by stage (B/fulcrum) | " + ", ".join(
            f"{k} {v:.0f}" for k, v in pl["stage_peak_bytes_per_fulcrum"].items() if v >= 1) + " | | |",
    ]


def _ik_rows(sp: dict, bp: dict) -> list[str]:
    us = 1e6
    rows = [f"| single pose, all eight branches ({sp['path']}) | {sp['ik_all_branches_single_s'] * us:.1f} us | "
            f"the batched numpy path on one pose: {sp['numpy_batched_s'] * us:.0f} us | x{sp['speedup']:.1f} |"]
    if "c_speedup" in sp:
        rows.append(f"| the same, C kernel against the numpy path, interleaved rounds (medians) | "
                    f"{sp['c_s'] * us:.1f} us | numpy path: "
                    f"{sp['numpy_path_s'] * us:.1f} us | x{sp['c_speedup']:.2f} |")
    if "skipped" in bp:
        rows.append(f"| batched IK, C kernel (`_ik1`) vs the numpy path | skipped: {bp['skipped']} | | |")
    elif bp:
        rows.append(f"| batched IK, C kernel (`_ik1`) vs the numpy path (alternated) | {bp['c_poses_per_s']:.3g} "
                    f"poses/s | {bp['numpy_path_poses_per_s']:.3g} poses/s | "
                    f"x{bp['c_poses_per_s'] / bp['numpy_path_poses_per_s']:.2f}, "
                    f"valid the same: {bp['valid_same']}, Θ' within {bp['max_difference_rad']:.1e} rad |")
    return rows


def _start_up_rows(p: dict, sv: dict, ss: dict) -> list[str]:
    return [
        f"| irb6-plan --help | {p['help_s_compiled'] * 1e3:.0f} ms (no bytecode cache: {p['help_s'] * 1e3:.0f}) | "
        f"python alone: {p['python_startup_s_compiled'] * 1e3:.0f} ms | |",
        f"| import irb6_plan / then its kinematics | {p['import_irb6_plan_s'] * 1e3:.0f} / "
        f"{p['import_kinematics_s'] * 1e3:.0f} ms | import numpy: {p['import_numpy_s'] * 1e3:.0f} ms | "
        f"x{p['import_ratio_to_numpy']:.2f} / x{p['import_kinematics_ratio_to_numpy']:.2f} |",
        f"| paper example on the CLI, whole process | {p['cli_run_s_compiled'] * 1e3:.0f} ms (no bytecode cache: "
        f"{p['cli_run_s'] * 1e3:.0f}) | import pinocchio alone: {p['import_pinocchio_s_compiled'] * 1e3:.0f} ms | |",
        f"| servo setpoints, paper example, in process | {sv['servo_s']:.3f} s ({sv['setpoints']:,} setpoints, "
        f"{sv['us_per_setpoint']:.0f} us each) | | |",
        f"| servo fastest, workcell example, in process | {sv['workcell_fastest_s']:.3f} s | the time law in numpy "
        f"(`pure_python(\"_topp\")`): {sv['workcell_fastest_numpy_law_s']:.3f} s | "
        f"x{sv['workcell_fastest_to_numpy_law']:.2f} |",
        f"| servo on the CLI, paper example, cold process, bytecode cached | {ss['servo_cli_s']:.2f} s | plan: "
        f"{ss['plan_cli_s']:.2f} s | x{ss['ratio']:.2f} |",
    ]


def _free_rows(fl: dict) -> list[str]:
    us = 1e6
    return [
        f"| free generation, {fl['task']} ({fl['fulcrums']:,} fulcrums): plan + check + CSV | "
        f"{fl['end_to_end_s_per_fulcrum'] * us:.2f} us/fulcrum | the floor (a bare loop of the check's Pinocchio "
        f"calls): {fl['floor_s_per_fulcrum'] * us:.2f} us | x{fl['end_to_end_to_floor']:.1f} of the floor |",
        f"| of which plan() without the check | {fl['unverified_s_per_fulcrum'] * us:.2f} us/fulcrum | | |",
        f"| its peak memory of plan() | {fl['peak_bytes_per_fulcrum']:.0f} B/fulcrum; by stage: " + ", ".join(
            f"{k} {v:.0f}" for k, v in fl["stage_peak_bytes_per_fulcrum"].items() if v >= 1) + " | | |",
    ]


def format_measures(res: dict) -> list[str]:
    """The measures' table: each measure, ours, the alternative measured in the same run (the
    pure-Python path, the floor, another method) and the ratio."""
    return ["| measure | ours | alternative, same run | ratio |", "| --- | --- | --- | --- |",
            *_verification_rows(res["verification"]), *_planner_rows(res["planner"]),
            *_ik_rows(res["single_pose"], res.get("batch_ik_paths", {})),
            *_start_up_rows(res["paper_example"], res["servo"], res["servo_start"]), *_free_rows(res["free_line"]),
            *_study_rows(res["study"])]


def _study_rows(st: dict) -> list[str]:
    ms = 1e3
    return [
        f"| placement study, {st['task']}, {st['placements']} placements ({st['feasible']} feasible), per placement "
        f"| {st['per_placement_s'] * ms:.1f} ms | one plan() of the task: {st['plan_s'] * ms:.1f} ms "
        f"| x{st['per_placement_to_plan']:.2f} |",
        f"| the same placements, one plan() each (unverified) | {st['per_placement_plan_each_s'] * ms:.1f} ms | "
        f"the study's blocks: {st['per_placement_s'] * ms:.1f} ms | x{st['per_placement_to_plan_each']:.2f} |",
        f"| the same with --cycle, {st['cycle_placements']} placements ({st['cycle_feasible']} feasible) "
        f"| {st['per_placement_cycle_s'] * ms:.0f} ms | plan() + servo fastest: {st['plan_servo_s'] * ms:.0f} ms "
        f"| x{st['per_placement_cycle_to_plan_servo']:.2f} (x{st['per_placement_cycle_to_plan']:.2f} of plan()) |",
        *([f"| the study of {st['dask_placements']} placements on 2 Dask workers (start included) "
           f"| {st['dask_workers_s']:.2f} s | in process: {st['dask_in_process_s']:.2f} s "
           f"| x{st['dask_to_in_process']:.2f} |"] if "dask_to_in_process" in st else []),
    ]


def _kinematics_rows(k: dict, p: dict) -> list[str]:
    return [
        f"| batched IK, {k['poses']:,} poses (2 threads) | {k['ik_batch_poses_per_s']:.3g} poses/s |",
        f"| batched IK, one thread | {k['ik_batch_1thread_poses_per_s']:.3g} poses/s |",
        f"| IK with all eight branches | {k['ik_all_branches_poses_per_s']:.3g} poses/s |",
        f"| batched FK | {k['fk_poses_per_s']:.3g} poses/s |",
        f"| batched IK / FK into preallocated `out` | {k['ik_batch_out_poses_per_s']:.3g} / "
        f"{k['fk_out_poses_per_s']:.3g} poses/s |",
        f"| IK largest position error | {k['ik_max_position_error_m']:.1e} m |",
        f"| single pose, inverse_kinematics | {k['ik_single_pose_s'] * 1e6:.1f} us |",
        f"| single pose, inverse_kinematics_batch | {k['ik_single_pose_batch_api_s'] * 1e6:.1f} us |",
        f"| paper example, rough, in process, unverified | {p['plan_unverified_s'] * 1e3:.1f} ms "
        f"({p['fulcrums']} fulcrums) |",
        f"| CLI whole run, start-up included, no bytecode cache | {p['cli_run_s'] * 1e3:.0f} ms (python alone "
        f"{p['python_startup_s'] * 1e3:.0f} ms, import irb6_plan {p['import_irb6_plan_s'] * 1e3:.0f} ms) |",
    ]


def format_table(res: dict) -> str:
    s = res["scale"]
    lines = [
        f"machine: {res['machine']['platform']}, {res['machine']['cpus']} cores, Python "
        f"{res['machine']['python']}, numpy {res['machine']['numpy']}"
        + (" (quick: small sizes)" if res["quick"] else ""),
        "", *format_verdicts(res), "",
        "| measure | value |", "| --- | --- |", *_kinematics_rows(res["kinematics"], res["paper_example"]),
        "", *format_measures(res), "",
        *(["Against other libraries (benchmarks/peers.py, in this run):", "", *res["peers"]["table"], ""]
          if "table" in res["peers"] else [f"Against other libraries: skipped ({res['peers']['skipped']})", ""]),
        f"Scale (rough generation, DP = {s['dp_m']:g} m):",
        "",
        "| MFPs | fulcrums | time [s] | unverified [s] | us/fulcrum | peak memory [MB] | largest tube distance [m] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in s["rows"]:
        lines.append(f"| {r['mfp']} | {r['fulcrums']:,} | {r['time_s']:.3f} | {r['time_unverified_s']:.3f} | "
                     f"{r['us_per_fulcrum']:.1f} | {r['peak_memory_mb']:.1f} | {r['max_tube_distance_m']:.2e} |")
    lines.append("")
    lines.append(f"Linear fit: time = {s['fit_intercept_s']:.3f} s + {s['fit_s_per_fulcrum'] * 1e6:.2f} us x "
                 f"fulcrums, R^2 = {s['fit_r2']:.4f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="irb6-plan bench", description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--quick", action="store_true", help="small sizes (seconds, not minutes)")
    ap.add_argument("--json", default=None, help="write the results as JSON to this file")
    peers = ap.add_mutually_exclusive_group()
    peers.add_argument("--peers", metavar="DIR", default=None,
                       help="the folder with peers.py, the other libraries' benchmarks, run in the same run "
                            "(default: the repository's benchmarks/, where this package runs from a checkout)")
    peers.add_argument("--no-peers", action="store_true", help="do not run the other libraries' benchmarks")
    args = ap.parse_args(argv)
    script = None if args.no_peers else PEERS_SCRIPT if args.peers is None else Path(args.peers) / PEERS_SCRIPT.name
    if args.peers is not None and not script.is_file():  # bad input: one line, exit 2, nothing measured
        print(f"irb6-plan bench: error: --peers {args.peers}: no {PEERS_SCRIPT.name} there", file=sys.stderr)
        return 2
    if args.json:  # an output the system refuses fails now, not after the benchmark's minutes
        check_writable(args.json)
    res = run(args.quick, script)
    print(format_table(res))
    if args.json:
        atomic_write_text(args.json, json.dumps(res, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

