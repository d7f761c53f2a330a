"""Closed-form manipulator dynamics with sympy (Craig ch. 6).

`derive` writes the dynamic equations of a serial arm whose DH rows and dynamic
data may be sympy expressions, by the recursive Newton-Euler algorithm (Craig
sec. 6.5, eqs. 6.45-6.53, with the sliding-joint forms of ex. 6.4) or by
Lagrange's equations (sec. 6.8), and splits them into Craig's state-space form
(eq. 6.59 with friction, eq. 6.114)::

    tau = M(q) qdd + V(q, qd) + G(q) + F(qd)

with the Coriolis matrix ``C`` (``V = C qd``, ``dM/dt - 2C`` skew, ex. 6.17) and the
Cartesian-space form (eqs. 6.99-6.101).  `compare` checks a claimed equation
term by term (ex. 6.14); `Dynamics.lambdify` turns the result into a numeric
function that agrees with `rne.rnea`.

Example, Craig's two-link arm of sec. 6.7 (eq. 6.60)::

    >>> import sympy as sp
    >>> from rne import Link, symbolic
    >>> l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    >>> dyn = symbolic.derive([Link(mass=m1, com=(l1, 0, 0)),
    ...                        Link(a=l1, mass=m2, com=(l2, 0, 0))])
    >>> print(dyn.pretty("G"))                                  # doctest: +SKIP
    G1 = g*(c1*l1*m1 + c1*l1*m2 + c12*l2*m2)
    G2 = c12*g*l2*m2

Joint variables are ``q1..qn``, their rates ``qd1..qdn`` and accelerations
``qdd1..qddn``; `Dynamics.pretty` prints them as the book does (``θ1, θ̇1, θ̈1``,
``d2`` for a sliding joint) with ``c1, s12`` for the trigonometric functions.
Gravity defaults to ``(0, -g, 0)`` (along -Y0, as in sec. 6.7) with the positive
symbol ``g = rne.symbolic.g``.

Scaling (2-core machine, sympy 1.14, ``benchmarks/bench_symbolic.py``): 2- and
3-DOF arms derive and simplify in 0.1-2 s (Craig's 3-link arm of ex. 6.3 with
box-shaped links: 0.9 s by Newton-Euler, 3 s by Lagrange).  With
``simplify=True`` the first 4 joints of the Puma 560 take about 17 s and the
first 5 about 4 min; for 6 joints ask for ``simplify=False``: the full Puma 560
(standard DH, SCENES.md data, friction and armature) then derives in about 1 s,
`Dynamics.lambdify` (with common-subexpression elimination) takes under 1 s,
and the result agrees with `rne.rnea` to about 2e-14.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

try:
    import sympy as sp
    from sympy.simplify.fu import TR8
except ImportError as exc:  # pragma: no cover
    raise ImportError("rne.symbolic needs sympy: pip install 'rne[symbolic]'") from exc

from .model import Link

__all__ = ["g", "derive", "newton_euler_steps", "Steps", "Dynamics", "Cartesian", "compare", "Comparison", "abbreviate", "is_zero",
           "box", "cylinder", "to_function"]

_CONVENTIONS = ("mdh", "dh")
_METHODS = ("newton_euler", "lagrange")
#: The default gravity symbol (positive): ``gravity=(0, -g, 0)``.
g = sp.Symbol("g", positive=True)

_AXES = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


# ----------------------------------------------------------------- helpers
def _sym(x, name):
    """A sympy scalar; floats that are multiples of pi/2 become exact."""
    try:
        v = sp.sympify(x)
    except (sp.SympifyError, TypeError):
        raise TypeError(f"{name} must be a number or a sympy expression, got {x!r}") from None
    if not isinstance(v, sp.Expr) or v.is_Matrix:
        raise TypeError(f"{name} must be a scalar, got {x!r}")
    if v.is_Float:
        k = sp.Float(v) / (sp.pi / 2)
        r = round(float(k))
        if abs(float(k) - r) < 1e-12 and r != 0:
            return r * sp.pi / 2
        if float(v) == int(float(v)):
            return sp.Integer(int(float(v)))
    return v


def _vec(x, name):
    try:
        items = list(x)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of 3 components, got {x!r}") from None
    if len(items) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(items)}")
    return sp.Matrix([_sym(v, f"{name}[{k}]") for k, v in enumerate(items)])


def _mat3(x, name):
    if x is None:
        return sp.zeros(3, 3)
    try:
        rows = [list(r) for r in (x.tolist() if hasattr(x, "tolist") else x)]
    except TypeError:
        raise TypeError(f"{name} must be a 3x3 matrix, got {x!r}") from None
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        raise ValueError(f"{name} must be a 3x3 matrix")
    return sp.Matrix([[_sym(v, name) for v in r] for r in rows])


def _rx(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz(t):
    c, s = sp.cos(t), sp.sin(t)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def box(mass, lx, ly, lz):
    """Inertia of a homogeneous rectangular solid about its centre, edges along x, y, z.

    ``diag(m (ly^2+lz^2)/12, m (lx^2+lz^2)/12, m (lx^2+ly^2)/12)`` (Craig
    Example 6.1 shifted to the centre; ex. 6.2, 6.3).  Symbols allowed.
    """
    m = mass / sp.Integer(12)
    return sp.diag(m * (ly**2 + lz**2), m * (lx**2 + lz**2), m * (lx**2 + ly**2))


def cylinder(mass, radius, length, axis="z"):
    """Inertia of a homogeneous right circular cylinder about its centre (ex. 6.1)."""
    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    across = mass * (3 * radius**2 + length**2) / 12
    d = [across] * 3
    d["xyz".index(axis)] = mass * radius**2 / 2
    return sp.diag(*d)


# ----------------------------------------------------------- simplification
def _motion_split(expr, motion):
    """Terms of an expanded expression grouped by their motion factor.

    Returns ``{monomial: coefficient}``, the monomial being the product of the
    factors that involve the ``motion`` symbols (qd, qdd, g, sign(qd) ...).
    """
    out = {}
    for term in sp.Add.make_args(sp.expand(expr)):
        key, coeff = sp.S.One, sp.S.One
        for f in sp.Mul.make_args(term):
            if f.free_symbols & motion:
                key *= f
            else:
                coeff *= f
        out[key] = out.get(key, sp.S.Zero) + coeff
    return out


def _tidy(expr, motion, small=30):
    """Book-like form: group by motion monomials and simplify each coefficient.

    Small coefficients go through `sp.trigsimp` (which finds ``c12`` in
    ``c1 c2 - s1 s2``); larger ones and those with Float numbers, where
    trigsimp is slow and seldom shorter, have their trig products rewritten as
    sums (``2 s3 c3 -> sin(2 q3)``).
    """
    total = sp.S.Zero
    for key, coeff in _motion_split(expr, motion).items():
        if sp.count_ops(coeff) < small and not coeff.has(sp.Float):
            c = sp.trigsimp(sp.factor_terms(coeff))
        else:
            c = _linear_trig(coeff)
        total += sp.factor_terms(c) * key
    return total


def _linear_trig(expr):
    """Products of sines and cosines rewritten as sums (``2 s1 c1 -> sin(2 q1)``)."""
    return sp.expand(TR8(sp.expand(expr)))


def _tidy_ratio(num, den, motion, small=60):
    """Simplify ``num / den`` (Cartesian forms) coefficient by coefficient.

    Trig products are rewritten as sums and the quotient cancelled, which is
    fast and removes hidden common factors; small coefficients also try
    `sp.trigsimp` and keep the shorter result.  Denominators are written in
    single angles (``1 - cos(2 q2) -> 2 s2^2``).
    """
    lden = _linear_trig(den)
    total = sp.S.Zero
    for key, c in _motion_split(num, motion).items():
        r = sp.cancel(_linear_trig(c) / lden)
        n, d = sp.fraction(r)
        r = sp.factor_terms(n) / _single_angles(d)
        if sp.count_ops(c) < small:
            r = min(r, sp.factor_terms(sp.trigsimp(sp.cancel(c / den))), key=sp.count_ops)
        total += r * key
    return total


def _single_angles(expr):
    """``expr`` with multiple angles expanded and ``cos^2 -> 1 - sin^2``, if that factors it."""
    e = sp.expand(sp.expand_trig(expr))
    e = e.xreplace({cs: 1 - sp.sin(cs.base.args[0]) ** 2 for cs in e.atoms(sp.Pow)
                    if cs.base.func is sp.cos and cs.exp == 2})
    e = sp.factor(sp.expand(e))
    return expr if e.is_Add else e


def _canonical(expr):
    """A canonical polynomial form of a trigonometric polynomial.

    Sines and cosines are expanded to single angles, replaced by symbols and
    reduced modulo ``c^2 + s^2 - 1`` (these relations are their own Groebner
    basis, so the remainder is unique); the result is zero exactly when
    ``expr`` is identically zero, for polynomial dependence on sines and
    cosines, up to round-off in Float coefficients.
    """
    e = sp.expand(sp.expand_trig(sp.expand(expr)))
    trig = {a for a in e.atoms(sp.sin, sp.cos) if a.args[0].is_Symbol}
    if not trig:
        return e
    angles = sorted({a.args[0] for a in trig}, key=str)
    c = {x: sp.Dummy(f"c_{x}") for x in angles}
    s = {x: sp.Dummy(f"s_{x}") for x in angles}
    e = e.xreplace({**{sp.cos(x): c[x] for x in angles}, **{sp.sin(x): s[x] for x in angles}})
    gens = [c[x] for x in angles] + [s[x] for x in angles]
    rels = [c[x] ** 2 + s[x] ** 2 - 1 for x in angles]
    num, den = sp.fraction(sp.together(e))
    try:
        _, r = sp.reduced(sp.expand(num), rels, *gens, order="lex")
    except sp.PolynomialError:
        return sp.simplify(e)
    return _drop_roundoff(sp.expand(r)) / den


def _drop_roundoff(e, tol=1e-10):
    """Drop the terms of an expanded sum whose Float coefficient is below ``tol``.

    Float data (``theta=0.3``) leave round-off residues like ``1e-17*m2``.
    """
    if not e.has(sp.Float):
        return e
    keep = []
    for t in sp.Add.make_args(e):
        c, _ = t.as_coeff_Mul()
        if not (c.is_Float and abs(c) < tol):
            keep.append(t)
    return sp.Add(*keep)


def is_zero(expr):
    """True when a (matrix of) trigonometric polynomial expression(s) is identically zero."""
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return _canonical(expr) == 0


def abbreviate(expr, q):
    """Craig's notation: ``cos(q1) -> c1``, ``sin(q1 + q2) -> s12``.

    Parameters
    ----------
    expr : sympy expression or Matrix
    q : sequence of Symbol
        The joint variables; only sums of distinct ones with unit coefficients
        are abbreviated (``cos(2*q1)`` is left alone).
    """
    index = {s: str(i) for i, s in enumerate(q, start=1)}
    subs = {}
    for a in sp.sympify(expr).atoms(sp.sin, sp.cos):
        terms = sp.Add.make_args(a.args[0])
        if all(t in index for t in terms) and len(set(terms)) == len(terms):
            digits = "".join(sorted((index[t] for t in terms), key=int))
            subs[a] = sp.Symbol(("c" if a.func is sp.cos else "s") + digits)
    return expr.xreplace(subs)


# ---------------------------------------------------------------- kinematics
@dataclass
class _Body:
    R: sp.Matrix        # rotation of joint frame {i} in {i-1}
    p: sp.Matrix        # origin of {i} in {i-1}
    prismatic: bool
    mass: sp.Expr
    com: sp.Matrix      # in {i}
    inertia: sp.Matrix  # about the COM, {i} axes
    armature: sp.Expr
    viscous: sp.Expr
    coulomb: tuple
    Rl: sp.Matrix       # the user's link frame in {i}: rotation ...
    pl: sp.Matrix       # ... and origin (identity for modified DH)


def _bodies(links, convention, q):
    """Joint frames in Craig's form: joint i turns about / slides along z_i.

    Standard DH rows are converted: joint frame {i} is placed by the previous
    row's ``(a, alpha)`` and this row's ``(theta, d)`` -- the modified-DH form --
    and the link data are moved from the DH link frame into it.
    """
    bodies = []
    a_prev, al_prev = sp.S.Zero, sp.S.Zero
    for i, link in enumerate(links, start=1):
        if not isinstance(link, Link):
            raise TypeError(f"links[{i - 1}] must be an rne.Link, got {type(link).__name__}")
        kind = str(link.joint).upper()
        if kind not in ("R", "P"):
            raise ValueError(f"link {i}: joint must be 'R' or 'P', got {link.joint!r}")
        a, alpha, d, theta = (_sym(getattr(link, k), f"link {i}: {k}") for k in ("a", "alpha", "d", "theta"))
        prismatic = kind == "P"
        theta = theta if prismatic else theta + q[i - 1]
        d = d + q[i - 1] if prismatic else d
        c, I = _vec(link.com, f"link {i}: com"), _mat3(link.inertia, f"link {i}: inertia")
        if convention == "mdh":
            xa, xal = a, alpha
            Rl, pl = sp.eye(3), sp.zeros(3, 1)
        else:
            xa, xal = a_prev, al_prev
            Rl, pl = _rx(alpha), sp.Matrix([a, 0, 0])
            c, I = pl + Rl * c, Rl * I * Rl.T
            a_prev, al_prev = a, alpha
        R = _rx(xal) * _rz(theta)
        p = sp.Matrix([xa, -sp.sin(xal) * d, sp.cos(xal) * d])
        cf = link.coulomb
        cf = tuple(cf) if isinstance(cf, (tuple, list)) else (cf, cf)
        if len(cf) != 2:
            raise ValueError(f"link {i}: coulomb must be a number or a pair (qd > 0, qd < 0)")
        bodies.append(_Body(
            R, p, prismatic, _sym(link.mass, f"link {i}: mass"), c, I,
            _sym(link.gear_ratio, f"link {i}: gear_ratio") ** 2 * _sym(link.armature, f"link {i}: armature"),
            _sym(link.viscous, f"link {i}: viscous"),
            tuple(_sym(v, f"link {i}: coulomb") for v in cf), Rl, pl))
    return bodies


def _newton_euler(bodies, q, qd, qdd, gravity, expand=True, record=None):
    """Rigid-body torques by Craig's recursive Newton-Euler (eqs. 6.45-6.53).

    With ``expand=False`` the expressions stay nested (each step refers to the
    previous ones), which keeps large arms cheap.  ``record``, a dict with lists
    ``outward`` and ``inward``, receives the quantities of every step.
    """
    ex = sp.expand if expand else (lambda e: e)
    n = len(bodies)
    z = sp.Matrix([0, 0, 1])
    w, wd, vd = sp.zeros(3, 1), sp.zeros(3, 1), -gravity     # gravity as a base acceleration
    F, N = [None] * n, [None] * n
    for i, b in enumerate(bodies):                            # outward iteration
        Rt = b.R.T
        vd = Rt * (wd.cross(b.p) + w.cross(w.cross(b.p)) + vd)              # 6.47
        if b.prismatic:
            w, wd = Rt * w, Rt * wd
            vd = vd + 2 * w.cross(qd[i] * z) + qdd[i] * z
        else:
            w_new = Rt * w + qd[i] * z                                            # 6.45
            wd = Rt * wd + (Rt * w).cross(qd[i] * z) + qdd[i] * z                  # 6.46
            w = w_new
        vcd = wd.cross(b.com) + w.cross(w.cross(b.com)) + vd                 # 6.48
        F[i] = (b.mass * vcd).applyfunc(ex)                                       # 6.49
        N[i] = (b.inertia * wd + w.cross(b.inertia * w)).applyfunc(ex)            # 6.50
        w, wd, vd = (x.applyfunc(ex) for x in (w, wd, vd))
        if record is not None:
            record["outward"].append(dict(w=w, wd=wd, vd=vd, vcd=vcd.applyfunc(ex), F=F[i], N=N[i]))
    tau = [None] * n
    f, nn = sp.zeros(3, 1), sp.zeros(3, 1)
    for i in range(n - 1, -1, -1):                            # inward iteration
        if i + 1 < n:
            R, p = bodies[i + 1].R, bodies[i + 1].p
            fp = R * f
            nn = N[i] + R * nn + bodies[i].com.cross(F[i]) + p.cross(fp)         # 6.52
            f = fp + F[i]                                                          # 6.51
        else:
            f, nn = F[i], N[i] + bodies[i].com.cross(F[i])
        f, nn = f.applyfunc(ex), nn.applyfunc(ex)
        tau[i] = f[2] if bodies[i].prismatic else nn[2]                           # 6.53
        if record is not None:
            record["inward"].insert(0, dict(f=f, n=nn, tau=tau[i]))
    return sp.Matrix(tau)


def _chain(bodies):
    """Rotations and origins of the joint frames in {0}."""
    R, o, Rs, os = sp.eye(3), sp.zeros(3, 1), [], []
    for b in bodies:
        o = o + R * b.p
        R = R * b.R
        Rs.append(R)
        os.append(o)
    return Rs, os


def _lagrange(bodies, q, qd, qdd, gravity):
    """Rigid-body torques by Lagrange's equations (Craig sec. 6.8)."""
    Rs, os = _chain(bodies)
    z = sp.Matrix([0, 0, 1])
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    k, u, w = sp.S.Zero, sp.S.Zero, sp.zeros(3, 1)
    for i, b in enumerate(bodies):
        w = b.R.T * w + (0 if b.prismatic else qd[i]) * z                      # 5.45
        pc = os[i] + Rs[i] * b.com
        vc = pc.jacobian(qv) * qdv
        k += b.mass * vc.dot(vc) / 2 + (w.T * b.inertia * w)[0] / 2 + b.armature * qd[i] ** 2 / 2  # 6.69
        u -= b.mass * gravity.dot(pc)                                           # 6.74
    lag = sp.expand(k - u)
    tau = []
    for i in range(len(bodies)):
        dl = sp.diff(lag, qd[i])
        ddt = sum(sp.diff(dl, q[j]) * qd[j] + sp.diff(dl, qd[j]) * qdd[j] for j in range(len(q)))
        tau.append(sp.expand(ddt - sp.diff(lag, q[i])))                         # 6.76
    return sp.Matrix(tau)


