"""Scene-specialized kernels: the dynamics of one model as straight-line code.

A simulation evaluates the dynamics one state at a time, and on tiny arrays every
NumPy operation costs about a microsecond whatever its size.  This module takes
the other road (DESIGN.md, "Speed": *decide it once, when the model is built*):
for a model, a dtype and an algorithm it *traces* the generic algorithm once
with the model's constants as plain numbers and the joint variables as symbols,
folding every constant on the way, and writes the surviving arithmetic out as
one straight-line Python function:

* a zero DH twist (identity ``R0``), zero entries of ``R0``, ``p``, the centre of
  mass and the inertia, point masses, massless links, zero gravity components,
  missing friction or armature, ``qd = 0`` (gravity load) and ``qdd = 0`` (bias
  torques) all fold away; ``0 x``, ``1 x``, ``-1 x`` and ``x + 0`` are never
  written, signs are carried symbolically, repeated subexpressions are shared
  and dead ones removed;
* the same source is compiled twice: with ``math.cos`` for one state, whose
  variables are Python floats (no NumPy call at all), and with ``np.cos`` for a
  batch, whose variables are rows of shape ``(N,)``.  Batches of up to `LOOP`
  states run state by state on floats, larger ones row-wise in chunks of
  `CHUNK` states (cache-sized temporaries).

Kinds (one cached kernel per model, kind, dtype and gravity mode):

``rnea``     ``tau = M qdd + C qd + g + F(qd)`` (Craig 6.45-6.54, armature, friction)
``bias``     ``rnea(q, qd, 0)``
``gravity``  ``rnea(q, 0, 0)`` without friction
``mass``     ``M(q)`` by the composite rigid body algorithm, armature included
``fd``       ``qdd = M^-1 (tau - bias)``: bias + CRBA + a sparse ``L^T D L``
             factorization along the parent array (Featherstone's LTDL, no
             fill-in on trees) and its solve.

Gravity is folded as a constant when the call uses the model's gravity; a call
with another gravity uses a second kernel that takes it as an argument.

The generic functions of `rne.dynamics` stay the reference; they use these
kernels automatically (measured faster at every batch size; only very large
models, see `MAX_PAIRS`, stay generic to spare the compile time, and batches
on models with fully general geometry, see `use_kernel`), and take ``kernel=False`` to force the generic path or ``kernel=True``
to force this one.  There is no global switch: the choice is per call, so
threads never disagree.  Results agree to rounding (tested to 1e-13 relative;
1e-12 for forward dynamics, where the two factorizations differ).  Fixed-step
`rne.simulate` / `rne.update` of one state run their steps on Python floats
too (`fixed_steps`), with the same arithmetic as the generic loop.  A pivot of the
factorization at or below ``n eps max|M_ii|`` makes `forward_dynamics` rerun the
state through the generic path, so a singular mass matrix raises the very same
`ValueError` as `rne.dynamics.solve_spd`.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .model import Model

__all__ = ["Kernel", "get", "source", "use_kernel", "single", "Singular"]

KINDS = ("rnea", "bias", "gravity", "mass", "fd")

#: A batch runs through a kernel in chunks of this many states, so that its
#: ``(N,)`` temporaries stay in cache (measured on the UR5 and the Puma 560:
#: 2-4x faster per state than the generic batched path at every N up to 16384).
CHUNK = 2048

#: Kernel operations per joint up to which batches of more than `LOOP` states
#: take the kernel (see `use_kernel`).
ROW_LIMIT = {"rnea": 160, "bias": 160, "gravity": 160, "mass": 250, "fd": 450}

#: Batches of up to this many states run state by state through the one-state
#: kernel: below about 30 states (3- and 6-DOF arms) its Python-float arithmetic beats
#: the batched variant's per-operation NumPy overhead.
LOOP = 24

#: When the caller lets `rne` choose, models with more (joint, ancestor) pairs
#: than this use the generic path: the kernels of ``mass`` and ``fd`` grow with
#: the pairs (``n^2 / 2`` on a chain, much less on a tree) and so does the
#: one-time cost of generating and compiling them (about 0.1 s for a 12-joint
#: chain's ``fd``, 2 s for a 44-joint chain's).  600 is a chain of 34 joints.
MAX_PAIRS = 600

#: Entries of R0, p, the centre of mass and the inertia this small relative to
#: the largest entry of the same vector/matrix are rounding noise of the
#: DH/URDF conversion (cos(pi/2) = 6e-17) and are folded to zero.
SNAP = 1e-15


class Singular(ArithmeticError):
    """A pivot of the kernel's factorization vanished (handled by `rne.dynamics`)."""


# ------------------------------------------------------------------ the tracer
class _Tape:
    """Records straight-line code: one SSA assignment per operation."""

    def __init__(self):
        self.lines = []          # (name, code)
        self.memo = {}           # code -> name (common subexpressions)
        self.offset = {}         # name -> (sym, c): the value is sym + c (constants gathered)

    def emit(self, code):
        name = self.memo.get(code)
        if name is None:
            name = f"t{len(self.lines)}"
            self.lines.append((name, code))
            self.memo[code] = name
        return name

    def sym(self, code, sign=1):
        return _Sym(self, self.emit(code), sign)

    def call(self, fn, *args):
        return self.sym(f"{fn}({', '.join(_code(a) for a in args)})")


