"""The base parameters: the identifiable combinations of the parameters (Gautier's QR method)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import check_model
from ._blas import blas_threads
from .regressor import parameter_names, regressor, select
from .._typing import FloatArray

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["BaseParameters", "base_parameters"]


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of the parameters (the base parameters).

    ``Y[..., columns] @ (combination @ pi) == Y @ pi`` for every state and
    every ``pi`` that is zero at the `excluded` parameters, and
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
        elsewhere, ``0`` at the excluded ones) [units of parameter
        ``columns[k]`` per unit].
    names : tuple of str, shape (b,)
        Readable, e.g. ``"Izz0 + Izz1 + 0.25 m1 + ..."`` (0-based body and
        joint numbers, as `parameter_names`).
    unidentifiable : tuple of str
        The parameters that have no effect on the torques at all (zero columns).
    parameter_names : tuple of str, shape (p,)
    excluded : tuple of str
        Parameters left out of the analysis (``exclude=``): taken as known.
    """

    columns: NDArray[np.intp]
    combination: NDArray[np.float64]
    names: tuple[str, ...]
    unidentifiable: tuple[str, ...]
    parameter_names: tuple[str, ...]
    excluded: tuple[str, ...] = field(default=())

    @property
    def b(self) -> int:
        """The number of base parameters."""
        return len(self.columns)

    def of(self, pi: ArrayLike) -> FloatArray:
        """The base parameters of parameter vectors ``pi`` (..., p) -> (..., b)."""
        return np.asarray(pi, float) @ self.combination.T


def random_states(model, count, rng):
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


#: The base parameters of each model for the default arguments (per exclusion), dropped with the model.
_BASE: weakref.WeakKeyDictionary[Any, Any] = weakref.WeakKeyDictionary()


def base_parameters(model: Model, states: int | None = None, seed: int = 0, rtol: float = 1e-9,
                    exclude: str | Sequence[str] = ()) -> BaseParameters:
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
    columns, friction adds ``3 n``; bodies and joints numbered from 0):

    * a planar 2R arm (parallel z axes) in a vertical plane: 6 inertial base
      parameters, ``mx0 + l1 m1, my0, Izz0 + l1^2 m1, mx1, my1, Izz1``: body
      0 turns about a fixed axis, so only its ``Izz`` and in-plane first
      moment act, and body 1's mass folds into body 0's ``mx`` and ``Izz``;
      plus the armature ``Ia1``: 7 (``Ia0`` folds into ``Izz0``, whose column
      is also ``qdd0`` in row 0).  In a horizontal plane (gravity along the
      axes, or none) ``mx0, my0`` have no effect: 4 inertial, 5 with ``Ia1``.
    * a planar 3R arm: ``3 n = 9`` inertial in a vertical plane, ``3 n - 2 = 7``
      in a horizontal one, plus ``Ia1, Ia2``.
    * the Puma 560: every moving body keeps at most 7 of its 10 parameters
      (``Iyy_j, mz_j, m_j`` fold into ``Ixx_j`` and body ``j - 1``), 42 for
      six bodies; body 0 turns about the vertical, so only its ``Izz`` acts:
      36 inertial base parameters.  Of the armatures ``Ia0`` folds into
      ``Izz0`` and, joint 1 being perpendicular to joint 0, ``Ia1`` too (an
      isotropic inertia on body 1 gives the columns ``qdd0, qdd1``): 40,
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
    exclude : str or sequence of str
        Parameters taken as known (zero, or fixed by `identify`): single names
        (``"Ia3"``) or the groups ``"friction"``, ``"viscous"``,
        ``"coulomb"``, ``"armature"``, ``"mass"``.  Their columns are left out.

    Returns
    -------
    BaseParameters
        Computed once per model and exclusion for the default ``states``,
        ``seed`` and ``rtol`` (its arrays are read-only).
    """
    check_model(model)
    names = parameter_names(model)
    excluded = tuple(select(names, exclude, "exclude"))
    default = states is None and seed == 0 and rtol == 1e-9
    if default and excluded in _BASE.get(model, {}):
        return _BASE[model][excluded]
    n = model.n
    p = len(names)
    count = max(30, int(np.ceil(5 * p / n))) if states is None else int(states)
    if count * n < p:
        raise ValueError(f"states must give at least p = {p} equations: at least {int(np.ceil(p / n))} states")
    from scipy.linalg import qr

    W = regressor(model, *random_states(model, count, np.random.default_rng(seed))).reshape(-1, p)
    norms = np.linalg.norm(W, axis=0)
    live = norms > 1e-12 * norms.max()
    dead = ~live
    live[list(excluded)] = False
    scale = np.where(live, norms, 1.0)
    Ws = W / scale
    order = np.flatnonzero(live)
    with blas_threads():
        # W_live = Q R0 (no pivoting, blocked); R0 has W_live's column norms and inner products, so the
        # rank-revealing pivoted QR and the least squares below run on it, b x b, instead of on W
        R0 = qr(Ws[:, live], mode="r", overwrite_a=False, check_finite=False)[0][:len(order)]
        R, piv = qr(R0, mode="r", pivoting=True)
        d = np.abs(np.diag(R))
        b = int(np.sum(d > rtol * d[0]))
        r = np.abs(np.diag(R0))
        keep = r > rtol * max(r.max(), 1e-300)
        columns = order[keep]
        if len(columns) != b:                        # the natural order is ill-conditioned here: take the pivots
            keep = np.isin(order, order[piv[:b]])
            columns = order[keep]
        rest = order[~keep]
        K = np.zeros((b, p))
        K[np.arange(b), columns] = 1.0
        beta = np.linalg.lstsq(R0[:, keep], R0[:, ~keep], rcond=None)[0]
    beta[np.abs(beta) < 1e-10] = 0.0
    K[:, rest] = beta * scale[rest] / scale[columns][:, None]
    labels = tuple(names[c] + "".join(_term(K[k, j], names[j]) for j in rest if K[k, j] != 0)
                   for k, c in enumerate(columns))
    columns.flags.writeable = K.flags.writeable = False
    ex = set(excluded)
    out = BaseParameters(columns=columns, combination=K, names=labels,
                         unidentifiable=tuple(names[j] for j in np.flatnonzero(dead) if j not in ex),
                         parameter_names=names, excluded=tuple(names[j] for j in excluded))
    if default:
        _BASE.setdefault(model, {})[excluded] = out
    return out
