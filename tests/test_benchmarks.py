"""The benchmark scripts' ``--check`` runs: reduced sizes end to end, figures finite, no timing assertions.

A slow tier (``python -m pytest -q -m slow``): each script compiles and
measures for tens of seconds.
"""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rne.codegen import cache

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def run(script, tmp_path, timeout=600):
    env = dict(os.environ)
    env.pop("RNE_RTB_PYTHON", None)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--check", "--out", str(tmp_path)],
                         env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_bench_latency(tmp_path):
    pytest.importorskip("pinocchio")
    pytest.importorskip("matplotlib")
    out = run("bench_latency.py", tmp_path)
    assert "## Latency goals" in out and "pin.rnea" in out
    md = (tmp_path / "latency.md").read_text()
    assert "forward_dynamics" in md and "simulate" in md
    assert (tmp_path / "latency.png").stat().st_size > 1000


def test_bench_kinematics(tmp_path):
    pytest.importorskip("pinocchio")
    run("bench_kinematics.py", tmp_path)
    text = (tmp_path / "kinematics.md").read_text()
    assert "`jacobian(panda_hand_tcp, its own axes)`" in text and "pinocchio loop" in text


def test_bench_batch(tmp_path):
    pytest.importorskip("pinocchio")
    run("bench_batch.py", tmp_path)
    text = (tmp_path / "batch.md").read_text()
    assert "pin loop" in text and "pin parallel 1" in text and "float32" in text and "CPU:" in text
    assert "## Targets" in text and "## Scaling with the number of joints" in text
    assert ("| ur5 | 6 | rnea |" in text) and ("compiled 1" in text) == cache.TIER


def test_bench_ensemble(tmp_path):
    run("bench_ensemble.py", tmp_path)
    text = (tmp_path / "ensemble.md").read_text()
    assert "| pure |" in text and "CPU:" in text
    if cache.TIER:
        assert "equals the runs one by one to the bit" in text
    if importlib.util.find_spec("mujoco"):
        assert "MuJoCo rollout, 1 thread" in text


def test_bench_integrators(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_integrators", ROOT / "benchmarks" / "bench_integrators.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.main(["--check", "--out", str(tmp_path)])
    report = (tmp_path / "integrators.md").read_text()
    for heading in ("craig3 (b)", "MATLAB 6C", "Puma 560 + friction", "Fastest method", "Energy drift",
                    "Exact Jacobians for Radau and BDF"):
        assert heading in report
    for method in ("euler", "rk4", "implicit_damping", "RK45", "DOP853", "Radau", "stick_slip"):
        assert f"| {method} |" in report
    assert len(list(tmp_path.glob("wp_*.png"))) == 3


def test_bench_derivatives(tmp_path):
    pytest.importorskip("pinocchio")
    out = run("bench_derivatives.py", tmp_path)
    assert "## Targets" in out
    md = (tmp_path / "derivatives.md").read_text()
    assert "computeRNEADerivatives" in md and "Where the time goes" in md and "CPU:" in md


def test_bench_identification(tmp_path):
    pytest.importorskip("pinocchio")
    out = run("bench_identification.py", tmp_path)
    assert "computeJointTorqueRegressor" in out
    text = (tmp_path / "identification.md").read_text()
    for heading in ("## The joint torque regressor", "## A parameter sweep", "## Identification",
                    "## External wrenches"):
        assert heading in text
    assert "| Puma 560 |" in text and "| UR5 |" in text and "CPU:" in text


def test_bench_distributed(tmp_path):
    pytest.importorskip("distributed")
    run("bench_distributed.py", tmp_path)
    text = (tmp_path / "distributed.md").read_text()
    assert "CPU:" in text and "distributed 20" in text and "LocalCluster: 2 worker processes" in text
    assert "`rnea`" in text and "MATLAB 6C ensemble" in text and "pickle size" in text
    assert "| yes |" in text and "| NO |" not in text          # every cluster run equal to one process


def test_bench_roofline(tmp_path):
    if not cache.TIER:
        pytest.skip("the compiled tier is off (numba missing or RNE_BACKEND=numpy)")
    out = run("bench_roofline.py", tmp_path)               # exits non-zero if the two forms disagree
    text = (tmp_path / "roofline.md").read_text()
    assert "## Measured peak" in text and "| float64 |" in text and "| planar3 | 3 | rnea | float64 | 1 |" in text
    assert "| ur5 |" in text or "ur5: not installed" in out
