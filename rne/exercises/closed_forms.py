"""The closed-form exercises: the arms as `symbolic_arm` builds them, their equations by Newton-Euler or
Lagrange (sympy), the Cartesian forms, and the checks of 6.14-6.17."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..model import Link, Model


def _symbolic():
    """(sympy, rne.symbolic), or an ImportError that says what to install."""
    try:
        import sympy

        from .. import symbolic
    except ImportError:
        raise ImportError("this answer is a closed form and needs sympy: pip install 'rne[symbolic]'") from None
    return sympy, symbolic


#: The arms of the closed-form exercises: id -> the geometry, as `symbolic_arm` builds it
#: (Craig's modified DH rows ``(alpha_{i-1}, a_{i-1}, d_i, theta_i)``).
ARMS = {
    "6.20": "Sec. 6.7's planar 2R: rows (0, 0, 0, th1), (0, l1, 0, th2); point masses m1, m2 at "
            "l1 X1 and l2 X2 (the distal ends); gravity g along -Y0.",
    "6.2": "Sec. 6.7's planar 2R with homogeneous rectangular-solid links: link i of length li along Xi, "
           "width wi along Yi, height hi along Zi (the joint axis), mass mi, centre of mass at li/2 Xi; "
           "gravity g along -Y0.",
    "6.3": "The articulated 3R of Exercise 3.3: rows (0, 0, 0, th1), (90 deg, l1, 0, th2), (0, l2, 0, th3): "
           "joint 1 vertical, joint 2 horizontal at the end of link 1, joint 3 parallel to joint 2; "
           "rectangular-solid links as in 6.2 (li along Xi, wi along Yi, hi along Zi, centre of mass at li/2 Xi); "
           "gravity g along -Z0.",
    "6.5": "The non-planar 2R of Fig. 6.8 (the first two links of 6.3's arm): rows (0, 0, 0, th1), "
           "(90 deg, l1, 0, th2); point masses m1 at l1 X1, m2 at l2 X2; viscous friction v1, v2; "
           "gravity g along -Z0.",
    "6.8": "Fig. 4.6 is not reproduced: the arm of Fig. 6.8, rows (0, 0, 0, th1), (90 deg, l1, 0, th2). The data "
           "as given: link 1 has its inertia tensor diag(Ixx1, Iyy1, Izz1), about the origin of {1} on joint "
           "1's axis, and no mass or centre of mass elsewhere; link 2 is a point mass m2 at the end effector "
           "l2 X2; gravity g opposite Z1; no friction.",
    "6.9": "The RPR arm of Fig. 3.9: rows (0, 0, 0, th1), (90 deg, 0, d2, 0) sliding, (0, 0, L2, th3); "
           "link 1: tensor diag(Ixx1, Iyy1, Izz1), centre of mass on joint 1's axis; link 2: point mass m2 "
           "at the origin of {2}; link 3: tensor diag(Ixx3, Iyy3, Izz3) about its centre of mass at the "
           "origin of {3}, mass m3; viscous friction v1, v2, v3; reading: gravity g opposite Z1.",
    "6.15": "The RP arm of Example 6.5: rows (0, 0, 0, th1 + 90 deg), (90 deg, 0, d2, 0) sliding, so Z2 "
            "points along the arm at th1 from X0 and Y2 is parallel to joint 1's axis; link 1's centre of "
            "mass at l1 from the axis (l1 along -Y1), link 2's at the origin of {2}, d2 from the axis; "
            "tensors diag(Ixx1, Iyy1, Izz1), diag(Ixx2, Iyy2, Izz2); gravity g along -Y0.",
    "6.14": "6.15's RP arm with point masses (the claimed equations have no moments of inertia).",
    "6.16": "Fig. 6.10 is not reproduced: the PR arm with rows (0, 0, d1, 0) sliding along the horizontal Z0, "
            "(90 deg, 0, 0, th2); tensors diag(Ixx1, Iyy1, Izz1), diag(Ixx2, Iyy2, Izz2); X0 upward, gravity g "
            "along -X0; no friction. The printed centres of mass are garbled; read as ^1P_C1 = -l1 Z1 (behind "
            "the carriage) and ^2P_C2 = l2 X2 (link 2's centre of mass l2 out along the link), because the "
            "exercise asks to include gravity: with ^2P_C2 = 0 (the other reading) gravity does no work, G = 0.",
    "PE": "The three-link planar arm of Example 3.3 (Programming Exercise, part 1): rows (0, 0, 0, th1), "
          "(0, l1, 0, th2), (0, l2, 0, th3); m1, m2 at the distal ends l1 X1, l2 X2; link 3's mass m3 at "
          "the origin of {3} with tensor diag(Ixx3, Iyy3, Izz3); gravity g along -Y0.",
}

#: The second reading of the arms whose data leave a choice: id -> what it changes
#: (`symbolic_arm` with ``other=True`` builds it; the answers show it as a remark).
OTHER_READINGS = {
    "6.8": "link 1 also has a mass m1 at its middle, l1/2 X1, with the tensor about that centre of mass; "
           "the exercise gives link 1 no mass and no centre of mass",
    "6.16": "^2P_C2 = 0: link 2's centre of mass on joint 2's axis, at the origin of {2}",
}

#: Which arm each closed-form exercise uses.
_ARM_OF = {"6.6": "6.20", "6.7": "6.3", "6.10": "6.8", "6.13": "6.5", "6.17": "6.20", "6.19": "6.5"}


def _key(name):
    return str(name).strip().upper()


def symbolic_arm(name, other=False):
    """The links of a closed-form exercise's arm, with sympy symbols.

    Parameters
    ----------
    name : str
        An id of `ARMS` (``'6.2'``, ``'6.3'``, ``'6.5'``, ``'6.8'``, ``'6.9'``,
        ``'6.14'``, ``'6.15'``, ``'6.16'``, ``'6.20'``, ``'PE'``) or an exercise
        that uses one of them (``'6.6'``, ``'6.10'``, ``'6.13'``, ``'6.17'``, ``'6.19'``).
    other : bool
        The arm under the second reading of its data (`OTHER_READINGS`: 6.8,
        6.10 and 6.16) instead of the one `ARMS` states.

    Returns
    -------
    links : list of Link
        Symbols ``l1, m1, w1, h1, Izz1, v1, d2 ...`` (positive) in SI units.
    gravity : tuple of 3
        Gravity in frame {0}, with the symbol ``rne.symbolic.g``.
    """
    sp, symbolic = _symbolic()
    key = _ARM_OF.get(_key(name), _key(name))
    if key not in ARMS:
        raise ValueError(f"no closed-form arm for {name!r}; known: {', '.join(list(ARMS) + list(_ARM_OF))}")
    if other and key not in OTHER_READINGS:
        raise ValueError(f"arm {key} has one reading only; a second one exists for {', '.join(OTHER_READINGS)}")
    S = lambda names: sp.symbols(names, positive=True)  # noqa: E731
    g, half = symbolic.g, sp.pi / 2
    if key == "6.20":
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        return [Link(mass=m1, com=(l1, 0, 0)), Link(a=l1, mass=m2, com=(l2, 0, 0))], (0, -g, 0)
    if key in ("6.2", "6.3"):
        n = 2 if key == "6.2" else 3
        l, w, h, m = (S(f"{x}1:{n + 1}") for x in "lwhm")
        rows = [(0, 0), (0, l[0])] if n == 2 else [(0, 0), (half, l[0]), (0, l[1])]
        links = [Link(alpha=al, a=a, mass=m[i], com=(l[i] / 2, 0, 0), inertia=symbolic.box(m[i], l[i], w[i], h[i]))
                 for i, (al, a) in enumerate(rows)]
        return links, ((0, -g, 0) if n == 2 else (0, 0, -g))
    if key in ("6.5", "6.8"):
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        if key == "6.5":
            v1, v2 = S("v1 v2")
            first = Link(mass=m1, com=(l1, 0, 0), viscous=v1)
        else:                                   # as given: a tensor on joint 1's axis, no mass off it
            v2 = 0
            I1 = sp.diag(*S("Ixx1 Iyy1 Izz1"))
            first = Link(mass=m1, com=(l1 / 2, 0, 0), inertia=I1) if other else Link(inertia=I1)
        return [first, Link(a=l1, alpha=half, mass=m2, com=(l2, 0, 0), viscous=v2)], (0, 0, -g)
    if key == "6.9":
        m1, m2, m3, L2, v1, v2, v3 = S("m1 m2 m3 L2 v1 v2 v3")
        return [Link(mass=m1, inertia=sp.diag(*S("Ixx1 Iyy1 Izz1")), viscous=v1),
                Link(alpha=half, joint="P", mass=m2, viscous=v2),
                Link(d=L2, mass=m3, inertia=sp.diag(*S("Ixx3 Iyy3 Izz3")), viscous=v3)], (0, 0, -g)
    if key in ("6.14", "6.15"):
        l1, m1, m2 = S("l1 m1 m2")
        I1 = sp.diag(*S("Ixx1 Iyy1 Izz1")) if key == "6.15" else None
        I2 = sp.diag(*S("Ixx2 Iyy2 Izz2")) if key == "6.15" else None
        return [Link(theta=half, mass=m1, com=(0, -l1, 0), inertia=I1),
                Link(alpha=half, joint="P", mass=m2, inertia=I2)], (0, -g, 0)
    if key == "6.16":
        l1, l2, m1, m2 = S("l1 l2 m1 m2")
        return [Link(joint="P", mass=m1, com=(0, 0, -l1), inertia=sp.diag(*S("Ixx1 Iyy1 Izz1"))),
                Link(alpha=half, mass=m2, com=(0, 0, 0) if other else (l2, 0, 0),
                     inertia=sp.diag(*S("Ixx2 Iyy2 Izz2")))], (-g, 0, 0)
    l1, l2, m1, m2, m3 = S("l1 l2 m1 m2 m3")                                  # PE
    return [Link(mass=m1, com=(l1, 0, 0)), Link(a=l1, mass=m2, com=(l2, 0, 0)),
            Link(a=l2, mass=m3, inertia=sp.diag(*S("Ixx3 Iyy3 Izz3")))], (0, -g, 0)


@lru_cache(maxsize=None)
def closed_form(name, method="newton_euler", simplify=True, other=False):
    """The closed-form dynamics of an exercise's arm (`symbolic_arm`), by `rne.symbolic.derive`.

    Parameters
    ----------
    name : str
        As for `symbolic_arm`.
    method : {'newton_euler', 'lagrange'}
    simplify : bool
    other : bool
        The second reading of the arm's data (`OTHER_READINGS`).

    Returns
    -------
    rne.symbolic.Dynamics
        ``tau = M qdd + V + G + F`` in the joint symbols ``q1.., qd1.., qdd1..``;
        cached, so treat it as read-only.
    """
    _, symbolic = _symbolic()
    links, gravity = symbolic_arm(name, other=other)
    return symbolic.derive(links, gravity=gravity, method=method, simplify=simplify)


def numeric_model(name, values, other=False):
    """An rne `Model` of an exercise's arm with numbers for its symbols.

    Parameters
    ----------
    name : str
        As for `symbolic_arm`.
    values : dict
        Symbol (or its name) -> number, for every parameter, ``g`` included
        (SI units).
    other : bool
        The second reading of the arm's data (`OTHER_READINGS`).

    Returns
    -------
    Model
    """
    sp, symbolic = _symbolic()
    links, gravity = symbolic_arm(name, other=other)
    subs = {sp.Symbol(k, positive=True) if isinstance(k, str) else k: v for k, v in values.items()}
    used = set().union(*(sp.sympify(getattr(k, f)).free_symbols for k in links
                         for f in ("a", "alpha", "d", "theta", "mass", "viscous")),
                       *(sp.Matrix(k.com).free_symbols for k in links),
                       *(sp.Matrix(k.inertia).free_symbols for k in links if k.inertia is not None),
                       sp.Matrix(gravity).free_symbols)
    missing = sorted(str(s) for s in used - set(subs))
    if missing:
        raise ValueError(f"numeric_model({name!r}): no value for {', '.join(missing)}")

    def num(x, shape=None):
        if x is None:
            return None
        a = np.array(sp.Matrix(x).xreplace(subs) if shape else sp.sympify(x).xreplace(subs), dtype=float)
        return a.reshape(shape) if shape else float(a)

    out = []
    for link in links:
        out.append(Link(a=num(link.a), alpha=num(link.alpha), d=num(link.d), theta=num(link.theta), joint=link.joint,
                        mass=num(link.mass), com=num(link.com, (3,)), inertia=num(link.inertia, (3, 3)),
                        viscous=num(link.viscous)))
    label = f"exercise {name}" + (" (other reading)" if other else "")
    return Model.from_mdh(out, gravity=num(gravity, (3,)), name=label)


#: The Cartesian exercises: id -> (frame, axes, what the frame is).
_CARTESIAN = {"6.6": (0, "xy", "the base frame {0}"),
              "6.10": (2, "yz", "frame {2}"),
              "6.13": (2, "yz", "frame {3} at the tip, oriented as {2} (so written with {2}'s axes)")}


@lru_cache(maxsize=None)
def cartesian_form(name):
    """Craig's Cartesian dynamics (eqs. 6.99-6.101) of exercise 6.6, 6.10 or 6.13.

    The tip point ``l2 X2`` of the two-link arm of 6.20 (6.6), 6.8 (6.10) or
    6.5 (6.13); ``J`` and ``Jd`` written in the exercise's frame (``Jd`` the
    rate of change of that matrix's entries, as in Craig's examples).

    Returns
    -------
    rne.symbolic.Cartesian
        ``Mx, Vx, Gx, Fx`` (sympy), ``J``, ``Jd``.
    """
    sp, _ = _symbolic()
    key = _key(name)
    if key not in _CARTESIAN:
        raise ValueError(f"no Cartesian exercise {name!r}; known: {', '.join(_CARTESIAN)}")
    frame, axes, _ = _CARTESIAN[key]
    dyn = closed_form(key)
    return dyn.cartesian(frame=frame, axes=axes, tool=(sp.Symbol("l2", positive=True), 0, 0))


def base_frame_6_6():
    """The compact base-frame forms of exercise 6.6, by hand, in `closed_form('6.20')`'s symbols.

    With ``u = (c12, s12)`` the direction of link 2 and ``E`` the 2x2 identity::

        Mx = m2 E + m1 / s2^2 u u^T
        Vx = m1 / s2^2 (l1 c2 thd1^2 + l2 (thd1 + thd2)^2) u
        Gx = m2 g Y0 + m1 g c1 / s2 u

    (the tip's point mass m2 alone would need F = m2 xdd + m2 g Y0; link 1's mass
    m1 is reached only through link 2, hence along u and through the lever s2).

    Returns
    -------
    Mx : sympy Matrix (2, 2); Vx, Gx : sympy Matrix (2, 1)
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.20")
    (t1, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    u = sp.Matrix([sp.cos(t1 + t2), sp.sin(t1 + t2)])
    s2 = sp.sin(t2)
    Mx = m2 * sp.eye(2) + m1 / s2**2 * u * u.T
    Vx = m1 / s2**2 * (l1 * sp.cos(t2) * w1**2 + l2 * (w1 + w2) ** 2) * u
    Gx = m2 * symbolic.g * sp.Matrix([0, 1]) + m1 * symbolic.g * sp.cos(t1) / s2 * u
    return Mx, Vx, Gx


def claimed_6_14():
    """The equations exercise 6.14 gives for the RP arm, as printed, in `closed_form('6.14')`'s symbols.

    ::

        tau1 = (m1 (d1^2 + d2) + m2 d2^2) thdd1 + 2 m2 d2 dd2 thd1
               + g c1 [m1 (d1 + d2 thd1) + m2 (d2 + dd2)]
        tau2 = m1 ddd2 + m2 ddd2 - m1 d1 dd2 - m2 d2 thd^2 + m2 (d2 + 1) g s1

    ``d1`` is kept as a symbol of its own (the RP arm has no joint variable
    d1; `check_6_14` reads it as the constant l1), and the printed ``thd^2``,
    with no index, is read as ``thd1^2`` (the arm's only angle).

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.14")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1 = sp.symbols("m1 m2 d1", positive=True)
    g = symbolic.g
    tau1 = (m1 * (d1**2 + d2) + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 \
        + g * sp.cos(t1) * (m1 * (d1 + d2 * w1) + m2 * (d2 + u2))
    tau2 = m1 * b2 + m2 * b2 - m1 * d1 * u2 - m2 * d2 * w1**2 + m2 * (d2 + 1) * g * sp.sin(t1)
    return [tau1, tau2]


def _dimension(term, scale):
    """The (mass, length, time) exponents of a monomial ``term``.

    ``scale`` multiplies each symbol by its unit factor (``m1 -> _M m1``,
    ``g -> _L / _T^2 g`` ...); the ratio of the scaled to the plain term is
    ``_M^a _L^b _T^c``.
    """
    sp, _ = _symbolic()
    units = sp.symbols("_M _L _T", positive=True)
    ratio = sp.powsimp(sp.cancel(term.xreplace(scale) / term))
    powers = {k: v for k, v in ratio.as_powers_dict().items() if k != 1}
    if set(powers) - set(units):
        raise ValueError(f"{term} has no definite dimension")
    return tuple(int(powers.get(u, 0)) for u in units)


def check_6_14():
    """Exercise 6.14 worked: every term of the claimed RP equations judged.

    Each term of `claimed_6_14` (expanded) is checked by

    * its dimensions: masses, lengths and time scaled by independent unit
      factors; a term of tau1 must be a torque [kg m^2 / s^2], of tau2 a
      force [kg m / s^2];
    * its structure: no velocity inside a gravity term (gravity depends on the
      configuration only); no term linear in one velocity (the model has no
      friction; velocity terms are quadratic); no m1 in tau2 (link 1 does not
      move when joint 2 slides); no m1 together with d2 (link 1's geometry
      does not depend on joint 2).

    Then the claim is compared with the true equations by
    `rne.symbolic.compare` (``d1`` read as l1, point masses).

    Returns
    -------
    dict
        ``'terms'``: list of dicts (``joint``, ``term``, ``dimension`` (M, L, T)
        exponents, ``reasons``: list of str, empty for a right term);
        ``'wrong'``: the wrong terms per joint (sympy); ``'comparison'``:
        `rne.symbolic.Comparison`; ``'corrected'``: the claim without its
        wrong terms, and ``'agrees'``: whether that equals the true equations.
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.14")
    claim = claimed_6_14()
    (_, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1, l1 = sp.symbols("m1 m2 d1 l1", positive=True)
    g = symbolic.g
    M, L, T = sp.symbols("_M _L _T", positive=True)
    scale = {m1: M * m1, m2: M * m2, d1: L * d1, d2: L * d2, l1: L * l1, g: L / T**2 * g,
             w1: w1 / T, a1: a1 / T**2, u2: L / T * u2, b2: L / T**2 * b2}
    wanted = [(1, 2, -2), (1, 1, -2)]                  # torque, force
    velocities = {w1, u2}
    terms, wrong = [], [sp.S.Zero, sp.S.Zero]
    for j, expr in enumerate(claim):
        for term in sp.Add.make_args(sp.expand(expr)):
            dim = _dimension(term, scale)
            syms = term.free_symbols
            reasons = []
            if dim != wanted[j]:
                reasons.append(f"dimension kg^{dim[0]} m^{dim[1]} s^{dim[2]}, not "
                               f"{'a torque, kg m^2 s^-2' if j == 0 else 'a force, kg m s^-2'}")
            if g in syms and syms & velocities:
                reasons.append("a velocity inside a gravity term")
            degree = sum(sp.degree(term, v) for v in velocities)
            if degree == 1 and not syms & {a1, b2, g}:
                reasons.append("linear in a velocity, but the arm has no friction")
            if j == 1 and m1 in syms:
                reasons.append("m1 in joint 2's equation: link 1 does not move when joint 2 slides")
            if j == 0 and m1 in syms and d2 in syms:
                reasons.append("m1 with d2: link 1's geometry does not depend on joint 2")
            terms.append(dict(joint=j + 1, term=term, dimension=dim, reasons=reasons))
            if reasons:
                wrong[j] += term
    read = {d1: l1}
    claim_read = [c.xreplace(read) for c in claim]
    comparison = symbolic.compare(dyn, claim_read)
    corrected = [sp.expand(c - w).xreplace(read) for c, w in zip(claim, wrong)]
    agrees = symbolic.is_zero(sp.Matrix(corrected) - dyn.tau)
    return dict(terms=terms, wrong=wrong, comparison=comparison, corrected=corrected, agrees=agrees, dyn=dyn)


def steps_6_15():
    """Exercise 6.15: Newton-Euler's outward and inward iteration for Example 6.5's RP arm.

    Returns
    -------
    rne.symbolic.Steps
        Every quantity of Craig's eqs. 6.45-6.53 for 6.15's arm (`ARMS`).
    """
    _, symbolic = _symbolic()
    links, gravity = symbolic_arm("6.15")
    return symbolic.newton_euler_steps(links, gravity=gravity)


def skew_6_17(name="6.20"):
    """Exercise 6.17: ``dM/dt - 2C`` for the Christoffel ``C`` of an exercise's arm.

    Parameters
    ----------
    name : str
        An arm of `symbolic_arm` (default sec. 6.7's 2R).

    Returns
    -------
    dict
        ``'dyn'``; ``'Mdot'`` = sum_k dM/dq_k qd_k; ``'C'`` (Christoffel,
        ``C_ij = sum_k (d_k M_ij + d_j M_ik - d_i M_jk) qd_k / 2``); ``'N'`` =
        Mdot - 2C; ``'formula'``: ``N_ij = sum_k (d_i M_jk - d_j M_ik) qd_k``
        computed from M directly; ``'skew'``: N + N^T is identically zero;
        ``'matches'``: N equals the formula; ``'CqdV'``: C qd equals V.
        All matrices (n, n) sympy, in the symbols of `closed_form(name)`.
    """
    sp, symbolic = _symbolic()
    dyn = closed_form(name)
    n, M, q, qd = dyn.n, dyn.M, dyn.q, dyn.qd
    dM = [M.diff(qk) for qk in q]
    Mdot = sum((dM[k] * qd[k] for k in range(n)), sp.zeros(n, n))
    N = Mdot - 2 * dyn.C
    formula = sp.Matrix(n, n, lambda i, j: sum((dM[i][j, k] - dM[j][i, k]) * qd[k] for k in range(n)))
    return dict(dyn=dyn, Mdot=Mdot, C=dyn.C, N=N, formula=formula,
                skew=symbolic.is_zero(N + N.T), matches=symbolic.is_zero(N - formula),
                CqdV=symbolic.is_zero(dyn.C * sp.Matrix(qd) - dyn.V))


def example_6_5():
    """Craig's Example 6.5 result for the RP arm (by Lagrange), typed from the book, in `closed_form('6.15')`'s symbols.

    ::

        tau1 = (m1 l1^2 + Izz1 + Iyy2 + m2 d2^2) thdd1 + 2 m2 d2 dd2 thd1 + (l1 m1 + d2 m2) g c1
        tau2 = m2 ddd2 - m2 d2 thd1^2 + m2 g s1

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.15")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l1, Izz1, Iyy2 = sp.symbols("m1 m2 l1 Izz1 Iyy2", positive=True)
    g = symbolic.g
    return [(m1 * l1**2 + Izz1 + Iyy2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 + (l1 * m1 + d2 * m2) * g * sp.cos(t1),
            m2 * b2 - m2 * d2 * w1**2 + m2 * g * sp.sin(t1)]


def eq_6_60():
    """Craig's eq. 6.60 (sec. 6.7's two-link arm), typed from the book, in `closed_form('6.20')`'s symbols.

    Returns
    -------
    list of 2 sympy expressions
    """
    sp, symbolic = _symbolic()
    dyn = closed_form("6.20")
    (t1, t2), (w1, w2), (a1, a2) = dyn.q, dyn.qd, dyn.qdd
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    g = symbolic.g
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    return [m2 * l2**2 * (a1 + a2) + m2 * l1 * l2 * c2 * (2 * a1 + a2) + (m1 + m2) * l1**2 * a1
            - m2 * l1 * l2 * s2 * w2**2 - 2 * m2 * l1 * l2 * s2 * w1 * w2 + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1,
            m2 * l1 * l2 * c2 * a1 + m2 * l1 * l2 * s2 * w1**2 + m2 * l2 * g * c12 + m2 * l2**2 * (a1 + a2)]


#: Programming Exercise, part 1: the numbers of the three-link arm (SI units).
PE_VALUES = {"l1": 0.5, "l2": 0.5, "m1": 4.6, "m2": 2.3, "m3": 1.0, "Ixx3": 0.05, "Iyy3": 0.1, "Izz3": 0.1, "g": 9.8}


