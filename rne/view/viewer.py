"""`Viewer`, `show` and `play`: a model in the browser, served by viser from this machine."""

from __future__ import annotations

import contextlib
import io
import numbers
import socket
import threading
import time

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from .._checks import check_model
from ..kinematics import fkine
from ..plot.geometry import TRIAD, check_flag, check_q, check_tool, plane_of
from ..plot.movie import _samples
from .shapes import TOOL_COLOR, body_poses, link_shapes, placed, reach, urdf_shapes

__all__ = ["Viewer", "show", "play"]

_GEOMETRY = ("auto", "links", "meshes")
_TICK = 1 / 30          # the playback thread's period [s]


def free_port(host="127.0.0.1"):
    """A TCP port nothing listens on at ``host`` now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def _default_urdf(model):
    """The example-robot-data URDF of a model named after one of its robots, or None."""
    from ..models import robots

    try:
        return robots.urdf_path(model.name) if isinstance(model.name, str) else None
    except (ValueError, ModuleNotFoundError, FileNotFoundError):
        return None


def _number(name, value, positive=True):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if not np.isfinite(value) or (positive and value <= 0):
        raise ValueError(f"{name} must be a {'positive ' if positive else ''}finite number, got {value!r}")
    return float(value)


def _wxyz(T):
    """Quaternions (w, x, y, z) of the rotations of poses ``T (..., 4, 4)``."""
    return vtf.SO3.from_matrix(T[..., :3, :3]).wxyz


class Viewer:
    """A model drawn in the browser: a viser server on this machine, its URL, and the scene's controls.

    Made by `show` (one configuration, a slider per joint) or `play` (a
    trajectory, a time slider and a play button).  Open `url` in a browser,
    or display the viewer in Jupyter (an iframe).  Every link frame is placed
    where `rne.fkine` puts it.

    Attributes
    ----------
    url : str
        ``http://host:port`` of the viewer page.
    server : viser.ViserServer
        The server, for adding to the scene (``viewer.server.scene``).
    model : Model
    t : ndarray, shape (T,)
        Sample times [s] (``[0.0]`` for `show`).
    q : ndarray, shape (n,)
        The configuration drawn [rad or m].
    shapes : list of Shape
        The solids drawn (`rne.view.shapes`).
    missing : list of str
        URDF links and mesh files that could not be drawn.
    """

    def __init__(self, model, t, Q, *, tool=None, frames=False, urdf=None, geometry="auto", host="127.0.0.1",
                 port=None, speed=1.0, loop=True, autoplay=False):
        self.model, self.t, self._Q = model, t, Q
        self._lock, self._closed = threading.Lock(), threading.Event()
        self._speed, self._loop = speed, loop
        self.shapes, self.missing = self._shapes(urdf, geometry)
        self._scale = reach(model)
        checked = check_tool(model, tool)
        self._tool, self._oriented = tool, checked is not None and checked[2]
        self._bodies = body_poses(model, Q)                    # (T, n, 4, 4)
        self._tools = self._tool_poses(Q)
        port = free_port(host) if port is None else int(port)
        with contextlib.redirect_stdout(io.StringIO()):          # viser's banner: the URL is `url`
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{self.server.get_port()}"
        self.server.gui.configure_theme(show_share_button=False)
        self._scene(frames)
        self._camera()
        self._index, self.q = 0, Q[0]
        self._gui(frames, autoplay)
        self._draw(Q[0], self._bodies[0], None if self._tools is None else self._tools[0])
        if len(t) > 1:
            threading.Thread(target=self._playback, daemon=True, name="rne.view playback").start()

    # the scene ---------------------------------------------------------------------------------------------

    def _shapes(self, urdf, geometry):
        if geometry not in _GEOMETRY:
            raise ValueError(f"geometry must be one of {_GEOMETRY}, got {geometry!r}")
        if geometry != "links":
            path = _default_urdf(self.model) if urdf is None else urdf
            if path is None and geometry == "meshes":
                raise ValueError(f"geometry='meshes' needs a URDF: no urdf= given and model {self.model.name!r} "
                                 "names no example-robot-data robot")
            if path is not None:
                shapes, missing = urdf_shapes(self.model, path)
                if shapes or geometry == "meshes":
                    return shapes, missing
        return link_shapes(self.model), []

    def _tool_poses(self, Q):
        """The tool's poses ``(T, 4, 4)`` by `rne.fkine`, or None."""
        if self._tool is None:
            return None
        if isinstance(self._tool, str):
            return fkine(self.model, Q, link=self._tool, kernel=False)
        return fkine(self.model, Q, tool=self._tool, kernel=False)

    def _node(self, body):
        """The scene node of a body's link frame (``-1``: the base frame), numbered as Craig's frames."""
        name = "base" if body < 0 else self.model.link_names[body].replace("/", "_")
        return f"/robot/{body + 1} {name}"

    def _scene(self, frames):
        scene, model = self.server.scene, self.model
        up = -model.gravity / np.linalg.norm(model.gravity) if np.linalg.norm(model.gravity) > 0 else np.eye(3)[2]
        self._up = up
        scene.set_up_direction(tuple(up))
        scene.world_axes.visible = False
        L = TRIAD * self._scale * 1.5
        self._frames = [scene.add_frame(self._node(b), show_axes=False) for b in range(-1, model.n)]
        self._triads = [scene.add_frame(f"{self._node(b)}/axes", axes_length=L, axes_radius=L / 20,
                                        origin_radius=L / 12, visible=frames) for b in range(-1, model.n)]
        self._handles, self._sliding, meshes = [], [], {}
        for k, s in enumerate(self.shapes):
            name = f"{self._node(s.body)}/{s.role} {k}"
            pose, size = placed(s, self._Q[0])
            where = dict(wxyz=_wxyz(pose), position=pose[:3, 3])
            if s.kind == "cylinder":
                h = scene.add_cylinder(name, radius=s.size[0], height=1.0, color=s.color, scale=(1, 1, size[1]),
                                       **where)
            elif s.kind == "box":
                h = scene.add_box(name, color=s.color, dimensions=s.size, **where)
            elif s.kind == "sphere":
                h = scene.add_icosphere(name, radius=s.size[0], color=s.color, **where)
            else:
                if s.mesh not in meshes:
                    try:
                        meshes[s.mesh] = trimesh.load(s.mesh, force="mesh")
                    except Exception as exc:          # a mesh trimesh cannot read: the rest is still drawn
                        meshes[s.mesh] = None
                        self.missing.append(f"mesh {s.mesh!r} ({type(exc).__name__}: {exc})")
                mesh = meshes[s.mesh]
                if mesh is None:
                    continue
                if s.color is not None:
                    mesh = mesh.copy()
                    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=(*s.color, 255))
                h = scene.add_mesh_trimesh(name, mesh, scale=s.size, **where)
            self._handles.append(h)
            if s.slide is not None:
                self._sliding.append((s, h))
        self._tool_frame = None
        if self._tools is not None:
            self._tool_frame = scene.add_frame("/robot/tool", show_axes=self._oriented, axes_length=L * 0.8,
                                               axes_radius=L / 20, origin_radius=L / 10,
                                               origin_color=TOOL_COLOR)
        grid = {0: "yz", 1: "xz", 2: "xy"}.get(int(np.argmax(np.abs(up))))
        if np.max(np.abs(up)) > 1 - 1e-12:
            size = self._box()[1] * 1.5
            scene.add_grid("/grid", width=size, height=size, plane=grid, cell_size=size / 20,
                           section_size=size / 4)

    def _box(self):
        """Centre and largest extent [m] of the base origin and every link-frame origin of the motion."""
        pts = np.concatenate([self._bodies[..., :3, 3].reshape(-1, 3), np.zeros((1, 3))])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return (lo + hi) / 2, max(float(np.max(hi - lo)), 0.3 * self._scale)

    def _camera(self):
        """Look at the middle of every link-frame origin of the motion, from the front, a little above."""
        centre, size = self._box()
        plane = plane_of(self.model)
        if plane is not None:                    # a planar arm: face its plane
            normal = np.eye(3)["xyz".index(next(a for a in "xyz" if a not in plane))]
            direction = normal + 0.25 * self._up
        else:
            a = np.cross(self._up, [0.0, 0.0, 1.0] if abs(self._up[2]) < 0.9 else [0.0, 1.0, 0.0])
            b = np.cross(self._up, a)
            direction = -a - 0.6 * b + 0.5 * self._up
        direction /= np.linalg.norm(direction)
        cam = self.server.initial_camera
        cam.look_at = centre
        cam.position = centre + 1.4 * size * direction
        cam.up = self._up

    def _gui(self, frames, autoplay):
        gui = self.server.gui
        self._frames_box = gui.add_checkbox("frames", frames, hint="the axes of the base and link frames")

        @self._frames_box.on_update
        def _(_):
            for h in self._triads:
                h.visible = self._frames_box.value

        self.time_slider = self.play_box = None
        self.joint_sliders = []
        t = self.t
        if len(t) > 1:
            step = float(np.min(np.diff(t))) if len(t) > 1 else 1.0
            self.time_slider = gui.add_slider("time [s]", min=float(t[0]), max=float(t[-1]),
                                              step=max(step, 1e-6), initial_value=float(t[0]), marks=())
            self.play_box = gui.add_checkbox("play", autoplay, hint="run the motion at its recorded speed")

            @self.time_slider.on_update
            def _(_):
                self._show_index(self._nearest(self.time_slider.value))
        else:
            folder = gui.add_folder("joints")
            with folder:
                for j, name in enumerate(self.model.joint_names):
                    lo, hi = self.model.qlim[j]
                    wide = self._scale if self.model.prismatic[j] else np.pi
                    lo = min(lo if np.isfinite(lo) else -wide, self.q[j])       # within the limits, and q
                    hi = max(hi if np.isfinite(hi) else wide, self.q[j])
                    unit = "m" if self.model.prismatic[j] else "rad"
                    s = gui.add_slider(f"{name} [{unit}]", min=float(lo), max=float(hi),
                                       step=max(float(hi - lo), 1e-3) / 1000, initial_value=float(self.q[j]), marks=())
                    s.on_update(lambda _, j=j, s=s: self._set_joint(j, s.value))
                    self.joint_sliders.append(s)

    # drawing ------------------------------------------------------------------------------------------------

    def _draw(self, q, bodies, tool):
        with self._lock:
            for b, h in enumerate(self._frames[1:]):
                h.wxyz, h.position = _wxyz(bodies[b]), bodies[b][:3, 3]
            for s, h in self._sliding:
                pose, size = placed(s, q)
                h.position, h.scale = pose[:3, 3], (1.0, 1.0, float(size[1]))
            if self._tool_frame is not None and tool is not None:
                self._tool_frame.wxyz, self._tool_frame.position = _wxyz(tool), tool[:3, 3]

    def _nearest(self, time_):
        k = int(np.searchsorted(self.t, time_))
        if k > 0 and (k == len(self.t) or time_ - self.t[k - 1] <= self.t[k] - time_):
            k -= 1
        return k

    def _show_index(self, k):
        self._index, self.q = k, self._Q[k]
        self._draw(self._Q[k], self._bodies[k], None if self._tools is None else self._tools[k])

    def _set_joint(self, j, value):
        q = self.q.copy()
        q[j] = value
        self.set_q(q)

    def set_q(self, q):
        """Draw the model at configuration ``q`` (shape (n,) [rad or m]), placed by `rne.fkine`."""
        q = check_q(self.model, q)
        self.q = q
        tools = self._tool_poses(q[None])
        self._draw(q, body_poses(self.model, q[None])[0], None if tools is None else tools[0])

    @property
    def time(self):
        """The time of the sample drawn [s]; setting it moves the time slider (to the nearest sample)."""
        return float(self.t[self._index])

    @time.setter
    def time(self, value):
        value = _number("time", value, positive=False)
        if self.time_slider is None:
            raise ValueError("this viewer shows one configuration (rne.view.show): it has no time to set")
        self.time_slider.value = float(np.clip(value, self.t[0], self.t[-1]))

    @property
    def playing(self):
        """Whether the motion runs (the ``play`` box of the controls)."""
        return bool(self.play_box is not None and self.play_box.value)

    @playing.setter
    def playing(self, value):
        value = check_flag("playing", value)
        if self.play_box is None:
            raise ValueError("this viewer shows one configuration (rne.view.show): there is nothing to play")
        self.play_box.value = value

    def _playback(self):
        last = time.monotonic()
        while not self._closed.wait(_TICK):
            now = time.monotonic()
            if self.playing:
                t = self.time_slider.value + (now - last) * self._speed
                if t > self.t[-1]:
                    if not self._loop:
                        self.play_box.value = False
                    t = self.t[0] if self._loop else self.t[-1]
                self.time_slider.value = float(t)
            last = now

    # the viewer as a whole ----------------------------------------------------------------------------------

    def wait(self, timeout=None):
        """Block until Ctrl-C (or ``timeout`` seconds), then close the viewer.

        For scripts: ``rne.view.show(model, q).wait()`` keeps the page alive
        until the script is interrupted.
        """
        end = None if timeout is None else time.monotonic() + _number("timeout", timeout)
        try:
            while not self._closed.is_set() and (end is None or time.monotonic() < end):
                self._closed.wait(0.2)
        except KeyboardInterrupt:
            pass
        self.close()

    def close(self):
        """Stop the server (the page then shows it is disconnected)."""
        if not self._closed.is_set():
            self._closed.set()
            self.server.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def display(self, height=500):
        """The viewer as an IPython iframe (``height`` pixels), to show in a Jupyter cell."""
        from IPython.display import IFrame

        return IFrame(self.url, width="100%", height=int(_number("height", height)))

    def _repr_html_(self):
        return f'<iframe src="{self.url}" width="100%" height="500" style="border:none"></iframe>'

    def __repr__(self):
        what = f"{len(self.t)} samples, t = {self.t[0]:g}..{self.t[-1]:g} s" if len(self.t) > 1 else "one pose"
        return f"<rne.view.Viewer {self.model.name or 'model'} ({what}) at {self.url}>"


