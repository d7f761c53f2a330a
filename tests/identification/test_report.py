"""The identification report (rne.identification.report): a readable table."""

import rne
from conftest import noisy_data


def test_report_is_a_table():
    truth = rne.models.puma560()
    q, qd, qdd, tau = noisy_data(truth, 100, 0.02, seed=8)
    est = rne.identify(truth, q, qd, qdd, tau, weights="joint", exclude="Ia5")
    text = str(est)
    lines = text.splitlines()
    assert lines[0].startswith("Identified puma560: 6 joints, 100 samples (600 equations), 57 base parameters")
    assert f"condition number: {est.cond:.4g}" in text and f"relative residual: {est.residual:.4e}" in text
    assert "weights 1 / sigma per joint" in text and "not estimated (fixed): Ia5 = 0" in text
    header = next(k for k, line in enumerate(lines) if line.split()[:3] == ["k", "base", "parameter"])
    rows = lines[header + 2:header + 2 + est.base.b]
    for k, row in enumerate(rows):                                          # name, value, std, rel. std, unit
        assert row.split()[0] == str(k) and f"{est.values[k]:.6g}" in row and f"{est.std[k]:.3g}" in row
        assert row.endswith(est.units[k])
    assert rows[0].endswith("kg m^2") and any(r.endswith("N m s/rad") for r in rows) and "%" in rows[0]
    assert "no effect on the torques (not identifiable): m0, mx0" in text
    assert "only in combinations" in text and "[[" not in text                # no matrix dump
    assert repr(est).startswith("<Identified puma560: 57 base parameters, least squares")
