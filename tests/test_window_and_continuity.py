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
from helpers import brute_force_distance

from irb6_plan import IRB6, CorrectionError, SingularStateError
from irb6_plan.plan2 import plan
from irb6_plan.task_io import load_task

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


# ----------------------------------------------------------------------------- the window first


def test_stay_plans_the_psi_turn_on_a_reachable_line():
    """Ψ 0 -> -179 deg, the roll crossing the window's edge where three fulcrums are corrected by
    less than 1e-10 m: 'stay' rolls the other way round (refused before as 'no continuous
    correction ... Θ'5 = -90.000 deg and 269.999 deg')."""
    tr = plan(_task("psi_turn_stay_reachable.toml"), verify=False, alternatives=False)
    assert np.all(_roll_steps_deg(tr.link_rad) < 180.0), "the roll stays inside the window"
    lo, hi = np.rad2deg(IRB6.limits.lower[4]), np.rad2deg(IRB6.limits.upper[4])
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


def _beside_corrections_continuous(tr) -> None:
    """Every interval beside a corrected row changes the link coordinates by at most 1 deg
    (Θ'5 modulo a turn: a window jump is the roll alone)."""
    beside = tr.corrected[:-1].astype(bool) | tr.corrected[1:].astype(bool)
    assert _twin_steps_deg(tr.link_rad)[beside].max() <= math.degrees(STEP_RAD) + 1e-9


@pytest.mark.parametrize("window", ["jump", "stay"])
def test_near_the_column_axis_the_policy_decides_where_corrections_meet_the_edge(window):
    """The corrected roll meets the window's edge: 'jump' jumps there (once), 'stay' rolls the
    other way round (refused before under every policy as 'no continuous correction ...
    Θ'5 = -90.000 deg and 269.1 deg')."""
    tr = plan(_task("psi_turn_near_column_axis.toml", window=window), verify=False, alternatives=False)
    assert tr.corrected.sum() > 0
    _beside_corrections_continuous(tr)
    wraps = np.flatnonzero(_roll_steps_deg(tr.link_rad) > 180.0)
    assert len(wraps) == (1 if window == "jump" else 0)
    (crossing,) = tr.summary.window_crossings
    assert crossing.chosen == window
    # every tool point is at least as far from the ideal point as the robot can reach at all
    lam = tr.task.tool.lambda6
    k = int(np.argmax(np.linalg.norm(tr.position_m - tr.ideal_m, axis=-1)))
    assert np.linalg.norm(tr.position_m[k] - tr.ideal_m[k]) >= brute_force_distance(tr.ideal_m[k], lam, 6.0) - 1e-3


def test_near_the_column_axis_error_names_the_window(tmp_path):
    text = (DATA / "psi_turn_near_column_axis.toml").read_text().replace('window = "stay"', 'window = "error"')
    (tmp_path / "t.toml").write_text(text)
    r = _cli(["plan", "t.toml", "-o", "out.csv"], tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    msg = r.stderr.strip()
    assert len(msg.splitlines()) == 1 and "Traceback" not in msg
    assert "Θ'5 would cross its window's edge" in msg and "generation.window = 'error'" in msg
    assert "no continuous correction" not in msg and not (tmp_path / "out.csv").exists()



def test_a_refusal_beside_the_column_names_why_no_continuous_correction_exists():
    """Θ = 178° beside the column: the nearest poses flip Θ'4 (92° against -71.3°); the
    correction continued from either MFP's pose runs on to the other MFP without reaching its
    pose, so the refusal says that no continuous correction joins the two MFPs (not only that
    two poses are equally near)."""
    with pytest.raises(CorrectionError, match=r"Θ'4 = 92\.000 deg and -71\.\d+ deg.*"
                                              r"no continuous correction joins the two MFPs there"):
        plan(_task("theta178_beside_column.toml"), verify=False, alternatives=False)
