"""The package's exceptions: one base, subclasses that keep the offending values."""

from __future__ import annotations

__all__ = [
    "CollisionError",
    "ConstraintError",
    "CorrectionError",
    "FulcrumBoundError",
    "KinematicsInputError",
    "PlanError",
    "ServoError",
    "SingularStateError",
    "TaskError",
    "TubeError",
    "UnreachableError",
]


class PlanError(Exception):
    """Base class of every error irb6_plan raises on purpose."""


class KinematicsInputError(PlanError, ValueError):
    """An array handed to a kinematics function has the wrong shape or non-finite values."""


class UnreachableError(PlanError):
    """A pose lies outside the working space (reach or joint limits).

    ``nearest`` holds the nearest admissible pose found (a 4x4 matrix) when one is known.
    """

    def __init__(self, message: str, *, nearest=None, where: str = "") -> None:
        super().__init__(message)
        self.nearest = nearest
        self.where = where


class ConstraintError(PlanError):
    """A pose violates the 5-DOF constraint equation beyond the tolerance.

    ``residual_m`` is the constraint residual [m]; ``nearest`` the nearest pose (4x4) that
    satisfies the constraint, found by turning the orientation about the column axis.
    """

    def __init__(self, message: str, *, residual_m: float, nearest=None, where: str = "") -> None:
        super().__init__(message)
        self.residual_m = residual_m
        self.nearest = nearest
        self.where = where


class SingularStateError(PlanError):
    """A singular state was met and the policy is "error" (or the user gave up)."""

    def __init__(self, message: str, *, where: str = "", alternatives=None) -> None:
        super().__init__(message)
        self.where = where
        self.alternatives = alternatives


class TaskError(PlanError):
    """A task file (or dialog answer) is malformed: names the file, the key and the value."""

    def __init__(self, message: str, *, file: str = "", key: str = "", value: object = None):
        self.file = file
        self.key = key
        self.value = value
        where = f"{file}: " if file else ""
        keypart = f"key '{key}'" if key else ""
        valpart = f" = {value!r}" if value is not None else ""
        prefix = f"{where}{keypart}{valpart}: " if (keypart or valpart) else where
        super().__init__(f"{prefix}{message}")


class FulcrumBoundError(PlanError):
    """Planning would produce more fulcrums than the stated bound ``max_fulcrums``."""


class TubeError(PlanError):
    """The motion between two fulcrums cannot be kept inside the tube of diameter DP."""


class CorrectionError(PlanError):
    """No continuous working-space correction exists, or the largest one exceeds
    ``generation.max_correction``: the task is infeasible as given."""


class ServoError(PlanError):
    """No certified setpoint stream: the smoothed path leaves the tube or the joint limits however
    it is refined, TOPP-RA finds no time law, or the period asks for too many setpoints."""


class CollisionError(PlanError):
    """A fulcrum, or the motion between two fulcrums, comes closer to an obstacle (or the tool
    to the arm) than ``generation.clearance``: outside the working space. ``violations`` lists
    each one found (rows, time [s], the pair, the distance [m])."""

    def __init__(self, message: str, *, violations=()) -> None:
        super().__init__(message)
        self.violations = list(violations)
