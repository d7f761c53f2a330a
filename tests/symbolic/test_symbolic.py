"""Closed-form dynamics: Craig's results, Newton-Euler == Lagrange, symbolic == numeric."""

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

import rne  # noqa: E402
from rne import Link  # noqa: E402
from rne import symbolic  # noqa: E402

l1, l2, l3, m1, m2, m3, g = sp.symbols("l1 l2 l3 m1 m2 m3 g", positive=True)
v1, v2, v3 = sp.symbols("v1 v2 v3", positive=True)
c1_, c2_ = sp.symbols("k1 k2", positive=True)        # Coulomb magnitudes
I1, I2 = sp.symbols("I1 I2", positive=True)
RNG = np.random.default_rng(6)


def planar2(**extra):
    """Sec. 6.7: point masses at the distal ends, MDH rows (0,0,0), (0,l1,0)."""
    return [Link(mass=m1, com=(l1, 0, 0), **extra), Link(a=l1, mass=m2, com=(l2, 0, 0), **extra)]


@pytest.fixture(scope="module")
def craig660():
    return symbolic.derive(planar2())


def eq660(dyn):
    """Craig's eq. 6.60, typed from the book."""
    (t1, t2), (d1, d2), (a1, a2) = dyn.q, dyn.qd, dyn.qdd
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    tau1 = (m2 * l2**2 * (a1 + a2) + m2 * l1 * l2 * c2 * (2 * a1 + a2) + (m1 + m2) * l1**2 * a1
            - m2 * l1 * l2 * s2 * d2**2 - 2 * m2 * l1 * l2 * s2 * d1 * d2
            + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1)
    tau2 = m2 * l1 * l2 * c2 * a1 + m2 * l1 * l2 * s2 * d1**2 + m2 * l2 * g * c12 + m2 * l2**2 * (a1 + a2)
    return sp.Matrix([tau1, tau2])


# ------------------------------------------------------------------ Craig's results
def test_eq_6_60_exactly(craig660):
    assert sp.simplify(craig660.tau - eq660(craig660)) == sp.zeros(2, 1)
    (t1, t2) = craig660.q
    c2 = sp.cos(t2)
    M = sp.Matrix([[l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2), l2**2 * m2 + l1 * l2 * m2 * c2],
                   [l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2]])                                    # eq. 6.61
    assert sp.simplify(craig660.M - M) == sp.zeros(2, 2)
    G = sp.Matrix([m2 * l2 * g * sp.cos(t1 + t2) + (m1 + m2) * l1 * g * sp.cos(t1), m2 * l2 * g * sp.cos(t1 + t2)])
    assert sp.simplify(craig660.G - G) == sp.zeros(2, 1)                                           # eq. 6.63
    assert craig660.F == sp.zeros(2, 1)


def test_book_notation(craig660):
    text = craig660.pretty()
    assert "c12" in text and "s2" in text and "sin(" not in text
    ab = craig660.abbreviate(craig660.G)
    assert sp.Symbol("c12") in ab.free_symbols and sp.Symbol("c1") in ab.free_symbols


def test_book_joint_names():
    links = [Link(theta=-sp.pi / 2, mass=m1, com=(0, l1, 0)), Link(alpha=-sp.pi / 2, joint="P", mass=m2)]
    text = symbolic.derive(links).pretty()
    theta_dd1, d_d2, d_dd2 = "\u03b8\u03081", "d\u03072", "d\u03082"
    assert theta_dd1 in text and d_d2 in text and d_dd2 in text and "q1" not in text
    assert "qdd1" in symbolic.derive(links).pretty(book=False)


