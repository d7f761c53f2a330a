"""Closed-form manipulator dynamics with sympy (Craig ch. 6).

`derive` writes the dynamic equations of a serial arm whose DH rows and dynamic
data may be sympy expressions, by the recursive Newton-Euler algorithm (Craig
sec. 6.5, eqs. 6.45-6.53, with the sliding-joint forms of ex. 6.4) or by
Lagrange's equations (sec. 6.8), and splits them into Craig's state-space form
(eq. 6.59 with friction, eq. 6.114).  These are the algorithms of
`rne.algorithms` themselves, run on sympy expressions (`SYMPY`, a
`rne.numbers.Numbers`)::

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
(standard DH, Corke's data, friction and armature) then derives in about 1 s,
`Dynamics.lambdify` (with common-subexpression elimination) takes under 1 s,
and the result agrees with `rne.rnea` to about 2e-14.
"""

from __future__ import annotations

try:
    import sympy  # noqa: F401
except ImportError as exc:  # pragma: no cover
    raise ImportError("rne.symbolic needs sympy: pip install 'rne[symbolic]'") from exc

from ..inertia import box, cylinder
from .compare import Comparison, compare
from .derive import Cartesian, Dynamics, Steps, derive, g, newton_euler_steps, to_function
from .numbers import SYMPY
from .simplify import abbreviate, is_zero

__all__ = ["g", "derive", "newton_euler_steps", "Steps", "Dynamics", "Cartesian", "compare", "Comparison",
           "abbreviate", "is_zero", "box", "cylinder", "to_function", "SYMPY"]
