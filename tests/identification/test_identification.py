"""The torque regressor, base parameters and identification (rne.identification)."""

import re
import warnings

import numpy as np
import pytest

import rne
from conftest import random_links, rel_err


def models(rng):
    chain = rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3))
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    return [rne.models.puma560(), rne.models.craig3(viscous=2.0), chain, tree]


@pytest.mark.parametrize("kernel", [None, False, True])
def test_regressor_times_parameters_is_rnea(rng, kernel):
    for m in models(rng):
        pi = rne.parameters(m)
        assert pi.shape == (14 * m.n,) and len(rne.parameter_names(m)) == 14 * m.n
        for shape in ((), (4,), (2, 20)):
            q, qd, qdd = rng.normal(size=(3,) + shape + (m.n,))
            Y = rne.regressor(m, q, qd, qdd, kernel=kernel)
            assert Y.shape == shape + (m.n, 14 * m.n)
            tau = rne.rnea(m, q, qd, qdd)
            assert rel_err(Y @ pi, tau) < 1e-12, (m.name, shape, rel_err(Y @ pi, tau))
    g = (1.0, 2.0, -3.0)
    q, qd, qdd = rng.normal(size=(3, 30, 3))
    m = rne.models.craig3()
    Y = rne.regressor(m, q, qd, qdd, gravity=g)
    assert rel_err(Y @ rne.parameters(m), rne.rnea(m, q, qd, qdd, gravity=g)) < 1e-12


def test_regressor_columns_are_what_they_say(rng):
    """Friction and armature columns are qd, [qd > 0], -[qd < 0], qdd; parameters of bodies beyond a joint only."""
    m = rne.models.puma560()
    n = m.n
    q, qd, qdd = rng.normal(size=(3, 10, n))
    qd[0, 2] = 0.0
    Y = rne.regressor(m, q, qd, qdd)
    J = Y[..., 10 * n:].reshape(10, n, n, 4)
    for i in range(n):
        columns = np.stack([qdd[:, i], qd[:, i], qd[:, i] > 0, -1.0 * (qd[:, i] < 0)], -1)
        np.testing.assert_array_equal(J[:, i, i], columns)
        others = np.delete(J[:, i], i, axis=1)
        assert not others.any()
        assert not Y[:, i, :10 * i].any()                   # a serial chain: only bodies i.. move joint i's torque
    assert Y.dtype == np.float64
    assert rne.regressor(m, q.astype(np.float32), qd.astype(np.float32), qdd.astype(np.float32)).dtype == np.float32


def test_regressor_agrees_with_pinocchio(rng):
    """computeJointTorqueRegressor: the same columns in Pinocchio's joint frames; Y pi as rnea on a URDF robot."""
    pin = pytest.importorskip("pinocchio")
    from rne.urdf import to_pinocchio

    for m in models(rng)[:3]:
        pm = to_pinocchio(m)
        d = pm.createData()
        q, qd, qdd = rng.normal(size=(3, m.n))
        Yp = pin.computeJointTorqueRegressor(pm, d, q, qd, qdd)
        Y = rne.regressor(m, q, qd, qdd)
        assert rel_err(Y[:, :10 * m.n], Yp) < 1e-12
        pi_p = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
        assert rel_err(rne.parameters(m)[:10 * m.n], pi_p) < 1e-14
    # a URDF robot whose joint axes are not z: rne's joint frames are turned against Pinocchio's,
    # so the columns differ, the torques do not
    from rne.models import robots

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pm = pin.buildModelFromUrdf(str(robots.urdf_path("ur5")))
        m = rne.Model.from_pinocchio(pm)
    d = pm.createData()
    for _ in range(3):
        q, qd, qdd = rng.normal(size=(3, m.n))
        Yp = pin.computeJointTorqueRegressor(pm, d, q, qd, qdd)
        pi_p = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
        tau = rne.regressor(m, q, qd, qdd) @ rne.parameters(m) - rne.friction_torques(m, qd)
        assert rel_err(tau, Yp @ pi_p) < 1e-12
        assert rel_err(tau, pin.rnea(pm, d, q, qd, qdd)) < 1e-12


