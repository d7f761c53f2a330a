"""Specialized kernels (rne.kernels) against the generic reference path."""


import numpy as np
import pytest

import rne
from conftest import random_links
from rne import kernels

SCENES = {
    "craig3": lambda: rne.models.craig3(viscous=5.0),
    "planar2_steel": rne.models.planar2_steel,
    "planar2_steel_nog": lambda: rne.models.planar2_steel(gravity=False),
    "planar3": rne.models.planar3,
    "two_link": rne.models.two_link,
    "puma560": rne.models.puma560,
    "puma560_nofriction": lambda: rne.models.puma560(friction=False),
}


def random_tree(rng, n=6):
    """A small tree (two branches off body 1) with prismatic joints, friction, armature."""
    chain = rne.Model.from_mdh(random_links(rng, n, friction=True), gravity=rng.normal(size=3))
    parent = np.array([-1, 0, 1, 1, 0, 4][:n])
    return chain.replace(parent=parent, name="tree")


def models(rng):
    out = [(name, make()) for name, make in SCENES.items()]
    for n, conv in ((1, "dh"), (4, "dh"), (5, "mdh"), (7, "dh")):
        links = random_links(rng, n, friction=True)
        build = rne.Model.from_dh if conv == "dh" else rne.Model.from_mdh
        out.append((f"random_{conv}{n}", build(links, gravity=rng.normal(size=3))))
    out.append(("tree", random_tree(rng)))
    # a massless, inertia-free middle link and point masses
    links = random_links(rng, 3, friction=False)
    links[1].mass, links[1].inertia = 0.0, None
    links[2].inertia = None
    out.append(("point_masses", rne.Model.from_mdh(links)))
    return out


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


CALLS = {
    "rnea": lambda m, q, qd, x, **kw: rne.rnea(m, q, qd, x, **kw),
    "bias": lambda m, q, qd, x, **kw: rne.bias_torques(m, q, qd, **kw),
    "gravity": lambda m, q, qd, x, **kw: rne.gravity_torques(m, q, **kw),
    "mass": lambda m, q, qd, x, **kw: rne.mass_matrix(m, q, **{k: v for k, v in kw.items() if k != "gravity"}),
    "fd": lambda m, q, qd, x, **kw: rne.forward_dynamics(m, q, qd, x, **kw),
}


def states(rng, n, shape=()):
    return rng.normal(size=shape + (n,)), 2 * rng.normal(size=shape + (n,)), 3 * rng.normal(size=shape + (n,))


@pytest.mark.parametrize("kind", list(CALLS))
def test_kernel_equals_generic(rng, kind):
    call = CALLS[kind]
    for name, m in models(rng):
        for shape in ((), (5,), (2, 3), (kernels.LOOP + 6,)):      # one state, loops on floats, rows
            q, qd, x = states(rng, m.n, shape)
            ref = call(m, q, qd, x, kernel=False)
            fast = call(m, q, qd, x, kernel=True)
            auto = call(m, q, qd, x)
            assert fast.shape == ref.shape and fast.dtype == ref.dtype, (name, shape)
            tol = 1e-12 if kind == "fd" else 1e-13
            assert rel(fast, ref) < tol, (name, kind, shape, rel(fast, ref))
            assert rel(auto, ref) < tol, (name, kind, shape)


@pytest.mark.parametrize("kind", ["rnea", "bias", "gravity", "fd"])
def test_explicit_gravity(rng, kind):
    call = CALLS[kind]
    for name, m in models(rng)[:6]:
        q, qd, x = states(rng, m.n)
        for g in ((0.0, 0.0, 0.0), (1.0, -2.0, 3.0), tuple(m.gravity)):
            ref = call(m, q, qd, x, gravity=g, kernel=False)
            for arg in (q, np.stack([q, q])):
                xs = x if arg.ndim == 1 else np.stack([x, x])
                qds = qd if arg.ndim == 1 else np.stack([qd, qd])
                fast = call(m, arg, qds, xs, gravity=np.array(g), kernel=True)
                assert rel(fast[..., :], np.broadcast_to(ref, fast.shape)) < 1e-12, (name, kind, g)


