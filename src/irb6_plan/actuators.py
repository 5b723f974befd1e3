"""Link natural coordinates Θ'1..Θ'5 <-> actuator natural coordinates Θa1..Θa5 (docs/model.md).

Θa are degrees of motor shaft, zero at the home pose; the API takes and returns radians of
motor shaft [rad] like every other angle here (the CLI and files print degrees).

    Θa1 = k1·Θ'1                               (harmonic drive, k1 = −158)
    Θa2 = (2π / lead)·(L2(Θ'2) − L2(−90°))     (ball screw, lead 5 mm)
    Θa3 = (2π / lead)·(L3(Θ'3) − L3(0))
    Θa4 = k4·Θ'4                               (k4 = −128)
    Θa5 = k4·(k5·Θ'5 + Θ'4)                    (k5 = 19/32: the roll drive passes the tilt gear)
"""

from __future__ import annotations

import numpy as np

from . import params
from .kinematics.arrays import as_array

__all__ = ["from_actuators", "to_actuators"]


def _check(x, name: str) -> np.ndarray:
    return as_array(x, (5,), name)


def to_actuators(theta) -> np.ndarray:
    """Actuator coordinates Θa (..., 5) [rad of motor] from link coordinates Θ' (..., 5) [rad]."""
    t = _check(theta, "theta")
    out = np.empty_like(t)
    out[..., 0] = params.K1 * t[..., 0]
    for i in (2, 3):
        drive = params.ACTUATOR_SCREW[i]
        travel_mm = drive.length_mm(t[..., i - 1]) - drive.home_length_mm
        out[..., i - 1] = np.deg2rad(drive.deg_per_mm * travel_mm)
    out[..., 3] = params.K4 * t[..., 3]
    out[..., 4] = params.K4 * (params.K5 * t[..., 4] + t[..., 3])
    return out


def _screw_inverse(drive: params.ScrewDrive, theta_a: np.ndarray) -> np.ndarray:
    """Link angle [rad] of a screw drive from its motor angle [rad].

    L² = a + b cos θ + c sin θ = a + √(b² + c²)·cos(θ − γ), γ = atan2(c, b). Inside the
    IRb-6's limits θ − γ lies in (−π, 0), where L is monotonic, so θ = γ − acos(·).
    """
    length = drive.home_length_mm + np.rad2deg(theta_a) / drive.deg_per_mm
    amp = np.hypot(drive.b_mm2, drive.c_mm2)
    gamma = np.arctan2(drive.c_mm2, drive.b_mm2)
    cosv = (length * length - drive.a_mm2) / amp
    return gamma - np.arccos(np.clip(cosv, -1.0, 1.0))


def from_actuators(theta_a) -> np.ndarray:
    """Link coordinates Θ' (..., 5) [rad] from actuator coordinates Θa (..., 5) [rad of motor].

    The inverse of :func:`to_actuators` on the working space (the screw drives are monotonic
    there; outside it the screw formula picks the branch that contains the working space).
    """
    ta = _check(theta_a, "theta_a")
    out = np.empty_like(ta)
    out[..., 0] = ta[..., 0] / params.K1
    out[..., 1] = _screw_inverse(params.ACTUATOR_SCREW[2], ta[..., 1])
    out[..., 2] = _screw_inverse(params.ACTUATOR_SCREW[3], ta[..., 2])
    out[..., 3] = ta[..., 3] / params.K4
    out[..., 4] = (ta[..., 4] / params.K4 - out[..., 3]) / params.K5
    return out
