"""The choice of path (rne.codegen.policy): a kernel where it pays, a bounded number of compiled modules."""

import gc

import numpy as np
import pytest

import rne
from conftest import random_links
from rne.codegen import cache, policy


def test_choice_rule(rng):
    small = cache.of(rne.models.puma560())
    assert policy.use_kernel(small, None) and policy.use_kernel(small, True)
    assert not policy.use_kernel(small, False)
    assert policy.use_kernel(small, None, "fd", 10**6)                     # structured: kernel at every N
    big = rne.Model.from_mdh(random_links(rng, 40), check_inertia=False)     # 820 pairs
    assert not policy.use_kernel(cache.of(big), None) and policy.use_kernel(cache.of(big), True)
    q = np.zeros(40)
    rne.rnea(big, q, q, q)
    assert not cache.of(big)._kernels                                      # no kernel was generated


def test_dropped_models_release_their_modules_and_the_policy_is_bounded(monkeypatch):
    """A dropped model's compiled modules leave sys.modules unless a live model of the same numbers uses them;
    beyond MAX_MODULES the default policy compiles nothing more (one warning), rne.compile still does."""
    pytest.importorskip("numba")
    import sys

    from rne.codegen import modules

    monkeypatch.setattr(policy, "BACKEND", "numba")          # the policy would compile at once
    monkeypatch.setattr(cache, "TIER", True)
    a = rne.models.planar3().replace(gravity=(0.0, -9.7531, 0.0))
    twin = a.replace(name="same numbers")
    name = cache.of(a).compiled("rnea", force=True).module.__name__
    assert cache.of(twin).compiled("rnea", force=True).module.__name__ == name
    del a
    gc.collect()
    assert name in sys.modules                              # the twin still uses it
    del twin
    gc.collect()
    assert name not in sys.modules
    monkeypatch.setattr(modules, "MAX_MODULES", modules._LOADED[0])
    monkeypatch.setattr(modules, "_LOADED", [modules._LOADED[0], False])
    b = rne.models.planar3().replace(gravity=(0.0, -9.7532, 0.0))
    with pytest.warns(modules.CacheWarning, match="RNE_MAX_MODULES"):
        assert cache.of(b).compiled("rnea") is None
    np.testing.assert_allclose(rne.rnea(b, np.ones(3), np.ones(3), np.ones(3)),
                               rne.rnea(b, np.ones(3), np.ones(3), np.ones(3), kernel=False), rtol=1e-13)
    assert rne.compile(b, ["rnea"])["rnea"]["cached"] in (True, False)      # explicit compiles are not bounded
    assert cache.of(b).compiled("rnea") is not None
