"""Exact derivatives of the dynamics (rne.derivatives, rne.linearize) against Pinocchio and differences."""

import cmath
import warnings

import numpy as np
import pytest

import rne
from conftest import (away_from_rest, central, derivative_arms as arms, derivative_tree as tree, random_links,
                      rel_err)
from rne.algorithms import KINDS
from rne.codegen import cache
from rne.codegen.kernels import LOOP
from rne.models import robots
from rne.numbers import Numbers

needs_data = pytest.mark.skipif(not robots.available(), reason="example-robot-data is not installed")


# ------------------------------------------------------------------ against Pinocchio
def pinocchio_derivatives(pm, q, qd, x):
    import pinocchio as pin

    d = pm.createData()
    pq = rne.urdf.pinocchio_configuration(pm, q)
    rnea = [a.copy() for a in pin.computeRNEADerivatives(pm, d, pq, qd, x)[:2]]
    aba = [a.copy() for a in pin.computeABADerivatives(pm, d, pq, qd, x)]
    return rnea, aba


def check_against_pinocchio(model, pm, rng, kernel, tol=1e-10, states=2):
    for _ in range(states):
        q, qd, x = rng.normal(size=(3, model.n))
        rnea, aba = pinocchio_derivatives(pm, q, qd, x)
        ours = rne.rnea_derivatives(model, q, qd, x, kernel=kernel)
        for name, a, b in zip(("dtau_dq", "dtau_dqd"), ours, rnea):
            assert rel_err(a, b) < tol, (model.name, name, rel_err(a, b))
        ours = rne.forward_dynamics_derivatives(model, q, qd, x, kernel=kernel)
        for name, a, b in zip(("dqdd_dq", "dqdd_dqd", "dqdd_dtau"), ours, aba):
            assert rel_err(a, b) < tol, (model.name, name, rel_err(a, b))


def test_puma560_against_pinocchio(rng):
    """Puma 560 (armature, no friction: Pinocchio has none) through to_pinocchio."""
    pytest.importorskip("pinocchio")
    m = rne.models.puma560(friction=False)
    for kernel in (None, False):
        check_against_pinocchio(m, rne.urdf.to_pinocchio(m), rng, kernel)


def test_random_tree_and_chain_against_pinocchio(rng):
    pytest.importorskip("pinocchio")
    for name, m in arms(friction=False).items():
        if name != "puma560":
            check_against_pinocchio(m, rne.urdf.to_pinocchio(m), rng, None)


@needs_data
@pytest.mark.parametrize("name, kernel", [("ur5", None), ("panda", None), ("baxter", False), ("talos", False),
                                          ("tiago", False)])
def test_robots_against_pinocchio(rng, name, kernel):
    """ur5; panda and baxter (prismatic fingers, baxter a tree); talos (a humanoid tree); tiago (prismatic torso)."""
    pin = pytest.importorskip("pinocchio")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = rne.models.load(name)
        pm = pin.buildModelFromUrdf(str(robots.urdf_path(name)))
    model = model.replace(viscous=np.zeros(model.n), coulomb=np.zeros((model.n, 2)))     # Pinocchio applies none
    assert name not in ("panda", "baxter", "tiago") or model.prismatic.any()
    check_against_pinocchio(model, pm, rng, kernel, states=1 if kernel is False else 2)


# ------------------------------------------------------------------ against differences, with friction
def test_rnea_derivatives_equal_central_differences_with_friction(rng):
    for name, m in arms().items():
        q, qd, qdd = away_from_rest(rng, m.n)
        dq, dqd = rne.rnea_derivatives(m, q, qd, qdd)
        assert rel_err(dq, central(lambda x: rne.rnea(m, x, qd, qdd), q)) < 1e-8, name
        assert rel_err(dqd, central(lambda x: rne.rnea(m, q, x, qdd), qd)) < 1e-8, name


