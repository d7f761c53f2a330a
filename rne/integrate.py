"""Simulation: Craig's UPDATE procedure and `simulate`, with integrators as data.

The state is ``(q, qd)``; the dynamics are ``qdd = forward_dynamics(q, qd, tau)``.
Fixed-step methods:

* ``"euler"`` -- Craig sec. 6.12: ``qd' = qd + qdd h``, ``q' = q + qd h + qdd h^2 / 2``
  (first order);
* ``"semi_implicit_euler"`` -- ``qd' = qd + qdd h``, ``q' = q + qd' h``
  (first order, symplectic: bounded energy error for conservative arms);
* ``"midpoint"``, ``"rk4"`` -- explicit Runge-Kutta methods given by their
  Butcher tableaus (`TABLEAUS`), orders 2 and 4, run by one generic step.

`simulate` also takes scipy's adaptive methods (``"RK45"``, ``"DOP853"``,
``"Radau"``, ``"BDF"``, ``"LSODA"``) through `scipy.integrate.solve_ivp`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._checks import Batch, check_model, choice, positive
from . import kernels as _kernels
from .dynamics import energy as _energy, forward_dynamics

__all__ = ["Tableau", "TABLEAUS", "METHODS", "ADAPTIVE", "update", "simulate", "Trajectory"]


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau of an explicit Runge-Kutta method.

    Attributes
    ----------
    A : tuple of tuples
        Stage coefficients, strictly lower triangular, ``(s, s)``.
    b : tuple
        Weights, ``(s,)``; they sum to 1.
    c : tuple
        Nodes, ``(s,)``; ``c_i = sum_j A_ij``.
    order : int
    """

    A: tuple
    b: tuple
    c: tuple
    order: int


TABLEAUS = {
    "midpoint": Tableau(A=((0, 0), (0.5, 0)), b=(0, 1), c=(0, 0.5), order=2),
    "rk4": Tableau(
        A=((0, 0, 0, 0), (0.5, 0, 0, 0), (0, 0.5, 0, 0), (0, 0, 1, 0)),
        b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
        c=(0, 0.5, 0.5, 1),
        order=4,
    ),
}

#: Position update ``q' = q + h qd + theta h^2 qdd`` of the one-evaluation methods,
#: written as ``q' = q + h (qd + theta' h qdd)`` with theta' = 1/2 (Craig) or 1.
_ONE_STEP = {"euler": 0.5, "semi_implicit_euler": 1.0}

#: Order of every fixed-step method.
METHODS = {"euler": 1, "semi_implicit_euler": 1, **{k: t.order for k, t in TABLEAUS.items()}}
ADAPTIVE = ("RK45", "DOP853", "Radau", "BDF", "LSODA")


def _rk_step(tab, f, t, q, qd, h):
    """One explicit Runge-Kutta step; also returns ``f`` at the start state."""
    kq, kv = [], []
    for i, ci in enumerate(tab.c):
        qi, vi = q, qd
        for j, a in enumerate(tab.A[i][:i]):
            if a:
                qi, vi = qi + (h * a) * kq[j], vi + (h * a) * kv[j]
        acc, tau = f(t + ci * h, qi, vi)
        if i == 0:
            start = (acc, tau)
        kq.append(vi)
        kv.append(acc)
    q = q + h * sum(bi * k for bi, k in zip(tab.b, kq) if bi)
    qd = qd + h * sum(bi * k for bi, k in zip(tab.b, kv) if bi)
    return q, qd, start


def _euler_step(theta, f, t, q, qd, h):
    acc, tau = f(t, q, qd)
    return q + h * (qd + (theta * h) * acc), qd + h * acc, (acc, tau)


def _stepper(method):
    choice("method", method, set(METHODS))
    if method in _ONE_STEP:
        theta = _ONE_STEP[method]
        return lambda f, t, q, qd, h: _euler_step(theta, f, t, q, qd, h)
    tab = TABLEAUS[method]
    return lambda f, t, q, qd, h: _rk_step(tab, f, t, q, qd, h)


