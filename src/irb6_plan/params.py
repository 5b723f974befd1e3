"""The IRb-6 model's numbers, each with its source (docs/model.md).

This module is the only place where a length, a limit or a transmission ratio of the
manipulator is written down. Lengths are in metres [m], angles in radians [rad] unless a
name ends in ``_deg``. Everything else (the URDF, the kinematics, the actuator transforms,
formula (3) of the paper) reads from here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .errors import PlanError, escape
from .limit_quantities import AXES, JERK_QUANTITIES, JERK_RISE_S, LIMIT_QUANTITIES, LimitQuantity, period_problem

__all__ = [
    "IRB6",
    "IRP6P",
    "MOTOR_LIMIT_MARGIN_RAD",
    "MotorLimits",
    "ROBOTS",
    "Robot",
    "planned_robot",
    "robot_named",
    "JointLimits",
    "CONTROLLER_LIMITS",
    "MotionLimits",
    "ScrewDrive",
]

@dataclass(frozen=True)
class ScrewDrive:
    """A ball-screw drive of a link: L(θ) = sqrt(a + b cos θ + c sin θ) [mm].

    The motor turns ``360°/lead_mm`` per millimetre of screw length; Θa = that ratio times
    ``L(θ) − L(θ_home)``.
    """

    a_mm2: float
    b_mm2: float
    c_mm2: float
    lead_mm: float
    home_rad: float
    home_mm: float | None = None
    """The screw length counted as home [mm]; None: L(home_rad) exactly (a controller may
    round it, as MRROC++ does for the IRp-6)."""

    def length_mm(self, theta_rad: np.ndarray | float) -> np.ndarray:
        """Screw length L(θ) [mm] for the link angle θ [rad]."""
        t = np.asarray(theta_rad, dtype=float)
        return np.sqrt(self.a_mm2 + self.b_mm2 * np.cos(t) + self.c_mm2 * np.sin(t))

    @property
    def home_length_mm(self) -> float:
        """L at the home pose [mm] (``home_mm`` where given)."""
        if self.home_mm is not None:
            return float(self.home_mm)
        return float(self.length_mm(self.home_rad))

    def link_rad(self, motor_rad: np.ndarray | float) -> np.ndarray:
        """Link angle θ [rad] from the motor's travel from home [rad of motor shaft].

        L² = a + b cos θ + c sin θ = a + √(b² + c²)·cos(θ − γ), γ = atan2(c, b). Inside the
        IRb-6's limits θ − γ lies in (−π, 0), where L is monotonic, so θ = γ − acos(·).
        """
        length = self.home_length_mm + np.rad2deg(motor_rad) / self.deg_per_mm
        amp = np.hypot(self.b_mm2, self.c_mm2)
        gamma = np.arctan2(self.c_mm2, self.b_mm2)
        cosv = (length * length - self.a_mm2) / amp
        return gamma - np.arccos(np.clip(cosv, -1.0, 1.0))

    @property
    def deg_per_mm(self) -> float:
        """Motor degrees per millimetre of screw travel [deg/mm]."""
        return 360.0 / self.lead_mm


@dataclass(frozen=True)
class JointLimits:
    """Limits of the link natural coordinates Θ'1..Θ'5, lower and upper [rad].

    ``roll_coupling`` c: the fifth pair bounds Θ'5 + c·Θ'4 rather than Θ'5 alone, so the
    admissible Θ'5 interval moves with Θ'4 (the IRp-6's roll motor limit, which counts the
    tilt; c = 0, the IRb-6: a plain interval). See :meth:`theta5_bounds`.
    """

    lower: tuple[float, float, float, float, float]
    upper: tuple[float, float, float, float, float]
    roll_coupling: float = 0.0

    def __post_init__(self) -> None:
        if len(self.lower) != 5 or len(self.upper) != 5:
            raise ValueError("JointLimits needs five lower and five upper values")
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if not lo < hi:
                raise ValueError(f"JointLimits: joint {i + 1} lower {lo} is not below upper {hi}")
        if not math.isfinite(self.roll_coupling):
            raise ValueError(f"JointLimits: roll_coupling {self.roll_coupling!r} is not finite")

    @property
    def lower_array(self) -> np.ndarray:
        """Lower limits as an array of shape (5,) [rad] (the fifth: of Θ'5 + c·Θ'4)."""
        return np.array(self.lower)

    @property
    def upper_array(self) -> np.ndarray:
        """Upper limits as an array of shape (5,) [rad] (the fifth: of Θ'5 + c·Θ'4)."""
        return np.array(self.upper)

    def theta5_bounds(self, theta4):
        """The admissible Θ'5 interval (lower, upper) [rad] at the tilt Θ'4 [rad] (scalars or
        arrays): ``lower[4] − c·Θ'4``, ``upper[4] − c·Θ'4``."""
        c = self.roll_coupling
        if c == 0.0:
            return self.lower[4], self.upper[4]
        t4 = np.asarray(theta4, dtype=float) if not isinstance(theta4, float) else theta4
        return self.lower[4] - c * t4, self.upper[4] - c * t4

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box (lower (5,), upper (5,)) [rad] that holds every admissible Θ': the fifth
        pair is Θ'5's widest interval over Θ'4's range (the limits themselves if c = 0)."""
        lo, hi = self.lower_array, self.upper_array
        c = self.roll_coupling
        if c:
            ends = (-c * self.lower[3], -c * self.upper[3])
            lo[4], hi[4] = self.lower[4] + min(ends), self.upper[4] + max(ends)
        return lo, hi

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Mask (...) of link coordinates θ (..., 5) [rad] inside the limits (± tol [rad])."""
        t = np.asarray(theta, dtype=float)
        if self.roll_coupling:
            t = t.copy()
            t[..., 4] = t[..., 4] + self.roll_coupling * t[..., 3]
        return np.all((t >= self.lower_array - tol) & (t <= self.upper_array + tol), axis=-1)

    def clip(self, theta: np.ndarray) -> np.ndarray:
        """Θ' (..., 5) [rad] clipped into the limits: Θ'1..Θ'4 into theirs, then Θ'5 into its
        interval at the clipped Θ'4."""
        t = np.clip(np.asarray(theta, dtype=float), self.lower_array, self.upper_array)
        if self.roll_coupling:
            lo5, hi5 = self.theta5_bounds(t[..., 3])
            t[..., 4] = np.clip(np.asarray(theta, dtype=float)[..., 4], lo5, hi5)
        return t

    def turn5_inside(self, theta: np.ndarray) -> np.ndarray:
        """Θ' (..., 5) [rad] with Θ'5 turned by the fewest whole turns into its interval at
        Θ'4 (the same roll; unchanged where it is inside). Where the interval is narrower than
        2π a value may still lie outside it."""
        t = np.array(theta, dtype=float)
        lo5, hi5 = self.theta5_bounds(t[..., 3])
        two_pi = 2 * math.pi
        x = t[..., 4]
        x = np.where(x < lo5, x + two_pi * np.ceil((lo5 - x) / two_pi), x)
        t[..., 4] = np.where(x > hi5, x - two_pi * np.ceil((x - hi5) / two_pi), x)
        return t


