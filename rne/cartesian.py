"""Cartesian-space (operational-space) dynamics, Craig sec. 6.9.

For an end-effector point with Jacobian ``J`` (rows chosen by ``axes``)::

    F = Mx(q) xdd + Vx(q, qd) + Gx(q)                        (Craig 6.99)
    Mx = (J M^-1 J^T)^-1          = J^-T M J^-1 for square J  (6.100)
    Vx = Jbar^T V - Mx Jdot qd    = J^-T (V - M J^-1 Jdot qd)  (6.101)
    Gx = Jbar^T G                 = J^-T G

with ``Jbar = M^-1 J^T Mx`` (Khatib's dynamically consistent inverse), so arms
with more joints than chosen axes work too.  ``V`` holds the Coriolis and
centrifugal torques and friction, ``G`` gravity, and ``xdd = J qdd + Jdot qd``
is the rate of change of ``xd = J qd`` written in ``frame``, as in the book.
"""

from __future__ import annotations

import re
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ._checks import Batch, chunked, stack
from .algorithms.ltdl import solve
from .engine import QUIET, overflow_error, reference, singular_error
from .kinematics import tool_jacobians
from .numbers import ROWS, Singular
from .model import Model
from ._typing import FloatArray, Frame, LinkRef

__all__ = ["cartesian_dynamics", "parse_axes"]

_ROWS = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


def parse_axes(axes: str | Sequence[str] | None, n: int) -> list[int]:
    """Row indices of the Cartesian coordinates named by ``axes``.

    ``axes`` is a string of ``x, y, z`` (translation) and ``rx, ry, rz``
    (rotation) tokens, e.g. ``"xy"`` for a planar 2R, ``"xyrz"`` for a planar
    3R, ``"xyz"`` for position only, or a sequence of such tokens
    (``("x", "y", "rz")``); None means all six (arms with 6 or more joints).
    At most ``n`` distinct coordinates.
    """
    if axes is None:
        if n < 6:
            raise ValueError(f"axes must be given for a {n}-joint arm, e.g. 'xy' or 'xyrz' "
                             f"(at most {n} of x, y, z, rx, ry, rz)")
        return list(range(6))
    if isinstance(axes, str):
        tokens = re.findall(r"r?[xyz]", axes.lower()) if re.fullmatch(r"(r?[xyz])+", axes.lower()) else None
    else:
        try:
            tokens = [str(a).lower() for a in axes]
        except TypeError:
            tokens = None
        if tokens is not None and not all(t in _ROWS for t in tokens):
            tokens = None
    if not tokens:
        raise ValueError(f"axes must be a string of x, y, z, rx, ry, rz, e.g. 'xyrz'; got {axes!r}")
    rows = [_ROWS[t] for t in tokens]
    if len(set(rows)) != len(rows) or len(rows) > n:
        raise ValueError(f"axes {axes!r} must name distinct coordinates, at most {n} for this arm")
    return rows


