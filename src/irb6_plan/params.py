"""The IRb-6 model's numbers, each with its source (docs/model.md).

This module is the only place where a length, a limit or a transmission ratio of the
manipulator is written down. Lengths are in metres [m], angles in radians [rad] unless a
name ends in ``_deg``. Everything else (the URDF, the kinematics, the actuator transforms,
formula (3) of the paper) reads from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ACTUATOR_SCREW",
    "HOME_LINK_DEG",
    "JointLimits",
    "K1",
    "K4",
    "K5",
    "L1",
    "L2",
    "L3",
    "LAMBDA5",
    "CONTROLLER_LIMITS",
    "LIMITS",
    "MotionLimits",
    "ScrewDrive",
]

# --- Lengths [m] (docs/model.md "Frames and lengths"; WUT MRROC++ kinematic_model_irp6p_5dof) ---
L1: float = 0.700
"""Base origin (column foot) to the shoulder axis, along z0 [m]."""
L2: float = 0.455
"""Lower arm: shoulder axis to elbow axis [m]."""
L3: float = 0.670
"""Upper arm: elbow axis to wrist-tilt axis [m]."""
LAMBDA5: float = 0.095
"""Wrist-tilt axis to the flange, along the roll axis [m]."""

# --- Transmissions (docs/model.md "Actuator natural coordinates"; paper, formula (2) text) ---
K1: float = -158.0
"""Column harmonic drive: Θa1 = K1·Θ'1 [deg motor / deg link]."""
K4: float = -128.0
"""Wrist tilt: Θa4 = K4·Θ'4 (paper and WUT)."""
K5: float = 19.0 / 32.0
"""Wrist roll: Θa5 = K4·(K5·Θ'5 + Θ'4) (paper; WUT uses 0.6)."""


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

    def length_mm(self, theta_rad: np.ndarray | float) -> np.ndarray:
        """Screw length L(θ) [mm] for the link angle θ [rad]."""
        t = np.asarray(theta_rad, dtype=float)
        return np.sqrt(self.a_mm2 + self.b_mm2 * np.cos(t) + self.c_mm2 * np.sin(t))

    @property
    def home_length_mm(self) -> float:
        """L at the home pose [mm]."""
        return float(self.length_mm(self.home_rad))

    @property
    def deg_per_mm(self) -> float:
        """Motor degrees per millimetre of screw travel [deg/mm]."""
        return 360.0 / self.lead_mm


ACTUATOR_SCREW: dict[int, ScrewDrive] = {
    # docs/model.md: L2(θ) = √(77895.25 + 60902.55 cos θ + 29346.68 sin θ) mm, 5 mm lead,
    # L2(−90°) = 220.3374 mm.
    2: ScrewDrive(77895.25, 60902.55, 29346.68, 5.0, math.radians(-90.0)),
    # docs/model.md: L3(θ) = √(77895.25 − 44100 cos θ + 51240 sin θ) mm, L3(0) = 183.8348 mm.
    3: ScrewDrive(77895.25, -44100.0, 51240.0, 5.0, 0.0),
}


@dataclass(frozen=True)
class JointLimits:
    """Limits of the link natural coordinates Θ'1..Θ'5, lower and upper [rad]."""

    lower: tuple[float, float, float, float, float]
    upper: tuple[float, float, float, float, float]

    def __post_init__(self) -> None:
        if len(self.lower) != 5 or len(self.upper) != 5:
            raise ValueError("JointLimits needs five lower and five upper values")
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if not lo < hi:
                raise ValueError(f"JointLimits: joint {i + 1} lower {lo} is not below upper {hi}")

    @property
    def lower_array(self) -> np.ndarray:
        """Lower limits as an array of shape (5,) [rad]."""
        return np.array(self.lower)

    @property
    def upper_array(self) -> np.ndarray:
        """Upper limits as an array of shape (5,) [rad]."""
        return np.array(self.upper)

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Mask (...) of link coordinates θ (..., 5) [rad] inside the limits (± tol [rad])."""
        t = np.asarray(theta, dtype=float)
        return np.all((t >= self.lower_array - tol) & (t <= self.upper_array + tol), axis=-1)


_LIMITS_DEG = (
    # docs/model.md "Limits": Θ'1..Θ'3 from the WUT 5-DOF model; Θ'4 = ±92° (92° is the upper
    # bound of WUT's with-wrist model, taken on both sides so that the paper's P with Θ'4 = −91°
    # is reachable); Θ'5 a 360° window (paper) placed at [−90°, 270°], an inference: with Ψ at P
    # = 0° it puts the example's jump at t ≈ 0.5 s, as the paper's Figure 7b shows.
    (-170.0, 170.0),
    (-130.0, -50.0),
    (-25.0, 40.0),
    (-92.0, 92.0),
    (-90.0, 270.0),
)
LIMITS = JointLimits(
    lower=tuple(math.radians(lo) for lo, _ in _LIMITS_DEG),  # type: ignore[arg-type]
    upper=tuple(math.radians(hi) for _, hi in _LIMITS_DEG),  # type: ignore[arg-type]
)
"""The working space of the IRb-6 in link natural coordinates [rad]."""

HOME_LINK_DEG: tuple[float, float, float, float, float] = (0.0, -90.0, 0.0, 0.0, 0.0)
"""The home (synchro) pose Θ' [deg]: flange at (0.765, 0, 1.155) m, roll axis along +x0."""

