"""rne.exercises.closed_forms: the closed-form exercises against Pinocchio, hand derivations and the book.

The references are written here by hand (d'Alembert sums, closed forms typed
from the book or derived on paper, Pinocchio), never rne's own printed digits.
"""

import numpy as np
import pytest

import rne
from rne import exercises

from conftest import rel_err as rel


sp = None


@pytest.fixture(scope="module")
def sym():
    global sp
    sp = pytest.importorskip("sympy")
    from rne import symbolic

    return symbolic


def S(names):
    return sp.symbols(names, positive=True)


def random_values(name, rng):
    """Random SI values for the symbols of an exercise's arm; moments of inertia in [0.2, 0.3] (physical)."""
    links, gravity = exercises.symbolic_arm(name)
    params = set().union(*(sp.sympify(getattr(k, f)).free_symbols for k in links
                           for f in ("a", "alpha", "d", "theta", "mass", "viscous")),
                         *(sp.Matrix(k.com).free_symbols for k in links),
                         *(sp.Matrix(k.inertia).free_symbols for k in links if k.inertia is not None),
                         sp.Matrix(gravity).free_symbols)
    out = {}
    for p in sorted(params, key=str):
        name = str(p)
        out[name] = 9.81 if name == "g" else rng.uniform(0.2, 0.3) if name.startswith("I") else rng.uniform(0.3, 1.5)
    return out


@pytest.mark.parametrize("name", ["6.2", "6.3", "6.5", "6.8", "6.9", "6.15", "6.16", "6.20", "PE"])
def test_closed_forms_against_pinocchio(sym, name, rng):
    pin = pytest.importorskip("pinocchio")
    dyn = exercises.closed_form(name)
    values = random_values(name, rng)
    model = exercises.numeric_model(name, values)
    f = dyn.lambdify("tau", {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()})
    F = dyn.lambdify("F", {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()})
    pm = rne.urdf.to_pinocchio(model)
    data = pm.createData()
    for _ in range(20):
        q, qd, qdd = (rng.uniform(-2, 2, dyn.n) for _ in range(3))
        rigid = pin.rnea(pm, data, q, qd, qdd)
        assert rel(f(q, qd, qdd) - F(q, qd, qdd), rigid) < 1e-12
        assert rel(f(q, qd, qdd), rne.rnea(model, q, qd, qdd)) < 1e-12


