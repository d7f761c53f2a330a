"""Smoke tests of the benchmark scripts (``--quick``; no timing assertions)."""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_bench_latency_quick(tmp_path):
    pytest.importorskip("pinocchio")
    pytest.importorskip("matplotlib")
    env = dict(os.environ)
    env.pop("RNE_RTB_PYTHON", None)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    script = os.path.join(ROOT, "benchmarks", "bench_latency.py")
    res = subprocess.run([sys.executable, script, "--quick", "--out", str(tmp_path)], env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "## Latency goals" in res.stdout and "pin.rnea" in res.stdout
    md = (tmp_path / "latency.md").read_text()
    assert "forward_dynamics" in md and "simulate" in md
    assert (tmp_path / "latency.png").stat().st_size > 1000
