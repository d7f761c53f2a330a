"""Compiled fixed-step simulations (rne.simulation.compiled): equal to the pure loop, ensembles, numba callbacks."""

import warnings

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import rel_err as rel  # noqa: E402
from rne.codegen import cache  # noqa: E402

pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")


@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")   # the Puma's friction, on both paths alike
@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_compiled_simulation_equals_the_pure_loop(method, monkeypatch):
    from rne.codegen import policy

    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    monkeypatch.setattr(policy, "BACKEND", "numba")
    tr = rne.simulate(m, q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    pure = rne.simulate(rne.models.puma560(), q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    assert tr.nfev == pure.nfev and tr.q.shape == pure.q.shape
    for key in ("q", "qd", "qdd", "tau", "work_tau", "work_friction"):
        a, b = getattr(tr, key), getattr(pure, key)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), (method, key)
    assert cache.of(m).memo(("simulate", method, "constant"), dict)["step"] is not None


def test_ensembles_run_on_all_cores_identical_to_serial(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.random.default_rng(0).normal(0, 0.01, (12, 3))
    tau = np.array([20.0, 5.0, 1.0])
    tr = rne.simulate(m, q0, np.zeros(3), 0.2, torque=tau, every=0.05)
    assert tr.q.shape == (5, 12, 3)
    for j in (0, 5, 11):
        one = rne.simulate(m, q0[j], np.zeros(3), 0.2, torque=tau, every=0.05)
        np.testing.assert_array_equal(one.q, tr.q[:, j])
        np.testing.assert_array_equal(one.work_tau, tr.work_tau[:, j])


def test_numba_torque_callback_runs_compiled(monkeypatch):
    import numba

    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")

    @numba.njit
    def pd(t, q, qd):
        return -30.0 * q - 5.0 * qd + np.sin(t)

    m = rne.models.craig3()
    q0 = np.radians([30.0, 30.0, 10.0])
    fast = rne.simulate(m, q0, np.zeros(3), 0.1, torque=pd)
    slow = rne.simulate(m, q0, np.zeros(3), 0.1, torque=lambda t, q, qd: -30.0 * q - 5.0 * qd + np.sin(t))
    assert rel(fast.q, slow.q) < 1e-12 and rel(fast.tau, slow.tau) < 1e-12


def test_compiled_update_and_errors(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.craig3()
    th, thd = rne.update(m, np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3), method="rk4")
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    th2, thd2 = rne.update(rne.models.craig3(), np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3),
                           method="rk4")
    assert rel(th, th2) < 1e-13 and rel(thd, thd2) < 1e-13
    monkeypatch.setattr(policy, "BACKEND", "numba")
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(singular, np.zeros(2), np.zeros(2), 0.01, method="rk4")
    stiff = rne.models.craig3(viscous=1e5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FloatingPointError, match="blew up"):
            rne.simulate(stiff, np.radians([30.0, 30.0, 10.0]), np.zeros(3), 0.5, dt=1e-2, method="euler")