def test_float32_stays_float32(rng):
    for name, m in models(rng)[:5]:
        q, qd, x = (a.astype(np.float32) for a in states(rng, m.n))
        for kind, call in CALLS.items():
            ref = call(m, q, qd, x, kernel=False)
            for arg in ((q, qd, x), tuple(np.stack([a, a]) for a in (q, qd, x)),
                        tuple(np.stack([a] * (kernels.LOOP + 3)) for a in (q, qd, x))):
                out = call(m, *arg, kernel=True)
                assert out.dtype == np.float32, (name, kind)
                assert rel(out, np.broadcast_to(ref, out.shape)) < 2e-4, (name, kind, rel(out, ref))


def test_fd_inverts_rnea_and_mass_columns(rng):
    for name, m in models(rng):
        q, qd, qdd = states(rng, m.n)
        tau = rne.rnea(m, q, qd, qdd)
        assert rel(rne.forward_dynamics(m, q, qd, tau), qdd) < 1e-9, name
        M = rne.mass_matrix(m, q)
        h = rne.bias_torques(m, q, qd)
        assert rel(M @ qdd + h, tau) < 1e-12, name


def test_singular_mass_matrix_raises_the_generic_error():
    links = [rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)]   # massless last link
    m = rne.Model.from_mdh(links)
    q = np.zeros(2)
    with pytest.raises(ValueError) as generic:
        rne.forward_dynamics(m, q, q, q, kernel=False)
    for arg in (q, np.zeros((3, 2))):
        with pytest.raises(ValueError) as fast:
            rne.forward_dynamics(m, arg, arg, arg)
        assert "mass matrix is singular" in str(fast.value)
    assert str(fast.value).split(" at state")[0] == str(generic.value).split(" at state")[0]
    # a constant zero pivot is caught without dividing by zero at generation time
    assert "_pivot(0.0" in kernels.source(m, "fd")