# ---------------------------------------------------------------------------- base parameters
#: (model, base parameters of the regressor's p = 14 n columns, inertial ones among them)
KNOWN = [
    ("planar 2R, vertical plane", lambda: rne.models.planar2_steel(), 13, 6),
    ("planar 2R, horizontal", lambda: rne.models.planar2_steel(gravity=False), 11, 4),
    ("planar 3R, vertical plane", lambda: rne.models.planar3(), 20, 9),
    ("planar 3R, horizontal", lambda: rne.models.planar3().replace(gravity=(0.0, 0.0, -9.81)), 18, 7),
    ("Puma 560", lambda: rne.models.puma560(), 58, 36),
]


@pytest.mark.parametrize("label, make, b, inertial", KNOWN, ids=[k[0] for k in KNOWN])
def test_base_parameter_counts(label, make, b, inertial):
    """The counts stated in `base_parameters`; n friction triples and the armatures make up the rest."""
    m = make()
    bp = rne.base_parameters(m)
    assert bp.b == b == len(bp.names) == bp.combination.shape[0]
    n = m.n
    assert np.sum(bp.columns < 10 * n) == inertial
    W = rne.regressor(m, *np.random.default_rng(9).normal(size=(3, 200, n))).reshape(-1, 14 * n)
    assert np.linalg.matrix_rank(W) == b                                   # the rank of the stacked regressor


def test_base_parameters_are_kept_per_model():
    m = rne.models.craig3()
    bp = rne.base_parameters(m)
    assert rne.base_parameters(m) is bp and rne.base_parameters(rne.models.craig3()) is not bp
    assert rne.base_parameters(m, seed=3).names == bp.names
    with pytest.raises(ValueError, match="read-only"):
        bp.combination[0, 0] = 2.0


def test_base_parameters_reproduce_the_torques(rng):
    for m in models(rng):
        bp = rne.base_parameters(m)
        q, qd, qdd = rng.normal(size=(3, 40, m.n))
        Y = rne.regressor(m, q, qd, qdd)
        pi = rne.parameters(m)
        assert rel_err(Y[..., bp.columns] @ bp.of(pi), Y @ pi) < 1e-10
        other = rng.normal(size=pi.shape)                                  # any parameter vector, physical or not
        assert rel_err(Y[..., bp.columns] @ (bp.combination @ other), Y @ other) < 1e-10
        assert np.linalg.matrix_rank(Y[..., bp.columns].reshape(-1, bp.b)) == bp.b


def test_base_parameter_names_read_like_the_regrouping():
    """Craig's two-link arm with l1 = 0.5: body 1's mass folds into body 0's mx and Izz (l1 m1, l1^2 m1).

    Names carry the 0-based body and joint index, as ``model.mass[i]`` and ``q[i]`` do."""
    bp = rne.base_parameters(rne.models.two_link(l1=0.5, l2=0.7))
    names = dict(zip((re.split(r" [+-] ", s)[0] for s in bp.names), bp.names))
    assert names["mx0"] == "mx0 + 0.5 m1"
    assert names["Izz0"] == "Izz0 + 0.25 m1 + Ia0"
    assert names["my0"] == "my0" and names["Izz1"] == "Izz1"
    assert {"m0", "mz0", "Ixx0", "mz1", "Ixx1", "Iyy1"} <= set(bp.unidentifiable)
    K = bp.combination[bp.names.index("Izz0 + 0.25 m1 + Ia0")]
    assert K[rne.parameter_names(rne.models.two_link()).index("m1")] == pytest.approx(0.25, abs=1e-12)


def test_parameter_names_and_units_follow_the_body_index():
    m = rne.Model.from_dh([rne.Link(a=0.5, mass=2.0), rne.Link(joint="P", mass=1.0, com=(0, 0, 0.1))])
    names, units = rne.parameter_names(m), rne.identification.parameter_units(m)
    pi = rne.parameters(m)
    assert names[10] == "m1" and pi[10] == m.mass[1] == 1.0                # body 1's mass is names' "m1"
    assert names[10 * 2:10 * 2 + 4] == ("Ia0", "fv0", "fc0+", "fc0-") and names[-1] == "fc1-"
    assert units[:5] == ("kg", "kg m", "kg m", "kg m", "kg m^2")
    assert units[20:24] == ("kg m^2", "N m s/rad", "N m", "N m")          # joint 0 revolute
    assert units[24:28] == ("kg", "N s/m", "N", "N")                      # joint 1 prismatic


