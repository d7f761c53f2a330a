"""Inverse and forward dynamics: the public functions.

The equations of motion are Craig's eq. 6.59 with friction and armature::

    tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)

``M`` includes the joint-side armature ``gear_ratio**2 * armature`` on its
diagonal; ``F(qd) = viscous qd + coulomb sign(qd)`` (asymmetric magnitudes for
``qd > 0`` and ``qd < 0``).  Every function is batched: joint arrays have
shape ``(..., n)`` and results keep the leading shape.

Each call is *check, choose, run*: the arguments are checked
(`rne._checks.Batch`), `rne.codegen.policy` chooses between the model's
generated kernel and the reference path, and the chosen one runs.  The
reference path (``kernel=False``) is the algorithm of `rne.algorithms`
itself on NumPy rows; both agree to rounding.
"""

from __future__ import annotations

import numpy as np

from ._checks import Batch, chunked, gravity as _gravity, stack
from ._dask import dask_blocks
from ._vec import Vec
from .algorithms import KINDS
from .algorithms.coriolis import coriolis
from .algorithms.energy import energy as _energy
from .algorithms.kinematics import joint_transforms, world_frames
from .algorithms.rnea import friction
from .codegen import cache, policy
from .model import Model
from .numbers import FLOATS, ROWS, Singular

__all__ = [
    "reference",
    "on_floats",
    "on_rows",
    "singular_error",
    "rnea",
    "bias_torques",
    "gravity_torques",
    "friction_torques",
    "mass_matrix",
    "coriolis_matrix",
    "forward_dynamics",
    "energy",
]


def _evaluate(kind, model, gravity, kernel, arrays):
    """A checked call: the model's kernel where it pays, else the reference path.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    model, gravity, kernel
        The caller's arguments.
    arrays : dict of array_like, shape (..., n)
        The joint arrays by name, in the kind's argument order.

    Returns
    -------
    ndarray, shape (..., n) or (..., n, n)
    """
    b = Batch(model, **arrays)
    spec = KINDS[kind]
    g = _gravity(model, gravity) if spec.gravity else None
    rows = [b[name] for name in arrays]
    try:
        store = cache.of(model) if kernel is not False else None      # kernel=False: straight to the algorithm
        if store is not None and policy.use_kernel(store, kernel, kind, b.size):
            mode = "arg" if g is not None and g != store.gravity else "model"
            out = store.get(kind, b.dtype, mode).rows(rows + [g] if mode == "arg" else rows, b.size, b.dtype)
        else:
            out = reference(kind, model.constants, g, rows, b.dtype)
    except Singular as err:
        raise singular_error(model, b["q"][:, err.index or 0], err.index if b.size > 1 else None) from None
    return b.matrix(out.reshape(spec.shape(model.n) + (b.size,)))


def reference(kind, c, g, rows, dtype):
    """The reference path: the algorithm itself on ``(n, N)`` rows, in bounded chunks.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    c : rne.model.Constants
    g : sequence of 3 floats or None
        Gravity [m/s^2]; None is the model's.
    rows : list of ndarray, shape (n, N)
    dtype : numpy dtype

    Returns
    -------
    ndarray, shape (size, N)
    """
    spec = KINDS[kind]
    g = Vec(*(g if g is not None else c.gravity))
    eps = float(np.finfo(dtype).eps)
    return chunked(lambda *r: stack(spec.fn(c, ROWS, g, *r, eps=eps), r[0].shape[-1], dtype), *rows)


def on_floats(kind, model, kernel=None):
    """``fn(*lists) -> list``: one kind of one model for repeated one-state calls on floats.

    The model's kernel on Python floats where the policy takes it, else the
    algorithm itself on Python floats.  No argument checks (the caller's
    job); a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if policy.use_kernel(store, kernel, kind, 1):
        return store.get(kind).single
    spec, c = KINDS[kind], model.constants
    return lambda *x: spec.fn(c, FLOATS, c.gravity, *x)


def on_rows(kind, model, size, dtype, kernel=None):
    """``fn(*rows) -> (size, N)``: one kind for repeated batched calls on ``(n, N)`` rows.

    Chosen once, by the policy, for batches of ``size`` states; no argument
    checks; a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if policy.use_kernel(store, kernel, kind, size):
        kern = store.get(kind, dtype)
        return lambda *rows: kern.rows([np.asarray(r) for r in rows], len(rows[0][0]), dtype)
    return lambda *rows: reference(kind, model.constants, None, [np.asarray(r) for r in rows], dtype)


def singular_error(model, q, index=None):
    """The error for a singular mass matrix at joint positions ``q`` (n,), state ``index`` of a batch."""
    q = np.asarray(q, float)
    M = reference("mass", model.constants, None, [q[:, None]], np.float64)
    smallest = np.linalg.eigvalsh(M.reshape(model.n, model.n))[0]
    where = "" if index is None else f"state {index} of the batch, "
    return ValueError(
        f"the mass matrix is singular to working precision at {where}q = {np.round(q, 6).tolist()} "
        f"(smallest eigenvalue {smallest:.3g}); check for massless links or zero inertia about a joint axis")


@dask_blocks
def rnea(model, q, qd, qdd, gravity=None, kernel=None):
    """Inverse dynamics by recursive Newton-Euler (Craig sec. 6.5).

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
        Joint positions [rad or m], velocities [rad/s or m/s] and accelerations
        [rad/s^2 or m/s^2].  Leading shapes broadcast.
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    kernel : bool, optional
        None (default): run the model's generated kernel (`rne.codegen`:
        straight-line code, Python floats for one state, NumPy rows for a
        batch) where it pays (`rne.codegen.policy`); False: the reference path
        (the algorithm itself on NumPy rows); True: always the kernel.  The
        results agree to rounding.  The same holds for `bias_torques`,
        `gravity_torques`, `mass_matrix` and `forward_dynamics`.

    Returns
    -------
    tau : ndarray, shape (..., n)
        ``M qdd + C qd + g + F(qd)`` [N m or N], armature included.
    """
    if gravity is None and kernel is None and type(model) is Model:                # the one-state fast path
        out = cache.of(model).one_state("rnea")(q, qd, qdd)
        if out is not None:
            return out
    return _evaluate("rnea", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd))


