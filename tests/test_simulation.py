"""Simulation (rne.simulation): Craig's UPDATE, the methods, energy, stiff damping, Coulomb stick-slip."""

import re
import warnings

import numpy as np
import pytest

import rne
from rne.codegen import cache
from rne.simulation import (ADAPTIVE, EVENT_DRIVEN, METHODS, STABILITY, TABLEAUS, CoulombWarning, StabilityWarning,
                            closed_loop_rates, damping_rate, solve_stick_slip)
from rne.simulation.implicit import coordinate_descent
from rne.simulation.system import System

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
    err = [np.max(np.abs(rne.update(puma, np.zeros(6), 0.3, qn, np.zeros(6), dt=dt, method="implicit_damping")[0]
                         - ref.q[-1]))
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


def test_craig3_a_hangs_at_rest(backend):
    m = rne.models.craig3()
    th, thd = np.radians([-90.0, 0.0, 0.0]), np.zeros(3)
    for _ in range(5):
        th, thd = rne.update(m, np.zeros(3), 0.1, th, thd)
    np.testing.assert_allclose(th, np.radians([-90.0, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(thd, 0, atol=1e-12)
    assert cache.of(m).is_compiled("fd") == (backend == "numba")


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


def test_craig3_c_decays_to_the_hanging_rest(backend):
    m = rne.models.craig3(viscous=5.0)
    tr = rne.simulate(m, B0, np.zeros(3), 20.0, dt=1e-2, method="rk4", every=1.0)
    np.testing.assert_allclose(tr.q[-1, :2], np.radians([-90.0, 0.0]), atol=np.radians(0.05))
    assert np.max(np.abs(tr.qd[-1])) < 1e-3
    assert np.all(np.diff(tr.total_energy) < 0)  # friction only takes energy out
    assert cache.of(m).is_compiled("fd") == (backend == "numba")


def test_update_matches_simulate_and_steps_exactly(backend):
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
    assert cache.of(m).is_compiled("fd") == (backend == "numba")


def test_a_singular_mass_matrix_mid_run_names_the_arm_that_met_it(backend):
    """Link 2 a point mass, link 1 massless: M is singular exactly at q2 = 0, which the third arm's
    RK4 stage reaches (q2 + h/2 qd2 = 0); the error gives that arm's state, not the first arm's."""
    links = [rne.Link(mass=0.0, inertia=np.zeros((3, 3))),
             rne.Link(a=1.0, mass=2.0, com=(0.5, 0, 0), inertia=np.zeros((3, 3)))]
    arm = rne.Model.from_mdh(links, gravity=(0, 0, 0), check_inertia=False)
    q0 = np.array([[0.0, 0.5], [0.0, 0.7], [0.3, 0.0005]])
    qd0 = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        with pytest.raises(ValueError, match=re.escape("singular to working precision at q = [0.3, 0.0005]")):
            rne.simulate(arm, q0, qd0, 0.01, method="rk4", dt=1e-3)
    assert cache.of(arm).is_compiled("fd") == (backend == "numba")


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
    (lambda m: rne.update(m, [0, 0], 0.1, B0, [0, 0, 0]), ValueError, r"tau must have shape \(3,\)"),
    (lambda m: rne.update(m, [0, 0, 0], 0.1, B0, [0, 0, 0], method="leapfrog"), ValueError, "method must be one of"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, torque=lambda t, q, qd: [0, 0]), ValueError,
     "torque callback must return shape"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, torque=lambda t, q, qd: [0, np.nan, 0]), ValueError, "NaN"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], 0.1, every=0.0015), ValueError, "every must be a multiple"),
    (lambda m: rne.simulate(m, B0, [0, 0, 0], "1s"), TypeError, "duration must be a real number"),
    (lambda m: rne.simulate(m, B0, [0, 0], 0.1), ValueError, r"qd0 must have shape"),
])
def test_bad_simulation_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call(rne.models.craig3())


