"""The algorithms, each written once over the number protocol (`rne.numbers`).

One file per algorithm, named as in the books:

* `kinematics` -- joint transforms, forward kinematics, frame velocities, Jacobians
  (the kinds ``fkine`` and ``jacobian``, whose options are the frame);
* `rnea` -- Craig's recursive Newton-Euler (eqs. 6.45-6.53) with external
  wrenches, friction, armature;
* `crba` -- the composite rigid body algorithm for ``M(q)``;
* `ltdl` -- Featherstone's sparse ``L^T D L`` factorization of ``M`` and its solve;
* `derivatives` -- exact derivatives: any of them run on dual numbers;
* `regressor` -- Newton-Euler on linear forms in the parameters: the torque regressor;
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

from .._vec import ZERO, Vec, add, mat_vec, sub
from ..transform import parameter_count
from .crba import mass_matrix
from .derivatives import jacobian, solve_columns
from .kinematics import frame_jacobian, frame_pose, joint_transforms
from .ltdl import ltdl, solve
from .regressor import coefficients, linear_parameters
from .rnea import newton_euler, passive

__all__ = ["Kind", "KINDS", "INPUTS", "SHAPES", "inverse_dynamics", "bias", "gravity_load", "inertia_matrix",
           "forward_dynamics", "wrench_torques", "external", "torque_regressor", "inverse_dynamics_derivatives",
           "forward_dynamics_derivatives"]


def external(c, f_tool=None, f_ext=None, tool=None):
    """The external wrenches of a call as `newton_euler` takes them.

    Parameters
    ----------
    c : rne.model.Constants
    f_tool : sequence of 6 scalars, optional
        ``(f, n)``, base-frame axes: the wrench the end effector exerts ON the
        environment at the tool point, moment about that point (Craig's
        ``f_{N+1}, n_{N+1}``).  The arm feels ``-f_tool``.
    f_ext : sequence of 6 n scalars, optional
        Per body ``i``, entries ``6 i .. 6 i + 5``: the wrench the environment
        exerts ON body ``i``, base-frame axes, moment about the origin of the
        body's link frame (``c.frame[i]``, the frame `rne.fkine` reports).
    tool : sequence of 3 floats, optional
        The tool point in the last link's frame [m]; None is its origin.

    Returns
    -------
    list of (body, point, wrench)
    """
    out = []
    if f_ext is not None:
        out += [(i, c.frame[i][1], f_ext[6 * i:6 * i + 6]) for i in range(c.n)]
    if f_tool is not None:
        b = c.n - 1
        R, p = c.frame[b]
        point = p if tool is None else mat_vec(R, Vec(*map(float, tool))) + p
        out.append((b, point, [-x for x in f_tool]))
    return out


def inverse_dynamics(c, num, g, q, qd, qdd, f_tool=None, f_ext=None, eps=None, tool=None):
    """``tau = M qdd + C qd + g + F(qd)``, armature included (Craig eq. 6.59).

    With external wrenches (see `external`), ``tau`` gains
    ``J_tool^T f_tool - sum_i J_i^T f_ext_i``.
    """
    tau = newton_euler(c, joint_transforms(c, q, num), qd, qdd, g, wrenches=external(c, f_tool, f_ext, tool))
    return [add(x, y) for x, y in zip(tau, passive(c, qd, qdd, num))]


def bias(c, num, g, q, qd, eps=None):
    """``h = C qd + g + F(qd)``: `inverse_dynamics` at ``qdd = 0``."""
    return inverse_dynamics(c, num, g, q, qd, None)


def rigid_bias(c, num, g, q, qd, eps=None):
    """``C qd + g``: the rigid bodies' bias, without friction (what ``implicit_damping`` treats explicitly)."""
    return newton_euler(c, joint_transforms(c, q, num), qd, None, g)


def gravity_load(c, num, g, q, eps=None):
    """``g(q)``: the torques that hold the arm still (no friction)."""
    return newton_euler(c, joint_transforms(c, q, num), None, None, g)


def inertia_matrix(c, num, g, q, eps=None):
    """``M(q)`` row-major, armature on the diagonal (``n * n`` scalars)."""
    return [x for row in mass_matrix(c, joint_transforms(c, q, num)) for x in row]


def forward_dynamics(c, num, g, q, qd, tau, f_tool=None, f_ext=None, eps=2.220446049250313e-16, tool=None):
    """``qdd = M^-1 (tau - h)``: CRBA, then the sparse factorization (FDcrb).

    ``h`` is the bias with the external wrenches (`external`), if any.
    ``eps`` is the working precision's machine epsilon (the pivot tolerance).
    """
    X = joint_transforms(c, q, num)
    h = newton_euler(c, X, qd, None, g, wrenches=external(c, f_tool, f_ext, tool))
    h = [add(x, y) for x, y in zip(h, passive(c, qd, None, num))]
    return solve(c, mass_matrix(c, X), [sub(u, x) for u, x in zip(tau, h)], num, eps)


def inverse_dynamics_derivatives(c, num, g, q, qd, qdd, eps=None):
    """``(d tau / d q, d tau / d qd)`` row-major (``2 n n`` scalars): `inverse_dynamics` on dual numbers.

    ``d tau / d qdd`` is ``M``.  Friction enters with its derivative
    ``viscous`` (Coulomb friction is constant away from ``qd = 0``; at
    ``qd = 0``, where it jumps, its derivative is taken as zero), armature
    and gravity as they enter ``tau``.
    """
    return [x for J in jacobian(inverse_dynamics, c, num, g, (q, qd, qdd), (0, 1)) for row in J for x in row]


