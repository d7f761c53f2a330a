"""Generated kernels (rne.codegen): tracer, emitter, kernels, cache, policy.

The kernels are checked against Pinocchio (through `rne.urdf.to_pinocchio`;
Pinocchio applies no friction, so rne's friction torques are taken out) and
against the reference path, which runs the same algorithm on NumPy rows: a
disagreement there is a fault of the tracer or the emitter.
"""

import gc
import math
import re
import pickle
import threading

import numpy as np
import pytest

import rne
from conftest import CALLS, random_links, rel_err as rel
from rne.codegen import cache, emit, policy
from rne.codegen.kernels import LOOP, Kernel
from rne.codegen.trace import Graph
from rne.numbers import Singular

pin = pytest.importorskip("pinocchio")
from rne.urdf import to_pinocchio  # noqa: E402

SCENES = {
    "craig3": lambda: rne.models.craig3(viscous=5.0),
    "planar2_steel": rne.models.planar2_steel,
    "planar3": rne.models.planar3,
    "two_link": rne.models.two_link,
    "puma560": rne.models.puma560,
}


def random_tree(rng, n=6):
    """A small tree (two branches off body 1) with prismatic joints, friction, armature."""
    chain = rne.Model.from_mdh(random_links(rng, n, friction=True), gravity=rng.normal(size=3))
    return chain.replace(parent=np.array([-1, 0, 1, 1, 0, 4][:n]), name="tree")


def models(rng):
    out = [(name, make()) for name, make in SCENES.items()]
    for n, conv in ((1, "dh"), (4, "dh"), (5, "mdh"), (7, "dh")):
        build = rne.Model.from_dh if conv == "dh" else rne.Model.from_mdh
        out.append((f"random_{conv}{n}", build(random_links(rng, n, friction=True), gravity=rng.normal(size=3))))
    out.append(("tree", random_tree(rng)))
    links = random_links(rng, 3, friction=False)            # a massless, inertia-free middle link, point masses
    links[1].mass, links[1].inertia = 0.0, None
    links[2].inertia = None
    out.append(("point_masses", rne.Model.from_mdh(links)))
    return out


def pinocchio_values(m, q, qd, x):
    """Pinocchio's value of every kind at one state, rne's friction added where rne has it."""
    pm, F = to_pinocchio(m), rne.friction_torques(m, qd)
    d = pm.createData()
    M = pin.crba(pm, d, q)
    return {"rnea": pin.rnea(pm, d, q, qd, x) + F, "bias": pin.nonLinearEffects(pm, d, q, qd) + F,
            "gravity": pin.computeGeneralizedGravity(pm, d, q), "mass": np.triu(M) + np.triu(M, 1).T,
            "fd": pin.aba(pm, d, q, qd, x - F)}


def states(rng, n, shape=()):
    return rng.normal(size=shape + (n,)), 2 * rng.normal(size=shape + (n,)), 3 * rng.normal(size=shape + (n,))


def test_kernels_agree_with_pinocchio(rng):
    """Every kind, every model, one state and batches (state by state on floats, and on rows)."""
    for name, m in models(rng):
        for shape in ((), (3,), (LOOP + 6,)):
            q, qd, x = states(rng, m.n, shape)
            flat = [a.reshape(-1, m.n) for a in (q, qd, x)]
            refs = [pinocchio_values(m, *(a[k] for a in flat)) for k in range(flat[0].shape[0])]
            for kind, call in CALLS.items():
                out = call(m, q, qd, x, kernel=True).reshape((len(refs),) + refs[0][kind].shape)
                for k, ref in enumerate(refs):
                    tol = 1e-10 if kind == "fd" else 1e-12
                    assert rel(out[k], ref[kind]) < tol, (name, kind, shape, rel(out[k], ref[kind]))


@pytest.mark.parametrize("kind", list(CALLS))
def test_kernel_equals_reference_path(rng, kind):
    """The same algorithm traced and emitted, or run on rows: equal to rounding."""
    call = CALLS[kind]
    for name, m in models(rng):
        for shape in ((), (5,), (2, 3), (LOOP + 6,)):
            q, qd, x = states(rng, m.n, shape)
            ref, fast, auto = (call(m, q, qd, x, kernel=k) for k in (False, True, None))
            assert fast.shape == ref.shape == auto.shape and fast.dtype == ref.dtype, (name, shape)
            tol = 1e-12 if kind == "fd" else 1e-13
            assert rel(fast, ref) < tol and rel(auto, ref) < tol, (name, kind, shape, rel(fast, ref))


