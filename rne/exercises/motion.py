"""The exercises that move: the Programming Exercise's simulator and its three tests, MATLAB 6A-6C,
the one-link arm of 6.12 and the table memory of 6.7, as arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import models
from ..dynamics import gravity_torques, rnea
from ..kinematics import fkine, jacobian, jacobian_dot, link_kinematics
from ..model import Link, Model
from ..simulation import simulate


def _fmt(v, digits=4):
    return "(" + ", ".join(f"{x:.{digits}f}" for x in np.atleast_1d(v)) + ")"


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

#: Link 3's moment of inertia about joint 3's axis in craig3 [kg m^2].
CRAIG3_I3 = 0.1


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
        out[name] = simulate(model, np.radians(theta0), np.zeros(3), duration * scale,
                             dt=dt, method=method, every=every)
    return out


#: Position update ``q' = q + h qd + k h^2 qdd`` of the one-stage methods, by ``k``
#: (``semi_implicit_euler``: ``q' = q + h qd'``, the same as ``k = 1``).
_POSITION_KICK = {"euler": 0.5, "semi_implicit_euler": 1.0}


def conserved_6c(traj, inertia3=CRAIG3_I3):
    """Test (c)'s conserved quantity ``I3 phi3' + v theta3`` along a craig3 run.

    Joint 3's row of craig3's dynamics is ``I3 (thdd1 + thdd2 + thdd3) = tau3 - v thd3``
    (link 3's centre of mass is on joint 3's axis, so neither gravity nor the
    motion of joints 1 and 2 exerts a moment about it).  With ``tau3 = 0``,
    ``Q = I3 phi3' + v theta3`` (``phi3 = theta1 + theta2 + theta3``) is constant.

    Parameters
    ----------
    traj : Trajectory
        A run of ``models.craig3(viscous=v)``, ``q, qd`` of shape ``(T, 3)``.
    inertia3 : float
        ``I3`` [kg m^2] (craig3: 0.1).

    Returns
    -------
    Q : ndarray, shape (T,)
        ``I3 phi3' + v theta3`` at every sample [N m s].
    predicted : ndarray, shape (T,)
        ``Q - Q[0]`` that the integrator makes exactly [N m s]: Craig's Euler
        (``q' = q + h qd + h^2 qdd / 2``) changes ``Q`` by ``v h^2 thdd3 / 2`` per
        step, ``v h (thd3 - thd3[0]) / 2`` in all; semi-implicit Euler by twice
        that; Runge-Kutta and multistep methods keep linear invariants, so 0.
    """
    v = float(traj.model.viscous[2])
    q, qd = np.asarray(traj.q), np.asarray(traj.qd)
    Q = inertia3 * qd.sum(axis=-1) + v * q[..., 2]
    kick = _POSITION_KICK.get(traj.method, 0.0)
    h = 0.0
    if kick:
        if not traj.nfev:
            raise ValueError("the trajectory does not record its number of steps (nfev)")
        h = (traj.t[-1] - traj.t[0]) / traj.nfev         # one evaluation per step
    return Q, kick * v * h * (qd[..., 2] - qd[0, 2])


#: The times [s] at which `motion_b` (and the answer of test (b)) gives a run's
#: distance from the exact motion.
MOTION_B_TIMES = (0.5, 1.0, 3.0, 5.0)


def motion_b(run=None, rtol=1e-12, times=MOTION_B_TIMES):
    """Test (b) of the Programming Exercise: the motion it must show, and how far a run is from it.

    Link 3's centre of mass is on joint 3's axis and no torque acts at joint 3,
    so joint 3's row of craig3's dynamics is ``I3 (thdd1 + thdd2 + thdd3) = 0``:
    started at rest, link 3 keeps its orientation in space,
    ``phi3 = theta1 + theta2 + theta3`` stays at its initial 70 deg for good.
    The arm moves as a double pendulum (links 1 and 2, with ``m2 + m3`` at the
    end of link 2) carrying a balanced rotor that does not turn;
    ``theta3 = phi3 - theta1 - theta2`` only mirrors the swing of links 1 and 2.
    Euler keeps ``phi3`` too: at every step ``phi3'' = 0`` (to round-off), so
    ``phi3'`` stays 0 and ``phi3`` does not move.  It does not keep the double
    pendulum's motion: that motion magnifies every error, and the run leaves
    the exact one within about a second.  The exact motion is a DOP853 run at a
    tight tolerance, checked against itself at a ten times tighter one.

    Parameters
    ----------
    run : Trajectory, optional
        A run of test (b) on ``models.craig3()`` with equally spaced samples
        (default: the exercise's, Euler with 1 ms steps for 5 s, recorded
        every 0.1 s).
    rtol : float
        Relative (and absolute) tolerance of the DOP853 reference; the
        refined reference uses ``rtol / 10``.
    times : sequence of float
        Times [s] at which to give the run's departure from the reference
        (those within the run; the run's end if none is).

    Returns
    -------
    dict
        ``'run'``; ``'phi3'``, shape (T,): ``theta1 + theta2 + theta3`` along
        the run [deg]; ``'phi3_deviation'``: its largest distance from its
        initial value [deg]; ``'reference'``, ``'refined'``: the DOP853 runs
        at ``rtol`` and ``rtol / 10`` on the run's samples; ``'self_error'``:
        their largest joint-angle difference over the run [deg] (the
        reference's own error); ``'departure'``, shape (T,): the run's largest
        joint-angle difference from the reference at each sample [deg];
        ``'departures'``: time [s] -> departure [deg] at ``times``; ``'rtol'``.
    """
    if run is None:
        theta0 = {name: theta for name, theta, _, _ in CRAIG3_TESTS}["b"]
        run = simulate(models.craig3(), np.radians(theta0), np.zeros(3), 5.0, dt=1e-3, method="euler", every=0.1)
    t = np.asarray(run.t)
    if t.size < 2 or not np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9, atol=0.0):
        raise ValueError("motion_b needs a run with at least two equally spaced samples")
    step = t[-1] / (t.size - 1)
    ref, fine = (simulate(run.model, run.q[0], run.qd[0], t[-1], dt=step, method="DOP853", rtol=tol, atol=tol)
                 for tol in (rtol, rtol / 10))
    phi3 = np.degrees(np.asarray(run.q).sum(axis=-1))
    departure = np.degrees(np.max(np.abs(run.q - ref.q), axis=-1))
    within = [float(x) for x in times if x <= t[-1] + 1e-9] or [float(t[-1])]
    at = {x: float(departure[int(np.argmin(np.abs(t - x)))]) for x in within}
    return dict(run=run, phi3=phi3, phi3_deviation=float(np.max(np.abs(phi3 - phi3[0]))), reference=ref,
                refined=fine, self_error=float(np.degrees(np.max(np.abs(ref.q - fine.q)))), departure=departure,
                departures=at, rtol=rtol)


def verdicts(runs):
    """One entry per test of `programming_exercise`: at rest / energy drift / decay to rest.

    Entries are printable text; test (b)'s spans three lines, and test (c)'s
    second line is an entry of its own.  Test (b) also states what the motion
    must be and checks it: link 3's orientation ``theta1 + theta2 + theta3``
    stays at its initial value (to 1e-9 deg); and it gives the run's
    departure from the exact motion (`motion_b`) at `MOTION_B_TIMES`.  Test
    (c) also checks the conserved quantity ``I3 phi3' + v theta3`` (see
    `conserved_6c`) against the integrator's exact discrete balance, to
    1e-10 N m s (round-off over the run), and that theta3 returns to its start.
    """
    a, b, c = runs["a"], runs["b"], runs["c"]
    moved = np.max(np.abs(a.q - a.q[0]))
    lines = [f"(a) {'at rest' if moved < 1e-9 else 'MOVED'}: largest joint excursion {moved:.1e} rad"]
    E = b.total_energy
    drift = E[-1] - E[0]
    energy = (
        f"(b) energy drift of the {b.method} integrator: {drift:+.4f} J over {b.t[-1]:g} s "
        f"({drift / abs(E[0]) * 100:+.2f}% of E0 = {E[0]:.3f} J; no friction, so the exact motion keeps E constant)"
    )
    mb = motion_b(b)
    phi0, dev = mb["phi3"][0], mb["phi3_deviation"]
    expected = (
        f"    expected: link 3's centre of mass is on joint 3's axis and no torque acts at joint 3, so link 3 keeps "
        f"its orientation in space: phi3 = theta1 + theta2 + theta3 stays at {phi0:g} deg "
        f"({'held' if dev < 1e-9 else 'NOT held'}: largest deviation over the run {dev:.1e} deg); the arm moves as a "
        f"double pendulum (links 1 and 2, m2 + m3 at the end of link 2) carrying a balanced rotor, and "
        f"theta3 = phi3 - theta1 - theta2 only mirrors the swing of links 1 and 2 (link 3 does not swing)"
    )
    ref, dep = mb["reference"], mb["departure"]
    far = np.flatnonzero(dep > 1.0)
    exact = (
        f"    the {b.method} run against the exact motion (DOP853 at rtol {mb['rtol']:g}, which agrees with rtol "
        f"{mb['rtol'] / 10:g} to {mb['self_error']:.0e} deg): it departs by "
        + ", ".join(f"{d:.3g} deg at {x:g} s" for x, d in mb["departures"].items())
        + (f" (more than 1 deg from t = {b.t[far[0]]:g} s on: its curves are not the motion after that)" if far.size
           else "")
        + f"; exact theta({ref.t[-1]:g} s) = {_fmt(np.degrees(ref.q[-1]), 2)} deg"
    )
    lines.append("\n".join((energy, expected, exact)))
    err = np.degrees(np.max(np.abs(c.q[-1, :2] - HANGING[:2])))
    speed = np.max(np.abs(c.qd[-1]))
    ok = err < 0.1 and speed < 1e-3
    lines.append(
        f"(c) {'decays to the hanging rest' if ok else 'NOT at rest yet'}: after {c.t[-1]:g} s, "
        f"|(theta1, theta2) - (-90, 0)| = {err:.1e} deg, |thetadot| = {speed:.1e} rad/s"
    )
    Q, predicted = conserved_6c(c)
    v = float(c.model.viscous[2])
    residual = abs(Q[-1] - Q[0] - predicted[-1])
    held = residual < 1e-10
    th3, th30 = np.degrees(c.q[-1, 2]), np.degrees(c.q[0, 2])
    back = abs(th3 - th30) < 0.01
    lines.append(
        f"    theta3 = {th3:.4f} deg {'returns to' if back else 'is NOT back at'} its initial {th30:g} deg: "
        f"joint 3's row is I3 (thdd1 + thdd2 + thdd3) = -v thd3, so I3 phi3' + v theta3 is conserved "
        f"(I3 = {CRAIG3_I3:g} kg m^2, v = {v:g} N m s/rad, phi3 = theta1 + theta2 + theta3); "
        f"over the run it changed by {Q[-1] - Q[0]:+.2e} N m s, which is exactly what the {c.method} update "
        f"itself makes of it ({predicted[-1] + 0.0:+.2e} N m s; {'held' if held else 'NOT held'} to {residual:.0e}); "
        f"at rest phi3' = 0, so theta3 = Q / v"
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

    Parameters
    ----------
    n : int
        Number of joints.
    levels : int
        Quantisation levels of each joint's position, velocity and acceleration.

    Returns
    -------
    dict
        ``'tau'``: a table of tau over (q, qd, qdd) needs ``n levels^(3n)``
        locations.  ``'structured'``: the configuration-space form
        ``tau = M(q) qdd + B(q)[qd qd] + C(q)[qd^2] + G(q)`` tabulates only
        functions of q: ``levels^n`` cells of ``'per_cell'`` = ``n(n+1)/2``
        (M, symmetric) + ``n * n(n-1)/2`` (B) + ``n^2`` (C) + ``n`` (G)
        numbers.  ``'reduced'``: M, B and C do not depend on ``q1`` (turning
        or sliding the whole arm about joint 1's fixed axis changes no kinetic
        energy), so they need ``levels^(n-1)`` cells, and only G keeps all
        ``levels^n`` cells of ``n`` numbers.  ``'reduced_axial_gravity'``: the
        same when gravity is along joint 1's axis (or absent), where G does not
        depend on ``q1`` either.
    """
    if int(n) != n or n < 1 or int(levels) != levels or levels < 1:
        raise ValueError(f"n and levels must be positive integers, got n={n!r}, levels={levels!r}")
    n, levels = int(n), int(levels)
    mbc = n * (n + 1) // 2 + n * n * (n - 1) // 2 + n * n
    per_cell = mbc + n
    return {"tau": n * levels ** (3 * n), "structured": levels**n * per_cell, "per_cell": per_cell,
            "reduced": levels ** (n - 1) * mbc + levels**n * n, "reduced_axial_gravity": levels ** (n - 1) * per_cell}


def one_link_6_12(t, b=0.0, c=1.0):
    """Craig ex. 6.12: the one-link arm driven by ``theta(t) = b t + c t^2``.

    Mass 1 kg, centre of mass ``^1P_C = (2, 0, 0)`` m, ``^C I = diag(1, 2, 2)``
    kg m^2; no gravity (the exercise asks for the link's own accelerations).
    "From rest at t = 0" means ``thetadot(0) = b = 0``, the default.

    Parameters
    ----------
    t : array_like, shape (T,)
        Times [s].
    b : float
        Initial rate [rad/s] (0: from rest).
    c : float
        Half the angular acceleration [rad/s^2].

    Returns
    -------
    wd, vcd : ndarray, shape (T, 3)
        Angular acceleration of the link [rad/s^2] and linear acceleration of
        its centre of mass [m/s^2], both in frame {1}, by Newton-Euler's
        outward iteration (`rne.link_kinematics`).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    one = Model.from_mdh([Link(mass=1.0, com=(2.0, 0.0, 0.0), inertia=np.diag([1.0, 2.0, 2.0]))], gravity=(0, 0, 0))
    _, wd, _, vcd = link_kinematics(one, (b * t + c * t**2)[:, None], (b + 2 * c * t)[:, None],
                                    np.full((t.size, 1), 2.0 * c), link=1, point="com")
    return wd, vcd


