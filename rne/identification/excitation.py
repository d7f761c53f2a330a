"""`excitation`: a periodic motion designed for identification (Swevers' finite Fourier series).

Each joint follows (Swevers, Ganseman, Tukel, De Schutter, Van Brussel 1997)::

    q_j(t) = q0_j + sum_l  a_lj / w_l sin(w_l t) - b_lj / w_l cos(w_l t),   w_l = 2 pi f0 l,  l = 1..L

so that ``qd_j = sum_l a_lj cos(w_l t) + b_lj sin(w_l t)`` and ``qdd_j`` are
exact, and the motion is periodic with period ``1 / f0`` (a measurement can be
repeated and averaged, and its spectrum is known).  The coefficients minimise
the condition number of the stacked base-parameter regressor along the motion
(the factor by which torque noise is amplified into the parameters), subject
to the position, velocity and acceleration limits: sequential quadratic
programming (scipy's SLSQP) from the best of a few random designs, with the
exact gradient of ``log cond`` through the extreme singular vectors and the
regressor's derivatives along the states, and the limits as four smooth
constraints per joint (the largest excursion over the design grid as a
log-sum-exp, at most 1 % of the limit above the true maximum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import check_model
from ._blas import blas_threads
from .base import BaseParameters, base_parameters
from .regressor import kind, regressor
from .._typing import FloatArray

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["Excitation", "excitation"]

#: Default limits where none are given: [rad/s, rad/s^2] for revolute joints, [m/s, m/s^2] for prismatic ones.
VELOCITY = (2.0, 0.5)
ACCELERATION = (10.0, 2.0)
#: Default excursion of a joint without position limits: +-pi rad, +-0.5 m.
RANGE = (np.pi, 0.5)


@dataclass(frozen=True)
class Excitation:
    """An excitation trajectory: samples, its Fourier coefficients and its condition number.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, qd, qdd : ndarray, shape (T, n)
        Joint positions, velocities, accelerations at ``t`` [rad, rad/s,
        rad/s^2 or m, m/s, m/s^2].
    coefficients : ndarray, shape (2 L + 1, n)
        Row 0: the offsets ``q0``; rows ``1..L``: ``a_l``, rows ``L+1..2L``:
        ``b_l`` [rad/s or m/s] (see the module docstring).
    cond : float
        2-norm condition number of the base-parameter regressor stacked over
        the samples (as `Identified.cond` for unweighted data).
    initial_cond : float
        The same for the best random design the optimisation started from.
    base_frequency : float
        ``f0`` [Hz].
    limits : ndarray, shape (n, 2)
        The position limits kept (after the margin) [rad or m].
    velocity, acceleration : ndarray, shape (n,)
        The limits of ``|qd|`` and ``|qdd|`` kept.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    coefficients: NDArray[np.float64]
    cond: float
    initial_cond: float
    base_frequency: float
    limits: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]

    @property
    def harmonics(self) -> int:
        return (self.coefficients.shape[0] - 1) // 2

    def at(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q, qd, qdd)`` at times ``t`` (array_like, shape (T,)) [s]: each of shape (T, n)."""
        return _fourier(self.coefficients, self.base_frequency, np.asarray(t, dtype=float).reshape(-1))


def _bases(f0, L, t):
    """The series' bases at ``t``: q = q0 + Sq a + Cq b, qd = Sd a + Cd b, qdd = Sa a + Ca b; each (T, L)."""
    w = 2 * np.pi * f0 * np.arange(1, L + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return (s / w, -c / w), (c, s), (-s * w, c * w)


def _fourier(coefficients, f0, t):
    L = (coefficients.shape[0] - 1) // 2
    (Sq, Cq), (Sd, Cd), (Sa, Ca) = _bases(f0, L, t)
    q0, a, b = coefficients[0], coefficients[1:L + 1], coefficients[L + 1:]
    return q0 + Sq @ a + Cq @ b, Sd @ a + Cd @ b, Sa @ a + Ca @ b


def _limits(model, limits, velocity, acceleration, margin):
    n = model.n
    if limits is None:
        lim = model.qlim.copy()
    else:
        try:
            lim = np.array(np.broadcast_to(np.asarray(limits, dtype=float), (n, 2)))
        except (TypeError, ValueError):
            raise ValueError(f"limits must be position limits of shape ({n}, 2) [rad or m], "
                             f"got {np.shape(limits)}") from None
    if np.isnan(lim).any():
        raise ValueError(f"limits must be numbers (inf for none), got {lim.tolist()}")
    default = np.where(model.prismatic, RANGE[1], RANGE[0])
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], np.where(np.isfinite(lim[:, 1]), lim[:, 1] - 2 * default,
                                                              -default))
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], lo + 2 * default)
    if np.any(hi <= lo):
        raise ValueError(f"limits must have low < high for every joint, got {lim.tolist()}")
    if not 0 <= margin < 0.5:
        raise ValueError(f"margin must be a fraction of each joint's range in [0, 0.5), got {margin!r}")
    span = hi - lo
    out = np.stack([lo + margin * span, hi - margin * span], axis=-1)

    def per_joint(name, value, defaults):
        v = np.where(model.prismatic, defaults[1], defaults[0]) if value is None else value
        try:
            v = np.array(np.broadcast_to(np.asarray(v, dtype=float), (n,)))
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be one limit or {n}, got shape {np.shape(value)}") from None
        if not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError(f"{name} limits must be finite and > 0, got {v.tolist()}")
        return v

    return out, per_joint("velocity", velocity, VELOCITY), per_joint("acceleration", acceleration, ACCELERATION)


