"""Model transformations (rne.transform): payloads, mounting poses, parameter vectors."""

import numpy as np
import pytest

import rne
from conftest import random_inertia, random_links, rel_err


def rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)]["xyz".index(axis)]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def pose(R, p=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


# ---------------------------------------------------------------------------- payloads
def test_payload_adds_its_weight_through_the_jacobian(rng):
    """g(q) grows by -J(com)^T [m g; 0]; M by the payload's spatial inertia seen through J."""
    for m in (rne.models.puma560(), rne.Model.from_dh(random_links(rng, 5), gravity=rng.normal(size=3))):
        for link in (None, 3, m.link_names[1]):
            mass, com, I = 2.5, rng.normal(size=3) * 0.1, random_inertia(rng, 0.01)
            loaded = m.with_payload(mass, com=com, inertia=I, link=link)
            assert loaded.mass.sum() == pytest.approx(m.mass.sum() + mass)
            q = rng.normal(size=(4, m.n))
            J = rne.jacobian(m, q, link=link, tool=com)
            weight = np.concatenate([mass * m.gravity, np.zeros(3)])
            dg = rne.gravity_torques(loaded, q) - rne.gravity_torques(m, q)
            assert rel_err(dg, -np.einsum("...ji,j->...i", J, weight)) < 1e-12
            R = rne.fkine(m, q, link=link)[..., :3, :3]
            Iw = R @ I @ np.swapaxes(R, -1, -2)
            Jv, Jw = J[..., :3, :], J[..., 3:, :]
            dM = mass * np.swapaxes(Jv, -1, -2) @ Jv + np.swapaxes(Jw, -1, -2) @ Iw @ Jw
            assert rel_err(rne.mass_matrix(loaded, q) - rne.mass_matrix(m, q), dM) < 1e-11


def test_payload_adds_never_replaces():
    m = rne.models.puma560()
    assert np.array_equal(m.with_payload(0.0).mass, m.mass)
    twice = m.with_payload(1.0, com=(0, 0, 0.1)).with_payload(1.0, com=(0, 0, 0.1))
    once = m.with_payload(2.0, com=(0, 0, 0.1))
    q = rne.models.puma560.qn
    np.testing.assert_allclose(rne.gravity_torques(twice, q), rne.gravity_torques(once, q), rtol=1e-13, atol=1e-13)
    assert twice.mass[-1] == pytest.approx(m.mass[-1] + 2.0)


@pytest.mark.parametrize("kw, error, match", [
    (dict(mass=-1.0), ValueError, "mass must be finite and >= 0"),
    (dict(mass=np.nan), ValueError, "mass must be finite"),
    (dict(mass="1"), TypeError, "mass must be a real number"),
    (dict(mass=1.0, com=(0, 0)), ValueError, r"com must have shape \(3,\)"),
    (dict(mass=1.0, inertia=-np.eye(3)), ValueError, "payload inertia is not positive"),
    (dict(mass=1.0, link=0), ValueError, "base frame"),
    (dict(mass=1.0, link="nowhere"), ValueError, "not in this model"),
])
def test_bad_payloads(kw, error, match):
    with pytest.raises(error, match=match):
        rne.models.puma560().with_payload(**kw)


# ---------------------------------------------------------------------------- mounting
def test_ceiling_mounted_puma():
    """Upside down 3 m up: world poses and Jacobians, gravity as in the base frame turned over, Pinocchio."""
    m = rne.models.puma560()
    T = pose(np.diag([1.0, -1.0, -1.0]), (0.5, 0.2, 3.0))
    up = m.mounted(T)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.normal(size=(3, 8, 6))
    np.testing.assert_allclose(rne.fkine(up, q), T @ rne.fkine(m, q), atol=1e-14)
    np.testing.assert_allclose(rne.fkine(up, q, link="mount"), np.broadcast_to(T, (8, 4, 4)), atol=0)
    R6 = np.kron(np.eye(2), T[:3, :3])
    np.testing.assert_allclose(rne.jacobian(up, q), R6 @ rne.jacobian(m, q), atol=1e-14)
    np.testing.assert_allclose(rne.jacobian(up, q, frame="tool"), rne.jacobian(m, q, frame="tool"), atol=1e-14)
    # the dynamics are those of the arm in its own base frame with gravity R^T g: here g along +z0
    flipped = m.replace(gravity=T[:3, :3].T @ np.array([0.0, 0.0, -9.81]))
    np.testing.assert_allclose(flipped.gravity, [0, 0, 9.81], atol=1e-15)
    for fn in (lambda a: rne.rnea(a, q, qd, qdd), lambda a: rne.gravity_torques(a, q),
               lambda a: rne.mass_matrix(a, q), lambda a: rne.forward_dynamics(a, q, qd, qdd)):
        assert rel_err(fn(up), fn(flipped)) < 1e-12
    g_up = rne.gravity_torques(up, rne.models.puma560.qn)
    g_down = rne.gravity_torques(m, rne.models.puma560.qn)
    np.testing.assert_allclose(g_up, -g_down, rtol=1e-12, atol=1e-12)       # gravity reversed in the arm's frame


def test_mounted_agrees_with_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from rne.urdf import to_pinocchio

    m = rne.models.puma560()
    up = m.mounted(pose(rot("x", 2.0) @ rot("z", 0.3), (1.0, -2.0, 0.5)), gravity=(0.0, 0.0, -9.81))
    pm = to_pinocchio(up)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, qd, qdd = rng.normal(size=(3, 6))
        d = pm.createData()
        ref = pin.rnea(pm, d, q, qd, qdd) + rne.friction_torques(up, qd)
        assert rel_err(rne.rnea(up, q, qd, qdd), ref) < 1e-12
        pin.forwardKinematics(pm, d, q)
        np.testing.assert_allclose(rne.fkine(up, q, link=6)[:3, 3],
                                   d.oMi[6].act(np.asarray(m.frame[5][:3, 3])), atol=1e-13)


def test_rotated_base_makes_prismatic_joints_horizontal():
    """A PP gantry sliding along z0 and x0, mounted with its y0 axis up: neither slide carries any weight.

    Gravity in the arm's own base frame is R^T g (here along -y0).  Rotating it the other way, R g
    (what Corke's toolbox does under a rotated base), points it along -x0 and loads the x0 slide with
    the weight it carries: a wrong result a mounted model cannot give.
    """
    gantry = rne.Model.from_mdh([rne.Link(theta=np.pi / 2, joint="P", mass=4.0, com=(0.1, 0.0, 0.2)),   # along z0
                                 rne.Link(alpha=np.pi / 2, a=0.3, joint="P", mass=2.0, com=(0.0, 0.05, 0.1))])
    rng = np.random.default_rng(5)
    axes = np.array([rne.fkine(gantry, np.zeros(2), link=k + 1)[:3, 2] for k in range(2)])
    np.testing.assert_allclose(axes, [[0, 0, 1], [1, 0, 0]], atol=1e-15)             # z0 and x0
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])   # x0 -> y, y0 -> z (up), z0 -> x
    g = np.array([0.0, 0.0, -9.81])
    q = rng.normal(size=(5, 2))
    np.testing.assert_allclose(rne.gravity_torques(gantry, q)[:, 0], 6.0 * 9.81, rtol=1e-14)  # upright: z0 loaded
    wall = gantry.mounted(pose(R, (0.0, 0.0, 1.0)), gravity=g)
    world_axes = np.array([rne.fkine(wall, q[0], link=k + 1)[:3, 2] for k in range(2)])
    np.testing.assert_allclose(world_axes[:, 2], 0.0, atol=1e-15)                      # both slides horizontal
    np.testing.assert_allclose(rne.gravity_torques(wall, q), 0.0, atol=1e-13)
    np.testing.assert_allclose(rne.gravity_torques(gantry.replace(gravity=R.T @ g), q), 0.0, atol=1e-13)
    wrong = rne.gravity_torques(gantry.replace(gravity=R @ g), q)                      # gravity turned the wrong way
    np.testing.assert_allclose(wrong[:, 1], 2.0 * 9.81, rtol=1e-14)


