"""Links and the one model form every algorithm works on.

A `Model` is a kinematic tree of ``n`` bodies, each joined to its parent by one
revolute or prismatic joint.  Whatever the source (modified DH, standard DH,
URDF), it is converted once, at construction, into this form:

* body ``i`` carries a *joint frame* {i} that turns about (revolute) or slides
  along (prismatic) its own z axis, as in Craig;
* ``placement`` is the constant pose of {i} in its parent's joint frame at
  ``q_i = 0``; the joint then applies ``Rz(q_i)`` or ``Tz(q_i)``;
* mass, centre of mass and rotational inertia are stored in the joint frame;
* ``frame`` is the constant pose, in {i}, of the frame the user named the link
  by (the standard-DH link frame, the URDF link frame); `fkine` and `jacobian`
  report that frame.

No algorithm ever branches on the convention the model came from.

Numbering, the same in every function of `rne`:

* a *joint* is its 0-based index ``0..n-1`` (as in ``q[j]``) or its name
  (``model.joint_names``): ``Model.reduced(lock=...)``, `Model.joint_index`,
  ``rne simulate --lock``;
* a *link frame* is Craig's frame number ``0..n`` -- 0 is the base frame {0},
  ``i`` the frame of link ``i`` -- or a link name, or the name of one of
  ``model.frames``: ``fkine``/``jacobian``/``cartesian_dynamics``/
  ``link_kinematics(link=...)``, ``jacobian(frame=...)``, ``reduced(tip=...)``,
  `Model.link_index`;
* link ``i`` is *body* ``i - 1``, moved by joint ``i - 1``: frame 3 is carried
  by joint 2 (``q[2]``), and per-body arrays (``model.mass[2]``) belong to it.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import os
import threading
import weakref
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from . import inertia as _inertia
from ._vec import IDENTITY, ZERO, Vec, add, compose, is_plain, mul, rot_x, rot_z, sub
from .numbers import FLOATS
from ._typing import FloatArray, LinkRef, Real

__all__ = ["Link", "Model", "Constants", "dh_frames"]


@dataclass(kw_only=True)
class Link:
    """One row of a Denavit-Hartenberg table with the link's dynamic data.

    A plain record: it stores what it is given (numbers, or sympy expressions for
    `rne.symbolic`).  `Model.from_mdh` and `Model.from_dh` validate it.  Every
    field is a keyword (``Link(alpha=np.pi / 2, a=1.0)``): the two DH
    conventions order the same four parameters differently, so a positional
    ``Link(np.pi / 2, 1.0)`` would be ambiguous and raises TypeError.

    Parameters
    ----------
    a, alpha, d, theta : float
        DH parameters [m, rad].  In modified DH (Craig) row ``i`` holds
        ``(alpha_{i-1}, a_{i-1}, d_i, theta_i)``; in standard DH it holds
        ``(d_i, theta_i, a_i, alpha_i)``.  ``theta`` (revolute) or ``d``
        (prismatic) is the constant offset added to the joint variable.
    joint : {'R', 'P'}
        Revolute or prismatic.
    mass : float
        Link mass [kg].
    com : array_like, shape (3,)
        Centre of mass in the link frame [m].
    inertia : array_like, shape (3, 3), optional
        Rotational inertia about the centre of mass in link-frame axes
        (Craig's ``^{C_i}I_i``) [kg m^2].  ``None`` is zero.
    armature : float
        Motor rotor inertia on the motor side [kg m^2].
    gear_ratio : float
        Motor-to-joint gear ratio; the joint sees ``gear_ratio**2 * armature``.
    viscous : float
        Joint-side viscous friction coefficient [N m s/rad or N s/m].
    coulomb : float or (float, float)
        Joint-side Coulomb friction magnitude [N m or N]; a pair gives the
        magnitudes for ``qd > 0`` and for ``qd < 0``.
    qlim : (float, float), optional
        Joint limits [rad or m]; kept for the user, not enforced.
    name : str, optional
        Link name.
    """

    a: Real = 0.0
    alpha: Real = 0.0
    d: Real = 0.0
    theta: Real = 0.0
    joint: str = "R"
    mass: Real = 0.0
    com: ArrayLike | Sequence[Real] = (0.0, 0.0, 0.0)
    inertia: ArrayLike | Sequence[Sequence[Real]] | None = None
    armature: Real = 0.0
    gear_ratio: Real = 1.0
    viscous: Real = 0.0
    coulomb: Real | tuple[Real, Real] = 0.0
    qlim: ArrayLike | None = None
    name: str | None = None

    def __new__(cls, *args: Any, **kwargs: Any) -> Link:
        if args:
            raise TypeError(
                f"Link() takes keyword arguments only, got {len(args)} positional: the two DH conventions "
                "order the four parameters differently (modified DH: alpha, a, d, theta; standard DH: d, "
                "theta, a, alpha), so positional values would be ambiguous; name them, e.g. "
                "Link(alpha=np.pi / 2, a=1.0)")
        return super().__new__(cls)


def _pose(R: ArrayLike | None = None, p: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, p
    return T


def dh_frames(rows: Sequence[Sequence[Real]], modified: bool, num: Any) -> list[Any]:
    """Joint frames of a chain of DH rows, over any number type.

    Parameters
    ----------
    rows : sequence of (a, alpha, d, theta)
        The DH parameters of each row (floats, or sympy expressions).
    modified : bool
        Craig's modified DH (row ``i = (alpha_{i-1}, a_{i-1}, d_i, theta_i)``:
        the x-screw of the row then its z-screw lead into joint frame {i},
        which is the link frame) or standard DH (row ``i = (d_i, theta_i, a_i,
        alpha_i)``: the z-screw leads into the joint frame, the x-screw on to
        the link frame {i}; joint ``i`` moves about ``z_{i-1}``).
    num : rne.numbers.Numbers
        Supplies cos and sin.

    Returns
    -------
    list of ((R, p), (R, p))
        Per row, the placement of joint frame {i} in the previous joint frame at
        zero joint variable, and the pose of the link frame in joint frame {i};
        rotations as row tuples, origins as `rne._vec.Vec`.
    """
    out, before = [], (IDENTITY, ZERO)  # the previous link frame in the previous joint frame
    for a, alpha, d, theta in rows:
        x = (rot_x(alpha, num), Vec(a, 0.0, 0.0))       # Tx(a) Rx(alpha): the two factors commute
        z = (rot_z(theta, num), Vec(0.0, 0.0, d))       # Rz(theta) Tz(d)
        to_joint, to_link = (compose(x, z), (IDENTITY, ZERO)) if modified else (z, x)
        out.append((compose(before, to_joint), to_link))
        before = to_link
    return out


def _is_rotation(R: Any) -> bool:
    """``R`` is a proper rotation matrix (orthonormal to 1e-9, determinant +1)."""
    return np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0


def _real(name, value):
    if isinstance(value, (bool, np.bool_)) or not np.isscalar(value) or not np.isreal(value):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _vector(name: str, value: Any, shape: tuple[int, ...]) -> FloatArray:
    arr = np.asarray(value)
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise TypeError(f"{name} must be a real array of shape {shape}, got {value!r}")
    arr = arr.astype(float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


_JOINTS = {"R": False, "P": True}


def _readonly(arr: ArrayLike, dtype: DTypeLike = float) -> NDArray[Any]:
    """A read-only copy of ``arr`` for good: a view of immutable bytes, so ``flags.writeable = True`` raises.

    A model's numbers are folded into its kernels; an array made writable
    again would let the model change behind them.
    """
    arr = np.ascontiguousarray(arr, dtype=dtype)
    return np.frombuffer(arr.tobytes(), dtype=arr.dtype).reshape(arr.shape)


@dataclass(frozen=True, eq=False)
class Model:
    """A kinematic tree of rigid bodies with revolute and prismatic joints.

    Build one from a table or a file::

        Model.from_mdh(links)          # Craig's modified DH rows (rne.Link), the book's frames
        Model.from_dh(links)           # standard DH rows
        Model.from_urdf("robot.urdf")  # fixed joints merged; or rne.models.load("panda")
        Model.from_pinocchio(pin_model)

    Models are immutable: `replace` returns a copy with fields changed (e.g.
    ``gravity=(0, 0, 0)``, ``viscous=[5, 5, 5]``), `reduced` one with joints
    locked, welded or dropped.

    The normal form.  Whatever the source, the model is a tree of ``n``
    bodies; body ``i`` is moved by joint ``i`` and carries a *joint frame*
    {i} that turns about (revolute) or slides along (prismatic) its own z
    axis, as in Craig.  ``placement[i]`` is the pose of {i} in its parent's
    joint frame at ``q_i = 0``.  The user's *link frame* -- the frame a DH row
    or a URDF link defines -- sits at ``frame[i]`` in {i}: the same frame for
    modified DH, the DH x-screw away for standard DH, the joint axis folded in
    for URDF.  Dynamic data are *stored in the joint frames* (``com``,
    ``inertia``); `link_com` and `link_inertia` give them back in the link
    frames they were given in (``Model.from_dh([Link(a=1, com=(-0.5, 0, 0),
    ...)])`` stores ``com = (0.5, 0, 0)`` in the joint frame and reads back
    ``link_com = (-0.5, 0, 0)``).  `constants` holds the numbers the
    algorithms read, derived once.

    Numbering (the same in every function): joints are 0-based indices or
    names; link frames are Craig's numbers ``0..n`` (0 the base frame {0},
    ``i`` link ``i``, which is body and joint ``i - 1``) or names
    (`joint_index`, `link_index`).  The constructor takes the normal form
    directly and validates it.

    Attributes
    ----------
    n : int
        Number of joints (degrees of freedom).
    parent : ndarray of int, shape (n,)
        Parent body of each body, ``-1`` for the base; ``parent[i] < i``.
    prismatic : ndarray of bool, shape (n,)
        True for a prismatic joint, False for a revolute one.
    placement : ndarray, shape (n, 4, 4)
        Pose of joint frame {i} in its parent's joint frame at ``q_i = 0``.
    frame : ndarray, shape (n, 4, 4)
        Pose of the user's link frame in joint frame {i}.
    mass : ndarray, shape (n,)
        Body masses [kg].
    com : ndarray, shape (n, 3)
        Centres of mass in the joint frames [m] (`link_com`: in the link frames).
    inertia : ndarray, shape (n, 3, 3)
        Rotational inertias about the centres of mass, joint-frame axes [kg m^2]
        (`link_inertia`: in link-frame axes).
    armature : ndarray, shape (n,)
        Motor-side rotor inertias [kg m^2]; the joint sees ``gear_ratio**2 * armature``.
    gear_ratio : ndarray, shape (n,)
    viscous : ndarray, shape (n,)
        Joint-side viscous coefficients [N m s/rad or N s/m].
    coulomb : ndarray, shape (n, 2)
        Joint-side Coulomb magnitudes for ``qd > 0`` and ``qd < 0`` [N m or N].
    qlim : ndarray, shape (n, 2)
        Joint limits [rad or m], ``(-inf, inf)`` when unknown.
    gravity : ndarray, shape (3,)
        Gravity acceleration in the base frame [m/s^2].
    joint_names, link_names : tuple of str
    frames : dict of str to (int, ndarray of shape (4, 4))
        Further named frames (URDF links merged by fixed joints, the base link,
        tool frames such as the Panda's ``panda_hand_tcp``): name -> (body,
        pose in joint frame {body}); body ``-1`` is the base frame.  `fkine`
        and `jacobian` accept these names too.
    name : str or None
    check_inertia : bool
        Reject inertias no mass distribution has (the default).
    """

    # the types after __post_init__ (read-only arrays); the defaults (None, a tuple) stand for the values it fills in
    parent: NDArray[np.intp]
    prismatic: NDArray[np.bool_]
    placement: NDArray[np.float64]
    frame: NDArray[np.float64]
    mass: NDArray[np.float64]
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]
    armature: NDArray[np.float64] = None  # type: ignore[assignment]
    gear_ratio: NDArray[np.float64] = None  # type: ignore[assignment]
    viscous: NDArray[np.float64] = None  # type: ignore[assignment]
    coulomb: NDArray[np.float64] = None  # type: ignore[assignment]
    qlim: NDArray[np.float64] = None  # type: ignore[assignment]
    gravity: NDArray[np.float64] = (0.0, 0.0, -9.81)  # type: ignore[assignment]
    joint_names: tuple[str, ...] = None  # type: ignore[assignment]
    link_names: tuple[str, ...] = None  # type: ignore[assignment]
    frames: dict[str, tuple[int, NDArray[np.float64]]] = None  # type: ignore[assignment]
    name: str | None = None
    check_inertia: bool = field(default=True, repr=False)
    _constants: Constants | None = field(default=None, init=False, repr=False, compare=False)
    _digest: str | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731

        def floats(key, value):
            try:
                arr = np.asarray(value, dtype=float)
            except (ValueError, TypeError):
                raise TypeError(f"{key} must be real numbers, got {value!r}") from None
            return arr

        parent = np.asarray(self.parent)
        n = parent.shape[0] if parent.ndim == 1 else 0
        if n == 0:
            raise ValueError("a model needs at least one joint (got an empty link list)")
        if not np.issubdtype(parent.dtype, np.integer):
            raise TypeError("parent must be an integer array")
        for i, p in enumerate(parent):
            if not -1 <= p < i:
                raise ValueError(f"parent[{i}] = {p}: parents must precede their children")
        set_("parent", _readonly(parent, np.intp))
        prismatic = np.asarray(self.prismatic)
        if prismatic.dtype.kind not in "bi":
            raise TypeError(f"prismatic must be booleans, got {self.prismatic!r}")
        prismatic = prismatic.astype(bool).reshape(-1)
        if prismatic.shape != (n,):
            raise ValueError(f"prismatic must have shape ({n},)")
        set_("prismatic", _readonly(prismatic, bool))

        def per_joint(key, default, shape=()):
            value = getattr(self, key)
            value = default if value is None else value
            try:
                arr = np.broadcast_to(floats(key, value), (n, *shape))
            except ValueError:
                raise ValueError(f"{key} must be one value or {n} values of shape {shape}, "
                                 f"got shape {np.shape(value)}") from None
            if not np.all(np.isfinite(arr)):
                if key != "qlim":
                    raise ValueError(f"{key} contains NaN or inf")
            set_(key, _readonly(arr))

        for key, shape in (("placement", (4, 4)), ("frame", (4, 4)), ("com", (3,)), ("inertia", (3, 3))):
            arr = floats(key, getattr(self, key))
            if arr.shape != (n, *shape):
                raise ValueError(f"{key} must have shape {(n, *shape)}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{key} contains NaN or inf")
            set_(key, _readonly(arr))
        per_joint("mass", 0.0)
        per_joint("armature", 0.0)
        per_joint("gear_ratio", 1.0)
        per_joint("viscous", 0.0)
        coulomb = floats("coulomb", 0.0 if self.coulomb is None else self.coulomb)
        if coulomb.ndim == 1 and coulomb.shape == (n,):
            coulomb = np.stack([coulomb, coulomb], axis=-1)
        set_("coulomb", coulomb)
        per_joint("coulomb", 0.0, (2,))
        per_joint("qlim", (-np.inf, np.inf), (2,))
        for i in range(n):
            if self.mass[i] < 0:
                raise ValueError(f"link {i + 1}: mass must be >= 0, got {self.mass[i]}")
            for key in ("armature", "viscous"):
                if getattr(self, key)[i] < 0:
                    raise ValueError(f"link {i + 1}: {key} must be >= 0")
            if np.any(self.coulomb[i] < 0):
                raise ValueError(f"link {i + 1}: coulomb magnitudes must be >= 0")
            with np.errstate(over="ignore"):
                reflected = self.gear_ratio[i] ** 2 * self.armature[i]
            if not np.isfinite(reflected):
                raise ValueError(f"link {i + 1}: armature {self.armature[i]:g} x gear_ratio**2 "
                                 f"({self.gear_ratio[i]:g}**2) overflows float64")
            for key in ("placement", "frame"):
                if not _is_rotation(getattr(self, key)[i, :3, :3]):
                    raise ValueError(f"{key}[{i}] does not hold a rotation matrix")
            if self.check_inertia:
                _inertia.check(self.inertia[i], name=f"link {i + 1} inertia")
            elif np.max(np.abs(self.inertia[i] - self.inertia[i].T)) > 1e-9 * max(
                np.trace(np.abs(self.inertia[i])), 1e-300
            ):
                raise ValueError(f"link {i + 1} inertia is not symmetric")
        g = _vector("gravity", self.gravity, (3,))
        set_("gravity", _readonly(g))
        names = self.joint_names
        names = tuple(f"q{i + 1}" for i in range(n)) if names is None else tuple(names)
        if len(names) != n:
            raise ValueError(f"joint_names must have {n} entries, got {len(names)}")
        set_("joint_names", names)
        links = self.link_names
        links = tuple(f"link{i + 1}" for i in range(n)) if links is None else tuple(links)
        if len(links) != n:
            raise ValueError(f"link_names must have {n} entries, got {len(links)}")
        set_("link_names", links)
        frames = {}
        for key, value in (self.frames or {}).items():
            try:
                body, pose = value
            except (TypeError, ValueError):
                raise ValueError(f"frames[{key!r}] must be a pair (body, 4x4 pose)") from None
            if isinstance(body, (bool, np.bool_)) or not isinstance(body, (int, np.integer)) or not -1 <= body < n:
                raise ValueError(f"frames[{key!r}]: body must be an int in -1..{n - 1}, got {body!r}")
            pose = _vector(f"frames[{key!r}] pose", pose, (4, 4))
            if not _is_rotation(pose[:3, :3]):
                raise ValueError(f"frames[{key!r}] pose does not hold a rotation matrix")
            frames[str(key)] = (int(body), _readonly(pose))
        set_("frames", frames)

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_mdh(cls, links: Sequence[Link], gravity: ArrayLike = (0.0, 0.0, -9.81), name: str | None = None,
                 check_inertia: bool = True) -> Model:
        """Build a serial chain from Craig's modified DH rows.

        Parameters
        ----------
        links : sequence of Link
            Row ``i`` holds ``(alpha_{i-1}, a_{i-1}, d_i, theta_i)``; the link's
            dynamic data are in frame {i}, which is the joint frame.
        gravity : array_like, shape (3,)
            Gravity acceleration in frame {0} [m/s^2].
        name : str, optional
        check_inertia : bool
            Reject inertias that no mass distribution has (default).  Pass False
            for published data that violate the triangle inequality.
        """
        return cls._from_rows(links, True, gravity, name, check_inertia)

    @classmethod
    def from_dh(cls, links: Sequence[Link], gravity: ArrayLike = (0.0, 0.0, -9.81), name: str | None = None,
                check_inertia: bool = True) -> Model:
        """Build a serial chain from standard (distal) DH rows.

        Parameters
        ----------
        links : sequence of Link
            Row ``i`` holds ``(d_i, theta_i, a_i, alpha_i)``: frame {i} is
            ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` in frame {i-1} and joint
            ``i`` moves about ``z_{i-1}``.  The link's dynamic data are in frame {i}.
        gravity, name, check_inertia
            As in `from_mdh`.
        """
        return cls._from_rows(links, False, gravity, name, check_inertia)

    @classmethod
    def _from_rows(cls, links, modified, gravity, name, check_inertia):
        if isinstance(links, Link):
            links = [links]
        links = list(links)
        if not links:
            raise ValueError("links must hold at least one Link (got an empty list)")
        rows, cols = [], {k: [] for k in (
            "prismatic", "mass", "com", "inertia", "armature", "gear_ratio", "viscous", "coulomb", "qlim")}
        for i, link in enumerate(links, start=1):
            if not isinstance(link, Link):
                raise TypeError(f"links[{i - 1}] must be an rne.Link, got {type(link).__name__}")
            kind = str(link.joint).upper()
            if kind not in _JOINTS:
                raise ValueError(f"link {i}: joint must be 'R' (revolute) or 'P' (prismatic), got {link.joint!r}")
            rows.append(tuple(_real(f"link {i}: {k}", getattr(link, k)) for k in ("a", "alpha", "d", "theta")))
            cols["mass"].append(_real(f"link {i}: mass", link.mass))
            cols["com"].append(_vector(f"link {i}: com", link.com, (3,)))
            cols["inertia"].append(np.zeros((3, 3)) if link.inertia is None
                                   else _vector(f"link {i}: inertia", link.inertia, (3, 3)))
            coulomb = np.asarray(link.coulomb, dtype=float)
            if coulomb.shape not in ((), (1,), (2,)):
                raise ValueError(f"link {i}: coulomb must be a number or a pair (qd > 0, qd < 0)")
            cols["coulomb"].append(np.abs(np.broadcast_to(coulomb, (2,))))
            cols["qlim"].append((-np.inf, np.inf) if link.qlim is None else _vector(f"link {i}: qlim", link.qlim, (2,)))
            cols["prismatic"].append(_JOINTS[kind])
            for k in ("armature", "gear_ratio", "viscous"):
                cols[k].append(_real(f"link {i}: {k}", getattr(link, k)))
        placement, frame = [], []
        for i, ((R0, p0), (Rf, pf)) in enumerate(dh_frames(rows, modified, FLOATS)):
            placement.append(_pose(R0, p0))
            frame.append(_pose(Rf, pf))
            # the link's data are given in its link frame: move them to the joint frame
            Rf = np.array(Rf)
            cols["com"][i] = Rf @ cols["com"][i] + np.array(pf)
            cols["inertia"][i] = Rf @ cols["inertia"][i] @ Rf.T
        n = len(links)
        return cls(
            parent=np.arange(n) - 1,
            placement=np.array(placement),
            frame=np.array(frame),
            gravity=gravity,
            link_names=[link.name or f"link{i}" for i, link in enumerate(links, start=1)],
            name=name,
            check_inertia=check_inertia,
            **cols,
        )

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str], **kwargs: Any) -> Model:
        """Build a fixed-base model from a URDF file (needs the ``robots`` extra).

        Pinocchio parses the file; fixed joints are merged.  Keywords
        ``gravity``, ``name``, ``check_inertia``, ``warn``: see `rne.urdf.from_urdf`.
        """
        from .urdf import from_urdf

        return from_urdf(path, **kwargs)

    @classmethod
    def from_pinocchio(cls, pin_model: Any, **kwargs: Any) -> Model:
        """Build a model from a fixed-base ``pinocchio.Model`` (needs the ``robots`` extra).

        See `rne.urdf.from_pinocchio` for the conversion and the keywords.
        """
        from .urdf import from_pinocchio

        return from_pinocchio(pin_model, **kwargs)

    # ------------------------------------------------------------------ queries
    @property
    def n(self) -> int:
        """Number of joints (degrees of freedom)."""
        return self.parent.shape[0]

    @property
    def armature_inertia(self) -> NDArray[np.float64]:
        """Joint-side armature ``gear_ratio**2 * armature``, shape (n,) [kg m^2 or kg]."""
        return self.gear_ratio**2 * self.armature

    @property
    def link_com(self) -> NDArray[np.float64]:
        """Centres of mass in the link frames (the frames the model was given in), shape (n, 3) [m].

        ``com`` holds them in the joint frames; for modified DH the two agree.
        """
        R, p = self.frame[:, :3, :3], self.frame[:, :3, 3]
        return np.einsum("nji,nj->ni", R, self.com - p)

    @property
    def link_inertia(self) -> NDArray[np.float64]:
        """Rotational inertias about the centres of mass in link-frame axes, shape (n, 3, 3) [kg m^2]."""
        R = self.frame[:, :3, :3]
        return np.swapaxes(R, -1, -2) @ self.inertia @ R

    def replace(self, **changes: Any) -> "Model":
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            Any constructor field: ``gravity=(0, 0, 0)``, ``name=...``, or a
            per-joint quantity given as one value for all joints or a sequence of
            ``n`` values, e.g. ``viscous=[5, 5, 5]``, ``coulomb=0.1``,
            ``armature=...``, ``gear_ratio=...``, ``mass=...``, ``qlim=...``.
            ``com`` and ``inertia`` are in the joint frames (see `Model`);
            ``link_com`` (n, 3) and ``link_inertia`` (n, 3, 3) give them in the
            link frames instead, as `Link` takes them.
        """
        fields = {f.name for f in dataclasses.fields(self) if f.init}
        unknown = set(changes) - fields - {"link_com", "link_inertia"}
        if unknown:
            raise TypeError(f"replace() got unknown fields {sorted(unknown)}; known: {sorted(fields)}, "
                            "link_com, link_inertia")
        R, p = self.frame[:, :3, :3], self.frame[:, :3, 3]
        for key, joint, shape in (("link_com", "com", (3,)), ("link_inertia", "inertia", (3, 3))):
            if key not in changes:
                continue
            if joint in changes:
                raise TypeError(f"replace() got both {joint} (joint frames) and {key} (link frames)")
            value = np.asarray(changes.pop(key), dtype=float)
            if value.shape != (self.n, *shape):
                raise ValueError(f"{key} must have shape {(self.n, *shape)}, got {value.shape}")
            changes[joint] = (np.einsum("nij,nj->ni", R, value) + p if key == "link_com"
                              else R @ value @ np.swapaxes(R, -1, -2))
        return dataclasses.replace(self, **changes)

    def joint_index(self, joint: int | str, argument: str = "joint") -> int:
        """The 0-based index of a joint given by its index ``0..n-1`` or its name.

        ``argument`` names the caller's argument in the errors.
        """
        if isinstance(joint, str):
            if joint not in self.joint_names:
                raise ValueError(f"{argument}: joint {joint!r} is not in this model; joints: {self.joint_names}")
            return self.joint_names.index(joint)
        if isinstance(joint, (bool, np.bool_)) or not isinstance(joint, (int, np.integer)):
            raise TypeError(f"{argument}: joints are 0-based indices 0..{self.n - 1} or names, got {joint!r}")
        if not 0 <= joint < self.n:
            raise ValueError(f"{argument}: joint index must be in 0..{self.n - 1} (0-based), got {joint}")
        return int(joint)

    def link_index(self, link: LinkRef) -> int:
        """The body carrying link frame ``link``: None (the last), a frame number 0..n, or a link name.

        Frame numbers are Craig's (0 the base frame {0}, ``i`` the frame of
        link ``i``); bodies are 0-based like the joints that move them, so
        frame ``i`` is body ``i - 1``: ``link_index(3) == 2``, the body of
        joint 2 (``q[2]``).  Returns ``-1`` for the base frame {0}.
        """
        if link is None:
            return self.n - 1
        if isinstance(link, str):
            if link in self.link_names:
                return self.link_names.index(link)
            raise ValueError(f"link {link!r} is not in this model; links: {self.link_names}")
        if isinstance(link, (bool, np.bool_)) or not isinstance(link, (int, np.integer)):
            raise TypeError(f"link must be None, a frame number 0..{self.n} or a link name, got {link!r}")
        if not 0 <= link <= self.n:
            raise ValueError(f"link must be in 0..{self.n} (0 is the base frame), got {link}")
        return int(link) - 1

    def link_frame(self, link: LinkRef) -> tuple[int, NDArray[np.float64]]:
        """Body and pose of a named frame: a link (see `link_index`) or a `frames` entry.

        Returns
        -------
        body : int
            ``-1`` for the base, else the body index.
        pose : ndarray, shape (4, 4)
            Pose of the frame in joint frame {body} (in the base frame for ``-1``).
        """
        if isinstance(link, str) and link not in self.link_names and link in self.frames:
            return self.frames[link]
        try:
            i = self.link_index(link)
        except ValueError:
            if isinstance(link, str) and self.frames:
                some = ", ".join(repr(f) for f in list(self.frames)[:12])
                raise ValueError(
                    f"link {link!r} is not in this model; links: {self.link_names}; "
                    f"{len(self.frames)} other frames in model.frames: {some}"
                    + (", ..." if len(self.frames) > 12 else "")) from None
            raise
        return i, (np.eye(4) if i < 0 else self.frame[i])

    def reduced(self, lock: Mapping[int | str, float] | Sequence[int | str] | None = None,
                tip: int | str | Sequence[int | str] | None = None, drop: bool = False) -> "Model":
        """A model with fewer joints: some locked, or only the chain to a tip.

        A locked joint is frozen at its value and its body is welded to its
        parent: masses, first moments and inertias are combined exactly, as in
        Pinocchio's ``buildReducedModel``; its frames stay reachable by name.

        Parameters
        ----------
        lock : dict or sequence, optional
            Joints to lock (0-based indices or names, as everywhere), as
            ``{joint: value}`` [rad or m] or a sequence (locked at 0):
            ``lock=[6]`` locks the seventh joint, ``q[6]``.  A value outside
            the joint's limits (``qlim``) warns (UserWarning).
        tip : str or int or sequence, optional
            Keep only the joints on the path from the base to this link frame
            (or to each of these): a link or frame name, or a frame number
            ``1..n`` as in `rne.fkine` (frame ``i`` is carried by joint
            ``i - 1``, so ``tip=6`` keeps joints 0..5 of a chain, ``q[:6]``).
            All other joints are locked, at their ``lock`` value or 0.
        drop : bool
            With ``tip``: discard, rather than weld, the bodies off the paths
            from the base to the tips (the subtree beyond a tip, side branches),
            e.g. the first 3 joints of an arm without the mass of its wrist.

        Returns
        -------
        Model

        Warns
        -----
        UserWarning
            A ``lock`` value outside the joint's limits ``qlim`` (the message
            names the joint, the value and the limits).
        """
        from .reduce import reduced

        return reduced(self, lock=lock, tip=tip, drop=drop)

    def with_payload(self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), inertia: ArrayLike | None = None,
                     link: LinkRef = None) -> "Model":
        """A copy with a rigid payload added to (never replacing) a link's inertia.

        The payload's mass properties are combined with the link's exactly
        (parallel-axis theorem), as if welded to it: the gravity load grows by
        ``-jacobian(model, q, link, tool=com).T @ [mass * gravity; 0]`` and the
        mass matrix by the payload's own inertia seen through that Jacobian.

        Parameters
        ----------
        mass : float
            Payload mass [kg], >= 0.
        com : array_like, shape (3,)
            Its centre of mass in the link's frame (the frame `fkine` reports
            for ``link``) [m].
        inertia : array_like, shape (3, 3), optional
            Its rotational inertia about its own centre of mass, in the link
            frame's axes [kg m^2]; None is a point mass.
        link : None, int or str
            The link that carries it: None (the last), a frame number ``1..n``,
            a link name or a name of ``model.frames`` (``com`` and ``inertia``
            are then in that frame).

        Returns
        -------
        Model

        Examples
        --------
        >>> arm = rne.models.puma560()
        >>> loaded = arm.with_payload(2.0, com=(0, 0, 0.1))     # 2 kg, 10 cm out along z6
        """
        from .transform import with_payload

        return with_payload(self, mass, com, inertia, link)

    def mounted(self, T: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> "Model":
        """The arm with its base at pose ``T`` in the world: on a wall, a ceiling, a tilted stand.

        ``T`` is folded into the placements of the root joints (and into the
        base-frame entries of ``frames``), so the new model's base frame *is*
        the world: `fkine` and ``jacobian(frame="base")`` report world
        coordinates, ``gravity`` is given in world axes, external wrenches are
        in world axes, and every algorithm runs unchanged.  The arm's own base
        frame stays reachable by name as ``frames["mount"]`` (``fkine(model, q,
        link="mount")`` is ``T``).

        Parameters
        ----------
        T : array_like, shape (4, 4)
            Pose of the arm's base frame {0} in the world: a rotation matrix and
            a translation [m], last row ``(0, 0, 0, 1)``.
        gravity : array_like, shape (3,)
            Gravity in world axes [m/s^2].

        Returns
        -------
        Model

        Examples
        --------
        A Puma on the ceiling, 3 m up, upside down::

            T = np.diag([1.0, -1.0, -1.0, 1.0]); T[2, 3] = 3.0
            ceiling = rne.models.puma560().mounted(T)
        """
        from .transform import mounted

        return mounted(self, T, gravity)

    def with_parameters(self, pi: ArrayLike, check_inertia: bool | None = None) -> "Model":
        """A copy with the inertial, armature and friction parameters ``pi``.

        The inverse of `rne.parameters`: ``rne.parameters(model.with_parameters(pi))``
        equals ``pi`` (to rounding).

        Parameters
        ----------
        pi : array_like, shape (14 n,)
            Per body ``m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``
            (inertia about the origin of joint frame {i}, joint-frame axes);
            then per joint the reflected armature ``gear_ratio**2 armature``,
            viscous, Coulomb (+) and Coulomb (-) (see `rne.transform`).
        check_inertia : bool, optional
            Reject rotational inertias about the centres of mass that no mass
            distribution has; default the model's own setting.

        Returns
        -------
        Model
            The armature is stored motor-side (divided by ``gear_ratio**2``).

        Raises
        ------
        ValueError
            A negative mass, armature or friction coefficient, a first moment
            without mass, or (with ``check_inertia``) a non-physical inertia.
        """
        from .transform import with_parameters

        return with_parameters(self, pi, check_inertia)

    def ancestors(self, i: int) -> tuple:
        """Bodies from the root down to body ``i`` (inclusive)."""
        chain = []
        while i >= 0:
            chain.append(int(i))
            i = self.parent[i]
        return tuple(reversed(chain))

    @property
    def constants(self) -> "Constants":
        """The numbers the algorithms read (`Constants`), derived once and kept."""
        c = self._constants
        if c is None:
            c = Constants.of(self)
            object.__setattr__(self, "_constants", c)
        return c

    @property
    def digest(self) -> str:
        """SHA-256 of the model's content (its constructor fields), hex: equal content, equal digest."""
        d = self._digest
        if d is None:
            d = _content_digest(self._fields())
            object.__setattr__(self, "_digest", d)
        return d

    def _fields(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle the constructor fields only (derived data does not travel) and the digest.

        Unpickling returns the process's model of that content when there is
        one (the first model of that content pickled or unpickled in the
        process, see `_restore`), so the copies that arrive with every task on
        a worker are one object, with one set of kernels.  Models are
        immutable: an equal model stands for another.  The digest is computed
        anew from the fields on unpickling, never taken from the pickle: a
        pickle cannot pass itself off as another model.  (A pickle is code,
        like any pickle: load model pickles only from sources you trust.)
        """
        _register(self)
        return _restore, (type(self), self.digest, self._fields())

    def __dask_tokenize__(self) -> tuple[str, str]:     # dask names tasks by content: the digest is enough
        return "rne.Model", self.digest

    def __repr__(self) -> str:
        kinds = "".join("P" if p else "R" for p in self.prismatic)
        return f"Model(name={self.name!r}, n={self.n}, joints={kinds!r}, gravity={self.gravity.tolist()})"


#: One model object per content in this process (digest -> model, weak), and the last
#: models unpickled, kept alive: a worker that receives the model with every task of a
#: computation, and computation after computation, builds its kernels once.
_MODELS: weakref.WeakValueDictionary[str, Model] = weakref.WeakValueDictionary()
_RECENT: collections.deque[Model] = collections.deque(maxlen=8)
_REGISTRY = threading.Lock()


def _register(model: Model) -> Model:
    """The process's model of ``model``'s content: ``model`` itself unless an equal one came first."""
    with _REGISTRY:
        return _MODELS.setdefault(model.digest, model)


def _content_digest(fields: Mapping[str, Any]) -> str:
    h = hashlib.sha256()
    _feed(h, fields)
    return h.hexdigest()


def _restore(cls: type[Model], digest: str, fields: dict[str, Any]) -> Model:
    """Unpickle a model: the process's model of this content, else one built (and checked) from the fields.

    ``digest`` (the one the pickle carries) is not trusted: the content's
    digest is computed from ``fields``.
    """
    digest = _content_digest(fields)
    with _REGISTRY:
        model = _MODELS.get(digest)
    if model is None:
        model = cls(**fields)
        object.__setattr__(model, "_digest", digest)
        model = _register(model)
    _RECENT.append(model)
    return model


def _feed(h: Any, x: Any) -> None:
    """Hash a tree of dicts, sequences, arrays and scalars by value (not by object identity)."""
    if isinstance(x, np.ndarray):
        h.update(f"array {x.dtype.str} {x.shape}:".encode())
        h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, dict):
        h.update(f"dict {len(x)}:".encode())
        for k, v in x.items():
            _feed(h, k)
            _feed(h, v)
    elif isinstance(x, (tuple, list)):
        h.update(f"seq {len(x)}:".encode())
        for v in x:
            _feed(h, v)
    else:
        h.update(f"{type(x).__name__} {x!r};".encode())


#: Entries of a placement, centre of mass or inertia this small relative to
#: the largest entry of the same vector or matrix are rounding noise of the
#: DH or URDF conversion (``cos(pi/2) = 6e-17``) and are set to zero.
SNAP = 1e-15


def _snap(a: Any) -> Any:
    """``a`` as nested tuples of Python floats, conversion noise set to zero."""
    a = np.array(a, dtype=float)
    scale = np.max(np.abs(a)) if a.size else 0.0
    a[np.abs(a) <= SNAP * scale] = 0.0
    return tuple(map(tuple, a.tolist())) if a.ndim == 2 else Vec(*a.tolist()) if a.shape == (3,) else tuple(a.tolist())


@dataclass(frozen=True, eq=False)
class Constants:
    """The numbers the algorithms read, per body, as scalars of one number type.

    Derived once from a `Model` (`Model.constants`: Python floats with
    conversion noise set to zero), or built from symbols by `rne.symbolic`;
    `replace` swaps the inertial and joint parameters (the regressor runs the
    algorithms with them as linear forms).  Rotations are 3x3 row tuples,
    vectors `rne._vec.Vec`.

    Attributes
    ----------
    parent : tuple of int
        ``-1`` for the base.
    revolute : tuple of bool
    R, p : tuple
        Placement of joint frame {i} in its parent's at ``q_i = 0``.
    frame : tuple of (R, p)
        The user's link frame in joint frame {i}.
    mass : tuple
        [kg]
    h : tuple of Vec
        First moments ``m c`` in the joint frames [kg m].
    Io : tuple
        Rotational inertias about the joint-frame origins [kg m^2].
    com, Ic : tuple
        Centres of mass [m] and rotational inertias about them [kg m^2] (None
        after `replace` with other inertial parameters).
    armature : tuple
        Joint-side (reflected) armature ``gear_ratio**2 * armature``.
    viscous : tuple
    coulomb : tuple of (cp, cn)
        Coulomb magnitudes for ``qd > 0`` and ``qd < 0``.
    gravity : Vec
        Gravity in the base frame [m/s^2].
    """

    parent: tuple[int, ...]
    revolute: tuple[bool, ...]
    R: tuple[Any, ...]
    p: tuple[Any, ...]
    frame: tuple[Any, ...]
    mass: tuple[Any, ...]
    h: tuple[Vec, ...]
    Io: tuple[Any, ...]
    com: tuple[Any, ...] | None
    Ic: tuple[Any, ...] | None
    armature: tuple[Any, ...]
    viscous: tuple[Any, ...]
    coulomb: tuple[tuple[Any, Any], ...]
    gravity: Vec

    @classmethod
    def build(cls, parent: Sequence[int], revolute: Sequence[bool], R: Any, p: Any, frame: Any, mass: Any, com: Any,
              inertia: Any, armature: Any, viscous: Any, coulomb: Any, gravity: Any) -> Constants:
        """From centres of mass and inertias about them (scalars of any number type).

        ``h = m c`` and ``Io = I + m (c.c E - c c^T)`` (Craig eq. 6.25).
        """
        h, Io = [], []
        for m, c, I in zip(mass, com, inertia):
            c = Vec(*c)
            cc = c.dot(c)
            h.append(c.scale(m))
            Io.append(tuple(tuple(add(I[a][b], mul(m, sub(cc if a == b else 0.0, mul(c[a], c[b]))))
                                  for b in range(3)) for a in range(3)))
        return cls(tuple(parent), tuple(revolute), tuple(R), tuple(Vec(*x) for x in p), tuple(frame),
                   tuple(mass), tuple(h), tuple(Io), tuple(Vec(*x) for x in com), tuple(inertia),
                   tuple(armature), tuple(viscous),
                   tuple(tuple(x) for x in coulomb), Vec(*gravity))

    @classmethod
    def of(cls, model: Model) -> Constants:
        """A model's constants as Python floats (see `SNAP`)."""
        c = cls.build(
            [int(x) for x in model.parent], [not x for x in model.prismatic],
            [_snap(P[:3, :3]) for P in model.placement], [_snap(P[:3, 3]) for P in model.placement],
            [(_snap(F[:3, :3]), _snap(F[:3, 3])) for F in model.frame],
            model.mass.tolist(), [_snap(x) for x in model.com], [_snap(x) for x in model.inertia],
            model.armature_inertia.tolist(), model.viscous.tolist(), model.coulomb.tolist(), model.gravity.tolist())
        return dataclasses.replace(c, h=tuple(_snap(x) for x in c.h), Io=tuple(_snap(x) for x in c.Io))

    def replace(self, **changes: Any) -> Constants:
        return dataclasses.replace(self, **changes)

    @property
    def n(self) -> int:
        return len(self.parent)

    @cached_property
    def axis(self) -> tuple[Vec, ...]:
        """Joint axis ``z_i`` in the parent frame (the third column of ``R``)."""
        return tuple(Vec(R[0][2], R[1][2], R[2][2]) for R in self.R)

    @cached_property
    def identity(self) -> tuple[bool, ...]:
        """Placements without rotation."""
        return tuple(R == IDENTITY for R in self.R)

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        return tuple(tuple(j for j in range(self.n) if self.parent[j] == i) for i in range(self.n))

    @cached_property
    def has_friction(self) -> bool:
        return any(not (is_plain(x) and x == 0) for x in (*self.viscous, *(c for pair in self.coulomb for c in pair)))

    @cached_property
    def has_coulomb(self) -> bool:
        return any(not (is_plain(c) and c == 0) for pair in self.coulomb for c in pair)

    @cached_property
    def has_armature(self) -> bool:
        return any(not (is_plain(x) and x == 0) for x in self.armature)