# ---------------------------------------------------------------------------- identification
def test_identify_recovers_the_base_parameters(rng):
    m = rne.models.puma560()
    q, qd, qdd = rng.uniform(-2, 2, size=(3, 120, 6))
    tau = rne.rnea(m, q, qd, qdd)
    truth = rne.base_parameters(m).of(rne.parameters(m))
    exact = rne.identify(m, q, qd, qdd, tau)
    assert rel_err(exact.values, truth) < 1e-8 and exact.residual < 1e-12
    assert exact.cond == pytest.approx(np.linalg.cond(rne.regressor(m, q, qd, qdd)[..., exact.base.columns]
                                                      .reshape(-1, exact.base.b)), rel=1e-8)
    sigma = np.array([0.5, 0.5, 0.2, 0.02, 0.02, 0.02])
    noisy = tau + sigma * rng.normal(size=tau.shape)
    q2, qd2, qdd2 = rng.uniform(-2, 2, size=(3, 50, 6))
    found = {}
    for weights in (None, 1 / sigma, "joint"):
        est = found[str(weights)] = rne.identify(m, q, qd, qdd, noisy, weights=weights, base=exact.base)
        z = (est.values - truth) / est.std
        assert np.sqrt(np.mean(z ** 2)) < 2.0, weights                 # errors of the size the std says
        assert est.cond > 1 and est.names == exact.base.names and est.rms.shape == (6,)
        err = est.predict(q2, qd2, qdd2) - rne.rnea(m, q2, qd2, qdd2)
        assert np.all(np.sqrt(np.mean(err ** 2, axis=0)) < 3 * sigma)
    assert np.median(found[str(1 / sigma)].std / found["None"].std) < 1.0    # weighting by the noise pays


def test_identify_takes_batches_of_any_shape(rng):
    """States as (runs, samples, n), weights per equation of the same shape: as the flattened data."""
    m = rne.models.craig3(viscous=1.0)
    q, qd, qdd = rng.normal(size=(3, 2, 40, 3))
    tau = rne.rnea(m, q, qd, qdd) + 0.01 * rng.normal(size=(2, 40, 3))
    w = rng.uniform(0.5, 2.0, size=(2, 40, 3))
    a = rne.identify(m, q, qd, qdd, tau, weights=w)
    b = rne.identify(m, q.reshape(80, 3), qd.reshape(80, 3), qdd.reshape(80, 3), tau.reshape(80, 3),
                     weights=w.reshape(80, 3))
    assert a.samples == 80 and rel_err(a.values, b.values) < 1e-12 and a.cond == pytest.approx(b.cond)


def test_identify_errors(rng):
    m = rne.models.craig3(viscous=1.0)
    q, qd, qdd = rng.normal(size=(3, 50, 3))
    tau = rne.rnea(m, q, qd, qdd)
    with pytest.raises(ValueError, match="too few data to identify 20 base parameters: 18 equations"):
        rne.identify(m, q[:6], qd[:6], qdd[:6], tau[:6])
    with pytest.raises(ValueError, match=r"rank 11 of 20\).*fv0, fc0\+, fc0-"):
        rne.identify(m, q, 0 * qd, qdd, rne.rnea(m, q, 0 * qd, qdd))            # no velocity: no friction
    with pytest.raises(ValueError, match="Izz1"):
        rne.identify(m, np.zeros_like(q), qd, np.zeros_like(qdd), tau)         # one pose, no acceleration
    with pytest.raises(ValueError, match="tau must have the shape"):
        rne.identify(m, q, qd, qdd, tau[:10])
    with pytest.raises(ValueError, match="weights must broadcast"):
        rne.identify(m, q, qd, qdd, tau, weights=np.ones(2))
    with pytest.raises(ValueError, match="weights must be finite"):
        rne.identify(m, q, qd, qdd, tau, weights=-np.ones(3))
    with pytest.raises(ValueError, match="'joint'"):
        rne.identify(m, q, qd, qdd, tau, weights="auto")
    with pytest.raises(ValueError, match="tau contains NaN"):
        rne.identify(m, q, qd, qdd, np.full_like(tau, np.nan))


# ---------------------------------------------------------------------------- physical consistency
def panda():
    from rne.models import robots

    if "panda" not in robots.available():
        pytest.skip("example-robot-data's panda is not installed (pip install 'rne[robots]')")
    return rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])


