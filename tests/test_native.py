"""The optional C speedups against the pure-Python code they mirror, value for value.

Each compiled module must be built where IRB6_PLAN_PURE_PYTHON is not set: a test fails
rather than let a broken build fall back unnoticed.
"""

import io
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import _native

PURE = _native.PURE_PYTHON


def _built(name: str):
    mod = _native.load(name)
    if mod is None:
        assert PURE, (f"irb6_plan.{name} is not built: install with a C compiler and Python's headers, "
                      "or set IRB6_PLAN_PURE_PYTHON=1 to test the pure-Python code only")
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the compiled module is not in use")
    return mod


def _csv17():
    return _built("_csv17")


def _check():
    return _built("_check")


def test_the_csv_and_check_modules_are_built_unless_turned_off():
    assert _native.status()["_csv17"] is (not PURE) and _native.status()["_check"] is (not PURE)


def _ties(rng, per_j=4000):
    """Exact decimal ties at the 17th significant digit: N / 2^j (N odd) in
    [10^(17-j), 10^(18-j)) has 18 significant digits, the last a 5."""
    out = []
    for j in range(2, 18):
        lo, hi = 10 ** (17 - j) * 2 ** j, min(10 ** (18 - j) * 2 ** j, 2 ** 53)
        n = rng.integers(lo // 2, hi // 2, per_j) * 2 + 1
        out += [float(int(v)) / 2 ** j for v in n]
    # ties at 10^16..10^17 (N + 0.5 needs 2^-1 resolution: below 2^53 only) and their neighbours
    out += [float(v) + 0.5 for v in rng.integers(2 ** 52, 2 ** 53 - 1, per_j)]
    return np.array(out)


def _values(rng, n=200_000):
    powers = 10.0 ** np.arange(-330, 309, dtype=float)
    sets = [
        rng.integers(0, 2 ** 64, n, dtype=np.uint64).view(np.float64),  # every exponent, NaN payloads
        rng.normal(size=n) * 10.0 ** rng.integers(-40, 45, n),
        rng.uniform(-400.0, 400.0, n),  # degrees
        rng.normal(size=n) * 1e-16,  # residuals
        powers, np.nextafter(powers, np.inf), np.nextafter(powers, 0.0), -powers,
        np.nextafter(1e16, 0) * (1 + np.arange(64) * 2.0 ** -52),
        np.nextafter(1e17, 0) * (1 - np.arange(64) * 2.0 ** -52),
        np.array([0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, 5e-324, -5e-324, 2.2250738585072014e-308,
                  1.7976931348623157e308, 0.1, 0.3, 1 / 3, 2 / 3, 0.5, 1.0, 9.9999999999999995e-5, 1e-4, 1e-5]),
        _ties(rng), np.nextafter(_ties(rng), np.inf), np.nextafter(_ties(rng), -np.inf),
        rng.integers(-2 ** 62, 2 ** 62, n).astype(np.float64),
    ]
    return np.concatenate(sets)


def test_g17_is_cpythons_format_on_every_kind_of_value(rng):
    """%.17g of about 1.6 million values (random bits, every decade, ties to even, the
    neighbours of powers of ten and of 10^16 and 10^17, zeros, inf, NaN, subnormals) equals
    CPython's ``'%.17g' % x``."""
    mod = _csv17()
    x = _values(rng)
    mine = mod.format_rows([x], 0, len(x)).decode().split("\n")[:-1]
    ref = ["%.17g" % v for v in x.tolist()]
    bad = [(r, m) for r, m in zip(ref, mine, strict=True) if r != m]
    assert not bad, bad[:5]
    assert [mod.g17(v) for v in x[:1000].tolist()] == ref[:1000]


def test_format_rows_joins_cells_as_the_pure_writer(rng):
    from irb6_plan import formatting

    mod = _csv17()
    n = 9000
    cols = {"t_s": rng.normal(size=n), "state": np.array(["", "stretched", "ż+ó"] * 3000),
            "k": np.arange(n), "big": np.array([0, -1, 2 ** 63 - 1, -2 ** 63, 10, -10] * 1500),
            "ok": np.arange(n) % 2 == 0,
            "strided": rng.normal(size=2 * n)[::2],
            "f32": np.tile(np.array([1.0, 2.0, 2.0, -0.0], dtype=np.float32), n // 4),
            "f16": rng.normal(size=n).astype(np.float16), "f32_const": np.full(n, 0.1, dtype=np.float32),
            "big_endian": rng.normal(size=n).astype(">f8"), "zero": np.zeros(n), "minus_zero": np.full(n, -0.0),
            "nan": np.full(n, np.nan), "e22": np.full(n, 1e22), "k_const": np.full(n, -7),
            "steps": np.repeat(rng.normal(size=n // 3000), 3000)}  # constant over some blocks, not others
    for block in (1, 7, 4096, 100_000):
        c_buf = io.BytesIO()
        formatting.write_csv_columns(c_buf, cols, block)
        with _native.pure_python("_csv17"):
            p_buf = io.BytesIO()
            formatting.write_csv_columns(p_buf, cols, block)
        assert formatting._CSV17 is mod and _native.status()["_csv17"]
        assert c_buf.getvalue() == p_buf.getvalue(), block


def test_a_table_formatted_on_threads_is_the_csv_cell_by_cell(rng):
    """From formatting.PARALLEL_ROWS rows on, the C rows are formatted a few blocks at once on
    threads: the text is each cell's '%.17g' % x (Python's own formatting, the oracle) or str,
    joined row by row, in order; hard values included (subnormals, 0.1, 1e22, -0.0, NaN, ties)."""
    from irb6_plan import formatting

    _csv17()
    n = formatting.PARALLEL_ROWS + 4099
    hard = np.array([5e-324, -2.2250738585072014e-308, 0.1, 1e22, -0.0, 0.0, np.nan, np.inf, 1e16, 1e17,
                     9007199254740993.0, 0.5, 2.5e-5, 123456789012345678.0])
    x = np.where(rng.random(n) < 0.2, rng.choice(hard, n), rng.normal(size=n) * 10.0 ** rng.integers(-40, 40, n))
    cols = {"x": x, "k": np.arange(n) - 5, "s": np.array(["", "stretched"])[np.arange(n) % 2],
            "c": np.full(n, 0.1)}
    buf = io.BytesIO()
    formatting.write_csv_columns(buf, cols, 4096)
    rows = (f"{'%.17g' % a},{k},{s},0.10000000000000001" for a, k, s in zip(x.tolist(), range(-5, n - 5),
                                                                           cols["s"].tolist(), strict=True))
    assert buf.getvalue().decode() == "x,k,s,c\n" + "\n".join(rows) + "\n"


def test_float32_columns_are_their_values_on_both_paths(csv_writer):
    """A float32 column that alternates is not taken for a constant one (its bits compared at
    its own width), and its cells are '%.17g' of its values."""
    from irb6_plan import formatting

    v = np.array([1.0, 2.0] * 5, dtype=np.float32)
    for block in (3, 4096):
        buf = io.BytesIO()
        formatting.write_csv_columns(buf, {"a": v}, block)
        assert buf.getvalue() == b"a\n" + b"1\n2\n" * 5


def test_columns_of_other_lengths_are_refused_on_both_paths(csv_writer):
    from irb6_plan import formatting

    for cols, what in (({"a": np.zeros(20), "b": np.zeros(17)}, "'b': 17 rows, the first column has 20"),
                       ({"a": np.zeros(3), "b": np.array(["x", "y"])}, "'b': 2 rows"),
                       ({"a": np.float64(1.0)}, "'a': 0-dimensional"),
                       ({"a": np.zeros((2, 2))}, "'a': 2-dimensional")):
        with pytest.raises(ValueError, match=what):
            formatting.write_csv_columns(io.BytesIO(), cols)


def test_format_rows_refuses_what_it_cannot_format():
    mod = _csv17()
    with pytest.raises(TypeError, match="column 1"):
        mod.format_rows([np.zeros(3), np.zeros(3, dtype=np.float32)], 0, 3)
    with pytest.raises(TypeError, match="column 0"):
        mod.format_rows([np.zeros(3, dtype=np.uint64)], 0, 3)
    assert mod.format_rows([np.array([3, -2 ** 63]), np.array([0.5, 2.0])], 0, 2) == b"3,0.5\n-9223372036854775808,2\n"
    with pytest.raises(TypeError, match="column 0 row 1"):
        mod.format_rows([["a", 2, "c"]], 0, 3)
    with pytest.raises(ValueError, match="column 0 has 2 rows"):
        mod.format_rows([np.zeros(2)], 0, 3)
    with pytest.raises(ValueError, match="rows"):
        mod.format_rows([np.zeros(2)], 2, 1)
    with pytest.raises(ValueError, match="contiguous"):
        mod.format_rows([np.zeros(4)[::2]], 0, 2)  # not contiguous: the caller copies
    assert mod.format_rows([], 0, 2) == b"\n\n"
    assert mod.format_rows([np.zeros(3)], 1, 1) == b""


def test_call_rows_collects_each_calls_result_and_the_watched_arrays():
    """call_rows on a hand-made function: each row passed in x, the result and a watched array
    (strided, updated in place by the call) copied row by row; its refusals and a raised error."""
    mod = _check()
    x, state = np.empty(2), np.zeros((3, 2))
    watched = state.T  # a strided view, as a binding's column-major matrix is

    def fn(a, v, b):
        state[:] = v.sum() * np.arange(6.0).reshape(3, 2)
        return np.array([[a * v[0], b * v[1]]])

    q = np.array([[1.0, 2.0], [3.0, -4.0], [0.5, 0.25]])
    out, dest = np.empty((3, 2)), np.empty((3, 2, 3))
    mod.call_rows(fn, (2.0, x, -1.0), x, q, out, [(watched, dest)])
    assert np.array_equal(out, q * [2.0, -1.0])
    assert np.array_equal(dest, q.sum(axis=1)[:, None, None] * np.arange(6.0).reshape(3, 2).T)
    mod.call_rows(fn, (1.0, x, 1.0), x, q[:0], None, ())
    with pytest.raises(ValueError, match="x must be one of args"):
        mod.call_rows(fn, (1.0, x.copy(), 1.0), x, q, out, ())
    with pytest.raises(ValueError, match="fn gave 2 values, out's rows hold 3"):
        mod.call_rows(fn, (1.0, x, 1.0), x, q, np.empty((3, 3)), ())
    with pytest.raises(ValueError, match="rows"):
        mod.call_rows(fn, (1.0, x, 1.0), x, q, np.empty((2, 2)), ())
    with pytest.raises(TypeError, match="float64"):
        mod.call_rows(fn, (1.0, x, 1.0), x, q.astype(np.float32), out, ())

    def fails(v):
        raise RuntimeError("from fn")

    with pytest.raises(RuntimeError, match="from fn"):
        mod.call_rows(fails, (x,), x, q, out, ())


def test_singular_values_refuses_what_it_cannot_take():
    mod = _check()
    with pytest.raises(ValueError, match="p <= m <= 8"):
        mod.singular_values(np.zeros((2, 9, 9)), np.empty((2, 9)))
    with pytest.raises(ValueError, match="out"):
        mod.singular_values(np.zeros((2, 6, 5)), np.empty((2, 6)))
    with pytest.raises(TypeError, match="float64"):
        mod.singular_values(np.zeros((2, 6, 5), dtype=np.float32), np.empty((2, 5)))
    out = np.empty((3, 5))
    a = np.zeros((3, 6, 5))
    a[1, 0, 0], a[2] = np.nan, 1e-200 * np.eye(6, 5)
    assert mod.singular_values(a, out) == [1, 2]  # left to the caller: not finite, out of scale
    assert np.array_equal(out[0], np.zeros(5)) and np.isnan(out[1:]).all()


def _servo_csv_before(sp):
    """The setpoint CSV as servo wrote it before the C writer (np.char.mod a column)."""
    cols = sp.columns()
    cells = [np.char.mod("%.17g", v + 0.0) if v.dtype.kind == "f" else v.astype(str) for v in cols.values()]
    table = np.stack(cells, axis=-1)
    return ",".join(cols) + "\n" + "\n".join(",".join(r) for r in table) + "\n"


@pytest.mark.parametrize("robot_task", ["paper_example", "irp6p"])
def test_servo_csv_is_byte_identical_to_the_previous_writer(robot_task, csv_writer, tmp_path):
    from irb6_plan.bench import example_path
    from irb6_plan.plan2 import plan
    from irb6_plan.servo import servo
    from irb6_plan.task_io import load_task

    if robot_task == "paper_example":
        task = load_task(example_path("paper_example"))
    else:
        from helpers import IRP6P_LINE_BODY

        (tmp_path / "t.toml").write_text('[robot]\nmodel = "irp6p"\n\n' + IRP6P_LINE_BODY.format())
        task = load_task(tmp_path / "t.toml")
    sp = servo(plan(task))
    from irb6_plan.setpoints_io import setpoints_csv_text

    assert setpoints_csv_text(sp) == _servo_csv_before(sp)


def test_version_names_the_speedups_in_use():
    import subprocess
    import sys

    env_on = {k: v for k, v in __import__("os").environ.items() if k != "IRB6_PLAN_PURE_PYTHON"}
    out = subprocess.run([sys.executable, "-m", "irb6_plan", "--version"], capture_output=True, text=True,
                         env=env_on, check=True).stdout
    from irb6_plan import __version__

    assert out.splitlines()[0] == f"irb6-plan {__version__}"
    built = [m for m in _native.MODULES if _native.load(m) is not None] if not PURE else None
    if built is not None:
        assert out.splitlines()[1] == "C speedups: " + (", ".join(built) or "none built")
    off = subprocess.run([sys.executable, "-m", "irb6_plan", "--version"], capture_output=True, text=True,
                         env={**env_on, "IRB6_PLAN_PURE_PYTHON": "1"}, check=True).stdout
    assert off.splitlines()[1] == "C speedups: off (IRB6_PLAN_PURE_PYTHON)"

def test_ik1_is_built():
    if _native.PURE_PYTHON:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the pure-Python path is chosen")
    assert _native.load("_ik1") is not None, (
        "irb6_plan._ik1 (the C kernel of the inverse kinematics) is not built: it needs a C "
        "compiler and the Python headers (reinstall, or `python setup.py build_ext --inplace` in a "
        "source tree); or set IRB6_PLAN_PURE_PYTHON=1 to run the pure-Python code only")
    from irb6_plan.kinematics import inverse

    assert inverse._ik1 is _native.load("_ik1")  # and the kinematics use it


def test_pure_python_sets_the_compiled_modules_aside_inside_its_block_only():
    """``_native.pure_python()`` turns the named modules off for the calls inside the block (the
    batched IK then runs numpy's path, which warns where a pose's arithmetic overflows; the C
    kernel does not), nests, restores them after (also after an exception), leaves other
    threads alone and refuses a name that is not a compiled module."""
    import threading
    import warnings

    from irb6_plan.kinematics import Tool, inverse_kinematics_batch

    if PURE:
        pytest.skip("IRB6_PLAN_PURE_PYTHON is set: the compiled modules are not in use")
    T = np.tile(np.eye(4), (3, 1, 1))
    T[:, :3, 3] = 1e300  # the wrist's arithmetic overflows
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inverse_kinematics_batch(T, Tool())  # the C kernel: no warning
        with _native.pure_python("_ik1"):
            assert _native.status() == {"_check": True, "_csv17": True, "_ik1": False, "_topp": True}
            with pytest.raises(RuntimeWarning):
                inverse_kinematics_batch(T, Tool())
            with _native.pure_python():
                assert not any(_native.status().values())
            seen = []
            thread = threading.Thread(target=lambda: seen.append(_native.in_use("_ik1")))
            thread.start()
            thread.join()
            assert seen == [True] and not _native.in_use("_ik1")
        with pytest.raises(KeyError), _native.pure_python():
            raise KeyError("inside")
    assert all(_native.status().values())
    with pytest.raises(ValueError, match="no compiled module _ik2"):
        with _native.pure_python("_ik2"):
            pass


def test_every_c_source_is_a_module_the_package_knows():
    """setup.py builds every ``src/irb6_plan/_*.c``; ``_native.MODULES`` (what ``--version``,
    ``status()`` and ``pure_python()`` know) names exactly those."""
    src = Path(__file__).resolve().parents[1] / "src" / "irb6_plan"
    assert sorted(p.stem for p in src.glob("_*.c")) == sorted(_native.MODULES)


def test_many_finish_refuses_an_array_it_would_read_wrongly():
    """``_ik1.many_finish`` reads its atan2 results A as C-contiguous rows of m: a strided A is
    refused by name (reading it by its first element's address would take other values)."""
    mod = _built("_ik1")
    strided = np.zeros((40, 6))[:, ::2]  # (40, 3), every other column
    others = [np.zeros(1)] * 9
    with pytest.raises(ValueError, match=r"many_finish\(A\)"):
        mod.many_finish(strided, *others, 0.1, 0.2, 0.3, 0.4, 0.5, (0.0,) * 5, (0.0,) * 5, 1e-6, 1e-6)
