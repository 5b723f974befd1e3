"""Link <-> actuator natural coordinates against hand values of docs/model.md's formulas."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from irb6_plan import IRB6, KinematicsInputError, from_actuators, to_actuators


def deg(x):
    return np.rad2deg(x)


def test_home_is_zero():
    assert deg(to_actuators(np.deg2rad([0, -90, 0, 0, 0]))) == pytest.approx(np.zeros(5), abs=1e-12)


def test_hand_values():
    th = np.deg2rad([10.0, -50.0, 40.0, 10.0, 32.0])
    got = deg(to_actuators(th))
    c, s = math.cos, math.sin
    r = math.radians
    L2 = math.sqrt(77895.25 + 60902.55 * c(r(-50)) + 29346.68 * s(r(-50)))
    L3 = math.sqrt(77895.25 - 44100 * c(r(40)) + 51240 * s(r(40)))
    expected = [
        -158 * 10.0,
        72.0 * (L2 - 220.3374),
        72.0 * (L3 - 183.8348),
        -128 * 10.0,
        -128 * (19 / 32 * 32.0 + 10.0),  # = -3712°: the roll drive is dragged by the tilt
    ]
    assert got[[0, 3, 4]] == pytest.approx([expected[0], expected[3], expected[4]], abs=1e-9)
    # The 4-decimal home lengths of docs/model.md limit this comparison to 72 · 5e-5 mm.
    assert got[1] == pytest.approx(expected[1], abs=72 * 5e-5)
    assert got[2] == pytest.approx(expected[2], abs=72 * 5e-5)
    assert got[4] == pytest.approx(-3712.0)


@given(st.tuples(*[st.floats(float(lo), float(hi))
                   for lo, hi in zip(IRB6.limits.lower, IRB6.limits.upper, strict=True)]))
def test_round_trip_to_1e_9_deg(theta):
    th = np.array(theta)
    back = from_actuators(to_actuators(th))
    assert np.abs(deg(back - th)).max() < 1e-9


def test_round_trip_batched_at_the_limits():
    corners = np.array(np.meshgrid(*zip(IRB6.limits.lower, IRB6.limits.upper, strict=True))).reshape(5, -1).T
    back = from_actuators(to_actuators(corners))
    assert np.abs(deg(back - corners)).max() < 1e-9


def test_errors():
    with pytest.raises(KinematicsInputError, match=r"theta must have shape \(\.\.\., 5\)"):
        to_actuators(np.zeros(3))
    with pytest.raises(KinematicsInputError, match="theta_a must be finite"):
        from_actuators(np.array([0, 0, 0, 0, np.nan]))


def test_screw_rates_match_five_point_differences(rng):
    """On a straight motion Θa(t) = Θa0 + t (unit speed on every motor, no acceleration) the
    screw axes' dΘ'/dt and d²Θ'/dt² are the transmission's own first and second derivatives:
    against five-point differences of from_actuators (step 0.2 rad of motor: truncation and
    rounding both below 1e-9 of the largest value, 1e-7 for the second derivative)."""
    from irb6_plan.actuators import link_derivatives

    lo, hi = IRB6.limits.lower_array, IRB6.limits.upper_array
    q0 = to_actuators(lo + (hi - lo) * rng.uniform(0.05, 0.95, (200, 5)))
    h, one = 0.2, np.ones(5)
    f = [from_actuators(q0 + k * h * one) for k in (-2, -1, 0, 1, 2)]
    d1 = (f[0] - 8 * f[1] + 8 * f[3] - f[4]) / (12 * h)
    d2 = (-f[0] + 16 * f[1] - 30 * f[2] + 16 * f[3] - f[4]) / (12 * h * h)
    _, lv, la = link_derivatives(q0, np.broadcast_to(one, q0.shape), np.zeros_like(q0))
    screws = slice(1, 3)
    assert np.abs(lv - d1)[:, screws].max() <= 1e-9 * np.abs(lv[:, screws]).max()
    assert np.abs(la - d2)[:, screws].max() <= 1e-7 * np.abs(la[:, screws]).max()
