"""What the viewer draws, as plain data: shapes fixed in the link frames, and the frames' poses.

No viser here.  A `Shape` is a cylinder, box, sphere or mesh rigidly attached
to a body's link frame (the frame `rne.fkine` reports) or to the base frame;
`body_poses` places the link frames as `rne.fkine` does (all links in one pass),
so a drawing is exactly where the kinematics puts it.

`link_shapes` builds simple link geometry for any model from its normal form
(``placement`` and ``frame``), which for a DH table is the table itself: for
each body, the piece from the parent's link-frame origin to the joint-frame
origin is split into its part normal to the joint axis (Craig's link length
``a_{i-1}`` along ``x_{i-1}``) and its part along the axis (the offset
``d_i`` along ``z_i``; for standard DH the ``d_i`` along ``z_{i-1}``), then
the piece from the joint-frame origin to the link-frame origin (the standard
DH ``a_i`` along ``x_i``); a cylinder about each revolute axis, a box on each
prismatic one, a cube at the base and a sphere at the end of each branch.

`urdf_shapes` reads the visual elements of a URDF (meshes, boxes, cylinders,
spheres, colours) and attaches each to the link frame `rne` keeps for its
link: a URDF link is a link of the model or one of ``model.frames`` (links
merged by fixed joints).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import check_model
from ..plot.geometry import poses

__all__ = ["Shape", "link_shapes", "urdf_shapes", "resolve_mesh", "body_poses", "placed", "shape_poses",
           "reach", "LINK_COLOR"]

#: Colours (RGB, 0..255): links, revolute joints, prismatic joints, the base, the tool, URDF visuals without one.
LINK_COLOR = (235, 120, 30)
JOINT_COLOR = (60, 70, 85)
PRISMATIC_COLOR = (40, 110, 200)
BASE_COLOR = (120, 120, 120)
TOOL_COLOR = (200, 40, 200)
VISUAL_COLOR = (190, 190, 195)

_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class Shape:
    """One solid of a drawing, fixed in a link frame.

    Attributes
    ----------
    kind : {'cylinder', 'box', 'sphere', 'mesh'}
    body : int
        The body whose link frame carries the shape, ``-1`` for the base frame.
    pose : ndarray, shape (4, 4)
        The shape's centre and axes in that frame; a cylinder's axis is the
        local z axis.
    size : tuple of float
        Cylinder ``(radius, length)``, box ``(x, y, z)`` edge lengths, sphere
        ``(radius,)``, mesh ``(sx, sy, sz)`` scale factors [m].
    color : tuple of int or None
        RGB, 0..255; None keeps a mesh's own colours.
    role : str
        ``'length'`` (normal to the next joint axis), ``'offset'`` (along it),
        ``'joint'``, ``'base'``, ``'end'``, or ``'visual'`` (from a URDF).
    mesh : str or None
        The mesh file, for ``kind='mesh'``.
    slide : int or None
        A prismatic joint's rail: at ``q`` the cylinder is ``q[slide]`` longer,
        its far end moving with the joint (see `placed`).
    """

    kind: str
    body: int
    pose: np.ndarray
    size: tuple
    color: tuple | None
    role: str
    mesh: str | None = None
    slide: int | None = None


def _translation(p):
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _along(start, end):
    """A pose centred between ``start`` and ``end`` whose z axis points from one to the other."""
    d = np.asarray(end, float) - start
    z = d / np.linalg.norm(d)
    return _frame_z(z, (start + end) / 2)


def _frame_z(z, origin):
    """A pose at ``origin`` with z axis ``z`` (unit), x and y completing it right-handed."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = origin
    return T


def _pieces(model):
    """Per body: (start S, elbow E, joint origin o, axis z) in the parent's link frame at q = 0,
    and the joint-frame origin in the body's own link frame."""
    mount = model.frames.get("mount")
    out = []
    for i in range(model.n):
        p = model.parent[i]
        G = model.placement[i] if p < 0 else np.linalg.solve(model.frame[p], model.placement[i])
        S = mount[1][:3, 3] if (p < 0 and mount is not None and mount[0] < 0) else np.zeros(3)
        o, z = G[:3, 3], G[:3, 2]
        E = o - np.dot(o - S, z) * z
        own = np.linalg.solve(model.frame[i], np.eye(4))           # joint frame {i} in the link frame
        out.append((S, E, o, z, own))
    return out


def reach(model):
    """The summed length of every link piece at ``q = 0`` [m] (1 for a model with none): the drawing's scale."""
    total = sum(np.linalg.norm(E - S) + np.linalg.norm(o - E) + np.linalg.norm(own[:3, 3])
                for S, E, o, _, own in _pieces(check_model(model)))
    return float(total) if total > _EPS else 1.0


