"""The IRb-6 as a URDF: its generator, the packaged file and the joint-angle mapping.

A URDF joint chain is relative, the IRb-6's link natural coordinates are absolute (the upper
arm and wrist are driven through parallelograms). The mapping, written here once::

    q1 = Θ'1,  q2 = Θ'2,  q3 = Θ'3 − Θ'2,  q4 = Θ'4 − Θ'3,  q5 = Θ'5

Joint 1 turns about z0 at the column foot; joints 2–4 turn about their link's y axis (a
positive angle lowers the link, like Θ'); each link points along its x axis; joint 5 rolls
about x; the fixed joint to ``flange`` turns by Ry(90°) so that the flange's z axis is the
roll axis, as R5 = Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5) of docs/model.md requires.

URDF limits can only bound each relative angle; they are the bounding box of the model's
absolute limits under the mapping (the model's limits stay the reference: see params.Robot.limits).

The numbers are written so that the generated text is the same on every machine:

- the kinematic chain (joint origins, axes, the flange's rpy) exactly, as Python's shortest
  round-trip repr: its numbers are the model's literals and π/2 combined by +, −, ×, ÷ only,
  which IEEE 754 rounds the same way on every CPU, so Pinocchio on the URDF agrees with the
  analytic model to the last bits;
- the ``<limit>`` attributes through :func:`urdf_limit_number`, at :data:`URDF_LIMIT_DIGITS`
  (12) significant digits. The IRp-6's limits come from the motor limits through arctan and
  square roots, whose last bit numpy and libm do not promise across CPUs (seen: 1 ulp between
  an AVX-512 and an AVX2 machine). Twelve digits round by at most 5e-13 relative (1.4e-12 rad
  on ±2.9 rad), far above that bit and far below anything a limit means.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from . import params

__all__ = [
    "JOINT_NAMES",
    "build_urdf",
    "link_velocity_limits_rad_s",
    "link_to_urdf",
    "urdf_limit_number",
    "urdf_limits",
    "urdf_path",
    "urdf_to_link",
]

JOINT_NAMES = ("joint1", "joint2", "joint3", "joint4", "joint5")
URDF_LIMIT_DIGITS = 12
BASE_LINK = "base"
FLANGE_FRAME = "flange"


def link_to_urdf(theta) -> np.ndarray:
    """URDF joint angles q (..., 5) [rad] from link natural coordinates Θ' (..., 5) [rad]."""
    t = np.asarray(theta, dtype=float)
    q = t.copy()
    q[..., 2] = t[..., 2] - t[..., 1]
    q[..., 3] = t[..., 3] - t[..., 2]
    return q


def urdf_to_link(q) -> np.ndarray:
    """Link natural coordinates Θ' (..., 5) [rad] from URDF joint angles q (..., 5) [rad]."""
    qq = np.asarray(q, dtype=float)
    t = qq.copy()
    t[..., 2] = qq[..., 1] + qq[..., 2]
    t[..., 3] = qq[..., 1] + qq[..., 2] + qq[..., 3]
    return t


