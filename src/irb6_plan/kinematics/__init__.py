"""Analytic kinematics of the IRb-6 in link natural coordinates Θ'1..Θ'5 (docs/model.md).

Forward kinematics, the one-step closed-form inverse with every alternative solution, the
constraint equation of the 5-DOF arm (general tool offset l6), its closed-form projection,
the geometric Jacobian and the singular states. Batched over leading dimensions; radians
[rad] and metres [m] throughout.

Forward kinematics (s_i = sin Θ'i, c_i = cos Θ'i)::

    r  = l2 c2 + l3 c3 + λ5 c4
    p5 = (c1 r, s1 r, l1 − l2 s2 − l3 s3 − λ5 s4)
    R5 = Rz(Θ'1) · Ry(90° + Θ'4) · Rz(Θ'5)
    O6 = p5 + R5 · (l6, 0, λ6)

The tool frame has the axes of R5 (its z axis is the roll axis) and its origin at O6.

The package's modules: :mod:`.forward` (the tool and forward kinematics), :mod:`.constraint`
(the constraint equation and the rigid-transform check), :mod:`.inverse` (the closed-form
inverse), :mod:`.singular` (singular states and the Jacobian), :mod:`.nearest` (the nearest
admissible pose, PLAN2's corrections) and :mod:`.arrays` (shape checks and chunking).
Everything public is re-exported here.
"""

from .arrays import PARALLEL_MIN
from .constraint import (
    CONSTRAINT_TOL_M,
    ROTATION_TOL,
    constraint_residual,
    nearest_constraint_pose,
    project_to_constraint,
    rotation_error,
    solve_phi_for_constraint,
)
from .forward import (
    Tool,
    controller_frame,
    controller_tool,
    flange_position_and_rotation,
    forward_kinematics,
    from_controller_frame,
)
from .inverse import LIMIT_TOL_RAD, IKResult, inverse_kinematics, inverse_kinematics_batch
from .nearest import (
    NEAR_TIE_M,
    NEAREST_ITERATIONS,
    ORIENTATION_WEIGHT_M,
    TURN_TIE_RAD,
    clamp_into_limits,
    nearest_admissible,
    nearest_admissible_pose,
    nearest_by_distance_then_turn,
)
from .singular import SingularState, jacobian, singular_states

__all__ = [
    "CONSTRAINT_TOL_M",
    "IKResult",
    "LIMIT_TOL_RAD",
    "NEAR_TIE_M",
    "NEAREST_ITERATIONS",
    "ORIENTATION_WEIGHT_M",
    "PARALLEL_MIN",
    "ROTATION_TOL",
    "SingularState",
    "TURN_TIE_RAD",
    "Tool",
    "clamp_into_limits",
    "constraint_residual",
    "controller_frame",
    "controller_tool",
    "flange_position_and_rotation",
    "forward_kinematics",
    "from_controller_frame",
    "inverse_kinematics",
    "inverse_kinematics_batch",
    "jacobian",
    "nearest_admissible",
    "nearest_admissible_pose",
    "nearest_by_distance_then_turn",
    "nearest_constraint_pose",
    "project_to_constraint",
    "rotation_error",
    "singular_states",
    "solve_phi_for_constraint",
]
