"""``implicit_damping`` and its stick-slip step problem (rne.simulation.implicit): Coulomb friction held and slipped."""

import numpy as np
import pytest

import rne
from conftest import B0, Q6C, coulomb_arm, switches
from rne.simulation import CoulombWarning, solve_stick_slip
from rne.simulation.implicit import coordinate_descent


def test_coulomb_holds_a_joint_below_its_limit():
    tr = rne.simulate(coulomb_arm(), Q6C, np.zeros(3), 1.0, torque=[0.0, 0.0, 4.9], dt=1e-3, method="implicit_damping")
    np.testing.assert_array_equal(tr.qd, 0)
    np.testing.assert_array_equal(tr.q, np.broadcast_to(Q6C, tr.q.shape))
    np.testing.assert_array_equal(tr.work_friction, 0)


def test_coulomb_lets_a_joint_slip_above_its_limit():
    tr = rne.simulate(coulomb_arm(), Q6C, np.zeros(3), 1.0, torque=[0.0, 0.0, 5.5], dt=1e-3, method="implicit_damping")
    assert np.all(tr.qd[1:, 2] > 0)                     # joint 3 slips from the first step on
    assert np.all(switches(tr.qd) <= 1)


def test_stick_slip_does_not_chatter():
    """The swinging arm with Coulomb friction comes to rest within its friction cone, without chattering."""
    model = rne.models.craig3().replace(coulomb=[15.0, 8.0, 1.0], viscous=2.0)
    duration = 3.0
    tr = rne.simulate(model, B0, np.zeros(3), duration, dt=2e-3, method="implicit_damping")
    assert np.all(switches(tr.qd) <= 5 * duration), switches(tr.qd)  # at 2 ms steps a chattering joint switches ~500/s
    np.testing.assert_array_equal(tr.qd[-1], 0)         # at rest ...
    g = rne.gravity_torques(model, tr.q[-1])
    assert np.all(np.abs(g) <= model.coulomb.min(axis=1))  # ... and the friction can hold it there
    assert np.all(np.diff(tr.total_energy) <= 1e-12)
    # explicit Euler on the same arm chatters around qd = 0 (and says so)
    with pytest.warns(CoulombWarning, match="chatters"):
        ex = rne.simulate(model, B0, np.zeros(3), duration, dt=2e-3, method="semi_implicit_euler")
    assert np.max(switches(ex.qd)) > 10 * np.max(switches(tr.qd))


def test_stick_slip_solves_the_step_problem(rng):
    """The active-set solution satisfies the friction law: stuck joints within the limits."""
    for _ in range(50):
        X = rng.normal(size=(5, 5))
        A = X @ X.T + 0.1 * np.eye(5)
        r, cp, cm = rng.normal(size=5) * 3, rng.uniform(0, 2, 5), rng.uniform(0, 2, 5)
        cp[0] = cm[0] = 0.0                                       # a joint without Coulomb friction
        v, f = solve_stick_slip(A, r, cp, cm, np.sign(rng.normal(size=5)))
        np.testing.assert_allclose(A @ v + f, r, atol=1e-12)
        np.testing.assert_allclose(f[v > 0], cp[v > 0], atol=1e-12)
        np.testing.assert_allclose(f[v < 0], -cm[v < 0], atol=1e-12)
        assert np.all((f >= -cm - 1e-12) & (f <= cp + 1e-12))
        np.testing.assert_allclose(coordinate_descent(A, r, cp, cm), v, atol=1e-9)  # the fallback agrees


def test_puma560_with_friction_is_fast_and_never_gains_energy():
    puma = rne.models.puma560()
    tr = rne.simulate(puma, rne.models.puma560.qn, np.zeros(6), 1.0, dt=1e-3, method="implicit_damping", every=0.01)
    assert tr.nfev == 1000                               # one mass matrix + bias torques per step
    E = tr.total_energy
    assert np.all(np.diff(E) <= 0)
    assert abs(tr.energy_error()[-1]) < 1e-3 * tr.work_friction[-1]
    # joints 1, 4, 6 feel no gravity at qn, and joint 5's gravity load is within its Coulomb limit
    np.testing.assert_array_equal(tr.q[:, [0, 3, 4, 5]],
                                  np.broadcast_to(rne.models.puma560.qn[[0, 3, 4, 5]], (len(tr), 4)))


def test_implicit_damping_converges_to_the_event_driven_solution():
    """Puma 560 with friction, 0.3 s: first-order convergence of the time-stepping stick-slip
    to the event-driven one (mode switching + DOP853) of the same friction law."""
    puma, qn = rne.models.puma560(), rne.models.puma560.qn
    ref = rne.simulate(puma, qn, np.zeros(6), 0.3, dt=0.3, method="stick_slip", rtol=1e-10, atol=1e-10)
    err = [np.max(np.abs(rne.update(puma, np.zeros(6), 0.3, qn, np.zeros(6), dt=dt, method="implicit_damping")[0]
                         - ref.q[-1]))
           for dt in (4e-3, 2e-3, 1e-3)]
    assert err[-1] < np.radians(0.05), np.degrees(err)
    np.testing.assert_allclose(np.log2(np.divide(err[:-1], err[1:])), 1.0, atol=0.15)


def test_batched_implicit_damping_matches_single_runs():
    puma, qn = rne.models.puma560(), rne.models.puma560.qn
    q0 = np.stack([qn, qn + 0.3])
    tr = rne.simulate(puma, q0, np.zeros((2, 6)), 0.05, dt=5e-3, method="implicit_damping")
    assert tr.q.shape == (11, 2, 6) and tr.work_friction.shape == (11, 2)
    for k in range(2):
        single = rne.simulate(puma, q0[k], np.zeros(6), 0.05, dt=5e-3, method="implicit_damping")
        np.testing.assert_allclose(tr.q[:, k], single.q, rtol=1e-12, atol=1e-14)
