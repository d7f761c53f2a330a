"""`Link`, one row of a DH table, and the one conversion of DH rows into joint frames.

`dh_bodies` reads a chain of `Link` rows and returns its bodies in the
model's normal form (see `rne.model`): the joint frames, the link frames in
them, and the link data moved from the link frames into the joint frames.  It
runs over any number type: Python floats and NumPy arrays for
`Model.from_mdh` / `Model.from_dh` (`FLOAT_LINKS`), sympy expressions for
`rne.symbolic`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray, Real
from .._vec import IDENTITY, ZERO, Vec, compose, rot_x, rot_z
from ..numbers import FLOATS, Numbers
from .validation import _real, _vector

__all__ = ["Link", "dh_frames", "dh_bodies", "DHBody", "LinkReader", "FLOAT_LINKS"]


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


_JOINTS = {"R": False, "P": True}


class DHBody(NamedTuple):
    """One body of a chain of DH rows, in the model's normal form, as `dh_bodies` returns it.

    Attributes
    ----------
    prismatic : bool
    placement : (R, p)
        Pose of joint frame {i} in the previous joint frame at zero joint
        variable (rotation as row tuples, origin a `rne._vec.Vec`).
    frame : (R, p)
        Pose of the link frame {i} in joint frame {i}.
    mass
        [kg]
    com
        Centre of mass in joint frame {i} [m].
    inertia
        Rotational inertia about the centre of mass, joint-frame axes [kg m^2].
    armature, gear_ratio, viscous
        As `Link` holds them (the armature motor-side).
    coulomb : pair
        Magnitudes for ``qd > 0`` and ``qd < 0``.
    qlim
        As the reader gives it (None where it reads no limits).
    name : str
        The link's name, ``link<i>`` by default.
    """

    prismatic: bool
    placement: Any
    frame: Any
    mass: Any
    com: Any
    inertia: Any
    armature: Any
    gear_ratio: Any
    viscous: Any
    coulomb: Any
    qlim: Any
    name: str


class LinkReader(Protocol):
    """How `dh_bodies` reads a `Link`'s fields in one number type and moves its data into the joint frame.

    Every method that reads a field takes the field's name for its errors
    (``"link 2: mass"``) and raises TypeError or ValueError for a value it
    cannot take.
    """

    #: The number type's cos and sin, for `dh_frames`.
    num: Numbers

    def scalar(self, name: str, value: Any) -> Any:
        """A DH parameter, mass, armature, gear ratio or viscous coefficient."""

    def vector(self, name: str, value: Any) -> Any:
        """The centre of mass, shape (3,)."""

    def inertia(self, name: str, value: Any) -> Any:
        """The rotational inertia, 3x3 (None: zero)."""

    def coulomb(self, name: str, value: Any) -> Any:
        """The Coulomb magnitudes: a number or a pair (qd > 0, qd < 0) -> a pair."""

    def qlim(self, name: str, value: Any) -> Any:
        """The joint limits (None: unknown)."""

    def to_joint_frame(self, frame: Any, com: Any, inertia: Any) -> tuple[Any, Any]:
        """``com`` and ``inertia``, given in a link frame at pose ``frame = (R, p)``, in the joint frame.

        ``(R com + p, R inertia R^T)``.
        """


class _FloatLinks:
    """`LinkReader` of checked Python floats and float arrays (`Model.from_mdh`, `Model.from_dh`)."""

    num: Numbers = FLOATS

    def scalar(self, name: str, value: Any) -> float:
        return _real(name, value)

    def vector(self, name: str, value: Any) -> FloatArray:
        return _vector(name, value, (3,))

    def inertia(self, name: str, value: Any) -> FloatArray:
        return np.zeros((3, 3)) if value is None else _vector(name, value, (3, 3))

    def coulomb(self, name: str, value: Any) -> FloatArray:
        coulomb = np.asarray(value, dtype=float)
        if coulomb.shape not in ((), (1,), (2,)):
            raise ValueError(f"{name} must be a number or a pair (qd > 0, qd < 0)")
        return np.abs(np.broadcast_to(coulomb, (2,)))

    def qlim(self, name: str, value: Any) -> Any:
        return (-np.inf, np.inf) if value is None else _vector(name, value, (2,))

    def to_joint_frame(self, frame: Any, com: Any, inertia: Any) -> tuple[FloatArray, FloatArray]:
        R = np.array(frame[0])
        return R @ com + np.array(frame[1]), R @ inertia @ R.T


#: The float reader: what `Model.from_mdh` and `Model.from_dh` build from.
FLOAT_LINKS: LinkReader = _FloatLinks()


def dh_bodies(links: Link | Sequence[Link], modified: bool, read: LinkReader) -> list[DHBody]:
    """The bodies of a serial chain of DH rows: the one conversion of `Link` rows, over any number type.

    Parameters
    ----------
    links : Link or sequence of Link
        The rows, base first.
    modified : bool
        Craig's modified DH or standard DH (see `dh_frames`).
    read : LinkReader
        Reads the fields in one number type (`FLOAT_LINKS`, or sympy's in
        `rne.symbolic`) and moves the link data into the joint frames.

    Returns
    -------
    list of DHBody
        One per row; the link's data, given in its link frame, are moved into
        its joint frame.

    Raises
    ------
    TypeError, ValueError
        Not a sequence of `Link`, an empty one, a joint other than ``'R'`` or
        ``'P'``, or a field the reader refuses (the message names the link).
    """
    if isinstance(links, Link):
        links = [links]
    try:
        links = list(links)
    except TypeError:
        raise TypeError(f"links must be a sequence of rne.Link, got {type(links).__name__}") from None
    if not links:
        raise ValueError("links must hold at least one Link (got an empty list)")
    rows, data = [], []
    for i, link in enumerate(links, start=1):
        if not isinstance(link, Link):
            raise TypeError(f"links[{i - 1}] must be an rne.Link, got {type(link).__name__}")
        kind = str(link.joint).upper()
        if kind not in _JOINTS:
            raise ValueError(f"link {i}: joint must be 'R' (revolute) or 'P' (prismatic), got {link.joint!r}")
        rows.append(tuple(read.scalar(f"link {i}: {k}", getattr(link, k)) for k in ("a", "alpha", "d", "theta")))
        data.append(dict(
            mass=read.scalar(f"link {i}: mass", link.mass),
            com=read.vector(f"link {i}: com", link.com),
            inertia=read.inertia(f"link {i}: inertia", link.inertia),
            coulomb=read.coulomb(f"link {i}: coulomb", link.coulomb),
            qlim=read.qlim(f"link {i}: qlim", link.qlim),
            prismatic=_JOINTS[kind],
            **{k: read.scalar(f"link {i}: {k}", getattr(link, k)) for k in ("armature", "gear_ratio", "viscous")},
            name=link.name or f"link{i}"))
    bodies = []
    for d, (placement, frame) in zip(data, dh_frames(rows, modified, read.num)):
        d["com"], d["inertia"] = read.to_joint_frame(frame, d["com"], d["inertia"])
        bodies.append(DHBody(placement=placement, frame=frame, **d))
    return bodies
