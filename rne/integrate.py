"""Simulation: Craig's UPDATE procedure and `simulate`, with integrators as data.

The state is ``(q, qd)``; the dynamics are ``qdd = forward_dynamics(q, qd, tau)``.
Fixed-step methods:

* ``"euler"`` -- Craig sec. 6.12: ``qd' = qd + qdd h``, ``q' = q + qd h + qdd h^2 / 2``
  (first order);
* ``"semi_implicit_euler"`` -- ``qd' = qd + qdd h``, ``q' = q + qd' h``
  (first order; symplectic only when ``M`` is constant -- for an arm the
  velocity terms break that and the energy drifts: see
  benchmarks/results/integrators.md);
* ``"midpoint"``, ``"rk4"`` -- explicit Runge-Kutta methods given by their
  Butcher tableaus (`TABLEAUS`), orders 2 and 4, run by one generic step;
* ``"implicit_damping"`` -- semi-implicit Euler with the friction taken at the
  *new* velocity (first order)::

      (M + h B) qd' = M qd + h (tau - C qd - g) - h f_c,     q' = q + h qd'

  ``M``, ``C qd + g`` at the start of the step, ``B = diag(viscous)``, and
  ``f_c`` the Coulomb torque: ``coulomb[:, 0]`` if ``qd' > 0``,
  ``-coulomb[:, 1]`` if ``qd' < 0``, and if ``qd' = 0`` any torque between
  them -- the joint *sticks* while the torque needed to hold it stays within
  its Coulomb limits and *slips* otherwise.  The viscous term is stable for any
  coefficient and the Coulomb term never chatters (`solve_stick_slip` solves the
  step's small complementarity problem exactly).

`simulate` also takes scipy's adaptive methods (``"RK45"``, ``"DOP853"``,
``"Radau"``, ``"BDF"``, ``"LSODA"``) through `scipy.integrate.solve_ivp`, and
``"stick_slip"``: event-driven Coulomb friction, DOP853 between the instants
where a slipping joint stops or a stuck joint breaks free (in between, every
joint is stuck or slips one way, so the motion is smooth); the next mode is the
acceleration-level stick-slip problem.  Accurate to the tolerance, for one arm
(no batch).

Every run also integrates, with the same method and steps, the work done on the
arm by the applied torques and by friction, so that ``E(t) - E(0) = W_tau -
W_friction`` closes to the integrator's error (`Trajectory.work`).  Explicit
methods check their step against the damping of the arm (`STABILITY`) and warn
with a `StabilityWarning`; a run that blows up raises `FloatingPointError`
naming a stable method instead of returning inf or NaN.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ._checks import Batch, check_model, choice, positive
from . import kernels as _kernels
from .dynamics import bias_torques, energy as _energy, forward_dynamics, friction_torques, mass_matrix

__all__ = [
    "Tableau", "TABLEAUS", "METHODS", "ADAPTIVE", "EVENT_DRIVEN", "STABILITY", "StabilityWarning",
    "update", "simulate", "Trajectory", "damping_rate", "solve_stick_slip",
]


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
METHODS = {
    "euler": 1, "semi_implicit_euler": 1, **{k: t.order for k, t in TABLEAUS.items()},
    "implicit_damping": 1,
}
ADAPTIVE = ("RK45", "DOP853", "Radau", "BDF", "LSODA")
#: Adaptive and event-driven: exact Coulomb stick-slip (see `simulate`).
EVENT_DRIVEN = ("stick_slip",)

#: Stability interval ``[-s, 0]`` on the negative real axis of each explicit
#: method: a viscous mode ``qdd = -lambda qd`` stays bounded iff ``h lambda <= s``
#: (Euler and midpoint: 2; RK4: 2.785).  ``implicit_damping`` has no limit.
STABILITY = {"euler": 2.0, "semi_implicit_euler": 2.0, "midpoint": 2.0, "rk4": 2.785}


class StabilityWarning(RuntimeWarning):
    """An explicit method's step exceeds the stability limit of the arm's damping."""


# ------------------------------------------------------------------ dynamics
class _Dynamics:
    """``(t, q, qd) -> (qdd, tau, power)`` for the integrators.

    ``power[..., 0] = qd . tau`` and ``power[..., 1] = qd . F(qd)`` [W] (the
    friction power, >= 0) are integrated beside the state.  Counts the
    dynamics evaluations (``nfev``) and refuses a non-finite state.
    """

    def __init__(self, model, torque, method):
        self.model, self.torque, self.method = model, torque, method
        self.friction = model.constants(np.float64).has_friction
        self.nfev = 0

    def __call__(self, t, q, qd):
        self.check(t, q, qd)
        tau = self.torque(t, q, qd)
        acc = forward_dynamics(self.model, q, qd, tau)
        self.nfev += 1
        return acc, tau, self.power(qd, tau, friction_torques(self.model, qd) if self.friction else None)

    @staticmethod
    def power(qd, tau, friction):
        p_tau = np.sum(qd * tau, axis=-1)
        p_f = np.zeros_like(p_tau) if friction is None else np.sum(qd * friction, axis=-1)
        return np.stack([p_tau, p_f], axis=-1)

    def check(self, t, q, qd):
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise FloatingPointError(
                f"the {self.method!r} integration blew up (non-finite state at t = {float(t):.4g} s): "
                "its step is beyond the stability limit of this arm's damping or stiffness; "
                "use method='implicit_damping' (stable for any viscous friction) or a smaller dt"
            )


# ------------------------------------------------------------------ steps
# Every step: (dyn, t, q, qd, w, h) -> (q', qd', w', (qdd, tau) at the start),
# with w (..., 2) the work of the torques and of friction [J].
def _rk_step(tab, dyn, t, q, qd, w, h):
    """One explicit Runge-Kutta step of the state and of the work integrals."""
    ks = []
    for i, ci in enumerate(tab.c):
        y = (q, qd, w)
        for j, a in enumerate(tab.A[i][:i]):
            if a:
                y = tuple(yi + (h * a) * kj for yi, kj in zip(y, ks[j]))
        acc, tau, power = dyn(t + ci * h, y[0], y[1])
        if i == 0:
            start = (acc, tau)
        ks.append((y[1], acc, power))
    new = [yi + h * sum(bi * k[m] for bi, k in zip(tab.b, ks) if bi) for m, yi in enumerate((q, qd, w))]
    return (*new, start)


def _euler_step(theta, dyn, t, q, qd, w, h):
    acc, tau, power = dyn(t, q, qd)
    return q + h * (qd + (theta * h) * acc), qd + h * acc, w + h * power, (acc, tau)


def _implicit_step(dyn, t, q, qd, w, h):
    """Semi-implicit Euler with viscous and Coulomb friction at the new velocity."""
    dyn.check(t, q, qd)
    model = dyn.model
    tau = dyn.torque(t, q, qd)
    M = mass_matrix(model, q)
    h_rigid = bias_torques(dyn.rigid, q, qd)                    # C qd + g, no friction
    dyn.nfev += 1
    A = M + h * np.diag(model.viscous).astype(M.dtype)
    r = np.einsum("...ij,...j->...i", M, qd) + h * (tau - h_rigid)
    v, fc = solve_stick_slip(A, r, h * model.coulomb[:, 0], h * model.coulomb[:, 1], np.sign(qd))
    v = v.astype(qd.dtype)
    friction = model.viscous * v + fc / h                       # the torque friction applied [N m]
    power = dyn.power(v, tau, friction)
    return q + h * v, v, w + h * power, ((v - qd) / h, tau)


def solve_stick_slip(A, r, cp, cm, sign=None):
    """Velocities of a step with Coulomb friction: ``A v = r - f``, ``f`` set-valued.

    ``f_i = cp_i`` if ``v_i > 0``, ``-cm_i`` if ``v_i < 0`` and ``-cm_i <= f_i
    <= cp_i`` if ``v_i = 0`` (the joint sticks).  For symmetric positive
    definite ``A`` this is the minimum of the strictly convex
    ``v A v / 2 - r v + sum_i (cp_i max(v_i, 0) + cm_i max(-v_i, 0))``, so the
    solution is unique.  Solved exactly by a primal-dual active-set iteration
    (guess which joints stick and which way the others slip, solve the linear
    system, correct the guess), warm-started from ``sign``; coordinate descent
    is the fallback if the active set cycles.

    Parameters
    ----------
    A : ndarray, shape (..., n, n)
        Symmetric positive definite (``M + h B`` in a step, ``M`` for accelerations).
    r : ndarray, shape (..., n)
    cp, cm : ndarray, shape (n,)
        Coulomb limits, >= 0, in the units of ``r`` (``h`` times a torque in a step).
    sign : ndarray, shape (..., n), optional
        Initial guess of ``sign(v)``; default all stuck.

    Returns
    -------
    v : ndarray, shape (..., n)
    f : ndarray, shape (..., n)
        The Coulomb term ``r - A v``.
    """
    A, r = np.asarray(A, float), np.asarray(r, float)
    cp, cm = np.broadcast_to(np.asarray(cp, float), r.shape[-1:]), np.broadcast_to(np.asarray(cm, float), r.shape[-1:])
    n = r.shape[-1]
    sign = np.zeros(r.shape) if sign is None else np.broadcast_to(sign, r.shape)
    Af, rf, sf = A.reshape(-1, n, n), r.reshape(-1, n), sign.reshape(-1, n)
    v = np.empty_like(rf)
    for k in range(len(rf)):
        v[k] = _stick_slip_one(Af[k], rf[k], cp, cm, sf[k])
    v = v.reshape(r.shape)
    return v, r - np.einsum("...ij,...j->...i", A, v)


def _stick_slip_one(A, r, cp, cm, s):
    coulomb = (cp > 0) | (cm > 0)
    if not coulomb.any():
        return np.linalg.solve(A, r)
    s = np.where(coulomb, np.sign(s), 1.0)       # joints without Coulomb friction never stick
    for _ in range(4 * len(r) + 4):
        free = s != 0
        f = np.where(s > 0, cp, np.where(s < 0, -cm, 0.0))
        v = np.zeros_like(r)
        if free.any():
            v[free] = np.linalg.solve(A[np.ix_(free, free)], r[free] - f[free])
        lam = r - A @ v                          # the friction each joint gets
        new = s.copy()
        new[coulomb & (s * v < 0)] = 0.0         # a slipping joint reversed: it sticks
        stuck = coulomb & (s == 0)
        new[stuck & (lam > cp)] = 1.0            # a stuck joint needs more than its limit: it slips
        new[stuck & (lam < -cm)] = -1.0
        if np.array_equal(new, s):
            return v
        s = new
    return _coordinate_descent(A, r, cp, cm)     # the active set cycled: the slow, sure way


def _coordinate_descent(A, r, cp, cm, sweeps=10_000):
    """Exact minimisation over one velocity at a time (converges for SPD ``A``)."""
    v = np.zeros_like(r)
    for _ in range(sweeps):
        old = v.copy()
        for i in range(len(r)):
            g = r[i] - A[i] @ v + A[i, i] * v[i]
            v[i] = (g - cp[i] if g > cp[i] else g + cm[i] if g < -cm[i] else 0.0) / A[i, i]
        if np.max(np.abs(v - old)) <= 1e-15 * (1 + np.max(np.abs(v))):
            break
    return v


def _stepper(method):
    choice("method", method, set(METHODS))
    if method == "implicit_damping":
        return _implicit_step
    if method in _ONE_STEP:
        theta = _ONE_STEP[method]
        return lambda dyn, t, q, qd, w, h: _euler_step(theta, dyn, t, q, qd, w, h)
    tab = TABLEAUS[method]
    return lambda dyn, t, q, qd, w, h: _rk_step(tab, dyn, t, q, qd, w, h)


# ------------------------------------------------------------------ guards
def damping_rate(model, q):
    """Fastest decay rate of the viscous friction, ``max eig(M(q)^-1 B)`` [1/s].

    An explicit method with step ``h`` is stable on the damping only if
    ``h * damping_rate <= STABILITY[method]``.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m]; the largest rate over the batch is returned.

    Returns
    -------
    float
    """
    B = np.asarray(model.viscous, float)
    if not np.any(B):
        return 0.0
    M = mass_matrix(model, q).reshape(-1, model.n, model.n).astype(float)
    L = np.linalg.cholesky(M)                         # eig(M^-1 B) = eig(L^-1 B L^-T)
    Li = np.linalg.inv(L)
    return float(np.max(np.linalg.eigvalsh(Li @ (B[:, None] * np.swapaxes(Li, -1, -2)))))


def _check_stability(model, method, q, h):
    """Warn when an explicit step exceeds the damping's stability limit at ``q``."""
    if method not in STABILITY:
        return
    rate = damping_rate(model, q)
    if h * rate > STABILITY[method]:
        warnings.warn(
            f"method {method!r} with step {h:g} s is unstable on this arm's viscous friction: "
            f"h * max eig(M^-1 B) = {h * rate:.3g} exceeds its stability limit {STABILITY[method]:g} "
            f"(at the start state); use method='implicit_damping' (stable for any damping) "
            f"or dt <= {STABILITY[method] / rate:.3g} s",
            StabilityWarning, stacklevel=3,
        )


