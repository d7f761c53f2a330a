"""The type aliases of rne's annotations (``numpy.typing`` spelled shortly)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Literal, TypeAlias, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    import sympy

#: A floating-point array: float64 by default, float32 where the input was float32.
FloatArray: TypeAlias = NDArray[np.floating[Any]]

#: A link frame: None (the last link), a frame number ``0..n`` or a link or frame name.
LinkRef: TypeAlias = Union[int, str, None]

#: The axes a Jacobian or Cartesian quantity is written in: the base, the tool, or a link frame.
Frame: TypeAlias = Union[Literal["base", "tool"], int, str]

#: A simulation input (the joint torques, ``f_tool``, ``f_ext``): None (zero), a constant array, or a function of
#: the state, ``torque(t, q, qd) -> tau``.
Torque: TypeAlias = Union[ArrayLike, Callable[[float, NDArray[Any], NDArray[Any]], ArrayLike], None]

#: A number, or a sympy expression where `rne.symbolic` takes symbols.
Real: TypeAlias = Union[float, "sympy.Expr"]

#: A 3x3 inertia tensor: an array, or a sympy Matrix when built from symbols.
Tensor3: TypeAlias = Union[NDArray[np.float64], "sympy.Matrix"]
