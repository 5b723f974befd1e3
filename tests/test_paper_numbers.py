"""The arithmetic that docs/paper-example.md and docs/model.md draw from the paper's own numbers.

Each number of the paper is typed in here by hand (Section 3: Θa5 jumps from −20357.896° at
fulcrum 377 to 6805.735° at fulcrum 900, 1283 fulcrums in all, ΔT = 0.004 s, T from 0 to 1 s,
DFW = 2°; formula (2) with k4 = −128, k5 = 19/32), and so are the lengths. The planner is not
used: these tests check the claims the docs make, not the code.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parent.parent

THETA_A5_377 = -20357.896  # deg, the paper's Θa5 at fulcrum 377
THETA_A5_900 = 6805.735  # deg, at fulcrum 900
TOTAL = 1283  # the paper's fulcrum count
JUMP_FROM, JUMP_TO = 377, 900
K4, K5 = -128.0, 19.0 / 32.0  # the paper's wrist transmissions
DFW = 2.0  # deg
RATIO = abs(K4 * (1 - K5))  # 52, formula (2)


def formula_2(xx_deg: float) -> int:
    """N = E(2·XX / |k4(1 − k5)·DFW|) (E: the integer part; a 1e-12 guard for exact quotients)."""
    return math.floor(2 * xx_deg / (RATIO * DFW) + 1e-12)


def test_ratio_is_52():
    assert RATIO == 52.0


def test_formula_2_on_the_jump_gives_exactly_523_parts():
    xx = THETA_A5_900 - THETA_A5_377
    assert xx == pytest.approx(27163.631, abs=1e-9)
    assert 2 * xx / (RATIO * DFW) == pytest.approx(522.377, abs=1e-3)
    n = formula_2(xx)
    assert n == 522  # AIFPs
    assert n + 1 == JUMP_TO - JUMP_FROM == 523  # N + 1 parts: the numbering counts every fulcrum
    # Reading "N parts" (N − 1 AIFPs) instead would give 522 ≠ 523.
    assert n != JUMP_TO - JUMP_FROM


def test_523_parts_need_xx_between_27144_and_27196():
    """N = 522 exactly when 522 ≤ 2·XX/104 < 523, that is 27144° ≤ XX < 27196°."""
    assert formula_2(27144.0) == 522 and formula_2(27143.99) == 521
    assert formula_2(27195.99) == 522 and formula_2(27196.0) == 523
    # The package's jump interval (358.56° of Θ'5, 0.016° of Θ'4) lies above: 525 parts.
    xx = abs(K4) * (K5 * 358.56 + 0.016)
    assert xx == pytest.approx(27252.608, abs=1e-6)
    assert formula_2(xx) + 1 == 525


def test_the_withdrawn_theta5_values_are_minus_theta_a5_over_76():
    """−89.549° and 267.867° are not printed in the paper: they are −Θa5/76 (|k4·k5| = 76),
    which leaves out the tilt term k4·Θ'4; and 27163.631/357.416 = 76 only undoes that division."""
    assert abs(K4 * K5) == 76.0
    assert -THETA_A5_377 / 76 == pytest.approx(267.867, abs=5e-4)
    assert -THETA_A5_900 / 76 == pytest.approx(-89.549, abs=5e-4)
    assert (THETA_A5_900 - THETA_A5_377) / 76 == pytest.approx(357.416, abs=5e-4)


def test_a_360_degree_roll_at_constant_tilt_is_not_the_printed_jump():
    """The paper says Θ'5 jumps by 360°. At constant Θ'4 that is 76·360° = 27360° of Θa5,
    196.369° more than printed; the print matches 360° only with a tilt change of 1.534°."""
    full = abs(K4 * K5) * 360.0
    assert full == 27360.0
    gap = full - (THETA_A5_900 - THETA_A5_377)
    assert gap == pytest.approx(196.369, abs=1e-6)
    assert gap / abs(K4) == pytest.approx(1.534, abs=5e-4)


def test_formula_1_time_term_gives_0_4_mm_and_125_intervals():
    dt, t0, t1 = 0.004, 0.0, 1.0
    length = math.dist((-0.60, 0.60, 1.0), (-0.65, 0.60, 1.0))
    spacing = 2 * dt / abs(t1 - t0) * length
    assert spacing == pytest.approx(0.0004, abs=1e-15)
    assert round(length / spacing) == 125
    # The Euler-angle terms allow far longer pieces: |ΔΨ| = 180° with DF = 60° needs only 2.
    assert math.ceil(180 / (2 * 60)) == 2


def uniform_solutions(limit: int = 2000):
    """(N, j, n) with 377 = 1 + j(N + 1) and 1283 = 1 + n + (n − 1)·N + 522, brute force."""
    out = []
    for big_n in range(0, limit):
        for j in range(1, 377):
            if 1 + j * (big_n + 1) != JUMP_FROM:
                continue
            for n in range(j + 1, 3 * TOTAL):
                if 1 + n + (n - 1) * big_n + (JUMP_TO - JUMP_FROM - 1) == TOTAL:
                    out.append((big_n, j, n))
    return out