def forward_dynamics_derivatives(c, num, g, q, qd, tau, eps=2.220446049250313e-16):
    """``(d qdd / d q, d qdd / d qd, d qdd / d tau)`` row-major (``3 n n`` scalars).

    ``M(q) qdd + h(q, qd) = tau`` differentiated at ``qdd = forward_dynamics(q, qd, tau)``::

        M dqdd/dq = -dtau/dq,    M dqdd/dqd = -dtau/dqd,    dqdd/dtau = M^-1

    with the derivatives of `inverse_dynamics_derivatives` at that ``qdd``,
    solved by the sparse factorization of ``M`` for ``3 n`` right-hand sides.
    """
    n = c.n
    qdd = forward_dynamics(c, num, g, q, qd, tau, eps=eps)
    L, D = ltdl(c, mass_matrix(c, joint_transforms(c, q, num)), num, eps)
    dq, dqd = jacobian(inverse_dynamics, c, num, g, (q, qd, qdd), (0, 1))
    columns = [[-row[j] for row in J] for J in (dq, dqd) for j in range(n)]
    columns += [[1.0 if i == j else 0.0 for i in range(n)] for j in range(n)]
    X = solve_columns(c, L, D, columns)                          # X[b n + j]: column j of block b
    return [X[b * n + j][i] for b in range(3) for i in range(n) for j in range(n)]


def wrench_torques(c, num, g, q, f_tool=None, f_ext=None, eps=None, tool=None):
    """``J_tool^T f_tool - sum_i J_i^T f_ext_i``: what the wrenches add to ``tau`` (no motion, no gravity)."""
    return newton_euler(c, joint_transforms(c, q, num), None, None, ZERO, wrenches=external(c, f_tool, f_ext, tool))


def torque_regressor(c, num, g, q, qd, qdd, eps=None):
    """The regressor ``Y`` (``n x p``, row-major): ``tau = Y pi`` with ``pi = rne.parameters(model)``.

    `inverse_dynamics` itself, on the constants with the parameters as linear
    forms (`rne.algorithms.regressor`).
    """
    return coefficients(inverse_dynamics(linear_parameters(c), num, g, q, qd, qdd), c.n)


#: The arrays a kind may take: name -> (prefix of its scalars in generated
#: code, number of scalars for an ``n``-joint model).
INPUTS = {
    "q": ("q", lambda n: n),
    "qd": ("v", lambda n: n),
    "qdd": ("a", lambda n: n),
    "tau": ("u", lambda n: n),
    "f_tool": ("w", lambda n: 6),
    "f_ext": ("e", lambda n: 6 * n),
}

#: The shape of one state of the inputs that are not joint arrays ``(n,)``;
#: their scalars are these entries row-major.
SHAPES = {
    "f_tool": lambda n: (6,),
    "f_ext": lambda n: (n, 6),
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
        of ``prod(shape(n))`` scalars, row-major.
    options : tuple of str
        Names of the keyword options ``fn`` requires: constants of the call a
        kernel is generated for (a link, a tool pose ...), hashable values
        that are part of the kernel's key.
    """

    name: str
    inputs: tuple
    shape: Callable
    gravity: bool
    fn: Callable
    options: tuple = ()


def _joints(n):
    return (n,)


def _square(n):
    return (n, n)


def _two_squares(n):
    return (2, n, n)


def _three_squares(n):
    return (3, n, n)


def _regressor(n):
    return (n, parameter_count(n))


def _wrenched(fn, names):
    """``fn`` with the wrench inputs ``names`` (after its joint arrays) passed by name."""
    k = len(names)

    def run(c, num, g, *args, **options):
        return fn(c, num, g, *args[:-k], **dict(zip(names, args[-k:])), **options)

    run.__doc__ = fn.__doc__
    return run


#: The kinds with external wrenches: ``rnea``, ``fd`` and ``wrench`` (the
#: wrenches' torques alone) with ``f_tool``, ``f_ext`` or both as further
#: inputs, e.g. ``"rnea_f_tool"``, ``"fd_f_tool_f_ext"``; option ``tool``.
WRENCHES = (("f_tool",), ("f_ext",), ("f_tool", "f_ext"))

def _pose(n):
    return (4, 4)


def _jacobian(n):
    return (6, n)


KINDS = {k.name: k for k in (
    Kind("rnea", ("q", "qd", "qdd"), _joints, True, inverse_dynamics),
    Kind("bias", ("q", "qd"), _joints, True, bias),
    Kind("rigid_bias", ("q", "qd"), _joints, True, rigid_bias),
    Kind("gravity", ("q",), _joints, True, gravity_load),
    Kind("mass", ("q",), _square, False, inertia_matrix),
    Kind("fd", ("q", "qd", "tau"), _joints, True, forward_dynamics),
    Kind("rnea_derivatives", ("q", "qd", "qdd"), _two_squares, True, inverse_dynamics_derivatives),
    Kind("fd_derivatives", ("q", "qd", "tau"), _three_squares, True, forward_dynamics_derivatives),
    *(Kind("_".join((base, *names)), inputs + names, _joints, grav, _wrenched(fn, names))
      for base, inputs, grav, fn in (("rnea", ("q", "qd", "qdd"), True, inverse_dynamics),
                                     ("fd", ("q", "qd", "tau"), True, forward_dynamics),
                                     ("wrench", ("q",), False, wrench_torques))
      for names in WRENCHES),
    Kind("regressor", ("q", "qd", "qdd"), _regressor, True, torque_regressor),
    Kind("fkine", ("q",), _pose, False, frame_pose),
    Kind("jacobian", ("q",), _jacobian, False, frame_jacobian),
)}
