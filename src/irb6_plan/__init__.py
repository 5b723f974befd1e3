"""irb6_plan: PLAN2 reference trajectories for the ASEA IRb-6 / IRp-6, checked by Pinocchio.

The public names load on first use (PEP 562 module ``__getattr__``), so ``import irb6_plan``
and ``irb6-plan --help`` do not import numpy; ``from irb6_plan import forward_kinematics``
works as before.
"""

from typing import TYPE_CHECKING

from ._version import __version__

_EXPORTS = {
    "from_actuators": "actuators", "to_actuators": "actuators",
    "ConstraintError": "errors", "CorrectionError": "errors", "FulcrumBoundError": "errors",
    "KinematicsInputError": "errors", "PlanError": "errors", "ServoError": "errors",
    "SingularStateError": "errors", "TaskError": "errors", "TubeError": "errors",
    "UnreachableError": "errors",
    "IKResult": "kinematics", "SingularState": "kinematics", "Tool": "kinematics",
    "constraint_residual": "kinematics", "forward_kinematics": "kinematics",
    "inverse_kinematics": "kinematics", "inverse_kinematics_batch": "kinematics", "jacobian": "kinematics",
    "nearest_admissible": "kinematics", "nearest_admissible_pose": "kinematics",
    "project_to_constraint": "kinematics", "singular_states": "kinematics",
    "solve_phi_for_constraint": "kinematics",
    "LIMITS": "params", "JointLimits": "params",
    "euler_zyz_to_matrix": "rotations", "local_frame": "rotations", "matrix_to_euler_zyz": "rotations",
    "wrap_angle": "rotations",
}

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, eagerly
    from .actuators import from_actuators, to_actuators
    from .errors import (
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
    from .rotations import euler_zyz_to_matrix, local_frame, matrix_to_euler_zyz, wrap_angle


def __getattr__(name: str):
    """A public name (imported from its module on first use) or a submodule."""
    import importlib

    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
    elif not name.startswith("__"):
        try:
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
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
    "TaskError",
    "Tool",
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
    "local_frame",
    "matrix_to_euler_zyz",
    "nearest_admissible",
    "nearest_admissible_pose",
    "project_to_constraint",
    "singular_states",
    "solve_phi_for_constraint",
    "to_actuators",
    "wrap_angle",
]