class _Sym:
    """A traced value ``sign * var``; plain floats are constants."""

    __slots__ = ("tape", "var", "sign")

    def __init__(self, tape, var, sign=1):
        self.tape, self.var, self.sign = tape, var, sign

    def __neg__(self):
        return _Sym(self.tape, self.var, -self.sign)

    def __pos__(self):
        return self

    def __add__(self, o):
        t, x, s = self.tape, self.var, self.sign
        if not isinstance(o, _Sym):
            o = float(o)
            if o == 0.0:
                return self
            off = t.offset.get(x)
            if off is not None:                      # (y + c) + o = y + (c + o)
                y, c = off
                return (y if s > 0 else -y) + (s * c + o)
            out = t.sym(f"{x} + {o!r}") if s > 0 else t.sym(f"{o!r} - {x}")
            t.offset[out.var] = (_Sym(t, x, s), o)
            return out
        y, r = o.var, o.sign
        if s == r:                                   # s (x + y)
            a, b = sorted((x, y), key=_order)
            return t.sym(f"{a} + {b}", s)
        a, b, sign = (x, y, s) if _order(x) <= _order(y) else (y, x, r)
        return t.sym(f"{a} - {b}", sign)             # sign (a - b)

    __radd__ = __add__

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        t, x, s = self.tape, self.var, self.sign
        if not isinstance(o, _Sym):
            o = float(o)
            if o == 0.0:
                return 0.0
            if abs(o) == 1.0:
                return self if o > 0 else -self
            return t.sym(f"{abs(o)!r} * {x}", s if o > 0 else -s)
        a, b = sorted((x, o.var), key=_order)
        return t.sym(f"{a} * {b}", s * o.sign)

    __rmul__ = __mul__

    def __truediv__(self, o):
        t, x, s = self.tape, self.var, self.sign
        if not isinstance(o, _Sym):
            o = float(o)
            if abs(o) == 1.0:
                return self if o > 0 else -self
            return t.sym(f"{x} / {abs(o)!r}", s if o > 0 else -s)
        return t.sym(f"{x} / {o.var}", s * o.sign)

    def __rtruediv__(self, o):
        o = float(o)
        if o == 0.0:
            return 0.0
        return self.tape.sym(f"{abs(o)!r} / {self.var}", self.sign if o > 0 else -self.sign)


def _order(name):
    return (name[0], int(name[1:]))


def _code(v):
    if isinstance(v, _Sym):
        return v.var if v.sign > 0 else f"(-{v.var})"
    return repr(float(v))


_NAME = re.compile(r"\b[tqvaug]\d+\b")


def _finish(tape, inputs, outputs, name="kernel"):
    """The function source: unpack the inputs, the live lines, return the outputs."""
    live = set()
    for v in outputs:
        if isinstance(v, _Sym):
            live.add(v.var)
    kept = []
    for target, code in reversed(tape.lines):
        if target in live:
            kept.append((target, code))
            live.update(_NAME.findall(code))
    kept.reverse()
    body = [f"    {target} = {code}" for target, code in _inline(kept, outputs)]
    head = [f"def {name}(q, v, a, u, g):"]
    for arg, names in inputs.items():
        used = [x for x in names if x in live]
        if used:
            head.append(f"    {', '.join(x if x in live else '_' for x in names)}, = {arg}")
    if len(outputs) == 1:
        ret = f"    return ({_code(outputs[0])},)"
    else:
        ret = f"    return ({', '.join(_code(v) for v in outputs)})"
    return "\n".join(head + body + [ret]) + "\n"


def _inline(lines, outputs, depth_limit=6):
    """Write temporaries used exactly once into their one consumer.

    Fewer stores and loads for one state, shorter-lived temporaries for a batch.
    Helper calls (``_pivot``, ``_absmax``, ``_coul``) stay statements with plain
    arguments, and nesting is bounded.
    """
    helper = ("_pivot(", "_absmax(", "_coul(")
    uses, consumer = {}, {}
    for k, (target, code) in enumerate(lines):
        for name in _NAME.findall(code):
            uses[name] = uses.get(name, 0) + 1
            consumer[name] = k
    for v in outputs:
        if isinstance(v, _Sym):
            uses[v.var] = uses.get(v.var, 0) + 2
    inlinable = {t for t, _ in lines if uses.get(t) == 1 and not lines[consumer[t]][1].startswith(helper)}
    pending, depth, out = {}, {}, []
    for target, code in lines:
        d = 0
        if not code.startswith(helper):
            def sub(m):
                nonlocal d
                name = m.group(0)
                if name in pending:
                    d = max(d, depth[name])
                    return pending.pop(name)
                return name
            code = _NAME.sub(sub, code)
        if target in inlinable and d < depth_limit and not code.startswith(helper):
            pending[target], depth[target] = f"({code})", d + 1
        else:
            out.append((target, code))
    assert not pending
    return out


# ------------------------------------------------------------- model constants
def _snap(a):
    """Float entries of ``a`` with conversion noise folded to zero (nested tuples)."""
    a = np.array(a, dtype=float)
    scale = np.max(np.abs(a)) if a.size else 0.0
    a[np.abs(a) <= SNAP * scale] = 0.0
    return a.tolist()


