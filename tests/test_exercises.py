"""Craig's chapter 6 exercises: every answer of rne.exercises against an independent computation.

The references are written here by hand (d'Alembert sums, closed forms typed
from the book or derived on paper, Pinocchio), never rne's own printed digits.
"""

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import rne
from rne.codegen import cache
from rne import exercises

from conftest import random_links, rel_err as rel


# ------------------------------------------------------------------ hand references
def dalembert_planar(q, qd, qdd, L, m, Izz, com, g=9.81):
    """Joint torques [N m] of a planar chain by d'Alembert's principle (no recursion).

    ``com[i]`` is link i's centre of mass along its own x axis; gravity along -Y0.
    """
    phi, phid, phidd = np.cumsum(q), np.cumsum(qd), np.cumsum(qdd)
    u = lambda a: np.array([np.cos(a), np.sin(a)])     # noqa: E731
    du = lambda a: np.array([-np.sin(a), np.cos(a)])   # noqa: E731
    n = len(L)
    joints = [np.zeros(2)]
    for k in range(n - 1):
        joints.append(joints[-1] + L[k] * u(phi[k]))
    p, pdd = [], []
    for i in range(n):
        ell = list(L[:i]) + [com[i]]
        p.append(sum(ell[k] * u(phi[k]) for k in range(i + 1)))
        pdd.append(sum(ell[k] * (phidd[k] * du(phi[k]) - phid[k] ** 2 * u(phi[k])) for k in range(i + 1)))
    cross = lambda r, f: r[0] * f[1] - r[1] * f[0]      # noqa: E731
    grav = np.array([0.0, -g])
    return np.array([sum(cross(p[i] - joints[j], m[i] * (pdd[i] - grav)) + Izz[i] * phidd[i] for i in range(j, n))
                     for j in range(n)])


# ------------------------------------------------------------------ numeric exercises
def test_matlab_6a_resolved_rate():
    runs = {g: exercises.matlab_6a(gravity=g) for g in (False, True)}
    run = runs[True]
    assert run.theta.shape == (101, 2) and np.isclose(run.t[-1], 1.0)
    model = rne.models.planar2_steel()
    tip = (0.5, 0, 0)
    for k in (0, 50, 100):
        J = rne.jacobian(model, run.theta[k], tool=tip)[:2]
        np.testing.assert_allclose(J @ run.thetadot[k], [0, 0.5], atol=1e-12)  # thetadot = J^-1 Xdot
        Jd = rne.jacobian_dot(model, run.theta[k], run.thetadot[k], tool=tip)[:2]
        np.testing.assert_allclose(J @ run.thetaddot[k] + Jd @ run.thetadot[k], 0, atol=1e-12)
    # the tip moves up at 0.5 m/s (Euler on theta drifts by a few mm in 1 s)
    assert abs(run.y[-1] - run.y[0] - 0.5) < 5e-3 and abs(run.x[-1] - run.x[0]) < 5e-3
    # the torques are d'Alembert's for the steel bars (COM mid-link, Izz = m (L^2 + w^2) / 12)
    L, m = (1.0, 0.5), (7806 * 0.05**2 * 1.0, 7806 * 0.05**2 * 0.5)
    Izz = [mi * (Li**2 + 0.05**2) / 12 for mi, Li in zip(m, L)]
    for k in (0, 37, 100):
        hand = dalembert_planar(run.theta[k], run.thetadot[k], run.thetaddot[k], L, m, Izz, (0.5, 0.25))
        assert rel(run.tau[k], hand) < 1e-12
    np.testing.assert_allclose(run.phi, run.theta.sum(axis=1))


def test_matlab_6b_against_dalembert_and_pinocchio():
    tau, G = exercises.matlab_6b()
    q = np.radians([10.0, 20.0, 30.0])
    L, m, Izz = (4.0, 3.0, 2.0), (20.0, 15.0, 10.0), (0.5, 0.2, 0.1)
    hand = dalembert_planar(q, [1.0, 2.0, 3.0], [0.5, 1.0, 1.5], L, m, Izz, (2.0, 1.5, 1.0))
    hand_G = dalembert_planar(q, np.zeros(3), np.zeros(3), L, m, Izz, (2.0, 1.5, 1.0))
    assert rel(tau, hand) < 1e-12 and rel(G, hand_G) < 1e-12
    # the gravity load by hand: each joint holds the weight of everything outboard of it
    phi = np.cumsum(q)
    G1 = 9.81 * (20 * 2 * np.cos(phi[0]) + 15 * (4 * np.cos(phi[0]) + 1.5 * np.cos(phi[1]))
                 + 10 * (4 * np.cos(phi[0]) + 3 * np.cos(phi[1]) + np.cos(phi[2])))
    assert abs(G[0] - G1) < 1e-12 * G1
    pin = pytest.importorskip("pinocchio")
    pm = rne.urdf.to_pinocchio(rne.models.planar3())
    tau_pin = pin.rnea(pm, pm.createData(), q, np.array([1.0, 2.0, 3.0]), np.array([0.5, 1.0, 1.5]))
    assert rel(tau, tau_pin) < 1e-12


