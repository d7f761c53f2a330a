"""The compiled tier's batch form vectorized across states (rne.codegen.compiled, `lanes`): equal to the scalar batch.

The vectorized form is the same graph emitted on LLVM vectors, several
states per instruction; its additions and multiplications may be fused, so
it agrees with the scalar batch form to rounding, and it reports a vanishing
pivot by the same state.  Small models only here (each kernel's vectorized
form is a compile of its own); the UR5 and the Panda are in the slow tier.
"""

import re
import warnings

import numpy as np
import pytest

pytest.importorskip("numba")

import rne  # noqa: E402
from conftest import random_links  # noqa: E402
from rne.codegen import cache, compiled, llvm, modules, policy  # noqa: E402

pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")

KINDS = ("rnea", "mass", "fd")

#: A branching URDF tree: base -> a -> b (prismatic), base -> c, with offsets, tilted axes and inertias.
TREE_URDF = """<robot name="tree">
  <link name="base"/>
  {links}
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jb" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0.1" rpy="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jc" type="revolute"><parent link="base"/><child link="c"/>
    <origin xyz="0 0.2 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jd" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0.25 0 0" rpy="0 0.4 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""

LINK = """<link name="{name}"><inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>
    <inertia ixx="{ixx}" ixy="0.01" ixz="0.0" iyy="{iyy}" iyz="0.005" izz="{izz}"/></inertial></link>"""


def urdf_tree(tmp_path):
    links = "\n  ".join(LINK.format(name=name, com=f"{0.05 * k} 0.02 {0.1 - 0.03 * k}", mass=1.0 + k,
                                    ixx=0.1 + 0.02 * k, iyy=0.12 + 0.01 * k, izz=0.15)
                        for k, name in enumerate("abcd"))
    path = tmp_path / "tree.urdf"
    path.write_text(TREE_URDF.format(links=links))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.Model.from_urdf(path)


def small_models(rng, tmp_path):
    return {"craig3": rne.models.craig3(viscous=5.0), "planar3": rne.models.planar3(),
            "dh5": rne.Model.from_dh(random_links(rng, 5, friction=True), gravity=rng.normal(size=3)),
            "mdh4": rne.Model.from_mdh(random_links(rng, 4, friction=True)), "urdf tree": urdf_tree(tmp_path)}


def batch(comp, kern, m, N, dtype, rng, gravity=None):
    args = [rng.uniform(-3, 3, (N, m.n)).astype(dtype) for _ in kern.signature if _ != "g"]
    if gravity is not None:
        args.append(np.array(gravity, dtype))
    return args


def both(comp, args, size, dtype):
    """(scalar batch result, vectorized result, their first bad states)."""
    N = args[0].shape[0]
    scalar, vector = np.full((N, size), np.nan, dtype), np.full((N, size), np.nan, dtype)
    return scalar, vector, comp.scalar_rows(*args, scalar), comp.lanes(*args, vector)


#: (model, kind, dtype) of the fast tier: Craig's arm in every kind in float64 and in the kinds with a recursion
#: or a factorization in float32, one kind each of the others (the slow tier takes `EVERY`).
FAST = [("craig3", kind, np.float64) for kind in KINDS] + [("craig3", kind, np.float32) for kind in ("rnea", "fd")] + [
    ("dh5", "rnea", np.float64), ("urdf tree", "fd", np.float64)]
EVERY = [(name, kind, dtype) for name in ("craig3", "dh5", "mdh4", "urdf tree") for kind in KINDS
         for dtype in (np.float64, np.float32)]


def check_equal(cases, rng, tmp_path):
    """The two batch forms of each (model, kind, dtype) agree, on batches with and without a partial last block."""
    models = small_models(rng, tmp_path)
    for name, kind, dtype in cases:
        m, tol = models[name], (1e-13 if dtype == np.float64 else 2e-5)
        store = cache.of(m)
        comp, kern = store.compiled(kind, dtype, force=True), store.get(kind, dtype)
        width = modules.WIDTH[np.dtype(dtype).name]
        for N in (1, width - 1, width, 2 * width + 3):
            args = batch(comp, kern, m, N, dtype, rng)
            scalar, vector, bad_s, bad_v = both(comp, args, kern.size, dtype)
            assert bad_s == bad_v == -1, (name, kind, N)
            assert vector.dtype == dtype and np.isfinite(vector).all()
            err = np.abs(vector - scalar).max() / max(np.abs(scalar).max(), 1.0)
            assert err < tol, (name, kind, np.dtype(dtype).name, N, err)
            parallel = np.empty_like(vector)
            assert comp.lanes_parallel(*args, parallel) == -1
            np.testing.assert_array_equal(parallel, vector)


@pytest.mark.parametrize("case", FAST, ids=lambda c: f"{c[0]}-{c[1]}-{np.dtype(c[2]).name}")
def test_the_vectorized_batch_equals_the_scalar_batch(case, rng, tmp_path):
    """Craig's arm in every kind, float64 and float32, and a kind each of random chains and a URDF tree; batch
    sizes with and without a partial last block, serial and over the cores."""
    check_equal([case], rng, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("case", EVERY, ids=lambda c: f"{c[0]}-{c[1]}-{np.dtype(c[2]).name}")
def test_every_small_model_kind_and_dtype_vectorized(case, rng, tmp_path):
    check_equal([case], rng, tmp_path)


def test_gravity_as_an_input_is_shared_by_the_lanes(rng):
    m = rne.Model.from_mdh(random_links(rng, 4, friction=True))
    store = cache.of(m)
    g = (0.3, -2.0, -9.0)
    for kind in ("rnea", "fd"):
        comp, kern = store.compiled(kind, gravity="arg", force=True), store.get(kind, gravity="arg")
        args = batch(comp, kern, m, 11, np.float64, rng, gravity=g)
        scalar, vector, bad_s, bad_v = both(comp, args, kern.size, np.float64)
        assert bad_s == bad_v == -1
        assert np.abs(vector - scalar).max() < 1e-12 * np.abs(scalar).max()
        ref = {"rnea": rne.rnea, "fd": rne.forward_dynamics}[kind](m, *args[:3], gravity=g, kernel=False)
        assert np.abs(vector - ref).max() < 1e-11 * np.abs(ref).max()


def test_a_vanishing_pivot_names_the_same_state(rng):
    """A pivot that fails in one lane (a NaN state) is reported after its block, by the state the scalar batch names."""
    m = rne.models.craig3(viscous=5.0)
    store = cache.of(m)
    comp, kern = store.compiled("fd", force=True), store.get("fd")
    width = modules.WIDTH["float64"]
    for N, bad in ((3 * width, width + 2), (3 * width, 0), (2 * width + 3, 2 * width + 1), (5, 4)):
        args = batch(comp, kern, m, N, np.float64, rng)
        args[0][bad:, 1] = np.nan                                       # this state and every later one
        *_, bad_s, bad_v = both(comp, args, kern.size, np.float64)
        assert bad_s == bad_v == bad
    singular = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    rne.compile(singular, ["fd"])
    comp = cache.of(singular).compiled("fd")
    zeros = np.zeros((3 * width + 1, 2))
    assert comp.lanes(zeros, zeros, zeros, np.empty((len(zeros), 2))) == 0


def test_far_joint_angles_take_the_scalar_kernel(rng):
    """An angle beyond the inline sine's range: that state's lane is flagged and the scalar kernel computes it."""
    m = rne.models.craig3(viscous=5.0)
    store = cache.of(m)
    comp, kern = store.compiled("rnea", force=True), store.get("rnea")
    args = batch(comp, kern, m, 13, np.float64, rng)
    args[0][[2, 9], 0] = [3e6, -1e7]
    scalar, vector, bad_s, bad_v = both(comp, args, kern.size, np.float64)
    assert bad_s == bad_v == -1
    np.testing.assert_array_equal(vector[[2, 9]], scalar[[2, 9]])
    assert np.abs(vector - scalar).max() < 1e-13 * np.abs(scalar).max()


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
def test_the_lanes_sines_and_cosines_are_within_two_ulp(dtype):
    """The lanes' sincos, in their own precision: within 2 units in the last place of float64's np.cos / np.sin
    on a dense grid of the angles it takes (next to the zeros too); beyond them, the scalar kernel's."""
    arm = rne.Model.from_mdh([rne.Link()])                       # fkine: the rotation about z, cos q and sin q
    store = cache.of(arm)
    comp, kern = store.compiled("fkine", dtype, force=True), store.get("fkine", dtype)
    limit = llvm.SINCOS_LIMIT_F32 if dtype == np.float32 else llvm.SINCOS_LIMIT
    x = np.concatenate([np.linspace(-limit, limit, 1_000_001), np.linspace(-10, 10, 100_001),
                        [0.0, -0.0, np.pi / 4, limit, -limit]]).astype(dtype)
    scalar, vector, bad_s, bad_v = both(comp, [x[:, None].copy()], kern.size, dtype)
    assert bad_s == bad_v == -1
    for got, f in ((vector[:, 0], np.cos), (vector[:, 4], np.sin)):
        ref = f(x.astype(np.float64))
        ulps = np.abs(got - ref) / np.spacing(np.abs(ref).astype(dtype))
        assert ulps.max() <= 2.0, (f.__name__, x[np.argmax(ulps)], ulps.max())
    far = np.array([1.01 * limit, -3 * limit, 1e30, 2.0, 7e3], dtype)[:, None]
    scalar, vector, bad_s, bad_v = both(comp, [far], kern.size, dtype)
    assert bad_s == bad_v == -1
    np.testing.assert_array_equal(vector[:3], scalar[:3])


