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

__all__ = ["fkine", "jacobian", "jacobian_dot", "link_kinematics"]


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


def frame_velocities(model, k, qd, R, o):
    """Angular velocity and origin velocity of every joint frame, base coordinates.

    Parameters
    ----------
    qd : ndarray, shape (n, N)
    R, o : the joint frames of `world_frames`

    Returns
    -------
    w, od : list of ndarray, shape (3, N)
        ``^0w_i`` [rad/s] and ``d/dt ^0P_i`` [m/s].
    """
    n, N = qd.shape
    w, od = [], []
    for i in range(n):
        lam = model.parent[i]
        if lam < 0:
            wl, odl, ol = (np.zeros((3, 1), qd.dtype),) * 3
        else:
            wl, odl, ol = w[lam], od[lam], o[lam]
        z = R[i][:, 2]
        w.append(wl + z * qd[i] if k.revolute[i] else wl + np.zeros((3, N), qd.dtype))
        od.append(odl + cross(wl, o[i] - ol) + (0 if k.revolute[i] else z * qd[i]))
    return w, od


def point_jacobians(model, R, o, w, od, body, p):
    """Jacobians of a point fixed to ``body`` and their time derivatives.

    Parameters
    ----------
    R, o : the joint frames of `world_frames`
    w, od : the frame velocities of `frame_velocities`, or None (then the
        derivatives are not computed and come back as None)
    body : int
    p : ndarray, shape (3, N)
        The point in base coordinates [m].

    Returns
    -------
    Jv, Jw, Jvd, Jwd : ndarray, shape (3, n, N)
        ``v_p = Jv qd``, ``w = Jw qd`` (base coordinates) and ``dJ/dt``; the
        columns of joints that do not move ``body`` are zero.
    """
    n, N = len(R), p.shape[1]
    rates = w is not None
    Jv, Jw = np.zeros((3, n, N), p.dtype), np.zeros((3, n, N), p.dtype)
    Jvd, Jwd = (np.zeros((3, n, N), p.dtype), np.zeros((3, n, N), p.dtype)) if rates else (None, None)
    if rates:
        pd = od[body] + cross(w[body], p - o[body])
    for a in model.ancestors(body):
        z = R[a][:, 2]
        if model.prismatic[a]:
            Jv[:, a] = z
        else:
            Jv[:, a], Jw[:, a] = cross(z, p - o[a]), z
        if rates:
            wz = cross(w[a], z)                     # dz/dt: z is fixed in body a
            if model.prismatic[a]:
                Jvd[:, a] = wz
            else:
                Jvd[:, a] = cross(wz, p - o[a]) + cross(z, pd - od[a])
                Jwd[:, a] = wz
    return Jv, Jw, Jvd, Jwd


def tool_pose(tool, dtype):
    """A tool given as None, a point ``(3,)`` or a pose ``(4, 4)`` -> ``(4, 4)``."""
    if tool is None:
        return np.eye(4, dtype=dtype)
    T = np.asarray(tool)
    if T.dtype == object or T.dtype.kind not in "iuf" or not np.all(np.isfinite(T)):
        raise ValueError("tool must be a finite point (3,) or pose (4, 4) in the link frame")
    T = T.astype(dtype)
    if T.shape == (3,):
        out = np.eye(4, dtype=dtype)
        out[:3, 3] = T
        return out
    if T.shape != (4, 4) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
        raise ValueError(f"tool must be a point (3,) or a pose (4, 4) in the link frame, got shape {T.shape}")
    return T


def _link_pose(model, k, q, link, tool=None):
    """A named frame (see `Model.link_frame`) times ``tool``: its body, rotation
    ``(3, 3, N)``, origin ``(3, N)``, then the joint frames of `world_frames`."""
    i, F = model.link_frame(link)
    R, o = world_frames(model, k, q)
    T = F.astype(q.dtype) @ tool_pose(tool, q.dtype)
    if i < 0:
        N = q.shape[1]
        Rb = np.broadcast_to(np.eye(3, dtype=q.dtype)[:, :, None], (3, 3, N))
    else:
        Rb, o_i = R[i], o[i]
    Rl = np.einsum("abN,bc->acN", Rb, T[:3, :3])
    ol = np.einsum("abN,b->aN", Rb, T[:3, 3]) + (o_i if i >= 0 else 0)
    return i, Rl, ol, R, o


def check_frame(model, frame):
    """Validate a ``frame`` argument: 'base', 'tool', a frame number or a link name."""
    if frame in ("base", "tool"):
        return frame
    try:
        model.link_frame(frame)
    except ValueError:
        raise ValueError(f"frame must be 'base', 'tool', a frame number 0..{model.n} or a link/frame name; "
                         f"got {frame!r}") from None
    return frame


def _frame_rotation(model, frame, Rl, R, w_tool=None, w=None):
    """Rotation (and angular velocity) of the frame results are written in."""
    if frame == "base":
        return None, None
    if frame == "tool":
        return Rl, w_tool
    i, F = model.link_frame(frame)
    if i < 0:
        if np.array_equal(F[:3, :3], np.eye(3)):
            return None, None
        N = R[0].shape[-1]
        return np.broadcast_to(F[:3, :3, None].astype(R[0].dtype), (3, 3, N)), np.zeros((3, N), R[0].dtype)
    Ri = np.einsum("abN,bc->acN", R[i], F[:3, :3].astype(R[i].dtype))
    return Ri, (w[i] if w is not None else None)


