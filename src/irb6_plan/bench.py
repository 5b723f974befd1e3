"""Benchmarks: closed-form kinematics against Pinocchio's damped least squares, PLAN2 end to
end, the command line's start-up, and PLAN2's scaling. ``python -m irb6_plan.bench`` or
``irb6-plan bench``; ``--quick`` for a small run; ``--json PATH`` writes the table.

Speed is reported as throughput, times and ratios measured in one run on this machine; the
tests only check that the benchmark runs (never how fast).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["main", "run"]

TOOL = (0.05, 0.16)
POSE_TOL_M = 1e-9


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _poses(n: int, seed: int = 7):
    from .kinematics import Tool, forward_kinematics
    from .params import LIMITS

    rng = np.random.default_rng(seed)
    theta = rng.uniform(LIMITS.lower_array, LIMITS.upper_array, (n, 5))
    tool = Tool(*TOOL)
    return theta, forward_kinematics(theta, tool), tool


def bench_kinematics(n: int, repeat: int) -> dict:
    """Batched FK and IK of n reachable poses (tool included), a single pose, all branches."""
    from .kinematics import forward_kinematics, inverse_kinematics, inverse_kinematics_batch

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
        "ik_target_min_poses_per_s": 5e6,
        "ik_aim_poses_per_s": 2e7,
        "ik_arithmetic_limit_poses_per_s": 5e7,
    }


def _clik(model, data, fid, oMdes, q0, it_max=1000, eps=POSE_TOL_M, damp=1e-12):
    """Pinocchio's damped least-squares (CLIK) as in its documentation's example."""
    import pinocchio as pin

    q = q0.copy()
    for i in range(it_max):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if np.linalg.norm(err[:3]) < eps and np.linalg.norm(err[3:]) < eps:
            return q, True, i
        J = pin.computeFrameJacobian(model, data, q, fid)
        J = -np.dot(pin.Jlog6(iMd.inverse()), J)
        v = -J.T.dot(np.linalg.solve(J.dot(J.T) + damp * np.eye(6), err))
        q = pin.integrate(model, q, v)
    return q, False, it_max


def bench_clik(m: int, closed_form_s_per_pose: float, single_s: float) -> dict:
    """Pinocchio CLIK on m of the same poses, to the same 1e-9 m, from the home pose."""
    import pinocchio as pin

    from .params import HOME_LINK_DEG, LIMITS
    from .pinocchio_model import IRb6Pinocchio
    from .urdf import link_to_urdf, urdf_to_link

    theta, T, tool = _poses(m, seed=11)
    model = IRb6Pinocchio(tool)
    q0 = link_to_urdf(np.deg2rad(HOME_LINK_DEG))
    failures = 0
    outside = 0
    iters = []
    t0 = time.perf_counter()
    for k in range(m):
        q, ok, it = _clik(model.model, model.data, model.tool_frame, pin.SE3(T[k]), q0)
        iters.append(it)
        if not ok:
            failures += 1
        elif not LIMITS.contains(urdf_to_link(q)):
            outside += 1
    per_pose = (time.perf_counter() - t0) / m
    return {
        "poses": m,
        "clik_s_per_pose": per_pose,
        "clik_failures": failures,
        "clik_converged_outside_limits": outside,
        "clik_median_iterations": float(np.median(iters)),
        "closed_form_batch_s_per_pose": closed_form_s_per_pose,
        "speedup_batch_vs_clik": per_pose / closed_form_s_per_pose,
        "speedup_single_vs_clik": per_pose / single_s,
        "closed_form_failures": 0,
        "target_speedup": 1000.0,
    }


def _paper_task():
    from .task import load_task

    return load_task(Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml")))


def bench_paper(repeat: int) -> dict:
    """The paper's example, rough generation, every fulcrum verified with Pinocchio."""
    from .plan2 import plan

    task = _paper_task()
    plan(task)  # warm: imports, Pinocchio model load
    t_full = _best(lambda: plan(task), repeat)
    t_nover = _best(lambda: plan(task, verify=False), repeat)
    n = len(plan(task, verify=False))
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "p.csv"
        cmd = [sys.executable, "-m", "irb6_plan.cli", "plan", str(_paper_example_path()), "-o", str(out), "-q"]
        t_cli = _best(lambda: subprocess.run(cmd, check=True), repeat)
        t_import = _best(lambda: subprocess.run([sys.executable, "-c", "import irb6_plan"], check=True), repeat)
        t_python = _best(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), repeat)
    return {"fulcrums": n, "plan_verified_s": t_full, "plan_unverified_s": t_nover,
            "target_plan_s": 0.2, "cli_run_s": t_cli, "target_cli_s": 1.0,
            "import_irb6_plan_s": t_import, "python_startup_s": t_python}


