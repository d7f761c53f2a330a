"""Emitting: a traced `rne.codegen.trace.Graph` written out as source code.

One graph, several targets (`Target`), each writing every operation by its
column of the operation table (`rne.codegen.ops.OPS`):

* `PYTHON` -- one state on Python floats: a function of lists that returns a
  tuple, with no NumPy call at all (the one-state fast path);
* `ROWS` -- a batch on NumPy rows ``(N,)``: the same arithmetic, with
  ``np.cos`` and array-valued helpers;
* `NUMBA` -- one state on array elements, writing its outputs into an array:
  a body numba can jit (the simulations' compiled steps).

Only the live part of the graph is written; temporaries used once are written
into their one consumer (fewer stores and loads), with bounded nesting.
"""

from __future__ import annotations

from dataclasses import dataclass

from .ops import ARITHMETIC, OPS
from .trace import Sym

__all__ = ["Target", "PYTHON", "ROWS", "NUMBA", "TARGETS", "emit", "live_ops", "live_nodes", "literal"]


@dataclass(frozen=True)
class Target:
    """How one target writes a function.

    Attributes
    ----------
    name : str
    column : str
        Which source lowering of each operation it takes (`rne.codegen.ops.Op.source`): ``'python'`` (scalars)
        or ``'rows'`` (NumPy rows).
    fail : str or None
        What a scalar target's failed pivot check does (``raise Singular()``); None where the ``rows``
        lowering checks.
    unpack : str
        How a group's scalars are read: ``'tuple'`` (``q0, q1, = q``) or
        ``'index'`` (``q0 = q[0]``).
    result : str
        ``'return'`` (a tuple) or ``'out'`` (``out[i] = ...; return True``).
    """

    name: str
    column: str
    fail: str | None
    unpack: str
    result: str


PYTHON = Target("python", "python", "raise Singular()", "tuple", "return")
ROWS = Target("rows", "rows", None, "tuple", "return")
NUMBA = Target("numba", "python", "return False", "index", "out")
TARGETS = {t.name: t for t in (PYTHON, ROWS, NUMBA)}


def literal(x):
    """The source text of the float ``x`` that evaluates to it in Python and numba, infinities and NaN included.

    ``repr`` writes ``inf`` and ``nan``, names that generated code does not
    define; ``1e999`` is a literal that overflows to infinity.
    """
    x = float(x)
    if x != x:
        return "(1e999 - 1e999)"
    if x in (float("inf"), float("-inf")):
        return "1e999" if x > 0 else "(-1e999)"
    return repr(x)


def live_nodes(graph, outputs):
    """Indices of the nodes the outputs depend on."""
    live = set()
    stack = [v.index for v in outputs if isinstance(v, Sym)]
    while stack:
        k = stack.pop()
        if k in live:
            continue
        live.add(k)
        stack.extend(a.index for a in graph.nodes[k][1] if isinstance(a, Sym))
    return live


def live_ops(graph, outputs):
    """Number of arithmetic operations (``+ - * /``, cos, sin) the outputs need."""
    return sum(graph.nodes[k][0] in ARITHMETIC for k in live_nodes(graph, outputs))


class _Writer:
    """The function being written: what an operation's source lowering (`rne.codegen.ops.Op`) works with.

    Attributes
    ----------
    target : Target
    names : dict
        The name of each node written so far (or its operand's, for a checked pivot), by index.
    body : list of str
        The statements so far.
    pending, depths : dict
        The nodes written into their one consumer: their expression and its nesting, by index.
    depth : int
        The deepest nesting among the operands `ref` gave the node being written.
    """

    def __init__(self, target):
        self.target, self.names, self.body, self.pending, self.depths, self.depth = target, {}, [], {}, {}, 0

    def ref(self, a):
        """The code of operand ``a`` (a plain float, a name, or an inlined expression)."""
        if not isinstance(a, Sym):
            return literal(a)
        k = a.index
        code, d = (self.pending.pop(k), self.depths[k]) if k in self.pending else (self.names[k], 0)
        self.depth = max(self.depth, d)
        if a.sign < 0:
            return f"(-{code})"
        return code


def emit(graph, outputs, signature, target, name="kernel", depth_limit=6, scalars=(), params=()):
    """The source of a function computing ``outputs`` from the inputs.

    Parameters
    ----------
    graph : Graph
    outputs : list of Sym or float
    signature : list of str
        The input groups in argument order (``['q', 'v', 'a']``); each group's
        scalars are named ``q0, q1, ...``.  The ``'numba'`` target takes a
        further argument ``out``.
    target : Target
    name : str
        The function's name.
    scalars : sequence of str
        Groups of one scalar passed as a plain number (a time, a step).
    params : sequence of str
        Further parameters after the groups: the functions the graph invokes
        by a parameter's name (a torque callback).

    Returns
    -------
    str

    Notes
    -----
    An ``invoke`` node (`rne.codegen.trace.Graph.invoke`) becomes a call:
    a kernel (``style 'kernel'``) takes its input groups -- lists of floats
    or rows (Python targets), arrays (numba) -- and gives its results as a
    tuple (Python targets) or writes them into an array and returns False
    for a vanishing pivot (numba: the caller returns False too); a function
    (``style 'function'``, a torque callback) takes a time and groups and
    returns its results.
    """
    live = live_nodes(graph, outputs)
    order = sorted(live)
    uses = dict.fromkeys(order, 0)
    stmt_args = set()
    for k in order:
        op, args = graph.nodes[k]
        for a in args:
            if isinstance(a, Sym):
                uses[a.index] += 1
                if OPS[op].statement:
                    stmt_args.add(a.index)
    for v in outputs:
        if isinstance(v, Sym):
            uses[v.index] += 2                    # an output is always named
    w = _Writer(target)
    for k in order:
        op, args = graph.nodes[k]
        row, w.depth = OPS[op], 0
        lower = row.source(target.column)
        if isinstance(lower, str):
            codes = [w.ref(a) for a in args]
            code = lower.format(*codes, args=", ".join(codes))
        else:
            code = lower(w, k, args)
        if code is None:                          # the lowering wrote its statements and named the node
            continue
        if not row.statement and uses[k] == 1 and k not in stmt_args and w.depth < depth_limit:
            w.pending[k], w.depths[k] = f"({code})", w.depth + 1
        else:
            w.names[k] = f"t{k}"
            w.body.append(f"t{k} = {code}")
    assert not w.pending, "an inlined temporary was never consumed"
    results = [w.ref(v) for v in outputs]
    head = [f"def {name}({', '.join(list(signature) + list(params) + (['out'] if target.result == 'out' else []))}):"]
    for group in signature:
        syms = graph.inputs.get(group, [])
        used = [f"{group}{i}" if s.index in live else "_" for i, s in enumerate(syms)]
        if not any(u != "_" for u in used):
            continue
        if group in scalars:
            head.append(f"    {group}0 = {group}")
        elif target.unpack == "tuple":
            head.append(f"    {', '.join(used)}, = {group}")
        else:
            head += [f"    {u} = {group}[{i}]" for i, u in enumerate(used) if u != "_"]
    lines = head + [f"    {line}" for line in w.body]
    if target.result == "return":
        lines.append(f"    return ({', '.join(results)},)")
    else:
        lines += [f"    out[{i}] = {r}" for i, r in enumerate(results)] + ["    return True"]
    return "\n".join(lines) + "\n"
