"""The torque regressor, the base parameters and identification: the public functions.

The equations of motion are linear in the inertial, armature and friction
parameters::

    tau = rnea(model, q, qd, qdd) = Y(q, qd, qdd) @ pi

with ``pi = parameters(model)`` (``p = 14 n`` entries, `rne.transform`): per
body ``m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` -- the inertia
about the origin of rne's joint frame {i}, in its axes (for DH and modified-DH
models the joint frame of the convention; for URDF models Pinocchio's joint
frame, turned so that the joint axis is z when the URDF axis is not) -- then
per joint the reflected armature, viscous, Coulomb (+) and Coulomb (-)
coefficients.  `regressor` is the Newton-Euler recursion itself run with the
parameters as linear forms (`rne.algorithms.regressor`), so it is exact to
rounding, batched and generated as a kernel like `rne.rnea`.

Not every parameter shows in the torques: `base_parameters` finds the
identifiable combinations numerically (Gautier's QR method) and `identify`
estimates them from measured motion by (weighted) least squares.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ._checks import Batch, check_model
from ._dask import dask_blocks
from .dynamics import _evaluate, _one_state
from .transform import parameter_names as _parameter_names, parameter_vector

__all__ = ["parameters", "parameter_names", "regressor", "BaseParameters", "base_parameters", "Identified",
           "identify"]


def parameters(model):
    """The parameter vector ``pi`` of a model: ``rnea == regressor @ pi``.

    Parameters
    ----------
    model : Model

    Returns
    -------
    pi : ndarray, shape (14 n,)
        Per body ``i`` (entries ``10 i .. 10 i + 9``): mass [kg], first moment
        ``m c`` [kg m], rotational inertia about the origin of joint frame {i}
        ``Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` [kg m^2], all in joint frame {i}
        (Pinocchio's ``Inertia.toDynamicParameters`` order; for a model from
        `rne.urdf.to_pinocchio` equal to it).  Then per joint (entries ``10 n
        + 4 i ..``): reflected armature ``gear_ratio**2 armature`` [kg m^2 or
        kg], viscous [N m s/rad or N s/m], Coulomb for ``qd > 0`` and for
        ``qd < 0`` [N m or N].  `parameter_names` names them;
        ``model.with_parameters(pi)`` is the inverse.
    """
    return parameter_vector(check_model(model))


def parameter_names(model):
    """Names of the entries of `parameters`: ``("m1", "mx1", ..., "Izz1", ..., "Ia1", "fv1", "fc1+", "fc1-", ...)``.

    ``i`` is Craig's link number (body ``i - 1``); ``mx1`` is ``m1 c1x``.
    """
    return _parameter_names(check_model(model))


def regressor(model, q, qd, qdd, gravity=None, kernel=None):
    """The joint torque regressor ``Y``: ``rnea(model, q, qd, qdd) == Y @ parameters(model)``.

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
        Joint positions [rad or m], velocities and accelerations.
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    kernel : bool, optional
        See `rne.rnea`: the regressor has a generated kernel too.

    Returns
    -------
    Y : ndarray, shape (..., n, 14 n)
        Column ``k`` is the torque per unit of parameter ``k`` (see
        `parameters`): ``Y[..., i, 10 j:10 j + 10]`` is zero unless body
        ``j`` is joint ``i``'s or beyond it; the armature column of joint
        ``i`` is ``qdd_i`` in row ``i``, the friction columns ``qd_i``,
        ``[qd_i > 0]`` and ``-[qd_i < 0]``.

    Examples
    --------
    Torques for many parameter sets from one evaluation::

        Y = rne.regressor(arm, q, qd, qdd)            # (T, n, p)
        taus = Y @ Pi.T                               # Pi: (S, p) parameter sets -> (T, n, S)

    Pinocchio's ``computeJointTorqueRegressor(pm, data, q, qd, qdd)`` is
    ``Y[:, :10 n]`` for ``pm = rne.urdf.to_pinocchio(model)``.
    """
    if gravity is None and kernel is None:                                          # the one-state fast path
        out = _one_state(model, "regressor")(q, qd, qdd)
        if out is not None:
            return out
    return _regressor(model, q, qd, qdd, gravity, kernel)


@dask_blocks
def _regressor(model, q, qd, qdd, gravity=None, kernel=None):
    """`regressor` past its fast path: the checked call, lazy on dask arrays."""
    return _evaluate("regressor", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd))


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of the parameters (the base parameters).

    ``Y[..., columns] @ (combination @ pi) == Y @ pi`` for every state, and
    ``Y[..., columns]`` has full column rank ``b``.

    Attributes
    ----------
    columns : ndarray of int, shape (b,)
        The parameters kept (indices into `parameters`), in order: each is the
        first, in the order of `parameters`, that is not a combination of the
        ones before it.
    combination : ndarray, shape (b, p)
        Row ``k``: base parameter ``k`` as a combination of all parameters
        (``1`` at ``columns[k]``, the regrouped parameters' coefficients
        elsewhere) [units of parameter ``columns[k]`` per unit].
    names : tuple of str, shape (b,)
        Readable, e.g. ``"Izz1 + Izz2 + 0.25 m2 + ..."``.
    unidentifiable : tuple of str
        The parameters that have no effect on the torques at all (zero columns).
    parameter_names : tuple of str, shape (p,)
    """

    columns: np.ndarray
    combination: np.ndarray
    names: tuple
    unidentifiable: tuple
    parameter_names: tuple

    @property
    def b(self):
        """The number of base parameters."""
        return len(self.columns)

    def of(self, pi):
        """The base parameters of parameter vectors ``pi`` (..., p) -> (..., b)."""
        return np.asarray(pi, float) @ self.combination.T


def _states(model, count, rng):
    """Random joint states: angles over a turn, prismatic joints within their limits (or +-1 m)."""
    n = model.n
    lo, hi = model.qlim[:, 0].copy(), model.qlim[:, 1].copy()
    lo = np.where(np.isfinite(lo), lo, np.where(model.prismatic, -1.0, -np.pi))
    hi = np.where(np.isfinite(hi), hi, np.where(model.prismatic, 1.0, np.pi))
    q = lo + (hi - lo) * rng.random((count, n))
    return q, rng.normal(size=(count, n)), rng.normal(size=(count, n))


def _term(coef, name):
    text = f"{abs(coef):.6g} {name}" if not np.isclose(abs(coef), 1.0, rtol=1e-12, atol=0) else name
    return (" - " if coef < 0 else " + ") + text


#: The base parameters of each model for the default arguments, dropped with the model.
_BASE = weakref.WeakKeyDictionary()


def base_parameters(model, states=None, seed=0, rtol=1e-9):
    """The base parameters of a model, by Gautier's numerical QR method.

    The regressor is stacked over random states (``W``, ``states * n`` rows,
    gravity as in the model), its columns scaled to unit norm, and factored
    ``W = Q R`` with column pivoting: the rank ``b`` is the number of
    ``|R_kk| > rtol |R_00|``.  The base columns are then the first columns,
    in parameter order, that are independent of the ones before them (a QR
    factorization without pivoting, checked against ``b``), so the regrouping
    reads like Khalil's rules: a later link's mass, first moment ``mz`` and
    ``Iyy`` fold into earlier parameters.  The coefficients of the regrouped
    parameters solve ``W_base K = W_rest`` (least squares, exact to rounding).

    The counts this gives (our ``p = 14 n`` columns: 10 inertial, armature and
    three friction per joint; each joint's friction columns are always
    identifiable, so the counts below are of the inertial and armature
    columns, friction adds ``3 n``):

    * a planar 2R arm (parallel z axes) in a vertical plane: 6 inertial base
      parameters, ``mx1 + l1 m2, my1, Izz1 + l1^2 m2, mx2, my2, Izz2``: link 1
      turns about a fixed axis, so only its ``Izz`` and in-plane first moment
      act, and link 2's mass folds into link 1's ``mx`` and ``Izz``; plus the
      armature ``Ia2``: 7 (``Ia1`` folds into ``Izz1``, whose column is also
      ``qdd1`` in row 1).  In a horizontal plane (gravity along the axes, or
      none) ``mx1, my1`` have no effect: 4 inertial, 5 with ``Ia2``.
    * a planar 3R arm: ``3 n = 9`` inertial in a vertical plane, ``3 n - 2 = 7``
      in a horizontal one, plus ``Ia2, Ia3``.
    * the Puma 560: every moving link keeps at most 7 of its 10 parameters
      (``Iyy_j, mz_j, m_j`` fold into ``Ixx_j`` and link ``j - 1``), 42 for
      six links; link 1 turns about the vertical, so only its ``Izz`` acts:
      36 inertial base parameters.  Of the armatures ``Ia1`` folds into
      ``Izz1`` and, joint 2 being perpendicular to joint 1, ``Ia2`` too (an
      isotropic inertia on link 2 gives the columns ``qdd1, qdd2``): 40,
      and 58 with the friction.

    Parameters
    ----------
    model : Model
    states : int, optional
        Number of random states (default ``max(30, 5 p / n)``).
    seed : int
        Seed of the random states.
    rtol : float
        Rank tolerance relative to the largest diagonal of ``R``.

    Returns
    -------
    BaseParameters
        Computed once per model for the default arguments (its arrays are
        read-only).
    """
    check_model(model)
    default = states is None and seed == 0 and rtol == 1e-9
    if default and model in _BASE:
        return _BASE[model]
    n = model.n
    names = _parameter_names(model)
    p = len(names)
    count = max(30, int(np.ceil(5 * p / n))) if states is None else int(states)
    if count * n < p:
        raise ValueError(f"states must give at least p = {p} equations: at least {int(np.ceil(p / n))} states")
    W = regressor(model, *_states(model, count, np.random.default_rng(seed))).reshape(-1, p)
    norms = np.linalg.norm(W, axis=0)
    live = norms > 1e-12 * norms.max()
    scale = np.where(live, norms, 1.0)
    Ws = W / scale
    from scipy.linalg import qr

    R, piv = qr(Ws[:, live], mode="r", pivoting=True)
    d = np.abs(np.diag(R))
    b = int(np.sum(d > rtol * d[0]))
    r = np.abs(np.diag(qr(Ws[:, live], mode="r")[0]))
    order = np.flatnonzero(live)
    columns = order[r > rtol * max(r.max(), 1e-300)]
    if len(columns) != b:                        # the natural order is ill-conditioned here: take the pivots
        columns = np.sort(order[piv[:b]])
    rest = np.setdiff1d(np.arange(p), columns)
    K = np.zeros((b, p))
    K[np.arange(b), columns] = 1.0
    beta = np.linalg.lstsq(Ws[:, columns], Ws[:, rest], rcond=None)[0]
    beta[np.abs(beta) < 1e-10] = 0.0
    K[:, rest] = beta * scale[rest] / scale[columns][:, None]
    K[:, ~live] = 0.0
    labels = tuple(names[c] + "".join(_term(K[k, j], names[j]) for j in rest if K[k, j] != 0)
                   for k, c in enumerate(columns))
    columns.flags.writeable = K.flags.writeable = False
    out = BaseParameters(columns=columns, combination=K, names=labels,
                         unidentifiable=tuple(names[j] for j in np.flatnonzero(~live)), parameter_names=names)
    if default:
        _BASE[model] = out
    return out


@dataclass(frozen=True)
class Identified:
    """The estimate of `identify`.

    Attributes
    ----------
    values : ndarray, shape (b,)
        The base parameters (units of their leading parameter).
    std : ndarray, shape (b,)
        Their standard deviations, from the residual's variance and
        ``(A^T A)^-1`` (``A`` the weighted base regressor).
    names : tuple of str, shape (b,)
    cond : float
        2-norm condition number of the weighted base regressor ``A``: how much
        torque noise the excitation amplifies (a common target: below a few
        hundred).
    residual : float
        Relative residual ``|tau - Y_b values| / |tau|`` of the fit.
    rms : ndarray, shape (n,)
        Root-mean-square residual torque per joint [N m or N].
    covariance : ndarray, shape (b, b)
    base : BaseParameters
    model : Model
    """

    values: np.ndarray
    std: np.ndarray
    names: tuple
    cond: float
    residual: float
    rms: np.ndarray
    covariance: np.ndarray
    base: BaseParameters
    model: Model

    def predict(self, q, qd, qdd, values=None):
        """Torques of the identified model, ``Y[..., columns] @ values``, shape ``(..., n)``.

        ``values`` (..., b) may give other base-parameter sets (e.g. samples).
        """
        Yb = regressor(self.model, q, qd, qdd)[..., self.base.columns]
        return Yb @ (self.values if values is None else np.asarray(values, float))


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


def identify(model, q, qd, qdd, tau, weights=None, base=None):
    """Identify the base parameters from measured motion and torques (weighted least squares).

    Solves ``min | w * (tau - Y[..., columns] @ x) |`` over all samples and
    joints, with the base parameters of `base_parameters`.

    Parameters
    ----------
    model : Model
        Gives the kinematics and the parameter layout (its inertial values are
        not used).
    q, qd, qdd : array_like, shape (..., n)
        Measured (or filtered) joint positions, velocities, accelerations.
    tau : array_like, shape (..., n)
        Measured joint torques [N m or N].
    weights : array_like or 'joint', optional
        None: ordinary least squares.  An array broadcast to ``tau``'s shape:
        each equation's weight, ``1 / sigma`` of its torque noise (e.g. shape
        ``(n,)``, per joint).  ``'joint'``: Gautier's two steps -- ordinary
        least squares, then each joint weighted by ``1 / sigma_j`` from its
        residual.
    base : BaseParameters, optional
        Default ``base_parameters(model)``.

    Returns
    -------
    Identified

    Raises
    ------
    ValueError
        Too few equations (fewer than ``b + 1``), or data that do not excite
        every base parameter (the weighted regressor is rank deficient): the
        message names the base parameters these data cannot determine.
    """
    check_model(model)
    n = model.n
    base = base_parameters(model) if base is None else base
    if not isinstance(base, BaseParameters) or base.combination.shape[1] != 14 * n:
        raise TypeError("base must be the BaseParameters of this model (rne.base_parameters(model))")
    Yb = regressor(model, q, qd, qdd)[..., base.columns]
    shape = Yb.shape[:-1]
    t = Batch(model, tau=tau)
    if t.shape != shape[:-1]:
        raise ValueError(f"tau must have the shape of the joint arrays, {shape}, got {np.shape(tau)}")
    tau = np.asarray(tau, float).reshape(-1)
    A = Yb.reshape(-1, base.b).astype(float)
    m, b = A.shape
    if m <= b:
        raise ValueError(f"too few data to identify {b} base parameters: {m} equations "
                         f"({m // n} states of {n} joints); give at least {b // n + 1} states, "
                         "and many more for a good estimate")
    if isinstance(weights, str):
        if weights != "joint":
            raise ValueError(f"weights must be None, an array or 'joint', got {weights!r}")
        first = identify(model, q, qd, qdd, tau.reshape(shape), base=base)
        floor = 1e-9 * first.rms.max() if first.rms.max() > 0 else 1.0       # exact data: any weights
        w = np.broadcast_to(1.0 / np.maximum(first.rms, floor), shape).reshape(-1)
    else:
        w = _weights(weights, shape, n)
        w = None if w is None else w.reshape(-1)
    Aw, yw = (A, tau) if w is None else (A * w[:, None], tau * w)
    scale = np.linalg.norm(Aw, axis=0)
    from scipy.linalg import qr, solve_triangular

    Q, R, piv = qr(Aw / np.where(scale > 0, scale, 1.0), mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > max(m, b) * np.finfo(float).eps * 1e2 * max(d[0], 1e-300)))
    if rank < b:
        missing = sorted(piv[rank:].tolist())
        raise ValueError(
            f"the data do not excite every base parameter (rank {rank} of {b}): "
            f"not identifiable from them: {', '.join(base.names[k] for k in missing)}. "
            "Use a richer excitation: every joint moving, with changing velocity and direction")
    z = solve_triangular(R, Q.T @ yw)
    x = np.empty(b)
    x[piv] = z / scale[piv]
    res = yw - Aw @ x
    used = m if w is None else int(np.count_nonzero(w))            # equations with a weight
    if used <= b:
        raise ValueError(f"too few data to identify {b} base parameters: {used} equations have a nonzero weight")
    sigma2 = float(res @ res) / (used - b)
    Rinv = solve_triangular(R, np.eye(b))
    C = np.empty((b, b))
    C[np.ix_(piv, piv)] = (Rinv @ Rinv.T) * sigma2 / np.outer(scale[piv], scale[piv])
    raw = tau - A @ x
    sv = np.linalg.svd(R * scale[piv], compute_uv=False)          # A_w's singular values (Q is orthonormal)
    return Identified(
        values=x, std=np.sqrt(np.diag(C)), names=base.names, cond=float(sv[0] / sv[-1]),
        residual=float(np.linalg.norm(raw) / max(np.linalg.norm(tau), 1e-300)),
        rms=np.sqrt(np.mean(raw.reshape(-1, n) ** 2, axis=0)), covariance=C, base=base, model=model)
