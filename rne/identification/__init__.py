"""The torque regressor, the base parameters, identification and excitation design.

The equations of motion are linear in the inertial, armature and friction
parameters::

    tau = rnea(model, q, qd, qdd) = Y(q, qd, qdd) @ pi

with ``pi = parameters(model)`` (``p = 14 n`` entries, `rne.transform`): per
body ``m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` -- the inertia
about the origin of rne's joint frame {i}, in its axes (for DH and modified-DH
models the joint frame of the convention; for URDF models Pinocchio's joint
frame, turned so that the joint axis is z when the URDF axis is not) -- then
per joint the reflected armature, viscous, Coulomb (+) and Coulomb (-)
coefficients, named ``m0 ... Izz0, ..., Ia0, fv0, fc0+, fc0-, ...`` by the
0-based body and joint index (`parameter_names`).  `regressor` is the
Newton-Euler recursion itself run with the parameters as linear forms
(`rne.algorithms.regressor`), so it is exact to rounding, batched and
generated as a kernel like `rne.rnea`.

Not every parameter shows in the torques: `base_parameters` finds the
identifiable combinations numerically (Gautier's QR method); `excitation`
designs a periodic motion that excites them well (Swevers' finite Fourier
series, optimised for the condition number); `identify` estimates them from
measured motion by (weighted) least squares and, with ``physical=True``,
finds the best fit whose every body is a mass distribution (a semidefinite
program on the pseudo-inertias, ``pip install 'rne[identify]'``).

The decompositions run on one BLAS thread (`BLAS_THREADS`, with threadpoolctl):
faster at these sizes on the machines measured (`benchmarks/bench_identification.py`).
"""

from .base import BaseParameters, base_parameters
from .estimate import COND_WARNING, PRIOR_WEIGHT, ConditioningWarning, Identified, identify
from .excitation import Excitation, excitation
from .physical import pseudo_inertia
from .regressor import GROUPS, parameter_names, parameter_units, parameters, regressor

#: BLAS threads of the decompositions (QR, SVD, least squares, the semidefinite
#: program's factorizations where the solver uses the BLAS): 1 by default, for
#: speed (needs threadpoolctl, in the ``identify`` extra; without it the BLAS
#: runs as configured); None leaves the BLAS as configured.
BLAS_THREADS = 1

__all__ = ["parameters", "parameter_names", "parameter_units", "regressor", "BaseParameters", "base_parameters",
           "Identified", "identify", "ConditioningWarning", "Excitation", "excitation", "pseudo_inertia",
           "COND_WARNING", "PRIOR_WEIGHT", "GROUPS", "BLAS_THREADS"]
