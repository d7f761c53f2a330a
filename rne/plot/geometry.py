"""The points a drawing of a robot is made of, for many configurations at once.

No matplotlib here: arrays of points [m] in the base frame, computed from one
batched pass of the forward-kinematics recursion
(`rne.algorithms.kinematics.world_frames` on NumPy rows, the algorithm `fkine`
runs), and the argument checks of the figures.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import _finite, _numeric, tool_pose
from ..algorithms.kinematics import joint_transforms, world_frames
from ..numbers import ROWS

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["poses", "Geometry", "plane_of", "check_q", "check_tool", "check_flag"]

#: Joint-axis segments and frame triads, as fractions of the robot's size.
AXIS, TRIAD = 0.05, 0.08


def check_q(model: Model, q: ArrayLike, name: str = "q", batch: bool = False) -> NDArray[np.float64]:
    """``q`` as floats of shape ``(n,)`` (or ``(T, n)`` with ``batch``), checked."""
    n = model.n
    shape = f"(T, {n})" if batch else f"({n},)"
    arr = _numeric(name, q)
    if arr.shape[-1:] != (n,) or arr.ndim != (2 if batch else 1):
        raise ValueError(f"{name} must have shape {shape} for this {n}-joint model [rad or m], got {arr.shape}")
    return _finite(name, arr).astype(float)


def check_flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_tool(model: Model, tool: ArrayLike | str | None) -> tuple[int, NDArray[np.float64], bool] | None:
    """A ``tool`` argument as ``(body, pose in joint frame {body}, oriented)``, or None.

    ``tool`` is None, a point ``(3,)`` [m] or a pose ``(4, 4)`` in the last
    link frame (as `rne.fkine` takes it), or the name of a link or of one of
    ``model.frames``.  ``oriented`` is False for a bare point.
    """
    if tool is None:
        return None
    expected = ("tool must be a point (3,) [m] or a pose (4, 4) in the last link frame, or a link or "
                "frame name")
    if isinstance(tool, str):
        try:
            body, F = model.link_frame(tool)
        except ValueError as exc:
            raise ValueError(f"tool: {exc}") from None
        return body, np.asarray(F, float), True
    try:
        arr = np.asarray(tool)
    except (TypeError, ValueError):
        raise TypeError(f"{expected}; got {tool!r}") from None
    if arr.dtype == object or arr.dtype.kind not in "iuf":
        raise TypeError(f"{expected}; got {tool!r}")
    if arr.shape not in ((3,), (4, 4)):
        raise ValueError(f"{expected}; got an array of shape {arr.shape}")
    return model.n - 1, model.frame[-1] @ tool_pose(arr), arr.shape == (4, 4)


def poses(model: Model, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint frames and link frames of every body, for every configuration.

    Parameters
    ----------
    model : Model
    Q : ndarray, shape (N, n)
        Joint positions [rad or m].

    Returns
    -------
    joint, link : ndarray, shape (N, n, 4, 4)
        ``joint[k, i]``: the pose of joint frame {i} (its z axis is the axis of
        joint ``i``) in the base frame; ``link[k, i]``: that of the link frame
        `rne.fkine` reports for link ``i + 1``.
    """
    c, (N, n) = model.constants, Q.shape
    frames = world_frames(c, joint_transforms(c, np.ascontiguousarray(Q.T), ROWS))
    joint = np.zeros((N, n, 4, 4))
    joint[..., 3, 3] = 1.0
    for i, (R, o) in enumerate(frames):
        for a in range(3):                       # entries are NumPy rows, or plain numbers folded by the algorithm
            joint[:, i, a, 3] = o[a]
            for b in range(3):
                joint[:, i, a, b] = R[a][b]
    return joint, joint @ model.frame


def plane_of(model: Model) -> str | None:
    """The base plane ``'xy'``, ``'xz'`` or ``'yz'`` a planar arm moves in, else None.

    An arm is planar when its revolute axes are all parallel to one base
    axis and its prismatic axes all perpendicular to it: every point then
    moves in a plane normal to that axis, at every configuration.
    """
    joint, _ = poses(model, np.zeros((1, model.n)))
    z = joint[0, :, :3, 2]
    revolute = ~model.prismatic
    for k, plane in ((2, "xy"), (1, "xz"), (0, "yz")):
        if np.all(np.abs(np.abs(z[revolute, k]) - 1.0) < 1e-9) and np.all(np.abs(z[~revolute, k]) < 1e-9):
            return plane
    return None