# Formula (3): the configuration of Figure 4 with the largest effective turning radius uses
# the lower arm at 40° from the vertical (Θ'2 = −50°, its limit) and the upper arm horizontal.
R2_LOWER_ARM_ANGLE_DEG: float = 40.0


@dataclass(frozen=True)
class MotionLimits:
    """Speed and acceleration limits of the five motors and links, and the servo period.

    Motor limits bound the actuator natural coordinates Θa1..Θa5 [rad of motor shaft /s,
    /s²]; link limits bound the link natural coordinates Θ'1..Θ'5 [rad/s, rad/s²] (the CSV's
    ``link`` columns); ``period_s`` is the servo period [s]. Every value is positive and finite.
    """

    motor_velocity_rad_s: tuple[float, float, float, float, float]
    motor_acceleration_rad_s2: tuple[float, float, float, float, float]
    link_velocity_rad_s: tuple[float, float, float, float, float]
    link_acceleration_rad_s2: tuple[float, float, float, float, float]
    period_s: float

    def __post_init__(self) -> None:
        for name in ("motor_velocity_rad_s", "motor_acceleration_rad_s2", "link_velocity_rad_s",
                     "link_acceleration_rad_s2"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 5:
                raise ValueError(f"MotionLimits.{name}: needs five values, got {len(v)}")
            for i, x in enumerate(v):
                if not (math.isfinite(x) and x > 0):
                    raise ValueError(f"MotionLimits.{name}[{i}] = {x!r}: must be finite and > 0")
            object.__setattr__(self, name, v)
        p = float(self.period_s)
        if not (math.isfinite(p) and p > 0):
            raise ValueError(f"MotionLimits.period_s = {p!r}: must be finite and > 0")
        object.__setattr__(self, "period_s", p)

    def velocity_array(self) -> np.ndarray:
        """Speed limits (10,): motors Θa1..Θa5 [rad/s], then links Θ'1..Θ'5 [rad/s]."""
        return np.array(self.motor_velocity_rad_s + self.link_velocity_rad_s)

    def acceleration_array(self) -> np.ndarray:
        """Acceleration limits (10,): motors [rad/s²], then links [rad/s²]."""
        return np.array(self.motor_acceleration_rad_s2 + self.link_acceleration_rad_s2)


# The generator defaults of WUT's IRp-6 controller MRROC++ (github.com/ptroja/mrrocpp, commit
# 88872f46): src/generator/ecp/ecp_g_newsmooth.cc:305-311 and ecp_g_spline.cc:242-248 set, on
# every axis, motor_max_velocity = 200 rad/s, motor_max_acceleration = 150 rad/s²,
# joint_max_velocity = 1.5 rad/s and joint_max_acceleration = 7 rad/s²;
# src/base/lib/impconst.h:47 sets the servo step EDP_STEP = 0.002 s. They are what that
# controller's trajectory generators accept, not the motors' ratings (which are not public).
CONTROLLER_LIMITS = MotionLimits(
    motor_velocity_rad_s=(200.0,) * 5,  # type: ignore[arg-type]
    motor_acceleration_rad_s2=(150.0,) * 5,  # type: ignore[arg-type]
    link_velocity_rad_s=(1.5,) * 5,  # type: ignore[arg-type]
    link_acceleration_rad_s2=(7.0,) * 5,  # type: ignore[arg-type]
    period_s=0.002,
)
"""Default motion limits: MRROC++'s generator defaults for the IRp-6 and its servo period."""
