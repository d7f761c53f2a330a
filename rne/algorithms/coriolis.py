"""The Coriolis and centrifugal matrix ``C(q, qd)`` from the body Jacobians."""

from __future__ import annotations

from .._vec import add, congruence, mat_vec
from .kinematics import frame_velocities, point_jacobian

__all__ = ["coriolis"]


def coriolis(c, frames, qd):
    """Spong's form ``C = sum_k m_k Jv_k^T dJv_k + Jw_k^T (I_k dJw_k + [w_k]x I_k Jw_k)``.

    ``Jv_k, Jw_k`` are the Jacobians of body ``k``'s centre of mass and angular
    velocity, ``I_k`` its inertia about the centre of mass in base axes.  Then
    ``C qd`` is the velocity term of Newton-Euler and ``dM/dt - 2 C`` is
    skew-symmetric (Craig ex. 6.17).  Cost grows as ``n^3``.

    Parameters
    ----------
    c : rne.model.Constants
    frames : from `rne.algorithms.kinematics.world_frames`
    qd : sequence of n scalars

    Returns
    -------
    list of n lists of n scalars
    """
    n = c.n
    w, od = frame_velocities(c, frames, qd)
    C = [[0.0] * n for _ in range(n)]
    for k, (R, o) in enumerate(frames):
        pc = o + mat_vec(R, c.com[k])
        vc = od[k] + w[k].cross(pc - o)
        cols, dcols = point_jacobian(c, frames, k, pc, (w, od, vc))
        Iw = congruence(R, c.Ic[k])                          # R I_C R^T
        has_inertia = any(x != 0 for row in c.Ic[k] for x in row)
        for i in range(n):
            if cols[i] is None:
                continue
            for j in range(n):
                if cols[j] is None:
                    continue
                x = cols[i][0].scale(c.mass[k]).dot(dcols[j][0])
                if has_inertia:
                    IJ = mat_vec(Iw, cols[j][1])
                    x = add(x, cols[i][1].dot(mat_vec(Iw, dcols[j][1]) + w[k].cross(IJ)))
                C[i][j] = add(C[i][j], x)
    return C