class _Consts:
    """The model's numbers as Python floats, snapped (see `SNAP`)."""

    def __init__(self, model):
        k = model.constants(np.float64)
        n = model.n
        self.n = n
        self.parent = [int(p) for p in model.parent]
        self.revolute = [bool(r) for r in k.revolute]
        self.R = [_snap(k.R[i]) for i in range(n)]
        self.p = [_snap(k.p[i]) for i in range(n)]
        self.axis = [[row[2] for row in R] for R in self.R]
        self.mass = [float(m) for m in k.mass]
        self.com = [_snap(k.com[i]) for i in range(n)]
        self.mcom = [_snap(k.mcom[i]) for i in range(n)]
        self.inertia = [_snap(k.inertia[i]) for i in range(n)]
        self.inertia_o = [_snap(k.inertia_o[i]) for i in range(n)]
        self.armature = [float(x) for x in k.armature]
        self.viscous = [float(x) for x in k.viscous]
        self.coulomb = [[float(c) for c in row] for row in k.coulomb]


# ---------------------------------------------------------- 3-vector algebra
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _mat(R, v):
    """``R v`` for a constant matrix (nested lists), zero entries skipped."""
    return tuple(_lin(R[i], v) for i in range(3))


def _mat_t(R, v):
    """``R^T v`` for a constant matrix."""
    return tuple(_lin([R[0][i], R[1][i], R[2][i]], v) for i in range(3))


def _lin(coef, v):
    out = 0.0
    for c, x in zip(coef, v):
        out = out + c * x
    return out


def _is_identity(R):
    return R == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


class _Joint:
    """``R = R0 Rz(q)`` (``Rz`` the identity for a prismatic joint) and origin ``p``."""

    def __init__(self, R0, cs, p):
        self.R0, self.cs, self.p = R0, cs, p
        self.identity = _is_identity(R0)

    def apply(self, v):                              # child -> parent components
        if self.cs is not None:
            c, s = self.cs
            v = (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])
        return v if self.identity else _mat(self.R0, v)

    def apply_t(self, v):                            # parent -> child components
        if not self.identity:
            v = _mat_t(self.R0, v)
        if self.cs is not None:
            c, s = self.cs
            v = (c * v[0] + s * v[1], c * v[1] - s * v[0], v[2])
        return v

    def congruence(self, S):
        """``R S R^T`` of a symmetric 3x3 (nested lists), upper triangle computed."""
        if self.cs is not None:                      # Rz S Rz^T in double angles
            c, s = self.cs
            c2, s2 = c * c - s * s, 2.0 * (c * s)
            a, b, d, e, f = S[0][0], S[0][1], S[1][1], S[0][2], S[1][2]
            tr, half = a + d, 0.5 * (a - d)
            xx = 0.5 * tr + (half * c2 - b * s2)
            xy = half * s2 + b * c2
            xz, yz = c * e - s * f, s * e + c * f
            S = [[xx, xy, xz], [xy, tr - xx, yz], [xz, yz, S[2][2]]]
        if self.identity:
            return S
        R = self.R0
        B = [[_lin(R[i], [S[0][j], S[1][j], S[2][j]]) for j in range(3)] for i in range(3)]   # R0 S
        return _sym3(lambda i, j: _lin(R[j], B[i]))


def _sym3(entry):
    U = {(i, j): entry(i, j) for i in range(3) for j in range(i, 3)}
    return [[U[(min(i, j), max(i, j))] for j in range(3)] for i in range(3)]


def _joints(C, q):
    out = []
    for i in range(C.n):
        if C.revolute[i]:
            out.append(_Joint(C.R[i], (q[i].tape.call("cos", q[i]), q[i].tape.call("sin", q[i])), C.p[i]))
        else:
            out.append(_Joint(C.R[i], None, tuple(C.p[i][j] + C.axis[i][j] * q[i] for j in range(3))))
    return out


# ------------------------------------------------------------------ algorithms
def _newton_euler(C, joints, qd, qdd, g):
    """Craig's eqs. 6.45-6.54 traced: the same steps as `dynamics.newton_euler`."""
    n = C.n
    zero = (0.0, 0.0, 0.0)
    w, wd, vd = [None] * n, [None] * n, [None] * n
    f, nm = [None] * n, [None] * n
    for i, J in enumerate(joints):
        lam = C.parent[i]
        w_l, wd_l, vd_l = (w[lam], wd[lam], vd[lam]) if lam >= 0 else (zero, zero, tuple(-x for x in g))
        p = J.p
        vd_i = J.apply_t(_add(_add(_cross(wd_l, p), _cross(w_l, _cross(w_l, p))), vd_l))       # 6.47
        w_i, wd_i = J.apply_t(w_l), J.apply_t(wd_l)
        if C.revolute[i]:
            wd_i = (wd_i[0] + w_i[1] * qd[i], wd_i[1] - w_i[0] * qd[i], wd_i[2] + qdd[i])     # 6.46
            w_i = (w_i[0], w_i[1], w_i[2] + qd[i])                                           # 6.45
        else:
            vd_i = (vd_i[0] + 2.0 * w_i[1] * qd[i], vd_i[1] - 2.0 * w_i[0] * qd[i], vd_i[2] + qdd[i])
        w[i], wd[i], vd[i] = w_i, wd_i, vd_i
        f_i, n_i = zero, zero
        if C.mass[i] != 0:
            c = C.com[i]
            vcd = _add(_add(_cross(wd_i, c), _cross(w_i, _cross(w_i, c))), vd_i)                # 6.48
            F = tuple(C.mass[i] * x for x in vcd)                                            # 6.49
            f_i, n_i = F, _cross(c, F)
        I = C.inertia[i]
        if any(any(row) for row in I):                                                       # 6.50
            if I[0][1] == I[0][2] == I[1][2] == 0.0:   # principal axes: Euler's equations
                wIw = ((I[2][2] - I[1][1]) * (w_i[1] * w_i[2]), (I[0][0] - I[2][2]) * (w_i[2] * w_i[0]),
                       (I[1][1] - I[0][0]) * (w_i[0] * w_i[1]))
            else:
                wIw = _cross(w_i, _mat(I, w_i))
            n_i = _add(n_i, _add(_mat(I, wd_i), wIw))
        f[i], nm[i] = f_i, n_i
    tau = [None] * n
    for i in range(n - 1, -1, -1):
        J = joints[i]
        tau[i] = nm[i][2] if C.revolute[i] else f[i][2]                                      # 6.53
        lam = C.parent[i]
        if lam >= 0:
            fp = J.apply(f[i])
            f[lam] = _add(f[lam], fp)                                                        # 6.51
            nm[lam] = _add(nm[lam], _add(J.apply(nm[i]), _cross(J.p, fp)))                  # 6.52
    return tau


