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
        fdt = (rne.jacobian(m, q + h * qd, link=link, frame="tool")
               - rne.jacobian(m, q - h * qd, link=link, frame="tool")) / (2 * h)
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


# ---------------------------------------------------------------- kernels of fkine and jacobian

from rne.codegen import cache, policy  # noqa: E402
from rne.codegen.kernels import LOOP  # noqa: E402


def random_pose(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Q * np.sign(np.linalg.det(Q)), rng.normal(size=3)
    return T


def kinematic_models(rng):
    tree = rne.Model.from_mdh(random_links(rng, 6)).replace(
        parent=np.array([-1, 0, 1, 1, 0, 4]), frames={"tip": (3, random_pose(rng)), "mark": (-1, random_pose(rng))})
    return [rne.Model.from_dh(random_links(rng, 5)), rne.Model.from_mdh(random_links(rng, 4)), tree,
            rne.models.puma560(), rne.models.craig3()]


def close(a, b, tol=1e-13):
    return np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b)))


def test_kinematic_kernels_equal_the_reference_path(rng):
    """The kinds fkine and jacobian traced and emitted (frame, tool and axes folded in), against the
    same algorithm on NumPy rows: every link frame, named frames, tools, the axes of the rows, batches."""
    for m in kinematic_models(rng):
        links = [None, *range(m.n + 1), *m.frames]
        cases = [(link, None, "base") for link in links]
        frames = ["base", "tool", 0, m.n, *m.frames]
        for _ in range(6):
            cases.append((links[rng.integers(len(links))],
                          [None, rng.normal(size=3), random_pose(rng)][rng.integers(3)],
                          frames[rng.integers(len(frames))]))
        for link, tool, frame in cases:
            for shape in ((), (2, 3), (LOOP + 5,)):
                q = rng.normal(size=shape + (m.n,))
                ref, fast = (rne.fkine(m, q, link, tool, kernel=k) for k in (False, True))
                assert fast.shape == ref.shape == shape + (4, 4) and close(fast, ref), (m.name, link, tool)
                ref, fast = (rne.jacobian(m, q, link, frame, tool, kernel=k) for k in (False, True))
                assert fast.shape == ref.shape == shape + (6, m.n) and close(fast, ref), (m.name, link, tool, frame)


def test_one_state_fast_path_and_float32(rng):
    m = rne.models.puma560()
    q = rng.normal(size=6)
    for link, frame in ((None, "base"), (3, "tool"), (6, 2)):
        ref_T, ref_J = rne.fkine(m, q, link, kernel=False), rne.jacobian(m, q, link, frame, kernel=False)
        for _ in range(policy.WARMUP + 1):                       # the kernel comes at the WARMUP-th call
            T, J = rne.fkine(m, q, link), rne.jacobian(m, q, link, frame)
            assert close(T, ref_T) and close(J, ref_J)
        assert ("jacobian", type(link), link, type(frame), frame) in cache.of(m).calls
        T32 = rne.fkine(m, q.astype(np.float32), link)
        assert T32.dtype == np.float32 and np.max(np.abs(T32 - ref_T)) < 1e-5
    # a cached link does not let its look-alikes through
    rne.fkine(m, q, 1), rne.fkine(m, q, 1)
    for bad in (True, 1.0):
        with pytest.raises(TypeError, match="link"):
            rne.fkine(m, q, bad)
    with pytest.raises(TypeError, match="link"):
        rne.jacobian(m, q, [1])


def test_kernels_of_new_frames_and_tools_are_generated_only_where_they_pay(rng, monkeypatch):
    m = rne.Model.from_dh(random_links(rng, 4))
    store, q = cache.of(m), rng.normal(size=4)
    for _ in range(policy.WARMUP - 1):                           # one-off calls: the reference path
        rne.jacobian(m, q, link=2)
    assert not store.variants("jacobian")
    rne.jacobian(m, q, link=2)
    assert len(store.variants("jacobian")) == 1
    monkeypatch.setattr(policy, "MAX_VARIANTS", 2)
    tools = [rng.normal(size=3) for _ in range(4)]
    for tool in tools:                                           # a tool that changes: at most MAX_VARIANTS kernels
        for _ in range(policy.WARMUP + 1):
            J = rne.jacobian(m, q, tool=tool)
        assert close(J, rne.jacobian(m, q, tool=tool, kernel=False))
    assert len(store.variants("jacobian")) == 2