class _MotionLimitsRules:
    """What :class:`MotionLimits` does with its fields (checks them, gives them by quantity and
    as arrays); the fields themselves are made from the quantities' declaration below."""

    def __post_init__(self) -> None:
        for q in LIMIT_QUANTITIES + JERK_QUANTITIES:
            name = q.api_field
            if q in JERK_QUANTITIES and getattr(self, name) is None:
                continue  # derived from the acceleration limits when asked (of)
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != AXES:
                raise ValueError(f"MotionLimits.{name}: needs five values, got {len(v)}")
            for i, x in enumerate(v):
                if not (math.isfinite(x) and x > 0):
                    raise ValueError(f"MotionLimits.{name}[{i}] = {x!r}: must be finite and > 0")
            object.__setattr__(self, name, v)
        p = float(self.period_s)
        why = period_problem(p)
        if why:
            raise ValueError(f"MotionLimits.period_s = {p!r}: {why}")
        object.__setattr__(self, "period_s", p)

    def of(self, q: LimitQuantity) -> tuple[float, ...]:
        """The five limits [rad/s, rad/s² or rad/s³] of the quantity ``q`` (its ``api_field``); a
        jerk left None: the same coordinate's acceleration limits / :data:`JERK_RISE_S`."""
        v = getattr(self, q.api_field)
        if v is None:
            return tuple(x / JERK_RISE_S for x in self.of(LimitQuantity(q.coordinate, 2)))
        return v

    def _order_array(self, order: int) -> np.ndarray:
        return np.array(sum((self.of(q) for q in LIMIT_QUANTITIES if q.order == order), ()))

    def velocity_array(self) -> np.ndarray:
        """Speed limits (10,): motors Θa1..Θa5 [rad/s], then links Θ'1..Θ'5 [rad/s]."""
        return self._order_array(1)

    def acceleration_array(self) -> np.ndarray:
        """Acceleration limits (10,): motors [rad/s²], then links [rad/s²]."""
        return self._order_array(2)

    def jerk_array(self) -> np.ndarray:
        """Jerk limits (10,): motors [rad/s³], then links [rad/s³]."""
        return np.array(sum((self.of(q) for q in JERK_QUANTITIES), ()))


