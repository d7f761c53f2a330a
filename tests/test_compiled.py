"""The compiled tier (rne.codegen.compiled, rne.simulation.compiled): equal to the NumPy path, safe cache.

Compiling costs about a second per model and kind on a cold cache, so these
tests compile a few models and kinds; equality with the NumPy path carries
over to the rest (the same graph, emitted once more).
"""

import os
import stat
import subprocess
import sys
import textwrap
import threading
import tracemalloc
import warnings
import weakref
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import CALLS, random_links, rel_err as rel  # noqa: E402
from rne.codegen import cache, entry  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")


def models(rng):
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    out = [rne.models.craig3(viscous=5.0), rne.models.planar3(), rne.models.puma560(),
           rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3)),
           rne.Model.from_mdh(random_links(rng, 4, friction=True), gravity=rng.normal(size=3)), tree]
    from rne.models import robots
    if "ur5" in robots.available():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append(rne.models.load("ur5"))
    return out


@pytest.fixture(scope="module")
def arms():
    ms = models(np.random.default_rng(11))
    for m in ms:
        rne.compile(m, list(CALLS))
    return ms


def test_compiled_equals_the_numpy_path(arms, rng):
    """Every kind, one state, a few states and batches on one and on all cores."""
    for m in arms:
        for shape in ((), (4,), (40,), (3000,)):
            q, qd, x = rng.normal(size=(3,) + shape + (m.n,))
            for kind, call in CALLS.items():
                out = call(m, q, qd, x)
                ref = call(m, q, qd, x, kernel=False)
                assert out.shape == ref.shape and out.dtype == ref.dtype
                assert rel(out, ref) < (1e-12 if kind == "fd" else 1e-13), (m.name, kind, shape, rel(out, ref))
        assert cache.of(m).compiled("rnea") is not None


def test_compiled_is_the_python_float_kernel_but_for_its_sines(arms, rng):
    """The LLVM emission performs the Python-float kernel's operations in the same order: to the bit
    without joint-angle trigonometry (prismatic joints), to rounding with its own sines and cosines."""
    slider = rne.Model.from_mdh([rne.Link(joint="P", alpha=a, a=0.3, mass=2.0, com=(0.1, 0.2, 0.0),
                                          inertia=np.diag([0.1, 0.2, 0.25]), viscous=0.5)
                                 for a in (0.0, np.pi / 2, -np.pi / 2, 0.3)], gravity=(0.5, -3.0, -9.81))
    rne.compile(slider, ["rnea", "fd"])
    for m in (arms[2], slider):
        q, qd, x = rng.normal(size=(3, m.n))
        for kind, call in (("rnea", rne.rnea), ("fd", rne.forward_dynamics)):
            single = np.array(cache.of(m).get(kind).single(q.tolist(), qd.tolist(), x.tolist()))
            if m is slider:
                np.testing.assert_array_equal(call(m, q, qd, x), single)
            else:
                assert rel(call(m, q, qd, x), single) < 1e-14


def test_the_tiers_sines_and_cosines_are_within_two_ulp():
    """sincos: one reduction to |r| <= pi/4, Taylor polynomials, the quadrant; the library beyond 5e5 rad."""
    arm = rne.Model.from_mdh([rne.Link(mass=1.0, com=(1.0, 0, 0))], gravity=(0, -1.0, 0))   # g(q) = cos q
    rne.compile(arm, ["gravity"])
    x = np.concatenate([np.linspace(-7, 7, 4001), rng_angles(), [0.0, -0.0, np.pi / 4, 1e5, 4.9e5, 6e5, 1e12]])
    g = np.array([rne.gravity_torques(arm, [v])[0] for v in x])
    assert cache.of(arm).is_compiled("gravity")
    assert np.all(np.abs(g - np.cos(x)) <= 2 * np.spacing(np.maximum(np.abs(np.cos(x)), 2.0**-53)))


def rng_angles():
    rng = np.random.default_rng(3)
    return np.concatenate([rng.uniform(-100, 100, 2000), rng.uniform(-1e5, 1e5, 500)])


