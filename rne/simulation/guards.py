"""Guards of the fixed-step methods: the stable step of the closed loop, Coulomb friction.

Before a fixed-step run, `check_stability` estimates the stiffest rate of the
*closed loop* -- the arm with its friction and gravity under the applied torque,
a torque callback included -- from its linearization at the start state::

    M(q) dqdd = K dq + D dqd,      K = d(tau - h)/dq,   D = d(tau - h)/dqd

``tau`` the applied torque (the callback's derivatives by one-sided
differences: ``2 n + 1`` more calls of it at ``t = 0``), ``h = C qd + g +
viscous qd`` (its derivatives exact, `rne.rnea_derivatives`; Coulomb
friction, whose derivative is a jump, left out).  The
rates are the eigenvalues ``lambda`` of the generalized eigenproblem
``[[I, 0], [0, M]] x' = [[0, I], [K, D]] x``; an explicit method of stability
interval ``s`` (`STABILITY`) is stable while ``h * max |lambda| <= s`` (the
real-axis interval, for damped and oscillating modes alike: RK4 2.785 on the
real axis, 2.83 on the imaginary one).  ``implicit_damping`` takes the viscous
friction at the new velocity and everything else -- the callback too --
explicitly, like semi-implicit Euler (``s = 2``): its rate leaves the viscous
friction out.

A step beyond the limit warns (`StabilityWarning`) with the largest stable
``dt``; the advice is kept on the `rne.simulation.system.System`, whose
blow-up error repeats it: a smaller ``dt`` with its value, and the methods that
would work (``implicit_damping`` where the stiffness is the viscous friction;
scipy's implicit ``Radau`` / ``BDF``, which treat the whole dynamics, a torque
callback included, implicitly; ``stick_slip`` where there is Coulomb
friction) -- never the method that failed.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..derivatives import rnea_derivatives
from ..dynamics import mass_matrix
from .methods import STABILITY

if TYPE_CHECKING:
    from ..model import Model
    from .system import System

__all__ = ["StabilityWarning", "CoulombWarning", "damping_rate", "closed_loop_rates", "check_stability",
           "warn_coulomb", "IMPLICIT_DAMPING_STABILITY", "ESTIMATE_STATES"]

#: ``implicit_damping`` is explicit in everything but the viscous friction:
#: semi-implicit Euler's stability interval.
IMPLICIT_DAMPING_STABILITY = 2.0

#: The rates of a batch are estimated on at most this many of its states
#: (evenly spaced): the eigenvalues cost about 50 us per state.
ESTIMATE_STATES = 64


class StabilityWarning(RuntimeWarning):
    """A fixed-step method's step exceeds the estimated stability limit of the closed loop."""


class CoulombWarning(RuntimeWarning):
    """A method that mistreats Coulomb friction's jump at ``qd = 0`` (joints that should stick creep)."""