# ------------------------------------------------------------------ results
class Dynamics:
    """The closed-form dynamics of a serial arm (made by `derive`).

    Attributes
    ----------
    q, qd, qdd : tuple of Symbol
        Joint positions, velocities and accelerations ``q1..qn, qd1..qdn, qdd1..qddn``.
    tau : Matrix, shape (n, 1)
        ``M qdd + V + G + F``.
    M : Matrix, shape (n, n)
        Mass matrix, armature ``gear_ratio**2 * armature`` on the diagonal.
    V : Matrix, shape (n, 1)
        Centrifugal and Coriolis terms ``V(q, qd) = C qd``.
    G : Matrix, shape (n, 1)
        Gravity terms.
    F : Matrix, shape (n, 1)
        Friction ``viscous*qd + coulomb*sign(qd)`` (a Piecewise for an asymmetric pair).
    C : Matrix, shape (n, n)
        Coriolis matrix from the Christoffel symbols of ``M`` (computed on first use).
    gravity : Matrix, shape (3, 1)
    method, convention : str
    seconds : float
        Time the derivation took.
    """

    def __init__(self, q, qd, qdd, M, V, G, F, gravity, bodies, method, convention, simplify, seconds):
        self.q, self.qd, self.qdd = q, qd, qdd
        self.M, self.V, self.G, self.F = M, V, G, F
        self.gravity, self.method, self.convention = gravity, method, convention
        self._bodies, self._simplify, self._C = bodies, simplify, None
        self.seconds = seconds
        self.tau = M * sp.Matrix(qdd) + V + G + F

    @property
    def n(self):
        return len(self.q)

    @property
    def C(self):
        """Coriolis matrix ``C_ij = sum_k c_ijk qd_k`` (Christoffel symbols of ``M``)."""
        if self._C is None:
            n, M, q, qd = self.n, self.M, self.q, self.qd
            dM = [M.diff(qk) for qk in q]
            C = sp.zeros(n, n)
            for i in range(n):
                for j in range(n):
                    C[i, j] = sum((dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[k] for k in range(n)) / 2
            self._C = C.applyfunc(lambda e: _tidy(e, set(qd))) if self._simplify else C
        return self._C

    @property
    def parameters(self):
        """The free symbols other than q, qd, qdd, sorted by name."""
        own = set(self.q) | set(self.qd) | set(self.qdd)
        return tuple(sorted(self.tau.free_symbols - own, key=str))

    def abbreviate(self, expr=None):
        """``expr`` (default ``tau``) in Craig's notation c1, s12, ..."""
        return abbreviate(self.tau if expr is None else expr, self.q)

    def book_symbols(self):
        """Craig's names of the joint variables, ``{q1: θ1, qd1: θ̇1, qdd1: θ̈1, ...}``.

        A sliding joint's variable is ``d_i`` (``d2, ḋ2, d̈2``).
        """
        out = {}
        for i, b in enumerate(self._bodies):
            base = f"d{i + 1}" if b.prismatic else f"θ{i + 1}"
            out[self.q[i]] = sp.Symbol(base)
            out[self.qd[i]] = sp.Symbol(base[0] + "\u0307" + base[1:])
            out[self.qdd[i]] = sp.Symbol(base[0] + "\u0308" + base[1:])
        return out

    def pretty(self, what="tau", book=True):
        """Craig-style text, one line per entry: ``tau1 = ...`` with c1, s12, ...

        Parameters
        ----------
        what : {'tau', 'M', 'V', 'G', 'F', 'C'}
        book : bool
            Also write the joint variables as in the book (``θ1, θ̇1, θ̈1, d2``);
            False keeps ``q1, qd1, qdd1``.
        """
        if what not in ("tau", "M", "V", "G", "F", "C"):
            raise ValueError(f"what must be one of tau, M, V, G, F, C; got {what!r}")
        X = self.abbreviate(getattr(self, what))
        if book:
            X = X.xreplace(self.book_symbols())
        lines = []
        for i in range(X.rows):
            for j in range(X.cols):
                name = f"{what}{i + 1}" if X.cols == 1 else f"{what}{i + 1}{j + 1}"
                lines.append(f"{name} = {X[i, j]}")
        return "\n".join(lines)

    def lambdify(self, what="tau", values=None):
        """A fast NumPy function of the derived expressions.

        Parameters
        ----------
        what : {'tau', 'M', 'V', 'G', 'F', 'C'}
        values : dict, optional
            Numbers for the parameters (``{m1: 2.0, l1: 0.5, g: 9.81}``).

        Returns
        -------
        function
            ``f(q, qd, qdd, *params)`` with ``q, qd, qdd`` of shape ``(..., n)``
            and the remaining parameters in the order of ``f.params``; returns
            shape ``(..., n)`` for vectors and ``(..., n, n)`` for matrices.
            Unused arguments are accepted and ignored (``M`` ignores ``qd``).
        """
        import numpy as np

        if what not in ("tau", "M", "V", "G", "F", "C"):
            raise ValueError(f"what must be one of tau, M, V, G, F, C; got {what!r}")
        X = getattr(self, what)
        if values:
            X = X.xreplace({sp.sympify(k): sp.sympify(v) for k, v in values.items()})
        own = set(self.q) | set(self.qd) | set(self.qdd)
        params = tuple(sorted(X.free_symbols - own, key=str))
        shape = X.shape if X.cols > 1 else (X.rows,)
        raw = sp.lambdify([*self.q, *self.qd, *self.qdd, *params], list(X), modules="numpy", cse=True)
        n = self.n

        def f(q, qd=None, qdd=None, *args):
            q = np.asarray(q, dtype=float)
            qd = np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float)
            qdd = np.zeros_like(q) if qdd is None else np.asarray(qdd, dtype=float)
            if len(args) != len(params):
                raise TypeError(f"expected {len(params)} parameters {params}, got {len(args)}")
            for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
                if a.shape[-1:] != (n,):
                    raise ValueError(f"{name} must have shape (..., {n}), got {a.shape}")
            batch = np.broadcast_shapes(q.shape, qd.shape, qdd.shape)[:-1]
            cols = [a[..., i] for a in (q, qd, qdd) for i in range(n)]
            out = [np.broadcast_to(np.asarray(v, dtype=float), batch) for v in raw(*cols, *args)]
            return np.stack(out, axis=-1).reshape(batch + shape)

        f.params = params
        f.__doc__ = f"{what}(q, qd, qdd, *{[str(p) for p in params]}) from rne.symbolic"
        return f

    def cartesian(self, frame=0, axes="xy", tool=None, simplify=None):
        """Cartesian-space dynamics (Craig eqs. 6.99-6.101).

        ``Mx = J^-T M J^-1``, ``Vx = J^-T (V - M J^-1 Jd qd)``, ``Gx = J^-T G``
        (and ``Fx = J^-T F``), with ``J`` the Jacobian of the tool point written
        in frame ``{frame}`` and ``Jd`` its time derivative (as in Craig's
        examples, the derivative of that matrix's entries).

        Parameters
        ----------
        frame : int
            ``0`` for the base frame, ``k`` in ``1..n`` for link frame {k}.
        axes : str or sequence of str
            The rows kept, from ``x, y, z`` (velocity of the tool point) and
            ``rx, ry, rz`` (angular velocity), e.g. ``"xy"`` for a planar 2R,
            ``("x", "y", "rz")``; as many rows as joints.
        tool : sequence of 3, optional
            Tool point in the last link frame (e.g. ``(l2, 0, 0)`` for the tip
            of the sec. 6.7 arm, Craig's frame {3}); default its origin.
        simplify : bool, optional
            Simplify the results; default as in `derive`.

        Returns
        -------
        Cartesian
            With ``Mx, Vx, Gx, Fx, J, Jd``.
        """
        simplify = self._simplify if simplify is None else bool(simplify)
        rows = _parse_axes(axes)
        if len(rows) != self.n:
            raise ValueError(f"axes must pick {self.n} rows (one per joint), got {len(rows)} from {axes!r}")
        if isinstance(frame, bool) or not isinstance(frame, int) or not 0 <= frame <= self.n:
            raise ValueError(f"frame must be an int in 0..{self.n}, got {frame!r}")
        Rs, os = _chain(self._bodies)
        last = self._bodies[-1]
        tip = _vec((0, 0, 0) if tool is None else tool, "tool")
        p = os[-1] + Rs[-1] * (last.pl + last.Rl * tip)
        qv = sp.Matrix(self.q)
        Jv = p.jacobian(qv)
        Jw = sp.zeros(3, self.n)
        for j, b in enumerate(self._bodies):
            if not b.prismatic:
                Jw[:, j] = Rs[j][:, 2]
        J6 = Jv.col_join(Jw)
        if frame:
            Rk = (Rs[frame - 1] * self._bodies[frame - 1].Rl).T
            J6 = sp.diag(Rk, Rk) * J6
        J = sp.Matrix([list(J6.row(r)) for r in rows]).applyfunc(sp.trigsimp)
        Jd = sum((J.diff(qk) * qdk for qk, qdk in zip(self.q, self.qd)), sp.zeros(self.n, self.n))
        det = sp.trigsimp(sp.factor(J.det()))
        if det == 0:
            raise ValueError(f"the Jacobian rows {axes!r} are singular everywhere; pick other axes")
        adj = J.adjugate()                                     # J^-1 = adj / det
        qdv = sp.Matrix(self.qd)
        parts = dict(
            Mx=(adj.T * self.M * adj, det**2),                                      # 6.99
            Vx=(adj.T * (det * self.V - self.M * adj * Jd * qdv), det**2),          # 6.100
            Gx=(adj.T * self.G, det),                                               # 6.101
            Fx=(adj.T * self.F, det))
        motion = set(self.qd) | set(self.gravity.free_symbols)
        out = {}
        for key, (num, den) in parts.items():
            out[key] = num.applyfunc(lambda e: _tidy_ratio(e, den, motion) if simplify else e / den)
        return Cartesian(out["Mx"], out["Vx"], out["Gx"], out["Fx"], J, Jd, frame, tuple(rows))

    def __repr__(self):
        kinds = "".join("P" if b.prismatic else "R" for b in self._bodies)
        return f"Dynamics(n={self.n}, joints={kinds!r}, method={self.method!r}, convention={self.convention!r})"


