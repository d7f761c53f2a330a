"""Kinetic and potential energy (Craig sec. 6.8, eqs. 6.69 and 6.74)."""

from __future__ import annotations

from .._vec import add, div, lin, mat_vec
from .crba import mass_matrix

__all__ = ["energy"]


def energy(c, X, frames, qd, g):
    """``(qd^T M qd / 2, -sum_k m_k g . P_Ck)`` [J], armature included.

    Parameters
    ----------
    c : rne.model.Constants
    X : list of Joint
    frames : from `rne.algorithms.kinematics.world_frames`
    qd : sequence of n scalars
    g : Vec
        Gravity in the base frame [m/s^2]; the potential is zero at the base origin.
    """
    M = mass_matrix(c, X)
    kinetic = div(lin(qd, [lin(row, qd) for row in M]), 2)
    potential = 0.0
    for i, (R, o) in enumerate(frames):
        mc = o.scale(c.mass[i]) + mat_vec(R, c.h[i])        # m (P_i + R P_C) = m times the COM
        potential = add(potential, -g.dot(mc))
    return kinetic, potential
