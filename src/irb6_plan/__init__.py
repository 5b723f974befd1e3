"""irb6_plan: PLAN2 reference trajectories for the ASEA IRb-6 / IRp-6, checked by Pinocchio.

The names below load on first use (PEP 562), so that ``import irb6_plan`` (and the command
line's start-up, before its signal handlers are in place) imports no numpy.
"""

from ._version import __version__
from .errors import (
    STOP_SIGNAL_NAMES,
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


def _command_line() -> bool:
    """Whether this process is the command line (``irb6-plan``, ``python -m irb6_plan``,
    ``python -m irb6_plan.cli``), not a program or a test that imports the package."""
    import os  # here, not at the top: no name of the package (as in __getattr__)
    import sys  # here, not at the top: no name of the package (as in __getattr__)

    argv = list(getattr(sys, "orig_argv", sys.argv))
    return os.path.basename(sys.argv[0] if sys.argv else "") == "irb6-plan" or any(
        a == "-m" and i + 1 < len(argv) and argv[i + 1] in ("irb6_plan", "irb6_plan.cli") for i, a in enumerate(argv))


COMMAND_LINE = _command_line()
"""This process is the command line (it may then hold back the termination signals at its end:
:func:`irb6_plan.cli.main`); an importing program's signals are never touched."""


def _start_up_guard() -> None:
    """When this import is the command line starting, a termination signal before
    :func:`irb6_plan.cli.main` takes over ends the process at once with the one-line message
    and status 130 (nothing has been written yet), not with a KeyboardInterrupt traceback from
    the middle of an import."""
    import os  # here, not at the top: no name of the package (as in __getattr__)
    import signal  # here, not at the top: no name of the package (as in __getattr__)

    if not COMMAND_LINE:
        return

    def stop(signum, frame):  # pragma: no cover - exercised by a subprocess test
        os.write(2, b"irb6-plan: error: interrupted; no output file was written\n")
        os._exit(130)

    for name in STOP_SIGNAL_NAMES:
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, stop)


_start_up_guard()

_LAZY = {
    "from_actuators": "actuators", "to_actuators": "actuators", "controller_joints": "actuators",
    "motor_limit_check": "actuators", "motor_positions": "actuators", "checked": "diagnose",
    "controller_frame": "kinematics", "controller_tool": "kinematics", "from_controller_frame": "kinematics",
    "IKResult": "kinematics", "SingularState": "kinematics", "Tool": "kinematics",
    "constraint_residual": "kinematics", "forward_kinematics": "kinematics", "inverse_kinematics": "kinematics",
    "inverse_kinematics_batch": "kinematics", "jacobian": "kinematics", "nearest_admissible": "kinematics",
    "nearest_admissible_pose": "kinematics", "project_to_constraint": "kinematics",
    "singular_states": "kinematics", "solve_phi_for_constraint": "kinematics",
    "LIMITS": "params", "JointLimits": "params", "IRB6": "params", "IRP6P": "params", "Robot": "params",
    "plan": "plan2", "Task": "task", "load_task": "task_io", "Trajectory": "trajectory",
    "euler_zyz_to_matrix": "rotations", "local_frame": "rotations", "matrix_to_euler_zyz": "rotations",
    "wrap_angle": "rotations",
}


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module  # here, so that it is no name of the package

        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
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
    "FulcrumBoundError",
    "IKResult",
    "IRB6",
    "IRP6P",
    "JointLimits",
    "KinematicsInputError",
    "LIMITS",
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
    "project_to_constraint",
    "singular_states",
    "solve_phi_for_constraint",
    "to_actuators",
    "wrap_angle",
]