def test_rp_arm_example_6_5():
    """Craig's RP arm (Example 6.5 / ex. 6.15): its Lagrange result by Newton-Euler."""
    links = [Link(theta=-sp.pi / 2, mass=m1, com=(0, l1, 0), inertia=sp.diag(0, 0, I1)),
             Link(alpha=-sp.pi / 2, joint="P", mass=m2, inertia=sp.diag(0, I2, 0))]
    dyn = symbolic.derive(links)
    (t1, d2), (t1d, d2d), (t1dd, d2dd) = dyn.q, dyn.qd, dyn.qdd
    book = sp.Matrix([(m1 * l1**2 + I1 + I2 + m2 * d2**2) * t1dd + 2 * m2 * d2 * d2d * t1d
                      + (m1 * l1 + m2 * d2) * g * sp.cos(t1),
                      m2 * d2dd - m2 * d2 * t1d**2 + m2 * g * sp.sin(t1)])
    assert symbolic.is_zero(dyn.tau - book)


def test_cartesian_frame_2_matches_example(craig660):
    """Craig's Cartesian form of the sec. 6.7 arm in frame {3} = frame {2} at the tip."""
    cart = craig660.cartesian(frame=2, axes="xy", tool=(l2, 0, 0))
    s2 = sp.sin(craig660.q[1])
    assert sp.simplify(cart.Mx - sp.Matrix([[m2 + m1 / s2**2, 0], [0, m2]])) == sp.zeros(2, 2)
    t1, t2 = craig660.q
    Gx = sp.Matrix([m1 * g * sp.cos(t1) / s2 + m2 * g * sp.sin(t1 + t2), m2 * g * sp.cos(t1 + t2)])
    assert symbolic.is_zero((cart.Gx - Gx) * s2)


def _check_cartesian(dyn, cart, values):
    """J^T (Mx xdd + Vx + Gx) == M qdd + V + G at a random state, xdd = J qdd + Jd qd."""
    q, qd, qdd = RNG.uniform(0.3, 1.2, (3, dyn.n))
    subs = {**values, **dict(zip(dyn.q, q)), **dict(zip(dyn.qd, qd)), **dict(zip(dyn.qdd, qdd))}
    ev = lambda X: np.array(X.xreplace(subs).evalf(), dtype=float)  # noqa: E731
    J = ev(cart.J)
    xdd = J @ qdd + ev(cart.Jd) @ qd
    lhs = J.T @ (ev(cart.Mx) @ xdd + ev(cart.Vx)[:, 0] + ev(cart.Gx)[:, 0])
    rhs = ev(dyn.M) @ qdd + ev(dyn.V)[:, 0] + ev(dyn.G)[:, 0]
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10)
    return q, J


def test_cartesian_base_frame_ex_6_6(craig660):
    cart = craig660.cartesian(frame=0, axes="xy", tool=(l2, 0, 0))
    values = {m1: 1.5, m2: 0.7, l1: 0.9, l2: 0.6, g: 9.81}
    q, J = _check_cartesian(craig660, cart, values)
    model = rne.Model.from_mdh([Link(mass=1.5, com=(0.9, 0, 0)), Link(a=0.9, mass=0.7, com=(0.6, 0, 0)),
                                Link(a=0.6)], gravity=(0, -9.81, 0))
    Jnum = rne.jacobian(model, np.r_[q, 0.0])[:2, :2]                     # frame {3} at the tip
    np.testing.assert_allclose(J, Jnum, atol=1e-12)


def test_cartesian_standard_dh_frames():
    """The same arm in standard DH: frame {2} is the tip frame, so no tool offset."""
    dyn = symbolic.derive([Link(a=l1, mass=m1), Link(a=l2, mass=m2)], convention="dh")
    cart = dyn.cartesian(frame=2, axes="xy")
    s2 = sp.sin(dyn.q[1])
    assert sp.simplify(cart.Mx - sp.Matrix([[m2 + m1 / s2**2, 0], [0, m2]])) == sp.zeros(2, 2)
    _check_cartesian(dyn, dyn.cartesian(frame=1, axes="xy", simplify=False), {m1: 1.5, m2: 0.7, l1: 0.9, l2: 0.6,
                                                                            g: 9.81})


