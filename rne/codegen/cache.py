"""The kernels of each model, kept apart from the model.

A `rne.model.Model` is immutable and holds no derived data but its own
`~rne.model.Model.constants`; the kernels generated for it live here, in one
`ModelKernels` per model, found by the model's identity and dropped when the
model is.  Generation is guarded by a per-model lock, so threads sharing a
model build each kernel once and never see a half-built one.
"""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
import weakref

import numpy as np

from ..algorithms import KINDS
from ..numbers import Singular
from . import compiled, entry, modules, policy
from .kernels import LOOP, Kernel

__all__ = ["ModelKernels", "of", "fast", "declined"]

#: The package's logger (Python's logging, silent until configured): compiles expected to take at least
#: `NOTICE_SECONDS` are announced at INFO before they start, their time reported after.
_LOG = logging.getLogger("rne")
NOTICE_SECONDS = 1.0

_STORE = {}
_LOCK = threading.Lock()
_F64, _F32 = np.dtype(np.float64), np.dtype(np.float32)
#: The compiled tier is on: numba installed and ``RNE_BACKEND`` is not ``numpy``.
TIER = policy.BACKEND != "numpy" and compiled.available()


class Slot:
    """All the runtime keeps of one kind of one model, for one dtype, gravity mode and set of options.

    Attributes
    ----------
    kernel : rne.codegen.kernels.Kernel or None
        The generated kernel, once generated (float32 slots of kinds without
        a pivot share the float64 slot's).
    compiled : rne.codegen.compiled.Compiled or None
        Its machine code, once compiled or loaded.
    meter : rne.codegen.policy.Meter or None
        The pure path's measured seconds, from its first look at compiling.
    digest : str or None
        Its disk-cache key (with ``meter``).
    on_disk : bool or None
        The disk cache held its machine code when first looked up.
    runner : callable or None
        The one-state runner (float64 slots with the model's gravity).
    uses : int
        Calls counted towards generating a kernel for new options
        (`rne.codegen.policy.WARMUP`).
    """

    __slots__ = ("kernel", "compiled", "meter", "digest", "on_disk", "runner", "uses")

    def __init__(self):
        self.kernel = self.compiled = self.meter = self.digest = self.on_disk = self.runner = None
        self.uses = 0


