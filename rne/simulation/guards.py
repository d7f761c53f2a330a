"""Stability guards of the explicit methods."""

from __future__ import annotations

import warnings

import numpy as np

from ..dynamics import mass_matrix
from .methods import STABILITY

__all__ = ["StabilityWarning", "damping_rate", "check_stability", "warn_adaptive_coulomb"]


class StabilityWarning(RuntimeWarning):
    """An explicit method's step exceeds the stability limit of the arm's damping."""


def damping_rate(model, q):
    """Fastest decay rate of the viscous friction, ``max eig(M(q)^-1 B)`` [1/s].

    An explicit method with step ``h`` is stable on the damping only if
    ``h * damping_rate <= STABILITY[method]``.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m]; the largest rate over the batch is returned.

    Returns
    -------
    float
    """
    B = np.asarray(model.viscous, float)
    if not np.any(B):
        return 0.0
    M = mass_matrix(model, q).reshape(-1, model.n, model.n).astype(float)
    L = np.linalg.cholesky(M)                         # eig(M^-1 B) = eig(L^-1 B L^-T)
    Li = np.linalg.inv(L)
    return float(np.max(np.linalg.eigvalsh(Li @ (B[:, None] * np.swapaxes(Li, -1, -2)))))


def check_stability(model, method, q, h):
    """Warn when an explicit step exceeds the damping's stability limit at ``q``."""
    if method not in STABILITY:
        return
    rate = damping_rate(model, q)
    if h * rate > STABILITY[method]:
        warnings.warn(
            f"method {method!r} with step {h:g} s is unstable on this arm's viscous friction: "
            f"h * max eig(M^-1 B) = {h * rate:.3g} exceeds its stability limit {STABILITY[method]:g} "
            f"(at the start state); use method='implicit_damping' (stable for any damping) "
            f"or dt <= {STABILITY[method] / rate:.3g} s",
            StabilityWarning, stacklevel=3,
        )


def warn_adaptive_coulomb(model, method):
    if np.any(model.coulomb):
        warnings.warn(
            f"adaptive method {method!r} on Coulomb friction: the friction jumps at qd = 0, so the "
            "error control shrinks the step at every stick or reversal and the run can crawl; "
            "method='implicit_damping' treats stick-slip exactly",
            RuntimeWarning, stacklevel=3,
        )
