"""irb6_plan: PLAN2 reference trajectories for the ASEA IRb-6 / IRp-6, checked by Pinocchio."""

from importlib.metadata import PackageNotFoundError, version

from .actuators import from_actuators, to_actuators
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
from .kinematics import (
    IKResult,
    SingularState,
    Tool,
    constraint_residual,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_batch,
    jacobian,
    nearest_admissible,
    nearest_admissible_pose,
    project_to_constraint,
    singular_states,
    solve_phi_for_constraint,
)
from .params import LIMITS, JointLimits
from .plan2 import plan
from .rotations import euler_zyz_to_matrix, local_frame, matrix_to_euler_zyz, wrap_angle
from .task import Task, load_task
from .trajectory import Trajectory

try:
    __version__ = version("irb6_plan")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = [
    "CollisionError",
    "ConstraintError",
    "CorrectionError",
    "FulcrumBoundError",
    "IKResult",
    "JointLimits",
    "KinematicsInputError",
    "LIMITS",
    "PlanError",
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
    "euler_zyz_to_matrix",
    "forward_kinematics",
    "from_actuators",
    "inverse_kinematics",
    "inverse_kinematics_batch",
    "jacobian",
    "load_task",
    "local_frame",
    "matrix_to_euler_zyz",
    "nearest_admissible",
    "nearest_admissible_pose",
    "plan",
    "project_to_constraint",
    "singular_states",
    "solve_phi_for_constraint",
    "to_actuators",
    "wrap_angle",
]
