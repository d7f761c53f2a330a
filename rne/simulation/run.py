"""Running a simulation: Craig's UPDATE (`update`), `simulate`, and the fixed-step runs behind them.

`simulate` checks its arguments, picks the method (`method_name`) and hands
an adaptive or event-driven run to `rne.simulation.adaptive` or
`rne.simulation.events`; a fixed-step run (and every `update`) goes through
`_fixed`: the compiled loop (`rne.simulation.compiled`) where the compiled
tier has it and it pays, else the one loop of `rne.simulation.loop` on Python
floats or NumPy rows.  The methods and what they do are described in
`rne.simulation`.
"""

from __future__ import annotations

import difflib
import os
import time
from typing import TYPE_CHECKING, Iterable

import numpy as np
from numpy.typing import ArrayLike

from .._checks import Batch, check_model, positive
from .adaptive import ADAPTIVE, simulate_adaptive
from .events import simulate_events
from .guards import check_stability, warn_coulomb
from .implicit import implicit_step
from ..codegen import cache, policy
from ..dynamics import bias_torques
from ..engine import QUIET, overflow_error, reference
from ..codegen.compiled import loaded as compiled_loaded, pool
from ..codegen.policy import PURE_PER_OP, Meter, compile_cost, pays
from ..numbers import Singular
from ..codegen.modules import WIDTH
from .compiled import (CALLBACK_COMPILE, IMPLICIT_COMPILE, LANES_LOOP_COMPILE, LOOP_COMPILE, STEP_COMPILE, is_numba,
                       lanes_loop, lanes_loop_ready, lanes_ready, lanes_step_function, loop_module, loop_ready,
                       record_count, run_each, run_lanes, step_function, step_ready, torque_function, torque_ready)
from .steps import CONSTANT
from .loop import BLOWUP, OK, SINGULAR, fixed_span
from .progress import LimitError, Pace, Progress, notice, report
from .methods import METHODS, TABLEAUS, TAYLOR
from .system import System
from .trajectory import Trajectory
from .._typing import FloatArray, Torque

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["EVENT_DRIVEN", "method_name", "update", "simulate"]

#: Adaptive and event-driven: exact Coulomb stick-slip (see `simulate`).
EVENT_DRIVEN = ("stick_slip",)


def method_name(method: str, options: Iterable[str] | None = None) -> str:
    """The integration method named ``method``, in any case where that is unambiguous.

    Parameters
    ----------
    method : str
        A method name: ``'rk4'``, ``'RK4'`` and ``'Rk4'`` all name ``'rk4'``,
        ``'rk45'`` names scipy's ``'RK45'``.
    options : iterable of str, optional
        The methods accepted (default: every method of `simulate`).

    Returns
    -------
    str
        The method's name as spelled in ``options``.

    Raises
    ------
    ValueError
        ``method`` names none of ``options`` (the message lists them and
        suggests the closest), or matches several of them in different cases.
    """
    options = sorted(set(METHODS) | set(ADAPTIVE) | set(EVENT_DRIVEN) if options is None else set(options))
    if isinstance(method, str):
        if method in options:
            return method
        folded = [name for name in options if name.lower() == method.lower()]
        if len(folded) == 1:
            return folded[0]
        lower = {name.lower(): name for name in options}
        close = folded or [lower[x] for x in difflib.get_close_matches(method.lower(), list(lower), n=3)]
        hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
        raise ValueError(f"method must be one of {options}, got {method!r}{hint}")
    raise ValueError(f"method must be one of {options} (a str), got {method!r}")


