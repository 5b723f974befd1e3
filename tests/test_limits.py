"""PLAN2 at the robot's limits: nearest continuous corrections, no exemption from the tube,
the Θ'5 window as a choice, formula (3) in consistent units and formula (1) on the AFPs' own
Euler angles."""

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import K_EULER, P_EULER, brute_force_distance, check_guarantees, line_task, paper_variant

from irb6_plan import IRB6, CorrectionError, SingularStateError, Tool, TubeError
from irb6_plan.kinematics import nearest_admissible
from irb6_plan.plan2 import plan
from irb6_plan.plan2.segment import JUMP_RAD, _span
from irb6_plan.report import CORRECTION_TIE_M, format_summary
from irb6_plan.task_io import load_task

BEHIND = ((-0.85, 0.25, 1.0), (-0.85, -0.25, 1.0))  # the azimuth passes 180°, beyond Θ'1 = ±170°
THROUGH_AXIS = ((0.5, 0.3, 1.0), (-0.5, -0.3, 1.0))
DIP = ((0.4, 0.16, 1.0), (-0.4, 0.16, 1.0))  # passes 0.16 m from the column axis: out of reach


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "irb6_plan.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("ends, joint", [(BEHIND, "Θ'1"), (THROUGH_AXIS, "Θ'1")], ids=["behind", "through_axis"])
def test_no_continuous_correction_stops_with_exit_2(tmp_path, ends, joint):
    _, text = line_task(*ends)
    (tmp_path / "t.toml").write_text(text)
    r = _cli("plan", "t.toml", "-o", "out.csv", cwd=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    msg = r.stderr.strip()
    assert len(msg.splitlines()) == 1 and "Traceback" not in r.stderr
    assert msg.startswith("irb6-plan: error: t.toml: segment[0] between t = ")
    assert "no continuous correction exists" in msg and joint in msg and "[-170, 170] deg" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]


def test_behind_the_column_names_the_limit_it_jumps_across():
    task, _ = line_task(*BEHIND)
    with pytest.raises(CorrectionError, match=r"Θ'1 = 170\.000 deg and -170\.000 deg"):
        plan(task)


