"""The fixed-step loop: every fixed-step simulation runs this one function.

It is written in the subset of Python that numba compiles, on NumPy arrays:
the pure path runs it as it is (with a step function on Python floats or on
NumPy rows), and the compiled tier runs the very same function compiled, with
a compiled step: one compiled call per simulation, which releases the GIL.
An ensemble of arms runs `fixed_steps_each` on a share of the arms per core,
from a pool of threads: one compiled call per core.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fixed_steps", "fixed_steps_each", "OK", "SINGULAR", "BLOWUP"]

#: Status of a run: finished, a singular mass matrix, a non-finite state.
OK, SINGULAR, BLOWUP = 0, 1, 2


def fixed_steps(step, x, u, torque, h, steps, stride, T, X, S, out):
    """Advance ``x`` by ``steps`` steps of ``h`` seconds, recording every ``stride``.

    Parameters
    ----------
    step : callable
        ``step(t, h, x, u, torque, out) -> bool``: writes the state after
        the step into ``out[:m]`` and ``(qdd, tau)`` at its start into
        ``out[m:]``; False for a singular mass matrix.  ``h = 0`` evaluates
        the dynamics at ``x`` (for the last sample).
    x : ndarray, shape (m,) or (m, N)
        The flat state ``(q, qd, w)``; advanced in place.
    u : ndarray
        The constant torque (unused by a step that calls ``torque``).
    torque : callable
        The torque callback, passed on to ``step``.
    h : float
    steps : int
    stride : int
        Record at steps ``0, stride, 2 stride, ...`` and after the last one; 0
        records nothing.
    T, X, S : ndarray
        The records: times ``(R,)``, states ``(R, m, ...)``, ``(qdd, tau)``
        ``(R, 2 n, ...)``.
    out : ndarray, shape (m + 2 n, ...)
        Workspace.

    Returns
    -------
    records : int
    status : int
        `OK`, `SINGULAR` or `BLOWUP`.
    at : int
        The step where the run stopped (``steps`` when it finished).
    """
    m = x.shape[0]
    r = 0
    for k in range(steps):
        t = k * h
        if not step(t, h, x, u, torque, out):
            return r, SINGULAR, k
        if not np.isfinite(out[:m].sum()):              # a sum: no temporary array per step
            return r, BLOWUP, k
        if stride > 0 and k % stride == 0:
            T[r] = t
            X[r] = x
            S[r] = out[m:]
            r += 1
        x[:] = out[:m]
    if stride > 0:
        if not step(steps * h, 0.0, x, u, torque, out):
            return r, SINGULAR, steps
        T[r] = steps * h
        X[r] = x
        S[r] = out[m:]
        r += 1
    return r, OK, steps


def fixed_steps_each(step, X0, U, torque, h, steps, stride, T, X, S, out, status):
    """`fixed_steps` for each arm of an ensemble in turn.

    Parameters
    ----------
    step, torque, h, steps, stride, out
        As in `fixed_steps` (one arm's).
    X0 : ndarray, shape (N, m)
        The arms' flat states; each advanced in place.
    U : ndarray, shape (N, n)
        Their constant torques.
    T : ndarray, shape (R,)
        The record times (the same for every arm).
    X, S : ndarray, shape (N, R, m) and (N, R, 2 n)
        Arm ``j``'s records go to ``X[j]``, ``S[j]``.
    status : ndarray of int64, shape (N, 3)
        Per arm, what `fixed_steps` returns: records, status, the step it stopped at.
    """
    for j in range(X0.shape[0]):
        records, code, at = fixed_steps(step, X0[j], U[j], torque, h, steps, stride, T, X[j], S[j], out)
        status[j, 0] = records
        status[j, 1] = code
        status[j, 2] = at