_AXIS_VALUES = tuple[(float,) * AXES]
"""A per-axis value: motors or links 1..5."""

MotionLimits = dataclasses.make_dataclass(
    "MotionLimits",
    [(q.api_field, _AXIS_VALUES) for q in LIMIT_QUANTITIES] + [("period_s", float)]
    + [(q.api_field, _AXIS_VALUES | None, dataclasses.field(default=None)) for q in JERK_QUANTITIES],
    bases=(_MotionLimitsRules,), frozen=True, namespace={"__module__": __name__, "__doc__": """Speed and
    acceleration limits of the five motors and links, and the servo period.

    Motor limits bound the actuator natural coordinates Θa1..Θa5 [rad of motor shaft /s,
    /s²]; link limits bound the link natural coordinates Θ'1..Θ'5 [rad/s, rad/s²] (the CSV's
    ``link`` columns); ``period_s`` is the servo period [s]. Every value is positive and finite.
    The fields are made from the declaration, not written out: the four limits are those of
    :data:`~irb6_plan.limit_quantities.LIMIT_QUANTITIES` (``api_field``: ``motor_velocity_rad_s``,
    ``motor_acceleration_rad_s2``, ``link_velocity_rad_s``, ``link_acceleration_rad_s2``), in its
    order, then ``period_s``, then the jerk limits [rad/s³] of
    :data:`~irb6_plan.limit_quantities.JERK_QUANTITIES` (``motor_jerk_rad_s3``,
    ``link_jerk_rad_s3``): None (the default) stands for each acceleration limit over
    :data:`~irb6_plan.limit_quantities.JERK_RISE_S` (:meth:`of` and :meth:`jerk_array` give it),
    so that a task that sets only its accelerations gets jerks derived from them.
    """})
# Made by make_dataclass, as irb6_plan.summary's records are: help() and the constructor's
# signature show every field; a static type checker does not see them, which matters to no user
# (the package has no py.typed marker, so their checkers read it as untyped).


# The generator defaults of WUT's IRp-6 controller MRROC++ (github.com/ptroja/mrrocpp, commit
# 88872f46): src/generator/ecp/ecp_g_newsmooth.cc:305-311 and ecp_g_spline.cc:242-248 set, on
# every axis, motor_max_velocity = 200 rad/s, motor_max_acceleration = 150 rad/s²,
# joint_max_velocity = 1.5 rad/s and joint_max_acceleration = 7 rad/s²;
# src/base/lib/impconst.h:47 sets the servo step EDP_STEP = 0.002 s. They are what that
# controller's trajectory generators accept, not the motors' ratings (which are not public).
CONTROLLER_LIMITS = MotionLimits(
    motor_velocity_rad_s=(200.0,) * 5,
    motor_acceleration_rad_s2=(150.0,) * 5,
    link_velocity_rad_s=(1.5,) * 5,
    link_acceleration_rad_s2=(7.0,) * 5,
    period_s=0.002,
)
"""Default motion limits: MRROC++'s generator defaults for the IRp-6 and its servo period."""

_MRROCPP = "github.com/ptroja/mrrocpp, commit 88872f46, src/robot/irp6p_m/"


@dataclass(frozen=True)
class MotorLimits:
    """Motor position limits Θa1..Θa5, lower and upper [rad of motor shaft, counted from the
    encoder index as the controller counts them, not from home]."""

    lower: tuple[float, float, float, float, float]
    upper: tuple[float, float, float, float, float]

    def __post_init__(self) -> None:
        if len(self.lower) != 5 or len(self.upper) != 5:
            raise ValueError("MotorLimits needs five lower and five upper values")
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if not lo < hi:
                raise ValueError(f"MotorLimits: motor {i + 1} lower {lo} is not below upper {hi}")

    def contains(self, motor_rad, tol: float = 1e-9) -> np.ndarray:
        """Mask (...) of motor positions (..., 5) [rad from the encoder index] inside (± tol)."""
        m = np.asarray(motor_rad, dtype=float)
        return np.all((m >= np.array(self.lower) - tol) & (m <= np.array(self.upper) + tol), axis=-1)


