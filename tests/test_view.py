"""rne.view, the browser viewer: its geometry from the kinematic tables, its frames placed by fkine, its server,
and (slow tier) the page drawn by a headless Chromium."""

import importlib.util
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import rne

CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


def _extra():
    pytest.importorskip("viser", reason='the view extra is not installed (pip install "rne[view]")')
    pytest.importorskip("trimesh", reason='the view extra is not installed (pip install "rne[view]")')
    import rne.view

    return rne.view


def _run(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)


def test_import_rne_does_not_import_the_viewer():
    out = _run("import rne, sys; rne.plot.robot; print('viser' in sys.modules, 'rne.view' in sys.modules)")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]


def test_import_without_the_extra_says_how_to_install_it():
    out = _run("import sys; sys.modules['viser'] = None\n"
               "try:\n    import rne.view\nexcept ImportError as e:\n    print(e)\n")
    assert out.returncode == 0, out.stderr
    assert 'pip install "rne[view]"' in out.stdout and "viser" in out.stdout      # every missing one named


def _spatial():
    """A modified-DH arm with link twists, offsets and a prismatic joint."""
    links = [rne.Link(a=0.0, alpha=0.0, d=0.3, mass=1.0),
             rne.Link(a=0.4, alpha=np.pi / 2, d=0.1, mass=1.0),
             rne.Link(a=0.25, alpha=-np.pi / 2, d=0.2, joint="P", mass=1.0),
             rne.Link(a=0.1, alpha=np.pi / 3, d=0.05, mass=1.0)]
    return rne.Model.from_mdh(links, name="spatial"), links


def _segments(view, model, q):
    """World end points (K, 2, 3) of the link and offset cylinders, in list order."""
    shapes = [s for s in view.shapes.link_shapes(model) if s.role in ("length", "offset")]
    poses = view.shapes.shape_poses(model, shapes, q)
    out = []
    for s, T in zip(shapes, poses):
        _, size = view.shapes.placed(s, q)
        half = 0.5 * size[1] * T[:3, 2]
        ends = [T[:3, 3] - half, T[:3, 3] + half]
        if s.slide is not None and s.size[1] + q[s.slide] < 0:       # a rail longer the other way
            ends.reverse()
        out.append(ends)
    return np.array(out)


def test_mdh_solids_are_the_rows():
    view = _extra()
    model, links = _spatial()
    shapes = view.shapes.link_shapes(model)
    lengths = [s.size[1] for s in shapes if s.role == "length"]
    offsets = [s.size[1] for s in shapes if s.role == "offset"]
    assert lengths == pytest.approx([lk.a for lk in links if lk.a], abs=1e-12)      # a_{i-1} along x_{i-1}
    assert offsets == pytest.approx([lk.d for lk in links], abs=1e-12)              # d_i along z_i
    # a cylinder on each revolute axis, a box on the prismatic one, a cube at the base, a sphere at the end
    joints = [s for s in shapes if s.role == "joint"]
    assert [s.kind for s in joints] == ["cylinder", "cylinder", "box", "cylinder"]
    assert [s.body for s in joints] == [0, 1, 2, 3]
    assert [s.kind for s in shapes if s.role in ("base", "end")] == ["box", "sphere"]
    # the length of link i-1 runs along x_{i-1} of frame {i-1}
    T = view.shapes.shape_poses(model, shapes, np.zeros(4))
    first = next(k for k, s in enumerate(shapes) if s.role == "length")
    x1 = rne.fkine(model, np.zeros(4), link=1)[:3, 0]
    assert abs(abs(T[first, :3, 2] @ x1) - 1) < 1e-12


@pytest.mark.parametrize("name", ["spatial", "puma560", "craig3"])
def test_solids_join_the_link_frames_fkine_places(name):
    view = _extra()
    model = _spatial()[0] if name == "spatial" else getattr(rne.models, name)()
    for q in np.random.default_rng(1).uniform(-1, 1, (3, model.n)):
        seg = _segments(view, model, q)
        assert np.allclose(seg[1:, 0], seg[:-1, 1], atol=1e-12, rtol=0), "the pieces form one polyline"
        origins = np.array([rne.fkine(model, q, link=i)[:3, 3] for i in range(model.n + 1)])
        ends = np.concatenate([seg[:1, 0], seg[:, 1]])
        # every link-frame origin is an end of a piece (or of none, where the pieces before have zero length)
        d = np.linalg.norm(origins[:, None] - ends[None], axis=-1).min(axis=1)
        assert np.all(d < 1e-12), d
        assert np.linalg.norm(ends[-1] - origins[-1]) < 1e-12


