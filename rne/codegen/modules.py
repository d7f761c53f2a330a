"""The compiled tier's generated modules: their source, and the registry of those loaded in this process.

Each kernel becomes a small generated module (`source`, from `_MODULE`) with

* ``state`` -- one state: arrays in, the results written into ``out``;
  False when a pivot of the mass matrix vanished; compiled where a batch
  form or a simulation step first calls it;
* ``one`` -- one state, checked finite, results written into ``out``;
* ``c_one`` -- ``one`` behind a C signature (float64 only), for the one-call
  entry point `rne.codegen.entry`, 0 also for a result that is not finite;
* ``few`` -- ``one`` over a few states, for numba's dispatch where the entry
  point is off; compiled on first use;
* ``rows`` -- a batch laid out state by state ``(N, k)`` (the user's own
  layout, no transposes); over the cores in slices, one thread each
  (`rne.codegen.compiled.over_cores`); compiled on first use (a model's
  one-state calls never need it);
* ``lanes`` -- the same batch vectorized across states:
  the graph emitted once more on LLVM vectors
  (`rne.codegen.llvm.lanes_intrinsic`), `WIDTH` states per instruction,
  branch-free (a vanishing pivot is a bit per state reported after the
  block), additions and multiplications fused; compiled on first use, where
  the batches seen have paid for it (`rne.codegen.policy.lanes_pay`); over
  the cores as ``rows``.

The bodies are numba intrinsics (`rne.codegen.llvm`) that generate their
code from a graph registered here (`register`, `built`) only when numba
compiles; `load` imports a module (`rne.codegen.diskcache`), counted against
`MAX_MODULES`, and `release` drops those no live model uses.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

from .diskcache import LOCK, CacheWarning, env_count, load_module

__all__ = ["WIDTH", "MAX_MODULES", "source", "load", "register", "built", "release", "room"]

#: Graph builders of the kernels being compiled in this process, by digest.
_GRAPHS = {}

#: States per vector instruction of the `lanes` form, by dtype: two 256-bit registers (AVX2) of float64
#: lanes -- two independent vectors per operation hide the latency of the fused multiply-adds -- or one of
#: float32 lanes.  Measured on the UR5's kernels: 16 float64 lanes were 25-60 % slower and 4 no faster
#: (forward dynamics slower); 16 float32 lanes 5-15 % slower than 8.
WIDTH = {"float64": 8, "float32": 8}

#: The most generated modules the default policy loads into one process (``RNE_MAX_MODULES``).  numba
#: keeps a module's machine code for the life of the process (about 7 MiB a kernel, also after its model
#: is dropped), so beyond this the policy compiles nothing more and the pure path serves, with one
#: `CacheWarning`; `rne.compile`, ``RNE_BACKEND=numba`` and the simulations' loops are not bounded.
MAX_MODULES = env_count("RNE_MAX_MODULES", 256)


def room():
    """Whether the default policy may load another generated module into this process (`MAX_MODULES`)."""
    if _LOADED[0] < MAX_MODULES:
        return True
    if not _LOADED[1]:
        _LOADED[1] = True
        warnings.warn(f"rne has loaded {MAX_MODULES} compiled modules in this process (RNE_MAX_MODULES); "
                      "further kernels take the pure path unless compiled explicitly (rne.compile)",
                      CacheWarning, stacklevel=4)
    return False


_LOADED = [0, False]                                     # modules loaded by `load`, warned


def release(names):
    """Drop generated modules from ``sys.modules`` (their graphs too): no live model uses them any more.

    The disk cache keeps them: a later model of the same numbers loads them
    again in milliseconds.  (`rne.codegen.cache` calls it when a model is
    dropped, with the modules no other live model uses.)
    """
    with LOCK:
        for name in names:
            sys.modules.pop(name, None)
            _GRAPHS.pop(name.removeprefix("rne_kernel_"), None)


def register(key, build):
    """Register the graph builder of a generated module: ``build() -> (graph, outputs, signature, callees)``."""
    _GRAPHS[key] = build


def built(key):
    """The ``(graph, outputs, signature, callees)`` of the module registered under ``key``, built now."""
    return _GRAPHS[key]()


def load(key, build, text):
    """Register ``build`` under ``key`` and import the module (`rne.codegen.diskcache.load_module`).

    A module not yet in this process counts against `MAX_MODULES` (`room`).

    Parameters
    ----------
    key : str
        The module's digest.
    build : callable
        Its graph builder (`register`).
    text : callable
        ``text(cache) -> str``, the module's source (`source`).

    Returns
    -------
    module, cached : the module, and whether it came from (or went to) the disk cache.
    """
    with LOCK:
        register(key, build)
        fresh = f"rne_kernel_{key}" not in sys.modules
        module, cached = load_module(key, text)
        _LOADED[0] += fresh
        return module, cached


# ------------------------------------------------------------------ the generated module
_MODULE = '''"""rne compiled kernel {key}.  Generated; safe to delete."""
import numpy as np
from numba import njit, cfunc, carray, boolean, int32, int64, {ty}
from numba.types import CPointer
from rne.codegen.llvm import intrinsic, lanes_intrinsic

_k = intrinsic("{key}", {ninputs})
_v = lanes_intrinsic("{key}", {ninputs}, {width})
W = {width}
A, A2, M = {ty}[:], {ty}[:, :], {ty}[:, ::1]


@njit(cache={cache}, nogil=True)
def state({state_args}, out):
    return _k({state_args}, out)


@njit(boolean({state_types}, A), cache={cache}, nogil=True)
def one({state_args}, out):
{checks}    return _k({state_args}, out)


#: `few` and `rows` are compiled at their first use, for these types (`rne.codegen.compiled.Compiled`):
#: most models' one-state calls never need them.
FEW_SIG, ROWS_SIG = boolean({few_types}, M), int64({rows_types}, M)


@njit(cache={cache}, nogil=True)
def few({rows_args}, OUT):
{few_checks}    for j in range(OUT.shape[0]):
        if not one({rows_each}, OUT[j]):
            return False
    return True


@njit(cache={cache}, nogil=True)
def rows({rows_args}, OUT):
    for j in range(OUT.shape[0]):
        if not state({rows_each}, OUT[j]):
            return j
    return -1


@njit(cache={cache}, nogil=True)
def _first(failed, j):
    while not failed & 1:
        failed >>= 1
        j += 1
    return j


@njit(cache={cache}, nogil=True)
def _blocks({rows_args}, OUT):
    """The whole blocks of W states: the first with a vanishing pivot and its bits (its far states through the
    scalar kernel first), else (the end of the whole blocks, 0)."""
    stop = OUT.shape[0] - OUT.shape[0] % W
    for j in range(0, stop, W):
        failed = _v({rows_args}, OUT, j)
        if failed >> W:
            failed = _far({rows_args}, OUT, j, failed)
        if failed:
            return j, failed
    return stop, 0


@njit(cache={cache}, nogil=True)
def _tail({rows_args}, OUT, j):
    """The last, partial block from j, through copies padded to W states: its pivot bits."""
    n = OUT.shape[0] - j
{tail_copies}    Y = np.empty((W, OUT.shape[1]), OUT.dtype)
    failed = _blocks({lane_args}, Y)[1]
    for lane in range(n):
        for i in range(OUT.shape[1]):
            OUT[j + lane, i] = Y[lane, i]
    return failed & ((1 << n) - 1)


@njit(cache={cache}, nogil=True)
def _far({rows_args}, OUT, j, failed):
    """The states of a block with a far joint angle through the scalar kernel: the block's pivot bits."""
    far = failed >> W
    failed &= (1 << W) - 1
    for lane in range(W):
        if far >> lane & 1:
            at = j + lane
            if state({rows_at}, OUT[at]):
                failed &= ~(1 << lane)
            else:
                failed |= 1 << lane
    return failed


