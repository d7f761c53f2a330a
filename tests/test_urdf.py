"""URDF import, example-robot-data robots, trees and reduced models vs Pinocchio."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import rne  # noqa: E402
from rne.models import robots  # noqa: E402
from rne.urdf import axis_rotation, check_physical  # noqa: E402

try:
    from pinocchio_ref import frame_id, frame_jacobian, pin_q, reference, rel
except ImportError:  # tests/ imported as a package
    from tests.pinocchio_ref import frame_id, frame_jacobian, pin_q, reference, rel

TOL = 1e-12

needs_data = pytest.mark.skipif(not robots.available(), reason="example-robot-data is not installed")

# single arms, a two-arm robot, humanoid trees, continuous and prismatic joints
ROBOTS = {
    "ur5": 6,  # single arm
    "panda": 9,  # arm + two prismatic fingers (one along -y: unaligned)
    "kinova": 6,  # continuous joints
    "xarm7": 7,
    "z1": 7,
    "so100": 6,
    "talos_arm": 7,
    "baxter": 19,  # two arms + head, prismatic grippers
    "talos": 32,  # humanoid tree
    "talos_full": 44,  # humanoid tree with hands
    "human": 36,  # humanoid, unaligned revolute joints
    "icub": 32,  # humanoid, unaligned axes, non-physical inertias kept with a warning
    "tiago": 48,  # prismatic torso, continuous wheels, hand
    "pr2": 30,  # prismatic torso, continuous RUBX, unaligned
    "double_pendulum_continuous": 2,
    "allegro_right_hand": 16,  # tree of fingers, tiny masses
    "anymal_kinova": 18,  # quadruped (fixed base) + arm
    "centauro": 39,
}


def _load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.models.load(name), pin.buildModelFromUrdf(str(robots.urdf_path(name)))


def _state(model, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.clip(model.qlim[:, 0], -2, 2), np.clip(model.qlim[:, 1], -2, 2)
    q = lo + (hi - lo) * rng.random(model.n)
    return q, rng.uniform(-2, 2, model.n), rng.uniform(-3, 3, model.n), rng.uniform(-5, 5, model.n)


JOINT_FRAMES = (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)


def _pin_frame(pm, name):
    """Id of the Pinocchio frame that rne's ``model.frames[name]`` is: a link or operational frame before a joint's."""
    return min((f.type in JOINT_FRAMES, k) for k, f in enumerate(pm.frames) if f.name == name)[1]


def compare(model, pm, seed=0):
    """Worst relative error per quantity against Pinocchio at one random state.

    Every quantity must agree to `TOL` except ``fd``: ``M`` and ``h`` agree to
    round-off entry by entry, but solving ``M qdd = tau - h`` amplifies that by
    up to ``cond(M)`` in any method (Cholesky here, ABA in Pinocchio), so ``fd``
    is held to ``max(TOL, 10 cond(M) eps)``.  Only the iCub (cond ~1e7) needs
    more than `TOL`; see `test_forward_dynamics_accuracy_ill_conditioned`.
    """
    q, qd, qdd, tau = _state(model, seed)
    ref = reference(pm, q, qd, qdd, tau)
    kin, pot = rne.energy(model, q, qd)
    err = {
        "rnea": rel(rne.rnea(model, q, qd, qdd), ref["rnea"]),
        "M": rel(rne.mass_matrix(model, q), ref["M"]),
        "g": rel(rne.gravity_torques(model, q), ref["g"]),
        "bias": rel(rne.bias_torques(model, q, qd), ref["bias"]),
        "fd": rel(rne.forward_dynamics(model, q, qd, tau), ref["fd"]),
        "energy": rel(np.array([kin, pot]), np.array([ref["kinetic"], ref["potential"]])),
        "fkine": 0.0,
        "J": 0.0,
    }
    T = [rne.fkine(model, q, i + 1) for i in range(model.n)]
    for i in range(model.n):
        err["fkine"] = max(err["fkine"], rel(T[i], ref["oMi"][i]))
        err["J"] = max(err["J"], rel(rne.jacobian(model, q, i + 1), ref["J"][i]),
                       rel(rne.jacobian(model, q, i + 1, frame="tool"), ref["J_local"][i]))
    d = ref["data"]
    for name in list(model.frames)[:40]:
        fid = _pin_frame(pm, name)
        err["fkine"] = max(err["fkine"], rel(rne.fkine(model, q, name), d.oMf[fid].homogeneous))
        err["J"] = max(err["J"], rel(rne.jacobian(model, q, name), frame_jacobian(pm, d, fid)))
    return err


def assert_agree(err, model, seed):
    q = _state(model, seed)[0]
    fd_tol = max(TOL, 10 * np.finfo(float).eps * np.linalg.cond(rne.mass_matrix(model, q)))
    assert err["fd"] < fd_tol, err
    assert max(v for k, v in err.items() if k != "fd") < TOL, err


@needs_data
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_robot_agrees_with_pinocchio(name):
    model, pm = _load(name)
    assert model.n == ROBOTS[name] == pm.nv
    assert model.joint_names == tuple(pm.names[1:])
    for seed in (0, 1):
        assert_agree(compare(model, pm, seed), model, seed)


@needs_data
@pytest.mark.parametrize("name", ["icub", "icub_reduced"])
def test_to_pinocchio_on_icub(name):
    """iCub's parsed inertias hold round-off below zero (-5.4e-20 kg m^2) that pin.Inertia refuses as given."""
    model, _ = _load(name)
    pm = rne.urdf.to_pinocchio(model)
    rng = np.random.default_rng(8)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1, 1, (3, model.n))
        tau = pin.rnea(pm, pm.createData(), q, qd, qdd) + rne.friction_torques(model, qd)
        assert rel(rne.rnea(model, q, qd, qdd), tau) < TOL


