"""rne.exercises.answers: every exercise answers, by id in any case, without sympy where it can; the
notebooks the answers point to.
"""

import json
import re
import sys
from pathlib import Path

import pytest

from rne import exercises



def test_every_exercise_answers():
    assert list(exercises.EXERCISES) == [f"6.{k}" for k in range(1, 21)] + ["PE", "6A", "6B", "6C"]
    lines = exercises.listing()
    assert len(lines) == 24 and all(e.notebook in line for e, line in zip(exercises.EXERCISES.values(), lines))


def test_report_ids_any_case_and_unknown():
    assert exercises.report("6b") == exercises.report("6B")
    with pytest.raises(ValueError, match="known: 6.1, 6.2"):
        exercises.report("6Z")
    pytest.importorskip("sympy")                         # a closed-form arm needs sympy before its id is read
    with pytest.raises(ValueError, match="no closed-form arm"):
        exercises.symbolic_arm("6.1")


def test_symbolic_answer_without_sympy(monkeypatch):
    monkeypatch.setitem(sys.modules, "sympy", None)       # import sympy raises ImportError
    monkeypatch.delitem(sys.modules, "rne.symbolic", raising=False)
    with pytest.raises(ImportError, match=r"needs sympy: pip install 'rne\[symbolic\]'"):
        exercises.report("6.3")
    assert "MATLAB 6B" in exercises.report("6B")[0]      # the numeric answers still work


def test_exercises_import_and_numeric_answers_without_sympy():
    """rne.exercises needs only NumPy and SciPy until a closed form is asked for."""
    import subprocess

    code = ("import sys; sys.modules['sympy'] = None\n"
            "from rne import exercises\n"
            "assert 'sympy' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
            "print(exercises.report('6B')[2]); print(exercises.report('6.12')[-1][:60]); "
            "print(exercises.report('6.4')[0])\n"
            "try:\n    exercises.report('PE')\nexcept ImportError as exc:\n    print('ImportError:', exc)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "joint torques by Newton-Euler" in res.stdout and "by rne.link_kinematics" in res.stdout
    assert "ImportError: this answer is a closed form and needs sympy" in res.stdout


# ------------------------------------------------------------------ the notebooks
NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"


def _cells(stem):
    return json.loads((NOTEBOOKS / f"{stem}.ipynb").read_text())["cells"]


def test_notebook_pointers_name_the_notebook_that_works_the_exercise():
    """Every "... is/are (worked) in notebook NN" names the notebook `EXERCISES` gives for its exercises."""
    ids = re.compile(r"(?<!Example )(?<!Fig\. )(?<!eq\. )(?<!sec\. )\b(6\.\d{1,2})\b(?!\d)")
    pointers = 0
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        for cell in _cells(path.stem):
            if cell["cell_type"] != "markdown":
                continue
            for sentence in re.split(r"(?<=[.;!?])\s+", "".join(cell["source"])):
                to = re.search(r"\b(?:is|are) (?:worked )?in notebook (\d\d)", sentence)
                if to:
                    named = ids.findall(sentence)
                    pointers += 1
                    assert named, (path.name, sentence)
                    for key in named:
                        assert exercises.EXERCISES[key].notebook.startswith(to.group(1)), (path.name, key, sentence)
    assert pointers >= 2


def test_6c_plots_label_the_joints_with_craigs_symbols(monkeypatch):
    """MATLAB 6C's two plots, as notebook 06 draws them: legends theta_i [deg] and theta-dot_i [rad/s]."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = {c.get("id"): "".join(c["source"]) for c in _cells("06_matlab_6c")}
    space = {}
    for cell in ("06-01", "06-03", "06-04"):
        exec(compile(cells[cell], f"06_matlab_6c[{cell}]", "exec"), space)
    ax = space["ax"]
    legends = [[t.get_text() for t in a.get_legend().get_texts()] for a in ax]
    plt.close("all")
    assert legends[0] == [rf"$\theta_{j}$ [deg]" for j in (1, 2, 3)]
    assert legends[1] == [rf"$\dot\theta_{j}$ [rad/s]" for j in (1, 2, 3)]
    assert [a.get_ylabel() for a in ax] == ["joint angle [deg]", "joint rate [rad/s]"]
