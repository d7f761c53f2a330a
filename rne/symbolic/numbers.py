"""sympy as a number type of the algorithms, and symbolic arms from DH rows."""

from __future__ import annotations

import sympy as sp

from .._vec import Vec, congruence, mat_vec
from ..model import Constants, Link, dh_frames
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


def constants(links, convention, gravity):
    """The `rne.model.Constants` of a serial arm whose DH rows and data may be symbols.

    The same conversion as `rne.Model.from_mdh` / `from_dh`
    (`rne.model.dh_frames`): joint frames move about their own z axis; the
    link data, given in the link frame, are moved into the joint frame.
    """
    rows, data = [], []
    for i, link in enumerate(links, start=1):
        if not isinstance(link, Link):
            raise TypeError(f"links[{i - 1}] must be an rne.Link, got {type(link).__name__}")
        kind = str(link.joint).upper()
        if kind not in ("R", "P"):
            raise ValueError(f"link {i}: joint must be 'R' or 'P', got {link.joint!r}")
        rows.append(tuple(sym(getattr(link, k), f"link {i}: {k}") for k in ("a", "alpha", "d", "theta")))
        cf = link.coulomb
        cf = tuple(cf) if isinstance(cf, (tuple, list)) else (cf, cf)
        if len(cf) != 2:
            raise ValueError(f"link {i}: coulomb must be a number or a pair (qd > 0, qd < 0)")
        data.append((kind == "P", sym(link.mass, f"link {i}: mass"), vec3(link.com, f"link {i}: com"),
                     mat3(link.inertia, f"link {i}: inertia"),
                     sym(link.gear_ratio, f"link {i}: gear_ratio") ** 2 * sym(link.armature, f"link {i}: armature"),
                     sym(link.viscous, f"link {i}: viscous"), tuple(sym(v, f"link {i}: coulomb") for v in cf)))
    frames = dh_frames(rows, convention == "mdh", SYMPY)
    com = [mat_vec(F[0], d[2]) + F[1] for (_, F), d in zip(frames, data)]
    inertia = [congruence(F[0], d[3]) for (_, F), d in zip(frames, data)]
    n = len(links)
    return Constants.build(
        range(-1, n - 1), [not d[0] for d in data], [P[0] for P, _ in frames], [P[1] for P, _ in frames],
        [F for _, F in frames], [d[1] for d in data], com, inertia, [d[4] for d in data], [d[5] for d in data],
        [d[6] for d in data], gravity)