class ModelKernels:
    """The runtime of one model: one `Slot` per (kind, dtype, gravity, options), and the choice of path.

    Kernels are generated on first use, compiled where the policy says it
    pays (`compiled`), and run one state at a time through `one_state`;
    `takes_kernel` asks the policy which path a call takes.

    Attributes
    ----------
    constants : rne.model.Constants
    n : int
    pairs : int
        Number of (joint, ancestor) pairs: what ``mass`` and ``fd`` grow with.
    gravity : tuple of float
        The model's gravity.
    calls : dict
        The public functions' own memo, per model: e.g. `rne.kinematics`
        keeps there the kind options each ``(link, frame)`` resolves to.
    """

    def __init__(self, model):
        self.id = id(model)
        self.constants = model.constants
        self.n = model.n
        depth = []                                         # bodies from the root to i, i included
        for p in model.parent.tolist():
            depth.append(1 + (depth[p] if p >= 0 else 0))
        self.pairs = sum(depth)
        self.gravity = tuple(float(x) for x in model.gravity)
        self.label = f"{model.name or 'model'}, n = {model.n}"
        self.calls = {}
        self._slots, self._memo = {}, {}
        self._lock = threading.RLock()

    def slot(self, kind, dtype=_F64, gravity="model", options=()):
        """The `Slot` of ``kind`` for ``dtype`` (float64 or float32), ``gravity`` (``'model'`` or ``'arg'``) and
        ``options`` (the kind's options as a tuple of ``(name, hashable value)`` pairs, `rne.algorithms.Kind`)."""
        key = (kind, np.dtype(dtype).char, gravity, options)
        found = self._slots.get(key)
        if found is None:
            with self._lock:
                found = self._slots.setdefault(key, Slot())
        return found

    def slots(self):
        """``[(key, Slot)]``: every slot so far, keyed ``(kind, dtype char, gravity, options)``."""
        return list(self._slots.items())

    def get(self, kind, dtype=_F64, gravity="model", options=()):
        """The `Kernel` of ``kind`` (its pivot tolerance follows ``dtype``).

        ``options``: the kind's options as a tuple of ``(name, hashable value)``
        pairs (see `rne.algorithms.Kind`).
        """
        dtype = np.dtype(dtype) if kind in ("fd", "fd_derivatives") else _F64     # only fd's pivot has a tolerance
        held = self.slot(kind, dtype, gravity, options)
        kern = held.kernel
        if kern is None:
            with self._lock:
                kern = held.kernel
                if kern is None:
                    kern = held.kernel = Kernel(self.constants, kind, gravity, float(np.finfo(dtype).eps), options)
        return kern

    def meter(self, kind, dtype=_F64, gravity="model", options=()):
        """The `rne.codegen.policy.Meter` of ``kind``'s pure path: the seconds it has taken, measured.

        Its work is counted in states times kernel operations.
        """
        held = self.slot(kind, dtype, gravity, options)
        if held.meter is None:
            with self._lock:
                if held.meter is None:
                    held.digest = compiled.digest(self.constants, kind, dtype, gravity, options) if TIER else None
                    held.on_disk = bool(TIER and compiled.on_disk(held.digest))
                    held.meter = policy.Meter(policy.PURE_PER_OP["rows"])
        return held.meter

    def compiled(self, kind, dtype=_F64, gravity="model", options=(), work=0, force=False):
        """The compiled kernel of ``kind``, or None while the compiled tier is off or does not pay.

        Parameters
        ----------
        kind, dtype, gravity, options
            As in `get`; dtype float64 or float32.
        work : float
            The call at hand's work on the pure path, states times kernel
            operations: what it is expected to take (`meter`) counts towards
            `rne.codegen.policy.pays`, beside the seconds measured so far.
        force : bool
            Compile now (`rne.compile`).

        Returns
        -------
        rne.codegen.compiled.Compiled or None
        """
        dtype = np.dtype(dtype)
        if not TIER or dtype not in (_F64, _F32):
            return None
        held = self.slot(kind, dtype, gravity, options)
        comp = held.compiled
        if comp is not None:
            return comp
        with self._lock:
            comp = held.compiled
            if comp is not None:
                return comp
            meter = self.meter(kind, dtype, gravity, options)
            kern = self.get(kind, dtype, gravity, options)
            if force or (policy.pays(meter.expected(work), kern.ops, compiled.loaded(), held.on_disk)
                         and modules.room()):
                per_state = [g != "g" for g in kern.signature]
                sizes = [len(kern.graph.inputs.get(g, ())) for g in kern.signature]
                label = f"{kind} of {self.label}"
                estimate = 0.0 if held.on_disk else policy.compile_cost(kern.ops, compiled.loaded())
                if estimate >= NOTICE_SECONDS:
                    _LOG.info("rne: compiling %s (%d operations): about %.1f s, once; kept in %s", label, kern.ops,
                              estimate, compiled.cache_dir() or "memory (no usable disk cache)")
                start = time.perf_counter()
                comp = compiled.compile_kernel(kern, held.digest, per_state, sizes, dtype, label)
                took = time.perf_counter() - start
                _LOG.log(logging.INFO if took >= NOTICE_SECONDS else logging.DEBUG, "rne: %s ready in %.2f s (%s)",
                         label, took, "from the disk cache" if comp.cached and held.on_disk else
                         "cached on disk" if comp.cached else "in memory")
                held.compiled = comp
                if dtype == _F64 and gravity == "model":       # the one-state path takes it from the next call
                    held.runner = None
                    if not options:
                        fast(kind).pop(self.id, None)
        return comp

    def modules(self):
        """The generated modules this model's compiled kernels and simulation steps use."""
        found = [held.compiled.module for _, held in self.slots() if held.compiled is not None]
        for value in list(self._memo.values()):
            for item in (value.values() if isinstance(value, dict) else (value,)):
                module = sys.modules.get(getattr(getattr(item, "py_func", None), "__module__", None) or "")
                if module is not None and module.__name__.startswith("rne_kernel_"):
                    found.append(module)
        return found

    def is_compiled(self, kind, dtype=_F64):
        """Whether a compiled kernel of ``kind`` for ``dtype`` is in use (compiled or loaded, any options)."""
        char = np.dtype(dtype).char
        return any(key[0] == kind and key[1] == char and held.compiled is not None for key, held in self.slots())

    def memo(self, key, build):
        """A per-model memo for code that higher layers generate for this model (the simulation steps).

        ``build()`` runs once per key, under the model's lock; the value lives
        and dies with the model's other kernels.
        """
        value = self._memo.get(key)
        if value is None:
            with self._lock:
                value = self._memo.get(key)
                if value is None:
                    value = self._memo[key] = build()
        return value

    def variants(self, kind):
        """The options of the kernels of ``kind`` generated so far (a set)."""
        return {key[3] for key, held in self.slots() if key[0] == kind and held.kernel is not None}

    def has(self, kind, options):
        """A kernel of ``kind`` with these options exists (any dtype or gravity)."""
        return any(key[0] == kind and key[3] == options and held.kernel is not None for key, held in self.slots())

    def takes_kernel(self, kernel, kind=None, size=1, options=()):
        """Whether a call of ``size`` states runs through the kernel: `rne.codegen.policy.use_kernel` on this
        model's numbers (a call of a new set of options counted towards its `~rne.codegen.policy.WARMUP`)."""
        generated = not options or self.has(kind, options)
        return policy.use_kernel(kernel, kind, size, pairs=self.pairs, n=self.n, generated=generated,
                                 uses=lambda: self.count(kind, options),
                                 variants=0 if generated else len(self.variants(kind)),
                                 ops=lambda: self.get(kind, options=options).ops)

    def count(self, kind, options):
        """Count one more call of ``kind`` with ``options``; returns the calls so far, this one included."""
        held = self.slot(kind, options=options)
        with self._lock:
            held.uses += 1
            return held.uses

    def one_state(self, kind, options=()):
        """``run(*arrays)``: one float64 state, or a few, through the fastest kernel.

        ``options`` as in `get`; each ``(kind, options)`` has its own runner.

        The compiled kernel when the tier has it -- through its C-level entry
        point `rne.codegen.entry`, a tenth of a microsecond from Python and
        back, which takes float64, float32 and int64 arrays of any strides, ``(n,)``
        or ``(k, n)`` with a few states, and lists and tuples of one state's
        numbers; else the Python-float kernel, whose calls count towards
        compiling it, which takes float64 arrays ``(n,)`` or ``(..., n)``
        with at most `rne.codegen.kernels.LOOP` states (the type and shape
        are checked before any conversion, so that a large batch costs
        nothing here).  Returns the result array, or None for anything else,
        a non-finite input and a vanishing pivot: the caller converts once
        and tries again (`rne._checks.one_state_again`), else its checked
        path takes the call and raises the clear errors.
        """
        held = self.slot(kind, options=options)
        run = held.runner
        if run is None:
            shape_out = KINDS[kind].shape(self.n)
            comp = None
            if not self.takes_kernel(None, kind, 1, options):
                if options:
                    return declined              # not kept: the policy may take the kernel at a later call
                run = declined                   # the model is too large for kernels: for good
            elif (comp := self.compiled(kind, options=options)) is not None:
                run = _one_compiled(comp, shape_out, self.get(kind, options=options).ops)
            else:
                kern = self.get(kind, options=options)
                meter = self.meter(kind, options=options)

                def promote(seconds, calls):             # the calls' measured seconds towards compiling
                    meter.add(seconds, runs=calls)
                    return self.compiled(kind, options=options) is not None
                run = _one_state(kern.single, self.n, shape_out, promote)
            held.runner = run
            if not options:
                fast(kind)[self.id] = run
        return run