def _torque_function(model, torque, shape, dtype, name):
    """``torque(t, q, qd) -> tau`` from None, an array or a callable, checked."""
    n = model.n
    if torque is None:
        zero = np.zeros(shape + (n,), dtype)
        return lambda t, q, qd: zero
    if callable(torque):
        def checked(t, q, qd):
            tau = np.asarray(torque(t, q, qd))
            if tau.dtype == object or tau.dtype.kind not in "iuf":
                raise TypeError(f"torque callback must return a real array, got dtype {tau.dtype}")
            try:
                ok = np.broadcast_shapes(tau.shape, shape + (n,)) == shape + (n,)
            except ValueError:
                ok = False
            if not ok:
                raise ValueError(f"torque callback must return shape {shape + (n,)}, got {tau.shape}")
            if not np.all(np.isfinite(tau)):
                raise ValueError(f"torque callback returned NaN or inf at t = {t:g}")
            return tau
        return checked
    given = Batch(model, **{name: torque})
    try:
        ok = np.broadcast_shapes(given.shape, shape) == shape
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"{name} must have shape ({n},) or {shape + (n,)}, got {np.shape(torque)}")
    const = np.asarray(torque, dtype=dtype)
    return lambda t, q, qd: const


def _dynamics(model, torque):
    def f(t, q, qd):
        tau = torque(t, q, qd)
        return forward_dynamics(model, q, qd, tau), tau
    return f


def _state(model, q0, qd0, names):
    b = Batch(model, **{names[0]: q0, names[1]: qd0})
    q = b.joints(b[names[0]]).copy()
    qd = b.joints(b[names[1]]).copy()
    return q, qd, b.shape, b.dtype


def _steps(span, dt):
    """Number of equal steps of at most ``dt`` that cover ``span``."""
    steps = int(np.ceil(span / dt - 1e-9))
    return max(steps, 1)


def update(model, tau, period, theta, thetadot, dt=1e-3, method="euler"):
    """Craig's ``UPDATE(tau, period, theta, thetadot)``: advance the arm by ``period``.

    ``tau`` is held constant over the period, which is covered by equal steps
    of at most ``dt`` (exactly ``dt`` when it divides ``period``).

    Parameters
    ----------
    model : Model
    tau : array_like, shape (..., n)
        Joint torques [N m or N], constant over the period.
    period : float
        Time to advance [s], > 0.
    theta, thetadot : array_like, shape (..., n)
        Joint positions [rad or m] and velocities [rad/s or m/s] at the start.
    dt : float
        Largest integration step [s], > 0.
    method : {'euler', 'semi_implicit_euler', 'midpoint', 'rk4'}

    Returns
    -------
    theta, thetadot : ndarray, shape (..., n)
        The state after ``period`` seconds.
    """
    check_model(model)
    period, dt = positive("period", period), positive("dt", dt)
    step = _stepper(method)
    q, qd, shape, dtype = _state(model, theta, thetadot, ("theta", "thetadot"))
    torque = _torque_function(model, tau, shape, dtype, "tau")
    f = _dynamics(model, torque)
    steps = _steps(period, dt)
    h = period / steps
    fast = _kernels.fixed_steps(model, method, q, qd, torque, False, steps, h)  # one state: Python floats
    if fast is not None:
        return fast
    for k in range(steps):
        q, qd, _ = step(f, k * h, q, qd, h)
    return q, qd


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion, sampled at times ``t``.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, qd, qdd : ndarray, shape (T, ..., n)
        Joint positions, velocities, accelerations [rad, rad/s, rad/s^2 or m...].
    tau : ndarray, shape (T, ..., n)
        Applied joint torques [N m or N].
    model : Model
    method : str
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    model: object
    method: str

    def energy(self):
        """Kinetic and potential energy at every sample, each ``(T, ...)`` [J]."""
        return _energy(self.model, self.q, self.qd)

    @property
    def total_energy(self):
        """Kinetic plus potential energy, ``(T, ...)`` [J]."""
        kinetic, potential = self.energy()
        return kinetic + potential

    def __len__(self):
        return len(self.t)