@dataclass(frozen=True)
class Robot:
    """Every number of one variant of the arm (docs/model.md), and where it comes from.

    Lengths [m]: ``l1`` (column foot to shoulder axis), ``l2`` (lower arm), ``l3`` (upper
    arm), ``lambda5`` (wrist-tilt axis to flange). Transmissions: Θa1 = k1·Θ'1, Θa4 = k4·Θ'4,
    Θa5 = k4·(k5·Θ'5 + Θ'4), Θa2, Θa3 by the ball screws ``screws[2]``, ``screws[3]``; Θa is the
    motor's travel from home [rad of motor shaft]. ``joint_limits``: the link limits as the
    model (or controller) states them; ``limits``: the working space the kinematics and the
    planner use, those joint limits narrowed by the motor limits (the same where there are
    none). ``motor_limits`` [rad from the encoder index] and ``synchro_rad`` (the motor
    positions at home, same count) are None where not given. ``end_frame_rz_rad``: the
    controller's tool frame is R5·Rz(this) (this package's frames are R5 for every variant).
    ``motion``: the default speed limits. ``home_deg``: the home (synchro) pose Θ' [deg].
    ``r2_lower_arm_angle_deg``: the lower arm's angle from the vertical in formula (3)'s
    configuration [deg].
    """

    name: str
    title: str
    l1: float
    l2: float
    l3: float
    lambda5: float
    k1: float
    k4: float
    k5: float
    screw2: ScrewDrive
    screw3: ScrewDrive
    joint_limits: JointLimits
    limits: JointLimits
    home_deg: tuple[float, float, float, float, float]
    motion: MotionLimits
    motor_limits: MotorLimits | None = None
    synchro_rad: tuple[float, float, float, float, float] | None = None
    end_frame_rz_rad: float = 0.0
    r2_lower_arm_angle_deg: float = 40.0

    @property
    def screws(self) -> dict[int, ScrewDrive]:
        """The ball-screw drives of links 2 and 3, by link number."""
        return {2: self.screw2, 3: self.screw3}

    @property
    def home_rad(self) -> np.ndarray:
        """The home pose Θ' (5,) [rad]."""
        return np.deg2rad(np.array(self.home_deg))

    def __repr__(self) -> str:
        return f"<Robot {self.name}: {self.title}>"


MOTOR_LIMIT_MARGIN_RAD = 1e-6
"""How far inside every motor position limit the working space ends [rad of motor shaft].

The working space of a robot with motor limits is computed from limits moved inwards by this
much, so that a fulcrum corrected exactly onto a working-space bound (and one that the inverse
accepts within :data:`irb6_plan.kinematics.LIMIT_TOL_RAD` of it) has its motor strictly inside
the controller's limit despite rounding: 1e-9 rad of link beyond a bound moves a motor by at
most 1.8e-7 rad (the steepest transmission, a ball screw's 176 rad of motor per rad of link
inside the limits), and a motor position of a few hundred rad is rounded to 1e-13 rad. 1e-6 rad
of motor is 1.3e-8 rad of link or less (the roll's k4·k5 = 76.8 is the gentlest transmission).
The servo setpoints are checked against the motor limits themselves (docs/servo.md)."""


def _working_space(joint: JointLimits, k1: float, k4: float, k5: float, screws: dict[int, ScrewDrive],
                   synchro: tuple, motors: MotorLimits) -> JointLimits:
    """The joint limits narrowed by the motor limits, each moved inwards by
    :data:`MOTOR_LIMIT_MARGIN_RAD`: motors 1–4 each turn one link monotonically, so each gives a
    link interval; motor 5 turns k4·(k5·Θ'5 + Θ'4), which bounds Θ'5 + Θ'4/k5 (the coupling).
    The joint limit of Θ'5 itself is dropped: the caller checks that it never binds inside Θ'4's
    range."""
    m = MOTOR_LIMIT_MARGIN_RAD
    travel = [(lo + m - s, hi - m - s) for lo, hi, s in zip(motors.lower, motors.upper, synchro, strict=True)]
    ends = [sorted((travel[0][0] / k1, travel[0][1] / k1))]
    for i in (2, 3):
        ends.append(sorted(float(screws[i].link_rad(m)) for m in travel[i - 1]))
    ends.append(sorted((travel[3][0] / k4, travel[3][1] / k4)))
    lower = [max(a, e[0]) for a, e in zip(joint.lower[:4], ends, strict=True)]
    upper = [min(b, e[1]) for b, e in zip(joint.upper[:4], ends, strict=True)]
    roll = sorted((travel[4][0] / (k4 * k5), travel[4][1] / (k4 * k5)))
    return JointLimits(tuple(lower + [roll[0]]), tuple(upper + [roll[1]]),  # type: ignore[arg-type]
                       roll_coupling=1.0 / k5)


