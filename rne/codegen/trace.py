"""Tracing: run an algorithm on symbols and keep what it computes as a graph.

A `Graph` is a straight-line program in static single assignment: every
operation the algorithm performs on a traced value (`Sym`) becomes one node,
in the order performed.  On the way

* plain numbers are folded (``0 x``, ``1 x``, ``x + 0`` are never recorded;
  constant offsets are gathered: ``(x + 1) + 2 = x + 3``),
* signs are carried on the values, not recorded (``-x`` costs nothing,
  ``a - (-b)`` becomes ``a + b``),
* repeated subexpressions are recorded once (commutative operands sorted).

`Graph.numbers` is the `rne.numbers.Numbers` of a graph's traced values, so
every algorithm of `rne.algorithms` traces unchanged.  `rne.codegen.emit` writes a graph out as
source code for several targets.
"""

from __future__ import annotations

import math
import numbers

from ..numbers import Numbers

__all__ = ["Graph", "Sym", "Symbols", "COMMUTATIVE"]

#: Operations whose two operands commute (sorted for common subexpressions).
COMMUTATIVE = ("add", "mul")


class Graph:
    """A straight-line program.

    Attributes
    ----------
    nodes : list of (op, args)
        ``op`` is one of ``input, invoke, result, add, sub, mul, scale, offset, div, rdiv,
        cos, sin, gt0, lt0, pivot, absmax`` (``gt0``: 1 where
        the operand is > 0, else 0; ``lt0`` likewise for < 0), the rows of
        `rne.codegen.ops.OPS`; ``args`` holds `Sym` operands,
        plain floats and, for ``input``, ``(group, index)``.
    inputs : dict of str to list of Sym
        The input scalars by group (``'q'``: joint positions ...).
    """

    def __init__(self):
        self.nodes, self._memo, self._offset, self.inputs = [], {}, {}, {}
        self.numbers = Symbols(self)

    def node(self, op, *args, sign=1):
        key = (op, tuple(_key(a) for a in args))
        k = self._memo.get(key)
        if k is None:
            k = len(self.nodes)
            self.nodes.append((op, args))
            self._memo[key] = k
        return Sym(self, k, sign)

    def input(self, group, size):
        """``size`` input symbols of a group, e.g. ``q0 .. q{n-1}``."""
        syms = [self.node("input", group, i) for i in range(size)]
        self.inputs[group] = syms
        return syms

    def call(self, op, *args):
        """A function node (``cos``, ``pos``, ``absmax`` ...) of traced operands."""
        return self.node(op, *args)

    def invoke(self, name, groups, nout, style="kernel"):
        """An opaque call: ``name(*groups)`` -> ``nout`` traced results.

        ``groups`` are sequences of scalars (the callee's input groups);
        ``style`` is ``'kernel'`` (another kernel) or ``'function'`` (a
        function of a time and groups, such as a torque callback).  Each
        target writes the call in its own way (`rne.codegen.emit`).  The call
        is recorded once per distinct arguments.
        """
        sizes = tuple(len(g) for g in groups)
        call = self.node("invoke", (name, sizes, nout, style), *(x for grp in groups for x in grp))
        return [self.node("result", call, k) for k in range(nout)]


def _key(a):
    return (a.index, a.sign) if isinstance(a, Sym) else (type(a).__name__, a)


def _plain(x):
    return type(x) in (float, int)


def _real(x):
    """``x`` is a real number (a Python or NumPy scalar), not another number type."""
    return type(x) in (float, int) or isinstance(x, numbers.Real)


