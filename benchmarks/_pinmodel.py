"""A small pinocchio -> rne.Model converter for the benchmarks and tests.

Only what the benchmarks need: a tree of 1-DOF revolute or prismatic joints
(RX/RY/RZ, PX/PY/PZ, revolute/prismatic unaligned).  A joint whose axis is not z
gets a constant rotation ``A`` (``A z = axis``) folded into its placement; its
body's centre of mass and inertia, and its children's placements, are
re-expressed in the rotated frame.  Rotation entries within 1e-9 of 0 or +-1
(URDF ``rpy`` values such as 1.570796325) are snapped to exact signed
permutations, so that both rne paths see the same clean model.
"""

from __future__ import annotations

import os
import sys

import numpy as np

import rne

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def ur5_urdf():
    """Path of example-robot-data's UR5 URDF in this environment."""
    rel = "share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    roots = [os.path.join(p, "cmeel.prefix") for p in sys.path] + [sys.prefix]
    roots += [p[: p.index("cmeel.prefix") + len("cmeel.prefix")] for p in sys.path if "cmeel.prefix" in p]
    for root in roots:
        path = os.path.join(root, rel)
        if os.path.exists(path):
            return path
    raise FileNotFoundError(rel)


def _axis_rotation(a):
    """A rotation whose third column is the unit vector ``a`` (exact for +-x, +-y, +-z)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    exact = {(0, 0, 1): np.eye(3), (0, 0, -1): np.diag([1.0, -1.0, -1.0]),
             (0, 1, 0): np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
             (0, -1, 0): np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
             (1, 0, 0): np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
             (-1, 0, 0): np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]])}
    key = tuple(int(round(x)) for x in a)
    if np.allclose(a, key, atol=1e-12) and key in exact:
        return exact[key]
    x = np.cross([0.0, 1.0, 0.0] if abs(a[1]) < 0.9 else [1.0, 0.0, 0.0], a)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(a, x), a])


def _clean(R):
    S = np.where(np.abs(R) < 1e-9, 0.0, np.where(np.abs(np.abs(R) - 1) < 1e-9, np.sign(R), R))
    return S if np.allclose(S @ S.T, np.eye(3), atol=0) and np.sum(np.abs(S)) == 3 else R


def from_pinocchio(pm, name=None):
    """An `rne.Model` with the dynamics of the pinocchio model ``pm``."""
    parent, prismatic, placement, frame, mass, com, inertia, names = [], [], [], [], [], [], [], []
    A = {0: np.eye(3)}
    for j in range(1, pm.njoints):
        joint = pm.joints[j]
        kind = joint.shortname()
        if kind.startswith("JointModelR") or kind.startswith("JointModelP"):
            tail = kind[len("JointModelR"):]
            if tail in _AXES:
                axis = _AXES[tail]
            elif "Unaligned" in kind:
                axis = joint.extract().axis
            else:
                raise ValueError(f"joint {pm.names[j]}: {kind} is not supported")
        else:
            raise ValueError(f"joint {pm.names[j]}: {kind} is not supported")
        Aj = _axis_rotation(axis)
        A[j] = Aj
        lam = pm.parents[j]
        M = pm.jointPlacements[j]
        T = np.eye(4)
        T[:3, :3] = A[lam].T @ _clean(M.rotation) @ Aj
        T[:3, 3] = A[lam].T @ M.translation
        F = np.eye(4)
        F[:3, :3] = Aj.T
        Y = pm.inertias[j]
        parent.append(lam - 1)
        prismatic.append(kind.startswith("JointModelP"))
        placement.append(T)
        frame.append(F)
        mass.append(Y.mass)
        com.append(Aj.T @ Y.lever)
        inertia.append(Aj.T @ Y.inertia @ Aj)
        names.append(pm.names[j])
    return rne.Model(
        parent=np.array(parent), prismatic=prismatic, placement=np.array(placement), frame=np.array(frame),
        mass=mass, com=np.array(com), inertia=np.array(inertia), armature=np.array(pm.armature),
        gravity=np.array(pm.gravity.linear), joint_names=names, name=name or pm.name,
    )


def ur5():
    """(rne model, pinocchio model) of example-robot-data's UR5."""
    import pinocchio as pin

    pm = pin.buildModelFromUrdf(ur5_urdf())
    return from_pinocchio(pm, name="ur5"), pm


def to_pinocchio(model):
    """A pinocchio model with the rigid-body dynamics of an `rne.Model` (no friction).

    Every rne joint moves about/along its local z: RZ/PZ joints placed at
    ``model.placement``; armature copied (pinocchio adds it to crba/aba).
    """
    import pinocchio as pin

    pm = pin.Model()
    pm.name = model.name or "rne"
    for i in range(model.n):
        jm = pin.JointModelPZ() if model.prismatic[i] else pin.JointModelRZ()
        T = model.placement[i]
        jid = pm.addJoint(int(model.parent[i]) + 1, jm, pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()), model.joint_names[i])
        pm.appendBodyToJoint(jid, pin.Inertia(float(model.mass[i]), model.com[i].copy(), model.inertia[i].copy()),
                             pin.SE3.Identity())
    pm.armature = np.array(model.armature_inertia, dtype=float)
    pm.gravity = pin.Motion(np.array(model.gravity, dtype=float), np.zeros(3))
    return pm
