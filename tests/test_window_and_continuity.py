"""PLAN2's order of decisions (docs/plan2.md, "The order of the decisions"): the Θ'5 window
policy first, beside corrections too; then the correction; then continuity before nearness (a
correction continued from the neighbouring fulcrum's pose where the nearest pose flips the
tool over). Each case is a small task in examples/limits/, planned through plan() or the CLI."""

import math
import re
import subprocess
import sys
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_agree, brute_force_distance

from irb6_plan import IRB6, SingularStateError
from irb6_plan.plan2 import plan
from irb6_plan.task_io import load_task

DATA = Path(str(resources.files("irb6_plan") / "data" / "examples" / "limits"))  # the docs' worked examples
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


# ----------------------------------------------------------------------------- continuity before nearness
# An independent continuation: the tool pose written out from the model (docs/model.md: r = l2 c2 + l3 c3 +
# λ5 c4, p5 = (c1 r, s1 r, l1 − l2 s2 − l3 s3 − λ5 s4), R5 = Rz(Θ'1)·Ry(90° + Θ'4)·Rz(Θ'5), O6 = p5 + λ6·z5),
# small steps along the path, each a bounded least-squares search (scipy) from the pose before it.

L1, L2, L3, L5 = 0.7, 0.455, 0.67, 0.095  # m, the IRb-6's lengths (docs/model.md)
W_M = 1e-4  # m/rad: the nearest pose's weight of a turn against a distance (docs/plan2.md, "Corrections")


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _tool_pose(t, lambda6):
    r = L2 * math.cos(t[1]) + L3 * math.cos(t[2]) + L5 * math.cos(t[3])
    z5 = L1 - L2 * math.sin(t[1]) - L3 * math.sin(t[2]) - L5 * math.sin(t[3])
    p5 = np.array([math.cos(t[0]) * r, math.sin(t[0]) * r, z5])
    R = _rz(t[0]) @ _ry(math.pi / 2 + t[3]) @ _rz(t[4])
    return p5 + lambda6 * R[:, 2], R


def _turn_vector(R):
    """The rotation vector of R [rad] (angles below 179°, as between neighbouring poses here)."""
    angle = math.acos(min(1.0, max(-1.0, (np.trace(R) - 1.0) / 2.0)))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * v if angle < 1e-9 else angle / (2.0 * math.sin(angle)) * v


def independent_continuation(points, rotations, start_rad, lambda6):
    """Link coordinates (n, 5) [rad] and tool-point distances (n,) [m] of the correction continued
    along the path: at each point the least-squares pose (|ΔO6|² + W_M²·|turn|²) inside the joint
    limits, searched from the pose at the point before (the first from ``start_rad``)."""
    from scipy.optimize import least_squares  # scipy: only this check needs it

    lo, hi = IRB6.limits.lower_array.copy(), IRB6.limits.upper_array.copy()
    lo[4], hi[4] = lo[4] - 4 * math.pi, hi[4] + 4 * math.pi  # the roll as an angle
    x, out, dist = np.asarray(start_rad, dtype=float), [], []
    for p, R in zip(points, rotations, strict=True):
        def residual(t, p=p, R=R):
            o6, r5 = _tool_pose(t, lambda6)
            return np.concatenate([o6 - p, W_M * _turn_vector(r5 @ R.T)])

        x = least_squares(residual, np.clip(x, lo, hi), bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15).x
        out.append(x)
        dist.append(float(np.linalg.norm(_tool_pose(x, lambda6)[0] - p)))
    return np.array(out), np.array(dist)


THETA178 = "theta178_beside_column.toml"
THETA178_MAX_CORRECTION_M = 0.0058  # the refusal's advice, rounded up from 5.78 mm


def test_theta_178_beside_the_column_plans_the_continuous_correction():
    """Θ = 178° on a line 0.33 m from the column: with generation.max_correction = 0.0058 m (what
    the refusal below advises), the plan takes the continuous correction, not the nearest poses
    that turn the tool over. Every AFP's correction is the independent continuation's (to 1e-6 m),
    at most 5.8 mm, the tool tilted 4°, and no link changes by more than 1° beside a correction."""
    tr = plan(_task(THETA178, max_correction_m=THETA178_MAX_CORRECTION_M), verify=False, alternatives=False)
    assert tr.summary.afp_divisions[0].refinements.continued >= 1
    _beside_corrections_continuous(tr)
    assert np.all(np.rad2deg(tr.link_rad[:, 3]) > 80.0), "the wrist is never turned over"
    assert 0.0055 < tr.correction_m.max() <= THETA178_MAX_CORRECTION_M
    assert np.rad2deg(tr.turned_rad.max()) < 4.0 + 1e-6
    afp = np.flatnonzero(tr.kind != "AIFP")
    rot = [_rz(math.atan2(p[1], p[0])) @ _ry(math.radians(178.0)) for p in tr.ideal_m[afp]]  # Φ: the azimuth (l6 = 0)
    link, dist = independent_continuation(tr.ideal_m[afp], rot, tr.link_rad[0], tr.task.tool.lambda6)
    moved = np.linalg.norm(tr.position_m[afp] - tr.ideal_m[afp], axis=-1)
    np.testing.assert_allclose(moved, dist, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.rad2deg(link[:, :4]), np.rad2deg(tr.link_rad[afp, :4]), rtol=0, atol=1e-3)