@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")   # the Puma's friction on explicit methods, on purpose
@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4", "implicit_damping"])
def test_one_arm_on_floats_equals_a_batch_of_one(method):
    """One float64 arm runs on Python floats, a batch on NumPy rows: the same step, the same numbers."""
    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    torque = lambda t, q, qd: -2.0 * qd + np.sin(t)  # noqa: E731
    for tau_arg in (None, np.arange(6.0), torque):
        tr = rne.simulate(m, q0, qd0, 0.02, torque=tau_arg, dt=1e-3, method=method)
        ref = rne.simulate(m, q0[None], qd0[None], 0.02, torque=tau_arg, dt=1e-3, method=method)
        assert np.max(np.abs(tr.q - ref.q[:, 0])) < 1e-12 and np.max(np.abs(tr.qdd - ref.qdd[:, 0])) < 1e-9, method
        np.testing.assert_allclose(tr.work_tau, ref.work_tau[:, 0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tr.work_friction, ref.work_friction[:, 0], rtol=1e-10, atol=1e-12)
        assert tr.nfev == ref.nfev and tr.q.shape == (21, 6) and tr.tau.shape == (21, 6)
    th, thd = rne.update(m, np.arange(6.0), 0.02, q0, qd0, dt=1e-3, method=method)
    th1, thd1 = rne.update(m, np.arange(6.0), 0.02, q0[None], qd0[None], dt=1e-3, method=method)
    assert np.max(np.abs(th - th1[0])) < 1e-12 and np.max(np.abs(thd - thd1[0])) < 1e-9


def test_singular_model_raises_the_clear_error():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(m, np.zeros(2), np.zeros(2), 0.01)


def test_the_fixed_step_loop_records_every_stride_and_the_end():
    from rne.simulation.loop import BLOWUP, OK, SINGULAR, fixed_steps

    def step(t, h, x, u, torque, out):                  # x' = x + 1, "qdd, tau" = (t, h)
        out[:1] = x + 1.0
        out[1:] = (t, h)
        return True

    T, X, S = np.empty(5), np.empty((5, 1)), np.empty((5, 2))
    x = np.zeros(1)
    records, status, at = fixed_steps(step, x, None, None, 0.5, 7, 3, T, X, S, np.empty(3))
    assert (records, status, at) == (4, OK, 7) and x[0] == 7.0
    np.testing.assert_array_equal(T[:4], [0.0, 1.5, 3.0, 3.5])
    np.testing.assert_array_equal(X[:4, 0], [0, 3, 6, 7])
    np.testing.assert_array_equal(S[3], [3.5, 0.0])                 # the last sample: evaluated with h = 0
    assert fixed_steps(step, np.zeros(1), None, None, 0.1, 4, 0, T, X, S, np.empty(3))[:2] == (0, OK)
    bad = lambda t, h, x, u, torque, out: t < 0.25      # noqa: E731  a singular mass matrix at t = 0.3
    assert fixed_steps(bad, np.zeros(1), None, None, 0.1, 9, 1, T, X, S, np.zeros(3))[1:] == (SINGULAR, 3)

    def blows(t, h, x, u, torque, out):
        out[:] = np.inf
        return True
    assert fixed_steps(blows, np.zeros(1), None, None, 0.1, 9, 0, T, X, S, np.zeros(3))[1:] == (BLOWUP, 0)


# ------------------------------------------------------------------ exact Jacobians for the implicit methods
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


# ---------------------------------------------------------------------------- external wrenches
def antigravity(model, q):
    """Per body, the wrench that holds its weight: -m g at its centre of mass, moment about its link frame."""
    out = []
    for i in range(model.n):
        T = rne.fkine(model, q, link=i + 1)
        F = model.frame[i]                                         # link frame in joint frame: com to link frame
        com = np.linalg.solve(F, np.append(model.com[i], 1.0))[:3]
        c = T[..., :3, :3] @ com + T[..., :3, 3]
        f = np.broadcast_to(-model.mass[i] * model.gravity, c.shape)
        out.append(np.concatenate([f, np.cross(c - T[..., :3, 3], f)], axis=-1))
    return np.stack(out, axis=-2)


@pytest.mark.parametrize("method", ["rk4", "implicit_damping", "RK45", "stick_slip"])
def test_wrenches_that_hold_the_weights_cancel_gravity(method):
    """A callback f_ext carrying every body's weight: the arm moves as without gravity, every method."""
    m = rne.models.puma560(friction=False)
    q0, qd0 = np.radians([10, 20, -30, 40, 50, 60]), np.array([0.5, -0.3, 0.2, 1.0, -1.0, 0.5])
    a = rne.simulate(m, q0, qd0, 0.1, dt=5e-3, method=method, f_ext=lambda t, q, qd: antigravity(m, q))
    b = rne.simulate(m.replace(gravity=(0, 0, 0)), q0, qd0, 0.1, dt=5e-3, method=method)
    tol = 1e-8 if method == "RK45" else 1e-12
    np.testing.assert_allclose(a.q, b.q, atol=tol)
    assert np.array_equal(a.tau, b.tau)                           # tau records the applied torques (zero)


def test_wrenches_in_a_batch_and_the_energy_balance():
    m = rne.models.puma560(friction=False)
    q0 = np.radians([[10, 20, -30, 40, 50, 60], [0, 45, -180, 0, 45, 0]])
    qd0 = np.array([[0.5, -0.3, 0.2, 1.0, -1.0, 0.5], [0.0] * 6])
    a = rne.simulate(m, q0, qd0, 0.1, dt=5e-3, f_ext=lambda t, q, qd: antigravity(m, q))
    b = rne.simulate(m.replace(gravity=(0, 0, 0)), q0, qd0, 0.1, dt=5e-3)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    # a constant push at a tool point: E - E0 = W_tau (the push's work included) to the integrator's error
    push = rne.simulate(m, q0[0], qd0[0], 0.3, f_tool=np.array([0.0, 0.0, -30.0, 1.0, 0.0, 0.0]), tool=(0, 0, 0.1))
    free = rne.simulate(m, q0[0], qd0[0], 0.3)
    assert np.max(np.abs(push.q[-1] - free.q[-1])) > 1e-3           # the push moves the arm
    assert np.max(np.abs(push.energy_error())) < 1e-9
    assert np.max(np.abs(push.work()[0])) > 1e-2


def test_bad_wrench_arguments_in_simulate():
    m = rne.models.craig3()
    q0 = np.zeros(3)
    with pytest.raises(ValueError, match=r"f_tool must have shape \(6,\)"):
        rne.simulate(m, q0, q0, 0.01, f_tool=np.zeros(3))
    with pytest.raises(ValueError, match="f_ext contains NaN"):
        rne.simulate(m, q0, q0, 0.01, f_ext=np.full((3, 6), np.nan))
    with pytest.raises(ValueError, match="from its callback"):
        rne.simulate(m, q0, q0, 0.01, f_ext=lambda t, q, qd: np.zeros(6))
    with pytest.raises(ValueError, match="at t = "):
        rne.simulate(m, q0, q0, 0.01, f_tool=lambda t, q, qd: np.full(6, np.inf))
    with pytest.raises(ValueError, match="tool locates f_tool"):
        rne.simulate(m, q0, q0, 0.01, tool=(0, 0, 1))


# ---------------------------------------------------------------- the closed loop's stable step

def panda7():
    pytest.importorskip("pinocchio")
    from rne.models import robots

    if "panda" not in robots.available():
        pytest.skip("example-robot-data is not installed")
    return rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])


