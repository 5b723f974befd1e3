"""The corrections table's order: largest first, equal sizes in path order, whatever the last
bits of the sizes are on a machine."""

from __future__ import annotations

import math

from irb6_plan.report import CORRECTION_TIE_M, _largest_first
from irb6_plan.summary import Correction


def _c(index: int, moved_m: float) -> Correction:
    return Correction(index, "AFP", 1, 0.0, moved_m, 0.0, ())


def test_equal_sizes_stay_in_path_order_whichever_is_larger_by_a_last_bit():
    # 2.5 tie units: a grid of CORRECTION_TIE_M (round()) puts these two into different cells
    # when one is larger by a last bit, so that the order followed the bits; it must not.
    half = 2.5 * CORRECTION_TIE_M
    bit = math.ulp(half) * 4
    for early, late in ((half - bit, half + bit), (half + bit, half - bit)):
        order = [c.index for c in _largest_first([_c(7, late), _c(3, early), _c(9, 1e-3)])]
        assert order == [9, 3, 7]


def test_sizes_farther_apart_than_the_tie_go_largest_first():
    rows = _largest_first([_c(1, 1e-6), _c(2, 3e-6), _c(3, 2e-6), _c(4, math.nan)])
    assert [c.index for c in rows] == [2, 3, 1, 4]
    # every row is at least the next one's size minus the tie
    sizes = [c.moved_m for c in rows if math.isfinite(c.moved_m)]
    assert all(a >= b - CORRECTION_TIE_M for a, b in zip(sizes, sizes[1:], strict=False))


def test_a_tie_is_measured_from_its_largest_not_chained():
    t = CORRECTION_TIE_M
    # 10t, 9.4t, 9.05t: all within t of the largest: one tie, in path order
    rows = _largest_first([_c(3, 10 * t), _c(1, 9.4 * t), _c(2, 9.05 * t)])
    assert [c.index for c in rows] == [1, 2, 3]
    # 8.7t is within t of 9.4t but not of 10t: its own group, after the tie (no chain of ties)
    rows = _largest_first([_c(3, 10 * t), _c(1, 9.4 * t), _c(2, 8.7 * t)])
    assert [c.index for c in rows] == [1, 3, 2]
