"""The 2D figures: joint quantities against time, energy, stick figures in a base plane.

Every axis carries the quantity's name and unit; revolute joints are shown in
degrees, prismatic ones in metres.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_model
from .geometry import Geometry, check_q, check_tool

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from ..model import Model
    from ..simulation.trajectory import Trajectory

__all__ = ["joints", "trajectory", "energy", "cartesian", "arm", "snapshots"]

_QUANTITIES = {
    # name: (attribute, revolute label and unit, prismatic unit, revolute scale)
    "q": ("q", "joint angle", "deg", "m", np.degrees),
    "qd": ("qd", "joint rate", "rad/s", "m/s", None),
    "qdd": ("qdd", "joint acceleration", "rad/s^2", "m/s^2", None),
    "tau": ("tau", "joint torque", "N m", "N", None),
}


def _plt():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - exercised without matplotlib
        raise ImportError("rne.plot needs matplotlib: pip install 'rne[plot]'") from exc
    return plt


def _axes(ax):
    if ax is None:
        _, ax = _plt().subplots(figsize=(7, 4), constrained_layout=True)
    return ax


def joints(traj: Trajectory, quantity: str = "q", ax: Axes | None = None) -> Axes:
    """One curve per joint of ``traj.q``, ``qd``, ``qdd`` or ``tau`` against time.

    Parameters
    ----------
    traj : Trajectory
    quantity : {'q', 'qd', 'qdd', 'tau'}
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    if quantity not in _QUANTITIES:
        raise ValueError(f"quantity must be one of {sorted(_QUANTITIES)}, got {quantity!r}")
    attr, label, unit_r, unit_p, scale = _QUANTITIES[quantity]
    ax = _axes(ax)
    values = np.asarray(getattr(traj, attr))
    if values.ndim != 2:
        raise ValueError(f"plot one trajectory at a time: {attr} has shape {values.shape}, expected (T, n)")
    prismatic = traj.model.prismatic
    for j, name in enumerate(traj.model.joint_names):
        v = values[:, j]
        if not prismatic[j] and scale is not None:
            v = scale(v)
        ax.plot(traj.t, v, label=f"{name} [{unit_p if prismatic[j] else unit_r}]")
    units = sorted({unit_p if p else unit_r for p in prismatic})
    ax.set(xlabel="time [s]", ylabel=f"{label} [{', '.join(units)}]")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def trajectory(traj: Trajectory, quantities: Sequence[str] = ("q", "qd", "qdd", "tau"),
               title: str | None = None) -> Figure:
    """A column of `joints` plots, one per quantity; returns the Figure."""
    plt = _plt()
    fig, axes = plt.subplots(len(quantities), 1, figsize=(8, 2.6 * len(quantities)), sharex=True,
                             constrained_layout=True, squeeze=False)
    for ax, quantity in zip(axes[:, 0], quantities):
        joints(traj, quantity, ax)
    if title:
        fig.suptitle(title)
    return fig


def energy(traj: Trajectory, ax: Axes | None = None) -> Axes:
    """Kinetic, potential and total energy of ``traj`` against time [J]."""
    ax = _axes(ax)
    kinetic, potential = traj.energy()
    ax.plot(traj.t, kinetic, label="kinetic")
    ax.plot(traj.t, potential, label="potential")
    ax.plot(traj.t, kinetic + potential, "k", label="total")
    ax.set(xlabel="time [s]", ylabel="energy [J]")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def cartesian(t: ArrayLike, x: ArrayLike, y: ArrayLike, phi: ArrayLike | None = None, ax: Axes | None = None) -> Axes:
    """Cartesian position ``x, y`` [m] (and orientation ``phi`` [rad]) against time."""
    ax = _axes(ax)
    ax.plot(t, x, label="x [m]")
    ax.plot(t, y, label="y [m]")
    if phi is not None:
        ax.plot(t, phi, label="phi [rad]")
    ax.set(xlabel="time [s]", ylabel="Cartesian pose [m, rad]")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def _points(model, q, tool):
    """Base origin, every link frame's origin and the tool point as one polyline, ``(M, 3)`` [m]."""
    return Geometry(model, check_q(model, q)[None], check_tool(model, tool)).chain(0)


def arm(model: Model, q: ArrayLike, ax: Axes | None = None, plane: Literal["xy", "xz", "yz"] = "xy",
        tool: ArrayLike | str | None = None, **style: Any) -> Line2D:
    """Stick figure of an arm at ``q``, projected on a base-frame plane.

    Parameters
    ----------
    model : Model
    q : array_like, shape (n,)
        Joint positions [rad or m].
    ax : matplotlib Axes, optional
    plane : {'xy', 'xz', 'yz'}
        Base-frame coordinates to draw.
    tool : array_like, shape (3,) or (4, 4), or str, optional
        A tool point [m] or pose in the last link frame, e.g. ``(l3, 0, 0)``,
        or the name of a link or of one of ``model.frames``.
    **style
        Passed to ``Axes.plot``.

    Returns
    -------
    matplotlib Line2D
        The polyline through the base origin, the link-frame origins and the
        tool point; a tree is drawn branch by branch (pieces separated by NaN).
    """
    if plane not in ("xy", "xz", "yz"):
        raise ValueError(f"plane must be 'xy', 'xz' or 'yz', got {plane!r}")
    check_model(model)
    ax = _axes(ax)
    i, j = ("xyz".index(plane[0]), "xyz".index(plane[1]))
    pts = _points(model, q, tool)
    style = {"marker": "o", "lw": 2, **style}
    line = ax.plot(pts[:, i], pts[:, j], **style)[0]
    ax.set(xlabel=f"{plane[0]}0 [m]", ylabel=f"{plane[1]}0 [m]", aspect="equal")
    return line


def snapshots(traj: Trajectory, count: int = 8, ax: Axes | None = None, plane: Literal["xy", "xz", "yz"] = "xy",
              tool: ArrayLike | str | None = None) -> Axes:
    """Stick figures of ``traj`` at ``count`` instants, fading from light to dark."""
    ax = _axes(ax)
    picks = np.linspace(0, len(traj.t) - 1, count).round().astype(int)
    for k, idx in enumerate(picks):
        shade = 0.85 - 0.75 * k / max(count - 1, 1)
        arm(traj.model, traj.q[idx], ax=ax, plane=plane, tool=tool, color=str(shade),
            label=f"t = {traj.t[idx]:.2f} s" if k in (0, count - 1) else None)
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return ax
