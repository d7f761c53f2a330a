"""The engine between the public functions and the kernels: check, choose, run.

Every batched public function (`rne.rnea`, `rne.forward_dynamics`,
`rne.mass_matrix`, `rne.fkine`, `rne.jacobian`, `rne.rnea_derivatives`,
`rne.regressor`, ...) is its docstring, a one-state fast path, and one call
of `evaluate` (or `wrenched`, which picks the wrench kind first):

* **check**: the arguments, once (`rne._checks.Batch`: real, finite, of the
  model's shape; one exception type per fault);
* **lazy**: a dask array among the per-state arguments returns a lazy result
  (`rne._dask.lazy`), each block evaluated here again on NumPy arrays;
* **choose**: `rne.codegen.policy` decides between the model's compiled
  kernel, its generated kernel on NumPy rows and the reference path (the
  algorithm itself, ``kernel=False``), counting the time the slower path
  takes, measured (`rne.codegen.policy.Meter`), towards compiling;
* **run**: the chosen path, a vanishing pivot turned into the clear error
  naming the state (`singular_error`), a result that overflows into the
  error naming the argument (`overflow_error`).

`one_state` is the fast path's runner (`rne.codegen.cache.ModelKernels.one_state`);
`on_floats` and `on_rows` choose once for the simulation loops, which call
the chosen function many times; `compile_kernels` compiles ahead.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from . import _dask
from ._checks import Batch, chunked, gravity as _gravity, named_tool, stack, tool_pose
from ._vec import Vec
from .algorithms import KINDS, SHAPES, dense
from .codegen import cache, compiled, policy
from .codegen.kernels import LOOP
from .model import Constants, Model
from .numbers import FLOATS, ROWS, Singular

__all__ = ["one_state", "evaluate", "wrenched", "reference", "run_compiled", "on_floats", "on_rows", "singular_error",
           "overflow_error", "compile_kernels"]


def one_state(model, kind):
    """The one-state runner of a model (`rne.codegen.cache.ModelKernels.one_state`); declines non-models."""
    return cache.of(model).one_state(kind) if type(model) is Model else _decline


def _decline(*arrays):
    return None


def evaluate(kind, model, gravity, kernel, arrays, options=()):
    """A checked call: the model's kernel where it pays, else the reference path.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    model, gravity, kernel
        The caller's arguments.
    arrays : dict of array_like, shape (..., n)
        The joint arrays by name, in the kind's argument order (wrenches:
        shape ``(..., 6)`` or ``(..., n, 6)``, `rne.algorithms.SHAPES`).
    options : tuple of (str, value)
        The kind's options (a tool point ...).

    Returns
    -------
    ndarray, shape ``(...,) + KINDS[kind].shape(n)``
        ``(..., n)``, ``(..., n, n)``, ``(..., n, p)``: the kind's
        `rne.algorithms.Kind.shape`; a lazy dask array when one of ``arrays``
        is a dask array.
    """
    if _dask.DASK in sys.modules:                       # a dask array can exist only once dask.array is imported
        lazy = _dask.lazy(lambda **blocks: evaluate(kind, model, gravity, kernel, blocks, options), arrays,
                          public_name(kind), others={"gravity": gravity},
                          probe=lambda **state: evaluate(kind, model, gravity, False if kernel is None else kernel,
                                                         state, options))
        if lazy is not None:
            return lazy
    b = Batch(model, {k: SHAPES[k](model.n) for k in arrays if k in SHAPES}, **arrays)
    spec = KINDS[kind]
    g = _gravity(model, gravity) if spec.gravity else None
    shape = spec.shape(model.n)
    try:
        store = cache.of(model) if kernel is not False else None      # kernel=False: straight to the algorithm
        kern = None
        if store is not None and store.takes_kernel(kernel, kind, b.size, options):
            mode = "arg" if g is not None and g != store.gravity else "model"
            kern = store.get(kind, b.dtype, mode, options)
            comp = store.compiled(kind, b.dtype, mode, options, work=b.size * kern.ops)
            if comp is not None:
                out = run_compiled(comp, [b.states(name) for name in arrays] + ([np.array(g, b.dtype)] if mode == "arg"
                                                                                  else []), b.size, kern.size, b.dtype,
                                   kern.ops)
                if not np.isfinite(out).all():
                    raise overflow_error(kind, b, arrays, out.T)
                return out.reshape(b.shape + shape)
        # NumPy's paths: inputs too large for the dtype are named below (QUIET)
        with np.errstate(**QUIET):
            if kern is not None:
                rows = [b[name] for name in arrays]
                began = policy.clock()
                out = kern.rows(rows + [g] if mode == "arg" else rows, b.size, b.dtype)
                store.meter(kind, b.dtype, mode, options).add(policy.clock() - began, b.size * kern.ops)
            elif kind in ("mass", "fd") and b.size <= LOOP and b.dtype == np.float64 and \
                    cache.of(model).pairs > policy.MAX_PAIRS:
                out = large(kind, model, g, [b[name] for name in arrays])
            else:
                out = reference(kind, model.constants, g, [b[name] for name in arrays], b.dtype, options)
    except Singular as err:
        raise singular_error(model, b["q"][:, err.index or 0], err.index if b.size > 1 else None) from None
    if not np.isfinite(out).all():
        raise overflow_error(kind, b, arrays, out.reshape(shape + (b.size,)))
    return b.matrix(out.reshape(shape + (b.size,)))


def public_name(kind: str) -> str:
    """The public function a kernel kind belongs to (``'fd_f_ext'`` -> ``'forward_dynamics'``), for messages."""
    return {"fd": "forward_dynamics", "mass": "mass_matrix", "bias": "bias_torques", "gravity": "gravity_torques",
            "fd_derivatives": "forward_dynamics_derivatives"}.get(kind.split("_f_")[0], kind)


#: NumPy's floating-point state on the pure paths and in the integrators (``np.errstate(**QUIET)``): a result
#: that overflows is reported by rne's own error (`overflow_error`, or a simulation's blow-up), not warned of by
#: NumPy first.
QUIET = {"over": "ignore", "invalid": "ignore"}


def overflow_error(kind: str, b: Batch, arrays: Iterable[str], out: NDArray[Any],
                   what: str = "the result") -> ValueError:
    """The error for a result that is not finite although every input is: the inputs overflow the dtype.

    Names the batch state (where there are several) and the argument whose
    largest magnitude is largest, the likeliest culprit (velocities enter
    squared, so ``|qd| > 1e154`` overflows float64).  ``out`` has the batch
    last, shape ``(..., b.size)``; ``what`` names what overflows.
    """
    bad = np.flatnonzero(~np.isfinite(out.reshape(-1, b.size)).all(axis=0))[0]
    sizes = {name: float(np.abs(b[name][..., bad]).max()) if np.size(b[name][..., bad]) else 0.0 for name in arrays}
    culprit = max(sizes, key=sizes.get)
    where = f" at state {int(bad)} of the batch" if b.size > 1 else ""
    return ValueError(f"{public_name(kind)}: {what} overflows "
                      f"{b.dtype.name}{where}: {culprit} has entries up to {sizes[culprit]:.3g}, too large for "
                      "this model's dynamics (velocities enter squared)")


def large(kind, model, g, rows):
    """``mass`` or ``fd`` for a few states of a large model: `rne.algorithms.dense` (NumPy over the joints).

    The bias of ``fd`` is the Newton-Euler algorithm on Python floats (O(n));
    the mass matrix and its solve are dense NumPy and LAPACK, where the
    reference path's composite-body and factorization steps are O(n depth)
    and O(n depth^2) Python operations (a 1,000-link chain: minutes).

    Returns
    -------
    ndarray, shape (size, N)
    """
    c = model.constants
    gravity = Vec(*g) if g is not None else c.gravity
    columns = []
    for state in zip(*(r.T for r in rows)):
        q = state[0]
        M = dense.mass_matrix(c, q) + np.diag(model.armature_inertia)
        if kind == "mass":
            columns.append(M.reshape(-1))
            continue
        bias = KINDS["rnea"].fn(c, FLOATS, gravity, q.tolist(), state[1].tolist(), [0.0] * c.n)
        columns.append(dense.solve(M, state[2] - np.array(bias, dtype=float)))
    return np.array(columns).T


def run_compiled(comp: Any, states: Sequence[NDArray[Any]], N: int, size: int, dtype: DTypeLike,
                 ops: int) -> NDArray[Any]:
    """A compiled kernel of ``ops`` operations on a batch: inputs ``(N, k)`` (gravity ``(3,)``) -> ``(N, size)``.

    Raises `rne.numbers.Singular` with the first state whose pivot vanished.
    """
    out = np.empty((N, size), dtype)
    if N * ops >= policy.THREAD_OPS and compiled.PARALLEL_LOCK.acquire(blocking=False):
        try:
            bad = comp.rows_parallel(*states, out)
        finally:
            compiled.PARALLEL_LOCK.release()
    else:
        bad = comp.rows(*states, out)
    if bad >= 0:
        raise Singular(int(bad))
    return out


def reference(kind: str, c: Constants, g: Sequence[float] | None, rows: Sequence[ArrayLike], dtype: DTypeLike,
              options: tuple[tuple[str, Any], ...] = ()) -> NDArray[Any]:
    """The reference path: the algorithm itself on ``(n, N)`` rows, in bounded chunks.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    c : rne.model.Constants
    g : sequence of 3 floats or None
        Gravity [m/s^2]; None is the model's.
    rows : list of ndarray, shape (n, N)
    dtype : numpy dtype
    options : tuple of (str, value)
        The kind's options.

    Returns
    -------
    ndarray, shape (size, N)
    """
    spec, kw = KINDS[kind], dict(options)
    g = Vec(*(g if g is not None else c.gravity))
    eps = float(np.finfo(dtype).eps)
    return chunked(lambda *r: stack(spec.fn(c, ROWS, g, *r, eps=eps, **kw), r[0].shape[-1], dtype), *rows)


def on_floats(kind: str, model: Model, kernel: bool | None = None,
              options: tuple[tuple[str, Any], ...] = ()) -> Callable[..., list[float]]:
    """``fn(*lists) -> list``: one kind of one model for repeated one-state calls on floats.

    The model's compiled kernel where the compiled tier has it (lists are
    converted to arrays and back), else its kernel on Python floats where the
    policy takes it, else the algorithm itself on Python floats.  No argument
    checks (the caller's job); a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if not store.takes_kernel(kernel, kind, 1):
        spec, c, kw = KINDS[kind], model.constants, dict(options)
        return lambda *x: spec.fn(c, FLOATS, c.gravity, *x, **kw)
    comp = store.compiled(kind, options=options) if kernel is None else None
    if comp is None:
        return store.get(kind, options=options).single
    one, size, array, empty = comp.one, store.get(kind, options=options).size, np.array, np.empty

    def compiled_floats(*lists):                        # lists in, list out, the compiled kernel between
        out = empty(size)
        if not one(*(array(x, float) for x in lists), out):
            raise Singular()
        return out.tolist()
    return compiled_floats


def on_rows(kind: str, model: Model, size: int, dtype: DTypeLike, kernel: bool | None = None,
            options: tuple[tuple[str, Any], ...] = ()) -> Callable[..., NDArray[Any]]:
    """``fn(*rows) -> (size, N)``: one kind for repeated batched calls on ``(n, N)`` rows.

    Chosen once, by the policy, for batches of ``size`` states; no argument
    checks; a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if store.takes_kernel(kernel, kind, size):
        kern = store.get(kind, dtype, options=options)
        return lambda *rows: kern.rows([np.asarray(r) for r in rows], len(rows[0][0]), dtype)
    return lambda *rows: reference(kind, model.constants, None, [np.asarray(r) for r in rows], dtype, options)


def singular_error(model: Model, q: ArrayLike, index: int | None = None) -> ValueError:
    """The error for a singular mass matrix at joint positions ``q`` (n,), state ``index`` of a batch."""
    q = np.asarray(q, float)
    M = reference("mass", model.constants, None, [q[:, None]], np.float64)
    smallest = np.linalg.eigvalsh(M.reshape(model.n, model.n))[0]
    where = "" if index is None else f"state {index} of the batch, "
    return ValueError(
        f"the mass matrix is singular to working precision at {where}q = {np.round(q, 6).tolist()} "
        f"(smallest eigenvalue {smallest:.3g}); check for massless links or zero inertia about a joint axis")


def wrenched(base, model, gravity, kernel, arrays, f_tool, f_ext, tool):
    """A checked call of kind ``base``; with external wrenches the kind ``base_f_tool``, ``base_f_ext`` ..."""
    if f_tool is None and tool is not None:
        raise ValueError("tool locates f_tool, the wrench at the tool: pass f_tool too (or no tool)")
    wrenches = {k: v for k, v in (("f_tool", f_tool), ("f_ext", f_ext)) if v is not None}
    arrays.update(wrenches)
    tool = named_tool(model, tool) if type(model) is Model else tool
    options = () if f_tool is None or tool is None else (("tool", tuple(tool_pose(tool)[:3, 3].tolist())),)
    return evaluate("_".join((base, *wrenches)), model, gravity, kernel, arrays, options)




def compile_kernels(model: Model, kinds: Iterable[str] | None = None,
                    dtype: DTypeLike = np.float64) -> dict[str, dict[str, Any]]:
    """Build, or load from the disk cache, the compiled kernels of ``kinds`` (kernel kinds of `rne.algorithms.KINDS`).

    The engine of `rne.compile` (`rne.runtime.compile`, which also takes the
    public names and ``'simulate'``): per kind ``{'seconds', 'cached'}``;
    RuntimeError when the compiled tier is off.
    """
    import time

    if type(model) is not Model:
        raise TypeError(f"model must be an rne.Model, got {type(model).__name__}")
    if not cache.TIER:
        raise RuntimeError("the compiled tier is off: " + ("RNE_BACKEND=numpy is set" if policy.BACKEND == "numpy"
                                                           else "numba is not installed (pip install 'rne[fast]')"))
    dtype = np.dtype(dtype)
    if dtype not in (np.float64, np.float32):
        raise ValueError(f"dtype must be float64 or float32, got {dtype}")
    names = list(KINDS) if kinds is None else [kinds] if isinstance(kinds, str) else list(kinds)
    store, out = cache.of(model), {}
    for kind in names:
        if kind not in KINDS:
            raise ValueError(f"kinds: unknown kind {kind!r}; known: {sorted(KINDS)}")
        t0 = time.perf_counter()
        comp = store.compiled(kind, dtype, force=True)
        comp.compile_all()
        out[kind] = {"seconds": time.perf_counter() - t0, "cached": comp.cached}
    return out
