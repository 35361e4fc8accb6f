"""examples/quickstart.ipynb is committed without outputs and runs top to bottom in a Jupyter kernel
(nbclient, as nbmake does) at a tiny scale set through its environment variables."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

NOTEBOOK = Path(__file__).parent.parent / "examples" / "quickstart.ipynb"


def code_cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_notebook_is_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    assert code_cells(nb) and all(c.outputs == [] and c.execution_count is None for c in code_cells(nb))


@pytest.mark.slow
def test_the_notebook_runs_at_a_small_scale(tmp_path, monkeypatch):
    from nbclient import NotebookClient

    out = tmp_path / "runs"
    for name, value in (("RUNS", "2"), ("EPISODES", "12"), ("OUT", str(out))):
        monkeypatch.setenv(f"GYMLAB_QUICKSTART_{name}", value)
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in code_cells(nb) for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    figures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(figures) == 2  # study.plot() and study.plot(tuned)
    bars = [o for o in outputs if "application/vnd.jupyter.widget-view+json" in o.get("data", {})]
    assert len(bars) == 2  # rich's live progress bar of each train, a Jupyter widget
    tables = [o for o in outputs if "text/html" in o.get("data", {}) and "<table" in o["data"]["text/html"]]
    assert len(tables) >= 3  # curves, the preset comparison, the evaluation
    printed = "".join(o.get("text", "") for o in code_cells(nb)[-1].outputs)
    assert "greedy episode of run 0:" in printed
    for preset in ("study", "tuned"):
        assert (out / f"dqn-{preset}" / "records.parquet").is_file()