def test_a_dip_outside_is_corrected_to_the_nearest_pose_continuously():
    """The line passes 0.16 m from the column axis, where the tool point cannot be (the wrist
    stays 0.22 m away): every correction is the brute-force nearest distance (a grid of link
    coordinates, refined), no joint jumps between neighbours, and every AIFP is in the tube."""
    task, _ = line_task(*DIP)
    traj = plan(task)
    rows = np.flatnonzero(traj.corrected)
    assert len(rows) > 20 and traj.summary.corrections_count == len(rows)
    assert 0.05 < traj.correction_m.max() < 0.2
    for j in rows[:: max(1, len(rows) // 4)]:
        bf = brute_force_distance(traj.ideal_m[j], 0.16)
        assert traj.correction_m[j] <= bf * 1.03 + 1e-6, (j, traj.correction_m[j], bf)
        assert traj.correction_m[j] >= bf * 0.97 - 2e-3  # the grid cannot find a much nearer pose
    step = np.max(np.abs(np.diff(traj.link_rad, axis=0)), axis=1)
    assert step[traj.corrected[:-1] | traj.corrected[1:]].max() <= JUMP_RAD
    check_guarantees(traj.columns(), task)  # the tube on every interval, corrected ones too
    # The correction columns: the ideal point and the distance from it.
    cols = traj.columns()
    ideal = np.stack([cols["ideal_x_m"], cols["ideal_y_m"], cols["ideal_z_m"]], -1)
    pos = np.stack([cols["x_m"], cols["y_m"], cols["z_m"]], -1)
    assert np.allclose(np.linalg.norm(pos - ideal, axis=1)[rows], cols["correction_m"][rows], atol=1e-15)
    assert np.all(cols["correction_m"][~traj.corrected] == 0)
    assert np.allclose(ideal[:, 1], 0.16) and np.allclose(ideal[:, 2], 1.0)  # on the ideal line
    assert list(cols)[20:24] == ["ideal_x_m", "ideal_y_m", "ideal_z_m", "correction_m"]


def test_correction_free_example_is_continuous_and_near_the_brute_force():
    """The shipped example: its middle passes 0.3 m from the column axis. The tool point can be
    kept on the path by tilting the wrist, so the nearest admissible pose moves it by (almost)
    nothing and turns the tool instead; the brute force agrees to its grid."""
    task = load_task("examples/correction_free.toml")
    traj = plan(task)
    assert traj.corrected.any()
    assert traj.correction_m.max() < 1e-6
    j = traj.summary.corrections[0].index - 1
    assert brute_force_distance(traj.ideal_m[j], 0.16) < 3e-3
    step = np.max(np.abs(np.diff(traj.link_rad, axis=0)), axis=1)
    beside = traj.corrected[:-1] | traj.corrected[1:]
    assert step[beside].max() <= JUMP_RAD  # continuous where corrected (free AFPs elsewhere are coarse)
    check_guarantees(traj.columns(), task)


def test_max_correction_stops_the_run():
    task, _ = line_task(*DIP, extra="max_correction = 0.05")
    with pytest.raises(CorrectionError, match="more than generation.max_correction = 0.05 m"):
        plan(task)
    ok, _ = line_task(*DIP, extra="max_correction = 0.2")
    assert plan(ok, verify=False).correction_m.max() <= 0.2


def test_corrections_are_printed_as_a_table_largest_first():
    task, _ = line_task(*DIP)
    traj = plan(task, verify=False)
    text = format_summary(traj.summary)
    assert f"corrections into the working space: {len(np.flatnonzero(traj.corrected))}" in text
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.strip().startswith("fulcrum  kind"))
    first = lines[head + 1].split()
    # 1-based, as the CSV's index: the largest (sizes within CORRECTION_TIE_M are a tie, in path order)
    assert traj.correction_m[int(first[0]) - 1] >= traj.correction_m.max() - CORRECTION_TIE_M
    assert traj.summary.max_correction_m == traj.correction_m.max()
    rows = traj.summary.corrections
    for a, b in zip(rows, rows[1:], strict=False):  # largest first; within CORRECTION_TIE_M, path order
        assert a.moved_m >= b.moved_m - CORRECTION_TIE_M
        if abs(a.moved_m - b.moved_m) < 0.5 * CORRECTION_TIE_M:
            assert a.index < b.index


# ------------------------------------------------------------------------- nearest admissible


def test_nearest_admissible_against_brute_force_for_random_targets():
    """Targets beyond the limits (behind the column, too close to it, out of reach)."""
    tool = Tool(0.0, 0.16)
    targets = [(-0.9, 0.05, 1.0), (0.1, 0.05, 1.2), (1.6, 0.2, 0.9), (0.3, -0.1, 0.2)]
    T = np.tile(np.eye(4), (len(targets), 1, 1))
    T[:, :3, 3] = targets
    theta, pose, dist, _ = nearest_admissible(T, tool)
    assert np.all(IRB6.limits.contains(theta))
    for k, p in enumerate(targets):
        bf = brute_force_distance(np.array(p), 0.16)
        assert dist[k] <= bf * 1.02 + 1e-6, (p, dist[k], bf)
        assert np.linalg.norm(pose[k, :3, 3] - p) == pytest.approx(dist[k], abs=1e-12)


def test_nearest_admissible_keeps_a_reachable_pose():
    from irb6_plan import forward_kinematics

    th = np.deg2rad([30.0, -70.0, 15.0, -40.0, 100.0])
    T = forward_kinematics(th, Tool(0.05, 0.1))
    got, _, dist, turn = nearest_admissible(T, Tool(0.05, 0.1))
    assert dist < 1e-12 and turn < 1e-9
    assert np.allclose(got, th, atol=1e-8)


# ------------------------------------------------------------------------- the Θ'5 window


def _paper(**gen):
    task = load_task("examples/paper_example.toml")
    return replace(task, generation=replace(task.generation, **gen))


def test_paper_example_stays_inside_the_window_with_stay():
    jump = plan(_paper())
    stay = plan(_paper(window="stay"))
    assert not [e for e in stay.summary.singular_events if e.state == "theta5_window_jump"]
    t5 = np.rad2deg(stay.link_rad[:, 4])
    assert t5.min() >= -90 - 1e-9 and t5.max() <= 270 + 1e-9
    assert np.max(np.abs(np.diff(t5))) < 2.0  # no jump: regular steps of 1.44°
    # Ψ from 0° to +180° (the other way round): Θ'5 from 0° to 180°.
    assert t5[0] == pytest.approx(0.0, abs=1e-6) and t5[-1] == pytest.approx(180.0, abs=1e-6)
    # Θa5 = k4·(k5·Θ'5 + Θ'4) by hand: from −128·(0 − 91) = 11648° to −128·(19/32·180 − 89) = −2288°,
    # against the jump's 18306° → −8946° within one AFP interval.
    act5 = np.rad2deg(stay.actuator_rad[:, 4])
    assert act5[0] == pytest.approx(11648.0, abs=1e-6) and act5[-1] == pytest.approx(-2288.0, abs=1e-6)
    assert np.max(np.abs(np.diff(act5))) < 100.0
    check_guarantees(stay.columns(), _paper(window="stay"))
    # Each summary names the alternative and what it changes.
    assert jump.summary.window_alternative.window == "stay"
    assert jump.summary.window_alternative.fulcrums == len(stay)
    assert stay.summary.window_alternative.fulcrums == len(jump) == 898
    assert "alternative: generation.window = 'stay' gives 376 fulcrums" in format_summary(jump.summary)


def test_window_error_offers_the_alternatives():
    with pytest.raises(SingularStateError, match=r"window's edge.*'jump'.*'stay' \(roll the other way round\)"):
        plan(_paper(window="error"))


@pytest.mark.parametrize("psi", ["179.9999999999", "180.0", "180.0000000001"])
def test_a_half_turn_is_a_tie_broken_by_the_policy(psi):
    """Ψ from 0° to 180° ± 1e-10°: floating-point wrap would pick either way; the tie goes
    the way the policy says, so each policy gives the same trajectory for all three."""
    counts = {}
    for window in ("jump", "stay"):
        task = paper_variant((K_EULER, f"orientation = {{ euler = [137.29, 1.0, {psi}] }}"),
                             ('singular = "nearest"', f'singular = "nearest"\nwindow = "{window}"'))
        counts[window] = len(plan(task, verify=False, alternatives=False))
    assert counts == {"jump": 898, "stay": 376}


def test_stay_works_with_a_tool_offset():
    """l6 ≠ 0: the jump swings the tool point round the roll axis (TubeError, which now names
    the alternative); rolling the other way plans, every AIFP in the tube."""
    texts = (("l6 = 0.0", "l6 = 0.02"), (K_EULER, "orientation = { psi = 180.0 }"),
             (P_EULER, "orientation = { psi = 0.0 }"))
    with pytest.raises(TubeError, match="generation.window = 'stay' rolls the other way round"):
        plan(paper_variant(*texts, name="jump.toml"))
    task = paper_variant(*texts, ('singular = "nearest"', 'singular = "nearest"\nwindow = "stay"'), name="stay.toml")
    traj = plan(task)
    assert not [e for e in traj.summary.singular_events if e.state == "theta5_window_jump"]
    check_guarantees(traj.columns(), task)


# ------------------------------------------------------------------------- formula (1), Θ = 0


def test_formula_1_bounds_the_afps_own_euler_steps():
    """Φ follows the constraint (the azimuth for l6 = 0), fastest where the line passes the
    column: the MFPs' ΔΦ = 90° / 2DF gives 5 pieces, whose middle Φ step is 23° > 2·DF."""
    task, _ = line_task((0.7, 0.7, 0.9), (0.7, -0.7, 0.9), kind="free", df=10.0, dt=1.0,
                        ori0="{ euler = [45.0, 170.0, 0.0] }", ori1="{ euler = [-45.0, 170.0, 0.0] }")
    traj = plan(task)
    div = traj.summary.afp_divisions[0]
    assert div.n == 5 and div.limiting == "phi" and div.refinements.euler >= 1
    assert div.n_final > div.n
    az = np.unwrap(np.arctan2(traj.position_m[:, 1], traj.position_m[:, 0]))  # Φ for l6 = 0, by hand
    assert np.rad2deg(np.max(np.abs(np.diff(az)))) <= 20.0 + 1e-9
    assert np.allclose(np.unwrap(traj.euler_rad[:, 0]), az, atol=1e-9)


def test_an_afp_at_theta_zero_takes_phi_from_the_constraint():
    """dT = 0.005 s gives 100 AFP intervals: Θ is exactly 0° at AFP 50. There Φ must be the
    constraint's value (the azimuth of the tool point, l6 = 0), as beside it, not the linear
    interpolation of the MFPs' Φ (136.145°)."""
    task = paper_variant(("dT = 0.004", "dT = 0.005"), name="vertical_afp.toml")
    traj = plan(task, verify=False)
    main = np.flatnonzero(traj.kind != "AIFP")
    mid = main[50]
    assert abs(math.sin(traj.euler_rad[mid, 1])) < 1e-12
    az = math.atan2(traj.position_m[mid, 1], traj.position_m[mid, 0])
    assert math.remainder(traj.euler_rad[mid, 0] - az, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


# ------------------------------------------------------------------------- smaller defects


def test_the_singular_state_count_is_not_the_capped_list():
    """An orientation-only segment with the roll axis vertical: every fulcrum is singular."""
    p = (0.734313, 0.081588, 1.286743)  # Θ' = (6.34°, −80°, 10°, −90°, 0): the roll axis up
    task, _ = line_task(p, p, df=1.0, dt=1.0, ori0="{ euler = [6.34, 0.0, 0.0] }",
                        ori1="{ euler = [6.34, 0.0, 100.0] }")
    task = replace(task, generation=replace(task.generation, dfw_deg=0.2))
    traj = plan(task, verify=False)
    n = traj.summary.singular_fulcrum_count
    assert n == int(np.sum(traj.states != 0)) > 200
    assert len(traj.summary.singular_fulcrums) == 200
    assert f"fulcrums at a singular state: {n}" in format_summary(traj.summary)


def test_time_spans_in_messages_are_told_apart():
    assert _span(0.500000001, 0.500000001 + 1e-12) != "0.5 s and 0.5 s"
    a, b = _span(0.500000001, 0.500000001 + 1e-12).split(" and ")
    assert a != b
    assert _span(0.25, 0.5) == "0.25 s and 0.5 s"


def test_a_recorded_answer_out_of_range_is_a_task_error():
    from irb6_plan import TaskError

    with pytest.raises(TaskError, match=r"key 'generation.choices' = 5: answers .*alternatives 0\.\.2"):
        plan(_paper(choices=(5,)))


def test_stop_as_an_answer_is_not_blamed_on_the_window_policy():
    with pytest.raises(SingularStateError, match=r"the answer was 'stop' \(task choices\)"):
        plan(_paper(choices=(2,)))



def test_a_discontinuous_correction_is_not_taken_for_a_window_crossing():
    """With l6 ≠ 0 the nearest pose beside the column turns the roll to reach the point: under
    'jump' that is a jump of the correction inside Θ'5's window (no window crossing to choose),
    refused as such; under 'stay' the window is decided first, and the roll turned the other way
    round meets the window's edge, which is named as the cause. Slow (about 40 s on a quiet
    2-core machine): each policy searches every fulcrum's nearest pose beside the column."""
    task, _ = line_task((0.25, 0.5, 1.0), (0.25, -0.5, 1.0), l6=0.05, extra='window = "jump"')
    with pytest.raises(CorrectionError, match=r"no continuous correction exists.*Θ'5"):
        plan(task, verify=False)
    task, _ = line_task((0.25, 0.5, 1.0), (0.25, -0.5, 1.0), l6=0.05, extra='window = "stay"')
    with pytest.raises(SingularStateError, match=r"Θ'5 would cross its window's edge.*policy stay"):
        plan(task, verify=False)


def test_the_corrections_are_listed_alike_whatever_numpys_simd(tmp_path):
    """The corrections of a symmetric path come in pairs of equal size; their order does not
    follow the last bits of the SIMD loop numpy picks (AVX-512, AVX2, baseline): sizes equal to
    1e-9 m are listed in path order."""
    import json
    import os
    from pathlib import Path

    try:  # numpy 2; numpy 1.26 keeps it in numpy.core
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # pragma: no cover
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    example = Path(__file__).parent.parent / "examples" / "correction_free.toml"
    found = " ".join(x for x in __cpu_dispatch__ if __cpu_features__.get(x))
    orders = []
    for env in ({}, {"NPY_DISABLE_CPU_FEATURES": found}):
        out = tmp_path / f"c{len(orders)}.csv"
        r = subprocess.run([sys.executable, "-m", "irb6_plan", "plan", str(example), "-o", str(out), "-q"],
                           capture_output=True, text=True, env=dict(os.environ, **env))
        assert r.returncode == 0, r.stderr
        summary = json.loads((tmp_path / (out.name + ".meta.json")).read_text())["summary"]
        orders.append([c["index"] for c in summary["corrections"]])
    assert len(orders[0]) > 100 and orders[0] == orders[1]


def test_the_largest_correction_is_the_largest_row_and_listed_first():
    """examples/correction_free.toml corrects 193 fulcrums by 0.7 to 32 nm, many within a
    nanometre of each other: the summary's largest is the file's largest row (it was the first
    of the largest tie, 3.16e-8 m for 3.23e-8 m), and the list goes largest first."""
    traj = plan(load_task(Path(__file__).parents[1] / "examples" / "correction_free.toml"), verify=False)
    rows = traj.summary.corrections
    assert len(rows) == int(traj.corrected.sum()) > 100
    assert traj.summary.max_correction_m == traj.correction_m.max() > 3.2e-8
    assert rows[0].moved_m >= traj.correction_m.max() - CORRECTION_TIE_M
    assert all(a.moved_m >= b.moved_m - CORRECTION_TIE_M for a, b in zip(rows, rows[1:], strict=False))


def test_messages_never_print_a_negative_zero():
    """errors.fixed: what rounds to zero prints 0.000 (a Θ'5 of -1e-9 deg is 0.000, not -0.000)."""
    from irb6_plan.errors import fixed

    assert [fixed(v) for v in (-0.0, -1e-9, -0.0004, 0.0, -0.25, 269.9996)] == [
        "0.000", "0.000", "0.000", "0.000", "-0.250", "270.000"]
    assert fixed(-0.00004, 4) == "0.0000" and fixed(-0.00005, 5) == "-0.00005"
