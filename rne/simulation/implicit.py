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

import numpy as np

from ..algorithms.rnea import friction
from ..dynamics import bias_torques, friction_torques, mass_matrix
from ..numbers import FLOATS

__all__ = ["implicit_step", "solve_stick_slip", "rigid_torques"]


def rigid_torques(system, q, qd):
    """``C qd + g`` of a `rne.simulation.system.System` at arrays ``q, qd``: the bias without friction.

    One float64 arm takes its friction on Python floats (the rows of
    `rne.friction_torques` cost more than the whole bias for one state).
    """
    h = bias_torques(system.model, q, qd)
    if not system.friction:
        return h
    if system.floats:
        return h - np.array(friction(system.constants, qd.tolist(), FLOATS))
    return h - friction_torques(system.model, qd)


def implicit_step(system, t, x, h):
    """One ``implicit_damping`` step of a `rne.simulation.system.System`.

    Same interface as `rne.simulation.methods.step`; the start value of
    ``qdd`` is the step's mean acceleration ``(qd' - qd) / h`` (zero for a
    stuck joint).
    """
    n, model = system.n, system.model
    system.check(t, x)
    q, qd, w = x[:n], x[n:2 * n], x[2 * n:]
    tau = system.torque(t, q, qd)
    Q, V, U = system.array(q), system.array(qd), system.array(tau)
    M = mass_matrix(model, Q)
    rigid = rigid_torques(system, Q, V)                                 # C qd + g
    system.nfev += 1
    A = M + h * np.diag(model.viscous).astype(M.dtype)
    r = np.einsum("...ij,...j->...i", M, V) + h * (U - rigid)
    v, fc = solve_stick_slip(A, r, h * model.coulomb[:, 0], h * model.coulomb[:, 1], np.sign(V))
    v = v.astype(V.dtype)
    F = model.viscous * v + fc / h                          # the torque friction applied [N m]
    vs = system._scalars(v)
    power = system.power(vs, tau, system._scalars(F))
    new = [a + h * b for a, b in zip(q, vs)] + vs + [a + h * b for a, b in zip(w, power)]
    return new, (system._scalars((v - V) / h), tau)


def solve_stick_slip(A, r, cp, cm, sign=None):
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
        v[k] = _stick_slip_one(Af[k], rf[k], cp, cm, sf[k])
    v = v.reshape(r.shape)
    return v, r - np.einsum("...ij,...j->...i", A, v)


def _stick_slip_one(A, r, cp, cm, s):
    coulomb = (cp > 0) | (cm > 0)
    if not coulomb.any():
        return np.linalg.solve(A, r)
    s = np.where(coulomb, np.sign(s), 1.0)       # joints without Coulomb friction never stick
    for _ in range(4 * len(r) + 4):
        free = s != 0
        f = np.where(s > 0, cp, np.where(s < 0, -cm, 0.0))
        v = np.zeros_like(r)
        if free.any():
            v[free] = np.linalg.solve(A[np.ix_(free, free)], r[free] - f[free])
        lam = r - A @ v                          # the friction each joint gets
        new = s.copy()
        new[coulomb & (s * v < 0)] = 0.0         # a slipping joint reversed: it sticks
        stuck = coulomb & (s == 0)
        new[stuck & (lam > cp)] = 1.0            # a stuck joint needs more than its limit: it slips
        new[stuck & (lam < -cm)] = -1.0
        if np.array_equal(new, s):
            return v
        s = new
    return _coordinate_descent(A, r, cp, cm)     # the active set cycled: the slow, sure way


def _coordinate_descent(A, r, cp, cm, sweeps=10_000):
    """Exact minimisation over one velocity at a time (converges for SPD ``A``)."""
    v = np.zeros_like(r)
    for _ in range(sweeps):
        old = v.copy()
        for i in range(len(r)):
            g = r[i] - A[i] @ v + A[i, i] * v[i]
            v[i] = (g - cp[i] if g > cp[i] else g + cm[i] if g < -cm[i] else 0.0) / A[i, i]
        if np.max(np.abs(v - old)) <= 1e-15 * (1 + np.max(np.abs(v))):
            break
    return v
