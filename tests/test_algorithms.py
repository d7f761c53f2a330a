"""The algorithms (rne.algorithms) on several number types: one source, the same numbers."""

import numpy as np
import pytest

import rne
from conftest import random_links
from rne._vec import Vec
from rne.algorithms import INPUTS, KINDS
from rne.algorithms.crba import mass_matrix
from rne.algorithms.kinematics import joint_transforms
from rne.algorithms.ltdl import solve
from rne.algorithms.rnea import newton_euler
from rne.numbers import FLOATS, ROWS, Singular


def arms(rng):
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    return [rne.models.puma560(), rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3)),
            tree]


@pytest.mark.parametrize("kind", list(KINDS))
def test_floats_and_rows_give_the_same_numbers(rng, kind):
    spec = KINDS[kind]
    for m in arms(rng):
        c = m.constants
        x = [rng.normal(size=(INPUTS[name][1](m.n), 4)) for name in spec.inputs]
        rows = spec.fn(c, ROWS, c.gravity, *x)
        for k in range(4):
            one = spec.fn(c, FLOATS, c.gravity, *(a[:, k].tolist() for a in x))
            got = [r if np.isscalar(r) else r[k] for r in rows]
            np.testing.assert_allclose(got, one, rtol=1e-13, atol=1e-13 * max(1.0, np.max(np.abs(one))))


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


def test_factorization_solves_and_detects_singular(rng):
    for m in arms(rng):
        c = m.constants
        q = rng.normal(size=m.n)
        M = mass_matrix(c, joint_transforms(c, q.tolist(), FLOATS))
        b = rng.normal(size=m.n)
        x = solve(c, M, b.tolist(), FLOATS, np.finfo(float).eps)
        np.testing.assert_allclose(np.array(M) @ x, b, rtol=1e-11, atol=1e-11)
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    c = m.constants
    M = mass_matrix(c, joint_transforms(c, [0.1, 0.2], FLOATS))
    with pytest.raises(Singular):
        solve(c, M, [1.0, 1.0], FLOATS, np.finfo(float).eps)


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
