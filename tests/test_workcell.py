"""The workcell: obstacles in the task, distances and collisions against checks by hand, the
certified bound, the planner's collision stage, the workpiece frame."""

import math
import tomllib

import numpy as np
import pytest
from helpers import PAPER_TEXT, line_task

from irb6_plan import CollisionError, TaskError, plan
from irb6_plan.task import Obstacle
from irb6_plan.task_io import parse_task, task_to_toml
from irb6_plan.workcell import Workcell, check_motion, shape_distance

# ----------------------------------------------------------------------------- by hand


def _tool_point_and_axis(theta_deg, lambda6):
    """O6 and the roll axis a, written out from docs/model.md (l6 = 0), not the package's code."""
    t1, t2, t3, t4, _ = np.deg2rad(theta_deg)
    r = 0.455 * math.cos(t2) + 0.67 * math.cos(t3) + 0.095 * math.cos(t4)
    p5 = np.array([math.cos(t1) * r, math.sin(t1) * r, 0.7 - 0.455 * math.sin(t2) - 0.67 * math.sin(t3)
                   - 0.095 * math.sin(t4)])
    a = np.array([math.cos(t1) * math.cos(t4), math.sin(t1) * math.cos(t4), -math.sin(t4)])
    return p5 + lambda6 * a, a


def _task(obstacles: str, extra_gen: str = "", text: str = PAPER_TEXT):
    text = text.replace('singular = "nearest"', 'singular = "nearest"\n' + extra_gen, 1) + obstacles
    return parse_task(tomllib.loads(text), "cell.toml")


def test_sphere_sphere_and_box_distances_by_hand():
    s1 = Obstacle("sphere", (0.0, 0.0, 0.0), radius_m=0.2)
    s2 = Obstacle("sphere", (1.0, 0.0, 0.0), radius_m=0.3)
    assert shape_distance(s1, s2) == pytest.approx(0.5, abs=1e-9)
    # A box 0.2 x 0.4 x 0.6 turned by 90° about z: its half extent along x is 0.2.
    box = Obstacle("box", (0.0, 0.0, 0.0), (0.0, 0.0, 90.0), size_m=(0.2, 0.4, 0.6))
    ball = Obstacle("sphere", (0.5, 0.0, 0.0), radius_m=0.1)
    assert shape_distance(box, ball) == pytest.approx(0.5 - 0.2 - 0.1, abs=1e-9)
    # Two axis-aligned unit boxes, corner to corner: sqrt(3) · 0.5 apart along the diagonal.
    b1 = Obstacle("box", (0.0, 0.0, 0.0), size_m=(1.0, 1.0, 1.0))
    b2 = Obstacle("box", (1.5, 1.5, 1.5), size_m=(1.0, 1.0, 1.0))
    assert shape_distance(b1, b2) == pytest.approx(math.sqrt(3) * 0.5, abs=1e-9)


def test_column_to_a_box_by_hand():
    """With the arm turned away (Θ'1 = −90°), the nearest link to a box beside the column is the
    column (a cylinder of radius 0.11 m about z0): the box's nearest edge (0.4, 0.2) is √0.2 m
    from the axis."""
    task = _task('\n[[obstacle]]\nshape = "box"\nname = "crate"\nposition = [0.5, 0.3, 0.4]\nsize = [0.2, 0.2, 0.2]\n')
    cell = Workcell(task)
    d = cell.distances(np.deg2rad([-90.0, -90.0, 0.0, 0.0, 0.0]))
    assert d.obstacle_m[0] == pytest.approx(math.sqrt(0.2) - 0.11, abs=1e-6)
    assert cell.obstacle_pairs[int(d.obstacle_pair[0])] == ("link1", "crate")


