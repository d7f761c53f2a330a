"""Forward kinematics and Jacobians: the public functions.

Frames are named as everywhere in `rne` (see `rne.model`): a ``link`` is None
(the last link), a frame number ``0..n`` in Craig's numbering (0 is the base
frame {0}, ``i`` the frame of link ``i``, carried by joint ``i - 1`` in
0-based joint indices), a link name, or the name of one of ``model.frames``
(for a URDF robot also Pinocchio's joint frames, e.g. ``"panda_joint7"``).
Frames are the user's link frames: the modified-DH frame {i}, the
standard-DH frame {i}, or the URDF link frame.

`fkine` and `jacobian` are the kinds ``fkine`` and ``jacobian`` of
`rne.algorithms`: like the dynamics, each call is check, choose, run, and the
link, the tool and the frame of the rows are the kernel's options (folded into
its code).  ``kernel=False`` takes the reference path (the algorithm itself on
NumPy rows).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import engine
from ._checks import Batch, one_state_again, tool_pose
from ._dask import dask_blocks
from ._vec import IDENTITY, ZERO, Vec
from .algorithms.kinematics import frame_velocities, jacobian_columns, joint_transforms, world_frames
from .codegen import cache
from .model import Model
from .numbers import ROWS
from ._typing import FloatArray, Frame, LinkRef

__all__ = ["fkine", "jacobian", "jacobian_dot", "link_kinematics", "tool_pose", "check_frame", "tool_jacobians",
           "target", "kind_options"]


def check_frame(model: Model, frame: Frame) -> Frame:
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


def _array(x, N, dtype):
    """Nested scalars (rows or plain numbers) -> an array ``x.shape + (N,)``."""
    if isinstance(x, (tuple, list)):
        return np.stack([_array(e, N, dtype) for e in x])
    out = np.empty(N, dtype)
    out[:] = x
    return out


def _named(model, link):
    """``link`` names one of ``model.frames`` (not a link)."""
    return isinstance(link, str) and link not in model.link_names and link in model.frames


def target(model: Model, link: LinkRef = None, tool: ArrayLike | None = None) -> tuple[int, tuple[Any, Any]]:
    """The body and pose (plain floats) of frame ``link`` times ``tool``.

    Returns
    -------
    body : int
        ``-1`` for the base, else the body index ``0..n-1``.
    pose : (R, p)
        In joint frame {body} (see `rne.algorithms.kinematics.attached`).
    """
    body, F = model.link_frame(link)
    if tool is None and not _named(model, link):
        return body, (model.constants.frame[body] if body >= 0 else (IDENTITY, ZERO))
    return body, _pose(np.asarray(F, float) @ tool_pose(tool))


def _frame_option(model, frame, body, pose):
    """The ``frame`` option of the kind ``jacobian``: None (base axes) or ``(body, R)``."""
    if frame == "base":
        return None
    if frame == "tool":
        fbody, R = body, pose[0]
    else:
        fbody, R = target(model, frame)
        R = R[0]
    return None if fbody < 0 and R == IDENTITY else (fbody, R)


def kind_options(model: Model, kind: str, link: LinkRef = None, tool: ArrayLike | None = None,
                 frame: Frame = "base") -> tuple[Any, ...]:
    """The options of the kind ``fkine`` or ``jacobian`` for a call (defaults left out).

    Returns a tuple of ``(name, value)`` pairs, hashable: the kernel's key.
    """
    if kind == "jacobian":
        check_frame(model, frame)
    c = model.constants
    body, pose = target(model, link, tool)
    out = []
    if body != c.n - 1:
        out.append(("body", body))
    if pose != (c.frame[body] if body >= 0 else (IDENTITY, ZERO)):
        out.append(("pose", pose))
    if kind == "jacobian":
        f = _frame_option(model, frame, body, pose)
        if f is not None:
            out.append(("frame", f))
    return tuple(out)


def _fast(model, kind, link, frame):
    """The one-state runner of ``kind`` for ``(link, frame)`` (`rne.codegen.cache.ModelKernels.one_state`).

    The options ``(link, frame)`` resolve to are kept in the model's store;
    the runner is the store's own for those options (replaced there when a
    kernel is compiled).
    """
    store = cache.of(model)
    key = (kind, type(link), link, type(frame), frame)
    try:
        options = store.calls.get(key)
    except TypeError:                       # unhashable: the checked path says what is wrong
        return cache.declined
    if options is None:
        options = store.calls[key] = kind_options(model, kind, link, None, frame)
    if options and not store.has(kind, options):
        return cache.declined               # the checked path counts the call, generates the kernel when due
    return store.one_state(kind, options)


def tool_jacobians(model: Model, q: ArrayLike, qd: ArrayLike | None, link: LinkRef, tool: ArrayLike | None,
                   frame: Frame) -> tuple[FloatArray, FloatArray | None]:
    """Jacobian of a tool on ``link`` and its time derivative, written in ``frame``.

    The reference path of `jacobian` with the rates of `jacobian_dot`
    (`rne.algorithms.kinematics.jacobian_columns` on NumPy rows).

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
    c, (_, N), dtype = model.constants, q.shape, q.dtype
    body, pose = target(model, link, tool)
    frames = world_frames(c, joint_transforms(c, q, ROWS))
    rates = None if qd is None else frame_velocities(c, frames, qd)
    J, Jd = jacobian_columns(c, frames, body, pose, _frame_option(model, frame, body, pose), rates)
    return _array(J, N, dtype), (None if Jd is None else _array(Jd, N, dtype))


