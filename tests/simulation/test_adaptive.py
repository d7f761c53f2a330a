"""scipy's adaptive methods (rne.simulation.adaptive): agreement with RK4, tolerances, the implicit ones' Jacobian."""

import numpy as np
import pytest

import rne
from conftest import B0, Q6C, TAU6C
from rne.simulation import ADAPTIVE


def test_adaptive_methods_agree_on_matlab_6c():
    """MATLAB 6C: planar3, no gravity, tau = (20, 5, 1), theta0 = (-60, 90, 30) deg, 4 s."""
    model = rne.models.planar3().replace(gravity=(0, 0, 0))
    ref = rne.simulate(model, Q6C, np.zeros(3), 4.0, torque=TAU6C, dt=1e-2, method="rk4", every=1.0)
    for method in ADAPTIVE:
        tr = rne.simulate(model, Q6C, np.zeros(3), 4.0, torque=TAU6C, dt=1.0, method=method, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(tr.q, ref.q, atol=1e-6, err_msg=method)
        np.testing.assert_allclose(tr.qd, ref.qd, atol=1e-6, err_msg=method)
        assert abs(tr.energy_error()[-1]) < 1e-6 * tr.work_tau[-1]


@pytest.mark.parametrize("kw, error, match", [
    (dict(rtol=0.0), ValueError, "rtol must be"),
    (dict(atol="tight"), TypeError, "atol must be a real number"),
])
def test_bad_tolerances(kw, error, match):
    with pytest.raises(error, match=match):
        rne.simulate(rne.models.craig3(), B0, np.zeros(3), 0.1, method="RK45", **kw)


def test_adaptive_methods_agree_with_rk4():
    """MATLAB 6C for 1 s: constant torque, no gravity."""
    m = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0, tau = np.radians([-60, 90, 30]), [20.0, 5.0, 1.0]
    ref = rne.simulate(m, q0, np.zeros(3), 1.0, torque=tau, dt=1e-3, method="rk4", every=1.0)
    for method in ("RK45", "DOP853", "Radau"):
        tr = rne.simulate(m, q0, np.zeros(3), 1.0, torque=tau, dt=0.5, method=method, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tr.t, [0, 0.5, 1.0])
        np.testing.assert_allclose(tr.q[-1], ref.q[-1], atol=1e-8)


def test_state_jacobian_equals_differences_of_the_rate():
    """Rows q, qd and both work integrals; friction, and a torque law that depends on the state."""
    from rne.simulation.adaptive import state_jacobian
    from rne.simulation.system import System

    m = rne.models.puma560()
    n = m.n
    rng = np.random.default_rng(3)
    for torque in (np.arange(6.0), lambda t, q, qd: -20 * np.sin(q) - 3 * qd * np.abs(qd) + t):
        for shape in ((), (2,)):
            dyn = System(m, torque, shape, np.float64, "Radau")
            y = np.concatenate([rng.normal(size=shape + (n,)), rng.uniform(0.5, 1, shape + (n,)),
                                np.zeros(shape + (2,))], axis=-1)

            def rate(y):
                acc, _, power = dyn.arrays(0.3, y[..., :n], y[..., n:2 * n])
                return np.concatenate([y[..., n:2 * n], acc, power], axis=-1)

            J = state_jacobian(dyn, 0.3, y)
            assert J.shape == shape + (2 * n + 2, 2 * n + 2)
            e = 1e-6
            diff = np.stack([(rate(y + e * d) - rate(y - e * d)) / (2 * e) for d in np.eye(2 * n + 2)], axis=-1)
            assert np.abs(J - diff).max() < 1e-6 * np.abs(diff).max(), (shape, callable(torque))
            assert np.all(J[..., 2 * n:] == 0)                               # nothing depends on the work


@pytest.mark.parametrize("method", ["Radau", "BDF", "LSODA"])
def test_implicit_methods_take_the_exact_jacobian(method):
    """Craig's arm with stiff viscous friction; one arm and a batch (a sparse block-diagonal Jacobian)."""
    from rne.simulation.adaptive import simulate_adaptive
    from rne.simulation.system import System

    m = rne.models.craig3(viscous=20.0)
    q0 = np.stack([B0, -B0, 2 * B0])
    ref = rne.simulate(m, q0, np.zeros((3, 3)), 0.5, dt=1e-3, method="rk4", every=0.5)        # error 3e-11
    one = rne.simulate(m, B0, np.zeros(3), 0.5, dt=0.5, method=method, rtol=1e-7, atol=1e-10)
    batch = rne.simulate(m, q0, np.zeros((3, 3)), 0.5, dt=0.5, method=method, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(one.q[-1], ref.q[-1, 0], atol=1e-6)
    np.testing.assert_allclose(batch.q[-1], ref.q[-1], atol=1e-6)
    assert one.njev is not None and ref.njev is None
    assert abs(one.energy_error()[-1]) < 1e-6 * one.work_friction[-1]          # the work rows are right
    system = System(m, None, (3,), np.float64, method)                          # scipy's own differences
    fd = simulate_adaptive(system, q0, np.zeros((3, 3)), (3,), 1, 0.5, 1, method, 1e-7, 1e-10, jacobian=False)
    np.testing.assert_allclose(fd.q[-1], ref.q[-1], atol=1e-6)
    if method != "LSODA":                                                        # the differences cost evaluations
        assert batch.nfev < fd.nfev
