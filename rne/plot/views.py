"""3D views of a model: its kinematic tree, joint axes, frames and tool.

`robot` draws one configuration, one line per body, joint and frame axis;
`rne.plot.animate` draws the same picture with one line per kind (`Scene3D`
with ``merged``, or `Scene2D` for a planar arm) and moves it through a
trajectory.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_model
from .figures import _plt
from .geometry import Geometry, check_flag, check_q, check_tool

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["robot", "Scene3D", "Scene2D"]

_LINK = dict(color="0.25", lw=2.5, solid_capstyle="round")
_AXIS = dict(color="C1", lw=4.0, marker="o", markevery=[0], ms=4, solid_capstyle="butt")
_TRIAD = ("tab:red", "tab:green", "tab:blue")
_TOOL = dict(color="C4", lw=1.5, ls=":", marker="*", markevery=[1], ms=10)


def new_axes3d(size):
    """A 3D Axes filling a new figure of ``size`` inches (its box leaves room for the labels)."""
    fig = _plt().figure(figsize=size)
    fig.subplots_adjust(left=0.0, right=0.92, bottom=0.02, top=1.0)
    return fig.add_subplot(projection="3d")


def _axes3d(ax):
    """A new 3D Axes, or ``ax`` checked to be one."""
    if ax is None:
        return new_axes3d((6, 6))
    if getattr(ax, "name", None) != "3d":
        raise TypeError(f"ax must be a 3D Axes (fig.add_subplot(projection='3d')), got {type(ax).__name__}")
    return ax


class Scene3D:
    """The artists of a robot drawing in a 3D Axes, movable to any configuration of a `Geometry`.

    With ``merged`` False (`robot`), one line per piece, each with a ``gid``:
    ``"link <link name>"`` (the polyline from the parent's link-frame origin
    through the joint-frame origin to the link-frame origin), ``"axis <joint
    name>"`` (the joint axis from a dot at the joint-frame origin, dashed for a
    prismatic joint), ``"frame <name> x|y|z"`` (``<name>`` is ``base`` or a link
    name), ``"tool"`` and ``"tool x|y|z"``.  With ``merged`` True (`animate`),
    one line per kind -- ``"links"``, ``"axes"`` (revolute), ``"axes
    prismatic"``, ``"frames x|y|z"``, ``"tool"``, ``"tool x|y|z"`` -- through
    the pieces in model order, a NaN point between two, so that a frame costs
    the same for a 7-joint arm and a 32-joint humanoid.
    """

    def __init__(self, ax, geometry, merged=False):
        self.ax, self.g = ax, geometry
        self.artists, self.data = [], []
        model, g = geometry.model, geometry

        def lines(gid, merged_gid, pieces, names, style):
            if merged:
                self._line(merged_gid, pieces, style)
            else:
                for k, name in enumerate(names):
                    self._line(f"{gid} {name}", pieces[:, k:k + 1], style)

        lines("link", "links", g.links, model.link_names, _LINK)
        for prismatic in (False, True):
            pick = np.flatnonzero(model.prismatic == prismatic)
            if len(pick):
                lines("axis", "axes prismatic" if prismatic else "axes", g.axes[:, pick],
                      [model.joint_names[j] for j in pick], {**_AXIS, "ls": "--" if prismatic else "-"})
        if g.triads is not None:
            frame_names = ("base", *model.link_names)
            if merged:
                for a, color in enumerate(_TRIAD):
                    self._line(f"frames {'xyz'[a]}", g.triads[:, :, a], dict(color=color, lw=1.2))
            else:
                for f, name in enumerate(frame_names):
                    for a, color in enumerate(_TRIAD):
                        self._line(f"frame {name} {'xyz'[a]}", g.triads[:, f, a:a + 1], dict(color=color, lw=1.2))
        if g.tool is not None:
            self._line("tool", g.tool[:, None], _TOOL)
        if g.tool_triad is not None:
            for a, color in enumerate(_TRIAD):
                self._line(f"tool {'xyz'[a]}", g.tool_triad[:, a:a + 1], dict(color=color, lw=1.8))

    def _line(self, gid, pieces, style):
        """One Line3D through ``pieces`` ``(N, K, P, 3)``; ``markevery`` counts within a piece."""
        from mpl_toolkits.mplot3d.art3d import Line3D

        N, K, P, _ = pieces.shape
        style = dict(style)
        if "markevery" in style:
            style["markevery"] = [k * (P + 1) + m for k in range(K) for m in style["markevery"]]
        artist = Line3D([], [], [], gid=gid, **style)
        self.ax.add_line(artist)
        self.artists.append(artist)
        gap = np.full((N, K, 1, 3), np.nan)
        self.data.append(np.concatenate([pieces, gap], axis=2).reshape(N, K * (P + 1), 3)[:, :-1])

    def update(self, k):
        """Move every artist to configuration ``k``; returns the artists."""
        for artist, pts in zip(self.artists, self.data):
            artist.set_data_3d(pts[k, :, 0], pts[k, :, 1], pts[k, :, 2])
        return self.artists

    def limits(self, grow=False):
        """Equal x, y and z limits around every point of the geometry, in a cubic box.

        ``grow`` keeps what the Axes already shows inside the new limits.
        """
        ax = self.ax
        pts = self.g.points()
        lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
        if grow:
            current = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
            lo, hi = np.minimum(lo, current[:, 0]), np.maximum(hi, current[:, 1])
        centre, half = (lo + hi) / 2, equal_limits(lo, hi)
        ax.set_xlim3d(centre[0] - half, centre[0] + half)
        ax.set_ylim3d(centre[1] - half, centre[1] + half)
        ax.set_zlim3d(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        ax.set(xlabel="x0 [m]", ylabel="y0 [m]", zlabel="z0 [m]")


def equal_limits(lo, hi, margin=0.05):
    """Half the span of the cube that holds the box ``lo..hi`` with a margin: one number."""
    half = float(np.max(hi - lo)) / 2
    return half * (1 + margin) if half > 0 else 0.5


class Scene2D:
    """A stick figure in a base plane (the 2D view of a planar arm), movable through a `Geometry`."""

    def __init__(self, ax, geometry, plane):
        self.ax, self.g = ax, geometry
        self.i, self.j = "xyz".index(plane[0]), "xyz".index(plane[1])
        self.chains = np.array([geometry.chain(k) for k in range(geometry.N)])
        self.line = ax.plot([], [], "o-", lw=2)[0]
        self.artists = [self.line]
        reach = np.nanmax(np.abs(self.chains[..., [self.i, self.j]])) * 1.1 + 1e-9
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal",
               xlabel=f"{plane[0]}0 [m]", ylabel=f"{plane[1]}0 [m]")

    def update(self, k):
        self.line.set_data(self.chains[k, :, self.i], self.chains[k, :, self.j])
        return self.artists


def robot(model: Model, q: ArrayLike, ax: Any = None, frames: bool = False, tool: ArrayLike | str | None = None) -> Any:
    """Draw a model at one configuration in 3D: its kinematic tree, joint axes, frames and tool.

    Each body is joined to its parent's (``model.parent``, so the limbs of a
    tree such as a humanoid are drawn as limbs): a polyline from the parent's
    link-frame origin (for a root body the base origin, or the mount of a
    `rne.Model.mounted` arm) through the body's
    joint-frame origin to its link-frame origin, the frame `rne.fkine`
    reports.  For modified DH and URDF the last two coincide; for standard DH
    the polyline follows the ``d`` offset along the previous z axis, then the
    ``a`` offset along the link's x axis.  The limits are equal on x, y and z
    and the box is a cube, so lengths and angles are true.

    Parameters
    ----------
    model : Model
        Any model: a DH or modified-DH arm, a URDF chain or tree.
    q : array_like, shape (n,)
        Joint positions [rad or m].
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Draw into this 3D Axes; its limits then grow to hold what it already
        shows.  Default: a new figure.
    frames : bool
        Also draw the axes of the base frame {0} and of every link frame as
        red, green and blue segments (x, y, z), each 8% of the robot's size.
    tool : array_like of shape (3,) or (4, 4), or str, optional
        A tool point [m] or pose in the last link frame (as `rne.fkine` takes
        ``tool``), or the name of a link or of one of ``model.frames`` (e.g.
        the Panda's ``"panda_hand_tcp"``).  Drawn as a dotted segment from
        the carrying link frame's origin to a star at the tool point, with
        the tool frame's axes when it has an orientation.

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
        Joint axes are drawn as orange segments from each joint-frame origin
        (a dot) along the positive axis, 5% of the robot's size (dashed for a
        prismatic joint).  Every artist has a ``gid`` naming what it shows
        (see `Scene3D`).

    Raises
    ------
    TypeError
        ``model`` is not a Model, ``q`` or ``tool`` not numeric, ``frames``
        not a bool, ``ax`` not a 3D Axes.
    ValueError
        ``q`` of another shape than ``(n,)`` or not finite, ``tool`` of
        another shape than ``(3,)`` or ``(4, 4)``, an unknown frame name.

    Examples
    --------
    >>> talos = rne.models.load("talos")
    >>> ax = rne.plot.robot(talos, np.zeros(talos.n), frames=True)
    """
    check_model(model)
    q = check_q(model, q)
    frames = check_flag("frames", frames)
    tool = check_tool(model, tool)
    given = ax is not None
    ax = _axes3d(ax)
    grow = given and bool(ax.lines)
    scene = Scene3D(ax, Geometry(model, q[None], tool, frames))
    scene.update(0)
    scene.limits(grow=grow)
    return ax
