"""rne: robot manipulator dynamics by the recursive Newton-Euler algorithm."""

from __future__ import annotations

from types import ModuleType

from . import inertia, models
from .cartesian import cartesian_dynamics
from .dynamics import (
    bias_torques,
    coriolis_matrix,
    energy,
    forward_dynamics,
    friction_torques,
    gravity_torques,
    mass_matrix,
    rnea,
)
from .derivatives import forward_dynamics_derivatives, rnea_derivatives
from .identification import (BaseParameters, ConditioningWarning, Excitation, Identified, base_parameters, excitation,
                             identify, parameter_names, parameters, pseudo_inertia, regressor)
from .simulation import CoulombWarning, LimitError, StabilityWarning, Trajectory, simulate, update
from .simulation.linearize import linearize
from . import runtime
from .runtime import compile
from .kinematics import fkine, jacobian, jacobian_dot, link_kinematics
from .model import Link, Model
from .jit import jit
from ._version import __version__

#: Submodules imported on first access, so ``import rne; rne.plot.joints(...)``
#: works without importing matplotlib (or the exercises, or dask) up front.
_LAZY_SUBMODULES = ("distributed", "exercises", "plot", "symbolic", "urdf", "view")


def __getattr__(name: str) -> ModuleType:
    if name in _LAZY_SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Link",
    "Model",
    "inertia",
    "models",
    "runtime",
    "rnea",
    "compile",
    "mass_matrix",
    "bias_torques",
    "gravity_torques",
    "coriolis_matrix",
    "friction_torques",
    "forward_dynamics",
    "energy",
    "rnea_derivatives",
    "forward_dynamics_derivatives",
    "linearize",
    "fkine",
    "jacobian",
    "jacobian_dot",
    "link_kinematics",
    "cartesian_dynamics",
    "update",
    "simulate",
    "Trajectory",
    "StabilityWarning",
    "LimitError",
    "jit",
    "parameters",
    "parameter_names",
    "regressor",
    "base_parameters",
    "BaseParameters",
    "identify",
    "Identified",
    "ConditioningWarning",
    "excitation",
    "Excitation",
    "pseudo_inertia",
    "CoulombWarning",
    "__version__",
]
