"""Integrators that tell the truth: order, energy, stiff damping, Coulomb stick-slip."""

import warnings

import numpy as np
import pytest

import rne
from rne.simulation import ADAPTIVE, METHODS, STABILITY, StabilityWarning, damping_rate, solve_stick_slip
from rne.simulation.implicit import _coordinate_descent

B0 = np.radians([30.0, 30.0, 10.0])
Q6C, TAU6C = np.radians([-60.0, 90.0, 30.0]), np.array([20.0, 5.0, 1.0])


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


def push(t, q, qd):
    return np.array([3.0 * np.sin(2 * t), 2.0 * np.cos(3 * t), 0.5])


@pytest.mark.parametrize("method, dt, tol", [("rk4", 2e-3, 1e-9), ("DOP853", 0.1, 1e-8), ("implicit_damping", 1e-3, 2e-2)])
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


def coulomb_arm(c=5.0):
    return rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0), coulomb=c)


def switches(qd):
    """Number of changes of the stick / slip-forward / slip-backward state of each joint."""
    return np.sum(np.diff(np.sign(qd), axis=0) != 0, axis=0)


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
    # explicit Euler on the same arm chatters around qd = 0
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
        np.testing.assert_allclose(_coordinate_descent(A, r, cp, cm), v, atol=1e-9)  # the fallback agrees


def test_puma560_with_friction_is_fast_and_never_gains_energy():
    puma = rne.models.puma560()
    tr = rne.simulate(puma, rne.models.puma560.qn, np.zeros(6), 1.0, dt=1e-3, method="implicit_damping", every=0.01)
    assert tr.nfev == 1000                               # one mass matrix + bias torques per step
    E = tr.total_energy
    assert np.all(np.diff(E) <= 0)
    assert abs(tr.energy_error()[-1]) < 1e-3 * tr.work_friction[-1]
    # joints 1, 4, 6 feel no gravity at qn, and joint 5's gravity load is within its Coulomb limit
    np.testing.assert_array_equal(tr.q[:, [0, 3, 4, 5]], np.broadcast_to(rne.models.puma560.qn[[0, 3, 4, 5]], (len(tr), 4)))


def test_stiff_damping_guard_fires_and_names_a_stable_method():
    model = rne.models.craig3(viscous=500.0)
    assert 1e-3 * damping_rate(model, B0) > STABILITY["euler"]
    with pytest.warns(StabilityWarning, match="implicit_damping"):
        with pytest.raises(FloatingPointError, match="implicit_damping"):
            rne.simulate(model, B0, np.zeros(3), 1.0, dt=1e-3, method="euler")
    with pytest.warns(StabilityWarning, match="rk4"):
        rne.simulate(model, B0, np.zeros(3), 1e-3, dt=1e-3, method="rk4")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = rne.simulate(model, B0, np.zeros(3), 1.0, dt=1e-3, method="implicit_damping", every=0.1)
        th, _ = rne.update(model, np.zeros(3), 0.01, B0, np.zeros(3), method="implicit_damping")
    assert np.all(np.isfinite(tr.q)) and np.all(np.diff(tr.total_energy) < 0)
    with pytest.warns(StabilityWarning):
        with pytest.raises(FloatingPointError):
            rne.update(model, np.zeros(3), 1.0, B0, np.zeros(3), dt=1e-3, method="euler")


