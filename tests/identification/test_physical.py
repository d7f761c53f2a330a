"""Physically consistent estimates (rne.identification.physical): pseudo-inertias, the constrained fit."""

import re

import numpy as np
import pytest

import rne
from conftest import is_physical as physical, noisy_data, panda_arm as panda, random_links, rel_err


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