def test_every_kind_compiled_equals_the_reference(arms, rng):
    """rne.compile() builds every kind; derivatives, regressor, wrenches and kinematics equal the reference path."""
    tree = rne.Model.from_mdh(random_links(rng, 4, friction=True)).replace(parent=np.array([-1, 0, 0, 2]))
    for m in (arms[4], tree):                             # a chain with Coulomb friction, a tree: small, to compile
        assert set(rne.compile(m)) == set(rne.algorithms.KINDS)
        n = m.n
        for shape in ((), (40,)):
            q, qd, x = rng.normal(size=(3,) + shape + (n,))
            f_tool, f_ext = rng.normal(size=shape + (6,)), rng.normal(size=shape + (n, 6))
            tool = (0.05, -0.02, 0.1)
            calls = {
                "rnea_derivatives": lambda **kw: rne.rnea_derivatives(m, q, qd, x, **kw),
                "fd_derivatives": lambda **kw: rne.forward_dynamics_derivatives(m, q, qd, x, **kw),
                "regressor": lambda **kw: rne.regressor(m, q, qd, x, **kw),
                "rnea_f_tool_f_ext": lambda **kw: rne.rnea(m, q, qd, x, f_tool=f_tool, tool=tool, f_ext=f_ext, **kw),
                "fd_f_ext": lambda **kw: rne.forward_dynamics(m, q, qd, x, f_ext=f_ext, **kw),
                "fkine": lambda **kw: rne.fkine(m, q, **kw),
                "jacobian": lambda **kw: rne.jacobian(m, q, tool=tool, **kw),
            }
            for kind, call in calls.items():
                assert rel(call(), call(kernel=False)) < 1e-12, (m.name, kind, shape)
                assert cache.of(m).is_compiled(kind), kind


def test_float32_compiled(arms, rng):
    m = arms[2]
    rne.compile(m, ["rnea", "fd"], dtype=np.float32)
    q, qd, x = rng.normal(size=(3, 100, 6)).astype(np.float32)
    for kind in ("rnea", "fd"):
        out = CALLS[kind](m, q, qd, x)
        assert out.dtype == np.float32
        assert rel(out, CALLS[kind](m, q.astype(float), qd.astype(float), x.astype(float), kernel=False)) < 2e-4
    assert cache.of(m).compiled("fd", np.float32) is not None


def test_bad_input_gets_the_same_errors(arms):
    m = arms[0]
    for bad, match in (([0.0, np.nan, 0.0], "NaN or inf"), (np.zeros(2), r"shape \(\.\.\., 3\)"),
                       (np.array(["a", "b", "c"]), "real numeric")):
        for q in (bad, np.stack([bad, bad]) if not isinstance(bad, list) else [bad, bad]):
            with pytest.raises((ValueError, TypeError), match=match):
                rne.rnea(m, q, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(rne.rnea(m, [1, 2, 3], [0, 1, 0], [1, 1, 1]),
                               rne.rnea(m, np.array([1.0, 2, 3]), np.array([0.0, 1, 0]), np.ones(3), kernel=False),
                               rtol=1e-13)


def test_singular_mass_matrix_same_error():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    rne.compile(m, ["fd"])
    for arg in (np.zeros(2), np.zeros((5, 2)), np.zeros((4000, 2))):
        with pytest.raises(ValueError, match="mass matrix is singular"):
            rne.forward_dynamics(m, arg, arg, arg)


def test_threads_are_safe(arms, rng):
    m = arms[2]
    q, qd, x = rng.normal(size=(3, 3000, 6))
    ref = rne.forward_dynamics(m, q, qd, x, kernel=False)
    out, barrier = [None] * 6, threading.Barrier(6)

    def work(k):
        barrier.wait()
        out[k] = [rne.forward_dynamics(m, q, qd, x), rne.rnea(m, q[0], qd[0], x[0])]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out:
        assert rel(o[0], ref) < 1e-12
        np.testing.assert_array_equal(o[1], out[0][1])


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
    """Anything but aligned, contiguous float64 ndarrays of the kernel's sizes gives None (the checked path's)."""
    m = arms[2]
    n, run = m.n, cache.of(m).one_state("rnea")
    q, qd, x = rng.normal(size=(3, n))
    misaligned = np.frombuffer(b"\0" + q.tobytes(), offset=1)
    most = compiled_most(m, "rnea")
    batch = lambda k: rng.normal(size=(k, n))                                          # noqa: E731
    declined = {
        "no arrays": (), "two": (q, qd), "four": (q, qd, x, x), "a list": (list(q), qd, x),
        "float32": (q, qd, x.astype(np.float32)), "a short array": (q, qd, x[:-1]), "3-D": (q[None, None],) * 3,
        "a 0-D array": (np.float64(1.0), qd, x), "strided": (np.repeat(q, 2)[::2], qd, x),
        "Fortran order": (batch(4).T.copy().T, batch(4), batch(4)), "mismatched states": (batch(3), batch(4), batch(4)),
        "mixed dimensions": (batch(2), qd, x), "misaligned": (misaligned, qd, x), "a subclass": (q.view(_Sub), qd, x),
        "a NaN": (q, np.where(np.arange(n) == 2, np.nan, qd), x), "an inf in a later state":
            (batch(3), np.vstack([qd, qd, np.full(n, np.inf)]), batch(3)),
        "no states": (batch(0), batch(0), batch(0)), "too many states": (batch(most + 1),) * 3,
    }
    assert misaligned.ctypes.data % 8 and not misaligned.flags.aligned
    for what, arrays in declined.items():
        assert run(*arrays) is None, what
    np.testing.assert_array_equal(run(*(batch(most),) * 3).shape, (most, n))
    # and the public call takes the checked path for each: the same numbers, or the clear error
    for arrays in (declined["strided"], declined["misaligned"], declined["Fortran order"]):
        assert rel(rne.rnea(m, *arrays), rne.rnea(m, *(np.array(a) for a in arrays), kernel=False)) < 1e-13
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, *declined["a NaN"])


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


