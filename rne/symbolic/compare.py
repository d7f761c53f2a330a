"""Checking a claimed closed form term by term (Craig ex. 6.14)."""

from __future__ import annotations

from dataclasses import dataclass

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