@pytest.mark.parametrize("theta_deg", [(30.0, -70.0, 15.0, -40.0, 100.0), (135.0, -54.16, 28.9, -91.0, 0.0)])
def test_a_pose_built_to_touch_a_sphere_and_one_clear_of_it(theta_deg):
    """A sphere on the tool's axis beyond the tool point: gap 10 mm -> distance 0.01 m, no
    collision; pushed 2 mm into the tool's end -> distance ≈ −0.002 m, collision; 1 µm either side of
    touching -> distance ≈ 0, contact only when it overlaps."""
    o6, a = _tool_point_and_axis(theta_deg, 0.16)
    r = 0.05
    theta = np.deg2rad(theta_deg)
    for gap, colliding in ((0.01, False), (-0.002, True), (1e-6, False), (-1e-6, True)):
        c = o6 + (r + gap) * a
        where = ", ".join(repr(float(v)) for v in c)
        task = _task(f'\n[[obstacle]]\nshape = "sphere"\nname = "ball"\nposition = [{where}]\nradius = {r}\n')
        cell = Workcell(task)
        d = cell.distances(theta)
        assert d.obstacle_m[0] == pytest.approx(gap, abs=1e-8)
        assert cell.obstacle_pairs[int(d.obstacle_pair[0])] == ("tool", "ball")
        assert bool(cell.collisions(theta)[0]) is colliding


def test_the_displacement_bound_holds_on_random_motions(rng):
    """Every geometry's bounding points move no further than Σ R_i |ΔΘ'_i| (sampled check of
    the certified bound on the corners of each primitive)."""
    task = _task('\n[[obstacle]]\nshape = "sphere"\nposition = [2.0, 2.0, 2.0]\nradius = 0.1\n')
    cell = Workcell(task)
    from irb6_plan import IRB6

    lo, hi = IRB6.limits.lower_array, IRB6.limits.upper_array
    corners = {}
    for g in cell.geom.geometryObjects:
        if g.name.startswith("obstacle") or g.name == "base":
            continue
        shape = type(g.geometry).__name__
        if shape == "Box":
            h = np.asarray(g.geometry.halfSide)
        else:  # a cylinder: its bounding box in its own frame
            h = np.array([g.geometry.radius, g.geometry.radius, g.geometry.halfLength])
        corners[g.name] = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    worst = 0.0
    for _ in range(200):
        ta = rng.uniform(lo, hi)
        tb = np.clip(ta + rng.normal(0, 0.05, 5), lo, hi)
        pa, pb = cell.placements(ta), cell.placements(tb)
        bound = float(cell.bound_m(tb - ta))
        for name, pts in corners.items():
            xa = pts @ pa[name][:3, :3].T + pa[name][:3, 3]
            xb = pts @ pb[name][:3, :3].T + pb[name][:3, 3]
            moved = float(np.max(np.linalg.norm(xb - xa, axis=1)))
            worst = max(worst, moved / bound)
            assert moved <= bound * (1 + 1e-12), name
    assert worst > 0.3  # the bound is not vacuous


# ----------------------------------------------------------------------------- the planner

BALL_UNDER_P = '\n[[obstacle]]\nshape = "sphere"\nname = "ball"\nposition = [-0.62, 0.6, {z}]\nradius = 0.1\n'


def test_a_task_clear_of_an_obstacle_plans_with_its_clearances_reported():
    task = _task(BALL_UNDER_P.format(z=0.55), "clearance = 0.01")
    traj = plan(task)
    c = traj.summary.clearance
    assert c.min_m > 0.01 and c.motion_min_m > 0.01 and c.violations == ()
    assert traj.clearance_m.min() == pytest.approx(c.min_m)
    assert c.min_index == int(np.argmin(traj.clearance_m)) + 1
    cols = traj.columns()
    assert list(cols)[-2:] == ["clearance_m", "off_path"]  # off_path: appended after every other column
    # Independent check of the smallest clearance: the wrist housing (a cylinder of radius
    # 0.045 m about the tilt axis, 0.1 m long) over the ball; by brute force on its surface.
    k = c.min_index - 1
    assert c.min_pair[1] == "ball"
    pose = Workcell(task).placements(traj.link_rad[k])[c.min_pair[0]]
    centre = np.array([-0.62, 0.6, 0.55])
    local = pose[:3, :3].T @ (centre - pose[:3, 3])
    assert c.min_m <= np.linalg.norm(local) - 0.1 + 1e-9


