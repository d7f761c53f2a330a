"""Smoke test of benchmarks/bench_integrators.py --quick (no timing assertions)."""

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_integrators.py"


def test_quick_benchmark_writes_its_report(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_integrators", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.main(["--quick", "--out", str(tmp_path)])
    report = (tmp_path / "integrators.md").read_text()
    for heading in ("craig3 (b)", "MATLAB 6C", "Puma 560 + friction", "Fastest method", "Energy drift"):
        assert heading in report
    for method in ("euler", "rk4", "implicit_damping", "RK45", "DOP853", "Radau", "stick_slip"):
        assert f"| {method} |" in report
    assert len(list(tmp_path.glob("wp_*.png"))) == 3