def _warn_adaptive_coulomb(model, method):
    if np.any(model.coulomb):
        warnings.warn(
            f"adaptive method {method!r} on Coulomb friction: the friction jumps at qd = 0, so the "
            "error control shrinks the step at every stick or reversal and the run can crawl; "
            "method='implicit_damping' treats stick-slip exactly",
            RuntimeWarning, stacklevel=3,
        )


# ------------------------------------------------------------------ plumbing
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


def _prepare(model, torque, method, shape, dtype, name):
    dyn = _Dynamics(model, _torque_function(model, torque, shape, dtype, name), method)
    if method == "implicit_damping":
        dyn.rigid = model.replace(viscous=0.0, coulomb=0.0)
    return dyn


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
    method : {'euler', 'semi_implicit_euler', 'midpoint', 'rk4', 'implicit_damping'}

    Returns
    -------
    theta, thetadot : ndarray, shape (..., n)
        The state after ``period`` seconds.

    Warns
    -----
    StabilityWarning
        An explicit method's step exceeds the stability limit of the damping.

    Raises
    ------
    FloatingPointError
        The integration blew up; the message names a stable method.
    """
    check_model(model)
    period, dt = positive("period", period), positive("dt", dt)
    step = _stepper(method)
    q, qd, shape, dtype = _state(model, theta, thetadot, ("theta", "thetadot"))
    dyn = _prepare(model, tau, method, shape, dtype, "tau")
    steps = _steps(period, dt)
    h = period / steps
    _check_stability(model, method, q, h)
    fast = _kernels.fixed_steps(model, method, q, qd, dyn, False, steps, h)  # one state: Python floats
    if fast is not None:
        return fast
    w = np.zeros(shape + (2,))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            q, qd, w, _ = step(dyn, k * h, q, qd, w, h)
        dyn.check(period, q, qd)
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
        For ``implicit_damping``, ``qdd`` is the mean acceleration of the step
        that starts at the sample (zero for a stuck joint).
    tau : ndarray, shape (T, ..., n)
        Applied joint torques [N m or N].
    model : Model
    method : str
    work_tau, work_friction : ndarray, shape (T, ...)
        Work done on the arm by the applied torques, and work taken out by
        friction (>= 0), from ``t = 0`` [J]; integrated with the state by the
        same method and steps (see `work`).
    nfev : int
        Number of dynamics evaluations of the run (one ``forward_dynamics``,
        or one mass matrix plus bias torques for ``implicit_damping``).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    model: object
    method: str
    work_tau: np.ndarray = None
    work_friction: np.ndarray = None
    nfev: int = None

    def energy(self):
        """Kinetic and potential energy at every sample, each ``(T, ...)`` [J]."""
        return _energy(self.model, self.q, self.qd)

    @property
    def total_energy(self):
        """Kinetic plus potential energy, ``(T, ...)`` [J]."""
        kinetic, potential = self.energy()
        return kinetic + potential

    def work(self):
        """Cumulative work of the applied torques and of friction, each ``(T, ...)`` [J].

        ``W_tau = int qd . tau dt`` and ``W_friction = int qd . F dt >= 0``, so the
        energy balance reads ``total_energy - total_energy[0] = W_tau - W_friction``
        up to the integrator's error (`energy_error`).
        """
        return self.work_tau, self.work_friction

    def energy_error(self):
        """Residual of the energy balance ``E - E0 - (W_tau - W_friction)``, ``(T, ...)`` [J].

        Zero for the exact motion; for a simulation it is the integrator's
        energy error (its drift, when there is no friction and no torque).
        """
        E = self.total_energy
        return E - E[0] - (self.work_tau - self.work_friction)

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
        ``'midpoint'``, ``'rk4'``, ``'implicit_damping'``) or an adaptive one of
        scipy's `solve_ivp` (``'RK45'``, ``'DOP853'``, ``'Radau'``, ``'BDF'``,
        ``'LSODA'``), or ``'stick_slip'`` (event-driven Coulomb friction with
        DOP853, accurate to ``rtol``; one arm, no batch).  For stiff viscous
        friction or Coulomb friction use ``'implicit_damping'`` (fast, first
        order) or ``'stick_slip'`` (accurate).
    every : float, optional
        Recording interval [s], a multiple of ``dt``; default every step.
    rtol, atol : float
        Tolerances of the adaptive and event-driven methods.

    Returns
    -------
    Trajectory

    Warns
    -----
    StabilityWarning
        An explicit method's step exceeds the stability limit of the damping
        (``dt * damping_rate(model, q0) > STABILITY[method]``).
    RuntimeWarning
        An adaptive method on a model with Coulomb friction (it may crawl).

    Raises
    ------
    FloatingPointError
        The integration blew up; the message names a stable method.
    """
    check_model(model)
    duration, dt = positive("duration", duration), positive("dt", dt)
    choice("method", method, set(METHODS) | set(ADAPTIVE) | set(EVENT_DRIVEN))
    q, qd, shape, dtype = _state(model, q0, qd0, ("q0", "qd0"))
    dyn = _prepare(model, torque, method, shape, dtype, "torque")
    steps = _steps(duration, dt)
    h = duration / steps
    stride = 1
    if every is not None:
        every = positive("every", every)
        stride = int(round(every / h))
        if stride < 1 or abs(stride * h - every) > 1e-9 * every:
            raise ValueError(f"every must be a multiple of the step dt = {h:g} s, got {every!r}")
    if method in ADAPTIVE or method in EVENT_DRIVEN:
        rtol, atol = positive("rtol", rtol), positive("atol", atol)
        if method == "stick_slip":
            return _simulate_events(dyn, q, qd, shape, steps, h, stride, rtol, atol)
        _warn_adaptive_coulomb(model, method)
        return _simulate_adaptive(dyn, q, qd, shape, steps, h, stride, method, rtol, atol)
    step = _stepper(method)
    _check_stability(model, method, q, h)
    fast = _kernels.fixed_steps(model, method, q, qd, dyn, callable(torque), steps, h, stride)  # one state
    if fast is not None:
        w = fast.pop("w")
        return Trajectory(**fast, model=model, method=method, work_tau=w[:, 0], work_friction=w[:, 1])
    w = np.zeros(shape + (2,))
    rec = {key: [] for key in ("t", "q", "qd", "qdd", "tau", "w")}
    nfev = None
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps + 1):
            t = k * h
            if k == steps:
                nfev = dyn.nfev
            new = step(dyn, t, q, qd, w, h)
            if k % stride == 0 or k == steps:
                rec["t"].append(t)
                for key, value in zip(("q", "qd", "qdd", "tau"), (q, qd, *new[3])):
                    rec[key].append(np.broadcast_to(value, shape + (model.n,)))
                rec["w"].append(w)
            q, qd, w = new[:3]
    w = np.array(rec.pop("w"))
    return Trajectory(**{k: np.array(v) for k, v in rec.items()}, model=model, method=method,
                      work_tau=w[..., 0], work_friction=w[..., 1], nfev=nfev)