def test_forward_dynamics_derivatives_equal_central_differences_with_friction(rng):
    for name, m in arms().items():
        q, qd, tau = away_from_rest(rng, m.n)
        dq, dqd, du = rne.forward_dynamics_derivatives(m, q, qd, tau)
        assert rel_err(dq, central(lambda x: rne.forward_dynamics(m, x, qd, tau), q)) < 1e-7, name
        assert rel_err(dqd, central(lambda x: rne.forward_dynamics(m, q, x, tau), qd)) < 1e-7, name
        assert rel_err(du, np.linalg.inv(rne.mass_matrix(m, q))) < 1e-12, name


class ComplexNumbers(Numbers):
    """Complex scalars for the complex-step derivative: f(x + i h).imag / h = f'(x) + O(h^2), no cancellation."""

    name = "complex"
    cos, sin = staticmethod(cmath.cos), staticmethod(cmath.sin)

    def positive(self, x):
        return 1.0 if x.real > 0 else 0.0

    def negative(self, x):
        return 1.0 if x.real < 0 else 0.0

    def pivot(self, d, tol):
        assert d.real > tol.real
        return d

    def absmax(self, xs):
        return max(abs(complex(x).real) for x in xs)


def complex_step(kind, m, args, wrt, h=1e-30):
    """d kind / d args[wrt] by the complex step, through the algorithm itself (friction included)."""
    spec, c = KINDS[kind], m.constants
    cols = []
    for e in np.eye(m.n):
        z = [list(map(complex, a)) for a in args]
        z[wrt] = [complex(x, h * ej) for x, ej in zip(args[wrt], e)]
        cols.append(np.imag(spec.fn(c, ComplexNumbers(), c.gravity, *z, eps=np.finfo(float).eps)) / h)
    return np.array(cols).T


def test_derivatives_equal_the_complex_step_with_friction(rng):
    """Exact to rounding (the complex step has no cancellation): viscous and Coulomb friction, armature, trees."""
    for name, m in arms().items():
        q, qd, x = away_from_rest(rng, m.n)
        for k, exact in enumerate(rne.rnea_derivatives(m, q, qd, x)):
            assert rel_err(exact, complex_step("rnea", m, (q, qd, x), k)) < 1e-13, (name, k)
        for k, exact in enumerate(rne.forward_dynamics_derivatives(m, q, qd, x)):
            assert rel_err(exact, complex_step("fd", m, (q, qd, x), k)) < 1e-12, (name, k)


def test_identities(rng):
    """dtau/dqd = 2 C-like terms vanish at rest: at qd = 0, dtau/dqd is the viscous friction alone;
    gravity only enters dtau/dq; M dqdd/dq = -dtau/dq at the forward-dynamics acceleration."""
    for name, m in arms().items():
        q, qd, tau = away_from_rest(rng, m.n)
        _, dqd = rne.rnea_derivatives(m, q, np.zeros(m.n), tau)
        np.testing.assert_allclose(dqd, np.diag(m.viscous), atol=1e-14)          # Coulomb: zero at qd = 0
        dq0, _ = rne.rnea_derivatives(m.replace(gravity=(0, 0, 0)), q, np.zeros(m.n), np.zeros(m.n), kernel=False)
        assert np.abs(dq0).max() == 0.0, name                                      # no gravity, at rest: nothing
        qdd = rne.forward_dynamics(m, q, qd, tau)
        dq, dqd = rne.rnea_derivatives(m, q, qd, qdd)
        M = rne.mass_matrix(m, q)
        fq, fqd, _ = rne.forward_dynamics_derivatives(m, q, qd, tau)
        assert rel_err(M @ fq, -dq) < 1e-12 and rel_err(M @ fqd, -dqd) < 1e-12, name


def test_coulomb_friction_has_derivative_zero():
    m = rne.models.puma560()
    q = rne.models.puma560.qn
    qd = np.array([0.5, -0.3, 0.0, 1.0, 0.0, -2.0])                 # two joints exactly at rest
    frictionless = m.replace(coulomb=np.zeros((6, 2)))
    for a, b in zip(rne.rnea_derivatives(m, q, qd, qd), rne.rnea_derivatives(frictionless, q, qd, qd)):
        np.testing.assert_array_equal(a, b)


