"""Forward kinematics and Jacobians: the public functions.

`fkine` and `jacobian` take a ``link``: None (the last body), a frame number
``0..n`` in Craig's numbering (0 is the base frame {0}, ``i`` the frame of link
``i``), a link name, or the name of one of ``model.frames``.  Frames are the
user's link frames: the modified-DH frame {i}, the standard-DH frame {i}, or the
URDF link frame.
"""

from __future__ import annotations

import numpy as np

from ._checks import Batch
from ._dask import dask_blocks
from ._vec import IDENTITY, ZERO, Vec, mat_mat, mat_vec
from .algorithms.kinematics import frame_velocities, joint_transforms, point_jacobian, world_frames
from .numbers import ROWS

__all__ = ["fkine", "jacobian", "jacobian_dot", "link_kinematics", "tool_pose", "check_frame", "tool_jacobians"]


def tool_pose(tool, dtype=float):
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


def _pose(T):
    """A 4x4 pose as ``(R, p)`` of plain floats."""
    T = np.asarray(T, float)
    return tuple(map(tuple, T[:3, :3].tolist())), Vec(*T[:3, 3].tolist())


def _attached(frames, body, pose):
    """Rotation and origin, base axes, of a frame given by its pose in joint frame {body}."""
    R, p = pose
    if body < 0:
        return R, p
    Rb, ob = frames[body]
    return mat_mat(Rb, R), ob + mat_vec(Rb, p)


def _array(x, N, dtype):
    """Nested scalars (rows or plain numbers) -> an array ``x.shape + (N,)``."""
    if isinstance(x, (tuple, list)):
        return np.stack([_array(e, N, dtype) for e in x])
    out = np.empty(N, dtype)
    out[:] = x
    return out


def _link_pose(model, q, link, tool):
    """The body, rotation and origin (base axes) of a link frame times a tool, and the joint frames."""
    c = model.constants
    body, F = model.link_frame(link)
    frames = world_frames(c, joint_transforms(c, q, ROWS))
    R, p = _attached(frames, body, _pose(np.asarray(F, float) @ tool_pose(tool)))
    return body, R, p, frames


def _frame_rotation(model, frame, R_tool, frames):
    """Rotation (base axes) of the frame results are written in, and the body it moves with."""
    if frame == "base":
        return None, -1
    if frame == "tool":
        return R_tool, None
    body, F = model.link_frame(frame)
    R = _attached(frames, body, _pose(F))[0]
    return (None if body < 0 and R == IDENTITY else R), body


def tool_jacobians(model, q, qd, link, tool, frame):
    """Jacobian of a tool on ``link`` and its time derivative, written in ``frame``.

    In a moving frame {f} the derivative is that of the components,
    ``d/dt (fR^T J) = fR^T (dJ/dt - [w_f] J)`` (Craig's convention in 6.101).

    Parameters
    ----------
    model : Model
    q, qd : ndarray, shape (n, N)
        Rows; ``qd`` None skips the derivative.
    link, tool, frame
        As in `jacobian`.

    Returns
    -------
    J, Jd : ndarray, shape (6, n, N)
        Rows ``(v, w)``; ``Jd`` is None when ``qd`` is None.
    """
    check_frame(model, frame)
    c, (n, N), dtype = model.constants, q.shape, q.dtype
    body, Rl, ol, frames = _link_pose(model, q, link, tool)
    J = np.zeros((6, n, N), dtype)
    Jd = None if qd is None else np.zeros_like(J)
    if body < 0:
        return J, Jd
    rates = None
    if qd is not None:
        w, od = frame_velocities(c, frames, qd)
        rates = (w, od, od[body] + w[body].cross(ol - frames[body][1]))
    cols, dcols = point_jacobian(c, frames, body, ol, rates)
    Rf, fbody = _frame_rotation(model, frame, Rl, frames)
    wf = None
    if qd is not None and Rf is not None:
        wf = w[body] if fbody is None else (ZERO if fbody < 0 else w[fbody])
    for j, col in enumerate(cols):
        if col is None:
            continue
        v, om = col
        if qd is not None:
            dv, dom = dcols[j]
            if wf is not None:
                dv, dom = dv - wf.cross(v), dom - wf.cross(om)
        if Rf is not None:
            rot = lambda x: Vec(*(Vec(Rf[0][k], Rf[1][k], Rf[2][k]).dot(x) for k in range(3)))  # noqa: E731  R^T x
            v, om = rot(v), rot(om)
            if qd is not None:
                dv, dom = rot(dv), rot(dom)
        J[:, j] = _array((*v, *om), N, dtype)
        if qd is not None:
            Jd[:, j] = _array((*dv, *dom), N, dtype)
    return J, Jd


@dask_blocks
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
    _, R, p, _ = _link_pose(model, b["q"], link, tool)
    T = np.zeros((4, 4, b.size), b.dtype)
    T[:3, :3], T[:3, 3], T[3, 3] = _array(R, b.size, b.dtype), _array(p, b.size, b.dtype), 1
    return b.matrix(T)


@dask_blocks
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
        The axes the rows are written in: the base frame, the tool's own axes
        (the link frame, or the axes of the ``tool`` pose when one is given),
        or any link frame (a frame number ``0..n`` or a link name).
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
    return b.matrix(tool_jacobians(model, b["q"], None, link, tool, frame)[0])


@dask_blocks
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
    return b.matrix(tool_jacobians(model, b["q"], b["qd"], link, tool, frame)[1])


@dask_blocks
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
    if isinstance(point, str):
        if point != "com":
            raise ValueError(f"point must be 'com', None or a 3-vector, got {point!r}")
        # the centre of mass is stored in the joint frame; move it to the frame
        point = F[:3, :3].T @ (model.com[i] - F[:3, 3])
    J, Jd = tool_jacobians(model, b["q"], b["qd"], link, point, "tool")
    qd, qdd = b["qd"], b["qdd"]
    xd = np.einsum("ajN,jN->aN", J, qd)
    xdd = np.einsum("ajN,jN->aN", J, qdd) + np.einsum("ajN,jN->aN", Jd, qd)
    # Jd in the moving tool frame is the derivative of components; the true
    # acceleration written in that frame adds w x v back (w x w = 0 for wd)
    w, wd = xd[3:], xdd[3:]
    vd = xdd[:3] + np.cross(w, xd[:3], axis=0)
    pack = lambda x: x.T.reshape(b.shape + (3,))  # noqa: E731
    return pack(w), pack(wd), pack(xd[:3]), pack(vd)
