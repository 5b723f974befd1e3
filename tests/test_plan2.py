"""PLAN2 end to end: the paper's example, every shipped example's guarantees, each kind and
shape, corrections, singular states and policies."""

import math
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from helpers import K_EULER, P_EULER, check_guarantees, paper_variant

from irb6_plan import SingularStateError, Tool, trajectory_csv_text
from irb6_plan.actuators import to_actuators
from irb6_plan.plan2 import plan
from irb6_plan.task_io import load_task, parse_task

EXAMPLES = sorted(Path(str(resources.files("irb6_plan") / "data" / "examples")).glob("*.toml"))


@pytest.fixture(scope="module")
def paper():
    task = load_task(Path(str(resources.files("irb6_plan") / "data" / "examples" / "paper_example.toml")))
    return task, plan(task)


def test_examples_in_the_checkout_are_the_packaged_ones():
    top = Path(__file__).parent.parent / "examples"
    assert sorted(p.name for p in top.glob("*.toml")) == [p.name for p in EXAMPLES]
    for p in EXAMPLES:
        assert (top / p.name).read_text() == p.read_text()


def test_examples_cover_every_shape_frame_kind_and_nondefined():
    tasks = [load_task(p) for p in EXAMPLES]
    assert {s.shape for t in tasks for s in t.segments} == {"line", "cylindrical", "spherical"}
    assert {f.orientation.frame for t in tasks for f in t.fulcrums if f.orientation.defined} == {
        "cartesian", "cylindrical", "spherical"}
    assert {t.generation.kind for t in tasks} == {"free", "rough", "accurate"}
    assert any(not f.orientation.defined for t in tasks for f in t.fulcrums)
    assert any(t.tool.l6 != 0 for t in tasks)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_meets_every_guarantee(path):
    task = load_task(path)
    traj = plan(task)
    cols = traj.columns()
    figures = check_guarantees(cols, task)
    # Actuator columns are the actuator transform of the link columns.
    link = np.deg2rad(np.stack([cols[f"link{i}_deg"] for i in range(1, 6)], -1))
    act = np.stack([cols[f"act{i}_deg"] for i in range(1, 6)], -1)
    assert np.abs(np.rad2deg(to_actuators(link)) - act).max() < 1e-6
    if task.generation.kind == "free":
        assert not (cols["kind"] == "AIFP").any()
    else:
        assert (cols["kind"] == "AIFP").any()
    assert figures["n"] == traj.summary.counts.total


def test_paper_example_counts_by_hand(paper):
    """125 AFP intervals (time term). Ψ runs 0 → −180° (the shorter way's tie goes negative),
    −1.44° per interval; Θ 359° → 1°, +0.016° per interval. Formula (2): regular intervals
    have XX = |Θa5 step| = 128·|19/32·(−1.44) + 0.016| = 107.392°, N = E(2·107.392/104) = 2;
    between AFPs 62 and 63 Ψ crosses −90°, Θ'5 wraps from −89.28° to 269.28° (+358.56°):
    XX = 128·(19/32·358.56 + 0.016), N = 524. Total 2 + 124 + 124·2 + 524 = 898."""
    task, traj = paper
    c = traj.summary.counts
    xx_jump = 128 * (19 / 32 * 358.56 + 0.016)
    n_jump = math.floor(2 * xx_jump / 104)
    n_reg = math.floor(2 * 128 * abs(19 / 32 * -1.44 + 0.016) / 104)
    assert (n_jump, n_reg) == (524, 2)
    assert c.MFP == 2 and c.AFP == 124
    assert c.AIFP == 124 * n_reg + n_jump
    assert c.total == 898


