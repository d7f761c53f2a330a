"""The one-state entry point: Python to a compiled kernel and back in a tenth of a microsecond.

A one-state call of a compiled kernel spends more time crossing from Python
into machine code than computing: numba's dispatcher unboxes each array
(0.05 us apiece), ``np.empty`` allocates the result (0.13 us) and the type
checks in Python add 0.1 us, while the UR5's whole ``rnea`` takes 0.1 us.
This module writes that crossing once, as a C-level builtin function
(CPython's ``METH_FASTCALL`` convention) in LLVM IR, compiled by numba's
LLVM at run time -- no C compiler involved.  The function

1. takes the arguments as the interpreter passes them (no tuple);
2. accepts only what the kernel can read directly: objects of type exactly
   ``numpy.ndarray`` with the float64 descriptor, aligned, 1-D ``(m,)``
   contiguous, or 2-D ``(k, m)`` C-contiguous with ``1 <= k <= most``, every
   ``m`` the kernel's own input size;
3. allocates the result (``PyArray_New``, NumPy's C API), and calls the
   kernel's C entry ``int c_one(double **inputs, double *out)`` once per
   state, which checks the inputs finite and returns 0 for a non-finite
   input or a vanishing pivot;
4. returns the result, or None for anything it does not accept, so that the
   caller's checked path takes the call and raises the clear errors.

It reads NumPy's array structure at fixed offsets, the ones NumPy's C API
has kept since 1.7; `available` verifies them (and NumPy's function table)
on a live array before the first use, and the tier falls back to numba's own
dispatch if anything differs (another Python build, say).
"""

from __future__ import annotations

import ctypes
import os
import threading
import warnings

import numpy as np

__all__ = ["available", "bind", "MAX_INPUTS", "MAX_OUTPUT_DIMS"]

#: At most this many input arrays, and results of at most this many dimensions.
MAX_INPUTS, MAX_OUTPUT_DIMS = 4, 4

# PyArrayObject: ob_refcnt, ob_type, data, nd, dimensions, strides, base, descr, flags (byte offsets)
_TYPE, _DATA, _ND, _DIMS, _STRIDES, _DESCR, _FLAGS = 8, 16, 24, 32, 40, 56, 64
_NPY_DOUBLE, _NPY_ARRAY_ALIGNED, _METH_FASTCALL = 12, 0x0100, 0x0080
# NumPy's C-API table: PyArray_Type, PyArray_New
_API_TYPE, _API_NEW = 2, 93
# the descriptor each bound function carries (its ``self``), int64 fields
_ADDRESS, _ARITY, _MOST, _OUT_NDIM, _OUT_SIZE, _OUT_DIMS = 0, 1, 2, 3, 4, 5
_IN_SIZES = _OUT_DIMS + MAX_OUTPUT_DIMS
_FIELDS = _IN_SIZES + MAX_INPUTS

#: ``RNE_ENTRY=0`` (or ``false``, ``no``, ``off``) turns the entry point off alone: one-state calls then go
#: through numba's dispatch (a few tenths of a microsecond slower), the rest of the compiled tier as before.
ENABLED = os.environ.get("RNE_ENTRY", "1").strip().lower() not in ("0", "false", "no", "off")


class InternalsWarning(RuntimeWarning):
    """An internal of NumPy or numba the compiled tier reads is not as expected: a slower public path serves."""


_LOCK = threading.Lock()
_BUILT = []                                              # [make] once built, [None] where it cannot be
_KEEP = []                                               # the entry point's machine code and method table


class _MethodDef(ctypes.Structure):
    _fields_ = [("ml_name", ctypes.c_char_p), ("ml_meth", ctypes.c_void_p), ("ml_flags", ctypes.c_int),
                ("ml_doc", ctypes.c_char_p)]


def available():
    """The entry point can be built here: NumPy's layout verified, numba's LLVM at hand.

    Returns
    -------
    bool
    """
    return _entry() is not None


