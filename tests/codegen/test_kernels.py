"""Generated kernels (rne.codegen.kernels) against Pinocchio and the reference path.

The kernels are checked against Pinocchio (through `rne.urdf.to_pinocchio`;
Pinocchio applies no friction, so rne's friction torques are taken out) and
against the reference path, which runs the same algorithm on NumPy rows: a
disagreement there is a fault of the tracer or the emitter.
"""

import numpy as np
import pytest

import rne
from conftest import CALLS, random_links, rel_err as rel, states
from rne.codegen import cache
from rne.codegen.kernels import LOOP

pin = pytest.importorskip("pinocchio")
from rne.urdf import to_pinocchio  # noqa: E402

SCENES = {
    "craig3": lambda: rne.models.craig3(viscous=5.0),
    "planar2_steel": rne.models.planar2_steel,
    "planar3": rne.models.planar3,
    "two_link": rne.models.two_link,
    "puma560": rne.models.puma560,
}


def random_tree(rng, n=6):
    """A small tree (two branches off body 1) with prismatic joints, friction, armature."""
    chain = rne.Model.from_mdh(random_links(rng, n, friction=True), gravity=rng.normal(size=3))
    return chain.replace(parent=np.array([-1, 0, 1, 1, 0, 4][:n]), name="tree")


def models(rng):
    out = [(name, make()) for name, make in SCENES.items()]
    for n, conv in ((1, "dh"), (4, "dh"), (5, "mdh"), (7, "dh")):
        build = rne.Model.from_dh if conv == "dh" else rne.Model.from_mdh
        out.append((f"random_{conv}{n}", build(random_links(rng, n, friction=True), gravity=rng.normal(size=3))))
    out.append(("tree", random_tree(rng)))
    links = random_links(rng, 3, friction=False)            # a massless, inertia-free middle link, point masses
    links[1].mass, links[1].inertia = 0.0, None
    links[2].inertia = None
    out.append(("point_masses", rne.Model.from_mdh(links)))
    return out


def pinocchio_values(m, q, qd, x):
    """Pinocchio's value of every kind at one state, rne's friction added where rne has it."""
    pm, F = to_pinocchio(m), rne.friction_torques(m, qd)
    d = pm.createData()
    M = pin.crba(pm, d, q)
    return {"rnea": pin.rnea(pm, d, q, qd, x) + F, "bias": pin.nonLinearEffects(pm, d, q, qd) + F,
            "gravity": pin.computeGeneralizedGravity(pm, d, q), "mass": np.triu(M) + np.triu(M, 1).T,
            "fd": pin.aba(pm, d, q, qd, x - F)}


def test_kernels_agree_with_pinocchio(rng):
    """Every kind, every model, one state and batches (state by state on floats, and on rows)."""
    for name, m in models(rng):
        for shape in ((), (3,), (LOOP + 6,)):
            q, qd, x = states(rng, m.n, shape)
            flat = [a.reshape(-1, m.n) for a in (q, qd, x)]
            refs = [pinocchio_values(m, *(a[k] for a in flat)) for k in range(flat[0].shape[0])]
            for kind, call in CALLS.items():
                out = call(m, q, qd, x, kernel=True).reshape((len(refs),) + refs[0][kind].shape)
                for k, ref in enumerate(refs):
                    tol = 1e-10 if kind == "fd" else 1e-12
                    assert rel(out[k], ref[kind]) < tol, (name, kind, shape, rel(out[k], ref[kind]))


@pytest.mark.parametrize("kind", list(CALLS))
def test_kernel_equals_reference_path(rng, kind):
    """The same algorithm traced and emitted, or run on rows: equal to rounding."""
    call = CALLS[kind]
    for name, m in models(rng):
        for shape in ((), (5,), (2, 3), (LOOP + 6,)):
            q, qd, x = states(rng, m.n, shape)
            ref, fast, auto = (call(m, q, qd, x, kernel=k) for k in (False, True, None))
            assert fast.shape == ref.shape == auto.shape and fast.dtype == ref.dtype, (name, shape)
            tol = 1e-12 if kind == "fd" else 1e-13
            assert rel(fast, ref) < tol and rel(auto, ref) < tol, (name, kind, shape, rel(fast, ref))


