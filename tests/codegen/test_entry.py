"""The one-state entry point (rne.codegen.entry): the numba kernel behind a C call, declining what it cannot read."""

import sys
import tracemalloc
import weakref

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import CALLS, rel_err as rel  # noqa: E402
from rne.codegen import cache, entry  # noqa: E402

pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")


def test_the_one_state_entry_point_is_the_numba_kernel_behind_a_c_call(arms, rng):
    """One state and a few (C-contiguous 2-D), every arity and result shape: the machine code of `one`."""
    assert entry.available()
    for m in (arms[0], arms[2], arms[5]):
        store = cache.of(m)
        for kind, call in CALLS.items():
            run, comp = store.one_state(kind), store.compiled(kind)
            assert type(run).__name__ == "builtin_function_or_method", kind      # the entry, not numba's dispatch
            with pytest.raises(ValueError):
                run.__self__.setflags(write=True)                                 # its kernel's address: fixed
            arity = len(rne.algorithms.KINDS[kind].inputs)
            for shape in ((), (1,), (4,)):
                arrays = list(rng.normal(size=(arity,) + shape + (m.n,)))
                out = run(*arrays)
                ref = call(m, *arrays + [None] * (3 - arity), kernel=False)
                assert type(out) is np.ndarray and out.flags.c_contiguous and out.shape == ref.shape
                assert rel(out, ref) < (1e-12 if kind == "fd" else 1e-13), (m.name, kind, shape)
                by_numba = np.empty(shape + (int(np.prod(out.shape[len(shape):])),))
                for j in np.ndindex(shape):
                    assert comp.one(*[a[j] for a in arrays], by_numba[j])
                np.testing.assert_array_equal(out.reshape(by_numba.shape), by_numba)


def test_without_the_entry_point_numba_dispatch_serves_the_same(arms, rng, monkeypatch):
    """Where the entry point cannot be built (another Python's layout), one-state calls go through numba."""
    m = rne.models.planar3().with_payload(0.0321)
    rne.compile(m, list(CALLS))
    monkeypatch.setattr(entry, "bind", lambda *args: None)
    store = cache.of(m)
    for kind, call in CALLS.items():
        run = store.one_state(kind)
        assert type(run).__name__ == "function", kind
        arity = len(rne.algorithms.KINDS[kind].inputs)
        for shape in ((), (4,)):
            arrays = list(rng.normal(size=(arity,) + shape + (m.n,)))
            ref = call(m, *arrays + [None] * (3 - arity), kernel=False)
            assert rel(run(*arrays), ref) < (1e-12 if kind == "fd" else 1e-13), (kind, shape)
        assert run(*[a.astype(np.float32) for a in arrays]) is None


class _Sub(np.ndarray):
    pass


def test_the_one_state_entry_point_declines_what_it_cannot_read(arms, rng):
    """Anything but float64/float32 arrays or (one state) sequences of numbers of the kernel's sizes gives None."""
    m = arms[2]
    n, run = m.n, cache.of(m).one_state("rnea")
    q, qd, x = rng.normal(size=(3, n))
    misaligned = np.frombuffer(b"\0" + q.tobytes(), offset=1)
    most = compiled_most(m, "rnea")
    batch = lambda k: rng.normal(size=(k, n))                                          # noqa: E731
    declined = {
        "no arrays": (), "two": (q, qd), "four": (q, qd, x, x), "a short array": (q, qd, x[:-1]),
        "3-D": (q[None, None],) * 3, "a 0-D array": (np.float64(1.0), qd, x),
        "an int32 array": (q.astype(np.int32), qd, x),
        "float16": (q, qd, x.astype(np.float16)), "mismatched states": (batch(3), batch(4), batch(4)),
        "mixed dimensions": (batch(2), qd, x), "misaligned": (misaligned, qd, x), "a subclass": (q.view(_Sub), qd, x),
        "a NaN": (q, np.where(np.arange(n) == 2, np.nan, qd), x), "an inf in a later state":
            (batch(3), np.vstack([qd, qd, np.full(n, np.inf)]), batch(3)),
        "no states": (batch(0), batch(0), batch(0)), "too many states": (batch(most + 1),) * 3,
        "a short list": (q.tolist()[:-1], qd, x), "a nested list": ([[v] for v in q], qd, x),
        "a list of states": (batch(2).tolist(), batch(2), batch(2)), "a list beside states": (batch(2), list(q),
                                                                                             batch(2)),
        "bools": ([True] * n, qd, x), "strings": (["1.0"] * n, qd, x), "float32 scalars": (list(q.astype(np.float32)),
                                                                                          qd, x),
        "an int beyond a double": ([10 ** 400] + [0] * (n - 1), qd, x), "a NaN in a list": ([float("nan")] * n, qd, x),
        "a set": (set(q.tolist()), qd, x), "a generator": ((v for v in q), qd, x),
    }
    assert misaligned.ctypes.data % 8 and not misaligned.flags.aligned
    for what, arrays in declined.items():
        assert run(*arrays) is None, what
    np.testing.assert_array_equal(run(*(batch(most),) * 3).shape, (most, n))
    # and the public call takes the checked path for each: the same numbers, or the clear error
    for arrays in (declined["misaligned"], declined["an int32 array"], declined["float16"]):
        assert rel(rne.rnea(m, *arrays), rne.rnea(m, *(np.array(a, float) for a in arrays), kernel=False)) < 1e-13
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, *declined["a NaN"])
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, *declined["a NaN in a list"])


