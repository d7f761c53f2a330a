"""The fixed-step methods as data (rne.simulation.methods): tableaus, convergence order, energy kept (Craig's
test (b)).
"""

import numpy as np
import pytest

import rne
from conftest import B0
from rne.simulation import METHODS, TABLEAUS


def final_state(model, method, dt, duration=0.4, **kw):
    tr = rne.simulate(model, B0, np.zeros(3), duration, dt=dt, method=method, every=duration, **kw)
    return np.concatenate([tr.q[-1], tr.qd[-1]])


@pytest.mark.parametrize("method", sorted(METHODS))
def test_convergence_order_by_halving_the_step(method):
    """Differences of successive halvings shrink by 2^order (Richardson)."""
    model = rne.models.craig3(viscous=5.0)             # test (c): smooth, damped
    dt = {"rk4": 5e-3, "midpoint": 0.01}.get(method, 4e-3)
    x1, x2, x4 = (final_state(model, method, dt / k) for k in (1, 2, 4))
    order = np.log2(np.linalg.norm(x1 - x2) / np.linalg.norm(x2 - x4))
    assert abs(order - METHODS[method]) < 0.25, (method, order)


def test_rk4_keeps_the_energy_of_craig3_b():
    """60 s of the passive triple pendulum, RK4 at 1 ms (240000 dynamics calls,
    about a second on the floats path): the energy stays within 1e-6 relative."""
    tr = rne.simulate(rne.models.craig3(), B0, np.zeros(3), 60.0, dt=1e-3, method="rk4", every=0.1)
    E = tr.total_energy
    assert np.max(np.abs(E - E[0])) < 1e-6 * abs(E[0])
    assert tr.nfev == 4 * 60000
    np.testing.assert_array_equal(tr.work_tau, 0)
    np.testing.assert_array_equal(tr.work_friction, 0)


def test_tableaus_are_consistent():
    for name, tab in TABLEAUS.items():
        A, b, c = np.array(tab.A), np.array(tab.b), np.array(tab.c)
        assert np.allclose(A.sum(axis=1), c), name
        assert np.isclose(b.sum(), 1), name
        assert not np.triu(A).any(), name  # explicit
        if tab.order >= 2:
            assert np.isclose(b @ c, 1 / 2), name
        if tab.order >= 4:
            assert np.isclose(b @ c**2, 1 / 3) and np.isclose(b @ A @ c, 1 / 6), name
            assert np.isclose(b @ c**3, 1 / 4) and np.isclose(b @ (c * (A @ c)), 1 / 8), name
            assert np.isclose(b @ A @ c**2, 1 / 12) and np.isclose(b @ A @ A @ c, 1 / 24), name


def energy_drift(method, dt, duration=0.5):
    m = rne.models.craig3()
    tr = rne.simulate(m, B0, np.zeros(3), duration, dt=dt, method=method, every=duration)
    E = tr.total_energy
    return abs(E[-1] - E[0])


@pytest.mark.parametrize("method, dt",
                         [("euler", 4e-3), ("semi_implicit_euler", 4e-3), ("midpoint", 1e-2), ("rk4", 2e-2)])
def test_craig3_b_energy_error_has_the_method_order(method, dt):
    """Test (b): no friction, so the energy error is the integrator's; halving dt divides it by 2^order."""
    e1, e2 = energy_drift(method, dt), energy_drift(method, dt / 2)
    order = np.log2(e1 / e2)
    assert abs(order - METHODS[method]) < 0.35, (method, e1, e2, order)


def test_craig3_b_rk4_keeps_energy():
    assert energy_drift("rk4", 1e-3, duration=1.0) < 1e-9 * 33.0
