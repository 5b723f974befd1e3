"""The benchmark runs on a small size and reports every figure (no timing is asserted)."""

import json

from irb6_plan.cli import main


def test_bench_quick_runs_and_writes_json(tmp_path, capsys):
    """Slow (about 40 s on a quiet 2-core machine): it runs every benchmark once, small, and the
    command line's start-up several times in fresh processes."""
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "batched IK" in table and "Linear fit" in table
    res = json.loads(out.read_text())
    assert res["kinematics"]["ik_all_valid"] is True
    assert res["kinematics"]["ik_max_position_error_m"] < 1e-9
    assert res["clik"]["poses"] == 5
    assert res["paper_example"]["fulcrums"] == 898
    assert len(res["scale"]["rows"]) == 2
    # the targets' figures, each present
    assert res["verification"]["max_position_error_m"] < 1e-9
    assert res["verification"]["floor_s_per_fulcrum"] > 0 and res["verification"]["verify_to_floor"] > 0
    assert res["verification"]["sigma_max_difference"] <= 1e-14
    assert res["planner"]["fulcrums"] == 898 and res["planner"]["peak_bytes_per_fulcrum"] > 0
    assert res["single_pose"]["ik_all_branches_single_s"] > 0
    assert "peers" not in res["single_pose"] and "batch_ik_compiled" not in res  # benchmarks/peers.py has them
    assert res["servo"]["setpoints"] > 0
    from irb6_plan import _native

    if _native.PURE_PYTHON:
        assert "skipped" in res["batch_ik_paths"]
    else:  # the C modules are in use: both paths measured, agreeing by the rule, and said so
        assert res["batch_ik_paths"]["valid_same"] is True and res["batch_ik_paths"]["max_difference_rad"] <= 1e-12
        assert res["single_pose"]["path"] == "C (_ik1)" and res["planner"]["csv_compiled_byte_identical"] is True
        assert "C kernel (`_ik1`) vs the numpy path" in table
    assert res["paper_example"]["help_s"] > 0 and "--help" in table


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
