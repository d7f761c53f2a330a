import warnings

import numpy as np
import pytest

import rne
from conftest import random_links


def tip_quantities(model, q, qd, qdd, frame, axes, tool=None, link=None):
    """Cartesian velocity xd = J qd in `frame` and its rate, by finite differences."""
    rows = rne.cartesian.parse_axes(axes, model.n)

    def xd(s):
        qs, qds = q + s * qd + 0.5 * s * s * qdd, qd + s * qdd
        T = rne.fkine(model, qs, link=link) @ (np.eye(4) if tool is None else _pose(tool))
        J = rne.jacobian(model, qs, link=link)
        # velocity of the tool point: v_o + w x r
        r = T[:3, 3] - rne.fkine(model, qs, link=link)[:3, 3]
        v = J[:3] @ qds + np.cross(J[3:] @ qds, r)
        tw = np.r_[v, J[3:] @ qds]
        if frame == "base":
            Rf = np.eye(3)
        elif frame == "tool":
            Rf = T[:3, :3]
        else:
            Rf = rne.fkine(model, qs, link=frame)[:3, :3]
        return np.r_[Rf.T @ tw[:3], Rf.T @ tw[3:]][rows]

    h = 1e-6
    return xd(0.0), (xd(h) - xd(-h)) / (2 * h)


def _pose(tool):
    T = np.eye(4)
    T[:3, 3] = tool
    return T


@pytest.mark.parametrize("frame", ["base", "tool", 1, 2])
def test_force_balance_two_link(rng, frame):
    """F = Mx xdd + Vx + Gx is the tip force that produces the joint torques: tau = J^T F."""
    l1, l2 = 0.7, 0.4
    model = rne.models.two_link(l1, l2, 1.3, 0.8).replace(viscous=[0.3, 0.2])
    for _ in range(5):
        q, qd, qdd = rng.normal(size=(3, 2))
        Mx, Vx, Gx = rne.cartesian_dynamics(model, q, qd, frame=frame, axes="xy", tool=(l2, 0, 0))
        _, xdd = tip_quantities(model, q, qd, qdd, frame, "xy", tool=(l2, 0, 0))
        F = Mx @ xdd + Vx + Gx
        tau = rne.rnea(model, q, qd, qdd)
        # tip Jacobian of the chosen rows in the chosen frame
        T = rne.fkine(model, q) @ _pose((l2, 0, 0))
        Rf = {"base": np.eye(3), "tool": T[:3, :3]}.get(frame)
        Rf = rne.fkine(model, q, link=frame)[:3, :3] if Rf is None else Rf
        s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q.sum()), np.cos(q.sum())
        J0 = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12], [0, 0]])
        J = (Rf.T @ J0)[:2]
        np.testing.assert_allclose(J.T @ F, tau, rtol=1e-7, atol=1e-7)


def test_craig_example_6_5_mass_matrix():
    """Craig's 2R in frame {3} (the tip): Mx = J^-T M J^-1 with 3J = [[l1 s2, 0], [l1 c2 + l2, l2]]."""
    l1, l2, m1, m2 = 0.9, 0.6, 2.0, 1.5
    model = rne.models.two_link(l1, l2, m1, m2)
    q = np.array([0.4, 1.1])
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    J = np.array([[l1 * s2, 0], [l1 * c2 + l2, l2]])
    M = rne.mass_matrix(model, q)
    Mx, _, Gx = rne.cartesian_dynamics(model, q, [0, 0], frame="tool", axes="xy", tool=(l2, 0, 0))
    Jinv = np.linalg.inv(J)
    np.testing.assert_allclose(Mx, Jinv.T @ M @ Jinv, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Gx, Jinv.T @ rne.gravity_torques(model, q), rtol=1e-12)


def test_six_axis_arm_and_batch(rng):
    model = rne.Model.from_dh(random_links(rng, 6, prismatic=False))
    q, qd = rng.normal(size=(2, 4, 6))
    Mx, Vx, Gx = rne.cartesian_dynamics(model, q, qd)
    assert Mx.shape == (4, 6, 6) and Vx.shape == Gx.shape == (4, 6)
    np.testing.assert_allclose(Mx, np.swapaxes(Mx, -1, -2), rtol=1e-9, atol=1e-9)
    one = rne.cartesian_dynamics(model, q[2], qd[2])
    np.testing.assert_allclose(Mx[2], one[0], rtol=1e-10)
    np.testing.assert_allclose(Vx[2], one[1], rtol=1e-10, atol=1e-12)