def _deg_limits(pairs) -> JointLimits:
    return JointLimits(lower=tuple(math.radians(lo) for lo, _ in pairs),  # type: ignore[arg-type]
                       upper=tuple(math.radians(hi) for _, hi in pairs))  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the IRb-6 (paper)

_IRB6_LIMITS = _deg_limits((
    # docs/model.md "Limits": Θ'1..Θ'3 from the WUT 5-DOF model; Θ'4 = ±92° (92° is the upper
    # bound of WUT's with-wrist model, taken on both sides so that the paper's P with Θ'4 = −91°
    # is reachable); Θ'5 a 360° window (paper) placed at [−90°, 270°], an inference: with Ψ at P
    # = 0° it puts the example's jump at t ≈ 0.5 s, as the paper's Figure 7b shows.
    (-170.0, 170.0),
    (-130.0, -50.0),
    (-25.0, 40.0),
    (-92.0, 92.0),
    (-90.0, 270.0),
))

IRB6 = Robot(
    name="irb6",
    title="ASEA IRb-6, the paper's model (T. Szkodny)",
    # Lengths [m] (docs/model.md "Frames and lengths"; WUT MRROC++ kinematic_model_irp6p_5dof)
    l1=0.700,
    l2=0.455,
    l3=0.670,
    lambda5=0.095,
    # Transmissions (docs/model.md "Actuator natural coordinates"; paper, formula (2) text):
    # column harmonic drive k1 = −158, wrist tilt k4 = −128 (paper and WUT), roll k5 = 19/32
    # (paper; WUT uses 0.6).
    k1=-158.0,
    k4=-128.0,
    k5=19.0 / 32.0,
    # docs/model.md: L2(θ) = √(77895.25 + 60902.55 cos θ + 29346.68 sin θ) mm, 5 mm lead,
    # L2(−90°) = 220.3374 mm.
    screw2=ScrewDrive(77895.25, 60902.55, 29346.68, 5.0, math.radians(-90.0)),
    # docs/model.md: L3(θ) = √(77895.25 − 44100 cos θ + 51240 sin θ) mm, L3(0) = 183.8348 mm.
    screw3=ScrewDrive(77895.25, -44100.0, 51240.0, 5.0, 0.0),
    joint_limits=_IRB6_LIMITS,
    limits=_IRB6_LIMITS,
    # The home (synchro) pose: flange at (0.765, 0, 1.155) m, roll axis along +x0.
    home_deg=(0.0, -90.0, 0.0, 0.0, 0.0),
    motion=CONTROLLER_LIMITS,
    # Formula (3): the configuration of Figure 4 with the largest effective turning radius uses
    # the lower arm at 40° from the vertical (Θ'2 = −50°, its limit) and the upper arm horizontal.
    r2_lower_arm_angle_deg=40.0,
)
"""The IRb-6 of the paper (the default robot everywhere): docs/model.md."""

# ----------------------------------------------------------------------------- the IRp-6 (MRROC++)
# WUT's MRROC++ controller, github.com/ptroja/mrrocpp commit 88872f46, src/robot/irp6p_m/:
# "ww" is kinematic_model_irp6p_with_wrist.cc, "5dof" kinematic_model_irp6p_5dof.cc (the model
# the 5-DOF arm runs; it derives from ww and changes d1 and the roll motor's synchro position).

