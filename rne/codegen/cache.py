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

__all__ = ["ModelKernels", "of"]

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
    """

    def __init__(self, model):
        self.constants = model.constants
        self.n = model.n
        self.pairs = sum(len(model.ancestors(i)) for i in range(model.n))
        self.gravity = tuple(float(x) for x in model.gravity)
        self._kernels, self._fast, self._lock = {}, {}, threading.Lock()

    def get(self, kind, dtype=_F64, gravity="model", options=()):
        """The `Kernel` of ``kind`` (its pivot tolerance follows ``dtype``).

        ``options``: the kind's options as a tuple of ``(name, hashable value)``
        pairs (see `rne.algorithms.Kind`).
        """
        dtype = np.dtype(dtype)
        key = (kind, dtype.char if kind in ("fd", "fd_derivatives") else "d", gravity, options)
        kern = self._kernels.get(key)
        if kern is None:
            with self._lock:
                kern = self._kernels.get(key)
                if kern is None:
                    kern = Kernel(self.constants, kind, gravity, float(np.finfo(dtype).eps), options)
                    self._kernels[key] = kern
        return kern

    def one_state(self, kind):
        """``run(*arrays)``: one float64 state, or a few, through the Python-float kernel.

        Takes arrays of exactly type ``ndarray``, dtype float64 and one shape:
        ``(n,)``, or ``(..., n)`` with at most `rne.codegen.kernels.LOOP`
        states, all finite (the type and shape are checked before any
        conversion, so that a large batch costs nothing here).  Returns the
        result array, or None for anything else and for a vanishing pivot: the
        caller's checked path then takes the call and raises the clear errors.
        """
        run = self._fast.get(kind)
        if run is None:
            run = (_one_state(self.get(kind).single, self.n, KINDS[kind].shape(self.n)) if use_kernel(self, None, kind)
                   else _declined)
            self._fast[kind] = run
        return run


def _declined(*arrays):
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