def test_matlab_6b_against_corke_toolbox(rng):
    """MATLAB 6B(b): Corke's Robotics Toolbox, its rne() and gravload(), on the arm built from the data."""
    rtb = pytest.importorskip("roboticstoolbox", reason="Corke's Robotics Toolbox (pip install roboticstoolbox-python) "
                              "is not installed: 6B is checked against d'Alembert and Pinocchio only")
    L, m, Izz = (4.0, 3.0, 2.0), (20.0, 15.0, 10.0), (0.5, 0.2, 0.1)
    # standard DH: link i's frame at its distal end, the centre of mass L_i / 2 back along X_i
    links = [rtb.RevoluteDH(a=Li, m=mi, r=[-Li / 2, 0, 0], I=[0, Ii, Ii, 0, 0, 0], Jm=0, G=1, B=0, Tc=[0, 0])
             for Li, mi, Ii in zip(L, m, Izz)]
    corke = rtb.DHRobot(links, gravity=[0, -9.81, 0], name="planar3")
    tau, G = exercises.matlab_6b()
    q = np.radians([10.0, 20.0, 30.0])
    assert rel(tau, corke.rne(q, [1.0, 2.0, 3.0], [0.5, 1.0, 1.5])) < 1e-12
    assert rel(G, corke.gravload(q)) < 1e-12
    model = rne.models.planar3()
    for _ in range(10):
        q, qd, qdd = (rng.uniform(-2, 2, 3) for _ in range(3))
        assert rel(rne.rnea(model, q, qd, qdd), corke.rne(q, qd, qdd)) < 1e-12


def test_matlab_6c_accuracy(backend):
    traj, err = exercises.matlab_6c(dt=1e-2, every=0.5)
    assert traj.q.shape == (9, 3) and err < 1e-6
    assert cache.of(traj.model).is_compiled("fd") == (backend == "numba")
    # work-energy theorem (no gravity, no friction): kinetic energy = tau . (q - q0), RK4 error O(h^4)
    kinetic, _ = traj.energy()
    work = (traj.q - traj.q[0]) @ np.array([20.0, 5.0, 1.0])
    assert np.max(np.abs(kinetic - work)) < 1e-6


def test_table_memory_craig_6_7(rng):
    t = exercises.table_memory()
    assert t["tau"] == 3 * 16**9
    assert t["structured"] == 16**3 * (6 + 9 + 9 + 3)
    assert t["reduced"] == 16**2 * (6 + 9 + 9) + 16**3 * 3
    assert t["reduced_axial_gravity"] == 16**2 * 27
    # the reason, on a random general 3-joint arm: M and C do not depend on q1, G does
    arm = rne.Model.from_mdh(random_links(rng, 3, prismatic=False), gravity=(0.3, -2.0, -9.0))
    q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
    q_other = q + np.array([1.234, 0, 0])
    assert rel(rne.mass_matrix(arm, q_other), rne.mass_matrix(arm, q)) < 1e-13
    assert rel(rne.coriolis_matrix(arm, q_other, qd), rne.coriolis_matrix(arm, q, qd)) < 1e-13
    assert rel(rne.gravity_torques(arm, q_other), rne.gravity_torques(arm, q)) > 1e-3
    with pytest.raises(ValueError, match="positive integers"):
        exercises.table_memory(n=0)


def test_one_link_6_12_from_rest():
    t = np.linspace(0, 2, 9)
    for b, c in ((0.0, 0.7), (0.5, 0.25)):
        wd, vcd = exercises.one_link_6_12(t, b=b, c=c)
        # by hand: thetadot = b + 2ct, thetaddot = 2c; COM at 2 X1: tangential 2 thetaddot, centripetal -2 thetadot^2
        np.testing.assert_allclose(wd, np.c_[np.zeros((9, 2)), np.full(9, 2 * c)], atol=1e-14)
        np.testing.assert_allclose(vcd, np.c_[-2 * (b + 2 * c * t) ** 2, np.full(9, 4 * c), np.zeros(9)], atol=1e-13)


