"""Shared test helpers: random arms and small reference computations."""

from __future__ import annotations

import os
import tempfile

# compiled kernels go to a cache of this test session's own: tests neither use nor fill the user's
os.environ["RNE_CACHE_DIR"] = tempfile.mkdtemp(prefix="rne-test-cache-")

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
    from the cache) on first use.  The models must be built inside the test,
    so that none carries kernels from another test.
    """
    from rne.codegen import cache, compiled, policy

    if request.param == "numba" and not compiled.available():
        pytest.skip("numba is not installed")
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
