"""Shared pieces of the benchmark scripts: machine description, timing, tables, the two paths.

rne has two paths for every call: the pure one (generated kernels on Python
floats and NumPy rows, what ``RNE_BACKEND=numpy`` gives) and the compiled tier
(the same kernels compiled by numba, ``pip install 'rne[fast]'``).  The
benchmarks time both in one process, interleaved with the peers' calls so that
load from other processes hits all alike: `pure` runs a call with the compiled
tier switched off, on its own copy of the model (`pure_model`), and
`compiled_model` compiles a copy ahead (`rne.compile`), so that no timing
includes a compile.
"""

from __future__ import annotations

import contextlib
import os
import platform
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def machine():
    """One line each: CPU, cores, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    lines = [f"CPU: {cpu}, {os.cpu_count()} cores; {platform.system()} {platform.release()}",
             f"Python {platform.python_version()}, numpy {np.__version__}"]
    versions = []
    for mod in ("scipy", "numba", "pinocchio", "mujoco", "roboticstoolbox"):
        try:
            versions.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            versions.append(f"{mod} not installed")
    import rne

    versions.append(f"rne {rne.__version__}")
    lines.append(", ".join(versions))
    env = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS") if k in os.environ}
    if env:
        lines.append("environment: " + ", ".join(f"{k}={v}" for k, v in env.items()))
    return lines


def run_with_own_cache(main):
    """``sys.exit(main())`` with a kernel cache of this run's own (``RNE_CACHE_DIR``, a temporary directory).

    Compiles are then part of the run (and measured where a script measures
    them) and the user's cache is left untouched; ``--check`` (``--quick``) keeps an
    ``RNE_CACHE_DIR`` already set (the test suite's).
    """
    with tempfile.TemporaryDirectory(prefix="rne-bench-cache-") as cache_dir:
        if "RNE_CACHE_DIR" not in os.environ or not {"--quick", "--check"} & set(sys.argv):
            os.environ["RNE_CACHE_DIR"] = cache_dir
        sys.exit(main())


# ------------------------------------------------------------------ the two paths
def tier():
    """Whether the compiled tier is available (numba installed, ``RNE_BACKEND`` not ``numpy``)."""
    from rne.codegen import cache

    return cache.TIER


@contextlib.contextmanager
def backend(name):
    """Run the block as ``RNE_BACKEND=name`` would (``'numpy'``: nothing compiled is used or built).

    Only for models that have no compiled kernels yet (`pure_model`):
    kernels a model already has stay in use.
    """
    from rne.codegen import cache, policy

    saved = policy.BACKEND, cache.TIER
    policy.BACKEND, cache.TIER = name, saved[1] and name != "numpy"
    try:
        yield
    finally:
        policy.BACKEND, cache.TIER = saved


class Pure:
    """A call timed on the pure path: ``fn`` run inside ``backend('numpy')`` (see `best`)."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self):
        with backend("numpy"):
            return self.fn()


def pure_model(model):
    """A copy of ``model`` for the pure path: its own kernels, never compiled."""
    return model.replace()


def compiled_model(model, kinds, vectorized=False):
    """A copy of ``model`` with the compiled kernels of ``kinds`` built (or loaded) now.

    ``vectorized``: their batch forms vectorized across states too, which the
    policy compiles by itself once a model's batches have paid for them (about
    4 s of batches of a kind): a benchmark of batches then times the steady
    state from its first call.  Returns ``(copy, seconds per kind)``; without
    the tier, the copy and ``{}``.
    """
    import time

    import rne
    from rne.codegen import cache

    copy = model.replace()
    if not tier():
        return copy, {}
    seconds = {k: v["seconds"] for k, v in rne.compile(copy, kinds).items()}
    if vectorized:
        for k in kinds:
            t0 = time.perf_counter()
            cache.of(copy).compiled(k).lanes_compile()
            seconds[k] += time.perf_counter() - t0
    return copy, seconds


@contextlib.contextmanager
def threads(k):
    """numba's worker threads for the compiled batch kernels: ``k`` inside the block."""
    if not tier():
        yield
        return
    import numba

    saved = numba.get_num_threads()
    numba.set_num_threads(min(k, numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        numba.set_num_threads(saved)


def best(fns, number=1000, repeat=7, budget=2e-3):
    """Minimum seconds per call of each function, the functions interleaved round by round.

    Each function runs ``number`` calls per round, fewer for slow ones so that
    a round takes about ``budget`` seconds.  A `Pure` entry is switched to
    the pure path for its whole round (not per call, which would add the
    switch to its time).
    """
    plain = [f.fn if isinstance(f, Pure) else f for f in fns]
    numbers = []
    for f, g in zip(fns, plain):
        with backend("numpy") if isinstance(f, Pure) else contextlib.nullcontext():
            g()                                           # warm up: kernels generated, caches filled
            t0 = time.perf_counter()
            g()                                           # the time of a warm call sets the calls per round
            numbers.append(max(1, min(number, int(budget / max(time.perf_counter() - t0, 1e-9)))))
    times = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, (f, g) in enumerate(zip(fns, plain)):
            with backend("numpy") if isinstance(f, Pure) else contextlib.nullcontext():
                times[i] = min(times[i], timeit.timeit(g, number=numbers[i]) / numbers[i])
    return times


def pin_parallel(pm, k):
    """Pinocchio's batch calls with ``k`` threads: ``{'rnea': f(q, v, a), 'aba': f(q, v, tau)}``.

    ``pin.rneaInParallel`` / ``pin.abaInParallel`` on a `pin.ModelPool`;
    arguments ``(N, nq)`` / ``(N, nv)`` rows, laid out beforehand as the
    column-major ``(nq, N)`` the calls take (not timed); returns
    ``(N, nv)``.
    """
    import pinocchio as pin

    pool = pin.ModelPool(pm, max(k, 1))

    def layout(*arrays):
        return [np.asfortranarray(a.T) for a in arrays]

    def call(fn):
        def prepared(*arrays):
            cols = layout(*arrays)
            out = np.asfortranarray(np.empty((pm.nv, arrays[0].shape[0])))
            return lambda: fn(k, pool, *cols, out)
        return prepared

    return {"rnea": call(pin.rneaInParallel), "aba": call(pin.abaInParallel)}


def best_time(fn, repeat=5, number=1, budget=None):
    """Best wall time of one call [s] over ``repeat`` rounds of ``number`` calls."""
    fn()  # warm up (caches, generated kernels)
    best = np.inf
    start = time.perf_counter()
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
        if budget is not None and time.perf_counter() - start > budget:
            break
    return best


def table(header, rows):
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def us(seconds):
    return f"{seconds * 1e6:.3g}"


def write(name, text, out_dir=None):
    """Write a report into ``out_dir`` (default ``benchmarks/results``), after checking its figures are finite.

    Every benchmark's ``--check`` run (a reduced size) ends here, so a table
    cell that reads ``nan`` or ``inf`` fails the run: the check of the
    figures' sanity, never of their speed.
    """
    bad = [line for line in text.splitlines() if line.startswith("|")
           and any(cell.strip().lower() in ("nan", "inf", "-inf", "nan x", "inf x") for cell in line.split("|"))]
    if bad:
        raise ValueError(f"{name}: non-finite figures in the report: {bad[:3]}")
    out_dir = Path(out_dir or RESULTS)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    path.write_text(text)
    return path


def pinocchio_model(name, lock=None):
    """The example-robot-data robot ``name`` as (rne Model, pinocchio Model), same joints."""
    import warnings

    import pinocchio as pin

    import rne
    from rne.models import robots

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pm = pin.buildModelFromUrdf(str(robots.urdf_path(name)))
        model = rne.Model.from_pinocchio(pm)
    if lock:
        ids = [pm.getJointId(j) for j in lock]
        pm = pin.buildReducedModel(pm, ids, pin.neutral(pm))
        model = model.reduced(lock={j: 0.0 for j in lock})
    return model, pm
