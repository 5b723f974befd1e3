"""The time-optimal law's passes in C (irb6_plan._topp) against the numpy code they mirror
(irb6_plan.servo.topp.reachability inside ``_native.pure_python("_topp")``, the reference).

- real rows: those the servo's law solves on two examples (the vel/acc law and the law held
  under the jerk's cap), taken from timelaw's own functions;
- hostile rows: rows with c = 0 (bounding x alone, or nothing), speed bounds of +inf and 0,
  a single stage, no stage;
- the servo's output on two examples with and without the C passes;
- the buffers the C function refuses, by name.

Tolerances (tests/helpers.py): x = ṡ² [1/s²] by the kernel rule (KERNEL_ATOL, KERNEL_RTOL),
the servo's columns by the file rule (FILE_ATOL, FILE_RTOL) in their own units.
"""

import numpy as np
import pytest
from helpers import FILE_ATOL, FILE_RTOL, assert_agree, on_each_path

from irb6_plan import _native
from irb6_plan.servo import topp

EXAMPLES = ("workcell_table", "paper_example")


@pytest.fixture
def compiled():
    """The C module, failing where it was not built (skipped where IRB6_PLAN_PURE_PYTHON is set)."""
    yield from on_each_path("c", "python", "_topp", required=True, missing=(
        "irb6_plan._topp is not built: install with a C compiler and Python's headers, "
        "or set IRB6_PLAN_PURE_PYTHON=1 to test the pure-Python code only"))


def test_the_law_uses_the_c_module_where_built(compiled):
    assert topp._C is _native.load("_topp") and topp._C is not None and _native.status()["_topp"]


def _both(c, e, a, x_max, ds):
    """reachability on the C path and on the numpy path (the reference)."""
    x_c = topp.reachability(c, e, a, x_max, ds)
    with _native.pure_python("_topp"):
        x_np = topp.reachability(c, e, a, x_max, ds)
    return x_c, x_np


@pytest.fixture(scope="module")
def example_rows():
    """Per example, the (c, e, a, x_max, ds) of the law on the whole path at timelaw's own grid:
    the vel/acc law, and the law under the jerk's cap on ṡ² (as servo's 'fastest' timing solves)."""
    from irb6_plan.plan2 import plan
    from irb6_plan.servo import certificate, timelaw
    from irb6_plan.task_io import example_path, load_task

    rows, solve = [], topp.reachability
    try:
        topp.reachability = lambda *args: rows.append(args) or solve(*args)
        for name in EXAMPLES:
            task = load_task(example_path(name))
            geom = certificate.geometry(plan(task, verify=False, alternatives=False))
            grid = timelaw._grid(geom, 0, len(geom.s) - 1)
            for cap in (None, timelaw._jerk_cap(geom, task.limits)):
                timelaw._topp(geom, grid, task.limits, name, cap)
    finally:
        topp.reachability = solve
    return rows


def test_the_c_passes_give_numpys_x_on_the_rows_of_two_examples(compiled, example_rows):
    assert len(example_rows) == 2 * len(EXAMPLES)
    for k, (c, e, a, x_max, ds) in enumerate(example_rows):
        assert len(ds) >= 4000 and c.shape[1] == 20
        x_c, x_np = _both(c, e, a, x_max, ds)
        assert_agree(x_c, x_np, f"{EXAMPLES[k // 2]}, call {k % 2}")
        assert x_c[0] == x_c[-1] == 0.0 and np.all(x_c[1:-1] > 0)  # from rest to rest, moving between


