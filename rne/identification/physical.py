"""Physical consistency: pseudo-inertias and the semidefinite program of ``identify(..., physical=True)``.

A body's ten inertial parameters (mass ``m``, first moment ``h = m c``,
rotational inertia ``I`` about its frame origin) belong to some mass
distribution exactly when its pseudo-inertia (Wensing, Kim and Slotine 2017)

    J = [[tr(I)/2 E - I, h], [h^T, m]]          (4 x 4, E the identity)

is positive semi-definite: ``J`` is the second moment ``integral of [x; 1]
[x; 1]^T dm`` of the distribution.  ``J`` is linear in the parameters, and
the map is invertible (``I = tr(S) E - S`` for the upper-left block ``S``), so
the fit over all parameters subject to ``J_i >= 0`` for every body is a
semidefinite program with the ten entries of each ``J_i`` as the variables.
cvxpy builds it and Clarabel (or SCS) solves it; both come with
``pip install 'rne[identify]'``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from numpy.typing import ArrayLike

from ..model import Model
from .regressor import parameters
from .._typing import FloatArray

__all__ = ["pseudo_inertia"]

def _from_j():
    """The map of a body's ten parameters from its pseudo-inertia: ``pi_body = FROM_J @ vec(J)``."""
    T = np.zeros((10, 16))

    def at(a, b):                                       # vec(J) is column-major; J is symmetric
        return 4 * b + a

    T[0, at(3, 3)] = 1                                  # m
    T[1, at(0, 3)] = T[2, at(1, 3)] = T[3, at(2, 3)] = 1    # h = m c
    T[4, at(1, 1)] = T[4, at(2, 2)] = 1                 # Ixx = Syy + Szz  (I = tr(S) E - S)
    T[5, at(0, 1)] = -1                                 # Ixy = -Sxy
    T[6, at(0, 0)] = T[6, at(2, 2)] = 1                 # Iyy
    T[7, at(0, 2)] = -1                                 # Ixz
    T[8, at(1, 2)] = -1                                 # Iyz
    T[9, at(0, 0)] = T[9, at(1, 1)] = 1                 # Izz
    return T


#: ``pi_body = FROM_J @ vec(J)``: m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz from the pseudo-inertia.
FROM_J = _from_j()

INSTALL = "pip install 'rne[identify]'"


def pseudo_inertia(x: Model | ArrayLike) -> FloatArray:
    """The pseudo-inertia of every body: ``[[tr(I)/2 E - I, h], [h^T, m]]``.

    Parameters
    ----------
    x : Model or array_like, shape (..., 14 n)
        A model, or parameter vectors in the layout of `rne.parameters`
        (the joint entries are ignored).

    Returns
    -------
    J : ndarray, shape (..., n, 4, 4)
        Per body, with ``I`` the rotational inertia about the body's joint
        frame origin and ``h = m c`` [kg m^2, kg m, kg].  The body's
        parameters belong to a mass distribution exactly when ``J`` is
        positive semi-definite (``np.linalg.eigvalsh(J).min() >= -tol``).
    """
    pi = parameters(x) if isinstance(x, Model) else np.asarray(x, dtype=float)
    if pi.ndim == 0 or pi.shape[-1] % 14:
        raise ValueError(f"x must be a Model or parameter vectors of shape (..., 14 n), got shape {pi.shape}")
    n = pi.shape[-1] // 14
    body = pi[..., :10 * n].reshape(pi.shape[:-1] + (n, 10))
    m, h = body[..., 0], body[..., 1:4]
    I = np.empty(body.shape[:-1] + (3, 3))
    for k, (a, b) in enumerate(((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))):
        I[..., a, b] = I[..., b, a] = body[..., 4 + k]
    J = np.zeros(body.shape[:-1] + (4, 4))
    J[..., :3, :3] = np.trace(I, axis1=-2, axis2=-1)[..., None, None] / 2 * np.eye(3) - I
    J[..., :3, 3] = J[..., 3, :3] = h
    J[..., 3, 3] = m
    return J


def violations(pi: ArrayLike, rtol: float = 1e-9) -> list[tuple[int, float]]:
    """Bodies whose pseudo-inertia has an eigenvalue below ``-rtol * trace(J)``: list of (body, eigenvalue)."""
    J = pseudo_inertia(pi)
    low = np.linalg.eigvalsh(J)[:, 0]
    scale = np.maximum(np.trace(np.abs(J), axis1=-2, axis2=-1), np.finfo(float).tiny)
    return [(int(i), float(low[i])) for i in np.flatnonzero(low < -rtol * scale)]


