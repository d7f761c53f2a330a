"""The one-state entry point: Python to a compiled kernel and back in a tenth of a microsecond.

A one-state call of a compiled kernel spends more time crossing from Python
into machine code than computing: numba's dispatcher unboxes each array
(0.05 us apiece), ``np.empty`` allocates the result (0.13 us) and the type
checks in Python add 0.1 us, while the UR5's whole ``rnea`` takes 0.1 us.
This module writes that crossing once, as a C-level builtin function
(CPython's ``METH_FASTCALL`` convention) in LLVM IR, compiled by numba's
LLVM at run time -- no C compiler involved.  The function

1. takes the arguments as the interpreter passes them (no tuple);
2. accepts what one conversion makes readable, and copies each state's
   inputs into a float64 buffer on the stack (contiguous float64 ones are
   read in place): objects of type exactly
   ``numpy.ndarray``, float64, float32 or int64, aligned, 1-D ``(m,)`` or 2-D
   ``(k, m)`` with ``1 <= k <= most``, any strides (views, Fortran order,
   reversed), and -- one state -- lists and tuples of ``m`` Python floats,
   ints and ``numpy.float64`` scalars; every ``m`` the kernel's own input size;
3. allocates the result (``PyArray_New``, NumPy's C API), and calls the
   kernel's C entry ``int c_one(double **inputs, double *out)`` once per
   state, which checks the inputs finite and returns 0 for a non-finite
   input or a vanishing pivot; float32 arrays in (every input) give a
   float32 result, computed in float64, as the checked path's one state;
4. returns the result, or None for anything it does not accept, so that the
   caller's checked path takes the call and raises the clear errors.

It reads NumPy's array structure and CPython's list, tuple and float objects
at fixed offsets, the ones NumPy's C API has kept since 1.7 and CPython's
(non-free-threaded) builds since 3.0; `available` verifies them (and NumPy's
function table) on live objects before the first use, and the tier falls
back to numba's own dispatch if anything differs (another Python build, say).
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
import warnings

import numpy as np

__all__ = ["available", "bind", "MAX_INPUTS", "MAX_OUTPUT_DIMS"]

#: At most this many input arrays, and results of at most this many dimensions.
MAX_INPUTS, MAX_OUTPUT_DIMS = 4, 4

# PyArrayObject: ob_refcnt, ob_type, data, nd, dimensions, strides, base, descr, flags (byte offsets)
_TYPE, _DATA, _ND, _DIMS, _STRIDES, _DESCR, _FLAGS = 8, 16, 24, 32, 40, 56, 64
_NPY_FLOAT, _NPY_DOUBLE, _NPY_ARRAY_ALIGNED, _METH_FASTCALL = 11, 12, 0x0100, 0x0080
# PyListObject / PyTupleObject: ob_size, then the items (a list: a pointer to them; a tuple: in place);
# PyFloatObject: ob_fval (byte offsets)
_SIZE, _ITEMS, _FLOAT_VALUE = 16, 24, 16
# how an input's values are read: float64 or float32 array entries, or a sequence's Python numbers
_BY_F64, _BY_F32, _BY_ITEM, _BY_I64, _IN_PLACE = 0, 1, 2, 3, 4      # in place: contiguous float64, no copy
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
    items, row, scalar = [0.5, 7], (0.25, 3), np.float64(0.75)                   # a list, a tuple, a NumPy float
    # the objects' sizes first (a build with another object header, free-threaded say, differs here), the
    # fields then, the items' addresses last: nothing is read through a pointer before the layout has held
    if (sys.getsizeof([]), sys.getsizeof(()), sys.getsizeof(0.5)) != (56, 40, 24):
        return False
    if not (word(id(items) + _TYPE) == id(list) and word(id(items) + _SIZE) == 2
            and word(id(row) + _TYPE) == id(tuple) and word(id(row) + _SIZE) == 2
            and [word(word(id(items) + _ITEMS) + 8 * i) for i in range(2)] == [id(v) for v in items]
            and [word(id(row) + _ITEMS + 8 * i) for i in range(2)] == [id(v) for v in row]
            and word(id(items[0]) + _TYPE) == id(float) and word(id(items[1]) + _TYPE) == id(int)
            and ctypes.c_double.from_address(id(items[0]) + _FLOAT_VALUE).value == 0.5
            and ctypes.c_double.from_address(id(scalar) + _FLOAT_VALUE).value == 0.75
            and np.zeros(2, np.float32).dtype is np.dtype(np.float32) and np.dtype(np.float32).num == _NPY_FLOAT
            and np.zeros(2, np.int64).dtype is np.dtype(np.int64) and np.arange(2).dtype is np.dtype(np.int64)):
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

    i1, i8, i32, i64, f64, f32 = ir.IntType(1), ir.IntType(8), ir.IntType(32), ir.IntType(64), ir.DoubleType(), \
        ir.FloatType()
    obj, f8 = i8.as_pointer(), f64.as_pointer()
    module = ir.Module("rne_entry")
    fn = ir.Function(module, ir.FunctionType(obj, [obj, obj.as_pointer(), i64]), "rne_entry")
    desc, args, nargs = fn.args
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    c64, c32 = (lambda v: ir.Constant(i64, v)), (lambda v: ir.Constant(i32, v))
    eq = lambda x, y: b.icmp_signed("==", x, y)          # noqa: E731

    def at(pointer, offset, ty):                         # pointer + offset bytes, as a ty *
        return b.bitcast(b.gep(b.bitcast(pointer, obj), [offset if isinstance(offset, ir.Value) else c64(offset)]),
                         ty.as_pointer())

    def field_of(o, offset, ty):                         # the field of type ty at a byte offset of object o
        return b.load(at(o, offset, ty))

    def function(address, ret, *params):
        return b.inttoptr(c64(address), ir.FunctionType(ret, params).as_pointer())

    def address_of(name):
        return ctypes.cast(getattr(ctypes.pythonapi, name), ctypes.c_void_p).value

    incref = function(address_of("Py_IncRef"), ir.VoidType(), obj)
    decref = function(address_of("Py_DecRef"), ir.VoidType(), obj)
    long_as_double = function(address_of("PyLong_AsDouble"), f64, obj)
    error_occurred = function(address_of("PyErr_Occurred"), obj)
    error_clear = function(address_of("PyErr_Clear"), ir.VoidType())
    new_array = function(api[_API_NEW], obj, obj, i32, i64.as_pointer(), i32, i64.as_pointer(), obj, i32, i32, obj)
    ndarray, listtype, tupletype, floattype, inttype, scalar = (c64(id(t)) for t in (np.ndarray, list, tuple, float,
                                                                                   int, np.float64))
    float64, float32, int64 = (c64(id(np.dtype(t))) for t in (np.float64, np.float32, np.int64))
    data = field_of(desc, _DATA, i64.as_pointer())
    field = lambda k: b.load(b.gep(data, [k if isinstance(k, ir.Value) else c64(k)]))    # noqa: E731
    type_of = lambda o: b.ptrtoint(field_of(o, _TYPE, obj), i64)                        # noqa: E731
    # per input: how to read it (_BY_F64 ... _IN_PLACE), where its first value is, the byte steps between its
    # values and between its states, where its copy starts in the scratch buffer
    how, base, step, between, offset = (b.alloca(ty, MAX_INPUTS) for ty in (i64, obj, i64, i64, i64))
    dims = b.alloca(i64, MAX_OUTPUT_DIMS + 1)
    single = b.alloca(i1)                                # every input a float32 array: the result is float32
    b.store(ir.Constant(i1, 1), single)
    decline = fn.append_basic_block("decline")

    def require(condition):
        ok = fn.append_basic_block("ok")
        b.cbranch(condition, ok, decline)
        b.position_at_end(ok)

    def counted(name, stop, body):                       # for i in range(stop): body(i); stop >= 1
        before, loop, after = b.block, fn.append_basic_block(name), fn.append_basic_block(name + "_done")
        b.branch(loop)
        b.position_at_end(loop)
        i = b.phi(i64)
        i.add_incoming(c64(0), before)
        body(i)
        i_next = b.add(i, c64(1))
        i.add_incoming(i_next, b.block)
        b.cbranch(b.icmp_signed("<", i_next, stop), loop, after)
        b.position_at_end(after)

    arity = field(_ARITY)
    require(eq(nargs, arity))
    first = b.load(args)
    is_array = eq(type_of(first), ndarray)
    require(b.or_(is_array, b.or_(eq(type_of(first), listtype), eq(type_of(first), tupletype))))
    nd, states = b.alloca(i32), b.alloca(i64)            # a sequence: one state
    b.store(c32(1), nd)
    b.store(c64(1), states)
    with b.if_then(is_array):                            # an array: its dimension, and its states if two
        b.store(field_of(first, _ND, i32), nd)
        with b.if_then(eq(b.load(nd), c32(2))):
            b.store(b.load(field_of(first, _DIMS, i64.as_pointer())), states)
    nd, states = b.load(nd), b.load(states)
    two = eq(nd, c32(2))
    require(b.or_(eq(nd, c32(1)), two))
    require(b.and_(b.icmp_signed(">=", states, c64(1)), b.icmp_signed("<=", states, field(_MOST))))
    last = b.zext(two, i64)                              # the index of the state's own axis

    # every input: an aligned float64, float32 or int64 ndarray of the first's dimension and the kernel's size
    # (any strides), or -- one state -- a list or tuple of that many Python floats and ints
    total = b.alloca(i64)
    b.store(c64(0), total)

    def check_input(i):
        x, size = b.load(b.gep(args, [i])), field(b.add(c64(_IN_SIZES), i))
        slot = lambda a: b.gep(a, [i])                   # noqa: E731
        b.store(b.load(total), slot(offset))
        b.store(b.add(b.load(total), size), total)
        t = type_of(x)
        arrays, sequences, lists, tuples = (fn.append_basic_block(name) for name in ("array", "sequence", "list",
                                                                                     "tuple"))
        checked = fn.append_basic_block("checked")
        kind = b.switch(t, decline)
        kind.add_case(ndarray, arrays)
        kind.add_case(listtype, lists)
        kind.add_case(tupletype, tuples)
        b.position_at_end(lists)
        b.store(field_of(x, _ITEMS, obj), slot(base))
        b.branch(sequences)
        b.position_at_end(tuples)
        b.store(at(x, _ITEMS, i8), slot(base))
        b.branch(sequences)
        b.position_at_end(sequences)
        require(b.and_(b.not_(two), eq(field_of(x, _SIZE, i64), size)))
        b.store(c64(_BY_ITEM), slot(how))
        b.store(c64(8), slot(step))
        b.store(c64(0), slot(between))
        b.store(ir.Constant(i1, 0), single)
        b.branch(checked)
        b.position_at_end(arrays)
        require(eq(field_of(x, _ND, i32), nd))
        descr = b.ptrtoint(field_of(x, _DESCR, obj), i64)
        is64, is32, isint = eq(descr, float64), eq(descr, float32), eq(descr, int64)
        require(b.or_(is64, b.or_(is32, isint)))
        require(b.icmp_unsigned("!=", b.and_(field_of(x, _FLAGS, i32), c32(_NPY_ARRAY_ALIGNED)), c32(0)))
        shape, strides = field_of(x, _DIMS, i64.as_pointer()), field_of(x, _STRIDES, i64.as_pointer())
        require(eq(b.load(b.gep(shape, [last])), size))
        require(b.or_(b.not_(two), eq(b.load(shape), states)))
        b.store(field_of(x, _DATA, obj), slot(base))
        b.store(b.load(b.gep(strides, [last])), slot(step))
        b.store(b.select(two, b.load(strides), c64(0)), slot(between))
        contiguous = b.and_(is64, eq(b.load(slot(step)), c64(8)))
        b.store(b.select(contiguous, c64(_IN_PLACE), b.select(is64, c64(_BY_F64), b.select(is32, c64(_BY_F32),
                                                                                          c64(_BY_I64)))), slot(how))
        b.store(b.and_(b.load(single), is32), single)
        b.branch(checked)
        b.position_at_end(checked)

    counted("input", arity, check_input)
    scratch = b.alloca(f64, b.load(total))               # one state's inputs, copied and converted to float64
    current = b.alloca(f8, MAX_INPUTS)
    counted("pointers", arity, lambda i: b.store(b.gep(scratch, [b.load(b.gep(offset, [i]))]), b.gep(current, [i])))

    # the result: (states,) + shape_out for 2-D inputs, shape_out for 1-D ones
    b.store(states, dims)
    for j in range(MAX_OUTPUT_DIMS):
        b.store(field(_OUT_DIMS + j), b.gep(dims, [b.add(last, c64(j))]))
    null, null64 = ir.Constant(obj, None), ir.Constant(i64.as_pointer(), None)
    out_ndim = b.add(b.trunc(field(_OUT_NDIM), i32), b.trunc(last, i32))

    def allocate(typenum):
        made = b.call(new_array, [b.inttoptr(ndarray, obj), out_ndim, dims, c32(typenum), null64, null, c32(0),
                                  c32(0), null])
        allocated, failed = fn.append_basic_block("allocated"), fn.append_basic_block("no_memory")
        b.cbranch(b.icmp_unsigned("==", made, null), failed, allocated)
        b.position_at_end(failed)
        b.ret(null)                                      # NumPy has set MemoryError
        b.position_at_end(allocated)
        return made

    out = allocate(_NPY_DOUBLE)
    result = b.bitcast(field_of(out, _DATA, obj), f8)
    kernel = b.inttoptr(field(_ADDRESS), ir.FunctionType(i32, [f8.as_pointer(), f8]).as_pointer())
    out_size = field(_OUT_SIZE)
    refused = fn.append_basic_block("refused")

    def copy_value(k, s, j):                             # scratch[offset[k] + j] = input k's value j of state s
        kind, start = b.load(b.gep(how, [k])), b.load(b.gep(base, [k]))
        where = b.add(b.mul(s, b.load(b.gep(between, [k]))), b.mul(j, b.load(b.gep(step, [k]))))
        by64, by32, byint, by_item, is_float, is_int, store = (fn.append_basic_block(name) for name in (
            "f64", "f32", "i64", "item", "float", "int", "store"))
        switch = b.switch(kind, by64)
        switch.add_case(c64(_BY_F32), by32)
        switch.add_case(c64(_BY_I64), byint)
        switch.add_case(c64(_BY_ITEM), by_item)
        values = []
        b.position_at_end(by64)
        values.append((b.load(at(start, where, f64)), b.block))
        b.branch(store)
        b.position_at_end(by32)
        values.append((b.fpext(b.load(at(start, where, f32)), f64), b.block))
        b.branch(store)
        b.position_at_end(byint)
        values.append((b.sitofp(b.load(at(start, where, i64)), f64), b.block))
        b.branch(store)
        b.position_at_end(by_item)
        item = b.load(at(start, where, obj))
        number = b.switch(type_of(item), refused)        # bools, NumPy scalars, strings ...: the checked path
        number.add_case(floattype, is_float)
        number.add_case(scalar, is_float)                # numpy.float64: a float, its value where a float's is
        number.add_case(inttype, is_int)
        b.position_at_end(is_float)
        values.append((field_of(item, _FLOAT_VALUE, f64), b.block))
        b.branch(store)
        b.position_at_end(is_int)
        converted = b.call(long_as_double, [item])
        with b.if_then(b.fcmp_ordered("==", converted, ir.Constant(f64, -1.0)), likely=False):
            failed = fn.append_basic_block("too_large")
            fine = fn.append_basic_block("fine")
            b.cbranch(b.icmp_unsigned("!=", b.call(error_occurred, []), null), failed, fine)
            b.position_at_end(failed)
            b.call(error_clear, [])                      # an int beyond a double's range: the checked path
            b.branch(refused)
            b.position_at_end(fine)
        values.append((converted, b.block))
        b.branch(store)
        b.position_at_end(store)
        value = b.phi(f64)
        for v, block in values:
            value.add_incoming(v, block)
        b.store(value, b.gep(scratch, [b.add(b.load(b.gep(offset, [k])), j)]))

    def place(k, s):                                     # input k of state s: read in place, or copied
        with b.if_else(eq(b.load(b.gep(how, [k])), c64(_IN_PLACE))) as (in_place, copied):
            with in_place:
                start = b.gep(b.load(b.gep(base, [k])), [b.mul(s, b.load(b.gep(between, [k])))])
                b.store(b.bitcast(start, f8), b.gep(current, [k]))
            with copied:
                counted("value", field(b.add(c64(_IN_SIZES), k)), lambda j: copy_value(k, s, j))

    def one_state(s):                                    # place the state's inputs, call the kernel
        counted("copy", arity, lambda k: place(k, s))
        wrote = b.call(kernel, [current, b.gep(result, [b.mul(s, out_size)])])
        next_state = fn.append_basic_block("next_state")
        b.cbranch(eq(wrote, c32(0)), refused, next_state)
        b.position_at_end(next_state)

    counted("state", states, one_state)
    with b.if_then(b.load(single)):                      # float32 in, float32 out (computed in float64)
        narrow = allocate(_NPY_FLOAT)
        values = b.bitcast(field_of(narrow, _DATA, obj), f32.as_pointer())
        counted("narrow", b.mul(states, out_size),
                lambda i: b.store(b.fptrunc(b.load(b.gep(result, [i])), f32), b.gep(values, [i])))
        b.call(decref, [out])
        b.ret(narrow)
    b.ret(out)
    b.position_at_end(refused)
    b.call(decref, [out])
    b.branch(decline)
    b.position_at_end(decline)
    none = b.inttoptr(c64(id(None)), obj)
    b.call(incref, [none])
    b.ret(none)
    return module