def _open(model, t, Q, tool, frames, urdf, geometry, host, port, wait, **extra):
    frames = check_flag("frames", frames)
    wait = check_flag("wait", wait)
    viewer = Viewer(model, t, Q, tool=tool, frames=frames, urdf=urdf, geometry=geometry, host=host, port=port,
                    **extra)
    if wait:
        print(f"rne.view: {viewer.url} (Ctrl-C to stop)", flush=True)
        viewer.wait()
    return viewer


def show(model, q=None, *, tool=None, frames=True, urdf=None, geometry="auto", host="127.0.0.1", port=None,
         wait=False):
    """Draw a model at one configuration in the browser, with a slider per joint.

    Parameters
    ----------
    model : Model
    q : array_like, shape (n,), optional
        Joint positions [rad or m]; default zeros.
    tool : array_like of shape (3,) or (4, 4), or str, optional
        A tool point [m] or pose in the last link frame, or the name of a link
        or of one of ``model.frames`` (as `rne.plot.robot` takes it): drawn as
        a magenta dot, with its axes when it has an orientation.
    frames : bool
        Draw the axes of the base and link frames (red, green, blue: x, y, z);
        a box of the controls turns them on and off.
    urdf : str or os.PathLike, optional
        The URDF whose meshes to draw; default, for a model named after an
        example-robot-data robot (`rne.models.load`), that robot's URDF.
    geometry : {'auto', 'links', 'meshes'}
        ``'links'``: simple solids built from the kinematic table (cylinders
        along the link lengths and offsets, a cylinder on each revolute axis,
        a box on each prismatic one, see `rne.view.shapes.link_shapes`);
        ``'meshes'``: the URDF's visuals; ``'auto'``: the meshes when there is
        a URDF, else the solids.
    host : str
        The address to serve on; default this machine only.
    port : int, optional
        Default a free port.
    wait : bool
        Block until Ctrl-C, then close (for scripts).

    Returns
    -------
    Viewer
        ``viewer.url`` is the page; in Jupyter the viewer displays as an iframe.

    Raises
    ------
    TypeError
        ``model`` is not a Model, ``q`` or ``tool`` not numeric, a flag not a bool.
    ValueError
        ``q`` not of shape ``(n,)`` or not finite, a bad ``tool`` or
        ``geometry``, ``geometry='meshes'`` without a URDF.

    Examples
    --------
    >>> import rne, rne.view
    >>> viewer = rne.view.show(rne.models.puma560(), [0, 0.5, -1, 0, 0.5, 0])
    >>> viewer.url
    'http://127.0.0.1:...'
    """
    check_model(model)
    q = np.zeros(model.n) if q is None else check_q(model, q)
    return _open(model, np.zeros(1), q[None], tool, frames, urdf, geometry, host, port, wait)


