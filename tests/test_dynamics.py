"""Newton-Euler, CRBA and friends: closed forms, identities, batching, bad input."""

import numpy as np
import pytest

import rne
from conftest import random_links, rel_err
from rne import inertia
from rne.codegen import cache


def craig_6_60(l1, l2, m1, m2, g, q, qd, qdd):
    """Craig's eq. 6.60: the planar 2R with point masses at the distal ends."""
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[0] + q[1])
    tau1 = (m2 * l2**2 * (qdd[0] + qdd[1]) + m2 * l1 * l2 * c2 * (2 * qdd[0] + qdd[1])
            + (m1 + m2) * l1**2 * qdd[0] - m2 * l1 * l2 * s2 * qd[1] ** 2
            - 2 * m2 * l1 * l2 * s2 * qd[0] * qd[1] + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1)
    tau2 = (m2 * l1 * l2 * c2 * qdd[0] + m2 * l1 * l2 * s2 * qd[0] ** 2 + m2 * l2 * g * c12
            + m2 * l2**2 * (qdd[0] + qdd[1]))
    return np.array([tau1, tau2])


def on_path(model, kinds, backend):
    """The calls of a test took the path of ``backend``: compiled kernels exactly under 'numba'."""
    store = cache.of(model)
    assert all(store.is_compiled(kind) == (backend == "numba") for kind in kinds), (model.name, backend)


def test_craig_6_60_closed_form(rng, backend):
    worst = 0.0
    for _ in range(50 if backend == "numpy" else 3):      # each arm its own kernel: three compiles
        l1, l2, m1, m2 = rng.uniform(0.1, 2.0, 4)
        g = rng.uniform(0, 20)
        q, qd, qdd = rng.uniform(-3, 3, (3, 2))
        arm = rne.models.two_link(l1, l2, m1, m2, g)
        tau = rne.rnea(arm, q, qd, qdd)
        worst = max(worst, rel_err(tau, craig_6_60(l1, l2, m1, m2, g, q, qd, qdd)))
        on_path(arm, ["rnea"], backend)
    assert worst < 1e-12


def planar_torques(L, m, Izz, g, q, qd, qdd):
    """Independent inverse dynamics of a planar nR arm with mid-link centres of mass.

    d'Alembert: tau = sum_k Jc_k^T m_k (cdd_k + g y) + Izz_k phidd_k over the links
    beyond each joint, with the centre-of-mass accelerations written out.
    """
    phi, phid, phidd = np.cumsum(q), np.cumsum(qd), np.cumsum(qdd)
    e = lambda a: np.array([np.cos(a), np.sin(a)])  # noqa: E731
    n_ = lambda a: np.array([-np.sin(a), np.cos(a)])  # noqa: E731
    n = len(L)
    joints = [sum((L[j] * e(phi[j]) for j in range(i)), np.zeros(2)) for i in range(n)]
    tau = np.zeros(n)
    for k in range(n):
        c = joints[k] + L[k] / 2 * e(phi[k])
        cdd = sum((L[j] * (phidd[j] * n_(phi[j]) - phid[j] ** 2 * e(phi[j])) for j in range(k)), np.zeros(2))
        cdd = cdd + L[k] / 2 * (phidd[k] * n_(phi[k]) - phid[k] ** 2 * e(phi[k]))
        F = m[k] * (cdd + np.array([0, g]))
        for i in range(k + 1):
            r = c - joints[i]
            tau[i] += r[0] * F[1] - r[1] * F[0] + Izz[k] * phidd[k]
    return tau


def test_matlab_6b_against_dalembert(backend):
    """MATLAB exercise 6B: RNE torques and gravity load of planar3."""
    m = rne.models.planar3()
    q, qd, qdd = np.radians([10, 20, 30]), np.array([1.0, 2, 3]), np.array([0.5, 1, 1.5])
    args = ((4.0, 3.0, 2.0), (20.0, 15.0, 10.0), (0.5, 0.2, 0.1), 9.81)
    tau = rne.rnea(m, q, qd, qdd)
    np.testing.assert_allclose(tau, planar_torques(*args, q, qd, qdd), rtol=1e-12)
    np.testing.assert_allclose(rne.gravity_torques(m, q), planar_torques(*args, q, 0 * qd, 0 * qdd), rtol=1e-12)
    on_path(m, ["rnea", "gravity"], backend)