@dataclass
class Cartesian:
    """Craig's Cartesian-space dynamics ``F = Mx xdd + Vx + Gx (+ Fx)``, eqs. 6.99-6.101."""

    Mx: sp.Matrix
    Vx: sp.Matrix
    Gx: sp.Matrix
    Fx: sp.Matrix
    J: sp.Matrix
    Jd: sp.Matrix
    frame: int
    rows: tuple


def _parse_axes(axes):
    if isinstance(axes, str):
        out, s = [], axes.lower()
        while s:
            tok = s[:2] if s[:2] in _AXES else s[:1]
            if tok not in _AXES:
                raise ValueError(f"axes: unknown row {s!r}; use x, y, z, rx, ry, rz")
            out.append(tok)
            s = s[len(tok):]
    else:
        out = [str(a).lower() for a in axes]
        for a in out:
            if a not in _AXES:
                raise ValueError(f"axes: unknown row {a!r}; use x, y, z, rx, ry, rz")
    if len(set(out)) != len(out):
        raise ValueError(f"axes repeats a row: {axes!r}")
    return [_AXES[a] for a in out]


def derive(links, convention="mdh", gravity=None, method="newton_euler", simplify=True):
    """The dynamic equations of a serial arm in closed form.

    Parameters
    ----------
    links : sequence of rne.Link
        DH rows and dynamic data; any field may be a sympy expression
        (``l1``, ``m1``, ``Izz1``, ``v1`` ...).  ``com`` and ``inertia`` (about
        the COM) are in the link frame, as for `rne.Model`.
    convention : {'mdh', 'dh'}
        Craig's modified DH (row ``i = (alpha_{i-1}, a_{i-1}, d_i, theta_i)``) or
        standard DH (row ``i = (d_i, theta_i, a_i, alpha_i)``).
    gravity : sequence of 3, optional
        Gravity acceleration in frame {0}; default ``(0, -g, 0)`` with the symbol
        ``g = symbolic.g`` (positive; along -Y0, as in Craig sec. 6.7).
    method : {'newton_euler', 'lagrange'}
        Recursive Newton-Euler (eqs. 6.45-6.53) or Lagrange's equations (6.76).
    simplify : bool
        Trig-simplify each coefficient of ``M, V, G`` (default).  Turn off for
        arms beyond about four joints.

    Returns
    -------
    Dynamics
    """
    t0 = time.perf_counter()
    if isinstance(links, Link):
        links = [links]
    try:
        links = list(links)
    except TypeError:
        raise TypeError(f"links must be a sequence of rne.Link, got {type(links).__name__}") from None
    if not links:
        raise ValueError("links must hold at least one Link")
    if convention not in _CONVENTIONS:
        raise ValueError(f"convention must be 'mdh' or 'dh', got {convention!r}")
    if method not in _METHODS:
        raise ValueError(f"method must be 'newton_euler' or 'lagrange', got {method!r}")
    gravity = _vec((0, -g, 0) if gravity is None else gravity, "gravity")
    n = len(links)
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{n + 1}", real=True)
    bodies = _bodies(links, convention, q)
    zero, none = (0,) * n, sp.zeros(3, 1)
    if method == "newton_euler":
        # Walker and Orin's split: one pass per column of M (qd = 0, no gravity),
        # one for V (qdd = 0, no gravity), one for G (at rest)
        ne = lambda qd_, qdd_, g_: _newton_euler(bodies, q, qd_, qdd_, g_, expand=simplify)  # noqa: E731
        M = sp.Matrix.hstack(*[ne(zero, [int(i == j) for i in range(n)], none) for j in range(n)])
        M = M + sp.diag(*[b.armature for b in bodies])
        V, G = ne(qd, zero, none), ne(zero, zero, gravity)
    else:
        # Craig's split of the Euler-Lagrange torques: tau is linear in qdd;
        # G is what remains at rest (the rotors are in the kinetic energy)
        rigid = _lagrange(bodies, q, qd, qdd, gravity)
        M = rigid.jacobian(sp.Matrix(qdd))
        G = rigid.xreplace({v: 0 for v in (*qd, *qdd)})
        V = (rigid.xreplace({v: 0 for v in qdd}) - G).applyfunc(sp.expand)
    F = sp.Matrix([_friction(b, v) for b, v in zip(bodies, qd)])
    if simplify:
        motion = set(qd) | set(qdd) | gravity.free_symbols
        M = M.applyfunc(lambda e: _tidy(e, motion))
        V = V.applyfunc(lambda e: _tidy(e, motion))
        G = G.applyfunc(lambda e: _tidy(e, motion))
    return Dynamics(q, qd, qdd, M, V, G, F, gravity, bodies, method, convention, simplify,
                    time.perf_counter() - t0)


