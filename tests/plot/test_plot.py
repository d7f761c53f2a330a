import os
import stat

import numpy as np
import pytest

import rne

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from PIL import Image  # noqa: E402

from conftest import random_links  # noqa: E402
from rne import plot  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture
def traj():
    return rne.simulate(rne.models.craig3(), np.radians([30, 30, 10]), np.zeros(3), 0.2, dt=0.01)


def tree(rng, dh=False):
    """A six-body tree (bodies 1 and 4 on body 0, 2 and 3 on body 1, 5 on 4) from random DH rows, some prismatic."""
    build = rne.Model.from_dh if dh else rne.Model.from_mdh
    return build(random_links(rng, 6)).replace(parent=np.array([-1, 0, 1, 1, 0, 4]))


def given(ax, prefix):
    """The 3D lines whose gid starts with ``prefix``, in drawing order, as ``(gid, (P, 3) points)``."""
    return [(a.get_gid(), np.array(a.get_data_3d()).T) for a in ax.lines if (a.get_gid() or "").startswith(prefix)]


def origin(model, q, link):
    return rne.fkine(model, q, link=link)[:3, 3]


def moving(model, q, T):
    """A trajectory of ``T`` samples at 25 per second about ``q``."""
    t = np.arange(T) / 25.0
    q = np.asarray(q) + 0.3 * np.sin(2 * np.pi * t[:, None] / max(T / 25.0, 0.1))
    z = np.zeros_like(q)
    return rne.Trajectory(t, q, z, z, z, model, "given")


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


# ------------------------------------------------------------------ 3D views
@pytest.mark.parametrize("kind", ["mdh tree", "dh tree", "dh chain"])
def test_links_join_each_body_to_its_parent(rng, kind):
    m = rne.Model.from_dh(random_links(rng, 5)) if kind == "dh chain" else tree(rng, kind == "dh tree")
    q = rng.uniform(-1, 1, m.n)
    ax = plot.robot(m, q)
    assert ax.name == "3d"
    links = given(ax, "link ")
    assert [gid for gid, _ in links] == [f"link {name}" for name in m.link_names]
    for i, (_, pts) in enumerate(links):
        parent = m.parent[i]
        start = np.zeros(3) if parent < 0 else origin(m, q, int(parent) + 1)
        np.testing.assert_allclose(pts[0], start, atol=1e-12)
        np.testing.assert_allclose(pts[-1], origin(m, q, i + 1), atol=1e-12)
        if kind == "dh chain":  # the d offset along the previous link frame's z, then the a offset along the link's x
            before, after = rne.fkine(m, q, link=i), rne.fkine(m, q, link=i + 1)
            assert np.linalg.norm(np.cross(pts[1] - pts[0], before[:3, 2])) < 1e-12
            assert np.linalg.norm(np.cross(pts[2] - pts[1], after[:3, 0])) < 1e-12
        elif kind == "mdh tree":
            np.testing.assert_allclose(pts[1], pts[2], atol=1e-12)


def test_joint_axes_lie_on_the_jacobian_axes(rng):
    """Each joint's segment starts on its axis and runs along it: the columns of the link's Jacobian."""
    m = tree(rng, dh=True)
    q = rng.uniform(-1, 1, m.n)
    axes = given(plot.robot(m, q), "axis ")
    assert sorted(gid for gid, _ in axes) == sorted(f"axis {name}" for name in m.joint_names)
    for gid, (o, end) in axes:
        j = m.joint_names.index(gid.split(" ", 1)[1])
        J = rne.jacobian(m, q, link=j + 1)
        z = (end - o) / np.linalg.norm(end - o)
        if m.prismatic[j]:
            np.testing.assert_allclose(z, J[:3, j], atol=1e-12)
        else:
            np.testing.assert_allclose(z, J[3:, j], atol=1e-12)
            np.testing.assert_allclose(np.cross(z, origin(m, q, j + 1) - o), J[:3, j], atol=1e-12)
    style = {gid: a.get_linestyle() for a in plot.robot(m, q).lines if (gid := a.get_gid() or "").startswith("axis")}
    assert all((style[f"axis {name}"] == "--") == bool(p) for name, p in zip(m.joint_names, m.prismatic))


def test_talos_is_drawn_limb_by_limb():
    pytest.importorskip("pinocchio")
    if "talos" not in rne.models.available():
        pytest.skip("example-robot-data has no talos")
    m = rne.models.load("talos")
    q = np.random.default_rng(3).uniform(-0.5, 0.5, m.n)
    ax = plot.robot(m, q, tool="gripper_left_base_link")
    links = dict(given(ax, "link "))
    assert len(links) == m.n == 32
    for i, name in enumerate(m.link_names):
        parent = m.parent[i]
        start = np.zeros(3) if parent < 0 else origin(m, q, m.link_names[parent])
        np.testing.assert_allclose(links[f"link {name}"][0], start, atol=1e-12)
        np.testing.assert_allclose(links[f"link {name}"][-1], origin(m, q, name), atol=1e-12)
    # both arms hang from the torso, both legs from the base
    for arm in ("arm_left_1_link", "arm_right_1_link"):
        np.testing.assert_allclose(links[f"link {arm}"][0], origin(m, q, "torso_2_link"), atol=1e-12)
    for leg in ("leg_left_1_link", "leg_right_1_link"):
        np.testing.assert_allclose(links[f"link {leg}"][0], np.zeros(3))
    (_, tool), = given(ax, "tool")[:1]
    np.testing.assert_allclose(tool[-1], origin(m, q, "gripper_left_base_link"), atol=1e-12)