def _state(model, q0, qd0, names, caller):
    """The start state: ``q, qd`` shape ``shape + (n,)``, the batch shape and the dtype.

    A start state whose dynamics overflow the dtype is bad input, not a
    blow-up of the integration (velocities enter squared: a ``qd0`` of 1e160
    overflows float64): ValueError naming ``caller``, the state and the
    argument.
    """
    b = Batch(model, **{names[0]: q0, names[1]: qd0})
    q, qd = b.joints(b[names[0]]).copy(), b.joints(b[names[1]]).copy()
    try:
        bias_torques(model, q, qd)                   # a kernel's speed where one is compiled
    except ValueError:                               # finite inputs of the right shapes: an overflow
        with np.errstate(**QUIET):
            out = reference("bias", model.constants, None, [b[names[0]], b[names[1]]], b.dtype)
        raise overflow_error(caller, b, names, out, what="the bias torque (C qd + g) at the start state") from None
    return q, qd, b.shape, b.dtype


def _steps(span, dt):
    """Number of equal steps of at most ``dt`` that cover ``span``."""
    return max(int(np.ceil(span / dt - 1e-9)), 1)


def _implicit_loop_step(system):
    """`implicit_step` in the loop's protocol; ``h = 0`` evaluates the dynamics for the last sample."""
    evaluate = system.loop_step("euler")

    def step(t, h, x, u, torque, out):
        if h == 0.0:
            return evaluate(t, h, x, u, torque, out)
        return implicit_step(system, t, x, h, out)
    return step


def _fixed(system, method, q, qd, steps, h, stride, pace=None):
    """Run a fixed-step method through the one loop, `fixed_span`.

    The compiled loop (`rne.simulation.compiled`) where the compiled tier
    has it or it pays; else the same loop on Python floats (one float64 arm)
    or NumPy rows (a batch).  ``pace`` (`rne.simulation.progress.Pace`) cuts
    a watched run into spans of steps, the same arithmetic and records.

    Returns
    -------
    T : ndarray, shape (R,)
    X : ndarray, shape (R, ..., 2 n + 2)
        The flat states ``(q, qd, w)`` at the records.
    S : ndarray, shape (R, ..., 2 n)
        ``(qdd, tau)`` at the records.
    x : ndarray, shape (..., 2 n + 2)
        The final state.
    nfev : int
        Dynamics evaluations of the steps.
    reached : int
        The steps taken: ``steps``, or fewer when ``pace`` stopped the run
        at its wall-time cap.
    """
    n = system.n
    m = 2 * n + 2
    pace = pace if pace is not None else Pace(steps, h, Progress("", 1.0, False))
    stages = _stages(method)
    mode = _loop_mode(system, method)
    run = _compiled_run(system, method, mode, steps, stages) if mode is not None else None
    if run is not None:
        T, X, S, x, status, at, which = run(q, qd, h, steps, stride, pace)
    else:
        began = policy.clock()
        x = system.state_array(q, qd)
        step = _implicit_loop_step(system) if method == "implicit_damping" else system.loop_step(method)
        R = record_count(steps, stride)
        T, X, S = np.empty(R), np.empty((R,) + x.shape, x.dtype), np.empty((R, 2 * n) + x.shape[1:], x.dtype)
        u = np.zeros((n,) + x.shape[1:], x.dtype)
        torque = system.torque if system.callback else None
        pivot = [0]

        def guarded(t, h, x, u, torque, out):         # a singular M ends the run like the compiled loop's
            try:
                return step(t, h, x, u, torque, out)
            except Singular as err:
                pivot[0] = err.index or 0
                return False

        records, status, at, work = 0, OK, 0, np.empty((m + 2 * n,) + x.shape[1:], x.dtype)
        with np.errstate(**QUIET):
            for first, last in pace:
                records, status, at = fixed_span(guarded, x, u, torque, h, first, last, steps, stride, T, X, S,
                                                 work, records)
                if status != OK:
                    break
        T, X, S = T[:records], system.records(X[:records]), system.records(S[:records])
        x, which = system.records(x[None])[0], pivot[0]
        if mode is not None:                             # the pure loop's time, measured, towards compiling it
            step_plan(system.store, method, mode)["meter"].add(policy.clock() - began, system.size * at * stages)
        if status == BLOWUP and work.ndim > 1:         # the first arm whose new state is not finite
            which = int(np.flatnonzero(~np.isfinite(work[:m]).all(axis=0))[0])
    pace.progress.close()
    if status == SINGULAR:
        q = np.asarray(x)[..., :n].reshape(-1, n)[which]
        raise system.singular(at * h, q, last=q)
    if status == BLOWUP:
        raise system.blowup(at * h, None if system.shape == () else np.unravel_index(which, system.shape))
    return T, X, S, x, at * stages, at


