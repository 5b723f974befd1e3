"""The benchmark runs on a small size and reports every figure (no timing is asserted)."""

import json
from pathlib import Path

from irb6_plan.cli import main

PEERS = Path(__file__).resolve().parents[1] / "benchmarks"
"""The repository's benchmarks/ (peers.py): named, since an installed package (not editable, as
CI installs it) does not sit beside it."""


def test_bench_quick_runs_and_writes_json(tmp_path, capsys):
    """Slow (about 40 s on a quiet 2-core machine): it runs every benchmark once, small, and the
    command line's start-up several times in fresh processes."""
    from irb6_plan.bench import TARGETS

    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--peers", str(PEERS), "--json", str(out)]) == 0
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
    # free generation of the paper's line (2 s at dT = 0.5 ms: 2,001 fulcrums), against its floor
    fl = res["free_line"]
    assert fl["fulcrums"] == 2001 and fl["peak_bytes_per_fulcrum"] > 0 and fl["end_to_end_to_floor"] > 0
    assert list(fl["stage_peak_bytes_per_fulcrum"])[:2] == ["resolve_mfps", "main_fulcrums"]
    # the peers (this checkout's benchmarks/peers.py) ran in the same run, each skipped or measured
    peers = res["peers"]
    assert "table" in peers and "single pose vs Robotics Toolbox ik_LM" in table and "CLIK" in table
    assert res["peer_figures"]["clik_speedup"] > 0 and peers["clik"]["poses"] == 5
    for peer in ("rtb_ik_LM", "ikpy"):
        assert "skipped" in peers["single_pose"][peer] or peers["single_pose"][peer]["s"] > 0
    assert "skipped" in peers["batch_ik_numba"] or peers["batch_ik_numba"]["max_difference_rad"] < 1e-9
    # each target printed once with its verdict, which agrees with its figure against its bound
    assert [t["target"] for t in res["targets"]] == [t.label for t in TARGETS]
    lines = table.splitlines()
    start = lines.index("| target | this run | bound | verdict |") + 2
    verdicts = lines[start:lines.index("", start)]
    assert len(verdicts) == len(TARGETS)
    for t, row in zip(res["targets"], verdicts, strict=True):
        assert row.startswith(f"| {t['target']}"), t
        if t["measured"] is None:  # a peer not installed
            assert t["met"] is None and row.endswith(f"| skipped: {t['skipped']} |"), t
            continue
        assert t["met"] == (t["measured"] <= t["bound"] if t["at_most"] else t["measured"] >= t["bound"])
        assert row.endswith("| met |" if t["met"] else " from the bound |"), t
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


def test_a_target_without_its_figure_is_skipped_with_the_reason(monkeypatch):
    """A peer that did not run: no figure, the verdict "skipped" and why (figures made up here)."""
    from irb6_plan import bench
    from irb6_plan.bench import Target, format_verdicts, peer_figures

    t = Target("a peer", "peer_figures", "numba_ratio", 2.0, True, "x")
    figures = peer_figures({"single_pose": {"rtb_ik_LM": {"interleaved_ratio": 7.0}},
                            "batch_ik_numba": {"skipped": "numba is not available (ImportError); pip"},
                            "clik": {"speedup_batch_vs_clik": 3e3}})
    assert figures == {"rtb_ik_LM_ratio": 7.0, "clik_speedup": 3e3, "skipped": "numba is not available (ImportError)"}
    res = {"peer_figures": figures}
    assert t.measured(res) is None and t.met(res) is None
    monkeypatch.setattr(bench, "TARGETS", (t,))
    rows = format_verdicts(res)
    assert rows[2] == "| a peer | | <= 2 x | skipped: numba is not available (ImportError) |"


def test_bench_refuses_a_peers_folder_without_the_script(tmp_path, capsys):
    """``--peers DIR`` without peers.py in it: exit 2 before anything is measured, one line naming it."""
    assert main(["bench", "--quick", "--peers", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"irb6-plan bench: error: --peers {tmp_path}: no peers.py there\n"


def test_the_memory_by_stage_comes_from_plans_stage_hook():
    """Each stage of plan() that runs on the paper's example (it meets the Θ'5 window; no
    obstacles), by the hook, in plan's order."""
    from irb6_plan.bench import _paper_task, plan_memory_by_stage
    from irb6_plan.plan2 import generate

    peaks = plan_memory_by_stage(_paper_task())
    assert list(peaks) == [s for s in generate.STAGES if s != "check_collisions"]
    assert all(v > 0 for v in peaks.values())