def test_compile_reports_and_refuses(arms):
    m = rne.models.two_link()
    report = rne.compile(m, "gravity")
    assert set(report) == {"gravity"} and report["gravity"]["seconds"] > 0
    with pytest.raises(ValueError, match="unknown kind"):
        rne.compile(m, ["nope"])
    with pytest.raises(TypeError, match="rne.Model"):
        rne.compile("two_link")
    with pytest.raises(ValueError, match="float64 or float32"):
        rne.compile(m, dtype=np.int32)


def test_the_one_state_path_is_promoted_when_it_pays(monkeypatch):
    """Ski rental: the Python-float kernel serves until its calls have cost about one compile."""
    from rne.codegen import policy

    m = rne.models.craig3().with_payload(0.0123)        # a model of this test's own: no kernel of it yet
    q = np.zeros(3)
    assert cache.of(m).compiled("gravity") is None
    monkeypatch.setattr(policy, "BACKEND", "auto")
    monkeypatch.setattr(cache, "PROMOTE_EVERY", 50)
    monkeypatch.setattr(policy, "COMPILE_BASE", 1e-5)           # 50 calls of 40 operations: 30 us
    monkeypatch.setattr(policy, "COMPILE_PER_OP", 0.0)
    monkeypatch.setattr(policy, "NUMBA_IMPORT", 0.0)
    for _ in range(49):
        rne.gravity_torques(m, q)
    assert cache.of(m).compiled("gravity") is None                # not yet
    for _ in range(60):
        rne.gravity_torques(m, q)
    assert cache.of(m).compiled("gravity") is not None            # promoted
    np.testing.assert_allclose(rne.gravity_torques(m, q), rne.gravity_torques(m, q, kernel=False), rtol=1e-13)


def test_a_promoted_kinematics_kernel_takes_over_the_one_state_calls(monkeypatch):
    """After `fkine`'s kernel is compiled by promotion, its one-state calls run it, not the checked path."""
    import rne.kinematics as kinematics
    from rne.codegen import policy

    m = rne.models.craig3().with_payload(0.0321)        # a model of this test's own
    q = np.zeros(3)
    monkeypatch.setattr(policy, "BACKEND", "auto")
    monkeypatch.setattr(cache, "PROMOTE_EVERY", 50)
    monkeypatch.setattr(policy, "COMPILE_BASE", 1e-5)
    monkeypatch.setattr(policy, "COMPILE_PER_OP", 0.0)
    monkeypatch.setattr(policy, "NUMBA_IMPORT", 0.0)
    for _ in range(60):
        rne.fkine(m, q)
    assert cache.of(m).is_compiled("fkine")
    checked, evaluate = [], kinematics._evaluate
    monkeypatch.setattr(kinematics, "_evaluate", lambda *a, **k: checked.append(1) or evaluate(*a, **k))
    T = [rne.fkine(m, q) for _ in range(20)]
    assert not checked                                  # the compiled one-state runner took every call
    np.testing.assert_allclose(T[-1], rne.fkine(m, q, kernel=False), rtol=0, atol=1e-14)


