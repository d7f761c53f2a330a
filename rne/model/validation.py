"""The checks of a model's fields: the constructor's validation and the helpers the builders share.

`normalize` turns the fields a `rne.Model` is constructed with into its normal
form (read-only float arrays of the documented shapes, names filled in) and
raises clear errors for anything else; `Model.__post_init__` calls it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from .. import inertia as _inertia
from .._typing import FloatArray

if TYPE_CHECKING:
    from .record import Model


def _is_rotation(R: Any) -> bool:
    """``R`` is a proper rotation matrix (orthonormal to 1e-9, determinant +1)."""
    return np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0


def _real(name, value):
    if isinstance(value, (bool, np.bool_)) or not np.isscalar(value) or not np.isreal(value):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _vector(name: str, value: Any, shape: tuple[int, ...]) -> FloatArray:
    arr = np.asarray(value)
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise TypeError(f"{name} must be a real array of shape {shape}, got {value!r}")
    arr = arr.astype(float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _readonly(arr: ArrayLike, dtype: DTypeLike = float) -> NDArray[Any]:
    """A read-only copy of ``arr`` for good: a view of immutable bytes, so ``flags.writeable = True`` raises.

    A model's numbers are folded into its kernels; an array made writable
    again would let the model change behind them.
    """
    arr = np.ascontiguousarray(arr, dtype=dtype)
    return np.frombuffer(arr.tobytes(), dtype=arr.dtype).reshape(arr.shape)


def normalize(model: Model) -> None:
    """Check a freshly constructed model's fields and set them, in place, to their normal form.

    Parameters
    ----------
    model : Model
        Its fields as given to the constructor; on return, read-only arrays
        of the shapes `Model` documents, defaults filled in.

    Raises
    ------
    TypeError, ValueError
        A field of the wrong type, shape or value (the message names it).
    """
    set_ = lambda k, v: object.__setattr__(model, k, v)  # noqa: E731

    def floats(key, value):
        try:
            arr = np.asarray(value, dtype=float)
        except (ValueError, TypeError):
            raise TypeError(f"{key} must be real numbers, got {value!r}") from None
        return arr

    parent = np.asarray(model.parent)
    n = parent.shape[0] if parent.ndim == 1 else 0
    if n == 0:
        raise ValueError("a model needs at least one joint (got an empty link list)")
    if not np.issubdtype(parent.dtype, np.integer):
        raise TypeError("parent must be an integer array")
    for i, p in enumerate(parent):
        if not -1 <= p < i:
            raise ValueError(f"parent[{i}] = {p}: parents must precede their children")
    set_("parent", _readonly(parent, np.intp))
    prismatic = np.asarray(model.prismatic)
    if prismatic.dtype.kind not in "bi":
        raise TypeError(f"prismatic must be booleans, got {model.prismatic!r}")
    prismatic = prismatic.astype(bool).reshape(-1)
    if prismatic.shape != (n,):
        raise ValueError(f"prismatic must have shape ({n},)")
    set_("prismatic", _readonly(prismatic, bool))

    def per_joint(key, default, shape=()):
        value = getattr(model, key)
        value = default if value is None else value
        try:
            arr = np.broadcast_to(floats(key, value), (n, *shape))
        except ValueError:
            raise ValueError(f"{key} must be one value or {n} values of shape {shape}, "
                             f"got shape {np.shape(value)}") from None
        if not np.all(np.isfinite(arr)):
            if key != "qlim":
                raise ValueError(f"{key} contains NaN or inf")
        set_(key, _readonly(arr))

    for key, shape in (("placement", (4, 4)), ("frame", (4, 4)), ("com", (3,)), ("inertia", (3, 3))):
        arr = floats(key, getattr(model, key))
        if arr.shape != (n, *shape):
            raise ValueError(f"{key} must have shape {(n, *shape)}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{key} contains NaN or inf")
        set_(key, _readonly(arr))
    per_joint("mass", 0.0)
    per_joint("armature", 0.0)
    per_joint("gear_ratio", 1.0)
    per_joint("viscous", 0.0)
    coulomb = floats("coulomb", 0.0 if model.coulomb is None else model.coulomb)
    if coulomb.ndim == 1 and coulomb.shape == (n,):
        coulomb = np.stack([coulomb, coulomb], axis=-1)
    set_("coulomb", coulomb)
    per_joint("coulomb", 0.0, (2,))
    per_joint("qlim", (-np.inf, np.inf), (2,))
    for i in range(n):
        if model.mass[i] < 0:
            raise ValueError(f"link {i + 1}: mass must be >= 0, got {model.mass[i]}")
        for key in ("armature", "viscous"):
            if getattr(model, key)[i] < 0:
                raise ValueError(f"link {i + 1}: {key} must be >= 0")
        if np.any(model.coulomb[i] < 0):
            raise ValueError(f"link {i + 1}: coulomb magnitudes must be >= 0")
        with np.errstate(over="ignore"):
            reflected = model.gear_ratio[i] ** 2 * model.armature[i]
        if not np.isfinite(reflected):
            raise ValueError(f"link {i + 1}: armature {model.armature[i]:g} x gear_ratio**2 "
                             f"({model.gear_ratio[i]:g}**2) overflows float64")
        for key in ("placement", "frame"):
            if not _is_rotation(getattr(model, key)[i, :3, :3]):
                raise ValueError(f"{key}[{i}] does not hold a rotation matrix")
        if model.check_inertia:
            _inertia.check(model.inertia[i], name=f"link {i + 1} inertia")
        elif np.max(np.abs(model.inertia[i] - model.inertia[i].T)) > 1e-9 * max(
            np.trace(np.abs(model.inertia[i])), 1e-300
        ):
            raise ValueError(f"link {i + 1} inertia is not symmetric")
    g = _vector("gravity", model.gravity, (3,))
    set_("gravity", _readonly(g))
    names = model.joint_names
    names = tuple(f"q{i + 1}" for i in range(n)) if names is None else tuple(names)
    if len(names) != n:
        raise ValueError(f"joint_names must have {n} entries, got {len(names)}")
    set_("joint_names", names)
    links = model.link_names
    links = tuple(f"link{i + 1}" for i in range(n)) if links is None else tuple(links)
    if len(links) != n:
        raise ValueError(f"link_names must have {n} entries, got {len(links)}")
    set_("link_names", links)
    frames = {}
    for key, value in (model.frames or {}).items():
        try:
            body, pose = value
        except (TypeError, ValueError):
            raise ValueError(f"frames[{key!r}] must be a pair (body, 4x4 pose)") from None
        if isinstance(body, (bool, np.bool_)) or not isinstance(body, (int, np.integer)) or not -1 <= body < n:
            raise ValueError(f"frames[{key!r}]: body must be an int in -1..{n - 1}, got {body!r}")
        checked = _vector(f"frames[{key!r}] pose", pose, (4, 4))
        if not _is_rotation(checked[:3, :3]):
            raise ValueError(f"frames[{key!r}] pose does not hold a rotation matrix")
        frames[str(key)] = (int(body), _readonly(checked))
    set_("frames", frames)