def declined(*arrays):
    """The runner `ModelKernels.one_state` returns when the policy declines: always None."""
    return None


#: Calls of the one-state path between two looks at whether compiling pays.
PROMOTE_EVERY = 4096


def _one_state(fn, n, shape_out, promote):
    """The one-state runner of a Python-float kernel ``fn``; its calls' time, measured, goes to ``promote``."""
    clock, seen = policy.clock, [0, 0.0]                 # calls and their seconds since the last look

    def run(*arrays):
        began = clock()
        out = compute(*arrays)
        seen[1] += clock() - began
        seen[0] += 1
        if seen[0] >= PROMOTE_EVERY and TIER:
            calls, seconds = seen
            seen[:] = 0, 0.0
            if promote(seconds, calls):
                return None                              # the caller's next call takes the compiled kernel
        return out

    shape1, ndarray, f64, isfinite, array = (n,), np.ndarray, _F64, math.isfinite, np.array
    most = LOOP * n

    def compute(*arrays):
        shape = arrays[0].shape if type(arrays[0]) is ndarray else None
        if shape == shape1:                              # one state
            lists = []
            for x in arrays:
                if type(x) is not ndarray or x.dtype is not f64 or x.shape != shape1:
                    return None
                x = x.tolist()
                if not isfinite(sum(x)):
                    return None
                lists.append(x)
            try:
                result = fn(*lists)
            except Singular:
                return None
            if not isfinite(sum(result)):                # overflowed: the checked path says so
                return None
            return array(result).reshape(shape_out)
        if shape is None or len(shape) < 2 or shape[-1] != n or arrays[0].size > most:
            return None
        cols = []                                        # a few states, one by one on floats
        for x in arrays:
            if type(x) is not ndarray or x.dtype is not f64 or x.shape != shape:
                return None
            x = x.reshape(-1, n).tolist()
            if not isfinite(sum(map(sum, x))):
                return None
            cols.append(x)
        try:
            out = array([fn(*state) for state in zip(*cols)])
        except Singular:
            return None
        if not isfinite(out.sum()):
            return None
        return out.reshape(shape[:-1] + shape_out)

    return run


