"""The operations of a traced graph: one row each, with every way the package writes it.

A node of a `rne.codegen.trace.Graph` is ``(op, args)``; `OPS` holds, per
operation, its arity and its lowerings:

* ``python`` -- source on scalars: Python floats (`rne.codegen.emit.PYTHON`)
  and numba's array elements (`rne.codegen.emit.NUMBA`);
* ``rows`` -- source on NumPy rows ``(N,)`` (`rne.codegen.emit.ROWS`); the
  ``python`` one where None;
* ``llvm`` -- LLVM instructions (`rne.codegen.llvm`), on scalars or one state
  per vector lane.

A source lowering is a format of the operands' code (``{0}``, ``{1}`` ...;
``{args}``: all of them, comma-joined), or a function ``lower(w, k, args)``
of the writer ``w`` (`rne.codegen.emit`: ``w.ref(a)`` the code of an operand,
``w.names``, ``w.body``, ``w.target``) and the node's index: an expression,
or None when it wrote its own statements and named node ``k``.  An LLVM
lowering is a function ``lower(lo, args)`` of the function being written
(``lo.builder``, ``lo.ref(a)`` an operand's value, ``lo.flags`` ...; see
`rne.codegen.llvm`) that returns the node's value.

Adding an operation is one row here (and its recording in
`rne.codegen.trace`).  Derivatives have no rules at this level: the
derivative kinds trace the algorithms on dual numbers
(`rne.numbers.DualNumbers`), whose arithmetic is recorded as these same
operations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

__all__ = ["Op", "OPS", "ARITHMETIC"]


@dataclass(frozen=True)
class Op:
    """One operation: its operands and how each target writes it (see above).

    Attributes
    ----------
    name : str
    arity : int or None
        The number of operands (``args``); None: one or more.
    python, rows : str or callable or None
        The source lowerings on scalars and on NumPy rows (``rows`` None: as
        ``python``).
    llvm : callable
        ``llvm(lo, args) -> value``.
    arithmetic : bool
        An arithmetic operation (``+ - * /``, cos, sin), counted by
        `rne.codegen.emit.live_ops`.
    statement : bool
        Written as a statement: its operands and its value are named, never
        written into an expression.
    """

    name: str
    arity: int | None
    python: str | Callable[..., Any]
    rows: str | Callable[..., Any] | None
    llvm: Callable[..., Any]
    arithmetic: bool = False
    statement: bool = False

    def source(self, column):
        """The source lowering of a column, ``'python'`` or ``'rows'``."""
        return self.rows if column == "rows" and self.rows is not None else self.python


# ------------------------------------------------------------------ source lowerings beyond a format
def _input(w, k, args):
    """Input scalar ``args[1]`` of group ``args[0]``: the name the function's head unpacks it to."""
    w.names[k] = f"{args[0]}{args[1]}"


def _offset(w, k, args):
    """``x + c``, written ``x - |c|`` for a negative constant."""
    x, c = w.ref(args[0]), float(args[1])
    return f"{x} + {w.ref(c)}" if c > 0 else f"{x} - {w.ref(-c)}"


def _absmax(w, k, args):
    codes = [w.ref(a) for a in args]
    return f"max({', '.join(f'abs({c})' for c in codes)})" if len(codes) > 1 else f"abs({codes[0]})"


def _check(w, k, args):
    """A scalar target's pivot: a statement that fails as the target does (`rne.codegen.emit.Target.fail`);
    the pivot's value is its operand."""
    d, tol = w.ref(args[0]), w.ref(args[1])
    w.body.append(f"if not {d} > {tol}: {w.target.fail}")
    w.names[k] = d


def _call(w, k, args):
    """An ``invoke`` (`rne.codegen.trace.Graph.invoke`): a call, as `rne.codegen.emit.emit` describes."""
    (callee, sizes, nout, style), flat = args[0], [w.ref(a) for a in args[1:]]
    groups, at = [], 0
    for size in sizes:
        groups.append(flat[at:at + size])
        at += size
    pack = (lambda g: f"[{', '.join(g)}]") if w.target.unpack == "tuple" else (lambda g: f"np.array(({', '.join(g)},))")
    if style == "function":
        return f"{callee}({groups[0][0]}, {', '.join(pack(g) for g in groups[1:])})"
    if w.target.result == "out":
        w.body += [f"t{k} = np.empty({nout})",
                   f"if not {callee}({', '.join(pack(g) for g in groups)}, t{k}): return False"]
        w.names[k] = f"t{k}"
        return None
    return f"{callee}({', '.join(pack(g) for g in groups)})"


