"""Pinocchio reference values for rne models built from the same URDF.

Helpers for the tests: map rne's one-angle-per-joint configuration to
Pinocchio's (continuous joints use ``(cos q, sin q)``), and evaluate Pinocchio's
algorithms with rne's conventions (full symmetric ``M``, friction added).
"""

import numpy as np
import pinocchio as pin

from rne.urdf import to_pinocchio  # noqa: F401  (re-exported for the tests)


def rel(a, b):
    """Worst absolute error relative to the largest reference entry."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.all(np.isfinite(a))
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def pin_q(pm, q):
    """rne joint angles ``(n,)`` -> Pinocchio configuration ``(nq,)``."""
    out = []
    for j in range(1, pm.njoints):
        if pm.joints[j].nq == 2:
            out += [np.cos(q[j - 1]), np.sin(q[j - 1])]
        else:
            out.append(q[j - 1])
    return np.array(out)


def frame_id(pm, name):
    """Id of the non-JOINT Pinocchio frame called ``name``."""
    return next(k for k, f in enumerate(pm.frames) if f.name == name and f.type != pin.FrameType.JOINT)


def mass_matrix(pm, q):
    M = pin.crba(pm, pm.createData(), q).copy()
    return np.triu(M) + np.triu(M, 1).T


def friction(pm, qd):
    return pm.damping * qd + pm.friction * np.sign(qd)


def reference(pm, q, qd, qdd, tau):
    """Pinocchio's values, in rne's conventions, at one state (rne angles)."""
    d = pm.createData()
    pq = pin_q(pm, q)
    F = friction(pm, qd)
    out = {
        "rnea": pin.rnea(pm, d, pq, qd, qdd).copy() + F,
        "M": mass_matrix(pm, pq),
        "g": pin.computeGeneralizedGravity(pm, d, pq).copy(),
        "bias": pin.nonLinearEffects(pm, d, pq, qd).copy() + F,
        "fd": pin.aba(pm, d, pq, qd, tau - F).copy(),
        "kinetic": pin.computeKineticEnergy(pm, d, pq, qd),
        "potential": pin.computePotentialEnergy(pm, d, pq),
    }
    pin.framesForwardKinematics(pm, d, pq)
    pin.computeJointJacobians(pm, d, pq)
    out["oMi"] = [d.oMi[j].homogeneous.copy() for j in range(1, pm.njoints)]
    out["J"] = [pin.getJointJacobian(pm, d, j, pin.LOCAL_WORLD_ALIGNED).copy() for j in range(1, pm.njoints)]
    out["J_local"] = [pin.getJointJacobian(pm, d, j, pin.LOCAL).copy() for j in range(1, pm.njoints)]
    out["data"] = d  # for frame placements and frame Jacobians
    return out


def frame_jacobian(pm, d, fid):
    """Jacobian of frame ``fid`` after `reference` (rows v, w in base axes)."""
    return pin.getFrameJacobian(pm, d, fid, pin.LOCAL_WORLD_ALIGNED).copy()

