"""Shared test helpers: random arms and small reference computations."""

from __future__ import annotations

import functools
import os
import tempfile

# compiled kernels go to a cache of this test session's own: tests neither use nor fill the user's.  The
# session's worker processes (pytest -n) inherit the directory the first process made, so they share it.
if "RNE_TEST_CACHE_DIR" not in os.environ:
    os.environ["RNE_TEST_CACHE_DIR"] = tempfile.mkdtemp(prefix="rne-test-cache-")
os.environ["RNE_CACHE_DIR"] = os.environ["RNE_TEST_CACHE_DIR"]
# a test process compiles hundreds of distinct models on purpose; the default bound on the modules one
# process loads (RNE_MAX_MODULES, 256) is for a user's process, and tests/codegen/test_policy.py checks it
os.environ["RNE_MAX_MODULES"] = "100000"

import numpy as np
import pytest

import rne


def random_inertia(rng, scale=1.0):
    """A random physical rotational inertia: R diag(moments) R^T, triangle inequality kept."""
    a, b = rng.uniform(0.1, 1.0, 2) * scale
    c = rng.uniform(abs(a - b), a + b)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q @ np.diag([a, b, c]) @ Q.T


def random_links(rng, n, prismatic=True, friction=False):
    """Random DH rows with random dynamic data; some joints prismatic."""
    links = []
    for _ in range(n):
        joint = "P" if prismatic and rng.random() < 0.35 else "R"
        links.append(rne.Link(
            a=rng.uniform(-0.6, 0.6), alpha=rng.uniform(-np.pi, np.pi),
            d=rng.uniform(-0.4, 0.4), theta=rng.uniform(-np.pi, np.pi), joint=joint,
            mass=rng.uniform(0.5, 5.0), com=rng.uniform(-0.3, 0.3, 3), inertia=random_inertia(rng, 0.2),
            armature=rng.uniform(0, 1e-3), gear_ratio=rng.uniform(-50, 50),
            viscous=rng.uniform(0, 2) if friction else 0.0,
            coulomb=tuple(rng.uniform(0, 1, 2)) if friction else 0.0,
        ))
    return links


def dh_transform(d, theta, a, alpha):
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), written out."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1.0]])


def mdh_transform(alpha, a, d, theta):
    """Craig's eq. 3.6: the modified DH link transform, written out."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0, 0, 0, 1.0]])


def joint_value(link, qi):
    """(d, theta) of a DH row with joint variable qi added to its offset."""
    return (link.d + qi, link.theta) if link.joint == "P" else (link.d, link.theta + qi)


@pytest.fixture(params=["numpy", "numba"])
def backend(request, monkeypatch):
    """Run a test on the pure path and on the compiled tier, as ``RNE_BACKEND`` would.

    ``numpy``: nothing compiles; ``numba``: every kernel compiles (or loads
    from the cache) on first use, skipped where numba is missing or the run
    has switched the tier off (``RNE_BACKEND=numpy``, the pure tier).  The
    models must be built inside the test, so that none carries kernels from
    another test.
    """
    from rne.codegen import cache, compiled, policy

    if request.param == "numba" and not compiled.available():
        pytest.skip("numba is not installed")
    if request.param == "numba" and os.environ.get("RNE_BACKEND", "").strip().lower() == "numpy":
        pytest.skip("RNE_BACKEND=numpy: this run keeps the compiled tier off (the fast tier runs this case)")
    monkeypatch.setattr(policy, "BACKEND", request.param)
    monkeypatch.setattr(cache, "TIER", request.param == "numba")
    return request.param


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


#: The five dynamics calls with one signature ``f(model, q, qd, x, **kw)`` (``x`` is qdd or tau), by kind.
CALLS = {
    "rnea": lambda m, q, qd, x, **kw: rne.rnea(m, q, qd, x, **kw),
    "bias": lambda m, q, qd, x, **kw: rne.bias_torques(m, q, qd, **kw),
    "gravity": lambda m, q, qd, x, **kw: rne.gravity_torques(m, q, **kw),
    "mass": lambda m, q, qd, x, **kw: rne.mass_matrix(m, q, **{k: v for k, v in kw.items() if k != "gravity"}),
    "fd": lambda m, q, qd, x, **kw: rne.forward_dynamics(m, q, qd, x, **kw),
}


# ---------------------------------------------------------------- simulation (tests/simulation)

#: Craig's test (b) start and MATLAB 6C's start and torque (tests/simulation).
B0 = np.radians([30.0, 30.0, 10.0])
Q6C, TAU6C = np.radians([-60.0, 90.0, 30.0]), np.array([20.0, 5.0, 1.0])


def every_kind_tree():
    """A small tree with viscous and Coulomb friction (a chain within it), the same numbers at every call.

    The tests that compile every kernel kind of one model use this one, so that the session's kernel
    cache compiles its twenty kernels once (tests/codegen/test_compiled.py, tests/test_generated_source.py).
    """
    links = random_links(np.random.default_rng(20261223), 4, friction=True)
    return rne.Model.from_mdh(links).replace(parent=np.array([-1, 0, 0, 2]))


def coulomb_arm(c=5.0):
    """planar3 without gravity, Coulomb friction ``c`` on every joint."""
    return rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0), coulomb=c)


def switches(qd):
    """Number of changes of the stick / slip-forward / slip-backward state of each joint."""
    return np.sum(np.diff(np.sign(qd), axis=0) != 0, axis=0)


def states(rng, n, shape=()):
    """Random ``(q, qd, x)`` of ``n`` joints and batch ``shape`` (tests/codegen)."""
    return rng.normal(size=shape + (n,)), 2 * rng.normal(size=shape + (n,)), 3 * rng.normal(size=shape + (n,))


def three_arms(rng):
    """The Puma 560, a random DH chain and a random tree, prismatic joints and friction (tests/algorithms)."""
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    return [rne.models.puma560(), rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3)),
            tree]


# ---------------------------------------------------------------- identification (tests/identification)


def identification_models(rng):
    """The Puma 560, craig3 with friction, a random chain and a random tree (tests/identification)."""
    chain = rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3))
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    return [rne.models.puma560(), rne.models.craig3(viscous=2.0), chain, tree]


def panda_arm():
    """The Panda without its fingers; skips where example-robot-data is not installed (tests/identification)."""
    from rne.models import robots

    if "panda" not in robots.available():
        pytest.skip("example-robot-data's panda is not installed (pip install 'rne[robots]')")
    return rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])


def is_physical(model_or_pi, rtol=1e-9):
    """Every body's pseudo-inertia has no eigenvalue below -rtol trace(J)."""
    J = rne.pseudo_inertia(model_or_pi)
    low = np.linalg.eigvalsh(J)[:, 0]
    return bool(np.all(low >= -rtol * np.trace(np.abs(J), axis1=1, axis2=2)))


