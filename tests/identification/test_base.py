"""Base parameters (rne.identification.base): known counts, kept per model, the regrouping named."""

import re

import numpy as np
import pytest

import rne
from conftest import identification_models as models, rel_err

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
    """Craig's two-link arm with l1 = 0.5: body 1's mass folds into body 0's mx and Izz (l1 m1, l1^2 m1).

    Names carry the 0-based body and joint index, as ``model.mass[i]`` and ``q[i]`` do."""
    bp = rne.base_parameters(rne.models.two_link(l1=0.5, l2=0.7))
    names = dict(zip((re.split(r" [+-] ", s)[0] for s in bp.names), bp.names))
    assert names["mx0"] == "mx0 + 0.5 m1"
    assert names["Izz0"] == "Izz0 + 0.25 m1 + Ia0"
    assert names["my0"] == "my0" and names["Izz1"] == "Izz1"
    assert {"m0", "mz0", "Ixx0", "mz1", "Ixx1", "Iyy1"} <= set(bp.unidentifiable)
    K = bp.combination[bp.names.index("Izz0 + 0.25 m1 + Ia0")]
    assert K[rne.parameter_names(rne.models.two_link()).index("m1")] == pytest.approx(0.25, abs=1e-12)
