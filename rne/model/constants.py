"""The numbers the algorithms read: `Constants`, derived once from a model or built from symbols."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .._vec import IDENTITY, Vec, add, is_plain, mul, sub

if TYPE_CHECKING:
    from .record import Model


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
