"""What the runtime chose for a model, and compiling ahead by the public names.

Each model has its kernels (`rne.codegen.cache.ModelKernels`): the generated
kernel of each kind, the compiled form once `rne.codegen.policy` decided it
pays (the time its pure path has taken, measured, against the estimated
compile time; at once when it is in the disk cache),
and the simulations' compiled steps.

* `explain` reports that state, per kind: the path a call takes now, the calls
  and seconds its pure path has taken (measured), compiled or not and why;
* `compile` builds, or loads from the disk cache, what the named public
  functions need, ``"simulate"`` included (its step and loop).
"""

from __future__ import annotations

import time
from typing import Any, Iterable

import numpy as np
from numpy.typing import DTypeLike

from .algorithms import KINDS
from .codegen import cache, compiled, policy
from .engine import compile_kernels
from .model import Model

__all__ = ["explain", "compile", "PUBLIC"]

#: The public functions' names and the kernel kinds they run (the short kind names are taken as well).
PUBLIC = {
    "rnea": "rnea", "bias_torques": "bias", "gravity_torques": "gravity", "mass_matrix": "mass",
    "forward_dynamics": "fd", "rnea_derivatives": "rnea_derivatives",
    "forward_dynamics_derivatives": "fd_derivatives", "regressor": "regressor", "fkine": "fkine",
    "jacobian": "jacobian",
}


def compile(model: Model, kinds: str | Iterable[str] | None = None,   # noqa: A001 - rne.compile, by design
            dtype: DTypeLike = np.float64, method: str = "rk4") -> dict[str, dict[str, Any]]:
    """Build, or load from the disk cache, the model's compiled kernels now (``rne.compile``).

    Without it the compiled tier compiles a kernel on its own once the time
    spent on the pure path reaches the compile time, and loads one that is in
    the disk cache at once (`rne.codegen.policy`).  Compiling ahead suits
    benchmarks, real-time loops and servers.

    Parameters
    ----------
    model : Model
    kinds : str or sequence of str, optional
        Public names (``'rnea'``, ``'forward_dynamics'``, ``'mass_matrix'``,
        ``'bias_torques'``, ``'gravity_torques'``, ``'rnea_derivatives'``,
        ``'forward_dynamics_derivatives'``, ``'regressor'``, ``'fkine'``,
        ``'jacobian'``, ``'simulate'``, ``'ensemble'``) or kernel kinds of
        `rne.algorithms.KINDS` (``'fd'``, ``'mass'``, the wrench kinds ...).
        ``'simulate'`` builds the compiled step of ``method`` and the loop;
        ``'ensemble'`` also the step vectorized across arms, which ensembles
        of simulations (a batch of initial states, a constant torque) run
        on.  None: every kernel kind (neither of those two).
    dtype : {float64, float32}
    method : str
        The fixed-step method whose compiled step ``'simulate'`` builds
        (constant torque), with the compiled loop.

    Returns
    -------
    dict
        Per name, ``{'seconds': wall time, 'cached': loaded from or written to the disk cache}``.

    Raises
    ------
    RuntimeError
        If the compiled tier is off: numba is not installed (``pip install
        'rne[fast]'``) or ``RNE_BACKEND=numpy``.
    """
    names = list(KINDS) if kinds is None else [kinds] if isinstance(kinds, str) else list(kinds)
    unknown = [k for k in names if k not in KINDS and k not in PUBLIC and k not in ("simulate", "ensemble")]
    if unknown:
        raise ValueError(f"kinds: unknown kind {unknown[0]!r}; known: {sorted(PUBLIC) + ['ensemble', 'simulate']} "
                         f"or the kernel kinds {sorted(KINDS)}")
    out = {}
    for name in names:
        if name in ("simulate", "ensemble"):
            out[name] = _compile_simulate(model, method, name == "ensemble")
        else:
            out[name] = compile_kernels(model, [PUBLIC.get(name, name)], dtype)[PUBLIC.get(name, name)]
    return out


def _compile_simulate(model: Model, method: str, ensemble: bool) -> dict[str, Any]:
    from .simulation import METHODS
    from .simulation.compiled import loop_module, step_function
    from .simulation.run import build_lanes, step_plan
    from .simulation.steps import CONSTANT

    if method not in METHODS or (ensemble and method == "implicit_damping"):
        options = sorted(set(METHODS) - {"implicit_damping"}) if ensemble else sorted(METHODS)
        raise ValueError(f"method: {'ensemble' if ensemble else 'simulate'!r} compiles a fixed-step explicit method, "
                         f"one of {options}; got {method!r}")
    t0 = time.perf_counter()
    cached = compile_kernels(model, ["fd"])["fd"]["cached"]
    loop_module()
    store = cache.of(model)
    plan = step_plan(store, method, CONSTANT)
    if plan["step"] is None:
        plan["step"] = step_function(store, method, CONSTANT)
    if ensemble:
        build_lanes(store, method, plan)
    return {"seconds": time.perf_counter() - t0, "cached": cached}


