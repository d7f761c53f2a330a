"""rne.exercises.motion: the Programming Exercise, MATLAB 6A-6C, 6.7 and 6.12 against independent computations.

The references are written here by hand (d'Alembert sums, closed forms typed
from the book or derived on paper, Pinocchio), never rne's own printed digits.
"""

import numpy as np
import pytest

import rne
from rne.codegen import cache
from rne import exercises

from conftest import random_links, rel_err as rel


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


