"""Simulation: Craig's UPDATE procedure and `simulate`, with integrators as data.

The package: `run` (`update`, `simulate` and the fixed-step runs), `methods`
(the methods as data and the one explicit step), `loop` (the one fixed-step
loop), `system` (the arm as ``qdd = f(t, q, qd)``), `implicit`
(``implicit_damping``), `events` (``stick_slip``), `adaptive` (scipy), `guards`
(stability), `trajectory`.

The state is ``(q, qd)``; the dynamics are ``qdd = forward_dynamics(q, qd, tau)``.
Fixed-step methods:

* ``"euler"`` -- Craig sec. 6.12: ``qd' = qd + qdd h``, ``q' = q + qd h + qdd h^2 / 2``
  (first order);
* ``"semi_implicit_euler"`` -- ``qd' = qd + qdd h``, ``q' = q + qd' h``
  (first order; symplectic only when ``M`` is constant -- for an arm the
  velocity terms break that and the energy drifts: see
  benchmarks/results/integrators.md);
* ``"midpoint"``, ``"rk4"`` -- explicit Runge-Kutta methods given by their
  Butcher tableaus (`TABLEAUS`), orders 2 and 4, run by one generic step
  (`methods.step`);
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
W_friction`` closes to the integrator's error (`Trajectory.work`).

Guards (`guards`): before stepping, a fixed-step method estimates the stiffest
rate of the closed loop -- the arm's friction and gravity and the applied
torque, a callback's damping and stiffness included -- and warns
(`StabilityWarning`) when its step exceeds the largest stable one, giving
that ``dt``; a run that blows up raises `FloatingPointError` with what would
work (a smaller ``dt`` with its value, or a method that treats the stiffness
implicitly), never the method that failed, instead of returning inf or NaN.
A method that mistreats Coulomb friction (the explicit fixed-step ones, which
take it as ``coulomb * sign(qd)`` and let stuck joints creep, and the adaptive
ones, which crawl at its jumps) warns with a `CoulombWarning` naming
``stick_slip`` and ``implicit_damping``.

Long runs (`progress`): ``simulate(..., progress=True)`` shows the run in
simulated time (tqdm, or a plain line on stderr); ``max_steps`` and
``max_seconds`` cap a run, which then ends with `LimitError` naming the time
it reached and holding the trajectory so far.  A numba torque callback
(``@numba.njit``, e.g. calling the kernels of `rne.jit`) runs inside the
compiled loop, compiled at once; compiles that take long are announced on
the ``"rne"`` logger.

Steps: a fixed-step run covers ``duration`` with ``ceil(duration / dt)``
equal steps ``h = duration / steps`` -- ``dt`` is the largest step, and is
taken exactly when it divides the duration (``duration = 1``, ``dt = 0.3``:
four steps of 0.25 s).  `Trajectory.dt` is the step taken; the messages name it.
"""

from .adaptive import ADAPTIVE
from .guards import CoulombWarning, StabilityWarning, closed_loop_rates, damping_rate
from .implicit import solve_stick_slip
from .methods import METHODS, STABILITY, TABLEAUS, TAYLOR, Tableau, Taylor
from .progress import LimitError
from .run import EVENT_DRIVEN, method_name, simulate, update
from .trajectory import Trajectory

__all__ = [
    "Taylor", "Tableau", "TAYLOR", "TABLEAUS", "METHODS", "ADAPTIVE", "EVENT_DRIVEN", "STABILITY", "StabilityWarning",
    "CoulombWarning", "update", "simulate", "Trajectory", "damping_rate", "closed_loop_rates", "solve_stick_slip",
    "method_name", "LimitError",
]