def physical(model_or_pi, rtol=1e-9):
    """Every body's pseudo-inertia has no eigenvalue below -rtol trace(J)."""
    J = rne.pseudo_inertia(model_or_pi)
    low = np.linalg.eigvalsh(J)[:, 0]
    return bool(np.all(low >= -rtol * np.trace(np.abs(J), axis1=1, axis2=2)))


def noisy_data(model, T, noise, seed):
    """Random states within the limits, torques with Gaussian noise of `noise` times each joint's RMS torque."""
    rng = np.random.default_rng(seed)
    lo, hi = model.qlim.T
    q = lo + (hi - lo) * rng.random((T, model.n))
    qd, qdd = rng.normal(size=(T, model.n)), 3 * rng.normal(size=(T, model.n))
    tau = rne.rnea(model, q, qd, qdd)
    sigma = noise * np.sqrt(np.mean(tau ** 2, axis=0))
    return q, qd, qdd, tau + sigma * rng.normal(size=tau.shape)


def test_pseudo_inertia_is_the_second_moment(rng):
    """A point mass m at c: J = m [c; 1][c; 1]^T; a model's bodies: J from m, m c and the inertia about the origin."""
    m, c = 2.5, np.array([0.1, -0.3, 0.2])
    link = rne.Link(mass=m, com=c)
    J = rne.pseudo_inertia(rne.Model.from_mdh([link]))[0]
    x = np.append(c, 1.0)
    np.testing.assert_allclose(J, m * np.outer(x, x), atol=1e-15)
    arm = rne.Model.from_dh(random_links(rng, 4))                            # physical inertias
    J = rne.pseudo_inertia(arm)
    assert J.shape == (4, 4, 4) and physical(arm)
    for i in range(4):
        Io = arm.inertia[i] + arm.mass[i] * (arm.com[i] @ arm.com[i] * np.eye(3) - np.outer(arm.com[i], arm.com[i]))
        np.testing.assert_allclose(J[i, :3, :3], np.trace(Io) / 2 * np.eye(3) - Io, atol=1e-12)
        np.testing.assert_allclose(J[i, :3, 3], arm.mass[i] * arm.com[i], atol=1e-14)
    np.testing.assert_allclose(rne.pseudo_inertia(np.stack([rne.parameters(arm)] * 2))[1], J)
    bad = rne.parameters(rne.models.puma560())                    # Corke's body 0: m = 0, I = diag(0, 0.35, 0)
    assert not physical(bad) and np.linalg.eigvalsh(rne.pseudo_inertia(bad)[0])[0] == pytest.approx(-0.175)
    with pytest.raises(ValueError, match="14 n"):
        rne.pseudo_inertia(np.ones(13))


@pytest.mark.parametrize("robot", ["panda", "puma"])
def test_noise_free_data_recover_the_model(robot):
    """Exact torques: the base parameters to 1e-8, the constrained fit's torques equal the data, est.model physical.

    The given model is a wrong nominal one (inertial parameters +25 %), so nothing is recovered by starting there."""
    pytest.importorskip("cvxpy")
    truth = panda() if robot == "panda" else rne.models.puma560()
    rng = np.random.default_rng(4)
    lo, hi = truth.qlim.T
    q = lo + (hi - lo) * rng.random((150, truth.n))
    qd, qdd = rng.normal(size=(2, 150, truth.n))
    tau = rne.rnea(truth, q, qd, qdd)
    pi = rne.parameters(truth)
    nominal = truth.with_parameters(np.r_[1.25 * pi[:10 * truth.n], pi[10 * truth.n:]], check_inertia=False)
    theta = rne.base_parameters(truth).of(pi)
    ls = rne.identify(nominal, q, qd, qdd, tau)
    assert rel_err(ls.values, theta) < 1e-8 and ls.residual < 1e-12 and ls.unconstrained_residual == ls.residual
    est = rne.identify(nominal, q, qd, qdd, tau, physical=True)
    assert est.physical and est.solver["status"] == "optimal"
    assert est.residual < 1e-7, est.residual                                        # the data, to the solver's accuracy
    assert rel_err(est.predict(q, qd, qdd), tau) < 1e-7
    assert rel_err(est.values, theta) < 1e-5
    model = est.model
    assert isinstance(model, rne.Model) and physical(model) and physical(est.parameters)
    assert rel_err(rne.rnea(model, q, qd, qdd), tau) < 1e-7                         # a model with the data's torques
    assert np.all(model.armature >= 0) and np.all(model.viscous >= 0) and np.all(model.coulomb >= 0)


