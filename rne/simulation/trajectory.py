"""`Trajectory`: a simulated motion and its energy balance."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..dynamics import energy as _energy
from .._typing import FloatArray

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["Trajectory"]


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
        Work done on the arm by the applied torques (and by the external
        wrenches, if any), and work taken out by friction (>= 0), from
        ``t = 0`` [J]; integrated with the state by the same method and steps
        (see `work`).
    nfev : int
        Number of dynamics evaluations of the run (one ``forward_dynamics``,
        or one mass matrix plus bias torques for ``implicit_damping``).
    njev : int or None
        Number of Jacobian evaluations of the implicit adaptive methods
        (``Radau``, ``BDF``, ``LSODA``); None for the others.
    dt : float
        The step the fixed-step methods took [s], ``duration / ceil(duration
        / dt)`` (the ``dt`` given when it divides the duration); for the
        adaptive and event-driven methods the output step.
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    tau: FloatArray
    model: Model
    method: str
    # filled in by every simulation (None only for a Trajectory built by hand)
    work_tau: FloatArray = None  # type: ignore[assignment]
    work_friction: FloatArray = None  # type: ignore[assignment]
    nfev: int = None  # type: ignore[assignment]
    njev: int | None = None
    dt: float = None  # type: ignore[assignment]

    def energy(self) -> tuple[FloatArray, FloatArray]:
        """Kinetic and potential energy at every sample, each ``(T, ...)`` [J]."""
        return _energy(self.model, self.q, self.qd)

    @property
    def total_energy(self) -> FloatArray:
        """Kinetic plus potential energy, ``(T, ...)`` [J]."""
        kinetic, potential = self.energy()
        return kinetic + potential

    def work(self) -> tuple[FloatArray, FloatArray]:
        """Cumulative work of the applied torques and of friction, each ``(T, ...)`` [J].

        ``W_tau = int qd . tau dt`` and ``W_friction = int qd . F dt >= 0``, so the
        energy balance reads ``total_energy - total_energy[0] = W_tau - W_friction``
        up to the integrator's error (`energy_error`).
        """
        return self.work_tau, self.work_friction

    def energy_error(self) -> FloatArray:
        """Residual of the energy balance ``E - E0 - (W_tau - W_friction)``, ``(T, ...)`` [J].

        Zero for the exact motion; for a simulation it is the integrator's
        energy error (its drift, when there is no friction and no torque).
        """
        E = self.total_energy
        return E - E[0] - (self.work_tau - self.work_friction)

    def __len__(self) -> int:
        return len(self.t)