def test_paper_example_errors_and_values(paper):
    task, traj = paper
    cols = traj.columns()
    # y and z stay on the line y = 0.6, z = 1.0 to better than the paper's 1e-4 cm.
    assert np.abs(cols["y_m"] - 0.6).max() < 1e-6
    assert np.abs(cols["z_m"] - 1.0).max() < 1e-6
    assert cols["link4_deg"][0] == pytest.approx(-91.0, abs=1e-9)
    assert cols["link1_deg"][0] == pytest.approx(135.0, abs=1e-9)
    afp = cols["kind"] != "AIFP"
    # Formula (1)'s time term: Δl = 2ΔT/|ΔT|·l = 0.4 mm between neighbouring AFPs on the example line.
    assert np.diff(cols["x_m"][afp]) == pytest.approx(np.full(125, -0.0004), abs=1e-12)
    psi = cols["psi_deg"][afp]
    assert psi[:-1] == pytest.approx(-1.44 * np.arange(125), abs=1e-9)
    assert psi[-1] == 180.0  # K as given


def test_paper_example_theta5_jump(paper):
    task, traj = paper
    jumps = [e for e in traj.summary.singular_events if e.state == "theta5_window_jump"]
    assert len(jumps) == 1
    j = jumps[0]
    assert j.t_s == pytest.approx([62 / 125, 63 / 125])
    assert j.link5_deg == pytest.approx([-1.44 * 62, 360 - 1.44 * 63], abs=1e-9)
    # The jump spans N + 1 = 525 parts of the actuator range.
    assert j.between[1] - j.between[0] == 525
    rv = [e for e in traj.summary.singular_events if e.state == "roll_vertical"]
    assert len(rv) == 1 and rv[0].t_s[0] == pytest.approx(0.5, abs=0.005)


def test_paper_example_pinocchio_and_sigma(paper):
    task, traj = paper
    pin = traj.summary.pinocchio
    assert pin.max_position_error_m < 1e-9
    assert 0 < pin.min_sigma < 1
    assert np.all(traj.sigma_min > 0.1)


def _variant(task, **gen):
    return replace(task, generation=replace(task.generation, **gen))


def test_free_rough_accurate_on_one_task(paper):
    task, rough = paper
    free = plan(_variant(task, kind="free"))
    assert free.summary.counts.AIFP == 0
    assert free.summary.counts.AFP == rough.summary.counts.AFP
    acc = plan(_variant(task, kind="accurate", dp_m=0.002, constraint_tol_m=1e-6))
    assert acc.summary.counts.AIFP > rough.summary.counts.AIFP
    check_guarantees(acc.columns(), _variant(task, kind="accurate", dp_m=0.002))
    # With a loose DP the link term of formula (3) is below the DFW term: the same as rough.
    loose = plan(_variant(task, kind="accurate", dp_m=0.05, constraint_tol_m=1e-6))
    assert loose.summary.counts.AIFP == rough.summary.counts.AIFP


def test_accurate_paper_example_plans_under_the_default_bound(paper):
    """Formula (3) in consistent units: link steps against DP/(2 R2) = 7.82e-5 rad. A regular
    interval turns Θ'5 by 1.44° = 0.02513 rad, so N = E(0.02513 / 7.82e-5) = 321 (by hand);
    the jump turns it by 358.56°. Every interval at least as divided as rough generation."""
    task, rough = paper
    acc = plan(_variant(task, kind="accurate"))
    c = acc.summary.counts
    r2 = math.hypot(0.455 * math.cos(math.radians(40)), 0.455 * math.sin(math.radians(40)) + 0.67) + 0.255
    n_reg = math.floor(math.radians(1.44) / (0.0002 / (2 * r2)))
    assert n_reg == 321
    assert c.AFP == 124 and c.total < task.generation.max_fulcrums
    assert c.AIFP >= 124 * n_reg
    assert c.AIFP > rough.summary.counts.AIFP
    check_guarantees(acc.columns(), _variant(task, kind="accurate"))