def test_identified_model_simulates_linearizes_and_compiles():
    """The physical estimate of exact data moves as the truth: simulate, linearize and the compiled tier accept it."""
    pytest.importorskip("cvxpy")
    truth = panda()
    q, qd, qdd, _ = noisy_data(truth, 150, 0.0, seed=1)
    est = rne.identify(truth.replace(mass=1.3 * truth.mass), q, qd, qdd, rne.rnea(truth, q, qd, qdd), physical=True,
                       exclude="coulomb")                             # the Panda's model has viscous friction only
    model = est.model
    assert not model.coulomb.any()
    q0 = truth.qlim.mean(axis=1)
    a = rne.simulate(model, q0, np.zeros(7), 0.5, dt=2e-3)
    b = rne.simulate(truth, q0, np.zeros(7), 0.5, dt=2e-3)
    assert np.max(np.abs(a.q - b.q)) < 1e-5, np.max(np.abs(a.q - b.q))             # the same motion (falling arm)
    A, B = rne.linearize(model, q0, np.zeros(7), np.zeros(7))
    A0, B0 = rne.linearize(truth, q0, np.zeros(7), np.zeros(7))
    assert rel_err(A, A0) < 1e-5 and rel_err(B, B0) < 1e-5
    from rne.codegen import cache

    if cache.TIER:                                             # numba installed and RNE_BACKEND not numpy
        rne.compile(model, ["rnea"])
        tau = rne.rnea(model, q[:20], qd[:20], qdd[:20], kernel=True)
        assert rel_err(tau, rne.rnea(truth, q[:20], qd[:20], qdd[:20])) < 1e-6


@pytest.mark.parametrize("robot, T, noise", [("panda", 60, 0.05), ("puma", 40, 0.1)])
def test_noisy_data_physical_against_unconstrained(robot, T, noise):
    """Few samples and noise: the least-squares base parameters belong to no physical model, the constrained
    estimate's bodies are all physical, and its residual is reported beside the unconstrained one (a little above)."""
    pytest.importorskip("cvxpy")
    truth = panda() if robot == "panda" else rne.models.puma560()
    q, qd, qdd, tau = noisy_data(truth, T, noise, seed=3)
    ls = rne.identify(truth, q, qd, qdd, tau)
    est = rne.identify(truth, q, qd, qdd, tau, physical=True)
    assert physical(est.model) and physical(est.parameters)
    assert not physical(ls.parameters)                       # the least-squares parameters closest to the truth
    with pytest.raises(ValueError, match="no physically consistent model.*physical=True"):
        _ = ls.model                                         # ... and no physical model has its base parameters
    assert est.unconstrained_residual == pytest.approx(ls.residual, rel=1e-12)
    assert ls.residual < est.residual < 1.2 * ls.residual
    text = str(est)
    assert f"relative residual: {est.residual:.4e} (unconstrained least squares: {ls.residual:.4e})" in text
    # the constrained fit is the least-squares one projected in the data's metric: no physical model fits better
    Y = rne.regressor(truth, q, qd, qdd)
    assert np.linalg.norm(Y @ est.parameters - tau) == pytest.approx(est.residual * np.linalg.norm(tau), rel=1e-9)


def test_physical_needs_cvxpy_and_says_how_to_install_it(monkeypatch):
    import sys

    m = rne.models.craig3(viscous=1.0)
    q, qd, qdd = np.random.default_rng(0).normal(size=(3, 50, 3))
    tau = rne.rnea(m, q, qd, qdd)
    monkeypatch.setitem(sys.modules, "cvxpy", None)                  # as if not installed
    est = rne.identify(m, q, qd, qdd, tau)                              # the least-squares path needs no cvxpy
    assert est.residual < 1e-12
    with pytest.raises(ImportError, match=re.escape("pip install 'rne[identify]'")):
        rne.identify(m, q, qd, qdd, tau, physical=True)


def test_unconstrained_model_where_it_is_physical():
    """Exact data and the truth as the reference: the least-squares estimate maps back onto the true model."""
    truth = panda()
    q, qd, qdd, tau = noisy_data(truth, 100, 0.0, seed=2)
    est = rne.identify(truth, q, qd, qdd, tau)
    assert rel_err(est.parameters, rne.parameters(truth)) < 1e-10
    assert rel_err(rne.parameters(est.model), rne.parameters(truth)) < 1e-10