def arms(rng, sizes=(4, 6, 7)):
    """puma560 and random DH / modified-DH arms of ``sizes`` joints with prismatic joints and friction."""
    out = [rne.models.puma560(), rne.models.craig3(viscous=2.0)]
    for n, conv in zip(sizes, ("dh", "mdh", "dh")):
        links = random_links(rng, n, friction=True)
        out.append((rne.Model.from_dh if conv == "dh" else rne.Model.from_mdh)(links, gravity=rng.normal(size=3)))
    return out


def random_state(rng, n):
    return rng.normal(size=n), rng.normal(size=n) * 2, rng.normal(size=n) * 3


def test_identities(rng, backend):
    # the compiled tier compiles five kernels per arm: shorter random arms there (the pure path takes the long ones)
    for model in arms(rng, (4, 6, 7) if backend == "numpy" else (3, 4, 5)):
        n = model.n
        assert model.prismatic.any() or model.name in ("puma560", "craig3")
        q, qd, qdd = random_state(rng, n)
        M = rne.mass_matrix(model, q)
        # columns of M are the torques of unit accelerations with no velocity or gravity
        still = model.replace(gravity=(0, 0, 0))            # one model for the columns: its kernels load once
        cols = np.array([rne.rnea(still, q, np.zeros(n), e) for e in np.eye(n)]).T
        assert rel_err(M, cols) < 1e-12
        assert rel_err(M, M.T) == 0
        assert np.linalg.eigvalsh(M)[0] > 0
        tau = rne.rnea(model, q, qd, qdd)
        h = rne.bias_torques(model, q, qd)
        assert rel_err(M @ qdd + h, tau) < 1e-12
        np.testing.assert_allclose(h, rne.rnea(model, q, qd, np.zeros(n)), rtol=1e-13, atol=1e-13)
        assert rel_err(rne.forward_dynamics(model, q, qd, tau), qdd) < 1e-10
        g = rne.gravity_torques(model, q)
        F = rne.friction_torques(model, qd)
        C = rne.coriolis_matrix(model, q, qd)
        assert rel_err(C @ qd + g + F, h) < 1e-12
        # dM/dt - 2C is skew-symmetric (central differences along qd)
        eps = 1e-6
        Mdot = (rne.mass_matrix(model, q + eps * qd) - rne.mass_matrix(model, q - eps * qd)) / (2 * eps)
        S = Mdot - 2 * C
        assert np.max(np.abs(S + S.T)) < 1e-7 * np.max(np.abs(M))
        on_path(model, ["rnea", "mass", "bias", "gravity", "fd"], backend)


def test_energy_rate_is_power(rng, backend):
    """dE/dt = qd . (tau - F(qd)) for the total energy kinetic + potential."""
    for model in arms(rng):
        q, qd, qdd = random_state(rng, model.n)
        tau = rne.rnea(model, q, qd, qdd)
        eps = 1e-6
        E = [sum(rne.energy(model, q + s * eps * qd + 0.5 * (s * eps) ** 2 * qdd, qd + s * eps * qdd)) for s in (1, -1)]
        dE = (E[0] - E[1]) / (2 * eps)
        power = qd @ (tau - rne.friction_torques(model, qd))
        assert abs(dE - power) < 1e-6 * max(1.0, abs(power))


def test_dh_and_mdh_descriptions_agree(rng):
    """The same arm as standard DH and as the modified DH rows Craig would write."""
    sdh = random_links(rng, 6)
    mdh = []
    prev_a, prev_alpha = 0.0, 0.0
    for L in sdh:
        # standard frame {i} = modified frame {i} . Tx(a_i) Rx(alpha_i): move the data
        ca, sa = np.cos(L.alpha), np.sin(L.alpha)
        Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        com = Rx @ np.asarray(L.com) + np.array([L.a, 0, 0])
        mdh.append(rne.Link(alpha=prev_alpha, a=prev_a, d=L.d, theta=L.theta, joint=L.joint, mass=L.mass,
                            com=com, inertia=inertia.rotate(L.inertia, Rx), armature=L.armature,
                            gear_ratio=L.gear_ratio))
        prev_a, prev_alpha = L.a, L.alpha
    A, B = rne.Model.from_dh(sdh), rne.Model.from_mdh(mdh)
    q, qd, qdd = random_state(rng, 6)
    assert rel_err(rne.rnea(A, q, qd, qdd), rne.rnea(B, q, qd, qdd)) < 1e-12
    assert rel_err(rne.mass_matrix(A, q), rne.mass_matrix(B, q)) < 1e-12
    # standard frame {i} and modified frame {i+1} share joint i+1's axis, d_{i+1} apart along it
    for i in range(1, 6):
        TA, TB = rne.fkine(A, q, link=i), rne.fkine(B, q, link=i + 1)
        d = sdh[i].d + (q[i] if sdh[i].joint == "P" else 0.0)
        np.testing.assert_allclose(TA[:3, 2], TB[:3, 2], atol=1e-12)
        np.testing.assert_allclose(TB[:3, 3] - TA[:3, 3], d * TA[:3, 2], atol=1e-12)


