"""The worked exercises of Craig's chapter 6, numeric and in closed form.

Each exercise of chapter 6 (6.1-6.20, the Programming Exercise "PE" and the
MATLAB exercises 6A, 6B, 6C) has an answer here: `report` returns it as
printable lines, as ``rne exercise ID`` prints it, and `EXERCISES` lists the
ids with their titles.  The functions behind the answers return arrays
(numeric exercises) or sympy matrices (closed forms), so that notebooks and
tests can check them against independent computations.

The closed forms need sympy (``pip install 'rne[symbolic]'``); it is imported
only by the functions that use it, so the numeric exercises run with NumPy and
SciPy alone.  The arms of the closed-form exercises are built by `symbolic_arm`;
where the book's figure is not reproduced, the geometry chosen is stated in
`ARMS` and in each answer; where the printed data leave a choice, the other
reading is `OTHER_READINGS` (``other=True``), and the answer shows it as a
remark.
"""

from .answers import EXERCISES, Exercise, listing, report
from .closed_forms import (ARMS, OTHER_READINGS, PE_VALUES, base_frame_6_6, cartesian_form, check_6_14, claimed_6_14,
                           closed_form, eq_6_60, example_6_5, numeric_model, skew_6_17, steps_6_15, symbolic_arm)
from .motion import (CRAIG3_I3, CRAIG3_TESTS, HANGING, MOTION_B_TIMES, ResolvedRate, conserved_6c, matlab_6a, matlab_6b,
                     matlab_6c, motion_b, one_link_6_12, programming_exercise, table_memory, verdicts)

__all__ = [
    "CRAIG3_TESTS", "HANGING", "programming_exercise", "verdicts", "conserved_6c", "MOTION_B_TIMES", "motion_b",
    "ResolvedRate", "matlab_6a", "matlab_6b", "matlab_6c", "table_memory", "one_link_6_12",
    "ARMS", "OTHER_READINGS", "symbolic_arm", "closed_form", "numeric_model", "cartesian_form", "base_frame_6_6",
    "claimed_6_14", "check_6_14", "steps_6_15", "skew_6_17", "example_6_5", "eq_6_60", "PE_VALUES", "CRAIG3_I3",
    "Exercise", "report", "EXERCISES", "listing",
]
