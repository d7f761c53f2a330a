"""The compiled tier's test arms (tests/codegen/test_compiled.py and test_entry.py)."""

import numpy as np
import pytest

import rne
from conftest import CALLS, random_links


def models(rng):
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    out = [rne.models.craig3(viscous=5.0), rne.models.planar3(), rne.models.puma560(),
           rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3)),
           rne.Model.from_mdh(random_links(rng, 4, friction=True), gravity=rng.normal(size=3)), tree]
    return out


@pytest.fixture(scope="module")
def arms():
    """A few models with every kind compiled (once per test module; later modules load them from the cache)."""
    ms = models(np.random.default_rng(11))
    for m in ms:
        rne.compile(m, list(CALLS))
    return ms
