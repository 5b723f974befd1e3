"""The peers: irb6_plan's inverse kinematics against other libraries, in one run.

    python benchmarks/peers.py [--quick] [--json FILE]

Not a user's command: ``irb6-plan bench`` runs it in its own run where it finds this file (and
prints these targets' verdicts, whose bounds it declares); alone, it prints its own table. The peers are
optional (``pip install ".[bench]"``: Robotics Toolbox, ikpy, numba) and a row whose peer is
absent says it was skipped and why. It measures one pose, all eight branches, against Robotics
Toolbox's ``ik_LM`` and ``ikine_LM`` and ikpy on the same URDF and poses (target: ours at least
5x faster than ``ik_LM``), the batched inverse against the same working branch compiled with
numba (target: ours within 2x of it), and both against Pinocchio's damped least squares (CLIK,
from its documentation, on the same URDF and poses; target: the batch at least 1000x faster).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from irb6_plan.bench import TARGETS, _median, _per_call, _poses

PEERS = "the peers are optional: pip install '.[bench]'"
POSE_TOL_M = 1e-9
"""CLIK stops when the position and the orientation errors are both below this [m, rad]."""


def _bound(key: str) -> float:
    """The bound of irb6_plan.bench's target on ``peer_figures[key]`` (each declared there once)."""
    return next(t.bound for t in TARGETS if t.section == "peer_figures" and t.key == key)


TARGET_RTB_RATIO = _bound("rtb_ik_LM_ratio")
"""One pose, all eight branches: at least this many times faster than Robotics Toolbox's ``ik_LM``."""
TARGET_NUMBA_RATIO = _bound("numba_ratio")
"""The batched inverse: within this factor of the same branch compiled with numba."""
TARGET_CLIK_SPEEDUP = _bound("clik_speedup")
"""The batched inverse: at least this many times faster a pose than Pinocchio's CLIK."""


def _skipped(what: str, exc: BaseException) -> dict:
    return {"skipped": f"{what} is not available ({type(exc).__name__}: {exc}); {PEERS}"}


def single_pose_peers(k: int) -> dict:
    """One pose, all eight branches (``inverse_kinematics``) against the peers on the same poses
    [s a call]; Robotics Toolbox's ``ik_LM`` also in interleaved rounds (medians), so that the
    load of a shared machine hits both alike."""
    from irb6_plan.kinematics import inverse_kinematics
    from irb6_plan.urdf import urdf_path

    theta, T, tool = _poses(64, seed=5)
    i = iter(range(10**9))
    ours = _per_call(lambda: inverse_kinematics(T[next(i) % 64], tool), k)
    out: dict = {"ours_s": ours}
    offset = np.eye(4)
    offset[:3, 3] = tool.offset
    try:
        import roboticstoolbox as rtb

        robot = rtb.Robot.URDF(str(urdf_path()))
        ok = []
        lm = _per_call(lambda: ok.append(robot.ik_LM(T[next(i) % 64], end="flange", tool=offset).success), 200, 3)
        ik = _per_call(lambda: robot.ikine_LM(T[next(i) % 64], end="flange", tool=offset), 20, 3)
        rounds = []  # interleaved rounds: the load of a shared machine hits both alike
        for _ in range(15):
            a = _per_call(lambda: inverse_kinematics(T[next(i) % 64], tool), 300, 1)
            b = _per_call(lambda: robot.ik_LM(T[next(i) % 64], end="flange", tool=offset), 30, 1)
            rounds.append((a, b))
        out["rtb_ik_LM"] = {"s": lm, "ratio_to_ours": lm / ours, "success_rate": float(np.mean(ok)),
                                     "interleaved_ours_s": float(np.median([a for a, _ in rounds])),
                                     "interleaved_s": float(np.median([b for _, b in rounds])),
                                     "interleaved_ratio": float(np.median([b / a for a, b in rounds]))}
        out["rtb_ikine_LM"] = {"s": ik, "ratio_to_ours": ik / ours}
    except Exception as exc:  # an optional peer: absent, or failing on this URDF
        out["rtb_ik_LM"] = _skipped("roboticstoolbox-python", exc)
    try:
        import ikpy.chain

        chain = ikpy.chain.Chain.from_urdf_file(str(urdf_path()), base_elements=["base"],
                                                last_link_vector=tool.offset)
        t = _per_call(lambda: chain.inverse_kinematics_frame(T[next(i) % 64]), 5, 3)
        out["ikpy"] = {"s": t, "ratio_to_ours": t / ours}
    except Exception as exc:
        out["ikpy"] = _skipped("ikpy", exc)
    return out


