"""Execute the example notebooks (small budgets) with the kernel of the running interpreter."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


@pytest.fixture
def venv_kernel(monkeypatch):
    """Make the ``python3`` kernel spec (argv ``python -m ipykernel_launcher``) start this
    interpreter: put its folder first on PATH."""
    monkeypatch.setenv("PATH", str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""))
    monkeypatch.setenv("MPLBACKEND", "Agg")


def test_notebooks_found():
    """The three example notebooks exist."""
    names = [p.name for p in NOTEBOOKS]
    assert names == ["01_quickstart.ipynb", "02_priors.ipynb", "03_pareto.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_outputs_stripped(path):
    """Committed notebooks carry no outputs or execution counts."""
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path, venv_kernel, tmp_path):
    """Each notebook runs top to bottom without error in under a minute."""
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.executable)"))
    client = nbclient.NotebookClient(
        nb, kernel_name="python3", timeout=120, resources={"metadata": {"path": str(tmp_path)}}
    )
    t = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - t
    # The kernel must be this interpreter's (the venv's), not whatever 'python' is on PATH.
    ran_with = nb.cells[-1].outputs[0]["text"].strip()
    assert Path(ran_with).resolve() == Path(sys.executable).resolve()
    assert elapsed < 60, f"{path.name} took {elapsed:.0f}s"