def test_llvm_vectorized_the_kernel():
    """The machine code works on whole 256-bit registers (ymm) and fuses multiply-adds, on a CPU with AVX2 and FMA."""
    from llvmlite import binding

    features = binding.get_host_cpu_features()
    if not (features.get("avx2") and features.get("fma")):
        pytest.skip("the CPU has no AVX2 / FMA")
    m = rne.Model.from_dh(random_links(np.random.default_rng(2718), 3, prismatic=False))   # no other test's kernel:
    comp = cache.of(m).compiled("rnea", force=True)                                      # compiled, not loaded
    comp.lanes_compile()
    asm = "".join(comp.module.lanes.inspect_asm().values())
    scalar = "".join(comp.module.rows.inspect_asm().values())
    assert len(re.findall(r"vfmadd\w*pd\s.*ymm", asm)) > 10
    assert len(re.findall(r"\bymm", asm)) > 100
    assert not re.findall(r"vfmadd\w*pd\s.*ymm", scalar)             # the scalar form: one state per instruction


def test_public_batches_take_the_vectorized_form_where_it_pays(rng, monkeypatch):
    """Once compiling the vectorized form pays, public batches on the batch path use it; results as before."""
    m = rne.models.craig3(viscous=5.0).replace()
    rne.compile(m, ["rnea"])
    comp = cache.of(m).compiled("rnea")
    monkeypatch.setattr(compiled, "_in_numba_cache", lambda dispatcher: False)
    monkeypatch.setattr(policy, "LANES_BASE", 1e9)                   # never pays: the scalar batch form
    q, qd, qdd = rng.normal(size=(3, 3000, m.n))
    before = rne.rnea(m, q, qd, qdd)
    assert not comp.has_lanes()
    monkeypatch.setattr(policy, "LANES_BASE", 0.0)
    monkeypatch.setattr(policy, "LANES_PER_OP", 0.0)
    after = rne.rnea(m, q, qd, qdd)
    assert comp.has_lanes()
    ref = rne.rnea(m, q, qd, qdd, kernel=False)
    assert np.abs(after - ref).max() < 1e-13 * np.abs(ref).max()
    assert np.abs(before - ref).max() < 1e-13 * np.abs(ref).max()
    small = rne.rnea(m, q[:5], qd[:5], qdd[:5])                      # a few states: the one-state entry point
    assert np.abs(small - before[:5]).max() < 1e-13 * np.abs(before).max()
    with pytest.raises(ValueError, match="NaN or inf"):
        bad = q.copy()
        bad[7, 2] = np.inf
        rne.rnea(m, bad, qd, qdd)


