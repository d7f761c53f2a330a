"""Event-driven reference for Coulomb friction: DOP853 between stick/slip events.

Between events every joint is either stuck (qd_i = 0, held by a friction torque
inside its Coulomb limits) or slipping one way (friction at its Coulomb value),
so the motion is smooth and DOP853 integrates it to round-off.  An event is a
slipping joint reaching qd_i = 0, or a stuck joint needing more torque than its
limit; the next mode is the solution of the acceleration-level stick-slip
problem (`rne.integrate.stick_slip` with ``A = M``).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

import rne
from rne.integrate import stick_slip


def _accel(model, rigid, q, qd, tau, mode):
    """Accelerations and friction torques in a mode (s_i = 0 stuck, +-1 slipping)."""
    M = rne.mass_matrix(model, q)
    rhs = tau - rne.bias_torques(rigid, q, qd) - model.viscous * qd
    cp, cm = model.coulomb[:, 0], model.coulomb[:, 1]
    free = mode != 0
    f = np.where(mode > 0, cp, np.where(mode < 0, -cm, 0.0))
    a = np.zeros_like(q)
    a[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free] - f[free])
    lam = rhs - M @ a                      # the Coulomb torque on each joint
    return a, lam


def _next_mode(model, rigid, q, qd, tau):
    """Mode at a state: joints with qd != 0 slip their way; the others by the acceleration problem."""
    M = rne.mass_matrix(model, q)
    rhs = tau - rne.bias_torques(rigid, q, qd) - model.viscous * qd
    cp, cm = model.coulomb[:, 0].copy(), model.coulomb[:, 1].copy()
    moving = qd != 0
    rhs = rhs - np.where(qd > 0, cp, np.where(qd < 0, -cm, 0.0))
    cp[moving] = cm[moving] = 0.0
    a, _ = stick_slip(M, rhs, cp, cm)
    mode = np.where(moving, np.sign(qd), np.sign(a))
    return np.where((model.coulomb[:, 0] > 0) | (model.coulomb[:, 1] > 0), mode, 1.0)


def reference(model, q0, qd0, duration, tau=None, rtol=1e-12, atol=1e-12, max_events=10_000):
    """Final state ``(q, qd)`` and the number of dynamics evaluations and events.

    ``tau`` is a constant torque (default zero).
    """
    n = model.n
    tau = np.zeros(n) if tau is None else np.asarray(tau, float)
    rigid = model.replace(viscous=0.0, coulomb=0.0)
    cp, cm = model.coulomb[:, 0], model.coulomb[:, 1]
    t, y = 0.0, np.concatenate([q0, qd0]).astype(float)
    nfev = events = 0
    while t < duration:
        mode = _next_mode(model, rigid, y[:n], y[n:], tau)
        stuck = mode == 0
        y[n:][stuck] = 0.0

        def rhs(t, y):
            nonlocal nfev
            nfev += 1
            a, _ = _accel(model, rigid, y[:n], y[n:], tau, mode)
            return np.concatenate([np.where(stuck, 0.0, y[n:]), a])

        def make(i):
            if stuck[i]:
                def ev(t, y):          # > 0 while the joint's friction stays within its limits
                    _, lam = _accel(model, rigid, y[:n], y[n:], tau, mode)
                    return min(cp[i] - lam[i], lam[i] + cm[i])
            else:
                def ev(t, y):          # > 0 while the joint slips its way
                    return mode[i] * y[n + i]
            ev.terminal, ev.direction = True, -1
            return ev

        evs = [make(i) for i in range(n) if cp[i] > 0 or cm[i] > 0]
        sol = solve_ivp(rhs, (t, duration), y, method="DOP853", rtol=rtol, atol=atol, events=evs or None)
        t, y = sol.t[-1], sol.y[:, -1].copy()
        hit = [k for k, te in enumerate(sol.t_events or []) if len(te)]
        for k in hit:                  # a joint reached qd = 0: make it exact
            i = [i for i in range(n) if cp[i] > 0 or cm[i] > 0][k]
            if not stuck[i]:
                y[n + i] = 0.0
        events += len(hit)
        if events > max_events:
            raise RuntimeError(f"more than {max_events} stick-slip events before t = {t:g} s")
        if not hit:
            break
    return y[:n], y[n:], nfev, events