def test_body_poses_are_fkine_and_survive_the_quaternions():
    view = _extra()
    from rne.view.viewer import _wxyz
    from viser.transforms import SO3

    model = rne.models.puma560()
    Q = np.random.default_rng(2).uniform(-2, 2, (5, model.n))
    P = view.shapes.body_poses(model, Q)
    for i in range(model.n):
        assert np.abs(P[:, i] - rne.fkine(model, Q, link=i + 1)).max() < 1e-12
    R = SO3(_wxyz(P)).as_matrix()
    assert np.abs(R - P[..., :3, :3]).max() < 1e-12


def test_prismatic_rail_follows_the_joint():
    view = _extra()
    model, _ = _spatial()
    rail = next(s for s in view.shapes.link_shapes(model) if s.slide is not None)
    for q2 in (-0.5, 0.0, 0.3):
        q = np.array([0.2, -0.4, q2, 0.7])
        seg = _segments(view, model, q)
        joint = rne.fkine(model, q, link=3)[:3, 3]                  # modified DH: joint frame = link frame
        assert np.min(np.linalg.norm(seg.reshape(-1, 3) - joint, axis=-1)) < 1e-12
        _, size = view.shapes.placed(rail, q)
        assert size[1] == pytest.approx(abs(0.2 + q2), abs=1e-12)


def test_urdf_visuals_sit_on_the_link_frames():
    view = _extra()
    pytest.importorskip("pinocchio", reason="needs the robots extra")
    from rne.models import robots

    try:
        path = robots.urdf_path("ur5")
    except (ModuleNotFoundError, FileNotFoundError) as exc:
        pytest.skip(str(exc))
    model = rne.models.load("ur5", warn=False)
    shapes, missing = view.shapes.urdf_shapes(model, path)
    assert missing == [] and len(shapes) == 7
    assert all(s.kind == "mesh" and Path(s.mesh).is_file() for s in shapes)
    q = np.random.default_rng(3).uniform(-2, 2, model.n)
    poses = view.shapes.shape_poses(model, shapes, q)
    forearm = next(k for k, s in enumerate(shapes) if s.mesh.endswith("forearm.dae"))
    # the URDF's forearm visual has no <origin>: it is the forearm_link frame itself
    assert np.abs(poses[forearm] - rne.fkine(model, q, link="forearm_link")).max() < 1e-12


def test_bad_arguments_are_rejected_before_a_server_starts():
    view = _extra()
    m = rne.models.craig3()
    with pytest.raises(ValueError, match=r"q must have shape \(3,\)"):
        view.show(m, [0.0, 1.0])
    with pytest.raises(ValueError, match="geometry must be one of"):
        view.show(m, geometry="wire")
    with pytest.raises(ValueError, match="geometry='meshes' needs a URDF"):
        view.show(m, geometry="meshes")
    with pytest.raises(TypeError, match="traj must be an rne.Trajectory"):
        view.play(np.zeros((4, 3)))
    with pytest.raises(TypeError, match="frames must be True or False"):
        view.show(m, frames=1)
    with pytest.raises(ValueError, match="tool must be a point"):
        view.show(m, tool=[1.0, 2.0])
    traj = rne.simulate(m, np.zeros(3), np.zeros(3), 0.05, dt=0.01)
    with pytest.raises(ValueError, match="speed must be a positive"):
        view.play(traj, speed=0)


def test_play_serves_the_page_and_the_time_moves_the_frames():
    view = _extra()
    model = rne.models.craig3()
    traj = rne.simulate(model, np.radians([30, 30, 10]), np.zeros(3), 0.5, dt=0.01)
    with view.play(traj, autoplay=False, tool=[0.2, 0, 0], frames=True) as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        page = urllib.request.urlopen(viewer.url, timeout=30).read().decode()
        assert "<title>Viser</title>" in page
        assert f'src="{viewer.url}"' in viewer._repr_html_()                 # Jupyter: the page in an iframe
        if importlib.util.find_spec("IPython") is not None:
            frame = viewer.display(height=300)
            assert frame.src == viewer.url and frame.height == 300
        viewer.time = 0.304                      # the nearest sample: t = 0.30
        k = int(np.argmin(np.abs(traj.t - 0.304)))
        assert viewer.time == traj.t[k] and np.array_equal(viewer.q, traj.q[k])
        assert viewer.time_slider.value == pytest.approx(0.304)
        frame = viewer._frames[3]                # link 3
        T = rne.fkine(model, traj.q[k], link=3)
        assert np.abs(np.asarray(frame.position) - T[:3, 3]).max() < 1e-12
        tool = rne.fkine(model, traj.q[k], tool=[0.2, 0, 0])
        assert np.abs(np.asarray(viewer._tool_frame.position) - tool[:3, 3]).max() < 1e-12
        with pytest.raises(ValueError, match="time must be a finite number"):
            viewer.time = np.nan
    with pytest.raises(OSError):
        urllib.request.urlopen(viewer.url, timeout=5)