def test_puma560_gravity_load_at_qn(backend):
    """Corke's gravload(qn) for this table: (0, 31.6399, 6.0351, 0, 0.0283, 0) N m."""
    m = rne.models.puma560()
    g = rne.gravity_torques(m, rne.models.puma560.qn)
    np.testing.assert_allclose(g, [0, 31.6399, 6.0351, 0, 0.0283, 0], atol=1e-4)
    on_path(m, ["gravity"], backend)


def test_friction_opposes_motion(rng):
    m = rne.models.puma560()
    for _ in range(20):
        qd = rng.normal(size=6)
        F = rne.friction_torques(m, qd)
        assert np.all(qd * F >= 0)
    F = rne.friction_torques(m, np.array([1e-9, -1e-9, 0, 0, 0, 0]))
    G1 = 62.6111
    np.testing.assert_allclose(F[:2], [G1 * 0.395 + 1.48e-3 * G1**2 * 1e-9,
                                       -(107.815 * 0.071 + 0.817e-3 * 107.815**2 * 1e-9)])
    assert F[2] == 0


def test_forward_dynamics_singular_mass_matrix_is_a_clear_error():
    massless = rne.Model.from_mdh([rne.Link(mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="singular"):
        rne.forward_dynamics(massless, [0, 0], [0, 0], [1, 1])


# ------------------------------------------------------------------ batching
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_batch_equals_loop(rng, dtype, backend):
    model = rne.Model.from_dh(random_links(rng, 5, friction=True))
    q, qd, qdd = (rng.normal(size=(4, 5, 5)).astype(dtype) for _ in range(3))
    tol = 1e-12 if dtype == np.float64 else 2e-4
    for f, args in [
        (rne.rnea, (q, qd, qdd)), (rne.mass_matrix, (q,)), (rne.bias_torques, (q, qd)),
        (rne.gravity_torques, (q,)), (rne.coriolis_matrix, (q, qd)), (rne.friction_torques, (qd,)),
        (rne.forward_dynamics, (q, qd, qdd)), (rne.fkine, (q,)), (rne.jacobian, (q,)),
    ]:
        out = f(model, *args)
        assert out.dtype == dtype, f.__name__
        loop = np.array([[f(model, *(a[i, j].astype(np.float64) for a in args)) for j in range(5)] for i in range(4)])
        assert out.shape == loop.shape, f.__name__
        assert rel_err(out, loop) < tol, f.__name__
    K, P = rne.energy(model, q, qd)
    assert K.shape == P.shape == (4, 5) and K.dtype == dtype
    assert cache.of(model).is_compiled("fd", dtype) == (backend == "numba")


def test_broadcasting_and_one_state():
    m = rne.models.craig3()
    q = np.zeros((7, 3))
    tau = rne.rnea(m, q, [0, 0, 0], [1, 0, 0])
    assert tau.shape == (7, 3)
    assert rne.rnea(m, [0, 0, 0], [0, 0, 0], [0, 0, 0]).shape == (3,)
    assert rne.mass_matrix(m, [0, 0, 0]).shape == (3, 3)
    assert rne.energy(m, [0, 0, 0], [0, 0, 0])[0].shape == ()


def test_inputs_are_not_modified():
    m = rne.models.craig3()
    q = np.array([0.1, 0.2, 0.3])
    qd = q.copy()
    rne.forward_dynamics(m, q, qd, q)
    np.testing.assert_array_equal(q, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(qd, q)


@pytest.mark.parametrize("call, error, match", [
    (lambda m: rne.rnea(m, [0, 0], [0, 0, 0], [0, 0, 0]), ValueError, r"q must have shape \(\.\.\., 3\)"),
    (lambda m: rne.rnea(m, [0, 0, 0], [0, np.nan, 0], [0, 0, 0]), ValueError, "qd contains NaN"),
    (lambda m: rne.rnea(m, [0, 0, 0], [0, 0, 0], ["a", "b", "c"]), TypeError, "qdd must be a real"),
    (lambda m: rne.rnea(m, np.zeros((2, 3)), np.zeros((4, 3)), [0, 0, 0]), ValueError, "broadcast"),
    (lambda m: rne.rnea(m, [0, 0, 0], [0, 0, 0], [0, 0, 0], gravity=(0, 9.8)), ValueError,
     "gravity must be a 3-vector"),
    (lambda m: rne.mass_matrix(m, 0.0), ValueError, "q must have shape"),
    (lambda m: rne.forward_dynamics(m, [0, 0, 0], [0, 0, 0], [0, 0, np.inf]), ValueError, "tau contains"),
    (lambda m: rne.rnea("craig3", [0, 0, 0], [0, 0, 0], [0, 0, 0]), TypeError, "rne.Model"),
])
def test_bad_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call(rne.models.craig3())


def test_gravity_torques_names_its_third_argument():
    """gravity_torques(model, q, qd): the third positional slot is gravity; the message says so."""
    m = rne.models.puma560()
    q = np.zeros(6)
    for kernel in (None, False):
        with pytest.raises(ValueError, match=r"the third positional argument is gravity, a 3-vector .* got shape "
                                             r"\(6,\); if you meant joint velocities, gravity torques do not "
                                             r"depend on them"):
            rne.gravity_torques(m, q, q, kernel=kernel)
    np.testing.assert_allclose(rne.gravity_torques(m, q, (0, 0, -9.81)), rne.gravity_torques(m, q), atol=1e-12)


def test_large_batches_run_in_chunks(rng, monkeypatch):
    """The generic path evaluates long batches in chunks; the chunk size never shows in the results."""
    import rne._checks

    model = rne.Model.from_dh(random_links(rng, 4, friction=True))
    q, qd, tau = rng.normal(size=(3, 25, 4))
    calls = [lambda: rne.rnea(model, q, qd, tau, kernel=False), lambda: rne.mass_matrix(model, q, kernel=False),
             lambda: rne.bias_torques(model, q, qd, kernel=False), lambda: rne.gravity_torques(model, q, kernel=False),
             lambda: rne.forward_dynamics(model, q, qd, tau, kernel=False),
             lambda: rne.coriolis_matrix(model, q, qd), lambda: rne.energy(model, q, qd)]
    whole = [f() for f in calls]
    monkeypatch.setattr(rne._checks, "CHUNK", 7)
    for f, ref in zip(calls, whole):
        np.testing.assert_array_equal(f(), ref)


# ---------------------------------------------------------------------------- external wrenches
def wrench_models(rng):
    """A DH arm with its link frames off the joint frames, a random chain with prismatic joints, a tree."""
    chain = rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3))
    tree = rne.Model.from_mdh(random_links(rng, 6, friction=True)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))
    return [rne.models.puma560(), chain, tree]


