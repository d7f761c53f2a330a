"""Ensembles on a dask.distributed cluster (``pip install 'rne[distributed]'``).

`simulate` splits a batch of trajectories into parts, runs `rne.simulate` on
each part on the workers of a ``dask.distributed`` client, and joins the parts
into one `rne.Trajectory`.  The same code runs on this machine
(``Client()``: a local cluster of processes) and on a cluster
(``Client("scheduler:8786")``, dask-jobqueue, dask-kubernetes, dask-gateway).

What is guaranteed:

* Fixed-step methods (``euler``, ``semi_implicit_euler``, ``midpoint``,
  ``rk4``, ``implicit_damping``): the result equals ``rne.simulate`` on the
  whole batch in one process, bit for bit.  Every state of a batch is
  integrated by the same elementwise arithmetic whatever the batch size, so a
  part gives exactly the rows of the whole -- provided the part takes the same
  path as the whole batch: batches of at most `rne.codegen.kernels.LOOP`
  states run state by state on Python floats, larger ones on NumPy rows, so
  parts are never smaller than ``LOOP + 1`` states when the batch is larger
  (and a batch of at most ``LOOP`` states is one part).
* Adaptive methods (scipy's ``RK45``, ``DOP853``, ``Radau``, ``BDF``,
  ``LSODA``) and ``stick_slip``: scipy's step control on a batch controls
  the error of the whole stacked state, which couples the trajectories (their
  steps depend on each other), so a part of a batch does not give the rows of
  the whole.  Here each trajectory is integrated alone, with its own steps:
  the result equals ``rne.simulate`` of each initial state alone, bit for bit,
  and the one-process batched run to its tolerance.  ``stick_slip``, which
  `rne.simulate` runs for one arm only, thus runs for a batch.

A torque callable (or any callable option) is called with the states of its
part -- arrays of shape ``(m, n)``, or ``(n,)`` for the per-trajectory
methods -- so it must act state by state (as ``tau = -K @ q`` written with
``q @ K.T`` does), and it must be picklable (cloudpickle: lambdas and closures
are).
"""

from __future__ import annotations

import dataclasses
import uuid
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from . import simulation
from ._checks import Batch, check_model, choice, positive
from .codegen import cache, policy
from .codegen.kernels import LOOP
from ._typing import Torque

if TYPE_CHECKING:
    from .model import Model

__all__ = ["simulate", "MIN_PART", "TierWarning"]

#: The smallest part of a batch of more than `rne.codegen.kernels.LOOP` states:
#: a part takes the path the whole batch takes (NumPy rows, not Python floats).
MIN_PART = LOOP + 1

#: Options of `rne.simulate` that may hold one value per state: trailing axes of one state.
_PER_STATE = {"q0": 1, "qd0": 1, "torque": 1, "f_tool": 1, "f_ext": 2}


def _client(client):
    try:
        from distributed import get_client
    except ImportError as exc:  # pragma: no cover - exercised without distributed
        raise ImportError("rne.distributed needs dask.distributed: pip install 'rne[distributed]'") from exc
    if client is not None:
        return client
    try:
        return get_client()
    except ValueError:
        raise ValueError("no dask.distributed client: create one first (distributed.Client() for this machine, "
                         "Client('scheduler:8786') for a cluster) or pass client=") from None


def _progress(show, futures):
    """dask.distributed's progress bar of ``futures`` when ``show`` (it returns once they are done)."""
    if show:
        from distributed import progress

        progress(futures)


