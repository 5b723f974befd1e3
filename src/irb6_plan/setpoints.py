"""The servo stage's record: :class:`Setpoints`, a setpoint stream at the servo period, and its
columns, declared once (:data:`SETPOINT_FIELDS`): the array, its column names and units, and
the conversion between the API (radians) and the file (degrees).

:func:`irb6_plan.servo.servo` makes it; :mod:`irb6_plan.setpoints_io` writes it (CSV with its
sidecar, ROS 2 JointTrajectory JSON) and reads the CSV back; :mod:`irb6_plan.plots` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .actuators import controller_joints, motors_from_actuators
from .limit_quantities import AXES
from .params import IRB6
from .summary import SetpointSummary
from .task import Task

__all__ = ["CONTROLLER_FIELDS", "SETPOINT_COLUMNS", "SETPOINT_EXTRA_COLUMNS", "SETPOINT_FIELDS",
           "SETPOINT_RATE_COLUMNS", "SetpointColumn", "Setpoints"]


@dataclass(frozen=True)
class SetpointColumn:
    """One array of :class:`Setpoints` in a file: the attribute ``attr``, its column name
    ``stem`` (``{}`` the axis: 1..5, or ``axes``) and file ``unit`` (``None``: a count or a
    dimensionless number), whether older files may lack it (``required``, and ``fill`` then),
    its dtype, and the motion-limit quantity it is the rate of (``quantity``, or None)."""

    attr: str
    stem: str
    unit: str | None
    axes: tuple[str, ...] | None = tuple(str(i) for i in range(1, AXES + 1))
    required: bool = True
    fill: float = float("nan")
    dtype: type = float
    quantity: str | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The column names: ``act1_deg`` .. ``act5_deg``, ``x_m``, ``t_s``, ``segment``, ..."""
        unit = f"_{self.unit}" if self.unit else ""
        return tuple(f"{self.stem.format(a)}{unit}" for a in self.axes) if self.axes else (f"{self.stem}{unit}",)

    @property
    def in_degrees(self) -> bool:
        """Radians (and their rates) in the API, degrees in the file."""
        return bool(self.unit) and self.unit.startswith("deg")

    def to_file(self, values: np.ndarray) -> np.ndarray:
        """The API array in file units (radians [/s, /s²] to degrees)."""
        return np.rad2deg(values) if self.in_degrees else values

    def from_file(self, values: np.ndarray) -> np.ndarray:
        """File values in API units (degrees to radians [/s, /s²])."""
        return np.deg2rad(values) if self.in_degrees else values


SETPOINT_FIELDS = (
    SetpointColumn("t_s", "t", "s", axes=None),
    SetpointColumn("actuator_rad", "act{}", "deg"),
    SetpointColumn("actuator_velocity_rad_s", "vel{}", "deg_s", quantity="motor_velocity"),
    SetpointColumn("actuator_acceleration_rad_s2", "acc{}", "deg_s2", quantity="motor_acceleration"),
    SetpointColumn("link_rad", "link{}", "deg"),
    SetpointColumn("position_m", "{}", "m", axes=("x", "y", "z")),
    SetpointColumn("link_velocity_rad_s", "link_vel{}", "deg_s", required=False, quantity="link_velocity"),
    SetpointColumn("link_acceleration_rad_s2", "link_acc{}", "deg_s2", required=False, quantity="link_acceleration"),
    SetpointColumn("path_distance_m", "path_distance", "m", axes=None, required=False),
    SetpointColumn("segment", "segment", None, axes=None, required=False, fill=-1, dtype=int),
    SetpointColumn("path_parameter", "path_parameter", None, axes=None, required=False),
)
"""The setpoint CSV's columns in order: the arrays of :class:`Setpoints`. The required ones
first (the actuators' velocities and accelerations ``vel``/``acc``); then the link speeds and
accelerations, the tool point's distance from the ideal path (beside a working-space
correction: from the corrected fulcrums' chord), the segment (from 0) and the dimensionless
path parameter s in [0, 1], which files written before them lack."""

