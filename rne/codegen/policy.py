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

The derivative kinds (``rnea_derivatives``, ``fd_derivatives``: forward-mode
dual numbers, one derivative per (joint, ancestor) pair and direction) have
kernels that grow with the pairs times the joints; models beyond
`MAX_PAIRS_DIRECTIONS` take their reference path (talos, 156 pairs x 32
joints, is generated in about 3 s; tiago, 461 x 48, would take 20 s).

Kinds with options (``fkine`` and ``jacobian``: the frame and the tool are
options, folded into the kernel) generate a kernel for a new set of options
only at its `WARMUP`-th call -- a one-off call of one of a humanoid's
hundred frames takes the reference path (about 0.3 ms) rather than pay the
kernel's generation (tens of ms); a controller's repeated call gets the
kernel (5-10 us on the Panda) from its third call on -- and at most
`MAX_VARIANTS` kernels per model and kind, so that a tool that changes at
every call does not generate a kernel at every call.  The default options
(the last link, the base axes) generate theirs at once, like the other kinds.

The compiled tier (numba) compiles a kernel, or a simulation's step, once
the time its pure path has taken reaches the estimated compile time
(`pays`, the ski-rental rule), and loads one from the disk cache at once.
That time is measured by `clock` (`Meter`: each batch, each run of
`rne.codegen.cache.PROMOTE_EVERY` one-state calls, each pure simulation run,
its loop and callback included); the call at hand is priced at the rate
measured so far, so that one large first batch compiles at once.
"""

from __future__ import annotations

import os
import time
import warnings

from .kernels import LOOP

__all__ = ["use_kernel", "ROW_LIMIT", "PARALLEL_OPS", "THREAD_OPS", "LANES_THREAD_FACTOR", "LANES_MIN", "lanes_pay",
           "MAX_PAIRS", "MAX_PAIRS_DIRECTIONS", "MAX_VARIANTS", "WARMUP",
           "BACKEND", "pays", "compile_cost", "Meter", "clock"]

#: Kernel operations per joint up to which batches of more than `LOOP` states
#: take the kernel.
ROW_LIMIT = {"rnea": 160, "bias": 160, "rigid_bias": 160, "gravity": 160, "mass": 250, "fd": 450,
             "rnea_derivatives": 2500, "fd_derivatives": 2500, "fkine": 160, "jacobian": 250}
#: The same rule for the kinds with external wrenches (fully general chains tie
#: at about 250 / 490 operations per joint for rnea / fd with f_ext) and for
#: the regressor, whose kernel beats the reference path (linear forms on rows)
#: 1.7-3x at any size measured (up to 740 operations per joint).
ROW_LIMIT.update({f"{kind}_{w}": limit for kind, limit in (("rnea", 220), ("fd", 480), ("wrench", 160))
                  for w in ("f_tool", "f_ext", "f_tool_f_ext")}, regressor=2000)

#: Batches of at least this many operations (states times kernel operations)
#: take the compiled tier's batch path (`rne.engine.run_compiled`); smaller
#: ones the one-state entry point, state after state.
PARALLEL_OPS = 200_000

#: Compiled batches of at least this many operations run over all cores, one
#: slice per thread (`rne.engine.run_compiled`, `rne.codegen.compiled.over_cores`);
#: smaller ones on one core.  Waking
#: a second thread costs tens of microseconds on a shared machine (measured on
#: 2 cores: a UR5 ``rnea`` batch of 1000 states, 0.42 M operations, was slower on
#: two threads than on one); the vectorized form, about four times faster per
#: operation, pays from `LANES_THREAD_FACTOR` times as many.
THREAD_OPS = 2_000_000
LANES_THREAD_FACTOR = 4

#: Kernels of one kind with different options per model (see above).
MAX_VARIANTS = 32

#: The call of a new set of options that generates its kernel (see above).
WARMUP = 3

#: Models with more (joint, ancestor) pairs than this take the reference path
#: when the caller lets `rne` choose (600: a chain of 34 joints).
MAX_PAIRS = 600

#: Models with more (joint, ancestor) pairs times joints than this take the
#: reference path of the derivative kinds when the caller lets `rne` choose.
MAX_PAIRS_DIRECTIONS = 5000
DERIVATIVES = ("rnea_derivatives", "fd_derivatives")


def use_kernel(kernel, kind=None, size=1, *, pairs, n, generated=True, uses=None, variants=0, ops=None):
    """Whether a call of ``size`` states runs through the model's kernel: the rule above, on numbers.

    `rne.codegen.cache.ModelKernels.takes_kernel` asks it with a model's
    numbers; nothing here reads a model or its kernels.

    Parameters
    ----------
    kernel : bool or None
        The caller's choice.
    kind : str, optional
        Needed for batches of more than `LOOP` states and for options.
    size : int
    pairs, n : int
        The model's (joint, ancestor) pairs and joints.
    generated : bool
        The kind's kernel for the call's options exists (always, without options).
    uses : callable, optional
        ``uses() -> int``: counts this call of a new set of options, returns
        the calls so far (asked only where `WARMUP` decides).
    variants : int
        Kernels of the kind generated so far with other options.
    ops : callable, optional
        ``ops() -> int``: the kernel's operations (asked only for batches of
        more than `LOOP` states).
    """
    if kernel is not None:
        return bool(kernel)
    if pairs > MAX_PAIRS or (kind in DERIVATIVES and pairs * n > MAX_PAIRS_DIRECTIONS):
        return False
    if not generated and (uses() < WARMUP or variants >= MAX_VARIANTS):
        return False
    if size <= LOOP or kind is None:
        return True
    return ops() <= ROW_LIMIT[kind] * n


# ------------------------------------------------------------------ the compiled tier
def _backend():
    value = os.environ.get("RNE_BACKEND", "auto").strip().lower() or "auto"
    if value not in ("auto", "numpy", "numba"):
        warnings.warn(f"RNE_BACKEND={value!r} is not one of 'auto', 'numpy', 'numba'; using 'auto'", stacklevel=2)
        return "auto"
    return value


#: ``RNE_BACKEND``, read once at import: ``'numpy'`` never compiles (the pure
#: NumPy / Python-float path), ``'numba'`` compiles every kernel on first use,
#: ``'auto'`` (default) compiles where it pays (`pays`).
BACKEND = _backend()

#: Estimated cost of compiling a kernel [s]: a fixed part plus a part per
#: operation (measured: UR5 rnea, 424 operations, 0.25 s; the 44-joint
#: Talos's forward dynamics, 14,200 operations, 1.7 s), and importing numba
#: the first time (0.5 s).
COMPILE_BASE, COMPILE_PER_OP, NUMBA_IMPORT = 0.25, 1e-4, 0.5

#: The pure path's time per operation and state before any measurement [s] (`Meter`'s prior): Python
#: floats (one state), NumPy rows (a batch).
PURE_PER_OP = {"floats": 15e-9, "rows": 1.2e-9}


#: Compiled batches of at least this many states take the kernel's vectorized form
#: (`rne.codegen.compiled.Compiled.lanes`) once it is compiled, smaller ones the scalar batch form.
#: Measured with ``benchmarks/bench_roofline.py --crossover`` (both forms called directly, interleaved,
#: UR5 rnea on the shared 2-core AMD EPYC of benchmarks/results/roofline.md): 8 states 1.08 us against
#: 1.42 us, 9 states 1.82 against 1.59 (a partial block is padded to a whole one), then the vectorized
#: form ahead at every size measured from 16 states on (1.75x at 16, 2.5-3.5x at 64 and 256).
#: (Public calls of up to `PARALLEL_OPS` operations reach neither: the one-state entry point runs
#: them state by state, cheaper than the checked batch path's tens of microseconds of Python.)
LANES_MIN = 16

#: Estimated cost of compiling a kernel's vectorized form [s]: a fixed part plus a part per operation
#: (measured by ``benchmarks/bench_roofline.py``: UR5 rnea, 424 operations, 2-7 s on a loaded 2-core
#: machine); the share of a scalar batch's time the vectorized form saves (it takes about a third of
#: it); and the scalar batch form's time per operation and state before any measurement [s] (`Meter`'s
#: prior: about 0.28 ns).
LANES_BASE, LANES_PER_OP, LANES_SAVE, SCALAR_PER_OP = 2.0, 1e-3, 2 / 3, 0.28e-9


def lanes_pay(saved, ops, on_disk):
    """Whether to compile (or load) a kernel's vectorized form now: the ski-rental rule of `pays`.

    Parameters
    ----------
    saved : float
        Seconds the vectorized form would have saved on the batches so far, this one included:
        `LANES_SAVE` of the scalar form's time on them (measured; the batch at hand's expected,
        `Meter.expected`).
    ops : int
        The kernel's operations.
    on_disk : bool
        Its machine code is in the disk cache.
    """
    return on_disk or saved >= LANES_BASE + LANES_PER_OP * ops


#: The clock the policy's measurements read, in seconds (`Meter`; a test may put a clock of its own here).
clock = time.perf_counter


class Meter:
    """What the slower path of one choice has cost so far, measured: the policy's numbers for `pays`.

    Each pure-path run of a kernel kind (per model, dtype, gravity and
    options: its batches and its one-state calls), and of a simulation loop
    (per model, method and torque), adds the seconds it took by `clock` --
    the interpreted loop and the torque callback included.  Runs that give
    their work (states times operations, or arms times steps times stages)
    also set the rate at which `expected` prices the work of the call at
    hand; before any such run, ``prior`` seconds per unit of work.

    Attributes
    ----------
    seconds : float
        Seconds measured on the slower path.
    runs : int
        Runs measured.
    """

    __slots__ = ("seconds", "runs", "prior", "_priced", "_work")

    def __init__(self, prior):
        self.seconds, self.runs, self.prior, self._priced, self._work = 0.0, 0, prior, 0.0, 0.0

    def add(self, seconds, work=None, runs=1):
        """Count ``runs`` measured runs (one, or a count of one-state calls): ``seconds`` by `clock`, doing ``work``."""
        self.seconds += seconds
        self.runs += runs
        if work:
            self._priced += seconds
            self._work += work

    def expected(self, work=0.0):
        """The seconds measured so far plus what ``work`` more will cost at the rate measured (else ``prior``)."""
        rate = self._priced / self._work if self._work > 0 and self._priced > 0 else self.prior
        return self.seconds + work * rate


def compile_cost(ops, numba_loaded):
    """Estimated seconds to compile a kernel of ``ops`` operations."""
    return COMPILE_BASE + COMPILE_PER_OP * ops + (0 if numba_loaded else NUMBA_IMPORT)


def pays(spent, ops, numba_loaded, on_disk):
    """Whether to compile (or load) a kernel now.

    Loading from the disk cache always pays; with ``RNE_BACKEND=numba``
    everything is compiled; otherwise a kernel is compiled once the time
    already spent on its pure path reaches the compile time (the
    ski-rental rule: never more than twice the better choice in hindsight,
    and a small job never waits on the compiler).

    Parameters
    ----------
    spent : float
        Seconds spent on the pure path, measured, and those the call at hand
        is expected to take (`Meter.expected`).
    ops : int
    numba_loaded : bool
    on_disk : bool
        A compiled kernel is in the disk cache.
    """
    if BACKEND == "numpy":
        return False
    if on_disk or BACKEND == "numba":
        return True
    return spent >= compile_cost(ops, numba_loaded)
