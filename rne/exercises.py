"""The worked exercises of Craig's chapter 6, numeric and in closed form.

Each exercise of chapter 6 (6.1-6.20, the Programming Exercise "PE" and the
MATLAB exercises 6A, 6B, 6C) has an answer here: `report` returns it as
printable lines, as ``rne exercise ID`` prints it, and `EXERCISES` lists the
ids with their titles.  The functions behind the answers return arrays
(numeric exercises) or sympy matrices (closed forms), so that notebooks and
tests can check them against independent computations.

The closed forms need sympy (``pip install 'rne[symbolic]'``); it is imported
only by the functions that use it, so the numeric exercises run with NumPy and
SciPy alone.  The arms of the closed-form exercises are built by `symbolic_arm`;
where the book's figure is not reproduced, the geometry chosen is stated in
`ARMS` and in each answer; where the printed data leave a choice, the other
reading is `OTHER_READINGS` (``other=True``), and the answer shows it as a
remark.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import inertia, models
from .dynamics import friction_torques, gravity_torques, mass_matrix, rnea
from .kinematics import fkine, jacobian, jacobian_dot, link_kinematics
from .model import Link, Model
from .simulation import simulate

__all__ = [
    "CRAIG3_TESTS", "HANGING", "programming_exercise", "verdicts", "conserved_6c", "MOTION_B_TIMES", "motion_b",
    "ResolvedRate", "matlab_6a", "matlab_6b", "matlab_6c", "table_memory", "one_link_6_12",
    "ARMS", "OTHER_READINGS", "symbolic_arm", "closed_form", "numeric_model", "cartesian_form", "base_frame_6_6",
    "claimed_6_14", "check_6_14", "steps_6_15", "skew_6_17", "example_6_5", "eq_6_60", "PE_VALUES", "CRAIG3_I3",
    "Exercise", "report", "EXERCISES", "listing",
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


# ------------------------------------------------------------------ closed forms
def _symbolic():
    """(sympy, rne.symbolic), or an ImportError that says what to install."""
    try:
        import sympy
        from . import symbolic
    except ImportError:
        raise ImportError("this answer is a closed form and needs sympy: pip install 'rne[symbolic]'") from None
    return sympy, symbolic


#: The arms of the closed-form exercises: id -> the geometry, as `symbolic_arm` builds it
#: (Craig's modified DH rows ``(alpha_{i-1}, a_{i-1}, d_i, theta_i)``).
ARMS = {
    "6.20": "Sec. 6.7's planar 2R: rows (0, 0, 0, th1), (0, l1, 0, th2); point masses m1, m2 at "
            "l1 X1 and l2 X2 (the distal ends); gravity g along -Y0.",
    "6.2": "Sec. 6.7's planar 2R with homogeneous rectangular-solid links: link i of length li along Xi, "
           "width wi along Yi, height hi along Zi (the joint axis), mass mi, centre of mass at li/2 Xi; "
           "gravity g along -Y0.",
    "6.3": "The articulated 3R of Exercise 3.3: rows (0, 0, 0, th1), (90 deg, l1, 0, th2), (0, l2, 0, th3): "
           "joint 1 vertical, joint 2 horizontal at the end of link 1, joint 3 parallel to joint 2; "
           "rectangular-solid links as in 6.2 (li along Xi, wi along Yi, hi along Zi, centre of mass at li/2 Xi); "
           "gravity g along -Z0.",
    "6.5": "The non-planar 2R of Fig. 6.8 (the first two links of 6.3's arm): rows (0, 0, 0, th1), "
           "(90 deg, l1, 0, th2); point masses m1 at l1 X1, m2 at l2 X2; viscous friction v1, v2; "
           "gravity g along -Z0.",
    "6.8": "Fig. 4.6 is not reproduced: the arm of Fig. 6.8, rows (0, 0, 0, th1), (90 deg, l1, 0, th2). The data "
           "as given: link 1 has its inertia tensor diag(Ixx1, Iyy1, Izz1), about the origin of {1} on joint "
           "1's axis, and no mass or centre of mass elsewhere; link 2 is a point mass m2 at the end effector "
           "l2 X2; gravity g opposite Z1; no friction.",
    "6.9": "The RPR arm of Fig. 3.9: rows (0, 0, 0, th1), (90 deg, 0, d2, 0) sliding, (0, 0, L2, th3); "
           "link 1: tensor diag(Ixx1, Iyy1, Izz1), centre of mass on joint 1's axis; link 2: point mass m2 "
           "at the origin of {2}; link 3: tensor diag(Ixx3, Iyy3, Izz3) about its centre of mass at the "
           "origin of {3}, mass m3; viscous friction v1, v2, v3; reading: gravity g opposite Z1.",
    "6.15": "The RP arm of Example 6.5: rows (0, 0, 0, th1 + 90 deg), (90 deg, 0, d2, 0) sliding, so Z2 "
            "points along the arm at th1 from X0 and Y2 is parallel to joint 1's axis; link 1's centre of "
            "mass at l1 from the axis (l1 along -Y1), link 2's at the origin of {2}, d2 from the axis; "
            "tensors diag(Ixx1, Iyy1, Izz1), diag(Ixx2, Iyy2, Izz2); gravity g along -Y0.",
    "6.14": "6.15's RP arm with point masses (the claimed equations have no moments of inertia).",
    "6.16": "Fig. 6.10 is not reproduced: the PR arm with rows (0, 0, d1, 0) sliding along the horizontal Z0, "
            "(90 deg, 0, 0, th2); tensors diag(Ixx1, Iyy1, Izz1), diag(Ixx2, Iyy2, Izz2); X0 upward, gravity g "
            "along -X0; no friction. The printed centres of mass are garbled; read as ^1P_C1 = -l1 Z1 (behind "
            "the carriage) and ^2P_C2 = l2 X2 (link 2's centre of mass l2 out along the link), because the "
            "exercise asks to include gravity: with ^2P_C2 = 0 (the other reading) gravity does no work, G = 0.",
    "PE": "The three-link planar arm of Example 3.3 (Programming Exercise, part 1): rows (0, 0, 0, th1), "
          "(0, l1, 0, th2), (0, l2, 0, th3); m1, m2 at the distal ends l1 X1, l2 X2; link 3's mass m3 at "
          "the origin of {3} with tensor diag(Ixx3, Iyy3, Izz3); gravity g along -Y0.",
}

#: The second reading of the arms whose data leave a choice: id -> what it changes
#: (`symbolic_arm` with ``other=True`` builds it; the answers show it as a remark).
OTHER_READINGS = {
    "6.8": "link 1 also has a mass m1 at its middle, l1/2 X1, with the tensor about that centre of mass; "
           "the exercise gives link 1 no mass and no centre of mass",
    "6.16": "^2P_C2 = 0: link 2's centre of mass on joint 2's axis, at the origin of {2}",
}

#: Which arm each closed-form exercise uses.
_ARM_OF = {"6.6": "6.20", "6.7": "6.3", "6.10": "6.8", "6.13": "6.5", "6.17": "6.20", "6.19": "6.5"}


def _key(name):
    return str(name).strip().upper()


def symbolic_arm(name, other=False):
    """The links of a closed-form exercise's arm, with sympy symbols.

    Parameters
    ----------
    name : str
        An id of `ARMS` (``'6.2'``, ``'6.3'``, ``'6.5'``, ``'6.8'``, ``'6.9'``,
        ``'6.14'``, ``'6.15'``, ``'6.16'``, ``'6.20'``, ``'PE'``) or an exercise
        that uses one of them (``'6.6'``, ``'6.10'``, ``'6.13'``, ``'6.17'``, ``'6.19'``).
    other : bool
        The arm under the second reading of its data (`OTHER_READINGS`: 6.8,
        6.10 and 6.16) instead of the one `ARMS` states.

    Returns
    -------
    links : list of Link
        Symbols ``l1, m1, w1, h1, Izz1, v1, d2 ...`` (positive) in SI units.
    gravity : tuple of 3
        Gravity in frame {0}, with the symbol ``rne.symbolic.g``.
    """
    sp, symbolic = _symbolic()
    key = _ARM_OF.get(_key(name), _key(name))
    if key not in ARMS:
        raise ValueError(f"no closed-form arm for {name!r}; known: {', '.join(list(ARMS) + list(_ARM_OF))}")
    if other and key not in OTHER_READINGS:
        raise ValueError(f"arm {key} has one reading only; a second one exists for {', '.join(OTHER_READINGS)}")
    S = lambda names: sp.symbols(names, positive=True)  # noqa: E731
    g, half = symbolic.g, sp.pi / 2
    if key == "6.20":
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        return [Link(mass=m1, com=(l1, 0, 0)), Link(a=l1, mass=m2, com=(l2, 0, 0))], (0, -g, 0)
    if key in ("6.2", "6.3"):
        n = 2 if key == "6.2" else 3
        l, w, h, m = (S(f"{x}1:{n + 1}") for x in "lwhm")
        rows = [(0, 0), (0, l[0])] if n == 2 else [(0, 0), (half, l[0]), (0, l[1])]
        links = [Link(alpha=al, a=a, mass=m[i], com=(l[i] / 2, 0, 0), inertia=symbolic.box(m[i], l[i], w[i], h[i]))
                 for i, (al, a) in enumerate(rows)]
        return links, ((0, -g, 0) if n == 2 else (0, 0, -g))
    if key in ("6.5", "6.8"):
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        if key == "6.5":
            v1, v2 = S("v1 v2")
            first = Link(mass=m1, com=(l1, 0, 0), viscous=v1)
        else:                                   # as given: a tensor on joint 1's axis, no mass off it
            v2 = 0
            I1 = sp.diag(*S("Ixx1 Iyy1 Izz1"))
            first = Link(mass=m1, com=(l1 / 2, 0, 0), inertia=I1) if other else Link(inertia=I1)
        return [first, Link(a=l1, alpha=half, mass=m2, com=(l2, 0, 0), viscous=v2)], (0, 0, -g)
    if key == "6.9":
        m1, m2, m3, L2, v1, v2, v3 = S("m1 m2 m3 L2 v1 v2 v3")
        return [Link(mass=m1, inertia=sp.diag(*S("Ixx1 Iyy1 Izz1")), viscous=v1),
                Link(alpha=half, joint="P", mass=m2, viscous=v2),
                Link(d=L2, mass=m3, inertia=sp.diag(*S("Ixx3 Iyy3 Izz3")), viscous=v3)], (0, 0, -g)
    if key in ("6.14", "6.15"):
        l1, m1, m2 = S("l1 m1 m2")
        I1 = sp.diag(*S("Ixx1 Iyy1 Izz1")) if key == "6.15" else None
        I2 = sp.diag(*S("Ixx2 Iyy2 Izz2")) if key == "6.15" else None
        return [Link(theta=half, mass=m1, com=(0, -l1, 0), inertia=I1),
                Link(alpha=half, joint="P", mass=m2, inertia=I2)], (0, -g, 0)
    if key == "6.16":
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        return [Link(joint="P", mass=m1, com=(0, 0, -l1), inertia=sp.diag(*S("Ixx1 Iyy1 Izz1"))),
                Link(alpha=half, mass=m2, com=(0, 0, 0) if other else (l2, 0, 0),
                     inertia=sp.diag(*S("Ixx2 Iyy2 Izz2")))], (-g, 0, 0)
    l1, l2, m1, m2, m3 = S("l1 l2 m1 m2 m3")                                  # PE
    return [Link(mass=m1, com=(l1, 0, 0)), Link(a=l1, mass=m2, com=(l2, 0, 0)),
            Link(a=l2, mass=m3, inertia=sp.diag(*S("Ixx3 Iyy3 Izz3")))], (0, -g, 0)


@lru_cache(maxsize=None)
def closed_form(name, method="newton_euler", simplify=True, other=False):
    """The closed-form dynamics of an exercise's arm (`symbolic_arm`), by `rne.symbolic.derive`.

    Parameters
    ----------
    name : str
        As for `symbolic_arm`.
    method : {'newton_euler', 'lagrange'}
    simplify : bool
    other : bool
        The second reading of the arm's data (`OTHER_READINGS`).

    Returns
    -------
    rne.symbolic.Dynamics
        ``tau = M qdd + V + G + F`` in the joint symbols ``q1.., qd1.., qdd1..``;
        cached, so treat it as read-only.
    """
    _, symbolic = _symbolic()
    links, gravity = symbolic_arm(name, other=other)
    return symbolic.derive(links, gravity=gravity, method=method, simplify=simplify)


def numeric_model(name, values, other=False):
    """An rne `Model` of an exercise's arm with numbers for its symbols.

    Parameters
    ----------
    name : str
        As for `symbolic_arm`.
    values : dict
        Symbol (or its name) -> number, for every parameter, ``g`` included
        (SI units).
    other : bool
        The second reading of the arm's data (`OTHER_READINGS`).

    Returns
    -------
    Model
    """
    sp, symbolic = _symbolic()
    links, gravity = symbolic_arm(name, other=other)
    subs = {sp.Symbol(k, positive=True) if isinstance(k, str) else k: v for k, v in values.items()}
    used = set().union(*(sp.sympify(getattr(k, f)).free_symbols for k in links
                         for f in ("a", "alpha", "d", "theta", "mass", "viscous")),
                       *(sp.Matrix(k.com).free_symbols for k in links),
                       *(sp.Matrix(k.inertia).free_symbols for k in links if k.inertia is not None),
                       sp.Matrix(gravity).free_symbols)
    missing = sorted(str(s) for s in used - set(subs))
    if missing:
        raise ValueError(f"numeric_model({name!r}): no value for {', '.join(missing)}")

    def num(x, shape=None):
        if x is None:
            return None
        a = np.array(sp.Matrix(x).xreplace(subs) if shape else sp.sympify(x).xreplace(subs), dtype=float)
        return a.reshape(shape) if shape else float(a)

    out = []
    for link in links:
        out.append(Link(a=num(link.a), alpha=num(link.alpha), d=num(link.d), theta=num(link.theta), joint=link.joint,
                        mass=num(link.mass), com=num(link.com, (3,)), inertia=num(link.inertia, (3, 3)),
                        viscous=num(link.viscous)))
    label = f"exercise {name}" + (" (other reading)" if other else "")
    return Model.from_mdh(out, gravity=num(gravity, (3,)), name=label)


#: The Cartesian exercises: id -> (frame, axes, what the frame is).
_CARTESIAN = {"6.6": (0, "xy", "the base frame {0}"),
              "6.10": (2, "yz", "frame {2}"),
              "6.13": (2, "yz", "frame {3} at the tip, oriented as {2} (so written with {2}'s axes)")}


@lru_cache(maxsize=None)
def cartesian_form(name):
    """Craig's Cartesian dynamics (eqs. 6.99-6.101) of exercise 6.6, 6.10 or 6.13.

    The tip point ``l2 X2`` of the two-link arm of 6.20 (6.6), 6.8 (6.10) or
    6.5 (6.13); ``J`` and ``Jd`` written in the exercise's frame (``Jd`` the
    rate of change of that matrix's entries, as in Craig's examples).

    Returns
    -------
    rne.symbolic.Cartesian
        ``Mx, Vx, Gx, Fx`` (sympy), ``J``, ``Jd``.
    """
    sp, _ = _symbolic()
    key = _key(name)
    if key not in _CARTESIAN:
        raise ValueError(f"no Cartesian exercise {name!r}; known: {', '.join(_CARTESIAN)}")
    frame, axes, _ = _CARTESIAN[key]
    dyn = closed_form(key)
    return dyn.cartesian(frame=frame, axes=axes, tool=(sp.Symbol("l2", positive=True), 0, 0))


def base_frame_6_6():
    """The compact base-frame forms of exercise 6.6, by hand, in `closed_form('6.20')`'s symbols.

    With ``u = (c12, s12)`` the direction of link 2 and ``E`` the 2x2 identity::

        Mx = m2 E + m1 / s2^2 u u^T
        Vx = m1 / s2^2 (l1 c2 thd1^2 + l2 (thd1 + thd2)^2) u
        Gx = m2 g Y0 + m1 g c1 / s2 u

    (the tip's point mass m2 alone would need F = m2 xdd + m2 g Y0; link 1's mass
    m1 is reached only through link 2, hence along u and through the lever s2).

    Returns
    -------
    Mx : sympy Matrix (2, 2); Vx, Gx : sympy Matrix (2, 1)
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.20")
    (t1, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    u = sp.Matrix([sp.cos(t1 + t2), sp.sin(t1 + t2)])
    s2 = sp.sin(t2)
    Mx = m2 * sp.eye(2) + m1 / s2**2 * u * u.T
    Vx = m1 / s2**2 * (l1 * sp.cos(t2) * w1**2 + l2 * (w1 + w2) ** 2) * u
    Gx = m2 * symbolic.g * sp.Matrix([0, 1]) + m1 * symbolic.g * sp.cos(t1) / s2 * u
    return Mx, Vx, Gx


def claimed_6_14():
    """The equations exercise 6.14 gives for the RP arm, as printed, in `closed_form('6.14')`'s symbols.

    ::

        tau1 = (m1 (d1^2 + d2) + m2 d2^2) thdd1 + 2 m2 d2 dd2 thd1
               + g c1 [m1 (d1 + d2 thd1) + m2 (d2 + dd2)]
        tau2 = m1 ddd2 + m2 ddd2 - m1 d1 dd2 - m2 d2 thd^2 + m2 (d2 + 1) g s1

    ``d1`` is kept as a symbol of its own (the RP arm has no joint variable
    d1; `check_6_14` reads it as the constant l1), and the printed ``thd^2``,
    with no index, is read as ``thd1^2`` (the arm's only angle).

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.14")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1 = sp.symbols("m1 m2 d1", positive=True)
    g = symbolic.g
    tau1 = (m1 * (d1**2 + d2) + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 \
        + g * sp.cos(t1) * (m1 * (d1 + d2 * w1) + m2 * (d2 + u2))
    tau2 = m1 * b2 + m2 * b2 - m1 * d1 * u2 - m2 * d2 * w1**2 + m2 * (d2 + 1) * g * sp.sin(t1)
    return [tau1, tau2]


def _dimension(term, scale):
    """The (mass, length, time) exponents of a monomial ``term``.

    ``scale`` multiplies each symbol by its unit factor (``m1 -> _M m1``,
    ``g -> _L / _T^2 g`` ...); the ratio of the scaled to the plain term is
    ``_M^a _L^b _T^c``.
    """
    sp, _ = _symbolic()
    units = sp.symbols("_M _L _T", positive=True)
    ratio = sp.powsimp(sp.cancel(term.xreplace(scale) / term))
    powers = {k: v for k, v in ratio.as_powers_dict().items() if k != 1}
    if set(powers) - set(units):
        raise ValueError(f"{term} has no definite dimension")
    return tuple(int(powers.get(u, 0)) for u in units)


def check_6_14():
    """Exercise 6.14 worked: every term of the claimed RP equations judged.

    Each term of `claimed_6_14` (expanded) is checked by

    * its dimensions: masses, lengths and time scaled by independent unit
      factors; a term of tau1 must be a torque [kg m^2 / s^2], of tau2 a
      force [kg m / s^2];
    * its structure: no velocity inside a gravity term (gravity depends on the
      configuration only); no term linear in one velocity (the model has no
      friction; velocity terms are quadratic); no m1 in tau2 (link 1 does not
      move when joint 2 slides); no m1 together with d2 (link 1's geometry
      does not depend on joint 2).

    Then the claim is compared with the true equations by
    `rne.symbolic.compare` (``d1`` read as l1, point masses).

    Returns
    -------
    dict
        ``'terms'``: list of dicts (``joint``, ``term``, ``dimension`` (M, L, T)
        exponents, ``reasons``: list of str, empty for a right term);
        ``'wrong'``: the wrong terms per joint (sympy); ``'comparison'``:
        `rne.symbolic.Comparison`; ``'corrected'``: the claim without its
        wrong terms, and ``'agrees'``: whether that equals the true equations.
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.14")
    claim = claimed_6_14()
    (_, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1, l1 = sp.symbols("m1 m2 d1 l1", positive=True)
    g = symbolic.g
    M, L, T = sp.symbols("_M _L _T", positive=True)
    scale = {m1: M * m1, m2: M * m2, d1: L * d1, d2: L * d2, l1: L * l1, g: L / T**2 * g,
             w1: w1 / T, a1: a1 / T**2, u2: L / T * u2, b2: L / T**2 * b2}
    wanted = [(1, 2, -2), (1, 1, -2)]                  # torque, force
    velocities = {w1, u2}
    terms, wrong = [], [sp.S.Zero, sp.S.Zero]
    for j, expr in enumerate(claim):
        for term in sp.Add.make_args(sp.expand(expr)):
            dim = _dimension(term, scale)
            syms = term.free_symbols
            reasons = []
            if dim != wanted[j]:
                reasons.append(f"dimension kg^{dim[0]} m^{dim[1]} s^{dim[2]}, not "
                               f"{'a torque, kg m^2 s^-2' if j == 0 else 'a force, kg m s^-2'}")
            if g in syms and syms & velocities:
                reasons.append("a velocity inside a gravity term")
            degree = sum(sp.degree(term, v) for v in velocities)
            if degree == 1 and not syms & {a1, b2, g}:
                reasons.append("linear in a velocity, but the arm has no friction")
            if j == 1 and m1 in syms:
                reasons.append("m1 in joint 2's equation: link 1 does not move when joint 2 slides")
            if j == 0 and m1 in syms and d2 in syms:
                reasons.append("m1 with d2: link 1's geometry does not depend on joint 2")
            terms.append(dict(joint=j + 1, term=term, dimension=dim, reasons=reasons))
            if reasons:
                wrong[j] += term
    read = {d1: l1}
    claim_read = [c.xreplace(read) for c in claim]
    comparison = symbolic.compare(dyn, claim_read)
    corrected = [sp.expand(c - w).xreplace(read) for c, w in zip(claim, wrong)]
    agrees = symbolic.is_zero(sp.Matrix(corrected) - dyn.tau)
    return dict(terms=terms, wrong=wrong, comparison=comparison, corrected=corrected, agrees=agrees, dyn=dyn)


def steps_6_15():
    """Exercise 6.15: Newton-Euler's outward and inward iteration for Example 6.5's RP arm.

    Returns
    -------
    rne.symbolic.Steps
        Every quantity of Craig's eqs. 6.45-6.53 for 6.15's arm (`ARMS`).
    """
    _, symbolic = _symbolic()
    links, gravity = symbolic_arm("6.15")
    return symbolic.newton_euler_steps(links, gravity=gravity)


def skew_6_17(name="6.20"):
    """Exercise 6.17: ``dM/dt - 2C`` for the Christoffel ``C`` of an exercise's arm.

    Parameters
    ----------
    name : str
        An arm of `symbolic_arm` (default sec. 6.7's 2R).

    Returns
    -------
    dict
        ``'dyn'``; ``'Mdot'`` = sum_k dM/dq_k qd_k; ``'C'`` (Christoffel,
        ``C_ij = sum_k (d_k M_ij + d_j M_ik - d_i M_jk) qd_k / 2``); ``'N'`` =
        Mdot - 2C; ``'formula'``: ``N_ij = sum_k (d_i M_jk - d_j M_ik) qd_k``
        computed from M directly; ``'skew'``: N + N^T is identically zero;
        ``'matches'``: N equals the formula; ``'CqdV'``: C qd equals V.
        All matrices (n, n) sympy, in the symbols of `closed_form(name)`.
    """
    sp, symbolic = _symbolic()
    dyn = closed_form(name)
    n, M, q, qd = dyn.n, dyn.M, dyn.q, dyn.qd
    dM = [M.diff(qk) for qk in q]
    Mdot = sum((dM[k] * qd[k] for k in range(n)), sp.zeros(n, n))
    N = Mdot - 2 * dyn.C
    formula = sp.Matrix(n, n, lambda i, j: sum((dM[i][j, k] - dM[j][i, k]) * qd[k] for k in range(n)))
    return dict(dyn=dyn, Mdot=Mdot, C=dyn.C, N=N, formula=formula,
                skew=symbolic.is_zero(N + N.T), matches=symbolic.is_zero(N - formula),
                CqdV=symbolic.is_zero(dyn.C * sp.Matrix(qd) - dyn.V))


def example_6_5():
    """Craig's Example 6.5 result for the RP arm (by Lagrange), typed from the book, in `closed_form('6.15')`'s symbols.

    ::

        tau1 = (m1 l1^2 + Izz1 + Iyy2 + m2 d2^2) thdd1 + 2 m2 d2 dd2 thd1 + (l1 m1 + d2 m2) g c1
        tau2 = m2 ddd2 - m2 d2 thd1^2 + m2 g s1

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.15")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l1, Izz1, Iyy2 = sp.symbols("m1 m2 l1 Izz1 Iyy2", positive=True)
    g = symbolic.g
    return [(m1 * l1**2 + Izz1 + Iyy2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 + (l1 * m1 + d2 * m2) * g * sp.cos(t1),
            m2 * b2 - m2 * d2 * w1**2 + m2 * g * sp.sin(t1)]


def eq_6_60():
    """Craig's eq. 6.60 (sec. 6.7's two-link arm), typed from the book, in `closed_form('6.20')`'s symbols.

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.20")
    (t1, t2), (w1, w2), (a1, a2) = dyn.q, dyn.qd, dyn.qdd
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    g = symbolic.g
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    return [m2 * l2**2 * (a1 + a2) + m2 * l1 * l2 * c2 * (2 * a1 + a2) + (m1 + m2) * l1**2 * a1
            - m2 * l1 * l2 * s2 * w2**2 - 2 * m2 * l1 * l2 * s2 * w1 * w2 + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1,
            m2 * l1 * l2 * c2 * a1 + m2 * l1 * l2 * s2 * w1**2 + m2 * l2 * g * c12 + m2 * l2**2 * (a1 + a2)]


#: Programming Exercise, part 1: the numbers of the three-link arm (SI units).
PE_VALUES = {"l1": 0.5, "l2": 0.5, "m1": 4.6, "m2": 2.3, "m3": 1.0, "Ixx3": 0.05, "Iyy3": 0.1, "Izz3": 0.1, "g": 9.8}


# ------------------------------------------------------------------ answers
def _fmt(v, digits=4):
    return "(" + ", ".join(f"{x:.{digits}f}" for x in np.atleast_1d(v)) + ")"


def _book(dyn, X):
    _, symbolic = _symbolic()
    return symbolic.abbreviate(X, dyn.q).xreplace(dyn.book_symbols())


def _entries(dyn, name, X, symmetric=False, indent="  "):
    B = _book(dyn, X)
    lines = []
    for i in range(B.rows):
        for j in range(B.cols):
            if symmetric and j < i:
                continue
            label = f"{name}{i + 1}" if B.cols == 1 else f"{name}{i + 1}{j + 1}"
            lines.append(f"{indent}{label} = {B[i, j]}")
    return lines


def _equations(dyn, friction=False):
    """M (upper triangle), V, G (and F) of a Dynamics, in book notation."""
    head = "tau = M(q) qdd + V(q, qd) + G(q)" + (" + F(qd)" if friction else "") + \
        "  (c1 = cos θ1, s12 = sin(θ1 + θ2), θ̇1 = dθ1/dt, d2 for a sliding joint; M symmetric, upper triangle shown):"
    lines = [head] + _entries(dyn, "M", dyn.M, symmetric=True) + _entries(dyn, "V", dyn.V) + _entries(dyn, "G", dyn.G)
    if friction:
        lines += _entries(dyn, "F", dyn.F)
    return lines


def _arm_line(name):
    return "Arm: " + ARMS[_ARM_OF.get(name, name)]


def _report_6_1():
    m, r, h = 1.0, 1.0, 1.0
    I = inertia.cylinder(m, r, h, axis="z")
    return ["6.1: right circular cylinder (mass m, radius r, height h, axis Z) about its centre of mass:",
            "Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12, products zero",
            "(axis along X or Y: m r^2 / 2 moves to that diagonal place; any other direction: R I R^T)",
            f"for m = 1 kg, r = h = 1 m: diag{_fmt(np.diag(I))} kg m^2"]


def _report_6_2():
    sp, symbolic = _symbolic()
    ne, lg = closed_form("6.2"), closed_form("6.2", method="lagrange")
    same = symbolic.is_zero(ne.tau - lg.tau)
    return (["6.2: the two-link arm of sec. 6.7 with rectangular-solid links, by Newton-Euler",
             _arm_line("6.2"), "(link inertia about the centre of mass: diag(m(w^2+h^2), m(l^2+h^2), m(l^2+w^2)) / 12)"]
            + _equations(ne)
            + [f"Lagrange's equations give the same: {'identical' if same else 'DIFFERENT'} term by term",
               "With point masses at the distal ends (w = h = 0, centre of mass at l instead of l/2) "
               "this is eq. 6.60."])


def _report_6_3():
    dyn = closed_form("6.3")
    M11 = dyn.M[0, 0]
    names = sorted((str(s) for s in M11.free_symbols if str(s)[0] in "wh"), key=lambda s: (s[1:], s))
    angles = [f"θ{k + 1}" for k, q in enumerate(dyn.q) if M11.has(q)]
    zero = [f"M1{j + 1}" for j in (1, 2) if dyn.M[0, j] == 0]
    return (["6.3: the three-link arm of Exercise 3.3 with rectangular-solid links, by Newton-Euler",
             _arm_line("6.3")] + _equations(dyn)
            + ["Structure: " + ", ".join(
                (["G1 = 0 (gravity is along joint 1's axis)"] if dyn.G[0] == 0 else [])
                + ([f"{' = '.join(zero)} = 0 (joint 1 moves every point normal to the vertical plane of the arm, "
                    "joints 2 and 3 within it, and the solids' principal axes lie along the link frames)"]
                   if len(zero) == 2 else [])
                + [f"M11 depends on {', '.join(angles)} and on {', '.join(names)} "
                   "(the moment of the arm about the vertical axis)"]),
               "(Lagrange's equations give the same M, V, G: notebook 02. The planar reading of the arm, all "
               "three axes parallel, is worked there too, as an extra.)"])


def _report_6_4():
    lines = ["6.4: Newton-Euler (Craig eqs. 6.45-6.53) when joint i+1 slides (prismatic, variable d_{i+1}):",
             "  ^{i+1}ω_{i+1} = ^{i+1}_iR ^iω_i",
             "  ^{i+1}ω̇_{i+1} = ^{i+1}_iR ^iω̇_i",
             "  ^{i+1}v̇_{i+1} = ^{i+1}_iR (^iω̇_i × ^iP_{i+1} + ^iω_i × (^iω_i × ^iP_{i+1}) + ^iv̇_i)"
             " + 2 ^{i+1}ω_{i+1} × ḋ_{i+1} ^{i+1}Ẑ_{i+1} + d̈_{i+1} ^{i+1}Ẑ_{i+1}",
             "  ^{i+1}v̇_C, ^{i+1}F, ^{i+1}N (6.48-6.50) and the inward iteration ^if_i, ^in_i (6.51-6.52): unchanged",
             "  τ_i = ^if_i^T ^iẐ_i (the actuator pushes: a force along the axis) instead of ^in_i^T ^iẐ_i"]
    try:
        st = steps_6_15()
    except ImportError:
        return lines
    _, symbolic = _symbolic()
    book = st.book_symbols()
    vd = symbolic.abbreviate(st.outward[1]["vd"], st.q).xreplace(book)
    return lines + [f"For 6.15's RP arm (joint 2 slides) rne's recursion gives ^2v̇2 = {list(vd)}",
                    "(gravity as a base acceleration: the 2 ḋ2 θ̇1 term is the Coriolis term above)"]


def _report_6_5():
    return (["6.5: the non-planar two-link arm of Fig. 6.8, point masses, viscous friction, by Newton-Euler",
             _arm_line("6.5")] + _equations(closed_form("6.5"), friction=True))


def _cartesian_lines(name):
    sp, _ = _symbolic()
    frame, axes, what = _CARTESIAN[name]
    cart, dyn = cartesian_form(name), closed_form(_ARM_OF[name])
    lines = ["Cartesian form F = Mx(q) Ẍ + Vx(q, qd) + Gx(q)" + (" + Fx(qd)" if any(cart.Fx) else "")
             + f" (Craig 6.99-6.101) for the tip l2 X2, written in {what}; rows {', '.join(axes)}:",
             "  J = " + str(_book(dyn, cart.J).tolist())]
    lines += _entries(dyn, "Mx", cart.Mx, symmetric=True) + _entries(dyn, "Vx", cart.Vx) + _entries(dyn, "Gx", cart.Gx)
    if any(cart.Fx):
        lines += _entries(dyn, "Fx", cart.Fx)
    return lines


def _report_6_6():
    sp, symbolic = _symbolic()
    cart, dyn = cartesian_form("6.6"), closed_form("6.20")
    Mx, Vx, Gx = base_frame_6_6()
    same = all(symbolic.is_zero(sp.Matrix(a) - b) for a, b in ((cart.Mx, Mx), (cart.Vx, Vx), (cart.Gx, Gx)))
    (w1, w2) = _book(dyn, sp.Matrix(dyn.qd))
    return (["6.6: Cartesian dynamics of sec. 6.7's two-link arm in the base frame", _arm_line("6.6")]
            + _cartesian_lines("6.6")
            + ["In compact form, with u = (c12, s12) the direction of link 2 and E the identity:",
               "  Mx = m2 E + m1/s2**2 u u^T",
               f"  Vx = m1/s2**2 (l1*c2*{w1}**2 + l2*({w1} + {w2})**2) u",
               "  Gx = m2 g Ŷ0 + m1 g c1/s2 u",
               f"  ({'identical to the derived forms' if same else 'DIFFERENT from the derived forms'}; m2 has no "
               "velocity term in the base frame: the tip mass alone needs only m2 Ẍ + m2 g Ŷ0, while link 1's "
               "mass is reached only through link 2, along u)"])


def _report_6_7():
    t = table_memory()
    return ["6.7: tabulating a 3-joint arm with 16 levels for each q, qd, qdd "
            "(one location per number, a general arm):",
            f"tau(q, qd, qdd) directly: 3 * 16^9 = {t['tau']:.3e} locations",
            f"M(q), B(q), C(q), G(q) over q only: 16^3 * {t['per_cell']} = {t['structured']} locations "
            "(M symmetric: 6, B: 9, C: 9, G: 3 numbers per cell)",
            "M, B, C do not depend on θ1 (turning the whole arm about joint 1's fixed axis changes no kinetic "
            f"energy): 16^2 * 24 + 16^3 * 3 = {t['reduced']} locations",
            f"and when gravity is along joint 1's axis G does not either: 16^2 * 27 = {t['reduced_axial_gravity']}"]


def _remark_lines(name, dyn, other):
    """The entries of M, V, G that the second reading of arm ``name`` changes, in book notation."""
    _, symbolic = _symbolic()
    lines = [f"Remark, the other reading of the data: {OTHER_READINGS[name]}. It changes"]
    for what in "MVG":
        X, Y = getattr(dyn, what), getattr(other, what)
        for i in range(X.rows):
            for j in range(X.cols):
                if (what != "M" or j >= i) and not symbolic.is_zero(X[i, j] - Y[i, j]):
                    label = f"{what}{i + 1}" + (f"{j + 1}" if X.cols > 1 else "")
                    lines.append(f"  {label} = {_book(other, Y[i:i + 1, j:j + 1])[0]}  (instead of "
                                 f"{_book(dyn, X[i:i + 1, j:j + 1])[0]})")
    return lines


def _report_6_8():
    sp, symbolic = _symbolic()
    dyn, other = closed_form("6.8"), closed_form("6.8", other=True)
    l1, l2, m1, m2, Izz1 = sp.symbols("l1 l2 m1 m2 Izz1", positive=True)
    r = l1 + l2 * sp.cos(dyn.q[1])
    compact = symbolic.is_zero(dyn.M[0, 0] - (Izz1 + m2 * r**2))
    alt = symbolic.is_zero(other.M[0, 0] - (Izz1 + m1 * l1**2 / 4 + m2 * r**2))
    return (["6.8: two-link arm, inertia tensor on link 1, point mass on link 2, gravity opposite Z1",
             _arm_line("6.8")] + _equations(dyn)
            + [f"that is M11 = Izz1 + m2 (l1 + l2 c2)^2 ({'identical' if compact else 'DIFFERENT'}): m2 turns about "
               "joint 1's axis at the radius l1 + l2 c2, and link 1 adds its moment about that axis. Only Izz1 of "
               "link 1's tensor reaches the actuators: link 1 turns about Z1 alone (Ixx1, Iyy1 load joint 1's "
               "bearing)."]
            + _remark_lines("6.8", dyn, other)
            + [f"  i.e. M11 = Izz1 + m1 l1^2/4 + m2 (l1 + l2 c2)^2 ({'identical' if alt else 'DIFFERENT'}; the "
               "parallel-axis theorem). V and G do not change: link 1 turns about a fixed vertical axis."])


def _report_6_9():
    return (["6.9: the RPR arm of Fig. 3.9 (one sliding joint), tensors on links 1 and 3, point mass on link 2, "
             "viscous friction", _arm_line("6.9")] + _equations(closed_form("6.9"), friction=True)
            + ["G = 0: every centre of mass moves in a horizontal plane."])


def _report_6_10():
    sp, symbolic = _symbolic()
    frame, axes, _ = _CARTESIAN["6.10"]
    l1, l2, m1, Izz1 = sp.symbols("l1 l2 m1 Izz1", positive=True)
    used = cartesian_form("6.10")
    other = closed_form("6.10", other=True).cartesian(frame=frame, axes=axes, tool=(l2, 0, 0))
    shift = {Izz1: Izz1 + m1 * l1**2 / 4}
    same = all(symbolic.is_zero(getattr(other, k) - getattr(used, k).xreplace(shift)) for k in ("Mx", "Vx", "Gx"))
    return (["6.10: Cartesian dynamics of 6.8's arm in frame {2}", _arm_line("6.10")] + _cartesian_lines("6.10")
            + ["The X2 row is left out: the tip cannot move along link 2 (J's x row is zero), so y and z are "
               "the two Cartesian coordinates.",
               f"Remark, the other reading of 6.8's data ({OTHER_READINGS['6.8']}): Izz1 becomes "
               f"Izz1 + m1 l1^2/4 everywhere above ({'checked: identical' if same else 'NOT so'} to the Cartesian "
               "form derived for that arm)."])


def _report_6_11():
    Im, Izz, eta = 0.01, 1.0, 100.0
    arm = Model.from_mdh([Link(mass=1.0, inertia=np.diag([0.5, 0.5, Izz]), armature=Im, gear_ratio=eta)])
    at_joint = mass_matrix(arm, [0.0])[0, 0]
    return ["6.11: a link of inertia I about its axis driven through a gear ratio eta by a rotor Im:",
            "seen from the motor shaft the total inertia is Im + I / eta^2; at the joint it is I + eta^2 Im",
            f"for I = {Izz} kg m^2, Im = {Im} kg m^2, eta = {eta:g}: rne's M = {at_joint:.1f} kg m^2 at the joint, "
            f"M / eta^2 = {at_joint / eta**2:.4f} kg m^2 at the motor"]


def _report_6_12():
    lines = ["6.12: one-link arm, m = 1 kg, ^1P_C = (2, 0, 0) m, ^C I = diag(1, 2, 2) kg m^2, θ1(t) = b t + c t^2",
             "'From rest at t = 0' means θ̇1(0) = b = 0, so θ1 = c t^2, θ̇1 = 2 c t, θ̈1 = 2 c."]
    try:
        sp, symbolic = _symbolic()
    except ImportError:
        sp = None
    if sp is not None:
        steps = symbolic.newton_euler_steps([Link(mass=1, com=(2, 0, 0), inertia=sp.diag(1, 2, 2))], gravity=(0, 0, 0))
        t, c = sp.symbols("t c", positive=True)
        at = {steps.qd[0]: 2 * c * t, steps.qdd[0]: 2 * c}
        wd = steps.outward[0]["wd"].xreplace(at)
        vcd = steps.outward[0]["vcd"].xreplace(at).applyfunc(sp.expand)
        lines += [f"Outward iteration (6.46, 6.48) in frame {{1}}: ^1ω̇1 = {list(wd)} rad/s^2, "
                  f"^1v̇_C1 = {list(vcd)} m/s^2",
                  "(tangential 4c along Y1, centripetal -2 θ̇1^2 = -8 c^2 t^2 along X1; gravity not included)"]
    t = np.array([0.0, 0.5, 1.0, 2.0])
    wd, vcd = one_link_6_12(t, b=0.0, c=1.0)
    lines.append("for c = 1 rad/s^2, by rne.link_kinematics: " + "; ".join(
        f"t = {ti:g} s: ω̇ = {w[2]:g}, v̇_C = ({a[0]:g}, {a[1]:g}, {a[2]:g})" for ti, w, a in zip(t, wd, vcd)))
    return lines


def _report_6_13():
    return (["6.13: Cartesian dynamics of 6.5's arm (point masses, viscous friction) in the tip frame {3}",
             _arm_line("6.13")] + _cartesian_lines("6.13"))


def _report_6_14():
    sp, symbolic = _symbolic()
    res = check_6_14()
    dyn = res["dyn"]
    book = lambda e: _book(dyn, sp.Matrix([e]))[0]  # noqa: E731
    lines = ["6.14: the equations given for the RP arm (as printed):",
             "  τ1 = (m1 (d1² + d2) + m2 d2²) θ̈1 + 2 m2 d2 ḋ2 θ̇1 + g c1 [m1 (d1 + d2 θ̇1) + m2 (d2 + ḋ2)]",
             "  τ2 = m1 d̈2 + m2 d̈2 − m1 d1 ḋ2 − m2 d2 θ̇² + m2 (d2 + 1) g s1",
             "Reading: the RP arm's joint variables are θ1 and d2; it has no joint variable d1 (joint 1 turns), so "
             "d1 can only be a constant length, the distance l1 of link 1's centre of mass from the axis "
             "(Example 6.5); θ̇² is θ̇1² (the arm's only angle); no moments of inertia appear, so the links are "
             "point masses. Terms judged one by one (τ1 a torque, τ2 a force):"]
    for t in res["terms"]:
        verdict = "; ".join(t["reasons"]) if t["reasons"] else "right"
        lines.append(f"  τ{t['joint']}: {book(t['term'])}: {'WRONG: ' if t['reasons'] else ''}{verdict}")
    lines.append("The true equations (Newton-Euler, point masses):")
    lines += [f"  τ{i + 1} = {e}" for i, e in enumerate(_book(dyn, dyn.tau))]
    lines.append("rne.symbolic.compare of the claim (d1 = l1) with them, term by term:")
    lines += ["  " + s for s in str(res["comparison"]).splitlines()]
    lines.append("Removing the wrong terms found above leaves exactly the true equations: "
                 + ("yes" if res["agrees"] else "NO"))
    return lines


def _report_6_15():
    sp, symbolic = _symbolic()
    steps = steps_6_15()
    dyn = closed_form("6.15")
    book = example_6_5()
    ok = symbolic.is_zero(steps.tau - sp.Matrix(book))
    return (["6.15: Example 6.5's RP arm by the Newton-Euler procedure", _arm_line("6.15"),
             "Gravity enters as an upward acceleration of the base, ^0v̇0 = g Ŷ0."]
            + steps.pretty().splitlines()
            + ["Example 6.5's Lagrangian result:"]
            + [f"  τ{i + 1} = {e}" for i, e in enumerate(_book(dyn, sp.Matrix(book)))]
            + [f"The recursion's τ1, τ2 {'equal it term by term' if ok else 'DIFFER from it'}."])


def _report_6_16():
    _, symbolic = _symbolic()
    dyn, other = closed_form("6.16"), closed_form("6.16", other=True)
    zero = symbolic.is_zero(other.G) and symbolic.is_zero(other.V)
    return (["6.16: the PR arm of Fig. 6.10, gravity included, no friction", _arm_line("6.16")]
            + _equations(dyn)
            + ["Link 1 only translates and link 2 only turns about Z2, so only m1, m2 and Izz2 appear."]
            + _remark_lines("6.16", dyn, other)
            + [f"  so G = 0 and V = 0 ({'identically' if zero else 'NOT so'}): the carriage slides horizontally and "
               "link 2 turns about its own centre of mass, so gravity does no work and the joints do not couple "
               "(f1 = (m1 + m2) d̈1, τ2 = Izz2 θ̈2); an exercise that asks to include gravity needs the reading "
               "above."])


def _report_6_17():
    sp, symbolic = _symbolic()
    res = skew_6_17("6.20")
    dyn = res["dyn"]
    return (["6.17: with the Christoffel symbols c_ijk = (∂M_ij/∂θk + ∂M_ik/∂θj − ∂M_jk/∂θi) / 2 and "
             "C_ij = Σ_k c_ijk θ̇k, V = C θ̇ and",
             "  (Ṁ − 2C)_ij = Σ_k (∂M_ij/∂θk − ∂M_ij/∂θk − ∂M_ik/∂θj + ∂M_jk/∂θi) θ̇k "
             "= Σ_k (∂M_jk/∂θi − ∂M_ik/∂θj) θ̇k,",
             "  which changes sign when i and j are swapped: S = Ṁ − 2C is skew-symmetric, Ṁ = S + 2C.",
             "Precisely: θ̇ᵀ(Ṁ − 2C)θ̇ = 0 holds for ANY C with C θ̇ = V (θ̇ᵀV = θ̇ᵀṀθ̇/2 for every arm: the velocity "
             "terms do no work); the matrix itself is skew only for the Christoffel C (or one that differs from it "
             "by a skew D with D θ̇ = 0). For sec. 6.7's two-link arm:"]
            + _entries(dyn, "C", res["C"]) + _entries(dyn, "S", res["N"])
            + [f"  S + Sᵀ = 0: {'yes' if res['skew'] else 'NO'}; S equals the sum above: "
               f"{'yes' if res['matches'] else 'NO'}; C θ̇ = V: {'yes' if res['CqdV'] else 'NO'} "
               "(notebook 09 shows the same for 6.3's three-link arm, and a C with C θ̇ = V whose Ṁ − 2C is not skew)"])


def _report_6_18():
    puma = models.puma560()
    rng = np.random.default_rng(618)
    qd = rng.normal(scale=2.0, size=(10_000, 6)) * rng.integers(0, 2, (10_000, 6))
    F = friction_torques(puma, qd)
    opposes = bool(np.all(np.sign(F) == np.sign(qd)))
    dissipates = bool(np.all(np.sum(qd * F, axis=1) >= 0))
    return ["6.18: two properties of any reasonable friction model F(θ, θ̇):",
            "  (1) it opposes the motion: each F_i has the sign of its own θ̇_i (or is zero), "
            "never pushing a joint along;",
            "  (2) it dissipates energy: θ̇ᵀ F ≥ 0, so an unforced arm's energy k + u can only fall "
            "(d(k + u)/dt = θ̇ᵀ(τ − F)).",
            "rne's viscous + asymmetric Coulomb model, F_i = v_i θ̇_i + c_i± sgn(θ̇_i), has both: on 10^4 random "
            f"velocity vectors of the Puma 560 it opposes the motion: {opposes}; it dissipates: {dissipates}"]


def _report_6_19():
    _, symbolic = _symbolic()
    lg, ne = closed_form("6.5", method="lagrange"), closed_form("6.5")
    same = symbolic.is_zero(lg.tau - ne.tau)
    return (["6.19: 6.5's arm by Lagrange's equations, τ_i = d/dt ∂k/∂θ̇_i − ∂k/∂θ_i + ∂u/∂θ_i + v_i θ̇_i",
             _arm_line("6.19")] + _equations(lg, friction=True)
            + [f"The same as 6.5's Newton-Euler result: {'identical' if same else 'DIFFERENT'} term by term."])


def _report_6_20():
    sp, symbolic = _symbolic()
    lg = closed_form("6.20", method="lagrange")
    cmp = symbolic.compare(lg, eq_6_60())
    return (["6.20: sec. 6.7's two-link arm by Lagrange's equations", _arm_line("6.20"),
             "k = m1 l1² θ̇1²/2 + m2 |v2|²/2, |v2|² = l1² θ̇1² + l2² (θ̇1 + θ̇2)² + 2 l1 l2 c2 θ̇1 (θ̇1 + θ̇2); "
             "u = m1 g l1 s1 + m2 g (l1 s1 + l2 s12)"]
            + _equations(lg) + [f"Against eq. 6.60 term by term: {cmp}"])


def _report_pe():
    sp, symbolic = _symbolic()
    dyn = closed_form("PE")
    values = {sp.Symbol(k, positive=True): sp.Float(v) for k, v in PE_VALUES.items() if k != "g"}
    values[symbolic.g] = sp.Float(PE_VALUES["g"])
    num = lambda X: X.xreplace(values).applyfunc(lambda e: sp.expand(e).evalf(6))  # noqa: E731
    lines = ["Programming Exercise (part 6), part 1: the three-link planar arm of Example 3.3 in closed form",
             _arm_line("PE")] + _equations(dyn)
    lines.append("With l1 = l2 = 0.5 m, m1 = 4.6, m2 = 2.3, m3 = 1.0 kg, Izz3 = 0.1 kg m^2, g = 9.8 m/s^2:")
    lines += (_entries(dyn, "M", num(dyn.M), symmetric=True) + _entries(dyn, "V", num(dyn.V))
              + _entries(dyn, "G", num(dyn.G)))
    lines.append("Part 2: the simulator (Euler, 1 ms), tests (a), (b), (c) (state every 0.1 s: rne demo)")
    return lines + verdicts(programming_exercise())


def _report_6a():
    lines = ["MATLAB 6A: planar2_steel (L = 1.0, 0.5 m steel bars), theta0 = (10, 90) deg, Xdot = (0, 0.5) m/s, 1 s",
             "(reading of the garbled data: theta0 = (10, 90) deg, Xdot = (xdot, ydot) = (0, 0.5) m/s)"]
    for g in (False, True):
        run = matlab_6a(gravity=g)
        peak = np.max(np.abs(run.tau), axis=0)
        lines.append(f"{'with' if g else 'no  '} gravity: peak |tau| = {_fmt(peak)} N m; final theta = "
                     f"{_fmt(np.degrees(run.theta[-1]))} deg; tip moved to ({run.x[-1]:.4f}, {run.y[-1]:.4f}) m")
    return lines + ["the five plots of each run: notebook 04"]


def _report_6b():
    tau, g = matlab_6b()
    return [
        "MATLAB 6B: planar3 (L = 4, 3, 2 m; m = 20, 15, 10 kg; Izz = 0.5, 0.2, 0.1 kg m^2; g = 9.81 along -Y0)",
        "theta = (10, 20, 30) deg, thetadot = (1, 2, 3) rad/s, thetaddot = (0.5, 1, 1.5) rad/s^2",
        f"joint torques by Newton-Euler  tau = {_fmt(tau)} N m",
        f"gravity load alone             G   = {_fmt(g)} N m",
        "(b) Corke's Robotics Toolbox: notebook 05 builds this arm from the data above as a roboticstoolbox-python "
        "DHRobot (standard DH) and compares its rne() and gravload() with these to 1e-12; where that package is not "
        "installed it compares Pinocchio (the arm built by hand) and d'Alembert's principle instead",
    ]


def _report_6c():
    traj, err = matlab_6c()
    return [
        "MATLAB 6C: planar3, no gravity, tau = (20, 5, 1) N m, theta0 = (-60, 90, 30) deg, thetadot0 = 0, 4 s",
        f"final theta    = {_fmt(np.degrees(traj.q[-1]))} deg",
        f"final thetadot = {_fmt(traj.qd[-1])} rad/s",
        f"RK4 at dt = 1 ms agrees with a DOP853 reference (rtol 1e-12) to {err:.1e} rad "
        "(the reference's own accuracy); the two plots: notebook 06",
    ]


@dataclass(frozen=True)
class Exercise:
    """One exercise of chapter 6: its title, the notebook that works it, and its answer."""

    title: str
    notebook: str
    answer: object
    symbolic: bool = False


#: Exercise id -> `Exercise` (``answer()`` returns the printable lines).
EXERCISES = {
    "6.1": Exercise("inertia tensor of a solid right circular cylinder", "01_inertia", _report_6_1),
    "6.2": Exercise("two-link arm with rectangular-solid links", "02_two_link_equations", _report_6_2, True),
    "6.3": Exercise("three-link arm of Ex. 3.3 with rectangular-solid links", "02_two_link_equations",
                   _report_6_3, True),
    "6.4": Exercise("Newton-Euler with sliding joints", "08_prismatic_nonplanar", _report_6_4),
    "6.5": Exercise("non-planar two-link arm, point masses, viscous friction", "08_prismatic_nonplanar",
                   _report_6_5, True),
    "6.6": Exercise("Cartesian dynamics of the two-link arm in the base frame", "07_cartesian_dynamics",
                   _report_6_6, True),
    "6.7": Exercise("memory for a table of a three-link arm's dynamics", "01_inertia", _report_6_7),
    "6.8": Exercise("two-link arm, inertia tensor on link 1, point mass on link 2", "08_prismatic_nonplanar",
                   _report_6_8, True),
    "6.9": Exercise("RPR arm with one prismatic joint, viscous friction", "08_prismatic_nonplanar", _report_6_9, True),
    "6.10": Exercise("Cartesian dynamics of 6.8's arm in frame {2}", "07_cartesian_dynamics", _report_6_10, True),
    "6.11": Exercise("motor armature through a gear ratio of 100", "01_inertia", _report_6_11),
    "6.12": Exercise("one-link arm: angular and centre-of-mass accelerations", "08_prismatic_nonplanar", _report_6_12),
    "6.13": Exercise("Cartesian dynamics of 6.5's arm in the tip frame {3}", "07_cartesian_dynamics",
                    _report_6_13, True),
    "6.14": Exercise("the wrong terms of claimed RP-arm equations", "13_rp_arm", _report_6_14, True),
    "6.15": Exercise("the RP arm of Example 6.5 by Newton-Euler, step by step", "13_rp_arm", _report_6_15, True),
    "6.16": Exercise("PR arm with gravity", "08_prismatic_nonplanar", _report_6_16, True),
    "6.17": Exercise("dM/dt - 2C is skew-symmetric", "09_friction_skew", _report_6_17, True),
    "6.18": Exercise("two properties of any reasonable friction model", "09_friction_skew", _report_6_18),
    "6.19": Exercise("6.5's arm by Lagrange's equations", "08_prismatic_nonplanar", _report_6_19, True),
    "6.20": Exercise("sec. 6.7's two-link arm by Lagrange's equations", "02_two_link_equations", _report_6_20, True),
    "PE": Exercise("Programming Exercise: closed form and simulator of the three-link arm", "03_programming_exercise",
                   _report_pe, True),
    "6A": Exercise("MATLAB 6A: resolved-rate control with inverse dynamics, planar 2R", "04_matlab_6a", _report_6a),
    "6B": Exercise("MATLAB 6B: Newton-Euler snapshot and gravity load, planar 3R", "05_matlab_6b", _report_6b),
    "6C": Exercise("MATLAB 6C: forward dynamics of the planar 3R for 4 s", "06_matlab_6c", _report_6c),
}


def listing():
    """One line per exercise: id, title, notebook, and whether the answer needs sympy."""
    return [f"{key:5s} {e.title} (notebooks/{e.notebook}.ipynb{'; needs sympy' if e.symbolic else ''})"
            for key, e in EXERCISES.items()]


def report(name):
    """The answer of exercise ``name`` (an id of `EXERCISES`, any case) as printable lines.

    Raises
    ------
    ValueError
        For an unknown id (the message names the known ones).
    ImportError
        When the answer is a closed form and sympy is not installed.
    """
    key = _key(name)
    if key not in EXERCISES:
        raise ValueError(f"unknown exercise {name!r}; known: {', '.join(EXERCISES)}")
    if EXERCISES[key].symbolic:
        _symbolic()                      # a clear error without sympy, even for a cached closed form
    return EXERCISES[key].answer()