def to_function(dyn, what="tau", values=None):
    """``dyn.lambdify(what, values)``: a fast NumPy function (see `Dynamics.lambdify`)."""
    if not isinstance(dyn, Dynamics):
        raise TypeError(f"dyn must be a Dynamics from derive(), got {type(dyn).__name__}")
    return dyn.lambdify(what, values)


def _friction(b, qd):
    cp, cm = b.coulomb
    if cp == cm:
        coulomb = cp * sp.sign(qd)
    else:
        coulomb = sp.Piecewise((cp, qd > 0), (-cm, qd < 0), (0, True))
    return b.viscous * qd + coulomb


# ------------------------------------------------------------------ compare
@dataclass
class Comparison:
    """The outcome of `compare`.

    Attributes
    ----------
    ok : bool
        True when every equation agrees.
    errors : list of dict
        One entry per wrong term: ``joint`` (1-based), ``term`` (the motion
        monomial, e.g. ``qd2**2``, ``g`` or ``1``), ``expected``, ``got``,
        ``difference`` (expected - got) and ``kind`` ('wrong', 'missing' or 'extra'); coefficients in c1, s12
        notation, in the symbols of the `Dynamics` (``str()`` writes the joint
        variables as the book does, ``θ̇2``).
    """

    ok: bool
    errors: list
    names: dict = None

    def __bool__(self):
        return self.ok

    def __str__(self):
        if self.ok:
            return "all equations agree"
        book = (lambda x: x.xreplace(self.names)) if self.names else (lambda x: x)  # noqa: E731
        lines = []
        for e in self.errors:
            line = f"tau{e['joint']}, term {book(e['term'])}: {e['kind']}: expected {book(e['expected'])}"
            if e["kind"] == "wrong":
                line += f", got {book(e['got'])}; expected - got = {book(e['difference'])}"
            elif e["kind"] == "extra":
                line = f"tau{e['joint']}, term {book(e['term'])}: extra: {book(e['got'])} should not be there"
            lines.append(line)
        return "\n".join(lines)


