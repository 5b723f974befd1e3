"""The benchmark runs on a small size and reports every figure (no timing is asserted)."""

import json

from irb6_plan.cli import main


def test_bench_quick_runs_and_writes_json(tmp_path, capsys):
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
    # issue 13's figures: each present, the optional peers measured or skipped with a reason
    assert res["verification"]["errors_max_difference"] <= 1e-12  # the agreement rule's kinematics bound
    assert res["verification"]["sigma_max_difference"] <= 1e-14
    assert res["planner"]["fulcrums"] == 898 and res["planner"]["peak_bytes_per_fulcrum"] > 0
    assert res["single_pose"]["ik_all_branches_single_s"] > 0
    for peer in res["single_pose"]["peers"].values():
        assert "skipped" in peer or peer["s"] > 0
    assert "skipped" in res["batch_ik_compiled"] or res["batch_ik_compiled"]["max_difference_rad"] < 1e-9
    assert res["servo"]["setpoints"] > 0
    from irb6_plan import _native

    if _native.PURE_PYTHON:
        assert "skipped" in res["batch_ik_paths"]
    else:  # the C modules are in use: both paths measured, agreeing by the rule, and said so
        assert res["batch_ik_paths"]["valid_same"] is True and res["batch_ik_paths"]["max_difference_rad"] <= 1e-12
        assert res["single_pose"]["path"] == "C (_ik1)" and res["planner"]["csv_compiled_byte_identical"] is True
        assert "C passes (`_ik1`) vs the numpy path" in table
    assert res["paper_example"]["help_s"] > 0 and "--help" in table