def test_adaptive_methods_agree_on_matlab_6c():
    """MATLAB 6C: planar3, no gravity, tau = (20, 5, 1), theta0 = (-60, 90, 30) deg, 4 s."""
    model = rne.models.planar3().replace(gravity=(0, 0, 0))
    ref = rne.simulate(model, Q6C, np.zeros(3), 4.0, torque=TAU6C, dt=1e-2, method="rk4", every=1.0)
    for method in ADAPTIVE:
        tr = rne.simulate(model, Q6C, np.zeros(3), 4.0, torque=TAU6C, dt=1.0, method=method, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(tr.q, ref.q, atol=1e-6, err_msg=method)
        np.testing.assert_allclose(tr.qd, ref.qd, atol=1e-6, err_msg=method)
        assert abs(tr.energy_error()[-1]) < 1e-6 * tr.work_tau[-1]


class Stop(Exception):
    pass


def stop(t, q, qd):
    raise Stop


def test_adaptive_methods_warn_on_coulomb_friction():
    """A stuck joint makes RK45 crawl (the step shrinks towards zero), so the run is stopped at once."""
    with pytest.warns(RuntimeWarning, match="implicit_damping"), pytest.raises(Stop):
        rne.simulate(coulomb_arm(), Q6C, np.zeros(3), 0.01, torque=stop, method="RK45", dt=0.01)


@pytest.mark.parametrize("kw, error, match", [
    (dict(rtol=0.0), ValueError, "rtol must be"),
    (dict(atol="tight"), TypeError, "atol must be a real number"),
])
def test_bad_tolerances(kw, error, match):
    with pytest.raises(error, match=match):
        rne.simulate(rne.models.craig3(), B0, np.zeros(3), 0.1, method="RK45", **kw)


def test_implicit_damping_converges_to_the_event_driven_solution():
    """Puma 560 with friction, 0.3 s: first-order convergence of the time-stepping stick-slip
    to the event-driven one (mode switching + DOP853) of the same friction law."""
    puma, qn = rne.models.puma560(), rne.models.puma560.qn
    ref = rne.simulate(puma, qn, np.zeros(6), 0.3, dt=0.3, method="stick_slip", rtol=1e-10, atol=1e-10)
    err = [np.max(np.abs(rne.update(puma, np.zeros(6), 0.3, qn, np.zeros(6), dt=dt, method="implicit_damping")[0] - ref.q[-1]))
           for dt in (4e-3, 2e-3, 1e-3)]
    assert err[-1] < np.radians(0.05), np.degrees(err)
    np.testing.assert_allclose(np.log2(np.divide(err[:-1], err[1:])), 1.0, atol=0.15)


def test_event_driven_stick_slip():
    """Holds below the limit, slips above it, comes to rest in the friction cone; the energy balance closes."""
    arm = coulomb_arm()
    held = rne.simulate(arm, Q6C, np.zeros(3), 0.5, torque=[0.0, 0.0, 4.9], dt=0.1, method="stick_slip")
    np.testing.assert_array_equal(held.qd, 0)
    slip = rne.simulate(arm, Q6C, np.zeros(3), 0.5, torque=[0.0, 0.0, 5.5], dt=0.1, method="stick_slip")
    assert np.all(slip.qd[1:, 2] > 0)
    model = rne.models.craig3().replace(coulomb=[15.0, 8.0, 1.0], viscous=2.0)
    tr = rne.simulate(model, B0, np.zeros(3), 3.0, dt=0.01, method="stick_slip", rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(tr.qd[-1], 0)
    assert np.all(np.abs(rne.gravity_torques(model, tr.q[-1])) <= model.coulomb.min(axis=1))
    assert np.all(switches(tr.qd) <= 5 * 3.0)
    assert np.max(np.abs(tr.energy_error())) < 1e-6 * tr.work_friction[-1]
    assert np.all(np.diff(tr.total_energy) <= 1e-9)
    with pytest.raises(ValueError, match="one arm at a time"):
        rne.simulate(model, np.stack([B0, B0]), np.zeros((2, 3)), 0.1, method="stick_slip")


def test_batched_implicit_damping_matches_single_runs():
    puma, qn = rne.models.puma560(), rne.models.puma560.qn
    q0 = np.stack([qn, qn + 0.3])
    tr = rne.simulate(puma, q0, np.zeros((2, 6)), 0.05, dt=5e-3, method="implicit_damping")
    assert tr.q.shape == (11, 2, 6) and tr.work_friction.shape == (11, 2)
    for k in range(2):
        single = rne.simulate(puma, q0[k], np.zeros(6), 0.05, dt=5e-3, method="implicit_damping")
        np.testing.assert_allclose(tr.q[:, k], single.q, rtol=1e-12, atol=1e-14)
