"""The compiled tier of the fixed-step simulations (numba, ``pip install 'rne[fast]'``).

Two generated modules, cached on disk like the kernels
(`rne.codegen.compiled`):

* the *loop module*, one per installation: the source of
  `rne.simulation.loop` itself, compiled -- `fixed_span` and
  `fixed_span_each` (a span of steps of one arm, or of an ensemble's share
  of arms; an unwatched run is one span), releasing the GIL -- with the
  step and the torque callback as first-class function arguments (typing
  those makes it the slowest module to compile, about 6 s, once);
* a *step module* per model, method and torque mode: the traced step
  (`rne.simulation.steps`) emitted for numba, calling the compiled
  forward-dynamics kernel.

A whole simulation is then one compiled call; an ensemble of arms runs its
arms from a pool of threads, one per core, each a compiled call (the same
arithmetic as one arm alone).  A torque callback compiled
with numba (``@numba.njit``, ``torque(t, q, qd) -> tau``) runs inside the
loop; a plain Python callback runs the pure loop with the compiled
forward dynamics.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import sys
import weakref

import numpy as np

from ..codegen import compiled as _compiled
from ..codegen.emit import literal
from ..codegen.modules import WIDTH
from . import loop as _loop
from .steps import CONSTANT, step_source, trace_step

__all__ = ["loop_module", "step_function", "lanes_step_function", "lanes_loop", "run_lanes", "torque_function",
           "torque_ready", "is_numba", "LOOP_COMPILE", "STEP_COMPILE", "IMPLICIT_COMPILE", "CALLBACK_COMPILE",
           "LANES_LOOP_COMPILE"]

_LOOP_TAIL = '''

# ------------------------------------------------------------------ compiled by rne
from numba import njit, types  # noqa: E402

T_SIG = types.float64[:](types.float64, types.float64[:], types.float64[:])
TORQUE = types.FunctionType(T_SIG)
STEP_SIG = types.boolean(types.float64, types.float64, types.float64[:], types.float64[:], TORQUE, types.float64[:])
STEP = types.FunctionType(STEP_SIG)
fixed_span = njit(types.UniTuple(types.int64, 3)(
    STEP, types.float64[:], types.float64[:], TORQUE, types.float64, types.int64, types.int64, types.int64,
    types.int64, types.float64[:], types.float64[:, :], types.float64[:, :], types.float64[:], types.int64),
    cache={cache}, nogil=True)(fixed_span)
fixed_span_each = njit(types.void(
    STEP, types.float64[:, :], types.float64[:, :], TORQUE, types.float64, types.int64, types.int64, types.int64,
    types.int64, types.float64[:], types.float64[:, :, :], types.float64[:, :, :], types.float64[:],
    types.int64[:, :]), cache={cache}, nogil=True)(fixed_span_each)

#: The step vectorized across arms, and the loop over blocks of arms that calls it (compiled at its first use,
#: `lanes_loop`: only ensembles need it).
LANES_SIG = types.int64(types.float64, types.float64, types.float64[:, ::1], types.float64[:, ::1],
                        types.float64[:, ::1])
C1, C2, C3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
LANES_LOOP_SIG = types.void(types.FunctionType(LANES_SIG), C2, C2, types.float64, types.int64, types.int64, types.int64,
                            types.int64, C1, C3, C3, types.int64[:, ::1], C2, C2, C2)
fixed_span_lanes = njit(cache={cache}, nogil=True)(fixed_span_lanes)


@njit(T_SIG, cache={cache})
def no_torque(t, q, qd):
    return np.zeros(q.shape[0])
'''

#: The step of a constant torque vectorized across arms (`lanes_step_function`): the traced step on LLVM
#: vectors, its forward dynamics emitted in place, `WIDTH` arms per instruction; an arm with a joint angle
#: beyond the vector sine's range takes the scalar step.
_STEP_LANES = '''"""rne compiled step {key}, vectorized across arms.  Generated; safe to delete."""
from numba import njit
from rne.codegen.compiled import intrinsic, lanes_intrinsic
from {loop} import LANES_SIG

_v = lanes_intrinsic("{graph}", 4, {width})
_k = intrinsic("{graph}", 4)
W = {width}


@njit(LANES_SIG, cache={cache}, nogil=True)
def lanes(t, h, x, u, out):
    failed = _v(t, h, x, u, out, 0)
    far = failed >> W
    failed &= (1 << W) - 1
    if far:
        for lane in range(W):
            if far >> lane & 1:
                if _k(t, h, x[lane], u[lane], out[lane]):
                    failed &= ~(1 << lane)
                else:
                    failed |= 1 << lane
    return failed
'''

#: A step with a constant torque: the traced step as LLVM IR (`rne.codegen.compiled`),
#: the forward dynamics an internal function of it -- no allocation per step.
_STEP = '''"""rne compiled step {key}.  Generated; safe to delete."""
from numba import njit
from rne.codegen.compiled import intrinsic
from {loop} import STEP_SIG

_k = intrinsic("{key}", 4)


@njit(STEP_SIG, cache={cache}, nogil=True)
def step(t, h, x, u, torque, out):
    return _k(t, h, x, u, out)
'''

#: A step that calls a torque callback: the traced step as numba source, calling
#: the callback and the compiled forward dynamics.
_STEP_CALLBACK = '''"""rne compiled step (a torque callback).  Generated; safe to delete."""
import numpy as np
from numba import njit
from {loop} import STEP_SIG
from {fd} import state as fd

{body}
step = njit(STEP_SIG, cache={cache}, nogil=True)(step)
'''


#: Estimated time to compile the loop module the first time [s] (measured: 6 s).
LOOP_COMPILE = 6.0
#: Estimated time to compile the loop over blocks of arms the first time (`lanes_loop`) [s] (measured: 2.5 s).
LANES_LOOP_COMPILE = 2.5
#: Estimated time to compile a model's step module, its forward dynamics aside [s] (measured: about 1 s).
STEP_COMPILE = 1.0
#: Estimated time to compile the ``implicit_damping`` step, its mass matrix and rigid-body bias aside [s]
#: (measured on two cores: 14 s for the Puma 560, 22 s for craig3 with friction; its stick-slip solver is
#: numba code, not a kernel).
IMPLICIT_COMPILE = 15.0
#: Estimated time to compile a numba torque callback for the loop [s] (measured: 0.6 s for a PD law, 1-2 s
#: for computed torque on rne.jit, 5-8 s for an operational-space law with np.linalg on two busy cores).
CALLBACK_COMPILE = 1.0


@functools.cache
def _loop_key():
    """The loop module's source and cache key (read once per process: the source does not change)."""
    source = inspect.getsource(_loop)
    return source, "loop" + hashlib.sha256((source + _LOOP_TAIL + _compiled.code_version()).encode()).hexdigest()[:24]


