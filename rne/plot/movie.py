"""`animate`: a trajectory as a matplotlib animation, in 3D or, for a planar arm, in its plane."""

from __future__ import annotations

import numbers
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_model
from .figures import _plt
from .geometry import Geometry, check_flag, check_q, check_tool, plane_of
from .views import Scene2D, Scene3D, new_axes3d

if TYPE_CHECKING:
    from ..simulation.trajectory import Trajectory
    from ._saving import RobotAnimation

__all__ = ["animate"]


def _positive(name, value):
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a positive number, got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _samples(traj):
    """``(model, t (T,), q (T, n))`` of a trajectory, checked."""
    model = getattr(traj, "model", None)
    if model is None or not hasattr(traj, "t") or not hasattr(traj, "q"):
        raise TypeError(f"traj must be an rne.Trajectory (with t, q and model), got {type(traj).__name__}")
    check_model(model)
    q = np.asarray(traj.q)
    if q.ndim != 2:
        raise ValueError(f"animate one trajectory at a time: traj.q must have shape (T, {model.n}), got {q.shape}")
    q = check_q(model, q, "traj.q", batch=True)
    t = np.asarray(traj.t, float)
    if t.shape != q.shape[:1] or len(t) == 0:
        raise ValueError(f"traj.t must have shape ({len(q)},), one time per row of traj.q [s], got {t.shape}")
    return model, t, q


def animate(traj: Trajectory, plane: str | None = None, tool: ArrayLike | str | None = None,
            interval: float | None = None, *, view: Literal["2d", "3d"] | None = None, frames: bool = False,
            fps: float | None = None, blit: bool | None = None) -> RobotAnimation:
    """A matplotlib animation of a trajectory: ``anim.save('arm.gif')``, or show it in Jupyter.

    A planar arm (revolute axes all parallel to one base axis, prismatic
    axes perpendicular to it, as the book's planar arms) is drawn as a stick
    figure in its plane; any other model in 3D, as `robot` draws it.  Every
    pose of every frame is computed up front, in one batched pass of the
    forward kinematics; a frame only moves the lines.  ``save`` writes GIF
    (Pillow) and, where ffmpeg is installed, MP4 blitted: the still part of
    the figure is rendered once.

    Parameters
    ----------
    traj : Trajectory
        One trajectory: ``traj.t`` of shape (T,) [s], ``traj.q`` of shape
        (T, n) [rad or m], ``traj.model``.
    plane : {'xy', 'xz', 'yz'}, optional
        Draw in 2D, projected on this base-frame plane.  Default: the plane
        of a planar arm, else 3D.
    tool : array_like of shape (3,) or (4, 4), or str, optional
        A tool point [m] or pose in the last link frame, or the name of a
        link or of one of ``model.frames`` (see `robot`).
    interval : float, optional
        Delay between frames [ms]; default the real-time one, the mean
        sample spacing (or ``1000 / fps``).
    view : {'2d', '3d'}, optional
        Force the 2D stick figure (in ``plane``, default 'xy') or the 3D view.
    frames : bool
        In 3D, also draw the axes of the base and link frames (see `robot`).
    fps : float, optional
        Frames per second of the animation [1/s]: the trajectory is resampled
        at that rate (``q`` interpolated linearly between samples), e.g.
        ``fps=25`` for a simulation recorded every millisecond.  Default one
        frame per sample.
    blit : bool, optional
        Blit on screen; default True in 2D and False in 3D, where a blitted
        background would not follow the view turned with the mouse.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Its figure is closed (shown once in Jupyter, not twice).

    Raises
    ------
    TypeError
        ``traj`` is not a trajectory, a flag not a bool, a number not a number.
    ValueError
        ``traj.q`` not (T, n) or ``traj.t`` not (T,), an unknown ``plane`` or
        ``view``, ``plane`` with ``view='3d'``, ``fps`` or ``interval`` <= 0.
    """
    model, t, q = _samples(traj)
    if plane not in (None, "xy", "xz", "yz"):
        raise ValueError(f"plane must be None, 'xy', 'xz' or 'yz', got {plane!r}")
    if view not in (None, "2d", "3d"):
        raise ValueError(f"view must be None, '2d' or '3d', got {view!r}")
    if plane is not None and view == "3d":
        raise ValueError(f"plane={plane!r} projects on a plane: it cannot be drawn with view='3d'")
    frames = check_flag("frames", frames)
    if blit is not None:
        blit = check_flag("blit", blit)
    fps, interval = _positive("fps", fps), _positive("interval", interval)
    tool = check_tool(model, tool)
    if fps is not None:
        times = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
        q = np.stack([np.interp(times, t, q[:, j]) for j in range(model.n)], axis=-1)
        t = times
    if view != "3d" and plane is None:
        plane = plane_of(model) if view is None else "xy"
    if interval is None:
        interval = 1000.0 / fps if fps else (1000.0 * float(np.diff(t).mean()) if len(t) > 1 else 100.0)
        interval = interval if interval > 0 else 100.0

    plt = _plt()
    from ._saving import RobotAnimation

    scene: Scene2D | Scene3D
    if plane is not None:
        fig, ax = plt.subplots(figsize=(5, 5), constrained_layout=True)
        scene = Scene2D(ax, Geometry(model, q, tool), plane)
        label = ax.text(0.02, 0.95, "", transform=ax.transAxes)
        blit = True if blit is None else blit
    else:
        ax = new_axes3d((5, 5))
        fig = ax.figure
        scene = Scene3D(ax, Geometry(model, q, tool, frames), merged=True)
        scene.limits()
        label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
        blit = False if blit is None else blit
    moving = [*scene.artists, label]

    def frame(k):
        scene.update(k)
        label.set_text(f"t = {t[k]:.2f} s")
        return moving

    frame(0)
    anim = RobotAnimation(fig, frame, len(t), moving, interval, blit)
    plt.close(fig)
    return anim