@dask_blocks
def bias_torques(model, q, qd, gravity=None, kernel=None):
    """Velocity, gravity and friction torques ``h = C qd + g + F(qd) = rnea(q, qd, 0)``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    h : ndarray, shape (..., n)
        [N m or N]
    """
    if gravity is None and kernel is None and type(model) is Model:                # the one-state fast path
        out = cache.of(model).one_state("bias")(q, qd)
        if out is not None:
            return out
    return _evaluate("bias", model, gravity, kernel, dict(q=q, qd=qd))


@dask_blocks
def gravity_torques(model, q, gravity=None, kernel=None):
    """Gravity load ``g(q)``: the torques that hold the arm still (Corke's gravload).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    g : ndarray, shape (..., n)
        [N m or N]
    """
    if gravity is None and kernel is None and type(model) is Model:                # the one-state fast path
        out = cache.of(model).one_state("gravity")(q)
        if out is not None:
            return out
    return _evaluate("gravity", model, gravity, kernel, dict(q=q))


@dask_blocks
def mass_matrix(model, q, kernel=None):
    """Joint-space inertia matrix ``M(q)`` (composite rigid body algorithm).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    M : ndarray, shape (..., n, n)
        Symmetric positive (semi-)definite; armature ``gear_ratio**2 * armature``
        on the diagonal.
    """
    if kernel is None and type(model) is Model:                # the one-state fast path
        out = cache.of(model).one_state("mass")(q)
        if out is not None:
            return out
    return _evaluate("mass", model, None, kernel, dict(q=q))


@dask_blocks
def forward_dynamics(model, q, qd, tau, gravity=None, kernel=None):
    """Joint accelerations from torques: ``M qdd = tau - h`` (CRBA and a sparse ``L^T D L``).

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    tau : array_like, shape (..., n)
        Applied joint torques [N m or N].
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    qdd : ndarray, shape (..., n)
        [rad/s^2 or m/s^2]

    Raises
    ------
    ValueError
        If ``M`` is singular at some state (massless bodies behind a joint, zero
        inertia about a joint axis); the message gives the joint positions.
    """
    if gravity is None and kernel is None and type(model) is Model:                # the one-state fast path
        out = cache.of(model).one_state("fd")(q, qd, tau)
        if out is not None:
            return out
    return _evaluate("fd", model, gravity, kernel, dict(q=q, qd=qd, tau=tau))


@dask_blocks
def friction_torques(model, qd):
    """Joint friction ``F(qd) = viscous qd + coulomb sign(qd)``.

    The Coulomb magnitude is ``coulomb[:, 0]`` for ``qd > 0`` and
    ``coulomb[:, 1]`` for ``qd < 0``; zero at ``qd = 0``.  ``F`` is the torque
    the joint's actuator spends on friction (it enters ``rnea`` with a plus
    sign, and acts on the arm as ``-F``), so it dissipates energy:
    ``qd . F(qd) >= 0``.

    Parameters
    ----------
    model : Model
    qd : array_like, shape (..., n)
        Joint velocities [rad/s or m/s].

    Returns
    -------
    F : ndarray, shape (..., n)
        Friction torques [N m or N].
    """
    b = Batch(model, qd=qd)
    c = model.constants
    return b.joints(chunked(lambda v: stack(friction(c, v, ROWS), v.shape[-1], b.dtype), b["qd"]))


@dask_blocks
def coriolis_matrix(model, q, qd):
    """Coriolis and centrifugal matrix ``C(q, qd)``.

    Built from the body Jacobians (Spong's form)::

        C = sum_k  m_k Jv_k^T dJv_k/dt + Jw_k^T (I_k dJw_k/dt + [w_k]x I_k Jw_k)

    so that ``C qd`` is the velocity term of ``rnea`` and ``dM/dt - 2 C`` is
    skew-symmetric (Craig ex. 6.17).  ``C`` is not unique; this one need not
    equal Pinocchio's entry by entry.  Cost grows as ``n^3``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)

    Returns
    -------
    C : ndarray, shape (..., n, n)
        [kg m^2/s and the matching units for prismatic joints]
    """
    b = Batch(model, q=q, qd=qd)
    c, n = model.constants, model.n

    def run(q, qd):
        C = coriolis(c, world_frames(c, joint_transforms(c, q, ROWS)), qd)
        return stack([x for row in C for x in row], q.shape[-1], b.dtype)

    return b.matrix(chunked(run, b["q"], b["qd"]).reshape(n, n, b.size))


@dask_blocks
def energy(model, q, qd):
    """Kinetic and potential energy.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)

    Returns
    -------
    kinetic : ndarray, shape (...)
        ``qd^T M qd / 2`` [J], armature included.
    potential : ndarray, shape (...)
        ``-sum_k m_k g . c_k`` [J], zero at the base origin.
    """
    b = Batch(model, q=q, qd=qd)
    c = model.constants

    def run(q, qd):
        X = joint_transforms(c, q, ROWS)
        return stack(_energy(c, X, world_frames(c, X), qd, c.gravity), q.shape[-1], b.dtype)

    kinetic, potential = chunked(run, b["q"], b["qd"])
    return kinetic.reshape(b.shape), potential.reshape(b.shape)

