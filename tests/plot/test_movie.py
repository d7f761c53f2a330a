"""Animations (rne.plot.movie) and their saving (rne.plot._saving): GIFs, other writers, ffmpeg."""

import os
import stat

import numpy as np
import pytest

import rne
from conftest import fkine_origin as origin, plot_tree as tree

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from PIL import Image  # noqa: E402

from rne import plot  # noqa: E402


def moving(model, q, T):
    """A trajectory of ``T`` samples at 25 per second about ``q``."""
    t = np.arange(T) / 25.0
    q = np.asarray(q) + 0.3 * np.sin(2 * np.pi * t[:, None] / max(T / 25.0, 0.1))
    z = np.zeros_like(q)
    return rne.Trajectory(t, q, z, z, z, model, "given")


@pytest.mark.filterwarnings("ignore:Animation was deleted without rendering")
def test_planar_arms_animate_in_their_plane_and_others_in_3d(traj):
    assert plot.animate(traj).figure.axes[0].name != "3d"
    assert plot.animate(traj, view="3d").figure.axes[0].name == "3d"
    puma = moving(rne.models.puma560(), np.zeros(6), 3)
    assert plot.animate(puma).figure.axes[0].name == "3d"
    assert plot.animate(puma, plane="xz").figure.axes[0].get_xlabel() == "x0 [m]"
    # a planar arm in the x0-z0 plane (axes along y0) is drawn in that plane
    m = rne.Model.from_mdh([rne.Link(alpha=np.pi / 2, mass=1.0), rne.Link(a=1.0, mass=1.0), rne.Link(a=1.0, mass=1.0)])
    ax = plot.animate(moving(m, np.zeros(3), 3)).figure.axes[0]
    assert (ax.name, ax.get_xlabel(), ax.get_ylabel()) == ("rectilinear", "x0 [m]", "z0 [m]")


def test_3d_animation_saves_a_gif_of_every_frame(tmp_path, rng):
    m = tree(rng)
    tr = moving(m, rng.uniform(-1, 1, m.n), 10)
    anim = plot.animate(tr, tool=(0.1, 0, 0), frames=True)
    anim.save(tmp_path / "tree.gif")
    with Image.open(tmp_path / "tree.gif") as gif:
        assert gif.n_frames == 10
        assert gif.info["duration"] == 40
        gif.seek(9)
        last = np.asarray(gif.convert("RGB"), dtype=float)
    ax = anim.figure.axes[0]
    assert ax.name == "3d"
    limits = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    np.testing.assert_allclose(np.ptp(limits, axis=1), np.ptp(limits[0]))
    # one line per kind; the last frame drawn is the last configuration
    lines = {a.get_gid(): np.array(a.get_data_3d()).T for a in ax.lines}
    assert {"links", "axes", "frames x", "frames y", "frames z", "tool"} <= set(lines)
    links = np.r_[lines["links"], np.full((1, 3), np.nan)].reshape(m.n, 4, 3)     # pieces joined by a NaN
    assert np.isnan(links[:, 3]).all()
    for i in range(m.n):
        np.testing.assert_allclose(links[i, 2], origin(m, tr.q[-1], i + 1), atol=1e-12)
    np.testing.assert_allclose(lines["tool"][-1], rne.fkine(m, tr.q[-1], tool=(0.1, 0, 0))[:3, 3], atol=1e-12)
    # the blitted frame is the figure as a full render draws it
    canvas = FigureCanvasAgg(anim.figure)
    canvas.draw()
    full = np.asarray(canvas.buffer_rgba())[..., :3].astype(float)
    assert full.shape == last.shape
    assert np.mean(np.abs(full - last).max(axis=-1) > 40) < 0.005


def test_animation_resamples_and_takes_matplotlibs_path_for_other_writers(tmp_path, traj):
    anim = plot.animate(traj, fps=25, view="3d")
    assert anim.count == 6 and anim.fps == 25                       # 0.2 s at 25 frames/s: t = 0, 0.04, ..., 0.2
    anim.save(tmp_path / "small.gif", dpi=40)                       # another dpi: matplotlib's own save
    with Image.open(tmp_path / "small.gif") as gif:
        assert gif.n_frames == 6 and gif.size == (200, 200)
    plot.animate(traj).save(tmp_path / "planar.gif", fps=50)        # the 2D stick figure, blitted
    with Image.open(tmp_path / "planar.gif") as gif:
        assert gif.n_frames == len(traj.t) and gif.info["duration"] == 20


@pytest.mark.skipif(os.name == "nt", reason="a shell script stands in for ffmpeg")
def test_video_frames_go_to_ffmpeg_blitted(tmp_path, traj):
    fake = tmp_path / "ffmpeg"
    fake.write_text('#!/bin/sh\nfor a in "$@"; do out=$a; done\ncat > "$out"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    with matplotlib.rc_context({"animation.ffmpeg_path": str(fake)}):
        anim = plot.animate(traj, view="3d")
        anim.save(tmp_path / "arm.mp4")
    w, h = anim.figure.canvas.get_width_height()
    assert (tmp_path / "arm.mp4").stat().st_size == len(traj.t) * w * h * 4     # raw RGBA frames, one per sample


def test_animate_rejects_bad_arguments(traj):
    with pytest.raises(TypeError, match="traj must be an rne.Trajectory"):
        plot.animate(traj.q)
    batch = rne.Trajectory(traj.t, traj.q[:, None], traj.qd, traj.qdd, traj.tau, traj.model, "rk4")
    with pytest.raises(ValueError, match="one trajectory at a time"):
        plot.animate(batch)
    with pytest.raises(ValueError, match="plane must be"):
        plot.animate(traj, plane="xx")
    with pytest.raises(ValueError, match="view must be"):
        plot.animate(traj, view="4d")
    with pytest.raises(ValueError, match="cannot be drawn with view='3d'"):
        plot.animate(traj, plane="xy", view="3d")
    with pytest.raises(ValueError, match="fps must be a positive number"):
        plot.animate(traj, fps=0)
    with pytest.raises(TypeError, match="interval must be a positive number"):
        plot.animate(traj, interval="fast")
    with pytest.raises(TypeError, match="frames must be True or False"):
        plot.animate(traj, frames=1)
    with pytest.raises(ValueError, match="tool must be a point"):
        plot.animate(traj, tool=(1, 2, 3, 4))