Q_PANDA = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def pd_gravity(model, Kp=100.0, Kd=20.0, target=Q_PANDA + 0.1):
    """PD plus gravity compensation, as a first-time user writes it."""
    return lambda t, q, qd: rne.gravity_torques(model, q) + Kp * (target - q) - Kd * qd


def test_closed_loop_rate_of_one_joint_is_the_root_of_its_characteristic_polynomial():
    """One link of inertia I about its joint under PD (Kp, Kd) with viscous friction b, no gravity:
    I s^2 + (Kd + b) s + Kp = 0, so the stiffest rate is the larger root's modulus."""
    I, b, Kp, Kd = 0.02, 0.3, 50.0, 4.0
    arm = rne.Model.from_mdh([rne.Link(mass=0.0, inertia=np.diag([I, I, I]), viscous=b)], gravity=(0, 0, 0))
    system = System(arm, lambda t, q, qd: -Kp * q - Kd * qd, (), np.float64, "rk4")
    rate, explicit = closed_loop_rates(system, np.array([0.3]), np.array([0.1]))
    assert rate == pytest.approx(np.max(np.abs(np.roots([I, Kd + b, Kp]))), rel=1e-6)
    assert explicit == pytest.approx(np.max(np.abs(np.roots([I, Kd, Kp]))), rel=1e-6)


