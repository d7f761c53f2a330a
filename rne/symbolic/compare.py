"""Checking a claimed closed form term by term (Craig ex. 6.14)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sympy as sp

from .derive import Dynamics
from .simplify import abbreviate, canonical, motion_split

__all__ = ["compare", "Comparison"]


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
    errors: list[dict[str, Any]]
    names: dict[Any, Any] | None = None

    def __bool__(self) -> bool:
        return self.ok

    def __str__(self) -> str:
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


def compare(dyn: Dynamics, candidate: Any) -> Comparison:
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
        a, b = motion_split(mine, motion), motion_split(theirs, motion)
        for key in sorted(set(a) | set(b), key=sp.default_sort_key):
            ea, eb = a.get(key, sp.S.Zero), b.get(key, sp.S.Zero)
            if canonical(ea - eb) == 0:
                continue
            kind = "missing" if eb == 0 else "extra" if ea == 0 else "wrong"
            errors.append(dict(joint=i, term=key, kind=kind,
                               expected=abbreviate(sp.trigsimp(ea), dyn.q),
                               got=abbreviate(sp.trigsimp(eb), dyn.q),
                               difference=abbreviate(sp.factor_terms(sp.trigsimp(ea - eb)), dyn.q)))
    return Comparison(not errors, errors, dyn.book_symbols())