@needs_data
def test_forward_dynamics_accuracy_ill_conditioned():
    """On the iCub (cond(M) ~ 5e7) rne and Pinocchio differ by ~1e-10 in qdd; against
    a long-double evaluation of the same equations rne is the more accurate."""
    from rne.engine import reference as rne_reference

    L = np.longdouble
    if np.finfo(L).eps >= np.finfo(float).eps:
        pytest.skip("no extended precision on this platform")
    model, pm = _load("icub")
    q, qd, _, tau = _state(model, 0)
    c, n = model.constants, model.n
    M = rne_reference("mass", c, None, [q.astype(L)[:, None]], L).reshape(n, n)
    b = tau - rne_reference("bias", c, None, [q.astype(L)[:, None], qd.astype(L)[:, None]], L)[:, 0]
    x = np.linalg.solve(M.astype(float), b.astype(float))
    for _ in range(5):  # iterative refinement with long-double residuals
        x = x + np.linalg.solve(M.astype(float), (b - M @ x.astype(L)).astype(float))
    ours = rel(rne.forward_dynamics(model, q, qd, tau), x)
    theirs = rel(reference(pm, q, qd, 0 * q, tau)["fd"], x)
    assert ours < 1e-10 and ours <= theirs


@needs_data
def test_link_names_and_frames():
    model, pm = _load("panda")
    assert model.link_names[:7] == tuple(f"panda_link{i}" for i in range(1, 8))
    assert model.link_names[7:] == ("panda_leftfinger", "panda_rightfinger")
    assert {"panda_link0", "panda_link8", "panda_hand", "panda_hand_tcp"} <= set(model.frames)
    assert model.frames["panda_link0"][0] == -1  # the base link
    q = _state(model, 3)[0]
    np.testing.assert_allclose(rne.fkine(model, q, "panda_link0"), np.eye(4))
    np.testing.assert_array_equal(rne.jacobian(model, q, "panda_link0"), 0)
    joint7 = rne.fkine(model, q, "panda_link7") @ np.linalg.inv(model.frame[6])
    np.testing.assert_allclose(rne.fkine(model, q, "panda_hand_tcp"), joint7 @ model.frames["panda_hand_tcp"][1])
    with pytest.raises(ValueError, match="nope"):
        rne.fkine(model, q, "nope")


@needs_data
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_joint_frames_by_name(name):
    """Pinocchio's JOINT and FIXED_JOINT frames by name (``panda_joint7``, ``world_joint``): data.oMf and
    getFrameJacobian (world-aligned and local axes) to 1e-12, and the same names in with_payload and jit."""
    model, pm = _load(name)
    joints = [(k, f.name) for k, f in enumerate(pm.frames) if f.type in JOINT_FRAMES]
    assert {"universe", *pm.names[1:]} <= {f for _, f in joints} <= set(model.frames)
    assert len(joints) >= (13 if name == "panda" else 11)
    d = pm.createData()
    for seed in (6, 7):
        q = _state(model, seed)[0]
        pin.framesForwardKinematics(pm, d, pin_q(pm, q))
        pin.computeJointJacobians(pm, d, pin_q(pm, q))
        for k, frame in joints:
            assert rel(rne.fkine(model, q, frame), d.oMf[k].homogeneous) < TOL, frame
            assert rel(rne.jacobian(model, q, frame), frame_jacobian(pm, d, k)) < TOL, frame
            assert rel(rne.jacobian(model, q, frame, frame="tool"), pin.getFrameJacobian(pm, d, k, pin.LOCAL)) < TOL
    # with_payload resolves the same names: a payload on a joint frame is the one on its child link
    joint, link = ("panda_hand_joint", "panda_hand") if name == "panda" else ("wrist_3_joint", "wrist_3_link")
    on_joint, on_link = model.with_payload(1.5, (0, 0.02, 0.1), link=joint), model.with_payload(1.5, (0, 0.02, 0.1),
                                                                                                   link=link)
    assert rel(rne.gravity_torques(on_joint, q), rne.gravity_torques(on_link, q)) < TOL
    assert rel(rne.gravity_torques(on_joint, q) - rne.gravity_torques(model, q),
               -rne.jacobian(model, q, joint, tool=(0, 0.02, 0.1))[:3].T @ (1.5 * model.gravity)) < TOL
    from rne.codegen import cache

    if cache.TIER and name == "panda":      # the compiled kernels take the names too
        k = rne.jit(model, link="panda_joint7", kinds=["fkine"])
        T = np.empty((4, 4))
        assert k.fkine(q, T)
        assert rel(T, d.oMf[pm.getFrameId("panda_joint7", pin.FrameType.JOINT)].homogeneous) < TOL


def _rnea_recipe():
    """The Pinocchio conversion in `rne.rnea`'s docstring, as written there."""
    import textwrap

    doc = rne.rnea.__doc__
    start = doc.index("::\n", doc.index("pin.aba(pm,")) + 3
    end = doc.index("\n\n    and ``f_tool``", start)
    return textwrap.dedent(doc[start:end])


def _run_rnea_recipe(arm, pm, rng):
    """The recipe at a random state: Pinocchio's ``tau`` against rne's, and rne's torques for Pinocchio's ``qdd``.

    ``aba``'s accelerations are checked through the torques they give (the
    backward error): on a light arm pushed by 10 N wrenches, ``qdd`` is a
    small difference of large torques, and any two solvers differ there by
    far more than 1e-12 while both reproduce ``tau`` to round-off.
    """
    q, qd, qdd = rng.uniform(-1, 1, (3, arm.n))
    f_ext = 10 * rng.normal(size=(arm.n, 6))
    space = dict(rne=rne, np=np, arm=arm, pm=pm, q=q, qd=qd, qdd=qdd, f_ext=f_ext)
    exec(_rnea_recipe(), space)
    tau = rne.rnea(arm, q, qd, qdd, f_ext=f_ext)
    return rel(space["tau"], tau), rel(rne.rnea(arm, q, qd, space["qdd_pin"], f_ext=f_ext), tau)