def bind(address, sizes, shape_out, most):
    """The builtin ``run(*arrays) -> ndarray or None`` of one compiled kernel.

    Parameters
    ----------
    address : int
        The kernel's C entry ``int c_one(double **inputs, double *out)``:
        1 when it wrote ``out``, 0 for a non-finite input or a vanishing
        pivot.  Its owner must outlive the returned function.
    sizes : sequence of int
        The number of scalars of each input array, in order.
    shape_out : tuple of int
        The shape of one state's result.
    most : int
        The most states a 2-D call may carry (beyond: None, the batch path).

    Returns
    -------
    builtin_function_or_method or None
        ``run(*arrays)``: shape ``shape_out`` for 1-D inputs, ``(k,) +
        shape_out`` for 2-D ``(k, m)`` ones; None when the entry point
        cannot be built here, or the kernel's arity or result is beyond
        `MAX_INPUTS` / `MAX_OUTPUT_DIMS`.
    """
    make = _entry()
    if make is None or not 1 <= len(sizes) <= MAX_INPUTS or not 1 <= len(shape_out) <= MAX_OUTPUT_DIMS:
        return None
    desc = np.zeros(_FIELDS, np.int64)
    desc[[_ADDRESS, _ARITY, _MOST, _OUT_NDIM, _OUT_SIZE]] = address, len(sizes), most, len(shape_out), \
        int(np.prod(shape_out))
    desc[_OUT_DIMS:_OUT_DIMS + len(shape_out)] = shape_out
    desc[_IN_SIZES:_IN_SIZES + len(sizes)] = sizes
    return make(np.frombuffer(desc.tobytes(), np.int64))       # read-only for good: its base is bytes


def _entry():
    """``make(descriptor) -> builtin``, built once per process; None where the layout does not hold."""
    if not _BUILT:
        with _LOCK:
            if not _BUILT:
                if not ENABLED:
                    _BUILT.append(None)
                    return None
                try:
                    holds = _layout_holds()
                    _BUILT.append(_build() if holds else None)
                    why = "NumPy's array layout is not the one it reads" if not holds else ""
                except Exception as err:                 # noqa: BLE001 - no entry point: numba's dispatch serves
                    _BUILT.append(None)
                    why = f"it could not be built ({err!r})"
                if why:
                    warnings.warn(f"rne's one-state entry point is off: {why}; one-state calls go through "
                                  "numba's dispatch (set RNE_ENTRY=0 to silence this)", InternalsWarning,
                                  stacklevel=2)
    return _BUILT[0]


def _api():
    """NumPy's C-API function table, ``void **``."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:                                  # NumPy 1.x
        from numpy.core import _multiarray_umath as umath
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return ctypes.cast(get(umath._ARRAY_API, None), ctypes.POINTER(ctypes.c_void_p))


def _layout_holds():
    """The offsets and table entries used here are this process's: checked on live arrays."""
    word = lambda address: ctypes.c_ssize_t.from_address(address).value          # noqa: E731
    int32 = lambda address: ctypes.c_int.from_address(address).value             # noqa: E731
    a = np.zeros((2, 3))[:, ::2]                                                  # non-trivial strides
    base = id(a)
    fields = (word(base + _TYPE) == id(np.ndarray) and word(base + _DATA) == a.ctypes.data
              and int32(base + _ND) == 2 and word(base + _DESCR) == id(a.dtype)
              and int32(base + _FLAGS) == a.flags.num
              and [word(word(base + _DIMS) + 8 * i) for i in range(2)] == list(a.shape)
              and [word(word(base + _STRIDES) + 8 * i) for i in range(2)] == list(a.strides)
              and np.dtype(np.float64).num == _NPY_DOUBLE and ctypes.sizeof(ctypes.c_void_p) == 8)
    if not fields:
        return False
    api = _api()
    if api[_API_TYPE] != id(np.ndarray):
        return False
    new = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_ssize_t),
                           ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                           ctypes.c_void_p)(api[_API_NEW])
    made = new(id(np.ndarray), 2, (ctypes.c_ssize_t * 2)(4, 5), _NPY_DOUBLE, None, None, 0, 0, None)
    return type(made) is np.ndarray and made.shape == (4, 5) and made.dtype == np.float64 and \
        made.flags.c_contiguous and made.flags.aligned