def _stages(method):
    """Dynamics evaluations per step of a fixed-step method."""
    return 1 if method in TAYLOR or method == "implicit_damping" else len(TABLEAUS[method].c)


def _loop_mode(system, method):
    """The torque mode of the compiled loop for this run (``'constant'``, ``'callback'``), or None where none applies.

    float64 arms (one, or an ensemble), an explicit fixed-step method, no
    external wrenches, and a constant torque or -- one arm -- a numba
    callback (``@numba.njit``); the compiled tier on.
    """
    if not (cache.TIER and system.dtype == np.float64 and method in METHODS) or system._wrenches:
        return None
    if system.callback:
        return "callback" if system.shape == () and is_numba(system._user) else None
    return "constant"


def _compiled_run(system, method, mode, steps, stages):
    """The compiled loop for this run in ``mode`` (`_loop_mode`), or None while it is not worth it yet.

    An ensemble runs one compiled call per core, on its share of the arms,
    from a pool of threads.  The step is compiled once the pure path's
    time on this model and method reaches its compile time, at once with
    ``RNE_BACKEND=numba``, and loaded at once when it and the loop are in the
    disk cache (`rne.codegen.policy.pays`).  A numba callback (``@numba.njit``)
    is the user's choice of the compiled loop: it is compiled at once.  A
    compile expected to take more than a second is announced on the ``"rne"``
    logger, and the time it took reported (`rne.simulation.progress`).
    """
    store = system.store
    plan = step_plan(store, method, mode)
    if plan["step"] is None:
        fd = store.get("fd")
        cold = not loop_ready()
        extra = (LOOP_COMPILE if cold else 0.0) + (IMPLICIT_COMPILE if method == "implicit_damping" else 0.0)
        if "on_disk" not in plan:                        # looked up once: a warm cache compiles nothing
            plan["on_disk"] = step_ready(store, method, mode)
        spent = plan["meter"].expected(system.size * steps * stages)
        if not system.callback and not pays(spent - extra, 2 * fd.ops, compiled_loaded(), plan["on_disk"]):
            return None
        what = f"the {method} simulation step" + (" and loop" if cold else "")
        notice(what, store.label, 0.0 if plan["on_disk"] else extra + STEP_COMPILE + compile_cost(fd.ops, True))
        began = time.perf_counter()
        plan["step"] = step_function(store, method, mode)
        report(what, store.label, time.perf_counter() - began)
    step, loop, n = plan["step"], loop_module(), system.n
    torque = None
    if system.callback:
        fresh = not torque_ready(system._user)
        if fresh:
            notice(f"the torque callback {_name(system._user)}", store.label, CALLBACK_COMPILE, cached=False)
        began = time.perf_counter()
        torque = torque_function(system._user)
        if fresh:
            report(f"the torque callback {_name(system._user)}", store.label, time.perf_counter() - began,
                   cached=False)

    def run(q, qd, h, steps, stride, pace):
        """``(T, X, S, x, status, at, arm)``: records, final state, how the run ended and which arm ended it."""
        R = record_count(steps, stride)
        if system.shape == ():
            x = system.state_array(q, qd)
            u = np.zeros(n) if system.callback else np.array(system.array(system._constant))
            X, S = np.empty((1, R, x.shape[0])), np.empty((1, R, 2 * n))
            T, status = None, None
            for first, last in pace:
                T, status = run_each(step, loop, x[None], u[None], torque, h, steps, stride, n, X, S, T, status,
                                     first, last)
                if status[0, 1] != OK:
                    break
            records, code, at = map(int, status[0])
            return T[:records], X[0, :records], S[0, :records], x, code, at, 0
        X0 = np.ascontiguousarray(system.state_array(q, qd).T)                      # (N, m)
        U = np.array(np.broadcast_to(system.array(system._constant), system.shape + (n,)).reshape(-1, n), order="C")
        N = X0.shape[0]
        Xs, Ss = np.empty((N, R, X0.shape[1])), np.empty((N, R, 2 * n))          # arm j writes [j], in order
        status, times = np.zeros((N, 3), np.int64), {}
        vectorized = _vectorized(system, plan, method, mode, steps, stages)
        began = policy.clock()
        for first, last in pace:
            if vectorized is not None:
                _parallel(lambda a, b: run_lanes(*vectorized, X0[a:b], U[a:b], h, steps, stride, n, Xs[a:b], Ss[a:b],
                                                 times.setdefault(a, np.empty(R)), status[a:b], first, last), N,
                          WIDTH["float64"])
            else:
                _parallel(lambda a, b: run_each(step, loop, X0[a:b], U[a:b], torque, h, steps, stride, n, Xs[a:b],
                                                Ss[a:b], times.setdefault(a, np.empty(R)), status[a:b], first, last),
                          N)
            if (status[:, 1] != OK).any():
                break
        if vectorized is None and mode == CONSTANT:       # the scalar step's time, measured, towards the vectorized
            plan["scalar"].add(policy.clock() - began, N * int(status[:, 2].max()) * stages)
        T = times[0][:status[0, 0]]
        X = system.records(Xs[:, :len(T)].transpose(1, 2, 0))              # (R, m, N): views, not copies
        S = system.records(Ss[:, :len(T)].transpose(1, 2, 0))
        x = X0.reshape(system.shape + (X0.shape[1],))
        bad = np.flatnonzero(status[:, 1] != OK)
        if bad.size:
            return (T, X, S, x, *map(int, status[bad[0], 1:]), int(bad[0]))
        return T, X, S, x, OK, int(status[0, 2]), 0
    return run


