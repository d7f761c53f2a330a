"""scipy's adaptive methods (``RK45``, ``DOP853``, ``Radau``, ``BDF``, ``LSODA``) through `solve_ivp`."""

from __future__ import annotations

import numpy as np

from .trajectory import Trajectory

__all__ = ["ADAPTIVE", "simulate_adaptive"]

ADAPTIVE = ("RK45", "DOP853", "Radau", "BDF", "LSODA")


def simulate_adaptive(dyn, q, qd, shape, steps, h, stride, method, rtol, atol):
    """Integrate a `rne.simulation.system.System` with `scipy.integrate.solve_ivp`.

    The work integrals ride along as two more state components; samples are
    taken at multiples of ``stride * h`` and at the end.

    Returns
    -------
    Trajectory
    """
    from scipy.integrate import solve_ivp

    n = dyn.model.n

    def rhs(t, y):
        y = y.reshape(shape + (2 * n + 2,))
        acc, _, power = dyn.arrays(t, y[..., :n], y[..., n:2 * n])
        return np.concatenate([y[..., n:2 * n], acc, power], axis=-1).ravel()

    t_eval = np.arange(0, steps + 1, stride) * h
    if t_eval[-1] != steps * h:
        t_eval = np.append(t_eval, steps * h)
    y0 = np.concatenate([q, qd, np.zeros(shape + (2,))], axis=-1).astype(float).ravel()
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(rhs, (0.0, steps * h), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"{method} failed: {sol.message}")
    nfev = dyn.nfev
    y = sol.y.T.reshape((len(sol.t),) + shape + (2 * n + 2,))
    qs, qds, w = y[..., :n], y[..., n:2 * n], y[..., 2 * n:]
    starts = [dyn.arrays(t, qi, qdi)[:2] for t, qi, qdi in zip(sol.t, qs, qds)]
    return Trajectory(
        t=sol.t, q=qs, qd=qds,
        qdd=np.array([a for a, _ in starts]),
        tau=np.array([np.broadcast_to(tau, shape + (n,)) for _, tau in starts]),
        model=dyn.model, method=method, work_tau=w[..., 0], work_friction=w[..., 1], nfev=nfev, dt=h,
    )