def test_bad_inputs_still_checked():
    m = rne.models.craig3()
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, [0.0, np.nan, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.forward_dynamics(m, np.array([0.0, np.inf, 0.0]), np.zeros(3), np.zeros(3))
    # a NaN where the kernel has folded the input away (v of the last joint in bias) still raises
    assert " v2" not in kernels.source(m, "bias")
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.bias_torques(m, np.zeros(3), np.array([0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        rne.rnea(m, np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="gravity"):
        rne.rnea(m, np.zeros(3), np.zeros(3), np.zeros(3), gravity=(1.0, 2.0))
    # lists and ints agree with the generic path
    assert rel(rne.rnea(m, [1, 2, 3], [0, 1, 0], [1, 1, 1]), rne.rnea(m, np.array([1.0, 2, 3]), np.array([0.0, 1, 0]),
                                                                       np.ones(3), kernel=False)) < 1e-13


def test_constants_are_folded():
    m = rne.models.planar3()
    src = kernels.source(m, "gravity")
    assert " v0" not in src and " a0" not in src          # qd = qdd = 0: no velocity terms
    assert "9.81" in src and "g0" not in src                # gravity folded
    rnea = kernels.get(m, "rnea")
    assert rnea.ops < 120                                    # planar: z-axis joints, zero twists
    assert kernels.get(m, "gravity").ops < 0.7 * rnea.ops
    # no multiplication by 0 or 1 survives
    for kind in kernels.KINDS:
        s = kernels.source(rne.models.puma560(), kind)
        assert " 0.0 * " not in s and " 1.0 * " not in s and "* 1.0" not in s


def test_kernels_are_cached_per_model():
    m = rne.models.craig3()
    assert kernels.get(m, "fd") is kernels.get(m, "fd")
    assert kernels.get(m, "rnea", np.float32) is kernels.get(m, "rnea")   # source does not depend on dtype
    assert kernels.get(m, "fd", np.float32) is not kernels.get(m, "fd")   # pivot tolerance does


def test_models_stay_picklable():
    import pickle

    m = rne.models.puma560()
    q = np.zeros(6)
    before = rne.forward_dynamics(m, q, q, q)
    m2 = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(rne.forward_dynamics(m2, q, q, q), before)


def test_choice_rule(rng):
    small = rne.models.puma560()
    assert kernels.use_kernel(small, None) and kernels.use_kernel(small, True)
    assert not kernels.use_kernel(small, False)
    assert kernels.use_kernel(small, None, "fd", 10**6)                   # structured: kernel at every N
    general = rne.Model.from_dh(random_links(rng, 12))                      # general geometry and inertias
    assert kernels.use_kernel(general, None, "rnea", 1) and kernels.use_kernel(general, None, "rnea", kernels.LOOP)
    assert not kernels.use_kernel(general, None, "rnea", 100)
    big = rne.Model.from_mdh(random_links(rng, 40), check_inertia=False)     # 820 pairs
    assert not kernels.use_kernel(big, None) and kernels.use_kernel(big, True)
    q = np.zeros(40)
    rne.rnea(big, q, q, q)
    assert not any(isinstance(k, tuple) and k[0] == "kernel" for k in big._cache.get("kernels", {}))


def test_chunked_batches_and_size_one(rng, monkeypatch):
    m = rne.models.puma560()
    monkeypatch.setattr(kernels, "CHUNK", 7)
    for shape in ((1,), (1, 1), (5,), (23,), (31,)):
        q, qd, x = states(rng, m.n, shape)
        for kind, call in CALLS.items():
            assert rel(call(m, q, qd, x, kernel=True), call(m, q, qd, x, kernel=False)) < 1e-12, (kind, shape)


def test_pinocchio_ur5_agrees():
    pin = pytest.importorskip("pinocchio")
    m, pm = robot("ur5")
    m = m.replace(viscous=0.0, coulomb=0.0)  # Pinocchio's rnea and aba leave the URDF's friction out
    d = pm.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, qdd = states(rng, 6)
        assert rel(rne.rnea(m, q, qd, qdd), pin.rnea(pm, d, q, qd, qdd)) < 1e-12
        assert rel(rne.forward_dynamics(m, q, qd, qdd), pin.aba(pm, d, q, qd, qdd)) < 1e-11
        for kind, call in CALLS.items():
            assert rel(call(m, q, qd, qdd, kernel=True), call(m, q, qd, qdd, kernel=False)) < 1e-13


def robot(name):
    """(rne model, pinocchio model) of an example-robot-data robot, or skip."""
    import warnings

    import pinocchio as pin
    from rne.models import robots

    if name not in robots.available():
        pytest.skip("example-robot-data is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.models.load(name), pin.buildModelFromUrdf(str(robots.urdf_path(name)))


@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_simulate_on_floats_equals_generic_loop(method):
    """One state runs on Python floats; a batch of one state runs the generic NumPy loop."""
    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    torque = lambda t, q, qd: -2.0 * qd + np.sin(t)  # noqa: E731
    for tau_arg in (None, np.arange(6.0), torque):
        tr = rne.simulate(m, q0, qd0, 0.02, torque=tau_arg, dt=1e-3, method=method)
        ref = rne.simulate(m, q0[None], qd0[None], 0.02, torque=tau_arg, dt=1e-3, method=method)
        assert rel(tr.q, ref.q[:, 0]) < 1e-12 and rel(tr.qdd, ref.qdd[:, 0]) < 1e-10, (method, tau_arg)
        assert rel(tr.work_tau, ref.work_tau[:, 0]) < 1e-10 and rel(tr.work_friction, ref.work_friction[:, 0]) < 1e-10
        assert tr.nfev == ref.nfev
        assert tr.q.shape == (21, 6) and tr.tau.shape == (21, 6)
    th, thd = rne.update(m, np.arange(6.0), 0.02, q0, qd0, dt=1e-3, method=method)
    th1, thd1 = rne.update(m, np.arange(6.0), 0.02, q0[None], qd0[None], dt=1e-3, method=method)
    assert rel(th, th1[0]) < 1e-12 and rel(thd, thd1[0]) < 1e-10


def test_simulate_singular_model_raises():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(m, np.zeros(2), np.zeros(2), 0.01)


def test_pinocchio_talos_tree_agrees():
    """A 32-joint humanoid tree (example-robot-data's reduced Talos) against Pinocchio."""
    pin = pytest.importorskip("pinocchio")
    m, pm = robot("talos")
    m = m.replace(viscous=0.0, coulomb=0.0)  # Pinocchio's rnea and aba leave the URDF's friction out
    assert any(len(c) > 1 for c in m.constants(np.float64).children)      # a tree
    d = pm.createData()
    q, qd, qdd = states(np.random.default_rng(4), m.n)
    assert rel(rne.rnea(m, q, qd, qdd), pin.rnea(pm, d, q, qd, qdd)) < 1e-12
    assert rel(rne.forward_dynamics(m, q, qd, qdd), pin.aba(pm, d, q, qd, qdd)) < 1e-10
    assert rel(rne.mass_matrix(m, q), rne.mass_matrix(m, q, kernel=False)) < 1e-13