def jt(J, f):
    """``J^T f`` over batches: J (..., 6, n), f (..., 6)."""
    return np.einsum("...ji,...j->...i", J, f)


@pytest.mark.parametrize("kernel", [None, False, True])
def test_wrenches_are_jacobian_transposes(rng, kernel):
    """tau gains J_tool^T f_tool and loses sum_i J_i^T f_ext_i, to 1e-12, one state and batches."""
    for m in wrench_models(rng):
        n = m.n
        for shape in ((), (3,), (30,)):
            q, qd, qdd = rng.normal(size=(3,) + shape + (n,))
            f_tool, f_ext = 10 * rng.normal(size=shape + (6,)), 10 * rng.normal(size=shape + (n, 6))
            base = rne.rnea(m, q, qd, qdd, kernel=kernel)
            for tool in (None, rng.normal(size=3), rne.fkine(m, rng.normal(size=n))):   # a point, a pose
                got = rne.rnea(m, q, qd, qdd, f_tool=f_tool, tool=tool, kernel=kernel)
                want = base + jt(rne.jacobian(m, q, frame="base", tool=tool), f_tool)
                assert rel_err(got, want) < 1e-12, (m.name, shape, rel_err(got, want))
            want = base - sum(jt(rne.jacobian(m, q, link=i + 1, frame="base"), f_ext[..., i, :]) for i in range(n))
            got = rne.rnea(m, q, qd, qdd, f_ext=f_ext, kernel=kernel)
            assert rel_err(got, want) < 1e-12, (m.name, shape, rel_err(got, want))
            both = rne.rnea(m, q, qd, qdd, f_tool=f_tool, f_ext=f_ext, kernel=kernel)
            assert rel_err(both, want + jt(rne.jacobian(m, q), f_tool)) < 1e-12


