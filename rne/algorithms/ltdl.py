"""Solving with the mass matrix: Featherstone's sparse ``L^T D L`` factorization.

``M = L^T D L`` with ``L`` unit lower triangular and the sparsity of the tree
(``L[k][i] != 0`` only for ancestors ``i`` of ``k``), so a tree's
factorization has no fill-in (RBDA sec. 6.5).  Every pivot ``D_k`` is checked
against ``n eps max_i |M_ii|``: a vanishing one raises
`rne.numbers.Singular` (massless bodies behind a joint, no inertia about a
joint axis).
"""

from __future__ import annotations

from .._vec import div, mul, sub

__all__ = ["ltdl", "ltdl_solve", "solve"]


def ltdl(c, M, num, eps):
    """Factor ``M = L^T D L`` along the parent array.

    Parameters
    ----------
    c : rne.model.Constants
    M : list of n lists of n scalars
        Symmetric positive definite.
    num : rne.numbers.Numbers
    eps : float
        Machine epsilon of the working precision (the pivot tolerance).

    Returns
    -------
    L : list of lists
        ``L[k][i]`` for ancestors ``i`` of ``k`` (the unit diagonal implied).
    D : list of n scalars
    """
    n, parent = c.n, c.parent
    H = [row[:] for row in M]
    tol = mul(n * eps, num.absmax([M[i][i] for i in range(n)]))
    D = [None] * n
    for k in range(n - 1, -1, -1):
        D[k] = num.pivot(H[k][k], tol)
        i = parent[k]
        while i >= 0:
            a = div(H[k][i], D[k])
            j = i
            while j >= 0:
                H[i][j] = sub(H[i][j], mul(a, H[k][j]))
                j = parent[j]
            H[k][i] = a
            i = parent[i]
    return H, D


def ltdl_solve(c, L, D, rhs):
    """``x = M^-1 rhs`` from the factors of `ltdl`."""
    n, parent = c.n, c.parent
    x = list(rhs)
    for i in range(n - 1, -1, -1):                       # L^T y = rhs
        j = parent[i]
        while j >= 0:
            x[j] = sub(x[j], mul(L[i][j], x[i]))
            j = parent[j]
    x = [div(x[i], D[i]) for i in range(n)]                 # D z = y
    for i in range(n):                                   # L x = z
        j = parent[i]
        while j >= 0:
            x[i] = sub(x[i], mul(L[i][j], x[j]))
            j = parent[j]
    return x


def solve(c, M, rhs, num, eps):
    """``M^-1 rhs`` for symmetric positive definite ``M`` (raises `Singular`)."""
    L, D = ltdl(c, M, num, eps)
    return ltdl_solve(c, L, D, rhs)
