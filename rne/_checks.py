"""Argument checks and the batch layout shared by every algorithm.

Public functions take joint arrays of shape ``(..., n)``.  Inside, a batch is
flattened to ``N`` states and transposed so that joint ``i`` of all states is one
contiguous row: joint arrays are ``(n, N)``, 3-vectors ``(3, N)``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from .model import Model
from .numbers import Singular


def check_model(model):
    if not isinstance(model, Model):
        raise TypeError(f"model must be an rne.Model, got {type(model).__name__}")
    return model


def _numeric(name, value):
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name} must be a real numeric array: {exc}") from None
    if arr.dtype == object or arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    return arr


def _finite(name, arr):
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr


_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)


def result_dtype(*arrays):
    """float32 when every float input is float32 (ints don't count), else float64."""
    floats = [a.dtype.char for a in arrays if a.dtype.kind == "f"]     # characters: a dtype compared with a
    return _F32 if floats and all(c == "f" for c in floats) else _F64   # type converts it first (a microsecond)


def one_state_again(run, *arrays):
    """A one-state runner's second try, after it declined: the arrays converted once, or None.

    The runners of `rne.codegen.cache.ModelKernels.one_state` take what they
    can read without a copy of Python's (the compiled entry point: float64
    and float32 arrays of any strides, lists and tuples of numbers; the
    Python-float kernel: float64 arrays).  What they decline -- other
    dtypes (int32, float16 ...), and anything but float64 arrays on the Python-float
    kernel or on numba's dispatch (``RNE_ENTRY=0``) -- gets one conversion
    (``np.ascontiguousarray(x, float64)``) and a second try, instead of the
    checked path's tens of microseconds; a float32 call (every float input
    float32) returns float32, as the checked path would.  None when a
    conversion does not apply or the runner declines again (the checked path
    then takes the call and raises the clear errors).
    """
    converted, floats, single = [], False, True
    for x in arrays:
        if not isinstance(x, (list, tuple, np.ndarray)):   # dask arrays and the like: their own path
            return None
        try:
            a = np.asarray(x)
        except (ValueError, TypeError):
            return None
        c = a.dtype.char                                  # one attribute read per array (`result_dtype`'s rule)
        if c in _FLOAT_CHARS:
            floats, single = True, single and c == "f"
        elif c not in _INT_CHARS:
            return None
        converted.append(a)
    out = run(*[np.ascontiguousarray(a, _F64) for a in converted])
    if out is None or not (floats and single):
        return out
    return out.astype(_F32)


#: The dtype characters of NumPy's floating and integer kinds.
_FLOAT_CHARS, _INT_CHARS = np.typecodes["Float"], np.typecodes["AllInteger"]


class Batch:
    """Joint arrays of one call, checked, broadcast and laid out as ``(n, N)``.

    Parameters
    ----------
    model : Model
    shapes : dict of str to tuple, optional
        The shape of one state of the arrays that are not joint arrays ``(n,)``,
        e.g. ``{"f_ext": (n, 6)}``; they are laid out as ``(prod(shape), N)``.
    **arrays : array_like, shape (..., n)
        Named joint arrays.
    """

    def __init__(self, model, shapes=None, **arrays):
        n = check_model(model).n
        given, tails = {}, {}
        for name, value in arrays.items():
            tail = (n,) if shapes is None or name not in shapes else tuple(shapes[name])
            if value is None:
                raise TypeError(f"{name} must be an array of shape {_shape(tail)}, got None")
            arr = _numeric(name, value)
            if arr.ndim < len(tail) or arr.shape[arr.ndim - len(tail):] != tail:
                raise ValueError(f"{name} must have shape {_shape(tail)} for this {n}-joint model, got {arr.shape}")
            given[name], tails[name] = _finite(name, arr), tail
        shapes = {a.shape[:a.ndim - len(tails[k])] for k, a in given.items()}
        try:
            self.shape = shapes.pop() if len(shapes) == 1 else np.broadcast_shapes(*shapes)
        except ValueError:
            listed = ", ".join(f"{k}{v.shape}" for k, v in given.items())
            raise ValueError(f"batch shapes do not broadcast: {listed}") from None
        self.dtype = result_dtype(*given.values())
        self.n = n
        self.size = math.prod(self.shape)
        self._given, self._tails, self.rows = given, tails, {}

    def _broadcast(self, name):
        arr, tail = self._given[name], self._tails[name]
        if arr.shape[:arr.ndim - len(tail)] != self.shape:
            arr = np.broadcast_to(arr, self.shape + tail)
        return arr.reshape(self.size, math.prod(tail))

    def __getitem__(self, name):
        """Array ``name`` as ``(size, N)`` rows of the result dtype (one row per scalar of a state)."""
        rows = self.rows.get(name)
        if rows is None:
            rows = self.rows[name] = np.ascontiguousarray(self._broadcast(name).T, dtype=self.dtype)
        return rows

    def states(self, name):
        """Array ``name`` as ``(N, size)``, C-contiguous, of the result dtype (one row per state)."""
        return np.ascontiguousarray(self._broadcast(name), dtype=self.dtype)

    def joints(self, x):
        """``(n, N)`` -> ``(..., n)``."""
        return x.T.reshape(self.shape + (self.n,))

    def matrix(self, x):
        """``(a, b, ..., N)`` -> ``(..., a, b, ...)``."""
        return np.moveaxis(x, -1, 0).reshape(self.shape + x.shape[:-1])


def _shape(tail):
    return "(..., " + ", ".join(map(str, tail)) + ")"


def gravity(model, value):
    """The gravity of a call as a tuple of 3 floats [m/s^2] (None: the model's)."""
    if value is None:
        return tuple(model.gravity.tolist())
    g = _finite("gravity", _numeric("gravity", value)).astype(float)
    if g.shape != (3,):
        raise ValueError(f"gravity must be a 3-vector (x, y, z) [m/s^2], got shape {g.shape}")
    return tuple(g.tolist())


def positive(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


def choice(name, value, options):
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {sorted(options)}, got {value!r}")
    return value


#: Batches are evaluated in chunks of at most this many states, so that the
#: ``(N,)`` temporaries of the row arithmetic stay in cache.
CHUNK = 2048


def named_tool(model, tool):
    """A tool given by a frame name (``'panda_hand_tcp'``) -> its pose ``(4, 4)`` in the last link's frame.

    ``tool=`` of `rne.rnea`, `rne.forward_dynamics` and `rne.simulate`
    locates the wrench ``f_tool`` on the last link; a named frame must be
    attached to that body (a link merged into it by a fixed joint, a tool
    frame).  Anything but a str is returned as given.
    """
    if not isinstance(tool, str):
        return tool
    body, F = model.link_frame(tool)
    if body != model.n - 1:
        raise ValueError(f"tool: frame {tool!r} is on body {body}, not on the last link (body {model.n - 1}) "
                         "where f_tool acts; give f_ext for a wrench on another body")
    return np.linalg.inv(model.frame[model.n - 1]) @ np.asarray(F, float)


def tool_pose(tool: ArrayLike | None, dtype: DTypeLike = float) -> NDArray[Any]:
    """A tool given as None, a point ``(3,)`` or a pose ``(4, 4)`` -> ``(4, 4)``."""
    if tool is None:
        return np.eye(4, dtype=dtype)
    T = np.asarray(tool)
    if T.dtype == object or T.dtype.kind not in "iuf" or not np.all(np.isfinite(T)):
        raise ValueError("tool must be a finite point (3,) or pose (4, 4) in the link frame")
    T = T.astype(dtype)
    if T.shape == (3,):
        out = np.eye(4, dtype=dtype)
        out[:3, 3] = T
        return out
    if T.shape != (4, 4) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
        raise ValueError(f"tool must be a point (3,) or a pose (4, 4) in the link frame, got shape {T.shape}")
    return T


def chunked(fn, *rows):
    """``fn(*rows)`` evaluated on column chunks of at most `CHUNK` states.

    ``rows`` are ``(..., N)`` arrays (or None); the results, ``(..., N)``, are
    joined along the last axis.  A `rne.numbers.Singular` raised for a chunk
    is raised again with the index of the state in the whole batch.
    """
    N, size = next(r.shape[-1] for r in rows if r is not None), CHUNK
    if N <= size:
        return fn(*rows)
    parts = []
    for s in range(0, N, size):
        try:
            parts.append(fn(*(None if r is None else r[..., s:s + size] for r in rows)))
        except Singular as err:
            raise Singular(s + (err.index or 0)) from None
    return np.concatenate(parts, axis=-1)


def stack(values, N, dtype):
    """Scalars (rows ``(N,)`` or plain numbers) -> an ``(len(values), N)`` array."""
    out = np.empty((len(values), N), dtype)
    for i, v in enumerate(values):
        out[i] = v
    return out