def test_cartesian_nonplanar_tip_frame_ex_6_13():
    dyn = symbolic.derive([Link(mass=m1, com=(l1, 0, 0), viscous=v1),
                           Link(alpha=sp.pi / 2, a=l1, mass=m2, com=(l2, 0, 0), viscous=v2)], gravity=(0, 0, -g))
    cart = dyn.cartesian(frame=2, axes="yz", tool=(l2, 0, 0))
    _check_cartesian(dyn, cart, {m1: 1.5, m2: 0.7, l1: 0.9, l2: 0.6, g: 9.81, v1: 0.2, v2: 0.3})
    assert cart.Fx.free_symbols >= {v1, v2}


# ------------------------------------------------------------- Newton-Euler == Lagrange
ARMS = {
    # RP with friction (ex. 6.15)
    "RP": ([Link(mass=m1, com=(0, l1, 0), inertia=sp.diag(0, 0, I1), viscous=v1, coulomb=c1_),
            Link(alpha=-sp.pi / 2, joint="P", mass=m2, inertia=sp.diag(0, I2, 0), viscous=v2)], (0, -g, 0)),
    # PR, X0 upward (ex. 6.16)
    "PR": ([Link(joint="P", mass=m1, com=(0, 0, -l1), inertia=sp.diag(*sp.symbols("Ixx1 Iyy1 Izz1")),
                 viscous=v1),
            Link(alpha=sp.pi / 2, mass=m2, com=(l2, 0, 0), inertia=sp.diag(*sp.symbols("Ixx2 Iyy2 Izz2")),
                 viscous=v2, coulomb=(c1_, c2_))], (-g, 0, 0)),
    # 2R non-planar with viscous friction (ex. 6.5, 6.19)
    "2R-nonplanar": ([Link(mass=m1, com=(l1, 0, 0), viscous=v1),
                      Link(alpha=sp.pi / 2, a=l1, mass=m2, com=(l2, 0, 0), viscous=v2)], (0, 0, -g)),
    # float offsets and twists: round-off must not hide the agreement
    "RR-float": ([Link(theta=0.3, mass=m1, com=(l1, 0.1, 0), viscous=v1),
                  Link(alpha=1.1, a=l1, d=0.2, theta=-0.4, mass=m2, com=(l2, 0, 0.1), inertia=sp.diag(0.1, 0.2, 0.3))],
                 (0.1 * g, -g, 0.2 * g)),
    # RPR of Fig. 3.9 (ex. 6.9)
    "RPR": ([Link(mass=m1, inertia=sp.diag(*sp.symbols("Ixx1 Iyy1 Izz1")), viscous=v1),
             Link(alpha=sp.pi / 2, joint="P", mass=m2, viscous=v2),
             Link(d=l2, mass=m3, com=(0, 0, l3), inertia=sp.diag(*sp.symbols("Ixx3 Iyy3 Izz3")), viscous=v3)],
            (0, 0, -g)),
}


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_newton_euler_equals_lagrange(arm):
    links, grav = ARMS[arm]
    ne = symbolic.derive(links, gravity=grav, method="newton_euler")
    la = symbolic.derive(links, gravity=grav, method="lagrange")
    assert symbolic.is_zero(ne.tau - la.tau)
    assert symbolic.is_zero(ne.M - la.M) and symbolic.is_zero(ne.G - la.G)
    assert symbolic.is_zero(ne.V - ne.C * sp.Matrix(ne.qd))
    assert ne.F == la.F and any(e != 0 for e in ne.F)


def test_nonplanar_2r_closed_form():
    """Ex. 6.5: the non-planar arm's equations in a few lines, and their shape."""
    links, grav = ARMS["2R-nonplanar"]
    dyn = symbolic.derive(links, gravity=grav)
    (_, t2), (d1, d2), (a1, a2) = dyn.q, dyn.qd, dyn.qdd
    c2, s2 = sp.cos(t2), sp.sin(t2)
    tau = sp.Matrix([(m1 * l1**2 + m2 * (l1 + l2 * c2) ** 2) * a1 - 2 * m2 * l2 * s2 * (l1 + l2 * c2) * d1 * d2
                     + v1 * d1,
                     m2 * l2**2 * a2 + m2 * l2 * s2 * (l1 + l2 * c2) * d1**2 + m2 * g * l2 * c2 + v2 * d2])
    assert symbolic.is_zero(dyn.tau - tau)


