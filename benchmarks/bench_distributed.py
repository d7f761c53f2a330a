"""Sweeps beyond one process: dask arrays and dask.distributed against one process.

    python benchmarks/bench_distributed.py            # full run (a few minutes), writes benchmarks/results/distributed.md
    python benchmarks/bench_distributed.py --quick    # seconds: the smoke test of the test suite

Two jobs, each on a ``distributed.LocalCluster`` of worker processes (one
thread each) against one process running the same call on NumPy arrays:

* ``rnea`` of the UR5 on 10^7 random states (dask arrays generated on the
  workers, results kept there), over a range of chunk sizes; from the times,
  the cost per state and the overhead per chunk (a least-squares fit of
  ``t = (N a + chunks b) / workers``);
* 10^4 trajectories of MATLAB exercise 6C (planar3 without gravity, tau =
  (20, 5, 1) N m from (-60, 90, 30) deg, each start perturbed by up to 5 deg,
  4 s) with RK4 at a 10 ms step (a 1 ms step would take 10x longer; 10 ms
  stays within 1e-4 deg of the exact motion), recorded every 0.1 s, by
  ``rne.distributed.simulate`` over a range of chunk sizes; every run is
  checked equal, bit for bit, to the one-process ``rne.simulate``.

And what a chunk pays for its model: the pickle, the unpickling (the process's
model of that content is returned), and the kernel generation it would pay if
every unpickled copy were a new object.
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import machine, table, write  # noqa: E402

import rne  # noqa: E402
import rne.distributed  # noqa: E402
from rne.codegen.kernels import Kernel  # noqa: E402


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def parallelism(workers, rounds=3):
    """How many of ``workers`` CPU-bound processes the machine runs at once right now (it may be shared)."""
    import subprocess

    code = "import time\nt = time.perf_counter()\nfor i in range(3_000_000): pass\nprint(time.perf_counter() - t)"

    def run(k):
        procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(k)]
        return max(float(p.communicate()[0]) for p in procs)

    alone = min(run(1) for _ in range(rounds))
    together = min(run(workers) for _ in range(rounds))
    return workers * alone / together


def cluster(workers):
    from distributed import Client, LocalCluster

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lc = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return lc, Client(lc)


def model_travel(model, repeat):
    """Pickle size and the costs a chunk pays for its model [s]."""
    data = pickle.dumps(model)
    dumps = best(lambda: pickle.dumps(model), repeat * 100) if repeat else 0
    loads = best(lambda: pickle.loads(data), repeat * 100)
    fields = model._fields()
    fresh = best(lambda: rne.model._restore(rne.Model, f"{time.perf_counter_ns():064d}", fields), repeat * 10)
    kernel = best(lambda: Kernel(model.constants, "rnea"), max(repeat, 1))
    return len(data), dumps, loads, fresh, kernel


def fit(N, rows, workers):
    """Least squares ``t = (N a + chunks b) / workers`` -> (a, b) [s]."""
    A = np.array([[N / workers, (N / c) / workers] for c, _ in rows])
    t = np.array([t for _, t in rows])
    (a, b), *_ = np.linalg.lstsq(A, t, rcond=None)
    return a, b


def rnea_job(client, model, N, chunks, repeat, workers):
    import dask
    import dask.array as da
    from distributed import wait

    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-2, 2, (N, model.n)) for _ in range(3))
    rne.rnea(model, q[:100], qd[:100], qdd[:100])                  # kernels built
    one = best(lambda: rne.rnea(model, q, qd, qdd), repeat + 1)
    print(f"rnea, one process: {one:.2f} s", flush=True)
    small = np.zeros((100, model.n))
    client.run(rne.rnea, model, small, small, small)               # the workers' kernels built
    rows, builds, seed = [], {}, 0
    for c in chunks:
        times = []
        for _ in range(repeat):
            seed += 3                                              # fresh inputs: no result is reused
            arrays = client.persist([da.random.default_rng(seed + k).uniform(-2, 2, (N, model.n), chunks=(c, model.n))
                                     for k in range(3)])
            wait(arrays)
            t = time.perf_counter()
            lazy = rne.rnea(model, *arrays)
            builds[c] = time.perf_counter() - t
            res = client.persist(lazy)
            wait(res)
            times.append(time.perf_counter() - t)
            del arrays, lazy, res
        rows.append((c, min(times)))
        print(f"rnea, chunks of {c}: {min(times):.2f} s", flush=True)
    a, b = fit(N, rows, workers)
    c_best = max(chunks)
    M = min(N, 1_000_000)                                          # inputs shipped, results gathered: M states
    shipped = [da.from_array(x[:M], chunks=(-(-M // workers), model.n)) for x in (q, qd, qdd)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                            # "Sending large graph": that is the point here
        ship = (best(lambda: rne.rnea(model, *shipped).compute(), 1), M)
    arrays = [da.from_array(x, chunks=(c_best, model.n)) for x in (q, qd, qdd)]
    with dask.config.set(scheduler="threads", num_workers=workers):
        threads = best(lambda: rne.rnea(model, *arrays).compute(), 1)
    return one, rows, builds, (a, b), ship, threads


def ensemble_job(client, N, duration, chunks, repeat):
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    rng = np.random.default_rng(6)
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.radians(rng.uniform(-5, 5, (N, 3)))
    q0[0] = np.radians([-60.0, 90.0, 30.0])
    kw = dict(torque=[20.0, 5.0, 1.0], dt=0.01, method="rk4", every=0.1)
    ref = rne.simulate(arm, q0, np.zeros(3), duration, **kw)
    one = best(lambda: rne.simulate(arm, q0, np.zeros(3), duration, **kw), repeat)
    rows = []
    for c in chunks:
        got = {}

        def run():
            got["tr"] = rne.distributed.simulate(arm, q0, np.zeros(3), duration, client=client, chunk=c, **kw)

        run()
        t = best(run, repeat)
        same = all(np.array_equal(getattr(ref, f.name), getattr(got["tr"], f.name)) if f.name != "model" else True
                   for f in dataclasses.fields(ref))
        parts = len(rne.distributed._parts(N, c, sum(client.nthreads().values()), False))
        rows.append((c, parts, t, same))
        print(f"ensemble, chunk {c}: {t:.2f} s (one process {one:.2f} s), identical: {same}", flush=True)
    kw_all = dict(kw, every=None)
    everystep_one = best(lambda: rne.simulate(arm, q0, np.zeros(3), duration, **kw_all), 1)
    everystep = best(lambda: rne.distributed.simulate(arm, q0, np.zeros(3), duration, client=client, **kw_all), 1)
    final = np.degrees(ref.q[-1, 0]) if duration == 4.0 else None
    return one, rows, (everystep_one, everystep, len(np.arange(0, duration + 1e-9, 0.01))), final


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    parser.add_argument("--out", default=None, help="results directory (default benchmarks/results)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    import dask
    import distributed

    W = args.workers
    if args.quick:
        N_rnea, chunks_rnea, N_sim, T_sim, chunks_sim, repeat = 200_000, [20_000, 100_000], 400, 0.5, [None, 100], 1
    else:
        N_rnea, chunks_rnea = 10_000_000, [10_000, 30_000, 100_000, 300_000, 1_000_000, 5_000_000]
        N_sim, T_sim, chunks_sim, repeat = 10_000, 4.0, [None, 2500, 1000, 500, 100], 2
    try:
        model, label = rne.models.load("ur5"), "UR5"
    except ImportError:
        model, label = rne.models.puma560(), "Puma 560 (example-robot-data not installed)"
    head = machine() + [f"dask {dask.__version__}, distributed {distributed.__version__}",
                        f"LocalCluster: {W} worker processes x 1 thread, against one process",
                        f"parallelism available at the start: {parallelism(W, 1 if args.quick else 3):.2f} of {W} processes "
                        "(a pure-Python loop in one process against {W} at once; below {W}, the machine is shared)"
                        .replace("{W}", str(W))]
    print("\n".join(head), flush=True)
    lc, client = cluster(W)
    try:
        size, dumps, loads, fresh, kernel = model_travel(model, repeat)
        one, rows, builds, (a, b), ship, threads = rnea_job(client, model, N_rnea, chunks_rnea, repeat, W)
        sim_one, sim_rows, everystep, final = ensemble_job(client, N_sim, T_sim, chunks_sim, repeat)
    finally:
        client.close()
        lc.close()

    lines = ["# Beyond one process: dask arrays and dask.distributed", "",
             "`python benchmarks/bench_distributed.py" + (" --quick`" if args.quick else "`"), "",
             *[f"- {x}" for x in head], "",
             "Best wall time of the runs; the machine was shared with other work, so times move by tens of",
             "percent between runs.", ""]
    lines += [f"## {label} `rnea`, {N_rnea:.0e} states", "",
              f"One process, NumPy arrays in memory: {one:.2f} s, {one / N_rnea * 1e9:.0f} ns per state.",
              "On the cluster the inputs are dask arrays generated on the workers (`da.random`), persisted before",
              "timing; the results stay on the workers (`client.persist`).", ""]
    trows = []
    for c, t in rows:
        trows.append([f"{c:,}", f"{N_rnea // c:,}", f"{t:.2f}", f"{t / N_rnea * 1e9:.0f}", f"{one / t:.2f}x",
                      f"{builds[c] * 1e3:.0f}"])
    lines += [table(["chunk (states)", "chunks", "time [s]", "ns per state", "speed-up over one process",
                     "graph built [ms]"], trows), "",
              "(time: from building the graph to the last chunk in the workers' memory.)", ""]
    if a > 0 and b > 0 and len(rows) > 2:
        lines += [f"Fit `t = (N a + chunks b) / {W}`: a = {a * 1e9:.0f} ns per state and worker "
                  f"(one process: {one / N_rnea * 1e9:.0f}), b = {b * 1e3:.2f} ms per chunk.",
                  f"A chunk of {int(round(b / a)):,} states costs as much in overhead as in computing; "
                  f"from ~{int(round(10 * b / a)):,} states the overhead stays below 10 %.", ""]
    else:
        lines += ["(Too few or too noisy points for the fit of the per-chunk overhead.)", ""]
    lines += [
              f"- inputs shipped from the client's memory and results gathered back (`da.from_array`, `.compute()`, "
              f"{ship[1]:.0e} states, {ship[1] * model.n * 32 / 2**20:.0f} MiB moved): {ship[0]:.2f} s, "
              f"{ship[0] / ship[1] * 1e9:.0f} ns per state ({one / N_rnea / ship[0] * ship[1]:.2f}x one process);",
              f"- dask's threaded scheduler in one process ({W} threads): {threads:.2f} s ({one / threads:.2f}x): "
              "the kernels are sequences of small NumPy operations and hold the GIL most of the time.", ""]
    lines += [f"## MATLAB 6C ensemble: {N_sim:,} trajectories of {T_sim:g} s", "",
              "planar3 without gravity, tau = (20, 5, 1) N m, from (-60, 90, 30) deg perturbed by up to 5 deg,",
              "RK4 at dt = 10 ms (a 1 ms step would cost 10x), recorded every 0.1 s." + (
                  "" if final is None else f" The unperturbed run ends at ({final[0]:.2f}, {final[1]:.2f}, "
                  f"{final[2]:.2f}) deg (MATLAB 6C: -38.44, 72.91, 127.02)."), "",
              f"One process, the whole batch: {sim_one:.2f} s.", ""]
    srows = [["default" if c is None else f"{c:,}", p, f"{t:.2f}", f"{sim_one / t:.2f}x", "yes" if same else "NO"]
             for c, p, t, same in sim_rows]
    lines += [table(["chunk (trajectories)", "parts", "time [s]", "speed-up", "equal to one process bit for bit"],
                    srows), ""]
    e_one, e_cl, samples = everystep
    lines += [f"Recording every step ({samples} samples of q, qd, qdd, tau per trajectory, shipped back to the "
              f"client): one process {e_one:.2f} s, cluster {e_cl:.2f} s ({e_one / e_cl:.2f}x).", ""]
    lines += [f"## What a chunk pays for its model ({label})", "",
              table(["", "cost"], [
                  ["pickle size", f"{size:,} bytes (constructor fields; no derived data)"],
                  ["pickle.dumps", f"{dumps * 1e6:.0f} us"],
                  ["pickle.loads, model of that content already in the process", f"{loads * 1e6:.0f} us"],
                  ["pickle.loads, first copy in a process (build and check)", f"{fresh * 1e3:.2f} ms"],
                  ["generating the `rnea` kernel (what every chunk would pay if each copy were a new object)",
                   f"{kernel * 1e3:.0f} ms"],
              ]), ""]
    text = "\n".join(lines)
    print(text)
    path = write("distributed.md", text + "\n", args.out)
    print(f"\nwritten to {path}")


if __name__ == "__main__":
    main()