def test_rnea_docstring_pinocchio_recipe(rng):
    """The docstring's conversion of f_ext to Pinocchio's fext, run as written: rnea and aba agree."""
    assert "data = pm.createData()" in _rnea_recipe() and "pin.aba(" in _rnea_recipe()
    puma = rne.models.puma560().replace(viscous=0.2, coulomb=[[0.4, 0.3]] * 6)   # friction Pinocchio does not apply
    arms = [(puma, rne.urdf.to_pinocchio(puma))]
    if robots.available():
        for name in ("kinova", "panda"):                                  # continuous joints; an unaligned finger
            model, pm = _load(name)
            arms.append((model, pm))
    for arm, pm in arms:
        for _ in range(3):
            e_tau, e_aba = _run_rnea_recipe(arm, pm, rng)
            assert e_tau < TOL and e_aba < TOL, (arm.name, e_tau, e_aba)


@needs_data
def test_limits_friction_armature_from_pinocchio():
    model, pm = _load("panda")
    np.testing.assert_array_equal(model.qlim[:, 0], pm.lowerPositionLimit)
    np.testing.assert_array_equal(model.qlim[:, 1], pm.upperPositionLimit)
    np.testing.assert_array_equal(model.viscous, pm.damping)
    model, pm = _load("kinova")  # continuous joints: unlimited
    cont = [pm.joints[j].nq == 2 for j in range(1, pm.njoints)]
    assert np.all(np.isinf(model.qlim[cont])) and np.all(np.isfinite(model.qlim[~np.array(cont)]))
    pm.armature[:] = np.arange(1, 7) * 0.1
    pm.friction[:] = 0.3
    m2 = rne.Model.from_pinocchio(pm)
    np.testing.assert_array_equal(m2.armature, np.arange(1, 7) * 0.1)
    np.testing.assert_array_equal(m2.coulomb, 0.3)
    assert_agree(compare(m2, pm, 5), m2, 5)  # pinocchio's crba/aba include the armature


@needs_data
def test_batched_and_float32():
    model, pm = _load("baxter")
    rng = np.random.default_rng(7)
    q, qd, qdd = rng.uniform(-1, 1, (3, 2, 4, model.n))
    tau = rne.rnea(model, q, qd, qdd)
    M = rne.mass_matrix(model, q)
    T = rne.fkine(model, q, "left_gripper")
    J = rne.jacobian(model, q, "right_gripper")
    assert tau.shape == (2, 4, model.n) and M.shape == (2, 4, model.n, model.n)
    assert T.shape == (2, 4, 4, 4) and J.shape == (2, 4, 6, model.n)
    for a in range(2):
        for b in range(4):
            ref = reference(pm, q[a, b], qd[a, b], qdd[a, b], qdd[a, b])
            assert rel(tau[a, b], ref["rnea"]) < TOL
            assert rel(M[a, b], ref["M"]) < TOL
            fid = frame_id(pm, "left_gripper")
            assert rel(T[a, b], ref["data"].oMf[fid].homogeneous) < TOL
    qdd2 = rne.forward_dynamics(model, q, qd, tau)
    np.testing.assert_allclose(qdd2, qdd, atol=1e-9)
    t32 = rne.rnea(model, q.astype(np.float32), qd.astype(np.float32), qdd.astype(np.float32))
    assert t32.dtype == np.float32
    np.testing.assert_allclose(t32, tau, atol=1e-4 * np.max(np.abs(tau)))


@needs_data
def test_humanoid_tree_identities():
    """Tree algorithms beyond Pinocchio's: C, dM/dt - 2C, energy balance, M columns."""
    model, pm = _load("talos")
    q, qd, qdd, _ = _state(model, 11)
    C = rne.coriolis_matrix(model, q, qd)
    h = rne.bias_torques(model, q, qd) - rne.gravity_torques(model, q) - rne.friction_torques(model, qd)
    assert rel(C @ qd, h) < TOL
    Cp = pin.computeCoriolisMatrix(pm, pm.createData(), pin_q(pm, q), qd)
    assert rel(C @ qd, Cp @ qd) < TOL
    eps = 1e-6
    Mdot = (rne.mass_matrix(model, q + eps * qd) - rne.mass_matrix(model, q - eps * qd)) / (2 * eps)
    S = Mdot - 2 * C
    assert np.max(np.abs(S + S.T)) < 1e-7 * np.max(np.abs(Mdot))
    M = rne.mass_matrix(model, q)
    cols = rne.rnea(model, q, 0 * q, np.eye(model.n), gravity=(0, 0, 0))
    assert rel(cols, M) < TOL
    # independent branches do not couple
    left, right = model.joint_names.index("arm_left_4_joint"), model.joint_names.index("arm_right_4_joint")
    assert M[left, right] == 0 and M[right, left] == 0


