"""rne.jit: a model's compiled kernels as numba functions, equal to the public functions, with a status.

Compiling costs a second or two per kernel on a cold cache (this session's
own), so the kernels of each model are built once per module (fixtures) and
shared by the tests.
"""

import logging
import warnings

import numpy as np
import pytest

numba = pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import random_links  # noqa: E402
from rne.codegen import cache, compiled  # noqa: E402

pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")

NAMES = ["rnea", "bias_torques", "gravity_torques", "forward_dynamics", "mass_matrix", "fkine", "jacobian"]


def _ur5():
    from rne.models import robots

    if "ur5" not in robots.available():
        pytest.skip("example-robot-data's UR5 is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.models.load("ur5")


def _tree():
    rng = np.random.default_rng(3)
    return rne.Model.from_mdh(random_links(rng, 5, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0]))


@pytest.fixture(scope="module")
def arms():
    """name -> (model, its rne.jit kernels): scenes, a URDF robot and a tree (one compile each, shared)."""
    out = {}
    for name, model in (("planar3", rne.models.planar3()), ("puma560", rne.models.puma560()), ("ur5", _ur5()),
                        ("tree", _tree())):
        out[name] = (model, rne.jit(model))
    return out


def public(model, name, *args, **kw):
    return {"rnea": rne.rnea, "bias_torques": rne.bias_torques, "gravity_torques": rne.gravity_torques,
            "forward_dynamics": rne.forward_dynamics, "mass_matrix": rne.mass_matrix, "fkine": rne.fkine,
            "jacobian": rne.jacobian}[name](model, *args, **kw)


def inputs(kernel, rng):
    n = kernel.n
    return [rng.uniform(-1.5, 1.5, n) for _ in kernel.inputs]


# ------------------------------------------------------------------ equal to the public functions
@pytest.mark.parametrize("arm", ["planar3", "puma560", "ur5", "tree"])
def test_kernels_equal_the_public_functions(arms, arm):
    model, k = arms[arm]
    rng = np.random.default_rng(0)
    for name in NAMES:
        kernel = getattr(k, name)
        for _ in range(5):
            args = inputs(kernel, rng)
            out = np.full(kernel.shape, np.nan)
            assert kernel(*args, out) is True
            want = public(model, name, *args, kernel=False)           # the reference path: the algorithm itself
            assert out.shape == want.shape
            np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(want).max()),
                                       err_msg=f"{arm} {name}")


def test_fkine_and_jacobian_bound_to_a_link_tool_and_frame(arms):
    model, _ = arms["ur5"]
    tool = np.array([0.02, -0.01, 0.15])
    k = rne.jit(model, link=3, tool=tool, frame="tool", kinds=["fkine", "jacobian"])
    q = np.random.default_rng(1).uniform(-2, 2, model.n)
    T, J = np.empty((4, 4)), np.empty((6, model.n))
    assert k.fkine(q, T) and k.jacobian(q, J)
    np.testing.assert_allclose(T, rne.fkine(model, q, link=3, tool=tool, kernel=False), atol=1e-13)
    np.testing.assert_allclose(J, rne.jacobian(model, q, link=3, frame="tool", tool=tool, kernel=False), atol=1e-13)
    assert k.link == 3 and k.frame == "tool"
    # the dynamics kernels are the model's, shared with the unbound kernels
    assert k.rnea.raw is rne.jit(model).rnea.raw


def test_a_named_frame():
    from rne.models import robots

    if "panda" not in robots.available():
        pytest.skip("example-robot-data's Panda is not installed")
    model = rne.models.load("panda")
    k = rne.jit(model, link="panda_hand_tcp", kinds=["fkine"])
    q = np.random.default_rng(2).uniform(-1, 1, model.n)
    T = np.empty((4, 4))
    assert k.fkine(q, T)
    np.testing.assert_allclose(T, rne.fkine(model, q, link="panda_hand_tcp", kernel=False), atol=1e-13)


