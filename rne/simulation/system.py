"""The arm as a dynamical system: ``qdd = f(t, q, qd)`` for the integrators.

`System` evaluates the applied torque (None, constant, or a callback), the
forward dynamics (chosen once by the policy: the model's kernel or the
reference path), and the powers the work integrals need, on sequences of
scalars: Python floats for one float64 arm (no NumPy call per evaluation
beyond the torque callback's arrays), NumPy rows ``(N,)`` for a batch.
"""

from __future__ import annotations

import math

import numpy as np

from ..algorithms.rnea import friction
from ..dynamics import on_floats, on_rows, singular_error
from ..numbers import FLOATS, ROWS, Singular

__all__ = ["System", "BLOWN_UP"]

#: Joint positions beyond this [rad or m] are a blow-up, not a motion: a mass
#: matrix that turns singular there is the integration's failure.
BLOWN_UP = 1e6


class System:
    """``(t, q, qd) -> (qdd, tau, power)`` of one model under one torque law.

    Parameters
    ----------
    model : Model
    torque : None, array_like of shape (..., n), or callable
        ``torque(t, q, qd) -> tau`` gets arrays of shape ``shape + (n,)``;
        a constant and a callback's result follow one rule (`checked_torque`).
    shape : tuple
        Batch shape of the state (``()`` for one arm).
    dtype : numpy dtype
    method : str
        For the messages.
    name : str
        The torque argument's name, for the messages.

    Attributes
    ----------
    floats : bool
        One float64 arm: scalars are Python floats; else NumPy rows.
    nfev : int
        Dynamics evaluations so far.
    advice : str or None
        What to do should the integration blow up (set by
        `rne.simulation.guards.check_stability`); the blow-up error says it.
    """

    def __init__(self, model, torque, shape, dtype, method, name="torque"):
        self.model, self.shape, self.dtype, self.method = model, shape, np.dtype(dtype), method
        self.n = n = model.n
        self.size = int(np.prod(shape, dtype=np.int64))
        self.floats = shape == () and self.dtype == np.float64
        self.numbers = FLOATS if self.floats else ROWS
        self.constants = model.constants
        self.friction = self.constants.has_friction
        self.nfev = 0
        self.advice = None
        self.callback = callable(torque)
        if self.callback:
            self._user = torque
        else:
            tau = np.zeros(shape + (n,), self.dtype) if torque is None else self.checked_torque(torque, name)
            self._constant = self._scalars(tau)
        self._fd = on_floats("fd", model) if self.floats else on_rows("fd", model, self.size, self.dtype)

    # ------------------------------------------------------------------ layout
    def _scalars(self, x):
        """``(..., n)`` array -> n scalars (floats, or rows of the flattened batch)."""
        x = np.asarray(x, self.dtype)
        return x.tolist() if self.floats else list(np.ascontiguousarray(x.reshape(self.size, -1).T))

    def array(self, xs):
        """n scalars -> an array of shape ``shape + (n,)``."""
        if self.floats:
            return np.array(xs, float)
        out = np.empty((len(xs), self.size), self.dtype)
        for i, x in enumerate(xs):
            out[i] = x
        return out.T.reshape(self.shape + (len(xs),))

    # ------------------------------------------------------------------ evaluation
    def torque(self, t, q, qd):
        """The applied torque, n scalars (a callback gets and returns arrays, checked)."""
        if not self.callback:
            return self._constant
        return self._scalars(self.checked_torque(self._user(t, self.array(q), self.array(qd)), "torque callback", t))

    def checked_torque(self, value, name, t=None):
        """The one rule for an applied torque, a constant or a callback's result (at time ``t``).

        It has shape ``(n,)`` (the same for every arm of a batch) or one that
        broadcasts to the batch's ``shape + (n,)`` without changing it; a
        scalar is not broadcast to the joints.  Returns it broadcast to
        ``shape + (n,)``; else a TypeError (not real numbers) or a ValueError
        (shape, NaN or inf) naming ``name``.
        """
        n, full = self.n, self.shape + (self.n,)
        verb, at = ("return", f" at t = {float(t):g} s") if t is not None else ("have", "")
        try:
            tau = np.asarray(value)
        except (ValueError, TypeError):
            tau = np.asarray(value, dtype=object)
        if tau.dtype == object or tau.dtype.kind not in "iuf":
            raise TypeError(f"{name} must {verb} a real array of shape ({n},), got {value!r}{at}")
        if tau.shape != full:
            try:
                ok = tau.ndim > 0 and tau.shape[-1] == n and np.broadcast_shapes(tau.shape, full) == full
            except ValueError:
                ok = False
            if not ok:
                allowed = f"({n},)" if full == (n,) else f"({n},) or {full} (one row per arm)"
                raise ValueError(f"{name} must {verb} shape {allowed}: one value per joint, a scalar is not "
                                 f"broadcast; got shape {tau.shape}{at}")
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"{name} {'returned' if t is not None else 'contains'} NaN or inf{at}")
        return np.broadcast_to(tau, full)

    def __call__(self, t, x):
        """The rate of the flat state ``x = (q, qd, w)``: ``(dx, (qdd, tau))``.

        ``dx = (qd, qdd, power)`` with ``power = (qd . tau, qd . F(qd))`` [W].
        """
        n = self.n
        q, qd = x[:n], x[n:2 * n]
        self.check(t, x)
        tau = self.torque(t, q, qd)
        try:
            acc = self._fd(q, qd, tau)
        except Singular as err:
            state = self.array(q).reshape(-1, n)[err.index or 0]
            big = float(np.max(np.abs(state)))
            if t > 0 and big > BLOWN_UP:                            # M lost its definiteness in a blow-up
                raise self.blow_up(t, f"joint positions up to {big:.3g} and a singular mass matrix") from None
            raise singular_error(self.model, state) from None
        self.nfev += 1
        return [*qd, *acc, *self.power(qd, tau)], (acc, tau)

    def state(self, q, qd):
        """The flat state ``(q, qd, w = 0)`` of arrays ``shape + (n,)``."""
        return [*self._scalars(q), *self._scalars(qd), *self._scalars(np.zeros(self.shape + (2,)))]

    def arrays(self, t, q, qd):
        """`__call__` on arrays ``shape + (n,)``: ``(qdd, tau, power)``, power ``shape + (2,)``."""
        dx, (acc, tau) = self(t, self.state(q, qd))
        return self.array(acc), self.array(tau), self.array(dx[2 * self.n:])

    def torque_array(self, t, q, qd):
        """`torque` on arrays ``shape + (n,)``."""
        return self.array(self.torque(t, self._scalars(q), self._scalars(qd)))

    def power(self, qd, tau, F=None):
        """``(qd . tau, qd . F)`` [W]; ``F`` defaults to the friction torque at ``qd``."""
        p_tau = sum(v * u for v, u in zip(qd, tau))
        if F is None and not self.friction:
            return [p_tau, 0.0 * p_tau]
        F = friction(self.constants, qd, self.numbers) if F is None else F
        return [p_tau, sum(v * f for v, f in zip(qd, F))]

    def check(self, t, x):
        """Raise FloatingPointError when the state ``x`` is no longer finite (a blow-up)."""
        if self.floats:
            if math.isfinite(sum(x)):
                return
        elif all(np.all(np.isfinite(xi)) for xi in x):
            return
        raise self.blow_up(t, "non-finite state")

    def blow_up(self, t, what):
        """The FloatingPointError of a blow-up at time ``t``, with `advice`."""
        return FloatingPointError(
            f"the {self.method!r} integration blew up ({what} at t = {float(t):.4g} s): "
            "its step is beyond the stability limit of the closed loop's damping or stiffness; "
            + (self.advice or "use a smaller dt, or method='Radau' or 'BDF' (implicit and adaptive)"))