def _vectorized(system, plan, method, mode, steps, stages):
    """``(lanes, loop)``, the step vectorized across arms and the loop over blocks of arms
    (`rne.simulation.compiled.lanes_step_function`), for this ensemble; None where it does not apply or has
    not paid yet.

    An ensemble of at least `rne.codegen.policy.LANES_MIN` arms with a
    constant torque and an explicit method other than ``implicit_damping``.
    The vectorized step is compiled once the compiled scalar step's time on
    the ensembles of this model and method, measured, would have paid for it
    (`rne.codegen.policy.lanes_pay`: it saves about two thirds of that
    time), and loaded at once from the disk cache.
    """
    if mode != CONSTANT or method == "implicit_damping" or system.size < policy.LANES_MIN:
        return None
    if plan.get("lanes") is None:
        store = system.store
        if "lanes_on_disk" not in plan:
            plan["lanes_on_disk"] = lanes_ready(store, method)
        ops, extra = _lanes_work(store, method)
        saved = policy.LANES_SAVE * plan["scalar"].expected(system.size * steps * stages)
        if not policy.lanes_pay(saved - extra, ops, plan["lanes_on_disk"]):
            return None
        build_lanes(store, method, plan)
    return plan["lanes"]


def _lanes_work(store, method):
    """What compiling the step of ``method`` vectorized across arms costs: its operations (the forward dynamics'
    per stage) and the seconds of compiling the loop over blocks of arms first, if it is not ready yet."""
    return _stages(method) * store.get("fd").ops, 0.0 if lanes_loop_ready() else LANES_LOOP_COMPILE


def build_lanes(store, method, plan=None):
    """Compile (or load) the step of ``method`` vectorized across arms and its loop into the model's plan
    (`step_plan`, constant torque); announced and timed like the scalar step."""
    plan = plan if plan is not None else step_plan(store, method, CONSTANT)
    if plan.get("lanes") is None:
        what = f"the {method} simulation step vectorized across arms"
        ops, extra = _lanes_work(store, method)
        notice(what, store.label, 0.0 if plan.get("lanes_on_disk") else
               policy.LANES_BASE + policy.LANES_PER_OP * ops + extra)
        began = time.perf_counter()
        plan["lanes"] = (lanes_step_function(store, method), lanes_loop())
        report(what, store.label, time.perf_counter() - began)
    return plan["lanes"]