def test_uniform_n_divisibility():
    # 377 = 1 + j(N + 1)  ->  j(N + 1) = 376 = 2³·47
    # 1283 = 1 + n + (n − 1)N + 522  ->  (n − 1)(N + 1) = 759 = 3·11·23
    assert JUMP_FROM - 1 == 376 == 2**3 * 47
    assert TOTAL - 1 - (JUMP_TO - JUMP_FROM - 1) - 1 == 759 == 3 * 11 * 23
    assert math.gcd(376, 759) == 1
    # So N + 1 = 1: the only uniform solution is N = 0, j = 376, n = 760 (checked by brute force).
    assert uniform_solutions() == [(0, 376, 760)]


def test_n_equal_0_cannot_give_the_jump_of_523_parts():
    """With N = 0 every regular interval moves Θa5 by less than 52° (else N ≥ 1). The jump
    interval holds the 360° of Θ'5 (76·360° of Θa5) plus such a regular motion, so its XX lies
    in (27308°, 27412°): formula (2) then gives 526 to 528 parts, never 523."""
    full = abs(K4 * K5) * 360.0
    lo, hi = full - RATIO, full + RATIO
    parts = {formula_2(x) + 1 for x in np.linspace(lo + 1e-6, hi - 1e-6, 20001)}
    assert parts == {526, 527, 528}
    assert JUMP_TO - JUMP_FROM not in parts


def test_with_125_intervals_no_uniform_n_fits_377_or_1283():
    n = 125
    # 1283: (n − 1)(N + 1) = 759 has no integer N.
    assert 759 % (n - 1) != 0
    # 377: j(N + 1) = 376 with j ≤ 124 needs j to divide 376: j = 47 or 94 ...
    js = [j for j in range(1, n) if 376 % j == 0]
    assert js == [1, 2, 4, 8, 47, 94]
    # ... which puts the jump at t = 0.376 s or 0.752 s (intervals of 1/125 s), not at t ≈ 0.5 s.
    assert [j / n for j in js[-2:]] == [0.376, 0.752]
    # With the jump in the interval from t = 0.496 s to 0.504 s (j = 62), the parts per regular
    # interval would be 376/62 = 6.06 before it and 383/62 = 6.18 after it: N must vary.
    assert 376 % 62 != 0 and (TOTAL - JUMP_TO) % 62 != 0
    assert 376 / 62 == pytest.approx(6.065, abs=1e-3)
    assert (TOTAL - JUMP_TO) / 62 == pytest.approx(6.177, abs=1e-3)


def test_theta4_at_p_is_minus_91():
    """Θ = 359° at P with l6 = 0: Θ = 90° + Θ'4 gives Θ'4 = −91° (the forward kinematics agrees)."""
    import irb6_plan as ip

    theta_p = 359.0 - 360.0
    theta4 = theta_p - 90.0
    assert theta4 == -91.0
    # Forward kinematics at Θ'1 = 135°, Θ'4 = −91° has the roll axis a = (c1c4, s1c4, −s4),
    # whose ZYZ angle Θ = atan2(√(ax² + ay²), az) is 1° (≡ −1°, the shorter representation).
    T = ip.forward_kinematics(np.deg2rad([135.0, -54.16, 28.90, theta4, 0.0]))
    euler = np.rad2deg(ip.matrix_to_euler_zyz(T[:3, :3], reference=np.deg2rad([135.0, -1.0, 0.0])))
    assert euler == pytest.approx([135.0, -1.0, 0.0], abs=1e-9)


def test_r2_by_hand():
    """R2 = √((l2 cos 40°)² + (l2 sin 40° + l3)²) + √((λ5 + λ6)² + l6²), example tool."""
    from irb6_plan import params

    l2, l3, l5, l6, lam6 = 0.455, 0.670, 0.095, 0.0, 0.16
    assert (params.IRB6.l2, params.IRB6.l3, params.IRB6.lambda5) == (l2, l3, l5)
    c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
    arm = math.sqrt((l2 * c) ** 2 + (l2 * s + l3) ** 2)
    r2 = arm + math.sqrt((l5 + lam6) ** 2 + l6**2)
    assert arm == pytest.approx(1.0236, abs=1e-4)
    assert r2 == pytest.approx(1.2786, abs=1e-4)


def test_docs_model_home_pose_snippet_runs(capsys):
    """docs/model.md's worked check prints the home flange position and roll axis it shows."""
    text = (ROOT / "docs" / "model.md").read_text()
    code = re.search(r"```python\n(.*?)\n```", text, re.S).group(1)
    assert len(code.splitlines()) == 3
    exec(compile(code, "docs/model.md", "exec"), {})
    printed = capsys.readouterr().out.strip()
    shown = code.splitlines()[-1].split("#", 1)[1].strip()
    assert printed == shown
    assert "[0.765 0.    1.155]" in printed
