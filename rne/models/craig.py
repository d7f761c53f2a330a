"""The arms of Craig's *Introduction to Robotics*, chapter 6: the Programming Exercise's
three-link planar arm (part 6), the MATLAB exercises' planar arms (6A: steel links;
6B, 6C), and the two-link arm of section 6.7 (eq. 6.60)."""

from __future__ import annotations

import numpy as np

from .. import inertia
from ..model import Link, Model
from .._typing import Tensor3

__all__ = ["craig3", "planar2_steel", "planar3", "two_link"]


def craig3(viscous: float = 0.0) -> Model:
    """Craig's three-link planar arm of the Programming Exercise, part 6.

    Modified DH rows ``(0, 0, 0), (0, l1, 0), (0, l2, 0)`` with ``l1 = l2 = 0.5`` m;
    point masses 4.6 and 2.3 kg at the distal ends of links 1 and 2; link 3 with
    1.0 kg at the origin of {3} and ``^{C3}I3 = diag(0.05, 0.1, 0.1)`` kg m^2.
    Gravity 9.8 m/s^2 along -Y0 (the arm moves in the vertical X0-Y0 plane).

    Parameters
    ----------
    viscous : float
        Viscous friction at every joint [N m s/rad] (5.0 for test (c)).
    """
    l1 = l2 = 0.5
    links = [
        Link(a=0.0, mass=4.6, com=(l1, 0, 0), viscous=viscous, name="link1"),
        Link(a=l1, mass=2.3, com=(l2, 0, 0), viscous=viscous, name="link2"),
        Link(a=l2, mass=1.0, com=(0, 0, 0), inertia=np.diag([0.05, 0.1, 0.1]), viscous=viscous, name="link3"),
    ]
    return Model.from_mdh(links, gravity=(0.0, -9.8, 0.0), name="craig3")


def _steel_bar(length: float, width: float = 0.05, thickness: float = 0.05,
               density: float = 7806.0) -> tuple[float, Tensor3]:
    """Mass [kg] and inertia about the COM [kg m^2] of a bar along x."""
    m = density * width * thickness * length
    return m, inertia.box(m, length, width, thickness)


def planar2_steel(gravity: bool = True) -> Model:
    """Planar 2R of MATLAB Exercise 6A: solid steel links of 1.0 and 0.5 m.

    Density 7806 kg/m^3, 0.05 x 0.05 m cross-section, centre of mass mid-link.

    Parameters
    ----------
    gravity : bool
        Gravity 9.81 m/s^2 along -Y0, or none.
    """
    L = (1.0, 0.5)
    links = []
    for i, length in enumerate(L):
        m, I = _steel_bar(length)
        links.append(Link(a=0.0 if i == 0 else L[0], mass=m, com=(length / 2, 0, 0), inertia=I, name=f"link{i + 1}"))
    g = (0.0, -9.81, 0.0) if gravity else (0.0, 0.0, 0.0)
    return Model.from_mdh(links, gravity=g, name="planar2_steel")


def planar3() -> Model:
    """Planar 3R of MATLAB Exercises 6B and 6C.

    ``L = (4, 3, 2)`` m, ``m = (20, 15, 10)`` kg, ``Izz = (0.5, 0.2, 0.1)`` kg m^2
    about each centre of mass at mid-link; gravity 9.81 m/s^2 along -Y0.  Each
    link is a thin bar along its x axis (``Ixx = 0``, ``Iyy = Izz``, a physical
    tensor); only ``Izz`` acts in planar motion.
    """
    L, m, Izz = (4.0, 3.0, 2.0), (20.0, 15.0, 10.0), (0.5, 0.2, 0.1)
    links = [
        Link(a=a, mass=mi, com=(Li / 2, 0, 0), inertia=np.diag([0.0, Ii, Ii]), name=f"link{i}")
        for i, (a, Li, mi, Ii) in enumerate(zip((0.0, L[0], L[1]), L, m, Izz), start=1)
    ]
    return Model.from_mdh(links, gravity=(0.0, -9.81, 0.0), name="planar3")


def two_link(l1: float = 1.0, l2: float = 1.0, m1: float = 1.0, m2: float = 1.0, g: float = 9.81) -> Model:
    """Craig's sec. 6.7 arm: planar 2R with point masses at the distal ends.

    Gravity ``g`` along -Y0.  Its closed-form dynamics are Craig's eq. 6.60.
    """
    links = [Link(a=0.0, mass=m1, com=(l1, 0, 0)), Link(a=l1, mass=m2, com=(l2, 0, 0))]
    return Model.from_mdh(links, gravity=(0.0, -g, 0.0), name="two_link")
