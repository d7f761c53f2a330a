"""The choice: which path a call takes.

``kernel=True`` always takes the model's kernel, ``kernel=False`` never (the
reference path: the algorithm itself on NumPy rows).  Left to `rne`
(``kernel=None``), the rule measured by ``benchmarks/bench_latency.py`` and on
random chains:

* models of more than `MAX_PAIRS` (joint, ancestor) pairs: the reference path,
  to spare the one-time cost of generating kernels that grow with the pairs
  (``mass`` and ``fd``: ``n^2 / 2`` on a chain);
* up to `rne.codegen.kernels.LOOP` states: the kernel, state by state on
  Python floats (one state: 50-200x faster than the reference path);
* more states: the kernel while it has at most `ROW_LIMIT[kind]` operations
  per joint.  Structured robots (z-axis joints, signed-permutation placements,
  principal-axis inertias; operations per joint of rnea / mass / fd: UR5
  71 / 48 / 131, Panda 113 / 68 / 222) stay below and run 2-3x faster than
  the reference path at every batch size; chains with fully general geometry
  and inertia tensors do not: there the two paths tie at a few hundred states
  and the reference path wins beyond.
"""

from __future__ import annotations

from .kernels import LOOP

__all__ = ["use_kernel", "ROW_LIMIT", "MAX_PAIRS"]

#: Kernel operations per joint up to which batches of more than `LOOP` states
#: take the kernel.
ROW_LIMIT = {"rnea": 160, "bias": 160, "gravity": 160, "mass": 250, "fd": 450}
#: The same rule for the kinds with external wrenches (fully general chains tie
#: at about 250 / 490 operations per joint for rnea / fd with f_ext) and for
#: the regressor, whose kernel beats the reference path (linear forms on rows)
#: 1.7-3x at any size measured (up to 740 operations per joint).
ROW_LIMIT.update({f"{kind}_{w}": limit for kind, limit in (("rnea", 220), ("fd", 480), ("wrench", 160))
                  for w in ("f_tool", "f_ext", "f_tool_f_ext")}, regressor=2000)

#: Models with more (joint, ancestor) pairs than this take the reference path
#: when the caller lets `rne` choose (600: a chain of 34 joints).
MAX_PAIRS = 600


def use_kernel(store, kernel, kind=None, size=1):
    """Whether a call of ``size`` states runs through the model's kernel.

    Parameters
    ----------
    store : rne.codegen.cache.ModelKernels
    kernel : bool or None
        The caller's choice.
    kind : str, optional
        Needed for batches of more than `LOOP` states.
    size : int
    """
    if kernel is not None:
        return bool(kernel)
    if store.pairs > MAX_PAIRS:
        return False
    if size <= LOOP or kind is None:
        return True
    return store.get(kind).ops <= ROW_LIMIT[kind] * store.n
