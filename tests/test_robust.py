"""Property-based and fuzz tests: the planner and the loader either succeed with every
guarantee or raise one of the package's own errors; IK near every singular state and limit."""

import math

import numpy as np
import pytest
from helpers import PAPER_TEXT, check_guarantees, paper_variant
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from irb6_plan import IRB6, PlanError, TaskError, Tool, forward_kinematics, inverse_kinematics
from irb6_plan.plan2 import plan
from irb6_plan.rotations import matrix_to_euler_zyz
from irb6_plan.task_io import load_task, parse_task

LO, HI = IRB6.limits.lower_array, IRB6.limits.upper_array
SLOW = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

link = st.tuples(*[st.floats(float(lo) + 0.05, float(hi) - 0.05) for lo, hi in zip(LO, HI, strict=True)])


@st.composite
def tasks(draw):
    """Random tasks: reachable MFPs from forward kinematics (with rounding noise), some
    nondefined, some out of reach, random shapes, kinds and tolerances, bounded in size."""
    l6 = draw(st.sampled_from([0.0, 0.0, 0.03]))
    lam6 = draw(st.floats(0.0, 0.2))
    tool = Tool(l6, lam6)
    n = draw(st.integers(2, 4))
    fulcrums = []
    t = 0.0
    for _ in range(n):
        th = np.array(draw(link))
        T = forward_kinematics(th, tool)
        pos = [round(float(v), 6) for v in T[:3, 3]]
        if draw(st.integers(0, 9)) == 0:
            pos = [draw(st.floats(-2, 2)), draw(st.floats(-2, 2)), draw(st.floats(-1, 3))]
        if draw(st.booleans()):
            e = np.rad2deg(matrix_to_euler_zyz(T[:3, :3]))
            ori = {"euler": [round(float(v), 6) for v in e]}
        else:
            ori = {"psi": draw(st.floats(-360, 360))}
        t += draw(st.floats(0.05, 2.0))
        fulcrums.append({"position": pos, "T": round(t, 6), "orientation": ori})
    segments = [{"shape": draw(st.sampled_from(["line", "cylindrical", "spherical"])),
                 "dT": draw(st.floats(0.005, 0.5))} for _ in range(n - 1)]
    kind = draw(st.sampled_from(["free", "rough", "accurate"]))
    gen = {"kind": kind, "DP": draw(st.floats(1e-4, 2e-2)), "DF": draw(st.floats(1.0, 90.0)),
           "DFW": draw(st.floats(0.5, 20.0)), "singular": draw(st.sampled_from(["nearest", "first"])),
           "max_fulcrums": 30000, "constraint_tol": 1e-5}
    return {"tool": {"l6": l6, "lambda6": lam6}, "generation": gen, "fulcrum": fulcrums,
            "segment": segments}


def _planned_and_checked(data):
    """The trajectory of a generated task with every guarantee checked, or None where the
    planner refused it with one of the package's own errors."""
    task = parse_task(data, "<hypothesis>")
    try:
        traj = plan(task)
    except PlanError:
        return None
    check_guarantees(traj.columns(), task)
    return traj


@SLOW
@given(tasks())
def test_planner_meets_every_guarantee_or_raises_its_own_error(data):
    """Any generated task plans with every guarantee met, or is refused with the package's own
    error. Slow (up to a minute on a quiet 2-core machine): each of its examples (200 in the
    "ci" profile CI uses, 60 otherwise) plans a whole task and checks it with Pinocchio."""
    traj = _planned_and_checked(data)
    if traj is not None:
        assert np.all(np.isfinite(traj.actuator_rad))


@st.composite
def leaving_tasks(draw):
    """Lines between two reachable points on nearly opposite sides of the column: the chord
    passes at a few centimetres to a few decimetres from the column axis, so its middle leaves
    the working space (the wrist stays 0.22 m from the axis), or crosses Θ'1 = ±170°."""
    az = draw(st.floats(-3.0, 3.0))
    half = draw(st.floats(1.2, 1.55))  # half the azimuth difference [rad]
    r = draw(st.floats(0.45, 0.9))
    z = draw(st.floats(0.8, 1.3))
    pts = [[round(r * math.cos(az + s * half), 6), round(r * math.sin(az + s * half), 6), round(z, 6)]
           for s in (-1, 1)]
    gen = {"kind": draw(st.sampled_from(["free", "rough"])), "DP": draw(st.floats(5e-4, 1e-2)), "DF": 30.0,
           "DFW": draw(st.floats(1.0, 10.0)), "max_fulcrums": 30000}
    return {"tool": {"l6": 0.0, "lambda6": draw(st.floats(0.05, 0.2))}, "generation": gen,
            "fulcrum": [{"position": p, "T": float(k), "orientation": {"psi": 0.0}} for k, p in enumerate(pts)],
            "segment": [{"shape": "line", "dT": draw(st.floats(0.02, 0.2))}]}


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(leaving_tasks())
def test_tasks_leaving_the_working_space_are_corrected_continuously_or_refused(data):
    """Corrected: every fulcrum inside the limits, continuous beside the corrections (no joint
    step above the refinement's bound), every AIFP in the tube; or refused with the package's
    own error (no continuous correction, the bound). Slow (about 40 s on a quiet 2-core machine):
    every example plans a task with corrections, the planner's slowest stage."""
    from irb6_plan.plan2.segment import JUMP_RAD

    traj = _planned_and_checked(data)
    if traj is None:
        return
    step = np.max(np.abs(np.diff(traj.link_rad, axis=0)), axis=1)
    beside = traj.corrected[:-1] | traj.corrected[1:]
    if beside.any():
        assert step[beside].max() <= JUMP_RAD * (1 + 1e-9)
        assert np.all(traj.correction_m[traj.corrected] >= 0)


