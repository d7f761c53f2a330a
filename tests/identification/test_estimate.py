"""Identification (rne.identification.estimate): least squares, exclude, fix, prior, the conditioning warning."""

import numpy as np
import pytest

import rne
from conftest import noisy_data, panda_arm as panda, rel_err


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


def test_unconstrained_model_where_it_is_physical():
    """Exact data and the truth as the reference: the least-squares estimate maps back onto the true model."""
    truth = panda()
    q, qd, qdd, tau = noisy_data(truth, 100, 0.0, seed=2)
    est = rne.identify(truth, q, qd, qdd, tau)
    assert rel_err(est.parameters, rne.parameters(truth)) < 1e-10
    assert rel_err(rne.parameters(est.model), rne.parameters(truth)) < 1e-10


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