def damping_rate(model: Model, q: ArrayLike) -> float:
    """Fastest decay rate of the viscous friction, ``max eig(M(q)^-1 B)`` [1/s].

    An explicit method with step ``h`` is stable on the damping only if
    ``h * damping_rate <= STABILITY[method]``.  `closed_loop_rates` adds the
    applied torque's damping and stiffness, and gravity's.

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


def _rate(M, K, D):
    """``max |lambda|`` of ``[[I, 0], [0, M]] x' = [[0, I], [K, D]] x`` over a batch ``(N, n, n)``."""
    N, n = M.shape[0], M.shape[-1]
    A = np.zeros((N, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    try:
        A[:, n:, :n], A[:, n:, n:] = np.linalg.solve(M, K), np.linalg.solve(M, D)
        lam = np.linalg.eigvals(A)
    except np.linalg.LinAlgError:                 # a singular M: the run itself says so, clearly
        return math.nan
    return float(np.max(np.abs(lam))) if np.all(np.isfinite(lam)) else math.nan


def closed_loop_rates(system: System, q: NDArray[Any], qd: NDArray[Any], t: float = 0.0) -> tuple[float, float]:
    """Stiffest rates of the closed loop at a state, from its linearization [1/s].

    Parameters
    ----------
    system : rne.simulation.system.System
        The arm and its applied torque (a callback is called ``2 n + 1``
        times, with the state's batch shape).
    q, qd : ndarray, shape system.shape + (n,)
        The state (for a batch, the rates of at most `ESTIMATE_STATES` of
        its states).
    t : float

    Returns
    -------
    rate : float
        ``max |lambda|`` of the whole closed loop: what an explicit method sees
        (NaN where ``M`` is singular).
    explicit : float
        The same without the viscous friction: what ``implicit_damping``
        treats explicitly.
    """
    model, n = system.model, system.n
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    N = q.reshape(-1, n).shape[0]
    pick = np.unique(np.linspace(0, N - 1, min(N, ESTIMATE_STATES)).round().astype(int))
    qp, qdp = q.reshape(-1, n)[pick], qd.reshape(-1, n)[pick]
    B = np.diag(np.asarray(model.viscous, float))
    dq, dqd = rnea_derivatives(model, qp, qdp, np.zeros_like(qp))   # of C qd + g + F(qd): F's derivative is B
    K, D = -dq, B - dqd                                              # of tau - (C qd + g)
    if system.callback:
        tau0 = system.torque_array(t, q, qd).reshape(-1, n)
        step = math.sqrt(float(np.finfo(system.dtype).eps))      # one-sided differences in the working precision
        for x, cols in ((q, K), (qd, D)):
            for j in range(n):
                e = step * max(1.0, float(np.max(np.abs(x[..., j]))))
                y = x.copy()
                y[..., j] += e
                tau = system.torque_array(t, y, qd) if x is q else system.torque_array(t, q, y)
                cols[..., j] += ((tau.reshape(-1, n) - tau0) / e)[pick]
    M = mass_matrix(model, qp).astype(float)
    return _rate(M, K, D - B), _rate(M, K, D)


#: The advised step is the estimated stability limit divided by this: the limit holds at the start state,
#: and the closed loop's rates change along the motion.
ADVICE_MARGIN = 2.0


def check_stability(system, method, q, qd, h):
    """Estimate the largest stable step of a fixed-step method; warn when ``h`` exceeds it.

    Sets ``system.advice``: what to do should the run blow up (see the module
    docstring).  Returns the estimated largest stable step [s] (inf when
    nothing limits it, NaN when ``M`` is singular at the start).
    """
    if method not in STABILITY and method != "implicit_damping":
        return math.inf
    model = system.model
    rate, explicit = closed_loop_rates(system, q, qd)
    s = STABILITY.get(method, IMPLICIT_DAMPING_STABILITY)
    seen = explicit if method == "implicit_damping" else rate
    if math.isnan(seen) or math.isnan(rate):
        return math.nan
    limit = s / seen if seen > 0 else math.inf
    fixes = []
    if method != "implicit_damping" and explicit * h <= IMPLICIT_DAMPING_STABILITY < rate * h:
        fixes.append("method='implicit_damping' (the stiff part is the viscous friction, which it takes implicitly)")
    if model.constants.has_coulomb:
        fixes.append("method='stick_slip' (adaptive, so its steps shrink to the stiffness; exact Coulomb friction)")
    else:
        fixes.append("method='Radau' or 'BDF' (implicit and adaptive: they treat the whole dynamics, "
                     "the torque callback included, implicitly)")
    where = ("the torque callback's damping and stiffness with the arm's friction and gravity" if system.callback
             else "the arm's friction and gravity")
    if h > limit:
        step = (f"dt <= {_down(limit / ADVICE_MARGIN)} s (the largest stable step of {method!r} estimated at the "
                f"start state is {_down(limit)} s; at the limit itself a run grows as the arm's inertia changes)")
        system.advice = f"use {step}, or " + ", or ".join(fixes)
        warnings.warn(
            f"method {method!r} with step {h:g} s is unstable on this closed loop: its stiffest rate "
            f"{'without the viscous friction ' if method == 'implicit_damping' else ''}is {seen:.4g} 1/s "
            f"({where}, against M at the start state), and h * rate = {h * seen:.3g} exceeds the "
            f"method's stability limit {s:g}; {system.advice}",
            StabilityWarning, stacklevel=3)
    else:
        held = (f" (the start state's estimate of the largest stable step, {_down(limit)} s, did not hold "
                "along the motion)") if math.isfinite(limit) else ""
        system.advice = f"use a smaller dt, e.g. {_down(h / 4)} s{held}, or " + ", or ".join(fixes)
    return limit


def _down(x):
    """``x`` rounded down to 2 significant digits, as text (``inf`` stays)."""
    if not math.isfinite(x):
        return "inf"
    e = math.floor(math.log10(x)) - 1
    return f"{math.floor(x / 10**e) * 10**e:.2g}"


def warn_coulomb(model, method):
    """Warn when a method other than ``stick_slip`` / ``implicit_damping`` meets Coulomb friction."""
    if not model.constants.has_coulomb or method in ("stick_slip", "implicit_damping"):
        return
    if method in STABILITY:
        why = (f"the fixed-step method {method!r} takes Coulomb friction as coulomb * sign(qd), so a joint "
               "that should stick creeps or chatters around qd = 0 (the Puma 560 at rest creeps by "
               "0.03-0.05 deg in 1 s with rk4)")
    else:
        why = (f"adaptive method {method!r} on Coulomb friction: the friction jumps at qd = 0, so the "
               "error control shrinks the step at every stick or reversal and the run can crawl")
    warnings.warn(f"{why}; method='stick_slip' (event-driven, accurate to rtol) or 'implicit_damping' "
                  "(exact stick-slip, first order) treat it exactly", CoulombWarning, stacklevel=3)
