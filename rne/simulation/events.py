"""``stick_slip``: event-driven Coulomb friction.

DOP853 (scipy's `solve_ivp`) between the instants where a slipping joint stops
or a stuck joint breaks free; in between, every joint is stuck or slips one
way, so the motion is smooth.  The next mode is the acceleration-level
stick-slip problem.  Accurate to the tolerance, for one arm (no batch).
"""

from __future__ import annotations

import numpy as np

from .implicit import solve_stick_slip
from .progress import Progress, Watch, limit_error
from .trajectory import Trajectory

__all__ = ["simulate_events"]


class _Modes:
    """Dynamics of the arm in a stick-slip mode: ``s_i = 0`` stuck, ``+1`` / ``-1`` slipping."""

    def __init__(self, dyn):
        self.dyn, self.model = dyn, dyn.model
        self.cp, self.cm = self.model.coulomb[:, 0], self.model.coulomb[:, 1]
        self.coulomb = (self.cp > 0) | (self.cm > 0)

    def _terms(self, t, q, qd):
        tau = self.dyn.torque_array(t, q, qd)
        u = self.dyn.load_array(t, q, qd, tau)                                          # with the wrenches
        self.dyn.nfev += 1
        M, rigid = self.dyn.rigid_terms(self.dyn._scalars(q), self.dyn._scalars(qd))       # M, C qd + g
        rhs = u - rigid[0] - self.model.viscous * qd
        return M[0], rhs, tau, u

    def accel(self, t, q, qd, mode):
        """Accelerations, Coulomb torques, applied torques and generalized forces in ``mode``."""
        M, rhs, tau, u = self._terms(t, q, qd)
        free = mode != 0
        f = np.where(mode > 0, self.cp, np.where(mode < 0, -self.cm, 0.0))
        a = np.zeros_like(rhs)
        a[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free] - f[free])
        return a, rhs - M @ a, tau, u

    def mode(self, t, q, qd, push=None):
        """The mode at a state: moving joints slip their way, the others by the acceleration-level problem.

        ``push`` (n,) gives the slip direction of joints that just broke free
        (their friction reached a limit, so the problem is degenerate for them).
        """
        M, rhs = self._terms(t, q, qd)[:2]
        way = np.sign(qd) if push is None else np.where(push != 0, push, np.sign(qd))
        moving = (way != 0) | ~self.coulomb
        rhs = rhs - np.where(way > 0, self.cp, np.where(way < 0, -self.cm, 0.0))
        a, _ = solve_stick_slip(M, rhs, np.where(moving, 0, self.cp), np.where(moving, 0, self.cm))
        return np.where(self.coulomb, np.where(moving, way, np.sign(a)), 1.0)


def simulate_events(dyn, q, qd, shape, steps, h, stride, rtol, atol, max_events=100_000, progress=None,
                    max_steps=None, max_seconds=None):
    """``method='stick_slip'``: DOP853 between the events of exact Coulomb stick-slip.

    ``progress``, ``max_steps`` and ``max_seconds`` as in
    `rne.simulation.adaptive.simulate_adaptive`, the steps counted over all
    the DOP853 runs between events.
    """
    from scipy.integrate import solve_ivp

    if shape != ():
        raise ValueError(f"method 'stick_slip' simulates one arm at a time; q0 has batch shape {shape}")
    arm, n = _Modes(dyn), dyn.model.n
    T = steps * h
    t_eval = np.append(np.arange(0, steps, stride) * h, T)
    t, y = 0.0, np.concatenate([q, qd, np.zeros(2)]).astype(float)
    ts, ys, samples, events, push, stalled = [], [], [], 0, None, 0
    watch = None
    if (progress is not None and progress.enabled) or max_steps is not None or max_seconds is not None:
        watch = Watch(progress or Progress("", 1.0, False), max_steps, max_seconds)
    while True:
        mode = arm.mode(t, y[:n], y[n:2 * n], push)
        stuck = mode == 0
        y[n:2 * n][stuck] = 0.0

        def rhs(t, y):
            a, lam, _, u = arm.accel(t, y[:n], y[n:2 * n], mode)
            v = y[n:2 * n]
            return np.concatenate([v, a, [v @ u, v @ (dyn.model.viscous * v + lam)]])

        def event(i):
            if stuck[i]:                   # > 0 while the stuck joint's friction is within its limits
                def ev(t, y):
                    lam = arm.accel(t, y[:n], y[n:2 * n], mode)[1]
                    return min(arm.cp[i] - lam[i], lam[i] + arm.cm[i])
            else:                          # > 0 while the joint slips its way
                def ev(t, y):
                    return mode[i] * y[n + i]
            ev.terminal, ev.direction = True, -1
            return ev

        watch_joints = np.flatnonzero(arm.coulomb)
        te = t_eval[(t_eval >= t) if t == 0 else (t_eval > t)]
        if watch is not None:
            watch.begin()
        sol = solve_ivp(rhs, (t, T), y, method="DOP853", rtol=rtol, atol=atol, t_eval=te,
                        events=[event(i) for i in watch_joints] + ([watch] if watch is not None else []) or None)
        if sol.status < 0:
            raise RuntimeError(f"stick_slip failed at t = {t:g} s: {sol.message}")
        if len(sol.t):
            ts.append(sol.t)
            ys.append(np.asarray(sol.y).T)
            samples += [(ti, mode) for ti in sol.t]
        hits = [(tk[0], k) for k, tk in enumerate((sol.t_events or [])[:len(watch_joints)]) if len(tk)]
        if not hits or (watch is not None and watch.stop is not None):
            break
        t_hit, k = min(hits)
        stalled = stalled + 1 if t_hit == t else 0
        if stalled > 4 * n:
            raise RuntimeError(f"stick_slip: the stick-slip modes switch without time advancing at t = {t:g} s; "
                               "use method='implicit_damping'")
        t, y, i = float(t_hit), sol.y_events[k][0].copy(), watch_joints[k]
        push = np.zeros(n)
        if stuck[i]:                       # it breaks free towards the limit it reached
            lam = arm.accel(t, y[:n], y[n:2 * n], mode)[1][i]
            push[i] = 1.0 if arm.cp[i] - lam < lam + arm.cm[i] else -1.0
        else:
            y[n + i] = 0.0                 # the joint reached qd = 0: make it exact
        events += 1
        if events > max_events:
            raise RuntimeError(f"stick_slip: more than {max_events} stick-slip events before t = {t:g} s")
    if progress is not None:
        progress.close(watch.stop if watch is not None else None)
    nfev = dyn.nfev
    t_all, y_all = np.concatenate(ts), np.concatenate(ys)
    rec = [arm.accel(ti, yi[:n], yi[n:2 * n], m) for (ti, m), yi in zip(samples, y_all)]
    tr = Trajectory(
        t=t_all, q=y_all[:, :n], qd=y_all[:, n:2 * n], qdd=np.array([r[0] for r in rec]),
        tau=np.array([np.broadcast_to(r[2], (n,)) for r in rec]), model=dyn.model, method="stick_slip",
        work_tau=y_all[:, 2 * n], work_friction=y_all[:, 2 * n + 1], nfev=nfev, dt=h,
    )
    if watch is not None and watch.stop is not None and watch.stop < T:
        raise limit_error("stick_slip", watch, T, tr)
    return tr
