"""rne.simulation's calls: Craig's UPDATE, his tests (a) and (c), batches, the step taken, method names, bad input."""

import numpy as np
import pytest

import rne
from conftest import B0
from rne.codegen import cache
from rne.simulation import METHODS


def test_craig3_a_hangs_at_rest(backend):
    m = rne.models.craig3()
    th, thd = np.radians([-90.0, 0.0, 0.0]), np.zeros(3)
    for _ in range(5):
        th, thd = rne.update(m, np.zeros(3), 0.1, th, thd)
    np.testing.assert_allclose(th, np.radians([-90.0, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(thd, 0, atol=1e-12)
    assert cache.of(m).is_compiled("fd") == (backend == "numba")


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
