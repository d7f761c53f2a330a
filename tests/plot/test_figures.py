"""The 2D figures (rne.plot.figures): axes named with units, the stick figure."""

import numpy as np
import pytest

import rne

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

from rne import plot  # noqa: E402


def test_every_axis_has_names_and_units(traj):
    fig = plot.trajectory(traj, title="craig3")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["joint angle [deg]", "joint rate [rad/s]", "joint acceleration [rad/s^2]", "joint torque [N m]"]
    assert all(ax.get_xlabel() == "time [s]" for ax in fig.axes[-1:])
    ax = plot.joints(traj, "q")
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.degrees(traj.q[:, 0]))
    assert plot.energy(traj).get_ylabel() == "energy [J]"


def test_prismatic_units():
    m = rne.Model.from_mdh([rne.Link(mass=1.0, com=(0.5, 0, 0)), rne.Link(joint="P", mass=1.0)])
    tr = rne.simulate(m, [0, 0], [0, 0], 0.02, dt=0.01)
    ax = plot.joints(tr, "q")
    assert ax.get_ylabel() == "joint angle [deg, m]"
    assert [line.get_label() for line in ax.lines] == ["q1 [deg]", "q2 [m]"]


def test_stick_figure_and_animation(traj):
    line = plot.arm(traj.model, traj.q[0])
    xy = np.c_[line.get_xdata(), line.get_ydata()]
    tip = rne.fkine(traj.model, traj.q[0])[:2, 3]
    np.testing.assert_allclose(xy[-1], tip)
    plot.snapshots(traj, count=4)
    anim = plot.animate(traj)
    assert anim is not None
    with pytest.raises(ValueError):
        plot.joints(traj, "speed")