def cartesian_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, frame: Frame = "base",
                       axes: str | Sequence[str] | None = None, link: LinkRef = None, tool: ArrayLike | None = None,
                       damping: float | None = None,
                       max_cond: float = 1e8) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cartesian-space mass matrix, velocity and gravity terms (Craig 6.99-6.101).

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
        Joint positions [rad or m] and velocities [rad/s or m/s].
    frame : 'base', 'tool', int or str
        The frame the Cartesian quantities are written in: the base frame
        {0}, the tool frame, or any link frame (a frame number ``0..n`` or a link
        name; Craig ex. 6.10 writes them in frame {2}).
    axes : str, optional
        Which Cartesian rows (see `parse_axes`): ``'xy'`` for a planar 2R,
        ``'xyrz'`` for a planar 3R; default all six.
    link : None, int or str
        The link carrying the tool (default the last).
    tool : array_like, shape (3,) or (4, 4), or str, optional
        The tool point (or pose) in that link's frame [m], e.g. ``(l2, 0, 0)``
        for the tip of Craig's two-link arm; default the link frame's origin;
        or the name of a frame (``'panda_hand_tcp'``: the link and the tool at once).
    damping : float, optional
        Damped least squares: ``Mx = (J M^-1 J^T + damping^2 I)^-1``, finite
        at and near singular configurations.
    max_cond : float
        Without damping, a Jacobian whose condition number exceeds this raises.

    Returns
    -------
    Mx : ndarray, shape (..., m, m)
        [kg, kg m, kg m^2 by row]
    Vx : ndarray, shape (..., m)
        Velocity terms (Coriolis, centrifugal, friction) [N or N m].
    Gx : ndarray, shape (..., m)
        Gravity terms [N or N m].

    Raises
    ------
    ValueError
        Near a singular configuration (condition number above ``max_cond``),
        with the condition number and the hint to pass ``damping``; for
        velocities so large that the terms overflow the dtype, naming the
        state and the argument.
    """
    b = Batch(model, q=q, qd=qd)
    c = model.constants
    q, qd = b["q"], b["qd"]
    n, N = q.shape
    rows = parse_axes(axes, n)
    if isinstance(tool, str):                            # a named frame: it is the link and the tool
        if link is not None:
            raise ValueError(f"tool {tool!r} names a frame: give it as link= or tool=, not with link={link!r}")
        link, tool = tool, None
    body = model.link_frame(link)[0]
    if body < 0:
        raise ValueError("link must be a moving link (1..n), not the base frame")
    if damping is not None and not (np.isscalar(damping) and np.isfinite(damping) and damping >= 0):
        raise ValueError(f"damping must be a finite number >= 0, got {damping!r}")
    # the velocity terms Jdot qd and V: a qd too large for the dtype is named once Vx is formed, below
    with np.errstate(**QUIET):
        J, Jd = tool_jacobians(model, q, qd, link, tool, frame)
        J, Jd = J[rows], Jd[rows]
        Jqd = np.einsum("ajN,jN->aN", Jd, qd)
        V = reference("bias", c, (0.0, 0.0, 0.0), [q, qd], b.dtype)
    # joint-space mass matrix and gravity
    M = reference("mass", c, None, [q], b.dtype).reshape(n, n, N)
    G = reference("gravity", c, None, [q], b.dtype)
    Jb = np.moveaxis(J, -1, 0)
    m = len(rows)
    if damping is None:
        s = np.linalg.svd(Jb, compute_uv=False)
        cond = s[:, 0] / np.maximum(s[:, -1], np.finfo(b.dtype).tiny)
        if np.any(cond > max_cond):
            bad = int(np.argmax(cond))
            raise ValueError(
                f"the Jacobian is singular or nearly so at state {bad} (condition number {cond[bad]:.3g} > "
                f"max_cond = {max_cond:.3g}); Cartesian dynamics are undefined there. Pass damping=... for the "
                "damped least-squares form, or choose fewer axes"
            )
    # M^-1 J^T, (N, n, m), by the sparse L^T D L: a singular M raises the clear error
    eps = float(np.finfo(b.dtype).eps)

    def solve_rows(M, rhs):
        return stack(solve(c, [list(row) for row in M], list(rhs), ROWS, eps), rhs.shape[-1], b.dtype)

    try:
        MinvJt = np.stack([chunked(solve_rows, M, J[a]) for a in range(len(rows))], axis=-1).transpose(1, 0, 2)
    except Singular as err:
        raise singular_error(model, q[:, err.index or 0], err.index if N > 1 else None) from None
    A = Jb @ MinvJt                                                           # J M^-1 J^T
    if damping:
        A = A + damping**2 * np.eye(m, dtype=b.dtype)
    Mx = np.linalg.inv(A)
    JbarT = Mx @ np.swapaxes(MinvJt, 1, 2)                                    # Jbar^T = Mx J M^-1
    with np.errstate(**QUIET):
        Vx = np.einsum("Nan,nN->Na", JbarT, V) - np.einsum("Nab,bN->Na", Mx, Jqd)
    if not np.isfinite(Vx).all():
        raise overflow_error("cartesian_dynamics", b, ("q", "qd"), Vx.T)
    Gx = np.einsum("Nan,nN->Na", JbarT, G)
    shape = b.shape
    return Mx.reshape(shape + (m, m)), Vx.reshape(shape + (m,)), Gx.reshape(shape + (m,))
