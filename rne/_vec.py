"""3-vector algebra on batches laid out as components: ``(3, N)`` arrays.

Component arithmetic on rows beats ``np.cross``/``einsum`` on tiny trailing axes
(DESIGN.md, "Speed").  A joint's rotation ``R = R0 Rz(q)`` is applied as the
constant ``R0`` (one small matrix product) and the joint's ``(cos q, sin q)``.
"""

from __future__ import annotations

import numpy as np


def cross(a, b):
    """``a x b`` for ``(3, N)`` (or ``(3, 1)``) arrays."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def dot(a, b):
    """``a . b`` -> ``(N,)``."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class JointRotation:
    """The rotation ``R = R0 Rz(q)`` of one joint for a batch of angles.

    Parameters
    ----------
    R0 : ndarray, shape (3, 3)
        Constant placement rotation.
    cs : (ndarray, ndarray) or None
        ``(cos q, sin q)`` of a revolute joint, each ``(N,)``; None for a
        prismatic joint (``Rz`` is the identity).
    identity : bool
        ``R0`` is the identity (skip its product).
    """

    __slots__ = ("R0", "cs", "identity")

    def __init__(self, R0, cs, identity):
        self.R0, self.cs, self.identity = R0, cs, identity

    def apply(self, v):
        """``R v``: child-frame components to parent-frame components."""
        if self.cs is not None:
            c, s = self.cs
            out = np.empty((3, c.shape[0]), c.dtype)
            out[0], out[1], out[2] = c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]
            v = out
        return v if self.identity else self.R0 @ v

    def apply_t(self, v):
        """``R^T v``: parent-frame components to child-frame components."""
        if not self.identity:
            v = self.R0.T @ v
        if self.cs is not None:
            c, s = self.cs
            out = np.empty((3, c.shape[0]), c.dtype)
            out[0], out[1], out[2] = c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]
            v = out
        return v

    def congruence(self, S):
        """``R S R^T`` for a batch of 3x3 matrices ``S`` of shape ``(3, 3, N)``."""
        RS = np.stack([self.apply(S[:, j]) for j in range(3)], axis=1)
        return np.stack([self.apply(RS[j]) for j in range(3)], axis=0)