def example_path(name: str) -> Path:
    """The shipped example ``name`` (``paper_example``, ``mixed_rough``, ...) as a path."""
    return Path(str(resources.files("irb6_plan") / "data" / "examples" / f"{name}.toml"))


def _paper_example_path() -> Path:
    return example_path("paper_example")


def scale_task(n_mfp: int, dp_m: float = 1e-5):
    """A task of n_mfp MFPs (2..50) mixing line, cylindrical and spherical segments."""
    from .kinematics import Tool, forward_kinematics
    from .rotations import matrix_to_euler_zyz
    from .task import parse_task

    tool = Tool(0.0, 0.16)
    s = np.linspace(0.0, 1.0, 50)[:n_mfp]
    roll = np.where(np.arange(n_mfp) % 2 == 0, -60.0, 240.0)  # the wrist rolls 300° a segment
    theta = np.stack([np.deg2rad(-150 + 300 * s), np.deg2rad(-85 + 20 * np.sin(6 * s)),
                      np.deg2rad(10 + 15 * np.cos(5 * s)), np.deg2rad(-30 + 40 * s),
                      np.deg2rad(roll)], axis=-1)
    T = forward_kinematics(theta, tool)
    eul = np.rad2deg(matrix_to_euler_zyz(T[:, :3, :3]))
    shapes = ["line", "cylindrical", "spherical"]
    data = {
        "tool": {"l6": 0.0, "lambda6": 0.16},
        "generation": {"kind": "rough", "DP": dp_m, "DF": 60.0, "DFW": 2.0, "max_fulcrums": 5_000_000},
        "fulcrum": [{"position": T[k, :3, 3].tolist(), "T": 0.4 * k,
                     "orientation": {"euler": eul[k].tolist()}} for k in range(n_mfp)],
        "segment": [{"shape": shapes[k % 3], "dT": 0.002} for k in range(n_mfp - 1)],
    }
    return parse_task(data, f"<scale {n_mfp} MFPs>")


def bench_scale(sizes: list[int], dp_m: float) -> dict:
    """Fulcrums, time and peak memory for growing tasks; a linear fit of time on fulcrums."""
    from .plan2 import plan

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
                     "max_tube_distance_m": traj.summary["max_tube_distance_m"],
                     "max_pinocchio_error_m": traj.summary["pinocchio"]["max_position_error_m"]})
    x = np.array([r["fulcrums"] for r in rows], dtype=float)
    y = np.array([r["time_s"] for r in rows])
    A = np.stack([np.ones_like(x), x], -1)
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    pred = A @ np.array([a, b])
    r2 = 1 - np.sum((y - pred) ** 2) / max(np.sum((y - y.mean()) ** 2), 1e-300)
    return {"dp_m": dp_m, "rows": rows, "fit_intercept_s": float(a), "fit_s_per_fulcrum": float(b),
            "fit_r2": float(r2)}