# ------------------------------------------------------------------ simulation
@pytest.mark.filterwarnings("ignore::rne.CoulombWarning")   # the Puma's friction, on both paths alike
@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_compiled_simulation_equals_the_pure_loop(method, monkeypatch):
    from rne.codegen import policy

    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    monkeypatch.setattr(policy, "BACKEND", "numba")
    tr = rne.simulate(m, q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    pure = rne.simulate(rne.models.puma560(), q0, qd0, 0.05, torque=np.arange(6.0), method=method)
    assert tr.nfev == pure.nfev and tr.q.shape == pure.q.shape
    for key in ("q", "qd", "qdd", "tau", "work_tau", "work_friction"):
        a, b = getattr(tr, key), getattr(pure, key)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), (method, key)
    assert cache.of(m).memo(("simulate", method, "constant"), dict)["step"] is not None


def test_ensembles_run_on_all_cores_identical_to_serial(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.random.default_rng(0).normal(0, 0.01, (12, 3))
    tau = np.array([20.0, 5.0, 1.0])
    tr = rne.simulate(m, q0, np.zeros(3), 0.2, torque=tau, every=0.05)
    assert tr.q.shape == (5, 12, 3)
    for j in (0, 5, 11):
        one = rne.simulate(m, q0[j], np.zeros(3), 0.2, torque=tau, every=0.05)
        np.testing.assert_array_equal(one.q, tr.q[:, j])
        np.testing.assert_array_equal(one.work_tau, tr.work_tau[:, j])


def test_numba_torque_callback_runs_compiled(monkeypatch):
    import numba

    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")

    @numba.njit
    def pd(t, q, qd):
        return -30.0 * q - 5.0 * qd + np.sin(t)

    m = rne.models.craig3()
    q0 = np.radians([30.0, 30.0, 10.0])
    fast = rne.simulate(m, q0, np.zeros(3), 0.1, torque=pd)
    slow = rne.simulate(m, q0, np.zeros(3), 0.1, torque=lambda t, q, qd: -30.0 * q - 5.0 * qd + np.sin(t))
    assert rel(fast.q, slow.q) < 1e-12 and rel(fast.tau, slow.tau) < 1e-12


def test_compiled_update_and_errors(monkeypatch):
    from rne.codegen import policy

    monkeypatch.setattr(policy, "BACKEND", "numba")
    m = rne.models.craig3()
    th, thd = rne.update(m, np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3), method="rk4")
    monkeypatch.setattr(policy, "BACKEND", "numpy")
    th2, thd2 = rne.update(rne.models.craig3(), np.zeros(3), 0.1, np.radians([30.0, 30.0, 10.0]), np.zeros(3),
                           method="rk4")
    assert rel(th, th2) < 1e-13 and rel(thd, thd2) < 1e-13
    monkeypatch.setattr(policy, "BACKEND", "numba")
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(singular, np.zeros(2), np.zeros(2), 0.01, method="rk4")
    stiff = rne.models.craig3(viscous=1e5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FloatingPointError, match="blew up"):
            rne.simulate(stiff, np.radians([30.0, 30.0, 10.0]), np.zeros(3), 0.5, dt=1e-2, method="euler")


