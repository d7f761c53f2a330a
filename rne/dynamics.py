"""Inverse and forward dynamics: recursive Newton-Euler and composite rigid bodies.

The equations of motion are Craig's eq. 6.59 with friction and armature::

    tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)

``M`` includes the joint-side armature ``gear_ratio**2 * armature`` on its
diagonal; ``F(qd) = viscous qd + coulomb sign(qd)`` (asymmetric magnitudes for
``qd > 0`` and ``qd < 0``).  Gravity enters as a fictitious upward acceleration
of the base, ``vd_0 = -g``.  Every function is batched: joint arrays have shape
``(..., n)`` and results keep the leading shape.
"""

from __future__ import annotations

import numpy as np

from . import kernels as _kernels
from ._checks import Batch, chunked, gravity as _gravity
from ._vec import cross, dot
from .kinematics import frame_velocities, joint_transforms, point_jacobians, world_frames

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


# ---------------------------------------------------------------- Newton-Euler
def newton_euler(model, k, q, qd, qdd, g):
    """Craig's iterative Newton-Euler algorithm (eqs. 6.45-6.54), rigid bodies only.

    Extended to prismatic joints (Craig ex. 6.4) and to trees: each body's
    force is accumulated into its parent.

    Parameters
    ----------
    model : Model
    k : model constants for the dtype (``Model.constants``)
    q : ndarray, shape (n, N)
    qd, qdd : ndarray, shape (n, N), or None
        None is zero: ``qd = qdd = None`` is the static (gravity-only) case.
    g : ndarray, shape (3, 1), or None
        Gravity [m/s^2]; None is zero.

    Returns
    -------
    tau : ndarray, shape (n, N)
        Joint torques [N m] or forces [N], without armature and friction.
    """
    n, N = q.shape
    dt = q.dtype
    zero = np.zeros((3, 1), dt)
    static = qd is None and qdd is None
    if not static:
        qd = np.zeros_like(q) if qd is None else qd
        qdd = np.zeros_like(q) if qdd is None else qdd
    joints = joint_transforms(k, q)
    w, wd, vd = [None] * n, [None] * n, [None] * n
    f = [np.zeros((3, N), dt) for _ in range(n)]
    nm = [np.zeros((3, N), dt) for _ in range(n)]
    # outward iteration: velocities and accelerations of each body
    for i, (R, p) in enumerate(joints):
        lam = model.parent[i]
        w_l, wd_l, vd_l = (w[lam], wd[lam], vd[lam]) if lam >= 0 else (zero, zero, zero if g is None else -g)
        if static:  # w = wd = 0
            vd[i] = R.apply_t(vd_l)
            w[i] = wd[i] = zero
        else:
            vd[i] = R.apply_t(cross(wd_l, p) + cross(w_l, cross(w_l, p)) + vd_l)       # 6.47
            w[i], wd[i] = R.apply_t(w_l), R.apply_t(wd_l)
            if k.revolute[i]:
                wd[i][0] += w[i][1] * qd[i]                                           # 6.46
                wd[i][1] -= w[i][0] * qd[i]
                wd[i][2] += qdd[i]
                w[i][2] += qd[i]                                                      # 6.45
            else:
                vd[i][0] += 2 * w[i][1] * qd[i]                                       # + 2 w x d' Z
                vd[i][1] -= 2 * w[i][0] * qd[i]
                vd[i][2] += qdd[i]                                                    # + d'' Z
        if k.mass[i] != 0:
            c = k.com[i][:, None]
            vcd = vd[i] if static else cross(wd[i], c) + cross(w[i], cross(w[i], c)) + vd[i]  # 6.48
            F = k.mass[i] * vcd                                                       # 6.49
            f[i] += F
            nm[i] += cross(c, F)
        if not static and k.has_inertia[i]:
            I = k.inertia[i]
            nm[i] += I @ wd[i] + cross(w[i], I @ w[i])                                # 6.50
    # inward iteration: forces and torques exerted on each body by its parent
    tau = np.empty((n, N), dt)
    for i in range(n - 1, -1, -1):
        R, p = joints[i]
        tau[i] = f[i][2] if model.prismatic[i] else nm[i][2]                           # 6.53
        lam = model.parent[i]
        if lam >= 0:
            fp = R.apply(f[i])
            f[lam] += fp                                                              # 6.51
            nm[lam] += R.apply(nm[i]) + cross(p, fp)                                  # 6.52
    return tau