@pytest.mark.parametrize("kind", ["rnea", "bias", "gravity", "fd"])
def test_explicit_gravity_takes_the_gravity_kernel(rng, kind):
    call = CALLS[kind]
    for name, m in models(rng)[:6]:
        q, qd, x = states(rng, m.n)
        for g in ((0.0, 0.0, 0.0), (1.0, -2.0, 3.0)):
            ref = pinocchio_values(m.replace(gravity=g), q, qd, x)[kind]
            for arg in (q, np.stack([q, q])):
                xs, qds = (a if arg.ndim == 1 else np.stack([a, a]) for a in (x, qd))
                out = call(m, arg, qds, xs, gravity=np.array(g), kernel=True)
                assert rel(out, np.broadcast_to(ref, out.shape)) < 1e-10, (name, kind, g)
    assert any(key[2] == "arg" for key in cache.of(m)._kernels)


def test_mass_matrix_kernel_against_pin_crba_on_urdf_robots():
    from rne.models import robots

    for name in ("ur5", "panda", "talos_arm"):
        if name not in robots.available():
            pytest.skip("example-robot-data is not installed")
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = rne.models.load(name)
        pm = pin.buildModelFromUrdf(str(robots.urdf_path(name)))
        q = np.random.default_rng(2).uniform(-2, 2, m.n)
        M = pin.crba(pm, pm.createData(), q)
        assert rel(rne.mass_matrix(m, q, kernel=True), np.triu(M) + np.triu(M, 1).T) < 1e-13, name


def test_float32_stays_float32(rng):
    for name, m in models(rng)[:5]:
        q, qd, x = (a.astype(np.float32) for a in states(rng, m.n))
        for kind, call in CALLS.items():
            ref = call(m, q.astype(float), qd.astype(float), x.astype(float), kernel=False)
            for arg in ((q, qd, x), tuple(np.stack([a] * (LOOP + 3)) for a in (q, qd, x))):
                out = call(m, *arg, kernel=True)
                assert out.dtype == np.float32, (name, kind)
                assert rel(out, np.broadcast_to(ref, out.shape)) < 2e-4, (name, kind, rel(out, ref))


def test_singular_mass_matrix_gives_one_clear_error():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])   # massless last link
    q = np.zeros(2)
    messages = []
    for kernel in (False, True, None):
        for arg in (q, np.zeros((3, 2)), np.zeros((LOOP + 2, 2))):
            with pytest.raises(ValueError, match="mass matrix is singular") as err:
                rne.forward_dynamics(m, arg, arg, arg, kernel=kernel)
            messages.append(str(err.value).split(" (smallest")[0].split("state")[-1])
    assert len(set(messages)) <= 2                       # one state, or state 0 of a batch
    src = cache.of(m).get("fd").source()
    assert "if not 0.0 >" in src                         # the constant zero pivot is checked at run time


