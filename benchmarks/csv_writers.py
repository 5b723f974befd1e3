"""The CSV writers side by side, in one run: the C rows (``_csv17``, ``'%.17g'``), the
pure-Python block writer (``'%.17g'``), polars' ``write_csv``, ``pyarrow.csv.write_csv`` and a
block writer of Python's ``repr`` (shortest round trip, as polars and pyarrow write floats), at
about 1k, 120k and 1M rows, warm (in a process that has imported the writer) and cold (the
writer's import counted once, as in a command-line run).

    python benchmarks/csv_writers.py [--quick] [--repeat N] [--json FILE]

Not a user's command. Each writer formats the same columns (the trajectory's own: int64, float64
and the state-name strings) into memory, in ``--repeat`` interleaved rounds (5 unless told),
the best wall-clock and CPU time kept; the columns are
(a) the paper's example as shipped (898 rows), (b) the paper's example in accurate generation
(119,947 rows; ``--quick``: the scaled task of 8 MFPs instead) and (c) (b)'s rows repeated to
1,000,000 rows (not with ``--quick``; the pure-Python and ``repr`` writers are left out there,
:data:`SLOW_WRITERS`: a minute a call, eight times the C rows at the other sizes). The cold
import of each writer's module (polars, pyarrow, the C module; numpy already imported, as in
the command line) is measured in fresh interpreters with ``python -X importtime``. A writer
that is not available (the C module not built, polars or pyarrow not installed) is a row that
says so.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import re
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np


def _timed(fn) -> tuple[float, float]:
    """One call of ``fn``: (wall-clock, this process's CPU time over all its threads) [s]."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def _repr_rows(cols: dict, block: int = 4096) -> bytes:
    """The CSV in blocks of ``block`` rows, each one ``%`` of a repeated row format whose
    float cells are ``%r`` (Python's repr: the shortest text that reads back to the value)."""
    arrays = list(cols.values())
    seqs = [v.tolist() if v.dtype.kind in "fi" else v.astype(str).tolist() for v in arrays]
    row = ",".join("%r" if v.dtype.kind == "f" else "%s" for v in arrays) + "\n"
    n = len(arrays[0])
    buf = io.BytesIO()
    buf.write((",".join(cols) + "\n").encode())
    for a in range(0, n, block):
        b = min(a + block, n)
        cells = itertools.chain.from_iterable(zip(*(q[a:b] for q in seqs), strict=True))
        buf.write(((row * (b - a)) % tuple(cells)).encode())
    return buf.getvalue()


def _formatting_writer(pure: bool):
    """``formatting.write_csv_columns`` by the C rows (``_csv17``) or, ``pure``, by the
    pure-Python writer (``_native.pure_python``)."""
    import contextlib

    from irb6_plan import _native, formatting

    def write(cols: dict) -> bytes:
        with _native.pure_python("_csv17") if pure else contextlib.nullcontext():
            buf = io.BytesIO()
            formatting.write_csv_columns(buf, cols, 4096)
            return buf.getvalue()
    return write


def _polars(cols: dict) -> bytes:
    import polars as pl  # the peer, imported where measured

    buf = io.BytesIO()
    pl.DataFrame(cols).write_csv(buf, quote_style="never")
    return buf.getvalue()


def _pyarrow(cols: dict) -> bytes:
    import pyarrow as pa  # the peer, imported where measured
    import pyarrow.csv as pacsv

    buf = io.BytesIO()
    pacsv.write_csv(pa.table(cols), buf, pacsv.WriteOptions(quoting_style="none", quoting_header="none"))
    return buf.getvalue()


def writers() -> dict:
    """Name -> the writer (columns -> bytes), or the reason it is not available."""
    from irb6_plan import _native

    out: dict = {}
    c = _native.status().get("_csv17", False)
    out["_csv17 (C, %.17g)"] = _formatting_writer(False) if c else "not built (or IRB6_PLAN_PURE_PYTHON)"
    out["pure Python (%.17g)"] = _formatting_writer(True) if "_csv17" in _native.MODULES else "removed"
    for name, fn, mod in (("polars write_csv", _polars, "polars"), ("pyarrow.csv.write_csv", _pyarrow, "pyarrow")):
        try:
            __import__(mod)
            out[name] = fn
        except ImportError as exc:
            out[name] = f"not installed ({exc})"
    out["repr block writer"] = _repr_rows
    return out


def _values_agree(cols: dict, text: bytes) -> bool:
    """Every cell of ``text`` reads back to its column's value (floats bit for bit, NaN as NaN)."""
    lines = text.decode().split("\n")
    if lines[0] != ",".join(cols):
        return False
    rows = [r.split(",") for r in lines[1:] if r]
    for j, v in enumerate(cols.values()):
        got = [r[j] for r in rows]
        if v.dtype.kind == "f":
            g = np.array([float(x) for x in got])
            if not np.array_equal(g.view(np.uint64), v.view(np.uint64)) and not (
                    np.array_equal(g, v, equal_nan=True) and np.array_equal(np.signbit(g), np.signbit(v))):
                return False
        elif v.dtype.kind == "i":
            if [int(x) for x in got] != v.tolist():
                return False
        elif got != v.astype(str).tolist():
            return False
    return True


def import_seconds(module: str, runs: int = 3) -> float | str:
    """The cold import of ``module`` [s] after numpy's (``-X importtime``'s cumulative time of
    its top-level package), best of ``runs`` fresh interpreters."""
    best = None
    for _ in range(runs):
        r = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import numpy; import {module}"],
                           capture_output=True, text=True)
        if r.returncode:
            return "not installed"
        us = [int(m.group(1)) for m in re.finditer(rf"^import time:\s+\d+ \|\s+(\d+) \|\s+{re.escape(module)}$",
                                                   r.stderr, re.M)]
        best = us[-1] / 1e6 if best is None else min(best, us[-1] / 1e6)
    return best