def test_forward_dynamics_inverts_inverse_dynamics_with_wrenches(rng):
    for m in wrench_models(rng):
        q, qd, qdd = rng.normal(size=(3, 20, m.n))
        w = dict(f_tool=10 * rng.normal(size=(20, 6)), tool=rng.normal(size=3),
                 f_ext=10 * rng.normal(size=(20, m.n, 6)))
        for kernel in (None, False):
            for keys in (("f_tool", "tool"), ("f_ext",), ("f_tool", "tool", "f_ext")):
                kw = {k: w[k] for k in keys}
                tau = rne.rnea(m, q, qd, qdd, kernel=kernel, **kw)
                assert rel_err(rne.forward_dynamics(m, q, qd, tau, kernel=kernel, **kw), qdd) < 1e-10
                one = rne.forward_dynamics(m, q[0], qd[0], tau[0], **{k: (v[0] if k != "tool" else v)
                                                                    for k, v in kw.items()})
                assert rel_err(one, qdd[0]) < 1e-10


def test_wrench_on_the_last_link_is_the_tool_wrench(rng):
    """The hand pushing f_tool on the table is the table pushing -f_tool on the last link."""
    m = rne.models.puma560()
    q, qd, qdd = rng.normal(size=(3, m.n))
    push = rng.normal(size=6)
    table = np.zeros((m.n, 6))
    table[-1] = -push
    np.testing.assert_allclose(rne.rnea(m, q, qd, qdd, f_tool=push), rne.rnea(m, q, qd, qdd, f_ext=table),
                               rtol=1e-13, atol=1e-13)
    # a weight hanging from the tool point is the payload's gravity (Craig: f_{N+1} = -m g at the hand)
    mass, point = 2.5, np.array([0.0, 0.05, 0.2])
    hang = np.concatenate([-mass * m.gravity, [0.0, 0.0, 0.0]])          # the hand holds the weight up
    loaded = m.with_payload(mass, com=point)
    np.testing.assert_allclose(rne.gravity_torques(loaded, q), rne.rnea(m, q, 0 * q, 0 * q, f_tool=hang, tool=point),
                               rtol=1e-12, atol=1e-12)


def pinocchio_forces(pin, pm, m, q, f_ext):
    """rne's f_ext (base axes, moments about the link frames' origins) -> Pinocchio's fext (local joint frames)."""
    data = pm.createData()
    pin.forwardKinematics(pm, data, q)
    fext = pin.StdVec_Force()
    fext.append(pin.Force.Zero())                                       # the universe
    for i in range(m.n):
        R, o = data.oMi[i + 1].rotation, data.oMi[i + 1].translation
        p = rne.fkine(m, q, link=i + 1)[:3, 3]                            # where f_ext[i]'s moment is taken
        f, n = f_ext[i, :3], f_ext[i, 3:] + np.cross(p - o, f_ext[i, :3])
        fext.append(pin.Force(R.T @ f, R.T @ n))
    return fext