def test_bad_inputs_still_checked():
    m = rne.models.craig3()
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, [0.0, np.nan, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.forward_dynamics(m, np.array([0.0, np.inf, 0.0]), np.zeros(3), np.zeros(3))
    assert " v2" not in cache.of(m).get("bias").source()     # the last joint's rate folds away in bias ...
    with pytest.raises(ValueError, match="NaN or inf"):       # ... yet a NaN there still raises
        rne.bias_torques(m, np.zeros(3), np.array([0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        rne.rnea(m, np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="gravity"):
        rne.rnea(m, np.zeros(3), np.zeros(3), np.zeros(3), gravity=(1.0, 2.0))
    assert rel(rne.rnea(m, [1, 2, 3], [0, 1, 0], [1, 1, 1]),
               rne.rnea(m, np.array([1.0, 2, 3]), np.array([0.0, 1, 0]), np.ones(3), kernel=False)) < 1e-13


def test_constants_are_folded():
    m = rne.models.planar3()
    store = cache.of(m)
    src = store.get("gravity").source()
    assert " v0" not in src and " a0" not in src          # qd = qdd = 0: no velocity terms
    assert "9.81" in src and "g0" not in src                # gravity folded
    assert store.get("rnea").ops < 120                      # planar: z-axis joints, zero twists
    assert store.get("gravity").ops < 0.7 * store.get("rnea").ops
    puma = cache.of(rne.models.puma560())
    for kind in CALLS:
        s = puma.get(kind).source()
        assert not re.search(r"(?<![0-9.e])[01]\.0 \*|\* [01]\.0(?![0-9e])|[-+] 0\.0(?![0-9e])", s), kind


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
    saved = dict(rne.model._MODELS)
    rne.model._MODELS.clear()                                   # what another process builds from the bytes
    try:
        m2 = pickle.loads(data)
    finally:
        rne.model._MODELS.update(saved)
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
    assert sum(k[0] == "fd" for k in cache.of(m)._kernels) == 1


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


def test_chunked_batches_and_size_one(rng, monkeypatch):
    import rne._checks

    m = rne.models.puma560()
    monkeypatch.setattr(rne._checks, "CHUNK", 7)
    for shape in ((1,), (1, 1), (5,), (LOOP - 1,), (LOOP + 7,)):
        q, qd, x = states(rng, m.n, shape)
        for kind, call in CALLS.items():
            assert rel(call(m, q, qd, x, kernel=True), call(m, q, qd, x, kernel=False)) < 1e-12, (kind, shape)


# ------------------------------------------------------------------ the tracer
def test_tracer_folds_and_shares():
    g = Graph()
    x, y = g.input("q", 2)
    assert 0.0 * x == 0.0 and 1.0 * x is x and (x + 0.0) is x
    neg = -x
    assert neg.sign == -1 and (-neg).sign == 1 and ((-1.0) * x).index == x.index   # -(-x) is +x
    a, b = x * y, y * x
    assert a.index == b.index                                   # commutative operands sorted: shared
    d = x - y
    e = -(y - x)
    assert d.index == e.index and d.sign == e.sign             # one node for x - y and -(y - x)
    off = (x + 1.0) + 2.0                                      # constant offsets gathered
    assert g.nodes[off.index][0] == "offset" and g.nodes[off.index][1][0].index == x.index
    assert g.nodes[off.index][1][1] == 3.0
    n = len(g.nodes)
    assert (x * y).index == a.index and len(g.nodes) == n      # repeated: no new node
    q = x / 4.0                                                # a power of two: x / 4 = 0.25 x exactly
    assert g.nodes[q.index] == ("scale", (0.25, g.nodes[q.index][1][1])) and g.nodes[q.index][1][1].index == x.index
    assert g.nodes[(x / 3.0).index][0] == "div"


def test_emitted_targets_agree():
    """The Python-float, NumPy-row and numba-body emissions of one graph compute the same."""
    m = rne.models.puma560()
    kern = Kernel(m.constants, "fd")
    rng = np.random.default_rng(1)
    q, qd, tau = rng.normal(size=(3, 6))
    one = np.array(kern.single(q.tolist(), qd.tolist(), tau.tolist()))
    rows = np.array([np.broadcast_to(r, (2,)) for r in kern.batch(*(np.stack([a, a], 1) for a in (q, qd, tau)))])
    ns = {"cos": math.cos, "sin": math.sin}
    exec(kern.source("numba"), ns)                             # the compiled tier's body, run as plain Python
    out = np.empty(6)
    assert ns["kernel"](q, qd, tau, out) is True
    np.testing.assert_array_equal(rows[:, 0], one)
    np.testing.assert_array_equal(rows[:, 1], one)
    assert rel(out, one) < 1e-15


def test_numba_target_reports_a_vanishing_pivot():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    ns = {"cos": math.cos, "sin": math.sin}
    exec(Kernel(m.constants, "fd").source("numba"), ns)
    assert ns["kernel"](np.zeros(2), np.zeros(2), np.zeros(2), np.empty(2)) is False
    with pytest.raises(Singular):
        Kernel(m.constants, "fd").single([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])


def test_live_ops_counts_only_what_the_outputs_need():
    g = Graph()
    x, y = g.input("q", 2)
    dead = x * y * 3.0                                           # noqa: F841
    out = [x + y]
    assert emit.live_ops(g, out) == 1
    src = emit.emit(g, out, ["q"], emit.PYTHON)
    assert "*" not in src


def test_dropped_models_release_their_modules_and_the_policy_is_bounded(monkeypatch):
    """A dropped model's compiled modules leave sys.modules unless a live model of the same numbers uses them;
    beyond MAX_MODULES the default policy compiles nothing more (one warning), rne.compile still does."""
    pytest.importorskip("numba")
    import sys

    from rne.codegen import compiled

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
    monkeypatch.setattr(compiled, "MAX_MODULES", compiled._LOADED[0])
    monkeypatch.setattr(compiled, "_LOADED", [compiled._LOADED[0], False])
    b = rne.models.planar3().replace(gravity=(0.0, -9.7532, 0.0))
    with pytest.warns(compiled.CacheWarning, match="RNE_MAX_MODULES"):
        assert cache.of(b).compiled("rnea") is None
    np.testing.assert_allclose(rne.rnea(b, np.ones(3), np.ones(3), np.ones(3)),
                               rne.rnea(b, np.ones(3), np.ones(3), np.ones(3), kernel=False), rtol=1e-13)
    assert rne.compile(b, ["rnea"])["rnea"]["cached"] in (True, False)      # explicit compiles are not bounded
    assert cache.of(b).compiled("rnea") is not None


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
