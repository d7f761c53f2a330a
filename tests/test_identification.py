"""The torque regressor, base parameters and identification (rne.identification)."""

import re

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
    assert rel_err(rne.regressor(m, q, qd, qdd, gravity=g) @ rne.parameters(m), rne.rnea(m, q, qd, qdd, gravity=g)) < 1e-12


def test_regressor_columns_are_what_they_say(rng):
    """Friction and armature columns are qd, [qd > 0], -[qd < 0], qdd; parameters of bodies beyond a joint only."""
    m = rne.models.puma560()
    n = m.n
    q, qd, qdd = rng.normal(size=(3, 10, n))
    qd[0, 2] = 0.0
    Y = rne.regressor(m, q, qd, qdd)
    J = Y[..., 10 * n:].reshape(10, n, n, 4)
    for i in range(n):
        np.testing.assert_array_equal(J[:, i, i], np.stack([qdd[:, i], qd[:, i], qd[:, i] > 0, -1.0 * (qd[:, i] < 0)], -1))
        others = np.delete(J[:, i], i, axis=1)
        assert not others.any()
        assert not Y[:, i, :10 * i].any()                          # a serial chain: only links i.. move joint i's torque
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
    import warnings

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
    """Craig's two-link arm with l1 = 0.5: link 2's mass folds into link 1's mx and Izz (l1 m2, l1^2 m2)."""
    bp = rne.base_parameters(rne.models.two_link(l1=0.5, l2=0.7))
    names = dict(zip((re.split(r" [+-] ", s)[0] for s in bp.names), bp.names))
    assert names["mx1"] == "mx1 + 0.5 m2"
    assert names["Izz1"] == "Izz1 + 0.25 m2 + Ia1"
    assert names["my1"] == "my1" and names["Izz2"] == "Izz2"
    assert {"m1", "mz1", "Ixx1", "mz2", "Ixx2", "Iyy2"} <= set(bp.unidentifiable)
    K = bp.combination[bp.names.index("Izz1 + 0.25 m2 + Ia1")]
    assert K[rne.parameter_names(rne.models.two_link()).index("m2")] == pytest.approx(0.25, abs=1e-12)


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


def test_identify_errors(rng):
    m = rne.models.craig3(viscous=1.0)
    q, qd, qdd = rng.normal(size=(3, 50, 3))
    tau = rne.rnea(m, q, qd, qdd)
    with pytest.raises(ValueError, match="too few data to identify 20 base parameters: 18 equations"):
        rne.identify(m, q[:6], qd[:6], qdd[:6], tau[:6])
    with pytest.raises(ValueError, match=r"rank 11 of 20\).*fv1, fc1\+, fc1-"):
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


def test_readme_identification_example():
    """The README's example runs as written."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = text[text.index("## Identification"):]
    code = section[section.index("```python") + len("```python"):]
    code = code[:code.index("```")]
    assert 8 <= len(code.strip().splitlines()) <= 12
    exec(compile(code, "README.md", "exec"), {})
