"""The planned trajectory: named arrays with units, its summary and the task it came from.

Rows are fulcrums in path order. The CSV starts with exactly these columns::

    index,kind,segment,t_s,x_m,y_m,z_m,phi_deg,theta_deg,psi_deg,
    link1_deg,...,link5_deg,act1_deg,...,act5_deg

``index`` numbers every fulcrum from 1 in one sequence, as the paper numbers them (its
fulcrums 377 and 900); ``kind`` is MFP, AFP or AIFP; ``segment`` counts from 0 (an MFP
belongs to the segment it starts; the last one to the last segment). Further columns follow:
see :data:`EXTRA_COLUMNS`. Every column is declared once, in
:mod:`irb6_plan.trajectory_columns`; :meth:`Trajectory.columns` and the reader follow it.

This module is the record alone: its summary's records live in :mod:`irb6_plan.summary`, how
the summary is built and printed in :mod:`irb6_plan.report`, its file formats (writing,
reading: :func:`irb6_plan.trajectory_io.write_trajectory`,
:func:`irb6_plan.trajectory_io.read_trajectory`) in :mod:`irb6_plan.trajectory_io`. Whoever
builds a record gives it every field (the controller's arrays too:
:func:`irb6_plan.actuators.controller_arrays`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .summary import Summary
from .task import Task
from .trajectory_columns import COLUMNS, CONTROLLER_COLUMNS, EXTRA_COLUMNS, file_columns, off_path

__all__ = ["COLUMNS", "CONTROLLER_COLUMNS", "EXTRA_COLUMNS", "Trajectory"]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A PLAN2 trajectory: one row per fulcrum, arrays named with their units.

    Shapes: (n,) for scalars, (n, 3) for ``position_m`` and ``euler_rad`` (Φ, Θ, Ψ),
    (n, 5) for ``link_rad`` (Θ'1..Θ'5) and ``actuator_rad`` (Θa1..Θa5, each motor's travel from
    the home pose [rad of motor shaft]). For an arm whose controller counts motors from the
    encoder index (the IRp-6), ``motor_rad`` (n, 5) holds the controller's motor positions
    [rad of motor shaft, synchro position + Θa: what its motor limits bound] and
    ``controller_joint_rad`` (n, 5) its relative joints q [rad], q = (Θ'1, Θ'2, Θ'3 − Θ'2 − 90°,
    Θ'4 − Θ'3, Θ'5) (docs/model.md "IRp-6 variant"); both are None for the IRb-6. In the CSV they are the
    columns ``motor1_rad..motor5_rad`` and ``joint1_rad..joint5_rad``.
    """

    task: Task
    summary: Summary
    kind: np.ndarray
    segment: np.ndarray
    t_s: np.ndarray
    position_m: np.ndarray
    euler_rad: np.ndarray
    link_rad: np.ndarray
    actuator_rad: np.ndarray
    corrected: np.ndarray
    ideal_m: np.ndarray
    correction_m: np.ndarray
    turned_rad: np.ndarray
    path_distance_m: np.ndarray
    tube_distance_m: np.ndarray
    orientation_error_rad: np.ndarray
    states: np.ndarray
    pinocchio_position_error_m: np.ndarray
    pinocchio_orientation_error_rad: np.ndarray
    sigma_min: np.ndarray
    clearance_m: np.ndarray | None = None
    """Smallest distance [m] of any moving link or the tool to any obstacle (NaN: no obstacles)."""
    motor_rad: np.ndarray | None = None
    """(n, 5) the controller's motor positions [rad from the encoder index]; None for a robot
    without synchro positions (the IRb-6); given by whoever builds the record
    (:func:`irb6_plan.actuators.controller_arrays`, or a file's columns)."""
    controller_joint_rad: np.ndarray | None = None
    """(n, 5) the controller's relative joints q [rad] (with ``motor_rad``)."""
    file_deg: dict[str, np.ndarray] | None = field(default=None, repr=False)
    """The degree columns as a file gave them (:func:`~irb6_plan.trajectory_io.read_trajectory`
    passes them; None for a
    planned trajectory): written again instead of the radians converted back, wherever the
    radians are still those of the file's degrees (checked at each write, so a trajectory built
    from this one with other radians writes its own), so that a read trajectory is written byte
    for byte as it was."""
    index: np.ndarray = field(init=False)
    off_path: np.ndarray = field(init=False)
    """(n,) True where the fulcrum lies farther than DP/2 from the ideal path
    (:func:`~irb6_plan.trajectory_columns.off_path`)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", np.arange(1, len(self.kind) + 1))
        object.__setattr__(self, "off_path", off_path(self.path_distance_m, self.task.generation.dp_m))
        if self.clearance_m is None:
            object.__setattr__(self, "clearance_m", np.full(len(self.kind), np.nan))
        has_controller = self.task.robot.synchro_rad is not None
        if (self.motor_rad is not None, self.controller_joint_rad is not None) != (has_controller,) * 2:
            raise ValueError(f"a trajectory of the {self.task.robot.name} is built with "
                             f"{'its' if has_controller else 'no'} controller's arrays (motor_rad, "
                             "controller_joint_rad: irb6_plan.actuators.controller_arrays)")

    def __len__(self) -> int:
        return len(self.kind)

    def __repr__(self) -> str:
        c = self.summary.counts
        span = f"{self.t_s[0]:.6g}..{self.t_s[-1]:.6g} s" if len(self) else "empty"
        return (f"Trajectory({self.task.source!r}, {len(self)} fulcrums: MFP {c.MFP}, AFP {c.AFP}, AIFP {c.AIFP}; "
                f"t = {span}; {int(np.sum(self.corrected))} corrected)")

    def _file_degrees(self, name: str, rad: np.ndarray) -> np.ndarray | None:
        """Degree column ``name`` as its file gave it, if read and ``rad`` is still its value, else None."""
        kept = self.file_deg.get(name) if self.file_deg else None
        if kept is not None and kept.shape == rad.shape and np.array_equal(np.deg2rad(kept), rad, equal_nan=True):
            return kept
        return None

    def columns(self) -> dict[str, np.ndarray]:
        """The table in file units (degrees), column name -> array, in the files' order
        (:data:`irb6_plan.trajectory_columns.TRAJECTORY_COLUMNS`; the controller's columns only
        where :attr:`motor_rad` is not None)."""
        return file_columns(self, self._file_degrees)