@pytest.mark.parametrize("method, dt", [("euler", 1e-3), ("semi_implicit_euler", 1e-3), ("rk4", 1e-2)])
def test_conserved_quantity_of_test_c(method, dt, backend):
    """I3 phi3' + v theta3 is constant along the exact motion; each method changes it by its own known amount."""
    model = rne.models.craig3(viscous=5.0)
    run = rne.simulate(model, np.radians([30, 30, 10]), np.zeros(3), 2.0, dt=dt, method=method, every=0.1)
    Q, predicted = exercises.conserved_6c(run)
    # by hand: Q = 0.1 (thd1 + thd2 + thd3) + 5 theta3; Q0 = 5 * 10 deg
    np.testing.assert_allclose(Q, 0.1 * run.qd.sum(axis=1) + 5.0 * run.q[:, 2], rtol=1e-15)
    assert abs(Q[0] - 5.0 * np.radians(10.0)) < 1e-15
    assert cache.of(model).is_compiled("fd") == (backend == "numba")
    # Craig's Euler changes Q by v h (thd3 - thd3(0)) / 2, semi-implicit Euler by v h (thd3 - thd3(0)), RK4 not at all
    k = {"euler": 0.5, "semi_implicit_euler": 1.0, "rk4": 0.0}[method]
    np.testing.assert_allclose(predicted, k * 5.0 * dt * (run.qd[:, 2] - run.qd[0, 2]), rtol=1e-12, atol=1e-18)
    assert np.max(np.abs(Q - Q[0] - predicted)) < 1e-12
    if k:
        assert np.max(np.abs(predicted)) > 1e-6       # the balance term is not negligible: the check can fail


def test_programming_exercise_b_keeps_link_3_still_and_euler_leaves_the_motion():
    """Test (b): phi3 = theta1 + theta2 + theta3 stays at 70 deg; the 1 ms Euler run is not the motion for long."""
    res = exercises.motion_b()                          # the exercise's run: Euler, 1 ms, 5 s, every 0.1 s
    run = res["run"]
    assert run.method == "euler" and np.isclose(run.dt, 1e-3) and np.isclose(run.t[-1], 5.0)
    np.testing.assert_allclose(np.degrees(run.q[0]), [30, 30, 10], atol=1e-12)
    # why: joint 3's row is I3 (thdd1 + thdd2 + thdd3) = tau3 = 0 at ANY state (link 3's COM is on joint 3's axis)
    arm = rne.models.craig3()
    rng = np.random.default_rng(70)
    q, qd = rng.uniform(-3, 3, (200, 3)), rng.uniform(-3, 3, (200, 3))
    assert np.max(np.abs(rne.forward_dynamics(arm, q, qd, np.zeros((200, 3))).sum(axis=1))) < 1e-12
    # so link 3's orientation stays at 70 deg: to round-off in the Euler run (every step, not only the samples)
    every_step = rne.simulate(arm, run.q[0], run.qd[0], 5.0, dt=1e-3, method="euler")
    phi3 = np.degrees(every_step.q.sum(axis=1))
    assert np.max(np.abs(phi3 - 70.0)) < 1e-9 and np.max(np.abs(every_step.qd.sum(axis=1))) < 1e-12
    assert res["phi3_deviation"] == np.max(np.abs(np.degrees(run.q.sum(axis=1)) - 70.0)) < 1e-9
    # while theta3 itself sweeps hundreds of degrees (it mirrors links 1 and 2)
    assert np.ptp(np.degrees(run.q[:, 2])) > 300
    # the reference is converged: DOP853 at rtol 1e-12 against 1e-13 ...
    ref = res["reference"]
    assert np.allclose(ref.t, run.t) and res["self_error"] == np.degrees(np.max(np.abs(ref.q - res["refined"].q)))
    assert res["self_error"] < 1e-6
    # ... and against RK4, which converges to it at fourth order when its step is halved
    at5 = {h: rne.simulate(arm, run.q[0], run.qd[0], 5.0, dt=h, method="rk4", every=0.1).q for h in (5e-4, 2.5e-4)}
    halving = np.degrees(np.max(np.abs(at5[5e-4][-1] - at5[2.5e-4][-1])))
    assert halving < 1e-4 and np.degrees(np.max(np.abs(at5[2.5e-4][-1] - ref.q[-1]))) < halving / 8
    # the exact motion keeps the energy and phi3
    assert np.max(np.abs(ref.total_energy - ref.total_energy[0])) < 1e-7
    assert np.max(np.abs(np.degrees(ref.q.sum(axis=1)) - 70.0)) < 1e-7
    # the departures are |Euler - exact| at the reported times, here against the RK4 reference
    mine = {x: np.degrees(np.max(np.abs(run.q[k] - at5[2.5e-4][k])))
            for x, k in ((0.5, 5), (1.0, 10), (3.0, 30), (5.0, 50))}
    assert list(res["departures"]) == list(exercises.MOTION_B_TIMES) == list(mine)
    for x, d in mine.items():
        assert abs(res["departures"][x] - d) < 1e-4 * max(1.0, d)
    assert mine[0.5] < 1 < mine[1.0] and mine[3.0] > 90      # close at first, then a different motion
    # and computed from the run it is given: a run with half the step departs less, by its own amounts
    half = rne.simulate(arm, run.q[0], run.qd[0], 1.0, dt=5e-4, method="euler", every=0.1)
    res_half = exercises.motion_b(half)
    assert list(res_half["departures"]) == [0.5, 1.0]
    for x, k in ((0.5, 5), (1.0, 10)):
        d = np.degrees(np.max(np.abs(half.q[k] - at5[2.5e-4][k])))
        assert abs(res_half["departures"][x] - d) < 1e-6 and d < mine[x]
    # the answer prints these numbers and says what to expect
    runs = {**exercises.programming_exercise(dt=1e-2, method="rk4"), "b": run}
    text = "\n".join(exercises.verdicts(runs))
    assert "phi3 = theta1 + theta2 + theta3 stays at 70 deg (held" in text and "double pendulum" in text
    assert all(f"{res['departures'][x]:.3g} deg at {x:g} s" in text for x in mine)
    assert f"exact theta(5 s) = ({', '.join(f'{v:.2f}' for v in np.degrees(at5[2.5e-4][-1]))}) deg" in text