def _simulate_adaptive(dyn, q, qd, shape, steps, h, stride, method, rtol, atol):
    from scipy.integrate import solve_ivp

    n = dyn.model.n

    def rhs(t, y):
        y = y.reshape(shape + (2 * n + 2,))
        acc, _, power = dyn(t, y[..., :n], y[..., n:2 * n])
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
    starts = [dyn(t, qi, qdi)[:2] for t, qi, qdi in zip(sol.t, qs, qds)]
    return Trajectory(
        t=sol.t, q=qs, qd=qds,
        qdd=np.array([a for a, _ in starts]),
        tau=np.array([np.broadcast_to(tau, shape + (n,)) for _, tau in starts]),
        model=dyn.model, method=method, work_tau=w[..., 0], work_friction=w[..., 1], nfev=nfev,
    )


# ------------------------------------------------------------------ event-driven stick-slip
class _Modes:
    """Dynamics of the arm in a stick-slip mode: ``s_i = 0`` stuck, ``+1`` / ``-1`` slipping."""

    def __init__(self, dyn):
        self.dyn, self.model = dyn, dyn.model
        self.rigid = self.model.replace(viscous=0.0, coulomb=0.0)
        self.cp, self.cm = self.model.coulomb[:, 0], self.model.coulomb[:, 1]
        self.coulomb = (self.cp > 0) | (self.cm > 0)

    def _terms(self, t, q, qd):
        tau = self.dyn.torque(t, q, qd)
        self.dyn.nfev += 1
        rhs = tau - bias_torques(self.rigid, q, qd) - self.model.viscous * qd
        return mass_matrix(self.model, q), rhs, tau

    def accel(self, t, q, qd, mode):
        """Accelerations, Coulomb torques and applied torques in ``mode``."""
        M, rhs, tau = self._terms(t, q, qd)
        free = mode != 0
        f = np.where(mode > 0, self.cp, np.where(mode < 0, -self.cm, 0.0))
        a = np.zeros_like(rhs)
        a[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free] - f[free])
        return a, rhs - M @ a, tau

    def mode(self, t, q, qd, push=None):
        """The mode at a state: moving joints slip their way, the others by the acceleration-level problem.

        ``push`` (n,) gives the slip direction of joints that just broke free
        (their friction reached a limit, so the problem is degenerate for them).
        """
        M, rhs, _ = self._terms(t, q, qd)
        way = np.sign(qd) if push is None else np.where(push != 0, push, np.sign(qd))
        moving = (way != 0) | ~self.coulomb
        rhs = rhs - np.where(way > 0, self.cp, np.where(way < 0, -self.cm, 0.0))
        a, _ = solve_stick_slip(M, rhs, np.where(moving, 0, self.cp), np.where(moving, 0, self.cm))
        return np.where(self.coulomb, np.where(moving, way, np.sign(a)), 1.0)


