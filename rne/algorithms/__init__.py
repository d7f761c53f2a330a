"""The algorithms, each written once over the number protocol (`rne.numbers`).

One file per algorithm, named as in the books:

* `kinematics` -- joint transforms, forward kinematics, frame velocities, Jacobians
  (the kinds ``fkine`` and ``jacobian``, whose options are the frame);
* `rnea` -- Craig's recursive Newton-Euler (eqs. 6.45-6.53), friction, armature;
* `crba` -- the composite rigid body algorithm for ``M(q)``;
* `ltdl` -- Featherstone's sparse ``L^T D L`` factorization of ``M`` and its solve;
* `coriolis`, `energy`.

They read a model's `rne.model.Constants` and take their variables as
sequences of scalars, one per joint: Python floats, NumPy rows, traced symbols
(`rne.codegen`), sympy expressions (`rne.symbolic`).  `KINDS` composes them
into the computations the public functions offer, with one signature, so that
the reference path (NumPy rows) and the code generator run the very same
lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .._vec import add, sub
from .crba import mass_matrix
from .kinematics import frame_jacobian, frame_pose, joint_transforms
from .ltdl import solve
from .rnea import newton_euler, passive

__all__ = ["Kind", "KINDS", "INPUTS", "inverse_dynamics", "bias", "gravity_load", "inertia_matrix", "forward_dynamics"]


def inverse_dynamics(c, num, g, q, qd, qdd, eps=None):
    """``tau = M qdd + C qd + g + F(qd)``, armature included (Craig eq. 6.59)."""
    tau = newton_euler(c, joint_transforms(c, q, num), qd, qdd, g)
    return [add(x, y) for x, y in zip(tau, passive(c, qd, qdd, num))]


def bias(c, num, g, q, qd, eps=None):
    """``h = C qd + g + F(qd)``: `inverse_dynamics` at ``qdd = 0``."""
    return inverse_dynamics(c, num, g, q, qd, None)


def gravity_load(c, num, g, q, eps=None):
    """``g(q)``: the torques that hold the arm still (no friction)."""
    return newton_euler(c, joint_transforms(c, q, num), None, None, g)


def inertia_matrix(c, num, g, q, eps=None):
    """``M(q)`` row-major, armature on the diagonal (``n * n`` scalars)."""
    return [x for row in mass_matrix(c, joint_transforms(c, q, num)) for x in row]


def forward_dynamics(c, num, g, q, qd, tau, eps=2.220446049250313e-16):
    """``qdd = M^-1 (tau - h)``: CRBA, then the sparse factorization (FDcrb).

    ``eps`` is the working precision's machine epsilon (the pivot tolerance).
    """
    X = joint_transforms(c, q, num)
    h = newton_euler(c, X, qd, None, g)
    h = [add(x, y) for x, y in zip(h, passive(c, qd, None, num))]
    return solve(c, mass_matrix(c, X), [sub(u, x) for u, x in zip(tau, h)], num, eps)


#: The arrays a kind may take: name -> (prefix of its scalars in generated
#: code, number of scalars for an ``n``-joint model).
INPUTS = {
    "q": ("q", lambda n: n),
    "qd": ("v", lambda n: n),
    "qdd": ("a", lambda n: n),
    "tau": ("u", lambda n: n),
}


@dataclass(frozen=True)
class Kind:
    """One computation on joint arrays.

    Attributes
    ----------
    name : str
    inputs : tuple of str
        The arrays it takes (keys of `INPUTS`), each ``(..., size)``.
    shape : callable
        ``shape(n)``: the shape of one state's result, e.g. ``(n,)`` or ``(n, n)``.
    gravity : bool
        It depends on gravity.
    fn : callable
        ``fn(constants, numbers, gravity, *inputs, eps=..., **options) -> list``
        of ``prod(shape(n))`` scalars, row-major.  ``options`` are constants of
        the call a kernel is generated for (a link, a tool pose ...): hashable
        values, part of the kernel's key.
    """

    name: str
    inputs: tuple
    shape: Callable
    gravity: bool
    fn: Callable


def _joints(n):
    return (n,)


def _square(n):
    return (n, n)


def _pose(n):
    return (4, 4)


def _jacobian(n):
    return (6, n)


KINDS = {k.name: k for k in (
    Kind("rnea", ("q", "qd", "qdd"), _joints, True, inverse_dynamics),
    Kind("bias", ("q", "qd"), _joints, True, bias),
    Kind("gravity", ("q",), _joints, True, gravity_load),
    Kind("mass", ("q",), _square, False, inertia_matrix),
    Kind("fd", ("q", "qd", "tau"), _joints, True, forward_dynamics),
    Kind("fkine", ("q",), _pose, False, frame_pose),
    Kind("jacobian", ("q",), _jacobian, False, frame_jacobian),
)}