def test_without_obstacles_the_csv_has_nan_clearance_and_the_summary_none():
    task = _task("")
    traj = plan(task, verify=False)
    assert traj.summary.clearance is None
    assert np.isnan(traj.clearance_m).all()


def test_a_fulcrum_in_collision_stops_the_run_naming_obstacle_link_and_time():
    task = _task(BALL_UNDER_P.format(z=0.65))
    with pytest.raises(CollisionError, match=r"fulcrum 1 \(MFP, t = 0\.000000 s\): link4 is -?[0-9.e-]+ m from "
                                             r"obstacle 'ball'") as exc:
        plan(task)
    assert exc.value.violations[0]["pair"] == ["link4", "ball"]


def test_a_motion_through_an_obstacle_between_clear_fulcrums_is_found():
    """A free line whose fulcrums stand on both sides of a thin plate: every fulcrum is clear,
    the motion between the two across it is not."""
    down = '{ euler = ["auto", 180.0, 0.0] }'
    task, text = line_task((0.6, -0.3, 0.8), (0.6, 0.3, 0.8), kind="free", dt=0.5, df=360.0, dp=1.0, ori0=down,
                           ori1=down)
    assert len(plan(task, verify=False)) == 2  # the two MFPs: the arm swings about the column between them
    plate = '\n[[obstacle]]\nshape = "box"\nname = "plate"\nposition = [0.65, 0.0, 0.8]\nsize = [0.5, 0.002, 0.4]\n'
    t = parse_task(tomllib.loads(text + plate), "plate.toml")
    with pytest.raises(CollisionError, match=r"the motion between fulcrums \d+ and \d+ .* obstacle 'plate'"):
        plan(t)
    rep = plan(t, on_collision="report", verify=False)
    v = rep.summary.clearance.violations
    assert v and v[0].where == "motion"
    assert rep.clearance_m.min() > 0  # every fulcrum itself clear


def test_check_motion_certifies_what_dense_sampling_sees(rng):
    """Where check_motion certifies an interval clear with a lower bound L, no sample of the
    motion (linear in actuators) comes closer than L."""
    from irb6_plan.actuators import from_actuators, to_actuators

    task = _task(BALL_UNDER_P.format(z=0.5))
    traj = plan(task, verify=False)
    cell = Workcell(task)
    mc = check_motion(cell, traj.t_s, traj.link_rad, 0.0)
    rows = rng.choice(len(traj) - 1, 40, replace=False)
    act = to_actuators(traj.link_rad)
    s = np.linspace(0, 1, 21)[:, None]
    for r in rows:
        th = from_actuators(act[r] + s * (act[r + 1] - act[r]))
        assert cell.distances(th).obstacle_m.min() >= mc.interval_lower_m[r] - 1e-9


# ----------------------------------------------------------------------------- the task


def test_obstacles_frame_clearance_round_trip_through_toml():
    extra = ('\n[frame]\nposition = [0.1, -0.2, 0.05]\nrpy_deg = [0.0, 0.0, 15.0]\n'
             '\n[[obstacle]]\nshape = "cylinder"\nname = "post"\nposition = [0.3, 0.4, 0.5]\n'
             'rpy_deg = [90.0, 0.0, 0.0]\n'
             'radius = 0.05\nlength = 0.4\nattached = "workpiece"\n'
             '\n[[obstacle]]\nshape = "box"\nposition = [1.0, 0.0, 0.2]\nsize = [0.1, 0.2, 0.3]\n')
    task = _task(extra, "clearance = 0.02")
    assert task.generation.clearance_m == 0.02 and task.frame.rpy_deg == (0.0, 0.0, 15.0)
    assert task.obstacles[0].attached == "workpiece" and task.obstacles[1].name == "obstacle[1]"
    again = parse_task(tomllib.loads(task_to_toml(task)), "cell.toml")
    assert again == task


