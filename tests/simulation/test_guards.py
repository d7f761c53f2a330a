"""The fixed-step methods' guards (rne.simulation.guards): the closed loop's stable step, the advice, Coulomb."""

import re
import warnings

import numpy as np
import pytest

import rne
from conftest import B0, Q6C, coulomb_arm
from rne.simulation import (
    STABILITY,
    CoulombWarning,
    StabilityWarning,
    closed_loop_rates,
    damping_rate,
)
from rne.simulation.system import System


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


class Stop(Exception):
    pass


def stop(t, q, qd):
    raise Stop


def test_adaptive_methods_warn_on_coulomb_friction():
    """A stuck joint makes RK45 crawl (the step shrinks towards zero), so the run is stopped at once."""
    with pytest.warns(RuntimeWarning, match="implicit_damping"), pytest.raises(Stop):
        rne.simulate(coulomb_arm(), Q6C, np.zeros(3), 0.01, torque=stop, method="RK45", dt=0.01)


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
