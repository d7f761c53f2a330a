"""The kernels of each model, kept apart from the model.

A `rne.model.Model` is immutable and holds no derived data but its own
`~rne.model.Model.constants`; the kernels generated for it live here, in one
`ModelKernels` per model, found by the model's identity and dropped when the
model is.  Generation is guarded by a per-model lock, so threads sharing a
model build each kernel once and never see a half-built one.
"""

from __future__ import annotations

import math
import threading
import weakref

import numpy as np

from ..algorithms import KINDS
from ..numbers import Singular
from .kernels import LOOP, Kernel
from .policy import use_kernel

__all__ = ["ModelKernels", "of", "declined"]

_STORE = {}
_LOCK = threading.Lock()
_F64 = np.dtype(np.float64)


class ModelKernels:
    """The kernels of one model, generated on first use.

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
        keeps there the one-state runner of each ``(link, frame)`` it has
        resolved to kind options.
    """

    def __init__(self, model):
        self.constants = model.constants
        self.n = model.n
        self.pairs = sum(len(model.ancestors(i)) for i in range(model.n))
        self.gravity = tuple(float(x) for x in model.gravity)
        self.calls = {}
        self._kernels, self._fast, self._uses, self._lock = {}, {}, {}, threading.Lock()

    def get(self, kind, dtype=_F64, gravity="model", options=()):
        """The `Kernel` of ``kind`` (its pivot tolerance follows ``dtype``).

        ``options``: the kind's options as a tuple of ``(name, hashable value)``
        pairs (see `rne.algorithms.Kind`).
        """
        dtype = np.dtype(dtype)
        key = (kind, dtype.char if kind == "fd" else "d", gravity, options)
        kern = self._kernels.get(key)
        if kern is None:
            with self._lock:
                kern = self._kernels.get(key)
                if kern is None:
                    kern = Kernel(self.constants, kind, gravity, float(np.finfo(dtype).eps), options)
                    self._kernels[key] = kern
        return kern

    def variants(self, kind):
        """The options of the kernels of ``kind`` generated so far (a set)."""
        return {key[3] for key in list(self._kernels) if key[0] == kind}

    def has(self, kind, options):
        """A kernel of ``kind`` with these options exists (any dtype or gravity)."""
        return any(key[0] == kind and key[3] == options for key in list(self._kernels))

    def count(self, kind, options):
        """Count one more call of ``kind`` with ``options``; returns the calls so far, this one included."""
        key = (kind, options)
        self._uses[key] = uses = self._uses.get(key, 0) + 1
        return uses

    def one_state(self, kind, options=()):
        """``run(*arrays)``: one float64 state, or a few, through the Python-float kernel.

        ``options`` as in `get`; each ``(kind, options)`` has its own runner.

        Takes arrays of exactly type ``ndarray``, dtype float64 and one shape:
        ``(n,)``, or ``(..., n)`` with at most `rne.codegen.kernels.LOOP`
        states, all finite (the type and shape are checked before any
        conversion, so that a large batch costs nothing here).  Returns the
        result array, or None for anything else and for a vanishing pivot: the
        caller's checked path then takes the call and raises the clear errors.
        """
        key = (kind, options) if options else kind
        run = self._fast.get(key)
        if run is None:
            if not use_kernel(self, None, kind, 1, options):
                return declined                  # not kept: the policy may take the kernel later
            run = _one_state(self.get(kind, options=options).single, self.n, KINDS[kind].shape(self.n))
            self._fast[key] = run
        return run


def declined(*arrays):
    """The runner `ModelKernels.one_state` returns when the policy declines: always None."""
    return None


def _one_state(fn, n, shape_out):
    shape1, ndarray, f64, isfinite, array = (n,), np.ndarray, _F64, math.isfinite, np.array
    most = LOOP * n

    def run(*arrays):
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
                out = array(fn(*lists))
            except Singular:
                return None
            return out.reshape(shape_out)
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
        return out.reshape(shape[:-1] + shape_out)

    return run


def of(model):
    """The `ModelKernels` of ``model``."""
    store = _STORE.get(id(model))
    if store is None:
        with _LOCK:
            store = _STORE.get(id(model))
            if store is None:
                store = _STORE[id(model)] = ModelKernels(model)
                weakref.finalize(model, _STORE.pop, id(model), None)
    return store