def _passive(C, qd, qdd):
    """Armature ``qdd`` and friction ``F(qd)`` per joint."""
    out = []
    for i in range(C.n):
        x = C.armature[i] * qdd[i] + C.viscous[i] * qd[i]
        cp, cn = C.coulomb[i]
        if (cp or cn) and isinstance(qd[i], _Sym):
            x = x + qd[i].tape.call("_coul", qd[i], cp, cn)
        out.append(x)
    return out


def _crba(C, joints):
    """`dynamics.crba` traced: composite bodies folded inward, then the columns."""
    n = C.n
    mc = list(C.mass)
    h = [tuple(C.mcom[i]) for i in range(n)]
    Io = [[list(row) for row in C.inertia_o[i]] for i in range(n)]
    for i in range(n - 1, -1, -1):
        lam = C.parent[i]
        if lam < 0:
            continue
        J = joints[i]
        Rh, p, m = J.apply(h[i]), J.p, mc[i]
        mc[lam] += m
        h[lam] = tuple(h[lam][a] + Rh[a] + m * p[a] for a in range(3))
        pp, pRh = _lin(p, p), _lin(p, Rh)
        RI = J.congruence(Io[i])
        for a in range(3):
            for b in range(a, 3):
                s = RI[a][b] - (m * p[a] * p[b] + p[a] * Rh[b] + Rh[a] * p[b])
                if a == b:
                    s = s + (m * pp + 2.0 * pRh)
                Io[lam][a][b] = Io[lam][a][b] + s
                Io[lam][b][a] = Io[lam][a][b]
    M = [[0.0] * n for _ in range(n)]
    for i in range(n):
        hi = h[i]
        if C.revolute[i]:                            # S = (z, 0): n = I z, f = z x h
            nm, f = (Io[i][0][2], Io[i][1][2], Io[i][2][2]), (-hi[1], hi[0], 0.0)
        else:                                        # S = (0, z): n = h x z, f = m z
            nm, f = (hi[1], -hi[0], 0.0), (0.0, 0.0, mc[i])
        M[i][i] = (nm[2] if C.revolute[i] else f[2]) + C.armature[i]
        j = i
        while C.parent[j] >= 0:
            J = joints[j]
            f = J.apply(f)
            nm = _add(J.apply(nm), _cross(J.p, f))
            j = C.parent[j]
            M[i][j] = M[j][i] = nm[2] if C.revolute[j] else f[2]
    return M


def _ltdl_solve(tape, C, M, rhs, eps):
    """``x = M^-1 rhs`` by ``M = L^T D L`` along the parent array (Featherstone, RBDA 6.5).

    ``L`` is unit lower triangular with the sparsity of the tree, so there is
    no fill-in.  Every pivot ``D_k`` is checked against ``n eps max|M_ii|``.
    """
    n, parent = C.n, C.parent
    H = [row[:] for row in M]
    tol = tape.call("_absmax", *[M[i][i] for i in range(n)])
    tol = tape.sym(f"{n * eps!r} * {tol.var}")
    D = [None] * n
    for k in range(n - 1, -1, -1):
        D[k] = tape.call("_pivot", H[k][k], tol)
        i = parent[k]
        while i >= 0:
            a = H[k][i] / D[k]
            j = i
            while j >= 0:
                H[i][j] = H[i][j] - a * H[k][j]
                j = parent[j]
            H[k][i] = a
            i = parent[i]
    x = list(rhs)
    for i in range(n - 1, -1, -1):                   # L^T y = rhs
        j = parent[i]
        while j >= 0:
            x[j] = x[j] - H[i][j] * x[i]
            j = parent[j]
    x = [x[i] / D[i] for i in range(n)]              # D z = y
    for i in range(n):                               # L x = z
        j = parent[i]
        while j >= 0:
            x[i] = x[i] - H[i][j] * x[j]
            j = parent[j]
    return x


