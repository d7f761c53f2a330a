"""Excitation design (rne.identification.excitation): within the limits, well conditioned, deterministic."""

import warnings

import numpy as np
import pytest

import rne
from conftest import panda_arm as panda


def test_excitation_is_within_limits_and_well_conditioned():
    arm = panda()
    ex = rne.excitation(arm, iterations=10)
    lo, hi = arm.qlim.T
    assert ex.t.shape == (500,) and ex.q.shape == ex.qd.shape == ex.qdd.shape == (500, 7)
    assert np.all(ex.q >= lo) and np.all(ex.q <= hi)
    assert np.all(ex.q >= ex.limits[:, 0]) and np.all(ex.q <= ex.limits[:, 1])   # inside the 5 % margins
    assert np.all(np.abs(ex.qd) <= 2.0) and np.all(np.abs(ex.qdd) <= 10.0)       # the default limits
    base = rne.base_parameters(arm)
    A = rne.regressor(arm, ex.q, ex.qd, ex.qdd)[..., base.columns].reshape(-1, base.b)
    assert ex.cond == pytest.approx(np.linalg.cond(A), rel=1e-8)
    # the samples are the series: derivatives by the coefficients agree with finite differences of q
    q, qd, qdd = ex.at(ex.t[:50])
    np.testing.assert_allclose(q, ex.q[:50], atol=1e-12)
    qp, qdp, _ = ex.at(ex.t[:50] + 1e-6)
    np.testing.assert_allclose((qp - q) / 1e-6, qd, atol=1e-4)
    np.testing.assert_allclose((qdp - qd) / 1e-6, qdd, atol=1e-4)
    # random Fourier series with the same harmonics, scaled into the same limits
    random = [rne.excitation(arm, starts=1, iterations=0, seed=s).cond for s in range(6)]
    assert ex.cond < 0.5 * np.median(random) and ex.cond <= ex.initial_cond, (ex.cond, random)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rne.ConditioningWarning)           # a designed excitation: no warning
        est = rne.identify(arm, ex.q, ex.qd, ex.qdd, rne.rnea(arm, ex.q, ex.qd, ex.qdd))
    assert est.cond == pytest.approx(ex.cond, rel=1e-8)


def test_excitation_is_deterministic_and_checks_its_arguments():
    m = rne.models.puma560()
    a = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=3, seed=2,
                       velocity=1.0, acceleration=4.0)
    b = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=3, seed=2,
                       velocity=1.0, acceleration=4.0)
    np.testing.assert_array_equal(a.coefficients, b.coefficients)
    assert a.coefficients.shape == (7, 6) and a.harmonics == 3
    assert np.all(np.abs(a.qd) <= 1.0) and np.all(np.abs(a.qdd) <= 4.0)
    c = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=0, seed=3)
    assert not np.array_equal(c.coefficients, a.coefficients)
    limits = np.tile([-0.5, 0.5], (6, 1))
    d = rne.excitation(m, harmonics=2, iterations=0, limits=limits, margin=0.0)
    assert np.all(np.abs(d.q) <= 0.5) and np.max(np.abs(d.q)) > 0.45          # scaled to reach the limits
    with pytest.raises(ValueError, match="limits must be position limits of shape"):
        rne.excitation(m, limits=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="harmonics must be an integer >= 1"):
        rne.excitation(m, harmonics=0)
    with pytest.raises(ValueError, match="duration must be a finite number > 0"):
        rne.excitation(m, duration=-1.0)
    with pytest.raises(ValueError, match="velocity limits must be finite and > 0"):
        rne.excitation(m, velocity=0.0)
    with pytest.raises(ValueError, match="fewer than the 58 base parameters"):
        rne.excitation(m, duration=0.1, rate=50.0)