def test_6_8_data_as_given(sym, rng):
    """6.8 as printed: a tensor on link 1 about joint 1's axis, a point mass m2; M11 = Izz1 + m2 (l1 + l2 c2)^2."""
    dyn = exercises.closed_form("6.8")
    (t1, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m1, m2, Izz1 = S("l1 l2 m1 m2 Izz1")
    g, r, s2 = sym.g, l1 + l2 * sp.cos(t2), sp.sin(t2)
    M = sp.diag(Izz1 + m2 * r**2, m2 * l2**2)
    V = sp.Matrix([-2 * m2 * r * l2 * s2 * w1 * w2, m2 * r * l2 * s2 * w1**2])
    G = sp.Matrix([0, m2 * g * l2 * sp.cos(t2)])
    assert sym.is_zero(dyn.M - M) and sym.is_zero(dyn.V - V) and sym.is_zero(dyn.G - G)
    assert not dyn.tau.has(m1)
    # the closed form against rne's mass matrix of the arm built here, and of numeric_model
    values = dict(l1=0.7, l2=0.5, m2=1.2, Ixx1=0.01, Iyy1=0.09, Izz1=0.085)
    arm = rne.Model.from_mdh([rne.Link(inertia=np.diag([0.01, 0.09, 0.085])),
                              rne.Link(a=0.7, alpha=np.pi / 2, mass=1.2, com=(0.5, 0, 0))], gravity=(0, 0, -9.81))
    subs = {sp.Symbol(k, positive=True): v for k, v in values.items()}
    fM = sp.lambdify([t1, t2], M.xreplace(subs))
    fM_other = sp.lambdify([t1, t2], exercises.closed_form("6.8", other=True).M.xreplace({**subs, m1: 2.0}))
    model = exercises.numeric_model("6.8", {**values, "g": 9.81})
    other = rne.Model.from_mdh([rne.Link(mass=2.0, com=(0.35, 0, 0), inertia=np.diag([0.01, 0.09, 0.085])),
                                rne.Link(a=0.7, alpha=np.pi / 2, mass=1.2, com=(0.5, 0, 0))], gravity=(0, 0, -9.81))
    for _ in range(20):
        q = rng.uniform(-3, 3, 2)
        assert rel(np.array(fM(*q), float), rne.mass_matrix(arm, q)) < 1e-13
        assert rel(rne.mass_matrix(model, q), rne.mass_matrix(arm, q)) < 1e-13
        assert np.isclose(rne.mass_matrix(arm, q)[0, 0], 0.085 + 1.2 * (0.7 + 0.5 * np.cos(q[1])) ** 2, rtol=1e-14)
        # the other reading: m1 at l1/2 adds m1 l1^2 / 4 to M11
        assert rel(np.array(fM_other(*q), float), rne.mass_matrix(other, q)) < 1e-13
        assert np.isclose(rne.mass_matrix(other, q)[0, 0] - rne.mass_matrix(arm, q)[0, 0], 2.0 * 0.7**2 / 4, rtol=1e-12)
    text = "\n".join(exercises.report("6.8"))
    assert "M11 = Izz1 + m2 (l1 + l2 c2)^2 (identical)" in text
    assert "Remark, the other reading" in text and "M11 = Izz1 + m1 l1^2/4 + m2 (l1 + l2 c2)^2 (identical" in text
    assert "checked: identical" in "\n".join(exercises.report("6.10"))


def test_6_16_both_readings(sym, rng):
    """6.16: the reading used, 2P_C2 = l2 X2, and the other one, 2P_C2 = 0, where gravity does no work."""
    dyn, other = exercises.closed_form("6.16"), exercises.closed_form("6.16", other=True)
    (_, t2), (_, w2), (b1, a2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l2, Izz2 = S("m1 m2 l2 Izz2")
    c2, s2, g = sp.cos(t2), sp.sin(t2), sym.g
    used = [(m1 + m2) * b1 + m2 * l2 * c2 * a2 - m2 * l2 * s2 * w2**2,
            m2 * l2 * c2 * b1 + (m2 * l2**2 + Izz2) * a2 - m2 * g * l2 * s2]
    assert sym.compare(dyn, used).ok
    assert sym.compare(other, [(m1 + m2) * b1, Izz2 * a2]).ok
    assert sym.is_zero(other.G) and not sym.is_zero(dyn.G)
    # numerically, on the arms built here: X0 up, the carriage slides along the horizontal Z0
    I1, I2 = np.diag([0.1, 0.12, 0.05]), np.diag([0.012, 0.03, 0.04])
    for com2, dynamics in (((0.45, 0, 0), dyn), ((0, 0, 0), other)):
        arm = rne.Model.from_mdh([rne.Link(joint="P", mass=6.0, com=(0, 0, -0.2), inertia=I1),
                                  rne.Link(alpha=np.pi / 2, mass=2.0, com=com2, inertia=I2)], gravity=(-9.81, 0, 0))
        values = {sp.Symbol(k, positive=True): v for k, v in dict(m1=6.0, m2=2.0, l1=0.2, l2=0.45, Ixx1=0.1, Iyy1=0.12,
                                                                   Izz1=0.05, Ixx2=0.012, Iyy2=0.03, Izz2=0.04).items()}
        f = dynamics.lambdify("tau", {**values, g: 9.81})
        q, qd, qdd = (rng.uniform(-2, 2, (50, 2)) for _ in range(3))
        assert rel(f(q, qd, qdd), rne.rnea(arm, q, qd, qdd)) < 1e-12
        if com2 == (0, 0, 0):
            assert np.max(np.abs(rne.gravity_torques(arm, q))) < 1e-12
    text = "\n".join(exercises.report("6.16"))
    assert "^2P_C2 = l2 X2" in text and "Remark, the other reading of the data: ^2P_C2 = 0" in text
    assert "so G = 0 and V = 0 (identically)" in text


def test_6_3_structure_and_lagrange(sym):
    ne = exercises.closed_form("6.3")
    lg = exercises.closed_form("6.3", method="lagrange", simplify=False)
    assert sym.is_zero(ne.M - lg.M) and sym.is_zero(ne.V - lg.V) and sym.is_zero(ne.G - lg.G)
    assert ne.G[0] == 0 and ne.M[0, 1] == 0 and ne.M[0, 2] == 0
    q1, q2, q3 = ne.q
    M11 = ne.M[0, 0]
    assert not M11.has(q1) and M11.has(q2) and M11.has(q3)
    assert {str(s) for s in M11.free_symbols} >= {"w1", "w2", "w3", "h2", "h3"}
    assert "h1" not in {str(s) for s in M11.free_symbols}          # link 1 turns about its height axis Z1


def test_programming_exercise_part_1(sym):
    """The three-link planar arm = sec. 6.7's arm with m2 -> m2 + m3, plus link 3's Izz3 turning at phi3'."""
    dyn = exercises.closed_form("PE")
    (t1, t2, _), (w1, w2, _) = dyn.q, dyn.qd
    l1, l2, m1, m2, m3, Izz3 = S("l1 l2 m1 m2 m3 Izz3")
    g, mu = sym.g, m2 + m3
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    M2 = sp.Matrix([[mu * l2**2 + 2 * mu * l1 * l2 * c2 + (m1 + mu) * l1**2, mu * l2**2 + mu * l1 * l2 * c2],
                    [mu * l2**2 + mu * l1 * l2 * c2, mu * l2**2]])
    M = sp.diag(M2, 0) + Izz3 * sp.ones(3, 3)
    V = sp.Matrix([-mu * l1 * l2 * s2 * w2**2 - 2 * mu * l1 * l2 * s2 * w1 * w2, mu * l1 * l2 * s2 * w1**2, 0])
    G = sp.Matrix([mu * l2 * g * c12 + (m1 + mu) * l1 * g * c1, mu * l2 * g * c12, 0])
    assert sym.is_zero(dyn.M - M) and sym.is_zero(dyn.V - V) and sym.is_zero(dyn.G - G)
    assert not dyn.M.has(sp.Symbol("Ixx3", positive=True))


def test_6_20_lagrange_is_eq_6_60(sym):
    lg = exercises.closed_form("6.20", method="lagrange")
    (t1, t2), (w1, w2), (a1, a2) = lg.q, lg.qd, lg.qdd
    l1, l2, m1, m2 = S("l1 l2 m1 m2")
    c1, c2, s2, c12 = sp.cos(t1), sp.cos(t2), sp.sin(t2), sp.cos(t1 + t2)
    g = sym.g
    book = [m2 * l2**2 * (a1 + a2) + m2 * l1 * l2 * c2 * (2 * a1 + a2) + (m1 + m2) * l1**2 * a1
            - m2 * l1 * l2 * s2 * w2**2 - 2 * m2 * l1 * l2 * s2 * w1 * w2 + m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1,
            m2 * l1 * l2 * c2 * a1 + m2 * l1 * l2 * s2 * w1**2 + m2 * l2 * g * c12 + m2 * l2**2 * (a1 + a2)]
    assert sym.compare(lg, book).ok and sym.compare(lg, exercises.eq_6_60()).ok


def test_6_19_lagrange_equals_newton_euler_and_hand(sym):
    lg, ne = exercises.closed_form("6.5", method="lagrange"), exercises.closed_form("6.5")
    assert sym.is_zero(lg.tau - ne.tau)
    (_, t2), (w1, w2), (a1, a2) = ne.q, ne.qd, ne.qdd
    l1, l2, m1, m2, v1, v2 = S("l1 l2 m1 m2 v1 v2")
    r = l1 + l2 * sp.cos(t2)                       # horizontal distance of m2 from joint 1's axis
    s2 = sp.sin(t2)
    hand = [(m1 * l1**2 + m2 * r**2) * a1 - 2 * m2 * r * l2 * s2 * w1 * w2 + v1 * w1,
            m2 * l2**2 * a2 + m2 * r * l2 * s2 * w1**2 + m2 * sym.g * l2 * sp.cos(t2) + v2 * w2]
    assert sym.compare(ne, hand).ok


def test_6_6_base_frame(sym, rng):
    cart = exercises.cartesian_form("6.6")
    Mx, Vx, Gx = exercises.base_frame_6_6()
    assert sym.is_zero(cart.Mx - Mx) and sym.is_zero(cart.Vx - Vx) and sym.is_zero(cart.Gx - Gx)
    # numerically against the definition with the base-frame Jacobian written by hand
    l1, l2, m1, m2, g = 0.8, 0.6, 3.0, 1.5, 9.81
    dyn = exercises.closed_form("6.20")
    subs = {**dict(zip(S("l1 l2 m1 m2"), (l1, l2, m1, m2))), sym.g: g}
    args = [*dyn.q, *dyn.qd]
    fV = sp.lambdify(args, cart.Vx.xreplace(subs))
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        q[1] = rng.uniform(0.3, 2.8)
        t1, t12, w1, w12 = q[0], q.sum(), qd[0], qd.sum()
        J = np.array([[-l1 * np.sin(t1) - l2 * np.sin(t12), -l2 * np.sin(t12)],
                      [l1 * np.cos(t1) + l2 * np.cos(t12), l2 * np.cos(t12)]])
        Jd = np.array([[-l1 * np.cos(t1) * w1 - l2 * np.cos(t12) * w12, -l2 * np.cos(t12) * w12],
                       [-l1 * np.sin(t1) * w1 - l2 * np.sin(t12) * w12, -l2 * np.sin(t12) * w12]])
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        M = np.array([[l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2), l2**2 * m2 + l1 * l2 * m2 * c2],
                      [l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2]])
        V = np.array([-m2 * l1 * l2 * s2 * qd[1] ** 2 - 2 * m2 * l1 * l2 * s2 * qd[0] * qd[1],
                      m2 * l1 * l2 * s2 * qd[0] ** 2])
        Ji = np.linalg.inv(J)
        assert rel(np.ravel(fV(*q, *qd)), Ji.T @ (V - M @ Ji @ Jd @ qd)) < 1e-11


@pytest.mark.parametrize("name", ["6.10", "6.13"])
def test_6_10_6_13_against_rne(sym, name, rng):
    cart = exercises.cartesian_form(name)
    dyn = exercises.closed_form(name)
    values = random_values(name, rng)
    subs = {sp.Symbol(k, positive=True) if k != "g" else sym.g: v for k, v in values.items()}
    args = [*dyn.q, *dyn.qd]
    f = {k: sp.lambdify(args, getattr(cart, k).xreplace(subs)) for k in ("Mx", "Vx", "Gx", "Fx")}
    model = exercises.numeric_model(name, values)
    for _ in range(10):
        q, qd = rng.uniform(-2.5, 2.5, 2), rng.uniform(-2, 2, 2)
        frame = 2 if name == "6.10" else "tool"
        Mx, Vx, Gx = rne.cartesian_dynamics(model, q, qd, frame=frame, axes="yz", tool=(values["l2"], 0, 0))
        assert rel(np.array(f["Mx"](*q, *qd), float), Mx) < 1e-11
        assert rel(np.ravel(f["Gx"](*q, *qd)), Gx) < 1e-11
        # rne's Vx carries friction (Fx) with the velocity terms
        assert rel(np.ravel(f["Vx"](*q, *qd)) + np.ravel(f["Fx"](*q, *qd)), Vx) < 1e-11


def test_6_14_wrong_terms(sym):
    res = exercises.check_6_14()
    dyn = res["dyn"]
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, d1, l1 = S("m1 m2 d1 l1")
    g = sym.g
    c1, s1 = sp.cos(t1), sp.sin(t1)
    # the wrong terms, found by hand (dimensions and structure)
    wrong = [m1 * d2 * a1 + g * c1 * m1 * d2 * w1 + g * c1 * m2 * u2, m1 * b2 - m1 * d1 * u2 + m2 * d2 * g * s1]
    assert all(sp.expand(a - b) == 0 for a, b in zip(res["wrong"], wrong))
    # the true equations of the point-mass RP arm (Example 6.5 with no moments of inertia)
    true = [(m1 * l1**2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1 + (m1 * l1 + m2 * d2) * g * c1,
            m2 * b2 - m2 * d2 * w1**2 + m2 * g * s1]
    assert sym.compare(dyn, true).ok and res["agrees"]
    # compare() flags exactly the motion terms of the hand-found wrong terms
    flagged = {(e["joint"], e["term"]) for e in res["comparison"].errors}
    assert flagged == {(1, a1), (1, g * w1), (1, g * u2), (2, b2), (2, u2), (2, g)}
    dims = {(t["joint"], t["term"]): t["dimension"] for t in res["terms"]}
    assert dims[(1, m1 * d2 * a1)] == (1, 1, -2) and dims[(2, -m1 * d1 * u2)] == (1, 2, -1)
    assert dims[(1, 2 * m2 * d2 * u2 * w1)] == (1, 2, -2) and dims[(2, m2 * g * s1)] == (1, 1, -2)


def test_6_15_steps_reach_example_6_5(sym):
    steps = exercises.steps_6_15()
    dyn = exercises.closed_form("6.15")
    (t1, d2), (w1, u2), (a1, b2) = dyn.q, dyn.qd, dyn.qdd
    m1, m2, l1, Izz1, Iyy2 = S("m1 m2 l1 Izz1 Iyy2")
    g = sym.g
    book = sp.Matrix([(m1 * l1**2 + Izz1 + Iyy2 + m2 * d2**2) * a1 + 2 * m2 * d2 * u2 * w1
                      + (l1 * m1 + d2 * m2) * g * sp.cos(t1), m2 * b2 - m2 * d2 * w1**2 + m2 * g * sp.sin(t1)])
    assert sym.is_zero(steps.tau - book)
    assert sym.is_zero(sp.Matrix(exercises.example_6_5()) - book)
    # by hand: the slider's frame turns at thd1 about Y2, and its origin has the Coriolis 2 dd2 thd1
    assert sym.is_zero(steps.outward[1]["w"] - sp.Matrix([0, w1, 0]))
    assert sym.is_zero(steps.outward[1]["vd"][0] - (g * sp.cos(t1) + d2 * a1 + 2 * u2 * w1))
    assert len(steps.outward) == len(steps.inward) == 2


def test_6_17_skew(sym):
    for name in ("6.20", "6.3"):
        res = exercises.skew_6_17(name)
        assert res["skew"] and res["matches"] and res["CqdV"]
    # a C with C qd = V whose Mdot - 2C is NOT skew (sec. 6.7's arm), though qd^T (Mdot - 2C) qd = 0
    dyn = exercises.closed_form("6.20")
    (_, t2), (w1, w2) = dyn.q, dyn.qd
    l1, l2, m2 = S("l1 l2 m2")
    h = m2 * l1 * l2 * sp.sin(t2)
    C_other = sp.Matrix([[0, -h * (2 * w1 + w2)], [h * w1, 0]])
    assert sym.is_zero(C_other * sp.Matrix([w1, w2]) - dyn.V)
    N = exercises.skew_6_17("6.20")["Mdot"] - 2 * C_other
    assert not sym.is_zero(N + N.T)
    assert sym.is_zero(sp.Matrix([w1, w2]).T * N * sp.Matrix([w1, w2]))


# ------------------------------------------------------------------ the reports