def tool_jacobians(model, k, q, qd, link, tool, frame):
    """Jacobian of a tool on ``link`` and its time derivative, written in ``frame``.

    In a moving frame {f} the derivative is that of the components,
    ``d/dt (fR^T J) = fR^T (dJ/dt - [w_f] J)`` (Craig's convention in 6.101).

    Returns
    -------
    J, Jd : ndarray, shape (6, n, N)
        Rows ``(v, w)``; ``Jd`` is None when ``qd`` is None.
    """
    check_frame(model, frame)
    N = q.shape[1]
    J = np.zeros((6, model.n, N), q.dtype)
    Jd = None if qd is None else np.zeros_like(J)
    body, Rl, ol, R, o = _link_pose(model, k, q, link, tool)
    if body < 0:
        return J, Jd
    w, od = frame_velocities(model, k, qd, R, o) if qd is not None else (None, None)
    Jv, Jw, Jvd, Jwd = point_jacobians(model, R, o, w, od, body, ol)
    J = np.concatenate([Jv, Jw])
    Rf, wf = _frame_rotation(model, frame, Rl, R, None if w is None else w[body], w)
    if qd is not None:
        Jd = np.concatenate([Jvd, Jwd])
        if Rf is not None:
            Jd = Jd - np.concatenate([cross(wf[:, None], Jv), cross(wf[:, None], Jw)])
    if Rf is not None:
        rot = lambda X: np.concatenate([np.einsum("baN,bjN->ajN", Rf, X[:3]), np.einsum("baN,bjN->ajN", Rf, X[3:])])  # noqa: E731
        J = rot(J)
        Jd = None if Jd is None else rot(Jd)
    return J, Jd


def fkine(model, q, link=None, tool=None):
    """Pose of a link frame (or of a tool on it) in the base frame.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link.
    tool : array_like, shape (3,) or (4, 4), optional
        A point [m] or pose in that link frame; default the frame itself.

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        Homogeneous transform ``^0_iT`` (times the tool pose).
    """
    b = Batch(model, q=q)
    k = model.constants(b.dtype)
    _, Rl, ol, _, _ = _link_pose(model, k, b["q"], link, tool)
    T = np.zeros((4, 4, b.size), b.dtype)
    T[:3, :3], T[:3, 3], T[3, 3] = Rl, ol, 1
    return b.matrix(T)


def jacobian(model, q, link=None, frame="base", tool=None):
    """Geometric Jacobian of a link frame's origin (or of a tool point).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link.
    frame : 'base', 'tool', int or str
        Write the rows in the base frame, in the link (tool) frame itself, or in
        any link frame (a frame number ``0..n`` or a link name).
    tool : array_like, shape (3,) or (4, 4), optional
        A point [m] or pose in the link frame; default the link frame's origin.

    Returns
    -------
    J : ndarray, shape (..., 6, n)
        Rows ``(v, w)``: ``[v; w] = J qd`` with ``v`` the velocity of the point
        [m/s] and ``w`` the link's angular velocity [rad/s].  Columns of joints
        that do not move the link are zero.
    """
    b = Batch(model, q=q)
    return b.matrix(tool_jacobians(model, model.constants(b.dtype), b["q"], None, link, tool, frame)[0])


def jacobian_dot(model, q, qd, link=None, frame="base", tool=None):
    """Time derivative of `jacobian` along the motion ``qd``.

    ``xdd = J qdd + Jdot qd`` is the acceleration of the point and the angular
    acceleration of the link, written in ``frame`` (for a moving frame, the
    rate of change of the components, as in Craig's eq. 6.101).

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    link, frame, tool
        As in `jacobian`.

    Returns
    -------
    Jdot : ndarray, shape (..., 6, n)
    """
    b = Batch(model, q=q, qd=qd)
    return b.matrix(tool_jacobians(model, model.constants(b.dtype), b["q"], b["qd"], link, tool, frame)[1])


def link_kinematics(model, q, qd, qdd, link=None, point=None):
    """Velocities and accelerations of a link, written in its own frame.

    The quantities of Newton-Euler's outward iteration (Craig eqs. 6.45-6.48),
    without the fictitious gravity acceleration (Craig ex. 6.12).

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
    link : None, int or str
        Which link (default the last).
    point : 'com', None or array_like of shape (3,)
        The point whose linear velocity and acceleration are returned: the
        link's centre of mass, the frame origin (None), or a point in the frame [m].

    Returns
    -------
    w, wd : ndarray, shape (..., 3)
        Angular velocity [rad/s] and acceleration [rad/s^2] of the link.
    v, vd : ndarray, shape (..., 3)
        Linear velocity [m/s] and acceleration [m/s^2] of the point.
    """
    b = Batch(model, q=q, qd=qd, qdd=qdd)
    i, F = model.link_frame(link)
    if i < 0:
        raise ValueError("link must be a moving link (1..n), not the base frame")
    k = model.constants(b.dtype)
    if isinstance(point, str):
        if point != "com":
            raise ValueError(f"point must be 'com', None or a 3-vector, got {point!r}")
        # the centre of mass is stored in the joint frame; move it to the frame
        point = F[:3, :3].T @ (model.com[i] - F[:3, 3])
    J, Jd = tool_jacobians(model, k, b["q"], b["qd"], link, point, "tool")
    qd, qdd = b["qd"], b["qdd"]
    xd = np.einsum("ajN,jN->aN", J, qd)
    xdd = np.einsum("ajN,jN->aN", J, qdd) + np.einsum("ajN,jN->aN", Jd, qd)
    # Jd in the moving tool frame is the derivative of components; the true
    # acceleration written in that frame adds w x v back (w x w = 0 for wd)
    w, wd = xd[3:], xdd[3:]
    vd = xdd[:3] + cross(w, xd[:3])
    pack = lambda x: x.T.reshape(b.shape + (3,))  # noqa: E731
    return pack(w), pack(wd), pack(xd[:3]), pack(vd)
