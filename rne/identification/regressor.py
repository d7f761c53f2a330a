"""The parameter vector, its names and units, and the torque regressor."""

from __future__ import annotations

import difflib
import re
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import engine
from .._checks import check_model
from ..transform import BODY_PARAMETERS, JOINT_PARAMETERS, parameter_vector
from .._typing import FloatArray

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["parameters", "parameter_names", "parameter_units", "regressor"]

#: Parameter groups that `identify` (``exclude=``, ``bounds=``) and
#: `base_parameters` (``exclude=``) accept besides single names.
GROUPS = {
    "friction": ("fv", "fc+", "fc-"),
    "viscous": ("fv",),
    "coulomb": ("fc+", "fc-"),
    "armature": ("Ia",),
    "mass": ("m",),
}


def parameters(model: Model) -> NDArray[np.float64]:
    """The parameter vector ``pi`` of a model: ``rnea == regressor @ pi``.

    Parameters
    ----------
    model : Model

    Returns
    -------
    pi : ndarray, shape (14 n,)
        Per body ``i`` (entries ``10 i .. 10 i + 9``): mass [kg], first moment
        ``m c`` [kg m], rotational inertia about the origin of joint frame {i}
        ``Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` [kg m^2], all in joint frame {i}
        (Pinocchio's ``Inertia.toDynamicParameters`` order; for a model from
        `rne.urdf.to_pinocchio` equal to it).  Then per joint (entries ``10 n
        + 4 i ..``): reflected armature ``gear_ratio**2 armature`` [kg m^2 or
        kg], viscous [N m s/rad or N s/m], Coulomb for ``qd > 0`` and for
        ``qd < 0`` [N m or N].  `parameter_names` names them,
        `parameter_units` gives their units; ``model.with_parameters(pi)`` is
        the inverse.
    """
    return parameter_vector(check_model(model))


def parameter_names(model: Model) -> tuple[str, ...]:
    """Names of the entries of `parameters`: ``("m0", "mx0", ..., "Izz0", ..., "Ia0", "fv0", "fc0+", "fc0-", ...)``.

    The number is the 0-based body and joint index, as everywhere in rne
    (``model.mass[2]``, ``q[2]``: ``m2``, ``fv2``); ``mx2`` is ``m2 c2x``,
    ``Ixx2`` is about the origin of body 2's joint frame.  (Until rne 0.2 the
    names carried Craig's link number, ``m1`` for body 0; they follow the
    body index now so that a name reads like the array entry it is.)

    Returns
    -------
    tuple of str, shape (14 n,)
    """
    n = check_model(model).n
    body = [f"{name}{i}" for i in range(n) for name in BODY_PARAMETERS]
    joint = [f"{name[:-1]}{i}{name[-1]}" if name[-1] in "+-" else f"{name}{i}"
             for i in range(n) for name in JOINT_PARAMETERS]
    return tuple(body + joint)


def parameter_units(model: Model) -> tuple[str, ...]:
    """Units of the entries of `parameters`, e.g. ``"kg"``, ``"kg m"``, ``"kg m^2"``, ``"N m s/rad"``.

    A prismatic joint's armature is in kg, its viscous coefficient in N s/m,
    its Coulomb magnitudes in N.

    Returns
    -------
    tuple of str, shape (14 n,)
    """
    model = check_model(model)
    body = ["kg", "kg m", "kg m", "kg m", *["kg m^2"] * 6] * model.n
    joint = []
    for prismatic in model.prismatic:
        joint += ["kg", "N s/m", "N", "N"] if prismatic else ["kg m^2", "N m s/rad", "N m", "N m"]
    return tuple(body + joint)


def kind(name):
    """The parameter a name is an instance of: ``"fc3+"`` -> ``"fc+"``, ``"Izz0"`` -> ``"Izz"``."""
    return re.sub(r"\d+", "", name)


def select(names, spec, argument):
    """Column indices named by ``spec``: a name, a group of `GROUPS`, or a sequence of them.

    Raises ValueError naming ``argument`` for an unknown name (with the closest
    names) and TypeError for anything but strings.
    """
    if spec is None:
        return []
    if isinstance(spec, str):
        spec = (spec,)
    try:
        items = list(spec)
    except TypeError:
        raise TypeError(f"{argument} must be a parameter name, a group ({', '.join(GROUPS)}) or a sequence of "
                        f"them, got {spec!r}") from None
    index = {name: k for k, name in enumerate(names)}
    out = []
    for item in items:
        if not isinstance(item, str):
            raise TypeError(f"{argument} must hold parameter names (str), got {item!r}")
        if item in GROUPS:
            kinds = GROUPS[item]
            out += [k for k, name in enumerate(names) if kind(name) in kinds]
            continue
        if item not in index:
            n = len(names) // 14
            if kind(item) in BODY_PARAMETERS + JOINT_PARAMETERS:
                hint = f": bodies and joints are numbered from 0, this model's 0..{n - 1}"
            else:
                close = difflib.get_close_matches(item, list(names) + list(GROUPS), n=3, cutoff=0.5)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ValueError(f"{argument}: unknown parameter {item!r} (names as in rne.parameter_names, "
                             f"0-based: m0, mx0, ..., Ia0, fv0, fc0+, fc0-; groups: {', '.join(GROUPS)}){hint}")
        out.append(index[item])
    return sorted(set(out))


def regressor(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: ArrayLike | None = None,
              kernel: bool | None = None) -> FloatArray:
    """The joint torque regressor ``Y``: ``rnea(model, q, qd, qdd) == Y @ parameters(model)``.

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
        Joint positions [rad or m], velocities and accelerations.
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    kernel : bool, optional
        See `rne.rnea`: the regressor has a generated kernel too.

    Returns
    -------
    Y : ndarray, shape (..., n, 14 n)
        Column ``k`` is the torque per unit of parameter ``k`` (see
        `parameters`): ``Y[..., i, 10 j:10 j + 10]`` is zero unless body
        ``j`` is joint ``i``'s or beyond it; the armature column of joint
        ``i`` is ``qdd_i`` in row ``i``, the friction columns ``qd_i``,
        ``[qd_i > 0]`` and ``-[qd_i < 0]``.

    Examples
    --------
    Torques for many parameter sets from one evaluation::

        Y = rne.regressor(arm, q, qd, qdd)            # (T, n, p)
        taus = Y @ Pi.T                               # Pi: (S, p) parameter sets -> (T, n, S)

    Pinocchio's ``computeJointTorqueRegressor(pm, data, q, qd, qdd)`` is
    ``Y[:, :10 n]`` for ``pm = rne.urdf.to_pinocchio(model)``.
    """
    if gravity is None and kernel is not False:                                     # the one-state fast path
        out = engine.one_state(model, "regressor")(q, qd, qdd)
        if out is not None:
            return out
    return engine.evaluate("regressor", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd))



def stacked(model, q, qd, qdd):
    """The regressor of a batch as ``(states, n, p)`` float64 and the batch shape."""
    Y = np.asarray(regressor(model, q, qd, qdd), dtype=float)
    return Y.reshape((-1,) + Y.shape[-2:]), Y.shape[:-2]
