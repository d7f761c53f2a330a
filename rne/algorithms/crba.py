"""The joint-space inertia matrix by the composite rigid body algorithm.

Featherstone's CRBA (RBDA sec. 6.2) written with 3-vectors: each body's
subtree is folded into its parent as one composite rigid body (mass, first
moment, rotational inertia about the joint-frame origin); column ``i`` of
``M`` is the force the composite body ``i`` needs for a unit acceleration of
joint ``i``, carried inward like Newton-Euler's ``f, n``.
"""

from __future__ import annotations

from .._vec import Vec, add, mul, sub

__all__ = ["crba", "mass_matrix"]


def crba(c, X):
    """The rigid-body part of ``M(q)`` (no armature).

    Parameters
    ----------
    c : rne.model.Constants
    X : list of rne.algorithms.kinematics.Joint
        The joint transforms at ``q``.

    Returns
    -------
    list of n lists of n scalars
        ``M[i][j]`` [kg m^2, kg m or kg]; symmetric, zero where neither body
        supports the other (separate branches of a tree).
    """
    n = c.n
    mc, h, Io = list(c.mass), list(c.h), [tuple(map(tuple, I)) for I in c.Io]
    for i in range(n - 1, -1, -1):                       # fold composite i into its parent
        lam = c.parent[i]
        if lam < 0:
            continue
        J, m = X[i], mc[i]
        p, Rh = J.p, J.to_parent(h[i])
        mc[lam] = add(mc[lam], m)
        h[lam] = h[lam] + Rh + p.scale(m)
        pp, pRh = p.dot(p), p.dot(Rh)
        RI = J.congruence(Io[i])
        shift = add(mul(m, pp), mul(2, pRh))              # parallel axes: m (p.p E - p p^T) + ...
        Io[lam] = tuple(tuple(
            add(Io[lam][a][b], sub(add(RI[a][b], shift if a == b else 0.0),
                                   add(mul(m, mul(p[a], p[b])), add(mul(p[a], Rh[b]), mul(Rh[a], p[b])))))
            for b in range(3)) for a in range(3))
    M = [[0.0] * n for _ in range(n)]
    for i in range(n):
        hi = h[i]
        if c.revolute[i]:                                # S = (z, 0): n = I z, f = z x h
            nm, f = Vec(Io[i][0][2], Io[i][1][2], Io[i][2][2]), Vec(-hi[1], hi[0], 0.0)
        else:                                            # S = (0, z): n = h x z, f = m z
            nm, f = Vec(hi[1], -hi[0], 0.0), Vec(0.0, 0.0, mc[i])
        M[i][i] = nm[2] if c.revolute[i] else f[2]
        j = i
        while c.parent[j] >= 0:
            J = X[j]
            f = J.to_parent(f)
            nm = J.to_parent(nm) + J.p.cross(f)
            j = c.parent[j]
            M[i][j] = M[j][i] = nm[2] if c.revolute[j] else f[2]
    return M


def mass_matrix(c, X):
    """``M(q)`` with the joint-side armature on its diagonal."""
    M = crba(c, X)
    for i in range(c.n):
        M[i][i] = add(M[i][i], c.armature[i])
    return M