def _element(w, k, args):
    """Result ``args[1]`` of an ``invoke``."""
    return f"{w.names[args[0].index]}[{args[1]}]"


# ------------------------------------------------------------------ LLVM lowerings
def _binary(method, fused=True):
    """``builder.<method>(x, y)`` of the two operands, with the fast-math flags where ``fused``."""
    def lower(lo, args):
        return getattr(lo.builder, method)(lo.ref(args[0]), lo.ref(args[1]), flags=lo.flags if fused else ())
    return lower


def _indicator(comparison):
    """1.0 where ``x <comparison> 0``, else 0.0."""
    def lower(lo, args):
        zero = lo.const(0.0)
        return lo.builder.select(lo.builder.fcmp_ordered(comparison, lo.ref(args[0]), zero), lo.const(1.0), zero)
    return lower


def _absmax_llvm(lo, args):
    builder, fabs = lo.builder, lo.intrinsic("llvm.fabs")
    acc = builder.call(fabs, [lo.ref(args[0])])
    for a in args[1:]:
        b = builder.call(fabs, [lo.ref(a)])
        acc = builder.select(builder.fcmp_ordered(">", b, acc), b, acc)
    return acc


def _pivot_llvm(lo, args):
    """The pivot itself; ``pivot > tolerance`` joins the function's all-pivots-positive flag."""
    d = lo.ref(args[0])
    lo.check(lo.builder.fcmp_ordered(">", d, lo.ref(args[1])))
    return d


def _trig(name):
    """``cos`` or ``sin`` of the operand (the sine and cosine of an angle written once: `rne.codegen.llvm.sincos`)."""
    return lambda lo, args: lo.trig(name, args[0])


_MUL, _DIV = _binary("fmul"), _binary("fdiv", fused=False)


def _ADD(lo, args):
    """``x + y``: `rne.codegen.llvm._Lowering.add` (a product operand fused into it where fusing is allowed)."""
    return lo.add(*args)


def _SUB(lo, args):
    """``x - y``, the same way."""
    return lo.add(*args, minus=True)


#: Every operation of a traced graph, by name.
OPS = {op.name: op for op in [
    #  name      arity python (scalars)               rows               llvm
    Op("input",  2,    _input,                        None,              lambda lo, a: lo.input(*a)),
    Op("add",    2,    "{0} + {1}",                   None,              _ADD, arithmetic=True),
    Op("offset", 2,    _offset,                       None,              _ADD, arithmetic=True),
    Op("sub",    2,    "{0} - {1}",                   None,              _SUB, arithmetic=True),
    Op("mul",    2,    "{0} * {1}",                   None,              _MUL, arithmetic=True),
    Op("scale",  2,    "{0} * {1}",                   None,              _MUL, arithmetic=True),
    Op("div",    2,    "{0} / {1}",                   None,              _DIV, arithmetic=True),
    Op("rdiv",   2,    "{0} / {1}",                   None,              _DIV, arithmetic=True),
    Op("cos",    1,    "cos({0})",                    None,              _trig("cos"), arithmetic=True),
    Op("sin",    1,    "sin({0})",                    None,              _trig("sin"), arithmetic=True),
    Op("gt0",    1,    "(1.0 if {0} > 0.0 else 0.0)", "gt0({0})",        _indicator(">")),
    Op("lt0",    1,    "(1.0 if {0} < 0.0 else 0.0)", "lt0({0})",        _indicator("<")),
    Op("absmax", None, _absmax,                       "absmax({args})",  _absmax_llvm),
    Op("pivot",  2,    _check,                        "pivot({0}, {1})", _pivot_llvm, statement=True),
    Op("invoke", None, _call,                         None,              lambda lo, a: lo.invoke(*a), statement=True),
    Op("result", 2,    _element,                      None,              lambda lo, a: lo.result(*a)),
]}

#: The arithmetic operations (counted by `rne.codegen.emit.live_ops`).
ARITHMETIC = tuple(name for name, op in OPS.items() if op.arithmetic)
