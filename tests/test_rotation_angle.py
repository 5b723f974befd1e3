"""rotation_angle against hand values, including the small and half-turn ends."""

import math

import numpy as np
import pytest

from irb6_plan.rotations import rot_y, rot_z, rotation_angle


@pytest.mark.parametrize("angle", [0.3, 1e-12, math.pi - 1e-9, 2.0])
def test_rotation_angle_hand_values(angle):
    assert rotation_angle(np.eye(3), rot_z(angle)) == pytest.approx(angle, rel=1e-9, abs=1e-15)
    r = rot_y(0.7)
    assert rotation_angle(r, r @ rot_z(angle)) == pytest.approx(angle, rel=1e-6)
