"""Craig's UPDATE, simulate, and the integrators."""

import numpy as np
import pytest

import rne
from rne.simulation import METHODS, TABLEAUS

B0 = np.radians([30.0, 30.0, 10.0])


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


def test_craig3_a_hangs_at_rest():
    m = rne.models.craig3()
    th, thd = np.radians([-90.0, 0.0, 0.0]), np.zeros(3)
    for _ in range(5):
        th, thd = rne.update(m, np.zeros(3), 0.1, th, thd)
    np.testing.assert_allclose(th, np.radians([-90.0, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(thd, 0, atol=1e-12)


def energy_drift(method, dt, duration=0.5):
    m = rne.models.craig3()
    tr = rne.simulate(m, B0, np.zeros(3), duration, dt=dt, method=method, every=duration)
    E = tr.total_energy
    return abs(E[-1] - E[0])


@pytest.mark.parametrize("method, dt", [("euler", 4e-3), ("semi_implicit_euler", 4e-3), ("midpoint", 1e-2), ("rk4", 2e-2)])
def test_craig3_b_energy_error_has_the_method_order(method, dt):
    """Test (b): no friction, so the energy error is the integrator's; halving dt divides it by 2^order."""
    e1, e2 = energy_drift(method, dt), energy_drift(method, dt / 2)
    order = np.log2(e1 / e2)
    assert abs(order - METHODS[method]) < 0.35, (method, e1, e2, order)


def test_craig3_b_rk4_keeps_energy():
    assert energy_drift("rk4", 1e-3, duration=1.0) < 1e-9 * 33.0


def test_craig3_c_decays_to_the_hanging_rest():
    m = rne.models.craig3(viscous=5.0)
    tr = rne.simulate(m, B0, np.zeros(3), 20.0, dt=1e-2, method="rk4", every=1.0)
    np.testing.assert_allclose(tr.q[-1, :2], np.radians([-90.0, 0.0]), atol=np.radians(0.05))
    assert np.max(np.abs(tr.qd[-1])) < 1e-3
    assert np.all(np.diff(tr.total_energy) < 0)  # friction only takes energy out


def test_update_matches_simulate_and_steps_exactly():
    m = rne.models.craig3()
    th, thd = rne.update(m, np.zeros(3), 0.05, B0, np.zeros(3), dt=1e-2, method="rk4")
    tr = rne.simulate(m, B0, np.zeros(3), 0.05, dt=1e-2, method="rk4")
    np.testing.assert_allclose(th, tr.q[-1], rtol=1e-15)
    assert len(tr) == 6 and np.allclose(tr.t, np.linspace(0, 0.05, 6))
    # Craig's Euler step written out
    qdd = rne.forward_dynamics(m, B0, np.zeros(3), np.zeros(3))
    th, thd = rne.update(m, np.zeros(3), 1e-3, B0, np.zeros(3), dt=1e-3)
    np.testing.assert_allclose(thd, qdd * 1e-3, rtol=1e-15)
    np.testing.assert_allclose(th, B0 + 0.5 * qdd * 1e-6, rtol=1e-15)


def test_trajectory_records_torque_and_acceleration():
    m = rne.models.planar3().replace(gravity=(0, 0, 0))
    tau = lambda t, q, qd: np.array([20.0, 5.0, 1.0]) * np.cos(t)  # noqa: E731
    tr = rne.simulate(m, np.radians([-60, 90, 30]), np.zeros(3), 0.2, torque=tau, dt=0.01, every=0.05)
    assert tr.q.shape == tr.qd.shape == tr.qdd.shape == tr.tau.shape == (5, 3)
    np.testing.assert_allclose(tr.tau[2], [20 * np.cos(0.1), 5 * np.cos(0.1), np.cos(0.1)])
    np.testing.assert_allclose(tr.qdd, rne.forward_dynamics(m, tr.q, tr.qd, tr.tau), rtol=1e-12)


def test_adaptive_methods_agree_with_rk4():
    """MATLAB 6C for 1 s: constant torque, no gravity."""
    m = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0, tau = np.radians([-60, 90, 30]), [20.0, 5.0, 1.0]
    ref = rne.simulate(m, q0, np.zeros(3), 1.0, torque=tau, dt=1e-3, method="rk4", every=1.0)
    for method in ("RK45", "DOP853", "Radau"):
        tr = rne.simulate(m, q0, np.zeros(3), 1.0, torque=tau, dt=0.5, method=method, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tr.t, [0, 0.5, 1.0])
        np.testing.assert_allclose(tr.q[-1], ref.q[-1], atol=1e-8)


def test_batched_simulation():
    m = rne.models.craig3()
    q0 = np.stack([B0, np.radians([-90, 0, 0])])
    tr = rne.simulate(m, q0, np.zeros((2, 3)), 0.1, dt=1e-2)
    assert tr.q.shape == (11, 2, 3)
    single = rne.simulate(m, B0, np.zeros(3), 0.1, dt=1e-2)
    np.testing.assert_allclose(tr.q[:, 0], single.q, rtol=1e-14)
    assert tr.total_energy.shape == (11, 2)


@pytest.mark.parametrize("call, error, match", [
    (lambda m: rne.update(m, [0, 0, 0], 0.0, B0, [0, 0, 0]), ValueError, "period must be finite and > 0"),
    (lambda m: rne.update(m, [0, 0, 0], 0.1, B0, [0, 0, 0], dt=-1e-3), ValueError, "dt must be"),
    (lambda m: rne.update(m, [0, 0], 0.1, B0, [0, 0, 0]), ValueError, r"tau must have shape \(\.\.\., 3\)"),
    (lambda m: rne.update(m, [0, 0, 0], 0.1, B0, [0, 0, 0], method="leapfrog"), ValueError, "method must be one of"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, torque=lambda t, q, qd: [0, 0]), ValueError, "torque callback must return shape"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, torque=lambda t, q, qd: [0, np.nan, 0]), ValueError, "NaN"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, every=0.0015), ValueError, "every must be a multiple"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], "1s"), TypeError, "duration must be a real number"),
    (lambda m: rne.simulate(m, B0, [0, 0], 0.1), ValueError, r"qd0 must have shape"),
])
def test_bad_simulation_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call(rne.models.craig3())