class Sym:
    """A traced value: ``sign * node``.  Arithmetic with plain numbers folds."""

    __slots__ = ("graph", "index", "sign")
    __array_ufunc__ = None

    def __init__(self, graph, index, sign=1):
        self.graph, self.index, self.sign = graph, index, sign

    def _unsigned(self):
        return Sym(self.graph, self.index)

    def __neg__(self):
        return Sym(self.graph, self.index, -self.sign)

    def __pos__(self):
        return self

    def __add__(self, o):
        g, s = self.graph, self.sign
        if not isinstance(o, Sym):
            if not _real(o):                                 # a number type over traced values
                return NotImplemented
            o = float(o)
            if o == 0.0:
                return self
            off = g._offset.get(self.index)
            if off is not None:                              # (y + c) + o = y + (c + o)
                y, c = off
                return (y if s > 0 else -y) + (s * c + o)
            x = self._unsigned()
            out = g.node("offset", x, o) if s > 0 else g.node("offset", -x, o)
            g._offset[out.index] = (x if s > 0 else -x, o)
            return out
        a, b = self._unsigned(), o._unsigned()
        if s == o.sign:                                      # s (a + b)
            a, b = sorted((a, b), key=lambda v: v.index)
            return g.node("add", a, b, sign=s)
        if a.index > b.index:                                # s a - s b = -s (b - a)
            a, b, s = b, a, -s
        return g.node("sub", a, b, sign=s)

    __radd__ = __add__

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        g = self.graph
        if not isinstance(o, Sym):
            if not _real(o):                                 # e.g. a linear form with traced coefficients
                return NotImplemented
            o = float(o)
            if o == 0.0:
                return 0.0
            if abs(o) == 1.0:
                return self if o > 0 else -self
            return g.node("scale", abs(o), self._unsigned(), sign=self.sign if o > 0 else -self.sign)
        a, b = sorted((self._unsigned(), o._unsigned()), key=lambda v: v.index)
        return g.node("mul", a, b, sign=self.sign * o.sign)

    __rmul__ = __mul__

    def __truediv__(self, o):
        g = self.graph
        if not isinstance(o, Sym):
            try:
                o = float(o)
            except TypeError:                                # a composite number (a dual number) takes over
                return NotImplemented
            if math.frexp(o)[0] in (0.5, -0.5):              # a power of two: x / o == x * (1 / o) exactly
                return self * (1.0 / o)
            return g.node("div", self._unsigned(), abs(o), sign=self.sign if o > 0 else -self.sign)
        return g.node("div", self._unsigned(), o._unsigned(), sign=self.sign * o.sign)

    def __rtruediv__(self, o):
        o = float(o)
        if o == 0.0:
            return 0.0
        return self.graph.node("rdiv", abs(o), self._unsigned(), sign=self.sign if o > 0 else -self.sign)

    def __repr__(self):
        return f"{'-' if self.sign < 0 else ''}t{self.index}"


class Symbols(Numbers):
    """`rne.numbers.Numbers` of the traced values of one graph (plain numbers pass through).

    A pivot test is always recorded, also on plain numbers (a pivot that is
    zero for every state, e.g. a massless last link): the kernel then raises
    `rne.numbers.Singular` when it runs, not when it is generated.
    """

    name = "symbols"

    def __init__(self, graph):
        self.graph = graph

    def cos(self, x):
        if _plain(x):
            return math.cos(x)
        return x.graph.call("cos", x._unsigned())            # cos(-x) = cos(x)

    def sin(self, x):
        if _plain(x):
            return math.sin(x)
        return x.graph.node("sin", x._unsigned(), sign=x.sign)

    def positive(self, x):
        if _plain(x):
            return 1.0 if x > 0 else 0.0
        return x.graph.call("gt0" if x.sign > 0 else "lt0", x._unsigned())

    def negative(self, x):
        if _plain(x):
            return 1.0 if x < 0 else 0.0
        return x.graph.call("lt0" if x.sign > 0 else "gt0", x._unsigned())

    def pivot(self, d, tol):
        return self.graph.call("pivot", d, tol)

    def absmax(self, xs):
        syms = [x for x in xs if isinstance(x, Sym)]
        rest = [abs(float(x)) for x in xs if not isinstance(x, Sym)]
        if not syms:
            return max(rest)
        args = sorted({x.index: x._unsigned() for x in syms}.values(), key=lambda v: v.index)
        if rest and max(rest) > 0:
            args.append(max(rest))
        return self.graph.call("absmax", *args)
