"""``irb6-plan ik X Y Z PHI THETA PSI``: every closed-form branch of a tool pose (m, deg; Φ may
be ``auto``), its link, actuator (and, on the IRp-6, motor) coordinates, which branches are
valid and why the others are not; ``--json`` for scripts. The words of both ``ik`` and ``fk``
(numbers, the JSON) are here; ``--tool`` is every command's, in :mod:`.common`."""

from __future__ import annotations

import json
import math

import numpy as np

from ..actuators import motor_positions, to_actuators
from ..errors import PlanError, escape
from ..kinematics import Tool, inverse_kinematics
from ..kinematics.constraint import solve_phi_for_constraint
from ..plan2.mfp import pose_matrix
from ..task import LENGTH_LIMIT_M
from . import TOOL_FORM
from .common import ANGLE_LIMIT_DEG, number, robot_option, tool_option

IK_TOL_M = 1e-6
"""The constraint residual [m] ``ik`` accepts by default (``--tol``): a pose typed as ``fk``
prints it (9 decimals in m, 6 in deg) is within 2e-8 m of the constraint."""
BRANCHES = tuple((az, elbow, five) for az in ("azimuth", "azimuth + 180°") for elbow in ("working", "other")
                 for five in ("lower", "upper"))
"""The eight closed-form branches in :attr:`~irb6_plan.kinematics.IKResult.solutions`' order:
Θ'1's branch, the elbow, and which of Θ'5 and its twin 360° away."""


def listed(a) -> list | None:
    """An array as a JSON list, NaN as null (strict JSON)."""
    if a is None:
        return None
    return [None if not math.isfinite(v) else float(v) for v in np.asarray(a, dtype=float).ravel()]


def header(robot, tool: Tool) -> list[str]:
    """The arm and the tool, never silent: a pose means nothing without them."""
    flange = f" (the flange; --tool {TOOL_FORM} for a tool)" if tool == Tool(0.0, 0.0) else ""
    return [f"robot: {robot.name} ({robot.title})", f"tool: l6 = {tool.l6:g} m, lambda6 = {tool.lambda6:g} m{flange}"]


def coordinates(theta: np.ndarray, robot, indent: str = "  ") -> list[str]:
    """Link, actuator (and motor, for an arm with motors) coordinates of Θ' (5,) [rad]."""
    lines = [f"{indent}link coordinates Θ' [deg]:     " + _row(np.rad2deg(theta)),
             f"{indent}actuator coordinates Θa [deg]: " + _row(np.rad2deg(to_actuators(theta, robot=robot)))]
    if robot.synchro_rad is not None:
        lines.append(f"{indent}motor positions [rad from the encoder index]: "
                     + _row(motor_positions(theta, robot=robot)))
    return lines


def _row(v) -> str:
    return " ".join(f"{round(x, 6) + 0.0:.6f}" for x in v)  # + 0.0: no "-0.000000"


def _branch(k: int, sol: np.ndarray, why: str, robot) -> dict:
    """Branch ``k``'s entry: its solution ``sol`` [rad] and ``why`` it is not valid (the
    library's words, :attr:`~irb6_plan.kinematics.IKResult.reasons`; "" where it is valid)."""
    az, elbow, five = BRANCHES[k]
    reasons = [w for w in why.split("; ") if w] if why else []
    real = not np.isnan(sol).any()
    return {"branch": k + 1, "azimuth": az, "elbow": elbow, "theta5": five, "valid": not reasons,
            "reasons": reasons, "link_deg": listed(np.rad2deg(sol)),
            "actuator_deg": listed(np.rad2deg(to_actuators(sol, robot=robot))) if real else None,
            "motor_rad": listed(motor_positions(sol, robot=robot)) if real and robot.synchro_rad is not None
            else None}


