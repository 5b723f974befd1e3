"""``irb6-plan bench [--quick] [--json FILE] [--peers DIR | --no-peers]``: the benchmarks, printed
as a table."""

from __future__ import annotations

from ..bench import main as bench_main


def run(args) -> int:
    # bench.main checks --json's path before its minutes of work
    return bench_main((["--quick"] if args.quick else []) + (["--json", args.json] if args.json else [])
                      + (["--peers", args.peers] if args.peers else []) + (["--no-peers"] if args.no_peers else []))
