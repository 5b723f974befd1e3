"""The servo stage's record: :class:`Setpoints`, a setpoint stream at the servo period. Its
columns are declared with the trajectory's (:data:`irb6_plan.trajectory_columns.SETPOINT_TABLE`:
each array, its column names and units, and the conversion between the API, radians, and the
file, degrees; the columns the two tables share are declared once); the lists below are derived
from it.

:func:`irb6_plan.servo.servo` makes it; :mod:`irb6_plan.setpoints_io` writes it (CSV with its
sidecar, ROS 2 JointTrajectory JSON) and reads the CSV back; :mod:`irb6_plan.plots` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .summary import SetpointSummary
from .task import Task
from .trajectory_columns import SETPOINT_TABLE, TRAJECTORY_COLUMNS, file_columns, name_of

__all__ = ["SETPOINT_COLUMNS", "SETPOINT_EXTRA_COLUMNS", "SETPOINT_RATE_COLUMNS", "SETPOINT_TABLE", "Setpoints",
           "is_setpoint_table"]

SETPOINT_COLUMNS = [c.name for c in SETPOINT_TABLE if c.group == "pinned"]
"""The first columns of a setpoint CSV, exactly; vel/acc are the actuators'."""
SETPOINT_EXTRA_COLUMNS = [c.name for c in SETPOINT_TABLE if c.group == "extra"]
"""Then: link speeds and accelerations, the path distance, the segment and the path parameter."""
SETPOINT_RATE_COLUMNS = {q: tuple(c.name for c in SETPOINT_TABLE if c.quantity == q)
                         for q in dict.fromkeys(c.quantity for c in SETPOINT_TABLE if c.quantity)}
"""The five columns of each motion-limit quantity (``"motor_velocity"`` -> ``vel1_deg_s`` ..)."""


@dataclass(frozen=True, eq=False)
class Setpoints:
    """A setpoint stream at the servo period: one row per setpoint, arrays named with units.

    Shapes (m,) and (m, 5); ``actuator_*`` are Θa1..Θa5, ``link_*`` Θ'1..Θ'5, ``position_m``
    (m, 3) the tool point by forward kinematics; ``path_distance_m`` its distance from the ideal
    path (beside a working-space correction: from the chord of the corrected fulcrums). The
    file's columns: :data:`~irb6_plan.trajectory_columns.SETPOINT_TABLE`.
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
    motor_rad: np.ndarray | None = None
    """(m, 5) the controller's motor positions [rad from the encoder index], its synchro
    positions plus Θa, as :attr:`irb6_plan.trajectory.Trajectory.motor_rad`; None for an arm
    without synchro positions (the IRb-6). Given by whoever builds the record
    (:func:`irb6_plan.actuators.controller_arrays`)."""
    controller_joint_rad: np.ndarray | None = None
    """(m, 5) the controller's relative joints q [rad] (with :attr:`motor_rad`), q = (Θ'1,
    Θ'2, Θ'3 − Θ'2 − 90°, Θ'4 − Θ'3, Θ'5); None where :attr:`motor_rad` is."""

    def __post_init__(self) -> None:
        has_controller = self.task.robot.synchro_rad is not None
        if (self.motor_rad is not None, self.controller_joint_rad is not None) != (has_controller,) * 2:
            raise ValueError(f"setpoints of the {self.task.robot.name} are built with "
                             f"{'its' if has_controller else 'no'} controller's arrays (motor_rad, "
                             "controller_joint_rad: irb6_plan.actuators.controller_arrays)")

    def __len__(self) -> int:
        return len(self.t_s)

    def columns(self) -> dict[str, np.ndarray]:
        """The table in file units (degrees), column name -> array, CSV order
        (:data:`~irb6_plan.trajectory_columns.SETPOINT_TABLE`; the controller's columns only where
        :attr:`motor_rad` is not None)."""
        return file_columns(self, table=SETPOINT_TABLE)


_TRAJECTORY_NAMES = {c.name for c in TRAJECTORY_COLUMNS}
_OWN_PINNED = [n for n in SETPOINT_COLUMNS if n not in _TRAJECTORY_NAMES]
"""The pinned setpoint columns no trajectory has (the actuators' rates, ``vel1_deg_s`` first)."""


def is_setpoint_table(names) -> bool:
    """Whether a table with the columns ``names`` (a CSV's, read without its sidecar) is a setpoint
    stream's rather than a trajectory's: it has the first pinned column no trajectory has, and not
    the trajectory's fulcrum kind."""
    return _OWN_PINNED[0] in names and name_of("kind") not in names