def _hostile(rng, n: int, r: int = 6):
    """Random rows with every kind of hostile entry: c = 0 with e != 0 (x bounded alone) and with
    e = 0 (no bound), a stage whose rows all have c = 0, x_max +inf and 0 at some points."""
    c = rng.normal(size=(n, r)) * 10.0 ** rng.integers(-3, 3, (n, r))
    e = rng.normal(size=(n, r)) * 10.0 ** rng.integers(-3, 3, (n, r))
    c[rng.random((n, r)) < 0.2] = 0.0
    e[(c == 0) & (rng.random((n, r)) < 0.5)] = 0.0
    c[n // 2] = 0.0
    a = rng.uniform(0.5, 5.0, r)
    x_max = rng.uniform(1.0, 100.0, n + 1)
    x_max[rng.random(n + 1) < 0.2] = np.inf
    x_max[rng.random(n + 1) < 0.05] = 0.0
    ds = rng.uniform(1e-4, 1e-2, n)
    return c, e, a, x_max, ds


@pytest.mark.parametrize("n", [1, 2, 7, 300])
def test_the_c_passes_give_numpys_x_on_hostile_rows(compiled, rng, n):
    for _ in range(20):
        args = _hostile(rng, n)
        assert_agree(*_both(*args), f"{n} stages")
    c, e, a, x_max, ds = _hostile(rng, n)
    assert_agree(*_both(c, e, a, np.full(n + 1, np.inf), ds), "no speed bound")
    assert_agree(*_both(c, e, a, np.zeros(n + 1), ds), "zero speed bound")
    assert_agree(*_both(np.zeros_like(c), e, a, x_max, ds), "c = 0 everywhere")
    assert_agree(*_both(c[:, ::2], e[:, ::2], a[::2], x_max, ds), "strided arguments (copied)")


def test_no_stage_is_rest(compiled):
    x_c, x_np = _both(np.zeros((0, 3)), np.zeros((0, 3)), np.ones(3), np.zeros(1), np.zeros(0))
    assert_agree(x_c, x_np, "no stage")
    assert x_c.tolist() == [0.0]


def _stream(traj, pure: bool):
    from irb6_plan import servo

    if not pure:
        return servo.servo(traj, timing="fastest")
    with _native.pure_python("_topp"):
        return servo.servo(traj, timing="fastest")


@pytest.mark.parametrize("name", ["paper_example", "spherical_accurate"])
def test_servo_fastest_is_the_same_with_and_without_the_c_passes(compiled, name):
    """Two examples whose servo is short (the workcell's takes 1.5 s on both paths)."""
    from irb6_plan.plan2 import plan
    from irb6_plan.task_io import example_path, load_task

    traj = plan(load_task(example_path(name)), verify=False, alternatives=False)
    on_c, on_np = _stream(traj, False).columns(), _stream(traj, True).columns()
    assert list(on_c) == list(on_np)
    for col, v in on_np.items():
        assert_agree(on_c[col], v, f"{name}: {col}", atol=FILE_ATOL, rtol=FILE_RTOL)


def test_bad_buffers_are_refused_by_name(compiled):
    mod = topp._C
    n, r = 4, 3
    good = [np.zeros((n, r)), np.zeros((n, r)), np.ones(r), np.ones(n + 1), np.ones(n)]
    # rows that bound nothing (c = e = 0): x is the speed bound 1 between the two rests
    assert np.frombuffer(mod.reachability(*good)).tolist() == [0.0, 1.0, 1.0, 1.0, 0.0]
    cases = [
        (0, np.zeros((n, r), dtype=np.float32), r"c must be a C-contiguous float64 array of 2 dimensions"),
        (1, np.zeros((n, 2 * r))[:, ::2], r"e must be a C-contiguous float64"),
        (2, np.ones((1, r)), r"a must be a C-contiguous float64 array of 1 dimension "),
        (3, np.ones(2 * n + 2)[::2], r"x_max must be a C-contiguous float64"),
        (4, [1.0] * n, r"ds is not an array \(list\)"),
        (3, np.ones(n), r"shapes c \(N, R\), e \(N, R\), a \(R,\), x_max \(N \+ 1,\), ds \(N,\) with R >= 1; "
                        r"got c \(4, 3\), e \(4, 3\), a \(3,\), x_max \(4,\), ds \(4,\)"),
        (4, np.ones(n).astype(">f8"), r"ds must be a C-contiguous float64"),
    ]
    for k, bad, message in cases:
        args = list(good)
        args[k] = bad
        with pytest.raises(ValueError, match=message):
            mod.reachability(*args)
    with pytest.raises(ValueError, match="with R >= 1"):
        mod.reachability(np.zeros((n, 0)), np.zeros((n, 0)), np.ones(0), np.ones(n + 1), np.ones(n))
    with pytest.raises(TypeError, match=r"takes 5 arguments \(4 given\)"):
        mod.reachability(*good[:4])
