"""The benchmark runs on a small size and reports every figure (no timing is asserted)."""

import json

from irb6_plan.cli import main


def test_bench_quick_runs_and_writes_json(tmp_path, capsys):
    """Slow (about 40 s on a quiet 2-core machine): it runs every benchmark once, small, and the
    command line's start-up several times in fresh processes."""
    from irb6_plan.bench import TARGETS

    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "batched IK" in table and "Linear fit" in table
    res = json.loads(out.read_text())
    assert res["kinematics"]["ik_all_valid"] is True
    assert res["kinematics"]["ik_max_position_error_m"] < 1e-9
    assert res["paper_example"]["fulcrums"] == 898
    assert len(res["scale"]["rows"]) == 2
    # the targets' figures, each present
    assert res["verification"]["max_position_error_m"] < 1e-9
    assert res["verification"]["floor_s_per_fulcrum"] > 0 and res["verification"]["verify_to_floor"] > 0
    assert res["planner"]["fulcrums"] == 898 and res["planner"]["peak_bytes_per_fulcrum"] > 0
    assert res["single_pose"]["ik_all_branches_single_s"] > 0
    assert "peers" not in res["single_pose"] and "batch_ik_compiled" not in res  # benchmarks/peers.py has them
    assert "clik" not in res  # Pinocchio's CLIK is a peer too
    assert res["servo"]["setpoints"] > 0
    # each target printed once with its verdict, which agrees with its figure against its bound
    assert [t["target"] for t in res["targets"]] == [t.label for t in TARGETS]
    lines = table.splitlines()
    start = lines.index("| target | this run | bound | verdict |") + 2
    verdicts = lines[start:lines.index("", start)]
    assert len(verdicts) == len(TARGETS)
    for t, row in zip(res["targets"], verdicts, strict=True):
        assert t["met"] == (t["measured"] <= t["bound"] if t["at_most"] else t["measured"] >= t["bound"])
        assert row.startswith(f"| {t['target']}") and row.endswith("| met |" if t["met"] else " from the bound |"), t
    from irb6_plan import _native

    if _native.PURE_PYTHON:
        assert "skipped" in res["batch_ik_paths"]
    else:  # the C modules are in use: both paths measured, agreeing by the rule, and said so
        assert res["batch_ik_paths"]["valid_same"] is True and res["batch_ik_paths"]["max_difference_rad"] <= 1e-12
        assert res["single_pose"]["path"] == "C (_ik1)" and res["planner"]["csv_compiled_byte_identical"] is True
        assert "C kernel (`_ik1`) vs the numpy path" in table
    assert res["paper_example"]["help_s"] > 0 and "--help" in table


def test_a_target_verdict_says_met_or_by_how_much_it_missed(monkeypatch):
    """The verdict of a bound at most and of a bound at least, on figures made up here."""
    from irb6_plan import bench
    from irb6_plan.bench import Target

    at_most = Target("a time", "x", "t_s", 0.5, True, "s")
    at_least = Target("a rate", "x", "rate", 100.0, False, "1/s")
    assert at_most.met({"x": {"t_s": 0.5}}) and not at_most.met({"x": {"t_s": 0.75}})
    assert at_least.met({"x": {"rate": 100.0}}) and not at_least.met({"x": {"rate": 80.0}})
    monkeypatch.setattr(bench, "TARGETS", (at_most, at_least))
    rows = bench.format_verdicts({"x": {"t_s": 0.75, "rate": 80.0}, "planner": {"task": "t"}})
    assert rows[2] == "| a time | 0.75 s | <= 0.5 s | missed, x1.50 from the bound |"
    assert rows[3] == "| a rate | 80 1/s | >= 100 1/s | missed, x1.25 from the bound |"


def test_the_peers_benchmark_runs_and_says_what_it_skipped(tmp_path):
    """benchmarks/peers.py (not a user's command) measures ours against each optional peer, or
    says it skipped it and why."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parent.parent / "benchmarks" / "peers.py"
    out = tmp_path / "peers.json"
    r = subprocess.run([sys.executable, str(script), "--quick", "--json", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["single_pose"]["ours_s"] > 0
    for peer in ("rtb_ik_LM", "ikpy"):
        assert "skipped" in res["single_pose"][peer] or res["single_pose"][peer]["s"] > 0
    nb = res["batch_ik_numba"]
    assert "skipped" in nb or nb["max_difference_rad"] < 1e-9
    assert "single pose vs Robotics Toolbox ik_LM" in r.stdout and "numba" in r.stdout
    assert res["clik"]["poses"] == 5 and res["clik"]["speedup_batch_vs_clik"] > 0 and "CLIK" in r.stdout