#: ``implicit_damping``: the numba-compatible core of `rne.simulation.implicit`
#: compiled, with ``M`` and ``C qd + g`` from the compiled kernels.
_IMPLICIT = '''"""rne compiled step: implicit_damping.  Generated; safe to delete."""
import numpy as np
from numba import njit
from {loop} import STEP_SIG
from {mass} import state as mass
from {rigid} import state as rigid_bias
from {evaluate} import step as evaluate

{core}
stick_slip_one = njit(cache={cache}, nogil=True)(stick_slip_one)
coordinate_descent = njit(cache={cache}, nogil=True)(coordinate_descent)
implicit_state = njit(cache={cache}, nogil=True)(implicit_state)
N = {n}
VISCOUS, CP, CM = {viscous}, {cp}, {cm}


@njit(STEP_SIG, cache={cache}, nogil=True)
def step(t, h, x, u, torque, out):
    if h == 0.0:                                   # the last sample: the dynamics at x
        return evaluate(t, h, x, u, torque, out)
    q, qd = x[:N].copy(), x[N:2 * N].copy()
    tau = {torque}
    M, rigid = np.empty(N * N), np.empty(N)
    if not (mass(q, M) and rigid_bias(q, qd, rigid)):
        return False
    implicit_state(x, tau, tau, M.reshape(N, N), rigid, h, np.array(VISCOUS), np.array(CP), np.array(CM), out)
    return True
'''


def loop_module():
    """The compiled loop module (`_LOOP_TAIL` after the source of `rne.simulation.loop`)."""
    source, key = _loop_key()
    module, _ = _compiled.load_module(key, lambda cache: source + _LOOP_TAIL.format(cache=cache))
    return module


def loop_ready():
    """The loop module is loaded or in the disk cache (compiling it no longer costs `LOOP_COMPILE`)."""
    _, key = _loop_key()
    return f"rne_kernel_{key}" in sys.modules or _compiled.on_disk(key, "fixed_span_each")


