"""The per-model kernel cache (rne.codegen.cache): one kernel per model, kind and thread, gone with the model."""

import gc
import pickle
import threading

import numpy as np
import pytest

import rne
from conftest import random_links, states
from rne.codegen import cache


def test_kernels_are_cached_per_model_and_dropped_with_it():
    m = rne.models.craig3()
    store = cache.of(m)
    assert store is cache.of(m) and store.get("fd") is store.get("fd")
    assert store.get("rnea", np.float32) is store.get("rnea")          # the source does not depend on dtype
    assert store.get("fd", np.float32) is not store.get("fd")          # the pivot tolerance does
    key = id(m)
    del m, store
    gc.collect()
    assert key not in cache._STORE


def test_models_pickle_without_derived_data():
    m = rne.models.puma560().replace(name="puma560 for the pickle test")     # a content of its own
    q = np.zeros(6)
    before = rne.forward_dynamics(m, q, q, q)
    _ = m.constants                                          # build the derived data first
    data = pickle.dumps(m)
    assert pickle.loads(data) is m and len(data) < 8000        # one model per content in a process
    saved = dict(rne.model.identity._MODELS)
    rne.model.identity._MODELS.clear()                          # what another process builds from the bytes
    try:
        m2 = pickle.loads(data)
    finally:
        rne.model.identity._MODELS.update(saved)
    assert m2 is not m and m2._constants is None and m2.digest == m.digest
    np.testing.assert_array_equal(rne.forward_dynamics(m2, q, q, q), before)


def test_threads_share_one_kernel(rng):
    m = rne.Model.from_dh(random_links(rng, 5, friction=True))
    q, qd, x = states(rng, 5, (40,))
    out, barrier = [None] * 8, threading.Barrier(8)

    def work(k):
        barrier.wait()
        out[k] = rne.forward_dynamics(m, q, qd, x)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out[1:]:
        np.testing.assert_array_equal(o, out[0])
    assert sum(k[0] == "fd" and held.kernel is not None for k, held in cache.of(m).slots()) == 1


def test_compiles_say_so_on_the_rne_logger(caplog, monkeypatch):
    pytest.importorskip("numba")
    import logging

    monkeypatch.setattr(cache, "TIER", True)
    monkeypatch.setattr(cache, "NOTICE_SECONDS", 0.0)          # announce every compile
    arm = rne.models.planar3().replace(gravity=(0.0, -9.7656, 0.0))
    with caplog.at_level(logging.DEBUG, logger="rne"):
        cache.of(arm).compiled("gravity", force=True)
    text = caplog.text
    assert "compiling gravity of planar3, n = 3" in text and "ready in" in text
