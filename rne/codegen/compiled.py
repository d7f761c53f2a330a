"""The compiled tier: a kernel's graph as machine code, through numba (``pip install 'rne[fast]'``).

A kernel's traced graph (`rne.codegen.trace`) is lowered to LLVM IR inside
numba intrinsics (`rne.codegen.llvm`), so numba's compiler only types a
few-line wrapper and LLVM compiles the straight-line body directly: the
44-joint Talos's forward dynamics (14,000 operations) compiles in under two
seconds, where writing it as Python source for numba's front end takes
minutes.  The arithmetic is the Python-float kernel's, operation for
operation; only the sines and cosines of the joint angles are the tier's own
(`rne.codegen.llvm.sincos`, within 2 units in the last place of the
library's), so results agree with the pure path to about 1e-15 relative, not
to the last bit.

Each kernel becomes a small generated module (`rne.codegen.modules`: one
state, batches state by state, batches vectorized across states, a C entry);
`compile_kernel` loads it and `Compiled` holds its machine code.

Compile cost is handled like a real tool:

* the modules and numba's machine code are cached on disk, keyed by the
  model's content, the kind, its options, the dtype, the source of the whole
  package and the versions of Python, NumPy, numba and llvmlite (`digest`;
  a model's name is not part of it and never enters the generated text), so
  a second process loads them without compiling: `rne.codegen.diskcache`
  (private, verified against a manifest of digests, bounded);
* batches go over the cores on Python threads (`over_cores`), which a
  child forked by ``multiprocessing`` starts anew: its batches stay parallel.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
from pathlib import Path

import numpy as np

from . import modules
from .diskcache import LOCK, CacheWarning, cache_dir, load_module, on_disk, seal
# the simulations' generated steps and loops reach these three through this module
from .llvm import intrinsic as intrinsic, lanes_intrinsic as lanes_intrinsic
from .modules import register as register

__all__ = ["available", "loaded", "on_disk", "cache_dir", "Compiled", "compile_kernel", "load_module", "CacheWarning",
           "digest", "over_cores"]

#: Parallel batches go one at a time (two would share the same cores); a batch that finds it taken runs serially.
PARALLEL_LOCK = threading.Lock()
_POOL = []


def _forked():
    _POOL.clear()                      # the parent's threads are not in the child: a pool of its own on first use


def pool():
    """The thread pool batches run on (`over_cores`, the simulations' ensembles): one thread per core, started on
    first use, anew in a forked child."""
    if not _POOL:
        from concurrent.futures import ThreadPoolExecutor

        _POOL.append(ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="rne-batch"))
    return _POOL[0]


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forked)


def available():
    """numba is importable (the ``fast`` extra is installed)."""
    return importlib.util.find_spec("numba") is not None


def loaded():
    """numba is imported in this process (compiling no longer pays its import)."""
    return "numba" in sys.modules


def _source_version(root=None):
    """A hash of everything that shapes generated code: every source file of the package and the tools' versions.

    The whole installed package is hashed (``rne/**/*.py``, in path order,
    each file's path and bytes), not a list of the modules believed to take
    part: a kernel, a simulation step or a loop is generated from the
    algorithms, the tracer, the emitter, the integrators' tableaux, the
    transforms and the model, and any of them may change in an upgrade.
    Python's, NumPy's, numba's and llvmlite's versions complete the key.
    """
    root = Path(root or Path(__file__).resolve().parents[1])
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    import llvmlite
    import numba

    h.update(f"{sys.version} numpy {np.__version__} numba {numba.__version__} "
             f"llvmlite {llvmlite.__version__}".encode())
    return h.hexdigest()


_VERSION = []


def code_version():
    """A hash of the package's source and the versions of Python, NumPy, numba and llvmlite: part of every cache key."""
    if not _VERSION:
        _VERSION.append(_source_version())
    return _VERSION[0]


def digest(constants, kind, dtype, gravity, options):
    """The cache key of a kernel: the model's numbers, the kind, its options, dtype, code version."""
    text = repr((constants, kind, np.dtype(dtype).str, gravity, options, code_version()))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class Compiled:
    """One kernel as machine code.

    Attributes
    ----------
    one : callable
        ``one(*arrays, out) -> bool``: one state, the results written into
        ``out``; TypeError for anything but 1-D arrays of the kernel's dtype,
        False for arrays of the wrong size, a non-finite input or a vanishing
        pivot.  (Allocating ``out`` in Python is cheaper than returning a new
        array from compiled code.)
    one_checked : callable
        The same machine code called without numba's type dispatch (0.15 us
        less per call): the caller must pass 1-D arrays of the kernel's
        dtype, nothing else.
    few_checked : callable
        ``few_checked(*arrays, out) -> bool``: `one` over the rows of 2-D
        arrays ``(N, size)`` (any layout), results into ``out`` ``(N,
        nout)``; False for any row `one` refuses or a mismatch in ``N``;
        without type dispatch, as `one_checked`.
    scalar_rows : callable
        ``scalar_rows(*states, out) -> int``: a batch state by state, each
        input ``(N, size)`` (gravity, when an input, ``(3,)``), results into
        ``out`` ``(N, nout)``; the first state whose pivot vanished, or -1.
        (`rows` and `rows_parallel` are methods: a batch through this or the
        vectorized `lanes`.)
    c_one : numba CFunc or None
        ``int c_one(double **inputs, double *out)``: `one` for C callers,
        0 also for a result that overflowed (not finite); its address
        ``c_one.address`` (float64 kernels; None for float32).
    sizes : tuple of int
        The number of scalars of each input.
    cached : bool
        Loaded from or written to the disk cache (else compiled in memory).
    """

    def __init__(self, module, cached, sizes):
        self.module, self.cached, self.sizes = module, cached, tuple(sizes)
        self.c_one = getattr(module, "c_one", None)
        self.one = module.one
        # the machine code behind the dispatchers, without their type resolution: only for callers that
        # have checked the arguments themselves (float64 arrays of the right dimension)
        self.one_checked = machine_code(module.one)
        self.key = module.__name__.removeprefix("rne_kernel_")
        self.ops, self._few, self._rows, self._lanes, self._scalar = 0, None, None, None, None
        self._lock = threading.Lock()

    @property
    def few_checked(self):
        """See the class docstring; compiled (or loaded) at its first use."""
        if self._few is None:
            self._few = self._lazy(self.module.few, self.module.FEW_SIG)
        return self._few

    @property
    def scalar_rows(self):
        """See the class docstring; compiled (or loaded) at its first use."""
        if self._rows is None:
            self._rows = self._lazy(self.module.rows, self.module.ROWS_SIG)
        return self._rows

    def compile_all(self):
        """Compile (or load) the batch form `rows` now too (not the vectorized `lanes`): `rne.compile`."""
        return self.scalar_rows

    def rows(self, *arrays):
        """A batch, ``rows(*states, out) -> int``: `lanes` from `rne.codegen.policy.LANES_MIN` states on, where
        it has paid its compile (`rne.codegen.policy.lanes_pay`), else `scalar_rows`."""
        if arrays[-1].shape[0] >= LANES_MIN() and self.use_lanes(arrays[-1].shape[0]):
            return self.lanes(*arrays)
        return self._timed(self.scalar_rows, arrays)

    def _timed(self, run, arrays):
        """``run(*arrays)`` on the scalar form, its time measured towards the vectorized form (`use_lanes`)."""
        if self._lanes is not None or arrays[-1].shape[0] < LANES_MIN():
            return run(*arrays)
        from . import policy

        began = policy.clock()
        bad = run(*arrays)
        self.scalar_meter().add(policy.clock() - began, arrays[-1].shape[0] * self.ops)
        return bad

    def scalar_meter(self):
        """The `rne.codegen.policy.Meter` of the scalar batch form's time on batches the vectorized form could
        have taken (work: states times operations)."""
        if self._scalar is None:
            from . import policy

            self._scalar = policy.Meter(policy.SCALAR_PER_OP)
        return self._scalar

    def has_lanes(self):
        """Whether the vectorized form is compiled (or loaded) in this process."""
        return self._lanes is not None

    def use_lanes(self, N):
        """Whether a batch of ``N`` states takes the vectorized form: compiled, or compiling it pays now."""
        if self._lanes is not None:
            return True
        from . import policy

        saved = policy.LANES_SAVE * self.scalar_meter().expected(N * self.ops)
        if not policy.lanes_pay(saved, self.ops, _in_numba_cache(self.module.lanes)):
            return False
        self.lanes_compile()
        return True

    def lanes_compile(self):
        """Compile (or load) the vectorized form now; returns the seconds it took."""
        import time

        start = time.perf_counter()
        if self._lanes is None:
            self._lanes = self._lazy(self.module.lanes, self.module.ROWS_SIG)
        return time.perf_counter() - start

    def rows_parallel(self, *arrays):
        """`rows` over the cores (the caller, `rne.engine.run_compiled`, sends batches of at least
        `rne.codegen.policy.THREAD_OPS` operations): `scalar_rows` in slices, one thread each (`over_cores`), or
        `lanes_parallel` where `rows` takes `lanes` -- on one core below `rne.codegen.policy.LANES_THREAD_FACTOR`
        times that work, the vectorized form being about as many times faster per operation."""
        from . import policy

        N = arrays[-1].shape[0]
        if N >= LANES_MIN() and self.use_lanes(N):
            if N * max(self.ops, 1) < policy.THREAD_OPS * policy.LANES_THREAD_FACTOR:
                return self.lanes(*arrays)
            return self.lanes_parallel(*arrays)
        return self._timed(lambda *a: over_cores(self.scalar_rows, a, 1), arrays)

    def lanes(self, *arrays):
        """`rows` vectorized across states: `rne.codegen.modules.WIDTH` states per instruction
        (the `rne.codegen.llvm.lanes_intrinsic` form).

        The same arguments and result as `rows`; the results agree with it to
        rounding (fused multiply-adds), the state named for a vanishing pivot
        is the same.  Compiled on first use (the types of `rows`), after
        which the cache entry is sealed anew.
        """
        if self._lanes is None:
            self.lanes_compile()
        return self._lanes(*arrays)

    def lanes_parallel(self, *arrays):
        """`lanes` over the cores: slices of whole blocks of `rne.codegen.modules.WIDTH` states, one thread each
        (`over_cores`)."""
        if self._lanes is None:
            self.lanes_compile()
        return over_cores(self._lanes, arrays, self.module.W)

    def _lazy(self, dispatcher, signature):
        """Compile (or load from numba's cache beside the module) ``dispatcher`` for ``signature``, once, and
        seal the cache entry anew if that added machine code to it."""
        with self._lock:
            fresh = not dispatcher.signatures
            if fresh:
                dispatcher.compile(signature)
                seal(self.key)
            return machine_code(dispatcher)


def over_cores(rows, arrays, block):
    """``rows(*arrays)`` over the cores: the batch cut into one slice per thread, each on a thread of its own.

    Parameters
    ----------
    rows : callable
        ``rows(*states, out) -> int``, machine code that releases the GIL
        (`Compiled.scalar_rows`, `Compiled.lanes`): the first state whose
        pivot vanished, or -1.
    arrays : sequence of ndarray
        The states ``(N, k)`` (an input shared by the batch, gravity, 1-D),
        then ``out`` ``(N, size)``, all C-contiguous.
    block : int
        Slices hold whole multiples of ``block`` states (the vectorized
        form's width): only the last has a partial block.

    Returns
    -------
    int
        The first state whose pivot vanished, or -1 (as ``rows``).

    Notes
    -----
    Python threads (`numba.get_num_threads` of them), not a numba
    ``prange``: a parallel loop compiles the kernel's body once more (over
    the vectorized body, three to four times its own compile), and
    numba's OpenMP threads do not survive a ``fork``; a forked child starts
    threads of its own.
    """
    from numba import get_num_threads

    N = arrays[-1].shape[0]
    step = -(-max(N, 1) // max(get_num_threads(), 1))
    step = -(-step // block) * block

    def part(start):
        stop = min(start + step, N)
        bad = rows(*(x[start:stop] if x.ndim == 2 else x for x in arrays[:-1]), arrays[-1][start:stop])
        return bad if bad < 0 else start + bad

    starts = range(0, N, step)
    if len(starts) < 2:
        return part(0)
    rest = [pool().submit(part, start) for start in starts[1:]]
    found = [part(0)] + [task.result() for task in rest]
    return next((bad for bad in found if bad >= 0), -1)


def LANES_MIN():
    """`rne.codegen.policy.LANES_MIN`, read at the call (a test or benchmark may move it)."""
    from . import policy

    return policy.LANES_MIN


def _in_numba_cache(dispatcher):
    """Whether numba's disk cache holds machine code of ``dispatcher`` (loading it then costs milliseconds)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).exists()
    except (AttributeError, TypeError):
        return False


def machine_code(dispatcher):
    """A numba dispatcher's compiled function without its type dispatch (0.15 us less per call), else itself.

    Reads numba internals (``overloads[signature].entry_point``; ``disable_compile``, after which other
    argument types raise TypeError); where a numba release has renamed them, the dispatcher itself serves,
    with one `rne.codegen.entry.InternalsWarning`.
    """
    try:
        dispatcher.disable_compile()
        return _internal_entry_point(dispatcher)
    except (AttributeError, KeyError, IndexError, TypeError) as err:
        _warn_internals(f"numba's dispatcher internals are not as expected ({err!r}); compiled calls go "
                        "through numba's public dispatch")
        return dispatcher


def _internal_entry_point(dispatcher):
    return dispatcher.overloads[dispatcher.signatures[0]].entry_point


_WARNED_INTERNALS = []


def _warn_internals(message):
    if not _WARNED_INTERNALS:
        import warnings

        from .entry import InternalsWarning

        _WARNED_INTERNALS.append(message)
        warnings.warn(message, InternalsWarning, stacklevel=3)


def compile_kernel(kernel, key, per_state, sizes, dtype, label):
    """Compile (or load from the cache) a `rne.codegen.kernels.Kernel`.

    Parameters
    ----------
    kernel : Kernel
        Its graph is traced only if numba has to compile.
    key : str
        Its `digest`.
    per_state : list of bool
        Per input group: one value per state (True) or shared by the batch
        (gravity, False).
    sizes : list of int
        Per input group, its number of scalars.
    dtype : numpy dtype
        float64 or float32.
    label : str
        What the kernel is (kind and model), for messages only: it never
        enters the generated text (a model's name is data, not code).

    Returns
    -------
    Compiled
    """
    build = lambda: (kernel.graph, kernel.outputs, kernel.signature, None)     # noqa: E731
    with LOCK:
        module, cached = modules.load(key, build, modules.source(key, dtype, kernel.size, per_state, sizes))
        compiled = Compiled(module, cached, sizes)
        compiled.label, compiled.ops = label, kernel.ops
        return compiled