def _step_key(store, method, mode):
    return "step" + _compiled.digest(store.constants, f"step {method} {mode}", "f8", "model", ())[:24]


def step_ready(store, method, mode):
    """The loop and this model's compiled step of ``method`` are loaded or in the disk cache.

    Then a simulation takes the compiled loop at once: loading costs
    milliseconds (an `implicit_damping` step also needs the ``euler`` one it
    evaluates the last sample with).
    """
    if not loop_ready():
        return False
    keys = [_step_key(store, method, mode)]
    if method == "implicit_damping":
        keys.append(_step_key(store, "euler", mode))
    return all(f"rne_kernel_{k}" in sys.modules or _compiled.on_disk(k, "step") for k in keys)


def step_function(store, method, mode):
    """The compiled step of ``method`` for a model's kernels (`rne.codegen.cache.ModelKernels`).

    Parameters
    ----------
    store : rne.codegen.cache.ModelKernels
    method : str
        An explicit fixed-step method.
    mode : {'constant', 'callback'}

    Returns
    -------
    numba dispatcher ``step(t, h, x, u, torque, out) -> bool``
    """
    loop = loop_module()
    if method == "implicit_damping":
        return _implicit_function(store, mode, loop)
    fd = store.compiled("fd", force=True)
    kernel = store.get("fd")
    key = _step_key(store, method, mode)
    traced = store.memo(("traced step", method, mode), lambda: trace_step(store.constants, method, mode))
    _compiled.register(key, lambda: (*traced, ["t", "h", "x", "u"],
                                     {"fd": (kernel.graph, kernel.outputs, kernel.signature)}))

    def source(cache):
        if mode == CONSTANT:
            return _STEP.format(loop=loop.__name__, key=key, cache=cache)
        return _STEP_CALLBACK.format(loop=loop.__name__, fd=fd.module.__name__,
                                     body=step_source(*traced, "numba"), cache=cache)

    module, _ = _compiled.load_module(key, source)
    return module.step


def _lanes_key(store, method):
    return "stepv" + _compiled.digest(store.constants, f"step lanes {method}", "f8", "model", ())[:24]


def lanes_loop_ready():
    """The loop over blocks of arms (`lanes_loop`) is compiled or in the disk cache."""
    _, key = _loop_key()
    module = sys.modules.get(f"rne_kernel_{key}")
    return bool(module is not None and module.fixed_span_lanes.signatures) or _compiled.on_disk(key,
                                                                                                 "fixed_span_lanes")


def lanes_ready(store, method):
    """This model's step of ``method`` vectorized across arms, its scalar step and both loops are loaded or on
    disk (compiling them no longer costs anything)."""
    lanes = _lanes_key(store, method)
    return step_ready(store, method, CONSTANT) and lanes_loop_ready() and (
        f"rne_kernel_{lanes}" in sys.modules or _compiled.on_disk(lanes, "lanes"))


def lanes_step_function(store, method):
    """The compiled step of ``method`` with a constant torque, vectorized across arms.

    The traced step of `step_function` emitted once more on LLVM vectors
    (`rne.codegen.llvm.lanes_intrinsic`): arm ``l`` of a block in lane
    ``l``, `rne.codegen.modules.WIDTH` float64 arms per instruction, the
    forward dynamics of each stage emitted in place, additions and
    multiplications fused.  So an arm's numbers agree with the scalar step's
    to round-off, not to the bit.

    Parameters
    ----------
    store : rne.codegen.cache.ModelKernels
    method : str
        An explicit fixed-step method other than ``implicit_damping``.

    Returns
    -------
    numba dispatcher ``lanes(t, h, x, u, out) -> int``
        As `rne.simulation.loop.fixed_span_lanes` calls it.
    """
    loop = loop_module()
    step_function(store, method, CONSTANT)           # registers the traced graph the lanes are emitted from
    key = _lanes_key(store, method)
    fields = dict(key=key, graph=_step_key(store, method, CONSTANT), loop=loop.__name__, width=WIDTH["float64"])
    module, _ = _compiled.load_module(key, lambda cache: _STEP_LANES.format(cache=cache, **fields))
    return module.lanes


def lanes_loop():
    """`rne.simulation.loop.fixed_span_lanes`, compiled (or loaded from the disk cache) at its first use."""
    loop = loop_module()
    dispatcher = loop.fixed_span_lanes
    with _compiled.LOCK:
        if not dispatcher.signatures:
            dispatcher.compile(loop.LANES_LOOP_SIG)
            _compiled.seal(_loop_key()[1])
        dispatcher.disable_compile()                   # a step passed in is converted to the signature's type
    return dispatcher