def test_wrenches_agree_with_pinocchio_fext(rng):
    """pin.rnea and pin.aba with fext (forces in the local joint frames), friction added back."""
    pin = pytest.importorskip("pinocchio")
    from rne.urdf import to_pinocchio

    for m in wrench_models(rng):
        pm = to_pinocchio(m)
        for _ in range(3):
            q, qd, qdd = rng.normal(size=(3, m.n))
            f_ext, f_tool = 10 * rng.normal(size=(m.n, 6)), 10 * rng.normal(size=6)
            F = rne.friction_torques(m, qd)
            fext = pinocchio_forces(pin, pm, m, q, f_ext)
            ref = pin.rnea(pm, pm.createData(), q, qd, qdd, fext) + F
            assert rel_err(rne.rnea(m, q, qd, qdd, f_ext=f_ext), ref) < 1e-12
            tau = rng.normal(size=m.n)
            ref = pin.aba(pm, pm.createData(), q, qd, tau - F, fext)
            assert rel_err(rne.forward_dynamics(m, q, qd, tau, f_ext=f_ext), ref) < 1e-10
            # f_tool at a tool point: the wrench ON the last body, moment moved to the link frame's origin
            tool = rng.normal(size=3)
            T = rne.fkine(m, q)
            on_last = np.zeros((m.n, 6))
            point = T[:3, :3] @ tool + T[:3, 3]
            on_last[-1] = np.concatenate([-f_tool[:3], -f_tool[3:] - np.cross(point - T[:3, 3], f_tool[:3])])
            ref = pin.rnea(pm, pm.createData(), q, qd, qdd, pinocchio_forces(pin, pm, m, q, on_last)) + F
            assert rel_err(rne.rnea(m, q, qd, qdd, f_tool=f_tool, tool=tool), ref) < 1e-12


def test_rnea_docstring_example():
    arm, q, zero = rne.models.puma560(), rne.models.puma560.qn, np.zeros(6)
    push = np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
    tau = rne.rnea(arm, q, zero, zero, f_tool=push)
    J = rne.jacobian(arm, q)
    assert np.allclose(tau, rne.gravity_torques(arm, q) + J.T @ push)
    table = np.zeros((6, 6))
    table[5] = -push
    assert np.allclose(tau, rne.rnea(arm, q, zero, zero, f_ext=table))


def test_wrenches_keep_float32_and_broadcast(rng):
    m = rne.models.craig3()
    q = rng.normal(size=(4, 3)).astype(np.float32)
    out = rne.rnea(m, q, q, q, f_tool=np.ones(6, np.float32))
    assert out.dtype == np.float32 and out.shape == (4, 3)
    ref = rne.rnea(m, q.astype(float), q.astype(float), q.astype(float), f_tool=np.ones((4, 6)))
    assert rel_err(out, ref) < 1e-5
    one = rne.rnea(m, q[0].astype(float), q[0].astype(float), q[0].astype(float), f_ext=np.ones((4, 3, 6)))
    assert one.shape == (4, 3)                      # the wrench's batch shape broadcasts with q's


@pytest.mark.parametrize("kw, error, match", [
    (dict(f_tool=np.zeros(5)), ValueError, r"f_tool must have shape \(\.\.\., 6\)"),
    (dict(f_ext=np.zeros(6)), ValueError, r"f_ext must have shape \(\.\.\., 3, 6\)"),
    (dict(f_ext=np.zeros((2, 6))), ValueError, r"f_ext must have shape \(\.\.\., 3, 6\)"),
    (dict(f_tool=[0, 0, np.nan, 0, 0, 0]), ValueError, "f_tool contains NaN"),
    (dict(f_ext=np.full((3, 6), np.inf)), ValueError, "f_ext contains NaN or inf"),
    (dict(f_tool=["a"] * 6), TypeError, "f_tool must be a real"),
    (dict(tool=(0, 0, 1)), ValueError, "tool locates f_tool"),
    (dict(tool=(0, 0, 1), f_ext=np.zeros((3, 6))), ValueError, "tool locates f_tool"),
    (dict(f_tool=np.zeros(6), tool=np.zeros((3, 3))), ValueError, "tool must be a point"),
    (dict(f_tool=np.zeros((2, 6)), f_ext=np.zeros((3, 3, 6))), ValueError, "broadcast"),
])
def test_bad_wrenches(kw, error, match):
    m = rne.models.craig3()
    for call in (lambda: rne.rnea(m, np.zeros(3), np.zeros(3), np.zeros(3), **kw),
                 lambda: rne.forward_dynamics(m, np.zeros(3), np.zeros(3), np.zeros(3), **kw)):
        with pytest.raises(error, match=match):
            call()


