"""Execute every notebook in notebooks/ top to bottom in a fresh kernel.

The notebooks hold asserts (independent checks of their numbers), so a notebook
that runs to the end is a notebook whose answers are right.  The kernel gets
this checkout's root on PYTHONPATH so it imports the `rne` under test, and runs
in a temporary directory so nothing is written into the repository.  Executing
them is a slow tier (``python -m pytest -q -m slow``).
"""

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_notebooks_exist():
    assert len(NOTEBOOKS) >= 11, [p.name for p in NOTEBOOKS]


def _names(key, text):
    """Whether a notebook's first cell names exercise ``key`` (6.1 is not 6.10)."""
    import re

    if key == "PE":
        return "Programming Exercise" in text
    if key[1:2].isalpha():
        return f"MATLAB {key}" in text
    return re.search(re.escape(key) + r"(?!\d)", text) is not None


def test_every_exercise_is_worked_in_a_named_notebook():
    from rne import exercises

    for key, ex in exercises.EXERCISES.items():
        path = ROOT / "notebooks" / f"{ex.notebook}.ipynb"
        assert path in NOTEBOOKS, (key, path)
        first = nbformat.read(path, as_version=4).cells[0].source
        assert "worked here" in first.lower() or "touched here" in first.lower(), path.name
        assert _names(key, first), (key, path.name)


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    # a last cell reports which rne the kernel imported
    probe = nbformat.v4.new_code_cell("import rne, pathlib; print(pathlib.Path(rne.__file__).resolve().parent)")
    nb.cells.append(probe)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError on the first failing cell
    printed = "".join(o.get("text", "") for o in probe.outputs).strip()
    assert Path(printed) == ROOT / "rne", printed