def _simulate_events(dyn, q, qd, shape, steps, h, stride, rtol, atol, max_events=100_000):
    """``method='stick_slip'``: DOP853 between the events of exact Coulomb stick-slip."""
    from scipy.integrate import solve_ivp

    if shape != ():
        raise ValueError(f"method 'stick_slip' simulates one arm at a time; q0 has batch shape {shape}")
    arm, n = _Modes(dyn), dyn.model.n
    T = steps * h
    t_eval = np.append(np.arange(0, steps, stride) * h, T)
    t, y = 0.0, np.concatenate([q, qd, np.zeros(2)]).astype(float)
    ts, ys, samples, events, push, stalled = [], [], [], 0, None, 0
    while True:
        mode = arm.mode(t, y[:n], y[n:2 * n], push)
        stuck = mode == 0
        y[n:2 * n][stuck] = 0.0

        def rhs(t, y):
            a, lam, tau = arm.accel(t, y[:n], y[n:2 * n], mode)
            v = y[n:2 * n]
            return np.concatenate([v, a, [v @ tau, v @ (dyn.model.viscous * v + lam)]])

        def event(i):
            if stuck[i]:                   # > 0 while the stuck joint's friction is within its limits
                def ev(t, y):
                    lam = arm.accel(t, y[:n], y[n:2 * n], mode)[1]
                    return min(arm.cp[i] - lam[i], lam[i] + arm.cm[i])
            else:                          # > 0 while the joint slips its way
                def ev(t, y):
                    return mode[i] * y[n + i]
            ev.terminal, ev.direction = True, -1
            return ev

        watch = np.flatnonzero(arm.coulomb)
        te = t_eval[(t_eval >= t) if t == 0 else (t_eval > t)]
        sol = solve_ivp(rhs, (t, T), y, method="DOP853", rtol=rtol, atol=atol, t_eval=te,
                        events=[event(i) for i in watch] or None)
        if sol.status < 0:
            raise RuntimeError(f"stick_slip failed at t = {t:g} s: {sol.message}")
        if len(sol.t):
            ts.append(sol.t)
            ys.append(np.asarray(sol.y).T)
            samples += [(ti, mode) for ti in sol.t]
        hits = [(tk[0], k) for k, tk in enumerate(sol.t_events or []) if len(tk)]
        if not hits:
            break
        t_hit, k = min(hits)
        stalled = stalled + 1 if t_hit == t else 0
        if stalled > 4 * n:
            raise RuntimeError(f"stick_slip: the stick-slip modes switch without time advancing at t = {t:g} s; "
                               "use method='implicit_damping'")
        t, y, i = float(t_hit), sol.y_events[k][0].copy(), watch[k]
        push = np.zeros(n)
        if stuck[i]:                       # it breaks free towards the limit it reached
            lam = arm.accel(t, y[:n], y[n:2 * n], mode)[1][i]
            push[i] = 1.0 if arm.cp[i] - lam < lam + arm.cm[i] else -1.0
        else:
            y[n + i] = 0.0                 # the joint reached qd = 0: make it exact
        events += 1
        if events > max_events:
            raise RuntimeError(f"stick_slip: more than {max_events} stick-slip events before t = {t:g} s")
    nfev = dyn.nfev
    t_all, y_all = np.concatenate(ts), np.concatenate(ys)
    rec = [arm.accel(ti, yi[:n], yi[n:2 * n], m) for (ti, m), yi in zip(samples, y_all)]
    return Trajectory(
        t=t_all, q=y_all[:, :n], qd=y_all[:, n:2 * n], qdd=np.array([r[0] for r in rec]),
        tau=np.array([np.broadcast_to(r[2], (n,)) for r in rec]), model=dyn.model, method="stick_slip",
        work_tau=y_all[:, 2 * n], work_friction=y_all[:, 2 * n + 1], nfev=nfev,
    )