def urdf_limits(limits: params.JointLimits | None = None, *, robot: params.Robot = params.IRB6
                ) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper URDF joint limits (5,) [rad]: the box of the model's limits under q(Θ')
    (``limits`` default to ``robot.limits``; a coupled Θ'5: its widest interval over Θ'4)."""
    lo, hi = (robot.limits if limits is None else limits).box()
    qlo = lo.copy()
    qhi = hi.copy()
    qlo[2], qhi[2] = lo[2] - hi[1], hi[2] - lo[1]
    qlo[3], qhi[3] = lo[3] - hi[2], hi[3] - lo[2]
    return qlo, qhi


def urdf_limit_number(x: float) -> str:
    """A ``<limit>`` attribute's text [rad or rad/s]: :data:`URDF_LIMIT_DIGITS` significant
    digits in the shortest form (``1.5``, ``3``, ``2.82646567469``)."""
    return f"{float(x):.{URDF_LIMIT_DIGITS}g}"


_COLOURS = {"1.0 0.55 0.1 1": "orange", "0.35 0.35 0.38 1": "grey", "0.15 0.15 0.15 1": "dark"}  # rgba: name


def _visual(geometry: str, xyz, rpy, rgba: str) -> str:
    origin = (f'      <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" '
              f'rpy="{rpy[0]:.9g} {rpy[1]:.9g} {rpy[2]:.9g}"/>\n')
    return (
        "    <visual>\n" + origin
        + f"      <geometry>{geometry}</geometry>\n"
        f'      <material name="{_COLOURS[rgba]}"><color rgba="{rgba}"/></material>\n'
        "    </visual>\n"
        # The collision primitive is the visual's own shape, origin and size (docs/workcell.md).
        "    <collision>\n" + origin
        + f"      <geometry>{geometry}</geometry>\n"
        "    </collision>\n"
    )


def link_velocity_limits_rad_s(limits: params.MotionLimits | None = None, *,
                               robot: params.Robot = params.IRB6) -> np.ndarray:
    """URDF joint speed limits (5,) [rad/s] implied by the link speed limits of Θ'1..Θ'5.

    q1, q2 and q5 are Θ'1, Θ'2 and Θ'5: their own limits. q3 = Θ'3 − Θ'2 and q4 = Θ'4 − Θ'3
    can reach the sum of the two absolute limits (the two links turning opposite ways); the
    true bound is coupled (|q̇2 + q̇3| ≤ v3, |q̇2 + q̇3 + q̇4| ≤ v4), which a URDF cannot say.
    """
    limits = robot.motion if limits is None else limits
    v = np.asarray(limits.link_velocity_rad_s, dtype=float)
    return np.array([v[0], v[1], v[1] + v[2], v[2] + v[3], v[4]])


def _coupled_limits_comment(robot: params.Robot) -> str:
    """The XML comment with the limits a URDF joint cannot express (docs/model.md)."""
    lim = robot.limits
    lo, hi = np.rad2deg(lim.lower_array), np.rad2deg(lim.upper_array)
    v = robot.motion.link_velocity_rad_s
    arm = "IRb-6's" if robot.name == params.IRB6.name else robot.title.split(" (")[0].split(",")[0] + "'s"
    roll = ""
    if lim.roll_coupling:
        roll = (f"     and the roll interval moves with the tilt (the roll motor's limits; Θ'5 = q5):\n"
                f"       {lo[4]:.6g} deg <= q5 + {lim.roll_coupling:.6g}*(q2 + q3 + q4) <= {hi[4]:.6g} deg\n"
                "     The working space of this variant is the joint limits narrowed by its motor limits\n"
                "     (docs/model.md, \"IRp-6 variant\"); joint5's lower/upper below are its widest interval.\n")
    return (
        "<!-- Coupled limits that a URDF cannot express (docs/model.md, \"The URDF\").\n"
        "     The model's joint limits bound the absolute link angles Θ'; with\n"
        "     Θ'2 = q2, Θ'3 = q2 + q3, Θ'4 = q2 + q3 + q4 they are:\n"
        f"       {lo[1]:g} deg <= q2           <= {hi[1]:g} deg\n"
        f"       {lo[2]:g} deg <= q2 + q3      <= {hi[2]:g} deg\n"
        f"       {lo[3]:g} deg <= q2 + q3 + q4 <= {hi[3]:g} deg\n"
        + roll +
        "     The <limit> lower/upper of joint3 and joint4 below are only the bounding box of these.\n"
        f"     Link speeds: |q2'| <= {v[1]:g}, |q2' + q3'| <= {v[2]:g}, |q2' + q3' + q4'| <= {v[3]:g} rad/s;\n"
        "     velocity below: MRROC++'s joint_max_velocity = 1.5 rad/s (github.com/ptroja/mrrocpp, commit\n"
        "     88872f46, src/generator/ecp/ecp_g_newsmooth.cc:305-311) per absolute link angle, so q3 and q4\n"
        "     get the sum of two such limits. Motor speed and acceleration limits (200 rad/s, 150 rad/s^2\n"
        "     of motor shaft) act through the transmissions of docs/model.md and are not joint limits.\n"
        f"     effort: no public source gives the {arm} joint torques; urdfdom requires the attribute,\n"
        "     so it is 0, meaning \"not given\"; nothing in irb6_plan reads it. -->\n"
    )


def _exact(v) -> str:
    """Numbers of the kinematic chain, space-separated: Python's shortest round-trip repr (an
    integer-valued one without its ".0"), the same text on every machine for the same double."""
    return " ".join(repr(float(x)).removesuffix(".0") if float(x) != 0 else "0" for x in v)


_ORANGE, _GREY, _DARK = "1.0 0.55 0.1 1", "0.35 0.35 0.38 1", "0.15 0.15 0.15 1"
_INERTIAL = ("    <inertial><mass value=\"1.0\"/><origin xyz=\"0 0 0\"/>"
             "<inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>\n")


def _links(robot: params.Robot) -> dict[str, str]:
    """Each link's visual and collision shape (only drawn and used for distances, never for the
    kinematics)."""
    l1, l2, l3, l5 = robot.l1, robot.l2, robot.l3, robot.lambda5
    half = math.pi / 2
    return {
        "base": _visual('<cylinder radius="0.18" length="0.10"/>', (0, 0, 0.05), (0, 0, 0), _GREY),
        "link1": _visual(f'<cylinder radius="0.11" length="{l1 - 0.10:.6g}"/>', (0, 0, (l1 - 0.10) / 2 + 0.10),
                         (0, 0, 0), _ORANGE),
        "link2": _visual(f'<box size="{l2:.6g} 0.09 0.09"/>', (l2 / 2, 0, 0), (0, 0, 0), _ORANGE),
        "link3": _visual(f'<box size="{l3:.6g} 0.07 0.07"/>', (l3 / 2, 0, 0), (0, 0, 0), _ORANGE),
        "link4": _visual('<cylinder radius="0.045" length="0.10"/>', (0, 0, 0), (half, 0, 0), _GREY),
        "link5": _visual(f'<cylinder radius="0.035" length="{l5:.6g}"/>', (l5 / 2, 0, 0), (0, half, 0), _DARK),
        "flange": _visual('<cylinder radius="0.04" length="0.01"/>', (0, 0, -0.005), (0, 0, 0), _DARK),
    }


def _joints(robot: params.Robot) -> list[str]:
    """The five revolute joints and the fixed flange joint, as URDF text."""
    l1, l2, l3 = robot.l1, robot.l2, robot.l3
    qlo, qhi = urdf_limits(robot=robot)
    vel = link_velocity_limits_rad_s(robot=robot)
    # (name, parent, child, xyz of the joint in the parent frame, axis)
    joints = [
        ("joint1", "base", "link1", (0, 0, 0), (0, 0, 1)),
        ("joint2", "link1", "link2", (0, 0, l1), (0, 1, 0)),
        ("joint3", "link2", "link3", (l2, 0, 0), (0, 1, 0)),
        ("joint4", "link3", "link4", (l3, 0, 0), (0, 1, 0)),
        ("joint5", "link4", "link5", (0, 0, 0), (1, 0, 0)),
    ]
    out = [f'  <joint name="{name}" type="revolute">\n'
           f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
           f'    <origin xyz="{_exact(xyz)}" rpy="0 0 0"/>\n'
           f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
           f'    <limit lower="{urdf_limit_number(qlo[i])}" upper="{urdf_limit_number(qhi[i])}" effort="0" '
           f'velocity="{urdf_limit_number(vel[i])}"/>\n'
           "  </joint>\n" for i, (name, parent, child, xyz, axis) in enumerate(joints)]
    out.append('  <joint name="flange_fixed" type="fixed">\n'
               '    <parent link="link5"/>\n    <child link="flange"/>\n'
               f'    <origin xyz="{_exact((robot.lambda5, 0, 0))}" rpy="{_exact((0, math.pi / 2, 0))}"/>\n'
               "  </joint>\n")
    return out


def build_urdf(robot: params.Robot = params.IRB6) -> str:
    """The URDF text of a variant (default the IRb-6), generated from :mod:`irb6_plan.params`;
    the robot element is named after it (``irb6``, ``irp6p``)."""
    out = ['<?xml version="1.0"?>\n', "<!-- Generated by irb6_plan.urdf.build_urdf() from "
           "irb6_plan/params.py; do not edit by hand. -->\n", _coupled_limits_comment(robot),
           f'<robot name="{robot.name}">\n']
    out += [f'  <link name="{name}">\n{vis}{_INERTIAL}  </link>\n' for name, vis in _links(robot).items()]
    out += _joints(robot)
    out.append("</robot>\n")
    return "".join(out)


def urdf_path(robot: params.Robot = params.IRB6) -> Path:
    """Path of the packaged ``<name>.urdf`` of a variant (``irb6.urdf``, ``irp6p.urdf``; works
    from a checkout and an installed wheel)."""
    return Path(str(resources.files("irb6_plan") / "data" / "robots" / f"{robot.name}.urdf"))