def test_demo_verdict_states_the_conserved_quantity():
    runs = exercises.programming_exercise(dt=1e-2, method="rk4")
    lines = exercises.verdicts(runs)
    text = "\n".join(lines)
    assert "I3 phi3' + v theta3 is conserved" in text and "returns to its initial 10 deg" in text
    assert "; held to" in text and "NOT" not in text


# ------------------------------------------------------------------ closed forms
sp = None


@pytest.fixture(scope="module")
def sym():
    global sp
    sp = pytest.importorskip("sympy")
    from rne import symbolic

    return symbolic


def S(names):
    return sp.symbols(names, positive=True)


def random_values(name, rng):
    """Random SI values for the symbols of an exercise's arm; moments of inertia in [0.2, 0.3] (physical)."""
    links, gravity = exercises.symbolic_arm(name)
    params = set().union(*(sp.sympify(getattr(k, f)).free_symbols for k in links
                           for f in ("a", "alpha", "d", "theta", "mass", "viscous")),
                         *(sp.Matrix(k.com).free_symbols for k in links),
                         *(sp.Matrix(k.inertia).free_symbols for k in links if k.inertia is not None),
                         sp.Matrix(gravity).free_symbols)
    out = {}
    for p in sorted(params, key=str):
        name = str(p)
        out[name] = 9.81 if name == "g" else rng.uniform(0.2, 0.3) if name.startswith("I") else rng.uniform(0.3, 1.5)
    return out


@pytest.mark.parametrize("name", ["6.2", "6.3", "6.5", "6.8", "6.9", "6.15", "6.16", "6.20", "PE"])
def test_closed_forms_against_pinocchio(sym, name, rng):
    pin = pytest.importorskip("pinocchio")
    dyn = exercises.closed_form(name)
    values = random_values(name, rng)
    model = exercises.numeric_model(name, values)
    f = dyn.lambdify("tau", {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()})
    F = dyn.lambdify("F", {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()})
    pm = rne.urdf.to_pinocchio(model)
    data = pm.createData()
    for _ in range(20):
        q, qd, qdd = (rng.uniform(-2, 2, dyn.n) for _ in range(3))
        rigid = pin.rnea(pm, data, q, qd, qdd)
        assert rel(f(q, qd, qdd) - F(q, qd, qdd), rigid) < 1e-12
        assert rel(f(q, qd, qdd), rne.rnea(model, q, qd, qdd)) < 1e-12