def compare(dyn, candidate):
    """Check a claimed closed-form equation against the derived one (ex. 6.14).

    Both sides are expanded and grouped by their *motion* monomials (products of
    ``qdd_i``, ``qd_i``, ``sign(qd_i)`` and the gravity symbols); the
    coefficients of each monomial are compared as trigonometric identities.

    Parameters
    ----------
    dyn : Dynamics
    candidate : Matrix or sequence of n expressions
        The claimed ``tau``, in the symbols of ``dyn`` (``dyn.q``, ``dyn.qd``,
        ``dyn.qdd`` and the parameters).

    Returns
    -------
    Comparison
        Truthy when all agree; ``str()`` lists the wrong, missing and extra terms.
    """
    if not isinstance(dyn, Dynamics):
        raise TypeError(f"dyn must be a Dynamics from derive(), got {type(dyn).__name__}")
    try:
        cand = [sp.sympify(c) for c in list(candidate)]
    except (TypeError, sp.SympifyError):
        raise TypeError("candidate must be a Matrix or a sequence of sympy expressions") from None
    if len(cand) != dyn.n:
        raise ValueError(f"candidate must have {dyn.n} equations, got {len(cand)}")
    # symbols typed by the user with other assumptions: match them by name
    own = {str(x): x for x in dyn.tau.free_symbols | set(dyn.q) | set(dyn.qd) | set(dyn.qdd)}
    cand = [c.xreplace({x: own[str(x)] for x in c.free_symbols if str(x) in own}) for c in cand]
    motion = set(dyn.qd) | set(dyn.qdd) | dyn.gravity.free_symbols
    errors = []
    for i, (mine, theirs) in enumerate(zip(dyn.tau, cand), start=1):
        a, b = _motion_split(mine, motion), _motion_split(theirs, motion)
        for key in sorted(set(a) | set(b), key=sp.default_sort_key):
            ea, eb = a.get(key, sp.S.Zero), b.get(key, sp.S.Zero)
            if _canonical(ea - eb) == 0:
                continue
            kind = "missing" if eb == 0 else "extra" if ea == 0 else "wrong"
            errors.append(dict(joint=i, term=key, kind=kind,
                               expected=abbreviate(sp.trigsimp(ea), dyn.q),
                               got=abbreviate(sp.trigsimp(eb), dyn.q),
                               difference=abbreviate(sp.factor_terms(sp.trigsimp(ea - eb)), dyn.q)))
    return Comparison(not errors, errors, dyn.book_symbols())


