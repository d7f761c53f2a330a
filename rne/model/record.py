"""`Model`: the one model form every algorithm works on, its builders and its queries.

The form itself (joint frames, link frames, numbering) is described in
`rne.model`; the constructor's checks are in `rne.model.validation`, the
conversion of DH rows in `rne.model.links`, the numbers the algorithms read
in `rne.model.constants`, and pickling by content in `rne.model.identity`.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._typing import LinkRef
from .constants import Constants
from .identity import _content_digest, _register, _restore
from .links import FLOAT_LINKS, Link, _pose, dh_bodies
from .validation import normalize

__all__ = ["Model"]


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
        normalize(self)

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
        bodies = dh_bodies(links, modified, FLOAT_LINKS)
        return cls(
            parent=np.arange(len(bodies)) - 1,
            placement=np.array([_pose(*b.placement) for b in bodies]),
            frame=np.array([_pose(*b.frame) for b in bodies]),
            gravity=gravity,
            link_names=[b.name for b in bodies],
            name=name,
            check_inertia=check_inertia,
            **{k: [getattr(b, k) for b in bodies] for k in (
                "prismatic", "mass", "com", "inertia", "armature", "gear_ratio", "viscous", "coulomb", "qlim")},
        )

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str], **kwargs: Any) -> Model:
        """Build a fixed-base model from a URDF file (needs the ``robots`` extra).

        Pinocchio parses the file; fixed joints are merged.  Keywords
        ``gravity``, ``name``, ``check_inertia``, ``warn``: see `rne.urdf.from_urdf`.
        """
        from ..urdf import from_urdf

        return from_urdf(path, **kwargs)

    @classmethod
    def from_pinocchio(cls, pin_model: Any, **kwargs: Any) -> Model:
        """Build a model from a fixed-base ``pinocchio.Model`` (needs the ``robots`` extra).

        See `rne.urdf.from_pinocchio` for the conversion and the keywords.
        """
        from ..urdf import from_pinocchio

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
        from ..reduce import reduced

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
        from ..transform import with_payload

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
        from ..transform import mounted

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
        from ..transform import with_parameters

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