@needs_data
@pytest.mark.parametrize("robot, lock, tip", [
    ("panda", {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03}, None),  # the arm without fingers
    ("ur5", None, "forearm_link"),  # the first 3 joints of a UR5
    ("talos", {"torso_2_joint": 0.3}, ["gripper_left_base_link", "arm_right_7_link"]),  # torso + both arms
    ("baxter", {f"left_{j}": 0.5 for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")}, None),
    ("kinova", {"j2s6s200_joint_3": 1.0}, None),  # a continuous joint locked
    ("tiago", None, "arm_7_link"),
])
def test_reduced_agrees_with_build_reduced_model(robot, lock, tip):
    model, pm = _load(robot)
    red = model.reduced(lock=lock, tip=tip)
    q_ref = np.zeros(model.n)
    for k, v in (lock or {}).items():
        q_ref[model.joint_names.index(k)] = v
    ids = [pm.getJointId(j) for j in model.joint_names if j not in red.joint_names]
    pr = pin.buildReducedModel(pm, ids, pin_q(pm, q_ref))
    assert red.joint_names == tuple(pr.names[1:])
    assert_agree(compare(red, pr, 4), red, 4)
    for name in model.link_names:  # every link of the full robot is still reachable
        if name not in red.link_names:
            fid = frame_id(pr, name)
            q = _state(red, 2)[0]
            d = pr.createData()
            pin.framesForwardKinematics(pr, d, pin_q(pr, q))
            assert rel(rne.fkine(red, q, name), d.oMf[fid].homogeneous) < TOL


@needs_data
def test_reduced_drop_and_errors():
    model, _ = _load("ur5")
    kept = model.reduced(tip="forearm_link", drop=True)
    assert kept.n == 3 and "wrist_1_link" not in kept.frames
    gone = slice(3, None)
    light = model.replace(mass=np.r_[model.mass[:3], 0, 0, 0],
                          inertia=np.concatenate([model.inertia[:3], 0 * model.inertia[gone]]))
    ref = light.reduced(tip="forearm_link")
    q, qd, qdd, _ = _state(kept, 1)
    assert rel(rne.rnea(kept, q, qd, qdd), rne.rnea(ref, q, qd, qdd)) < TOL
    assert kept.mass.sum() == pytest.approx(model.mass[:3].sum())
    with pytest.raises(ValueError, match="not in this model"):
        model.reduced(lock={"elbow": 0})
    with pytest.raises(ValueError, match="needs a tip"):
        model.reduced(lock=["elbow_joint"], drop=True)
    with pytest.raises(ValueError, match="every joint"):
        model.reduced(lock=list(model.joint_names))
    assert model.reduced(lock=["elbow_joint", 5]).joint_names == model.joint_names[:2] + model.joint_names[3:5]


def test_load_errors(monkeypatch):
    with pytest.raises(ValueError, match="unknown robot 'nope'"):
        rne.models.load("nope")
    monkeypatch.setattr(robots, "_candidates", lambda: iter(()))
    with pytest.raises(ModuleNotFoundError, match=r"rne\[robots\]"):
        rne.models.load("ur5")
    assert robots.available() == []


def test_robot_names_in_any_case_and_close_matches():
    assert robots.robot_name("Panda") == "panda" and robots.robot_name("UR5") == "ur5"
    with pytest.raises(ValueError, match=r"unknown robot 'pnda'; did you mean 'panda'\?"):
        rne.models.load("pnda")
    with pytest.raises(TypeError, match="name must be a str"):
        rne.models.load(5)


@needs_data
def test_load_in_any_case_and_lock_beyond_the_limits_warns():
    panda = rne.models.load("Panda")
    assert panda.name == "panda" and panda.joint_names == rne.models.load("panda").joint_names
    with pytest.warns(UserWarning, match=r"lock: joint 'panda_finger_joint1' locked at 0\.2 m, outside its "
                                         r"limits \[0, 0\.04\] m"):
        panda.reduced(lock={"panda_finger_joint1": 0.2, "panda_finger_joint2": 0.02})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        panda.reduced(lock=["panda_finger_joint1", "panda_finger_joint2"])       # at 0, the lower limit
        rne.models.load("double_pendulum").reduced(lock={"joint2": 1.0})        # limits 0, 0: none given


def test_missing_pinocchio(monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "pinocchio", None)
    path = tmp_path / "x.urdf"
    path.write_text("<robot name='x'/>")
    with pytest.raises(ModuleNotFoundError, match=r"pip install rne\[robots\]"):
        rne.Model.from_urdf(path)


def test_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.urdf"):
        rne.Model.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(TypeError, match="path"):
        rne.Model.from_urdf(3)
    with pytest.raises(TypeError, match="pin_model"):
        rne.Model.from_pinocchio("panda")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link/>")
    with pytest.raises(ValueError, match="bad.urdf"):
        rne.Model.from_urdf(bad)


# --------------------------------------------------------------- hand-written URDFs
def _inertial(m, c, I, rpy=(0, 0, 0)):
    m, c, rpy = float(m), [float(x) for x in c], [float(x) for x in rpy]
    (xx, xy, xz), (_, yy, yz), (_, _, zz) = np.asarray(I, float).tolist()
    return (f'<inertial><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
            f'<mass value="{m!r}"/><inertia ixx="{xx!r}" ixy="{xy!r}" ixz="{xz!r}" iyy="{yy!r}" iyz="{yz!r}" '
            f'izz="{zz!r}"/></inertial>')


def _origin(T):
    R, p = T[:3, :3], T[:3, 3].tolist()
    pitch = float(-np.arcsin(np.clip(R[2, 0], -1, 1)))
    roll, yaw = float(np.arctan2(R[2, 1], R[2, 2])), float(np.arctan2(R[1, 0], R[0, 0]))
    return f'<origin xyz="{p[0]!r} {p[1]!r} {p[2]!r}" rpy="{roll!r} {pitch!r} {yaw!r}"/>'


def _joint(name, kind, parent, child, T, axis="0 0 1", extra=""):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'{_origin(T)}<axis xyz="{axis}"/>{extra}</joint>')


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _pose(R=None, p=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, p
    return T


def _point(m, d):
    """Inertia of a point mass ``m`` at ``d`` about the origin."""
    d = np.asarray(d, float)
    return m * (d @ d * np.eye(3) - np.outer(d, d))


def test_urdf_of_an_mdh_arm_imports_to_from_mdh(tmp_path):
    """An RRPR arm in modified DH (a zero-mass link, friction, limits, a welded tool)."""
    I2 = np.array([[0.02, 0.001, 0], [0.001, 0.03, 0.002], [0, 0.002, 0.025]])
    links = [
        rne.Link(alpha=0.0, a=0.0, d=0.4, mass=3.0, com=(0, 0.05, -0.1), inertia=np.diag([0.05, 0.04, 0.03]),
                 viscous=0.7, coulomb=0.3, qlim=(-2.5, 2.5), name="l1"),
        rne.Link(alpha=-np.pi / 2, a=0.1, d=0.05, mass=2.0, com=(0.2, 0, 0.01), inertia=I2,
                 qlim=(-1.5, 1.2), name="l2"),
        rne.Link(alpha=np.pi / 2, a=0.3, d=0.1, joint="P", mass=0.0, qlim=(0.0, 0.3), viscous=4.0,
                 coulomb=2.0, name="l3"),  # zero-mass link (the slide), no inertial element
        rne.Link(alpha=0.3, a=0.05, d=0.02, mass=0.6, com=(0, 0, 0.04), inertia=np.diag([1e-3, 1e-3, 5e-4]),
                 qlim=(-3.0, 3.0), name="l4"),
    ]
    mdh = rne.Model.from_mdh(links, name="arm")
    # a tool welded to link 4 by a fixed joint: 0.4 kg at (0.01, 0, 0.1) in the tool frame
    T_tool = _pose(_rot("x", 0.5) @ _rot("z", 0.2), (0.0, 0.03, 0.12))
    m_t, c_t, I_t = 0.4, np.array([0.01, 0.0, 0.1]), np.diag([2e-4, 3e-4, 1e-4])
    xml = ['<robot name="arm">', '<link name="base"/>']
    parent = "base"
    for i, link in enumerate(links):
        kind = "prismatic" if link.joint == "P" else "revolute"
        lim = f'<limit lower="{float(link.qlim[0])!r}" upper="{float(link.qlim[1])!r}" effort="1" velocity="1"/>'
        dyn = (f'<dynamics damping="{float(link.viscous)!r}" friction="{float(link.coulomb)!r}"/>'
               if link.viscous else "")
        xml.append(_joint(f"j{i + 1}", kind, parent, link.name, mdh.placement[i], extra=lim + dyn))
        body = _inertial(link.mass, link.com, link.inertia) if link.mass else ""
        xml.append(f'<link name="{link.name}">{body}</link>')
        parent = link.name
    xml.append(_joint("tool_joint", "fixed", "l4", "tool", T_tool))
    xml.append(f'<link name="tool">{_inertial(m_t, c_t, I_t)}</link></robot>')
    path = tmp_path / "arm.urdf"
    path.write_text("\n".join(xml))
    model = rne.Model.from_urdf(path)

    # by hand: the tool's mass properties added to link 4 (about the link-4 origin)
    R, p = T_tool[:3, :3], T_tool[:3, 3]
    c_tool = R @ c_t + p
    m4 = 0.6 + m_t
    c4 = (0.6 * mdh.com[3] + m_t * c_tool) / m4
    Io = mdh.inertia[3] + _point(0.6, mdh.com[3]) + R @ I_t @ R.T + _point(m_t, c_tool)
    I4 = Io - _point(m4, c4)
    assert model.joint_names == ("j1", "j2", "j3", "j4")
    assert model.link_names == ("l1", "l2", "l3", "l4")
    np.testing.assert_array_equal(model.prismatic, [False, False, True, False])
    np.testing.assert_allclose(model.placement, mdh.placement, atol=1e-15)
    np.testing.assert_allclose(model.frame, mdh.frame, atol=0)
    np.testing.assert_allclose(model.mass, [3.0, 2.0, 0.0, m4], rtol=1e-15)
    np.testing.assert_allclose(model.com, np.r_[mdh.com[:3], c4[None]], atol=1e-15)
    np.testing.assert_allclose(model.inertia, np.r_[mdh.inertia[:3], I4[None]], atol=1e-15)
    np.testing.assert_array_equal(model.viscous, [0.7, 0, 4.0, 0])
    np.testing.assert_array_equal(model.coulomb, [[0.3, 0.3], [0, 0], [2.0, 2.0], [0, 0]])
    np.testing.assert_array_equal(model.qlim, mdh.qlim)
    np.testing.assert_allclose(model.gravity, mdh.gravity)
    q = np.array([0.3, -0.7, 0.12, 1.1])
    np.testing.assert_allclose(rne.fkine(model, q, "tool"), rne.fkine(mdh, q) @ T_tool, atol=1e-15)
    np.testing.assert_allclose(rne.fkine(model, q, "base"), np.eye(4))


HAND_URDF = """<?xml version="1.0"?>
<robot name="handmade">
  <link name="base_link">INERTIAL_BASE</link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2.5" effort="50" velocity="3"/><dynamics damping="0.5" friction="0.2"/></joint>
  <link name="l1">INERTIAL_1</link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0.1" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="50" velocity="3"/></joint>
  <link name="l2">INERTIAL_2</link>
  <joint name="weld" type="fixed"><parent link="l2"/><child link="l2b"/>
    <origin xyz="0.3 0 0" rpy="1.5707963267948966 0 0.4"/></joint>
  <link name="l2b">INERTIAL_2B</link>
  <joint name="slide" type="prismatic"><parent link="l2b"/><child link="l3"/>
    <origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="100" velocity="1"/><dynamics damping="3.0" friction="1.5"/></joint>
  <link name="l3">INERTIAL_3</link>
  <joint name="spin" type="continuous"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.1 0 0" rpy="0.1 0.2 0.3"/><axis xyz="0 0.6 0.8"/></joint>
  <link name="l4"/>
  <joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 -1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="l5">INERTIAL_5</link>
</robot>
"""

# link: mass, com, inertia (all in the URDF link frame; l2's inertial element is rotated)
BODIES = {
    "BASE": (3.0, (0, 0, 0.1), np.eye(3) * 0.1),
    "1": (2.0, (0.1, 0, 0.05), np.array([[0.01, 0.001, 0], [0.001, 0.02, 0], [0, 0, 0.025]])),
    "2": (1.5, (0.15, 0, 0), np.diag([0.004, 0.02, 0.02])),
    "2B": (0.5, (0, 0.02, 0), np.diag([0.001, 0.002, 0.002])),
    "3": (0.8, (0.05, 0, 0), np.diag([0.001, 0.003, 0.003])),
    "5": (0.3, (0.02, 0.01, 0.03), np.diag([0.0005, 0.0004, 0.0003])),
}
RPY_2 = (0.0, 0.2, 0.0)


def _rpy(r, p, y):
    return _rot("z", y) @ _rot("y", p) @ _rot("x", r)


def _frame_with_z(axis):
    """Some rotation whose third column is ``axis`` (not the importer's choice)."""
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = t - (t @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _hand_model():
    """The model of HAND_URDF built by hand: explicit placements, our own joint frames."""
    body = {k: (m, np.array(c, float), np.array(I, float)) for k, (m, c, I) in BODIES.items()}
    m, c, I = body["2"]
    body["2"] = (m, c, _rpy(*RPY_2) @ I @ _rpy(*RPY_2).T)
    # weld l2b into l2: mass properties about the l2 origin, then about the new centre
    W = _pose(_rpy(np.pi / 2, 0, 0.4), (0.3, 0, 0))
    (m2, c2, I2), (mb, cb, Ib) = body["2"], body["2B"]
    cb = W[:3, :3] @ cb + W[:3, 3]
    Ib = W[:3, :3] @ Ib @ W[:3, :3].T
    m = m2 + mb
    c = (m2 * c2 + mb * cb) / m
    body["2"] = (m, c, I2 + _point(m2, c2) + Ib + _point(mb, cb) - _point(m, c))
    body["4"] = (0.0, np.zeros(3), np.zeros((3, 3)))
    origins = [_pose(p=(0, 0, 0.3)), _pose(_rpy(0.3, 0, 0), (0.2, 0, 0.1)), W @ _pose(p=(0.05, 0, 0)),
               _pose(_rpy(0.1, 0.2, 0.3), (0.1, 0, 0)), _pose(p=(0, 0, 0.1))]
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 0.6, 0.8), (0, 0, -1)]
    A = [_pose(_frame_with_z(a)) for a in axes]
    parentA = [np.eye(4)] + A[:-1]
    cols = {k: [] for k in ("placement", "frame", "mass", "com", "inertia")}
    for i, key in enumerate(["1", "2", "3", "4", "5"]):
        m, c, I = body[key]
        R = A[i][:3, :3]
        cols["placement"].append(np.linalg.inv(parentA[i]) @ origins[i] @ A[i])
        cols["frame"].append(np.linalg.inv(A[i]))
        cols["mass"].append(m)
        cols["com"].append(R.T @ c)
        cols["inertia"].append(R.T @ I @ R)
    return rne.Model(
        parent=[-1, 0, 1, 2, 3], prismatic=[False, False, True, False, False],
        viscous=[0.5, 0, 3.0, 0, 0], coulomb=[0.2, 0, 1.5, 0, 0],
        qlim=[(-2, 2.5), (-1, 1), (0, 0.2), (-np.inf, np.inf), (-3, 3)],
        joint_names=["j1", "j2", "slide", "spin", "j5"], link_names=["l1", "l2", "l3", "l4", "l5"],
        **{k: np.array(v) for k, v in cols.items()},
    )


def _write_hand_urdf(tmp_path):
    text = HAND_URDF
    for key, (m, c, I) in BODIES.items():
        text = text.replace(f"INERTIAL_{key}<", _inertial(m, c, I, RPY_2 if key == "2" else (0, 0, 0)) + "<")
    path = tmp_path / "hand.urdf"
    path.write_text(text)
    return path


def test_hand_written_urdf(tmp_path):
    """Fixed joint, zero-mass link, y / x / unaligned / -z axes, prismatic, continuous, friction."""
    path = _write_hand_urdf(tmp_path)
    model, hand = rne.Model.from_urdf(path), _hand_model()
    for key in ("joint_names", "link_names"):
        assert getattr(model, key) == getattr(hand, key)
    for key in ("prismatic", "parent", "viscous", "coulomb", "qlim", "mass"):
        np.testing.assert_allclose(getattr(model, key), getattr(hand, key), rtol=1e-15)
    # mass properties in the URDF link frames do not depend on the joint frames chosen
    def in_link_frame(mod, i):
        R, p = mod.frame[i][:3, :3], mod.frame[i][:3, 3]
        return R.T @ (mod.com[i] - p), R.T @ mod.inertia[i] @ R

    for i in range(model.n):
        for a, b in zip(in_link_frame(model, i), in_link_frame(hand, i)):
            np.testing.assert_allclose(a, b, atol=1e-15)
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, 4, model.n))
    for f in (rne.rnea, lambda m, q, qd, qdd: rne.coriolis_matrix(m, q, qd)):
        a, b = f(model, q, qd, qdd), f(hand, q, qd, qdd)
        assert rel(a, b) < TOL
    assert rel(rne.mass_matrix(model, q), rne.mass_matrix(hand, q)) < TOL
    for link in (None, 1, 2, "l3", "l4", "l5"):
        assert rel(rne.fkine(model, q, link), rne.fkine(hand, q, link)) < TOL
        for frame in ("base", "tool"):
            assert rel(rne.jacobian(model, q, link, frame), rne.jacobian(hand, q, link, frame)) < TOL
    Tb = rne.fkine(hand, q, "l2") @ _pose(_rpy(np.pi / 2, 0, 0.4), (0.3, 0, 0))
    assert rel(rne.fkine(model, q, "l2b"), Tb) < TOL
    # and the same model as Pinocchio sees it
    pm = pin.buildModelFromUrdf(str(path))
    assert [j.shortname() for j in pm.joints[1:]] == [
        "JointModelRZ", "JointModelRY", "JointModelPX", "JointModelRevoluteUnboundedUnaligned",
        "JointModelRevoluteUnaligned"]
    for seed in range(3):
        assert_agree(compare(model, pm, seed), model, seed)


