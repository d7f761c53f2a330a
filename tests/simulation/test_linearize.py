"""Linearization of the state equation (rne.simulation.linearize): continuous time and one step, against differences."""

import numpy as np
import pytest

import rne
from conftest import away_from_rest, central, derivative_arms as arms, rel_err


def test_linearize_continuous_time(rng):
    m = arms()["tree"]
    n = m.n
    q, qd, tau = away_from_rest(rng, n)
    A, B = rne.linearize(m, q, qd, tau)
    assert A.shape == (2 * n, 2 * n) and B.shape == (2 * n, n)

    def f(x, u=tau):
        return np.concatenate([x[n:], rne.forward_dynamics(m, x[:n], x[n:], u)])

    x = np.concatenate([q, qd])
    assert rel_err(A, central(f, x)) < 1e-7
    assert rel_err(B, central(lambda u: f(x, u), tau)) < 1e-7
    np.testing.assert_array_equal(A[:n], np.hstack([np.zeros((n, n)), np.eye(n)]))
    batch = rne.linearize(m, np.stack([q, q]), qd, tau)
    for a, b in zip(batch, (A, B)):
        assert a.shape == (2,) + b.shape and rel_err(a[1], b) < 1e-14


def test_craig3_upright_is_unstable_and_hanging_is_stable():
    m = rne.models.craig3()
    up, down = np.array([np.pi / 2, 0, 0]), np.array([-np.pi / 2, 0, 0])
    A, B = rne.linearize(m, up, np.zeros(3), rne.gravity_torques(m, up))
    assert np.linalg.eigvals(A).real.max() > 1.0
    A, B = rne.linearize(m, down, np.zeros(3), rne.gravity_torques(m, down))
    assert np.abs(np.linalg.eigvals(A).real).max() < 1e-6            # undamped: oscillation
    assert np.linalg.matrix_rank(np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(6)])) == 6


@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")    # the map with coulomb * sign(qd) is the one linearized
@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_linearize_one_step_equals_differences_of_update(rng, method):
    m = arms()["chain"]
    n, dt = m.n, 0.01
    q, qd, tau = away_from_rest(rng, n)
    A, B = rne.linearize(m, q, qd, tau, dt=dt, method=method)

    def phi(x, u=tau):
        return np.concatenate(rne.update(m, u, dt, x[:n], x[n:], dt=dt, method=method))

    x = np.concatenate([q, qd])
    assert rel_err(A, central(phi, x)) < 1e-8
    assert rel_err(B, central(lambda u: phi(x, u), tau)) < 1e-7
    # a small step is the continuous map to first order: A = I + dt Ac + O(dt^2)
    Ac, Bc = rne.linearize(m, q, qd, tau)
    small = rne.linearize(m, q, qd, tau, dt=1e-6, method=method)
    assert rel_err((small[0] - np.eye(2 * n)) / 1e-6, Ac) < 1e-4 and rel_err(small[1] / 1e-6, Bc) < 1e-4
    batch = rne.linearize(m, np.stack([q, q, q]), qd, tau, dt=dt, method=method)
    assert batch[0].shape == (3, 2 * n, 2 * n) and rel_err(batch[0][2], A) < 1e-14 and rel_err(batch[1][0], B) < 1e-14
