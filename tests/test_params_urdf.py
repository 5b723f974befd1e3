"""The model's numbers against docs/model.md, and the URDF against the parameters module."""

import math

import numpy as np
import pytest

from irb6_plan import params
from irb6_plan.urdf import JOINT_NAMES, build_urdf, link_to_urdf, urdf_limits, urdf_path, urdf_to_link


def test_lengths_are_model_md():
    # docs/model.md "Frames and lengths", typed in here by hand.
    assert (params.IRB6.l1, params.IRB6.l2, params.IRB6.l3, params.IRB6.lambda5) == (0.700, 0.455, 0.670, 0.095)


def test_limits_are_model_md_in_degrees():
    expected = [(-170, 170), (-130, -50), (-25, 40), (-92, 92), (-90, 270)]
    for i, (lo, hi) in enumerate(expected):
        assert math.degrees(params.IRB6.limits.lower[i]) == pytest.approx(lo, abs=1e-12)
        assert math.degrees(params.IRB6.limits.upper[i]) == pytest.approx(hi, abs=1e-12)
    # The Θ'5 window is 360° wide (paper).
    assert params.IRB6.limits.upper[4] - params.IRB6.limits.lower[4] == pytest.approx(2 * math.pi)


def test_transmissions_and_screw_home_lengths():
    assert (params.IRB6.k1, params.IRB6.k4, params.IRB6.k5) == (-158.0, -128.0, 19 / 32)
    # |k4 (1 - k5)| = 52, the paper's smallest orientation-to-actuator ratio.
    assert abs(params.IRB6.k4 * (1 - params.IRB6.k5)) == pytest.approx(52.0, abs=1e-12)
    # docs/model.md: L2(-90°) = 220.3374 mm, L3(0) = 183.8348 mm.
    assert params.IRB6.screws[2].home_length_mm == pytest.approx(220.3374, abs=1e-4)
    assert params.IRB6.screws[3].home_length_mm == pytest.approx(183.8348, abs=1e-4)


def test_joint_limits_validation():
    with pytest.raises(ValueError, match="joint 2"):
        params.JointLimits((0, 1, 0, 0, 0), (1, 0, 1, 1, 1))


def test_packaged_urdf_is_the_generated_one():
    """The committed URDF is exactly build_urdf()'s output (regenerate it if this fails)."""
    assert urdf_path().read_text() == build_urdf()


@pytest.mark.parametrize("robot", [params.IRB6, params.IRP6P], ids=lambda r: r.name)
def test_no_last_bit_reaches_the_urdf_limits_text(robot):
    """The <limit> numbers are written at 12 digits so that the committed file is the same on
    every machine: no limit may lie within 64 ulps of a 12-digit rounding boundary (numpy's
    SIMD transcendental functions are within 4 ulps of the correct result), or a last-bit
    difference between CPUs could flip its last written digit."""
    from decimal import Decimal

    from irb6_plan.urdf import URDF_LIMIT_DIGITS, link_velocity_limits_rad_s, urdf_limit_number

    assert URDF_LIMIT_DIGITS <= 15  # at 16 or 17 digits a double's last bit shows in the text
    qlo, qhi = urdf_limits(robot=robot)
    values = [*qlo, *qhi, *link_velocity_limits_rad_s(robot=robot)]
    for x in map(float, values):
        text = urdf_limit_number(x)
        assert len(Decimal(text).as_tuple().digits) <= URDF_LIMIT_DIGITS
        if float(text) == x:
            continue  # exactly representable in 12 digits (1.5, 3): rounds the same anywhere
        d = Decimal(abs(x))  # the double's exact value
        exp = d.adjusted() - URDF_LIMIT_DIGITS + 1  # the last written digit's place
        frac = (d / Decimal(10) ** exp) % 1  # where x lies between two 12-digit numbers
        margin = min(abs(frac - Decimal("0.5")), frac, 1 - frac) * Decimal(10) ** exp
        assert margin > 64 * Decimal(math.ulp(x)), (x, text, margin)
        # and the text parses back to within half a unit of its last digit
        assert abs(float(text) - x) <= 0.5 * 10.0 ** exp * (1 + 1e-9)