_IRP6P_JOINT_LIMITS = JointLimits(
    # ww.cc:249-261: Θ'1..Θ'3 as the IRb-6; Θ'4 in [−90°, 92°]; Θ'5 in [−10, 10] rad.
    lower=(math.radians(-170.0), math.radians(-130.0), math.radians(-25.0), math.radians(-90.0), -10.0),
    upper=(math.radians(170.0), math.radians(-50.0), math.radians(40.0), math.radians(92.0), 10.0),
)
_IRP6P_SCREWS = {
    # ww.cc:116-140: the IRb-6's screw coefficients and 5 mm lead, with the home lengths rounded
    # as MRROC++ writes them, theta[1] = 220.3374 mm and theta[2] = 183.8348 mm (ww.cc:122, 140).
    2: ScrewDrive(77895.25, 60902.55, 29346.68, 5.0, math.radians(-90.0), home_mm=220.3374),
    3: ScrewDrive(77895.25, -44100.0, 51240.0, 5.0, 0.0, home_mm=183.8348),
}
# Synchro (home) motor positions [rad from the encoder index]: ww.cc:208-211 for motors 1-4;
# motor 5: 314.665 rad, 5dof.cc:42 (the 5-DOF model overrides ww.cc:212's 435.25 of the
# six-axis wrist; 314.665 is what gives the coupled roll range −394.665..175.335 rad).
_IRP6P_SYNCHRO = (-15.9, -5.0, -8.527, 151.31, 314.665)
_IRP6P_MOTORS = MotorLimits(
    # ww.cc:230-242: lower_limit_axis / upper_limit_axis [rad of motor shaft].
    lower=(-470.0, -110.0, -80.0, -70.0, -80.0),
    upper=(450.0, 100.0, 100.0, 380.0, 490.0),
)
# ww.cc:98-100 gear[0] = −158 (k1); ww.cc:150-152 gear[3] = −128 (k4); ww.cc:164-167
# gear[4] = −128·0.6 = −76.8 = k4·k5, so k5 = 0.6.
_IRP6P_K = (-158.0, -128.0, 0.6)

IRP6P = Robot(
    name="irp6p",
    title="IRp-6 (postument) as WUT's MRROC++ controller models it",
    # Lengths: the IRb-6's (5dof.cc:40 d1 = 0.7; ww.cc:58-59 a2 = 0.455, a3 = 0.67; the flange at
    # λ5 = 0.095 m: MRROC++'s 5-DOF forward kinematics, compiled, agrees with the IRb-6's to
    # 4.4e-16 m on 2,207 poses once the end frame is mapped).
    l1=0.700,
    l2=0.455,
    l3=0.670,
    lambda5=0.095,
    k1=_IRP6P_K[0],
    k4=_IRP6P_K[1],
    k5=_IRP6P_K[2],
    screw2=_IRP6P_SCREWS[2],
    screw3=_IRP6P_SCREWS[3],
    joint_limits=_IRP6P_JOINT_LIMITS,
    limits=_working_space(_IRP6P_JOINT_LIMITS, *_IRP6P_K, _IRP6P_SCREWS, _IRP6P_SYNCHRO, _IRP6P_MOTORS),
    home_deg=(0.0, -90.0, 0.0, 0.0, 0.0),
    motion=CONTROLLER_LIMITS,  # MRROC++'s generator defaults (above): they are this controller's
    motor_limits=_IRP6P_MOTORS,
    synchro_rad=_IRP6P_SYNCHRO,
    # MRROC++'s tool frame is R5·Rz(180°): x and y reversed, the roll axis the same; a MRROC++
    # tool translation (tx, 0, tz) is Tool(l6 = −tx, lambda6 = tz).
    end_frame_rz_rad=math.pi,
    r2_lower_arm_angle_deg=40.0,
)
"""The IRp-6 as WUT's MRROC++ controller models it: docs/model.md, "IRp-6 variant"."""

ROBOTS: dict[str, Robot] = {r.name: r for r in (IRB6, IRP6P)}
"""The variants by name, as the task file's ``[robot] model`` and the CLI's ``--robot`` spell them."""


def robot_named(name: str) -> Robot:
    """The variant called ``name`` ("irb6" or "irp6p"); ValueError naming the choices otherwise."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown robot model {name!r}; choose one of {', '.join(ROBOTS)}") from None


def planned_robot(planned: Robot, asked: Robot | str | None, *, where: str, option: str = "robot") -> Robot:
    """The arm of a file made for ``planned`` (a trajectory, setpoints) when ``asked`` (a
    :class:`Robot`, its name, or None: no choice) is asked for: always ``planned``; asking for
    another arm is a PlanError naming the file ``where``, never a silent override. ``option``:
    how the caller spells the choice (``"--robot"`` on the command line, else ``robot=``)."""
    if asked is None:
        return planned
    chosen = asked if isinstance(asked, Robot) else robot_named(asked)
    if chosen is not planned:
        def spell(name: str) -> str:
            return f"--robot {name}" if option == "--robot" else f"robot={name!r}"

        drop = option if option == "--robot" else "robot="
        raise PlanError(f"{spell(chosen.name)}: {escape(where, 4096)} was planned for the {planned.name}; drop "
                        f"{drop} or use {spell(planned.name)}")
    return planned
