"""The arm as a system (rne.simulation.system): torques and wrenches, one arm on floats, singular arms, blow-ups."""

import re
import warnings

import numpy as np
import pytest

import rne
from conftest import B0, Q6C
from rne.codegen import cache
from rne.simulation import (
    ADAPTIVE,
    EVENT_DRIVEN,
    METHODS,
    StabilityWarning,
)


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


def test_a_huge_torque_is_a_blow_up_not_a_singular_arm(backend):
    """A torque of 1e200 overflows the first step's stages: a FloatingPointError, not "the mass matrix is singular"."""
    arm = rne.models.puma560()
    with pytest.warns(rne.CoulombWarning), \
            pytest.raises(FloatingPointError, match="overflowed at t = 0 s: a torque of up to 1e.200 N m"):
        rne.simulate(arm, np.zeros(6), np.zeros(6), 0.01, torque=np.full(6, 1e200), dt=1e-3)


@pytest.mark.parametrize("method", ["rk4", "implicit_damping", "RK45", "stick_slip"])
def test_a_start_velocity_that_overflows_is_bad_input_not_a_blow_up(method):
    """qd0 of 1e160 overflows C qd before any step: ValueError naming simulate, the arm and qd0, for every kind of
    method (fixed-step, implicit, adaptive, event-driven); update names thetadot."""
    arm = rne.models.puma560().replace(coulomb=np.zeros(6))
    qd0 = np.zeros((3, 6))
    qd0[1] = 1e160
    with pytest.raises(ValueError, match=r"simulate: the bias torque \(C qd \+ g\) at the start state overflows "
                                         r"float64 at state 1 of the batch: qd0 has entries up to 1e\+160"):
        rne.simulate(arm, np.zeros((3, 6)), qd0, 0.01, method=method)
    with pytest.raises(ValueError, match=r"update: .* thetadot has entries up to 1e\+160"):
        rne.update(arm, np.zeros(6), 0.01, np.zeros(6), qd0[1])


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