def _build():
    """Compile the entry point; return ``make(descriptor)`` and keep its machine code alive."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    with global_compiler_lock:
        library = cpu_target.target_context.codegen().create_library("rne_entry")
        library.add_ir_module(_module(_api()))
        library.finalize()
    method = _MethodDef(b"one_state", library.get_pointer_to_function("rne_entry"), _METH_FASTCALL,
                        b"One state through a compiled kernel (rne.codegen.entry): the result, or None.")
    new = ctypes.pythonapi.PyCFunction_NewEx
    new.restype, new.argtypes = ctypes.py_object, [ctypes.c_void_p, ctypes.py_object, ctypes.py_object]
    address = ctypes.addressof(method)
    _KEEP.append((library, method))
    return lambda desc: new(address, desc, None)


def _module(api):
    """The LLVM module of ``PyObject *rne_entry(PyObject *desc, PyObject *const *args, Py_ssize_t nargs)``."""
    from llvmlite import ir

    i8, i32, i64 = ir.IntType(8), ir.IntType(32), ir.IntType(64)
    obj, f8 = i8.as_pointer(), ir.DoubleType().as_pointer()
    module = ir.Module("rne_entry")
    fn = ir.Function(module, ir.FunctionType(obj, [obj, obj.as_pointer(), i64]), "rne_entry")
    desc, args, nargs = fn.args
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    c64, c32 = (lambda v: ir.Constant(i64, v)), (lambda v: ir.Constant(i32, v))

    def field_of(o, offset, ty):                         # the field of type ty at a byte offset of object o
        return b.load(b.bitcast(b.gep(o, [c64(offset)]), ty.as_pointer()))

    def function(address, ret, *params):
        return b.inttoptr(c64(address), ir.FunctionType(ret, params).as_pointer())

    def address_of(name):
        return ctypes.cast(getattr(ctypes.pythonapi, name), ctypes.c_void_p).value

    incref = function(address_of("Py_IncRef"), ir.VoidType(), obj)
    decref = function(address_of("Py_DecRef"), ir.VoidType(), obj)
    new_array = function(api[_API_NEW], obj, obj, i32, i64.as_pointer(), i32, i64.as_pointer(), obj, i32, i32, obj)
    ndarray, float64 = c64(id(np.ndarray)), c64(id(np.dtype(np.float64)))
    data = field_of(desc, _DATA, i64.as_pointer())
    field = lambda k: b.load(b.gep(data, [k if isinstance(k, ir.Value) else c64(k)]))    # noqa: E731
    pointers = b.alloca(f8, MAX_INPUTS)                  # the inputs' data, then the current state's
    current = b.alloca(f8, MAX_INPUTS)
    dims = b.alloca(i64, MAX_OUTPUT_DIMS + 1)
    for i in range(MAX_INPUTS):
        b.store(ir.Constant(f8, None), b.gep(pointers, [c64(i)]))
    decline = fn.append_basic_block("decline")

    def require(condition):
        ok = fn.append_basic_block("ok")
        b.cbranch(condition, ok, decline)
        b.position_at_end(ok)

    def loop(name):                                      # a loop's first block and its counter (from 0)
        before, body = b.block, fn.append_basic_block(name)
        b.branch(body)
        b.position_at_end(body)
        counter = b.phi(i64)
        counter.add_incoming(c64(0), before)
        return body, counter

    eq = lambda x, y: b.icmp_signed("==", x, y)          # noqa: E731
    arity = field(_ARITY)
    require(eq(nargs, arity))
    first = b.load(args)
    require(eq(b.ptrtoint(field_of(first, _TYPE, obj), i64), ndarray))
    nd = field_of(first, _ND, i32)
    two = eq(nd, c32(2))
    require(b.or_(eq(nd, c32(1)), two))
    states = b.select(two, b.load(field_of(first, _DIMS, i64.as_pointer())), c64(1))
    require(b.and_(b.icmp_signed(">=", states, c64(1)), b.icmp_signed("<=", states, field(_MOST))))
    last = b.zext(two, i64)                              # the index of the state's own axis

    # every input: an aligned float64 ndarray of the first's dimension, contiguous, of the kernel's size
    each, i = loop("input")
    x = b.load(b.gep(args, [i]))
    require(eq(b.ptrtoint(field_of(x, _TYPE, obj), i64), ndarray))
    require(eq(field_of(x, _ND, i32), nd))
    require(eq(b.ptrtoint(field_of(x, _DESCR, obj), i64), float64))
    require(b.icmp_unsigned("!=", b.and_(field_of(x, _FLAGS, i32), c32(_NPY_ARRAY_ALIGNED)), c32(0)))
    size = field(b.add(c64(_IN_SIZES), i))
    shape, strides = field_of(x, _DIMS, i64.as_pointer()), field_of(x, _STRIDES, i64.as_pointer())
    require(eq(b.load(b.gep(shape, [last])), size))
    require(eq(b.load(b.gep(strides, [last])), c64(8)))
    require(b.or_(b.not_(two), b.and_(eq(b.load(shape), states), eq(b.load(strides), b.mul(size, c64(8))))))
    b.store(b.bitcast(field_of(x, _DATA, obj), f8), b.gep(pointers, [i]))
    i_next = b.add(i, c64(1))
    i.add_incoming(i_next, b.block)
    inputs_done = fn.append_basic_block("inputs_done")
    b.cbranch(b.icmp_signed("<", i_next, arity), each, inputs_done)
    b.position_at_end(inputs_done)

    # the result: (states,) + shape_out for 2-D inputs, shape_out for 1-D ones
    b.store(states, dims)
    for j in range(MAX_OUTPUT_DIMS):
        b.store(field(_OUT_DIMS + j), b.gep(dims, [b.add(last, c64(j))]))
    null, null64 = ir.Constant(obj, None), ir.Constant(i64.as_pointer(), None)
    out = b.call(new_array, [b.inttoptr(ndarray, obj), b.add(b.trunc(field(_OUT_NDIM), i32), b.trunc(last, i32)),
                             dims, c32(_NPY_DOUBLE), null64, null, c32(0), c32(0), null])
    allocated, failed = fn.append_basic_block("allocated"), fn.append_basic_block("no_memory")
    b.cbranch(b.icmp_unsigned("==", out, null), failed, allocated)
    b.position_at_end(failed)
    b.ret(null)                                          # NumPy has set MemoryError
    b.position_at_end(allocated)
    result = b.bitcast(field_of(out, _DATA, obj), f8)
    kernel = b.inttoptr(field(_ADDRESS), ir.FunctionType(i32, [f8.as_pointer(), f8]).as_pointer())
    out_size = field(_OUT_SIZE)

    # one kernel call per state
    state, s = loop("state")
    for k in range(MAX_INPUTS):
        at = b.mul(s, field(_IN_SIZES + k))
        b.store(b.gep(b.load(b.gep(pointers, [c64(k)])), [at]), b.gep(current, [c64(k)]))
    wrote = b.call(kernel, [current, b.gep(result, [b.mul(s, out_size)])])
    refused, next_state = fn.append_basic_block("refused"), fn.append_basic_block("next_state")
    b.cbranch(eq(wrote, c32(0)), refused, next_state)
    b.position_at_end(next_state)
    s_next = b.add(s, c64(1))
    s.add_incoming(s_next, next_state)
    done = fn.append_basic_block("done")
    b.cbranch(b.icmp_signed("<", s_next, states), state, done)
    b.position_at_end(done)
    b.ret(out)
    b.position_at_end(refused)
    b.call(decref, [out])
    b.branch(decline)
    b.position_at_end(decline)
    none = b.inttoptr(c64(id(None)), obj)
    b.call(incref, [none])
    b.ret(none)
    return module
