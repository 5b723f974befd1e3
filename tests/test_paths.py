"""Segment shapes: end points, linearity in their own coordinates, lengths, chord distances."""

import math

import numpy as np
import pytest

from irb6_plan.paths import SegmentPath, distance_to_chord


def test_line():
    p = SegmentPath("line", np.array([0.0, 0, 0]), np.array([3.0, 4.0, 0]))
    assert p.length_m == 5.0
    assert p.point(0.5) == pytest.approx([1.5, 2.0, 0])
    assert p.max_sagitta(3) == 0.0


def test_cylindrical_is_linear_in_r_phi_z():
    p0, p1 = np.array([0.9, -0.3, 1.0]), np.array([0.3, 0.9, 1.1])
    p = SegmentPath("cylindrical", p0, p1)
    s = np.linspace(0, 1, 11)
    pts = p.point(s)
    r = np.hypot(pts[:, 0], pts[:, 1])
    phi = np.unwrap(np.arctan2(pts[:, 1], pts[:, 0]))
    assert np.diff(r, 2) == pytest.approx(np.zeros(9), abs=1e-12)
    assert np.diff(phi, 2) == pytest.approx(np.zeros(9), abs=1e-12)
    assert np.diff(pts[:, 2], 2) == pytest.approx(np.zeros(9), abs=1e-12)
    assert pts[0] == pytest.approx(p0) and pts[-1] == pytest.approx(p1)


def test_circle_length_by_hand():
    p = SegmentPath("cylindrical", np.array([1.0, 0, 0.5]), np.array([0, 1.0, 0.5]))
    assert p.length_m == pytest.approx(math.pi / 2, rel=1e-6)


def test_spherical_is_linear_in_rho_phi_polar():
    p0, p1 = np.array([0.85, 0.10, 1.05]), np.array([0.60, 0.55, 0.95])
    p = SegmentPath("spherical", p0, p1)
    pts = p.point(np.linspace(0, 1, 11))
    rho = np.linalg.norm(pts, axis=1)
    pol = np.arctan2(np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2])
    assert np.diff(rho, 2) == pytest.approx(np.zeros(9), abs=1e-12)
    assert np.diff(pol, 2) == pytest.approx(np.zeros(9), abs=1e-12)
    assert pts[-1] == pytest.approx(p1)


def test_equal_arc_length_spacing():
    p = SegmentPath("cylindrical", np.array([0.5, 0, 1.0]), np.array([0, 1.0, 1.0]))  # r varies
    s = p.s_at_length_fraction(np.linspace(0, 1, 9))
    pts = p.point(s)
    fine = p.point(np.linspace(0, 1, 20001))
    seg = np.linalg.norm(np.diff(fine, axis=0), axis=1)
    cum = np.concatenate([[0], np.cumsum(seg)])
    idx = [np.argmin(np.linalg.norm(fine - q, axis=1)) for q in pts]
    assert np.diff(cum[idx]) == pytest.approx(np.full(8, cum[-1] / 8), rel=2e-3)


def test_distance_to_chord_and_sphere():
    a, b = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    assert distance_to_chord(np.array([0.5, 3.0, 4.0]), a, b) == pytest.approx(5.0)
    assert distance_to_chord(np.array([0.0, 3.0, 4.0]), a, a) == pytest.approx(5.0)


def test_unknown_shape():
    with pytest.raises(ValueError, match="valid: 'line'"):
        SegmentPath("helix", np.zeros(3), np.ones(3))
