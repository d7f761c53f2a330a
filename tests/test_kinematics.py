import numpy as np
import pytest

import rne
from conftest import dh_transform, joint_value, mdh_transform, random_links


def chain(links, q, transform, order):
    T = np.eye(4)
    out = [T]
    for link, qi in zip(links, q):
        d, theta = joint_value(link, qi)
        values = dict(d=d, theta=theta, a=link.a, alpha=link.alpha)
        T = T @ transform(*(values[k] for k in order))
        out.append(T)
    return out


@pytest.mark.parametrize("convention", ["dh", "mdh"])
def test_fkine_is_the_product_of_link_transforms(rng, convention):
    links = random_links(rng, 5)
    q = rng.normal(size=5)
    if convention == "dh":
        m, frames = rne.Model.from_dh(links), chain(links, q, dh_transform, ("d", "theta", "a", "alpha"))
    else:
        m, frames = rne.Model.from_mdh(links), chain(links, q, mdh_transform, ("alpha", "a", "d", "theta"))
    for i in range(6):
        np.testing.assert_allclose(rne.fkine(m, q, link=i), frames[i], atol=1e-14)
    np.testing.assert_allclose(rne.fkine(m, q), frames[-1], atol=1e-14)


def test_jacobian_matches_finite_differences(rng):
    m = rne.Model.from_dh(random_links(rng, 6))
    q = rng.normal(size=6)
    h = 1e-6
    for link in (3, 6):
        J = rne.jacobian(m, q, link=link)
        T = rne.fkine(m, q, link=link)
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            Tp, Tm = rne.fkine(m, q + e, link=link), rne.fkine(m, q - e, link=link)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            np.testing.assert_allclose(J[:, j], np.r_[v, w], atol=1e-8)
        Jt = rne.jacobian(m, q, link=link, frame="tool")
        R = T[:3, :3]
        np.testing.assert_allclose(Jt, np.r_[R.T @ J[:3], R.T @ J[3:]], atol=1e-14)


def test_base_frame_and_unmoved_columns():
    m = rne.models.puma560()
    q = np.radians([0, 45, -180, 0, 45, 0])
    np.testing.assert_array_equal(rne.fkine(m, q, link=0), np.eye(4))
    J = rne.jacobian(m, q, link=2)
    assert not J[:, 2:].any()


def test_planar_2r_jacobian_closed_form():
    m = rne.models.two_link(l1=0.7, l2=0.4)
    q = np.array([0.3, 0.9])
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    J = rne.jacobian(m, q, link=2)  # origin of frame {2}: the elbow, l1 from the base
    np.testing.assert_allclose(J[:2], [[-0.7 * s1, 0], [0.7 * c1, 0]], atol=1e-15)
    np.testing.assert_allclose(J[5], [1, 1])


def test_bad_link_and_frame():
    m = rne.models.craig3()
    with pytest.raises(ValueError, match="0..3"):
        rne.fkine(m, [0, 0, 0], link=4)
    with pytest.raises(ValueError, match="not in this model"):
        rne.fkine(m, [0, 0, 0], link="hand")
    with pytest.raises(ValueError, match="frame"):
        rne.jacobian(m, [0, 0, 0], frame="world")
    with pytest.raises(TypeError, match="link"):
        rne.jacobian(m, [0, 0, 0], link=1.5)


def test_link_kinematics_one_link_arm_craig_6_12():
    """theta(t) = b t + c t^2: wd = 2c about Z1; the centre of mass at r along X1
    accelerates by (-thetadot^2 r, 2 c r, 0) in frame {1}."""
    r, bb, c, t = 0.4, 0.7, 0.3, 1.5
    m = rne.Model.from_mdh([rne.Link(mass=1.0, com=(r, 0, 0))])
    q, qd, qdd = [bb * t + c * t**2], [bb + 2 * c * t], [2 * c]
    w, wd, v, vd = rne.link_kinematics(m, q, qd, qdd, point="com")
    np.testing.assert_allclose(w, [0, 0, qd[0]])
    np.testing.assert_allclose(wd, [0, 0, 2 * c])
    np.testing.assert_allclose(v, [0, r * qd[0], 0], atol=1e-15)
    np.testing.assert_allclose(vd, [-qd[0] ** 2 * r, 2 * c * r, 0], atol=1e-15)


def test_link_kinematics_matches_jacobians(rng):
    m = rne.Model.from_dh(random_links(rng, 5))
    q, qd, qdd = rng.normal(size=(3, 5))
    for link in (2, 5):
        w, wd, v, vd = rne.link_kinematics(m, q, qd, qdd, link=link)
        J, Jd = rne.jacobian(m, q, link=link), rne.jacobian_dot(m, q, qd, link=link)
        R = rne.fkine(m, q, link=link)[:3, :3]
        a = J @ qdd + Jd @ qd  # base-frame accelerations of the origin
        np.testing.assert_allclose(R @ w, J[3:] @ qd, atol=1e-12)
        np.testing.assert_allclose(R @ vd, a[:3], atol=1e-12)
        np.testing.assert_allclose(R @ wd, a[3:], atol=1e-12)
        # Jdot is the derivative of J along the motion
        h = 1e-6
        fd = (rne.jacobian(m, q + h * qd, link=link) - rne.jacobian(m, q - h * qd, link=link)) / (2 * h)
        np.testing.assert_allclose(Jd, fd, atol=1e-8)
        fdt = (rne.jacobian(m, q + h * qd, link=link, frame="tool") - rne.jacobian(m, q - h * qd, link=link, frame="tool")) / (2 * h)
        np.testing.assert_allclose(rne.jacobian_dot(m, q, qd, link=link, frame="tool"), fdt, atol=1e-8)


def test_tool_point():
    m = rne.models.two_link(0.7, 0.4)
    q = np.array([0.3, 0.4])
    T = rne.fkine(m, q, tool=(0.4, 0, 0))
    np.testing.assert_allclose(T[:2, 3], [0.7 * np.cos(0.3) + 0.4 * np.cos(0.7), 0.7 * np.sin(0.3) + 0.4 * np.sin(0.7)])
    J = rne.jacobian(m, q, tool=(0.4, 0, 0))
    np.testing.assert_allclose(J[:2], [[-0.7 * np.sin(0.3) - 0.4 * np.sin(0.7), -0.4 * np.sin(0.7)],
                                       [0.7 * np.cos(0.3) + 0.4 * np.cos(0.7), 0.4 * np.cos(0.7)]], atol=1e-15)
    with pytest.raises(ValueError, match="tool"):
        rne.fkine(m, q, tool=(1, 2))