def noisy_data(model, T, noise, seed):
    """Random states within the limits, torques with Gaussian noise of `noise` times each joint's RMS torque."""
    rng = np.random.default_rng(seed)
    lo, hi = model.qlim.T
    q = lo + (hi - lo) * rng.random((T, model.n))
    qd, qdd = rng.normal(size=(T, model.n)), 3 * rng.normal(size=(T, model.n))
    tau = rne.rnea(model, q, qd, qdd)
    sigma = noise * np.sqrt(np.mean(tau ** 2, axis=0))
    return q, qd, qdd, tau + sigma * rng.normal(size=tau.shape)


# ---------------------------------------------------------------- plots (tests/plot)

def plot_tree(rng, dh=False):
    """A six-body tree (bodies 1 and 4 on body 0, 2 and 3 on body 1, 5 on 4) from random DH rows, some prismatic."""
    build = rne.Model.from_dh if dh else rne.Model.from_mdh
    return build(random_links(rng, 6)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))



def drawn(ax, prefix):
    """The 3D lines whose gid starts with ``prefix``, in drawing order, as ``(gid, (P, 3) points)``."""
    return [(a.get_gid(), np.array(a.get_data_3d()).T) for a in ax.lines if (a.get_gid() or "").startswith(prefix)]



def fkine_origin(model, q, link):
    """The origin of link ``link``'s frame at ``q``."""
    return rne.fkine(model, q, link=link)[:3, 3]


# ---------------------------------------------------------------- derivatives (test_derivatives.py, test_linearize.py)

def derivative_tree(rng, friction=True):
    """A six-body tree with prismatic joints, friction and armature (tests/test_derivatives.py)."""
    links = random_links(rng, 6, friction=friction)
    return rne.Model.from_mdh(links).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))


@functools.lru_cache(maxsize=None)
def derivative_arms(friction=True):
    """A chain with prismatic joints, a tree, the Puma 560: all with friction and armature (built once, so
    that their kernels are generated once for the module)."""
    rng = np.random.default_rng(15)
    return {"chain": rne.Model.from_dh(random_links(rng, 5, friction=friction), gravity=rng.normal(size=3)),
            "tree": derivative_tree(rng, friction), "puma560": rne.models.puma560(friction=friction)}


def away_from_rest(rng, n, shape=()):
    """States whose velocities are away from zero (Coulomb friction is smooth there)."""
    qd = rng.uniform(0.3, 2.0, size=shape + (n,)) * rng.choice([-1, 1], size=shape + (n,))
    return rng.normal(size=shape + (n,)), qd, 3 * rng.normal(size=shape + (n,))


def central(f, x, h=1e-6):
    """Central differences of ``f`` ((n,) -> (m,)) at ``x``: (m, n)."""
    cols = [(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))]
    return np.array(cols).T
