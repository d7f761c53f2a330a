"""The 3D robot view (rne.plot.views): links, joint axes, frames, the tool, equal limits."""

import numpy as np
import pytest

import rne
from conftest import drawn as given, fkine_origin as origin, plot_tree as tree, random_links

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from rne import plot  # noqa: E402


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
