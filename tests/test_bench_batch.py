"""Smoke test: the batch benchmark runs end to end in --quick mode (no timing assertions)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_bench_batch_quick(tmp_path):
    pytest.importorskip("pinocchio")
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_batch.py"), "--quick", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "batch.md").read_text()
    assert "pinocchio loop" in text and "float32" in text and "CPU:" in text
