"""The Puma 560 as tabulated in Corke's Robotics Toolbox (``mdl_puma560``: standard DH, Armstrong's
kinematics, Corke's dynamic parameters with motor inertia, gearing and friction)."""

from __future__ import annotations

from typing import Callable, Protocol, cast

import numpy as np
from numpy.typing import NDArray

from ..model import Link, Model

__all__ = ["puma560", "QN", "QZ"]

#: Nominal pose (0, 45, -180, 0, 45, 0) deg [rad].
QN = np.radians([0.0, 45.0, -180.0, 0.0, 45.0, 0.0])
#: Zero pose [rad].
QZ = np.zeros(6)

#    d        a       alpha    mass  com                        Ixx      Iyy      Izz      Jm      G         B        Tc+      Tc-       qlim (deg)
_ROWS = [
    (0.67183, 0.0,    np.pi / 2, 0.0,  (0, 0, 0),               0.0,     0.35,    0.0,     200e-6, -62.6111, 1.48e-3,  0.395,   -0.435,   (-160, 160)),
    (0.0,     0.4318, 0.0,       17.4, (-0.3638, 0.006, 0.2275), 0.13,    0.524,   0.539,   200e-6, 107.815,  0.817e-3, 0.126,   -0.071,   (-45, 225)),
    (0.15005, 0.0203, -np.pi / 2, 4.8, (-0.0203, -0.0141, 0.070), 0.066,  0.086,   0.0125,  200e-6, -53.7063, 1.38e-3,  0.132,   -0.105,   (-225, 45)),
    (0.4318,  0.0,    np.pi / 2, 0.82, (0, 0.019, 0),           1.8e-3,  1.3e-3,  1.8e-3,  33e-6,  76.0364,  71.2e-6,  11.2e-3, -16.9e-3, (-110, 170)),
    (0.0,     0.0,    -np.pi / 2, 0.34, (0, 0, 0),              0.3e-3,  0.4e-3,  0.3e-3,  33e-6,  71.923,   82.6e-6,  9.26e-3, -14.5e-3, (-100, 100)),
    (0.0,     0.0,    0.0,       0.09, (0, 0, 0.032),           0.15e-3, 0.15e-3, 0.04e-3, 33e-6,  76.686,   36.7e-6,  3.96e-3, -10.5e-3, (-266, 266)),
]


class Puma560(Protocol):
    """The type of `puma560`: the function, with Corke's poses ``qn`` and ``qz`` as attributes."""

    qn: NDArray[np.float64]
    qz: NDArray[np.float64]

    def __call__(self, friction: bool = True) -> Model: ...


def _with_poses(fn: Callable[[bool], Model]) -> Puma560:
    """``fn`` with the nominal pose ``qn`` and the zero pose ``qz`` as attributes."""
    fn.qn, fn.qz = QN, QZ  # type: ignore[attr-defined]
    return cast(Puma560, fn)


@_with_poses
def puma560(friction: bool = True) -> Model:
    """The Puma 560 with Corke's dynamic parameters.

    Motor-side armature ``Jm``, viscous ``B`` and Coulomb ``Tc`` are referred to
    the joint through the gear ratio ``G``: armature ``Jm G^2``, viscous ``B G^2``,
    Coulomb ``|G| Tc+`` for ``qd > 0`` and ``|G| |Tc-|`` for ``qd < 0``.

    Link 1's tabulated inertia ``(0, 0.35, 0)`` (a lumped inertia about the joint
    axis, with zero mass) violates the triangle inequality, so this model is
    built with ``check_inertia=False``.

    Parameters
    ----------
    friction : bool
        Include the viscous and Coulomb friction (default), or none.

    Notes
    -----
    The named poses are attributes: ``puma560.qn`` (nominal) and ``puma560.qz``
    (zero), in rad.
    """
    links = []
    for i, (d, a, alpha, m, r, Ixx, Iyy, Izz, Jm, G, B, tcp, tcn, lim) in enumerate(_ROWS, start=1):
        k = 1.0 if friction else 0.0
        links.append(Link(
            d=d, a=a, alpha=alpha, mass=m, com=r, inertia=np.diag([Ixx, Iyy, Izz]),
            armature=Jm, gear_ratio=G,
            viscous=k * B * G**2, coulomb=(k * abs(G) * tcp, k * abs(G) * abs(tcn)),
            qlim=np.radians(lim), name=f"link{i}",
        ))
    return Model.from_dh(links, gravity=(0.0, 0.0, -9.81), name="puma560", check_inertia=False)