def link_shapes(model, radius=None):
    """Simple solids for every link and joint of a model, from its kinematic table.

    Parameters
    ----------
    model : Model
    radius : float, optional
        Radius of the link cylinders [m]; default 2.5% of `reach`.  Joint
        cylinders are 1.6 times as wide and 4 radii long, prismatic boxes 3
        radii wide, the base cube 3.2 radii, end spheres 1.4 radii.

    Returns
    -------
    list of Shape
        For body ``i`` with parent ``p``: a ``'length'`` cylinder in frame
        {p} from the parent's link-frame origin ``S`` to the elbow ``E`` (the
        foot of the joint-frame origin ``o`` on the joint axis), an
        ``'offset'`` cylinder from ``E`` to ``o`` along the axis (for a
        prismatic joint a rail that follows ``q``), a ``'length'`` cylinder in
        the body's link frame from ``o`` to its origin (standard DH's ``a``),
        the ``'joint'`` solid on the axis at ``o``, an ``'end'`` sphere at the
        origin of every leaf body's link frame, and the ``'base'`` cube at the
        base origin.  Pieces shorter than 1e-9 m are left out.
    """
    check_model(model)
    if radius is None:
        radius = 0.025 * reach(model)
    radius = float(radius)
    if not math.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius must be a positive number of metres, got {radius!r}")
    r = radius
    shapes = [Shape("box", -1, np.eye(4), (3.2 * r,) * 3, BASE_COLOR, "base")]
    leaves = set(range(model.n)) - set(int(p) for p in model.parent)
    for i, (S, E, o, z, own) in enumerate(_pieces(model)):
        p = int(model.parent[i])
        a = np.linalg.norm(E - S)
        if a > _EPS:
            shapes.append(Shape("cylinder", p, _along(S, E), (r, a), LINK_COLOR, "length"))
        c = float(np.dot(o - E, z))
        if model.prismatic[i]:
            shapes.append(Shape("cylinder", p, _frame_z(z, E + c / 2 * z), (0.5 * r, c), LINK_COLOR, "offset",
                                slide=i))
        elif abs(c) > _EPS:
            shapes.append(Shape("cylinder", p, _along(E, o), (r, abs(c)), LINK_COLOR, "offset"))
        b = own[:3, 3]
        if np.linalg.norm(b) > _EPS:
            shapes.append(Shape("cylinder", i, _along(b, np.zeros(3)), (r, float(np.linalg.norm(b))), LINK_COLOR,
                                "length"))
        if model.prismatic[i]:
            shapes.append(Shape("box", i, own, (3.0 * r,) * 3, PRISMATIC_COLOR, "joint"))
        else:
            shapes.append(Shape("cylinder", i, own, (1.6 * r, 4.0 * r), JOINT_COLOR, "joint"))
        if i in leaves:
            shapes.append(Shape("sphere", i, np.eye(4), (1.4 * r,), LINK_COLOR, "end"))
    return shapes


def placed(shape, q):
    """A shape's pose in its link frame and its size at configuration ``q``.

    Parameters
    ----------
    shape : Shape
    q : ndarray, shape (..., n)
        Joint positions [rad or m].

    Returns
    -------
    pose : ndarray, shape (..., 4, 4)
    size : ndarray, shape (..., len(shape.size))
        Equal to ``shape.pose`` and ``shape.size`` except for a prismatic
        rail: its length is ``size[1] + q[slide]`` (its absolute value in
        ``size``) and its centre moves by half of ``q[slide]`` along its axis.
    """
    q = np.asarray(q, float)
    lead = q.shape[:-1]
    pose = np.broadcast_to(shape.pose, lead + (4, 4)).copy()
    size = np.broadcast_to(np.asarray(shape.size, float), lead + (len(shape.size),)).copy()
    if shape.slide is not None:
        s = q[..., shape.slide]
        pose[..., :3, 3] += 0.5 * s[..., None] * shape.pose[:3, 2]
        size[..., 1] = np.abs(shape.size[1] + s)
    return pose, size


def body_poses(model, q):
    """The link frames of every body in the base frame, as `rne.fkine` gives them, all in one pass.

    Parameters
    ----------
    model : Model
    q : ndarray, shape (..., n)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (..., n, 4, 4)
        ``[..., i, :, :]`` is ``rne.fkine(model, q, link=i + 1)``: the frame
        of link ``i + 1`` (body ``i``).
    """
    q = np.asarray(q, float)
    _, links = poses(model, q.reshape(-1, model.n))             # every link frame in one pass of the algorithm
    return links.reshape(q.shape[:-1] + (model.n, 4, 4))


def shape_poses(model, shapes, q):
    """Every shape's pose in the base frame, ``(..., len(shapes), 4, 4)``, at configurations ``q (..., n)``."""
    q = np.asarray(q, float)
    bodies = body_poses(model, q)
    out = []
    for s in shapes:
        local, _ = placed(s, q)
        out.append(local if s.body < 0 else bodies[..., s.body, :, :] @ local)
    return np.stack(out, axis=-3)


def _floats(text, count, where):
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{where}: expected {count} numbers, got {text!r}")
    return values


