"""scipy's adaptive methods (``RK45``, ``DOP853``, ``Radau``, ``BDF``, ``LSODA``) through `solve_ivp`.

The implicit ones (``Radau``, ``BDF``, and ``LSODA`` when it switches to its
stiff method) get the exact Jacobian of the state equation (`state_jacobian`)
instead of building it from finite differences of the dynamics.
"""

from __future__ import annotations

import numpy as np

from ..derivatives import forward_dynamics_derivatives
from ..dynamics import friction_torques
from ..engine import QUIET
from .progress import Progress, Watch, limit_error
from .trajectory import Trajectory

__all__ = ["ADAPTIVE", "IMPLICIT", "simulate_adaptive", "state_jacobian"]

ADAPTIVE = ("RK45", "DOP853", "Radau", "BDF", "LSODA")

#: The adaptive methods that use a Jacobian.
IMPLICIT = ("Radau", "BDF", "LSODA")


def state_jacobian(dyn, t, y):
    """The exact Jacobian of the rate of ``y = (q, qd, W_tau, W_friction)``, per arm.

    Rows ``q``: ``d qd / d qd = I``; rows ``qd``: the exact derivatives of the
    forward dynamics (`rne.forward_dynamics_derivatives`); rows of the work
    integrals: ``d(qd . tau) = tau^T dqd (+ qd^T dtau)`` and ``d(qd . F) =
    (F + qd viscous)^T dqd``; nothing depends on the work integrals (zero
    columns).  A torque callback ``torque(t, q, qd)`` is the user's own
    function: its derivatives (and through them those of ``qdd``) are taken by
    forward differences of the callback alone.

    Parameters
    ----------
    dyn : rne.simulation.system.System
    t : float
    y : ndarray, shape (..., 2 n + 2)

    Returns
    -------
    ndarray, shape (..., 2 n + 2, 2 n + 2)
    """
    n = dyn.n
    q, qd = y[..., :n], y[..., n:2 * n]
    tau = dyn.torque_array(t, q, qd)
    dq, dqd, du = forward_dynamics_derivatives(dyn.model, q, qd, tau)
    J = np.zeros(y.shape + (y.shape[-1],))
    J[..., :n, n:2 * n] = np.eye(n)
    J[..., n:2 * n, :n], J[..., n:2 * n, n:2 * n] = dq, dqd
    J[..., 2 * n, n:2 * n] = tau
    if dyn.friction:
        J[..., 2 * n + 1, n:2 * n] = friction_torques(dyn.model, qd) + qd * dyn.model.viscous
    if dyn.callback:
        x = y[..., :2 * n]
        for j in range(2 * n):                         # forward differences of the torque law
            step = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(x[..., j]))
            xj = x.copy()
            xj[..., j] += step
            dtau = (dyn.torque_array(t, xj[..., :n], xj[..., n:]) - tau) / step[..., None]
            J[..., n:2 * n, j] += np.einsum("...ik,...k->...i", du, dtau)
            J[..., 2 * n, j] += np.einsum("...k,...k->...", qd, dtau)
    return J


def simulate_adaptive(dyn, q, qd, shape, steps, h, stride, method, rtol, atol, jacobian=True, progress=None,
                      max_steps=None, max_seconds=None):
    """Integrate a `rne.simulation.system.System` with `scipy.integrate.solve_ivp`.

    The work integrals ride along as two more state components; samples are
    taken at multiples of ``stride * h`` and at the end.  ``jacobian``: pass
    the implicit methods (`IMPLICIT`) the exact Jacobian (`state_jacobian`;
    block diagonal, sparse, for a batch); False leaves it to scipy's finite
    differences.  ``progress`` (`rne.simulation.progress.Progress`),
    ``max_steps`` and ``max_seconds`` watch the run through a terminal event
    (`rne.simulation.progress.Watch`), which leaves the steps as they are.

    Returns
    -------
    Trajectory

    Raises
    ------
    rne.simulation.progress.LimitError
        ``max_steps`` steps or ``max_seconds`` seconds before the end; with
        the trajectory up to the time reached.
    """
    from scipy.integrate import solve_ivp

    n = dyn.model.n
    size = 2 * n + 2
    options = {}
    if jacobian and method in IMPLICIT:
        sparse = method != "LSODA"                     # LSODA takes dense Jacobians only

        def jac(t, y):
            J = state_jacobian(dyn, t, y.reshape(shape + (size,)))
            return J if shape == () else _block_diagonal(J.reshape(-1, size, size), sparse)

        options["jac"] = jac

    def rhs(t, y):
        y = y.reshape(shape + (2 * n + 2,))
        acc, _, power = dyn.arrays(t, y[..., :n], y[..., n:2 * n])
        return np.concatenate([y[..., n:2 * n], acc, power], axis=-1).ravel()

    t_eval = np.arange(0, steps + 1, stride) * h
    if t_eval[-1] != steps * h:
        t_eval = np.append(t_eval, steps * h)
    y0 = np.concatenate([q, qd, np.zeros(shape + (2,))], axis=-1).astype(float).ravel()
    watch = None
    if (progress is not None and progress.enabled) or max_steps is not None or max_seconds is not None:
        watch = options["events"] = Watch(progress or Progress("", 1.0, False), max_steps, max_seconds)
    try:
        with np.errstate(**QUIET):
            sol = solve_ivp(rhs, (0.0, steps * h), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, **options)
    finally:
        if progress is not None:
            progress.close(watch.stop if watch is not None and watch.stop is not None else None)
    if not sol.success:
        raise RuntimeError(f"{method} failed: {sol.message}")
    nfev = dyn.nfev
    y = sol.y.T.reshape((len(sol.t),) + shape + (2 * n + 2,))
    qs, qds, w = y[..., :n], y[..., n:2 * n], y[..., 2 * n:]
    starts = [dyn.arrays(t, qi, qdi)[:2] for t, qi, qdi in zip(sol.t, qs, qds)]
    tr = Trajectory(
        t=sol.t, q=qs, qd=qds,
        qdd=np.array([a for a, _ in starts]),
        tau=np.array([np.broadcast_to(tau, shape + (n,)) for _, tau in starts]),
        model=dyn.model, method=method, work_tau=w[..., 0], work_friction=w[..., 1], nfev=nfev, dt=h,
        njev=sol.njev if method in IMPLICIT else None,
    )
    if watch is not None and watch.stop is not None and watch.stop < steps * h:
        raise limit_error(method, watch, steps * h, tr)
    return tr


def _block_diagonal(blocks, sparse):
    """``(N, m, m)`` blocks -> the ``(N m, N m)`` block-diagonal matrix (sparse BSR, or dense)."""
    N, m, _ = blocks.shape
    if not sparse:
        out = np.zeros((N * m, N * m))
        for k in range(N):
            out[k * m:(k + 1) * m, k * m:(k + 1) * m] = blocks[k]
        return out
    from scipy.sparse import bsr_matrix

    return bsr_matrix((blocks, np.arange(N), np.arange(N + 1)), shape=(N * m, N * m))