# ------------------------------------------------------------------ inside numba code
def test_the_documented_patterns_inside_njit(arms):
    model, k = arms["puma560"]
    rnea, mass = k.rnea, k.mass_matrix                  # global variables of the compiled functions below

    @numba.njit
    def by_global(q, qd, qdd):
        tau, M = np.empty(q.shape[0]), np.empty((q.shape[0], q.shape[0]))
        ok = rnea(q, qd, qdd, tau) and mass(q, M)
        return ok, tau, M

    def closure(kernel):
        @numba.njit
        def run(q, qd, qdd):
            tau = np.empty(q.shape[0])
            return kernel(q, qd, qdd, tau), tau
        return run

    @numba.njit
    def by_argument(kernel, q, qd, qdd):
        tau = np.empty(q.shape[0])
        return kernel(q, qd, qdd, tau), tau

    q, qd, qdd = (np.random.default_rng(4).uniform(-1, 1, 6) for _ in range(3))
    want = rne.rnea(model, q, qd, qdd, kernel=False)
    ok, tau, M = by_global(q, qd, qdd)
    assert ok
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(M, rne.mass_matrix(model, q, kernel=False), rtol=1e-12, atol=1e-12)
    for ok, tau in (closure(k.rnea)(q, qd, qdd), by_argument(k.rnea, q, qd, qdd), by_argument(k.rnea.raw, q, qd, qdd)):
        assert ok
        np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
    # strided inputs (any layout) are taken inside numba code
    Q = np.stack([q, qd, qdd], axis=1)

    @numba.njit
    def strided(Q):
        tau = np.empty(Q.shape[0])
        return rnea(Q[:, 0], Q[:, 1], Q[:, 2], tau), tau
    ok, tau = strided(Q)
    assert ok
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)


def test_the_status_inside_njit(arms):
    model, k = arms["planar3"]
    rnea, mass, fd = k.rnea, k.mass_matrix, k.forward_dynamics

    @numba.njit
    def statuses(q, qd, qdd):
        n = q.shape[0]
        bad = q.copy()
        bad[0] = np.nan
        return (rnea(q, qd, qdd, np.empty(n)), rnea(bad, qd, qdd, np.empty(n)),
                rnea(q, qd, qdd, np.empty(n + 1)),       # a wrong size: False, not a crash
                mass(q, np.empty((n, n))), mass(q, np.empty((n, n + 1))), fd(q, qd, qd * np.inf, np.empty(n)))

    z = np.zeros(3)
    assert statuses(z + 0.3, z, z) == (True, False, False, True, False, False)


def test_wrong_types_inside_njit_fail_when_numba_compiles(arms):
    _, k = arms["planar3"]
    rnea = k.rnea

    @numba.njit
    def in_float32(q):
        return rnea(q, q, q, np.empty(3, np.float32))

    with pytest.raises(numba.core.errors.TypingError):
        in_float32(np.zeros(3))


# ------------------------------------------------------------------ the status from Python
def test_non_finite_input_returns_false(arms):
    model, k = arms["puma560"]
    for name in NAMES:
        kernel = getattr(k, name)
        for bad in (np.nan, np.inf, -np.inf):
            args = inputs(kernel, np.random.default_rng(5))
            args[-1][2] = bad
            assert kernel(*args, np.empty(kernel.shape)) is False, (name, bad)
        with pytest.raises(ValueError, match="NaN or inf"):      # where the public function raises
            public(model, name, *args)


def test_a_vanishing_pivot_returns_false():
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    k = rne.jit(singular, kinds=["forward_dynamics", "mass_matrix"])
    z = np.zeros(2)
    assert k.forward_dynamics(z, z, z, np.empty(2)) is False
    M = np.empty((2, 2))
    assert k.mass_matrix(z, M) is True and np.linalg.matrix_rank(M) < 2
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.forward_dynamics(singular, z, z, z)
    fd = k.forward_dynamics

    @numba.njit
    def inside(q):
        return fd(q, q, q, np.empty(2))
    assert inside(z) is False