def test_explicit_gravity(rng):
    m = arms()["chain"]
    q, qd, x = away_from_rest(rng, m.n)
    g = np.array([1.0, -2.0, 3.0])
    other = m.replace(gravity=g)
    for f in (rne.rnea_derivatives, rne.forward_dynamics_derivatives):
        ref = f(other, q, qd, x, kernel=False)
        for kernel in (None, True, False):
            for a, b in zip(f(m, q, qd, x, gravity=g, kernel=kernel), ref):
                assert rel_err(a, b) < 1e-13, (f.__name__, kernel)


# ------------------------------------------------------------------ paths, batches, dtypes
@pytest.mark.parametrize("f", [rne.rnea_derivatives, rne.forward_dynamics_derivatives])
def test_kernel_equals_reference_and_batch_equals_loop(rng, f):
    for name, m in arms().items():
        for shape in ((), (3,), (2, 3), (LOOP + 6,)):
            q, qd, x = away_from_rest(rng, m.n, shape)
            outs = [f(m, q, qd, x, kernel=k) for k in (False, True, None)]
            for ref, fast, auto in zip(*outs):
                assert ref.shape == fast.shape == auto.shape == shape + (m.n, m.n), (name, shape)
                assert rel_err(fast, ref) < 1e-12 and rel_err(auto, ref) < 1e-12, (name, shape)
        q, qd, x = away_from_rest(rng, m.n, (2, 3))
        batch = f(m, q, qd, x)
        for i in range(2):
            for j in range(3):
                for a, b in zip(batch, f(m, q[i, j], qd[i, j], x[i, j])):
                    assert rel_err(a[i, j], b) < 1e-13, name


def test_broadcasting_and_float32(rng):
    m = rne.models.craig3(viscous=0.5)
    q = rng.normal(size=(4, 3))
    dq, dqd = rne.rnea_derivatives(m, q, [0.1, 0.2, 0.3], np.zeros(3))
    assert dq.shape == dqd.shape == (4, 3, 3)
    out32 = rne.forward_dynamics_derivatives(m, q.astype(np.float32), np.ones(3, np.float32), np.ones(3, np.float32))
    out64 = rne.forward_dynamics_derivatives(m, q, np.ones(3), np.ones(3))
    for a, b in zip(out32, out64):
        assert a.dtype == np.float32 and rel_err(a, b) < 1e-4


def test_kernels_fold_structural_zeros(rng):
    """On a tree, tau_i does not depend on the joints of another branch: those entries are folded constants."""
    m = tree(rng)
    kern = cache.of(m).get("rnea_derivatives")
    n = m.n
    related = {(i, j) for i in range(n) for j in range(n) if i in m.ancestors(j) or j in m.ancestors(i) or i == j}
    for b in range(2):
        for i in range(n):
            for j in range(n):
                out = kern.outputs[b * n * n + i * n + j]
                if (i, j) not in related:
                    assert out == 0.0 and not hasattr(out, "graph"), (b, i, j)
    assert kern.ops < 12 * cache.of(m).get("rnea").ops


