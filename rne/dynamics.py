"""Inverse and forward dynamics: the public functions.

The equations of motion are Craig's eq. 6.59 with friction and armature::

    tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)

``M`` includes the joint-side armature ``gear_ratio**2 * armature`` on its
diagonal; ``F(qd) = viscous qd + coulomb sign(qd)`` (asymmetric magnitudes for
``qd > 0`` and ``qd < 0``).  Every function is batched: joint arrays have
shape ``(..., n)`` and results keep the leading shape.

Each function is its docstring, a one-state fast path and one call of the
engine, `rne.engine`: *check, choose, run* (the arguments checked,
`rne.codegen.policy` choosing between the model's compiled kernel, its
generated kernel and the reference path, the chosen one run).  The reference
path (``kernel=False``) is the algorithm of `rne.algorithms` itself on NumPy
rows; every path agrees to rounding.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import engine
from ._checks import Batch, chunked, one_state_again, stack
from ._dask import dask_blocks
from .algorithms import KINDS
from .algorithms.coriolis import coriolis
from .algorithms.energy import energy as _energy
from .algorithms.kinematics import joint_transforms, world_frames
from .algorithms.rnea import friction
from .codegen import cache
from .model import Model
from .numbers import ROWS
from ._typing import FloatArray

__all__ = [
    "rnea",
    "bias_torques",
    "gravity_torques",
    "friction_torques",
    "mass_matrix",
    "coriolis_matrix",
    "forward_dynamics",
    "energy",
]


_FAST = {kind: cache.fast(kind) for kind in KINDS}
_FAST_RNEA, _FAST_FD = _FAST["rnea"], _FAST["fd"]


def rnea(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: ArrayLike | None = None,
         kernel: bool | None = None, *, f_tool: ArrayLike | None = None, tool: ArrayLike | None = None,
         f_ext: ArrayLike | None = None) -> FloatArray:
    """Inverse dynamics by recursive Newton-Euler (Craig sec. 6.5), with external wrenches.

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
    f_tool : array_like, shape (..., 6), optional
        ``[f; n]``: the wrench the end effector exerts ON the environment
        (Craig's ``f_{N+1}, n_{N+1}``, sec. 6.5), base-frame axes [N, N m],
        the moment taken about the tool point: the origin of the last link's
        frame (the frame ``fkine(model, q)`` reports), or ``tool``.  ``tau``
        gains ``jacobian(model, q, frame="base", tool=tool).T @ f_tool``.
        Batched like ``q``.
    tool : array_like, shape (3,) or (4, 4), optional
        The tool point [m] in the last link's frame (of a pose, only the origin
        matters: ``f_tool`` is in base axes), e.g. Craig's tool frame {T}.
    f_ext : array_like, shape (..., n, 6), optional
        ``f_ext[..., i, :] = [f; n]``: the wrench the environment exerts ON
        body ``i`` (link ``i + 1``), base-frame axes [N, N m], the moment
        about the origin of that link's frame, ``fkine(model, q, link=i + 1)``.
        ``tau`` loses ``sum_i jacobian(model, q, link=i + 1).T @ f_ext[..., i, :]``.
        Batched like ``q``.

    Returns
    -------
    tau : ndarray, shape (..., n)
        ``M qdd + C qd + g + F(qd)`` [N m or N], armature included, plus the
        wrenches' ``J^T`` terms.

    Examples
    --------
    The Puma 560 at rest pressing on a table: its hand pushes 20 N down (the
    table pushes 20 N up on the hand)::

        arm, q, zero = rne.models.puma560(), rne.models.puma560.qn, np.zeros(6)
        push = np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])          # f_{N+1}: hand ON the table
        tau = rne.rnea(arm, q, zero, zero, f_tool=push)
        J = rne.jacobian(arm, q)                                    # (6, 6), base axes
        np.allclose(tau, rne.gravity_torques(arm, q) + J.T @ push)  # True
        table = np.zeros((6, 6)); table[5] = -push                  # the same, as what acts ON link 6
        np.allclose(tau, rne.rnea(arm, q, zero, zero, f_ext=table))  # True

    Pinocchio's ``pin.rnea(pm, data, q, qd, qdd, fext)`` and ``pin.aba(pm,
    data, q, qd, tau, fext)`` take, per joint, the wrench ON the body in the
    body's local joint frame, moment about the joint-frame origin, and apply
    no friction.  For ``pm = rne.urdf.to_pinocchio(arm)``, or the
    ``pinocchio.Model`` that ``arm`` was built from (``pm =
    pin.buildModelFromUrdf(path)``, ``arm = rne.Model.from_pinocchio(pm)``;
    Pinocchio stores a continuous joint as ``(cos q, sin q)``, hence
    `rne.urdf.pinocchio_configuration`), with ``f_ext`` of shape ``(n, 6)``::

        import pinocchio as pin
        data = pm.createData()
        pq = rne.urdf.pinocchio_configuration(pm, q)                # q itself for to_pinocchio(arm)
        pin.forwardKinematics(pm, data, pq)
        fext = pin.StdVec_Force()
        fext.append(pin.Force.Zero())                               # the universe
        for i in range(arm.n):
            R, o = data.oMi[i + 1].rotation, data.oMi[i + 1].translation
            p = rne.fkine(arm, q, link=i + 1)[:3, 3]                # f_ext's moment point
            f, n = f_ext[i, :3], f_ext[i, 3:] + np.cross(p - o, f_ext[i, :3])
            fext.append(pin.Force(R.T @ f, R.T @ n))
        friction = rne.friction_torques(arm, qd)
        tau = pin.rnea(pm, data, pq, qd, qdd, fext) + friction      # == rne.rnea(arm, q, qd, qdd, f_ext=f_ext)
        qdd_pin = pin.aba(pm, data, pq, qd, tau - friction, fext)   # == rne.forward_dynamics(arm, q, qd, tau,
                                                                    #                         f_ext=f_ext)

    and ``f_tool`` is ``f_ext[n - 1] = -f_tool`` with the moment moved from the
    tool point to the last link frame's origin.
    """
    if kernel is not False and gravity is None is f_tool is tool is f_ext:          # the one-state fast path
        run = _FAST_RNEA.get(id(model)) or engine.one_state(model, "rnea")
        out = run(q, qd, qdd)
        if out is None:
            out = one_state_again(run, q, qd, qdd)
        if out is not None:
            return out
    return engine.wrenched("rnea", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd), f_tool, f_ext, tool)



def bias_torques(model: Model, q: ArrayLike, qd: ArrayLike, gravity: ArrayLike | None = None,
                 kernel: bool | None = None) -> FloatArray:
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
    if gravity is None and kernel is not False:                                     # the one-state fast path
        run = _FAST["bias"].get(id(model)) or engine.one_state(model, "bias")
        out = run(q, qd)
        if out is None:
            out = one_state_again(run, q, qd)
        if out is not None:
            return out
    return engine.evaluate("bias", model, gravity, kernel, dict(q=q, qd=qd))



def gravity_torques(model: Model, q: ArrayLike, gravity: ArrayLike | None = None,
                    kernel: bool | None = None) -> FloatArray:
    """Gravity load ``g(q)``: the torques that hold the arm still (Corke's gravload).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional
        The gravity vector in the base frame [m/s^2] (default the model's).
        It is the third positional argument: gravity torques do not depend
        on the joint velocities, so there is no ``qd``.
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    g : ndarray, shape (..., n)
        [N m or N]

    Raises
    ------
    ValueError
        ``gravity`` is not a 3-vector (e.g. joint velocities given in its place).
    """
    if gravity is not None:
        try:
            shape = np.shape(gravity)
        except ValueError:                                  # ragged: the general check below says so
            shape = (3,)
        if shape != (3,):
            raise ValueError(f"gravity_torques(model, q, gravity): the third positional argument is gravity, a "
                             f"3-vector (x, y, z) [m/s^2], got shape {shape}; if you meant joint velocities, "
                             "gravity torques do not depend on them: call gravity_torques(model, q)")
    if gravity is None and kernel is not False:                                     # the one-state fast path
        run = _FAST["gravity"].get(id(model)) or engine.one_state(model, "gravity")
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    return engine.evaluate("gravity", model, gravity, kernel, dict(q=q))



def mass_matrix(model: Model, q: ArrayLike, kernel: bool | None = None) -> FloatArray:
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
    if kernel is not False:                                     # the one-state fast path
        run = _FAST["mass"].get(id(model)) or engine.one_state(model, "mass")
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    return engine.evaluate("mass", model, None, kernel, dict(q=q))



def forward_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, gravity: ArrayLike | None = None,
                     kernel: bool | None = None, *, f_tool: ArrayLike | None = None, tool: ArrayLike | None = None,
                     f_ext: ArrayLike | None = None) -> FloatArray:
    """Joint accelerations from torques: ``M qdd = tau - h`` (CRBA and a sparse ``L^T D L``).

    With external wrenches ``h`` is the bias of `rnea` with them, so that
    ``forward_dynamics(model, q, qd, rnea(model, q, qd, qdd, **w), **w) == qdd``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    tau : array_like, shape (..., n)
        Applied joint torques [N m or N].
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.
    f_tool, tool, f_ext : optional
        External wrenches, as in `rnea`: ``f_tool`` (..., 6) exerted BY the end
        effector on the environment at the tool point, ``f_ext`` (..., n, 6)
        exerted ON the bodies, base-frame axes [N, N m].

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
    if kernel is not False and gravity is None is f_tool is tool is f_ext:          # the one-state fast path
        run = _FAST_FD.get(id(model)) or engine.one_state(model, "fd")
        out = run(q, qd, tau)
        if out is None:
            out = one_state_again(run, q, qd, tau)
        if out is not None:
            return out
    return engine.wrenched("fd", model, gravity, kernel, dict(q=q, qd=qd, tau=tau), f_tool, f_ext, tool)



@dask_blocks
def friction_torques(model: Model, qd: ArrayLike) -> FloatArray:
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
def coriolis_matrix(model: Model, q: ArrayLike, qd: ArrayLike) -> FloatArray:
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
def energy(model: Model, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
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

    Raises
    ------
    ValueError
        For velocities so large that the energy overflows the dtype, naming
        the state and the argument.
    """
    b = Batch(model, q=q, qd=qd)
    c = model.constants

    def run(q, qd):
        X = joint_transforms(c, q, ROWS)
        return stack(_energy(c, X, world_frames(c, X), qd, c.gravity), q.shape[-1], b.dtype)

    with np.errstate(**engine.QUIET):
        kinetic, potential = chunked(run, b["q"], b["qd"])
    if not (np.isfinite(kinetic).all() and np.isfinite(potential).all()):
        raise engine.overflow_error("energy", b, ("q", "qd"), np.stack([kinetic, potential]))
    return kinetic.reshape(b.shape), potential.reshape(b.shape)

