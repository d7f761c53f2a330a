"""Exact derivatives by forward-mode differentiation: an algorithm run on dual numbers.

Any computation of `rne.algorithms.KINDS` is a function of its joint arrays
over a number type.  Run on `rne.numbers.Dual` numbers over that type, with
each variable seeded by its own direction (``q_i + eps_i``,
``qd_i + eps_{n + i}``), it returns with every result carrying its exact
derivatives: the same recursion, differentiated step by step (the way
Pinocchio's derivatives and automatic differentiation agree to rounding).
Over floats this gives one state, over NumPy rows a batch, over the tracer's
symbols a kernel in which the structurally zero derivatives (a body's motion
does not depend on the joints beyond it) are folded away.
"""

from __future__ import annotations

from ..numbers import Dual, DualNumbers
from .ltdl import ltdl_solve

__all__ = ["jacobian", "solve_columns"]


def jacobian(fn, c, num, g, args, wrt, eps=None):
    """The derivatives of ``fn(c, num, g, *args)`` with respect to some of its arguments.

    Parameters
    ----------
    fn : callable
        A kind's function (`rne.algorithms.Kind`): ``fn(c, num, g, *args, eps=...)``
        -> list of scalars.
    c : rne.model.Constants
    num : rne.numbers.Numbers
        The base number type.
    g : Vec
        Gravity [m/s^2].
    args : sequence of sequences of scalars
        The arguments (n scalars each, or None).
    wrt : sequence of int
        The positions in ``args`` to differentiate by.
    eps : float, optional
        Passed to ``fn``.

    Returns
    -------
    list of matrices
        Per entry of ``wrt``, ``J[i][j] = d out_i / d args[k][j]`` (lists of
        rows of scalars; plain zeros where the derivative vanishes
        structurally).
    """
    sizes = [len(args[k]) for k in wrt]
    total, start, seeded = sum(sizes), 0, list(args)
    for k, size in zip(wrt, sizes):
        seeded[k] = Dual.seed(args[k], start, total)
        start += size
    out = fn(c, DualNumbers(num), g, *seeded, eps=eps)
    blocks, start = [], 0
    for size in sizes:
        blocks.append([[Dual.part(y, start + j) for j in range(size)] for y in out])
        start += size
    return blocks


def solve_columns(c, L, D, columns):
    """``M^-1 b`` for each column ``b`` (n scalars) from the factors of `rne.algorithms.ltdl.ltdl`."""
    return [ltdl_solve(c, L, D, b) for b in columns]