def _origin(element, where):
    """The pose of a URDF ``<origin xyz rpy>`` (identity when absent)."""
    T = np.eye(4)
    if element is None:
        return T
    x, y, z = _floats(element.get("xyz", "0 0 0"), 3, f"{where} origin xyz")
    r, p, w = _floats(element.get("rpy", "0 0 0"), 3, f"{where} origin rpy")
    cr, sr, cp, sp, cw, sw = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(w), math.sin(w)
    T[:3, :3] = [[cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr],     # Rz(yaw) Ry(pitch) Rx(roll)
                 [sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr],
                 [-sp, cp * sr, cp * cr]]
    T[:3, 3] = x, y, z
    return T


def _rgb(material, named, where):
    """A URDF material's colour as RGB 0..255, or None."""
    if material is None:
        return None
    color = material.find("color")
    if color is None:
        return named.get(material.get("name"))
    rgba = _floats(color.get("rgba"), 4, f"{where} color rgba")
    return tuple(int(round(255 * min(max(v, 0.0), 1.0))) for v in rgba[:3])


def resolve_mesh(filename, urdf):
    """The file a URDF mesh ``filename`` names, or None when it is nowhere to be found.

    ``package://<pkg>/<rest>`` is looked up in the folders above the URDF
    (a folder named ``<pkg>``, or one holding a ``<pkg>`` folder, as
    example-robot-data's ``share`` folder does) and in ``ROS_PACKAGE_PATH``;
    ``file://`` paths are taken as they are; other names are relative to the
    URDF's folder.
    """
    urdf = Path(urdf).resolve()
    if filename.startswith("file://"):
        path = Path(filename[len("file://"):])
        return path if path.is_file() else None
    if not filename.startswith("package://"):
        path = urdf.parent / filename
        return path if path.is_file() else None
    pkg, _, rest = filename[len("package://"):].partition("/")
    roots = list(urdf.parents) + [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    for root in roots:
        for path in (root / rest if root.name == pkg else None, root / pkg / rest):
            if path is not None and path.is_file():
                return path
    return None


def urdf_shapes(model, urdf):
    """The visual elements of a URDF, attached to the model's link frames.

    Parameters
    ----------
    model : Model
        A model of that URDF (`rne.Model.from_urdf`, `rne.models.load`),
        possibly reduced: a link that is neither a link of the model nor one
        of ``model.frames`` is left out.
    urdf : str or os.PathLike
        The URDF file.

    Returns
    -------
    shapes : list of Shape
        Role ``'visual'``; meshes carry their file (resolved by
        `resolve_mesh`) and the URDF scale, and the URDF colour or None.
    missing : list of str
        What was left out: links the model does not have, mesh files not found.

    Raises
    ------
    FileNotFoundError
        ``urdf`` is not a file.
    ValueError
        The URDF does not parse or has a malformed number.
    """
    check_model(model)
    if not isinstance(urdf, (str, os.PathLike)):
        raise TypeError(f"urdf must be a str or os.PathLike, got {type(urdf).__name__}")
    if not os.path.isfile(urdf):
        raise FileNotFoundError(f"URDF file not found: {os.fspath(urdf)!r}")
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as err:
        raise ValueError(f"could not parse the URDF {os.fspath(urdf)!r}: {err}") from None
    named = {}
    for m in root.findall("material"):
        rgb = _rgb(m, {}, f"material {m.get('name')!r}")
        if rgb is not None:
            named[m.get("name")] = rgb
    shapes, missing = [], []
    for link in root.findall("link"):
        name = link.get("name")
        visuals = link.findall("visual")
        if not visuals:
            continue
        try:
            body, F = model.link_frame(name)
        except ValueError:
            missing.append(f"link {name!r}")
            continue
        carrier = F if body < 0 else np.linalg.solve(model.frame[body], F)   # the URDF link in rne's link frame
        for k, vis in enumerate(visuals):
            where = f"link {name!r} visual {k}"
            pose = carrier @ _origin(vis.find("origin"), where)
            color = _rgb(vis.find("material"), named, where)
            geometry = vis.find("geometry")
            shape = None if geometry is None else next(iter(geometry), None)
            if shape is None:
                continue
            if shape.tag == "mesh":
                path = resolve_mesh(shape.get("filename", ""), urdf)
                if path is None:
                    missing.append(f"mesh {shape.get('filename')!r}")
                    continue
                scale = _floats(shape.get("scale", "1 1 1"), 3, f"{where} mesh scale")
                shapes.append(Shape("mesh", body, pose, tuple(scale), color, "visual", mesh=os.fspath(path)))
            elif shape.tag == "box":
                size = _floats(shape.get("size"), 3, f"{where} box size")
                shapes.append(Shape("box", body, pose, tuple(size), color or VISUAL_COLOR, "visual"))
            elif shape.tag == "cylinder":
                size = (_floats(shape.get("radius"), 1, f"{where} cylinder radius")[0],
                        _floats(shape.get("length"), 1, f"{where} cylinder length")[0])
                shapes.append(Shape("cylinder", body, pose, size, color or VISUAL_COLOR, "visual"))
            elif shape.tag == "sphere":
                size = tuple(_floats(shape.get("radius"), 1, f"{where} sphere radius"))
                shapes.append(Shape("sphere", body, pose, size, color or VISUAL_COLOR, "visual"))
    return shapes, missing
