"""The number protocol (rne.numbers): floats, rows, dual numbers, linear forms."""

import math

import numpy as np
import pytest

from rne.numbers import FLOATS, ROWS, Dual, DualNumbers, Linear, Singular


def test_floats_and_rows_agree():
    x = np.array([-1.5, 0.0, 2.0])
    for f in ("cos", "sin", "positive", "negative"):
        rows = getattr(ROWS, f)(x)
        assert rows.dtype == x.dtype
        np.testing.assert_array_equal(rows, [getattr(FLOATS, f)(float(v)) for v in x])
    np.testing.assert_array_equal(ROWS.coulomb(x, 0.3, 0.5), [-0.5, 0.0, 0.3])
    assert FLOATS.coulomb(-2.0, 0.3, 0.5) == -0.5 and FLOATS.coulomb(0.0, 0.3, 0.5) == 0.0
    assert ROWS.positive(np.float32(1.0) * np.ones(2, np.float32)).dtype == np.float32
    np.testing.assert_array_equal(ROWS.absmax([x, -2 * x]), 2 * np.abs(x))


def test_pivot_names_the_first_bad_state():
    with pytest.raises(Singular) as err:
        ROWS.pivot(np.array([1.0, 1e-20, 0.0]), 1e-12)
    assert err.value.index == 1
    with pytest.raises(Singular) as err:
        FLOATS.pivot(0.0, 1e-16)
    assert err.value.index is None
    assert FLOATS.pivot(2.0, 1e-16) == 2.0


def test_dual_numbers_differentiate_exactly():
    num = DualNumbers(FLOATS)
    x, y = 0.7, -1.3
    X, Y = Dual(x, (1.0, 0.0)), Dual(y, (0.0, 1.0))
    f = num.sin(X) * Y / (2.0 + num.cos(X * Y)) - 3.0 * X + Y
    fx = ((math.cos(x) * y * (2 + math.cos(x * y)) + math.sin(x) * y * math.sin(x * y) * y)
          / (2 + math.cos(x * y)) ** 2 - 3)
    fy = (math.sin(x) * (2 + math.cos(x * y)) + math.sin(x) * y * math.sin(x * y) * x) / (2 + math.cos(x * y)) ** 2 + 1
    assert math.isclose(f.value, math.sin(x) * y / (2 + math.cos(x * y)) - 3 * x + y, rel_tol=1e-15)
    assert math.isclose(f.tangent[0], fx, rel_tol=1e-14) and math.isclose(f.tangent[1], fy, rel_tol=1e-14)
    assert (X * 0.0).tangent == (0.0, 0.0)                         # plain zeros fold
    assert num.coulomb(X, 0.3, 0.5) == 0.3                          # Coulomb: derivative zero
    rows = DualNumbers(ROWS).cos(Dual(np.array([0.1, 0.2]), (np.ones(2),)))
    np.testing.assert_allclose(rows.tangent[0], -np.sin([0.1, 0.2]))


def test_linear_forms_stay_linear():
    a, b = Linear.basis(0), Linear.basis(1)
    f = 2.0 * a - b * np.array([1.0, 3.0]) + 0.0
    assert set(f.coef) == {0, 1}
    np.testing.assert_array_equal(f.coef[1], [-1.0, -3.0])
    assert (a * 0.0).coef == {}
    with pytest.raises(TypeError, match="not linear"):
        a * b
    with pytest.raises(TypeError, match="not linear"):
        a + 1.0


def test_dual_division_seeds_and_parts():
    num = DualNumbers(FLOATS)
    X, Y = Dual.seed([0.7, -1.3], 0, 2)
    f = 2.0 / X + X / 3.0 - (1.0 - Y) / X
    x, y = 0.7, -1.3
    assert math.isclose(f.value, 2 / x + x / 3 - (1 - y) / x, rel_tol=1e-15)
    assert math.isclose(Dual.part(f, 0), -2 / x ** 2 + 1 / 3 + (1 - y) / x ** 2, rel_tol=1e-14)
    assert math.isclose(Dual.part(f, 1), 1 / x, rel_tol=1e-15)
    assert Dual.part(3.0, 1) == 0.0 and X.tangent == (1.0, 0.0) and Y.tangent == (0.0, 1.0)
    assert (X / 2.0).tangent == (0.5, 0.0) and num.pivot(X, 0.5).tangent == X.tangent
    with pytest.raises(Singular):
        num.pivot(X, 1.0)


def test_dual_pivot_is_kept_in_traced_kernels():
    """The pivot test on dual numbers over symbols stays in the graph (the kernel raises Singular)."""
    from rne.codegen.emit import PYTHON, emit
    from rne.codegen.trace import Graph

    g = Graph()
    d, t = g.input("x", 2)
    out = DualNumbers(g.numbers).pivot(Dual(d, (1.0,)), t)
    src = emit(g, [out.value * 2.0], ["x"], PYTHON)
    ns = {"Singular": Singular}
    exec(src, ns)
    assert ns["kernel"]([3.0, 1.0]) == (6.0,)
    with pytest.raises(Singular):
        ns["kernel"]([0.5, 1.0])
