"""Link natural coordinates Θ'1..Θ'5 <-> actuator natural coordinates Θa1..Θa5 (docs/model.md).

Θa are degrees of motor shaft, zero at the home pose; the API takes and returns radians of
motor shaft [rad] like every other angle here (the CLI and files print degrees). Every
function takes the variant as ``robot=`` (default :data:`irb6_plan.IRB6`): its k1, k4, k5 and
screws (the IRp-6 counts the screws from MRROC++'s rounded home lengths, which leaves its
motors 2 and 3 at +4.598e-7 and +5.574e-5 rad at home). :func:`motor_positions` gives the
controller's count, from the encoder index (synchro position + Θa); :func:`controller_joints`
the IRp-6 controller's relative joints. :func:`link_derivatives` and
:func:`actuator_derivatives` map the rates (speeds and accelerations, or path derivatives)
between the two, exactly (the screw drives' chain rule).

    Θa1 = k1·Θ'1                               (harmonic drive, k1 = −158)
    Θa2 = (2π / lead)·(L2(Θ'2) − L2(−90°))     (ball screw, lead 5 mm)
    Θa3 = (2π / lead)·(L3(Θ'3) − L3(0))
    Θa4 = k4·Θ'4                               (k4 = −128)
    Θa5 = k4·(k5·Θ'5 + Θ'4)                    (k5 = 19/32: the roll drive passes the tilt gear)
"""

from __future__ import annotations

import math

import numpy as np

from . import params
from .kinematics.arrays import as_array

__all__ = ["actuator_derivatives", "controller_arrays", "controller_joints", "from_actuators", "limit_violations",
           "link_derivatives", "motor_limit_check", "motor_positions", "motors_from_actuators", "to_actuators"]


def _check(x, name: str) -> np.ndarray:
    return as_array(x, (5,), name)