def run(quick: bool = False) -> dict:
    """Run every benchmark; ``quick`` uses small sizes (for the test suite)."""
    n = 20_000 if quick else 1_000_000
    repeat = 2 if quick else 3
    kin = bench_kinematics(n, repeat)
    cf_per_pose = 1.0 / kin["ik_batch_poses_per_s"]
    clik = bench_clik(5 if quick else 200, cf_per_pose, kin["ik_single_pose_batch_api_s"])
    paper = bench_paper(1 if quick else 5)
    scale = bench_scale([4, 6] if quick else [8, 16, 32, 50], 1e-3 if quick else 1e-5)
    return {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "numpy": np.__version__},
        "quick": quick,
        "kinematics": kin,
        "clik": clik,
        "paper_example": paper,
        "scale": scale,
    }


def format_table(res: dict) -> str:
    k, c, p, s = res["kinematics"], res["clik"], res["paper_example"], res["scale"]
    lines = [
        f"machine: {res['machine']['platform']}, {res['machine']['cpus']} cores, Python "
        f"{res['machine']['python']}, numpy {res['machine']['numpy']}",
        "",
        "| measure | value | target |",
        "| --- | --- | --- |",
        f"| batched IK, {k['poses']:,} poses (2 threads) | {k['ik_batch_poses_per_s']:.3g} poses/s | >= 5e6, aim 2e7 |",
        f"| batched IK, one thread | {k['ik_batch_1thread_poses_per_s']:.3g} poses/s | |",
        f"| IK with all eight branches | {k['ik_all_branches_poses_per_s']:.3g} poses/s | |",
        f"| batched FK | {k['fk_poses_per_s']:.3g} poses/s | >= IK |",
        f"| batched IK / FK into preallocated `out` | {k['ik_batch_out_poses_per_s']:.3g} / "
        f"{k['fk_out_poses_per_s']:.3g} poses/s | |",
        f"| IK largest position error | {k['ik_max_position_error_m']:.1e} m | <= 1e-9 m |",
        f"| IK distance to the 5e7 poses/s limit | "
        f"x{k['ik_arithmetic_limit_poses_per_s'] / k['ik_batch_poses_per_s']:.1f} | |",
        f"| single pose, inverse_kinematics | {k['ik_single_pose_s'] * 1e6:.1f} us | |",
        f"| single pose, inverse_kinematics_batch | {k['ik_single_pose_batch_api_s'] * 1e6:.1f} us | |",
        f"| Pinocchio CLIK, {c['poses']} poses | {c['clik_s_per_pose'] * 1e3:.2f} ms/pose, "
        f"{c['clik_median_iterations']:.0f} iterations (median) | |",
        f"| CLIK failures / converged outside limits | {c['clik_failures']} / "
        f"{c['clik_converged_outside_limits']} (closed form: 0) | |",
        f"| speed-up, batched closed form vs CLIK | x{c['speedup_batch_vs_clik']:.3g} | >= 1000 |",
        f"| speed-up, one closed-form call (inverse_kinematics_batch) vs CLIK | x{c['speedup_single_vs_clik']:.3g} | |",
        f"| paper example, rough + Pinocchio, in process | {p['plan_verified_s'] * 1e3:.1f} ms "
        f"({p['fulcrums']} fulcrums; {p['plan_unverified_s'] * 1e3:.1f} ms unverified) | < 200 ms |",
        f"| CLI whole run, start-up included | {p['cli_run_s'] * 1e3:.0f} ms (python alone "
        f"{p['python_startup_s'] * 1e3:.0f} ms, import irb6_plan {p['import_irb6_plan_s'] * 1e3:.0f} ms) | < 1000 ms |",
        "",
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
    ap = argparse.ArgumentParser(prog="irb6-plan bench", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (seconds, not minutes)")
    ap.add_argument("--json", default=None, help="write the results as JSON to this file")
    args = ap.parse_args(argv)
    res = run(args.quick)
    print(format_table(res))
    if args.json:
        from .trajectory import atomic_write_text

        atomic_write_text(args.json, json.dumps(res, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
