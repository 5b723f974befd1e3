"""``irb6-plan demo``: the home pose, an IK round trip, the actuators and Pinocchio's check."""

from __future__ import annotations

import numpy as np

from ..actuators import controller_joints, motor_positions, to_actuators
from ..kinematics import forward_kinematics, inverse_kinematics
from ..pinocchio_model import IRb6Pinocchio
from .common import robot_option


def run(args) -> int:
    _, robot = robot_option(args.robot)
    home = robot.home_rad
    T = forward_kinematics(home, robot=robot)
    print(f"robot: {robot.name} ({robot.title})")
    print("home pose Θ' =", robot.home_deg, "deg")
    print("flange position [m]:", np.round(T[:3, 3], 9), " roll axis:", np.round(T[:3, 2], 9))
    th = np.deg2rad([30.0, -70.0, 15.0, -40.0, 100.0])
    ik = inverse_kinematics(forward_kinematics(th, robot=robot), robot=robot)
    print("IK round trip of Θ' = [30, -70, 15, -40, 100] deg ->", np.round(np.rad2deg(ik.theta), 9),
          f"(valid: {bool(ik.valid)}, {int(ik.n_valid)} admissible solution(s))")
    print("actuators Θa [deg]:", np.round(np.rad2deg(to_actuators(th, robot=robot)), 6))
    if robot.synchro_rad is not None:
        print("controller motors [rad from the encoder index]:", np.round(motor_positions(th, robot=robot), 6))
        print("controller joints q [rad]:", np.round(controller_joints(th, robot=robot), 9))
    v = IRb6Pinocchio(robot=robot).verify(th, forward_kinematics(th, robot=robot))
    print(f"Pinocchio check: {v.max_position_error_m:.1e} m, {v.max_orientation_error_rad:.1e} rad")
    return 0