def run_lanes(lanes, loop, X0, U, h, steps, stride, n, X, S, T=None, status=None, first=0, last=None):
    """`run_each` with the step vectorized across arms (`lanes_step_function`, `lanes_loop`): the same
    arguments and results."""
    W = WIDTH["float64"]
    T, status = _span_state(T, status, X0.shape[0], steps, stride)
    m = X0.shape[1]
    loop(lanes, X0, U, h, first, steps if last is None else last, steps, stride, T, X, S, status,
         np.empty((W, m)), np.empty((W, n)), np.empty((W, m + 2 * n)))
    return T, status


def _floats(values):
    """A tuple of floats as source text (`rne.codegen.emit.literal` for each)."""
    return "(" + "".join(f"{literal(v)}, " for v in values) + ")"


def _implicit_function(store, mode, loop):
    from . import implicit

    mass, rigid = store.compiled("mass", force=True), store.compiled("rigid_bias", force=True)
    evaluate = step_function(store, "euler", mode)
    c = store.constants
    key = _step_key(store, "implicit_damping", mode)
    core = "\n\n".join(inspect.getsource(f) for f in (implicit.implicit_state, implicit.stick_slip_one,
                                                      implicit.coordinate_descent))
    fields = dict(loop=loop.__name__, mass=mass.module.__name__,
                  rigid=rigid.module.__name__, evaluate=evaluate.py_func.__module__, core=core, n=c.n,
                  viscous=_floats(c.viscous), cp=_floats(p[0] for p in c.coulomb),
                  cm=_floats(p[1] for p in c.coulomb),
                  torque="u" if mode == CONSTANT else "torque(t, q, qd)")
    module, _ = _compiled.load_module(key, lambda cache: _IMPLICIT.format(cache=cache, **fields))
    return module.step


def is_numba(torque):
    """Whether ``torque`` is a numba dispatcher (``@numba.njit``), which the compiled loop can call."""
    return type(torque).__module__.split(".")[0] == "numba" and hasattr(torque, "py_func")


def torque_function(torque):
    """A numba-compiled torque callback with the loop's signature, or None for another callable.

    Parameters
    ----------
    torque : callable
        ``torque(t, q, qd) -> tau``; a numba dispatcher (``@numba.njit``) is
        compiled for ``(float64, float64[:], float64[:]) -> float64[:]``.
    """
    if not is_numba(torque):
        return None
    compiled = _TORQUES.get(torque)
    if compiled is None:                                  # once per callback, not once per run
        from numba import njit

        compiled = _TORQUES[torque] = njit(loop_module().T_SIG)(torque.py_func)
    return compiled


_TORQUES = weakref.WeakKeyDictionary()


def torque_ready(torque):
    """The numba callback ``torque`` is compiled for the loop already (`torque_function` costs nothing)."""
    try:
        return torque in _TORQUES
    except TypeError:
        return False


def record_count(steps, stride):
    """The number of records a fixed-step run of ``steps`` steps keeps at most (every ``stride``-th step)."""
    return (steps // stride + 2) if stride else 0


def _span_state(T, status, arms, steps, stride):
    """The record times ``(R,)`` and the ``(arms, 3)`` statuses a span carries on: those of the span before, or
    new ones for the first (None)."""
    if T is None:
        T = np.empty(record_count(steps, stride))
    if status is None:
        status = np.zeros((arms, 3), np.int64)
    return T, status


def run_each(step, loop, X0, U, torque, h, steps, stride, n, X, S, T=None, status=None, first=0, last=None):
    """Arms ``X0`` ``(k, m)`` one after another in one compiled call (`rne.simulation.loop.fixed_span_each`).

    One arm is ``k = 1``.

    Their records go to ``X`` ``(k, R, m)`` and ``S`` ``(k, R, 2 n)``; returns
    the record times ``(R,)`` and the ``(k, 3)`` statuses.  ``first`` and
    ``last`` (default ``steps``) give a span of the run: ``T`` and ``status``
    then carry the records and statuses from the span before (None: new).
    """
    T, status = _span_state(T, status, X0.shape[0], steps, stride)
    loop.fixed_span_each(step, X0, U, torque if torque is not None else loop.no_torque, h, first,
                         steps if last is None else last, steps, stride, T, X, S, np.empty(X0.shape[1] + 2 * n),
                         status)
    return T, status