def test_docs_wrench_example():
    """The wrenches page's first example (wrench, payload and mounting lines) runs, and says what it claims."""
    from pathlib import Path

    section = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "wrenches.md").read_text()
    code = section[section.index("```python") + len("```python"):]
    env = {"np": np, "rne": rne}
    exec(compile(code[:code.index("```")], "docs/guide/wrenches.md", "exec"), env)
    arm, q = env["arm"], env["q"]
    J = rne.jacobian(arm, q, tool=(0, 0, 0.1))
    assert np.allclose(env["tau"], rne.gravity_torques(arm, q) + J.T @ env["push"], rtol=1e-12, atol=1e-12)
    assert env["loaded"].mass[-1] == arm.mass[-1] + 2.0
    assert np.allclose(rne.fkine(env["ceiling"], q)[2, 3], -rne.fkine(arm, q)[2, 3])


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_finite_inputs_that_overflow_are_named(backend):
    """Velocities of 1e155 or torques of 1e308 overflow float64: a clear error naming the argument, not inf or NaN.

    The error alone: no NumPy RuntimeWarning about the overflow comes before it.
    """
    arm = rne.models.planar3()
    q = np.array([0.1, 0.2, 0.3])
    tau = np.zeros((5, 3))
    tau[4] = 1e308, 1e308, 0
    for kernel in (None, True, False):
        with pytest.raises(ValueError, match=r"rnea: the result overflows float64: qd has entries up to 1e\+155"):
            rne.rnea(arm, q, [1e155, 0, 0], np.zeros(3), kernel=kernel)
        with pytest.raises(ValueError, match=r"forward_dynamics: .* at state 4 of the batch: tau has entries up to"):
            rne.forward_dynamics(arm, np.zeros((5, 3)), np.zeros((5, 3)), tau, kernel=kernel)
        big = rne.forward_dynamics(arm, q, np.zeros(3), np.array([1e200, 0, 0]), kernel=kernel)
        assert np.isfinite(big).all()                   # large but representable: no error
        with pytest.raises(ValueError, match=r"forward_dynamics_derivatives: the result overflows float64: qd "):
            rne.forward_dynamics_derivatives(arm, q, [1e160, 0, 0], np.zeros(3), kernel=kernel)
    # the functions outside the engine's kinds: energy and link kinematics
    qd = np.zeros((5, 3))
    qd[3] = 1e160
    with pytest.raises(ValueError, match=r"energy: the result overflows float64 at state 3 of the batch: qd has"):
        rne.energy(arm, np.zeros((5, 3)), qd)
    with pytest.raises(ValueError, match=r"link_kinematics: .* at state 3 of the batch: qd has entries up to 1e\+160"):
        rne.link_kinematics(arm, np.zeros((5, 3)), qd, np.zeros((5, 3)))
    qd[3] = 1e100                                       # large but representable: no error
    assert all(np.isfinite(x).all() for x in rne.energy(arm, np.zeros((5, 3)), qd))
    assert all(np.isfinite(x).all() for x in rne.link_kinematics(arm, np.zeros((5, 3)), qd, np.zeros((5, 3))))