LARGEST_ROWS = 1_000_000
"""Rows of the largest table: the accurate paper example's rows repeated."""
SLOW_WRITERS = ("pure Python (%.17g)", "repr block writer")
"""Writers not run on the largest table (a minute a call)."""
IMPORTS = {"_csv17 (C, %.17g)": "irb6_plan._csv17", "polars write_csv": "polars", "pyarrow.csv.write_csv": "pyarrow"}
"""The module each writer imports, whose cold import its cold figure counts once."""


def _repeated(cols: dict, n: int) -> dict:
    """``cols``' rows repeated to ``n`` rows."""
    k = -(-n // len(next(iter(cols.values()))))
    return {name: np.tile(v, k)[:n] for name, v in cols.items()}


def tables(quick: bool) -> dict:
    """Name -> the trajectory's columns of (a) the paper's example, (b) a large plan and,
    unless ``quick``, (c) (b)'s rows repeated to :data:`LARGEST_ROWS`."""
    from irb6_plan.bench import example_path, scale_task
    from irb6_plan.plan2 import plan
    from irb6_plan.task_io import load_task

    task = load_task(example_path("paper_example"))
    big = scale_task(8, 1e-5) if quick else replace(
        task, generation=replace(task.generation, kind="accurate", max_fulcrums=10_000_000))
    small, large = plan(task), plan(big, verify=not quick)
    what = "scaled task, 8 MFPs" if quick else "paper example, accurate"
    out = {f"paper example ({len(small)} rows)": small.columns(), f"{what} ({len(large)} rows)": large.columns()}
    if not quick:
        out[f"{what}, repeated ({LARGEST_ROWS:,} rows)"] = _repeated(large.columns(), LARGEST_ROWS)
    return out


def run(quick: bool, repeat: int) -> dict:
    """Each writer on each table in interleaved rounds (one call of every writer a round, after
    one call each to warm up), so that the load of a shared machine falls on all alike; the best
    wall-clock and the best CPU time of the rounds."""
    res: dict = {"repeat": repeat, "tables": {}, "import_s": {m: import_seconds(m) for m in IMPORTS.values()}}
    ws = writers()
    for tname, cols in tables(quick).items():
        largest = len(next(iter(cols.values()))) >= LARGEST_ROWS
        live = {k: w for k, w in ws.items() if not isinstance(w, str) and not (largest and k in SLOW_WRITERS)}
        row: dict = {k: {"skipped": w} for k, w in ws.items() if isinstance(w, str)}
        row.update({k: {"skipped": "not run at this size (a minute a call)"} for k in SLOW_WRITERS if largest})
        for k, w in live.items():
            row[k] = {"values_exact": _values_agree(cols, w(cols)), "bytes": len(w(cols)), "s": [], "cpu_s": []}
        for _ in range(repeat):
            for k, w in live.items():
                wall, cpu = _timed(lambda w=w, cols=cols: w(cols))
                row[k]["s"].append(wall)
                row[k]["cpu_s"].append(cpu)
        for k in live:
            row[k]["s"], row[k]["cpu_s"] = min(row[k]["s"]), min(row[k]["cpu_s"])
            imp = res["import_s"].get(IMPORTS.get(k, ""), 0.0)
            row[k]["cold_s"] = row[k]["s"] + (imp if isinstance(imp, float) else 0.0)
        res["tables"][tname] = row
    res["ratios"] = c_ratios(res)
    return res


def c_ratios(res: dict) -> dict:
    """Each table: the C rows' speed over the fastest well-kept writer (polars, pyarrow), warm
    and cold (> 1: C faster); the rule keeps hand-written C only where this exceeds 1.5."""
    out = {}
    for tname, row in res["tables"].items():
        c = row.get("_csv17 (C, %.17g)", {})
        peers = [row[k] for k in ("polars write_csv", "pyarrow.csv.write_csv") if "s" in row.get(k, {})]
        if "s" not in c or not peers:
            continue
        out[tname] = {"warm": min(p["s"] for p in peers) / c["s"],
                      "cold": min(p["cold_s"] for p in peers) / c["cold_s"]}
    return out


def _print(res: dict) -> None:
    imports = res["import_s"]
    for tname, row in res["tables"].items():
        print(f"\n{tname}, best of {res['repeat']} interleaved rounds:")
        for wname, v in row.items():
            if "skipped" in v:
                print(f"  {wname:24s} skipped: {v['skipped']}")
                continue
            print(f"  {wname:24s} {v['s']:8.4f} s (CPU {v['cpu_s']:.4f} s), with its cold import {v['cold_s']:.4f} s; "
                  f"{v['bytes']:,} B, values exact: {v['values_exact']}")
    for m, s in imports.items():
        print(f"import {m} (cold, after numpy): " + (f"{s:.4f} s" if isinstance(s, float) else s))
    for tname, r in res["ratios"].items():
        print(f"{tname}: C over the fastest of polars and pyarrow: warm x{r['warm']:.2f}, cold x{r['cold']:.2f} "
              f"(the rule keeps C where > x1.5)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a small large table (the test suite's size)")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds; the best is kept")
    ap.add_argument("--json", help="write the results to this file")
    args = ap.parse_args(argv)
    res = run(args.quick, max(1, args.repeat))
    _print(res)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