def cvxpy():
    """cvxpy, or an ImportError that says how to install it."""
    try:
        import cvxpy as cp
    except ImportError as exc:
        raise ImportError("identify(..., physical=True) solves a semidefinite program with cvxpy and "
                          f"Clarabel, which are not installed: {INSTALL}") from exc
    return cp


def _solver(cp, solver):
    installed = cp.installed_solvers()
    if solver is None:
        for name in ("CLARABEL", "SCS"):
            if name in installed:
                return name
        raise ImportError(f"cvxpy has no semidefinite solver installed (Clarabel or SCS): {INSTALL}")
    if not isinstance(solver, str):
        raise TypeError(f"solver must be a cvxpy solver name such as 'CLARABEL' or 'SCS', got {solver!r}")
    if solver.upper() not in installed:
        raise ValueError(f"solver {solver!r} is not installed for cvxpy (installed: {', '.join(installed)})")
    return solver.upper()


def solve(G, c, scale, reference, weight, n, equal, bounds, solver=None):
    """The physically consistent least-squares fit, by a semidefinite program.

    Minimizes ``|[G pi - c; sqrt(weight) scale * (pi - reference)]|`` (the
    square root of the regularised least-squares objective, which has the
    same minimizer and keeps the solver's accuracy linear in the residual)
    subject to ``J_i(pi) >= 0`` for every body, armature and friction
    ``>= 0``, ``pi[k] == equal[k]`` and ``lo <= pi[k] <= hi`` for
    ``bounds[k] = (lo, hi)``.

    Parameters
    ----------
    G : ndarray, shape (r, 14 n)
    c : ndarray, shape (r,)
    scale, reference : ndarray, shape (14 n,)
    weight : float
    n : int
    equal : dict of int to float
    bounds : dict of int to (float or None, float or None)
    solver : str, optional

    Returns
    -------
    pi : ndarray, shape (14 n,)
        Every pseudo-inertia positive semi-definite (the solver's matrices
        projected onto the cone: eigenvalues below zero set to zero).
    info : dict
        ``solver``, ``status``, ``seconds``.
    """
    cp = cvxpy()
    name = _solver(cp, solver)
    start = time.perf_counter()
    Js = [cp.Variable((4, 4), PSD=True) for _ in range(n)]
    joint = cp.Variable(4 * n, nonneg=True)
    pi = cp.hstack([FROM_J @ cp.reshape(J, (16,), order="F") for J in Js] + [joint])
    terms = [G @ pi - c]
    if weight > 0:
        terms.append(np.sqrt(weight) * cp.multiply(scale, pi - reference))
    constraints = []
    if equal:
        keys = sorted(equal)
        constraints.append(pi[keys] == np.array([equal[k] for k in keys]))
    for k, (lo, hi) in sorted(bounds.items()):
        if lo is not None:
            constraints.append(pi[k] >= lo)
        if hi is not None:
            constraints.append(pi[k] <= hi)
    problem = cp.Problem(cp.Minimize(cp.norm(cp.hstack(terms), 2)), constraints)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)        # "may be inaccurate": checked below instead
            problem.solve(solver=name)
    except cp.error.SolverError as exc:
        raise ValueError(f"the physically consistent fit failed in {name}: {exc}; try solver='SCS' or "
                         "better-conditioned data") from None
    infeasible = ValueError(f"the physically consistent fit has no solution ({name}: {problem.status}): the "
                            "fixed values and bounds contradict the physical constraints (a first moment on "
                            "a body without mass, a mass outside its bounds, ...)")
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise infeasible
    body = []
    for J in Js:
        w, V = np.linalg.eigh((J.value + J.value.T) / 2)
        Jp = (V * np.maximum(w, 0.0)) @ V.T
        if Jp[3, 3] <= 0:
            Jp[3, :] = Jp[:, 3] = 0.0
        body.append(FROM_J @ Jp.reshape(-1, order="F"))
    out = np.concatenate(body + [np.maximum(joint.value, 0.0)])
    for k, v in equal.items():
        if abs(out[k] - v) > 1e-6 * max(abs(v), 1.0):
            raise infeasible
        out[k] = v                                              # exactly, not to the solver's tolerance
    for k, (lo, hi) in bounds.items():
        if (lo is not None and out[k] < lo - 1e-6 * max(abs(lo), 1.0)) or \
                (hi is not None and out[k] > hi + 1e-6 * max(abs(hi), 1.0)):
            raise infeasible
    if not np.linalg.norm(G @ out - c) <= 1.0 + 1e-6:          # worse than no model at all (|c| <= 1): no answer
        raise infeasible
    return out, dict(solver=name, status=problem.status, seconds=time.perf_counter() - start)