def test_rectangular_solid_links_ex_6_2():
    """Ex. 6.2 / 6.20: the sec. 6.7 arm with box-shaped links, by both methods."""
    w1, w2, h1, h2 = sp.symbols("w1 w2 h1 h2", positive=True)
    links = [Link(mass=m1, com=(l1 / 2, 0, 0), inertia=symbolic.box(m1, l1, w1, h1)),
             Link(a=l1, mass=m2, com=(l2 / 2, 0, 0), inertia=symbolic.box(m2, l2, w2, h2))]
    ne, la = symbolic.derive(links), symbolic.derive(links, method="lagrange")
    assert symbolic.is_zero(ne.tau - la.tau)
    t2 = ne.q[1]
    M22 = m2 * (l2**2 + w2**2) / 12 + m2 * l2**2 / 4                    # Izz2 + m2 (l2/2)^2
    M12 = M22 + m2 * l1 * l2 * sp.cos(t2) / 2
    assert sp.simplify(ne.M[1, 1] - M22) == 0 and sp.simplify(ne.M[0, 1] - M12) == 0
    assert symbolic.cylinder(m1, l1, l2, axis="x")[0, 0] == m1 * l1**2 / 2


# ------------------------------------------------------------------ symbolic == numeric
def _numeric(links, convention, grav, values):
    num = lambda x: np.array(sp.Matrix(x).xreplace(values), dtype=float) if x is not None else None  # noqa: E731
    out = []
    for L in links:
        kw = {k: float(sp.sympify(getattr(L, k)).xreplace(values)) for k in
              ("a", "alpha", "d", "theta", "mass", "armature", "gear_ratio", "viscous")}
        cf = L.coulomb if isinstance(L.coulomb, tuple) else (L.coulomb, L.coulomb)
        out.append(Link(joint=L.joint, com=num(L.com).ravel(), inertia=num(L.inertia),
                        coulomb=tuple(float(sp.sympify(c).xreplace(values)) for c in cf), **kw))
    build = rne.Model.from_mdh if convention == "mdh" else rne.Model.from_dh
    return build(out, gravity=num(grav).ravel(), check_inertia=False)


Ixy, Ixz, Iyz = sp.symbols("Ixy Ixz Iyz")
FULL = sp.Matrix([[0.3, Ixy, Ixz], [Ixy, 0.4, Iyz], [Ixz, Iyz, 0.5]])
NUMERIC = {
    "planar2": (planar2(viscous=v1), "mdh"),
    "RP": (ARMS["RP"][0], "mdh"),
    "PR": (ARMS["PR"][0], "mdh"),
    "RPR": (ARMS["RPR"][0], "mdh"),
    # standard DH, full inertia tensors, armature through a gear, asymmetric Coulomb
    "dh-RP": ([Link(d=l1, alpha=sp.pi / 2, mass=m1, com=(0.1, -0.2, 0.05), inertia=FULL, armature=0.01,
                    gear_ratio=20, coulomb=(c1_, c2_)),
               Link(joint="P", a=l2, alpha=-sp.pi / 2, theta=sp.pi / 2, mass=m2, com=(-0.2, 0.1, 0.3),
                    inertia=FULL.T * 2, viscous=v2)], "dh"),
}
# a 3-DOF standard-DH arm with general twists, numeric offsets and full tensors
DH_RRP = [Link(d=l1, alpha=sp.pi / 2, mass=m1, com=(0.1, -0.2, 0.05), inertia=FULL, armature=0.01,
               gear_ratio=20, coulomb=(c1_, c2_)),
          Link(a=l2, alpha=-sp.pi / 3, theta=0.3, mass=m2, com=(-0.2, 0.1, 0.3), inertia=FULL.T * 2, viscous=v2),
          Link(joint="P", d=0.2, alpha=sp.pi / 2, mass=m3, com=(0.0, 0.1, -0.1), inertia=FULL / 3)]