def _numba_kernel():
    """The working branch of irb6_plan's closed-form inverse (kinematics/inverse.py) as one compiled
    loop (numba), written again here only to be measured against."""
    import math

    import numba

    from irb6_plan import params

    l1, l2, l3, lam5 = params.IRB6.l1, params.IRB6.l2, params.IRB6.l3, params.IRB6.lambda5

    @numba.njit(parallel=True, fastmath=False, cache=False)
    def kernel(T, l6, lam6, lower5, out):  # pragma: no cover - compiled
        k5 = lam5 + lam6
        for i in numba.prange(T.shape[0]):
            xx, xy, xz = T[i, 0, 0], T[i, 1, 0], T[i, 2, 0]
            ax, ay, az = T[i, 0, 2], T[i, 1, 2], T[i, 2, 2]
            wx = T[i, 0, 3] - k5 * ax - l6 * xx
            wy = T[i, 1, 3] - k5 * ay - l6 * xy
            wz = T[i, 2, 3] - k5 * az - l6 * xz
            rho = math.sqrt(wx * wx + wy * wy)
            c1, s1 = wx / rho, wy / rho
            h = l1 - wz
            d2 = rho * rho + h * h
            inv_d = 1.0 / math.sqrt(d2)
            ca = min(1.0, max(-1.0, (d2 + (l2 * l2 - l3 * l3)) * (inv_d * (0.5 / l2))))
            sa = math.sqrt(1.0 - ca * ca)
            cphi, sphi = rho * inv_d, h * inv_d
            c2, s2 = cphi * ca + sphi * sa, sphi * ca - cphi * sa
            u = c1 * ax + s1 * ay
            inv_n = 1.0 / math.sqrt(u * u + az * az)
            th5 = math.atan2(c1 * xy - s1 * xx, (az * (c1 * xx + s1 * xy) - u * xz) * inv_n)
            if th5 < lower5:
                th5 += 2 * math.pi
            out[i, 0] = math.atan2(s1, c1)
            out[i, 1] = math.atan2(s2, c2)
            out[i, 2] = math.atan2(h - l2 * s2, rho - l2 * c2)
            out[i, 3] = math.atan2(-az, u)
            out[i, 4] = th5

    return kernel, numba


def batch_ik_numba(n: int, repeat: int) -> dict:
    """inverse_kinematics_batch against the same branch compiled with numba (optional peer),
    measured in this run; the first call's compile time is reported apart."""
    from irb6_plan.kinematics import inverse_kinematics_batch
    from irb6_plan.params import IRB6

    theta, T, tool = _poses(n)
    try:
        kernel, numba = _numba_kernel()
    except Exception as exc:
        return _skipped("numba", exc)
    out = np.empty((n, 5))
    t0 = time.perf_counter()
    kernel(T[:8], tool.l6, tool.lambda6, IRB6.limits.lower[4], out[:8])
    compile_s = time.perf_counter() - t0
    ours = n / _median(lambda: inverse_kinematics_batch(T, tool), repeat)
    par = n / _median(lambda: kernel(T, tool.l6, tool.lambda6, IRB6.limits.lower[4], out), repeat)
    q, _ = inverse_kinematics_batch(T, tool)
    return {"numba": numba.__version__, "compile_s": compile_s, "numba_poses_per_s": par,
            "ours_poses_per_s": ours, "ratio": par / ours,
            "max_difference_rad": float(np.abs(out - q).max())}


def _clik(model, data, fid, oMdes, q0, it_max=1000, eps=POSE_TOL_M, damp=1e-12):
    """Pinocchio's damped least-squares (CLIK) as in its documentation's example."""
    import pinocchio as pin  # pinocchio: slow to import, only this peer needs it here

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


def clik_peer(m: int, n: int, repeat: int) -> dict:
    """Pinocchio's CLIK on m poses to 1e-9, from the home pose (how many fail, how many converge
    outside the joint limits), against the closed form: batched on n poses, and one
    ``inverse_kinematics_batch`` call of one pose."""
    import pinocchio as pin  # pinocchio: slow to import, only this peer needs it here

    from irb6_plan.kinematics import inverse_kinematics_batch
    from irb6_plan.params import IRB6
    from irb6_plan.pinocchio_model import IRb6Pinocchio
    from irb6_plan.urdf import link_to_urdf, urdf_to_link

    _, T, tool = _poses(m, seed=11)
    model = IRb6Pinocchio(tool)
    q0 = link_to_urdf(np.deg2rad(IRB6.home_deg))
    failures, outside, iters = 0, 0, []
    t0 = time.perf_counter()
    for k in range(m):
        q, ok, it = _clik(model.model, model.data, model.tool_frame, pin.SE3(T[k]), q0)
        iters.append(it)
        failures += not ok
        outside += ok and not IRB6.limits.contains(urdf_to_link(q))
    per_pose = (time.perf_counter() - t0) / m
    _, Tn, _ = _poses(n)
    batch = _median(lambda: inverse_kinematics_batch(Tn, tool), repeat) / n
    single = _per_call(lambda: inverse_kinematics_batch(T[0], tool), 2000)
    return {"poses": m, "clik_s_per_pose": per_pose, "clik_failures": failures,
            "clik_converged_outside_limits": int(outside), "clik_median_iterations": float(np.median(iters)),
            "closed_form_batch_s_per_pose": batch, "speedup_batch_vs_clik": per_pose / batch,
            "speedup_single_vs_clik": per_pose / single}


