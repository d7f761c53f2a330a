"""``implicit_damping``: semi-implicit Euler with friction at the new velocity.

::

    (M + h B) qd' = M qd + h (tau - C qd - g) - h f_c,     q' = q + h qd'

``M``, ``C qd + g`` at the start of the step, ``B = diag(viscous)``, and
``f_c`` the Coulomb torque: ``coulomb[:, 0]`` if ``qd' > 0``,
``-coulomb[:, 1]`` if ``qd' < 0``, and if ``qd' = 0`` any torque between them
-- the joint *sticks* while the torque needed to hold it stays within its
Coulomb limits and *slips* otherwise.  The viscous term is stable for any
coefficient and the Coulomb term never chatters (`solve_stick_slip` solves the
step's small complementarity problem exactly).  First order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


__all__ = ["implicit_step", "implicit_state", "solve_stick_slip", "stick_slip_one", "coordinate_descent"]


def implicit_state(x, u, tau, M, rigid, h, viscous, cp, cm, out):
    """One ``implicit_damping`` step of one arm, given ``M`` and ``C qd + g`` at its start.

    Written in the subset of Python that numba compiles: the pure path runs it
    per arm, the compiled tier compiles this module's source into its step
    (`rne.simulation.compiled`).

    Parameters
    ----------
    x : ndarray, shape (2 n + 2,)
        The flat state ``(q, qd, w)``.
    u : ndarray, shape (n,)
        The generalized force the motion gets (the applied torque, less the
        external wrenches' load).
    tau : ndarray, shape (n,)
        The applied torque (recorded).
    M : ndarray, shape (n, n)
    rigid : ndarray, shape (n,)
        ``C qd + g`` (no friction).
    h : float
    viscous, cp, cm : ndarray, shape (n,)
        Viscous coefficients, Coulomb magnitudes for ``qd > 0`` and ``qd < 0``.
    out : ndarray, shape (4 n + 2,)
        Receives the state after the step, then the step's mean acceleration
        ``(qd' - qd) / h`` (zero for a stuck joint) and ``tau``.
    """
    n = u.shape[0]
    # contiguous operands for '@' and np.dot (numba types a slice as of any layout and warns of them)
    u, q, qd, w = np.ascontiguousarray(u), x[:n], np.ascontiguousarray(x[n:2 * n]), x[2 * n:]
    A = M + h * np.diag(viscous)
    r = M @ qd + h * (u - rigid)
    v = stick_slip_one(A, r, h * cp, h * cm, np.sign(qd))
    F = viscous * v + (r - A @ v) / h                   # the torque friction applied [N m]
    out[:n] = q + h * v
    out[n:2 * n] = v
    out[2 * n] = w[0] + h * np.dot(v, u)
    out[2 * n + 1] = w[1] + h * np.dot(v, F)
    out[2 * n + 2:3 * n + 2] = (v - qd) / h
    out[3 * n + 2:] = tau


def implicit_step(system, t, x, h, out):
    """One ``implicit_damping`` step of a `rne.simulation.system.System` (one arm or a batch).

    ``x`` is ``(2 n + 2,)`` or ``(2 n + 2, N)``; the results go into ``out``
    as in the loop's protocol (`rne.simulation.loop.fixed_steps`).
    """
    n, model = system.n, system.model
    xs = x.tolist() if system.floats else list(x)
    q, qd = xs[:n], xs[n:2 * n]
    tau = system.torque(t, q, qd)
    u = system.load(t, q, qd, tau)                                     # with the external wrenches
    M, rigid = system.rigid_terms(q, qd)                               # (N, n, n), (N, n)
    system.nfev += 1
    X, U, T = (np.asarray(system.array(a)).reshape(-1, len(a)) for a in (xs, u, tau))
    cp, cm = model.coulomb[:, 0].copy(), model.coulomb[:, 1].copy()
    res = np.empty((X.shape[0], 4 * n + 2))
    for j in range(X.shape[0]):
        implicit_state(X[j], U[j], T[j], M[j], rigid[j], h, model.viscous, cp, cm, res[j])
    out[:] = res[0] if system.floats else res.T
    return True


def solve_stick_slip(A: NDArray[Any], r: NDArray[Any], cp: NDArray[Any], cm: NDArray[Any],
                     sign: NDArray[Any] | None = None) -> tuple[NDArray[Any], NDArray[Any]]:
    """Velocities of a step with Coulomb friction: ``A v = r - f``, ``f`` set-valued.

    ``f_i = cp_i`` if ``v_i > 0``, ``-cm_i`` if ``v_i < 0`` and ``-cm_i <= f_i
    <= cp_i`` if ``v_i = 0`` (the joint sticks).  For symmetric positive
    definite ``A`` this is the minimum of the strictly convex
    ``v A v / 2 - r v + sum_i (cp_i max(v_i, 0) + cm_i max(-v_i, 0))``, so the
    solution is unique.  Solved exactly by a primal-dual active-set iteration
    (guess which joints stick and which way the others slip, solve the linear
    system, correct the guess), warm-started from ``sign``; coordinate descent
    is the fallback if the active set cycles.

    Parameters
    ----------
    A : ndarray, shape (..., n, n)
        Symmetric positive definite (``M + h B`` in a step, ``M`` for accelerations).
    r : ndarray, shape (..., n)
    cp, cm : ndarray, shape (n,)
        Coulomb limits, >= 0, in the units of ``r`` (``h`` times a torque in a step).
    sign : ndarray, shape (..., n), optional
        Initial guess of ``sign(v)``; default all stuck.

    Returns
    -------
    v : ndarray, shape (..., n)
    f : ndarray, shape (..., n)
        The Coulomb term ``r - A v``.
    """
    A, r = np.asarray(A, float), np.asarray(r, float)
    cp, cm = np.broadcast_to(np.asarray(cp, float), r.shape[-1:]), np.broadcast_to(np.asarray(cm, float), r.shape[-1:])
    n = r.shape[-1]
    sign = np.zeros(r.shape) if sign is None else np.broadcast_to(sign, r.shape)
    Af, rf, sf = A.reshape(-1, n, n), r.reshape(-1, n), sign.reshape(-1, n)
    v = np.empty_like(rf)
    for k in range(len(rf)):
        v[k] = stick_slip_one(np.ascontiguousarray(Af[k]), rf[k], np.ascontiguousarray(cp), np.ascontiguousarray(cm),
                              sf[k])
    v = v.reshape(r.shape)
    return v, r - np.einsum("...ij,...j->...i", A, v)


def stick_slip_one(A, r, cp, cm, s0):
    """`solve_stick_slip` for one arm (numba-compatible)."""
    n = r.shape[0]
    coulomb = (cp > 0) | (cm > 0)
    if not coulomb.any():
        return np.linalg.solve(A, r)
    s = np.ones(n)                                # joints without Coulomb friction never stick
    for i in range(n):
        if coulomb[i]:
            s[i] = np.sign(s0[i])
    for _ in range(4 * n + 4):
        free = np.nonzero(s != 0)[0]
        v = np.zeros(n)
        if free.size:
            f = np.where(s > 0, cp, np.where(s < 0, -cm, 0.0))
            v[free] = np.linalg.solve(A[free][:, free], r[free] - f[free])
        lam = r - A @ v                           # the friction each joint gets
        new = s.copy()
        for i in range(n):
            if coulomb[i]:
                if s[i] * v[i] < 0:
                    new[i] = 0.0                  # a slipping joint reversed: it sticks
                elif s[i] == 0 and lam[i] > cp[i]:
                    new[i] = 1.0                  # a stuck joint needs more than its limit: it slips
                elif s[i] == 0 and lam[i] < -cm[i]:
                    new[i] = -1.0
        if (new == s).all():
            return v
        s = new
    return coordinate_descent(A, r, cp, cm)       # the active set cycled: the slow, sure way


def coordinate_descent(A, r, cp, cm, sweeps=10_000):
    """Exact minimisation over one velocity at a time (converges for SPD ``A``)."""
    v = np.zeros_like(r)
    for _ in range(sweeps):
        old = v.copy()
        for i in range(r.shape[0]):
            g = r[i] - A[i] @ v + A[i, i] * v[i]
            v[i] = (g - cp[i] if g > cp[i] else g + cm[i] if g < -cm[i] else 0.0) / A[i, i]
        if np.max(np.abs(v - old)) <= 1e-15 * (1 + np.max(np.abs(v))):
            break
    return v