def test_panda_under_pd_warns_with_the_largest_stable_step_and_never_advises_the_failed_method():
    """The first-time user's run: Kp = 100, Kd = 20 on the Panda (smallest eigenvalue of M 0.0065)
    with implicit_damping at 1 ms blows up; the warning and the error give the dt that works."""
    panda = panda7()
    pd = pd_gravity(panda)
    for method in ("implicit_damping", "rk4"):
        with pytest.warns(StabilityWarning, match=r"dt <= ") as caught, pytest.raises(FloatingPointError) as err:
            rne.simulate(panda, Q_PANDA, np.zeros(7), 0.2, torque=pd, method=method, dt=1e-3)
        message = str(err.value)
        assert f"method='{method}'" not in message and f"method='{method}'" not in str(caught[0].message)
        assert "Radau" in message and "BDF" in message
        limit = float(re.search(r"dt <= ([0-9.e-]+) s", message).group(1))
        assert limit < 1e-3 and f"dt <= {limit:g}" in str(caught[0].message)
        with warnings.catch_warnings():                 # the advised step: no warning, no blow-up
            warnings.simplefilter("error")
            tr = rne.simulate(panda, Q_PANDA, np.zeros(7), 0.2, torque=pd, method=method, dt=limit, every=0.2)
        assert np.all(np.isfinite(tr.q)) and tr.dt == pytest.approx(0.2 / np.ceil(0.2 / limit))
    # the estimate is sharp: implicit_damping's limit 2 / rate, the run blows up 5 % above it
    rate = closed_loop_rates(System(panda, pd, (), np.float64, "implicit_damping"), Q_PANDA, np.zeros(7))[1]
    with pytest.warns(StabilityWarning), pytest.raises(FloatingPointError):
        rne.simulate(panda, Q_PANDA, np.zeros(7), 0.2, torque=pd, method="implicit_damping", dt=1.05 * 2 / rate)
    # what the advice names works: an implicit method that treats the callback implicitly
    tr = rne.simulate(panda, Q_PANDA, np.zeros(7), 0.2, torque=pd, method="BDF", dt=0.1, rtol=1e-6, atol=1e-9)
    assert np.all(np.isfinite(tr.q))


def test_a_blow_up_through_a_singular_mass_matrix_is_reported_as_a_blow_up():
    """With the fingers, the prismatic coordinates diverge to 1e14 m, where M is no longer positive
    definite to rounding: that is the integration failing, not the arm."""
    pytest.importorskip("pinocchio")
    panda = rne.models.load("panda")
    pd = pd_gravity(panda, target=np.r_[Q_PANDA + 0.1, 0.02, 0.02])
    with pytest.warns(StabilityWarning), pytest.raises(FloatingPointError, match="blew up") as err:
        rne.simulate(panda, np.r_[Q_PANDA, 0.02, 0.02], np.zeros(9), 0.1, torque=pd, method="rk4", dt=1e-3)
    assert "dt <= " in str(err.value)


def test_a_stiff_callback_is_not_mistaken_for_viscous_friction():
    """Viscous friction alone: implicit_damping is the advice; a stiff callback: it is not."""
    model = rne.models.craig3(viscous=500.0)
    with pytest.warns(StabilityWarning, match="implicit_damping"):
        rne.simulate(model, B0, np.zeros(3), 1e-3, dt=1e-3, method="rk4")
    stiff = lambda t, q, qd: -5e4 * (q - B0) - 500.0 * qd  # noqa: E731
    with pytest.warns(StabilityWarning) as caught:
        rne.simulate(rne.models.craig3(), B0, np.zeros(3), 1e-3, dt=1e-3, method="rk4", torque=stiff)
    assert "implicit_damping" not in str(caught[0].message) and "Radau" in str(caught[0].message)


# ---------------------------------------------------------------- Coulomb friction and the methods

