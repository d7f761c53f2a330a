"""Dask arrays in, dask arrays out.

A call of a batched public function with a dask array in one of its
per-state arguments (`PER_STATE`: ``q``, ``qd``, ``qdd``, ``tau``,
``f_tool``, ``f_ext``) returns lazy dask arrays: the computation runs on each
block, on NumPy arrays, through the usual path (``dask.array.blockwise`` over
the batch axes).  The result has the batch chunks of the inputs and its own
trailing axes in one chunk (``(..., n)``, ``(..., n, n)``, ``(..., 4, 4)``,
...); a function that returns a tuple returns a tuple of dask arrays.

* The batch axes broadcast as in NumPy; NumPy arrays among the arguments are
  cut into the same blocks.  Arguments chunked differently along the batch
  axes are rechunked to the chunks of the first dask argument.
* A state must be one block: an argument chunked along its joint axis (its
  last axis; the last two for ``f_ext``) is refused with a ValueError.
* Each block is checked when it runs (NaN, a singular mass matrix, ...: the
  error names the state's index in the whole batch).  The shapes, the dtype
  and the other arguments are checked at once, on one state of zeros, which
  also gives the result's trailing shape and dtype.

The adapter is `lazy`.  The functions that run a kernel kind reach it in one
place, the engine's checked call (`rne.engine.evaluate`), after their
one-state fast path has declined (it declines anything but NumPy arrays);
the few batched functions outside the engine (`rne.energy`,
`rne.coriolis_matrix`, ...) carry the decorator `dask_blocks`.  Without dask
arrays either costs one dictionary lookup (whether ``dask.array`` was ever
imported: no dask array can exist before); rne never imports dask unless it
is handed a dask array.

To make a new batched function lazy on dask arrays, decorate it::

    @dask_blocks
    def regressor(model, q, qd, qdd): ...

its per-state arguments are found by name in `PER_STATE`; give others, or
other core dimensions, as keywords: ``@dask_blocks(wrench=1)``.
"""

from __future__ import annotations

import functools
import inspect
import operator
import re
import sys
from typing import Any, Callable, TypeVar, overload

import numpy as np

__all__ = ["PER_STATE", "DASK", "dask_blocks", "lazy"]

#: Per-state arguments of the public functions: the number of trailing axes of
#: one state (a joint array ``(..., n)``, a wrench ``(..., 6)``, one wrench per
#: body ``(..., n, 6)``).  The leading axes are the batch.
PER_STATE = {"q": 1, "qd": 1, "qdd": 1, "tau": 1, "f_tool": 1, "f_ext": 2}

#: The module whose presence in ``sys.modules`` means a dask array may exist.
DASK = "dask.array"


class _Spec:
    """What the adapter needs of a decorated function."""

    def __init__(self, fn, cores, var_keyword):
        self.fn, self.cores, self.var_keyword = fn, cores, var_keyword
        self.public = None                  # the decorated function (what blocks call, by reference)


_F = TypeVar("_F", bound=Callable[..., Any])


@overload
def dask_blocks(fn: _F, **cores: int) -> _F: ...
@overload
def dask_blocks(fn: None = None, **cores: int) -> Callable[[_F], _F]: ...
def dask_blocks(fn=None, **cores):
    """Decorator: ``fn`` takes dask arrays in its per-state arguments and returns lazy dask arrays.

    Parameters
    ----------
    fn : callable
        A batched function; its per-state arguments are those named in
        `PER_STATE` (with their numbers of trailing axes).
    **cores : int
        Further per-state arguments, or other numbers of trailing axes.

    Returns
    -------
    callable
        ``fn`` with the same signature, name and docstring.  The wrapper is
        written with ``fn``'s own parameters, so that a call without dask
        arrays costs only one lookup and one plain call.
    """
    if fn is None:
        return lambda f: dask_blocks(f, **cores)
    sig = inspect.signature(fn)
    params, forward, defaults, var_keyword = [], [], {}, None
    for p in sig.parameters.values():
        if p.kind in (p.POSITIONAL_ONLY, p.VAR_POSITIONAL):
            raise TypeError(f"dask_blocks: {fn.__qualname__} has a positional-only or *{p.name} parameter")
        text = p.name
        if p.kind is p.VAR_KEYWORD:
            text, var_keyword = f"**{p.name}", p.name
        elif p.kind is p.KEYWORD_ONLY and "*" not in params:
            params.append("*")
        if p.default is not p.empty:
            defaults[p.name] = p.default
            text += f"=_defaults[{p.name!r}]"
        params.append(text)
        forward.append(p.name if p.kind is p.POSITIONAL_OR_KEYWORD else
                       f"**{p.name}" if p.kind is p.VAR_KEYWORD else f"{p.name}={p.name}")
    found = {name: cores.get(name, PER_STATE.get(name)) for name in sig.parameters if name in {**PER_STATE, **cores}}
    if not found:
        raise TypeError(f"dask_blocks: {fn.__qualname__} has no per-state argument ({', '.join(PER_STATE)})")
    spec = _Spec(fn, found, var_keyword)
    source = (f"def {fn.__name__}({', '.join(params)}):\n"
              f"    if _DASK in _modules:\n"
              f"        lazy = _lazy(_spec, locals())\n"
              f"        if lazy is not None:\n"
              f"            return lazy\n"
              f"    return _fn({', '.join(forward)})\n")
    namespace = {"_DASK": DASK, "_modules": sys.modules, "_lazy": _lazy, "_spec": spec, "_fn": fn,
                 "_defaults": defaults}
    exec(compile(source, f"<rne dask_blocks {fn.__qualname__}>", "exec"), namespace)
    spec.public = functools.wraps(fn)(namespace[fn.__name__])
    return spec.public