def fkine(model: Model, q: ArrayLike, link: LinkRef = None, tool: ArrayLike | None = None,
          kernel: bool | None = None) -> FloatArray:
    """Pose of a link frame (or of a tool on it) in the base frame.

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link: the
        link of the last joint (for a URDF robot the child link of its last
        joint, e.g. ``panda_link7`` for the Panda with its fingers locked; the
        hand and tool frames are named frames: ``link="panda_hand_tcp"``).
    tool : array_like, shape (3,) or (4, 4), optional
        A point [m] or pose in that link frame; default the frame itself.
    kernel : bool, optional
        As in `rne.rnea`: None lets `rne` choose, False takes the reference
        path, True the generated kernel (the frame and tool folded in).

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        Homogeneous transform ``^0_iT`` (times the tool pose).
    """
    if tool is None and kernel is not False and type(model) is Model:       # the one-state fast path
        run = _fast(model, "fkine", link, "base")
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    return engine.evaluate("fkine", model, None, kernel, dict(q=q), kind_options(model, "fkine", link, tool))



def jacobian(model: Model, q: ArrayLike, link: LinkRef = None, frame: Frame = "base", tool: ArrayLike | None = None,
             kernel: bool | None = None) -> FloatArray:
    """Geometric Jacobian of a link frame's origin (or of a tool point).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    link : None, int or str
        Which frame (see the module docstring); default the last link (as in `fkine`).
    frame : 'base', 'tool', int or str
        The axes the rows are written in: the base frame, the tool's own axes
        (the link frame, or the axes of the ``tool`` pose when one is given),
        or any link frame (a frame number ``0..n`` or a link name).
    tool : array_like, shape (3,) or (4, 4), optional
        A point [m] or pose in the link frame; default the link frame's origin.
    kernel : bool, optional
        As in `fkine`.

    Returns
    -------
    J : ndarray, shape (..., 6, n)
        Rows ``(v, w)``: ``[v; w] = J qd`` with ``v`` the velocity of the point
        [m/s] and ``w`` the link's angular velocity [rad/s].  Columns of joints
        that do not move the link are zero.
    """
    if tool is None and kernel is not False and type(model) is Model:       # the one-state fast path
        run = _fast(model, "jacobian", link, frame)
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    options = kind_options(model, "jacobian", link, tool, frame)
    return engine.evaluate("jacobian", model, None, kernel, dict(q=q), options)



@dask_blocks
def jacobian_dot(model: Model, q: ArrayLike, qd: ArrayLike, link: LinkRef = None, frame: Frame = "base",
                 tool: ArrayLike | None = None) -> FloatArray:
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
def link_kinematics(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, link: LinkRef = None,
                    point: ArrayLike | None = None) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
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

    Raises
    ------
    ValueError
        For velocities or accelerations so large that the accelerations
        overflow the dtype, naming the state and the argument.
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
    qd, qdd = b["qd"], b["qdd"]
    with np.errstate(**engine.QUIET):
        J, Jd = tool_jacobians(model, b["q"], qd, link, point, "tool")
        xd = np.einsum("ajN,jN->aN", J, qd)
        xdd = np.einsum("ajN,jN->aN", J, qdd) + np.einsum("ajN,jN->aN", Jd, qd)
        # Jd in the moving tool frame is the derivative of components; the true
        # acceleration written in that frame adds w x v back (w x w = 0 for wd)
        w, wd = xd[3:], xdd[3:]
        vd = xdd[:3] + np.cross(w, xd[:3], axis=0)
    if not (np.isfinite(xdd).all() and np.isfinite(vd).all()):
        raise engine.overflow_error("link_kinematics", b, ("q", "qd", "qdd"), np.concatenate([xdd, vd]))
    pack = lambda x: x.T.reshape(b.shape + (3,))  # noqa: E731
    return pack(w), pack(wd), pack(xd[:3]), pack(vd)
