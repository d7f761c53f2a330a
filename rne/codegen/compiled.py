"""The compiled tier: a kernel's graph as machine code, through numba (``pip install 'rne[fast]'``).

The traced graph (`rne.codegen.trace`) is emitted as LLVM IR -- one
instruction per node -- inside a numba *intrinsic*, so numba's compiler only
types a few-line wrapper and LLVM compiles the straight-line body directly:
the 44-joint Talos's forward dynamics (14,000 operations) compiles in under
two seconds, where writing it as Python source for numba's front end takes
minutes.  The arithmetic is the Python-float kernel's, operation for
operation; only the sines and cosines of the joint angles are the tier's own
(`sincos`: inline, a sine and cosine pair for the price of one library call,
within 2 units in the last place of the library's), so results agree with
the pure path to about 1e-15 relative, not to the last bit.

Each kernel becomes a small generated module (`_MODULE`) with

* ``state`` -- one state: arrays in, the results written into ``out``;
  False when a pivot of the mass matrix vanished;
* ``one`` -- one state, checked finite, results written into ``out``;
* ``c_one`` -- ``one`` behind a C signature (float64 only), for the one-call
  entry point `rne.codegen.entry`;
* ``rows`` / ``rows_parallel`` -- a batch laid out state by state ``(N, k)``
  (the user's own layout, no transposes), serial or over the cores;
* ``lanes`` / ``lanes_parallel`` -- the same batch vectorized across states:
  the graph emitted once more on LLVM vectors (`lanes_intrinsic`), `WIDTH`
  states per instruction, branch-free (a vanishing pivot is a bit per state
  reported after the block), additions and multiplications fused; compiled
  on first use, where the batches seen have paid for it
  (`rne.codegen.policy.lanes_pay`).

Compile cost is handled like a real tool:

* the modules and numba's machine code are cached on disk, keyed by the
  model's content, the kind, its options, the dtype, the source of the whole
  package and the versions of Python, NumPy, numba and llvmlite (`digest`;
  a model's name is not part of it and never enters the generated text), so
  a second process loads them without compiling: `rne.codegen.diskcache`
  (private, verified against a manifest of digests, bounded);
* after a ``fork`` (``multiprocessing``'s default on Linux) batches in the
  child run on one core (`parallel_ok`): numba's OpenMP threading layer does
  not survive a fork, and a child that started parallel work would hang.
  ``NUMBA_THREADING_LAYER=workqueue`` (or ``tbb``), or the ``spawn`` /
  ``forkserver`` start methods, keep the child's batches parallel.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
from pathlib import Path

import numpy as np

from .diskcache import LOCK, CacheWarning, cache_dir, env_count, load_module, on_disk, seal

__all__ = ["available", "loaded", "on_disk", "cache_dir", "Compiled", "compile_kernel", "load_module", "CacheWarning",
           "digest", "parallel_ok"]

_LOCK = LOCK
#: Graph builders of the kernels being compiled in this process, by digest.
_GRAPHS = {}
#: Parallel calls go one at a time: numba's default thread pool is not re-entrant.
PARALLEL_LOCK = threading.Lock()
_FORKED = []


def _forked():
    _FORKED.append(True)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forked)


def parallel_ok():
    """Whether batches may run over the cores: not in a child forked from this process (see above)."""
    if not _FORKED:
        return True
    return os.environ.get("NUMBA_THREADING_LAYER", "").strip().lower() in ("workqueue", "tbb")


def available():
    """numba is importable (the ``fast`` extra is installed)."""
    return importlib.util.find_spec("numba") is not None


def loaded():
    """numba is imported in this process (compiling no longer pays its import)."""
    return "numba" in sys.modules


def _source_version(root=None):
    """A hash of everything that shapes generated code: every source file of the package and the tools' versions.

    The whole installed package is hashed (``rne/**/*.py``, in path order,
    each file's path and bytes), not a list of the modules believed to take
    part: a kernel, a simulation step or a loop is generated from the
    algorithms, the tracer, the emitter, the integrators' tableaux, the
    transforms and the model, and any of them may change in an upgrade.
    Python's, NumPy's, numba's and llvmlite's versions complete the key.
    """
    root = Path(root or Path(__file__).resolve().parents[1])
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    import llvmlite
    import numba

    h.update(f"{sys.version} numpy {np.__version__} numba {numba.__version__} "
             f"llvmlite {llvmlite.__version__}".encode())
    return h.hexdigest()


_VERSION = []


def code_version():
    """A hash of the package's source and the versions of Python, NumPy, numba and llvmlite: part of every cache key."""
    if not _VERSION:
        _VERSION.append(_source_version())
    return _VERSION[0]


def digest(constants, kind, dtype, gravity, options):
    """The cache key of a kernel: the model's numbers, the kind, its options, dtype, code version."""
    text = repr((constants, kind, np.dtype(dtype).str, gravity, options, code_version()))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# ------------------------------------------------------------------ sines and cosines
def _sincos_constants():
    """Cody-Waite pieces of pi/2 and Taylor coefficients for `sincos`.

    ``pi/2 = P1 + P2 + P3``: P1 and P2 carry 33 significant bits each, so
    ``n * P1`` and ``n * P2`` are exact for ``|n| < 2**20``; the reduced
    angle ``r = x - n pi/2`` is then accurate to a unit in the last place
    for ``|x| <= SINCOS_LIMIT``.  On ``|r| <= pi/4`` the Taylor series of
    sine through ``r**15`` and of cosine through ``r**16`` leave truncation
    errors below 7e-17, under half a unit in the last place.
    """
    from decimal import Decimal, getcontext
    from math import factorial, ldexp

    getcontext().prec = 60
    half_pi = Decimal("3.14159265358979323846264338327950288419716939937510582097494") / 2
    p1 = ldexp(int(half_pi * 2**32), -32)
    p2 = ldexp(int((half_pi - Decimal(p1)) * 2**65), -65)
    p3 = float(half_pi - Decimal(p1) - Decimal(p2))
    sine = [(-1) ** k / factorial(2 * k + 1) for k in range(1, 8)]          # r^3 ... r^15
    cosine = [(-1) ** k / factorial(2 * k) for k in range(2, 9)]           # r^4 ... r^16
    return float(1 / half_pi), (p1, p2, p3), sine, cosine


#: Beyond this angle [rad] `sincos` calls the C library (n would pass 2**19).
SINCOS_LIMIT = 5.0e5


def sincos(builder, x, fp, far=None):
    """Emit ``(sin x, cos x)`` for a double ``x``: reduction to ``|r| <= pi/4``, two polynomials, the quadrant.

    Both from one reduction, inline, so the straight-line kernel around it
    keeps its registers (a library call clobbers them all); ``|x| >
    SINCOS_LIMIT`` (never a joint angle) takes ``llvm.sin`` / ``llvm.cos``.

    ``fp`` is ``double`` or a vector of doubles (`lanes_intrinsic`), and
    then the body is branch-free and call-free: the quadrant's bits are read
    from the float ``n + 1.5 * 2**52`` (AVX2 converts no double vector to
    integers) and a far angle's lane is not computed here but flagged: its
    mask (i1 per lane) is appended to the list ``far`` and the caller runs
    that state through the scalar kernel.
    """
    from llvmlite import ir

    inv, (p1, p2, p3), sine, cosine = _SINCOS
    const = lambda v: _splat(fp, v)                                        # noqa: E731
    vector = isinstance(fp, ir.VectorType)
    i64 = ir.VectorType(ir.IntType(64), fp.count) if vector else ir.IntType(64)
    rint = _intrinsic(builder.module, "llvm.rint", fp)
    fabs = _intrinsic(builder.module, "llvm.fabs", fp)
    big = builder.fcmp_unordered(">", builder.call(fabs, [x]), const(SINCOS_LIMIT))
    n = builder.select(big, const(0.0), builder.call(rint, [builder.fmul(x, const(inv))]))
    r = builder.fsub(builder.fsub(builder.fsub(x, builder.fmul(n, const(p1))), builder.fmul(n, const(p2))),
                     builder.fmul(n, const(p3)))
    z = builder.fmul(r, r)

    def horner(coefficients):
        acc = const(coefficients[-1])
        for c in reversed(coefficients[:-1]):
            acc = builder.fadd(const(c), builder.fmul(z, acc))
        return acc

    s = builder.fadd(r, builder.fmul(builder.fmul(r, z), horner(sine)))
    c = builder.fadd(builder.fsub(const(1.0), builder.fmul(const(0.5), z)),
                     builder.fmul(builder.fmul(z, z), horner(cosine)))
    if vector:                                       # |n| < 2**20: its low bits in the mantissa of n + 1.5 2**52
        k = builder.bitcast(builder.fadd(n, const(6755399441055744.0)), i64)
    else:
        k = builder.fptosi(n, i64)
    odd = builder.icmp_unsigned("!=", builder.and_(k, _splat(i64, 1)), _splat(i64, 0))
    neg = builder.icmp_unsigned("!=", builder.and_(k, _splat(i64, 2)), _splat(i64, 0))
    s, c = builder.select(odd, c, s), builder.select(odd, builder.fneg(s), c)
    s, c = builder.select(neg, builder.fneg(s), s), builder.select(neg, builder.fneg(c), c)
    if vector:
        far.append(big)
        return s, c
    here, far = builder.block, builder.append_basic_block("sincos_far")
    join = builder.append_basic_block("sincos_join")
    builder.cbranch(big, far, join)
    builder.position_at_end(far)
    s_far = builder.call(_intrinsic(builder.module, "llvm.sin", fp), [x])
    c_far = builder.call(_intrinsic(builder.module, "llvm.cos", fp), [x])
    builder.branch(join)
    builder.position_at_end(join)
    out = []
    for near, away in ((s, s_far), (c, c_far)):
        phi = builder.phi(fp)
        phi.add_incoming(near, here)
        phi.add_incoming(away, far)
        out.append(phi)
    return tuple(out)


def _intrinsic(module, name, fp):
    """The one-operand LLVM intrinsic ``name`` (``'llvm.fabs'`` ...) on ``fp``, a scalar or vector type."""
    from llvmlite import ir

    if not isinstance(fp, ir.VectorType):
        return module.declare_intrinsic(name, [fp])
    symbol = f"{name}.v{fp.count}{'f64' if fp.element == ir.DoubleType() else 'f32'}"
    try:
        return module.get_global(symbol)
    except KeyError:
        return ir.Function(module, ir.FunctionType(fp, [fp]), name=symbol)


def _splat(ty, v):
    """The constant ``v`` of type ``ty``: a scalar, or ``v`` in every lane of a vector type."""
    from llvmlite import ir

    if isinstance(ty, ir.VectorType):
        return ir.Constant(ty, [v] * ty.count)
    return ir.Constant(ty, v)


_SINCOS = _sincos_constants()


# ------------------------------------------------------------------ LLVM emission
def _emit_llvm(builder, graph, outputs, signature, load, store, fp, callees=None, flags=(), far=None):
    """Write the live graph as LLVM instructions; return the all-pivots-positive flag (i1, or i1 per lane).

    Parameters
    ----------
    builder : llvmlite.ir.IRBuilder
    graph, outputs, signature
        The kernel (`rne.codegen.trace`).
    load : callable
        ``load(group, i)``: the value of input scalar ``i`` of a group.
    store : callable
        ``store(j, value)``: write output ``j``.
    fp : llvmlite.ir.Type
        The floating-point type, or a vector of it: one state per lane (`lanes`).
    callees : dict, optional
        ``{name: (graph, outputs, signature)}`` of the kernels the graph
        invokes (`rne.codegen.trace.Graph.invoke`); each becomes an internal
        function of the module, defined once, called with stack buffers
        (scalar ``fp`` only).
    flags : tuple of str
        Fast-math flags of the additions and multiplications (``'contract'``:
        LLVM may fuse them, a rounding step less).
    far : list, optional
        Vector ``fp``: receives the masks of the lanes whose angle is beyond
        `SINCOS_LIMIT` (their results are not computed; see `sincos`).
    """
    from llvmlite import ir

    from .emit import live_nodes
    from .trace import Sym

    i1 = ir.IntType(1)
    module = builder.module

    def declare(name):
        return _intrinsic(module, name, fp)

    live = live_nodes(graph, outputs)
    vector = isinstance(fp, ir.VectorType)
    if vector:
        i1 = ir.VectorType(i1, fp.count)
    vals, ok, pairs = {}, _splat(i1, 1), {}
    group = {g: k for k, g in enumerate(signature)}
    zero, one = _splat(fp, 0.0), _splat(fp, 1.0)
    double = ir.DoubleType()

    def ref(a):
        if isinstance(a, Sym):
            v = vals[a.index]
            return builder.fneg(v) if a.sign < 0 else v
        return _splat(fp, float(a))

    def trig(x):
        """(sin x, cos x): `sincos` on doubles; float lanes widened to doubles and back."""
        if fp == double or (vector and fp.element == double):
            return sincos(builder, x, fp, far)
        wide = ir.VectorType(double, fp.count)
        return tuple(builder.fptrunc(v, fp) for v in sincos(builder, builder.fpext(x, wide), wide, far))

    for k in sorted(live):
        op, args = graph.nodes[k]
        if op == "input":
            vals[k] = load(group[args[0]], args[1])
        elif op in ("add", "offset"):
            vals[k] = builder.fadd(ref(args[0]), ref(args[1]), flags=flags)
        elif op == "sub":
            vals[k] = builder.fsub(ref(args[0]), ref(args[1]), flags=flags)
        elif op in ("mul", "scale"):
            vals[k] = builder.fmul(ref(args[0]), ref(args[1]), flags=flags)
        elif op in ("div", "rdiv"):
            vals[k] = builder.fdiv(ref(args[0]), ref(args[1]))
        elif op in ("cos", "sin") and (vector or isinstance(fp, ir.DoubleType)):
            key = (args[0].index, args[0].sign) if isinstance(args[0], Sym) else float(args[0])
            if key not in pairs:                                   # the sine and cosine of an angle: once
                pairs[key] = trig(ref(args[0]))
            vals[k] = pairs[key][op == "cos"]
        elif op in ("cos", "sin"):
            vals[k] = builder.call(declare(f"llvm.{op}"), [ref(args[0])])
        elif op in ("gt0", "lt0"):
            c = builder.fcmp_ordered(">" if op == "gt0" else "<", ref(args[0]), zero)
            vals[k] = builder.select(c, one, zero)
        elif op == "absmax":
            fabs = declare("llvm.fabs")
            acc = builder.call(fabs, [ref(args[0])])
            for a in args[1:]:
                b = builder.call(fabs, [ref(a)])
                acc = builder.select(builder.fcmp_ordered(">", b, acc), b, acc)
            vals[k] = acc
        elif op == "pivot":
            d = ref(args[0])
            ok = builder.and_(ok, builder.fcmp_ordered(">", d, ref(args[1])))
            vals[k] = d
        elif op == "invoke" and not vector:
            (name, sizes, nout, _), flat = args[0], [ref(a) for a in args[1:]]
            fn = _callee(module, name, callees[name], fp)
            buffers, at = [], 0
            for size in (*sizes, nout):
                buf = _entry_alloca(builder, ir.ArrayType(fp, size))
                buffers.append(buf)
                if len(buffers) <= len(sizes):
                    for i in range(size):
                        builder.store(flat[at + i], builder.gep(buf, [ir.Constant(ir.IntType(32), 0),
                                                                      ir.Constant(ir.IntType(32), i)]))
                    at += size
            ptr = ir.PointerType(fp)
            ok = builder.and_(ok, builder.call(fn, [builder.bitcast(b, ptr) for b in buffers]))
            vals[k] = buffers[-1]
        elif op == "result":
            buf = vals[args[0].index]
            vals[k] = builder.load(builder.gep(buf, [ir.Constant(ir.IntType(32), 0),
                                                     ir.Constant(ir.IntType(32), args[1])]))
        else:  # pragma: no cover - every traced operation is listed above
            raise ValueError(f"cannot emit operation {op!r}")
    for j, v in enumerate(outputs):
        store(j, ref(v))
    return ok


def _entry_alloca(builder, ty):
    """A stack buffer allocated in the function's entry block (once per function, not per loop trip)."""
    from numba.core import cgutils

    return cgutils.alloca_once(builder, ty)


def _callee(module, name, kernel, fp):
    """The internal function ``i1 name(fp* inputs..., fp* out)`` of a kernel, defined once in ``module``."""
    from llvmlite import ir

    graph, outputs, signature = kernel
    symbol = f"rne_{name}_{id(graph):x}"
    try:
        return module.get_global(symbol)
    except KeyError:
        pass
    ptr = ir.PointerType(fp)
    fn = ir.Function(module, ir.FunctionType(ir.IntType(1), [ptr] * (len(signature) + 1)), name=symbol)
    fn.linkage = "internal"
    builder = ir.IRBuilder(fn.append_basic_block("entry"))
    args = fn.args

    def load(g, i):
        return builder.load(builder.gep(args[g], [ir.Constant(ir.IntType(64), i)]))

    def store(j, v):
        builder.store(v, builder.gep(args[-1], [ir.Constant(ir.IntType(64), j)]))

    builder.ret(_emit_llvm(builder, graph, outputs, signature, load, store, fp))
    return fn


def intrinsic(key, ninputs):
    """The numba intrinsic ``k(*inputs, out) -> bool`` of the kernel registered under ``key``.

    Inputs are arrays (a group of scalars each) or plain numbers (a group
    of one).  The code is generated from the graph only when numba compiles
    a caller -- never when the caller's machine code is loaded from the cache.
    """
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic as numba_intrinsic

    def typer(typingctx, *arrays):
        def codegen(context, builder, signature, args):
            graph, outputs, sig, callees = _GRAPHS[key]()
            kinds = signature.args
            arrs = [context.make_array(t)(context, builder, v) if isinstance(t, types.Array) else v
                    for t, v in zip(kinds, args)]
            intp = context.get_value_type(types.intp)

            def pointer(k, i):                           # element i of array k, any layout
                return cgutils.get_item_pointer(context, builder, kinds[k], arrs[k], [ir.Constant(intp, i)])

            def load(k, i):
                return builder.load(pointer(k, i)) if isinstance(kinds[k], types.Array) else arrs[k]

            out = len(arrs) - 1
            fp = ir.FloatType() if kinds[out].dtype == types.float32 else ir.DoubleType()
            return _emit_llvm(builder, graph, outputs, sig, load, lambda j, v: builder.store(v, pointer(out, j)), fp,
                              callees)

        return types.boolean(*arrays), codegen

    params = ", ".join(f"a{k}" for k in range(ninputs + 1))
    ns = {"typer": typer}
    exec(f"def k(typingctx, {params}):\n    return typer(typingctx, {params})\n", ns)   # numba wants named parameters
    return numba_intrinsic(ns["k"])


#: States per vector instruction of the `lanes` form, by dtype: a 256-bit register (AVX2) of float64 or
#: float32 lanes, twice over -- two independent vectors per operation hide the latency of the fused
#: multiply-adds (measured with ``benchmarks/bench_roofline.py``).
WIDTH = {"float64": 8, "float32": 16}


def lanes_intrinsic(key, ninputs, width):
    """The numba intrinsic ``k(*inputs, OUT, j) -> int64`` of the kernel under ``key``, ``width`` states at once.

    The kernel's graph emitted once more, on vectors of ``width`` lanes: state
    ``j + l`` in lane ``l``.  Inputs are ``(N, size)`` arrays (one row per
    state, gathered into lanes) or ``(size,)`` arrays and plain numbers
    shared by the batch (gravity, broadcast to every lane); the results of
    states ``j .. j + width - 1`` are scattered into the rows of ``OUT``.
    The body is branch-free over the lanes: a vanishing pivot does not
    stop it, it sets its lane's bit of the mask returned (bit ``l``), and a
    joint angle beyond `SINCOS_LIMIT` sets bit ``width + l`` (that state's
    results are left to the scalar kernel); 0: every state done.  Additions
    and multiplications may be fused (``contract``).
    """
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic as numba_intrinsic

    def typer(typingctx, *arrays):
        def codegen(context, builder, signature, args):
            graph, outputs, sig, _ = _GRAPHS[key]()
            kinds = signature.args[:-1]
            arrs = [context.make_array(t)(context, builder, v) if isinstance(t, types.Array) else v
                    for t, v in zip(kinds, args)]
            j = args[-1]
            intp = context.get_value_type(types.intp)
            out = len(arrs) - 1
            element = ir.FloatType() if kinds[out].dtype == types.float32 else ir.DoubleType()
            fp = ir.VectorType(element, width)
            rows = [builder.add(j, ir.Constant(intp, lane)) for lane in range(width)]

            def pointer(k, lane, i):
                index = [rows[lane], ir.Constant(intp, i)] if kinds[k].ndim == 2 else [ir.Constant(intp, i)]
                return cgutils.get_item_pointer(context, builder, kinds[k], arrs[k], index)

            def load(k, i):
                if not isinstance(kinds[k], types.Array) or kinds[k].ndim == 1:
                    x = builder.load(pointer(k, 0, i)) if isinstance(kinds[k], types.Array) else arrs[k]
                    return _broadcast(builder, x, fp)
                v = ir.Constant(fp, ir.Undefined)
                for lane in range(width):
                    v = builder.insert_element(v, builder.load(pointer(k, lane, i)), ir.Constant(ir.IntType(32), lane))
                return v

            def store(i, v):
                for lane in range(width):
                    builder.store(builder.extract_element(v, ir.Constant(ir.IntType(32), lane)), pointer(out, lane, i))

            far = []
            ok = _emit_llvm(builder, graph, outputs, sig, load, store, fp, flags=("contract",), far=far)
            bits, i64 = ir.IntType(width), ir.IntType(64)
            failed = builder.zext(builder.xor(builder.bitcast(ok, bits), ir.Constant(bits, (1 << width) - 1)), i64)
            for mask in far:
                failed = builder.or_(failed, builder.shl(builder.zext(builder.bitcast(mask, bits), i64),
                                                         ir.Constant(i64, width)))
            return failed

        return types.int64(*arrays), codegen

    params = ", ".join(f"a{k}" for k in range(ninputs + 2))
    ns = {"typer": typer}
    exec(f"def k(typingctx, {params}):\n    return typer(typingctx, {params})\n", ns)
    return numba_intrinsic(ns["k"])


def _broadcast(builder, x, fp):
    """The scalar ``x`` in every lane of the vector type ``fp``."""
    from llvmlite import ir

    v = builder.insert_element(ir.Constant(fp, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(fp, ir.Undefined), ir.Constant(ir.VectorType(ir.IntType(32), fp.count),
                                                                                  [0] * fp.count))


#: The most generated modules the default policy loads into one process (``RNE_MAX_MODULES``).  numba
#: keeps a module's machine code for the life of the process (about 7 MiB a kernel, also after its model
#: is dropped), so beyond this the policy compiles nothing more and the pure path serves, with one
#: `CacheWarning`; `rne.compile`, ``RNE_BACKEND=numba`` and the simulations' loops are not bounded.
MAX_MODULES = env_count("RNE_MAX_MODULES", 256)


def room():
    """Whether the default policy may load another generated module into this process (`MAX_MODULES`)."""
    if _LOADED[0] < MAX_MODULES:
        return True
    if not _LOADED[1]:
        import warnings

        _LOADED[1] = True
        warnings.warn(f"rne has loaded {MAX_MODULES} compiled modules in this process (RNE_MAX_MODULES); "
                      "further kernels take the pure path unless compiled explicitly (rne.compile)",
                      CacheWarning, stacklevel=4)
    return False


_LOADED = [0, False]                                     # modules loaded by compile_kernel, warned


def release(names):
    """Drop generated modules from ``sys.modules`` (their graphs too): no live model uses them any more.

    The disk cache keeps them: a later model of the same numbers loads them
    again in milliseconds.  (`rne.codegen.cache` calls it when a model is
    dropped, with the modules no other live model uses.)
    """
    with _LOCK:
        for name in names:
            sys.modules.pop(name, None)
            _GRAPHS.pop(name.removeprefix("rne_kernel_"), None)


def register(key, build):
    """Register the graph builder of a generated module: ``build() -> (graph, outputs, signature, callees)``."""
    _GRAPHS[key] = build


# ------------------------------------------------------------------ the generated module
_MODULE = '''"""rne compiled kernel {key}.  Generated; safe to delete."""
import numpy as np
from numba import njit, cfunc, carray, prange, boolean, int32, int64, {ty}
from numba.types import CPointer
from rne.codegen.compiled import intrinsic, lanes_intrinsic

_k = intrinsic("{key}", {ninputs})
_v = lanes_intrinsic("{key}", {ninputs}, {width})
W = {width}
A, A2, M = {ty}[:], {ty}[:, :], {ty}[:, ::1]


@njit(boolean({state_types}, A), cache={cache}, nogil=True)
def state({state_args}, out):
    return _k({state_args}, out)


@njit(boolean({state_types}, A), cache={cache}, nogil=True)
def one({state_args}, out):
{checks}    return state({state_args}, out)


@njit(boolean({few_types}, M), cache={cache}, nogil=True)
def few({rows_args}, OUT):
{few_checks}    for j in range(OUT.shape[0]):
        if not one({rows_each}, OUT[j]):
            return False
    return True


@njit(int64({rows_types}, M), cache={cache}, nogil=True)
def rows({rows_args}, OUT):
    for j in range(OUT.shape[0]):
        if not state({rows_each}, OUT[j]):
            return j
    return -1


@njit(cache={cache}, nogil=True, parallel=True)
def rows_parallel({rows_args}, OUT):
    ok = np.empty(OUT.shape[0], np.bool_)
    for j in prange(OUT.shape[0]):
        ok[j] = state({rows_each}, OUT[j])
    for j in range(OUT.shape[0]):
        if not ok[j]:
            return j
    return -1


@njit(cache={cache}, nogil=True)
def _first(failed, j):
    while not failed & 1:
        failed >>= 1
        j += 1
    return j


@njit(cache={cache}, nogil=True, inline="always")
def _lanes({rows_args}, OUT, j):
    """States j .. j + W - 1: the bits of the lanes whose pivot vanished (a last, partial block padded)."""
    n = OUT.shape[0] - j
    if n >= W:
        {lane_args}, Y, at = {rows_args}, OUT, j
    else:
{tail_copies}        Y, at = np.empty((W, OUT.shape[1]), OUT.dtype), np.intp(0)
    failed = _v({lane_args}, Y, at)
    if n < W:
        for lane in range(n):
            for i in range(OUT.shape[1]):
                OUT[j + lane, i] = Y[lane, i]
        failed &= ((1 << n) - 1) * ((1 << W) + 1)
    if failed >> W:
        failed = _far({rows_args}, OUT, j, failed)
    return failed


@njit(cache={cache}, nogil=True)
def _far({rows_args}, OUT, j, failed):
    """The states of a block with a far joint angle through the scalar kernel: the block's pivot bits."""
    far = failed >> W
    failed &= (1 << W) - 1
    for lane in range(W):
        if far >> lane & 1:
            at = j + lane
            if state({rows_at}, OUT[at]):
                failed &= ~(1 << lane)
            else:
                failed |= 1 << lane
    return failed


@njit(cache={cache}, nogil=True)
def lanes({rows_args}, OUT):
    for j in range(0, OUT.shape[0], W):
        failed = _lanes({rows_args}, OUT, j)
        if failed:
            return _first(failed, j)
    return -1


@njit(cache={cache}, nogil=True, parallel=True)
def lanes_parallel({rows_args}, OUT):
    blocks = (OUT.shape[0] + W - 1) // W
    failed = np.zeros(blocks, np.int64)
    for b in prange(blocks):
        failed[b] = _lanes({rows_args}, OUT, b * W)
    for b in range(blocks):
        if failed[b]:
            return _first(failed[b], b * W)
    return -1
{entry}'''

#: float64 modules also give `one` a C entry, for `rne.codegen.entry`: 1 when ``out`` was written and is
#: finite, else 0 (then the caller's checked path takes the call and names what went wrong).
_ENTRY = '''

@njit(boolean(A), cache={cache}, nogil=True)
def finite(out):
    for x in out:
        if not np.isfinite(x):
            return False
    return True


@cfunc(int32(CPointer(CPointer(float64)), CPointer(float64)), cache={cache})
def c_one(inputs, out):
    result = carray(out, ({size},))
    return 1 if one({carrays}, result) and finite(result) else 0
'''


class Compiled:
    """One kernel as machine code.

    Attributes
    ----------
    one : callable
        ``one(*arrays, out) -> bool``: one state, the results written into
        ``out``; TypeError for anything but 1-D arrays of the kernel's dtype,
        False for arrays of the wrong size, a non-finite input or a vanishing
        pivot.  (Allocating ``out`` in Python is cheaper than returning a new
        array from compiled code.)
    one_checked : callable
        The same machine code called without numba's type dispatch (0.15 us
        less per call): the caller must pass 1-D arrays of the kernel's
        dtype, nothing else.
    few_checked : callable
        ``few_checked(*arrays, out) -> bool``: `one` over the rows of 2-D
        arrays ``(N, size)`` (any layout), results into ``out`` ``(N,
        nout)``; False for any row `one` refuses or a mismatch in ``N``;
        without type dispatch, as `one_checked`.
    scalar_rows : callable
        ``scalar_rows(*states, out) -> int``: a batch state by state, each
        input ``(N, size)`` (gravity, when an input, ``(3,)``), results into
        ``out`` ``(N, nout)``; the first state whose pivot vanished, or -1.
        (`rows` and `rows_parallel` are methods: a batch through this or the
        vectorized `lanes`.)
    c_one : numba CFunc or None
        ``int c_one(double **inputs, double *out)``: `one` for C callers,
        0 also for a result that overflowed (not finite); its address
        ``c_one.address`` (float64 kernels; None for float32).
    sizes : tuple of int
        The number of scalars of each input.
    cached : bool
        Loaded from or written to the disk cache (else compiled in memory).
    """

    def __init__(self, module, cached, sizes):
        self.module, self.cached, self.sizes = module, cached, tuple(sizes)
        self.c_one = getattr(module, "c_one", None)
        self.one = module.one
        # the machine code behind the dispatchers, without their type resolution: only for callers that
        # have checked the arguments themselves (float64 arrays of the right dimension)
        self.one_checked, self.few_checked, self.scalar_rows = (machine_code(module.one), machine_code(module.few),
                                                                machine_code(module.rows))
        self.key = module.__name__.removeprefix("rne_kernel_")
        self.ops, self._lanes, self._spent = 0, None, 0.0

    def rows(self, *arrays):
        """A batch, ``rows(*states, out) -> int``: `lanes` from `rne.codegen.policy.LANES_MIN` states on, where
        it has paid its compile (`rne.codegen.policy.lanes_pay`), else `scalar_rows`."""
        if arrays[-1].shape[0] >= LANES_MIN() and self.use_lanes(arrays[-1].shape[0]):
            return self.lanes(*arrays)
        return self.scalar_rows(*arrays)

    def has_lanes(self):
        """Whether the vectorized form is compiled (or loaded) in this process."""
        return self._lanes is not None

    def use_lanes(self, N):
        """Whether a batch of ``N`` states takes the vectorized form: compiled, or compiling it pays now."""
        if self._lanes is not None:
            return True
        from . import policy

        self._spent += N * self.ops * policy.SAVED_PER_OP
        if not policy.lanes_pay(self._spent, self.ops, _in_numba_cache(self.module.lanes)):
            return False
        self.lanes_compile()
        return True

    def lanes_compile(self):
        """Compile (or load) the vectorized form now; returns the seconds it took."""
        import time

        start = time.perf_counter()
        if self._lanes is None:
            self._lanes = self._lazy(self.module.lanes, self.module.rows.signatures[0])
        return time.perf_counter() - start

    def rows_parallel(self, *arrays):
        """`rows` over the cores (`lanes_parallel` where `rows` takes `lanes`); compiled on first use, after which
        the cache entry is sealed anew."""
        if arrays[-1].shape[0] >= LANES_MIN() and self.use_lanes(arrays[-1].shape[0]):
            return self.lanes_parallel(*arrays)
        fresh = not self.module.rows_parallel.signatures
        result = self.module.rows_parallel(*arrays)
        if fresh:
            seal(self.key)
        return result

    def lanes(self, *arrays):
        """`rows` vectorized across states: `WIDTH` states per instruction (the `lanes_intrinsic` form).

        The same arguments and result as `rows`; the results agree with it to
        rounding (fused multiply-adds), the state named for a vanishing pivot
        is the same.  Compiled on first use (the types of `rows`), after
        which the cache entry is sealed anew.
        """
        if self._lanes is None:
            self.lanes_compile()
        return self._lanes(*arrays)

    def lanes_parallel(self, *arrays):
        """`lanes` over the cores, blocks of `WIDTH` states per task; compiled on first use."""
        fresh = not self.module.lanes_parallel.signatures
        result = self.module.lanes_parallel(*arrays)
        if fresh:
            seal(self.key)
        return result

    def _lazy(self, dispatcher, signature):
        fresh = not dispatcher.signatures
        dispatcher.compile(signature)
        if fresh:
            seal(self.key)
        return machine_code(dispatcher)


def LANES_MIN():
    """`rne.codegen.policy.LANES_MIN`, read at the call (a test or benchmark may move it)."""
    from . import policy

    return policy.LANES_MIN


def _in_numba_cache(dispatcher):
    """Whether numba's disk cache holds machine code of ``dispatcher`` (loading it then costs milliseconds)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).exists()
    except (AttributeError, TypeError):
        return False


def machine_code(dispatcher):
    """A numba dispatcher's compiled function without its type dispatch (0.15 us less per call), else itself.

    Reads numba internals (``overloads[signature].entry_point``; ``disable_compile``, after which other
    argument types raise TypeError); where a numba release has renamed them, the dispatcher itself serves,
    with one `rne.codegen.entry.InternalsWarning`.
    """
    try:
        dispatcher.disable_compile()
        return _internal_entry_point(dispatcher)
    except (AttributeError, KeyError, IndexError, TypeError) as err:
        _warn_internals(f"numba's dispatcher internals are not as expected ({err!r}); compiled calls go "
                        "through numba's public dispatch")
        return dispatcher


def _internal_entry_point(dispatcher):
    return dispatcher.overloads[dispatcher.signatures[0]].entry_point


_WARNED_INTERNALS = []


def _warn_internals(message):
    if not _WARNED_INTERNALS:
        import warnings

        from .entry import InternalsWarning

        _WARNED_INTERNALS.append(message)
        warnings.warn(message, InternalsWarning, stacklevel=3)


def compile_kernel(kernel, key, per_state, sizes, dtype, label):
    """Compile (or load from the cache) a `rne.codegen.kernels.Kernel`.

    Parameters
    ----------
    kernel : Kernel
        Its graph is traced only if numba has to compile.
    key : str
        Its `digest`.
    per_state : list of bool
        Per input group: one value per state (True) or shared by the batch
        (gravity, False).
    sizes : list of int
        Per input group, its number of scalars.
    dtype : numpy dtype
        float64 or float32.
    label : str
        What the kernel is (kind and model), for messages only: it never
        enters the generated text (a model's name is data, not code).

    Returns
    -------
    Compiled
    """
    ty = {"f8": "float64", "f4": "float32"}[np.dtype(dtype).str[1:]]
    ninputs = len(per_state)
    names = [f"a{k}" for k in range(ninputs)]
    rows_names = [n.upper() if s else n for n, s in zip(names, per_state)]
    fields = dict(
        key=key, ty=ty, ninputs=ninputs, size=kernel.size,
        state_types=", ".join(["A"] * ninputs), state_args=", ".join(names),
        rows_types=", ".join("M" if s else "A" for s in per_state), rows_args=", ".join(rows_names),
        few_types=", ".join("A2" if s else "A" for s in per_state),
        few_checks="".join(f"    if {n}.shape[0] != OUT.shape[0]:\n        return False\n"
                           for n, s in zip(rows_names, per_state) if s),
        rows_each=", ".join(f"{n}[j]" if s else n for n, s in zip(rows_names, per_state)),
        width=WIDTH[ty],
        tail_copies="".join(f"        {n}_ = np.empty((W, {n}.shape[1]), {n}.dtype)\n        for lane in range(W):\n"
                            f"            for i in range({n}.shape[1]):\n"
                            f"                {n}_[lane, i] = {n}[j + min(lane, n - 1), i]\n"
                            if s else f"        {n}_ = {n}\n" for n, s in zip(rows_names, per_state)),
        lane_args=", ".join(f"{n}_" for n in rows_names),
        rows_at=", ".join(f"{n}[at]" if s else n for n, s in zip(rows_names, per_state)),
        checks="".join(f"    if {n}.shape[0] != {m}:\n        return False\n    for x in {n}:\n"
                       f"        if not np.isfinite(x):\n            return False\n" for n, m in zip(names, sizes))
        + f"    if out.shape[0] != {kernel.size}:\n        return False\n")
    entry = _ENTRY.format(cache="{cache}", size=kernel.size, carrays=", ".join(
        f"carray(inputs[{k}], ({m},))" for k, m in enumerate(sizes))) if ty == "float64" else ""
    with _LOCK:
        _GRAPHS[key] = lambda: (kernel.graph, kernel.outputs, kernel.signature, None)
        fresh = f"rne_kernel_{key}" not in sys.modules
        module, cached = load_module(key, lambda cache: _MODULE.format(cache=cache, entry=entry.format(cache=cache),
                                                                       **fields))
        _LOADED[0] += fresh
        compiled = Compiled(module, cached, sizes)
        compiled.label, compiled.ops = label, kernel.ops
        return compiled