def step_plan(store, method, mode):
    """The compiled tier's plan for one model, method and torque mode.

    ``{'step', 'meter', 'on_disk', 'scalar', 'lanes', 'lanes_on_disk'}``:
    ``step``, the compiled step once built; ``meter``, the seconds the pure
    loop has taken, measured (`rne.codegen.policy.Meter`, work in arms times
    steps times stages), towards compiling it; ``scalar``, the same for the
    compiled step on ensembles, towards ``lanes``, the step vectorized
    across arms (`_vectorized`).
    """
    def build():
        ops = store.get("fd").ops
        return {"step": None, "meter": Meter(ops * PURE_PER_OP["floats"]), "scalar": Meter(ops * policy.SCALAR_PER_OP),
                "lanes": None}
    return store.memo(("simulate", method, mode), build)


def _name(fn):
    """A callback's name for the messages."""
    return getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None) or type(fn).__name__


def _parallel(fn, N, block=1):
    """``[fn(a, b) ...]`` on a contiguous share of ``range(N)`` per core (``fn`` releases the GIL), each share but
    the last a whole multiple of ``block``."""
    workers = min(os.cpu_count() or 1, -(-N // block))
    cuts = [min(-(-(N * k // workers) // block) * block, N) for k in range(workers + 1)]
    if workers <= 1:
        return [fn(0, N)]
    return list(pool().map(fn, cuts[:-1], cuts[1:]))


def update(model: Model, tau: ArrayLike, period: float, theta: ArrayLike, thetadot: ArrayLike, dt: float = 1e-3,
           method: str = "euler") -> tuple[FloatArray, FloatArray]:
    """Craig's ``UPDATE(tau, period, theta, thetadot)``: advance the arm by ``period``.

    ``tau`` is held constant over the period, which is covered by
    ``ceil(period / dt)`` equal steps of ``period / steps`` (exactly ``dt``
    when it divides ``period``).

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
        In any case (``'RK4'`` is ``'rk4'``); an unknown name raises ValueError
        with the closest.

    Returns
    -------
    theta, thetadot : ndarray, shape (..., n)
        The state after ``period`` seconds.

    Warns
    -----
    StabilityWarning
        The step exceeds the estimated stability limit of the arm (see `simulate`).
    CoulombWarning
        An explicit method on a model with Coulomb friction.

    Raises
    ------
    FloatingPointError
        The integration blew up; the message says what would work.
    """
    check_model(model)
    period, dt = positive("period", period), positive("dt", dt)
    method = method_name(method, METHODS)
    q, qd, shape, dtype = _state(model, theta, thetadot, ("theta", "thetadot"), "update")
    system = System(model, tau, shape, dtype, method, "tau")
    steps = _steps(period, dt)
    h = period / steps
    warn_coulomb(model, method)
    check_stability(system, method, q, qd, h)
    x = _fixed(system, method, q, qd, steps, h, 0)[3]
    return x[..., :model.n].copy(), x[..., model.n:2 * model.n].copy()


def simulate(model: Model, q0: ArrayLike, qd0: ArrayLike, duration: float, torque: Torque = None, dt: float = 1e-3,
             method: str = "rk4", every: float | None = None, rtol: float = 1e-9, atol: float = 1e-12, *,
             f_tool: Torque = None, f_ext: Torque = None, tool: ArrayLike | None = None,
             progress: bool = False, max_steps: int | None = None, max_seconds: float | None = None) -> Trajectory:
    """Simulate the arm from ``(q0, qd0)`` for ``duration`` seconds.

    Parameters
    ----------
    model : Model
    q0, qd0 : array_like, shape (..., n)
        Initial joint positions [rad or m] and velocities [rad/s or m/s].
    duration : float
        Simulated time [s], > 0.
    torque : None, array_like of shape (..., n), or callable
        Zero, a constant torque [N m or N], or ``torque(t, q, qd) -> tau``
        evaluated at every stage of every step (with arrays of the batch's
        shape ``(..., n)``).  The constant and the callback's result follow
        one rule for every method: shape ``(n,)`` (the same for every arm of
        a batch) or the batch's ``(..., n)`` (or one that broadcasts to it);
        a scalar is not broadcast to the joints.  Before a fixed-step run the
        callback is also called ``2 n + 1`` times at ``t = 0`` near the start
        state, for the stability estimate (see Warns).
    dt : float
        Largest integration step [s] of the fixed-step methods: the run takes
        ``ceil(duration / dt)`` equal steps of ``duration / steps`` (``dt``
        itself when it divides ``duration``; `Trajectory.dt` is the step
        taken).  The output step of the adaptive ones when ``every`` is None.
    method : str
        A fixed-step method (``'euler'``, ``'semi_implicit_euler'``,
        ``'midpoint'``, ``'rk4'``, ``'implicit_damping'``) or an adaptive one of
        scipy's `solve_ivp` (``'RK45'``, ``'DOP853'``, ``'Radau'``, ``'BDF'``,
        ``'LSODA'``), or ``'stick_slip'`` (event-driven Coulomb friction with
        DOP853, accurate to ``rtol``; one arm, no batch).  For stiff viscous
        friction or Coulomb friction use ``'implicit_damping'`` (fast, first
        order) or ``'stick_slip'`` (accurate); for a stiff torque callback
        (high-gain control) a smaller ``dt`` (the `StabilityWarning` gives it)
        or ``'Radau'`` / ``'BDF'``, which treat the callback implicitly too.
        ``'Radau'``, ``'BDF'`` and ``'LSODA'`` are given the exact Jacobian of
        the state equation (`rne.simulation.adaptive.state_jacobian`).  Any
        case is accepted where it names one method (``'RK4'``, ``'rk45'``;
        `method_name`), and the trajectory records the name as spelled here.
    every : float, optional
        Recording interval [s], a multiple of the step taken; default every
        step.  Recording has a cost: every sample of an adaptive or
        event-driven run is one more dynamics evaluation (for ``qdd`` and
        ``tau``), so record sparsely where speed matters.
    rtol, atol : float
        Tolerances of the adaptive and event-driven methods.
    f_tool : None, array_like of shape (..., 6), or callable
        The wrench the end effector exerts ON the environment at the tool
        point, base-frame axes [N, N m] (Craig's ``f_{N+1}, n_{N+1}``; see
        `rne.rnea`): constant, or ``f_tool(t, q, qd)`` evaluated like
        ``torque``.  E.g. ``f_tool=lambda t, q, qd: -k * (p(q) - p0)`` for a
        spring the hand pulls on.
    f_ext : None, array_like of shape (..., n, 6), or callable
        The wrenches the environment exerts ON the bodies, base-frame axes,
        moments about the link-frame origins (see `rne.rnea`); constant or
        ``f_ext(t, q, qd)``.
    tool : array_like, shape (3,) or (4, 4), optional
        Where ``f_tool`` acts, in the last link's frame (default its origin).
    progress : bool
        Show the run's progress in simulated time on stderr: a tqdm bar when
        tqdm is installed, else a plain line at every tenth of the run.  A
        compiled fixed-step loop is then run in spans of about 0.2 s of wall
        time (the same arithmetic and records), reporting between them.
    max_steps : int, optional
        At most this many steps: an adaptive or event-driven run that needs
        more ends with `LimitError` naming the time it reached (the sign of a
        stiff problem, or of a tolerance too tight); a fixed-step run of
        more steps (``ceil(duration / dt)``) raises it before starting.
    max_seconds : float, optional
        A wall-time cap [s]: the run ends with `LimitError`, naming the time
        reached, at the first step (adaptive) or span of steps (fixed-step)
        that ends past it.

    Returns
    -------
    Trajectory
        ``tau`` records the applied joint torques; ``work_tau`` includes the
        work of the external wrenches, so that the energy balance still closes.

    Warns
    -----
    StabilityWarning
        A fixed-step method's step exceeds the largest stable step estimated
        at the start state: ``h * rate > STABILITY[method]``, ``rate`` the
        largest ``|lambda|`` of the closed loop linearized there (the torque
        callback's damping and stiffness, the arm's friction and gravity,
        against ``M``; `closed_loop_rates`); ``implicit_damping`` (limit 2)
        leaves out the viscous friction it takes implicitly.  The message gives
        the largest stable ``dt``.
    CoulombWarning
        A method other than ``stick_slip`` and ``implicit_damping`` on a model
        with Coulomb friction: fixed-step explicit methods let joints that
        should stick creep, adaptive ones may crawl.

    Raises
    ------
    FloatingPointError
        The integration blew up; the message says what would work (a smaller
        ``dt`` with its value, or a method that treats the stiffness
        implicitly), never the method that failed.
    LimitError
        ``max_steps`` or ``max_seconds`` reached before ``duration``: a
        RuntimeError with the time reached (``.t``), the cap (``.limit``) and
        the trajectory so far (``.trajectory``, None for a fixed-step run
        refused before it started).
    """
    check_model(model)
    duration, dt = positive("duration", duration), positive("dt", dt)
    method = method_name(method)
    if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer))
                                  or max_steps < 1):
        raise ValueError(f"max_steps must be a positive whole number of steps, got {max_steps!r}")
    max_seconds = None if max_seconds is None else positive("max_seconds", max_seconds)
    q, qd, shape, dtype = _state(model, q0, qd0, ("q0", "qd0"), "simulate")
    system = System(model, torque, shape, dtype, method, f_tool=f_tool, f_ext=f_ext, tool=tool)
    steps = _steps(duration, dt)
    h = duration / steps
    stride = 1
    if every is not None:
        every = positive("every", every)
        stride = int(round(every / h))
        if stride < 1 or abs(stride * h - every) > 1e-9 * every:
            taken = "" if h == dt else f" (duration / ceil(duration / dt), for dt = {dt:g} s)"
            raise ValueError(f"every must be a multiple of the step taken, {h:g} s{taken}; got {every!r}")
    warn_coulomb(model, method)
    label = f"simulate {method} ({model.name or 'model'})"
    if method in ADAPTIVE or method in EVENT_DRIVEN:
        rtol, atol = positive("rtol", rtol), positive("atol", atol)
        limits = dict(progress=Progress(label, duration, progress), max_steps=max_steps, max_seconds=max_seconds)
        if method == "stick_slip":
            return simulate_events(system, q, qd, shape, steps, h, stride, rtol, atol, **limits)
        return simulate_adaptive(system, q, qd, shape, steps, h, stride, method, rtol, atol, **limits)
    if max_steps is not None and steps > max_steps:
        raise LimitError(f"{method}: duration {duration:g} s takes {steps} steps of {h:g} s, more than max_steps = "
                         f"{max_steps}; it would reach t = {max_steps * h:g} s: raise max_steps or dt, or shorten "
                         "the duration", max_steps * h, "max_steps")
    check_stability(system, method, q, qd, h)
    pace = Pace(steps, h, Progress(label, duration, progress), max_seconds)
    T, X, S, _, nfev, reached = _fixed(system, method, q, qd, steps, h, stride, pace)
    n = model.n
    tr = Trajectory(t=T, q=X[..., :n], qd=X[..., n:2 * n], qdd=S[..., :n], tau=S[..., n:], model=model,
                    method=method, work_tau=X[..., 2 * n], work_friction=X[..., 2 * n + 1], nfev=nfev, dt=h)
    if reached < steps:
        raise LimitError(f"{method} stopped at t = {reached * h:g} s of {duration:g} s after max_seconds = "
                         f"{max_seconds:g} s of wall time ({reached} of {steps} steps); raise max_seconds, or use a "
                         "larger dt", reached * h, "max_seconds", tr)
    return tr