def test_the_one_state_entry_point_converts_sequences_views_and_float32(arms, rng):
    """Lists, tuples, ints, NumPy floats, strided, reversed and Fortran-order views, float32: the same numbers."""
    m = arms[2]
    n, run = m.n, cache.of(m).one_state("rnea")
    q, qd, x = rng.normal(size=(3, n))
    ref = rne.rnea(m, q, qd, x, kernel=False)
    ints = rng.integers(-3, 4, size=n)
    F = np.asfortranarray(rng.normal(size=(4, n)))
    wide = rng.normal(size=(n, 3))
    cases = {
        "lists": ((q.tolist(), qd.tolist(), x.tolist()), ref),
        "tuples": ((tuple(q.tolist()), tuple(qd), x), ref),                 # Python floats, NumPy float64 scalars
        "ints": ((ints.tolist(), qd, x), rne.rnea(m, ints.astype(float), qd, x, kernel=False)),
        "an int64 array": ((ints, qd, x), rne.rnea(m, ints.astype(float), qd, x, kernel=False)),
        "a column": ((wide[:, 1], qd, x), rne.rnea(m, wide[:, 1].copy(), qd, x, kernel=False)),
        "reversed": ((q[::-1], qd, x), rne.rnea(m, q[::-1].copy(), qd, x, kernel=False)),
        "Fortran order": ((F, F, F[::-1]), rne.rnea(m, F.copy(), F.copy(), F[::-1].copy(), kernel=False)),
    }
    for what, (arrays, expected) in cases.items():
        out = run(*arrays)
        assert type(out) is np.ndarray and out.dtype == np.float64 and out.shape == expected.shape, what
        assert rel(out, expected) < 1e-13, what
    single = [a.astype(np.float32) for a in (q, qd, x)]
    out = run(*single)
    assert out.dtype == np.float32 and rel(out, ref) < 1e-6                    # float32 in, float32 out
    widened = rne.rnea(m, *(a.astype(np.float64) for a in single))         # what the checked path's one state does
    assert out.tobytes() == widened.astype(np.float32).tobytes()
    assert run(single[0], qd, x).dtype == np.float64                          # float32 only if every input is
    counts = [sys.getrefcount(v) for v in (q, qd)]
    values = q.tolist()
    for _ in range(1000):
        run(values, tuple(qd), x)
        run(values + [1e400], qd, x)
    assert [sys.getrefcount(v) for v in (q, qd)] == counts
    assert all(sys.getrefcount(v) < 10 for v in values)                      # no item's reference leaked


def compiled_most(m, kind):
    from rne.codegen import policy

    return policy.PARALLEL_OPS // cache.of(m).get(kind).ops


def test_the_one_state_entry_point_keeps_references_straight(arms, rng):
    """No reference leaks or is lost: inputs, results, the refused results and None."""
    m = arms[0]
    run, fd = cache.of(m).one_state("rnea"), cache.of(m).one_state("fd")
    q, qd, x = rng.normal(size=(3, m.n))
    counts = [sys.getrefcount(a) for a in (q, qd, x)]
    out = run(q, qd, x)
    for _ in range(1000):
        run(q, qd, x)
        run(q, qd)
    assert [sys.getrefcount(a) for a in (q, qd, x)] == counts
    assert sys.getrefcount(out) == 2                                 # the name and getrefcount's argument
    gone = weakref.ref(out)
    del out
    assert gone() is None
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    rne.compile(singular, ["fd"])
    refuse = cache.of(singular).one_state("fd")
    zero = np.zeros(2)
    assert refuse(zero, zero, zero) is None and fd(q, qd, x) is not None
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for _ in range(20000):                                      # a result allocated, then refused
            refuse(zero, zero, zero)
        assert tracemalloc.get_traced_memory()[0] - before < 20000 * 16
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("offset", ["_SIZE", "_FLOAT_VALUE", "_DATA", "_DIMS", "_TYPE"])
def test_the_layout_the_entry_point_reads_is_verified_first(offset, monkeypatch):
    """Any object offset it reads that is not this Python's or NumPy's: the layout check fails (no entry point)."""
    assert entry._layout_holds()
    monkeypatch.setattr(entry, offset, getattr(entry, offset) + 8)
    assert not entry._layout_holds()