def test_an_overflowing_result_returns_false(arms):
    model, k = arms["planar3"]
    qd = np.full(3, 1e200)                                   # velocities enter squared: inf
    assert k.rnea(np.zeros(3), qd, np.zeros(3), np.empty(3)) is False
    assert k.bias_torques(np.zeros(3), qd, np.empty(3)) is False


# ------------------------------------------------------------------ bad arguments from Python
def _error(fn, *args):
    with pytest.raises((TypeError, ValueError)) as info:
        fn(*args)
    return info.type, str(info.value)


@pytest.mark.parametrize("bad", ["short", "batch", "complex", "strings", "none", "bool"])
def test_python_calls_get_the_public_functions_errors(arms, bad):
    model, k = arms["puma560"]
    q = np.full(6, 0.1)
    value = {"short": np.zeros(5), "batch": np.zeros((4, 6)), "complex": q.astype(complex),
             "strings": ["a"] * 6, "none": None, "bool": np.zeros(6, bool)}[bad]
    kind, message = _error(k.rnea, value, q, q, np.empty(6))
    if bad == "batch":                                       # the public functions take batches, a kernel one state
        assert kind is ValueError and "one state" in message and "(4, 6)" in message
        return
    public_kind, public_message = _error(rne.rnea, model, value, q, q)

    def gist(text):                                          # one state (6,) where the public function says (..., 6)
        return text.replace("(..., 6)", "(6,)").split(" for ")[0].split(", got")[0]
    assert kind is public_kind
    assert gist(message) == gist(public_message)


def test_python_calls_check_out(arms):
    _, k = arms["puma560"]
    q = np.full(6, 0.1)
    with pytest.raises(TypeError, match="out must be a float64 NumPy array"):
        k.rnea(q, q, q, [0.0] * 6)
    with pytest.raises(TypeError, match="float64"):
        k.rnea(q, q, q, np.empty(6, np.float32))
    with pytest.raises(ValueError, match=r"out must have shape \(6,\)"):
        k.rnea(q, q, q, np.empty(7))
    with pytest.raises(ValueError, match=r"out must have shape \(6, 6\)"):
        k.mass_matrix(q, np.empty(36))
    with pytest.raises(ValueError, match="C-contiguous"):
        k.mass_matrix(q, np.empty((6, 6)).T)
    frozen = np.empty(6)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        k.rnea(q, q, q, frozen)
    with pytest.raises(TypeError, match="takes 4 arguments"):
        k.rnea(q, q, np.empty(6))


def test_python_calls_convert_like_the_public_functions(arms):
    model, k = arms["puma560"]
    q = [0.1, -0.2, 0.3, 0.0, 0.5, 1]                      # a list with an int, float32, int arrays
    out = np.empty(6)
    assert k.rnea(q, np.zeros(6, np.float32), np.arange(6), out)
    np.testing.assert_allclose(out, rne.rnea(model, np.array(q, float), np.zeros(6), np.arange(6.0), kernel=False),
                               rtol=1e-12, atol=1e-12)
    out2 = np.empty(6)
    assert k.rnea(q=np.array(q, float), qd=np.zeros(6), qdd=np.arange(6.0), out=out2)
    np.testing.assert_array_equal(out, out2)


# ------------------------------------------------------------------ the object
def test_jit_is_one_object_per_model_and_compiles_on_demand():
    model = rne.models.craig3()
    k = rne.jit(model, kinds=["gravity_torques"])
    assert rne.jit(model, kinds=[]) is k
    assert "gravity_torques" in repr(k) and "rnea" not in repr(k)
    out = np.empty(3)
    assert k.bias_torques(np.zeros(3), np.zeros(3), out)          # compiled on first access
    np.testing.assert_allclose(out, rne.gravity_torques(model, np.zeros(3)), atol=1e-12)
    with pytest.raises(ValueError, match="unknown kernel"):
        rne.jit(model, kinds=["coriolis"])
    with pytest.raises(AttributeError, match="its kernels are"):
        _ = k.coriolis_matrix
    with pytest.raises(ValueError):
        rne.jit(model, link="no such link")
    with pytest.raises(TypeError, match="rne.Model"):
        rne.jit("craig3")