def test_fixed_step_explicit_methods_warn_that_coulomb_friction_creeps():
    """The Puma 560 at rest at qz: rk4 lets joints 1, 4, 5, 6 creep; stick_slip keeps them still."""
    puma, qz = rne.models.puma560(), rne.models.puma560.qz
    with pytest.warns(CoulombWarning, match="stick_slip.*implicit_damping"):
        tr = rne.simulate(puma, qz, np.zeros(6), 1.0, every=1.0)
    creep = np.degrees(np.abs(tr.q[-1] - qz))[[0, 3, 4, 5]]
    assert np.all(creep > 0.01), creep
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for method in ("stick_slip", "implicit_damping"):
            still = rne.simulate(puma, qz, np.zeros(6), 1.0, method=method, dt=1e-2 if method != "stick_slip" else 1.0)
            np.testing.assert_array_equal(still.q[:, [0, 3, 4, 5]], np.broadcast_to(qz[[0, 3, 4, 5]], (len(still), 4)))
        rne.simulate(rne.models.puma560(friction=False), qz, np.zeros(6), 0.01)   # no Coulomb friction: no warning
    for method in ("euler", "semi_implicit_euler", "midpoint"):
        with pytest.warns(CoulombWarning):
            rne.update(puma, np.zeros(6), 1e-3, qz, np.zeros(6), method=method)


# ---------------------------------------------------------------- one torque rule for every method

ALL_METHODS = sorted(METHODS) + list(ADAPTIVE) + list(EVENT_DRIVEN)


@pytest.mark.parametrize("method", ALL_METHODS)
def test_one_torque_rule_for_every_method(method):
    """(n,) is taken; a scalar, (1,) or a wrong length is the same clear error from every method."""
    arm = rne.models.planar3().replace(gravity=(0, 0, 0), viscous=0.5)
    run = lambda torque: rne.simulate(arm, Q6C, np.zeros(3), 0.02, torque=torque, method=method, dt=0.01)  # noqa: E731
    tr = run(lambda t, q, qd: np.array([2.0, 1.0, 0.2]))
    np.testing.assert_array_equal(tr.tau[-1], [2.0, 1.0, 0.2])
    for bad in (1.0, np.array([1.0]), np.ones(2), np.ones((2, 3))):
        with pytest.raises(ValueError, match=r"torque callback must return shape \(3,\): one value per joint, "
                                             r"a scalar is not broadcast; got shape"):
            run(lambda t, q, qd: bad)
        with pytest.raises(ValueError, match=r"torque must have shape \(3,\): one value per joint"):
            run(bad)
    with pytest.raises(TypeError, match="torque callback must return a real array"):
        run(lambda t, q, qd: "tau")


def test_torque_rule_for_a_batch():
    m = rne.models.craig3()
    q0 = np.stack([B0, B0 + 0.1])
    tr = rne.simulate(m, q0, np.zeros((2, 3)), 0.01, torque=lambda t, q, qd: np.zeros(3), dt=0.01)
    assert tr.tau.shape == (2, 2, 3)
    rne.simulate(m, q0, np.zeros((2, 3)), 0.01, torque=np.zeros((1, 3)), dt=0.01)
    with pytest.raises(ValueError, match=r"\(3,\) or \(2, 3\) \(one row per arm\)"):
        rne.simulate(m, q0, np.zeros((2, 3)), 0.01, torque=lambda t, q, qd: np.zeros((3, 3)), dt=0.01)


# ---------------------------------------------------------------- the step taken

def test_the_step_taken_is_reported():
    m = rne.models.craig3()
    tr = rne.simulate(m, B0, np.zeros(3), 1.0, dt=0.3)
    assert tr.dt == 0.25 and np.allclose(tr.t, [0, 0.25, 0.5, 0.75, 1.0])
    assert rne.simulate(m, B0, np.zeros(3), 1.0, dt=0.003, every=1.0).dt == pytest.approx(1 / 334)
    with pytest.raises(ValueError, match=r"multiple of the step taken, 0.00299401 s "
                                         r"\(duration / ceil\(duration / dt\), for dt = 0.003 s\)"):
        rne.simulate(m, B0, np.zeros(3), 1.0, dt=0.003, every=0.01)
    assert rne.simulate(m, B0, np.zeros(3), 1.0, dt=0.5, method="RK45").dt == 0.5