# ------------------------------------------------------------ the procedure
@dataclass
class Steps:
    """Craig's recursive Newton-Euler procedure in symbols, step by step (made by `newton_euler_steps`).

    Attributes
    ----------
    q, qd, qdd : tuple of Symbol
        Joint variables, as in `derive`.
    outward : list of dict
        Per link ``i = 1..n`` (list index ``i - 1``), the outward iteration in
        frame {i}: ``w`` (6.45), ``wd`` (6.46), ``vd`` (6.47: the frame origin's
        acceleration, gravity included as a base acceleration), ``vcd`` (6.48:
        the centre of mass), ``F`` (6.49) and ``N`` (6.50: about the centre of
        mass); each a sympy Matrix (3, 1).
    inward : list of dict
        Per link ``i = 1..n``, the inward iteration in frame {i}: ``f`` (6.51),
        ``n`` (6.52), each a Matrix (3, 1), and ``tau`` (6.53).
    tau : Matrix, shape (n, 1)
        The joint torques (rigid bodies: no friction, no armature).
    prismatic : tuple of bool
    """

    q: tuple
    qd: tuple
    qdd: tuple
    outward: list
    inward: list
    tau: sp.Matrix
    prismatic: tuple

    def book_symbols(self):
        """``{q1: θ1, qd1: θ̇1, ...}`` (``d_i`` for a sliding joint), as `Dynamics.book_symbols`."""
        out = {}
        for i, p in enumerate(self.prismatic):
            base = f"d{i + 1}" if p else f"θ{i + 1}"
            out[self.q[i]] = sp.Symbol(base)
            out[self.qd[i]] = sp.Symbol(base[0] + "\u0307" + base[1:])
            out[self.qdd[i]] = sp.Symbol(base[0] + "\u0308" + base[1:])
        return out

    def pretty(self):
        """The procedure as text, one line per equation, in Craig's notation."""
        book = self.book_symbols()

        def show(x):
            x = sp.Matrix(x).applyfunc(lambda e: sp.factor_terms(sp.trigsimp(e)))
            return str(list(abbreviate(x, self.q).xreplace(book)))

        lines = ["Outward iteration, i = 1..n (Craig 6.45-6.50), in frame {i}:"]
        names = dict(w="ω", wd="ω̇", vd="v̇", vcd="v̇_C", F="F", N="N")
        for i, step in enumerate(self.outward, start=1):
            for key, label in names.items():
                lines.append(f"  {i}{label}{i} = {show(step[key])}".replace(f"  {i}", f"  ^{i}", 1))
        lines.append("Inward iteration, i = n..1 (Craig 6.51-6.53), in frame {i}:")
        for i in range(len(self.inward), 0, -1):
            step = self.inward[i - 1]
            lines.append(f"  ^{i}f{i} = {show(step['f'])}")
            lines.append(f"  ^{i}n{i} = {show(step['n'])}")
            tau = sp.factor_terms(sp.trigsimp(step["tau"]))
            lines.append(f"  tau{i} = {abbreviate(tau, self.q).xreplace(book)}")
        return "\n".join(lines)


def newton_euler_steps(links, convention="mdh", gravity=None):
    """Craig's recursive Newton-Euler procedure (sec. 6.5), every step in symbols.

    The same recursion `derive` uses, with its intermediate quantities kept:
    what a worked example by hand shows (Craig Example 6.6, exercise 6.15).

    Parameters
    ----------
    links : sequence of rne.Link
        As in `derive`.
    convention : {'mdh', 'dh'}
    gravity : sequence of 3, optional
        Default ``(0, -g, 0)``.

    Returns
    -------
    Steps
    """
    links = [links] if isinstance(links, Link) else list(links)
    if not links:
        raise ValueError("links must hold at least one Link")
    if convention not in _CONVENTIONS:
        raise ValueError(f"convention must be 'mdh' or 'dh', got {convention!r}")
    gravity = _vec((0, -g, 0) if gravity is None else gravity, "gravity")
    n = len(links)
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{n + 1}", real=True)
    bodies = _bodies(links, convention, q)
    record = {"outward": [], "inward": []}
    tau = _newton_euler(bodies, q, qd, qdd, gravity, record=record)
    return Steps(q, qd, qdd, record["outward"], record["inward"], tau, tuple(b.prismatic for b in bodies))
