"""The compiled tier's LLVM lowering: a traced graph as LLVM IR inside numba intrinsics.

The traced graph (`rne.codegen.trace`) is emitted as LLVM IR -- each node
as its row of `rne.codegen.ops.OPS` lowers it (`_emit_llvm`) -- inside a
numba *intrinsic* (`intrinsic`), so numba's compiler only types a few-line
wrapper and LLVM compiles the straight-line body directly.  The arithmetic
is the Python-float kernel's, operation for operation; only the sines and
cosines of the joint angles are the tier's own (`sincos`: inline, a sine and
cosine pair for the price of one library call, within 2 units in the last
place of the library's; on float32 lanes in float arithmetic).
`lanes_intrinsic` emits the same graph on LLVM vectors, one state per lane.

The graphs come from the registry of generated modules
(`rne.codegen.modules`), looked up only when numba compiles a caller.
"""

from __future__ import annotations

import numpy as np

from .emit import live_nodes
from .modules import built
from .ops import OPS
from .trace import Sym

__all__ = ["SINCOS_LIMIT", "SINCOS_LIMIT_F32", "sincos", "intrinsic", "lanes_intrinsic"]


# ------------------------------------------------------------------ sines and cosines
def _sincos_constants(rounded, shifts, sine, cosine, limit):
    """The constants of `sincos` in one precision: 2/pi, Cody-Waite pieces of pi/2, the polynomials, the limit.

    ``pi/2 = P1 + P2 + P3``, taken off ``x`` by fused multiply-adds (``x - n
    P`` rounded once).  With ``shifts = (a, b)``, P1 is pi/2 cut to a multiple
    of ``2**-a`` and P2 the rest cut to a multiple of ``2**-b``: few
    significant bits each, so ``n * P1`` and ``n * P2`` are exact for the
    ``n`` of ``|x| <= limit`` and the first two steps are those of a plain
    Cody-Waite reduction.  With ``shifts`` None each piece is the rest so far
    rounded, and the first step is exact for any ``n``.  P3 is the rest, rounded
    (``rounded``, ``np.float64`` or ``np.float32``: the precision).  ``sine``
    and ``cosine`` are the coefficients of ``r**3, r**5 ...`` and ``r**4, r**6
    ...`` on ``|r| <= pi/4``.
    """
    from decimal import Decimal, getcontext
    from math import ldexp

    getcontext().prec = 60
    half_pi, pieces = Decimal("3.14159265358979323846264338327950288419716939937510582097494") / 2, []
    for shift in shifts or (None, None):
        rest = half_pi - sum(map(Decimal, pieces))
        pieces.append(float(rounded(rest)) if shift is None else ldexp(int(rest * 2**shift), -shift))
    pieces.append(float(rounded(half_pi - sum(map(Decimal, pieces)))))
    info = np.finfo(rounded)
    return dict(inv=float(rounded(1 / half_pi)), pieces=pieces, limit=limit,
                sine=[float(rounded(c)) for c in sine], cosine=[float(rounded(c)) for c in cosine],
                magic=1.5 * 2.0**info.nmant, int_bits=info.bits)


#: Coefficients of ``sin r = r + r**3 P(r**2)`` (``r**3 .. r**13``) and ``cos r = 1 - r**2 / 2 + r**4 Q(r**2)``
#: (``r**4 .. r**14``) on ``|r| <= pi/4``: Chebyshev fits of degree 5 in ``r**2`` (``mpmath.chebyfit`` at 50
#: digits, rounded to doubles; ``tests/codegen/test_compiled.py`` fits them again).  Their errors stay below 3e-17
#: relative to the sine and 1e-18 to the cosine, under a quarter of a unit in the last place of a double.
SINE_F64 = [-0.16666666666666666, 0.008333333333330948, -0.00019841269836758574, 2.755731610255244e-06,
            -2.5051131845003624e-08, 1.5918129294866608e-10]
COSINE_F64 = [0.041666666666666664, -0.0013888888888887398, 2.480158729876569e-05, -2.7557317271729793e-07,
              2.08761462684032e-09, -1.1382632425521717e-11]


#: Beyond this angle [rad] `sincos` calls the C library (n would pass 2**19).
SINCOS_LIMIT = 5.0e5