@pytest.mark.parametrize("extra, key, value", [
    ('[[obstacle]]\nshape = "cone"\nposition = [0, 0, 0]\n', "obstacle[0].shape", "'cone'"),
    ('[[obstacle]]\nshape = "box"\nposition = [0, 0, 0]\n', "obstacle[0].size", None),
    ('[[obstacle]]\nshape = "box"\nposition = [0, 0, 0]\nsize = [1, 0, 1]\n', "obstacle[0].size[1]", "0.0"),
    ('[[obstacle]]\nshape = "sphere"\nposition = [0, 0]\nradius = 1\n', "obstacle[0].position", "[0, 0]"),
    ('[[obstacle]]\nshape = "sphere"\nposition = [0, 0, 0]\nradius = -1\n', "obstacle[0].radius", "-1.0"),
    ('[[obstacle]]\nshape = "sphere"\nposition = [0, 0, 0]\nradius = 1\nlength = 2\n', "obstacle[0].length", "2"),
    ('[[obstacle]]\nshape = "cylinder"\nposition = [0, 0, 0]\nradius = 1\n', "obstacle[0].length", None),
    ('[[obstacle]]\nshape = "sphere"\nposition = [0, 0, 0]\nradius = 1\nrpy_deg = [0, "x", 0]\n',
     "obstacle[0].rpy_deg[1]", "'x'"),
    ('[[obstacle]]\nshape = "sphere"\nposition = [0, 0, 0]\nradius = 1\nattached = "floor"\n',
     "obstacle[0].attached", "'floor'"),
    ('[frame]\nrpy_deg = [0, 0, 0]\n', "frame.position", None),
    ('[frame]\nposition = [0, 0, 0]\nyaw = 3\n', "frame.yaw", "3"),
])
def test_bad_workcell_keys_name_file_key_value(extra, key, value):
    with pytest.raises(TaskError) as exc:
        _task("\n" + extra)
    assert exc.value.file == "cell.toml" and exc.value.key == key
    if value is not None:
        assert repr(exc.value.value) == value


def test_bad_clearance_and_tool_radius():
    with pytest.raises(TaskError, match="generation.clearance"):
        _task("", "clearance = -0.1")
    with pytest.raises(TaskError, match="tool.radius"):
        parse_task(tomllib.loads(PAPER_TEXT.replace("lambda6 = 0.16", "lambda6 = 0.16\nradius = 0")), "x.toml")


# ----------------------------------------------------------------------------- the workpiece frame


def _framed(frame: str):
    return parse_task(tomllib.loads(PAPER_TEXT + "\n[frame]\n" + frame), "framed.toml")


def test_a_translated_frame_moves_the_mfps_by_hand():
    traj = plan(_framed("position = [0.0, 0.0, 0.05]\n"), verify=False)
    mfp = traj.kind == "MFP"
    assert traj.position_m[mfp] == pytest.approx(np.array([[-0.60, 0.60, 1.05], [-0.65, 0.60, 1.05]]), abs=1e-12)
    # Cartesian orientations keep their angles under a translation (P's Φ satisfies the constraint as given).
    e = np.rad2deg(traj.euler_rad[0])
    assert [math.remainder(a - b, 360) for a, b in zip(e, (135.0, 359.0, 0.0), strict=True)] == pytest.approx(
        [0, 0, 0], abs=1e-9)
    assert np.all(np.abs(traj.position_m[:, 2] - 1.05) < 1e-6)  # the whole path moved up 5 cm