def _extremes(A):
    """``log cond(A)`` and the extreme singular triplets, from the Gram matrix (cond well below 1e7 here)."""
    w, V = np.linalg.eigh(A.T @ A)
    if w[0] <= 1e-13 * w[-1]:                         # too ill-conditioned for the Gram matrix: the SVD
        U, sv, Vt = np.linalg.svd(A, full_matrices=False)
        return float(np.log(sv[0] / max(sv[-1], 1e-300))), U[:, 0], Vt[0], U[:, -1], Vt[-1], sv[0], max(sv[-1], 1e-300)
    s1, sb = np.sqrt(w[-1]), np.sqrt(w[0])
    v1, vb = V[:, -1], V[:, 0]
    return float(np.log(s1 / sb)), A @ v1 / s1, v1, A @ vb / sb, vb, s1, sb


class _Design:
    """The optimisation problem on a design grid: log cond, its gradient, the linear limit constraints."""

    def __init__(self, model, base, f0, L, grid, limits, velocity, acceleration):
        self.model, self.base, self.f0, self.L, self.n = model, base, f0, L, model.n
        self.grid = grid
        self.B = _bases(f0, L, grid)
        self.limits, self.velocity, self.acceleration = limits, velocity, acceleration
        names = base.parameter_names
        self.p = len(names)
        self.coulomb = np.array([kind(x) in ("fc+", "fc-") for x in names])
        self.chunk = max(len(grid), int(1e7 // (model.n * len(names))))     # states per regressor call: 80 MB

    def unpack(self, x):
        n, L = self.n, self.L
        return np.concatenate([x[:n][None], x[n:].reshape(2 * L, n)])

    def states(self, x):
        C = self.unpack(x)
        q0, a, b = C[0], C[1:self.L + 1], C[self.L + 1:]
        (Sq, Cq), (Sd, Cd), (Sa, Ca) = self.B
        return q0 + Sq @ a + Cq @ b, Sd @ a + Cd @ b, Sa @ a + Ca @ b

    def Y(self, q, qd, qdd):
        """The full regressor of the grid's states, (m, n, p)."""
        return regressor(self.model, q, qd, qdd)

    def value(self, x):
        A = self.Y(*self.states(x))[..., self.base.columns].reshape(-1, self.base.b)
        sv = np.linalg.svd(A, compute_uv=False)
        return float(np.log(sv[0] / max(sv[-1], 1e-300)))

    def value_and_gradient(self, x):
        """``log cond`` and its gradient: through the extreme singular vectors and forward differences along
        each joint's ``q`` and ``qd`` at every grid point at once (each row of the regressor is one state's);
        exact along ``qdd``, in which the regressor is linear.  The perturbed regressors are evaluated in
        chunks of about 1e7 numbers and contracted at once."""
        q, qd, qdd = self.states(x)
        m, n, b = len(self.grid), self.n, self.base.b
        h = 1e-6
        Y0 = self.Y(q, qd, qdd)
        f, u1, v1, ub, vb, s1, sb = _extremes(Y0[..., self.base.columns].reshape(-1, b))
        dF = np.zeros((m, n, self.p))
        dF[..., self.base.columns] = (np.outer(u1, v1) / s1 - np.outer(ub, vb) / sb).reshape(m, n, b)
        smooth = dF.copy()
        smooth[..., self.coulomb] = 0.0                # the Coulomb columns are steps in qd: zero slope
        dF, smooth = dF.reshape(m, -1), smooth.reshape(m, -1)
        weights = (dF, smooth, dF)                     # along q, qd, qdd
        g = np.empty((3, n, m))                        # <dF, Y(perturbed)> per variable, joint and state
        todo = [(v, j) for j in range(n) for v in range(3)]
        step = max(1, self.chunk // m)
        for i in range(0, len(todo), step):
            chunk = todo[i:i + step]
            states = []
            for v, j in chunk:
                s = [q, qd, qdd]
                s[v] = s[v].copy()
                s[v][:, j] += h if v < 2 else 1.0
                states.append(s)
            Y = self.Y(*(np.concatenate([s[k] for s in states]) for k in range(3))).reshape(len(chunk), m, -1)
            for (v, j), Yc in zip(chunk, Y):
                g[v, j] = np.einsum("tk,tk->t", Yc, weights[v])
        Y0 = Y0.reshape(m, -1)
        g[0] = (g[0] - np.einsum("tk,tk->t", Y0, dF)) / h
        g[1] = (g[1] - np.einsum("tk,tk->t", Y0, smooth)) / h
        g[2] = g[2] - np.einsum("tk,tk->t", Y0, dF)
        g = g.transpose(0, 2, 1)                       # (3, m, n)
        (Sq, Cq), (Sd, Cd), (Sa, Ca) = self.B
        ga = Sq.T @ g[0] + Sd.T @ g[1] + Sa.T @ g[2]
        gb = Cq.T @ g[0] + Cd.T @ g[1] + Ca.T @ g[2]
        return f, np.concatenate([g[0].sum(axis=0), ga.ravel(), gb.ravel()])

    def limits_and_jacobian(self, x):
        """The limits as ``4 n`` smooth constraints ``c(x) >= 0`` and their Jacobian ``(4 n, dim)``.

        Per joint: the largest ``q - high``, ``low - q``, ``|qd| - velocity`` and ``|qdd| - acceleration``
        over the grid, each as a log-sum-exp (a smooth maximum at most 1 % of the limit above the true
        one, so the grid stays inside), negated.
        """
        n, L, m = self.n, self.L, len(self.grid)
        q, qd, qdd = self.states(x)
        (Sq, Cq), (Sd, Cd), (Sa, Ca) = self.B
        span = self.limits[:, 1] - self.limits[:, 0]
        width = 0.01 / np.log(2 * m)
        up, down = np.ones(m), -np.ones(m)
        out, jac = np.empty(4 * n), np.zeros((4 * n, n + 2 * L * n))
        for j in range(n):
            lo, hi = self.limits[j]
            v, a = self.velocity[j], self.acceleration[j]
            cases = ((q[:, j] - hi, up, span[j], Sq, Cq, True),                     # z, dz/df, scale, basis
                     (lo - q[:, j], down, span[j], Sq, Cq, True),
                     (np.r_[qd[:, j] - v, -qd[:, j] - v], np.r_[up, down], v, Sd, Cd, False),
                     (np.r_[qdd[:, j] - a, -qdd[:, j] - a], np.r_[up, down], a, Sa, Ca, False))
            for k, (z, dz, scale, S, C, with_q0) in enumerate(cases):
                tau = scale * width
                e = np.exp((z - z.max()) / tau)
                out[4 * j + k] = -(z.max() + tau * np.log(e.sum()))          # -(smooth maximum of z)
                wt = (e / e.sum() * dz).reshape(-1, m).sum(axis=0)         # d smooth max / d f(t)
                row = jac[4 * j + k]
                if with_q0:
                    row[j] = -wt.sum()
                row[n + j:n + L * n:n] = -(wt @ S)
                row[n + L * n + j::n] = -(wt @ C)
        return out, jac

def _shrink(C, f0, t, limits, velocity, acceleration):
    """Scale each joint's oscillation (about its offset) so the limits hold at every sample of ``t``."""
    C = C.copy()
    C[0] = np.clip(C[0], limits[:, 0], limits[:, 1])
    q, qd, qdd = _fourier(C, f0, t)
    d = q - C[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(d > 0, (limits[:, 1] - C[0]) / d, np.inf)
        down = np.where(d < 0, (limits[:, 0] - C[0]) / d, np.inf)
        s = np.minimum.reduce([np.ones(len(C[0])), up.min(axis=0), down.min(axis=0),
                               velocity / np.abs(qd).max(axis=0), acceleration / np.abs(qdd).max(axis=0)])
    C[1:] *= np.where(np.isfinite(s), s, 1.0)[None] * (1 - 1e-12)
    return C


def excitation(model: Model, duration: float = 10.0, harmonics: int = 5, base_frequency: float = 0.1,
               limits: ArrayLike | None = None, velocity: ArrayLike | None = None,
               acceleration: ArrayLike | None = None, rate: float = 50.0, margin: float = 0.05, seed: int = 0,
               starts: int = 4, iterations: int = 60, exclude: str | Sequence[str] = (),
               base: BaseParameters | None = None) -> Excitation:
    """Design an excitation for `identify`: a Fourier series with a small base-regressor condition number.

    Parameters
    ----------
    model : Model
    duration : float
        Length of the sampled motion [s]; ``1 / base_frequency`` is one period.
    harmonics : int
        ``L``, the number of harmonics per joint (frequencies ``f0 .. L f0``).
    base_frequency : float
        ``f0`` [Hz].
    limits : array_like, shape (n, 2), optional
        Position limits [rad or m]; default ``model.qlim`` where finite, else
        +-pi rad (+-0.5 m) about zero (or the finite limit).
    velocity, acceleration : float or array_like of shape (n,), optional
        Limits of ``|qd|`` [rad/s or m/s] and ``|qdd|`` [rad/s^2 or m/s^2];
        default 2 rad/s and 10 rad/s^2 (0.5 m/s and 2 m/s^2 for prismatic
        joints).
    rate : float
        Sampling rate of the returned motion [Hz].
    margin : float
        Fraction of each joint's range kept free at either end.
    seed : int
        Seed of the random starting designs: the result is a function of the arguments.
    starts : int
        Random designs (scaled into the limits) of which the best is optimised.
    iterations : int
        Iterations of the optimisation (SLSQP); 0 returns the best random
        design as it is.
    exclude : str or sequence of str
        As in `identify`: parameters that will not be estimated, left out of
        the condition number.
    base : BaseParameters, optional
        Default ``base_parameters(model, exclude=exclude)``.

    Returns
    -------
    Excitation
        Within the limits at every sample; its ``cond`` is that of the
        samples returned.

    Notes
    -----
    The design is optimised on a grid of 16 points per period of the highest
    harmonic (at least ``3 b / n`` points), then every joint's oscillation is
    scaled down (by at most a few percent) where the samples at ``rate``
    would cross a limit.  The cost grows with ``n``: one gradient evaluates
    the regressor at ``3 n + 1`` times the grid's states.  The Panda (7
    joints) takes about a second for 10 iterations on the pure path; a
    44-joint tree tens of seconds per iteration.
    """
    from scipy.optimize import minimize

    check_model(model)
    n = model.n
    for name, value in (("duration", duration), ("base_frequency", base_frequency), ("rate", rate)):
        if isinstance(value, (bool, np.bool_)) or not np.isscalar(value) or not np.isreal(value) \
                or not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    for name, value, least in (("harmonics", harmonics, 1), ("starts", starts, 1), ("iterations", iterations, 0)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    L = int(harmonics)
    lim, vel, acc = _limits(model, limits, velocity, acceleration, float(margin))
    if base is None:
        base = base_parameters(model, exclude=exclude)
    elif not isinstance(base, BaseParameters) or base.combination.shape[1] != 14 * n:
        raise TypeError("base must be the BaseParameters of this model (rne.base_parameters(model))")
    t = np.arange(0.0, float(duration), 1.0 / float(rate))
    if len(t) * n <= base.b:
        raise ValueError(f"duration * rate = {len(t)} samples give {len(t) * n} equations, fewer than the "
                         f"{base.b} base parameters: sample longer or faster")
    points = min(len(t), max(int(np.ceil(16 * L * base_frequency * duration)), int(np.ceil(3 * base.b / n))))
    grid = np.linspace(0.0, float(duration), points, endpoint=False)
    design = _Design(model, base, float(base_frequency), L, grid, lim, vel, acc)
    rng = np.random.default_rng(seed)
    centre = lim.mean(axis=1)
    best = None
    with blas_threads():
        for _ in range(int(starts)):
            C = np.concatenate([centre[None], rng.normal(size=(2 * L, n))])
            C = _shrink(C * np.r_[1.0, np.full(2 * L, 1e3)][:, None], base_frequency, grid, lim, vel, acc)
            C[1:] *= 0.95                                     # strictly inside: a feasible start
            x = np.concatenate([C[0], C[1:].ravel()])
            f = design.value(x)
            if best is None or f < best[0]:
                best = (f, x)
        f0, x = best  # type: ignore[misc]  # starts >= 1: set in the loop above
        if iterations:
            result = minimize(design.value_and_gradient, x, jac=True, method="SLSQP",
                              constraints=[{"type": "ineq", "fun": lambda x: design.limits_and_jacobian(x)[0],
                                            "jac": lambda x: design.limits_and_jacobian(x)[1]}],
                              options={"maxiter": int(iterations), "ftol": 1e-7})
            if np.isfinite(result.fun) and result.fun < f0:
                x = result.x
        start = _shrink(design.unpack(best[1]), base_frequency, t, lim, vel, acc)
        C = _shrink(design.unpack(x), base_frequency, t, lim, vel, acc)
        q, qd, qdd = _fourier(C, base_frequency, t)
        A = regressor(model, q, qd, qdd)[..., base.columns].reshape(-1, base.b)
        sv = np.linalg.svd(A, compute_uv=False)
        A0 = regressor(model, *_fourier(start, base_frequency, t))[..., base.columns].reshape(-1, base.b)
        sv0 = np.linalg.svd(A0, compute_uv=False)
    return Excitation(t=t, q=q, qd=qd, qdd=qdd, coefficients=C, cond=float(sv[0] / sv[-1]),
                      initial_cond=float(sv0[0] / sv0[-1]), base_frequency=float(base_frequency), limits=lim,
                      velocity=vel, acceleration=acc)
