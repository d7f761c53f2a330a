"""The kernels' compiled tier (rne.codegen.compiled): equal to the NumPy path, promoted when it pays, a safe cache.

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
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import CALLS, every_kind_tree, rel_err as rel  # noqa: E402
from rne.codegen import cache  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")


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
    """sincos: one reduction to |r| <= pi/4, two polynomials, the quadrant; the library beyond 5e5 rad."""
    arm = rne.Model.from_mdh([rne.Link(mass=1.0, com=(1.0, 0, 0))], gravity=(0, -1.0, 0))   # g(q) = cos q
    rne.compile(arm, ["gravity"])
    x = np.concatenate([np.linspace(-7, 7, 4001), rng_angles(), [0.0, -0.0, np.pi / 4, 1e5, 4.9e5, 6e5, 1e12]])
    g = np.array([rne.gravity_torques(arm, [v])[0] for v in x])
    assert cache.of(arm).is_compiled("gravity")
    assert np.all(np.abs(g - np.cos(x)) <= 2 * np.spacing(np.maximum(np.abs(np.cos(x)), 2.0**-53)))


def test_the_sine_and_cosine_polynomials_are_fitted_anew_and_within_a_quarter_ulp():
    """`SINE_F64` / `COSINE_F64` are the Chebyshev fits their comment names, and their errors on |r| <= pi/4,
    measured at 50 digits with the double coefficients, stay below 3e-17 (sine, relative) and 1e-18 (cosine)."""
    mp = pytest.importorskip("mpmath")
    from rne.codegen import llvm

    mp.mp.dps = 50
    top = (mp.pi / 4) ** 2
    fits = {"sin": lambda z: (mp.sin(mp.sqrt(z)) - mp.sqrt(z)) / mp.sqrt(z) ** 3 if z else mp.mpf(-1) / 6,
            "cos": lambda z: (mp.cos(mp.sqrt(z)) - 1 + z / 2) / z**2 if z else mp.mpf(1) / 24}
    for name, coefficients in (("sin", llvm.SINE_F64), ("cos", llvm.COSINE_F64)):
        poly = mp.chebyfit(fits[name], [0, top], 6)
        assert [float(c) for c in reversed(poly)] == coefficients, name
    worst = {"sin": 0.0, "cos": 0.0}
    for r in mp.linspace(mp.mpf(2) ** -20, mp.pi / 4, 2001):
        z = r * r
        s = r + r**3 * mp.polyval([mp.mpf(c) for c in reversed(llvm.SINE_F64)], z)
        c = 1 - z / 2 + z**2 * mp.polyval([mp.mpf(c) for c in reversed(llvm.COSINE_F64)], z)
        worst["sin"] = max(worst["sin"], float(abs(s - mp.sin(r)) / mp.sin(r)))
        worst["cos"] = max(worst["cos"], float(abs(c - mp.cos(r))))
    assert worst["sin"] < 3e-17 and worst["cos"] < 1e-18, worst


def rng_angles():
    rng = np.random.default_rng(3)
    return np.concatenate([rng.uniform(-100, 100, 2000), rng.uniform(-1e5, 1e5, 500)])


def test_every_kind_compiled_equals_the_reference(arms, rng):
    """rne.compile() builds every kind; derivatives, regressor, wrenches and kinematics equal the reference path."""
    tree = every_kind_tree()                            # twenty kernels to compile, shared with the names' test
    assert tree.coulomb.any() and tree.viscous.any() and list(tree.parent) == [-1, 0, 0, 2]
    for m in (tree,):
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
    from rne import engine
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
    checked, evaluate = [], engine.evaluate
    monkeypatch.setattr(engine, "evaluate", lambda *a, **k: checked.append(1) or evaluate(*a, **k))
    T = [rne.fkine(m, q) for _ in range(20)]
    assert not checked                                  # the compiled one-state runner took every call
    np.testing.assert_allclose(T[-1], rne.fkine(m, q, kernel=False), rtol=0, atol=1e-14)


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
    from rne.codegen import llvm
    def refuse(*a, **k):
        raise AssertionError("compiled again")
    llvm._emit_llvm = refuse                          # loading from the cache never generates code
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
