"""The simulated motion (rne.simulation.trajectory): the work and energy balance, the recorded torque and qdd."""

import numpy as np
import pytest

import rne
from conftest import B0


def push(t, q, qd):
    return np.array([3.0 * np.sin(2 * t), 2.0 * np.cos(3 * t), 0.5])


@pytest.mark.parametrize("method, dt, tol",
                         [("rk4", 2e-3, 1e-9), ("DOP853", 0.1, 1e-8), ("implicit_damping", 1e-3, 2e-2)])
def test_work_balance_closes(method, dt, tol):
    """E(t) - E(0) = W_tau - W_friction, to the integrator's error (relative to the work done)."""
    model = rne.models.craig3(viscous=5.0)
    tr = rne.simulate(model, B0, np.zeros(3), 1.0, torque=push, dt=dt, method=method, every=0.1)
    W_tau, W_f = tr.work()
    assert np.all(np.diff(W_f) > 0)                     # friction only takes energy out
    assert np.max(np.abs(tr.energy_error())) < tol * W_f[-1], np.abs(tr.energy_error()).max() / W_f[-1]


@pytest.mark.parametrize("method", ["rk4", "implicit_damping"])
def test_viscous_friction_energy_decreases_monotonically(method):
    tr = rne.simulate(rne.models.craig3(viscous=5.0), B0, np.zeros(3), 2.0, dt=5e-3, method=method, every=0.02)
    E = tr.total_energy
    assert np.all(np.diff(E) < 0)
    np.testing.assert_allclose(E[-1] - E[0], -tr.work_friction[-1], rtol=1e-6 if method == "rk4" else 1e-2)


def test_trajectory_records_torque_and_acceleration():
    m = rne.models.planar3().replace(gravity=(0, 0, 0))
    tau = lambda t, q, qd: np.array([20.0, 5.0, 1.0]) * np.cos(t)  # noqa: E731
    tr = rne.simulate(m, np.radians([-60, 90, 30]), np.zeros(3), 0.2, torque=tau, dt=0.01, every=0.05)
    assert tr.q.shape == tr.qd.shape == tr.qdd.shape == tr.tau.shape == (5, 3)
    np.testing.assert_allclose(tr.tau[2], [20 * np.cos(0.1), 5 * np.cos(0.1), np.cos(0.1)])
    np.testing.assert_allclose(tr.qdd, rne.forward_dynamics(m, tr.q, tr.qd, tr.tau), rtol=1e-12)