def to_actuators(theta, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Actuator coordinates Θa (..., 5) [rad of motor, from home] from link coordinates Θ' (..., 5) [rad]."""
    t = _check(theta, "theta")
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    out = np.empty_like(t)
    out[..., 0] = k1 * t[..., 0]
    for i, drive in ((2, robot.screw2), (3, robot.screw3)):
        travel_mm = drive.length_mm(t[..., i - 1]) - drive.home_length_mm
        out[..., i - 1] = np.deg2rad(drive.deg_per_mm * travel_mm)
    out[..., 3] = k4 * t[..., 3]
    out[..., 4] = k4 * (k5 * t[..., 4] + t[..., 3])
    return out


def from_actuators(theta_a, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Link coordinates Θ' (..., 5) [rad] from actuator coordinates Θa (..., 5) [rad of motor, from home].

    The inverse of :func:`to_actuators` on the working space (the screw drives are monotonic
    there; outside it the screw formula picks the branch that contains the working space).
    """
    ta = _check(theta_a, "theta_a")
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    out = np.empty_like(ta)
    out[..., 0] = ta[..., 0] / k1
    out[..., 1] = robot.screw2.link_rad(ta[..., 1])
    out[..., 2] = robot.screw3.link_rad(ta[..., 2])
    out[..., 3] = ta[..., 3] / k4
    out[..., 4] = (ta[..., 4] / k4 - out[..., 3]) / k5
    return out


# --------------------------------------------------------------------------- rates


def _screw_derivatives(drive: params.ScrewDrive, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dΘ/dΘa [rad/rad] and d²Θ/dΘa² [1/rad] of a ball-screw link at link angle θ [rad]."""
    c = np.deg2rad(drive.deg_per_mm)  # rad of motor per mm
    cos, sin = np.cos(theta), np.sin(theta)  # once: the trigonometry is most of the cost
    g = drive.b_mm2 * cos + drive.c_mm2 * sin
    f = drive.a_mm2 + g  # L² [mm²], then its derivatives in θ: f1, and f2 = −g
    f1 = drive.c_mm2 * cos - drive.b_mm2 * sin
    half = 0.5 / np.sqrt(f)  # 1 / 2L
    l1 = f1 * half
    l2 = (-g - 2 * l1 * l1) * half
    inv = 1.0 / (c * l1)  # dΘ/dΘa = 1 / (dΘa/dθ)
    return inv, -(c * l2) * (inv * inv * inv)


def actuator_derivatives(theta, velocity, acceleration, *, robot: params.Robot = params.IRB6):
    """Actuator coordinates Θa (..., 5) [rad] and their first and second derivatives from the
    link coordinates Θ' (..., 5) [rad] and theirs (time [s] or the path parameter): the inverse
    direction of :func:`link_derivatives`; Θ̈a = h''(Θ')·Θ̇'² + h'(Θ')·Θ̈' on the screw axes.
    ``robot``: the variant's transmissions (default the IRb-6)."""
    th = np.asarray(theta, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    q = to_actuators(th, robot=robot)
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    qv = np.empty_like(v)
    qa = np.empty_like(a)
    qv[..., 0], qa[..., 0] = k1 * v[..., 0], k1 * a[..., 0]
    for i in (2, 3):
        g1, g2 = _screw_derivatives(robot.screws[i], th[..., i - 1])
        h1, h2 = 1.0 / g1, -g2 / g1**3  # dΘa/dθ, d²Θa/dθ²
        qv[..., i - 1] = h1 * v[..., i - 1]
        qa[..., i - 1] = h2 * v[..., i - 1] ** 2 + h1 * a[..., i - 1]
    qv[..., 3], qa[..., 3] = k4 * v[..., 3], k4 * a[..., 3]
    qv[..., 4] = k4 * (k5 * v[..., 4] + v[..., 3])
    qa[..., 4] = k4 * (k5 * a[..., 4] + a[..., 3])
    return q, qv, qa


def link_derivatives(theta_a, velocity, acceleration, *, robot: params.Robot = params.IRB6):
    """Link coordinates Θ' (..., 5) [rad] and their first and second derivatives from the
    actuator coordinates Θa (..., 5) [rad] and their derivatives (any parameter: time [s] or the
    path parameter). The screw axes 2 and 3 map non-linearly: Θ̈' = g''(Θa)·Θ̇a² + g'(Θa)·Θ̈a."""
    qa = np.asarray(theta_a, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    th = from_actuators(qa, robot=robot)
    k1, k4, k5 = robot.k1, robot.k4, robot.k5
    lv = np.empty_like(v)
    la = np.empty_like(a)
    lv[..., 0], la[..., 0] = v[..., 0] / k1, a[..., 0] / k1
    for i in (2, 3):
        g1, g2 = _screw_derivatives(robot.screws[i], th[..., i - 1])
        lv[..., i - 1] = g1 * v[..., i - 1]
        la[..., i - 1] = g2 * v[..., i - 1] ** 2 + g1 * a[..., i - 1]
    lv[..., 3], la[..., 3] = v[..., 3] / k4, a[..., 3] / k4
    lv[..., 4] = (v[..., 4] / k4 - lv[..., 3]) / k5
    la[..., 4] = (a[..., 4] / k4 - la[..., 3]) / k5
    return th, lv, la


def _synchro(robot: params.Robot) -> np.ndarray:
    if robot.synchro_rad is None:
        raise ValueError(f"robot {robot.name!r} has no synchro (encoder) positions: its motors are counted from home "
                         "only (to_actuators)")
    return np.array(robot.synchro_rad)


def motor_positions(theta, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Motor positions (..., 5) [rad of motor shaft from the encoder index], as the robot's
    controller counts them: its synchro positions plus :func:`to_actuators`. No wraps (MRROC++
    turns motor 5 by 2π into its range, and Θ'4 by 180° below −90°; a pose that needs them is
    outside the working space here). ValueError, naming what is missing, for a robot without
    synchro positions (the default IRb-6 has none: give ``robot=IRP6P``)."""
    return motors_from_actuators(to_actuators(theta, robot=robot), robot=robot)


def motors_from_actuators(theta_a, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """Motor positions (..., 5) [rad of motor shaft from the encoder index] from actuator
    coordinates Θa (..., 5) [rad of motor, counted from home]: the robot's synchro positions
    plus Θa (what :func:`motor_positions` does after :func:`to_actuators`; the servo stage's
    spline is in Θa already). ValueError for a robot without synchro positions."""
    return _synchro(robot) + _check(theta_a, "theta_a")


def controller_joints(theta, *, robot: params.Robot = params.IRB6) -> np.ndarray:
    """The robot's controller's relative joints q (..., 5) [rad] from Θ' (..., 5) [rad]: for the
    IRp-6 (``robot=IRP6P``, MRROC++) q = (Θ'1, Θ'2, Θ'3 − Θ'2 − 90°, Θ'4 − Θ'3, Θ'5).
    ValueError, naming what is missing, for a robot without a controller model (synchro
    positions), as :func:`motor_positions` (the default IRb-6 has none: give ``robot=IRP6P``)."""
    t = _check(theta, "theta")
    if robot.synchro_rad is None:
        raise ValueError(f"robot {robot.name!r} has no controller model (no synchro positions): its joints are "
                         "the link coordinates Θ' themselves; controller_joints is the IRp-6's (robot=IRP6P)")
    q = t.copy()
    q[..., 2] = t[..., 2] - t[..., 1] - 0.5 * math.pi
    q[..., 3] = t[..., 3] - t[..., 2]
    return q


def controller_arrays(robot: params.Robot, link_rad, actuator_rad=None) -> dict[str, np.ndarray]:
    """A record's controller fields for ``robot``: ``{"motor_rad": motor positions (n, 5) [rad
    from the encoder index], "controller_joint_rad": relative joints q (n, 5) [rad]}`` from the
    link coordinates ``link_rad`` [rad] (the motors from ``actuator_rad`` [rad of motor] where
    given: a stream made in Θa), or ``{}`` for a robot without a controller model (the IRb-6),
    so that ``Trajectory(..., **controller_arrays(robot, link_rad))`` builds the record whole."""
    if robot.synchro_rad is None:
        return {}
    motors = (motor_positions(link_rad, robot=robot) if actuator_rad is None
              else motors_from_actuators(actuator_rad, robot=robot))
    return {"motor_rad": motors, "controller_joint_rad": controller_joints(link_rad, robot=robot)}


def motor_limit_check(theta, *, robot: params.Robot = params.IRB6, tol: float = 1e-9) -> np.ndarray:
    """Mask (...) of link coordinates Θ' (..., 5) [rad] whose motor positions lie inside the
    robot's motor position limits (± ``tol`` [rad of motor]). ValueError, naming what is
    missing, for a robot without motor position limits (the default IRb-6 has none: give
    ``robot=IRP6P``; its working space ``robot.limits`` is then the whole check)."""
    t = _check(theta, "theta")
    if robot.motor_limits is None:
        raise ValueError(f"robot {robot.name!r} has no motor position limits (Robot.motor_limits is None): "
                         "only its joint limits bound it (robot.limits.contains)")
    return robot.motor_limits.contains(motor_positions(t, robot=robot), tol=tol)


def limit_violations(theta, *, robot: params.Robot = params.IRB6, tol_rad: float = 1e-9) -> list[str]:
    """What keeps link coordinates Θ' (5,) [rad] out of the robot's working space, one phrase a
    limit: ``"Θ'4 = -91.000° < -90° (lower joint limit)"`` for a joint limit
    (``robot.joint_limits``, beyond ``tol_rad``; Θ'5's interval at this Θ'4 where it is coupled),
    ``"motor 2 = 101.950 rad > 100 rad (upper motor position limit)"`` for a motor position limit
    [rad from the encoder index], or a motor within :data:`~irb6_plan.params.MOTOR_LIMIT_MARGIN_RAD`
    of its limit (the working space's margin). Empty inside the working space."""
    t = _check(theta, "theta").reshape(5)
    out: list[str] = []
    joint = robot.joint_limits
    lo, hi = list(joint.lower), list(joint.upper)
    lo[4], hi[4] = (float(v) for v in joint.theta5_bounds(float(t[3])))
    for j in range(5):
        deg, lo_d, hi_d = math.degrees(t[j]), math.degrees(lo[j]), math.degrees(hi[j])
        if t[j] < lo[j] - tol_rad:
            out.append(f"Θ'{j + 1} = {deg:.3f}° < {lo_d:.6g}° (lower joint limit)")
        elif t[j] > hi[j] + tol_rad:
            out.append(f"Θ'{j + 1} = {deg:.3f}° > {hi_d:.6g}° (upper joint limit)")
    if robot.motor_limits is None:
        return out
    m = motor_positions(t, robot=robot)
    margin = params.MOTOR_LIMIT_MARGIN_RAD
    for i, (v, a, b) in enumerate(zip(m, robot.motor_limits.lower, robot.motor_limits.upper, strict=True)):
        if v < a:
            out.append(f"motor {i + 1} = {v:.3f} rad < {a:g} rad (lower motor position limit)")
        elif v > b:
            out.append(f"motor {i + 1} = {v:.3f} rad > {b:g} rad (upper motor position limit)")
        elif v < a + margin or v > b - margin:
            out.append(f"motor {i + 1} = {v:.9f} rad, within the working space's {margin:g} rad margin of its "
                       f"limit {a if v < a + margin else b:g} rad")
    return out