def test_a_yawed_frame_turns_the_mfps_and_their_orientations_by_hand():
    yaw = 10.0
    traj = plan(_framed(f"position = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, {yaw}]\n"), verify=False)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    by_hand = np.array([[c * x - s * y, s * x + c * y, z] for x, y, z in ((-0.60, 0.60, 1.0), (-0.65, 0.60, 1.0))])
    mfp = np.flatnonzero(traj.kind == "MFP")
    assert traj.position_m[mfp] == pytest.approx(by_hand, abs=1e-12)
    # R = Rz(10°)·R(135°, 359°, 0°) = R(145°, 359°, 0°): Φ turns by the yaw, Θ and Ψ stay.
    e = np.rad2deg(traj.euler_rad[mfp[0]])
    assert math.remainder(e[0] - 145.0, 360) == pytest.approx(0, abs=1e-9)
    assert math.remainder(e[1] - 359.0, 360) == pytest.approx(0, abs=1e-9)
    assert math.remainder(e[2], 360) == pytest.approx(0, abs=1e-9)
    assert np.rad2deg(traj.link_rad[mfp[0], 0]) == pytest.approx(145.0, abs=1e-9)  # Θ'1 follows


def test_obstacles_attached_to_the_workpiece_move_with_it_and_base_ones_do_not():
    task = _framed("position = [1.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 90.0]\n")
    from dataclasses import replace

    task = replace(task, obstacles=(Obstacle("sphere", (0.1, 0.0, 0.0), radius_m=0.01, name="w", attached="workpiece"),
                                    Obstacle("sphere", (0.1, 0.0, 0.0), radius_m=0.01, name="b")))
    pl = Workcell(task).placements(np.deg2rad([0.0, -90.0, 0.0, 0.0, 0.0]))
    assert pl["obstacle:w"][:3, 3] == pytest.approx([1.0, 0.1, 0.0], abs=1e-12)
    assert pl["obstacle:b"][:3, 3] == pytest.approx([0.1, 0.0, 0.0], abs=1e-12)


# ----------------------------------------------------------------------------- the example and the scene


def test_the_workcell_example_keeps_its_clearance_from_both_obstacles():
    from helpers import PAPER_PATH

    from irb6_plan.task_io import load_task

    task = load_task(PAPER_PATH.parent / "workcell_table.toml")
    assert task.obstacles and task.frame is not None and task.generation.clearance_m == 0.01
    traj = plan(task)
    c = traj.summary.clearance
    assert c.min_m > 0.01 and c.motion_min_m > 0.01 and c.tool_arm_min_m > 0.01
    cell = Workcell(task)
    near = {cell.obstacle_pairs[int(k)][1] for k in cell.distances(traj.link_rad).obstacle_pair}
    assert near == {"table", "pillar"}  # each obstacle is the nearest somewhere


def test_clearance_colours_by_hand():
    from irb6_plan.viewer import clearance_colours

    rgb = clearance_colours(np.array([0.0, 0.01, 0.06, 0.11, 0.5, np.nan]), 0.01)
    want = np.array([[1, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 1, 0], [0.5, 0.5, 0.5]]).T
    assert np.abs(rgb - want).max() < 1e-12


def test_the_scene_draws_obstacles_the_workpiece_frame_and_clearance_colours(tmp_path):
    import base64
    import json
    import re

    import umsgpack
    from helpers import PAPER_PATH

    from irb6_plan.task_io import load_task
    from irb6_plan.viewer import SceneData, write_html

    traj = plan(load_task(PAPER_PATH.parent / "workcell_table.toml"))
    out = write_html(SceneData.from_trajectory(traj), tmp_path / "cell.html", animate=False)
    blob = re.search(r"var commands = (\[.*?\]);", out.read_text(), re.S).group(1)
    cmds = [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(blob)]
    paths = {c.get("path", "") for c in cmds}
    for part in ("/meshcat/workcell/obstacles/table", "/meshcat/workcell/obstacles/pillar",
                 "/meshcat/workcell/workpiece_frame", "/meshcat/trajectory/clearance"):
        assert part in paths, part
    table = [c for c in cmds if c.get("path") == "/meshcat/workcell/obstacles/table" and c["type"] == "set_transform"]
    # The table's centre: the workpiece frame (0.6, 0, 0) turned 10°, then (0, 0, 0.6) in it.
    assert np.array(table[0]["matrix"]).reshape(4, 4).T[:3, 3] == pytest.approx([0.6, 0.0, 0.6], abs=1e-6)