VALUES = {l1: 0.7, l2: 0.5, l3: 0.3, m1: 2.0, m2: 1.3, m3: 0.8, g: 9.81, v1: 0.4, v2: 0.25, v3: 0.1,
          c1_: 0.3, c2_: 0.2, I1: 0.05, I2: 0.07, Ixy: 0.02, Ixz: -0.01, Iyz: 0.03,
          **{s: 0.1 * k for k, s in enumerate(sp.symbols("Ixx1 Iyy1 Izz1 Ixx2 Iyy2 Izz2 Ixx3 Iyy3 Izz3"), 1)}}


@pytest.mark.parametrize("arm", sorted(NUMERIC))
def test_symbolic_equals_rnea(arm):
    links, conv = NUMERIC[arm]
    grav = (0.3 * g, -0.5 * g, -g)
    dyn = symbolic.derive(links, convention=conv, gravity=grav)
    model = _numeric(links, conv, grav, VALUES)
    q, qd, qdd = RNG.normal(size=(3, 50, dyn.n))
    f = dyn.lambdify(values=VALUES)
    assert f.params == ()
    np.testing.assert_allclose(f(q, qd, qdd), rne.rnea(model, q, qd, qdd), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dyn.lambdify("M", VALUES)(q), rne.mass_matrix(model, q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dyn.lambdify("C", VALUES)(q, qd), rne.coriolis_matrix(model, q, qd),
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dyn.lambdify("G", VALUES)(q), rne.gravity_torques(model, q), rtol=1e-12, atol=1e-12)
    # one point with the parameters passed at call time
    fp = symbolic.to_function(dyn)
    args = [VALUES[s] for s in fp.params]
    np.testing.assert_allclose(fp(q[0], qd[0], qdd[0], *args), rne.rnea(model, q[0], qd[0], qdd[0]),
                               rtol=1e-12, atol=1e-12)


def test_unsimplified_matches_rnea():
    dyn = symbolic.derive(DH_RRP, convention="dh", gravity=(0, 0, -g), simplify=False)
    model = _numeric(DH_RRP, "dh", (0, 0, -g), VALUES)
    q, qd, qdd = RNG.normal(size=(3, 20, 3))
    np.testing.assert_allclose(dyn.lambdify(values=VALUES)(q, qd, qdd), rne.rnea(model, q, qd, qdd),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dyn.lambdify("M", VALUES)(q), rne.mass_matrix(model, q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dyn.lambdify("V", VALUES)(q, qd), rne.bias_torques(model, q, qd, gravity=(0, 0, 0))
                               - rne.friction_torques(model, qd), rtol=1e-12, atol=1e-12)
    C = dyn.lambdify("C", VALUES)(q, qd)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", C, qd), dyn.lambdify("V", VALUES)(q, qd),
                               rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ Coriolis matrix
def _skew(dyn):
    Md = sum((dyn.M.diff(qk) * qdk for qk, qdk in zip(dyn.q, dyn.qd)), sp.zeros(dyn.n, dyn.n))
    S = Md - 2 * dyn.C
    return S + S.T


def test_skew_2r(craig660):
    assert symbolic.is_zero(_skew(craig660))
    assert symbolic.is_zero(craig660.C * sp.Matrix(craig660.qd) - craig660.V)


def test_skew_3r():
    Izz = sp.symbols("Izz1:4", positive=True)
    links = [Link(mass=m1, com=(l1 / 2, 0, 0), inertia=sp.diag(0, 0, Izz[0])),
             Link(a=l1, mass=m2, com=(l2 / 2, 0, 0), inertia=sp.diag(0, 0, Izz[1])),
             Link(a=l2, mass=m3, com=(l3 / 2, 0, 0), inertia=sp.diag(0, 0, Izz[2]))]
    dyn = symbolic.derive(links)
    assert symbolic.is_zero(_skew(dyn))
    assert symbolic.is_zero(dyn.C * sp.Matrix(dyn.qd) - dyn.V)


# ------------------------------------------------------------------ compare (ex. 6.14)
def test_compare_accepts_the_book(craig660):
    report = symbolic.compare(craig660, eq660(craig660))
    assert report.ok and not report.errors and str(report) == "all equations agree"


def test_compare_finds_planted_errors(craig660):
    (t1, t2), (_, d2), (a1, _) = craig660.q, craig660.qd, craig660.qdd
    good = eq660(craig660)
    bad = sp.Matrix([
        good[0] + 2 * m2 * l1 * l2 * sp.sin(t2) * d2**2       # wrong sign of the centrifugal term
        - m2 * l2 * g * sp.cos(t1 + t2),                       # gravity term of link 2 missing
        good[1] - m2 * l2**2 * a1 + m2 * l1 * d2,              # qdd1 coefficient wrong, an extra qd2 term
    ])
    report = symbolic.compare(craig660, bad)
    assert not report
    found = {(e["joint"], e["term"]): e for e in report.errors}
    assert set(found) == {(1, d2**2), (1, g), (2, a1), (2, d2)}
    assert found[(2, d2)]["kind"] == "extra"
    assert found[(1, d2**2)]["kind"] == "wrong"
    assert sp.simplify(found[(1, d2**2)]["expected"] + found[(1, d2**2)]["got"]) == 0
    assert "tau1, term \u03b8\u03072**2: wrong" in str(report)


def test_compare_6_14_rp_arm():
    """Ex. 6.14: flag the wrong terms of a claimed RP equation (Example 6.5's arm)."""
    links = [Link(theta=-sp.pi / 2, mass=m1, com=(0, l1, 0)), Link(alpha=-sp.pi / 2, joint="P", mass=m2)]
    dyn = symbolic.derive(links)
    (t1, d2), (t1d, d2d), (t1dd, d2dd) = dyn.q, dyn.qd, dyn.qdd
    claim = [(m1 * l1**2 + m2 * d2**2) * t1dd + 2 * m2 * d2 * d2d * t1d + g * sp.cos(t1) * (m1 * l1 + m2 * d2),
             m2 * d2dd - m2 * d2 * t1d**2 + m2 * g * sp.cos(t1)]              # cos should be sin
    report = symbolic.compare(dyn, claim)
    assert [(e["joint"], e["term"], e["kind"]) for e in report.errors] == [(2, g, "wrong")]


# ------------------------------------------------------------------ argument checks
def test_bad_arguments():
    with pytest.raises(ValueError, match="convention"):
        symbolic.derive(planar2(), convention="xyz")
    with pytest.raises(ValueError, match="method"):
        symbolic.derive(planar2(), method="kane")
    with pytest.raises(ValueError, match="gravity"):
        symbolic.derive(planar2(), gravity=(0, -g))
    with pytest.raises(TypeError, match="gravity"):
        symbolic.derive(planar2(), gravity=9.81)
    with pytest.raises(TypeError, match="links"):
        symbolic.derive([planar2()[0], "link"])
    with pytest.raises(ValueError, match="joint"):
        symbolic.derive([Link(joint="S")])
    with pytest.raises(ValueError, match="links"):
        symbolic.derive([])


def test_bad_cartesian_and_compare_arguments(craig660):
    with pytest.raises(ValueError, match="axes"):
        craig660.cartesian(axes="xyz")
    with pytest.raises(ValueError, match="axes"):
        craig660.cartesian(axes="xw")
    with pytest.raises(ValueError, match="frame"):
        craig660.cartesian(frame=5)
    with pytest.raises(ValueError, match="singular"):
        craig660.cartesian(axes="xz")
    with pytest.raises(ValueError, match="candidate"):
        symbolic.compare(craig660, [0])
    with pytest.raises(TypeError, match="dyn"):
        symbolic.compare("tau", [0, 0])


def test_import_rne_does_not_import_sympy():
    import os
    import pathlib
    import subprocess
    import sys

    root = str(pathlib.Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    code = "import sys, rne; assert 'sympy' not in sys.modules; from rne import symbolic; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=root)
    assert out.stdout.strip() == "ok", out.stderr