@pytest.mark.parametrize("scene", ["craig3", "puma560", "tree"])
def test_limits_are_equal_and_hold_the_robot(rng, scene):
    m = tree(rng) if scene == "tree" else getattr(rne.models, scene)()
    q = rng.uniform(-1, 1, m.n)
    ax = plot.robot(m, q, frames=True, tool=(0.1, 0.2, 0.0))
    limits = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    spans = limits[:, 1] - limits[:, 0]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-12)
    assert spans[0] > 0
    np.testing.assert_allclose(ax.get_box_aspect(), ax.get_box_aspect()[0])
    pts = np.concatenate([np.array(a.get_data_3d()).T for a in ax.lines])
    assert np.all(pts >= limits[:, 0]) and np.all(pts <= limits[:, 1])
    assert [ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()] == ["x0 [m]", "y0 [m]", "z0 [m]"]


def test_a_second_robot_on_the_same_axes_keeps_the_first_in_view():
    m = rne.models.craig3()
    ax = plot.robot(m, [0, 0, 0])
    plot.robot(m.mounted(np.array([[1, 0, 0, 5.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])), [0, 0, 0], ax=ax)
    lo, hi = ax.get_xlim3d()
    assert lo < 0 and hi > 6
    links = given(ax, "link link1")
    np.testing.assert_allclose(links[1][1][0], [5, 0, 0])       # a mounted arm starts at its mount


def test_frames_add_three_lines_per_frame(rng):
    m = tree(rng)
    q = rng.uniform(-1, 1, m.n)
    plain, framed = plot.robot(m, q), plot.robot(m, q, frames=True)
    assert len(framed.lines) - len(plain.lines) == 3 * (m.n + 1)
    triads = given(framed, "frame ")
    assert len(triads) == 3 * (m.n + 1)
    colors = [matplotlib.colors.to_hex(a.get_color()) for a in framed.lines if (a.get_gid() or "").startswith("frame ")]
    assert colors[:3] == [matplotlib.colors.to_hex(c) for c in ("tab:red", "tab:green", "tab:blue")]
    for f, name in enumerate(("base", *m.link_names)):
        T = rne.fkine(m, q, link=f)
        for a, axis in enumerate("xyz"):
            gid, (o, end) = triads[3 * f + a]
            assert gid == f"frame {name} {axis}"
            np.testing.assert_allclose(o, T[:3, 3], atol=1e-12)
            d = end - o
            np.testing.assert_allclose(d / np.linalg.norm(d), T[:3, a], atol=1e-12)


def test_tool_is_drawn_at_the_fkine_tool_point(rng):
    tip = np.eye(4)
    tip[:3, 3] = (0.1, -0.2, 0.3)
    m = rne.models.puma560().replace(frames={"tip": (5, tip)})
    q = rng.uniform(-1, 1, m.n)
    point = (0.0, 0.0, 0.2)
    (_, line), = given(plot.robot(m, q, tool=point), "tool")
    np.testing.assert_allclose(line[0], origin(m, q, None), atol=1e-12)
    np.testing.assert_allclose(line[-1], rne.fkine(m, q, tool=point)[:3, 3], atol=1e-12)
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, (0.05, 0, 0.1)
    for tool, T in ((pose, rne.fkine(m, q, tool=pose)), ("tip", rne.fkine(m, q, link="tip"))):
        drawn = dict(given(plot.robot(m, q, tool=tool), "tool"))
        assert sorted(drawn) == ["tool", "tool x", "tool y", "tool z"]
        np.testing.assert_allclose(drawn["tool"][-1], T[:3, 3], atol=1e-12)
        for a, axis in enumerate("xyz"):
            o, end = drawn[f"tool {axis}"]
            np.testing.assert_allclose(o, T[:3, 3], atol=1e-12)
            np.testing.assert_allclose((end - o) / np.linalg.norm(end - o), T[:3, a], atol=1e-12)


def test_robot_rejects_bad_arguments(rng):
    m = rne.models.puma560()
    q = np.zeros(6)
    with pytest.raises(TypeError, match="model"):
        plot.robot("puma", q)
    with pytest.raises(ValueError, match=r"q must have shape \(6,\)"):
        plot.robot(m, np.zeros(5))
    with pytest.raises(ValueError, match=r"q must have shape \(6,\)"):
        plot.robot(m, np.zeros((2, 6)))
    with pytest.raises(TypeError, match="q must be"):
        plot.robot(m, ["a"] * 6)
    with pytest.raises(ValueError, match="q contains NaN"):
        plot.robot(m, np.full(6, np.nan))
    with pytest.raises(TypeError, match="frames must be True or False"):
        plot.robot(m, q, frames="yes")
    with pytest.raises(ValueError, match=r"tool must be a point \(3,\).*shape \(2,\)"):
        plot.robot(m, q, tool=(1.0, 2.0))
    with pytest.raises(ValueError, match="tool must be a point"):
        plot.robot(m, q, tool=np.ones((4, 4)))                # not a rotation
    with pytest.raises(TypeError, match="tool must be a point"):
        plot.robot(m, q, tool=object())
    with pytest.raises(ValueError, match="tool: link 'nowhere' is not in this model"):
        plot.robot(m, q, tool="nowhere")
    _, flat = plt.subplots()
    with pytest.raises(TypeError, match="ax must be a 3D Axes"):
        plot.robot(m, q, ax=flat)


# ------------------------------------------------------------------ animations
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
