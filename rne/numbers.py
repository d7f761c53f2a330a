"""The number protocol: what an algorithm asks of its scalars.

The algorithms of `rne.algorithms` use ``+ - * /``, unary ``-`` and the
folding helpers of `rne._vec` on their scalars, and ask a `Numbers` object for
everything else: the joint's trigonometric functions, the sign rule of Coulomb
friction and, for the mass-matrix factorization, the pivot test.  A new number
type -- dual numbers for derivatives, linear forms in the inertial parameters
for the regressor, symbols for code generation, sympy for closed forms --
means a new `Numbers`, not a new copy of an algorithm (the way Pinocchio runs
one ``rnea.hxx`` over any ``Scalar``).

Provided here: `FLOATS` (Python floats, one state), `ROWS` (NumPy rows of
shape ``(N,)``, a batch), `Dual` numbers over any of them (`DualNumbers`),
and `Linear` forms over any of them.
"""

from __future__ import annotations

import math

import numpy as np

from ._vec import add, is_plain, mul, sub

__all__ = ["Numbers", "FLOATS", "ROWS", "Singular", "Dual", "DualNumbers", "Linear"]


class Singular(ArithmeticError):
    """A pivot of the mass matrix's factorization vanished.

    Attributes
    ----------
    index : int or None
        The first state of a batch whose pivot vanished (None for one state).
    """

    def __init__(self, index=None):
        super().__init__("the mass matrix is singular to working precision")
        self.index = index


class Numbers:
    """The operations of one number type that are not arithmetic.

    Subclasses implement `cos`, `sin`, `positive`, `negative`, `pivot` and
    `absmax`; `coulomb` is written once on top of them.
    """

    name = "numbers"

    def cos(self, x):
        raise NotImplementedError

    def sin(self, x):
        raise NotImplementedError

    def positive(self, x):
        """1 where ``x > 0``, else 0."""
        raise NotImplementedError

    def negative(self, x):
        """1 where ``x < 0``, else 0."""
        raise NotImplementedError

    def coulomb(self, v, cp, cn):
        """Coulomb friction: ``cp`` for ``v > 0``, ``-cn`` for ``v < 0``, 0 at rest."""
        return sub(mul(cp, self.positive(v)), mul(cn, self.negative(v)))

    def pivot(self, d, tol):
        """``d``, after checking ``d > tol`` (raise `Singular` otherwise)."""
        raise NotImplementedError

    def absmax(self, xs):
        """``max_k |xs[k]|``."""
        raise NotImplementedError

    def __repr__(self):
        return f"<numbers {self.name}>"


class _Floats(Numbers):
    name = "floats"
    cos, sin = staticmethod(math.cos), staticmethod(math.sin)

    def positive(self, x):
        return 1.0 if x > 0 else 0.0

    def negative(self, x):
        return 1.0 if x < 0 else 0.0

    def pivot(self, d, tol):
        if not d > tol:
            raise Singular()
        return d

    def absmax(self, xs):
        return max(abs(x) for x in xs)


class _Rows(Numbers):
    name = "rows"

    def cos(self, x):
        return math.cos(x) if is_plain(x) else np.cos(x)

    def sin(self, x):
        return math.sin(x) if is_plain(x) else np.sin(x)

    def positive(self, x):
        return (1.0 if x > 0 else 0.0) if is_plain(x) else (x > 0).astype(x.dtype)

    def negative(self, x):
        return (1.0 if x < 0 else 0.0) if is_plain(x) else (x < 0).astype(x.dtype)

    def pivot(self, d, tol):
        ok = np.asarray(d > tol)
        if not ok.all():
            raise Singular(int(np.flatnonzero(~ok.reshape(-1))[0]) if ok.ndim else None)
        return d

    def absmax(self, xs):
        return np.max(np.abs(np.array(np.broadcast_arrays(*xs))), axis=0)


FLOATS = _Floats()
ROWS = _Rows()


