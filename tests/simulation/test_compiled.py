"""Compiled fixed-step simulations (rne.simulation.compiled): equal to the pure loop, ensembles, numba callbacks."""

import warnings

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import rel_err as rel  # noqa: E402
from rne.codegen import cache  # noqa: E402

pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")


@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")   # the Puma's friction, on both paths alike
@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_compiled_simulation_equals_the_pure_loop(method, monkeypatch):
    from rne.codegen import policy

    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    monkeypatch.setattr(policy, "BACKEND", "numba")
    tr = rne.simulate(m, q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    pure = rne.simulate(rne.models.puma560(), q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    assert tr.nfev == pure.nfev and tr.q.shape == pure.q.shape
    for key in ("q", "qd", "qdd", "tau", "work_tau", "work_friction"):
        a, b = getattr(tr, key), getattr(pure, key)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), (method, key)
    assert cache.of(m).memo(("simulate", method, "constant"), dict)["step"] is not None


def test_ensembles_run_on_all_cores_identical_to_serial(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.random.default_rng(0).normal(0, 0.01, (12, 3))
    tau = np.array([20.0, 5.0, 1.0])
    tr = rne.simulate(m, q0, np.zeros(3), 0.2, torque=tau, every=0.05)
    assert tr.q.shape == (5, 12, 3)
    for j in (0, 5, 11):
        one = rne.simulate(m, q0[j], np.zeros(3), 0.2, torque=tau, every=0.05)
        np.testing.assert_array_equal(one.q, tr.q[:, j])
        np.testing.assert_array_equal(one.work_tau, tr.work_tau[:, j])


def test_numba_torque_callback_runs_compiled(monkeypatch):
    import numba

    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")

    @numba.njit
    def pd(t, q, qd):
        return -30.0 * q - 5.0 * qd + np.sin(t)

    m = rne.models.craig3()
    q0 = np.radians([30.0, 30.0, 10.0])
    fast = rne.simulate(m, q0, np.zeros(3), 0.1, torque=pd)
    slow = rne.simulate(m, q0, np.zeros(3), 0.1, torque=lambda t, q, qd: -30.0 * q - 5.0 * qd + np.sin(t))
    assert rel(fast.q, slow.q) < 1e-12 and rel(fast.tau, slow.tau) < 1e-12


def test_compiled_update_and_errors(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.craig3()
    th, thd = rne.update(m, np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3), method="rk4")
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    th2, thd2 = rne.update(rne.models.craig3(), np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3),
                           method="rk4")
    assert rel(th, th2) < 1e-13 and rel(thd, thd2) < 1e-13
    monkeypatch.setattr(policy, "BACKEND", "numba")
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(singular, np.zeros(2), np.zeros(2), 0.01, method="rk4")
    stiff = rne.models.craig3(viscous=1e5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FloatingPointError, match="blew up"):
            rne.simulate(stiff, np.radians([30.0, 30.0, 10.0]), np.zeros(3), 0.5, dt=1e-2, method="euler")


# --------------------------------------------------------------------------- the step vectorized across arms
TAU6C = np.array([20.0, 5.0, 1.0])


def sixc(N, seed=0):
    """MATLAB 6C's arm and N initial angles about its start."""
    arm = rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0))
    return arm, np.radians([-60.0, 90.0, 30.0]) + np.random.default_rng(seed).normal(0, 0.01, (N, 3))


def both_paths(monkeypatch, arm, q0, qd0, duration, **kw):
    """The ensemble on the step vectorized across arms, and on the scalar compiled step (`LANES_MIN` moved past
    the ensemble), with the plan of each."""
    from rne.codegen import policy
    from rne.simulation.run import step_plan

    monkeypatch.setattr(policy, "BACKEND", "numba")
    method = kw.get("method", "rk4")
    rne.compile(arm, ["ensemble"], method=method)
    lanes = rne.simulate(arm, q0, qd0, duration, **kw)
    with monkeypatch.context() as m:
        m.setattr(policy, "LANES_MIN", 10**9)
        scalar = rne.simulate(arm, q0, qd0, duration, **kw)
    return lanes, scalar, step_plan(cache.of(arm), method, "constant")


FIELDS = ("q", "qd", "qdd", "tau", "work_tau", "work_friction")


@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")   # the Puma's friction, on both paths alike
@pytest.mark.parametrize("case", ["6C rk4", "puma560 semi_implicit_euler"])
def test_an_ensemble_vectorized_across_arms_equals_the_scalar_step(case, monkeypatch):
    """To round-off (the vector step fuses multiply-adds): 19 arms, a partial last block, every 5th step, on all
    cores; the records' times alike."""
    name, method = case.split()
    if name == "6C":
        arm, q0 = sixc(19)
        qd0, tau, duration = np.zeros(3), TAU6C, 0.2
    else:
        arm = rne.models.puma560()
        q0 = rne.models.puma560.qn + np.random.default_rng(1).normal(0, 0.3, (19, 6))
        qd0, tau, duration = np.full(6, 0.3), np.random.default_rng(2).normal(0, 5, (19, 6)), 0.05
    lanes, scalar, plan = both_paths(monkeypatch, arm, q0, qd0, duration, torque=tau, method=method, every=0.005)
    assert plan["lanes"] is not None
    assert lanes.q.shape == scalar.q.shape == (int(round(duration / 0.005)) + 1, 19, arm.n)
    np.testing.assert_array_equal(lanes.t, scalar.t)
    assert lanes.nfev == scalar.nfev
    for key in FIELDS:
        a, b = getattr(lanes, key), getattr(scalar, key)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), key
    assert not np.array_equal(lanes.qdd, scalar.qdd)                          # really another path