def test_axis_rotation():
    for a in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), (0, -1, 0), (0, 0, -1), (0, 0.6, 0.8), (1, 2, -3)]:
        A = axis_rotation(a)
        np.testing.assert_allclose(A[:, 2], np.array(a) / np.linalg.norm(a), atol=1e-15)
        np.testing.assert_allclose(A @ A.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(A) == pytest.approx(1)
    np.testing.assert_array_equal(axis_rotation((1, 0, 0)), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    with pytest.raises(ValueError, match="axis"):
        axis_rotation((0, 0, 0))


def _tiny(tmp_path, leaf, joint="revolute"):
    text = f"""<robot name="tiny"><link name="base"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="a">{_inertial(1.0, (0.1, 0, 0), np.eye(3) * 0.01)}</link>
      <joint name="j2" type="{joint}"><parent link="a"/><child link="b"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="b">{leaf}</link></robot>"""
    path = tmp_path / "tiny.urdf"
    path.write_text(text)
    return path


def test_singular_mass_matrix_is_reported(tmp_path):
    with pytest.warns(UserWarning, match=r"joint 'j2' \(link 'b'\): everything it moves is massless"):
        model = rne.Model.from_urdf(_tiny(tmp_path, ""))
    with pytest.raises(ValueError, match="singular"):
        rne.forward_dynamics(model, [0.1, 0.2], [0, 0], [0, 0])
    # a point mass on the axis of a revolute joint: no inertia about the axis
    point = _inertial(0.5, (0.3, 0, 0), np.zeros((3, 3)))
    with pytest.warns(UserWarning, match="'j2'.*no inertia about its axis"):
        rne.Model.from_urdf(_tiny(tmp_path, point))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = rne.Model.from_urdf(_tiny(tmp_path, point, joint="prismatic"))  # a prismatic joint is fine
        assert check_physical(model) == []
        rne.Model.from_urdf(_tiny(tmp_path, ""), warn=False)
        pm = pin.buildModelFromUrdf(str(_tiny(tmp_path, "")))
        pm.armature[:] = 0.01  # an armature makes M regular
        rne.Model.from_pinocchio(pm)


def test_non_physical_inertia(tmp_path):
    bad = _inertial(1.0, (0, 0, 0), np.diag([0.01, 0.01, 0.05]))  # violates I1 + I2 >= I3
    with pytest.warns(rne.urdf.InertiaWarning, match=r"URDF link 'b': principal moments \[0\.01, 0\.01, 0\.05\] "
                                                     r"kg m\^2 violate the triangle inequality"):
        rne.Model.from_urdf(_tiny(tmp_path, bad))
    with pytest.raises(ValueError, match="triangle"):
        rne.Model.from_urdf(_tiny(tmp_path, bad), check_inertia=True)
    pm = pin.buildModelFromUrdf(str(_tiny(tmp_path, bad)))
    with pytest.warns(rne.urdf.InertiaWarning, match=r"non-physical rotational inertia.*\['b'\]"):
        rne.Model.from_pinocchio(pm)                  # a Pinocchio model: its bodies are checked


def _footed(tmp_path, foot, hand=None):
    """``_tiny`` with a link 'foot' (and 'hand') welded to link 'b' by fixed joints; 'b' itself physical."""
    extra = "".join(
        f'<joint name="{name}_joint" type="fixed"><parent link="b"/><child link="{name}"/><origin xyz="0.1 0 0"/>'
        f'</joint><link name="{name}">{inertial}</link>' for name, inertial in (("foot", foot), ("hand", hand))
        if inertial is not None)
    path = _tiny(tmp_path, _inertial(1.0, (0, 0.05, 0), np.eye(3) * 0.05))
    path.write_text(path.read_text().replace("</robot>", extra + "</robot>"))
    return path


@pytest.mark.parametrize("foot, fault", [
    (_inertial(0.0, (0, 0, 0.01), np.diag([5.7e-7, 8.4e-7, 5.3e-7])),      # bolt's feet
     r"mass 0 with a nonzero rotational inertia \(principal moments \[5\.3e-07, 5\.7e-07, 8\.4e-07\] kg m\^2\)"),
    (_inertial(0.1, (0, 0, 0), np.diag([0.001, 0.001, 0.01])),             # pr2's sensor mount
     r"principal moments \[0\.001, 0\.001, 0\.01\] kg m\^2 violate the triangle inequality"),
])
def test_a_non_physical_link_merged_into_a_physical_body_warns(tmp_path, foot, fault):
    path = _footed(tmp_path, foot)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model = rne.Model.from_urdf(path)
    assert [w.category for w in record] == [rne.urdf.InertiaWarning]
    assert record[0].filename == __file__
    message = str(record[0].message)
    assert re.search(fault, message), message
    assert "URDF link 'foot'" in message and "fixed joints merge it into the body of link 'b'" in message
    assert "rne keeps it as given, as Pinocchio does" in message
    assert rne.inertia.is_physical(model.inertia[1])        # the merged body is physical: nothing else would tell
    pm = pin.buildModelFromUrdf(str(path))                    # kept as given: the model is Pinocchio's
    assert_agree(compare(model, pm, 2), model, 2)
    with pytest.raises(ValueError, match=r"URDF link 'foot'"):
        rne.Model.from_urdf(path, check_inertia=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rne.Model.from_urdf(path, check_inertia=False)


def test_one_inertia_warning_per_link(tmp_path):
    bad = _inertial(0.0, (0, 0, 0), np.eye(3) * 1e-4)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        rne.Model.from_urdf(_footed(tmp_path, bad, hand=bad))
    assert [re.search(r"URDF link '(\w+)'", str(w.message))[1] for w in record] == ["foot", "hand"]
    with pytest.raises(ValueError, match="check_inertia must be 'warn', True or False"):
        rne.Model.from_urdf(_footed(tmp_path, bad), check_inertia="yes")


@needs_data
def test_bolt_feet_warn_and_are_kept():
    """bolt's feet: mass 0 with a nonzero inertia, merged into the lower legs; kept, as Pinocchio keeps them."""
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model = rne.models.load("bolt")
    feet = [str(w.message) for w in record if w.category is rne.urdf.InertiaWarning]
    assert len(feet) == len(record) == 2
    for side, message in zip("LR", feet):
        assert f"URDF link 'F{side}_FOOT': mass 0 with a nonzero rotational inertia" in message
        assert f"into the body of link 'F{side}_LOWER_LEG'" in message
    pm = pin.buildModelFromUrdf(str(robots.urdf_path("bolt")))
    for seed in (0, 1):
        assert_agree(compare(model, pm, seed), model, seed)


def test_floating_joint_is_rejected(tmp_path):
    text = """<robot name="f"><link name="world"/><link name="body">
      <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="free" type="floating"><parent link="world"/><child link="body"/></joint></robot>"""
    path = tmp_path / "f.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match="'free'.*FreeFlyer.*floating base"):
        rne.Model.from_urdf(path)
    pm = pin.buildModelFromUrdf(str(_tiny(tmp_path, _inertial(1.0, (0, 0, 0), np.eye(3)))), pin.JointModelFreeFlyer())
    with pytest.raises(ValueError, match="floating base"):
        rne.Model.from_pinocchio(pm)


def test_reduced_equals_full_model_with_locked_joints_at_rest():
    """Locking = the full model with those joints held still at their values."""
    full = rne.models.puma560()
    red = full.reduced(lock={"q2": 0.4, 4: -0.3}, tip=5)  # q2, q5 locked; q6 lies beyond the tip
    assert red.joint_names == ("q1", "q3", "q4")
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, 3))
    kept = [0, 2, 3]
    Q, QD, QDD = np.zeros(6), np.zeros(6), np.zeros(6)
    Q[[1, 4]] = 0.4, -0.3
    Q[kept], QD[kept], QDD[kept] = q, qd, qdd
    assert rel(rne.rnea(red, q, qd, qdd), rne.rnea(full, Q, QD, QDD)[kept]) < TOL
    assert rel(rne.mass_matrix(red, q), rne.mass_matrix(full, Q)[np.ix_(kept, kept)]) < TOL
    for link in ("link2", "link5", "link6", 3):
        assert rel(rne.fkine(red, q, link), rne.fkine(full, Q, link if link != 3 else 4)) < TOL


def _chain_urdf(n, mass="1.0", at=None):
    """A chain of ``n`` revolute links (``mass`` on link ``at``, 1 kg elsewhere), joints turned about x by turns."""
    out = ['<robot name="chain"><link name="l0"/>']
    for i in range(1, n + 1):
        m = mass if i == at else "1.0"
        out.append(f'<link name="l{i}"><inertial><origin xyz="0.05 0.01 0"/><mass value="{m}"/>'
                   '<inertia ixx="0.001" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>')
        out.append(f'<joint name="j{i}" type="{"prismatic" if i % 7 == 3 else "revolute"}"><parent link="l{i - 1}"/>'
                   f'<child link="l{i}"/><origin xyz="0.1 0 0" rpy="{0.3 * (i % 3)} 0 0"/><axis xyz="0 0 1"/>'
                   '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    return "".join(out) + "</robot>"


@pytest.mark.parametrize("value", ["abc", "nan", "inf", "-1", "1.0 2.0x"])
def test_a_mass_that_is_not_a_number_is_refused(tmp_path, value):
    path = tmp_path / "bad.urdf"
    path.write_text(_chain_urdf(3, value, at=2))
    with pytest.raises(ValueError, match=rf"link 'l2': <mass value> = '{value}'"):
        rne.Model.from_urdf(path)


def test_a_chain_deeper_than_the_parser_handles_is_refused_before_parsing(tmp_path):
    from rne import urdf

    path = tmp_path / "deep.urdf"
    path.write_text(_chain_urdf(urdf.MAX_DEPTH + 1))
    with pytest.raises(ValueError, match=rf"a chain of {urdf.MAX_DEPTH + 1} links, deeper than the parser handles"):
        rne.Model.from_urdf(path)


def test_joint_loops_are_refused(tmp_path):
    path = tmp_path / "loop.urdf"
    path.write_text(_chain_urdf(3).replace('<parent link="l0"/>', '<parent link="l3"/>'))
    with pytest.raises(ValueError, match="loop"):
        rne.urdf.prescan(path)


def test_long_chains_load(tmp_path):
    """A 1,000-link chain loads (the physical check is O(n): each joint's subtree about its axis)."""
    path = tmp_path / "long.urdf"
    path.write_text(_chain_urdf(1000))
    model = rne.Model.from_urdf(path)
    assert model.n == 1000 and model.link_names[-1] == "l1000"


def test_the_mass_matrix_diagonal_in_linear_time(rng):
    from conftest import random_links

    from rne.urdf import mass_matrix_diagonal

    models = [rne.Model.from_mdh(random_links(rng, 7)), rne.Model.from_dh(random_links(rng, 5))]
    if "talos" in robots.available():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            models.append(rne.models.load("talos"))
    for model in models:
        q = rng.uniform(-2, 2, model.n)
        M = rne.mass_matrix(model, q, kernel=False) - np.diag(model.armature_inertia)
        np.testing.assert_allclose(mass_matrix_diagonal(model, q), np.diag(M), rtol=0, atol=1e-13 * np.abs(M).max())


def test_the_docs_give_the_docstrings_pinocchio_recipe():
    """The page for Pinocchio users shows the recipe the test above runs, line for line (its arm is their model)."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "coming_from.md").read_text()
    block = page[page.index("data = pm.createData()"):]
    block = block[:block.index("```")].replace("model", "arm").rstrip()
    recipe = _rnea_recipe()
    recipe = recipe[recipe.index("data = pm.createData()"):].rstrip()
    def code(text):                                    # the statements, without the comments
        return [c for c in (line.split("#")[0].rstrip() for line in text.splitlines()) if c.strip()]

    assert code(block) == code(recipe)