def test_a_collision_names_the_obstacle_link_and_distance_of_its_own_fulcrum(tmp_path):
    """A sphere on the path, met long after the first fulcrum: the message names that sphere,
    the body that comes too near it and its own distance, and every violation reported
    carries the pair and distance of its own fulcrum (not of fulcrum 1)."""
    from pathlib import Path

    text = Path("examples/workcell_table.toml").read_text() + (
        '\n[[obstacle]]\nshape = "sphere"\nname = "blob"\nposition = [0.0, 0.0, 0.80]\nradius = 0.03\n'
        'attached = "workpiece"\n')
    task = parse_task(tomllib.loads(text), "blob.toml")
    with pytest.raises(CollisionError, match=r"tool is [0-9.e-]+ m from obstacle 'blob'"):
        plan(task, verify=False)
    traj = plan(task, verify=False, on_collision="report")
    vs = traj.summary.clearance.violations
    assert len({v.distance_m for v in vs}) > 1 and any(v.pair == ("tool", "blob") for v in vs)


def _nearest_in(kind: str, dims, M, x):
    """The point of a solid box (half sides) or cylinder (radius, half length about z) placed
    at M (4, 4) nearest to x."""
    y = M[:3, :3].T @ (x - M[:3, 3])
    if kind == "box":
        y = np.clip(y, -np.asarray(dims), dims)
    else:
        r, h = dims
        y[2] = min(max(y[2], -h), h)
        y[:2] *= min(1.0, r / math.hypot(y[0], y[1]))
    return M[:3, :3] @ y + M[:3, 3]


def _support(kind: str, dims, M, n):
    """max over the solid of n·x: the box's or the cylinder's support function."""
    m = M[:3, :3].T @ n
    if kind == "box":
        return n @ M[:3, 3] + np.abs(m) @ np.asarray(dims)
    r, h = dims
    return n @ M[:3, 3] + h * abs(m[2]) + r * math.hypot(m[0], m[1])


def _distance_bracket(a, Ma, b, Mb, steps=200):
    """Lower and upper bounds [m] on the distance of two disjoint convex solids: alternating
    projections give a point of each (their distance is an upper bound), and the plane normal
    to the segment between them separates the solids by at least the gap of their support
    functions (a lower bound)."""
    x = Ma[:3, 3].copy()
    for _ in range(steps):
        y = _nearest_in(*b, Mb, x)
        x = _nearest_in(*a, Ma, y)
    upper = float(np.linalg.norm(y - x))
    n = (y - x) / upper
    return -_support(*b, Mb, -n) - _support(*a, Ma, n), upper


def test_an_obstacle_distance_agrees_with_the_exact_one():
    """The example's wrist housing (a cylinder r 0.045 m, length 0.1 m) against its pillar (r
    0.08 m, length 1 m), at a pose of its line where GJK at coal's default tolerance (1e-6) was
    9.5e-7 m off: the distance agrees with the exact one, bracketed to 1e-12 m by projections
    and a separating plane, within the file tolerance."""
    from helpers import FILE_ATOL, PAPER_PATH

    from irb6_plan.task_io import load_task

    cell = Workcell(load_task(PAPER_PATH.parent / "workcell_table.toml"))
    theta = np.array([0.2012848832, -2.004414834, 0.2136422345, math.pi / 3, 0.0])
    d = cell.distances(theta)
    assert cell.obstacle_pairs[int(d.obstacle_pair[0])] == ("link4", "pillar")
    pose = cell.placements(theta)
    lower, upper = _distance_bracket(("cylinder", (0.045, 0.05)), pose["link4"],
                                     ("cylinder", (0.08, 0.5)), pose["obstacle:pillar"])
    assert 0 <= upper - lower < 1e-12
    assert lower - FILE_ATOL <= d.obstacle_m[0] <= upper + FILE_ATOL