def test_a_sub_ensemble_on_the_vectorized_step_gives_the_rows_of_the_whole(monkeypatch):
    """Bit for bit, whatever the block an arm lands in (what rne.distributed's parts rely on)."""
    from rne.codegen import policy

    arm, q0 = sixc(40, seed=3)
    monkeypatch.setattr(policy, "BACKEND", "numba")
    rne.compile(arm, ["ensemble"])
    whole = rne.simulate(arm, q0, np.zeros(3), 0.05, torque=TAU6C)
    for s in (slice(0, 17), slice(17, 40), slice(5, 30)):
        part = rne.simulate(arm, q0[s], np.zeros(3), 0.05, torque=TAU6C)
        for key in FIELDS:
            np.testing.assert_array_equal(getattr(part, key), getattr(whole, key)[:, s], err_msg=key)


def test_an_arm_beyond_the_vector_sine_takes_the_scalar_step(monkeypatch):
    """A joint angle past `SINCOS_LIMIT` in one lane: that arm's steps are the scalar step's, to the bit; its
    neighbours stay on the lanes."""
    from rne.codegen.llvm import SINCOS_LIMIT

    arm, q0 = sixc(16, seed=4)
    q0[5, 1] += 2 * SINCOS_LIMIT
    lanes, scalar, _ = both_paths(monkeypatch, arm, q0, np.zeros(3), 0.02, torque=TAU6C)
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(lanes, key)[:, 5], getattr(scalar, key)[:, 5], err_msg=key)
        assert rel(getattr(lanes, key), getattr(scalar, key)) < 1e-12, key
    assert not np.array_equal(lanes.qdd[:, 4], scalar.qdd[:, 4])


def test_a_blowup_or_a_singular_arm_on_the_vectorized_step_is_named_as_on_the_scalar_one(monkeypatch):
    """The first arm to fail, its time and the message: the same on both paths."""
    stiff = rne.models.craig3(viscous=1e5)
    q0 = np.radians([30.0, 30.0, 10.0]) + np.random.default_rng(5).normal(0, 0.01, (16, 3))
    errors = []
    for limit in (16, 10**9):                      # the vectorized step, then the scalar one
        from rne.codegen import policy

        monkeypatch.setattr(policy, "BACKEND", "numba")
        monkeypatch.setattr(policy, "LANES_MIN", limit)
        rne.compile(stiff, ["ensemble"], method="euler")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(FloatingPointError, match="blew up") as err:
                rne.simulate(stiff, q0, np.zeros(3), 0.5, dt=1e-2, method="euler")
        errors.append(str(err.value))
    assert errors[0] == errors[1]
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    rne.compile(singular, ["ensemble"])
    monkeypatch.setattr(policy, "LANES_MIN", 16)
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(singular, np.zeros((16, 2)), np.zeros(2), 0.01)


def test_the_vectorized_step_compiles_once_the_scalar_ensembles_paid(monkeypatch):
    """The compiled scalar step's measured seconds on ensembles, by the policy's clock, price the vectorized step."""
    from rne.codegen import policy
    from rne.simulation import run

    monkeypatch.setattr(policy, "BACKEND", "auto")
    arm, q0 = sixc(16, seed=6)
    arm = arm.replace(gravity=(0.0, -9.7653, 0.0))                     # a model of this test's own
    rne.compile(arm, ["simulate"], method="euler")
    plan = run.step_plan(cache.of(arm), "euler", "constant")
    ticks = iter(np.arange(0.0, 100.0, 0.75))
    monkeypatch.setattr(policy, "clock", lambda: float(next(ticks)))
    monkeypatch.setattr(run, "lanes_ready", lambda store, method: False)
    monkeypatch.setattr(run, "lanes_loop_ready", lambda: True)
    looks = []
    monkeypatch.setattr(policy, "lanes_pay", lambda saved, ops, on_disk: looks.append((saved, ops)) or False)
    for _ in range(3):
        rne.simulate(arm, q0, np.zeros(3), 0.01, torque=np.ones(3), method="euler")
    assert plan["lanes"] is None and plan["scalar"].runs == 3
    assert plan["scalar"].seconds == pytest.approx(3 * 0.75)
    ops = cache.of(arm).get("fd").ops
    assert looks[2] == (pytest.approx(policy.LANES_SAVE * 3 * 0.75), ops)     # two runs measured, one priced
    assert "  ensembles" in rne.runtime.explain(arm)
    monkeypatch.setattr(policy, "lanes_pay", lambda saved, ops, on_disk: saved >= 1.0)
    rne.simulate(arm, q0, np.zeros(3), 0.01, torque=np.ones(3), method="euler")
    assert plan["lanes"] is not None and plan["scalar"].runs == 3       # vectorized now: not counted as scalar
    assert "the step vectorized across arms is compiled" in rne.runtime.explain(arm)