def source(model, kind, dtype=np.float64, gravity="model"):
    """The generated source of a kernel (for reading and for tests).

    Parameters
    ----------
    model : Model
    kind : {'rnea', 'bias', 'gravity', 'mass', 'fd'}
    dtype : numpy dtype
        Only the singular-pivot tolerance of ``'fd'`` depends on it.
    gravity : 'model' or 'arg'
        Fold the model's gravity, or read it from the argument ``g``.

    Returns
    -------
    str
        ``def kernel(q, v, a, u, g): ...`` returning a tuple (``n`` values, or
        ``n * n`` row-major for ``'mass'``).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    C = _Consts(model)
    n = C.n
    tape = _Tape()
    names = {arg: [f"{arg}{i}" for i in range(n)] for arg in ("q", "v", "a", "u")}
    syms = {arg: [_Sym(tape, x) for x in xs] for arg, xs in names.items()}
    if gravity == "model":
        g = [float(x) for x in model.gravity]
    else:
        g = [_Sym(tape, f"g{i}") for i in range(3)]
        names["g"] = [f"g{i}" for i in range(3)]
    q = syms["q"]
    zeros = [0.0] * n
    qd = zeros if kind in ("gravity", "mass") else syms["v"]
    qdd = syms["a"] if kind == "rnea" else zeros
    joints = _joints(C, q)
    if kind == "mass":
        M = _crba(C, joints)
        out = [x for row in M for x in row]
    else:
        tau = _newton_euler(C, joints, qd, qdd, g)
        tau = [t + p for t, p in zip(tau, _passive(C, qd, qdd))]
        if kind == "fd":
            M = _crba(C, joints)
            out = _ltdl_solve(tape, C, M, [u - t for u, t in zip(syms["u"], tau)], float(np.finfo(dtype).eps))
        else:
            out = tau
    return _finish(tape, names, out)


# ------------------------------------------------------------------- runtime
def _coul_rows(v, cp, cn):
    return np.where(v > 0, cp, 0.0).astype(v.dtype) - np.where(v < 0, cn, 0.0).astype(v.dtype)


def _pivot_rows(d, tol):
    if np.all(d > tol):
        return d
    raise Singular


def _absmax_rows(*x):
    return np.max(np.abs(np.array(np.broadcast_arrays(*x))), axis=0)


_CALL = re.compile(r"^    (t\d+) = (_pivot|_absmax|_coul)\((.*)\)$", re.M)


def _single_source(src):
    """The one-state variant: the helper calls written inline on Python floats."""
    def inline(match):
        target, fn, args = match.group(1), match.group(2), match.group(3).split(", ")
        if fn == "_pivot":
            return f"    if not {args[0]} > {args[1]}: raise Singular\n    {target} = {args[0]}"
        if fn == "_absmax":
            terms = ", ".join(f"abs({x})" for x in args)
            return f"    {target} = max({terms})" if len(args) > 1 else f"    {target} = {terms}"
        v, cp, cn = args
        return f"    {target} = {cp} if {v} > 0.0 else (-{cn} if {v} < 0.0 else 0.0)"
    return _CALL.sub(inline, src)


_OPS = re.compile(r" [-+*/] |\b(?:cos|sin)\(")

_SINGLE = {"cos": math.cos, "sin": math.sin, "Singular": Singular}
_BATCH = {"cos": np.cos, "sin": np.sin, "_coul": _coul_rows, "_pivot": _pivot_rows, "_absmax": _absmax_rows}


class Kernel:
    """A compiled kernel: ``single`` on Python floats, ``batch`` on ``(n, N)`` rows.

    Attributes
    ----------
    kind : str
    source : str
        The generated code.
    single : callable
        ``single(q, v, a, u, g)`` with lists of floats -> tuple of floats.
    batch : callable
        The same code with ``np.cos``/``np.sin``: rows of shape ``(N,)`` in,
        rows (or scalars, for constant outputs) out.
    lines : int
        Number of lines of the function body.
    ops : int
        Number of arithmetic operations (``+ - * /``, cos, sin) left after folding.
    """

    def __init__(self, kind, src):
        self.kind, self.source = kind, src
        self.lines = src.count("\n") - 2
        self.ops = len(_OPS.findall(src))
        ns1, ns2 = dict(_SINGLE), dict(_BATCH)
        exec(compile(_single_source(src), f"<rne kernel {kind}>", "exec"), ns1)
        exec(compile(src, f"<rne kernel {kind} (batch)>", "exec"), ns2)
        self.single, self.batch = ns1["kernel"], ns2["kernel"]

    def rows(self, n, N, dtype, q, v=None, a=None, u=None, g=None):
        """Run on ``(n, N)`` rows and assemble ``(n, N)`` (``(n, n, N)`` for ``'mass'``).

        Up to `LOOP` states run ``single`` state by state on Python floats; a
        larger batch runs ``batch`` in chunks of `CHUNK`.
        """
        args = (q, v, a, u)
        size = n * n if self.kind == "mass" else n
        if N <= LOOP:
            cols = [None if x is None else x.T.tolist() for x in args]
            cols = [[None] * N if c is None else c for c in cols]
            single = self.single
            res = [single(qj, vj, aj, uj, g) for qj, vj, aj, uj in zip(*cols)]
            out = np.array(res, dtype).reshape(N, size).T
        else:
            out = np.empty((size, N), dtype)
            for s in range(0, N, CHUNK):
                part = slice(s, s + CHUNK)
                res = self.batch(*[None if x is None else x[:, part] for x in args], g)
                for i, r in enumerate(res):
                    out[i, part] = r
        return out.reshape(n, n, N) if self.kind == "mass" else out


class _Store(dict):
    """A model's kernels (in ``model._cache["kernels"]``); pickles as empty,
    so that models stay picklable: kernels are rebuilt on first use."""

    def __reduce__(self):
        return (_Store, ())


def _store(model):
    store = model._cache.get("kernels")
    if store is None:
        store = model._cache["kernels"] = _Store()
    return store


def get(model, kind, dtype=np.float64, gravity="model"):
    """The cached `Kernel` of ``model`` (generated and compiled on first use)."""
    dtype = np.dtype(dtype)
    key = ("kernel", kind, dtype.char if kind == "fd" else "d", gravity)
    kern = _store(model).get(key)
    if kern is None:
        kern = Kernel(kind, source(model, kind, dtype, gravity))
        _store(model)[key] = kern
    return kern


def use_kernel(model, kernel, kind=None, size=1):
    """Whether a call of ``size`` states on ``model`` runs through its kernel.

    ``kernel=True``: always; False: never (the generic reference path);
    None (automatic), the rule measured by benchmarks/bench_latency.py and on
    random chains:

    * models of more than `MAX_PAIRS` (joint, ancestor) pairs: generic;
    * up to `LOOP` states: the kernel, state by state on floats (one state:
      15-100x faster than generic; it keeps winning up to 15-90 states);
    * more states: the kernel while it has at most `ROW_LIMIT[kind]`
      operations per joint.  Structured robots (z-axis joints, signed-
      permutation placements, principal-axis inertias; operations per joint
      of rnea / mass / fd: UR5 64 / 35 / 112, Puma 77 / 36 / 125, Panda
      116 / 67 / 224, Talos 138 / 108 / 314) stay below and run 2-3x faster
      than the generic batched path at every N; chains with fully general
      geometry and inertia tensors (about 220 / 360 / 650) do not: there the
      two paths tie at a few hundred states and the generic one wins beyond.
    """
    if kernel is not None:
        return bool(kernel)
    store = _store(model)
    pairs = store.get("pairs")
    if pairs is None:
        pairs = store["pairs"] = sum(len(model.ancestors(i)) for i in range(model.n))
    if pairs > MAX_PAIRS:
        return False
    if size <= LOOP or kind is None:
        return True
    return get(model, kind).ops <= ROW_LIMIT[kind] * model.n


_F64, _F32 = np.dtype(np.float64), np.dtype(np.float32)


def single(kind, model, gravity, kernel, *arrays):
    """The fast path of one state given as 1-D float arrays of length n.

    The commonest call (float64 arrays, the model's gravity, automatic choice)
    goes through a small wrapper generated per model and kind (`_runner`);
    everything else through `_single`.
    """
    if gravity is None and kernel is None:
        try:
            run = model._cache["kernels"][kind]
        except KeyError:
            if not isinstance(model, Model):
                return None
            run = _store(model)[kind] = _runner(kind, model)
        except (AttributeError, TypeError):
            return None
        if run is not None:
            out = run(*arrays)
            if out is not None:
                return out
    return _single(kind, model, gravity, kernel, *arrays)


_RUNNER = """
def run({args}):
    if {checks}:
        {lists}
        try:
            if isfinite({sums}):
                return array(fn({call}, None)){reshape}
        except (TypeError, ValueError):   # not of shape (n,): lists of lists, or n mismatched
            pass
    return None
"""


def _runner(kind, model):
    """``run(*arrays)``: one float64 state through the kernel with the `Batch`
    checks of that case inlined (exact type ``ndarray``, dtype float64, all
    finite, shape ``(n,)``, checked before any conversion so that a large batch
    costs nothing here); None for any other input."""
    if not isinstance(model, Model) or not use_kernel(model, None):
        return None
    names = [("q", "v", "a", "u")[slot] for slot in _SLOTS[kind]]
    checks = " and ".join(f"type({x}) is ndarray and {x}.dtype is F64 and {x}.shape == S" for x in names)
    n = model.n
    src = _RUNNER.format(args=", ".join(names), checks=checks, lists="; ".join(f"{x} = {x}.tolist()" for x in names),
                         sums=" + ".join(f"sum({x})" for x in names), call=", ".join(map(str, slots(kind, names))),
                         reshape=f".reshape({n}, {n})" if kind == "mass" else "")
    ns = {"ndarray": np.ndarray, "S": (n,), "F64": _F64, "isfinite": math.isfinite, "array": np.array,
          "fn": get(model, kind, _F64, "model").single}
    exec(compile(src, f"<rne runner {kind}>", "exec"), ns)
    return ns["run"]


def _single(kind, model, gravity, kernel, *arrays):
    """`single` for everything else that a loop over states on floats serves.

    Arrays or lists of one shape ``(..., n)`` (no broadcasting) holding up to
    `LOOP` states, of float64, float32 or integer dtype, all finite, any
    gravity, ``kernel=True``.  Returns the result array, or None for anything
    else (``kernel=False``, other shapes, types or sizes, a NaN or inf): the
    caller then takes the checked `Batch` path, which also raises the clear
    errors.  The result dtype follows `rne._checks.result_dtype`.
    """
    if kernel is False or not isinstance(model, Model) or (kernel is None and not use_kernel(model, None)):
        return None
    n = model.parent.shape[0]
    args = [None, None, None, None, None]
    shape, floats = None, []
    for slot, x in zip(_SLOTS[kind], arrays):
        if type(x) is not np.ndarray:
            if type(x) not in (list, tuple):
                return None
            x = np.asarray(x)
        if shape is None:
            shape = x.shape
            if not shape or shape[-1] != n or x.size > LOOP * n:
                return None
        elif x.shape != shape:
            return None
        dt = x.dtype
        if dt is _F64 or dt is _F32:
            floats.append(dt)
        elif dt.kind == "f":
            if dt != _F64 and dt != _F32:
                return None
            floats.append(dt)
        elif dt.kind not in "iu":
            return None
        if len(shape) == 1:
            x = x.tolist()
            if not math.isfinite(sum(x)):
                return None
        else:
            x = x.reshape(-1, n).tolist()
            if not math.isfinite(sum(map(sum, x))):
                return None
        args[slot] = x
    f32 = bool(floats) and all(d == _F32 for d in floats)
    dtype = _F32 if f32 else _F64
    mode, g = "model", None
    if gravity is not None:
        g = _gravity_arg(model, gravity)
        if g is None:
            return None
        if g == _model_g(model):
            g = None
        else:
            mode = "arg"
    fast = _store(model).get("fast")
    if fast is None:
        fast = _store(model)["fast"] = {}
    key = (kind, f32, mode)
    fn = fast.get(key)
    if fn is None:
        fn = fast[key] = get(model, kind, dtype, mode).single
    if len(shape) == 1:
        out = np.array(fn(*args[:4], g), dtype)
        return out.reshape(n, n) if kind == "mass" else out
    cols = [[None] * len(args[0]) if x is None else x for x in args[:4]]
    out = np.array([fn(q, v, a, u, g) for q, v, a, u in zip(*cols)], dtype)
    return out.reshape(shape[:-1] + ((n, n) if kind == "mass" else (n,)))


#: Argument slots (q, v, a, u, g) of each kind's inputs.
_SLOTS = {"rnea": (0, 1, 2), "bias": (0, 1), "gravity": (0,), "mass": (0,), "fd": (0, 1, 3)}


def slots(kind, arrays):
    """The kernel arguments ``(q, v, a, u)`` of ``kind`` from its joint arrays, None elsewhere."""
    args = [None] * 4
    for slot, x in zip(_SLOTS[kind], arrays):
        args[slot] = x
    return args


def _model_g(model):
    g = _store(model).get("g")
    if g is None:
        g = _store(model)["g"] = tuple(float(x) for x in model.gravity)
    return g


def _gravity_arg(model, gravity):
    arr = np.asarray(gravity)
    if arr.shape != (3,) or arr.dtype.kind not in "iuf":
        return None
    g = tuple(float(x) for x in arr)
    if not math.isfinite(sum(g)):
        return None
    return g


def gravity_mode(model, gravity):
    """``('model', None)`` or ``('arg', (gx, gy, gz))`` for a validated gravity."""
    if gravity is None:
        return "model", None
    g = tuple(float(x) for x in np.asarray(gravity, dtype=float).ravel())
    return ("model", None) if g == _model_g(model) else ("arg", g)


def run(kind, model, b, gravity, kernel, q, v=None, a=None, u=None):
    """Run a kernel on a checked `Batch` ``b``; None when the generic path should.

    ``gravity`` is the caller's argument (validated by the caller); the result
    is laid out as the generic path's: ``(n, N)``, or ``(n, n, N)`` for ``'mass'``.
    A vanishing pivot (``'fd'``) also returns None, so that the generic path
    raises its error.
    """
    if not use_kernel(model, kernel, kind, b.size):
        return None
    mode, g = gravity_mode(model, gravity)
    try:
        return get(model, kind, b.dtype, mode).rows(model.n, b.size, b.dtype, q, v, a, u, g)
    except Singular:
        return None


# -------------------------------------------------------- fixed-step simulation
def fixed_steps(model, method, q, qd, dyn, varying, steps, h, stride=None):
    """`rne.simulate` / `rne.update` of one float64 state on Python floats.

    The same arithmetic as the generic loop of `rne.integrate` (the same
    tableau, the same order of operations, the work integrals carried with the
    same weights), with the state kept as Python floats between the stages and
    the ``'fd'`` kernel called directly, so a step costs no NumPy call at all.
    A vanishing pivot is handed to `rne.forward_dynamics`, which raises its
    error; a state that is no longer finite raises the integrators'
    ``FloatingPointError``.

    Parameters
    ----------
    model : Model
    method : str
        An explicit fixed-step method of `rne.integrate` (not ``'implicit_damping'``).
    q, qd : ndarray, shape (n,)
        Start state (float64).
    dyn : rne.integrate._Dynamics
        Its ``torque(t, q, qd)`` is called once when ``varying`` is False (a
        constant torque), else at every stage with arrays; its ``check``
        raises on a non-finite state.
    steps : int
    h : float
        Step [s].
    stride : int or None
        Record every ``stride`` steps (and the last); None records nothing.

    Returns
    -------
    dict with ``t, q, qd, qdd, tau, w`` arrays and ``nfev`` (``stride`` given),
    or the final ``(q, qd)`` as arrays (``stride`` None); None if this path
    does not apply.
    """
    from . import dynamics
    from .integrate import _ONE_STEP, TABLEAUS

    n = model.n
    if (method not in _ONE_STEP and method not in TABLEAUS) or q.shape != (n,) or qd.shape != (n,) \
            or q.dtype != _F64 or qd.dtype != _F64:
        return None
    fd = get(model, "fd").single
    torque = dyn.torque
    const = None if varying else np.broadcast_to(np.asarray(torque(0.0, q, qd), float), (n,)).tolist()
    friction = dyn.friction
    visc, cpos, cneg = model.viscous.tolist(), model.coulomb[:, 0].tolist(), model.coulomb[:, 1].tolist()
    powers = []

    def f(t, qs, vs):
        if not math.isfinite(sum(qs) + sum(vs)):
            dyn.check(t, np.array(qs), np.array(vs))
        tau = const
        if tau is None:
            tau = np.broadcast_to(np.asarray(torque(t, np.array(qs), np.array(vs)), float), (n,)).tolist()
        try:
            acc = fd(qs, vs, None, tau, None)
        except Singular:
            acc = dynamics.forward_dynamics(model, np.array(qs), np.array(vs), np.array(tau), kernel=False).tolist()
        p_f = 0.0
        if friction:
            p_f = sum(v * (b * v + (c if v > 0.0 else (-d if v < 0.0 else 0.0)))
                      for v, b, c, d in zip(vs, visc, cpos, cneg))
        powers.append((sum(v * u for v, u in zip(vs, tau)), p_f))
        return acc, tau

    key = ("step", method)
    make = _store(model).get(key)
    if make is None:
        src = _step_source(n, _ONE_STEP.get(method), TABLEAUS.get(method))
        ns = {}
        exec(compile(src, f"<rne step {method}>", "exec"), ns)
        make = _store(model)[key] = ns["make"]
    step = make(f, h)
    weights = [(i, h * bi) for i, bi in enumerate(TABLEAUS[method].b if method in TABLEAUS else (1.0,)) if bi]

    qs, vs = q.tolist(), qd.tolist()
    if stride is None:
        for k in range(steps):
            qs, vs, _ = step(k * h, qs, vs)
            powers.clear()
        if not math.isfinite(sum(qs) + sum(vs)):
            dyn.check(steps * h, np.array(qs), np.array(vs))
        return np.array(qs), np.array(vs)
    rec = {key: [] for key in ("t", "q", "qd", "qdd", "tau", "w")}
    w_tau = w_f = 0.0
    nfev = 0
    for k in range(steps + 1):
        t = k * h
        powers.clear()
        if k == steps:
            start = f(t, qs, vs)
        else:
            q_new, v_new, start = step(t, qs, vs)
        if k % stride == 0 or k == steps:
            for key, value in zip(rec, (t, qs, vs, *start, (w_tau, w_f))):
                rec[key].append(value)
        if k < steps:
            nfev += len(powers)
            w_tau += sum(hb * powers[i][0] for i, hb in weights)
            w_f += sum(hb * powers[i][1] for i, hb in weights)
            qs, vs = q_new, v_new
    out = {key: np.array(value, dtype=float) for key, value in rec.items()}
    out["nfev"] = nfev
    return out


def _step_source(n, theta=None, tab=None):
    """Straight-line source of one fixed step on lists of floats.

    The operations and their order are those of `rne.integrate._euler_step`
    (``theta`` given) or `rne.integrate._rk_step` (tableau ``tab``), written
    out per component; ``make(f, h)`` returns ``step(t, qs, vs) -> (qs, vs,
    (acc, tau))`` with ``f(t, qs, vs) -> (acc, tau)`` and the step ``h``.
    """
    r = repr
    comp = lambda fmt: "[" + ", ".join(fmt.format(k=k) for k in range(n)) + "]"  # noqa: E731
    L = ["def make(f, h):"]
    if theta is not None:
        L.append(f"    th = {r(theta)} * h")
    else:
        for i, ci in enumerate(tab.c):
            L.append(f"    tc{i} = {r(ci)} * h")
            L += [f"    c{i}_{j} = h * {r(a)}" for j, a in enumerate(tab.A[i][:i]) if a]
    L += ["    def step(t, qs, vs):",
         f"        {', '.join(f'q{k}' for k in range(n))}, = qs",
         f"        {', '.join(f'v{k}' for k in range(n))}, = vs"]
    if theta is not None:
        L += ["        A0, T0 = f(t, qs, vs)",
              f"        {', '.join(f'a0_{k}' for k in range(n))}, = A0",
              f"        return ({comp('q{k} + h * (v{k} + th * a0_{k})')}, {comp('v{k} + h * a0_{k}')}, (A0, T0))"]
    else:
        kq, kv = [], []                                  # per stage: component format strings
        for i, ci in enumerate(tab.c):
            coeffs = [(j, f"c{i}_{j}") for j, a in enumerate(tab.A[i][:i]) if a]
            if coeffs:
                pq = "q{k}" + "".join(f" + {ha} * " + kq[j] for j, ha in coeffs)
                pv = "v{k}" + "".join(f" + {ha} * " + kv[j] for j, ha in coeffs)
                L += [f"        {', '.join(f'p{i}_{k}' for k in range(n))}, = {comp(pq)}",
                      f"        {', '.join(f'w{i}_{k}' for k in range(n))}, = {comp(pv)}",
                      f"        A{i}, T{i} = f(t + tc{i}, {comp(f'p{i}_' + '{k}')}, {comp(f'w{i}_' + '{k}')})"]
                kq.append(f"w{i}_" + "{k}")
            else:
                L += [f"        A{i}, T{i} = f(t + tc{i}, qs, vs)"]
                kq.append("v{k}")
            L += [f"        {', '.join(f'a{i}_{k}' for k in range(n))}, = A{i}"]
            kv.append(f"a{i}_" + "{k}")
        sq = " + ".join(f"{r(bi)} * {kq[j]}" for j, bi in enumerate(tab.b) if bi)
        sv = " + ".join(f"{r(bi)} * {kv[j]}" for j, bi in enumerate(tab.b) if bi)
        L += [f"        return ({comp('q{k} + h * (' + sq + ')')}, {comp('v{k} + h * (' + sv + ')')}, (A0, T0))"]
    L += ["    return step"]
    return "\n".join(L) + "\n"
