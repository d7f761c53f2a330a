"""Model transformations: a payload, a mounting pose, new inertial parameters.

The implementations of `Model.with_payload`, `Model.mounted` and
`Model.with_parameters`, and the parameter vector they share with the torque
regressor (`rne.regressor`).  Each returns a new `Model` in the one normal form
(`rne.model`), so every algorithm runs on it unchanged.

The parameter vector ``pi`` (``p = 14 n`` entries) holds, per body ``i``, the
ten inertial parameters `BODY_PARAMETERS` -- mass ``m`` [kg], first moment
``m c`` [kg m] and rotational inertia ``I_o`` about the body's frame origin
[kg m^2], all in rne's joint frame {i} (the frame the joint turns about or
slides along the z axis of; for DH and modified-DH models it is the joint
frame of the convention, for URDF models Pinocchio's joint frame, turned so
that the joint axis is z when the URDF axis is not) -- then, per joint, the
four `JOINT_PARAMETERS`: reflected armature ``gear_ratio**2 armature``
[kg m^2 or kg], viscous coefficient, and the Coulomb magnitudes for
``qd > 0`` and ``qd < 0`` [N m or N].  The inertial order is Pinocchio's
(``Inertia.toDynamicParameters``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import inertia as _inertia
from .reduce import combine_inertia
from ._typing import LinkRef

if TYPE_CHECKING:
    from .model import Model

__all__ = ["BODY_PARAMETERS", "JOINT_PARAMETERS", "parameter_count", "parameter_vector", "parameter_names",
           "with_parameters", "with_payload", "mounted"]

#: Inertial parameters of each body, in order: ``m``, ``m c`` and ``I_o``
#: (upper triangle, Pinocchio's order), joint frame {i}.
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: Parameters of each joint: reflected armature, viscous, Coulomb for qd > 0 and qd < 0.
JOINT_PARAMETERS = ("Ia", "fv", "fc+", "fc-")
_UPPER = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def parameter_count(n: int) -> int:
    """``p``: the number of parameters of an ``n``-joint model."""
    return (len(BODY_PARAMETERS) + len(JOINT_PARAMETERS)) * n


def parameter_vector(model: Model) -> NDArray[np.float64]:
    """The parameter vector ``pi`` of a model, shape ``(14 n,)`` (see the module docstring)."""
    c = model.constants
    body = [[c.mass[i], *c.h[i], *(c.Io[i][a][b] for a, b in _UPPER)] for i in range(c.n)]
    joint = [[c.armature[i], c.viscous[i], *c.coulomb[i]] for i in range(c.n)]
    return np.array([x for row in body + joint for x in row], dtype=float)


def parameter_names(model: Model) -> tuple[str, ...]:
    """Names of the entries of `parameter_vector`: ``m1, mx1, ... Izz1, ..., Ia1, fv1, fc1+, fc1-, ...``.

    The number is Craig's link number ``i + 1``; ``mx1`` is ``m1 c1x``, ``Ixx1``
    is about the origin of joint frame {1}.
    """
    n = model.n
    body = [f"{name}{i}" for i in range(1, n + 1) for name in BODY_PARAMETERS]
    joint = [f"{name[:-1]}{i}{name[-1]}" if name[-1] in "+-" else f"{name}{i}"
             for i in range(1, n + 1) for name in JOINT_PARAMETERS]
    return tuple(body + joint)


def _array(name, value, shape):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real array of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def with_parameters(model: Model, pi: ArrayLike, check_inertia: bool | None = None) -> Model:
    """See `Model.with_parameters`."""
    n = model.n
    pi = _array("pi", pi, (parameter_count(n),))
    nb = len(BODY_PARAMETERS)
    body, joint = pi[:nb * n].reshape(n, nb), pi[nb * n:].reshape(n, len(JOINT_PARAMETERS))
    mass, com, inertia = body[:, 0].copy(), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i, (m, hx, hy, hz, *upper) in enumerate(body):
        Io = np.zeros((3, 3))
        for (a, b), x in zip(_UPPER, upper):
            Io[a, b] = Io[b, a] = x
        h = np.array([hx, hy, hz])
        if m < 0:
            raise ValueError(f"pi: body {i + 1} has a negative mass {m!r}")
        if m == 0:
            if np.any(h != 0):
                raise ValueError(f"pi: body {i + 1} has a first moment {h.tolist()} but no mass")
            inertia[i] = Io
            continue
        com[i] = h / m
        inertia[i] = Io - m * (com[i] @ com[i] * np.eye(3) - np.outer(com[i], com[i]))   # back to the COM
    G2 = model.gear_ratio ** 2
    reflected = joint[:, 0]
    bad = (G2 == 0) & (reflected != 0)
    if np.any(bad):
        raise ValueError(f"pi: joints {(np.flatnonzero(bad) + 1).tolist()} have gear_ratio 0, so no armature")
    armature = np.divide(reflected, G2, out=np.zeros(n), where=G2 != 0)
    for key, values in (("reflected armature", reflected), ("viscous", joint[:, 1]), ("coulomb", joint[:, 2:])):
        if np.any(values < 0):
            raise ValueError(f"pi: the {key} coefficients must be >= 0, got {values.tolist()}")
    return model.replace(mass=mass, com=com, inertia=inertia, armature=armature, viscous=joint[:, 1].copy(),
                         coulomb=joint[:, 2:].copy(),
                         check_inertia=model.check_inertia if check_inertia is None else bool(check_inertia))


def with_payload(model: Model, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), inertia: ArrayLike | None = None,
                 link: LinkRef = None) -> Model:
    """See `Model.with_payload`."""
    if isinstance(mass, (bool, np.bool_)) or not np.isscalar(mass) or not np.isreal(mass):
        raise TypeError(f"mass must be a real number [kg], got {mass!r}")
    mass = float(mass)
    if not np.isfinite(mass) or mass < 0:
        raise ValueError(f"mass must be finite and >= 0 [kg], got {mass!r}")
    com = _array("com", com, (3,))
    inertia = np.zeros((3, 3)) if inertia is None else _inertia.check(_array("inertia", inertia, (3, 3)),
                                                                        name="payload inertia")
    body, F = model.link_frame(link)
    if body < 0:
        raise ValueError(f"link {link!r} is the base frame: a payload must sit on a moving link (1..{model.n})")
    R, p = F[:3, :3], F[:3, 3]
    masses, coms, inertias = model.mass.copy(), model.com.copy(), model.inertia.copy()
    masses[body], coms[body], inertias[body] = combine_inertia(
        model.mass[body], model.com[body], model.inertia[body], mass, R @ com + p, R @ inertia @ R.T)
    return model.replace(mass=masses, com=coms, inertia=inertias)


def _rigid(T):
    T = _array("T", T, (4, 4))
    R = T[:3, :3]
    if not (np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
        raise ValueError(f"T must be a rigid pose: its rotation part is not a proper rotation matrix, got {R.tolist()}")
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=1e-12):
        raise ValueError(f"T must be a rigid pose: its last row must be (0, 0, 0, 1), got {T[3].tolist()}")
    out = np.eye(4)
    out[:3] = T[:3]
    return out


#: The name `mounted` gives the arm's own base frame in ``model.frames``.
MOUNT = "mount"


def mounted(model: Model, T: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Model:
    """See `Model.mounted`."""
    T = _rigid(T)
    g = _array("gravity", gravity, (3,))
    roots = model.parent < 0
    placement = model.placement.copy()
    placement[roots] = T @ placement[roots]
    frames = {k: ((b, T @ pose) if b < 0 else (b, pose)) for k, (b, pose) in model.frames.items()}
    frames.setdefault(MOUNT, (-1, T))
    return model.replace(placement=placement, frames=frames, gravity=g)