def solve(position, euler_deg, tool: Tool, robot, tol_m: float) -> dict:
    """Every branch of the pose at ``position`` [m] with ZYZ angles ``euler_deg`` [deg] (Φ may
    be None: the Φ that satisfies the constraint, nearest the position's azimuth), as a dict
    the text and the JSON print."""
    phi, theta, psi = euler_deg
    auto = phi is None
    if auto:
        hint = math.atan2(position[1], position[0])
        phi_rad, ok = solve_phi_for_constraint(np.array(position), math.radians(theta), math.radians(psi), tool,
                                               phi_hint=hint)
        if not ok:
            raise PlanError(f"PHI auto: no Φ satisfies the constraint equation at this position with "
                            f"l6 = {tool.l6:g} m and Ψ = {psi:g} deg")
        phi = math.degrees(float(phi_rad))
    res = inverse_kinematics(pose_matrix(position, np.deg2rad([phi, theta, psi])), tool, robot=robot,
                             constraint_tol=tol_m)
    residual = float(res.residual_m)
    branches = [_branch(k, res.solutions[k], res.reasons[k], robot) for k in range(8)]
    return {"robot": robot.name, "tool_m": {"l6": tool.l6, "lambda6": tool.lambda6},
            "position_m": list(map(float, position)), "euler_deg": [phi, theta, psi], "phi_auto": auto,
            "constraint_residual_m": residual, "constraint_tol_m": tol_m, "valid": bool(res.valid),
            "valid_branches": [b["branch"] for b in branches if b["valid"]], "branches": branches}


def format_ik(r: dict, robot, tool: Tool) -> str:
    """The text of :func:`solve`'s dict."""
    phi, theta, psi = r["euler_deg"]
    lines = [*header(robot, tool),
             "pose: x y z = " + " ".join(f"{v:.9g}" for v in r["position_m"]) + " m; Φ Θ Ψ = "
             f"{phi:.6f} {theta:.6f} {psi:.6f} deg" + (" (Φ auto: from the constraint equation)" if r["phi_auto"]
                                                       else ""),
             f"constraint residual: {r['constraint_residual_m']:.3e} m "
             f"(tolerance {r['constraint_tol_m']:.3e} m, --tol)"
             + ("" if abs(r["constraint_residual_m"]) <= r["constraint_tol_m"] else
                ": over it; give PHI as auto (the Φ that meets the constraint), or a larger --tol")]
    valid = r["valid_branches"]
    lines.append(f"valid branches: {', '.join(map(str, valid))} of 8 (branch {valid[0]} is the planner's)" if valid
                 else "valid branches: none of 8")
    for b in r["branches"]:
        verdict = "valid" if b["valid"] else "not valid: " + "; ".join(b["reasons"])
        lines.append(f"branch {b['branch']} ({b['azimuth']}, {b['elbow']} elbow, {b['theta5']} Θ'5): {verdict}")
        if b["actuator_deg"] is not None:
            lines += coordinates(np.deg2rad(b["link_deg"]), robot)
    return "\n".join(lines)


def _phi(word: str) -> float:
    """PHI [deg] as :func:`~irb6_plan.commands.common.number` reads it, its refusal saying that
    ``auto`` is the other word it takes."""
    try:
        return number(word, "PHI", "deg", ANGLE_LIMIT_DEG)
    except PlanError as exc:
        raise PlanError(f"{exc}; or give PHI as auto") from None


def run(args) -> int:
    _, robot = robot_option(args.robot)
    tool = tool_option(args.tool)
    pos = [number(w, n, "m", LENGTH_LIMIT_M) for w, n in zip((args.x, args.y, args.z), ("X", "Y", "Z"), strict=True)]
    phi = None if args.phi.lower() == "auto" else _phi(args.phi)
    euler = [phi, number(args.theta, "THETA", "deg", ANGLE_LIMIT_DEG), number(args.psi, "PSI", "deg", ANGLE_LIMIT_DEG)]
    tol = IK_TOL_M if args.tol is None else number(args.tol, "--tol", "m", LENGTH_LIMIT_M)
    if tol <= 0:
        raise PlanError(f"--tol {escape(args.tol, 80)!r}: must be > 0 [m]")
    r = solve(pos, euler, tool, robot, tol)
    print(json.dumps(r, indent=2, ensure_ascii=False) if args.json else format_ik(r, robot, tool))
    return 0