def play(traj, *, tool=None, frames=False, urdf=None, geometry="auto", speed=1.0, loop=True, autoplay=True,
         host="127.0.0.1", port=None, wait=False):
    """Play a trajectory in the browser, with a time slider and a play box.

    Every sample's link frames are computed up front by `rne.fkine` (one
    batched call per link); the slider and the playback show the sample
    nearest the time.

    Parameters
    ----------
    traj : Trajectory
        One trajectory (`rne.simulate`): ``traj.t`` (T,) [s], ``traj.q``
        (T, n) [rad or m], ``traj.model``.
    speed : float
        Playback speed, 1 for real time.
    loop : bool
        Start again at the end.
    autoplay : bool
        Start playing when the viewer opens.
    tool, frames, urdf, geometry, host, port, wait
        As in `show` (``frames`` default off).

    Returns
    -------
    Viewer
        ``viewer.time = 1.5`` moves the time slider, ``viewer.playing = False`` stops.

    Raises
    ------
    TypeError, ValueError
        As in `show`; ``traj`` not a trajectory, ``traj.q`` not (T, n),
        ``speed`` not a positive number.
    """
    model, t, Q = _samples(traj)
    speed = _number("speed", speed)
    return _open(model, t, Q, tool, frames, urdf, geometry, host, port, wait, speed=speed,
                 loop=check_flag("loop", loop), autoplay=check_flag("autoplay", autoplay))