def _parts(N, chunk, threads, one_by_one):
    """Slices of the flattened batch, one per task."""
    if N <= 1:
        return [slice(0, N)]
    if one_by_one:
        size = chunk or -(-N // (4 * threads))      # a few tasks per thread: the runs' costs differ
        return [slice(s, min(s + size, N)) for s in range(0, N, size)]
    if N <= LOOP:
        return [slice(0, N)]
    if chunk is None:
        k = max(1, min(threads, N // MIN_PART))
        bounds = np.linspace(0, N, k + 1).round().astype(int)
        return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    if chunk < MIN_PART:
        raise ValueError(f"chunk must be at least {MIN_PART} states for a fixed-step method on a batch of more than "
                         f"{LOOP} (a smaller part would run state by state on Python floats, another path than the "
                         f"whole batch's, and the result would not be the one-process result bit for bit); got {chunk}")
    starts = list(range(0, N, chunk))
    if len(starts) > 1 and N - starts[-1] < MIN_PART:
        starts.pop()                                 # a short remainder joins the last part
    return [slice(a, b) for a, b in zip(starts, starts[1:] + [N])]


def _run(model, duration, fixed, per_state, one_by_one):
    """A task: `rne.simulate` on one part (or on each of its states alone); the Trajectory's fields.

    With them, ``"tier"``: the path the part took on its worker, ``"vectorized"``
    (the compiled loop, the step vectorized across arms), ``"compiled"`` (the
    compiled loop) or ``"pure"``.
    """
    if not one_by_one:
        out = _fields(simulation.simulate(model, duration=duration, **fixed, **per_state))
    else:
        size = len(per_state["q0"])
        out = _join([_fields(simulation.simulate(model, duration=duration, **fixed,
                                                 **{k: v[i] for k, v in per_state.items()}))
                     for i in range(size)], stack=True, add=True)
    mode = "callback" if callable(fixed.get("torque")) else "constant"
    plan = cache.of(model).memo(("simulate", fixed.get("method", "rk4"), mode), dict)
    arms = 1 if one_by_one else int(np.prod(np.shape(per_state["q0"])[:-1]))
    vectorized = plan.get("lanes") is not None and arms >= policy.LANES_MIN
    out["tier"] = "pure" if plan.get("step") is None else "vectorized" if vectorized else "compiled"
    return out


class TierWarning(RuntimeWarning):
    """The parts of a distributed run took different paths on their workers (equal to rounding, not to the bit)."""


def _tiers(parts):
    """Take the ``"tier"`` of each part out; warn when they differ."""
    tiers = [p.pop("tier") for p in parts]
    if len(set(tiers)) > 1:
        counts = ", ".join(f"{t}: {tiers.count(t)}" for t in sorted(set(tiers)))
        warnings.warn(f"the parts of this run took different paths on their workers ({counts} parts): the "
                      "results agree to about 1e-15, not to the bit. Compile ahead on every worker "
                      "(client.run(rne.compile, model, ['simulate']), or ['ensemble'] for the step vectorized "
                      "across arms) or set RNE_BACKEND alike", TierWarning,
                      stacklevel=3)
    return parts


def _fields(tr):
    return {f.name: getattr(tr, f.name) for f in dataclasses.fields(tr) if f.name != "model"}


def _join(parts, stack=False, add=False):
    """The fields of one run from those of its parts: per-state arrays joined along the batch axis.

    ``stack``: the parts are single runs (a new batch axis).  ``t`` and the
    other fields must agree; ``nfev`` is the common count of parts run side by
    side, or with ``add`` the sum of runs made one by one.
    """
    out = {}
    for name, first in parts[0].items():
        values = [p[name] for p in parts]
        if name == "t" or not (isinstance(first, np.ndarray) and first.ndim >= (1 if stack else 2)):
            if name == "nfev" and add:
                out[name] = sum(values)
                continue
            same = all(np.array_equal(v, first) if isinstance(first, np.ndarray) else v == first for v in values)
            if not same:
                raise RuntimeError(f"the parts of the ensemble disagree on {name!r}")
            out[name] = first
        else:
            out[name] = np.stack(values, axis=1) if stack else np.concatenate(values, axis=1)
    return out


def simulate(model: Model, q0: ArrayLike, qd0: ArrayLike, duration: float, torque: Torque = None, dt: float = 1e-3,
             method: str = "rk4", every: float | None = None, *, client: Any = None, chunk: int | None = None,
             progress: bool = False, **options: Any) -> simulation.Trajectory:
    """`rne.simulate` of a batch of trajectories across a dask.distributed cluster.

    Parameters
    ----------
    model : Model
    q0, qd0 : array_like, shape (..., n)
        Initial joint positions [rad or m] and velocities [rad/s or m/s]; the
        batch shape is split across the workers.
    duration, torque, dt, method, every
        As in `rne.simulate`; a torque array of the batch shape ``(..., n)``
        is split with the states, a callable is called on each part's states.
    client : distributed.Client, optional
        The cluster; default the current client (``distributed.get_client()``).
    chunk : int, optional
        States per task.  Fixed-step methods: default one part per worker
        thread; parts of ``chunk`` states (at least `MIN_PART`, a shorter
        remainder joining the last part).  Adaptive methods and
        ``stick_slip``: trajectories per task, default about four tasks per
        worker thread.
    progress : bool
        Show dask.distributed's progress bar of the tasks (``distributed.progress``:
        a text bar here, a widget in a notebook) while they run.  The workers'
        own runs show nothing.
    **options
        Further keywords of `rne.simulate` (``rtol``, ``atol``, ...).

    Returns
    -------
    Trajectory
        With fields shaped as `rne.simulate`'s for the whole batch.  For
        fixed-step methods it equals ``rne.simulate(model, q0, qd0, ...)``
        bit for bit; for adaptive methods and ``stick_slip`` each trajectory
        equals ``rne.simulate`` of its initial state alone bit for bit, and
        ``nfev`` is the sum of the runs' evaluations (see the module docstring).

    Raises
    ------
    ValueError
        Bad arguments (as `rne.simulate`), no client, a ``chunk`` below `MIN_PART`.
    """
    check_model(model)
    duration = positive("duration", duration)
    choice("method", method, set(simulation.METHODS) | set(simulation.ADAPTIVE) | set(simulation.EVENT_DRIVEN))
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1):
        raise ValueError(f"chunk must be a positive number of states, got {chunk!r}")
    b = Batch(model, q0=q0, qd0=qd0)
    shape, N = b.shape, b.size
    client = _client(client)
    fixed, per_state = dict(dt=dt, method=method, every=every), {}
    for name, value in dict(q0=q0, qd0=qd0, torque=torque, **options).items():
        core = _PER_STATE.get(name)
        if core is None or value is None or callable(value) or (np.ndim(value) <= core and name not in ("q0", "qd0")):
            fixed[name] = value                      # the same for every state
            continue
        value = np.asarray(value)
        try:
            value = np.broadcast_to(value, shape + value.shape[value.ndim - core:])
        except ValueError:
            raise ValueError(f"{name} must have the batch shape of the initial states, {shape}, before one "
                             f"state's axes; got shape {value.shape}") from None
        per_state[name] = value.reshape((N,) + value.shape[len(shape):])
    one_by_one = method not in simulation.METHODS
    if shape == ():                                   # one arm: one task, as given
        per_state = {k: v[0] for k, v in per_state.items()}
        future = client.submit(_run, model, duration, fixed, per_state, False, pure=False)
        _progress(progress, [future])
        return simulation.Trajectory(model=model, **_tiers([future.result()])[0])
    parts = _parts(N, chunk, sum(client.nthreads().values()) or 1, one_by_one)
    run = f"rne.simulate-{uuid.uuid4().hex}"              # every call runs (no result of an earlier call reused)
    futures = [client.submit(_run, model, duration, fixed, {k: v[s] for k, v in per_state.items()}, one_by_one,
                             key=f"{run}-{i}") for i, s in enumerate(parts)]
    _progress(progress, futures)
    joined = _join(_tiers(client.gather(futures)), add=one_by_one)
    for name, value in joined.items():               # (T, N, ...) -> (T, ..., ...)
        if isinstance(value, np.ndarray) and value.ndim >= 2 and name != "t":
            joined[name] = value.reshape(value.shape[:1] + shape + value.shape[2:])
    return simulation.Trajectory(model=model, **joined)
