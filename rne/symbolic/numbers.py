"""sympy as a number type of the algorithms, and symbolic arms from DH rows."""

from __future__ import annotations

import sympy as sp

from .._vec import Vec, congruence, mat_vec
from ..model import Constants
from ..model.links import dh_bodies
from ..numbers import Numbers

__all__ = ["SYMPY", "sym", "vec3", "mat3", "constants"]


class _Sympy(Numbers):
    """`rne.numbers.Numbers` of sympy expressions.

    Coulomb friction is ``c sign(qd)`` for equal magnitudes and a Piecewise
    otherwise; the pivot test of a factorization is not made (the symbolic
    results hold wherever ``M`` is regular).
    """

    name = "sympy"

    def cos(self, x):
        return sp.cos(x)

    def sin(self, x):
        return sp.sin(x)

    def positive(self, x):
        return sp.Piecewise((1, x > 0), (0, True))

    def negative(self, x):
        return sp.Piecewise((1, x < 0), (0, True))

    def coulomb(self, v, cp, cn):
        if cp == cn:
            return cp * sp.sign(v)
        return sp.Piecewise((cp, v > 0), (-cn, v < 0), (0, True))

    def pivot(self, d, tol):
        return d

    def absmax(self, xs):
        return sp.S.Zero


SYMPY = _Sympy()


def sym(x, name):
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


def vec3(x, name):
    """A sequence of 3 components -> `Vec` of sympy scalars."""
    try:
        items = list(x)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of 3 components, got {x!r}") from None
    if len(items) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(items)}")
    return Vec(*(sym(v, f"{name}[{k}]") for k, v in enumerate(items)))


def mat3(x, name):
    """A 3x3 matrix (or None: zero) -> row tuples of sympy scalars."""
    if x is None:
        return ((sp.S.Zero,) * 3,) * 3
    try:
        rows = [list(r) for r in (x.tolist() if hasattr(x, "tolist") else x)]
    except TypeError:
        raise TypeError(f"{name} must be a 3x3 matrix, got {x!r}") from None
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        raise ValueError(f"{name} must be a 3x3 matrix")
    return tuple(tuple(sym(v, name) for v in r) for r in rows)


class _SympyLinks:
    """`rne.model.links.LinkReader` of sympy expressions: the fields of symbolic `rne.Link` rows."""

    num = SYMPY

    def scalar(self, name, value):
        return sym(value, name)

    def vector(self, name, value):
        return vec3(value, name)

    def inertia(self, name, value):
        return mat3(value, name)

    def coulomb(self, name, value):
        pair = tuple(value) if isinstance(value, (tuple, list)) else (value, value)
        if len(pair) != 2:
            raise ValueError(f"{name} must be a number or a pair (qd > 0, qd < 0)")
        return tuple(sym(v, name) for v in pair)

    def qlim(self, name, value):
        return None                     # limits are not part of the dynamics

    def to_joint_frame(self, frame, com, inertia):
        R, p = frame
        return mat_vec(R, com) + p, congruence(R, inertia)


def constants(links, convention, gravity):
    """The `rne.model.Constants` of a serial arm whose DH rows and data may be symbols.

    The conversion of `rne.Model.from_mdh` / `from_dh` itself
    (`rne.model.links.dh_bodies`), over sympy expressions: joint frames move
    about their own z axis; the link data, given in the link frame, are moved
    into the joint frame.
    """
    bodies = dh_bodies(links, convention == "mdh", _SympyLinks())
    return Constants.build(
        range(-1, len(bodies) - 1), [not b.prismatic for b in bodies], [b.placement[0] for b in bodies],
        [b.placement[1] for b in bodies], [b.frame for b in bodies], [b.mass for b in bodies],
        [b.com for b in bodies], [b.inertia for b in bodies], [b.gear_ratio ** 2 * b.armature for b in bodies],
        [b.viscous for b in bodies], [b.coulomb for b in bodies], gravity)