# ----------------------------------------------------------------------------- the docs' worked examples

PLAN2_MD = (Path(__file__).parent.parent / "docs" / "plan2.md").read_text()
ROOT = Path(__file__).parent.parent
DOCS_EXIT = {"psi_turn_stay_reachable.toml": 0, "psi_turn_near_column_axis.toml": 0,
             "theta178_beside_column.toml": 2, "rough_line_grazing_column.toml": 0}


def test_the_worked_examples_run_as_written(tmp_path):
    """Each `irb6-plan plan examples/limits/...` command of docs/plan2.md's worked examples runs
    from the checkout's top folder (examples/ is the packaged examples) with the exit status the
    page gives. The Θ = 178° refusal is one line that says a continuous correction exists, how far
    it moves the tool (5.78 mm, against the nearest poses, which turn the tool over by up to 172°)
    and the generation.max_correction that takes it. Slow (about a minute on a quiet 2-core
    machine): four plans in fresh processes."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    commands = re.findall(r"`irb6-plan (plan examples/limits/(\w+\.toml) -o out\.csv)`", PLAN2_MD)
    assert sorted(name for _, name in commands) == sorted(DOCS_EXIT)
    for line, name in commands:
        r = _cli(line.split(), tmp_path)
        assert r.returncode == DOCS_EXIT[name], (line, r.stdout + r.stderr)
        assert (tmp_path / "out.csv").exists() == (DOCS_EXIT[name] == 0)
        if name == "psi_turn_stay_reachable.toml":
            assert "Θ'5 would pass its lower edge -90.000 deg" in r.stdout and "-0.000" not in r.stdout
        if name == THETA178:
            msg = r.stderr.strip()
            assert len(msg.splitlines()) == 1 and "Traceback" not in msg
            assert "Θ'4 = 92.000 deg and -" in msg and "a continuous correction exists" in msg
            assert re.search(r"moves the tool point up to 0\.0057\d m from the path, more than 0\.0005 m", msg), msg
            assert f"set generation.max_correction = {THETA178_MAX_CORRECTION_M:g} to take it" in msg
        (tmp_path / "out.csv").unlink(missing_ok=True)


@pytest.mark.parametrize("window", ["jump", "stay"])
def test_the_other_policy_of_a_free_run_is_the_whole_plan_of_that_policy(window, monkeypatch):
    """The summary's window_alternative of a free run (the other policy planned only where it
    differs: the window's segment the other way from the samples that decided, the segment
    after it as it was) is what the task planned whole with that policy gives: its fulcrum
    count and Θ'5 and motor 5 ranges."""
    from irb6_plan.bench import free_line_task
    from irb6_plan.plan2 import generate

    base = free_line_task(2.0)  # the paper's line P -> K, there and back: the window in the first segment
    p, k = base.fulcrums
    task = replace(base, fulcrums=(p, k, replace(p, time_s=k.time_s + 2.0)), segments=base.segments * 2,
                   generation=replace(base.generation, window=window))
    planned = []
    real_plan_one = generate._plan_one
    monkeypatch.setattr(generate, "_plan_one", lambda run, mfps, job, way=None: planned.append(
        (run.task.generation.window, job.index, way is not None)) or real_plan_one(run, mfps, job, way))
    summary = plan(task, verify=False).summary
    other = "stay" if window == "jump" else "jump"
    assert len(summary.window_crossings) == 1 and planned == [(window, 0, False), (other, 0, True), (window, 1, False)]
    whole = plan(replace(task, generation=replace(task.generation, window=other)), verify=False, alternatives=False)
    link5, act5 = np.rad2deg(whole.link_rad[:, 4]), np.rad2deg(whole.actuator_rad[:, 4])
    alt = summary.window_alternative
    assert alt.window == other and alt.fulcrums == len(whole)
    assert_agree(np.array(alt.theta5_range_deg), np.array([link5.min(), link5.max()]), "Θ'5 range [deg]")
    assert_agree(np.array(alt.act5_range_deg), np.array([act5.min(), act5.max()]), "motor 5 range [deg]")
