"""Exact derivatives of the dynamics: the public functions.

``tau = rnea(q, qd, qdd)`` and ``qdd = forward_dynamics(q, qd, tau)`` are
differentiated exactly, by forward-mode dual numbers run through the very
recursions that compute them (`rne.algorithms.derivatives`): no finite
differences, no second implementation to keep in step.  The derivatives agree
with Pinocchio's analytical ``computeRNEADerivatives`` and
``computeABADerivatives`` to rounding.

Friction: the viscous term contributes ``diag(viscous)`` to ``d tau / d qd``;
Coulomb friction is constant away from ``qd = 0`` (derivative zero) and jumps
at ``qd_i = 0``, where it has no derivative: there the value returned is that
of the friction held at its value (zero), i.e. ``viscous`` alone.  Armature
enters ``d tau / d qdd = M``, gravity ``d tau / d q``.

Each call is *check, choose, run* like `rne.dynamics`: the model's generated
kernel (straight-line code of the dual-number recursion, structurally zero
derivatives folded away) where it pays, else the reference path.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from . import engine
from ._checks import one_state_again
from .model import Model
from ._typing import FloatArray

__all__ = ["rnea_derivatives", "forward_dynamics_derivatives"]


def _split(out):
    """``(..., k, n, n)`` -> a tuple of ``k`` arrays ``(..., n, n)``."""
    return tuple(out[..., k, :, :] for k in range(out.shape[-3]))


def rnea_derivatives(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: ArrayLike | None = None,
                     kernel: bool | None = None) -> tuple[FloatArray, FloatArray]:
    """Exact partial derivatives of inverse dynamics, ``d tau / d q`` and ``d tau / d qd``.

    ``tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)`` as in `rne.rnea`; its
    derivative by ``qdd`` is ``M`` (`rne.mass_matrix`).

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
        Joint positions [rad or m], velocities [rad/s or m/s] and
        accelerations [rad/s^2 or m/s^2].  Leading shapes broadcast.
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    kernel : bool, optional
        As for `rne.rnea`: None lets `rne` choose, False takes the reference
        path (the dual-number recursion on NumPy rows), True the generated kernel.

    Returns
    -------
    dtau_dq : ndarray, shape (..., n, n)
        ``dtau_dq[..., i, j] = d tau_i / d q_j`` [N m/rad, N/m ...].
    dtau_dqd : ndarray, shape (..., n, n)
        ``d tau_i / d qd_j``, viscous friction on the diagonal; Coulomb
        friction contributes zero (also at ``qd_i = 0``, where it jumps).

    Examples
    --------
    >>> m = rne.models.puma560()
    >>> dq, dqd = rne.rnea_derivatives(m, rne.models.puma560.qn, np.zeros(6), np.zeros(6))
    >>> dq.shape
    (6, 6)
    """
    if gravity is None and kernel is not False:                                     # the one-state fast path
        run = engine.one_state(model, "rnea_derivatives")
        out = run(q, qd, qdd)
        if out is None:
            out = one_state_again(run, q, qd, qdd)
        if out is not None:
            return _split(out)
    return _split(engine.evaluate("rnea_derivatives", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd)))



def forward_dynamics_derivatives(model: Model, q: ArrayLike, qd: ArrayLike, tau: ArrayLike,
                                 gravity: ArrayLike | None = None,
                                 kernel: bool | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact partial derivatives of forward dynamics ``qdd = M^-1 (tau - h(q, qd))``.

    At ``qdd = forward_dynamics(q, qd, tau)``, differentiating
    ``rnea(q, qd, qdd) = tau``::

        dqdd/dq = -M^-1 dtau/dq,    dqdd/dqd = -M^-1 dtau/dqd,    dqdd/dtau = M^-1

    solved with the sparse ``L^T D L`` factorization of ``M`` (armature
    included).  Friction as in `rnea_derivatives`.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
        Joint positions [rad or m] and velocities [rad/s or m/s].
    tau : array_like, shape (..., n)
        Applied joint torques [N m or N].
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea_derivatives`.

    Returns
    -------
    dqdd_dq, dqdd_dqd, dqdd_dtau : ndarray, shape (..., n, n)
        ``[..., i, j]`` is the derivative of ``qdd_i`` by ``q_j``, ``qd_j``,
        ``tau_j``; ``dqdd_dtau = M^-1`` (symmetric to rounding).

    Raises
    ------
    ValueError
        If ``M`` is singular at some state (as `rne.forward_dynamics`).
    """
    if gravity is None and kernel is not False:                                     # the one-state fast path
        run = engine.one_state(model, "fd_derivatives")
        out = run(q, qd, tau)
        if out is None:
            out = one_state_again(run, q, qd, tau)
        if out is not None:
            return _split(out)
    return _split(engine.evaluate("fd_derivatives", model, gravity, kernel, dict(q=q, qd=qd, tau=tau)))

