"""Rows farther than DP/2 from the ideal path are flagged (``off_path``) and counted: a rough
line grazing the column (examples/limits/rough_line_grazing_column.toml), where the AIFPs between
corrected fulcrums lie on the motion between them, centimetres from the ideal line, though
they are not corrected themselves."""

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from irb6_plan import load_task, plan
from irb6_plan.report import format_summary
from irb6_plan.trajectory_columns import COLUMNS, EXTRA_COLUMNS

TASK = Path(str(resources.files("irb6_plan") / "data" / "examples" / "limits" / "rough_line_grazing_column.toml"))
P, K = np.array([0.12, 0.40, 1.0]), np.array([0.12, -0.40, 1.0])  # the task's line [m]


@pytest.fixture(scope="module")
def grazing():
    task = load_task(TASK)
    return task, plan(task, verify=False)


def test_off_path_rows_are_those_farther_than_half_dp(grazing):
    task, traj = grazing
    cols = traj.columns()
    pos = np.stack([cols["x_m"], cols["y_m"], cols["z_m"]], -1)
    ideal = np.stack([cols["ideal_x_m"], cols["ideal_y_m"], cols["ideal_z_m"]], -1)
    # The ideal points lie on the task's line, so the distance to them is a distance from the path.
    u = (K - P) / np.linalg.norm(K - P)
    off_line = (ideal - P) - np.outer((ideal - P) @ u, u)
    assert np.max(np.linalg.norm(off_line, axis=-1)) < 1e-9
    dist = np.sqrt(np.sum((pos - ideal) ** 2, axis=-1))
    half = task.generation.dp_m / 2
    clear = np.abs(dist - half) > 1e-9  # rows at the threshold itself are not judged here
    assert np.array_equal(cols["off_path"][clear], (dist > half).astype(int)[clear])
    assert np.allclose(cols["path_distance_m"], dist, rtol=0, atol=1e-12)
    # Not only the corrected rows: AIFPs between corrected fulcrums, uncorrected, are flagged too.
    loose = (cols["off_path"] == 1) & (cols["corrected"] == 0)
    assert loose.sum() >= 100 and set(cols["kind"][loose]) == {"AIFP"}
    assert np.all(cols["correction_m"][loose] == 0.0) and np.max(dist[loose]) > 0.1


def test_the_summary_counts_the_off_path_rows(grazing):
    _, traj = grazing
    n = int(np.sum(traj.columns()["off_path"]))
    assert traj.summary.off_path_count == n > 0
    assert f"fulcrums farther than DP/2 from the ideal path: {n} (flagged in the off_path column)" in (
        format_summary(traj.summary))


def test_the_flag_is_appended_after_the_existing_columns(grazing):
    _, traj = grazing
    names = list(traj.columns())
    assert names == COLUMNS + EXTRA_COLUMNS and names[-2:] == ["clearance_m", "off_path"]
