"""Files written by older versions stay readable: tests/data/v0_2_0/ holds the outputs of
release 0.2.0 (commit a807298, ``irb6-plan plan small.toml -o v0_2_0_small.{csv,json,npz}``),
whose summaries have no ``robot`` key and whose metadata no ``format_version``."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import PlanError, load_task, plan, read_trajectory, write_trajectory
from irb6_plan.report import format_summary
from irb6_plan.summary import RobotCheck, Summary

DATA = Path(__file__).parent / "data" / "v0_2_0"


def _kinds() -> list[str]:
    with open(DATA / "v0_2_0_small.csv", newline="") as fh:
        return [row["kind"] for row in csv.DictReader(fh)]


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_a_file_of_release_0_2_0_is_read(suffix):
    t = read_trajectory(DATA / f"v0_2_0_small{suffix}")
    kinds = _kinds()
    assert len(t) == len(kinds) == 21
    assert isinstance(t.summary, Summary)
    c = t.summary.counts
    assert (c.MFP, c.AFP, c.AIFP, c.total) == (kinds.count("MFP"), kinds.count("AFP"), kinds.count("AIFP"), 21)
    assert t.summary.robot == RobotCheck(model="irb6")  # the key it lacks: the task's arm
    assert t.summary.generation == "rough" and t.summary.DP_m == 0.002
    task = load_task(DATA / "small.toml")
    assert t.task == task
    assert "fulcrums: 21" in format_summary(t.summary)


def test_a_summary_of_release_0_2_0_misses_only_the_robot():
    meta = json.loads((DATA / "v0_2_0_small.csv.meta.json").read_text())
    assert "format_version" not in meta and "robot" not in meta["summary"]


@pytest.fixture(scope="module")
def traj():
    return plan(load_task("examples/correction_free.toml"), verify=False, alternatives=False)


def test_files_say_their_format_version(tmp_path, traj):
    write_trajectory(traj, tmp_path / "t.json")
    write_trajectory(traj, tmp_path / "t.csv")
    assert json.loads((tmp_path / "t.json").read_text())["meta"]["format_version"] == 1
    assert json.loads((tmp_path / "t.csv.meta.json").read_text())["format_version"] == 1
    write_trajectory(traj, tmp_path / "t.npz")
    with np.load(tmp_path / "t.npz") as z:
        assert json.loads(str(z["meta_json"]))["format_version"] == 1


def test_a_newer_file_is_read_and_its_unknown_keys_ignored(tmp_path, traj):
    out = tmp_path / "t.json"
    write_trajectory(traj, out)
    doc = json.loads(out.read_text())
    doc["meta"]["format_version"] = 99
    doc["summary"]["counts"]["MFPs"] = 3
    doc["summary"]["new_fact"] = {"x": 1}
    del doc["summary"]["clearance"]
    out.write_text(json.dumps(doc))
    back = read_trajectory(out)
    assert back.summary.counts == traj.summary.counts and back.summary.clearance is None
    assert not hasattr(back.summary, "new_fact")


def test_an_older_summary_without_records_reads_them_empty(tmp_path, traj):
    out = tmp_path / "t.json"
    write_trajectory(traj, out)
    doc = json.loads(out.read_text())
    del doc["meta"]["format_version"]
    for key in ("feasibility", "window", "corrections", "max_tube_distance_m", "duration_s"):
        del doc["summary"][key]
    out.write_text(json.dumps(doc))
    s = read_trajectory(out).summary
    assert s.corrections == () and s.window is None and s.max_tube_distance_m is None
    assert np.isnan(s.duration_s) and np.isnan(s.feasibility.worst.ratio) and s.feasibility.feasible is None


def test_a_summary_of_this_version_missing_a_key_is_damage(tmp_path, traj):
    out = tmp_path / "t.json"
    write_trajectory(traj, out)
    doc = json.loads(out.read_text())
    del doc["summary"]["robot"]
    out.write_text(json.dumps(doc))
    with pytest.raises(PlanError, match=r"not a trajectory written by irb6-plan .*missing key 'robot'"):
        read_trajectory(out)