def test_method_names_in_any_case_and_close_matches():
    """'RK4' is 'rk4' and 'rk45' is scipy's 'RK45'; an unknown name gets the closest ones."""
    from rne.simulation import method_name

    m = rne.models.craig3()
    assert method_name("RK4") == "rk4" and method_name("rk45") == "RK45" and method_name("radau") == "Radau"
    assert method_name("Stick_Slip") == "stick_slip" and method_name("euler", METHODS) == "euler"
    tr = rne.simulate(m, B0, np.zeros(3), 0.01, method="RK4")
    assert tr.method == "rk4"
    np.testing.assert_array_equal(tr.q, rne.simulate(m, B0, np.zeros(3), 0.01, method="rk4").q)
    assert rne.simulate(m, B0, np.zeros(3), 0.01, method="dop853").method == "DOP853"
    th, _ = rne.update(m, np.zeros(3), 0.01, B0, np.zeros(3), method="Euler")
    np.testing.assert_array_equal(th, rne.update(m, np.zeros(3), 0.01, B0, np.zeros(3), method="euler")[0])
    with pytest.raises(ValueError, match=r"method must be one of .*, got 'rk5'; did you mean 'RK45' or 'rk4'\?"):
        rne.simulate(m, B0, np.zeros(3), 0.01, method="rk5")
    with pytest.raises(ValueError, match=r"got 'stick-slip'; did you mean 'stick_slip'\?"):
        rne.simulate(m, B0, np.zeros(3), 0.01, method="stick-slip")
    with pytest.raises(ValueError, match=r"got 'RK45'; did you mean"):      # update takes fixed-step methods only
        rne.update(m, np.zeros(3), 0.01, B0, np.zeros(3), method="RK45")


def test_a_huge_torque_is_a_blow_up_not_a_singular_arm(backend):
    """A torque of 1e200 overflows the first step's stages: a FloatingPointError, not "the mass matrix is singular"."""
    arm = rne.models.puma560()
    with pytest.raises(FloatingPointError, match="overflowed at t = 0 s: a torque of up to 1e.200 N m"):
        rne.simulate(arm, np.zeros(6), np.zeros(6), 0.01, torque=np.full(6, 1e200), dt=1e-3)


@pytest.mark.parametrize("method", ["euler", "rk4", "midpoint"])
@pytest.mark.parametrize("gains", [(1e6, 1e3), (1e5, 5e3), (1e4, 10.0)])
def test_the_advised_step_of_a_blow_up_works(method, gains):
    """A stiff PD loop blows up at dt = 10 ms; the step the error advises (at most twice) runs it through."""
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    kp, kd = gains

    def pd(t, q, qd):
        return -kp * q - kd * qd

    dt, ran = 1e-2, False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        for _ in range(3):
            try:
                rne.simulate(arm, np.array([0.1, 0.2, 0.3]), np.zeros(3), 0.5, torque=pd, dt=dt, method=method)
                ran = True
                break
            except FloatingPointError as err:
                dt = float(re.search(r"dt(?: <=|, e\.g\.) ([0-9.e-]+) s", str(err)).group(1))
    assert ran, f"the advised dt {dt} s still blows up"


def test_a_blow_up_in_a_batch_names_the_arm(backend):
    """One arm of four is driven to overflow: the error names it (its index in the batch shape)."""
    arm = rne.models.planar3()
    q0, qd0, tau = np.zeros((2, 2, 3)), np.zeros((2, 2, 3)), np.zeros((2, 2, 3))
    qd0[1, 0], tau[1, 0] = 1e3, 1e9
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FloatingPointError, match=r"non-finite state in arm \(1, 0\) of the batch"):
            rne.simulate(arm, q0, qd0, 0.5, torque=tau, dt=1e-2, method="euler")
        with pytest.raises(FloatingPointError, match=r"non-finite state in arm 2 of the batch"):
            rne.simulate(arm, q0.reshape(4, 3), qd0.reshape(4, 3), 0.5, torque=tau.reshape(4, 3), dt=1e-2,
                         method="euler")
