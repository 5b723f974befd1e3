"""The motion-limit quantities, declared once: motor and link speed and acceleration (the four
of every record), and motor and link jerk (the servo stage's smoothness).

Each :class:`LimitQuantity` names what a limit bounds (the motors' actuator coordinates
Θa1..Θa5 or the links' Θ'1..Θ'5, and their first or second time derivative), its unit in the
API (radians) and in files (degrees), and its words in messages. Everything that lists the
four derives from :data:`LIMIT_QUANTITIES`:

- :class:`~irb6_plan.params.MotionLimits`' fields (``motor_velocity_rad_s``, ...) and
  :class:`~irb6_plan.summary.LimitsDeg`'s (``motor_velocity_deg_s``, ...), in this order;
- :data:`QUANTITIES`, the rows of :class:`~irb6_plan.feasibility.Feasibility` and the keys of
  :class:`~irb6_plan.summary.FeasibilityCheck`, in this order;
- :data:`CONSTRAINT_NAMES`, the 20 per-axis limits of the servo stage and the fields of
  :class:`~irb6_plan.summary.PeakRatios`, in this order, each axis 1..5 in turn (the servo
  stage takes its speed and acceleration columns by each quantity's ``order``, not by place);
- :data:`JERK_QUANTITIES`, the jerk limits of :class:`~irb6_plan.params.MotionLimits`
  (``motor_jerk_rad_s3``, ``link_jerk_rad_s3``), their default :data:`JERK_RISE_S`, and
  :data:`JERK_NAMES`, the fields of :class:`~irb6_plan.summary.JerkRatios`.

No numpy here: the records (:mod:`irb6_plan.summary`) import it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ACTIVE", "AXES", "CONSTRAINT_NAMES", "JERK_NAMES", "JERK_QUANTITIES", "JERK_RISE_S", "LIMIT_QUANTITIES",
           "PERIOD_BOUNDS_S", "QUANTITIES", "period_problem", "LimitQuantity", "quantity"]

AXES = 5
"""Axes of the arm: five motors, five links."""

ACTIVE = 0.99
"""A limit counts as active where the motion uses at least this fraction of it."""


@dataclass(frozen=True)
class LimitQuantity:
    """What one motion limit bounds: ``coordinate`` ("motor": Θa, "link": Θ') and its time
    derivative ``order`` (1: speed, 2: acceleration, 3: jerk), with its units."""

    coordinate: str
    order: int

    @property
    def derivative(self) -> str:
        """``"velocity"``, ``"acceleration"`` or ``"jerk"``, as names and keys spell it."""
        return ("velocity", "acceleration", "jerk")[self.order - 1]

    @property
    def name(self) -> str:
        """``"motor_velocity"``, ...: the row of a feasibility check and its record's key."""
        return f"{self.coordinate}_{self.derivative}"

    @property
    def api_unit(self) -> str:
        """``"rad_s"``, ``"rad_s2"`` or ``"rad_s3"`` [rad/s, rad/s², rad/s³], as field names end."""
        return "rad_s" if self.order == 1 else f"rad_s{self.order}"

    @property
    def file_unit(self) -> str:
        """``"deg_s"``, ``"deg_s2"`` or ``"deg_s3"`` [deg/s, deg/s², deg/s³], as file keys and columns end."""
        return "deg_s" if self.order == 1 else f"deg_s{self.order}"

    @property
    def shown_unit(self) -> str:
        """``"deg/s"``, ``"deg/s²"`` or ``"deg/s³"``, as messages print it."""
        return "deg/s" + ("", "²", "³")[self.order - 1]

    @property
    def api_field(self) -> str:
        """The :class:`~irb6_plan.params.MotionLimits` field: ``"motor_velocity_rad_s"``, ..."""
        return f"{self.name}_{self.api_unit}"

    @property
    def file_field(self) -> str:
        """The :class:`~irb6_plan.summary.LimitsDeg` field and file key: ``"motor_velocity_deg_s"``, ..."""
        return f"{self.name}_{self.file_unit}"

    @property
    def column_stem(self) -> str:
        """``"vel"``, ``"acc"``, ``"link_vel"``, ``"link_acc"``: a setpoint CSV's columns of this
        quantity are ``{stem}{axis}_{file_unit}`` (``vel1_deg_s``, ...)."""
        return ("" if self.coordinate == "motor" else "link_") + ("vel", "acc")[self.order - 1]

    @property
    def series_field(self) -> str:
        """The :class:`~irb6_plan.setpoints.Setpoints` field of this quantity's time series
        [rad/s, rad/s²]: ``"actuator_velocity_rad_s"`` (the motors move the actuators Θa), ..."""
        return f"{'actuator' if self.coordinate == 'motor' else 'link'}_{self.derivative}_{self.api_unit}"

    @property
    def words(self) -> str:
        """``"motor speed"``, ...: the quantity in messages."""
        return f"{self.coordinate} {('speed', 'acceleration', 'jerk')[self.order - 1]}"

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The per-axis limits: ``("motor1_velocity", ..., "motor5_velocity")``."""
        return tuple(f"{self.coordinate}{i}_{self.derivative}" for i in range(1, AXES + 1))

    @staticmethod
    def to_file(values_rad) -> tuple[float, ...]:
        """API values [rad/s or rad/s²] in file units [deg/s or deg/s²]."""
        return tuple(math.degrees(x) for x in values_rad)

    @staticmethod
    def from_file(values_deg) -> tuple[float, ...]:
        """File values [deg/s or deg/s²] in API units [rad/s or rad/s²]."""
        return tuple(math.radians(x) for x in values_deg)


LIMIT_QUANTITIES = (LimitQuantity("motor", 1), LimitQuantity("motor", 2), LimitQuantity("link", 1),
                    LimitQuantity("link", 2))
"""The four motion-limit quantities, in the order of every record that lists them."""

JERK_QUANTITIES = (LimitQuantity("motor", 3), LimitQuantity("link", 3))
"""The jerk limits, motors then links: what the servo stage's setpoints keep (third
differences at the servo period), not part of the four quantities' records."""