def run(quick: bool) -> dict:
    n = 20_000 if quick else 1_000_000
    return {"single_pose": single_pose_peers(200 if quick else 5000),
            "batch_ik_numba": batch_ik_numba(n, 2 if quick else 3),
            "clik": clik_peer(5 if quick else 200, n, 2 if quick else 3)}


def _verdict(met: bool) -> str:
    return "met" if met else "missed"


def format_rows(res: dict) -> list[str]:
    sp, nb, c = res["single_pose"], res["batch_ik_numba"], res["clik"]
    ours = sp["ours_s"]
    rows = ["| measure | ours | peer | ratio | target |", "| --- | --- | --- | --- | --- |"]
    for name, label, target in (("rtb_ik_LM", "Robotics Toolbox ik_LM", f">= x{TARGET_RTB_RATIO:g}"),
                                ("rtb_ikine_LM", "Robotics Toolbox ikine_LM", ""),
                                ("ikpy", "ikpy inverse_kinematics_frame", "")):
        peer = sp.get(name)
        if peer is None:
            continue
        if "skipped" in peer:
            rows.append(f"| single pose vs {label} | {ours * 1e6:.1f} us | skipped: {peer['skipped'].split(';')[0]} "
                        f"| | {target} |")
            continue
        verdict = f": {_verdict(peer['s'] / ours >= TARGET_RTB_RATIO)}" if target else ""
        rows.append(f"| single pose vs {label} | {ours * 1e6:.1f} us | {peer['s'] * 1e6:.0f} us | "
                    f"x{peer['s'] / ours:.1f} | {target}{verdict} |")
        if "interleaved_ratio" in peer:
            verdict = f": {_verdict(peer['interleaved_ratio'] >= TARGET_RTB_RATIO)}" if target else ""
            rows.append(f"| the same, interleaved rounds (medians) | {peer['interleaved_ours_s'] * 1e6:.1f} us | "
                        f"{peer['interleaved_s'] * 1e6:.0f} us | x{peer['interleaved_ratio']:.1f} | "
                        f"{target}{verdict} |")
    within = f"within x{TARGET_NUMBA_RATIO:g}"
    if "skipped" in nb:
        rows.append(f"| batched IK vs a compiled (numba) kernel | | skipped: {nb['skipped'].split(';')[0]} | | "
                    f"{within} |")
    else:
        rows.append(f"| batched IK vs a compiled (numba {nb['numba']}, parallel) kernel | {nb['ours_poses_per_s']:.3g} "
                    f"poses/s | {nb['numba_poses_per_s']:.3g} poses/s (compile {nb['compile_s']:.1f} s) | "
                    f"numba/ours x{nb['ratio']:.2f} | {within}: {_verdict(nb['ratio'] <= TARGET_NUMBA_RATIO)} |")
    rows += [f"| batched IK vs Pinocchio's CLIK, {c['poses']} poses | {c['closed_form_batch_s_per_pose'] * 1e6:.2f} "
             f"us/pose | {c['clik_s_per_pose'] * 1e3:.2f} ms/pose, {c['clik_median_iterations']:.0f} iterations "
             f"(median) | x{c['speedup_batch_vs_clik']:.3g} | >= x{TARGET_CLIK_SPEEDUP:g}: "
             f"{_verdict(c['speedup_batch_vs_clik'] >= TARGET_CLIK_SPEEDUP)} |",
             f"| one closed-form call (inverse_kinematics_batch) vs CLIK | | | x{c['speedup_single_vs_clik']:.3g} | |",
             f"| CLIK failures / converged outside the limits | 0 / 0 | {c['clik_failures']} / "
             f"{c['clik_converged_outside_limits']} | | |"]
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes")
    ap.add_argument("--json", default=None, help="write the results as JSON to this file")
    args = ap.parse_args(argv)
    res = run(args.quick)
    print("\n".join(format_rows(res)))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
