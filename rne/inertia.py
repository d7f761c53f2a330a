"""Rotational inertia of simple solids, and the operations on inertia tensors.

Every tensor is a 3x3 array in kg m^2 about the body's centre of mass, in the
axes of the frame it is written in (Craig's ``^{C}I``), unless a function says
otherwise.  The solids are homogeneous; their symmetry axis (rod, cylinder) or
edges (box) can be laid along any axis of the frame.  Their dimensions may be
sympy symbols: the result is then a sympy Matrix (as `rne.symbolic` uses them).
"""

from __future__ import annotations

from typing import Any, Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._typing import Real, Tensor3

__all__ = [
    "point_mass",
    "rod",
    "box",
    "cylinder",
    "sphere",
    "parallel_axis",
    "rotate",
    "check",
    "is_physical",
]

_AXES = {"x": 0, "y": 1, "z": 2}


def _symbolic(value: Any) -> bool:
    """A sympy expression (the solids' formulas also serve `rne.symbolic`)."""
    return hasattr(value, "free_symbols") and not isinstance(value, (int, float))


def _diag(values: Sequence[Real]) -> Tensor3:
    """``diag(values)``: a sympy Matrix if any entry is symbolic, else an ndarray [kg m^2]."""
    if any(_symbolic(v) for v in values):
        import sympy as sp
        return sp.diag(*values)
    return np.diag(np.asarray(values, dtype=float))


def _positive(name: str, value: Any, allow_zero: bool = True) -> Real:
    if _symbolic(value):
        return value
    if isinstance(value, bool) or not np.isscalar(value) or not np.isreal(value):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return value


def _axis(axis: str) -> int:
    if axis not in _AXES:
        raise ValueError(f"axis must be one of 'x', 'y', 'z', got {axis!r}")
    return _AXES[axis]


def _axisymmetric(along: Real, across: Real, axis: str) -> Tensor3:
    k = _axis(axis)
    diag = [across] * 3
    diag[k] = along
    return _diag(diag)


def point_mass() -> NDArray[np.float64]:
    """Rotational inertia of a point mass about itself: the zero tensor.

    Returns
    -------
    ndarray, shape (3, 3)
        Zeros [kg m^2].  Place the mass with `parallel_axis` to get its inertia
        about another point.
    """
    return np.zeros((3, 3))


def rod(mass: Real, length: Real, axis: Literal['x', 'y', 'z'] = "x") -> Tensor3:
    """Thin homogeneous rod about its centre of mass.

    Parameters
    ----------
    mass : float
        Mass [kg].
    length : float
        Length [m].
    axis : {'x', 'y', 'z'}
        The axis the rod lies along.

    Returns
    -------
    ndarray, shape (3, 3)
        ``m L^2 / 12`` about the two transverse axes, 0 about the rod [kg m^2].
    """
    m, L = _positive("mass", mass), _positive("length", length)
    return _axisymmetric(0, m * L**2 / 12, axis)


def box(mass: Real, lx: Real, ly: Real, lz: Real) -> Tensor3:
    """Rectangular solid (cuboid) with edges ``lx, ly, lz`` along x, y, z.

    Parameters
    ----------
    mass : float
        Mass [kg].
    lx, ly, lz : float
        Edge lengths [m] along the frame's x, y and z axes.

    Returns
    -------
    ndarray, shape (3, 3)
        ``diag(m (ly^2 + lz^2), m (lx^2 + lz^2), m (lx^2 + ly^2)) / 12`` [kg m^2].
    """
    m = _positive("mass", mass)
    x, y, z = (_positive(n, v) for n, v in (("lx", lx), ("ly", ly), ("lz", lz)))
    return _diag([m * (y**2 + z**2) / 12, m * (x**2 + z**2) / 12, m * (x**2 + y**2) / 12])


def cylinder(mass: Real, radius: Real, length: Real, axis: Literal['x', 'y', 'z'] = "z") -> Tensor3:
    """Solid right circular cylinder about its centre of mass (Craig ex. 6.1).

    Parameters
    ----------
    mass : float
        Mass [kg].
    radius : float
        Radius [m].
    length : float
        Height [m].
    axis : {'x', 'y', 'z'}
        The frame axis along the cylinder's axis of symmetry.

    Returns
    -------
    ndarray, shape (3, 3)
        ``m r^2 / 2`` about the symmetry axis and ``m (3 r^2 + h^2) / 12`` about
        the two axes through the centre of mass perpendicular to it [kg m^2].
    """
    m, r = _positive("mass", mass), _positive("radius", radius)
    h = _positive("length", length)
    return _axisymmetric(m * r**2 / 2, m * (3 * r**2 + h**2) / 12, axis)


