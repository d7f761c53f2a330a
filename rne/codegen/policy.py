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

Kinds with options (``fkine`` and ``jacobian``: the frame and the tool are
options, folded into the kernel) generate a kernel for a new set of options
only at its `WARMUP`-th call -- a one-off call of one of a humanoid's
hundred frames takes the reference path (about 0.3 ms) rather than pay the
kernel's generation (tens of ms); a controller's repeated call gets the
kernel (5-10 us on the Panda) from its third call on -- and at most
`MAX_VARIANTS` kernels per model and kind, so that a tool that changes at
every call does not generate a kernel at every call.  The default options
(the last link, the base axes) generate theirs at once, like the other kinds.
"""

from __future__ import annotations

from .kernels import LOOP

__all__ = ["use_kernel", "ROW_LIMIT", "MAX_PAIRS", "MAX_VARIANTS", "WARMUP"]

#: Kernel operations per joint up to which batches of more than `LOOP` states
#: take the kernel.
ROW_LIMIT = {"rnea": 160, "bias": 160, "gravity": 160, "mass": 250, "fd": 450, "fkine": 160, "jacobian": 250}

#: Kernels of one kind with different options per model (see above).
MAX_VARIANTS = 32

#: The call of a new set of options that generates its kernel (see above).
WARMUP = 3

#: Models with more (joint, ancestor) pairs than this take the reference path
#: when the caller lets `rne` choose (600: a chain of 34 joints).
MAX_PAIRS = 600


def use_kernel(store, kernel, kind=None, size=1, options=()):
    """Whether a call of ``size`` states runs through the model's kernel.

    Parameters
    ----------
    store : rne.codegen.cache.ModelKernels
    kernel : bool or None
        The caller's choice.
    kind : str, optional
        Needed for batches of more than `LOOP` states and for options.
    size : int
    options : tuple
        The kind's options (see `rne.algorithms.Kind`).
    """
    if kernel is not None:
        return bool(kernel)
    if store.pairs > MAX_PAIRS:
        return False
    if options and not store.has(kind, options):
        if store.count(kind, options) < WARMUP or len(store.variants(kind)) >= MAX_VARIANTS:
            return False
    if size <= LOOP or kind is None:
        return True
    return store.get(kind, options=options).ops <= ROW_LIMIT[kind] * store.n
