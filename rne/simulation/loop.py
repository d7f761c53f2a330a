"""The fixed-step loop: every fixed-step simulation runs `fixed_span`.

It is written in the subset of Python that numba compiles, on NumPy arrays:
the pure path runs it as it is (with a step function on Python floats or on
NumPy rows), and the compiled tier runs the very same function compiled, with
a compiled step: one compiled call per simulation, which releases the GIL.
An ensemble of arms runs `fixed_span_each` on a share of the arms per core,
from a pool of threads: one compiled call per core.  With the step
vectorized across arms (compiled tier only), a core's share runs
`fixed_span_lanes` instead: the same loop over blocks of arms, the step
called once per block.  A run that is watched (a progress display, a
wall-time cap) is cut into spans of steps, one call each, with the same
arithmetic and records.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fixed_steps", "fixed_span", "fixed_steps_each", "fixed_span_each", "fixed_span_lanes", "OK", "SINGULAR",
           "BLOWUP"]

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
    return fixed_span(step, x, u, torque, h, 0, steps, steps, stride, T, X, S, out, 0)


def fixed_span(step, x, u, torque, h, first, last, steps, stride, T, X, S, out, r):
    """Steps ``first .. last - 1`` of a run of ``steps`` steps (`fixed_steps` in spans).

    A run cut into spans, each a call, is the run in one call: the same
    arithmetic, the same records (a run that is watched -- a progress
    display, a wall-time cap -- reports between two spans).

    Parameters
    ----------
    step, x, u, torque, h, steps, stride, T, X, S, out
        As in `fixed_steps`.
    first, last : int
        The span of steps; the last sample is taken when ``last == steps``.
    r : int
        Records written by the spans before this one.

    Returns
    -------
    records, status, at
        As in `fixed_steps` (``at = last`` when the span finished).
    """
    m = x.shape[0]
    for k in range(first, last):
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
    if stride > 0 and last == steps:
        if not step(steps * h, 0.0, x, u, torque, out):
            return r, SINGULAR, steps
        T[r] = steps * h
        X[r] = x
        S[r] = out[m:]
        r += 1
    return r, OK, last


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
    status[:, :] = 0
    fixed_span_each(step, X0, U, torque, h, 0, steps, steps, stride, T, X, S, out, status)


def fixed_span_each(step, X0, U, torque, h, first, last, steps, stride, T, X, S, out, status):
    """`fixed_span` for each arm of an ensemble in turn (`fixed_steps_each` in spans).

    ``status`` (N, 3) carries each arm's records, status and step from span
    to span (zeros before the first); an arm that stopped is not advanced.
    """
    for j in range(X0.shape[0]):
        if status[j, 1] != OK:
            continue
        records, code, at = fixed_span(step, X0[j], U[j], torque, h, first, last, steps, stride, T, X[j], S[j], out,
                                       status[j, 0])
        status[j, 0] = records
        status[j, 1] = code
        status[j, 2] = at


def fixed_span_lanes(step, X0, U, h, first, last, steps, stride, T, X, S, status, x, u, out):
    """`fixed_span_each` with a step vectorized across arms: a block of ``W`` arms per call of ``step``.

    Parameters
    ----------
    step : callable
        ``step(t, h, x, u, out) -> int``: `fixed_steps`' step for the ``W``
        arms of a block at once, arm ``l`` in row ``l`` of ``x`` ``(W, m)``,
        ``u`` ``(W, n)`` and ``out`` ``(W, m + 2 n)``; returns the mask of
        the arms whose mass matrix was singular (bit ``l``).
    X0, U, h, first, last, steps, stride, T, X, S, status
        As in `fixed_span_each`.
    x, u, out : ndarray, shapes (W, m), (W, n) and (W, m + 2 n)
        Workspace: one block of arms.

    Notes
    -----
    An arm's arithmetic never depends on the arms beside it in the block,
    so its run is the same in any block (a last, partial one is padded with
    copies of its last arm).  An arm that stops stays in its block, not
    advanced and not recorded, until the block ends.
    """
    N, m, W = X0.shape[0], X0.shape[1], x.shape[0]
    for j in range(0, N, W):
        k = min(W, N - j)
        live = 0
        for lane in range(W):
            arm = j + min(lane, k - 1)
            x[lane] = X0[arm]
            u[lane] = U[arm]
            if lane < k and status[arm, 1] == OK:
                live |= 1 << lane
        began = live
        for i in range(first, last):
            if live == 0:
                break
            t = i * h
            singular = step(t, h, x, u, out)
            for lane in range(k):
                if not live >> lane & 1:
                    continue
                arm = j + lane
                total = 0.0                              # element loops: compiled, cheaper than slice copies
                for c in range(m):
                    total += out[lane, c]
                if singular >> lane & 1 or not np.isfinite(total):
                    status[arm, 1] = SINGULAR if singular >> lane & 1 else BLOWUP
                    status[arm, 2] = i
                    live &= ~(1 << lane)
                    continue
                if stride > 0 and i % stride == 0:
                    r = status[arm, 0]
                    T[r] = t
                    for c in range(m):
                        X[arm, r, c] = x[lane, c]
                    for c in range(S.shape[2]):
                        S[arm, r, c] = out[lane, m + c]
                    status[arm, 0] = r + 1
                for c in range(m):
                    x[lane, c] = out[lane, c]
        if stride > 0 and last == steps and live:
            singular = step(steps * h, 0.0, x, u, out)
            for lane in range(k):
                if live >> lane & 1:
                    arm = j + lane
                    if singular >> lane & 1:
                        status[arm, 1] = SINGULAR
                        status[arm, 2] = steps
                        live &= ~(1 << lane)
                        continue
                    r = status[arm, 0]
                    T[r] = steps * h
                    X[arm, r] = x[lane]
                    S[arm, r] = out[lane, m:]
                    status[arm, 0] = r + 1
        for lane in range(k):
            if began >> lane & 1:
                X0[j + lane] = x[lane]
                if live >> lane & 1:
                    status[j + lane, 2] = last
