"""The algorithms (rne.algorithms) on several number types: one source, the same numbers."""

import numpy as np
import pytest

from conftest import three_arms as arms
from rne.algorithms import INPUTS, KINDS
from rne.numbers import FLOATS, ROWS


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