BASE = PAPER_TEXT
STILL = (("[-0.65, 0.60, 1.0]", "[-0.60, 0.60, 1.0]"), ("[137.29, 1.0, 180.0]", "[135.0, 359.0, 0.0]"))


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_loader_fuzz_mutations(tmp_path_factory, data):
    """Byte-level mutations of a valid task file: a Task or a TaskError, nothing else."""
    raw = bytearray(BASE.encode())
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["flip", "delete", "insert", "dup"]))
        i = data.draw(st.integers(0, len(raw) - 1))
        if op == "flip":
            raw[i] = data.draw(st.integers(0, 255))
        elif op == "delete":
            del raw[i:i + data.draw(st.integers(1, 20))]
        elif op == "insert":
            raw[i:i] = data.draw(st.sampled_from([b"nan", b"inf", b"-", b"[", b"]", b"\"", b"=",
                                                   b"\n[[fulcrum]]\n", b"1e999", b"0", b"true"]))
        else:
            j = data.draw(st.integers(i, min(len(raw), i + 200)))
            raw[j:j] = raw[i:j]
        if not raw:
            raw = bytearray(b" ")
    path = tmp_path_factory.mktemp("fuzz") / "t.toml"
    path.write_bytes(bytes(raw))
    try:
        task = load_task(path)
    except TaskError as exc:
        assert str(path) in str(exc)
        return
    assert 2 <= len(task.fulcrums) <= 50


@settings(max_examples=300, deadline=None)
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.sampled_from(
                        ["tool", "generation", "fulcrum", "segment", "l6", "lambda6", "kind", "DP",
                         "DF", "DFW", "position", "T", "orientation", "euler", "psi", "shape", "dT",
                         "frame"]), c, max_size=4), max_leaves=20))
def test_parse_task_on_arbitrary_structures(data):
    try:
        parse_task(data if isinstance(data, dict) else {"x": data}, "<fuzz>")
    except TaskError:
        pass


EDGE = 1e-9


def _edge_configs(draw_base):
    th = np.array(draw_base)
    out = []
    for j in range(5):  # within 1e-9 of each limit, both sides inside
        for v in (LO[j] + EDGE, HI[j] - EDGE, LO[j], HI[j]):
            c = th.copy()
            c[j] = v
            out.append(c)
    for v in (-math.pi / 2 + EDGE, -math.pi / 2 - EDGE, math.pi / 2 - EDGE):  # roll vertical
        c = th.copy()
        c[3] = v
        out.append(c)
    return np.array(out)


@settings(max_examples=150, deadline=None)
@given(link, st.floats(-0.1, 0.1), st.floats(0.0, 0.3))
def test_ik_fuzz_near_singular_states_and_limits(base, l6, lam6):
    tool = Tool(l6, lam6)
    th = _edge_configs(base)
    T = forward_kinematics(th, tool)
    ik = inverse_kinematics(T, tool, limit_tol=2e-9)
    assert ik.valid.all()
    fk = forward_kinematics(ik.theta, tool)
    assert np.abs(fk - T).max() < 1e-9
    for k in range(len(th)):
        err = np.max(np.abs(ik.solutions[k][ik.solutions_valid[k]] - th[k]), axis=-1).min()
        assert err < 1e-6


@pytest.mark.parametrize("theta_deg", [359.0, 359.999999, 0.000001, 360.0, 0.0, 1.0])
def test_theta_near_0_and_360(theta_deg):
    task = paper_variant(("[135.0, 359.0, 0.0]", f"[135.0, {theta_deg!r}, 0.0]"), name="edge.toml")
    traj = plan(task)
    check_guarantees(traj.columns(), task)


def test_zero_length_segment_same_orientation():
    task = paper_variant(*STILL, name="still.toml")
    traj = plan(task)
    assert traj.summary.afp_divisions[0].n == 125  # the time term alone
    assert np.abs(traj.position_m - [-0.6, 0.6, 1.0]).max() < 1e-12
    check_guarantees(traj.columns(), task)


def test_same_position_different_time_only_no_motion():
    traj = plan(paper_variant(*STILL, ('kind = "rough"', 'kind = "free"'), name="still.toml"))
    assert np.ptp(traj.link_rad, axis=0).max() == 0
