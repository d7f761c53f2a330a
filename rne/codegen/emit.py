"""Emitting: a traced `rne.codegen.trace.Graph` written out as source code.

One graph, several targets, each a small table of how to write an operation
(`Target`):

* `PYTHON` -- one state on Python floats: a function of lists that returns a
  tuple, with no NumPy call at all (the one-state fast path);
* `ROWS` -- a batch on NumPy rows ``(N,)``: the same arithmetic, with
  ``np.cos`` and array-valued helpers;
* `NUMBA` -- one state on array elements, writing its outputs into an array:
  the body the compiled tier (`rne.codegen.compiled`) jits.

Only the live part of the graph is written; temporaries used once are written
into their one consumer (fewer stores and loads), with bounded nesting.
"""

from __future__ import annotations

from dataclasses import dataclass

from .trace import Sym

__all__ = ["Target", "PYTHON", "ROWS", "NUMBA", "TARGETS", "emit", "live_ops", "live_nodes", "literal"]

#: Arithmetic operations (counted by `live_ops`).
ARITHMETIC = ("add", "sub", "mul", "scale", "offset", "div", "rdiv", "cos", "sin")

_INFIX = {"add": "{0} + {1}", "sub": "{0} - {1}", "mul": "{0} * {1}", "scale": "{0} * {1}", "div": "{0} / {1}",
          "rdiv": "{0} / {1}", "cos": "cos({0})", "sin": "sin({0})"}


@dataclass(frozen=True)
class Target:
    """How one target writes what is not plain arithmetic.

    Attributes
    ----------
    name : str
    gt0, lt0 : str
        Format of the indicator ``1 if x > 0 else 0`` (``< 0``) of ``{0}``.
    absmax : str
        Format of ``max |args|`` given ``{args}`` (comma-joined), or None to
        write ``max(abs(a), abs(b), ...)``.
    pivot : str
        How pivot ``{0}`` is checked against tolerance ``{1}``: a statement
        (``if ...``, then the pivot is ``{0}`` itself) or an expression with
        the pivot's value.
    unpack : str
        How a group's scalars are read: ``'tuple'`` (``q0, q1, = q``) or
        ``'index'`` (``q0 = q[0]``).
    result : str
        ``'return'`` (a tuple) or ``'out'`` (``out[i] = ...; return True``).
    """

    name: str
    gt0: str
    lt0: str
    absmax: str | None
    pivot: str
    unpack: str
    result: str


PYTHON = Target("python", "(1.0 if {0} > 0.0 else 0.0)", "(1.0 if {0} < 0.0 else 0.0)", None,
                "if not {0} > {1}: raise Singular()", "tuple", "return")
ROWS = Target("rows", "gt0({0})", "lt0({0})", "absmax({args})", "pivot({0}, {1})", "tuple", "return")
NUMBA = Target("numba", "(1.0 if {0} > 0.0 else 0.0)", "(1.0 if {0} < 0.0 else 0.0)", None,
               "if not {0} > {1}: return False", "index", "out")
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
        op, args = graph.nodes[k]
        if op != "input":
            stack.extend(a.index for a in args if isinstance(a, Sym))
    return live


def live_ops(graph, outputs):
    """Number of arithmetic operations (``+ - * /``, cos, sin) the outputs need."""
    return sum(graph.nodes[k][0] in ARITHMETIC for k in live_nodes(graph, outputs))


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
        if op == "input":
            continue
        for a in args:
            if isinstance(a, Sym):
                uses[a.index] += 1
                if op in ("pivot", "invoke"):
                    stmt_args.add(a.index)
    for v in outputs:
        if isinstance(v, Sym):
            uses[v.index] += 2                    # an output is always named
    names, pending, depth = {}, {}, {}
    body = []

    def ref(a):
        """The code of operand ``a`` (a plain float, a name, or an inlined expression)."""
        if not isinstance(a, Sym):
            return literal(a)
        k = a.index
        code, d = (pending.pop(k), depth[k]) if k in pending else (names[k], 0)
        ref.depth = max(ref.depth, d)
        if a.sign < 0:
            return f"(-{code})"
        return code

    for k in order:
        op, args = graph.nodes[k]
        if op == "input":
            names[k] = f"{args[0]}{args[1]}"
            continue
        ref.depth = 0
        if op == "pivot":
            d, tol = ref(args[0]), ref(args[1])
            if target.pivot.startswith("if "):          # a check, then the pivot is its operand
                body.append(target.pivot.format(d, tol))
                names[k] = d
            else:
                body.append(f"t{k} = {target.pivot.format(d, tol)}")
                names[k] = f"t{k}"
            continue
        if op == "invoke":
            (callee, sizes, nout, style), flat = args[0], [ref(a) for a in args[1:]]
            groups, at = [], 0
            for size in sizes:
                groups.append(flat[at:at + size])
                at += size
            pack = (lambda g: f"[{', '.join(g)}]") if target.unpack == "tuple" else \
                (lambda g: f"np.array(({', '.join(g)},))")
            if style == "function":
                call = f"{callee}({groups[0][0]}, {', '.join(pack(g) for g in groups[1:])})"
                body.append(f"t{k} = {call}")
            elif target.result == "out":
                body += [f"t{k} = np.empty({nout})",
                         f"if not {callee}({', '.join(pack(g) for g in groups)}, t{k}): return False"]
            else:
                body.append(f"t{k} = {callee}({', '.join(pack(g) for g in groups)})")
            names[k] = f"t{k}"
            continue
        if op == "result":
            code = f"{names[args[0].index]}[{args[1]}]"
        elif op == "offset":
            x, c = ref(args[0]), float(args[1])
            code = f"{x} + {literal(c)}" if c > 0 else f"{x} - {literal(-c)}"
        elif op in ("scale", "rdiv"):
            code = _INFIX[op].format(literal(args[0]), ref(args[1]))
        elif op == "div" and not isinstance(args[1], Sym):
            code = f"{ref(args[0])} / {literal(args[1])}"
        elif op in ("gt0", "lt0"):
            code = getattr(target, op).format(ref(args[0]))
        elif op == "absmax":
            refs = [ref(a) for a in args]
            if target.absmax is not None:
                code = target.absmax.format(args=", ".join(refs))
            else:
                code = f"max({', '.join(f'abs({r})' for r in refs)})" if len(refs) > 1 else f"abs({refs[0]})"
        else:
            code = _INFIX[op].format(*(ref(a) for a in args))
        d = ref.depth
        if uses[k] == 1 and k not in stmt_args and d < depth_limit:
            pending[k], depth[k] = f"({code})", d + 1
        else:
            names[k] = f"t{k}"
            body.append(f"t{k} = {code}")
    assert not pending, "an inlined temporary was never consumed"
    ref.depth = 0
    results = [ref(v) for v in outputs]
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
    lines = head + [f"    {line}" for line in body]
    if target.result == "return":
        lines.append(f"    return ({', '.join(results)},)")
    else:
        lines += [f"    out[{i}] = {r}" for i, r in enumerate(results)] + ["    return True"]
    return "\n".join(lines) + "\n"