def simulate(model, q0, qd0, duration, torque=None, dt=1e-3, method="rk4", every=None, rtol=1e-9, atol=1e-12):
    """Simulate the arm from ``(q0, qd0)`` for ``duration`` seconds.

    Parameters
    ----------
    model : Model
    q0, qd0 : array_like, shape (..., n)
        Initial joint positions [rad or m] and velocities [rad/s or m/s].
    duration : float
        Simulated time [s], > 0.
    torque : None, array_like of shape (..., n), or callable
        Zero, a constant torque, or ``torque(t, q, qd) -> tau`` evaluated at
        every stage of every step.
    dt : float
        Integration step [s] of the fixed-step methods; the output step of the
        adaptive ones when ``every`` is None.
    method : str
        A fixed-step method (``'euler'``, ``'semi_implicit_euler'``,
        ``'midpoint'``, ``'rk4'``) or an adaptive one of scipy's `solve_ivp`
        (``'RK45'``, ``'DOP853'``, ``'Radau'``, ``'BDF'``, ``'LSODA'``).
    every : float, optional
        Recording interval [s], a multiple of ``dt``; default every step.
    rtol, atol : float
        Tolerances of the adaptive methods.

    Returns
    -------
    Trajectory
    """
    check_model(model)
    duration, dt = positive("duration", duration), positive("dt", dt)
    choice("method", method, set(METHODS) | set(ADAPTIVE))
    q, qd, shape, dtype = _state(model, q0, qd0, ("q0", "qd0"))
    varying = callable(torque)
    torque = _torque_function(model, torque, shape, dtype, "torque")
    f = _dynamics(model, torque)
    steps = _steps(duration, dt)
    h = duration / steps
    stride = 1
    if every is not None:
        every = positive("every", every)
        stride = int(round(every / h))
        if stride < 1 or abs(stride * h - every) > 1e-9 * every:
            raise ValueError(f"every must be a multiple of the step dt = {h:g} s, got {every!r}")
    if method in ADAPTIVE:
        return _simulate_adaptive(model, f, q, qd, shape, steps, h, stride, method, rtol, atol)
    fast = _kernels.fixed_steps(model, method, q, qd, torque, varying, steps, h, stride)  # one state
    if fast is not None:
        return Trajectory(**fast, model=model, method=method)
    step = _stepper(method)
    rec = {key: [] for key in ("t", "q", "qd", "qdd", "tau")}
    for k in range(steps + 1):
        t = k * h
        if k == steps:
            start = f(t, q, qd)
        else:
            q_new, qd_new, start = step(f, t, q, qd, h)
        if k % stride == 0 or k == steps:
            for key, value in zip(rec, (t, q, qd, *start)):
                rec[key].append(np.broadcast_to(value, shape + (model.n,)) if key != "t" else value)
        if k < steps:
            q, qd = q_new, qd_new
    return Trajectory(**{k: np.array(v) for k, v in rec.items()}, model=model, method=method)


def _simulate_adaptive(model, f, q, qd, shape, steps, h, stride, method, rtol, atol):
    from scipy.integrate import solve_ivp

    n = model.n

    def rhs(t, y):
        y = y.reshape(shape + (2, n))
        acc, _ = f(t, y[..., 0, :], y[..., 1, :])
        return np.stack([y[..., 1, :], acc], axis=-2).ravel()

    t_eval = np.arange(0, steps + 1, stride) * h
    if t_eval[-1] != steps * h:
        t_eval = np.append(t_eval, steps * h)
    y0 = np.stack([q, qd], axis=-2).astype(float).ravel()
    sol = solve_ivp(rhs, (0.0, steps * h), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"{method} failed: {sol.message}")
    y = sol.y.T.reshape((len(sol.t),) + shape + (2, n))
    qs, qds = y[..., 0, :], y[..., 1, :]
    starts = [f(t, qi, qdi) for t, qi, qdi in zip(sol.t, qs, qds)]
    return Trajectory(
        t=sol.t, q=qs, qd=qds,
        qdd=np.array([a for a, _ in starts]),
        tau=np.array([np.broadcast_to(tau, shape + (n,)) for _, tau in starts]),
        model=model, method=method,
    )