# ------------------------------------------------------------------ the disk cache
def _run(code, cache_dir, env=None):
    full = {**os.environ, "RNE_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(ROOT)}
    full.pop("RNE_BACKEND", None)
    full.update(env or {})
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    return res.stdout


_COMPILE = """
    import numpy as np, rne
    m = rne.models.planar3()
    rne.compile(m, ["rnea"])
    print(rne.rnea(m, np.array([0.1, 0.2, 0.3]), np.ones(3), np.ones(3)).tolist())
"""

_NO_COMPILER = """
    import numpy as np, rne
    from rne.codegen import compiled
    def refuse(*a, **k):
        raise AssertionError("compiled again")
    compiled._emit_llvm = refuse                      # loading from the cache never generates code
    m = rne.models.planar3()
    r = rne.compile(m, ["rnea"])
    assert r["rnea"]["cached"]
    print(rne.rnea(m, np.array([0.1, 0.2, 0.3]), np.ones(3), np.ones(3)).tolist())
"""


def test_a_second_process_loads_without_compiling(tmp_path):
    first = _run(_COMPILE, tmp_path)
    assert _run(_NO_COMPILER, tmp_path) == first
    kernels = tmp_path / "kernels"
    assert stat.S_IMODE(os.stat(kernels).st_mode) == 0o700


_SIMULATE = """
    import numpy as np, rne
    from rne.codegen import cache
    m = rne.models.craig3().replace(gravity=(0.0, -9.79, 0.0))     # a step of this test's own
    tr = rne.simulate(m, np.radians([30.0, 30.0, 10.0]), np.zeros(3), 0.05, method="rk4")
    plan = cache.of(m).memo(("simulate", "rk4", "constant"), dict)
    print(plan["step"] is not None, tr.q[-1].tolist())
"""


def test_a_warm_cache_runs_a_short_simulation_compiled_at_once():
    """A 50 ms run never pays for a compile, but a step another process compiled is loaded at once."""
    session = os.environ["RNE_CACHE_DIR"]            # the loop module is compiled once per test session
    first = _run(_SIMULATE, session, {"RNE_BACKEND": "numba"}).split(" ", 1)
    again = _run(_SIMULATE, session).split(" ", 1)
    assert first[0] == "True" and again[0] == "True"
    np.testing.assert_allclose(eval(again[1]), eval(first[1]), rtol=0, atol=0)
    cold = _run(_SIMULATE.replace("-9.79", "-9.78"), session).split(" ", 1)
    assert cold[0] == "False"                          # not in the cache, too short to compile: the pure loop


def test_concurrent_processes_share_the_cache(tmp_path):
    full = {**os.environ, "RNE_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    full.pop("RNE_BACKEND", None)
    procs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(_COMPILE)], env=full, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    assert outs[0][0] == outs[1][0]
    assert _run(_NO_COMPILER, tmp_path) == outs[0][0]


def test_a_corrupted_entry_is_rebuilt(tmp_path):
    first = _run(_COMPILE, tmp_path)
    for p in (tmp_path / "kernels" / "__pycache__").glob("*.nb*"):
        p.write_bytes(b"garbage")
    for p in (tmp_path / "kernels").glob("k*.py"):
        p.write_text(p.read_text()[:40])                       # truncated
    assert _run(_COMPILE, tmp_path) == first
    assert _run(_NO_COMPILER, tmp_path) == first                # rebuilt, then trusted again


def test_a_cache_others_can_write_is_never_loaded(tmp_path):
    first = _run(_COMPILE, tmp_path)
    os.chmod(tmp_path / "kernels", 0o777)
    code = """
        import warnings, numpy as np, rne
        from rne.codegen import compiled
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            m = rne.models.planar3()
            r = rne.compile(m, ["rnea"])
        assert not r["rnea"]["cached"], r
        assert any(issubclass(x.category, compiled.CacheWarning) for x in w), [str(x.message) for x in w]
        print(rne.rnea(m, np.array([0.1, 0.2, 0.3]), np.ones(3), np.ones(3)).tolist())
    """
    assert _run(code, tmp_path) == first
    os.chmod(tmp_path / "kernels", 0o700)
    for p in (tmp_path / "kernels").glob("k*.py"):
        os.chmod(p, 0o666)                                     # a file others can write
    assert _run(code, tmp_path) == first


def test_numpy_backend_never_compiles(tmp_path):
    code = """
        import sys, numpy as np, rne
        m = rne.models.planar3()
        for _ in range(20000):
            rne.rnea(m, np.zeros(3), np.zeros(3), np.zeros(3))
        rne.simulate(m, np.zeros(3), np.zeros(3), 0.05)
        try:
            rne.compile(m)
        except RuntimeError as e:
            print("refused", "RNE_BACKEND" in str(e))
        print("numba" in sys.modules)
    """
    assert _run(code, tmp_path, {"RNE_BACKEND": "numpy"}).split() == ["refused", "True", "False"]