# ---------------------------------------------------------------------------- exclude, fix, prior, bounds
def test_exclude_and_fix():
    truth = rne.models.puma560().replace(viscous=0.0, coulomb=0.0)
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.uniform(-2, 2, size=(3, 100, 6))
    tau = rne.rnea(truth, q, qd, qdd)
    full = rne.identify(truth, q, qd, qdd, tau)
    est = rne.identify(truth, q, qd, qdd, tau, exclude="friction")
    assert est.base.b == full.base.b - 18 and not any(n.startswith("f") for n in est.names)
    assert set(est.fixed) == {f"{k}{j}{s}" for j in range(6) for k, s in (("fv", ""), ("fc", "+"), ("fc", "-"))}
    assert est.residual < 1e-12 and rel_err(est.values, est.base.of(rne.parameters(truth))) < 1e-8
    names = rne.parameter_names(truth)
    pi = rne.parameters(truth)
    m5, izz5 = pi[names.index("m5")], pi[names.index("Izz5")]
    right = rne.identify(truth, q, qd, qdd, tau, exclude="friction", fix={"m5": m5, "Izz5": izz5})
    assert right.fixed["m5"] == m5 and "Izz5" not in right.names and right.base.b == est.base.b - 1
    assert right.residual < 1e-12 and rel_err(right.parameters[names.index("Izz5")], izz5) == 0
    assert rel_err(right.predict(q, qd, qdd), tau) < 1e-12
    wrong = rne.identify(truth, q, qd, qdd, tau, exclude="friction", fix={"Izz5": izz5 + 0.05})
    assert wrong.residual > 1e-4                                       # a wrong base parameter shows in the fit
    folded = rne.identify(truth, q, qd, qdd, tau, exclude="friction", fix={"m5": 2 * m5})
    assert folded.residual < 1e-12                                     # m5 only acts in combinations: any value fits
    no_ia3 = rne.identify(truth, q, qd, qdd, tau, exclude=["friction", "Ia3"])
    assert no_ia3.fixed["Ia3"] == 0.0 and no_ia3.residual > 1e-4       # the Puma's Ia3 is not zero
    assert rel_err(no_ia3.predict(q, qd, qdd), rne.regressor(truth, q, qd, qdd) @ no_ia3.parameters) < 1e-10
    with pytest.raises(ValueError, match="unknown parameter 'm7'.*numbered from 0, this model's 0..5"):
        rne.identify(truth, q, qd, qdd, tau, exclude="m7")
    with pytest.raises(ValueError, match="unknown parameter 'frictoin'.*did you mean friction"):
        rne.identify(truth, q, qd, qdd, tau, exclude="frictoin")
    with pytest.raises(ValueError, match="exclude and fix name the same parameters: m5"):
        rne.identify(truth, q, qd, qdd, tau, exclude="m5", fix={"m5": 1.0})
    with pytest.raises(TypeError, match="fix must be a dict"):
        rne.identify(truth, q, qd, qdd, tau, fix=["m5"])
    with pytest.raises(TypeError, match="fix\\['m5'\\] must be a real number"):
        rne.identify(truth, q, qd, qdd, tau, fix={"m5": "heavy"})
    with pytest.raises(ValueError, match="base was computed with the fixed"):
        rne.identify(truth, q, qd, qdd, tau, exclude="armature", base=full.base)
    with pytest.raises(TypeError, match="physical must be True or False"):
        rne.identify(truth, q, qd, qdd, tau, None, full.base)


def test_prior_regularises_towards_its_parameters():
    """A huge weight returns the prior's base parameters, a tiny one the least-squares ones; in between the
    poorly excited parameters stay near the prior."""
    truth = rne.models.puma560()
    q, qd, qdd, tau = noisy_data(truth, 60, 0.05, seed=6)
    pi = rne.parameters(truth)
    prior = truth.with_parameters(np.r_[1.1 * pi[:60], pi[60:]], check_inertia=False)
    ls = rne.identify(truth, q, qd, qdd, tau)
    tiny = rne.identify(truth, q, qd, qdd, tau, prior=(prior, 1e-14))
    huge = rne.identify(truth, q, qd, qdd, tau, prior=(prior, 1e8))
    mid = rne.identify(truth, q, qd, qdd, tau, prior=prior)
    assert rel_err(tiny.values, ls.values) < 1e-6
    assert rel_err(huge.parameters, rne.parameters(prior)) < 1e-6
    assert ls.residual <= mid.residual <= huge.residual
    assert np.all(mid.std <= ls.std * (1 + 1e-9))                       # a prior can only narrow the spread
    with pytest.raises(TypeError, match="prior must be"):
        rne.identify(truth, q, qd, qdd, tau, prior="cad")
    with pytest.raises(ValueError, match="prior weight must be >= 0"):
        rne.identify(truth, q, qd, qdd, tau, prior=(prior, -1.0))
    with pytest.raises(ValueError, match="same joints"):
        rne.identify(truth, q, qd, qdd, tau, prior=rne.models.craig3())