# ---------------------------------------------------------------------- the adapter (dask is loaded here)
def _lazy(spec, arguments):
    """The lazy result of a decorated function's call whose arguments hold a dask array, else None."""
    arguments = dict(arguments)
    if spec.var_keyword:
        arguments.update(arguments.pop(spec.var_keyword))
    arrays = {k: v for k, v in arguments.items() if k in spec.cores and v is not None}
    fixed = {k: v for k, v in arguments.items() if k not in arrays}
    probe = dict(fixed)
    if probe.get("kernel", False) is None:
        probe["kernel"] = False                     # the reference path: no kernel generated for the probe
    return lazy(functools.partial(spec.public, **fixed), arrays, spec.fn.__name__,
                probe=functools.partial(spec.public, **probe), cores=spec.cores, others=fixed)


def lazy(fn, arrays, name, *, probe=None, cores=None, others=None):
    """``fn(**arrays)`` as lazy dask arrays, block by block, when one of ``arrays`` is a dask array; else None.

    Parameters
    ----------
    fn : callable
        ``fn(**blocks)`` on NumPy blocks of ``arrays``.
    arrays : dict of array_like or None
        The per-state arguments by name (None: not given).
    name : str
        The dask tasks' name.
    probe : callable, optional
        ``probe(**state)`` on one state, computed at once (the arguments'
        check, the result's shape and dtype); ``fn`` by default.
    cores : dict of int, optional
        The number of trailing axes of one state per argument; `PER_STATE` by default.
    others : dict, optional
        The call's other arguments by name: a dask array among them is
        refused (TypeError).

    Returns
    -------
    dask.array.Array, tuple of them, or None
    """
    Array = sys.modules[DASK].Array
    arrays = {k: v for k, v in arrays.items() if v is not None}
    for k, v in (others or {}).items():
        if isinstance(v, Array):
            raise TypeError(f"{k} must not be a dask array: only the per-state arguments "
                            f"({', '.join(cores or arrays)}) may be")
    if not any(isinstance(v, Array) for v in arrays.values()):
        return None
    return _blocks(fn, probe or fn, name, {k: (cores or PER_STATE)[k] for k in arrays}, arrays)