def test_singular_mass_matrix_is_the_clear_error():
    massless = rne.Model.from_mdh([rne.Link(mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    for kernel in (None, True, False):
        with pytest.raises(ValueError, match="singular"):
            rne.forward_dynamics_derivatives(massless, [0, 0], [0, 0], [1, 1], kernel=kernel)
        with pytest.raises(ValueError, match="singular"):
            rne.forward_dynamics_derivatives(massless, np.zeros((30, 2)), np.zeros(2), np.ones(2), kernel=kernel)


@pytest.mark.parametrize("call, error, match", [
    (lambda m: rne.rnea_derivatives(m, [0, 0], [0, 0, 0], [0, 0, 0]), ValueError, r"q must have shape \(\.\.\., 3\)"),
    (lambda m: rne.rnea_derivatives(m, [0, 0, 0], [0, np.nan, 0], [0, 0, 0]), ValueError, "qd contains NaN"),
    (lambda m: rne.rnea_derivatives(m, [0, 0, 0], [0, 0, 0], ["a", "b", "c"]), TypeError, "qdd must be a real"),
    (lambda m: rne.rnea_derivatives(m, np.zeros((2, 3)), np.zeros((4, 3)), [0, 0, 0]), ValueError, "broadcast"),
    (lambda m: rne.rnea_derivatives(m, [0, 0, 0], [0, 0, 0], [0, 0, 0], gravity=(0, 9.8)), ValueError,
     "gravity must be a 3-vector"),
    (lambda m: rne.forward_dynamics_derivatives(m, [0, 0, 0], [0, 0, 0], [0, 0, np.inf]), ValueError, "tau contains"),
    (lambda m: rne.forward_dynamics_derivatives(m, [0, 0, 0], [0, 0, 0], None), TypeError, "tau must be an array"),
    (lambda m: rne.rnea_derivatives("craig3", [0, 0, 0], [0, 0, 0], [0, 0, 0]), TypeError, "rne.Model"),
    (lambda m: rne.linearize(m, [0, 0, 0], [0, 0, 0], [0, 0]), ValueError, r"tau must have shape \(\.\.\., 3\)"),
    (lambda m: rne.linearize(m, [0, 0, 0], [0, 0, 0], [0, 0, 0], dt=-1.0), ValueError, "dt must be finite and > 0"),
    (lambda m: rne.linearize(m, [0, 0, 0], [0, 0, 0], [0, 0, 0], dt=0.01, method="implicit_damping"), ValueError,
     "method must be one of"),
    (lambda m: rne.linearize(m, [0, 0, 0], [0, 0, 0], [0, 0, 0], method="RK45"), ValueError, "method must be one of"),
])
def test_bad_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call(rne.models.craig3())


def test_large_models_take_the_reference_path_of_the_derivatives(rng):
    """Derivative kernels grow with pairs x joints: beyond MAX_PAIRS_DIRECTIONS none is generated unasked."""
    from rne.codegen import policy

    m = rne.Model.from_dh(random_links(rng, 25))                  # 325 pairs x 25 joints
    store = cache.of(m)
    assert store.pairs * m.n > policy.MAX_PAIRS_DIRECTIONS and store.pairs <= policy.MAX_PAIRS
    assert store.takes_kernel(None, "rnea") and not store.takes_kernel(None, "rnea_derivatives")
    q, qd, x = away_from_rest(rng, m.n)
    dq, _ = rne.rnea_derivatives(m, q, qd, x)
    assert not any(key[0].endswith("derivatives") and held.kernel is not None for key, held in store.slots())
    assert rel_err(dq, central(lambda y: rne.rnea(m, y, qd, x), q)) < 1e-7


def test_numba_target_of_the_derivative_kinds(rng):
    """The compiled tier's body of each derivative kind, run as plain Python: the same numbers, the pivot kept."""
    import math

    m = arms()["tree"]
    q, qd, x = away_from_rest(rng, m.n)
    for kind, f in (("rnea_derivatives", rne.rnea_derivatives), ("fd_derivatives", rne.forward_dynamics_derivatives)):
        ns = {"cos": math.cos, "sin": math.sin}
        exec(cache.of(m).get(kind).source("numba"), ns)
        out = np.empty(len(f(m, q, qd, x)) * m.n * m.n)
        assert ns["kernel"](q, qd, x, out) is True
        assert rel_err(out, np.concatenate([a.ravel() for a in f(m, q, qd, x, kernel=False)])) < 1e-13, kind
    massless = rne.Model.from_mdh([rne.Link(mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    ns = {"cos": math.cos, "sin": math.sin}
    exec(cache.of(massless).get("fd_derivatives").source("numba"), ns)
    assert ns["kernel"](np.zeros(2), np.zeros(2), np.ones(2), np.empty(12)) is False
