"""Kernels: one computation of one model as generated straight-line code.

A kernel is a kind of `rne.algorithms.KINDS` (``rnea``, ``bias``,
``gravity``, ``mass``, ``fd``, ``fkine``, ``jacobian``) traced on one model's
constants and the kind's options (a link, a tool pose, the axes of a
Jacobian): the model's numbers and the options folded in, the joint variables
(and, if asked, gravity) as inputs.
The graph is emitted twice -- for Python floats (one state, no NumPy call)
and for NumPy rows (a batch) -- and both are compiled with ``exec``.

Gravity is folded as a constant when a call uses the model's gravity; a call
with another gravity uses a second kernel that takes it as an argument.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from ..algorithms import INPUTS, KINDS
from ..numbers import Singular
from .._vec import Vec
from .emit import TARGETS, emit, live_ops
from .trace import Graph

__all__ = ["Kernel", "trace", "namespace", "LOOP"]

#: Batches of up to this many states run state by state on Python floats:
#: below about 30 states (3- and 6-joint arms) the float arithmetic beats the
#: per-operation overhead of NumPy rows.
LOOP = 24


#: float64 machine epsilon, the pivot tolerance of float64 kernels.
_EPS = float(np.finfo(np.float64).eps)


def trace(constants, kind, gravity="model", eps=_EPS, options=()):
    """Trace one kind on a model's constants.

    Parameters
    ----------
    constants : rne.model.Constants
    kind : str
        A key of `rne.algorithms.KINDS`.
    gravity : {'model', 'arg'}
        Fold the model's gravity, or make it the input group ``g``.
    eps : float
        Machine epsilon of the working precision (``fd``'s pivot tolerance).
    options : tuple of (str, value)
        The kind's options (see `rne.algorithms.Kind`).

    Returns
    -------
    graph : Graph
    outputs : list of Sym or float
    signature : list of str
        The input groups in argument order (the `rne.algorithms.INPUTS` prefixes).
    """
    spec = KINDS[kind]
    graph = Graph()
    n = constants.n
    signature = [INPUTS[name][0] for name in spec.inputs]
    inputs = [graph.input(INPUTS[name][0], INPUTS[name][1](n)) for name in spec.inputs]
    g = constants.gravity
    if gravity == "arg" and spec.gravity:
        g = Vec(*graph.input("g", 3))
        signature.append("g")
    return graph, spec.fn(constants, graph.numbers, g, *inputs, eps=eps, **dict(options)), signature


def _gt0(x):
    return (x > 0).astype(x.dtype) if isinstance(x, np.ndarray) else (1.0 if x > 0 else 0.0)


def _lt0(x):
    return (x < 0).astype(x.dtype) if isinstance(x, np.ndarray) else (1.0 if x < 0 else 0.0)


def _pivot(d, tol):
    ok = np.asarray(d > tol)
    if not ok.all():
        raise Singular(int(np.flatnonzero(~ok.reshape(-1))[0]) if ok.ndim else None)
    return d


def _absmax(*x):
    return np.max(np.abs(np.array(np.broadcast_arrays(*x))), axis=0)


_NAMESPACES = {
    "python": {"cos": math.cos, "sin": math.sin, "Singular": Singular},
    "rows": {"cos": np.cos, "sin": np.sin, "gt0": _gt0, "lt0": _lt0, "pivot": _pivot, "absmax": _absmax},
}


def namespace(target):
    """The names generated code of a target calls (``cos``, ``gt0``, ``Singular`` ...), a fresh dict."""
    return dict(_NAMESPACES[target])


def _compile(src, target, label):
    ns = namespace(target)
    exec(compile(src, f"<rne kernel {label} ({target})>", "exec"), ns)
    return ns["kernel"]


class Kernel:
    """One kind of one model, generated and compiled.

    Attributes
    ----------
    kind : str
    graph : Graph
        The traced computation.
    outputs : list
    signature : list of str
        Input groups in argument order (``q, v, a, u`` and ``g``).
    size : int
        Number of outputs (``prod(shape(n))``: ``n``, or ``n * n`` for ``mass``).
    ops : int
        Arithmetic operations left after folding.
    single : callable
        ``single(q, ...)`` on lists of floats -> tuple of floats.
    batch : callable
        The same on NumPy rows -> tuple of rows (or floats for constant outputs).
    """

    def __init__(self, constants, kind, gravity="model", eps=_EPS, options=()):
        self.kind = kind
        self.graph, self.outputs, self.signature = trace(constants, kind, gravity, eps, options)
        self.size = len(self.outputs)
        self.ops = live_ops(self.graph, self.outputs)
        label = f"{kind}, n = {constants.n}"
        self.single = _compile(self.source("python"), "python", label)
        self.batch = _compile(self.source("rows"), "rows", label)

    def source(self, target="python"):
        """The generated code for a target (``'python'``, ``'rows'``, ``'numba'``)."""
        return emit(self.graph, self.outputs, self.signature, TARGETS[target])

    def rows(self, args, N, dtype):
        """Run on ``(n, N)`` arrays (and gravity as a 3-sequence, if an input).

        Up to `LOOP` states run state by state on Python floats, a larger
        batch on rows in chunks of `rne._checks.CHUNK` states.  Returns ``(size, N)``;
        a vanishing pivot raises `rne.numbers.Singular` with the state's index.
        """
        rows = [x for x in args if isinstance(x, np.ndarray) and x.ndim == 2]
        extra = args[len(rows):]                         # gravity, when it is an input
        out = np.empty((self.size, N), dtype)
        if N > LOOP:
            step = _checks.CHUNK
            for s in range(0, N, step):
                part = slice(s, s + step)
                try:
                    res = self.batch(*(x[:, part] for x in rows), *extra)
                except Singular as err:
                    raise Singular(s + (err.index or 0)) from None
                for i, r in enumerate(res):
                    out[i, part] = r
            return out
        cols = [x.T.tolist() for x in rows]
        single = self.single
        for j in range(N):
            try:
                out[:, j] = single(*(col[j] for col in cols), *extra)
            except Singular:
                raise Singular(j) from None
        return out