@pytest.mark.parametrize("kind", ["rnea", "bias", "gravity", "fd"])
def test_explicit_gravity_takes_the_gravity_kernel(rng, kind):
    call = CALLS[kind]
    for name, m in models(rng)[:6]:
        q, qd, x = states(rng, m.n)
        for g in ((0.0, 0.0, 0.0), (1.0, -2.0, 3.0)):
            ref = pinocchio_values(m.replace(gravity=g), q, qd, x)[kind]
            for arg in (q, np.stack([q, q])):
                xs, qds = (a if arg.ndim == 1 else np.stack([a, a]) for a in (x, qd))
                out = call(m, arg, qds, xs, gravity=np.array(g), kernel=True)
                assert rel(out, np.broadcast_to(ref, out.shape)) < 1e-10, (name, kind, g)
    assert any(key[2] == "arg" and held.kernel is not None for key, held in cache.of(m).slots())


def test_mass_matrix_kernel_against_pin_crba_on_urdf_robots():
    from rne.models import robots

    for name in ("ur5", "panda", "talos_arm"):
        if name not in robots.available():
            pytest.skip("example-robot-data is not installed")
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = rne.models.load(name)
        pm = pin.buildModelFromUrdf(str(robots.urdf_path(name)))
        q = np.random.default_rng(2).uniform(-2, 2, m.n)
        M = pin.crba(pm, pm.createData(), q)
        assert rel(rne.mass_matrix(m, q, kernel=True), np.triu(M) + np.triu(M, 1).T) < 1e-13, name


def test_float32_stays_float32(rng):
    for name, m in models(rng)[:5]:
        q, qd, x = (a.astype(np.float32) for a in states(rng, m.n))
        for kind, call in CALLS.items():
            ref = call(m, q.astype(float), qd.astype(float), x.astype(float), kernel=False)
            for arg in ((q, qd, x), tuple(np.stack([a] * (LOOP + 3)) for a in (q, qd, x))):
                out = call(m, *arg, kernel=True)
                assert out.dtype == np.float32, (name, kind)
                assert rel(out, np.broadcast_to(ref, out.shape)) < 2e-4, (name, kind, rel(out, ref))


def test_singular_mass_matrix_gives_one_clear_error():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])   # massless last link
    q = np.zeros(2)
    messages = []
    for kernel in (False, True, None):
        for arg in (q, np.zeros((3, 2)), np.zeros((LOOP + 2, 2))):
            with pytest.raises(ValueError, match="mass matrix is singular") as err:
                rne.forward_dynamics(m, arg, arg, arg, kernel=kernel)
            messages.append(str(err.value).split(" (smallest")[0].split("state")[-1])
    assert len(set(messages)) <= 2                       # one state, or state 0 of a batch
    src = cache.of(m).get("fd").source()
    assert "if not 0.0 >" in src                         # the constant zero pivot is checked at run time


def test_bad_inputs_still_checked():
    m = rne.models.craig3()
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.rnea(m, [0.0, np.nan, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="NaN or inf"):
        rne.forward_dynamics(m, np.array([0.0, np.inf, 0.0]), np.zeros(3), np.zeros(3))
    assert " v2" not in cache.of(m).get("bias").source()     # the last joint's rate folds away in bias ...
    with pytest.raises(ValueError, match="NaN or inf"):       # ... yet a NaN there still raises
        rne.bias_torques(m, np.zeros(3), np.array([0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        rne.rnea(m, np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="gravity"):
        rne.rnea(m, np.zeros(3), np.zeros(3), np.zeros(3), gravity=(1.0, 2.0))
    assert rel(rne.rnea(m, [1, 2, 3], [0, 1, 0], [1, 1, 1]),
               rne.rnea(m, np.array([1.0, 2, 3]), np.array([0.0, 1, 0]), np.ones(3), kernel=False)) < 1e-13


def test_chunked_batches_and_size_one(rng, monkeypatch):
    import rne._checks

    m = rne.models.puma560()
    monkeypatch.setattr(rne._checks, "CHUNK", 7)
    for shape in ((1,), (1, 1), (5,), (LOOP - 1,), (LOOP + 7,)):
        q, qd, x = states(rng, m.n, shape)
        for kind, call in CALLS.items():
            assert rel(call(m, q, qd, x, kernel=True), call(m, q, qd, x, kernel=False)) < 1e-12, (kind, shape)
