"""Execute the example notebooks (small budgets) with the kernel of the running interpreter."""

from __future__ import annotations

import os
import sys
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


#: Stored with their outputs (``notebooks/build_notebooks.py`` executes them); the rest stripped.
STORED = {"04_field_latlon.ipynb", "05_terrain.ipynb", "06_front.ipynb"}


def test_notebooks_found():
    """The six example notebooks exist."""
    names = [p.name for p in NOTEBOOKS]
    assert names == [
        "01_quickstart.ipynb",
        "02_priors.ipynb",
        "03_pareto.ipynb",
        "04_field_latlon.ipynb",
        "05_terrain.ipynb",
        "06_front.ipynb",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_outputs_stripped_or_stored(path):
    """Notebooks 01–03 carry no outputs or execution counts; 04–06 carry the outputs of one
    run, in order, no errors, and stay small."""
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    if path.name not in STORED:
        assert all(c.outputs == [] and c.execution_count is None for c in code)
        return
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))
    assert all(c.outputs for c in code), "every code cell of a stored notebook shows its output"
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    assert sum(1 for c in code for o in c.outputs if "image/png" in o.get("data", {})) >= 2  # maps, front
    assert path.stat().st_size < 400_000


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path, venv_kernel, tmp_path):
    """Each notebook runs top to bottom without error (every cell within the client's 120 s;
    how long they take is not a test's business: on a loaded 2-core CI machine it varies)."""
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.executable)"))
    client = nbclient.NotebookClient(
        nb, kernel_name="python3", timeout=120, resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    # The kernel must be this interpreter's (the venv's), not whatever 'python' is on PATH.
    ran_with = nb.cells[-1].outputs[0]["text"].strip()
    assert Path(ran_with).resolve() == Path(sys.executable).resolve()