def test_6_8_data_as_given(sym, rng):
    """6.8 as printed: a tensor on link 1 about joint 1's axis, a point mass m2; M11 = Izz1 + m2 (l1 + l2 c2)^2."""
    dyn = exercises.closed_form("6.8")
    (t1, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m1, m2, Izz1 = S("l1 l2 m1 m2 Izz1")
    g, r, s2 = sym.g, l1 + l2 * sp.cos(t2), sp.sin(t2)
    M = sp.diag(Izz1 + m2 * r**2, m2 * l2**2)
    V = sp.Matrix([-2 * m2 * r * l2 * s2 * w1 * w2, m2 * r * l2 * s2 * w1**2])
    G = sp.Matrix([0, m2 * g * l2 * sp.cos(t2)])
    assert sym.is_zero(dyn.M - M) and sym.is_zero(dyn.V - V) and sym.is_zero(dyn.G - G)
    assert not dyn.tau.has(m1)
    # the closed form against rne's mass matrix of the arm built here, and of numeric_model
    values = dict(l1=0.7, l2=0.5, m2=1.2, Ixx1=0.01, Iyy1=0.09, Izz1=0.085)
    arm = rne.Model.from_mdh([rne.Link(inertia=np.diag([0.01, 0.09, 0.085])),
                              rne.Link(a=0.7, alpha=np.pi / 2, mass=1.2, com=(0.5, 0, 0))], gravity=(0, 0, -9.81))
    subs = {sp.Symbol(k, positive=True): v for k, v in values.items()}
    fM = sp.lambdify([t1, t2], M.xreplace(subs))
    fM_other = sp.lambdify([t1, t2], exercises.closed_form("6.8", other=True).M.xreplace({**subs, m1: 2.0}))
    model = exercises.numeric_model("6.8", {**values, "g": 9.81})
    other = rne.Model.from_mdh([rne.Link(mass=2.0, com=(0.35, 0, 0), inertia=np.diag([0.01, 0.09, 0.085])),
                                rne.Link(a=0.7, alpha=np.pi / 2, mass=1.2, com=(0.5, 0, 0))], gravity=(0, 0, -9.81))
    for _ in range(20):
        q = rng.uniform(-3, 3, 2)
        assert rel(np.array(fM(*q), float), rne.mass_matrix(arm, q)) < 1e-13
        assert rel(rne.mass_matrix(model, q), rne.mass_matrix(arm, q)) < 1e-13
        assert np.isclose(rne.mass_matrix(arm, q)[0, 0], 0.085 + 1.2 * (0.7 + 0.5 * np.cos(q[1])) ** 2, rtol=1e-14)
        # the other reading: m1 at l1/2 adds m1 l1^2 / 4 to M11
        assert rel(np.array(fM_other(*q), float), rne.mass_matrix(other, q)) < 1e-13
        assert np.isclose(rne.mass_matrix(other, q)[0, 0] - rne.mass_matrix(arm, q)[0, 0], 2.0 * 0.7**2 / 4, rtol=1e-12)
    text = "\n".join(exercises.report("6.8"))
    assert "M11 = Izz1 + m2 (l1 + l2 c2)^2 (identical)" in text
    assert "Remark, the other reading" in text and "M11 = Izz1 + m1 l1^2/4 + m2 (l1 + l2 c2)^2 (identical" in text
    assert "checked: identical" in "\n".join(exercises.report("6.10"))


def test_6_16_both_readings(sym, rng):
    """6.16: the reading used, 2P_C2 = l2 X2, and the other one, 2P_C2 = 0, where gravity does no work."""
    dyn, other = exercises.closed_form("6.16"), exercises.closed_form("6.16", other=True)
    (_, t2), (_, w2), (b1, a2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l2, Izz2 = S("m1 m2 l2 Izz2")
    c2, s2, g = sp.cos(t2), sp.sin(t2), sym.g
    used = [(m1 + m2) * b1 + m2 * l2 * c2 * a2 - m2 * l2 * s2 * w2**2,
            m2 * l2 * c2 * b1 + (m2 * l2**2 + Izz2) * a2 - m2 * g * l2 * s2]
    assert sym.compare(dyn, used).ok
    assert sym.compare(other, [(m1 + m2) * b1, Izz2 * a2]).ok
    assert sym.is_zero(other.G) and not sym.is_zero(dyn.G)
    # numerically, on the arms built here: X0 up, the carriage slides along the horizontal Z0
    I1, I2 = np.diag([0.1, 0.12, 0.05]), np.diag([0.012, 0.03, 0.04])
    for com2, dynamics in (((0.45, 0, 0), dyn), ((0, 0, 0), other)):
        arm = rne.Model.from_mdh([rne.Link(joint="P", mass=6.0, com=(0, 0, -0.2), inertia=I1),
                                  rne.Link(alpha=np.pi / 2, mass=2.0, com=com2, inertia=I2)], gravity=(-9.81, 0, 0))
        values = {sp.Symbol(k, positive=True): v for k, v in dict(m1=6.0, m2=2.0, l1=0.2, l2=0.45, Ixx1=0.1, Iyy1=0.12,
                                                                   Izz1=0.05, Ixx2=0.012, Iyy2=0.03, Izz2=0.04).items()}
        f = dynamics.lambdify("tau", {**values, g: 9.81})
        q, qd, qdd = (rng.uniform(-2, 2, (50, 2)) for _ in range(3))
        assert rel(f(q, qd, qdd), rne.rnea(arm, q, qd, qdd)) < 1e-12
        if com2 == (0, 0, 0):
            assert np.max(np.abs(rne.gravity_torques(arm, q))) < 1e-12
    text = "\n".join(exercises.report("6.16"))
    assert "^2P_C2 = l2 X2" in text and "Remark, the other reading of the data: ^2P_C2 = 0" in text
    assert "so G = 0 and V = 0 (identically)" in text


def test_6_3_structure_and_lagrange(sym):
    ne = exercises.closed_form("6.3")
    lg = exercises.closed_form("6.3", method="lagrange", simplify=False)
    assert sym.is_zero(ne.M - lg.M) and sym.is_zero(ne.V - lg.V) and sym.is_zero(ne.G - lg.G)
    assert ne.G[0] == 0 and ne.M[0, 1] == 0 and ne.M[0, 2] == 0
    q1, q2, q3 = ne.q
    M11 = ne.M[0, 0]
    assert not M11.has(q1) and M11.has(q2) and M11.has(q3)
    assert {str(s) for s in M11.free_symbols} >= {"w1", "w2", "w3", "h2", "h3"}
    assert "h1" not in {str(s) for s in M11.free_symbols}          # link 1 turns about its height axis Z1


def test_programming_exercise_part_1(sym):
    """The three-link planar arm = sec. 6.7's arm with m2 -> m2 + m3, plus link 3's Izz3 turning at phi3'."""
    dyn = exercises.closed_form("PE")
    (t1, t2, _), (w1, w2, _) = dyn.q, dyn.qd
    l1, l2, m1, m2, m3, Izz3 = S("l1 l2 m1 m2 m3 Izz3")
    g, mu = sym.g, m2 + m3
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    M2 = sp.Matrix([[mu * l2**2 + 2 * mu * l1 * l2 * c2 + (m1 + mu) * l1**2, mu * l2**2 + mu * l1 * l2 * c2],
                    [mu * l2**2 + mu * l1 * l2 * c2, mu * l2**2]])
    M = sp.diag(M2, 0) + Izz3 * sp.ones(3, 3)
    V = sp.Matrix([-mu * l1 * l2 * s2 * w2**2 - 2 * mu * l1 * l2 * s2 * w1 * w2, mu * l1 * l2 * s2 * w1**2, 0])
    G = sp.Matrix([mu * l2 * g * c12 + (m1 + mu) * l1 * g * c1, mu * l2 * g * c12, 0])
    assert sym.is_zero(dyn.M - M) and sym.is_zero(dyn.V - V) and sym.is_zero(dyn.G - G)
    assert not dyn.M.has(sp.Symbol("Ixx3", positive=True))


def test_6_20_lagrange_is_eq_6_60(sym):
    lg = exercises.closed_form("6.20", method="lagrange")
    (t1, t2), (w1, w2), (a1, a2) = lg.q, lg.qd, lg.qdd
    l1, l2, m1, m2 = S("l1 l2 m1 m2")
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    g = sym.g
    book = [m2 * l2**2 * (a1 + a2) + m2 * l1 * l2 * c2 * (2 * a1 + a2) + (m1 + m2) * l1**2 * a1
            - m2 * l1 * l2 * s2 * w2**2 - 2 * m2 * l1 * l2 * s2 * w1 * w2 + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1,
            m2 * l1 * l2 * c2 * a1 + m2 * l1 * l2 * s2 * w1**2 + m2 * l2 * g * c12 + m2 * l2**2 * (a1 + a2)]
    assert sym.compare(lg, book).ok and sym.compare(lg, exercises.eq_6_60()).ok


def test_6_19_lagrange_equals_newton_euler_and_hand(sym):
    lg, ne = exercises.closed_form("6.5", method="lagrange"), exercises.closed_form("6.5")
    assert sym.is_zero(lg.tau - ne.tau)
    (_, t2), (w1, w2), (a1, a2) = ne.q, ne.qd, ne.qdd
    l1, l2, m1, m2, v1, v2 = S("l1 l2 m1 m2 v1 v2")
    r = l1 + l2 * sp.cos(t2)                       # horizontal distance of m2 from joint 1's axis
    s2 = sp.sin(t2)
    hand = [(m1 * l1**2 + m2 * r**2) * a1 - 2 * m2 * r * l2 * s2 * w1 * w2 + v1 * w1,
            m2 * l2**2 * a2 + m2 * r * l2 * s2 * w1**2 + m2 * sym.g * l2 * sp.cos(t2) + v2 * w2]
    assert sym.compare(ne, hand).ok


def test_6_6_base_frame(sym, rng):
    cart = exercises.cartesian_form("6.6")
    Mx, Vx, Gx = exercises.base_frame_6_6()
    assert sym.is_zero(cart.Mx - Mx) and sym.is_zero(cart.Vx - Vx) and sym.is_zero(cart.Gx - Gx)
    # numerically against the definition with the base-frame Jacobian written by hand
    l1, l2, m1, m2, g = 0.8, 0.6, 3.0, 1.5, 9.81
    dyn = exercises.closed_form("6.20")
    subs = {**dict(zip(S("l1 l2 m1 m2"), (l1, l2, m1, m2))), sym.g: g}
    args = [*dyn.q, *dyn.qd]
    fV = sp.lambdify(args, cart.Vx.xreplace(subs))
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        q[1] = rng.uniform(0.3, 2.8)
        t1, t12, w1, w12 = q[0], q.sum(), qd[0], qd.sum()
        J = np.array([[-l1 * np.sin(t1) - l2 * np.sin(t12), -l2 * np.sin(t12)],
                      [l1 * np.cos(t1) + l2 * np.cos(t12), l2 * np.cos(t12)]])
        Jd = np.array([[-l1 * np.cos(t1) * w1 - l2 * np.cos(t12) * w12, -l2 * np.cos(t12) * w12],
                       [-l1 * np.sin(t1) * w1 - l2 * np.sin(t12) * w12, -l2 * np.sin(t12) * w12]])
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        M = np.array([[l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2), l2**2 * m2 + l1 * l2 * m2 * c2],
                      [l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2]])
        V = np.array([-m2 * l1 * l2 * s2 * qd[1] ** 2 - 2 * m2 * l1 * l2 * s2 * qd[0] * qd[1],
                      m2 * l1 * l2 * s2 * qd[0] ** 2])
        Ji = np.linalg.inv(J)
        assert rel(np.ravel(fV(*q, *qd)), Ji.T @ (V - M @ Ji @ Jd @ qd)) < 1e-11


@pytest.mark.parametrize("name", ["6.10", "6.13"])
def test_6_10_6_13_against_rne(sym, name, rng):
    cart = exercises.cartesian_form(name)
    dyn = exercises.closed_form(name)
    values = random_values(name, rng)
    subs = {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()}
    args = [*dyn.q, *dyn.qd]
    f = {k: sp.lambdify(args, getattr(cart, k).xreplace(subs)) for k in ("Mx", "Vx", "Gx", "Fx")}
    model = exercises.numeric_model(name, values)
    for _ in range(10):
        q, qd = rng.uniform(-2.5, 2.5, 2), rng.uniform(-2, 2, 2)
        frame = 2 if name == "6.10" else "tool"
        Mx, Vx, Gx = rne.cartesian_dynamics(model, q, qd, frame=frame, axes="yz", tool=(values["l2"], 0, 0))
        assert rel(np.array(f["Mx"](*q, *qd), float), Mx) < 1e-11
        assert rel(np.ravel(f["Gx"](*q, *qd)), Gx) < 1e-11
        # rne's Vx carries friction (Fx) with the velocity terms
        assert rel(np.ravel(f["Vx"](*q, *qd)) + np.ravel(f["Fx"](*q, *qd)), Vx) < 1e-11


def test_6_14_wrong_terms(sym):
    res = exercises.check_6_14()
    dyn = res["dyn"]
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1, l1 = S("m1 m2 d1 l1")
    g = sym.g
    c1, s1 = sp.cos(t1), sp.sin(t1)
    # the wrong terms, found by hand (dimensions and structure)
    wrong = [m1 * d2 * a1 + g * c1 * m1 * d2 * w1 + g * c1 * m2 * u2, m1 * b2 - m1 * d1 * u2 + m2 * d2 * g * s1]
    assert all(sp.expand(a - b) == 0 for a, b in zip(res["wrong"], wrong))
    # the true equations of the point-mass RP arm (Example 6.5 with no moments of inertia)
    true = [(m1 * l1**2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 + (m1 * l1 + m2 * d2) * g * c1,
            m2 * b2 - m2 * d2 * w1**2 + m2 * g * s1]
    assert sym.compare(dyn, true).ok and res["agrees"]
    # compare() flags exactly the motion terms of the hand-found wrong terms
    flagged = {(e["joint"], e["term"]) for e in res["comparison"].errors}
    assert flagged == {(1, a1), (1, g * w1), (1, g * u2), (2, b2), (2, u2), (2, g)}
    dims = {(t["joint"], t["term"]): t["dimension"] for t in res["terms"]}
    assert dims[(1, m1 * d2 * a1)] == (1, 1, -2) and dims[(2, -m1 * d1 * u2)] == (1, 2, -1)
    assert dims[(1, 2 * m2 * d2 * u2 * w1)] == (1, 2, -2) and dims[(2, m2 * g * s1)] == (1, 1, -2)


def test_6_15_steps_reach_example_6_5(sym):
    steps = exercises.steps_6_15()
    dyn = exercises.closed_form("6.15")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l1, Izz1, Iyy2 = S("m1 m2 l1 Izz1 Iyy2")
    g = sym.g
    book = sp.Matrix([(m1 * l1**2 + Izz1 + Iyy2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1
                      + (l1 * m1 + d2 * m2) * g * sp.cos(t1), m2 * b2 - m2 * d2 * w1**2 + m2 * g * sp.sin(t1)])
    assert sym.is_zero(steps.tau - book)
    assert sym.is_zero(sp.Matrix(exercises.example_6_5()) - book)
    # by hand: the slider's frame turns at thd1 about Y2, and its origin has the Coriolis 2 dd2 thd1
    assert sym.is_zero(steps.outward[1]["w"] - sp.Matrix([0, w1, 0]))
    assert sym.is_zero(steps.outward[1]["vd"][0] - (g * sp.cos(t1) + d2 * a1 + 2 * u2 * w1))
    assert len(steps.outward) == len(steps.inward) == 2


def test_6_17_skew(sym):
    for name in ("6.20", "6.3"):
        res = exercises.skew_6_17(name)
        assert res["skew"] and res["matches"] and res["CqdV"]
    # a C with C qd = V whose Mdot - 2C is NOT skew (sec. 6.7's arm), though qd^T (Mdot - 2C) qd = 0
    dyn = exercises.closed_form("6.20")
    (_, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m2 = S("l1 l2 m2")
    h = m2 * l1 * l2 * sp.sin(t2)
    C_other = sp.Matrix([[0, -h * (2 * w1 + w2)], [h * w1, 0]])
    assert sym.is_zero(C_other * sp.Matrix([w1, w2]) - dyn.V)
    N = exercises.skew_6_17("6.20")["Mdot"] - 2 * C_other
    assert not sym.is_zero(N + N.T)
    assert sym.is_zero(sp.Matrix([w1, w2]).T * N * sp.Matrix([w1, w2]))


# ------------------------------------------------------------------ the reports
def test_every_exercise_answers():
    assert list(exercises.EXERCISES) == [f"6.{k}" for k in range(1, 21)] + ["PE", "6A", "6B", "6C"]
    lines = exercises.listing()
    assert len(lines) == 24 and all(e.notebook in line for e, line in zip(exercises.EXERCISES.values(), lines))


def test_report_ids_any_case_and_unknown():
    assert exercises.report("6b") == exercises.report("6B")
    with pytest.raises(ValueError, match="known: 6.1, 6.2"):
        exercises.report("6Z")
    pytest.importorskip("sympy")                         # a closed-form arm needs sympy before its id is read
    with pytest.raises(ValueError, match="no closed-form arm"):
        exercises.symbolic_arm("6.1")


def test_symbolic_answer_without_sympy(monkeypatch):
    monkeypatch.setitem(sys.modules, "sympy", None)       # import sympy raises ImportError
    monkeypatch.delitem(sys.modules, "rne.symbolic", raising=False)
    with pytest.raises(ImportError, match=r"needs sympy: pip install 'rne\[symbolic\]'"):
        exercises.report("6.3")
    assert "MATLAB 6B" in exercises.report("6B")[0]      # the numeric answers still work


def test_exercises_import_and_numeric_answers_without_sympy():
    """rne.exercises needs only NumPy and SciPy until a closed form is asked for."""
    import subprocess

    code = ("import sys; sys.modules['sympy'] = None\n"
            "from rne import exercises\n"
            "assert 'sympy' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
            "print(exercises.report('6B')[2]); print(exercises.report('6.12')[-1][:60]); "
            "print(exercises.report('6.4')[0])\n"
            "try:\n    exercises.report('PE')\nexcept ImportError as exc:\n    print('ImportError:', exc)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "joint torques by Newton-Euler" in res.stdout and "by rne.link_kinematics" in res.stdout
    assert "ImportError: this answer is a closed form and needs sympy" in res.stdout


# ------------------------------------------------------------------ the notebooks
NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def _cells(stem):
    return json.loads((NOTEBOOKS / f"{stem}.ipynb").read_text())["cells"]


def test_notebook_pointers_name_the_notebook_that_works_the_exercise():
    """Every "... is/are (worked) in notebook NN" names the notebook `EXERCISES` gives for its exercises."""
    ids = re.compile(r"(?<!Example )(?<!Fig\. )(?<!eq\. )(?<!sec\. )\b(6\.\d{1,2})\b(?!\d)")
    pointers = 0
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        for cell in _cells(path.stem):
            if cell["cell_type"] != "markdown":
                continue
            for sentence in re.split(r"(?<=[.;!?])\s+", "".join(cell["source"])):
                to = re.search(r"\b(?:is|are) (?:worked )?in notebook (\d\d)", sentence)
                if to:
                    named = ids.findall(sentence)
                    pointers += 1
                    assert named, (path.name, sentence)
                    for key in named:
                        assert exercises.EXERCISES[key].notebook.startswith(to.group(1)), (path.name, key, sentence)
    assert pointers >= 2


def test_6c_plots_label_the_joints_with_craigs_symbols(monkeypatch):
    """MATLAB 6C's two plots, as notebook 06 draws them: legends theta_i [deg] and theta-dot_i [rad/s]."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = {c.get("id"): "".join(c["source"]) for c in _cells("06_matlab_6c")}
    space = {}
    for cell in ("06-01", "06-03", "06-04"):
        exec(compile(cells[cell], f"06_matlab_6c[{cell}]", "exec"), space)
    ax = space["ax"]
    legends = [[t.get_text() for t in a.get_legend().get_texts()] for a in ax]
    plt.close("all")
    assert legends[0] == [rf"$\theta_{j}$ [deg]" for j in (1, 2, 3)]
    assert legends[1] == [rf"$\dot\theta_{j}$ [rad/s]" for j in (1, 2, 3)]
    assert [a.get_ylabel() for a in ax] == ["joint angle [deg]", "joint rate [rad/s]"]