def test_show_has_a_slider_per_joint():
    view = _extra()
    model = rne.models.puma560()
    with view.show(model, np.zeros(6)) as viewer:
        assert len(viewer.joint_sliders) == 6 and viewer.time_slider is None
        viewer.joint_sliders[1].value = 0.5
        q = np.array([0, 0.5, 0, 0, 0, 0.0])
        assert np.array_equal(viewer.q, q)
        T = rne.fkine(model, q, link=6)
        assert np.abs(np.asarray(viewer._frames[6].position) - T[:3, 3]).max() < 1e-12
        with pytest.raises(ValueError, match="no time to set"):
            viewer.time = 1.0


# --- the page in a real browser -----------------------------------------------------------------------------

def _browser():
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.skip("needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)")
    webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (the view extra)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    # WebGL on the CPU (SwiftShader); every host but this one unreachable: the page must need no internet
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--window-size=1000,700",
                "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1"):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)


def _robot_pixels(driver):
    """A mask of the link colour (orange, shaded) in the middle of the screenshot, where the camera looks.

    The controls float at the top right, the notice of software WebGL at the top left (its stripe is
    orange too): the mask covers the canvas between them.
    """
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")).astype(int)
    h, w, _ = img.shape
    img = img[int(0.05 * h):int(0.95 * h), int(0.1 * w):int(0.65 * w)]
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 120) & (r - b > 90) & (g > b) & (r > g + 30)


def _wait_for(predicate, timeout=60.0):
    """The first value of ``predicate()`` that is not None or False, polled for ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        out = predicate()
        if out is not None and out is not False:
            return out
        time.sleep(0.5)
    return predicate()


@pytest.mark.slow
def test_the_page_draws_the_robot_and_the_slider_moves_it(tmp_path):
    view = _extra()
    pytest.importorskip("PIL", reason="needs Pillow (matplotlib's dependency) to read the screenshot")
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    model = rne.models.puma560()
    model = model.replace(coulomb=np.zeros_like(model.coulomb))
    q0 = np.array([0.0, 0.6, -1.2, 0.0, 0.6, 0.0])
    traj = rne.simulate(model, q0, np.zeros(6), 1.0, dt=0.02)         # it falls under gravity
    assert np.abs(traj.q[-1] - q0).max() > 0.3
    driver = _browser()
    try:
        with view.play(traj, autoplay=False) as viewer:
            driver.get(viewer.url)
            before = _wait_for(lambda: (lambda m: m if m.sum() > 1000 else None)(_robot_pixels(driver)))
            assert before is not None, "no link-coloured pixels in the middle of the page: a blank canvas"
            h, w = before.shape
            ys, xs = np.nonzero(before)
            assert 0.2 * w < np.median(xs) < 0.8 * w and 0.1 * h < np.median(ys) < 0.9 * h
            # take the time slider to its end, as a keyboard user does: its handle focused, the End key.
            # No mouse click first: on a busy machine the page can take a click on the handle for the
            # start of a drag that ends after the End key, and the slider goes back to where it was
            handle = driver.find_element(By.CSS_SELECTOR, '[role="slider"]')
            driver.execute_script("arguments[0].focus()", handle)
            handle.send_keys(Keys.END)
            assert _wait_for(lambda: viewer.time > 0.9 or None, timeout=30), viewer.time
            assert np.array_equal(viewer.q, traj.q[-1])
            after = _wait_for(lambda: (lambda m: m if (m ^ before).sum() > 300 else None)(_robot_pixels(driver)))
            if after is None:
                driver.save_screenshot(str(tmp_path / "after.png"))
            assert after is not None, (f"the picture did not change with the time slider (the viewer at t = "
                                       f"{viewer.time} s, the page's slider at {handle.get_attribute('aria-valuenow')}"
                                       f"): {tmp_path / 'after.png'}")
            # and both ends still agree, the page's slider at the end too
            assert viewer.time > 0.9 and float(handle.get_attribute("aria-valuenow")) == pytest.approx(traj.t[-1])
    finally:
        driver.quit()
