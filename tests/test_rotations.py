"""ZYZ Euler angles, wrapping and the local frames of Figure 1."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from irb6_plan.rotations import (
    euler_zyz_to_matrix,
    local_frame,
    matrix_to_euler_zyz,
    rot_y,
    rot_z,
    wrap_angle,
    wrap_to_window,
)

angle = st.floats(-10.0, 10.0, allow_nan=False)


def test_euler_hand_values():
    # Rz(90°): x -> y.
    R = euler_zyz_to_matrix(np.deg2rad([90.0, 0.0, 0.0]))
    assert R @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-15)
    # Ry(90°): z -> x (the home roll axis).
    R = euler_zyz_to_matrix(np.deg2rad([0.0, 90.0, 0.0]))
    assert R[:, 2] == pytest.approx([1, 0, 0], abs=1e-15)
    # Composition order Rz(Φ) Ry(Θ) Rz(Ψ).
    e = np.deg2rad([30.0, 40.0, 50.0])
    assert euler_zyz_to_matrix(e) == pytest.approx(rot_z(e[0]) @ rot_y(e[1]) @ rot_z(e[2]))


def test_theta_359_is_minus_1():
    a = euler_zyz_to_matrix(np.deg2rad([135.0, 359.0, 0.0]))
    b = euler_zyz_to_matrix(np.deg2rad([135.0, -1.0, 0.0]))
    assert a == pytest.approx(b, abs=1e-14)
    # With a reference near 359°, the extraction stays on that side.
    e = matrix_to_euler_zyz(a, reference=np.deg2rad([135.0, 359.0, 0.0]))
    assert np.rad2deg(e) == pytest.approx([135.0, 359.0, 0.0], abs=1e-9)


@given(angle, st.floats(0.01, math.pi - 0.01), angle)
def test_euler_round_trip(phi, theta, psi):
    R = euler_zyz_to_matrix(np.array([phi, theta, psi]))
    e = matrix_to_euler_zyz(R)
    assert 0 <= e[1] <= math.pi
    assert euler_zyz_to_matrix(e) == pytest.approx(R, abs=1e-12)
    assert wrap_angle(e[0] - phi) == pytest.approx(0, abs=1e-9)
    assert wrap_angle(e[2] - psi) == pytest.approx(0, abs=1e-9)


@given(angle, angle, angle, angle, angle, angle)
def test_euler_with_reference_reproduces_rotation(phi, theta, psi, r1, r2, r3):
    R = euler_zyz_to_matrix(np.array([phi, theta, psi]))
    ref = np.array([r1, r2, r3])
    e = matrix_to_euler_zyz(R, reference=ref)
    assert euler_zyz_to_matrix(e) == pytest.approx(R, abs=1e-9)
    assert np.all(np.abs(e - ref) <= math.pi + 1e-12)


@pytest.mark.parametrize("theta", [0.0, math.pi])
def test_euler_degenerate_keeps_reference_phi(theta):
    R = euler_zyz_to_matrix(np.array([0.7, theta, -0.2]))
    e = matrix_to_euler_zyz(R, reference=np.array([0.3, theta, 0.0]))
    assert e[0] == pytest.approx(0.3)
    assert euler_zyz_to_matrix(e) == pytest.approx(R, abs=1e-12)


def test_wrapping():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert np.rad2deg(wrap_angle(np.deg2rad(359.0))) == pytest.approx(-1.0)
    w = wrap_to_window(np.deg2rad([-91.0, 271.0, 0.0]), math.radians(-90))
    assert np.rad2deg(w) == pytest.approx([269.0, -89.0, 0.0])


def test_local_frames_of_figure_1():
    p = np.array([-0.6, 0.6, 1.0])
    assert local_frame(p, "cartesian") == pytest.approx(np.eye(3))
    cyl = local_frame(p, "cylindrical")
    assert cyl[:, 0] == pytest.approx([-math.sqrt(0.5), math.sqrt(0.5), 0])  # radial out
    assert cyl[:, 2] == pytest.approx([0, 0, 1])
    sph = local_frame(p, "spherical")
    assert sph[:, 2] == pytest.approx(p / np.linalg.norm(p))  # z along the position vector
    with pytest.raises(ValueError, match="valid: 'cartesian'"):
        local_frame(p, "polar")
