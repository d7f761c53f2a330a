import numpy as np
import pytest

import rne
from rne import exercises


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
    # the two runs differ exactly by the gravity load
    np.testing.assert_allclose(runs[True].tau - runs[False].tau,
                               rne.gravity_torques(model, run.theta), rtol=1e-12)
    np.testing.assert_allclose(run.phi, run.theta.sum(axis=1))
    # steel bars: m = 7806 * 0.05^2 * L
    np.testing.assert_allclose(model.mass, [19.515, 9.7575])


def test_matlab_6b_numbers():
    tau, g = exercises.matlab_6b()
    np.testing.assert_allclose(tau, [853.6032, 637.2026, 296.8187], atol=1e-4)
    np.testing.assert_allclose(g, [1847.6097, 495.0747, 49.05], atol=1e-4)


def test_matlab_6c_accuracy():
    traj, err = exercises.matlab_6c(dt=1e-2, every=0.5)
    assert traj.q.shape == (9, 3) and err < 1e-6


def test_table_memory_craig_6_7():
    t = exercises.table_memory()
    assert t["tau"] == 3 * 16**9
    assert t["structured"] == 16**3 * (6 + 9 + 9 + 3)


def test_unknown_exercise():
    with pytest.raises(ValueError, match="known"):
        exercises.report("6Z")
