"""The torque regressor and the parameter vector (rne.identification.regressor): Y pi = tau, names, units."""

import warnings

import numpy as np
import pytest

import rne
from conftest import identification_models as models, rel_err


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


def test_parameter_names_and_units_follow_the_body_index():
    m = rne.Model.from_dh([rne.Link(a=0.5, mass=2.0), rne.Link(joint="P", mass=1.0, com=(0, 0, 0.1))])
    names, units = rne.parameter_names(m), rne.identification.parameter_units(m)
    pi = rne.parameters(m)
    assert names[10] == "m1" and pi[10] == m.mass[1] == 1.0                # body 1's mass is names' "m1"
    assert names[10 * 2:10 * 2 + 4] == ("Ia0", "fv0", "fc0+", "fc0-") and names[-1] == "fc1-"
    assert units[:5] == ("kg", "kg m", "kg m", "kg m", "kg m^2")
    assert units[20:24] == ("kg m^2", "N m s/rad", "N m", "N m")          # joint 0 revolute
    assert units[24:28] == ("kg", "N s/m", "N", "N")                      # joint 1 prismatic