def _friction(k, qd):
    coulomb = np.where(qd > 0, k.coulomb[:, :1], 0) - np.where(qd < 0, k.coulomb[:, 1:], 0)
    return k.viscous[:, None] * qd + coulomb.astype(qd.dtype)


def _passive(k, qd, qdd):
    """Armature and friction torques, ``(n, N)``."""
    out = 0
    if qdd is not None and k.has_armature:
        out = out + k.armature[:, None] * qdd
    if qd is not None and k.has_friction:
        out = out + _friction(k, qd)
    return out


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
        None (default): run the model's specialized kernel (`rne.kernels`:
        generated straight-line code, Python floats for one state, NumPy rows
        for a batch) where it pays (`rne.kernels.use_kernel`: one state and
        small batches always, large batches unless the model's geometry is
        fully general, very large models never); False: the generic path
        (the reference); True: always the kernel.
        The results agree to rounding.  The same holds for `bias_torques`,
        `gravity_torques`, `mass_matrix` and `forward_dynamics`.

    Returns
    -------
    tau : ndarray, shape (..., n)
        ``M qdd + C qd + g + F(qd)`` [N m or N], armature included.
    """
    out = _kernels.single("rnea", model, gravity, kernel, q, qd, qdd)
    return out if out is not None else _batched(
        "rnea", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd),
        lambda k, g, q, qd, qdd: newton_euler(model, k, q, qd, qdd, g) + _passive(k, qd, qdd))


def bias_torques(model, q, qd, gravity=None, kernel=None):
    """Velocity, gravity and friction torques ``h = C qd + g + F(qd) = rnea(q, qd, 0)``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional

    Returns
    -------
    h : ndarray, shape (..., n)
        [N m or N]
    """
    out = _kernels.single("bias", model, gravity, kernel, q, qd)
    return out if out is not None else _batched(
        "bias", model, gravity, kernel, dict(q=q, qd=qd),
        lambda k, g, q, qd: newton_euler(model, k, q, qd, None, g) + _passive(k, qd, None))


def gravity_torques(model, q, gravity=None, kernel=None):
    """Gravity load ``g(q)``: the torques that hold the arm still (Corke's gravload).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional

    Returns
    -------
    g : ndarray, shape (..., n)
        [N m or N]
    """
    out = _kernels.single("gravity", model, gravity, kernel, q)
    return out if out is not None else _batched(
        "gravity", model, gravity, kernel, dict(q=q), lambda k, g, q: newton_euler(model, k, q, None, None, g))


def friction_torques(model, qd):
    """Joint friction ``F(qd) = viscous qd + coulomb sign(qd)``.

    The Coulomb magnitude is ``coulomb[:, 0]`` for ``qd > 0`` and
    ``coulomb[:, 1]`` for ``qd < 0``; zero at ``qd = 0``.  The torque opposes
    the motion, so it dissipates energy: ``qd . F(qd) >= 0``.

    Parameters
    ----------
    model : Model
    qd : array_like, shape (..., n)
        Joint velocities [rad/s or m/s].

    Returns
    -------
    F : ndarray, shape (..., n)
        Friction torques [N m or N], to be *added* to the driving torque.
    """
    b = Batch(model, qd=qd)
    return b.joints(_friction(model.constants(b.dtype), b["qd"]))


# ------------------------------------------------------------- composite bodies
def crba(model, k, q):
    """Joint-space inertia matrix by the composite rigid body algorithm.

    Featherstone's CRBA written with 3-vectors: composite bodies are folded into
    their parents as (mass, first moment, rotational inertia about the joint
    origin); the force of each composite body under a unit acceleration of its
    joint is carried inward like Newton-Euler's ``f, n``.

    Returns
    -------
    M : ndarray, shape (n, n, N)
        Rigid-body part of the mass matrix (no armature) [kg m^2, kg m, kg].
    """
    n, N = q.shape
    dt = q.dtype
    joints = joint_transforms(k, q)
    mc = k.mass.copy()
    h = [np.repeat(k.mcom[i][:, None], N, axis=1) for i in range(n)]
    Io = [np.repeat(k.inertia_o[i][:, :, None], N, axis=2) for i in range(n)]
    for i in range(n - 1, -1, -1):                  # fold composite i into its parent
        lam = model.parent[i]
        if lam < 0:
            continue
        R, p = joints[i]
        Rh = R.apply(h[i])
        pp = np.broadcast_to(p, (3, N))
        mc[lam] += mc[i]
        h[lam] += Rh + mc[i] * pp
        shift = (mc[i] * dot(pp, pp) + 2 * dot(pp, Rh)) * np.eye(3, dtype=dt)[:, :, None]
        shift -= mc[i] * pp[:, None] * pp[None] + pp[:, None] * Rh[None] + Rh[:, None] * pp[None]
        Io[lam] += R.congruence(Io[i]) + shift
    M = np.zeros((n, n, N), dt)                    # zero where neither body supports the other (trees)
    zero = np.zeros(N, dt)
    for i in range(n):
        hi = h[i]
        if model.prismatic[i]:                      # S = (0, z): n = h x z, f = m z
            nm, f = np.array([hi[1], -hi[0], zero]), np.array([zero, zero, np.full(N, mc[i], dt)])
        else:                                       # S = (z, 0): n = I z, f = z x h
            nm, f = Io[i][:, 2].copy(), np.array([-hi[1], hi[0], zero])
        M[i, i] = f[2] if model.prismatic[i] else nm[2]
        j = i
        while model.parent[j] >= 0:
            R, p = joints[j]
            f = R.apply(f)
            nm = R.apply(nm) + cross(p, f)
            j = model.parent[j]
            M[i, j] = M[j, i] = f[2] if model.prismatic[j] else nm[2]
    return M


def mass_matrix(model, q, kernel=None):
    """Joint-space inertia matrix ``M(q)`` (composite rigid body algorithm).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].

    Returns
    -------
    M : ndarray, shape (..., n, n)
        Symmetric positive (semi-)definite; armature ``gear_ratio**2 * armature``
        on the diagonal.
    """
    out = _kernels.single("mass", model, None, kernel, q)
    return out if out is not None else _batched(
        "mass", model, None, kernel, dict(q=q), lambda k, g, q: _mass_matrix(model, k, q))


def _mass_matrix(model, k, q):
    M = crba(model, k, q)
    M[np.arange(model.n), np.arange(model.n)] += k.armature[:, None]
    return M


def coriolis_matrix(model, q, qd):
    """Coriolis and centrifugal matrix ``C(q, qd)``.

    Built from the body Jacobians (Spong's form)::

        C = sum_k  m_k Jv_k^T dJv_k/dt + Jw_k^T (I_k dJw_k/dt + [w_k]x I_k Jw_k)

    so that ``C qd`` is the velocity term of ``rnea`` and ``dM/dt - 2 C`` is
    skew-symmetric (Craig ex. 6.17).  Cost grows as ``n^3``.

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
    k = model.constants(b.dtype)
    return b.matrix(chunked(lambda q, qd: _coriolis(model, k, q, qd), b["q"], b["qd"]))


def _coriolis(model, k, q, qd):
    n, N = q.shape
    R, o = world_frames(model, k, q)
    w, od = frame_velocities(model, k, qd, R, o)
    C = np.zeros((n, n, N), q.dtype)
    for i in range(n):
        c = o[i] + np.einsum("abN,b->aN", R[i], k.com[i])
        Jv, Jw, Jvd, Jwd = point_jacobians(model, R, o, w, od, i, c)
        C += k.mass[i] * np.einsum("aiN,ajN->ijN", Jv, Jvd)
        if k.has_inertia[i]:
            Iw = np.einsum("abN,bc,dcN->adN", R[i], k.inertia[i], R[i])  # R I R^T
            IJ = np.einsum("abN,bjN->ajN", Iw, Jw)
            A = np.einsum("abN,bjN->ajN", Iw, Jwd) + cross(w[i][:, None], IJ)
            C += np.einsum("aiN,ajN->ijN", Jw, A)
    return C


def forward_dynamics(model, q, qd, tau, gravity=None, kernel=None):
    """Joint accelerations from torques: ``M qdd = tau - h`` (CRBA + Cholesky).

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    tau : array_like, shape (..., n)
        Applied joint torques [N m or N].
    gravity : array_like, shape (3,), optional

    Returns
    -------
    qdd : ndarray, shape (..., n)
        [rad/s^2 or m/s^2]

    Raises
    ------
    ValueError
        If ``M`` is singular or indefinite at some state (massless bodies behind
        a joint, zero inertia about a joint axis); the message names the state.
    """
    try:
        out = _kernels.single("fd", model, gravity, kernel, q, qd, tau)
    except _kernels.Singular:
        out = None                                  # the generic path raises the error
    if out is not None:
        return out

    def fd(k, g, q, qd, tau):
        h = newton_euler(model, k, q, qd, None, g) + _passive(k, qd, None)
        return solve_spd(_mass_matrix(model, k, q), tau - h)

    return _batched("fd", model, gravity, kernel, dict(q=q, qd=qd, tau=tau), fd)


def _batched(kind, model, gravity, kernel, arrays, generic):
    """A checked call (after `rne.kernels.single` declined it): the model's
    kernel on rows where it pays, else the generic path.

    Parameters
    ----------
    kind : {'rnea', 'bias', 'gravity', 'mass', 'fd'}
        The kernel (`rne.kernels`).
    model, gravity, kernel
        The caller's arguments.
    arrays : dict of array_like, shape (..., n)
        The joint arrays by name, in the kernel's argument order.
    generic : callable
        ``generic(constants, g, *rows) -> (n, N)`` (``(n, n, N)`` for ``'mass'``),
        the reference algorithm on ``(n, N)`` rows; run in bounded chunks.

    Returns
    -------
    ndarray, shape (..., n) or (..., n, n)
    """
    b = Batch(model, **arrays)
    k, g = model.constants(b.dtype), _gravity(model, gravity, b.dtype)  # g checks the caller's gravity
    rows = [b[name] for name in arrays]
    out = _kernels.run(kind, model, b, gravity, kernel, *_kernels.slots(kind, rows))
    if out is None:
        out = chunked(lambda *r: generic(k, g, *r), *rows)
    return b.matrix(out) if kind == "mass" else b.joints(out)


def solve_spd(M, rhs):
    """Solve ``M x = rhs`` for symmetric positive definite ``M`` by Cholesky.

    Parameters
    ----------
    M : ndarray, shape (n, n, N)
    rhs : ndarray, shape (n, N)

    Returns
    -------
    x : ndarray, shape (n, N)
    """
    n, N = rhs.shape
    Mb = np.moveaxis(M, -1, 0)
    try:
        L = np.linalg.cholesky(Mb)
    except np.linalg.LinAlgError:
        bad = next(j for j in range(N) if np.linalg.eigvalsh(Mb[j])[0] <= 0)
        raise ValueError(
            f"the mass matrix is singular or indefinite at state {bad} "
            f"(smallest eigenvalue {np.linalg.eigvalsh(Mb[bad])[0]:.3g}); "
            "check for massless links or zero inertia about a joint axis"
        ) from None
    d = np.diagonal(L, axis1=1, axis2=2) ** 2
    tol = n * np.finfo(M.dtype).eps * np.max(np.abs(np.diagonal(Mb, axis1=1, axis2=2)), axis=1)
    if np.any(d <= tol[:, None]):
        bad = int(np.flatnonzero(np.any(d <= tol[:, None], axis=1))[0])
        raise ValueError(
            f"the mass matrix is singular to working precision at state {bad} "
            "(a Cholesky pivot vanished); check for massless links or zero inertia about a joint axis"
        )
    L = np.moveaxis(L, 0, -1)
    y = np.empty_like(rhs)
    for i in range(n):                                  # L y = rhs
        y[i] = (rhs[i] - np.einsum("jN,jN->N", L[i, :i], y[:i])) / L[i, i]
    x = np.empty_like(rhs)
    for i in range(n - 1, -1, -1):                      # L^T x = y
        x[i] = (y[i] - np.einsum("jN,jN->N", L[i + 1:, i], x[i + 1:])) / L[i, i]
    return x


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
    k = model.constants(b.dtype)
    g = model.gravity.astype(b.dtype)

    def energies(q, qd):
        M = _mass_matrix(model, k, q)
        kinetic = 0.5 * np.einsum("iN,ijN,jN->N", qd, M, qd)
        R, o = world_frames(model, k, q)
        potential = np.zeros(q.shape[1], q.dtype)
        for i in range(model.n):
            if k.mass[i] != 0:
                c = o[i] + np.einsum("abN,b->aN", R[i], k.com[i])
                potential -= k.mass[i] * (g @ c)
        return np.stack([kinetic, potential])

    kinetic, potential = chunked(energies, b["q"], b["qd"])
    return kinetic.reshape(b.shape), potential.reshape(b.shape)
