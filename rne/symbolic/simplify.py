"""Simplification and Craig's notation for closed-form dynamics."""

from __future__ import annotations

from typing import Any, Sequence

import sympy as sp
from sympy.simplify.fu import TR8

__all__ = ["motion_split", "tidy", "tidy_ratio", "canonical", "is_zero", "abbreviate", "exact"]


def exact(expr: Any) -> Any:
    """``expr`` with Floats that are integers or halves written exactly (``0.5 -> 1/2``).

    The algorithms' own constants (a factor 2 in the sliding-joint Coriolis
    term, halves in the kinetic energy) arrive as Python floats.
    """
    floats = {f for f in sp.sympify(expr).atoms(sp.Float) if float(2 * f).is_integer()}
    return expr.xreplace({f: sp.Rational(float(f)) for f in floats}) if floats else expr


def motion_split(expr, motion):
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


def tidy(expr: Any, motion: Any, small: int = 30) -> Any:
    """Book-like form: group by motion monomials and simplify each coefficient.

    Small coefficients go through `sp.trigsimp` (which finds ``c12`` in
    ``c1 c2 - s1 s2``); larger ones and those with Float numbers, where
    trigsimp is slow and seldom shorter, have their trig products rewritten as
    sums (``2 s3 c3 -> sin(2 q3)``).
    """
    total = sp.S.Zero
    for key, coeff in motion_split(expr, motion).items():
        if sp.count_ops(coeff) < small and not coeff.has(sp.Float):
            c = sp.trigsimp(sp.factor_terms(coeff))
        else:
            c = _linear_trig(coeff)
        total += sp.factor_terms(c) * key
    return total


def _linear_trig(expr):
    """Products of sines and cosines rewritten as sums (``2 s1 c1 -> sin(2 q1)``)."""
    return sp.expand(TR8(sp.expand(expr)))


def tidy_ratio(num: Any, den: Any, motion: Any, small: int = 60) -> Any:
    """Simplify ``num / den`` (Cartesian forms) coefficient by coefficient.

    Trig products are rewritten as sums and the quotient cancelled, which is
    fast and removes hidden common factors; small coefficients also try
    `sp.trigsimp` and keep the shorter result.  Denominators are written in
    single angles (``1 - cos(2 q2) -> 2 s2^2``).
    """
    lden = _linear_trig(den)
    total = sp.S.Zero
    for key, c in motion_split(num, motion).items():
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


def canonical(expr: Any) -> Any:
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


def is_zero(expr: Any) -> bool:
    """True when a (matrix of) trigonometric polynomial expression(s) is identically zero."""
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return canonical(expr) == 0


def abbreviate(expr: Any, q: Sequence[sp.Symbol]) -> Any:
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