CONTROLLER_FIELDS = (
    SetpointColumn("motor_rad", "motor{}", "rad"),
    SetpointColumn("controller_joint_rad", "joint{}", "rad"),
)
"""Then, for a robot with a controller model (synchro positions: the IRp-6), its motor positions
[rad from the encoder index] and relative joints [rad] (trajectory.CONTROLLER_COLUMNS); they are
derived from the arrays (:attr:`Setpoints.motor_rad`), not read back."""

SETPOINT_COLUMNS = [name for c in SETPOINT_FIELDS if c.required for name in c.names]
"""The first columns of a setpoint CSV, exactly; vel/acc are the actuators'."""
SETPOINT_EXTRA_COLUMNS = [name for c in SETPOINT_FIELDS if not c.required for name in c.names]
"""Then: link speeds and accelerations, the path distance, the segment and the path parameter."""
SETPOINT_RATE_COLUMNS = {c.quantity: c.names for c in SETPOINT_FIELDS if c.quantity}
"""The five columns of each motion-limit quantity (``"motor_velocity"`` -> ``vel1_deg_s`` ..)."""


@dataclass(frozen=True, eq=False)
class Setpoints:
    """A setpoint stream at the servo period: one row per setpoint, arrays named with units.

    Shapes (m,) and (m, 5); ``actuator_*`` are Θa1..Θa5, ``link_*`` Θ'1..Θ'5, ``position_m``
    (m, 3) the tool point by forward kinematics; ``path_distance_m`` its distance from the ideal
    path (beside a working-space correction: from the chord of the corrected fulcrums). The
    file's columns: :data:`SETPOINT_FIELDS`.
    """

    task: Task
    summary: SetpointSummary
    t_s: np.ndarray
    actuator_rad: np.ndarray
    actuator_velocity_rad_s: np.ndarray
    actuator_acceleration_rad_s2: np.ndarray
    link_rad: np.ndarray
    link_velocity_rad_s: np.ndarray
    link_acceleration_rad_s2: np.ndarray
    position_m: np.ndarray
    path_distance_m: np.ndarray
    segment: np.ndarray
    path_parameter: np.ndarray

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def motor_rad(self) -> np.ndarray | None:
        """(m, 5) the controller's motor positions [rad from the encoder index], its synchro
        positions plus Θa, as :attr:`irb6_plan.trajectory.Trajectory.motor_rad`; None for an arm
        without synchro positions (the IRb-6)."""
        robot = getattr(self.task, "robot", IRB6)
        return None if robot.synchro_rad is None else motors_from_actuators(self.actuator_rad, robot=robot)

    @property
    def controller_joint_rad(self) -> np.ndarray | None:
        """(m, 5) the controller's relative joints q [rad] (with :attr:`motor_rad`), q = (Θ'1,
        Θ'2, Θ'3 − Θ'2 − 90°, Θ'4 − Θ'3, Θ'5); None where :attr:`motor_rad` is."""
        if getattr(self.task, "robot", IRB6).synchro_rad is None:
            return None
        return controller_joints(self.link_rad, robot=self.task.robot)

    def columns(self) -> dict[str, np.ndarray]:
        """The table in file units (degrees), column name -> array, CSV order
        (:data:`SETPOINT_FIELDS`, then :data:`CONTROLLER_FIELDS` where the robot has them)."""
        out: dict[str, np.ndarray] = {}
        fields = SETPOINT_FIELDS + (CONTROLLER_FIELDS if self.motor_rad is not None else ())
        for c in fields:
            values = getattr(self, c.attr)
            if c.axes is None:
                out[c.names[0]] = c.to_file(values)
            else:
                for i, name in enumerate(c.names):
                    out[name] = c.to_file(values[:, i])
        return out
