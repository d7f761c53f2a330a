"""`identify`: weighted least squares on the base parameters, optionally physically consistent."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import Batch, check_model
from ..model import Model
from ..model.validation import _real
from . import physical as _physical
from ._blas import blas_threads
from .base import BaseParameters, base_parameters
from .report import report
from .regressor import kind, parameter_names, parameter_units, parameters, regressor, select, stacked
from .._typing import FloatArray

__all__ = ["Identified", "identify", "ConditioningWarning", "COND_WARNING", "PRIOR_WEIGHT"]

#: `identify` warns (`ConditioningWarning`) above this condition number of the
#: weighted base regressor.  An error in the torques is amplified up to
#: ``cond`` times into the relative error of the parameters; designs from
#: `rne.excitation` reach tens to a few hundred.
COND_WARNING = 1e3

#: The regularisation weight of ``prior=model`` when none is given.
PRIOR_WEIGHT = 1e-3

#: The weight of the reference (the model's own parameters) when there is no
#: prior: it only chooses among the parameter vectors that fit equally well.
TIE_WEIGHT = 1e-10

#: A physically consistent model counts as having the unconstrained estimate's
#: base parameters when its torques differ from the estimate's by at most this
#: fraction of the (weighted) torques' norm.
SAME_TORQUES = 1e-6


class ConditioningWarning(UserWarning):
    """The data excite the base parameters poorly: the estimate may be far from the truth.

    Raised by `identify` when the condition number of the weighted base
    regressor is above `COND_WARNING`.  Remedies: an excitation designed for
    it (`rne.excitation`), more and longer motion, or fewer unknowns
    (``exclude=``, ``fix=``, ``prior=``).
    """


@dataclass(frozen=True)
class _Problem:
    """What `Identified.model` needs to find a physical model with the unconstrained base parameters."""

    G: np.ndarray                 # (b, p): |G pi - c| is the weighted residual / |y_w| of pi, up to a constant
    c: np.ndarray
    scale: np.ndarray             # (p,): the regularisation's per-parameter scale / |y_w|
    reference: np.ndarray         # (p,)
    known: dict                   # column -> value (fixed and excluded)
    solver: str | None


@dataclass(frozen=True, repr=False)
class Identified:
    """The estimate of `identify`; ``str(est)`` is a table of it.

    Attributes
    ----------
    values : ndarray, shape (b,)
        The base parameters (units of their leading parameter, `units`).  With
        ``physical=True`` those of the constrained estimate.
    std : ndarray, shape (b,)
        Their standard deviations, from the residual's variance and the
        unconstrained problem's ``(A^T A)^-1`` (``A`` the weighted base
        regressor; with a prior, the regularised problem's).  For a
        constrained estimate they are those of the unconstrained one, an
        upper bound where a constraint is active.
    names : tuple of str, shape (b,)
    cond : float
        2-norm condition number of the weighted base regressor ``A``: how much
        torque noise the excitation amplifies (designs of `rne.excitation`
        reach tens to a few hundred; above `COND_WARNING` `identify` warns).
    residual : float
        Relative residual ``|tau - tau_est| / |tau|`` of this estimate.
    unconstrained_residual : float
        The same for the unconstrained least-squares estimate of the same data:
        equal to `residual` unless ``physical=True``, where it is the floor the
        constraints can only raise.
    rms : ndarray, shape (n,)
        Root-mean-square residual torque per joint [N m or N].
    covariance : ndarray, shape (b, b)
    base : BaseParameters
    source : Model
        The model `identify` was given: the kinematics, the parameter layout
        and the reference of `parameters`.
    parameters : ndarray, shape (p,)
        A full parameter vector with the estimated base parameters (layout of
        `rne.parameters`): with ``physical=True`` the constrained solution
        (every pseudo-inertia positive semi-definite); otherwise the one
        closest to the reference (the prior, else the source model's own
        parameters), which need not be physical.  Fixed and excluded
        parameters hold their values.
    physical : bool
    fixed : dict of str to float
        Parameters not estimated: ``fix=`` values and ``exclude=`` zeros.
    samples : int
        Number of states (equations: ``samples * n``).
    weighting : str
        ``'none'``, ``'given'`` or ``'joint'``.
    solver : dict or None
        Of the semidefinite program: ``solver``, ``status``, ``seconds``.
    """

    values: NDArray[np.float64]
    std: NDArray[np.float64]
    names: tuple[str, ...]
    cond: float
    residual: float
    rms: NDArray[np.float64]
    covariance: NDArray[np.float64]
    base: BaseParameters
    source: Model
    parameters: NDArray[np.float64]
    physical: bool = False
    unconstrained_residual: float = np.nan
    fixed: dict[str, float] = field(default_factory=dict)
    samples: int = 0
    weighting: str = "none"
    solver: dict[str, Any] | None = None
    _problem: _Problem | None = field(default=None, compare=False)

    @property
    def units(self) -> tuple[str, ...]:
        """Units of the base parameters (those of their leading parameter), tuple of str, shape (b,)."""
        units = parameter_units(self.source)
        return tuple(units[c] for c in self.base.columns)

    def predict(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, values: ArrayLike | None = None) -> FloatArray:
        """Torques of the identified model, shape ``(..., n)`` [N m or N].

        ``Y[..., columns] @ values`` plus the fixed parameters' torques;
        ``values`` (b,) may give another base-parameter set (e.g. a sample of
        the estimate's distribution).
        """
        Y = regressor(self.source, q, qd, qdd)
        out = Y[..., self.base.columns] @ (self.values if values is None else np.asarray(values, float))
        if self.fixed:
            names = self.base.parameter_names
            cols = [names.index(k) for k in self.fixed]
            out = out + Y[..., cols] @ np.array(list(self.fixed.values()))
        return out

    @cached_property
    def model(self) -> Model:
        """The identified `Model`, for `rne.simulate`, `rne.linearize` and the compiled tier.

        With ``physical=True``: the constrained estimate, every body's
        pseudo-inertia positive semi-definite.  Otherwise the full parameters
        closest to the reference that have the estimated base parameters
        (`parameters`) if they are physically consistent; if not, and cvxpy
        is installed, the closest physically consistent ones whose torques
        equal the estimate's (to `SAME_TORQUES`).

        Raises
        ------
        ValueError
            The unconstrained estimate has no physically consistent model (a
            simulation of it could gain energy or meet a singular mass
            matrix): identify with ``physical=True``.
        """
        if self.physical:
            return _build(self.source, self.parameters)
        bad = _invalid(self.parameters)
        if not bad:
            return _build(self.source, self.parameters)
        what = "; ".join(bad)
        try:
            _physical.cvxpy()
        except ImportError:
            raise ValueError(f"the unconstrained estimate maps to no physically consistent model (the full "
                             f"parameters closest to the reference: {what}); identify with physical=True "
                             f"({_physical.INSTALL}) for one") from None
        P = self._problem
        pi, _ = _physical.solve(P.G, P.c, P.scale, P.reference, TIE_WEIGHT, self.source.n, P.known, {}, P.solver)
        excess = float(np.linalg.norm(P.G @ (pi - self.parameters)))
        if excess > SAME_TORQUES:
            raise ValueError(
                f"the unconstrained estimate has no physically consistent model: the closest one changes the "
                f"predicted torques by {excess:.1e} of their norm (the full parameters closest to the "
                f"reference: {what}); identify with physical=True for the best physically consistent fit")
        return _build(self.source, pi)

    def __str__(self):
        return report(self, COND_WARNING)

    def __repr__(self):
        kind_ = "physically consistent" if self.physical else "least squares"
        return (f"<Identified {self.source.name or 'model'}: {len(self.values)} base parameters, {kind_}, "
                f"cond {self.cond:.3g}, residual {self.residual:.3g}>")


def _invalid(pi):
    """Why a parameter vector is no physical model: non-PSD pseudo-inertias, negative armature or friction."""
    out = [f"body {i}: pseudo-inertia eigenvalue {w:.3g}" for i, w in _physical.violations(pi)]
    n = len(pi) // 14
    joint = pi[10 * n:].reshape(n, 4)
    tol = 1e-9 * max(np.abs(joint).max(), np.finfo(float).tiny)      # rounding of exact data
    for col, label in ((0, "armature"), (1, "viscous"), (2, "Coulomb (+)"), (3, "Coulomb (-)")):
        for j in np.flatnonzero(joint[:, col] < -tol):
            out.append(f"joint {j}: {label} {joint[j, col]:.3g} < 0")
    return out


def _build(source, pi):
    """The model with parameters ``pi`` (checked by `_invalid`: rounding below zero in the joint entries cleared)."""
    n = source.n
    pi = np.concatenate([pi[:10 * n], np.maximum(pi[10 * n:], 0.0)])
    try:
        return source.with_parameters(pi)
    except ValueError:                           # a PSD pseudo-inertia at the edge of the model's own rounding check
        return source.with_parameters(pi, check_inertia=False)


def _fixed(names, fix):
    if fix is None:
        return {}
    if not isinstance(fix, Mapping):
        raise TypeError(f"fix must be a dict {{parameter name: value}}, e.g. {{'m6': 0.5}}, got {fix!r}")
    out = {}
    for key, value in fix.items():
        value = _real(f"fix[{key!r}]", value)
        for k in select(names, key, "fix"):
            out[k] = value
    return out


def _bounds(names, bounds):
    if bounds is None:
        return {}
    if not isinstance(bounds, Mapping):
        raise TypeError(f"bounds must be a dict {{parameter name or group: (low, high)}}, e.g. "
                        f"{{'mass': (0.1, 20.0)}}, got {bounds!r}")
    out = {}
    for key, pair in bounds.items():
        try:
            lo, hi = pair
        except (TypeError, ValueError):
            raise TypeError(f"bounds[{key!r}] must be a pair (low, high), None for no bound, got {pair!r}") from None
        lo = None if lo is None else _real(f"bounds[{key!r}] low", lo)
        hi = None if hi is None else _real(f"bounds[{key!r}] high", hi)
        if lo is not None and hi is not None and lo > hi:
            raise ValueError(f"bounds[{key!r}]: low {lo} > high {hi}")
        for k in select(names, key, "bounds"):
            out[k] = (lo, hi)
    return out


def _prior(prior, model):
    """(reference parameters, weight, given): the prior's parameters, else the model's own with weight 0."""
    if prior is None:
        return parameters(model), 0.0, False
    weight = PRIOR_WEIGHT
    if isinstance(prior, tuple) and len(prior) == 2:
        prior, weight = prior
        weight = _real("prior weight", weight)
        if weight < 0:
            raise ValueError(f"prior weight must be >= 0, got {weight}")
    if isinstance(prior, Model):
        if prior.n != model.n or not np.array_equal(prior.prismatic, model.prismatic):
            raise ValueError(f"prior must be a model with the same joints as model ({model.n}), got {prior.n} joints")
        ref = parameters(prior)
    else:
        try:
            ref = np.asarray(prior, dtype=float)
        except (TypeError, ValueError):
            ref = None
        if ref is None or ref.shape != (14 * model.n,):
            raise TypeError(f"prior must be a Model, a parameter vector of shape ({14 * model.n},) or a pair "
                            f"(prior, weight), got {type(prior).__name__}")
        if not np.all(np.isfinite(ref)):
            raise ValueError("prior contains NaN or inf")
    return ref.copy(), weight, True


def _weights(weights, shape, n):
    if weights is None:
        return None
    try:
        w = np.broadcast_to(np.asarray(weights, float), shape)
    except ValueError:
        raise ValueError(f"weights must broadcast to tau's shape {shape}, e.g. (n,) = ({n},) per joint, "
                         f"got shape {np.shape(weights)}") from None
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0 (1 / the standard deviation of each torque)")
    return w


def _scales(Aw, names):
    """Per-parameter scale of the regularisation: its column's norm; zero columns get their kind's geometric mean."""
    s = np.linalg.norm(Aw, axis=0)
    live = s > 1e-12 * max(s.max(), 1e-300)
    out = s.copy()
    overall = np.exp(np.mean(np.log(s[live]))) if live.any() else 1.0
    kinds = np.array([kind(x) for x in names])
    for k in set(kinds[~live]):
        same = live & (kinds == k)
        out[(kinds == k) & ~live] = np.exp(np.mean(np.log(s[same]))) if same.any() else overall
    return out


class _QR:
    """``A_w[:, piv] diag(1 / scale[piv]) = Q R``: the column-scaled, pivoted QR of the weighted base regressor.

    Factored in two steps: Householder QR of ``[A_w / scale, y]`` (blocked,
    BLAS-3; ``Q^T y`` comes out as its last column, ``Q`` is never formed),
    then the pivoted, rank-revealing QR of the small ``b x b`` factor, which
    has the same column norms and inner products as ``A_w / scale``.
    """

    def __init__(self, Aw, y, names):
        from scipy.linalg import qr

        m, b = Aw.shape
        self.scale = np.linalg.norm(Aw, axis=0)
        M = np.empty((m, b + 1), order="F")                              # LAPACK's layout: no copy inside
        np.divide(Aw, np.where(self.scale > 0, self.scale, 1.0), out=M[:, :b])
        M[:, b] = y
        R0 = qr(M, mode="r", overwrite_a=True, check_finite=False)[0]
        Q2, self.R, self.piv = qr(R0[:b, :b], pivoting=True)
        self.c = Q2.T @ R0[:b, b]                                        # Q^T y
        d = np.abs(np.diag(self.R))
        rank = int(np.sum(d > max(m, b) * np.finfo(float).eps * 1e2 * max(d[0], 1e-300)))
        if rank < b:
            missing = sorted(self.piv[rank:].tolist())
            raise ValueError(
                f"the data do not excite every base parameter (rank {rank} of {b}): "
                f"not identifiable from them: {', '.join(names[k] for k in missing)}. "
                "Use a richer excitation (every joint moving, with changing velocity and direction: "
                "rne.excitation), or exclude= / fix= those parameters")

    def solve(self):
        """The least-squares solution of ``A_w x = y`` (original order and units)."""
        from scipy.linalg import solve_triangular

        z = solve_triangular(self.R, self.c)
        x = np.empty(len(z))
        x[self.piv] = z / self.scale[self.piv]
        return x

    def covariance(self, sigma2):
        from scipy.linalg import solve_triangular

        b = self.R.shape[0]
        Rinv = solve_triangular(self.R, np.eye(b))
        C = np.empty((b, b))
        C[np.ix_(self.piv, self.piv)] = (Rinv @ Rinv.T) * sigma2 / np.outer(self.scale[self.piv], self.scale[self.piv])
        return C

    def G(self, K):
        """``G`` with ``|A_w K pi - y|^2 = |G pi - Q^T y|^2 + const``."""
        return (self.R * self.scale[self.piv]) @ K[self.piv]

    def cond(self):
        sv = np.linalg.svd(self.R * self.scale[self.piv], compute_uv=False)     # A_w's (Q is orthonormal)
        return float(sv[0] / sv[-1])


def identify(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, tau: ArrayLike,
             weights: ArrayLike | Literal["joint"] | None = None, physical: bool = False,
             exclude: str | Sequence[str] = (), fix: Mapping[str, float] | None = None,
             prior: Model | ArrayLike | tuple[Model | ArrayLike, float] | None = None,
             base: BaseParameters | None = None, bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
             solver: str | None = None) -> Identified:
    """Identify the parameters from measured motion and torques: weighted least squares, optionally physical.

    Solves, over the full parameters ``pi`` (`rne.parameters`: per body
    ``m``, ``m c``, inertia about the frame origin; per joint armature,
    viscous, Coulomb +/-)::

        min | w * (tau - Y pi) |^2 + weight | s * (pi - pi_prior) |^2

    ``physical=False`` (no prior): ordinary or weighted least squares on the
    base parameters of `base_parameters` (the combinations the torques
    determine), by a column-scaled, pivoted QR factorization.
    ``physical=True``: subject to every body's pseudo-inertia ``[[tr(I)/2 E
    - I, h], [h^T, m]]`` positive semi-definite (a mass distribution has
    these parameters; Wensing, Kim and Slotine 2017), armature and friction
    ``>= 0`` and the ``bounds``: a semidefinite program, solved by cvxpy
    with Clarabel (``pip install 'rne[identify]'``).  Its size is that of
    the base parameters whatever the number of samples: the data enter
    through the ``b x b`` triangular factor of the base regressor.

    Parameters
    ----------
    model : Model
        The kinematics and the parameter layout; its own parameters only
        choose among the full parameter vectors that fit equally well (see
        `Identified.parameters`; weight `TIE_WEIGHT` = 1e-10 in the
        semidefinite program), unless ``prior`` is given.
    q, qd, qdd : array_like, shape (..., n)
        Measured (or filtered) joint positions [rad or m], velocities,
        accelerations.
    tau : array_like, shape (..., n)
        Measured joint torques [N m or N].
    weights : array_like or 'joint', optional
        None: ordinary least squares.  An array broadcast to ``tau``'s shape:
        each equation's weight, ``1 / sigma`` of its torque noise (e.g. shape
        ``(n,)``, per joint).  ``'joint'``: Gautier's two steps -- ordinary
        least squares, then each joint weighted by ``1 / sigma_j`` from its
        residual.
    physical : bool
        Constrain every body to physical consistency (above).
    exclude : str or sequence of str
        Parameters taken as zero and not estimated: names (``"Ia3"``,
        `rne.parameter_names`, 0-based) or the groups ``"friction"``,
        ``"viscous"``, ``"coulomb"``, ``"armature"``, ``"mass"``.
    fix : dict of str to float, optional
        Parameters held at given values (names or groups) [their units,
        `rne.identification.parameter_units`], e.g. ``{"m6": 0.5}``.
    prior : Model, array_like of shape (p,), or (prior, weight), optional
        A prior estimate (e.g. from CAD) that the fit is regularised towards
        with ``weight`` (default `PRIOR_WEIGHT`): ``s`` is each parameter's
        column norm in the weighted regressor, so weight 1 counts the prior as
        much as the data, and well excited parameters hardly move from the
        data's values while the poorly excited ones stay near the prior.
    base : BaseParameters, optional
        Default ``base_parameters(model, exclude=<the excluded and fixed>)``.
    bounds : dict, optional
        ``physical=True`` only: ``{name or group: (low, high)}`` (None for no
        bound), e.g. ``{"mass": (0.1, 20.0), "m6": (0.5, 0.7)}``.
    solver : str, optional
        The cvxpy solver of the semidefinite program (default Clarabel, else SCS).

    Returns
    -------
    Identified
        ``str(est)`` is a table of the estimate; ``est.model`` a `Model`.

    Raises
    ------
    ValueError
        Too few equations (fewer than ``b + 1``), or data that do not excite
        every base parameter (the weighted regressor is rank deficient): the
        message names the base parameters these data cannot determine.  Bad
        names, weights, bounds; constraints that cannot all hold.
    ImportError
        ``physical=True`` without cvxpy: ``pip install 'rne[identify]'``.

    Warns
    -----
    ConditioningWarning
        The weighted base regressor's condition number is above `COND_WARNING`.
    """
    check_model(model)
    n = model.n
    names = parameter_names(model)
    p = len(names)
    if not isinstance(physical, (bool, np.bool_)):
        raise TypeError(f"physical must be True or False, got {physical!r}")
    excluded = select(names, exclude, "exclude")
    fixed = _fixed(names, fix)
    both = sorted(set(excluded) & set(fixed))
    if both:
        raise ValueError(f"exclude and fix name the same parameters: {', '.join(names[k] for k in both)}")
    known = {**{k: 0.0 for k in excluded}, **fixed}
    limits = _bounds(names, bounds)
    if limits and not physical:
        raise ValueError("bounds need physical=True (the unconstrained fit is plain least squares)")
    if set(limits) & set(known):
        raise ValueError(f"bounds on fixed or excluded parameters: "
                         f"{', '.join(names[k] for k in sorted(set(limits) & set(known)))}")
    reference, weight, has_prior = _prior(prior, model)
    for k, v in known.items():
        reference[k] = v
    if base is None:
        base = base_parameters(model, exclude=[names[k] for k in sorted(known)])
    elif not isinstance(base, BaseParameters) or base.combination.shape[1] != p:
        raise TypeError("base must be the BaseParameters of this model (rne.base_parameters(model))")
    elif known and np.any(base.combination[:, sorted(known)] != 0):
        raise ValueError("base was computed with the fixed or excluded parameters free: pass "
                         "base=rne.base_parameters(model, exclude=[...those names...]) or leave base out")
    Y, shape = stacked(model, q, qd, qdd)
    t = Batch(model, tau=tau)
    if t.shape != shape:
        raise ValueError(f"tau must have the shape of the joint arrays, {shape + (n,)}, got {np.shape(tau)}")
    tau = np.asarray(tau, float).reshape(-1)
    Afull = Y.reshape(-1, p)
    cols = sorted(known)
    y = tau - (Afull[:, cols] @ np.array([known[k] for k in cols]) if cols else 0.0)
    A = Afull[:, base.columns]
    m, b = A.shape
    if m <= b:
        raise ValueError(f"too few data to identify {b} base parameters: {m} equations "
                         f"({m // n} states of {n} joints); give at least {b // n + 1} states, "
                         "and many more for a good estimate")
    with blas_threads():
        if isinstance(weights, str):
            if weights != "joint":
                raise ValueError(f"weights must be None, an array or 'joint', got {weights!r}")
            first = _QR(A, y, base.names)
            rms = np.sqrt(np.mean((y - A @ first.solve()).reshape(-1, n) ** 2, axis=0))
            floor = 1e-9 * rms.max() if rms.max() > 0 else 1.0                # exact data: any weights
            w = np.broadcast_to(1.0 / np.maximum(rms, floor), (m // n, n)).reshape(-1)
            weighting = "joint"
        else:
            w = _weights(weights, shape + (n,), n)
            w = None if w is None else w.reshape(-1)  # type: ignore[assignment]  # None: unweighted
            weighting = "none" if w is None else "given"
        Aw, yw = (A, y) if w is None else (A * w[:, None], y * w)
        used = m if w is None else int(np.count_nonzero(w))            # equations with a weight
        if used <= b:
            raise ValueError(f"too few data to identify {b} base parameters: {used} equations have a nonzero weight")
        qr = _QR(Aw, yw, base.names)
        K = np.asarray(base.combination)
        ny = max(float(np.linalg.norm(yw)), 1e-300)
        G, c = qr.G(K) / ny, qr.c / ny
        scale = _scales(Afull if w is None else Afull * w[:, None], names) / ny
        if has_prior and weight > 0:                                     # regularised: over the full parameters
            H = np.vstack([G, np.sqrt(weight) * np.diag(scale)])
            pi = np.linalg.lstsq(H, np.concatenate([c, np.sqrt(weight) * scale * reference]), rcond=None)[0]
            for k, v in known.items():
                pi[k] = v
            x = K @ pi
        else:
            x = qr.solve()
            pi = _closest(K, scale, reference, x)
        res = yw - Aw @ x
        sigma2 = float(res @ res) / (used - b)
        if has_prior and weight > 0:
            Hinv = np.linalg.pinv(H.T @ H)
            Cpi = Hinv @ (G.T @ G) @ Hinv * sigma2 / ny ** 2
            C = K @ Cpi @ K.T
        else:
            C = qr.covariance(sigma2)
        cond = qr.cond()
    unconstrained = float(np.linalg.norm(y - A @ x) / max(np.linalg.norm(tau), 1e-300))
    info = None
    if physical:
        with blas_threads():
            pi, info = _physical.solve(G, c, scale, reference, max(weight, TIE_WEIGHT), n, known, limits, solver)
        x = K @ pi
    raw = y - A @ x
    if cond > COND_WARNING:
        worst = np.argsort(-np.sqrt(np.diag(C)) / np.maximum(np.abs(x), 1e-300))[:3]
        warnings.warn(ConditioningWarning(
            f"the weighted base regressor's condition number is {cond:.3g} (above {COND_WARNING:g}): torque errors "
            f"may be amplified {cond:.3g} times into the parameters (worst determined: "
            f"{', '.join(base.names[k].split(' ')[0] for k in worst)}). Design the motion for it "
            "(rne.excitation), record more of it, or estimate fewer parameters (exclude=, fix=, prior=)"),
            stacklevel=2)
    problem = _Problem(G=G, c=c, scale=scale, reference=reference, known=known, solver=solver)
    return Identified(
        values=x, std=np.sqrt(np.maximum(np.diag(C), 0.0)), names=base.names, cond=cond,
        residual=float(np.linalg.norm(raw) / max(np.linalg.norm(tau), 1e-300)),
        rms=np.sqrt(np.mean(raw.reshape(-1, n) ** 2, axis=0)), covariance=C, base=base, source=model,
        parameters=pi, physical=bool(physical), unconstrained_residual=unconstrained,
        fixed={names[k]: v for k, v in sorted(known.items())}, samples=m // n, weighting=weighting,
        solver=info, _problem=problem)


def _closest(K, scale, reference, x):
    """The parameters closest to ``reference`` (in the norm of ``scale``) with base parameters ``x``."""
    Ks = K / scale
    return reference + np.linalg.pinv(Ks) @ (x - K @ reference) / scale
