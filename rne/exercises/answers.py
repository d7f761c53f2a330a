"""The answers as printable lines, as ``rne exercise ID`` prints them: one report per exercise, the
list `EXERCISES` and `report`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import inertia, models
from ..dynamics import friction_torques, mass_matrix
from ..model import Link, Model
from .closed_forms import (_ARM_OF, _CARTESIAN, ARMS, OTHER_READINGS, PE_VALUES, _key, _symbolic, base_frame_6_6,
                           cartesian_form, check_6_14, closed_form, eq_6_60, example_6_5, skew_6_17, steps_6_15)
from .motion import _fmt, matlab_6a, matlab_6b, matlab_6c, one_link_6_12, programming_exercise, table_memory, verdicts


def _book(dyn, X):
    _, symbolic = _symbolic()
    return symbolic.abbreviate(X, dyn.q).xreplace(dyn.book_symbols())


def _entries(dyn, name, X, symmetric=False, indent="  "):
    B = _book(dyn, X)
    lines = []
    for i in range(B.rows):
        for j in range(B.cols):
            if symmetric and j < i:
                continue
            label = f"{name}{i + 1}" if B.cols == 1 else f"{name}{i + 1}{j + 1}"
            lines.append(f"{indent}{label} = {B[i, j]}")
    return lines


def _equations(dyn, friction=False):
    """M (upper triangle), V, G (and F) of a Dynamics, in book notation."""
    head = "tau = M(q) qdd + V(q, qd) + G(q)" + (" + F(qd)" if friction else "") + \
        "  (c1 = cos θ1, s12 = sin(θ1 + θ2), θ̇1 = dθ1/dt, d2 for a sliding joint; M symmetric, upper triangle shown):"
    lines = [head] + _entries(dyn, "M", dyn.M, symmetric=True) + _entries(dyn, "V", dyn.V) + _entries(dyn, "G", dyn.G)
    if friction:
        lines += _entries(dyn, "F", dyn.F)
    return lines


def _arm_line(name):
    return "Arm: " + ARMS[_ARM_OF.get(name, name)]


def _report_6_1():
    m, r, h = 1.0, 1.0, 1.0
    I = inertia.cylinder(m, r, h, axis="z")
    return ["6.1: right circular cylinder (mass m, radius r, height h, axis Z) about its centre of mass:",
            "Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12, products zero",
            "(axis along X or Y: m r^2 / 2 moves to that diagonal place; any other direction: R I R^T)",
            f"for m = 1 kg, r = h = 1 m: diag{_fmt(np.diag(I))} kg m^2"]


def _report_6_2():
    sp, symbolic = _symbolic()
    ne, lg = closed_form("6.2"), closed_form("6.2", method="lagrange")
    same = symbolic.is_zero(ne.tau - lg.tau)
    return (["6.2: the two-link arm of sec. 6.7 with rectangular-solid links, by Newton-Euler",
             _arm_line("6.2"), "(link inertia about the centre of mass: diag(m(w^2+h^2), m(l^2+h^2), m(l^2+w^2)) / 12)"]
            + _equations(ne)
            + [f"Lagrange's equations give the same: {'identical' if same else 'DIFFERENT'} term by term",
               "With point masses at the distal ends (w = h = 0, centre of mass at l instead of l/2) "
               "this is eq. 6.60."])


def _report_6_3():
    dyn = closed_form("6.3")
    M11 = dyn.M[0, 0]
    names = sorted((str(s) for s in M11.free_symbols if str(s)[0] in "wh"), key=lambda s: (s[1:], s))
    angles = [f"θ{k + 1}" for k, q in enumerate(dyn.q) if M11.has(q)]
    zero = [f"M1{j + 1}" for j in (1, 2) if dyn.M[0, j] == 0]
    return (["6.3: the three-link arm of Exercise 3.3 with rectangular-solid links, by Newton-Euler",
             _arm_line("6.3")] + _equations(dyn)
            + ["Structure: " + ", ".join(
                (["G1 = 0 (gravity is along joint 1's axis)"] if dyn.G[0] == 0 else [])
                + ([f"{' = '.join(zero)} = 0 (joint 1 moves every point normal to the vertical plane of the arm, "
                    "joints 2 and 3 within it, and the solids' principal axes lie along the link frames)"]
                   if len(zero) == 2 else [])
                + [f"M11 depends on {', '.join(angles)} and on {', '.join(names)} "
                   "(the moment of the arm about the vertical axis)"]),
               "(Lagrange's equations give the same M, V, G: notebook 02. The planar reading of the arm, all "
               "three axes parallel, is worked there too, as an extra.)"])


def _report_6_4():
    lines = ["6.4: Newton-Euler (Craig eqs. 6.45-6.53) when joint i+1 slides (prismatic, variable d_{i+1}):",
             "  ^{i+1}ω_{i+1} = ^{i+1}_iR ^iω_i",
             "  ^{i+1}ω̇_{i+1} = ^{i+1}_iR ^iω̇_i",
             "  ^{i+1}v̇_{i+1} = ^{i+1}_iR (^iω̇_i × ^iP_{i+1} + ^iω_i × (^iω_i × ^iP_{i+1}) + ^iv̇_i)"
             " + 2 ^{i+1}ω_{i+1} × ḋ_{i+1} ^{i+1}Ẑ_{i+1} + d̈_{i+1} ^{i+1}Ẑ_{i+1}",
             "  ^{i+1}v̇_C, ^{i+1}F, ^{i+1}N (6.48-6.50) and the inward iteration ^if_i, ^in_i (6.51-6.52): unchanged",
             "  τ_i = ^if_i^T ^iẐ_i (the actuator pushes: a force along the axis) instead of ^in_i^T ^iẐ_i"]
    try:
        st = steps_6_15()
    except ImportError:
        return lines
    _, symbolic = _symbolic()
    book = st.book_symbols()
    vd = symbolic.abbreviate(st.outward[1]["vd"], st.q).xreplace(book)
    return lines + [f"For 6.15's RP arm (joint 2 slides) rne's recursion gives ^2v̇2 = {list(vd)}",
                    "(gravity as a base acceleration: the 2 ḋ2 θ̇1 term is the Coriolis term above)"]


def _report_6_5():
    return (["6.5: the non-planar two-link arm of Fig. 6.8, point masses, viscous friction, by Newton-Euler",
             _arm_line("6.5")] + _equations(closed_form("6.5"), friction=True))


def _cartesian_lines(name):
    sp, _ = _symbolic()
    frame, axes, what = _CARTESIAN[name]
    cart, dyn = cartesian_form(name), closed_form(_ARM_OF[name])
    lines = ["Cartesian form F = Mx(q) Ẍ + Vx(q, qd) + Gx(q)" + (" + Fx(qd)" if any(cart.Fx) else "")
             + f" (Craig 6.99-6.101) for the tip l2 X2, written in {what}; rows {', '.join(axes)}:",
             "  J = " + str(_book(dyn, cart.J).tolist())]
    lines += _entries(dyn, "Mx", cart.Mx, symmetric=True) + _entries(dyn, "Vx", cart.Vx) + _entries(dyn, "Gx", cart.Gx)
    if any(cart.Fx):
        lines += _entries(dyn, "Fx", cart.Fx)
    return lines


def _report_6_6():
    sp, symbolic = _symbolic()
    cart, dyn = cartesian_form("6.6"), closed_form("6.20")
    Mx, Vx, Gx = base_frame_6_6()
    same = all(symbolic.is_zero(sp.Matrix(a) - b) for a, b in ((cart.Mx, Mx), (cart.Vx, Vx), (cart.Gx, Gx)))
    (w1, w2) = _book(dyn, sp.Matrix(dyn.qd))
    return (["6.6: Cartesian dynamics of sec. 6.7's two-link arm in the base frame", _arm_line("6.6")]
            + _cartesian_lines("6.6")
            + ["In compact form, with u = (c12, s12) the direction of link 2 and E the identity:",
               "  Mx = m2 E + m1/s2**2 u u^T",
               f"  Vx = m1/s2**2 (l1*c2*{w1}**2 + l2*({w1} + {w2})**2) u",
               "  Gx = m2 g Ŷ0 + m1 g c1/s2 u",
               f"  ({'identical to the derived forms' if same else 'DIFFERENT from the derived forms'}; m2 has no "
               "velocity term in the base frame: the tip mass alone needs only m2 Ẍ + m2 g Ŷ0, while link 1's "
               "mass is reached only through link 2, along u)"])


def _report_6_7():
    t = table_memory()
    return ["6.7: tabulating a 3-joint arm with 16 levels for each q, qd, qdd "
            "(one location per number, a general arm):",
            f"tau(q, qd, qdd) directly: 3 * 16^9 = {t['tau']:.3e} locations",
            f"M(q), B(q), C(q), G(q) over q only: 16^3 * {t['per_cell']} = {t['structured']} locations "
            "(M symmetric: 6, B: 9, C: 9, G: 3 numbers per cell)",
            "M, B, C do not depend on θ1 (turning the whole arm about joint 1's fixed axis changes no kinetic "
            f"energy): 16^2 * 24 + 16^3 * 3 = {t['reduced']} locations",
            f"and when gravity is along joint 1's axis G does not either: 16^2 * 27 = {t['reduced_axial_gravity']}"]


def _remark_lines(name, dyn, other):
    """The entries of M, V, G that the second reading of arm ``name`` changes, in book notation."""
    _, symbolic = _symbolic()
    lines = [f"Remark, the other reading of the data: {OTHER_READINGS[name]}. It changes"]
    for what in "MVG":
        X, Y = getattr(dyn, what), getattr(other, what)
        for i in range(X.rows):
            for j in range(X.cols):
                if (what != "M" or j >= i) and not symbolic.is_zero(X[i, j] - Y[i, j]):
                    label = f"{what}{i + 1}" + (f"{j + 1}" if X.cols > 1 else "")
                    lines.append(f"  {label} = {_book(other, Y[i:i + 1, j:j + 1])[0]}  (instead of "
                                 f"{_book(dyn, X[i:i + 1, j:j + 1])[0]})")
    return lines


def _report_6_8():
    sp, symbolic = _symbolic()
    dyn, other = closed_form("6.8"), closed_form("6.8", other=True)
    l1, l2, m1, m2, Izz1 = sp.symbols("l1 l2 m1 m2 Izz1", positive=True)
    r = l1 + l2 * sp.cos(dyn.q[1])
    compact = symbolic.is_zero(dyn.M[0, 0] - (Izz1 + m2 * r**2))
    alt = symbolic.is_zero(other.M[0, 0] - (Izz1 + m1 * l1**2 / 4 + m2 * r**2))
    return (["6.8: two-link arm, inertia tensor on link 1, point mass on link 2, gravity opposite Z1",
             _arm_line("6.8")] + _equations(dyn)
            + [f"that is M11 = Izz1 + m2 (l1 + l2 c2)^2 ({'identical' if compact else 'DIFFERENT'}): m2 turns about "
               "joint 1's axis at the radius l1 + l2 c2, and link 1 adds its moment about that axis. Only Izz1 of "
               "link 1's tensor reaches the actuators: link 1 turns about Z1 alone (Ixx1, Iyy1 load joint 1's "
               "bearing)."]
            + _remark_lines("6.8", dyn, other)
            + [f"  i.e. M11 = Izz1 + m1 l1^2/4 + m2 (l1 + l2 c2)^2 ({'identical' if alt else 'DIFFERENT'}; the "
               "parallel-axis theorem). V and G do not change: link 1 turns about a fixed vertical axis."])


def _report_6_9():
    return (["6.9: the RPR arm of Fig. 3.9 (one sliding joint), tensors on links 1 and 3, point mass on link 2, "
             "viscous friction", _arm_line("6.9")] + _equations(closed_form("6.9"), friction=True)
            + ["G = 0: every centre of mass moves in a horizontal plane."])


def _report_6_10():
    sp, symbolic = _symbolic()
    frame, axes, _ = _CARTESIAN["6.10"]
    l1, l2, m1, Izz1 = sp.symbols("l1 l2 m1 Izz1", positive=True)
    used = cartesian_form("6.10")
    other = closed_form("6.10", other=True).cartesian(frame=frame, axes=axes, tool=(l2, 0, 0))
    shift = {Izz1: Izz1 + m1 * l1**2 / 4}
    same = all(symbolic.is_zero(getattr(other, k) - getattr(used, k).xreplace(shift)) for k in ("Mx", "Vx", "Gx"))
    return (["6.10: Cartesian dynamics of 6.8's arm in frame {2}", _arm_line("6.10")] + _cartesian_lines("6.10")
            + ["The X2 row is left out: the tip cannot move along link 2 (J's x row is zero), so y and z are "
               "the two Cartesian coordinates.",
               f"Remark, the other reading of 6.8's data ({OTHER_READINGS['6.8']}): Izz1 becomes "
               f"Izz1 + m1 l1^2/4 everywhere above ({'checked: identical' if same else 'NOT so'} to the Cartesian "
               "form derived for that arm)."])


def _report_6_11():
    Im, Izz, eta = 0.01, 1.0, 100.0
    arm = Model.from_mdh([Link(mass=1.0, inertia=np.diag([0.5, 0.5, Izz]), armature=Im, gear_ratio=eta)])
    at_joint = mass_matrix(arm, [0.0])[0, 0]
    return ["6.11: a link of inertia I about its axis driven through a gear ratio eta by a rotor Im:",
            "seen from the motor shaft the total inertia is Im + I / eta^2; at the joint it is I + eta^2 Im",
            f"for I = {Izz} kg m^2, Im = {Im} kg m^2, eta = {eta:g}: rne's M = {at_joint:.1f} kg m^2 at the joint, "
            f"M / eta^2 = {at_joint / eta**2:.4f} kg m^2 at the motor"]


def _report_6_12():
    lines = ["6.12: one-link arm, m = 1 kg, ^1P_C = (2, 0, 0) m, ^C I = diag(1, 2, 2) kg m^2, θ1(t) = b t + c t^2",
             "'From rest at t = 0' means θ̇1(0) = b = 0, so θ1 = c t^2, θ̇1 = 2 c t, θ̈1 = 2 c."]
    try:
        sp, symbolic = _symbolic()
    except ImportError:
        sp = None
    if sp is not None:
        steps = symbolic.newton_euler_steps([Link(mass=1, com=(2, 0, 0), inertia=sp.diag(1, 2, 2))], gravity=(0, 0, 0))
        t, c = sp.symbols("t c", positive=True)
        at = {steps.qd[0]: 2 * c * t, steps.qdd[0]: 2 * c}
        wd = steps.outward[0]["wd"].xreplace(at)
        vcd = steps.outward[0]["vcd"].xreplace(at).applyfunc(sp.expand)
        lines += [f"Outward iteration (6.46, 6.48) in frame {{1}}: ^1ω̇1 = {list(wd)} rad/s^2, "
                  f"^1v̇_C1 = {list(vcd)} m/s^2",
                  "(tangential 4c along Y1, centripetal -2 θ̇1^2 = -8 c^2 t^2 along X1; gravity not included)"]
    t = np.array([0.0, 0.5, 1.0, 2.0])
    wd, vcd = one_link_6_12(t, b=0.0, c=1.0)
    lines.append("for c = 1 rad/s^2, by rne.link_kinematics: " + "; ".join(
        f"t = {ti:g} s: ω̇ = {w[2]:g}, v̇_C = ({a[0]:g}, {a[1]:g}, {a[2]:g})" for ti, w, a in zip(t, wd, vcd)))
    return lines


def _report_6_13():
    return (["6.13: Cartesian dynamics of 6.5's arm (point masses, viscous friction) in the tip frame {3}",
             _arm_line("6.13")] + _cartesian_lines("6.13"))


def _report_6_14():
    sp, symbolic = _symbolic()
    res = check_6_14()
    dyn = res["dyn"]
    book = lambda e: _book(dyn, sp.Matrix([e]))[0]  # noqa: E731
    lines = ["6.14: the equations given for the RP arm (as printed):",
             "  τ1 = (m1 (d1² + d2) + m2 d2²) θ̈1 + 2 m2 d2 ḋ2 θ̇1 + g c1 [m1 (d1 + d2 θ̇1) + m2 (d2 + ḋ2)]",
             "  τ2 = m1 d̈2 + m2 d̈2 − m1 d1 ḋ2 − m2 d2 θ̇² + m2 (d2 + 1) g s1",
             "Reading: the RP arm's joint variables are θ1 and d2; it has no joint variable d1 (joint 1 turns), so "
             "d1 can only be a constant length, the distance l1 of link 1's centre of mass from the axis "
             "(Example 6.5); θ̇² is θ̇1² (the arm's only angle); no moments of inertia appear, so the links are "
             "point masses. Terms judged one by one (τ1 a torque, τ2 a force):"]
    for t in res["terms"]:
        verdict = "; ".join(t["reasons"]) if t["reasons"] else "right"
        lines.append(f"  τ{t['joint']}: {book(t['term'])}: {'WRONG: ' if t['reasons'] else ''}{verdict}")
    lines.append("The true equations (Newton-Euler, point masses):")
    lines += [f"  τ{i + 1} = {e}" for i, e in enumerate(_book(dyn, dyn.tau))]
    lines.append("rne.symbolic.compare of the claim (d1 = l1) with them, term by term:")
    lines += ["  " + s for s in str(res["comparison"]).splitlines()]
    lines.append("Removing the wrong terms found above leaves exactly the true equations: "
                 + ("yes" if res["agrees"] else "NO"))
    return lines


def _report_6_15():
    sp, symbolic = _symbolic()
    steps = steps_6_15()
    dyn = closed_form("6.15")
    book = example_6_5()
    ok = symbolic.is_zero(steps.tau - sp.Matrix(book))
    return (["6.15: Example 6.5's RP arm by the Newton-Euler procedure", _arm_line("6.15"),
             "Gravity enters as an upward acceleration of the base, ^0v̇0 = g Ŷ0."]
            + steps.pretty().splitlines()
            + ["Example 6.5's Lagrangian result:"]
            + [f"  τ{i + 1} = {e}" for i, e in enumerate(_book(dyn, sp.Matrix(book)))]
            + [f"The recursion's τ1, τ2 {'equal it term by term' if ok else 'DIFFER from it'}."])


def _report_6_16():
    _, symbolic = _symbolic()
    dyn, other = closed_form("6.16"), closed_form("6.16", other=True)
    zero = symbolic.is_zero(other.G) and symbolic.is_zero(other.V)
    return (["6.16: the PR arm of Fig. 6.10, gravity included, no friction", _arm_line("6.16")]
            + _equations(dyn)
            + ["Link 1 only translates and link 2 only turns about Z2, so only m1, m2 and Izz2 appear."]
            + _remark_lines("6.16", dyn, other)
            + [f"  so G = 0 and V = 0 ({'identically' if zero else 'NOT so'}): the carriage slides horizontally and "
               "link 2 turns about its own centre of mass, so gravity does no work and the joints do not couple "
               "(f1 = (m1 + m2) d̈1, τ2 = Izz2 θ̈2); an exercise that asks to include gravity needs the reading "
               "above."])


def _report_6_17():
    sp, symbolic = _symbolic()
    res = skew_6_17("6.20")
    dyn = res["dyn"]
    return (["6.17: with the Christoffel symbols c_ijk = (∂M_ij/∂θk + ∂M_ik/∂θj − ∂M_jk/∂θi) / 2 and "
             "C_ij = Σ_k c_ijk θ̇k, V = C θ̇ and",
             "  (Ṁ − 2C)_ij = Σ_k (∂M_ij/∂θk − ∂M_ij/∂θk − ∂M_ik/∂θj + ∂M_jk/∂θi) θ̇k "
             "= Σ_k (∂M_jk/∂θi − ∂M_ik/∂θj) θ̇k,",
             "  which changes sign when i and j are swapped: S = Ṁ − 2C is skew-symmetric, Ṁ = S + 2C.",
             "Precisely: θ̇ᵀ(Ṁ − 2C)θ̇ = 0 holds for ANY C with C θ̇ = V (θ̇ᵀV = θ̇ᵀṀθ̇/2 for every arm: the velocity "
             "terms do no work); the matrix itself is skew only for the Christoffel C (or one that differs from it "
             "by a skew D with D θ̇ = 0). For sec. 6.7's two-link arm:"]
            + _entries(dyn, "C", res["C"]) + _entries(dyn, "S", res["N"])
            + [f"  S + Sᵀ = 0: {'yes' if res['skew'] else 'NO'}; S equals the sum above: "
               f"{'yes' if res['matches'] else 'NO'}; C θ̇ = V: {'yes' if res['CqdV'] else 'NO'} "
               "(notebook 09 shows the same for 6.3's three-link arm, and a C with C θ̇ = V whose Ṁ − 2C is not skew)"])


def _report_6_18():
    puma = models.puma560()
    rng = np.random.default_rng(618)
    qd = rng.normal(scale=2.0, size=(10_000, 6)) * rng.integers(0, 2, (10_000, 6))
    F = friction_torques(puma, qd)
    opposes = bool(np.all(np.sign(F) == np.sign(qd)))
    dissipates = bool(np.all(np.sum(qd * F, axis=1) >= 0))
    return ["6.18: two properties of any reasonable friction model F(θ, θ̇):",
            "  (1) it opposes the motion: each F_i has the sign of its own θ̇_i (or is zero), "
            "never pushing a joint along;",
            "  (2) it dissipates energy: θ̇ᵀ F ≥ 0, so an unforced arm's energy k + u can only fall "
            "(d(k + u)/dt = θ̇ᵀ(τ − F)).",
            "rne's viscous + asymmetric Coulomb model, F_i = v_i θ̇_i + c_i± sgn(θ̇_i), has both: on 10^4 random "
            f"velocity vectors of the Puma 560 it opposes the motion: {opposes}; it dissipates: {dissipates}"]


def _report_6_19():
    _, symbolic = _symbolic()
    lg, ne = closed_form("6.5", method="lagrange"), closed_form("6.5")
    same = symbolic.is_zero(lg.tau - ne.tau)
    return (["6.19: 6.5's arm by Lagrange's equations, τ_i = d/dt ∂k/∂θ̇_i − ∂k/∂θ_i + ∂u/∂θ_i + v_i θ̇_i",
             _arm_line("6.19")] + _equations(lg, friction=True)
            + [f"The same as 6.5's Newton-Euler result: {'identical' if same else 'DIFFERENT'} term by term."])


def _report_6_20():
    sp, symbolic = _symbolic()
    lg = closed_form("6.20", method="lagrange")
    cmp = symbolic.compare(lg, eq_6_60())
    return (["6.20: sec. 6.7's two-link arm by Lagrange's equations", _arm_line("6.20"),
             "k = m1 l1² θ̇1²/2 + m2 |v2|²/2, |v2|² = l1² θ̇1² + l2² (θ̇1 + θ̇2)² + 2 l1 l2 c2 θ̇1 (θ̇1 + θ̇2); "
             "u = m1 g l1 s1 + m2 g (l1 s1 + l2 s12)"]
            + _equations(lg) + [f"Against eq. 6.60 term by term: {cmp}"])


def _report_pe():
    sp, symbolic = _symbolic()
    dyn = closed_form("PE")
    values = {sp.Symbol(k, positive=True): sp.Float(v) for k, v in PE_VALUES.items() if k != "g"}
    values[symbolic.g] = sp.Float(PE_VALUES["g"])
    num = lambda X: X.xreplace(values).applyfunc(lambda e: sp.expand(e).evalf(6))  # noqa: E731
    lines = ["Programming Exercise (part 6), part 1: the three-link planar arm of Example 3.3 in closed form",
             _arm_line("PE")] + _equations(dyn)
    lines.append("With l1 = l2 = 0.5 m, m1 = 4.6, m2 = 2.3, m3 = 1.0 kg, Izz3 = 0.1 kg m^2, g = 9.8 m/s^2:")
    lines += (_entries(dyn, "M", num(dyn.M), symmetric=True) + _entries(dyn, "V", num(dyn.V))
              + _entries(dyn, "G", num(dyn.G)))
    lines.append("Part 2: the simulator (Euler, 1 ms), tests (a), (b), (c) (state every 0.1 s: rne demo)")
    return lines + verdicts(programming_exercise())


def _report_6a():
    lines = ["MATLAB 6A: planar2_steel (L = 1.0, 0.5 m steel bars), theta0 = (10, 90) deg, Xdot = (0, 0.5) m/s, 1 s",
             "(reading of the garbled data: theta0 = (10, 90) deg, Xdot = (xdot, ydot) = (0, 0.5) m/s)"]
    for g in (False, True):
        run = matlab_6a(gravity=g)
        peak = np.max(np.abs(run.tau), axis=0)
        lines.append(f"{'with' if g else 'no  '} gravity: peak |tau| = {_fmt(peak)} N m; final theta = "
                     f"{_fmt(np.degrees(run.theta[-1]))} deg; tip moved to ({run.x[-1]:.4f}, {run.y[-1]:.4f}) m")
    return lines + ["the five plots of each run: notebook 04"]


def _report_6b():
    tau, g = matlab_6b()
    return [
        "MATLAB 6B: planar3 (L = 4, 3, 2 m; m = 20, 15, 10 kg; Izz = 0.5, 0.2, 0.1 kg m^2; g = 9.81 along -Y0)",
        "theta = (10, 20, 30) deg, thetadot = (1, 2, 3) rad/s, thetaddot = (0.5, 1, 1.5) rad/s^2",
        f"joint torques by Newton-Euler  tau = {_fmt(tau)} N m",
        f"gravity load alone             G   = {_fmt(g)} N m",
        "(b) Corke's Robotics Toolbox: notebook 05 builds this arm from the data above as a roboticstoolbox-python "
        "DHRobot (standard DH) and compares its rne() and gravload() with these to 1e-12; where that package is not "
        "installed it compares Pinocchio (the arm built by hand) and d'Alembert's principle instead",
    ]


def _report_6c():
    traj, err = matlab_6c()
    return [
        "MATLAB 6C: planar3, no gravity, tau = (20, 5, 1) N m, theta0 = (-60, 90, 30) deg, thetadot0 = 0, 4 s",
        f"final theta    = {_fmt(np.degrees(traj.q[-1]))} deg",
        f"final thetadot = {_fmt(traj.qd[-1])} rad/s",
        f"RK4 at dt = 1 ms agrees with a DOP853 reference (rtol 1e-12) to {err:.1e} rad "
        "(the reference's own accuracy); the two plots: notebook 06",
    ]


@dataclass(frozen=True)
class Exercise:
    """One exercise of chapter 6: its title, the notebook that works it, and its answer."""

    title: str
    notebook: str
    answer: object
    symbolic: bool = False


#: Exercise id -> `Exercise` (``answer()`` returns the printable lines).
EXERCISES = {
    "6.1": Exercise("inertia tensor of a solid right circular cylinder", "01_inertia", _report_6_1),
    "6.2": Exercise("two-link arm with rectangular-solid links", "02_two_link_equations", _report_6_2, True),
    "6.3": Exercise("three-link arm of Ex. 3.3 with rectangular-solid links", "02_two_link_equations",
                   _report_6_3, True),
    "6.4": Exercise("Newton-Euler with sliding joints", "08_prismatic_nonplanar", _report_6_4),
    "6.5": Exercise("non-planar two-link arm, point masses, viscous friction", "08_prismatic_nonplanar",
                   _report_6_5, True),
    "6.6": Exercise("Cartesian dynamics of the two-link arm in the base frame", "07_cartesian_dynamics",
                   _report_6_6, True),
    "6.7": Exercise("memory for a table of a three-link arm's dynamics", "01_inertia", _report_6_7),
    "6.8": Exercise("two-link arm, inertia tensor on link 1, point mass on link 2", "08_prismatic_nonplanar",
                   _report_6_8, True),
    "6.9": Exercise("RPR arm with one prismatic joint, viscous friction", "08_prismatic_nonplanar", _report_6_9, True),
    "6.10": Exercise("Cartesian dynamics of 6.8's arm in frame {2}", "07_cartesian_dynamics", _report_6_10, True),
    "6.11": Exercise("motor armature through a gear ratio of 100", "01_inertia", _report_6_11),
    "6.12": Exercise("one-link arm: angular and centre-of-mass accelerations", "08_prismatic_nonplanar", _report_6_12),
    "6.13": Exercise("Cartesian dynamics of 6.5's arm in the tip frame {3}", "07_cartesian_dynamics",
                    _report_6_13, True),
    "6.14": Exercise("the wrong terms of claimed RP-arm equations", "13_rp_arm", _report_6_14, True),
    "6.15": Exercise("the RP arm of Example 6.5 by Newton-Euler, step by step", "13_rp_arm", _report_6_15, True),
    "6.16": Exercise("PR arm with gravity", "08_prismatic_nonplanar", _report_6_16, True),
    "6.17": Exercise("dM/dt - 2C is skew-symmetric", "09_friction_skew", _report_6_17, True),
    "6.18": Exercise("two properties of any reasonable friction model", "09_friction_skew", _report_6_18),
    "6.19": Exercise("6.5's arm by Lagrange's equations", "08_prismatic_nonplanar", _report_6_19, True),
    "6.20": Exercise("sec. 6.7's two-link arm by Lagrange's equations", "02_two_link_equations", _report_6_20, True),
    "PE": Exercise("Programming Exercise: closed form and simulator of the three-link arm", "03_programming_exercise",
                   _report_pe, True),
    "6A": Exercise("MATLAB 6A: resolved-rate control with inverse dynamics, planar 2R", "04_matlab_6a", _report_6a),
    "6B": Exercise("MATLAB 6B: Newton-Euler snapshot and gravity load, planar 3R", "05_matlab_6b", _report_6b),
    "6C": Exercise("MATLAB 6C: forward dynamics of the planar 3R for 4 s", "06_matlab_6c", _report_6c),
}


def listing():
    """One line per exercise: id, title, notebook, and whether the answer needs sympy."""
    return [f"{key:5s} {e.title} (notebooks/{e.notebook}.ipynb{'; needs sympy' if e.symbolic else ''})"
            for key, e in EXERCISES.items()]


def report(name):
    """The answer of exercise ``name`` (an id of `EXERCISES`, any case) as printable lines.

    Raises
    ------
    ValueError
        For an unknown id (the message names the known ones).
    ImportError
        When the answer is a closed form and sympy is not installed.
    """
    key = _key(name)
    if key not in EXERCISES:
        raise ValueError(f"unknown exercise {name!r}; known: {', '.join(EXERCISES)}")
    if EXERCISES[key].symbolic:
        _symbolic()                      # a clear error without sympy, even for a cached closed form
    return EXERCISES[key].answer()