def test_needs_numba_and_the_tier(monkeypatch):
    monkeypatch.setattr(compiled, "available", lambda: False)
    with pytest.raises(ImportError, match=r"rne\[fast\]"):
        rne.jit(rne.models.craig3())
    monkeypatch.undo()
    monkeypatch.setattr(cache, "TIER", False)
    with pytest.raises(RuntimeError, match="RNE_BACKEND=numpy"):
        rne.jit(rne.models.craig3())


def test_a_long_compile_is_announced_once(caplog):
    model = rne.models.craig3().replace(gravity=(0.0, 0.0, -9.80665 + 1e-3 * np.random.default_rng().random()))
    with caplog.at_level(logging.DEBUG, logger="rne"):
        rne.jit(model, kinds=["rnea"])                           # a model no cache has: compiled
    before = [r for r in caplog.records if r.name == "rne" and "compiling" in r.getMessage()]
    assert len(before) == 1 and before[0].levelno == logging.INFO    # announced: the estimate is over a second
    assert all(word in before[0].getMessage() for word in ("rnea", "craig3", "about", "kernels"))
    # its time reported after (at INFO if it took a second or more, else at DEBUG: the machine decides)
    assert any("ready in" in r.getMessage() for r in caplog.records if r.name == "rne")
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="rne"):
        rne.jit(model, kinds=["rnea"])
    assert not [r for r in caplog.records if r.name == "rne"]


# ------------------------------------------------------------------ controllers in simulate
def test_a_numba_controller_calling_k_rnea_runs_the_compiled_loop_at_once(monkeypatch, caplog):
    import rne.simulation.run as run

    monkeypatch.setattr(run, "pays", lambda *a: False)                 # the policy would not compile
    model = rne.models.craig3(viscous=2.0)
    k = rne.jit(model, kinds=["rnea"])
    rnea = k.rnea
    Kp, Kd = 100.0, 20.0

    @numba.njit
    def computed_torque(t, q, qd):
        e, ed = np.sin(t) - q, np.cos(t) - qd
        tau = np.empty(q.shape[0])
        rnea(q, qd, -np.sin(t) + Kp * e + Kd * ed, tau)
        return tau

    def in_python(t, q, qd):
        e, ed = np.sin(t) - q, np.cos(t) - qd
        return rne.rnea(model, q, qd, -np.sin(t) + Kp * e + Kd * ed)

    q0 = np.radians([30.0, 30.0, 10.0])
    with caplog.at_level(logging.DEBUG, logger="rne"):
        fast = rne.simulate(model, q0, np.zeros(3), 0.2, torque=computed_torque)
    assert cache.of(model).memo(("simulate", "rk4", "callback"), dict)["step"] is not None
    assert any("rk4 simulation step" in r.getMessage() and "ready in" in r.getMessage() for r in caplog.records)
    assert any("torque callback" in r.getMessage() for r in caplog.records)
    slow = rne.simulate(rne.models.craig3(viscous=2.0), q0, np.zeros(3), 0.2, torque=in_python)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fast.tau, slow.tau, rtol=1e-10, atol=1e-9)
    # computed torque cancels the dynamics: e'' + Kd e' + Kp e = 0, critically damped at 10 rad/s
    e0, ed0, t = -q0, np.ones(3), fast.t[:, None]
    exact = (e0 + (ed0 + 10.0 * e0) * t) * np.exp(-10.0 * t)
    np.testing.assert_allclose(np.sin(fast.t)[:, None] - fast.q, exact, atol=1e-8)


@pytest.mark.slow
def test_bench_controllers_check(tmp_path):
    """benchmarks/bench_controllers.py --check: seconds of work, the report written, its figures finite."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    pytest.importorskip("pinocchio")
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_controllers.py"), "--check", "--out",
                          str(tmp_path)], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    text = (tmp_path / "controllers.md").read_text()
    assert "CPU:" in text and "numba" in text
    rows = ("numba controller on rne.jit", "Python controller on rne's public functions", "Python loop on Pinocchio")
    for row in rows:
        assert text.count(row) == 2, row