def test_afps_are_refined_where_the_actuator_motion_leaves_the_tube():
    """With l6 ≠ 0 and a small DP, the motion linear in actuators between formula (1)'s AFPs
    strays from the chord by more than DP/2; no AIFP count can fix that (AIFPs lie on that
    motion), so AFP intervals are halved until it stays inside. Checked independently at the
    midpoint of every interval between neighbouring fulcrums."""
    from irb6_plan import forward_kinematics
    from irb6_plan.actuators import from_actuators

    task = load_task(EXAMPLES[[p.stem for p in EXAMPLES].index("mixed_rough")])
    t2 = _variant(task, dp_m=2e-5, constraint_tol_m=1e-6)
    traj = plan(t2)
    assert sum(d.refinements.tube for d in traj.summary.afp_divisions) > 0
    check_guarantees(traj.columns(), t2)
    mid = from_actuators(0.5 * (traj.actuator_rad[:-1] + traj.actuator_rad[1:]))
    p = forward_kinematics(mid, t2.tool)[:, :3, 3]
    a, b = traj.position_m[:-1], traj.position_m[1:]
    d = b - a
    dd = np.maximum(np.sum(d * d, 1), 1e-300)
    u = np.sum((p - a) * d, 1) / dd
    dist = np.linalg.norm(p - a - u[:, None] * d, axis=1)
    dist = np.where(np.sum(d * d, 1) > 0, dist, np.linalg.norm(p - a, axis=1))
    assert dist.max() <= 1e-5 * (1 + 1e-9)
    # Free generation does not refine (the paper: its tube assumption "may be wrong").
    free = plan(_variant(t2, kind="free"))
    assert all(d.refinements.tube == 0 for d in free.summary.afp_divisions)


def test_tube_error_when_no_spacing_keeps_the_tube():
    """A Θ'5 window jump with l6 ≠ 0 swings the tool point round the roll axis: impossible."""
    from irb6_plan import TubeError

    task = paper_variant(("l6 = 0.0", "l6 = 0.02"), (K_EULER, "orientation = { psi = 180.0 }"),
                         (P_EULER, "orientation = { psi = 0.0 }"), name="jump.toml")
    with pytest.raises(TubeError, match="leaves the tube of diameter DP"):
        plan(task)


def test_corrections_are_reported_and_inside_limits():
    task = load_task(EXAMPLES[[p.stem for p in EXAMPLES].index("correction_free")])
    traj = plan(task)
    corr = traj.summary.corrections
    assert len(corr) > 0 and all(c.moved_m > 0 for c in corr)
    assert int(traj.corrected.sum()) == len(corr)
    check_guarantees(traj.columns(), task)


def _edge_task(policy):
    return paper_variant(('singular = "nearest"', f'singular = "{policy}"'),
                         ("[135.0, 359.0, 0.0]", "[135.0, 359.0, 200.0]"),
                         ("[137.29, 1.0, 180.0]", "[137.29, 1.0, 270.0]"), name="edge.toml")


def test_singular_policy_nearest_first_error():
    """K with Ψ = 270°: Θ'5 = 270° and −90° are both in the window (the window's edge)."""
    near = plan(_edge_task("nearest"))
    assert near.link_rad[-1, 4] == pytest.approx(math.radians(270))
    assert near.summary.choices[0].by == "policy nearest"
    first = plan(_edge_task("first"))
    assert first.link_rad[-1, 4] == pytest.approx(math.radians(-90))
    assert any(e.state == "theta5_window_jump" for e in first.summary.singular_events)
    with pytest.raises(SingularStateError, match="theta5_double"):
        plan(_edge_task("error"))


def test_chooser_is_asked_and_recorded():
    asked = []

    def chooser(q):
        asked.append(q)
        return 1

    traj = plan(_edge_task("error"), chooser=chooser)
    assert len(asked) == 1 and len(asked[0].alternatives) == 2
    assert traj.summary.choices[0].by == "user"


