"""The fixed-step loop: every fixed-step simulation runs this one function."""

from __future__ import annotations

__all__ = ["fixed_steps"]


def fixed_steps(step, evaluate, state, h, steps, stride, record):
    """Advance ``state`` by ``steps`` steps of ``h`` seconds, recording every ``stride``.

    Parameters
    ----------
    step : callable
        ``step(t, state, h) -> (state', start)``, ``start`` the ``(qdd, tau)``
        at the beginning of the step.
    evaluate : callable
        ``evaluate(t, state) -> (qdd, tau)``, for the last sample.
    state : object
        Whatever ``step`` works on (here ``(q, qd, w)``).
    h : float
        Step [s].
    steps : int
    stride : int
        Record at steps ``0, stride, 2 stride, ...`` and after the last step; 0
        records nothing.
    record : callable
        ``record(t, state, start)``.

    Returns
    -------
    The state after the last step.
    """
    for k in range(steps):
        new, start = step(k * h, state, h)
        if stride and k % stride == 0:
            record(k * h, state, start)
        state = new
    if stride:
        record(steps * h, state, evaluate(steps * h, state))
    return state
