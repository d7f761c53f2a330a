"""Linearization of the arm's state equation, in continuous time or over one step.

The state is ``x = (q, qd)``, the input ``u = tau``, the state equation
``xdot = f(x, u) = (qd, forward_dynamics(q, qd, tau))``.  Its Jacobians
``A = df/dx`` and ``B = df/du`` come from the exact derivatives of the
forward dynamics (`rne.derivatives`).  For a fixed-step method the discrete
map ``x_{k+1} = Phi(x_k, u_k)`` of one step (``tau`` held over the step, as
in `rne.update`) is differentiated exactly as well: the method's own step
(`rne.simulation.methods.step`) runs on *jets*, every state component carried
as one array ``[value, d value / d(q, qd, tau)]``; the step combines the
components linearly, and each evaluation of the rate supplies the exact
derivatives of ``qdd`` at its stage.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .._checks import Batch, check_model, choice, positive
from ..derivatives import forward_dynamics_derivatives
from ..dynamics import forward_dynamics
from .methods import TABLEAUS, TAYLOR, step
from .._typing import FloatArray

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["linearize", "DISCRETE"]

#: The methods whose one-step map `linearize` differentiates.
DISCRETE = (*TAYLOR, *TABLEAUS)


def linearize(model: Model, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, gravity: ArrayLike | None = None,
              dt: float | None = None, method: str = "rk4") -> tuple[FloatArray, FloatArray]:
    """Jacobians ``(A, B)`` of the state equation at ``(q, qd, tau)``, x = (q, qd).

    Continuous time (``dt`` None)::

        A = [[0, I], [dqdd/dq, dqdd/dqd]],    B = [[0], [M^-1]]

    so that ``d(dx)/dt = A dx + B du`` near the point.  With ``dt``, the
    discrete map of one step of ``method`` instead: ``dx_{k+1} = A dx_k + B du_k``
    for ``x_{k+1} = update(model, tau, dt, q, qd, dt=dt, method=method)``.
    The point need not be an equilibrium.  Friction as in
    `rne.rnea_derivatives` (Coulomb friction contributes zero).

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
        Joint positions [rad or m] and velocities [rad/s or m/s].
    tau : array_like, shape (..., n)
        Joint torques [N m or N].
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    dt : float, optional
        Step [s] of the discrete map; None for continuous time.
    method : {'rk4', 'midpoint', 'euler', 'semi_implicit_euler'}
        The fixed-step method of the discrete map (see `rne.simulate`);
        ``implicit_damping`` has no smooth one-step map with Coulomb friction
        and is not offered.

    Returns
    -------
    A : ndarray, shape (..., 2 n, 2 n)
        Continuous time: [1/s and the matching units]; discrete: dimensionless.
    B : ndarray, shape (..., 2 n, n)

    Examples
    --------
    Craig's 3-link arm upright (an unstable equilibrium):

    >>> m = rne.models.craig3()
    >>> up = np.array([np.pi / 2, 0, 0])
    >>> A, B = rne.linearize(m, up, np.zeros(3), rne.gravity_torques(m, up))
    >>> np.linalg.eigvals(A).real.max() > 0
    True
    """
    b = Batch(check_model(model), q=q, qd=qd, tau=tau)
    choice("method", method, set(DISCRETE))
    n, dtype = model.n, b.dtype
    Q, V, U = (b.joints(b[k]) for k in ("q", "qd", "tau"))
    if dt is None:
        dq, dqd, du = forward_dynamics_derivatives(model, Q, V, U, gravity)
        A = np.zeros(b.shape + (2 * n, 2 * n), dtype)
        B = np.zeros(b.shape + (2 * n, n), dtype)
        A[..., :n, n:] = np.eye(n, dtype=dtype)
        A[..., n:, :n], A[..., n:, n:], B[..., n:, :] = dq, dqd, du
        return A, B
    h = positive("dt", dt)
    rule = TAYLOR.get(method) or TABLEAUS[method]
    flat = [x.reshape(-1, n) for x in (Q, V, U)]
    A, B = _step_jacobians(model, *flat, gravity, h, rule)  # type: ignore[call-arg]  # flat: three arrays
    return A.reshape(b.shape + A.shape[1:]), B.reshape(b.shape + B.shape[1:])


def _step_jacobians(model, q, qd, tau, gravity, h, rule):
    """``(dPhi/dx, dPhi/du)`` of one step, each ``(N, 2 n, .)``, for ``(N, n)`` arrays."""
    N, n = q.shape
    seeds = np.eye(3 * n, dtype=q.dtype)                 # directions: (q, qd, tau)

    def jets(values, start):
        return [np.concatenate([values[:, i, None], np.broadcast_to(seeds[start + i], (N, 3 * n))], axis=1)
                for i in range(n)]

    zero = np.zeros((N, 1 + 3 * n), q.dtype)             # the work integrals: not differentiated
    dtau = np.broadcast_to(seeds[2 * n:], (N, n, 3 * n))

    def rate(t, y):
        Q, V = (np.stack([c[:, 0] for c in part], axis=-1) for part in (y[:n], y[n:2 * n]))
        T = np.stack([c[:, 1:] for c in y[:2 * n]], axis=1)                  # (N, 2 n, 3 n)
        acc = forward_dynamics(model, Q, V, tau, gravity)
        dq, dqd, du = forward_dynamics_derivatives(model, Q, V, tau, gravity)
        dacc = dq @ T[:, :n] + dqd @ T[:, n:] + du @ dtau                   # the chain rule, (N, n, 3 n)
        a = [np.concatenate([acc[:, i, None], dacc[:, i]], axis=1) for i in range(n)]
        return [*y[n:2 * n], *a, zero, zero], (a, None)

    x, _ = step(rule, rate, 0.0, jets(q, 0) + jets(qd, n) + [zero, zero], h, n)
    J = np.stack([c[:, 1:] for c in x[:2 * n]], axis=1)                     # (N, 2 n, 3 n)
    return J[..., :2 * n], J[..., 2 * n:]
