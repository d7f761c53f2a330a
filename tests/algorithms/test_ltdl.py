"""The mass matrix's factorization (rne.algorithms.ltdl): it solves, and detects a singular matrix."""

import numpy as np
import pytest

import rne
from conftest import three_arms as arms
from rne.algorithms.crba import mass_matrix
from rne.algorithms.kinematics import joint_transforms
from rne.algorithms.ltdl import solve
from rne.numbers import FLOATS, Singular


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
