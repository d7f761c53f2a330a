"""Inverse dynamics by the recursive Newton-Euler algorithm (Craig sec. 6.5).

The equations of motion, Craig's eq. 6.59 with joint friction and armature::

    tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)

Gravity enters as a fictitious upward acceleration of the base, ``vd_0 = -g``
(Craig's trick after eq. 6.54).  External wrenches -- what the environment
exerts on the bodies, Craig's ``-f_{N+1}, -n_{N+1}`` at the hand among them --
enter the inward iteration's start values, so that::

    tau = M qdd + C qd + g + F(qd) - sum_k J_k^T w_k

with ``J_k`` the geometric Jacobian (base axes) of the point the wrench ``w_k``
acts at.
"""

from __future__ import annotations

from .._vec import ZERO, Z, Vec, add, gyroscopic, mat_t_vec, mat_vec, mul
from .kinematics import world_rotation

__all__ = ["newton_euler", "passive", "friction"]


def newton_euler(c, X, qd, qdd, g, record=None, wrenches=()):
    """Craig's iterative Newton-Euler equations (6.45-6.53), on a tree of bodies.

    Outward, each body's velocities and accelerations from its parent's; then
    inward, the force and torque each body's parent exerts on it.  Prismatic
    joints use the sliding forms of Craig's exercise 6.4; on a tree, each body's
    force is added into its parent's.  The body's inertial parameters enter
    through its mass ``m``, first moment ``h = m ^iP_C`` and rotational inertia
    about the frame origin ``I_o`` (`rne.model.Constants`), which makes every
    step linear in them (the torque regressor runs this very function with the
    parameters as linear forms).

    Parameters
    ----------
    c : rne.model.Constants
    X : list of rne.algorithms.kinematics.Joint
        The joint transforms at ``q``.
    qd, qdd : sequence of n scalars, or None (zero)
        Joint velocities and accelerations.
    g : Vec
        Gravity in the base frame [m/s^2].
    record : list, optional
        Receives, per body, a dict of the step's quantities in its frame:
        ``w, wd, vd`` (outward), ``F`` (= m vd_C) and ``N`` (the moment of the
        body's inertia forces about its frame origin, Craig's ``N + P_C x F``),
        then ``f, n`` (inward) -- what a worked example by hand shows.
    wrenches : sequence of (body, point, wrench), optional
        External wrenches the environment exerts on the bodies: ``wrench`` is
        6 scalars ``(f, n)`` in base-frame axes [N, N m], ``n`` the moment
        about ``point``, a `Vec` of plain numbers in joint frame {body} [m].
        Each is turned into the body's frame with the body's rotation in the
        base frame (accumulated only for the bodies that carry one and their
        ancestors), and taken off the body's ``f, n`` before the inward
        iteration: Craig's 6.51-6.52 with ``f_{N+1}, n_{N+1}`` given.

    Returns
    -------
    list of n scalars
        Joint torques [N m] or forces [N] of the rigid bodies (no friction,
        no armature).
    """
    n = c.n
    loads = [[] for _ in range(n)]
    for body, point, w in wrenches:
        loads[body].append((point, w))
    turn = set()                                    # the bodies whose base-frame rotation is needed
    for body, _, _ in wrenches:
        while body >= 0 and body not in turn:
            turn.add(body)
            body = c.parent[body]
    R0 = [None] * n
    qd = qd if qd is not None else (0.0,) * n
    qdd = qdd if qdd is not None else (0.0,) * n
    w, wd, vd, F, N, f, nm = ([None] * n for _ in range(7))
    for i, J in enumerate(X):                                               # outward iteration
        lam = c.parent[i]
        w0, wd0, vd0 = (w[lam], wd[lam], vd[lam]) if lam >= 0 else (ZERO, ZERO, -g)
        vd[i] = J.to_child(wd0.cross(J.p) + w0.cross(w0.cross(J.p)) + vd0)         # 6.47
        w[i], wd[i] = J.to_child(w0), J.to_child(wd0)
        if c.revolute[i]:
            wd[i] = wd[i] + w[i].cross(Z.scale(qd[i])) + Z.scale(qdd[i])          # 6.46
            w[i] = w[i] + Z.scale(qd[i])                                          # 6.45
        else:
            vd[i] = vd[i] + w[i].cross(Z.scale(qd[i])).scale(2) + Z.scale(qdd[i])    # 6.47, sliding
        m, h, Io = c.mass[i], c.h[i], c.Io[i]
        f[i] = F[i] = vd[i].scale(m) + wd[i].cross(h) + w[i].cross(w[i].cross(h))  # m vd_C: 6.48, 6.49
        nm[i] = N[i] = mat_vec(Io, wd[i]) + gyroscopic(Io, w[i]) + h.cross(vd[i])  # N + P_C x F: 6.50
        if i in turn:
            R0[i] = world_rotation(R0[lam] if lam >= 0 else None, J)
        for point, wr in loads[i]:                                           # the environment's push
            fe = mat_t_vec(R0[i], Vec(*wr[:3]))
            f[i], nm[i] = f[i] - fe, nm[i] - (mat_t_vec(R0[i], Vec(*wr[3:])) + point.cross(fe))
    tau = [None] * n
    for i in range(n - 1, -1, -1):                                           # inward iteration
        tau[i] = nm[i][2] if c.revolute[i] else f[i][2]                             # 6.53
        lam = c.parent[i]
        if lam >= 0:
            J = X[i]
            fp = J.to_parent(f[i])
            f[lam] = f[lam] + fp                                                    # 6.51
            nm[lam] = nm[lam] + J.to_parent(nm[i]) + J.p.cross(fp)                  # 6.52
    if record is not None:
        record.extend(dict(w=w[i], wd=wd[i], vd=vd[i], F=F[i], N=N[i], f=f[i], n=nm[i]) for i in range(n))
    return tau


def friction(c, qd, num):
    """Joint friction ``F(qd) = viscous qd + coulomb(qd)``, per joint.

    The Coulomb magnitude is ``coulomb[i][0]`` for ``qd > 0`` and
    ``coulomb[i][1]`` for ``qd < 0``, zero at ``qd = 0`` (`Numbers.coulomb`).
    """
    return [add(mul(c.viscous[i], qd[i]), num.coulomb(qd[i], *c.coulomb[i])) for i in range(c.n)]


def passive(c, qd, qdd, num):
    """Armature and friction torques ``armature qdd + F(qd)``, per joint (None: zero)."""
    out = [0.0] * c.n
    if qdd is not None and c.has_armature:
        out = [add(x, mul(a, y)) for x, a, y in zip(out, c.armature, qdd)]
    if qd is not None and c.has_friction:
        out = [add(x, y) for x, y in zip(out, friction(c, qd, num))]
    return out
