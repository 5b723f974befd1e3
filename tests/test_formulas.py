"""Formulas (1), (2), (3) of the paper against its own numbers and hand calculations."""

import math

import numpy as np
import pytest

from irb6_plan import Tool
from irb6_plan.paths import SegmentPath
from irb6_plan.plan2 import (
    ORIENTATION_RATIO,
    afp_divisions,
    euler_travel,
    initial_divisions_accurate,
    initial_divisions_rough,
    r2_m,
)


def test_orientation_ratio_is_52():
    assert ORIENTATION_RATIO == pytest.approx(abs(-128 * (1 - 19 / 32)))
    assert ORIENTATION_RATIO == pytest.approx(52.0)


def test_formula_2_reproduces_the_papers_523_parts():
    """Θa5 jumps from −20357.896° (fulcrum 377) to 6805.735° (fulcrum 900): with DFW = 2°,
    E(2·27163.631 / (52·2)) = 522 AIFPs, i.e. 523 parts = 900 − 377."""
    xx = 6805.735 - (-20357.896)
    n = initial_divisions_rough(np.array([xx]), 2.0)[0]
    assert n == 522
    assert n + 1 == 900 - 377


def test_formula_2_integer_part_edges():
    # Exactly 3 (2·78/52 = 3) stays 3; just below goes to 2.
    assert initial_divisions_rough(np.array([78.0, 77.999]), 1.0).tolist() == [3, 2]
    assert initial_divisions_rough(np.array([0.0]), 2.0).tolist() == [0]


def test_r2_for_the_example_tool():
    """R2 = 1.2786 m for l6 = 0, λ6 = 0.16 m (hand calculation)."""
    hand = math.hypot(0.455 * math.cos(math.radians(40)), 0.455 * math.sin(math.radians(40)) + 0.67) + 0.255
    assert r2_m(Tool(0.0, 0.16)) == pytest.approx(hand, abs=1e-12)
    assert r2_m(Tool(0.0, 0.16)) == pytest.approx(1.2786, abs=5e-5)
    assert r2_m(Tool(0.1, 0.16)) == pytest.approx(hand - 0.255 + math.hypot(0.255, 0.1))


def test_formula_3_hand_value():
    """Formula (3) in consistent units: N = E(max(XX / (½·52·DFW), XL / (DP / (2 R2))))."""
    tool = Tool(0.0, 0.16)
    r2 = math.hypot(0.455 * math.cos(math.radians(40)), 0.455 * math.sin(math.radians(40)) + 0.67) + 0.255
    # The link term: a link step of 1° against DP/(2 R2) = 0.01 / (2·1.27864) rad.
    steps = np.deg2rad([[0.2, 1.0, 0.1, 0.0, 0.5]])
    assert initial_divisions_accurate(np.array([100.0]), steps, 2.0, 0.01, tool)[0] == math.floor(
        math.radians(1.0) / (0.01 / (2 * r2)))  # 34; the DFW term gives only E(100/52) = 1
    # A large DP leaves the DFW term: XY = ½·52·2 = 52 actuator degrees: 520/52 = 10.
    assert initial_divisions_accurate(np.array([520.0]), steps, 2.0, 10.0, tool)[0] == 10


def test_formula_3_never_divides_less_than_formula_2():
    rng = np.random.default_rng(3)
    xx = rng.uniform(0, 3000, 500)
    steps = rng.uniform(0, 0.2, (500, 5))
    for dp in (1e-5, 1e-3, 0.1, 10.0):
        acc = initial_divisions_accurate(xx, steps, 2.0, dp, Tool(0.05, 0.16))
        assert np.all(acc >= initial_divisions_rough(xx, 2.0))


def test_formula_1_time_term_gives_125_intervals_on_the_example():
    """2ΔT/|T_i − T_{i−1}|·l = 0.4 mm with ΔT = 0.004 s, T 0..1 s, l = 0.05 m: 125 pieces."""
    path = SegmentPath("line", np.array([-0.6, 0.6, 1.0]), np.array([-0.65, 0.6, 1.0]))
    e0 = np.deg2rad([135.0, -1.0, 0.0])
    e1 = np.deg2rad([137.2906, 1.0, 180.0])
    div = afp_divisions(path, euler_travel(e0, e1), 0.0, 1.0, 0.004, math.radians(60), 0.0002, 10**6)
    assert div.n == 125 and div.limiting == "time"
    assert div.terms["psi"] == pytest.approx(180 / 120)  # |ΔΨ| / 2DF


def test_formula_1_orientation_and_sagitta_terms():
    path = SegmentPath("line", np.zeros(3) + [0.8, 0, 1], np.array([0.8, 0, 1.0]))  # orientation only
    div = afp_divisions(path, np.deg2rad([0, 0, 100.0]), 0, 1, 10.0, math.radians(5), 1e-3, 10**6)
    assert div.n == 10  # |ΔΨ| / 2DF = 100 / 10
    # A circular arc of radius R = 0.9 m over 90°: the sagitta of n chords is R(1 − cos(π/4n)).
    arc = SegmentPath("cylindrical", np.array([0.9, 0, 1.0]), np.array([0, 0.9, 1.0]))
    dp = 2e-4
    n_hand = math.ceil((math.pi / 2) / (2 * math.acos(1 - (dp / 2) / 0.9)))
    div = afp_divisions(arc, np.zeros(3), 0, 1, 10.0, math.radians(60), dp, 10**6)
    assert div.limiting == "sagitta"
    assert abs(div.n - n_hand) <= 1
    assert arc.max_sagitta(div.n) <= dp / 2
    assert arc.max_sagitta(div.n - 1) > dp / 2
