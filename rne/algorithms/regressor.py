"""The torque regressor: Newton-Euler with the parameters as linear forms.

The recursion of `rne.algorithms.rnea` is linear in each body's mass ``m``,
first moment ``h = m c`` and rotational inertia ``I_o`` about its frame
origin (the form `rne.model.Constants` stores them in), and the passive terms
are linear in the armature and the friction coefficients.  Run on constants
whose parameters are the basis forms `rne.numbers.Linear.basis(k)`, the very
same lines return each torque as ``sum_k Y[i][k] pi_k``: the regressor ``Y``,
over any base number type (floats, NumPy rows, traced symbols for a generated
kernel).  The parameter order is `rne.transform.BODY_PARAMETERS` per body,
then `rne.transform.JOINT_PARAMETERS` per joint.
"""

from __future__ import annotations

from .._vec import Vec
from ..numbers import Linear
from ..transform import BODY_PARAMETERS, JOINT_PARAMETERS, parameter_count

__all__ = ["linear_parameters", "coefficients"]


def linear_parameters(c):
    """``c`` with every inertial, armature and friction parameter a `Linear` basis form.

    Parameters
    ----------
    c : rne.model.Constants

    Returns
    -------
    rne.model.Constants
        Body ``i``'s ``m, h, I_o`` are the forms of parameters
        ``10 i .. 10 i + 9`` (order `rne.transform.BODY_PARAMETERS`); joint
        ``i``'s armature, viscous and Coulomb ``(+, -)`` coefficients those of
        ``10 n + 4 i .. 10 n + 4 i + 3``.
    """
    n, b = c.n, Linear.basis
    nb, nj = len(BODY_PARAMETERS), len(JOINT_PARAMETERS)
    mass, h, Io, armature, viscous, coulomb = [], [], [], [], [], []
    for i in range(n):
        m, hx, hy, hz, xx, xy, yy, xz, yz, zz = (b(nb * i + k) for k in range(nb))
        mass.append(m)
        h.append(Vec(hx, hy, hz))
        Io.append(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)))
        a, v, cp, cn = (b(nb * n + nj * i + k) for k in range(nj))
        armature.append(a)
        viscous.append(v)
        coulomb.append((cp, cn))
    return c.replace(mass=tuple(mass), h=tuple(h), Io=tuple(Io), com=None, Ic=None,
                     armature=tuple(armature), viscous=tuple(viscous), coulomb=tuple(coulomb))


def coefficients(forms, n):
    """The rows of the regressor from ``n`` linear forms, flattened row-major (``n * p`` scalars)."""
    p = parameter_count(n)
    out = []
    for x in forms:
        coef = x.coef if isinstance(x, Linear) else {}
        out += [coef.get(k, 0.0) for k in range(p)]
    return out
