"""One state of a large model: the mass matrix over all joints at once, and a dense solve.

The composite-rigid-body algorithm (`rne.algorithms.crba`) carries each
composite body's force inward joint by joint, ``n * depth`` steps on scalars:
for a 1,000-link chain, half a million steps of Python arithmetic.  Here the
same quantities are taken in base-frame coordinates, where they add without
transforms (Featherstone, RBDA sec. 6.2, in ground coordinates):

* per body, its mass ``m``, first moment ``h = m c`` and rotational inertia
  ``I_O`` about the base origin, all in base axes; a composite body's are the
  sums over its subtree (leaves first, O(n));
* per joint, its motion subspace ``S_i = (a_i, o_i x a_i)`` about the base
  origin (revolute: axis ``a_i`` through the frame origin ``o_i``; prismatic:
  ``(0, a_i)``), and the composite body's momentum for a unit rate of the
  joint, ``F_i = (I_O a + h x v, m v + a x h)`` for ``S_i = (a, v)``;
* ``M_ji = S_j . F_i`` for every ancestor ``j`` of ``i`` (and ``i``): one
  matrix product over all joints, masked by the ancestry.

Then ``M qdd = tau - bias`` is solved by Cholesky (LAPACK), ``n^3 / 3``
flops in compiled code instead of the sparse factorization's ``n * depth^2``
steps in Python.  Used for one or a few states of models beyond
`rne.codegen.policy.MAX_PAIRS`; agrees with `rne.algorithms.crba` to
rounding.
"""

from __future__ import annotations

import numpy as np

from ..numbers import Singular

__all__ = ["mass_matrix", "solve"]


def _frames(c, q):
    """Base-frame rotations ``(n, 3, 3)`` and origins ``(n, 3)`` of the joint frames at ``q``."""
    n = c.n
    R, o = np.empty((n, 3, 3)), np.empty((n, 3))
    placement, offset = np.array(c.R, dtype=float), np.array([tuple(p) for p in c.p], dtype=float)
    for i in range(n):
        lam = c.parent[i]
        Rp, op = (R[lam], o[lam]) if lam >= 0 else (np.eye(3), np.zeros(3))
        Ri = Rp @ placement[i]
        o[i] = op + Rp @ offset[i]
        if c.revolute[i]:
            cq, sq = np.cos(q[i]), np.sin(q[i])
            R[i] = Ri @ np.array([[cq, -sq, 0.0], [sq, cq, 0.0], [0.0, 0.0, 1.0]])
        else:
            R[i] = Ri
            o[i] += Ri[:, 2] * q[i]
    return R, o


def mass_matrix(c, q):
    """The rigid-body part of ``M(q)`` (no armature) of one state, NumPy over all joints.

    Parameters
    ----------
    c : rne.model.Constants
        Float constants (`rne.model.Model.constants`).
    q : array_like, shape (n,)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (n, n)
        [kg m^2, kg m or kg]
    """
    n, q = c.n, np.asarray(q, dtype=float)
    R, o = _frames(c, q)
    m = np.array(c.mass, dtype=float)
    h_local = np.array([tuple(h) for h in c.h], dtype=float)            # m c about the joint-frame origin
    Io_local = np.array(c.Io, dtype=float)                              # about the joint-frame origin
    h_o = np.einsum("nij,nj->ni", R, h_local)                           # base axes, about o
    I_o = np.einsum("nij,njk,nlk->nil", R, Io_local, R)
    E = np.eye(3)
    d2 = np.einsum("ni,ni->n", o, o)
    # moved to the base origin: I_O = I_o + m (|o|^2 E - o o^T) + 2 (h_o . o) E - h_o o^T - o h_o^T
    I = (I_o + m[:, None, None] * (d2[:, None, None] * E - np.einsum("ni,nj->nij", o, o))
         + 2 * np.einsum("ni,ni->n", h_o, o)[:, None, None] * E
         - np.einsum("ni,nj->nij", h_o, o) - np.einsum("ni,nj->nij", o, h_o))
    h = h_o + m[:, None] * o                                            # first moment about the base origin
    for i in range(n - 1, -1, -1):                                      # composite bodies, leaves first
        lam = c.parent[i]
        if lam >= 0:
            m[lam] += m[i]
            h[lam] += h[i]
            I[lam] += I[i]
    a = R[:, :, 2]
    revolute = np.array(c.revolute, dtype=bool)
    w = np.where(revolute[:, None], a, 0.0)                             # S = (w, v) about the base origin
    v = np.where(revolute[:, None], np.cross(o, a), a)
    F = np.concatenate([np.einsum("nij,nj->ni", I, w) + np.cross(h, v), m[:, None] * v + np.cross(w, h)], axis=1)
    S = np.concatenate([w, v], axis=1)
    ancestor = np.zeros((n, n), dtype=bool)                             # ancestor[j, i]: j supports i (or j = i)
    for i in range(n):
        lam = c.parent[i]
        if lam >= 0:
            ancestor[:, i] = ancestor[:, lam]
        ancestor[i, i] = True
    M = np.where(ancestor, S @ F.T, 0.0)                               # M_ji for j supporting i
    return M + M.T - np.diag(np.diag(M))


def solve(M, b, eps=2.220446049250313e-16):
    """``M^-1 b`` by Cholesky; `rne.numbers.Singular` for a pivot below ``n eps max_i |M_ii|``.

    The tolerance is the sparse factorization's (`rne.algorithms.ltdl`): the
    squared diagonal of the Cholesky factor is its pivots ``D``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Symmetric.
    b : ndarray, shape (n,)
    eps : float
        Machine epsilon of the working precision.

    Returns
    -------
    ndarray, shape (n,)
    """
    from scipy.linalg import LinAlgError, cho_factor, cho_solve

    n = M.shape[0]
    tol = n * eps * np.abs(np.diag(M)).max()
    try:
        factor = cho_factor(M, lower=True, check_finite=False)
    except LinAlgError:
        raise Singular() from None
    pivots = np.diag(factor[0]) ** 2
    if pivots.min() <= tol:
        raise Singular(None)
    return cho_solve(factor, b, check_finite=False)