def test_kinematic_kernels_agree_with_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from pinocchio_ref import frame_id, pin_q
    from rne.models import robots
    from rne.urdf import to_pinocchio

    if "panda" not in robots.available():
        pytest.skip("example-robot-data is not installed")
    model = rne.models.load("panda")
    pm = pin.buildModelFromUrdf(str(robots.urdf_path("panda")))
    d = pm.createData()
    q = np.random.default_rng(3).uniform(-2, 2, model.n)
    pin.framesForwardKinematics(pm, d, pin_q(pm, q))
    pin.computeJointJacobians(pm, d, pin_q(pm, q))
    for name in ("panda_hand_tcp", "panda_link7", "panda_leftfinger"):
        fid = frame_id(pm, name)
        for kernel in (True, False):
            assert close(rne.fkine(model, q, name, kernel=kernel), d.oMf[fid].homogeneous, 1e-14)
            assert close(rne.jacobian(model, q, name, kernel=kernel),
                         pin.getFrameJacobian(pm, d, fid, pin.LOCAL_WORLD_ALIGNED), 1e-14)
            assert close(rne.jacobian(model, q, name, frame="tool", kernel=kernel),
                         pin.getFrameJacobian(pm, d, fid, pin.LOCAL), 1e-14)
    # rne's own Pinocchio model of a DH arm: every link frame through the kernels
    puma = rne.models.puma560()
    pp = to_pinocchio(puma)
    dp = pp.createData()
    q = np.random.default_rng(4).normal(size=6)
    pin.forwardKinematics(pp, dp, q)
    pin.computeJointJacobians(pp, dp, q)
    for i in range(1, 7):
        joint = rne.fkine(puma, q, i, kernel=True) @ np.linalg.inv(puma.frame[i - 1])
        assert close(joint, dp.oMi[i].homogeneous, 1e-14)
        J = rne.jacobian(puma, q, i, kernel=True, tool=np.linalg.inv(puma.frame[i - 1])[:3, 3])
        assert close(J, pin.getJointJacobian(pp, dp, i, pin.LOCAL_WORLD_ALIGNED), 1e-14)


def test_default_link_is_the_last_joints_link_and_tool_frames_are_named():
    """A URDF robot's default link is its last joint's link (the API's "last link"); its hand and
    tool frames are reached by name."""
    pytest.importorskip("pinocchio")
    panda = rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])
    q = np.linspace(-1, 1, 7)
    np.testing.assert_array_equal(rne.fkine(panda, q), rne.fkine(panda, q, "panda_link7"))
    assert "panda_hand_tcp" in panda.frames
    assert not np.allclose(rne.fkine(panda, q, "panda_hand_tcp"), rne.fkine(panda, q))
    assert "panda_hand_tcp" in rne.fkine.__doc__


def test_tool_frame_rows_are_in_the_tool_poses_axes(rng):
    """jacobian(frame='tool', tool=pose): the rows of the base-frame Jacobian of the tool point,
    written in the axes of the tool pose (not those of the link frame)."""
    m = rne.Model.from_dh(random_links(rng, 5))
    q, pose = rng.normal(size=5), random_pose(rng)
    R = rne.fkine(m, q, 4, tool=pose)[:3, :3]
    J = rne.jacobian(m, q, 4, tool=pose)
    for kernel in (False, True):
        Jt = rne.jacobian(m, q, 4, frame="tool", tool=pose, kernel=kernel)
        np.testing.assert_allclose(Jt, np.r_[R.T @ J[:3], R.T @ J[3:]], atol=1e-13)
    assert "axes of the ``tool`` pose" in rne.jacobian.__doc__
