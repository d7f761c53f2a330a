import io
import subprocess
import sys

import numpy as np
import pytest

from rne import cli


def test_demo_prints_states_verdicts_and_plot(tmp_path):
    out = io.StringIO()
    png = tmp_path / "demo.png"
    runs = cli.demo(plot=str(png), out=out, scale=0.04)
    text = out.getvalue()
    assert "craig3 test (a)" in text and "craig3 test (b)" in text and "craig3 test (c)" in text
    assert "(a) at rest" in text and "(b) energy drift of the euler integrator" in text
    assert np.allclose(runs["b"].t[1] - runs["b"].t[0], 0.1)
    pytest.importorskip("matplotlib")
    assert png.stat().st_size > 10_000


def test_full_demo_verdicts():
    runs = cli.run_craig3_tests(dt=1e-2, method="rk4")
    lines = cli.verdicts(runs)
    assert lines[0].startswith("(a) at rest")
    assert lines[2].startswith("(c) decays to the hanging rest")


def test_console_help():
    res = subprocess.run([sys.executable, "-m", "rne.cli", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "demo" in res.stdout