def explain(model: Model) -> str:
    """What the runtime has chosen for ``model`` so far, per kind, as a table (str).

    Columns: the kind; ``path``, what a call of it takes now (``compiled``,
    ``kernel`` -- the generated kernel on Python floats or NumPy rows -- or
    ``reference``, the algorithm itself); ``calls``, the calls (batches and
    one-state calls; runs, for a simulation loop) its pure path has served;
    ``pure s``, the seconds they took, measured (`rne.codegen.policy.Meter`);
    ``compile s``, the estimated compile time; ``on disk``; and ``why``.  A
    simulation's line is followed by an ``ensembles`` line once ensembles ran
    on its compiled step: their runs and seconds on the scalar step, towards
    the step vectorized across arms (``lanes`` once that is compiled).

    Parameters
    ----------
    model : Model

    Returns
    -------
    str
    """
    if type(model) is not Model:
        raise TypeError(f"model must be an rne.Model, got {type(model).__name__}")
    store = cache.of(model)
    tier = cache.TIER
    lines = [f"{model.name or 'model'}: n = {model.n}, {store.pairs} (joint, ancestor) pairs; compiled tier "
             + ("on" if tier else "off (" + ("RNE_BACKEND=numpy" if policy.BACKEND == "numpy"
                                              else "numba not installed") + ")")
             + f", RNE_BACKEND={policy.BACKEND}",
             f"{'kind':<22} {'path':<10} {'calls':>7} {'pure s':>9} {'compile s':>9} {'on disk':>7}  why"]
    slots = store.slots()
    kinds = sorted({key[0] for key, held in slots if held.kernel is not None or held.meter is not None})
    for kind in kinds:
        mine = [(key, held) for key, held in slots if key[0] == kind]
        spent = sum(held.meter.seconds for _, held in mine if held.meter is not None)
        calls = sum(held.meter.runs for _, held in mine if held.meter is not None)
        on_disk = any(held.on_disk for _, held in mine)
        done = store.is_compiled(kind)
        kernel = next((held.kernel for key, held in mine if key[3] == () and held.kernel is not None), None)
        cost = policy.compile_cost(kernel.ops, compiled.loaded()) if kernel is not None else float("nan")
        if done:
            path, why = "compiled", "loaded from the disk cache" if on_disk else "compiled: the pure path paid for it"
        elif not tier:
            path, why = "kernel", "the compiled tier is off"
        elif store.pairs > policy.MAX_PAIRS:
            path, why = "reference", f"more than MAX_PAIRS = {policy.MAX_PAIRS} pairs: no kernels"
        else:
            path, why = "kernel", f"pure time measured {spent:.3g} s < compile estimate {cost:.3g} s"
        lines.append(f"{kind:<22} {path:<10} {calls:>7} {spent:>9.3g} {cost:>9.3g} {'yes' if on_disk else 'no':>7}  "
                     f"{why}")
    steps = [(key, value) for key, value in list(store._memo.items())
             if isinstance(key, tuple) and key and key[0] == "simulate" and isinstance(value, dict)]
    for (_, method, mode), plan in steps:
        path = "compiled" if plan.get("step") is not None else "pure loop"
        meter = plan["meter"]
        lines.append(f"{'simulate ' + method + ' ' + mode:<22} {path:<10} {meter.runs:>7} {meter.seconds:>9.3g} "
                     f"{'':>9} {'yes' if plan.get('on_disk') else 'no':>7}  "
                     + ("the step is compiled" if path == "compiled" else "its pure loop has not paid for a compile"))
        scalar = plan.get("scalar")
        if scalar is not None and (plan.get("lanes") is not None or scalar.runs):
            vectorized = plan.get("lanes") is not None
            lines.append(f"{'  ensembles':<22} {'lanes' if vectorized else 'compiled':<10} {scalar.runs:>7} "
                         f"{scalar.seconds:>9.3g} {'':>9} {'yes' if plan.get('lanes_on_disk') else 'no':>7}  "
                         + ("the step vectorized across arms is compiled" if vectorized else
                            "the scalar step's ensembles have not paid for the step vectorized across arms"))
    if len(lines) == 2:
        lines.append("(no call yet)")
    return "\n".join(lines)
