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

from .._checks import named_tool, tool_pose
from ..algorithms.rnea import friction
from ..codegen import cache
from ..codegen.kernels import namespace
from ..engine import on_floats, on_rows, singular_error
from ..numbers import FLOATS, ROWS, Singular
from . import methods
from .steps import CALLBACK, CONSTANT, step_source, trace_step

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
    f_tool, f_ext : None, array_like or callable, optional
        External wrenches (see `rne.rnea`): ``f_tool`` (..., 6) exerted BY the
        end effector at ``tool``, ``f_ext`` (..., n, 6) ON the bodies, base
        axes; constant arrays or ``f(t, q, qd)`` returning them.  They enter
        the dynamics as the generalized force ``-(J_tool^T f_tool - sum_i J_i^T
        f_ext_i)`` (`load`), computed by the Newton-Euler recursion itself
        (kind ``wrench_*``).
    tool : array_like, shape (3,) or (4, 4), optional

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

    def __init__(self, model, torque, shape, dtype, method, name="torque", f_tool=None, f_ext=None, tool=None):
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
        given = (("f_tool", f_tool, (6,)), ("f_ext", f_ext, (n, 6)))
        self._wrenches = [(key, value, tail) for key, value, tail in given if value is not None]
        if tool is not None and f_tool is None:
            raise ValueError("tool locates f_tool, the wrench at the tool: pass f_tool too (or no tool)")
        if self._wrenches:
            self._wrenches = [(key, value if callable(value) else self._wrench_scalars(key, value, tail), tail)
                              for key, value, tail in self._wrenches]
            kind = "_".join(["wrench"] + [key for key, _, _ in self._wrenches])
            tool = named_tool(model, tool)
            options = () if tool is None or f_tool is None else (("tool", tuple(tool_pose(tool)[:3, 3].tolist())),)
            self._wrench = (on_floats(kind, model, options=options) if self.floats
                            else on_rows(kind, model, self.size, self.dtype, options=options))
        self.store = cache.of(model)

    # ------------------------------------------------------------------ the loop's step
    def loop_step(self, method):
        """``step(t, h, x, u, torque, out) -> True`` of an explicit method for `rne.simulation.loop.fixed_steps`.

        The traced step (`rne.simulation.steps`), emitted for Python floats
        (one float64 arm) or NumPy rows (a batch) and compiled once per model,
        method and torque mode; it calls this system's forward dynamics and
        torque.  A vanishing pivot raises `rne.numbers.Singular`.
        """
        if self._wrenches:                               # the wrenches' load goes through `__call__`
            rule = methods.TAYLOR.get(method) or methods.TABLEAUS[method]

            def general(t, h, x, _u, _torque, out):
                new, (acc, tau) = methods.step(rule, self, t, x.tolist() if self.floats else list(x), h, self.n)
                for i, r in enumerate([*new, *acc, *tau]):
                    out[i] = r
                return True
            return general
        mode = CALLBACK if self.callback else CONSTANT
        target = "python" if self.floats else "rows"

        def build():
            graph, outputs = trace_step(self.constants, method, mode)
            return compile(step_source(graph, outputs, target), f"<rne step {method} {mode} ({target})>", "exec")

        ns = {**namespace(target), "fd": self._fd}
        exec(self.store.memo(("step", method, mode, target), build), ns)
        py_step, u = ns["step"], self._constant if not self.callback else None
        if self.floats:
            def step(t, h, x, _u, torque, out):
                out[:] = py_step(t, h, x.tolist(), u, torque)
                return True
        else:
            def step(t, h, x, _u, torque, out):
                for i, r in enumerate(py_step(t, h, x, u, torque)):
                    out[i] = r
                return True
        return step

    def rigid_terms(self, q, qd):
        """``M`` and ``C qd + g`` at n scalars each, as arrays ``(N, n, n)`` and ``(N, n)`` (``N = 1`` for one arm)."""
        terms = self.store.memo(("rigid terms", self.floats, self.size, self.dtype.char), lambda: (
            (on_floats("mass", self.model), on_floats("rigid_bias", self.model)) if self.floats else
            (on_rows("mass", self.model, self.size, self.dtype),
             on_rows("rigid_bias", self.model, self.size, self.dtype))))
        n = self.n
        try:
            M, rigid = terms[0](q), terms[1](q, qd)
        except Singular as err:                         # pragma: no cover - M itself never pivots
            raise singular_error(self.model, self.array(q).reshape(-1, n)[err.index or 0]) from None
        M = np.asarray(M, float).reshape(-1, n * n) if self.floats else np.asarray(M).T
        rigid = np.asarray(rigid, float).reshape(-1, n) if self.floats else np.asarray(rigid).T
        return M.reshape(-1, n, n), rigid

    def state_array(self, q, qd):
        """The flat state ``(q, qd, w = 0)``: ``(2 n + 2,)`` for one arm, ``(2 n + 2, N)`` for a batch."""
        x = np.array(self.state(q, qd), self.dtype) if self.floats else np.stack(
            [np.broadcast_to(r, (self.size,)) for r in self.state(q, qd)]).astype(self.dtype)
        return x

    def records(self, X):
        """Records ``(R, m)`` or ``(R, m, N)`` -> ``(R, ...) + (m,)`` arrays of the batch shape."""
        if self.floats:
            return X
        return np.moveaxis(X, 1, -1).reshape((X.shape[0],) + self.shape + (X.shape[1],))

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

    def _wrench_scalars(self, key, value, tail, t=None):
        """A wrench array (a constant, or what a callback returned at ``t``), checked -> scalars."""
        full = self.shape + tail
        arr = np.asarray(value)
        if arr.dtype == object or arr.dtype.kind not in "iuf":
            raise TypeError(f"{key} must be a real array of shape {full}, got dtype {arr.dtype}")
        if arr.shape != full and arr.shape != tail:
            where = "" if t is None else " from its callback"
            raise ValueError(f"{key} must have shape {tail} or {full}{where}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{key} contains NaN or inf" + ("" if t is None else f" at t = {t:g}"))
        return self._scalars(np.broadcast_to(arr, full).reshape(self.shape + (-1,)))

    # ------------------------------------------------------------------ evaluation
    def torque(self, t, q, qd):
        """The applied torque, n scalars (a callback gets and returns arrays, checked)."""
        if not self.callback:
            return self._constant
        self.check(t, (*q, *qd))            # a blown-up state is the integration's fault, not the callback's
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
        u = self.load(t, q, qd, tau)
        try:
            acc = self._fd(q, qd, u)
        except Singular as err:
            raise self.singular(t, self.array(q).reshape(-1, n)[err.index or 0]) from None
        self.nfev += 1
        return [*qd, *acc, *self.power(qd, u)], (acc, tau)

    def load(self, t, q, qd, tau):
        """The generalized force the motion gets: ``tau`` plus the external wrenches' (n scalars).

        ``tau - wrench(q)`` with ``wrench = J_tool^T f_tool - sum_i J_i^T f_ext_i``;
        ``tau`` itself without wrenches.
        """
        if not self._wrenches:
            return tau
        Q = QD = None
        values = []
        for key, value, tail in self._wrenches:
            if callable(value):
                if Q is None:
                    Q, QD = self.array(q), self.array(qd)
                value = self._wrench_scalars(key, value(t, Q, QD), tail, t)
            values.append(value)
        return [u - w for u, w in zip(tau, self._wrench(q, *values))]

    def load_array(self, t, q, qd, tau):
        """`load` on arrays ``shape + (n,)``."""
        return self.array(self.load(t, self._scalars(q), self._scalars(qd), self._scalars(tau)))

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

    def singular(self, t, q, last=None):
        """The error of a singular mass matrix met at time ``t`` [s] at joint positions ``q`` (n,).

        A blow-up (FloatingPointError) when the run got there by diverging:
        ``t > 0`` and the positions beyond `BLOWN_UP`, or the mass matrix at
        ``last``, the last state the run accepted (n,), well conditioned, so
        that only a step's stage left the physical region; an overflow when a
        constant torque divided by the smallest eigenvalue of ``M`` there
        exceeds ``BLOWN_UP**2`` (a torque of 1e200 is no singular arm).  Else
        the arm's own singularity (ValueError from
        `rne.engine.singular_error`).
        """
        q = np.asarray(q, float)
        big = float(np.max(np.abs(q)))
        if t > 0 and big > BLOWN_UP:                            # M lost its definiteness in a blow-up
            return self.blow_up(t, f"joint positions up to {big:.3g} and a singular mass matrix")
        if last is not None and np.isfinite(last).all():
            M = np.asarray(on_floats("mass", self.model)(tuple(np.asarray(last, float).tolist())), float)
            eig = np.linalg.eigvalsh(M.reshape(self.n, self.n))
            constant = None if self.callback else getattr(self, "_constant", None)
            torque = 0.0 if constant is None else float(np.max(np.abs(np.asarray(constant, float)), initial=0.0))
            if eig[0] > 1e-9 * eig[-1] and torque / eig[0] > BLOWN_UP ** 2:       # a stage overflowed
                return FloatingPointError(
                    f"the {self.method!r} integration overflowed at t = {float(t):.4g} s: a torque of up to "
                    f"{torque:.3g} N m gives accelerations beyond {BLOWN_UP ** 2:.0e}; check the torque's units")
            if t > 0 and eig[0] > 1e-9 * eig[-1]:
                return self.blow_up(t, "a singular mass matrix inside a step from a regular state")
        return singular_error(self.model, q)

    def blowup(self, t, arm=None):
        """The error of a run whose state stopped being finite at time ``t`` (in ``arm``, an index of the batch)."""
        where = "" if arm is None else f" in arm {tuple(int(i) for i in arm)} of the batch" if len(arm) > 1 else \
            f" in arm {int(arm[0])} of the batch"
        return self.blow_up(t, "non-finite state" + where)
