"""``irb6-plan fk TH1 TH2 TH3 TH4 TH5``: the tool pose of link coordinates [deg] (x, y, z [m];
Φ, Θ, Ψ [deg], the ZYZ angles nearest (Θ'1, 90° + Θ'4, Θ'5), which they are for l6 = 0,
docs/model.md), its actuator (and, on the IRp-6, motor)
coordinates, and whether they are inside the working space; ``--json`` for scripts. The five
angles may also be one word, ``fk -10,-90,0,0,0`` (as ``view --pose`` takes them). ``ik``
of the printed pose gives these link coordinates back."""

from __future__ import annotations

import json

import numpy as np

from ..actuators import limit_violations
from ..kinematics import forward_kinematics
from ..rotations import matrix_to_euler_zyz
from .common import ANGLE_LIMIT_DEG, number, robot_option, tool_option
from .ik import coordinates, header, listed


def pose(link_deg, tool, robot) -> dict:
    """The pose and the working space's verdict of Θ' ``link_deg`` (5,) [deg], as a dict."""
    theta = np.deg2rad(link_deg)
    T = forward_kinematics(theta, tool, robot=robot)
    near = np.array([theta[0], np.pi / 2 + theta[3], theta[4]])  # the link angles' own representation
    why = limit_violations(theta, robot=robot)
    return {"robot": robot.name, "tool_m": {"l6": tool.l6, "lambda6": tool.lambda6}, "link_deg": listed(link_deg),
            "position_m": listed(T[:3, 3]), "euler_deg": listed(np.rad2deg(matrix_to_euler_zyz(T[:3, :3], near))),
            "inside_working_space": not why, "reasons": why}


def run(args) -> int:
    _, robot = robot_option(args.robot)
    tool = tool_option(args.tool)
    words = [getattr(args, f"th{k}") for k in range(1, 6)]
    link = [number(w, f"TH{k + 1}", "deg", ANGLE_LIMIT_DEG) for k, w in enumerate(words)]
    r = pose(link, tool, robot)
    if args.json:
        print(json.dumps(r, indent=2, ensure_ascii=False))
        return 0
    x, y, z = r["position_m"]
    phi, theta, psi = r["euler_deg"]
    lines = [*header(robot, tool), f"pose: x y z = {x:.9f} {y:.9f} {z:.9f} m; Φ Θ Ψ = {phi:.6f} {theta:.6f} "
             f"{psi:.6f} deg", *coordinates(np.deg2rad(link), robot, indent="")]
    inside = "yes" if r["inside_working_space"] else "no: " + "; ".join(r["reasons"])
    lines.append(f"inside the working space: {inside}")
    print("\n".join(lines))
    return 0