def test_yourdfpy_loads_and_validates_and_matches_params():
    import yourdfpy  # the test extra installs it; a missing one fails here
    robot = yourdfpy.URDF.load(str(urdf_path()), load_meshes=False, build_scene_graph=True)
    assert robot.validate()
    revolute = [j for j in robot.robot.joints if j.type == "revolute"]
    assert [j.name for j in revolute] == list(JOINT_NAMES)
    qlo, qhi = urdf_limits()
    axes = [(0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0)]
    for j, lo, hi, ax in zip(revolute, qlo, qhi, axes, strict=True):
        # written at 12 significant digits (urdf.URDF_LIMIT_DIGITS): |x| < 10 rad, so 5e-12
        assert j.limit.lower == pytest.approx(lo, abs=5e-12)
        assert j.limit.upper == pytest.approx(hi, abs=5e-12)
        assert tuple(j.axis) == ax
    offsets = {j.name: j.origin[:3, 3] for j in robot.robot.joints}
    assert offsets["joint2"] == pytest.approx([0, 0, params.IRB6.l1])
    assert offsets["joint3"] == pytest.approx([params.IRB6.l2, 0, 0])
    assert offsets["joint4"] == pytest.approx([params.IRB6.l3, 0, 0])
    assert offsets["flange_fixed"] == pytest.approx([params.IRB6.lambda5, 0, 0])
    # Every link has a visual so that meshcat can draw it.
    assert all(link.visuals for link in robot.robot.links)
    # yourdfpy's own forward kinematics at home: flange at (0.765, 0, 1.155) m.
    robot.update_cfg(link_to_urdf(np.deg2rad(params.IRB6.home_deg)))
    T = robot.get_transform("flange", "base")
    assert T[:3, 3] == pytest.approx([0.765, 0.0, 1.155], abs=1e-12)


def test_urdf_limits_bound_the_relative_angles():
    """URDF limits of q3 = Θ'3 − Θ'2 and q4 = Θ'4 − Θ'3 by hand: [25°, 170°], [−132°, 117°]."""
    qlo, qhi = np.rad2deg(urdf_limits())
    assert qlo[2] == pytest.approx(25.0) and qhi[2] == pytest.approx(170.0)
    assert qlo[3] == pytest.approx(-132.0) and qhi[3] == pytest.approx(117.0)


def test_joint_mapping_round_trip_and_hand_value(rng):
    t = rng.uniform(-3, 3, (100, 5))
    assert np.allclose(urdf_to_link(link_to_urdf(t)), t, atol=1e-15)
    q = link_to_urdf(np.deg2rad([10, -90, 5, -20, 30]))
    assert np.rad2deg(q) == pytest.approx([10, -90, 95, -25, 30])


def test_every_link_has_a_collision_primitive_equal_to_its_visual():
    import yourdfpy

    robot = yourdfpy.URDF.load(str(urdf_path()), load_meshes=False, build_scene_graph=True)
    for link in robot.robot.links:
        assert len(link.collisions) == 1, link.name
        c, v = link.collisions[0], link.visuals[0]
        assert np.allclose(c.origin, v.origin)
        for kind in ("box", "cylinder", "sphere"):
            a, b = getattr(c.geometry, kind), getattr(v.geometry, kind)
            assert (a is None) == (b is None)
            if a is not None:
                assert a == b


def test_urdf_joint_speeds_are_mrrocpp_link_speeds_not_placeholders():
    """1.5 rad/s per absolute link angle (MRROC++); the relative q3, q4 can reach 1.5 + 1.5."""
    import yourdfpy

    robot = yourdfpy.URDF.load(str(urdf_path()), load_meshes=False, build_scene_graph=True)
    vel = [j.limit.velocity for j in robot.robot.joints if j.type == "revolute"]
    assert vel == [1.5, 1.5, 3.0, 3.0, 1.5]
    text = urdf_path().read_text()
    assert "Coupled limits" in text and "-25 deg <= q2 + q3      <= 40 deg" in text
    assert "-92 deg <= q2 + q3 + q4 <= 92 deg" in text and "joint_max_velocity = 1.5" in text


def test_a_file_planned_for_one_arm_refuses_the_other():
    """params.planned_robot: the file's arm whatever is asked, unless another arm is asked for:
    then an error naming the file and both spellings of the way out."""
    from irb6_plan.errors import PlanError
    from irb6_plan.params import IRB6, IRP6P, planned_robot

    assert planned_robot(IRB6, None, where="p.csv") is IRB6
    assert planned_robot(IRP6P, "irp6p", where="p.csv") is IRP6P and planned_robot(IRB6, IRB6, where="p.csv") is IRB6
    with pytest.raises(PlanError, match=r"^robot='irp6p': p\.csv was planned for the irb6; drop robot= or use "
                                        r"robot='irb6'$"):
        planned_robot(IRB6, IRP6P, where="p.csv")
    with pytest.raises(PlanError, match=r"^--robot irb6: p\.csv was planned for the irp6p; drop --robot or use "
                                        r"--robot irp6p$"):
        planned_robot(IRP6P, "irb6", where="p.csv", option="--robot")
    with pytest.raises(ValueError, match="unknown robot model"):
        planned_robot(IRB6, "irb7", where="p.csv")