def test_one_state_in_any_layout_takes_the_fast_path(backend, monkeypatch):
    """Lists, tuples, float32 and strided or Fortran-order views of one state never reach the checked path."""
    from rne import engine

    arm = rne.models.planar3()
    q = np.array([0.1, 0.2, 0.3])
    want = {name: getattr(rne, name)(arm, *([q] * k)) for name, k in
            (("rnea", 3), ("forward_dynamics", 3), ("mass_matrix", 1), ("gravity_torques", 1), ("bias_torques", 2))}
    wide = np.tile(q, (4, 1)).T                                # (3, 4): its column 0 is a strided view of q
    layouts = {"list": q.tolist(), "tuple": tuple(q), "strided": wide[:, 0], "fortran": np.asfortranarray(wide)[:, 0]}
    for checked in ("evaluate", "wrenched"):                  # the engine's checked call
        monkeypatch.setattr(engine, checked, lambda *a, **k: pytest.fail("the checked path was taken"))
    for name, expected in want.items():
        k = {"rnea": 3, "forward_dynamics": 3, "bias_torques": 2}.get(name, 1)
        for layout, x in layouts.items():
            got = getattr(rne, name)(arm, *([x] * k))
            assert got.dtype == np.float64, (name, layout)
            np.testing.assert_array_equal(got, expected, err_msg=f"{name} {layout}")
        got = getattr(rne, name)(arm, *([q.astype(np.float32)] * k))
        assert got.dtype == np.float32
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def test_large_models_take_the_dense_path_for_a_few_states(rng):
    """Beyond MAX_PAIRS, one state's mass matrix and forward dynamics are dense NumPy: equal to the reference path."""
    from rne.algorithms import dense
    from rne.codegen import cache, policy
    from rne.engine import reference

    chain = rne.Model.from_mdh(random_links(rng, 40, friction=True))              # 820 pairs
    parent = np.array([-1] + [i - 2 for i in range(1, 60)]).clip(-1)                # two branches
    tree = rne.Model.from_mdh(random_links(rng, 60)).replace(parent=parent)
    assert cache.of(chain).pairs > policy.MAX_PAIRS and cache.of(tree).pairs > policy.MAX_PAIRS
    for model in (chain, tree):
        q, qd, tau = rng.uniform(-1, 1, (3, model.n))
        rows = [x[:, None] for x in (q, qd, tau)]
        M = reference("mass", model.constants, None, rows[:1], np.float64)[:, 0].reshape(model.n, model.n)
        np.testing.assert_allclose(dense.mass_matrix(model.constants, q) + np.diag(model.armature_inertia), M,
                                   rtol=0, atol=1e-13 * np.abs(M).max())
        want = reference("fd", model.constants, None, rows, np.float64)[:, 0]
        np.testing.assert_allclose(rne.forward_dynamics(model, q, qd, tau), want, rtol=0,
                                   atol=1e-11 * np.abs(want).max())


def test_a_thousand_link_chain_in_one_state():
    from rne.algorithms import dense

    links = [rne.Link(a=0.1, alpha=0.3 * (i % 3), mass=1.0, com=(0.05, 0.01, 0), inertia=np.diag([1e-3, 2e-3, 2e-3]))
             for i in range(1000)]
    chain = rne.Model.from_mdh(links)
    q = np.random.default_rng(0).uniform(-1, 1, chain.n)
    qdd = rne.forward_dynamics(chain, q, q, q)
    M = dense.mass_matrix(chain.constants, q)
    bias = rne.rnea(chain, q, q, np.zeros(chain.n))
    assert np.isfinite(qdd).all()
    assert np.abs(M @ qdd - (q - bias)).max() <= 1e-10 * np.abs(M).max() * np.abs(qdd).max()


def test_kernel_true_on_one_state_takes_the_kernels_fast_path(backend, monkeypatch):
    """``kernel=True`` is the kernel without the checked path's cost: the one-state runner, on either tier."""
    from rne import engine

    arm = rne.models.puma560().with_payload(0.0432)             # a model of this test's own
    q, qd, qdd = np.random.default_rng(4).normal(size=(3, 6))
    calls = {"rnea": lambda **kw: rne.rnea(arm, q, qd, qdd, **kw),
             "bias_torques": lambda **kw: rne.bias_torques(arm, q, qd, **kw),
             "gravity_torques": lambda **kw: rne.gravity_torques(arm, q, **kw),
             "mass_matrix": lambda **kw: rne.mass_matrix(arm, q, **kw),
             "forward_dynamics": lambda **kw: rne.forward_dynamics(arm, q, qd, qdd, **kw),
             "fkine": lambda **kw: rne.fkine(arm, q, **kw), "jacobian": lambda **kw: rne.jacobian(arm, q, **kw),
             "regressor": lambda **kw: rne.regressor(arm, q, qd, qdd, **kw),
             "rnea_derivatives": lambda **kw: rne.rnea_derivatives(arm, q, qd, qdd, **kw)[0]}
    expected = {name: call(kernel=False) for name, call in calls.items()}
    checked, evaluate = [], engine.evaluate
    monkeypatch.setattr(engine, "evaluate", lambda *a, **k: checked.append(a[0]) or evaluate(*a, **k))
    for name, call in calls.items():
        np.testing.assert_allclose(call(kernel=True), expected[name], rtol=1e-12, atol=1e-12, err_msg=name)
    assert not checked, checked                                  # no call took the checked path