def test_redundant_arm_uses_the_dynamically_consistent_inverse():
    model = rne.models.planar3()
    q, qd = np.radians([10, 20, 30]), np.array([0.3, -0.2, 0.1])
    Mx, Vx, Gx = rne.cartesian_dynamics(model, q, qd, axes="xy", tool=(2.0, 0, 0))
    # the tip is frame {3}'s origin plus L3 along X3: v_tip = v_3 + w x r for every column
    J = rne.jacobian(model, q)[:2] + np.outer(np.cross([0, 0, 1], rne.fkine(model, q)[:3, 0] * 2.0)[:2], [1, 1, 1])
    M = rne.mass_matrix(model, q)
    np.testing.assert_allclose(Mx, np.linalg.inv(J @ np.linalg.solve(M, J.T)), rtol=1e-10)


def test_singular_configuration():
    model = rne.models.two_link(1.0, 1.0)
    q = np.array([0.3, 0.0])  # stretched out: the tip Jacobian loses rank
    with pytest.raises(ValueError, match="condition number"):
        rne.cartesian_dynamics(model, q, [0, 0], axes="xy", tool=(1.0, 0, 0))
    Mx, Vx, Gx = rne.cartesian_dynamics(model, q, [0, 0], axes="xy", tool=(1.0, 0, 0), damping=1e-2)
    assert np.all(np.isfinite(Mx)) and np.all(np.isfinite(Gx))
    # near the singularity the condition number grows like 1/theta2; it is reported
    Mx, _, _ = rne.cartesian_dynamics(model, [0.3, 1e-3], [0, 0], axes="xy", tool=(1.0, 0, 0))
    assert np.max(np.abs(Mx)) > 1e4


@pytest.mark.parametrize("kwargs, match", [
    (dict(axes="xw"), "axes must be"),
    (dict(axes="xyz"), "at most 2"),
    (dict(axes="xx"), "distinct"),
    (dict(), "axes must be given"),
    (dict(axes="xy", frame="world"), "frame must be"),
    (dict(axes="xy", tool=(1, 0)), "tool must be"),
    (dict(axes="xy", damping=-1.0), "damping"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rne.cartesian_dynamics(rne.models.two_link(), [0.1, 0.5], [0, 0], **kwargs)


def test_singular_mass_matrix_is_a_clear_error():
    massless = rne.Model.from_mdh([rne.Link(mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.cartesian_dynamics(massless, [0.1, 0.5], [0, 0], axes="xy", tool=(0.5, 0, 0))


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_velocities_that_overflow_are_named():
    """qd of 1e160 overflows the velocity terms: a clear error naming the state and qd, no NaN, no NumPy warning."""
    puma = rne.models.puma560()
    q = np.tile([0.1, 0.5, -0.4, 0.2, 0.6, 0.1], (3, 1))
    qd = np.zeros((3, 6))
    qd[2] = 1e160
    with pytest.raises(ValueError, match=r"cartesian_dynamics: the result overflows float64 at state 2 of the batch: "
                                         r"qd has entries up to 1e\+160"):
        rne.cartesian_dynamics(puma, q, qd)
    qd[2] = 1e150                                          # large but representable: no error
    assert all(np.isfinite(x).all() for x in rne.cartesian_dynamics(puma, q, qd))


def test_tools_by_name_in_rnea_simulate_and_cartesian_dynamics():
    """tool= takes a frame name wherever a tool is taken; the name means the frame's pose in the last link."""
    from rne.models import robots

    if "panda" not in robots.available():
        pytest.skip("example-robot-data's panda is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        panda = rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])
    rng = np.random.default_rng(7)
    q, qd, qdd = rng.uniform(-1, 1, (3, panda.n))
    f = rng.normal(size=6)
    pose = np.linalg.inv(rne.fkine(panda, q)) @ rne.fkine(panda, q, link="panda_hand_tcp")   # in the last link
    np.testing.assert_allclose(rne.rnea(panda, q, qd, qdd, f_tool=f, tool="panda_hand_tcp"),
                               rne.rnea(panda, q, qd, qdd, f_tool=f, tool=pose), rtol=1e-12, atol=1e-12)
    a = rne.simulate(panda, q, qd, 0.01, dt=0.005, f_tool=f, tool="panda_hand_tcp")
    b = rne.simulate(panda, q, qd, 0.01, dt=0.005, f_tool=f, tool=pose)
    np.testing.assert_allclose(a.q, b.q, rtol=1e-12, atol=1e-12)
    by_name = rne.cartesian_dynamics(panda, q, qd, tool="panda_hand_tcp")
    by_link = rne.cartesian_dynamics(panda, q, qd, link="panda_hand_tcp")
    for x, y in zip(by_name, by_link):
        np.testing.assert_array_equal(x, y)
    full = rne.models.load("panda")                      # fingers free: the hand is not the last body
    with pytest.raises(ValueError, match="tool: frame 'panda_hand_tcp' is on body 6, not on the last link"):
        rne.rnea(full, np.zeros(full.n), np.zeros(full.n), np.zeros(full.n), f_tool=f, tool="panda_hand_tcp")