class Geometry:
    """Every segment of a robot drawing, for ``N`` configurations.

    Parameters
    ----------
    model : Model
    Q : ndarray, shape (N, n)
        Joint positions [rad or m] (checked).
    tool : tuple or None
        From `check_tool`.
    frames : bool
        Compute the frame triads of the base frame and of every link frame.

    Attributes
    ----------
    links : ndarray, shape (N, n, 3, 3)
        Per body the polyline parent link-frame origin (the base origin for a
        root body), joint-frame origin, link-frame origin [m].  The first
        segment runs along the parent's z (a standard-DH ``d``), the second
        along the link's x (``a``); for modified DH and URDF the last two
        points coincide.
    axes : ndarray, shape (N, n, 2, 3)
        Per joint a segment from the joint-frame origin along the joint axis.
    triads : ndarray, shape (N, n + 1, 3, 2, 3) or None
        Per frame (the base frame {0}, then link frames 1..n) the segments
        along its x, y and z axes.
    tool : ndarray, shape (N, 2, 3) or None
        From the origin of the link frame carrying the tool to the tool point.
    tool_triad : ndarray, shape (N, 3, 2, 3) or None
        The tool frame's axes, when the tool has an orientation.
    tool_pose : ndarray, shape (N, 4, 4) or None
        The tool's pose in the base frame, as `rne.fkine` gives it.
    size : float
        The largest extent of the links over all configurations [m]; the
        segments of axes and triads are fractions of it.
    """

    def __init__(self, model: Model, Q: NDArray[np.float64], tool: tuple[int, NDArray[np.float64], bool] | None = None,
                 frames: bool = False) -> None:
        self.model, self.N = model, Q.shape[0]
        joint, link = poses(model, Q)
        self.joint, self.link = joint, link
        origin = link[..., :3, 3]
        base = np.zeros((self.N, 1, 3))
        if "mount" in model.frames and model.frames["mount"][0] < 0:      # `Model.mounted`: the arm's own base
            base[:] = model.frames["mount"][1][:3, 3]
        start = np.concatenate([base, origin], axis=1)[:, model.parent + 1]
        self.links = np.stack([start, joint[..., :3, 3], origin], axis=2)
        extent = np.ptp(self.links.reshape(-1, 3), axis=0).max()
        self.size = float(extent) if extent > 1e-9 else 1.0
        self.axes = _rays(joint[..., :3, 3], joint[..., :3, 2], AXIS * self.size)
        self.triads = None
        if frames:
            every = np.concatenate([np.broadcast_to(np.eye(4), (self.N, 1, 4, 4)), link], axis=1)
            self.triads = _triads(every, TRIAD * self.size)
        self.tool = self.tool_triad = self.tool_pose = None
        if tool is not None:
            body, F, oriented = tool
            carrier = link[:, body] if body >= 0 else np.broadcast_to(np.eye(4), (self.N, 4, 4))
            T = (joint[:, body] if body >= 0 else np.broadcast_to(np.eye(4), (self.N, 4, 4))) @ F
            self.tool = np.stack([carrier[:, :3, 3], T[:, :3, 3]], axis=1)
            self.tool_pose = T
            if oriented:
                self.tool_triad = _triads(T[:, None], TRIAD * self.size)[:, 0]

    def points(self) -> NDArray[np.float64]:
        """Every point drawn, ``(M, 3)`` [m]: what the axis limits must hold."""
        parts = [self.links, self.axes, self.triads, self.tool, self.tool_triad]
        return np.concatenate([p.reshape(-1, 3) for p in parts if p is not None])

    def chain(self, k: int) -> NDArray[np.float64]:
        """One polyline of link-frame origins for configuration ``k``, ``(M, 3)``.

        The base origin, then link frames 1..n, then the tool point; a body
        whose parent is not the body before it starts a new piece (a row of
        NaN, then its parent's origin), so a tree is drawn as its branches.
        """
        rows, parent = [self.links[k, 0, 0]], self.model.parent
        for i in range(self.model.n):
            if parent[i] != i - 1:
                rows += [np.full(3, np.nan), self.links[k, i, 0]]
            rows.append(self.links[k, i, 2])
        if self.tool is not None:
            if not np.array_equal(rows[-1], self.tool[k, 0]):
                rows += [np.full(3, np.nan), self.tool[k, 0]]
            rows.append(self.tool[k, 1])
        return np.array(rows)


def _rays(origin, direction, length):
    """Segments ``origin -> origin + length * direction``: ``(..., 2, 3)``."""
    return np.stack([origin, origin + length * direction], axis=-2)


def _triads(T, length):
    """The x, y, z axis segments of poses ``T`` ``(..., 4, 4)``: ``(..., 3, 2, 3)``."""
    o = np.broadcast_to(T[..., None, :3, 3], T.shape[:-2] + (3, 3))
    return _rays(o, np.swapaxes(T[..., :3, :3], -1, -2), length)
