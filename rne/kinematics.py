"""Forward kinematics and Jacobians.

`fkine` and `jacobian` take a ``link``: None (the last body), a frame number
``0..n`` in Craig's numbering (0 is the base frame {0}, ``i`` the frame of link
``i``), a link name, or the name of one of ``model.frames``.  Frames are the
user's link frames: the modified-DH frame {i}, the standard-DH frame {i}, or the
URDF link frame.
"""

from __future__ import annotations

import numpy as np

from ._checks import Batch, choice
from ._vec import JointRotation, cross

__all__ = ["fkine", "jacobian"]


def joint_transforms(k, q):
    """Per joint, its rotation into the parent and its origin in the parent.

    Parameters
    ----------
    k : model constants (``Model.constants``)
    q : ndarray, shape (n, N)

    Returns
    -------
    list of (JointRotation, ndarray of shape (3, 1) or (3, N))
    """
    out = []
    for i in range(q.shape[0]):
        if k.revolute[i]:
            rot = JointRotation(k.R[i], (np.cos(q[i]), np.sin(q[i])), k.identity_R[i])
            p = k.p[i][:, None]
        else:
            rot = JointRotation(k.R[i], None, k.identity_R[i])
            p = k.p[i][:, None] + k.axis[i][:, None] * q[i]
        out.append((rot, p))
    return out


def world_frames(model, k, q):
    """Rotations and origins of every joint frame in the base frame.

    Returns
    -------
    R : list of ndarray, shape (3, 3, N)
        ``^0_iR`` for each body.
    o : list of ndarray, shape (3, N)
        ``^0P_i`` for each body [m].
    """
    N = q.shape[1]
    R, o = [], []
    for i, (rot, p) in enumerate(joint_transforms(k, q)):
        lam = model.parent[i]
        if lam < 0:
            Rl, ol = np.broadcast_to(np.eye(3, dtype=q.dtype)[:, :, None], (3, 3, N)), np.zeros((3, 1), q.dtype)
        else:
            Rl, ol = R[lam], o[lam]
        A = np.einsum("abN,bc->acN", Rl, k.R[i])
        if rot.cs is not None:
            c, s = rot.cs
            A = np.stack([c * A[:, 0] + s * A[:, 1], c * A[:, 1] - s * A[:, 0], A[:, 2]], axis=1)
        R.append(A)
        o.append(ol + np.einsum("abN,bN->aN", Rl, np.broadcast_to(p, (3, N))))
    return R, o


def _link_pose(model, k, q, i, F=None):
    """Frame with pose ``F`` in joint frame ``i`` (-1: base; default the link
    frame ``i``): its rotation ``(3, 3, N)`` and origin ``(3, N)``, then the
    joint frames of `world_frames`."""
    R, o = world_frames(model, k, q)
    F = (np.eye(4) if i < 0 else model.frame[i]) if F is None else F
    F = np.asarray(F).astype(q.dtype)
    if i < 0:
        N = q.shape[1]
        return (np.broadcast_to(F[:3, :3, None], (3, 3, N)), np.broadcast_to(F[:3, 3, None], (3, N)).copy(), R, o)
    Rl = np.einsum("abN,bc->acN", R[i], F[:3, :3])
    ol = o[i] + np.einsum("abN,b->aN", R[i], F[:3, 3])
    return Rl, ol, R, o


def fkine(model, q, link=None):
    """Pose of a link frame in the base frame.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link.

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        Homogeneous transform ``^0_iT``.
    """
    b = Batch(model, q=q)
    i, F = model.link_frame(link)
    k = model.constants(b.dtype)
    pose = _link_pose(model, k, b["q"], i, F)
    T = np.zeros((4, 4, b.size), b.dtype)
    T[:3, :3], T[:3, 3], T[3, 3] = pose[0], pose[1], 1
    return b.matrix(T)


def jacobian(model, q, link=None, frame="base"):
    """Geometric Jacobian of a link frame's origin.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link.
    frame : {'base', 'tool'}
        Express the rows in the base frame, or in the link frame itself.

    Returns
    -------
    J : ndarray, shape (..., 6, n)
        Rows ``(v, w)``: ``[v; w] = J qd`` with ``v`` the velocity of the frame's
        origin [m/s] and ``w`` its angular velocity [rad/s].  Columns of joints
        that do not move the link are zero.
    """
    b = Batch(model, q=q)
    choice("frame", frame, {"base", "tool"})
    i, F = model.link_frame(link)
    k = model.constants(b.dtype)
    q = b["q"]
    J = np.zeros((6, model.n, b.size), b.dtype)
    if i >= 0:
        Rl, ol, R, o = _link_pose(model, k, q, i, F)
        for j in model.ancestors(i):
            z = R[j][:, 2]
            if model.prismatic[j]:
                J[:3, j] = z
            else:
                J[:3, j] = cross(z, ol - o[j])
                J[3:, j] = z
        if frame == "tool":
            J[:3] = np.einsum("baN,bjN->ajN", Rl, J[:3])
            J[3:] = np.einsum("baN,bjN->ajN", Rl, J[3:])
    return b.matrix(J)