def sphere(mass: Real, radius: Real) -> Tensor3:
    """Solid homogeneous sphere: ``2 m r^2 / 5`` about every axis [kg m^2]."""
    m, r = _positive("mass", mass), _positive("radius", radius)
    return _diag([2 * m * r**2 / 5] * 3)


def parallel_axis(inertia: ArrayLike, mass: float, offset: ArrayLike) -> NDArray[np.float64]:
    """Shift an inertia tensor from the centre of mass to another point.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        Inertia about the centre of mass [kg m^2].
    mass : float
        Mass [kg].
    offset : array_like, shape (3,)
        Position of the centre of mass relative to the new point [m].

    Returns
    -------
    ndarray, shape (3, 3)
        ``I + m (|p|^2 E - p p^T)`` [kg m^2] (Craig eq. 6.25).
    """
    inertia = _tensor(inertia)
    m = _positive("mass", mass)
    p = np.asarray(offset, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"offset must be a finite 3-vector, got shape {p.shape}")
    return inertia + m * (p @ p * np.eye(3) - np.outer(p, p))


def rotate(inertia: ArrayLike, R: ArrayLike) -> NDArray[np.float64]:
    """Express an inertia tensor in rotated axes: ``R I R^T``.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        Tensor in frame {B} [kg m^2].
    R : array_like, shape (3, 3)
        Rotation ``^A_B R`` taking {B} coordinates to {A} coordinates.

    Returns
    -------
    ndarray, shape (3, 3)
        The same tensor in frame {A} (Craig eq. 6.27 generalised).
    """
    inertia = _tensor(inertia)
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
        raise ValueError("R must be a 3x3 rotation matrix")
    return R @ inertia @ R.T


def _tensor(inertia: ArrayLike, name: str = "inertia") -> NDArray[np.float64]:
    I = np.asarray(inertia)
    if I.dtype == object or not np.issubdtype(I.dtype, np.number) or np.iscomplexobj(I):
        raise TypeError(f"{name} must be a real 3x3 array")
    I = I.astype(float)
    if I.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {I.shape}")
    if not np.all(np.isfinite(I)):
        raise ValueError(f"{name} contains NaN or inf")
    return I


def check(inertia: ArrayLike, name: str = "inertia", rtol: float = 1e-9) -> NDArray[np.float64]:
    """Raise ``ValueError`` unless ``inertia`` is a physical rotational inertia.

    A rotational inertia about the centre of mass is physical when it is
    symmetric, positive semi-definite, and its principal moments satisfy the
    triangle inequality ``I1 + I2 >= I3`` (any mass distribution does).

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        The tensor [kg m^2].
    name : str
        Name used in the error message.
    rtol : float
        Relative tolerance on symmetry, definiteness and the triangle inequality,
        relative to the trace.

    Returns
    -------
    ndarray, shape (3, 3)
        The tensor as a float array.
    """
    I = _tensor(inertia, name)
    scale = max(np.trace(np.abs(I)), np.finfo(float).tiny)
    tol = rtol * scale
    if np.max(np.abs(I - I.T)) > tol:
        raise ValueError(f"{name} is not symmetric: {I.tolist()}")
    moments = np.linalg.eigvalsh((I + I.T) / 2)
    if moments[0] < -tol:
        raise ValueError(
            f"{name} is not positive semi-definite (principal moments {moments.tolist()})"
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise ValueError(
            f"{name} violates the triangle inequality I1 + I2 >= I3 "
            f"(principal moments {moments.tolist()}); no mass distribution has it. Data that give only "
            "Izz (a planar arm, as in Craig's exercises) can use the thin link along x, diag(0, Izz, Izz): "
            "the same Izz, and physical; or pass check_inertia=False (Model.from_mdh, from_dh, from_urdf) "
            "to keep the data as given"
        )
    return (I + I.T) / 2


def is_physical(inertia: ArrayLike, rtol: float = 1e-9) -> bool:
    """True when `check` accepts ``inertia``."""
    try:
        check(inertia, rtol=rtol)
    except ValueError:
        return False
    return True
