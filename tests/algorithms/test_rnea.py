"""Newton-Euler (rne.algorithms.rnea): Craig's steps recorded, gravity as a base acceleration."""

import numpy as np

import rne
from rne._vec import Vec
from rne.algorithms.kinematics import joint_transforms
from rne.algorithms.rnea import newton_euler
from rne.numbers import FLOATS


def test_newton_euler_records_each_step(rng):
    m = rne.models.puma560()
    c = m.constants
    q, qd, qdd = rng.normal(size=(3, 6))
    record = []
    tau = newton_euler(c, joint_transforms(c, q.tolist(), FLOATS), qd.tolist(), qdd.tolist(), c.gravity, record)
    assert len(record) == 6 and set(record[0]) == {"w", "wd", "vd", "F", "N", "f", "n"}
    np.testing.assert_allclose([r["n"][2] for r in record], tau, rtol=1e-15)     # 6.53: tau_i = n_i . Z_i
    # the last body: nothing beyond it, so f = F and n = N (6.51, 6.52)
    np.testing.assert_allclose(record[-1]["f"], record[-1]["F"])
    np.testing.assert_allclose(record[-1]["n"], record[-1]["N"])
    # the outward pass's first body: w1 = qd1 Z1 (6.45)
    np.testing.assert_allclose(record[0]["w"], [0, 0, qd[0]], atol=1e-15)


def test_gravity_is_a_base_acceleration(rng):
    """Craig's trick: gravity g at rest equals the arm accelerated upward by -g without gravity."""
    m = rne.models.puma560(friction=False)
    c = m.constants
    q = rng.normal(size=6)
    X = joint_transforms(c, q.tolist(), FLOATS)
    g = newton_euler(c, X, None, None, c.gravity)
    up = newton_euler(c, X, None, None, Vec(0.0, 0.0, 0.0))
    np.testing.assert_allclose(g, rne.gravity_torques(m, q), rtol=1e-13)
    assert np.allclose(up, 0.0)
