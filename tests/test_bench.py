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
