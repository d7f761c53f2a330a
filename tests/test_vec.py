"""3-vector helpers over any scalars (rne._vec): folding, products, rotations."""

import numpy as np
import pytest

from rne._vec import IDENTITY, Vec, add, compose, congruence, gyroscopic, mat_mat, mat_t_vec, mat_vec, mul, rot_x, \
    rot_z, sub
from rne.numbers import FLOATS


def test_plain_zeros_and_ones_fold():
    x = np.arange(3.0)
    assert mul(0.0, x) == 0.0 and mul(x, 0) == 0.0
    assert mul(1.0, x) is x and mul(x, 1) is x
    np.testing.assert_array_equal(mul(-1.0, x), -x)
    assert add(0.0, x) is x and add(x, 0.0) is x and sub(x, 0.0) is x
    np.testing.assert_array_equal(sub(0.0, x), -x)
    np.testing.assert_array_equal(mul(2.0, x), 2 * x)


def test_vec_arithmetic_against_numpy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 3))
    va, vb = Vec(*a), Vec(*b)
    np.testing.assert_allclose(va.cross(vb), np.cross(a, b), rtol=1e-15)
    assert np.isclose(va.dot(vb), a @ b)
    np.testing.assert_allclose(va + vb, a + b)
    np.testing.assert_allclose(va - vb, a - b)
    np.testing.assert_allclose(va.scale(3.0), 3 * a)
    with pytest.raises(TypeError, match="scale"):
        va * 2.0
    rows = Vec(np.array([1.0, 2.0]), 0.0, np.array([3.0, 4.0]))   # a row never broadcasts into a vector
    with pytest.raises(TypeError):
        np.array([1.0, 1.0]) * rows


def test_matrices_against_numpy():
    rng = np.random.default_rng(1)
    A, B = rng.normal(size=(2, 3, 3))
    S = A + A.T
    v = rng.normal(size=3)
    T = lambda M: tuple(map(tuple, M))  # noqa: E731
    np.testing.assert_allclose(mat_vec(T(A), Vec(*v)), A @ v, rtol=1e-14)
    np.testing.assert_allclose(mat_t_vec(T(A), Vec(*v)), A.T @ v, rtol=1e-14)
    np.testing.assert_allclose(mat_mat(T(A), T(B)), A @ B, rtol=1e-14)
    np.testing.assert_allclose(congruence(T(A), T(S)), A @ S @ A.T, rtol=1e-13)
    np.testing.assert_allclose(gyroscopic(T(S), Vec(*v)), np.cross(v, S @ v), atol=1e-14)
    Rx, Rz = rot_x(0.3, FLOATS), rot_z(-1.1, FLOATS)
    c, s = np.cos(0.3), np.sin(0.3)
    np.testing.assert_allclose(Rx, [[1, 0, 0], [0, c, -s], [0, s, c]])
    R, p = compose((Rx, Vec(1.0, 0.0, 0.0)), (Rz, Vec(0.0, 0.0, 2.0)))
    np.testing.assert_allclose(R, np.array(Rx) @ np.array(Rz))
    np.testing.assert_allclose(p, np.array(Rx) @ [0, 0, 2] + [1, 0, 0])
    assert mat_mat(IDENTITY, T(A)) == T(A)
