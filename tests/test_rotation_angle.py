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


def test_cos_sin_equals_numpy():
    from irb6_plan.rotations import cos_sin

    t = np.concatenate([np.random.default_rng(3).uniform(-20, 20, 100000),
                        [0.0, np.pi, -np.pi, np.pi / 2, -np.pi / 2, 1e-300, 3 * np.pi, 1e6]])
    c, s = cos_sin(t)
    assert np.abs(c - np.cos(t)).max() < 5e-16
    assert np.abs(s - np.sin(t)).max() < 5e-16