JERK_RISE_S = 0.05
"""The default jerk limits [s]: each axis reaches its acceleration limit from zero in this time
(jerk = acceleration limit / JERK_RISE_S). MRROC++ defines no jerk limit; 50 ms is 25 servo
periods of its 2 ms, short against a rest-to-rest move of the arm (0.3 s and more)."""

QUANTITIES = tuple(q.name for q in LIMIT_QUANTITIES)
"""``("motor_velocity", "motor_acceleration", "link_velocity", "link_acceleration")``."""

CONSTRAINT_NAMES = tuple(name for q in LIMIT_QUANTITIES for name in q.constraint_names)
"""The 20 per-axis limits in the order of :data:`LIMIT_QUANTITIES` (``motor1_velocity`` ..
``motor5_velocity``, ``motor1_acceleration`` .., then the links'): the columns of the servo
stage's peak/limit ratios and the fields of :class:`~irb6_plan.summary.PeakRatios`."""

JERK_NAMES = tuple(name for q in JERK_QUANTITIES for name in q.constraint_names)
"""The 10 per-axis jerk limits (``motor1_jerk`` .., ``link1_jerk`` ..): the fields of
:class:`~irb6_plan.summary.JerkRatios`."""


def quantity(name: str) -> LimitQuantity:
    """The :class:`LimitQuantity` named ``name`` (``"motor_velocity"``, ...); KeyError naming the known ones."""
    for q in LIMIT_QUANTITIES:
        if q.name == name:
            return q
    raise KeyError(f"no motion-limit quantity {name!r}; the quantities are {', '.join(QUANTITIES)}")


PERIOD_BOUNDS_S = (1e-5, 1.0)
"""The servo periods [s] a setpoint stream may have: a controller's are between about 0.1 and
20 ms (MRROC++'s 2 ms); below 1e-5 s the count of setpoints (10^5 a second of motion) grows
without use, and above 1 s a stream is no longer a servo's."""


def period_problem(period_s: float) -> str | None:
    """Why ``period_s`` [s] is no servo period (not finite, or outside :data:`PERIOD_BOUNDS_S`),
    in the words every check of it uses; None if it is one."""
    lo, hi = PERIOD_BOUNDS_S
    p = float(period_s)
    return None if math.isfinite(p) and lo <= p <= hi else f"the servo period must be within [{lo:g}, {hi:g}] s"
