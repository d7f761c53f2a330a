"""Integration methods as data, and the one explicit step.

The state is ``(q, qd)`` with the dynamics ``qdd = f(t, q, qd)``; beside it
every method integrates the work done by the applied torques and by friction,
``w = (W_tau, W_friction)``, with the same weights, so that ``E(t) - E(0) =
W_tau - W_friction`` closes to the integrator's error.

* `Taylor` methods take one evaluation per step: Craig's Euler (sec. 6.12,
  ``q' = q + qd h + qdd h^2 / 2``) and semi-implicit Euler (``q' = q + qd' h``);
* `Tableau` methods are explicit Runge-Kutta methods given by their Butcher
  tableaus (midpoint, RK4), as in scipy's ``_ivp/rk.py``.

`step` advances one step of any of them, on sequences of scalars: Python
floats for one arm, NumPy rows for a batch.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Taylor", "Tableau", "TABLEAUS", "TAYLOR", "METHODS", "STABILITY", "step"]


@dataclass(frozen=True)
class Taylor:
    """A one-evaluation method: ``qd' = qd + h qdd``, ``q' = q + h (qd + theta h qdd)``.

    Attributes
    ----------
    theta : float
        1/2: Craig's Euler (the second-order Taylor position update); 1:
        semi-implicit Euler (``q' = q + h qd'``).
    order : int
    stability : float
        Stability interval ``[-s, 0]`` on the negative real axis: a viscous
        mode ``qdd = -lambda qd`` stays bounded iff ``h lambda <= s``.
    """

    theta: float
    order: int = 1
    stability: float = 2.0


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau of an explicit Runge-Kutta method.

    Attributes
    ----------
    A : tuple of tuples
        Stage coefficients, strictly lower triangular, ``(s, s)``.
    b : tuple
        Weights, ``(s,)``; they sum to 1.
    c : tuple
        Nodes, ``(s,)``; ``c_i = sum_j A_ij``.
    order : int
    stability : float
        As for `Taylor` (midpoint: 2; RK4: 2.785).
    """

    A: tuple
    b: tuple
    c: tuple
    order: int
    stability: float


TAYLOR = {"euler": Taylor(0.5), "semi_implicit_euler": Taylor(1.0)}

TABLEAUS = {
    "midpoint": Tableau(A=((0, 0), (0.5, 0)), b=(0, 1), c=(0, 0.5), order=2, stability=2.0),
    "rk4": Tableau(
        A=((0, 0, 0, 0), (0.5, 0, 0, 0), (0, 0.5, 0, 0), (0, 0, 1, 0)),
        b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
        c=(0, 0.5, 0.5, 1),
        order=4,
        stability=2.785,
    ),
}

#: Order of every fixed-step method (``implicit_damping``: `rne.simulation.implicit`).
METHODS = {**{k: m.order for k, m in TAYLOR.items()}, **{k: t.order for k, t in TABLEAUS.items()},
           "implicit_damping": 1}

#: Stability limit of each explicit method (``implicit_damping`` has none).
STABILITY = {k: m.stability for k, m in {**TAYLOR, **TABLEAUS}.items()}  # type: ignore[attr-defined]


def step(method, f, t, x, h, n):
    """One step of an explicit method, on a flat state of scalars.

    Parameters
    ----------
    method : Taylor or Tableau
    f : callable
        ``f(t, x) -> (dx, start)``: the state's rate ``dx = (qd, qdd, power)``
        and ``start = (qdd, tau)``, the dynamics and the applied torque; the
        powers are ``(qd . tau, qd . F)`` [W].
    t, h : float
        Time and step [s].
    x : list of 2 n + 2 scalars
        The state ``(q, qd, w)``, ``w`` the work integrals ``(W_tau, W_friction)`` [J].
    n : int
        Number of joints.

    Returns
    -------
    x : list
        After the step.
    start : (qdd, tau)
        At the start of the step.
    """
    if isinstance(method, Taylor):
        dx, start = f(t, x)
        new = [xi + h * di for xi, di in zip(x, dx)]
        th = method.theta * h * h                      # q' = q + h qd + theta h^2 qdd
        new[:n] = [qi + th * ai for qi, ai in zip(new[:n], start[0])]
        return new, start
    ks = []
    for i, ci in enumerate(method.c):
        y = x
        for j, a in enumerate(method.A[i][:i]):
            if a:
                ha = h * a
                y = [yi + ha * ki for yi, ki in zip(y, ks[j])]
        dx, s = f(t + ci * h, y)
        if i == 0:
            start = s
        ks.append(dx)
    new = x
    for bi, k in zip(method.b, ks):
        if bi:
            hb = h * bi
            new = [yi + hb * ki for yi, ki in zip(new, k)]
    return new, start