def _blocks(fn, probe, name, cores, arrays):
    import dask.array as da

    lazy = {k: isinstance(v, da.Array) for k, v in arrays.items()}
    arrays = {k: v if lazy[k] else np.asarray(v) for k, v in arrays.items()}
    core = {}
    for k, a in arrays.items():
        c = cores[k]
        if a.ndim < c:
            raise ValueError(f"{k} must have at least {c} axes (one state), got shape {a.shape}")
        core[k] = a.ndim - c                        # number of batch axes
        if lazy[k] and any(s != s for s in a.shape):
            raise ValueError(f"{k} has unknown chunk sizes (shape {a.shape}); call {k}.compute_chunk_sizes() first")
        if lazy[k] and any(len(ch) > 1 for ch in a.chunks[core[k]:]):
            axes = "its last axis" if c == 1 else f"its last {c} axes"
            whole = ", ".join(f"{-i - 1}: -1" for i in range(c))
            raise ValueError(f"{k} is chunked along {axes} (chunks {a.chunks[core[k]:]}); a state must be one "
                             f"block: chunk the batch axes only, e.g. {k}.rechunk({{{whole}}})")
    # one state of zeros: checks the shapes, dtypes and other arguments now, and gives the result's form
    sample = _probe(probe, {k: a.shape[core[k]:] for k, a in arrays.items()}, {k: a.dtype for k, a in arrays.items()})
    shapes = {k: a.shape[:core[k]] for k, a in arrays.items()}
    try:
        batch = np.broadcast_shapes(*shapes.values())
    except ValueError:
        listed = ", ".join(f"{k}{a.shape}" for k, a in arrays.items())
        raise ValueError(f"batch shapes do not broadcast: {listed}") from None
    B = len(batch)
    chunks = []                                      # per batch axis: the first dask argument's chunks
    for d, size in enumerate(batch):
        found = (size,)
        for k, a in arrays.items():
            i = d - (B - core[k])
            if lazy[k] and i >= 0 and a.shape[i] == size:
                found = a.chunks[i]
                break
        chunks.append(found)
    operands = []
    for k, a in arrays.items():
        off = B - core[k]
        want = tuple(chunks[off + i] if a.shape[i] == batch[off + i] else (a.shape[i],) for i in range(core[k]))
        want += tuple((s,) for s in a.shape[core[k]:])
        operands.append(a.rechunk(want) if lazy[k] else da.from_array(a, chunks=want))
    # blockwise over the batch axes; each argument's own axes are one block, handed over as is (as a list
    # of one block, not concatenated: no copy); elementwise dask operations on the result fuse with it
    batch_ind = tuple(f"b{d}" for d in range(B))
    pairs = []
    for k, op in zip(arrays, operands):
        pairs += [op, batch_ind[B - core[k]:] + tuple(f"{k}{i}" for i in range(cores[k]))]
    # the states' indices in the whole batch, blocked like the states: an error in a block names the state's
    # index in the batch, not in its block
    if B:
        pairs += [da.arange(int(np.prod(batch)), chunks=-1).reshape(batch).rechunk(tuple(chunks)), batch_ind]
    kwargs = dict(fn=fn, names=tuple(arrays), indexed=B > 0)
    if not isinstance(sample, tuple):
        out_ind = tuple(f"out{i}" for i in range(sample.ndim))
        return da.blockwise(_block, batch_ind + out_ind, *pairs, new_axes=dict(zip(out_ind, sample.shape)),
                            concatenate=None, meta=np.empty((0,) * (B + sample.ndim), sample.dtype), token=name,
                            **kwargs)
    both = da.blockwise(_block, batch_ind, *pairs, concatenate=None, meta=np.empty((0,) * B), token=name, **kwargs)
    return tuple(both.map_blocks(operator.getitem, j, new_axis=list(range(B, B + o.ndim)),
                                 chunks=both.chunks + tuple((s,) for s in o.shape),
                                 meta=np.empty((0,) * (B + o.ndim), o.dtype), name=f"{name}-{j}-{both.name}")
                 for j, o in enumerate(sample))


def _block(*blocks, fn, names, indexed):
    """One block: the public function on NumPy arrays (an argument's own axes come as nested one-block lists).

    The last block (``indexed``) holds the states' indices in the whole batch: an error
    that names a state of the block is raised again with its index in the
    batch.
    """
    arrays = {}
    blocks, index = (blocks[:-1], blocks[-1]) if indexed else (blocks, np.zeros(1, np.int64))
    for name, b in zip(names, blocks):
        while isinstance(b, list):
            (b,) = b
        arrays[name] = b
    try:
        return fn(**arrays)
    except ValueError as err:
        text = str(err)
        found = _STATE.search(text)
        if found is None:                              # a block of one state names none
            if np.size(index) != 1:
                raise
            raise ValueError(f"{text} (state {int(np.asarray(index).reshape(-1)[0])} of the batch)") from None
        k = int(found.group(1))
        flat = np.asarray(index).reshape(-1)
        whole = int(flat[k]) if k < flat.size else k
        raise ValueError(text[:found.start(1)] + str(whole) + text[found.end(1):]) from None


#: How the functions name a state of a batch in their errors.
_STATE = re.compile(r"state (\d+) of the batch")


def _probe(probe, shapes, dtypes):
    """The result of one state (its shape and dtype, and the arguments' check), computed now on the client.

    The state is zeros; a model singular there (a mass matrix singular at
    ``q = 0``) is probed at a second, generic state instead, so that a batch
    of regular states is never refused for the probe's sake.
    """
    for value in (0.0, 0.318309886):
        try:
            return probe(**{k: np.full(shapes[k], value, dtypes[k]) for k in shapes})
        except ValueError as err:
            if "singular" not in str(err) or value:
                raise