def test_a_singular_batch_reports_the_state_through_the_public_call(monkeypatch):
    monkeypatch.setattr(policy, "LANES_BASE", 0.0)
    monkeypatch.setattr(policy, "LANES_PER_OP", 0.0)
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    rne.compile(m, ["fd"])
    arg = np.zeros((200, 2))
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.forward_dynamics(m, arg, arg, arg)
    assert cache.of(m).compiled("fd").has_lanes()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_named_robots_vectorized_equal_the_scalar_batch(name, rng):
    from rne.models import robots

    if name not in robots.available():
        pytest.skip(f"{name} is not installed (example-robot-data)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = rne.models.load(name)
    store = cache.of(m)
    for kind in KINDS:
        for dtype, tol in ((np.float64, 1e-12), (np.float32, 1e-4)):
            comp, kern = store.compiled(kind, dtype, force=True), store.get(kind, dtype)
            args = batch(comp, kern, m, 101, dtype, rng)
            scalar, vector, bad_s, bad_v = both(comp, args, kern.size, dtype)
            assert bad_s == bad_v == -1
            assert np.abs(vector - scalar).max() / np.abs(scalar).max() < tol, (name, kind, dtype)


def test_sums_of_products_are_one_fused_multiply_add_each(rng):
    """On vector lanes every sum with a product operand is a fused multiply-add, its signs right, also where the
    product is used again (the product is then computed once more for its other use); the code run through
    LLVM's JIT against NumPy."""
    import ctypes

    from llvmlite import binding, ir

    from rne.codegen.emit import live_nodes
    from rne.codegen.trace import Graph

    g = Graph()
    x, y, z = g.input("q", 3)
    p = x * y
    outputs = [p + z, z - p, p - z, -p - z, (-x) * y + z, x * 2.5 + y, 0.5 - p, p, z * 3.0 - p, x * z - y * z]
    sums = sum(g.nodes[k][0] in ("add", "sub", "offset") for k in live_nodes(g, outputs))
    lanes, fp = 4, ir.VectorType(ir.DoubleType(), 4)
    module = ir.Module()
    ptr = ir.PointerType(fp)
    fn = ir.Function(module, ir.FunctionType(ir.VoidType(), [ptr, ptr]), "sums")
    builder = ir.IRBuilder(fn.append_basic_block())
    at = lambda base, i: builder.gep(base, [ir.Constant(ir.IntType(64), i)])              # noqa: E731
    llvm._emit_llvm(builder, g, outputs, ["q"], lambda group, i: builder.load(at(fn.args[0], i)),
                    lambda j, v: builder.store(v, at(fn.args[1], j)), fp, flags=("contract",), far=[])
    builder.ret_void()
    text = str(module)
    assert not re.findall(r"= (?:fadd|fsub) ", text)                     # every sum fused with its product
    assert len(re.findall(r"call .*@\"?llvm\.fma", text)) == sums == 6   # a sum of two products: one fused
    binding.initialize_native_target()
    binding.initialize_native_asmprinter()
    machine = binding.Target.from_default_triple().create_target_machine()
    engine = binding.create_mcjit_compiler(binding.parse_assembly(text), machine)
    engine.finalize_object()
    run = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(engine.get_function_address("sums"))
    q = rng.normal(size=(3, lanes))
    out = np.empty((len(outputs), lanes))
    run(q.ctypes.data, out.ctypes.data)
    a, b, c = q
    want = [a * b + c, c - a * b, a * b - c, -a * b - c, -a * b + c, 2.5 * a + b, 0.5 - a * b, a * b, 3 * c - a * b,
            a * c - b * c]
    np.testing.assert_allclose(out, want, rtol=1e-15, atol=1e-15)