#: The same for float32 lanes (`sincos` on floats): their states beyond it take the scalar kernel.
SINCOS_LIMIT_F32 = 8192.0

#: By element type (``'double'``, ``'float'``).  Doubles: 33-bit pieces of pi/2, the polynomials of `SINE_F64`
#: and `COSINE_F64`, within a unit in the last place.  Floats: float pieces of pi/2 (the reduced angle within a
#: unit in its last place even next to a zero of the sine or cosine), the minimax polynomials of float precision
#: on |r| <= pi/4 of Cephes' sinf and cosf; within 2 units in the last place of a float.
_SINCOS = {"double": _sincos_constants(np.float64, (32, 65), SINE_F64, COSINE_F64, SINCOS_LIMIT),
           "float": _sincos_constants(np.float32, None, [-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4],
                                      [4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5],
                                      SINCOS_LIMIT_F32)}


def sincos(builder, x, fp, far=None):
    """Emit ``(sin x, cos x)``: reduction to ``|r| <= pi/4``, two polynomials, the quadrant.

    Both from one reduction, inline, so the straight-line kernel around it
    keeps its registers (a library call clobbers them all).

    ``n``, the multiple of pi/2 taken off, comes rounded from one fused
    multiply-add, ``x * 2/pi + 1.5 * 2**52`` (``2**23`` for floats), whose
    mantissa's low bits are ``n``'s: the quadrant's bits, read as integers
    (AVX2 converts no double vector to integers), shifted to the sign bit
    to choose the polynomial and flip the signs.

    ``fp`` is ``double`` -- then ``|x| > SINCOS_LIMIT`` (never a joint angle)
    takes ``llvm.sin`` / ``llvm.cos`` -- or a vector of doubles or floats
    (`lanes_intrinsic`), in that precision (`SINCOS_LIMIT_F32` for floats):
    then the body is branch-free and call-free, and a far angle's lane is
    not computed here but flagged: its mask (i1 per lane) is joined to the
    mask the list ``far`` holds (or put there, the first), and the caller
    runs that state through the scalar kernel.
    """
    from llvmlite import ir

    vector = isinstance(fp, ir.VectorType)
    k = _SINCOS["double" if (fp.element if vector else fp) == ir.DoubleType() else "float"]
    const = lambda v: _splat(fp, v)                                        # noqa: E731
    ints = ir.VectorType(ir.IntType(k["int_bits"]), fp.count) if vector else ir.IntType(k["int_bits"])
    bits = lambda v: _splat(ints, v)                                       # noqa: E731
    fabs, fma = _intrinsic(builder.module, "llvm.fabs", fp), _intrinsic(builder.module, "llvm.fma", fp, 3)
    big = builder.fcmp_unordered(">", builder.call(fabs, [x]), const(k["limit"]))
    shifted = builder.call(fma, [x, const(k["inv"]), const(k["magic"])])   # n + 1.5 2**52, rounded once
    n, r = builder.fsub(shifted, const(k["magic"])), x
    for p in k["pieces"]:                            # r = x - n pi/2, piece by piece, each step rounded once
        r = builder.call(fma, [n, const(-p), r])
    z = builder.fmul(r, r)

    def horner(coefficients):
        acc = const(coefficients[-1])
        for c in reversed(coefficients[:-1]):
            acc = builder.call(fma, [z, acc, const(c)])
        return acc

    s = builder.call(fma, [builder.fmul(r, z), horner(k["sine"]), r])
    c = horner([1.0, -0.5, *k["cosine"]])
    q = builder.bitcast(shifted, ints)               # n's low bits: the mantissa's
    top = k["int_bits"] - 1
    odd, half = builder.shl(q, bits(top)), builder.shl(q, bits(top - 1))   # n's bit 0, and bits 1 0, on top
    swap = builder.icmp_signed("<", odd, bits(0))
    s, c = builder.select(swap, c, s), builder.select(swap, s, c)
    sign = bits(-(1 << top))
    flip = lambda v, m: builder.bitcast(builder.xor(builder.bitcast(v, ints), builder.and_(m, sign)), fp)  # noqa: E731
    s, c = flip(s, half), flip(c, builder.xor(half, odd))   # sin: -1 for n = 2, 3 (mod 4); cos: for n = 1, 2
    if vector:
        far[:] = [builder.or_(far[0], big) if far else big]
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


