"""Models from URDF files and from Pinocchio models (needs the ``robots`` extra).

Pinocchio parses the URDF (`pinocchio.buildModelFromUrdf`); the core of `rne`
never imports it.  The conversion into the one model form (`rne.model`):

* Pinocchio joint ``j`` (1-based) becomes body ``j - 1``; the joint order and
  ``joint_names`` are Pinocchio's.  ``link_names`` are the URDF child links.
* Fixed joints are merged into the parent body by Pinocchio's parser (it adds
  the child's spatial inertia to the parent's).  The merged links, the base link
  and every other Pinocchio frame stay reachable by name in ``Model.frames``,
  the joint frames too (``pin_model.frames`` of type ``JOINT`` and
  ``FIXED_JOINT``, e.g. the Panda's ``panda_joint7``, ``panda_hand_joint``,
  ``world_joint`` or ``universe``): a joint's frame is Pinocchio's, the frame
  of the joint's child link, placed as ``data.oMf`` places it.  A name that is
  a link's and a joint's means the link.
* A joint about or along an axis ``a`` other than ``z`` gets a constant rotation
  ``A`` (``A e_z = a``) folded into its placement: joint frame {i} is
  Pinocchio's joint frame turned by ``A``, inertia and centre of mass are
  expressed in it, and ``frame[i] = A^{-1}`` so that `fkine` returns the URDF
  link frame, Pinocchio's ``data.oMi[j]``, exactly.
* Revolute, continuous (Pinocchio's ``(cos, sin)`` pair becomes one angle) and
  prismatic joints, aligned or not.  Floating, planar, spherical and other
  multi-DOF joints are rejected with a ValueError: the base is fixed.
* Each URDF link's ``<inertial>`` is checked before fixed joints merge it
  into a body: a mass of 0 with a nonzero rotational inertia, or principal
  moments that no mass distribution has, warn (`InertiaWarning`, one per
  link, naming the body it merges into) and are kept as given, as Pinocchio
  keeps them.  A parser that insists on physical inertias (Drake's, for one)
  replaces such data, so its model of the same file differs.
* ``<dynamics damping friction>`` become ``viscous`` and ``coulomb``,
  ``<limit lower upper>`` becomes ``qlim`` (continuous joints: unlimited), and
  ``pin_model.armature`` the armature.
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import inertia as _inertia
from .model import Model
from .model.links import _pose

if TYPE_CHECKING:
    from xml.etree import ElementTree

__all__ = ["from_urdf", "from_pinocchio", "to_pinocchio", "pinocchio_configuration", "axis_rotation", "check_physical",
           "prescan", "MAX_DEPTH", "InertiaWarning"]

_EXTRA = "pip install rne[robots]"


class InertiaWarning(UserWarning):
    """Inertial data that no mass distribution has, kept as given.

    Issued once per URDF link (before fixed joints merge links into bodies)
    or per body of a Pinocchio model: a mass of 0 with a nonzero rotational
    inertia, or principal moments that are negative or violate the triangle
    inequality ``I1 + I2 >= I3``.
    """


def _pin():
    try:
        import pinocchio
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ModuleNotFoundError(
            f"URDF import needs Pinocchio (the 'robots' extra): {_EXTRA}"
        ) from err
    return pinocchio


def axis_rotation(axis: ArrayLike) -> NDArray[np.float64]:
    """The rotation ``A`` taking ``e_z`` to the unit vector ``axis``.

    The smallest such rotation (about ``e_z x axis``); ``Rx(pi)`` for ``-e_z``.
    Exact (integer entries) for the coordinate axes.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Joint axis; normalised here.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    a = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(a)
    if a.shape != (3,) or not np.isfinite(norm) or norm == 0:
        raise ValueError(f"joint axis must be a nonzero 3-vector, got {axis!r}")
    a = a / norm
    c = a[2]
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, 0, a[0]], [0, 0, a[1]], [-a[0], -a[1], 0]])  # [e_z x a]_x
    return np.eye(3) + K + K @ K / (1 + c)


