"""The worked exercises of Craig's chapter 6 (the arms: `rne.models.craig`).

Each ``matlab_6x`` / ``programming_exercise`` function computes an exercise's
answer and returns it as arrays; `report` prints the answer of one exercise by
name, as ``rne exercise NAME`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import inertia, models
from .dynamics import gravity_torques, mass_matrix, rnea
from .simulation import simulate
from .kinematics import fkine, jacobian, jacobian_dot

__all__ = [
    "CRAIG3_TESTS", "HANGING", "programming_exercise", "verdicts",
    "ResolvedRate", "matlab_6a", "matlab_6b", "matlab_6c", "table_memory", "report", "EXERCISES",
]

HANGING = np.radians([-90.0, 0.0, 0.0])

#: The Programming Exercise's three tests:
#: (name, theta0 [deg], viscous [N m s/rad], simulated time [s]).
#: Test (c) runs until the damped swing has died out (its slowest mode decays
#: with a time constant of about 2.5 s).
CRAIG3_TESTS = (
    ("a", (-90.0, 0.0, 0.0), 0.0, 5.0),
    ("b", (30.0, 30.0, 10.0), 0.0, 5.0),
    ("c", (30.0, 30.0, 10.0), 5.0, 20.0),
)


def programming_exercise(dt=1e-3, every=0.1, method="euler", scale=1.0):
    """Tests (a), (b), (c) of Craig's Programming Exercise, part 6, on craig3.

    Parameters
    ----------
    dt : float
        Integration step [s] (the exercise: 1 ms).
    every : float
        Printing / recording interval [s] (the exercise: 0.1 s).
    method : str
        Fixed-step method (the exercise: Euler).
    scale : float
        Factor on each test's simulated time.

    Returns
    -------
    dict
        Test name -> `Trajectory` sampled every ``every`` seconds.
    """
    out = {}
    for name, theta0, viscous, duration in CRAIG3_TESTS:
        model = models.craig3(viscous=viscous)
        out[name] = simulate(model, np.radians(theta0), np.zeros(3), duration * scale, dt=dt, method=method, every=every)
    return out


def verdicts(runs):
    """One line per test of `programming_exercise`: at rest / energy drift / decay to rest."""
    a, b, c = runs["a"], runs["b"], runs["c"]
    moved = np.max(np.abs(a.q - a.q[0]))
    lines = [f"(a) {'at rest' if moved < 1e-9 else 'MOVED'}: largest joint excursion {moved:.1e} rad"]
    E = b.total_energy
    drift = E[-1] - E[0]
    lines.append(
        f"(b) energy drift of the {b.method} integrator: {drift:+.4f} J over {b.t[-1]:g} s "
        f"({drift / abs(E[0]) * 100:+.2f}% of E0 = {E[0]:.3f} J; no friction, so the exact motion keeps E constant)"
    )
    err = np.degrees(np.max(np.abs(c.q[-1, :2] - HANGING[:2])))
    speed = np.max(np.abs(c.qd[-1]))
    ok = err < 0.1 and speed < 1e-3
    lines.append(
        f"(c) {'decays to the hanging rest' if ok else 'NOT at rest yet'}: after {c.t[-1]:g} s, "
        f"|(theta1, theta2) - (-90, 0)| = {err:.1e} deg, |thetadot| = {speed:.1e} rad/s "
        f"(theta3 = {np.degrees(c.q[-1, 2]):.2f} deg: link 3's centre of mass is on its axis, so any theta3 is at rest)"
    )
    return lines


@dataclass(frozen=True)
class ResolvedRate:
    """MATLAB exercise 6A's run: arrays over the control steps.

    Attributes
    ----------
    t : (T,) [s]; theta, thetadot, thetaddot : (T, 2) [rad, rad/s, rad/s^2];
    x, y, phi : (T,) tip pose [m, m, rad]; tau : (T, 2) [N m]; gravity : bool
    """

    t: np.ndarray
    theta: np.ndarray
    thetadot: np.ndarray
    thetaddot: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    tau: np.ndarray
    gravity: bool


def matlab_6a(gravity=True, theta0_deg=(10.0, 90.0), xdot=(0.0, 0.5), duration=1.0, step=0.01):
    """MATLAB exercise 6A: resolved-rate motion of planar2_steel with inverse dynamics.

    Each control step: ``thetadot = J^-1 Xdot`` (tip Jacobian, base frame),
    ``thetaddot = -J^-1 Jdot thetadot`` (constant ``Xdot``), the torques by
    Newton-Euler, then ``theta += thetadot * step``.

    Returns
    -------
    ResolvedRate
    """
    model = models.planar2_steel(gravity=gravity)
    tip = (0.5, 0.0, 0.0)  # the end of link 2 (L2 = 0.5 m) in frame {2}
    Xd = np.asarray(xdot, float)
    steps = int(round(duration / step))
    theta = np.radians(theta0_deg)
    rec = {k: [] for k in ("t", "theta", "thetadot", "thetaddot", "x", "y", "phi", "tau")}
    for k in range(steps + 1):
        J = jacobian(model, theta, tool=tip)[:2]
        if abs(np.linalg.det(J)) < 1e-9:
            raise ValueError(f"the arm reached a singular configuration at t = {k * step:g} s")
        thd = np.linalg.solve(J, Xd)
        thdd = -np.linalg.solve(J, jacobian_dot(model, theta, thd, tool=tip)[:2] @ thd)
        T = fkine(model, theta, tool=tip)
        for key, value in zip(rec, (k * step, theta, thd, thdd, T[0, 3], T[1, 3], theta.sum(),
                                    rnea(model, theta, thd, thdd))):
            rec[key].append(value)
        theta = theta + thd * step
    return ResolvedRate(**{k: np.array(v) for k, v in rec.items()}, gravity=gravity)


def matlab_6b():
    """MATLAB exercise 6B: planar3 torques by Newton-Euler and the gravity load.

    Returns
    -------
    tau, g : ndarray, shape (3,)
        [N m] at theta = (10, 20, 30) deg, thetadot = (1, 2, 3) rad/s,
        thetaddot = (0.5, 1, 1.5) rad/s^2.
    """
    model = models.planar3()
    q = np.radians([10.0, 20.0, 30.0])
    return rnea(model, q, [1.0, 2.0, 3.0], [0.5, 1.0, 1.5]), gravity_torques(model, q)


def matlab_6c(method="rk4", dt=1e-3, duration=4.0, every=0.01):
    """MATLAB exercise 6C: planar3 without gravity under tau = (20, 5, 1) N m.

    Returns
    -------
    traj : Trajectory
        The run with ``method`` and step ``dt``.
    error : float
        Largest joint-angle difference [rad] from a DOP853 reference run at
        rtol = 1e-12 over the whole run.
    """
    model = models.planar3().replace(gravity=(0.0, 0.0, 0.0))
    q0, tau = np.radians([-60.0, 90.0, 30.0]), np.array([20.0, 5.0, 1.0])
    traj = simulate(model, q0, np.zeros(3), duration, torque=tau, dt=dt, method=method, every=every)
    ref = simulate(model, q0, np.zeros(3), duration, torque=tau, dt=every, method="DOP853", rtol=1e-12, atol=1e-12)
    return traj, float(np.max(np.abs(traj.q - ref.q)))


def table_memory(n=3, levels=16):
    """Craig ex. 6.7: memory to tabulate a general ``n``-joint arm's dynamics.

    Returns
    -------
    dict
        ``'tau'``: a table of tau over (q, qd, qdd) needs ``n levels^(3n)``
        locations; ``'structured'``: the configuration-space form
        ``tau = M(q) qdd + B(q)[qd qd] + C(q)[qd^2] + G(q)`` tabulates only
        functions of q: ``levels^n`` cells of ``n(n+1)/2`` (M, symmetric) +
        ``n * n(n-1)/2`` (B) + ``n^2`` (C) + ``n`` (G) numbers.
    """
    per_cell = n * (n + 1) // 2 + n * n * (n - 1) // 2 + n * n + n
    return {"tau": n * levels ** (3 * n), "structured": levels**n * per_cell, "per_cell": per_cell}


def _fmt(v):
    return "(" + ", ".join(f"{x:.4f}" for x in np.atleast_1d(v)) + ")"


def _report_6b():
    tau, g = matlab_6b()
    return [
        "MATLAB 6B: planar3 (L = 4, 3, 2 m; m = 20, 15, 10 kg; Izz = 0.5, 0.2, 0.1 kg m^2; g = 9.81 along -Y0)",
        "theta = (10, 20, 30) deg, thetadot = (1, 2, 3) rad/s, thetaddot = (0.5, 1, 1.5) rad/s^2",
        f"joint torques by Newton-Euler  tau = {_fmt(tau)} N m",
        f"gravity load alone             G   = {_fmt(g)} N m",
    ]


def _report_6c():
    traj, err = matlab_6c()
    return [
        "MATLAB 6C: planar3, no gravity, tau = (20, 5, 1) N m, theta0 = (-60, 90, 30) deg, thetadot0 = 0, 4 s",
        f"final theta    = {_fmt(np.degrees(traj.q[-1]))} deg",
        f"final thetadot = {_fmt(traj.qd[-1])} rad/s",
        f"RK4 at dt = 1 ms agrees with a DOP853 reference (rtol 1e-12) to {err:.1e} rad "
        "(the reference's own accuracy)",
    ]


def _report_6a():
    lines = ["MATLAB 6A: planar2_steel (L = 1.0, 0.5 m steel bars), theta0 = (10, 90) deg, Xdot = (0, 0.5) m/s, 1 s"]
    for g in (False, True):
        run = matlab_6a(gravity=g)
        peak = np.max(np.abs(run.tau), axis=0)
        lines.append(f"{'with' if g else 'no  '} gravity: peak |tau| = {_fmt(peak)} N m; final theta = "
                     f"{_fmt(np.degrees(run.theta[-1]))} deg; tip moved to ({run.x[-1]:.4f}, {run.y[-1]:.4f}) m")
    return lines


def _report_pe():
    runs = programming_exercise()
    return ["Programming Exercise 6 on craig3 (Euler, 1 ms)"] + verdicts(runs)


def _report_6_1():
    m, r, h = 1.0, 1.0, 1.0
    I = inertia.cylinder(m, r, h, axis="z")
    return ["6.1: right circular cylinder (mass m, radius r, height h, axis Z) about its centre of mass:",
            "Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12, products zero",
            f"for m = r = h = 1: diag{_fmt(np.diag(I))} kg m^2"]


def _report_6_7():
    t = table_memory()
    return ["6.7: tabulating a 3-joint arm with 16 levels for each q, qd, qdd:",
            f"tau(q, qd, qdd) directly: 3 * 16^9 = {t['tau']:.3e} locations",
            f"M(q), B(q), C(q), G(q) over q only: 16^3 * {t['per_cell']} = {t['structured']} locations"]


def _report_6_11():
    from .model import Link, Model

    Im, Izz, eta = 0.01, 1.0, 100.0
    arm = Model.from_mdh([Link(mass=1.0, inertia=np.diag([0.5, 0.5, Izz]), armature=Im, gear_ratio=eta)])
    at_joint = mass_matrix(arm, [0.0])[0, 0]
    return ["6.11: a link of inertia I about its axis driven through a gear ratio eta by a rotor Im:",
            "seen from the motor shaft the total inertia is Im + I / eta^2; at the joint it is I + eta^2 Im",
            f"for I = {Izz} kg m^2, Im = {Im} kg m^2, eta = {eta:g}: rne's M = {at_joint:.1f} kg m^2 at the joint, "
            f"M / eta^2 = {at_joint / eta**2:.4f} kg m^2 at the motor"]


#: Exercise name -> function returning the lines of its answer.
EXERCISES = {"PE": _report_pe, "6A": _report_6a, "6B": _report_6b, "6C": _report_6c,
             "6.1": _report_6_1, "6.7": _report_6_7, "6.11": _report_6_11}


def report(name):
    """The answer of exercise ``name`` (see `EXERCISES`) as printable lines."""
    key = str(name).upper()
    if key not in EXERCISES:
        raise ValueError(f"unknown exercise {name!r}; known: {', '.join(EXERCISES)}")
    return EXERCISES[key]()
