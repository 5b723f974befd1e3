"""``irb6-plan bench [--quick] [--json FILE]``: the benchmarks, printed as a table."""

from __future__ import annotations

from ..bench import main as bench_main


def run(args) -> int:
    # bench.main checks --json's path before its minutes of work
    return bench_main((["--quick"] if args.quick else []) + (["--json", args.json] if args.json else []))
