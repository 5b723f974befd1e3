"""Fixes after a second new user's trial of the IRp-6 variant: the Θ'5 twins in corrections, the
Python way to choose the arm, and IKResult.checked()'s reasons. Expected values come from
MRROC++'s constants (github.com/ptroja/mrrocpp, commit 88872f46, kinematic_model_irp6p_with_wrist.cc:
k4 = −128, motor 5's synchro position 314.665 rad (kinematic_model_irp6p_5dof.cc:42) and its
limits [−80, 490] rad (ww.cc:230–242)) and the roll ratio k5 = 0.6 of ``IRP6P``, computed here
from the link coordinates and not by the package's own motor functions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import irb6_plan

ROOT = Path(__file__).resolve().parents[1]
K4, K5, SYNCHRO5, LOW5, HIGH5 = -128.0, 0.6, 314.665, -80.0, 490.0


def motor5(theta):
    """Motor 5 [rad from the encoder index] of link coordinates (..., 5) [rad], by hand."""
    theta = np.asarray(theta)
    return SYNCHRO5 + K4 * (K5 * theta[..., 4] + theta[..., 3])


def correction_free(tmp_path, psi, window):
    text = (ROOT / "examples" / "correction_free.toml").read_text()
    text = text.replace("psi = 0.0", f"psi = {psi}").replace('singular = "nearest"',
                                                            f'singular = "nearest"\nwindow = "{window}"')
    path = tmp_path / f"corr_{psi}_{window}.toml"
    path.write_text('[robot]\nmodel = "irp6p"\n' + text)
    return path


def roll_fits_with(theta):
    """Whole-turn shifts k (−3..3) for which the continuous roll (Θ'5 unwrapped along the
    fulcrums, the same poses) plus k turns keeps motor 5 inside [−80, 490] rad everywhere: a
    brute force over Θ'5 + k·360° independent of the planner."""
    u = np.unwrap(theta[:, 4])
    out = []
    for k in range(-3, 4):
        shifted = theta.copy()
        shifted[:, 4] = u + 2 * math.pi * k
        m = motor5(shifted)
        if np.all((m >= LOW5) & (m <= HIGH5)):
            out.append(k)
    return out


@pytest.mark.parametrize("psi", [0.0, 10.0, -30.0])
def test_a_correction_that_runs_motor5_out_jumps_once_to_the_twin(tmp_path, psi):
    """The trial's cases: the correction along motor 2's lower limit turns the roll until motor 5
    reaches 490 rad. The default window policy (jump) plans: Θ'5 jumps by exactly one turn (the
    same pose) once, where the continuous roll from the first fulcrum leaves motor 5's range."""
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "jump")), alternatives=False)
    th = traj.link_rad
    m = motor5(th)
    assert np.all((m >= LOW5) & (m <= HIGH5))
    d5 = np.diff(th[:, 4])
    jumps = np.flatnonzero(np.abs(d5) > math.pi)
    assert len(jumps) == 1
    j = int(jumps[0])
    assert abs(abs(d5[j]) - 2 * math.pi) < math.radians(1.0)  # a whole turn, give or take the step
    assert np.max(np.abs(np.diff(th[:, :4], axis=0)[j])) < math.radians(1.0)  # the pose is continuous there
    assert HIGH5 - m[j] < 3.0  # motor 5 next to its upper limit just before
    # Independent: the roll kept continuous from the first fulcrum does not fit (shift 0), one a turn on does.
    assert 0 not in roll_fits_with(th)
    assert 1 in roll_fits_with(th)


@pytest.mark.parametrize("psi", [0.0, 10.0, -30.0])
def test_window_error_names_motor5_at_its_limit(tmp_path, psi):
    with pytest.raises(irb6_plan.PlanError) as err:
        irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "error")), alternatives=False)
    text = str(err.value)
    assert "motor 5 = 490.000 rad, at its upper motor position limit 490 rad" in text
    assert "generation.window = 'error'" in text
    assert "equally near" not in text


def test_window_stay_turns_the_roll_the_other_way_inside_motor5(tmp_path):
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, 0.0, "stay")), alternatives=False)
    th = traj.link_rad
    m = motor5(th)
    assert np.all((m >= LOW5) & (m <= HIGH5))
    assert not np.any(np.abs(np.diff(th[:, 4])) > math.pi)  # no jump
    assert abs(abs(th[-1, 4] - th[0, 4]) - 2 * math.pi) < math.radians(5.0)  # the roll turned a full circle


@pytest.mark.parametrize("psi", [30.0, 60.0])
def test_where_motor5_suffices_there_is_no_jump(tmp_path, psi):
    traj = irb6_plan.plan(irb6_plan.load_task(correction_free(tmp_path, psi, "error")), alternatives=False)
    th = traj.link_rad
    assert not np.any(np.abs(np.diff(th[:, 4])) > math.pi)
    assert 0 in roll_fits_with(th)