def angle(a):
    """The key of the angle operand ``a`` (a `rne.codegen.trace.Sym` or a number): operands of one key share one
    `sincos` pair."""
    return (a.index, a.sign) if isinstance(a, Sym) else float(a)


def _intrinsic(module, name, fp, operands=1):
    """The LLVM intrinsic ``name`` (``'llvm.fabs'`` ...) of ``operands`` operands on ``fp``, a scalar or vector
    type."""
    from llvmlite import ir

    if not isinstance(fp, ir.VectorType):
        return module.declare_intrinsic(name, [fp], ir.FunctionType(fp, [fp] * operands))
    symbol = f"{name}.v{fp.count}{'f64' if fp.element == ir.DoubleType() else 'f32'}"
    try:
        return module.get_global(symbol)
    except KeyError:
        return ir.Function(module, ir.FunctionType(fp, [fp] * operands), name=symbol)


def _splat(ty, v):
    """The constant ``v`` of type ``ty``: a scalar, or ``v`` in every lane of a vector type."""
    from llvmlite import ir

    if isinstance(ty, ir.VectorType):
        return ir.Constant(ty, [v] * ty.count)
    return ir.Constant(ty, v)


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
        invokes (`rne.codegen.trace.Graph.invoke`); on a scalar ``fp`` each
        becomes an internal function of the module, defined once, called
        with stack buffers; on vector lanes each call is emitted in place.
    flags : tuple of str
        Fast-math flags of the additions and multiplications (``'contract'``:
        they may be fused, a rounding step less; then a sum with a product
        operand is written as a fused multiply-add, `_Lowering.add`).
    far : list, optional
        Vector ``fp``: comes to hold the mask of the lanes with an angle
        beyond `SINCOS_LIMIT` (their results are not computed; see `sincos`).
    """
    lo = _Lowering(builder, graph, fp, signature, load, callees, flags, far)
    for k in sorted(live_nodes(graph, outputs)):
        op, args = graph.nodes[k]
        lo.vals[k] = OPS[op].llvm(lo, args)
    for j, v in enumerate(outputs):
        store(j, lo.ref(v))
    return lo.ok


class _Lowering:
    """The function being written: what an operation's LLVM lowering (`rne.codegen.ops.Op.llvm`) works with.

    Attributes
    ----------
    builder : llvmlite.ir.IRBuilder
    graph : rne.codegen.trace.Graph
        The graph being written (`add` looks up its operands' operations).
    fp : llvmlite.ir.Type
        The floating-point type, or a vector of it.
    vector : bool
        ``fp`` is a vector: one state per lane.
    flags : tuple of str
        Fast-math flags of the additions and multiplications.
    vals : dict
        The value of each node written so far, by index.
    ok : llvmlite value
        The all-pivots-positive flag so far (i1, or i1 per lane).

    The other arguments are `_emit_llvm`'s.
    """

    def __init__(self, builder, graph, fp, signature, load, callees, flags, far):
        from llvmlite import ir

        self.builder, self.graph, self.fp, self.flags, self.vals = builder, graph, fp, flags, {}
        self.vector = isinstance(fp, ir.VectorType)
        self.ok = _splat(ir.VectorType(ir.IntType(1), fp.count) if self.vector else ir.IntType(1), 1)
        self._load, self._group, self._callees, self._far, self._pairs = (
            load, {g: k for k, g in enumerate(signature)}, callees, far, {})

    def ref(self, a):
        """The value of operand ``a``: a node's (negated for a negative `rne.codegen.trace.Sym`), or a constant."""
        if isinstance(a, Sym):
            v = self.vals[a.index]
            return self.builder.fneg(v) if a.sign < 0 else v
        return _splat(self.fp, float(a))

    def add(self, a, b, minus=False):
        """``a + b`` (``a - b`` where ``minus``).  With ``contract`` among the flags, an operand that is a product
        (``mul``, ``scale``) is folded into a fused multiply-add, its product computed again in each sum it
        feeds: LLVM fuses only a product of one use."""
        builder = self.builder
        if "contract" in self.flags:
            for x, y, sx, sy in ((b, a, -1 if minus else 1, 1), (a, b, 1, -1 if minus else 1)):
                if isinstance(x, Sym) and self.graph.nodes[x.index][0] in ("mul", "scale"):
                    f, g = (self.ref(v) for v in self.graph.nodes[x.index][1])
                    c = self.ref(y)
                    if x.sign * sx < 0:
                        f = builder.fneg(f)
                    if sy < 0:
                        c = builder.fneg(c)
                    return builder.call(_intrinsic(builder.module, "llvm.fma", self.fp, 3), [f, g, c])
        if minus:
            return builder.fsub(self.ref(a), self.ref(b), flags=self.flags)
        return builder.fadd(self.ref(a), self.ref(b), flags=self.flags)

    def const(self, v):
        """The constant ``v`` of type ``fp`` (in every lane)."""
        return _splat(self.fp, v)

    def intrinsic(self, name):
        """The one-operand LLVM intrinsic ``name`` on ``fp``."""
        return _intrinsic(self.builder.module, name, self.fp)

    def check(self, flag):
        """Join ``flag`` (i1, or i1 per lane) to the all-pivots-positive flag."""
        self.ok = self.builder.and_(self.ok, flag)

    def input(self, group, i):
        """Input scalar ``i`` of a group."""
        return self._load(self._group[group], i)

    def trig(self, op, a):
        """``cos`` or ``sin`` of operand ``a``: both from one inline `sincos` per angle on doubles and on vector
        lanes (in their precision), the library's on float scalars."""
        from llvmlite import ir

        builder, fp = self.builder, self.fp
        if not (self.vector or isinstance(fp, ir.DoubleType)):
            return builder.call(self.intrinsic(f"llvm.{op}"), [self.ref(a)])
        key = angle(a)
        if key not in self._pairs:                                 # the sine and cosine of an angle: once
            self._pairs[key] = sincos(builder, self.ref(a), fp, self._far)
        return self._pairs[key][op == "cos"]

    def invoke(self, call, *args):
        """An ``invoke`` of ``call = (name, sizes, nout, style)``: the callee's internal function (`_callee`) called
        with stack buffers; the results' buffer."""
        from llvmlite import ir

        (name, sizes, nout, style), flat = call, [self.ref(a) for a in args]
        if self.vector:
            return self._inline(name, sizes, style, flat)
        builder, fp = self.builder, self.fp
        fn = _callee(builder.module, name, self._callees[name], fp)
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
        self.check(builder.call(fn, [builder.bitcast(b, ptr) for b in buffers]))
        return buffers[-1]

    def _inline(self, name, sizes, style, flat):
        """A kernel invoked on vector lanes, its graph emitted in place (a lowering of its own, so its nodes and
        angles are its own): the results' values."""
        if style != "kernel":
            raise ValueError(f"cannot emit a call of the function {name!r} on vector lanes")
        graph, outputs, signature = self._callees[name]
        groups, at = [], 0
        for size in sizes:
            groups.append(flat[at:at + size])
            at += size
        results = {}
        self.check(_emit_llvm(self.builder, graph, outputs, signature, lambda g, i: groups[g][i],
                              results.__setitem__, self.fp, self._callees, self.flags, self._far))
        return [results[j] for j in range(len(outputs))]

    def result(self, call, i):
        """Result ``i`` of the ``invoke`` node ``call``: an element of its results' buffer (its value, inlined on
        vector lanes)."""
        from llvmlite import ir

        if self.vector:
            return self.vals[call.index][i]
        return self.builder.load(self.builder.gep(self.vals[call.index], [ir.Constant(ir.IntType(32), 0),
                                                                          ir.Constant(ir.IntType(32), i)]))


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
            graph, outputs, sig, callees = built(key)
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


def lanes_intrinsic(key, ninputs, width):
    """The numba intrinsic ``k(*inputs, OUT, j) -> int64`` of the kernel under ``key``, ``width`` states at once.

    The kernel's graph emitted once more, on vectors of ``width`` lanes: state
    ``j + l`` in lane ``l``.  Inputs are C-contiguous ``(N, size)`` arrays
    (one row per state) or ``(size,)`` arrays and plain numbers shared by
    the batch (gravity, broadcast to every lane).  A row's double inputs are
    read a 256-bit tile of columns at a time, one load per state, and
    transposed by shuffles (`_transpose`) into a vector per column, at the
    first use of a column of the tile (float inputs are gathered value by
    value: their tiles measured slower); the results of states
    ``j .. j + width - 1`` are
    written into the C-contiguous rows of ``OUT`` the other way round, a
    vector per row, one store each.  The
    body is branch-free over the lanes: a vanishing pivot does not stop it,
    it sets its lane's bit of the mask returned (bit ``l``), and a joint
    angle beyond `SINCOS_LIMIT` (`SINCOS_LIMIT_F32` on float32) sets bit
    ``width + l`` (that state's results are left to the scalar kernel); 0:
    every state done.  Additions and multiplications may be fused
    (``contract``).
    """
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic as numba_intrinsic

    def typer(typingctx, *arrays):
        def codegen(context, builder, signature, args):
            graph, outputs, sig, callees = built(key)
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

            size = 8 if element == ir.DoubleType() else 4          # bytes of an element
            tile = 32 // size                                       # elements of a 256-bit register
            tiles = {}

            def load(k, i):
                if not isinstance(kinds[k], types.Array) or kinds[k].ndim == 1:
                    x = builder.load(pointer(k, 0, i)) if isinstance(kinds[k], types.Array) else arrs[k]
                    return _broadcast(builder, x, fp)
                if element != ir.DoubleType():          # floats: gathered (their tiles measured slower)
                    v = ir.Constant(fp, ir.Undefined)
                    for lane in range(width):
                        v = builder.insert_element(v, builder.load(pointer(k, lane, i)),
                                                   ir.Constant(ir.IntType(32), lane))
                    return v
                start = i - i % tile
                if (k, start) not in tiles:
                    if kinds[k].layout != "C":          # a tile is a row's consecutive values
                        raise TypeError(f"lanes: input {k} must be a C-contiguous array, got {kinds[k]}")
                    count = min(tile, len(graph.inputs[sig[k]]) - start)
                    pointee = ir.VectorType(element, count).as_pointer()
                    states = [builder.load(builder.bitcast(pointer(k, lane, start), pointee), align=size)
                              for lane in range(width)]
                    tiles[k, start] = _transpose(builder, states)
                return tiles[k, start][i - start]

            results = {}
            far = []
            ok = _emit_llvm(builder, graph, outputs, sig, load, results.__setitem__, fp, callees, ("contract",), far)
            for start in range(0, len(outputs), tile):              # tiles of the results' columns into rows
                count = min(tile, len(outputs) - start)
                for lane, row in enumerate(_transpose(builder, [results[i] for i in range(start, start + count)])):
                    pointee = ir.VectorType(element, count).as_pointer()
                    builder.store(row, builder.bitcast(pointer(out, lane, start), pointee), align=size)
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


def _transpose(builder, vectors):
    """``vectors`` (R of C elements each) as C vectors of R elements: element ``c`` of vector ``r`` is element ``r``
    of result ``c``.  All joined into one vector (a tree of shuffles, in order), then one shuffle per result."""
    from llvmlite import ir

    rows, cols, i32 = len(vectors), vectors[0].type.count, ir.IntType(32)
    joined = list(vectors)
    while len(joined) > 1:
        if len(joined) % 2:                              # an odd one out: joined with undefined lanes at the end
            joined.append(ir.Constant(joined[0].type, ir.Undefined))
        both = ir.Constant(ir.VectorType(i32, 2 * joined[0].type.count), list(range(2 * joined[0].type.count)))
        joined = [builder.shuffle_vector(a, b, both) for a, b in zip(joined[::2], joined[1::2])]
    undef = ir.Constant(joined[0].type, ir.Undefined)
    return [builder.shuffle_vector(joined[0], undef, ir.Constant(ir.VectorType(i32, rows),
                                                                 [r * cols + c for r in range(rows)]))
            for c in range(cols)]
