import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(code):
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          env={"PYTHONPATH": str(ROOT), "PATH": ""})


def test_submodules_reachable_as_attributes():
    # a fresh interpreter: `import rne` alone must give rne.plot and rne.exercises
    out = _run("import rne, sys; assert 'matplotlib' not in sys.modules; "
               "print(callable(rne.plot.snapshots), callable(rne.exercises.matlab_6b))")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True"]


def test_unknown_attribute_raises_attribute_error():
    out = _run("import rne\ntry:\n    rne.no_such_thing\nexcept AttributeError as e:\n    print(e)")
    assert out.returncode == 0, out.stderr
    assert "no_such_thing" in out.stdout