# shortname -> (prismatic, continuous)
_KINDS = {
    **dict.fromkeys(["JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"], (False, False)),
    **dict.fromkeys(["JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                     "JointModelRevoluteUnboundedUnaligned"], (False, True)),
    **dict.fromkeys(["JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"], (True, False)),
}


def from_pinocchio(pin_model: Any, gravity: ArrayLike | None = None, name: str | None = None,
                   check_inertia: Literal["warn"] | bool = "warn", warn: bool = True) -> Model:
    """Build a model from a fixed-base ``pinocchio.Model``.

    Parameters
    ----------
    pin_model : pinocchio.Model
        Every joint must have one degree of freedom (revolute, continuous or
        prismatic, any axis).
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; default ``pin_model.gravity``.
    name : str, optional
        Default ``pin_model.name``.
    check_inertia : {'warn', True, False}
        What to do with a rotational inertia that no mass distribution has
        (URDF data often violate the triangle inequality by round-off or worse):
        warn and keep it (default), raise (True), or keep it silently (False).
    warn : bool
        Run `check_physical` and warn about links that make ``M`` singular.

    Returns
    -------
    Model
    """
    pin = _pin()
    if not isinstance(pin_model, pin.Model):
        raise TypeError(f"pin_model must be a pinocchio.Model, got {type(pin_model).__name__}")
    if check_inertia not in ("warn", True, False):
        raise ValueError(f"check_inertia must be 'warn', True or False, got {check_inertia!r}")
    n = pin_model.njoints - 1
    if n < 1:
        raise ValueError(f"pin_model {pin_model.name!r} has no joints (nothing moves)")
    rot = [np.eye(3)]  # A per Pinocchio joint, the universe included
    cols = {k: [] for k in ("parent", "prismatic", "placement", "frame", "mass", "com", "inertia", "qlim")}
    lower, upper = pin_model.lowerPositionLimit, pin_model.upperPositionLimit
    q0 = pin.neutral(pin_model)
    for j in range(1, n + 1):
        joint = pin_model.joints[j]
        kind = _KINDS.get(joint.shortname())
        if kind is None or joint.nv != 1:
            base = " (a floating base: load the URDF without a root joint for a fixed base)" \
                if joint.shortname() == "JointModelFreeFlyer" else ""
            raise ValueError(
                f"joint {pin_model.names[j]!r} is a {joint.shortname()}{base}; "
                "only revolute, continuous and prismatic joints are supported"
            )
        prismatic, continuous = kind
        jdata = joint.createData()
        joint.calc(jdata, q0)
        S = np.asarray(jdata.S).ravel()  # motion subspace (linear; angular) in the joint frame
        A = axis_rotation(S[:3] if prismatic else S[3:])
        rot.append(A)
        lam = pin_model.parents[j]
        P = pin_model.jointPlacements[j].homogeneous
        cols["parent"].append(lam - 1)
        cols["prismatic"].append(prismatic)
        cols["placement"].append(_pose(rot[lam].T) @ P @ _pose(A))
        cols["frame"].append(_pose(A.T))
        Y = pin_model.inertias[j]
        cols["mass"].append(Y.mass)
        cols["com"].append(A.T @ Y.lever)
        cols["inertia"].append(A.T @ Y.inertia @ A)
        iq = joint.idx_q
        cols["qlim"].append((-np.inf, np.inf) if continuous else (lower[iq], upper[iq]))
    idx_v = [pin_model.joints[j].idx_v for j in range(1, n + 1)]
    link_names, frames = [], {}
    bodies = {}                # the first BODY frame after each frame: the URDF child link of a joint
    for f in pin_model.frames:
        if f.type == pin.FrameType.BODY:
            bodies.setdefault(f.parentFrame, f.name)
    for j in range(1, n + 1):
        jf = pin_model.getFrameId(pin_model.names[j], pin.FrameType.JOINT)
        link_names.append(bodies.get(jf, pin_model.names[j]))
    # link and operational frames first, then joint frames under names still free (a joint frame sits where
    # its child link's frame does, so a name that is both means the same place either way)
    joint_types = (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
    for f in sorted(pin_model.frames, key=lambda f: f.type in joint_types):
        if f.name in link_names or f.name in frames:
            continue
        j = f.parentJoint
        frames[f.name] = (j - 1, _pose(rot[j].T) @ f.placement.homogeneous)
    inertia = np.array(cols.pop("inertia"))
    strict = check_inertia is True
    if check_inertia == "warn":
        bad = [link_names[i] for i in range(n) if not _inertia.is_physical(inertia[i], rtol=1e-6)]
        if bad:
            warnings.warn(
                f"{pin_model.name}: non-physical rotational inertia (triangle inequality or "
                f"definiteness violated) kept as given for links {bad}",
                InertiaWarning, stacklevel=2,
            )
    friction = np.asarray(pin_model.friction, dtype=float)[idx_v]
    model = Model(
        **cols,
        inertia=inertia,
        armature=np.asarray(pin_model.armature, dtype=float)[idx_v],
        viscous=np.asarray(pin_model.damping, dtype=float)[idx_v],
        coulomb=np.stack([friction, friction], axis=-1),
        gravity=np.array(pin_model.gravity.linear) if gravity is None else gravity,
        joint_names=[pin_model.names[j] for j in range(1, n + 1)],
        link_names=link_names,
        frames=frames,
        name=pin_model.name if name is None else name,
        check_inertia=strict,
    )
    if warn:
        check_physical(model, stacklevel=3)
    return model


def from_urdf(path: str | os.PathLike[str], gravity: ArrayLike | None = None, name: str | None = None,
              check_inertia: Literal["warn"] | bool = "warn", warn: bool = True) -> Model:
    """Build a fixed-base model from a URDF file, parsed by Pinocchio.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file.  Meshes are not read.  The root link is fixed to the base
        frame, also for a robot meant to float (humanoids, quadrupeds).
    gravity, name, warn
        As in `from_pinocchio`.
    check_inertia : {'warn', True, False}
        As in `from_pinocchio`, applied to each URDF link's ``<inertial>``
        before fixed joints merge links (a merged body of physical links is
        physical): ``'warn'`` issues one `InertiaWarning` per offending link,
        True raises a ValueError naming them.

    Returns
    -------
    Model

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If the URDF does not parse, has a joint other than revolute,
        continuous, prismatic or fixed, a number that is not one (see
        `prescan`) or a chain deeper than `MAX_DEPTH`; with
        ``check_inertia=True``, if a link's inertial data are not physical.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"URDF file not found: {path!r}")
    if check_inertia not in ("warn", True, False):
        raise ValueError(f"check_inertia must be 'warn', True or False, got {check_inertia!r}")
    root = prescan(path)
    pin = _pin()
    try:
        pin_model = pin.buildModelFromUrdf(path)
    except (ValueError, RuntimeError) as err:
        raise ValueError(f"could not parse the URDF {path!r}: {err}") from None
    faults = [f"URDF link {link!r}: {fault}; {where}" for link, fault, where in
              (_inertial_faults(root) if check_inertia else ())]
    if faults and check_inertia is True:
        raise ValueError(f"{pin_model.name}: non-physical inertial data: " + "; ".join(faults))
    if check_inertia == "warn":
        for fault in faults:
            warnings.warn(f"{pin_model.name}: {fault}. rne keeps it as given, as Pinocchio does; a parser that "
                          "insists on physical inertias (Drake's, for one) replaces it, so its model differs",
                          InertiaWarning, stacklevel=3)
    return from_pinocchio(pin_model, gravity=gravity, name=name, check_inertia=check_inertia is True, warn=warn)


def _inertial_faults(root):
    """``(link, fault, where)`` per URDF link whose ``<inertial>`` no mass distribution has.

    ``where`` says which body the link's inertia ends in: its own (the child
    of a moving joint) or the body a chain of fixed joints merges it into.
    Links of the fixed base (the root and what fixed joints weld to it) move
    with nothing and are left out.
    """
    up = {}                                    # child link -> (parent link, joint type)
    for joint in root.iter("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is not None and c is not None:
            up[c.get("link")] = (p.get("link"), joint.get("type"))
    out = []
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        element = inertial.find("mass")
        mass = float(element.get("value", 0)) if element is not None else 0.0
        element = inertial.find("inertia")
        get = (lambda k: 0.0) if element is None else (lambda k: float(element.get(k, 0)))
        I = np.array([[get("ixx"), get("ixy"), get("ixz")], [get("ixy"), get("iyy"), get("iyz")],
                      [get("ixz"), get("iyz"), get("izz")]])
        moments = np.linalg.eigvalsh(I)
        text = "principal moments [" + ", ".join(f"{x:.4g}" for x in moments) + "] kg m^2"
        if mass == 0 and np.any(I != 0):
            fault = f"mass 0 with a nonzero rotational inertia ({text}), which no mass has"
        elif _inertia.is_physical(I, rtol=1e-6):      # the tolerance of `from_pinocchio`'s check
            continue
        elif moments[0] < -1e-6 * np.trace(np.abs(I)):
            fault = f"{text}: a negative one, which no mass has"
        else:
            fault = f"{text} violate the triangle inequality I1 + I2 >= I3, which no mass distribution does"
        name = body = link.get("name")
        while body in up and up[body][1] == "fixed":
            body = up[body][0]
        if body not in up:
            continue
        where = "it is its own body" if body == name else f"fixed joints merge it into the body of link {body!r}"
        out.append((name, fault, where))
    return out


#: The deepest chain of links a URDF may have (Pinocchio's parser recurses once per
#: link and overflows the C stack at a few thousand).
MAX_DEPTH = 2000

_NUMBERS = {"mass": ("value",), "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), "origin": ("xyz", "rpy"),
            "axis": ("xyz",), "limit": ("lower", "upper", "effort", "velocity"), "dynamics": ("damping", "friction")}


def prescan(path: str | os.PathLike[str]) -> ElementTree.Element:
    """Check a URDF file before the parser reads it: its numbers are finite numbers, its chains not too deep.

    Pinocchio's parser drops an inertial whose mass does not read as a number
    (``"abc"``, ``"nan"``) with a line on stderr, and recurses once per link.
    Here, without recursion: every numeric attribute of ``inertial``,
    ``origin``, ``axis``, ``limit`` and ``dynamics`` elements parses as finite
    numbers (a mass is also >= 0; limits may be infinite), and no chain of
    joints is deeper than `MAX_DEPTH`.  The XML is read by the standard
    library's expat parser, which does not fetch external entities.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    xml.etree.ElementTree.Element
        The document's root element.

    Raises
    ------
    ValueError
        Naming the link or joint, the attribute and the text found.
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ValueError(f"could not parse the URDF {os.fspath(path)!r}: {err}") from None
    for kind in ("link", "joint"):
        for element in root.iter(kind):
            owner = f"{kind} {element.get('name')!r}"
            for tag, attributes in _NUMBERS.items():
                for child in element.iter(tag):
                    for attribute in attributes:
                        text = child.get(attribute)
                        if text is not None:
                            _numbers(text, f"{owner}: <{tag} {attribute}>", allow_inf=tag == "limit",
                                     nonnegative=tag == "mass")
    parent = {}
    for joint in root.iter("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is not None and c is not None:
            parent[c.get("link")] = p.get("link")
    depth = {}
    for link in parent:
        chain = []
        while link in parent and link not in depth and len(chain) <= len(parent):
            chain.append(link)
            link = parent[link]
        if len(chain) > len(parent):
            raise ValueError(f"URDF {os.fspath(path)!r}: the joints form a loop through link {chain[-1]!r}")
        d = depth.get(link, 0)
        for name in reversed(chain):
            d += 1
            depth[name] = d
    deepest = max(depth.values(), default=0)
    if deepest > MAX_DEPTH:
        raise ValueError(f"URDF {os.fspath(path)!r}: a chain of {deepest} links, deeper than the parser handles "
                         f"(rne.urdf.MAX_DEPTH = {MAX_DEPTH})")
    return root


def _numbers(text, where, allow_inf=False, nonnegative=False):
    for word in text.split():
        try:
            x = float(word)
        except ValueError:
            raise ValueError(f"{where} = {text!r}: not a number") from None
        if x != x or (not allow_inf and x in (float("inf"), float("-inf"))):
            raise ValueError(f"{where} = {text!r}: not a finite number")
        if nonnegative and x < 0:
            raise ValueError(f"{where} = {text!r}: must be >= 0")


def check_physical(model: Model, rtol: float = 1e-10, stacklevel: int = 2) -> list[str]:
    """Warn about joints whose inertial data make the mass matrix singular.

    Joint ``i`` contributes ``M_ii = 0`` when everything it moves (its subtree)
    is massless, or, for a revolute joint, when that subtree has no inertia about
    the joint axis (a point mass on the axis, a leaf link with zero inertia).
    ``M_ii`` is evaluated at a fixed pseudo-random configuration within the
    joint limits, armature excluded; an armature makes ``M`` regular and
    silences the warning for that joint.

    Parameters
    ----------
    model : Model
    rtol : float
        ``M_ii <= rtol * max_k M_kk`` counts as zero.

    Returns
    -------
    list of str
        The joint names reported (empty when ``M`` is regular).
    """
    lo, hi = np.clip(model.qlim[:, 0], -np.pi, np.pi), np.clip(model.qlim[:, 1], -np.pi, np.pi)
    q = lo + (hi - lo) * np.random.default_rng(0).random(model.n)
    d = mass_matrix_diagonal(model, q) + model.armature_inertia
    scale = max(np.max(np.abs(d)), np.finfo(float).tiny)
    sub = model.mass.copy()
    for i in range(model.n - 1, -1, -1):
        if model.parent[i] >= 0:
            sub[model.parent[i]] += sub[i]
    bad, lines = [], []
    for i in np.flatnonzero(d <= rtol * scale):
        why = "everything it moves is massless" if sub[i] == 0 else "no inertia about its axis"
        bad.append(model.joint_names[i])
        lines.append(f"joint {model.joint_names[i]!r} (link {model.link_names[i]!r}): {why}")
    if bad:
        warnings.warn(
            f"{model.name or 'model'}: the mass matrix is singular; " + "; ".join(lines)
            + ". Give these links mass/inertia or an armature, or lock the joints (Model.reduced).",
            stacklevel=stacklevel,
        )
    return bad


def mass_matrix_diagonal(model: Model, q: ArrayLike) -> NDArray[np.float64]:
    """The diagonal of the mass matrix at ``q``, armature excluded, in O(n): each joint's subtree about its axis.

    ``M_ii`` is the moment of inertia about joint ``i``'s axis of everything
    the joint moves (revolute), or that subtree's mass (prismatic).  The
    subtrees' masses, first moments and inertias about the base origin add up
    from the leaves in base-frame axes; each is then moved to its joint's
    axis.  (The composite-rigid-body algorithm gives the whole matrix in
    O(n^2); a check of a 1,000-link chain needs only this.)

    Parameters
    ----------
    model : Model
    q : array_like, shape (n,)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (n,)
        [kg m^2 or kg].
    """
    n, q = model.n, np.asarray(q, dtype=float)
    T = np.empty((n, 4, 4))
    for i in range(n):
        motion = np.eye(4)
        if model.prismatic[i]:
            motion[2, 3] = q[i]
        else:
            c, s = np.cos(q[i]), np.sin(q[i])
            motion[:2, :2] = [[c, -s], [s, c]]
        p = model.parent[i]
        T[i] = (T[p] if p >= 0 else np.eye(4)) @ model.placement[i] @ motion
    R, origin = T[:, :3, :3], T[:, :3, 3]
    com = origin + np.einsum("nij,nj->ni", R, model.com)                  # base frame
    E = np.eye(3)
    # per body, about the base origin: I_c (base axes) + m (|c|^2 E - c c^T)
    inertia = np.einsum("nij,njk,nlk->nil", R, model.inertia, R) + model.mass[:, None, None] * (
        np.einsum("ni,ni->n", com, com)[:, None, None] * E - np.einsum("ni,nj->nij", com, com))
    mass, moment = model.mass.copy(), model.mass[:, None] * com
    for i in range(n - 1, -1, -1):                                         # subtrees, leaves first
        p = model.parent[i]
        if p >= 0:
            mass[p] += mass[i]
            moment[p] += moment[i]
            inertia[p] += inertia[i]
    d = np.empty(n)
    for i in range(n):
        if model.prismatic[i]:
            d[i] = mass[i]
            continue
        a, o = R[i][:, 2], origin[i]
        # about the axis through o: I_o = I_origin - (o h^T + h o^T) + m (|o|^2 E - o o^T) + 2 (o . h) E ...
        # as a quadratic form
        h, m = moment[i], mass[i]
        Io = inertia[i] - ((2 * o @ h) * E - np.outer(o, h) - np.outer(h, o)) + m * ((o @ o) * E - np.outer(o, o))
        d[i] = a @ Io @ a
    return d


def pinocchio_configuration(pin_model: Any, q: ArrayLike) -> NDArray[np.float64]:
    """rne joint positions -> Pinocchio's configuration vector.

    rne has one angle per continuous joint; Pinocchio stores ``(cos q, sin q)``.

    Parameters
    ----------
    pin_model : pinocchio.Model
        The model rne's model was built from (same joint order).
    q : array_like, shape (n,)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (nq,)
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (pin_model.nv,):
        raise ValueError(f"q must have shape ({pin_model.nv},), got {q.shape}")
    out = []
    for j in range(1, pin_model.njoints):
        idx = pin_model.joints[j].idx_v
        out += [np.cos(q[idx]), np.sin(q[idx])] if pin_model.joints[j].nq == 2 else [q[idx]]
    return np.array(out)


def to_pinocchio(model: Model) -> Any:
    """A ``pinocchio.Model`` with the rigid-body dynamics of an rne `Model`.

    Every rne joint becomes a Pinocchio RZ (revolute) or PZ (prismatic) joint
    placed at ``model.placement``, carrying the body's mass, centre of mass and
    inertia; armature and gravity are copied, and URDF-style ``damping`` and
    ``friction`` take the viscous coefficient and the Coulomb magnitude for
    ``qd > 0`` (Pinocchio's algorithms do not apply them).  Use it to check a
    model against Pinocchio.  Bodies must be numbered depth-first (each body's
    parent on the path to the previous body), the order Pinocchio assumes.

    ``pinocchio.Inertia`` refuses a rotational inertia with a negative
    diagonal entry, which round-off leaves in some parsed models (a zero
    inertia of iCub's ``r_hip_2`` reads ``diag(0, -5.4e-20, -5.4e-20)``).  A
    principal moment below zero by no more than ``1e-12`` times the largest
    principal moment of the model's bodies is round-off: it is set to zero
    (``I = V diag(max(lambda, 0)) V^T``), which moves the torques by that
    relative amount at most.  Inertias that violate only the triangle
    inequality are kept as given, as Pinocchio's own parser keeps them.

    Parameters
    ----------
    model : Model

    Returns
    -------
    pinocchio.Model

    Raises
    ------
    ValueError
        If the bodies are not numbered depth-first: Pinocchio's algorithms
        would silently give wrong results for that tree; or if a body's
        rotational inertia has a principal moment below zero by more than
        round-off (named with its body and link).
    """
    pin = _pin()
    for i in range(1, model.n):
        if model.parent[i] != -1 and model.parent[i] not in model.ancestors(i - 1):
            raise ValueError(
                f"body {i} (parent {model.parent[i]}) breaks the depth-first numbering Pinocchio needs: "
                "each body's parent must be on the path from the base to the body before it")
    pm = pin.Model()
    pm.name = model.name or "rne"
    ids = []
    moments, axes = np.linalg.eigh(model.inertia)
    tol = 1e-12 * max(np.max(moments), 0.0)
    for i in range(model.n):
        P = model.placement[i]
        joint = pin.JointModelPZ() if model.prismatic[i] else pin.JointModelRZ()
        parent = 0 if model.parent[i] < 0 else ids[model.parent[i]]
        jid = pm.addJoint(parent, joint, pin.SE3(P[:3, :3].copy(), P[:3, 3].copy()), model.joint_names[i])
        inertia = np.array(model.inertia[i], dtype=float)
        if moments[i, 0] < -tol:
            raise ValueError(
                f"body {i} (link {model.link_names[i]!r}): the rotational inertia has a negative principal moment "
                f"{moments[i, 0]:.3g} kg m^2 (principal moments {moments[i].tolist()}), which no mass has; "
                "Pinocchio refuses it")
        if moments[i, 0] < 0:                   # round-off: clipped to zero
            inertia = (axes[i] * np.maximum(moments[i], 0.0)) @ axes[i].T
            inertia = (inertia + inertia.T) / 2
        pm.appendBodyToJoint(jid, pin.Inertia(float(model.mass[i]), model.com[i].copy(), inertia), pin.SE3.Identity())
        ids.append(jid)
    pm.armature = np.array(model.armature_inertia, dtype=float)
    pm.damping = np.array(model.viscous, dtype=float)
    pm.friction = np.array(model.coulomb[:, 0], dtype=float)
    pm.gravity = pin.Motion(np.array(model.gravity, dtype=float), np.zeros(3))
    return pm
