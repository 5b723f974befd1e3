"""The notebooks run headless and bounded; each asserts what it computed, so a broken one fails."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def test_the_notebooks_are_there_with_outputs_stripped():
    assert [p.stem for p in NOTEBOOKS] == ["01_kinematics", "02_paper_example", "03_singularities",
                                           "04_teach_pendant", "05_placement_study"]
    for p in NOTEBOOKS:
        nb = nbformat.read(p, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{p.name}: outputs in git"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    # The teach pendant records its meshcat scene instead of starting a server.
    monkeypatch.setenv("IRB6_PLAN_HEADLESS", "1")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    # A cell that draws the figure sheet shows it inline (notebook 02's once showed nothing).
    for cell in nb.cells:
        if cell.cell_type == "code" and "plot_columns(" in cell.source:
            assert any("image/png" in o.get("data", {}) for o in cell.outputs), "the figure is not displayed"
    if path.stem == "04_teach_pendant":
        widget = "application/vnd.jupyter.widget-view+json"
        assert any(widget in o.get("data", {}) for c in nb.cells for o in c.get("outputs", [])), "no sliders shown"
