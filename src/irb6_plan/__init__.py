"""irb6_plan: PLAN2 reference trajectories for the ASEA IRb-6 / IRp-6, checked by Pinocchio.

The names below load on first use (PEP 562), so that ``import irb6_plan`` (and the command
line's start-up, :mod:`irb6_plan.__main__`) imports no numpy. Importing the package changes
nothing in the process (no signal handler, no warning filter).
"""

import importlib as _importlib  # private: no name of the package's API

from ._version import __version__
from .errors import (
    CollisionError,
    ConstraintError,
    CorrectionError,
    FulcrumBoundError,
    KinematicsInputError,
    PlanError,
    ServoError,
    SingularStateError,
    TaskError,
    TubeError,
    UnreachableError,
)

_LAZY = {
    "from_actuators": "actuators", "to_actuators": "actuators", "controller_joints": "actuators",
    "motor_limit_check": "actuators", "motor_positions": "actuators", "checked": "diagnose",
    "controller_frame": "kinematics", "controller_tool": "kinematics", "from_controller_frame": "kinematics",
    "IKResult": "kinematics", "IKReason": "kinematics", "SingularState": "kinematics", "Tool": "kinematics",
    "FLANGE": "kinematics",
    "constraint_residual": "kinematics", "forward_kinematics": "kinematics", "inverse_kinematics": "kinematics",
    "inverse_kinematics_batch": "kinematics", "jacobian": "kinematics", "nearest_admissible": "kinematics",
    "nearest_admissible_pose": "kinematics", "project_to_constraint": "kinematics",
    "singular_states": "kinematics", "solve_phi_for_constraint": "kinematics",
    "JointLimits": "params", "IRB6": "params", "IRP6P": "params", "Robot": "params",
    "plan": "plan2", "Task": "task", "load_task": "task_io", "Trajectory": "trajectory",
    "read_trajectory": "trajectory_io", "trajectory_csv_text": "trajectory_io", "trajectory_json_text": "trajectory_io",
    "trajectory_meta": "trajectory_io", "write_trajectory": "trajectory_io", "write_task": "trajectory_io",
    "euler_zyz_to_matrix": "rotations", "local_frame": "rotations", "matrix_to_euler_zyz": "rotations",
    "wrap_angle": "rotations", "pose_from_xyz_euler": "rotations", "pose_from_xyz_euler_deg": "rotations",
}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(_importlib.import_module(f".{_LAZY[name]}", __name__), name)
    else:
        raise AttributeError(f"module 'irb6_plan' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "CollisionError",
    "ConstraintError",
    "CorrectionError",
    "FLANGE",
    "FulcrumBoundError",
    "IKReason",
    "IKResult",
    "IRB6",
    "IRP6P",
    "JointLimits",
    "KinematicsInputError",
    "PlanError",
    "Robot",
    "ServoError",
    "SingularState",
    "SingularStateError",
    "Task",
    "TaskError",
    "Tool",
    "Trajectory",
    "TubeError",
    "UnreachableError",
    "__version__",
    "constraint_residual",
    "controller_frame",
    "controller_joints",
    "controller_tool",
    "euler_zyz_to_matrix",
    "forward_kinematics",
    "from_actuators",
    "from_controller_frame",
    "inverse_kinematics",
    "inverse_kinematics_batch",
    "jacobian",
    "load_task",
    "local_frame",
    "matrix_to_euler_zyz",
    "motor_limit_check",
    "motor_positions",
    "nearest_admissible",
    "nearest_admissible_pose",
    "plan",
    "pose_from_xyz_euler",
    "pose_from_xyz_euler_deg",
    "project_to_constraint",
    "read_trajectory",
    "singular_states",
    "solve_phi_for_constraint",
    "to_actuators",
    "trajectory_csv_text",
    "trajectory_json_text",
    "trajectory_meta",
    "wrap_angle",
    "write_task",
    "write_trajectory",
]