def test_mounting_composes_and_moves_base_frames(rng):
    m = rne.models.puma560()
    T1, T2 = pose(rot("y", 0.4), (1, 2, 3)), pose(rot("x", -1.1) @ rot("z", 2.0), (-1, 0, 0.5))
    a, b = m.mounted(T1).mounted(T2), m.mounted(T2 @ T1)
    q = rng.normal(size=(3, 6))
    np.testing.assert_allclose(rne.fkine(a, q), rne.fkine(b, q), atol=1e-13)
    np.testing.assert_allclose(rne.rnea(a, q, q, q), rne.rnea(b, q, q, q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.frames["mount"][1], T2 @ T1, atol=1e-15)


@pytest.mark.parametrize("T, match", [
    (np.eye(3), r"T must have shape \(4, 4\)"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "not a proper rotation"),
    (np.diag([2.0, 1.0, 1.0, 1.0]), "not a proper rotation"),
    (np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]), "last row"),
    (np.full((4, 4), np.nan), "NaN"),
])
def test_bad_mounts(T, match):
    with pytest.raises(ValueError, match=match):
        rne.models.puma560().mounted(T)
    with pytest.raises(ValueError, match=r"gravity must have shape \(3,\)"):
        rne.models.puma560().mounted(np.eye(4), gravity=(0, 9.81))


# ---------------------------------------------------------------------------- parameter vectors
def test_with_parameters_inverts_parameters(rng):
    for m in (rne.models.puma560(), rne.Model.from_dh(random_links(rng, 4, friction=True))):
        pi = rne.parameters(m)
        again = m.with_parameters(pi)
        np.testing.assert_allclose(rne.parameters(again), pi, rtol=1e-13, atol=1e-15)
        q, qd, qdd = rng.normal(size=(3, 5, m.n))
        assert rel_err(rne.rnea(again, q, qd, qdd), rne.rnea(m, q, qd, qdd)) < 1e-13
        # another physical parameter set: rnea of the new model is the regressor times it
        other = rne.parameters(rne.Model.from_dh(random_links(rng, m.n, friction=True)).replace(
            placement=m.placement, frame=m.frame, prismatic=m.prismatic, gear_ratio=m.gear_ratio))
        new = m.with_parameters(other)
        assert rel_err(rne.rnea(new, q, qd, qdd), rne.regressor(m, q, qd, qdd) @ other) < 1e-12


def test_bad_parameter_vectors():
    m = rne.models.craig3()
    pi = rne.parameters(m)
    with pytest.raises(ValueError, match=r"pi must have shape \(42,\)"):
        m.with_parameters(pi[:-1])
    bad = pi.copy()
    bad[0] = -1.0
    with pytest.raises(ValueError, match="body 1 has a negative mass"):
        m.with_parameters(bad)
    bad = pi.copy()
    bad[10], bad[11] = 0.0, 1.0
    with pytest.raises(ValueError, match="body 2 has a first moment"):
        m.with_parameters(bad)
    bad = pi.copy()
    bad[31] = -0.5                                           # viscous of joint 1
    with pytest.raises(ValueError, match="viscous"):
        m.with_parameters(bad)
    bad = pi.copy()
    bad[29] = -3.0                                            # Izz3 below what the mass allows: not physical
    with pytest.raises(ValueError, match="inertia"):
        m.with_parameters(bad)
