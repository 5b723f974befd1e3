"""PLAN2's order of decisions (docs/plan2.md, "The order of the decisions"): the Θ'5 window
policy first, beside corrections too; then the correction; then continuity before nearness (a
correction continued from the neighbouring fulcrum's pose where the nearest pose flips the
tool over). Each case is a small task under tests/data/, planned through plan() or the CLI."""

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

from irb6_plan import LIMITS, CorrectionError, SingularStateError
from irb6_plan.plan2 import plan
from irb6_plan.task import load_task

DATA = Path(__file__).parent / "data"
STEP_RAD = math.radians(1.0)  # the planner's JUMP_RAD, stated here for the independent check


def _task(name: str, **generation):
    task = load_task(DATA / name)
    return replace(task, generation=replace(task.generation, **generation)) if generation else task


def _roll_steps_deg(link_rad: np.ndarray) -> np.ndarray:
    """|ΔΘ'5| [deg] between neighbouring rows, as planned (a window jump is about 360)."""
    return np.abs(np.diff(np.rad2deg(link_rad[:, 4])))


def _twin_steps_deg(link_rad: np.ndarray) -> np.ndarray:
    """The largest link change [deg] between neighbouring rows, Θ'5 modulo a turn."""
    d = np.diff(np.rad2deg(link_rad), axis=0)
    d[:, 4] = np.remainder(d[:, 4] + 180.0, 360.0) - 180.0
    return np.max(np.abs(d), axis=-1)


def _cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True, cwd=cwd)


def _tool_point(theta: np.ndarray, lambda6: float) -> np.ndarray:
    """The tool point (l6 = 0) written out from the model (docs/model.md), not the package's."""
    t1, t2, t3, t4 = theta[:4]
    k = 0.095 + lambda6
    r = 0.455 * np.cos(t2) + 0.67 * np.cos(t3) + k * np.cos(t4)
    return np.array([np.cos(t1) * r, np.sin(t1) * r, 0.7 - 0.455 * np.sin(t2) - 0.67 * np.sin(t3) - k * np.sin(t4)])


def _continued_distances(start: np.ndarray, ideal_m: np.ndarray, lambda6: float) -> np.ndarray:
    """An independent continuation: from ``start`` (Θ'1..Θ'4 [rad]), each ideal point in turn,
    the tool point's distance minimised locally (bounded least squares) from the previous
    point's link coordinates. Returns each point's distance [m]."""
    lo, hi = LIMITS.lower_array[:4], LIMITS.upper_array[:4]
    x, out = np.clip(start[:4], lo, hi), []
    for p in ideal_m:
        r = least_squares(lambda t, p=p: _tool_point(t, lambda6) - p, x, bounds=(lo, hi), xtol=1e-14, ftol=1e-14)
        x = r.x
        out.append(float(np.linalg.norm(_tool_point(x, lambda6) - p)))
    return np.array(out)


# ----------------------------------------------------------------------------- the window first


def test_stay_plans_the_psi_turn_on_a_reachable_line():
    """Ψ 0 -> -179 deg, the roll crossing the window's edge where three fulcrums are corrected by
    less than 1e-10 m: 'stay' rolls the other way round (refused before as 'no continuous
    correction ... Θ'5 = -90.000 deg and 269.999 deg')."""
    tr = plan(_task("psi_turn_stay_reachable.toml"), verify=False, alternatives=False)
    assert np.all(_roll_steps_deg(tr.link_rad) < 180.0), "the roll stays inside the window"
    lo, hi = np.rad2deg(LIMITS.lower[4]), np.rad2deg(LIMITS.upper[4])
    assert np.all((np.rad2deg(tr.link_rad[:, 4]) >= lo) & (np.rad2deg(tr.link_rad[:, 4]) <= hi))
    assert np.rad2deg(tr.link_rad[-1, 4] - tr.link_rad[0, 4]) > 90.0, "the roll turned the positive way"
    moved = np.linalg.norm(tr.position_m - tr.ideal_m, axis=-1)
    assert moved.max() < 1e-9, "every tool point is reached"
    (crossing,) = tr.summary.window_crossings
    assert crossing.chosen == "stay" and crossing.by == "policy stay"


def test_jump_and_error_decide_at_the_same_crossing(tmp_path):
    jump = plan(_task("psi_turn_stay_reachable.toml", window="jump"), verify=False, alternatives=False)
    (crossing,) = jump.summary.window_crossings
    assert crossing.chosen == "jump"
    wraps = np.flatnonzero(_roll_steps_deg(jump.link_rad) > 180.0)
    assert len(wraps) == 1 and _twin_steps_deg(jump.link_rad)[wraps[0]] <= 1.0, "one jump, of the roll alone"
    with pytest.raises(SingularStateError, match="would cross its window's edge") as e:
        plan(_task("psi_turn_stay_reachable.toml", window="error"), verify=False, alternatives=False)
    assert "no continuous correction" not in str(e.value)