def test_orientation_only_segment_stays_in_the_sphere():
    import tomllib

    task = parse_task(tomllib.loads('''
[tool]
l6 = 0.0
lambda6 = 0.16
[generation]
kind = "rough"
DP = 0.0002
DF = 10.0
DFW = 2.0
[[fulcrum]]
position = [0.9, 0.1, 1.0]
T = 0.0
orientation = { euler = [6.340191745909909, 90.0, 0.0] }
[[segment]]
shape = "line"
dT = 0.5
[[fulcrum]]
position = [0.9, 0.1, 1.0]
T = 1.0
orientation = { euler = [6.340191745909909, 90.0, 100.0] }
'''), "only.toml")
    traj = plan(task)
    assert traj.summary.afp_divisions[0].n == 5  # |ΔΨ| / 2DF = 100 / 20
    d = np.linalg.norm(traj.position_m - [0.9, 0.1, 1.0], axis=1)
    assert d.max() <= 1e-4
    check_guarantees(traj.columns(), task)


def test_mfps_closer_than_dp():
    task = paper_variant(("[-0.65, 0.60, 1.0]", "[-0.60005, 0.60, 1.0]"), ("137.29", "135.0"), name="close.toml")
    traj = plan(task)
    check_guarantees(traj.columns(), task)


def test_deterministic_csv(paper):
    task, traj = paper
    assert trajectory_csv_text(plan(task)) == trajectory_csv_text(traj)


def test_trajectory_tool_offset_changes_the_constraint():
    task = load_task(EXAMPLES[[p.stem for p in EXAMPLES].index("mixed_rough")])
    assert task.tool == Tool(0.05, 0.12)
    traj = plan(task)
    # The first three MFPs were given to 1e-6: residuals tiny; the nondefined one was projected.
    res = [m.residual_m for m in traj.summary.mfp_constraint]
    assert max(abs(r) for r in res[:2]) < 1e-6


def test_mfp_exactly_at_roll_vertical_is_announced():
    """Θ = 0: the roll axis vertical, only Φ + Ψ defined; Θ'1 follows the wrist, one solution."""
    task = paper_variant(("[135.0, 359.0, 0.0]", "[135.0, 0.0, 0.0]"), name="vertical.toml")
    traj = plan(task)
    first = traj.summary.singular_fulcrums[0]
    assert first.index == 1 and "roll_vertical" in first.states
    assert traj.link_rad[0, 3] == pytest.approx(-math.pi / 2)
    check_guarantees(traj.columns(), task)


def test_rank_loss_states_lie_outside_the_working_space():
    """The column axis (flange on it, roll vertical) and a stretched arm cannot be planned:
    the MFP is reported out of the working space with the nearest admissible pose."""
    from irb6_plan import UnreachableError

    on_axis = paper_variant(("[-0.60, 0.60, 1.0]", "[0.0, 0.0, 1.5]"), (P_EULER, "orientation = { psi = 0.0 }"))
    with pytest.raises(UnreachableError, match=r"fulcrum\[0\].*nearest admissible pose"):
        plan(on_axis)
    stretched = paper_variant(("[-0.60, 0.60, 1.0]", "[1.24, 0.0, 1.2]"),
                              (P_EULER, "orientation = { euler = [0.0, 90.0, 0.0] }"))
    with pytest.raises(UnreachableError, match=r"fulcrum\[0\]"):
        plan(stretched)


def test_t5ref_is_the_flange_pose():
    from irb6_plan import forward_kinematics
    from irb6_plan.plan2.mfp import resolve_mfp

    task = load_task(EXAMPLES[[p.stem for p in EXAMPLES].index("mixed_rough")])
    m = resolve_mfp(0, task.fulcrums[0], task.tool, 1e-6, "t")
    flange = forward_kinematics(m.alternatives[0])  # no tool: the flange frame
    assert m.t5ref == pytest.approx(flange, abs=1e-12)


def test_choices_name_fulcrums_by_their_csv_number():
    """One numbering in the summary: a choice at an MFP names its 1-based CSV fulcrum number
    (and which MFP), not the file's 0-based key."""
    traj = plan(_edge_task("nearest"), verify=False)
    last = int(np.flatnonzero(traj.kind == "MFP")[-1]) + 1
    where = traj.summary.choices[0].where
    assert where.endswith(f"fulcrum {last} (MFP 2)") and "fulcrum[" not in where