def test_bounds_hold_in_the_physical_fit():
    pytest.importorskip("cvxpy")
    truth = panda()
    q, qd, qdd, tau = noisy_data(truth, 80, 0.05, seed=7)
    est = rne.identify(truth, q, qd, qdd, tau, physical=True, bounds={"mass": (0.5, 4.0), "m6": (1.4, 1.5)})
    names = rne.parameter_names(truth)
    masses = est.parameters[[names.index(f"m{i}") for i in range(7)]]
    assert np.all(masses >= 0.5 - 1e-7) and np.all(masses <= 4.0 + 1e-7) and 1.4 - 1e-7 <= masses[6] <= 1.5 + 1e-7
    assert physical(est.model)
    with pytest.raises(ValueError, match="bounds need physical=True"):
        rne.identify(truth, q, qd, qdd, tau, bounds={"mass": (0.5, 4.0)})
    with pytest.raises(ValueError, match="low 2.0 > high 1.0"):
        rne.identify(truth, q, qd, qdd, tau, physical=True, bounds={"m0": (2.0, 1.0)})
    with pytest.raises(ValueError, match="has no solution"):                  # a first moment no mass can carry
        rne.identify(truth, q, qd, qdd, tau, physical=True, fix={"m3": 0.0, "mx3": 0.1})


# ---------------------------------------------------------------------------- the report and the warning
def test_report_is_a_table():
    truth = rne.models.puma560()
    q, qd, qdd, tau = noisy_data(truth, 100, 0.02, seed=8)
    est = rne.identify(truth, q, qd, qdd, tau, weights="joint", exclude="Ia5")
    text = str(est)
    lines = text.splitlines()
    assert lines[0].startswith("Identified puma560: 6 joints, 100 samples (600 equations), 57 base parameters")
    assert f"condition number: {est.cond:.4g}" in text and f"relative residual: {est.residual:.4e}" in text
    assert "weights 1 / sigma per joint" in text and "not estimated (fixed): Ia5 = 0" in text
    header = next(k for k, line in enumerate(lines) if line.split()[:3] == ["k", "base", "parameter"])
    rows = lines[header + 2:header + 2 + est.base.b]
    for k, row in enumerate(rows):                                          # name, value, std, rel. std, unit
        assert row.split()[0] == str(k) and f"{est.values[k]:.6g}" in row and f"{est.std[k]:.3g}" in row
        assert row.endswith(est.units[k])
    assert rows[0].endswith("kg m^2") and any(r.endswith("N m s/rad") for r in rows) and "%" in rows[0]
    assert "no effect on the torques (not identifiable): m0, mx0" in text
    assert "only in combinations" in text and "[[" not in text                # no matrix dump
    assert repr(est).startswith("<Identified puma560: 57 base parameters, least squares")


def test_poor_excitation_warns():
    """A small motion about one pose: the condition number is large, and the warning says what to do."""
    m = rne.models.puma560()
    rng = np.random.default_rng(9)
    q = 0.3 + 0.05 * rng.normal(size=(200, 6))
    qd, qdd = 0.3 * rng.normal(size=(2, 200, 6))
    with pytest.warns(rne.ConditioningWarning, match=r"condition number is .*rne\.excitation") as record:
        est = rne.identify(m, q, qd, qdd, rne.rnea(m, q, qd, qdd))
    assert issubclass(rne.ConditioningWarning, UserWarning) and record[0].filename == __file__
    assert est.cond > rne.identification.COND_WARNING and "above 1000: poorly excited" in str(est)