class Dual:
    """A dual number ``value + sum_k tangent[k] eps_k`` (forward-mode derivatives).

    ``value`` and the entries of ``tangent`` are scalars of any number type
    (floats, NumPy rows, traced symbols); plain zeros in ``tangent`` are
    folded, so derivatives that are structurally zero cost nothing.  The
    operands of one computation carry tangents of one length (the number of
    directions differentiated along).
    """

    __slots__ = ("value", "tangent")
    __array_ufunc__ = None

    def __init__(self, value, tangent):
        self.value, self.tangent = value, tangent

    @classmethod
    def seed(cls, values, start, size):
        """``values[i] + eps_{start + i}``: variables to differentiate by, among ``size`` directions."""
        return [cls(v, (0.0,) * (start + i) + (1.0,) + (0.0,) * (size - start - i - 1)) for i, v in enumerate(values)]

    @staticmethod
    def part(x, k):
        """``d x / d eps_k`` (0 for a scalar that is not a `Dual`: a constant)."""
        return x.tangent[k] if isinstance(x, Dual) else 0.0

    def __add__(self, o):
        if not isinstance(o, Dual):
            return Dual(add(self.value, o), self.tangent)
        return Dual(add(self.value, o.value), tuple(map(add, self.tangent, o.tangent)))

    __radd__ = __add__

    def __sub__(self, o):
        if not isinstance(o, Dual):
            return Dual(sub(self.value, o), self.tangent)
        return Dual(sub(self.value, o.value), tuple(map(sub, self.tangent, o.tangent)))

    def __rsub__(self, o):
        return Dual(sub(o, self.value), tuple(-a for a in self.tangent))

    def __neg__(self):
        return Dual(-self.value, tuple(-a for a in self.tangent))

    def __mul__(self, o):
        if not isinstance(o, Dual):
            return Dual(mul(self.value, o), tuple(mul(a, o) for a in self.tangent))
        u, v = self.value, o.value
        return Dual(mul(u, v), tuple(add(mul(a, v), mul(u, b)) for a, b in zip(self.tangent, o.tangent)))

    __rmul__ = __mul__

    def __truediv__(self, o):
        if not isinstance(o, Dual):
            return Dual(_div(self.value, o), tuple(_div(a, o) for a in self.tangent))
        v = self.value / o.value                            # (u / w)' = (u' - v w') / w
        return Dual(v, tuple(_div(sub(a, mul(v, b)), o.value) for a, b in zip(self.tangent, o.tangent)))

    def __rtruediv__(self, o):
        v = o / self.value                                  # (o / w)' = -v w' / w
        return Dual(v, tuple(_div(-mul(v, b), self.value) for b in self.tangent))

    def __repr__(self):
        return f"Dual({self.value!r}, {self.tangent!r})"


def _div(a, b):
    return 0.0 if is_plain(a) and a == 0 else a / b


class DualNumbers(Numbers):
    """`Numbers` of `Dual` numbers over a base number type.

    The Coulomb indicator functions have derivative zero: away from ``v = 0``
    that is the derivative of Coulomb friction; at ``v = 0``, where the
    friction jumps and has none, it is the derivative of the friction held at
    its value there (zero), so only the viscous part is differentiated.  The
    pivot test of the factorization is made on the values (and kept where the
    base number type records it, as the tracer does).
    """

    def __init__(self, base):
        self.base, self.name = base, f"dual {base.name}"

    def cos(self, x):
        if not isinstance(x, Dual):
            return self.base.cos(x)
        s = -self.base.sin(x.value)
        return Dual(self.base.cos(x.value), tuple(mul(s, a) for a in x.tangent))

    def sin(self, x):
        if not isinstance(x, Dual):
            return self.base.sin(x)
        c = self.base.cos(x.value)
        return Dual(self.base.sin(x.value), tuple(mul(c, a) for a in x.tangent))

    def positive(self, x):
        return self.base.positive(x.value if isinstance(x, Dual) else x)

    def negative(self, x):
        return self.base.negative(x.value if isinstance(x, Dual) else x)

    def pivot(self, d, tol):
        tol = tol.value if isinstance(tol, Dual) else tol
        if not isinstance(d, Dual):
            return self.base.pivot(d, tol)
        return Dual(self.base.pivot(d.value, tol), d.tangent)

    def absmax(self, xs):
        return self.base.absmax([x.value if isinstance(x, Dual) else x for x in xs])


class Linear:
    """A linear form ``sum_k coef[k] pi_k`` in parameters ``pi`` (the regressor).

    ``coef`` maps a parameter index to a scalar of any number type.  The
    Newton-Euler recursion is linear in the inertial parameters, so running it
    with the parameters as `Linear` basis forms yields the torque regressor;
    what is not linear in them (a product of two forms, a form plus a non-zero
    constant) raises TypeError.
    """

    __slots__ = ("coef",)
    __array_ufunc__ = None

    def __init__(self, coef):
        self.coef = coef

    @staticmethod
    def basis(k):
        """The form of parameter ``k`` itself."""
        return Linear({k: 1.0})

    def __add__(self, o):
        if not isinstance(o, Linear):
            if is_plain(o) and o == 0:
                return self
            raise TypeError("a linear form plus a constant is not linear in the parameters")
        out = dict(self.coef)
        for k, c in o.coef.items():
            out[k] = add(out[k], c) if k in out else c
        return Linear(out)

    __radd__ = __add__

    def __neg__(self):
        return Linear({k: -c for k, c in self.coef.items()})

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, Linear):
            raise TypeError("the product of two linear forms is not linear in the parameters")
        out = {}
        for k, c in self.coef.items():
            x = mul(c, o)
            if not (is_plain(x) and x == 0):
                out[k] = x
        return Linear(out)

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self * (1.0 / o)