@njit(cache={cache}, nogil=True)
def lanes({rows_args}, OUT):
    j, failed = _blocks({rows_args}, OUT)
    if not failed and j < OUT.shape[0]:
        failed = _tail({rows_args}, OUT, j)
    return _first(failed, j) if failed else -1


{entry}'''

#: float64 modules also give `one` a C entry, for `rne.codegen.entry`: 1 when ``out`` was written and is
#: finite, else 0 (then the caller's checked path takes the call and names what went wrong).
_ENTRY = '''

@cfunc(int32(CPointer(CPointer(float64)), CPointer(float64)), cache={cache})
def c_one(inputs, out):
    result = carray(out, ({size},))
    if not one({carrays}, result):
        return 0
    for x in result:
        if not np.isfinite(x):
            return 0
    return 1
'''


def source(key, dtype, size, per_state, sizes):
    """The text of a kernel's generated module, as `load` takes it: ``source(...)(cache) -> str``.

    Parameters
    ----------
    key : str
        The kernel's digest (`rne.codegen.compiled.digest`).
    dtype : numpy dtype
        float64 or float32.
    size : int
        The number of results.
    per_state : list of bool
        Per input group: one value per state (True) or shared by the batch
        (gravity, False).
    sizes : list of int
        Per input group, its number of scalars.

    Returns
    -------
    callable
        ``text(cache) -> str``, with numba's ``cache=`` set to ``cache``.
    """
    ty = {"f8": "float64", "f4": "float32"}[np.dtype(dtype).str[1:]]
    ninputs = len(per_state)
    names = [f"a{k}" for k in range(ninputs)]
    rows_names = [n.upper() if s else n for n, s in zip(names, per_state)]
    fields = dict(
        key=key, ty=ty, ninputs=ninputs, size=size,
        state_types=", ".join(["A"] * ninputs), state_args=", ".join(names),
        rows_types=", ".join("M" if s else "A" for s in per_state), rows_args=", ".join(rows_names),
        few_types=", ".join("A2" if s else "A" for s in per_state),
        few_checks="".join(f"    if {n}.shape[0] != OUT.shape[0]:\n        return False\n"
                           for n, s in zip(rows_names, per_state) if s),
        rows_each=", ".join(f"{n}[j]" if s else n for n, s in zip(rows_names, per_state)),
        width=WIDTH[ty],
        tail_copies="".join(f"    {n}_ = np.empty((W, {n}.shape[1]), {n}.dtype)\n    for lane in range(W):\n"
                            f"        for i in range({n}.shape[1]):\n"
                            f"            {n}_[lane, i] = {n}[j + min(lane, n - 1), i]\n"
                            if s else f"    {n}_ = {n}\n" for n, s in zip(rows_names, per_state)),
        lane_args=", ".join(f"{n}_" for n in rows_names),
        rows_at=", ".join(f"{n}[at]" if s else n for n, s in zip(rows_names, per_state)),
        checks="".join(f"    if {n}.shape[0] != {m}:\n        return False\n    for x in {n}:\n"
                       f"        if not np.isfinite(x):\n            return False\n" for n, m in zip(names, sizes))
        + f"    if out.shape[0] != {size}:\n        return False\n")
    entry = _ENTRY.format(cache="{cache}", size=size, carrays=", ".join(
        f"carray(inputs[{k}], ({m},))" for k, m in enumerate(sizes))) if ty == "float64" else ""
    return lambda cache: _MODULE.format(cache=cache, entry=entry.format(cache=cache), **fields)