# ---------------------------------------------------------------------------- excitation design
def test_excitation_is_within_limits_and_well_conditioned():
    arm = panda()
    ex = rne.excitation(arm, iterations=10)
    lo, hi = arm.qlim.T
    assert ex.t.shape == (500,) and ex.q.shape == ex.qd.shape == ex.qdd.shape == (500, 7)
    assert np.all(ex.q >= lo) and np.all(ex.q <= hi)
    assert np.all(ex.q >= ex.limits[:, 0]) and np.all(ex.q <= ex.limits[:, 1])   # inside the 5 % margins
    assert np.all(np.abs(ex.qd) <= 2.0) and np.all(np.abs(ex.qdd) <= 10.0)       # the default limits
    base = rne.base_parameters(arm)
    A = rne.regressor(arm, ex.q, ex.qd, ex.qdd)[..., base.columns].reshape(-1, base.b)
    assert ex.cond == pytest.approx(np.linalg.cond(A), rel=1e-8)
    # the samples are the series: derivatives by the coefficients agree with finite differences of q
    q, qd, qdd = ex.at(ex.t[:50])
    np.testing.assert_allclose(q, ex.q[:50], atol=1e-12)
    qp, qdp, _ = ex.at(ex.t[:50] + 1e-6)
    np.testing.assert_allclose((qp - q) / 1e-6, qd, atol=1e-4)
    np.testing.assert_allclose((qdp - qd) / 1e-6, qdd, atol=1e-4)
    # random Fourier series with the same harmonics, scaled into the same limits
    random = [rne.excitation(arm, starts=1, iterations=0, seed=s).cond for s in range(6)]
    assert ex.cond < 0.5 * np.median(random) and ex.cond <= ex.initial_cond, (ex.cond, random)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rne.ConditioningWarning)           # a designed excitation: no warning
        est = rne.identify(arm, ex.q, ex.qd, ex.qdd, rne.rnea(arm, ex.q, ex.qd, ex.qdd))
    assert est.cond == pytest.approx(ex.cond, rel=1e-8)


def test_excitation_is_deterministic_and_checks_its_arguments():
    m = rne.models.puma560()
    a = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=3, seed=2,
                       velocity=1.0, acceleration=4.0)
    b = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=3, seed=2,
                       velocity=1.0, acceleration=4.0)
    np.testing.assert_array_equal(a.coefficients, b.coefficients)
    assert a.coefficients.shape == (7, 6) and a.harmonics == 3
    assert np.all(np.abs(a.qd) <= 1.0) and np.all(np.abs(a.qdd) <= 4.0)
    c = rne.excitation(m, duration=5.0, base_frequency=0.2, harmonics=3, iterations=0, seed=3)
    assert not np.array_equal(c.coefficients, a.coefficients)
    limits = np.tile([-0.5, 0.5], (6, 1))
    d = rne.excitation(m, harmonics=2, iterations=0, limits=limits, margin=0.0)
    assert np.all(np.abs(d.q) <= 0.5) and np.max(np.abs(d.q)) > 0.45          # scaled to reach the limits
    with pytest.raises(ValueError, match="limits must be position limits of shape"):
        rne.excitation(m, limits=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="harmonics must be an integer >= 1"):
        rne.excitation(m, harmonics=0)
    with pytest.raises(ValueError, match="duration must be a finite number > 0"):
        rne.excitation(m, duration=-1.0)
    with pytest.raises(ValueError, match="velocity limits must be finite and > 0"):
        rne.excitation(m, velocity=0.0)
    with pytest.raises(ValueError, match="fewer than the 58 base parameters"):
        rne.excitation(m, duration=0.1, rate=50.0)


def test_decompositions_run_on_one_blas_thread():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from rne.identification._blas import blas_threads

    with blas_threads():
        inside = [d["num_threads"] for d in threadpoolctl.threadpool_info() if d["user_api"] == "blas"]
    assert inside and all(k == 1 for k in inside)


def test_docs_identification_example():
    """The identification page's first example runs as written."""
    pytest.importorskip("cvxpy")
    pytest.importorskip("pinocchio")
    from pathlib import Path

    section = (Path(__file__).resolve().parents[2] / "docs" / "guide" / "identification.md").read_text()
    code = section[section.index("```python") + len("```python"):]
    code = code[:code.index("```")]
    assert 8 <= len(code.strip().splitlines()) <= 12
    exec(compile(code, "docs/guide/identification.md", "exec"), {})
