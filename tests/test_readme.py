"""The README's examples run as written: its Python blocks in order, its command lines."""

import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

#: What a block needs beyond numpy and scipy, by what it calls.
NEEDS = {"rne.models.load": "pinocchio", "symbolic": "sympy", "rne.compile": "numba", "distributed": "distributed",
         "physical=True": "cvxpy"}


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}


def _missing(text):
    missing = {mod for key, mod in NEEDS.items() if key in text and importlib.util.find_spec(mod) is None}
    if "rne.compile" in text and os.environ.get("RNE_BACKEND", "").strip().lower() == "numpy":
        missing.add("the compiled tier (RNE_BACKEND=numpy switches it off)")
    return sorted(missing)


def python_blocks():
    return re.findall(r"```python\n(.*?)```", README, flags=re.S)


def command_lines():
    block = README.split("## Command line", 1)[1].split("\n\n", 2)[1]
    return [line.split("#")[0].strip() for line in block.splitlines() if line.strip().startswith("rne ")]


def test_the_readme_has_examples():
    assert len(python_blocks()) >= 4 and len(command_lines()) >= 5


def test_python_blocks_run_in_order(tmp_path):
    """All blocks in one interpreter, in order (a block may use what an earlier one defined)."""
    blocks = python_blocks()
    skipped = [b for b in blocks if _missing(b)]
    code = "\n".join(b for b in blocks if not _missing(b))
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=_env(),
                         timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Warning" not in res.stderr, res.stderr[-3000:]      # the examples run clean
    if skipped:
        pytest.skip(f"{len(skipped)} block(s) need {_missing(''.join(skipped))}")


@pytest.mark.parametrize("line", command_lines())
def test_command_lines_run_as_written(line, tmp_path):
    missing = _missing(line.replace("rne simulate panda", "rne.models.load").replace("exercise 6.14", "symbolic"))
    if missing:
        pytest.skip(f"needs {missing}")
    argv = shlex.split(line)
    res = subprocess.run([sys.executable, "-m", "rne.cli", *argv[1:]], cwd=tmp_path, capture_output=True, text=True,
                         env=_env(), timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Traceback" not in res.stderr


def test_quoted_integrator_figures_state_how_they_recorded():
    """Recording density changes the wall time: the README says how each quoted figure recorded."""
    section = README.split("### Speed against error: integrators", 1)[1].split("###", 1)[0]
    assert "recording" in section and "every = duration" in section
    assert "every step recorded" in README.split("### Speed: simulation and ensembles", 1)[1].split("###", 1)[0]
    checks = README.split("## Simulation: what `simulate` checks for you", 1)[1].split("\n## ", 1)[0]
    assert "recording every 1 ms step" in checks and "every=0.1" in checks


def test_the_docs_speak_of_the_repository_only():
    texts = [README] + [p.read_text() for p in (ROOT / "rne").rglob("*.py")]
    for text in texts:
        for outside in ("API.md", "DESIGN.md", "SCENES.md", "shared API", "API contract"):
            assert outside not in text, outside


def test_the_test_install_is_lean():
    """pip install ".[dev]" pulls what the tests need to execute the notebooks, not the notebook server."""
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]

    def flat(name, seen=()):
        out = []
        for req in extras[name]:
            inner = re.fullmatch(r"rne\[(.*)\]", req)
            out += [x for e in inner.group(1).split(",") for x in flat(e.strip())] if inner else [req]
        return out

    dev = [re.split(r"[<>=\[ ]", r)[0].lower() for r in flat("dev")]
    assert {"nbclient", "nbformat", "ipykernel", "pytest", "pin", "sympy", "matplotlib"} <= set(dev)
    assert not {"jupyter", "jupyterlab", "notebook"} & set(dev)
    assert "jupyter" in [re.split(r"[<>=\[ ]", r)[0] for r in extras["notebooks"]]   # the full Jupyter, apart