def _one_compiled(comp, shape_out, ops):
    """The one-state runner of a compiled kernel: its C-level entry point, else numba's dispatch."""
    most = policy.PARALLEL_OPS // max(ops, 1)           # beyond: the batch path, over all cores
    if comp.c_one is not None:
        run = entry.bind(comp.c_one.address, comp.sizes, shape_out, most)
        if run is not None:
            return run
    one, few, empty, size, ndarray, f64, isfinite = (comp.one_checked, comp.few_checked, np.empty,
                                                     int(np.prod(shape_out)), np.ndarray, _F64, math.isfinite)
    matrix = shape_out if len(shape_out) > 1 else None

    def run(*arrays):                                    # the compiled code checks sizes and finiteness
        ndim = arrays[0].ndim if type(arrays[0]) is ndarray else 0
        for x in arrays:                                 # the types the machine code takes, and only those
            if type(x) is not ndarray or x.ndim != ndim or x.dtype is not f64:
                return None
        if ndim == 1:
            out = empty(size)
            if not one(*arrays, out) or not isfinite(out.sum()):
                return None
            return out if matrix is None else out.reshape(matrix)
        if ndim != 2 or arrays[0].shape[0] > most:
            return None
        out = empty((arrays[0].shape[0], size))
        if not few(*arrays, out) or not isfinite(out.sum()):
            return None
        return out.reshape(arrays[0].shape[:1] + shape_out)

    return run


def of(model):
    """The `ModelKernels` of ``model``."""
    store = _STORE.get(id(model))
    if store is None:
        with _LOCK:
            store = _STORE.get(id(model))
            if store is None:
                store = _STORE[id(model)] = ModelKernels(model)
                weakref.finalize(model, _forget, id(model))
    return store


_FAST = {}


def fast(kind):
    """The one-state runners of ``kind`` by model identity, ``{id(model): run}`` (see `ModelKernels.one_state`).

    The public functions look their runner up here first: one dictionary
    lookup per call.  Entries leave with their model.
    """
    table = _FAST.get(kind)
    if table is None:
        table = _FAST.setdefault(kind, {})
    return table


def _forget(key):
    store = _STORE.pop(key, None)
    for table in _FAST.values():
        table.pop(key, None)
    if store is not None:
        names = {m.__name__ for m in store.modules()}
        del store
        in_use = {m.__name__ for other in list(_STORE.values()) for m in other.modules()}
        modules.release(names - in_use)
